//! One hybrid driver for every method: a method chosen at run time ([`Method`]), options shared
//! by all methods ([`SolverOptions`], with the nested [`EventOptions`]), the [`Solver`] they
//! build, and [`Solver::advance`]: step until the next terminal event (or `t_end`), telling an
//! [`Observer`] about each step on the way.
//!
//! A hybrid system (a walker, a bouncing ball) is a sequence of smooth phases joined by resets.
//! Its loop is always the same: build or reset the solver at the phase's start state, advance to
//! the next terminal guard crossing, apply the reset the crossing calls for, go on. [`Solver`]
//! keeps every buffer across `reset` calls, so one solver serves all phases and steps of a
//! walk with no allocation per internal step (test `no_alloc`): only the returned [`Event`]
//! owns a vector.
//!
//! ```
//! use integrators::{Advance, Direction, Guard, Method, Solver, SolverOptions, Stepper, System};
//!
//! /// A ball falling from 1 m, bouncing with restitution 0.5: y = (height, velocity).
//! struct Ball {
//!     guards: [Guard; 1],
//! }
//! impl System for Ball {
//!     fn dim(&self) -> usize {
//!         2
//!     }
//!     fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
//!         dy[0] = y[1];
//!         dy[1] = -9.81;
//!     }
//!     fn guards(&self) -> &[Guard] {
//!         &self.guards
//!     }
//!     fn eval_guards(&mut self, _t: f64, y: &[f64], g: &mut [f64]) {
//!         g[0] = y[0];
//!     }
//! }
//!
//! let mut ball = Ball { guards: [Guard::terminal(Direction::Falling)] };
//! let mut solver = Solver::new(&SolverOptions {
//!     method: Method::Dopri5,
//!     rtol: 1e-12,
//!     atol: 1e-12,
//!     ..SolverOptions::default()
//! })?;
//! let (mut t, mut y) = (0.0, vec![1.0, 0.0]);
//! let mut bounces = Vec::new();
//! for _ in 0..3 {
//!     solver.reset(&mut ball, t, &y)?;
//!     match solver.advance(&mut ball, 10.0, &mut ())? {
//!         Advance::Event(e) => {
//!             bounces.push(e.t);
//!             (t, y) = (e.t, vec![0.0, -0.5 * e.y[1]]); // the reset: y' -> -e y'
//!         }
//!         Advance::StopTime | Advance::Interrupted => break,
//!     }
//! }
//! // Free fall from 1 m lands at sqrt(2/g); each flight after a bounce lasts half the one before.
//! let t1 = (2.0 / 9.81_f64).sqrt();
//! assert!((bounces[0] - t1).abs() < 1e-10);
//! assert!((bounces[1] - 2.0 * t1).abs() < 1e-10);
//! assert!((bounces[2] - 2.5 * t1).abs() < 1e-10);
//! # Ok::<(), integrators::Error>(())
//! ```

use std::ops::ControlFlow;

use crate::state::{self, Core, Scheme};
use crate::{
    Dop853, Dop853Options, Dopri5, Dopri5Options, Error, Event, EventOptions, Rk4, Rk4Options,
    StopReason, System, Tolerance,
};

/// Which integrator a [`Solver`] runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub enum Method {
    /// Classical 4th-order Runge-Kutta with a fixed step ([`Rk4`]; needs
    /// [`SolverOptions::fixed_step`]).
    Rk4,
    /// Dormand-Prince 5(4), adaptive ([`Dopri5`]).
    Dopri5,
    /// Dormand-Prince 8(5,3), adaptive ([`Dop853`], default): the method of choice at tight
    /// tolerances.
    #[default]
    Dop853,
}

