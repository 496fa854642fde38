//! The compass gait's reduced-coordinate fast path ([`CompassGait`]: a closed-form 2-DoF
//! Lagrangian and angular-momentum impact law) against the general engine ([`WalkerMap`]:
//! 4 coordinates, the stance foot held by Lagrange multipliers, eq. 11, and the impact by
//! eq. 15 with the impulse rule). Two formulations of one model, so the step maps, the fixed
//! point and its multipliers must agree to the integrators' accuracy.

use contact_phases::WalkerConfig;
use gait_search::basin::{compute_basin, BasinSpec};
use gait_search::{
    find_fixed_point, CompassError, CompassGait, MapFailure, NewtonOptions, StepMap, WalkerMap,
    WalkerMapOptions,
};

fn pair(rtol: f64) -> (CompassGait, WalkerMap) {
    let cfg = WalkerConfig::preset("compass-gait").unwrap();
    let fast = CompassGait::from_config(&cfg)
        .unwrap()
        .with_tolerances(rtol, rtol)
        .unwrap();
    let opts = WalkerMapOptions {
        rtol: Some(rtol),
        atol: Some(rtol),
        ..WalkerMapOptions::default()
    };
    (fast, WalkerMap::with_options(cfg, opts).unwrap())
}

#[test]
fn reduced_and_general_step_maps_agree() {
    let (fast, general) = pair(1e-12);
    let z0 = [0.2712746, -0.2712746, -1.0928668, -0.3761346];
    // The gait, and states off it (unequal leg angles, other rates).
    let starts = [
        z0,
        [0.25, -0.29, -1.05, -0.30],
        [0.30, -0.26, -1.15, -0.45],
        [0.28, -0.28, -1.0, -0.2],
    ];
    for z in starts {
        let a = fast.step(&z).unwrap();
        let b = general.apply(&z).unwrap();
        println!(
            "{z:?}: reduced {:?} t {}, general {:?} t {}",
            a.z, a.step_time, b.z, b.step_time
        );
        assert!((a.step_time - b.step_time).abs() < 1e-9, "{a:?} {b:?}");
        assert!((a.step_length - b.step_length).abs() < 1e-9, "{a:?} {b:?}");
        for (x, y) in a.z.iter().zip(&b.z) {
            assert!((x - y).abs() < 1e-9, "{a:?} {b:?}");
        }
        // The impact loss is the general engine's ledger entry for the impact (J).
        let rec = b.record.as_ref().unwrap();
        assert!(
            (a.impact_loss + rec.ledger.impacts).abs() < 1e-8 * a.impact_loss.max(1.0),
            "{} vs {}",
            a.impact_loss,
            rec.ledger.impacts
        );
        assert!(a.normal_impulse > 0.0);
    }
}

#[test]
fn same_fixed_point_and_multipliers_as_the_general_engine() {
    let (fast, general) = pair(1e-12);
    let newton = NewtonOptions::default();
    let a = find_fixed_point(&fast, fast.start(), &newton).unwrap();
    let b = find_fixed_point(&general, general.start(), &newton).unwrap();
    println!("reduced {:?}\ngeneral {:?}", a.z, b.z);
    assert!(a.residual <= 1e-11);
    for (x, y) in a.z.iter().zip(&b.z) {
        assert!((x - y).abs() < 1e-9, "{:?} {:?}", a.z, b.z);
    }
    let (fa, fb) = (a.floquet().unwrap(), b.floquet().unwrap());
    println!("{:?}\n{:?}", fa.multipliers, fb.multipliers);
    assert!(fa.stable);
    for (x, y) in fa.multipliers.iter().zip(&fb.multipliers) {
        assert!((x.re - y.re).hypot(x.im - y.im) < 1e-6, "{fa:?} {fb:?}");
    }
    assert_eq!(fast.names(), general.names());
}

