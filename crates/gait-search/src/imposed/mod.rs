//! The walker with its phase sequence imposed (issue 12, items 2 and 5): the [`Segments`] of a
//! [`SequenceSpec`] for [`crate::shooting::solve`], built from the engine's
//! own pieces - the phase system of each segment ([`PhaseSystem`], eq. 11), the impact solve
//! with the post-impact contact set imposed ([`resolve_impact`] with
//! [`PostImpactSet::Imposed`], eq. 15), releases, foot resets and the leg swap as the free
//! engine does them (MODEL.md 6).
//!
//! A segment's start state is `x = (q, qdot, m)`: the full coordinates and velocities, and,
//! for flat feet, each ankle's heel-off memory `m = (delta_off_1, tau_off_1, delta_off_2,
//! tau_off_2)` (MODEL.md 4 item 3; zero unless that ankle is in mode 3). Each shot first
//! projects `x` onto the segment's constraints (the contacts anchored on the ground where
//! `x` puts them), so the directions off them are contracted and the Newton matrix stays
//! regular; then it flows for the segment's duration. Of the free engine's events inside a
//! segment only the ankle's switch to mode 2 is watched, and applied as the engine applies
//! it; the others (arming, a touchdown or release a little early) are not the sequence's. At the end the state is projected as the engine does after every event,
//! and the guard of the segment's transition is returned, scaled: a contact force or the knee
//! stop's reaction over `M g` (`M g l`), a height over `l`, the knee angle in rad.
//!
//! With a heel pad (`sim.heel_pad`, MODEL.md 6b variant 5) each heel-strike of the swing heel
//! from the air is a pad phase ([`SequenceSpec::with_heel_pad`]): the segment before it ends
//! at the pad contact (the heel's height, no impulse), the pad phase runs with the pad's force
//! on the heel until the heel's speed falls through the pad's `settle_speed` (its guard, over
//! `sqrt(g l)`), and its transition is the heel-strike itself: the heel put on the ground and
//! the rigid impact of the velocity left, as the free engine hands over (`step/pad.rs`). The
//! pad's parts of the walker are in `pad.rs`.
//!
//! The discrete ankle modes at each segment start (mode 1, mode 2, heel-off, locked) are a
//! plan derived by shooting the segments in order ([`ImposedWalker::derive_plan`]), like the
//! contacts an imposed part of the orbit; [`solve_imposed`] re-derives it from the solution and
//! solves again if it changed.

use biped_model::{Leg, ModelError, Point, RowId, Walker, Workspace};
use contact_phases::hybrid::release;
use contact_phases::impact::{
    apply_released, arrival, release_unilateral, resolve_impact, swap_legs, ImpactOptions,
    PostImpactSet, Unilateral,
};
use contact_phases::sequence::{ImpactKind, Released, SequenceSpec, Transition};
use contact_phases::ImpulseRule;
use contact_phases::{
    AnkleMode, ContactKind, FootContact, FullState, GuardKind, HipSchedule, HybridState, KneeState,
    PaperLabel, PhaseSystem, Simulator,
};
use integrators::{Advance, Solver, SolverOptions, Stepper};

use crate::shooting::{self, Orbit, Segments, Shooting, ShootingError, ShootingOptions};

