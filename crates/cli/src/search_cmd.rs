//! `biped fixed-point`, `sweep`, `continue`, `basin`, `atlas`, `merge`: glue over gait-search.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use clap::Args;
use contact_phases::{ContactKind, SectionEvent, WalkerConfig};
use gait_search::atlas::{compute_atlas_resuming, Atlas, AtlasPoint, AtlasSpec, Axis};
use gait_search::basin::{compute_basin_resuming, Basin, BasinSpec, Cell};
use gait_search::checkpoint::{self, fingerprint, Header, Partial, Provenance};
use gait_search::continuation::{continue_branch, Branch, ContinuationSpec};
use gait_search::grid::{linspace, Shard};
use gait_search::params::Tie;
use gait_search::{
    find_fixed_point, CompassGait, CompassMapOptions, FixedPoint, MapFactory, NewtonOptions,
    SectionMap, SimplestWalker, StepMap, WalkerMap, WalkerMapOptions,
};
use serde_json::{json, Value};

use crate::plot::{Kind, Plot, PALETTE};
use crate::{check, load_sim_config, wln, Source, UserError};

fn user(e: impl std::fmt::Display) -> UserError {
    UserError(e.to_string())
}

/// `--model`: a walker that is not a simulation preset.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelKind {
    /// The simplest walking model (Garcia et al. 1998).
    SimplestWalker,
    /// The compass gait's reduced-coordinate fast path.
    CompassGait,
}

/// `--trailing`: the trailing foot's contact at the section.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrailingArg {
    /// In the air.
    Air,
    /// On its toe.
    Toe,
    /// Flat on the ground.
    Flat,
}

impl ModelKind {
    fn name(self) -> &'static str {
        match self {
            ModelKind::SimplestWalker => "simplest-walker",
            ModelKind::CompassGait => "compass-gait",
        }
    }
}

impl SectionArg {
    fn name(self) -> &'static str {
        match self {
            SectionArg::FootStrike => "foot-strike",
            SectionArg::KneeLock => "knee-lock",
            SectionArg::HeelStrike => "heel-strike",
        }
    }
}

impl TrailingArg {
    fn name(self) -> &'static str {
        match self {
            TrailingArg::Air => "air",
            TrailingArg::Toe => "toe",
            TrailingArg::Flat => "flat",
        }
    }

    /// The contact kind.
    pub fn kind(self) -> ContactKind {
        match self {
            TrailingArg::Air => ContactKind::Air,
            TrailingArg::Toe => ContactKind::Toe,
            TrailingArg::Flat => ContactKind::Flat,
        }
    }
}

/// `--section`: where the Poincare section is taken.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum SectionArg {
    /// Just after foot-strike and the leg swap.
    FootStrike,
    /// Just after the knee-lock impact.
    KneeLock,
    /// Just after the swing heel strikes.
    HeelStrike,
}

/// The default integrator tolerance of the step map.
const DEFAULT_RTOL: f64 = 1e-12;
/// The default slope of the simplest walker.
const DEFAULT_SLOPE: f64 = 0.009;

/// Which walker: a simulation preset or file, or the simplest walking model.
#[derive(Args, Debug, Clone)]
pub struct WalkerArgs {
    /// `simplest-walker` (Garcia et al. 1998) instead of a simulation preset, or
    /// `compass-gait`: the compass gait's reduced-coordinate fast path (the `compass-gait`
    /// preset, or `--config F` with its topology; the same map as the preset, about 8x faster).
    #[arg(long, value_enum)]
    model: Option<ModelKind>,
    /// Slope of the simplest walker, rad [default: 0.009] (with `--model simplest-walker` only).
    #[arg(long, allow_hyphen_values = true, value_parser = check::finite)]
    slope: Option<f64>,
    /// A simulation preset (gait1 .. gait5, prototype, compass-gait) [default: prototype].
    #[arg(long, conflicts_with = "config")]
    preset: Option<String>,
    /// A simulation configuration in TOML.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Trailing-foot contact of the section (default: the configuration's).
    #[arg(long, value_enum)]
    trailing: Option<TrailingArg>,
    /// Starting guess of the fixed point, comma separated (default: the configuration's start,
    /// or Garcia's asymptotic estimate for the simplest walker).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true, value_parser = check::state_value)]
    guess: Option<Vec<f64>>,
    /// Newton tolerance on |P(z) - z|, 1e-15 ..= 1e-3.
    #[arg(long, default_value = "1e-11", value_parser = check::newton_tol)]
    tol: f64,
    /// Integrator tolerance (rtol = atol) of the step map, 1e-14 ..= 1e-2 [default: 1e-12;
    /// the simplest walker's own defaults with `--model simplest-walker`].
    #[arg(long, value_parser = check::integrator_tol)]
    rtol: Option<f64>,
    /// Worker threads (default: all cores; at most 4 per core). Results do not depend on it.
    #[arg(long, value_parser = check::threads)]
    threads: Option<usize>,
    /// Poincare section [default: foot-strike] (not with `--model`).
    #[arg(long, value_enum)]
    section: Option<SectionArg>,
}

impl WalkerArgs {
    fn rtol(&self) -> f64 {
        self.rtol.unwrap_or(DEFAULT_RTOL)
    }
    fn slope(&self) -> f64 {
        self.slope.unwrap_or(DEFAULT_SLOPE)
    }
    fn preset(&self) -> &str {
        self.preset.as_deref().unwrap_or("prototype")
    }
    /// Refuse the flags that the chosen walker does not use.
    fn check_used(&self) -> Result<(), UserError> {
        let refuse =
            |flag: &str, value: String, why: &str| Err(UserError(format!("{flag} {value}: {why}")));
        match self.model {
            Some(ModelKind::SimplestWalker) => {
                let why = "not used by --model simplest-walker (it has no configuration)";
                if let Some(p) = &self.preset {
                    return refuse("--preset", p.clone(), why);
                }
                if let Some(p) = &self.config {
                    return refuse("--config", p.display().to_string(), why);
                }
                if let Some(t) = self.trailing {
                    return refuse("--trailing", t.name().to_string(), why);
                }
            }
            Some(ModelKind::CompassGait) => {
                let why = "not used by --model compass-gait (point feet, its one section)";
                if let Some(t) = self.trailing {
                    return refuse("--trailing", t.name().to_string(), why);
                }
                if let Some(v) = self.slope {
                    return refuse(
                        "--slope",
                        format!("{v:?}"),
                        "only for --model simplest-walker (the compass gait's slope is its configuration's walker.slope)",
                    );
                }
            }
            None => {
                if let Some(v) = self.slope {
                    return refuse(
                        "--slope",
                        format!("{v:?}"),
                        "only for --model simplest-walker (a configuration's slope is walker.slope)",
                    );
                }
            }
        }
        if let (Some(m), Some(sec)) = (self.model, self.section) {
            return refuse(
                "--section",
                sec.name().to_string(),
                &format!("not used by --model {}: it has its own section", m.name()),
            );
        }
        Ok(())
    }
}

