//! Imposed phase sequences (`contact_phases::sequence`): every sequence the free engine prints
//! reads back, and its expansion predicts the engine's own events, releases included; the
//! paper's five gaits expand as MODEL.md 6 says; what cannot be imposed is refused by label.

use biped_model::Walker;
use contact_phases::record::sequence_text;
use contact_phases::sequence::{
    ImpactKind, Released, SequenceError, SequenceSpec, Shape, Transition,
};
use contact_phases::{ContactKind, KneeState, Simulator, WalkerConfig, GAITS};

/// The engine's events that change the constraint set, with what they let go, as text.
fn engine_events(step: &contact_phases::StepRecord) -> Vec<(String, Vec<String>)> {
    step.events
        .iter()
        .map(|e| (e.kind.to_string(), e))
        .filter(|(k, _)| {
            k.starts_with("release ")
                || k.starts_with("foot-strike ")
                || k == "knee-release"
                || k == "knee-lock"
                || k == "start: force check"
                || (k.starts_with("touchdown ") && !k.contains('('))
        })
        .map(|(k, e)| {
            let mut r: Vec<String> = e.released.iter().map(|r| r.to_string()).collect();
            r.sort();
            (k, r)
        })
        .collect()
}

/// The spec's events with what each lets go, in the engine's words.
fn spec_events(spec: &SequenceSpec) -> Vec<(String, Vec<String>)> {
    let names = |set: &[Released]| {
        let mut r: Vec<String> = set.iter().map(|r| r.to_string()).collect();
        r.sort();
        r
    };
    let mut sets = Vec::new();
    if !spec.start_released.is_empty() {
        sets.push(names(&spec.start_released));
    }
    for t in &spec.transitions {
        sets.push(match t {
            Transition::Release(set) => names(set),
            Transition::Impact(imp) => names(&imp.released),
            Transition::PadContact => Vec::new(),
        });
    }
    spec.event_kinds()
        .iter()
        .map(|k| k.to_string())
        .zip(sets)
        .collect()
}

/// Simulate `steps` steps of a preset from its start and check the printed sequence of every
/// step that ends in a foot-strike against its expansion. Returns the distinct sequences.
fn round_trip(preset: &str, steps: usize) -> Vec<String> {
    let sim = Simulator::new(WalkerConfig::preset(preset).unwrap()).unwrap();
    let run = sim.simulate(&sim.start_state().unwrap(), steps).unwrap();
    let mut seen = Vec::new();
    for (k, step) in run.steps.iter().enumerate() {
        if step.failure.is_some() {
            break;
        }
        let text = sequence_text(&step.phases);
        let spec = SequenceSpec::parse(&text, sim.walker())
            .unwrap_or_else(|e| panic!("{preset} step {k}: `{text}` refused: {e}"));
        assert_eq!(spec.text(), text, "{preset} step {k}");
        assert_eq!(
            spec_events(&spec),
            engine_events(step),
            "{preset} step {k}: `{text}`"
        );
        // The step ends in its foot-strike, and the spec closes the cycle.
        match spec.transitions.last() {
            Some(Transition::Impact(imp)) => assert!(imp.foot_strike, "{preset} step {k}"),
            other => panic!("{preset} step {k}: ends in {other:?}"),
        }
        assert_eq!(spec.transitions.len(), spec.segments.len());
        if !seen.contains(&text) {
            seen.push(text);
        }
    }
    seen
}

#[test]
fn every_printed_sequence_of_the_presets_reads_back_and_predicts_the_engines_events() {
    // The walking presets must give at least one step; the gait1..gait4 presets fall (see
    // REPORT.md), and whatever steps they finish are checked too.
    for (preset, steps, walks) in [
        ("compass-gait", 3, true),
        ("prototype", 3, true),
        ("gait5", 3, true),
        ("gait1", 2, false),
        ("gait2", 2, false),
        ("gait3", 2, false),
        ("gait4", 2, false),
    ] {
        let seen = round_trip(preset, steps);
        eprintln!("{preset}: {seen:?}");
        assert!(!walks || !seen.is_empty(), "{preset}: no step walked");
    }
}

fn flat_walker() -> Walker {
    Walker::new(WalkerConfig::preset("gait1").unwrap().walker).unwrap()
}

