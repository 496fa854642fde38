//! # gait-search
//!
//! Analysis of walkers as discrete maps (`MODEL.md` sections 7 and 9), on top of
//! `contact-phases`.
//!
//! A walker is a [`StepMap`]: `z -> P(z)` from one Poincare-section crossing to the next. A
//! period-one gait is a fixed point `z* = P(z*)`, found by Newton shooting
//! ([`find_fixed_point`]); its Floquet multipliers are the eigenvalues of `dP/dz` at `z*`
//! ([`floquet()`]), stable when all have modulus below 1.
//!
//! Main types:
//! - [`StepMap`], [`MapStep`], [`MapFailure`] ([`map`]): the abstraction everything else uses.
//!   A walker that falls is a [`MapFailure`] value, not a program error;
//! - [`WalkerMap`] ([`foot_strike_map`]): the foot-strike step map of a `contact-phases`
//!   [`Simulator`](contact_phases::Simulator), e.g. the compass gait or the seven-link gaits;
//! - [`SectionMap`] ([`general_section_map`]): the same walker's step map at its knee-lock or
//!   heel-strike section, in general minimal coordinates;
//! - [`CompassGait`] ([`compass`]): the compass gait's fast path in reduced coordinates,
//!   the same step map as its [`WalkerMap`] at a tenth of the cost;
//! - [`SimplestWalker`] ([`simplest`]): Garcia, Chatterjee, Ruina & Coleman's (1998) simplest
//!   walking model as its own hybrid system, the reference the rest is validated against;
//! - [`MapFactory`] ([`factory`]): how the searches over configurations (continuation,
//!   atlases, sweeps, summaries) build a step map at each configuration: [`WalkerMapOptions`]
//!   builds a [`WalkerMap`], [`CompassMapOptions`] a [`CompassGait`], and any closure
//!   `Fn(&WalkerConfig) -> Result<M, BuildError>` whatever map it returns;
//! - [`find_fixed_point`], [`NewtonOptions`], [`FixedPoint`], [`NewtonError`] ([`newton`]):
//!   damped Newton with Jacobians by the variational equations or central differences;
//! - [`StepMap::jacobian`], [`JacobianMethod`], [`Linearization`] ([`jacobian`]): `dP/dz` by
//!   central differences for every map, by variational equations with saltation matrices for
//!   the simplest walker and the reduced compass gait;
//! - [`floquet()`], [`Floquet`], [`Multiplier`] ([`floquet`](mod@floquet));
//! - [`continuation`]: fixed points continued along a configuration field ([`params`]: fields
//!   by path, ties between them); [`basin`]: basin-of-attraction slices; [`atlas`]: gait maps
//!   over two fields and sweeps over one; [`grid`]: shards `K/N` for running them as job
//!   arrays and merging the parts bit for bit (one merge for every grid); [`checkpoint`]: a
//!   run's identity, which the CLI's checkpoints (finished points on disk as they finish, to
//!   resume a killed run to exactly the uninterrupted result) and merges check. The library
//!   reads and writes no files: grid files and checkpoints are the CLI's;
//! - [`study`]: the reproduction of the paper's section 4 as a typed [`study::Study`] that
//!   the library runs (what `biped reproduce` renders).
//!
//! Every result is deterministic: no randomness, parallel loops only over independent items
//! collected in order, so the same inputs give the same bits whatever the thread count.
//!
//! ```
//! use gait_search::{find_fixed_point, NewtonOptions, SimplestWalker, StepMap};
//!
//! // The simplest walker on a slope of 0.009 rad, from Garcia et al.'s asymptotic estimate.
//! let walker = SimplestWalker::new(0.009)?;
//! let guess = SimplestWalker::asymptotic_gait(0.009);
//! let fp = find_fixed_point(&walker, &guess, &NewtonOptions::default())?;
//! assert!(fp.residual <= 1e-11);
//! assert!((fp.z[0] - 0.2003109).abs() < 1e-7); // theta*
//! assert_eq!(walker.names(), ["theta", "dtheta"]);
//!
//! let f = fp.floquet()?;
//! assert!(f.stable); // the long-period gait: lambda = -0.1901 +- 0.5576 i, |lambda| = 0.5891
//! assert!((f.dominant_modulus - 0.5891).abs() < 1e-4);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![deny(missing_docs)]

pub mod actuation;
pub mod atlas;
pub mod basin;
pub mod branch_atlas;
pub mod checkpoint;
pub mod compass;
pub mod continuation;
pub mod factory;
pub mod floquet;
pub mod foot_strike_map;
pub mod free_survey;
pub mod general_section_map;
pub mod grid;
pub mod imposed;
pub mod jacobian;
pub mod map;
pub mod newton;
pub mod params;
pub mod shooting;
pub mod simplest;
pub mod study;
pub mod summary;
pub mod toe_rule;
pub mod walker_variational;

pub use compass::{CompassError, CompassGait, CompassOptions, CompassParams, CompassStep};
pub use factory::{BuildError, CompassMapOptions, MapFactory};
pub use floquet::{floquet, Floquet, FloquetError, Multiplier};
pub use foot_strike_map::{WalkerMap, WalkerMapOptions};
pub use general_section_map::SectionMap;
pub use jacobian::{
    central_differences, event_sensitivity, EventSensitivity, JacobianError, JacobianMethod,
    JacobianOptions, Linearization,
};
pub use map::{check_section, MapFailure, MapStep, StepMap};
pub use newton::{
    difference_jacobian, find_fixed_point, FixedPoint, NewtonError, NewtonOptions, Stage,
};
pub use simplest::{SimplestError, SimplestOptions, SimplestStep, SimplestWalker};
