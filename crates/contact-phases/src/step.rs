//! The step loop (paper section 3.1; MODEL.md 6 and 7): from the section (just after
//! foot-strike and the leg swap) the walker is integrated phase by phase, each phase a
//! [`PhaseSystem`] advanced by one [`Solver`] to its next guard crossing; each crossing is
//! handled (a release, a touchdown or knee-lock impact from [`crate::impact`], arming, an ankle
//! mode switch, a failure) and recorded; at foot-strike the legs swap and the step ends.
//!
//! Released points must not move (impact) or accelerate (release) into the ground: the
//! violation is recorded, or is a failure under `sim.strict`. Dense samples go to the caller's
//! [`SampleSink`] (a no-op on `()`), every `sim.sample_dt` seconds.

use std::ops::ControlFlow;

use biped_model::{FeetKind, Leg, ModelError, Point, Stabilization, Workspace};
use integrators::{Advance, Event, Observer, Solver, SolverOptions, Stepper};

use crate::config::SectionEvent;
use crate::error::StepError;
use crate::event::EventKind;
use crate::hybrid::{AnkleMode, FootContact, FootPoint, HybridState};
use crate::impact::{
    apply_released, knee_lock, release_unilateral, settle_on_pad_into, touchdown, ImpactOutcome,
    Settled, Touchdown, TouchdownOptions, Unilateral,
};
use crate::label::{PaperLabel, PhaseLabel};
use crate::metrics::{energies, StepEnd, StepMetrics};
use crate::phase_system::{
    ankle_torques, height, height_x, hip_torque, GuardKind, PadContext, PhaseSystem,
    WORK_INTEGRALS, W_HIP, W_HIP_ABS,
};
use crate::record::{EventRecord, Failure, FailureKind, PhaseEntry, Sample, StepRecord};
use crate::section::{section_from_state, FullState};
use crate::sim::{Simulator, MAX_INTEGRATOR_STEPS};

pub mod event_map;
mod pad;

/// Where the dense samples of a walk go ([`crate::Walk::next_step`]). `()` wants none (and
/// costs nothing); a `Vec<Sample>` collects them.
pub trait SampleSink {
    /// Whether samples are wanted at all (they are taken every `sim.sample_dt` seconds, and
    /// only if that is positive).
    fn wants_samples(&self) -> bool {
        true
    }
    /// One sample, in time order.
    fn sample(&mut self, sample: Sample);
}

impl SampleSink for () {
    fn wants_samples(&self) -> bool {
        false
    }
    fn sample(&mut self, _sample: Sample) {}
}

impl SampleSink for Vec<Sample> {
    fn sample(&mut self, sample: Sample) {
        self.push(sample);
    }
}

/// The dense samples of one step: the sink, the next sample time and the shift of `x_h` from
/// the integrated frame to the caller's.
pub(crate) struct Sampling<'s> {
    pub sink: &'s mut dyn SampleSink,
    pub next: f64,
    pub x_offset: f64,
}

/// What the step loop does at each accepted integrator step of a phase: the friction and
/// scuffing checks and, when asked for, the dense samples.
struct Watch<'r, 'a, 's> {
    run: &'r mut StepRun<'a>,
    samples: Option<&'r mut Sampling<'s>>,
    /// Accepted integrator steps so far in this walker step, bounded by
    /// [`MAX_INTEGRATOR_STEPS`].
    steps: &'r mut usize,
    /// The absolute hip work of the phase so far, by pieces of one sign of the hip power.
    hip: HipPieces,
}

/// The absolute hip work `integral |tau_h (dtheta2 - dtheta1)| dt` of one phase (eq. 16), from
/// the signed one: between two sign changes of the hip's relative rate (the non-terminal
/// [`GuardKind::HipRateSign`] crossings, located on the dense output) the power keeps its sign,
/// so the piece's absolute work is `|Delta W_HIP|`. Extra piece ends change nothing, so only
/// a crossing missed altogether (two within one integrator step) costs accuracy. The signed
/// work is smooth and error-controlled; its absolute value, integrated directly, has a kink at
/// each sign change that made the step-size control reject steps (in the `gait3` preset's
/// step, 19 of 109 step attempts were rejected, 4 of 82 once the kink was gone; 1358 and 1058
/// right-hand sides).
#[derive(Debug, Clone, Copy)]
struct HipPieces {
    /// Index of `W_HIP` in the phase system's state.
    index: usize,
    /// `W_HIP` at the last piece end.
    mark: f64,
    /// Absolute work of the closed pieces, J.
    sum: f64,
}

