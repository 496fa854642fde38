//! Exact first derivatives of the KKT solve (eq. 11) and of the impact solve (eq. 15): the
//! pieces of `A = df/dx` of a phase's right-hand side and of the reset Jacobian `R_x` of a
//! saltation matrix, with no finite differences.
//!
//! # The structure used
//! Every point is the hip plus rotated constant vectors, `p(q) = (x_h, y_h) + sum_k R(q_{i_k})
//! c_k` ([`crate::walker`]). Write `rho_j = sum_{k: i_k = j} R(q_j) c_k` for the part of `p`
//! that turns with coordinate `j` (zero for `x_h`, `y_h`) and `J` for the rotation by +90
//! degrees. Then column `j` of `T_p = dp/dq` is `t_j = J rho_j` (`e_x`, `e_y` for the hip
//! coordinates), `d t_i / d q_j = -delta_ij rho_j` (each term depends on its own angle only),
//! and, with `v_p = T_p qdot` and `a_p = T_p q'' + (dT_p/dt) qdot` (the convective term is
//! `-sum_j rho_j qdot_j^2`),
//!
//! - `d (T_p^T w) / d q_j = -e_j (rho_j . w)` for a fixed vector `w`;
//! - `d v_p / d q_j = -rho_j qdot_j`;
//! - `d a_p / d q_j = -rho_j q''_j - J rho_j qdot_j^2`, `d a_p / d qdot_j = -2 rho_j qdot_j`.
//!
//! Everything below is sums of these over the point masses and the constrained points: closed
//! form in `sin`/`cos`, read off the exact Jacobian columns [`Walker::jacobian`] (a column
//! `J R c` gives `R c` back by a quarter turn) and [`Walker::convective`].
//!
//! # The KKT solve (eq. 11)
//! [`Walker::kkt_solve_into`] solves, with the signs of eq. (6) and (11) and the
//! [`Stabilization`] `(alpha, beta)` of eq. (10),
//!
//! `R := M_q q'' - F_q - Phi^T F_f = 0`,
//! `C := Phi q'' + gamma + 2 alpha Phi qdot + beta^2 xi = 0`.
//!
//! As `M_q q'' - F_q = sum_p T_p^T m_p (a_p - g) + I_f` terms `- Q(q, qdot, u)` (gravity and
//! the convective forces of eq. 9 are the `a_p - g` of each mass; `Q` the generalized joint
//! torques and external point force of the inputs `u`), and `Phi^T F_f = sum_p T_p^T f_p` over
//! the constrained points (`f_p` the point's multipliers as a vector), differentiating with
//! respect to any `z` in `(q, qdot, u)` gives one KKT system with the *same* matrix as eq. (11)
//! and one right-hand side per `z`:
//!
//! `[M_q, -Phi^T; Phi, 0] [dq''/dz; dF_f/dz] = -[dR/dz; dC/dz]` (`q''`, `F_f` held fixed in
//! the partials), where
//!
//! - `dR/dq_j = sum_masses m_p [-e_j rho_j.(a_p - g) + T_p^T (-rho_j q''_j - J rho_j
//!   qdot_j^2)] + sum_points e_j rho_j.f_p + e_j rho_j.F_ext - dQ/dq_j`
//!   (this is `dM_q/dq_j q'' - dF_q/dq_j - dPhi^T/dq_j F_f`);
//! - `dR/dqdot_j = sum_masses m_p T_p^T (-2 rho_j qdot_j) - dQ/dqdot_j` (the Coriolis and
//!   centrifugal terms, knee and ankle dampers);
//! - `dR/du = -dQ/du`: `-(e_theta2 - e_theta1)` for the hip torque, `-(e_f - e_s)` for an
//!   ankle, `-(e_2s - e_2)` for the extra knee torque, `-T_p^T e_x`, `-T_p^T e_y` for the
//!   external point force;
//! - a point row (component `c` of point `p`): `C = e_c.(a_p + 2 alpha v_p + beta^2 (p -
//!   anchor))`, so `dC/dq_j = e_c.(-rho_j q''_j - J rho_j qdot_j^2 - 2 alpha rho_j qdot_j +
//!   beta^2 t_j)` and `dC/dqdot_j = e_c.(-2 rho_j qdot_j + 2 alpha t_j)`;
//! - a joint row (body coupling, knee lock, foot lock: constant `Phi`, `gamma = 0`):
//!   `dC/dq = beta^2 Phi`, `dC/dqdot = 2 alpha Phi`; `dC/du = 0`.
//!
//! The knee spring and damper and the ankle damper of the parameters are part of `Q` and are
//! differentiated here; the torques of [`JointTorques`] are inputs held fixed, and their
//! derivatives ([`TorqueInput`]) let a caller chain the rule through its own torque laws
//! (`dq''/dx = dq''/dx|_u + dq''/du du/dx`). `q''` and `F_f` are affine in the inputs.
//!
//! # The impact solve (eq. 15)
//! [`Walker::impact_solve_into`] solves `R := M_q (qdot^+ - qdot^-) - Phi^T I_f = 0`,
//! `C := Phi qdot^+ = 0`. With `D = qdot^+ - qdot^-`, again with the matrix of eq. (15),
//!
//! - `dR/dq_j = sum_masses m_p [-e_j rho_j.(T_p D) - T_p^T rho_j D_j] + sum_points e_j
//!   rho_j.f_p` (`dM_q/dq_j D - dPhi^T/dq_j I_f`), `dR/dqdot^- = -M_q`;
//! - point rows `dC/dq_j = -e_c.rho_j qdot^+_j`, joint rows `0`; `dC/dqdot^- = 0`.
//!
//! So `dqdot^+/dqdot^-` is the `M`-orthogonal projector onto `Phi qdot = 0`, and
//! `dqdot^+/dq` is the part of the reset Jacobian `R_x` that the configuration contributes.
//!
//! # Solving
//! The multiple right-hand sides are solved like eq. (11) itself, by the Cholesky factor of
//! `M_q` and of the Schur complement `Phi M_q^-1 Phi^T`, with one step of iterative refinement
//! on the whole system. Everything is in fixed-capacity arrays: no allocation.

// Index loops mirror the matrix formulas of the doc comments.
#![allow(clippy::needless_range_loop)]

