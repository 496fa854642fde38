//! The constraint catalogue, and the solves that use it: the KKT system of eq. (11) for
//! accelerations and contact forces, the impact system of eq. (15) for post-impact velocities
//! and impulses, and the projections back onto `xi(q) = 0` and `Phi qdot = 0`.
//!
//! Each constraint contributes rows of `xi(q)` (eq. 5 and 7), of `Phi = d xi / dq` and of the
//! convective term `gamma = (dPhi/dt) qdot`, so that `Phi q'' + gamma = 0` (eq. 10), all exact
//! (see [`crate::walker`] for the kinematics). Every row has a name (`heel2.normal`,
//! `toe1.tangential`, `body.coupling`, ...) by which callers read its multiplier: a force
//! (N) or torque (N m) in the KKT solve, an impulse (N s) in the impact solve. The sign is that
//! of eq. (6), `M_q q'' = F_q + Phi^T F_f`: a positive `*.normal` multiplier pushes the point
//! away from the ground.
//!
//! # Solving eq. (11) and eq. (15)
//! With `M_q = L L^T` (Cholesky; `M_q` is symmetric positive definite for point masses that
//! span every coordinate) the KKT system
//! `[M_q, -Phi^T; Phi, 0] [q''; F_f] = [F_q; -gamma]` is solved by its Schur complement:
//! `S = Phi M_q^-1 Phi^T = Y^T Y` with `Y = L^-1 Phi^T`, `S F_f = -gamma - Phi M_q^-1 F_q`,
//! `q'' = M_q^-1 (F_q + Phi^T F_f)`. The impact system is the same with `F_q -> M_q qdot^-`,
//! `gamma -> 0`. Both need independent constraint rows (`S` positive definite); dependent rows
//! are reported by name. Everything works in fixed-capacity arrays: no allocation per solve.
//!
//! [`Walker::kkt_solve_into`] solves the same system with fewer unknowns: each row that can
//! eliminates one coordinate (the coupling's `theta3`, the knee lock's `theta2s`, a locked
//! foot's angle, the first contact's `x_h` and `y_h`), and the Schur complement is taken of
//! the rows left, in the free coordinates (`crate::reduced`; phase B of the seven-link walker:
//! 4 free coordinates and 1 row instead of 8 and 5), with `M_q` and `F_q` in closed form
//! (`crate::assembly`). The impact solve and the projections keep the Schur complement above.

// Index loops mirror the matrix formulas of the doc comments (and the Cholesky recurrences).
#![allow(clippy::needless_range_loop)]

use crate::dense::{backward, backward_many, chol_solve, chol_solve_many, cholesky, forward_many};
use crate::error::ModelError;
use crate::reduced::{schur_rows, FactorError, Plan, Reduced};
use crate::walker::{point_kinematics, JointTorques, Leg, Point, Pose, Walker, MAX_DOF};

/// Largest number of constraint rows a [`ConstraintSet`] may have.
pub const MAX_ROWS: usize = 12;

/// One holonomic constraint of the catalogue.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Constraint {
    /// The bisecting upper-body coupling `theta3 - (theta1 + theta2)/2 = 0` (eq. 5, first row;
    /// Wisse et al. 2004). One row, `body.coupling` (a torque, N m).
    BodyCoupling,
    /// A point fixed at `anchor` in x and y (a contact that sticks: unlimited friction). Two
    /// rows: `<point>.tangential` (x) and `<point>.normal` (y), forces in N.
    PointFixed {
        /// The constrained point.
        point: Point,
        /// Where it is held, m.
        anchor: [f64; 2],
    },
    /// A point held at height `height` only (free to slide in x). One row, `<point>.normal`.
    PointHeight {
        /// The constrained point.
        point: Point,
        /// Its height, m (0: the ground).
        height: f64,
    },
    /// Leg 2's knee on its stop or locked, at the knee-lock angle:
    /// `theta2s - theta2 - kappa_lock = 0` ([`crate::Knee::lock_angle`], default 0). One row,
    /// `knee2.lock` (a torque on the shank, N m).
    KneeLock,
    /// A foot locked perpendicular to its shank: `theta_f - theta_s = 0` (MODEL.md 4, a foot
    /// with no ground contact; `theta_s` with [`Walker::shank_offset`]). One row, `ankle<leg>.lock` (a torque on the foot, N m).
    FootLocked(Leg),
}

