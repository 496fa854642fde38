//! Cross-validation against an independent implementation: MODEL.md section 8b reports a
//! stable period-one level-ground gait found by a Python prototype of the same model (M = 10,
//! K_a = 90.808, K_b = 102.601 N m/rad, its per-label hip torques), with, at the foot-strike
//! section, z* = (0.12975, -0.33025, -0.48198, 1.08987), step length 0.6475 l, step time
//! 1.330 s, velocity 0.487 l/s, specific resistance 0.0144, the new stance foot on its heel for
//! 7% of the step and then the gait-5 pattern `B C D E G I J M`, multipliers -0.742, -0.212
//! and two near 0 (so iterates approach z* with alternating sign). This simulator, written
//! from MODEL.md alone, must reproduce each of these to the digits published.

use contact_phases::{Simulator, WalkerConfig};

#[test]
fn reproduces_the_prototype_gait_of_model_md_8b() {
    let sim = Simulator::new(WalkerConfig::preset("prototype").unwrap()).unwrap();
    let run = sim.simulate(&sim.start_state().unwrap(), 30).unwrap();
    assert_eq!(run.steps.len(), 30);
    let s = run.steps.last().unwrap();
    assert!(s.failure.is_none());
    let z = s.section.as_ref().unwrap();
    for (got, want) in z.iter().zip([0.12975, -0.33025, -0.48198, 1.08987]) {
        assert!((got - want).abs() <= 1e-5, "z* component {got} vs {want}");
    }
    assert!((s.step_length.unwrap() - 0.6475).abs() <= 5e-5);
    assert!((s.step_time - 1.330).abs() <= 5e-4);
    assert!((s.velocity.unwrap() - 0.487).abs() <= 5e-4);
    assert!((s.specific_resistance.unwrap() - 0.0144).abs() <= 5e-5);
    assert!(s.sequence.ends_with("B C D E G I J M"), "{}", s.sequence);
    assert_eq!(s.gait.gait, Some(5));
    assert!(
        !s.gait.exact,
        "the heel rocking is an unlabelled configuration"
    );
    let on_heel: f64 = s
        .phases
        .iter()
        .filter(|p| p.label.to_string().starts_with("*[Heel"))
        .map(|p| p.duration)
        .sum();
    let frac = on_heel / s.step_time;
    assert!(
        (frac - 0.07).abs() <= 0.005,
        "on the heel for {frac:.4} of the step"
    );
    // Stable with a dominant multiplier near -0.742: successive deviations from the last
    // section alternate in sign and shrink by about that factor.
    let th: Vec<f64> = run
        .steps
        .iter()
        .map(|s| s.section.as_ref().unwrap()[0])
        .collect();
    let d: Vec<f64> = th.windows(2).map(|w| w[1] - w[0]).collect();
    let ratio = d[5] / d[4];
    assert!((-0.80..-0.68).contains(&ratio), "contraction ratio {ratio}");
}
