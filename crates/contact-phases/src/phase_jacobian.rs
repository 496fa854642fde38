//! The exact Jacobian `A = df/dy` of a phase's right-hand side ([`PhaseSystem`]'s
//! [`System::rhs`]), for the variational equations `Phi' = A Phi` of issue #15 (see
//! `gait-search`'s `jacobian` module): no finite differences.
//!
//! The state is `y = (q, qdot, W)` and `f(y) = (qdot, q''(q, qdot, u(q, qdot)), W'(q, qdot))`
//! (`W` never feeds back: its columns of `A` are zero). The accelerations come from the KKT
//! solve of eq. (11) with the phase's torques `u`; their derivatives are the chain rule
//!
//! `dq''/dx = dq''/dx|_u + sum_k dq''/du_k du_k/dx`, `x = (q, qdot)`,
//!
//! with the two factors of [`biped_model::Walker::kkt_derivatives_into`] and the state
//! dependence of the torque laws:
//!
//! - the hip torque is constant within a phase (the schedule is by phase label);
//! - each flat foot's ankle law is affine in the deflection `delta = theta_f - theta_s -
//!   offset` in every mode ([`crate::AnkleMode::slope`]): `du_a/dq_f = slope`,
//!   `du_a/dq_s = -slope`;
//! - the knee spring and the dampers are the walker's own (differentiated in `biped-model`);
//! - a heel pad's force `F(y_heel, v_heel)` ([`crate::HeelPad::force_derivatives`]) through
//!   the heel's height `y = p_y(q)` and velocity `v = T_heel qdot`, whose derivatives are
//!   `dy/dq = T_heel` (row y), `dv/dqdot = T_heel`, `dv/dq_j = J t_j qdot_j` (`t_j` the column
//!   `j` of `T_heel`, `J` the quarter turn: the columns of the angles are `J R c`).
//!
//! The work rates: `W_hip' = tau_h (dtheta2 - dtheta1)`, the absolute hip work's 0 (the step
//! loop sums that one from `W_hip`, see `W_HIP_ABS`), `W_ankle' = tau_a ddelta`,
//! `W_damp' = -c_a ddelta^2 - c_k dkappa^2`, `W_pad' = F . v_heel`.

use biped_model::{
    KktDerivatives, Leg, ModelError, Point, Stabilization, TorqueInput, Walker, Workspace, MAX_DOF,
    TORQUE_INPUTS,
};
use integrators::System;

use crate::phase_system::{PhaseSystem, W_ANKLE, W_DAMP, W_HIP, W_PAD};

/// The heel's height and velocity with their derivatives with respect to `x = (q, qdot)`.
pub(crate) struct HeelKinematics {
    pub(crate) y: f64,
    pub(crate) v: [f64; 2],
    /// `d y / dx` (`2n` entries, the `qdot` half zero).
    pub(crate) dy: [f64; 2 * MAX_DOF],
    /// `d v_k / dx`.
    pub(crate) dv: [[f64; 2 * MAX_DOF]; 2],
}

pub(crate) fn heel_kinematics(
    w: &Walker,
    q: &[f64],
    qd: &[f64],
) -> Result<HeelKinematics, ModelError> {
    let n = w.dof().min(MAX_DOF);
    let p = Point::Heel(Leg::Two);
    let at = w.position(p, q)?;
    let v = w.velocity(p, q, qd)?;
    let jac = w.jacobian(p, q)?;
    let mut k = HeelKinematics {
        y: at[1],
        v,
        dy: [0.0; 2 * MAX_DOF],
        dv: [[0.0; 2 * MAX_DOF]; 2],
    };
    for &(j, c) in jac.columns() {
        let j = j.min(n - 1);
        k.dy[j] += c[1];
        k.dv[0][n + j] += c[0];
        k.dv[1][n + j] += c[1];
        if j >= 2 {
            // d(J R c)/dq_j = J (J R c): the column turned by a quarter.
            k.dv[0][j] -= c[1] * qd[j];
            k.dv[1][j] += c[0] * qd[j];
        }
    }
    Ok(k)
}

