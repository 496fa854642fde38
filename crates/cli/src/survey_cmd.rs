//! `biped survey`: the paper's five phase sequences, each at its stiffness, over total masses
//! and impact-model variants (issue 13, item 3). Each cell imposes the gait's sequence on its
//! preset's walker with the mass and the variant set, surveys it
//! ([`gait_search::imposed::survey`]: guided flows, the sequence solver, the margin search
//! over the hip torques of the sequence's labels) and reports the best margin found and its
//! binding constraint; where the margin is positive, the free engine's check at the orbit
//! (its sequence, stability, velocity, step length, specific resistance).
//!
//! The heel-pad variant's cells (6b variant 5) are surveyed in the free engine by default
//! ([`gait_search::free_survey`]: perturbed free steps from the preset's start, Newton from
//! those the engine classifies as the gait), with no margin (the free engine releases every
//! contact that would pull). `--impose-pad` imposes them like the others: the pad phase is a
//! segment of the sequence ([`contact_phases::sequence::SequenceSpec::with_heel_pad`]), but
//! stiff, so a cell takes minutes instead of seconds.
//!
//! A cell with no orbit, or a negative best margin, says what was searched, never more: a
//! negative margin is a numerical certificate within that search, not a proof.

use clap::{Args, ValueEnum};
use contact_phases::impact::release_unilateral;
use contact_phases::sequence::SequenceSpec;
use contact_phases::{
    ArrivalAnkle, HeelPad, HeelStrikeKnee, ImpulseRule, Simulator, Unilateral, WalkerConfig,
};
use gait_search::free_survey::{free_survey, FreeSurveyOptions};
use gait_search::imposed::{free_step_start, survey, ImposedWalker, SurveyOptions};
use rayon::prelude::*;
use serde_json::{json, Value};

use crate::gait_cmd::free_engine_check;
use crate::walker_args::{set_threads, user};
use crate::{check, wln, UserError};

/// An impact-model variant of MODEL.md 6b.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Variant {
    /// MODEL.md's defaults: rigid arriving ankle, every contact checked by the impulse.
    Paper,
    /// The impulse checks the new contact only (6b variant 6).
    NewContact,
    /// A spring arriving ankle (6b variant 1).
    SpringAnkle,
    /// Both.
    NewContactSpringAnkle,
    /// Feet with their own inertia: a uniform rod of the foot's mass and length,
    /// `m_f l_f^2 / 12` about its CoM (6b variant 2).
    FootInertia,
    /// The swing knee on its unilateral stop at heel-strike, so the impulse may flex it (6b
    /// variant 3).
    UnilateralKnee,
    /// The knee locks at 0.1 rad of flexion, not straight (6b variant 4: the paper's
    /// "relatively small angle").
    LockAngle,
    /// A compliant heel pad at touchdown (6b variant 5: Hunt-Crossley k = 1e6 N/m^1.5,
    /// c = 150 s/m, Coulomb mu = 1), the arriving ankle rigid as in the rigid impact.
    /// Surveyed in the free engine unless `--impose-pad`.
    HeelPad,
    /// The same pad with a spring arriving ankle, the combination that gave clean F H
    /// touchdowns in MODEL.md 6b's probe. Surveyed in the free engine unless `--impose-pad`.
    HeelPadSpringAnkle,
}

impl Variant {
    fn name(self) -> &'static str {
        match self {
            Variant::Paper => "paper",
            Variant::NewContact => "new-contact",
            Variant::SpringAnkle => "spring-ankle",
            Variant::NewContactSpringAnkle => "new-contact-spring-ankle",
            Variant::FootInertia => "foot-inertia",
            Variant::UnilateralKnee => "unilateral-knee",
            Variant::LockAngle => "lock-angle",
            Variant::HeelPad => "heel-pad",
            Variant::HeelPadSpringAnkle => "heel-pad-spring-ankle",
        }
    }
    /// Set the variant on `cfg` (after its total mass is set).
    fn apply(self, cfg: &mut WalkerConfig) {
        let (rule, ankle) = match self {
            Variant::NewContact => (ImpulseRule::NewContact, ArrivalAnkle::Rigid),
            Variant::SpringAnkle => (ImpulseRule::All, ArrivalAnkle::Spring),
            Variant::NewContactSpringAnkle => (ImpulseRule::NewContact, ArrivalAnkle::Spring),
            Variant::HeelPadSpringAnkle => (ImpulseRule::All, ArrivalAnkle::Spring),
            _ => (ImpulseRule::All, ArrivalAnkle::Rigid),
        };
        cfg.sim.impulse_rule = rule;
        cfg.sim.arrival_ankle = ankle;
        let w = &mut cfg.walker;
        match self {
            Variant::FootInertia => {
                let m = w.total_mass * w.foot.mass;
                w.foot.inertia = m * w.foot.length * w.foot.length / 12.0;
            }
            Variant::UnilateralKnee => cfg.sim.heel_strike_knee = HeelStrikeKnee::Unilateral,
            Variant::LockAngle => w.knee.lock_angle = -0.1,
            Variant::HeelPad | Variant::HeelPadSpringAnkle => {
                cfg.sim.heel_pad = Some(HeelPad::new(1e6, 150.0, 1.0))
            }
            _ => {}
        }
    }
}

