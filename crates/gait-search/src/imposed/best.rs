//! The best admissibility margin over the free parameters (issue 12, item 4): maximise
//! [`ImposedWalker::margins`] over the torques of [`ImposedWalker::free_labels`] and the
//! paths of [`ImposedWalker::free_paths`], within bounds, subject to the periodic
//! boundary-value problem.
//!
//! The margin is a minimum of smooth functions, so it has kinks where the binding constraint
//! changes; a derivative-free pattern search suits it (compass search: Kolda, Lewis and
//! Torczon 2003). From the start, each torque in turn is moved by `+step` and `-step` (clamped
//! to its bounds); a move is kept when the orbit, re-solved with the torques held there (warm
//! started from the best orbit so far), converges and has a larger margin. When no move
//! improves, the step is halved. The search stops when the step falls under `min_step` or the
//! budget of orbit solves is spent. It is deterministic, and every orbit it returns is a
//! converged solution.
//!
//! With targets on the model (a velocity, say), `solved` names one free parameter per target
//! that the orbit solve determines instead of the search: the search moves the others, and an
//! orbit whose solved parameters leave their bounds is not kept.
//!
//! A negative best margin is a numerical certificate, within the bounds and the budget
//! searched and from this start, that no torques make the sequence admissible; not a proof
//! over all torques.

use super::{solve_imposed, ImposedWalker, Margins};
use crate::imposed::MarginOptions;
use crate::shooting::{Orbit, ShootingOptions};

/// Options of [`best_margin`].
#[derive(Debug, Clone, PartialEq)]
pub struct BestMarginOptions {
    /// Bounds of each free parameter, in the order of `Orbit::p` (the torques, N m, then the
    /// paths).
    pub bounds: Vec<(f64, f64)>,
    /// The first step, as a fraction of each bound's width.
    pub step: f64,
    /// Stop when the step (a fraction of the widths) is under this.
    pub min_step: f64,
    /// Orbit solves at most.
    pub budget: usize,
    /// Indices into `Orbit::p` of the parameters the solve determines, one per target of the
    /// model (empty without targets).
    pub solved: Vec<usize>,
    /// The solver's options.
    pub shooting: ShootingOptions,
    /// The margin's options.
    pub margin: MarginOptions,
}

impl BestMarginOptions {
    /// Bounds of `+/- 10 N m * M / 10 kg` around zero for `n` torques (the default of
    /// `biped gait` without `--free`), first step a quarter of the width, 60 solves.
    pub fn default_for(n: usize, total_mass: f64) -> Self {
        let b = 10.0 * total_mass / 10.0;
        BestMarginOptions {
            bounds: vec![(-b, b); n],
            step: 0.25,
            min_step: 1e-3,
            budget: 60,
            solved: Vec::new(),
            shooting: ShootingOptions::default(),
            margin: MarginOptions::default(),
        }
    }
}

/// The result of [`best_margin`].
#[derive(Debug, Clone, PartialEq)]
pub struct BestMargin {
    /// The orbit with the best margin found (its `p` the torques).
    pub orbit: Orbit,
    /// Its margins.
    pub margins: Margins,
    /// The margin at the start.
    pub start_margin: f64,
    /// Orbit solves made.
    pub solves: usize,
    /// Of those, the trial solves that gave no orbit to compare: the solve did not converge, a
    /// solved parameter left its bounds, or the margin could not be evaluated. A search that
    /// stops without progress and with `failed == solves - 1` was blocked by its solves, not
    /// by a flat or maximal margin.
    pub failed: usize,
}

/// Why [`best_margin`] could not start.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BestMarginError {
    /// The bounds do not fit the free torques.
    #[error("{got} bounds given for {want} free torques")]
    Bounds {
        /// Bounds given.
        got: usize,
        /// Free torques.
        want: usize,
    },
    /// The start does not solve with its torques held (or its margin cannot be evaluated,
    /// or a solved parameter leaves its bounds).
    #[error("the start does not solve with its torques held")]
    Start,
    /// A bound whose lower end is above its upper one, or not finite.
    #[error("bound {index}: [{lo}, {hi}] is not a finite interval")]
    Bound {
        /// Its index.
        index: usize,
        /// Its lower end.
        lo: f64,
        /// Its upper end.
        hi: f64,
    },
    /// The solved parameters do not fit the targets: one each, distinct, among the free ones.
    #[error("solved parameters {solved:?} for {targets} targets and {free} free parameters: one distinct free parameter per target is needed")]
    Solved {
        /// The indices given.
        solved: Vec<usize>,
        /// The model's targets.
        targets: usize,
        /// The free parameters.
        free: usize,
    },
}

