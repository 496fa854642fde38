// Expected maths (DOP853, Hairer's Dormand–Prince 8(5,3)):
// - for y'' = -y, y(0) = (1, 0), exact (cos t, -sin t), the 8th-order formula with a fixed
//   step h has global error C h^8 on [0, 10]: halving h divides it by 2^8, log2 ratio -> 8;
// - its 7th-order continuous extension has a local error O(h^8): compared with the exact flow
//   from the start of each step (which removes the global error) the interpolation error at
//   interior points also falls by 2^8 when h is halved; at rtol = atol = 1e-12 the dense output
//   follows (cos t, -sin t) to a few 1e-12 everywhere;
// - the first zero of cos t is pi/2 (located within the integration error + 1e-13);
// - a ball dropped from 1 m (g = 9.81, e = 0.9) hits the ground at t_k = t1 + sum 2 e^j v1/g;
//   its motion is quadratic, reproduced exactly by the method and its interpolant;
// - costs: 12 right-hand-side evaluations per accepted step (FSAL), +3 for a prepared dense
//   output, +1 at init.

use std::f64::consts::{FRAC_PI_2, PI};

use integrators::problems::{oscillator_error, simulate_bounces, BouncingBall, HarmonicOscillator};
use integrators::{
    Direction, Dop853, Dop853Options, Dopri5, Error, EventOptions, Guard, Stepper, StopReason,
    System, Tolerance,
};

const T_END: f64 = 10.0;

fn fixed(h: f64, dense_output: bool) -> Dop853 {
    Dop853::new(Dop853Options {
        fixed_step: Some(h),
        dense_output,
        ..Dop853Options::default()
    })
    .unwrap()
}

fn log2_ratios(errors: &[f64]) -> Vec<f64> {
    errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect()
}

#[test]
fn fixed_step_is_eighth_order() {
    let errs: Vec<f64> = [10u32, 20, 40]
        .iter()
        .map(|&n| oscillator_error(&mut fixed(T_END / f64::from(n), false), T_END).unwrap())
        .collect();
    println!("DOP853 fixed-step errors {errs:?}");
    // Far above rounding, so the ratios measure truncation.
    assert!(errs[2] > 1e-12, "{errs:?}");
    for p in log2_ratios(&errs) {
        assert!(
            (7.6..=8.5).contains(&p),
            "DOP853 order {p}, errors {errs:?}"
        );
    }
}

#[test]
fn fixed_step_counts_are_exact() {
    let mut sys = HarmonicOscillator::new(1.0);
    let mut dp = fixed(0.1, false);
    dp.init(&mut sys, 0.0, &[1.0, 0.0]).unwrap();
    let out = dp.integrate(&mut sys, 10.0).unwrap();
    assert_eq!(out.t, 10.0);
    assert_eq!(dp.stats().accepted, 100);
    assert_eq!(dp.stats().rhs_evals, 1 + 12 * 100);
    // Eager dense output: 3 more per step.
    let mut dp = fixed(0.1, true);
    dp.init(&mut sys, 0.0, &[1.0, 0.0]).unwrap();
    dp.integrate(&mut sys, 10.0).unwrap();
    assert_eq!(dp.stats().rhs_evals, 1 + 15 * 100);
}

#[test]
fn adaptive_meets_tolerance_and_beats_dopri5() {
    for tol in [1e-6, 1e-9, 1e-12] {
        let mut d8 = Dop853::with_tolerances(tol, tol).unwrap();
        let err = oscillator_error(&mut d8, T_END).unwrap();
        assert!(err < 100.0 * tol, "tol {tol}: error {err}");
        assert_eq!(d8.stats().rejected, 0, "{:?}", d8.stats());
        if tol == 1e-12 {
            let mut d5 = Dopri5::with_tolerances(tol, tol).unwrap();
            oscillator_error(&mut d5, T_END).unwrap();
            let (e8, e5) = (d8.stats().rhs_evals, d5.stats().rhs_evals);
            println!("rhs evaluations at 1e-12: DOP853 {e8}, DOPRI5 {e5}");
            assert!(3 * e8 < e5, "DOP853 {e8} vs DOPRI5 {e5}");
        }
    }
}

