//! The hybrid simulation: continuous phases integrated by Dormand-Prince with event location,
//! and the discrete transitions between them (paper section 3.1; MODEL.md 4, 6 and 7).
//!
//! # A step
//! From the section (just after foot-strike and the leg swap) the walker is integrated phase
//! by phase. The state is `y = (q, qdot, W)` with `W` five work integrals (hip work signed and
//! absolute, each ankle law's work, damper work) for the energy ledger. Each phase's constraint
//! set follows from the discrete state ([`HybridState::constraints`]); the accelerations and
//! contact forces come from the KKT solve (eq. 11). The guards of a phase are:
//!
//! - each active contact point's normal force falling to 0 (release: heel-off, toe-off);
//! - the knee stop's reaction rising through 0 (knee release, phase B), or the free knee's
//!   angle rising through 0 (knee-lock impact C);
//! - touchdown of points not in contact (a partly supported foot's other end; the swing foot's
//!   heel and toe once armed, i.e. once the swing ankle has passed the stance ankle);
//! - the arming itself; a flat foot's ankle deflection rising through 0 in mode 1 (mode 2);
//! - failures: leg angle out of range, kinetic energy below the stop threshold.
//!
//! At a touchdown the impact (eq. 15) is solved with the arriving foot's ankle rigid when it
//! comes from the air, then the paper's rule: release the point with the most negative normal
//! impulse (and a knee stop pulling instead of pushing) and solve again, until no impulse is
//! negative; if the new contact itself is released, there was no impact. After every impact
//! and release the continuous forces are checked the same way. Released points must not move
//! (impact) or accelerate (release) into the ground: the violation is recorded, or is a
//! failure under `sim.strict`. At foot-strike (the swing foot becomes flat) the legs swap and
//! the step ends at the section.

use biped_model::{
    Constraint, ConstraintSet, FeetKind, JointTorques, Leg, ModelError, Point, Stabilization,
    Walker, Workspace,
};
use std::ops::ControlFlow;

use integrators::{Advance, Direction, Guard, Observer, Solver, SolverOptions, Stepper, System};

use crate::config::{Arming, ArrivalAnkle, SectionEvent, TouchdownRule, WalkerConfig};
use crate::error::PhaseError;
use crate::hybrid::{
    contact_points, normal_row, release, touch, AnkleMode, ContactKind, FootContact, FootPoint,
    HybridState, KneeState,
};
use crate::label::{PaperLabel, PhaseLabel};
use crate::record::{
    classify, sequence_text, Chatter, EventRecord, Failure, FailureKind, Ledger, PhaseEntry,
    Sample, StepRecord,
};
use crate::section::{section_from_state, state_from_section, FullState, MAX_STATE_VALUE};

/// The swing foot is armed once its ankle is `ARM_MARGIN * l` ahead of the stance ankle. For
/// knee-less legs the swing foot passes ground level exactly when the ankles pass each other
/// (`theta2 = theta1`); without a margin, rounding and the constraint projection decide on
/// which side of the ground the armed foot starts, and a spurious "emerging" strike with both
/// feet on the same point can follow. 1e-6 l is physically nothing and clear of the noise.
pub const ARM_MARGIN: f64 = 1e-6;

/// Number of work integrals appended to `(q, qdot)`.
const NW: usize = 5;
const W_HIP: usize = 0;
const W_HIP_ABS: usize = 1;
const W_ANKLE: usize = 2;
const W_DAMP: usize = 4;

#[derive(Debug, Clone, Copy, PartialEq)]
enum GuardKind {
    Release {
        leg: Leg,
        point: FootPoint,
        row: usize,
    },
    KneeRelease {
        row: usize,
    },
    KneeLock,
    Touchdown {
        leg: Leg,
        point: FootPoint,
    },
    Arm,
    AnkleSwitch {
        leg: Leg,
    },
    Fall {
        leg: Leg,
        upper: bool,
    },
    Stopped,
}

/// The ODE of one continuous phase.
struct PhaseSystem<'a> {
    walker: &'a Walker,
    set: ConstraintSet,
    hybrid: HybridState,
    hip: f64,
    ws: Workspace,
    guards: Vec<Guard>,
    kinds: Vec<GuardKind>,
    needs_forces: bool,
    /// The `(q, qdot)` of the last successful KKT solve held in `ws` (the integrator's FSAL
    /// stage is the accepted step's end, where the guards are evaluated next: one solve saved).
    solved_at: Vec<f64>,
    error: Option<ModelError>,
    stop_energy: f64,
    fall: f64,
}

impl PhaseSystem<'_> {
    fn torques(&self, q: &[f64]) -> JointTorques {
        ankle_torques(self.walker, &self.hybrid, q, self.hip)
    }

    /// KKT solve at `(q, qd) = y[..2n]` into `ws`, unless `ws` already holds it.
    fn solve_at(&mut self, y: &[f64]) -> Result<(), ModelError> {
        let n = self.walker.dof();
        if self.solved_at.len() == 2 * n && self.solved_at[..] == y[..2 * n] {
            return Ok(());
        }
        self.solved_at.clear();
        let tq = self.torques(&y[..n]);
        self.walker.kkt_solve_into(
            &y[..n],
            &y[n..2 * n],
            &tq,
            &self.set,
            Stabilization::default(),
            &mut self.ws,
        )?;
        self.solved_at.extend_from_slice(&y[..2 * n]);
        Ok(())
    }
}

fn ankle_torques(walker: &Walker, h: &HybridState, q: &[f64], hip: f64) -> JointTorques {
    let c = walker.coords();
    let a = walker.params().ankle;
    let mut ankle = [0.0; 2];
    for leg in [Leg::One, Leg::Two] {
        if let Some(f) = c.foot(leg) {
            let delta = q[f] - q[c.shank(leg)];
            ankle[leg.index()] = h.ankle[leg.index()].torque(delta, a.k_a, a.k_b);
        }
    }
    JointTorques {
        hip,
        ankle,
        knee: 0.0,
    }
}

