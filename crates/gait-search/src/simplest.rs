//! The simplest walking model of Garcia, Chatterjee, Ruina & Coleman (1998) (`MODEL.md`
//! section 9; the paper's ref. 10) as its own small hybrid system, integrated by the same
//! integrators with event location as the seven-link walker ([`integrators::Dop853`] by
//! default, [`integrators::Dopri5`] on request: [`SimplestOptions::method`]), and analysed by
//! the same [`StepMap`] / [`crate::newton`] / [`crate::floquet()`] code: the reference that
//! code is validated against.
//!
//! # Model
//! Two massless legs of length 1 hinged at a hip point mass; point-mass feet whose mass ratio to
//! the hip tends to 0; slope `gamma`; time in units of `sqrt(l/g)`. `theta` is the stance
//! leg's angle from the slope normal, `phi` the angle between the legs. The equations of motion
//! are Garcia et al. (1998), eq. (3), the `beta -> 0` limit of their full equations:
//!
//! ```text
//! theta'' = sin(theta - gamma)
//! phi''   = theta'' + theta'^2 sin(phi) - cos(theta - gamma) sin(phi)
//! ```
//!
//! # Heel-strike and the guard arming rule
//! Relative to the slope the swing foot is at height `cos(theta) - cos(theta - phi)
//! = 2 sin(phi/2) sin(g/2)` with `g = phi - 2 theta`, and (when `g = 0`) a distance
//! `-2 sin(theta)` ahead of the stance foot. It is at ground level when `phi = 0` (legs
//! parallel: the foot scuffs through the ground near mid-stance, which the model ignores) or
//! when `g = 0`, Garcia et al.'s collision condition `phi - 2 theta = 0`. At the period-one gait
//! of `gamma = 0.009`, `g` falls through 0 at `t ~ 1.81` with `theta ~ +0.014` (the foot dips
//! under the ground, *behind* the stance foot), `phi` falls through 0 at `t ~ 1.90` (it comes
//! back out), `theta` passes 0 at `t ~ 2.05`, and the heel strikes at `t ~ 3.88` with
//! `theta ~ -0.200`.
//!
//! The rule, by geometry and not by a time skip: the heel-strike guard is **armed when `theta`
//! falls through 0** (mid-stance: from then on a crossing of `g = 0` puts the swing foot ahead
//! of the stance foot); once armed, heel-strike is **`g` rising through 0**. With `theta < 0`
//! and `g = 0` the foot's height changes at the rate `sin(theta) g'`, so a rising `g` is the foot
//! coming *down* onto the slope; a falling `g` would be the foot rising out of it, and is not a
//! strike. A start with `theta <= 0` is armed from the start (the integrator's restart rule
//! keeps the `g = 0` of the section itself from firing).
//!
//! Garcia et al. (1998)'s heel-strike transition rule (conservation of angular momentum of the
//! whole walker about the new contact and of the trailing leg about the hip, with the foot mass
//! ratio `beta -> 0`; derived step by step in M. W. Gomes, "A derivation of the transition rule
//! at heelstrike ...", Cornell, 1999), applied to the state just before the strike:
//!
//! ```text
//! theta+  = -theta-
//! phi+    = -2 theta-
//! theta'+ = cos(2 theta-) theta'-
//! phi'+   = cos(2 theta-) (1 - cos(2 theta-)) theta'-
//! ```
//!
//! # Section
//! Just after heel-strike, `z = (theta, theta')` (names `theta`, `dtheta`); the rest of the
//! state follows from the transition rule: `phi = 2 theta`, `phi' = (1 - cos 2 theta) theta'`
//! ([`SimplestWalker::full_state`]). `step_time` is in units of `sqrt(l/g)`, `step_length` is
//! the distance between the feet at the strike, `2 sin(-theta-)` leg lengths (`2 sin(theta*)`
//! at a period-one gait).
//!
//! # Jacobian by the variational equations
//! [`SimplestWalker::linearized_step`] (and [`StepMap::variational_jacobian`]) integrates
//! `Phi = dx/dz` with the state ([`crate::jacobian`] for the method and sources). By hand,
//! with `s = sin(theta - gamma)`, `c = cos(theta - gamma)`, the vector field
//! `f = (theta', phi', s, s + theta'^2 sin phi - c sin phi)` has the Jacobian
//!
//! ```text
//!       [ 0                  0                           1                 0 ]
//! A  =  [ 0                  0                           0                 1 ]
//!       [ c                  0                           0                 0 ]
//!       [ c + s sin phi      (theta'^2 - c) cos phi      2 theta' sin phi  0 ]
//! ```
//!
//! (checked against differences of `f` in a unit test), `Phi(0) = ds/dz` for the section
//! parametrisation `s(theta, theta') = (theta, 2 theta, theta', (1 - cos 2 theta) theta')`:
//! columns `(1, 2, 0, 2 sin(2 theta) theta')` and `(0, 0, 1, 1 - cos 2 theta)`. The guard
//! `g = phi - 2 theta` has `g_x = (-2, 1, 0, 0)`; the transition rule `R` above has the
//! analytic Jacobian (rows `theta+, phi+, theta'+, phi'+`; `c2 = cos 2 theta-`,
//! `s2 = sin 2 theta-`)
//!
//! ```text
//!         [ -1                          0  0              0 ]
//! R_x  =  [ -2                          0  0              0 ]
//!         [ -2 s2 theta'-               0  c2             0 ]
//!         [ 2 s2 (2 c2 - 1) theta'-     0  c2 (1 - c2)    0 ]
//! ```
//!
//! exact, so no difference of the reset is needed. The arming event changes neither the state
//! nor the vector field (its saltation matrix is the identity), so only heel-strike has one.
//! The section coordinates are the components `theta+`, `theta'+` of
//! `dx+/dz = S Phi- + f+ dT/dz`.
//!
//! # Failures
//! The hip reaching the slope (`|theta| = pi/2`) is a fall ([`FailureKind::Fall`]); no
//! heel-strike within [`SimplestOptions::max_step_time`] is [`FailureKind::StepTime`]; an
//! integrator error is [`FailureKind::Numerical`].

