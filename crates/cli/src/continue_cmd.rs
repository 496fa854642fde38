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
    /// Continue the orbit of this imposed phase sequence (as `biped simulate` prints it)
    /// instead of the free engine's fixed point, with its admissibility margin monitored: the
    /// branch stops where the margin crosses zero (a gait boundary) and names the constraint.
    #[arg(long)]
    sequence: Option<String>,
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
    if let Some(seq) = &args.sequence {
        return sequence_continuation(args, seq, cfg, ties);
    }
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

/// `biped continue --sequence`: the imposed orbit along the field, its margin monitored.
fn sequence_continuation(
    args: &ContinueArgs,
    seq: &str,
    mut cfg: contact_phases::WalkerConfig,
    ties: Vec<gait_search::params::Tie>,
) -> Result<String, UserError> {
    use gait_search::imposed::{
        continue_margin, solve_imposed, ImposedWalker, MarginBranchEnd, MarginContinuationSpec,
        MarginOptions,
    };
    use gait_search::shooting::ShootingOptions;
    if let Some(m) = args.walker.model {
        return Err(UserError(format!(
            "--sequence with --model {}: an imposed sequence needs a walker of the engine \
             (--preset or --config)",
            m.name()
        )));
    }
    cfg.sim.rtol = args.walker.rtol();
    cfg.sim.atol = args.walker.rtol();
    let sim = contact_phases::Simulator::new(cfg.clone()).map_err(user)?;
    let spec = contact_phases::sequence::SequenceSpec::parse(seq, sim.walker())
        .map_err(|e| UserError(format!("--sequence: {e}")))?;
    let mut model = ImposedWalker::new(sim, spec, vec![]);
    // The model's spec (with a heel pad, its pad phases too): segment indices are its.
    let spec = model.spec().clone();
    let guess =
        crate::gait_cmd::first_guess(&mut model, &cfg).map_err(|(why, _)| UserError(why))?;
    let sol = solve_imposed(&mut model, &guess, &ShootingOptions::default()).map_err(user)?;
    if !sol.converged() {
        return Err(UserError(format!(
            "--sequence: no orbit at the start ({:?}, residual {:.2e})",
            sol.stop, sol.residual
        )));
    }
    let cs = MarginContinuationSpec {
        param: args.param.clone(),
        ties,
        to: args.to,
        step: args.step,
        min_step: args.min_step,
        max_points: args.max_points,
        shooting: ShootingOptions::default(),
        margin: MarginOptions::default(),
    };
    let branch = continue_margin(&cfg, &spec, &[], &sol.orbit, &cs).map_err(user)?;
    let end = match &branch.end {
        MarginBranchEnd::Reached => serde_json::json!({"end": "reached"}),
        MarginBranchEnd::Boundary { value, binding } => serde_json::json!({
            "end": "boundary", "value": value, "binding": binding.to_string()
        }),
        MarginBranchEnd::Collapsed { value, segment } => serde_json::json!({
            "end": "collapsed", "value": value, "segment": segment,
            "label": spec.segments[*segment].label.to_string()
        }),
        MarginBranchEnd::Stuck { value } => serde_json::json!({"end": "stuck", "value": value}),
        MarginBranchEnd::MaxPoints => serde_json::json!({"end": "max-points"}),
    };
    let points: Vec<serde_json::Value> = branch
        .points
        .iter()
        .map(|p| {
            serde_json::json!({
                "value": p.value, "margin": p.margin, "binding": p.binding.to_string(),
                "step_time": p.orbit.period()
            })
        })
        .collect();
    let v = serde_json::json!({"param": args.param, "sequence": spec.text(), "points": points, "end": end});
    let mut csv = String::from("value,margin,binding,step_time\n");
    for p in &branch.points {
        csv.push_str(&format!(
            "{},{},{},{}\n",
            p.value,
            p.margin,
            p.binding,
            p.orbit.period()
        ));
    }
    std::fs::create_dir_all(&args.out)
        .map_err(|e| UserError(format!("{}: {e}", args.out.display())))?;
    for (name, text) in [
        ("margin_branch.csv", csv),
        ("margin_branch.json", format!("{v:#}\n")),
    ] {
        let path = args.out.join(name);
        std::fs::write(&path, text).map_err(|e| UserError(format!("{}: {e}", path.display())))?;
    }
    if args.json {
        return Ok(format!("{v}\n"));
    }
    let mut s = String::new();
    wln!(
        s,
        "continuation of `{}` in {}: {} points",
        spec.text(),
        args.param,
        branch.points.len()
    );
    for p in &branch.points {
        wln!(
            s,
            "  {} = {:.6}: margin {:+.6} at {}",
            args.param,
            p.value,
            p.margin,
            p.binding
        );
    }
    match &branch.end {
        MarginBranchEnd::Boundary { value, binding } => wln!(
            s,
            "gait boundary at {} = {value:.6}: {binding} reaches zero",
            args.param
        ),
        MarginBranchEnd::Collapsed { value, segment } => wln!(
            s,
            "past {} = {value:.6} the segment {} ({}) vanishes: the sequence ends there",
            args.param,
            segment,
            spec.segments[*segment].label
        ),
        MarginBranchEnd::Stuck { value } => wln!(
            s,
            "stuck at {} = {value:.6}: the orbit could not be followed further (a fold?)",
            args.param
        ),
        MarginBranchEnd::Reached => wln!(s, "reached {} = {}", args.param, args.to),
        MarginBranchEnd::MaxPoints => wln!(s, "stopped after --max-points {}", args.max_points),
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
