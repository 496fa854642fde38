//! The phase system and the impact solve, called alone (as a sequence solver that imposes the
//! phases of a step will call them), agree with the mechanics they stand on. The scene is the
//! heel-strike of `impulse_rule.rs`: the leading heel strikes (F) while the trailing foot is
//! flat and the walker rolls forward, so that with every contact held the trailing heel's
//! impulse is tensile.
//! - `resolve_impact` with the post-impact set imposed is eq. (15) on that set: its impulses
//!   are `biped-model`'s impact solve on the same constraints, the tensile one included, and
//!   nothing is released;
//! - under the impulse rule the same call releases the trailing heel, leaves the foot on its
//!   toe, and no normal impulse is left negative; `touchdown` gives that impact, labelled F;
//! - the phase system's right-hand side is the KKT solve (eq. 11) of its phase's constraints.

use biped_model::{Constraint, ConstraintSet, JointTorques, Leg, Point, RowId, Workspace};
use contact_phases::impact::{touchdown, Touchdown, TouchdownOptions};
use contact_phases::phase_system::{ankle_torques, hip_torque, WORK_INTEGRALS};
use contact_phases::section::solve_velocities;
use contact_phases::{
    resolve_impact, AnkleMode, ArrivalAnkle, FootContact, FootPoint, FullState, GuardKind,
    HybridState, ImpactOptions, ImpulseRule, KneeState, PaperLabel, PhaseSystem, PostImpactSet,
    Simulator, Unilateral, WalkerConfig,
};
use integrators::System;

mod common;
use common::theta2_for_heel_height;

struct Scene {
    sim: Simulator,
    q: Vec<f64>,
    qd: Vec<f64>,
    pre: HybridState,
}

fn scene() -> Scene {
    let mut cfg = WalkerConfig::preset("gait2").unwrap();
    cfg.hip_torque = Default::default();
    cfg.walker.ankle.k_a = 0.0;
    cfg.walker.ankle.k_b = 0.0;
    cfg.sim.arrival_ankle = ArrivalAnkle::Rigid;
    let sim = Simulator::new(cfg).unwrap();
    let w = sim.walker();
    let c = *w.coords();
    let heel = w.params().foot.heel;
    let th1 = -0.28;
    let th2 = theta2_for_heel_height(th1, 0.0, heel);
    let mut q = vec![0.0; w.dof()];
    q[c.x_h] = -th1.sin();
    q[c.y_h] = th1.cos();
    q[c.theta1] = th1;
    q[c.theta2] = th2;
    q[c.theta3.unwrap()] = 0.5 * (th1 + th2);
    q[c.theta2s.unwrap()] = th2;
    q[c.theta2f.unwrap()] = th2;
    let pre = HybridState {
        contact: [FootContact::Flat { heel: [-heel, 0.0] }, FootContact::Air],
        knee: KneeState::Latched,
        ankle: [AnkleMode::Loading, AnkleMode::Locked],
        armed: true,
    };
    let qd = solve_velocities(w, &pre, &q, &[(c.theta1, -1.2), (c.theta2, -1.2)]).unwrap();
    Scene { sim, q, qd, pre }
}

/// The contacts right after the strike, every one held.
fn all_held(s: &Scene) -> HybridState {
    let w = s.sim.walker();
    let at = w.position(Point::Heel(Leg::Two), &s.q).unwrap();
    let mut h = s.pre;
    h.contact[1] = FootContact::Heel { at: [at[0], 0.0] };
    h
}

fn value(list: &[(RowId, f64)], id: RowId) -> f64 {
    list.iter().find(|(r, _)| *r == id).unwrap().1
}

#[test]
fn an_imposed_post_impact_set_is_eq_15_on_that_set() {
    let s = scene();
    let w = s.sim.walker();
    let h = all_held(&s);
    let opts = ImpactOptions {
        post: PostImpactSet::Imposed,
        tol_impulse: 1e-9,
        arriving: Some((Leg::Two, FootPoint::Heel)),
        rigid_ankle: Some(Leg::Two),
    };
    let mut ws = Workspace::new();
    let out = resolve_impact(w, h, &s.q, &s.qd, &opts, &mut ws)
        .unwrap()
        .expect("an imposed set is never released");
    assert!(out.released.is_empty());
    assert_eq!(out.violation, 0.0);
    assert_eq!(out.hybrid, h);
    // The same rows, built by hand, solved by biped-model.
    let mut rows = h.constraints(w).unwrap().constraints().to_vec();
    rows.push(Constraint::FootLocked(Leg::Two));
    let set = ConstraintSet::new(w, &rows).unwrap();
    let direct = w.impact_solve(&s.q, &s.qd, &set).unwrap();
    assert_eq!(out.qd, direct.qd_plus);
    assert_eq!(out.impulses.len(), direct.impulses.len());
    for ((id, v), (name, d)) in out.impulses.iter().zip(&direct.impulses) {
        assert_eq!(id.to_string(), *name);
        assert_eq!(v, d, "{name}");
    }
    let heel1 = value(&out.impulses, RowId::Normal(Point::Heel(Leg::One)));
    assert!(
        heel1 < 0.0,
        "the imposed set keeps a tensile heel1: {heel1}"
    );
}

