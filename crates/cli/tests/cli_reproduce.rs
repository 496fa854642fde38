//! `biped reproduce --quick` runs end to end from the embedded presets and writes the report
//! (with the table that sets the paper's claims beside ours, in rows of readable length, and
//! the prose of its reasons), the figures as PNG and SVG and an animation per gait.

use std::process::Command;

#[test]
fn quick_reproduction_writes_report_figures_and_animations() {
    let dir = std::env::temp_dir().join(format!("biped-reproduce-{}", std::process::id()));
    let out = Command::new(env!("CARGO_BIN_EXE_biped"))
        .args(["reproduce", "--quick", "--out", dir.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report = std::fs::read_to_string(dir.join("REPORT.md")).unwrap();
    assert!(report.contains("| claim (paper) | paper | ours | verdict |"));
    for n in 1..=5 {
        assert!(
            report.contains(&format!("gait {n} exists at K")),
            "row of gait {n}"
        );
        assert!(dir.join(format!("legs_gait{n}.png")).exists());
        assert!(dir.join(format!("hip_gait{n}.svg")).exists());
        assert!(dir.join(format!("anim_gait{n}.svg")).exists());
    }
    // The reasons behind the verdicts are prose after the table, with the heel-strike
    // sectors computed and drawn in the run; every table row stays readable.
    assert!(report.contains("## Why gaits 1-4 are not found here"));
    assert!(report.contains("rigid arriving ankle, foot pitch"));
    assert!(report.contains("![heel-strike sectors](heel_sectors.png)"));
    let widest = report
        .lines()
        .filter(|l| l.starts_with('|'))
        .map(str::len)
        .max()
        .unwrap_or(0);
    assert!(widest <= 600, "a table row of {widest} characters");
    // No gait-1 or gait-2 preset is on the line K_b = 1.8 K_a: the stiffness study moves the
    // gait5 preset's gait onto it and draws Figs. 11, 13-15 from that branch.
    assert!(
        report.contains("preset's gait (gait 5 there), moved onto the line in K_b"),
        "stiffness study start"
    );
    for f in [
        "fig14_specific_resistance_vs_stiffness.png",
        "fig15_velocity_vs_stiffness.png",
        "fig11_foot_angles.png",
        "heel_sectors.png",
        "heel_sectors.svg",
        "fig27_step_length.png",
        "fig28_velocity.png",
        "fig29_specific_resistance.png",
    ] {
        assert!(dir.join(f).exists(), "{f}");
    }
}

#[test]
#[ignore = "about 2.5 minutes: cargo test --release -p biped-cli --test cli_reproduce -- --ignored"]
fn full_reproduction_computes_the_survey_the_branch_map_and_the_velocity_march() {
    let dir = std::env::temp_dir().join(format!("biped-reproduce-full-{}", std::process::id()));
    let out = Command::new(env!("CARGO_BIN_EXE_biped"))
        .args(["reproduce", "--out", dir.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report = std::fs::read_to_string(dir.join("REPORT.md")).unwrap();
    // The survey over every variant, quoted per gait in the claims table.
    assert!(dir.join("survey.json").exists());
    let survey: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("survey.json")).unwrap()).unwrap();
    assert_eq!(survey.as_array().map(Vec::len), Some(135));
    assert_eq!(
        report.matches("imposed sequence: ").count(),
        5,
        "one per gait row"
    );
    // The heel-pad cells, surveyed in the free engine, quoted in each gait's row too.
    assert_eq!(
        report.matches("heel pad (free engine): ").count(),
        5,
        "one per gait row"
    );
    // The gait-5 branch over K_a x K_b, drawn, with its row and section.
    assert!(dir.join("branch_gait5.png").exists());
    assert!(report.contains("## Where the gaits exist: their branches over K_a x K_b"));
    assert!(report.contains("| gait 5 where K_b/K_a is large (section 4.1) |"));
    // The velocity march toward the paper's gait-5 velocity, with the command that repeats it.
    assert!(report.contains("walks at 0.8856 l/s | stable gait 5 |"));
    assert!(report.contains("Computed by `biped gait --preset gait5 --sequence"));
    let widest = report
        .lines()
        .filter(|l| l.starts_with('|'))
        .map(str::len)
        .max()
        .unwrap_or(0);
    assert!(widest <= 600, "a table row of {widest} characters");
    let _ = std::fs::remove_dir_all(&dir);
}
