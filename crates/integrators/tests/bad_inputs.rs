// Expected behaviour: invalid input never panics or loops; it returns a typed error that
// carries the offending numbers. Covered: negative/NaN tolerances and other bad options,
// t_end before t0 or non-finite, NaN in y0, dimension mismatch, a right-hand side producing
// NaN, a finite-time blow-up (y' = y^2, y(0) = 1 explodes at t = 1: integrating to t = 2 must
// fail quickly with StepSizeTooSmall, TooManySteps or a non-finite error), and an RK4 step
// h <= 0 or NaN.

use std::time::{Duration, Instant};

use integrators::problems::HarmonicOscillator;
use integrators::{
    Dopri5, Dopri5Options, Error, EventOptions, Rk4, Rk4Options, Stepper, System, Tolerance,
};

fn opts_err(o: Dopri5Options) -> Error {
    Dopri5::new(o).expect_err("options must be rejected")
}

#[test]
fn bad_tolerances() {
    for (rtol, atol) in [
        (-1e-6, 1e-6),
        (f64::NAN, 1e-6),
        (1e-6, f64::INFINITY),
        (0.0, 0.0),
    ] {
        let e = opts_err(Dopri5Options {
            rtol: rtol.into(),
            atol: atol.into(),
            ..Dopri5Options::default()
        });
        assert!(matches!(e, Error::InvalidTolerance { .. }), "{e}");
    }
    let e = opts_err(Dopri5Options {
        rtol: Tolerance::PerComponent(vec![1e-6, -1.0]),
        ..Dopri5Options::default()
    });
    assert_eq!(
        e,
        Error::InvalidTolerance {
            name: "rtol",
            value: -1.0,
            reason: "must be finite and non-negative"
        }
    );
    let e = opts_err(Dopri5Options {
        events: EventOptions {
            tol_rel: f64::NAN,
            ..EventOptions::default()
        },
        ..Dopri5Options::default()
    });
    assert!(matches!(
        e,
        Error::InvalidTolerance {
            name: "event_tol_rel",
            ..
        }
    ));
    // Per-component tolerance of the wrong length is caught at init.
    let mut dp = Dopri5::new(Dopri5Options {
        atol: Tolerance::PerComponent(vec![1e-9; 3]),
        ..Dopri5Options::default()
    })
    .unwrap();
    let mut sys = HarmonicOscillator::new(1.0);
    assert_eq!(
        dp.init(&mut sys, 0.0, &[1.0, 0.0]),
        Err(Error::DimensionMismatch {
            expected: 2,
            got: 3
        })
    );
    assert!(!dp.is_initialized());
    // Both zero for one component.
    let mut dp = Dopri5::new(Dopri5Options {
        rtol: Tolerance::PerComponent(vec![1e-6, 0.0]),
        atol: Tolerance::PerComponent(vec![1e-9, 0.0]),
        ..Dopri5Options::default()
    })
    .unwrap();
    assert!(matches!(
        dp.init(&mut sys, 0.0, &[1.0, 0.0]),
        Err(Error::InvalidTolerance { .. })
    ));
}

#[test]
fn bad_step_options() {
    for o in [
        Dopri5Options {
            h_init: Some(-1.0),
            ..Dopri5Options::default()
        },
        Dopri5Options {
            h_max: f64::NAN,
            ..Dopri5Options::default()
        },
        Dopri5Options {
            h_min: 1.0,
            h_max: 0.5,
            ..Dopri5Options::default()
        },
        Dopri5Options {
            fixed_step: Some(0.0),
            ..Dopri5Options::default()
        },
    ] {
        assert!(matches!(opts_err(o), Error::InvalidStepSize { .. }));
    }
    for o in [
        Dopri5Options {
            safety: 1.5,
            ..Dopri5Options::default()
        },
        Dopri5Options {
            fac_min: 0.0,
            ..Dopri5Options::default()
        },
        Dopri5Options {
            fac_max: 0.5,
            ..Dopri5Options::default()
        },
        Dopri5Options {
            beta: 0.3,
            ..Dopri5Options::default()
        },
        Dopri5Options {
            max_steps: 0,
            ..Dopri5Options::default()
        },
    ] {
        assert!(matches!(opts_err(o), Error::InvalidOption { .. }));
    }
    for h in [0.0, -0.1, f64::NAN, f64::INFINITY] {
        match Rk4::new(h) {
            Err(Error::InvalidStepSize { h: got }) => {
                assert!(got.is_nan() && h.is_nan() || got == h)
            }
            other => panic!("h = {h}: {other:?}"),
        }
    }
    assert!(matches!(
        Rk4::with_options(Rk4Options {
            h: 0.1,
            events: EventOptions {
                tol_abs: -1.0,
                ..EventOptions::default()
            },
            ..Rk4Options::default()
        }),
        Err(Error::InvalidTolerance { .. })
    ));
}

