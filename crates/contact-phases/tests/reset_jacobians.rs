//! The reset Jacobians `R_x` of the general engine's events ([`event_jacobian`]) and the guard
//! gradients `g_x` ([`guard_gradient`]) against central differences of the engine's own code:
//! [`apply_event`] (the step loop's projection and event handling, leg swap included) and the
//! phase system's guard functions, at the crossings of one step of each preset and at
//! perturbed states near them.

use biped_model::{Constraint, ConstraintSet, Leg, Point, Workspace};
use contact_phases::heel_strike::{pre_impact_state, Configuration};
use contact_phases::phase_system::hip_torque;
use contact_phases::reset_jacobian::{
    apply_event, crossings, event_jacobian, guard_gradient, Crossing,
};
use contact_phases::{AnkleMode, FootContact, FootPoint, HybridState, KneeState};
use contact_phases::{ContactKind, FullState, GuardKind, PhaseSystem, Simulator, WalkerConfig};
use integrators::System;
use nalgebra::DMatrix;

mod sensitivity_common;
use sensitivity_common::{with_x, x_of};

const H: f64 = 1e-5;

fn sim(preset: &str) -> Simulator {
    Simulator::new(WalkerConfig::preset(preset).unwrap()).unwrap()
}

fn kinds(s: &FullState) -> (ContactKind, ContactKind, String) {
    (
        s.hybrid.contact[0].kind(),
        s.hybrid.contact[1].kind(),
        format!("{:?}", s.hybrid.knee),
    )
}

/// Central differences of `apply_event`'s state; `None` if the discrete outcome changes.
fn differences(sim: &Simulator, pre: &FullState, kind: GuardKind) -> Option<DMatrix<f64>> {
    let x = x_of(pre);
    let m = x.len();
    let base = apply_event(sim, pre, kind).ok()?;
    let mut d = DMatrix::zeros(m, m);
    for j in 0..m {
        let h = H * x[j].abs().max(1.0);
        let at = |s: f64| {
            let mut z = x.clone();
            z[j] += s * h;
            apply_event(sim, &with_x(pre, &z), kind).ok()
        };
        let (p, mm) = (at(1.0)?, at(-1.0)?);
        if kinds(&p.state) != kinds(&base.state)
            || kinds(&mm.state) != kinds(&base.state)
            || p.ended != base.ended
            || mm.ended != base.ended
        {
            return None;
        }
        let (xp, xm) = (x_of(&p.state), x_of(&mm.state));
        for i in 0..m {
            d[(i, j)] = (xp[i] - xm[i]) / (2.0 * h);
        }
    }
    Some(d)
}

fn rel(a: &DMatrix<f64>, d: &DMatrix<f64>) -> f64 {
    let scale = d.amax().max(1.0);
    (a - d).amax() / scale
}

fn name(c: &Crossing, ended: bool) -> String {
    let k = kinds(&c.pre);
    format!(
        "{:?} at [{:?},{:?},{}]{}",
        c.kind,
        k.0,
        k.1,
        k.2,
        if ended { " (foot-strike)" } else { "" }
    )
}

/// A deterministic small perturbation of the state (a few parts in 1e3), projected back
/// onto its phase's constraints (positions and velocities): the states the engine meets at
/// events lie on them to the integrator's drift.
fn nudge(sim: &Simulator, s: &FullState, k: usize) -> FullState {
    let mut x = x_of(s);
    for (i, v) in x.iter_mut().enumerate() {
        let r = ((i * 7 + k * 13) % 11) as f64 / 11.0 - 0.5;
        *v += 4e-3 * r;
    }
    let mut out = with_x(s, &x);
    let w = sim.walker();
    let set = s.hybrid.constraints(w).unwrap();
    let mut ws = Workspace::new();
    w.project_positions(&set, &mut out.q, 1e-14, 20, &mut ws)
        .unwrap();
    w.project_velocities(&set, &out.q, &mut out.qd, &mut ws)
        .unwrap();
    out
}

