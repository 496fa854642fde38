//! The figure of `biped heel-strike`: the outcome of a heel-strike on a flat trailing foot over
//! (step length, heel direction), one panel per arriving ankle (rows) and pitch (columns).

use std::path::Path;

use contact_phases::heel_strike::{ConfigSectors, Outcome};
use contact_phases::ArrivalAnkle;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::{register_font, PALETTE};
use crate::UserError;

/// Sectors narrower than this are drawn this wide, degrees (the rigid ankle's F H slivers).
const MIN_DRAWN_DEG: f64 = 2.0;

fn color(o: Outcome) -> RGBColor {
    match o {
        Outcome::FH => PALETTE[1],
        Outcome::FI => PALETTE[0],
        Outcome::Graze => RGBColor(210, 210, 210),
        Outcome::FTrailingHeel => PALETTE[3],
        Outcome::FJ => PALETTE[4],
        Outcome::Scuff | Outcome::ShankRelease => BLACK,
    }
}

/// Write `stem.png` and `stem.svg`.
pub(crate) fn sector_picture(res: &[ConfigSectors], stem: &Path) -> Result<(), UserError> {
    register_font();
    let mut pitches: Vec<f64> = res.iter().map(|r| r.pose.config.pitch).collect();
    pitches.sort_by(f64::total_cmp);
    pitches.dedup();
    let cols = pitches.len().max(1);
    let size = ((330 * cols as u32).max(500), 760);
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    {
        let root = BitMapBackend::new(&png, size).into_drawing_area();
        draw(&root, res, &pitches).map_err(|e| UserError(format!("{}: {e}", png.display())))?;
        root.present()
            .map_err(|e| UserError(format!("{}: {e}", png.display())))?;
    }
    {
        let root = SVGBackend::new(&svg, size).into_drawing_area();
        draw(&root, res, &pitches).map_err(|e| UserError(format!("{}: {e}", svg.display())))?;
        root.present()
            .map_err(|e| UserError(format!("{}: {e}", svg.display())))?;
    }
    Ok(())
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    res: &[ConfigSectors],
    pitches: &[f64],
) -> Result<(), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    root.fill(&WHITE).map_err(e)?;
    let root = root
        .titled(
            "Heel-strike on a flat trailing foot: outcome by heel direction (F H orange, F I blue, no impact grey; sectors under 2 deg drawn 2 deg wide, on top)",
            ("sans-serif", 15),
        )
        .map_err(e)?;
    let mut steps: Vec<f64> = res.iter().map(|r| r.pose.config.step).collect();
    steps.sort_by(f64::total_cmp);
    steps.dedup();
    let ds = if steps.len() > 1 {
        (steps[steps.len() - 1] - steps[0]) / (steps.len() - 1) as f64
    } else {
        0.1
    };
    let (x0, x1) = (steps[0] - 0.5 * ds, steps[steps.len() - 1] + 0.5 * ds);
    let panels = root.split_evenly((2, pitches.len().max(1)));
    for (k, panel) in panels.iter().enumerate() {
        let mode = if k / pitches.len() == 0 {
            ArrivalAnkle::Rigid
        } else {
            ArrivalAnkle::Spring
        };
        let pitch = pitches[k % pitches.len()];
        let name = if mode == ArrivalAnkle::Rigid {
            "rigid"
        } else {
            "spring"
        };
        let mut chart = ChartBuilder::on(panel)
            .caption(
                format!("{name} arriving ankle, pitch {pitch:+.2} rad"),
                ("sans-serif", 14),
            )
            .margin(6)
            .x_label_area_size(32)
            .y_label_area_size(44)
            .build_cartesian_2d(x0..x1, 0.0..360.0)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("step (l)")
            .y_desc("phi (deg)")
            .y_labels(9)
            .label_style(("sans-serif", 11))
            .draw()
            .map_err(e)?;
        for r in res
            .iter()
            .filter(|r| r.ankle == mode && r.pose.config.pitch == pitch)
        {
            let s = r.pose.config.step;
            // The narrow sectors last, on top of their neighbours.
            let mut sectors = r.sectors.clone();
            sectors.sort_by_key(|sec| sec.width() < MIN_DRAWN_DEG);
            chart
                .draw_series(sectors.iter().map(|sec| {
                    let mid = 0.5 * (sec.from + sec.to);
                    let half = 0.5 * sec.width().max(MIN_DRAWN_DEG);
                    let (a, b) = if sec.width() < MIN_DRAWN_DEG {
                        (mid - half, mid + half)
                    } else {
                        (sec.from, sec.to)
                    };
                    Rectangle::new(
                        [(s - 0.45 * ds, a), (s + 0.45 * ds, b)],
                        color(sec.outcome).filled(),
                    )
                }))
                .map_err(e)?;
        }
        // The descending half lies above 180 degrees.
        chart
            .draw_series(LineSeries::new(
                [(x0, 180.0), (x1, 180.0)],
                BLACK.stroke_width(1),
            ))
            .map_err(e)?;
    }
    Ok(())
}
