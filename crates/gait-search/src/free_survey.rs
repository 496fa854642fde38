//! A survey of one of the paper's gaits in the free engine (issue 13, item 3), for the
//! variants that the imposed-sequence solver cannot impose: the compliant heel pad of
//! MODEL.md 6b variant 5, whose touchdown is a continuous phase of its own, not an impact of
//! a sequence.
//!
//! The free engine decides the sequence itself (contacts released by the sign of their force
//! and impulse, the pad's force by its law), so a survey here asks: from deterministic
//! perturbations of a start, does the engine's own step walk the gait, and does a fixed point
//! of that gait exist?
//!
//! 1. **Flows.** Flow 0 is the start unperturbed; flow `k > 0` perturbs the hip torques of
//!    the gait's phases (`+/- torque_spread * M / 10 kg`), then the section coordinates (the
//!    angles by `+/- angle_spread`, the rates by a factor `1 +/- rate_spread`; the trailing
//!    ankle's memory entries are kept), from the same seeded generator as the imposed survey
//!    ([`super::imposed::survey`]), in the same order. Each flow is one free step.
//! 2. **Followed.** A flow follows the gait if its step completes and the engine classifies it
//!    as the gait ([`contact_phases::GaitClass`]: its paper labels in the gait's order); it
//!    follows it *exactly* if no unlabelled configuration lasted over the chatter threshold
//!    (the presets' gait 5 has an unlabelled heel rock at the start of the step, so it is
//!    gait 5 but not exactly). The steps' classified sequences (or where they failed) are
//!    counted, most frequent first: that is what the engine does instead.
//! 3. **Fixed point.** From the end of each following flow (up to `candidates` of them, in
//!    the order tried), Newton on the step map ([`WalkerMap`], the section of that end) with
//!    the flow's torques held; the first converged fixed point whose own step is still
//!    classified as the gait is the result (exactly or not, as it says), with its Floquet multipliers, velocity, step length and specific
//!    resistance.
//!
//! There is no admissibility margin: the free engine's contacts are admissible by
//! construction (a contact that would pull is released), though it lets a swing foot scuff
//! under the ground as MODEL.md 6 allows (the step record reports the depth). What it shows
//! is bounded by what it searched (the options are in the result's caller); finding nothing
//! is not a proof.

use contact_phases::section::{has_memory, section_from_state, section_names};
use contact_phases::{ContactKind, PhaseError, Simulator, WalkerConfig};

use crate::imposed::survey::Rng;
use crate::newton::{find_fixed_point, NewtonOptions};
use crate::params::ParamError;
use crate::{WalkerMap, WalkerMapOptions};