impl System for PhaseSystem<'_> {
    fn dim(&self) -> usize {
        2 * self.walker.dof() + NW
    }

    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let n = self.walker.dof();
        if let Err(e) = self.solve_at(y) {
            self.error = Some(e);
            dy.iter_mut().for_each(|v| *v = f64::NAN);
            return;
        }
        let (q, rest) = y.split_at(n);
        let qd = &rest[..n];
        let tq = self.torques(q);
        dy[..n].copy_from_slice(qd);
        dy[n..2 * n].copy_from_slice(self.ws.solution());
        let c = self.walker.coords();
        let p = self.walker.params();
        let rel = qd[c.theta2] - qd[c.theta1];
        let w = &mut dy[2 * n..];
        w[W_HIP] = tq.hip * rel;
        w[W_HIP_ABS] = (tq.hip * rel).abs();
        let mut damp = 0.0;
        for leg in [Leg::One, Leg::Two] {
            w[W_ANKLE + leg.index()] = match c.foot(leg) {
                Some(f) => {
                    let dd = qd[f] - qd[c.shank(leg)];
                    damp -= p.ankle.damping * dd * dd;
                    tq.ankle[leg.index()] * dd
                }
                None => 0.0,
            };
        }
        if let Some(i2s) = c.theta2s {
            let dk = qd[i2s] - qd[c.theta2];
            damp -= p.knee.damping * dk * dk;
        }
        w[W_DAMP] = damp;
    }

    fn guards(&self) -> &[Guard] {
        &self.guards
    }

    fn eval_guards(&mut self, _t: f64, y: &[f64], g: &mut [f64]) {
        if self.needs_forces {
            if let Err(e) = self.solve_at(y) {
                self.error = Some(e);
                g.iter_mut().for_each(|v| *v = f64::NAN);
                return;
            }
        }
        self.fill_guards(y, g, true);
    }

    /// At interior samples: the position-level guards only (touchdowns, knee lock, arming,
    /// ankle switch, falls), no KKT solve; the force and energy guards are unsampled.
    fn eval_sampled_guards(&mut self, _t: f64, y: &[f64], g: &mut [f64]) {
        self.fill_guards(y, g, false);
    }
}

impl PhaseSystem<'_> {
    /// The guard values at `y`; with `all == false` the unsampled ones (contact forces, from
    /// the last KKT solve, and the kinetic energy: see `phase_system`) are skipped.
    fn fill_guards(&self, y: &[f64], g: &mut [f64], all: bool) {
        let n = self.walker.dof();
        let (q, rest) = y.split_at(n);
        let qd = &rest[..n];
        let c = *self.walker.coords();
        for ((gi, kind), spec) in g.iter_mut().zip(&self.kinds).zip(&self.guards) {
            if !(all || spec.sampled) {
                continue;
            }
            *gi = match *kind {
                GuardKind::Release { row, .. } | GuardKind::KneeRelease { row } => {
                    self.ws.multipliers()[row]
                }
                GuardKind::KneeLock => q[c.theta2s.unwrap_or(c.theta2)] - q[c.theta2],
                GuardKind::Touchdown { leg, point } => height(self.walker, point.point(leg), q),
                GuardKind::Arm => {
                    height_x(self.walker, Point::Ankle(Leg::Two), q)
                        - height_x(self.walker, Point::Ankle(Leg::One), q)
                        - ARM_MARGIN * self.walker.params().leg_length
                }
                GuardKind::AnkleSwitch { leg } => q[c.foot(leg).unwrap_or(0)] - q[c.shank(leg)],
                GuardKind::Fall { leg, upper } => {
                    let th = q[c.thigh(leg)];
                    if upper {
                        th - self.fall
                    } else {
                        th + self.fall
                    }
                }
                GuardKind::Stopped => {
                    self.walker.kinetic_energy(q, qd).unwrap_or(f64::NAN) - self.stop_energy
                }
            };
        }
    }
}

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

fn height(w: &Walker, p: Point, q: &[f64]) -> f64 {
    w.position(p, q).map(|v| v[1]).unwrap_or(f64::NAN)
}

fn height_x(w: &Walker, p: Point, q: &[f64]) -> f64 {
    w.position(p, q).map(|v| v[0]).unwrap_or(f64::NAN)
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
    /// The next step: its record (with `sim.sample_dt > 0` its dense samples are appended to
    /// `samples`, in the ground frame of the start), or `None` once a step has failed or found
    /// no next section: a failure is the last record returned.
    pub fn next_step(&mut self, samples: &mut Vec<Sample>) -> Option<StepRecord> {
        if self.ended {
            return None;
        }
        let sim = self.sim;
        let x_h = sim.walker.coords().x_h;
        let want = sim.config.sim.sample_dt > 0.0;
        let first = samples.len();
        let out = if want { Some(&mut *samples) } else { None };
        let (rec, next) = sim.step_inner(&self.state, self.index, out, &mut self.solver);
        for s in &mut samples[first..] {
            s.q[x_h] += self.offset;
        }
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
    walker: Walker,
    config: WalkerConfig,
    rule: TouchdownRule,
    energy_scale: f64,
    tol_force: f64,
    tol_impulse: f64,
}

/// A unilateral constraint that the impulse or force check may release.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Unilateral {
    Contact(Leg, FootPoint),
    Knee,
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
        Ok(self.step_inner(state, 0, None, &mut None))
    }

    fn check_state(&self, s: &FullState) -> Result<(), PhaseError> {
        let n = self.walker.dof();
        if s.q.len() != n || s.qd.len() != n {
            return Err(PhaseError::InvalidStart {
                reason: format!(
                    "q and qdot need {n} values, got {} and {}",
                    s.q.len(),
                    s.qd.len()
                ),
            });
        }
        if !(s.t.is_finite() && s.q.iter().chain(&s.qd).all(|v| v.is_finite())) {
            return Err(PhaseError::InvalidStart {
                reason: "the state holds a non-finite value".into(),
            });
        }
        if let Some(v) = s.qd.iter().find(|v| v.abs() > MAX_STATE_VALUE) {
            return Err(PhaseError::InvalidStart {
                reason: format!("a velocity of {v}: over {MAX_STATE_VALUE:e} in magnitude"),
            });
        }
        s.hybrid.constraints(&self.walker)?;
        Ok(())
    }

    fn step_inner(
        &self,
        start: &FullState,
        index: usize,
        samples: Option<&mut Vec<Sample>>,
        solver: &mut Option<Solver>,
    ) -> (StepRecord, Option<FullState>) {
        self.run_inner(start, index, samples, SectionEvent::FootStrike, solver)
    }

    /// One step (or up to the section event `stop_at`), integrated by `solver` (built here on
    /// first use, then reused by the caller's later steps).
    fn run_inner(
        &self,
        start: &FullState,
        index: usize,
        samples: Option<&mut Vec<Sample>>,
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

    fn energy(&self, q: &[f64], qd: &[f64]) -> Result<(f64, f64, f64), ModelError> {
        Ok((
            self.walker.kinetic_energy(q, qd)?,
            self.walker.potential_energy(q)?,
            self.walker.knee_spring_energy(q)?,
        ))
    }

    fn hip_torque(&self, h: &HybridState) -> f64 {
        let c = self.walker.coords();
        let knees = c.theta2s.is_some();
        let latched = !knees || h.knee == KneeState::Latched;
        let label = crate::hybrid::paper_label(h.contact[0].kind(), h.contact[1].kind(), latched);
        self.config.hip_torque.torque(label)
    }

    /// Build the ODE of the phase of `h`, with its guards.
    fn phase_system(&self, h: &HybridState) -> Result<PhaseSystem<'_>, ModelError> {
        let w = &self.walker;
        let c = *w.coords();
        let set = h.constraints(w)?;
        let mut guards = Vec::new();
        let mut kinds = Vec::new();
        let mut needs_forces = false;
        let mut push = |g: Guard, k: GuardKind| {
            guards.push(g);
            kinds.push(k);
        };
        let falling = Guard::terminal(Direction::Falling);
        let rising = Guard::terminal(Direction::Rising);
        for leg in [Leg::One, Leg::Two] {
            let contact = h.contact[leg.index()];
            for &pt in contact_points(contact) {
                if let Some(row) = set.row(&normal_row(pt, leg)) {
                    push(
                        // Forces need the KKT solve: checked at step ends only.
                        falling.unsampled(),
                        GuardKind::Release {
                            leg,
                            point: pt,
                            row,
                        },
                    );
                    needs_forces = true;
                }
            }
            // Touchdown candidates.
            let candidates: &[FootPoint] = match contact {
                FootContact::Heel { .. } => &[FootPoint::Toe],
                FootContact::Toe { .. } => &[FootPoint::Heel],
                FootContact::Air if leg == Leg::Two && h.armed => {
                    if w.params().topology.feet == FeetKind::Flat {
                        &[FootPoint::Heel, FootPoint::Toe]
                    } else {
                        &[FootPoint::Point]
                    }
                }
                _ => &[],
            };
            for &pt in candidates {
                // `emerge`: the first return to ground level from either side (the restart
                // rule of the integrator keeps a crossing at the arming instant from counting);
                // `descend`: only coming down through it.
                let dir = match self.rule {
                    TouchdownRule::Emerge => Direction::Either,
                    TouchdownRule::Descend => Direction::Falling,
                };
                push(
                    Guard::terminal(dir),
                    GuardKind::Touchdown { leg, point: pt },
                );
            }
            if matches!(contact, FootContact::Flat { .. })
                && h.ankle[leg.index()] == AnkleMode::Loading
                && c.foot(leg).is_some()
            {
                push(rising, GuardKind::AnkleSwitch { leg });
            }
            push(rising, GuardKind::Fall { leg, upper: true });
            push(falling, GuardKind::Fall { leg, upper: false });
        }
        let knee_ok = self.config.sim.arming == Arming::AnkleAhead
            || c.theta2s.is_none()
            || h.knee == KneeState::Latched;
        if h.contact[1] == FootContact::Air && !h.armed && knee_ok {
            push(rising, GuardKind::Arm);
        }
        if c.theta2s.is_some() {
            match h.knee {
                KneeState::Stop => {
                    if let Some(row) = set.row("knee2.lock") {
                        push(rising.unsampled(), GuardKind::KneeRelease { row });
                        needs_forces = true;
                    }
                }
                KneeState::Free => push(rising, GuardKind::KneeLock),
                KneeState::Latched => {}
            }
        }
        if self.config.sim.stop_energy > 0.0 {
            push(falling.unsampled(), GuardKind::Stopped);
        }
        Ok(PhaseSystem {
            walker: w,
            set,
            hybrid: *h,
            hip: self.hip_torque(h),
            ws: Workspace::new(),
            guards,
            kinds,
            needs_forces,
            solved_at: Vec::with_capacity(2 * w.dof()),
            error: None,
            stop_energy: self.config.sim.stop_energy * self.energy_scale,
            fall: self.config.sim.fall_angle,
        })
    }
}

