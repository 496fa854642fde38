//! Checks of flags at the edge: clap value parsers (clap names the flag and the value in its
//! message, the reason is ours) and checks of output paths before any work starts.

use std::path::Path;

use crate::UserError;

fn number(s: &str) -> Result<f64, String> {
    s.trim()
        .parse::<f64>()
        .map_err(|_| "not a number".to_string())
}

/// A finite number.
pub fn finite(s: &str) -> Result<f64, String> {
    let v = number(s)?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err("must be finite".into())
    }
}

/// A positive finite number.
pub fn positive(s: &str) -> Result<f64, String> {
    let v = finite(s)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err("must be positive".into())
    }
}

/// A non-negative finite number.
pub fn non_negative(s: &str) -> Result<f64, String> {
    let v = finite(s)?;
    if v >= 0.0 {
        Ok(v)
    } else {
        Err("must not be negative".into())
    }
}

/// A coordinate of a section state: finite and at most `contact_phases::MAX_STATE_VALUE` in
/// magnitude.
pub fn state_value(s: &str) -> Result<f64, String> {
    let v = finite(s)?;
    let max = contact_phases::MAX_STATE_VALUE;
    if v.abs() > max {
        Err(format!("over {max:e} in magnitude: no walker's state"))
    } else {
        Ok(v)
    }
}

fn integer(s: &str) -> Result<usize, String> {
    let t = s.trim();
    if t.starts_with('-') {
        return Err("must not be negative".into());
    }
    t.parse::<usize>()
        .map_err(|_| "not a whole number".to_string())
}

/// A count of at least 1.
pub fn count(s: &str) -> Result<usize, String> {
    let n = integer(s)?;
    if n == 0 {
        Err("must be at least 1".into())
    } else {
        Ok(n)
    }
}

/// A count that may be 0.
pub fn count0(s: &str) -> Result<usize, String> {
    integer(s)
}

/// `n`, unless it is over `max`.
fn at_most(n: usize, max: usize) -> Result<usize, String> {
    if n > max {
        Err(format!("must be at most {max}"))
    } else {
        Ok(n)
    }
}

/// Steps or evaluations: 1 ..= 10000.
pub fn steps(s: &str) -> Result<usize, String> {
    at_most(count(s)?, 10_000)
}

/// Steps that may be none: 0 ..= 10000.
pub fn steps0(s: &str) -> Result<usize, String> {
    at_most(count0(s)?, 10_000)
}

/// Points of a branch: 1 ..= 100000.
pub fn branch_points(s: &str) -> Result<usize, String> {
    at_most(count(s)?, 100_000)
}

/// Largest number of grid points along one axis (basin, atlas, sweep, reproduce).
pub const MAX_AXIS_POINTS: usize = 1000;

/// Grid points along one axis: 1 ..= [`MAX_AXIS_POINTS`].
pub fn axis_points(s: &str) -> Result<usize, String> {
    let n = count(s)?;
    if n > MAX_AXIS_POINTS {
        Err(format!("must be at most {MAX_AXIS_POINTS}"))
    } else {
        Ok(n)
    }
}

/// An integrator tolerance that f64 can deliver (see `contact_phases::MIN_TOL`).
pub fn integrator_tol(s: &str) -> Result<f64, String> {
    let v = number(s)?;
    match contact_phases::tolerance_problem(v) {
        None => Ok(v),
        Some(reason) => Err(reason),
    }
}

/// Newton's tolerance on `|P(z) - z|`: a residual of section coordinates of order 1, so at
/// least a few ulps of 1 and at most 1e-3 (over that, any guess "converges").
pub fn newton_tol(s: &str) -> Result<f64, String> {
    let v = number(s)?;
    if !(v.is_finite() && v > 0.0) {
        Err("must be positive and finite".into())
    } else if v < 1e-15 {
        Err("must be at least 1e-15: f64 cannot resolve a smaller residual".into())
    } else if v > 1e-3 {
        Err("must be at most 1e-3: a coarser tolerance accepts any guess as a fixed point".into())
    } else {
        Ok(v)
    }
}

/// The basin's convergence distance (max norm of section coordinates): 1e-12 ..= 0.1.
pub fn conv_tol(s: &str) -> Result<f64, String> {
    let v = number(s)?;
    if !(v.is_finite() && v > 0.0) {
        Err("must be positive and finite".into())
    } else if v < 1e-12 {
        Err("must be at least 1e-12: the basin's integration is not that precise".into())
    } else if v > 0.1 {
        Err("must be at most 0.1: a coarser distance counts points far from z* as converged".into())
    } else {
        Ok(v)
    }
}

/// The largest `--threads`: four per core.
pub fn max_threads() -> usize {
    4 * std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Worker threads: 1 ..= [`max_threads`].
pub fn threads(s: &str) -> Result<usize, String> {
    let n = count(s)?;
    let max = max_threads();
    if n > max {
        Err(format!(
            "must be at most {max} (4 per core on this machine)"
        ))
    } else {
        Ok(n)
    }
}

/// An output directory, checked before any work: created if missing, and a directory.
pub fn out_dir(flag: &str, dir: &Path) -> Result<(), UserError> {
    if dir.exists() && !dir.is_dir() {
        return Err(UserError(format!(
            "{flag} {}: exists and is not a directory",
            dir.display()
        )));
    }
    std::fs::create_dir_all(dir)
        .map_err(|e| UserError(format!("{flag} {}: cannot create: {e}", dir.display())))
}

/// An output file, checked before any work: its directory exists or can be made, it is not a
/// directory, and it can be opened for writing (a file made only to check is removed again).
pub fn out_file(flag: &str, path: &Path) -> Result<(), UserError> {
    let bad = |why: String| UserError(format!("{flag} {}: {why}", path.display()));
    if path.is_dir() {
        return Err(bad("is a directory".into()));
    }
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        if dir.exists() && !dir.is_dir() {
            return Err(bad(format!("{} is not a directory", dir.display())));
        }
        std::fs::create_dir_all(dir)
            .map_err(|e| bad(format!("cannot create its directory: {e}")))?;
    }
    let existed = path.exists();
    std::fs::OpenOptions::new()
        .append(true)
        .create(true)
        .open(path)
        .map_err(|e| bad(format!("cannot write: {e}")))?;
    if !existed {
        let _ = std::fs::remove_file(path);
    }
    Ok(())
}