/// One orbit solve with the torques held at `p`, warm-started from `from`, and its margins.
fn evaluate(
    model: &mut ImposedWalker,
    from: &Orbit,
    p: &[f64],
    opts: &BestMarginOptions,
    solves: &mut usize,
) -> Option<(Orbit, Margins)> {
    *solves += 1;
    let mut guess = from.clone();
    guess.p = p.to_vec();
    model.pin_except(p, &opts.solved);
    let sol = solve_imposed(model, &guess, &opts.shooting);
    model.pin(None);
    let sol = sol.ok().filter(|s| s.converged())?;
    let inside = opts.solved.iter().all(|&k| {
        let (lo, hi) = opts.bounds[k];
        (lo..=hi).contains(&sol.orbit.p[k])
    });
    if !inside {
        return None;
    }
    let m = model.margins(&sol.orbit, &opts.margin).ok()?;
    Some((sol.orbit, m))
}

/// Maximise the margin of `model` over its free torques from `start` (a converged orbit, or
/// a guess the solver converges from).
pub fn best_margin(
    model: &mut ImposedWalker,
    start: &Orbit,
    opts: &BestMarginOptions,
) -> Result<BestMargin, BestMarginError> {
    let n = crate::shooting::Segments::free(model);
    if opts.bounds.len() != n || start.p.len() != n {
        return Err(BestMarginError::Bounds {
            got: opts.bounds.len(),
            want: n,
        });
    }
    if let Some((index, &(lo, hi))) = opts
        .bounds
        .iter()
        .enumerate()
        .find(|(_, (lo, hi))| !(lo.is_finite() && hi.is_finite() && lo <= hi))
    {
        return Err(BestMarginError::Bound { index, lo, hi });
    }
    let targets = model.targets().len();
    let distinct = opts
        .solved
        .iter()
        .enumerate()
        .all(|(i, k)| *k < n && !opts.solved[..i].contains(k));
    if opts.solved.len() != targets || !distinct {
        return Err(BestMarginError::Solved {
            solved: opts.solved.clone(),
            targets,
            free: n,
        });
    }
    let mut solves = 0usize;
    let p0: Vec<f64> = start
        .p
        .iter()
        .zip(&opts.bounds)
        .enumerate()
        .map(|(k, (v, (lo, hi)))| {
            if opts.solved.contains(&k) {
                *v
            } else {
                v.clamp(*lo, *hi)
            }
        })
        .collect();
    let (mut best_orbit, mut best) =
        evaluate(model, start, &p0, opts, &mut solves).ok_or(BestMarginError::Start)?;
    let start_margin = best.margin;
    let mut failed = 0usize;
    let mut step = opts.step;
    while step >= opts.min_step && solves < opts.budget {
        let mut improved = false;
        'coords: for k in (0..n).filter(|k| !opts.solved.contains(k)) {
            for sign in [1.0, -1.0] {
                if solves >= opts.budget {
                    break 'coords;
                }
                let (lo, hi) = opts.bounds[k];
                let mut p = best_orbit.p.clone();
                p[k] = (p[k] + sign * step * (hi - lo)).clamp(lo, hi);
                if p[k] == best_orbit.p[k] {
                    continue;
                }
                match evaluate(model, &best_orbit, &p, opts, &mut solves) {
                    Some((o, m)) if m.margin > best.margin => {
                        best_orbit = o;
                        best = m;
                        improved = true;
                        break 'coords;
                    }
                    Some(_) => {}
                    None => failed += 1,
                }
            }
        }
        if !improved {
            step *= 0.5;
        }
    }
    Ok(BestMargin {
        orbit: best_orbit,
        margins: best,
        start_margin,
        solves,
        failed,
    })
}
