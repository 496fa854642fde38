//! The gait presets may not claim what they do not deliver ("never relabel another gait"), and
//! a disclaimer must be true and say what the preset gives instead:
//! - a preset `gaitN` whose description does not disclaim (`NOT found`) must give, at the
//!   paper's stiffness of gait N, a stable fixed point classified as gait N, and say "stable
//!   gait N" (and "inexact" if the gait is a pattern with unlabelled phases);
//! - a disclaiming preset must not be a stable gait N at the paper's stiffness (the disclaimer
//!   would be false), must name the paper's sequence of gait N, and must say what it gives: "no
//!   fixed point" if Newton finds none from its start, else the gait it walks ("gait-5
//!   pattern", or "gait G") and whether that is stable.

use contact_phases::record::GAITS;
use contact_phases::WalkerConfig;
use gait_search::summary::summarize;

const PAPER_K: [(f64, f64); 5] = contact_phases::PAPER_STIFFNESS;

#[test]
fn each_gait_preset_is_what_its_description_says() {
    for n in 1..=5u8 {
        let cfg = WalkerConfig::preset(&format!("gait{n}")).unwrap();
        let d = &cfg.description;
        let disclaims = d.contains("NOT found");
        let k = (cfg.walker.ankle.k_a, cfg.walker.ankle.k_b);
        let at_paper_k = k == PAPER_K[n as usize - 1];
        assert!(
            d.contains(GAITS[n as usize - 1]),
            "gait{n}: the description does not name the paper's sequence {}: {d}",
            GAITS[n as usize - 1]
        );
        match summarize(&cfg) {
            Ok(s) => {
                let is_it = s.gait == Some(n) && s.stable && at_paper_k;
                if disclaims {
                    assert!(!is_it, "gait{n}: disclaims, but is a stable gait {n}: {d}");
                    let g = s.gait.map_or("other".to_string(), |g| g.to_string());
                    let named = d.contains(&format!("gait-{g} pattern"))
                        || d.contains(&format!("gait {g}"));
                    assert!(named, "gait{n}: gives gait {g} but does not say so: {d}");
                    let stability = if s.stable { "stable" } else { "unstable" };
                    assert!(
                        d.contains(stability),
                        "gait{n}: its gait is {stability}, the description does not say so: {d}"
                    );
                } else {
                    assert!(
                        is_it,
                        "gait{n}: claims gait {n} but gives gait {} (stable {}) at K = {k:?}: {d}",
                        s.gait_name, s.stable
                    );
                    assert!(d.contains(&format!("stable gait {n}")), "gait{n}: {d}");
                    assert_eq!(
                        d.contains("inexact"),
                        !s.exact,
                        "gait{n}: exact = {}, the description says otherwise: {d}",
                        s.exact
                    );
                }
            }
            Err(e) => {
                assert!(
                    disclaims,
                    "gait{n}: no fixed point ({e}) but no disclaimer: {d}"
                );
                assert!(
                    d.contains("no fixed point"),
                    "gait{n}: has no fixed point ({e}), the description does not say so: {d}"
                );
            }
        }
    }
}