/// A walker ready for analysis.
pub enum Subject {
    /// The simplest walking model.
    Simplest(SimplestWalker),
    /// The compass gait's reduced-coordinate fast path, with its source's label.
    Compass(Box<CompassGait>, String),
    /// A contact-phases walker at its foot-strike section.
    Walker(Box<WalkerMap>, Box<WalkerConfig>, String),
    /// A contact-phases walker at its knee-lock or heel-strike section.
    Section(Box<SectionMap>, Box<WalkerConfig>, String),
}

impl Subject {
    fn map(&self) -> &dyn StepMap {
        match self {
            Subject::Simplest(s) => s,
            Subject::Compass(m, _) => m.as_ref(),
            Subject::Walker(m, _, _) => m.as_ref(),
            Subject::Section(m, _, _) => m.as_ref(),
        }
    }
    fn label(&self) -> String {
        match self {
            Subject::Simplest(_) => "simplest-walker".into(),
            Subject::Compass(_, l) => format!("{l} (reduced compass path)"),
            Subject::Walker(_, _, l) | Subject::Section(_, _, l) => l.clone(),
        }
    }
    fn guess(&self, args: &WalkerArgs) -> Result<Vec<f64>, UserError> {
        let names = self.map().names();
        if let Some(g) = &args.guess {
            if g.len() != names.len() {
                return Err(UserError(format!(
                    "--guess {}: expected {} values ({}), got {}",
                    join(g),
                    names.len(),
                    names.join(", "),
                    g.len()
                )));
            }
            return Ok(g.clone());
        }
        let start = match self {
            Subject::Simplest(_) => SimplestWalker::asymptotic_gait(args.slope()).to_vec(),
            Subject::Compass(m, _) => m.start().to_vec(),
            Subject::Walker(m, _, _) => m.start().to_vec(),
            Subject::Section(m, _, _) => m.start().to_vec(),
        };
        if start.len() != names.len() {
            let why = format!(
                "the section has {} coordinates ({}), the configuration's start.z {}; give --guess",
                names.len(),
                names.join(", "),
                start.len()
            );
            return Err(UserError(match args.trailing {
                Some(t) => format!("--trailing {}: {why}", t.name()),
                None => format!("start.z: {why}"),
            }));
        }
        Ok(start)
    }
}

fn join(v: &[f64]) -> String {
    v.iter()
        .map(|x| x.to_string())
        .collect::<Vec<_>>()
        .join(",")
}

fn map_options(args: &WalkerArgs) -> Result<WalkerMapOptions, UserError> {
    Ok(WalkerMapOptions {
        rtol: Some(args.rtol()),
        atol: Some(args.rtol()),
        trailing: args.trailing.map(TrailingArg::kind),
        memory: None,
    })
}

fn newton_options(args: &WalkerArgs) -> NewtonOptions {
    NewtonOptions {
        tol: args.tol,
        ..NewtonOptions::default()
    }
}

fn set_threads(n: Option<usize>) -> Result<(), UserError> {
    if let Some(n) = n {
        // Fails only if the pool was already built (tests calling twice): keep the first.
        let _ = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global();
    }
    Ok(())
}

/// The step map of a command that varies configuration fields (continue, sweep, atlas): the
/// general engine's foot-strike map, or with `--model compass-gait` the reduced compass path.
#[derive(Debug, Clone, Copy)]
enum FieldMap {
    Walker(WalkerMapOptions),
    Compass(CompassMapOptions),
}

/// The configuration of a command that varies configuration fields (continue, sweep, atlas),
/// its label and its step map. `--model simplest-walker` has no fields to vary, so it is
/// refused rather than ignored; `--model compass-gait` varies the fields of its configuration
/// (default: the `compass-gait` preset).
fn field_config(args: &WalkerArgs) -> Result<(WalkerConfig, String, FieldMap), UserError> {
    if let Some(m @ ModelKind::SimplestWalker) = &args.model {
        return Err(UserError(format!(
            "--model {}: this command varies configuration fields; use --preset or --config",
            m.name()
        )));
    }
    if let Some(v) = args.slope {
        return Err(UserError(format!(
            "--slope {v:?}: only for --model simplest-walker (a configuration's slope is walker.slope)"
        )));
    }
    if let Some(sec) = args.section {
        return Err(UserError(format!(
            "--section {}: not used by this command (its step maps use the foot-strike section)",
            sec.name()
        )));
    }
    let (cfg, label, map) = if args.model == Some(ModelKind::CompassGait) {
        if let Some(t) = args.trailing {
            return Err(UserError(format!(
                "--trailing {}: not used by --model compass-gait (point feet, its one section)",
                t.name()
            )));
        }
        let mut a = args.clone();
        if a.config.is_none() && a.preset.is_none() {
            a.preset = Some("compass-gait".into());
        }
        let (cfg, label) = base_config(&a)?;
        let opts = CompassMapOptions {
            rtol: Some(args.rtol()),
            atol: Some(args.rtol()),
        };
        opts.build(&cfg)
            .map_err(|e| UserError(format!("--model compass-gait with {label}: {e}")))?;
        (
            cfg,
            format!("{label} (reduced compass path)"),
            FieldMap::Compass(opts),
        )
    } else {
        let (cfg, label) = base_config(args)?;
        (cfg, label, FieldMap::Walker(map_options(args)?))
    };
    if let Some(g) = &args.guess {
        let names = match map {
            FieldMap::Walker(o) => o.build(&cfg).map_err(user)?.names(),
            FieldMap::Compass(o) => o.build(&cfg).map_err(user)?.names(),
        };
        if g.len() != names.len() {
            return Err(UserError(format!(
                "--guess {}: expected {} values ({}), got {}",
                join(g),
                names.len(),
                names.join(", "),
                g.len()
            )));
        }
    }
    Ok((cfg, label, map))
}

fn base_config(args: &WalkerArgs) -> Result<(WalkerConfig, String), UserError> {
    let src = match &args.config {
        Some(p) => Source::Config(p.clone()),
        None => Source::Preset(args.preset().to_string()),
    };
    Ok((load_sim_config(&src)?, src.label()))
}

/// Build the subject of a command.
pub fn subject(args: &WalkerArgs) -> Result<Subject, UserError> {
    args.check_used()?;
    set_threads(args.threads)?;
    match args.model {
        Some(ModelKind::SimplestWalker) => {
            let w = match args.rtol {
                None => SimplestWalker::new(args.slope()),
                Some(r) => SimplestWalker::with_options(
                    args.slope(),
                    gait_search::SimplestOptions {
                        rtol: r,
                        atol: r,
                        ..Default::default()
                    },
                ),
            };
            Ok(Subject::Simplest(
                w.map_err(|e| UserError(format!("--slope: {e}")))?,
            ))
        }
        Some(ModelKind::CompassGait) => {
            let mut a = args.clone();
            if a.config.is_none() && a.preset.is_none() {
                a.preset = Some("compass-gait".into());
            }
            let (cfg, label) = base_config(&a)?;
            let map = CompassGait::from_config(&cfg)
                .and_then(|m| m.with_tolerances(args.rtol(), args.rtol()))
                .map_err(|e| UserError(format!("--model compass-gait with {label}: {e}")))?;
            Ok(Subject::Compass(Box::new(map), label))
        }
        None => {
            let (cfg, label) = base_config(args)?;
            match args.section.unwrap_or(SectionArg::FootStrike) {
                SectionArg::FootStrike => {
                    let map =
                        WalkerMap::with_options(cfg.clone(), map_options(args)?).map_err(user)?;
                    Ok(Subject::Walker(Box::new(map), Box::new(cfg), label))
                }
                sec => {
                    let event = match sec {
                        SectionArg::KneeLock => SectionEvent::KneeLock,
                        _ => SectionEvent::HeelStrike,
                    };
                    let map = SectionMap::new(cfg.clone(), event, args.rtol()).map_err(user)?;
                    Ok(Subject::Section(Box::new(map), Box::new(cfg), label))
                }
            }
        }
    }
}

