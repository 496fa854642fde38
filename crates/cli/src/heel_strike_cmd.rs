//! `biped heel-strike`: the heel-strike on a flat trailing foot over every direction of the
//! arriving heel's velocity (MODEL.md 6b; `contact_phases::heel_strike`), as sectors of F H,
//! F I and no impact per configuration and arriving ankle.

use std::path::PathBuf;

use biped_model::{Walker, Workspace};
use clap::Args;
use contact_phases::heel_strike::{
    sectors_exact, sweep, ConfigSectors, Outcome, Scene, Sector, SweepSpec,
};
use contact_phases::ArrivalAnkle;

use crate::grid_cmd::{command_line, range};
use crate::plot::heel_sectors::sector_picture;
use crate::{check, load_params, wln, Source, UserError};

/// Arguments of `biped heel-strike`.
#[derive(Args, Debug)]
pub struct HeelStrikeArgs {
    /// A built-in walker (seven-link, or the walker of a simulation preset).
    #[arg(long, default_value = "seven-link", conflicts_with = "config")]
    preset: String,
    /// A TOML file of parameters (walker alone or a whole simulation configuration).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Step lengths (trailing ankle to arriving ankle, in l), LO:HI:N.
    #[arg(long, default_value = "0.2:0.9:15")]
    steps: String,
    /// Pitches of the arriving foot from its shank's perpendicular, rad (0: the model's foot).
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        default_value = "-0.1,0,0.2,0.4"
    )]
    pitch: Vec<f64>,
    /// Direction step of the bisection sweep, degrees (0 < dphi <= 90).
    #[arg(long, default_value_t = 0.25, value_parser = check::positive)]
    dphi: f64,
    /// Direction step of the samples written to heel_strike.csv, degrees (0 < dphi <= 90).
    #[arg(long, default_value_t = 1.0, value_parser = check::positive)]
    sample_dphi: f64,
    /// Output directory (heel_strike.csv, sectors.csv, heel_sectors.png/svg).
    #[arg(long, default_value = "out/heel-strike")]
    out: PathBuf,
}

const MODES: [ArrivalAnkle; 2] = [ArrivalAnkle::Rigid, ArrivalAnkle::Spring];

pub(crate) fn mode_name(a: ArrivalAnkle) -> &'static str {
    match a {
        ArrivalAnkle::Rigid => "rigid",
        ArrivalAnkle::Spring => "spring",
        ArrivalAnkle::RigidUnlessTrailingFlat => "rigid-unless-trailing-flat",
    }
}

fn csv_err(p: &std::path::Path) -> impl Fn(csv::Error) -> UserError + '_ {
    move |e| UserError(format!("{}: {e}", p.display()))
}

fn show(s: &Sector) -> String {
    format!("[{:.3}, {:.3}) {}", s.from, s.to, s.outcome)
}

