//! The walker as a planar chain of point masses: coordinates, named points, exact kinematics,
//! the mass matrix (eq. 8), generalized forces (eq. 9) and energies.
//!
//! # Kinematics from the planar-chain structure
//! Every named point is the hip plus a sum of rotated constant vectors (MODEL.md 3):
//!
//! `p(q) = (x_h, y_h) + sum_k R(q_{i_k}) c_k`,
//!
//! with `R(theta)` the rotation by `theta` and `c_k` a constant vector: a leg segment of length
//! `a` is `c = (0, -a)` (so `R(theta) c = a (sin theta, -cos theta)`, the segment measured from
//! the downward vertical), a point at signed distance `d` along a foot is `c = (d, 0)` (foot
//! angle from the ground), the body's CoM is `c = (0, c_b)` (measured from the upward vertical).
//! Hence, exactly and with no finite differences,
//!
//! - `T_p = dp/dq`: columns `(1, 0)` for `x_h`, `(0, 1)` for `y_h` and `J R(q_i) c_k` for each
//!   term, where `J (x, y) = (-y, x)` is the rotation by +90 degrees;
//! - the convective acceleration `(dT_p/dt) qdot = -sum_k R(q_{i_k}) c_k qdot_{i_k}^2`,
//!
//! since `d/dtheta R(theta) c = J R(theta) c` and `d^2/dtheta^2 R(theta) c = -R(theta) c`.
//! The paper's eq. (3) `T = dx/dq` stacks the `T_p` of the point masses; eq. (8)
//! `M_q = T^T M T = sum_p m_p T_p^T T_p`; eq. (9)
//! `F_q = T^T F - T^T M (dT/dq qdot) qdot`.
//!
//! # Foot inertia and a bent stance leg (MODEL.md 6b, variants 2 and 4)
//! A foot with its own rotational inertia `I_f` about its CoM ([`crate::Foot::inertia`]) spins
//! at its absolute angle's rate `dtheta_f`, so it adds `I_f e_f e_f^T` to `M_q` (`e_f` the unit
//! vector of the foot angle), `I_f dtheta_f^2 / 2` to the kinetic energy and `I_f dtheta_f` to
//! the angular momentum; it has no convective or gravity term (a constant inertia about its
//! own CoM in the plane). With a knee-lock angle `kappa_lock` ([`crate::Knee::lock_angle`])
//! the rigid stance leg is bent at it: leg 1's shank is at `theta1 + kappa_lock`, i.e. its
//! constant vectors are `R(kappa_lock) (0, -a)`, and every use of the shank's angle (ankle
//! deflection, foot lock) adds the offset [`Walker::shank_offset`].

use crate::assembly::{Assembly, MassTerms};
use crate::error::ModelError;
use crate::params::{BodyKind, FeetKind, WalkerParams};

/// Largest number of generalized coordinates of any topology (the seven-link walker's 8).
pub const MAX_DOF: usize = 8;

/// The two legs. Leg 1 is the stance (support / trailing) leg, leg 2 the swing (leading) leg;
/// the labels swap at foot-strike (MODEL.md 3 and 6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Leg {
    /// The stance leg, rigid (its knee always locked).
    One,
    /// The swing leg, with the knee (if the topology has knees).
    Two,
}

impl Leg {
    /// 0 for leg 1, 1 for leg 2.
    pub fn index(self) -> usize {
        match self {
            Leg::One => 0,
            Leg::Two => 1,
        }
    }
    /// The other leg.
    pub fn other(self) -> Leg {
        match self {
            Leg::One => Leg::Two,
            Leg::Two => Leg::One,
        }
    }
    /// `1` or `2`, as in the point names.
    pub fn number(self) -> u8 {
        match self {
            Leg::One => 1,
            Leg::Two => 2,
        }
    }
}

/// A named point of the walker.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Point {
    /// The hip joint (and hip point mass).
    Hip,
    /// The upper body's point mass.
    Body,
    /// A thigh's point mass.
    Thigh(Leg),
    /// A knee joint.
    Knee(Leg),
    /// A shank's point mass.
    Shank(Leg),
    /// An ankle joint (on the sole line for flat feet).
    Ankle(Leg),
    /// A foot's point mass; for point feet, the foot itself (at the ankle).
    Foot(Leg),
    /// A heel (flat feet only).
    Heel(Leg),
    /// A toe (flat feet only).
    Toe(Leg),
}

