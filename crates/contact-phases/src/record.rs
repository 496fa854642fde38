//! Step records: the phase sequence, events with their impulses, per-step metrics (MODEL.md 7),
//! the energy ledger, failures and the gait classification.

use biped_model::RowId;
use serde::Serialize;

use crate::error::StepError;
use crate::event::EventKind;
use crate::impact::Unilateral;
use crate::label::PhaseLabel;

/// One entry of a step's label sequence: a continuous phase (with a duration) or an impact
/// (duration 0).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PhaseEntry {
    /// Paper label (`A`..`M`) or a descriptive one (`*[Heel,Air,stop]`, `*touchdown(heel1)`).
    pub label: PhaseLabel,
    /// Entry time since the start of the step, s.
    pub t: f64,
    /// Duration, s (0 for impacts).
    pub duration: f64,
    /// Whether this entry is an impact.
    pub impact: bool,
}

impl PhaseEntry {
    /// The paper label, if this entry has one.
    pub fn paper(&self) -> Option<char> {
        self.label.paper().map(|p| p.letter())
    }
}

/// A discrete event of a step.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EventRecord {
    /// Time since the start of the step, s.
    pub t: f64,
    /// What happened, shown `release heel1`, `touchdown toe2`, `knee-release`, `knee-lock`,
    /// `ankle-mode2 foot1`, `arm`, ...
    pub kind: EventKind,
    /// The impact label (`C`, `F`, `G`, `K`, `L`, `M` or descriptive) for impacts.
    pub label: Option<PhaseLabel>,
    /// Impulses of the impact, N s (N m s for joint rows), by constraint row (shown by its
    /// name, `heel2.normal`).
    pub impulses: Vec<(RowId, f64)>,
    /// Constraints released by the impulse rule or the force check right after this event
    /// (shown `heel1`, `knee2`).
    pub released: Vec<Unilateral>,
    /// Change of kinetic energy at the impact, J (<= 0).
    pub energy_change: f64,
}

/// The energy ledger of one step (MODEL.md 7), J. With `E = kinetic + potential + knee spring`:
///
/// `d_kinetic + d_potential + d_spring =
///  w_hip + w_ankle[0] + w_ankle[1] + w_damping + impacts + foot_resets + pad + residual`.
///
/// The ankle springs are booked as the work of their torques (their law has memory and is
/// reset at lift-off).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct Ledger {
    /// Change of kinetic energy.
    pub d_kinetic: f64,
    /// Change of gravitational potential energy.
    pub d_potential: f64,
    /// Change of the knee spring's energy.
    pub d_spring: f64,
    /// Work of the hip torque, `integral tau_h (dtheta2 - dtheta1) dt`.
    pub w_hip: f64,
    /// Work of each ankle law (index 0: the stance leg of this step), `integral tau_a ddelta`.
    pub w_ankle: [f64; 2],
    /// Work of the knee and ankle dampers (<= 0).
    pub w_damping: f64,
    /// Sum of the kinetic-energy changes at impacts (<= 0).
    pub impacts: f64,
    /// Sum of the energy changes of the foot resets at lift-off.
    pub foot_resets: f64,
    /// The heel pad's part (MODEL.md 6b variant 5, `sim.heel_pad`; <= 0 in practice): its
    /// work `integral F . v_heel dt` over the pad phases (dissipation, and the elastic energy
    /// left at the hand-over) plus the energy change of the hand-over's projection onto the
    /// rigid heel contact. 0, and not written, without a pad.
    #[serde(skip_serializing_if = "is_zero")]
    pub pad: f64,
    /// What is left: numerical error (integration, event location, projections).
    pub residual: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

/// Why a step failed (MODEL.md 6). An outcome of the physics, not an error of the program.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum FailureKind {
    /// A leg angle left `[-fall_angle, fall_angle]`.
    Fall,
    /// No ground contact left.
    Running,
    /// Heel-strike with the swing knee still flexed.
    ShankRelease,
    /// The kinetic energy fell below the stop threshold.
    Stopped,
    /// The step took longer than `max_step_time`.
    StepTime,
    /// More events than `max_events` in one step.
    TooManyEvents,
    /// A complementarity violation under the strict setting.
    Complementarity,
    /// The numerics broke down (singular constraints, integrator failure); the detail says how.
    Numerical,
}

impl FailureKind {
    /// The kebab-case name.
    pub fn name(self) -> &'static str {
        match self {
            FailureKind::Fall => "fall",
            FailureKind::Running => "running",
            FailureKind::ShankRelease => "shank-release",
            FailureKind::Stopped => "stopped",
            FailureKind::StepTime => "step-time",
            FailureKind::TooManyEvents => "too-many-events",
            FailureKind::Complementarity => "complementarity",
            FailureKind::Numerical => "numerical",
        }
    }
}

