//! The walker with its phase sequence imposed, solved by multiple shooting
//! (`gait_search::imposed`), against the free hybrid engine: the printed sequence of each
//! walking preset's period-one gait, imposed, must give back the fixed point that single
//! shooting on the free engine's step map finds, to 1e-8, from the free step and from a guess
//! perturbed by 1e-3 (issue 12, item 5).

use contact_phases::record::sequence_text;
use contact_phases::section_from_state;
use contact_phases::sequence::SequenceSpec;
use contact_phases::WalkerConfig;
use gait_search::imposed::{solve_imposed, ImposedWalker};
use gait_search::shooting::{Orbit, ShootingOptions};
use gait_search::{find_fixed_point, NewtonOptions, StepMap, WalkerMap};

struct Case {
    model: ImposedWalker,
    guess: Orbit,
    z: Vec<f64>,
    text: String,
}

fn case(preset: &str) -> Case {
    let map = WalkerMap::new(WalkerConfig::preset(preset).unwrap()).unwrap();
    let fp = find_fixed_point(&map, map.start(), &NewtonOptions::default()).unwrap();
    assert!(
        fp.residual < 1e-10,
        "{preset}: fixed point residual {:e}",
        fp.residual
    );
    let sim = map.simulator().clone();
    let start = sim.state_from_section(map.trailing(), &fp.z).unwrap();
    let (rec, _) = sim.step(&start).unwrap();
    let text = sequence_text(&rec.phases);
    let spec = SequenceSpec::parse(&text, sim.walker()).unwrap();
    let mut model = ImposedWalker::new(sim, spec, vec![]);
    let guess = model.guess_from_step(&start).unwrap();
    Case {
        model,
        guess,
        z: fp.z,
        text,
    }
}

fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn check(preset: &str, perturb: f64) {
    let Case {
        mut model,
        mut guess,
        z,
        text,
    } = case(preset);
    for (k, x) in guess.x.iter_mut().enumerate() {
        for (j, v) in x.iter_mut().enumerate() {
            *v += perturb * if (j + k) % 2 == 0 { 1.0 } else { -1.0 };
        }
    }
    for t in &mut guess.t {
        *t *= 1.0 + perturb;
    }
    let sol = solve_imposed(&mut model, &guess, &ShootingOptions::default()).unwrap();
    assert!(
        sol.converged(),
        "{preset} `{text}`: {:?} after {} iterations, residual {:e}",
        sol.stop,
        sol.iterations,
        sol.residual
    );
    let section = model.section_state(&sol.orbit).unwrap();
    let (_, zs) = section_from_state(model.simulator().walker(), &section);
    let d = distance(&zs, &z);
    eprintln!(
        "{preset}: {} segments, {} iterations, {} shots, |z - z*| = {d:e}",
        sol.orbit.x.len(),
        sol.iterations,
        sol.shots
    );
    assert!(d < 1e-8, "{preset}: section {zs:?} vs fixed point {z:?}");
    // The free engine from the solved section follows the imposed sequence back to it.
    let sim = model.simulator();
    let (rec, next) = sim.step(&section).unwrap();
    assert_eq!(sequence_text(&rec.phases), text, "{preset}");
    let (_, zn) = section_from_state(sim.walker(), &next.unwrap());
    assert!(
        distance(&zn, &zs) < 1e-8,
        "{preset}: free step from the orbit"
    );
}

#[test]
fn the_compass_gait_imposed_comes_back_to_its_fixed_point() {
    check("compass-gait", 0.0);
    check("compass-gait", 1e-3);
}

#[test]
fn the_gait5_preset_imposed_comes_back_to_its_fixed_point() {
    check("gait5", 0.0);
    check("gait5", 1e-3);
}

#[test]
fn the_prototype_imposed_comes_back_to_its_fixed_point() {
    check("prototype", 0.0);
    check("prototype", 1e-3);
}

#[test]
fn map_dims_are_the_sections() {
    let map = WalkerMap::new(WalkerConfig::preset("gait5").unwrap()).unwrap();
    assert_eq!(map.dim(), map.start().len());
}