/// `biped heel-strike`.
pub fn heel_strike(args: &HeelStrikeArgs) -> Result<String, UserError> {
    let src = match &args.config {
        Some(p) => Source::Config(p.clone()),
        None => Source::Preset(args.preset.clone()),
    };
    let walker = Walker::new(load_params(&src)?).map_err(|e| UserError(e.to_string()))?;
    let (lo, hi, n) = range(&args.steps, "--steps")?;
    let steps: Vec<f64> = (0..n)
        .map(|k| {
            if n > 1 {
                lo + (hi - lo) * k as f64 / (n - 1) as f64
            } else {
                lo
            }
        })
        .collect();
    if args.pitch.is_empty() || args.pitch.iter().any(|p| !p.is_finite()) {
        return Err(UserError("--pitch: finite values, comma separated".into()));
    }
    for (flag, v) in [("--dphi", args.dphi), ("--sample-dphi", args.sample_dphi)] {
        if v > 90.0 {
            return Err(UserError(format!("{flag} {v}: at most 90 degrees")));
        }
    }
    check::out_dir("--out", &args.out)?;
    let spec = SweepSpec {
        steps,
        pitches: args.pitch.clone(),
        ankles: MODES.to_vec(),
        dphi_deg: args.dphi,
        ..SweepSpec::standard()
    };
    let t0 = std::time::Instant::now();
    let res = sweep(&walker, &spec).map_err(|e| UserError(e.to_string()))?;
    let elapsed = t0.elapsed().as_secs_f64();

    // The closed-form sectors, as a check of the bisection (a sliver narrower than --dphi
    // between two samples of one outcome is seen only there).
    let mut ws = Workspace::new();
    let mut exact: Vec<Vec<Sector>> = Vec::with_capacity(res.len());
    for r in &res {
        let scene = Scene::new(
            &walker,
            r.pose.config,
            r.ankle,
            spec.speed,
            spec.tol_impulse,
        )
        .map_err(|e| UserError(e.to_string()))?;
        exact.push(
            sectors_exact(&scene, &mut ws)
                .map_err(|e| UserError(e.to_string()))?
                .0,
        );
    }
    let agree = |a: &[Sector], b: &[Sector]| {
        a.len() == b.len()
            && a.iter().zip(b).all(|(x, y)| {
                x.outcome == y.outcome
                    && (x.from - y.from).abs() <= 1e-4
                    && (x.to - y.to).abs() <= 1e-4
            })
    };

    // sectors.csv
    let path = args.out.join("sectors.csv");
    let mut w = csv::Writer::from_path(&path).map_err(csv_err(&path))?;
    w.write_record([
        "step_l",
        "pitch_rad",
        "theta1_rad",
        "hip_height_m",
        "heel2_x_m",
        "toe2_height_m",
        "arrival_ankle",
        "from_deg",
        "to_deg",
        "outcome",
        "descending",
    ])
    .map_err(csv_err(&path))?;
    for r in &res {
        let p = &r.pose;
        for s in &r.sectors {
            w.write_record([
                format!("{}", p.config.step),
                format!("{}", p.config.pitch),
                format!("{}", p.theta1),
                format!("{}", p.hip_height),
                format!("{}", p.heel2_x),
                format!("{}", p.toe2_height),
                mode_name(r.ankle).into(),
                format!("{}", s.from),
                format!("{}", s.to),
                s.outcome.name().into(),
                s.descending.to_string(),
            ])
            .map_err(csv_err(&path))?;
        }
    }
    w.flush()
        .map_err(|e| UserError(format!("{}: {e}", path.display())))?;

    // heel_strike.csv: samples with the impulses.
    let path = args.out.join("heel_strike.csv");
    let mut w = csv::Writer::from_path(&path).map_err(csv_err(&path))?;
    w.write_record([
        "step_l",
        "pitch_rad",
        "arrival_ankle",
        "phi_deg",
        "descending",
        "outcome",
        "heel1_normal",
        "toe1_normal",
        "heel2_normal",
        "held_heel1_normal",
        "held_toe1_normal",
        "held_heel2_normal",
    ])
    .map_err(csv_err(&path))?;
    let samples = (360.0 / args.sample_dphi).ceil() as usize;
    for r in &res {
        let scene = Scene::new(
            &walker,
            r.pose.config,
            r.ankle,
            spec.speed,
            spec.tol_impulse,
        )
        .map_err(|e| UserError(e.to_string()))?;
        for k in 0..samples {
            let phi = k as f64 * args.sample_dphi;
            if phi >= 360.0 {
                break;
            }
            let s = scene
                .strike(phi, &mut ws)
                .map_err(|e| UserError(e.to_string()))?;
            w.write_record([
                format!("{}", r.pose.config.step),
                format!("{}", r.pose.config.pitch),
                mode_name(r.ankle).into(),
                format!("{phi}"),
                (phi.to_radians().sin() < 0.0).to_string(),
                s.outcome.name().into(),
                format!("{}", s.normals.heel1),
                format!("{}", s.normals.toe1),
                format!("{}", s.normals.heel2),
                format!("{}", s.held_normals.heel1),
                format!("{}", s.held_normals.toe1),
                format!("{}", s.held_normals.heel2),
            ])
            .map_err(csv_err(&path))?;
        }
    }
    w.flush()
        .map_err(|e| UserError(format!("{}: {e}", path.display())))?;

    sector_picture(&res, &args.out.join("heel_sectors"))?;

    let mut out = String::new();
    wln!(out, "command: {}", command_line());
    let p = walker.params();
    wln!(
        out,
        "walker: {} (M = {} kg, l = {} m, foot heel {} / toe {} from the ankle, knee lock {} rad)",
        src.label(),
        p.total_mass,
        p.leg_length,
        p.foot.heel,
        p.foot.toe,
        p.knee.rest_angle
    );
    wln!(out, "pre-impact: phase D (trailing foot flat at the origin, swing knee latched, body bisecting), swing heel on the ground; step = x_ankle2 - x_ankle1; pitch = theta2f - theta2s (0: foot perpendicular to the shank); qdot the D velocity with heel velocity (cos phi, sin phi) m/s; phi from +x, counterclockwise; descending: sin phi < 0");
    wln!(
        out,
        "sweep: {} steps x {} pitches x 2 arriving ankles, phi every {} degrees, boundaries by bisection to {:e} degrees, in {:.2} s",
        spec.steps.len(),
        spec.pitches.len(),
        spec.dphi_deg,
        spec.tol_deg,
        elapsed
    );
    let agreeing = res
        .iter()
        .zip(&exact)
        .filter(|(r, e)| agree(&r.sectors, e))
        .count();
    wln!(
        out,
        "closed-form check (sectors_exact): {agreeing} of {} configurations agree with the bisection to 1e-4 degrees",
        res.len()
    );
    wln!(out, "");
    for mode in MODES {
        wln!(out, "arriving ankle {}:", mode_name(mode));
        wln!(
            out,
            "| step (l) | pitch (rad) | theta1 (rad) | hip (m) | toe2 (m) | descending F H (deg) | descending sectors | rising sectors |"
        );
        wln!(out, "|---|---|---|---|---|---|---|---|");
        for r in res.iter().filter(|r| r.ankle == mode) {
            let p = &r.pose;
            let (down, up): (Vec<&Sector>, Vec<&Sector>) =
                r.sectors.iter().partition(|s| s.descending);
            let list = |v: &[&Sector]| v.iter().map(|s| show(s)).collect::<Vec<_>>().join(" ");
            wln!(
                out,
                "| {:.3} | {:+.3} | {:+.4} | {:.4} | {:+.4} | {:.4} | {} | {} |",
                p.config.step,
                p.config.pitch,
                p.theta1,
                p.hip_height,
                p.toe2_height,
                r.descending_width(Outcome::FH),
                list(&down),
                list(&up)
            );
        }
        wln!(out, "");
    }
    wln!(out, "{}", summary(&res));
    wln!(
        out,
        "written: {} (sectors.csv, heel_strike.csv, heel_sectors.png, heel_sectors.svg)",
        args.out.display()
    );
    Ok(out)
}