/// A failed step.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Failure {
    /// The kind.
    pub kind: FailureKind,
    /// Time since the start of the step, s.
    pub t: f64,
    /// What exactly (for a `numerical` failure with a source, the source's message).
    pub detail: String,
    /// The error behind a `numerical` failure, if there was one (not serialized: `detail`
    /// carries its text).
    #[serde(skip)]
    pub source: Option<StepError>,
}

/// Contact chatter of one step: contacts made and lost (or lost and made again) within the
/// chatter threshold.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct Chatter {
    /// Number of such episodes.
    pub count: usize,
    /// Their total duration, s.
    pub duration: f64,
}

/// Gait classification of a step (MODEL.md 7).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GaitClass {
    /// 1..5, or `None` for "other".
    pub gait: Option<u8>,
    /// `"1"`..`"5"` or `"other"`.
    pub name: String,
    /// The paper-label sequence compared (chatter and unlabelled configurations left out).
    pub sequence: String,
    /// No unlabelled configuration lasted over the chatter threshold.
    pub exact: bool,
}

/// The five paper gaits' label sequences (paper section 3.3; MODEL.md 7).
pub const GAITS: [&str; 5] = [
    "A B C D F H K",
    "A B C D F H I L",
    "B C D F H I J M",
    "A B C D E G I L",
    "B C D E G I J M",
];

/// The raw sequence of phase entries: every label, space separated (as `biped simulate` prints
/// it, and [`PhaseLabel`]'s `FromStr` reads each back).
pub fn sequence_text(phases: &[PhaseEntry]) -> String {
    let labels: Vec<String> = phases.iter().map(|p| p.label.to_string()).collect();
    labels.join(" ")
}

/// Classify a step from its phase entries (MODEL.md 7). Only paper labels count; unlabelled
/// configurations are left out (and make the match inexact when one lasts `threshold` seconds
/// or more); a labelled continuous phase shorter than `threshold` between two equal labels is
/// chatter (a contact lost and made again) and is left out too; repeats are collapsed and the
/// result compared cyclically with [`GAITS`].
pub fn classify(phases: &[PhaseEntry], threshold: f64) -> GaitClass {
    let mut exact = true;
    let mut labelled: Vec<(char, bool)> = Vec::new(); // (label, short continuous phase)
    for p in phases {
        match p.paper() {
            Some(c) => labelled.push((c, !p.impact && p.duration < threshold)),
            None => {
                if !p.impact && p.duration >= threshold {
                    exact = false;
                }
            }
        }
    }
    let mut seq: Vec<char> = Vec::new();
    for (k, &(c, short)) in labelled.iter().enumerate() {
        let prev = k.checked_sub(1).map(|i| labelled[i].0);
        let next = labelled.get(k + 1).map(|x| x.0);
        if short && prev.is_some() && prev == next {
            continue;
        }
        if seq.last() != Some(&c) {
            seq.push(c);
        }
    }
    while seq.len() > 1 && seq.first() == seq.last() {
        seq.pop();
    }
    let sequence = seq
        .iter()
        .map(|c| c.to_string())
        .collect::<Vec<_>>()
        .join(" ");
    let gait = GAITS.iter().position(|g| {
        let pat: Vec<char> = g.split(' ').filter_map(|s| s.chars().next()).collect();
        pat.len() == seq.len()
            && (0..pat.len()).any(|r| (0..pat.len()).all(|i| seq[(i + r) % pat.len()] == pat[i]))
    });
    let gait = gait.map(|k| k as u8 + 1);
    GaitClass {
        gait,
        name: gait.map_or_else(|| "other".to_string(), |g| g.to_string()),
        sequence,
        exact: exact && gait.is_some(),
    }
}