/// Arguments of `biped fixed-point`.
#[derive(Args, Debug)]
pub struct FixedPointArgs {
    #[command(flatten)]
    walker: WalkerArgs,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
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
        "newton": {"iterations": fp.iterations, "residuals": fp.residuals, "evaluations": fp.evaluations},
    })
}

/// `biped fixed-point`.
/// The report, and whether a fixed point was found (else the exit code is 1).
pub fn fixed_point(args: &FixedPointArgs) -> Result<(String, bool), UserError> {
    let s = subject(&args.walker)?;
    let guess = s.guess(&args.walker)?;
    let watched = Watched::new(s.map(), "fixed-point");
    let result = find_fixed_point(&watched, &guess, &newton_options(&args.walker));
    watched.finish();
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

/// Progress of a long computation on stderr: a spinner on a terminal, else a plain line at
/// most every second.
pub struct Progress {
    what: String,
    bar: Option<indicatif::ProgressBar>,
    last: std::sync::Mutex<Option<std::time::Instant>>,
}

impl Progress {
    /// Start reporting `what`.
    pub fn new(what: &str) -> Self {
        let bar = std::io::stderr().is_terminal().then(|| {
            let pb = indicatif::ProgressBar::new_spinner();
            pb.set_style(
                indicatif::ProgressStyle::with_template("{spinner} {msg} {elapsed}")
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_spinner()),
            );
            pb.set_message(what.to_string());
            pb.enable_steady_tick(std::time::Duration::from_millis(200));
            pb
        });
        Progress {
            what: what.to_string(),
            bar,
            last: std::sync::Mutex::new(None),
        }
    }
    /// Report `msg`; `force` prints a plain line even within a second of the last.
    pub fn report(&self, msg: &str, force: bool) {
        match &self.bar {
            Some(pb) => pb.set_message(format!("{}: {msg}", self.what)),
            None => {
                let Ok(mut last) = self.last.lock() else {
                    return;
                };
                let now = std::time::Instant::now();
                if force || last.is_none_or(|t| now.duration_since(t).as_secs_f64() >= 1.0) {
                    *last = Some(now);
                    eprintln!("{}: {msg}", self.what);
                }
            }
        }
    }
    /// Print `msg` as a line of its own (above the spinner on a terminal): for the steps of a
    /// computation worth keeping on screen.
    pub fn line(&self, msg: &str) {
        match &self.bar {
            Some(pb) => pb.println(msg),
            None => eprintln!("{}: {msg}", self.what),
        }
    }
    /// Clear the bar.
    pub fn finish(&self) {
        if let Some(pb) = &self.bar {
            pb.finish_and_clear();
        }
    }
}

/// A step map that reports its evaluations as progress; the values are the inner map's.
struct Watched<'a> {
    inner: &'a dyn StepMap,
    count: std::sync::atomic::AtomicUsize,
    progress: Progress,
}

impl<'a> Watched<'a> {
    fn new(inner: &'a dyn StepMap, what: &str) -> Self {
        Watched {
            inner,
            count: std::sync::atomic::AtomicUsize::new(0),
            progress: Progress::new(what),
        }
    }
    fn finish(&self) {
        self.progress.finish();
    }
}

impl StepMap for Watched<'_> {
    fn dim(&self) -> usize {
        self.inner.dim()
    }
    fn names(&self) -> Vec<String> {
        self.inner.names()
    }
    fn apply(&self, z: &[f64]) -> Result<gait_search::MapStep, gait_search::MapFailure> {
        let r = self.inner.apply(z);
        let k = self
            .count
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed)
            + 1;
        let msg = match &r {
            Ok(step) => {
                let res = step
                    .z
                    .iter()
                    .zip(z)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                format!("step-map evaluation {k}: |P(z) - z| = {res:.3e}")
            }
            Err(f) => format!("step-map evaluation {k}: {f}"),
        };
        self.progress.report(&msg, k == 1);
        r
    }
}

fn progress_bar(total: usize, what: &str) -> Option<indicatif::ProgressBar> {
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let pb = indicatif::ProgressBar::new(total as u64);
    pb.set_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} {elapsed} eta {eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    pb.set_message(what.to_string());
    Some(pb)
}

fn range(text: &str, what: &str) -> Result<(f64, f64, usize), UserError> {
    // "lo:hi:n" or "lo:hi"
    let parts: Vec<&str> = text.split(':').collect();
    let bad = |why: &str| UserError(format!("{what} `{text}`: {why}"));
    if parts.len() < 2 || parts.len() > 3 {
        return Err(bad("expected LO:HI[:N]"));
    }
    let lo = check::finite(parts[0]).map_err(|e| bad(&format!("LO: {e}")))?;
    let hi = check::finite(parts[1]).map_err(|e| bad(&format!("HI: {e}")))?;
    let n: usize = match parts.get(2) {
        Some(s) => check::axis_points(s).map_err(|e| bad(&format!("N: {e}")))?,
        None => 11,
    };
    if hi < lo {
        return Err(bad("HI is below LO"));
    }
    if n > 1 && hi == lo {
        return Err(bad("HI equals LO: N points of one value"));
    }
    Ok((lo, hi, n))
}

fn shard(text: &Option<String>) -> Result<Option<Shard>, UserError> {
    text.as_deref()
        .map(Shard::parse)
        .transpose()
        .map_err(|e| UserError(format!("--shard: {e}")))
}

/// Arguments of `biped basin`.
#[derive(Args, Debug)]
pub struct BasinArgs {
    #[command(flatten)]
    walker: WalkerArgs,
    /// The two section coordinates varied, by name or index (default: the first angle and its
    /// rate, e.g. theta1,dtheta1).
    #[arg(long, value_delimiter = ',')]
    axes: Option<Vec<String>>,
    /// Range of the first axis, LO:HI:N (default: z* -/+ 0.05, 21 points).
    #[arg(long, allow_hyphen_values = true)]
    x: Option<String>,
    /// Range of the second axis, LO:HI:N (default: z* -/+ 0.5, 21 points).
    #[arg(long, allow_hyphen_values = true)]
    y: Option<String>,
    /// Steps iterated from each grid point (1 ..= 10000).
    #[arg(long, default_value_t = 15, value_parser = basin_steps)]
    steps: usize,
    /// Converged: back within this distance of z* (max norm), 1e-12 ..= 0.1.
    #[arg(long, default_value_t = 1e-4, value_parser = check::conv_tol)]
    conv_tol: f64,
    /// Integrator tolerance of the basin's iterations (coarser than Newton's), 1e-14 ..= 1e-2.
    #[arg(long, default_value = "1e-9", value_parser = check::integrator_tol)]
    basin_rtol: f64,
    /// Only this slice of the grid: K/N.
    #[arg(long)]
    shard: Option<String>,
    /// Continue the run checkpointed in `--out` (`basin.partial`, same command): compute only
    /// the missing points.
    #[arg(long)]
    resume: bool,
    /// Output directory.
    #[arg(long, default_value = "out/basin")]
    out: PathBuf,
    /// Print a JSON summary.
    #[arg(long)]
    json: bool,
}

