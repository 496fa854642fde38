//! The compass gait (`MODEL.md` section 9; Goswami, Thuilot & Espiau 1998) in reduced
//! coordinates: the fast path of a walker configuration whose topology is the compass gait
//! (no knees, point feet, no upper body) and which has no hip torque.
//!
//! The general engine ([`crate::WalkerMap`]) integrates the compass gait as the seven-link
//! machinery does: the 4 coordinates `(x_h, y_h, theta1, theta2)` with the stance foot held by
//! two Lagrange multipliers (eq. 11 of the paper), one KKT solve per right-hand side. With one
//! point foot pinned the hip follows from `theta1`, and the motion is a 2-DoF ODE in
//! `(theta1, theta2)` with a closed-form mass matrix. This module integrates that ODE with the
//! same integrators and event location, and applies the same impact law, so it computes the
//! same step map as the general engine (a test checks the fixed point, multipliers and step to
//! the integrator's accuracy) at a tenth of the cost.
//!
//! # Model
//! Ground frame with `x` down the slope and gravity `g (sin gamma, -cos gamma)` (as
//! `biped-model`). Leg angles from the slope normal, the leg pointing from the hip to its foot
//! along `u(theta) = (sin theta, -cos theta)`. Every body is a point mass (as in
//! `biped-model`): the hip `m_H`, and on each leg the masses `m_k` at distances `r_k` from the
//! hip (thigh, shank and foot point masses). With the stance foot at the origin the hip is at
//! `-l u(theta1)`. Let, per leg,
//!
//! ```text
//! m  = sum m_k,   S = sum m_k r_k,   J = sum m_k r_k^2          (about the hip)
//! S1 = sum m_k (l - r_k),   J1 = sum m_k (l - r_k)^2             (stance leg about its foot)
//! A  = m_H l + S1 + m l                                           (first moment of everything
//!                                                                  carried by the stance leg)
//! ```
//!
//! The Lagrangian `T - V` with
//! `T = 1/2 [(m_H + m) l^2 + J1] w1^2 - l S cos(theta1 - theta2) w1 w2 + 1/2 J w2^2` and
//! `V = g [A cos(theta1 - gamma) - S cos(theta2 - gamma)]` gives
//!
//! ```text
//! [ (m_H+m) l^2 + J1        -l S cos(theta1-theta2) ] [w1']   [  l S sin(theta1-theta2) w2^2 + g A sin(theta1-gamma) ]
//! [ -l S cos(theta1-theta2)  J                      ] [w2'] = [ -l S sin(theta1-theta2) w1^2 - g S sin(theta2-gamma) ]
//! ```
//!
//! (for `m_H = 1`, massless legs and `l = g = 1` the first row is the simplest walker's
//! `theta'' = sin(theta - gamma)`). The stance foot's normal reaction (ground frame) is the
//! walker's total mass times the normal acceleration of its centre of mass plus the normal
//! weight:
//! `N = -A (w1' sin theta1 + w1^2 cos theta1) + S (w2' sin theta2 + w2^2 cos theta2)
//!  + m_tot g cos gamma`.
//!
//! # Events (as the general engine, `MODEL.md` 6 with touchdown `emerge`)
//! - arming: the swing ankle `ARM_MARGIN l = 1e-6 l` ahead of the stance ankle,
//!   `sin theta2 - sin theta1 = 1e-6` rising;
//! - once armed, foot-strike: the swing foot's height `l (cos theta1 - cos theta2)` through 0
//!   from either side (the crossing at the arming instant itself does not count: the
//!   integrator's restart rule); a crossing with the swing ankle no longer ahead (the swing
//!   leg flew back) is scuffing: the foot is disarmed until its ankle is ahead again;
//! - failures: a leg angle leaving `[-fall_angle, fall_angle]` (fall), `N` falling through 0
//!   (running: no contact left), the kinetic energy falling below `stop_energy` (stopped), no
//!   strike within `max_step_time` (step-time).
//!
//! # Impact (eq. 15 with the new contact only)
//! Fully inelastic at the new stance foot, with the trailing foot released: the impulse acts at
//! the new contact only, so the angular momentum of the whole walker about the new contact and
//! that of the trailing leg about the hip are conserved. These two linear conditions give the
//! post-impact rates; the legs are then renamed (the section state is
//! `(theta1, theta2, dtheta1, dtheta2)` of the new stance and swing legs, as
//! [`crate::WalkerMap`] with a trailing foot in the air). The impulse rule of the general
//! engine is checked, not assumed: the new contact's normal impulse must push and the trailing
//! foot must leave the ground; otherwise the step is outside this reduced path and fails with
//! [`FailureKind::Numerical`] saying so (use [`crate::WalkerMap`] there).
//!
//! # Jacobian by the variational equations
//! [`CompassGait::linearized_step`] (and [`StepMap::variational_jacobian`]) integrates
//! `Phi = dx/dz` (`Phi(0) = I`: the section is the full state) with the state, and applies the
//! saltation matrix at foot-strike ([`crate::jacobian`] for the method and sources). With
//! `M(theta) w' = F(theta, w)` as above, `M` depends on `d = theta1 - theta2` only through
//! `M12 = -l S cos d`, so (`a = (w1', w2')`)
//!
//! ```text
//! da/dtheta1 = M^-1 (dF/dtheta1 - l S sin d (a2, a1)),
//! da/dtheta2 = M^-1 (dF/dtheta2 + l S sin d (a2, a1)),   da/dw = M^-1 dF/dw,
//! dF1/dtheta1 =  l S cos d w2^2 + g A cos(theta1 - gamma),  dF1/dtheta2 = -l S cos d w2^2,
//! dF2/dtheta1 = -l S cos d w1^2,  dF2/dtheta2 = l S cos d w1^2 - g S cos(theta2 - gamma),
//! dF1/dw2 = 2 l S sin d w2,  dF2/dw1 = -2 l S sin d w1,  dF1/dw1 = dF2/dw2 = 0
//! ```
//!
//! (checked against differences of the accelerations in a unit test). The strike guard
//! `g = l (cos theta1 - cos theta2)` has `g_x = l (-sin theta1, sin theta2, 0, 0)`; the
//! arming and scuff events change neither the state nor the vector field (identity saltation).
//! The reset `R(x-) = (theta2, theta1, w2+, w1+)` is the leg swap after the impact law; the
//! post-impact rates are linear in the pre-impact rates (both momenta are linear in the
//! velocities), so their derivatives with respect to `(w1, w2)` are the impact law applied to
//! unit rates, exactly. Their derivatives with respect to the angles go through a 2 x 2 solve
//! of sums over the point masses; they are taken by a fourth-order central difference of the
//! reset alone, `(-R(x + 2h) + 8 R(x + h) - 8 R(x - h) + R(x - 2h)) / (12 h)` with
//! `h = 1e-3` rad: truncation `h^4 |R^(5)| / 30 ~ 1e-13`, rounding `~eps |R| / h ~ 1e-13`,
//! far below the integration error and the `1e-7` to which the result is checked against
//! differences of the whole map, and it leaves the impact law in one place (the function the
//! step map itself applies) instead of a hand-differentiated copy of it.

