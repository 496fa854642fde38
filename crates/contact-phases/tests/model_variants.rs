//! MODEL.md 6b variants 2, 3 and 4 in the engine; each default is today's walker.
//!
//! - Variant 2 (`walker.foot.inertia`): walks with feet of their own inertia keep the energy
//!   ledger closed to 1e-8 of `M g l` (the inertia in the kinetic energy, the KKT and the
//!   impact solves alike), and change the walk; `inertia = 0.0` written out is the default walk
//!   exactly.
//! - Variant 3 (`sim.heel_strike_knee`): at a heel-strike where the latched knee's impulse
//!   pulls the shank forward, `unilateral` releases the knee: after the impact it flexes
//!   (`dkappa < 0`) from the lock angle, the impulse set is the latched one without the knee
//!   row so no more energy is lost (Bertrand), and Carnot's loss formula holds; where the knee
//!   impulse pushes into the stop both rules give the same impact. In a walk (gait3) the knee
//!   released at G and the ledger closes.
//! - Variant 4 (`walker.knee.lock_angle`): a walk with a flexed lock locks the knee at that
//!   angle (`|kappa - kappa_lock| <= 1e-9` after C, `knee2.lock` satisfied to 1e-9), the ledger
//!   closes; the section state with a flat trailing foot puts both ankles on the ground; the leg
//!   swap maps the bent swing leg onto the bent stance leg point by point.

use biped_model::{Leg, Point, RowId, Workspace};
use contact_phases::impact::{swap_legs, touchdown, Touchdown, TouchdownOptions};
use contact_phases::section::solve_velocities;
use contact_phases::{
    AnkleMode, ArrivalAnkle, ContactKind, FootContact, FootPoint, FullState, HeelStrikeKnee,
    HybridState, KneeState, PaperLabel, SectionEvent, Simulator, Unilateral, WalkerConfig,
};

fn ledger_closes(sim: &Simulator, steps: &[contact_phases::StepRecord]) {
    for s in steps {
        let r = s.ledger.residual / sim.energy_scale();
        assert!(r.abs() <= 1e-8, "step {}: residual {r:e} of M g l", s.index);
        assert!(s.ledger.impacts <= 0.0);
    }
}

#[test]
fn feet_with_inertia_walk_with_the_ledger_closed() {
    let base = {
        let sim = Simulator::new(WalkerConfig::preset("prototype").unwrap()).unwrap();
        sim.simulate(&sim.start_state().unwrap(), 2).unwrap()
    };
    for inertia in [1e-4, 2e-3] {
        let mut cfg = WalkerConfig::preset("prototype").unwrap();
        cfg.walker.foot.inertia = inertia;
        let sim = Simulator::new(cfg).unwrap();
        let run = sim.simulate(&sim.start_state().unwrap(), 3).unwrap();
        println!(
            "inertia {inertia}: {} steps, {}",
            run.steps.len(),
            run.steps[0].sequence
        );
        ledger_closes(&sim, &run.steps);
        let worst = run
            .steps
            .iter()
            .map(|s| (s.ledger.residual / s.energy_scale).abs())
            .fold(0.0, f64::max);
        println!("  worst ledger residual {worst:e} of M g l");
        assert_ne!(run.steps[0].section, base.steps[0].section);
    }
}

#[test]
fn zero_inertia_and_straight_lock_written_out_are_the_default_walk() {
    let text = WalkerConfig::preset_toml("gait3").unwrap();
    let explicit = text
        .replace("com = 0.025\n", "com = 0.025\ninertia = 0.0\n")
        .replace("rest_angle = 0.0\n", "rest_angle = 0.0\nlock_angle = 0.0\n")
        .replace("[sim]\n", "[sim]\nheel_strike_knee = \"latched\"\n");
    assert_ne!(explicit, text);
    let a = WalkerConfig::from_toml_str(text).unwrap();
    let b = WalkerConfig::from_toml_str(&explicit).unwrap();
    assert_eq!(a, b);
    let run = |c: WalkerConfig| {
        let sim = Simulator::new(c).unwrap();
        sim.simulate(&sim.start_state().unwrap(), 2).unwrap().steps
    };
    assert_eq!(run(a), run(b));
    // Unknown values are refused by name.
    let bad = text.replace("[sim]\n", "[sim]\nheel_strike_knee = \"loose\"\n");
    let err = WalkerConfig::from_toml_str(&bad).unwrap_err().to_string();
    assert!(err.contains("loose"), "{err}");
    let bad = text.replace("rest_angle = 0.0\n", "rest_angle = 0.0\nlock_angle = 0.2\n");
    let err = WalkerConfig::from_toml_str(&bad).unwrap_err().to_string();
    assert!(err.contains("knee.lock_angle"), "{err}");
}

