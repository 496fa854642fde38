//! Grid results on disk, and the one generic sharded-grid result of the CLI: a basin, an atlas
//! or a sweep ([`GridResult`]) is written as `<name>.csv` (its points, one row each: the
//! text the partial file of a checkpointed run also holds) and `<name>.json` (the rest), read
//! back, drawn and summarized the same way, and merged from shards by one [`merge`].

use std::path::Path;

use gait_search::atlas::{self, Atlas};
use gait_search::basin::{self, Basin};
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
        self.to_csv()
    }
    fn push_row(&mut self, line: &str) -> Result<(), String> {
        self.cells.push(basin::parse_row(line)?);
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
        self.to_csv()
    }
    fn push_row(&mut self, line: &str) -> Result<(), String> {
        self.points.push(atlas::parse_row(line)?);
        Ok(())
    }
    fn picture(&self, stem: &Path, title: &str) -> Result<(), UserError> {
        atlas_picture(self, stem, title)
    }
    fn summary(&self, out: &Path, name: &str, json: bool) -> Result<String, UserError> {
        summarize_atlas(self, out, name, json)
    }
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
    gait_search::checkpoint::finish(out, name).map_err(|e| UserError(e.to_string()))?;
    g.summary(out, name, false)
}

#[cfg(test)]
mod tests {
    //! Moved from `gait-search/tests/basin_determinism.rs` with the file I/O: a basin run as
    //! three shards, each written and read back, and merged must equal the single run exactly
    //! (the CSV text, byte for byte). The simplest walker at gamma = 0.009 around its fixed
    //! point.
    use super::*;
    use gait_search::basin::{compute_basin, BasinSpec};
    use gait_search::grid::Shard;
    use gait_search::{find_fixed_point, NewtonOptions, SimplestOptions, SimplestWalker};

    fn setup() -> (SimplestWalker, Vec<f64>, BasinSpec) {
        let exact = SimplestWalker::new(0.009).unwrap();
        let fp = find_fixed_point(
            &exact,
            &SimplestWalker::asymptotic_gait(0.009),
            &NewtonOptions::default(),
        )
        .unwrap();
        let opts = SimplestOptions {
            rtol: 1e-9,
            atol: 1e-9,
            ..Default::default()
        };
        let coarse = SimplestWalker::with_options(0.009, opts).unwrap();
        let spec = BasinSpec {
            axes: [0, 1],
            lo: [fp.z[0] - 0.03, fp.z[1] - 0.06],
            hi: [fp.z[0] + 0.03, fp.z[1] + 0.06],
            n: [9, 9],
            max_steps: 25,
            tol: 1e-4,
        };
        (coarse, fp.z, spec)
    }

    #[test]
    fn three_merged_shards_equal_one_run() {
        let (map, z, spec) = setup();
        let whole = compute_basin(&map, &z, &spec, None, &|_| {}).unwrap();
        let dir = std::env::temp_dir().join(format!("biped-basin-shards-{}", std::process::id()));
        let mut parts = Vec::new();
        for k in 1..=3 {
            let shard = Shard { k, n: 3 };
            let b = compute_basin(&map, &z, &spec, Some(shard), &|_| {}).unwrap();
            assert!(b.cells.iter().all(|c| shard.owns(c.index)));
            let d = dir.join(format!("s{k}"));
            write(&b, &d, "basin").unwrap();
            parts.push(read::<Basin>(&d, "basin").unwrap());
        }
        let merged = Basin::merge(parts.clone()).unwrap();
        assert_eq!(merged.to_csv(), whole.to_csv());
        assert_eq!(
            merged,
            Basin {
                cells: whole.cells.clone(),
                ..whole.clone()
            }
        );
        // Incomplete or doubled sets are refused.
        assert!(Basin::merge(parts[..2].to_vec()).is_err());
        let mut twice = parts.clone();
        twice[2] = parts[1].clone();
        assert!(Basin::merge(twice).is_err());
    }
}