#[test]
fn the_impulse_rule_releases_the_tensile_heel() {
    let s = scene();
    let w = s.sim.walker();
    let opts = ImpactOptions {
        post: PostImpactSet::ImpulseRule,
        tol_impulse: 1e-9,
        arriving: Some((Leg::Two, FootPoint::Heel)),
        rigid_ankle: Some(Leg::Two),
    };
    let mut ws = Workspace::new();
    let out = resolve_impact(w, all_held(&s), &s.q, &s.qd, &opts, &mut ws)
        .unwrap()
        .expect("the arriving heel stays");
    assert_eq!(
        out.released,
        vec![Unilateral::Contact(Leg::One, FootPoint::Heel)]
    );
    assert!(matches!(out.hybrid.contact[0], FootContact::Toe { .. }));
    for (id, v) in &out.impulses {
        if matches!(id, RowId::Normal(_)) {
            assert!(*v >= -1e-9, "{id} = {v}");
        }
    }
    // `touchdown` makes the same contact and gives the same impact, labelled F.
    let state = FullState {
        t: 0.0,
        q: s.q.clone(),
        qd: s.qd.clone(),
        hybrid: s.pre,
    };
    let td = TouchdownOptions {
        arrival_ankle: ArrivalAnkle::Rigid,
        heel_strike_knee: Default::default(),
        tol_impulse: 1e-9,
        impulse_rule: ImpulseRule::All,
    };
    let Touchdown::Impact(hit) =
        touchdown(w, &state, Leg::Two, FootPoint::Heel, &td, &mut ws).unwrap()
    else {
        panic!("the heel strikes");
    };
    assert_eq!(hit.label, PaperLabel::F.into());
    assert!(!hit.foot_strike && hit.from_air);
    assert_eq!(hit.outcome.released, out.released);
    assert_eq!(hit.outcome.qd, out.qd);
    assert_eq!(hit.outcome.hybrid.ankle[1], AnkleMode::Loading);
}

#[test]
fn the_phase_system_is_the_kkt_solve_of_its_phase() {
    let s = scene();
    let w = s.sim.walker();
    let n = w.dof();
    let hip = hip_torque(w, &s.sim.config().hip_torque, &s.pre);
    let mut sys = PhaseSystem::new(w, &s.pre, hip, &s.sim.phase_options()).unwrap();
    assert!(sys.guard_kinds().contains(&GuardKind::Touchdown {
        leg: Leg::Two,
        point: FootPoint::Heel
    }));
    let mut y = s.q.clone();
    y.extend_from_slice(&s.qd);
    y.extend([0.0; WORK_INTEGRALS]);
    let mut dy = vec![0.0; y.len()];
    sys.rhs(0.0, &y, &mut dy);
    let tq: JointTorques = ankle_torques(w, &s.pre, &s.q, hip);
    let set = s.pre.constraints(w).unwrap();
    let kkt = w.kkt_solve(&s.q, &s.qd, &tq, &set).unwrap();
    assert_eq!(&dy[..n], &s.qd[..]);
    assert_eq!(&dy[n..2 * n], &kkt.qdd[..]);
    let lam: Vec<f64> = kkt.multipliers.iter().map(|m| m.1).collect();
    assert_eq!(sys.multipliers(), &lam[..]);
    assert_eq!(sys.constraints(), &set);
}

/// MODEL.md 6b variant 6 (`sim.impulse_rule = "new-contact"`): at the heel-strike of the
/// scene, where the paper's rule releases the pulling trailing heel, the new-contact rule keeps
/// every persisting contact through the impulse: the impact is eq. (15) on the full contact set
/// (solved here with `biped-model` directly from hand-built rows), the trailing heel's impulse
/// pulls, and nothing is released by the impulse.
#[test]
fn the_new_contact_rule_keeps_the_persisting_contacts_through_the_impulse() {
    let s = scene();
    let w = s.sim.walker();
    let state = FullState {
        t: 0.0,
        q: s.q.clone(),
        qd: s.qd.clone(),
        hybrid: s.pre,
    };
    let td = TouchdownOptions {
        arrival_ankle: ArrivalAnkle::Rigid,
        tol_impulse: 1e-9,
        impulse_rule: ImpulseRule::NewContact,
        heel_strike_knee: Default::default(),
    };
    let mut ws = Workspace::new();
    let Touchdown::Impact(hit) =
        touchdown(w, &state, Leg::Two, FootPoint::Heel, &td, &mut ws).unwrap()
    else {
        panic!("the heel strikes");
    };
    assert_eq!(hit.label, PaperLabel::F.into());
    assert!(
        hit.outcome.released.is_empty(),
        "{:?}",
        hit.outcome.released
    );
    assert!(matches!(
        hit.outcome.hybrid.contact[0],
        FootContact::Flat { .. }
    ));
    let h = all_held(&s);
    let mut rows = h.constraints(w).unwrap().constraints().to_vec();
    rows.push(Constraint::FootLocked(Leg::Two));
    let set = ConstraintSet::new(w, &rows).unwrap();
    let direct = w.impact_solve(&s.q, &s.qd, &set).unwrap();
    for (a, b) in hit.outcome.qd.iter().zip(&direct.qd_plus) {
        assert!((a - b).abs() <= 1e-9 * (1.0 + b.abs()), "{a} vs {b}");
    }
    let heel1 = value(&hit.outcome.impulses, RowId::Normal(Point::Heel(Leg::One)));
    let heel1_direct = direct
        .impulses
        .iter()
        .find(|(n, _)| n == "heel1.normal")
        .unwrap()
        .1;
    assert!((heel1 - heel1_direct).abs() <= 1e-9 * (1.0 + heel1.abs()));
    assert!(
        heel1 < 0.0,
        "the trailing heel pulls for the instant: {heel1}"
    );
    let heel2 = value(&hit.outcome.impulses, RowId::Normal(Point::Heel(Leg::Two)));
    assert!(heel2 > 0.0, "the arriving heel pushes: {heel2}");
}

