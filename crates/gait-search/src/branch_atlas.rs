//! A gait's branch continued over a two-field grid (issue 13, item 6): where one gait exists
//! over `K_a x K_b`, found by following its fixed point from node to neighbouring node, not by
//! Newton from one base at every node.
//!
//! From a start (a configuration and a fixed point of it, or a guess) the grid node nearest
//! the configuration's own values (in units of each axis' spacing) is solved first. Then, wave
//! by wave, every node not yet tried that has a solved 4-neighbour is solved by Newton from
//! that neighbour's fixed point: the neighbours are tried in a fixed order (the row above,
//! below, the column left, right) until one converges. A node where none converges is not on
//! the branch and seeds nothing. This is natural-parameter continuation in two parameters
//! with the grid as step: the branch is followed as far as it reaches across the grid,
//! through gait changes (each node keeps its own label, so the map shows where the branch
//! walks which gait), and a node the branch does not reach is marked so.
//!
//! The nodes of a wave are independent and solved in parallel; the wave's results enter the
//! grid in node order after the wave. The result is the same, bit for bit, on any thread
//! count. Two branches (say from the `gait4` and `gait5` presets) give two atlases over the
//! same grid; where both hold a stable gait the walker is multistable ([`overlap`]).

use contact_phases::WalkerConfig;
use rayon::prelude::*;

use crate::atlas::{
    check_atlas, found_point, none_point, tie_texts, Atlas, AtlasError, AtlasPoint, AtlasSpec,
};
use crate::continuation::{branch_point, solve_at};
use crate::factory::MapFactory;
use crate::params::set_with_ties;

/// A node's seeds: how each was found (which neighbour) and its fixed point.
type Seeds = Vec<(String, Vec<f64>)>;

/// What a node of the grid holds: its gait, or why it has none.
fn node_point(
    (i, j, cols): (usize, usize, usize),
    (a, b): (f64, f64),
    found: Option<(crate::continuation::BranchPoint, String)>,
    note: String,
) -> AtlasPoint {
    match found {
        Some((bp, how)) => found_point(i * cols + j, i, j, a, b, bp, &how),
        None => none_point(i * cols + j, i, j, a, b, note),
    }
}

/// The index of the value of `values` nearest `v` (the first of equals).
fn nearest(values: &[f64], v: f64) -> usize {
    let mut best = 0;
    for (k, x) in values.iter().enumerate() {
        if (x - v).abs() < (values[best] - v).abs() {
            best = k;
        }
    }
    best
}

