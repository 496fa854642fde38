//! Multiple shooting (`gait_search::shooting`) against an independent method: the simplest
//! walker's period-one gait (Garcia et al. 1998, gamma = 0.009), found by single shooting on
//! its step map (`find_fixed_point` on `SimplestWalker`), must come back from the cycle solved
//! as one segment, as two segments (split at mid-stance, theta = 0), with the slope free
//! (Gauss-Newton, minimum-norm step), and with the slope free and the period imposed.

use gait_search::shooting::{solve, Orbit, Segments, ShootingError, ShootingOptions, ShootingStop};
use gait_search::simplest::SimplestWalker;
use gait_search::{find_fixed_point, NewtonOptions};
use integrators::{Dop853, Stepper, System};

/// Garcia et al. (1998) eq. (3), `y = (theta, phi, theta', phi')`, no guards.
struct Ode {
    gamma: f64,
}

impl System for Ode {
    fn dim(&self) -> usize {
        4
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let (s, c) = (y[0] - self.gamma).sin_cos();
        let sp = y[1].sin();
        dy[0] = y[2];
        dy[1] = y[3];
        dy[2] = s;
        dy[3] = s + y[2] * y[2] * sp - c * sp;
    }
}

/// The simplest walker's cycle: one segment (heel-strike to heel-strike) or two (split at
/// theta = 0); the slope fixed or free (`p = [gamma]`); optionally the period imposed.
struct Walker {
    gamma: f64,
    split: bool,
    free_gamma: bool,
    period: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
struct Failed(String);

impl Segments for Walker {
    type Error = Failed;
    fn count(&self) -> usize {
        if self.split {
            2
        } else {
            1
        }
    }
    fn dim(&self, _i: usize) -> usize {
        4
    }
    fn free(&self) -> usize {
        usize::from(self.free_gamma)
    }
    fn shoot(
        &self,
        i: usize,
        x: &[f64],
        t: f64,
        p: &[f64],
        next: &mut [f64],
    ) -> Result<f64, Failed> {
        let gamma = if self.free_gamma { p[0] } else { self.gamma };
        let mut sys = Ode { gamma };
        let mut solver =
            Dop853::with_tolerances(1e-13, 1e-13).map_err(|e| Failed(e.to_string()))?;
        solver
            .init(&mut sys, 0.0, x)
            .map_err(|e| Failed(e.to_string()))?;
        solver
            .integrate(&mut sys, t)
            .map_err(|e| Failed(e.to_string()))?;
        let y: [f64; 4] = solver.y().try_into().unwrap();
        let mid_stance = self.split && i == 0;
        if mid_stance {
            next.copy_from_slice(&y);
            Ok(y[0])
        } else {
            next.copy_from_slice(&SimplestWalker::heel_strike(y));
            Ok(y[1] - 2.0 * y[0])
        }
    }
    fn extra(&self) -> usize {
        usize::from(self.period.is_some())
    }
    fn extra_residuals(&self, orbit: &Orbit, out: &mut [f64]) -> Result<(), Failed> {
        if let Some(t) = self.period {
            out[0] = orbit.period() - t;
        }
        Ok(())
    }
}

const GAMMA: f64 = 0.009;

/// The reference: single shooting on the step map, and the step time there.
fn reference(gamma: f64) -> ([f64; 4], f64) {
    let map = SimplestWalker::new(gamma).unwrap();
    let fp = find_fixed_point(
        &map,
        &SimplestWalker::asymptotic_gait(gamma),
        &NewtonOptions::default(),
    )
    .unwrap();
    (
        SimplestWalker::full_state([fp.z[0], fp.z[1]]),
        fp.step.step_time,
    )
}

fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// A guess off the reference by about 1e-3 in every unknown.
fn perturbed(x: &[f64; 4], k: f64) -> Vec<f64> {
    x.iter()
        .enumerate()
        .map(|(i, v)| v + k * 1e-3 * (1.0 + i as f64) * if i % 2 == 0 { 1.0 } else { -1.0 })
        .collect()
}

#[test]
fn one_segment_finds_the_step_maps_fixed_point() {
    let (x, t) = reference(GAMMA);
    let model = Walker {
        gamma: GAMMA,
        split: false,
        free_gamma: false,
        period: None,
    };
    let guess = Orbit {
        x: vec![perturbed(&x, 1.0)],
        t: vec![t * 1.01],
        p: vec![],
    };
    let sol = solve(&model, &guess, &ShootingOptions::default()).unwrap();
    assert!(
        sol.converged(),
        "{:?} after {} iterations, residual {:e}",
        sol.stop,
        sol.iterations,
        sol.residual
    );
    assert!(
        distance(&sol.orbit.x[0], &x) < 1e-9,
        "{:?} vs {x:?}",
        sol.orbit.x[0]
    );
    assert!(
        (sol.orbit.t[0] - t).abs() < 1e-9,
        "{} vs {t}",
        sol.orbit.t[0]
    );
    // Quadratic convergence: a handful of iterations from 1e-3.
    assert!(sol.iterations <= 8, "{} iterations", sol.iterations);
}

#[test]
fn two_segments_split_at_mid_stance_find_the_same_orbit() {
    let (x, t) = reference(GAMMA);
    // The mid-stance state (theta = 0) of the reference orbit, by the one-segment shot.
    let one = Walker {
        gamma: GAMMA,
        split: false,
        free_gamma: false,
        period: None,
    };
    let sol1 = solve(
        &one,
        &Orbit {
            x: vec![x.to_vec()],
            t: vec![t],
            p: vec![],
        },
        &ShootingOptions::default(),
    )
    .unwrap();
    assert!(sol1.converged());
    let model = Walker {
        gamma: GAMMA,
        split: true,
        free_gamma: false,
        period: None,
    };
    // Guess: mid-stance from a rough integration to half the step time.
    let mut mid = [0.0; 4];
    let half = model
        .shoot(0, &x, 0.5 * t, &[], &mut mid)
        .map(|_| mid)
        .unwrap();
    let guess = Orbit {
        x: vec![perturbed(&x, 1.0), perturbed(&half, -1.0)],
        t: vec![0.5 * t, 0.5 * t],
        p: vec![],
    };
    let sol = solve(&model, &guess, &ShootingOptions::default()).unwrap();
    assert!(
        sol.converged(),
        "{:?}, residual {:e}",
        sol.stop,
        sol.residual
    );
    assert!(
        distance(&sol.orbit.x[0], &x) < 1e-9,
        "{:?} vs {x:?}",
        sol.orbit.x[0]
    );
    assert!(
        sol.orbit.x[1][0].abs() < 1e-10,
        "mid-stance theta {}",
        sol.orbit.x[1][0]
    );
    assert!((sol.orbit.period() - t).abs() < 1e-9);
}

#[test]
fn a_free_slope_with_the_period_imposed_finds_that_slopes_gait() {
    // The reference at gamma = 0.01 gives the period to impose; from gamma = 0.009's orbit,
    // with gamma free, the solver must walk to gamma = 0.01.
    let (x9, t9) = reference(GAMMA);
    let (x10, t10) = reference(0.01);
    let model = Walker {
        gamma: GAMMA,
        split: false,
        free_gamma: true,
        period: Some(t10),
    };
    let guess = Orbit {
        x: vec![x9.to_vec()],
        t: vec![t9],
        p: vec![GAMMA],
    };
    let sol = solve(&model, &guess, &ShootingOptions::default()).unwrap();
    assert!(
        sol.converged(),
        "{:?}, residual {:e}",
        sol.stop,
        sol.residual
    );
    assert!(
        (sol.orbit.p[0] - 0.01).abs() < 1e-8,
        "gamma {}",
        sol.orbit.p[0]
    );
    assert!(distance(&sol.orbit.x[0], &x10) < 1e-8);
}

#[test]
fn a_free_slope_alone_takes_minimum_norm_steps_to_a_gait_of_the_family() {
    // More unknowns than equations: the solution is some member of the family; it must be a
    // fixed point of the step map at its own slope.
    let (x9, t9) = reference(GAMMA);
    let model = Walker {
        gamma: GAMMA,
        split: false,
        free_gamma: true,
        period: None,
    };
    let guess = Orbit {
        x: vec![perturbed(&x9, 2.0)],
        t: vec![t9 * 1.005],
        p: vec![GAMMA],
    };
    let sol = solve(&model, &guess, &ShootingOptions::default()).unwrap();
    assert!(
        sol.converged(),
        "{:?}, residual {:e}",
        sol.stop,
        sol.residual
    );
    let gamma = sol.orbit.p[0];
    let (x, t) = reference(gamma);
    assert!(
        distance(&sol.orbit.x[0], &x) < 1e-8,
        "at gamma {gamma}: {:?} vs {x:?}",
        sol.orbit.x[0]
    );
    assert!((sol.orbit.t[0] - t).abs() < 1e-8);
    // A minimum-norm path stays near the guess's slope.
    assert!((gamma - GAMMA).abs() < 1e-3, "gamma {gamma}");
}

#[test]
fn bad_guesses_are_typed_errors_and_a_hopeless_one_an_outcome() {
    let model = Walker {
        gamma: GAMMA,
        split: false,
        free_gamma: false,
        period: None,
    };
    let opts = ShootingOptions::default();
    let x = vec![0.2, 0.4, -0.2, 0.0];
    let e = solve(
        &model,
        &Orbit {
            x: vec![vec![0.2; 3]],
            t: vec![3.0],
            p: vec![],
        },
        &opts,
    )
    .unwrap_err();
    assert!(
        matches!(e, ShootingError::Shape { ref what, got: 3, want: 4 } if what == "x[0]"),
        "{e}"
    );
    let e = solve(
        &model,
        &Orbit {
            x: vec![x.clone()],
            t: vec![-1.0],
            p: vec![],
        },
        &opts,
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            ShootingError::Invalid {
                field: "guess.t",
                ..
            }
        ),
        "{e}"
    );
    let e = solve(
        &model,
        &Orbit {
            x: vec![x.clone()],
            t: vec![3.0],
            p: vec![1.0],
        },
        &opts,
    )
    .unwrap_err();
    assert!(e.to_string().contains("free parameters"), "{e}");
    let e = solve(
        &model,
        &Orbit {
            x: vec![vec![f64::NAN; 4]],
            t: vec![3.0],
            p: vec![],
        },
        &opts,
    )
    .unwrap_err();
    assert!(
        matches!(e, ShootingError::Invalid { field: "guess", .. }),
        "{e}"
    );
    let bad = ShootingOptions { tol: 0.0, ..opts };
    assert!(matches!(
        solve(
            &model,
            &Orbit {
                x: vec![x.clone()],
                t: vec![3.0],
                p: vec![]
            },
            &bad
        ),
        Err(ShootingError::Invalid { field: "tol", .. })
    ));
    // A guess nowhere near a gait: the solver stops and says why, it does not panic.
    let far = Orbit {
        x: vec![vec![1.2, 2.4, 3.0, -3.0]],
        t: vec![40.0],
        p: vec![],
    };
    let sol = solve(
        &model,
        &far,
        &ShootingOptions {
            max_iterations: 5,
            ..opts
        },
    )
    .unwrap();
    assert!(!sol.converged());
    assert!(
        matches!(
            sol.stop,
            ShootingStop::MaxIterations
                | ShootingStop::NoDescent
                | ShootingStop::Singular
                | ShootingStop::Model(_)
        ),
        "{:?}",
        sol.stop
    );
}
