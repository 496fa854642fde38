//! `biped merge`: shards of a basin, atlas or sweep joined into the unsharded result.

use std::path::{Path, PathBuf};

use clap::Args;
use gait_search::atlas::Atlas;
use gait_search::basin::Basin;

use crate::{checkpoint, grid_io, UserError};

/// Arguments of `biped merge`.
#[derive(Args, Debug)]
pub struct MergeArgs {
    /// Shard output directories (each with basin.* , atlas.* or sweep.*).
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// Output directory of the merged result.
    #[arg(long)]
    out: PathBuf,
}

/// `biped merge`: the shards are checked before anything is written (see `merge_inputs`),
/// then merged by the one generic merge of grid results.
pub fn merge(args: &MergeArgs) -> Result<String, UserError> {
    let name = merge_inputs(&args.dirs, &args.out)?;
    if name == "basin" {
        grid_io::merge::<Basin>(&args.dirs, &args.out, name)
    } else {
        grid_io::merge::<Atlas>(&args.dirs, &args.out, name)
    }
}

/// The kind (`basin`, `atlas`, `sweep`) of the shard directories `dirs`, once they are checked
/// to be finished results of one kind, and `out` none of them (by canonical path).
pub(crate) fn merge_inputs(dirs: &[PathBuf], out: &Path) -> Result<&'static str, UserError> {
    const KINDS: [&str; 3] = ["basin", "atlas", "sweep"];
    let out_canon = canonical_target(out);
    let mut kind: Option<(&'static str, &PathBuf)> = None;
    for d in dirs {
        let canon = std::fs::canonicalize(d)
            .map_err(|e| UserError(format!("merge input {}: {e}", d.display())))?;
        if !canon.is_dir() {
            return Err(UserError(format!(
                "merge input {}: not a directory",
                d.display()
            )));
        }
        if out_canon.as_ref() == Some(&canon) {
            return Err(UserError(format!(
                "--out {}: is the merge input {} (the merged result would overwrite it)",
                out.display(),
                d.display()
            )));
        }
        if checkpoint::is_incomplete(d) {
            return Err(UserError(format!(
                "merge input {}: an unfinished run ({} marker): finish it with the same command \
                 and --resume first",
                d.display(),
                checkpoint::INCOMPLETE
            )));
        }
        let held: Vec<&'static str> = KINDS
            .into_iter()
            .filter(|k| d.join(format!("{k}.json")).is_file())
            .collect();
        match kind {
            None => match held.as_slice() {
                [k] => kind = Some((k, d)),
                [] => {
                    return Err(UserError(format!(
                        "merge input {}: no basin.json, atlas.json or sweep.json",
                        d.display()
                    )))
                }
                many => {
                    return Err(UserError(format!(
                        "merge input {}: holds several kinds of result ({}): merge shard \
                         directories of one kind",
                        d.display(),
                        many.join(", ")
                    )))
                }
            },
            Some((k, first)) if !held.contains(&k) => {
                return Err(UserError(format!(
                    "merge input {}: holds {}, not {} {k} like {}",
                    d.display(),
                    if held.is_empty() {
                        "no basin, atlas or sweep".to_string()
                    } else {
                        held.iter()
                            .map(|h| format!("{} {h}", article(h)))
                            .collect::<Vec<_>>()
                            .join(" and ")
                    },
                    article(k),
                    first.display()
                )))
            }
            Some(_) => {}
        }
    }
    kind.map(|(k, _)| k)
        .ok_or_else(|| UserError("merge: no input directories".into()))
}

pub(crate) fn article(kind: &str) -> &'static str {
    if kind.starts_with('a') {
        "an"
    } else {
        "a"
    }
}

/// The canonical form of a path that may not exist yet: its longest existing ancestor
/// canonicalized, the rest appended.
pub(crate) fn canonical_target(p: &Path) -> Option<PathBuf> {
    let mut rest = Vec::new();
    let mut cur = if p.as_os_str().is_empty() {
        PathBuf::from(".")
    } else {
        p.to_path_buf()
    };
    loop {
        if let Ok(c) = std::fs::canonicalize(&cur) {
            let mut c = c;
            for part in rest.iter().rev() {
                c.push(part);
            }
            return Some(c);
        }
        let name = cur.file_name()?.to_os_string();
        rest.push(name);
        cur = match cur.parent() {
            Some(q) if !q.as_os_str().is_empty() => q.to_path_buf(),
            _ => PathBuf::from("."),
        };
    }
}