/// What the step loop does at each accepted integrator step of a phase: the friction and
/// scuffing checks ([`StepRun::observe`]) and, when asked for, the dense samples.
struct Watch<'r, 'a, 's> {
    run: &'r mut StepRun<'a>,
    samples: Option<&'s mut Vec<Sample>>,
    next_sample: &'r mut f64,
    /// Accepted integrator steps so far in this walker step, bounded by
    /// [`MAX_INTEGRATOR_STEPS`].
    steps: &'r mut usize,
}

impl<'p> Observer<PhaseSystem<'p>> for Watch<'_, '_, '_> {
    fn on_step(&mut self, sys: &mut PhaseSystem<'p>, solver: &mut Solver) -> ControlFlow<()> {
        *self.steps += 1;
        if *self.steps > MAX_INTEGRATOR_STEPS {
            return ControlFlow::Break(());
        }
        self.run.observe(sys, solver.y());
        if let Some(s) = self.samples.as_deref_mut() {
            self.run.sample(solver, sys, self.next_sample, s);
        }
        ControlFlow::Continue(())
    }
}

/// The outcome of resolving an impact.
struct ImpactOutcome {
    hybrid: HybridState,
    qd: Vec<f64>,
    impulses: Vec<(String, f64)>,
    released: Vec<Unilateral>,
    violation: f64,
}

/// The mutable state of one step in progress.
struct StepRun<'a> {
    sim: &'a Simulator,
    st: FullState,
    t0: f64,
    index: usize,
    w: Vec<f64>,
    e0: (f64, f64, f64),
    x0: f64,
    phases: Vec<PhaseEntry>,
    open: Option<(PhaseLabel, f64)>,
    events: Vec<EventRecord>,
    impacts: f64,
    resets: f64,
    violation: f64,
    friction: f64,
    scuff: f64,
    failure: Option<Failure>,
    contact_log: Vec<(String, f64, bool)>,
    rhs_evals: usize,
    ws: Workspace,
    step_length: f64,
    section: Option<Vec<f64>>,
    stop_at: SectionEvent,
    stopped: Option<PhaseLabel>,
    end_energy: Option<(f64, f64, f64)>,
}

fn point_name(leg: Leg, pt: FootPoint) -> String {
    pt.point(leg).name()
}

impl<'a> StepRun<'a> {
    fn new(sim: &'a Simulator, start: &FullState, index: usize) -> Self {
        let w = &sim.walker;
        let e0 = sim
            .energy(&start.q, &start.qd)
            .unwrap_or((f64::NAN, f64::NAN, f64::NAN));
        let x0 = height_x(w, Point::Ankle(Leg::One), &start.q);
        StepRun {
            sim,
            st: start.clone(),
            t0: start.t,
            index,
            w: vec![0.0; NW],
            e0,
            x0,
            phases: Vec::new(),
            open: None,
            events: Vec::new(),
            impacts: 0.0,
            resets: 0.0,
            violation: 0.0,
            friction: 0.0,
            scuff: 0.0,
            failure: None,
            contact_log: Vec::new(),
            rhs_evals: 0,
            ws: Workspace::new(),
            step_length: f64::NAN,
            section: None,
            stop_at: SectionEvent::FootStrike,
            stopped: None,
            end_energy: None,
        }
    }

    fn fail(&mut self, kind: FailureKind, detail: impl Into<String>) {
        if self.failure.is_none() {
            self.failure = Some(Failure {
                kind,
                t: self.st.t - self.t0,
                detail: detail.into(),
            });
        }
    }

