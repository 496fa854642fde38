//! What `biped reproduce` computes besides the library's study, for the report's reasoning:
//! the heel-strike sectors (why gaits 1-3 are rare here) and the gait-5 velocity march (is
//! there a gait 5 at the paper's velocity). Each is computed in the run that writes the
//! report, so every number the report's prose gives comes from here.

use std::path::Path;

use biped_model::Walker;
use contact_phases::heel_strike::{sweep, ConfigSectors, Outcome, SweepSpec};
use serde_json::Value;

use crate::gait_cmd::{gait, GaitArgs};
use crate::heel_strike_cmd::{by_ankle_and_pitch, mode_name};
use crate::plot::heel_sectors::sector_picture;
use crate::{load_params, wln, Source, UserError};

/// The heel-strike sweep of the seven-link walker (MODEL.md's, M = 10 kg): phase D, swing
/// heel on the ground, every heel-velocity direction, [`SweepSpec::standard`].
pub(crate) struct HeelEvidence {
    /// The sectors of every (step, pitch, arriving ankle).
    pub res: Vec<ConfigSectors>,
    /// Step lengths swept, l.
    pub steps: Vec<f64>,
}

/// Sweep, and draw `heel_sectors.png` / `.svg` into `out`.
pub(crate) fn heel_evidence(out: &Path) -> Result<HeelEvidence, UserError> {
    let walker = Walker::new(load_params(&Source::Preset("seven-link".into()))?)
        .map_err(|e| UserError(e.to_string()))?;
    let spec = SweepSpec::standard();
    let res = sweep(&walker, &spec).map_err(|e| UserError(e.to_string()))?;
    sector_picture(&res, &out.join("heel_sectors"))?;
    Ok(HeelEvidence {
        res,
        steps: spec.steps,
    })
}

impl HeelEvidence {
    /// One line per arriving ankle and foot pitch: at how many steps a descending heel
    /// direction gives F H, and how wide that sector is (smallest and widest, degrees).
    pub(crate) fn lines(&self) -> String {
        let mut out = String::new();
        for (ankle, pitch, rows) in by_ankle_and_pitch(&self.res) {
            let with: Vec<(f64, f64)> = rows
                .iter()
                .map(|r| (r.pose.config.step, r.descending_width(Outcome::FH)))
                .filter(|(_, w)| *w > 0.0)
                .collect();
            let detail = match (with.first(), with.last()) {
                (Some(first), Some(last)) => {
                    let (lo, hi) = with.iter().fold((f64::INFINITY, 0.0f64), |(a, b), (_, w)| {
                        (a.min(*w), b.max(*w))
                    });
                    format!(
                        ", steps {:.2}-{:.2} l, {lo:.3} to {hi:.3} degrees wide",
                        first.0, last.0
                    )
                }
                _ => String::new(),
            };
            wln!(
                out,
                "- {} arriving ankle, foot pitch {pitch:+.2} rad: F H at {} of {} steps{detail}",
                mode_name(ankle),
                with.len(),
                rows.len()
            );
        }
        out
    }

    /// Poses swept (steps x pitches).
    pub(crate) fn poses(&self) -> usize {
        self.res.len() / 2
    }
}

/// The gait-5 velocity march: the sequence the `gait5` preset walks, imposed, its velocity
/// moved toward `target` with the torques of its labels free within the survey's bounds.
pub(crate) struct VelocityMarch {
    /// The sequence imposed.
    pub sequence: String,
    /// The target, l/s.
    pub target: f64,
    /// The bounds of each torque, N m (+/-).
    pub bound: f64,
    /// The `--free` arguments.
    free: Vec<String>,
    /// `biped gait`'s JSON answer.
    pub answer: Value,
}

/// Run the march (`biped gait --preset gait5 --sequence S --free .. --target velocity=V`).
pub(crate) fn velocity_march(
    sequence: &str,
    mass: f64,
    target: f64,
) -> Result<VelocityMarch, UserError> {
    let bound = 10.0 * mass / 10.0;
    let free: Vec<String> = ["b", "d", "e", "i", "j"]
        .iter()
        .map(|l| format!("hip_torque.{l}={}:{bound}", -bound))
        .collect();
    let args = GaitArgs::imposed(
        "gait5",
        sequence,
        free.clone(),
        vec![format!("velocity={target}")],
    );
    let (text, _) = gait(&args)?;
    let answer: Value = serde_json::from_str(&text).map_err(|e| UserError(e.to_string()))?;
    Ok(VelocityMarch {
        sequence: sequence.to_string(),
        target,
        bound,
        free,
        answer,
    })
}

impl VelocityMarch {
    /// The command that reproduces it.
    pub(crate) fn command(&self) -> String {
        format!(
            "biped gait --preset gait5 --sequence \"{}\" --free {} --target velocity={} --json",
            self.sequence,
            self.free.join(","),
            self.target
        )
    }

    /// Whether an admissible orbit at the target was found.
    pub(crate) fn admissible(&self) -> bool {
        self.answer["converged"] == Value::Bool(true)
            && self.answer["margin"].as_f64().is_some_and(|m| m > 0.0)
    }

    /// Short: what the march reached.
    pub(crate) fn short(&self) -> String {
        let a = &self.answer;
        if a["converged"] == Value::Bool(true) {
            return format!(
                "orbit at v = {:.4} l/s, margin {:.4} ({}), specific resistance {}",
                a["velocity"].as_f64().unwrap_or(f64::NAN),
                a["margin"].as_f64().unwrap_or(f64::NAN),
                a["binding"].as_str().unwrap_or("-"),
                a["specific_resistance"]
                    .as_f64()
                    .map_or("-".into(), |s| format!("{s:.4}"))
            );
        }
        let r = &a["reached"];
        match r["targets"]["velocity"].as_f64() {
            Some(v) => format!(
                "not reached: the march stopped at v = {v:.4} l/s (margin {:.2e} at {})",
                r["margin"].as_f64().unwrap_or(f64::NAN),
                r["binding"].as_str().unwrap_or("-")
            ),
            None => "no orbit to start the march from".into(),
        }
    }

    /// Why it stopped (the solver's reason), if it did.
    pub(crate) fn reason(&self) -> Option<&str> {
        self.answer["reason"].as_str()
    }
}
