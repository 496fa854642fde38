//! A heel-strike F on a flat trailing foot over every direction of the arriving heel's velocity
//! (paper eq. 15 with the impulse rule; MODEL.md 6 "Impacts" and 6b), by
//! `contact_phases::heel_strike` (which calls the engine's `touchdown`).
//!
//! What is swept (the module docs of `heel_strike` say it in full): the seven-link walker of
//! Table I (`WalkerParams::seven_link`, M = 10 kg, l = 1 m, foot heel 0.10 / toe 0.15 from the
//! ankle), phase D before the impact (trailing foot flat, ankle at the origin; swing knee
//! latched straight; body bisecting), the swing heel on the ground with the ankles
//! `step` = 0.20, 0.25, ..., 0.90 l apart, the swing foot at `pitch` = -0.1, 0, 0.2, 0.4 rad
//! from its shank's perpendicular (0 is the model's own arriving foot, locked perpendicular in
//! the air), the heel velocity in every direction `phi` of [0, 360) degrees (0 = forward,
//! 270 = straight down; `sin phi < 0` descends), the arriving ankle `Rigid` and `Spring`.
//!
//! (a) The structural fact: the impulses are linear in the heel velocity, so the outcome
//!     depends on its direction only; speed, stiffness and M do not enter (the impulses scale
//!     with M). Torques are no argument of `touchdown`: eq. (15) has no force term, there is
//!     nothing to vary.
//! (b) Moment balance about the trailing ankle with every contact held: the trailing foot is at
//!     rest before and after the impact, so the impulses on it have no net moment about its
//!     ankle. Its ankle is a spring (no impulsive torque) and lies on the sole line (the
//!     tangential impulses at heel and toe pass through it); the ankle's joint impulse passes
//!     through it. What is left: `-l_fh I_heel1 + l_ft I_toe1 = 0`, so
//!     `I_heel1 / I_toe1 = l_ft / l_fh` = 0.15 / 0.10 = 1.5, both of one sign, that of the
//!     vertical impulse `R_y = I_heel1 + I_toe1` the foot passes to the leg. The walker's
//!     angular momentum about the arriving heel changes by the moment of those two impulses,
//!     `-(x_heel2 - x_ankle1) R_y` (the tangential ones lie on the ground line through the
//!     heel). With a rigid arriving ankle every contact held stops the walker dead (8 rows on
//!     8 coordinates), so F H, which keeps them all, needs that momentum >= 0 before.
//! (c) The sectors, by bisection on a 0.25 degree grid and, independently, from the closed-form
//!     candidates of `sectors_exact`; what the standard grid gives is asserted as measured.
//!
//! The finer sweep (`#[ignore]`d): `cargo test --release -p contact-phases --test
//! heel_strike_sectors -- --ignored`.

use biped_model::{Leg, Point, RowId, Walker, WalkerParams, Workspace};
use contact_phases::heel_strike::{
    sectors_by_bisection, sectors_exact, sweep, ConfigSectors, Configuration, Outcome, Scene,
    Sector, Strike, SweepSpec,
};
use contact_phases::impact::arrival;
use contact_phases::{
    resolve_impact, ArrivalAnkle, FootPoint, FullState, ImpactOptions, PostImpactSet,
};

const MODES: [ArrivalAnkle; 2] = [ArrivalAnkle::Rigid, ArrivalAnkle::Spring];

fn walker() -> Walker {
    Walker::new(WalkerParams::seven_link()).unwrap()
}

/// Directions off the sector boundaries (none within 0.01 degrees of one, checked below).
fn directions() -> Vec<f64> {
    (0..36).map(|k| 3.7 + 10.0 * k as f64).collect()
}

fn configurations() -> Vec<Configuration> {
    let mut v = Vec::new();
    for step in [0.2, 0.55, 0.9] {
        for pitch in [-0.1, 0.0, 0.4] {
            v.push(Configuration { step, pitch });
        }
    }
    v
}

fn max_abs(list: &[(RowId, f64)]) -> f64 {
    list.iter().fold(0.0, |m, x| m.max(x.1.abs()))
}