use crate::constraints::{
    Constraint, ConstraintSet, Stabilization, Workspace, MAX_CHUNK, MAX_ROWS,
};
use crate::dense::{backward, cholesky_rel, forward};
use crate::error::ModelError;
use crate::walker::{point_kinematics, JointTorques, Leg, Point, Pose, Walker, MAX_DOF};

/// Number of torque inputs of [`JointTorques`] that [`KktDerivatives`] differentiates with
/// respect to (see [`TorqueInput`]).
pub const TORQUE_INPUTS: usize = 6;

/// Largest number of right-hand sides of one derivative solve.
const MAX_COLS: usize = 2 * MAX_DOF + TORQUE_INPUTS;

/// One scalar input of [`JointTorques`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TorqueInput {
    /// [`JointTorques::hip`], N m.
    Hip,
    /// [`JointTorques::ankle`] of a leg, N m (no effect with point feet).
    Ankle(Leg),
    /// [`JointTorques::knee`], N m (no effect without knees).
    Knee,
    /// The x component of [`JointTorques::point_force`], N (no effect when it is `None`).
    PointForceX,
    /// The y component of [`JointTorques::point_force`], N (no effect when it is `None`).
    PointForceY,
}

impl TorqueInput {
    /// Every input, in the order of [`TorqueInput::index`].
    pub const ALL: [TorqueInput; TORQUE_INPUTS] = [
        TorqueInput::Hip,
        TorqueInput::Ankle(Leg::One),
        TorqueInput::Ankle(Leg::Two),
        TorqueInput::Knee,
        TorqueInput::PointForceX,
        TorqueInput::PointForceY,
    ];

    /// Position in [`TorqueInput::ALL`] (and in the rows of [`KktDerivatives::dqdd_du`]).
    pub fn index(self) -> usize {
        match self {
            TorqueInput::Hip => 0,
            TorqueInput::Ankle(leg) => 1 + leg.index(),
            TorqueInput::Knee => 3,
            TorqueInput::PointForceX => 4,
            TorqueInput::PointForceY => 5,
        }
    }

    /// The input's value in `torques` (0 for an absent point force).
    pub fn value(self, torques: &JointTorques) -> f64 {
        match self {
            TorqueInput::Hip => torques.hip,
            TorqueInput::Ankle(leg) => torques.ankle[leg.index()],
            TorqueInput::Knee => torques.knee,
            TorqueInput::PointForceX => torques.point_force.map_or(0.0, |(_, f)| f[0]),
            TorqueInput::PointForceY => torques.point_force.map_or(0.0, |(_, f)| f[1]),
        }
    }

    /// `torques` with this input set to `value` (an absent point force stays absent).
    pub fn with_value(self, torques: &JointTorques, value: f64) -> JointTorques {
        let mut t = *torques;
        match self {
            TorqueInput::Hip => t.hip = value,
            TorqueInput::Ankle(leg) => t.ankle[leg.index()] = value,
            TorqueInput::Knee => t.knee = value,
            TorqueInput::PointForceX => {
                if let Some((_, f)) = &mut t.point_force {
                    f[0] = value;
                }
            }
            TorqueInput::PointForceY => {
                if let Some((_, f)) = &mut t.point_force {
                    f[1] = value;
                }
            }
        }
        t
    }
}

/// One direction `(dq, dqdot, du)` of a tangent (Jacobian-vector) derivative of the KKT solve
/// ([`Walker::kkt_tangents_into`]): `dq` and `dqd` have the walker's `n` entries, `du` one per
/// [`TorqueInput`] in the order of [`TorqueInput::index`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KktTangent<'a> {
    /// The direction's `q` part.
    pub dq: &'a [f64],
    /// The direction's `qdot` part.
    pub dqd: &'a [f64],
    /// The direction's torque-input part.
    pub du: [f64; TORQUE_INPUTS],
}

/// The derivatives of one KKT solve (eq. 11) with respect to the state `x = (q, qdot)` and
/// the torque inputs: the result of [`Walker::kkt_derivatives_into`]. Fixed capacity, no heap;
/// reuse one per thread.
#[derive(Debug, Clone)]
pub struct KktDerivatives {
    n: usize,
    m: usize,
    qdd: [f64; MAX_DOF],
    lambda: [f64; MAX_ROWS],
    /// Row `i`: `d q''_i / dq` (`..n`) then `d q''_i / dqdot` (`n..2n`).
    dqdd_dx: [[f64; 2 * MAX_DOF]; MAX_DOF],
    dlambda_dx: [[f64; 2 * MAX_DOF]; MAX_ROWS],
    dqdd_du: [[f64; TORQUE_INPUTS]; MAX_DOF],
    dlambda_du: [[f64; TORQUE_INPUTS]; MAX_ROWS],
}

impl Default for KktDerivatives {
    fn default() -> Self {
        KktDerivatives {
            n: 0,
            m: 0,
            qdd: [0.0; MAX_DOF],
            lambda: [0.0; MAX_ROWS],
            dqdd_dx: [[0.0; 2 * MAX_DOF]; MAX_DOF],
            dlambda_dx: [[0.0; 2 * MAX_DOF]; MAX_ROWS],
            dqdd_du: [[0.0; TORQUE_INPUTS]; MAX_DOF],
            dlambda_du: [[0.0; TORQUE_INPUTS]; MAX_ROWS],
        }
    }
}