use contact_phases::{Arming, FailureKind, Method, TouchdownRule, WalkerConfig, ARM_MARGIN};
use integrators::{
    Advance, Direction, EventOptions, Guard, Solver, SolverOptions, Stepper, System,
};
use nalgebra::DMatrix;

use crate::jacobian::{
    event_sensitivity, grazing, variational_solver, EventSensitivity, Linearizable, Linearization,
    Variational,
};
use crate::map::{check_section, numerical, MapFailure, MapStep, StepMap};

/// How far the swing ankle is ahead of the stance ankle, `l (sin theta2 - sin theta1)`, less
/// the general engine's arming margin ([`ARM_MARGIN`] `l`): armed once this is `>= 0`.
fn ahead(l: f64, y: &[f64]) -> f64 {
    l * (y[1].sin() - y[0].sin()) - ARM_MARGIN * l
}

/// Why a configuration has no reduced compass-gait path.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CompassError {
    /// A field of the configuration is outside what the reduced path covers.
    #[error("{field}: {reason}")]
    Unsupported {
        /// The configuration field, by its TOML path.
        field: &'static str,
        /// Why.
        reason: String,
    },
}

/// The lumped parameters of a compass-gait walker (module docs), SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompassParams {
    /// Hip point mass `m_H`, kg.
    pub hip_mass: f64,
    /// Mass of one leg `m`, kg.
    pub leg_mass: f64,
    /// First moment of a leg about the hip `S`, kg m.
    pub leg_first_moment: f64,
    /// Second moment of a leg about the hip `J`, kg m^2.
    pub leg_inertia: f64,
    /// First moment of a leg about its foot `S1`, kg m.
    pub foot_first_moment: f64,
    /// Second moment of a leg about its foot `J1`, kg m^2.
    pub foot_inertia: f64,
    /// Leg length `l`, m.
    pub leg_length: f64,
    /// Gravity `g`, m/s^2.
    pub gravity: f64,
    /// Slope `gamma`, rad.
    pub slope: f64,
    /// The leg's point masses `(m_k, r_k)` (kg, m from the hip).
    points: [(f64, f64); 3],
}

/// Numerical and failure options of [`CompassGait`] (the configuration's `sim` section).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompassOptions {
    /// The integrator.
    pub method: Method,
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// Largest integrator step, s.
    pub max_step: f64,
    /// Interior guard samples per integrator step (`sim.event_samples`).
    pub event_samples: usize,
    /// Longest step, s.
    pub max_step_time: f64,
    /// Fall angle, rad.
    pub fall_angle: f64,
    /// Kinetic energy below which the walker has stopped, J.
    pub stop_energy: f64,
}