/// Everything recorded about one step, from one section crossing to the next.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StepRecord {
    /// Index of the step in the simulation (0-based).
    pub index: usize,
    /// Simulation time at the start of the step, s.
    pub t_start: f64,
    /// The label sequence with entry times and durations.
    pub phases: Vec<PhaseEntry>,
    /// The raw sequence: every label, space separated.
    pub sequence: String,
    /// Discrete events with their impulses.
    pub events: Vec<EventRecord>,
    /// Stance-ankle advance over the step, leg lengths (`None` if the step failed).
    pub step_length: Option<f64>,
    /// Duration of the step, s.
    pub step_time: f64,
    /// `step_length / step_time`, leg lengths per second (`None` if the step failed).
    pub velocity: Option<f64>,
    /// `integral |tau_h (dtheta2 - dtheta1)| dt`, J (eq. 16).
    pub e_hip: f64,
    /// Net work of the ankle laws, J (the hatched area of Fig. 9b).
    pub e_ankle: f64,
    /// `(e_hip + e_ankle) / (M g d)`, d the distance walked (paper section 4); `None` if the
    /// step failed or went nowhere.
    pub specific_resistance: Option<f64>,
    /// The energy ledger.
    pub ledger: Ledger,
    /// Energy scale `M g l` of the walker, J (the ledger's tolerance is relative to it).
    pub energy_scale: f64,
    /// Largest `|F_t| / F_n` a contact needed (sampled at the integrator's steps and events).
    pub max_friction_ratio: f64,
    /// Deepest penetration of a swing-foot point under the ground (scuffing), m, >= 0.
    pub max_scuff_depth: f64,
    /// Largest complementarity violation after an impact or release (a released point's
    /// normal velocity, m/s, or acceleration, m/s^2, into the ground), >= 0.
    pub complementarity_violation: f64,
    /// Contact chatter.
    pub chatter: Chatter,
    /// The gait classification.
    pub gait: GaitClass,
    /// Why the step failed, if it did.
    pub failure: Option<Failure>,
    /// The section state reached at the end of the step (see [`crate::section`]).
    pub section: Option<Vec<f64>>,
    /// For [`crate::Simulator::step_to`]: the impact label (`C`, `F`, `G`) of the section
    /// event the step stopped at, before its foot-strike.
    pub stopped_at: Option<PhaseLabel>,
    /// Right-hand-side evaluations spent on the step.
    pub rhs_evals: usize,
}

/// One dense sample of a trajectory.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Sample {
    /// Simulation time, s.
    pub t: f64,
    /// Step index.
    pub step: usize,
    /// Generalized coordinates.
    pub q: Vec<f64>,
    /// Generalized velocities.
    pub qd: Vec<f64>,
    /// Phase label.
    pub label: PhaseLabel,
    /// Contact forces (N) and joint reactions (N m) by constraint row (shown by its name,
    /// `heel1.normal`).
    pub forces: Vec<(RowId, f64)>,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seq(items: &[(&str, f64)]) -> Vec<PhaseEntry> {
        let mut t = 0.0;
        items
            .iter()
            .map(|&(label, d)| {
                let e = PhaseEntry {
                    label: label.parse().unwrap(),
                    t,
                    duration: d.max(0.0),
                    impact: d < 0.0,
                };
                t += d.max(0.0);
                e
            })
            .collect()
    }

    #[test]
    fn the_five_gaits_are_recognised() {
        // Durations: continuous phases 0.1 s, impacts marked by a negative duration.
        let g1 = seq(&[
            ("A", 0.1),
            ("B", 0.1),
            ("C", -1.0),
            ("D", 0.1),
            ("F", -1.0),
            ("H", 0.1),
            ("K", -1.0),
        ]);
        assert_eq!(classify(&g1, 0.01).gait, Some(1));
        let g5 = seq(&[
            ("B", 0.1),
            ("C", -1.0),
            ("D", 0.1),
            ("E", 0.1),
            ("G", -1.0),
            ("I", 0.1),
            ("J", 0.1),
            ("M", -1.0),
        ]);
        let c = classify(&g5, 0.01);
        assert_eq!((c.gait, c.exact), (Some(5), true));
    }

    #[test]
    fn chatter_and_unlabelled_configurations() {
        // A toe lost and made again for 1 ms inside A: folded away.
        let g2 = seq(&[
            ("A", 0.05),
            ("B", 0.001),
            ("A", 0.05),
            ("B", 0.1),
            ("C", -1.0),
            ("D", 0.1),
            ("F", -1.0),
            ("H", 0.1),
            ("I", 0.1),
            ("L", -1.0),
        ]);
        assert_eq!(classify(&g2, 0.01).gait, Some(2));
        // A long unlabelled rocking on the new stance heel: gait 5 pattern, not exact.
        let p = seq(&[
            ("*[Heel,Air,stop]", 0.08),
            ("*touchdown(toe1)", -1.0),
            ("B", 0.002),
            ("C", -1.0),
            ("D", 0.1),
            ("E", 0.1),
            ("G", -1.0),
            ("I", 0.1),
            ("J", 0.1),
            ("M", -1.0),
        ]);
        let c = classify(&p, 0.01);
        assert_eq!((c.gait, c.exact), (Some(5), false));
        // A sequence of no paper gait.
        let o = seq(&[("B", 0.1), ("D", 0.1), ("M", -1.0)]);
        assert_eq!(classify(&o, 0.01).name, "other");
    }
}
