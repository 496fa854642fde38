//! The grid results' file format, where it is written and read: rows and CSV text round trip
//! to the same bits, and every way of computing a grid gives the same CSV text, byte for byte:
//! a basin on 1 or 2 threads (moved from `gait-search/tests/basin_determinism.rs`), shards of
//! a basin written, read back and merged, shards of a sweep merged (from
//! `continuation_and_sweep.rs`), and grids resumed from checkpointed points (issue 14, from
//! `checkpoint_resume.rs`: `compute_basin_resuming` and `compute_atlas_resuming` given part of
//! a run's points compute only the rest and return the uninterrupted result exactly; points
//! that are not grid points of the run and unknown outcomes are refused).

use std::sync::Mutex;

use contact_phases::WalkerConfig;
use gait_search::atlas::{compute_atlas, compute_atlas_resuming, AtlasSpec, Axis};
use gait_search::basin::{compute_basin, compute_basin_resuming, BasinSpec, CellOutcome};
use gait_search::grid::Shard;
use gait_search::{
    find_fixed_point, NewtonOptions, SimplestOptions, SimplestWalker, WalkerMapOptions,
};

use super::*;

fn setup() -> (SimplestWalker, Vec<f64>, BasinSpec) {
    let exact = SimplestWalker::new(0.009).unwrap();
    let fp = find_fixed_point(
        &exact,
        &SimplestWalker::asymptotic_gait(0.009),
        &NewtonOptions::default(),
    )
    .unwrap();
    let opts = SimplestOptions {
        rtol: 1e-9,
        atol: 1e-9,
        ..Default::default()
    };
    let coarse = SimplestWalker::with_options(0.009, opts).unwrap();
    let spec = BasinSpec {
        axes: [0, 1],
        lo: [fp.z[0] - 0.03, fp.z[1] - 0.06],
        hi: [fp.z[0] + 0.03, fp.z[1] + 0.06],
        n: [9, 9],
        max_steps: 25,
        tol: 1e-4,
    };
    (coarse, fp.z, spec)
}

fn run_with_threads(threads: usize) -> Basin {
    let (map, z, spec) = setup();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| compute_basin(&map, &z, &spec, None, &|_| {}).unwrap())
}

#[test]
fn one_and_two_threads_give_identical_basins() {
    let a = run_with_threads(1);
    let b = run_with_threads(2);
    assert_eq!(a.csv(), b.csv());
    // The basin is not trivial: some points converge, some fail.
    let conv = a
        .cells
        .iter()
        .filter(|c| matches!(c.outcome, CellOutcome::Converged { .. }))
        .count();
    assert!(
        conv > 0 && conv < a.cells.len(),
        "{conv} of {}",
        a.cells.len()
    );
    // The fixed point's own neighbourhood converges.
    assert!(a.converged_fraction() > 0.0);
}

#[test]
fn three_merged_shards_equal_one_run() {
    let (map, z, spec) = setup();
    let whole = compute_basin(&map, &z, &spec, None, &|_| {}).unwrap();
    let dir = std::env::temp_dir().join(format!("biped-basin-shards-{}", std::process::id()));
    let mut parts = Vec::new();
    for k in 1..=3 {
        let shard = Shard { k, n: 3 };
        let b = compute_basin(&map, &z, &spec, Some(shard), &|_| {}).unwrap();
        assert!(b.cells.iter().all(|c| shard.owns(c.index)));
        let d = dir.join(format!("s{k}"));
        write(&b, &d, "basin").unwrap();
        parts.push(read::<Basin>(&d, "basin").unwrap());
    }
    let merged = Basin::merge(parts.clone()).unwrap();
    assert_eq!(merged.csv(), whole.csv());
    assert_eq!(
        merged,
        Basin {
            cells: whole.cells.clone(),
            ..whole.clone()
        }
    );
    // Incomplete or doubled sets are refused.
    assert!(Basin::merge(parts[..2].to_vec()).is_err());
    let mut twice = parts.clone();
    twice[2] = parts[1].clone();
    assert!(Basin::merge(twice).is_err());
}

fn map_opts() -> WalkerMapOptions {
    WalkerMapOptions {
        rtol: Some(1e-11),
        atol: Some(1e-11),
        ..Default::default()
    }
}

#[test]
fn sweep_shards_merge_to_the_whole() {
    let base = WalkerConfig::preset("compass-gait").unwrap();
    let spec = AtlasSpec {
        axes: vec![Axis {
            path: "slope".into(),
            values: vec![0.045, 0.05, 0.055],
        }],
        ties: vec![],
        newton: NewtonOptions {
            tol: 1e-10,
            ..Default::default()
        },
        map: map_opts(),
        settle_steps: 5,
    };
    let whole = compute_atlas(&base, &spec, None, &|_| {}).unwrap();
    assert!(
        whole.points.iter().all(|p| p.found && p.stable),
        "{:?}",
        whole.points
    );
    let parts: Vec<Atlas> = (1..=3)
        .map(|k| compute_atlas(&base, &spec, Some(Shard { k, n: 3 }), &|_| {}).unwrap())
        .collect();
    let merged = Atlas::merge(parts).unwrap();
    assert_eq!(merged.csv(), whole.csv());
}