    fn rel_t(&self) -> f64 {
        self.st.t - self.t0
    }

    /// Close the open continuous phase and open the one of the current hybrid state if its
    /// label differs.
    fn relabel(&mut self) {
        let label = self.st.hybrid.label(&self.sim.walker);
        let t = self.rel_t();
        match &self.open {
            Some((l, _)) if *l == label => {}
            _ => {
                self.close_phase();
                self.open = Some((label, t));
            }
        }
    }

    fn close_phase(&mut self) {
        if let Some((label, t)) = self.open.take() {
            self.phases.push(PhaseEntry {
                label,
                t,
                duration: self.rel_t() - t,
                impact: false,
            });
        }
    }

    fn push_impact(&mut self, label: PhaseLabel) {
        self.close_phase();
        self.phases.push(PhaseEntry {
            label,
            t: self.rel_t(),
            duration: 0.0,
            impact: true,
        });
    }

    fn mech_energy(&self) -> f64 {
        let (k, p, s) =
            self.sim
                .energy(&self.st.q, &self.st.qd)
                .unwrap_or((f64::NAN, f64::NAN, f64::NAN));
        k + p + s
    }

    /// Lock a foot that left the ground perpendicular to its shank (MODEL.md 4, item 4),
    /// booking the energy change.
    fn reset_foot(&mut self, leg: Leg) {
        let c = *self.sim.walker.coords();
        if let Some(f) = c.foot(leg) {
            let before = self.mech_energy();
            let s = c.shank(leg);
            self.st.q[f] = self.st.q[s];
            self.st.qd[f] = self.st.qd[s];
            self.resets += self.mech_energy() - before;
        }
        self.st.hybrid.ankle[leg.index()] = AnkleMode::Locked;
    }

    /// Apply the release of a unilateral constraint at the current state.
    fn apply_release(&mut self, u: Unilateral) {
        let w = &self.sim.walker;
        match u {
            Unilateral::Knee => self.st.hybrid.knee = KneeState::Free,
            Unilateral::Contact(leg, pt) => {
                let i = leg.index();
                let old = self.st.hybrid.contact[i];
                let toe = w
                    .position(Point::Toe(leg), &self.st.q)
                    .unwrap_or([f64::NAN, 0.0]);
                let new = release(old, pt, toe);
                self.st.hybrid.contact[i] = new;
                self.contact_log
                    .push((point_name(leg, pt), self.rel_t(), false));
                if matches!(old, FootContact::Flat { .. }) && pt == FootPoint::Heel {
                    // Heel-off: mode 3 from here (MODEL.md 4, item 3).
                    let a = w.params().ankle;
                    let mode = self.st.hybrid.ankle[i];
                    let delta = w.ankle_deflection(leg, &self.st.q).unwrap_or(0.0);
                    if !matches!(mode, AnkleMode::HeelOff { .. } | AnkleMode::Locked) {
                        self.st.hybrid.ankle[i] = AnkleMode::HeelOff {
                            delta_off: delta,
                            tau_off: mode.torque(delta, a.k_a, a.k_b),
                        };
                    }
                }
                if new == FootContact::Air {
                    self.reset_foot(leg);
                }
            }
        }
    }

    /// The paper's force check after an impact or release: release the unilateral constraint
    /// with the most negative force (or a knee stop pulling) until none is left, then check
    /// that the released ones do not accelerate into the ground.
    fn settle(&mut self) -> Result<Vec<String>, ModelError> {
        let w = &self.sim.walker;
        let mut released: Vec<Unilateral> = Vec::new();
        let mut names = Vec::new();
        for _ in 0..8 {
            let h = self.st.hybrid;
            let set = h.constraints(w)?;
            let tq = ankle_torques(w, &h, &self.st.q, self.sim.hip_torque(&h));
            w.kkt_solve_into(
                &self.st.q,
                &self.st.qd,
                &tq,
                &set,
                Stabilization::default(),
                &mut self.ws,
            )?;
            match worst_unilateral(&h, &set, self.ws.multipliers(), self.sim.tol_force) {
                Some(u) => {
                    released.push(u);
                    names.push(unilateral_name(u));
                    self.apply_release(u);
                }
                None => break,
            }
        }
        if !released.is_empty() {
            // Complementarity: the released points must not accelerate into the ground.
            let qdd = self.ws.solution().to_vec();
            let mut viol: f64 = 0.0;
            for u in &released {
                viol = viol.max(self.release_violation(*u, &qdd, true));
            }
            self.record_violation(viol);
        }
        Ok(names)
    }

    /// How much a released constraint moves (accel = false: velocity `v`, else acceleration
    /// `a`) into the ground / into hyperextension; 0 if it does not.
    fn release_violation(&self, u: Unilateral, v: &[f64], accel: bool) -> f64 {
        let w = &self.sim.walker;
        let c = w.coords();
        match u {
            Unilateral::Knee => {
                let i2s = c.theta2s.unwrap_or(c.theta2);
                (v[i2s] - v[c.theta2]).max(0.0)
            }
            Unilateral::Contact(leg, pt) => {
                let p = pt.point(leg);
                let Ok(jac) = w.jacobian(p, &self.st.q) else {
                    return 0.0;
                };
                let mut vn = 0.0;
                for &(i, col) in jac.columns() {
                    vn += col[1] * v[i];
                }
                if accel {
                    vn += w
                        .convective(p, &self.st.q, &self.st.qd)
                        .map(|a| a[1])
                        .unwrap_or(0.0);
                }
                (-vn).max(0.0)
            }
        }
    }

    fn record_violation(&mut self, viol: f64) {
        let tol = 1e-8
            * (self.sim.walker.params().gravity * self.sim.walker.params().leg_length)
                .sqrt()
                .max(1.0);
        self.violation = self.violation.max(viol);
        if viol > tol && self.sim.config.sim.strict {
            self.fail(
                FailureKind::Complementarity,
                format!("a released constraint moves into the ground ({viol:.3e})"),
            );
        }
    }

