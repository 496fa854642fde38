//! The walker with its phase sequence imposed, solved by multiple shooting
//! (`gait_search::imposed`), against the free hybrid engine: the printed sequence of each
//! walking preset's period-one gait, imposed, must give back the fixed point that single
//! shooting on the free engine's step map finds, to 1e-8, from the free step and from a guess
//! perturbed by 1e-3 (issue 12, item 5); their orbits are admissible (positive margin), and
//! a wrong sequence for the gait5 walker is not, with the constraint that forbids it named.

mod common;

use common::{case_from, comes_back, distance, perturb_starts, Case};
use contact_phases::section_from_state;
use contact_phases::sequence::SequenceSpec;
use contact_phases::WalkerConfig;
use gait_search::imposed::{solve_imposed, ImposedWalker, MarginOptions};
use gait_search::shooting::{Orbit, ShootingOptions, ShootingStop};
use gait_search::{find_fixed_point, NewtonOptions, WalkerMap};

fn case(preset: &str) -> Case {
    case_from(WalkerConfig::preset(preset).unwrap(), preset)
}

fn check(preset: &str, perturb: f64) {
    let Case {
        mut model,
        mut guess,
        z,
        text,
        ..
    } = case(preset);
    perturb_starts(&mut guess, perturb);
    for t in &mut guess.t {
        *t *= 1.0 + perturb;
    }
    comes_back(&mut model, &guess, &z, &text, preset);
}

#[test]
fn the_compass_gait_imposed_comes_back_to_its_fixed_point() {
    check("compass-gait", 0.0);
    check("compass-gait", 1e-3);
}

#[test]
fn the_gait5_preset_imposed_comes_back_to_its_fixed_point() {
    check("gait5", 0.0);
    check("gait5", 1e-3);
}

#[test]
fn the_prototype_imposed_comes_back_to_its_fixed_point() {
    check("prototype", 0.0);
    check("prototype", 1e-3);
}

#[test]
fn the_walking_presets_orbits_are_admissible_and_name_their_closest_constraint() {
    for preset in ["compass-gait", "gait5", "prototype"] {
        let Case {
            mut model,
            guess,
            text,
            ..
        } = case(preset);
        let sol = solve_imposed(&mut model, &guess, &ShootingOptions::default()).unwrap();
        assert!(sol.converged());
        let m = model
            .margins(&sol.orbit, &MarginOptions::default())
            .unwrap();
        eprintln!(
            "{preset} `{text}`: margin {:.4} at {} (t = {:.4} s), scuff {:.4} m",
            m.margin, m.binding, m.binding.t, m.scuff_depth
        );
        for e in &m.entries {
            eprintln!("    {e}: {:.5} at t = {:.4}", e.value, e.t);
        }
        assert!(m.margin > 0.0, "{preset}: {} = {}", m.binding, m.margin);
    }
}

/// The gait5 orbit, solved, and the walker with another sequence imposed, from a guess made
/// of the gait5 orbit's segments `map` (each new segment starts from that gait5 segment's
/// state and lasts the sum of the durations listed), made continuous by a forward pass.
fn from_gait5(seq: &str, map: &[(usize, &[usize])]) -> (ImposedWalker, Orbit) {
    let Case {
        mut model, guess, ..
    } = case("gait5");
    let g5 = solve_imposed(&mut model, &guess, &ShootingOptions::default()).unwrap();
    assert!(g5.converged());
    let sim = model.simulator().clone();
    let spec = SequenceSpec::parse(seq, sim.walker()).unwrap();
    assert_eq!(spec.segments.len(), map.len(), "{seq}");
    let mut wrong = ImposedWalker::new(sim, spec, vec![]);
    let mut guess = Orbit {
        x: map.iter().map(|(k, _)| g5.orbit.x[*k].clone()).collect(),
        t: map
            .iter()
            .map(|(_, ts)| ts.iter().map(|k| g5.orbit.t[*k]).sum())
            .collect(),
        p: vec![],
    };
    wrong.forward(&mut guess).unwrap();
    (wrong, guess)
}