/// Max over 15 interior points of every step of |dense - exact flow from the step start|
/// (the pure interpolation error) and |dense - exact solution| (with the global error).
fn dense_errors<St: Stepper>(solver: &mut St, prepare: bool) -> (f64, f64, usize) {
    let mut sys = HarmonicOscillator::new(1.0);
    solver.init(&mut sys, 0.0, &[1.0, 0.0]).unwrap();
    let (mut local, mut global): (f64, f64) = (0.0, 0.0);
    let mut steps = 0;
    let mut y = [0.0; 2];
    let mut start = [1.0, 0.0];
    loop {
        let r = solver.step(&mut sys, T_END).unwrap();
        steps += 1;
        if prepare {
            solver.prepare_dense(&mut sys).unwrap();
        }
        let (a, b) = (solver.t_prev(), solver.t());
        for k in 1..16 {
            let t = a + (b - a) * f64::from(k) / 16.0;
            solver.dense(t, &mut y).unwrap();
            let flow = sys.exact(t - a, start);
            local = local
                .max((y[0] - flow[0]).abs())
                .max((y[1] - flow[1]).abs());
            global = global
                .max((y[0] - t.cos()).abs())
                .max((y[1] + t.sin()).abs());
        }
        // End points are exact copies of the step data.
        solver.dense(b, &mut y).unwrap();
        assert_eq!(&y[..], solver.y());
        start = [y[0], y[1]];
        if r == StopReason::StopTime {
            return (local, global, steps);
        }
    }
}

#[test]
fn dense_output_is_seventh_order() {
    // Interpolation error O(h^8): ratio 2^8 per halving.
    let errs: Vec<f64> = [1.0, 0.5, 0.25]
        .iter()
        .map(|&h| dense_errors(&mut fixed(h, true), false).0)
        .collect();
    println!("DOP853 fixed-step dense (local) errors {errs:?}");
    assert!(errs[2] > 1e-13, "{errs:?}");
    for p in log2_ratios(&errs) {
        assert!(
            (7.3..=8.7).contains(&p),
            "interpolant order {p}, errors {errs:?}"
        );
    }
    // Adaptive, rtol = atol = 1e-12: tiny everywhere.
    let mut dp = Dop853::new(Dop853Options {
        rtol: 1e-12.into(),
        atol: 1e-12.into(),
        dense_output: true,
        ..Dop853Options::default()
    })
    .unwrap();
    let (local, global, steps) = dense_errors(&mut dp, false);
    println!("adaptive 1e-12: dense error {global:e} (interpolation {local:e}), {steps} steps");
    assert!(steps > 10, "only {steps} steps: dense output not exercised");
    assert!(local <= 1e-11 && global <= 1e-11, "{local:e} {global:e}");
}

#[test]
fn lazy_dense_output_is_prepared_on_demand() {
    let mut sys = HarmonicOscillator::new(1.0);
    let mut dp = Dop853::with_tolerances(1e-10, 1e-10).unwrap();
    let mut y = [0.0; 2];
    assert_eq!(dp.prepare_dense(&mut sys), Err(Error::NotInitialized));
    dp.init(&mut sys, 0.0, &[1.0, 0.0]).unwrap();
    dp.step(&mut sys, 10.0).unwrap();
    let (a, b) = (dp.t_prev(), dp.t());
    let m = 0.5 * (a + b);
    assert_eq!(
        dp.dense(m, &mut y),
        Err(Error::DenseNotPrepared {
            t_prev: a,
            t_cur: b
        })
    );
    // The end points need no preparation.
    dp.dense(b, &mut y).unwrap();
    assert_eq!(&y[..], dp.y());
    dp.dense(a, &mut y).unwrap();
    assert_eq!(y, [1.0, 0.0]);
    let before = dp.stats().rhs_evals;
    dp.prepare_dense(&mut sys).unwrap();
    dp.prepare_dense(&mut sys).unwrap();
    assert_eq!(dp.stats().rhs_evals, before + 3, "three stages, once");
    dp.dense(m, &mut y).unwrap();
    assert!((y[0] - m.cos()).abs() < 1e-10 && (y[1] + m.sin()).abs() < 1e-10);
    // The same values as an eagerly prepared solver.
    let (lazy, _, _) = dense_errors(&mut Dop853::with_tolerances(1e-10, 1e-10).unwrap(), true);
    let eager = Dop853::new(Dop853Options {
        rtol: 1e-10.into(),
        atol: 1e-10.into(),
        dense_output: true,
        ..Dop853Options::default()
    });
    let (eager, _, _) = dense_errors(&mut eager.unwrap(), false);
    assert_eq!(lazy, eager);
    // Bad requests as for the other methods.
    assert!(matches!(
        dp.dense(b + 1e-3, &mut y),
        Err(Error::DenseOutOfRange { .. })
    ));
    assert!(matches!(
        dp.dense(m, &mut [0.0; 3]),
        Err(Error::DimensionMismatch { .. })
    ));
}

