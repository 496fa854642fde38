//! `biped basin`: a basin-of-attraction slice around a fixed point (shardable, resumable).

use std::path::PathBuf;

use clap::Args;
use gait_search::basin::{compute_basin_resuming, Basin, BasinSpec, Cell};
use gait_search::checkpoint::{fingerprint, Provenance};

use crate::checkpoint::Header;
use gait_search::{find_fixed_point, SectionMap, SimplestWalker, WalkerMap};

use crate::grid_cmd::{
    command_line, finish_checkpoint, open_checkpoint, parse_partial, range, shard, summarize_basin,
    StopHook,
};
use crate::plot::basin_picture;
use crate::progress::progress_bar;
use crate::walker_args::{
    map_options, newton_options, subject, subject_text, user, Subject, WalkerArgs,
};
use crate::{check, grid_io, UserError};

/// Arguments of `biped basin`.
#[derive(Args, Debug)]
pub struct BasinArgs {
    #[command(flatten)]
    walker: WalkerArgs,
    /// The two section coordinates varied, by name or index (default: the first angle and its
    /// rate, e.g. theta1,dtheta1).
    #[arg(long, value_delimiter = ',')]
    axes: Option<Vec<String>>,
    /// Range of the first axis, LO:HI:N (default: z* -/+ 0.05, 21 points).
    #[arg(long, allow_hyphen_values = true)]
    x: Option<String>,
    /// Range of the second axis, LO:HI:N (default: z* -/+ 0.5, 21 points).
    #[arg(long, allow_hyphen_values = true)]
    y: Option<String>,
    /// Steps iterated from each grid point (1 ..= 10000).
    #[arg(long, default_value_t = 15, value_parser = check::steps)]
    steps: usize,
    /// Converged: back within this distance of z* (max norm), 1e-12 ..= 0.1.
    #[arg(long, default_value_t = 1e-4, value_parser = check::conv_tol)]
    conv_tol: f64,
    /// Integrator tolerance of the basin's iterations (coarser than Newton's), 1e-14 ..= 1e-2.
    #[arg(long, default_value = "1e-9", value_parser = check::integrator_tol)]
    basin_rtol: f64,
    /// Only this slice of the grid: K/N.
    #[arg(long)]
    shard: Option<String>,
    /// Continue the run checkpointed in `--out` (`basin.partial`, same command): compute only
    /// the missing points.
    #[arg(long)]
    resume: bool,
    /// Output directory.
    #[arg(long, default_value = "out/basin")]
    out: PathBuf,
    /// Print a JSON summary.
    #[arg(long)]
    json: bool,
}

