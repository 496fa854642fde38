// Expected behaviour of the hybrid driver (`Solver`, `Solver::advance`): it is the methods
// themselves behind one run-time choice, so a walk through it is bit for bit the walk through
// the concrete stepper (same events, same times); its observer sees every accepted step that is
// not the caller's (the last one, to the terminal event or t_end) and every non-terminal
// crossing, in time order; and a method's missing required option is a typed error.

use std::ops::ControlFlow;

use integrators::problems::{simulate_bounces, BouncingBall, HarmonicOscillator};
use integrators::{
    Advance, Direction, Dop853, Dop853Options, Dopri5, Dopri5Options, Error, Event, Guard, Method,
    Observer, Rk4, Solver, SolverOptions, Stepper, System,
};

fn options(method: Method) -> SolverOptions {
    SolverOptions {
        method,
        rtol: 1e-10,
        atol: 1e-10,
        fixed_step: (method == Method::Rk4).then_some(1e-3),
        ..SolverOptions::default()
    }
}

/// Bounces through `Solver::advance`, with the reset done by the caller.
fn bounces_through_the_driver(method: Method, count: usize) -> Vec<f64> {
    let mut ball = BouncingBall::new(9.81, 0.8);
    let mut solver = Solver::new(&options(method)).unwrap();
    let (mut t, mut y) = (0.0, [1.0, 0.0]);
    let mut times = Vec::new();
    solver.init(&mut ball, t, &y).unwrap();
    while times.len() < count {
        match solver.advance(&mut ball, 10.0, &mut ()).unwrap() {
            Advance::Event(e) => {
                t = e.t;
                y = [e.y[0], e.y[1]];
                ball.impact(&mut y);
                times.push(t);
                solver.reset(&mut ball, t, &y).unwrap();
            }
            Advance::StopTime | Advance::Interrupted => break,
        }
    }
    times
}

#[test]
fn the_driver_is_the_method_bit_for_bit() {
    let mut ball = BouncingBall::new(9.81, 0.8);
    let exact = ball.impact_times(1.0, 5);
    let concrete = [
        simulate_bounces(
            &mut Rk4::new(1e-3).unwrap(),
            &mut ball.clone(),
            1.0,
            10.0,
            5,
        ),
        simulate_bounces(
            &mut Dopri5::new(Dopri5Options {
                rtol: 1e-10.into(),
                atol: 1e-10.into(),
                ..Dopri5Options::default()
            })
            .unwrap(),
            &mut ball.clone(),
            1.0,
            10.0,
            5,
        ),
        simulate_bounces(
            &mut Dop853::new(Dop853Options {
                rtol: 1e-10.into(),
                atol: 1e-10.into(),
                ..Dop853Options::default()
            })
            .unwrap(),
            &mut ball,
            1.0,
            10.0,
            5,
        ),
    ];
    for (method, want) in [Method::Rk4, Method::Dopri5, Method::Dop853]
        .into_iter()
        .zip(concrete)
    {
        let want = want.unwrap();
        let got = bounces_through_the_driver(method, 5);
        assert_eq!(got, want, "{method}");
        for (g, e) in got.iter().zip(&exact) {
            assert!((g - e).abs() < 1e-8, "{method}: {g} vs exact {e}");
        }
    }
}

/// x'' = -x from (1, 0): guard 0 (non-terminal, either way) is x, so it crosses at pi/2 + k pi;
/// guard 1 (terminal, rising) is t - 5.
struct Watched {
    osc: HarmonicOscillator,
    guards: [Guard; 2],
}

impl System for Watched {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
        self.osc.rhs(t, y, dy)
    }
    fn guards(&self) -> &[Guard] {
        &self.guards
    }
    fn eval_guards(&mut self, t: f64, y: &[f64], g: &mut [f64]) {
        g[0] = y[0];
        g[1] = t - 5.0;
    }
}

#[derive(Default)]
struct Log {
    steps: usize,
    step_ends: Vec<f64>,
    events: Vec<Event>,
    dense_ok: bool,
}

