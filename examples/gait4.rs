//! Gait 4 of the paper (section 3.3: `A B C D E G I L`, at K = (35, 95) N m/rad), from the
//! embedded preset `gait4` (its description says what it gives). Newton shooting finds the
//! fixed point of the foot-strike step map; the example prints its multipliers and the energy
//! ledger of the periodic step: where the energy the hip and ankles put in goes (impacts, foot
//! resets), and how well the books close.
//!
//! `cargo run --release --example gait4`

use std::error::Error;

use biped::phases::WalkerConfig;
use biped::search::{find_fixed_point, NewtonOptions, WalkerMap};

fn main() -> Result<(), Box<dyn Error>> {
    let config = WalkerConfig::preset("gait4")?;
    println!("{}\n", config.description);
    let map = WalkerMap::new(config.clone())?;
    let fp = find_fixed_point(&map, &config.start.z, &NewtonOptions::default())?;
    let f = fp.floquet()?;
    let moduli: Vec<String> = f
        .multipliers
        .iter()
        .map(|m| format!("{:.4}", m.modulus))
        .collect();
    println!("|multipliers| {} -> stable: {}", moduli.join(" "), f.stable);
    let step = fp
        .step
        .record
        .as_ref()
        .ok_or("the walker map gives a step record")?;
    println!("gait {}: {}", step.gait.name, step.sequence);
    let l = &step.ledger;
    println!("energy ledger of one step (J):");
    println!("  hip work        {:>+10.6}", l.w_hip);
    println!(
        "  ankle work      {:>+10.6} {:>+10.6}",
        l.w_ankle[0], l.w_ankle[1]
    );
    println!("  damping         {:>+10.6}", l.w_damping);
    println!("  impacts         {:>+10.6}", l.impacts);
    println!("  foot resets     {:>+10.6}", l.foot_resets);
    println!(
        "  change in KE+PE {:>+10.6}",
        l.d_kinetic + l.d_potential + l.d_spring
    );
    println!("  residual        {:>+10.2e}", l.residual);
    if let Some(sr) = step.specific_resistance {
        println!("specific resistance {sr:.4}");
    }
    Ok(())
}
