//! Basin-of-attraction slices (paper Figs. 16, 20, 23, 26; MODEL.md 7): two chosen section
//! coordinates on a grid around a fixed point `z*`, the others held at `z*`; each grid point is
//! iterated up to `max_steps` steps of the map and classed converged (back within `tol` of `z*`
//! in the max norm), failed (with the failure kind, e.g. `fall`, `shank-release`) or other
//! (still walking, elsewhere).
//!
//! Grid points are independent: they are evaluated in parallel (rayon) and collected in index
//! order, so the result is bit-identical whatever the thread count. A [`Shard`] restricts the
//! run to a deterministic slice; [`Basin::merge`] joins the shards into exactly the unsharded
//! result.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::checkpoint::Provenance;
use crate::grid::{linspace, linspace_at, MergeError, Shard, ShardedGrid};
use crate::map::StepMap;

/// What to compute.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BasinSpec {
    /// Indices of the two section coordinates varied (x axis, y axis).
    pub axes: [usize; 2],
    /// Lower ends of the two ranges.
    pub lo: [f64; 2],
    /// Upper ends.
    pub hi: [f64; 2],
    /// Grid points along each axis.
    pub n: [usize; 2],
    /// Steps iterated from each grid point.
    pub max_steps: usize,
    /// Converged: `|z - z*|_inf <= tol` after some step.
    pub tol: f64,
}

/// The fate of one grid point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "outcome", rename_all = "kebab-case")]
pub enum CellOutcome {
    /// Back within `tol` of `z*` after `steps` steps.
    Converged {
        /// Steps taken.
        steps: usize,
    },
    /// A step failed.
    Failed {
        /// The failure kind (`fall`, `shank-release`, `section-changed`, ...).
        kind: String,
        /// Which step (1-based).
        step: usize,
    },
    /// Still walking after `max_steps` steps, not at `z*`.
    Other,
}

impl CellOutcome {
    /// `converged`, `other`, or the failure kind.
    pub fn class(&self) -> &str {
        match self {
            CellOutcome::Converged { .. } => "converged",
            CellOutcome::Failed { kind, .. } => kind,
            CellOutcome::Other => "other",
        }
    }
}

/// One grid point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Cell {
    /// Row-major index `i * n[1] + j`.
    pub index: usize,
    /// Index along the first axis.
    pub i: usize,
    /// Index along the second axis.
    pub j: usize,
    /// Value of the first coordinate.
    pub a: f64,
    /// Value of the second coordinate.
    pub b: f64,
    /// What happened.
    pub outcome: CellOutcome,
}

/// A basin slice (or a shard of one).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Basin {
    /// The specification.
    pub spec: BasinSpec,
    /// Names of all section coordinates.
    pub names: Vec<String>,
    /// The fixed point.
    pub z_star: Vec<f64>,
    /// The shard this holds (`None`: the whole grid).
    pub shard: Option<Shard>,
    /// Which run computed it (set by the CLI; checked by `merge`), if known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub provenance: Option<Provenance>,
    /// The cells, by index.
    #[serde(skip)]
    pub cells: Vec<Cell>,
}

/// Why a basin cannot be computed or merged.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum BasinError {
    /// The fixed point's length is not the map's dimension.
    #[error("invalid basin specification: z* has {got} coordinates, the map {dim}")]
    ZStar {
        /// Coordinates of `z*`.
        got: usize,
        /// The map's dimension.
        dim: usize,
    },
    /// The axes are not two different coordinates of the map.
    #[error(
        "invalid basin specification: axes {axes:?} must be two different indices below {dim}"
    )]
    Axes {
        /// The axes given.
        axes: [usize; 2],
        /// The map's dimension.
        dim: usize,
    },
    /// A range that is not finite and increasing.
    #[error("invalid basin specification: range {lo} .. {hi} of axis {axis}")]
    Range {
        /// Which axis (0 or 1).
        axis: usize,
        /// Its lower end.
        lo: f64,
        /// Its upper end.
        hi: f64,
    },
    /// An axis with no grid points or more than 100000.
    #[error("invalid basin specification: {n} grid points on axis {axis}")]
    Points {
        /// Which axis (0 or 1).
        axis: usize,
        /// Its grid points.
        n: usize,
    },
    /// `max_steps` is 0.
    #[error("invalid basin specification: max_steps must be at least 1")]
    MaxSteps,
    /// The convergence tolerance is not positive and finite.
    #[error("invalid basin specification: tol = {tol}")]
    Tol {
        /// The tolerance given.
        tol: f64,
    },
    /// A checkpointed cell is not a grid point of this run.
    #[error(
        "invalid basin specification: checkpointed cell {index} ({i}, {j}) at ({a}, {b}) is not a grid point of this run"
    )]
    StrayCell {
        /// Its row-major index.
        index: usize,
        /// Its row.
        i: usize,
        /// Its column.
        j: usize,
        /// Its first coordinate.
        a: f64,
        /// Its second coordinate.
        b: f64,
    },
    /// A checkpointed cell given twice, with different outcomes.
    #[error("invalid basin specification: checkpointed cell {index} given twice, with different outcomes")]
    CellTwice {
        /// Its row-major index.
        index: usize,
    },
    /// Shard outputs that do not fit together.
    #[error("cannot merge: {0}")]
    Merge(#[from] MergeError),
}

