//! Checkpoints of grid runs (basins, atlases, sweeps): finished rows written to disk as they
//! finish, so that a killed run can be resumed and give exactly (byte for byte) the result of
//! an uninterrupted one. (The run's identity, [`Provenance`] and
//! [`fingerprint`](gait_search::checkpoint::fingerprint), is
//! `gait_search::checkpoint`'s; the files are the CLI's.)
//!
//! # Files in the output directory
//! - `<name>.partial` (`name`: `basin`, `atlas`, `sweep`), append-only. Line 1 is the header,
//!   one JSON object: `{"biped_partial": 1, "kind": .., "spec": .., "shard": .., "points": ..,
//!   "command": ..}` ([`Header`]). Every further line is one finished grid point in the row
//!   format of the final `<name>.csv` (same columns, same text), written whole with one
//!   `write` as the point (basin) or its whole row (atlas, sweep) finishes, in whatever order
//!   the threads finish. Decimal text written by Rust's `{}` of an `f64` reads back to the
//!   same bits, so the result assembled from the file is the one computed.
//! - `INCOMPLETE`: written when a run starts, removed once the final `<name>.csv` and
//!   `<name>.json` are written. A directory holding it is not a result (`merge` refuses it).
//!
//! `spec` is a fingerprint (64-bit FNV-1a, hexadecimal) of everything that determines the
//! points (the step map with its configuration and tolerances, the fixed point, the grid),
//! without the shard and the output directory: the shards of one run share it, and the final
//! `<name>.json` records it ([`Provenance`]), so that `merge` can check that its inputs belong
//! together. A resumed run refuses a partial file whose header differs from its own.
//!
//! A kill can tear the last line: a last line without its newline is dropped on resume (and
//! cut off the file before appending).

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use serde::{Deserialize, Serialize};

use gait_search::checkpoint::Provenance;
use gait_search::grid::Shard;

/// The name of the marker file of an unfinished run.
pub const INCOMPLETE: &str = "INCOMPLETE";

/// Version of the partial-file format.
pub const FORMAT: u32 = 1;

/// The first line of a partial file.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Header {
    /// Format version ([`FORMAT`]).
    pub biped_partial: u32,
    /// `basin`, `atlas` or `sweep`.
    pub kind: String,
    /// Fingerprint of the specification.
    pub spec: String,
    /// The shard, `K/N`, or none.
    pub shard: Option<String>,
    /// Grid points this run (shard) computes.
    pub points: usize,
    /// The command line that started the run (for the reader; not compared).
    pub command: String,
}

impl Header {
    /// The header of a run.
    pub fn new(prov: &Provenance, shard: Option<Shard>, points: usize, command: &str) -> Self {
        Header {
            biped_partial: FORMAT,
            kind: prov.kind.clone(),
            spec: prov.spec.clone(),
            shard: shard.map(|s| s.to_string()),
            points,
            command: command.to_string(),
        }
    }

    /// Whether `other` is the header of the same run (everything but the command line).
    pub fn same_run(&self, other: &Header) -> bool {
        self.biped_partial == other.biped_partial
            && self.kind == other.kind
            && self.spec == other.spec
            && self.shard == other.shard
            && self.points == other.points
    }

    fn describe(&self) -> String {
        format!(
            "{} spec {}{}, {} points",
            self.kind,
            self.spec,
            self.shard
                .as_ref()
                .map(|s| format!(" shard {s}"))
                .unwrap_or_default(),
            self.points
        )
    }
}

/// Why a checkpoint cannot be written or resumed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CheckpointError {
    /// A file operation failed.
    #[error("{path}: {reason}")]
    Io {
        /// The file.
        path: String,
        /// What went wrong.
        reason: String,
    },
    /// The partial file belongs to another run.
    #[error("{path}: written by another run ({found}); this run is {expected}: remove the directory or run without --resume")]
    Mismatch {
        /// The partial file.
        path: String,
        /// Its header, described.
        found: String,
        /// This run's, described.
        expected: String,
    },
    /// The partial file is not one.
    #[error("{path}: line {line}: {reason}")]
    Malformed {
        /// The partial file.
        path: String,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        reason: String,
    },
}

fn io(path: &Path, e: impl std::fmt::Display) -> CheckpointError {
    CheckpointError::Io {
        path: path.display().to_string(),
        reason: e.to_string(),
    }
}

/// The path of the partial file of `name` in `dir`.
pub fn partial_path(dir: &Path, name: &str) -> PathBuf {
    dir.join(format!("{name}.partial"))
}

/// An open partial file, appended to from any thread.
#[derive(Debug)]
pub struct Partial {
    path: PathBuf,
    file: Mutex<File>,
    error: Mutex<Option<CheckpointError>>,
}

impl Partial {
    /// Append finished lines (each without its newline) in one write. A failure is kept (see
    /// [`Partial::error`]) rather than stopping the computation.
    pub fn append(&self, lines: &[String]) {
        let mut text = String::new();
        for l in lines {
            text.push_str(l);
            text.push('\n');
        }
        let res = match self.file.lock() {
            Ok(mut f) => f.write_all(text.as_bytes()).map_err(|e| io(&self.path, e)),
            Err(_) => Err(io(&self.path, "lock poisoned")),
        };
        if let Err(e) = res {
            if let Ok(mut slot) = self.error.lock() {
                slot.get_or_insert(e);
            }
        }
    }