fn basin_steps(s: &str) -> Result<usize, String> {
    let n = check::count(s)?;
    if n > 10_000 {
        Err("must be at most 10000".into())
    } else {
        Ok(n)
    }
}

/// `biped basin`.
pub fn basin(args: &BasinArgs) -> Result<String, UserError> {
    let s = subject(&args.walker)?;
    // Everything that can be checked before the fixed point is searched.
    let x = args.x.as_deref().map(|t| range(t, "--x")).transpose()?;
    let y = args.y.as_deref().map(|t| range(t, "--y")).transpose()?;
    if let Some(v) = &args.axes {
        if v.len() != 2 {
            return Err(UserError(format!(
                "--axes {}: takes two coordinates",
                v.join(",")
            )));
        }
    }
    shard(&args.shard)?;
    check::out_dir("--out", &args.out)?;
    let fp = find_fixed_point(
        s.map(),
        &s.guess(&args.walker)?,
        &newton_options(&args.walker),
    )
    .map_err(|e| UserError(format!("no fixed point to take the basin of: {e}")))?;
    // Iterate with a coarser map than Newton's.
    let coarse: Subject = match &s {
        Subject::Simplest(_) => Subject::Simplest(
            SimplestWalker::with_options(
                args.walker.slope(),
                gait_search::SimplestOptions {
                    rtol: args.basin_rtol,
                    atol: args.basin_rtol,
                    ..Default::default()
                },
            )
            .map_err(user)?,
        ),
        Subject::Compass(m, l) => Subject::Compass(
            Box::new(
                (**m)
                    .clone()
                    .with_tolerances(args.basin_rtol, args.basin_rtol)
                    .map_err(user)?,
            ),
            l.clone(),
        ),
        Subject::Section(m, cfg, l) => Subject::Section(
            Box::new(SectionMap::new((**cfg).clone(), m.event(), args.basin_rtol).map_err(user)?),
            cfg.clone(),
            l.clone(),
        ),
        Subject::Walker(_, cfg, l) => {
            let mut o = map_options(&args.walker)?;
            o.rtol = Some(args.basin_rtol);
            o.atol = Some(args.basin_rtol);
            Subject::Walker(
                Box::new(WalkerMap::with_options((**cfg).clone(), o).map_err(user)?),
                cfg.clone(),
                l.clone(),
            )
        }
    };
    let names = s.map().names();
    let axis = |t: &str| -> Result<usize, UserError> {
        names
            .iter()
            .position(|n| n == t)
            .or_else(|| t.parse::<usize>().ok().filter(|&i| i < names.len()))
            .ok_or_else(|| UserError(format!("--axes: `{t}` is not one of {}", names.join(", "))))
    };
    let axes = match &args.axes {
        Some(v) if v.len() == 2 => {
            let a = [axis(&v[0])?, axis(&v[1])?];
            if a[0] == a[1] {
                return Err(UserError(format!(
                    "--axes {}: the same coordinate twice",
                    v.join(",")
                )));
            }
            a
        }
        Some(_) => return Err(UserError("--axes takes two coordinates".into())),
        // Default: the first angle and its rate (theta1, dtheta1 at the walker's section).
        None => {
            let d = names.len();
            if d >= 4 && d % 2 == 0 {
                [0, d / 2]
            } else {
                [0, 1]
            }
        }
    };
    let z = &fp.z;
    let (x0, x1, nx) = x.unwrap_or((z[axes[0]] - 0.05, z[axes[0]] + 0.05, 21));
    let (y0, y1, ny) = y.unwrap_or((z[axes[1]] - 0.5, z[axes[1]] + 0.5, 21));
    let spec = BasinSpec {
        axes,
        lo: [x0, y0],
        hi: [x1, y1],
        n: [nx, ny],
        max_steps: args.steps,
        tol: args.conv_tol,
    };
    let sh = shard(&args.shard)?;
    spec.validate(coarse.map().dim(), z).map_err(user)?;
    let total = (0..spec.len())
        .filter(|&i| sh.is_none_or(|s| s.owns(i)))
        .count();
    // The run's identity: the coarse map (walker, configuration, tolerances), z*, the grid.
    let prov = Provenance {
        kind: "basin".into(),
        spec: fingerprint(&format!(
            "basin\n{}\n{:?}\n{:?}",
            subject_text(&coarse),
            z,
            spec
        )),
        title: s.label(),
    };
    let header = Header::new(&prov, sh, total, &command_line());
    let Some((partial, lines)) = open_checkpoint(&args.out, "basin", &header, args.resume)? else {
        let b = Basin::read(&args.out).map_err(user)?;
        return summarize_basin(&b, &args.out, args.json);
    };
    let done = parse_partial(&partial, &lines, gait_search::basin::parse_row)?;
    let pb = progress_bar(total.saturating_sub(done.len()), "basin");
    let tick = |k: usize| {
        if let Some(p) = &pb {
            p.set_position(k as u64);
        }
    };
    let stop = StopHook::from_env();
    let max_steps = spec.max_steps;
    let record = |c: &Cell| {
        partial.append(&[gait_search::basin::row(c, max_steps)]);
        stop.count(1);
    };
    let mut b =
        compute_basin_resuming(coarse.map(), z, &spec, sh, done, &record, &tick).map_err(user)?;
    if let Some(p) = pb {
        p.finish_and_clear();
    }
    b.provenance = Some(prov);
    b.write(&args.out).map_err(user)?;
    if b.shard.is_none() {
        basin_picture(&b, &args.out.join("basin"), &s.label())?;
    }
    finish_checkpoint(&args.out, "basin", &partial)?;
    summarize_basin(&b, &args.out, args.json)
}

fn summarize_basin(b: &Basin, out: &Path, json: bool) -> Result<String, UserError> {
    let tally = b.tally();
    if json {
        return Ok(format!(
            "{}\n",
            json!({
                "z_star": b.z_star,
                "names": b.names,
                "axes": [b.names[b.spec.axes[0]], b.names[b.spec.axes[1]]],
                "points": b.cells.len(),
                "converged_fraction": b.converged_fraction(),
                "tally": tally.iter().map(|(k, n)| json!({"class": k, "count": n})).collect::<Vec<_>>(),
                "shard": b.shard.map(|s| s.to_string()),
                "out": out.display().to_string(),
            })
        ));
    }
    let mut s = String::new();
    wln!(
        s,
        "basin of z* = {:?} over {} x {} ({} points{})",
        b.z_star,
        b.names[b.spec.axes[0]],
        b.names[b.spec.axes[1]],
        b.cells.len(),
        b.shard.map(|s| format!(", shard {s}")).unwrap_or_default()
    );
    wln!(s, "converged fraction: {:.4}", b.converged_fraction());
    for (k, n) in tally {
        wln!(s, "  {k:<16} {n}");
    }
    wln!(s, "wrote {}", out.display());
    Ok(s)
}