impl Method {
    /// `rk4`, `dopri5`, `dop853`.
    pub fn name(self) -> &'static str {
        match self {
            Method::Rk4 => "rk4",
            Method::Dopri5 => "dopri5",
            Method::Dop853 => "dop853",
        }
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The options every method shares. What one method does not use is ignored by it (the
/// tolerances and `h_max` by [`Method::Rk4`]); each method's own options type
/// ([`Dopri5Options`], [`Dop853Options`], [`Rk4Options`]) reaches the rest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverOptions {
    /// The integrator (default [`Method::Dop853`]).
    pub method: Method,
    /// Relative tolerance of the adaptive methods (default `1e-6`).
    pub rtol: f64,
    /// Absolute tolerance of the adaptive methods (default `1e-9`).
    pub atol: f64,
    /// Largest step of the adaptive methods (default `f64::INFINITY`).
    pub h_max: f64,
    /// The step of [`Method::Rk4`] (required there); for an adaptive method, a fixed step that
    /// turns error control off (default `None`).
    pub fixed_step: Option<f64>,
    /// Maximum step attempts in one `step`, `integrate` or [`Solver::advance`] call (default
    /// `100_000`).
    pub max_steps: usize,
    /// Event location.
    pub events: EventOptions,
}

impl Default for SolverOptions {
    fn default() -> Self {
        Self {
            method: Method::default(),
            rtol: 1e-6,
            atol: 1e-9,
            h_max: f64::INFINITY,
            fixed_step: None,
            max_steps: 100_000,
            events: EventOptions::default(),
        }
    }
}

/// A solver of any [`Method`]: it implements [`crate::Stepper`] by dispatching to the method,
/// and adds [`Solver::advance`].
#[derive(Debug, Clone)]
pub enum Solver {
    /// [`Rk4`].
    Rk4(Rk4),
    /// [`Dopri5`].
    Dopri5(Dopri5),
    /// [`Dop853`].
    Dop853(Dop853),
}

/// Why [`Solver::advance`] returned.
#[derive(Debug, Clone, PartialEq)]
pub enum Advance {
    /// A terminal guard crossing: the solver is at the event (`t() == event.t`).
    Event(Event),
    /// The solver reached `t_end` with no terminal crossing.
    StopTime,
    /// The observer asked to stop ([`Observer::on_step`] returned `Break`): the solver is at
    /// the end of the step the observer was shown.
    Interrupted,
}

/// What a caller of [`Solver::advance`] is told on the way to the next terminal event. Both
/// methods default to doing nothing, and `()` is the observer that ignores everything.
pub trait Observer<S: ?Sized> {
    /// After each accepted step that ends neither at a terminal event nor at `t_end` (those
    /// are the caller's, once `advance` returns). The solver is at the step's end; its dense
    /// output covers `[t_prev(), t()]` (call [`crate::Stepper::prepare_dense`] before
    /// [`crate::Stepper::dense`] for a lazy [`Dop853`]). Return `Break` to stop there
    /// ([`Advance::Interrupted`]), e.g. at a work bound of the caller's.
    fn on_step(&mut self, _sys: &mut S, _solver: &mut Solver) -> ControlFlow<()> {
        ControlFlow::Continue(())
    }
    /// At each non-terminal guard crossing, in time order.
    fn on_event(&mut self, _sys: &mut S, _solver: &mut Solver, _event: &Event) {}
}

impl<S: ?Sized> Observer<S> for () {}

impl Solver {
    /// A solver of `opts.method`, with validated options.
    pub fn new(opts: &SolverOptions) -> Result<Solver, Error> {
        Ok(match opts.method {
            Method::Rk4 => Solver::Rk4(Rk4::with_options(Rk4Options {
                h: opts.fixed_step.ok_or(Error::InvalidOption {
                    name: "fixed_step",
                    value: f64::NAN,
                    reason: "rk4 needs a fixed step",
                })?,
                max_steps: opts.max_steps,
                events: opts.events,
            })?),
            Method::Dopri5 => Solver::Dopri5(Dopri5::new(Dopri5Options {
                rtol: Tolerance::Scalar(opts.rtol),
                atol: Tolerance::Scalar(opts.atol),
                h_max: opts.h_max,
                fixed_step: opts.fixed_step,
                max_steps: opts.max_steps,
                events: opts.events,
                ..Dopri5Options::default()
            })?),
            Method::Dop853 => Solver::Dop853(Dop853::new(Dop853Options {
                rtol: Tolerance::Scalar(opts.rtol),
                atol: Tolerance::Scalar(opts.atol),
                h_max: opts.h_max,
                fixed_step: opts.fixed_step,
                max_steps: opts.max_steps,
                events: opts.events,
                ..Dop853Options::default()
            })?),
        })
    }