/// Why [`free_survey`] could not run (a walker that falls is an outcome, not an error).
#[derive(Debug, thiserror::Error)]
pub enum FreeSurveyError {
    /// The configuration cannot be simulated.
    #[error(transparent)]
    Phase(#[from] PhaseError),
    /// A torque letter names no hip-torque field.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// An option out of its domain.
    #[error("free survey option `{name}` = {value}: {reason}")]
    InvalidOption {
        /// The option.
        name: &'static str,
        /// Its value.
        value: f64,
        /// Why it is refused.
        reason: &'static str,
    },
}

/// Options of [`free_survey`].
#[derive(Debug, Clone, PartialEq)]
pub struct FreeSurveyOptions {
    /// Flows tried (the first unperturbed).
    pub flows: usize,
    /// Seed of the perturbations.
    pub seed: u64,
    /// Each torque is perturbed within `+/- torque_spread * M / 10 kg`, N m.
    pub torque_spread: f64,
    /// Each section angle is perturbed within `+/- angle_spread`, rad.
    pub angle_spread: f64,
    /// Each section rate is scaled by `1 + u rate_spread`, `u` in `[-1, 1]`.
    pub rate_spread: f64,
    /// Following flows handed to Newton, at most.
    pub candidates: usize,
    /// Newton's options.
    pub newton: NewtonOptions,
}

impl Default for FreeSurveyOptions {
    /// 16 flows, seed 1, a third of the imposed survey's spreads (+/- 1 N m per 10 kg,
    /// +/- 0.01 rad, +/- 10%: the free engine must walk the gait from the start itself, and at
    /// the imposed survey's spreads most flows from the `gait5` preset fall in their first
    /// phase); 3 candidates; Newton's defaults.
    fn default() -> Self {
        FreeSurveyOptions {
            flows: 16,
            seed: 1,
            torque_spread: 1.0,
            angle_spread: 0.01,
            rate_spread: 0.1,
            candidates: 3,
            newton: NewtonOptions::default(),
        }
    }
}

/// A fixed point of the gait found by [`free_survey`].
#[derive(Debug, Clone, PartialEq)]
pub struct FreeOrbit {
    /// Its section's trailing contact and its section state.
    pub trailing: ContactKind,
    /// See `trailing`.
    pub z: Vec<f64>,
    /// The hip torques of the gait's phases (the flow's), in the order of the survey's
    /// `letters`.
    pub torques: Vec<f64>,
    /// The raw label sequence of its step, and whether it is the gait exactly.
    pub sequence: String,
    /// See `sequence`.
    pub exact: bool,
    /// Floquet multipliers `(re, im)` and whether all lie inside the unit circle.
    pub multipliers: Vec<(f64, f64)>,
    /// See `multipliers`.
    pub stable: bool,
    /// Leg lengths per second, leg lengths, and eq. (16)'s specific resistance.
    pub velocity: f64,
    /// See `velocity`.
    pub step_length: f64,
    /// See `velocity`.
    pub specific_resistance: Option<f64>,
}

/// What [`free_survey`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct FreeSurvey {
    /// Flows tried, how many followed the gait, and how many of those exactly.
    pub flows: usize,
    /// See `flows`.
    pub followed: usize,
    /// See `flows`.
    pub exact: usize,
    /// What the flows' steps did: the classified label sequence of a completed step, or the
    /// sequence up to the failure and the failure's kind (`B C -> fall`); with how many flows
    /// did so, most frequent first (ties in the order first met).
    pub outcomes: Vec<(String, usize)>,
    /// Newton solves tried.
    pub solves: usize,
    /// The first fixed point of the gait.
    pub orbit: Option<FreeOrbit>,
    /// Why the last solve that gave no fixed point of the gait stopped (when none did).
    pub last_stop: Option<String>,
}