/// Why a shot of an imposed segment failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ImposedError {
    /// The mechanics (a singular constraint set, a point the walker does not have, ...).
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The integration.
    #[error(transparent)]
    Integrator(#[from] integrators::Error),
    /// A free configuration path could not be set to the value tried.
    #[error(transparent)]
    Param(#[from] crate::params::ParamError),
    /// The configuration with the free paths set is not a valid walker.
    #[error(transparent)]
    Phase(#[from] contact_phases::PhaseError),
    /// The integrator's step budget ran out inside segment `segment`.
    #[error("segment {segment}: the integrator's step budget ran out")]
    Interrupted {
        /// The segment (0-based).
        segment: usize,
    },
    /// The free engine's step used to build a guess did not follow the sequence.
    #[error("the guess step did not follow the sequence: {reason}")]
    Guess {
        /// What differed.
        reason: &'static str,
    },
    /// A saltation matrix or guard gradient of the sensitivities (a graze of the ankle
    /// switch, ...).
    #[error(transparent)]
    Sensitivity(#[from] contact_phases::reset_jacobian::ResetJacobianError),
    /// The guided flow ([`ImposedWalker::guided`]) could not follow segment `segment`.
    #[error("guided flow, segment {segment} ({label}): {reason}")]
    Guided {
        /// The segment (0-based).
        segment: usize,
        /// Its label.
        label: contact_phases::PhaseLabel,
        /// Why.
        reason: GuidedStop,
    },
    /// An option out of its range (named, with the value and the range).
    #[error("invalid option {name} = {value}: {reason}")]
    InvalidOption {
        /// The option.
        name: &'static str,
        /// Its value.
        value: f64,
        /// The range it must lie in.
        reason: &'static str,
    },
}

/// Why the guided flow stopped in a segment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum GuidedStop {
    /// Its transition's guard did not cross zero (in its direction, armed) within `t_max`.
    #[error("its transition's guard never crosses zero")]
    NoCrossing,
    /// A shot failed (the integration or the constraints) before the crossing was found.
    #[error("a shot failed before its transition")]
    ShotFailed,
}

/// The seven-link walker (or any walker of the engine) with a phase sequence imposed.
pub struct ImposedWalker {
    sim: Simulator,
    spec: SequenceSpec,
    free: Vec<PaperLabel>,
    /// Free configuration paths other than hip torques (after the torques in `Orbit::p`).
    free_paths: Vec<String>,
    plan: Vec<[AnkleMode; 2]>,
    /// Free parameters held (index into `Orbit::p`, value): extra equations `p_i - v = 0`.
    pinned: Vec<(usize, f64)>,
    /// Targets of the orbit (extra equations).
    targets: Vec<(Target, f64)>,
}

mod best;
mod continuation;
mod guess;
mod linearized;
mod margin;
mod pad;
pub(crate) mod survey;
mod target;
pub use best::{best_margin, BestMargin, BestMarginError, BestMarginOptions};
pub use continuation::{
    continue_margin, MarginBranch, MarginBranchEnd, MarginContinuationError,
    MarginContinuationSpec, MarginPoint,
};
pub use guess::{PAD_SCAN_HORIZON, PAD_SCAN_STEP};
pub use margin::{MarginEntry, MarginOptions, Margins, Quantity};
pub use survey::{free_step_start, survey, Survey, SurveyOptions};
pub use target::{march_targets, Target, TargetMarch, TargetMarchEnd, TargetMarchOptions};

/// A segment's phase system (or its variational extension, [`linearized`]) with only the
/// guards a shot acts on (the ankle's switch to mode 2): the free engine's other events would
/// restart the integrator at points that move with the unknowns, and make the residual jump by
/// the event location's tolerance.
struct Flow<S> {
    sys: S,
    keep: Vec<usize>,
    guards: Vec<integrators::Guard>,
    buf: Vec<f64>,
}

/// What [`Flow`] needs of its system: the kinds of its guards.
trait GuardKinds: integrators::System {
    fn guard_kinds(&self) -> &[GuardKind];
}

impl GuardKinds for PhaseSystem<'_> {
    fn guard_kinds(&self) -> &[GuardKind] {
        PhaseSystem::guard_kinds(self)
    }
}

impl GuardKinds for contact_phases::variational::VariationalPhase<'_> {
    fn guard_kinds(&self) -> &[GuardKind] {
        self.phase().guard_kinds()
    }
}

impl<S: GuardKinds> Flow<S> {
    fn new(sys: S) -> Self {
        let keep: Vec<usize> = sys
            .guard_kinds()
            .iter()
            .enumerate()
            .filter(|(_, k)| matches!(k, GuardKind::AnkleSwitch { .. }))
            .map(|(i, _)| i)
            .collect();
        let all = integrators::System::guards(&sys);
        let guards = keep.iter().map(|&i| all[i]).collect();
        let buf = vec![0.0; all.len()];
        Flow {
            sys,
            keep,
            guards,
            buf,
        }
    }

    /// The kind of kept guard `k`.
    fn kind(&self, k: usize) -> GuardKind {
        self.sys.guard_kinds()[self.keep[k]]
    }
}

impl<S: GuardKinds> integrators::System for Flow<S> {
    fn dim(&self) -> usize {
        self.sys.dim()
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
        self.sys.rhs(t, y, dy);
    }
    fn guards(&self) -> &[integrators::Guard] {
        &self.guards
    }
    fn eval_guards(&mut self, t: f64, y: &[f64], g: &mut [f64]) {
        self.sys.eval_sampled_guards(t, y, &mut self.buf);
        for (gk, &i) in g.iter_mut().zip(&self.keep) {
            *gk = self.buf[i];
        }
    }
    fn eval_sampled_guards(&mut self, t: f64, y: &[f64], g: &mut [f64]) {
        self.eval_guards(t, y, g);
    }
}

/// What a shot gives: the guard value, the state after the transition.
struct ShotEnd {
    guard: f64,
    next: FullState,
    /// The swing (leading) ankle's x at the end of the flow, before the transition, m.
    lead_x: f64,
}

/// What a traced shot records for the admissibility margins.
#[derive(Debug, Default)]
struct Trace {
    /// Samples along the flow at `T k / N`, `k = 0..=N`: the time and the state (its hybrid
    /// part with the ankle modes of that instant).
    samples: Vec<(f64, FullState)>,
    /// The impact at the end, if the transition is one.
    impact: Option<TracedImpact>,
    /// At a pad contact: the swing heel's impulse in the rigid heel-strike the pad replaces
    /// (the free engine puts the heel on its pad only where that impulse pushes; where it
    /// pulls, the touchdown is a graze).
    pad_impulse: Option<f64>,
}

