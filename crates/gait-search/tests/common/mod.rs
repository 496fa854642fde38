//! Shared by the imposed-sequence tests: a free fixed point with the sequence its step walks
//! imposed, and the check that multiple shooting on that sequence comes back to it.
#![allow(dead_code)] // each test file uses a part

use contact_phases::record::sequence_text;
use contact_phases::section_from_state;
use contact_phases::sequence::SequenceSpec;
use contact_phases::{FullState, WalkerConfig};
use gait_search::imposed::{solve_imposed, ImposedWalker};
use gait_search::shooting::{Orbit, ShootingOptions};
use gait_search::{find_fixed_point, NewtonOptions, WalkerMap};

/// A free fixed point and the imposed walker of the sequence its step walks.
pub struct Case {
    pub model: ImposedWalker,
    /// The orbit guess from the free step at the fixed point.
    pub guess: Orbit,
    /// The free fixed point (section coordinates).
    pub z: Vec<f64>,
    /// The sequence the free step walks, as printed.
    pub text: String,
    /// The free step's start: the section state of `z`.
    pub start: FullState,
}

/// Newton on the free engine's step map of `cfg` from its start, then the free step from the
/// fixed point imposed (`label` names the case in failures).
pub fn case_from(cfg: WalkerConfig, label: &str) -> Case {
    let map = WalkerMap::new(cfg).unwrap();
    let fp = find_fixed_point(&map, map.start(), &NewtonOptions::default()).unwrap();
    assert!(
        fp.residual < 1e-10,
        "{label}: fixed point residual {:e}",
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
        start,
    }
}

pub fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Adds `perturb` with alternating signs to every segment start of `guess`.
pub fn perturb_starts(guess: &mut Orbit, perturb: f64) {
    for (k, x) in guess.x.iter_mut().enumerate() {
        for (j, v) in x.iter_mut().enumerate() {
            *v += perturb * if (j + k) % 2 == 0 { 1.0 } else { -1.0 };
        }
    }
}

/// Solves the imposed sequence from `guess` and checks that its section state is the free
/// fixed point `z` to 1e-8 and that the free engine's step from it walks `text` back to it.
pub fn comes_back(model: &mut ImposedWalker, guess: &Orbit, z: &[f64], text: &str, label: &str) {
    let sol = solve_imposed(model, guess, &ShootingOptions::default()).unwrap();
    assert!(
        sol.converged(),
        "{label} `{text}`: {:?} after {} iterations, residual {:e}",
        sol.stop,
        sol.iterations,
        sol.residual
    );
    let section = model.section_state(&sol.orbit).unwrap();
    let (_, zs) = section_from_state(model.simulator().walker(), &section);
    let d = distance(&zs, z);
    eprintln!(
        "{label}: {} segments, {} iterations, {} shots, |z - z*| = {d:e}",
        sol.orbit.x.len(),
        sol.iterations,
        sol.shots
    );
    assert!(d < 1e-8, "{label}: section {zs:?} vs fixed point {z:?}");
    // The free engine from the solved section follows the imposed sequence back to it.
    let sim = model.simulator();
    let (rec, next) = sim.step(&section).unwrap();
    assert_eq!(sequence_text(&rec.phases), text, "{label}");
    let (_, zn) = section_from_state(sim.walker(), &next.unwrap());
    assert!(
        distance(&zn, &zs) < 1e-8,
        "{label}: free step from the orbit"
    );
}
