//! Jacobians `dP/dz` of step maps: central differences (every map) or the variational
//! equations with saltation matrices (maps that implement them).
//!
//! # Central differences
//! Column `j` of `dP/dz` is `(P(z + h_j e_j) - P(z - h_j e_j)) / (2 h_j)`,
//! `h_j = rel_step * max(1, |z_j|)` (default `1e-6`; the error model is in [`crate::newton`]):
//! `2 n` evaluations of the map, about 8 digits.
//!
//! # Variational equations and saltation (trajectory sensitivities)
//! A step of a hybrid map is: the section parametrisation `x0 = s(z)`, the flow
//! `x' = f(x)` (with non-terminal "events" that change nothing in the state, e.g. arming a
//! guard) up to the first time `T(z)` at which the guard `g(x) = 0` fires, the reset
//! `x+ = R(x-)` (impact and leg swap), and the section coordinates `P(z) = pi(x+)`.
//!
//! 1. *Flow.* `Phi(t) = dx(t)/dz` obeys the variational equation `Phi' = A(x(t)) Phi`,
//!    `A = df/dx`, `Phi(0) = ds/dz` (an `n x k` matrix for `k` section coordinates). It is
//!    integrated together with `x`, as one `n + n k` system, by the same integrator and event
//!    location (the private `Variational` system).
//! 2. *Event time.* Differentiating `g(x(T(z), z)) = 0` gives
//!    `g_x (f- dT/dz + Phi-) = 0`, i.e. `dT/dz = -g_x Phi- / (g_x f-)` (defined unless the
//!    trajectory grazes the guard, `g_x f- = 0`).
//! 3. *Saltation.* A perturbation `dx-` at the event, compared at a *fixed* time with the
//!    perturbed trajectory after its (earlier or later) reset, is mapped by the saltation
//!    matrix (Aizerman & Gantmacher 1958; Leine & Nijmeijer 2004, *Dynamics and Bifurcations
//!    of Non-Smooth Mechanical Systems*, section 7.1; Hiskens & Pai 2000, "Trajectory
//!    sensitivity analysis of hybrid systems", IEEE TCAS-I 47(2), eq. 17)
//!    `S = R_x + (f+ - R_x f-) g_x / (g_x f-)`, `f+ = f(R(x-))`, `f- = f(x-)`.
//! 4. *Section projection.* The map is not taken at a fixed time but at the event: the image
//!    point moves along the flow by `f+ dT/dz` relative to the fixed-time comparison, so
//!    `dx+/dz = S Phi- + f+ dT/dz` and `dP/dz = pi_x (S Phi- + f+ dT/dz)`. (Expanding `S`:
//!    `dx+/dz = R_x (Phi- + f- dT/dz)`, the chain rule through the event time.)
//!
//! What the integration computes is the derivative of the *discrete* flow with the step
//! sequence held fixed: a Runge-Kutta method applied to the system augmented with its
//! variational equation gives exactly the linearisation of the method's own step
//! (the derivative of an explicit Runge-Kutta step is the same Runge-Kutta step of the
//! variational equation; Hairer, Norsett & Wanner, vol. I, section II.6, "internal numerical
//! differentiation", Bock 1981). The sensitivity components are therefore excluded from error
//! control (`variational_solver`): the step sizes are the ones the state alone selects, at
//! the same effective tolerance as [`crate::StepMap::apply`], and the sensitivities are as
//! accurate as the state (the local error of `Phi` is the derivative of the local error of
//! `x`). The one piece of `dP/dz` a difference quotient of the map contains and this does not
//! is the derivative of the step-size sequence with respect to `z`, an effect of the size of
//! the tolerance.

use integrators::{Guard, Solver, System};
use nalgebra::DMatrix;
use serde::Serialize;

use crate::map::{MapFailure, MapStep, StepMap};

/// The default relative difference step, `1e-6` (module docs of [`crate::newton`]).
pub const DEFAULT_REL_STEP: f64 = 1e-6;