/// Continue the branch through `start` (a fixed point, or a guess, of `base`) over the two
/// axes of `spec`. `progress` gets the number of nodes tried so far. Every node is in the
/// result; those the branch does not reach have `found = false` and a note that says so.
pub fn branch_atlas<F: MapFactory>(
    base: &WalkerConfig,
    start: &[f64],
    spec: &AtlasSpec<F>,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Atlas, AtlasError> {
    check_atlas(base, spec)?;
    if spec.axes.len() != 2 {
        return Err(AtlasError::AxisCount {
            count: spec.axes.len(),
        });
    }
    let (xa, xb) = (&spec.axes[0], &spec.axes[1]);
    let (rows, cols) = (xa.values.len(), xb.values.len());
    let value = |i: usize, j: usize| (xa.values[i], xb.values[j]);
    let config = |i: usize, j: usize| -> Result<WalkerConfig, AtlasError> {
        let (a, b) = value(i, j);
        let mut c = base.clone();
        set_with_ties(
            &mut c,
            &[(xa.path.clone(), a), (xb.path.clone(), b)],
            &spec.ties,
        )?;
        Ok(c)
    };
    // Fail early on a tie that cannot be applied.
    config(0, 0)?;
    let i0 = nearest(&xa.values, crate::params::get(base, &xa.path)?);
    let j0 = nearest(&xb.values, crate::params::get(base, &xb.path)?);

    let mut grid: Vec<Option<AtlasPoint>> = vec![None; rows * cols];
    let mut tried = 0usize;
    // Solve one node from its seeds, in order.
    let solve = |i: usize, j: usize, seeds: &Seeds| -> AtlasPoint {
        let at = value(i, j);
        let cfg = match config(i, j) {
            Ok(c) => c,
            Err(e) => return node_point((i, j, cols), at, None, e.to_string()),
        };
        let mut why = String::from("no seed");
        for (how, z) in seeds {
            match solve_at(&cfg, z, &spec.map, &spec.newton) {
                Ok(fp) => {
                    let bp = branch_point(at.0, &fp);
                    return node_point((i, j, cols), at, Some((bp, how.clone())), String::new());
                }
                Err(e) => why = format!("from {how}: {e}"),
            }
        }
        node_point((i, j, cols), at, None, why)
    };
    let first = solve(i0, j0, &vec![("start".to_string(), start.to_vec())]);
    tried += 1;
    progress(tried);
    let mut wave: Vec<usize> = Vec::new();
    if first.found {
        wave.push(i0 * cols + j0);
    }
    grid[i0 * cols + j0] = Some(first);
    while !wave.is_empty() {
        // The next wave: untried nodes next to a node solved in this one, in node order,
        // each with its solved neighbours' fixed points as seeds (up, down, left, right).
        let mut next: Vec<usize> = Vec::new();
        let mut queued = vec![false; rows * cols];
        for &k in &wave {
            let (i, j) = (k / cols, k % cols);
            let around = [
                (i > 0).then(|| k - cols),
                (i + 1 < rows).then(|| k + cols),
                (j > 0).then(|| k - 1),
                (j + 1 < cols).then(|| k + 1),
            ];
            for n in around.into_iter().flatten() {
                if grid[n].is_none() && !queued[n] {
                    queued[n] = true;
                    next.push(n);
                }
            }
        }
        next.sort_unstable();
        let jobs: Vec<(usize, Seeds)> = next
            .iter()
            .map(|&n| {
                let (i, j) = (n / cols, n % cols);
                let around = [
                    (i > 0).then(|| (n - cols, "row above")),
                    (i + 1 < rows).then(|| (n + cols, "row below")),
                    (j > 0).then(|| (n - 1, "column left")),
                    (j + 1 < cols).then(|| (n + 1, "column right")),
                ];
                let seeds = around
                    .into_iter()
                    .flatten()
                    .filter_map(|(m, how)| {
                        grid[m]
                            .as_ref()
                            .filter(|p| p.found)
                            .map(|p| (how.to_string(), p.z.clone()))
                    })
                    .collect();
                (n, seeds)
            })
            .collect();
        let done = std::sync::atomic::AtomicUsize::new(tried);
        let solved: Vec<AtlasPoint> = jobs
            .par_iter()
            .map(|(n, seeds)| {
                let p = solve(n / cols, n % cols, seeds);
                progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1);
                p
            })
            .collect();
        tried += solved.len();
        wave = solved.iter().filter(|p| p.found).map(|p| p.index).collect();
        for p in solved {
            let k = p.index;
            grid[k] = Some(p);
        }
    }
    let points = grid
        .into_iter()
        .enumerate()
        .map(|(k, p)| {
            p.unwrap_or_else(|| {
                let (i, j) = (k / cols, k % cols);
                node_point(
                    (i, j, cols),
                    value(i, j),
                    None,
                    "not reached by the branch".into(),
                )
            })
        })
        .collect();
    Ok(Atlas {
        axes: spec.axes.clone(),
        ties: tie_texts(&spec.ties),
        shard: None,
        provenance: None,
        points,
    })
}

/// The nodes where two atlases over the same grid both hold a stable gait with different
/// fixed points (multistability: two attractors at one parameter point), by row-major
/// index; `None` if the grids differ. Fixed points within `1e-6` of each other (in every
/// coordinate) are one gait, reached by both branches.
pub fn overlap(a: &Atlas, b: &Atlas) -> Option<Vec<usize>> {
    if a.axes != b.axes || a.points.len() != b.points.len() {
        return None;
    }
    Some(
        a.points
            .iter()
            .zip(&b.points)
            .filter(|(p, q)| p.found && p.stable && q.found && q.stable)
            .filter(|(p, q)| {
                p.z.len() != q.z.len() || p.z.iter().zip(&q.z).any(|(x, y)| (x - y).abs() > 1e-6)
            })
            .map(|(p, _)| p.index)
            .collect(),
    )
}
