//! Figures: one small description ([`Plot`]) rendered to both PNG and SVG by plotters. PNG text
//! uses the DejaVu Sans font kept in the repository (`assets/fonts`), registered from bytes,
//! so no system font package is needed.

use std::path::Path;
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;

use gait_search::atlas::Atlas;
use gait_search::basin::Basin;
use gait_search::continuation::Branch;

use crate::UserError;

pub(crate) mod gaits;
pub(crate) mod heel_sectors;

static FONT: Once = Once::new();

fn register_font() {
    FONT.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");
        // A failure leaves plotters without a font: text is then not drawn, nothing panics.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, bytes);
    });
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kind {
    /// A polyline through the points.
    Line,
    /// Dots of the given radius (pixels).
    Points(u32),
    /// Filled rectangles of the given width and height (data units) centred on the points.
    Cells(f64, f64),
    /// Line segments between consecutive pairs of points (stick figures).
    Segments,
}

/// One series of a plot.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text (empty: not in the legend).
    pub name: String,
    /// Data points.
    pub points: Vec<(f64, f64)>,
    /// How to draw them.
    pub kind: Kind,
    /// Colour.
    pub color: RGBColor,
}

/// A 2-D plot.
#[derive(Debug, Clone, Default)]
pub struct Plot {
    /// Caption.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// The series, drawn in order.
    pub series: Vec<Series>,
    /// Fixed ranges (default: the data's, padded).
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range.
    pub y_range: Option<(f64, f64)>,
    /// Pixel size.
    pub size: Option<(u32, u32)>,
}

/// A categorical palette (colour-blind friendly, Okabe & Ito 2008).
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(240, 228, 66),
    RGBColor(0, 0, 0),
];

impl Plot {
    /// A plot with a title and axis labels.
    pub fn new(title: &str, x_label: &str, y_label: &str) -> Self {
        Plot {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            ..Default::default()
        }
    }

    /// Add a series; returns self for chaining.
    pub fn with(
        mut self,
        name: &str,
        points: Vec<(f64, f64)>,
        kind: Kind,
        color: RGBColor,
    ) -> Self {
        self.series.push(Series {
            name: name.into(),
            points,
            kind,
            color,
        });
        self
    }

    fn ranges(&self) -> ((f64, f64), (f64, f64)) {
        let mut xs = (f64::INFINITY, f64::NEG_INFINITY);
        let mut ys = (f64::INFINITY, f64::NEG_INFINITY);
        for s in &self.series {
            let (hw, hh) = match s.kind {
                Kind::Cells(w, h) => (0.5 * w, 0.5 * h),
                _ => (0.0, 0.0),
            };
            for &(x, y) in &s.points {
                if x.is_finite() && y.is_finite() {
                    xs = (xs.0.min(x - hw), xs.1.max(x + hw));
                    ys = (ys.0.min(y - hh), ys.1.max(y + hh));
                }
            }
        }
        let pad = |(a, b): (f64, f64)| {
            if !a.is_finite() {
                return (0.0, 1.0);
            }
            let d = if b > a {
                0.05 * (b - a)
            } else {
                0.5 * a.abs().max(1.0)
            };
            (a - d, b + d)
        };
        (
            self.x_range.unwrap_or_else(|| pad(xs)),
            self.y_range.unwrap_or_else(|| pad(ys)),
        )
    }

    /// Write `stem.png` and `stem.svg`.
    pub fn save(&self, stem: &Path) -> Result<(), UserError> {
        register_font();
        let size = self.size.unwrap_or((900, 640));
        let png = stem.with_extension("png");
        let svg = stem.with_extension("svg");
        let err = |p: &Path| {
            let p = p.display().to_string();
            move |e: String| UserError(format!("{p}: {e}"))
        };
        {
            let root = BitMapBackend::new(&png, size).into_drawing_area();
            self.draw(&root).map_err(err(&png))?;
            root.present()
                .map_err(|e| UserError(format!("{}: {e}", png.display())))?;
        }
        {
            let root = SVGBackend::new(&svg, size).into_drawing_area();
            self.draw(&root).map_err(err(&svg))?;
            root.present()
                .map_err(|e| UserError(format!("{}: {e}", svg.display())))?;
        }
        Ok(())
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
        root.fill(&WHITE).map_err(e)?;
        let ((x0, x1), (y0, y1)) = self.ranges();
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(65)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc(self.x_label.as_str())
            .y_desc(self.y_label.as_str())
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(e)?;
        let mut legend = false;
        for s in &self.series {
            let color = s.color;
            let anno = match s.kind {
                Kind::Line => chart
                    .draw_series(LineSeries::new(
                        s.points.iter().copied(),
                        color.stroke_width(2),
                    ))
                    .map_err(e)?,
                Kind::Points(r) => chart
                    .draw_series(s.points.iter().map(|&p| Circle::new(p, r, color.filled())))
                    .map_err(e)?,
                Kind::Cells(w, h) => chart
                    .draw_series(s.points.iter().map(|&(x, y)| {
                        Rectangle::new(
                            [(x - 0.5 * w, y - 0.5 * h), (x + 0.5 * w, y + 0.5 * h)],
                            color.filled(),
                        )
                    }))
                    .map_err(e)?,
                Kind::Segments => chart
                    .draw_series(
                        s.points
                            .chunks_exact(2)
                            .map(|c| PathElement::new(vec![c[0], c[1]], color.stroke_width(2))),
                    )
                    .map_err(e)?,
            };
            if !s.name.is_empty() {
                legend = true;
                anno.label(s.name.as_str()).legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 14, y + 5)], color.filled())
                });
            }
        }
        if legend {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 14))
                .draw()
                .map_err(e)?;
        }
        Ok(())
    }
}

// The figures of the grid and continuation commands (and of `reproduce`).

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
pub(crate) fn basin_picture(b: &Basin, stem: &Path, title: &str) -> Result<(), UserError> {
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

/// The gait map (atlas) or the sweep's curves.
pub(crate) fn atlas_picture(a: &Atlas, stem: &Path, title: &str) -> Result<(), UserError> {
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

/// A continuation branch: velocity, specific resistance and largest multiplier along it.
pub(crate) fn branch_picture(b: &Branch, stem: &Path, title: &str) -> Result<(), UserError> {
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
    .save(stem)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_png_and_svg_with_text() {
        let dir = std::env::temp_dir().join(format!("biped-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let stem = dir.join("demo");
        let pts: Vec<(f64, f64)> = (0..50)
            .map(|i| (i as f64 * 0.1, (i as f64 * 0.1).sin()))
            .collect();
        Plot::new("A sine", "t (s)", "y")
            .with("sin t", pts.clone(), Kind::Line, PALETTE[0])
            .with("samples", pts, Kind::Points(3), PALETTE[1])
            .save(&stem)
            .unwrap();
        let png = std::fs::read(stem.with_extension("png")).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        let svg = std::fs::read_to_string(stem.with_extension("svg")).unwrap();
        assert!(svg.contains("A sine") && svg.contains("sin t"));
    }
}