/// Colour of a basin class.
fn class_color(class: &str, classes: &[String]) -> plotters::style::RGBColor {
    if class == "converged" {
        return PALETTE[0];
    }
    if class == "other" {
        return plotters::style::RGBColor(170, 170, 170);
    }
    let k = classes
        .iter()
        .filter(|c| *c != "converged" && *c != "other")
        .position(|c| c == class)
        .unwrap_or(0);
    PALETTE[1 + k % (PALETTE.len() - 2)]
}

/// The basin picture (paper Fig. 16 analog): converged in one colour, failures by kind, the
/// fixed point marked.
pub fn basin_picture(b: &Basin, stem: &Path, title: &str) -> Result<(), UserError> {
    let classes: Vec<String> = b.tally().into_iter().map(|(k, _)| k).collect();
    let dx = if b.spec.n[0] > 1 {
        (b.spec.hi[0] - b.spec.lo[0]) / (b.spec.n[0] - 1) as f64
    } else {
        1.0
    };
    let dy = if b.spec.n[1] > 1 {
        (b.spec.hi[1] - b.spec.lo[1]) / (b.spec.n[1] - 1) as f64
    } else {
        1.0
    };
    let mut plot = Plot::new(
        &format!(
            "Basin of attraction: {title} ({:.1}% converged)",
            100.0 * b.converged_fraction()
        ),
        &b.names[b.spec.axes[0]],
        &b.names[b.spec.axes[1]],
    );
    for class in &classes {
        let pts: Vec<(f64, f64)> = b
            .cells
            .iter()
            .filter(|c| c.outcome.class() == class)
            .map(|c| (c.a, c.b))
            .collect();
        plot = plot.with(
            class,
            pts,
            Kind::Cells(dx, dy),
            class_color(class, &classes),
        );
    }
    let zs = (b.z_star[b.spec.axes[0]], b.z_star[b.spec.axes[1]]);
    plot = plot.with(
        "fixed point",
        vec![zs],
        Kind::Points(6),
        plotters::style::RGBColor(220, 20, 20),
    );
    plot.save(stem)
}

/// Arguments of `biped atlas` and `biped sweep`.
#[derive(Args, Debug)]
pub struct AtlasArgs {
    #[command(flatten)]
    walker: WalkerArgs,
    /// First axis: PATH=LO:HI:N (default ankle.k_a=10:110:11).
    #[arg(long, allow_hyphen_values = true)]
    a: Option<String>,
    /// Second axis: PATH=LO:HI:N (default ankle.k_b=10:110:11; `none` for a sweep).
    #[arg(long, allow_hyphen_values = true)]
    b: Option<String>,
    /// A tie applied at every point, e.g. "ankle.k_b = 1.8 * ankle.k_a" (repeatable).
    #[arg(long)]
    tie: Vec<String>,
    /// Steps simulated for the last seed (at most 10000).
    #[arg(long, default_value_t = 10, value_parser = settle_steps)]
    settle: usize,
    /// Only this slice of the rows: K/N.
    #[arg(long)]
    shard: Option<String>,
    /// Continue the run checkpointed in `--out` (`atlas.partial` or `sweep.partial`, same
    /// command): compute only the missing rows.
    #[arg(long)]
    resume: bool,
    /// Output directory.
    #[arg(long, default_value = "out/atlas")]
    out: PathBuf,
    /// Print a JSON summary.
    #[arg(long)]
    json: bool,
}

fn settle_steps(s: &str) -> Result<usize, String> {
    let n = check::count0(s)?;
    if n > 10_000 {
        Err("must be at most 10000".into())
    } else {
        Ok(n)
    }
}

fn axis_arg(flag: &str, text: &str) -> Result<Axis, UserError> {
    let (path, r) = text
        .split_once('=')
        .ok_or_else(|| UserError(format!("{flag} `{text}`: expected PATH=LO:HI:N")))?;
    let (lo, hi, n) = range(r, &format!("{flag} {}", path.trim()))?;
    Ok(Axis {
        path: path.trim().to_string(),
        values: linspace(lo, hi, n),
    })
}

/// The ties, parsed and checked against a configuration: every field exists, no tie sets a
/// field twice or one of the `varied` fields, and no chain of ties is circular.
fn checked_ties(
    texts: &[String],
    cfg: &WalkerConfig,
    varied: &[(&str, &str)],
) -> Result<Vec<Tie>, UserError> {
    let ties = texts
        .iter()
        .map(|t| Tie::parse(t).map_err(|e| UserError(format!("--tie: {e}"))))
        .collect::<Result<Vec<_>, _>>()?;
    let key = |p: &str| gait_search::params::canonical(p);
    for (tie, text) in ties.iter().zip(texts) {
        for field in [&tie.target, &tie.source] {
            gait_search::params::get(cfg, field)
                .map_err(|e| UserError(format!("--tie `{text}`: {e}")))?;
        }
        if key(&tie.target) == key(&tie.source) {
            return Err(UserError(format!(
                "--tie `{text}`: circular: `{}` is tied to itself",
                tie.target
            )));
        }
        for (flag, path) in varied {
            if key(&tie.target) == key(path) {
                return Err(UserError(format!(
                    "--tie `{text}`: sets `{path}`, which {flag} varies"
                )));
            }
        }
    }
    for (i, t) in ties.iter().enumerate() {
        if let Some(j) = ties[..i]
            .iter()
            .position(|u| key(&u.target) == key(&t.target))
        {
            return Err(UserError(format!(
                "--tie `{}` and --tie `{}`: both set `{}`",
                texts[j], texts[i], t.target
            )));
        }
    }
    // A cycle: following target -> source from a tie comes back to its target.
    for (t, text) in ties.iter().zip(texts) {
        let mut cur = key(&t.source);
        for _ in 0..=ties.len() {
            if cur == key(&t.target) {
                return Err(UserError(format!(
                    "--tie `{text}`: circular: `{}` depends on itself through the ties",
                    t.target
                )));
            }
            match ties.iter().find(|u| key(&u.target) == cur) {
                Some(u) => cur = key(&u.source),
                None => break,
            }
        }
    }
    Ok(ties)
}

/// Every value of each axis (the other axis at its first value), with the ties, must give a
/// valid configuration: refused before any work, naming the axis and the value.
fn check_axes(cfg: &WalkerConfig, axes: &[(&str, &Axis)], ties: &[Tie]) -> Result<(), UserError> {
    let key = |p: &str| gait_search::params::canonical(p);
    for (flag, a) in axes {
        gait_search::params::get(cfg, &a.path)
            .map_err(|e| UserError(format!("{flag} {}: {e}", a.path)))?;
    }
    if axes.len() == 2 && key(&axes[0].1.path) == key(&axes[1].1.path) {
        return Err(UserError(format!(
            "--a {} and --b {}: the same field on both axes",
            axes[0].1.path, axes[1].1.path
        )));
    }
    let with_ties = if ties.is_empty() {
        ""
    } else {
        " (with the ties)"
    };
    let try_point = |values: &[(usize, f64)]| -> Result<(), UserError> {
        let set: Vec<(String, f64)> = values
            .iter()
            .map(|&(k, v)| (axes[k].1.path.clone(), v))
            .collect();
        let mut c = cfg.clone();
        gait_search::params::set_with_ties(&mut c, &set, ties).map_err(|e| {
            let (k, v) = values[0];
            let at = values
                .get(1)
                .map(|&(j, o)| format!(" at {}={o:?}", axes[j].1.path))
                .unwrap_or_default();
            UserError(format!(
                "{} {}={v:?}{at}: not a valid configuration{with_ties}: {e}",
                axes[k].0, axes[k].1.path
            ))
        })
    };
    if axes.len() == 2 {
        let (a, b) = (&axes[0].1.values, &axes[1].1.values);
        if a.len() * b.len() <= 100_000 {
            // Every grid point (a few seconds at most).
            for &va in a {
                for &vb in b {
                    try_point(&[(0, va), (1, vb)])?;
                }
            }
        } else {
            // Every value of each axis, with the other at its first value.
            for &va in a {
                try_point(&[(0, va), (1, b[0])])?;
            }
            for &vb in b {
                try_point(&[(1, vb), (0, a[0])])?;
            }
        }
    } else {
        for &v in &axes[0].1.values {
            try_point(&[(0, v)])?;
        }
    }
    Ok(())
}