    /// Resolve an impact onto the contacts of `h` (eq. 15 and the impulse rule).
    fn resolve_impact(
        &mut self,
        mut h: HybridState,
        new_point: Option<(Leg, FootPoint)>,
        lock: Option<Leg>,
    ) -> Result<Option<ImpactOutcome>, ModelError> {
        let w = &self.sim.walker;
        let mut released = Vec::new();
        for _ in 0..8 {
            let mut set = h.constraints(w)?;
            if let Some(leg) = lock {
                if h.contact[leg.index()].on_ground() && w.coords().foot(leg).is_some() {
                    let mut list = set.constraints().to_vec();
                    list.push(Constraint::FootLocked(leg));
                    set = ConstraintSet::new(w, &list)?;
                }
            }
            w.impact_solve_into(&self.st.q, &self.st.qd, &set, &mut self.ws)?;
            match worst_unilateral(&h, &set, self.ws.multipliers(), self.sim.tol_impulse) {
                Some(Unilateral::Contact(leg, pt)) if Some((leg, pt)) == new_point => {
                    return Ok(None);
                }
                Some(u) => {
                    released.push(u);
                    match u {
                        Unilateral::Knee => h.knee = KneeState::Free,
                        Unilateral::Contact(leg, pt) => {
                            let toe = w.position(Point::Toe(leg), &self.st.q).unwrap_or([0.0; 2]);
                            h.contact[leg.index()] = release(h.contact[leg.index()], pt, toe);
                        }
                    }
                }
                None => {
                    let qd = self.ws.solution().to_vec();
                    let mut violation: f64 = 0.0;
                    for u in &released {
                        violation = violation.max(self.release_violation(*u, &qd, false));
                    }
                    let impulses = set
                        .row_names()
                        .iter()
                        .cloned()
                        .zip(self.ws.multipliers().iter().copied())
                        .collect();
                    return Ok(Some(ImpactOutcome {
                        hybrid: h,
                        qd,
                        impulses,
                        released,
                        violation,
                    }));
                }
            }
        }
        Err(ModelError::SingularConstraints {
            row: "impulse rule did not settle".into(),
            value: 0.0,
        })
    }

    /// A touchdown of `pt` of `leg`. Returns whether the step ended (foot-strike).
    fn touchdown(&mut self, leg: Leg, pt: FootPoint) -> Result<bool, ModelError> {
        let w = &self.sim.walker;
        let pre = self.st.hybrid;
        let i = leg.index();
        let old = pre.contact[i];
        let at = w.position(pt.point(leg), &self.st.q)?;
        let heel = w
            .position(Point::Heel(leg), &self.st.q)
            .unwrap_or([at[0], 0.0]);
        let from_air = old == FootContact::Air;
        if leg == Leg::Two && from_air {
            // Armed only while the swing ankle is ahead of the stance ankle: a swing foot that
            // comes back to the ground under or behind it (the walker falling back, legs
            // together) is scuffing, not a strike.
            let ahead = w.position(Point::Ankle(Leg::Two), &self.st.q)?[0]
                - w.position(Point::Ankle(Leg::One), &self.st.q)?[0];
            if ahead < ARM_MARGIN * w.params().leg_length {
                self.st.hybrid.armed = false;
                self.events.push(EventRecord {
                    t: self.rel_t(),
                    kind: format!(
                        "scuff {} (not ahead of the stance ankle)",
                        point_name(leg, pt)
                    ),
                    label: None,
                    impulses: vec![],
                    released: vec![],
                    energy_change: 0.0,
                });
                return Ok(false);
            }
        }
        let mut h = pre;
        h.contact[i] = touch(old, pt, [at[0], 0.0], heel);
        let knees = w.coords().theta2s.is_some();
        // A touchdown with the swing knee flexed is a shank release (a failure) only if it is
        // an impact: the impulse rule may release the new contact again (a foot grazing the
        // ground), which is no impact at all (MODEL.md 6), whatever the knee does.
        let swing_arrives = leg == Leg::Two && from_air && knees;
        let knee_free = swing_arrives && h.knee == KneeState::Free;
        if swing_arrives && h.knee == KneeState::Stop {
            h.knee = KneeState::Latched;
        }
        let other_flat = matches!(h.contact[1 - i], FootContact::Flat { .. });
        let lock = match self.sim.config.sim.arrival_ankle {
            _ if !from_air => None,
            ArrivalAnkle::Rigid => Some(leg),
            ArrivalAnkle::RigidUnlessTrailingFlat if other_flat => None,
            ArrivalAnkle::RigidUnlessTrailingFlat => Some(leg),
            ArrivalAnkle::Spring => None,
        };
        let ke_before = w.kinetic_energy(&self.st.q, &self.st.qd)?;
        let Some(out) = self.resolve_impact(h, Some((leg, pt)), lock)? else {
            self.events.push(EventRecord {
                t: self.rel_t(),
                kind: format!(
                    "touchdown {} (released again: no impact)",
                    point_name(leg, pt)
                ),
                label: None,
                impulses: vec![],
                released: vec![],
                energy_change: 0.0,
            });
            return Ok(false);
        };
        if knee_free {
            self.fail(
                FailureKind::ShankRelease,
                format!("{} struck with the swing knee flexed", point_name(leg, pt)),
            );
            return Ok(false);
        }
        let foot_strike = leg == Leg::Two
            && matches!(
                out.hybrid.contact[1],
                FootContact::Flat { .. } | FootContact::Point { .. }
            );
        let label = impact_label(&pre, leg, pt, foot_strike);
        self.st.qd = out.qd;
        self.st.hybrid = out.hybrid;
        self.contact_log
            .push((point_name(leg, pt), self.rel_t(), true));
        let ke_after = w.kinetic_energy(&self.st.q, &self.st.qd)?;
        self.impacts += ke_after - ke_before;
        if from_air && w.coords().foot(leg).is_some() {
            // The arriving ankle was rigid for the impact; from now on it is a spring (mode 1).
            self.st.hybrid.ankle[i] = AnkleMode::Loading;
        }
        let mut released: Vec<String> = out.released.iter().map(|u| unilateral_name(*u)).collect();
        for u in &out.released {
            if let Unilateral::Contact(l, p) = *u {
                self.contact_log
                    .push((point_name(l, p), self.rel_t(), false));
                if self.st.hybrid.contact[l.index()] == FootContact::Air {
                    self.reset_foot(l);
                } else if pre.contact[l.index()].kind() == ContactKind::Flat && p == FootPoint::Heel
                {
                    let a = w.params().ankle;
                    let mode = self.st.hybrid.ankle[l.index()];
                    let delta = w.ankle_deflection(l, &self.st.q).unwrap_or(0.0);
                    if !matches!(mode, AnkleMode::HeelOff { .. } | AnkleMode::Locked) {
                        self.st.hybrid.ankle[l.index()] = AnkleMode::HeelOff {
                            delta_off: delta,
                            tau_off: mode.torque(delta, a.k_a, a.k_b),
                        };
                    }
                }
            }
        }
        self.record_violation(out.violation);
        self.push_impact(label);
        if foot_strike {
            self.events.push(EventRecord {
                t: self.rel_t(),
                kind: format!("foot-strike {}", point_name(leg, pt)),
                label: Some(label),
                impulses: out.impulses,
                released,
                energy_change: ke_after - ke_before,
            });
            return Ok(true);
        }
        released.extend(self.settle()?);
        if self.stop_at == SectionEvent::HeelStrike
            && leg == Leg::Two
            && from_air
            && pt == FootPoint::Heel
        {
            self.stopped = Some(label);
        }
        self.events.push(EventRecord {
            t: self.rel_t(),
            kind: format!("touchdown {}", point_name(leg, pt)),
            label: Some(label),
            impulses: out.impulses,
            released,
            energy_change: ke_after - ke_before,
        });
        self.relabel();
        Ok(false)
    }