#[test]
fn bad_interval_and_state() {
    let mut sys = HarmonicOscillator::new(1.0);
    let mut dp = Dopri5::with_tolerances(1e-8, 1e-8).unwrap();
    assert_eq!(dp.step(&mut sys, 1.0), Err(Error::NotInitialized));
    assert_eq!(
        dp.integrate(&mut sys, 1.0).err(),
        Some(Error::NotInitialized)
    );
    assert_eq!(
        dp.init(&mut sys, 0.0, &[1.0]),
        Err(Error::DimensionMismatch {
            expected: 2,
            got: 1
        })
    );
    assert_eq!(
        dp.init(&mut sys, 0.0, &[f64::NAN, 0.0]),
        Err(Error::NonFiniteState { t: 0.0 })
    );
    assert!(matches!(
        dp.init(&mut sys, f64::NAN, &[1.0, 0.0]),
        Err(Error::InvalidInterval { .. })
    ));
    dp.init(&mut sys, 1.0, &[1.0, 0.0]).unwrap();
    assert_eq!(
        dp.integrate(&mut sys, 0.5).err(),
        Some(Error::InvalidInterval {
            t0: 1.0,
            t_end: 0.5
        })
    );
    for t_end in [f64::NAN, f64::INFINITY] {
        assert!(matches!(
            dp.step(&mut sys, t_end),
            Err(Error::InvalidInterval { .. })
        ));
    }
    // Still usable afterwards.
    assert!(dp.integrate(&mut sys, 2.0).is_ok());
    let mut rk = Rk4::new(0.1).unwrap();
    assert_eq!(
        rk.reset(&mut sys, 0.0, &[1.0, 2.0, 3.0]),
        Err(Error::DimensionMismatch {
            expected: 2,
            got: 3
        })
    );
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

#[test]
fn nan_rhs_is_an_error() {
    let mut dp = Dopri5::with_tolerances(1e-8, 1e-8).unwrap();
    dp.init(&mut NanAfter, 0.0, &[1.0]).unwrap();
    match dp.integrate(&mut NanAfter, 1.0) {
        Err(Error::NonFiniteDerivative { t }) => assert!(t < 0.5, "t = {t}"),
        other => panic!("{other:?}"),
    }
    let mut rk = Rk4::new(0.1).unwrap();
    rk.init(&mut NanAfter, 0.0, &[1.0]).unwrap();
    assert!(matches!(
        rk.integrate(&mut NanAfter, 1.0),
        Err(Error::NonFiniteDerivative { .. })
    ));
    // NaN already at t0.
    let mut rk = Rk4::new(0.1).unwrap();
    assert_eq!(
        rk.init(&mut NanAfter, 0.7, &[1.0]),
        Err(Error::NonFiniteDerivative { t: 0.7 })
    );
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

fn expect_failure(r: Result<integrators::Outcome, Error>) -> Error {
    let e = r.expect_err("blow-up must fail");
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
    e
}

#[test]
fn blow_up_fails_quickly() {
    let start = Instant::now();
    let mut dp = Dopri5::with_tolerances(1e-8, 1e-8).unwrap();
    dp.init(&mut BlowUp, 0.0, &[1.0]).unwrap();
    let e = expect_failure(dp.integrate(&mut BlowUp, 2.0));
    // Stopped at the (numerical) singularity, which lies within the global error of t = 1.
    assert!(
        (dp.t() - 1.0).abs() < 1e-6,
        "{e}: stopped at t = {}",
        dp.t()
    );
    // With h_min and a small step budget.
    let mut dp = Dopri5::new(Dopri5Options {
        h_min: 1e-6,
        max_steps: 500,
        ..Dopri5Options::default()
    })
    .unwrap();
    dp.init(&mut BlowUp, 0.0, &[1.0]).unwrap();
    match expect_failure(dp.integrate(&mut BlowUp, 2.0)) {
        Error::StepSizeTooSmall { t, h } => assert!((t - 1.0).abs() < 1e-3 && h < 1e-6),
        Error::TooManySteps { steps, .. } => assert_eq!(steps, 500),
        other => panic!("{other}"),
    }
    // Fixed-step RK4 overflows to infinity.
    let mut rk = Rk4::new(0.01).unwrap();
    rk.init(&mut BlowUp, 0.0, &[1.0]).unwrap();
    expect_failure(rk.integrate(&mut BlowUp, 2.0));
    // Fixed step too small for the resolution of t.
    let mut rk = Rk4::new(1e-300).unwrap();
    rk.init(&mut BlowUp, 1.0, &[1.0]).unwrap();
    assert!(matches!(
        rk.integrate(&mut BlowUp, 2.0),
        Err(Error::StepSizeTooSmall { .. })
    ));
    assert!(start.elapsed() < Duration::from_secs(2));
}

#[test]
fn too_many_steps_is_reported() {
    let mut sys = HarmonicOscillator::new(1.0);
    let mut rk = Rk4::with_options(Rk4Options {
        h: 0.01,
        max_steps: 10,
        ..Rk4Options::default()
    })
    .unwrap();
    rk.init(&mut sys, 0.0, &[1.0, 0.0]).unwrap();
    assert_eq!(
        rk.integrate(&mut sys, 1.0).err(),
        Some(Error::TooManySteps {
            t: rk.t(),
            steps: 10
        })
    );
    assert!((rk.t() - 0.1).abs() < 1e-12);
}

/// A guard that returns NaN.
struct NanGuard([integrators::Guard; 1]);
impl System for NanGuard {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, _t: f64, _y: &[f64], dy: &mut [f64]) {
        dy[0] = 1.0;
    }
    fn guards(&self) -> &[integrators::Guard] {
        &self.0
    }
    fn eval_guards(&mut self, t: f64, _y: &[f64], g: &mut [f64]) {
        g[0] = if t > 0.3 { f64::NAN } else { 1.0 };
    }
}

#[test]
fn nan_guard_is_an_error() {
    let mut sys = NanGuard([integrators::Guard::terminal(integrators::Direction::Either)]);
    let mut rk = Rk4::new(0.1).unwrap();
    rk.init(&mut sys, 0.0, &[0.0]).unwrap();
    match rk.integrate(&mut sys, 1.0) {
        Err(Error::NonFiniteGuard { t, guard: 0 }) => assert!(t > 0.3),
        other => panic!("{other:?}"),
    }
    assert!(!rk.is_initialized());
    assert_eq!(rk.step(&mut sys, 1.0), Err(Error::NotInitialized));
}