#[test]
fn locates_pi_over_two() {
    for dense_output in [false, true] {
        let mut sys = HarmonicOscillator::with_guard(1.0, Guard::terminal(Direction::Falling));
        let mut dp = Dop853::new(Dop853Options {
            rtol: 1e-12.into(),
            atol: 1e-12.into(),
            dense_output,
            ..Dop853Options::default()
        })
        .unwrap();
        dp.init(&mut sys, 0.0, &[1.0, 0.0]).unwrap();
        let out = dp.integrate(&mut sys, 10.0).unwrap();
        let ev = out.event.expect("terminal event");
        assert_eq!((ev.guard, ev.terminal), (0, true));
        assert!(
            (ev.t - FRAC_PI_2).abs() <= 1e-12,
            "t - pi/2 = {:e}",
            ev.t - FRAC_PI_2
        );
        assert!((ev.y[1] + 1.0).abs() < 1e-11, "v = {}", ev.y[1]);
        // Moved to the event, on the crossed side.
        assert_eq!(dp.t(), ev.t);
        assert_eq!(dp.y(), &ev.y[..]);
        let mut g = [0.0];
        sys.eval_guards(ev.t, &ev.y, &mut g);
        assert!(g[0] <= 0.0);
        // The dense output of the truncated step is available (prepared to locate the event).
        let mut y = [0.0; 2];
        let t = 0.5 * (dp.t_prev() + dp.t());
        dp.dense(t, &mut y).unwrap();
        assert!((y[0] - t.cos()).abs() < 1e-11);
        // Going on: the next falling zero is at 5 pi / 2.
        let next = dp.integrate(&mut sys, 10.0).unwrap().event.unwrap();
        assert!((next.t - 2.5 * PI).abs() < 1e-11, "{}", next.t);
    }
}

#[test]
fn nonterminal_zeros_of_sin() {
    let mut sys = HarmonicOscillator::with_guard(1.0, Guard::non_terminal(Direction::Either));
    let mut dp = Dop853::with_tolerances(1e-12, 1e-12).unwrap();
    dp.init(&mut sys, 0.0, &[0.0, 1.0]).unwrap();
    let t_end = 5.0 * PI + 0.5;
    let out = dp.integrate(&mut sys, t_end).unwrap();
    assert_eq!(out.t, t_end);
    let times: Vec<f64> = out.events.iter().map(|e| e.t).collect();
    assert_eq!(times.len(), 5, "{times:?}");
    for (k, t) in times.iter().enumerate() {
        assert!((t - PI * (k + 1) as f64).abs() < 1e-11, "{times:?}");
    }
}

#[test]
fn bounce_times_match_closed_form() {
    const BOUNCES: usize = 20;
    let mut ball = BouncingBall::new(9.81, 0.9);
    let exact = ball.impact_times(1.0, BOUNCES + 1);
    let t_max = 0.5 * (exact[BOUNCES - 1] + exact[BOUNCES]);
    let mut dp = Dop853::with_tolerances(1e-12, 1e-12).unwrap();
    let times = simulate_bounces(&mut dp, &mut ball, 1.0, t_max, 10 * BOUNCES).unwrap();
    assert_eq!(times.len(), BOUNCES, "{times:?}");
    assert!(times.windows(2).all(|w| w[1] - w[0] > 0.1), "{times:?}");
    let err = times
        .iter()
        .zip(&exact)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    println!("DOP853 max bounce-time error: {err:e}");
    assert!(err <= 1e-11, "max impact-time error {err:e}");
    assert_eq!(dp.stats().events, BOUNCES);
    assert_eq!(dp.t(), t_max);
}

#[test]
fn reset_at_event_does_not_refire() {
    for zero_exactly in [false, true] {
        let mut sys = HarmonicOscillator::with_guard(1.0, Guard::terminal(Direction::Either));
        let mut dp = Dop853::with_tolerances(1e-12, 1e-12).unwrap();
        dp.init(&mut sys, 0.0, &[1.0, 0.0]).unwrap();
        let ev = dp.integrate(&mut sys, 10.0).unwrap().event.unwrap();
        let mut y = ev.y.clone();
        if zero_exactly {
            y[0] = 0.0;
        }
        dp.reset(&mut sys, ev.t, &y).unwrap();
        let next = dp.integrate(&mut sys, 10.0).unwrap().event.unwrap();
        assert!((next.t - 3.0 * FRAC_PI_2).abs() < 1e-11, "{}", next.t);
    }
}