impl KktDerivatives {
    /// A fresh (empty) result.
    pub fn new() -> Self {
        Self::default()
    }
    /// Number of coordinates `n`.
    pub fn dof(&self) -> usize {
        self.n
    }
    /// Number of constraint rows `m`.
    pub fn rows(&self) -> usize {
        self.m
    }
    /// The accelerations `q''` of the solve differentiated.
    pub fn qdd(&self) -> &[f64] {
        &self.qdd[..self.n]
    }
    /// The multipliers `F_f` of the solve differentiated (one per row of the set).
    pub fn multipliers(&self) -> &[f64] {
        &self.lambda[..self.m]
    }
    /// `d q''_i / dx`, `x = (q, qdot)`: `2n` entries, `d/dq` first.
    pub fn dqdd_dx(&self, i: usize) -> &[f64] {
        &self.dqdd_dx[i.min(MAX_DOF - 1)][..2 * self.n]
    }
    /// `d q''_i / dq` (`n` entries).
    pub fn dqdd_dq(&self, i: usize) -> &[f64] {
        &self.dqdd_dx[i.min(MAX_DOF - 1)][..self.n]
    }
    /// `d q''_i / dqdot` (`n` entries).
    pub fn dqdd_dqd(&self, i: usize) -> &[f64] {
        &self.dqdd_dx[i.min(MAX_DOF - 1)][self.n..2 * self.n]
    }
    /// `d q''_i / du` for every [`TorqueInput`], in the order of [`TorqueInput::index`].
    pub fn dqdd_du(&self, i: usize) -> &[f64; TORQUE_INPUTS] {
        &self.dqdd_du[i.min(MAX_DOF - 1)]
    }
    /// `d F_f,r / dx`, `x = (q, qdot)`: `2n` entries, `d/dq` first.
    pub fn dlambda_dx(&self, r: usize) -> &[f64] {
        &self.dlambda_dx[r.min(MAX_ROWS - 1)][..2 * self.n]
    }
    /// `d F_f,r / dq`.
    pub fn dlambda_dq(&self, r: usize) -> &[f64] {
        &self.dlambda_dx[r.min(MAX_ROWS - 1)][..self.n]
    }
    /// `d F_f,r / dqdot`.
    pub fn dlambda_dqd(&self, r: usize) -> &[f64] {
        &self.dlambda_dx[r.min(MAX_ROWS - 1)][self.n..2 * self.n]
    }
    /// `d F_f,r / du` for every [`TorqueInput`].
    pub fn dlambda_du(&self, r: usize) -> &[f64; TORQUE_INPUTS] {
        &self.dlambda_du[r.min(MAX_ROWS - 1)]
    }
}

/// The derivatives of one impact solve (eq. 15) with respect to `q` and `qdot^-`: the result
/// of [`Walker::impact_derivatives_into`].
#[derive(Debug, Clone)]
pub struct ImpactDerivatives {
    n: usize,
    m: usize,
    qd_plus: [f64; MAX_DOF],
    impulses: [f64; MAX_ROWS],
    /// Row `i`: `d qdot^+_i / dq` (`..n`) then `d qdot^+_i / dqdot^-` (`n..2n`).
    dqdp_dx: [[f64; 2 * MAX_DOF]; MAX_DOF],
    dimp_dx: [[f64; 2 * MAX_DOF]; MAX_ROWS],
}

impl Default for ImpactDerivatives {
    fn default() -> Self {
        ImpactDerivatives {
            n: 0,
            m: 0,
            qd_plus: [0.0; MAX_DOF],
            impulses: [0.0; MAX_ROWS],
            dqdp_dx: [[0.0; 2 * MAX_DOF]; MAX_DOF],
            dimp_dx: [[0.0; 2 * MAX_DOF]; MAX_ROWS],
        }
    }
}

impl ImpactDerivatives {
    /// A fresh (empty) result.
    pub fn new() -> Self {
        Self::default()
    }
    /// Number of coordinates `n`.
    pub fn dof(&self) -> usize {
        self.n
    }
    /// Number of constraint rows `m`.
    pub fn rows(&self) -> usize {
        self.m
    }
    /// The post-impact velocities `qdot^+` of the solve differentiated.
    pub fn qd_plus(&self) -> &[f64] {
        &self.qd_plus[..self.n]
    }
    /// The impulses of the solve differentiated (one per row of the set), N s.
    pub fn impulses(&self) -> &[f64] {
        &self.impulses[..self.m]
    }
    /// `d qdot^+_i / d(q, qdot^-)`: `2n` entries, `d/dq` first.
    pub fn dqd_plus_dx(&self, i: usize) -> &[f64] {
        &self.dqdp_dx[i.min(MAX_DOF - 1)][..2 * self.n]
    }
    /// `d qdot^+_i / dq`.
    pub fn dqd_plus_dq(&self, i: usize) -> &[f64] {
        &self.dqdp_dx[i.min(MAX_DOF - 1)][..self.n]
    }
    /// `d qdot^+_i / dqdot^-`.
    pub fn dqd_plus_dqd_minus(&self, i: usize) -> &[f64] {
        &self.dqdp_dx[i.min(MAX_DOF - 1)][self.n..2 * self.n]
    }
    /// `d I_r / d(q, qdot^-)`: `2n` entries, `d/dq` first.
    pub fn dimpulse_dx(&self, r: usize) -> &[f64] {
        &self.dimp_dx[r.min(MAX_ROWS - 1)][..2 * self.n]
    }
    /// `d I_r / dq`.
    pub fn dimpulse_dq(&self, r: usize) -> &[f64] {
        &self.dimp_dx[r.min(MAX_ROWS - 1)][..self.n]
    }
    /// `d I_r / dqdot^-`.
    pub fn dimpulse_dqd_minus(&self, r: usize) -> &[f64] {
        &self.dimp_dx[r.min(MAX_ROWS - 1)][self.n..2 * self.n]
    }
}

fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

/// The derivative data of one point: the summed columns `t_j` of `T_p`, the turning parts
/// `rho_j` (zero for `x_h`, `y_h`), their quarter turns `s_j = J rho_j` (`= t_j` for angles,
/// zero for the hip coordinates) and the convective acceleration.
struct PointKin {
    t: [[f64; 2]; MAX_DOF],
    rho: [[f64; 2]; MAX_DOF],
    s: [[f64; 2]; MAX_DOF],
    conv: [f64; 2],
    /// The coordinates whose column is not structurally zero, each once, in the order of
    /// the Jacobian's columns: `x_h`, `y_h`, then the chain's angles (at most three).
    nz: [usize; 5],
    nnz: usize,
}

impl PointKin {
    /// The coordinates of the structurally nonzero columns (`x_h`, `y_h` first).
    fn cols(&self) -> &[usize] {
        &self.nz[..self.nnz]
    }

    fn new(w: &Walker, p: Point, q: &[f64], qd: &[f64]) -> Result<PointKin, ModelError> {
        PointKin::at(w, p, &Pose::new(q), qd)
    }

