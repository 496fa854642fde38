//! Gait 1 of the paper (section 3.3: `A B C D F H K`, at K = (20, 36) N m/rad), from the
//! embedded preset `gait1` (`biped config --preset gait1` shows it). Newton shooting looks for
//! a fixed point of the foot-strike step map from the preset's start; where there is none, a
//! walker that fails is an outcome, not an error: the example simulates one step from the
//! start and prints what happened (its phase sequence and how it ended), then exits with code 1.
//!
//! `cargo run --release --example gait1`

use std::error::Error;

use biped::phases::{Simulator, WalkerConfig};
use biped::search::{find_fixed_point, NewtonOptions, WalkerMap};

fn main() -> Result<(), Box<dyn Error>> {
    let config = WalkerConfig::preset("gait1")?;
    println!("{}\n", config.description);
    let map = WalkerMap::new(config.clone())?;
    match find_fixed_point(&map, &config.start.z, &NewtonOptions::default()) {
        Ok(fp) => {
            let f = fp.floquet()?;
            println!("fixed point {:?}", fp.z);
            println!(
                "largest |multiplier| {:.4}, stable: {}",
                f.dominant_modulus, f.stable
            );
            Ok(())
        }
        Err(newton) => {
            // One free step from the start: phase by phase, and how the step ended.
            let sim = Simulator::new(config)?;
            let run = sim.simulate(&sim.start_state()?, 1)?;
            for step in &run.steps {
                for phase in &step.phases {
                    println!(
                        "  {:>8.4} s  {:<24} {:.4} s",
                        phase.t, phase.label, phase.duration
                    );
                }
                match &step.failure {
                    Some(f) => println!(
                        "the step failed at {:.4} s: {}, {}",
                        f.t,
                        f.kind.name(),
                        f.detail
                    ),
                    None => println!("the step reached foot-strike: {}", step.sequence),
                }
            }
            Err(format!("no gait 1 from the preset's start: {newton}").into())
        }
    }
}
