//! Multiple shooting for periodic orbits of a hybrid system whose sequence of phases is
//! imposed (issue 12, item 2), in the manner of Remy's gait-creation framework and of direct
//! multiple shooting (Bock and Plitt 1984; Mombaur's MUSCOD work on walkers).
//!
//! A period is a cycle of `S` segments. Segment `i` starts in state `x_i` (coordinates of the
//! model's choosing, of dimension `n_i`), flows for a duration `t_i`, and ends on its guard;
//! the transition there (an impact with its post-impact contact set imposed, a release, the
//! leg swap) gives the start of segment `i + 1`, and the last segment's leads back to the
//! first. The model supplies one function per segment, [`Segments::shoot`]: flow for `t_i`,
//! then apply the transition, returning the guard's value at the end of the flow. With free
//! parameters `p` (hip torques, a stiffness, ...) and extra equations (targets, phase
//! conditions), the unknowns and equations are
//!
//! ```text
//! u = (x_0, t_0, x_1, t_1, ..., x_{S-1}, t_{S-1}, p)
//! F(u) = (next_0(x_0, t_0, p) - x_1, g_0(x_0, t_0, p),
//!         ...,
//!         next_{S-1}(x_{S-1}, t_{S-1}, p) - x_0, g_{S-1}(x_{S-1}, t_{S-1}, p),
//!         extra(u))
//! ```
//!
//! Newton's method solves `F(u) = 0`: a damped Newton step when the system is square,
//! Gauss-Newton with the minimum-norm step when there are more unknowns than equations (the
//! step `-J^T (J J^T)^-1 F`), and the least-squares step `-(J^T J)^-1 J^T F` when there are
//! fewer. The Jacobian is built one segment at a time: the columns of `(x_i, t_i)` touch only
//! segment `i`'s rows. A model with its own sensitivities ([`Segments::shoot_jacobian`]: the
//! imposed walker's variational equations, `crate::imposed`) gives them in one pass per
//! segment ([`ShootingOptions::sensitivities`], the default); otherwise they are central
//! differences, `2 (n_i + 1)` shots of each segment (a duration's step is kept under half the
//! duration, so that a short segment stays a segment). The free parameters' columns are
//! differences, `2 |p|` shots of the whole cycle. For the gait5 preset's sequence (7 segments,
//! 147 unknowns) the sensitivities take a solve from 910 shots to 49
//! (`cargo bench --bench sequence_solver`). The dense solves use `faer` (faster than
//! nalgebra from about 70 unknowns up: `cargo bench --bench linear_algebra`).
//!
//! Coordinates need not be minimal: a transition that projects onto a constraint manifold
//! makes the cycle's Jacobian contract the directions off it, and the Newton matrix stays
//! regular. Durations must stay positive: a trial step that makes one non-positive, or whose
//! shot fails, is halved like a step that does not reduce `|F|`.

use faer::linalg::solvers::Solve;
use faer::Mat;

/// A hybrid system's cycle of segments, shot one at a time.
pub trait Segments {
    /// Why a shot failed (integration failure, a singular impact, ...).
    type Error: std::error::Error + Clone + 'static;

    /// The number of segments in one period (at least 1).
    fn count(&self) -> usize;

    /// The dimension of segment `i`'s start state.
    fn dim(&self, i: usize) -> usize;

    /// The number of free parameters.
    fn free(&self) -> usize {
        0
    }

    /// Shoot segment `i`: flow from `x` for `t` with free parameters `p`, apply the transition
    /// that ends the segment and write the start state of segment `(i + 1) % count` into
    /// `next`. Returns the guard's value at the end of the flow (zero on the orbit).
    fn shoot(
        &self,
        i: usize,
        x: &[f64],
        t: f64,
        p: &[f64],
        next: &mut [f64],
    ) -> Result<f64, Self::Error>;

    /// Segment `i`'s derivatives from the model's own sensitivities: into `jac` (row-major,
    /// `(dim(i + 1) + 1) x (dim(i) + 1)`: the rows of the next start `next` then of the guard,
    /// the columns of `x` then of `t`), the derivatives of what [`Segments::shoot`] returns.
    /// `None` (the default): the solver takes central differences of shots.
    fn shoot_jacobian(
        &self,
        i: usize,
        x: &[f64],
        t: f64,
        p: &[f64],
        jac: &mut [f64],
    ) -> Option<Result<(), Self::Error>> {
        let _ = (i, x, t, p, jac);
        None
    }

    /// The number of extra equations (targets, phase conditions).
    fn extra(&self) -> usize {
        0
    }

