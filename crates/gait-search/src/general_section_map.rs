//! [`SectionMap`]: the step map of a `contact-phases` walker at the knee-lock or heel-strike
//! section (MODEL.md 7, the selectable alternatives), in the general minimal coordinates of
//! [`contact_phases::gsection`].
//!
//! The section's discrete state and its choice of coordinates come from a reference state:
//! the configuration's start simulated to the first crossing of the section. `P(z)` rebuilds
//! the state of `z` ([`general_state`], Newton from the reference configuration), simulates
//! to the next crossing ([`Simulator::step_to`]: one foot-strike and leg swap on the way) and
//! reads the coordinates of the state reached; the discrete state must repeat. The Floquet
//! multipliers of a gait do not depend on the section (up to multipliers at 0 for directions
//! the section's impacts remove), which the tests use to check this map against
//! [`crate::WalkerMap`].

use contact_phases::{
    classify, general_section, general_state, FullState, GeneralSection, PhaseEntry, PhaseError,
    SectionEvent, Simulator, StartError, WalkerConfig,
};

use crate::map::{check_section, MapFailure, MapStep, StepMap};

/// The step map at a knee-lock or heel-strike section. Immutable and `Sync`.
#[derive(Debug, Clone)]
pub struct SectionMap {
    sim: Simulator,
    event: SectionEvent,
    like: GeneralSection,
    reference: FullState,
}

impl SectionMap {
    /// The map of `config` at `event`, integrator tolerance `rtol` (= atol); the reference
    /// state is the configuration's start simulated to the first crossing of the section.
    pub fn new(
        mut config: WalkerConfig,
        event: SectionEvent,
        rtol: f64,
    ) -> Result<Self, PhaseError> {
        config.sim.rtol = rtol;
        config.sim.atol = rtol;
        let sim = Simulator::new(config)?;
        let start = sim.start_state()?;
        let (records, reached) = sim.step_to(&start, event)?;
        let reference = reached.ok_or_else(|| StartError::SectionNotReached {
            failure: records.last().and_then(|r| r.failure.clone()).map(Box::new),
        })?;
        let like = general_section(sim.walker(), &reference)?;
        Ok(SectionMap {
            sim,
            event,
            like,
            reference,
        })
    }

    /// The section coordinates of the reference state (a natural first guess for Newton).
    pub fn start(&self) -> &[f64] {
        &self.like.z
    }

    /// The section's discrete state and coordinates.
    pub fn section(&self) -> &GeneralSection {
        &self.like
    }

    /// The section event.
    pub fn event(&self) -> SectionEvent {
        self.event
    }
}

impl StepMap for SectionMap {
    fn dim(&self) -> usize {
        self.like.z.len()
    }

    fn names(&self) -> Vec<String> {
        self.like.names.clone()
    }

    fn apply(&self, z: &[f64]) -> Result<MapStep, MapFailure> {
        check_section(z, self.dim())?;
        let invalid = |e: PhaseError| MapFailure::InvalidState {
            reason: e.to_string(),
        };
        let walker = self.sim.walker();
        let state = general_state(walker, &self.like, z, &self.reference.q).map_err(invalid)?;
        let (records, next) = self.sim.step_to(&state, self.event).map_err(invalid)?;
        if let Some(f) = records.iter().find_map(|r| r.failure.as_ref()) {
            return Err(MapFailure::StepFailed {
                kind: f.kind,
                t: f.t,
                detail: f.detail.clone(),
            });
        }
        let Some(next) = next else {
            return Err(MapFailure::StepFailed {
                kind: contact_phases::FailureKind::Numerical,
                t: records.iter().map(|r| r.step_time).sum(),
                detail: "the section was not reached again".into(),
            });
        };
        let reached = general_section(walker, &next).map_err(invalid)?;
        if reached.key != self.like.key
            || reached.positions != self.like.positions
            || reached.velocities != self.like.velocities
        {
            return Err(MapFailure::SectionChanged {
                expected: format!("{:?}", self.like.key),
                reached: format!("{:?}", reached.key),
            });
        }
        // The cycle spans the end of one step and the start of the next: its record is the
        // completed step's, with the phases of the whole cycle and their classification.
        let step_time: f64 = records.iter().map(|r| r.step_time).sum();
        let mut full = records.iter().find(|r| r.step_length.is_some()).cloned();
        if let Some(rec) = full.as_mut() {
            let mut phases = Vec::new();
            let mut offset = 0.0;
            for r in &records {
                phases.extend(r.phases.iter().map(|p| PhaseEntry {
                    t: p.t + offset,
                    ..p.clone()
                }));
                offset += r.step_time;
            }
            let threshold = self.sim.config().sim.chatter_fraction * step_time;
            rec.gait = classify(&phases, threshold);
            rec.sequence = contact_phases::record::sequence_text(&phases);
            rec.phases = phases;
        }
        Ok(MapStep {
            z: reached.z,
            step_time,
            step_length: full
                .as_ref()
                .and_then(|r| r.step_length)
                .unwrap_or(f64::NAN),
            record: full,
        })
    }
}
