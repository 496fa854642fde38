//! MODEL.md 6b variants reach the imposed-sequence solver through the model and the impact
//! pieces it shares with the free engine: with feet of their own inertia (variant 2,
//! `walker.foot.inertia`) the prototype's sequence imposed gives back the free engine's fixed
//! point of that walker, to 1e-8, and that fixed point is not the point-mass walker's.

use contact_phases::record::sequence_text;
use contact_phases::sequence::SequenceSpec;
use contact_phases::{section_from_state, WalkerConfig};
use gait_search::imposed::{solve_imposed, ImposedWalker};
use gait_search::shooting::ShootingOptions;
use gait_search::{find_fixed_point, NewtonOptions, WalkerMap};

fn fixed_point(cfg: WalkerConfig) -> (WalkerMap, Vec<f64>) {
    let map = WalkerMap::new(cfg).unwrap();
    let fp = find_fixed_point(&map, map.start(), &NewtonOptions::default()).unwrap();
    assert!(fp.residual < 1e-10, "residual {:e}", fp.residual);
    (map, fp.z)
}

#[test]
fn feet_with_inertia_imposed_come_back_to_their_free_fixed_point() {
    let (_, z0) = fixed_point(WalkerConfig::preset("prototype").unwrap());
    let mut cfg = WalkerConfig::preset("prototype").unwrap();
    cfg.walker.foot.inertia = 1e-4;
    let (map, z) = fixed_point(cfg);
    let shift = z
        .iter()
        .zip(&z0)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    println!("fixed point moved by {shift:e} with the foot inertia");
    assert!(shift > 1e-6);
    let sim = map.simulator().clone();
    let start = sim.state_from_section(map.trailing(), &z).unwrap();
    let (rec, _) = sim.step(&start).unwrap();
    let text = sequence_text(&rec.phases);
    let spec = SequenceSpec::parse(&text, sim.walker()).unwrap();
    let mut model = ImposedWalker::new(sim, spec, vec![]);
    let guess = model.guess_from_step(&start).unwrap();
    let sol = solve_imposed(&mut model, &guess, &ShootingOptions::default()).unwrap();
    assert!(sol.converged(), "{:?}", sol.stop);
    let section = model.section_state(&sol.orbit).unwrap();
    let (_, zs) = section_from_state(model.simulator().walker(), &section);
    let d = zs
        .iter()
        .zip(&z)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    println!("`{text}` imposed: |z - z*| = {d:e}");
    assert!(d < 1e-8, "{zs:?} vs {z:?}");
}
