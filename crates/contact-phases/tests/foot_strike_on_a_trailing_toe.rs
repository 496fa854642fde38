//! When a foot-strike L keeps the trailing toe on the ground (MODEL.md 6, "Impacts"), which
//! gaits 2 and 4 need: their next step starts with the push-off A on that toe.
//!
//! At L the leading foot, on its heel (phase I), slaps flat; the trailing foot stands on its
//! toe. Every ankle is a spring there (the arriving foot comes from `Heel`, not from the air),
//! so no ankle carries an impulsive torque, and the trailing foot hangs on its ankle pin. The
//! impulse that stops the leading foot barely reaches the trailing toe: its normal impulse is
//! under 5% of the leading heel's in every case below, so its sign is decided by small
//! terms, and a negative one makes the impulse rule release the toe. The L impulses are linear
//! in the pre-impact velocity, which in phase I has two degrees of freedom; what this file
//! shows is that over every admissible pre-impact velocity (the leading toe coming down, the
//! hip moving forward) the toe impulse keeps one sign, set by the configuration alone:
//!
//! - the toe is kept when the trailing foot is close to flat (here 0.05 and 0.15 rad), for
//!   step lengths from 0.4 to 0.8 l;
//! - the toe is released when the foot is steep (0.6 and 0.8 rad), for every step length.
//!
//! The switch lies at 0.42 rad for a step of 0.4 l and at 0.37 rad for 0.8 l
//! (`critical_angles`). So a gait with L followed by A needs its trailing heel to have risen by
//! less than about 0.4 rad when the leading foot slaps flat. The gait-5 pattern this model walks has its trailing foot at
//! about 0.33 rad already at the heel-strike G and turning at 2.4 rad/s; when its foot-strike
//! is made to come before the toe-off (`a_late_toe_off_is_released_by_the_foot_strike`), L
//! arrives with the foot at 0.66 rad and releases the toe: `I L` followed by B, not A.

use biped_model::{ConstraintSet, Leg, Point, Walker, Workspace};
use contact_phases::{
    AnkleMode, FootContact, HybridState, KneeState, SectionEvent, Simulator, WalkerConfig,
};
use contact_phases::{FootPoint, PaperLabel, Unilateral};

const TOE: f64 = 0.15;
const HEEL: f64 = 0.10;

/// The configuration at L: trailing toe at `(TOE, 0)` with the trailing foot at `phi` (rad,
/// counterclockwise from the ground, negative with the heel up), leading foot flat with its
/// ankle at `(a2, 0)`, both knees straight, the body bisecting (MODEL.md 3).
fn pose(a2: f64, phi: f64) -> [f64; 8] {
    let an1 = [TOE - TOE * phi.cos(), -TOE * phi.sin()];
    let an2 = [a2, 0.0];
    let (dx, dy) = (an2[0] - an1[0], an2[1] - an1[1]);
    let d = dx.hypot(dy);
    let h = (1.0 - d * d / 4.0).sqrt();
    let hip = [
        (an1[0] + an2[0]) / 2.0 - h * dy / d,
        (an1[1] + an2[1]) / 2.0 + h * dx / d,
    ];
    let t1 = (an1[0] - hip[0]).atan2(hip[1] - an1[1]);
    let t2 = (an2[0] - hip[0]).atan2(hip[1] - an2[1]);
    [hip[0], hip[1], t1, t2, (t1 + t2) / 2.0, t2, phi, 0.0]
}

/// An orthonormal basis of the velocities phase I allows at `q`.
fn phase_i_velocities(w: &Walker, set: &ConstraintSet, q: &[f64]) -> Vec<[f64; 8]> {
    let mut ws = Workspace::new();
    let mut basis: Vec<[f64; 8]> = Vec::new();
    for k in 0..8 {
        let mut v = [0.0; 8];
        v[k] = 1.0;
        w.project_velocities(set, q, &mut v, &mut ws).unwrap();
        for b in &basis {
            let dot: f64 = v.iter().zip(b).map(|(x, y)| x * y).sum();
            v.iter_mut().zip(b).for_each(|(x, y)| *x -= dot * y);
        }
        let n = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        if n > 1e-8 {
            v.iter_mut().for_each(|x| *x /= n);
            basis.push(v);
        }
    }
    basis
}

/// Over admissible pre-impact velocities at L: the toe's normal impulses (N s) and the largest
/// ratio of its magnitude to the leading heel's normal impulse.
fn toe_impulses(w: &Walker, a2: f64, phi: f64) -> (Vec<f64>, f64) {
    let q = pose(a2, phi);
    let toe1 = [TOE, 0.0];
    let heel2 = [a2 - HEEL, 0.0];
    for (p, at) in [(Point::Toe(Leg::One), toe1), (Point::Heel(Leg::Two), heel2)] {
        let x = w.position(p, &q).unwrap();
        assert!((x[0] - at[0]).abs() + x[1].abs() < 1e-12, "{p:?} at {x:?}");
    }
    let i_phase = HybridState {
        contact: [
            FootContact::Toe { at: toe1 },
            FootContact::Heel { at: heel2 },
        ],
        knee: KneeState::Latched,
        ankle: [AnkleMode::Loading; 2],
        armed: true,
    };
    let after = HybridState {
        contact: [
            FootContact::Toe { at: toe1 },
            FootContact::Flat { heel: heel2 },
        ],
        ..i_phase
    };
    let si = i_phase.constraints(w).unwrap();
    let sl = after.constraints(w).unwrap();
    let basis = phase_i_velocities(w, &si, &q);
    assert_eq!(
        basis.len(),
        2,
        "phase I has two velocity degrees of freedom"
    );
    let row = |name: &str| sl.row_names().iter().position(|n| n == name).unwrap();
    let (n_row, h_row) = (row("toe1.normal"), row("heel2.normal"));
    let mut ws = Workspace::new();
    let mut normals = Vec::new();
    let mut ratio: f64 = 0.0;
    for k in 0..72 {
        let a = (k as f64 * 5.0).to_radians();
        let v: Vec<f64> = (0..8)
            .map(|i| a.cos() * basis[0][i] + a.sin() * basis[1][i])
            .collect();
        let toe2 = w.velocity(Point::Toe(Leg::Two), &q, &v).unwrap();
        if toe2[1] >= 0.0 || v[0] <= 0.0 {
            continue; // the leading toe must come down, the hip move forward
        }
        w.impact_solve_into(&q, &v, &sl, &mut ws).unwrap();
        let (pn, ph) = (ws.multipliers()[n_row], ws.multipliers()[h_row]);
        assert!(ph > 0.0, "the leading heel is pressed down: {ph}");
        normals.push(pn);
        ratio = ratio.max(pn.abs() / ph);
    }
    assert!(
        normals.len() > 20,
        "admissible directions: {}",
        normals.len()
    );
    (normals, ratio)
}