impl BasinSpec {
    /// Check the specification for a map of `dim` coordinates and its fixed point, as
    /// [`compute_basin`] does before it starts.
    pub fn validate(&self, dim: usize, z_star: &[f64]) -> Result<(), BasinError> {
        if z_star.len() != dim {
            return Err(BasinError::ZStar {
                got: z_star.len(),
                dim,
            });
        }
        if self.axes[0] >= dim || self.axes[1] >= dim || self.axes[0] == self.axes[1] {
            return Err(BasinError::Axes {
                axes: self.axes,
                dim,
            });
        }
        for k in 0..2 {
            if !(self.lo[k].is_finite() && self.hi[k].is_finite() && self.lo[k] <= self.hi[k]) {
                return Err(BasinError::Range {
                    axis: k,
                    lo: self.lo[k],
                    hi: self.hi[k],
                });
            }
            if self.n[k] == 0 || self.n[k] > 100_000 {
                return Err(BasinError::Points {
                    axis: k,
                    n: self.n[k],
                });
            }
        }
        if self.max_steps == 0 {
            return Err(BasinError::MaxSteps);
        }
        if !(self.tol.is_finite() && self.tol > 0.0) {
            return Err(BasinError::Tol { tol: self.tol });
        }
        Ok(())
    }

    /// Total number of grid points.
    pub fn len(&self) -> usize {
        self.n[0] * self.n[1]
    }