use contact_phases::FailureKind;
use integrators::{Advance, Direction, Guard, Solver, SolverOptions, Stepper, System};

use nalgebra::DMatrix;

use crate::jacobian::{
    event_sensitivity, grazing, variational_solver, EventSensitivity, Linearizable, Linearization,
    Variational,
};
use crate::map::{check_section, numerical, MapFailure, MapStep, StepMap};

/// Coefficients of the asymptotic period-one gait of Garcia et al. (1998) (their analytic
/// small-`gamma` perturbation solution of the long-period gait; the 6-digit coefficients as
/// used in A. D. Horchler's `Passive-Dynamic-Walking`, `simpwm.m`, which cites the paper):
/// `theta* = A gamma^(1/3) + B gamma`, `theta'* = C theta*_0 + (C B + D) gamma` with
/// `theta*_0 = A gamma^(1/3)`.
const ASYMPTOTIC: [f64; 4] = [0.970_956, -0.270_837, -1.045_203, 1.062_895];

/// The integration method of a [`SimplestWalker`]: the integrators' own choice ([`Method::Rk4`]
/// needs a fixed step, which [`SimplestOptions`] does not give, so it fails as a numerical
/// error).
pub use integrators::Method;

/// Options of [`SimplestWalker`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimplestOptions {
    /// Relative tolerance of the integrator (default `1e-12`).
    pub rtol: f64,
    /// Absolute tolerance (default `1e-12`).
    pub atol: f64,
    /// Largest integrator step (default `0.25`). The guards change sign at most twice per
    /// half-period `pi` of the swing leg's linearised oscillation `phi'' ~ -phi`, so steps of
    /// `0.25 < pi/2` cannot jump over two crossings of one guard.
    pub h_max: f64,
    /// Longest step (default `20`, about five times the period-one step time `~3.9`); a step
    /// without heel-strike by then fails with `step-time`.
    pub max_step_time: f64,
    /// The integrator (default [`Method::Dop853`]; both use their default controller
    /// constants and locate events the same way).
    pub method: Method,
}

