//! The step-map abstraction (`MODEL.md` section 7): a walker seen as a discrete map `z -> P(z)`
//! on a Poincare section.
//!
//! Everything else in this crate (Newton shooting, Floquet multipliers, and the continuation,
//! basin and atlas code built on them) talks to a walker only through [`StepMap`]. A step that
//! does not reach the section again (a fall, a step that takes too long, ...) or that reaches
//! a *different* discrete section is not an error of the program: it is a [`MapFailure`], an
//! ordinary value the caller can count, plot or step around.

use contact_phases::{FailureKind, StepRecord};
use serde::Serialize;

use crate::jacobian::{linearize, JacobianError, JacobianOptions, Linearization};

/// A walker as a map on its Poincare section.
///
/// `Sync` so that sweeps (basins, atlases) can evaluate one map from several threads: an
/// implementation keeps no mutable state between calls (each [`StepMap::apply`] builds its
/// own integrator), which also makes every evaluation deterministic.
pub trait StepMap: Sync {
    /// Dimension of the section coordinates `z`.
    fn dim(&self) -> usize;

    /// Names of the section coordinates, in order (length [`StepMap::dim`]).
    fn names(&self) -> Vec<String>;

    /// One step: from the section state `z` to the next section crossing, `z -> P(z)`.
    fn apply(&self, z: &[f64]) -> Result<MapStep, MapFailure>;

    /// The step from `z` with `dP/dz` by the map's variational equations and saltation
    /// matrices ([`crate::jacobian`]), `None` (the default) for a map that has none.
    /// Implement this, not [`StepMap::jacobian`].
    fn variational_jacobian(&self, _z: &[f64]) -> Option<Result<Linearization, MapFailure>> {
        None
    }

    /// Whether [`crate::JacobianMethod::Auto`] uses [`StepMap::variational_jacobian`]: `true`
    /// (the default) where the variational step is cheaper than central differences; a map
    /// whose variational step costs more, or exists only for some of its sections, says so
    /// ([`crate::WalkerMap`]: `true` on the trailing-air section only). A wrapper of a map
    /// must forward it.
    fn variational_by_default(&self) -> bool {
        true
    }

    /// The step from `z` with `dP/dz`, by `opts.method`: the variational equations where the
    /// map has them ([`StepMap::variational_jacobian`]; [`crate::JacobianMethod::Auto`],
    /// [`crate::JacobianMethod::Variational`]), else central differences (`2 dim + 1`
    /// evaluations of the map). Every map has it.
    fn jacobian(&self, z: &[f64], opts: &JacobianOptions) -> Result<Linearization, JacobianError> {
        linearize(self, z, opts, None)
    }
}

impl<M: StepMap + ?Sized> StepMap for &M {
    fn dim(&self) -> usize {
        (**self).dim()
    }
    fn names(&self) -> Vec<String> {
        (**self).names()
    }
    fn apply(&self, z: &[f64]) -> Result<MapStep, MapFailure> {
        (**self).apply(z)
    }
    fn variational_jacobian(&self, z: &[f64]) -> Option<Result<Linearization, MapFailure>> {
        (**self).variational_jacobian(z)
    }
    fn variational_by_default(&self) -> bool {
        (**self).variational_by_default()
    }
}

impl<M: StepMap + ?Sized> StepMap for Box<M> {
    fn dim(&self) -> usize {
        (**self).dim()
    }
    fn names(&self) -> Vec<String> {
        (**self).names()
    }
    fn apply(&self, z: &[f64]) -> Result<MapStep, MapFailure> {
        (**self).apply(z)
    }
    fn variational_jacobian(&self, z: &[f64]) -> Option<Result<Linearization, MapFailure>> {
        (**self).variational_jacobian(z)
    }
    fn variational_by_default(&self) -> bool {
        (**self).variational_by_default()
    }
}

/// The result of one successful step.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MapStep {
    /// The section state reached, `P(z)`.
    pub z: Vec<f64>,
    /// Duration of the step, in the walker's time unit (s for [`crate::WalkerMap`], `sqrt(l/g)`
    /// for [`crate::SimplestWalker`]).
    pub step_time: f64,
    /// Stance-foot advance over the step, leg lengths.
    pub step_length: f64,
    /// The full step record, for maps that simulate through `contact-phases`.
    pub record: Option<StepRecord>,
}