/// The identifier of one constraint row: what [`Constraint::row_names`] spells as text
/// (`heel2.normal`, `toe1.tangential`, `body.coupling`, `knee2.lock`, `ankle1.lock`), as a
/// value. `Display` gives exactly that text; serde writes it as that text.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RowId {
    /// The x row of a [`Constraint::PointFixed`]: `<point>.tangential` (a friction force, N).
    Tangential(Point),
    /// The y row of a [`Constraint::PointFixed`] or [`Constraint::PointHeight`]:
    /// `<point>.normal` (a normal force, N; positive pushes the point away from the ground).
    Normal(Point),
    /// [`Constraint::BodyCoupling`]: `body.coupling` (a torque, N m).
    BodyCoupling,
    /// [`Constraint::KneeLock`]: `knee2.lock` (a torque on the shank, N m).
    KneeLock,
    /// [`Constraint::FootLocked`]: `ankle<leg>.lock` (a torque on the foot, N m).
    AnkleLock(Leg),
}

impl std::fmt::Display for RowId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let text = match self {
            RowId::Tangential(p) => format!("{}.tangential", p.name()),
            RowId::Normal(p) => format!("{}.normal", p.name()),
            RowId::BodyCoupling => "body.coupling".into(),
            RowId::KneeLock => "knee2.lock".into(),
            RowId::AnkleLock(leg) => format!("ankle{}.lock", leg.number()),
        };
        f.pad(&text)
    }
}

impl serde::Serialize for RowId {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl Constraint {
    /// The identifiers of the rows, in order (at most two).
    pub fn row_ids(&self) -> impl Iterator<Item = RowId> {
        let ids: [Option<RowId>; 2] = match *self {
            Constraint::BodyCoupling => [Some(RowId::BodyCoupling), None],
            Constraint::PointFixed { point, .. } => {
                [Some(RowId::Tangential(point)), Some(RowId::Normal(point))]
            }
            Constraint::PointHeight { point, .. } => [Some(RowId::Normal(point)), None],
            Constraint::KneeLock => [Some(RowId::KneeLock), None],
            Constraint::FootLocked(leg) => [Some(RowId::AnkleLock(leg)), None],
        };
        ids.into_iter().flatten()
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        match self {
            Constraint::PointFixed { .. } => 2,
            _ => 1,
        }
    }

    /// Names of the rows, in order.
    pub fn row_names(&self) -> Vec<String> {
        match self {
            Constraint::BodyCoupling => vec!["body.coupling".into()],
            Constraint::PointFixed { point, .. } => {
                let n = point.name();
                vec![format!("{n}.tangential"), format!("{n}.normal")]
            }
            Constraint::PointHeight { point, .. } => vec![format!("{}.normal", point.name())],
            Constraint::KneeLock => vec!["knee2.lock".into()],
            Constraint::FootLocked(leg) => vec![format!("ankle{}.lock", leg.number())],
        }
    }

    fn check(&self, w: &Walker) -> Result<(), ModelError> {
        let c = w.coords();
        let fail = |reason| {
            Err(ModelError::ConstraintNotApplicable {
                constraint: self.row_names().join("+"),
                reason,
            })
        };
        match *self {
            Constraint::BodyCoupling if c.theta3.is_none() => fail("the walker has no upper body"),
            Constraint::KneeLock if c.theta2s.is_none() => fail("the walker has no knees"),
            Constraint::FootLocked(leg) if c.foot(leg).is_none() => {
                fail("the walker has point feet (no ankle joint)")
            }
            Constraint::PointFixed { point, anchor } => {
                if !w.has_point(point) {
                    return Err(ModelError::PointAbsent {
                        point: point.name(),
                    });
                }
                if !(anchor[0].is_finite() && anchor[1].is_finite()) {
                    return Err(ModelError::NonFinite {
                        what: "constraint anchor",
                    });
                }
                Ok(())
            }
            Constraint::PointHeight { point, height } => {
                if !w.has_point(point) {
                    return Err(ModelError::PointAbsent {
                        point: point.name(),
                    });
                }
                if !height.is_finite() {
                    return Err(ModelError::NonFinite {
                        what: "constraint height",
                    });
                }
                Ok(())
            }
            _ => Ok(()),
        }
    }
}

/// An ordered set of constraints with named rows. Build it once per contact configuration;
/// the solves reuse it without allocation.
#[derive(Debug, Clone, PartialEq)]
pub struct ConstraintSet {
    items: Vec<Constraint>,
    names: Vec<String>,
    ids: Vec<RowId>,
    /// Which coordinate each row eliminates in the KKT solve ([`crate::reduced`]).
    plan: Plan,
}

impl ConstraintSet {
    /// Check every constraint against the walker's topology and the row capacity.
    pub fn new(walker: &Walker, items: &[Constraint]) -> Result<Self, ModelError> {
        let mut names = Vec::new();
        let mut ids = Vec::new();
        for c in items {
            c.check(walker)?;
            names.extend(c.row_names());
            ids.extend(c.row_ids());
        }
        if names.len() > MAX_ROWS {
            return Err(ModelError::TooManyConstraints {
                rows: names.len(),
                capacity: MAX_ROWS,
            });
        }
        Ok(ConstraintSet {
            items: items.to_vec(),
            names,
            ids,
            plan: Plan::new(walker.coords(), items),
        })
    }
    /// The constraints.
    pub fn constraints(&self) -> &[Constraint] {
        &self.items
    }
    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.names.len()
    }
    /// Row names in order.
    pub fn row_names(&self) -> &[String] {
        &self.names
    }
    /// Index of a named row.
    pub fn row(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }
    /// Row identifiers in order (the same rows as [`ConstraintSet::row_names`]).
    pub fn row_ids(&self) -> &[RowId] {
        &self.ids
    }
    /// Index of a row by its identifier (no allocation, unlike [`ConstraintSet::row`]).
    pub fn row_of(&self, id: RowId) -> Option<usize> {
        self.ids.iter().position(|&r| r == id)
    }
}