impl HipPieces {
    fn new(index: usize, y: &[f64]) -> Self {
        HipPieces {
            index,
            mark: y[index],
            sum: 0.0,
        }
    }

    /// Close the piece ending at the state `y`.
    fn close(&mut self, y: &[f64]) {
        let w = y[self.index];
        self.sum += (w - self.mark).abs();
        self.mark = w;
    }
}

impl<'p> Observer<PhaseSystem<'p>> for Watch<'_, '_, '_> {
    fn on_step(&mut self, sys: &mut PhaseSystem<'p>, solver: &mut Solver) -> ControlFlow<()> {
        *self.steps += 1;
        if *self.steps > MAX_INTEGRATOR_STEPS {
            return ControlFlow::Break(());
        }
        let tol = self.run.sim.tol_force;
        self.run.m.observe(sys, solver.y(), tol);
        if let Some(s) = self.samples.as_deref_mut() {
            self.run.sample(solver, sys, s);
        }
        ControlFlow::Continue(())
    }

    fn on_event(&mut self, sys: &mut PhaseSystem<'p>, _solver: &mut Solver, event: &Event) {
        if sys.guard_kinds().get(event.guard) == Some(&GuardKind::HipRateSign) {
            self.hip.close(&event.y);
        }
    }
}

/// The mutable state of one step in progress.
pub(crate) struct StepRun<'a> {
    sim: &'a Simulator,
    st: FullState,
    t0: f64,
    index: usize,
    x0: f64,
    m: StepMetrics,
    phases: Vec<PhaseEntry>,
    open: Option<(PhaseLabel, f64)>,
    events: Vec<EventRecord>,
    failure: Option<Failure>,
    ws: Workspace,
    settled: Settled,
    step_length: f64,
    section: Option<Vec<f64>>,
    pub(crate) stop_at: SectionEvent,
    stopped: Option<PhaseLabel>,
    end_energy: Option<(f64, f64, f64)>,
    /// The swing heel on its pad (MODEL.md 6b variant 5), with the pad phase's label.
    pad: Option<(PadContext, PhaseLabel)>,
    /// The rigid contact taking over from the pad: its impact gets no phase entry of its own
    /// (the pad phase stands for it).
    handover: bool,
}

fn point_name(leg: Leg, pt: FootPoint) -> String {
    pt.point(leg).name()
}

fn event(t: f64, kind: EventKind, released: Vec<Unilateral>) -> EventRecord {
    EventRecord {
        t,
        kind,
        label: None,
        impulses: vec![],
        released,
        energy_change: 0.0,
    }
}

impl<'a> StepRun<'a> {
    pub(crate) fn new(sim: &'a Simulator, start: &FullState, index: usize) -> Self {
        let w = &sim.walker;
        let e0 = energies(w, &start.q, &start.qd).unwrap_or((f64::NAN, f64::NAN, f64::NAN));
        let x0 = height_x(w, Point::Ankle(Leg::One), &start.q);
        StepRun {
            sim,
            st: start.clone(),
            t0: start.t,
            index,
            x0,
            m: StepMetrics::new(e0),
            phases: Vec::new(),
            open: None,
            events: Vec::new(),
            failure: None,
            ws: Workspace::new(),
            settled: Settled::default(),
            step_length: f64::NAN,
            section: None,
            stop_at: SectionEvent::FootStrike,
            stopped: None,
            end_energy: None,
            pad: None,
            handover: false,
        }
    }

    fn fail(&mut self, kind: FailureKind, detail: impl Into<String>) {
        if self.failure.is_none() {
            self.failure = Some(Failure {
                kind,
                t: self.st.t - self.t0,
                detail: detail.into(),
                source: None,
            });
        }
    }

    /// A `numerical` failure from `error`, which it keeps as its source.
    fn fail_on(&mut self, error: impl Into<StepError>) {
        if self.failure.is_none() {
            let error = error.into();
            self.failure = Some(Failure {
                kind: FailureKind::Numerical,
                t: self.st.t - self.t0,
                detail: error.to_string(),
                source: Some(error),
            });
        }
    }

    fn rel_t(&self) -> f64 {
        self.st.t - self.t0
    }

