//! The `biped` command-line tool: the definition of the CLI interface plus glue code over the
//! library crates. It holds no numerics.

mod actuation_cmd;
mod atlas_cmd;
mod basin_cmd;
mod check;
mod checkpoint;
mod continue_cmd;
mod fixed_point_cmd;
mod gait_cmd;
mod grid_cmd;
mod grid_io;
mod heel_strike_cmd;
mod merge_cmd;
mod model_cmd;
mod plot;
mod progress;
mod reproduce_cmd;
mod reproduce_evidence;
mod simulate_cmd;
mod survey_cmd;
mod walker_args;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use biped_model::WalkerParams;
use clap::{Parser, Subcommand};
use contact_phases::WalkerConfig;

/// Passivity-based seven-link bipedal walkers: model, simulation and gait analysis.
#[derive(Parser, Debug)]
#[command(name = "biped", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Describe a walker: coordinates, masses, leg inertia and every parameter.
    #[command(allow_negative_numbers = true)]
    Model(model_cmd::ModelArgs),
    /// Print a preset as TOML (what `--config` reads back).
    #[command(allow_negative_numbers = true)]
    Config(model_cmd::ConfigArgs),
    /// Simulate steps of a walker: phase sequences, gaits, metrics, energy ledger.
    #[command(allow_negative_numbers = true)]
    Simulate(simulate_cmd::SimulateArgs),
    /// Find a period-one gait (fixed point of the step map) and its Floquet multipliers.
    #[command(allow_negative_numbers = true)]
    FixedPoint(fixed_point_cmd::FixedPointArgs),
    /// Fixed points along one configuration field, each value on its own (shardable).
    #[command(allow_negative_numbers = true)]
    Sweep(atlas_cmd::AtlasArgs),
    /// Continue a fixed point along one configuration field (secant predictor, Newton).
    #[command(allow_negative_numbers = true)]
    Continue(continue_cmd::ContinueArgs),
    /// Basin-of-attraction slice around a fixed point (CSV, PNG, SVG; shardable).
    #[command(allow_negative_numbers = true)]
    Basin(basin_cmd::BasinArgs),
    /// Gait atlas over two configuration fields, default K_a x K_b (CSV, PNG, SVG; shardable).
    #[command(allow_negative_numbers = true)]
    Atlas(atlas_cmd::AtlasArgs),
    /// Join shard outputs of basin, atlas or sweep into the unsharded result.
    #[command(allow_negative_numbers = true)]
    Merge(merge_cmd::MergeArgs),
    /// Search a hip-torque schedule giving a stable target gait at given ankle stiffness.
    #[command(allow_negative_numbers = true)]
    SearchActuation(actuation_cmd::ActuationArgs),
    /// Reproduce the paper's section 4 from the embedded presets: figures and REPORT.md.
    #[command(allow_negative_numbers = true)]
    Reproduce(reproduce_cmd::ReproduceArgs),
    /// A gait by its imposed phase sequence: the periodic orbit, its admissibility margin and
    /// binding constraint, the free engine's check, the multipliers.
    #[command(allow_negative_numbers = true)]
    Gait(gait_cmd::GaitArgs),
    /// The paper's five phase sequences over total masses and impact-model variants: the best
    /// admissibility margin of each, its binding constraint, and where positive the gait.
    #[command(allow_negative_numbers = true)]
    Survey(survey_cmd::SurveyArgs),
    /// Heel-strike on a flat trailing foot over every heel-velocity direction: the F H / F I /
    /// no-impact sectors per step length, foot pitch and arriving ankle (CSV, PNG, SVG).
    #[command(allow_negative_numbers = true)]
    HeelStrike(heel_strike_cmd::HeelStrikeArgs),
}

/// `writeln!` into a `String` (which cannot fail).
#[macro_export]
macro_rules! wln {
    ($out:expr, $($arg:tt)*) => {{
        let _ = std::fmt::Write::write_fmt(&mut $out, format_args!($($arg)*));
        $out.push('\n');
    }};
}

/// An error for the user: printed as `error: ...`, exit code 2.
#[derive(Debug)]
pub struct UserError(pub String);

impl std::fmt::Display for UserError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for UserError {}

/// Where the walker's parameters come from: a preset name or a TOML file.
#[derive(Debug, Clone)]
pub enum Source {
    /// A built-in preset.
    Preset(String),
    /// A TOML file.
    Config(PathBuf),
}

impl Source {
    /// The label printed in reports: the preset name, or `custom`.
    pub fn label(&self) -> String {
        match self {
            Source::Preset(p) => p.clone(),
            Source::Config(_) => "custom".into(),
        }
    }
}

