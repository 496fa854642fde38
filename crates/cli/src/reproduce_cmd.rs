//! `biped reproduce`: the paper's section 4 from the embedded presets, in one run, with a
//! report that sets each of the paper's numbers and claims beside ours.

use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use biped_model::{Leg, Point, Walker};
use clap::Args;
use contact_phases::PaperLabel;
use contact_phases::{Sample, Simulator, WalkerConfig};
use gait_search::atlas::{compute_atlas, Atlas, AtlasSpec, Axis};
use gait_search::basin::{compute_basin, Basin, BasinSpec};
use gait_search::continuation::{continue_branch, Branch, ContinuationSpec};
use gait_search::grid::linspace;
use gait_search::params::Tie;
use gait_search::summary::{summarize, GaitSummary, SummaryError};
use gait_search::{NewtonOptions, WalkerMap, WalkerMapOptions};
use plotters::style::RGBColor;

use crate::plot::{atlas_picture, basin_picture, Kind, Plot, PALETTE};
use crate::UserError;

/// Arguments of `biped reproduce`.
#[derive(Args, Debug)]
pub struct ReproduceArgs {
    /// Output directory (figures, CSV, REPORT.md).
    #[arg(long, default_value = "out/reproduce")]
    out: PathBuf,
    /// Grid points per axis of the K_a x K_b atlas (1 ..= 1000).
    #[arg(long, default_value_t = 6, value_parser = crate::check::axis_points)]
    atlas_n: usize,
    /// Grid points per axis of each basin (1 ..= 1000).
    #[arg(long, default_value_t = 13, value_parser = crate::check::axis_points)]
    basin_n: usize,
    /// Steps iterated per basin point (1 ..= 10000).
    #[arg(long, default_value_t = 8, value_parser = basin_steps)]
    basin_steps: usize,
    /// Quick run: no atlas, 7 x 7 basins (for a first look); not with --atlas-n or --basin-n.
    #[arg(long, conflicts_with_all = ["atlas_n", "basin_n"])]
    quick: bool,
}

fn basin_steps(s: &str) -> Result<usize, String> {
    let n = crate::check::count(s)?;
    if n > 10_000 {
        Err("must be at most 10000".into())
    } else {
        Ok(n)
    }
}

/// The paper's numbers (section 4; MODEL.md 5).
const PAPER_K: [(f64, f64); 5] = contact_phases::PAPER_STIFFNESS;
/// The research log of the gait searches, shown in REPORT.md's prose.
const SEARCH_LOG: &str = include_str!("../../../docs/gait-searches.md");
const PAPER_V: [Option<f64>; 5] = [None, None, Some(0.3776), Some(0.9029), Some(0.8856)];
const PAPER_SR: [Option<f64>; 5] = [None, None, Some(0.0498), Some(0.0432), Some(0.1200)];

struct GaitRun {
    n: usize,
    config: WalkerConfig,
    summary: Result<GaitSummary, SummaryError>,
    basin: Option<Basin>,
}

fn log(msg: &str) {
    if std::io::stderr().is_terminal() {
        eprintln!("{msg}");
    }
}

fn io(p: &Path) -> impl Fn(std::io::Error) -> UserError + '_ {
    move |e| UserError(format!("{}: {e}", p.display()))
}

/// Simulate `steps` steps from the gait's fixed point (or the preset's start), sampled.
fn trajectory(cfg: &WalkerConfig, z: Option<&[f64]>, steps: usize, dt: f64) -> Vec<Sample> {
    let mut c = cfg.clone();
    c.sim.sample_dt = dt;
    let Ok(sim) = Simulator::new(c) else {
        return vec![];
    };
    let z = z.map(|v| v.to_vec()).unwrap_or_else(|| cfg.start.z.clone());
    let Ok(start) = sim.state_from_section(cfg.start.trailing, &z) else {
        return vec![];
    };
    sim.simulate(&start, steps)
        .map(|s| s.samples)
        .unwrap_or_default()
}

/// The walker's sticks at one sample: pairs of points.
fn sticks(w: &Walker, q: &[f64]) -> Vec<(f64, f64)> {
    let p = |pt: Point| {
        w.position(pt, q)
            .map(|v| (v[0], v[1]))
            .unwrap_or((0.0, 0.0))
    };
    let mut s = vec![
        p(Point::Hip),
        p(Point::Ankle(Leg::One)),
        p(Point::Hip),
        p(Point::Knee(Leg::Two)),
    ];
    s.extend([p(Point::Knee(Leg::Two)), p(Point::Ankle(Leg::Two))]);
    for leg in [Leg::One, Leg::Two] {
        if w.has_point(Point::Heel(leg)) {
            s.extend([p(Point::Heel(leg)), p(Point::Toe(leg))]);
        }
    }
    if w.has_point(Point::Body) {
        s.extend([p(Point::Hip), p(Point::Body)]);
    }
    s
}