    /// Close the open continuous phase and open the one of the current hybrid state if its
    /// label differs.
    fn relabel(&mut self) {
        let label = match &self.pad {
            Some((_, l)) => *l,
            None => self.st.hybrid.label(&self.sim.walker),
        };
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

    fn log_contact(&mut self, leg: Leg, pt: FootPoint, made: bool) {
        let t = self.rel_t();
        self.m.contacts.push((pt.point(leg), t, made));
    }

    fn log_released(&mut self, released: &[Unilateral]) {
        for u in released {
            if let Unilateral::Contact(l, p) = *u {
                self.log_contact(l, p, false);
            }
        }
    }

    fn book_resets(&mut self, resets: &[f64]) {
        for e in resets {
            self.m.foot_resets += e;
        }
    }

    /// Release `u` at the current state ([`release_unilateral`]) and book it.
    fn apply_release(&mut self, u: Unilateral) {
        if let Unilateral::Contact(leg, pt) = u {
            self.log_contact(leg, pt, false);
        }
        if let Some(e) = release_unilateral(&self.sim.walker, &mut self.st, u) {
            self.m.foot_resets += e;
        }
    }

    /// The paper's force check at the current state ([`settle_into`]), booked; returns the
    /// constraints released.
    fn settle(&mut self) -> Result<Vec<Unilateral>, ModelError> {
        let sim = self.sim;
        let mut out = std::mem::take(&mut self.settled);
        let pad = self.pad.map(|(p, _)| p);
        let res = settle_on_pad_into(
            &sim.walker,
            &sim.config.hip_torque,
            &mut self.st,
            pad.as_ref(),
            sim.tol_force,
            &mut self.ws,
            &mut out,
        );
        self.log_released(&out.released);
        self.book_resets(&out.foot_resets);
        let names = match res {
            Ok(()) => {
                if let Some(v) = out.violation {
                    self.record_violation(v);
                }
                Ok(out.released.clone())
            }
            Err(e) => Err(e),
        };
        self.settled = out;
        names
    }

    fn record_violation(&mut self, viol: f64) {
        let tol = 1e-8
            * (self.sim.walker.params().gravity * self.sim.walker.params().leg_length)
                .sqrt()
                .max(1.0);
        self.m.violation = self.m.violation.max(viol);
        if viol > tol && self.sim.config.sim.strict {
            self.fail(
                FailureKind::Complementarity,
                format!("a released constraint moves into the ground ({viol:.3e})"),
            );
        }
    }

    /// A touchdown of `pt` of `leg` ([`touchdown`]), booked. Returns whether the step ended
    /// (foot-strike).
    fn touchdown(&mut self, leg: Leg, pt: FootPoint) -> Result<bool, ModelError> {
        let sim = self.sim;
        let w = &sim.walker;
        let pre = self.st.hybrid;
        let opts = TouchdownOptions {
            arrival_ankle: sim.config.sim.arrival_ankle,
            heel_strike_knee: sim.config.sim.heel_strike_knee,
            tol_impulse: sim.tol_impulse,
            impulse_rule: sim.config.sim.impulse_rule,
        };
        let rigid = touchdown(w, &self.st, leg, pt, &opts, &mut self.ws)?;
        if let Some(pad) = sim.config.sim.heel_pad {
            // The pad replaces the heel-strike's impact, not the rigid rule's grazes: a
            // touchdown whose impulse would pull the heel is no impact, and the heel scuffs on
            // under the pad as without it ([`HeelPad`]).
            let swing_heel = leg == Leg::Two && pt == FootPoint::Heel;
            if swing_heel
                && pre.contact[1] == FootContact::Air
                && !matches!(rigid, Touchdown::Graze)
            {
                return self.pad_contact(pad);
            }
        }
        let hit = match rigid {
            Touchdown::Scuff => {
                self.st.hybrid.armed = false;
                self.events
                    .push(event(self.rel_t(), EventKind::Scuff(pt.point(leg)), vec![]));
                return Ok(false);
            }
            Touchdown::Graze => {
                self.events
                    .push(event(self.rel_t(), EventKind::Graze(pt.point(leg)), vec![]));
                return Ok(false);
            }
            Touchdown::ShankRelease => {
                self.fail(
                    FailureKind::ShankRelease,
                    format!("{} struck with the swing knee flexed", point_name(leg, pt)),
                );
                return Ok(false);
            }
            Touchdown::Impact(hit) => hit,
        };
        let label = hit.label;
        let kind = if hit.foot_strike {
            EventKind::FootStrike(pt.point(leg))
        } else {
            EventKind::Touchdown(pt.point(leg))
        };
        let impact = (kind, label, hit.kinetic_before);
        let mut rec = self.book_impact(&pre, hit.outcome, impact, Some((leg, pt)))?;
        if hit.foot_strike {
            self.events.push(rec);
            return Ok(true);
        }
        rec.released.extend(self.settle()?);
        if self.stop_at == SectionEvent::HeelStrike
            && leg == Leg::Two
            && hit.from_air
            && pt == FootPoint::Heel
        {
            self.stopped = Some(label);
        }
        self.events.push(rec);
        self.relabel();
        Ok(false)
    }

    /// Book an impact's outcome at the current state: the post-impact velocities and contacts,
    /// the contact made (`arriving`) and those released, the kinetic-energy change from
    /// `kinetic_before`, the foot resets, the complementarity violation, and the impact's phase
    /// entry `label`. Returns its event record of `kind` (`released` to be extended by the
    /// force check that follows).
    /// Only a touchdown (`arriving` given) switches a released flat heel's ankle to heel-off's
    /// mode, as before the split (the knee lock never did).
    fn book_impact(
        &mut self,
        pre: &HybridState,
        out: ImpactOutcome,
        (kind, label, kinetic_before): (EventKind, PhaseLabel, f64),
        arriving: Option<(Leg, FootPoint)>,
    ) -> Result<EventRecord, ModelError> {
        let w = &self.sim.walker;
        self.st.qd = out.qd;
        self.st.hybrid = out.hybrid;
        if let Some((leg, pt)) = arriving {
            self.log_contact(leg, pt, true);
        }
        let ke_after = w.kinetic_energy(&self.st.q, &self.st.qd)?;
        self.m.impacts += ke_after - kinetic_before;
        self.log_released(&out.released);
        let mut resets = Vec::new();
        let heel_off_modes = arriving.is_some();
        apply_released(
            w,
            &mut self.st,
            pre,
            &out.released,
            heel_off_modes,
            &mut resets,
        );
        self.book_resets(&resets);
        self.record_violation(out.violation);
        if !self.handover {
            self.push_impact(label);
        }
        Ok(EventRecord {
            t: self.rel_t(),
            kind,
            label: Some(label),
            impulses: out.impulses,
            released: out.released,
            energy_change: ke_after - kinetic_before,
        })
    }

    /// The knee-lock impact C ([`knee_lock`]), booked.
    fn knee_lock(&mut self) -> Result<(), ModelError> {
        let sim = self.sim;
        let w = &sim.walker;
        let pre = self.st.hybrid;
        let lock = knee_lock(
            w,
            &self.st,
            sim.config.sim.arming,
            sim.tol_impulse,
            sim.config.sim.impulse_rule,
            &mut self.ws,
        )?;
        let impact = (
            EventKind::KneeLock,
            PaperLabel::C.into(),
            lock.kinetic_before,
        );
        let mut rec = self.book_impact(&pre, lock.outcome, impact, None)?;
        if lock.arm {
            self.st.hybrid.armed = true;
        }
        rec.released.extend(self.settle()?);
        self.events.push(rec);
        self.relabel();
        if self.stop_at == SectionEvent::KneeLock {
            self.stopped = Some(PaperLabel::C.into());
        }
        Ok(())
    }

    /// The leg swap at foot-strike ([`crate::impact::swap_legs`]).
    fn swap(&mut self) {
        crate::impact::swap_legs(&self.sim.walker, &mut self.st);
    }

    fn project(&mut self) -> Result<(), ModelError> {
        let w = &self.sim.walker;
        let set = match &self.pad {
            Some((p, _)) => p.constraints(w, &self.st.hybrid)?,
            None => self.st.hybrid.constraints(w)?,
        };
        w.project_positions(&set, &mut self.st.q, 1e-12, 10, &mut self.ws)?;
        w.project_velocities(&set, &self.st.q, &mut self.st.qd, &mut self.ws)?;
        Ok(())
    }

    /// The dense samples up to the solver's time (its interpolant), with their contact forces.
    fn sample(&mut self, solver: &mut Solver, sys: &mut PhaseSystem<'_>, s: &mut Sampling<'_>) {
        if s.next <= solver.t() && solver.prepare_dense(sys).is_err() {
            return;
        }
        let dt = self.sim.config.sim.sample_dt;
        let w = &self.sim.walker;
        let n = w.dof();
        let x_h = w.coords().x_h;
        let mut y = vec![0.0; integrators::System::dim(sys)];
        let pad = sys.pad().copied();
        while s.next <= solver.t() {
            if solver.dense(s.next, &mut y).is_err() {
                break;
            }
            let h = self.st.hybrid;
            let mut forces = Vec::new();
            let set = match &pad {
                Some(p) => p.constraints(w, &h),
                None => h.constraints(w),
            };
            if let Ok(set) = set {
                let schedule = &self.sim.config.hip_torque;
                let tq = match &pad {
                    Some(p) => {
                        let hip = p.hip_torque(w, schedule, &h);
                        p.torques(w, &h, &y[..n], &y[n..2 * n], hip)
                    }
                    None => ankle_torques(w, &h, &y[..n], hip_torque(w, schedule, &h)),
                };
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
                        .row_ids()
                        .iter()
                        .copied()
                        .zip(self.ws.multipliers().iter().copied())
                        .collect();
                }
            }
            let mut q = y[..n].to_vec();
            q[x_h] += s.x_offset;
            s.sink.sample(Sample {
                t: s.next,
                step: self.index,
                q,
                qd: y[n..2 * n].to_vec(),
                label: h.label(w),
                forces,
            });
            s.next += dt;
        }
    }

