//! `biped model` and `biped config` as a user runs them: the JSON report's fields and values
//! (the compass gait's leg: 5 kg at 0.5 m, inertia 5 * 0.5^2 = 1.25 kg m^2), a preset printed
//! by `biped config` read back by `--config` to the same parameters, and bad input answered
//! with a message naming the file, the field and the reason, and exit code 2.

mod common;
use common::biped;

fn tmp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("biped-cli-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn model_json_reports_the_compass_gait_leg() {
    let (code, out, _) = biped(&["model", "--preset", "compass-gait", "--json"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(v["preset"], "compass-gait");
    assert_eq!(
        v["coordinates"],
        serde_json::json!(["x_h", "y_h", "theta1", "theta2"])
    );
    assert!((v["total_mass"].as_f64().unwrap() - 20.0).abs() < 1e-12);
    assert!((v["leg_mass"].as_f64().unwrap() - 5.0).abs() < 1e-12);
    assert!((v["leg_com_from_hip"].as_f64().unwrap() - 0.5).abs() < 1e-12);
    assert!((v["leg_inertia_about_hip"].as_f64().unwrap() - 1.25).abs() < 1e-12);
    assert_eq!(v["parameters"]["gravity"], 9.81);
}

#[test]
fn model_json_of_the_seven_link_walker() {
    let (code, out, _) = biped(&["model", "--json"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(v["coordinates"].as_array().unwrap().len(), 8);
    // Table I: m_l = m_t + m_s = 0.1538 of M = 10 kg.
    assert!((v["leg_mass"].as_f64().unwrap() - 1.538).abs() < 1e-12);
    let (code, table, _) = biped(&["model"]);
    assert_eq!(code, 0);
    assert!(table.contains("theta2s") && table.contains("leg inertia"));
}

#[test]
fn config_round_trips_through_model() {
    for preset in ["seven-link", "compass-gait"] {
        let (code, text, _) = biped(&["config", "--preset", preset]);
        assert_eq!(code, 0);
        let path = tmp(&format!("{preset}.toml"));
        std::fs::write(&path, &text).unwrap();
        let (_, a, _) = biped(&["model", "--preset", preset, "--json"]);
        let (code, b, _) = biped(&["model", "--config", path.to_str().unwrap(), "--json"]);
        assert_eq!(code, 0);
        let a: serde_json::Value = serde_json::from_str(a.trim()).unwrap();
        let b: serde_json::Value = serde_json::from_str(b.trim()).unwrap();
        assert_eq!(a["parameters"], b["parameters"]);
    }
}

#[test]
fn a_bad_file_names_file_field_and_reason_with_exit_code_2() {
    let (_, text, _) = biped(&["config"]);
    let path = tmp("bad.toml");
    std::fs::write(&path, text.replace("mass = 0.0461", "mass = -0.0461")).unwrap();
    let (code, _, err) = biped(&["model", "--config", path.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(
        err.contains("bad.toml") && err.contains("shank.mass") && err.contains("positive"),
        "{err}"
    );

    std::fs::write(&path, text.replace("[knee]", "[knee]\nspeed = 2.0")).unwrap();
    let (code, _, err) = biped(&["model", "--config", path.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("bad.toml") && err.contains("speed"), "{err}");

    let (code, _, err) = biped(&["model", "--config", "/nonexistent/walker.toml"]);
    assert_eq!(code, 2);
    assert!(err.contains("walker.toml"), "{err}");
    let (code, _, _) = biped(&["model", "--preset", "nine-link"]);
    assert_eq!(code, 2);
    let (code, _, _) = biped(&["model", "--frobnicate"]);
    assert_eq!(code, 2);
}