/// Leg trajectories as stick figures (Figs. 17, 19, 22, 25).
fn stick_figure(w: &Walker, samples: &[Sample], stem: &Path, title: &str) -> Result<(), UserError> {
    let step0: Vec<&Sample> = samples.iter().filter(|s| s.step <= 1).collect();
    let every = (step0.len() / 16).max(1);
    let mut plot = Plot::new(title, "x (l)", "y (l)");
    for (k, s) in step0.iter().step_by(every).enumerate() {
        plot = plot.with("", sticks(w, &s.q), Kind::Segments, PALETTE[k % 2]);
    }
    plot = plot.with(
        "ground",
        vec![(-0.5, 0.0), (2.0, 0.0)],
        Kind::Line,
        RGBColor(120, 120, 120),
    );
    plot.size = Some((1100, 520));
    plot.save(stem)
}

/// An animated SVG of the walker (SMIL `animate` on every stick's end points, looping).
fn animation(w: &Walker, samples: &[Sample], path: &Path, title: &str) -> Result<(), UserError> {
    if samples.is_empty() {
        return Ok(());
    }
    let frames: Vec<Vec<(f64, f64)>> = samples.iter().map(|s| sticks(w, &s.q)).collect();
    let (mut x0, mut x1) = (f64::INFINITY, f64::NEG_INFINITY);
    for f in &frames {
        for p in f {
            x0 = x0.min(p.0);
            x1 = x1.max(p.0);
        }
    }
    let scale = 300.0;
    let width = ((x1 - x0) + 0.4) * scale;
    let height = 1.9 * scale;
    let tx = |x: f64| (x - x0 + 0.2) * scale;
    let ty = |y: f64| height - (y + 0.15) * scale;
    let dur = samples.last().map_or(1.0, |s| s.t - samples[0].t).max(0.1);
    let mut svg = String::new();
    let _ = writeln!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{height:.0}" viewBox="0 0 {width:.0} {height:.0}">"#
    );
    let _ = writeln!(
        svg,
        r#"<rect width="100%" height="100%" fill="white"/><text x="10" y="24" font-family="sans-serif" font-size="18">{title} (real time, looping)</text>"#
    );
    let _ = writeln!(
        svg,
        r#"<line x1="0" y1="{:.1}" x2="{width:.0}" y2="{:.1}" stroke="gray" stroke-width="2"/>"#,
        ty(0.0),
        ty(0.0)
    );
    let nseg = frames[0].len() / 2;
    for k in 0..nseg {
        let color = if k == 0 {
            "#0072b2"
        } else if k < 3 {
            "#d55e00"
        } else {
            "#333333"
        };
        let vals = |idx: usize, f: &dyn Fn(f64) -> f64, xy: usize| -> String {
            frames
                .iter()
                .map(|fr| {
                    let p = fr.get(2 * k + idx).copied().unwrap_or((0.0, 0.0));
                    format!("{:.1}", f(if xy == 0 { p.0 } else { p.1 }))
                })
                .collect::<Vec<_>>()
                .join(";")
        };
        let f0 = frames[0][2 * k];
        let f1 = frames[0][2 * k + 1];
        let _ = writeln!(
            svg,
            r#"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="{color}" stroke-width="5" stroke-linecap="round">"#,
            tx(f0.0),
            ty(f0.1),
            tx(f1.0),
            ty(f1.1)
        );
        for (attr, idx, xy) in [("x1", 0, 0), ("y1", 0, 1), ("x2", 1, 0), ("y2", 1, 1)] {
            let fun: &dyn Fn(f64) -> f64 = if xy == 0 { &tx } else { &ty };
            let _ = writeln!(
                svg,
                r#"  <animate attributeName="{attr}" dur="{dur:.3}s" repeatCount="indefinite" calcMode="linear" values="{}"/>"#,
                vals(idx, fun, xy)
            );
        }
        let _ = writeln!(svg, "</line>");
    }
    svg.push_str("</svg>\n");
    std::fs::write(path, svg).map_err(io(path))
}

fn fmt_opt(v: Option<f64>, p: usize) -> String {
    v.map_or("-".into(), |x| format!("{x:.p$}"))
}

