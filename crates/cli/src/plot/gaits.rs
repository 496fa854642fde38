//! The figures of `biped reproduce`: leg trajectories as stick figures, animated SVGs, the
//! foot angles and trailing-heel force along the stiffness branch, and the per-gait bars.

use std::path::Path;

use biped_model::{Leg, Point, RowId, Walker};
use contact_phases::{PaperLabel, Sample};
use gait_search::study::{FootTrace, GaitRun};
use gait_search::summary::GaitSummary;
use plotters::style::RGBColor;

use super::{Kind, Plot, PALETTE};
use crate::{wln, UserError};

fn io(p: &Path) -> impl Fn(std::io::Error) -> UserError + '_ {
    move |e| UserError(format!("{}: {e}", p.display()))
}

/// The walker's sticks at one sample: pairs of points.
pub(crate) fn sticks(w: &Walker, q: &[f64]) -> Vec<(f64, f64)> {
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
pub(crate) fn stick_figure(
    w: &Walker,
    samples: &[Sample],
    stem: &Path,
    title: &str,
) -> Result<(), UserError> {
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
pub(crate) fn animation(
    w: &Walker,
    samples: &[Sample],
    path: &Path,
    title: &str,
) -> Result<(), UserError> {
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
    wln!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{height:.0}" viewBox="0 0 {width:.0} {height:.0}">"#
    );
    wln!(
        svg,
        r#"<rect width="100%" height="100%" fill="white"/><text x="10" y="24" font-family="sans-serif" font-size="18">{title} (real time, looping)</text>"#
    );
    wln!(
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
        wln!(
            svg,
            r#"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="{color}" stroke-width="5" stroke-linecap="round">"#,
            tx(f0.0),
            ty(f0.1),
            tx(f1.0),
            ty(f1.1)
        );
        for (attr, idx, xy) in [("x1", 0, 0), ("y1", 0, 1), ("x2", 1, 0), ("y2", 1, 1)] {
            let fun: &dyn Fn(f64) -> f64 = if xy == 0 { &tx } else { &ty };
            wln!(
                svg,
                r#"  <animate attributeName="{attr}" dur="{dur:.3}s" repeatCount="indefinite" calcMode="linear" values="{}"/>"#,
                vals(idx, fun, xy)
            );
        }
        wln!(svg, "</line>");
    }
    svg.push_str("</svg>\n");
    std::fs::write(path, svg).map_err(io(path))
}

pub(crate) fn foot_figures(feet: &[FootTrace], out: &Path) -> Result<(), UserError> {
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
    for trace in feet {
        let (k, samples) = (trace.slot, &trace.samples);
        let cfg = &trace.config;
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
                &format!("K_a = {:.0}: trailing", trace.k_a),
                after.iter().map(|s| (s.t - t_hs, s.q[f1])).collect(),
                Kind::Line,
                color,
            )
            .with(
                &format!("K_a = {:.0}: leading", trace.k_a),
                after.iter().map(|s| (s.t - t_hs, s.q[f2])).collect(),
                Kind::Points(1),
                color,
            );
        force = force.with(
            &format!("K_a = {:.0}", trace.k_a),
            after
                .iter()
                .map(|s| {
                    (
                        s.t - t_hs,
                        s.forces
                            .iter()
                            .find(|(n, _)| *n == RowId::Normal(Point::Heel(Leg::One)))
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

pub(crate) fn comparison_figures(runs: &[GaitRun], out: &Path) -> Result<(), UserError> {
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