    /// Integrate phase after phase until foot-strike or a failure, with one solver for every
    /// phase (reset at each event, its buffers kept): `solver`, built from `sim` if it is
    /// `None`.
    pub(crate) fn run(
        &mut self,
        samples: Option<&mut Sampling<'_>>,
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
                    self.fail_on(e);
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
        mut samples: Option<&mut Sampling<'_>>,
    ) -> Option<FullState> {
        let sim = self.sim;
        let n = sim.walker.dof();
        let o = sim.config.sim;
        if let Some(s) = samples.as_deref_mut() {
            s.next = self.st.t;
        }
        // Accepted integrator steps in this step of the walker (all phases).
        let mut integrator_steps = 0usize;
        match self.settle() {
            Ok(released) if !released.is_empty() => {
                self.events
                    .push(event(0.0, EventKind::StartForceCheck, released))
            }
            Ok(_) => {}
            Err(e) => {
                self.fail_on(e);
                return None;
            }
        }
        self.relabel();
        let t_max = self.t0 + o.max_step_time;
        let mut n_events = 0usize;
        let phase_opts = sim.phase_options();
        let mut y = Vec::with_capacity(2 * n + WORK_INTEGRALS);
        let mut y_end = Vec::with_capacity(2 * n + WORK_INTEGRALS);
        loop {
            if self.failure.is_some() {
                return None;
            }
            let pad = self.pad.map(|(p, _)| p);
            if !self.st.hybrid.contact.iter().any(|c| c.on_ground()) && pad.is_none() {
                self.fail(FailureKind::Running, "no ground contact left");
                return None;
            }
            let hip = match &pad {
                Some(p) => p.hip_torque(&sim.walker, &sim.config.hip_torque, &self.st.hybrid),
                None => hip_torque(&sim.walker, &sim.config.hip_torque, &self.st.hybrid),
            };
            let sys =
                PhaseSystem::new(&sim.walker, &self.st.hybrid, hip, &phase_opts).and_then(|s| {
                    match pad {
                        Some(p) => s.with_heel_pad(p),
                        None => Ok(s),
                    }
                });
            let mut sys = match sys {
                Ok(s) => s,
                Err(e) => {
                    self.fail_on(e);
                    return None;
                }
            };
            y.clear();
            y.extend_from_slice(&self.st.q);
            y.extend_from_slice(&self.st.qd);
            y.extend_from_slice(&self.m.w);
            if pad.is_some() {
                y.push(self.m.pad);
            }
            let before = solver.stats().rhs_evals;
            if let Err(e) = solver.reset(&mut sys, self.st.t, &y) {
                let source = sys
                    .take_error()
                    .map_or_else(|| StepError::from(e), StepError::from);
                self.fail_on(source);
                return None;
            }
            let mut watch = Watch {
                run: &mut *self,
                samples: samples.as_deref_mut(),
                steps: &mut integrator_steps,
                hip: HipPieces::new(2 * n + W_HIP, &y),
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
                    let source = sys
                        .take_error()
                        .map_or_else(|| StepError::from(e), StepError::from);
                    self.st.t = solver.t();
                    self.fail_on(source);
                    return None;
                }
            };
            let mut hip_abs = watch.hip;
            self.m.rhs_evals += solver.stats().rhs_evals - before;
            y_end.clear();
            y_end.extend_from_slice(solver.y());
            if let Some(s) = samples.as_deref_mut() {
                self.sample(solver, &mut sys, s);
            }
            self.st.t = solver.t();
            self.st.q.copy_from_slice(&y_end[..n]);
            self.st.qd.copy_from_slice(&y_end[n..2 * n]);
            self.m
                .w
                .copy_from_slice(&y_end[2 * n..2 * n + WORK_INTEGRALS]);
            hip_abs.close(&y_end);
            self.m.w[W_HIP_ABS] += hip_abs.sum;
            if pad.is_some() {
                self.m.pad = y_end[2 * n + WORK_INTEGRALS];
            }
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
                self.fail_on(err);
                return None;
            }
            self.m.observe(&mut sys, &y_end, sim.tol_force);
            let kind = sys.guard_kinds()[e.guard];
            let ended = match self.handle(kind) {
                Ok(ended) => ended,
                Err(err) => {
                    self.fail_on(err);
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
                let mut released = vec![Unilateral::Contact(leg, point)];
                released.extend(self.settle()?);
                let kind = EventKind::Release(point.point(leg));
                self.events.push(event(self.rel_t(), kind, released));
                self.relabel();
            }
            GuardKind::KneeRelease { .. } => {
                self.apply_release(Unilateral::Knee);
                let mut released = vec![Unilateral::Knee];
                released.extend(self.settle()?);
                self.events
                    .push(event(self.rel_t(), EventKind::KneeRelease, released));
                self.relabel();
            }
            GuardKind::KneeLock => self.knee_lock()?,
            GuardKind::Touchdown { .. } if self.pad.is_some() => {
                // A point strikes while the heel is on its pad (the swing toe, or the trailing
                // foot's other end): the rigid heel contact takes over first; the point's own
                // touchdown follows when its guard sees it reach the ground (the hand-over's
                // projection has moved it by about the pad's depth).
                if self.pad_handover()? {
                    return Ok(true);
                }
            }
            GuardKind::Touchdown { leg, point } => {
                if self.touchdown(leg, point)? {
                    return Ok(true);
                }
            }
            GuardKind::PadSettled => {
                if height(w, Point::Heel(Leg::Two), &self.st.q) < 0.0 {
                    if self.pad_handover()? {
                        return Ok(true);
                    }
                } else {
                    self.pad_left()?;
                }
            }
            GuardKind::PadLeft => self.pad_left()?,
            GuardKind::Arm => {
                self.st.hybrid.armed = true;
                self.events
                    .push(event(self.rel_t(), EventKind::Arm, vec![]));
            }
            GuardKind::AnkleSwitch { leg } => {
                self.st.hybrid.ankle[leg.index()] = AnkleMode::Stiff;
                let kind = EventKind::AnkleStiff(leg);
                self.events.push(event(self.rel_t(), kind, vec![]));
            }
            GuardKind::Fall { leg, .. } => {
                let th = self.st.q[w.coords().thigh(leg)];
                self.fail(
                    FailureKind::Fall,
                    format!("leg {} angle {th:.3} rad", leg.number()),
                );
            }
            GuardKind::Stopped => self.fail(FailureKind::Stopped, "kinetic energy vanished"),
            // Non-terminal: closed by the phase's `Watch`, never a step event.
            GuardKind::HipRateSign => {}
        }
        Ok(false)
    }

    fn end_step(&mut self) -> Option<FullState> {
        let w = &self.sim.walker;
        let x1 = height_x(w, Point::Ankle(Leg::Two), &self.st.q);
        self.step_length = (x1 - self.x0) / w.params().leg_length;
        self.end_energy = energies(w, &self.st.q, &self.st.qd).ok();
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

    /// The step's record ([`StepMetrics::finish`]).
    pub(crate) fn finish(mut self) -> StepRecord {
        self.close_phase();
        let sim = self.sim;
        let e1 = self
            .end_energy
            .or_else(|| energies(&sim.walker, &self.st.q, &self.st.qd).ok())
            .unwrap_or((f64::NAN, f64::NAN, f64::NAN));
        let end = StepEnd {
            index: self.index,
            t0: self.t0,
            t_end: self.st.t,
            phases: self.phases,
            events: self.events,
            step_length: self.step_length,
            e1,
            failure: self.failure,
            section: self.section,
            stopped: self.stopped,
        };
        self.m
            .finish(&sim.walker, &sim.config.sim, sim.energy_scale, end)
    }
}
