//! `biped continue`: a fixed point continued along one configuration field.

use std::path::{Path, PathBuf};

use clap::Args;
use gait_search::continuation::{continue_branch, ContinuationSpec};

use crate::grid_cmd::checked_ties;
use crate::plot::branch_picture;
use crate::progress::Progress;
use crate::walker_args::{field_config, newton_options, user, FieldMap, WalkerArgs};
use crate::{check, wln, UserError};

/// Arguments of `biped continue`.
#[derive(Args, Debug)]
pub struct ContinueArgs {
    #[command(flatten)]
    walker: WalkerArgs,
    /// The field continued.
    #[arg(long, default_value = "ankle.k_a")]
    param: String,
    /// The value to reach.
    #[arg(long, allow_hyphen_values = true, value_parser = check::finite)]
    to: f64,
    /// First step.
    #[arg(long, default_value_t = 1.0, value_parser = check::positive)]
    step: f64,
    /// Smallest step.
    #[arg(long, default_value_t = 1e-3, value_parser = check::positive)]
    min_step: f64,
    /// Largest step.
    #[arg(long, default_value_t = 5.0, value_parser = check::positive)]
    max_step: f64,
    /// Most points (at most 100000).
    #[arg(long, default_value_t = 500, value_parser = check::branch_points)]
    max_points: usize,
    /// Ties, e.g. "ankle.k_b = 1.8 * ankle.k_a" (repeatable).
    #[arg(long)]
    tie: Vec<String>,
    /// Output directory.
    #[arg(long, default_value = "out/continue")]
    out: PathBuf,
    /// Print the branch as JSON.
    #[arg(long)]
    json: bool,
}

/// `biped continue`.
pub fn continuation(args: &ContinueArgs) -> Result<String, UserError> {
    let (cfg, label, map) = field_config(&args.walker)?;
    let z0 = args
        .walker
        .guess
        .clone()
        .unwrap_or_else(|| cfg.start.z.clone());
    let ties = checked_ties(&args.tie, &cfg, &[("--param", args.param.as_str())])?;
    let p0 = gait_search::params::get(&cfg, &args.param)
        .map_err(|e| UserError(format!("--param {}: {e}", args.param)))?;
    let mut end = cfg.clone();
    gait_search::params::set_with_ties(&mut end, &[(args.param.clone(), args.to)], &ties).map_err(
        |e| {
            UserError(format!(
                "--to {:?}: {} = {:?} is not a valid configuration: {e}",
                args.to, args.param, args.to
            ))
        },
    )?;
    if args.to == p0 {
        return Err(UserError(format!(
            "--to {:?}: {} is already {p0:?}: nothing to continue",
            args.to, args.param
        )));
    }
    if args.min_step > args.max_step {
        return Err(UserError(format!(
            "--min-step {:?} is over --max-step {:?}",
            args.min_step, args.max_step
        )));
    }
    if args.step < args.min_step || args.step > args.max_step {
        return Err(UserError(format!(
            "--step {:?}: must lie between --min-step {:?} and --max-step {:?}",
            args.step, args.min_step, args.max_step
        )));
    }
    check::out_dir("--out", &args.out)?;
    let spec = ContinuationSpec {
        param: args.param.clone(),
        ties,
        to: args.to,
        step: args.step,
        min_step: args.min_step,
        max_step: args.max_step,
        max_points: args.max_points,
        newton: newton_options(&args.walker),
        map,
    };
    let progress = Progress::new("continue");
    let count = std::cell::Cell::new(0usize);
    let show = |p: &gait_search::continuation::BranchPoint| {
        count.set(count.get() + 1);
        progress.line(&format!(
            "point {}: {} = {:.4}, gait {}, |lambda| {:.3}",
            count.get(),
            args.param,
            p.p,
            p.gait,
            p.max_multiplier
        ));
    };
    let branch = match spec.map {
        FieldMap::Walker(o) => continue_branch(&cfg, &z0, &spec.with_map(o), &show),
        FieldMap::Compass(o) => continue_branch(&cfg, &z0, &spec.with_map(o), &show),
    };
    progress.finish();
    let branch = branch.map_err(user)?;
    write_branch(&branch, &args.out, &label)?;
    if args.json {
        return Ok(format!(
            "{}\n",
            serde_json::to_string(&branch).map_err(user)?
        ));
    }
    let mut s = String::new();
    wln!(
        s,
        "continuation of {label} in {}: {} points, end: {}",
        args.param,
        branch.points.len(),
        serde_json::to_string(&branch.end).unwrap_or_default()
    );
    for (p, a, b) in &branch.gait_changes {
        wln!(s, "  gait {a} -> {b} at {} = {p:.4}", args.param);
    }
    wln!(s, "wrote {}", args.out.display());
    Ok(s)
}

pub(crate) fn write_branch(
    b: &gait_search::continuation::Branch,
    dir: &Path,
    title: &str,
) -> Result<(), UserError> {
    std::fs::create_dir_all(dir).map_err(|e| UserError(format!("{}: {e}", dir.display())))?;
    let mut csv = String::from("p,gait,stable,max_multiplier,velocity,specific_resistance,step_length,step_time,iterations,z\n");
    for p in &b.points {
        csv.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{}\n",
            p.p,
            p.gait,
            p.stable,
            p.max_multiplier,
            p.velocity,
            p.specific_resistance
                .map(|v| v.to_string())
                .unwrap_or_default(),
            p.step_length,
            p.step_time,
            p.iterations,
            p.z.iter()
                .map(|v| v.to_string())
                .collect::<Vec<_>>()
                .join(";")
        ));
    }
    let path = dir.join("branch.csv");
    std::fs::write(&path, csv).map_err(|e| UserError(format!("{}: {e}", path.display())))?;
    let path = dir.join("branch.json");
    std::fs::write(&path, serde_json::to_string_pretty(b).map_err(user)? + "\n")
        .map_err(|e| UserError(format!("{}: {e}", path.display())))?;
    branch_picture(b, &dir.join("branch"), title)
}