#[test]
fn the_papers_five_gaits_expand_as_model_md_6_says() {
    let w = flat_walker();
    for (gait, text) in GAITS.iter().enumerate() {
        let text = text.to_string();
        let spec =
            SequenceSpec::parse(&text, &w).unwrap_or_else(|e| panic!("gait {}: {e}", gait + 1));
        assert_eq!(spec.text(), text);
        // The knee leaves its stop right before C, hidden inside B.
        let c = spec
            .transitions
            .iter()
            .position(|t| matches!(t, Transition::Impact(i) if i.kind == ImpactKind::KneeLock))
            .unwrap();
        assert_eq!(spec.segments[c].shape.knee, Some(KneeState::Free));
        assert_eq!(spec.segments[c].label.to_string(), "B");
        assert_eq!(
            spec.transitions[c - 1],
            Transition::Release(vec![Released::Knee])
        );
        // Every impact after C finds the knee latched; the section has it on its stop.
        assert_eq!(spec.start.knee, Some(KneeState::Stop));
        for s in &spec.segments[c + 1..] {
            assert_eq!(s.shape.knee, Some(KneeState::Latched), "gait {}", gait + 1);
        }
    }
    // Gait 1: after K the leading foot is flat, and its heel rises unseen inside A.
    let g1 = SequenceSpec::parse("A B C D F H K", &w).unwrap();
    let shape = |k1, k2, knee| Shape {
        contacts: [k1, k2],
        knee: Some(knee),
    };
    use ContactKind::*;
    let shapes: Vec<Shape> = g1.segments.iter().map(|s| s.shape).collect();
    assert_eq!(
        shapes,
        vec![
            shape(Flat, Flat, KneeState::Stop),
            shape(Flat, Toe, KneeState::Stop),
            shape(Flat, Air, KneeState::Stop),
            shape(Flat, Air, KneeState::Free),
            shape(Flat, Air, KneeState::Latched),
            shape(Flat, Heel, KneeState::Latched),
        ]
    );
    // Gait 3's F keeps the trailing foot flat (H); gait 5's G leaves it on its toe (I).
    let g5 = SequenceSpec::parse("B C D E G I J M", &w).unwrap();
    assert_eq!(g5.start, shape(Flat, Air, KneeState::Stop));
    let imp: Vec<_> = g5
        .transitions
        .iter()
        .filter_map(|t| match t {
            Transition::Impact(i) => Some(i.label.to_string()),
            _ => None,
        })
        .collect();
    assert_eq!(imp, ["C", "G", "M"]);
}

#[test]
fn a_wrong_but_legal_sequence_is_accepted_for_the_solver_to_judge() {
    // Gait 3's sequence on the gait5 walker: legal physics, its margin (not the parser) will
    // say what forbids it.
    let sim = Simulator::new(WalkerConfig::preset("gait5").unwrap()).unwrap();
    assert!(SequenceSpec::parse("B C D F H I J M", sim.walker()).is_ok());
}

#[test]
fn what_cannot_be_imposed_is_refused_naming_the_label() {
    let w = flat_walker();
    let err = |s: &str| SequenceSpec::parse(s, &w).unwrap_err();
    assert_eq!(err(""), SequenceError::Empty);
    assert_eq!(err("   "), SequenceError::Empty);
    match err("A B Q") {
        SequenceError::Label { index, source } => {
            assert_eq!(index, 3);
            assert_eq!(source.label, "Q");
        }
        e => panic!("{e}"),
    }
    assert!(matches!(err("A B C D F H"), SequenceError::NoFootStrike { last } if last == "H"));
    let named = |s: &str, i: usize, l: &str| match err(s) {
        SequenceError::Impossible { index, label, .. } => {
            assert_eq!((index, label.as_str()), (i, l), "`{s}`");
        }
        e => panic!("`{s}`: {e}"),
    };
    named("C B C D F H K", 1, "C");
    named("A B C C D F H K", 4, "C");
    // L is the foot-strike with the trailing foot on its toe: not after F H.
    named("B C D F H L", 6, "L");
    // F needs the swing foot in the air with the trailing foot flat: not from E.
    named("B C D E F H K", 5, "F");
    // Flat-foot labels on a point-foot walker.
    let compass = Simulator::new(WalkerConfig::preset("compass-gait").unwrap()).unwrap();
    match SequenceSpec::parse("A B C D F H K", compass.walker()).unwrap_err() {
        SequenceError::Impossible { index, label, .. } => assert_eq!((index, &*label), (1, "A")),
        e => panic!("{e}"),
    }
    // The message names the label.
    assert!(err("B C D E F H K").to_string().contains("`F`"));
}