/// Baumgarte stabilization of the acceleration-level constraint (eq. 10 becomes
/// `Phi q'' + gamma + 2 alpha Phi qdot + beta^2 xi = 0`). Zero (the default) is eq. (10)
/// exactly; it changes nothing on the constraint manifold.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Stabilization {
    /// Velocity gain `alpha`, 1/s.
    pub alpha: f64,
    /// Position gain `beta`, 1/s.
    pub beta: f64,
}

/// Reusable scratch for the solves (fixed capacity, no heap): create one per thread.
#[derive(Debug, Clone)]
pub struct Workspace {
    n: usize,
    m: usize,
    /// Cholesky factor L of M_q (lower triangle, reciprocal diagonal: [`cholesky`]), after a solve.
    l: [[f64; MAX_DOF]; MAX_DOF],
    phi: [[f64; MAX_DOF]; MAX_ROWS],
    gamma: [f64; MAX_ROWS],
    xi: [f64; MAX_ROWS],
    /// Y = L^-1 Phi^T, stored by rows of Phi.
    y: [[f64; MAX_DOF]; MAX_ROWS],
    s: [[f64; MAX_ROWS]; MAX_ROWS],
    f: [f64; MAX_DOF],
    defect: [f64; MAX_ROWS],
    lambda: [f64; MAX_ROWS],
    out: [f64; MAX_DOF],
    mbuf: [f64; MAX_DOF * MAX_DOF],
    /// The factors of the last KKT solve, in the coordinates its constraints leave free.
    red: Reduced,
    /// The pose (sines and cosines) of the last KKT solve, for its tangents.
    pub(crate) pose: Pose,
}

impl Default for Workspace {
    fn default() -> Self {
        Workspace {
            n: 0,
            m: 0,
            l: [[0.0; MAX_DOF]; MAX_DOF],
            phi: [[0.0; MAX_DOF]; MAX_ROWS],
            gamma: [0.0; MAX_ROWS],
            xi: [0.0; MAX_ROWS],
            y: [[0.0; MAX_DOF]; MAX_ROWS],
            s: [[0.0; MAX_ROWS]; MAX_ROWS],
            f: [0.0; MAX_DOF],
            defect: [0.0; MAX_ROWS],
            lambda: [0.0; MAX_ROWS],
            out: [0.0; MAX_DOF],
            mbuf: [0.0; MAX_DOF * MAX_DOF],
            red: Reduced::default(),
            pose: Pose::new(&[]),
        }
    }
}

impl Workspace {
    /// A fresh workspace.
    pub fn new() -> Self {
        Self::default()
    }
    /// The sines and cosines of the last [`Walker::kkt_solve_into`]'s configuration, if that
    /// was `q` (compared entry by entry): the points of the same configuration can reuse
    /// them ([`Walker::position_at`]). `None` for any other `q`, or before the first solve.
    pub fn pose_at(&self, q: &[f64]) -> Option<&Pose> {
        (self.n > 0 && q.len() == self.n && self.pose.q[..self.n] == *q).then_some(&self.pose)
    }

