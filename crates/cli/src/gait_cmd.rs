//! `biped gait`: a gait by its imposed phase sequence (issue 12, item 7). The sequence is
//! imposed, the periodic orbit that follows it solved by multiple shooting, its admissibility
//! margin computed with the binding constraint named; with `--maximize-margin` the free hip
//! torques are searched for the best margin. An orbit with a positive margin is handed to
//! the free engine: `check` reports the sequence it walks from the orbit's section state and
//! how far from that state it comes back, and the Floquet multipliers come from the free
//! engine's step map.

use std::path::PathBuf;

use clap::Args;
use contact_phases::record::sequence_text;
use contact_phases::section::{has_memory, section_names};
use contact_phases::sequence::SequenceSpec;
use contact_phases::{section_from_state, PaperLabel, Simulator, WalkerConfig};
use gait_search::imposed::{
    best_margin, march_targets, solve_imposed, BestMarginOptions, ImposedWalker, MarginOptions,
    Target, TargetMarch, TargetMarchEnd, TargetMarchOptions,
};
use gait_search::shooting::{Orbit, ShootingOptions};
use gait_search::{find_fixed_point, NewtonOptions, WalkerMap, WalkerMapOptions};
use serde_json::{json, Value};

use crate::walker_args::user;
use crate::{check, load_sim_config, wln, Source, UserError};

/// Arguments of `biped gait`.
#[derive(Args, Debug)]
pub struct GaitArgs {
    /// A simulation preset [default: prototype].
    #[arg(long, conflicts_with = "config")]
    preset: Option<String>,
    /// A simulation configuration in TOML.
    #[arg(long)]
    config: Option<PathBuf>,
    /// The phase sequence of one step as `biped simulate` prints it, e.g.
    /// "*[Heel,Air,stop] *[Heel,Air,free] *touchdown(toe1) B C D E G I J M".
    #[arg(long)]
    sequence: String,
    /// Free parameters with bounds, `PATH=LO:HI`, comma separated: hip torques
    /// (`hip_torque.b=-2:2`) or any configuration path (`ankle.k_a=20:60`, `walker.slope=..`).
    #[arg(long, value_delimiter = ',')]
    free: Vec<String>,
    /// Targets, `NAME=VALUE` with NAME `velocity` (l/s), `step_length` (l) or `step_time` (s).
    /// They are reached from the orbit at the configuration's own values by a homotopy in
    /// the targets; with `--maximize-margin` the first `--free` parameter per target (hip
    /// torques first) is the solve's and the others are searched.
    #[arg(long)]
    target: Vec<String>,
    /// Search the free torques (default: those of the sequence's labels, within
    /// +/-10 N m * M / 10 kg) for the largest margin.
    #[arg(long)]
    maximize_margin: bool,
    /// Orbit solves the margin search may spend.
    #[arg(long, default_value = "60", value_parser = check::count)]
    budget: usize,
    /// How deep a foot in the air may pass under the ground, m: deeper scuffing counts
    /// against the margin (default: any depth, as the free engine allows it and reports it).
    #[arg(long, value_parser = check::non_negative)]
    scuff_depth: Option<f64>,
    /// Integrator tolerance (rtol = atol), 1e-14 ..= 1e-2.
    #[arg(long, default_value = "1e-12", value_parser = check::integrator_tol)]
    rtol: f64,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
    /// Write a runnable configuration with the gait's torques and section state (where a
    /// target is not reached, those of the last orbit the march solved).
    #[arg(long)]
    out: Option<PathBuf>,
}

impl GaitArgs {
    /// `biped gait --preset PRESET --sequence SEQUENCE --free .. --target .. --json`.
    pub(crate) fn imposed(
        preset: &str,
        sequence: &str,
        free: Vec<String>,
        target: Vec<String>,
    ) -> Self {
        GaitArgs {
            preset: Some(preset.to_string()),
            config: None,
            sequence: sequence.to_string(),
            free,
            target,
            maximize_margin: false,
            budget: 60,
            scuff_depth: None,
            rtol: 1e-12,
            json: true,
            out: None,
        }
    }
}

/// The margin's options: the defaults, with `--scuff-depth` if given.
fn margin_options(args: &GaitArgs) -> MarginOptions {
    MarginOptions {
        scuff_depth: args.scuff_depth.unwrap_or(f64::INFINITY),
        ..MarginOptions::default()
    }
}