fn run_atlas(args: &AtlasArgs, axes: Vec<Axis>, name: &str) -> Result<String, UserError> {
    set_threads(args.walker.threads)?;
    let (cfg, label, map) = field_config(&args.walker)?;
    match map {
        FieldMap::Walker(o) => run_atlas_with(args, axes, name, cfg, label, o),
        FieldMap::Compass(o) => run_atlas_with(args, axes, name, cfg, label, o),
    }
}

fn run_atlas_with<F: MapFactory + std::fmt::Debug>(
    args: &AtlasArgs,
    axes: Vec<Axis>,
    name: &str,
    cfg: WalkerConfig,
    label: String,
    map: F,
) -> Result<String, UserError> {
    let sh = shard(&args.shard)?;
    check::out_dir("--out", &args.out)?;
    let mut base = cfg;
    if let Some(g) = &args.walker.guess {
        base.start.z = g.clone();
    }
    let flags = ["--a", "--b"];
    let varied: Vec<(&str, &str)> = axes
        .iter()
        .zip(flags)
        .map(|(a, f)| (f, a.path.as_str()))
        .collect();
    let ties = checked_ties(&args.tie, &base, &varied)?;
    let named: Vec<(&str, &Axis)> = axes.iter().zip(flags).map(|(a, f)| (f, a)).collect();
    check_axes(&base, &named, &ties)?;
    let spec = AtlasSpec {
        axes,
        ties,
        newton: newton_options(&args.walker),
        map,
        settle_steps: args.settle,
    };
    gait_search::atlas::check_atlas(&base, &spec).map_err(user)?;
    let rows = spec.axes[0].values.len();
    let cols = spec.axes.get(1).map_or(1, |a| a.values.len());
    let total = (0..rows).filter(|&i| sh.is_none_or(|s| s.owns(i))).count() * cols;
    // The run's identity: the base configuration (with --guess), axes, ties, options.
    let prov = Provenance {
        kind: name.into(),
        spec: fingerprint(&format!("{name}\n{base:?}\n{spec:?}")),
        title: label.clone(),
    };
    let header = Header::new(&prov, sh, total, &command_line());
    let Some((partial, lines)) = open_checkpoint(&args.out, name, &header, args.resume)? else {
        let a = Atlas::read(&args.out, name).map_err(user)?;
        return summarize_atlas(&a, &args.out, name, args.json);
    };
    let done = parse_partial(&partial, &lines, gait_search::atlas::parse_row)?;
    let pb = progress_bar(total.saturating_sub(done.len()), name);
    let tick = |k: usize| {
        if let Some(p) = &pb {
            p.set_position(k as u64);
        }
    };
    let stop = StopHook::from_env();
    let record = |row: &[AtlasPoint]| {
        let lines: Vec<String> = row.iter().map(gait_search::atlas::row).collect();
        partial.append(&lines);
        stop.count(lines.len());
    };
    let mut atlas = compute_atlas_resuming(&base, &spec, sh, done, &record, &tick).map_err(user)?;
    if let Some(p) = pb {
        p.finish_and_clear();
    }
    atlas.provenance = Some(prov);
    atlas.write(&args.out, name).map_err(user)?;
    if atlas.shard.is_none() {
        atlas_picture(&atlas, &args.out.join(name), &label)?;
    }
    finish_checkpoint(&args.out, name, &partial)?;
    summarize_atlas(&atlas, &args.out, name, args.json)
}

/// `biped atlas`.
pub fn atlas(args: &AtlasArgs) -> Result<String, UserError> {
    let a = axis_arg("--a", args.a.as_deref().unwrap_or("ankle.k_a=10:110:11"))?;
    let mut axes = vec![a];
    match args.b.as_deref() {
        Some("none") => {}
        b => axes.push(axis_arg("--b", b.unwrap_or("ankle.k_b=10:110:11"))?),
    }
    run_atlas(args, axes, "atlas")
}

/// `biped sweep`: one axis, every value on its own.
pub fn sweep(args: &AtlasArgs) -> Result<String, UserError> {
    if let Some(b) = &args.b {
        return Err(UserError(format!(
            "--b {b}: sweep varies one axis (--a); use atlas for two"
        )));
    }
    let a = axis_arg("--a", args.a.as_deref().unwrap_or("ankle.k_a=10:70:13"))?;
    run_atlas(args, vec![a], "sweep")
}

fn summarize_atlas(a: &Atlas, out: &Path, name: &str, json: bool) -> Result<String, UserError> {
    let mut counts: Vec<(String, usize, usize)> = Vec::new();
    for p in &a.points {
        match counts.iter_mut().find(|(g, _, _)| *g == p.gait) {
            Some(e) => {
                e.1 += 1;
                e.2 += p.stable as usize;
            }
            None => counts.push((p.gait.clone(), 1, p.stable as usize)),
        }
    }
    counts.sort();
    if json {
        return Ok(format!(
            "{}\n",
            json!({
                "kind": name,
                "axes": a.axes.iter().map(|x| &x.path).collect::<Vec<_>>(),
                "points": a.points.len(),
                "found": a.points.iter().filter(|p| p.found).count(),
                "gaits": counts.iter().map(|(g, n, s)| json!({"gait": g, "points": n, "stable": s})).collect::<Vec<_>>(),
                "shard": a.shard.map(|s| s.to_string()),
                "out": out.display().to_string(),
            })
        ));
    }
    let mut s = String::new();
    wln!(
        s,
        "{name} over {} ({} points{})",
        a.axes
            .iter()
            .map(|x| x.path.clone())
            .collect::<Vec<_>>()
            .join(" x "),
        a.points.len(),
        a.shard.map(|s| format!(", shard {s}")).unwrap_or_default()
    );
    for (g, n, st) in &counts {
        wln!(s, "  gait {g:<6} {n:>5} points, {st} stable");
    }
    wln!(s, "wrote {}", out.display());
    Ok(s)
}

