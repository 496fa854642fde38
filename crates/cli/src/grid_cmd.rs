//! What the commands over configuration fields and grids share: ranges, shards and ties from
//! flags, the summaries of grid results, and the checkpoint of a grid run (`<kind>.partial`,
//! `--resume`, the test stop hook).

use std::path::Path;

use contact_phases::WalkerConfig;
use gait_search::atlas::Atlas;
use gait_search::basin::Basin;
use gait_search::checkpoint::Provenance;

use crate::checkpoint::{self, Header, Partial};
use gait_search::grid::Shard;
use gait_search::params::Tie;
use serde_json::json;

use crate::walker_args::user;
use crate::{check, wln, UserError};

pub(crate) fn range(text: &str, what: &str) -> Result<(f64, f64, usize), UserError> {
    // "lo:hi:n" or "lo:hi"
    let parts: Vec<&str> = text.split(':').collect();
    let bad = |why: &str| UserError(format!("{what} `{text}`: {why}"));
    if parts.len() < 2 || parts.len() > 3 {
        return Err(bad("expected LO:HI[:N]"));
    }
    let lo = check::finite(parts[0]).map_err(|e| bad(&format!("LO: {e}")))?;
    let hi = check::finite(parts[1]).map_err(|e| bad(&format!("HI: {e}")))?;
    let n: usize = match parts.get(2) {
        Some(s) => check::axis_points(s).map_err(|e| bad(&format!("N: {e}")))?,
        None => 11,
    };
    if hi < lo {
        return Err(bad("HI is below LO"));
    }
    if n > 1 && hi == lo {
        return Err(bad("HI equals LO: N points of one value"));
    }
    Ok((lo, hi, n))
}

pub(crate) fn shard(text: &Option<String>) -> Result<Option<Shard>, UserError> {
    text.as_deref()
        .map(Shard::parse)
        .transpose()
        .map_err(|e| UserError(format!("--shard: {e}")))
}

pub(crate) fn command_line() -> String {
    std::env::args().collect::<Vec<_>>().join(" ")
}

/// The checkpoint of a grid run in `out`. Without `resume`: a fresh start (stale outputs of
/// this kind removed, the `INCOMPLETE` marker and the partial file's header written). With
/// `resume`: the partial file if its header is this run's (refused otherwise), or `None` if
/// `out` holds this very run finished (its `<name>.json` has this provenance and shard), or a
/// fresh start if `out` holds neither; a finished run of another specification is refused.
pub(crate) fn open_checkpoint(
    out: &Path,
    name: &str,
    header: &Header,
    resume: bool,
) -> Result<Option<(Partial, Vec<String>)>, UserError> {
    let stale: Vec<String> = ["csv", "json", "png", "svg"]
        .iter()
        .map(|e| format!("{name}.{e}"))
        .collect();
    let stale: Vec<&str> = stale.iter().map(String::as_str).collect();
    if resume {
        if let Some(found) = checkpoint::resume(out, name, header).map_err(user)? {
            return Ok(Some(found));
        }
        let json = out.join(format!("{name}.json"));
        if json.exists() {
            #[derive(serde::Deserialize)]
            struct Finished {
                #[serde(default)]
                provenance: Option<Provenance>,
                #[serde(default)]
                shard: Option<Shard>,
            }
            let text = std::fs::read_to_string(&json)
                .map_err(|e| UserError(format!("{}: {e}", json.display())))?;
            let f: Finished = serde_json::from_str(&text)
                .map_err(|e| UserError(format!("{}: {e}", json.display())))?;
            let same = f.provenance.as_ref().is_some_and(|p| p.spec == header.spec)
                && f.shard.map(|s| s.to_string()) == header.shard;
            if same && !checkpoint::is_incomplete(out) {
                return Ok(None);
            }
            return Err(UserError(format!(
                "--resume: {} holds a finished {name} of another run (spec {}, shard {}), \
                 not this one (spec {}, shard {}); remove it or run without --resume",
                out.display(),
                f.provenance.map_or("unknown".into(), |p| p.spec),
                f.shard.map_or("none".into(), |s| s.to_string()),
                header.spec,
                header.shard.as_deref().unwrap_or("none")
            )));
        }
    }
    let old = checkpoint::partial_path(out, name);
    if !resume && old.exists() {
        eprintln!(
            "note: {} (an unfinished earlier run) is discarded: this run starts afresh \
             (--resume continues a run)",
            old.display()
        );
    }
    let p = checkpoint::start(out, name, header, &stale).map_err(user)?;
    Ok(Some((p, Vec::new())))
}

