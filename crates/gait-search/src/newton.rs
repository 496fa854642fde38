//! Newton shooting for period-one gaits, `z* = P(z*)` (`MODEL.md` section 7).
//!
//! # The iteration
//! With `F(z) = P(z) - z` and `J = dP/dz` at `z_k`, the Newton direction solves
//! `(J - I) d = -F(z_k)` (LU with partial pivoting). The step is damped by backtracking on the
//! residual `r(z) = |F(z)|_inf`: the trial `z_k + a d` is accepted for the first
//! `a = 1, 1/2, 1/4, ...` with `r(z_k + a d) <= (1 - c a) r(z_k)` (an Armijo-type sufficient
//! decrease, `c = 1e-4`; Dennis & Schnabel 1983, section 6.3); a trial at which the map fails
//! (a fall, a change of the discrete section) counts as no decrease. The iteration stops when
//! `r(z) <= tol`. Full steps near the solution keep Newton's quadratic convergence.
//!
//! # The Jacobian by central differences
//! Column `j` of `dP/dz` is `(P(z + h_j e_j) - P(z - h_j e_j)) / (2 h_j)` with
//! `h_j = rel_step * max(1, |z_j|)`, default `rel_step = 1e-6`, and `h_j` rounded so that
//! `z_j +- h_j` are exact (the divisor is the difference actually taken).
//!
//! Why `1e-6`: the error of a central difference is `h^2 |P'''| / 6` (truncation) plus
//! `~eps_P / h` (the map's evaluation noise `eps_P` amplified by the quotient). An adaptive
//! integrator's error is a *smooth* function of `z` at perturbations this small (the step-size
//! sequence changes continuously with `z`), so `eps_P` is rounding-level noise, not the
//! tolerance. Measured with the tests' error model (`tests/compass_gait_fixed_point.rs`): the
//! compass gait has `|P'''| / 6 ~ 3e2`, `eps_P ~ 4e-15`; the simplest walker `~4e4` (it is close
//! to its fall boundary) and `~5e-16`. The optimum `h = (3 eps_P / |P'''|)^(1/3)` is `~2e-6` and
//! `~2e-7` respectively: `1e-6` is within a factor 10 of both, and leaves Jacobian errors of
//! `~1e-8` (8 digits). For Newton the Jacobian only needs the contraction
//! `|(J_fd - I)^-1 (J - J_fd)| << 1`, which any of these gives (quadratic convergence down to
//! the map's accuracy, `tests/newton_quadratic_convergence.rs`).
//!
//! # The Jacobian by the variational equations
//! With [`NewtonOptions::jacobian`] at its default [`JacobianMethod::Auto`], a map with
//! variational equations ([`StepMap::variational_jacobian`]: [`crate::SimplestWalker`],
//! [`crate::CompassGait`]) gives `dP/dz` from one augmented step instead of `2 dim`
//! difference steps ([`crate::jacobian`]), exact to the integrator's accuracy;
//! [`JacobianMethod::Differences`] keeps the differences above for every map. The general
//! engine's [`crate::WalkerMap`] has them on the section with the trailing foot in the air
//! (no heel pad), where its one pass costs about a third of the differences
//! ([`StepMap::variational_by_default`]); on the other sections, and where that pass fails,
//! `Auto` falls back to the differences.
//!
//! The final Jacobian, at the accepted `z*`, is returned for the Floquet multipliers
//! ([`crate::floquet()`]).

use nalgebra::{DMatrix, DVector};

use crate::jacobian::{
    central_differences, linearize, JacobianError, JacobianMethod, JacobianOptions,
};
use crate::map::{residual, MapFailure, MapStep, StepMap};

