//! Resuming grids from checkpointed points (issue 14): `compute_basin_resuming` and
//! `compute_atlas_resuming` given part of a run's points compute only the rest and return the
//! uninterrupted result exactly; the rows written to a partial file read back to the same bits;
//! points that are not grid points of the run, unknown outcomes and shards that do not belong
//! together are refused, naming the part at fault.

use std::sync::Mutex;

use contact_phases::WalkerConfig;
use gait_search::atlas::{self, compute_atlas, compute_atlas_resuming, Atlas, AtlasSpec, Axis};
use gait_search::basin::{self, compute_basin, compute_basin_resuming, Basin, BasinSpec};
use gait_search::grid::Shard;
use gait_search::{NewtonOptions, SimplestWalker, WalkerMapOptions};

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
        assert_eq!(
            basin::parse_row(&basin::row(c, spec.max_steps)).unwrap(),
            *c
        );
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
    assert_eq!(resumed.to_csv(), whole.to_csv());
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
    let line = basin::row(&whole.cells[0], 15);
    let parts: Vec<&str> = line.split(',').collect();
    let bad = format!("{},xyzzy,{}", parts[..5].join(","), parts[6]);
    assert!(basin::parse_row(&bad).unwrap_err().contains("xyzzy"));
}

#[test]
fn basin_merge_names_the_part_at_fault() {
    let (map, z, spec) = basin_setup();
    let parts: Vec<(String, Basin)> = (1..=2)
        .map(|k| {
            let b = compute_basin(&map, &z, &spec, Some(Shard { k, n: 2 }), &|_| {}).unwrap();
            (format!("dir{k}"), b)
        })
        .collect();
    assert!(Basin::merge_labelled(parts.clone()).is_ok());
    let mut other = parts.clone();
    other[1].1.provenance = Some(gait_search::checkpoint::Provenance {
        kind: "basin".into(),
        spec: "0123456789abcdef".into(),
        title: String::new(),
    });
    let e = Basin::merge_labelled(other).unwrap_err().to_string();
    assert!(e.contains("dir2") && e.contains("another run"), "{e}");
    let mut moved = parts.clone();
    moved[1].1.cells[0].b = 7.0;
    let e = Basin::merge_labelled(moved).unwrap_err().to_string();
    assert!(e.contains("dir2") && e.contains("not a grid point"), "{e}");
    let twice = vec![parts[0].clone(), parts[0].clone()];
    let e = Basin::merge_labelled(twice).unwrap_err().to_string();
    assert!(e.contains("given twice"), "{e}");
    // Nonsense shard numbers (as an edited basin.json may hold) are refused, not a panic.
    for (k, n) in [(0, 2), (3, 2), (1, 0), (1, usize::MAX)] {
        let mut odd = parts.clone();
        odd[0].1.shard = Some(Shard { k, n });
        let e = Basin::merge_labelled(odd).unwrap_err().to_string();
        assert!(e.contains("dir"), "{k}/{n}: {e}");
    }
    let mut alone = vec![parts[0].clone()];
    alone[0].1.shard = Some(Shard {
        k: 1,
        n: usize::MAX,
    });
    let e = Basin::merge_labelled(alone).unwrap_err().to_string();
    assert!(e.contains("dir1"), "{e}");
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
        let back = atlas::parse_row(&atlas::row(p)).unwrap();
        assert_eq!(atlas::row(&back), atlas::row(p));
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
    assert_eq!(resumed.to_csv(), whole.to_csv());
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
    assert_eq!(merged.to_csv(), whole.to_csv());
}