/// y' = -y, but the right-hand side returns NaN from t = 0.5 on.
struct NanAfter;
impl System for NanAfter {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = if t >= 0.5 { f64::NAN } else { -y[0] };
    }
}

/// y' = y^2: y = 1/(1 - t) blows up at t = 1.
struct BlowUp;
impl System for BlowUp {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = y[0] * y[0];
    }
}

#[test]
fn bad_inputs_are_typed_errors() {
    let err = |o: Dop853Options| Dop853::new(o).expect_err("must be rejected");
    for (rtol, atol) in [
        (-1e-6, 1e-6),
        (f64::NAN, 1e-6),
        (1e-6, f64::INFINITY),
        (0.0, 0.0),
    ] {
        let e = err(Dop853Options {
            rtol: rtol.into(),
            atol: atol.into(),
            ..Dop853Options::default()
        });
        assert!(matches!(e, Error::InvalidTolerance { .. }), "{e}");
    }
    for o in [
        Dop853Options {
            h_init: Some(-1.0),
            ..Dop853Options::default()
        },
        Dop853Options {
            fixed_step: Some(f64::NAN),
            ..Dop853Options::default()
        },
        Dop853Options {
            h_min: 1.0,
            h_max: 0.5,
            ..Dop853Options::default()
        },
    ] {
        assert!(matches!(err(o), Error::InvalidStepSize { .. }));
    }
    for (o, name) in [
        (
            Dop853Options {
                fac_min: 0.0,
                ..Dop853Options::default()
            },
            "fac_min",
        ),
        (
            Dop853Options {
                beta: 0.3,
                ..Dop853Options::default()
            },
            "beta",
        ),
        (
            Dop853Options {
                safety: 0.0,
                ..Dop853Options::default()
            },
            "safety",
        ),
        (
            Dop853Options {
                max_steps: 0,
                ..Dop853Options::default()
            },
            "max_steps",
        ),
        (
            Dop853Options {
                events: EventOptions {
                    restart_factor: -1.0,
                    ..EventOptions::default()
                },
                ..Dop853Options::default()
            },
            "event_restart_factor",
        ),
    ] {
        match err(o) {
            Error::InvalidOption { name: got, .. } => assert_eq!(got, name),
            other => panic!("{name}: {other}"),
        }
    }
    // Lengths and non-finite numbers at init.
    let mut sys = HarmonicOscillator::new(1.0);
    let mut dp = Dop853::new(Dop853Options {
        atol: Tolerance::PerComponent(vec![1e-9; 3]),
        ..Dop853Options::default()
    })
    .unwrap();
    assert_eq!(
        dp.init(&mut sys, 0.0, &[1.0, 0.0]),
        Err(Error::DimensionMismatch {
            expected: 2,
            got: 3
        })
    );
    let mut dp = Dop853::with_tolerances(1e-8, 1e-8).unwrap();
    assert_eq!(dp.step(&mut sys, 1.0), Err(Error::NotInitialized));
    assert_eq!(
        dp.init(&mut sys, 0.0, &[f64::NAN, 0.0]),
        Err(Error::NonFiniteState { t: 0.0 })
    );
    dp.init(&mut sys, 1.0, &[1.0, 0.0]).unwrap();
    assert_eq!(
        dp.integrate(&mut sys, 0.5).err(),
        Some(Error::InvalidInterval {
            t0: 1.0,
            t_end: 0.5
        })
    );
    // NaN right-hand side.
    let mut dp = Dop853::with_tolerances(1e-8, 1e-8).unwrap();
    dp.init(&mut NanAfter, 0.0, &[1.0]).unwrap();
    match dp.integrate(&mut NanAfter, 1.0) {
        Err(Error::NonFiniteDerivative { t }) => assert!(t < 0.5, "t = {t}"),
        other => panic!("{other:?}"),
    }
    // Finite-time blow-up: fails quickly near t = 1.
    let mut dp = Dop853::with_tolerances(1e-8, 1e-8).unwrap();
    dp.init(&mut BlowUp, 0.0, &[1.0]).unwrap();
    let e = dp.integrate(&mut BlowUp, 2.0).expect_err("blow-up");
    assert!(
        matches!(
            e,
            Error::StepSizeTooSmall { .. }
                | Error::TooManySteps { .. }
                | Error::NonFiniteState { .. }
                | Error::NonFiniteDerivative { .. }
        ),
        "{e}"
    );
    assert!((dp.t() - 1.0).abs() < 1e-6, "{e}: at t = {}", dp.t());
    // A step budget.
    let mut dp = Dop853::new(Dop853Options {
        max_steps: 5,
        ..Dop853Options::default()
    })
    .unwrap();
    dp.init(&mut sys, 0.0, &[1.0, 0.0]).unwrap();
    assert!(matches!(
        dp.integrate(&mut sys, 100.0),
        Err(Error::TooManySteps { steps: 5, .. })
    ));
}