#[test]
fn the_gait5_walker_without_its_heel_rock_fails_its_margin_at_the_pulling_toe() {
    // The free engine lets the new stance toe go at the section (its force check finds it
    // pulling), and the foot rocks on its heel: `*[Heel,Air,stop] *[Heel,Air,free]
    // *touchdown(toe1)`. Imposing the toe down instead, `B C D E G I J M`, the orbit keeps the
    // knee straight: the free-knee part of B shrinks to nothing (the solver says so: the
    // segment collapsed, its knee release and knee lock at one instant), and the margin fails
    // at the start, where the toe would have to pull.
    let (mut model, guess) = from_gait5(
        "B C D E G I J M",
        &[
            (0, &[0]),
            (1, &[1, 2]),
            (3, &[3]),
            (4, &[4]),
            (5, &[5]),
            (6, &[6]),
        ],
    );
    let sol = solve_imposed(&mut model, &guess, &ShootingOptions::default()).unwrap();
    assert_eq!(
        sol.stop,
        ShootingStop::Collapsed { segment: 1 },
        "durations {:?}, history {:?}",
        sol.orbit.t,
        sol.history
    );
    assert!(sol.residual < 1e-8, "residual {:e}", sol.residual);
    let m = model
        .margins(&sol.orbit, &MarginOptions::default())
        .unwrap();
    eprintln!(
        "B C D E G I J M on gait5: margin {:.5} at {}",
        m.margin, m.binding
    );
    assert_eq!(m.binding.to_string(), "B: toe1 force");
    assert!(m.margin < -0.05, "{} = {}", m.binding, m.margin);
    assert_eq!(m.binding.t, 0.0);
}

#[test]
fn the_best_margin_search_keeps_a_solved_orbit_and_never_loses_margin() {
    use contact_phases::PaperLabel;
    use gait_search::imposed::{best_margin, BestMarginOptions};
    // gait5's own sequence with the torques of B, D and E free, 6 solves.
    let Case { model, guess, .. } = case("gait5");
    let sim = model.simulator().clone();
    let spec = model.spec().clone();
    let free = vec![PaperLabel::B, PaperLabel::D, PaperLabel::E];
    let hip = sim.config().hip_torque;
    let mass = sim.walker().params().total_mass;
    let mut model = ImposedWalker::new(sim, spec, free);
    let mut start = guess;
    start.p = vec![hip.b, hip.d, hip.e];
    let opts = BestMarginOptions {
        budget: 6,
        ..BestMarginOptions::default_for(3, mass)
    };
    let best = best_margin(&mut model, &start, &opts).unwrap();
    eprintln!(
        "start margin {:.5}, best {:.5} at {} with torques {:?} ({} solves, {} failed)",
        best.start_margin,
        best.margins.margin,
        best.margins.binding,
        best.orbit.p,
        best.solves,
        best.failed
    );
    assert!(best.margins.margin >= best.start_margin);
    assert!(best.solves <= 6);
    assert!(best.failed < best.solves, "the start solved");
    // With one Newton iteration allowed, the start (already converged) still solves but no
    // trial with moved torques does: every trial is counted as failed and nothing moves.
    let one = BestMarginOptions {
        shooting: gait_search::shooting::ShootingOptions {
            max_iterations: 1,
            ..opts.shooting
        },
        ..opts.clone()
    };
    let blocked = best_margin(&mut model, &best.orbit, &one).unwrap();
    eprintln!(
        "one iteration: {} solves, {} failed, margin {:.5} -> {:.5}",
        blocked.solves, blocked.failed, blocked.start_margin, blocked.margins.margin
    );
    assert_eq!(blocked.failed, blocked.solves - 1);
    assert_eq!(blocked.orbit.p, best.orbit.p);
    for (p, (lo, hi)) in best.orbit.p.iter().zip(&opts.bounds) {
        assert!(lo <= p && p <= hi);
    }
    // The orbit is a solution at its torques.
    model.pin(Some(best.orbit.p.clone()));
    let f = gait_search::shooting::residuals(&model, &best.orbit).unwrap();
    assert!(
        f.iter().all(|v| v.abs() < 1e-9),
        "{:e}",
        f.iter().fold(0.0f64, |m, v| m.max(v.abs()))
    );
    // A wrong bound count is a typed error.
    let bad = BestMarginOptions {
        bounds: vec![(0.0, 1.0)],
        ..opts
    };
    assert!(best_margin(&mut model, &start, &bad).is_err());
}