impl Default for SimplestOptions {
    fn default() -> Self {
        SimplestOptions {
            rtol: 1e-12,
            atol: 1e-12,
            h_max: 0.25,
            max_step_time: 20.0,
            method: Method::Dop853,
        }
    }
}

/// Invalid parameters of a [`SimplestWalker`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimplestError {
    /// A parameter is out of its domain.
    #[error("invalid {name} = {value}: {reason}")]
    Invalid {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: f64,
        /// The allowed range.
        reason: &'static str,
    },
}

/// One step of the simplest walker, with the state just before heel-strike.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimplestStep {
    /// The section state reached, `(theta+, theta'+)`.
    pub z: [f64; 2],
    /// The state just before heel-strike, `(theta-, phi-, theta'-, phi'-)`.
    pub before: [f64; 4],
    /// Heel-strike time (step time), `sqrt(l/g)`.
    pub step_time: f64,
    /// When the heel-strike guard was armed (`theta` through 0), `sqrt(l/g)`.
    pub arming_time: f64,
    /// Distance between the feet at the strike, `2 sin(-theta-)`, leg lengths.
    pub step_length: f64,
}

/// Garcia et al.'s simplest walker on a slope `gamma`: a 2-D [`StepMap`] at the heel-strike
/// section. Immutable and `Sync`.
#[derive(Debug, Clone, PartialEq)]
pub struct SimplestWalker {
    gamma: f64,
    opts: SimplestOptions,
}

/// Terminal guards before arming: `theta` falling through 0 (arming), `theta - pi/2` rising
/// and `theta + pi/2` falling (falls).
const GUARDS_UNARMED: [Guard; 3] = [
    Guard::terminal(Direction::Falling),
    Guard::terminal(Direction::Rising),
    Guard::terminal(Direction::Falling),
];
/// After arming: `g = phi - 2 theta` rising through 0 (heel-strike), then the falls.
const GUARDS_ARMED: [Guard; 3] = [
    Guard::terminal(Direction::Rising),
    Guard::terminal(Direction::Rising),
    Guard::terminal(Direction::Falling),
];

/// The ODE `y = (theta, phi, theta', phi')`, Garcia et al. (1998) eq. (3).
struct Dynamics {
    gamma: f64,
    armed: bool,
}

impl System for Dynamics {
    fn dim(&self) -> usize {
        4
    }

    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let (th, ph, thd, phd) = (y[0], y[1], y[2], y[3]);
        let (s, c) = (th - self.gamma).sin_cos();
        let sp = ph.sin();
        dy[0] = thd;
        dy[1] = phd;
        dy[2] = s;
        dy[3] = s + thd * thd * sp - c * sp;
    }

    fn guards(&self) -> &[Guard] {
        if self.armed {
            &GUARDS_ARMED
        } else {
            &GUARDS_UNARMED
        }
    }

    fn eval_guards(&mut self, _t: f64, y: &[f64], g: &mut [f64]) {
        let half_pi = std::f64::consts::FRAC_PI_2;
        g[0] = if self.armed { y[1] - 2.0 * y[0] } else { y[0] };
        g[1] = y[0] - half_pi;
        g[2] = y[0] + half_pi;
    }
}

impl AsMut<Dynamics> for Dynamics {
    fn as_mut(&mut self) -> &mut Dynamics {
        self
    }
}

impl Linearizable for Dynamics {
    fn jacobian(&mut self, _t: f64, y: &[f64], a: &mut [f64]) {
        jacobian_of_field(self.gamma, y, a)
    }

