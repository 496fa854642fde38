//! The reproduction study of the paper's section 4 as a typed value ([`Study`]) that the
//! library runs ([`Study::run`]) into a [`StudyResult`]: what `biped reproduce` computes, and
//! then renders as figures and `REPORT.md`.
//!
//! The plan, in order:
//! 1. the five gait presets: each one's gait ([`summarize`]) and a sampled trajectory from its
//!    fixed point;
//! 2. a basin slice around each stable gait (narrow in `theta1`: MODEL.md 8b);
//! 3. the stiffness study: the first gait on the line `K_b = 1.8 K_a` continued in `K_a` up to
//!    70 and down to 10, and trajectories along it at a few `K_a` (the foot angles and the
//!    trailing-heel force of Figs. 11 and 13);
//! 4. atlases over `K_a x K_b` (the paper's range, a local one and a zoom), unless quick;
//! 5. the total mass: the prototype gait continued in `M` up to 20 kg and down to 4 kg.
//!
//! Everything is deterministic, so the result is the same whatever the thread count.

use contact_phases::{Sample, Simulator, WalkerConfig};

use crate::atlas::{compute_atlas, Atlas, AtlasError, AtlasSpec, Axis};
use crate::basin::{compute_basin, Basin, BasinSpec};
use crate::continuation::{continue_branch, Branch, ContinuationSpec};
use crate::factory::MapFactory;
use crate::foot_strike_map::WalkerMapOptions;
use crate::grid::linspace;
use crate::newton::NewtonOptions;
use crate::params::Tie;
use crate::summary::{summarize, GaitSummary, SummaryError};

/// One atlas of the study.
#[derive(Debug, Clone, PartialEq)]
pub struct AtlasPlan {
    /// Its name (`atlas`, `atlas_local`, ...): the stem of its files.
    pub name: &'static str,
    /// The range of `K_a`, N m/rad.
    pub k_a: (f64, f64),
    /// The range of `K_b`, N m/rad.
    pub k_b: (f64, f64),
}

/// What the study computes.
#[derive(Debug, Clone, PartialEq)]
pub struct Study {
    /// The gait presets, `gait1` .. `gait5`, in order.
    pub gaits: Vec<WalkerConfig>,
    /// Grid points per axis of each basin.
    pub basin_n: usize,
    /// Steps iterated per basin point.
    pub basin_steps: usize,
    /// Grid points per axis of each atlas (0: no atlas).
    pub atlas_n: usize,
    /// The atlases.
    pub atlases: Vec<AtlasPlan>,
    /// Grid points per axis of each gait's branch over `K_a x K_b` in [10, 110] N m/rad
    /// ([`crate::branch_atlas`], from each preset that walks its own gait; 0: none).
    pub branch_n: usize,
    /// The `K_a` at which the foot figures sample the stiffness branch.
    pub foot_k_a: Vec<f64>,
    /// The prototype preset (the mass study's start).
    pub prototype: Option<WalkerConfig>,
}

impl Study {
    /// The study of the paper's section 4 on the embedded presets: basins of `basin_n` points
    /// per axis (7 if `quick`) iterated `basin_steps` steps, atlases of `atlas_n` points per
    /// axis and gait branches of `branch_n` (none if `quick` or 0).
    pub fn paper(
        basin_n: usize,
        basin_steps: usize,
        atlas_n: usize,
        branch_n: usize,
        quick: bool,
    ) -> Result<Study, contact_phases::PhaseError> {
        let gaits = (1..=5)
            .map(|n| WalkerConfig::preset(&format!("gait{n}")))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Study {
            gaits,
            basin_n: if quick { 7 } else { basin_n },
            basin_steps,
            atlas_n: if quick { 0 } else { atlas_n },
            branch_n: if quick { 0 } else { branch_n },
            atlases: vec![
                AtlasPlan {
                    name: "atlas",
                    k_a: (10.0, 110.0),
                    k_b: (10.0, 110.0),
                },
                AtlasPlan {
                    name: "atlas_local",
                    k_a: (60.0, 110.0),
                    k_b: (80.0, 120.0),
                },
                AtlasPlan {
                    name: "atlas_zoom",
                    k_a: (88.0, 98.0),
                    k_b: (96.0, 106.0),
                },
            ],
            foot_k_a: vec![20.0, 40.0, 50.0, 62.0],
            prototype: WalkerConfig::preset("prototype").ok(),
        })
    }
}