fn check_preset(preset: &str, worst: &mut Vec<(String, f64)>) {
    let sim = sim(preset);
    let start = sim.start_state().unwrap();
    let list = crossings(&sim, &start).unwrap();
    assert!(!list.is_empty());
    for c in &list {
        for k in 0..3 {
            let pre = if k == 0 {
                c.pre.clone()
            } else {
                nudge(&sim, &c.pre, k)
            };
            let Ok(j) = event_jacobian(&sim, &pre, c.kind) else {
                eprintln!("{preset}: {:?}: no Jacobian", c.kind);
                continue;
            };
            let Some(d) = differences(&sim, &pre, c.kind) else {
                eprintln!(
                    "{preset}: {:?} (state {k}): the outcome changes within the step",
                    c.kind
                );
                continue;
            };
            let e = rel(&j.rx, &d);
            let label = format!("{preset}: {}", name(c, j.outcome.ended));
            eprintln!("{label} (state {k}): {e:.2e}");
            worst.push((label, e));
        }
    }
}

#[test]
fn reset_jacobians_agree_with_differences_of_the_engine() {
    let mut worst = Vec::new();
    for preset in ["gait5", "gait3", "prototype"] {
        check_preset(preset, &mut worst);
    }
    let bad: Vec<_> = worst.iter().filter(|(_, e)| *e > 1e-7).collect();
    assert!(bad.is_empty(), "{bad:#?}");
}

/// A state of the phase of `hybrid` with the point `down` on the ground (the extra row
/// `PointHeight`), from `base`'s configuration by the projection, and `base`'s velocities
/// projected onto the phase's constraints, turned round if `down` does not descend.
fn constructed(sim: &Simulator, base: &FullState, hybrid: HybridState, down: Point) -> FullState {
    let w = sim.walker();
    let mut list = hybrid.constraints(w).unwrap().constraints().to_vec();
    list.push(Constraint::PointHeight {
        point: down,
        height: 0.0,
    });
    let set = ConstraintSet::new(w, &list).unwrap();
    let mut ws = Workspace::new();
    let mut q = base.q.clone();
    w.project_positions(&set, &mut q, 1e-14, 50, &mut ws)
        .unwrap();
    let mut qd = base.qd.clone();
    let phase = hybrid.constraints(w).unwrap();
    w.project_velocities(&phase, &q, &mut qd, &mut ws).unwrap();
    if w.velocity(down, &q, &qd).unwrap()[1] > 0.0 {
        qd.iter_mut().for_each(|v| *v = -*v);
    }
    FullState {
        t: base.t,
        q,
        qd,
        hybrid,
    }
}

fn find(list: &[Crossing], f: impl Fn(&Crossing) -> bool) -> FullState {
    list.iter().find(|c| f(c)).expect("crossing").pre.clone()
}

fn check_state(sim: &Simulator, what: &str, pre: &FullState, kind: GuardKind) -> f64 {
    let j = event_jacobian(sim, pre, kind).unwrap();
    let d = differences(sim, pre, kind).expect("a stable outcome");
    let e = rel(&j.rx, &d);
    let post = &j.outcome.state;
    eprintln!(
        "{what}: {kind:?} at {:?} -> {:?}{}: {e:.2e}",
        kinds(pre),
        kinds(post),
        if j.outcome.ended {
            " (foot-strike)"
        } else {
            ""
        }
    );
    e
}