#[derive(Args, Debug)]
pub struct SurveyArgs {
    /// The paper's gaits to survey, 1..5.
    #[arg(long, value_delimiter = ',', default_value = "1,2,3,4,5", value_parser = clap::value_parser!(u8).range(1..=5))]
    gaits: Vec<u8>,
    /// Total masses, kg (each > 0).
    #[arg(long, value_delimiter = ',', default_value = "4,7,10", value_parser = check::positive)]
    mass: Vec<f64>,
    /// Impact-model variants (MODEL.md 6b).
    #[arg(long, value_delimiter = ',', default_value = "paper,new-contact")]
    variants: Vec<Variant>,
    /// Guided flows per cell.
    #[arg(long, default_value = "24", value_parser = check::count)]
    flows: usize,
    /// Flows (smallest periodicity gap first) handed to the solver per cell (0: flows only).
    #[arg(long, default_value = "4", value_parser = check::count0)]
    candidates: usize,
    /// Orbit solves the margin search may spend per cell.
    #[arg(long, default_value = "30", value_parser = check::count)]
    budget: usize,
    /// Seed of the perturbations.
    #[arg(long, default_value = "1")]
    seed: u64,
    /// The guided flow's longest segment, s: a flow whose segment's transition has not come
    /// within it stops there. The slow orbits with a heel-strike on a flat trailing foot take
    /// 4-5 s a step (docs/gait1-near-orbit.md), beyond the default.
    #[arg(long, default_value = "2", value_parser = check::positive)]
    tmax: f64,
    /// Integrator tolerance (rtol = atol), 1e-14 ..= 1e-2.
    #[arg(long, default_value = "1e-11", value_parser = check::integrator_tol)]
    rtol: f64,
    /// Survey every cell in the free engine (`gait_search::free_survey`: perturbed free steps
    /// and Newton from those walking the gait, no margin), as the heel-pad cells are by
    /// default: the control that says what the free engine walks in the other variants.
    #[arg(long)]
    free_engine: bool,
    /// Impose the heel-pad cells too: the sequence solver with the pad phase in the sequence
    /// (`SequenceSpec::with_heel_pad`), margins and the margin search as for every other
    /// variant. Slow: the pad's regularized friction makes its phase stiff (about 40 times
    /// the right-hand sides of a rigid step), so a cell takes minutes.
    #[arg(long, conflicts_with = "free_engine")]
    impose_pad: bool,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long, value_parser = check::threads)]
    threads: Option<usize>,
    /// Print one JSON array.
    #[arg(long)]
    json: bool,
    /// Survey nothing: print the table of a survey saved with `--json` (the file, or `-` for
    /// standard input). The other options are ignored.
    #[arg(long, value_name = "FILE", conflicts_with = "json")]
    table_from: Option<std::path::PathBuf>,
}

/// The paper's gait `g`: its sequence, the preset it is imposed on, and the lead-in sequence
/// whose foot-strike state starts a sequence that begins with the trailing foot on the ground.
fn gait_def(g: u8) -> (&'static str, &'static str, Option<&'static str>) {
    match g {
        1 => ("A B C D F H K", "gait1", Some("B C D F H K")),
        2 => ("A B C D F H I L", "gait2", Some("B C D F H I L")),
        3 => ("B C D F H I J M", "gait3", None),
        4 => ("A B C D E G I L", "gait4", Some("B C D E G I L")),
        _ => ("B C D E G I J M", "gait5", None),
    }
}