fn basin_setup() -> (SimplestWalker, Vec<f64>, BasinSpec) {
    let map = SimplestWalker::new(0.009).unwrap();
    let z = vec![0.200310900543803, -0.199832473004678];
    let spec = BasinSpec {
        axes: [0, 1],
        lo: [0.17, -0.26],
        hi: [0.23, -0.14],
        n: [7, 6],
        max_steps: 15,
        tol: 1e-4,
    };
    (map, z, spec)
}

#[test]
fn a_basin_resumed_from_part_of_its_cells_is_the_whole() {
    let (map, z, spec) = basin_setup();
    let whole = compute_basin(&map, &z, &spec, None, &|_| {}).unwrap();
    // The rows read back to the same cells.
    for c in &whole.cells {
        assert_eq!(parse_basin_row(&basin_row(c, spec.max_steps)).unwrap(), *c);
    }
    let done: Vec<_> = whole
        .cells
        .iter()
        .filter(|c| c.index % 3 == 1)
        .cloned()
        .collect();
    let fresh = Mutex::new(Vec::new());
    let resumed = compute_basin_resuming(
        &map,
        &z,
        &spec,
        None,
        done.clone(),
        &|c| fresh.lock().unwrap().push(c.index),
        &|_| {},
    )
    .unwrap();
    assert_eq!(resumed, whole);
    assert_eq!(resumed.csv(), whole.csv());
    let mut fresh = fresh.into_inner().unwrap();
    fresh.sort();
    let expected: Vec<usize> = (0..spec.len()).filter(|i| i % 3 != 1).collect();
    assert_eq!(fresh, expected, "only the missing cells are computed");

    // A cell off the grid, or outside the shard, is refused.
    let mut moved = done.clone();
    moved[0].a += 1e-9;
    assert!(compute_basin_resuming(&map, &z, &spec, None, moved, &|_| {}, &|_| {}).is_err());
    let shard = Some(Shard { k: 1, n: 2 });
    let outside = vec![whole.cells[1].clone()];
    assert!(compute_basin_resuming(&map, &z, &spec, shard, outside, &|_| {}, &|_| {}).is_err());
    // Unknown outcomes are not read.
    let line = basin_row(&whole.cells[0], 15);
    let parts: Vec<&str> = line.split(',').collect();
    let bad = format!("{},xyzzy,{}", parts[..5].join(","), parts[6]);
    assert!(parse_basin_row(&bad).unwrap_err().contains("xyzzy"));
}

#[test]
fn an_atlas_resumed_from_its_finished_rows_is_the_whole() {
    let base = WalkerConfig::preset("compass-gait").unwrap();
    let spec = AtlasSpec {
        axes: vec![
            Axis {
                path: "slope".into(),
                values: vec![0.045, 0.05, 0.055],
            },
            Axis {
                path: "total_mass".into(),
                values: vec![5.0, 10.0],
            },
        ],
        ties: vec![],
        newton: NewtonOptions::default(),
        map: WalkerMapOptions::default(),
        settle_steps: 5,
    };
    let whole = compute_atlas(&base, &spec, None, &|_| {}).unwrap();
    for p in &whole.points {
        let back = parse_atlas_row(&atlas_row(p)).unwrap();
        assert_eq!(atlas_row(&back), atlas_row(p));
        assert_eq!(back.z, p.z);
    }
    // Row 0 whole, row 2 torn (one point of two): row 0 is kept, rows 1 and 2 computed.
    let done = vec![
        whole.points[0].clone(),
        whole.points[1].clone(),
        whole.points[4].clone(),
    ];
    let rows = Mutex::new(Vec::new());
    let resumed = compute_atlas_resuming(
        &base,
        &spec,
        None,
        done,
        &|r| rows.lock().unwrap().push(r[0].i),
        &|_| {},
    )
    .unwrap();
    assert_eq!(resumed.csv(), whole.csv());
    let mut rows = rows.into_inner().unwrap();
    rows.sort();
    assert_eq!(rows, vec![1, 2]);
    let merged = Atlas::merge_labelled(
        (1..=2)
            .map(|k| {
                let a = compute_atlas(&base, &spec, Some(Shard { k, n: 2 }), &|_| {}).unwrap();
                (format!("dir{k}"), a)
            })
            .collect(),
    )
    .unwrap();
    assert_eq!(merged.csv(), whole.csv());
}