    /// The accelerations (KKT solve) or post-impact velocities (impact solve) of the last solve.
    pub fn solution(&self) -> &[f64] {
        &self.out[..self.n]
    }
    /// The multipliers of the last solve, one per row of the set (forces or impulses).
    pub fn multipliers(&self) -> &[f64] {
        &self.lambda[..self.m]
    }
    /// `xi(q)` of the last evaluation.
    pub fn xi(&self) -> &[f64] {
        &self.xi[..self.m]
    }
    /// Row `r` of `Phi` of the last evaluation.
    pub fn phi_row(&self, r: usize) -> &[f64] {
        let r = r.min(MAX_ROWS - 1);
        &self.phi[r][..self.n]
    }
    /// `gamma = (dPhi/dt) qdot` of the last evaluation.
    pub fn gamma(&self) -> &[f64] {
        &self.gamma[..self.m]
    }
}

/// Accelerations and named multipliers of one KKT solve (the convenient, allocating form).
#[derive(Debug, Clone, PartialEq)]
pub struct KktSolution {
    /// `q''`.
    pub qdd: Vec<f64>,
    /// `(row name, force or torque)`.
    pub multipliers: Vec<(String, f64)>,
}

/// Post-impact velocities and named impulses of one impact solve.
#[derive(Debug, Clone, PartialEq)]
pub struct ImpactSolution {
    /// `qdot^+`.
    pub qd_plus: Vec<f64>,
    /// `(row name, impulse)`, N s (or N m s).
    pub impulses: Vec<(String, f64)>,
}

/// Largest constraint residuals `(max |xi|, max |Phi qdot|)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Residual {
    /// Position level, m or rad.
    pub position: f64,
    /// Velocity level, m/s or rad/s.
    pub velocity: f64,
}

impl Walker {
    /// Evaluate `xi`, `Phi` and `gamma` of every row of `set` at `(q, qd)` into `ws`
    /// (eq. 5, `Phi = d xi / dq`, eq. 10).
    pub fn eval_constraints(
        &self,
        set: &ConstraintSet,
        q: &[f64],
        qd: &[f64],
        ws: &mut Workspace,
    ) -> Result<(), ModelError> {
        self.check_len("q", q)?;
        self.check_len("qdot", qd)?;
        self.constraints_pose(set, &Pose::new(q), qd, ws)
    }

    #[inline(always)]
    fn constraints_pose(
        &self,
        set: &ConstraintSet,
        pose: &Pose,
        qd: &[f64],
        ws: &mut Workspace,
    ) -> Result<(), ModelError> {
        let q = &pose.q;
        let n = self.dof();
        let c = *self.coords();
        ws.n = n;
        ws.m = set.rows();
        let mut r = 0;
        for con in set.constraints() {
            match *con {
                Constraint::BodyCoupling => {
                    let i3 = c.theta3.unwrap_or(0);
                    ws.phi[r] = [0.0; MAX_DOF];
                    ws.phi[r][i3] = 1.0;
                    ws.phi[r][c.theta1] = -0.5;
                    ws.phi[r][c.theta2] = -0.5;
                    ws.xi[r] = q[i3] - 0.5 * (q[c.theta1] + q[c.theta2]);
                    ws.gamma[r] = 0.0;
                    r += 1;
                }
                Constraint::KneeLock => {
                    let i2s = c.theta2s.unwrap_or(0);
                    ws.phi[r] = [0.0; MAX_DOF];
                    ws.phi[r][i2s] = 1.0;
                    ws.phi[r][c.theta2] = -1.0;
                    ws.xi[r] = q[i2s] - q[c.theta2] - self.params().knee.lock_angle;
                    ws.gamma[r] = 0.0;
                    r += 1;
                }
                Constraint::FootLocked(leg) => {
                    let f = c.foot(leg).unwrap_or(0);
                    let s = c.shank(leg);
                    ws.phi[r] = [0.0; MAX_DOF];
                    ws.phi[r][f] = 1.0;
                    ws.phi[r][s] -= 1.0;
                    ws.xi[r] = q[f] - q[s] - self.shank_offset(leg);
                    ws.gamma[r] = 0.0;
                    r += 1;
                }
                Constraint::PointFixed { point, anchor } => {
                    let (p, jac, conv) = point_kinematics(self, point, pose, qd)?;
                    for k in 0..2 {
                        ws.phi[r + k] = [0.0; MAX_DOF];
                        for &(i, col) in jac.columns() {
                            ws.phi[r + k][i] += col[k];
                        }
                        ws.xi[r + k] = p[k] - anchor[k];
                        ws.gamma[r + k] = conv[k];
                    }
                    r += 2;
                }
                Constraint::PointHeight { point, height } => {
                    let (p, jac, conv) = point_kinematics(self, point, pose, qd)?;
                    ws.phi[r] = [0.0; MAX_DOF];
                    for &(i, col) in jac.columns() {
                        ws.phi[r][i] += col[1];
                    }
                    ws.xi[r] = p[1] - height;
                    ws.gamma[r] = conv[1];
                    r += 1;
                }
            }
        }
        Ok(())
    }