/// Where the paper's rule releases nothing, the new-contact rule is the paper's rule, bit for
/// bit; where it releases a persisting contact, the new-contact rule keeps it. Over a grid of
/// pre-impact velocities of the scene (leg rates, both directions), both cases must occur.
#[test]
fn the_new_contact_rule_reduces_to_the_paper_rule_when_nothing_pulls() {
    let s = scene();
    let w = s.sim.walker();
    let c = *w.coords();
    let mut ws = Workspace::new();
    let (mut same, mut kept) = (0, 0);
    for i in 0..9 {
        for j in 0..9 {
            let r1 = -2.0 + 0.5 * i as f64;
            let r2 = -2.0 + 0.5 * j as f64;
            let Ok(qd) = solve_velocities(w, &s.pre, &s.q, &[(c.theta1, r1), (c.theta2, r2)])
            else {
                continue;
            };
            let state = FullState {
                t: 0.0,
                q: s.q.clone(),
                qd,
                hybrid: s.pre,
            };
            let run = |rule: ImpulseRule, ws: &mut Workspace| {
                let td = TouchdownOptions {
                    arrival_ankle: ArrivalAnkle::Rigid,
                    tol_impulse: 1e-9,
                    impulse_rule: rule,
                    heel_strike_knee: Default::default(),
                };
                touchdown(w, &state, Leg::Two, FootPoint::Heel, &td, ws).unwrap()
            };
            let (paper, new) = (
                run(ImpulseRule::All, &mut ws),
                run(ImpulseRule::NewContact, &mut ws),
            );
            match (&paper, &new) {
                (Touchdown::Impact(a), Touchdown::Impact(b)) if a.outcome.released.is_empty() => {
                    assert_eq!(a, b, "rates ({r1}, {r2})");
                    same += 1;
                }
                (Touchdown::Impact(a), Touchdown::Impact(b)) => {
                    assert!(b.outcome.released.is_empty(), "rates ({r1}, {r2})");
                    assert_eq!(b.outcome.hybrid.contact[0].kind(), s.pre.contact[0].kind());
                    assert!(a
                        .outcome
                        .released
                        .iter()
                        .all(|u| *u != Unilateral::Contact(Leg::Two, FootPoint::Heel)));
                    kept += 1;
                }
                _ => {}
            }
        }
    }
    eprintln!(
        "{same} impacts alike, {kept} where the new-contact rule keeps what the paper's releases"
    );
    assert!(same > 0 && kept > 0, "{same} alike, {kept} kept");
}

/// The energy ledger closes under the new-contact rule: the scene's step and three steps of
/// the `gait5` preset.
#[test]
fn the_ledger_closes_under_the_new_contact_rule() {
    let s = scene();
    let mut cfg = s.sim.config().clone();
    cfg.sim.impulse_rule = ImpulseRule::NewContact;
    let sim = Simulator::new(cfg).unwrap();
    let start = FullState {
        t: 0.0,
        q: s.q.clone(),
        qd: s.qd.clone(),
        hybrid: s.pre,
    };
    let (rec, _) = sim.step(&start).unwrap();
    let mut records = vec![rec];
    let mut cfg = WalkerConfig::preset("gait5").unwrap();
    cfg.sim.impulse_rule = ImpulseRule::NewContact;
    let sim = Simulator::new(cfg).unwrap();
    let run = sim.simulate(&sim.start_state().unwrap(), 3).unwrap();
    assert_eq!(run.steps.len(), 3, "gait5 walks under the new-contact rule");
    records.extend(run.steps);
    for r in &records {
        let res = r.ledger.residual / r.energy_scale;
        assert!(res.abs() < 1e-8, "{}: ledger residual {res:e}", r.sequence);
        assert!(r.ledger.impacts <= 0.0, "impacts only dissipate");
    }
}
