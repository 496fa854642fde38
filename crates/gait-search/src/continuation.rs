//! Natural-parameter continuation of a fixed point along one configuration field (with ties),
//! e.g. `ankle.k_a` from 10 to 70 with `ankle.k_b = 1.8 * ankle.k_a` (paper section 4.1).
//!
//! The step map at each parameter value comes from the spec's [`MapFactory`]: the general
//! engine's foot-strike map ([`crate::WalkerMapOptions`], the default), the compass gait's
//! reduced path ([`crate::CompassMapOptions`]), or any other.
//!
//! From a converged point `(p_k, z_k)` the next parameter is `p_k + h` (towards the target);
//! the secant predictor `z = z_k + (z_k - z_{k-1}) (p - p_k) / (p_k - p_{k-1})` (the previous
//! point alone at the start) seeds Newton shooting at fixed `p` ([`crate::find_fixed_point`]).
//! Step control: a corrector that converges in at most 3 iterations grows `h` by 1.5 (up to
//! `max_step`); a failed one halves it. Below `min_step` the branch ends, with the reason:
//! a fold (a real multiplier of the last point near +1: `I - dP/dz` turns singular, the branch
//! turns back), the step map leaving its section or failing (an event-order boundary, a gait
//! change the section cannot follow: the map has a kink or ends there), or simply no
//! convergence. Gait changes that the map can follow (the label sequence changes, the section
//! does not) are recorded and the branch goes on.

use contact_phases::WalkerConfig;
use serde::Serialize;

use crate::factory::{BuildError, MapFactory};
use crate::floquet::Multiplier;
use crate::foot_strike_map::WalkerMapOptions;
use crate::newton::{find_fixed_point, FixedPoint, NewtonError, NewtonOptions};
use crate::params::{get, set_with_ties, ParamError, Tie};

/// What to continue, and with which step map (`F`: a [`MapFactory`], by default the general
/// engine's foot-strike map with these options).
#[derive(Debug, Clone, PartialEq)]
pub struct ContinuationSpec<F = WalkerMapOptions> {
    /// The field varied (a path, see [`crate::params`]).
    pub param: String,
    /// Fields tied to it (or to others), applied after each change.
    pub ties: Vec<Tie>,
    /// The value to reach.
    pub to: f64,
    /// First parameter step `|h|`.
    pub step: f64,
    /// Smallest step before giving up.
    pub min_step: f64,
    /// Largest step.
    pub max_step: f64,
    /// Most points on the branch.
    pub max_points: usize,
    /// Newton options of the corrector.
    pub newton: NewtonOptions,
    /// How the step map of each configuration is built (for [`WalkerMapOptions`]: its
    /// tolerances and section).
    pub map: F,
}

impl<F> ContinuationSpec<F> {
    /// The same specification with another step map.
    pub fn with_map<G>(&self, map: G) -> ContinuationSpec<G> {
        ContinuationSpec {
            param: self.param.clone(),
            ties: self.ties.clone(),
            to: self.to,
            step: self.step,
            min_step: self.min_step,
            max_step: self.max_step,
            max_points: self.max_points,
            newton: self.newton,
            map,
        }
    }
}

/// One point of a branch.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BranchPoint {
    /// Parameter value.
    pub p: f64,
    /// The fixed point.
    pub z: Vec<f64>,
    /// Floquet multipliers, by modulus descending.
    pub multipliers: Vec<Multiplier>,
    /// Largest multiplier modulus.
    pub max_multiplier: f64,
    /// All multipliers inside the unit circle.
    pub stable: bool,
    /// Gait label (`1`..`5` or `other`).
    pub gait: String,
    /// The raw phase sequence.
    pub sequence: String,
    /// Step length, leg lengths.
    pub step_length: f64,
    /// Step time, s.
    pub step_time: f64,
    /// Velocity, leg lengths per second.
    pub velocity: f64,
    /// Specific resistance.
    pub specific_resistance: Option<f64>,
    /// Newton iterations of the corrector.
    pub iterations: usize,
}

/// Why a branch ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "end", rename_all = "kebab-case")]
pub enum BranchEnd {
    /// The target value was reached.
    Reached,
    /// A fold: the last point has a real multiplier near +1.
    Fold {
        /// Where.
        p: f64,
        /// The multiplier.
        multiplier: f64,
    },
    /// The corrector failed for every step down to `min_step`, with this last reason.
    Stuck {
        /// The last parameter reached.
        p: f64,
        /// The corrector's last failure.
        reason: String,
    },
    /// `max_points` points computed.
    MaxPoints,
}

/// A continued branch.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Branch {
    /// The field varied.
    pub param: String,
    /// The points, in order.
    pub points: Vec<BranchPoint>,
    /// Gait changes along the branch: `(p of the first point with the new gait, from, to)`.
    pub gait_changes: Vec<(f64, String, String)>,
    /// Why it ended.
    pub end: BranchEnd,
}

/// Why a branch could not start.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ContinuationError {
    /// A parameter path or tie is wrong, or the configuration invalid.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// The parameter steps are not `0 < min_step <= max_step` (all finite).
    #[error(
        "invalid continuation: steps must satisfy 0 < min_step ({min_step}) <= max_step ({max_step}), step = {step}"
    )]
    Steps {
        /// The first step.
        step: f64,
        /// The smallest step.
        min_step: f64,
        /// The largest step.
        max_step: f64,
    },
    /// The target is not finite, or `max_points` is 0.
    #[error("invalid continuation: target and max_points")]
    Target {
        /// The value to reach.
        to: f64,
        /// Most points on the branch.
        max_points: usize,
    },
    /// No fixed point at the start.
    #[error("no fixed point at the start: {0}")]
    Start(NewtonError),
    /// The step map of the start configuration cannot be built.
    #[error(transparent)]
    Walker(#[from] BuildError),
}