/// `biped reproduce`.
pub fn reproduce(args: &ReproduceArgs) -> Result<String, UserError> {
    let t0 = Instant::now();
    let out = &args.out;
    crate::check::out_dir("--out", out)?;
    let mut runs: Vec<GaitRun> = Vec::new();
    // 1. The five gaits: fixed points, trajectories, stick figures, hip tracks, animations.
    for n in 1..=5 {
        log(&format!(
            "[{:>5.1}s] gait {n}: fixed point and trajectory",
            t0.elapsed().as_secs_f64()
        ));
        let config =
            WalkerConfig::preset(&format!("gait{n}")).map_err(|e| UserError(e.to_string()))?;
        let summary = summarize(&config);
        let z = summary.as_ref().ok().map(|s| s.z.clone());
        let samples = trajectory(&config, z.as_deref(), 3, 0.01);
        let walker = Walker::new(config.walker.clone()).map_err(|e| UserError(e.to_string()))?;
        stick_figure(
            &walker,
            &samples,
            &out.join(format!("legs_gait{n}")),
            &format!("Gait {n}: leg trajectories (two steps)"),
        )?;
        let hip: Vec<(f64, f64)> = samples.iter().map(|s| (s.q[0], s.q[1])).collect();
        Plot::new(&format!("Gait {n}: hip trajectory"), "x_h (l)", "y_h (l)")
            .with("hip", hip, Kind::Line, PALETTE[0])
            .save(&out.join(format!("hip_gait{n}")))?;
        animation(
            &walker,
            &samples,
            &out.join(format!("anim_gait{n}.svg")),
            &format!("Gait {n}"),
        )?;
        runs.push(GaitRun {
            n,
            config,
            summary,
            basin: None,
        });
    }
    // 2. Basins of the gaits that have a stable fixed point.
    let bn = if args.quick { 7 } else { args.basin_n };
    for r in runs.iter_mut() {
        let Ok(s) = &r.summary else { continue };
        if !s.stable {
            continue;
        }
        log(&format!(
            "[{:>5.1}s] gait {}: basin {bn} x {bn}",
            t0.elapsed().as_secs_f64(),
            r.n
        ));
        let opts = WalkerMapOptions {
            rtol: Some(1e-9),
            atol: Some(1e-9),
            ..Default::default()
        };
        let Ok(map) = WalkerMap::with_options(r.config.clone(), opts) else {
            continue;
        };
        let d = s.z.len();
        let axes = if d >= 4 && d % 2 == 0 {
            [0, d / 2]
        } else {
            [0, 1]
        };
        let spec = BasinSpec {
            axes,
            // The gaits' basins are narrow in theta1 (MODEL.md 8b: 0.01 rad off, the next
            // heel-strike comes before the knee locks).
            lo: [s.z[axes[0]] - 0.006, s.z[axes[1]] - 0.06],
            hi: [s.z[axes[0]] + 0.006, s.z[axes[1]] + 0.06],
            n: [bn, bn],
            max_steps: args.basin_steps,
            tol: 1e-3,
        };
        if let Ok(b) = compute_basin(&map, &s.z, &spec, None, &|_| {}) {
            b.write(&out.join(format!("basin_gait{}", r.n)))
                .map_err(|e| UserError(e.to_string()))?;
            basin_picture(
                &b,
                &out.join(format!("basin_gait{}", r.n)),
                &format!("preset gait{} (gait {})", r.n, s.gait_name),
            )?;
            r.basin = Some(b);
        }
    }
    // 3. Gait selection: continuation in K_a with K_b = 1.8 K_a, from the gait-1 preset.
    log(&format!(
        "[{:>5.1}s] stiffness study: continuation in K_a (K_b = 1.8 K_a)",
        t0.elapsed().as_secs_f64()
    ));
    let branches = stiffness_study(&runs);
    let mut branch_points: Vec<(f64, String, f64, Option<f64>, f64)> = Vec::new();
    for b in &branches {
        for p in &b.points {
            branch_points.push((
                p.p,
                p.gait.clone(),
                p.velocity,
                p.specific_resistance,
                p.max_multiplier,
            ));
        }
    }
    branch_points.sort_by(|a, b| a.0.total_cmp(&b.0));
    let sr: Vec<(f64, f64)> = branch_points
        .iter()
        .filter_map(|p| p.3.map(|s| (p.0, s)))
        .collect();
    let vel: Vec<(f64, f64)> = branch_points.iter().map(|p| (p.0, p.2)).collect();
    if !branch_points.is_empty() {
        Plot::new(
            "Specific resistance vs ankle stiffness (K_b = 1.8 K_a)",
            "K_a (N m/rad)",
            "specific resistance",
        )
        .with("branch", sr, Kind::Points(4), PALETTE[1])
        .save(&out.join("fig14_specific_resistance_vs_stiffness"))?;
        Plot::new(
            "Velocity vs ankle stiffness (K_b = 1.8 K_a)",
            "K_a (N m/rad)",
            "velocity (l/s)",
        )
        .with("branch", vel, Kind::Points(4), PALETTE[0])
        .save(&out.join("fig15_velocity_vs_stiffness"))?;
    }
    let critical = branches
        .iter()
        .flat_map(|b| b.gait_changes.iter())
        .find(|(_, a, b)| a == "1" && b == "2" || a == "2" && b == "1")
        .map(|(p, a, b)| (*p, a.clone(), b.clone()));
    // Foot angles and trailing-heel force (Figs. 11, 13) along the branch at the paper's K_a.
    foot_figures(&runs, &branches, out)?;
    // 4. The atlas over K_a x K_b (the paper's range), and a finer one where our gaits live.
    let base = atlas_base(&runs);
    let mut atlases: Vec<(String, Atlas)> = Vec::new();
    if !(args.quick || args.atlas_n == 0) {
        for (name, ka, kb) in [
            ("atlas", (10.0, 110.0), (10.0, 110.0)),
            ("atlas_local", (60.0, 110.0), (80.0, 120.0)),
            ("atlas_zoom", (88.0, 98.0), (96.0, 106.0)),
        ] {
            log(&format!(
                "[{:>5.1}s] {name}: {n} x {n} over K_a in [{}, {}], K_b in [{}, {}]",
                t0.elapsed().as_secs_f64(),
                ka.0,
                ka.1,
                kb.0,
                kb.1,
                n = args.atlas_n
            ));
            let spec = AtlasSpec {
                axes: vec![
                    Axis {
                        path: "ankle.k_a".into(),
                        values: linspace(ka.0, ka.1, args.atlas_n),
                    },
                    Axis {
                        path: "ankle.k_b".into(),
                        values: linspace(kb.0, kb.1, args.atlas_n),
                    },
                ],
                ties: vec![],
                newton: NewtonOptions {
                    tol: 1e-9,
                    max_iterations: 12,
                    ..Default::default()
                },
                map: WalkerMapOptions {
                    rtol: Some(1e-10),
                    atol: Some(1e-10),
                    ..Default::default()
                },
                settle_steps: 8,
            };
            let a =
                compute_atlas(&base, &spec, None, &|_| {}).map_err(|e| UserError(e.to_string()))?;
            a.write(out, name).map_err(|e| UserError(e.to_string()))?;
            atlas_picture(&a, &out.join(name), &format!("K_a x K_b ({name})"))?;
            atlases.push((name.to_string(), a));
        }
    }
    // 4b. Sensitivity to the total mass M (MODEL.md 1 leaves it to calibration): the
    // prototype gait continued in M with its torques and stiffness fixed (in N m).
    log(&format!(
        "[{:>5.1}s] mass sensitivity: continuation of the prototype gait in M",
        t0.elapsed().as_secs_f64()
    ));
    let mass = mass_study();
    // 5. Per-gait comparison (Figs. 27-29).
    comparison_figures(&runs, out)?;
    // 6. The report.
    let report = report(
        &runs,
        &branches,
        critical,
        &atlases,
        &mass,
        t0.elapsed().as_secs_f64(),
    );
    let path = out.join("REPORT.md");
    std::fs::write(&path, &report).map_err(io(&path))?;
    Ok(format!(
        "reproduction written to {} in {:.1} s (REPORT.md, figures as PNG and SVG, animations as SVG)\n",
        out.display(),
        t0.elapsed().as_secs_f64()
    ))
}