/// `b = factor * a`, row by row, to `1e-9` of the largest impulse.
fn assert_scaled(a: &[(RowId, f64)], b: &[(RowId, f64)], factor: f64, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}");
    let scale = max_abs(b).max(1e-300);
    for ((ra, va), (rb, vb)) in a.iter().zip(b) {
        assert_eq!(ra, rb, "{what}");
        assert!(
            (vb - factor * va).abs() <= 1e-9 * scale,
            "{what}: {ra} {vb} vs {factor} x {va}"
        );
    }
}

fn strike(w: &Walker, c: Configuration, mode: ArrivalAnkle, speed: f64, phi: f64) -> Strike {
    let mut ws = Workspace::new();
    Scene::new(w, c, mode, speed, 1e-9)
        .unwrap()
        .strike(phi, &mut ws)
        .unwrap()
}

fn near_a_boundary(w: &Walker, c: Configuration, mode: ArrivalAnkle, phi: f64) -> bool {
    let mut ws = Workspace::new();
    let scene = Scene::new(w, c, mode, 1.0, 1e-9).unwrap();
    let (sectors, _) = sectors_exact(&scene, &mut ws).unwrap();
    sectors
        .iter()
        .any(|s| (s.from - phi).abs() < 0.01 || (s.to - phi).abs() < 0.01)
}

#[test]
fn impulses_are_linear_in_the_heel_velocity() {
    let w = walker();
    for c in configurations() {
        for mode in MODES {
            for phi in directions() {
                assert!(!near_a_boundary(&w, c, mode, phi), "{c:?} {mode:?} {phi}");
                let one = strike(&w, c, mode, 1.0, phi);
                let what = format!("{c:?} {mode:?} phi {phi}");
                for factor in [2.0, 0.3, 7.0] {
                    let other = strike(&w, c, mode, factor, phi);
                    assert_eq!(other.outcome, one.outcome, "{what} x{factor}");
                    assert_scaled(&one.impulses, &other.impulses, factor, &what);
                    assert_scaled(&one.held, &other.held, factor, &what);
                }
            }
        }
    }
}

#[test]
fn the_outcome_does_not_depend_on_stiffness_gravity_or_mass() {
    let base = walker();
    let mut variants: Vec<(String, WalkerParams, f64)> = Vec::new();
    for (k_a, k_b) in [(0.0, 0.0), (20.0, 36.0), (500.0, 900.0)] {
        let mut p = WalkerParams::seven_link();
        p.ankle.k_a = k_a;
        p.ankle.k_b = k_b;
        p.knee.stiffness = 0.01 * k_a;
        variants.push((format!("K = ({k_a}, {k_b})"), p, 1.0));
    }
    for m in [4.0, 70.0] {
        let mut p = WalkerParams::seven_link();
        p.total_mass = m;
        variants.push((format!("M = {m} kg"), p, m / 10.0));
    }
    let mut p = WalkerParams::seven_link();
    p.gravity = 1.62;
    variants.push(("g = 1.62".into(), p, 1.0));
    for (name, params, mass_factor) in variants {
        let w = Walker::new(params).unwrap();
        for c in configurations() {
            for mode in MODES {
                for phi in directions() {
                    let a = strike(&base, c, mode, 1.0, phi);
                    let b = strike(&w, c, mode, 1.0, phi);
                    let what = format!("{name}: {c:?} {mode:?} phi {phi}");
                    assert_eq!(a.outcome, b.outcome, "{what}");
                    assert_scaled(&a.impulses, &b.impulses, mass_factor, &what);
                    assert_scaled(&a.held, &b.held, mass_factor, &what);
                }
            }
        }
    }
}