/// Foot-strikes with a flat trailing foot (K) and on a trailing toe (L), and a heel-strike on
/// a flat trailing foot (F), which the presets' walks do not reach: the states built from
/// theirs by the projection.
#[test]
fn constructed_impacts_agree_with_differences() {
    let sim = sim("gait5");
    let w = sim.walker();
    let list = crossings(&sim, &sim.start_state().unwrap()).unwrap();
    let i_state = find(&list, |c| {
        matches!(
            c.kind,
            GuardKind::Release {
                leg: Leg::One,
                point: FootPoint::Toe,
                ..
            }
        )
    });
    let mut worst: f64 = 0.0;
    // F: trailing flat, the swing heel on the ground.
    let td = |pt| GuardKind::Touchdown {
        leg: Leg::Two,
        point: pt,
    };
    // The heel-strike's pre-impact state of `heel_strike` (phase D, the swing heel on the
    // ground, the ankles 0.6 l apart), in a descending direction of the heel's velocity where
    // it is an impact (not a graze).
    let f = (0..18)
        .find_map(|k| {
            let phi = 185.0 + 10.0 * k as f64;
            let config = Configuration {
                step: 0.6,
                pitch: 0.0,
            };
            let mut s = pre_impact_state(w, config, phi, 1.0).ok()?;
            s.hybrid.armed = true;
            let out = apply_event(&sim, &s, td(FootPoint::Heel)).ok()?;
            (out.state.hybrid.contact[1] != FootContact::Air
                && differences(&sim, &s, td(FootPoint::Heel)).is_some())
            .then_some(s)
        })
        .expect("a heel-strike impact");
    let h = f.hybrid;
    worst = worst.max(check_state(&sim, "F", &f, td(FootPoint::Heel)));
    for (k, seed) in [1usize, 2].iter().enumerate() {
        let s = nudge(&sim, &f, *seed);
        let s = constructed(&sim, &s, s.hybrid, Point::Heel(Leg::Two));
        worst = worst.max(check_state(
            &sim,
            &format!("F nudged {k}"),
            &s,
            td(FootPoint::Heel),
        ));
    }
    // K: trailing flat, the swing foot on its heel, its toe coming down.
    let heel2 = w.position(Point::Heel(Leg::Two), &f.q).unwrap();
    let mut hk = h;
    hk.contact[1] = FootContact::Heel { at: heel2 };
    hk.ankle[1] = AnkleMode::Loading;
    hk.knee = KneeState::Latched;
    let k = constructed(&sim, &f, hk, Point::Toe(Leg::Two));
    worst = worst.max(check_state(&sim, "K", &k, td(FootPoint::Toe)));
    // L: on the trailing toe, the swing foot on its heel.
    let l = constructed(&sim, &i_state, i_state.hybrid, Point::Toe(Leg::Two));
    worst = worst.max(check_state(&sim, "L", &l, td(FootPoint::Toe)));
    let l2 = nudge(&sim, &l, 3);
    let l2 = constructed(&sim, &l2, l2.hybrid, Point::Toe(Leg::Two));
    worst = worst.max(check_state(&sim, "L nudged", &l2, td(FootPoint::Toe)));
    assert!(worst < 1e-7, "worst {worst:e}");
}

/// The heel-off mode's constant `c = tau_off + K_a delta_off` of a heel release from ankle
/// mode 2 ([`EventJacobian::heel_off`]) against central differences.
#[test]
fn heel_off_constant_agrees_with_differences() {
    let sim = sim("gait5");
    let a = sim.walker().params().ankle;
    let list = crossings(&sim, &sim.start_state().unwrap()).unwrap();
    let mut pre = find(&list, |c| {
        matches!(
            c.kind,
            GuardKind::Release {
                leg: Leg::One,
                point: FootPoint::Heel,
                ..
            }
        )
    });
    let kind = list.iter().find(|c| c.pre == pre).map(|c| c.kind).unwrap();
    let mut worst: f64 = 0.0;
    for mode in [AnkleMode::Stiff, AnkleMode::Loading] {
        pre.hybrid.ankle[0] = mode;
        let j = event_jacobian(&sim, &pre, kind).unwrap();
        let row = j.heel_off[0].clone().expect("a heel-off");
        let c_of = |s: &FullState| match s.hybrid.ankle[0] {
            AnkleMode::HeelOff { delta_off, tau_off } => tau_off + a.k_a * delta_off,
            m => panic!("mode {m:?}"),
        };
        let x = x_of(&pre);
        let scale = row.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        for jcol in 0..x.len() {
            let h = H * x[jcol].abs().max(1.0);
            let at = |s: f64| {
                let mut z = x.clone();
                z[jcol] += s * h;
                c_of(&apply_event(&sim, &with_x(&pre, &z), kind).unwrap().state)
            };
            let d = (at(1.0) - at(-1.0)) / (2.0 * h);
            worst = worst.max((d - row[jcol]).abs() / scale);
        }
        eprintln!("heel-off from {mode:?}: worst {worst:.2e}, |dc/dx| {scale:.3e}");
    }
    assert!(worst < 1e-7, "worst {worst:e}");
}