/// One gait preset's results.
#[derive(Debug)]
pub struct GaitRun {
    /// Which gait, 1..5.
    pub n: usize,
    /// The preset.
    pub config: WalkerConfig,
    /// Its gait, or why none was found.
    pub summary: Result<GaitSummary, SummaryError>,
    /// Three steps from the fixed point (or the start), sampled every 0.01 s.
    pub samples: Vec<Sample>,
    /// The basin slice, for a stable gait.
    pub basin: Option<Basin>,
}

/// One step along the stiffness branch, for the foot figures.
#[derive(Debug, Clone)]
pub struct FootTrace {
    /// Which of [`Study::foot_k_a`] it samples (its index).
    pub slot: usize,
    /// The branch point's `K_a` (`K_b = 1.8 K_a`).
    pub k_a: f64,
    /// Its configuration.
    pub config: WalkerConfig,
    /// One step from its fixed point, sampled every 0.002 s.
    pub samples: Vec<Sample>,
}

/// The step lengths (l) of [`ToeRule::critical`].
pub const TOE_RULE_STEPS: [f64; 2] = [0.4, 0.8];

/// The numbers behind the verdict on the gaits whose foot-strike L must keep the trailing
/// toe (gaits 2 and 4): where L stops keeping it ([`crate::toe_rule`]), and where the
/// trailing foot of the gait found at gait 4's preset is at its heel-strike G.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToeRule {
    /// The steepest trailing-foot angle (rad, negative: heel up) at which L keeps the toe, at
    /// each step of [`TOE_RULE_STEPS`].
    pub critical: [Option<f64>; 2],
    /// The trailing foot's angle (rad) and rate (rad/s) at the heel-strike G (the first
    /// sample of phase I, sampled every 1e-4 s) of gait 4's preset, from its fixed point.
    pub heel_strike: Option<(f64, f64)>,
}

/// What the study found.
#[derive(Debug)]
pub struct StudyResult {
    /// The five gaits.
    pub runs: Vec<GaitRun>,
    /// The stiffness branches (up, then down).
    pub branches: Vec<Branch>,
    /// Where they start on the line `K_b = 1.8 K_a`.
    pub line_start: Option<LineStart>,
    /// The first change between gaits 1 and 2 on them: `(K_a, from, to)`.
    pub critical: Option<(f64, String, String)>,
    /// The foot traces along the branches.
    pub feet: Vec<FootTrace>,
    /// The atlases computed, by name.
    pub atlases: Vec<(String, Atlas)>,
    /// Each gait's branch over `K_a x K_b`: the preset's gait number and its atlas.
    pub gait_branches: Vec<(usize, Atlas)>,
    /// Their base configuration.
    pub atlas_base: WalkerConfig,
    /// The mass branches (up, then down).
    pub mass: Vec<Branch>,
    /// The foot-strike's toe rule.
    pub toe_rule: ToeRule,
}

/// Simulate `steps` steps from the gait's fixed point (or the preset's start), sampled.
pub fn trajectory(cfg: &WalkerConfig, z: Option<&[f64]>, steps: usize, dt: f64) -> Vec<Sample> {
    let mut c = cfg.clone();
    c.sim.sample_dt = dt;
    let Ok(sim) = Simulator::new(c) else {
        return vec![];
    };
    let z = z.map(|v| v.to_vec()).unwrap_or_else(|| cfg.start.z.clone());
    let Ok(start) = sim.state_from_section(cfg.start.trailing, &z) else {
        return vec![];
    };
    sim.simulate(&start, steps)
        .map(|s| s.samples)
        .unwrap_or_default()
}

fn tolerances(t: f64) -> WalkerMapOptions {
    WalkerMapOptions {
        rtol: Some(t),
        atol: Some(t),
        ..Default::default()
    }
}