/// The finished points of a partial file.
pub(crate) fn parse_partial<T>(
    partial: &Partial,
    lines: &[String],
    parse: impl Fn(&str) -> Result<T, String>,
) -> Result<Vec<T>, UserError> {
    lines
        .iter()
        .enumerate()
        .map(|(k, l)| {
            parse(l).map_err(|e| {
                UserError(format!(
                    "{}: line {}: {e}; remove it or run without --resume",
                    partial.path().display(),
                    k + 2
                ))
            })
        })
        .collect()
}

/// The final outputs are written: drop the marker and the partial file; report a checkpoint
/// that could not be written (the result itself is complete).
pub(crate) fn finish_checkpoint(
    out: &Path,
    name: &str,
    partial: &Partial,
) -> Result<(), UserError> {
    if let Some(e) = partial.error() {
        eprintln!("warning: the checkpoint could not be written ({e}); the result is complete");
    }
    checkpoint::finish(out, name).map_err(user)
}

/// A test hook standing in for a kill: with `BIPED_CHECKPOINT_STOP_AFTER=N` in the
/// environment, a grid run exits (status 3) as soon as N points are in its partial file, and
/// no thread appends after that (the append, the count and the exit are under one lock:
/// otherwise another thread's row could land between the last counted append and the exit).
pub(crate) struct StopHook {
    after: Option<usize>,
    written: std::sync::Mutex<usize>,
}

impl StopHook {
    pub(crate) fn from_env() -> Self {
        StopHook {
            after: std::env::var("BIPED_CHECKPOINT_STOP_AFTER")
                .ok()
                .and_then(|v| v.parse().ok()),
            written: std::sync::Mutex::new(0),
        }
    }

    /// Append finished points' `lines` to the partial file, and stop if the hook says so.
    pub(crate) fn append(&self, partial: &Partial, lines: &[String]) {
        let Some(after) = self.after else {
            partial.append(lines);
            return;
        };
        let mut written = match self.written.lock() {
            Ok(w) => w,
            Err(poisoned) => poisoned.into_inner(),
        };
        partial.append(lines);
        *written += lines.len();
        if *written >= after {
            eprintln!(
                "BIPED_CHECKPOINT_STOP_AFTER={after}: stopping after {} points",
                *written
            );
            std::process::exit(3);
        }
    }
}

pub(crate) fn summarize_basin(b: &Basin, out: &Path, json: bool) -> Result<String, UserError> {
    let tally = b.tally();
    if json {
        return Ok(format!(
            "{}\n",
            json!({
                "z_star": b.z_star,
                "names": b.names,
                "axes": [b.names[b.spec.axes[0]], b.names[b.spec.axes[1]]],
                "points": b.cells.len(),
                "converged_fraction": b.converged_fraction(),
                "tally": tally.iter().map(|(k, n)| json!({"class": k, "count": n})).collect::<Vec<_>>(),
                "shard": b.shard.map(|s| s.to_string()),
                "out": out.display().to_string(),
            })
        ));
    }
    let mut s = String::new();
    wln!(
        s,
        "basin of z* = {:?} over {} x {} ({} points{})",
        b.z_star,
        b.names[b.spec.axes[0]],
        b.names[b.spec.axes[1]],
        b.cells.len(),
        b.shard.map(|s| format!(", shard {s}")).unwrap_or_default()
    );
    wln!(s, "converged fraction: {:.4}", b.converged_fraction());
    for (k, n) in tally {
        wln!(s, "  {k:<16} {n}");
    }
    wln!(s, "wrote {}", out.display());
    Ok(s)
}

