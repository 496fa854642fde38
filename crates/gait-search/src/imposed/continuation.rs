//! Continuation of an imposed-sequence orbit along a configuration path, with its margin
//! monitored (issue 12, item 6): the orbit is followed in steps of the parameter (a secant
//! predictor on the orbit's unknowns, the solver as corrector, the step halved when it fails),
//! and where the admissibility margin changes sign between two points the crossing is located
//! by bisection. That point is a gait boundary: the binding constraint there is the one that
//! reaches zero, e.g. where gait 1's trailing heel force in H first reaches zero before
//! foot-strike (gait 1 turning into gait 2). Where instead a segment's duration shrinks to
//! nothing, the sequence itself ends there (two of its events meet), and the branch says
//! which segment.

use contact_phases::sequence::SequenceSpec;
use contact_phases::{PaperLabel, PhaseError, Simulator, WalkerConfig};

use super::{solve_imposed, ImposedWalker, MarginEntry, MarginOptions};
use crate::params::{get, set_with_ties, ParamError, Tie};
use crate::shooting::{Orbit, ShootingOptions, ShootingStop};

/// What to continue along, and how far.
#[derive(Debug, Clone, PartialEq)]
pub struct MarginContinuationSpec {
    /// The configuration path (`ankle.k_a`, `hip_torque.b`, `walker.slope`, ...).
    pub param: String,
    /// Paths tied to it.
    pub ties: Vec<Tie>,
    /// The end value.
    pub to: f64,
    /// The first step (its sign is taken toward `to`).
    pub step: f64,
    /// The smallest step, and the bisection's tolerance on the crossing.
    pub min_step: f64,
    /// Points at most.
    pub max_points: usize,
    /// The solver's options.
    pub shooting: ShootingOptions,
    /// The margin's options.
    pub margin: MarginOptions,
}

/// One point of a branch.
#[derive(Debug, Clone, PartialEq)]
pub struct MarginPoint {
    /// The parameter's value.
    pub value: f64,
    /// The orbit.
    pub orbit: Orbit,
    /// Its margin and binding constraint.
    pub margin: f64,
    /// The binding constraint.
    pub binding: MarginEntry,
}

/// How a branch ended.
#[derive(Debug, Clone, PartialEq)]
pub enum MarginBranchEnd {
    /// `to` was reached.
    Reached,
    /// The margin changed sign: a gait boundary, located to `min_step`.
    Boundary {
        /// The parameter's value at the crossing.
        value: f64,
        /// The constraint that reaches zero there (the binding one on the far side).
        binding: MarginEntry,
    },
    /// The orbit could not be followed past `value` (the step fell under `min_step`).
    Stuck {
        /// The last value solved.
        value: f64,
    },
    /// Past `value` a segment of the sequence shrinks to nothing (its two transitions meet):
    /// a boundary of the sequence itself.
    Collapsed {
        /// The last value solved.
        value: f64,
        /// The segment (0-based) that vanishes.
        segment: usize,
    },
    /// `max_points` were computed.
    MaxPoints,
}

/// A branch of imposed orbits.
#[derive(Debug, Clone, PartialEq)]
pub struct MarginBranch {
    /// The points, from the start.
    pub points: Vec<MarginPoint>,
    /// How it ended.
    pub end: MarginBranchEnd,
}

/// Why a continuation could not start.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MarginContinuationError {
    /// The parameter path or a tie.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// The configuration at the start.
    #[error(transparent)]
    Phase(#[from] PhaseError),
    /// The start orbit does not solve.
    #[error("the start orbit does not solve")]
    Start,
    /// A step that is not positive and finite.
    #[error("invalid step {0}: must be positive and finite")]
    Step(f64),
}

/// Solve the sequence at `value` from `guess`: the orbit and its margin, or the segment that
/// collapsed (`Err(Some(k))`), or another failure (`Err(None)`).
fn solve_at(
    config: &WalkerConfig,
    spec: &SequenceSpec,
    free: &[PaperLabel],
    cs: &MarginContinuationSpec,
    value: f64,
    guess: &Orbit,
) -> Result<MarginPoint, Option<usize>> {
    let mut cfg = config.clone();
    set_with_ties(&mut cfg, &[(cs.param.clone(), value)], &cs.ties).map_err(|_| None)?;
    let sim = Simulator::new(cfg).map_err(|_| None)?;
    let mut model = ImposedWalker::new(sim, spec.clone(), free.to_vec());
    let sol = solve_imposed(&mut model, guess, &cs.shooting).map_err(|_| None)?;
    match sol.stop {
        ShootingStop::Converged => {}
        ShootingStop::Collapsed { segment } => return Err(Some(segment)),
        _ => return Err(None),
    }
    let m = model.margins(&sol.orbit, &cs.margin).map_err(|_| None)?;
    Ok(MarginPoint {
        value,
        orbit: sol.orbit,
        margin: m.margin,
        binding: m.binding,
    })
}