impl Study {
    /// Run the study; `progress` gets a line as each part starts.
    pub fn run(&self, progress: &dyn Fn(&str)) -> Result<StudyResult, AtlasError> {
        let mut runs = Vec::new();
        for (k, config) in self.gaits.iter().enumerate() {
            let n = k + 1;
            progress(&format!("gait {n}: fixed point and trajectory"));
            let summary = summarize(config);
            let z = summary.as_ref().ok().map(|s| s.z.clone());
            let samples = trajectory(config, z.as_deref(), 3, 0.01);
            runs.push(GaitRun {
                n,
                config: config.clone(),
                summary,
                samples,
                basin: None,
            });
        }
        let bn = self.basin_n;
        for r in runs.iter_mut() {
            let Ok(s) = &r.summary else { continue };
            if !s.stable {
                continue;
            }
            progress(&format!("gait {}: basin {bn} x {bn}", r.n));
            let Ok(map) = tolerances(1e-9).build(&r.config) else {
                continue;
            };
            let d = s.z.len();
            let axes = if d >= 4 && d % 2 == 0 {
                [0, d / 2]
            } else {
                [0, 1]
            };
            let spec = BasinSpec {
                axes,
                // The gaits' basins are narrow in theta1 (MODEL.md 8b: 0.01 rad off, the next
                // heel-strike comes before the knee locks).
                lo: [s.z[axes[0]] - 0.006, s.z[axes[1]] - 0.06],
                hi: [s.z[axes[0]] + 0.006, s.z[axes[1]] + 0.06],
                n: [bn, bn],
                max_steps: self.basin_steps,
                tol: 1e-3,
            };
            r.basin = compute_basin(&map, &s.z, &spec, None, &|_| {}).ok();
        }
        progress("stiffness study: continuation in K_a (K_b = 1.8 K_a)");
        let (branches, line_start) = stiffness_study(&runs);
        let critical = branches
            .iter()
            .flat_map(|b| b.gait_changes.iter())
            .find(|(_, a, b)| a == "1" && b == "2" || a == "2" && b == "1")
            .map(|(p, a, b)| (*p, a.clone(), b.clone()));
        let feet = self.foot_traces(&runs, &branches, line_start.as_ref());
        let atlas_base = atlas_base(&runs);
        let mut atlases = Vec::new();
        if self.atlas_n > 0 {
            for plan in &self.atlases {
                let (ka, kb) = (plan.k_a, plan.k_b);
                progress(&format!(
                    "{}: {n} x {n} over K_a in [{}, {}], K_b in [{}, {}]",
                    plan.name,
                    ka.0,
                    ka.1,
                    kb.0,
                    kb.1,
                    n = self.atlas_n
                ));
                let spec = stiffness_grid(ka, kb, self.atlas_n, 8);
                let a = compute_atlas(&atlas_base, &spec, None, &|_| {})?;
                atlases.push((plan.name.to_string(), a));
            }
        }
        let mut gait_branches = Vec::new();
        if self.branch_n > 0 {
            for run in &runs {
                let Ok(s) = &run.summary else { continue };
                if s.gait != Some(run.n as u8) {
                    continue;
                }
                let n = self.branch_n;
                progress(&format!(
                    "gait {}'s branch over K_a x K_b, {n} x {n} in [10, 110]",
                    run.n
                ));
                let spec = stiffness_grid((10.0, 110.0), (10.0, 110.0), n, 0);
                let a = crate::branch_atlas::branch_atlas(&run.config, &s.z, &spec, &|_| {})?;
                gait_branches.push((run.n, a));
            }
        }
        progress("mass sensitivity: continuation of the prototype gait in M");
        let mass = self.mass_study();
        let toe_rule = toe_rule(&runs);
        Ok(StudyResult {
            toe_rule,
            runs,
            branches,
            line_start,
            critical,
            feet,
            atlases,
            gait_branches,
            atlas_base,
            mass,
        })
    }