/// How `dP/dz` is computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum JacobianMethod {
    /// The map's variational equations where it has them and they are the cheaper
    /// ([`StepMap::variational_jacobian`], [`StepMap::variational_by_default`]: the simplest
    /// walker, the compass gait's reduced map, the general engine's section with the trailing
    /// foot in the air), else central differences, which also take over where that pass
    /// fails (default).
    #[default]
    Auto,
    /// The variational equations with saltation matrices; an error for a map without them.
    Variational,
    /// Central differences, `2 dim` evaluations of the map.
    Differences,
}

impl JacobianMethod {
    /// `auto`, `variational`, `differences`.
    pub fn name(self) -> &'static str {
        match self {
            JacobianMethod::Auto => "auto",
            JacobianMethod::Variational => "variational",
            JacobianMethod::Differences => "differences",
        }
    }
}

/// Options of [`StepMap::jacobian`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JacobianOptions {
    /// The method (default [`JacobianMethod::Auto`]).
    pub method: JacobianMethod,
    /// Relative step of the central differences (default [`DEFAULT_REL_STEP`]).
    pub rel_step: f64,
}

impl Default for JacobianOptions {
    fn default() -> Self {
        JacobianOptions {
            method: JacobianMethod::Auto,
            rel_step: DEFAULT_REL_STEP,
        }
    }
}

/// A step of the map with its Jacobian.
#[derive(Debug, Clone, PartialEq)]
pub struct Linearization {
    /// The step from `z`, `P(z)`.
    pub step: MapStep,
    /// `dP/dz` (row `i`, column `j`: `dP_i / dz_j`).
    pub jacobian: DMatrix<f64>,
    /// How it was computed ([`JacobianMethod::Variational`] or
    /// [`JacobianMethod::Differences`]).
    pub method: JacobianMethod,
    /// Map evaluations spent (1 for the variational equations: one augmented step).
    pub evaluations: usize,
}

impl Linearization {
    /// The result of one augmented step of the variational equations: the next section state
    /// `z`, the step's time and length, and `dP/dz`.
    pub fn variational(
        z: &[f64],
        step_time: f64,
        step_length: f64,
        jacobian: DMatrix<f64>,
    ) -> Self {
        Linearization {
            step: MapStep {
                z: z.to_vec(),
                step_time,
                step_length,
                record: None,
            },
            jacobian,
            method: JacobianMethod::Variational,
            evaluations: 1,
        }
    }
}

/// Why a Jacobian could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum JacobianError {
    /// [`JacobianMethod::Variational`] asked of a map that has no variational equations.
    #[error("this step map has no variational equations (use --jacobian differences)")]
    NoVariational,
    /// The relative difference step is not in `(0, 1)`.
    #[error("invalid relative difference step {0}: must be in (0, 1)")]
    InvalidStep(f64),
    /// The map failed at `z` (the variational step or the step itself, `column: None`) or at a
    /// difference point of column `column`.
    #[error("the step map failed {} (z = {z:?}): {failure}", match .column {
        Some(c) => format!("at a difference point of Jacobian column {c}"),
        None => "in the linearised step".to_string(),
    })]
    StepFailed {
        /// The difference column, `None` at `z` itself.
        column: Option<usize>,
        /// Where it failed.
        z: Vec<f64>,
        /// How.
        failure: MapFailure,
    },
}

