//! The walker flags shared by the analysis commands (`--model`, `--preset`, `--config`,
//! `--trailing`, `--guess`, tolerances, `--threads`, `--section`) and the walker they choose.

use std::path::PathBuf;

use clap::Args;
use contact_phases::{ContactKind, SectionEvent, WalkerConfig};
use gait_search::{
    CompassGait, CompassMapOptions, MapFactory, NewtonOptions, SectionMap, SimplestWalker, StepMap,
    WalkerMap, WalkerMapOptions,
};

use crate::{check, load_sim_config, Source, UserError};

pub(crate) fn user(e: impl std::fmt::Display) -> UserError {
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
    pub(crate) fn name(self) -> &'static str {
        match self {
            ModelKind::SimplestWalker => "simplest-walker",
            ModelKind::CompassGait => "compass-gait",
        }
    }
}

impl SectionArg {
    pub(crate) fn name(self) -> &'static str {
        match self {
            SectionArg::FootStrike => "foot-strike",
            SectionArg::KneeLock => "knee-lock",
            SectionArg::HeelStrike => "heel-strike",
        }
    }
}

impl TrailingArg {
    pub(crate) fn name(self) -> &'static str {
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
pub(crate) const DEFAULT_RTOL: f64 = 1e-12;
/// The default slope of the simplest walker.
pub(crate) const DEFAULT_SLOPE: f64 = 0.009;

/// Which walker: a simulation preset or file, or the simplest walking model.
#[derive(Args, Debug, Clone)]
pub struct WalkerArgs {
    /// `simplest-walker` (Garcia et al. 1998) instead of a simulation preset, or
    /// `compass-gait`: the compass gait's reduced-coordinate fast path (the `compass-gait`
    /// preset, or `--config F` with its topology; the same map as the preset, about 8x faster).
    #[arg(long, value_enum)]
    pub(crate) model: Option<ModelKind>,
    /// Slope of the simplest walker, rad [default: 0.009] (with `--model simplest-walker` only).
    #[arg(long, allow_hyphen_values = true, value_parser = check::finite)]
    pub(crate) slope: Option<f64>,
    /// A simulation preset (gait1 .. gait5, prototype, compass-gait) [default: prototype].
    #[arg(long, conflicts_with = "config")]
    pub(crate) preset: Option<String>,
    /// A simulation configuration in TOML.
    #[arg(long)]
    pub(crate) config: Option<PathBuf>,
    /// Trailing-foot contact of the section (default: the configuration's).
    #[arg(long, value_enum)]
    pub(crate) trailing: Option<TrailingArg>,
    /// Starting guess of the fixed point, comma separated (default: the configuration's start,
    /// or Garcia's asymptotic estimate for the simplest walker).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true, value_parser = check::state_value)]
    pub(crate) guess: Option<Vec<f64>>,
    /// Newton tolerance on |P(z) - z|, 1e-15 ..= 1e-3.
    #[arg(long, default_value = "1e-11", value_parser = check::newton_tol)]
    pub(crate) tol: f64,
    /// Integrator tolerance (rtol = atol) of the step map, 1e-14 ..= 1e-2 [default: 1e-12;
    /// the simplest walker's own defaults with `--model simplest-walker`].
    #[arg(long, value_parser = check::integrator_tol)]
    pub(crate) rtol: Option<f64>,
    /// Worker threads (default: all cores; at most 4 per core). Results do not depend on it.
    #[arg(long, value_parser = check::threads)]
    pub(crate) threads: Option<usize>,
    /// Poincare section [default: foot-strike] (not with `--model`).
    #[arg(long, value_enum)]
    pub(crate) section: Option<SectionArg>,
}

impl WalkerArgs {
    pub(crate) fn rtol(&self) -> f64 {
        self.rtol.unwrap_or(DEFAULT_RTOL)
    }
    pub(crate) fn slope(&self) -> f64 {
        self.slope.unwrap_or(DEFAULT_SLOPE)
    }
    pub(crate) fn preset(&self) -> &str {
        self.preset.as_deref().unwrap_or("prototype")
    }
    /// Refuse the flags that the chosen walker does not use.
    pub(crate) fn check_used(&self) -> Result<(), UserError> {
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
    pub(crate) fn map(&self) -> &dyn StepMap {
        match self {
            Subject::Simplest(s) => s,
            Subject::Compass(m, _) => m.as_ref(),
            Subject::Walker(m, _, _) => m.as_ref(),
            Subject::Section(m, _, _) => m.as_ref(),
        }
    }
    pub(crate) fn label(&self) -> String {
        match self {
            Subject::Simplest(_) => "simplest-walker".into(),
            Subject::Compass(_, l) => format!("{l} (reduced compass path)"),
            Subject::Walker(_, _, l) | Subject::Section(_, _, l) => l.clone(),
        }
    }
    pub(crate) fn guess(&self, args: &WalkerArgs) -> Result<Vec<f64>, UserError> {
        let names = self.map().names();
        if let Some(g) = &args.guess {
            check_guess(g, &names)?;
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

/// `--guess` must have one value per section coordinate.
fn check_guess(g: &[f64], names: &[String]) -> Result<(), UserError> {
    if g.len() != names.len() {
        return Err(UserError(format!(
            "--guess {}: expected {} values ({}), got {}",
            join(g),
            names.len(),
            names.join(", "),
            g.len()
        )));
    }
    Ok(())
}

pub(crate) fn join(v: &[f64]) -> String {
    v.iter()
        .map(|x| x.to_string())
        .collect::<Vec<_>>()
        .join(",")
}

pub(crate) fn map_options(args: &WalkerArgs) -> Result<WalkerMapOptions, UserError> {
    Ok(WalkerMapOptions {
        rtol: Some(args.rtol()),
        atol: Some(args.rtol()),
        trailing: args.trailing.map(TrailingArg::kind),
        memory: None,
    })
}

pub(crate) fn newton_options(args: &WalkerArgs) -> NewtonOptions {
    NewtonOptions {
        tol: args.tol,
        ..NewtonOptions::default()
    }
}

pub(crate) fn set_threads(n: Option<usize>) -> Result<(), UserError> {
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
pub(crate) enum FieldMap {
    Walker(WalkerMapOptions),
    Compass(CompassMapOptions),
}

/// The configuration of a command that varies configuration fields (continue, sweep, atlas),
/// its label and its step map. `--model simplest-walker` has no fields to vary, so it is
/// refused rather than ignored; `--model compass-gait` varies the fields of its configuration
/// (default: the `compass-gait` preset).
pub(crate) fn field_config(
    args: &WalkerArgs,
) -> Result<(WalkerConfig, String, FieldMap), UserError> {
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
        check_guess(g, &names)?;
    }
    Ok((cfg, label, map))
}

pub(crate) fn base_config(args: &WalkerArgs) -> Result<(WalkerConfig, String), UserError> {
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

/// What determines a subject's step map, as text for the run's fingerprint.
pub(crate) fn subject_text(s: &Subject) -> String {
    match s {
        Subject::Simplest(m) => format!("{m:?}"),
        Subject::Compass(m, _) => format!("{m:?}"),
        Subject::Walker(m, cfg, _) => format!("{m:?}\n{cfg:?}"),
        Subject::Section(m, cfg, _) => format!("{m:?}\n{cfg:?}"),
    }
}