    /// One step along the stiffness branch at each of [`Study::foot_k_a`] (the branch point
    /// nearest, within 3 N m/rad), from the preset the branch starts from (else gait 1's, else the first).
    fn foot_traces(
        &self,
        runs: &[GaitRun],
        branches: &[Branch],
        start: Option<&LineStart>,
    ) -> Vec<FootTrace> {
        let from = start.map_or(1, |s| s.preset);
        let Some(run) = runs.iter().find(|r| r.n == from).or(runs.first()) else {
            return vec![];
        };
        let mut out = Vec::new();
        for (slot, &ka) in self.foot_k_a.iter().enumerate() {
            let Some(p) = branches
                .iter()
                .flat_map(|b| b.points.iter())
                .filter(|p| (p.p - ka).abs() < 3.0)
                .min_by(|a, b| (a.p - ka).abs().total_cmp(&(b.p - ka).abs()))
            else {
                continue;
            };
            let mut cfg = run.config.clone();
            cfg.walker.ankle.k_a = p.p;
            cfg.walker.ankle.k_b = 1.8 * p.p;
            let samples = trajectory(&cfg, Some(&p.z), 1, 0.002);
            out.push(FootTrace {
                slot,
                k_a: p.p,
                config: cfg,
                samples,
            });
        }
        out
    }

    fn mass_study(&self) -> Vec<Branch> {
        let Some(base) = &self.prototype else {
            return vec![];
        };
        let mut out = Vec::new();
        for to in [20.0, 4.0] {
            let spec = ContinuationSpec {
                param: "total_mass".into(),
                ties: vec![],
                to,
                step: 0.5,
                min_step: 0.01,
                max_step: 2.0,
                max_points: 100,
                newton: NewtonOptions {
                    tol: 1e-9,
                    ..Default::default()
                },
                map: tolerances(1e-10),
            };
            if let Ok(b) = continue_branch(base, &base.start.z, &spec, &|_| {}) {
                out.push(b);
            }
        }
        out
    }
}

fn toe_rule(runs: &[GaitRun]) -> ToeRule {
    let Some(run) = runs.iter().find(|r| r.n == 4) else {
        return ToeRule {
            critical: [None; 2],
            heel_strike: None,
        };
    };
    let walker = biped_model::Walker::new(run.config.walker.clone()).ok();
    let critical = TOE_RULE_STEPS.map(|a2| {
        walker
            .as_ref()
            .and_then(|w| crate::toe_rule::critical_angle(w, a2))
    });
    let heel_strike = (|| {
        let w = walker.as_ref()?;
        let f1 = w.coords().theta1f?;
        let z = run.summary.as_ref().ok()?.z.clone();
        let samples = trajectory(&run.config, Some(&z), 1, 1e-4);
        let is_i = |s: &Sample| s.label.paper() == Some(contact_phases::PaperLabel::I);
        let first = samples.iter().find(|s| is_i(s))?;
        Some((first.q[f1], first.qd[f1]))
    })();
    ToeRule {
        critical,
        heel_strike,
    }
}

fn stiffness_study(runs: &[GaitRun]) -> (Vec<Branch>, Option<LineStart>) {
    let Some((base, z, start)) = line_start(runs) else {
        return (vec![], None);
    };
    let Ok(tie) = Tie::parse("ankle.k_b = 1.8 * ankle.k_a") else {
        return (vec![], None);
    };
    let s_z = z;
    let mut branches = Vec::new();
    for to in [70.0, 10.0] {
        let spec = stiffness_spec("ankle.k_a", vec![tie.clone()], to);
        if let Ok(b) = continue_branch(&base, &s_z, &spec, &|_| {}) {
            branches.push(b);
        }
    }
    (branches, Some(start))
}