    /// The extra equations' residuals at `orbit`. Evaluated for every Jacobian column: keep it
    /// cheap.
    fn extra_residuals(&self, orbit: &Orbit, out: &mut [f64]) -> Result<(), Self::Error> {
        let _ = (orbit, out);
        Ok(())
    }
}

/// A candidate orbit: each segment's start state and duration, and the free parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Orbit {
    /// Start state of each segment.
    pub x: Vec<Vec<f64>>,
    /// Duration of each segment.
    pub t: Vec<f64>,
    /// Free parameters.
    pub p: Vec<f64>,
}

impl Orbit {
    /// The period: the sum of the durations.
    pub fn period(&self) -> f64 {
        self.t.iter().sum()
    }

    fn pack(&self) -> Vec<f64> {
        let mut u = Vec::new();
        for (x, t) in self.x.iter().zip(&self.t) {
            u.extend_from_slice(x);
            u.push(*t);
        }
        u.extend_from_slice(&self.p);
        u
    }

    fn unpack(&mut self, u: &[f64]) {
        let mut k = 0;
        for (x, t) in self.x.iter_mut().zip(self.t.iter_mut()) {
            let n = x.len();
            x.copy_from_slice(&u[k..k + n]);
            *t = u[k + n];
            k += n + 1;
        }
        let n = self.p.len();
        self.p.copy_from_slice(&u[k..k + n]);
    }
}

/// Options of [`solve`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShootingOptions {
    /// Converged when every residual is at most this (max norm).
    pub tol: f64,
    /// Newton iterations at most.
    pub max_iterations: usize,
    /// Relative step of the central differences: `h_j = fd_step * max(1, |u_j|)`.
    pub fd_step: f64,
    /// The smallest damping factor tried before giving up on a direction.
    pub min_damping: f64,
    /// Take each segment's columns from the model's own sensitivities where it has them
    /// ([`Segments::shoot_jacobian`]; default), else, and where they fail, central
    /// differences of shots. `false`: differences for every column.
    pub sensitivities: bool,
}

impl Default for ShootingOptions {
    fn default() -> Self {
        ShootingOptions {
            tol: 1e-10,
            max_iterations: 40,
            fd_step: 1e-6,
            min_damping: 1.0 / 1024.0,
            sensitivities: true,
        }
    }
}

/// Why the solver stopped (diffsol style: a value, not an error, for every way it ends).
#[derive(Debug, Clone, PartialEq)]
pub enum ShootingStop<E> {
    /// Every residual is within the tolerance.
    Converged,
    /// The iteration budget ran out.
    MaxIterations,
    /// The Newton matrix is singular (or the step not finite).
    Singular,
    /// No damping down to `min_damping` reduced the residual.
    NoDescent,
    /// The iteration stalled with a segment's duration shrinking to nothing (under 1e-4 of
    /// the period): the orbit wants that segment gone, its two transitions at one instant.
    Collapsed {
        /// The segment (0-based).
        segment: usize,
    },
    /// A shot failed: at the guess, or in a Jacobian column (a trial step that fails is
    /// damped instead).
    Model(E),
}

/// The bad input of a [`solve`] call.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ShootingError {
    /// The model has no segments.
    #[error("a cycle needs at least one segment")]
    NoSegments,
    /// The guess does not fit the model.
    #[error("guess: {what} has {got} entries, the model needs {want}")]
    Shape {
        /// Which part of the guess.
        what: String,
        /// What it has.
        got: usize,
        /// What the model needs.
        want: usize,
    },
    /// An option or a guess value out of its domain.
    #[error("invalid {field} = {value}: {reason}")]
    Invalid {
        /// The option or guess part.
        field: &'static str,
        /// The offending value.
        value: f64,
        /// Why.
        reason: &'static str,
    },
}

/// The result of [`solve`]: the last iterate, whether it converged, and the cost.
#[derive(Debug, Clone, PartialEq)]
pub struct Shooting<E> {
    /// The last iterate (the solution when `stop` is [`ShootingStop::Converged`]).
    pub orbit: Orbit,
    /// The largest residual there.
    pub residual: f64,
    /// Newton iterations made.
    pub iterations: usize,
    /// Segment shots made (each is one segment's flow and transition).
    pub shots: usize,
    /// The largest residual at the guess and after every iteration.
    pub history: Vec<f64>,
    /// Why it stopped.
    pub stop: ShootingStop<E>,
}

impl<E> Shooting<E> {
    /// Whether the solve converged.
    pub fn converged(&self) -> bool {
        matches!(self.stop, ShootingStop::Converged)
    }
}