/// `biped basin`.
pub fn basin(args: &BasinArgs) -> Result<String, UserError> {
    let s = subject(&args.walker)?;
    // Everything that can be checked before the fixed point is searched.
    let x = args.x.as_deref().map(|t| range(t, "--x")).transpose()?;
    let y = args.y.as_deref().map(|t| range(t, "--y")).transpose()?;
    if let Some(v) = &args.axes {
        if v.len() != 2 {
            return Err(UserError(format!(
                "--axes {}: takes two coordinates",
                v.join(",")
            )));
        }
    }
    shard(&args.shard)?;
    check::out_dir("--out", &args.out)?;
    let fp = find_fixed_point(
        s.map(),
        &s.guess(&args.walker)?,
        &newton_options(&args.walker),
    )
    .map_err(|e| UserError(format!("no fixed point to take the basin of: {e}")))?;
    // Iterate with a coarser map than Newton's.
    let coarse: Subject = match &s {
        Subject::Simplest(_) => Subject::Simplest(
            SimplestWalker::with_options(
                args.walker.slope(),
                gait_search::SimplestOptions {
                    rtol: args.basin_rtol,
                    atol: args.basin_rtol,
                    ..Default::default()
                },
            )
            .map_err(user)?,
        ),
        Subject::Compass(m, l) => Subject::Compass(
            Box::new(
                (**m)
                    .clone()
                    .with_tolerances(args.basin_rtol, args.basin_rtol)
                    .map_err(user)?,
            ),
            l.clone(),
        ),
        Subject::Section(m, cfg, l) => Subject::Section(
            Box::new(SectionMap::new((**cfg).clone(), m.event(), args.basin_rtol).map_err(user)?),
            cfg.clone(),
            l.clone(),
        ),
        Subject::Walker(_, cfg, l) => {
            let mut o = map_options(&args.walker)?;
            o.rtol = Some(args.basin_rtol);
            o.atol = Some(args.basin_rtol);
            Subject::Walker(
                Box::new(WalkerMap::with_options((**cfg).clone(), o).map_err(user)?),
                cfg.clone(),
                l.clone(),
            )
        }
    };
    let names = s.map().names();
    let axis = |t: &str| -> Result<usize, UserError> {
        names
            .iter()
            .position(|n| n == t)
            .or_else(|| t.parse::<usize>().ok().filter(|&i| i < names.len()))
            .ok_or_else(|| UserError(format!("--axes: `{t}` is not one of {}", names.join(", "))))
    };
    let axes = match &args.axes {
        Some(v) if v.len() == 2 => {
            let a = [axis(&v[0])?, axis(&v[1])?];
            if a[0] == a[1] {
                return Err(UserError(format!(
                    "--axes {}: the same coordinate twice",
                    v.join(",")
                )));
            }
            a
        }
        Some(_) => return Err(UserError("--axes takes two coordinates".into())),
        // Default: the first angle and its rate (theta1, dtheta1 at the walker's section).
        None => {
            let d = names.len();
            if d >= 4 && d % 2 == 0 {
                [0, d / 2]
            } else {
                [0, 1]
            }
        }
    };
    let z = &fp.z;
    let (x0, x1, nx) = x.unwrap_or((z[axes[0]] - 0.05, z[axes[0]] + 0.05, 21));
    let (y0, y1, ny) = y.unwrap_or((z[axes[1]] - 0.5, z[axes[1]] + 0.5, 21));
    let spec = BasinSpec {
        axes,
        lo: [x0, y0],
        hi: [x1, y1],
        n: [nx, ny],
        max_steps: args.steps,
        tol: args.conv_tol,
    };
    let sh = shard(&args.shard)?;
    spec.validate(coarse.map().dim(), z).map_err(user)?;
    let total = (0..spec.len())
        .filter(|&i| sh.is_none_or(|s| s.owns(i)))
        .count();
    // The run's identity: the coarse map (walker, configuration, tolerances), z*, the grid.
    let prov = Provenance {
        kind: "basin".into(),
        spec: fingerprint(&format!(
            "basin\n{}\n{:?}\n{:?}",
            subject_text(&coarse),
            z,
            spec
        )),
        title: s.label(),
    };
    let header = Header::new(&prov, sh, total, &command_line());
    let Some((partial, lines)) = open_checkpoint(&args.out, "basin", &header, args.resume)? else {
        let b: Basin = grid_io::read(&args.out, "basin")?;
        return summarize_basin(&b, &args.out, args.json);
    };
    let done = parse_partial(&partial, &lines, grid_io::parse_basin_row)?;
    let pb = progress_bar(total.saturating_sub(done.len()), "basin");
    let tick = |k: usize| {
        if let Some(p) = &pb {
            p.set_position(k as u64);
        }
    };
    let stop = StopHook::from_env();
    let max_steps = spec.max_steps;
    let record = |c: &Cell| {
        stop.append(&partial, &[grid_io::basin_row(c, max_steps)]);
    };
    let mut b =
        compute_basin_resuming(coarse.map(), z, &spec, sh, done, &record, &tick).map_err(user)?;
    if let Some(p) = pb {
        p.finish_and_clear();
    }
    b.provenance = Some(prov);
    grid_io::write(&b, &args.out, "basin")?;
    if b.shard.is_none() {
        basin_picture(&b, &args.out.join("basin"), &s.label())?;
    }
    finish_checkpoint(&args.out, "basin", &partial)?;
    summarize_basin(&b, &args.out, args.json)
}
