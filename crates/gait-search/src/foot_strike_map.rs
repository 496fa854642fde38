//! [`WalkerMap`]: the step map of a `contact-phases` walker at the foot-strike section
//! (`MODEL.md` section 7).
//!
//! `P(z)`: build the full state at the section from `z` ([`Simulator::state_from_section`]:
//! stance ankle at the origin, new stance foot flat, swing knee on its stop), simulate one
//! step ([`Simulator::step`]) to the next foot-strike and leg swap, and read the section
//! coordinates of the state reached ([`StepRecord::section`]). The discrete part of the
//! section (the trailing foot's contact, and for a flat trailing foot whether its ankle
//! carries mode-3 memory) must repeat: otherwise the map leaves its domain and the step is a
//! [`MapFailure::SectionChanged`].
//!
//! [`StepRecord::section`]: contact_phases::StepRecord::section

use contact_phases::{has_memory, section_names, ContactKind, PhaseError, Simulator, WalkerConfig};

use crate::jacobian::{JacobianError, Linearization};
use crate::map::{check_section, MapFailure, MapStep, StepMap};

/// Options of a [`WalkerMap`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WalkerMapOptions {
    /// Relative tolerance of the integrator, replacing the configuration's `sim.rtol`
    /// (`None`: keep it). Default `Some(1e-12)`: Newton's default stopping tolerance is
    /// `|P(z) - z| <= 1e-11`, which needs the map an order of magnitude more accurate, and
    /// central differences divide the map's error by the difference step (see
    /// [`crate::newton`]).
    pub rtol: Option<f64>,
    /// Absolute tolerance, replacing `sim.atol` (`None`: keep it). Default `Some(1e-12)`.
    pub atol: Option<f64>,
    /// The trailing foot's contact at the section (`None`: the configuration's
    /// `start.trailing`).
    pub trailing: Option<ContactKind>,
    /// For a flat trailing foot: whether its ankle carries the mode-3 memory
    /// `(delta_off2, tau_off2)` in `z` (`None`: as the configuration's `start.z` says when the
    /// trailing contact is the configuration's, else `false`). Ignored for other contacts.
    pub memory: Option<bool>,
}

impl Default for WalkerMapOptions {
    fn default() -> Self {
        WalkerMapOptions {
            rtol: Some(1e-12),
            atol: Some(1e-12),
            trailing: None,
            memory: None,
        }
    }
}

/// The foot-strike step map of a [`Simulator`]. Immutable and `Sync`.
#[derive(Debug, Clone)]
pub struct WalkerMap {
    sim: Simulator,
    trailing: ContactKind,
    memory: bool,
    names: Vec<&'static str>,
}

impl WalkerMap {
    /// The map of `config` with the default options (tolerances `1e-12`, the configuration's
    /// trailing contact).
    pub fn new(config: WalkerConfig) -> Result<Self, PhaseError> {
        Self::with_options(config, WalkerMapOptions::default())
    }

    /// The map of `config` with `options`. Fails if the configuration (with the tolerances
    /// replaced) is invalid.
    pub fn with_options(
        mut config: WalkerConfig,
        options: WalkerMapOptions,
    ) -> Result<Self, PhaseError> {
        if let Some(r) = options.rtol {
            config.sim.rtol = r;
        }
        if let Some(a) = options.atol {
            config.sim.atol = a;
        }
        let trailing = options.trailing.unwrap_or(config.start.trailing);
        let memory = trailing == ContactKind::Flat
            && options.memory.unwrap_or(
                trailing == config.start.trailing
                    && has_memory(config.start.trailing, config.start.z.len()),
            );
        let sim = Simulator::new(config)?;
        Ok(WalkerMap {
            sim,
            trailing,
            memory,
            names: section_names(trailing, memory),
        })
    }

    /// The simulator.
    pub fn simulator(&self) -> &Simulator {
        &self.sim
    }

    /// The trailing contact of the section.
    pub fn trailing(&self) -> ContactKind {
        self.trailing
    }

    /// Whether `z` carries the trailing ankle's mode-3 memory (flat trailing foot only).
    pub fn memory(&self) -> bool {
        self.memory
    }

    /// The configuration's `start.z` (a natural first guess for Newton).
    pub fn start(&self) -> &[f64] {
        &self.sim.config().start.z
    }

    fn section_label(trailing: ContactKind, memory: bool) -> String {
        if memory {
            format!("trailing {} (ankle memory)", trailing.name())
        } else {
            format!("trailing {}", trailing.name())
        }
    }
}

impl StepMap for WalkerMap {
    fn dim(&self) -> usize {
        self.names.len()
    }

    fn names(&self) -> Vec<String> {
        self.names.iter().map(|s| s.to_string()).collect()
    }

    fn apply(&self, z: &[f64]) -> Result<MapStep, MapFailure> {
        check_section(z, self.dim())?;
        let invalid = |e: PhaseError| MapFailure::InvalidState {
            reason: e.to_string(),
        };
        let state = self
            .sim
            .state_from_section(self.trailing, z)
            .map_err(invalid)?;
        let (record, next) = self.sim.step(&state).map_err(invalid)?;
        if let Some(f) = &record.failure {
            return Err(MapFailure::StepFailed {
                kind: f.kind,
                t: f.t,
                detail: f.detail.clone(),
            });
        }
        let (Some(next), Some(section)) = (next, record.section.as_ref()) else {
            return Err(MapFailure::StepFailed {
                kind: contact_phases::FailureKind::Numerical,
                t: record.step_time,
                detail: "the step ended without reaching the section".into(),
            });
        };
        let reached = next.hybrid.contact[1].kind();
        let reached_memory = has_memory(reached, section.len());
        if reached != self.trailing || reached_memory != self.memory || section.len() != z.len() {
            return Err(MapFailure::SectionChanged {
                expected: Self::section_label(self.trailing, self.memory),
                reached: Self::section_label(reached, reached_memory),
            });
        }
        Ok(MapStep {
            z: section.clone(),
            step_time: record.step_time,
            step_length: record.step_length.unwrap_or(f64::NAN),
            record: Some(record),
        })
    }

    /// [`WalkerMap::variational_linearization`]: the trailing foot in the air, no heel pad
    /// (`None` otherwise).
    fn variational_jacobian(&self, z: &[f64]) -> Option<Result<Linearization, MapFailure>> {
        match self.variational_linearization(z) {
            Ok(l) => Some(Ok(l)),
            Err(JacobianError::NoVariational) => None,
            Err(JacobianError::StepFailed { failure, .. }) => Some(Err(failure)),
            Err(e) => Some(Err(MapFailure::InvalidState {
                reason: e.to_string(),
            })),
        }
    }

    /// `true` where [`WalkerMap::variational_linearization`] applies (the trailing foot in
    /// the air, no heel pad): there its one pass costs about a third of the `2 dim` central
    /// differences (`cargo bench --bench jacobian -- jacobian_gait5`), and it agrees with
    /// them to their own noise (`tests/walker_map_variational.rs`). Elsewhere `false`.
    fn variational_by_default(&self) -> bool {
        self.trailing() == ContactKind::Air && self.simulator().config().sim.heel_pad.is_none()
    }
}