/// `hip_torque.X` -> the label.
fn torque_label(path: &str) -> Option<PaperLabel> {
    let x = path.strip_prefix("hip_torque.")?;
    let mut c = x.chars();
    let (Some(l), None) = (c.next(), c.next()) else {
        return None;
    };
    PaperLabel::from_letter(l.to_ascii_uppercase()).filter(|p| !p.is_impact())
}

/// Parse `--free`: (path, lower bound, upper bound), each path one the configuration has.
fn free_params(items: &[String], cfg: &WalkerConfig) -> Result<Vec<(String, f64, f64)>, UserError> {
    let mut out: Vec<(String, f64, f64)> = Vec::new();
    for item in items {
        let bad = |why: &str| UserError(format!("--free {item}: {why}"));
        let (path, range) = item
            .split_once('=')
            .ok_or_else(|| bad("expected PATH=LO:HI"))?;
        let path = gait_search::params::canonical(path.trim());
        if path.starts_with("hip_torque.") && torque_label(&path).is_none() {
            return Err(bad(
                "the hip torques are hip_torque.a, .b, .d, .e, .h, .i, .j",
            ));
        }
        gait_search::params::get(cfg, &path).map_err(|e| bad(&e.to_string()))?;
        let (lo, hi) = range
            .split_once(':')
            .ok_or_else(|| bad("expected LO:HI after `=`"))?;
        let lo = check::finite(lo.trim()).map_err(|e| bad(&e))?;
        let hi = check::finite(hi.trim()).map_err(|e| bad(&e))?;
        if lo >= hi {
            return Err(bad("LO must be below HI"));
        }
        if out.iter().any(|(q, ..)| *q == path) {
            return Err(bad("named twice"));
        }
        out.push((path, lo, hi));
    }
    // The model's order: the hip torques first, then the other paths.
    out.sort_by_key(|(p, ..)| torque_label(p).is_none());
    Ok(out)
}

/// Parse `--target`.
fn targets(items: &[String]) -> Result<Vec<(Target, f64)>, UserError> {
    let mut out: Vec<(Target, f64)> = Vec::new();
    for item in items {
        let bad = |why: &str| UserError(format!("--target {item}: {why}"));
        let (name, value) = item
            .split_once('=')
            .ok_or_else(|| bad("expected NAME=VALUE"))?;
        let t: Target = name
            .trim()
            .parse()
            .map_err(|_| bad("NAME is velocity, step_length or step_time"))?;
        let v = check::positive(value.trim()).map_err(|e| bad(&e))?;
        if out.iter().any(|(k, _)| *k == t) {
            return Err(bad("named twice"));
        }
        out.push((t, v));
    }
    Ok(out)
}

/// The configuration of an orbit: `cfg` with the free parameters at the orbit's values and
/// the orbit's section state as its start; with the section state and the free values.
#[allow(clippy::type_complexity)]
fn orbit_config(
    model: &ImposedWalker,
    cfg: &WalkerConfig,
    free: &[(String, f64, f64)],
    orbit: &Orbit,
) -> Result<(WalkerConfig, contact_phases::FullState, Vec<(String, f64)>), UserError> {
    let section = model.section_state(orbit).map_err(user)?;
    let w = model.simulator().walker().clone();
    let (trailing, z) = section_from_state(&w, &section);
    let mut gait_cfg = cfg.clone();
    let values: Vec<(String, f64)> = free
        .iter()
        .map(|f| f.0.clone())
        .zip(orbit.p.iter().copied())
        .collect();
    gait_search::params::set_many(&mut gait_cfg, &values).map_err(user)?;
    gait_cfg.start.trailing = trailing;
    gait_cfg.start.z = z;
    Ok((gait_cfg, section, values))
}

/// The name `--target` takes.
fn target_name(t: Target) -> &'static str {
    match t {
        Target::Velocity => "velocity",
        Target::StepLength => "step_length",
        Target::StepTime => "step_time",
    }
}

/// An orbit solve, and the march to the targets if there are any.
struct Solved {
    sol: gait_search::shooting::Shooting<gait_search::imposed::ImposedError>,
    march: Option<TargetMarch>,
}