    /// [`PointKin::new`] at a pose whose sines and cosines are already computed.
    fn at(w: &Walker, p: Point, pose: &Pose, qd: &[f64]) -> Result<PointKin, ModelError> {
        let mut k = PointKin {
            t: [[0.0; 2]; MAX_DOF],
            rho: [[0.0; 2]; MAX_DOF],
            s: [[0.0; 2]; MAX_DOF],
            conv: [0.0; 2],
            nz: [0; 5],
            nnz: 0,
        };
        k.fill(w, p, pose, qd)?;
        Ok(k)
    }

    /// Overwrite with the data of point `p` at `pose` (in place: the tangent loops reuse one,
    /// so the arrays are neither moved nor cleared beyond the columns last set).
    fn fill(&mut self, w: &Walker, p: Point, pose: &Pose, qd: &[f64]) -> Result<(), ModelError> {
        let (_, jac, conv) = point_kinematics(w, p, pose, qd)?;
        for i in 0..self.nnz {
            let j = self.nz[i];
            self.t[j] = [0.0; 2];
            self.rho[j] = [0.0; 2];
            self.s[j] = [0.0; 2];
        }
        self.nnz = 0;
        self.conv = conv;
        for &(i, c) in jac.columns() {
            let i = i.min(MAX_DOF - 1);
            if !self.nz[..self.nnz].contains(&i) && self.nnz < self.nz.len() {
                self.nz[self.nnz] = i;
                self.nnz += 1;
            }
            self.t[i][0] += c[0];
            self.t[i][1] += c[1];
            // Columns of the angles (index >= 2) are `J R c`: `R c = (c_y, -c_x)`.
            if i >= 2 {
                self.rho[i][0] += c[1];
                self.rho[i][1] -= c[0];
                self.s[i][0] += c[0];
                self.s[i][1] += c[1];
            }
        }
        Ok(())
    }

    /// `T_p v`.
    fn apply(&self, n: usize, v: &[f64]) -> [f64; 2] {
        let mut a = [0.0; 2];
        for j in 0..n {
            a[0] += self.t[j][0] * v[j];
            a[1] += self.t[j][1] * v[j];
        }
        a
    }
}

/// The factored matrix `[M_q, -Phi^T; Phi, 0]` of eq. (11) and (15).
struct KktFactor {
    n: usize,
    m: usize,
    /// `M_q`, full.
    mass: [[f64; MAX_DOF]; MAX_DOF],
    phi: [[f64; MAX_DOF]; MAX_ROWS],
    /// Cholesky factor of `M_q` (lower).
    l: [[f64; MAX_DOF]; MAX_DOF],
    /// `Y = L^-1 Phi^T`, by rows of `Phi`.
    y: [[f64; MAX_DOF]; MAX_ROWS],
    /// Cholesky factor of `S = Y^T Y` (lower).
    s: [[f64; MAX_ROWS]; MAX_ROWS],
}

impl KktFactor {
    /// Factor at `q`, the rows of `Phi` taken from `ws` (evaluated at the same `q`).
    fn new(
        w: &Walker,
        q: &[f64],
        set: &ConstraintSet,
        ws: &Workspace,
    ) -> Result<KktFactor, ModelError> {
        let n = w.dof().min(MAX_DOF);
        let m = set.rows().min(MAX_ROWS);
        let mut f = KktFactor {
            n,
            m,
            mass: [[0.0; MAX_DOF]; MAX_DOF],
            phi: [[0.0; MAX_DOF]; MAX_ROWS],
            l: [[0.0; MAX_DOF]; MAX_DOF],
            y: [[0.0; MAX_DOF]; MAX_ROWS],
            s: [[0.0; MAX_ROWS]; MAX_ROWS],
        };
        let mut buf = [0.0; MAX_DOF * MAX_DOF];
        w.mass_matrix_into(q, &mut buf[..n * n])?;
        for i in 0..n {
            for j in 0..n {
                f.mass[i][j] = buf[i * n + j];
            }
        }
        for r in 0..m {
            let row = ws.phi_row(r);
            if row.len() != n || ws.multipliers().len() != m {
                return Err(ModelError::DimensionMismatch {
                    what: "constraint rows in the workspace",
                    expected: n,
                    got: row.len(),
                });
            }
            f.phi[r][..n].copy_from_slice(row);
        }
        f.l = f.mass;
        cholesky_rel(&mut f.l, n, 0.0)
            .map_err(|(pivot, value)| ModelError::SingularMassMatrix { pivot, value })?;
        let mut smax: f64 = 0.0;
        for r in 0..m {
            f.y[r] = f.phi[r];
            forward(&f.l, n, &mut f.y[r]);
        }
        for a in 0..m {
            for b in 0..=a {
                let mut v = 0.0;
                for k in 0..n {
                    v += f.y[a][k] * f.y[b][k];
                }
                f.s[a][b] = v;
            }
            smax = smax.max(f.s[a][a]);
        }
        cholesky_rel(&mut f.s, m, 1e-13 * smax).map_err(|(pivot, value)| {
            ModelError::SingularConstraints {
                row: set.row_names().get(pivot).cloned().unwrap_or_default(),
                value,
            }
        })?;
        Ok(f)
    }

    /// Solve `M x - Phi^T y = a`, `Phi x = b` by the Schur complement.
    fn solve_once(&self, a: &[f64; MAX_DOF], b: &[f64; MAX_ROWS]) -> SolvePair {
        let (n, m) = (self.n, self.m);
        let mut w = *a;
        forward(&self.l, n, &mut w);
        let mut y = [0.0; MAX_ROWS];
        for r in 0..m {
            let mut v = b[r];
            for k in 0..n {
                v -= self.y[r][k] * w[k];
            }
            y[r] = v;
        }
        forward(&self.s, m, &mut y);
        backward(&self.s, m, &mut y);
        let mut x = w;
        for k in 0..n {
            for r in 0..m {
                x[k] += self.y[r][k] * y[r];
            }
        }
        backward(&self.l, n, &mut x);
        (x, y)
    }

    /// [`KktFactor::solve_once`] with one step of iterative refinement on the whole system.
    fn solve(&self, a: &[f64; MAX_DOF], b: &[f64; MAX_ROWS]) -> SolvePair {
        let (n, m) = (self.n, self.m);
        let (mut x, mut y) = self.solve_once(a, b);
        let mut ra = [0.0; MAX_DOF];
        let mut rb = [0.0; MAX_ROWS];
        for i in 0..n {
            let mut v = a[i];
            for k in 0..n {
                v -= self.mass[i][k] * x[k];
            }
            for r in 0..m {
                v += self.phi[r][i] * y[r];
            }
            ra[i] = v;
        }
        for r in 0..m {
            let mut v = b[r];
            for k in 0..n {
                v -= self.phi[r][k] * x[k];
            }
            rb[r] = v;
        }
        let (dx, dy) = self.solve_once(&ra, &rb);
        for i in 0..n {
            x[i] += dx[i];
        }
        for r in 0..m {
            y[r] += dy[r];
        }
        (x, y)
    }
}