#[test]
fn the_trailing_foot_passes_no_moment_about_its_ankle() {
    let w = walker();
    let (l_fh, l_ft) = (w.params().foot.heel, w.params().foot.toe);
    assert_eq!((l_fh, l_ft), (0.10, 0.15));
    let mut ws = Workspace::new();
    let mut rigid_fh = 0;
    for c in configurations() {
        for mode in MODES {
            let scene = Scene::new(&w, c, mode, 1.0, 1e-9).unwrap();
            for k in 0..72 {
                let phi = 2.3 + 5.0 * k as f64;
                let s = scene.strike(phi, &mut ws).unwrap();
                let (h1, t1) = (s.held_normals.heel1, s.held_normals.toe1);
                let scale = max_abs(&s.held);
                let what = format!("{c:?} {mode:?} phi {phi}: heel1 {h1}, toe1 {t1}");
                assert!((l_fh * h1 - l_ft * t1).abs() <= 1e-9 * scale, "{what}");
                assert!(h1 * t1 >= 0.0, "{what}");
                assert!(
                    (h1 / t1 - l_ft / l_fh).abs() < 1e-9,
                    "{what}: ratio {}",
                    h1 / t1
                );
                // The angular momentum about the arriving heel.
                let state = scene.state(phi);
                let arr = arrival(
                    &w,
                    &state.hybrid,
                    &state.q,
                    Leg::Two,
                    FootPoint::Heel,
                    mode,
                    Default::default(),
                )
                .unwrap();
                let opts = ImpactOptions {
                    post: PostImpactSet::Imposed,
                    tol_impulse: 0.0,
                    arriving: Some((Leg::Two, FootPoint::Heel)),
                    rigid_ankle: arr.rigid_ankle,
                };
                let held = resolve_impact(&w, arr.hybrid, &state.q, &state.qd, &opts, &mut ws)
                    .unwrap()
                    .unwrap();
                assert_eq!(held.impulses, s.held);
                let heel2 = w.position(Point::Heel(Leg::Two), &state.q).unwrap();
                let ankle1 = w.position(Point::Ankle(Leg::One), &state.q).unwrap();
                let before = w
                    .angular_momentum_about(&state.q, &state.qd, heel2)
                    .unwrap();
                let after = w.angular_momentum_about(&state.q, &held.qd, heel2).unwrap();
                let r_y = h1 + t1;
                assert!(
                    (after - before + (heel2[0] - ankle1[0]) * r_y).abs()
                        <= 1e-9 * before.abs().max(scale),
                    "{what}: dH {} vs {}",
                    after - before,
                    -(heel2[0] - ankle1[0]) * r_y
                );
                if mode == ArrivalAnkle::Rigid {
                    // Every contact held stops the walker dead.
                    let qd = held.qd.iter().fold(0.0, |m: f64, x| m.max(x.abs()));
                    let qd0 = state.qd.iter().fold(0.0, |m: f64, x| m.max(x.abs()));
                    assert!(qd <= 1e-12 * qd0, "{what}: qdot+ {qd}");
                    if s.outcome == Outcome::FH {
                        rigid_fh += 1;
                        assert!(before >= 0.0, "{what}: F H with H {before}");
                    }
                }
                if s.outcome == Outcome::FH {
                    // F H keeps every contact: its impulses are the held ones.
                    assert_eq!(s.impulses, s.held, "{what}");
                }
            }
        }
    }
    println!("rigid F H samples: {rigid_fh}");
}

fn show(s: &Sector) -> String {
    format!(
        "[{:.4}, {:.4}) {}{}",
        s.from,
        s.to,
        s.outcome,
        if s.descending { " (descending)" } else { "" }
    )
}

fn table(res: &[ConfigSectors]) {
    for r in res {
        let p = &r.pose;
        println!(
            "step {:.2} pitch {:+.2} theta1 {:+.4} hip {:.4} x_heel2 {:.4} toe2 {:+.4} {:?}: {}",
            p.config.step,
            p.config.pitch,
            p.theta1,
            p.hip_height,
            p.heel2_x,
            p.toe2_height,
            r.ankle,
            r.sectors.iter().map(show).collect::<Vec<_>>().join(" ")
        );
    }
}

/// The bisection's sectors and the closed-form ones agree: same outcomes in the same order,
/// boundaries within `tol` degrees.
fn assert_agree(a: &[Sector], b: &[Sector], tol: f64, what: &str) {
    let text = |v: &[Sector]| v.iter().map(show).collect::<Vec<_>>().join(" ");
    assert_eq!(a.len(), b.len(), "{what}:\n {}\n {}", text(a), text(b));
    for (x, y) in a.iter().zip(b) {
        assert_eq!(x.outcome, y.outcome, "{what}:\n {}\n {}", text(a), text(b));
        assert_eq!(x.descending, y.descending, "{what}");
        assert!(
            (x.from - y.from).abs() <= tol && (x.to - y.to).abs() <= tol,
            "{what}:\n {}\n {}",
            text(a),
            text(b)
        );
    }
}

