//! `biped atlas` and `biped sweep`: the gait found at each point of a grid over one or two
//! configuration fields (shardable, resumable).

use std::path::PathBuf;

use clap::Args;
use contact_phases::WalkerConfig;
use gait_search::atlas::{compute_atlas_resuming, Atlas, AtlasPoint, AtlasSpec, Axis};
use gait_search::checkpoint::{fingerprint, Provenance};

use crate::checkpoint::Header;
use gait_search::grid::linspace;
use gait_search::params::Tie;
use gait_search::MapFactory;

use crate::grid_cmd::{
    checked_ties, command_line, finish_checkpoint, open_checkpoint, parse_partial, range, shard,
    summarize_atlas, StopHook,
};
use crate::plot::atlas_picture;
use crate::progress::progress_bar;
use crate::walker_args::{field_config, newton_options, set_threads, user, FieldMap, WalkerArgs};
use crate::{check, grid_io, UserError};

/// Arguments of `biped atlas` and `biped sweep`.
#[derive(Args, Debug)]
pub struct AtlasArgs {
    #[command(flatten)]
    walker: WalkerArgs,
    /// First axis: PATH=LO:HI:N (default ankle.k_a=10:110:11).
    #[arg(long, allow_hyphen_values = true)]
    a: Option<String>,
    /// Second axis: PATH=LO:HI:N (default ankle.k_b=10:110:11; `none` for a sweep).
    #[arg(long, allow_hyphen_values = true)]
    b: Option<String>,
    /// A tie applied at every point, e.g. "ankle.k_b = 1.8 * ankle.k_a" (repeatable).
    #[arg(long)]
    tie: Vec<String>,
    /// Steps simulated for the last seed (at most 10000).
    #[arg(long, default_value_t = 10, value_parser = check::steps0)]
    settle: usize,
    /// Only this slice of the rows: K/N.
    #[arg(long)]
    shard: Option<String>,
    /// Continue the run checkpointed in `--out` (`atlas.partial` or `sweep.partial`, same
    /// command): compute only the missing rows.
    #[arg(long)]
    resume: bool,
    /// Follow the configuration's gait over the grid instead: from the node nearest its own
    /// values, each node by Newton from a solved neighbour's fixed point, the nodes the
    /// branch does not reach marked so (`gait_search::branch_atlas`; two axes; not sharded
    /// or resumed).
    #[arg(long, conflicts_with_all = ["shard", "resume"])]
    branch: bool,
    /// Output directory.
    #[arg(long, default_value = "out/atlas")]
    out: PathBuf,
    /// Print a JSON summary.
    #[arg(long)]
    json: bool,
}

pub(crate) fn axis_arg(flag: &str, text: &str) -> Result<Axis, UserError> {
    let (path, r) = text
        .split_once('=')
        .ok_or_else(|| UserError(format!("{flag} `{text}`: expected PATH=LO:HI:N")))?;
    let (lo, hi, n) = range(r, &format!("{flag} {}", path.trim()))?;
    Ok(Axis {
        path: path.trim().to_string(),
        values: linspace(lo, hi, n),
    })
}

/// Every value of each axis (the other axis at its first value), with the ties, must give a
/// valid configuration: refused before any work, naming the axis and the value.
pub(crate) fn check_axes(
    cfg: &WalkerConfig,
    axes: &[(&str, &Axis)],
    ties: &[Tie],
) -> Result<(), UserError> {
    let key = |p: &str| gait_search::params::canonical(p);
    for (flag, a) in axes {
        gait_search::params::get(cfg, &a.path)
            .map_err(|e| UserError(format!("{flag} {}: {e}", a.path)))?;
    }
    if axes.len() == 2 && key(&axes[0].1.path) == key(&axes[1].1.path) {
        return Err(UserError(format!(
            "--a {} and --b {}: the same field on both axes",
            axes[0].1.path, axes[1].1.path
        )));
    }
    let with_ties = if ties.is_empty() {
        ""
    } else {
        " (with the ties)"
    };
    let try_point = |values: &[(usize, f64)]| -> Result<(), UserError> {
        let set: Vec<(String, f64)> = values
            .iter()
            .map(|&(k, v)| (axes[k].1.path.clone(), v))
            .collect();
        let mut c = cfg.clone();
        gait_search::params::set_with_ties(&mut c, &set, ties).map_err(|e| {
            let (k, v) = values[0];
            let at = values
                .get(1)
                .map(|&(j, o)| format!(" at {}={o:?}", axes[j].1.path))
                .unwrap_or_default();
            UserError(format!(
                "{} {}={v:?}{at}: not a valid configuration{with_ties}: {e}",
                axes[k].0, axes[k].1.path
            ))
        })
    };
    if axes.len() == 2 {
        let (a, b) = (&axes[0].1.values, &axes[1].1.values);
        if a.len() * b.len() <= 100_000 {
            // Every grid point (a few seconds at most).
            for &va in a {
                for &vb in b {
                    try_point(&[(0, va), (1, vb)])?;
                }
            }
        } else {
            // Every value of each axis, with the other at its first value.
            for &va in a {
                try_point(&[(0, va), (1, b[0])])?;
            }
            for &vb in b {
                try_point(&[(1, vb), (0, a[0])])?;
            }
        }
    } else {
        for &v in &axes[0].1.values {
            try_point(&[(0, v)])?;
        }
    }
    Ok(())
}

pub(crate) fn run_atlas(
    args: &AtlasArgs,
    axes: Vec<Axis>,
    name: &str,
) -> Result<String, UserError> {
    set_threads(args.walker.threads)?;
    let (cfg, label, map) = field_config(&args.walker)?;
    match map {
        FieldMap::Walker(o) => run_atlas_with(args, axes, name, cfg, label, o),
        FieldMap::Compass(o) => run_atlas_with(args, axes, name, cfg, label, o),
    }
}

