//! Gait 3 of the paper (section 3.3: `A B C D F H I J M`, at K = (93, 100) N m/rad), from the
//! embedded preset `gait3` (its description says what it gives). Newton shooting finds the
//! fixed point of the foot-strike step map; the example prints the multipliers and the phases
//! of the periodic step, each with its share of the step time.
//!
//! `cargo run --release --example gait3`

use std::error::Error;

use biped::phases::WalkerConfig;
use biped::search::{find_fixed_point, NewtonOptions, StepMap, WalkerMap};

fn main() -> Result<(), Box<dyn Error>> {
    let config = WalkerConfig::preset("gait3")?;
    println!("{}\n", config.description);
    let map = WalkerMap::new(config.clone())?;
    let fp = find_fixed_point(&map, &config.start.z, &NewtonOptions::default())?;
    println!("fixed point after {} Newton iterations:", fp.iterations);
    for (name, z) in map.names().iter().zip(&fp.z) {
        println!("  {name:<10} {z:>12.8}");
    }
    let f = fp.floquet()?;
    for m in &f.multipliers {
        println!("  multiplier {:>9.5} {:+.5}i", m.re, m.im);
    }
    println!("stable: {}", f.stable);
    let step = fp
        .step
        .record
        .as_ref()
        .ok_or("the walker map gives a step record")?;
    println!("\ngait {}: {}", step.gait.name, step.sequence);
    for phase in &step.phases {
        let share = 100.0 * phase.duration / step.step_time;
        println!(
            "  {:<28} {:>7.4} s  {share:>5.1}%",
            phase.label, phase.duration
        );
    }
    Ok(())
}