impl Point {
    /// Every point, in a fixed order.
    pub const ALL: [Point; 16] = [
        Point::Hip,
        Point::Body,
        Point::Thigh(Leg::One),
        Point::Knee(Leg::One),
        Point::Shank(Leg::One),
        Point::Ankle(Leg::One),
        Point::Foot(Leg::One),
        Point::Heel(Leg::One),
        Point::Toe(Leg::One),
        Point::Thigh(Leg::Two),
        Point::Knee(Leg::Two),
        Point::Shank(Leg::Two),
        Point::Ankle(Leg::Two),
        Point::Foot(Leg::Two),
        Point::Heel(Leg::Two),
        Point::Toe(Leg::Two),
    ];

    fn slot(self) -> usize {
        let leg = |l: Leg| 7 * l.index();
        match self {
            Point::Hip => 0,
            Point::Body => 1,
            Point::Thigh(l) => 2 + leg(l),
            Point::Knee(l) => 3 + leg(l),
            Point::Shank(l) => 4 + leg(l),
            Point::Ankle(l) => 5 + leg(l),
            Point::Foot(l) => 6 + leg(l),
            Point::Heel(l) => 7 + leg(l),
            Point::Toe(l) => 8 + leg(l),
        }
    }

    /// The point's name: `hip`, `body`, `thigh1`, `knee2`, `heel1`, `toe2`, ...
    pub fn name(self) -> String {
        match self {
            Point::Hip => "hip".into(),
            Point::Body => "body".into(),
            Point::Thigh(l) => format!("thigh{}", l.number()),
            Point::Knee(l) => format!("knee{}", l.number()),
            Point::Shank(l) => format!("shank{}", l.number()),
            Point::Ankle(l) => format!("ankle{}", l.number()),
            Point::Foot(l) => format!("foot{}", l.number()),
            Point::Heel(l) => format!("heel{}", l.number()),
            Point::Toe(l) => format!("toe{}", l.number()),
        }
    }
}

/// Where each generalized coordinate sits in `q` for a topology. Paper eq. (2):
/// `q = (x_h, y_h, theta1, theta2, theta3, theta2s, theta1f, theta2f)`; absent bodies and
/// joints drop their coordinate, keeping the order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Coordinates {
    /// Hip x (along the ground), m. Always index 0.
    pub x_h: usize,
    /// Hip y (normal to the ground), m. Always index 1.
    pub y_h: usize,
    /// Stance leg angle from the downward vertical, rad.
    pub theta1: usize,
    /// Swing thigh angle from the downward vertical, rad.
    pub theta2: usize,
    /// Upper body angle from the upward vertical, rad (with an upper body).
    pub theta3: Option<usize>,
    /// Swing shank angle from the downward vertical, rad (with knees).
    pub theta2s: Option<usize>,
    /// Stance foot angle from the ground, rad (flat feet).
    pub theta1f: Option<usize>,
    /// Swing foot angle from the ground, rad (flat feet).
    pub theta2f: Option<usize>,
    /// Number of coordinates.
    pub n: usize,
}

impl Coordinates {
    /// The coordinate layout of a topology.
    pub fn new(params: &WalkerParams) -> Self {
        let t = params.topology;
        let mut n = 4;
        let mut next = |present: bool| {
            if present {
                n += 1;
                Some(n - 1)
            } else {
                None
            }
        };
        let theta3 = next(t.upper_body == BodyKind::Bisecting);
        let theta2s = next(t.knees);
        let flat = t.feet == FeetKind::Flat;
        let theta1f = next(flat);
        let theta2f = next(flat);
        Coordinates {
            x_h: 0,
            y_h: 1,
            theta1: 2,
            theta2: 3,
            theta3,
            theta2s,
            theta1f,
            theta2f,
            n,
        }
    }

    /// The coordinate names in order (`x_h`, `y_h`, `theta1`, ...).
    pub fn names(&self) -> Vec<&'static str> {
        let mut v = vec!["x_h", "y_h", "theta1", "theta2"];
        for (name, idx) in [
            ("theta3", self.theta3),
            ("theta2s", self.theta2s),
            ("theta1f", self.theta1f),
            ("theta2f", self.theta2f),
        ] {
            if idx.is_some() {
                v.push(name);
            }
        }
        v
    }

    /// Index of the angle of `leg`'s shank: `theta1` for leg 1 (rigid), `theta2s` for leg 2
    /// (or `theta2` without knees).
    pub fn shank(&self, leg: Leg) -> usize {
        match leg {
            Leg::One => self.theta1,
            Leg::Two => self.theta2s.unwrap_or(self.theta2),
        }
    }

    /// Index of the angle of `leg`'s thigh.
    pub fn thigh(&self, leg: Leg) -> usize {
        match leg {
            Leg::One => self.theta1,
            Leg::Two => self.theta2,
        }
    }

    /// Index of the angle of `leg`'s foot (flat feet only).
    pub fn foot(&self, leg: Leg) -> Option<usize> {
        match leg {
            Leg::One => self.theta1f,
            Leg::Two => self.theta2f,
        }
    }
}