/// Residual evaluation with a shot counter.
struct Problem<'m, M: Segments> {
    model: &'m M,
    dims: Vec<usize>,
    rows: usize,
    shots: usize,
    /// [`ShootingOptions::sensitivities`].
    sensitivities: bool,
}

impl<M: Segments> Problem<'_, M> {
    /// Row offset of segment `i`'s equations: `n_{i+1}` continuity rows, then the guard row.
    fn row(&self, i: usize) -> usize {
        (0..i)
            .map(|j| self.dims[(j + 1) % self.dims.len()] + 1)
            .sum()
    }

    /// Segment `i`'s rows of `F` at `orbit`.
    fn segment(&mut self, orbit: &Orbit, i: usize, out: &mut [f64]) -> Result<(), M::Error> {
        let s = self.dims.len();
        let j = (i + 1) % s;
        let n = self.dims[j];
        let g = self
            .model
            .shoot(i, &orbit.x[i], orbit.t[i], &orbit.p, &mut out[..n])?;
        self.shots += 1;
        for (o, x) in out[..n].iter_mut().zip(&orbit.x[j]) {
            *o -= x;
        }
        out[n] = g;
        Ok(())
    }

    /// The whole of `F` at `orbit`.
    fn residual(&mut self, orbit: &Orbit, f: &mut [f64]) -> Result<(), M::Error> {
        for i in 0..self.dims.len() {
            let r = self.row(i);
            let n = self.dims[(i + 1) % self.dims.len()] + 1;
            self.segment(orbit, i, &mut f[r..r + n])?;
        }
        let e = self.model.extra();
        self.model.extra_residuals(orbit, &mut f[self.rows - e..])
    }

    /// The Jacobian of `F` at `orbit` by central differences, row-major `rows x cols`.
    fn jacobian(&mut self, orbit: &Orbit, fd: f64) -> Result<Mat<f64>, M::Error> {
        let u0 = orbit.pack();
        let cols = u0.len();
        let s = self.dims.len();
        let e = self.model.extra();
        let mut jac = Mat::<f64>::zeros(self.rows, cols);
        let mut plus = vec![0.0; self.rows];
        let mut minus = vec![0.0; self.rows];
        let mut trial = orbit.clone();
        let mut col = 0;
        // A column's rows: segment `seg`'s alone (None: every segment).
        // Which columns are durations: their steps stay under half the duration, so that a
        // short segment is not shot for a negative time.
        let mut is_duration = vec![false; cols];
        let mut k = 0;
        for &n in &self.dims {
            k += n;
            is_duration[k] = true;
            k += 1;
        }
        let mut column = |this: &mut Self,
                          col: usize,
                          seg: Option<usize>,
                          jac: &mut Mat<f64>|
         -> Result<(), M::Error> {
            let mut h = fd * u0[col].abs().max(1.0);
            if is_duration[col] {
                h = h.min(0.5 * u0[col]);
            }
            for (sign, buf) in [(1.0, &mut plus), (-1.0, &mut minus)] {
                let mut u = u0.clone();
                u[col] += sign * h;
                trial.unpack(&u);
                match seg {
                    Some(i) => {
                        let r = this.row(i);
                        let n = this.dims[(i + 1) % s] + 1;
                        this.segment(&trial, i, &mut buf[r..r + n])?;
                    }
                    None => this.residual(&trial, buf)?,
                }
                this.model
                    .extra_residuals(&trial, &mut buf[this.rows - e..])?;
            }
            let rows: Vec<usize> = match seg {
                Some(i) => {
                    let r = this.row(i);
                    let n = this.dims[(i + 1) % s] + 1;
                    (r..r + n).chain(this.rows - e..this.rows).collect()
                }
                None => (0..this.rows).collect(),
            };
            for r in rows {
                jac[(r, col)] = (plus[r] - minus[r]) / (2.0 * h);
            }
            Ok(())
        };
        for i in 0..s {
            // x_i and t_i enter segment i's shot, and x_i the continuity rows of segment
            // i - 1 as -I.
            let ni = self.dims[i];
            let r = self.row(i);
            let nr = self.dims[(i + 1) % s] + 1;
            let mut own = vec![0.0; nr * (ni + 1)];
            let from_model = self.sensitivities
                && matches!(
                    self.model
                        .shoot_jacobian(i, &orbit.x[i], orbit.t[i], &orbit.p, &mut own),
                    Some(Ok(()))
                );
            if from_model {
                // One pass of the model's sensitivities, counted as one shot.
                self.shots += 1;
                for a in 0..nr {
                    for b in 0..=ni {
                        jac[(r + a, col + b)] = own[a * (ni + 1) + b];
                    }
                }
                // With one segment its continuity rows are `next(x) - x`: the `-I` that the
                // differences of the residual hold (with more, it is added below).
                if s == 1 {
                    for k in 0..ni {
                        jac[(r + k, col + k)] -= 1.0;
                    }
                }
                // The extra equations' columns, by differences of them alone.
                if e > 0 {
                    let mut at = orbit.clone();
                    let (mut ep, mut em) = (vec![0.0; e], vec![0.0; e]);
                    for b in 0..=ni {
                        let c = col + b;
                        let mut h = fd * u0[c].abs().max(1.0);
                        if is_duration[c] {
                            h = h.min(0.5 * u0[c]);
                        }
                        for (sign, buf) in [(1.0, &mut ep), (-1.0, &mut em)] {
                            let mut u = u0.clone();
                            u[c] += sign * h;
                            at.unpack(&u);
                            self.model.extra_residuals(&at, buf)?;
                        }
                        for k in 0..e {
                            jac[(self.rows - e + k, c)] = (ep[k] - em[k]) / (2.0 * h);
                        }
                    }
                }
                col += ni + 1;
            } else {
                for _ in 0..=ni {
                    column(self, col, Some(i), &mut jac)?;
                    col += 1;
                }
            }
            // (With one segment, the shot's own rows already hold it.)
            if s > 1 {
                let r = self.row((i + s - 1) % s);
                for k in 0..self.dims[i] {
                    jac[(r + k, col - self.dims[i] - 1 + k)] -= 1.0;
                }
            }
        }
        while col < cols {
            column(self, col, None, &mut jac)?;
            col += 1;
        }
        Ok(jac)
    }
}