type SolvePair = ([f64; MAX_DOF], [f64; MAX_ROWS]);

/// The rate columns' offset in the tangents' state matrix `G` (one column per angle, the
/// angles' rates after them).
pub(crate) const G_RATES: usize = MAX_DOF - 2;
/// The columns of `G`.
pub(crate) const G_COLS: usize = 2 * G_RATES;

/// The constrained points of a set with their rows: `(point, [row of x, row of y])`, `None`
/// for a component not constrained; joint rows (constant `Phi`) as `Joint(row)`.
enum RowGroup {
    Point(Point, [Option<usize>; 2]),
    Joint(usize),
}

fn row_groups(set: &ConstraintSet) -> impl Iterator<Item = RowGroup> + '_ {
    let mut r = 0;
    set.constraints().iter().map(move |c| {
        let g = match *c {
            Constraint::PointFixed { point, .. } => RowGroup::Point(point, [Some(r), Some(r + 1)]),
            Constraint::PointHeight { point, .. } => RowGroup::Point(point, [None, Some(r)]),
            Constraint::BodyCoupling | Constraint::KneeLock | Constraint::FootLocked(_) => {
                RowGroup::Joint(r)
            }
        };
        r += c.rows();
        g
    })
}

/// The multipliers of a point's rows as a force vector.
fn point_force(rows: [Option<usize>; 2], lambda: &[f64]) -> [f64; 2] {
    let at = |r: Option<usize>| r.and_then(|r| lambda.get(r)).copied().unwrap_or(0.0);
    [at(rows[0]), at(rows[1])]
}

fn finite(v: &[f64], what: &'static str) -> Result<(), ModelError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(ModelError::NonFinite { what })
    }
}

impl Walker {
    /// The exact derivatives of the KKT solve of eq. (11) (with the Baumgarte terms of
    /// `stab`, as [`Walker::kkt_solve_into`]) with respect to `q`, `qdot` (the inputs of
    /// `torques` held fixed) and each [`TorqueInput`], into `out`; the solve itself is left in
    /// `ws` (and copied into `out`). The derivation is in the [module docs](self): one more
    /// solve with the matrix of eq. (11) and `2n + 6` right-hand sides.
    #[allow(clippy::too_many_arguments)]
    pub fn kkt_derivatives_into(
        &self,
        q: &[f64],
        qd: &[f64],
        torques: &JointTorques,
        set: &ConstraintSet,
        stab: Stabilization,
        ws: &mut Workspace,
        out: &mut KktDerivatives,
    ) -> Result<(), ModelError> {
        self.kkt_solve_into(q, qd, torques, set, stab, ws)?;
        let n = self.dof().min(MAX_DOF);
        let m = set.rows().min(MAX_ROWS);
        let fac = KktFactor::new(self, q, set, ws)?;
        let mut qdd = [0.0; MAX_DOF];
        qdd[..n].copy_from_slice(ws.solution());
        let mut lambda = [0.0; MAX_ROWS];
        lambda[..m].copy_from_slice(ws.multipliers());
        // The unit directions: q_j at column j, qdot_j at n + j, input k at 2n + k.
        let mut units = [[0.0; MAX_DOF]; MAX_DOF];
        for (j, u) in units.iter_mut().enumerate() {
            u[j] = 1.0;
        }
        let zero = [0.0; MAX_DOF];
        let mut tangents = [KktTangent {
            dq: &zero[..n],
            dqd: &zero[..n],
            du: [0.0; TORQUE_INPUTS],
        }; MAX_COLS];
        for j in 0..n {
            tangents[j].dq = &units[j][..n];
            tangents[n + j].dqd = &units[j][..n];
        }
        for k in 0..TORQUE_INPUTS {
            tangents[2 * n + k].du[k] = 1.0;
        }
        let cols = 2 * n + TORQUE_INPUTS;
        let mut a = [[0.0; MAX_DOF]; MAX_COLS];
        let mut b = [[0.0; MAX_ROWS]; MAX_COLS];
        self.tangent_rhs(
            q,
            qd,
            (&qdd, &lambda),
            torques,
            set,
            stab,
            ws,
            &tangents[..cols],
            (&mut a[..cols], &mut b[..cols]),
        )?;
        // One KKT solve per variable: [M, -Phi^T; Phi, 0] [dq''; dF_f] = -[dR; dC].
        out.n = n;
        out.m = m;
        out.qdd = qdd;
        out.lambda = lambda;
        for col in 0..cols {
            let (x, y) = fac.solve(&a[col], &b[col]);
            if col < 2 * n {
                for i in 0..n {
                    out.dqdd_dx[i][col] = x[i];
                }
                for r in 0..m {
                    out.dlambda_dx[r][col] = y[r];
                }
            } else {
                let k = col - 2 * n;
                for i in 0..n {
                    out.dqdd_du[i][k] = x[i];
                }
                for r in 0..m {
                    out.dlambda_du[r][k] = y[r];
                }
            }
        }
        for i in 0..n {
            finite(&out.dqdd_dx[i][..2 * n], "acceleration derivatives")?;
            finite(&out.dqdd_du[i], "acceleration derivatives")?;
        }
        for r in 0..m {
            finite(&out.dlambda_dx[r][..2 * n], "constraint force derivatives")?;
            finite(&out.dlambda_du[r], "constraint force derivatives")?;
        }
        Ok(())
    }

