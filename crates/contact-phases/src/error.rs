//! The crate's error type. A walker that falls is not an error: see [`crate::Failure`].

use thiserror::Error;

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
        reason: String,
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