/// Solve the orbit from `guess`. With targets, the orbit at the guess's own parameters comes
/// first and the targets are reached from its values by [`march_targets`]; where that orbit
/// does not solve, the targets are imposed at once.
fn solve_orbit(
    model: &mut ImposedWalker,
    guess: &Orbit,
    targets: &[(Target, f64)],
    bounds: &[(f64, f64)],
    shooting: &ShootingOptions,
) -> Result<Solved, UserError> {
    model.set_targets(vec![]);
    if targets.is_empty() {
        let sol = solve_imposed(model, guess, shooting).map_err(user)?;
        return Ok(Solved { sol, march: None });
    }
    model.pin(Some(guess.p.clone()));
    let base = solve_imposed(model, guess, shooting).map_err(user)?;
    model.pin(None);
    if !base.converged() {
        model.set_targets(targets.to_vec());
        let sol = solve_imposed(model, guess, shooting).map_err(user)?;
        return Ok(Solved { sol, march: None });
    }
    let opts = TargetMarchOptions {
        shooting: *shooting,
        bounds: bounds.to_vec(),
        ..TargetMarchOptions::default()
    };
    let march = march_targets(model, &base.orbit, targets, &opts).map_err(user)?;
    // The record of the last solve: from the march's orbit, already a solution.
    let sol = solve_imposed(model, &march.orbit, shooting).map_err(user)?;
    Ok(Solved {
        sol,
        march: Some(march),
    })
}

/// A first guess: the free engine's step from the configuration's start, or from its fixed
/// point, whichever follows the sequence.
pub(crate) fn first_guess(
    model: &mut ImposedWalker,
    cfg: &WalkerConfig,
) -> Result<Orbit, (String, Vec<String>)> {
    let sim = model.simulator().clone();
    let mut walked = Vec::new();
    let mut starts = Vec::new();
    if let Ok(s) = sim.start_state() {
        starts.push(s);
    }
    if let Ok(map) = WalkerMap::new(cfg.clone()) {
        if let Ok(fp) = find_fixed_point(&map, map.start(), &NewtonOptions::default()) {
            if let Ok(s) = sim.state_from_section(map.trailing(), &fp.z) {
                starts.push(s);
            }
        }
    }
    for s in &starts {
        if let Ok(g) = model.guess_from_step(s) {
            return Ok(g);
        }
    }
    // Else from the free step's own sequence, aligned segment by segment.
    for s in starts.iter().rev() {
        let Ok((rec, _)) = sim.step(s) else { continue };
        let text = sequence_text(&rec.phases);
        walked.push(text.clone());
        if rec.failure.is_some() {
            continue;
        }
        let Ok(spec) = SequenceSpec::parse(&text, sim.walker()) else {
            continue;
        };
        let mut reference = ImposedWalker::new(sim.clone(), spec.clone(), vec![]);
        let Ok(orbit) = reference.guess_from_step(s) else {
            continue;
        };
        // The reference's own spec: with a heel pad, its pad phases are segments of `orbit`.
        let reference_spec = reference.spec().clone();
        if let Ok(g) = model.guess_from_reference(&reference_spec, &orbit, &[]) {
            return Ok(g);
        }
    }
    Err((
        "no first guess: neither the free engine's step from the configuration's start (or \
         from its fixed point) nor an alignment of it gives one"
            .into(),
        walked,
    ))
}

