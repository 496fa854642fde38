// Expected maths: with y(0) = (0, 1), y'' = -y gives x = sin t. The guard g = 0.95 - x is
// positive except on (asin 0.95, pi - asin 0.95) = (1.2532, 1.8884), where x > 0.95: it falls
// through zero at 1.2532 and rises back at 1.8884. A fixed step of 1 puts both crossings
// inside the step [1, 2], where g(1) = 0.109 and g(2) = 0.041 have the same sign: comparing
// signs at step ends (`event_samples = 0`, Hairer's rule) cannot see them. One interior
// sample at t = 1.5 (g = -0.047) splits the step into [1, 1.5] (the falling crossing) and
// [1.5, 2] (the rising one). A guard admitting only rising crossings gets the second; one
// admitting either gets the first. With a step of 1 the interpolants of Dopri5 and DOP853
// are accurate to about 1e-3 here; RK4's cubic Hermite to about 4e-2.

use integrators::problems::HarmonicOscillator;
use integrators::{
    Direction, Dop853, Dop853Options, Dopri5, Dopri5Options, Error, EventOptions, Guard, Rk4,
    Rk4Options, Stepper, System,
};

const LEVEL: f64 = 0.95;

/// x = sin t with the guard 0.95 - x.
struct Dip {
    osc: HarmonicOscillator,
    guard: [Guard; 1],
}

impl System for Dip {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
        self.osc.rhs(t, y, dy)
    }
    fn guards(&self) -> &[Guard] {
        &self.guard
    }
    fn eval_guards(&mut self, _t: f64, y: &[f64], g: &mut [f64]) {
        g[0] = LEVEL - y[0];
    }
}

fn dip(direction: Direction) -> Dip {
    Dip {
        osc: HarmonicOscillator::new(1.0),
        guard: [Guard::terminal(direction)],
    }
}

/// The first event on (0, 3] with a fixed step of 1 and `samples` interior samples.
fn first_event(method: &str, samples: usize, direction: Direction) -> Option<f64> {
    let mut sys = dip(direction);
    let y0 = [0.0, 1.0];
    let out = match method {
        "dopri5" => {
            let mut s = Dopri5::new(Dopri5Options {
                fixed_step: Some(1.0),
                events: EventOptions {
                    samples,
                    ..EventOptions::default()
                },
                ..Dopri5Options::default()
            })
            .unwrap();
            s.init(&mut sys, 0.0, &y0).unwrap();
            s.integrate(&mut sys, 3.0).unwrap()
        }
        "dop853" => {
            let mut s = Dop853::new(Dop853Options {
                fixed_step: Some(1.0),
                events: EventOptions {
                    samples,
                    ..EventOptions::default()
                },
                ..Dop853Options::default()
            })
            .unwrap();
            s.init(&mut sys, 0.0, &y0).unwrap();
            s.integrate(&mut sys, 3.0).unwrap()
        }
        _ => {
            let mut s = Rk4::with_options(Rk4Options {
                h: 1.0,
                events: EventOptions {
                    samples,
                    ..EventOptions::default()
                },
                ..Rk4Options::default()
            })
            .unwrap();
            s.init(&mut sys, 0.0, &y0).unwrap();
            s.integrate(&mut sys, 3.0).unwrap()
        }
    };
    out.event.map(|e| e.t)
}

#[test]
fn end_signs_alone_miss_a_dip_inside_one_step() {
    for m in ["dopri5", "dop853", "rk4"] {
        assert_eq!(first_event(m, 0, Direction::Either), None, "{m}");
    }
}

#[test]
fn an_interior_sample_finds_the_first_crossing() {
    let down = LEVEL.asin();
    let up = std::f64::consts::PI - down;
    for (m, tol) in [("dopri5", 5e-3), ("dop853", 5e-3), ("rk4", 5e-2)] {
        for samples in [1, 3] {
            let t = first_event(m, samples, Direction::Either).expect(m);
            assert!((t - down).abs() < tol, "{m} {samples}: {t} vs {down}");
            let t = first_event(m, samples, Direction::Falling).expect(m);
            assert!((t - down).abs() < tol, "{m} {samples}: {t} vs {down}");
            // The falling crossing is not admitted; the rising one later in the step is.
            let t = first_event(m, samples, Direction::Rising).expect(m);
            assert!((t - up).abs() < tol, "{m} {samples}: {t} vs {up}");
        }
    }
}

#[test]
fn samples_leave_ordinary_crossings_unchanged() {
    // With steps of at most 0.05 both crossings lie in different steps: the samples find the
    // same crossing (located from a narrower bracket, so equal to the event tolerance, not to
    // the bit).
    let run = |samples: usize| {
        let mut sys = dip(Direction::Falling);
        let mut s = Dopri5::new(Dopri5Options {
            rtol: integrators::Tolerance::Scalar(1e-10),
            atol: integrators::Tolerance::Scalar(1e-10),
            h_max: 0.05,
            events: EventOptions {
                samples,
                ..EventOptions::default()
            },
            ..Dopri5Options::default()
        })
        .unwrap();
        s.init(&mut sys, 0.0, &[0.0, 1.0]).unwrap();
        s.integrate(&mut sys, 3.0).unwrap().event.unwrap().t
    };
    let t0 = run(0);
    assert!((t0 - LEVEL.asin()).abs() < 1e-9);
    assert!((run(2) - t0).abs() < 1e-12, "{} vs {t0}", run(2));
}

#[test]
fn too_many_samples_is_a_typed_error() {
    let e = Dopri5::new(Dopri5Options {
        events: EventOptions {
            samples: 1001,
            ..EventOptions::default()
        },
        ..Dopri5Options::default()
    });
    assert!(matches!(
        e,
        Err(Error::InvalidOption {
            name: "event_samples",
            ..
        })
    ));
}

/// As `Dip`, but the guard is unsampled and `eval_sampled_guards` counts its calls.
struct UnsampledDip {
    inner: Dip,
    sampled_calls: usize,
}

impl System for UnsampledDip {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
        self.inner.rhs(t, y, dy)
    }
    fn guards(&self) -> &[Guard] {
        &self.inner.guard
    }
    fn eval_guards(&mut self, t: f64, y: &[f64], g: &mut [f64]) {
        self.inner.eval_guards(t, y, g)
    }
    fn eval_sampled_guards(&mut self, _t: f64, _y: &[f64], g: &mut [f64]) {
        self.sampled_calls += 1;
        g[0] = f64::MAX; // never read: the guard is unsampled
    }
}

#[test]
fn an_unsampled_guard_is_checked_at_step_ends_only() {
    let mut inner = dip(Direction::Either);
    inner.guard[0] = inner.guard[0].unsampled();
    assert!(!inner.guard[0].sampled);
    let mut sys = UnsampledDip {
        inner,
        sampled_calls: 0,
    };
    let mut s = Dopri5::new(Dopri5Options {
        fixed_step: Some(1.0),
        events: EventOptions {
            samples: 3,
            ..EventOptions::default()
        },
        ..Dopri5Options::default()
    })
    .unwrap();
    s.init(&mut sys, 0.0, &[0.0, 1.0]).unwrap();
    let out = s.integrate(&mut sys, 3.0).unwrap();
    assert!(out.event.is_none(), "{:?}", out.event);
    assert_eq!(
        sys.sampled_calls,
        3 * 3,
        "three samples in each of three steps"
    );
}
