//! Gait 2 of the paper (section 3.3: `A B C D F H I L`, at K = (50, 90) N m/rad), from the
//! embedded preset `gait2`. Newton shooting looks for a fixed point of the foot-strike step map;
//! the example prints the events of the step it ends on (the fixed point's step, or the failed
//! first step): every impact with its impulses, every contact released. Exit code 1 without a
//! fixed point.
//!
//! `cargo run --release --example gait2`

use std::error::Error;

use biped::phases::{Simulator, StepRecord, WalkerConfig};
use biped::search::{find_fixed_point, NewtonOptions, WalkerMap};

fn print_events(step: &StepRecord) {
    for e in &step.events {
        let impulses: Vec<String> = e
            .impulses
            .iter()
            .map(|(row, p)| format!("{row} {p:+.4}"))
            .collect();
        println!(
            "  {:>8.4} s  {:<28} impulses [{}] released [{}]",
            e.t,
            e.kind,
            impulses.join(", "),
            e.released
                .iter()
                .map(|u| u.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
}

fn main() -> Result<(), Box<dyn Error>> {
    let config = WalkerConfig::preset("gait2")?;
    println!("{}\n", config.description);
    let map = WalkerMap::new(config.clone())?;
    match find_fixed_point(&map, &config.start.z, &NewtonOptions::default()) {
        Ok(fp) => {
            let f = fp.floquet()?;
            println!(
                "fixed point, largest |multiplier| {:.4} (stable: {})",
                f.dominant_modulus, f.stable
            );
            if let Some(step) = &fp.step.record {
                println!("sequence {} (gait {})", step.sequence, step.gait.name);
                print_events(step);
            }
            Ok(())
        }
        Err(newton) => {
            let sim = Simulator::new(config)?;
            let run = sim.simulate(&sim.start_state()?, 1)?;
            println!("the first step from the start: {}", run.steps[0].sequence);
            print_events(&run.steps[0]);
            Err(format!("no gait 2 from the preset's start: {newton}").into())
        }
    }
}