/// One cell of the survey, as JSON.
fn cell(g: u8, variant: Variant, mass: f64, args: &SurveyArgs) -> Result<Value, UserError> {
    let (seq, preset, lead) = gait_def(g);
    let mut cfg = WalkerConfig::preset(preset).map_err(user)?;
    let m0 = cfg.walker.total_mass;
    gait_search::params::set(&mut cfg, "walker.total_mass", mass).map_err(user)?;
    variant.apply(&mut cfg);
    cfg.sim.rtol = args.rtol;
    cfg.sim.atol = args.rtol;
    let sim = Simulator::new(cfg.clone()).map_err(user)?;
    let spec = SequenceSpec::parse(seq, sim.walker()).map_err(user)?;
    let lead_spec = match lead {
        Some(t) => Some(SequenceSpec::parse(t, sim.walker()).map_err(user)?),
        None => None,
    };
    let mut labels: Vec<_> = spec
        .segments
        .iter()
        .filter_map(|s| s.label.paper())
        .collect();
    labels.sort();
    labels.dedup();
    // The preset's torques, scaled with the mass (torques scale with M g l).
    let p0: Vec<f64> = labels
        .iter()
        .map(|l| cfg.hip_torque.torque(Some(l.letter())) * mass / m0)
        .collect();
    let pad = matches!(variant, Variant::HeelPad | Variant::HeelPadSpringAnkle);
    if args.free_engine || pad && !args.impose_pad {
        let letters: Vec<char> = labels
            .iter()
            .map(|l| l.letter().to_ascii_lowercase())
            .collect();
        return free_cell(g, &spec.text(), variant, &cfg, &letters, &p0, args);
    }
    // The start: where the free engine's step from the preset's start first has the
    // contacts of the first segment (of the lead-in, if any); else the preset's start.
    let first = lead_spec.as_ref().unwrap_or(&spec);
    let mut start = sim.start_state().map_err(user)?;
    let mut from = 0;
    if let Some((s, j)) = free_step_start(&sim, &start, first) {
        start = s;
        from = j;
    } else {
        for r in &first.start_released {
            release_unilateral(sim.walker(), &mut start, Unilateral::from(*r));
        }
    }
    let mut model = ImposedWalker::new(sim, spec.clone(), labels.clone());
    let mut opts = SurveyOptions::default_for(labels.len(), mass);
    opts.flows = args.flows;
    opts.candidates = args.candidates;
    opts.seed = args.seed;
    opts.best.budget = args.budget;
    opts.t_max = args.tmax;
    let s = survey(&mut model, &start, from, lead_spec.as_ref(), &p0, &opts);
    let mut v = json!({
        "gait": g, "sequence": spec.text(), "variant": variant.name(), "mass": mass,
        "k_a": cfg.walker.ankle.k_a, "k_b": cfg.walker.ankle.k_b,
        "flows": s.flows, "followed": s.followed, "best_gap": s.best_gap,
        "solves": s.solves, "orbit": s.orbit.is_some(), "last_stop": s.last_stop,
        "flow_stops": s.stops.iter().map(|(w, n)| json!({"reason": w, "flows": n})).collect::<Vec<_>>(),
    });
    let Some((orbit, m)) = &s.orbit else {
        return Ok(v);
    };
    v["start_margin"] = json!(m.margin);
    v["start_binding"] = json!(m.binding.to_string());
    let (orbit, margins) = match &s.best {
        Some(b) => (&b.orbit, &b.margins),
        None => (orbit, m),
    };
    v["margin"] = json!(margins.margin);
    v["binding"] = json!(margins.binding.to_string());
    v["torques"] = Value::Object(
        labels
            .iter()
            .zip(&orbit.p)
            .map(|(l, x)| (l.letter().to_string(), json!(x)))
            .collect(),
    );
    let step_length = model.step_length(orbit).map_err(user)?;
    v["step_length"] = json!(step_length);
    v["step_time"] = json!(orbit.period());
    v["velocity"] = json!(step_length / orbit.period());
    if margins.margin > 0.0 {
        let mut gait_cfg = cfg.clone();
        for (l, x) in labels.iter().zip(&orbit.p) {
            let path = format!("hip_torque.{}", l.letter().to_ascii_lowercase());
            gait_search::params::set(&mut gait_cfg, &path, *x).map_err(user)?;
        }
        let section = model.section_state(orbit).map_err(user)?;
        let fc = free_engine_check(&gait_cfg, &section, args.rtol)?;
        if let Some((seq, diff, sr)) = fc.step {
            v["free_sequence"] = json!(seq);
            v["free_return"] = json!(diff);
            v["free_failure"] = json!(fc.failure);
            v["specific_resistance"] = json!(sr);
        }
        if let Some((ms, stable)) = fc.multipliers {
            let rho = ms.iter().map(|(a, b)| a.hypot(*b)).fold(0.0, f64::max);
            v["largest_multiplier"] = json!(rho);
            v["stable"] = json!(stable);
        }
    }
    Ok(v)
}

