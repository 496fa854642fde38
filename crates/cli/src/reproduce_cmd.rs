//! `biped reproduce`: the paper's section 4 from the embedded presets, in one run, with a
//! report that sets each of the paper's numbers and claims beside ours.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use biped_model::Walker;
use clap::Args;
use gait_search::study::{GaitRun, Study, StudyResult, TOE_RULE_STEPS};
use gait_search::summary::GaitSummary;

use crate::plot::gaits::{animation, comparison_figures, foot_figures, stick_figure};
use crate::plot::{atlas_picture, basin_picture, Kind, Plot, PALETTE};
use crate::reproduce_evidence::{heel_evidence, velocity_march, HeelEvidence, VelocityMarch};
use crate::survey_cmd::{survey_rows, survey_table, SurveyArgs};
use crate::{grid_io, wln, UserError};
use serde_json::Value;

/// Arguments of `biped reproduce`.
#[derive(Args, Debug)]
pub struct ReproduceArgs {
    /// Output directory (figures, CSV, REPORT.md).
    #[arg(long, default_value = "out/reproduce")]
    out: PathBuf,
    /// Grid points per axis of the K_a x K_b atlas (1 ..= 1000).
    #[arg(long, default_value_t = 6, value_parser = crate::check::axis_points)]
    atlas_n: usize,
    /// Grid points per axis of each gait's branch over K_a x K_b (1 ..= 1000).
    #[arg(long, default_value_t = 41, value_parser = crate::check::axis_points)]
    branch_n: usize,
    /// Grid points per axis of each basin (1 ..= 1000).
    #[arg(long, default_value_t = 13, value_parser = crate::check::axis_points)]
    basin_n: usize,
    /// Steps iterated per basin point (1 ..= 10000).
    #[arg(long, default_value_t = 8, value_parser = crate::check::steps)]
    basin_steps: usize,
    /// Quick run (for a first look): 7 x 7 basins; no atlas, gait branches, survey or gait-5
    /// velocity march; not with --atlas-n, --basin-n or --branch-n.
    #[arg(long, conflicts_with_all = ["atlas_n", "basin_n", "branch_n"])]
    quick: bool,
    /// Leave out the survey of the five imposed sequences (`biped survey`, a few minutes; never
    /// run with --quick).
    #[arg(long)]
    no_survey: bool,
}

/// The paper's numbers (section 4; MODEL.md 5).
const PAPER_K: [(f64, f64); 5] = contact_phases::PAPER_STIFFNESS;
/// The research log of the gait searches, shown in REPORT.md's prose.
const SEARCH_LOG: &str = include_str!("../../../docs/gait-searches.md");
const PAPER_V: [Option<f64>; 5] = [None, None, Some(0.3776), Some(0.9029), Some(0.8856)];
const PAPER_SR: [Option<f64>; 5] = [None, None, Some(0.0498), Some(0.0432), Some(0.1200)];

fn log(msg: &str) {
    if std::io::stderr().is_terminal() {
        eprintln!("{msg}");
    }
}

fn io(p: &Path) -> impl Fn(std::io::Error) -> UserError + '_ {
    move |e| UserError(format!("{}: {e}", p.display()))
}

fn fmt_opt(v: Option<f64>, p: usize) -> String {
    v.map_or("-".into(), |x| format!("{x:.p$}"))
}

