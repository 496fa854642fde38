//! Atlases and sweeps: a grid over one or two configuration fields (default `ankle.k_a` x
//! `ankle.k_b`), and at each grid point the period-one gait found there: its label, stability,
//! velocity, specific resistance (the gait map of paper section 4.1).
//!
//! Seeding: along the second axis (a row), each point starts Newton from the fixed point of its
//! neighbour in the row, if there is one; then from the configuration's start state; then from
//! the state reached by simulating `settle_steps` steps from it (a stable gait attracts it).
//! Rows are independent of each other: they run in parallel (rayon), a [`Shard`] takes whole
//! rows, and [`Atlas::merge`] joins shards into exactly the unsharded result, bit for bit. A
//! sweep is the one-axis case: every point is its own row.
//!
//! The step map at each grid point comes from the spec's [`MapFactory`] (by default the
//! general engine's foot-strike map, [`WalkerMapOptions`]).

use std::sync::atomic::{AtomicUsize, Ordering};

use contact_phases::WalkerConfig;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::checkpoint::Provenance;
use crate::continuation::{branch_point, solve_at, BranchPoint};
use crate::factory::MapFactory;
use crate::foot_strike_map::WalkerMapOptions;
use crate::grid::{MergeError, Shard, ShardedGrid};
use crate::map::StepMap;
use crate::newton::NewtonOptions;
use crate::params::{set_with_ties, ParamError, Tie};

/// One axis of a grid: a field and its values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Axis {
    /// Field path (see [`crate::params`]).
    pub path: String,
    /// Its values.
    pub values: Vec<f64>,
}

/// What to compute, and with which step map (`F`: a [`MapFactory`], by default the general
/// engine's foot-strike map with these options).
#[derive(Debug, Clone, PartialEq)]
pub struct AtlasSpec<F = WalkerMapOptions> {
    /// One axis (a sweep) or two (rows along the first, columns along the second).
    pub axes: Vec<Axis>,
    /// Ties applied at every point.
    pub ties: Vec<Tie>,
    /// Newton options.
    pub newton: NewtonOptions,
    /// How the step map of each grid point's configuration is built.
    pub map: F,
    /// Steps simulated for the last seed.
    pub settle_steps: usize,
}

/// The gait found (or not) at one grid point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AtlasPoint {
    /// Row-major index.
    pub index: usize,
    /// Row (first axis).
    pub i: usize,
    /// Column (second axis; 0 for a sweep).
    pub j: usize,
    /// First field's value.
    pub a: f64,
    /// Second field's value (NaN-free: equals `a` for a sweep).
    pub b: f64,
    /// Whether a fixed point was found.
    pub found: bool,
    /// Gait label, `none` if no fixed point.
    pub gait: String,
    /// Stable (all multipliers inside the unit circle).
    pub stable: bool,
    /// Largest multiplier modulus (0 if none found).
    pub max_multiplier: f64,
    /// Velocity, l/s (0 if none found).
    pub velocity: f64,
    /// Specific resistance (0 if none found or undefined).
    pub specific_resistance: f64,
    /// Step length, l.
    pub step_length: f64,
    /// Step time, s.
    pub step_time: f64,
    /// The fixed point (empty if none found).
    pub z: Vec<f64>,
    /// How it was found (`neighbour`, `start`, `simulation`) or why not.
    pub note: String,
}

/// An atlas (or a shard of one).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Atlas {
    /// The axes.
    pub axes: Vec<Axis>,
    /// The ties, as text.
    pub ties: Vec<String>,
    /// The shard held (`None`: all of it).
    pub shard: Option<Shard>,
    /// Which run computed it (set by the CLI; checked by `merge`), if known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub provenance: Option<Provenance>,
    /// The points, by index.
    #[serde(skip)]
    pub points: Vec<AtlasPoint>,
}