/// A heel-strike of the swing heel from the air with the trailing foot on its toe (G), knee
/// latched, the stance leg at `th1` and the given leg rates.
fn heel_strike_scene(sim: &Simulator, th1: f64, rates: (f64, f64)) -> Option<FullState> {
    let w = sim.walker();
    let c = *w.coords();
    let p = w.params();
    let (heel, toe) = (p.foot.heel, p.foot.toe);
    // Trailing (stance) foot on its toe, tilted so that the toe is at the origin.
    let th1f: f64 = -0.2;
    // theta2 such that the swing heel (foot perpendicular to the shank) is at height 0.
    let hip_y = toe * (-th1f).sin() + th1.cos();
    let f = |th2: f64| hip_y - th2.cos() - heel * th2.sin();
    let (mut a, mut b) = (0.0, 1.0);
    if f(a) * f(b) > 0.0 {
        return None;
    }
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if f(a) * f(m) <= 0.0 {
            b = m;
        } else {
            a = m;
        }
    }
    let th2 = 0.5 * (a + b);
    let mut q = vec![0.0; w.dof()];
    q[c.x_h] = -toe * th1f.cos() - th1.sin();
    q[c.y_h] = hip_y;
    q[c.theta1] = th1;
    q[c.theta2] = th2;
    q[c.theta3.unwrap()] = 0.5 * (th1 + th2);
    q[c.theta2s.unwrap()] = th2;
    q[c.theta1f.unwrap()] = th1f;
    q[c.theta2f.unwrap()] = th2;
    let toe1 = w.position(Point::Toe(Leg::One), &q).unwrap();
    assert!(toe1[1].abs() < 1e-12);
    assert!(w.position(Point::Heel(Leg::Two), &q).unwrap()[1].abs() < 1e-12);
    let pre = HybridState {
        contact: [FootContact::Toe { at: [toe1[0], 0.0] }, FootContact::Air],
        knee: KneeState::Latched,
        ankle: [
            AnkleMode::HeelOff {
                delta_off: 0.0,
                tau_off: 0.0,
            },
            AnkleMode::Locked,
        ],
        armed: true,
    };
    let (r1, r2) = rates;
    // Three velocity degrees of freedom on the toe with the knee latched and the swing foot
    // locked: the leg rates, and the stance foot not rotating.
    let qd = solve_velocities(
        w,
        &pre,
        &q,
        &[(c.theta1, r1), (c.theta2, r2), (c.theta1f.unwrap(), 0.0)],
    )
    .ok()?;
    Some(FullState {
        t: 0.0,
        q,
        qd,
        hybrid: pre,
    })
}

#[test]
fn a_unilateral_knee_is_flexed_by_a_heel_strike_that_pulls_it() {
    let mut cfg = WalkerConfig::preset("gait3").unwrap();
    cfg.sim.arrival_ankle = ArrivalAnkle::Rigid;
    let sim = Simulator::new(cfg).unwrap();
    let w = sim.walker();
    let c = *w.coords();
    let (i2, i2s) = (c.theta2, c.theta2s.unwrap());
    let mut ws = Workspace::new();
    let opts = |k| TouchdownOptions {
        arrival_ankle: ArrivalAnkle::Rigid,
        heel_strike_knee: k,
        tol_impulse: 1e-9,
        impulse_rule: Default::default(),
    };
    let (mut flexed, mut held) = (0, 0);
    for th1 in [-0.35, -0.25, -0.15] {
        for r1 in [-1.5, -0.8, -0.3] {
            for r2 in [-2.0, -0.5, 0.5, 1.5] {
                let Some(state) = heel_strike_scene(&sim, th1, (r1, r2)) else {
                    continue;
                };
                let ke0 = w.kinetic_energy(&state.q, &state.qd).unwrap();
                let strike = |k| match touchdown(
                    w,
                    &state,
                    Leg::Two,
                    FootPoint::Heel,
                    &opts(k),
                    &mut Workspace::new(),
                ) {
                    Ok(Touchdown::Impact(hit)) => Some(hit),
                    _ => None,
                };
                let (Some(lat), Some(uni)) = (
                    strike(HeelStrikeKnee::Latched),
                    strike(HeelStrikeKnee::Unilateral),
                ) else {
                    continue;
                };
                let _ = &mut ws;
                let knee_impulse = lat
                    .outcome
                    .impulses
                    .iter()
                    .find(|(r, _)| *r == RowId::KneeLock)
                    .map(|(_, v)| *v)
                    .unwrap();
                let released = uni.outcome.released.contains(&Unilateral::Knee);
                if lat.outcome.released.is_empty() && knee_impulse > 1e-6 {
                    // The latch pulls: unilateral lets the knee go and the impact flexes it.
                    assert!(
                        released,
                        "th1 {th1} rates {r1} {r2}: {:?}",
                        uni.outcome.released
                    );
                    assert_eq!(uni.outcome.hybrid.knee, KneeState::Free);
                    let dk = uni.outcome.qd[i2s] - uni.outcome.qd[i2];
                    assert!(dk < 0.0, "dkappa {dk}");
                    assert!((state.q[i2s] - state.q[i2]).abs() < 1e-12);
                    let (kl, ku) = (
                        w.kinetic_energy(&state.q, &lat.outcome.qd).unwrap(),
                        w.kinetic_energy(&state.q, &uni.outcome.qd).unwrap(),
                    );
                    assert!(ku >= kl - 1e-12 * ke0, "Bertrand: {ku} < {kl}");
                    let jump: Vec<f64> = (0..w.dof())
                        .map(|k| state.qd[k] - uni.outcome.qd[k])
                        .collect();
                    let carnot = w.kinetic_energy(&state.q, &jump).unwrap();
                    assert!(((ke0 - ku) - carnot).abs() <= 1e-10 * ke0);
                    if flexed == 0 {
                        println!(
                            "th1 {th1}, rates ({r1}, {r2}): latched knee impulse {knee_impulse:.4} N m s; \
                             unilateral: knee released, dkappa+ = {dk:.4} rad/s, loss {:.5} J vs {:.5} J latched",
                            ke0 - ku,
                            ke0 - kl
                        );
                    }
                    flexed += 1;
                } else if knee_impulse < -1e-6 && !released {
                    // The stop pushes: both rules give the same impact, the knee latched.
                    assert_eq!(uni.outcome.qd, lat.outcome.qd);
                    assert_eq!(uni.outcome.hybrid.knee, KneeState::Latched);
                    held += 1;
                }
            }
        }
    }
    println!("{flexed} heel-strikes flexed the knee, {held} held it");
    assert!(flexed > 0 && held > 0, "{flexed} flexed, {held} held");
}