/// One compass-gait step with its details.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompassStep {
    /// The section state reached, `(theta1, theta2, dtheta1, dtheta2)` after the swap.
    pub z: [f64; 4],
    /// The state just before foot-strike, `(theta1, theta2, dtheta1, dtheta2)` before the swap.
    pub before: [f64; 4],
    /// Step time, s.
    pub step_time: f64,
    /// When the swing foot was armed, s.
    pub arming_time: f64,
    /// Stance-foot advance, leg lengths.
    pub step_length: f64,
    /// Kinetic energy lost in the impact, J (positive).
    pub impact_loss: f64,
    /// Normal impulse at the new contact, N s.
    pub normal_impulse: f64,
    /// Right-hand-side evaluations.
    pub rhs_evals: usize,
}

/// One compass-gait step with its first-order sensitivities.
#[derive(Debug, Clone, PartialEq)]
pub struct CompassLinearStep {
    /// The step (as [`CompassGait::step`], integrated with the sensitivities).
    pub step: CompassStep,
    /// `dP/dz`, 4 x 4.
    pub jacobian: DMatrix<f64>,
    /// The foot-strike event's saltation matrix, `dT/dz` and `dx+/dz`.
    pub event: EventSensitivity,
}

/// The compass gait's foot-strike step map in reduced coordinates. Immutable and `Sync`.
#[derive(Debug, Clone, PartialEq)]
pub struct CompassGait {
    p: CompassParams,
    opts: CompassOptions,
    start: [f64; 4],
}

/// Guard indices.
const G_STRIKE: usize = 0;
const G_RUNNING: usize = 5;
const G_STOPPED: usize = 6;

/// The guards before and after arming: strike (arming, then the foot's height), the four
/// fall bounds, running and stopped. Running and stopped (which need the accelerations and the
/// energy) are checked at step ends only; the others also at interior samples
/// (`sim.event_samples`).
const fn guard_table(strike: Direction) -> [Guard; 7] {
    [
        Guard::terminal(strike),
        Guard::terminal(Direction::Rising),
        Guard::terminal(Direction::Falling),
        Guard::terminal(Direction::Rising),
        Guard::terminal(Direction::Falling),
        Guard::terminal(Direction::Falling).unsampled(),
        Guard::terminal(Direction::Falling).unsampled(),
    ]
}
const GUARDS_UNARMED: [Guard; 7] = guard_table(Direction::Rising);
const GUARDS_ARMED: [Guard; 7] = guard_table(Direction::Either);

struct Dynamics {
    p: CompassParams,
    fall: f64,
    stop_energy: f64,
    armed: bool,
}

impl CompassParams {
    /// `A = m_H l + S1 + m l` (module docs).
    fn a(&self) -> f64 {
        self.hip_mass * self.leg_length + self.foot_first_moment + self.leg_mass * self.leg_length
    }

    fn m11(&self) -> f64 {
        (self.hip_mass + self.leg_mass) * self.leg_length * self.leg_length + self.foot_inertia
    }

    fn total_mass(&self) -> f64 {
        self.hip_mass + 2.0 * self.leg_mass
    }

    /// The accelerations `(w1', w2')` at `y = (theta1, theta2, w1, w2)` (module docs).
    #[inline]
    fn accelerations(&self, y: &[f64]) -> [f64; 2] {
        let (th1, th2, w1, w2) = (y[0], y[1], y[2], y[3]);
        let (l, g, s) = (self.leg_length, self.gravity, self.leg_first_moment);
        let (sd, cd) = (th1 - th2).sin_cos();
        let m11 = self.m11();
        let m12 = -l * s * cd;
        let m22 = self.leg_inertia;
        let f1 = l * s * sd * w2 * w2 + g * self.a() * (th1 - self.slope).sin();
        let f2 = -l * s * sd * w1 * w1 - g * s * (th2 - self.slope).sin();
        let det = m11 * m22 - m12 * m12;
        [(m22 * f1 - m12 * f2) / det, (m11 * f2 - m12 * f1) / det]
    }