    /// Whether the grid is empty (never, once validated).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The fate of the section state `z0` under `max_steps` iterations of `map`.
pub fn iterate_to<M: StepMap + ?Sized>(
    map: &M,
    z0: &[f64],
    z_star: &[f64],
    max_steps: usize,
    tol: f64,
) -> CellOutcome {
    let mut z = z0.to_vec();
    for k in 1..=max_steps {
        match map.apply(&z) {
            Ok(step) => z = step.z,
            Err(f) => {
                return CellOutcome::Failed {
                    kind: f.kind_name().to_string(),
                    step: k,
                }
            }
        }
        let d = z
            .iter()
            .zip(z_star)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        if d <= tol {
            return CellOutcome::Converged { steps: k };
        }
    }
    CellOutcome::Other
}

/// Compute a basin slice (or one shard of it). `progress` is called after each grid point
/// with the number done so far (from any thread).
pub fn compute_basin<M: StepMap + ?Sized>(
    map: &M,
    z_star: &[f64],
    spec: &BasinSpec,
    shard: Option<Shard>,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Basin, BasinError> {
    compute_basin_resuming(map, z_star, spec, shard, Vec::new(), &|_| {}, progress)
}

/// [`compute_basin`] continuing a checkpointed run: the cells in `done` (read back from a
/// partial file, the CLI's `parse_basin_row`) are taken as they are, only the missing grid points of the
/// shard are computed, each handed to `finished` as soon as it is (from any thread, e.g. to
/// append it to the partial file). Every cell is computed on its own, so the result is the
/// same, bit for bit, as an uninterrupted run's. A cell of `done` that is not a grid point of
/// this shard (index, `i`, `j` or coordinates differ) is refused.
pub fn compute_basin_resuming<M: StepMap + ?Sized>(
    map: &M,
    z_star: &[f64],
    spec: &BasinSpec,
    shard: Option<Shard>,
    done: Vec<Cell>,
    finished: &(dyn Fn(&Cell) + Sync),
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Basin, BasinError> {
    spec.validate(map.dim(), z_star)?;
    let va = linspace(spec.lo[0], spec.hi[0], spec.n[0]);
    let vb = linspace(spec.lo[1], spec.hi[1], spec.n[1]);
    let grid_cell = |index: usize| {
        let (i, j) = (index / spec.n[1], index % spec.n[1]);
        (i, j, va[i], vb[j])
    };
    let mut have: BTreeMap<usize, Cell> = BTreeMap::new();
    for c in done {
        let owned = c.index < spec.len() && shard.is_none_or(|s| s.owns(c.index));
        let fits = owned && {
            let (i, j, a, b) = grid_cell(c.index);
            c.i == i && c.j == j && c.a.to_bits() == a.to_bits() && c.b.to_bits() == b.to_bits()
        };
        if !fits {
            return Err(BasinError::StrayCell {
                index: c.index,
                i: c.i,
                j: c.j,
                a: c.a,
                b: c.b,
            });
        }
        match have.get(&c.index) {
            Some(old) if *old != c => return Err(BasinError::CellTwice { index: c.index }),
            _ => {
                have.insert(c.index, c);
            }
        }
    }
    let indices: Vec<usize> = (0..spec.len())
        .filter(|&i| shard.is_none_or(|s| s.owns(i)) && !have.contains_key(&i))
        .collect();
    let count = AtomicUsize::new(0);
    let fresh: Vec<Cell> = indices
        .par_iter()
        .map(|&index| {
            let (i, j, a, b) = grid_cell(index);
            let mut z0 = z_star.to_vec();
            z0[spec.axes[0]] = a;
            z0[spec.axes[1]] = b;
            let outcome = iterate_to(map, &z0, z_star, spec.max_steps, spec.tol);
            let cell = Cell {
                index,
                i,
                j,
                a,
                b,
                outcome,
            };
            finished(&cell);
            progress(count.fetch_add(1, Ordering::Relaxed) + 1);
            cell
        })
        .collect();
    for c in fresh {
        have.insert(c.index, c);
    }
    Ok(Basin {
        spec: spec.clone(),
        names: map.names(),
        z_star: z_star.to_vec(),
        shard,
        provenance: None,
        cells: have.into_values().collect(),
    })
}

/// The outcome classes a basin can hold: `converged`, `other`, and the failure kinds of
/// [`crate::MapFailure::kind_name`].
pub fn outcome_classes() -> Vec<&'static str> {
    use contact_phases::FailureKind as F;
    // Exhaustive on purpose: a new failure kind must be added to the list below.
    let all = |k: F| match k {
        F::Fall
        | F::Running
        | F::ShankRelease
        | F::Stopped
        | F::StepTime
        | F::TooManyEvents
        | F::Complementarity
        | F::Numerical => k.name(),
    };
    let mut v = vec![
        "converged",
        "other",
        "dimension",
        "non-finite",
        "invalid-state",
        "section-changed",
    ];
    v.extend(
        [
            F::Fall,
            F::Running,
            F::ShankRelease,
            F::Stopped,
            F::StepTime,
            F::TooManyEvents,
            F::Complementarity,
            F::Numerical,
        ]
        .map(all),
    );
    v
}

impl Basin {
    /// Fraction of the grid points (of this shard) that converged.
    pub fn converged_fraction(&self) -> f64 {
        if self.cells.is_empty() {
            return 0.0;
        }
        let c = self
            .cells
            .iter()
            .filter(|c| matches!(c.outcome, CellOutcome::Converged { .. }))
            .count();
        c as f64 / self.cells.len() as f64
    }

    /// Counts per class (`converged`, `other`, failure kinds), sorted by name.
    pub fn tally(&self) -> Vec<(String, usize)> {
        let mut t: Vec<(String, usize)> = Vec::new();
        for c in &self.cells {
            let k = c.outcome.class();
            match t.iter_mut().find(|(n, _)| n == k) {
                Some(e) => e.1 += 1,
                None => t.push((k.to_string(), 1)),
            }
        }
        t.sort();
        t
    }

    /// Join shard results into the unsharded basin: same specification, fixed point and shard
    /// count, each shard once, every grid point exactly once.
    pub fn merge(parts: Vec<Basin>) -> Result<Basin, BasinError> {
        Basin::merge_labelled(
            parts
                .into_iter()
                .enumerate()
                .map(|(k, b)| (format!("part {}", k + 1), b))
                .collect(),
        )
    }

    /// [`Basin::merge`] of parts labelled by where they come from (e.g. their directories),
    /// the label of the offending part named in every refusal. Checked: the same
    /// specification, fixed point, coordinate names and provenance (the same run), the same
    /// shard count, each shard once and none missing, and each cell a grid point of its own
    /// shard (index, `i`, `j` and coordinates).
    pub fn merge_labelled(parts: Vec<(String, Basin)>) -> Result<Basin, BasinError> {
        Ok(crate::grid::merge_labelled(parts)?)
    }
}

impl ShardedGrid for Basin {
    type Item = Cell;
    const ITEM: &'static str = "cell";
    const WHAT: &'static str = "specification or fixed point";

    fn shard(&self) -> Option<Shard> {
        self.shard
    }
    fn provenance(&self) -> &Option<Provenance> {
        &self.provenance
    }
    fn same_grid(&self, other: &Self) -> bool {
        self.spec == other.spec && self.z_star == other.z_star && self.names == other.names
    }
    fn check(&self) -> Result<(), BasinError> {
        self.spec.validate(self.names.len(), &self.z_star)
    }
    fn len(&self) -> usize {
        self.spec.len()
    }
    fn coords(c: &Cell) -> (usize, usize, usize, f64, f64) {
        (c.index, c.i, c.j, c.a, c.b)
    }
    fn fits(&self, c: &Cell, shard: Shard) -> bool {
        let spec = &self.spec;
        c.index < spec.len()
            && shard.owns(c.index)
            && c.i == c.index / spec.n[1]
            && c.j == c.index % spec.n[1]
            && c.a.to_bits() == linspace_at(spec.lo[0], spec.hi[0], spec.n[0], c.i).to_bits()
            && c.b.to_bits() == linspace_at(spec.lo[1], spec.hi[1], spec.n[1], c.j).to_bits()
    }
    fn take_items(&mut self) -> Vec<Cell> {
        std::mem::take(&mut self.cells)
    }
    fn whole(self, cells: Vec<Cell>) -> Self {
        Basin {
            shard: None,
            cells,
            ..self
        }
    }
}
