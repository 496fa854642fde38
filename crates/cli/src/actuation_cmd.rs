//! `biped search-actuation`: a hip-torque schedule for a stable target gait.

use std::path::PathBuf;

use clap::Args;

use crate::progress::Progress;
use crate::walker_args::{user, ModelKind};
use crate::{check, load_sim_config, wln, Source, UserError};

/// Arguments of `biped search-actuation`.
#[derive(Args, Debug)]
pub struct ActuationArgs {
    /// Target K_a, N m/rad (default: the paper's for the gait).
    #[arg(long, value_parser = check::non_negative)]
    ka: Option<f64>,
    /// Target K_b, N m/rad (default: the paper's for the gait).
    #[arg(long, value_parser = check::non_negative)]
    kb: Option<f64>,
    /// The walking configuration the homotopy starts from (its schedule, stiffness and start;
    /// the rest of the walker is kept): a preset name.
    #[arg(long, default_value = "prototype", conflicts_with = "from_config")]
    from: String,
    /// The same, from a TOML file (e.g. an earlier search's output).
    #[arg(long)]
    from_config: Option<PathBuf>,
    /// Target gait, 1..5.
    #[arg(long, value_parser = clap::value_parser!(u8).range(1..=5))]
    gait: u8,
    /// Refused: the reference walkers are passive, with no hip torque to search.
    #[arg(long, value_enum)]
    model: Option<ModelKind>,
    /// Optional target velocity, l/s.
    #[arg(long, value_parser = check::positive)]
    velocity: Option<f64>,
    /// Seed of the search.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Homotopy stages in stiffness (1 ..= 10000).
    #[arg(long, default_value_t = 10, value_parser = check::steps)]
    stages: usize,
    /// Evaluations at the target stiffness (1 ..= 10000).
    #[arg(long, default_value_t = 240, value_parser = check::steps)]
    budget: usize,
    /// Most evaluations spent adapting the schedule at one homotopy step (1 ..= 10000).
    #[arg(long, default_value_t = 48, value_parser = check::steps)]
    stage_budget: usize,
    /// Initial step of the evolution strategy, N m.
    #[arg(long, default_value_t = 0.3, value_parser = check::positive)]
    sigma: f64,
    /// Total mass M, kg (default: the base configuration's); the base's torques and
    /// stiffnesses are scaled by M / M_base so that it walks the same gait.
    #[arg(long, value_parser = check::positive)]
    mass: Option<f64>,
    /// Where to write the found configuration (TOML).
    #[arg(long)]
    out: PathBuf,
    /// Print the result as JSON.
    #[arg(long)]
    json: bool,
}

/// `biped search-actuation`.
pub fn search_actuation(args: &ActuationArgs) -> Result<String, UserError> {
    if let Some(m) = args.model {
        return Err(UserError(format!(
            "--model {}: search-actuation searches a hip-torque schedule, and this model is \
             passive (no hip torque); start from a seven-link walker with --from or --from-config",
            m.name()
        )));
    }
    check::out_file("--out", &args.out)?;
    if !(1..=5).contains(&args.gait) {
        return Err(UserError(format!("--gait {}: expected 1..5", args.gait)));
    }
    if !(args.sigma.is_finite() && args.sigma > 0.0) {
        return Err(UserError(format!(
            "--sigma {}: must be positive",
            args.sigma
        )));
    }
    let paper = contact_phases::PAPER_STIFFNESS[args.gait as usize - 1];
    let (k_a, k_b) = (args.ka.unwrap_or(paper.0), args.kb.unwrap_or(paper.1));
    for (flag, k) in [("--ka", k_a), ("--kb", k_b)] {
        if !(k.is_finite() && (0.0..=biped_model::MAX_SPRING).contains(&k)) {
            return Err(UserError(format!(
                "{flag} {k:?}: must lie in 0 ..= {:e} N m/rad",
                biped_model::MAX_SPRING
            )));
        }
    }
    let from = match &args.from_config {
        Some(p) => Source::Config(p.clone()),
        None => Source::Preset(args.from.clone()),
    };
    let mut base = load_sim_config(&from)?;
    if let Some(m) = args.mass {
        // Dynamic similarity: with every torque and stiffness scaled by M'/M the base walks the
        // same gait (all forces scale with M), so the homotopy starts from a gait that exists.
        let k = m / base.walker.total_mass;
        base.walker.total_mass = m;
        base.walker.ankle.k_a *= k;
        base.walker.ankle.k_b *= k;
        base.walker.knee.stiffness *= k;
        let h = &mut base.hip_torque;
        for v in [
            &mut h.a, &mut h.b, &mut h.d, &mut h.e, &mut h.h, &mut h.i, &mut h.j,
        ] {
            *v *= k;
        }
        h.other = h.other.map(|v| v * k);
        base.validate()
            .map_err(|e| UserError(format!("--mass {m:?}: the scaled configuration: {e}")))?;
    }
    let spec = gait_search::actuation::ActuationSpec {
        gait: args.gait,
        k_a,
        k_b,
        velocity: args.velocity,
        seed: args.seed,
        stages: args.stages,
        final_budget: args.budget,
        stage_budget: args.stage_budget,
        sigma: args.sigma,
        ..Default::default()
    };
    let progress = Progress::new("search-actuation");
    let log = |s: &str| progress.line(s);
    let res = gait_search::actuation::search_actuation(&base, &spec, &log);
    progress.finish();
    let mut cfg = res.config.clone();
    cfg.description = format!(
        "Gait {} search (seed {}, from `{}`): {} at K_a = {}, K_b = {}, M = {} kg: gait {}{}, \
         sequence `{}`, largest multiplier {:.4}, velocity {:.4} l/s, specific resistance {}.",
        args.gait,
        args.seed,
        args.from_config
            .as_ref()
            .map_or(args.from.clone(), |p| p.display().to_string()),
        if res.success {
            "stable fixed point found".to_string()
        } else if res.reached < 1.0 {
            format!(
                "best found (NOT a stable target gait; the stiffness homotopy toward K = ({}, {}) stopped at s = {:.3})",
                spec.k_a, spec.k_b, res.reached
            )
        } else {
            "best found (NOT a stable target gait)".to_string()
        },
        cfg.walker.ankle.k_a,
        cfg.walker.ankle.k_b,
        cfg.walker.total_mass,
        res.best.gait.map_or("other".to_string(), |g| g.to_string()),
        if res.best.exact {
            ""
        } else {
            " (inexact: unlabelled phases)"
        },
        res.best.raw_sequence,
        res.best.rho,
        res.best.velocity,
        res.best
            .specific_resistance
            .map_or("-".into(), |v| format!("{v:.4}"))
    );
    let text = cfg.to_toml_string().map_err(user)?;
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| UserError(format!("{}: {e}", dir.display())))?;
    }
    std::fs::write(&args.out, text)
        .map_err(|e| UserError(format!("{}: {e}", args.out.display())))?;
    if args.json {
        return Ok(format!("{}\n", serde_json::to_string(&res).map_err(user)?));
    }
    let mut s = String::new();
    wln!(s, "{}", cfg.description);
    wln!(s, "torques (A B D E H I J, N m): {:?}", res.best.torques);
    wln!(
        s,
        "evaluations: {}; wrote {}",
        res.evaluations,
        args.out.display()
    );
    Ok(s)
}
