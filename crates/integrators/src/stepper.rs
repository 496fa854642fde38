//! The common stepping interface [`Stepper`] and its result types.

use crate::state::{self, Scheme};
use crate::{Error, System};

/// Counters of the work done since the last `init` (accumulated across `reset`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    /// Evaluations of [`System::rhs`].
    pub rhs_evals: usize,
    /// Accepted steps.
    pub accepted: usize,
    /// Rejected step attempts (adaptive methods only).
    pub rejected: usize,
    /// Events reported (terminal and non-terminal).
    pub events: usize,
    /// Calls of [`System::eval_guards`].
    pub guard_evals: usize,
}

/// A located guard crossing.
#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    /// Located time: the right end of the final bracket, so the guard has already crossed at
    /// `t` (its value there is `<= 0` for a falling, `>= 0` for a rising crossing), and
    /// `t` is within the event time tolerance of the crossing of the interpolant.
    pub t: f64,
    /// The state at `t`, from the dense output of the step that contains the crossing.
    pub y: Vec<f64>,
    /// Index of the guard in [`System::guards`].
    pub guard: usize,
    /// Whether the guard is terminal (the solver then stopped at `t`).
    pub terminal: bool,
}

/// Why [`Stepper::step`] returned.
#[derive(Debug, Clone, PartialEq)]
pub enum StopReason {
    /// One step was accepted; `t_end` not yet reached.
    InternalStep,
    /// A guard crossing was located. If terminal, the solver state is at the event.
    Event(Event),
    /// The solver is at `t_end`.
    StopTime,
}

/// Result of [`Stepper::integrate`].
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// Final time: `t_end`, or the time of the terminal event.
    pub t: f64,
    /// Final state.
    pub y: Vec<f64>,
    /// The terminal event that stopped the integration, if any.
    pub event: Option<Event>,
    /// The non-terminal events seen on the way, in time order.
    pub events: Vec<Event>,
}

/// The stepping interface shared by [`Rk4`](crate::Rk4), [`Dopri5`](crate::Dopri5) and
/// [`Dop853`](crate::Dop853).
///
/// The trait is sealed (only this crate's methods implement it); import it to call the methods.
/// All methods are generic over `S: System + ?Sized`, so `&mut dyn System` works too.
/// Integration runs forward in time only.
pub trait Stepper: Scheme {
    /// Starts an integration at `(t0, y0)`: validates `y0.len() == sys.dim()` and that `t0`,
    /// `y0` and `f(t0, y0)` are finite, reads the guard list, evaluates the guards at `t0`,
    /// chooses the first step size and clears the statistics. The restart rule (crate docs,
    /// "Restarts") applies from `t0`.
    fn init<S: System + ?Sized>(&mut self, sys: &mut S, t0: f64, y0: &[f64]) -> Result<(), Error> {
        state::start(self, sys, t0, y0, false)
    }

    /// The caller changed the state (e.g. an impact) and goes on from `(t, y)`: like `init`
    /// (guards re-read and re-evaluated, first step re-chosen, pending events dropped) but the
    /// statistics keep accumulating. Guards that are zero at `t`, and any crossing within the
    /// restart window after `t`, do not fire (crate docs, "Restarts"). May also be called
    /// before `init`.
    fn reset<S: System + ?Sized>(&mut self, sys: &mut S, t: f64, y: &[f64]) -> Result<(), Error> {
        state::start(self, sys, t, y, true)
    }

    /// Takes one accepted step (never past `t_end`; the last step is shrunk to end exactly at
    /// `t_end`), then checks the guards over that step.
    ///
    /// Returns `StopTime` when the solver is at `t_end` (also without stepping, if it already
    /// was), `Event` for a located crossing, else `InternalStep`. When one step contains
    /// several reportable crossings they are returned by successive calls (in time order,
    /// the terminal one last) before any further stepping.
    fn step<S: System + ?Sized>(&mut self, sys: &mut S, t_end: f64) -> Result<StopReason, Error> {
        let mut used = 0;
        let max = self.max_steps();
        state::step_impl(self, sys, t_end, &mut used, max)
    }

