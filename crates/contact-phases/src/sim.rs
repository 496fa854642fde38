//! The hybrid simulation: the [`Simulator`] and its walks (paper section 3.1; MODEL.md 4, 6
//! and 7).
//!
//! A step is integrated phase by phase from the section (just after foot-strike and the leg
//! swap) to the next foot-strike. The pieces are apart and each callable alone:
//! - [`crate::phase_system`]: the ODE of one continuous phase (eq. 11) and its guards;
//! - [`crate::impact`]: impact resolution (eq. 15 and the impulse rule), touchdown, knee lock,
//!   the force check after an impact or release;
//! - [`crate::step`]: the step loop, which records what those return;
//! - [`crate::metrics`]: the step metrics and the energy ledger.
//!
//! This module holds the [`Simulator`] (the validated configuration and walker), [`Walk`] (a
//! walk taken one step at a time, re-originated) and [`Simulation`] (a whole walk's records).

use biped_model::{Leg, Point, Walker};
use integrators::Solver;

use crate::config::{SectionEvent, TouchdownRule, WalkerConfig};
use crate::error::{PhaseError, StartError};
use crate::hybrid::{ContactKind, FootContact};
use crate::phase_system::PhaseOptions;
use crate::record::{Sample, StepRecord};
use crate::section::{state_from_section, FullState, MAX_STATE_VALUE};
use crate::step::{SampleSink, Sampling, StepRun};

/// Translate a state along the ground by `dx`: the hip's x and every contact anchor.
fn shift_x(state: &mut FullState, x_h: usize, dx: f64) {
    if dx == 0.0 {
        return;
    }
    if let Some(x) = state.q.get_mut(x_h) {
        *x += dx;
    }
    for c in &mut state.hybrid.contact {
        match c {
            FootContact::Flat { heel: a }
            | FootContact::Heel { at: a }
            | FootContact::Toe { at: a }
            | FootContact::Point { at: a } => a[0] += dx,
            FootContact::Air => {}
        }
    }
}

/// A simulation: its steps, optional dense samples, and the state it ended in.
#[derive(Debug, Clone, PartialEq)]
pub struct Simulation {
    /// One record per step taken (the last one may hold a failure).
    pub steps: Vec<StepRecord>,
    /// Dense samples, if `sim.sample_dt > 0`.
    pub samples: Vec<Sample>,
    /// The state at the last section reached (None if the first step failed).
    pub final_state: Option<FullState>,
}

/// A walk in progress ([`Simulator::walk`]): the state at the last section reached,
/// re-originated (see [`Simulator::reoriginate`]) with the distance walked kept on the side, and
/// one integrator for every phase of every step (reset at each event, its buffers kept).
pub struct Walk<'a> {
    sim: &'a Simulator,
    state: FullState,
    offset: f64,
    index: usize,
    solver: Option<Solver>,
    final_state: Option<FullState>,
    ended: bool,
}

impl Walk<'_> {
    /// The next step: its record (with `sim.sample_dt > 0` its dense samples go to `samples`,
    /// in the ground frame of the start: a `Vec<Sample>` collects them, `()` takes none), or
    /// `None` once a step has failed or found no next section: a failure is the last record
    /// returned.
    pub fn next_step(&mut self, samples: &mut dyn SampleSink) -> Option<StepRecord> {
        if self.ended {
            return None;
        }
        let sim = self.sim;
        let x_h = sim.walker.coords().x_h;
        let want = sim.config.sim.sample_dt > 0.0 && samples.wants_samples();
        let mut sampling = Sampling {
            sink: samples,
            next: 0.0,
            x_offset: self.offset,
        };
        let out = if want { Some(&mut sampling) } else { None };
        let (rec, next) = sim.run_inner(
            &self.state,
            self.index,
            out,
            SectionEvent::FootStrike,
            &mut self.solver,
        );
        self.index += 1;
        match next {
            Some(mut s) if rec.failure.is_none() => {
                let mut absolute = s.clone();
                shift_x(&mut absolute, x_h, self.offset);
                self.final_state = Some(absolute);
                self.offset += sim.reoriginate(&mut s);
                self.state = s;
            }
            _ => self.ended = true,
        }
        Some(rec)
    }

    /// The state at the last section reached, in the ground frame of the start (`None` before
    /// the first step ends).
    pub fn final_state(&self) -> Option<&FullState> {
        self.final_state.as_ref()
    }

    /// Steps taken so far.
    pub fn steps_taken(&self) -> usize {
        self.index
    }
}

