//! The free-engine survey of a gait (`gait_search::free_survey`, issue 13 item 3 for the
//! variants the imposed solver cannot impose) against the fixed point found directly.
//!
//! - On the `gait5` preset, which walks gait 5 (with an unlabelled heel rock, so not exactly):
//!   the unperturbed flow follows the gait, and the survey's fixed point is the one Newton
//!   finds from the preset's own start (to 1e-8), with the same stability.
//! - A gait the walker does not walk (gait 1 from the same preset) is followed by no flow,
//!   and every flow's outcome is counted.
//! - Two runs give the same bits; bad options are typed errors.

use contact_phases::WalkerConfig;
use gait_search::free_survey::{free_survey, FreeSurveyError, FreeSurveyOptions};
use gait_search::{find_fixed_point, NewtonOptions, StepMap, WalkerMap};

const LETTERS: [char; 5] = ['b', 'd', 'e', 'i', 'j'];

fn preset() -> (WalkerConfig, Vec<f64>) {
    let cfg = WalkerConfig::preset("gait5").unwrap();
    let p0 = LETTERS
        .iter()
        .map(|l| {
            let label = l.to_ascii_uppercase();
            cfg.hip_torque.torque(Some(label))
        })
        .collect();
    (cfg, p0)
}

fn opts(flows: usize) -> FreeSurveyOptions {
    FreeSurveyOptions {
        flows,
        candidates: 1,
        ..FreeSurveyOptions::default()
    }
}

#[test]
fn the_gait5_preset_surveyed_as_gait_5_gives_its_own_fixed_point() {
    let (cfg, p0) = preset();
    let s = free_survey(&cfg, 5, &LETTERS, &p0, &opts(3)).unwrap();
    assert_eq!(s.flows, 3);
    assert!(s.followed >= 1, "{:?}", s.outcomes);
    assert_eq!(s.exact, 0, "the heel rock is unlabelled: {:?}", s.outcomes);
    assert_eq!(s.outcomes.iter().map(|o| o.1).sum::<usize>(), 3);
    let orbit = s.orbit.expect("a fixed point of gait 5");
    assert!(!orbit.exact);
    assert_eq!(
        orbit.torques, p0,
        "the unperturbed flow is the first candidate"
    );
    // Newton from the preset's start, directly.
    let map = WalkerMap::new(cfg.clone()).unwrap();
    let fp = find_fixed_point(&map, map.start(), &NewtonOptions::default()).unwrap();
    let gap =
        fp.z.iter()
            .zip(&orbit.z)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
    assert!(gap < 1e-8, "fixed points differ by {gap:e}");
    let fl = fp.floquet().unwrap();
    assert_eq!(orbit.stable, fl.stable);
    let v = fp.step.step_length / fp.step.step_time;
    assert!(
        (orbit.velocity - v).abs() < 1e-8,
        "{} vs {v}",
        orbit.velocity
    );
    assert_eq!(orbit.trailing, map.trailing());
    assert_eq!(map.dim(), orbit.z.len());
}

#[test]
fn a_gait_it_does_not_walk_is_followed_by_no_flow_and_runs_repeat_bit_for_bit() {
    let (cfg, p0) = preset();
    let o = opts(4);
    let a = free_survey(&cfg, 1, &LETTERS, &p0, &o).unwrap();
    assert_eq!((a.followed, a.solves), (0, 0));
    assert!(a.orbit.is_none());
    assert_eq!(a.outcomes.iter().map(|o| o.1).sum::<usize>(), 4);
    let b = free_survey(&cfg, 1, &LETTERS, &p0, &o).unwrap();
    assert_eq!(a, b);
}

#[test]
fn bad_options_are_typed_errors() {
    let (cfg, p0) = preset();
    let mut o = opts(1);
    o.rate_spread = -0.1;
    assert!(matches!(
        free_survey(&cfg, 5, &LETTERS, &p0, &o),
        Err(FreeSurveyError::InvalidOption {
            name: "rate_spread",
            ..
        })
    ));
    let o = opts(1);
    assert!(matches!(
        free_survey(&cfg, 5, &['b', 'q'], &p0[..2], &o),
        Err(FreeSurveyError::Param(_))
    ));
    assert!(matches!(
        free_survey(&cfg, 5, &LETTERS, &p0[..2], &o),
        Err(FreeSurveyError::InvalidOption { name: "p0", .. })
    ));
}