/// Why an atlas cannot be computed or merged.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum AtlasError {
    /// Not 1 or 2 axes.
    #[error("invalid atlas: {count} axes (1 or 2)")]
    AxisCount {
        /// How many were given.
        count: usize,
    },
    /// An axis without values, or with a value that is not finite.
    #[error("invalid atlas: axis `{path}` needs finite values")]
    AxisValues {
        /// The axis' field.
        path: String,
    },
    /// An axis' field is not a numeric field of the configuration.
    #[error("invalid atlas: {0}")]
    Field(#[from] ParamError),
    /// A checkpointed point is not a grid point of this run.
    #[error(
        "invalid atlas: checkpointed point {index} ({i}, {j}) at ({a}, {b}) is not a grid point of this run"
    )]
    StrayPoint {
        /// Its row-major index.
        index: usize,
        /// Its row.
        i: usize,
        /// Its column.
        j: usize,
        /// Its first value.
        a: f64,
        /// Its second value.
        b: f64,
    },
    /// A checkpointed point given twice, with different results.
    #[error("invalid atlas: checkpointed point {index} given twice, with different results")]
    PointTwice {
        /// Its row-major index.
        index: usize,
    },
    /// Shards that do not fit together.
    #[error("cannot merge: {0}")]
    Merge(#[from] MergeError),
}

pub(crate) fn none_point(
    index: usize,
    i: usize,
    j: usize,
    a: f64,
    b: f64,
    note: String,
) -> AtlasPoint {
    AtlasPoint {
        index,
        i,
        j,
        a,
        b,
        found: false,
        gait: "none".into(),
        stable: false,
        max_multiplier: 0.0,
        velocity: 0.0,
        specific_resistance: 0.0,
        step_length: 0.0,
        step_time: 0.0,
        z: vec![],
        note,
    }
}

pub(crate) fn found_point(
    index: usize,
    i: usize,
    j: usize,
    a: f64,
    b: f64,
    bp: BranchPoint,
    note: &str,
) -> AtlasPoint {
    AtlasPoint {
        index,
        i,
        j,
        a,
        b,
        found: true,
        gait: bp.gait,
        stable: bp.stable,
        max_multiplier: bp.max_multiplier,
        velocity: bp.velocity,
        specific_resistance: bp.specific_resistance.unwrap_or(0.0),
        step_length: bp.step_length,
        step_time: bp.step_time,
        z: bp.z,
        note: note.into(),
    }
}

/// The configuration at grid values `(a[, b])`.
fn config_for<F>(
    base: &WalkerConfig,
    spec: &AtlasSpec<F>,
    a: f64,
    b: f64,
) -> Result<WalkerConfig, ParamError> {
    let mut values = vec![(spec.axes[0].path.clone(), a)];
    if let Some(ax) = spec.axes.get(1) {
        values.push((ax.path.clone(), b));
    }
    let mut c = base.clone();
    set_with_ties(&mut c, &values, &spec.ties)?;
    Ok(c)
}

/// Seek the gait at one grid point from the seeds in order.
fn seek<F: MapFactory>(
    base: &WalkerConfig,
    spec: &AtlasSpec<F>,
    (index, i, j, a, b): (usize, usize, usize, f64, f64),
    neighbour: Option<&[f64]>,
) -> AtlasPoint {
    let cfg = match config_for(base, spec, a, b) {
        Ok(c) => c,
        Err(e) => return none_point(index, i, j, a, b, e.to_string()),
    };
    let mut seeds: Vec<(&str, Vec<f64>)> = Vec::new();
    if let Some(z) = neighbour {
        seeds.push(("neighbour", z.to_vec()));
    }
    seeds.push(("start", cfg.start.z.clone()));
    let mut last_err = String::from("no seed");
    for (name, z) in &seeds {
        match solve_at(&cfg, z, &spec.map, &spec.newton) {
            Ok(fp) => return found_point(index, i, j, a, b, branch_point(a, &fp), name),
            Err(e) => last_err = e.to_string(),
        }
    }
    if spec.settle_steps > 0 {
        if let Ok(map) = spec.map.build(&cfg) {
            let mut z = cfg.start.z.clone();
            let mut ok = true;
            for _ in 0..spec.settle_steps {
                match map.apply(&z) {
                    Ok(s) => z = s.z,
                    Err(e) => {
                        last_err = format!("simulation from the start: {e}");
                        ok = false;
                        break;
                    }
                }
            }
            if ok {
                match solve_at(&cfg, &z, &spec.map, &spec.newton) {
                    Ok(fp) => {
                        return found_point(index, i, j, a, b, branch_point(a, &fp), "simulation")
                    }
                    Err(e) => last_err = e.to_string(),
                }
            }
        }
    }
    none_point(index, i, j, a, b, last_err)
}