    /// Factor `M_q(q) = L L^T` into the workspace.
    fn factor_mass(&self, pose: &Pose, ws: &mut Workspace) -> Result<(), ModelError> {
        let n = self.dof();
        self.mass_matrix_pose(pose, &mut ws.mbuf[..n * n])?;
        self.factor_mass_buffer(ws)
    }

    /// Factor the mass matrix already assembled in `ws.mbuf`.
    fn factor_mass_buffer(&self, ws: &mut Workspace) -> Result<(), ModelError> {
        ws.red.active = false;
        let n = self.dof();
        for i in 0..n {
            for j in 0..n {
                ws.l[i][j] = ws.mbuf[i * n + j];
            }
        }
        cholesky(&mut ws.l, n)
            .map_err(|(pivot, value)| ModelError::SingularMassMatrix { pivot, value })
    }

    /// `Y = L^-1 Phi^T` and `S = Y^T Y`, then the Cholesky factor of `S` (in place).
    fn factor_schur(&self, set: &ConstraintSet, ws: &mut Workspace) -> Result<(), ModelError> {
        schur(ws.n, set, ws)
    }

    /// The KKT solve of eq. (11) in place: accelerations into [`Workspace::solution`] and the
    /// constraint forces (named by the rows of `set`) into [`Workspace::multipliers`].
    pub fn kkt_solve_into(
        &self,
        q: &[f64],
        qd: &[f64],
        torques: &JointTorques,
        set: &ConstraintSet,
        stab: Stabilization,
        ws: &mut Workspace,
    ) -> Result<(), ModelError> {
        self.check_len("q", q)?;
        self.check_len("qdot", qd)?;
        if set.plan.n as usize != self.dof() {
            return Err(ModelError::DimensionMismatch {
                what: "coordinates of the walker the constraint set was built for",
                expected: self.dof(),
                got: set.plan.n as usize,
            });
        }
        #[cfg(target_arch = "x86_64")]
        if crate::simd::avx2() {
            // SAFETY: the CPU has AVX2, the only feature `kkt_body_avx2` enables.
            return unsafe { self.kkt_body_avx2(q, qd, torques, set, stab, ws) };
        }
        self.kkt_body(q, qd, torques, set, stab, ws)
    }

    /// The body of [`Walker::kkt_solve_into`] once its arguments are checked, inlined into
    /// both copies of [`crate::simd`].
    #[inline(always)]
    pub(crate) fn kkt_body(
        &self,
        q: &[f64],
        qd: &[f64],
        torques: &JointTorques,
        set: &ConstraintSet,
        stab: Stabilization,
        ws: &mut Workspace,
    ) -> Result<(), ModelError> {
        let pose = Pose::new(q);
        ws.pose = pose;
        self.constraints_pose(set, &pose, qd, ws)?;
        self.kkt_reduced(&pose, qd, torques, set, stab, ws)
    }

    /// The body of [`Walker::kkt_solve_into`] in the coordinates the constraints leave free
    /// ([`crate::reduced`]), after the constraint rows are in `ws`.
    #[inline(always)]
    fn kkt_reduced(
        &self,
        pose: &Pose,
        qd: &[f64],
        torques: &JointTorques,
        set: &ConstraintSet,
        stab: Stabilization,
        ws: &mut Workspace,
    ) -> Result<(), ModelError> {
        let n = self.dof().min(MAX_DOF).min(qd.len());
        let qd = &qd[..n];
        self.assemble_lower(n, pose, qd, torques, &mut ws.red.mass, &mut ws.f);
        let m = ws.m.min(MAX_ROWS);
        let mut b = [0.0; MAX_ROWS];
        for r in 0..m {
            // Phi qdot only with a velocity gain (the simulator's is zero).
            let mut phiqd = 0.0;
            if stab.alpha != 0.0 {
                let phi = &ws.phi[r];
                for k in 0..n {
                    phiqd += phi[k] * qd[k];
                }
            }
            b[r] = -ws.gamma[r] - 2.0 * stab.alpha * phiqd - stab.beta * stab.beta * ws.xi[r];
        }
        ws.red.factor(&set.plan, &ws.phi).map_err(|e| match e {
            FactorError::Mass { coord, value } => ModelError::SingularMassMatrix {
                pivot: coord,
                value,
            },
            FactorError::Rows { row, value } => ModelError::SingularConstraints {
                row: set.row_names().get(row).cloned().unwrap_or_default(),
                value,
            },
        })?;
        let (mut x, mut y) = ([ws.f], [b]);
        ws.red.solve(&ws.phi, &mut x, &mut y, true, true);
        ws.out = x[0];
        ws.lambda = y[0];
        finite_check(&ws.out[..n], "accelerations")?;
        finite_check(&ws.lambda[..m], "constraint forces")
    }

