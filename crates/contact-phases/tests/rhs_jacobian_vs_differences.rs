//! `PhaseSystem::rhs_jacobian` (the exact `A = df/dy` of a phase's right-hand side) against
//! the fourth-order central difference of `rhs`, `h = 1e-4` (as `biped-model`'s
//! `kkt_derivatives_vs_differences`), for the phases the engine builds (A, B, D, E, H, I, J,
//! flat feet in every ankle mode, the knee free, latched and on its stop, two heel-pad phases
//! with a rigid and a spring ankle) on the seven-link walker with dampers, a hip torque and the
//! paper's ankle stiffnesses, and on the compass gait, at seeded random states. The columns of
//! the work integrals must be zero, and the row-relative disagreement
//! `max_j |A_ij - D_ij| / max_j |D_ij|` (floor `1e-8` of the matrix's largest entry) below
//! `1e-7`.

use biped_model::{Leg, Point, Walker, WalkerParams};
use contact_phases::phase_system::PadContext;
use contact_phases::{
    AnkleMode, Arming, FootContact, HeelPad, HybridState, KneeState, PhaseOptions, PhaseSystem,
    TouchdownRule,
};
use integrators::System;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const TOL: f64 = 1e-7;
const H: f64 = 1e-4;

fn options() -> PhaseOptions {
    PhaseOptions {
        rule: TouchdownRule::Descend,
        arming: Arming::AnkleAhead,
        stop_energy: 0.0,
        fall_angle: 1.5,
    }
}

#[derive(Debug, Clone, Copy)]
enum C {
    Flat,
    Heel,
    Toe,
    Point,
    Air,
}

fn contact(w: &Walker, leg: Leg, k: C, q: &[f64], r: &mut ChaCha8Rng) -> FootContact {
    let mut near = |p: Point| {
        let at = w.position(p, q).unwrap();
        [
            at[0] + r.random_range(-0.01..0.01),
            at[1] + r.random_range(-0.01..0.01),
        ]
    };
    match k {
        C::Flat => FootContact::Flat {
            heel: near(Point::Heel(leg)),
        },
        C::Heel => FootContact::Heel {
            at: near(Point::Heel(leg)),
        },
        C::Toe => FootContact::Toe {
            at: near(Point::Toe(leg)),
        },
        C::Point => FootContact::Point {
            at: near(Point::Foot(leg)),
        },
        C::Air => FootContact::Air,
    }
}

struct Case {
    contacts: [C; 2],
    knee: KneeState,
    ankle: [AnkleMode; 2],
    /// A heel pad under the swing heel, with a spring ankle or not.
    pad: Option<bool>,
}

fn seven_link() -> Walker {
    let mut p = WalkerParams::seven_link();
    p.ankle.damping = 0.2;
    p.knee.damping = 0.3;
    p.slope = 0.02;
    Walker::new(p).unwrap()
}

fn cases() -> Vec<Case> {
    use AnkleMode::*;
    let off = HeelOff {
        delta_off: 0.05,
        tau_off: -3.0,
    };
    let case = |contacts, knee, ankle| Case {
        contacts,
        knee,
        ankle,
        pad: None,
    };
    vec![
        case([C::Flat, C::Toe], KneeState::Free, [Loading, Loading]),
        case([C::Flat, C::Air], KneeState::Free, [Stiff, Locked]),
        case([C::Flat, C::Air], KneeState::Stop, [Loading, Locked]),
        case([C::Flat, C::Air], KneeState::Latched, [Stiff, Locked]),
        case([C::Toe, C::Air], KneeState::Latched, [off, Locked]),
        case([C::Flat, C::Heel], KneeState::Latched, [Stiff, Loading]),
        case([C::Toe, C::Heel], KneeState::Latched, [off, Loading]),
        case([C::Air, C::Heel], KneeState::Latched, [Locked, Loading]),
        Case {
            pad: Some(false),
            ..case([C::Flat, C::Air], KneeState::Latched, [Stiff, Locked])
        },
        Case {
            pad: Some(true),
            ..case([C::Toe, C::Air], KneeState::Latched, [off, Loading])
        },
    ]
}

/// The fourth-order central difference of `rhs` along `y_j`.
fn difference(sys: &mut PhaseSystem, y: &[f64], j: usize) -> Vec<f64> {
    let dim = y.len();
    let mut at = |s: f64| {
        let mut z = y.to_vec();
        z[j] += s * H;
        let mut dy = vec![0.0; dim];
        sys.rhs(0.0, &z, &mut dy);
        assert!(sys.take_error().is_none());
        dy
    };
    let (p2, p1, m1, m2) = (at(2.0), at(1.0), at(-1.0), at(-2.0));
    (0..dim)
        .map(|i| (-p2[i] + 8.0 * p1[i] - 8.0 * m1[i] + m2[i]) / (12.0 * H))
        .collect()
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |a, x| a.max(x.abs()))
}