/// Why no fixed point was found at one configuration ([`solve_at`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolveError {
    /// The configuration at this parameter value is invalid.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// Its step map cannot be built.
    #[error(transparent)]
    Build(#[from] BuildError),
    /// Newton did not converge.
    #[error(transparent)]
    Newton(#[from] NewtonError),
}

/// The configuration at parameter value `p` (ties applied).
pub fn config_at(
    base: &WalkerConfig,
    param: &str,
    ties: &[Tie],
    p: f64,
) -> Result<WalkerConfig, ParamError> {
    let mut c = base.clone();
    set_with_ties(&mut c, &[(param.to_string(), p)], ties)?;
    Ok(c)
}

/// Solve for the fixed point of `config` (its map built by `factory`) from `guess`.
pub fn solve_at<F: MapFactory>(
    config: &WalkerConfig,
    guess: &[f64],
    factory: &F,
    newton: &NewtonOptions,
) -> Result<FixedPoint, SolveError> {
    let map = factory.build(config)?;
    Ok(find_fixed_point(&map, guess, newton)?)
}

/// A branch point from a converged fixed point.
pub fn branch_point(p: f64, fp: &FixedPoint) -> BranchPoint {
    let fl = fp.floquet().ok();
    let rec = fp.step.record.as_ref();
    BranchPoint {
        p,
        z: fp.z.clone(),
        multipliers: fl
            .as_ref()
            .map(|f| f.multipliers.clone())
            .unwrap_or_default(),
        max_multiplier: fl.as_ref().map_or(f64::NAN, |f| f.dominant_modulus),
        stable: fl.as_ref().is_some_and(|f| f.stable),
        gait: rec.map_or_else(|| "other".into(), |r| r.gait.name.clone()),
        sequence: rec.map(|r| r.sequence.clone()).unwrap_or_default(),
        step_length: fp.step.step_length,
        step_time: fp.step.step_time,
        velocity: fp.step.step_length / fp.step.step_time,
        specific_resistance: rec.and_then(|r| r.specific_resistance),
        iterations: fp.iterations,
    }
}

/// Continue the fixed point near `z0` of `base` along `spec.param`.
pub fn continue_branch<F: MapFactory>(
    base: &WalkerConfig,
    z0: &[f64],
    spec: &ContinuationSpec<F>,
    progress: &dyn Fn(&BranchPoint),
) -> Result<Branch, ContinuationError> {
    let ok = |v: f64| v.is_finite() && v > 0.0;
    if !(ok(spec.step) && ok(spec.min_step) && ok(spec.max_step) && spec.min_step <= spec.max_step)
    {
        return Err(ContinuationError::Steps {
            step: spec.step,
            min_step: spec.min_step,
            max_step: spec.max_step,
        });
    }
    if !spec.to.is_finite() || spec.max_points == 0 {
        return Err(ContinuationError::Target {
            to: spec.to,
            max_points: spec.max_points,
        });
    }
    let p0 = get(base, &spec.param)?;
    let c0 = config_at(base, &spec.param, &spec.ties, p0)?;
    let map = spec.map.build(&c0)?;
    let fp0 = find_fixed_point(&map, z0, &spec.newton).map_err(ContinuationError::Start)?;
    let first = branch_point(p0, &fp0);
    progress(&first);
    // The last point of the branch (there is always one: the start).
    let mut last = first.clone();
    let mut points = vec![first];
    let mut gait_changes = Vec::new();
    let dir = if spec.to >= p0 { 1.0 } else { -1.0 };
    let mut h = spec.step.min(spec.max_step);
    let end = loop {
        if (spec.to - last.p) * dir <= 0.0 {
            break BranchEnd::Reached;
        }
        if points.len() >= spec.max_points {
            break BranchEnd::MaxPoints;
        }
        let mut p = last.p + dir * h;
        if (spec.to - p) * dir < 0.0 {
            p = spec.to;
        }
        let guess: Vec<f64> = match points.len() {
            1 => last.z.clone(),
            k => {
                let prev = &points[k - 2];
                let s = (p - last.p) / (last.p - prev.p);
                last.z
                    .iter()
                    .zip(&prev.z)
                    .map(|(a, b)| a + (a - b) * s)
                    .collect()
            }
        };
        let attempt = config_at(base, &spec.param, &spec.ties, p)
            .map_err(SolveError::from)
            .and_then(|c| solve_at(&c, &guess, &spec.map, &spec.newton));
        match attempt {
            Ok(fp) => {
                let bp = branch_point(p, &fp);
                if bp.gait != last.gait {
                    gait_changes.push((p, last.gait.clone(), bp.gait.clone()));
                }
                if fp.iterations <= 3 {
                    h = (h * 1.5).min(spec.max_step);
                }
                progress(&bp);
                last = bp.clone();
                points.push(bp);
            }
            Err(reason) => {
                h *= 0.5;
                if h < spec.min_step {
                    let fold = last
                        .multipliers
                        .iter()
                        .filter(|m| m.im.abs() < 1e-9)
                        .map(|m| m.re)
                        .fold(f64::NAN, |a: f64, b| {
                            if (b - 1.0).abs() < (a - 1.0).abs() || a.is_nan() {
                                b
                            } else {
                                a
                            }
                        });
                    if (fold - 1.0).abs() < 0.05 {
                        break BranchEnd::Fold {
                            p: last.p,
                            multiplier: fold,
                        };
                    }
                    break BranchEnd::Stuck {
                        p: last.p,
                        reason: reason.to_string(),
                    };
                }
            }
        }
    };
    Ok(Branch {
        param: spec.param.clone(),
        points,
        gait_changes,
        end,
    })
}