fn stiffness_study(runs: &[GaitRun]) -> Vec<Branch> {
    // A start on the tie line K_b = 1.8 K_a: a gait-1 or gait-2 preset with a fixed point.
    let on_line = |r: &&GaitRun| {
        let a = &r.config.walker.ankle;
        r.summary.is_ok() && (a.k_b - 1.8 * a.k_a).abs() < 1e-9 * a.k_b.max(1.0)
    };
    let Some(start) = runs.iter().filter(on_line).min_by_key(|r| r.n) else {
        return vec![];
    };
    let Ok(s) = &start.summary else { return vec![] };
    let mut base = start.config.clone();
    base.start.z = s.z.clone();
    let Ok(tie) = Tie::parse("ankle.k_b = 1.8 * ankle.k_a") else {
        return vec![];
    };
    let mut branches = Vec::new();
    for to in [70.0, 10.0] {
        let spec = ContinuationSpec {
            param: "ankle.k_a".into(),
            ties: vec![tie.clone()],
            to,
            step: 1.0,
            min_step: 0.01,
            max_step: 4.0,
            max_points: 200,
            newton: NewtonOptions {
                tol: 1e-9,
                ..Default::default()
            },
            map: WalkerMapOptions {
                rtol: Some(1e-10),
                atol: Some(1e-10),
                ..Default::default()
            },
        };
        if let Ok(b) = continue_branch(&base, &s.z, &spec, &|_| {}) {
            branches.push(b);
        }
    }
    branches
}

/// The configuration the atlases start from: the first preset with a fixed point, started
/// at it (else the first preset).
fn atlas_base(runs: &[GaitRun]) -> WalkerConfig {
    runs.iter()
        .find(|r| r.summary.is_ok())
        .map(|r| {
            let mut c = r.config.clone();
            if let Ok(s) = &r.summary {
                c.start.z = s.z.clone();
            }
            c
        })
        .unwrap_or_else(|| runs[0].config.clone())
}

