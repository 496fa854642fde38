//! Targets of an imposed orbit ([`Target`]: a velocity, a step length, a step time, each an
//! extra equation of the solve), and reaching them from an orbit that does not have them: a
//! homotopy in the targets' values. A target far from the orbit's own value is rarely
//! reached by one Newton solve (the gait5 preset's orbit at 0.53 l/s does not converge with
//! its velocity set to 0.55 l/s and five torques free). So the targets are moved from the
//! start orbit's values `v0` toward the wanted `v1` along `v(s) = v0 + s (v1 - v0)`: natural
//! parameter continuation in `s`, a secant predictor on the orbit's unknowns, the solver as
//! corrector, the step in `s` doubled after a success and halved after a failure, down to
//! `min_step`. A solve whose free parameters leave their `bounds` counts as a failure, so
//! the march stops at the bounds' edge, not past it. Where it stops short, `reached` says
//! how far it came and the orbit is the last one solved, with its target values.

use super::{solve_imposed, ImposedError, ImposedWalker};
use crate::imposed::continuation::secant;
use crate::shooting::{Orbit, ShootingOptions, ShootingStop};

/// A target of an imposed orbit: an extra equation `value = given`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    /// The step time, s (the period).
    StepTime,
    /// The step length, in leg lengths: the stance ankle's advance over the step.
    StepLength,
    /// The velocity, leg lengths per s: step length over step time.
    Velocity,
}

impl Target {
    /// The quantity from a step's length (l) and time (s).
    pub(super) fn of(self, length: f64, time: f64) -> f64 {
        match self {
            Target::StepTime => time,
            Target::StepLength => length,
            Target::Velocity => length / time,
        }
    }
}

impl std::str::FromStr for Target {
    type Err = ();
    /// `step_time`, `step_length`, `velocity`.
    fn from_str(s: &str) -> Result<Self, ()> {
        match s {
            "step_time" => Ok(Target::StepTime),
            "step_length" => Ok(Target::StepLength),
            "velocity" => Ok(Target::Velocity),
            _ => Err(()),
        }
    }
}

/// Options of [`march_targets`].
#[derive(Debug, Clone, PartialEq)]
pub struct TargetMarchOptions {
    /// The first step in `s` (the whole way is 1).
    pub step: f64,
    /// Stop when the step falls under this.
    pub min_step: f64,
    /// Orbit solves at most.
    pub budget: usize,
    /// Bounds of the free parameters, in the order of `Orbit::p` (empty: none).
    pub bounds: Vec<(f64, f64)>,
    /// The solver's options.
    pub shooting: ShootingOptions,
}

impl Default for TargetMarchOptions {
    /// The whole way first, down to steps of 1/1024, 200 solves.
    fn default() -> Self {
        TargetMarchOptions {
            step: 1.0,
            min_step: 1.0 / 1024.0,
            budget: 200,
            bounds: Vec::new(),
            shooting: ShootingOptions::default(),
        }
    }
}

/// How a march ended.
#[derive(Debug, Clone, PartialEq)]
pub enum TargetMarchEnd {
    /// The targets were reached.
    Reached,
    /// The step fell under `min_step`: the last solve's stop says why it failed.
    Stuck(String),
    /// The step fell under `min_step`, the last solve taking the free parameter of this index
    /// (into `Orbit::p`) out of its bounds.
    Bounds(usize),
    /// The budget of solves was spent.
    Budget,
}

/// The result of [`march_targets`].
#[derive(Debug, Clone, PartialEq)]
pub struct TargetMarch {
    /// The last orbit solved (the start if none was).
    pub orbit: Orbit,
    /// How far along the way it is, 0..=1.
    pub reached: f64,
    /// Its targets: each target with the value it holds at `orbit`.
    pub targets: Vec<(Target, f64)>,
    /// Orbit solves made.
    pub solves: usize,
    /// How it ended.
    pub end: TargetMarchEnd,
}

/// Move the targets of `model` from their values at `start` (a converged orbit of `model`
/// with no targets) to `targets`, solving the orbit at each step. The model must have as
/// many free parameters as targets or more (its system square or underdetermined). On
/// return the model holds the targets of the last orbit solved.
pub fn march_targets(
    model: &mut ImposedWalker,
    start: &Orbit,
    targets: &[(Target, f64)],
    opts: &TargetMarchOptions,
) -> Result<TargetMarch, ImposedError> {
    let bad = |name, value, reason| ImposedError::InvalidOption {
        name,
        value,
        reason,
    };
    if !(opts.step > 0.0 && opts.step <= 1.0) {
        return Err(bad("step", opts.step, "must lie in (0, 1]"));
    }
    if !(opts.min_step > 0.0 && opts.min_step <= opts.step) {
        return Err(bad("min_step", opts.min_step, "must lie in (0, step]"));
    }
    for &(lo, hi) in &opts.bounds {
        if lo.is_nan() || hi.is_nan() || lo > hi {
            return Err(bad(
                "bounds",
                lo,
                "each lower bound must not exceed its upper one",
            ));
        }
    }
    for &(_, v) in targets {
        if !v.is_finite() {
            return Err(bad("targets", v, "must be finite"));
        }
    }
    let v0: Vec<f64> = targets
        .iter()
        .map(|(t, _)| model.target_value(start, *t))
        .collect::<Result<_, _>>()?;
    let at = |s: f64| -> Vec<(Target, f64)> {
        targets
            .iter()
            .zip(&v0)
            .map(|((t, v1), v0)| (*t, v0 + s * (v1 - v0)))
            .collect()
    };
    let (mut prev, mut last) = (None::<(f64, Orbit)>, (0.0, start.clone()));
    let mut ds = opts.step;
    let mut solves = 0usize;
    let mut why = TargetMarchEnd::Stuck(String::new());
    let end = loop {
        if last.0 >= 1.0 {
            break TargetMarchEnd::Reached;
        }
        if ds < opts.min_step {
            break why;
        }
        if solves >= opts.budget {
            break TargetMarchEnd::Budget;
        }
        let s = (last.0 + ds).min(1.0);
        let guess = match &prev {
            Some((sp, op)) if last.0 > *sp => secant(op, &last.1, (s - last.0) / (last.0 - sp)),
            _ => last.1.clone(),
        };
        model.set_targets(at(s));
        solves += 1;
        match solve_imposed(model, &guess, &opts.shooting) {
            Ok(sol) if sol.converged() && outside(&sol.orbit.p, &opts.bounds).is_some() => {
                why = TargetMarchEnd::Bounds(outside(&sol.orbit.p, &opts.bounds).unwrap_or(0));
                ds *= 0.5;
            }
            Ok(sol) if sol.converged() => {
                prev = Some(std::mem::replace(&mut last, (s, sol.orbit)));
                ds *= 2.0;
            }
            Ok(sol) => {
                why = TargetMarchEnd::Stuck(match sol.stop {
                    ShootingStop::Collapsed { segment } => format!("segment {segment} collapsed"),
                    other => format!("{other:?}"),
                });
                ds *= 0.5;
            }
            Err(e) => {
                why = TargetMarchEnd::Stuck(e.to_string());
                ds *= 0.5;
            }
        }
    };
    let reached = at(last.0);
    model.set_targets(reached.clone());
    Ok(TargetMarch {
        orbit: last.1,
        reached: last.0,
        targets: reached,
        solves,
        end,
    })
}

/// The first parameter outside its bounds, if any (no bounds: none).
fn outside(p: &[f64], bounds: &[(f64, f64)]) -> Option<usize> {
    p.iter()
        .zip(bounds)
        .position(|(v, (lo, hi))| !(*lo..=*hi).contains(v))
}