/// The restricted three-body problem of Hairer's DOP853 driver (`dr_dop853.f`): the
/// Arenstorf orbit, periodic with period `T`.
struct Arenstorf;
const AMU: f64 = 0.012277471;
// The digits of Hairer's driver.
#[allow(clippy::excessive_precision)]
const ARENSTORF_Y0: [f64; 4] = [0.994, 0.0, 0.0, -2.00158510637908252240537862224];
#[allow(clippy::excessive_precision)]
const ARENSTORF_T: f64 = 17.0652165601579625588917206249;

impl System for Arenstorf {
    fn dim(&self) -> usize {
        4
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let amup = 1.0 - AMU;
        let r1 = (y[0] + AMU).powi(2) + y[1] * y[1];
        let r1 = r1 * r1.sqrt();
        let r2 = (y[0] - amup).powi(2) + y[1] * y[1];
        let r2 = r2 * r2.sqrt();
        dy[0] = y[2];
        dy[1] = y[3];
        dy[2] = y[0] + 2.0 * y[3] - amup * (y[0] + AMU) / r1 - AMU * (y[0] - amup) / r2;
        dy[3] = y[1] - 2.0 * y[2] - amup * y[1] / r1 - AMU * y[1] / r2;
    }
}

#[test]
fn follows_hairers_dp86co_step_by_step() {
    // Reference: a line-by-line transcription of Hairer's DP86CO and HINIT (dop853.f, default
    // constants, scalar tolerances, no dense output) run in double precision on the Arenstorf
    // orbit over one period. It reported NFCN, NSTEP, NACCPT and the final state below
    // (NSTEP - NACCPT = all rejections; Hairer's NREJCT omits those before the first accepted
    // step). The step sequence is chaotic in the rounding of the error estimate only at the
    // ~1e-10 level of the final state.
    let cases: [(f64, usize, usize, usize, [f64; 4]); 3] = [
        (
            1e-7,
            1361,
            116,
            83,
            [
                0.9940016115880806,
                4.0977082647474135e-06,
                0.0006714462136140908,
                -2.001333791054076,
            ],
        ),
        (
            1e-10,
            2785,
            237,
            176,
            [
                0.9940000015236845,
                5.272854179270894e-09,
                8.553979480227514e-07,
                -2.0015848690421136,
            ],
        ),
        (
            1e-13,
            5056,
            424,
            390,
            [
                0.993999999996178,
                -8.76754498537781e-12,
                -1.4455155995796165e-09,
                -2.0015851069738977,
            ],
        ),
    ];
    for (tol, nfcn, nstep, naccpt, y_ref) in cases {
        let mut dp = Dop853::with_tolerances(tol, tol).unwrap();
        dp.init(&mut Arenstorf, 0.0, &ARENSTORF_Y0).unwrap();
        let out = dp.integrate(&mut Arenstorf, ARENSTORF_T).unwrap();
        let s = dp.stats();
        assert_eq!(
            (s.rhs_evals, s.accepted + s.rejected, s.accepted),
            (nfcn, nstep, naccpt),
            "tol {tol:e}: {s:?}"
        );
        for (a, b) in out.y.iter().zip(y_ref) {
            assert!(
                (a - b).abs() < 1e-9,
                "tol {tol:e}: {:?} vs {y_ref:?}",
                out.y
            );
        }
        // Periodic orbit: back at the start, to the accuracy of the tolerance.
        let back = out.y.iter().zip(ARENSTORF_Y0).map(|(a, b)| (a - b).abs());
        assert!(
            back.fold(0.0, f64::max) < 1e5 * tol,
            "tol {tol:e}: {:?}",
            out.y
        );
    }
}