/// Load walker parameters from a preset (a walker preset of `biped-model` or a simulation
/// preset of `contact-phases`) or a TOML file (walker parameters alone, or a whole simulation
/// configuration with a `[walker]` table); a bad file names itself, the field and the reason.
pub fn load_params(source: &Source) -> Result<WalkerParams, UserError> {
    match source {
        Source::Preset(name) => match WalkerParams::preset(name) {
            Ok(p) => Ok(p),
            Err(e) => match WalkerConfig::preset(name) {
                Ok(c) => Ok(c.walker),
                Err(_) => Err(UserError(format!(
                    "{e}; simulation presets: {}",
                    contact_phases::PRESETS.join(", ")
                ))),
            },
        },
        Source::Config(path) => {
            let text = read(path)?;
            let full = text
                .parse::<toml::Table>()
                .map(|t| t.contains_key("walker"))
                .unwrap_or(false);
            if full {
                WalkerConfig::from_toml_str(&text)
                    .map(|c| c.walker)
                    .map_err(|e| UserError(format!("{}: {e}", path.display())))
            } else {
                WalkerParams::from_toml_str(&text)
                    .map_err(|e| UserError(format!("{}: {e}", path.display())))
            }
        }
    }
}

/// Load a whole simulation configuration from a preset or a TOML file.
pub fn load_sim_config(source: &Source) -> Result<WalkerConfig, UserError> {
    match source {
        Source::Preset(name) => WalkerConfig::preset(name).map_err(|e| UserError(e.to_string())),
        Source::Config(path) => WalkerConfig::from_toml_str(&read(path)?)
            .map_err(|e| UserError(format!("{}: {e}", path.display()))),
    }
}

/// The largest configuration file read, bytes.
pub const MAX_CONFIG_BYTES: u64 = 1 << 20;

/// Read a configuration file: a regular file (a FIFO or a device would block or never end) of
/// at most [`MAX_CONFIG_BYTES`], read with that bound whatever the metadata said.
fn read(path: &Path) -> Result<String, UserError> {
    use std::io::Read;
    let bad = |why: String| UserError(format!("config file {}: {why}", path.display()));
    let meta = std::fs::metadata(path).map_err(|e| bad(format!("cannot read: {e}")))?;
    if !meta.is_file() {
        return Err(bad(
            "not a regular file (a directory, FIFO or device is not read as a configuration)"
                .into(),
        ));
    }
    let too_big = || {
        bad(format!(
            "larger than {MAX_CONFIG_BYTES} bytes: not read as a configuration"
        ))
    };
    if meta.len() > MAX_CONFIG_BYTES {
        return Err(too_big());
    }
    let file = std::fs::File::open(path).map_err(|e| bad(format!("cannot read: {e}")))?;
    let mut text = String::new();
    file.take(MAX_CONFIG_BYTES + 1)
        .read_to_string(&mut text)
        .map_err(|e| bad(format!("cannot read: {e}")))?;
    if text.len() as u64 > MAX_CONFIG_BYTES {
        return Err(too_big());
    }
    Ok(text)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // A command's outcome can be "nothing found" (exit 1), with its report printed.
    let mut code = ExitCode::SUCCESS;
    let result = match cli.command {
        Command::Model(args) => model_cmd::model(&args),
        Command::Config(args) => model_cmd::config(&args),
        Command::Simulate(args) => simulate_cmd::simulate(&args),
        Command::FixedPoint(args) => fixed_point_cmd::fixed_point(&args).map(|(text, found)| {
            if !found {
                code = ExitCode::from(1);
            }
            text
        }),
        Command::Sweep(args) => atlas_cmd::sweep(&args),
        Command::Continue(args) => continue_cmd::continuation(&args),
        Command::Basin(args) => basin_cmd::basin(&args),
        Command::Atlas(args) => atlas_cmd::atlas(&args),
        Command::Merge(args) => merge_cmd::merge(&args),
        Command::SearchActuation(args) => actuation_cmd::search_actuation(&args),
        Command::Reproduce(args) => reproduce_cmd::reproduce(&args),
        Command::Gait(args) => gait_cmd::gait(&args).map(|(text, found)| {
            if !found {
                code = ExitCode::from(1);
            }
            text
        }),
        Command::Survey(args) => survey_cmd::survey_cmd(&args),
        Command::HeelStrike(args) => heel_strike_cmd::heel_strike(&args),
    };
    match result {
        Ok(text) => {
            // A closed pipe (`biped model | head`) is not an error of ours.
            let _ = std::io::stdout().write_all(text.as_bytes());
            code
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
