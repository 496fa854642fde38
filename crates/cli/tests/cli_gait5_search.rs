//! The `gait5` preset is what `biped search-actuation` finds (the preset's description gives
//! the command): with M = 4 kg, from the prototype gait, a stable gait 5 at the paper's
//! stiffness K = (40, 95). The search is seeded and deterministic, so rerunning it gives a
//! schedule whose fixed point is the preset's. About 6 s in release.

mod common;
use common::biped;

#[test]
fn search_actuation_finds_the_gait5_preset() {
    let out = std::env::temp_dir().join(format!("biped-gait5-{}.toml", std::process::id()));
    let o = out.to_str().unwrap();
    let (code, _, err) = biped(&[
        "search-actuation",
        "--gait",
        "5",
        "--ka",
        "40",
        "--kb",
        "95",
        "--mass",
        "4",
        "--seed",
        "1",
        "--out",
        o,
    ]);
    assert_eq!(code, 0, "{err}");
    let fp = |args: &[&str]| -> serde_json::Value {
        let (code, text, err) = biped(args);
        assert_eq!(code, 0, "{err}");
        serde_json::from_str(text.trim()).unwrap()
    };
    let found = fp(&["fixed-point", "--config", o, "--json"]);
    let preset = fp(&["fixed-point", "--preset", "gait5", "--json"]);
    let _ = std::fs::remove_file(&out);
    for v in [&found, &preset] {
        assert_eq!(v["gait"], "5", "{v}");
        assert_eq!(v["stable"], true, "{v}");
    }
    // The preset resets the knee stiffness the search had scaled (0.1 * 4 / 10) to the
    // default 0.1; that moves the fixed point by about 1e-4 at most.
    for k in ["theta1", "theta2", "dtheta1", "dtheta2"] {
        let (a, b) = (
            found["fixed_point"][k].as_f64().unwrap(),
            preset["fixed_point"][k].as_f64().unwrap(),
        );
        assert!((a - b).abs() < 1e-3, "{k}: {a} vs {b}");
    }
}