/// The most accepted integrator steps in one step of the walker: past it the step fails
/// (`numerical`), so that a stiff configuration (a spring too strong for its masses, where an
/// explicit integrator crawls) costs bounded work. Typical steps take a few hundred.
pub const MAX_INTEGRATOR_STEPS: usize = 200_000;

/// The hybrid walker, ready to simulate. Immutable; share it between threads.
#[derive(Debug, Clone)]
pub struct Simulator {
    pub(crate) walker: Walker,
    pub(crate) config: WalkerConfig,
    rule: TouchdownRule,
    pub(crate) energy_scale: f64,
    /// A normal force counts as negative below `-tol_force`, N.
    pub(crate) tol_force: f64,
    /// An impulse counts as negative below `-tol_impulse`, N s.
    pub(crate) tol_impulse: f64,
}

impl Simulator {
    /// Validate the configuration and build the simulator.
    pub fn new(config: WalkerConfig) -> Result<Self, PhaseError> {
        config.validate()?;
        let walker = Walker::new(config.walker.clone())?;
        let p = walker.params();
        let m = p.total_point_mass();
        let energy_scale = m * p.gravity * p.leg_length;
        let rule = config.sim.touchdown_rule(p);
        Ok(Simulator {
            tol_force: 1e-10 * m * p.gravity.max(1e-300),
            tol_impulse: 1e-10 * m * (p.gravity * p.leg_length).sqrt().max(1e-300),
            walker,
            config,
            rule,
            energy_scale,
        })
    }

    /// The mechanics.
    pub fn walker(&self) -> &Walker {
        &self.walker
    }

    /// The configuration.
    pub fn config(&self) -> &WalkerConfig {
        &self.config
    }

    /// `M g l`, J.
    pub fn energy_scale(&self) -> f64 {
        self.energy_scale
    }

    /// The state of the configuration's `[start]` section.
    pub fn start_state(&self) -> Result<FullState, PhaseError> {
        state_from_section(
            &self.walker,
            self.config.start.trailing,
            &self.config.start.z,
        )
    }

    /// The state at the section `z` with the given trailing contact.
    pub fn state_from_section(
        &self,
        trailing: ContactKind,
        z: &[f64],
    ) -> Result<FullState, PhaseError> {
        state_from_section(&self.walker, trailing, z)
    }

    /// Simulate up to `steps` steps from `start`; stops early at a failure.
    ///
    /// Long walks: after each step the integrated state is re-originated (see
    /// [`Simulator::reoriginate`]), so positions stay of the order of a step length however
    /// far the walker goes and the absolute tolerances (constraint projection, integrator
    /// `atol`) keep their meaning. The walked distance is accumulated on the side: the samples
    /// and `final_state` are reported in the ground frame of `start`, as without the shift.
    /// `start` itself is re-originated first (a no-op for a state built at the section), so a
    /// walk can be continued from a far `final_state`.
    pub fn simulate(&self, start: &FullState, steps: usize) -> Result<Simulation, PhaseError> {
        let mut walk = self.walk(start)?;
        let mut samples = Vec::new();
        let mut records = Vec::new();
        for _ in 0..steps {
            match walk.next_step(&mut samples) {
                Some(rec) => records.push(rec),
                None => break,
            }
        }
        Ok(Simulation {
            steps: records,
            samples,
            final_state: walk.final_state().cloned(),
        })
    }