    /// `f` and `A phi_j` from one evaluation of the trigonometry, with `A`'s zeros skipped
    /// (the same numbers as the dense product: a unit test).
    fn rhs_variational(
        &mut self,
        _t: f64,
        y: &[f64],
        phi: &[f64],
        dy: &mut [f64],
        dphi: &mut [f64],
        _a: &mut [f64],
    ) {
        let (th, ph, thd, phd) = (y[0], y[1], y[2], y[3]);
        let (s, c) = (th - self.gamma).sin_cos();
        let (sp, cp) = ph.sin_cos();
        dy[0] = thd;
        dy[1] = phd;
        dy[2] = s;
        dy[3] = s + thd * thd * sp - c * sp;
        let (a30, a31, a32) = (c + s * sp, (thd * thd - c) * cp, 2.0 * thd * sp);
        for (p, d) in phi.chunks_exact(4).zip(dphi.chunks_exact_mut(4)) {
            d[0] = p[2];
            d[1] = p[3];
            d[2] = c * p[0];
            d[3] = a30 * p[0] + a31 * p[1] + a32 * p[2];
        }
    }
}

/// `A = df/dx` of Garcia et al.'s eq. (3) at `y` (module docs), row-major 4 x 4.
fn jacobian_of_field(gamma: f64, y: &[f64], a: &mut [f64]) {
    let (th, ph, thd) = (y[0], y[1], y[2]);
    let (s, c) = (th - gamma).sin_cos();
    let (sp, cp) = ph.sin_cos();
    a.fill(0.0);
    a[2] = 1.0;
    a[4 + 3] = 1.0;
    a[8] = c;
    a[12] = c + s * sp;
    a[12 + 1] = (thd * thd - c) * cp;
    a[12 + 2] = 2.0 * thd * sp;
}

/// One step of the simplest walker with its first-order sensitivities.
#[derive(Debug, Clone, PartialEq)]
pub struct SimplestLinearStep {
    /// The step (as [`SimplestWalker::step`], integrated with the sensitivities).
    pub step: SimplestStep,
    /// `dP/dz`, 2 x 2.
    pub jacobian: DMatrix<f64>,
    /// The heel-strike event's saltation matrix, `dT/dz` and `dx+/dz`.
    pub event: EventSensitivity,
}

impl SimplestWalker {
    /// The vector field `f(x)` of Garcia et al.'s eq. (3), `x = (theta, phi, theta', phi')`.
    pub fn vector_field(&self, x: [f64; 4]) -> [f64; 4] {
        let mut dy = [0.0; 4];
        Dynamics {
            gamma: self.gamma,
            armed: true,
        }
        .rhs(0.0, &x, &mut dy);
        dy
    }

    /// Its Jacobian `A = df/dx` (module docs), row-major.
    pub fn vector_field_jacobian(&self, x: [f64; 4]) -> [f64; 16] {
        let mut a = [0.0; 16];
        jacobian_of_field(self.gamma, &x, &mut a);
        a
    }

    /// The Jacobian `R_x` of the transition rule [`SimplestWalker::heel_strike`] at the
    /// pre-strike state (module docs), row-major.
    pub fn heel_strike_jacobian(before: [f64; 4]) -> [f64; 16] {
        let [th, _, thd, _] = before;
        let (s2, c2) = (2.0 * th).sin_cos();
        [
            -1.0,
            0.0,
            0.0,
            0.0,
            -2.0,
            0.0,
            0.0,
            0.0,
            -2.0 * s2 * thd,
            0.0,
            c2,
            0.0,
            2.0 * s2 * (2.0 * c2 - 1.0) * thd,
            0.0,
            c2 * (1.0 - c2),
            0.0,
        ]
    }