/// `dP/dz` at `z` by central differences with `h_j = rel_step * max(1, |z_j|)`, `h_j`
/// rounded so that `z_j +- h_j` are exact (the divisor is the difference actually taken).
/// Costs `2 dim` map evaluations.
pub fn central_differences<M: StepMap + ?Sized>(
    map: &M,
    z: &[f64],
    rel_step: f64,
) -> Result<DMatrix<f64>, JacobianError> {
    if !(rel_step.is_finite() && rel_step > 0.0 && rel_step < 1.0) {
        return Err(JacobianError::InvalidStep(rel_step));
    }
    let n = z.len();
    let mut jac = DMatrix::zeros(n, n);
    let mut zp = z.to_vec();
    for j in 0..n {
        let h = rel_step * z[j].abs().max(1.0);
        let (plus, minus) = (z[j] + h, z[j] - h);
        let eval = |v: f64, zp: &mut Vec<f64>| {
            zp[j] = v;
            map.apply(zp).map_err(|failure| JacobianError::StepFailed {
                column: Some(j),
                z: zp.clone(),
                failure,
            })
        };
        let sp = eval(plus, &mut zp)?;
        let sm = eval(minus, &mut zp)?;
        zp[j] = z[j];
        if sp.z.len() != n || sm.z.len() != n {
            return Err(JacobianError::StepFailed {
                column: Some(j),
                z: zp,
                failure: MapFailure::DimensionMismatch {
                    expected: n,
                    got: sp.z.len().min(sm.z.len()),
                },
            });
        }
        let width = plus - minus;
        for i in 0..n {
            jac[(i, j)] = (sp.z[i] - sm.z[i]) / width;
        }
    }
    Ok(jac)
}

/// The dispatch behind [`StepMap::jacobian`]; with `known`, the step at `z` already computed
/// (Newton has it), central differences spend no evaluation at `z` itself.
pub(crate) fn linearize<M: StepMap + ?Sized>(
    map: &M,
    z: &[f64],
    opts: &JacobianOptions,
    known: Option<&MapStep>,
) -> Result<Linearization, JacobianError> {
    let failed = |failure| JacobianError::StepFailed {
        column: None,
        z: z.to_vec(),
        failure,
    };
    let variational = match opts.method {
        JacobianMethod::Variational => true,
        JacobianMethod::Auto => map.variational_by_default(),
        JacobianMethod::Differences => false,
    };
    if variational {
        match map.variational_jacobian(z) {
            Some(Ok(l)) => return Ok(l),
            // Asked for: its failure is the answer. Under `Auto` the differences get their
            // turn (a chain the variational pass cannot follow, e.g. a segment it cannot
            // differentiate, is not a failure of the map); they fail in turn if the step does.
            Some(Err(e)) if opts.method == JacobianMethod::Variational => return Err(failed(e)),
            None if opts.method == JacobianMethod::Variational => {
                return Err(JacobianError::NoVariational)
            }
            Some(Err(_)) | None => {}
        }
    }
    let jacobian = central_differences(map, z, opts.rel_step)?;
    let (step, evaluations) = match known {
        Some(s) => (s.clone(), 2 * z.len()),
        None => (map.apply(z).map_err(failed)?, 2 * z.len() + 1),
    };
    Ok(Linearization {
        step,
        jacobian,
        method: JacobianMethod::Differences,
        evaluations,
    })
}

/// A system augmented with its variational equation: the state `x` (dimension `n`) followed
/// by the `k` columns of `Phi = dx/dz`, column by column, `Phi_j' = A(x) Phi_j`. Guards are
/// the inner system's, on `x`.
pub(crate) struct Variational<S> {
    /// The system.
    pub inner: S,
    n: usize,
    k: usize,
    /// `A = df/dx`, row-major `n x n` (scratch, so the right-hand side does not allocate).
    a: Vec<f64>,
}

/// A system whose vector field has an analytic Jacobian.
pub(crate) trait Linearizable: System {
    /// `A = df/dx` at `(t, x)`, row-major `n x n`, into `a`.
    fn jacobian(&mut self, t: f64, x: &[f64], a: &mut [f64]);

    /// `dx = f(t, x)` and, for the columns `phi_j` of `phi` (length `n` each), `dphi_j =
    /// A phi_j`. The default evaluates [`System::rhs`] and [`Linearizable::jacobian`] (into
    /// the scratch `a`) and multiplies; a system overrides it to share the work of `f` and
    /// `A` (the trigonometry, a solve) and to use the structure of `A`.
    fn rhs_variational(
        &mut self,
        t: f64,
        x: &[f64],
        phi: &[f64],
        dx: &mut [f64],
        dphi: &mut [f64],
        a: &mut [f64],
    ) {
        let n = x.len();
        self.rhs(t, x, dx);
        self.jacobian(t, x, a);
        for (col, dcol) in phi.chunks_exact(n).zip(dphi.chunks_exact_mut(n)) {
            for (row, d) in a.chunks_exact(n).zip(dcol.iter_mut()) {
                *d = row.iter().zip(col).map(|(a, p)| a * p).sum();
            }
        }
    }
}