/// The gait map (atlas) or the sweep's curves.
pub fn atlas_picture(a: &Atlas, stem: &Path, title: &str) -> Result<(), UserError> {
    if a.axes.len() == 2 {
        let (va, vb) = (&a.axes[0].values, &a.axes[1].values);
        let step = |v: &[f64]| {
            if v.len() > 1 {
                (v[v.len() - 1] - v[0]) / (v.len() - 1) as f64
            } else {
                1.0
            }
        };
        let (dx, dy) = (step(va), step(vb));
        let mut gaits: Vec<String> = a.points.iter().map(|p| p.gait.clone()).collect();
        gaits.sort();
        gaits.dedup();
        let mut plot = Plot::new(
            &format!("Gait atlas: {title}"),
            &a.axes[0].path,
            &a.axes[1].path,
        );
        for (k, g) in gaits.iter().enumerate() {
            for stable in [true, false] {
                let pts: Vec<(f64, f64)> = a
                    .points
                    .iter()
                    .filter(|p| &p.gait == g && p.stable == stable)
                    .map(|p| (p.a, p.b))
                    .collect();
                if pts.is_empty() {
                    continue;
                }
                let base = if g == "none" {
                    plotters::style::RGBColor(230, 230, 230)
                } else {
                    PALETTE[k % PALETTE.len()]
                };
                let color = if stable { base } else { lighten(base) };
                let name = if g == "none" {
                    "no gait found".to_string()
                } else {
                    format!(
                        "gait {g}{}",
                        if stable { " (stable)" } else { " (unstable)" }
                    )
                };
                let (w, h) = if stable {
                    (dx * 0.95, dy * 0.95)
                } else {
                    (dx * 0.6, dy * 0.6)
                };
                plot = plot.with(&name, pts, Kind::Cells(w, h), color);
            }
        }
        return plot.save(stem);
    }
    let found: Vec<_> = a.points.iter().filter(|p| p.found).collect();
    let path = &a.axes[0].path;
    Plot::new(
        &format!("Sweep: {title}"),
        path,
        "velocity (l/s), specific resistance, max |multiplier|",
    )
    .with(
        "velocity",
        found.iter().map(|p| (p.a, p.velocity)).collect(),
        Kind::Line,
        PALETTE[0],
    )
    .with(
        "specific resistance",
        found.iter().map(|p| (p.a, p.specific_resistance)).collect(),
        Kind::Line,
        PALETTE[1],
    )
    .with(
        "max |multiplier|",
        found.iter().map(|p| (p.a, p.max_multiplier)).collect(),
        Kind::Points(4),
        PALETTE[2],
    )
    .save(stem)
}

fn lighten(c: plotters::style::RGBColor) -> plotters::style::RGBColor {
    let f = |x: u8| (x as u16 + (255 - x as u16) * 6 / 10) as u8;
    plotters::style::RGBColor(f(c.0), f(c.1), f(c.2))
}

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
    #[arg(long, default_value_t = 500, value_parser = max_points)]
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

fn max_points(s: &str) -> Result<usize, String> {
    let n = check::count(s)?;
    if n > 100_000 {
        Err("must be at most 100000".into())
    } else {
        Ok(n)
    }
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

fn write_branch(b: &Branch, dir: &Path, title: &str) -> Result<(), UserError> {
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
    Plot::new(
        &format!("Continuation: {title}"),
        &b.param,
        "velocity, specific resistance, max |multiplier|",
    )
    .with(
        "velocity (l/s)",
        b.points.iter().map(|p| (p.p, p.velocity)).collect(),
        Kind::Line,
        PALETTE[0],
    )
    .with(
        "specific resistance",
        b.points
            .iter()
            .filter_map(|p| p.specific_resistance.map(|s| (p.p, s)))
            .collect(),
        Kind::Line,
        PALETTE[1],
    )
    .with(
        "max |multiplier|",
        b.points.iter().map(|p| (p.p, p.max_multiplier)).collect(),
        Kind::Line,
        PALETTE[2],
    )
    .save(&dir.join("branch"))
}

/// Arguments of `biped merge`.
#[derive(Args, Debug)]
pub struct MergeArgs {
    /// Shard output directories (each with basin.* , atlas.* or sweep.*).
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// Output directory of the merged result.
    #[arg(long)]
    out: PathBuf,
}

/// The title of a merged result's figures: the unsharded run's, from the shards' provenance.
fn title(prov: &Option<Provenance>) -> &str {
    prov.as_ref()
        .map(|p| p.title.as_str())
        .filter(|t| !t.is_empty())
        .unwrap_or("merged")
}

/// `biped merge`: the shards are checked before anything is written (see `merge_inputs`).
pub fn merge(args: &MergeArgs) -> Result<String, UserError> {
    let name = merge_inputs(&args.dirs, &args.out)?;
    let label = |d: &PathBuf| d.display().to_string();
    if name == "basin" {
        let parts = args
            .dirs
            .iter()
            .map(|d| Basin::read(d).map(|b| (label(d), b)))
            .collect::<Result<Vec<_>, _>>()
            .map_err(user)?;
        let b = Basin::merge_labelled(parts).map_err(user)?;
        b.write(&args.out).map_err(user)?;
        basin_picture(&b, &args.out.join("basin"), title(&b.provenance))?;
        checkpoint::finish(&args.out, name).map_err(user)?;
        return summarize_basin(&b, &args.out, false);
    }
    let parts = args
        .dirs
        .iter()
        .map(|d| Atlas::read(d, name).map(|a| (label(d), a)))
        .collect::<Result<Vec<_>, _>>()
        .map_err(user)?;
    let a = Atlas::merge_labelled(parts).map_err(user)?;
    a.write(&args.out, name).map_err(user)?;
    atlas_picture(&a, &args.out.join(name), title(&a.provenance))?;
    checkpoint::finish(&args.out, name).map_err(user)?;
    summarize_atlas(&a, &args.out, name, false)
}

/// The kind (`basin`, `atlas`, `sweep`) of the shard directories `dirs`, once they are checked
/// to be finished results of one kind, and `out` none of them (by canonical path).
fn merge_inputs(dirs: &[PathBuf], out: &Path) -> Result<&'static str, UserError> {
    const KINDS: [&str; 3] = ["basin", "atlas", "sweep"];
    let out_canon = canonical_target(out);
    let mut kind: Option<(&'static str, &PathBuf)> = None;
    for d in dirs {
        let canon = std::fs::canonicalize(d)
            .map_err(|e| UserError(format!("merge input {}: {e}", d.display())))?;
        if !canon.is_dir() {
            return Err(UserError(format!(
                "merge input {}: not a directory",
                d.display()
            )));
        }
        if out_canon.as_ref() == Some(&canon) {
            return Err(UserError(format!(
                "--out {}: is the merge input {} (the merged result would overwrite it)",
                out.display(),
                d.display()
            )));
        }
        if checkpoint::is_incomplete(d) {
            return Err(UserError(format!(
                "merge input {}: an unfinished run ({} marker): finish it with the same command \
                 and --resume first",
                d.display(),
                checkpoint::INCOMPLETE
            )));
        }
        let held: Vec<&'static str> = KINDS
            .into_iter()
            .filter(|k| d.join(format!("{k}.json")).is_file())
            .collect();
        match kind {
            None => match held.as_slice() {
                [k] => kind = Some((k, d)),
                [] => {
                    return Err(UserError(format!(
                        "merge input {}: no basin.json, atlas.json or sweep.json",
                        d.display()
                    )))
                }
                many => {
                    return Err(UserError(format!(
                        "merge input {}: holds several kinds of result ({}): merge shard \
                         directories of one kind",
                        d.display(),
                        many.join(", ")
                    )))
                }
            },
            Some((k, first)) if !held.contains(&k) => {
                return Err(UserError(format!(
                    "merge input {}: holds {}, not {} {k} like {}",
                    d.display(),
                    if held.is_empty() {
                        "no basin, atlas or sweep".to_string()
                    } else {
                        held.iter()
                            .map(|h| format!("{} {h}", article(h)))
                            .collect::<Vec<_>>()
                            .join(" and ")
                    },
                    article(k),
                    first.display()
                )))
            }
            Some(_) => {}
        }
    }
    kind.map(|(k, _)| k)
        .ok_or_else(|| UserError("merge: no input directories".into()))
}

fn article(kind: &str) -> &'static str {
    if kind.starts_with('a') {
        "an"
    } else {
        "a"
    }
}

