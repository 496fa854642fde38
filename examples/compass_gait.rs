//! The compass gait (Goswami, Thuilot & Espiau 1998) walking passively down its slope, found two
//! ways: through the general seven-link engine (the `compass-gait` preset, its knees and feet
//! removed, its coordinates held by KKT multipliers) and through the reduced 2-DoF path
//! `CompassGait` (a closed-form Lagrangian and the angular-momentum impact law). The two step
//! maps are the same map: the fixed points and multipliers agree (test `compass_reduced_path`).
//!
//! `cargo run --release --example compass_gait`

use std::error::Error;
use std::time::Instant;

use biped::phases::WalkerConfig;
use biped::search::{find_fixed_point, CompassGait, NewtonOptions, StepMap, WalkerMap};

fn main() -> Result<(), Box<dyn Error>> {
    let config = WalkerConfig::preset("compass-gait")?;
    println!("{}\n", config.description);
    let general = WalkerMap::new(config.clone())?;
    let reduced = CompassGait::from_config(&config)?;
    let maps: [(&str, &dyn StepMap); 2] =
        [("general engine", &general), ("reduced path", &reduced)];
    let mut found = Vec::new();
    for (label, map) in maps {
        let t = Instant::now();
        let fp = find_fixed_point(map, &config.start.z, &NewtonOptions::default())?;
        let f = fp.floquet()?;
        println!(
            "{label}: fixed point in {:.1} ms ({} step maps)",
            t.elapsed().as_secs_f64() * 1e3,
            fp.evaluations
        );
        for (name, z) in map.names().iter().zip(&fp.z) {
            println!("  {name:<8} {z:>13.9}");
        }
        let moduli: Vec<String> = f
            .multipliers
            .iter()
            .map(|m| format!("{:.6}", m.modulus))
            .collect();
        println!(
            "  |multipliers| {}; v = {:.5} l/s",
            moduli.join(" "),
            fp.step.step_length / fp.step.step_time
        );
        found.push(fp.z);
    }
    let diff = found[0]
        .iter()
        .zip(&found[1])
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    println!("\nlargest difference between the two fixed points: {diff:.1e}");
    Ok(())
}