    /// The KKT solve of eq. (11), allocating its result.
    pub fn kkt_solve(
        &self,
        q: &[f64],
        qd: &[f64],
        torques: &JointTorques,
        set: &ConstraintSet,
    ) -> Result<KktSolution, ModelError> {
        let mut ws = Workspace::new();
        self.kkt_solve_into(q, qd, torques, set, Stabilization::default(), &mut ws)?;
        Ok(KktSolution {
            qdd: ws.solution().to_vec(),
            multipliers: named(set, ws.multipliers()),
        })
    }

    /// The impact solve of eq. (15) in place: the fully inelastic impact onto the constraints
    /// of `set` (`Phi qdot^+ = 0`, eq. 14). Post-impact velocities go into
    /// [`Workspace::solution`], impulses (eq. 13, named by the rows) into
    /// [`Workspace::multipliers`]. The same solve is the M-orthogonal projection of a velocity
    /// onto `Phi qdot = 0`.
    pub fn impact_solve_into(
        &self,
        q: &[f64],
        qd_minus: &[f64],
        set: &ConstraintSet,
        ws: &mut Workspace,
    ) -> Result<(), ModelError> {
        self.check_len("q", q)?;
        self.check_len("qdot", qd_minus)?;
        let pose = Pose::new(q);
        self.constraints_pose(set, &pose, qd_minus, ws)?;
        self.factor_mass(&pose, ws)?;
        self.factor_schur(set, ws)?;
        let (n, m) = (ws.n, ws.m);
        // S I = -Phi qdot^-
        for r in 0..m {
            let mut v = 0.0;
            for k in 0..n {
                v += ws.phi[r][k] * qd_minus[k];
            }
            ws.lambda[r] = -v;
        }
        chol_solve(&ws.s, m, &mut ws.lambda);
        // qdot^+ = qdot^- + L^-T Y I
        for k in 0..n {
            let mut v = 0.0;
            for r in 0..m {
                v += ws.y[r][k] * ws.lambda[r];
            }
            ws.out[k] = v;
        }
        backward(&ws.l, n, &mut ws.out);
        for k in 0..n {
            ws.out[k] += qd_minus[k];
        }
        // One step of iterative refinement of Phi qdot^+ = 0.
        for r in 0..m {
            let mut v = 0.0;
            for k in 0..n {
                v += ws.phi[r][k] * ws.out[k];
            }
            ws.defect[r] = -v;
        }
        refine(ws);
        finite_check(&ws.out[..n], "post-impact velocities")?;
        finite_check(&ws.lambda[..m], "impulses")
    }

    /// The impact solve of eq. (15), allocating its result.
    pub fn impact_solve(
        &self,
        q: &[f64],
        qd_minus: &[f64],
        set: &ConstraintSet,
    ) -> Result<ImpactSolution, ModelError> {
        let mut ws = Workspace::new();
        self.impact_solve_into(q, qd_minus, set, &mut ws)?;
        Ok(ImpactSolution {
            qd_plus: ws.solution().to_vec(),
            impulses: named(set, ws.multipliers()),
        })
    }

    /// Project `q` onto `xi(q) = 0` by Newton steps in the kinetic-energy metric,
    /// `q <- q - M^-1 Phi^T S^-1 xi`, until `max |xi| <= tol`. Returns the iterations used.
    pub fn project_positions(
        &self,
        set: &ConstraintSet,
        q: &mut [f64],
        tol: f64,
        max_iter: usize,
        ws: &mut Workspace,
    ) -> Result<usize, ModelError> {
        self.check_len("q", q)?;
        let n = self.dof();
        let zero = [0.0; MAX_DOF];
        for it in 0..=max_iter {
            self.eval_constraints(set, q, &zero[..n], ws)?;
            let m = ws.m;
            let res = ws.xi[..m].iter().fold(0.0f64, |a, v| a.max(v.abs()));
            if !res.is_finite() {
                return Err(ModelError::NonFinite { what: "q" });
            }
            if res <= tol {
                return Ok(it);
            }
            if it == max_iter {
                return Err(ModelError::ProjectionFailed {
                    residual: res,
                    iterations: it,
                });
            }
            self.factor_mass(&Pose::new(q), ws)?;
            self.factor_schur(set, ws)?;
            ws.lambda = ws.xi;
            chol_solve(&ws.s, m, &mut ws.lambda);
            for k in 0..n {
                let mut v = 0.0;
                for r in 0..m {
                    v += ws.y[r][k] * ws.lambda[r];
                }
                ws.out[k] = v;
            }
            backward(&ws.l, n, &mut ws.out);
            for k in 0..n {
                q[k] -= ws.out[k];
            }
        }
        Ok(max_iter)
    }