/// `biped gait`: the report and whether the orbit was solved (else exit 1).
pub fn gait(args: &GaitArgs) -> Result<(String, bool), UserError> {
    if let Some(p) = &args.out {
        check::out_file("--out", p)?;
    }
    let source = match &args.config {
        Some(p) => Source::Config(p.clone()),
        None => Source::Preset(args.preset.clone().unwrap_or_else(|| "prototype".into())),
    };
    let mut cfg = load_sim_config(&source)?;
    cfg.sim.rtol = args.rtol;
    cfg.sim.atol = args.rtol;
    let sim = Simulator::new(cfg.clone()).map_err(user)?;
    let spec = SequenceSpec::parse(&args.sequence, sim.walker())
        .map_err(|e| UserError(format!("--sequence: {e}")))?;
    let free = free_params(&args.free, &cfg)?;
    let targets = targets(&args.target)?;
    // Without --free, the margin search frees the torques of the sequence's labels.
    let mass = sim.walker().params().total_mass;
    let free: Vec<(String, f64, f64)> = if free.is_empty() && args.maximize_margin {
        let b = 10.0 * mass / 10.0;
        let mut paths: Vec<String> = Vec::new();
        for s in &spec.segments {
            if let Some(p) = s.label.paper() {
                let path = format!("hip_torque.{}", p.letter().to_ascii_lowercase());
                if !paths.contains(&path) {
                    paths.push(path);
                }
            }
        }
        paths.into_iter().map(|p| (p, -b, b)).collect()
    } else {
        free
    };
    let labels: Vec<PaperLabel> = free.iter().filter_map(|f| torque_label(&f.0)).collect();
    let paths: Vec<String> = free
        .iter()
        .filter(|f| torque_label(&f.0).is_none())
        .map(|f| f.0.clone())
        .collect();
    let mut model = ImposedWalker::new(sim, spec, labels).with_free_paths(paths);
    let mut report = String::new();
    let mut guess = match first_guess(&mut model, &cfg) {
        Ok(g) => g,
        Err((why, walked)) => {
            if args.json {
                let v = json!({"converged": false, "sequence": args.sequence, "reason": why, "walked": walked});
                return Ok((format!("{v}\n"), false));
            }
            wln!(report, "{why}");
            for w in walked {
                wln!(report, "  the free engine walks: {w}");
            }
            return Ok((report, false));
        }
    };
    guess.p = free
        .iter()
        .map(|f| gait_search::params::get(&cfg, &f.0).unwrap_or(0.0))
        .collect();
    for (p, (_, lo, hi)) in guess.p.iter_mut().zip(&free) {
        *p = p.clamp(*lo, *hi);
    }
    let shooting = ShootingOptions::default();
    let bounds: Vec<(f64, f64)> = free.iter().map(|f| (f.1, f.2)).collect();
    let solved = solve_orbit(&mut model, &guess, &targets, &bounds, &shooting)?;
    let sol = solved.sol;
    let fail = |reason: String, text: String| -> (String, bool) {
        if args.json {
            let v = json!({"converged": false, "sequence": args.sequence, "reason": reason, "residual": sol.residual});
            (format!("{v}\n"), false)
        } else {
            (format!("{report}no orbit: {text}\n"), false)
        }
    };
    if !sol.converged() {
        let text = format!(
            "{:?} after {} iterations (residual {:.2e})",
            sol.stop, sol.iterations, sol.residual
        );
        return Ok(fail(format!("{:?}", sol.stop), text));
    }
    if let Some(m) = solved
        .march
        .as_ref()
        .filter(|m| m.end != TargetMarchEnd::Reached)
    {
        let got: Vec<String> = m
            .targets
            .iter()
            .map(|(t, v)| format!("{} = {v:.6}", target_name(*t)))
            .collect();
        let why = match &m.end {
            TargetMarchEnd::Stuck(w) => format!("stuck ({w})"),
            TargetMarchEnd::Bounds(k) => match free.get(*k) {
                Some((p, lo, hi)) => format!("stopped at the bounds: {p} would leave {lo}:{hi}"),
                None => "stopped at the bounds".to_string(),
            },
            _ => "out of solves".to_string(),
        };
        // The last orbit solved: its free parameters and margin.
        let values: Vec<String> = free
            .iter()
            .zip(&m.orbit.p)
            .map(|(f, v)| format!("{} = {v:.6}", f.0))
            .collect();
        let mg = model.margins(&m.orbit, &margin_options(args)).ok();
        let at = match &mg {
            Some(mg) => format!("margin {:.5} at {}", mg.margin, mg.binding),
            None => "margin not evaluated".to_string(),
        };
        let reason = format!(
            "targets not reached: {:.3} of the way from the orbit's own values, {}, {why} after {} solves",
            m.reached,
            got.join(", "),
            m.solves
        );
        // The last orbit reached, runnable, so a next search can start there.
        if let Some(p) = &args.out {
            let (c, _, _) = orbit_config(&model, &cfg, &free, &m.orbit)?;
            let text = c.to_toml_string().map_err(user)?;
            std::fs::write(p, text).map_err(|e| UserError(format!("{}: {e}", p.display())))?;
        }
        if args.json {
            let reached = json!({
                "fraction": m.reached,
                "targets": m.targets.iter().map(|(t, v)| (target_name(*t).to_string(), json!(v))).collect::<serde_json::Map<_, _>>(),
                "free": free.iter().zip(&m.orbit.p).map(|(f, v)| (f.0.clone(), json!(v))).collect::<serde_json::Map<_, _>>(),
                "margin": mg.as_ref().map(|g| g.margin),
                "binding": mg.as_ref().map(|g| g.binding.to_string()),
            });
            let v = json!({"converged": false, "sequence": args.sequence, "reason": reason, "reached": reached});
            return Ok((format!("{v}\n"), false));
        }
        let text = format!("{reason}\n  last orbit: {}; {at}", values.join(", "));
        return Ok(fail(reason, text));
    }
    // A free parameter the target solve took out of its bounds: not the orbit asked for.
    let outside: Vec<String> = free
        .iter()
        .zip(&sol.orbit.p)
        .filter(|((_, lo, hi), v)| !(*lo..=*hi).contains(*v))
        .map(|((p, lo, hi), v)| format!("{p} = {v:.6} outside {lo}:{hi}"))
        .collect();
    if !outside.is_empty() {
        let reason = format!("the orbit with the targets needs {}", outside.join(", "));
        return Ok(fail(reason.clone(), reason));
    }
    let mopts = margin_options(args);
    let (orbit, margins) = if args.maximize_margin && free.len() > targets.len() {
        // With targets the first free parameter per target is the solve's, the others the
        // search's.
        let opts = BestMarginOptions {
            bounds: free.iter().map(|f| (f.1, f.2)).collect(),
            budget: args.budget,
            solved: (0..targets.len()).collect(),
            margin: mopts,
            ..BestMarginOptions::default_for(free.len(), mass)
        };
        let best = best_margin(&mut model, &sol.orbit, &opts).map_err(user)?;
        (best.orbit, best.margins)
    } else {
        let m = model.margins(&sol.orbit, &mopts).map_err(user)?;
        (sol.orbit.clone(), m)
    };
    let (gait_cfg, section, values) = orbit_config(&model, &cfg, &free, &orbit)?;
    let (trailing, z) = (gait_cfg.start.trailing, gait_cfg.start.z.clone());
    let memory = has_memory(trailing, z.len());
    let names: Vec<String> = section_names(trailing, memory)
        .iter()
        .map(|s| s.to_string())
        .collect();
    let step_length = model.step_length(&orbit).map_err(user)?;
    let step_time = orbit.period();
    // The free engine's check, and the multipliers, for an admissible orbit.
    let mut check = Value::Null;
    let mut multipliers = Value::Null;
    let mut stable = Value::Null;
    let mut specific_resistance = Value::Null;
    if margins.margin > 0.0 {
        let fc = free_engine_check(&gait_cfg, &section, args.rtol)?;
        if let Some((seq, diff, sr)) = &fc.step {
            check = json!({"sequence": seq, "max_state_diff": diff, "failure": fc.failure});
            specific_resistance = json!(sr);
        }
        if let Some((ms, st)) = &fc.multipliers {
            multipliers = json!(ms.iter().map(|m| vec![m.0, m.1]).collect::<Vec<_>>());
            stable = json!(st);
        }
    }
    if let Some(p) = &args.out {
        let text = gait_cfg.to_toml_string().map_err(user)?;
        std::fs::write(p, text).map_err(|e| UserError(format!("{}: {e}", p.display())))?;
    }
    let fixed: serde_json::Map<String, Value> = names
        .iter()
        .zip(&z)
        .map(|(n, v)| (n.clone(), json!(v)))
        .collect();
    let free_json: serde_json::Map<String, Value> =
        values.iter().map(|(p, v)| (p.clone(), json!(v))).collect();
    let v = json!({
        "converged": true,
        "sequence": model.spec().text(),
        "margin": margins.margin,
        "binding": margins.binding.to_string(),
        "fixed_point": fixed,
        "free": free_json,
        "check": check,
        "multipliers": multipliers,
        "stable": stable,
        "velocity": step_length / step_time,
        "step_length": step_length,
        "step_time": step_time,
        "specific_resistance": specific_resistance,
    });
    if args.json {
        return Ok((format!("{v}\n"), true));
    }
    wln!(report, "sequence   {}", model.spec().text());
    if let Some(m) = &solved.march {
        wln!(
            report,
            "targets    reached from the orbit's own values in {} solves",
            m.solves
        );
    }
    wln!(
        report,
        "orbit      solved in {} Newton iterations ({} segment shots, residual {:.2e})",
        sol.iterations,
        sol.shots,
        sol.residual
    );
    wln!(
        report,
        "margin     {:.5} at {} (t = {:.4} s){}",
        margins.margin,
        margins.binding,
        margins.binding.t,
        if margins.margin > 0.0 {
            ""
        } else {
            ": the sequence is not admissible here"
        }
    );
    if margins.scuff_depth > 0.0 {
        wln!(
            report,
            "scuff      {:.4} m (a foot in the air under the ground)",
            margins.scuff_depth
        );
    }
    for (p, v) in &values {
        wln!(report, "free       {p} = {v:.6}");
    }
    wln!(
        report,
        "step       length {step_length:.5} l, time {step_time:.5} s, velocity {:.5} l/s",
        step_length / step_time
    );
    for (n, x) in names.iter().zip(&z) {
        wln!(report, "  {n:<12} {x:+.10}");
    }
    if !check.is_null() {
        match check["failure"].as_str() {
            Some(f) => wln!(
                report,
                "free step  {}  FAILED {f}: the free engine does not walk this orbit",
                check["sequence"].as_str().unwrap_or("")
            ),
            None => wln!(
                report,
                "free step  {} (section state back to {:.1e})",
                check["sequence"].as_str().unwrap_or(""),
                check["max_state_diff"].as_f64().unwrap_or(f64::NAN)
            ),
        }
    }
    if let Some(ms) = multipliers.as_array() {
        let text: Vec<String> = ms
            .iter()
            .map(|m| {
                format!(
                    "{:.5}{:+.5}i",
                    m[0].as_f64().unwrap_or(f64::NAN),
                    m[1].as_f64().unwrap_or(f64::NAN)
                )
            })
            .collect();
        wln!(
            report,
            "multipliers {} ({})",
            text.join(" "),
            if stable == json!(true) {
                "stable"
            } else {
                "unstable"
            }
        );
    }
    if let Some(p) = &args.out {
        wln!(report, "wrote      {}", p.display());
    }
    Ok((report, true))
}