/// A grid of `n x n` over `K_a` in `ka`, `K_b` in `kb`: Newton to 1e-9 in 12 iterations at
/// most, the integrator at 1e-10, `settle` steps for the last seed.
fn stiffness_grid(ka: (f64, f64), kb: (f64, f64), n: usize, settle: usize) -> AtlasSpec {
    AtlasSpec {
        axes: vec![
            Axis {
                path: "ankle.k_a".into(),
                values: linspace(ka.0, ka.1, n),
            },
            Axis {
                path: "ankle.k_b".into(),
                values: linspace(kb.0, kb.1, n),
            },
        ],
        ties: vec![],
        newton: NewtonOptions {
            tol: 1e-9,
            max_iterations: 12,
            ..Default::default()
        },
        map: tolerances(1e-10),
        settle_steps: settle,
    }
}

/// A continuation in a stiffness toward `to`: steps of 1 N m/rad (0.01 to 4), 200 points at
/// most, Newton to 1e-9, the integrator at 1e-10.
fn stiffness_spec(param: &str, ties: Vec<Tie>, to: f64) -> ContinuationSpec {
    ContinuationSpec {
        param: param.into(),
        ties,
        to,
        step: 1.0,
        min_step: 0.01,
        max_step: 4.0,
        max_points: 200,
        newton: NewtonOptions {
            tol: 1e-9,
            ..Default::default()
        },
        map: tolerances(1e-10),
    }
}

/// Where the stiffness study's branch starts on the line `K_b = 1.8 K_a`.
#[derive(Debug, Clone, PartialEq)]
pub struct LineStart {
    /// The preset it comes from, 1..5.
    pub preset: usize,
    /// Its gait there.
    pub gait: String,
    /// `K_a` on the line, N m/rad.
    pub k_a: f64,
    /// The preset's own `K_b` when it was moved onto the line in `K_b` (`None`: it is on the
    /// line already).
    pub moved_from_k_b: Option<f64>,
}

/// The start on the tie line `K_b = 1.8 K_a`: a gait-1 or gait-2 preset with a fixed point on
/// it; else the first preset that walks its own gait, continued in `K_b` at its `K_a` onto
/// the line (if that continuation reaches it).
fn line_start(runs: &[GaitRun]) -> Option<(WalkerConfig, Vec<f64>, LineStart)> {
    let on_line = |r: &&GaitRun| {
        let a = &r.config.walker.ankle;
        r.summary.is_ok() && (a.k_b - 1.8 * a.k_a).abs() < 1e-9 * a.k_b.max(1.0)
    };
    if let Some(start) = runs.iter().filter(on_line).min_by_key(|r| r.n) {
        let s = start.summary.as_ref().ok()?;
        let mut base = start.config.clone();
        base.start.z = s.z.clone();
        let ls = LineStart {
            preset: start.n,
            gait: s.gait_name.clone(),
            k_a: base.walker.ankle.k_a,
            moved_from_k_b: None,
        };
        return Some((base, s.z.clone(), ls));
    }
    let run = runs
        .iter()
        .find(|r| matches!(&r.summary, Ok(s) if s.gait == Some(r.n as u8)))?;
    let s = run.summary.as_ref().ok()?;
    let (k_a, k_b) = (run.config.walker.ankle.k_a, run.config.walker.ankle.k_b);
    let target = 1.8 * k_a;
    let spec = stiffness_spec("ankle.k_b", vec![], target);
    let b = continue_branch(&run.config, &s.z, &spec, &|_| {}).ok()?;
    let last = b.points.last()?;
    if (last.p - target).abs() > 1e-9 * target.max(1.0) {
        return None;
    }
    let mut base = run.config.clone();
    base.walker.ankle.k_b = target;
    base.start.z = last.z.clone();
    let ls = LineStart {
        preset: run.n,
        gait: last.gait.clone(),
        k_a,
        moved_from_k_b: Some(k_b),
    };
    Some((base, last.z.clone(), ls))
}

/// The configuration the atlases start from: the first preset with a fixed point, started
/// at it (else the first preset).
fn atlas_base(runs: &[GaitRun]) -> WalkerConfig {
    runs.iter()
        .find(|r| r.summary.is_ok())
        .map(|r| {
            let mut c = r.config.clone();
            if let Ok(s) = &r.summary {
                c.start.z = s.z.clone();
            }
            c
        })
        .unwrap_or_else(|| runs[0].config.clone())
}