    /// Project `qd` onto `Phi qdot = 0` (M-orthogonally: the inelastic impact of eq. 15).
    pub fn project_velocities(
        &self,
        set: &ConstraintSet,
        q: &[f64],
        qd: &mut [f64],
        ws: &mut Workspace,
    ) -> Result<(), ModelError> {
        self.impact_solve_into(q, qd, set, ws)?;
        let n = self.dof();
        qd.copy_from_slice(&ws.out[..n]);
        Ok(())
    }

    /// Largest residuals of `set` at `(q, qd)`.
    pub fn constraint_residual(
        &self,
        set: &ConstraintSet,
        q: &[f64],
        qd: &[f64],
        ws: &mut Workspace,
    ) -> Result<Residual, ModelError> {
        self.eval_constraints(set, q, qd, ws)?;
        let (n, m) = (ws.n, ws.m);
        let mut res = Residual {
            position: 0.0,
            velocity: 0.0,
        };
        for r in 0..m {
            res.position = res.position.max(ws.xi[r].abs());
            let v: f64 = (0..n).map(|k| ws.phi[r][k] * qd[k]).sum();
            res.velocity = res.velocity.max(v.abs());
        }
        Ok(res)
    }
}

impl Workspace {
    /// Solve `M_q x - Phi^T y = a`, `Phi x = b` in place (`a` becomes `x`, `b` becomes `y`),
    /// for up to [`MAX_CHUNK`] right-hand sides side by side (their substitutions are
    /// independent chains), with the factors that the last [`Walker::kkt_solve_into`] left
    /// here (`M_q = L L^T`, `Y = L^-1 Phi^T`, the Cholesky factor of `S = Y^T Y`), by the Schur
    /// complement as eq. (11) itself: the tangent solves of [`Walker::kkt_tangents_into`]
    /// ([`crate::derivatives`]), which share the matrix of the solve they differentiate.
    ///
    /// Without the solve's step of refinement: the sensitivities need about 8 digits, and
    /// the refinement changed none of the step Jacobians of `tests/walker_map_variational.rs`
    /// in its first three digits of their disagreement with differences (gait3, gait4, gait5,
    /// prototype, compass gait), while it cost a sixth of a variational step.
    ///
    /// With `multipliers` false, `y` may be left incomplete (the elimination skips the
    /// recovery of its eliminated rows); `x` is the same.
    ///
    /// Two copies, as the KKT solve ([`crate::simd`]), but not inlined into the tangents'
    /// copy: with the reduced solve's variants for 1, 4 and 8 columns inside it, that copy
    /// ran the variational step 10% slower.
    pub(crate) fn solve_factored(
        &self,
        a: &mut [[f64; MAX_DOF]],
        b: &mut [[f64; MAX_ROWS]],
        multipliers: bool,
    ) {
        #[cfg(target_arch = "x86_64")]
        if crate::simd::avx2() {
            // SAFETY: the CPU has AVX2, the only feature `solve_factored_avx2` enables.
            return unsafe { self.solve_factored_avx2(a, b, multipliers) };
        }
        self.solve_factored_body(a, b, multipliers)
    }

    /// The body of [`Workspace::solve_factored`].
    #[inline(always)]
    pub(crate) fn solve_factored_body(
        &self,
        a: &mut [[f64; MAX_DOF]],
        b: &mut [[f64; MAX_ROWS]],
        multipliers: bool,
    ) {
        if self.red.active {
            self.red.solve(&self.phi, a, b, false, multipliers);
            return;
        }
        // A constant dimension for each topology's, as the KKT solve: the loops unroll.
        match self.n {
            4 => self.solve_factored_n::<4>(a, b),
            5 => self.solve_factored_n::<5>(a, b),
            6 => self.solve_factored_n::<6>(a, b),
            7 => self.solve_factored_n::<7>(a, b),
            8 => self.solve_factored_n::<8>(a, b),
            _ => self.solve_factored_n::<MAX_DOF>(a, b),
        }
    }