/// The facts the standard grid shows (measured by this test, printed by it with
/// `-- --nocapture`, and by `biped heel-strike`).
fn assert_measured_facts(res: &[ConfigSectors]) {
    for r in res {
        let what = format!("{:?} {:?}", r.pose.config, r.ankle);
        let fh: Vec<&Sector> = r
            .sectors
            .iter()
            .filter(|s| s.outcome == Outcome::FH)
            .collect();
        // Only F H, F I and the graze occur: the trailing toe is never released.
        for s in &r.sectors {
            assert!(
                matches!(s.outcome, Outcome::FH | Outcome::FI | Outcome::Graze),
                "{what}: {}",
                show(s)
            );
        }
        match r.ankle {
            ArrivalAnkle::Rigid => {
                // One F H sliver, under 1 degree wide.
                let width: f64 = fh.iter().map(|s| s.width()).sum();
                assert!(width > 0.0 && width < 1.0, "{what}: F H {width} degrees");
                assert!(
                    fh.len() == 1 || (fh.len() == 2 && fh[0].to == 180.0),
                    "{what}"
                );
                // Descending, except at the shortest step with the toe lowered.
                let short = r.pose.config.step < 0.21 && r.pose.config.pitch < 0.0;
                assert_eq!(fh.iter().all(|s| s.descending), !short, "{what}");
            }
            _ => {
                let down = r.descending_width(Outcome::FH);
                if r.pose.config.pitch >= 0.0 {
                    // The model's arriving foot (pitch 0) and a toe raised further: no
                    // descending direction gives F H.
                    assert_eq!(down, 0.0, "{what}");
                } else {
                    // Toe lowered 0.1 rad: descending F H at steps up to 0.5 l only, with the
                    // heel moving backward at less than 30 degrees below the horizontal.
                    assert_eq!(down > 0.0, r.pose.config.step < 0.52, "{what}: {down}");
                    for s in fh.iter().filter(|s| s.descending) {
                        assert!(s.from >= 180.0 && s.to < 210.0, "{what}: {}", show(s));
                    }
                }
                // Some direction gives F H at every configuration; a rising one at every
                // pitch >= 0 and every step over 0.2 l.
                assert!(!fh.is_empty(), "{what}");
                if r.pose.config.pitch >= 0.0 || r.pose.config.step > 0.21 {
                    assert!(fh.iter().any(|s| !s.descending), "{what}");
                }
            }
        }
    }
}

#[test]
fn the_sectors_of_the_standard_grid() {
    let w = walker();
    let spec = SweepSpec::standard();
    let t = std::time::Instant::now();
    let res = sweep(&w, &spec).unwrap();
    println!("bisection sweep: {:.2} s", t.elapsed().as_secs_f64());
    assert_eq!(res.len(), 15 * 4 * 2);
    table(&res);
    assert_measured_facts(&res);
    // Cross-check: the closed-form sectors at a zero impulse tolerance against the bisection
    // at zero tolerance (the rule's 1e-9 N s moves the boundaries by about 1e-6 degrees).
    let mut ws = Workspace::new();
    for r in &res {
        let scene = Scene::new(&w, r.pose.config, r.ankle, 1.0, 0.0).unwrap();
        let (exact, _) = sectors_exact(&scene, &mut ws).unwrap();
        let bis = sectors_by_bisection(&scene, spec.dphi_deg, 1e-10, &mut ws).unwrap();
        let what = format!("{:?} {:?}", r.pose.config, r.ankle);
        assert_agree(&exact, &bis, 1e-7, &what);
        assert_agree(&exact, &r.sectors, 1e-4, &what);
    }
}