pub(crate) fn run_atlas_with<F: MapFactory + std::fmt::Debug>(
    args: &AtlasArgs,
    axes: Vec<Axis>,
    name: &str,
    cfg: WalkerConfig,
    label: String,
    map: F,
) -> Result<String, UserError> {
    let sh = shard(&args.shard)?;
    check::out_dir("--out", &args.out)?;
    let mut base = cfg;
    if let Some(g) = &args.walker.guess {
        base.start.z = g.clone();
    }
    let flags = ["--a", "--b"];
    let varied: Vec<(&str, &str)> = axes
        .iter()
        .zip(flags)
        .map(|(a, f)| (f, a.path.as_str()))
        .collect();
    let ties = checked_ties(&args.tie, &base, &varied)?;
    let named: Vec<(&str, &Axis)> = axes.iter().zip(flags).map(|(a, f)| (f, a)).collect();
    check_axes(&base, &named, &ties)?;
    let spec = AtlasSpec {
        axes,
        ties,
        newton: newton_options(&args.walker),
        map,
        settle_steps: args.settle,
    };
    gait_search::atlas::check_atlas(&base, &spec).map_err(user)?;
    if args.branch {
        return branch_run(args, name, base, label, &spec);
    }
    let rows = spec.axes[0].values.len();
    let cols = spec.axes.get(1).map_or(1, |a| a.values.len());
    let total = (0..rows).filter(|&i| sh.is_none_or(|s| s.owns(i))).count() * cols;
    // The run's identity: the base configuration (with --guess), axes, ties, options.
    let prov = Provenance {
        kind: name.into(),
        spec: fingerprint(&format!("{name}\n{base:?}\n{spec:?}")),
        title: label.clone(),
    };
    let header = Header::new(&prov, sh, total, &command_line());
    let Some((partial, lines)) = open_checkpoint(&args.out, name, &header, args.resume)? else {
        let a: Atlas = grid_io::read(&args.out, name)?;
        return summarize_atlas(&a, &args.out, name, args.json);
    };
    let done = parse_partial(&partial, &lines, grid_io::parse_atlas_row)?;
    let pb = progress_bar(total.saturating_sub(done.len()), name);
    let tick = |k: usize| {
        if let Some(p) = &pb {
            p.set_position(k as u64);
        }
    };
    let stop = StopHook::from_env();
    let record = |row: &[AtlasPoint]| {
        let lines: Vec<String> = row.iter().map(grid_io::atlas_row).collect();
        stop.append(&partial, &lines);
    };
    let mut atlas = compute_atlas_resuming(&base, &spec, sh, done, &record, &tick).map_err(user)?;
    if let Some(p) = pb {
        p.finish_and_clear();
    }
    atlas.provenance = Some(prov);
    grid_io::write(&atlas, &args.out, name)?;
    if atlas.shard.is_none() {
        atlas_picture(&atlas, &args.out.join(name), &label)?;
    }
    finish_checkpoint(&args.out, name, &partial)?;
    summarize_atlas(&atlas, &args.out, name, args.json)
}

/// `--branch`: the configuration's gait followed over the grid (no checkpoint: a wave's
/// nodes depend on the waves before it).
fn branch_run<F: MapFactory + std::fmt::Debug>(
    args: &AtlasArgs,
    name: &str,
    base: WalkerConfig,
    label: String,
    spec: &AtlasSpec<F>,
) -> Result<String, UserError> {
    if spec.axes.len() != 2 {
        return Err(UserError(
            "--branch follows a gait over two axes: give --a and --b".into(),
        ));
    }
    let total = spec.axes[0].values.len() * spec.axes[1].values.len();
    let pb = progress_bar(total, name);
    let tick = |k: usize| {
        if let Some(p) = &pb {
            p.set_position(k as u64);
        }
    };
    let start = base.start.z.clone();
    let mut atlas =
        gait_search::branch_atlas::branch_atlas(&base, &start, spec, &tick).map_err(user)?;
    if let Some(p) = pb {
        p.finish_and_clear();
    }
    atlas.provenance = Some(Provenance {
        kind: name.into(),
        spec: fingerprint(&format!("{name} branch\n{base:?}\n{spec:?}")),
        title: label.clone(),
    });
    grid_io::write(&atlas, &args.out, name)?;
    atlas_picture(
        &atlas,
        &args.out.join(name),
        &format!("{label}: its branch"),
    )?;
    summarize_atlas(&atlas, &args.out, name, args.json)
}

/// `biped atlas`.
pub fn atlas(args: &AtlasArgs) -> Result<String, UserError> {
    let a = axis_arg("--a", args.a.as_deref().unwrap_or("ankle.k_a=10:110:11"))?;
    let mut axes = vec![a];
    match args.b.as_deref() {
        Some("none") => {}
        b => axes.push(axis_arg("--b", b.unwrap_or("ankle.k_b=10:110:11"))?),
    }
    run_atlas(args, axes, "atlas")
}

/// `biped sweep`: one axis, every value on its own.
pub fn sweep(args: &AtlasArgs) -> Result<String, UserError> {
    if let Some(b) = &args.b {
        return Err(UserError(format!(
            "--b {b}: sweep varies one axis (--a); use atlas for two"
        )));
    }
    let a = axis_arg("--a", args.a.as_deref().unwrap_or("ankle.k_a=10:70:13"))?;
    run_atlas(args, vec![a], "sweep")
}