/// One term `R(q_idx) c` of a point's chain.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Term {
    idx: usize,
    c: [f64; 2],
}

/// A point as the hip plus up to three rotated constant vectors.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Chain {
    terms: [Term; 3],
    len: usize,
}

impl Chain {
    fn new(list: &[(usize, [f64; 2])]) -> Chain {
        let mut terms = [Term {
            idx: 0,
            c: [0.0, 0.0],
        }; 3];
        for (t, &(idx, c)) in terms.iter_mut().zip(list) {
            *t = Term { idx, c };
        }
        Chain {
            terms,
            len: list.len().min(3),
        }
    }
    fn terms(&self) -> &[Term] {
        &self.terms[..self.len]
    }
}

/// A configuration with the sines and cosines of its angles computed once, shared by every
/// point of one evaluation (the hot path of the KKT solve; the guards of a phase, which ask
/// for several points at one `q`, through [`Walker::position_at`]).
#[derive(Debug, Clone, Copy)]
pub struct Pose {
    pub(crate) q: [f64; MAX_DOF],
    sin: [f64; MAX_DOF],
    cos: [f64; MAX_DOF],
}

impl Pose {
    /// The pose of `q`, which should have the walker's length (entries past [`MAX_DOF`] are
    /// ignored, missing ones count as 0).
    pub fn new(q: &[f64]) -> Pose {
        let mut p = Pose {
            q: [0.0; MAX_DOF],
            sin: [0.0; MAX_DOF],
            cos: [1.0; MAX_DOF],
        };
        for (i, &v) in q.iter().enumerate().take(MAX_DOF) {
            p.q[i] = v;
            if i >= 2 {
                let (s, c) = v.sin_cos();
                p.sin[i] = s;
                p.cos[i] = c;
            }
        }
        p
    }

    /// `R(q_i) c`.
    #[inline]
    fn rot(&self, i: usize, c: [f64; 2]) -> [f64; 2] {
        let (s, co) = (self.sin[i], self.cos[i]);
        [co * c[0] - s * c[1], s * c[0] + co * c[1]]
    }
}

/// The Jacobian `T_p = dp/dq` of one point in sparse form: at most five nonzero columns
/// (`x_h`, `y_h` and one per chain term; repeated coordinate indices are listed separately and
/// must be summed).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointJacobian {
    cols: [(usize, [f64; 2]); 5],
    len: usize,
}

impl PointJacobian {
    /// The nonzero columns `(coordinate index, dp/dq_i)`; an index may appear twice.
    pub fn columns(&self) -> &[(usize, [f64; 2])] {
        &self.cols[..self.len]
    }
    /// Write the dense 2 x n Jacobian, row-major (`out[0..n]` is d p_x / dq).
    pub fn to_dense(&self, n: usize, out: &mut [f64]) {
        out.iter_mut().for_each(|v| *v = 0.0);
        for &(i, c) in self.columns() {
            if i < n && n + i < out.len() {
                out[i] += c[0];
                out[n + i] += c[1];
            }
        }
    }
}

/// A point mass of the walker: where it is and how heavy (kg).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointMass {
    /// The point carrying the mass.
    pub point: Point,
    /// Its mass, kg.
    pub mass: f64,
}

/// Joint torques applied to the walker (values chosen by the caller: schedules and spring laws
/// live in `contact-phases`). Sign conventions of MODEL.md 4.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointTorques {
    /// Hip torque on leg 2's thigh, reaction on leg 1, N m; positive swings leg 2 forward.
    /// Power `tau_h (dtheta2 - dtheta1)`.
    pub hip: f64,
    /// Ankle torque on each foot (index 0: leg 1), reaction on its shank, N m.
    /// Power `tau_a d(delta)/dt`, `delta = theta_f - theta_s`.
    pub ankle: [f64; 2],
    /// Extra knee torque on leg 2's shank, reaction on its thigh, N m (added to the knee
    /// spring and damper of the parameters).
    pub knee: f64,
    /// An external force on one point, ground frame, N (a compliant ground contact: the heel
    /// pad of MODEL.md 6b variant 5); its generalized force is `T_p^T F`. `None` by default.
    pub point_force: Option<(Point, [f64; 2])>,
}