/// Worst row-relative disagreement of `a` (row-major) and the difference columns `cols`.
fn worst(a: &[f64], cols: &[Vec<f64>], dim: usize) -> f64 {
    let all = cols.iter().map(|c| max_abs(c)).fold(0.0f64, f64::max);
    let floor = 1e-8 * all.max(f64::MIN_POSITIVE);
    let mut worst: f64 = 0.0;
    for i in 0..dim {
        let d: Vec<f64> = cols.iter().map(|c| c[i]).collect();
        let scale = max_abs(&d).max(floor);
        let err = (0..dim).fold(0.0f64, |m, j| m.max((a[i * dim + j] - d[j]).abs()));
        worst = worst.max(err / scale);
    }
    worst
}

fn check(w: &Walker, case: &Case, seed: u64) -> f64 {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    let n = w.dof();
    let mut result: f64 = 0.0;
    for _ in 0..3 {
        let mut q: Vec<f64> = (0..n).map(|_| r.random_range(-0.5..0.5)).collect();
        q[1] += 1.0;
        let mut qd: Vec<f64> = (0..n).map(|_| r.random_range(-1.5..1.5)).collect();
        if case.pad.is_some() {
            // The swing heel 2 cm into its pad, slowly moving (away from the law's kinks).
            let heel = w.position(Point::Heel(Leg::Two), &q).unwrap();
            q[1] -= heel[1] + 0.02;
            qd.iter_mut().for_each(|v| *v *= 0.05);
        }
        let h = HybridState {
            contact: [
                contact(w, Leg::One, case.contacts[0], &q, &mut r),
                contact(w, Leg::Two, case.contacts[1], &q, &mut r),
            ],
            knee: case.knee,
            ankle: case.ankle,
            armed: true,
        };
        let hip = r.random_range(-1.0..1.0);
        let mut sys = PhaseSystem::new(w, &h, hip, &options()).unwrap();
        if let Some(spring_ankle) = case.pad {
            let pad = HeelPad {
                stiffness: 1e4,
                damping: 2.0,
                friction: 0.8,
                settle_speed: 1e-3,
                slip_speed: 1e-4,
            };
            let ctx = PadContext { pad, spring_ankle };
            // The pad pushes (the force law away from its zero branch).
            assert!(ctx.force(w, &q, &qd)[1] > 1.0);
            sys = sys.with_heel_pad(ctx).unwrap();
        }
        let dim = sys.dim();
        let mut y: Vec<f64> = q.iter().chain(&qd).copied().collect();
        y.extend((0..dim - 2 * n).map(|_| r.random_range(-1.0..1.0)));
        let mut a = vec![0.0; dim * dim];
        sys.rhs_jacobian(&y, &mut a).unwrap();
        let cols: Vec<Vec<f64>> = (0..dim).map(|j| difference(&mut sys, &y, j)).collect();
        for i in 0..dim {
            for j in 2 * n..dim {
                assert_eq!(a[i * dim + j], 0.0, "work column {j}");
            }
        }
        result = result.max(worst(&a, &cols, dim));
    }
    result
}

#[test]
fn rhs_jacobian_agrees_with_differences() {
    let mut failures = Vec::new();
    let w = seven_link();
    for (k, case) in cases().iter().enumerate() {
        let e = check(&w, case, 300 + k as u64);
        let label = format!(
            "seven-link {:?} knee {:?} ankles {} {} pad {:?}",
            case.contacts,
            case.knee,
            case.ankle[0].name(),
            case.ankle[1].name(),
            case.pad
        );
        println!("{label:<70} {e:.1e}");
        if e.is_nan() || e >= TOL {
            failures.push(label);
        }
    }
    let compass = Walker::new(WalkerParams::compass_gait()).unwrap();
    for (k, contacts) in [[C::Point, C::Air], [C::Point, C::Point]]
        .iter()
        .enumerate()
    {
        let case = Case {
            contacts: *contacts,
            knee: KneeState::Latched,
            ankle: [AnkleMode::Locked; 2],
            pad: None,
        };
        let e = check(&compass, &case, 400 + k as u64);
        let label = format!("compass {contacts:?}");
        println!("{label:<70} {e:.1e}");
        if e.is_nan() || e >= TOL {
            failures.push(label);
        }
    }
    assert!(
        failures.is_empty(),
        "disagreement above {TOL:e}: {failures:#?}"
    );
}