#[test]
fn in_a_walk_the_heel_strike_flexes_a_unilateral_knee() {
    let mut cfg = WalkerConfig::preset("gait3").unwrap();
    let sim0 = Simulator::new(cfg.clone()).unwrap();
    let run0 = sim0.simulate(&sim0.start_state().unwrap(), 1).unwrap();
    let g0 = run0.steps[0]
        .events
        .iter()
        .find(|e| e.label == Some(PaperLabel::G.into()))
        .expect("G under the default");
    let k0 = g0
        .impulses
        .iter()
        .find(|(r, _)| *r == RowId::KneeLock)
        .unwrap()
        .1;
    assert!(k0 > 0.0, "the latch pulls at G: {k0}");
    cfg.sim.heel_strike_knee = HeelStrikeKnee::Unilateral;
    let sim = Simulator::new(cfg).unwrap();
    let start = sim.start_state().unwrap();
    let run = sim.simulate(&start, 1).unwrap();
    let step = &run.steps[0];
    println!(
        "unilateral: {} ({:?})",
        step.sequence,
        step.failure.as_ref().map(|f| f.kind)
    );
    ledger_closes(&sim, &run.steps);
    let g = step
        .events
        .iter()
        .find(|e| e.label == Some(PaperLabel::G.into()))
        .expect("G");
    assert!(g.released.contains(&Unilateral::Knee), "{:?}", g.released);
    // Just after the strike the knee is free, at its lock angle, flexing.
    let (recs, post) = sim.step_to(&start, SectionEvent::HeelStrike).unwrap();
    ledger_closes(&sim, &recs);
    let post = post.expect("the heel-strike section");
    let c = *sim.walker().coords();
    let (i2, i2s) = (c.theta2, c.theta2s.unwrap());
    assert_eq!(post.hybrid.knee, KneeState::Free);
    assert!((post.q[i2s] - post.q[i2]).abs() < 1e-9);
    let dk = post.qd[i2s] - post.qd[i2];
    println!("gait3 G: latched knee impulse {k0:.4} N m s; unilateral dkappa+ = {dk:.4} rad/s");
    assert!(dk < 0.0);
}