    /// [`Workspace::solve_factored`] for `n = min(N, self.n)` coordinates.
    #[inline(always)]
    fn solve_factored_n<const N: usize>(
        &self,
        a: &mut [[f64; MAX_DOF]],
        b: &mut [[f64; MAX_ROWS]],
    ) {
        let (n, m) = (self.n.min(N).min(MAX_DOF), self.m.min(MAX_ROWS));
        let k = a.len().min(b.len()).min(MAX_CHUNK);
        let (a, b) = (&mut a[..k], &mut b[..k]);
        let l = &self.l;
        // w = L^-1 a in place, the right-hand sides side by side (independent chains).
        forward_many(l, n, a);
        // S y = b - Y^T w
        for (ac, bc) in a.iter().zip(b.iter_mut()) {
            for r in 0..m {
                let yr = &self.y[r];
                let mut v = bc[r];
                for kk in 0..n {
                    v -= yr[kk] * ac[kk];
                }
                bc[r] = v;
            }
        }
        chol_solve_many(&self.s, m, b);
        // x = L^-T (w + Y y)
        for (ac, bc) in a.iter_mut().zip(b.iter()) {
            for r in 0..m {
                let yr = &self.y[r];
                for kk in 0..n {
                    ac[kk] += yr[kk] * bc[r];
                }
            }
        }
        backward_many(l, n, a);
    }
}

/// Most right-hand sides of one [`Workspace::solve_factored`].
pub(crate) const MAX_CHUNK: usize = 8;

/// Iterative refinement: with the constraint-row defect `d` in `ws.defect[..m]`, solve
/// `S dl = d`, then `lambda += dl` and `out += M^-1 Phi^T dl = L^-T Y dl`.
fn refine(ws: &mut Workspace) {
    refine_kernel(ws.n, ws.m, ws);
}

/// [`refine`] for the dimension `n` and `m` rows (inlined with a constant `n`).
#[inline(always)]
fn refine_kernel(n: usize, m: usize, ws: &mut Workspace) {
    let (n, m) = (n.min(MAX_DOF), m.min(MAX_ROWS));
    let mut dl = [0.0; MAX_ROWS];
    dl[..m].copy_from_slice(&ws.defect[..m]);
    chol_solve(&ws.s, m, &mut dl);
    let mut dv = [0.0; MAX_DOF];
    for (k, v) in dv.iter_mut().enumerate().take(n) {
        for r in 0..m {
            *v += ws.y[r][k] * dl[r];
        }
    }
    backward(&ws.l, n, &mut dv);
    for k in 0..n {
        ws.out[k] += dv[k];
    }
    for r in 0..m {
        ws.lambda[r] += dl[r];
    }
}

/// `Y = L^-1 Phi^T` (by rows of `Phi`) and `S = Y^T Y` (lower triangle, the only one read),
/// then the Cholesky factor of `S` in place, for the dimension `n` (inlined with a constant
/// `n` by the KKT solve). Fails on dependent rows, named by `set`.
#[inline(always)]
fn schur(n: usize, set: &ConstraintSet, ws: &mut Workspace) -> Result<(), ModelError> {
    ws.red.active = false;
    schur_rows(n, ws.m, &ws.l, &ws.phi, &mut ws.y, &mut ws.s).map_err(|(pivot, value)| {
        ModelError::SingularConstraints {
            row: set.row_names().get(pivot).cloned().unwrap_or_default(),
            value,
        }
    })
}

fn named(set: &ConstraintSet, values: &[f64]) -> Vec<(String, f64)> {
    set.row_names()
        .iter()
        .cloned()
        .zip(values.iter().copied())
        .collect()
}

fn finite_check(v: &[f64], what: &'static str) -> Result<(), ModelError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(ModelError::NonFinite { what })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn row_ids_display_as_the_row_names() {
        let all = [
            Constraint::BodyCoupling,
            Constraint::PointFixed {
                point: Point::Heel(Leg::One),
                anchor: [0.0; 2],
            },
            Constraint::PointHeight {
                point: Point::Toe(Leg::Two),
                height: 0.0,
            },
            Constraint::PointFixed {
                point: Point::Foot(Leg::Two),
                anchor: [0.0; 2],
            },
            Constraint::KneeLock,
            Constraint::FootLocked(Leg::One),
            Constraint::FootLocked(Leg::Two),
        ];
        for c in all {
            let ids: Vec<String> = c.row_ids().map(|r| r.to_string()).collect();
            assert_eq!(ids, c.row_names(), "{c:?}");
        }
        assert_eq!(format!("{:<14}|", RowId::KneeLock), "knee2.lock    |");
    }
}