fn max_norm(f: &[f64]) -> f64 {
    f.iter().fold(
        0.0,
        |m, v| if v.is_nan() { f64::NAN } else { m.max(v.abs()) },
    )
}

/// The Newton step `du` with `J du = -f`: the solution of a square system, the minimum-norm
/// solution of an underdetermined one, the least-squares solution of an overdetermined one.
fn newton_step(jac: &Mat<f64>, f: &[f64]) -> Option<Vec<f64>> {
    let (m, n) = (jac.nrows(), jac.ncols());
    let rhs = Mat::from_fn(m, 1, |i, _| -f[i]);
    let du = if m == n {
        jac.partial_piv_lu().solve(&rhs)
    } else if m < n {
        let gram = jac * jac.transpose();
        let w = gram.partial_piv_lu().solve(&rhs);
        jac.transpose() * &w
    } else {
        let normal = jac.transpose() * jac;
        let b = jac.transpose() * &rhs;
        normal.partial_piv_lu().solve(&b)
    };
    let du: Vec<f64> = (0..n).map(|i| du[(i, 0)]).collect();
    du.iter().all(|v| v.is_finite()).then_some(du)
}

/// The residual vector `F` of `model` at `orbit`, in the module docs' order: for each segment
/// `i`, the continuity rows `next_i - x_{i+1}` then the guard `g_i`; then the extra rows.
pub fn residuals<M: Segments>(model: &M, orbit: &Orbit) -> Result<Vec<f64>, M::Error> {
    let s = model.count();
    let dims: Vec<usize> = (0..s).map(|i| model.dim(i)).collect();
    let rows: usize = dims.iter().map(|n| n + 1).sum::<usize>() + model.extra();
    let mut pb = Problem {
        model,
        dims,
        rows,
        shots: 0,
        sensitivities: false,
    };
    let mut f = vec![0.0; rows];
    pb.residual(orbit, &mut f)?;
    Ok(f)
}