#[test]
fn targets_step_length_and_velocity_agree_with_the_free_engine_and_can_be_imposed() {
    use contact_phases::PaperLabel;
    use gait_search::imposed::Target;
    // The step length and time of the gait5 orbit are the free engine's.
    let Case {
        mut model, guess, ..
    } = case("gait5");
    let sol = solve_imposed(&mut model, &guess, &ShootingOptions::default()).unwrap();
    let section = model.section_state(&sol.orbit).unwrap();
    let (rec, _) = model.simulator().step(&section).unwrap();
    let length = model.step_length(&sol.orbit).unwrap();
    assert!(
        (length - rec.step_length.unwrap()).abs() < 1e-9,
        "{length} vs {:?}",
        rec.step_length
    );
    assert!((sol.orbit.period() - rec.step_time).abs() < 1e-9);
    // The compass gait 2% faster, with its hip torque free to make it so (its one phase has
    // no paper label: it takes the schedule's B torque).
    let Case {
        mut model, guess, ..
    } = case("compass-gait");
    let sol = solve_imposed(&mut model, &guess, &ShootingOptions::default()).unwrap();
    let v0 = model.step_length(&sol.orbit).unwrap() / sol.orbit.period();
    let v = 1.02 * v0;
    let sim = model.simulator().clone();
    let spec = model.spec().clone();
    let b0 = sim.config().hip_torque.b;
    let mut fast = ImposedWalker::new(sim, spec, vec![PaperLabel::B]);
    fast.set_targets(vec![(Target::Velocity, v)]);
    let mut g = sol.orbit.clone();
    g.p = vec![b0];
    let s2 = solve_imposed(&mut fast, &g, &ShootingOptions::default()).unwrap();
    assert!(s2.converged(), "{:?} {:e}", s2.stop, s2.residual);
    let v2 = fast.step_length(&s2.orbit).unwrap() / s2.orbit.period();
    assert!((v2 - v).abs() < 1e-9, "{v2} vs {v}");
    assert!(s2.orbit.p[0] != b0);
    eprintln!(
        "compass velocity {v0:.5} -> {v2:.5} l/s with hip torque {:.5} N m",
        s2.orbit.p[0]
    );
    // The free engine with that torque walks the same orbit.
    let mut cfg = fast.simulator().config().clone();
    cfg.hip_torque.b = s2.orbit.p[0];
    let sim = contact_phases::Simulator::new(cfg).unwrap();
    let section = fast.section_state(&s2.orbit).unwrap();
    let (rec, next) = sim.step(&section).unwrap();
    let (_, z0) = section_from_state(sim.walker(), &section);
    let (_, z1) = section_from_state(sim.walker(), &next.unwrap());
    assert!(distance(&z0, &z1) < 1e-8);
    assert!((rec.velocity.unwrap() - v).abs() < 1e-8);
}