/// The `biped basin` default slice (theta1 +/- 0.05, dtheta1 +/- 0.5 around z*, 21 x 21, 15
/// steps) at the basin tolerance 1e-9, through both paths: every point has the same fate
/// (outcome, failure kind and step count). Its far corners hold swing legs that fly back or
/// whose foot comes down and passes under the ground again within one 0.1 s integrator step:
/// the preset's `event_samples = 3` sees those, and both paths treat a return to ground level
/// behind the stance foot as scuffing. With `event_samples = 0` the general engine misses 9
/// such events on this grid.
#[test]
fn basin_slices_agree_point_by_point() {
    let (fast, general) = pair(1e-9);
    let newton = NewtonOptions::default();
    let zs = find_fixed_point(&general, general.start(), &newton)
        .unwrap()
        .z;
    let spec = BasinSpec {
        axes: [0, 2],
        lo: [zs[0] - 0.05, zs[2] - 0.5],
        hi: [zs[0] + 0.05, zs[2] + 0.5],
        n: [21, 21],
        max_steps: 15,
        tol: 1e-4,
    };
    let a = compute_basin(&fast, &zs, &spec, None, &|_| {}).unwrap();
    let b = compute_basin(&general, &zs, &spec, None, &|_| {}).unwrap();
    let differ: Vec<_> = a
        .cells
        .iter()
        .zip(&b.cells)
        .filter(|(x, y)| x.outcome != y.outcome)
        .map(|(x, y)| (x.i, x.j, x.outcome.clone(), y.outcome.clone()))
        .collect();
    println!("tally {:?}; differ {differ:?}", b.tally());
    assert!(differ.is_empty(), "{differ:?}");
    assert!(b.converged_fraction() > 0.1, "some of the slice converges");
}

#[test]
fn failures_are_the_general_engines() {
    let (fast, general) = pair(1e-10);
    // Too slow to pass mid-stance: falls back; far too fast: the stance foot leaves the ground.
    for z in [[0.27, -0.27, -0.3, 0.0], [0.27, -0.27, -4.0, -0.37]] {
        let kind = |r: Result<gait_search::MapStep, MapFailure>| match r {
            Err(MapFailure::StepFailed { kind, .. }) => kind,
            other => panic!("expected a failed step, got {other:?}"),
        };
        let a = kind(fast.apply(&z));
        let b = kind(general.apply(&z));
        println!("{z:?}: {a:?} / {b:?}");
        assert_eq!(a, b, "{z:?}");
    }
    assert!(matches!(
        fast.apply(&[0.1, 0.2]),
        Err(MapFailure::DimensionMismatch { .. })
    ));
}

#[test]
fn other_walkers_are_refused_by_field() {
    let seven = WalkerConfig::preset("prototype").unwrap();
    assert!(matches!(
        CompassGait::from_config(&seven),
        Err(CompassError::Unsupported {
            field: "walker.topology.knees",
            ..
        })
    ));
    let mut cfg = WalkerConfig::preset("compass-gait").unwrap();
    cfg.hip_torque.b = 0.1;
    let e = CompassGait::from_config(&cfg).unwrap_err();
    assert!(e.to_string().starts_with("hip_torque.b"), "{e}");
    let cfg = WalkerConfig::preset("compass-gait").unwrap();
    let e = CompassGait::from_config(&cfg)
        .unwrap()
        .with_tolerances(f64::NAN, 1e-9)
        .unwrap_err();
    assert!(e.to_string().starts_with("sim.rtol"), "{e}");
}

#[test]
fn the_stop_threshold_is_the_general_engines() {
    // `sim.stop_energy` is a fraction of M g l in the general engine; the reduced path holds it
    // in joules.
    let cfg = WalkerConfig::preset("compass-gait").unwrap();
    let fast = CompassGait::from_config(&cfg).unwrap();
    let w = &cfg.walker;
    let scale = w.total_point_mass() * w.gravity * w.leg_length;
    assert!(scale > 1.0, "{scale}");
    assert_eq!(fast.options().stop_energy, cfg.sim.stop_energy * scale);
}