pub(crate) fn summarize_atlas(
    a: &Atlas,
    out: &Path,
    name: &str,
    json: bool,
) -> Result<String, UserError> {
    let mut counts: Vec<(String, usize, usize)> = Vec::new();
    for p in &a.points {
        match counts.iter_mut().find(|(g, _, _)| *g == p.gait) {
            Some(e) => {
                e.1 += 1;
                e.2 += p.stable as usize;
            }
            None => counts.push((p.gait.clone(), 1, p.stable as usize)),
        }
    }
    counts.sort();
    if json {
        return Ok(format!(
            "{}\n",
            json!({
                "kind": name,
                "axes": a.axes.iter().map(|x| &x.path).collect::<Vec<_>>(),
                "points": a.points.len(),
                "found": a.points.iter().filter(|p| p.found).count(),
                "gaits": counts.iter().map(|(g, n, s)| json!({"gait": g, "points": n, "stable": s})).collect::<Vec<_>>(),
                "shard": a.shard.map(|s| s.to_string()),
                "out": out.display().to_string(),
            })
        ));
    }
    let mut s = String::new();
    wln!(
        s,
        "{name} over {} ({} points{})",
        a.axes
            .iter()
            .map(|x| x.path.clone())
            .collect::<Vec<_>>()
            .join(" x "),
        a.points.len(),
        a.shard.map(|s| format!(", shard {s}")).unwrap_or_default()
    );
    for (g, n, st) in &counts {
        wln!(s, "  gait {g:<6} {n:>5} points, {st} stable");
    }
    wln!(s, "wrote {}", out.display());
    Ok(s)
}

/// The ties, parsed and checked against a configuration: every field exists, no tie sets a
/// field twice or one of the `varied` fields, and no chain of ties is circular.
pub(crate) fn checked_ties(
    texts: &[String],
    cfg: &WalkerConfig,
    varied: &[(&str, &str)],
) -> Result<Vec<Tie>, UserError> {
    let ties = texts
        .iter()
        .map(|t| Tie::parse(t).map_err(|e| UserError(format!("--tie: {e}"))))
        .collect::<Result<Vec<_>, _>>()?;
    let key = |p: &str| gait_search::params::canonical(p);
    for (tie, text) in ties.iter().zip(texts) {
        for field in [&tie.target, &tie.source] {
            gait_search::params::get(cfg, field)
                .map_err(|e| UserError(format!("--tie `{text}`: {e}")))?;
        }
        if key(&tie.target) == key(&tie.source) {
            return Err(UserError(format!(
                "--tie `{text}`: circular: `{}` is tied to itself",
                tie.target
            )));
        }
        for (flag, path) in varied {
            if key(&tie.target) == key(path) {
                return Err(UserError(format!(
                    "--tie `{text}`: sets `{path}`, which {flag} varies"
                )));
            }
        }
    }
    for (i, t) in ties.iter().enumerate() {
        if let Some(j) = ties[..i]
            .iter()
            .position(|u| key(&u.target) == key(&t.target))
        {
            return Err(UserError(format!(
                "--tie `{}` and --tie `{}`: both set `{}`",
                texts[j], texts[i], t.target
            )));
        }
    }
    // A cycle: following target -> source from a tie comes back to its target.
    for (t, text) in ties.iter().zip(texts) {
        let mut cur = key(&t.source);
        for _ in 0..=ties.len() {
            if cur == key(&t.target) {
                return Err(UserError(format!(
                    "--tie `{text}`: circular: `{}` depends on itself through the ties",
                    t.target
                )));
            }
            match ties.iter().find(|u| key(&u.target) == cur) {
                Some(u) => cur = key(&u.source),
                None => break,
            }
        }
    }
    Ok(ties)
}