    /// The knee-lock impact C.
    fn knee_lock(&mut self) -> Result<(), ModelError> {
        let w = &self.sim.walker;
        let mut h = self.st.hybrid;
        h.knee = KneeState::Latched;
        let ke_before = w.kinetic_energy(&self.st.q, &self.st.qd)?;
        let out = self
            .resolve_impact(h, None, None)?
            .ok_or(ModelError::SingularConstraints {
                row: "knee lock".into(),
                value: 0.0,
            })?;
        self.st.qd = out.qd;
        self.st.hybrid = out.hybrid;
        let ke_after = w.kinetic_energy(&self.st.q, &self.st.qd)?;
        self.impacts += ke_after - ke_before;
        let mut released = Vec::new();
        for u in &out.released {
            released.push(unilateral_name(*u));
            if let Unilateral::Contact(l, p) = *u {
                self.contact_log
                    .push((point_name(l, p), self.rel_t(), false));
                if self.st.hybrid.contact[l.index()] == FootContact::Air {
                    self.reset_foot(l);
                }
            }
        }
        self.record_violation(out.violation);
        self.push_impact(PaperLabel::C.into());
        if self.sim.config.sim.arming == Arming::KneeLatched && !self.st.hybrid.armed {
            // Under this rule arming waits for the latch; if the ankle is already ahead, the
            // swing foot is armed now.
            let w = &self.sim.walker;
            let ahead = w.position(Point::Ankle(Leg::Two), &self.st.q)?[0]
                - w.position(Point::Ankle(Leg::One), &self.st.q)?[0];
            if ahead >= ARM_MARGIN * w.params().leg_length {
                self.st.hybrid.armed = true;
            }
        }
        released.extend(self.settle()?);
        self.events.push(EventRecord {
            t: self.rel_t(),
            kind: "knee-lock".into(),
            label: Some(PaperLabel::C.into()),
            impulses: out.impulses,
            released,
            energy_change: ke_after - ke_before,
        });
        self.relabel();
        if self.stop_at == SectionEvent::KneeLock {
            self.stopped = Some(PaperLabel::C.into());
        }
        Ok(())
    }

    /// The leg swap at foot-strike (MODEL.md 6): leg 2 becomes the rigid stance leg, leg 1 the
    /// swing leg with its knee on the stop; feet and ankle modes go with their legs.
    fn swap(&mut self) {
        let c = *self.sim.walker.coords();
        for v in [&mut self.st.q, &mut self.st.qd] {
            let (t1, t2) = (v[c.theta1], v[c.theta2]);
            v[c.theta1] = t2;
            v[c.theta2] = t1;
            if let Some(i) = c.theta2s {
                v[i] = t1;
            }
            if let (Some(a), Some(b)) = (c.theta1f, c.theta2f) {
                v.swap(a, b);
            }
        }
        let h = &mut self.st.hybrid;
        h.contact.swap(0, 1);
        h.ankle.swap(0, 1);
        h.knee = KneeState::Stop;
        h.armed = false;
    }

    fn project(&mut self) -> Result<(), ModelError> {
        let w = &self.sim.walker;
        let set = self.st.hybrid.constraints(w)?;
        w.project_positions(&set, &mut self.st.q, 1e-12, 10, &mut self.ws)?;
        w.project_velocities(&set, &self.st.q, &mut self.st.qd, &mut self.ws)?;
        Ok(())
    }

    fn observe(&mut self, sys: &mut PhaseSystem<'_>, y: &[f64]) {
        // Friction needed and scuffing, at the integrator's accepted steps.
        let w = &self.sim.walker;
        let n = w.dof();
        let (q, qd) = (&y[..n], &y[n..2 * n]);
        let h = self.st.hybrid;
        for leg in [Leg::One, Leg::Two] {
            if h.contact[leg.index()] == FootContact::Air {
                let pts: &[Point] = if w.params().topology.feet == FeetKind::Flat {
                    &[Point::Heel(leg), Point::Toe(leg)]
                } else {
                    &[Point::Foot(leg)]
                };
                for &p in pts {
                    let y = height(w, p, q);
                    if y < 0.0 {
                        self.scuff = self.scuff.max(-y);
                    }
                }
            }
        }
        let _ = qd;
        if sys.solve_at(y).is_err() {
            return;
        }
        let set = &sys.set;
        let lam = sys.ws.multipliers();
        for leg in [Leg::One, Leg::Two] {
            let contact = h.contact[leg.index()];
            let tangential_pt = match contact {
                FootContact::Flat { .. } | FootContact::Heel { .. } => FootPoint::Heel,
                FootContact::Toe { .. } => FootPoint::Toe,
                FootContact::Point { .. } => FootPoint::Point,
                FootContact::Air => continue,
            };
            let ft = set
                .row(&format!("{}.tangential", point_name(leg, tangential_pt)))
                .map(|r| lam[r])
                .unwrap_or(0.0);
            let fn_: f64 = contact_points(contact)
                .iter()
                .filter_map(|p| set.row(&normal_row(*p, leg)).map(|r| lam[r]))
                .sum();
            if fn_ > self.sim.tol_force {
                self.friction = self.friction.max(ft.abs() / fn_);
            }
        }
    }

    fn sample(
        &mut self,
        solver: &mut Solver,
        sys: &mut PhaseSystem<'_>,
        next: &mut f64,
        out: &mut Vec<Sample>,
    ) {
        if *next <= solver.t() && solver.prepare_dense(sys).is_err() {
            return;
        }
        let dt = self.sim.config.sim.sample_dt;
        let w = &self.sim.walker;
        let n = w.dof();
        let mut y = vec![0.0; 2 * n + NW];
        while *next <= solver.t() {
            if solver.dense(*next, &mut y).is_err() {
                break;
            }
            let h = self.st.hybrid;
            let mut forces = Vec::new();
            if let Ok(set) = h.constraints(w) {
                let tq = ankle_torques(w, &h, &y[..n], self.sim.hip_torque(&h));
                if w.kkt_solve_into(
                    &y[..n],
                    &y[n..2 * n],
                    &tq,
                    &set,
                    Stabilization::default(),
                    &mut self.ws,
                )
                .is_ok()
                {
                    forces = set
                        .row_names()
                        .iter()
                        .cloned()
                        .zip(self.ws.multipliers().iter().copied())
                        .collect();
                }
            }
            out.push(Sample {
                t: *next,
                step: self.index,
                q: y[..n].to_vec(),
                qd: y[n..2 * n].to_vec(),
                label: h.label(w),
                forces,
            });
            *next += dt;
        }
    }

