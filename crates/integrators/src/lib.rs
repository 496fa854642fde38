//! # integrators
//!
//! ODE integration for hybrid systems: fixed-step classical Runge–Kutta ([`Rk4`]), adaptive
//! Dormand–Prince 5(4) ([`Dopri5`]) and Dormand–Prince 8(5,3) ([`Dop853`], Hairer's `DOP853`,
//! the method of choice for tight tolerances) with dense output and precise event
//! (guard-crossing) location. The crate knows nothing of any particular model: implement [`System`] for any ODE
//! `y' = f(t, y)`, optionally with guard functions `g_i(t, y)`.
//!
//! ## Main types
//!
//! * [`System`]: dimension, in-place right-hand side, guards ([`Guard`], [`Direction`]).
//! * [`Stepper`]: the common interface of [`Rk4`], [`Dopri5`] and [`Dop853`]: `init`, `step`,
//!   `integrate`, `reset`, `dense` (with `prepare_dense` for a lazy [`Dop853`]), and the
//!   accessors `t`, `t_prev`, `y`, `h`, `stats`.
//! * [`Solver`], [`Method`], [`SolverOptions`]: one hybrid driver for every method, chosen at
//!   run time; [`Solver::advance`] steps to the next terminal event with an [`Observer`]
//!   (module docs of [`Solver`]'s source, `driver.rs`, and the bouncing-ball example there).
//! * [`Dopri5Options`], [`Dop853Options`] / [`Tolerance`], [`Rk4Options`]: each method's own
//!   configuration; [`EventOptions`]: event location, nested in all of them.
//! * [`StopReason`], [`Event`], [`Outcome`], [`Stats`]: results. [`Error`]: every failure.
//! * [`problems`]: reference problems with exact solutions; [`tableau`]: the coefficients.
//!
//! ```
//! use integrators::{Direction, Dopri5, Guard, Stepper, System};
//!
//! /// x'' = -x with a terminal guard on x falling through zero.
//! struct Oscillator {
//!     guards: [Guard; 1],
//! }
//!
//! impl System for Oscillator {
//!     fn dim(&self) -> usize {
//!         2
//!     }
//!     fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
//!         dy[0] = y[1];
//!         dy[1] = -y[0];
//!     }
//!     fn guards(&self) -> &[Guard] {
//!         &self.guards
//!     }
//!     fn eval_guards(&mut self, _t: f64, y: &[f64], g: &mut [f64]) {
//!         g[0] = y[0];
//!     }
//! }
//!
//! let mut sys = Oscillator { guards: [Guard::terminal(Direction::Falling)] };
//! let mut solver = Dopri5::with_tolerances(1e-12, 1e-12)?;
//! solver.init(&mut sys, 0.0, &[1.0, 0.0])?;
//! let out = solver.integrate(&mut sys, 10.0)?;
//! let event = out.event.expect("cos t reaches zero");
//! assert!((event.t - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
//! assert_eq!(solver.t(), event.t); // a terminal event moves the solver to the event
//! assert!(event.y[0] <= 0.0); // located on the crossed side
//!
//! // Dense output anywhere in the last step:
//! let mut y = [0.0; 2];
//! solver.dense(0.5 * (solver.t_prev() + solver.t()), &mut y)?;
//! # Ok::<(), integrators::Error>(())
//! ```
//!
//! ## Stepping
//!
//! `step(sys, t_end)` takes one accepted step, never past `t_end` (the last step is shrunk to
//! end exactly at `t_end`), then checks the guards over it. Integration runs forward only
//! (`t_end >= t()`, else [`Error::InvalidInterval`]). The hot path allocates nothing after
//! `init`: all scratch lives in the solver (only reported [`Event`]s and [`Outcome`]s own
//! vectors). For a fixed-step `Dopri5` set [`Dopri5Options::fixed_step`] (likewise
//! [`Dop853Options::fixed_step`]).
//!
//! The dense output of a [`Dop853`] step costs three extra right-hand-side evaluations; by
//! default they are made only when the interpolant is used (event location, the restart
//! window, or [`Stepper::prepare_dense`]), see [`Dop853Options`].
//!
//! ## Event semantics
//!
//! Each guard has a **reference sign** `s ∈ {-1, 0, +1}`: the sign of its last nonzero
//! value at a step end (or `0`, "pending", when it has been exactly zero since a restart).
//! For an accepted step ending at `t1` with guard value `g1`:
//!
//! * `s = +1` and `g1 <= 0` is a **falling** crossing; `s = -1` and `g1 >= 0` is a
//!   **rising** one. A guard reports only crossings its [`Direction`] admits; either way `s`
//!   becomes the post-crossing sign (`sign(g1)`, or `-s` if `g1 == 0`).
//! * `s = 0` (pending) takes `sign(g1)` and reports nothing: a guard that is exactly zero at
//!   the step start does not count unless it was nonzero before.
//!
//! A crossing is located on the dense output of the step by Anderson–Björck regula falsi
//! with a bisection safeguard (the bracket is always kept, termination is guaranteed) until
//! the bracket is shorter than `tol(t) = max(tol_abs, tol_rel |t|)` ([`EventOptions`])
//! (by default `1e-13 · max(1, |t|)`). The reported time is the **right** end of the final
//! bracket, so the guard has already changed sign there: a caller evaluating `g` at
//! `(event.t, event.y)` sees `g <= 0` after a falling and `g >= 0` after a rising crossing.
//! `event.y` is the interpolant at `event.t`.
//!
//! Within one step the earliest terminal crossing wins (ties within `tol` go to the lowest
//! guard index); non-terminal crossings up to it (within `tol`) are reported first, in time
//! order, by successive `step` calls. After a non-terminal event the solver simply goes on
//! (the step is not truncated); after a terminal one its state is moved to the event, so
//! `t()` and `y()` return the event point.
//!
//! **Limitation**: by default signs are compared only at step ends, so two sign changes of
//! one guard inside a single step are missed. Either bound the step
//! ([`Dopri5Options::h_max`], or a smaller [`Rk4`] step) below the shortest interval between
//! zeros, or set [`EventOptions::samples`] `= k` (every method's `events`): the guards are then also
//! evaluated at `k` equally spaced interior points of each accepted step, on its dense
//! output, the scan above runs over the `k + 1` sub-intervals, and each guard's first
//! admitted crossing in the step is bracketed in its sub-interval (a dip narrower than
//! `h / (k + 1)` can still hide). One crossing per guard and step is reported.
//!
//! ## Restarts
//!
//! `init(t0, ..)` and `reset(t, ..)` (the caller changed the state, e.g. an impact) start a
//! **restart window** `(t_r, t_r + δ]` with `δ = restart_factor · tol(t_r)` ([`EventOptions`]) (default
//! `100 · 1e-13 · max(1, |t_r|)`):
//!
//! 1. every crossing inside the window is spurious and is not reported; in particular the
//!    guard that fired at `t_r` cannot fire again at the restart point;
//! 2. the reference sign of every guard is taken from its value at the first evaluation
//!    strictly after the window opens: the dense output at `t_r + δ` if the first step ends
//!    later, else the first step end (signs keep being refreshed without events until the
//!    window is passed); a guard that is exactly zero there stays pending until it is nonzero.
//!
//! So a guard that is zero (or within rounding of zero, on either side) at the restart only
//! fires after a genuine later sign change. A genuine crossing within `δ` of a restart is
//! lost; set `restart_factor = 0` to keep only rule 2 with `δ = 0` (exact zeros pending).
//!
//! ## Errors
//!
//! No function panics on any input. Invalid options, lengths and non-finite numbers give an
//! [`Error`] with the offending numbers; a right-hand side that yields NaN makes
//! [`Dopri5`] and [`Dop853`] shrink the step and, if that fails, return
//! [`Error::NonFiniteDerivative`];
//! a blow-up ends in [`Error::StepSizeTooSmall`], [`Error::TooManySteps`] or a non-finite
//! error. After [`Error::NonFiniteGuard`] during a step the solver must be re-initialized.
#![deny(missing_docs)]
#![forbid(unsafe_code)]
// `!(x > y)` is used deliberately: it is also true when x or y is NaN, so NaN inputs are rejected.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod adaptive;
mod dense;
mod dop853;
mod dopri5;
mod driver;
mod error;
mod events;
pub mod problems;
mod rk4;
mod state;
mod stepper;
mod system;
pub mod tableau;

pub use adaptive::Tolerance;
pub use dop853::{Dop853, Dop853Options};
pub use dopri5::{Dopri5, Dopri5Options};
pub use driver::{Advance, Method, Observer, Solver, SolverOptions};
pub use error::Error;
pub use events::EventOptions;
pub use rk4::{Rk4, Rk4Options};
pub use stepper::{Event, Outcome, Stats, Stepper, StopReason};
pub use system::{Direction, Guard, System};