/// An impact of a traced shot.
#[derive(Debug)]
struct TracedImpact {
    /// The impulses by row.
    impulses: Vec<(RowId, f64)>,
    /// The post-impact state (before any swap).
    post: FullState,
    /// The constraints let go in the impulse.
    released: Vec<Unilateral>,
    /// Each of those with its impulse in the solve that still holds it (the post-impact set
    /// plus it and the ones let go after it, in the sequence's order), in the paper rule's
    /// sign (a contact's normal impulse, the knee stop's `-lambda`): the rule lets it go only
    /// if that is negative.
    held: Vec<(Unilateral, f64)>,
}

impl ImposedWalker {
    /// The walker of `sim` with the sequence `spec` imposed, and the hip torques of the labels
    /// `free` as free parameters (in that order). The ankle plan starts with the section's
    /// modes (the stance ankle in mode 1, the swing ankle locked) until
    /// [`ImposedWalker::derive_plan`]. With a heel pad (`sim.heel_pad`) the swing heel's
    /// heel-strikes from the air become pad phases, as in the free engine
    /// ([`SequenceSpec::with_heel_pad`]).
    pub fn new(sim: Simulator, spec: SequenceSpec, free: Vec<PaperLabel>) -> Self {
        let spec = match sim.config().sim.heel_pad {
            Some(_) => spec.with_heel_pad(),
            None => spec,
        };
        let flat = sim.walker().coords().foot(Leg::One).is_some();
        let start = if flat {
            [AnkleMode::Loading, AnkleMode::Locked]
        } else {
            [AnkleMode::Locked; 2]
        };
        let plan = vec![start; spec.segments.len()];
        ImposedWalker {
            sim,
            spec,
            free,
            free_paths: Vec::new(),
            plan,
            pinned: Vec::new(),
            targets: Vec::new(),
        }
    }

    /// The simulator.
    pub fn simulator(&self) -> &Simulator {
        &self.sim
    }

    /// The imposed sequence.
    pub fn spec(&self) -> &SequenceSpec {
        &self.spec
    }

    /// The labels whose hip torques are free parameters, in the order of `Orbit::p`.
    pub fn free_labels(&self) -> &[PaperLabel] {
        &self.free
    }

    /// Free configuration paths besides the hip torques (`ankle.k_a`, `walker.total_mass`,
    /// ...), after the torques in `Orbit::p`. A shot then builds the walker of its values
    /// (validated: a value the configuration refuses fails the shot, and the solver damps).
    pub fn with_free_paths(mut self, paths: Vec<String>) -> Self {
        self.free_paths = paths;
        self
    }

    /// The free configuration paths besides the hip torques.
    pub fn free_paths(&self) -> &[String] {
        &self.free_paths
    }