#[test]
fn continuation_in_a_torque_stops_where_the_margin_crosses_zero() {
    use gait_search::imposed::{continue_margin, MarginBranchEnd, MarginContinuationSpec};
    // gait5's own sequence along hip_torque.b. Down from the preset's value, the heel rock's
    // free-knee phase loses its margin (the knee's flexion reaches zero: the knee release
    // meets the toe's touchdown); up, the branch turns back (a fold: the short B between the
    // toe's touchdown and the knee lock grows fast) with the margin still positive.
    let Case {
        mut model, guess, ..
    } = case("gait5");
    let sol = solve_imposed(&mut model, &guess, &ShootingOptions::default()).unwrap();
    let cfg = model.simulator().config().clone();
    let b0 = cfg.hip_torque.b;
    let cs = |to: f64| MarginContinuationSpec {
        param: "hip_torque.b".into(),
        ties: vec![],
        to,
        step: 0.1,
        min_step: 1e-3,
        max_points: 40,
        shooting: ShootingOptions::default(),
        margin: MarginOptions::default(),
    };
    let down = continue_margin(&cfg, model.spec(), &[], &sol.orbit, &cs(b0 - 1.0)).unwrap();
    for p in &down.points {
        eprintln!(
            "   b = {:.5}: margin {:.6} at {}",
            p.value, p.margin, p.binding
        );
    }
    // The end is the heel rock's free-knee phase, *[Heel,Air,free], reached either as the
    // margin's zero (its flexion) or, a step short of it, as the segment collapsing.
    match &down.end {
        MarginBranchEnd::Boundary { value, binding } => {
            eprintln!("down: boundary at b = {value:.5}, {binding}");
            assert!(*value < b0 && *value > b0 - 1.0);
            assert_eq!(binding.to_string(), "*[Heel,Air,free]: knee2 flexion");
            // The bracket is within min_step, its ends on either side.
            let n = down.points.len();
            let (a, b) = (&down.points[n - 2], &down.points[n - 1]);
            assert!((a.value - b.value).abs() <= 1e-3);
            assert!(a.margin > 0.0 && b.margin <= 0.0);
        }
        MarginBranchEnd::Collapsed { value, segment } => {
            eprintln!("down: segment {segment} collapses past b = {value:.5}");
            assert!(*value < b0 && *value > b0 - 1.0);
            assert_eq!(
                model.spec().segments[*segment].label.to_string(),
                "*[Heel,Air,free]"
            );
        }
        end => panic!("{end:?}"),
    }
    let up = continue_margin(&cfg, model.spec(), &[], &sol.orbit, &cs(b0 + 1.0)).unwrap();
    eprintln!("up: {:?}", up.end);
    let MarginBranchEnd::Stuck { value } = up.end else {
        panic!("{:?}", up.end);
    };
    assert!(value > b0 && value < b0 + 1.0);
    assert!(up.points.iter().all(|p| p.margin > 0.0));
}

#[test]
fn a_free_configuration_path_with_a_target_the_slope_that_gives_a_step_time() {
    use gait_search::imposed::Target;
    // The compass gait with walker.slope free and its step time imposed 1% longer: the solver
    // finds the slope, and the free engine at that slope walks the orbit back.
    let Case {
        mut model, guess, ..
    } = case("compass-gait");
    let sol = solve_imposed(&mut model, &guess, &ShootingOptions::default()).unwrap();
    let t0 = sol.orbit.period();
    let sim = model.simulator().clone();
    let slope0 = sim.config().walker.slope;
    let spec = model.spec().clone();
    let mut free =
        ImposedWalker::new(sim, spec, vec![]).with_free_paths(vec!["walker.slope".into()]);
    free.set_targets(vec![(Target::StepTime, 1.01 * t0)]);
    let mut g = sol.orbit.clone();
    g.p = vec![slope0];
    let s2 = solve_imposed(&mut free, &g, &ShootingOptions::default()).unwrap();
    assert!(s2.converged(), "{:?} {:e}", s2.stop, s2.residual);
    let slope = s2.orbit.p[0];
    assert!((s2.orbit.period() - 1.01 * t0).abs() < 1e-10);
    assert!(slope != slope0);
    eprintln!(
        "step time {t0:.5} -> {:.5} s at slope {slope:.6} (was {slope0})",
        s2.orbit.period()
    );
    let mut cfg = free.simulator().config().clone();
    cfg.walker.slope = slope;
    let sim = contact_phases::Simulator::new(cfg).unwrap();
    let section = free.section_state(&s2.orbit).unwrap();
    let (rec, next) = sim.step(&section).unwrap();
    let (_, z0) = section_from_state(sim.walker(), &section);
    let (_, z1) = section_from_state(sim.walker(), &next.unwrap());
    assert!(distance(&z0, &z1) < 1e-8);
    assert!((rec.step_time - 1.01 * t0).abs() < 1e-8);
}

