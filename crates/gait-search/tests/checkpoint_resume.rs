//! Shards that do not belong together are refused by the merge, naming the part at fault
//! (issue 14). The resuming of grids from checkpointed points, whose rows are the CLI's file
//! format, is tested beside that format: `crates/cli/src/grid_io/tests.rs`.

use gait_search::basin::{compute_basin, Basin, BasinSpec};
use gait_search::grid::Shard;
use gait_search::SimplestWalker;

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