impl SurveyArgs {
    /// The survey of `biped reproduce`'s report: every gait, M = 4, 7, 10 kg, every
    /// impact-model variant, 16 flows, 3 candidates, 20 margin solves.
    pub(crate) fn for_report() -> Self {
        SurveyArgs {
            gaits: vec![1, 2, 3, 4, 5],
            mass: vec![4.0, 7.0, 10.0],
            variants: vec![
                Variant::Paper,
                Variant::NewContact,
                Variant::SpringAnkle,
                Variant::NewContactSpringAnkle,
                Variant::FootInertia,
                Variant::UnilateralKnee,
                Variant::LockAngle,
                Variant::HeelPad,
                Variant::HeelPadSpringAnkle,
            ],
            flows: 16,
            candidates: 3,
            budget: 20,
            seed: 1,
            tmax: 2.0,
            rtol: 1e-11,
            free_engine: false,
            impose_pad: false,
            threads: None,
            json: false,
            table_from: None,
        }
    }

    /// The command line that runs this survey.
    pub(crate) fn command_line(&self) -> String {
        let list = |v: Vec<String>| v.join(",");
        format!(
            "biped survey --gaits {} --mass {} --variants {} --flows {} --candidates {} --budget {} --seed {} --tmax {} --rtol {:e}",
            list(self.gaits.iter().map(|g| g.to_string()).collect()),
            list(self.mass.iter().map(|m| m.to_string()).collect()),
            list(self.variants.iter().map(|v| v.name().to_string()).collect()),
            self.flows,
            self.candidates,
            self.budget,
            self.seed,
            self.tmax,
            self.rtol
        ) + if self.free_engine { " --free-engine" } else { "" }
            + if self.impose_pad { " --impose-pad" } else { "" }
    }
}

/// `biped survey`.
pub fn survey_cmd(args: &SurveyArgs) -> Result<String, UserError> {
    if let Some(path) = &args.table_from {
        return Ok(survey_table(&saved_rows(path)?));
    }
    set_threads(args.threads)?;
    let rows = survey_rows(args)?;
    if args.json {
        return Ok(format!("{}\n", Value::Array(rows)));
    }
    Ok(survey_table(&rows))
}

/// The survey's rows (one JSON object per gait, variant and mass, in that order).
pub(crate) fn survey_rows(args: &SurveyArgs) -> Result<Vec<Value>, UserError> {
    let mut cells = Vec::new();
    for &g in &args.gaits {
        for &variant in &args.variants {
            for &m in &args.mass {
                cells.push((g, variant, m));
            }
        }
    }
    let progress = crate::progress::Progress::new("survey");
    let done = std::sync::atomic::AtomicUsize::new(0);
    let rows: Vec<Result<Value, UserError>> = cells
        .par_iter()
        .map(|&(g, variant, m)| {
            let r = cell(g, variant, m, args);
            let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            let margin = r
                .as_ref()
                .ok()
                .and_then(|v| v["margin"].as_f64())
                .map_or("no orbit".to_string(), |x| format!("margin {x:.4}"));
            progress.report(
                &format!(
                    "{k}/{} cells (gait {g}, {}, M {m}: {margin})",
                    cells.len(),
                    variant.name()
                ),
                true,
            );
            r
        })
        .collect();
    rows.into_iter().collect()
}

/// A cell surveyed in the free engine ([`gait_search::free_survey`]) with the survey's flows,
/// seed and candidates: the heel pad's by default, every cell under `--free-engine`.
fn free_cell(
    g: u8,
    seq: &str,
    variant: Variant,
    cfg: &WalkerConfig,
    letters: &[char],
    p0: &[f64],
    args: &SurveyArgs,
) -> Result<Value, UserError> {
    let opts = FreeSurveyOptions {
        flows: args.flows,
        seed: args.seed,
        candidates: args.candidates,
        ..FreeSurveyOptions::default()
    };
    let s = free_survey(cfg, g, letters, p0, &opts).map_err(user)?;
    let mut v = json!({
        "gait": g, "sequence": seq, "variant": variant.name(), "mass": cfg.walker.total_mass,
        "k_a": cfg.walker.ankle.k_a, "k_b": cfg.walker.ankle.k_b, "engine": "free",
        "flows": s.flows, "followed": s.followed, "exact": s.exact, "best_gap": null,
        "solves": s.solves, "orbit": s.orbit.is_some(), "last_stop": s.last_stop,
        "flow_stops": s.outcomes.iter().map(|(w, n)| json!({"reason": w, "flows": n})).collect::<Vec<_>>(),
    });
    if let Some(o) = &s.orbit {
        let rho = o
            .multipliers
            .iter()
            .map(|(a, b)| a.hypot(*b))
            .fold(0.0, f64::max);
        v["free_sequence"] = json!(o.sequence);
        v["free_exact"] = json!(o.exact);
        v["torques"] = Value::Object(
            letters
                .iter()
                .zip(&o.torques)
                .map(|(l, x)| (l.to_ascii_uppercase().to_string(), json!(x)))
                .collect(),
        );
        v["largest_multiplier"] = json!(rho);
        v["stable"] = json!(o.stable);
        v["velocity"] = json!(o.velocity);
        v["step_length"] = json!(o.step_length);
        v["specific_resistance"] = json!(o.specific_resistance);
    }
    Ok(v)
}