/// The ties as an atlas records them.
pub(crate) fn tie_texts(ties: &[Tie]) -> Vec<String> {
    ties.iter()
        .map(|t| format!("{} = {} * {} + {}", t.target, t.factor, t.source, t.offset))
        .collect()
}

/// Check an atlas specification against its base configuration (1 or 2 axes of finite
/// values, each a field of the configuration), as [`compute_atlas`] does before it starts.
pub fn check_atlas<F>(base: &WalkerConfig, spec: &AtlasSpec<F>) -> Result<(), AtlasError> {
    if spec.axes.is_empty() || spec.axes.len() > 2 {
        return Err(AtlasError::AxisCount {
            count: spec.axes.len(),
        });
    }
    for ax in &spec.axes {
        if ax.values.is_empty() || ax.values.iter().any(|v| !v.is_finite()) {
            return Err(AtlasError::AxisValues {
                path: ax.path.clone(),
            });
        }
        crate::params::get(base, &ax.path)?;
    }
    Ok(())
}

/// Compute an atlas (or one shard of it: whole rows). `progress` gets the number of points
/// done so far.
pub fn compute_atlas<F: MapFactory>(
    base: &WalkerConfig,
    spec: &AtlasSpec<F>,
    shard: Option<Shard>,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Atlas, AtlasError> {
    compute_atlas_resuming(base, spec, shard, Vec::new(), &|_| {}, progress)
}

/// [`compute_atlas`] continuing a checkpointed run: the rows whose points are all in `done`
/// (read back from a partial file, the CLI's `parse_atlas_row`) are taken as they are, the other rows of the
/// shard are computed whole (a row's points seed each other, so a row is the unit), each
/// handed to `finished` as soon as it is done (from any thread). Rows are independent, so the
/// result is the same, bit for bit, as an uninterrupted run's. Points of a row left
/// incomplete (a torn write) are dropped and the row recomputed; a point of `done` that is
/// not a grid point of this shard is refused.
pub fn compute_atlas_resuming<F: MapFactory>(
    base: &WalkerConfig,
    spec: &AtlasSpec<F>,
    shard: Option<Shard>,
    done: Vec<AtlasPoint>,
    finished: &(dyn Fn(&[AtlasPoint]) + Sync),
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Atlas, AtlasError> {
    check_atlas(base, spec)?;
    let rows = spec.axes[0].values.len();
    let cols = spec.axes.get(1).map_or(1, |a| a.values.len());
    let value = |i: usize, j: usize| {
        let a = spec.axes[0].values[i];
        (a, spec.axes.get(1).map_or(a, |ax| ax.values[j]))
    };
    let mut have: Vec<Vec<Option<AtlasPoint>>> = vec![vec![None; cols]; rows];
    for p in done {
        let fits = p.i < rows
            && p.j < cols
            && p.index == p.i * cols + p.j
            && shard.is_none_or(|s| s.owns(p.i))
            && {
                let (a, b) = value(p.i, p.j);
                p.a.to_bits() == a.to_bits() && p.b.to_bits() == b.to_bits()
            };
        if !fits {
            return Err(AtlasError::StrayPoint {
                index: p.index,
                i: p.i,
                j: p.j,
                a: p.a,
                b: p.b,
            });
        }
        let (i, j) = (p.i, p.j);
        match &have[i][j] {
            Some(old) if *old != p => return Err(AtlasError::PointTwice { index: p.index }),
            _ => have[i][j] = Some(p),
        }
    }
    let mut kept: Vec<Option<Vec<AtlasPoint>>> = have
        .into_iter()
        .map(|r| r.into_iter().collect::<Option<Vec<_>>>())
        .collect();
    let count = AtomicUsize::new(0);
    let row_ids: Vec<usize> = (0..rows)
        .filter(|&i| shard.is_none_or(|s| s.owns(i)) && kept[i].is_none())
        .collect();
    let chunks: Vec<(usize, Vec<AtlasPoint>)> = row_ids
        .par_iter()
        .map(|&i| {
            let mut row = Vec::with_capacity(cols);
            let mut prev: Option<Vec<f64>> = None;
            for j in 0..cols {
                let (a, b) = value(i, j);
                let pt = seek(base, spec, (i * cols + j, i, j, a, b), prev.as_deref());
                prev = pt.found.then(|| pt.z.clone());
                progress(count.fetch_add(1, Ordering::Relaxed) + 1);
                row.push(pt);
            }
            finished(&row);
            (i, row)
        })
        .collect();
    for (i, row) in chunks {
        kept[i] = Some(row);
    }
    Ok(Atlas {
        axes: spec.axes.clone(),
        ties: tie_texts(&spec.ties),
        shard,
        provenance: None,
        points: kept
            .into_iter()
            .enumerate()
            .filter(|(i, _)| shard.is_none_or(|s| s.owns(*i)))
            .flat_map(|(_, r)| r.unwrap_or_default())
            .collect(),
    })
}

/// The gait labels an atlas point can hold: `none` (no fixed point), `1`..`5`, `other`.
pub const GAIT_NAMES: [&str; 7] = ["none", "1", "2", "3", "4", "5", "other"];

impl Atlas {
    /// Join shards into the unsharded atlas.
    pub fn merge(parts: Vec<Atlas>) -> Result<Atlas, AtlasError> {
        Atlas::merge_labelled(
            parts
                .into_iter()
                .enumerate()
                .map(|(k, a)| (format!("part {}", k + 1), a))
                .collect(),
        )
    }

    /// [`Atlas::merge`] of parts labelled by where they come from (e.g. their directories),
    /// the label of the offending part named in every refusal. Checked: the same axes, ties
    /// and provenance (the same run), the same shard count, each shard once and none missing,
    /// each point a grid point of its own shard's rows.
    pub fn merge_labelled(parts: Vec<(String, Atlas)>) -> Result<Atlas, AtlasError> {
        Ok(crate::grid::merge_labelled(parts)?)
    }
}

impl ShardedGrid for Atlas {
    type Item = AtlasPoint;
    const ITEM: &'static str = "point";
    const WHAT: &'static str = "grid";

    fn shard(&self) -> Option<Shard> {
        self.shard
    }
    fn provenance(&self) -> &Option<Provenance> {
        &self.provenance
    }
    fn same_grid(&self, other: &Self) -> bool {
        self.axes == other.axes && self.ties == other.ties
    }
    fn len(&self) -> usize {
        self.axes.iter().map(|a| a.values.len()).product::<usize>()
    }
    fn coords(q: &AtlasPoint) -> (usize, usize, usize, f64, f64) {
        (q.index, q.i, q.j, q.a, q.b)
    }
    fn fits(&self, q: &AtlasPoint, shard: Shard) -> bool {
        let rows = self.axes.first().map_or(0, |a| a.values.len());
        let cols = self.axes.get(1).map_or(1, |a| a.values.len());
        q.i < rows
            && q.j < cols
            && q.index == q.i * cols + q.j
            && shard.owns(q.i)
            && q.a.to_bits() == self.axes[0].values[q.i].to_bits()
            && q.b.to_bits() == self.axes.get(1).map_or(q.a, |ax| ax.values[q.j]).to_bits()
    }
    fn take_items(&mut self) -> Vec<AtlasPoint> {
        std::mem::take(&mut self.points)
    }
    fn whole(self, points: Vec<AtlasPoint>) -> Self {
        Atlas {
            shard: None,
            points,
            ..self
        }
    }
}

/// Fixed points along one field without continuation: every value on its own (a sweep row per
/// value, so shards split it freely).
pub fn sweep_values(path: &str, values: Vec<f64>) -> Vec<Axis> {
    vec![Axis {
        path: path.to_string(),
        values,
    }]
}