    /// `-[dR/dz t; dC/dz t]` of the [module docs](self) for each tangent `t` of `tangents`
    /// (into `rhs.0[i]`, `rhs.1[i]`), at the solve `sol = (q'', F_f)` of `(q, qdot,
    /// torques)`, the rows of `Phi` read from `ws`. The partials of the module docs contracted
    /// with the direction: per mass or point, `O(n)` per tangent.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn tangent_rhs(
        &self,
        q: &[f64],
        qd: &[f64],
        sol: (&[f64; MAX_DOF], &[f64; MAX_ROWS]),
        torques: &JointTorques,
        set: &ConstraintSet,
        stab: Stabilization,
        ws: &Workspace,
        tangents: &[KktTangent<'_>],
        rhs: (&mut [[f64; MAX_DOF]], &mut [[f64; MAX_ROWS]]),
    ) -> Result<(), ModelError> {
        let (qdd, lambda) = sol;
        let (ra, rb) = rhs;
        let n = self.dof().min(MAX_DOF);
        let m = set.rows().min(MAX_ROWS);
        for t in tangents {
            if t.dq.len() < n || t.dqd.len() < n {
                return Err(ModelError::DimensionMismatch {
                    what: "tangent direction",
                    expected: n,
                    got: t.dq.len().min(t.dqd.len()),
                });
            }
        }
        let k = tangents.len().min(ra.len()).min(rb.len());
        // dR t into ra, dC t into rb; negated at the end.
        for i in 0..k {
            ra[i] = [0.0; MAX_DOF];
            rb[i] = [0.0; MAX_ROWS];
        }
        // The KKT solve's pose when it was at this q (the documented use), else a new one.
        let pose = if q.get(..n) == Some(&ws.pose.q[..n]) {
            ws.pose
        } else {
            Pose::new(q)
        };
        let mut kin = PointKin::at(self, Point::Hip, &pose, qd)?;
        let c = *self.coords();
        let (a2, b2) = (2.0 * stab.alpha, stab.beta * stab.beta);
        // The state part of dR, the same for every tangent, as one matrix `G`
        // (`dR = G (dq, dqdot) + ...`), assembled here and applied to each tangent below. `R`
        // depends on the angles and their rates only (not on `x_h`, `y_h` or their rates), so
        // `G` keeps those columns: angle `j` at column `j - 2` for `dq_j` and
        // [`G_RATES`]` + j - 2` for `dqdot_j`.
        let mut gm = [[0.0; G_COLS]; MAX_DOF];
        // The point masses: d(sum_p T_p^T m_p (a_p - g)) = d(M_q q'' - F_q), in closed form.
        self.add_mass_state_jacobian(&pose, qd, qdd, &mut gm);
        // The constraint rows: -Phi^T F_f (into `G`) and C. A joint row's `dC` is
        // `beta^2 Phi dq + 2 alpha Phi dqdot`: nothing without Baumgarte terms.
        let baumgarte = a2 != 0.0 || b2 != 0.0;
        for group in row_groups(set) {
            match group {
                RowGroup::Joint(row) => {
                    if !baumgarte {
                        continue;
                    }
                    let row = row.min(MAX_ROWS - 1);
                    let phi = ws.phi_row(row);
                    for (t, r) in tangents.iter().zip(rb.iter_mut()).take(k) {
                        let mut v = 0.0;
                        for j in 0..n.min(phi.len()) {
                            v += phi[j] * (b2 * t.dq[j] + a2 * t.dqd[j]);
                        }
                        r[row] += v;
                    }
                }
                RowGroup::Point(p, rows) => {
                    kin.fill(self, p, &pose, qd)?;
                    let f = point_force(rows, &lambda[..m]);
                    // dC/dq_j and dC/dqdot_j of each constrained component.
                    let mut cq = [[0.0; MAX_DOF]; 2];
                    let mut cqd = [[0.0; MAX_DOF]; 2];
                    for &j in kin.cols() {
                        // (`rho` is zero on x_h and y_h: their columns are constant.)
                        if j >= 2 {
                            gm[j][j - 2] += dot(kin.rho[j], f);
                        }
                        for comp in 0..2 {
                            cq[comp][j] = -kin.rho[j][comp] * qdd[j]
                                - kin.s[j][comp] * qd[j] * qd[j]
                                - a2 * kin.rho[j][comp] * qd[j]
                                + b2 * kin.t[j][comp];
                            cqd[comp][j] = -2.0 * kin.rho[j][comp] * qd[j] + a2 * kin.t[j][comp];
                        }
                    }
                    // Dense rows of MAX_DOF (zero off the point's columns), 4 lanes at a time
                    // as `G` below: fixed-length products instead of a gather per column.
                    const _: () = assert!(MAX_DOF % 4 == 0, "rows are taken 4 at a time");
                    for (i, t) in tangents.iter().enumerate().take(k) {
                        let (mut x, mut xd) = ([0.0; MAX_DOF], [0.0; MAX_DOF]);
                        x[..n].copy_from_slice(&t.dq[..n]);
                        xd[..n].copy_from_slice(&t.dqd[..n]);
                        for (comp, row) in rows.iter().enumerate() {
                            let Some(row) = *row else { continue };
                            let mut acc = [0.0; 4];
                            for c in (0..MAX_DOF).step_by(4) {
                                for l in 0..4 {
                                    acc[l] +=
                                        cq[comp][c + l] * x[c + l] + cqd[comp][c + l] * xd[c + l];
                                }
                            }
                            rb[i][row.min(MAX_ROWS - 1)] += (acc[0] + acc[1]) + (acc[2] + acc[3]);
                        }
                    }
                }
            }
        }
        // The inputs and the spring and damper laws of the parameters: -Q.
        let (ifx, ify) = (
            TorqueInput::PointForceX.index(),
            TorqueInput::PointForceY.index(),
        );
        if let Some((p, force)) = torques.point_force {
            if self.has_point(p) {
                kin.fill(self, p, &pose, qd)?;
                for (t, r) in tangents.iter().zip(ra.iter_mut()).take(k) {
                    for &j in kin.cols() {
                        r[j] += dot(kin.rho[j], force) * t.dq[j]
                            - kin.t[j][0] * t.du[ifx]
                            - kin.t[j][1] * t.du[ify];
                    }
                }
            }
        }
        // A torque `tau` on `on` with reaction on `reaction` adds `tau (e_on - e_reaction)` to
        // Q: its change `dtau` subtracts that from dR.
        let ca = self.params().ankle.damping;
        for (t, r) in tangents.iter().zip(ra.iter_mut()).take(k) {
            // The angles of `(dq, dqdot)` packed at the fixed layout of `G`'s rows (zeros
            // beyond `n`), so the products run over whole fixed-size rows.
            const _: () = assert!(G_COLS % 4 == 0, "rows are taken 4 at a time");
            let mut x = [0.0; G_COLS];
            if n > 2 {
                x[..n - 2].copy_from_slice(&t.dq[2..n]);
                x[G_RATES..G_RATES + n - 2].copy_from_slice(&t.dqd[2..n]);
            }
            for (ri, row) in r.iter_mut().zip(&gm).take(n) {
                let mut acc = [0.0; 4];
                for (rc, xc) in row.chunks_exact(4).zip(x.chunks_exact(4)) {
                    for l in 0..4 {
                        acc[l] += rc[l] * xc[l];
                    }
                }
                *ri += (acc[0] + acc[1]) + (acc[2] + acc[3]);
            }
            let mut torque = |on: usize, reaction: usize, dtau: f64| {
                r[on] -= dtau;
                r[reaction] += dtau;
            };
            torque(c.theta2, c.theta1, t.du[TorqueInput::Hip.index()]);
            if let Some(i2s) = c.theta2s {
                let kn = &self.params().knee;
                let i2 = c.theta2;
                let spring = -kn.stiffness * (t.dq[i2s] - t.dq[i2]);
                let damper = -kn.damping * (t.dqd[i2s] - t.dqd[i2]);
                torque(i2s, i2, t.du[TorqueInput::Knee.index()] + spring + damper);
            }
            for leg in [Leg::One, Leg::Two] {
                if let Some(f) = c.foot(leg) {
                    let s = c.shank(leg);
                    let damper = -ca * (t.dqd[f] - t.dqd[s]);
                    torque(f, s, t.du[TorqueInput::Ankle(leg).index()] + damper);
                }
            }
        }
        for i in 0..k {
            ra[i].iter_mut().for_each(|v| *v = -*v);
            rb[i].iter_mut().for_each(|v| *v = -*v);
        }
        Ok(())
    }

