//! The margin of a constraint that an impact lets go (`gait_search::imposed::margins`,
//! `Quantity::ReleaseImpulse`): its impulse in the solve that still holds it, against the
//! velocity with which it leaves in the solve that lets it go (`Quantity::Separation`). For a
//! single release the two must agree in sign whatever the state before the impact: the dropped
//! row's velocity is `-I_r / (A^-1)_rr` with `A = Phi M^-1 Phi^T` of the set that holds it
//! and `(A^-1)_rr > 0` (block elimination of eq. 15).
//!
//! The orbit is one of `docs/gait1-orbits` (`B C D F H K`, whose K releases the trailing heel
//! heel1), with the velocities at the start of K's segment reversed or not and perturbed at random, so
//! that the walker arrives at K in many directions: both signs occur, and every pair agrees.

use contact_phases::sequence::SequenceSpec;
use contact_phases::{Simulator, WalkerConfig};
use gait_search::imposed::{ImposedWalker, MarginOptions, Quantity};
use gait_search::shooting::Orbit;
use rand::{Rng, SeedableRng};

fn read_orbit(text: &str) -> Orbit {
    let mut orbit = Orbit {
        x: vec![],
        t: vec![],
        p: vec![],
    };
    let nums = |r: &str| -> Vec<f64> { r.split_whitespace().map(|v| v.parse().unwrap()).collect() };
    for l in text.lines() {
        let (k, rest) = l.split_once(' ').unwrap_or((l, ""));
        match k {
            "t" => orbit.t = nums(rest),
            "x" => orbit.x.push(nums(rest)),
            _ => {}
        }
    }
    orbit
}

#[test]
fn a_single_release_has_the_sign_of_its_separation() {
    let dir = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../docs/gait1-orbits/s4-torques"
    );
    let cfg = WalkerConfig::from_toml_str(&std::fs::read_to_string(format!("{dir}.toml")).unwrap())
        .unwrap();
    // The configuration holds the orbit's free values: no free parameters here.
    let base = read_orbit(&std::fs::read_to_string(format!("{dir}.orbit")).unwrap());
    let sim = Simulator::new(cfg).unwrap();
    let spec = SequenceSpec::parse("B C D F H K", sim.walker()).unwrap();
    let mut model = ImposedWalker::new(sim, spec, vec![]);
    model.derive_plan(&base).unwrap();
    let n = model.simulator().walker().dof();
    // The segment K ends.
    let k_seg = base.x.len() - 1;
    let mut rng = rand::rngs::StdRng::seed_from_u64(7);
    let (mut pos, mut neg, mut pairs) = (0, 0, 0);
    for trial in 0..24 {
        let mut orbit = base.clone();
        if trial > 0 {
            let scale = if trial % 2 == 0 { -1.0 } else { 1.0 };
            for v in &mut orbit.x[k_seg][n..2 * n] {
                *v = scale * *v + rng.random_range(-2.0..2.0);
            }
        }
        let Ok(m) = model.margins(&orbit, &MarginOptions::default()) else {
            continue;
        };
        for e in m.entries.iter().filter(|e| e.segment == k_seg) {
            let Quantity::ReleaseImpulse(p) = e.quantity else {
                continue;
            };
            let sep = m
                .entries
                .iter()
                .find(|s| s.segment == k_seg && s.quantity == Quantity::Separation(p))
                .expect("a separation entry for each release");
            eprintln!(
                "trial {trial}: {p:?} release impulse {:+.3e}, separation {:+.3e}",
                e.value, sep.value
            );
            assert!(
                e.value.signum() == sep.value.signum(),
                "trial {trial}: {} vs {}",
                e.value,
                sep.value
            );
            pairs += 1;
            if e.value > 0.0 {
                pos += 1;
            } else {
                neg += 1;
            }
        }
    }
    assert!(pairs >= 12, "{pairs} pairs");
    assert!(pos > 0 && neg > 0, "{pos} positive, {neg} negative");
}