/// `biped reproduce`: the library runs the study ([`Study::paper`]); this renders it.
pub fn reproduce(args: &ReproduceArgs) -> Result<String, UserError> {
    let t0 = Instant::now();
    let out = &args.out;
    crate::check::out_dir("--out", out)?;
    let study = Study::paper(
        args.basin_n,
        args.basin_steps,
        args.atlas_n,
        args.branch_n,
        args.quick,
    )
    .map_err(|e| UserError(e.to_string()))?;
    let progress = |msg: &str| log(&format!("[{:>5.1}s] {msg}", t0.elapsed().as_secs_f64()));
    let res = study.run(&progress).map_err(|e| UserError(e.to_string()))?;
    // 1. The five gaits: stick figures, hip tracks, animations.
    for run in &res.runs {
        let n = run.n;
        let walker =
            Walker::new(run.config.walker.clone()).map_err(|e| UserError(e.to_string()))?;
        stick_figure(
            &walker,
            &run.samples,
            &out.join(format!("legs_gait{n}")),
            &format!("Gait {n}: leg trajectories (two steps)"),
        )?;
        let hip: Vec<(f64, f64)> = run.samples.iter().map(|s| (s.q[0], s.q[1])).collect();
        Plot::new(&format!("Gait {n}: hip trajectory"), "x_h (l)", "y_h (l)")
            .with("hip", hip, Kind::Line, PALETTE[0])
            .save(&out.join(format!("hip_gait{n}")))?;
        animation(
            &walker,
            &run.samples,
            &out.join(format!("anim_gait{n}.svg")),
            &format!("Gait {n}"),
        )?;
    }
    // 2. Basins of the gaits that have a stable fixed point.
    for r in &res.runs {
        let (Some(b), Ok(s)) = (&r.basin, &r.summary) else {
            continue;
        };
        let dir = out.join(format!("basin_gait{}", r.n));
        grid_io::write(b, &dir, "basin")?;
        basin_picture(
            b,
            &dir,
            &format!("preset gait{} (gait {})", r.n, s.gait_name),
        )?;
    }
    // 3. Gait selection along K_a with K_b = 1.8 K_a (Figs. 14, 15, 11, 13).
    let mut branch_points: Vec<(f64, f64, Option<f64>)> = Vec::new();
    for b in &res.branches {
        for p in &b.points {
            branch_points.push((p.p, p.velocity, p.specific_resistance));
        }
    }
    branch_points.sort_by(|a, b| a.0.total_cmp(&b.0));
    let sr: Vec<(f64, f64)> = branch_points
        .iter()
        .filter_map(|p| p.2.map(|s| (p.0, s)))
        .collect();
    let vel: Vec<(f64, f64)> = branch_points.iter().map(|p| (p.0, p.1)).collect();
    if !branch_points.is_empty() {
        Plot::new(
            "Specific resistance vs ankle stiffness (K_b = 1.8 K_a)",
            "K_a (N m/rad)",
            "specific resistance",
        )
        .with("branch", sr, Kind::Points(4), PALETTE[1])
        .save(&out.join("fig14_specific_resistance_vs_stiffness"))?;
        Plot::new(
            "Velocity vs ankle stiffness (K_b = 1.8 K_a)",
            "K_a (N m/rad)",
            "velocity (l/s)",
        )
        .with("branch", vel, Kind::Points(4), PALETTE[0])
        .save(&out.join("fig15_velocity_vs_stiffness"))?;
    }
    foot_figures(&res.feet, out)?;
    // 4. The atlases, and each gait's branch.
    for (name, a) in &res.atlases {
        grid_io::write(a, out, name)?;
        atlas_picture(a, &out.join(name), &format!("K_a x K_b ({name})"))?;
    }
    for (n, a) in &res.gait_branches {
        let name = format!("branch_gait{n}");
        grid_io::write(a, out, &name)?;
        atlas_picture(
            a,
            &out.join(&name),
            &format!("the gait{n} preset's gait continued over K_a x K_b"),
        )?;
    }
    // 5. Per-gait comparison (Figs. 27-29).
    comparison_figures(&res.runs, out)?;
    // 6. The survey of the five sequences imposed (issue 13, item 3).
    let survey = if args.quick || args.no_survey {
        None
    } else {
        progress("survey of the five imposed sequences");
        let sa = SurveyArgs::for_report();
        let rows = survey_rows(&sa)?;
        let path = out.join("survey.json");
        std::fs::write(
            &path,
            format!("{}\n", serde_json::Value::Array(rows.clone())),
        )
        .map_err(io(&path))?;
        let table = survey_table(&rows);
        Some(Survey {
            command: sa.command_line(),
            table,
            rows,
        })
    };
    // 7. The evidence of the report's reasoning: the heel-strike sectors, and (not with
    // --quick) the gait-5 velocity march.
    progress("heel-strike sectors");
    let heel = heel_evidence(out)?;
    let march = match res.runs.iter().find(|r| r.n == 5) {
        Some(run) if !args.quick => match &run.summary {
            Ok(s) => {
                progress("gait 5 marched toward the paper's velocity");
                let v = PAPER_V[4].unwrap_or(f64::NAN);
                Some(velocity_march(
                    &s.raw_sequence,
                    run.config.walker.total_mass,
                    v,
                )?)
            }
            Err(_) => None,
        },
        _ => None,
    };
    // 8. The report.
    let ev = Evidence {
        survey: survey.as_ref(),
        heel: &heel,
        march: march.as_ref(),
        quick: args.quick,
    };
    let report = report(&res, &ev, t0.elapsed().as_secs_f64());
    let path = out.join("REPORT.md");
    std::fs::write(&path, &report).map_err(io(&path))?;
    Ok(format!(
        "reproduction written to {} in {:.1} s (REPORT.md, figures as PNG and SVG, animations as SVG)\n",
        out.display(),
        t0.elapsed().as_secs_f64()
    ))
}