    /// Tangent (Jacobian-vector) derivatives of the KKT solve of eq. (11): for each direction
    /// `t = (dq, dqdot, du)` of `tangents`, `dq'' = (dq''/dx) (dq, dqdot) + (dq''/du) du` into
    /// `dqdd[i * n..(i + 1) * n]` and the multipliers' `dF_f` into `dlambda[i * m..(i + 1) *
    /// m]` (`n` coordinates, `m` rows of `set`). The directional form of
    /// [`Walker::kkt_derivatives_into`] (the same partials, [module docs](self)), for the
    /// variational equations of a few columns: one solve per direction, with the factors of
    /// the KKT solve itself. [`Walker::kkt_tangent_accelerations_into`] gives `dq''` alone,
    /// for less.
    ///
    /// `ws` must hold [`Walker::kkt_solve_into`] at exactly `(q, qd, torques, set, stab)` (the
    /// factors and the solution are read from it, not recomputed); a workspace of another
    /// dimension or row count is a [`ModelError::DimensionMismatch`].
    #[allow(clippy::too_many_arguments)]
    pub fn kkt_tangents_into(
        &self,
        q: &[f64],
        qd: &[f64],
        torques: &JointTorques,
        set: &ConstraintSet,
        stab: Stabilization,
        ws: &Workspace,
        tangents: &[KktTangent<'_>],
        dqdd: &mut [f64],
        dlambda: &mut [f64],
    ) -> Result<(), ModelError> {
        self.tangents_impl(q, qd, torques, set, stab, ws, tangents, dqdd, Some(dlambda))
    }

    /// [`Walker::kkt_tangents_into`] without the multipliers' tangents: `dq''` only (the
    /// variational equations' use). The same `dq''`, bit for bit; the recovery of the
    /// eliminated rows' multipliers is skipped.
    #[allow(clippy::too_many_arguments)]
    pub fn kkt_tangent_accelerations_into(
        &self,
        q: &[f64],
        qd: &[f64],
        torques: &JointTorques,
        set: &ConstraintSet,
        stab: Stabilization,
        ws: &Workspace,
        tangents: &[KktTangent<'_>],
        dqdd: &mut [f64],
    ) -> Result<(), ModelError> {
        self.tangents_impl(q, qd, torques, set, stab, ws, tangents, dqdd, None)
    }

    /// The body of [`Walker::kkt_tangents_into`], the multipliers' tangents when asked for.
    #[allow(clippy::too_many_arguments)]
    fn tangents_impl(
        &self,
        q: &[f64],
        qd: &[f64],
        torques: &JointTorques,
        set: &ConstraintSet,
        stab: Stabilization,
        ws: &Workspace,
        tangents: &[KktTangent<'_>],
        dqdd: &mut [f64],
        dlambda: Option<&mut [f64]>,
    ) -> Result<(), ModelError> {
        self.check_len("q", q)?;
        self.check_len("qdot", qd)?;
        let n = self.dof().min(MAX_DOF);
        let m = set.rows().min(MAX_ROWS);
        if ws.solution().len() != n || ws.multipliers().len() != m {
            return Err(ModelError::DimensionMismatch {
                what: "workspace of the KKT solve (rows)",
                expected: m,
                got: ws.multipliers().len(),
            });
        }
        let k = tangents.len();
        if dqdd.len() != k * n {
            return Err(ModelError::DimensionMismatch {
                what: "tangent accelerations output",
                expected: k * n,
                got: dqdd.len(),
            });
        }
        if let Some(dl) = &dlambda {
            if dl.len() != k * m {
                return Err(ModelError::DimensionMismatch {
                    what: "tangent multipliers output",
                    expected: k * m,
                    got: dl.len(),
                });
            }
        }
        #[cfg(target_arch = "x86_64")]
        if crate::simd::avx2() {
            // SAFETY: the CPU has AVX2, the only feature `tangents_body_avx2` enables.
            return unsafe {
                self.tangents_body_avx2(q, qd, torques, set, stab, ws, tangents, dqdd, dlambda)
            };
        }
        self.tangents_body(q, qd, torques, set, stab, ws, tangents, dqdd, dlambda)
    }

    /// The body of [`Walker::tangents_impl`] once its arguments are checked (`n`, `m` and the
    /// output lengths), inlined into both copies of [`crate::simd`].
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn tangents_body(
        &self,
        q: &[f64],
        qd: &[f64],
        torques: &JointTorques,
        set: &ConstraintSet,
        stab: Stabilization,
        ws: &Workspace,
        tangents: &[KktTangent<'_>],
        dqdd: &mut [f64],
        mut dlambda: Option<&mut [f64]>,
    ) -> Result<(), ModelError> {
        let n = self.dof().min(MAX_DOF);
        let m = set.rows().min(MAX_ROWS);
        let mut qdd = [0.0; MAX_DOF];
        qdd[..n].copy_from_slice(ws.solution());
        let mut lambda = [0.0; MAX_ROWS];
        lambda[..m].copy_from_slice(ws.multipliers());
        const CHUNK: usize = MAX_CHUNK;
        let mut a = [[0.0; MAX_DOF]; CHUNK];
        let mut b = [[0.0; MAX_ROWS]; CHUNK];
        for (ci, chunk) in tangents.chunks(CHUNK).enumerate() {
            let kc = chunk.len();
            self.tangent_rhs(
                q,
                qd,
                (&qdd, &lambda),
                torques,
                set,
                stab,
                ws,
                chunk,
                (&mut a[..kc], &mut b[..kc]),
            )?;
            ws.solve_factored(&mut a[..kc], &mut b[..kc], dlambda.is_some());
            for i in 0..kc {
                let col = ci * CHUNK + i;
                dqdd[col * n..(col + 1) * n].copy_from_slice(&a[i][..n]);
                if let Some(dl) = dlambda.as_deref_mut() {
                    dl[col * m..(col + 1) * m].copy_from_slice(&b[i][..m]);
                }
            }
        }
        finite(dqdd, "tangent accelerations")?;
        match dlambda {
            Some(dl) => finite(dl, "tangent constraint forces"),
            None => Ok(()),
        }
    }

    /// [`Walker::kkt_derivatives_into`] with its own workspace, returning the result.
    pub fn kkt_derivatives(
        &self,
        q: &[f64],
        qd: &[f64],
        torques: &JointTorques,
        set: &ConstraintSet,
        stab: Stabilization,
    ) -> Result<KktDerivatives, ModelError> {
        let mut ws = Workspace::new();
        let mut out = KktDerivatives::new();
        self.kkt_derivatives_into(q, qd, torques, set, stab, &mut ws, &mut out)?;
        Ok(out)
    }

    /// The exact derivatives of the impact solve of eq. (15) ([`Walker::impact_solve_into`])
    /// with respect to `q` and `qdot^-`, into `out`; the solve itself is left in `ws` (and
    /// copied into `out`). The derivation is in the [module docs](self).
    pub fn impact_derivatives_into(
        &self,
        q: &[f64],
        qd_minus: &[f64],
        set: &ConstraintSet,
        ws: &mut Workspace,
        out: &mut ImpactDerivatives,
    ) -> Result<(), ModelError> {
        self.impact_solve_into(q, qd_minus, set, ws)?;
        let n = self.dof().min(MAX_DOF);
        let m = set.rows().min(MAX_ROWS);
        let fac = KktFactor::new(self, q, set, ws)?;
        let mut qdp = [0.0; MAX_DOF];
        qdp[..n].copy_from_slice(ws.solution());
        let mut imp = [0.0; MAX_ROWS];
        imp[..m].copy_from_slice(ws.multipliers());
        let mut jump = [0.0; MAX_DOF];
        for i in 0..n {
            jump[i] = qdp[i] - qd_minus[i];
        }
        let mut dr = [[0.0; MAX_DOF]; 2 * MAX_DOF];
        let mut dc = [[0.0; MAX_ROWS]; 2 * MAX_DOF];
        // dM/dq_j (qdot^+ - qdot^-), mass by mass.
        for pm in self.point_masses() {
            let k = PointKin::new(self, pm.point, q, qd_minus)?;
            let v = k.apply(n, &jump[..n]);
            for j in 2..n {
                dr[j][j] -= pm.mass * dot(k.rho[j], v);
                let u = [-k.rho[j][0] * jump[j], -k.rho[j][1] * jump[j]];
                for i in 0..n {
                    dr[j][i] += pm.mass * dot(k.t[i], u);
                }
            }
        }
        // -dPhi^T/dq_j I and dPhi/dq_j qdot^+ (joint rows have a constant Phi).
        for group in row_groups(set) {
            if let RowGroup::Point(p, rows) = group {
                let k = PointKin::new(self, p, q, qd_minus)?;
                let f = point_force(rows, &imp[..m]);
                for j in 0..n {
                    dr[j][j] += dot(k.rho[j], f);
                    for (comp, row) in rows.iter().enumerate() {
                        let Some(r) = *row else { continue };
                        dc[j][r.min(MAX_ROWS - 1)] -= k.rho[j][comp] * qdp[j];
                    }
                }
            }
        }
        // dR/dqdot^- = -M.
        for j in 0..n {
            for i in 0..n {
                dr[n + j][i] = -fac.mass[i][j];
            }
        }
        out.n = n;
        out.m = m;
        out.qd_plus = qdp;
        out.impulses = imp;
        for col in 0..2 * n {
            let mut a = [0.0; MAX_DOF];
            let mut b = [0.0; MAX_ROWS];
            for i in 0..n {
                a[i] = -dr[col][i];
            }
            for r in 0..m {
                b[r] = -dc[col][r];
            }
            let (x, y) = fac.solve(&a, &b);
            for i in 0..n {
                out.dqdp_dx[i][col] = x[i];
            }
            for r in 0..m {
                out.dimp_dx[r][col] = y[r];
            }
        }
        for i in 0..n {
            finite(&out.dqdp_dx[i][..2 * n], "post-impact velocity derivatives")?;
        }
        for r in 0..m {
            finite(&out.dimp_dx[r][..2 * n], "impulse derivatives")?;
        }
        Ok(())
    }

    /// [`Walker::impact_derivatives_into`] with its own workspace, returning the result.
    pub fn impact_derivatives(
        &self,
        q: &[f64],
        qd_minus: &[f64],
        set: &ConstraintSet,
    ) -> Result<ImpactDerivatives, ModelError> {
        let mut ws = Workspace::new();
        let mut out = ImpactDerivatives::new();
        self.impact_derivatives_into(q, qd_minus, set, &mut ws, &mut out)?;
        Ok(out)
    }
}
