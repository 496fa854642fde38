//! MODEL.md 6b variant 5, a compliant heel pad at touchdown (`sim.heel_pad`).
//!
//! - In the limit of a stiff pad with high friction the pad phase tends to the rigid impact:
//!   from the same section state, the velocities just after the hand-over to the rigid
//!   contact approach those just after the rigid heel-strike as the stiffness rises (1e5 to
//!   1e8 N/m^1.5), and the pad phase gets shorter;
//!   and the pad's energy loss tends to the rigid impact's;
//! - the energy ledger closes (1e-8 of `M g l`) with the pad's work booked (its `pad` term,
//!   negative) over walks with rigid and spring arriving ankles, soft and stiff pads, and a
//!   trailing contact released by its force during the pad phase;
//! - `[sim] heel_pad = { ... }` is read from TOML, refused by field name out of its domain,
//!   refused with point feet; absent, nothing changes (no `pad` term written in the ledger;
//!   the default outputs are checked byte for byte against the binary of before the
//!   variants).

use contact_phases::{
    ArrivalAnkle, HeelPad, PaperLabel, PhaseError, SectionEvent, Simulator, WalkerConfig,
};

fn config(pad: Option<HeelPad>) -> WalkerConfig {
    let mut cfg = WalkerConfig::preset("gait3").unwrap();
    cfg.sim.heel_pad = pad;
    cfg
}

fn pad(stiffness: f64) -> HeelPad {
    HeelPad {
        stiffness,
        damping: 20.0,
        friction: 10.0,
        settle_speed: 1e-3,
        slip_speed: 1e-4,
    }
}

#[test]
fn a_stiff_pad_tends_to_the_rigid_impact() {
    let rigid = Simulator::new(config(None)).unwrap();
    let start = rigid.start_state().unwrap();
    let (recs, post) = rigid.step_to(&start, SectionEvent::HeelStrike).unwrap();
    let post = post.expect("a rigid heel-strike");
    let t_rigid = post.t;
    let label = recs.last().unwrap().stopped_at;
    let rigid_loss = recs
        .last()
        .unwrap()
        .events
        .iter()
        .find(|e| e.label == label)
        .unwrap()
        .energy_change;
    println!(
        "rigid: {} at t = {t_rigid:.6} s ({label:?}), impact energy {rigid_loss:.4} J",
        recs[0].sequence
    );
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let mut errors = Vec::new();
    let mut losses = Vec::new();
    for k in [1e5, 1e6, 1e7, 1e8] {
        let sim = Simulator::new(config(Some(pad(k)))).unwrap();
        let (recs, after) = sim.step_to(&start, SectionEvent::HeelStrike).unwrap();
        let rec = recs.last().unwrap();
        let after = after.unwrap_or_else(|| panic!("k {k}: {:?}", rec.failure));
        for r in &recs {
            let res = r.ledger.residual / r.energy_scale;
            assert!(res.abs() <= 1e-8, "k {k}: ledger residual {res:e}");
            assert!(r.ledger.pad < 0.0, "k {k}: pad {}", r.ledger.pad);
        }
        assert_eq!(rec.stopped_at, label);
        let dv: Vec<f64> = (0..post.qd.len())
            .map(|i| after.qd[i] - post.qd[i])
            .collect();
        let err = norm(&dv) / norm(&post.qd);
        let contact = rec
            .events
            .iter()
            .find(|e| e.kind == "pad-contact heel2")
            .expect("pad contact");
        let duration = after.t - (contact.t + rec.t_start);
        println!(
            "k = {k:e}: {}; pad phase {:.2} ms, |qd - qd_rigid| / |qd_rigid| = {err:.3e}, pad energy {:.4} J, rigid hand-over {:.2e} J",
            rec.sequence,
            1e3 * duration,
            rec.ledger.pad,
            rec.events.iter().find(|e| e.label == Some(PaperLabel::G.into()) || e.label == Some(PaperLabel::F.into())).map_or(f64::NAN, |e| e.energy_change),
        );
        errors.push((k, err, duration));
        losses.push((rec.ledger.pad - rigid_loss).abs() / rigid_loss.abs());
    }
    println!("pad energy vs the rigid impact's, relative: {losses:?}");
    for w in losses.windows(2) {
        assert!(w[1] < w[0], "{losses:?}");
    }
    for w in errors.windows(2) {
        assert!(w[1].1 < w[0].1, "stiffer is closer: {errors:?}");
        assert!(w[1].2 < w[0].2, "stiffer is shorter: {errors:?}");
    }
    assert!(errors.last().unwrap().1 < 0.05, "{errors:?}");
}

#[test]
fn the_ledger_closes_with_the_pad_booked() {
    let mut pads = 0;
    let mut released_on_pad = 0;
    for arrival in [ArrivalAnkle::Rigid, ArrivalAnkle::Spring] {
        for k in [1e5, 1e6, 1e7] {
            for d in [-2.0, -1.0] {
                let mut cfg = config(Some(HeelPad {
                    damping: 1.0,
                    friction: 1.0,
                    ..pad(k)
                }));
                cfg.hip_torque.d = d;
                cfg.sim.arrival_ankle = arrival;
                let sim = Simulator::new(cfg).unwrap();
                let run = sim.simulate(&sim.start_state().unwrap(), 3).unwrap();
                for s in &run.steps {
                    let r = s.ledger.residual / s.energy_scale;
                    assert!(
                        r.abs() <= 1e-8,
                        "{arrival:?} k {k:e} d {d} step {}: {r:e}",
                        s.index
                    );
                    assert!(s.ledger.pad <= 0.0);
                    let kinds: Vec<String> = s.events.iter().map(|e| e.kind.to_string()).collect();
                    if kinds.iter().any(|k| k == "pad-contact heel2") {
                        pads += 1;
                    }
                    // A trailing contact released by its force while the heel is on its pad.
                    let mut on_pad = false;
                    for k in &kinds {
                        if k == "pad-contact heel2" {
                            on_pad = true;
                        } else if k == "pad-left heel2" || k == "touchdown heel2" {
                            on_pad = false;
                        } else if on_pad && k.starts_with("release ") && k.ends_with('1') {
                            released_on_pad += 1;
                        }
                    }
                }
            }
        }
    }
    println!("{pads} steps with a pad contact, {released_on_pad} trailing releases on the pad");
    assert!(pads >= 6 && released_on_pad >= 1);
}