/// Options of [`find_fixed_point`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonOptions {
    /// Stop when `|P(z) - z|_inf <= tol` (default `1e-11`).
    pub tol: f64,
    /// Most Newton iterations (default `30`).
    pub max_iterations: usize,
    /// Relative step of the central differences, `h_j = rel_step * max(1, |z_j|)`
    /// (default `1e-6`; see the module docs).
    pub rel_step: f64,
    /// Smallest damping factor of the line search before it gives up (default `2^-12`).
    pub min_damping: f64,
    /// Sufficient-decrease constant `c` of the line search (default `1e-4`).
    pub armijo: f64,
    /// Largest Newton step `|d|_inf` taken (a longer direction is scaled down to it first;
    /// default `f64::INFINITY`, i.e. no cap).
    pub max_step: f64,
    /// How `dP/dz` is computed (default [`JacobianMethod::Auto`]: the variational equations
    /// where the map has them, else central differences with `rel_step`).
    pub jacobian: JacobianMethod,
}

impl Default for NewtonOptions {
    fn default() -> Self {
        NewtonOptions {
            tol: 1e-11,
            max_iterations: 30,
            rel_step: 1e-6,
            min_damping: 1.0 / 4096.0,
            armijo: 1e-4,
            max_step: f64::INFINITY,
            jacobian: JacobianMethod::Auto,
        }
    }
}

impl NewtonOptions {
    fn validate(&self) -> Result<(), NewtonError> {
        let bad = |name, value, reason| {
            Err(NewtonError::InvalidOption {
                name,
                value,
                reason,
            })
        };
        if !(self.tol.is_finite() && self.tol > 0.0) {
            return bad("tol", self.tol, "must be positive and finite");
        }
        if self.max_iterations == 0 {
            return bad("max_iterations", 0.0, "must be at least 1");
        }
        if !(self.rel_step.is_finite() && self.rel_step > 0.0 && self.rel_step < 1.0) {
            return bad("rel_step", self.rel_step, "must be in (0, 1)");
        }
        if !(self.min_damping > 0.0 && self.min_damping <= 1.0) {
            return bad("min_damping", self.min_damping, "must be in (0, 1]");
        }
        if !(self.armijo >= 0.0 && self.armijo < 1.0) {
            return bad("armijo", self.armijo, "must be in [0, 1)");
        }
        if self.max_step.is_nan() || self.max_step <= 0.0 {
            return bad("max_step", self.max_step, "must be positive");
        }
        Ok(())
    }
}

/// Where in the shooting the step map failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// At the initial guess.
    InitialGuess,
    /// At a difference point for column `column` of the Jacobian.
    Jacobian {
        /// The column (section coordinate) being differenced.
        column: usize,
    },
    /// In the step of the variational equations.
    Variational,
}

impl std::fmt::Display for Stage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Stage::InitialGuess => write!(f, "at the initial guess"),
            Stage::Jacobian { column } => {
                write!(f, "at a difference point of Jacobian column {column}")
            }
            Stage::Variational => write!(f, "in the variational step"),
        }
    }
}

/// Why Newton shooting found no fixed point.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum NewtonError {
    /// An option is out of its range.
    #[error("invalid Newton option {name} = {value}: {reason}")]
    InvalidOption {
        /// The option.
        name: &'static str,
        /// Its value.
        value: f64,
        /// The allowed range.
        reason: &'static str,
    },
    /// [`JacobianMethod::Variational`] was asked of a map without variational equations.
    #[error("this step map has no variational equations (use the differences Jacobian)")]
    NoVariationalJacobian,
    /// The step map failed where Newton needs its value.
    #[error("the step map failed {stage} (z = {z:?}): {failure}")]
    StepFailed {
        /// Where.
        stage: Stage,
        /// The section state at which it failed.
        z: Vec<f64>,
        /// How.
        failure: MapFailure,
    },
    /// `I - dP/dz` is singular (a multiplier at 1, or a degenerate difference Jacobian).
    #[error(
        "I - dP/dz is singular at iteration {iteration}: smallest/largest pivot = {pivot_ratio:e}"
    )]
    SingularJacobian {
        /// The iteration.
        iteration: usize,
        /// `min |U_ii| / max |U_ii|` of the LU factors.
        pivot_ratio: f64,
        /// Where.
        z: Vec<f64>,
    },
    /// No step along the Newton direction reduced the residual: there is no fixed point near
    /// the guess (or it is across a boundary of the map's domain).
    #[error(
        "no fixed point near the guess: the line search failed at iteration {iteration} \
         (residual {residual:e}, damping down to {damping:e}{})",
        .last_failure.as_ref().map(|f| format!("; last trial: {f}")).unwrap_or_default()
    )]
    LineSearchFailed {
        /// The iteration.
        iteration: usize,
        /// The residual `|P(z) - z|_inf` that could not be reduced.
        residual: f64,
        /// The smallest damping factor tried.
        damping: f64,
        /// Where.
        z: Vec<f64>,
        /// The map failure at the last trial point, if it failed there.
        last_failure: Option<MapFailure>,
    },
    /// The iteration limit was reached.
    #[error("not converged after {iterations} iterations: residual {residual:e} > tol {tol:e}")]
    NotConverged {
        /// Iterations done.
        iterations: usize,
        /// The residual reached.
        residual: f64,
        /// The tolerance asked for.
        tol: f64,
        /// Where.
        z: Vec<f64>,
    },
}