    /// One step from `z` with `dP/dz` by the variational equations and the heel-strike
    /// saltation matrix (module docs). One integration of the 12-dimensional augmented system
    /// (state and the two columns of `Phi`), the sensitivities outside error control.
    pub fn linearized_step(&self, z: &[f64]) -> Result<SimplestLinearStep, MapFailure> {
        check_section(z, 2)?;
        let (th, thd) = (z[0], z[1]);
        let x0 = Self::full_state([th, thd]);
        let (s2, c2) = (2.0 * th).sin_cos();
        let mut y0 = x0.to_vec();
        y0.extend_from_slice(&[1.0, 2.0, 0.0, 2.0 * s2 * thd]);
        y0.extend_from_slice(&[0.0, 0.0, 1.0, 1.0 - c2]);
        let solver =
            variational_solver(&self.solver_options(), 4, 12).map_err(|e| numerical(0.0, e))?;
        let mut sys = Variational::new(
            Dynamics {
                gamma: self.gamma,
                armed: x0[0] <= 0.0,
            },
            2,
        );
        let (event, arming_time) = self.run(solver, &mut sys, &y0)?;
        let step = Self::strike(&event.y, event.t, arming_time);
        let before = step.before;
        let phi = DMatrix::from_column_slice(4, 2, &event.y[4..12]);
        let r_x = DMatrix::from_row_slice(4, 4, &Self::heel_strike_jacobian(before));
        let f_minus = self.vector_field(before);
        let f_plus = self.vector_field(Self::heel_strike(before));
        let event_s = event_sensitivity(&r_x, &f_minus, &f_plus, &[-2.0, 1.0, 0.0, 0.0], &phi)
            .map_err(|rate| grazing(event.t, rate))?;
        let jacobian = DMatrix::from_fn(2, 2, |i, j| event_s.state[(2 * i, j)]);
        Ok(SimplestLinearStep {
            step,
            jacobian,
            event: event_s,
        })
    }

    fn solver_options(&self) -> SolverOptions {
        SolverOptions {
            method: self.opts.method,
            rtol: self.opts.rtol,
            atol: self.opts.atol,
            h_max: self.opts.h_max,
            ..SolverOptions::default()
        }
    }

    /// The walker on slope `gamma` (rad) with default options (`rtol = atol = 1e-12`).
    pub fn new(gamma: f64) -> Result<Self, SimplestError> {
        Self::with_options(gamma, SimplestOptions::default())
    }