/// The rows of a survey saved with `--json`: a JSON array of objects, each with the cell's
/// `gait`, `variant` and `mass`.
fn saved_rows(path: &std::path::Path) -> Result<Vec<Value>, UserError> {
    let name = path.display();
    let text = if path.as_os_str() == "-" {
        let mut t = String::new();
        std::io::Read::read_to_string(&mut std::io::stdin(), &mut t)
            .map_err(|e| UserError(format!("--table-from -: {e}")))?;
        t
    } else {
        std::fs::read_to_string(path).map_err(|e| UserError(format!("--table-from {name}: {e}")))?
    };
    let v: Value = serde_json::from_str(&text)
        .map_err(|e| UserError(format!("--table-from {name}: not JSON: {e}")))?;
    let Value::Array(rows) = v else {
        return Err(UserError(format!(
            "--table-from {name}: not a JSON array (the output of `biped survey --json`)"
        )));
    };
    for (i, r) in rows.iter().enumerate() {
        for key in ["gait", "variant", "mass"] {
            if r.get(key).is_none() {
                return Err(UserError(format!(
                    "--table-from {name}: row {i} has no `{key}` (not a survey row)"
                )));
            }
        }
    }
    Ok(rows)
}

/// The survey's rows as a markdown table.
pub(crate) fn survey_table(rows: &[Value]) -> String {
    let mut out = String::new();
    wln!(
        out,
        "| gait | variant | M kg | K_a, K_b | flows followed | best gap | best margin | binding | stable (rho) | v l/s | step l | SR |"
    );
    wln!(out, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in rows {
        let f = |k: &str, p: usize| {
            r[k].as_f64()
                .map_or("-".to_string(), |x| format!("{x:.p$}"))
        };
        let stable = match (r["stable"].as_bool(), r["largest_multiplier"].as_f64()) {
            (Some(s), Some(rho)) => format!("{} ({rho:.3})", if s { "yes" } else { "no" }),
            _ => "-".into(),
        };
        let free = r["engine"].as_str() == Some("free");
        let binding = if free {
            // The free engine: no margin; what the flows walked, or the fixed point's step.
            match (r["orbit"].as_bool(), r["free_sequence"].as_str()) {
                (Some(true), Some(seq)) => format!(
                    "free engine: fixed point, {}{seq}",
                    if r["free_exact"].as_bool() == Some(true) {
                        ""
                    } else {
                        "~"
                    }
                ),
                _ => {
                    let first = &r["flow_stops"][0];
                    format!(
                        "free engine: {}/{} flows the gait ({} exactly); most walk {} ({} flows)",
                        r["followed"],
                        r["flows"],
                        r["exact"],
                        first["reason"].as_str().unwrap_or("?"),
                        first["flows"]
                    )
                }
            }
        } else if r["orbit"].as_bool() == Some(true) {
            r["binding"].as_str().unwrap_or("-").to_string()
        } else if r["followed"].as_u64() == Some(0) {
            // No flow followed the sequence: where the most of them stopped.
            let first = &r["flow_stops"][0];
            format!(
                "no flow: {} ({} flows)",
                first["reason"].as_str().unwrap_or("?"),
                first["flows"]
            )
        } else {
            format!(
                "no orbit ({} solves{})",
                r["solves"],
                r["last_stop"]
                    .as_str()
                    .map_or(String::new(), |s| format!(", last {s}"))
            )
        };
        wln!(
            out,
            "| {} | {} | {} | {}, {} | {}/{} | {} | {} | {} | {} | {} | {} | {} |",
            r["gait"],
            r["variant"].as_str().unwrap_or(""),
            r["mass"],
            r["k_a"],
            r["k_b"],
            r["followed"],
            r["flows"],
            f("best_gap", 3),
            f("margin", 4),
            binding,
            stable,
            f("velocity", 3),
            f("step_length", 3),
            f("specific_resistance", 4),
        );
    }
    out
}