#[test]
fn the_sequences_of_random_steps_read_back_and_predict_their_events() {
    use rand::{Rng, SeedableRng};
    // 400 seeded section states around the gait5 preset's gait (up to 0.08 rad, 0.6 rad/s),
    // a tenth with the trailing foot on its toe: whatever sequence a finished step walked,
    // chatter and odd touchdowns included, its expansion predicts its events.
    let sim = Simulator::new(WalkerConfig::preset("gait5").unwrap()).unwrap();
    let z0 = [0.12975, -0.33025, -0.48198, 1.08987];
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
    let mut distinct: Vec<String> = Vec::new();
    let mut checked = 0;
    for k in 0..400 {
        let mut z: Vec<f64> = z0
            .iter()
            .enumerate()
            .map(|(i, v)| {
                v + if i < 2 {
                    rng.random_range(-0.08..0.08)
                } else {
                    rng.random_range(-0.6..0.6)
                }
            })
            .collect();
        let trailing = if k % 10 == 9 {
            z = vec![z[0], z[1], z[2], 0.05, -4.0];
            ContactKind::Toe
        } else {
            ContactKind::Air
        };
        let Ok(start) = sim.state_from_section(trailing, &z) else {
            continue;
        };
        let (step, _) = sim.step(&start).unwrap();
        if step.failure.is_some() {
            continue;
        }
        let text = sequence_text(&step.phases);
        // A random step is not periodic: it is expanded from its own start.
        let labels: Vec<_> = step.phases.iter().map(|p| p.label).collect();
        let spec = SequenceSpec::expand_from(
            &labels,
            sim.walker(),
            Shape::of(&start.hybrid, sim.walker()),
        )
        .unwrap_or_else(|e| panic!("start {z:?}: `{text}` refused: {e}"));
        assert_eq!(spec.text(), text);
        let (mut want, mut got) = (spec_events(&spec), engine_events(&step));
        // What its foot-strike lets go shows only in the next step's first label, so the last
        // event's releases are left out (the presets' gaits above, periodic, check them).
        if let (Some(w), Some(g)) = (want.last_mut(), got.last_mut()) {
            w.1.clear();
            g.1.clear();
        }
        // The printed text does not say whether the knee, hidden inside `B`, leaves its stop
        // at the very start (the force check) or later: the spec takes the generic case.
        if got[0] == ("start: force check".to_string(), vec!["knee2".to_string()]) {
            got[0].0 = "knee-release".to_string();
        }
        assert_eq!(want, got, "start {z:?}: `{text}`");
        checked += 1;
        if !distinct.contains(&text) {
            distinct.push(text);
        }
    }
    eprintln!(
        "{checked} steps, {} sequences: {distinct:#?}",
        distinct.len()
    );
    assert!(checked > 50, "{checked} finished steps");
}

/// With a heel pad the swing heel's heel-strike from the air becomes a pad contact into a pad
/// phase of the same contacts, ended by the heel-strike itself (the hand-over); the printed
/// text does not change, the events are the free engine's (`pad-contact heel2`, then
/// `touchdown heel2`), and doing it twice changes nothing. A sequence with no heel-strike is
/// left alone.
#[test]
fn a_heel_strike_on_a_pad_is_a_pad_phase_ended_by_the_heel_strike() {
    let w = Walker::new(WalkerConfig::preset("gait5").unwrap().walker).unwrap();
    for (text, strike) in [("B C D E G I J M", "G"), ("B C D F H I J M", "F")] {
        let spec = SequenceSpec::parse(text, &w).unwrap();
        let pad = spec.with_heel_pad();
        assert_eq!(pad.segments.len(), spec.segments.len() + 1, "{text}");
        assert_eq!(pad.transitions.len(), spec.transitions.len() + 1, "{text}");
        assert_eq!(pad.text(), text);
        assert!(pad.has_pad() && !spec.has_pad());
        let k = (0..pad.segments.len()).find(|&i| pad.on_pad(i)).unwrap();
        assert_eq!(
            (0..pad.segments.len()).filter(|&i| pad.on_pad(i)).count(),
            1,
            "{text}: one pad phase"
        );
        assert_eq!(pad.transitions[k - 1], Transition::PadContact);
        assert_eq!(pad.segments[k].label.to_string(), strike);
        assert_eq!(pad.segments[k].shape, pad.segments[k - 1].shape);
        assert_eq!(
            pad.transitions[k],
            spec.transitions[k - 1],
            "the heel-strike"
        );
        let kinds: Vec<String> = pad.event_kinds().iter().map(|e| e.to_string()).collect();
        let at = kinds.iter().position(|e| e == "pad-contact heel2").unwrap();
        assert_eq!(kinds[at + 1], "touchdown heel2", "{text}: {kinds:?}");
        assert_eq!(pad.with_heel_pad(), pad, "idempotent");
    }
    // A point-foot walker has no heel: the compass gait's sequence is left as it is.
    let cw = Walker::new(WalkerConfig::preset("compass-gait").unwrap().walker).unwrap();
    let spec = SequenceSpec::parse("*[Point,Air,none] *touchdown(foot2)", &cw).unwrap();
    assert_eq!(spec.with_heel_pad(), spec);
}