fn walker() -> Walker {
    let cfg = WalkerConfig::preset("gait4").unwrap();
    Simulator::new(cfg).unwrap().walker().clone()
}

#[test]
fn a_nearly_flat_trailing_foot_keeps_its_toe() {
    let w = walker();
    for a2 in [0.4, 0.6, 0.8] {
        for phi in [-0.05, -0.15] {
            let (normals, ratio) = toe_impulses(&w, a2, phi);
            let worst = normals.iter().copied().fold(f64::INFINITY, f64::min);
            println!("a2 {a2} phi {phi}: smallest toe1 normal impulse per unit speed {worst:.3e}, at most {ratio:.4} of the leading heel's");
            assert!(worst > 0.0, "a2 {a2} phi {phi}: {normals:?}");
            assert!(ratio < 0.05, "the toe's share: {ratio}");
        }
    }
}

#[test]
fn a_steep_trailing_foot_is_pulled_off() {
    let w = walker();
    for a2 in [0.3, 0.5, 0.7, 0.9] {
        for phi in [-0.6, -0.8] {
            let (normals, ratio) = toe_impulses(&w, a2, phi);
            let worst = normals.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            println!("a2 {a2} phi {phi}: largest toe1 normal impulse per unit speed {worst:.3e}, at most {ratio:.4} of the leading heel's");
            assert!(worst < 0.0, "a2 {a2} phi {phi}: {normals:?}");
            assert!(ratio < 0.05, "the toe's share: {ratio}");
        }
    }
}

/// The steepest trailing-foot angle at which L keeps the toe, by bisection (for the report).
#[test]
fn critical_angles() {
    let w = walker();
    for a2 in [0.4, 0.5, 0.6, 0.7, 0.8] {
        let kept = |phi: f64| {
            let (n, _) = toe_impulses(&w, a2, phi);
            n.iter().all(|&x| x > 0.0)
        };
        let (mut lo, mut hi) = (-0.6, -0.15); // released at lo, kept at hi
        assert!(!kept(lo) && kept(hi));
        for _ in 0..20 {
            let mid = 0.5 * (lo + hi);
            if kept(mid) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        println!("step {a2:.1} l: L keeps the trailing toe for foot angles above {hi:.3} rad");
        assert!((-0.45..-0.3).contains(&hi), "{a2}: {hi}");
    }
}

/// The gait-5 pattern of the `gait4` preset, with K_a lowered to 20 N m/rad from its
/// heel-strike on (the arriving foot then slaps flat sooner, and the trailing ankle unloads
/// more slowly): the foot-strike now comes before the toe-off, but the trailing foot is at
/// 0.66 rad and L releases its toe.
#[test]
fn a_late_toe_off_is_released_by_the_foot_strike() {
    let cfg = WalkerConfig::preset("gait4").unwrap();
    let sim = Simulator::new(cfg.clone()).unwrap();
    let start = sim.start_state().unwrap();
    let (_, after_g) = sim.step_to(&start, SectionEvent::HeelStrike).unwrap();
    let after_g = after_g.expect("the preset reaches its heel-strike");
    let at_35 = sim.step(&after_g).unwrap().0;
    println!("K_a 35: {}", at_35.sequence);
    assert!(at_35.sequence.ends_with("I J M"), "{}", at_35.sequence);
    let mut soft = cfg;
    soft.walker.ankle.k_a = 20.0;
    soft.sim.sample_dt = 1e-3;
    let soft = Simulator::new(soft).unwrap();
    let (rec, next) = soft.step(&after_g).unwrap();
    let run = soft.simulate(&after_g, 1).unwrap();
    let t_l = after_g.t + rec.events.last().unwrap().t;
    let before = run.samples.iter().rfind(|s| s.t < t_l).unwrap();
    println!(
        "trailing foot at {:.3} rad, {:.4} s before L",
        before.q[6],
        t_l - before.t
    );
    assert!(before.q[6] < -0.6, "{}", before.q[6]);
    println!("K_a 20: {}", rec.sequence);
    assert_eq!(rec.sequence, "I L");
    let l = rec.events.last().unwrap();
    assert_eq!(l.label, Some(PaperLabel::L.into()));
    assert_eq!(
        l.released,
        vec![Unilateral::Contact(Leg::One, FootPoint::Toe)],
        "{l:?}"
    );
    let next = next.unwrap();
    // after the swap the released foot is leg 2, in the air
    assert_eq!(next.hybrid.contact[1], FootContact::Air);
}
