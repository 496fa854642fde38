//! A gait at a glance: the fixed point of a configuration's foot-strike step map (Newton from
//! its `[start]`), its multipliers, label sequence, velocity, step length and specific
//! resistance. What the `gaitN` examples print and the reproduction report tabulates.
//!
//! [`summarize`] uses the general engine's foot-strike map; [`summarize_with`] any
//! [`MapFactory`] (e.g. [`crate::CompassMapOptions`], the compass gait's reduced path, whose
//! steps carry no label sequence: its gait is `other` and its sequences are empty).

use std::fmt;

use contact_phases::WalkerConfig;
use serde::Serialize;

use crate::factory::{BuildError, MapFactory};
use crate::floquet::{FloquetError, Multiplier};
use crate::foot_strike_map::WalkerMapOptions;
use crate::map::StepMap;
use crate::newton::{find_fixed_point, NewtonError, NewtonOptions};

/// Why a configuration has no [`GaitSummary`].
#[derive(Debug, thiserror::Error)]
pub enum SummaryError {
    /// The configuration gives no step map.
    #[error(transparent)]
    Config(#[from] BuildError),
    /// Newton found no fixed point from the configuration's start.
    #[error(transparent)]
    Newton(#[from] NewtonError),
    /// The multipliers could not be computed.
    #[error("Floquet multipliers: {0}")]
    Floquet(#[from] FloquetError),
}

/// The period-one gait of a configuration.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GaitSummary {
    /// Section coordinate names.
    pub names: Vec<String>,
    /// The fixed point.
    pub z: Vec<f64>,
    /// Floquet multipliers, by modulus descending.
    pub multipliers: Vec<Multiplier>,
    /// Largest modulus.
    pub max_multiplier: f64,
    /// Stable.
    pub stable: bool,
    /// Paper gait 1..5, if the sequence is one.
    pub gait: Option<u8>,
    /// `1`..`5` or `other`.
    pub gait_name: String,
    /// No unlabelled configuration over the chatter threshold.
    pub exact: bool,
    /// The paper-label sequence classified.
    pub sequence: String,
    /// The raw label sequence.
    pub raw_sequence: String,
    /// Step length, l.
    pub step_length: f64,
    /// Step time, s.
    pub step_time: f64,
    /// Velocity, l/s.
    pub velocity: f64,
    /// Specific resistance.
    pub specific_resistance: Option<f64>,
    /// Deepest penetration of a swing-foot point under the ground in the fixed point's step
    /// (scuffing, allowed as in the paper), m.
    pub max_scuff_depth: f64,
    /// Newton residual.
    pub residual: f64,
    /// Newton iterations.
    pub iterations: usize,
}

/// Find and describe the gait of `config` (Newton from its start state, default options) on
/// the general engine's foot-strike map.
pub fn summarize(config: &WalkerConfig) -> Result<GaitSummary, SummaryError> {
    summarize_with(&WalkerMapOptions::default(), config)
}

/// [`summarize`] on the step map that `factory` builds.
pub fn summarize_with<F: MapFactory>(
    factory: &F,
    config: &WalkerConfig,
) -> Result<GaitSummary, SummaryError> {
    let map = factory.build(config)?;
    let fp = find_fixed_point(&map, &config.start.z, &NewtonOptions::default())?;
    let fl = fp.floquet()?;
    let rec = fp.step.record.as_ref();
    Ok(GaitSummary {
        names: map.names(),
        z: fp.z.clone(),
        multipliers: fl.multipliers.clone(),
        max_multiplier: fl.dominant_modulus,
        stable: fl.stable,
        gait: rec.and_then(|r| r.gait.gait),
        gait_name: rec.map_or_else(|| "other".into(), |r| r.gait.name.clone()),
        exact: rec.is_none_or(|r| r.gait.exact),
        sequence: rec.map(|r| r.gait.sequence.clone()).unwrap_or_default(),
        raw_sequence: rec.map(|r| r.sequence.clone()).unwrap_or_default(),
        step_length: fp.step.step_length,
        step_time: fp.step.step_time,
        velocity: fp.step.step_length / fp.step.step_time,
        specific_resistance: rec.and_then(|r| r.specific_resistance),
        max_scuff_depth: rec.map_or(0.0, |r| r.max_scuff_depth),
        residual: fp.residual,
        iterations: fp.iterations,
    })
}

impl fmt::Display for GaitSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "fixed point (|P(z) - z| = {:.1e}, {} Newton iterations):",
            self.residual, self.iterations
        )?;
        for (n, v) in self.names.iter().zip(&self.z) {
            writeln!(f, "  {n:<10} {v:>14.9}")?;
        }
        writeln!(
            f,
            "gait: {}{} (paper labels {}); raw sequence: {}",
            self.gait_name,
            if self.exact || self.gait.is_none() {
                ""
            } else {
                " (pattern, with unlabelled phases)"
            },
            self.sequence,
            self.raw_sequence
        )?;
        writeln!(
            f,
            "velocity {:.4} l/s, step length {:.4} l, step time {:.4} s, specific resistance {}",
            self.velocity,
            self.step_length,
            self.step_time,
            self.specific_resistance
                .map_or("-".into(), |v| format!("{v:.4}"))
        )?;
        write!(f, "multipliers:")?;
        for m in &self.multipliers {
            write!(f, " {:.4}{:+.4}i", m.re, m.im)?;
        }
        writeln!(f)?;
        writeln!(
            f,
            "largest |multiplier| {:.4}: {}",
            self.max_multiplier,
            if self.stable { "stable" } else { "unstable" }
        )
    }
}