    /// The walker with explicit options.
    pub fn with_options(gamma: f64, opts: SimplestOptions) -> Result<Self, SimplestError> {
        let bad = |name, value, reason| {
            Err(SimplestError::Invalid {
                name,
                value,
                reason,
            })
        };
        if !(gamma.is_finite() && gamma.abs() < std::f64::consts::FRAC_PI_2) {
            return bad("gamma", gamma, "must be finite with |gamma| < pi/2");
        }
        for (name, v) in [
            ("rtol", opts.rtol),
            ("atol", opts.atol),
            ("h_max", opts.h_max),
            ("max_step_time", opts.max_step_time),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(name, v, "must be positive and finite");
            }
        }
        Ok(SimplestWalker { gamma, opts })
    }

    /// The slope, rad.
    pub fn gamma(&self) -> f64 {
        self.gamma
    }

    /// The options.
    pub fn options(&self) -> &SimplestOptions {
        &self.opts
    }

    /// The full state `(theta, phi, theta', phi')` just after heel-strike for the section
    /// state `z = (theta, theta')`: `phi = 2 theta`, `phi' = (1 - cos 2 theta) theta'`
    /// (the transition rule with `theta- = -theta`).
    pub fn full_state(z: [f64; 2]) -> [f64; 4] {
        let [th, thd] = z;
        [th, 2.0 * th, thd, (1.0 - (2.0 * th).cos()) * thd]
    }

    /// The heel-strike transition rule (module docs) applied to the pre-strike state
    /// `(theta-, phi-, theta'-, phi'-)`: the full post-strike state.
    pub fn heel_strike(before: [f64; 4]) -> [f64; 4] {
        let [th, _, thd, _] = before;
        let c2 = (2.0 * th).cos();
        [-th, -2.0 * th, c2 * thd, c2 * (1.0 - c2) * thd]
    }

    /// Garcia et al. (1998)'s asymptotic (small-`gamma`) long-period gait:
    /// `theta* ~ 0.970956 gamma^(1/3) - 0.270837 gamma`,
    /// `theta'* ~ -1.045203 (0.970956 gamma^(1/3)) + (-1.045203 (-0.270837) + 1.062895) gamma`,
    /// correct to `O(gamma^(5/3))`. A starting guess for Newton that does not depend on any
    /// numerically computed gait.
    pub fn asymptotic_gait(gamma: f64) -> [f64; 2] {
        let [a, b, c, d] = ASYMPTOTIC;
        let t0 = a * gamma.cbrt();
        [t0 + b * gamma, c * t0 + (c * b + d) * gamma]
    }

    /// One step from `z = (theta, theta')` just after heel-strike, with its details.
    pub fn step(&self, z: &[f64]) -> Result<SimplestStep, MapFailure> {
        check_section(z, 2)?;
        // DOP853's dense output is lazy: the interpolant is only formed where events are located.
        let solver = Solver::new(&self.solver_options()).map_err(|e| numerical(0.0, e))?;
        let y0 = Self::full_state([z[0], z[1]]);
        let mut sys = Dynamics {
            gamma: self.gamma,
            armed: y0[0] <= 0.0,
        };
        let (event, arming_time) = self.run(solver, &mut sys, &y0)?;
        Ok(Self::strike(&event.y, event.t, arming_time))
    }

    /// The step's record from the heel-strike event's state `y` (the first 4 components).
    fn strike(y: &[f64], t: f64, arming_time: f64) -> SimplestStep {
        let before = [y[0], y[1], y[2], y[3]];
        let after = Self::heel_strike(before);
        SimplestStep {
            z: [after[0], after[2]],
            before,
            step_time: t,
            arming_time,
            step_length: 2.0 * (-before[0]).sin(),
        }
    }

    /// Integrates `sys` (the walker, or the walker with its variational equations) from `y0`
    /// to heel-strike: the event and the arming time.
    fn run<S: System + AsMut<Dynamics>>(
        &self,
        mut solver: Solver,
        sys: &mut S,
        y0: &[f64],
    ) -> Result<(integrators::Event, f64), MapFailure> {
        let t_end = self.opts.max_step_time;
        solver.init(sys, 0.0, y0).map_err(|e| numerical(0.0, e))?;
        let mut arming_time = 0.0;
        loop {
            let event = match solver.advance(sys, t_end, &mut ()) {
                Ok(Advance::Event(e)) => e,
                // (`()` never interrupts.)
                Ok(Advance::StopTime | Advance::Interrupted) => {
                    return Err(MapFailure::StepFailed {
                        kind: FailureKind::StepTime,
                        t: solver.t(),
                        detail: format!("no heel-strike within {t_end} (units sqrt(l/g))"),
                    })
                }
                Err(e) => return Err(numerical(solver.t(), e)),
            };
            match event.guard {
                0 if !sys.as_mut().armed => {
                    // Mid-stance: arm the heel-strike guard and go on from the event.
                    arming_time = event.t;
                    sys.as_mut().armed = true;
                    solver
                        .reset(sys, event.t, &event.y)
                        .map_err(|e| numerical(event.t, e))?;
                }
                0 => return Ok((event, arming_time)),
                _ => {
                    return Err(MapFailure::StepFailed {
                        kind: FailureKind::Fall,
                        t: event.t,
                        detail: format!(
                            "the hip reached the slope (theta = {:.4} rad)",
                            event.y[0]
                        ),
                    })
                }
            }
        }
    }
}

impl StepMap for SimplestWalker {
    fn dim(&self) -> usize {
        2
    }

    fn names(&self) -> Vec<String> {
        vec!["theta".into(), "dtheta".into()]
    }

    fn apply(&self, z: &[f64]) -> Result<MapStep, MapFailure> {
        let s = self.step(z)?;
        Ok(MapStep {
            z: s.z.to_vec(),
            step_time: s.step_time,
            step_length: s.step_length,
            record: None,
        })
    }