/// Every guard of every phase of the walks against central differences of its value
/// (`eval_guards`; the force guards through the KKT solve).
#[test]
fn guard_gradients_agree_with_differences() {
    let mut worst: Vec<(String, f64)> = Vec::new();
    for preset in ["gait5", "compass-gait"] {
        let sim = sim(preset);
        let w = sim.walker();
        let n = w.dof();
        let list = crossings(&sim, &sim.start_state().unwrap()).unwrap();
        for c in &list {
            let hip = hip_torque(w, &sim.config().hip_torque, &c.pre.hybrid);
            let mut sys = PhaseSystem::new(w, &c.pre.hybrid, hip, &sim.phase_options()).unwrap();
            let dim = sys.dim();
            let kinds = sys.guard_kinds().to_vec();
            let x = x_of(&c.pre);
            let mut y = vec![0.0; dim];
            for (gi, kind) in kinds.iter().enumerate() {
                let Ok(g) = guard_gradient(&sys, *kind, &x) else {
                    eprintln!("{preset}: {kind:?}: none");
                    continue;
                };
                let mut err: f64 = 0.0;
                let scale = g.iter().fold(1e-300f64, |m, v| m.max(v.abs()));
                for j in 0..2 * n {
                    let h = H * x[j].abs().max(1.0);
                    let mut val = |s: f64| {
                        y[..2 * n].copy_from_slice(&x);
                        y[j] += s * h;
                        let mut out = vec![0.0; kinds.len()];
                        sys.eval_guards(0.0, &y, &mut out);
                        out[gi]
                    };
                    let d = (val(1.0) - val(-1.0)) / (2.0 * h);
                    err = err.max((d - g[j]).abs() / scale);
                }
                eprintln!("{preset}: {kind:?} in {:?}: {err:.2e}", kinds_of(&c.pre));
                worst.push((format!("{preset}: {kind:?}"), err));
            }
        }
    }
    let bad: Vec<_> = worst.iter().filter(|(_, e)| *e > 1e-7).collect();
    assert!(bad.is_empty(), "{bad:#?}");
}

fn kinds_of(s: &FullState) -> (ContactKind, ContactKind, String) {
    kinds(s)
}

/// Bad inputs are typed errors, not panics.
#[test]
fn bad_inputs_are_typed_errors() {
    use contact_phases::reset_jacobian::{saltation, ResetJacobianError};
    use contact_phases::variational::{segment_sensitivity, Anchors};
    let sim = sim("gait5");
    let start = sim.start_state().unwrap();
    let mut short = start.clone();
    short.q.pop();
    assert!(event_jacobian(&sim, &short, GuardKind::Arm).is_err());
    assert!(apply_event(&sim, &short, GuardKind::Arm).is_err());
    assert!(crossings(&sim, &short).is_err());
    assert!(matches!(
        event_jacobian(&sim, &start, GuardKind::PadSettled),
        Err(ResetJacobianError::Unsupported(_))
    ));
    assert!(apply_event(&sim, &start, GuardKind::PadLeft).is_err());
    assert!(matches!(
        event_jacobian(
            &sim,
            &start,
            GuardKind::Fall {
                leg: Leg::One,
                upper: true
            }
        ),
        Err(ResetJacobianError::Unsupported(_))
    ));
    let w = sim.walker();
    let hip = hip_torque(w, &sim.config().hip_torque, &start.hybrid);
    let sys = PhaseSystem::new(w, &start.hybrid, hip, &sim.phase_options()).unwrap();
    assert!(guard_gradient(&sys, GuardKind::KneeLock, &[0.0; 3]).is_err());
    assert!(guard_gradient(
        &sys,
        GuardKind::Release {
            leg: Leg::One,
            point: FootPoint::Heel,
            row: 99
        },
        &x_of(&start)
    )
    .is_err());
    let eye = DMatrix::identity(2, 2);
    assert!(matches!(
        saltation(&eye, &[1.0, 0.0], &[0.0, 1.0], &[0.0, 1.0]),
        Err(ResetJacobianError::Grazing { .. })
    ));
    assert!(saltation(&eye, &[1.0], &[0.0, 1.0], &[0.0, 1.0]).is_err());
    assert!(segment_sensitivity(&sim, &start, &DMatrix::zeros(3, 1), Anchors::Fixed).is_err());
    assert!(segment_sensitivity(&sim, &short, &DMatrix::zeros(16, 1), Anchors::Fixed).is_err());
}