    /// The simulator of the free values `p`: this one, or one built with the free paths set.
    fn sim_at(&self, p: &[f64]) -> Result<std::borrow::Cow<'_, Simulator>, ImposedError> {
        if self.free_paths.is_empty() {
            return Ok(std::borrow::Cow::Borrowed(&self.sim));
        }
        let mut cfg = self.sim.config().clone();
        let values: Vec<(String, f64)> = self
            .free_paths
            .iter()
            .cloned()
            .zip(p[self.free.len()..].iter().copied())
            .collect();
        crate::params::set_many(&mut cfg, &values)?;
        Ok(std::borrow::Cow::Owned(Simulator::new(cfg)?))
    }

    /// Impose targets on the orbit (each an extra equation; replaces earlier ones). A step
    /// length or velocity target costs one more shot of the last segment per evaluation.
    pub fn set_targets(&mut self, targets: Vec<(Target, f64)>) {
        self.targets = targets;
    }

    /// The step length of `orbit`, leg lengths: the leading ankle's x at the foot-strike less
    /// the stance ankle's at the section (as the free engine's step record measures it).
    pub fn step_length(&self, orbit: &Orbit) -> Result<f64, ImposedError> {
        let simc = self.sim_at(&orbit.p)?;
        let w = simc.walker();
        let last = self.spec.segments.len() - 1;
        let end = self.shot(last, &orbit.x[last], orbit.t[last], &orbit.p, false, None)?;
        let s0 = self.state(w, 0, &orbit.x[0])?;
        let x0 = w.position(Point::Ankle(Leg::One), &s0.q)?[0];
        Ok((end.lead_x - x0) / w.params().leg_length)
    }

    /// Hold the free parameters (torques, then paths) at `values` (one extra equation each:
    /// the system is square again and its orbit a function of them), or let them go (`None`).
    pub fn pin(&mut self, values: Option<Vec<f64>>) {
        match values {
            Some(v) => self.pin_except(&v, &[]),
            None => self.pinned.clear(),
        }
    }

    /// Hold every free parameter at `values` but those of `solved` (indices into
    /// `Orbit::p`), which the solve determines: with one target per solved parameter the
    /// system is square, the orbit a function of the held ones. `values` of the wrong length
    /// let all go, like `pin(None)`.
    pub fn pin_except(&mut self, values: &[f64], solved: &[usize]) {
        self.pinned = if values.len() == self.free.len() + self.free_paths.len() {
            values
                .iter()
                .enumerate()
                .filter(|(i, _)| !solved.contains(i))
                .map(|(i, v)| (i, *v))
                .collect()
        } else {
            Vec::new()
        };
    }

    /// The targets imposed ([`ImposedWalker::set_targets`]).
    pub fn targets(&self) -> &[(Target, f64)] {
        &self.targets
    }

    /// The value of `target`'s quantity on `orbit` (step time s, step length l, velocity l/s).
    pub fn target_value(&self, orbit: &Orbit, target: Target) -> Result<f64, ImposedError> {
        let length = match target {
            Target::StepTime => 0.0,
            _ => self.step_length(orbit)?,
        };
        Ok(target.of(length, orbit.period()))
    }

    fn walker(&self) -> &Walker {
        self.sim.walker()
    }

    fn flat(&self) -> bool {
        self.walker().coords().foot(Leg::One).is_some()
    }

    /// The hip schedule with the free torques `p` set.
    fn schedule(&self, p: &[f64]) -> HipSchedule {
        let mut s = self.sim.config().hip_torque;
        for (l, v) in self.free.iter().zip(p) {
            match l {
                PaperLabel::A => s.a = *v,
                PaperLabel::B => s.b = *v,
                PaperLabel::D => s.d = *v,
                PaperLabel::E => s.e = *v,
                PaperLabel::H => s.h = *v,
                PaperLabel::I => s.i = *v,
                PaperLabel::J => s.j = *v,
                _ => {}
            }
        }
        s
    }

    /// The start state of segment `i` from its coordinates `x`: the hybrid state of the
    /// segment's shape, the contacts anchored on the ground under their points, the plan's
    /// ankle modes with the heel-off memory of `x`.
    fn state(&self, w: &Walker, i: usize, x: &[f64]) -> Result<FullState, ModelError> {
        let n = w.dof();
        let q = x[..n].to_vec();
        let qd = x[n..2 * n].to_vec();
        let shape = self.spec.segments[i].shape;
        let mut h = shape.hybrid();
        for leg in [Leg::One, Leg::Two] {
            let at = |p: Point| w.position(p, &q).map(|v| [v[0], 0.0]);
            h.contact[leg.index()] = match shape.contacts[leg.index()] {
                ContactKind::Flat => FootContact::Flat {
                    heel: at(Point::Heel(leg))?,
                },
                ContactKind::Heel => FootContact::Heel {
                    at: at(Point::Heel(leg))?,
                },
                ContactKind::Toe => FootContact::Toe {
                    at: at(Point::Toe(leg))?,
                },
                ContactKind::Point => FootContact::Point {
                    at: at(Point::Foot(leg))?,
                },
                ContactKind::Air => FootContact::Air,
            };
            h.ankle[leg.index()] = match self.plan[i][leg.index()] {
                AnkleMode::HeelOff { .. } if self.flat() => AnkleMode::HeelOff {
                    delta_off: x[2 * n + 2 * leg.index()],
                    tau_off: x[2 * n + 2 * leg.index() + 1],
                },
                m => m,
            };
        }
        Ok(FullState {
            t: 0.0,
            q,
            qd,
            hybrid: h,
        })
    }

    /// The coordinates `x` of a state.
    fn coords(&self, s: &FullState, x: &mut [f64]) {
        let n = self.walker().dof();
        x[..n].copy_from_slice(&s.q);
        x[n..2 * n].copy_from_slice(&s.qd);
        if self.flat() {
            for leg in [Leg::One, Leg::Two] {
                let (d, t) = match s.hybrid.ankle[leg.index()] {
                    AnkleMode::HeelOff { delta_off, tau_off } => (delta_off, tau_off),
                    _ => (0.0, 0.0),
                };
                x[2 * n + 2 * leg.index()] = d;
                x[2 * n + 2 * leg.index() + 1] = t;
            }
        }
    }

    /// `s` projected onto segment `i`'s constraints ([`ImposedWalker::constraint_set`]):
    /// positions, then velocities.
    fn project(
        &self,
        w: &Walker,
        i: usize,
        s: &mut FullState,
        ws: &mut Workspace,
    ) -> Result<(), ModelError> {
        let set = self.constraint_set(w, i, &s.hybrid)?;
        w.project_positions(&set, &mut s.q, 1e-12, 10, ws)?;
        w.project_velocities(&set, &s.q, &mut s.qd, ws)?;
        Ok(())
    }

    /// Segment `i`'s flow from `x` over `t` with free torques `p`, sampled at `t k / n`,
    /// `k = 0..=n`: the time, the transition's guard ([`transition_guard`]) and how far the
    /// swing ankle is ahead of the stance ankle, m.
    fn guard_samples(
        &self,
        i: usize,
        x: &[f64],
        t: f64,
        p: &[f64],
        n: usize,
    ) -> Result<Vec<(f64, f64, f64)>, ImposedError> {
        let mut tr = Trace::default();
        self.shot(i, x, t, p, true, Some((&mut tr, n)))?;
        let simc = self.sim_at(p)?;
        let w = simc.walker();
        let schedule = self.schedule(p);
        let mut out = Vec::with_capacity(tr.samples.len());
        for (t, st) in &tr.samples {
            let mut sys = self.system(&simc, i, &st.hybrid, &schedule)?;
            let g = self.guard_at(w, i, st, &mut sys)?;
            let ahead = w.position(Point::Ankle(Leg::Two), &st.q)?[0]
                - w.position(Point::Ankle(Leg::One), &st.q)?[0];
            out.push((*t, g, ahead));
        }
        Ok(out)
    }

    /// Shoot segment `i` from `x` for `t` with free torques `p`; with `start`, what the step's
    /// start lets go is let go after the foot-strike (as the next segment starts).
    fn shot(
        &self,
        i: usize,
        x: &[f64],
        t: f64,
        p: &[f64],
        start: bool,
        mut trace: Option<(&mut Trace, usize)>,
    ) -> Result<ShotEnd, ImposedError> {
        let simc = self.sim_at(p)?;
        let sim: &Simulator = &simc;
        let s = self.start_state(sim.walker(), i, x)?;
        let s = self.flow(
            sim,
            i,
            s,
            t,
            p,
            trace.as_mut().map(|(tr, k)| (&mut **tr, *k)),
        )?;
        self.finish(sim, i, s, t, p, start, trace)
    }

    /// The start of segment `i`'s shot: the state of `x` ([`ImposedWalker::state`]) projected
    /// onto the segment's constraints.
    fn start_state(&self, w: &Walker, i: usize, x: &[f64]) -> Result<FullState, ModelError> {
        let mut ws = Workspace::new();
        let mut s = self.state(w, i, x)?;
        self.project(w, i, &mut s, &mut ws)?;
        Ok(s)
    }

    /// Segment `i`'s flow from `s` for `t` with free torques `p`: the phase system of the
    /// segment, the ankle switch applied, every other event of the free engine passed through.
    /// The state at `t` (not projected), its hybrid part with the ankle modes reached.
    fn flow(
        &self,
        sim: &Simulator,
        i: usize,
        mut s: FullState,
        t: f64,
        p: &[f64],
        mut trace: Option<(&mut Trace, usize)>,
    ) -> Result<FullState, ImposedError> {
        let w = sim.walker();
        let n = w.dof();
        let cfg = sim.config();
        let schedule = self.schedule(p);
        let mut solver = Solver::new(&SolverOptions::from(&cfg.sim))?;
        let mut sys = Flow::new(self.system(sim, i, &s.hybrid, &schedule)?);
        let mut y: Vec<f64> = s.q.iter().chain(&s.qd).copied().collect();
        y.resize(integrators::System::dim(&sys), 0.0);
        solver.reset(&mut sys, 0.0, &y)?;
        // Traced: stop at each sample time.
        let samples = trace.as_ref().map_or(0, |(_, n)| *n);
        let mut k = 0usize;
        if let Some((tr, _)) = trace.as_mut() {
            tr.samples.push((0.0, s.clone()));
        }
        loop {
            let stop = if samples > 0 {
                (t * (k + 1) as f64 / samples as f64).min(t)
            } else {
                t
            };
            let adv = solver.advance(&mut sys, stop, &mut ());
            let adv = match adv {
                Ok(a) => a,
                Err(e) => return Err(sys.sys.take_error().map_or(e.into(), Into::into)),
            };
            match adv {
                Advance::StopTime if samples > 0 && k + 1 < samples => {
                    k += 1;
                    if let Some((tr, _)) = trace.as_mut() {
                        let mut at = s.clone();
                        at.t = solver.t();
                        at.q.copy_from_slice(&solver.y()[..n]);
                        at.qd.copy_from_slice(&solver.y()[n..2 * n]);
                        tr.samples.push((at.t, at));
                    }
                }
                Advance::StopTime => break,
                Advance::Interrupted => return Err(ImposedError::Interrupted { segment: i }),
                Advance::Event(e) => {
                    let now = solver.t();
                    y.copy_from_slice(solver.y());
                    if let GuardKind::AnkleSwitch { leg } = sys.kind(e.guard) {
                        s.hybrid.ankle[leg.index()] = AnkleMode::Stiff;
                        sys = Flow::new(self.system(sim, i, &s.hybrid, &schedule)?);
                    }
                    solver.reset(&mut sys, now, &y)?;
                }
            }
        }
        s.q.copy_from_slice(&solver.y()[..n]);
        s.qd.copy_from_slice(&solver.y()[n..2 * n]);
        Ok(s)
    }

    /// The end of segment `i`'s shot from the state `s` its flow reached at `t`: projected as
    /// the engine does after every event, the transition's guard, the transition itself.
    #[allow(clippy::too_many_arguments)]
    fn finish(
        &self,
        sim: &Simulator,
        i: usize,
        mut s: FullState,
        t: f64,
        p: &[f64],
        start: bool,
        mut trace: Option<(&mut Trace, usize)>,
    ) -> Result<ShotEnd, ImposedError> {
        let w = sim.walker();
        let cfg = sim.config();
        let schedule = self.schedule(p);
        let mut ws = Workspace::new();
        self.project(w, i, &mut s, &mut ws)?;
        if let Some((tr, _)) = trace.as_mut() {
            let mut at = s.clone();
            at.t = t;
            tr.samples.push((t, at));
        }
        let lead_x = w.position(Point::Ankle(Leg::Two), &s.q)?[0];
        // The guard of the transition, scaled.
        let transition = &self.spec.transitions[i];
        let mut sys = self.system(sim, i, &s.hybrid, &schedule)?;
        let guard = self.guard_at(w, i, &s, &mut sys)?;
        // The transition.
        match transition {
            Transition::PadContact => {
                if let Some((tr, _)) = trace.as_mut() {
                    tr.pad_impulse = self.rigid_heel_impulse(sim, i, &s, &mut ws)?;
                }
                if w.coords().theta2s.is_some() {
                    s.hybrid.knee = KneeState::Latched;
                }
                if self.pad(i + 1).is_some_and(|c| c.spring_ankle) {
                    s.hybrid.ankle[1] = AnkleMode::Loading;
                }
            }
            Transition::Release(set) => {
                for r in set {
                    release_unilateral(w, &mut s, Unilateral::from(*r));
                }
            }
            Transition::Impact(imp) => {
                // The hand-over from a pad: the heel put on the ground (its x kept), as the
                // free engine does; the impact then resolves the velocity left.
                let handover = self.spec.on_pad(i);
                if handover {
                    let set = pad::heel_arrival(sim, &s)?.hybrid.constraints(w)?;
                    w.project_positions(&set, &mut s.q, 1e-12, 10, &mut ws)?;
                }
                let pre = s.hybrid;
                let mut h = pre;
                let mut arr = None;
                let (arriving, mut rigid, from_air) = match imp.kind {
                    ImpactKind::KneeLock => {
                        h.knee = KneeState::Latched;
                        (None, None, false)
                    }
                    ImpactKind::Touchdown { leg, point } => {
                        let from_air = pre.contact[leg.index()] == FootContact::Air;
                        let a = arrival(
                            w,
                            &pre,
                            &s.q,
                            leg,
                            point,
                            cfg.sim.arrival_ankle,
                            cfg.sim.heel_strike_knee,
                        )?;
                        h = a.hybrid;
                        let rigid = a.rigid_ankle;
                        arr = Some(a);
                        // At a hand-over nothing arrives: the heel has been in contact.
                        let arriving = (!handover).then_some((leg, point));
                        (arriving, rigid, from_air)
                    }
                };
                let released: Vec<Unilateral> =
                    imp.released.iter().map(|r| Unilateral::from(*r)).collect();
                // Under the new-contact rule (MODEL.md 6b variant 6) the impulse keeps every
                // persisting contact; what the sequence lets go at the impact, the force check
                // right after it releases.
                // A pad's hand-over keeps every contact too: its impulses resolve at most the
                // settling speed, and the force check decides (as in the free engine).
                let new_contact = cfg.sim.impulse_rule == ImpulseRule::NewContact || handover;
                let by_impulse: &[Unilateral] = if new_contact { &[] } else { &released };
                // For the margins: each constraint let go, in the solve that still holds it.
                let mut held = Vec::new();
                if trace.is_some() {
                    let mut hk = h;
                    for u in by_impulse {
                        let rig = rigid.filter(|l| hk.contact[l.index()].on_ground());
                        let opts = ImpactOptions {
                            post: PostImpactSet::Imposed,
                            tol_impulse: 0.0,
                            arriving,
                            rigid_ankle: rig,
                        };
                        if let Some(out) = resolve_impact(w, hk, &s.q, &s.qd, &opts, &mut ws)? {
                            let (row, sign) = match *u {
                                Unilateral::Contact(leg, pt) => (RowId::Normal(pt.point(leg)), 1.0),
                                Unilateral::Knee => (RowId::KneeLock, -1.0),
                            };
                            if let Some((_, v)) = out.impulses.iter().find(|(r, _)| *r == row) {
                                held.push((*u, sign * v));
                            }
                        }
                        let_go(w, &mut hk, &s.q, *u);
                    }
                }
                for u in by_impulse {
                    let_go(w, &mut h, &s.q, *u);
                }
                if rigid.is_some_and(|l| !h.contact[l.index()].on_ground()) {
                    rigid = None;
                }
                let opts = ImpactOptions {
                    post: PostImpactSet::Imposed,
                    tol_impulse: 0.0, // unused: nothing is released by sign
                    arriving,
                    rigid_ankle: rigid,
                };
                let out = resolve_impact(w, h, &s.q, &s.qd, &opts, &mut ws)?.ok_or(
                    ModelError::SingularConstraints {
                        row: "imposed impact".into(),
                        value: 0.0,
                    },
                )?;
                s.qd = out.qd;
                s.hybrid = out.hybrid;
                if let Some((tr, _)) = trace.as_mut() {
                    tr.impact = Some(TracedImpact {
                        impulses: out.impulses.clone(),
                        post: s.clone(),
                        released: by_impulse.to_vec(),
                        held,
                    });
                }
                // Under `heel_strike_knee = "unilateral"` the knee went through the impact on
                // its stop (the trace keeps it there, so the margin checks its impulse's sign);
                // held, it is latched from here.
                if let Some(a) = &arr {
                    a.latch_knee(&mut s.hybrid);
                }
                if let ImpactKind::Touchdown { leg, .. } = imp.kind {
                    if from_air && w.coords().foot(leg).is_some() {
                        s.hybrid.ankle[leg.index()] = AnkleMode::Loading;
                    }
                }
                let touchdown = matches!(imp.kind, ImpactKind::Touchdown { .. });
                if new_contact {
                    for u in &released {
                        release_unilateral(w, &mut s, *u);
                    }
                } else {
                    let mut resets = Vec::new();
                    apply_released(w, &mut s, &pre, &released, touchdown, &mut resets);
                }
                if imp.foot_strike {
                    swap_legs(w, &mut s);
                    s.hybrid.ankle[0] = if self.flat() {
                        AnkleMode::Loading
                    } else {
                        AnkleMode::Locked
                    };
                    sim.reoriginate(&mut s);
                    if start {
                        for r in &self.spec.start_released {
                            release_unilateral(w, &mut s, Unilateral::from(*r));
                        }
                    }
                }
            }
        }
        Ok(ShotEnd {
            guard,
            next: s,
            lead_x,
        })
    }

    /// The ankle plan: each segment's start modes, by shooting the segments of `orbit` in
    /// order from the first segment's modes (mode 1 at the stance foot, the swing foot locked,
    /// unless the plan already holds others), the modes each shot ends with starting the next.
    pub fn derive_plan(&mut self, orbit: &Orbit) -> Result<(), ImposedError> {
        for i in 0..self.spec.segments.len() {
            let end = self.shot(i, &orbit.x[i], orbit.t[i], &orbit.p, true, None)?;
            let j = (i + 1) % self.spec.segments.len();
            if j > 0 {
                self.plan[j] = end.next.hybrid.ankle;
            }
        }
        Ok(())
    }

    /// The start state of segment `i` of `orbit` (its shape's contacts, projected onto them).
    pub fn segment_start(&self, orbit: &Orbit, i: usize) -> Result<FullState, ImposedError> {
        let w = self.walker();
        let x = orbit.x.get(i).ok_or(ImposedError::Guess {
            reason: "no such segment",
        })?;
        let mut s = self.state(w, i, x)?;
        self.project(w, i, &mut s, &mut Workspace::new())?;
        Ok(s)
    }

    /// The state at the section (just after the foot-strike and the swap, before anything the
    /// start lets go) that the last segment of `orbit` leads to: the state the free engine
    /// starts its step from.
    pub fn section_state(&self, orbit: &Orbit) -> Result<FullState, ImposedError> {
        let last = self.spec.segments.len() - 1;
        Ok(self
            .shot(last, &orbit.x[last], orbit.t[last], &orbit.p, false, None)?
            .next)
    }

    /// The kinds of the plan's modes (`locked`, `1`, `2`, `3`), without the heel-off memory.
    fn plan_kinds(&self) -> Vec<[&'static str; 2]> {
        self.plan
            .iter()
            .map(|m| [m[0].name(), m[1].name()])
            .collect()
    }
}