    /// Steps until `t_end` or the first terminal event. At most `max_steps` step attempts are
    /// made in the whole call ([`Error::TooManySteps`]).
    fn integrate<S: System + ?Sized>(&mut self, sys: &mut S, t_end: f64) -> Result<Outcome, Error> {
        let mut used = 0;
        let max = self.max_steps();
        let mut events = Vec::new();
        loop {
            match state::step_impl(self, sys, t_end, &mut used, max)? {
                StopReason::InternalStep => {}
                StopReason::Event(e) if e.terminal => {
                    return Ok(Outcome {
                        t: self.t(),
                        y: self.y().to_vec(),
                        event: Some(e),
                        events,
                    });
                }
                StopReason::Event(e) => events.push(e),
                StopReason::StopTime => {
                    return Ok(Outcome {
                        t: self.t(),
                        y: self.y().to_vec(),
                        event: None,
                        events,
                    });
                }
            }
        }
    }

    /// Makes the interpolant of the last accepted step available to [`Stepper::dense`].
    ///
    /// Only [`Dop853`](crate::Dop853) with `Dop853Options::dense_output == false` defers its
    /// interpolant (three extra right-hand-side evaluations per step, spent only when needed):
    /// then this evaluates them, once per step. For every other method, and when the
    /// interpolant is already prepared, it does nothing.
    fn prepare_dense<S: System + ?Sized>(&mut self, sys: &mut S) -> Result<(), Error> {
        let c = self.core_mut();
        if !c.initialized {
            return Err(Error::NotInitialized);
        }
        c.complete_dense(sys).inspect_err(|_| c.initialized = false)
    }

    /// Evaluates the interpolant of the last accepted step at `t ∈ [t_prev(), t()]` into `out`
    /// (`out.len() == dim`). Right after `init`/`reset` the interval is the single point `t`.
    ///
    /// Fails with [`Error::DenseNotPrepared`] for a step of a lazy
    /// [`Dop853`](crate::Dop853) (`dense_output == false`) whose interpolant was not prepared:
    /// call [`Stepper::prepare_dense`] first (steps with located events are always prepared).
    fn dense(&self, t: f64, out: &mut [f64]) -> Result<(), Error> {
        let c = self.core();
        if !c.initialized {
            return Err(Error::NotInitialized);
        }
        if out.len() != c.n {
            return Err(Error::DimensionMismatch {
                expected: c.n,
                got: out.len(),
            });
        }
        if !(t >= c.t_prev && t <= c.t) {
            return Err(Error::DenseOutOfRange {
                t,
                t_prev: c.t_prev,
                t_cur: c.t,
            });
        }
        if c.dense_pending() && t != c.t && t != c.t_prev {
            return Err(Error::DenseNotPrepared {
                t_prev: c.t_prev,
                t_cur: c.t,
            });
        }
        c.dense.eval(t, &c.y, &c.f, out);
        Ok(())
    }

    /// Current time.
    fn t(&self) -> f64 {
        self.core().t
    }

    /// Start of the last accepted step (equal to `t()` right after `init`/`reset`).
    fn t_prev(&self) -> f64 {
        self.core().t_prev
    }

    /// Current state.
    fn y(&self) -> &[f64] {
        &self.core().y
    }

    /// Step size the next step will try (for [`Rk4`](crate::Rk4) the fixed step).
    fn h(&self) -> f64 {
        self.step_size()
    }

    /// Work counters.
    fn stats(&self) -> Stats {
        self.core().stats
    }

    /// Guard values at the current time (as last evaluated at `t()`).
    fn guard_values(&self) -> &[f64] {
        &self.core().g_cur
    }

    /// Whether `init` (or `reset`) has succeeded and no error has invalidated the state since.
    fn is_initialized(&self) -> bool {
        self.core().initialized
    }
}

impl<T: Scheme> Stepper for T {}
