//! `biped simulate`.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use biped_model::{Leg, Point, RowId};
use clap::Args;
use contact_phases::{Sample, Simulator, StepRecord, WalkerConfig};
use serde_json::{json, Value};

use crate::walker_args::TrailingArg;
use crate::{load_sim_config, wln, Source, UserError};

/// Arguments of `biped simulate`.
#[derive(Args, Debug)]
pub struct SimulateArgs {
    /// A simulation preset: gait1 .. gait5, compass-gait.
    #[arg(long, default_value = "compass-gait", conflicts_with = "config")]
    preset: String,
    /// A simulation configuration in TOML (see `biped config --preset gait1`).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Number of steps (each printed as it is computed).
    #[arg(long, default_value_t = 10, value_parser = crate::check::count)]
    steps: usize,
    /// Starting section state, comma separated (default: the configuration's `[start]`).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true, value_parser = crate::check::state_value)]
    z: Option<Vec<f64>>,
    /// Trailing-foot contact at the start (default: the configuration's).
    #[arg(long, value_enum)]
    trailing: Option<TrailingArg>,
    /// Print one JSON object instead of a table (at the end; at most 100000 steps).
    #[arg(long, conflicts_with = "jsonl")]
    json: bool,
    /// Print one JSON object per step, each as soon as it is computed (JSON lines).
    #[arg(long)]
    jsonl: bool,
    /// Write trajectory.csv and events.csv into this directory (written as the walk goes).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Sampling interval of trajectory.csv, s [default: 0.005] (with --out only).
    #[arg(long, requires = "out", value_parser = crate::check::positive)]
    dt: Option<f64>,
}

/// Most steps of `--json` (kept in memory for the one object).
const MAX_JSON_STEPS: usize = 100_000;
/// Most trajectory rows `--out` may write: every step may last up to `sim.max_step_time`.
const MAX_ROWS: f64 = 1e7;

fn user(e: impl std::fmt::Display) -> UserError {
    UserError(e.to_string())
}

/// One step as the JSON of `biped simulate --json`.
pub fn step_json(s: &StepRecord) -> Value {
    json!({
        "index": s.index,
        "sequence": s.sequence,
        "gait": s.gait.name,
        "gait_sequence": s.gait.sequence,
        "gait_exact": s.gait.exact,
        "step_length": s.step_length,
        "step_time": s.step_time,
        "velocity": s.velocity,
        "specific_resistance": s.specific_resistance,
        "e_hip": s.e_hip,
        "e_ankle": s.e_ankle,
        "ledger_residual": s.ledger.residual,
        "ledger": s.ledger,
        "max_friction_ratio": s.max_friction_ratio,
        "max_scuff_depth": s.max_scuff_depth,
        "complementarity_violation": s.complementarity_violation,
        "chatter": s.chatter,
        "section": s.section,
        "failure": s.failure.as_ref().map(|f| json!({"kind": f.kind.name(), "t": f.t, "detail": f.detail})),
    })
}