impl Segments for ImposedWalker {
    type Error = ImposedError;

    fn count(&self) -> usize {
        self.spec.segments.len()
    }

    fn dim(&self, _i: usize) -> usize {
        2 * self.walker().dof() + if self.flat() { 4 } else { 0 }
    }

    fn free(&self) -> usize {
        self.free.len() + self.free_paths.len()
    }

    fn extra(&self) -> usize {
        self.pinned.len() + self.targets.len()
    }

    fn extra_residuals(&self, orbit: &Orbit, out: &mut [f64]) -> Result<(), ImposedError> {
        let mut k = 0;
        for &(i, v) in &self.pinned {
            out[k] = orbit.p.get(i).copied().unwrap_or(v) - v;
            k += 1;
        }
        let needs_length = self.targets.iter().any(|(t, _)| *t != Target::StepTime);
        let length = if needs_length {
            self.step_length(orbit)?
        } else {
            0.0
        };
        for (t, v) in &self.targets {
            out[k] = t.of(length, orbit.period()) - v;
            k += 1;
        }
        Ok(())
    }

    fn shoot(
        &self,
        i: usize,
        x: &[f64],
        t: f64,
        p: &[f64],
        next: &mut [f64],
    ) -> Result<f64, ImposedError> {
        let end = self.shot(i, x, t, p, true, None)?;
        self.coords(&end.next, next);
        Ok(end.guard)
    }

