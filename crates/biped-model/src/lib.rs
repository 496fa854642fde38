//! # biped-model
//!
//! Planar point-mass walkers as mechanics (paper section 2, eqs. 1-15; `MODEL.md` sections
//! 1-4 and 9): parameters, topology, exact kinematics, the mass matrix, generalized forces,
//! a catalogue of holonomic constraints, and the KKT and impact solves. It knows nothing of
//! phases or integrators, so any Rust robotics code can put its own phase logic on top.
//!
//! Main types:
//! - [`WalkerParams`]: Table I plus MODEL.md's choices, TOML load/save, validation;
//!   presets [`WalkerParams::seven_link`] and [`WalkerParams::compass_gait`];
//! - [`Walker`]: the validated walker; [`Coordinates`] (which index is which angle),
//!   named [`Point`]s, [`Walker::jacobian`], [`Walker::mass_matrix`],
//!   [`Walker::generalized_forces_into`], energies;
//! - [`Constraint`] and [`ConstraintSet`]: rows of `xi`, `Phi` and `(dPhi/dt) qdot` with
//!   named multipliers (`heel2.normal`, `toe1.tangential`, ...);
//! - [`Walker::kkt_solve_into`] (eq. 11) and [`Walker::impact_solve_into`] (eq. 15) with a
//!   reusable [`Workspace`]: no allocation per solve;
//! - [`Walker::kkt_derivatives_into`] and [`Walker::impact_derivatives_into`]: their exact
//!   Jacobians with respect to the state and the joint torques ([`derivatives`]).
//!
//! ```
//! use biped_model::{Constraint, ConstraintSet, JointTorques, Leg, Point, Walker, WalkerParams};
//!
//! // The paper's walker standing on both flat feet, legs apart, knee latched.
//! let walker = Walker::new(WalkerParams::seven_link())?;
//! let c = *walker.coords();
//! let mut q = vec![0.0; walker.dof()];
//! q[c.theta1] = 0.2;
//! q[c.theta2] = -0.2;
//! q[c.theta2s.unwrap()] = -0.2;
//! q[c.theta1f.unwrap()] = 0.0;
//! q[c.theta2f.unwrap()] = 0.0;
//! q[c.y_h] = 0.2f64.cos();
//! q[c.x_h] = -0.2f64.sin();
//! let heel1 = walker.position(Point::Heel(Leg::One), &q)?;
//! let heel2 = walker.position(Point::Heel(Leg::Two), &q)?;
//! let set = ConstraintSet::new(&walker, &[
//!     Constraint::BodyCoupling,
//!     Constraint::KneeLock,
//!     Constraint::PointFixed { point: Point::Heel(Leg::One), anchor: heel1 },
//!     Constraint::PointHeight { point: Point::Toe(Leg::One), height: 0.0 },
//!     Constraint::PointFixed { point: Point::Heel(Leg::Two), anchor: heel2 },
//!     Constraint::PointHeight { point: Point::Toe(Leg::Two), height: 0.0 },
//! ])?;
//! let qd = vec![0.0; walker.dof()];
//! let sol = walker.kkt_solve(&q, &qd, &JointTorques::default(), &set)?;
//! let normal: f64 = sol.multipliers.iter()
//!     .filter(|(name, _)| name.ends_with(".normal"))
//!     .map(|(_, f)| f)
//!     .sum();
//! let weight = walker.params().total_point_mass() * walker.params().gravity;
//! assert!((normal - weight).abs() < 1e-10 * weight);
//! # Ok::<(), biped_model::ModelError>(())
//! ```
#![deny(missing_docs)]

mod assembly;
pub mod constraints;
mod dense;
pub mod derivatives;
pub mod error;
pub mod params;
mod reduced;
mod simd;
pub mod walker;

pub use constraints::{
    Constraint, ConstraintSet, ImpactSolution, KktSolution, Residual, RowId, Stabilization,
    Workspace, MAX_ROWS,
};
pub use derivatives::{ImpactDerivatives, KktDerivatives, KktTangent, TorqueInput, TORQUE_INPUTS};
pub use error::ModelError;
pub use params::{
    Ankle, Body, BodyKind, FeetKind, Foot, Knee, Segment, Topology, WalkerParams, MAX_FOOT_INERTIA,
    MAX_LOCK_ANGLE, MAX_SPRING, PRESETS,
};
pub use walker::{
    Coordinates, JointTorques, Leg, Point, PointJacobian, PointMass, Pose, Walker, MAX_DOF,
};