fn mass_study() -> Vec<Branch> {
    let Ok(base) = WalkerConfig::preset("prototype") else {
        return vec![];
    };
    let mut out = Vec::new();
    for to in [20.0, 4.0] {
        let spec = ContinuationSpec {
            param: "total_mass".into(),
            ties: vec![],
            to,
            step: 0.5,
            min_step: 0.01,
            max_step: 2.0,
            max_points: 100,
            newton: NewtonOptions {
                tol: 1e-9,
                ..Default::default()
            },
            map: WalkerMapOptions {
                rtol: Some(1e-10),
                atol: Some(1e-10),
                ..Default::default()
            },
        };
        if let Ok(b) = continue_branch(&base, &base.start.z, &spec, &|_| {}) {
            out.push(b);
        }
    }
    out
}

fn foot_figures(runs: &[GaitRun], branches: &[Branch], out: &Path) -> Result<(), UserError> {
    let Some(run) = runs.iter().find(|r| r.n == 1).or(runs.first()) else {
        return Ok(());
    };
    let mut angles = Plot::new(
        "Foot angles from heel-strike (dashed in the paper: leading)",
        "time since heel-strike (s)",
        "foot angle (rad)",
    );
    let mut force = Plot::new(
        "Trailing-heel normal force from heel-strike",
        "time since heel-strike (s)",
        "force (N)",
    );
    let mut any = false;
    for (k, ka) in [20.0, 40.0, 50.0, 62.0].into_iter().enumerate() {
        let Some(p) = branches
            .iter()
            .flat_map(|b| b.points.iter())
            .filter(|p| (p.p - ka).abs() < 3.0)
            .min_by(|a, b| (a.p - ka).abs().total_cmp(&(b.p - ka).abs()))
        else {
            continue;
        };
        let mut cfg = run.config.clone();
        cfg.walker.ankle.k_a = p.p;
        cfg.walker.ankle.k_b = 1.8 * p.p;
        let samples = trajectory(&cfg, Some(&p.z), 1, 0.002);
        let walker = match Walker::new(cfg.walker.clone()) {
            Ok(w) => w,
            Err(_) => continue,
        };
        let c = *walker.coords();
        let (Some(f1), Some(f2)) = (c.theta1f, c.theta2f) else {
            continue;
        };
        let Some(t_hs) = samples
            .iter()
            .find(|s| matches!(s.label.paper(), Some(PaperLabel::H | PaperLabel::I)))
            .map(|s| s.t)
        else {
            continue;
        };
        let after: Vec<&Sample> = samples.iter().filter(|s| s.t >= t_hs).collect();
        let color = PALETTE[k];
        angles = angles
            .with(
                &format!("K_a = {:.0}: trailing", p.p),
                after.iter().map(|s| (s.t - t_hs, s.q[f1])).collect(),
                Kind::Line,
                color,
            )
            .with(
                &format!("K_a = {:.0}: leading", p.p),
                after.iter().map(|s| (s.t - t_hs, s.q[f2])).collect(),
                Kind::Points(1),
                color,
            );
        force = force.with(
            &format!("K_a = {:.0}", p.p),
            after
                .iter()
                .map(|s| {
                    (
                        s.t - t_hs,
                        s.forces
                            .iter()
                            .find(|(n, _)| n == "heel1.normal")
                            .map_or(0.0, |f| f.1),
                    )
                })
                .collect(),
            Kind::Line,
            color,
        );
        any = true;
    }
    if any {
        angles.save(&out.join("fig11_foot_angles"))?;
        force.save(&out.join("fig13_trailing_heel_force"))?;
    }
    Ok(())
}

fn comparison_figures(runs: &[GaitRun], out: &Path) -> Result<(), UserError> {
    let bars = |title: &str,
                y: &str,
                f: &dyn Fn(&GaitSummary) -> Option<f64>,
                stem: &str|
     -> Result<(), UserError> {
        let mut plot = Plot::new(title, "gait", y);
        for r in runs {
            if let Ok(s) = &r.summary {
                if let Some(v) = f(s) {
                    let pts: Vec<(f64, f64)> = vec![(r.n as f64, 0.5 * v)];
                    plot = plot.with(
                        &format!("gait {} ({})", r.n, s.gait_name),
                        pts,
                        Kind::Cells(0.6, v.abs()),
                        PALETTE[r.n - 1],
                    );
                }
            }
        }
        plot.x_range = Some((0.4, 5.6));
        plot.save(&out.join(stem))
    };
    bars(
        "Step length per gait",
        "step length (l)",
        &|s| Some(s.step_length),
        "fig27_step_length",
    )?;
    bars(
        "Velocity per gait",
        "velocity (l/s)",
        &|s| Some(s.velocity),
        "fig28_velocity",
    )?;
    bars(
        "Specific resistance per gait",
        "specific resistance",
        &|s| s.specific_resistance,
        "fig29_specific_resistance",
    )
}