    /// The flow's part by the variational equations (the `linearized` module).
    fn shoot_jacobian(
        &self,
        i: usize,
        x: &[f64],
        t: f64,
        p: &[f64],
        jac: &mut [f64],
    ) -> Option<Result<(), ImposedError>> {
        Some(self.shot_jacobian(i, x, t, p).map(|j| {
            let (r, c) = j.shape();
            for a in 0..r.min(jac.len() / c.max(1)) {
                for b in 0..c {
                    jac[a * c + b] = j[(a, b)];
                }
            }
        }))
    }
}

/// `u` let go in the hybrid state `h` at the positions `q` (a foot on two points rolls onto
/// the other).
fn let_go(w: &Walker, h: &mut HybridState, q: &[f64], u: Unilateral) {
    match u {
        Unilateral::Knee => h.knee = KneeState::Free,
        Unilateral::Contact(leg, pt) => {
            let toe = w.position(Point::Toe(leg), q).unwrap_or([0.0; 2]);
            h.contact[leg.index()] = release(h.contact[leg.index()], pt, toe);
        }
    }
}

/// Solve `model` from `guess`: the ankle plan derived from the guess, the orbit solved, the
/// plan derived again from the solution and the orbit solved again while it changes (three
/// rounds at most).
pub fn solve_imposed(
    model: &mut ImposedWalker,
    guess: &Orbit,
    opts: &ShootingOptions,
) -> Result<Shooting<ImposedError>, ShootingError> {
    let mut orbit = guess.clone();
    let mut last = None;
    for _ in 0..3 {
        if let Err(e) = model.derive_plan(&orbit) {
            let _ = e;
            break;
        }
        let before = model.plan_kinds();
        let sol = shooting::solve(&*model, &orbit, opts)?;
        if !sol.converged() {
            return Ok(sol);
        }
        orbit = sol.orbit.clone();
        let ok = model.derive_plan(&orbit).is_ok() && model.plan_kinds() == before;
        last = Some(sol);
        if ok {
            break;
        }
    }
    match last {
        Some(s) => Ok(s),
        None => shooting::solve(&*model, &orbit, opts),
    }
}