/// `biped simulate`: the table rows (or JSON lines) go to stdout as each step is computed,
/// and the CSV files of `--out` are written as the walk goes; the returned text is the end.
pub fn simulate(args: &SimulateArgs) -> Result<String, UserError> {
    let src = match &args.config {
        Some(p) => Source::Config(p.clone()),
        None => Source::Preset(args.preset.clone()),
    };
    let mut cfg: WalkerConfig = load_sim_config(&src)?;
    if args.json && args.steps > MAX_JSON_STEPS {
        return Err(UserError(format!(
            "--steps {} with --json: at most {MAX_JSON_STEPS} (one object in memory); use --jsonl",
            args.steps
        )));
    }
    if args.out.is_some() {
        let dt = args.dt.unwrap_or(0.005);
        let rows = args.steps as f64 * cfg.sim.max_step_time / dt;
        if rows > MAX_ROWS {
            return Err(UserError(format!(
                "--dt {dt:?} with --steps {}: up to {rows:.3e} rows of trajectory.csv (each step \
                 may last sim.max_step_time = {} s), over the limit of {MAX_ROWS:e}; take a \
                 larger --dt or fewer --steps",
                args.steps, cfg.sim.max_step_time
            )));
        }
        if dt < 1e-6 {
            return Err(UserError(format!(
                "--dt {dt:?}: must be at least 1e-6 s (sim.sample_dt)"
            )));
        }
        cfg.sim.sample_dt = dt;
    }
    let sim = Simulator::new(cfg.clone()).map_err(|e| match &src {
        Source::Config(p) => UserError(format!("{}: {e}", p.display())),
        Source::Preset(p) => UserError(format!("preset {p}: {e}")),
    })?;
    let trailing = match args.trailing {
        Some(t) => t.kind(),
        None => cfg.start.trailing,
    };
    let start = match &args.z {
        Some(z) => sim
            .state_from_section(trailing, z)
            .map_err(|e| UserError(format!("--z {}: {e}", join(z))))?,
        None => sim
            .state_from_section(trailing, &cfg.start.z)
            .map_err(|e| UserError(format!("start.z of {}: {e}", src_name(&src))))?,
    };
    let mut files = match &args.out {
        Some(dir) => Some(Outputs::create(dir, &sim)?),
        None => None,
    };
    let stdout = std::io::stdout();
    let mut w = stdout.lock();
    // A closed pipe (`biped simulate | head`) ends the walk; it is not an error of ours.
    let mut open = true;
    let mut emit = |line: &str| {
        if open && writeln!(w, "{line}").and_then(|_| w.flush()).is_err() {
            open = false;
        }
        open
    };
    if !args.json && !args.jsonl {
        emit(&format!(
            "walker: {} ({} steps asked)",
            src.label(),
            args.steps
        ));
        emit(&format!(
            "{:>4} {:>6} {:>9} {:>9} {:>8} {:>8} {:>10}  sequence / failure",
            "step", "gait", "length", "time", "v(l/s)", "SR", "ledger"
        ));
    }
    let mut json_steps = Vec::new();
    let mut samples = Vec::new();
    let mut walk = sim.walk(&start).map_err(user)?;
    let mut taken = 0;
    for _ in 0..args.steps {
        samples.clear();
        let Some(rec) = walk.next_step(&mut samples) else {
            break;
        };
        taken += 1;
        if let Some(f) = files.as_mut() {
            f.write_step(&rec, &samples)?;
        }
        let more = if args.json {
            json_steps.push(step_json(&rec));
            true
        } else if args.jsonl {
            emit(&step_json(&rec).to_string())
        } else {
            emit(&table_row(&rec))
        };
        if !more {
            break;
        }
    }
    if let Some(f) = files {
        f.finish()?;
    }
    let mut out = String::new();
    if args.json {
        let v = json!({
            "preset": src.label(),
            "steps": json_steps,
        });
        return Ok(format!("{v}\n"));
    }
    if args.jsonl {
        return Ok(out);
    }
    wln!(out, "{taken} of {} steps taken", args.steps);
    wln!(out, "gait: paper gait 1..5 of the label sequence (~: pattern found, with unlabelled phases over the chatter threshold); ledger: residual / (M g l)");
    if let Some(dir) = &args.out {
        wln!(
            out,
            "wrote {}/trajectory.csv and {}/events.csv",
            dir.display(),
            dir.display()
        );
    }
    Ok(out)
}

fn join(v: &[f64]) -> String {
    v.iter()
        .map(|x| x.to_string())
        .collect::<Vec<_>>()
        .join(",")
}

fn src_name(src: &Source) -> String {
    match src {
        Source::Config(p) => p.display().to_string(),
        Source::Preset(p) => format!("preset {p}"),
    }
}

/// One step as a row of the table.
fn table_row(s: &StepRecord) -> String {
    let f = |v: Option<f64>, w: usize, p: usize| match v {
        Some(x) => format!("{x:>w$.p$}"),
        None => format!("{:>w$}", "-"),
    };
    let tail = match &s.failure {
        Some(fl) => format!(
            "{}  FAILED {} at {:.4} s: {}",
            s.sequence,
            fl.kind.name(),
            fl.t,
            fl.detail
        ),
        None => s.sequence.clone(),
    };
    format!(
        "{:>4} {:>6} {} {:>9.5} {} {} {:>10.2e}  {}",
        s.index,
        if s.gait.gait.is_some() && !s.gait.exact {
            format!("{}~", s.gait.name)
        } else {
            s.gait.name.clone()
        },
        f(s.step_length, 9, 5),
        s.step_time,
        f(s.velocity, 8, 4),
        f(s.specific_resistance, 8, 4),
        s.ledger.residual / s.energy_scale,
        tail
    )
}