impl<S: System> Variational<S> {
    /// `inner` with `k` sensitivity columns.
    pub fn new(inner: S, k: usize) -> Self {
        let n = inner.dim();
        Variational {
            inner,
            n,
            k,
            a: vec![0.0; n * n],
        }
    }
}

impl<S> AsMut<S> for Variational<S> {
    fn as_mut(&mut self) -> &mut S {
        &mut self.inner
    }
}

impl<S: Linearizable> System for Variational<S> {
    fn dim(&self) -> usize {
        self.n * (1 + self.k)
    }

    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
        let n = self.n;
        let (x, phi) = y.split_at(n);
        let (dx, dphi) = dy.split_at_mut(n);
        self.inner.rhs_variational(t, x, phi, dx, dphi, &mut self.a);
    }

    fn guards(&self) -> &[Guard] {
        self.inner.guards()
    }

    fn eval_guards(&mut self, t: f64, y: &[f64], g: &mut [f64]) {
        self.inner.eval_guards(t, &y[..self.n], g)
    }

    fn eval_sampled_guards(&mut self, t: f64, y: &[f64], g: &mut [f64]) {
        self.inner.eval_sampled_guards(t, &y[..self.n], g)
    }
}

/// A solver for a [`Variational`] system of state dimension `n` and total dimension `total`,
/// with the sensitivities excluded from error control (module docs). Hairer's error norm is
/// the root mean square over all `total` components; the uncontrolled ones add nothing to the
/// sum but count in the mean, so the state's tolerances are scaled by `sqrt(n / total)` to
/// give the state exactly the error norm, hence the step sizes, of the plain system.
/// `rk4` has no error control and is built as `base` says. The one solver of this kind,
/// shared with the general engine's ([`contact_phases::variational::variational_solver`]).
pub(crate) fn variational_solver(
    base: &integrators::SolverOptions,
    n: usize,
    total: usize,
) -> Result<Solver, integrators::Error> {
    contact_phases::variational::variational_solver(base, n, total)
}

/// The sensitivity of the post-event state to the section coordinates (module docs, steps
/// 2-4): `dx+/dz = S Phi- + f+ dT/dz` with the saltation matrix `S`, and `dT/dz`.
#[derive(Debug, Clone, PartialEq)]
pub struct EventSensitivity {
    /// The saltation matrix `S = R_x + (f+ - R_x f-) g_x / (g_x f-)`, `n x n`.
    pub saltation: DMatrix<f64>,
    /// `dT/dz = -g_x Phi- / (g_x f-)`, `1 x k`.
    pub time: DMatrix<f64>,
    /// `dx+/dz`, `n x k`.
    pub state: DMatrix<f64>,
}

/// The event sensitivity (module docs) from the reset's Jacobian `r_x` (`n x n`), the vector
/// fields `f_minus = f(x-)`, `f_plus = f(R(x-))`, the guard gradient `g_x` and
/// `phi_minus = dx-/dz` (`n x k`). `Err(g_x f-)` when the trajectory grazes the guard
/// (`|g_x f-|` below `1e-12 |g_x| |f-|`) or a result is not finite.
pub fn event_sensitivity(
    r_x: &DMatrix<f64>,
    f_minus: &[f64],
    f_plus: &[f64],
    g_x: &[f64],
    phi_minus: &DMatrix<f64>,
) -> Result<EventSensitivity, f64> {
    let n = f_minus.len();
    let fm = DMatrix::from_column_slice(n, 1, f_minus);
    let fp = DMatrix::from_column_slice(n, 1, f_plus);
    let gx = DMatrix::from_row_slice(1, n, g_x);
    let rate = (&gx * &fm)[(0, 0)];
    let floor = 1e-12 * gx.norm() * fm.norm();
    if rate.is_nan() || rate.abs() <= floor || floor.is_nan() {
        return Err(rate);
    }
    let saltation = r_x + (&fp - r_x * &fm) * &gx / rate;
    let time = -(&gx * phi_minus) / rate;
    let state = &saltation * phi_minus + &fp * &time;
    if saltation.iter().chain(state.iter()).any(|v| !v.is_finite()) {
        return Err(rate);
    }
    Ok(EventSensitivity {
        saltation,
        time,
        state,
    })
}