/// The guided flow (the imposed sequence's own event-driven flow, `ImposedWalker::guided`)
/// from a walking preset's fixed point is the free engine's step: the same segment durations
/// (the free engine's event times, to 1e-8 s) and the same orbit, so its periodicity gap is
/// the fixed point's residual.
#[test]
fn the_guided_flow_from_a_fixed_point_is_the_free_step() {
    for preset in ["gait5", "prototype", "compass-gait"] {
        let map = WalkerMap::new(WalkerConfig::preset(preset).unwrap()).unwrap();
        let fp = find_fixed_point(&map, map.start(), &NewtonOptions::default()).unwrap();
        let Case {
            mut model, guess, ..
        } = case(preset);
        let sim = model.simulator().clone();
        let start = sim.state_from_section(map.trailing(), &fp.z).unwrap();
        let mut st = start.clone();
        for r in &model.spec().start_released.clone() {
            contact_phases::impact::release_unilateral(sim.walker(), &mut st, (*r).into());
        }
        let (orbit, gap) = model.guided(&st, 0, &guess.p, 0.01, 2.0).unwrap();
        let dt = distance(&orbit.t, &guess.t);
        eprintln!("{preset}: gap {gap:e}, durations within {dt:e} s of the free step's");
        assert!(dt < 1e-8, "{preset}: {:?} vs {:?}", orbit.t, guess.t);
        assert!(gap < 1e-8, "{preset}: gap {gap:e}");
    }
}

/// Under the new-contact rule (MODEL.md 6b variant 6) the margins of an orbit whose impacts
/// release nothing are the paper rule's, less the impulses of the persisting contacts (the
/// knee lock's stance-foot impulses, the foot-strike's trailing ones): the new contact's own
/// impulse is the only one checked.
#[test]
fn the_new_contact_rule_checks_only_the_arriving_impulse() {
    let Case {
        mut model, guess, ..
    } = case("gait5");
    let sol = solve_imposed(&mut model, &guess, &ShootingOptions::default()).unwrap();
    assert!(sol.converged());
    let paper = model
        .margins(&sol.orbit, &MarginOptions::default())
        .unwrap();
    let mut cfg = model.simulator().config().clone();
    cfg.sim.impulse_rule = contact_phases::ImpulseRule::NewContact;
    let sim = contact_phases::Simulator::new(cfg).unwrap();
    let mut nc = ImposedWalker::new(sim, model.spec().clone(), vec![]);
    nc.derive_plan(&sol.orbit).unwrap();
    let new = nc.margins(&sol.orbit, &MarginOptions::default()).unwrap();
    use contact_phases::sequence::{ImpactKind, Transition};
    use gait_search::imposed::Quantity;
    let spec = model.spec();
    let arriving = |e: &gait_search::imposed::MarginEntry| match &spec.transitions[e.segment] {
        Transition::Impact(imp) => match imp.kind {
            ImpactKind::Touchdown { leg, point } => Some(point.point(leg)),
            ImpactKind::KneeLock => None,
        },
        Transition::Release(_) | Transition::PadContact => None,
    };
    assert!(spec
        .transitions
        .iter()
        .all(|t| !matches!(t, Transition::Impact(i) if !i.released.is_empty())));
    let expected: Vec<_> = paper
        .entries
        .iter()
        .filter(|e| match e.quantity {
            Quantity::Impulse(p) => arriving(e) == Some(p),
            Quantity::KneeImpulse => false,
            _ => true,
        })
        .copied()
        .collect();
    assert!(
        expected.len() < paper.entries.len(),
        "some impulses are dropped"
    );
    assert_eq!(new.entries, expected);
}