/// The survey as the report uses it.
struct Survey {
    command: String,
    table: String,
    rows: Vec<Value>,
}

/// What the report's reasoning rests on, computed in this run.
struct Evidence<'a> {
    survey: Option<&'a Survey>,
    heel: &'a HeelEvidence,
    march: Option<&'a VelocityMarch>,
    quick: bool,
}

/// The best the survey found for gait `g`'s exact sequence, in a few words: the imposed
/// cells' best margin, and what the free engine's cells (the heel pad) found.
fn survey_best(survey: Option<&Survey>, g: usize) -> String {
    let Some(sv) = survey else {
        return "imposed sequence: survey not run".into();
    };
    let rows: Vec<&Value> = sv
        .rows
        .iter()
        .filter(|r| r["gait"].as_u64() == Some(g as u64))
        .collect();
    let (free, imposed): (Vec<&Value>, Vec<&Value>) = rows
        .iter()
        .partition(|r| r["engine"].as_str() == Some("free"));
    let best = imposed
        .iter()
        .filter(|r| r["orbit"].as_bool() == Some(true))
        .filter_map(|r| r["margin"].as_f64().map(|m| (m, r)))
        .max_by(|a, b| a.0.total_cmp(&b.0));
    let mut text = match best {
        None => format!(
            "imposed sequence: no orbit closed in {} cells",
            imposed.len()
        ),
        Some((m, r)) => format!(
            "imposed sequence: best margin {m:.3} ({}, M = {} kg) at {}",
            r["variant"].as_str().unwrap_or("?"),
            r["mass"],
            r["binding"].as_str().unwrap_or("?")
        ),
    };
    if !free.is_empty() {
        let found: Vec<&&Value> = free
            .iter()
            .filter(|r| r["orbit"].as_bool() == Some(true))
            .collect();
        let followed: u64 = free.iter().filter_map(|r| r["followed"].as_u64()).sum();
        text.push_str(&match found.first() {
            Some(r) => format!(
                "; heel pad (free engine): a fixed point at M = {} kg ({})",
                r["mass"],
                if r["stable"].as_bool() == Some(true) {
                    "stable"
                } else {
                    "unstable"
                }
            ),
            None => format!(
                "; heel pad (free engine): no fixed point in {} cells ({followed} flows walked it)",
                free.len()
            ),
        });
    }
    text
}

