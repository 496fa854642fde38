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