/// The survey (`gait_search::imposed::survey`) of the gait5 preset's own sequence from its
/// fixed point finds its orbit (the unperturbed guided flow is the free step) with a positive
/// margin, and its margin search does not lose any.
#[test]
fn a_survey_of_a_walking_sequence_finds_its_gait() {
    use gait_search::imposed::{survey, SurveyOptions};
    let map = WalkerMap::new(WalkerConfig::preset("gait5").unwrap()).unwrap();
    let fp = find_fixed_point(&map, map.start(), &NewtonOptions::default()).unwrap();
    let Case {
        mut model, guess, ..
    } = case("gait5");
    let sim = model.simulator().clone();
    let mut start = sim.state_from_section(map.trailing(), &fp.z).unwrap();
    for r in &model.spec().start_released.clone() {
        contact_phases::impact::release_unilateral(sim.walker(), &mut start, (*r).into());
    }
    let mut opts = SurveyOptions::default_for(0, 4.0);
    opts.flows = 3;
    opts.candidates = 1;
    opts.best.budget = 4;
    let s = survey(&mut model, &start, 0, None, &guess.p, &opts);
    assert!(s.best_gap.unwrap() < 1e-8, "{:?}", s.best_gap);
    let (_, m) = s
        .orbit
        .as_ref()
        .unwrap_or_else(|| panic!("no orbit: {:?}", s.last_stop));
    assert!(m.margin > 0.0, "{} = {}", m.binding, m.margin);
    if let Some(b) = &s.best {
        assert!(b.margins.margin >= m.margin);
    }
}

/// The compass gait's imposed orbit, a model of it with the hip torque free, its orbit as a
/// start for that model, and its velocity.
fn compass_with_free_torque() -> (ImposedWalker, Orbit, f64) {
    use contact_phases::PaperLabel;
    use gait_search::imposed::Target;
    let Case {
        mut model, guess, ..
    } = case("compass-gait");
    let sol = solve_imposed(&mut model, &guess, &ShootingOptions::default()).unwrap();
    let v0 = model.target_value(&sol.orbit, Target::Velocity).unwrap();
    let sim = model.simulator().clone();
    let spec = model.spec().clone();
    let fast = ImposedWalker::new(sim, spec, vec![PaperLabel::B]);
    let mut start = sol.orbit.clone();
    start.p = vec![fast.simulator().config().hip_torque.b];
    (fast, start, v0)
}

#[test]
fn a_far_velocity_target_is_reached_by_the_march_and_the_free_engine_walks_it() {
    use gait_search::imposed::{march_targets, Target, TargetMarchEnd, TargetMarchOptions};
    // The compass gait 15% faster, its hip torque free, from its own orbit (at 25% its swing
    // foot scuffs the ground, and the free engine ends the step there).
    let (mut fast, start, v0) = compass_with_free_torque();
    let v = 1.15 * v0;
    let opts = TargetMarchOptions::default();
    let m = march_targets(&mut fast, &start, &[(Target::Velocity, v)], &opts).unwrap();
    eprintln!(
        "compass velocity {v0:.5} -> {v:.5} l/s: {:?} in {} solves, hip torque {:.5} N m",
        m.end, m.solves, m.orbit.p[0]
    );
    assert_eq!(m.end, TargetMarchEnd::Reached);
    assert_eq!(m.reached, 1.0);
    assert_eq!(m.targets, vec![(Target::Velocity, v)]);
    assert_eq!(fast.targets(), &[(Target::Velocity, v)]);
    // A solution of the cycle with its target.
    let f = gait_search::shooting::residuals(&fast, &m.orbit).unwrap();
    assert!(f.iter().all(|r| r.abs() < 1e-9), "{f:?}");
    // The free engine with that torque walks the same orbit at that velocity.
    let mut cfg = fast.simulator().config().clone();
    cfg.hip_torque.b = m.orbit.p[0];
    let sim = contact_phases::Simulator::new(cfg).unwrap();
    let mg = fast.margins(&m.orbit, &MarginOptions::default()).unwrap();
    assert!(mg.margin > 0.0, "{mg:?}");
    let section = fast.section_state(&m.orbit).unwrap();
    let (rec, next) = sim.step(&section).unwrap();
    let (_, z0) = section_from_state(sim.walker(), &section);
    let (_, z1) = section_from_state(sim.walker(), &next.unwrap());
    assert!(distance(&z0, &z1) < 1e-8);
    assert!((rec.velocity.unwrap() - v).abs() < 1e-8);
}

