//! The crate's error type. A walker that falls is not an error: see [`crate::Failure`].

use thiserror::Error;

use crate::hybrid::ContactKind;
use crate::record::Failure;
use crate::section::MAX_STATE_VALUE;

/// Errors of `contact-phases`: bad configuration or starting state. Physics outcomes (falls,
/// running, ...) are [`crate::Failure`]s inside step records.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PhaseError {
    /// From the mechanics crate (parameters, dimensions, singular systems).
    #[error(transparent)]
    Model(#[from] biped_model::ModelError),
    /// A configuration field is out of its domain.
    #[error("invalid `{field}` = {value}: {reason}")]
    Invalid {
        /// Dotted path of the field.
        field: &'static str,
        /// The offending value.
        value: f64,
        /// Why.
        reason: String,
    },
    /// The TOML text could not be parsed (syntax, type or unknown field); the parser's
    /// message names line and field.
    #[error(transparent)]
    TomlRead(#[from] toml::de::Error),
    /// The configuration could not be written as TOML.
    #[error(transparent)]
    TomlWrite(#[from] toml::ser::Error),
    /// No preset of this name.
    #[error("unknown preset `{name}` (known: {known})")]
    UnknownPreset {
        /// The name asked for.
        name: String,
        /// The names that exist.
        known: String,
    },
    /// The starting state cannot be built.
    #[error("invalid starting state: {reason}")]
    InvalidStart {
        /// Why.
        #[from]
        reason: StartError,
    },
}

/// Why a starting state (a section state, a full state, the `[start]` section) cannot be built.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum StartError {
    /// The section state has the wrong number of values for its trailing foot.
    #[error("z has {got} values; with a trailing foot `{}` it needs {} ({})", .trailing.name(), .names.len(), .names.join(", "))]
    SectionLength {
        /// Values given.
        got: usize,
        /// The trailing foot's contact.
        trailing: ContactKind,
        /// The section's coordinates.
        names: Vec<&'static str>,
    },
    /// A general section state has the wrong number of values.
    #[error("z has {got} values, the section {} ({})", .names.len(), .names.join(", "))]
    GeneralSectionLength {
        /// Values given.
        got: usize,
        /// The section's coordinates.
        names: Vec<String>,
    },
    /// A section coordinate is not finite (`value`, when it is reported).
    #[error("z holds a non-finite value{}", .value.map_or(String::new(), |v| format!(" {v}")))]
    NonFiniteSection {
        /// The value.
        value: Option<f64>,
    },
    /// A section coordinate is too large to be a walker's.
    #[error("z[{index}] = {value}: over {max:e} in magnitude (rad, rad/s), no walker's state", max = MAX_STATE_VALUE)]
    SectionTooLarge {
        /// Its index.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// A point-footed walker has only an airborne trailing foot at the section.
    #[error("point feet have only an `air` trailing foot at the section")]
    PointFeetTrailing,
    /// The trailing toe cannot reach the ground from where the ankle is.
    #[error("the trailing toe cannot reach the ground: the ankle is {ankle_height:.4} m high")]
    ToeCannotReach {
        /// The trailing ankle's height, m.
        ankle_height: f64,
    },
    /// The contacts leave a different number of dependent velocities than constraint rows.
    #[error("{dependent} dependent velocities but {rows} constraint rows")]
    VelocityCount {
        /// Dependent velocities.
        dependent: usize,
        /// Constraint rows.
        rows: usize,
    },
    /// The section's velocity-level constraint rows are singular at this configuration.
    #[error("the section's constraint rows are singular here")]
    SingularVelocityRows,
    /// A general section needs a foot on the ground.
    #[error("a section needs a foot on the ground")]
    NoFootOnGround,
    /// A general section's position rows do not fix its dependent coordinates.
    #[error("the section's position rows do not fix the dependent coordinates")]
    PositionRowsUnderdetermined,
    /// A general section's position rows are singular.
    #[error("singular section rows")]
    SingularPositionRows,
    /// No configuration at this section state satisfies the contacts.
    #[error("no configuration at this z satisfies the contacts")]
    NoConfiguration,
    /// A full state has the wrong number of coordinates or velocities.
    #[error("q and qdot need {n} values, got {q} and {qd}")]
    StateLength {
        /// The walker's degrees of freedom.
        n: usize,
        /// Coordinates given.
        q: usize,
        /// Velocities given.
        qd: usize,
    },
    /// A full state holds a non-finite value.
    #[error("the state holds a non-finite value")]
    NonFiniteState,
    /// A velocity is too large to be a walker's.
    #[error("a velocity of {value}: over {max:e} in magnitude", max = MAX_STATE_VALUE)]
    VelocityTooLarge {
        /// The velocity.
        value: f64,
    },
    /// `start.trailing` is not a trailing contact at this walker's section.
    #[error("start.trailing = {} is not a trailing contact at the section of this walker (air, or toe/flat with flat feet)", .trailing.name())]
    NotATrailingContact {
        /// The contact given.
        trailing: ContactKind,
    },
    /// A `start.z` value is not finite.
    #[error("start.z[{index}] = {value} is not finite")]
    StartNotFinite {
        /// Its index.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// A `start.z` value is too large to be a walker's.
    #[error("start.z[{index}] = {value}: over {max:e} in magnitude", max = MAX_STATE_VALUE)]
    StartTooLarge {
        /// Its index.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// The start does not reach the section asked for (the step's failure, if it failed).
    #[error("the start does not reach the section: {}", .failure.as_ref().map_or("no such event", |f| f.detail.as_str()))]
    SectionNotReached {
        /// How the step from the start failed, if it did.
        failure: Option<Box<Failure>>,
    },
}

/// The error behind a `numerical` failure of a step ([`crate::Failure::source`]): the
/// mechanics' or the integrator's, kept whole.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum StepError {
    /// From the mechanics (a singular constraint set, the impulse rule not settling, ...).
    #[error(transparent)]
    Model(#[from] biped_model::ModelError),
    /// From the integrator (a step size too small, a non-finite state, ...).
    #[error(transparent)]
    Integrator(#[from] integrators::Error),
}

impl PhaseError {
    pub(crate) fn invalid(field: &'static str, value: f64, reason: &str) -> Self {
        PhaseError::Invalid {
            field,
            value,
            reason: reason.to_string(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The messages are the texts the starting-state checks gave as strings before.
    #[test]
    fn start_errors_read_as_before() {
        let cases: [(StartError, &str); 6] = [
            (
                StartError::SectionLength {
                    got: 2,
                    trailing: ContactKind::Air,
                    names: vec!["theta1", "theta2", "dtheta1", "dtheta2"],
                },
                "z has 2 values; with a trailing foot `Air` it needs 4 (theta1, theta2, dtheta1, dtheta2)",
            ),
            (
                StartError::SectionTooLarge {
                    index: 1,
                    value: 2e7,
                },
                "z[1] = 20000000: over 1e6 in magnitude (rad, rad/s), no walker's state",
            ),
            (
                StartError::NonFiniteSection {
                    value: Some(f64::NAN),
                },
                "z holds a non-finite value NaN",
            ),
            (
                StartError::NonFiniteSection { value: None },
                "z holds a non-finite value",
            ),
            (
                StartError::VelocityTooLarge { value: -3e6 },
                "a velocity of -3000000: over 1e6 in magnitude",
            ),
            (
                StartError::SectionNotReached { failure: None },
                "the start does not reach the section: no such event",
            ),
        ];
        for (e, text) in cases {
            assert_eq!(e.to_string(), text);
            assert_eq!(
                PhaseError::from(e).to_string(),
                format!("invalid starting state: {text}")
            );
        }
    }
}
