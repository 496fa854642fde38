//! The step loop's event handling as a function of the pre-event state: what
//! the step loop ([`crate::step`]) does at one terminal guard crossing (the projection onto the
//! phase's constraints, then the crossing's handling: a release and the force check after it,
//! a touchdown or knee-lock impact with its releases and foot resets, arming, an ankle-mode
//! switch, and at foot-strike the leg swap of the step's end), with the very code the loop
//! runs. The reset Jacobians of [`crate::reset_jacobian`] are checked against central
//! differences of [`apply_event`].

use integrators::{Advance, Solver, SolverOptions, Stepper};

use crate::error::StepError;
use crate::phase_system::{hip_torque, GuardKind, PhaseSystem, WORK_INTEGRALS};
use crate::record::FailureKind;
use crate::section::FullState;
use crate::sim::{Simulator, MAX_INTEGRATOR_STEPS};

use super::StepRun;

/// Why the step loop's handling of an event gave no post-event state.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EventError {
    /// The handling failed on the mechanics or the integrator.
    #[error(transparent)]
    Step(#[from] StepError),
    /// The event is a failure of the walker (a fall, a shank release, ...).
    #[error("the event is a failure ({kind:?}): {detail}")]
    Failure {
        /// The failure's kind.
        kind: FailureKind,
        /// Its text.
        detail: String,
    },
    /// The swing heel is on its pad (MODEL.md 6b variant 5): not handled here.
    #[error("heel-pad phases are not supported by the event map")]
    HeelPad,
}

impl From<biped_model::ModelError> for EventError {
    fn from(e: biped_model::ModelError) -> Self {
        EventError::Step(e.into())
    }
}

/// The state after the step loop's handling of one event.
#[derive(Debug, Clone, PartialEq)]
pub struct EventOutcome {
    /// The state after the event (after the leg swap if the step ended).
    pub state: FullState,
    /// The state after the handling, before the leg swap (equal to `state` unless `ended`).
    pub unswapped: FullState,
    /// The event was the foot-strike: the step ended (and the legs were swapped).
    pub ended: bool,
}

fn failure_of(run: &StepRun<'_>) -> Option<EventError> {
    run.failure.as_ref().map(|f| match &f.source {
        Some(e) => EventError::Step(e.clone()),
        None => EventError::Failure {
            kind: f.kind,
            detail: f.detail.clone(),
        },
    })
}

/// What the step loop does at a terminal crossing of a guard of `kind` when the integrated
/// state is `pre` (no heel pad): the projection onto `pre`'s constraints, the crossing's
/// handling and, at foot-strike, the step's end with its leg swap.
pub fn apply_event(
    sim: &Simulator,
    pre: &FullState,
    kind: GuardKind,
) -> Result<EventOutcome, EventError> {
    if matches!(kind, GuardKind::PadLeft | GuardKind::PadSettled) {
        return Err(EventError::HeelPad);
    }
    check_state(sim, pre)?;
    let mut run = StepRun::new(sim, pre, 0);
    run.project()?;
    let ended = run.handle(kind)?;
    if run.pad.is_some() {
        return Err(EventError::HeelPad);
    }
    if let Some(e) = failure_of(&run) {
        return Err(e);
    }
    let unswapped = run.st.clone();
    if !ended {
        return Ok(EventOutcome {
            state: unswapped.clone(),
            unswapped,
            ended,
        });
    }
    let state = run.end_step().ok_or_else(|| {
        failure_of(&run).unwrap_or(EventError::Failure {
            kind: FailureKind::Numerical,
            detail: "no state at the step's end".into(),
        })
    })?;
    Ok(EventOutcome {
        state,
        unswapped,
        ended,
    })
}

fn check_state(sim: &Simulator, s: &FullState) -> Result<(), EventError> {
    let n = sim.walker.dof();
    for (what, v) in [("q", &s.q), ("qdot", &s.qd)] {
        if v.len() != n {
            return Err(biped_model::ModelError::DimensionMismatch {
                what,
                expected: n,
                got: v.len(),
            }
            .into());
        }
    }
    Ok(())
}

/// One terminal crossing of a step: the integrated state at it (before the projection) and
/// the guard's kind.
#[derive(Debug, Clone, PartialEq)]
pub struct Crossing {
    /// The state at the start of the phase that ends at the crossing.
    pub start: FullState,
    /// The state at the crossing, as integrated.
    pub pre: FullState,
    /// The guard that fired.
    pub kind: GuardKind,
}

/// The terminal crossings of one step from `start` (no heel pad), integrated and handled as
/// the step loop does (the work integrals and the records left out), up to foot-strike.
pub fn crossings(sim: &Simulator, start: &FullState) -> Result<Vec<Crossing>, EventError> {
    if sim.config.sim.heel_pad.is_some() {
        return Err(EventError::HeelPad);
    }
    check_state(sim, start)?;
    let w = &sim.walker;
    let n = w.dof();
    let opts = SolverOptions {
        max_steps: 4 * MAX_INTEGRATOR_STEPS,
        ..SolverOptions::from(&sim.config.sim)
    };
    let mut solver = Solver::new(&opts).map_err(StepError::from)?;
    let mut run = StepRun::new(sim, start, 0);
    run.settle()?;
    let t_max = run.t0 + sim.config.sim.max_step_time;
    let phase_opts = sim.phase_options();
    let mut out = Vec::new();
    let mut y = Vec::with_capacity(2 * n + WORK_INTEGRALS);
    for _ in 0..=sim.config.sim.max_events {
        let phase_start = run.st.clone();
        let hip = hip_torque(w, &sim.config.hip_torque, &run.st.hybrid);
        let mut sys = PhaseSystem::new(w, &run.st.hybrid, hip, &phase_opts)?;
        y.clear();
        y.extend_from_slice(&run.st.q);
        y.extend_from_slice(&run.st.qd);
        y.extend(std::iter::repeat_n(0.0, WORK_INTEGRALS));
        solver
            .reset(&mut sys, run.st.t, &y)
            .map_err(StepError::from)?;
        let e = match solver.advance(&mut sys, t_max, &mut ()) {
            Ok(Advance::Event(e)) => e,
            Ok(_) => {
                return Err(EventError::Failure {
                    kind: FailureKind::StepTime,
                    detail: "no foot-strike".into(),
                })
            }
            Err(e) => return Err(StepError::from(e).into()),
        };
        run.st.t = solver.t();
        run.st.q.copy_from_slice(&solver.y()[..n]);
        run.st.qd.copy_from_slice(&solver.y()[n..2 * n]);
        let kind = sys
            .guard_kinds()
            .get(e.guard)
            .copied()
            .ok_or(EventError::Failure {
                kind: FailureKind::Numerical,
                detail: "an event of no guard".into(),
            })?;
        out.push(Crossing {
            start: phase_start,
            pre: run.st.clone(),
            kind,
        });
        run.project()?;
        let ended = run.handle(kind)?;
        if let Some(e) = failure_of(&run) {
            return Err(e);
        }
        if ended {
            return Ok(out);
        }
    }
    Err(EventError::Failure {
        kind: FailureKind::TooManyEvents,
        detail: "too many events".into(),
    })
}

/// The state a step from `start` integrates its first phase from: `start` after the step
/// loop's initial force check (the contacts it releases let go, a foot left in the air reset).
pub fn settled_start(sim: &Simulator, start: &FullState) -> Result<FullState, EventError> {
    check_state(sim, start)?;
    let mut run = StepRun::new(sim, start, 0);
    run.settle()?;
    if let Some(e) = failure_of(&run) {
        return Err(e);
    }
    Ok(run.st)
}