    /// `d(w1', w2')/d(theta1, theta2, w1, w2)` at `y` (module docs), with the accelerations.
    fn acceleration_jacobian(&self, y: &[f64]) -> ([f64; 2], [[f64; 4]; 2]) {
        let (th1, th2, w1, w2) = (y[0], y[1], y[2], y[3]);
        let (l, g, s) = (self.leg_length, self.gravity, self.leg_first_moment);
        let (sd, cd) = (th1 - th2).sin_cos();
        let (s1, c1) = (th1 - self.slope).sin_cos();
        let (s2, c2) = (th2 - self.slope).sin_cos();
        let ga = g * self.a();
        let m11 = self.m11();
        let m12 = -l * s * cd;
        let m22 = self.leg_inertia;
        let det = m11 * m22 - m12 * m12;
        let solve = |r: [f64; 2]| {
            [
                (m22 * r[0] - m12 * r[1]) / det,
                (m11 * r[1] - m12 * r[0]) / det,
            ]
        };
        let lss = l * s * sd;
        let lsc = l * s * cd;
        // The accelerations as `accelerations` computes them, sharing the trigonometry.
        let acc = solve([lss * w2 * w2 + ga * s1, -lss * w1 * w1 - g * s * s2]);
        let d1 = solve([
            lsc * w2 * w2 + ga * c1 - lss * acc[1],
            -lsc * w1 * w1 - lss * acc[0],
        ]);
        let d2 = solve([
            -lsc * w2 * w2 + lss * acc[1],
            lsc * w1 * w1 - g * s * c2 + lss * acc[0],
        ]);
        let d3 = solve([0.0, -2.0 * lss * w1]);
        let d4 = solve([2.0 * lss * w2, 0.0]);
        (
            acc,
            [[d1[0], d2[0], d3[0], d4[0]], [d1[1], d2[1], d3[1], d4[1]]],
        )
    }

    /// The reset at foot-strike, `R(x-) = (theta2, theta1, w2+, w1+)` (impact and leg swap).
    fn reset(&self, y: &[f64; 4]) -> [f64; 4] {
        let ([a, b], _, _) = self.impact(y);
        [y[1], y[0], b, a]
    }

    /// `R_x` (module docs: exact in the rates by linearity, a fourth-order difference in the
    /// angles), row-major.
    fn reset_jacobian(&self, y: &[f64; 4]) -> [f64; 16] {
        let mut r = [0.0; 16];
        r[1] = 1.0;
        r[4] = 1.0;
        const H: f64 = 1e-3;
        for j in 0..2 {
            let at = |k: f64| {
                let mut x = *y;
                x[j] += k * H;
                self.reset(&x)
            };
            let (p2, p1, m1, m2) = (at(2.0), at(1.0), at(-1.0), at(-2.0));
            for i in 2..4 {
                r[4 * i + j] = (-p2[i] + 8.0 * p1[i] - 8.0 * m1[i] + m2[i]) / (12.0 * H);
            }
        }
        for j in 2..4 {
            let mut x = [y[0], y[1], 0.0, 0.0];
            x[j] = 1.0;
            let unit = self.reset(&x);
            r[8 + j] = unit[2];
            r[12 + j] = unit[3];
        }
        r
    }

    /// The stance foot's normal reaction, N (module docs).
    fn normal_force(&self, y: &[f64]) -> f64 {
        let [a1, a2] = self.accelerations(y);
        let (th1, th2, w1, w2) = (y[0], y[1], y[2], y[3]);
        let (s1, c1) = th1.sin_cos();
        let (s2, c2) = th2.sin_cos();
        -self.a() * (a1 * s1 + w1 * w1 * c1)
            + self.leg_first_moment * (a2 * s2 + w2 * w2 * c2)
            + self.total_mass() * self.gravity * self.slope.cos()
    }

    /// Kinetic energy, J.
    fn kinetic_energy(&self, y: &[f64]) -> f64 {
        let (th1, th2, w1, w2) = (y[0], y[1], y[2], y[3]);
        let m12 = -self.leg_length * self.leg_first_moment * (th1 - th2).cos();
        0.5 * (self.m11() * w1 * w1 + 2.0 * m12 * w1 * w2 + self.leg_inertia * w2 * w2)
    }

    /// Angular momenta `(about the swing foot, of the stance leg about the hip)` of the walker
    /// at angles `(th1, th2)` with hip velocity `vh` and leg rates `(w1, w2)`.
    fn momenta(&self, th1: f64, th2: f64, vh: [f64; 2], w1: f64, w2: f64) -> [f64; 2] {
        let cross = |a: [f64; 2], b: [f64; 2]| a[0] * b[1] - a[1] * b[0];
        let l = self.leg_length;
        let (u1, du1) = ([th1.sin(), -th1.cos()], [th1.cos(), th1.sin()]);
        let (u2, du2) = ([th2.sin(), -th2.cos()], [th2.cos(), th2.sin()]);
        // Positions relative to the hip; the swing foot is at l u2.
        let foot = [l * u2[0], l * u2[1]];
        let rel = |p: [f64; 2]| [p[0] - foot[0], p[1] - foot[1]];
        let mut h_foot = self.hip_mass * cross(rel([0.0, 0.0]), vh);
        let mut h_leg1 = 0.0;
        for &(m, r) in &self.points {
            let p1 = [r * u1[0], r * u1[1]];
            let v1 = [vh[0] + r * w1 * du1[0], vh[1] + r * w1 * du1[1]];
            let p2 = [r * u2[0], r * u2[1]];
            let v2 = [vh[0] + r * w2 * du2[0], vh[1] + r * w2 * du2[1]];
            h_foot += m * (cross(rel(p1), v1) + cross(rel(p2), v2));
            h_leg1 += m * cross(p1, v1);
        }
        [h_foot, h_leg1]
    }