#[test]
fn a_flexed_lock_angle_locks_the_knee_there() {
    let lock = -0.1;
    let mut cfg = WalkerConfig::preset("gait3").unwrap();
    cfg.walker.knee.lock_angle = lock;
    let sim = Simulator::new(cfg).unwrap();
    let w = sim.walker();
    let c = *w.coords();
    let (i2, i2s) = (c.theta2, c.theta2s.unwrap());
    let start = sim.start_state().unwrap();
    // The section state: the swing knee on its stop at the lock, the stance leg bent at it.
    assert!((start.q[i2s] - start.q[i2] - lock).abs() < 1e-15);
    let ankle1 = w.position(Point::Ankle(Leg::One), &start.q).unwrap();
    assert!(ankle1[0].abs() < 1e-15 && ankle1[1].abs() < 1e-15);
    let mut ws = Workspace::new();
    let set = start.hybrid.constraints(w).unwrap();
    let res = w
        .constraint_residual(&set, &start.q, &start.qd, &mut ws)
        .unwrap();
    assert!(res.position < 1e-12 && res.velocity < 1e-12, "{res:?}");
    let run = sim.simulate(&start, 1).unwrap();
    println!("lock {lock}: {}", run.steps[0].sequence);
    ledger_closes(&sim, &run.steps);
    let (recs, post) = sim.step_to(&start, SectionEvent::KneeLock).unwrap();
    ledger_closes(&sim, &recs);
    let post = post.expect("a knee lock C");
    assert_eq!(post.hybrid.knee, KneeState::Latched);
    let kappa = post.q[i2s] - post.q[i2];
    println!("after C: kappa = {kappa:.12} (lock {lock})");
    assert!((kappa - lock).abs() <= 1e-9);
    let set = post.hybrid.constraints(w).unwrap();
    let res = w
        .constraint_residual(&set, &post.q, &post.qd, &mut ws)
        .unwrap();
    assert!(res.position <= 1e-9 && res.velocity <= 1e-9, "{res:?}");
    assert!((post.qd[i2s] - post.qd[i2]).abs() <= 1e-9);
}

#[test]
fn with_a_lock_angle_the_sections_and_the_leg_swap_keep_the_geometry() {
    let lock = -0.15;
    let mut cfg = WalkerConfig::preset("gait2").unwrap();
    cfg.walker.knee.lock_angle = lock;
    let sim = Simulator::new(cfg).unwrap();
    let w = sim.walker();
    let c = *w.coords();
    let mut ws = Workspace::new();
    // A flat trailing foot: both ankles on the ground, every constraint held.
    for (trailing, z) in [
        (ContactKind::Flat, vec![0.2]),
        (ContactKind::Toe, vec![0.2, -0.25, -0.6, 0.0, 0.0]),
        (ContactKind::Air, vec![0.2, -0.3, -0.6, 1.0]),
    ] {
        let s = sim.state_from_section(trailing, &z).unwrap();
        let set = s.hybrid.constraints(w).unwrap();
        let res = w.constraint_residual(&set, &s.q, &s.qd, &mut ws).unwrap();
        assert!(
            res.position < 1e-12 && res.velocity < 1e-12,
            "{trailing:?}: {res:?}"
        );
        if trailing == ContactKind::Flat {
            let a2 = w.position(Point::Ankle(Leg::Two), &s.q).unwrap();
            assert!(a2[1].abs() < 1e-14, "{a2:?}");
        }
    }
    // The leg swap: leg 2 (latched at the lock) becomes leg 1 point by point, and back.
    let mut s = sim
        .state_from_section(ContactKind::Air, &[0.2, -0.3, -0.6, 1.0])
        .unwrap();
    s.hybrid.knee = KneeState::Latched;
    let before = s.clone();
    swap_legs(w, &mut s);
    for (a, b) in [
        (Point::Hip, Point::Hip),
        (Point::Knee(Leg::Two), Point::Knee(Leg::One)),
        (Point::Shank(Leg::Two), Point::Shank(Leg::One)),
        (Point::Ankle(Leg::Two), Point::Ankle(Leg::One)),
        (Point::Toe(Leg::Two), Point::Toe(Leg::One)),
        (Point::Ankle(Leg::One), Point::Ankle(Leg::Two)),
        (Point::Heel(Leg::One), Point::Heel(Leg::Two)),
    ] {
        let (pa, pb) = (
            w.position(a, &before.q).unwrap(),
            w.position(b, &s.q).unwrap(),
        );
        assert!(
            (pa[0] - pb[0]).abs() < 1e-14 && (pa[1] - pb[1]).abs() < 1e-14,
            "{a:?} -> {b:?}"
        );
        let (va, vb) = (
            w.velocity(a, &before.q, &before.qd).unwrap(),
            w.velocity(b, &s.q, &s.qd).unwrap(),
        );
        assert!((va[0] - vb[0]).abs() < 1e-13 && (va[1] - vb[1]).abs() < 1e-13);
    }
    assert!((s.q[c.theta2s.unwrap()] - s.q[c.theta2] - lock).abs() < 1e-15);
    let (k1, k0) = (
        w.kinetic_energy(&s.q, &s.qd).unwrap(),
        w.kinetic_energy(&before.q, &before.qd).unwrap(),
    );
    assert!((k1 - k0).abs() <= 1e-14 * k0, "{k1} vs {k0}");
}