    /// The first write failure, if any.
    pub fn error(&self) -> Option<CheckpointError> {
        self.error.lock().ok().and_then(|e| e.clone())
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// Start a run of `name` in `dir` afresh: remove what an earlier run left there (`stale`: the
/// final outputs of this kind, and its partial file), write the `INCOMPLETE` marker and the
/// partial file's header.
pub fn start(
    dir: &Path,
    name: &str,
    header: &Header,
    stale: &[&str],
) -> Result<Partial, CheckpointError> {
    std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
    for f in stale {
        remove_if_present(&dir.join(f))?;
    }
    write_marker(dir, header)?;
    let path = partial_path(dir, name);
    let mut file = File::create(&path).map_err(|e| io(&path, e))?;
    let line = serde_json::to_string(header).map_err(|e| io(&path, e))?;
    file.write_all(format!("{line}\n").as_bytes())
        .map_err(|e| io(&path, e))?;
    Ok(Partial {
        path,
        file: Mutex::new(file),
        error: Mutex::new(None),
    })
}

/// Resume a run of `name` in `dir`: check the partial file's header against `header`, drop a
/// torn last line, and return the file (open for appending) with its finished lines. `None` if
/// there is no partial file.
pub fn resume(
    dir: &Path,
    name: &str,
    header: &Header,
) -> Result<Option<(Partial, Vec<String>)>, CheckpointError> {
    let path = partial_path(dir, name);
    if !path.exists() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(&path).map_err(|e| io(&path, e))?;
    let complete = match text.rfind('\n') {
        Some(k) => &text[..=k],
        None => "",
    };
    let mut lines = complete.lines();
    let found: Header = lines
        .next()
        .ok_or_else(|| CheckpointError::Malformed {
            path: path.display().to_string(),
            line: 1,
            reason: "no header".into(),
        })
        .and_then(|l| {
            serde_json::from_str(l).map_err(|e| CheckpointError::Malformed {
                path: path.display().to_string(),
                line: 1,
                reason: format!("not a partial-file header: {e}"),
            })
        })?;
    if !found.same_run(header) {
        return Err(CheckpointError::Mismatch {
            path: path.display().to_string(),
            found: found.describe(),
            expected: header.describe(),
        });
    }
    let done: Vec<String> = lines.map(str::to_string).collect();
    write_marker(dir, header)?;
    let file = OpenOptions::new()
        .write(true)
        .open(&path)
        .map_err(|e| io(&path, e))?;
    // Cut a torn last line, then append after what is kept.
    file.set_len(complete.len() as u64)
        .map_err(|e| io(&path, e))?;
    drop(file);
    let file = OpenOptions::new()
        .append(true)
        .open(&path)
        .map_err(|e| io(&path, e))?;
    Ok(Some((
        Partial {
            path,
            file: Mutex::new(file),
            error: Mutex::new(None),
        },
        done,
    )))
}

/// The run is complete and its final outputs are written: remove the marker and the partial.
pub fn finish(dir: &Path, name: &str) -> Result<(), CheckpointError> {
    remove_if_present(&dir.join(INCOMPLETE))?;
    remove_if_present(&partial_path(dir, name))
}

/// Whether `dir` holds an unfinished run (its `INCOMPLETE` marker).
pub fn is_incomplete(dir: &Path) -> bool {
    dir.join(INCOMPLETE).exists()
}

fn write_marker(dir: &Path, header: &Header) -> Result<(), CheckpointError> {
    let path = dir.join(INCOMPLETE);
    let text = format!(
        "This directory holds an unfinished {} run ({}), or one that was killed.\n\
         Its finished points are in {}.partial; continue it with the same command and --resume.\n\
         command: {}\n",
        header.kind,
        header.describe(),
        header.kind,
        header.command
    );
    std::fs::write(&path, text).map_err(|e| io(&path, e))
}

fn remove_if_present(path: &Path) -> Result<(), CheckpointError> {
    match std::fs::remove_file(path) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(io(path, e)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gait_search::checkpoint::fingerprint;

    #[test]
    fn resume_keeps_whole_lines_and_refuses_other_runs() {
        let dir = std::env::temp_dir().join(format!("biped-checkpoint-{}", std::process::id()));
        let prov = Provenance {
            kind: "basin".into(),
            spec: fingerprint("x"),
            title: String::new(),
        };
        let h = Header::new(&prov, None, 3, "test");
        let p = start(&dir, "basin", &h, &["basin.csv"]).unwrap();
        assert!(is_incomplete(&dir));
        p.append(&["0,a".into(), "1,b".into()]);
        drop(p);
        // A torn last line.
        let path = partial_path(&dir, "basin");
        let mut f = OpenOptions::new().append(true).open(&path).unwrap();
        f.write_all(b"2,c-torn").unwrap();
        drop(f);
        let (p, done) = resume(&dir, "basin", &h).unwrap().unwrap();
        assert_eq!(done, vec!["0,a".to_string(), "1,b".to_string()]);
        p.append(&["2,c".into()]);
        drop(p);
        let (_, done) = resume(&dir, "basin", &h).unwrap().unwrap();
        assert_eq!(done.len(), 3);
        assert_eq!(done[2], "2,c");
        let other = Header::new(&prov, Some(Shard { k: 1, n: 2 }), 2, "test");
        assert!(matches!(
            resume(&dir, "basin", &other),
            Err(CheckpointError::Mismatch { .. })
        ));
        finish(&dir, "basin").unwrap();
        assert!(!is_incomplete(&dir));
        assert!(resume(&dir, "basin", &h).unwrap().is_none());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