/// A period-one fixed point `z* = P(z*)` with the diagnostics of its computation.
#[derive(Debug, Clone, PartialEq)]
pub struct FixedPoint {
    /// The fixed point `z*`.
    pub z: Vec<f64>,
    /// The step from `z*`: `step.z = P(z*)`, the step time and length, the record.
    pub step: MapStep,
    /// The final residual `|P(z*) - z*|_inf`.
    pub residual: f64,
    /// Residual at the guess and after every iteration (`residuals[0]` is the guess').
    pub residuals: Vec<f64>,
    /// Damping factor accepted at each iteration (1 for a full Newton step).
    pub damping: Vec<f64>,
    /// Newton iterations taken.
    pub iterations: usize,
    /// `dP/dz` at `z*` (row `i`, column `j`: `dP_i / dz_j`), by [`FixedPoint::jacobian_method`].
    pub jacobian: DMatrix<f64>,
    /// How [`FixedPoint::jacobian`] was computed ([`JacobianMethod::Variational`] or
    /// [`JacobianMethod::Differences`]).
    pub jacobian_method: JacobianMethod,
    /// Step-map evaluations spent in total.
    pub evaluations: usize,
}

impl FixedPoint {
    /// The Floquet multipliers of the fixed point (eigenvalues of [`FixedPoint::jacobian`]).
    pub fn floquet(&self) -> Result<crate::Floquet, crate::FloquetError> {
        crate::floquet::floquet(&self.jacobian)
    }
}

/// `dP/dz` at `z` by central differences with `h_j = rel_step * max(1, |z_j|)` (module docs).
/// Costs `2 dim` map evaluations. On a failure, says at which column.
pub fn difference_jacobian<M: StepMap + ?Sized>(
    map: &M,
    z: &[f64],
    rel_step: f64,
) -> Result<DMatrix<f64>, NewtonError> {
    central_differences(map, z, rel_step).map_err(newton_error)
}

/// A Jacobian failure as Newton reports it.
fn newton_error(e: JacobianError) -> NewtonError {
    match e {
        JacobianError::InvalidStep(value) => NewtonError::InvalidOption {
            name: "rel_step",
            value,
            reason: "must be in (0, 1)",
        },
        JacobianError::NoVariational => NewtonError::NoVariationalJacobian,
        JacobianError::StepFailed { column, z, failure } => NewtonError::StepFailed {
            stage: match column {
                Some(column) => Stage::Jacobian { column },
                None => Stage::Variational,
            },
            z,
            failure,
        },
    }
}

