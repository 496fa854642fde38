//! Grid results on disk, and the one generic sharded-grid result of the CLI: a basin, an atlas
//! or a sweep ([`GridResult`]) is written as `<name>.csv` (its points, one row each: the
//! text the partial file of a checkpointed run also holds) and `<name>.json` (the rest), read
//! back, drawn and summarized the same way, and merged from shards by one [`merge`].

use std::path::Path;

use gait_search::atlas::{self, Atlas, AtlasPoint};
use gait_search::basin::{self, Basin, Cell, CellOutcome};
use gait_search::checkpoint::Provenance;
use gait_search::grid::ShardedGrid;
use serde::{de::DeserializeOwned, Serialize};

use crate::grid_cmd::{summarize_atlas, summarize_basin};
use crate::plot::{atlas_picture, basin_picture};
use crate::UserError;

/// A grid result the CLI writes, reads, draws, summarizes and merges.
pub(crate) trait GridResult: ShardedGrid + Serialize + DeserializeOwned {
    /// The points as CSV: a header row, then one row per point.
    fn csv(&self) -> String;
    /// Add the points of the CSV rows read back (the inverse of [`GridResult::csv`]).
    fn push_row(&mut self, line: &str) -> Result<(), String>;
    /// Its figures (PNG and SVG at `stem`), titled after `title`.
    fn picture(&self, stem: &Path, title: &str) -> Result<(), UserError>;
    /// What the command prints about it.
    fn summary(&self, out: &Path, name: &str, json: bool) -> Result<String, UserError>;
    /// Its provenance.
    fn provenance_of(&self) -> &Option<Provenance> {
        self.provenance()
    }
}

impl GridResult for Basin {
    fn csv(&self) -> String {
        basin_csv(self)
    }
    fn push_row(&mut self, line: &str) -> Result<(), String> {
        self.cells.push(parse_basin_row(line)?);
        Ok(())
    }
    fn picture(&self, stem: &Path, title: &str) -> Result<(), UserError> {
        basin_picture(self, stem, title)
    }
    fn summary(&self, out: &Path, _name: &str, json: bool) -> Result<String, UserError> {
        summarize_basin(self, out, json)
    }
}

impl GridResult for Atlas {
    fn csv(&self) -> String {
        atlas_csv(self)
    }
    fn push_row(&mut self, line: &str) -> Result<(), String> {
        self.points.push(parse_atlas_row(line)?);
        Ok(())
    }
    fn picture(&self, stem: &Path, title: &str) -> Result<(), UserError> {
        atlas_picture(self, stem, title)
    }
    fn summary(&self, out: &Path, name: &str, json: bool) -> Result<String, UserError> {
        summarize_atlas(self, out, name, json)
    }
}

const HEADER: &str = "index,i,j,a,b,found,gait,stable,max_multiplier,velocity,specific_resistance,step_length,step_time,z,note";

/// One cell as a line of `basin.csv` (without the newline); `max_steps` is written as the
/// steps of an `other` cell.
pub(crate) fn basin_row(c: &Cell, max_steps: usize) -> String {
    let steps = match &c.outcome {
        CellOutcome::Converged { steps } => *steps,
        CellOutcome::Failed { step, .. } => *step,
        CellOutcome::Other => max_steps,
    };
    format!(
        "{},{},{},{},{},{},{}",
        c.index,
        c.i,
        c.j,
        c.a,
        c.b,
        c.outcome.class(),
        steps
    )
}

/// Read a line of `basin.csv` (or of a partial file) back: the inverse of [`basin_row`]. The
/// outcome must be one of [`basin::outcome_classes`].
pub(crate) fn parse_basin_row(line: &str) -> Result<Cell, String> {
    let f: Vec<&str> = line.split(',').collect();
    if f.len() != 7 {
        return Err(format!("{} fields, expected 7", f.len()));
    }
    let p = |s: &str| {
        s.parse::<usize>()
            .map_err(|_| format!("`{s}` is not a count"))
    };
    let x = |s: &str| {
        s.parse::<f64>()
            .map_err(|_| format!("`{s}` is not a number"))
    };
    let steps = p(f[6])?;
    let outcome = match f[5] {
        "converged" => CellOutcome::Converged { steps },
        "other" => CellOutcome::Other,
        kind if basin::outcome_classes().contains(&kind) => CellOutcome::Failed {
            kind: kind.to_string(),
            step: steps,
        },
        kind => {
            return Err(format!(
                "outcome `{kind}` is not one of {}",
                basin::outcome_classes().join(", ")
            ))
        }
    };
    Ok(Cell {
        index: p(f[0])?,
        i: p(f[1])?,
        j: p(f[2])?,
        a: x(f[3])?,
        b: x(f[4])?,
        outcome,
    })
}

/// The cells as CSV: `index,i,j,<axis a>,<axis b>,outcome,steps`.
pub(crate) fn basin_csv(basin: &Basin) -> String {
    let name = |k: usize| {
        basin
            .names
            .get(basin.spec.axes[k])
            .cloned()
            .unwrap_or_default()
    };
    let (a, b) = (name(0), name(1));
    let mut s = format!("index,i,j,{a},{b},outcome,steps\n");
    for c in &basin.cells {
        s.push_str(&basin_row(c, basin.spec.max_steps));
        s.push('\n');
    }
    s
}