/// The configurations of a sweep by arriving ankle (rigid, then spring) and pitch
/// (ascending), each group's rows in step order.
pub(crate) fn by_ankle_and_pitch(
    res: &[ConfigSectors],
) -> Vec<(ArrivalAnkle, f64, Vec<&ConfigSectors>)> {
    let mut pitches: Vec<f64> = res.iter().map(|r| r.pose.config.pitch).collect();
    pitches.sort_by(f64::total_cmp);
    pitches.dedup();
    let mut out = Vec::new();
    for mode in MODES {
        for &pitch in &pitches {
            let rows = res
                .iter()
                .filter(|r| r.ankle == mode && r.pose.config.pitch == pitch)
                .collect();
            out.push((mode, pitch, rows));
        }
    }
    out
}

/// One line per arriving ankle and pitch: the descending F H width over the steps.
fn summary(res: &[ConfigSectors]) -> String {
    let mut out = String::new();
    wln!(out, "summary (descending directions only, over the steps):");
    for (mode, pitch, rows) in by_ankle_and_pitch(res) {
        let widths: Vec<f64> = rows
            .iter()
            .map(|r| r.descending_width(Outcome::FH))
            .collect();
        let with: Vec<String> = rows
            .iter()
            .zip(&widths)
            .filter(|(_, w)| **w > 0.0)
            .map(|(r, _)| format!("{:.3}", r.pose.config.step))
            .collect();
        let max = widths.iter().fold(0.0f64, |m, w| m.max(*w));
        let other: usize = rows
            .iter()
            .flat_map(|r| r.sectors.iter())
            .filter(|s| !matches!(s.outcome, Outcome::FH | Outcome::FI | Outcome::Graze))
            .count();
        wln!(
            out,
            "- {} ankle, pitch {:+.3}: descending F H at {} of {} steps{} (widest {:.4} deg); sectors other than F H / F I / graze: {}",
            mode_name(mode),
            pitch,
            with.len(),
            rows.len(),
            if with.is_empty() {
                String::new()
            } else {
                format!(" ({})", with.join(", "))
            },
            max,
            other
        );
    }
    out
}