/// Why a step did not give a value of the step map. An outcome, not a bug: the map is simply
/// not defined at this `z` (or leaves its domain).
#[derive(Debug, Clone, PartialEq, Serialize, thiserror::Error)]
#[non_exhaustive]
pub enum MapFailure {
    /// `z` has the wrong number of coordinates.
    #[error("section state has {got} coordinates, the map needs {expected}")]
    DimensionMismatch {
        /// The map's dimension.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// A coordinate of `z` is NaN or infinite.
    #[error("section coordinate {index} is not finite ({value})")]
    NonFinite {
        /// Index of the coordinate.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// No physical state corresponds to `z` (e.g. the trailing toe cannot reach the ground).
    #[error("no section state at this z: {reason}")]
    InvalidState {
        /// Why, from the simulator.
        reason: String,
    },
    /// The step failed: the walker fell, stopped, ran, took too long, or the numerics broke
    /// down (kind `numerical`).
    #[error("the step failed ({kind} at t = {t}): {detail}", kind = .kind.name())]
    StepFailed {
        /// The failure kind (`fall`, `step-time`, `numerical`, ...).
        kind: FailureKind,
        /// Time into the step, in the walker's time unit.
        t: f64,
        /// What exactly.
        detail: String,
    },
    /// The step reached a section with a different discrete state (e.g. the trailing foot on
    /// its toe instead of in the air): the map leaves its domain, `P(z)` is not a point of the
    /// same section.
    #[error("the discrete section changed: expected {expected}, reached {reached}")]
    SectionChanged {
        /// The discrete section of the map (e.g. `trailing Air`).
        expected: String,
        /// The one reached.
        reached: String,
    },
}

impl MapFailure {
    /// A short kebab-case name for tallies: `dimension`, `non-finite`, `invalid-state`,
    /// `section-changed`, or the failure kind's name (`fall`, `step-time`, ...).
    pub fn kind_name(&self) -> &'static str {
        match self {
            MapFailure::DimensionMismatch { .. } => "dimension",
            MapFailure::NonFinite { .. } => "non-finite",
            MapFailure::InvalidState { .. } => "invalid-state",
            MapFailure::StepFailed { kind, .. } => kind.name(),
            MapFailure::SectionChanged { .. } => "section-changed",
        }
    }
}

/// Checks that `z` has `dim` finite coordinates: the input validation every [`StepMap`]
/// starts with.
pub fn check_section(z: &[f64], dim: usize) -> Result<(), MapFailure> {
    if z.len() != dim {
        return Err(MapFailure::DimensionMismatch {
            expected: dim,
            got: z.len(),
        });
    }
    match z.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(MapFailure::NonFinite {
            index,
            value: z[index],
        }),
        None => Ok(()),
    }
}

/// `|P(z) - z|_inf` for a step of the map from `z` (`inf` if the lengths differ).
pub fn residual(z: &[f64], step: &MapStep) -> f64 {
    if z.len() != step.z.len() {
        return f64::INFINITY;
    }
    let mut r: f64 = 0.0;
    for (a, b) in z.iter().zip(&step.z) {
        let d = (b - a).abs();
        if d.is_nan() {
            return f64::NAN;
        }
        r = r.max(d);
    }
    r
}

/// An integrator error during a step as a [`MapFailure`] (kind `numerical`, at time `t`).
pub(crate) fn numerical(t: f64, e: integrators::Error) -> MapFailure {
    MapFailure::StepFailed {
        kind: contact_phases::FailureKind::Numerical,
        t,
        detail: e.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn check_section_reports_the_offending_value() {
        assert_eq!(check_section(&[0.0, 1.0], 2), Ok(()));
        assert_eq!(
            check_section(&[0.0], 2),
            Err(MapFailure::DimensionMismatch {
                expected: 2,
                got: 1
            })
        );
        let e = check_section(&[0.0, f64::NAN], 2).unwrap_err();
        assert!(matches!(e, MapFailure::NonFinite { index: 1, .. }));
        assert_eq!(e.kind_name(), "non-finite");
    }

    #[test]
    fn residual_is_the_max_norm_and_propagates_nan() {
        let step = |z: Vec<f64>| MapStep {
            z,
            step_time: 1.0,
            step_length: 0.5,
            record: None,
        };
        assert_eq!(residual(&[1.0, 2.0], &step(vec![1.5, 1.0])), 1.0);
        assert!(residual(&[1.0, 2.0], &step(vec![f64::NAN, 2.0])).is_nan());
        assert_eq!(residual(&[1.0], &step(vec![1.0, 2.0])), f64::INFINITY);
    }
}