/// Solves `(J - I) d = -f`. `None` if singular (pivot ratio returned).
fn newton_direction(jac: &DMatrix<f64>, f: &[f64]) -> Result<DVector<f64>, f64> {
    let n = f.len();
    let a = jac - DMatrix::<f64>::identity(n, n);
    let lu = a.lu();
    let u = lu.u();
    let diag = u.diagonal();
    let (mut lo, mut hi) = (f64::INFINITY, 0.0_f64);
    for d in diag.iter() {
        lo = lo.min(d.abs());
        hi = hi.max(d.abs());
    }
    let ratio = if hi > 0.0 { lo / hi } else { 0.0 };
    // Below ~n eps the factorisation carries no digits of the smallest pivot.
    if ratio.is_nan() || ratio <= (n as f64) * f64::EPSILON {
        return Err(if ratio.is_nan() { 0.0 } else { ratio });
    }
    let rhs = DVector::from_iterator(n, f.iter().map(|v| -v));
    match lu.solve(&rhs) {
        Some(d) if d.iter().all(|v| v.is_finite()) => Ok(d),
        _ => Err(ratio),
    }
}

/// Newton shooting for a fixed point of `map` from `guess` (module docs). Deterministic: the
/// same map, guess and options give the same result bit for bit.
pub fn find_fixed_point<M: StepMap + ?Sized>(
    map: &M,
    guess: &[f64],
    opts: &NewtonOptions,
) -> Result<FixedPoint, NewtonError> {
    opts.validate()?;
    let n = map.dim();
    let mut z = guess.to_vec();
    let mut evaluations = 1;
    let mut step = map.apply(&z).map_err(|failure| NewtonError::StepFailed {
        stage: Stage::InitialGuess,
        z: z.clone(),
        failure,
    })?;
    let mut r = residual(&z, &step);
    let mut residuals = vec![r];
    let mut damping = Vec::new();
    let mut iterations = 0;
    loop {
        let converged = r <= opts.tol;
        if !converged && iterations == opts.max_iterations {
            return Err(NewtonError::NotConverged {
                iterations,
                residual: r,
                tol: opts.tol,
                z,
            });
        }
        let lin = linearize(
            map,
            &z,
            &JacobianOptions {
                method: opts.jacobian,
                rel_step: opts.rel_step,
            },
            Some(&step),
        )
        .map_err(newton_error)?;
        evaluations += lin.evaluations;
        if lin.jacobian.shape() != (n, n) {
            return Err(NewtonError::StepFailed {
                stage: Stage::Variational,
                z,
                failure: MapFailure::DimensionMismatch {
                    expected: n,
                    got: lin.jacobian.nrows(),
                },
            });
        }
        let jac = lin.jacobian;
        if converged {
            return Ok(FixedPoint {
                z,
                step,
                residual: r,
                residuals,
                damping,
                iterations,
                jacobian: jac,
                jacobian_method: lin.method,
                evaluations,
            });
        }
        iterations += 1;
        let f: Vec<f64> = step.z.iter().zip(&z).map(|(p, zi)| p - zi).collect();
        let mut d =
            newton_direction(&jac, &f).map_err(|pivot_ratio| NewtonError::SingularJacobian {
                iteration: iterations,
                pivot_ratio,
                z: z.clone(),
            })?;
        let dmax = d.amax();
        if dmax > opts.max_step {
            d *= opts.max_step / dmax;
        }
        // Backtracking line search on the residual.
        let mut a = 1.0;
        let mut last_failure: Option<MapFailure>;
        let accepted = loop {
            let trial: Vec<f64> = z.iter().zip(d.iter()).map(|(zi, di)| zi + a * di).collect();
            evaluations += 1;
            match map.apply(&trial) {
                Ok(s) => {
                    let rt = residual(&trial, &s);
                    last_failure = None;
                    if rt <= (1.0 - opts.armijo * a) * r {
                        break Some((trial, s, rt));
                    }
                }
                Err(e) => last_failure = Some(e),
            }
            if a * 0.5 < opts.min_damping {
                break None;
            }
            a *= 0.5;
        };
        let Some((zt, st, rt)) = accepted else {
            return Err(NewtonError::LineSearchFailed {
                iteration: iterations,
                residual: r,
                damping: a,
                z,
                last_failure,
            });
        };
        z = zt;
        step = st;
        r = rt;
        residuals.push(r);
        damping.push(a);
    }
}