/// The map failure of a grazing (or non-finite) event in a linearised step.
pub(crate) fn grazing(t: f64, rate: f64) -> MapFailure {
    MapFailure::StepFailed {
        kind: contact_phases::FailureKind::Numerical,
        t,
        detail: format!(
            "the event's guard rate g_x f- = {rate:e}: the trajectory grazes the guard, the \
             step map is not differentiable here"
        ),
    }
}

/// `max |.|` between a system's [`Linearizable::rhs_variational`] and the default (dense)
/// one at `x` with the columns `phi`: for the tests of the overrides.
#[cfg(test)]
pub(crate) fn variational_rhs_discrepancy<S: Linearizable>(
    sys: &mut S,
    x: &[f64],
    phi: &[f64],
) -> f64 {
    struct Dense<'a, S>(&'a mut S);
    impl<S: Linearizable> System for Dense<'_, S> {
        fn dim(&self) -> usize {
            self.0.dim()
        }
        fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
            self.0.rhs(t, y, dy)
        }
    }
    impl<S: Linearizable> Linearizable for Dense<'_, S> {
        fn jacobian(&mut self, t: f64, x: &[f64], a: &mut [f64]) {
            self.0.jacobian(t, x, a)
        }
    }
    let n = x.len();
    let mut a = vec![0.0; n * n];
    let (mut dx1, mut dp1) = (vec![0.0; n], vec![0.0; phi.len()]);
    let (mut dx2, mut dp2) = (dx1.clone(), dp1.clone());
    sys.rhs_variational(0.0, x, phi, &mut dx1, &mut dp1, &mut a);
    Dense(sys).rhs_variational(0.0, x, phi, &mut dx2, &mut dp2, &mut a);
    dx1.iter()
        .chain(&dp1)
        .zip(dx2.iter().chain(&dp2))
        .map(|(u, v)| (u - v).abs())
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn saltation_of_a_bouncing_ball_is_the_textbook_matrix() {
        // Ball x = (height, velocity), f = (v, -1) (unit gravity), guard g = height, reset
        // v+ = -e v-: the classic example (Leine & Nijmeijer 2004, section 7.1), with
        // S = [[-e, 0], [-(1 + e) / v-, -e]].
        let (e, v) = (0.5, -2.0);
        let r_x = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -e]);
        let f_minus = [v, -1.0];
        let f_plus = [-e * v, -1.0];
        let s = event_sensitivity(
            &r_x,
            &f_minus,
            &f_plus,
            &[1.0, 0.0],
            &DMatrix::identity(2, 2),
        )
        .unwrap();
        // f+ - R_x f- = (-e v - v, -1 - e); divided by g_x f- = v.
        let expect = [-e, 0.0, (-1.0 - e) / v, -e];
        for (a, b) in s
            .saltation
            .iter()
            .zip(DMatrix::from_row_slice(2, 2, &expect).iter())
        {
            assert!((a - b).abs() < 1e-15, "{}", s.saltation);
        }
        // Grazing is an error, not a division by zero.
        assert!(event_sensitivity(
            &r_x,
            &[0.0, -1.0],
            &f_plus,
            &[1.0, 0.0],
            &DMatrix::identity(2, 2)
        )
        .is_err());
    }
}