    /// The impact at foot-strike (module docs) on the pre-strike state `y`: the post-impact
    /// rates `(w1+, w2+)` of the old stance and old swing leg, the new contact's normal impulse
    /// and the trailing foot's normal velocity after the impact.
    fn impact(&self, y: &[f64]) -> ([f64; 2], f64, f64) {
        let (th1, th2, w1, w2) = (y[0], y[1], y[2], y[3]);
        let l = self.leg_length;
        let (du1, du2) = ([th1.cos(), th1.sin()], [th2.cos(), th2.sin()]);
        // Before: the stance foot is pinned, v_h = -l w1 du1.
        let vh = [-l * w1 * du1[0], -l * w1 * du1[1]];
        let h = self.momenta(th1, th2, vh, w1, w2);
        // After: the swing foot is pinned, v_h = -l w2+ du2; linear in (w1+, w2+).
        let c1 = self.momenta(th1, th2, [0.0, 0.0], 1.0, 0.0);
        let c2 = self.momenta(th1, th2, [-l * du2[0], -l * du2[1]], 0.0, 1.0);
        let det = c1[0] * c2[1] - c2[0] * c1[1];
        let a = (h[0] * c2[1] - c2[0] * h[1]) / det;
        let b = (c1[0] * h[1] - h[0] * c1[1]) / det;
        // The impulse at the new contact is the change of the walker's linear momentum.
        let momentum_y = |vh: [f64; 2], w1: f64, w2: f64| {
            let mut py = (self.hip_mass + 2.0 * self.leg_mass) * vh[1];
            for &(m, r) in &self.points {
                py += m * r * (w1 * du1[1] + w2 * du2[1]);
            }
            py
        };
        let vh_after = [-l * b * du2[0], -l * b * du2[1]];
        let impulse = momentum_y(vh_after, a, b) - momentum_y(vh, w1, w2);
        // The trailing foot after the impact: v_h + l a du1.
        let trailing_vy = vh_after[1] + l * a * du1[1];
        ([a, b], impulse, trailing_vy)
    }
}

impl AsMut<Dynamics> for Dynamics {
    fn as_mut(&mut self) -> &mut Dynamics {
        self
    }
}

impl Linearizable for Dynamics {
    fn jacobian(&mut self, _t: f64, y: &[f64], a: &mut [f64]) {
        let (_, d) = self.p.acceleration_jacobian(y);
        a.fill(0.0);
        a[2] = 1.0;
        a[4 + 3] = 1.0;
        a[8..12].copy_from_slice(&d[0]);
        a[12..16].copy_from_slice(&d[1]);
    }

    /// `f` and `A phi_j` from one evaluation of the accelerations and their Jacobian (the
    /// same numbers as the dense product: a unit test).
    fn rhs_variational(
        &mut self,
        _t: f64,
        y: &[f64],
        phi: &[f64],
        dy: &mut [f64],
        dphi: &mut [f64],
        _a: &mut [f64],
    ) {
        let (acc, d) = self.p.acceleration_jacobian(y);
        dy[0] = y[2];
        dy[1] = y[3];
        dy[2] = acc[0];
        dy[3] = acc[1];
        for (p, out) in phi.chunks_exact(4).zip(dphi.chunks_exact_mut(4)) {
            out[0] = p[2];
            out[1] = p[3];
            out[2] = d[0][0] * p[0] + d[0][1] * p[1] + d[0][2] * p[2] + d[0][3] * p[3];
            out[3] = d[1][0] * p[0] + d[1][1] * p[1] + d[1][2] * p[2] + d[1][3] * p[3];
        }
    }
}

impl System for Dynamics {
    fn dim(&self) -> usize {
        4
    }

    #[inline]
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let [a1, a2] = self.p.accelerations(y);
        dy[0] = y[2];
        dy[1] = y[3];
        dy[2] = a1;
        dy[3] = a2;
    }

    fn guards(&self) -> &[Guard] {
        if self.armed {
            &GUARDS_ARMED
        } else {
            &GUARDS_UNARMED
        }
    }

    fn eval_guards(&mut self, t: f64, y: &[f64], g: &mut [f64]) {
        self.eval_sampled_guards(t, y, g);
        g[G_RUNNING] = self.p.normal_force(y);
        g[G_STOPPED] = self.p.kinetic_energy(y) - self.stop_energy;
    }

    fn eval_sampled_guards(&mut self, _t: f64, y: &[f64], g: &mut [f64]) {
        let l = self.p.leg_length;
        g[G_STRIKE] = if self.armed {
            l * (y[0].cos() - y[1].cos())
        } else {
            ahead(l, y)
        };
        g[1] = y[0] - self.fall;
        g[2] = y[0] + self.fall;
        g[3] = y[1] - self.fall;
        g[4] = y[1] + self.fall;
    }
}

