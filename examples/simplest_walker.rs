//! The simplest walking model of Garcia, Chatterjee, Ruina & Coleman (1998): a point-mass hip
//! on massless legs with infinitesimal point feet, down a slope of 0.009 rad. Newton shooting
//! from the paper's asymptotic estimate finds the long-period gait; its two Floquet multipliers
//! are compared with those of the SciPy peer in `shared/peers` (-0.190099841 +/- 0.557598777 i,
//! DOP853 at rtol 1e-12, central differences).
//!
//! `cargo run --release --example simplest_walker`

use std::error::Error;

use biped::search::{find_fixed_point, NewtonOptions, SimplestWalker};

fn main() -> Result<(), Box<dyn Error>> {
    let slope = 0.009;
    let walker = SimplestWalker::new(slope)?;
    let guess = SimplestWalker::asymptotic_gait(slope);
    println!(
        "asymptotic estimate (theta, theta') = ({:.7}, {:.7})",
        guess[0], guess[1]
    );
    let fp = find_fixed_point(&walker, &guess, &NewtonOptions::default())?;
    println!(
        "fixed point        (theta, theta') = ({:.9}, {:.9}) after {} Newton iterations",
        fp.z[0], fp.z[1], fp.iterations
    );
    println!(
        "step time {:.6} sqrt(l/g), step length {:.6} l",
        fp.step.step_time, fp.step.step_length
    );
    let f = fp.floquet()?;
    for m in &f.multipliers {
        println!(
            "multiplier {:+.9} {:+.9}i  |m| = {:.6}",
            m.re, m.im, m.modulus
        );
    }
    let peer = (-0.190099841_f64, 0.557598777_f64);
    let m = &f.multipliers[0];
    println!(
        "vs the SciPy peer: |d re| = {:.1e}, |d im| = {:.1e}",
        (m.re - peer.0).abs(),
        (m.im.abs() - peer.1).abs()
    );
    println!("stable: {}", f.stable);
    Ok(())
}