/// Survey the paper's gait `gait` (1..5) in the free engine from the start of `cfg` (its
/// `[start]`), with the hip torques of the phase labels `letters` (lower case, e.g. `b`,
/// `d`) starting at `p0`; see the module docs. Errors only for a configuration that cannot
/// be simulated at all, a torque letter with no field, or a spread that is negative or not
/// finite.
pub fn free_survey(
    cfg: &WalkerConfig,
    gait: u8,
    letters: &[char],
    p0: &[f64],
    opts: &FreeSurveyOptions,
) -> Result<FreeSurvey, FreeSurveyError> {
    for (name, value) in [
        ("torque_spread", opts.torque_spread),
        ("angle_spread", opts.angle_spread),
        ("rate_spread", opts.rate_spread),
    ] {
        if !(value.is_finite() && value >= 0.0) {
            return Err(FreeSurveyError::InvalidOption {
                name,
                value,
                reason: "must be finite and non-negative",
            });
        }
    }
    if letters.len() != p0.len() {
        return Err(FreeSurveyError::InvalidOption {
            name: "p0",
            value: p0.len() as f64,
            reason: "needs one torque per letter",
        });
    }
    cfg.validate()?;
    let trailing = cfg.start.trailing;
    let z0 = cfg.start.z.clone();
    let memory = has_memory(trailing, z0.len());
    let names = section_names(trailing, memory);
    let mass = cfg.walker.total_mass;
    let mut rng = Rng::new(opts.seed);
    let mut outcomes: Vec<(String, usize)> = Vec::new();
    let mut count = |why: String| match outcomes.iter_mut().find(|(w, _)| *w == why) {
        Some((_, n)) => *n += 1,
        None => outcomes.push((why, 1)),
    };
    // The following flows: their configuration, torques and the section state their step
    // ended at.
    let mut following: Vec<(WalkerConfig, Vec<f64>, ContactKind, Vec<f64>)> = Vec::new();
    let mut exact = 0;
    for k in 0..opts.flows {
        let mut p = p0.to_vec();
        let mut z = z0.clone();
        if k > 0 {
            for v in &mut p {
                *v += opts.torque_spread * mass / 10.0 * rng.sym();
            }
            for (v, name) in z.iter_mut().zip(&names) {
                if name.starts_with("dtheta") {
                    *v *= 1.0 + opts.rate_spread * rng.sym();
                } else if name.starts_with("theta") {
                    *v += opts.angle_spread * rng.sym();
                }
            }
        }
        let mut fc = cfg.clone();
        for (l, &v) in letters.iter().zip(&p) {
            crate::params::set(&mut fc, &format!("hip_torque.{l}"), v)?;
        }
        let sim = Simulator::new(fc.clone())?;
        let start = match sim.state_from_section(trailing, &z) {
            Ok(s) => s,
            Err(e) => {
                count(format!("no start: {e}"));
                continue;
            }
        };
        let (rec, end) = match sim.step(&start) {
            Ok(r) => r,
            Err(e) => {
                count(format!("error: {e}"));
                continue;
            }
        };
        let seq = if rec.gait.sequence.is_empty() {
            "(no paper label)"
        } else {
            rec.gait.sequence.as_str()
        };
        match (&rec.failure, end) {
            (None, Some(end)) => {
                count(seq.to_string());
                if rec.gait.gait == Some(gait) {
                    exact += usize::from(rec.gait.exact);
                    let (tr, ze) = section_from_state(sim.walker(), &end);
                    following.push((fc, p, tr, ze));
                }
            }
            (Some(f), _) => count(format!("{seq} -> {}", f.kind.name())),
            (None, None) => count(format!("{seq} -> no end state")),
        }
    }
    // Most frequent first; the sort is stable, so ties keep the order first met.
    outcomes.sort_by_key(|s| std::cmp::Reverse(s.1));
    let mut out = FreeSurvey {
        flows: opts.flows,
        followed: following.len(),
        exact,
        outcomes,
        solves: 0,
        orbit: None,
        last_stop: None,
    };
    for (fc, p, tr, ze) in following.into_iter().take(opts.candidates) {
        out.solves += 1;
        let memory = has_memory(tr, ze.len());
        let map_opts = WalkerMapOptions {
            trailing: Some(tr),
            memory: Some(memory),
            ..WalkerMapOptions::default()
        };
        let map = match WalkerMap::with_options(fc, map_opts) {
            Ok(m) => m,
            Err(e) => {
                out.last_stop = Some(e.to_string());
                continue;
            }
        };
        let fp = match find_fixed_point(&map, &ze, &opts.newton) {
            Ok(fp) => fp,
            Err(e) => {
                out.last_stop = Some(e.to_string());
                continue;
            }
        };
        let Some(rec) = fp.step.record.as_ref() else {
            out.last_stop = Some("the fixed point's step has no record".into());
            continue;
        };
        if rec.gait.gait != Some(gait) {
            out.last_stop = Some(format!(
                "the fixed point walks {} (gait {})",
                rec.gait.sequence, rec.gait.name
            ));
            continue;
        }
        let (multipliers, stable) = match fp.floquet() {
            Ok(f) => (
                f.multipliers.iter().map(|m| (m.re, m.im)).collect(),
                f.stable,
            ),
            Err(e) => {
                out.last_stop = Some(e.to_string());
                continue;
            }
        };
        out.orbit = Some(FreeOrbit {
            trailing: tr,
            z: fp.z.clone(),
            torques: p,
            sequence: rec.sequence.clone(),
            exact: rec.gait.exact,
            multipliers,
            stable,
            velocity: fp.step.step_length / fp.step.step_time,
            step_length: fp.step.step_length,
            specific_resistance: rec.specific_resistance,
        });
        break;
    }
    Ok(out)
}