/// The free engine at an imposed orbit's section state: the sequence it walks in one step,
/// how far from the section state it comes back, the step's specific resistance, and the
/// Floquet multipliers of the fixed point it converges to from there (with whether it is
/// stable), where each could be computed; and why its step failed, if it did (an imposed
/// orbit may pass a rule the margin does not check: a scuff, the step-time limit).
pub(crate) struct FreeCheck {
    /// `(sequence, max |z' - z|, specific resistance)`.
    pub step: Option<(String, f64, Option<f64>)>,
    /// The free step's failure: `kind at t s: detail`.
    pub failure: Option<String>,
    /// `((re, im) of each multiplier, stable)`.
    pub multipliers: Option<(Vec<(f64, f64)>, bool)>,
}

/// See [`FreeCheck`]: `gait_cfg` the gait's configuration (its torques set), `section` the
/// orbit's section state, `rtol` the step map's tolerance.
pub(crate) fn free_engine_check(
    gait_cfg: &WalkerConfig,
    section: &contact_phases::FullState,
    rtol: f64,
) -> Result<FreeCheck, UserError> {
    let free_sim = Simulator::new(gait_cfg.clone()).map_err(user)?;
    let w = free_sim.walker().clone();
    let (trailing, z) = section_from_state(&w, section);
    let memory = has_memory(trailing, z.len());
    let walked = free_sim.step(section).ok();
    let failure = walked.as_ref().and_then(|(rec, _)| {
        rec.failure
            .as_ref()
            .map(|f| format!("{} at {:.4} s: {}", f.kind.name(), f.t, f.detail))
    });
    let step = walked.map(|(rec, next)| {
        let diff = next.map_or(f64::INFINITY, |n| {
            let (_, zn) = section_from_state(&w, &n);
            zn.iter()
                .zip(&z)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max)
        });
        (sequence_text(&rec.phases), diff, rec.specific_resistance)
    });
    let map_opts = WalkerMapOptions {
        rtol: Some(rtol),
        atol: Some(rtol),
        trailing: Some(trailing),
        memory: Some(memory),
    };
    let multipliers = WalkerMap::with_options(gait_cfg.clone(), map_opts)
        .ok()
        .and_then(|map| find_fixed_point(&map, &z, &NewtonOptions::default()).ok())
        .and_then(|fp| fp.floquet().ok())
        .map(|f| {
            (
                f.multipliers.iter().map(|m| (m.re, m.im)).collect(),
                f.stable,
            )
        });
    Ok(FreeCheck {
        step,
        failure,
        multipliers,
    })
}