/// The canonical form of a path that may not exist yet: its longest existing ancestor
/// canonicalized, the rest appended.
fn canonical_target(p: &Path) -> Option<PathBuf> {
    let mut rest = Vec::new();
    let mut cur = if p.as_os_str().is_empty() {
        PathBuf::from(".")
    } else {
        p.to_path_buf()
    };
    loop {
        if let Ok(c) = std::fs::canonicalize(&cur) {
            let mut c = c;
            for part in rest.iter().rev() {
                c.push(part);
            }
            return Some(c);
        }
        let name = cur.file_name()?.to_os_string();
        rest.push(name);
        cur = match cur.parent() {
            Some(q) if !q.as_os_str().is_empty() => q.to_path_buf(),
            _ => PathBuf::from("."),
        };
    }
}

/// What determines a subject's step map, as text for the run's fingerprint.
fn subject_text(s: &Subject) -> String {
    match s {
        Subject::Simplest(m) => format!("{m:?}"),
        Subject::Compass(m, _) => format!("{m:?}"),
        Subject::Walker(m, cfg, _) => format!("{m:?}\n{cfg:?}"),
        Subject::Section(m, cfg, _) => format!("{m:?}\n{cfg:?}"),
    }
}

fn command_line() -> String {
    std::env::args().collect::<Vec<_>>().join(" ")
}

/// The checkpoint of a grid run in `out`. Without `resume`: a fresh start (stale outputs of
/// this kind removed, the `INCOMPLETE` marker and the partial file's header written). With
/// `resume`: the partial file if its header is this run's (refused otherwise), or `None` if
/// `out` holds this very run finished (its `<name>.json` has this provenance and shard), or a
/// fresh start if `out` holds neither; a finished run of another specification is refused.
fn open_checkpoint(
    out: &Path,
    name: &str,
    header: &Header,
    resume: bool,
) -> Result<Option<(Partial, Vec<String>)>, UserError> {
    let stale: Vec<String> = ["csv", "json", "png", "svg"]
        .iter()
        .map(|e| format!("{name}.{e}"))
        .collect();
    let stale: Vec<&str> = stale.iter().map(String::as_str).collect();
    if resume {
        if let Some(found) = checkpoint::resume(out, name, header).map_err(user)? {
            return Ok(Some(found));
        }
        let json = out.join(format!("{name}.json"));
        if json.exists() {
            #[derive(serde::Deserialize)]
            struct Finished {
                #[serde(default)]
                provenance: Option<Provenance>,
                #[serde(default)]
                shard: Option<Shard>,
            }
            let text = std::fs::read_to_string(&json)
                .map_err(|e| UserError(format!("{}: {e}", json.display())))?;
            let f: Finished = serde_json::from_str(&text)
                .map_err(|e| UserError(format!("{}: {e}", json.display())))?;
            let same = f.provenance.as_ref().is_some_and(|p| p.spec == header.spec)
                && f.shard.map(|s| s.to_string()) == header.shard;
            if same && !checkpoint::is_incomplete(out) {
                return Ok(None);
            }
            return Err(UserError(format!(
                "--resume: {} holds a finished {name} of another run (spec {}, shard {}), \
                 not this one (spec {}, shard {}); remove it or run without --resume",
                out.display(),
                f.provenance.map_or("unknown".into(), |p| p.spec),
                f.shard.map_or("none".into(), |s| s.to_string()),
                header.spec,
                header.shard.as_deref().unwrap_or("none")
            )));
        }
    }
    let old = checkpoint::partial_path(out, name);
    if !resume && old.exists() {
        eprintln!(
            "note: {} (an unfinished earlier run) is discarded: this run starts afresh \
             (--resume continues a run)",
            old.display()
        );
    }
    let p = checkpoint::start(out, name, header, &stale).map_err(user)?;
    Ok(Some((p, Vec::new())))
}

/// The finished points of a partial file.
fn parse_partial<T>(
    partial: &Partial,
    lines: &[String],
    parse: impl Fn(&str) -> Result<T, String>,
) -> Result<Vec<T>, UserError> {
    lines
        .iter()
        .enumerate()
        .map(|(k, l)| {
            parse(l).map_err(|e| {
                UserError(format!(
                    "{}: line {}: {e}; remove it or run without --resume",
                    partial.path().display(),
                    k + 2
                ))
            })
        })
        .collect()
}

/// The final outputs are written: drop the marker and the partial file; report a checkpoint
/// that could not be written (the result itself is complete).
fn finish_checkpoint(out: &Path, name: &str, partial: &Partial) -> Result<(), UserError> {
    if let Some(e) = partial.error() {
        eprintln!("warning: the checkpoint could not be written ({e}); the result is complete");
    }
    checkpoint::finish(out, name).map_err(user)
}

/// A test hook standing in for a kill: with `BIPED_CHECKPOINT_STOP_AFTER=N` in the
/// environment, a grid run exits (status 3) as soon as N points are in its partial file.
struct StopHook {
    after: Option<usize>,
    written: std::sync::atomic::AtomicUsize,
}

impl StopHook {
    fn from_env() -> Self {
        StopHook {
            after: std::env::var("BIPED_CHECKPOINT_STOP_AFTER")
                .ok()
                .and_then(|v| v.parse().ok()),
            written: std::sync::atomic::AtomicUsize::new(0),
        }
    }

    fn count(&self, n: usize) {
        if let Some(after) = self.after {
            let total = self
                .written
                .fetch_add(n, std::sync::atomic::Ordering::SeqCst)
                + n;
            if total >= after {
                eprintln!("BIPED_CHECKPOINT_STOP_AFTER={after}: stopping after {total} points");
                std::process::exit(3);
            }
        }
    }
}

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
    #[arg(long, default_value_t = 10, value_parser = budget)]
    stages: usize,
    /// Evaluations at the target stiffness (1 ..= 10000).
    #[arg(long, default_value_t = 240, value_parser = budget)]
    budget: usize,
    /// Most evaluations spent adapting the schedule at one homotopy step (1 ..= 10000).
    #[arg(long, default_value_t = 48, value_parser = budget)]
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

fn budget(s: &str) -> Result<usize, String> {
    let n = check::count(s)?;
    if n > 10_000 {
        Err("must be at most 10000".into())
    } else {
        Ok(n)
    }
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