/// One point as a line of `<name>.csv` (without the newline; `z` semicolon separated, commas
/// and newlines of the note replaced by `;`).
pub(crate) fn atlas_row(p: &AtlasPoint) -> String {
    let z =
        p.z.iter()
            .map(|v| v.to_string())
            .collect::<Vec<_>>()
            .join(";");
    let note = p.note.replace([',', '\n'], ";");
    format!(
        "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
        p.index,
        p.i,
        p.j,
        p.a,
        p.b,
        p.found,
        p.gait,
        p.stable,
        p.max_multiplier,
        p.velocity,
        p.specific_resistance,
        p.step_length,
        p.step_time,
        z,
        note
    )
}

/// Read a line of `<name>.csv` (or of a partial file) back: the inverse of [`atlas_row`]. The gait
/// must be one of [`atlas::GAIT_NAMES`], `none` exactly when no fixed point was found.
pub(crate) fn parse_atlas_row(line: &str) -> Result<AtlasPoint, String> {
    let f: Vec<&str> = line.splitn(15, ',').collect();
    if f.len() != 15 {
        return Err(format!("{} fields, expected 15", f.len()));
    }
    let u = |s: &str| {
        s.parse::<usize>()
            .map_err(|_| format!("`{s}` is not a count"))
    };
    let x = |s: &str| {
        s.parse::<f64>()
            .map_err(|_| format!("`{s}` is not a number"))
    };
    let bo = |s: &str| {
        s.parse::<bool>()
            .map_err(|_| format!("`{s}` is not true or false"))
    };
    let z = if f[13].is_empty() {
        vec![]
    } else {
        f[13].split(';').map(x).collect::<Result<Vec<_>, _>>()?
    };
    let found = bo(f[5])?;
    let gait = f[6];
    if !atlas::GAIT_NAMES.contains(&gait) {
        return Err(format!(
            "gait `{gait}` is not one of {}",
            atlas::GAIT_NAMES.join(", ")
        ));
    }
    if found == (gait == "none") {
        return Err(format!("gait `{gait}` with found = {found}"));
    }
    Ok(AtlasPoint {
        index: u(f[0])?,
        i: u(f[1])?,
        j: u(f[2])?,
        a: x(f[3])?,
        b: x(f[4])?,
        found,
        gait: gait.to_string(),
        stable: bo(f[7])?,
        max_multiplier: x(f[8])?,
        velocity: x(f[9])?,
        specific_resistance: x(f[10])?,
        step_length: x(f[11])?,
        step_time: x(f[12])?,
        z,
        note: f[14].to_string(),
    })
}

/// The points as CSV (one header row; `z` semicolon separated).
pub(crate) fn atlas_csv(a: &Atlas) -> String {
    let mut s = String::from(HEADER);
    s.push('\n');
    for p in &a.points {
        s.push_str(&atlas_row(p));
        s.push('\n');
    }
    s
}

fn io(p: &Path) -> impl Fn(std::io::Error) -> UserError + '_ {
    move |e| UserError(format!("{}: {e}", p.display()))
}

/// Write `<name>.csv` and `<name>.json` into `dir` (made if missing).
pub(crate) fn write<G: GridResult>(g: &G, dir: &Path, name: &str) -> Result<(), UserError> {
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let csv = dir.join(format!("{name}.csv"));
    std::fs::write(&csv, g.csv()).map_err(io(&csv))?;
    let json = dir.join(format!("{name}.json"));
    let meta = serde_json::to_string_pretty(g)
        .map_err(|e| UserError(format!("{}: {e}", json.display())))?;
    std::fs::write(&json, meta + "\n").map_err(io(&json))
}

/// Read what [`write`] wrote.
pub(crate) fn read<G: GridResult>(dir: &Path, name: &str) -> Result<G, UserError> {
    let json = dir.join(format!("{name}.json"));
    let text = std::fs::read_to_string(&json).map_err(io(&json))?;
    let mut g: G =
        serde_json::from_str(&text).map_err(|e| UserError(format!("{}: {e}", json.display())))?;
    let csv = dir.join(format!("{name}.csv"));
    let text = std::fs::read_to_string(&csv).map_err(io(&csv))?;
    for (n, line) in text.lines().enumerate().skip(1) {
        g.push_row(line)
            .map_err(|e| UserError(format!("{}: line {}: malformed: {e}", csv.display(), n + 1)))?;
    }
    Ok(g)
}

/// The title of a merged result's figures: the unsharded run's, from the shards' provenance.
fn title(prov: &Option<Provenance>) -> &str {
    prov.as_ref()
        .map(|p| p.title.as_str())
        .filter(|t| !t.is_empty())
        .unwrap_or("merged")
}

/// Merge the shard directories `dirs` of a `name` result into `out`: read, checked and joined
/// ([`gait_search::grid::merge_labelled`], each part labelled by its directory), written,
/// drawn, and summarized. Returns the summary.
pub(crate) fn merge<G: GridResult>(
    dirs: &[std::path::PathBuf],
    out: &Path,
    name: &str,
) -> Result<String, UserError> {
    let parts = dirs
        .iter()
        .map(|d| read::<G>(d, name).map(|g| (d.display().to_string(), g)))
        .collect::<Result<Vec<_>, _>>()?;
    let g = gait_search::grid::merge_labelled(parts)
        .map_err(|e| UserError(format!("cannot merge: {e}")))?;
    write(&g, out, name)?;
    g.picture(&out.join(name), title(g.provenance_of()))?;
    crate::checkpoint::finish(out, name).map_err(|e| UserError(e.to_string()))?;
    g.summary(out, name, false)
}

#[cfg(test)]
mod tests;