fn report(res: &StudyResult, ev: &Evidence, seconds: f64) -> String {
    let survey = ev.survey;
    let (runs, branches, critical, atlases, mass) = (
        &res.runs,
        &res.branches,
        &res.critical,
        &res.atlases,
        &res.mass,
    );
    // The numbers of the foot-strike's toe rule, computed (gait 4's verdict).
    let toe = &res.toe_rule;
    let mut r = String::new();
    wln!(
        r,
        "# Reproduction of Wang, Huang et al.: the seven-link walker, section 4\n"
    );
    wln!(r, "Generated by `biped reproduce` from the embedded presets in {seconds:.1} s. Model: `MODEL.md` (M = 10 kg unless a preset says otherwise). Every figure is a PNG with an SVG beside it.\n");
    wln!(r, "## The five gaits\n");
    wln!(r, "| gait | K_a, K_b | found | stable | max multiplier | v (l/s) | step length (l) | specific resistance | sequence |");
    wln!(r, "|---|---|---|---|---|---|---|---|---|");
    for run in runs {
        let k = (run.config.walker.ankle.k_a, run.config.walker.ankle.k_b);
        match &run.summary {
            Ok(s) => {
                wln!(
                    r,
                    "| {} | {}, {} | gait {}{} | {} | {:.3} | {:.4} | {:.4} | {} | `{}` |",
                    run.n,
                    k.0,
                    k.1,
                    s.gait_name,
                    if s.exact || s.gait.is_none() {
                        ""
                    } else {
                        " (pattern)"
                    },
                    s.stable,
                    s.max_multiplier,
                    s.velocity,
                    s.step_length,
                    fmt_opt(s.specific_resistance, 4),
                    s.raw_sequence
                );
            }
            Err(e) => {
                wln!(
                    r,
                    "| {} | {}, {} | no fixed point | - | - | - | - | - | {} |",
                    run.n,
                    k.0,
                    k.1,
                    e.to_string().replace('|', "/")
                );
            }
        }
    }
    wln!(
        r,
        "\nPreset descriptions (what each schedule is and where it came from):\n"
    );
    for run in runs {
        wln!(r, "- gait{}: {}", run.n, run.config.description);
    }
    wln!(r, "\n## The paper beside ours\n");
    wln!(r, "Each claim of the paper with ours beside it; the reasons are in the sections after the table.\n");
    wln!(r, "| claim (paper) | paper | ours | verdict |");
    wln!(r, "|---|---|---|---|");
    for run in runs {
        let i = run.n - 1;
        let (ka, kb) = PAPER_K[i];
        let ours = match &run.summary {
            Ok(s) => format!(
                "gait {} ({}), {}",
                s.gait_name,
                if s.stable { "stable" } else { "unstable" },
                if s.exact {
                    "exact"
                } else {
                    "with unlabelled phases"
                }
            ),
            Err(_) => "no fixed point".into(),
        };
        let a = &run.config.walker.ankle;
        let at_paper_k = (a.k_a - ka).abs() < 1e-9 && (a.k_b - kb).abs() < 1e-9;
        let same_gait = matches!(&run.summary, Ok(s) if s.gait == Some(run.n as u8) && s.stable);
        let agrees = same_gait && at_paper_k;
        let mass = run.config.walker.total_mass;
        let exact = matches!(&run.summary, Ok(s) if s.exact);
        let paper_has_fh = contact_phases::record::GAITS[i].contains("F H");
        let imposed = survey_best(survey, run.n);
        let why = if agrees {
            let mut w = "agrees".to_string();
            if mass != 10.0 {
                w.push_str(&format!(
                    ", with M = {mass} kg (MODEL.md's default is 10 kg)"
                ));
            }
            if !exact {
                w.push_str("; inexact: the new stance foot rocks on its heel for longer than the chatter threshold");
            }
            if let Ok(s) = &run.summary {
                if s.max_scuff_depth > 0.0 {
                    w.push_str(&format!(
                        "; its swing foot passes {:.1} mm under the ground at most (scuffing, which the paper allows; `biped gait --scuff-depth` counts it)",
                        1e3 * s.max_scuff_depth
                    ));
                }
            }
            w.push_str(&format!("; {imposed}"));
            w
        } else if paper_has_fh {
            format!("differs: not found; {imposed}; [why](#the-heel-strike-f-followed-by-h-gaits-1-2-3)")
        } else if contact_phases::record::GAITS[i].contains("I L") {
            format!("differs: not found; {imposed}; [why](#the-foot-strike-l-keeping-the-trailing-toe-gait-4)")
        } else if same_gait {
            format!(
                "differs: a stable gait {} exists, but at K = ({:.2}, {:.2}), not at the paper's stiffness (see the preset description)",
                run.n, a.k_a, a.k_b
            )
        } else {
            format!("differs, because no schedule found so far gives a stable gait {} at this stiffness in this model (see the preset description)", run.n)
        };
        wln!(
            r,
            "| gait {} exists at K = ({ka}, {kb}) | stable gait {} | {ours} | {why} |",
            run.n,
            run.n
        );
        if let (Some(v), Some(sr)) = (PAPER_V[i], PAPER_SR[i]) {
            let (ov, osr) = match &run.summary {
                Ok(s) => (
                    format!("{:.4}", s.velocity),
                    fmt_opt(s.specific_resistance, 4),
                ),
                Err(_) => ("-".into(), "-".into()),
            };
            let verdict = match &run.summary {
                Ok(s) if same_gait => {
                    let dv = (s.velocity - v) / v;
                    format!(
                        "{} (velocity {:+.0}%{})",
                        if dv.abs() < 0.2 && agrees {
                            "agrees roughly"
                        } else {
                            "differs"
                        },
                        100.0 * dv,
                        if at_paper_k {
                            ""
                        } else {
                            ", and at another stiffness"
                        }
                    )
                }
                _ => "differs: not the same gait".into(),
            };
            wln!(
                r,
                "| gait {} velocity, specific resistance | {v}, {sr} | {ov}, {osr} | {verdict} |",
                run.n
            );
        }
    }
    match ev.march {
        Some(m) => wln!(
            r,
            "| an admissible gait 5 at K = (40, 95) walks at {} l/s | stable gait 5 | {} | {} |",
            m.target,
            m.short(),
            if m.admissible() {
                "agrees".to_string()
            } else {
                format!(
                    "differs: not found with the torques within +/-{} N m; [below](#gait-5-at-the-papers-velocity)",
                    m.bound
                )
            }
        ),
        None => wln!(
            r,
            "| an admissible gait 5 at K = (40, 95) walks at {} l/s | stable gait 5 | {} | - |",
            PAPER_V[4].unwrap_or(f64::NAN),
            if ev.quick {
                "not run (--quick)"
            } else {
                "no gait-5 orbit to start from"
            }
        ),
    }
    let crit = match &critical {
        Some((p, a, b)) => format!("gait {a} -> {b} at K_a = {p:.2}"),
        None => "no 1 <-> 2 change on the branches computed".into(),
    };
    let crit_ok = critical
        .as_ref()
        .is_some_and(|(p, _, _)| (40.0..=50.0).contains(p));
    wln!(r, "| gait 1 turns into gait 2 as K_a grows (K_b = 1.8 K_a) | between K_a = 40 and 50 | {crit} | {} |", if crit_ok { "agrees" } else { "differs (see the stiffness study below)" });
    // Orderings and basins compare our gaits with the paper's: only presets that give their
    // own gait take part (a gait-5 pattern found at gait 3's stiffness is not gait 3).
    let own_gait = |r: &GaitRun| matches!(&r.summary, Ok(s) if s.gait == Some(r.n as u8));
    let summaries: Vec<(usize, &GaitSummary)> = runs
        .iter()
        .filter(|r| own_gait(r))
        .filter_map(|r| r.summary.as_ref().ok().map(|s| (r.n, s)))
        .collect();
    let by = |f: &dyn Fn(&GaitSummary) -> f64| {
        let mut v: Vec<(usize, f64)> = summaries.iter().map(|(n, s)| (*n, f(s))).collect();
        v.sort_by(|a, b| b.1.total_cmp(&a.1));
        v.iter()
            .map(|(n, x)| format!("{n} ({x:.3})"))
            .collect::<Vec<_>>()
            .join(" > ")
    };
    wln!(
        r,
        "| ordering of step length (4.2.3) | gaits 4, 5 longest; gait 1 shortest | {} | {} |",
        by(&|s| s.step_length),
        if summaries.len() == 5 {
            "compare"
        } else {
            "incomplete: not every gait found"
        }
    );
    wln!(
        r,
        "| ordering of velocity | 4 > 5 > 3 > 2 > 1 (4, 5 much faster; 1 slowest) | {} | {} |",
        by(&|s| s.velocity),
        if summaries.len() == 5 {
            "compare"
        } else {
            "incomplete"
        }
    );
    wln!(
        r,
        "| ordering of specific resistance | 5 highest; 2 and 4 lowest | {} | {} |",
        by(&|s| s.specific_resistance.unwrap_or(f64::NAN)),
        if summaries.len() == 5 {
            "compare"
        } else {
            "incomplete"
        }
    );
    let basins: Vec<String> = runs
        .iter()
        .filter(|r| own_gait(r))
        .filter_map(|r| {
            r.basin
                .as_ref()
                .map(|b| format!("gait {}: {:.1}%", r.n, 100.0 * b.converged_fraction()))
        })
        .collect();
    wln!(r, "| basins: gaits 1, 2 larger than 3, 4, 5; gait 2 larger than gait 1 | Figs. 16, 20, 23, 26 | {} | {} |", if basins.is_empty() { "no stable gait to take a basin of".into() } else { basins.join(", ") }, if basins.len() == 5 { "compare" } else { "incomplete" });
    let atlas_mass = res.atlas_base.walker.total_mass;
    for (name, a) in atlases {
        let mut counts: Vec<(String, usize)> = Vec::new();
        for p in a.points.iter().filter(|p| p.found && p.stable) {
            match counts.iter_mut().find(|(g, _)| *g == p.gait) {
                Some(c) => c.1 += 1,
                None => counts.push((p.gait.clone(), 1)),
            }
        }
        let ranges = a
            .axes
            .iter()
            .map(|x| {
                format!(
                    "{} in [{}, {}]",
                    x.path,
                    x.values.first().unwrap_or(&0.0),
                    x.values.last().unwrap_or(&0.0)
                )
            })
            .collect::<Vec<_>>()
            .join(", ");
        let found = if counts.is_empty() {
            "no stable gait on the grid".to_string()
        } else {
            counts
                .iter()
                .map(|(g, n)| format!("gait {g}: {n}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        // Which gaits, and from which K_a on (the stable points).
        let stable: Vec<_> = a.points.iter().filter(|p| p.found && p.stable).collect();
        let a_min = stable.iter().map(|p| p.a).fold(f64::INFINITY, f64::min);
        let kinds: Vec<&str> = counts.iter().map(|(g, _)| g.as_str()).collect();
        let verdict = if kinds.iter().any(|g| ["1", "2", "3", "4"].contains(g)) {
            "compare (see the figure)".to_string()
        } else if stable.is_empty() {
            format!("differs: no stable gait on this grid (M = {atlas_mass} kg)")
        } else {
            format!(
                "differs: only gait {} on this grid (M = {atlas_mass} kg), from K_a = {a_min} on (`{name}.png`)",
                kinds.join(", ")
            )
        };
        wln!(r, "| gait 3 where K_a, K_b close and large; 4, 5 where K_b/K_a large | section 4.1 | {name} ({ranges}, {} points): {found} | {verdict} |", a.points.len());
    }
    for (n, a) in &res.gait_branches {
        let (ours, verdict) = branch_summary(a, *n, runs);
        wln!(
            r,
            "| gait 5 where K_b/K_a is large (section 4.1) | section 4.1 | {ours} | {verdict} |"
        );
    }
    let (m_lo, m_hi) = mass
        .iter()
        .flat_map(|b| b.points.iter().map(|p| p.p))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), m| {
            (a.min(m), b.max(m))
        });
    let gait5_mass = runs
        .iter()
        .find(|r| r.n == 5)
        .map_or(f64::NAN, |r| r.config.walker.total_mass);
    wln!(
        r,
        "| total mass M (the paper leaves it open) | - | 10 kg by default (MODEL.md 1); the prototype gait exists for M in [{m_lo:.2}, {m_hi:.2}] kg (torques, stiffness fixed); the `gait5` preset has M = {gait5_mass} kg | partly calibrated: gait 5 at the paper's stiffness needs the lighter walker, and not at the paper's velocity |"
    );
    why_not_found(&mut r, ev, toe);
    if !res.gait_branches.is_empty() {
        wln!(
            r,
            "\n## Where the gaits exist: their branches over K_a x K_b\n"
        );
        wln!(r, "Each preset that walks its own gait is continued over K_a x K_b: from the grid node nearest the preset's stiffness, each node by Newton from a solved neighbour's fixed point, wave by wave (`gait_search::branch_atlas`, `biped atlas --branch`). A node the branch does not reach is one where Newton failed from every solved neighbour, or one beyond those: the gait may end there, or need a finer grid to follow.\n");
        let without: Vec<String> = runs
            .iter()
            .filter(|r| !res.gait_branches.iter().any(|(n, _)| *n == r.n))
            .map(|r| format!("gait{}", r.n))
            .collect();
        if !without.is_empty() {
            wln!(
                r,
                "No branch from {}: those presets do not walk their own gait.\n",
                without.join(", ")
            );
        }
        for (n, a) in &res.gait_branches {
            let (ours, _) = branch_summary(a, *n, runs);
            wln!(
                r,
                "- {ours}.\n\n![branch of gait {n}](branch_gait{n}.png)\n"
            );
        }
        // Multistability needs two branches of one walker (the same configuration but for
        // the axes): say whether the run has any.
        let same_walker = |x: usize, y: usize| {
            let cfg = |k: usize| {
                runs.iter().find(|r| r.n == k).map(|r| {
                    let mut c = r.config.clone();
                    c.walker.ankle.k_a = 0.0;
                    c.walker.ankle.k_b = 0.0;
                    c.start.z.clear();
                    c.description.clear();
                    c
                })
            };
            cfg(x).is_some() && cfg(x) == cfg(y)
        };
        let mut pairs = Vec::new();
        for (k, (x, ax)) in res.gait_branches.iter().enumerate() {
            for (y, ay) in &res.gait_branches[k + 1..] {
                if same_walker(*x, *y) {
                    let o = gait_search::branch_atlas::overlap(ax, ay).unwrap_or_default();
                    pairs.push(format!(
                        "gaits {x} and {y}: {} nodes with both stable",
                        o.len()
                    ));
                }
            }
        }
        if pairs.is_empty() {
            wln!(r, "Multistability: no two branches of one walker in this run, so no overlap to show.\n");
        } else {
            wln!(r, "Multistability: {}.\n", pairs.join("; "));
        }
    }
    wln!(
        r,
        "\n## Stiffness study (paper section 4.1, Figs. 11, 13-15)\n"
    );
    if let Some(ls) = &res.line_start {
        match ls.moved_from_k_b {
            Some(kb) => wln!(r, "No gait-1 or gait-2 preset has a fixed point on the line K_b = 1.8 K_a, so the branch below is not the paper's gait 1 -> 2 one: it is the gait{} preset's gait (gait {} there), moved onto the line in K_b from {kb} to {} at K_a = {}, then continued along it both ways. Figs. 11 and 13-15 are drawn from it.\n", ls.preset, ls.gait, 1.8 * ls.k_a, ls.k_a),
            None => wln!(r, "The branch starts from the gait{} preset (gait {} at K_a = {}), on the line.\n", ls.preset, ls.gait, ls.k_a),
        }
    }
    for b in branches {
        let first = b.points.first().map_or(f64::NAN, |p| p.p);
        let last = b.points.last().map_or(f64::NAN, |p| p.p);
        wln!(r, "- branch in K_a from {first:.2} to {last:.2} ({} points), end: `{}`; gait changes: {:?}", b.points.len(), serde_json::to_string(&b.end).unwrap_or_default(), b.gait_changes);
    }
    if branches.is_empty() {
        wln!(r, "- no branch: no preset on the line K_b = 1.8 K_a (gait1, gait2) has a fixed point to start the continuation from.");
    }
    if branches.iter().any(|b| !b.points.is_empty()) {
        wln!(r, "\n![Fig. 14](fig14_specific_resistance_vs_stiffness.png) ![Fig. 15](fig15_velocity_vs_stiffness.png)\n");
        wln!(
            r,
            "![Fig. 11](fig11_foot_angles.png) ![Fig. 13](fig13_trailing_heel_force.png)\n"
        );
        if res.line_start.as_ref().is_some_and(|l| l.gait == "5") {
            wln!(r, "Fig. 13 is a gait-1 quantity: in gait 5 the trailing foot is on its toe (E) when the heel strikes (G), so its heel force is zero there.\n");
        }
    } else {
        wln!(
            r,
            "\nFigs. 11, 13, 14 and 15 need that branch: they are not drawn in this run.\n"
        );
    }
    wln!(
        r,
        "## The five sequences imposed: a survey over the mass and the impact model\n"
    );
    match survey.map(|s| (&s.command, &s.table)) {
        Some((cmd, table)) => {
            wln!(r, "Each row imposes the paper's sequence of the gait on its preset's walker at the paper's stiffness, with the total mass and the impact-model variant of the row (MODEL.md 6b; `paper` is MODEL.md's own model, the others change one assumption each: `biped survey --help` names them). Guided flows of the imposed sequence from perturbed starts and torques give first guesses; the sequence solver closes the orbit; the margin search over the hip torques of the sequence's labels gives the best margin, and its binding constraint names what forbids the gait where it is negative. A row with no orbit, or a negative margin, is a result of that search only (its flows, solves and budget), not a proof. Computed by `{cmd}` (survey.json holds every field).\n");
            wln!(r, "{table}");
        }
        None => wln!(
            r,
            "Not run (`--quick` or `--no-survey`); `biped survey` computes it.\n"
        ),
    }
    wln!(r, "## Figures per gait\n");
    for run in runs {
        wln!(r, "### Gait {}\n", run.n);
        wln!(r, "![legs](legs_gait{0}.png) ![hip](hip_gait{0}.png)\n\nAnimation: [anim_gait{0}.svg](anim_gait{0}.svg)\n", run.n);
        if run.basin.is_some() {
            wln!(r, "![basin](basin_gait{0}.png)\n", run.n);
        }
    }
    wln!(r, "## Comparison (Figs. 27-29)\n\n![27](fig27_step_length.png) ![28](fig28_velocity.png) ![29](fig29_specific_resistance.png)\n");
    for (name, _) in atlases {
        wln!(r, "## {name}\n\n![{name}]({name}.png)\n");
    }
    // The research log of the gait searches (docs/gait-searches.md): what was tried, not
    // recomputed here.
    let log = SEARCH_LOG
        .replacen(
            "# The gait searches so far",
            "## Research log: the gait searches so far (docs/gait-searches.md, not recomputed)",
            1,
        )
        .replace("\n## ", "\n### ");
    wln!(r, "{}", log.trim_end());
    r
}

/// A gait's branch over `K_a x K_b` in a few words: where it is stable, and the verdict on
/// the paper's "gait 5 where K_b / K_a is large".
fn branch_summary(a: &gait_search::atlas::Atlas, n: usize, runs: &[GaitRun]) -> (String, String) {
    let mass = runs
        .iter()
        .find(|r| r.n == n)
        .map_or(f64::NAN, |r| r.config.walker.total_mass);
    let stable: Vec<_> = a.points.iter().filter(|p| p.found && p.stable).collect();
    let found = a.points.iter().filter(|p| p.found).count();
    if stable.is_empty() {
        return (
            format!(
                "the gait{n} branch (M = {mass} kg): no stable node of {}",
                a.points.len()
            ),
            "differs".into(),
        );
    }
    let range = |f: &dyn Fn(&&gait_search::atlas::AtlasPoint) -> f64| {
        stable
            .iter()
            .map(f)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            })
    };
    let (a0, a1) = range(&|p| p.a);
    let (b0, b1) = range(&|p| p.b);
    let (q0, q1) = range(&|p| p.b / p.a);
    let mut gaits: Vec<&str> = stable.iter().map(|p| p.gait.as_str()).collect();
    gaits.sort_unstable();
    gaits.dedup();
    let ours = format!(
        "the gait{n} branch (M = {mass} kg): {} stable of {found} nodes reached ({} on the grid), gait {}, K_a in [{a0}, {a1}], K_b in [{b0}, {b1}], K_b/K_a {q0:.2} to {q1:.2}",
        stable.len(),
        a.points.len(),
        gaits.join(", ")
    );
    let verdict = if q0 >= 1.0 {
        "partly: the stable nodes the branch reached all have K_b >= K_a, in a narrow band of K_a; [map](#where-the-gaits-exist-their-branches-over-k_a-x-k_b)".to_string()
    } else {
        "differs: the branch is stable also where K_b < K_a; [map](#where-the-gaits-exist-their-branches-over-k_a-x-k_b)"
            .to_string()
    };
    (ours, verdict)
}