    /// Integrate phase after phase until foot-strike or a failure, with one solver for every
    /// phase (reset at each event, its buffers kept): `solver`, built from `sim` if it is
    /// `None`.
    fn run(
        &mut self,
        samples: Option<&mut Vec<Sample>>,
        solver: &mut Option<Solver>,
    ) -> Option<FullState> {
        if solver.is_none() {
            // The work bound of a step is MAX_INTEGRATOR_STEPS accepted steps (counted by the
            // observer, across phases); the solver's own attempt budget per phase lies above it.
            let opts = SolverOptions {
                max_steps: 4 * MAX_INTEGRATOR_STEPS,
                ..SolverOptions::from(&self.sim.config.sim)
            };
            match Solver::new(&opts) {
                Ok(s) => *solver = Some(s),
                Err(e) => {
                    self.fail(FailureKind::Numerical, e.to_string());
                    return None;
                }
            }
        }
        let s = solver.as_mut()?;
        self.phases(s, samples)
    }

    /// The phase loop of [`StepRun::run`].
    fn phases(
        &mut self,
        solver: &mut Solver,
        mut samples: Option<&mut Vec<Sample>>,
    ) -> Option<FullState> {
        let sim = self.sim;
        let n = sim.walker.dof();
        let o = sim.config.sim;
        let mut next_sample = self.st.t;
        // Accepted integrator steps in this step of the walker (all phases).
        let mut integrator_steps = 0usize;
        match self.settle() {
            Ok(released) if !released.is_empty() => self.events.push(EventRecord {
                t: 0.0,
                kind: "start: force check".into(),
                label: None,
                impulses: vec![],
                released,
                energy_change: 0.0,
            }),
            Ok(_) => {}
            Err(e) => {
                self.fail(FailureKind::Numerical, e.to_string());
                return None;
            }
        }
        self.relabel();
        let t_max = self.t0 + o.max_step_time;
        let mut n_events = 0usize;
        loop {
            if self.failure.is_some() {
                return None;
            }
            if !self.st.hybrid.contact.iter().any(|c| c.on_ground()) {
                self.fail(FailureKind::Running, "no ground contact left");
                return None;
            }
            let mut sys = match sim.phase_system(&self.st.hybrid) {
                Ok(s) => s,
                Err(e) => {
                    self.fail(FailureKind::Numerical, e.to_string());
                    return None;
                }
            };
            let mut y = Vec::with_capacity(2 * n + NW);
            y.extend_from_slice(&self.st.q);
            y.extend_from_slice(&self.st.qd);
            y.extend_from_slice(&self.w);
            let before = solver.stats().rhs_evals;
            if let Err(e) = solver.reset(&mut sys, self.st.t, &y) {
                let detail = sys
                    .error
                    .take()
                    .map_or_else(|| e.to_string(), |m| m.to_string());
                self.fail(FailureKind::Numerical, detail);
                return None;
            }
            let mut watch = Watch {
                run: &mut *self,
                samples: samples.as_deref_mut(),
                next_sample: &mut next_sample,
                steps: &mut integrator_steps,
            };
            let event = match solver.advance(&mut sys, t_max, &mut watch) {
                Ok(Advance::Event(e)) => Some(e),
                Ok(Advance::StopTime) => None,
                Ok(Advance::Interrupted) => {
                    self.st.t = solver.t();
                    self.fail(
                        FailureKind::Numerical,
                        format!(
                            "over {MAX_INTEGRATOR_STEPS} integrator steps in one step \
                             (a stiff walker: a spring or damper too strong for its \
                             masses?)"
                        ),
                    );
                    return None;
                }
                Err(e) => {
                    let detail = sys
                        .error
                        .take()
                        .map_or_else(|| e.to_string(), |m| m.to_string());
                    self.st.t = solver.t();
                    self.fail(FailureKind::Numerical, detail);
                    return None;
                }
            };
            self.rhs_evals += solver.stats().rhs_evals - before;
            let y_end = solver.y().to_vec();
            if let Some(s) = samples.as_deref_mut() {
                self.sample(solver, &mut sys, &mut next_sample, s);
            }
            self.st.t = solver.t();
            self.st.q.copy_from_slice(&y_end[..n]);
            self.st.qd.copy_from_slice(&y_end[n..2 * n]);
            self.w.copy_from_slice(&y_end[2 * n..]);
            let Some(e) = event else {
                self.fail(
                    FailureKind::StepTime,
                    format!("no foot-strike within {} s", o.max_step_time),
                );
                return None;
            };
            n_events += 1;
            if n_events > o.max_events {
                self.fail(
                    FailureKind::TooManyEvents,
                    format!("more than {} events in one step", o.max_events),
                );
                return None;
            }
            if let Err(err) = self.project() {
                self.fail(FailureKind::Numerical, err.to_string());
                return None;
            }
            self.observe(&mut sys, &y_end);
            let kind = sys.kinds[e.guard];
            let ended = match self.handle(kind) {
                Ok(ended) => ended,
                Err(err) => {
                    self.fail(FailureKind::Numerical, err.to_string());
                    return None;
                }
            };
            if ended {
                return self.end_step();
            }
            if self.stopped.is_some() && self.failure.is_none() {
                // The section event of `step_to`: stop here, no leg swap.
                return Some(self.st.clone());
            }
        }
    }

    /// Handle one guard crossing; returns whether the step ended.
    fn handle(&mut self, kind: GuardKind) -> Result<bool, ModelError> {
        let w = &self.sim.walker;
        match kind {
            GuardKind::Release { leg, point, .. } => {
                self.apply_release(Unilateral::Contact(leg, point));
                let mut released = vec![point_name(leg, point)];
                released.extend(self.settle()?);
                self.events.push(EventRecord {
                    t: self.rel_t(),
                    kind: format!("release {}", point_name(leg, point)),
                    label: None,
                    impulses: vec![],
                    released,
                    energy_change: 0.0,
                });
                self.relabel();
            }
            GuardKind::KneeRelease { .. } => {
                self.apply_release(Unilateral::Knee);
                let mut released = vec!["knee2".to_string()];
                released.extend(self.settle()?);
                self.events.push(EventRecord {
                    t: self.rel_t(),
                    kind: "knee-release".into(),
                    label: None,
                    impulses: vec![],
                    released,
                    energy_change: 0.0,
                });
                self.relabel();
            }
            GuardKind::KneeLock => self.knee_lock()?,
            GuardKind::Touchdown { leg, point } => {
                if self.touchdown(leg, point)? {
                    return Ok(true);
                }
            }
            GuardKind::Arm => {
                self.st.hybrid.armed = true;
                self.events.push(EventRecord {
                    t: self.rel_t(),
                    kind: "arm".into(),
                    label: None,
                    impulses: vec![],
                    released: vec![],
                    energy_change: 0.0,
                });
            }
            GuardKind::AnkleSwitch { leg } => {
                self.st.hybrid.ankle[leg.index()] = AnkleMode::Stiff;
                self.events.push(EventRecord {
                    t: self.rel_t(),
                    kind: format!("ankle-mode2 foot{}", leg.number()),
                    label: None,
                    impulses: vec![],
                    released: vec![],
                    energy_change: 0.0,
                });
            }
            GuardKind::Fall { leg, .. } => {
                let th = self.st.q[w.coords().thigh(leg)];
                self.fail(
                    FailureKind::Fall,
                    format!("leg {} angle {th:.3} rad", leg.number()),
                );
            }
            GuardKind::Stopped => self.fail(FailureKind::Stopped, "kinetic energy vanished"),
        }
        Ok(false)
    }

