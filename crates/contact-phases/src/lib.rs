//! # contact-phases
//!
//! The hybrid walker of the paper's section 3 (`MODEL.md` sections 4, 6 and 7), on top of
//! `biped-model` (mechanics) and `integrators` (Dormand-Prince with event location). The
//! series of phases is not fixed in advance: each transition follows from the physics - a
//! contact force reaching zero, a point touching down, a knee locking - and the gaits emerge.
//!
//! Main types:
//! - [`WalkerConfig`]: walker parameters, [`HipSchedule`], [`SimOptions`], a starting section
//!   state; TOML with embedded presets `gait1`..`gait5` and `compass-gait`;
//! - [`HybridState`]: each foot's [`FootContact`], the [`KneeState`], the [`AnkleMode`]s;
//!   phase labels A..M ([`HybridState::label`]);
//! - [`Simulator`]: [`Simulator::simulate`] and [`Simulator::step`], returning
//!   [`StepRecord`]s with the label sequence, events and impulses, metrics, the energy
//!   [`Ledger`], the [`GaitClass`] and the [`Failure`] if any; [`Walk::next_step`] takes one
//!   step at a time, its dense samples going to a [`SampleSink`] (`()` takes none);
//! - [`section`]: the foot-strike Poincare section in minimal coordinates;
//! - [`sequence`]: a printed phase sequence read back as the contact sets, knee states and
//!   events to impose (for solving gaits by their sequence).
//!
//! The simulator is in parts, each callable alone (a solver that imposes a phase sequence
//! calls the first two directly):
//! - [`phase_system`]: [`PhaseSystem`], the ODE of one continuous phase (the KKT solve of
//!   eq. 11) with its guards ([`GuardKind`]);
//! - [`impact`]: [`resolve_impact`] (eq. 15 and the impulse rule, or an imposed post-impact
//!   set: [`PostImpactSet`]), [`touchdown`], [`knee_lock`], the force check [`settle_into`]:
//!   functions of explicit inputs that return outcomes and record nothing;
//! - [`step`]: the step loop, which records those outcomes as events ([`EventKind`]), phase
//!   entries ([`PhaseLabel`]) and impulses by constraint row ([`biped_model::RowId`]);
//! - [`metrics`]: the step metrics and the energy ledger.
//!
//! ```
//! use contact_phases::{Simulator, WalkerConfig};
//!
//! let sim = Simulator::new(WalkerConfig::preset("compass-gait")?)?;
//! let start = sim.start_state()?;
//! let run = sim.simulate(&start, 3)?;
//! for step in &run.steps {
//!     assert!(step.failure.is_none());
//!     assert!(step.ledger.residual.abs() < 1e-8 * step.energy_scale);
//! }
//! # Ok::<(), contact_phases::PhaseError>(())
//! ```
#![deny(missing_docs)]

/// Serde for a type as its `Display` text, read back through its `FromStr` (labels and event
/// kinds are written as `biped simulate` prints them).
macro_rules! serde_as_text {
    ($t:ty) => {
        impl serde::Serialize for $t {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.collect_str(self)
            }
        }

        impl<'de> serde::Deserialize<'de> for $t {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                let text = <String as serde::Deserialize>::deserialize(d)?;
                text.parse().map_err(serde::de::Error::custom)
            }
        }
    };
}

pub mod config;
pub mod error;
pub mod event;
pub mod gsection;
pub mod heel_strike;
pub mod hybrid;
pub mod impact;
pub mod label;
pub mod metrics;
pub mod phase_jacobian;
pub mod phase_system;
pub mod record;
pub mod reset_jacobian;
pub mod section;
pub mod sequence;
pub mod sim;
pub mod step;
pub mod variational;

pub use config::tolerance_problem;
pub use config::{
    Arming, ArrivalAnkle, HeelPad, HeelStrikeKnee, HipSchedule, ImpulseRule, Method, SectionEvent,
    SimOptions, Start, TouchdownRule, WalkerConfig, MAX_TOL, MIN_TOL, PAPER_STIFFNESS, PRESETS,
};
pub use error::{PhaseError, StartError, StepError};
pub use event::{EventKind, EventKindError};
pub use gsection::{general_section, general_state, GeneralSection};
pub use hybrid::{AnkleMode, ContactKind, FootContact, FootPoint, HybridState, KneeState};
pub use impact::{
    knee_lock, resolve_impact, settle_into, touchdown, ImpactOptions, ImpactOutcome, PostImpactSet,
    Unilateral,
};
pub use label::{LabelError, PaperLabel, PhaseLabel};
pub use phase_system::{GuardKind, PhaseOptions, PhaseSystem, ARM_MARGIN};
pub use record::{
    classify, Chatter, EventRecord, Failure, FailureKind, GaitClass, Ledger, PhaseEntry, Sample,
    StepRecord, GAITS,
};
pub use section::{
    has_memory, section_from_state, section_names, state_from_section, FullState, MAX_STATE_VALUE,
};
pub use sim::{Simulation, Simulator, Walk, MAX_INTEGRATOR_STEPS};
pub use step::SampleSink;