fn unsupported(field: &'static str, reason: impl Into<String>) -> CompassError {
    CompassError::Unsupported {
        field,
        reason: reason.into(),
    }
}

impl CompassGait {
    /// The reduced path of a compass-gait configuration (the `compass-gait` preset, or any
    /// configuration with its topology and no hip torque). Fails, naming the field, when the
    /// configuration is not one: knees, flat feet, an upper body, a hip torque, the `descend`
    /// touchdown rule or `knee-latched` arming. Masses, lengths, gravity, slope and the `sim`
    /// options are the configuration's.
    pub fn from_config(config: &WalkerConfig) -> Result<Self, CompassError> {
        use biped_model::{BodyKind, FeetKind};
        let w = &config.walker;
        if w.topology.knees {
            return Err(unsupported("walker.topology.knees", "must be false"));
        }
        if w.topology.feet != FeetKind::Point {
            return Err(unsupported("walker.topology.feet", "must be \"point\""));
        }
        if w.topology.upper_body != BodyKind::None {
            return Err(unsupported(
                "walker.topology.upper_body",
                "must be \"none\"",
            ));
        }
        let h = &config.hip_torque;
        for (field, v) in [
            ("hip_torque.a", h.a),
            ("hip_torque.b", h.b),
            ("hip_torque.d", h.d),
            ("hip_torque.e", h.e),
            ("hip_torque.h", h.h),
            ("hip_torque.i", h.i),
            ("hip_torque.j", h.j),
            ("hip_torque.other", h.other.unwrap_or(0.0)),
        ] {
            if v != 0.0 {
                return Err(unsupported(
                    field,
                    format!("{v}: the reduced path is passive"),
                ));
            }
        }
        let s = &config.sim;
        if s.touchdown == Some(TouchdownRule::Descend) {
            return Err(unsupported(
                "sim.touchdown",
                "the reduced path implements `emerge` (the default without knees)",
            ));
        }
        if s.arming != Arming::AnkleAhead {
            return Err(unsupported(
                "sim.arming",
                "the reduced path implements `ankle-ahead`",
            ));
        }
        w.validate()
            .map_err(|e| unsupported("walker", e.to_string()))?;
        let m = w.total_mass;
        let points = [
            (w.thigh.mass * m, w.thigh.com),
            (w.shank.mass * m, w.thigh.length + w.shank.com),
            (w.foot.mass * m, w.leg_length),
        ];
        let l = w.leg_length;
        let sum = |f: &dyn Fn(f64, f64) -> f64| points.iter().map(|&(mk, r)| f(mk, r)).sum();
        let p = CompassParams {
            hip_mass: w.hip_mass * m,
            leg_mass: sum(&|mk, _| mk),
            leg_first_moment: sum(&|mk, r| mk * r),
            leg_inertia: sum(&|mk, r| mk * r * r),
            foot_first_moment: sum(&|mk, r| mk * (l - r)),
            foot_inertia: sum(&|mk, r| mk * (l - r) * (l - r)),
            leg_length: l,
            gravity: w.gravity,
            slope: w.slope,
            points,
        };
        if p.leg_inertia.is_nan() || p.leg_inertia <= 0.0 {
            return Err(unsupported(
                "walker.thigh.mass",
                "the swing leg needs mass away from the hip",
            ));
        }
        let opts = CompassOptions {
            method: s.method,
            rtol: s.rtol,
            atol: s.atol,
            max_step: s.max_step,
            event_samples: s.event_samples,
            max_step_time: s.max_step_time,
            fall_angle: s.fall_angle,
            // `sim.stop_energy` is a fraction of `M g l` (the general engine's energy scale).
            stop_energy: s.stop_energy * w.total_point_mass() * w.gravity * w.leg_length,
        };
        let start = match config.start.z.as_slice() {
            [a, b, c, d] => [*a, *b, *c, *d],
            other => {
                return Err(unsupported(
                    "start.z",
                    format!(
                        "{} values: the compass section needs (theta1, theta2, dtheta1, dtheta2)",
                        other.len()
                    ),
                ))
            }
        };
        Ok(CompassGait { p, opts, start })
    }

    /// The same walker at other tolerances (`rtol`, `atol` positive and finite).
    pub fn with_tolerances(mut self, rtol: f64, atol: f64) -> Result<Self, CompassError> {
        if !(rtol.is_finite() && rtol > 0.0) {
            return Err(unsupported("sim.rtol", format!("{rtol}: must be positive")));
        }
        if !(atol.is_finite() && atol > 0.0) {
            return Err(unsupported("sim.atol", format!("{atol}: must be positive")));
        }
        self.opts.rtol = rtol;
        self.opts.atol = atol;
        Ok(self)
    }

