// Expected behaviour: after init the stepping hot path allocates nothing (all scratch lives in
// the solver): steps, rejected steps, guard checks without crossings and dense evaluations
// make zero heap allocations. Measured with a counting global allocator.

use std::alloc::{GlobalAlloc, Layout, System as SysAlloc};
use std::sync::atomic::{AtomicUsize, Ordering};

use integrators::problems::{HarmonicOscillator, OscillatorChain};
use integrators::{
    Direction, Dop853, Dop853Options, Dopri5, Guard, Rk4, Stepper, StopReason, System,
};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator, only counting calls.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { SysAlloc.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { SysAlloc.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { SysAlloc.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn steps_without_alloc<St: Stepper, S: System>(solver: &mut St, sys: &mut S, y0: &[f64]) {
    solver.init(sys, 0.0, y0).unwrap();
    let mut y = vec![0.0; y0.len()];
    let before = ALLOCS.load(Ordering::Relaxed);
    let mut n = 0;
    while solver.step(sys, 5.0).unwrap() != StopReason::StopTime {
        let t = 0.5 * (solver.t_prev() + solver.t());
        solver.dense(t, &mut y).unwrap();
        n += 1;
    }
    let after = ALLOCS.load(Ordering::Relaxed);
    assert!(n > 10);
    assert_eq!(
        after - before,
        0,
        "{} allocations in {n} steps",
        after - before
    );
}

#[test]
fn hot_path_does_not_allocate() {
    let mut chain = OscillatorChain::new(8, 0.1);
    let y0 = chain.initial_state();
    steps_without_alloc(
        &mut Dopri5::with_tolerances(1e-10, 1e-10).unwrap(),
        &mut chain,
        &y0,
    );
    steps_without_alloc(&mut Rk4::new(0.01).unwrap(), &mut chain, &y0);
    steps_without_alloc(&mut dop853(true), &mut chain, &y0);
    // With a guard that never crosses on [0, 5] (cos t + 2 > 0).
    struct Shifted(HarmonicOscillator, [Guard; 1]);
    impl System for Shifted {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
            self.0.rhs(t, y, dy)
        }
        fn guards(&self) -> &[Guard] {
            &self.1
        }
        fn eval_guards(&mut self, _t: f64, y: &[f64], g: &mut [f64]) {
            g[0] = y[0] + 2.0;
        }
    }
    let mut sys = Shifted(
        HarmonicOscillator::new(1.0),
        [Guard::terminal(Direction::Either)],
    );
    steps_without_alloc(
        &mut Dopri5::with_tolerances(1e-10, 1e-10).unwrap(),
        &mut sys,
        &[1.0, 0.0],
    );
    steps_without_alloc(&mut dop853(true), &mut sys, &[1.0, 0.0]);
    // Lazy DOP853 dense output, prepared on demand.
    let mut dp = dop853(false);
    dp.init(&mut sys, 0.0, &[1.0, 0.0]).unwrap();
    let mut y = [0.0; 2];
    let before = ALLOCS.load(Ordering::Relaxed);
    while dp.step(&mut sys, 5.0).unwrap() != StopReason::StopTime {
        dp.prepare_dense(&mut sys).unwrap();
        dp.dense(0.5 * (dp.t_prev() + dp.t()), &mut y).unwrap();
    }
    assert_eq!(ALLOCS.load(Ordering::Relaxed) - before, 0);
    the_driver_allocates_only_events();
}

fn dop853(dense_output: bool) -> Dop853 {
    Dop853::new(Dop853Options {
        rtol: 1e-10.into(),
        atol: 1e-10.into(),
        dense_output,
        ..Dop853Options::default()
    })
    .unwrap()
}

/// The hybrid driver allocates nothing per internal step either: a walk of resets and advances
/// allocates only the state of each returned event. Called from the one test of this binary
/// (the counter is global, and tests run on parallel threads).
fn the_driver_allocates_only_events() {
    use integrators::problems::BouncingBall;
    use integrators::{Advance, Method, Observer, Solver, SolverOptions};
    struct Dense(Vec<f64>);
    impl<S: System + ?Sized> Observer<S> for Dense {
        fn on_step(&mut self, sys: &mut S, solver: &mut Solver) -> std::ops::ControlFlow<()> {
            let t = 0.5 * (solver.t_prev() + solver.t());
            solver.prepare_dense(sys).unwrap();
            solver.dense(t, &mut self.0).unwrap();
            std::ops::ControlFlow::Continue(())
        }
    }
    for method in [Method::Rk4, Method::Dopri5, Method::Dop853] {
        let mut ball = BouncingBall::new(9.81, 0.9);
        let mut solver = Solver::new(&SolverOptions {
            method,
            rtol: 1e-10,
            atol: 1e-10,
            // Many internal steps per flight, for every method (the flights are parabolas,
            // which the adaptive methods would otherwise cross in a few steps).
            h_max: 0.01,
            fixed_step: (method == Method::Rk4).then_some(1e-3),
            ..SolverOptions::default()
        })
        .unwrap();
        let mut obs = Dense(vec![0.0; 2]);
        solver.init(&mut ball, 0.0, &[1.0, 0.0]).unwrap();
        let mut y = [0.0; 2];
        let before = ALLOCS.load(Ordering::Relaxed);
        let mut events = 0;
        for _ in 0..10 {
            let Advance::Event(e) = solver.advance(&mut ball, 100.0, &mut obs).unwrap() else {
                panic!("{method}: the ball stopped bouncing");
            };
            events += 1;
            y.copy_from_slice(&e.y);
            ball.impact(&mut y);
            solver.reset(&mut ball, e.t, &y).unwrap();
        }
        let allocs = ALLOCS.load(Ordering::Relaxed) - before;
        assert!(solver.stats().accepted > 50);
        assert_eq!(
            allocs, events,
            "{method}: {allocs} allocations for {events} events"
        );
    }
}
