//! Gait 5 of the paper (section 3.3: `B C D E G I J M`, at K = (40, 95) N m/rad), from the
//! embedded preset `gait5`. Newton shooting finds the fixed point of the foot-strike step map and
//! its Floquet multipliers; then the simulator walks 12 steps from a perturbed fixed point, and
//! the distance to the fixed point shrinks step by step as the largest multiplier says.
//!
//! `cargo run --release --example gait5`

use std::error::Error;

use biped::phases::{Simulator, WalkerConfig};
use biped::search::{find_fixed_point, NewtonOptions, WalkerMap};

fn main() -> Result<(), Box<dyn Error>> {
    let config = WalkerConfig::preset("gait5")?;
    println!("{}\n", config.description);
    let map = WalkerMap::new(config.clone())?;
    let fp = find_fixed_point(&map, &config.start.z, &NewtonOptions::default())?;
    let f = fp.floquet()?;
    println!("fixed point {:?}", fp.z);
    println!(
        "largest |multiplier| {:.4}, stable: {}",
        f.dominant_modulus, f.stable
    );
    let step = fp
        .step
        .record
        .as_ref()
        .ok_or("the walker map gives a step record")?;
    if let (Some(v), Some(sr)) = (step.velocity, step.specific_resistance) {
        println!(
            "gait {}: v = {v:.4} l/s, specific resistance {sr:.4}",
            step.gait.name
        );
    }

    // Walk from the fixed point with the first angle off by 0.01 rad.
    let mut z = fp.z.clone();
    z[0] += 0.01;
    let sim = Simulator::new(config.clone())?;
    let run = sim.simulate(&sim.state_from_section(config.start.trailing, &z)?, 12)?;
    println!("\nstep  {:<64} |z - z*|", "sequence");
    for s in &run.steps {
        let dist = match &s.section {
            Some(zk) => zk
                .iter()
                .zip(&fp.z)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max),
            None => f64::NAN,
        };
        println!("{:>4}  {:<64} {dist:.3e}", s.index, s.sequence);
    }
    if let Some(fail) = run.steps.last().and_then(|s| s.failure.as_ref()) {
        println!("the walk ended: {} ({})", fail.kind.name(), fail.detail);
    }
    Ok(())
}