/// Force rows written to trajectory.csv (0 while a row is not active).
const FORCE_ROWS: [RowId; 12] = [
    RowId::Normal(Point::Heel(Leg::One)),
    RowId::Tangential(Point::Heel(Leg::One)),
    RowId::Normal(Point::Toe(Leg::One)),
    RowId::Tangential(Point::Toe(Leg::One)),
    RowId::Normal(Point::Heel(Leg::Two)),
    RowId::Tangential(Point::Heel(Leg::Two)),
    RowId::Normal(Point::Toe(Leg::Two)),
    RowId::Tangential(Point::Toe(Leg::Two)),
    RowId::Normal(Point::Foot(Leg::One)),
    RowId::Tangential(Point::Foot(Leg::One)),
    RowId::Normal(Point::Foot(Leg::Two)),
    RowId::Tangential(Point::Foot(Leg::Two)),
];

fn csv_err(path: &Path) -> impl Fn(csv::Error) -> UserError + '_ {
    move |e| UserError(format!("{}: {e}", path.display()))
}

/// trajectory.csv and events.csv of `--out`, written step by step.
struct Outputs {
    traj: csv::Writer<std::fs::File>,
    traj_path: PathBuf,
    events: csv::Writer<std::fs::File>,
    events_path: PathBuf,
}

impl Outputs {
    fn create(dir: &Path, sim: &Simulator) -> Result<Self, UserError> {
        crate::check::out_dir("--out", dir)?;
        let names = sim.walker().coords().names();
        let traj_path = dir.join("trajectory.csv");
        let mut traj = csv::Writer::from_path(&traj_path).map_err(csv_err(&traj_path))?;
        let mut header: Vec<String> = vec!["t".into(), "step".into(), "label".into()];
        header.extend(names.iter().map(|n| n.to_string()));
        header.extend(names.iter().map(|n| format!("d{n}")));
        header.extend(FORCE_ROWS.iter().map(|n| n.to_string()));
        traj.write_record(&header).map_err(csv_err(&traj_path))?;
        let events_path = dir.join("events.csv");
        let mut events = csv::Writer::from_path(&events_path).map_err(csv_err(&events_path))?;
        events
            .write_record([
                "step",
                "t",
                "kind",
                "label",
                "released",
                "energy_change",
                "impulses",
            ])
            .map_err(csv_err(&events_path))?;
        Ok(Outputs {
            traj,
            traj_path,
            events,
            events_path,
        })
    }

    fn write_step(&mut self, s: &StepRecord, samples: &[Sample]) -> Result<(), UserError> {
        for sample in samples {
            self.traj
                .write_record(sample_row(sample))
                .map_err(csv_err(&self.traj_path))?;
        }
        let path = &self.events_path;
        for e in &s.events {
            let released: Vec<String> = e.released.iter().map(|u| u.to_string()).collect();
            let mut imp = String::new();
            for (n, v) in &e.impulses {
                let _ = write!(imp, "{}{n}={v:e}", if imp.is_empty() { "" } else { ";" });
            }
            self.events
                .write_record([
                    s.index.to_string(),
                    format!("{}", s.t_start + e.t),
                    e.kind.to_string(),
                    e.label.map(|l| l.to_string()).unwrap_or_default(),
                    released.join(";"),
                    format!("{:e}", e.energy_change),
                    imp,
                ])
                .map_err(csv_err(path))?;
        }
        if let Some(f) = &s.failure {
            self.events
                .write_record([
                    s.index.to_string(),
                    format!("{}", s.t_start + f.t),
                    format!("failure {}", f.kind.name()),
                    String::new(),
                    String::new(),
                    String::new(),
                    f.detail.clone(),
                ])
                .map_err(csv_err(path))?;
        }
        Ok(())
    }

    fn finish(mut self) -> Result<(), UserError> {
        self.traj
            .flush()
            .map_err(|e| UserError(format!("{}: {e}", self.traj_path.display())))?;
        self.events
            .flush()
            .map_err(|e| UserError(format!("{}: {e}", self.events_path.display())))
    }
}

fn sample_row(s: &Sample) -> Vec<String> {
    let mut row = vec![format!("{}", s.t), s.step.to_string(), s.label.to_string()];
    row.extend(s.q.iter().map(|v| format!("{v}")));
    row.extend(s.qd.iter().map(|v| format!("{v}")));
    for name in FORCE_ROWS {
        let v = s
            .forces
            .iter()
            .find(|(n, _)| *n == name)
            .map_or(0.0, |(_, v)| *v);
        row.push(format!("{v}"));
    }
    row
}