/// The guard of `transition` at `s` (the end of its segment's flow, `sys` the segment's
/// phase system at that instant), scaled: a released point's normal force over `M g`, the
/// knee stop's multiplier over `M g l` (the negative of its reaction), the knee angle
/// `theta2s - theta2` for the knee lock, the arriving point's height over `l`.
fn transition_guard(
    w: &Walker,
    transition: &Transition,
    s: &FullState,
    sys: &mut PhaseSystem<'_>,
) -> Result<f64, ModelError> {
    let prm = w.params();
    let mg = prm.total_mass * prm.gravity;
    let l = prm.leg_length;
    let mut force = |row: RowId, scale: f64| -> Result<f64, ModelError> {
        let y: Vec<f64> = s.q.iter().chain(&s.qd).copied().collect();
        sys.solve_at(&y)?;
        let r = sys
            .constraints()
            .row_of(row)
            .ok_or(ModelError::SingularConstraints {
                row: row.to_string(),
                value: 0.0,
            })?;
        Ok(sys.multipliers()[r] / scale)
    };
    Ok(match transition {
        Transition::Release(set) => match set[0] {
            Released::Point(leg, pt) => force(RowId::Normal(pt.point(leg)), mg)?,
            Released::Knee => force(RowId::KneeLock, mg * l)?,
        },
        Transition::Impact(imp) => match imp.kind {
            ImpactKind::KneeLock => {
                let c = w.coords();
                s.q[c.theta2s.unwrap_or(c.theta2)] - s.q[c.theta2] - w.params().knee.lock_angle
            }
            ImpactKind::Touchdown { leg, point } => w.position(point.point(leg), &s.q)?[1] / l,
        },
        Transition::PadContact => w.position(Point::Heel(Leg::Two), &s.q)?[1] / l,
    })
}