    /// The method it runs.
    pub fn method(&self) -> Method {
        match self {
            Solver::Rk4(_) => Method::Rk4,
            Solver::Dopri5(_) => Method::Dopri5,
            Solver::Dop853(_) => Method::Dop853,
        }
    }

    /// Steps from the current state until the first terminal guard crossing or `t_end`,
    /// whichever comes first, calling `obs` on the way ([`Observer`]). After
    /// [`Advance::Event`] the solver is at the event; apply the reset and call
    /// [`crate::Stepper::reset`] to go on. At most `max_steps` step attempts are made in the
    /// call ([`Error::TooManySteps`]). Allocates nothing but the returned event's state.
    pub fn advance<S, O>(&mut self, sys: &mut S, t_end: f64, obs: &mut O) -> Result<Advance, Error>
    where
        S: System + ?Sized,
        O: Observer<S> + ?Sized,
    {
        let mut used = 0;
        let max = self.max_steps();
        loop {
            match state::step_impl(self, sys, t_end, &mut used, max)? {
                StopReason::InternalStep => {
                    if obs.on_step(sys, self).is_break() {
                        return Ok(Advance::Interrupted);
                    }
                }
                StopReason::Event(e) if e.terminal => return Ok(Advance::Event(e)),
                StopReason::Event(e) => {
                    obs.on_event(sys, self, &e);
                    // The step that held the crossing ended normally once its events are out.
                    if self.core().pending.is_empty() {
                        if self.core().t == t_end {
                            return Ok(Advance::StopTime);
                        }
                        if obs.on_step(sys, self).is_break() {
                            return Ok(Advance::Interrupted);
                        }
                    }
                }
                StopReason::StopTime => return Ok(Advance::StopTime),
            }
        }
    }
}

/// Dispatch of the sealed method trait, so that [`Solver`] is a [`crate::Stepper`].
impl Scheme for Solver {
    fn core(&self) -> &Core {
        match self {
            Solver::Rk4(s) => s.core(),
            Solver::Dopri5(s) => s.core(),
            Solver::Dop853(s) => s.core(),
        }
    }
    fn core_mut(&mut self) -> &mut Core {
        match self {
            Solver::Rk4(s) => s.core_mut(),
            Solver::Dopri5(s) => s.core_mut(),
            Solver::Dop853(s) => s.core_mut(),
        }
    }
    fn prepare<S: System + ?Sized>(&mut self, sys: &mut S) -> Result<(), Error> {
        match self {
            Solver::Rk4(s) => s.prepare(sys),
            Solver::Dopri5(s) => s.prepare(sys),
            Solver::Dop853(s) => s.prepare(sys),
        }
    }
    fn advance<S: System + ?Sized>(
        &mut self,
        sys: &mut S,
        t_end: f64,
        used: &mut usize,
        max: usize,
    ) -> Result<(), Error> {
        match self {
            Solver::Rk4(s) => Scheme::advance(s, sys, t_end, used, max),
            Solver::Dopri5(s) => Scheme::advance(s, sys, t_end, used, max),
            Solver::Dop853(s) => Scheme::advance(s, sys, t_end, used, max),
        }
    }
    fn max_steps(&self) -> usize {
        match self {
            Solver::Rk4(s) => s.max_steps(),
            Solver::Dopri5(s) => s.max_steps(),
            Solver::Dop853(s) => s.max_steps(),
        }
    }
    fn step_size(&self) -> f64 {
        match self {
            Solver::Rk4(s) => s.step_size(),
            Solver::Dopri5(s) => s.step_size(),
            Solver::Dop853(s) => s.step_size(),
        }
    }
}