    /// The lumped parameters.
    pub fn params(&self) -> &CompassParams {
        &self.p
    }

    /// The options.
    pub fn options(&self) -> &CompassOptions {
        &self.opts
    }

    /// The configuration's start, `(theta1, theta2, dtheta1, dtheta2)`.
    pub fn start(&self) -> &[f64; 4] {
        &self.start
    }

    fn solver_options(&self) -> SolverOptions {
        let o = &self.opts;
        SolverOptions {
            method: o.method.into(),
            rtol: o.rtol,
            atol: o.atol,
            h_max: o.max_step,
            events: EventOptions {
                samples: o.event_samples,
                ..EventOptions::default()
            },
            ..SolverOptions::default()
        }
    }

    fn dynamics(&self, z: &[f64]) -> Dynamics {
        Dynamics {
            p: self.p,
            fall: self.opts.fall_angle,
            stop_energy: self.opts.stop_energy,
            armed: ahead(self.p.leg_length, z) >= 0.0,
        }
    }

    /// One step from the section state `z = (theta1, theta2, dtheta1, dtheta2)`.
    pub fn step(&self, z: &[f64]) -> Result<CompassStep, MapFailure> {
        check_section(z, 4)?;
        let solver = Solver::new(&self.solver_options()).map_err(|e| numerical(0.0, e))?;
        let mut sys = self.dynamics(z);
        self.run(solver, &mut sys, z).map(|(s, _)| s)
    }

    /// One step from `z` with `dP/dz` by the variational equations and the foot-strike
    /// saltation matrix (module docs). One integration of the 20-dimensional augmented system
    /// (state and `Phi`, 4 x 4), the sensitivities outside error control.
    pub fn linearized_step(&self, z: &[f64]) -> Result<CompassLinearStep, MapFailure> {
        check_section(z, 4)?;
        let mut y0 = z.to_vec();
        for j in 0..4 {
            y0.extend((0..4).map(|i| if i == j { 1.0 } else { 0.0 }));
        }
        let solver =
            variational_solver(&self.solver_options(), 4, 20).map_err(|e| numerical(0.0, e))?;
        let mut sys = Variational::new(self.dynamics(z), 4);
        let (step, y) = self.run(solver, &mut sys, &y0)?;
        let before = step.before;
        let phi = DMatrix::from_column_slice(4, 4, &y[4..20]);
        let r_x = DMatrix::from_row_slice(4, 4, &self.p.reset_jacobian(&before));
        let field = |x: &[f64; 4]| {
            let [a1, a2] = self.p.accelerations(x);
            [x[2], x[3], a1, a2]
        };
        let (f_minus, f_plus) = (field(&before), field(&step.z));
        let l = self.p.leg_length;
        let g_x = [-l * before[0].sin(), l * before[1].sin(), 0.0, 0.0];
        let event = event_sensitivity(&r_x, &f_minus, &f_plus, &g_x, &phi)
            .map_err(|rate| grazing(step.step_time, rate))?;
        Ok(CompassLinearStep {
            step,
            jacobian: event.state.clone(),
            event,
        })
    }