/// Solve the periodic multiple-shooting problem of `model` from `guess`.
pub fn solve<M: Segments>(
    model: &M,
    guess: &Orbit,
    opts: &ShootingOptions,
) -> Result<Shooting<M::Error>, ShootingError> {
    let s = model.count();
    if s == 0 {
        return Err(ShootingError::NoSegments);
    }
    let shape = |what: String, got: usize, want: usize| ShootingError::Shape { what, got, want };
    if guess.x.len() != s {
        return Err(shape("x (segments)".into(), guess.x.len(), s));
    }
    if guess.t.len() != s {
        return Err(shape("t (durations)".into(), guess.t.len(), s));
    }
    if guess.p.len() != model.free() {
        return Err(shape(
            "p (free parameters)".into(),
            guess.p.len(),
            model.free(),
        ));
    }
    let dims: Vec<usize> = (0..s).map(|i| model.dim(i)).collect();
    for (i, (x, &n)) in guess.x.iter().zip(&dims).enumerate() {
        if x.len() != n {
            return Err(shape(format!("x[{i}]"), x.len(), n));
        }
    }
    let bad = |field, value, reason| ShootingError::Invalid {
        field,
        value,
        reason,
    };
    if let Some(v) = guess.pack().into_iter().find(|v| !v.is_finite()) {
        return Err(bad("guess", v, "must be finite"));
    }
    if let Some(&t) = guess.t.iter().find(|&&t| t <= 0.0) {
        return Err(bad("guess.t", t, "durations must be positive"));
    }
    if !(opts.tol > 0.0 && opts.tol.is_finite()) {
        return Err(bad("tol", opts.tol, "must be positive and finite"));
    }
    if !(opts.fd_step > 0.0 && opts.fd_step < 1.0) {
        return Err(bad("fd_step", opts.fd_step, "must be in (0, 1)"));
    }
    if !(opts.min_damping > 0.0 && opts.min_damping <= 1.0) {
        return Err(bad("min_damping", opts.min_damping, "must be in (0, 1]"));
    }
    let rows: usize = dims.iter().map(|n| n + 1).sum::<usize>() + model.extra();
    let mut pb = Problem {
        model,
        dims,
        rows,
        shots: 0,
        sensitivities: opts.sensitivities,
    };
    let mut orbit = guess.clone();
    let mut f = vec![0.0; rows];
    let mut history = Vec::new();
    let done = |orbit: Orbit, f: &[f64], it, shots, stop, history: &[f64]| {
        // A stall with a vanishing segment says which.
        let stalled = matches!(stop, ShootingStop::NoDescent | ShootingStop::MaxIterations);
        let period = orbit.period();
        let shortest = (0..orbit.t.len()).min_by(|&a, &b| orbit.t[a].total_cmp(&orbit.t[b]));
        let stop = match shortest {
            Some(k) if stalled && orbit.t[k] < 1e-4 * period => {
                ShootingStop::Collapsed { segment: k }
            }
            _ => stop,
        };
        Shooting {
            orbit,
            residual: max_norm(f),
            iterations: it,
            shots,
            history: history.to_vec(),
            stop,
        }
    };
    if let Err(e) = pb.residual(&orbit, &mut f) {
        let shots = pb.shots;
        return Ok(done(
            orbit,
            &[f64::NAN],
            0,
            shots,
            ShootingStop::Model(e),
            &history,
        ));
    }
    let mut trial = orbit.clone();
    let mut ft = vec![0.0; rows];
    for it in 0..=opts.max_iterations {
        let norm = max_norm(&f);
        history.push(norm);
        if norm <= opts.tol {
            let shots = pb.shots;
            return Ok(done(
                orbit,
                &f,
                it,
                shots,
                ShootingStop::Converged,
                &history,
            ));
        }
        if it == opts.max_iterations {
            break;
        }
        let jac = match pb.jacobian(&orbit, opts.fd_step) {
            Ok(j) => j,
            Err(e) => {
                let shots = pb.shots;
                return Ok(done(orbit, &f, it, shots, ShootingStop::Model(e), &history));
            }
        };
        let Some(du) = newton_step(&jac, &f) else {
            let shots = pb.shots;
            return Ok(done(orbit, &f, it, shots, ShootingStop::Singular, &history));
        };
        // Damped: halve until |F| (2-norm) decreases.
        let two = |f: &[f64]| f.iter().map(|v| v * v).sum::<f64>().sqrt();
        let base = two(&f);
        let u0 = orbit.pack();
        let mut lambda = 1.0;
        loop {
            let u: Vec<f64> = u0.iter().zip(&du).map(|(a, d)| a + lambda * d).collect();
            trial.unpack(&u);
            let ok = trial.t.iter().all(|&t| t > 0.0)
                && pb.residual(&trial, &mut ft).is_ok()
                && two(&ft) < (1.0 - 1e-4 * lambda) * base;
            if ok {
                std::mem::swap(&mut orbit, &mut trial);
                std::mem::swap(&mut f, &mut ft);
                break;
            }
            lambda *= 0.5;
            if lambda < opts.min_damping {
                let shots = pb.shots;
                return Ok(done(
                    orbit,
                    &f,
                    it + 1,
                    shots,
                    ShootingStop::NoDescent,
                    &history,
                ));
            }
        }
    }
    let shots = pb.shots;
    Ok(done(
        orbit,
        &f,
        opts.max_iterations,
        shots,
        ShootingStop::MaxIterations,
        &history,
    ))
}
