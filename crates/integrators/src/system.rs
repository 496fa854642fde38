//! The [`System`] trait and guard specifications.

/// Crossing direction of a guard.
///
/// With `s` the *reference sign* of a guard (see the crate documentation, "Event semantics"),
/// a step from `t0` to `t1` contains
/// * a **rising** crossing if `s < 0` and `g(t1) >= 0`,
/// * a **falling** crossing if `s > 0` and `g(t1) <= 0`.
///
/// A guard reports only the crossings its direction admits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// Only crossings from negative to non-negative values.
    Rising,
    /// Only crossings from positive to non-positive values.
    Falling,
    /// Crossings in both directions.
    Either,
}

impl Direction {
    /// Whether a crossing (rising if `rising`, falling otherwise) is reported by this direction.
    pub fn admits(self, rising: bool) -> bool {
        match self {
            Direction::Rising => rising,
            Direction::Falling => !rising,
            Direction::Either => true,
        }
    }
}

/// Specification of one guard function `g_i(t, y)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Guard {
    /// Which crossings are reported.
    pub direction: Direction,
    /// A terminal guard stops the integration at the located crossing (the solver state is moved
    /// there); a non-terminal one is only reported.
    pub terminal: bool,
    /// Whether the guard is also checked at the interior samples of a step ([`EventOptions::samples`](crate::EventOptions::samples);
    /// default `true`). An unsampled guard is checked at step ends only, and
    /// [`System::eval_sampled_guards`] need not compute it (e.g. a contact force that needs a
    /// linear solve, where a position guard is cheap).
    pub sampled: bool,
}

impl Guard {
    /// A guard with the given direction and terminal flag.
    pub const fn new(direction: Direction, terminal: bool) -> Self {
        Self {
            direction,
            terminal,
            sampled: true,
        }
    }

    /// The same guard, checked at step ends only (see [`Guard::sampled`]).
    pub const fn unsampled(self) -> Self {
        Self {
            sampled: false,
            ..self
        }
    }

    /// A terminal guard: integration stops at its first admitted crossing.
    pub const fn terminal(direction: Direction) -> Self {
        Self::new(direction, true)
    }

    /// A non-terminal guard: crossings are reported and integration continues.
    pub const fn non_terminal(direction: Direction) -> Self {
        Self::new(direction, false)
    }
}

/// An ODE `y' = f(t, y)` with optional guard (event) functions.
///
/// The solvers call [`System::rhs`] with slices of length exactly [`System::dim`], and
/// [`System::eval_guards`] with `g.len() == guards().len()` (the guard list is read once by
/// `init`/`reset`).
pub trait System {
    /// State dimension.
    fn dim(&self) -> usize;

    /// In-place right-hand side `dy = f(t, y)`. Must not allocate. Takes `&mut self` so systems
    /// can keep scratch workspaces.
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]);

    /// Number of guards and their specs (default: none).
    fn guards(&self) -> &[Guard] {
        &[]
    }

    /// Evaluate all guards at `(t, y)` into `g` (`g.len() == guards().len()`). Default: nothing.
    fn eval_guards(&mut self, _t: f64, _y: &[f64], _g: &mut [f64]) {}

    /// Evaluate the guards at an interior sample of a step ([`EventOptions::samples`](crate::EventOptions::samples) `> 0`), or
    /// at a trial point of the root finder locating a crossing of a guard with
    /// [`Guard::sampled`]: only the entries of guards with [`Guard::sampled`] are read, so a
    /// system may leave the others alone. Default: [`System::eval_guards`].
    fn eval_sampled_guards(&mut self, t: f64, y: &[f64], g: &mut [f64]) {
        self.eval_guards(t, y, g)
    }
}

impl<S: System + ?Sized> System for &mut S {
    fn dim(&self) -> usize {
        (**self).dim()
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
        (**self).rhs(t, y, dy)
    }
    fn guards(&self) -> &[Guard] {
        (**self).guards()
    }
    fn eval_guards(&mut self, t: f64, y: &[f64], g: &mut [f64]) {
        (**self).eval_guards(t, y, g)
    }
    fn eval_sampled_guards(&mut self, t: f64, y: &[f64], g: &mut [f64]) {
        (**self).eval_sampled_guards(t, y, g)
    }
}