    /// Integrates `sys` (the walker, or the walker with its variational equations) from `y0`
    /// (its first 4 components are `z`) to foot-strike: the step and the full state at the
    /// strike.
    fn run<S: System + AsMut<Dynamics>>(
        &self,
        mut solver: Solver,
        sys: &mut S,
        y0: &[f64],
    ) -> Result<(CompassStep, Vec<f64>), MapFailure> {
        let l = self.p.leg_length;
        let t_end = self.opts.max_step_time;
        let fail = |kind, t, detail: String| Err(MapFailure::StepFailed { kind, t, detail });
        let n0 = self.p.normal_force(&y0[..4]);
        if n0.is_nan() || n0 <= 0.0 {
            // The general engine's force check at the start of a phase: the foot lets go.
            return fail(
                FailureKind::Running,
                0.0,
                format!(
                    "the stance foot's normal force at the start is {n0:.3e} N: no contact left"
                ),
            );
        }
        solver.init(sys, 0.0, y0).map_err(|e| numerical(0.0, e))?;
        let mut arming_time = 0.0;
        loop {
            let event = match solver.advance(sys, t_end, &mut ()) {
                Ok(Advance::Event(e)) => e,
                // (`()` never interrupts.)
                Ok(Advance::StopTime | Advance::Interrupted) => {
                    return fail(
                        FailureKind::StepTime,
                        solver.t(),
                        format!("no foot-strike within {t_end} s"),
                    )
                }
                Err(e) => return Err(numerical(solver.t(), e)),
            };
            let y = &event.y;
            match event.guard {
                G_STRIKE if !sys.as_mut().armed => {
                    arming_time = event.t;
                    sys.as_mut().armed = true;
                    solver
                        .reset(sys, event.t, &event.y)
                        .map_err(|e| numerical(event.t, e))?;
                }
                G_STRIKE if ahead(l, y) < 0.0 => {
                    // The general engine's scuff rule: a swing foot back at ground level
                    // under or behind the stance foot (the swing leg flying back) is no
                    // strike; the foot is disarmed until its ankle is ahead again.
                    sys.as_mut().armed = false;
                    solver
                        .reset(sys, event.t, &event.y)
                        .map_err(|e| numerical(event.t, e))?;
                }
                G_STRIKE => {
                    let before = [y[0], y[1], y[2], y[3]];
                    let ([a, b], impulse, trailing_vy) = self.p.impact(&before);
                    if !(impulse > 0.0 && trailing_vy > 0.0) {
                        return fail(
                            FailureKind::Numerical,
                            event.t,
                            format!(
                                "outside the reduced compass path: new-contact normal impulse \
                                 {impulse:.3e} N s, trailing foot normal velocity \
                                 {trailing_vy:.3e} m/s after the impact (use the general engine)"
                            ),
                        );
                    }
                    let after = [y[1], y[0], b, a];
                    let loss = self.p.kinetic_energy(&before) - self.p.kinetic_energy(&after);
                    let step = CompassStep {
                        z: after,
                        before,
                        step_time: event.t,
                        arming_time,
                        step_length: y[1].sin() - y[0].sin(),
                        impact_loss: loss,
                        normal_impulse: impulse,
                        rhs_evals: solver.stats().rhs_evals,
                    };
                    return Ok((step, event.y));
                }
                G_RUNNING => {
                    return fail(
                        FailureKind::Running,
                        event.t,
                        "the stance foot's normal force fell to 0: no contact left".into(),
                    )
                }
                G_STOPPED => {
                    return fail(
                        FailureKind::Stopped,
                        event.t,
                        format!("kinetic energy below {} J", self.opts.stop_energy),
                    )
                }
                _ => {
                    return fail(
                        FailureKind::Fall,
                        event.t,
                        format!(
                            "a leg angle left [-{0}, {0}] rad (theta1 = {1:.4}, theta2 = {2:.4})",
                            self.opts.fall_angle, y[0], y[1]
                        ),
                    )
                }
            }
        }
    }
}

impl StepMap for CompassGait {
    fn dim(&self) -> usize {
        4
    }

    fn names(&self) -> Vec<String> {
        ["theta1", "theta2", "dtheta1", "dtheta2"]
            .map(String::from)
            .to_vec()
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

    fn preset() -> CompassGait {
        CompassGait::from_config(&WalkerConfig::preset("compass-gait").unwrap()).unwrap()
    }

    #[test]
    fn acceleration_jacobian_matches_differences() {
        let p = *preset().params();
        for y in [
            [0.27, -0.27, -1.09, -0.38],
            [0.1, 0.2, -0.8, 1.5],
            [-0.3, 0.25, 0.4, -2.0],
        ] {
            let (acc, d) = p.acceleration_jacobian(&y);
            let plain = p.accelerations(&y);
            assert!((acc[0] - plain[0]).abs() <= 1e-14 && (acc[1] - plain[1]).abs() <= 1e-14);
            for j in 0..4 {
                let h = 1e-6;
                let (mut yp, mut ym) = (y, y);
                yp[j] += h;
                ym[j] -= h;
                let (ap, am) = (p.accelerations(&yp), p.accelerations(&ym));
                for i in 0..2 {
                    let fd = (ap[i] - am[i]) / (2.0 * h);
                    assert!(
                        (d[i][j] - fd).abs() < 1e-8,
                        "da{i}/dy{j} at {y:?}: {} vs {fd}",
                        d[i][j]
                    );
                }
            }
        }
    }

    #[test]
    fn structured_variational_rhs_is_the_dense_product() {
        let c = preset();
        let mut sys = c.dynamics(c.start());
        let phi: Vec<f64> = (0..16).map(|i| (i as f64 * 0.37).sin()).collect();
        let d = crate::jacobian::variational_rhs_discrepancy(
            &mut sys,
            &[0.27, -0.27, -1.09, -0.38],
            &phi,
        );
        assert!(d <= 1e-14, "{d:e}");
    }

    #[test]
    fn reset_jacobian_matches_plain_differences() {
        let p = *preset().params();
        let y = [0.27, -0.27, -1.09, -0.38];
        let r = p.reset_jacobian(&y);
        for j in 0..4 {
            let h = 1e-6;
            let (mut yp, mut ym) = (y, y);
            yp[j] += h;
            ym[j] -= h;
            let (rp, rm) = (p.reset(&yp), p.reset(&ym));
            for i in 0..4 {
                let fd = (rp[i] - rm[i]) / (2.0 * h);
                assert!(
                    (r[4 * i + j] - fd).abs() < 1e-8,
                    "dR{i}/dy{j}: {} vs {fd}",
                    r[4 * i + j]
                );
            }
        }
    }
}