/// A guess at `value` by the secant through the last two points (or the last point).
fn predict(points: &[MarginPoint], value: f64) -> Orbit {
    let last = &points[points.len() - 1];
    if points.len() < 2 {
        return last.orbit.clone();
    }
    let prev = &points[points.len() - 2];
    let dv = last.value - prev.value;
    if dv == 0.0 {
        return last.orbit.clone();
    }
    secant(&prev.orbit, &last.orbit, (value - last.value) / dv)
}

/// The secant through `prev` and `last`, `s` of their difference beyond `last`: every unknown
/// extrapolated, the durations kept above half of `last`'s.
pub(super) fn secant(prev: &Orbit, last: &Orbit, s: f64) -> Orbit {
    let lerp = |a: f64, b: f64| b + s * (b - a);
    let mut o = last.clone();
    for (xo, (xa, xb)) in o.x.iter_mut().zip(prev.x.iter().zip(&last.x)) {
        for (v, (a, b)) in xo.iter_mut().zip(xa.iter().zip(xb)) {
            *v = lerp(*a, *b);
        }
    }
    for (t, (a, b)) in o.t.iter_mut().zip(prev.t.iter().zip(&last.t)) {
        *t = lerp(*a, *b).max(0.5 * b);
    }
    for (p, (a, b)) in o.p.iter_mut().zip(prev.p.iter().zip(&last.p)) {
        *p = lerp(*a, *b);
    }
    o
}

/// Follow the orbit of `spec` (free torques `free`) from `start` (an orbit at the
/// configuration's own value of `cs.param`) toward `cs.to`, stopping where the margin changes
/// sign.
pub fn continue_margin(
    config: &WalkerConfig,
    spec: &SequenceSpec,
    free: &[PaperLabel],
    start: &Orbit,
    cs: &MarginContinuationSpec,
) -> Result<MarginBranch, MarginContinuationError> {
    if !(cs.step.is_finite() && cs.step > 0.0 && cs.min_step > 0.0 && cs.min_step <= cs.step) {
        return Err(MarginContinuationError::Step(cs.step));
    }
    let v0 = get(config, &cs.param)?;
    Simulator::new(config.clone())?;
    let first =
        solve_at(config, spec, free, cs, v0, start).map_err(|_| MarginContinuationError::Start)?;
    let mut points = vec![first];
    let dir = if cs.to >= v0 { 1.0 } else { -1.0 };
    let mut step = cs.step;
    loop {
        let last = &points[points.len() - 1];
        if (cs.to - last.value) * dir <= 0.0 {
            return Ok(MarginBranch {
                points,
                end: MarginBranchEnd::Reached,
            });
        }
        if points.len() >= cs.max_points {
            return Ok(MarginBranch {
                points,
                end: MarginBranchEnd::MaxPoints,
            });
        }
        let mut value = last.value + dir * step;
        if (value - cs.to) * dir > 0.0 {
            value = cs.to;
        }
        let guess = predict(&points, value);
        let next = match solve_at(config, spec, free, cs, value, &guess) {
            Ok(p) => p,
            Err(collapsed) => {
                step *= 0.5;
                if step < cs.min_step {
                    let value = points[points.len() - 1].value;
                    let end = match collapsed {
                        Some(segment) => MarginBranchEnd::Collapsed { value, segment },
                        None => MarginBranchEnd::Stuck { value },
                    };
                    return Ok(MarginBranch { points, end });
                }
                continue;
            }
        };
        let crossed = (next.margin > 0.0) != (last.margin > 0.0);
        if crossed {
            // Bisect between the last point and this one.
            let (mut a, mut b) = (last.clone(), next.clone());
            while (b.value - a.value).abs() > cs.min_step {
                let mid = 0.5 * (a.value + b.value);
                let Ok(m) = solve_at(config, spec, free, cs, mid, &a.orbit) else {
                    break;
                };
                if (m.margin > 0.0) == (a.margin > 0.0) {
                    a = m;
                } else {
                    b = m;
                }
            }
            let binding = if b.margin <= 0.0 {
                b.binding
            } else {
                a.binding
            };
            let value = 0.5 * (a.value + b.value);
            points.push(a);
            points.push(b);
            return Ok(MarginBranch {
                points,
                end: MarginBranchEnd::Boundary { value, binding },
            });
        }
        points.push(next);
        step = (step * 1.5).min(cs.step * 4.0);
    }
}
