//! # biped
//!
//! The facade of the `biped` workspace: one dependency that re-exports every library crate of
//! the project, so that other Rust robotics code needs only `biped = "0.1"`.
//!
//! | module | crate | what it owns |
//! |---|---|---|
//! | [`integrators`] | `integrators` | RK4, Dormand-Prince 5(4) and 8(5,3) with dense output, event location |
//! | [`model`] | `biped-model` | the planar walker as mechanics: parameters, kinematics, mass matrix, constraints, KKT and impact solves |
//! | [`phases`] | `contact-phases` | the hybrid walker: phases A..M, unilateral contacts, impacts, step records |
//! | [`search`] | `gait-search` | step maps, fixed points, Floquet multipliers, continuation, basins, atlases |
#![deny(missing_docs)]

pub use biped_model as model;
pub use contact_phases as phases;
pub use gait_search as search;
pub use integrators;

/// The README's Rust snippets, compiled and run as doctests so that they stay true.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