/// The prose behind the table's verdicts on gaits 1-5, from the evidence computed in this run.
fn why_not_found(mut r: &mut String, ev: &Evidence, toe: &gait_search::study::ToeRule) {
    wln!(r, "\n## Why gaits 1-4 are not found here\n");
    wln!(r, "### The heel-strike F followed by H (gaits 1, 2, 3)\n");
    let h = ev.heel;
    wln!(r, "Gaits 1, 2 and 3 have a heel-strike F after which the trailing foot stays flat on the ground with the arriving heel (H). At that impact every constraint but the new heel's already holds, so every impulse is linear in the arriving heel's velocity: the outcome depends on the pose and on the direction of that velocity only, not on the speed, the torques, the stiffness or M. This run swept every direction at {} poses of the seven-link walker (phase D, trailing foot flat, swing heel on the ground, steps {:.2}-{:.2} l, several pitches of the arriving foot; `biped heel-strike` writes the same tables, the test `heel_strike_sectors` checks them). Descending heel directions that give F H:\n", h.poses(), h.steps.first().unwrap_or(&f64::NAN), h.steps.last().unwrap_or(&f64::NAN));
    wln!(r, "{}", h.lines());
    wln!(r, "![heel-strike sectors](heel_sectors.png)\n");
    wln!(r, "So F H is rare in this model, not shown impossible: whether a periodic gait reaches those directions is what the imposed sequences below test.\n");
    wln!(
        r,
        "### The foot-strike L keeping the trailing toe (gait 4)\n"
    );
    wln!(r, "Gait 4's foot-strike L must keep the trailing toe for the push-off A that follows. In this model L keeps it only while the trailing foot is within about {} rad of flat at a step of {} l ({} rad at {} l), whatever the pre-impact velocity (test `foot_strike_on_a_trailing_toe`). The gait found at gait 4's preset has its trailing foot at {} rad already at the heel-strike G, turning at {} rad/s: L, when it comes before the toe-off, releases the toe.\n", fmt_opt(toe.critical[0].map(f64::abs), 2), TOE_RULE_STEPS[0], fmt_opt(toe.critical[1].map(f64::abs), 2), TOE_RULE_STEPS[1], fmt_opt(toe.heel_strike.map(|x| x.0.abs()), 2), fmt_opt(toe.heel_strike.map(|x| x.1.abs()), 1));
    wln!(r, "### The exact sequences imposed\n");
    match ev.survey {
        Some(_) => wln!(r, "The survey below imposes each of the five sequences at its stiffness over the impact-model variants and masses; the table's verdicts quote its best cell per gait. A negative best margin names the constraint that forbids the gait in that search.\n"),
        None => wln!(r, "Not run in this run (`--quick` or `--no-survey`): `biped survey` imposes each sequence over the impact-model variants and masses.\n"),
    }
    wln!(r, "### Gait 5 at the paper's velocity\n");
    match ev.march {
        Some(m) => {
            wln!(r, "The sequence the `gait5` preset walks, imposed, its velocity moved from the preset's toward {} l/s by a homotopy in the target (each step an orbit solve, halved where it fails), the five torques of its phases free within +/-{} N m (the survey's bounds for this mass): {}.", m.target, m.bound, m.short());
            if let Some(why) = m.reason() {
                wln!(r, "The solver says: {why}.");
            }
            wln!(r, "\nComputed by `{}`.\n", m.command());
        }
        None => wln!(
            r,
            "{}\n",
            if ev.quick {
                "Not run with `--quick`."
            } else {
                "No gait-5 orbit to start from."
            }
        ),
    }
}