impl<S: System + ?Sized> Observer<S> for Log {
    fn on_step(&mut self, sys: &mut S, solver: &mut Solver) -> ControlFlow<()> {
        self.steps += 1;
        self.step_ends.push(solver.t());
        // The step's dense output is there for the observer.
        let mut y = [0.0; 2];
        let t = 0.5 * (solver.t_prev() + solver.t());
        self.dense_ok &= solver.prepare_dense(sys).is_ok() && solver.dense(t, &mut y).is_ok();
        ControlFlow::Continue(())
    }
    fn on_event(&mut self, _sys: &mut S, _solver: &mut Solver, event: &Event) {
        self.events.push(event.clone());
    }
}

#[test]
fn the_observer_sees_every_step_and_every_non_terminal_crossing() {
    for method in [Method::Rk4, Method::Dopri5, Method::Dop853] {
        let mut sys = Watched {
            osc: HarmonicOscillator::new(1.0),
            guards: [
                Guard::non_terminal(Direction::Either),
                Guard::terminal(Direction::Rising),
            ],
        };
        let mut solver = Solver::new(&options(method)).unwrap();
        assert_eq!(solver.method(), method);
        solver.init(&mut sys, 0.0, &[1.0, 0.0]).unwrap();
        let mut log = Log {
            dense_ok: true,
            ..Log::default()
        };
        let out = solver.advance(&mut sys, 100.0, &mut log).unwrap();
        let Advance::Event(e) = out else {
            panic!("{method}: no terminal event")
        };
        assert_eq!(e.guard, 1);
        assert!((e.t - 5.0).abs() < 1e-12, "{method}: {}", e.t);
        // Every accepted step but the last (the caller's) was observed, in order.
        assert_eq!(log.steps + 1, solver.stats().accepted, "{method}");
        assert!(log.step_ends.windows(2).all(|w| w[0] < w[1]));
        assert!(log.dense_ok, "{method}");
        // x = cos t crosses zero at pi/2 and 3 pi/2 < 5 < 5 pi/2.
        let want = [1.0, 3.0].map(|k| k * std::f64::consts::FRAC_PI_2);
        assert_eq!(log.events.len(), want.len(), "{method}");
        for (ev, w) in log.events.iter().zip(want) {
            assert!(!ev.terminal && ev.guard == 0);
            assert!((ev.t - w).abs() < 1e-8, "{method}: {} vs {w}", ev.t);
        }
    }
}

#[test]
fn advance_to_t_end_without_a_terminal_crossing() {
    let mut sys = HarmonicOscillator::new(1.0);
    let mut solver = Solver::new(&options(Method::Dop853)).unwrap();
    solver.init(&mut sys, 0.0, &[1.0, 0.0]).unwrap();
    assert_eq!(
        solver.advance(&mut sys, 2.0, &mut ()).unwrap(),
        Advance::StopTime
    );
    assert_eq!(solver.t(), 2.0);
    assert!((solver.y()[0] - 2.0_f64.cos()).abs() < 1e-9);
}

#[test]
fn rk4_without_a_step_and_bad_event_options_are_typed_errors() {
    let e = Solver::new(&SolverOptions {
        method: Method::Rk4,
        ..SolverOptions::default()
    })
    .unwrap_err();
    assert!(matches!(
        e,
        Error::InvalidOption {
            name: "fixed_step",
            ..
        }
    ));
    let mut o = options(Method::Dopri5);
    o.events.samples = 5000;
    assert!(matches!(
        Solver::new(&o),
        Err(Error::InvalidOption {
            name: "event_samples",
            ..
        })
    ));
}

/// Stops after `n` observed steps.
struct StopAfter(usize);

impl<S: System + ?Sized> Observer<S> for StopAfter {
    fn on_step(&mut self, _sys: &mut S, _solver: &mut Solver) -> ControlFlow<()> {
        self.0 -= 1;
        if self.0 == 0 {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    }
}

#[test]
fn the_observer_can_interrupt() {
    let mut sys = HarmonicOscillator::new(1.0);
    let mut solver = Solver::new(&options(Method::Dopri5)).unwrap();
    solver.init(&mut sys, 0.0, &[1.0, 0.0]).unwrap();
    let out = solver.advance(&mut sys, 100.0, &mut StopAfter(5)).unwrap();
    assert_eq!(out, Advance::Interrupted);
    assert_eq!(solver.stats().accepted, 5);
    assert!(solver.t() > 0.0 && solver.t() < 100.0);
    // It goes on from there.
    assert_eq!(
        solver.advance(&mut sys, 100.0, &mut ()).unwrap(),
        Advance::StopTime
    );
}
