//! The cost of one step map, one variational Jacobian and one central-difference Jacobian at a
//! preset's fixed point, for an instruction count that does not depend on the machine's load
//! (wall-clock ratios on a shared 2-core machine vary by 1.5x from run to run):
//!
//! ```sh
//! cargo build --release --example jacobian_cost
//! for m in none step variational differences; do
//!   valgrind --tool=callgrind --callgrind-out-file=/tmp/cg.$m \
//!     target/release/examples/jacobian_cost gait5 $m 2>&1 | grep refs
//! done
//! ```
//!
//! Every mode first finds the fixed point; `none` stops there, so each mode's count less
//! `none`'s is the cost of that one operation. A third argument `z1,z2,..` (the fixed point
//! as `none` prints it) skips that search, for a profile of the operation alone. The criterion benchmark of the same operations
//! is `cargo bench --bench jacobian`.

use biped::phases::WalkerConfig;
use biped::search::{
    central_differences, find_fixed_point, JacobianMethod, JacobianOptions, NewtonOptions, StepMap,
    WalkerMap,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let (Some(preset), Some(mode)) = (args.get(1), args.get(2)) else {
        return Err("usage: jacobian_cost PRESET none|step|variational|differences".into());
    };
    let map = WalkerMap::new(WalkerConfig::preset(preset)?)?;
    // A third argument, `z1,z2,..`, skips the fixed point (a profile of the operation alone).
    let z = match args.get(3) {
        Some(text) => text
            .split(',')
            .map(|x| x.trim().parse::<f64>())
            .collect::<Result<Vec<_>, _>>()?,
        None => find_fixed_point(&map, map.start(), &NewtonOptions::default())?.z,
    };
    match mode.as_str() {
        "none" => {}
        "step" => {
            map.apply(&z)?;
        }
        "variational" => {
            let opts = JacobianOptions {
                method: JacobianMethod::Variational,
                ..JacobianOptions::default()
            };
            map.jacobian(&z, &opts)?;
        }
        "differences" => {
            central_differences(&map, &z, 1e-6)?;
        }
        other => return Err(format!("unknown mode {other}").into()),
    }
    let text: Vec<String> = z.iter().map(|v| format!("{v:e}")).collect();
    println!("{preset} {mode} at z = {}", text.join(","));
    Ok(())
}