    fn end_step(&mut self) -> Option<FullState> {
        let w = &self.sim.walker;
        let x1 = height_x(w, Point::Ankle(Leg::Two), &self.st.q);
        self.step_length = (x1 - self.x0) / w.params().leg_length;
        self.end_energy = self.sim.energy(&self.st.q, &self.st.qd).ok();
        self.swap();
        let mut next = self.st.clone();
        let (_, z) = section_from_state(w, &next);
        self.section = Some(z);
        next.hybrid.ankle[0] = if w.params().topology.feet == FeetKind::Flat {
            AnkleMode::Loading
        } else {
            AnkleMode::Locked
        };
        Some(next)
    }

    fn finish(mut self) -> StepRecord {
        self.close_phase();
        let sim = self.sim;
        let p = sim.walker.params();
        let step_time = self.st.t - self.t0;
        let (k1, p1, s1) = self
            .end_energy
            .or_else(|| sim.energy(&self.st.q, &self.st.qd).ok())
            .unwrap_or((f64::NAN, f64::NAN, f64::NAN));
        let (k0, p0, s0) = self.e0;
        let ledger = {
            let mut l = Ledger {
                d_kinetic: k1 - k0,
                d_potential: p1 - p0,
                d_spring: s1 - s0,
                w_hip: self.w[W_HIP],
                w_ankle: [self.w[W_ANKLE], self.w[W_ANKLE + 1]],
                w_damping: self.w[W_DAMP],
                impacts: self.impacts,
                foot_resets: self.resets,
                residual: 0.0,
            };
            l.residual = l.d_kinetic + l.d_potential + l.d_spring
                - (l.w_hip + l.w_ankle[0] + l.w_ankle[1] + l.w_damping + l.impacts + l.foot_resets);
            l
        };
        let e_hip = self.w[W_HIP_ABS];
        let e_ankle = self.w[W_ANKLE] + self.w[W_ANKLE + 1];
        let d = if self.step_length.is_finite() {
            self.step_length * p.leg_length
        } else {
            0.0
        };
        let m = p.total_point_mass();
        let failed = self.failure.is_some();
        let specific_resistance = if d.abs() > 0.0 && !failed {
            Some((e_hip + e_ankle) / (m * p.gravity * d))
        } else {
            None
        };
        let threshold = sim.config.sim.chatter_fraction * step_time;
        let chatter = chatter(&self.contact_log, threshold);
        let gait = classify(&self.phases, threshold);
        let sequence = sequence_text(&self.phases);
        StepRecord {
            index: self.index,
            t_start: self.t0,
            sequence,
            phases: self.phases,
            events: self.events,
            step_length: (!failed && self.step_length.is_finite()).then_some(self.step_length),
            step_time,
            velocity: (!failed && self.step_length.is_finite())
                .then(|| self.step_length / step_time),
            e_hip,
            e_ankle,
            specific_resistance,
            ledger,
            energy_scale: sim.energy_scale,
            max_friction_ratio: self.friction,
            max_scuff_depth: self.scuff,
            complementarity_violation: self.violation,
            chatter,
            gait,
            failure: self.failure,
            section: self.section,
            stopped_at: self.stopped,
            rhs_evals: self.rhs_evals,
        }
    }
}

/// Contacts made and lost (or lost and made again) within `threshold` seconds.
fn chatter(log: &[(String, f64, bool)], threshold: f64) -> Chatter {
    let mut c = Chatter::default();
    for (k, (name, t, _)) in log.iter().enumerate() {
        if let Some((_, t2, _)) = log[k + 1..].iter().find(|(n2, _, _)| n2 == name) {
            let dt = t2 - t;
            if dt < threshold {
                c.count += 1;
                c.duration += dt;
            }
        }
    }
    c
}

fn unilateral_name(u: Unilateral) -> String {
    match u {
        Unilateral::Knee => "knee2".into(),
        Unilateral::Contact(leg, pt) => point_name(leg, pt),
    }
}

/// The unilateral constraint with the most negative normal multiplier below `-tol` (or the
/// knee stop's multiplier above `tol`: a stop that would have to pull).
fn worst_unilateral(
    h: &HybridState,
    set: &ConstraintSet,
    lam: &[f64],
    tol: f64,
) -> Option<Unilateral> {
    let mut worst: Option<(Unilateral, f64)> = None;
    let mut consider = |u: Unilateral, v: f64| {
        if v < -tol && worst.is_none_or(|(_, w)| v < w) {
            worst = Some((u, v));
        }
    };
    for leg in [Leg::One, Leg::Two] {
        for &pt in contact_points(h.contact[leg.index()]) {
            if let Some(r) = set.row(&normal_row(pt, leg)) {
                consider(Unilateral::Contact(leg, pt), lam[r]);
            }
        }
    }
    if h.knee == KneeState::Stop {
        if let Some(r) = set.row("knee2.lock") {
            consider(Unilateral::Knee, -lam[r]);
        }
    }
    worst.map(|(u, _)| u)
}

/// The label of an impact (MODEL.md 6): C, F, G, K, L, M, or a descriptive one.
fn impact_label(pre: &HybridState, leg: Leg, pt: FootPoint, foot_strike: bool) -> PhaseLabel {
    let trailing = pre.contact[0].kind();
    let old = pre.contact[leg.index()].kind();
    if leg == Leg::Two && foot_strike && old != ContactKind::Air {
        match trailing {
            ContactKind::Flat => return PaperLabel::K.into(),
            ContactKind::Toe => return PaperLabel::L.into(),
            ContactKind::Air => return PaperLabel::M.into(),
            _ => {}
        }
    }
    if leg == Leg::Two && old == ContactKind::Air && pt == FootPoint::Heel {
        match trailing {
            ContactKind::Flat => return PaperLabel::F.into(),
            ContactKind::Toe => return PaperLabel::G.into(),
            _ => {}
        }
    }
    PhaseLabel::Touchdown(pt.point(leg))
}