impl PhaseSystem<'_> {
    /// The exact Jacobian `A = df/dy` of [`System::rhs`] at `y` into `a` (row-major,
    /// `dim x dim`, `dim` = [`System::dim`]): row `i` is `d f_i / dy`. The derivation is in the
    /// [module docs](self). Uses its own workspace: the system's cached solve is untouched.
    pub fn rhs_jacobian(&self, y: &[f64], a: &mut [f64]) -> Result<(), ModelError> {
        let dim = self.dim();
        if y.len() != dim {
            return Err(ModelError::DimensionMismatch {
                what: "phase state",
                expected: dim,
                got: y.len(),
            });
        }
        if a.len() != dim * dim {
            return Err(ModelError::DimensionMismatch {
                what: "phase Jacobian output",
                expected: dim * dim,
                got: a.len(),
            });
        }
        let w = self.walker();
        let n = w.dof().min(MAX_DOF);
        let (q, qd) = (&y[..n], &y[n..2 * n]);
        let c = *w.coords();
        let params = w.params();
        let h = self.hybrid();

        // The torques of `rhs`, and du/dx (rows: TorqueInput::index, columns: x).
        let mut tq = self.torques(q);
        let mut du = [[0.0; 2 * MAX_DOF]; TORQUE_INPUTS];
        let mut slope = [0.0; 2];
        for leg in [Leg::One, Leg::Two] {
            if let Some(f) = c.foot(leg) {
                let s = h.ankle[leg.index()].slope(params.ankle.k_a, params.ankle.k_b);
                slope[leg.index()] = s;
                let row = &mut du[TorqueInput::Ankle(leg).index()];
                row[f] += s;
                row[c.shank(leg)] -= s;
            }
        }
        let mut pad = None;
        if let Some(ctx) = self.pad() {
            let heel = heel_kinematics(w, q, qd)?;
            let (force, df) = ctx.pad.force_derivatives(heel.y, heel.v);
            tq.point_force = Some((Point::Heel(Leg::Two), force));
            for (k, input) in [TorqueInput::PointForceX, TorqueInput::PointForceY]
                .into_iter()
                .enumerate()
            {
                let row = &mut du[input.index()];
                for (col, v) in row.iter_mut().enumerate().take(2 * n) {
                    *v = df[k][0] * heel.dy[col]
                        + df[k][1] * heel.dv[0][col]
                        + df[k][2] * heel.dv[1][col];
                }
            }
            pad = Some((heel, force));
        }

        let mut ws = Workspace::new();
        let mut kd = KktDerivatives::new();
        w.kkt_derivatives_into(
            q,
            qd,
            &tq,
            self.constraints(),
            Stabilization::default(),
            &mut ws,
            &mut kd,
        )?;

        a.iter_mut().for_each(|v| *v = 0.0);
        // d qdot / d qdot = I.
        for i in 0..n {
            a[i * dim + n + i] = 1.0;
        }
        // d q'' / dx, chained through the torque laws.
        for i in 0..n {
            let row = &mut a[(n + i) * dim..(n + i) * dim + 2 * n];
            row.copy_from_slice(kd.dqdd_dx(i));
            let dqdd_du = kd.dqdd_du(i);
            for (k, dk) in dqdd_du.iter().enumerate() {
                if *dk != 0.0 {
                    for col in 0..2 * n {
                        row[col] += dk * du[k][col];
                    }
                }
            }
        }
        // The work rates.
        let wrow = |k: usize| (2 * n + k) * dim;
        // The absolute hip work's row stays zero: the step loop sums it from `W_HIP` (see
        // `W_HIP_ABS`), the phase system's rate for it is 0.
        a[wrow(W_HIP) + n + c.theta2] += tq.hip;
        a[wrow(W_HIP) + n + c.theta1] -= tq.hip;
        for leg in [Leg::One, Leg::Two] {
            if let Some(f) = c.foot(leg) {
                let s = c.shank(leg);
                let dd = qd[f] - qd[s];
                let tau = tq.ankle[leg.index()];
                let r = wrow(W_ANKLE + leg.index());
                let ds = slope[leg.index()] * dd;
                a[r + f] += ds;
                a[r + s] -= ds;
                a[r + n + f] += tau;
                a[r + n + s] -= tau;
                let ca = params.ankle.damping;
                a[wrow(W_DAMP) + n + f] -= 2.0 * ca * dd;
                a[wrow(W_DAMP) + n + s] += 2.0 * ca * dd;
            }
        }
        if let Some(i2s) = c.theta2s {
            let dk = qd[i2s] - qd[c.theta2];
            let ck = params.knee.damping;
            a[wrow(W_DAMP) + n + i2s] -= 2.0 * ck * dk;
            a[wrow(W_DAMP) + n + c.theta2] += 2.0 * ck * dk;
        }
        if let Some((heel, force)) = &pad {
            // d (F . v) = dF . v + F . dv.
            let r = wrow(W_PAD);
            let (fx, fy) = (
                TorqueInput::PointForceX.index(),
                TorqueInput::PointForceY.index(),
            );
            for col in 0..2 * n {
                a[r + col] += du[fx][col] * heel.v[0]
                    + du[fy][col] * heel.v[1]
                    + force[0] * heel.dv[0][col]
                    + force[1] * heel.dv[1][col];
            }
        }
        if a.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(ModelError::NonFinite {
                what: "phase Jacobian",
            })
        }
    }
}