#[test]
fn a_march_that_cannot_reach_its_target_stops_at_a_solved_orbit_and_says_so() {
    use gait_search::imposed::{march_targets, Target, TargetMarchEnd, TargetMarchOptions};
    // Ten times the compass gait's speed is not a walk: the march stops short, on an orbit
    // that solves its cycle with the targets it holds.
    let (mut fast, start, v0) = compass_with_free_torque();
    let opts = TargetMarchOptions {
        budget: 14,
        ..TargetMarchOptions::default()
    };
    let m = march_targets(&mut fast, &start, &[(Target::Velocity, 10.0 * v0)], &opts).unwrap();
    eprintln!("{:?} at {:.4} after {} solves", m.end, m.reached, m.solves);
    assert_ne!(m.end, TargetMarchEnd::Reached);
    assert!(m.reached < 1.0 && m.solves <= 14);
    let held = m.targets[0].1;
    assert!((held - (v0 + m.reached * 9.0 * v0)).abs() < 1e-12 * v0.max(1.0));
    let f = gait_search::shooting::residuals(&fast, &m.orbit).unwrap();
    assert!(f.iter().all(|r| r.abs() < 1e-9), "{f:?}");
    let v = fast.target_value(&m.orbit, Target::Velocity).unwrap();
    assert!((v - held).abs() < 1e-9, "{v} vs {held}");
    // Options out of range are typed errors, not panics.
    use gait_search::imposed::ImposedError;
    for bad in [
        TargetMarchOptions {
            step: 2.0,
            ..TargetMarchOptions::default()
        },
        TargetMarchOptions {
            min_step: 0.0,
            ..TargetMarchOptions::default()
        },
        TargetMarchOptions {
            step: 0.1,
            min_step: 0.5,
            ..TargetMarchOptions::default()
        },
        TargetMarchOptions {
            bounds: vec![(1.0, -1.0)],
            ..TargetMarchOptions::default()
        },
    ] {
        let r = march_targets(&mut fast, &start, &[(Target::Velocity, v0)], &bad);
        assert!(
            matches!(r, Err(ImposedError::InvalidOption { .. })),
            "{r:?}"
        );
    }
    let r = march_targets(&mut fast, &start, &[(Target::Velocity, f64::NAN)], &opts);
    assert!(
        matches!(r, Err(ImposedError::InvalidOption { .. })),
        "{r:?}"
    );
}

#[test]
fn the_best_margin_search_with_a_velocity_target_keeps_the_velocity() {
    use contact_phases::PaperLabel;
    use gait_search::imposed::{best_margin, BestMarginError, BestMarginOptions, Target};
    // gait5's orbit held at its own velocity, the torque of I solved for it and the torque
    // of B searched, 4 solves.
    let Case {
        mut model, guess, ..
    } = case("gait5");
    let sol = solve_imposed(&mut model, &guess, &ShootingOptions::default()).unwrap();
    let v = model.target_value(&sol.orbit, Target::Velocity).unwrap();
    let sim = model.simulator().clone();
    let spec = model.spec().clone();
    let hip = sim.config().hip_torque;
    let mass = sim.walker().params().total_mass;
    let mut model = ImposedWalker::new(sim, spec, vec![PaperLabel::B, PaperLabel::I]);
    model.set_targets(vec![(Target::Velocity, v)]);
    let mut start = sol.orbit.clone();
    start.p = vec![hip.b, hip.i];
    let opts = BestMarginOptions {
        budget: 4,
        solved: vec![1],
        ..BestMarginOptions::default_for(2, mass)
    };
    let best = best_margin(&mut model, &start, &opts).unwrap();
    eprintln!(
        "start margin {:.6}, best {:.6} at {} with torques {:?} ({} solves)",
        best.start_margin, best.margins.margin, best.margins.binding, best.orbit.p, best.solves
    );
    assert!(best.margins.margin >= best.start_margin);
    let got = model.target_value(&best.orbit, Target::Velocity).unwrap();
    assert!((got - v).abs() < 1e-9, "{got} vs {v}");
    for (p, (lo, hi)) in best.orbit.p.iter().zip(&opts.bounds) {
        assert!(lo <= p && p <= hi);
    }
    let f = gait_search::shooting::residuals(&model, &best.orbit).unwrap();
    assert!(f.iter().all(|r| r.abs() < 1e-9), "{f:?}");
    // A reversed or infinite bound: a typed error.
    for bounds in [
        vec![(1.0, -1.0), (-1.0, 1.0)],
        vec![(f64::NEG_INFINITY, 0.0), (-1.0, 1.0)],
    ] {
        let bad = BestMarginOptions {
            bounds,
            ..opts.clone()
        };
        assert!(matches!(
            best_margin(&mut model, &start, &bad),
            Err(BestMarginError::Bound { index: 0, .. })
        ));
    }
    // One solved parameter per target, distinct: else a typed error.
    for solved in [vec![], vec![0, 1], vec![2]] {
        let bad = BestMarginOptions {
            solved,
            ..opts.clone()
        };
        assert!(matches!(
            best_margin(&mut model, &start, &bad),
            Err(BestMarginError::Solved { .. })
        ));
    }
}

