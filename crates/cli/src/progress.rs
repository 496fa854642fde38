//! Progress of long computations on stderr: a spinner or bar on a terminal, plain lines
//! otherwise.

use std::io::IsTerminal;

use gait_search::StepMap;

/// Progress of a long computation on stderr: a spinner on a terminal, else a plain line at
/// most every second.
pub struct Progress {
    what: String,
    bar: Option<indicatif::ProgressBar>,
    last: std::sync::Mutex<Option<std::time::Instant>>,
}

impl Progress {
    /// Start reporting `what`.
    pub fn new(what: &str) -> Self {
        let bar = std::io::stderr().is_terminal().then(|| {
            let pb = indicatif::ProgressBar::new_spinner();
            pb.set_style(
                indicatif::ProgressStyle::with_template("{spinner} {msg} {elapsed}")
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_spinner()),
            );
            pb.set_message(what.to_string());
            pb.enable_steady_tick(std::time::Duration::from_millis(200));
            pb
        });
        Progress {
            what: what.to_string(),
            bar,
            last: std::sync::Mutex::new(None),
        }
    }
    /// Report `msg`; `force` prints a plain line even within a second of the last.
    pub fn report(&self, msg: &str, force: bool) {
        match &self.bar {
            Some(pb) => pb.set_message(format!("{}: {msg}", self.what)),
            None => {
                let Ok(mut last) = self.last.lock() else {
                    return;
                };
                let now = std::time::Instant::now();
                if force || last.is_none_or(|t| now.duration_since(t).as_secs_f64() >= 1.0) {
                    *last = Some(now);
                    eprintln!("{}: {msg}", self.what);
                }
            }
        }
    }
    /// Print `msg` as a line of its own (above the spinner on a terminal): for the steps of a
    /// computation worth keeping on screen.
    pub fn line(&self, msg: &str) {
        match &self.bar {
            Some(pb) => pb.println(msg),
            None => eprintln!("{}: {msg}", self.what),
        }
    }
    /// Clear the bar.
    pub fn finish(&self) {
        if let Some(pb) = &self.bar {
            pb.finish_and_clear();
        }
    }
}

/// A step map that reports its evaluations as progress; the values are the inner map's.
pub(crate) struct Watched<'a> {
    inner: &'a dyn StepMap,
    count: std::sync::atomic::AtomicUsize,
    progress: Progress,
}

impl<'a> Watched<'a> {
    pub(crate) fn new(inner: &'a dyn StepMap, what: &str) -> Self {
        Watched {
            inner,
            count: std::sync::atomic::AtomicUsize::new(0),
            progress: Progress::new(what),
        }
    }
    pub(crate) fn finish(&self) {
        self.progress.finish();
    }
}

impl StepMap for Watched<'_> {
    fn dim(&self) -> usize {
        self.inner.dim()
    }
    fn variational_by_default(&self) -> bool {
        self.inner.variational_by_default()
    }
    fn names(&self) -> Vec<String> {
        self.inner.names()
    }
    fn apply(&self, z: &[f64]) -> Result<gait_search::MapStep, gait_search::MapFailure> {
        let r = self.inner.apply(z);
        let k = self
            .count
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed)
            + 1;
        let msg = match &r {
            Ok(step) => {
                let res = step
                    .z
                    .iter()
                    .zip(z)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                format!("step-map evaluation {k}: |P(z) - z| = {res:.3e}")
            }
            Err(f) => format!("step-map evaluation {k}: {f}"),
        };
        self.progress.report(&msg, k == 1);
        r
    }
    fn variational_jacobian(
        &self,
        z: &[f64],
    ) -> Option<Result<gait_search::Linearization, gait_search::MapFailure>> {
        let r = self.inner.variational_jacobian(z)?;
        let k = self
            .count
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed)
            + 1;
        let msg = match &r {
            Ok(_) => format!("step-map evaluation {k}: variational Jacobian"),
            Err(f) => format!("step-map evaluation {k}: {f}"),
        };
        self.progress.report(&msg, k == 1);
        Some(r)
    }
}

pub(crate) fn progress_bar(total: usize, what: &str) -> Option<indicatif::ProgressBar> {
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let pb = indicatif::ProgressBar::new(total as u64);
    pb.set_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} {elapsed} eta {eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    pb.set_message(what.to_string());
    Some(pb)
}
