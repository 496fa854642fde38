//! A gait's branch continued over a grid (`gait_search::branch_atlas`, issue 13 item 6), on the
//! compass gait's reduced path (fast): each node's fixed point is the one the row-seeded atlas
//! (`compute_atlas`, Newton from the configuration's start and along each row) finds there, to
//! 1e-9; the start node is solved from the start and every other found node from a solved
//! neighbour; nodes where the passive gait cannot exist (level or uphill ground) are not on the
//! branch; the result is the same, bit for bit, on one thread and on two.

use contact_phases::WalkerConfig;
use gait_search::atlas::{compute_atlas, Atlas, AtlasSpec, Axis};
use gait_search::branch_atlas::{branch_atlas, overlap};
use gait_search::summary::summarize_with;
use gait_search::{CompassMapOptions, NewtonOptions};

fn spec() -> AtlasSpec<CompassMapOptions> {
    AtlasSpec {
        axes: vec![
            Axis {
                path: "slope".into(),
                values: (0..10).map(|k| -0.01 + 0.01 * k as f64).collect(),
            },
            Axis {
                path: "walker.hip_mass".into(),
                values: (0..5).map(|k| 0.3 + 0.1 * k as f64).collect(),
            },
        ],
        ties: vec![],
        newton: NewtonOptions::default(),
        map: CompassMapOptions::default(),
        settle_steps: 0,
    }
}

fn run(threads: usize, base: &WalkerConfig, z: &[f64]) -> Atlas {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(|| branch_atlas(base, z, &spec(), &|_| {}).unwrap())
}

#[test]
fn the_branch_goes_from_neighbour_to_neighbour_and_finds_the_row_atlas_fixed_points() {
    let base = WalkerConfig::preset("compass-gait").unwrap();
    let z = summarize_with(&CompassMapOptions::default(), &base)
        .unwrap()
        .z;
    let a = run(2, &base, &z);
    let rows = compute_atlas(&base, &spec(), None, &|_| {}).unwrap();
    assert_eq!(a.points.len(), 50);
    // The start node: the grid values nearest the preset's (slope 0.0525, hip mass 0.5).
    let first = a.points.iter().find(|p| p.note == "start").unwrap();
    assert!(
        (first.a - 0.05).abs() < 1e-12 && (first.b - 0.5).abs() < 1e-12,
        "{first:?}"
    );
    let mut found = 0;
    for (p, q) in a.points.iter().zip(&rows.points) {
        assert_eq!(
            (p.a.to_bits(), p.b.to_bits()),
            (q.a.to_bits(), q.b.to_bits())
        );
        if p.a <= 0.0 {
            assert!(!p.found, "a passive gait on level or uphill ground: {p:?}");
        }
        if !p.found {
            continue;
        }
        found += 1;
        assert!(
            p.note == "start"
                || ["row above", "row below", "column left", "column right"]
                    .contains(&p.note.as_str()),
            "{}",
            p.note
        );
        if q.found {
            for (x, y) in p.z.iter().zip(&q.z) {
                assert!((x - y).abs() < 1e-9, "{p:?} {q:?}");
            }
            assert_eq!(p.gait, q.gait);
        }
    }
    eprintln!("{found} of 50 nodes on the branch");
    assert!(found >= 30, "{found}");
    // One thread, the same bits.
    let b = run(1, &base, &z);
    for (p, q) in a.points.iter().zip(&b.points) {
        assert_eq!(p.note, q.note);
        assert_eq!(p.z.len(), q.z.len());
        for (x, y) in p.z.iter().zip(&q.z) {
            assert_eq!(x.to_bits(), y.to_bits());
        }
    }
    // A branch overlaps itself nowhere: one gait, not two.
    assert_eq!(overlap(&a, &b), Some(vec![]));
}