#[test]
fn a_march_stops_at_the_edge_of_its_bounds() {
    use gait_search::imposed::{march_targets, Target, TargetMarchEnd, TargetMarchOptions};
    // The compass gait 15% faster needs about -0.31 N m of hip torque (the test above); held
    // within +/-0.1 N m the march stops on an orbit inside the bounds, near their edge.
    let (mut fast, start, v0) = compass_with_free_torque();
    let opts = TargetMarchOptions {
        bounds: vec![(-0.1, 0.1)],
        ..TargetMarchOptions::default()
    };
    let m = march_targets(&mut fast, &start, &[(Target::Velocity, 1.15 * v0)], &opts).unwrap();
    eprintln!(
        "{:?} at {:.4} after {} solves, torque {:.5}",
        m.end, m.reached, m.solves, m.orbit.p[0]
    );
    assert_eq!(m.end, TargetMarchEnd::Bounds(0));
    assert!(m.reached > 0.0 && m.reached < 1.0);
    let b = m.orbit.p[0];
    assert!((-0.1..=0.1).contains(&b) && b.abs() > 0.09, "{b}");
    let f = gait_search::shooting::residuals(&fast, &m.orbit).unwrap();
    assert!(f.iter().all(|r| r.abs() < 1e-9), "{f:?}");
}

/// The margin checks the free engine's fall angle: on the gait5 orbit each leg's angle stays
/// inside `sim.fall_angle` (1 rad), and the same orbit with a fall angle 0.01 rad under its
/// largest leg angle fails by exactly that, at a leg angle.
#[test]
fn a_fall_angle_inside_the_orbits_leg_angles_binds_the_margin() {
    use gait_search::imposed::Quantity;
    let Case {
        mut model, guess, ..
    } = case("gait5");
    let sol = solve_imposed(&mut model, &guess, &ShootingOptions::default()).unwrap();
    assert!(sol.converged());
    let fall = model.simulator().config().sim.fall_angle;
    let inside = |m: &gait_search::imposed::Margins| {
        m.entries
            .iter()
            .filter(|e| matches!(e.quantity, Quantity::LegAngle(_)))
            .map(|e| e.value)
            .fold(f64::INFINITY, f64::min)
    };
    let m = model
        .margins(&sol.orbit, &MarginOptions::default())
        .unwrap();
    let room = inside(&m);
    assert!(room > 0.0 && room < fall, "{room}");
    let largest = fall - room;
    let mut cfg = model.simulator().config().clone();
    cfg.sim.fall_angle = largest - 0.01;
    let sim = contact_phases::Simulator::new(cfg).unwrap();
    let mut tight = ImposedWalker::new(sim, model.spec().clone(), vec![]);
    tight.derive_plan(&sol.orbit).unwrap();
    let mt = tight
        .margins(&sol.orbit, &MarginOptions::default())
        .unwrap();
    eprintln!(
        "largest leg angle {largest:.4} rad; with the fall angle under it: {} = {:e}",
        mt.binding, mt.margin
    );
    assert!(matches!(mt.binding.quantity, Quantity::LegAngle(_)));
    assert!((mt.margin + 0.01).abs() < 1e-9, "{}", mt.margin);
}