/// A planar point-mass walker: validated parameters with the precomputed chain of every point.
/// Immutable; share it freely between threads.
#[derive(Debug, Clone, PartialEq)]
pub struct Walker {
    params: WalkerParams,
    coords: Coordinates,
    chains: [Option<Chain>; 16],
    masses: Vec<PointMass>,
    /// The chain of each point mass, in the order of `masses` (the hot path's view).
    mass_chains: Vec<(Chain, f64)>,
    /// `(foot angle index, inertia about the foot CoM, kg m^2)` of each foot with a nonzero
    /// inertia (MODEL.md 6b, variant 2; empty by default).
    rotors: Vec<(usize, f64)>,
    /// The total mass summed in the order of `mass_chains`: the `x_h` and `y_h` diagonal
    /// entries of `M_q` (each mass adds `m 1 1 + (m 0) 0 = m` to them).
    mass_sum: f64,
    gravity: [f64; 2],
    /// `M_q` and `F_q` in closed form, for the KKT solve ([`crate::assembly`]).
    assembly: Assembly,
}

impl Walker {
    /// Validate the parameters and build the walker.
    pub fn new(params: WalkerParams) -> Result<Self, ModelError> {
        params.validate()?;
        let coords = Coordinates::new(&params);
        let p = &params;
        let down = |a: f64| [0.0, -a];
        let lock = p.knee.lock_angle;
        // Leg 1's shank at theta1 + kappa_lock: R(kappa_lock) (0, -a) (the straight leg's
        // (0, -a) exactly when the lock angle is 0).
        let shank_vec = |leg: Leg, a: f64| {
            if leg == Leg::One && lock != 0.0 {
                [a * lock.sin(), -a * lock.cos()]
            } else {
                down(a)
            }
        };
        let mut chains: [Option<Chain>; 16] = [None; 16];
        chains[Point::Hip.slot()] = Some(Chain::new(&[]));
        if let Some(i3) = coords.theta3 {
            chains[Point::Body.slot()] = Some(Chain::new(&[(i3, [0.0, p.body.com])]));
        }
        for leg in [Leg::One, Leg::Two] {
            let it = coords.thigh(leg);
            let is = coords.shank(leg);
            let thigh = (it, down(p.thigh.length));
            let shank = (is, shank_vec(leg, p.shank.length));
            chains[Point::Thigh(leg).slot()] = Some(Chain::new(&[(it, down(p.thigh.com))]));
            chains[Point::Knee(leg).slot()] = Some(Chain::new(&[thigh]));
            chains[Point::Shank(leg).slot()] =
                Some(Chain::new(&[thigh, (is, shank_vec(leg, p.shank.com))]));
            chains[Point::Ankle(leg).slot()] = Some(Chain::new(&[thigh, shank]));
            match coords.foot(leg) {
                Some(f) => {
                    let along = |d: f64| (f, [d, 0.0]);
                    chains[Point::Foot(leg).slot()] =
                        Some(Chain::new(&[thigh, shank, along(p.foot.com)]));
                    chains[Point::Heel(leg).slot()] =
                        Some(Chain::new(&[thigh, shank, along(-p.foot.heel)]));
                    chains[Point::Toe(leg).slot()] =
                        Some(Chain::new(&[thigh, shank, along(p.foot.toe)]));
                }
                None => chains[Point::Foot(leg).slot()] = Some(Chain::new(&[thigh, shank])),
            }
        }
        let mut masses = vec![PointMass {
            point: Point::Hip,
            mass: p.kg(p.hip_mass),
        }];
        if coords.theta3.is_some() {
            masses.push(PointMass {
                point: Point::Body,
                mass: p.kg(p.body.mass),
            });
        }
        for leg in [Leg::One, Leg::Two] {
            masses.push(PointMass {
                point: Point::Thigh(leg),
                mass: p.kg(p.thigh.mass),
            });
            masses.push(PointMass {
                point: Point::Shank(leg),
                mass: p.kg(p.shank.mass),
            });
            if p.foot.mass > 0.0 {
                masses.push(PointMass {
                    point: Point::Foot(leg),
                    mass: p.kg(p.foot.mass),
                });
            }
        }
        let gravity = [p.gravity * p.slope.sin(), -p.gravity * p.slope.cos()];
        let mass_chains: Vec<(Chain, f64)> = masses
            .iter()
            .filter_map(|pm| chains[pm.point.slot()].map(|c| (c, pm.mass)))
            .collect();
        let rotors: Vec<(usize, f64)> = [Leg::One, Leg::Two]
            .iter()
            .filter_map(|&leg| coords.foot(leg))
            .filter(|_| p.foot.inertia > 0.0)
            .map(|f| (f, p.foot.inertia))
            .collect();
        let mass_sum = mass_chains.iter().fold(0.0, |s, &(_, m)| s + m);
        let terms: Vec<MassTerms> = mass_chains
            .iter()
            .map(|(ch, m)| (ch.terms().iter().map(|t| (t.idx, t.c)).collect(), *m))
            .collect();
        let assembly = Assembly::new(coords.n, &terms, &rotors, mass_sum);
        Ok(Walker {
            params,
            coords,
            chains,
            masses,
            mass_sum,
            mass_chains,
            rotors,
            gravity,
            assembly,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &WalkerParams {
        &self.params
    }
    /// The coordinate layout.
    pub fn coords(&self) -> &Coordinates {
        &self.coords
    }
    /// Number of generalized coordinates.
    pub fn dof(&self) -> usize {
        self.coords.n
    }
    /// The point masses (kg), in a fixed order.
    pub fn point_masses(&self) -> &[PointMass] {
        &self.masses
    }
    /// Gravity in the ground frame, m/s^2: `g (sin gamma, -cos gamma)` (MODEL.md 1).
    pub fn gravity_vector(&self) -> [f64; 2] {
        self.gravity
    }
    /// Whether a point exists in this topology.
    pub fn has_point(&self, p: Point) -> bool {
        self.chains[p.slot()].is_some()
    }

    fn chain(&self, p: Point) -> Result<&Chain, ModelError> {
        self.chains[p.slot()]
            .as_ref()
            .ok_or_else(|| ModelError::PointAbsent { point: p.name() })
    }

    pub(crate) fn check_len(&self, what: &'static str, v: &[f64]) -> Result<(), ModelError> {
        if v.len() != self.coords.n {
            return Err(ModelError::DimensionMismatch {
                what,
                expected: self.coords.n,
                got: v.len(),
            });
        }
        Ok(())
    }

    /// Position of a point, m.
    pub fn position(&self, p: Point, q: &[f64]) -> Result<[f64; 2], ModelError> {
        self.check_len("q", q)?;
        Ok(position_of(self.chain(p)?, &Pose::new(q)))
    }

    /// Position of a point at a [`Pose`] built from a `q` of the walker's length, m: the
    /// same value as [`Walker::position`] at that `q`, with the sines and cosines of `q`
    /// computed once for every point asked for.
    pub fn position_at(&self, p: Point, pose: &Pose) -> Result<[f64; 2], ModelError> {
        Ok(position_of(self.chain(p)?, pose))
    }

    /// Velocity of a point, m/s: `T_p qdot`.
    pub fn velocity(&self, p: Point, q: &[f64], qd: &[f64]) -> Result<[f64; 2], ModelError> {
        self.check_len("q", q)?;
        self.check_len("qdot", qd)?;
        Ok(velocity_of(self.chain(p)?, &Pose::new(q), qd))
    }

    /// The exact Jacobian `T_p = dp/dq` of a point (paper eq. 3, per point).
    pub fn jacobian(&self, p: Point, q: &[f64]) -> Result<PointJacobian, ModelError> {
        self.check_len("q", q)?;
        Ok(jacobian_of(self.chain(p)?, &Pose::new(q)))
    }

    /// The exact convective acceleration `(dT_p/dt) qdot` of a point, so that
    /// `p'' = T_p q'' + (dT_p/dt) qdot` (the term of eq. 9).
    pub fn convective(&self, p: Point, q: &[f64], qd: &[f64]) -> Result<[f64; 2], ModelError> {
        self.check_len("q", q)?;
        self.check_len("qdot", qd)?;
        Ok(convective_of(self.chain(p)?, &Pose::new(q), qd))
    }

    /// The mass matrix `M_q = T^T M T` (eq. 8) into `out` (row-major n x n).
    pub fn mass_matrix_into(&self, q: &[f64], out: &mut [f64]) -> Result<(), ModelError> {
        self.check_len("q", q)?;
        let n = self.coords.n;
        if out.len() != n * n {
            return Err(ModelError::DimensionMismatch {
                what: "mass matrix output",
                expected: n * n,
                got: out.len(),
            });
        }
        self.mass_matrix_pose(&Pose::new(q), out)
    }

    pub(crate) fn mass_matrix_pose(&self, pose: &Pose, out: &mut [f64]) -> Result<(), ModelError> {
        let n = self.coords.n;
        out.iter_mut().for_each(|v| *v = 0.0);
        for (chain, m) in &self.mass_chains {
            let jac = jacobian_of(chain, pose);
            let cols = jac.columns();
            for &(i, a) in cols {
                for &(j, b) in cols {
                    out[i * n + j] += m * (a[0] * b[0] + a[1] * b[1]);
                }
            }
        }
        self.add_rotor_inertia(out);
        Ok(())
    }

    /// The feet's own inertia `I_f e_f e_f^T` into the mass matrix `out` (n x n, row-major);
    /// nothing with point-mass feet (MODEL.md 6b, variant 2).
    #[inline]
    fn add_rotor_inertia(&self, out: &mut [f64]) {
        let n = self.coords.n;
        for &(f, inertia) in &self.rotors {
            out[f * n + f] += inertia;
        }
    }

    /// The angle the shank of `leg` makes with the downward vertical is
    /// `q[coords().shank(leg)] + shank_offset(leg)`: the knee-lock angle for the rigid stance
    /// leg (bent at its lock, MODEL.md 6b variant 4), 0 for leg 2 (its shank angle is a
    /// coordinate, or its thigh's without knees).
    pub fn shank_offset(&self, leg: Leg) -> f64 {
        match leg {
            Leg::One => self.params.knee.lock_angle,
            Leg::Two => 0.0,
        }
    }

    /// The mass matrix `M_q` (eq. 8) as an nalgebra matrix.
    pub fn mass_matrix(&self, q: &[f64]) -> Result<nalgebra::DMatrix<f64>, ModelError> {
        let n = self.coords.n;
        let mut m = vec![0.0; n * n];
        self.mass_matrix_into(q, &mut m)?;
        Ok(nalgebra::DMatrix::from_row_slice(n, n, &m))
    }

    /// Generalized active forces `F_q` of eq. (9) into `out`: gravity on every point mass,
    /// minus the convective term `T^T M (dT/dq qdot) qdot`, plus the joint torques (hip, ankles,
    /// knee spring `-k (kappa - kappa0)` and damper `-c dkappa` of the parameters plus
    /// `torques.knee`, ankle damper `-c ddelta`). A torque `tau` on body B with reaction on body
    /// A adds `tau` to B's absolute angle and `-tau` to A's (virtual work `tau (dth_B - dth_A)`).
    pub fn generalized_forces_into(
        &self,
        q: &[f64],
        qd: &[f64],
        torques: &JointTorques,
        out: &mut [f64],
    ) -> Result<(), ModelError> {
        self.check_len("q", q)?;
        self.check_len("qdot", qd)?;
        self.check_len("generalized force output", out)?;
        self.forces_pose(&Pose::new(q), qd, torques, out)
    }

    pub(crate) fn forces_pose(
        &self,
        pose: &Pose,
        qd: &[f64],
        torques: &JointTorques,
        out: &mut [f64],
    ) -> Result<(), ModelError> {
        out.iter_mut().for_each(|v| *v = 0.0);
        let g = self.gravity;
        for (chain, m) in &self.mass_chains {
            let jac = jacobian_of(chain, pose);
            let conv = convective_of(chain, pose, qd);
            let f = [m * (g[0] - conv[0]), m * (g[1] - conv[1])];
            for &(i, a) in jac.columns() {
                out[i] += a[0] * f[0] + a[1] * f[1];
            }
        }
        self.add_joint_torques(pose, qd, torques, out);
        Ok(())
    }

    /// The lower triangle of `M_q` (eq. 8, `i >= j`; the upper is left alone) into `l` and
    /// `F_q` (eq. 9) into `f`, for `n == self.dof()`: the assembly of the KKT solve of eq.
    /// (11), which needs only the lower triangle, in closed form ([`crate::assembly`]: the
    /// sums over masses of [`Walker::mass_matrix_into`] and
    /// [`Walker::generalized_forces_into`] done once, when the walker is built); inlined with
    /// a constant `n` by the KKT solve.
    #[inline(always)]
    pub(crate) fn assemble_lower(
        &self,
        n: usize,
        pose: &Pose,
        qd: &[f64],
        torques: &JointTorques,
        l: &mut [[f64; MAX_DOF]; MAX_DOF],
        f: &mut [f64; MAX_DOF],
    ) {
        let n = n.min(MAX_DOF);
        self.assembly
            .assemble(n, &pose.sin, &pose.cos, qd, self.gravity, l, f);
        self.add_joint_torques(pose, qd, torques, &mut f[..n]);
    }

    /// `d(M_q q'' - F_q)/d(q, qdot)` at a fixed `q''`, without the joint torques, added to
    /// `gm` (the angles' columns, then their rates'), in closed form
    /// ([`crate::assembly`]).
    pub(crate) fn add_mass_state_jacobian(
        &self,
        pose: &Pose,
        qd: &[f64],
        qdd: &[f64; MAX_DOF],
        gm: &mut [[f64; crate::derivatives::G_COLS]; MAX_DOF],
    ) {
        self.assembly
            .state_jacobian(&pose.sin, &pose.cos, qd, qdd, self.gravity, gm);
    }

    fn add_joint_torques(&self, pose: &Pose, qd: &[f64], torques: &JointTorques, out: &mut [f64]) {
        if let Some((p, f)) = torques.point_force {
            if let Some(chain) = &self.chains[p.slot()] {
                for &(i, a) in jacobian_of(chain, pose).columns() {
                    out[i] += a[0] * f[0] + a[1] * f[1];
                }
            }
        }
        let q = &pose.q;
        let c = &self.coords;
        let mut torque = |on: usize, reaction: usize, tau: f64| {
            out[on] += tau;
            out[reaction] -= tau;
        };
        torque(c.theta2, c.theta1, torques.hip);
        if let Some(i2s) = c.theta2s {
            let kn = &self.params.knee;
            let kappa = q[i2s] - q[c.theta2];
            let dkappa = qd[i2s] - qd[c.theta2];
            let tau = -kn.stiffness * (kappa - kn.rest_angle) - kn.damping * dkappa + torques.knee;
            torque(i2s, c.theta2, tau);
        }
        for leg in [Leg::One, Leg::Two] {
            if let Some(f) = c.foot(leg) {
                let s = c.shank(leg);
                let ddelta = qd[f] - qd[s];
                let tau = torques.ankle[leg.index()] - self.params.ankle.damping * ddelta;
                torque(f, s, tau);
            }
        }
    }

    /// Kinetic energy `0.5 sum m |v|^2 + 0.5 sum I_f dtheta_f^2`, J (equal to
    /// `0.5 qdot^T M_q qdot`; the second sum over feet with inertia).
    pub fn kinetic_energy(&self, q: &[f64], qd: &[f64]) -> Result<f64, ModelError> {
        self.check_len("q", q)?;
        self.check_len("qdot", qd)?;
        self.kinetic_energy_at(&Pose::new(q), qd)
    }

    /// [`Walker::kinetic_energy`] at a [`Pose`] built from a `q` of the walker's length.
    pub fn kinetic_energy_at(&self, pose: &Pose, qd: &[f64]) -> Result<f64, ModelError> {
        self.check_len("qdot", qd)?;
        let mut e = 0.0;
        for pm in &self.masses {
            let v = velocity_of(self.chain(pm.point)?, pose, qd);
            e += 0.5 * pm.mass * (v[0] * v[0] + v[1] * v[1]);
        }
        for &(f, inertia) in &self.rotors {
            e += 0.5 * inertia * qd[f] * qd[f];
        }
        Ok(e)
    }

    /// Gravitational potential energy `-sum m g_vec . p`, J, with `g_vec` of the slope
    /// (zero at the ground-frame origin).
    pub fn potential_energy(&self, q: &[f64]) -> Result<f64, ModelError> {
        self.check_len("q", q)?;
        let g = self.gravity;
        let mut e = 0.0;
        let pose = Pose::new(q);
        for pm in &self.masses {
            let p = position_of(self.chain(pm.point)?, &pose);
            e -= pm.mass * (g[0] * p[0] + g[1] * p[1]);
        }
        Ok(e)
    }

    /// Elastic energy of the swing knee's spring `0.5 k (kappa - kappa0)^2`, J (0 without
    /// knees). Ankle-spring energy depends on the spring's mode and lives in `contact-phases`.
    pub fn knee_spring_energy(&self, q: &[f64]) -> Result<f64, ModelError> {
        self.check_len("q", q)?;
        Ok(match self.coords.theta2s {
            Some(i2s) => {
                let kn = &self.params.knee;
                0.5 * kn.stiffness * (q[i2s] - q[self.coords.theta2] - kn.rest_angle).powi(2)
            }
            None => 0.0,
        })
    }

    /// Ankle deflection `delta = theta_f - theta_s` of a leg (MODEL.md 3), rad; 0 without feet.
    /// `theta_s` is the shank's angle, [`Walker::shank_offset`] included.
    pub fn ankle_deflection(&self, leg: Leg, q: &[f64]) -> Result<f64, ModelError> {
        self.check_len("q", q)?;
        Ok(match self.coords.foot(leg) {
            Some(f) => q[f] - q[self.coords.shank(leg)] - self.shank_offset(leg),
            None => 0.0,
        })
    }

    /// Centre of mass of the whole walker, m.
    pub fn center_of_mass(&self, q: &[f64]) -> Result<[f64; 2], ModelError> {
        self.check_len("q", q)?;
        let (mut c, mut m) = ([0.0, 0.0], 0.0);
        let pose = Pose::new(q);
        for pm in &self.masses {
            let p = position_of(self.chain(pm.point)?, &pose);
            c[0] += pm.mass * p[0];
            c[1] += pm.mass * p[1];
            m += pm.mass;
        }
        Ok([c[0] / m, c[1] / m])
    }

    /// Angular momentum of the walker about a fixed point `o`, kg m^2/s (positive
    /// counterclockwise): `sum m (p - o) x v` over the point masses, plus `I_f dtheta_f` of
    /// each foot with inertia.
    pub fn angular_momentum_about(
        &self,
        q: &[f64],
        qd: &[f64],
        o: [f64; 2],
    ) -> Result<f64, ModelError> {
        self.check_len("q", q)?;
        self.check_len("qdot", qd)?;
        let mut h = 0.0;
        let pose = Pose::new(q);
        for pm in &self.masses {
            let chain = self.chain(pm.point)?;
            let p = position_of(chain, &pose);
            let v = velocity_of(chain, &pose, qd);
            h += pm.mass * ((p[0] - o[0]) * v[1] - (p[1] - o[1]) * v[0]);
        }
        for &(f, inertia) in &self.rotors {
            h += inertia * qd[f];
        }
        Ok(h)
    }
}

fn position_of(chain: &Chain, pose: &Pose) -> [f64; 2] {
    let mut p = [pose.q[0], pose.q[1]];
    for t in chain.terms() {
        let r = pose.rot(t.idx, t.c);
        p[0] += r[0];
        p[1] += r[1];
    }
    p
}

fn jacobian_of(chain: &Chain, pose: &Pose) -> PointJacobian {
    let mut cols = [(0usize, [0.0, 0.0]); 5];
    cols[0] = (0, [1.0, 0.0]);
    cols[1] = (1, [0.0, 1.0]);
    let mut len = 2;
    for t in chain.terms() {
        let r = pose.rot(t.idx, t.c);
        cols[len] = (t.idx, [-r[1], r[0]]);
        len += 1;
    }
    PointJacobian { cols, len }
}

fn velocity_of(chain: &Chain, pose: &Pose, qd: &[f64]) -> [f64; 2] {
    let mut v = [qd[0], qd[1]];
    for t in chain.terms() {
        let r = pose.rot(t.idx, t.c);
        let w = qd[t.idx];
        v[0] -= r[1] * w;
        v[1] += r[0] * w;
    }
    v
}

fn convective_of(chain: &Chain, pose: &Pose, qd: &[f64]) -> [f64; 2] {
    let mut a = [0.0, 0.0];
    for t in chain.terms() {
        let r = pose.rot(t.idx, t.c);
        let w2 = qd[t.idx] * qd[t.idx];
        a[0] -= r[0] * w2;
        a[1] -= r[1] * w2;
    }
    a
}

/// Position, Jacobian and convective acceleration of a point, each rotation computed once
/// (the values of [`position_of`], [`jacobian_of`] and [`convective_of`]).
pub(crate) fn point_kinematics(
    walker: &Walker,
    p: Point,
    pose: &Pose,
    qd: &[f64],
) -> Result<([f64; 2], PointJacobian, [f64; 2]), ModelError> {
    let chain = walker.chain(p)?;
    let mut pos = [pose.q[0], pose.q[1]];
    let mut cols = [(0usize, [0.0, 0.0]); 5];
    cols[0] = (0, [1.0, 0.0]);
    cols[1] = (1, [0.0, 1.0]);
    let mut len = 2;
    let mut a = [0.0, 0.0];
    for t in chain.terms() {
        let r = pose.rot(t.idx, t.c);
        pos[0] += r[0];
        pos[1] += r[1];
        cols[len] = (t.idx, [-r[1], r[0]]);
        len += 1;
        let w = qd.get(t.idx).copied().unwrap_or(0.0);
        let w2 = w * w;
        a[0] -= r[0] * w2;
        a[1] -= r[1] * w2;
    }
    Ok((pos, PointJacobian { cols, len }, a))
}
