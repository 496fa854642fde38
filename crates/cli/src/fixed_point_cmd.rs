//! `biped fixed-point`: a period-one gait and its Floquet multipliers.

use clap::Args;
use gait_search::{find_fixed_point, FixedPoint, JacobianMethod, NewtonError};
use serde_json::{json, Value};

use crate::progress::Watched;
use crate::walker_args::{newton_options, subject, Subject, WalkerArgs};
use crate::{wln, UserError};

/// Arguments of `biped fixed-point`.
#[derive(Args, Debug)]
pub struct FixedPointArgs {
    #[command(flatten)]
    walker: WalkerArgs,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
    /// How Newton and the Floquet multipliers get dP/dz: `variational` (the variational
    /// equations with saltation matrices: the simplest walker, `--model compass-gait`, and the
    /// general engine at its foot-strike section with the trailing foot in the air),
    /// `differences` (central differences, every model), or `auto` (variational wherever it
    /// exists, else, and where it fails, differences).
    #[arg(long, value_enum, default_value_t = JacobianArg::Auto)]
    jacobian: JacobianArg,
}

/// `--jacobian`.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum JacobianArg {
    /// Variational where it exists, else central differences.
    Auto,
    /// The variational equations with saltation matrices.
    Variational,
    /// Central differences.
    Differences,
}

impl JacobianArg {
    fn method(self) -> JacobianMethod {
        match self {
            JacobianArg::Auto => JacobianMethod::Auto,
            JacobianArg::Variational => JacobianMethod::Variational,
            JacobianArg::Differences => JacobianMethod::Differences,
        }
    }
}

/// The JSON of a fixed point (also used by `reproduce`).
pub fn fixed_point_json(subject: &Subject, fp: &FixedPoint) -> Value {
    let names = subject.map().names();
    let fl = fp.floquet().ok();
    let rec = fp.step.record.as_ref();
    let fixed: serde_json::Map<String, Value> = names
        .iter()
        .zip(&fp.z)
        .map(|(n, v)| (n.clone(), json!(v)))
        .collect();
    let (step_length, gait, sequence) = match subject {
        Subject::Simplest(_) => (2.0 * fp.z[0].sin(), Value::Null, json!("heel-strike")),
        Subject::Compass(..) => (fp.step.step_length, Value::Null, json!("foot-strike")),
        Subject::Walker(..) | Subject::Section(..) => (
            fp.step.step_length,
            json!(rec.map(|r| r.gait.name.clone())),
            json!(rec.map(|r| r.sequence.clone())),
        ),
    };
    json!({
        "model": subject.label(),
        "converged": true,
        "fixed_point": fixed,
        "multipliers": fl.as_ref().map(|f| f.multipliers.iter().map(|m| vec![m.re, m.im]).collect::<Vec<_>>()),
        "max_multiplier": fl.as_ref().map(|f| f.dominant_modulus),
        "stable": fl.as_ref().map(|f| f.stable),
        "gait": gait,
        "gait_exact": rec.map(|r| r.gait.exact),
        "sequence": sequence,
        "step_length": step_length,
        "step_time": fp.step.step_time,
        "velocity": step_length / fp.step.step_time,
        // The reduced compass path is passive: no actuator work.
        "specific_resistance": match subject {
            Subject::Compass(..) => Some(0.0),
            _ => rec.and_then(|r| r.specific_resistance),
        },
        "residual": fp.residual,
        "newton": {"iterations": fp.iterations, "residuals": fp.residuals, "evaluations": fp.evaluations, "jacobian": fp.jacobian_method.name()},
    })
}

/// `biped fixed-point`.
/// The report, and whether a fixed point was found (else the exit code is 1).
pub fn fixed_point(args: &FixedPointArgs) -> Result<(String, bool), UserError> {
    let s = subject(&args.walker)?;
    let guess = s.guess(&args.walker)?;
    let watched = Watched::new(s.map(), "fixed-point");
    let newton = gait_search::NewtonOptions {
        jacobian: args.jacobian.method(),
        ..newton_options(&args.walker)
    };
    let result = find_fixed_point(&watched, &guess, &newton);
    watched.finish();
    if let Err(NewtonError::NoVariationalJacobian) = result {
        return Err(UserError(format!(
            "--jacobian variational: {} has no variational equations (they exist for \
             --model simplest-walker, --model compass-gait and the general engine's \
             foot-strike section with the trailing foot in the air; use --jacobian \
             differences)",
            s.label()
        )));
    }
    let mut out = String::new();
    match result {
        Ok(fp) => {
            let v = fixed_point_json(&s, &fp);
            if args.json {
                return Ok((format!("{v}\n"), true));
            }
            wln!(
                out,
                "{}: fixed point after {} Newton iterations (residual {:.2e})",
                s.label(),
                fp.iterations,
                fp.residual
            );
            for (n, z) in s.map().names().iter().zip(&fp.z) {
                wln!(out, "  {n:<12} {z:>14.9}");
            }
            wln!(
                out,
                "  multipliers from the {} Jacobian",
                fp.jacobian_method.name()
            );
            if let Some(ms) = v["multipliers"].as_array() {
                for m in ms {
                    wln!(
                        out,
                        "  multiplier   {:>12.6} {:+.6}i",
                        m[0].as_f64().unwrap_or(0.0),
                        m[1].as_f64().unwrap_or(0.0)
                    );
                }
            }
            wln!(
                out,
                "  stable: {}  gait: {}  sequence: {}",
                v["stable"],
                v["gait"],
                v["sequence"]
            );
            wln!(
                out,
                "  step length {:.6}  step time {:.6}  velocity {:.6}  specific resistance {}",
                v["step_length"].as_f64().unwrap_or(f64::NAN),
                fp.step.step_time,
                v["velocity"].as_f64().unwrap_or(f64::NAN),
                v["specific_resistance"]
            );
            Ok((out, true))
        }
        Err(e) => {
            if args.json {
                return Ok((
                    format!(
                        "{}\n",
                        json!({"model": s.label(), "converged": false, "error": e.to_string(), "guess": guess})
                    ),
                    false,
                ));
            }
            wln!(
                out,
                "{}: no fixed point found from {guess:?}: {e}",
                s.label()
            );
            Ok((out, false))
        }
    }
}