    /// A walk from `start`, taken one step at a time by [`Walk::next_step`]: what
    /// [`Simulator::simulate`] does (the same records, samples and final state, bit for bit),
    /// for a caller that streams a walk or does not keep all of it in memory.
    pub fn walk(&self, start: &FullState) -> Result<Walk<'_>, PhaseError> {
        self.check_state(start)?;
        let mut state = start.clone();
        let offset = self.reoriginate(&mut state);
        Ok(Walk {
            sim: self,
            state,
            offset,
            index: 0,
            solver: None,
            final_state: None,
            ended: false,
        })
    }

    /// Move the ground frame of `state` along the ground so that its stance ankle (leg 1) is
    /// at `x = 0`: the hip's `x_h` and every contact anchor are shifted by the same `-dx`;
    /// returns `dx`, m. On level or sloped ground the dynamics are invariant under this
    /// translation (the potential changes by a constant, the constraints are differences of
    /// positions), so only rounding changes: at `|x| ~ 5000 l` rounding alone exceeds the
    /// projection's absolute tolerance (issue 14).
    ///
    /// `dx` is read off the stance foot's ground anchor where it has one (a flat foot: its
    /// heel anchor plus the heel length; a point foot: its anchor), else off the ankle's
    /// position. A state built at the section ([`Simulator::state_from_section`]) is already
    /// there: `dx` is exactly 0 and the state is untouched, bit for bit. A state whose ankle
    /// cannot be placed is left unchanged (`dx = 0`).
    pub fn reoriginate(&self, state: &mut FullState) -> f64 {
        let x_h = self.walker.coords().x_h;
        if state.q.len() != self.walker.dof() {
            return 0.0;
        }
        let dx = match state.hybrid.contact[0] {
            FootContact::Flat { heel } => heel[0] + self.walker.params().foot.heel,
            FootContact::Point { at } => at[0],
            _ => match self.walker.position(Point::Ankle(Leg::One), &state.q) {
                Ok(p) => p[0],
                Err(_) => return 0.0,
            },
        };
        if !dx.is_finite() {
            return 0.0;
        }
        shift_x(state, x_h, -dx);
        dx
    }

    /// One step from `state` (at a section or anywhere): its record and, unless it failed, the
    /// state at the next section.
    pub fn step(&self, state: &FullState) -> Result<(StepRecord, Option<FullState>), PhaseError> {
        self.check_state(state)?;
        Ok(self.run_inner(state, 0, None, SectionEvent::FootStrike, &mut None))
    }

    fn check_state(&self, s: &FullState) -> Result<(), PhaseError> {
        let n = self.walker.dof();
        if s.q.len() != n || s.qd.len() != n {
            return Err(StartError::StateLength {
                n,
                q: s.q.len(),
                qd: s.qd.len(),
            }
            .into());
        }
        if !(s.t.is_finite() && s.q.iter().chain(&s.qd).all(|v| v.is_finite())) {
            return Err(StartError::NonFiniteState.into());
        }
        if let Some(v) = s.qd.iter().find(|v| v.abs() > MAX_STATE_VALUE) {
            return Err(StartError::VelocityTooLarge { value: *v }.into());
        }
        s.hybrid.constraints(&self.walker)?;
        Ok(())
    }

    /// One step (or up to the section event `stop_at`), integrated by `solver` (built here on
    /// first use, then reused by the caller's later steps).
    fn run_inner(
        &self,
        start: &FullState,
        index: usize,
        samples: Option<&mut Sampling<'_>>,
        stop_at: SectionEvent,
        solver: &mut Option<Solver>,
    ) -> (StepRecord, Option<FullState>) {
        let mut run = StepRun::new(self, start, index);
        run.stop_at = stop_at;
        let next = run.run(samples, solver);
        (run.finish(), next)
    }

    /// Simulate from `state` to the next crossing of the section `event` (MODEL.md 7): the
    /// state just after foot-strike and the leg swap, just after the knee-lock impact C, or
    /// just after the swing heel's strike (F, G). The crossing at `state` itself does not
    /// count; the records of the (partial) steps on the way are returned, the last one holding
    /// the failure if the walker fails first.
    pub fn step_to(
        &self,
        state: &FullState,
        event: SectionEvent,
    ) -> Result<(Vec<StepRecord>, Option<FullState>), PhaseError> {
        self.check_state(state)?;
        let mut records = Vec::new();
        let mut cur = state.clone();
        let mut solver = None;
        for k in 0..2 {
            let (rec, next) = self.run_inner(&cur, k, None, event, &mut solver);
            let stopped_at_event = rec.stopped_at.is_some();
            records.push(rec);
            match next {
                Some(n) if stopped_at_event || event == SectionEvent::FootStrike => {
                    return Ok((records, Some(n)))
                }
                Some(n) => cur = n,
                None => return Ok((records, None)),
            }
        }
        Ok((records, None))
    }

    /// The options of the phase systems of this walker.
    pub fn phase_options(&self) -> PhaseOptions {
        PhaseOptions {
            rule: self.rule,
            arming: self.config.sim.arming,
            stop_energy: self.config.sim.stop_energy * self.energy_scale,
            fall_angle: self.config.sim.fall_angle,
        }
    }
}