#[test]
fn the_pad_is_configured_in_sim_and_checked_by_field() {
    let text = WalkerConfig::preset_toml("gait3").unwrap();
    let with = text.replace(
        "[sim]\n",
        "[sim]\nheel_pad = { stiffness = 1e6, damping = 2.0, friction = 1.0 }\n",
    );
    let cfg = WalkerConfig::from_toml_str(&with).unwrap();
    let p = cfg.sim.heel_pad.unwrap();
    assert_eq!((p.stiffness, p.damping, p.friction), (1e6, 2.0, 1.0));
    assert_eq!((p.settle_speed, p.slip_speed), (1e-3, 1e-4));
    // Round trip.
    let back = WalkerConfig::from_toml_str(&cfg.to_toml_string().unwrap()).unwrap();
    assert_eq!(back, cfg);
    // Unknown fields are refused.
    let bad = with.replace("friction = 1.0", "friction = 1.0, restitution = 0.5");
    assert!(WalkerConfig::from_toml_str(&bad).is_err());
    // Out of domain, by name.
    for (edit, field) in [
        (
            HeelPad {
                stiffness: 0.0,
                ..p
            },
            "sim.heel_pad.stiffness",
        ),
        (HeelPad { damping: -1.0, ..p }, "sim.heel_pad.damping"),
        (
            HeelPad {
                friction: f64::NAN,
                ..p
            },
            "sim.heel_pad.friction",
        ),
        (
            HeelPad {
                settle_speed: 0.0,
                ..p
            },
            "sim.heel_pad.settle_speed",
        ),
        (
            HeelPad {
                slip_speed: 2.0,
                ..p
            },
            "sim.heel_pad.slip_speed",
        ),
    ] {
        let mut c = cfg.clone();
        c.sim.heel_pad = Some(edit);
        match c.validate() {
            Err(PhaseError::Invalid { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{field}: {other:?}"),
        }
    }
    let mut cg = WalkerConfig::preset("compass-gait").unwrap();
    cg.sim.heel_pad = Some(p);
    assert!(matches!(
        cg.validate(),
        Err(PhaseError::Invalid {
            field: "sim.heel_pad.stiffness",
            ..
        })
    ));
    // Absent: the ledger writes no pad term.
    let sim = Simulator::new(WalkerConfig::preset("gait3").unwrap()).unwrap();
    let run = sim.simulate(&sim.start_state().unwrap(), 1).unwrap();
    let json = toml::to_string(&run.steps[0].ledger).unwrap();
    assert!(!json.contains("pad"), "{json}");
    assert!(WalkerConfig::preset("gait3")
        .unwrap()
        .to_toml_string()
        .unwrap()
        .find("heel_pad")
        .is_none());
}

/// The pad replaces the heel-strike's impact, not the rigid rule's grazes: the `gait5`
/// preset's swing heel touches the ground in mid-swing with an impulse that would pull (a
/// graze: the rigid engine lets it scuff on), and with a rigid-ankle pad that touchdown is a
/// graze too, at the same instant, so the step walks the preset's gait 5 (`G` the pad
/// phase). Before this rule the graze became a pad contact and no step walked gait 5.
#[test]
fn a_graze_of_the_rigid_rule_is_a_graze_under_the_pad_too() {
    use biped_model::{Leg, Point};
    use contact_phases::event::EventKind;
    let heel2 = Point::Heel(Leg::Two);
    let grazes = |rec: &contact_phases::StepRecord| -> Vec<f64> {
        rec.events
            .iter()
            .filter(|e| e.kind == EventKind::Graze(heel2))
            .map(|e| e.t)
            .collect()
    };
    let rigid_cfg = WalkerConfig::preset("gait5").unwrap();
    let rigid = Simulator::new(rigid_cfg.clone()).unwrap();
    let start = rigid.start_state().unwrap();
    let (r0, _) = rigid.step(&start).unwrap();
    let g0 = grazes(&r0);
    assert_eq!(
        g0.len(),
        1,
        "the preset's step grazes once: {:?}",
        r0.events
    );
    let mut cfg = rigid_cfg;
    cfg.sim.heel_pad = Some(HeelPad::new(1e6, 150.0, 1.0));
    let padded = Simulator::new(cfg).unwrap();
    let (r1, _) = padded.step(&start).unwrap();
    assert_eq!(grazes(&r1), g0, "the same graze, at the same instant");
    assert!(r1.failure.is_none(), "{:?}", r1.failure);
    assert_eq!(r1.gait.gait, Some(5), "{}", r1.sequence);
    assert_eq!(r1.gait.sequence, r0.gait.sequence);
    assert!(
        r1.ledger.pad < 0.0,
        "the pad phase dissipates: {:?}",
        r1.ledger
    );
}