fn report(
    runs: &[GaitRun],
    branches: &[Branch],
    critical: Option<(f64, String, String)>,
    atlases: &[(String, Atlas)],
    mass: &[Branch],
    seconds: f64,
) -> String {
    let mut r = String::new();
    let _ = writeln!(
        r,
        "# Reproduction of Wang, Huang et al.: the seven-link walker, section 4\n"
    );
    let _ = writeln!(r, "Generated by `biped reproduce` from the embedded presets in {seconds:.1} s. Model: `MODEL.md` (M = 10 kg unless a preset says otherwise). Every figure is a PNG with an SVG beside it.\n");
    let _ = writeln!(r, "## The five gaits\n");
    let _ = writeln!(r, "| gait | K_a, K_b | found | stable | max multiplier | v (l/s) | step length (l) | specific resistance | sequence |");
    let _ = writeln!(r, "|---|---|---|---|---|---|---|---|---|");
    for run in runs {
        let k = (run.config.walker.ankle.k_a, run.config.walker.ankle.k_b);
        match &run.summary {
            Ok(s) => {
                let _ = writeln!(
                    r,
                    "| {} | {}, {} | gait {}{} | {} | {:.3} | {:.4} | {:.4} | {} | `{}` |",
                    run.n,
                    k.0,
                    k.1,
                    s.gait_name,
                    if s.exact || s.gait.is_none() {
                        ""
                    } else {
                        " (pattern)"
                    },
                    s.stable,
                    s.max_multiplier,
                    s.velocity,
                    s.step_length,
                    fmt_opt(s.specific_resistance, 4),
                    s.raw_sequence
                );
            }
            Err(e) => {
                let _ = writeln!(
                    r,
                    "| {} | {}, {} | no fixed point | - | - | - | - | - | {} |",
                    run.n,
                    k.0,
                    k.1,
                    e.to_string().replace('|', "/")
                );
            }
        }
    }
    let _ = writeln!(
        r,
        "\nPreset descriptions (what each schedule is and where it came from):\n"
    );
    for run in runs {
        let _ = writeln!(r, "- gait{}: {}", run.n, run.config.description);
    }
    // The research log of the gait searches (docs/gait-searches.md), as prose: what was tried, not recomputed.
    let log = SEARCH_LOG.replacen(
        "# Gait 4: the searches so far",
        "### Gait 4: the searches so far",
        1,
    );
    let _ = writeln!(r, "\n{}", log.trim_end());
    let _ = writeln!(r, "\n## The paper beside ours\n");
    let _ = writeln!(r, "| claim (paper) | paper | ours | verdict |");
    let _ = writeln!(r, "|---|---|---|---|");
    for run in runs {
        let i = run.n - 1;
        let (ka, kb) = PAPER_K[i];
        let ours = match &run.summary {
            Ok(s) => format!(
                "gait {} ({}), {}",
                s.gait_name,
                if s.stable { "stable" } else { "unstable" },
                if s.exact {
                    "exact"
                } else {
                    "with unlabelled phases"
                }
            ),
            Err(_) => "no fixed point".into(),
        };
        let a = &run.config.walker.ankle;
        let at_paper_k = (a.k_a - ka).abs() < 1e-9 && (a.k_b - kb).abs() < 1e-9;
        let same_gait = matches!(&run.summary, Ok(s) if s.gait == Some(run.n as u8) && s.stable);
        let agrees = same_gait && at_paper_k;
        let mass = run.config.walker.total_mass;
        let exact = matches!(&run.summary, Ok(s) if s.exact);
        let paper_has_fh = contact_phases::record::GAITS[i].contains("F H");
        let why = if agrees {
            let mut w = "agrees".to_string();
            if mass != 10.0 {
                let _ = write!(w, ", with M = {mass} kg (MODEL.md's default is 10 kg)");
            }
            if !exact {
                w.push_str("; inexact: an unlabelled phase (the new stance foot rocking on its heel) lasts over the chatter threshold");
            }
            w
        } else if paper_has_fh {
            "differs: not found. Its sequence has a heel-strike F followed by H (double support on the flat trailing foot and the arriving heel). Under MODEL.md's impact model the heel-strike released the trailing heel in the state tested (test `heel_strike_on_a_flat_trailing_foot`, rigid and spring arriving ankle); MODEL.md 6b gives the wider analysis: with a rigid arriving ankle F H occurs only in slivers of heel-velocity directions, with a spring ankle only for a rising heel or a walker falling back; so it is rare in this model, not shown impossible".to_string()
        } else if contact_phases::record::GAITS[i].contains("I L") {
            "differs: not found. Its foot-strike L must keep the trailing toe for the push-off A that follows; in this model L keeps it only while the trailing foot is within about 0.4 rad of flat (0.42 rad at a step of 0.4 l, 0.37 rad at 0.8 l), whatever the pre-impact velocity (test `foot_strike_on_a_trailing_toe`), and the gaits found have their trailing foot at 0.33 rad already at the heel-strike G, turning at 2.4 rad/s: L, when it comes before the toe-off, releases the toe (docs/gait-searches.md says what was tried)".to_string()
        } else if same_gait {
            format!(
                "differs: a stable gait {} exists, but at K = ({:.2}, {:.2}), not at the paper's stiffness (see the preset description)",
                run.n, a.k_a, a.k_b
            )
        } else {
            format!("differs, because no schedule found so far gives a stable gait {} at this stiffness in this model (see the preset description)", run.n)
        };
        let _ = writeln!(
            r,
            "| gait {} exists at K = ({ka}, {kb}) | stable gait {} | {ours} | {why} |",
            run.n, run.n
        );
        if let (Some(v), Some(sr)) = (PAPER_V[i], PAPER_SR[i]) {
            let (ov, osr) = match &run.summary {
                Ok(s) => (
                    format!("{:.4}", s.velocity),
                    fmt_opt(s.specific_resistance, 4),
                ),
                Err(_) => ("-".into(), "-".into()),
            };
            let verdict = match &run.summary {
                Ok(s) if same_gait => {
                    let dv = (s.velocity - v) / v;
                    format!(
                        "{} (velocity {:+.0}%{})",
                        if dv.abs() < 0.2 && agrees {
                            "agrees roughly"
                        } else {
                            "differs"
                        },
                        100.0 * dv,
                        if at_paper_k {
                            ""
                        } else {
                            ", and at another stiffness"
                        }
                    )
                }
                _ => "differs: not the same gait".into(),
            };
            let _ = writeln!(
                r,
                "| gait {} velocity, specific resistance | {v}, {sr} | {ov}, {osr} | {verdict} |",
                run.n
            );
        }
    }
    let crit = match &critical {
        Some((p, a, b)) => format!("gait {a} -> {b} at K_a = {p:.2}"),
        None => "no 1 <-> 2 change on the branches computed".into(),
    };
    let crit_ok = critical
        .as_ref()
        .is_some_and(|(p, _, _)| (40.0..=50.0).contains(p));
    let _ = writeln!(r, "| gait 1 turns into gait 2 as K_a grows (K_b = 1.8 K_a) | between K_a = 40 and 50 | {crit} | {} |", if crit_ok { "agrees" } else { "differs (see the stiffness study below)" });
    // Orderings and basins compare our gaits with the paper's: only presets that give their
    // own gait take part (a gait-5 pattern found at gait 3's stiffness is not gait 3).
    let own_gait = |r: &GaitRun| matches!(&r.summary, Ok(s) if s.gait == Some(r.n as u8));
    let summaries: Vec<(usize, &GaitSummary)> = runs
        .iter()
        .filter(|r| own_gait(r))
        .filter_map(|r| r.summary.as_ref().ok().map(|s| (r.n, s)))
        .collect();
    let by = |f: &dyn Fn(&GaitSummary) -> f64| {
        let mut v: Vec<(usize, f64)> = summaries.iter().map(|(n, s)| (*n, f(s))).collect();
        v.sort_by(|a, b| b.1.total_cmp(&a.1));
        v.iter()
            .map(|(n, x)| format!("{n} ({x:.3})"))
            .collect::<Vec<_>>()
            .join(" > ")
    };
    let _ = writeln!(
        r,
        "| ordering of step length (4.2.3) | gaits 4, 5 longest; gait 1 shortest | {} | {} |",
        by(&|s| s.step_length),
        if summaries.len() == 5 {
            "compare"
        } else {
            "incomplete: not every gait found"
        }
    );
    let _ = writeln!(
        r,
        "| ordering of velocity | 4 > 5 > 3 > 2 > 1 (4, 5 much faster; 1 slowest) | {} | {} |",
        by(&|s| s.velocity),
        if summaries.len() == 5 {
            "compare"
        } else {
            "incomplete"
        }
    );
    let _ = writeln!(
        r,
        "| ordering of specific resistance | 5 highest; 2 and 4 lowest | {} | {} |",
        by(&|s| s.specific_resistance.unwrap_or(f64::NAN)),
        if summaries.len() == 5 {
            "compare"
        } else {
            "incomplete"
        }
    );
    let basins: Vec<String> = runs
        .iter()
        .filter(|r| own_gait(r))
        .filter_map(|r| {
            r.basin
                .as_ref()
                .map(|b| format!("gait {}: {:.1}%", r.n, 100.0 * b.converged_fraction()))
        })
        .collect();
    let _ = writeln!(r, "| basins: gaits 1, 2 larger than 3, 4, 5; gait 2 larger than gait 1 | Figs. 16, 20, 23, 26 | {} | {} |", if basins.is_empty() { "no stable gait to take a basin of".into() } else { basins.join(", ") }, if basins.len() == 5 { "compare" } else { "incomplete" });
    let atlas_mass = atlas_base(runs).walker.total_mass;
    for (name, a) in atlases {
        let mut counts: Vec<(String, usize)> = Vec::new();
        for p in a.points.iter().filter(|p| p.found && p.stable) {
            match counts.iter_mut().find(|(g, _)| *g == p.gait) {
                Some(c) => c.1 += 1,
                None => counts.push((p.gait.clone(), 1)),
            }
        }
        let ranges = a
            .axes
            .iter()
            .map(|x| {
                format!(
                    "{} in [{}, {}]",
                    x.path,
                    x.values.first().unwrap_or(&0.0),
                    x.values.last().unwrap_or(&0.0)
                )
            })
            .collect::<Vec<_>>()
            .join(", ");
        let found = if counts.is_empty() {
            "no stable gait on the grid".to_string()
        } else {
            counts
                .iter()
                .map(|(g, n)| format!("gait {g}: {n}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let _ = writeln!(r, "| gait 3 where K_a, K_b close and large; 4, 5 where K_b/K_a large | section 4.1 | {name} ({ranges}, {} points): {found} | differs: with the atlas base (M = {} kg) only the gait-5 pattern was found, at K_a >= about 70, in narrow regions (see `{name}.png`) |", a.points.len(), atlas_mass);
    }
    let (m_lo, m_hi) = mass
        .iter()
        .flat_map(|b| b.points.iter().map(|p| p.p))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), m| {
            (a.min(m), b.max(m))
        });
    let _ = writeln!(
        r,
        "| total mass M (the paper leaves it open) | - | M = 10 kg (MODEL.md 1) by default; the prototype gait, torques and stiffness fixed in N m, exists for M in [{m_lo:.2}, {m_hi:.2}] kg. A stable gait 5 at the paper's K = (40, 95) was found with M = 4, 4.5 and 5 kg (`biped search-actuation --gait 5 --ka 40 --kb 95 --mass M --seed 1`, torques and stiffness scaled by M / 10 on the way) and not with M = 6, 7, 8 or 10 kg; the `gait5` preset has M = 4 kg | partly calibrated: M of about 4-5 kg reproduces gait 5 at the paper's stiffness (not its velocity); gaits 1-3 were not found (above); gait 4 was not found at M = 4 or 10 kg |"
    );
    let _ = writeln!(
        r,
        "\n## Stiffness study (paper section 4.1, Figs. 11, 13-15)\n"
    );
    for b in branches {
        let first = b.points.first().map_or(f64::NAN, |p| p.p);
        let last = b.points.last().map_or(f64::NAN, |p| p.p);
        let _ = writeln!(r, "- branch in K_a from {first:.2} to {last:.2} ({} points), end: `{}`; gait changes: {:?}", b.points.len(), serde_json::to_string(&b.end).unwrap_or_default(), b.gait_changes);
    }
    if branches.is_empty() {
        let _ = writeln!(r, "- no branch: no preset on the line K_b = 1.8 K_a (gait1, gait2) has a fixed point to start the continuation from.");
    }
    if branches.iter().any(|b| !b.points.is_empty()) {
        let _ = writeln!(r, "\n![Fig. 14](fig14_specific_resistance_vs_stiffness.png) ![Fig. 15](fig15_velocity_vs_stiffness.png)\n");
        let _ = writeln!(
            r,
            "![Fig. 11](fig11_foot_angles.png) ![Fig. 13](fig13_trailing_heel_force.png)\n"
        );
    } else {
        let _ = writeln!(
            r,
            "\nFigs. 11, 13, 14 and 15 need that branch: they are not drawn in this run.\n"
        );
    }
    let _ = writeln!(r, "## Figures per gait\n");
    for run in runs {
        let _ = writeln!(r, "### Gait {}\n", run.n);
        let _ = writeln!(r, "![legs](legs_gait{0}.png) ![hip](hip_gait{0}.png)\n\nAnimation: [anim_gait{0}.svg](anim_gait{0}.svg)\n", run.n);
        if run.basin.is_some() {
            let _ = writeln!(r, "![basin](basin_gait{0}.png)\n", run.n);
        }
    }
    let _ = writeln!(r, "## Comparison (Figs. 27-29)\n\n![27](fig27_step_length.png) ![28](fig28_velocity.png) ![29](fig29_specific_resistance.png)\n");
    for (name, _) in atlases {
        let _ = writeln!(r, "## {name}\n\n![{name}]({name}.png)\n");
    }
    r
}