#[test]
fn a_state_off_the_family_is_refused() {
    let w = walker();
    let bad = [
        Configuration {
            step: 0.0,
            pitch: 0.0,
        },
        Configuration {
            step: f64::NAN,
            pitch: 0.0,
        },
        Configuration {
            step: 0.5,
            pitch: 2.0,
        },
    ];
    for c in bad {
        assert!(
            Scene::new(&w, c, ArrivalAnkle::Rigid, 1.0, 1e-9).is_err(),
            "{c:?}"
        );
    }
    let c = Configuration {
        step: 0.5,
        pitch: 0.0,
    };
    assert!(Scene::new(&w, c, ArrivalAnkle::Rigid, 0.0, 1e-9).is_err());
    assert!(Scene::new(&w, c, ArrivalAnkle::Rigid, 1.0, -1.0).is_err());
    let compass = Walker::new(WalkerParams::compass_gait()).unwrap();
    assert!(Scene::new(&compass, c, ArrivalAnkle::Rigid, 1.0, 1e-9).is_err());
    // The pose is what it says: trailing foot flat at the origin, swing heel on the ground,
    // the ankles `step` apart, heel velocity in the direction asked.
    let scene = Scene::new(&w, c, ArrivalAnkle::Rigid, 1.0, 1e-9).unwrap();
    let q = &scene.pose.q;
    let at = |p: Point| w.position(p, q).unwrap();
    assert!(at(Point::Ankle(Leg::One))[0].abs() < 1e-15);
    assert!(at(Point::Heel(Leg::One))[1].abs() < 1e-15);
    assert!(at(Point::Toe(Leg::One))[1].abs() < 1e-15);
    assert!(at(Point::Heel(Leg::Two))[1].abs() < 1e-12);
    assert!((at(Point::Ankle(Leg::Two))[0] - 0.5).abs() < 1e-12);
    let state: FullState = scene.state(250.0);
    let v = w.velocity(Point::Heel(Leg::Two), q, &state.qd).unwrap();
    let want = [250f64.to_radians().cos(), 250f64.to_radians().sin()];
    assert!((v[0] - want[0]).abs() < 1e-12 && (v[1] - want[1]).abs() < 1e-12);
    for foot in [Point::Heel(Leg::One), Point::Toe(Leg::One)] {
        let u = w.velocity(foot, q, &state.qd).unwrap();
        assert!(u[0].abs() < 1e-12 && u[1].abs() < 1e-12);
    }
}

/// The finer sweep: the standard configurations at 0.01 degrees by bisection, and a dense
/// grid (steps 0.20, 0.21, ..., 0.90 l; pitches -0.1, -0.05, ..., 0.4 rad) by the closed form,
/// both asserted against the same facts. About a minute in release mode:
/// `cargo test --release -p contact-phases --test heel_strike_sectors -- --ignored`.
#[test]
#[ignore]
fn the_sectors_finer() {
    let w = walker();
    let mut spec = SweepSpec::standard();
    spec.dphi_deg = 0.01;
    let res = sweep(&w, &spec).unwrap();
    assert_measured_facts(&res);
    let mut ws = Workspace::new();
    for r in &res {
        let scene = Scene::new(&w, r.pose.config, r.ankle, 1.0, 1e-9).unwrap();
        let (exact, _) = sectors_exact(&scene, &mut ws).unwrap();
        assert_agree(&exact, &r.sectors, 1e-4, &format!("{:?}", r.pose.config));
    }
    let mut dense = Vec::new();
    for i in 0..=70 {
        for j in 0..=10 {
            let c = Configuration {
                step: 0.2 + 0.01 * i as f64,
                pitch: -0.1 + 0.05 * j as f64,
            };
            for ankle in MODES {
                let scene = Scene::new(&w, c, ankle, 1.0, 1e-9).unwrap();
                let (sectors, _) = sectors_exact(&scene, &mut ws).unwrap();
                dense.push(ConfigSectors {
                    pose: scene.pose,
                    ankle,
                    sectors,
                });
            }
        }
    }
    // The pitch -0.1 facts were measured at the standard steps; on the dense grid assert the
    // ones that do not name a step.
    for r in &dense {
        let what = format!("{:?} {:?}", r.pose.config, r.ankle);
        for s in &r.sectors {
            assert!(
                matches!(s.outcome, Outcome::FH | Outcome::FI | Outcome::Graze),
                "{what}"
            );
        }
        let fh: f64 = r
            .sectors
            .iter()
            .filter(|s| s.outcome == Outcome::FH)
            .map(Sector::width)
            .sum();
        match r.ankle {
            ArrivalAnkle::Rigid => assert!(fh > 0.0 && fh < 1.0, "{what}: {fh}"),
            _ if r.pose.config.pitch >= -1e-12 => {
                assert_eq!(r.descending_width(Outcome::FH), 0.0, "{what}")
            }
            _ => {}
        }
    }
}