    fn variational_jacobian(&self, z: &[f64]) -> Option<Result<Linearization, MapFailure>> {
        Some(self.linearized_step(z).map(|l| {
            Linearization::variational(&l.step.z, l.step.step_time, l.step.step_length, l.jacobian)
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transition_rule_maps_onto_the_section_parametrisation() {
        // After a strike, (theta, phi, theta', phi') must be full_state(theta, theta').
        let after = SimplestWalker::heel_strike([-0.2, -0.4, -0.21, 0.01]);
        let full = SimplestWalker::full_state([after[0], after[2]]);
        for (a, b) in after.iter().zip(full) {
            assert!((a - b).abs() <= 4.0 * f64::EPSILON, "{after:?} vs {full:?}");
        }
    }

    #[test]
    fn both_methods_give_the_same_step() {
        // The map at the stable gait of gamma = 0.009 (SciPy's fixed point, module docs of the
        // Garcia test): both integrators at 1e-12 agree to their accuracy.
        let z = [0.2003109005450036, -0.1998324730056512];
        let step = |method| {
            let o = SimplestOptions {
                method,
                ..SimplestOptions::default()
            };
            SimplestWalker::with_options(0.009, o)
                .unwrap()
                .step(&z)
                .unwrap()
        };
        let (a, b) = (step(Method::Dop853), step(Method::Dopri5));
        assert_eq!(SimplestOptions::default().method, Method::Dop853);
        assert!((a.step_time - b.step_time).abs() < 1e-11, "{a:?} {b:?}");
        assert!((a.arming_time - b.arming_time).abs() < 1e-11, "{a:?} {b:?}");
        for (x, y) in a.z.iter().zip(b.z) {
            assert!((x - y).abs() < 1e-11, "{a:?} {b:?}");
        }
        // And P(z*) = z*.
        assert!(
            (a.z[0] - z[0]).abs() < 1e-11 && (a.z[1] - z[1]).abs() < 1e-11,
            "{a:?}"
        );
    }

    #[test]
    fn vector_field_jacobian_matches_differences() {
        let w = SimplestWalker::new(0.009).unwrap();
        for x in [
            [0.2, 0.4, -0.2, 0.03],
            [-0.15, -0.35, -0.3, 0.4],
            [0.01, -0.2, 0.5, -1.0],
        ] {
            let a = w.vector_field_jacobian(x);
            for j in 0..4 {
                let h = 1e-6;
                let (mut xp, mut xm) = (x, x);
                xp[j] += h;
                xm[j] -= h;
                let (fp, fm) = (w.vector_field(xp), w.vector_field(xm));
                for i in 0..4 {
                    let d = (fp[i] - fm[i]) / (2.0 * h);
                    assert!((a[4 * i + j] - d).abs() < 1e-9, "A[{i}][{j}] at {x:?}");
                }
            }
        }
    }

    #[test]
    fn structured_variational_rhs_is_the_dense_product() {
        let mut sys = Dynamics {
            gamma: 0.009,
            armed: true,
        };
        let phi = [0.3, -1.2, 0.7, 2.0, -0.4, 0.9, 1.1, -0.6];
        let d =
            crate::jacobian::variational_rhs_discrepancy(&mut sys, &[0.2, 0.4, -0.2, 0.03], &phi);
        assert!(d <= 4.0 * f64::EPSILON, "{d:e}");
    }

    #[test]
    fn heel_strike_jacobian_matches_differences() {
        let before = [-0.2, -0.4, -0.21, 0.05];
        let r = SimplestWalker::heel_strike_jacobian(before);
        for j in 0..4 {
            let h = 1e-6;
            let (mut xp, mut xm) = (before, before);
            xp[j] += h;
            xm[j] -= h;
            let (fp, fm) = (
                SimplestWalker::heel_strike(xp),
                SimplestWalker::heel_strike(xm),
            );
            for i in 0..4 {
                let d = (fp[i] - fm[i]) / (2.0 * h);
                assert!((r[4 * i + j] - d).abs() < 1e-9, "R_x[{i}][{j}]");
            }
        }
    }

    #[test]
    fn rejects_bad_parameters() {
        assert!(SimplestWalker::new(f64::NAN).is_err());
        assert!(SimplestWalker::new(2.0).is_err());
        let o = SimplestOptions {
            rtol: -1.0,
            ..SimplestOptions::default()
        };
        assert!(matches!(
            SimplestWalker::with_options(0.009, o),
            Err(SimplestError::Invalid { name: "rtol", .. })
        ));
    }
}
