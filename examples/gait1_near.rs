//! A search for an admissible periodic orbit with a heel-strike on a flat trailing foot
//! (`D F H`): `B C D F H K` (gait 1 without its `A`) or gait 1 itself, `A B C D F H K`.
//! docs/gait1-near-orbit.md reports what it found.
//!
//! Two stages, each writing a configuration (`NAME.toml`, runnable by `biped simulate`, its
//! start the orbit's section state) and the orbit itself (`NAME.orbit`, plain text: the free
//! parameters' names and values, the durations, each segment's start) so that a later stage
//! continues from a converged orbit:
//!
//! ```text
//! # guided flows (as `biped survey` makes them) on the gait2 preset at M = 4 kg
//! cargo run --release --example gait1_near -- survey --preset gait2 --mass 4 \
//!     --sequence "B C D F H K" --flows 24 --out /tmp/g1/s0
//! # the margin maximised over torques and configuration paths, from a converged orbit
//! cargo run --release --example gait1_near -- search --from /tmp/g1/s0 \
//!     --sequence "B C D F H K" --free hip_torque.b=-4:4,ankle.k_a=30:70 --budget 40 --out /tmp/g1/s1
//! ```
//!
//! `survey` options: `--preset P` or `--config F`, `--mass M` (kg; the preset's torques are
//! scaled by M / its mass), `--rule all|new-contact`, `--lead-in "SEQ"` (start each flow from
//! the lead-in's foot-strike state, as the survey does for sequences beginning with `A`),
//! `--flows N`, `--seed S`, `--candidates N`, `--tmax T` (the guided flow's longest segment, s;
//! default 2). `search` options: `--from NAME` (a
//! configuration and orbit written by an earlier stage), `--free PATH=LO:HI,...` (hip torques
//! `hip_torque.x` of continuous labels, any numeric configuration path), `--budget N`,
//! `--step S` (the compass search's first step, a fraction of each width), `--rule`,
//! `--target NAME=VALUE` (`step_length`, `velocity` or `step_time`: instead of the margin
//! search, the orbit with that target, the free parameters let go). A `--from` orbit solved
//! without a heel pad continues in a configuration with one (`sim.heel_pad` in `NAME.toml`):
//! the guided flow from its first segment gives the pad phase (`--tmax`, default 5 s). Both:
//! `--sequence "SEQ"`, `--out NAME`, `--rtol R` (default 1e-11).
//!
//! The last lines printed are the orbit's margin, its binding constraint, the ten smallest
//! margin entries, step length, time and velocity, and (for a positive margin) the free
//! engine's step from the section state and its fixed point's multipliers. With
//! `GAIT1_NEAR_ALL_ENTRIES=1` in the environment, every margin entry is printed.

use std::collections::HashMap;
use std::error::Error;
use std::fmt::Write as _;

use biped::phases::record::sequence_text;
use biped::phases::section::section_names;
use biped::phases::sequence::SequenceSpec;
use biped::phases::{
    section_from_state, ContactKind, ImpulseRule, PaperLabel, Simulator, WalkerConfig,
};
use biped::search::imposed::{
    best_margin, free_step_start, solve_imposed, survey, BestMarginOptions, ImposedWalker,
    MarginOptions, Margins, SurveyOptions, Target,
};
use biped::search::shooting::{Orbit, ShootingOptions};
use biped::search::{find_fixed_point, params, NewtonOptions, WalkerMap, WalkerMapOptions};

type Res<T> = Result<T, Box<dyn Error>>;

/// `hip_torque.x` of a continuous label -> the label.
fn torque_label(path: &str) -> Option<PaperLabel> {
    let x = path.strip_prefix("hip_torque.")?;
    let mut c = x.chars();
    let (Some(l), None) = (c.next(), c.next()) else {
        return None;
    };
    PaperLabel::from_letter(l.to_ascii_uppercase()).filter(|p| !p.is_impact())
}

/// The options given as `--key value`.
fn options(args: &[String]) -> Res<HashMap<String, String>> {
    let mut out = HashMap::new();
    let mut it = args.iter();
    while let Some(k) = it.next() {
        let key = k
            .strip_prefix("--")
            .ok_or(format!("expected --key, got {k}"))?;
        let v = it.next().ok_or(format!("--{key} needs a value"))?;
        out.insert(key.to_string(), v.clone());
    }
    Ok(out)
}

/// Free parameters `PATH=LO:HI,...`: (path, lo, hi), hip torques first.
fn free_list(text: &str) -> Res<Vec<(String, f64, f64)>> {
    let mut out = Vec::new();
    for item in text.split(',').filter(|s| !s.is_empty()) {
        let (path, range) = item.split_once('=').ok_or(format!("{item}: PATH=LO:HI"))?;
        let (lo, hi) = range.split_once(':').ok_or(format!("{item}: PATH=LO:HI"))?;
        out.push((path.to_string(), lo.parse()?, hi.parse()?));
    }
    out.sort_by_key(|(p, ..)| torque_label(p).is_none());
    Ok(out)
}

/// Write `orbit` with the names of its free parameters.
fn write_orbit(path: &str, names: &[String], orbit: &Orbit) -> Res<()> {
    let mut s = String::new();
    let line = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:e}"))
            .collect::<Vec<_>>()
            .join(" ")
    };
    writeln!(s, "names {}", names.join(" "))?;
    writeln!(s, "p {}", line(&orbit.p))?;
    writeln!(s, "t {}", line(&orbit.t))?;
    for x in &orbit.x {
        writeln!(s, "x {}", line(x))?;
    }
    std::fs::write(path, s)?;
    Ok(())
}

/// Read an orbit written by [`write_orbit`]: its names and the orbit.
fn read_orbit(path: &str) -> Res<(Vec<String>, Orbit)> {
    let text = std::fs::read_to_string(path)?;
    let mut names = Vec::new();
    let mut orbit = Orbit {
        x: vec![],
        t: vec![],
        p: vec![],
    };
    let nums = |r: &str| -> Res<Vec<f64>> {
        r.split_whitespace()
            .map(|v| v.parse::<f64>().map_err(|e| e.into()))
            .collect()
    };
    for l in text.lines() {
        let (k, rest) = l.split_once(' ').unwrap_or((l, ""));
        match k {
            "names" => names = rest.split_whitespace().map(String::from).collect(),
            "p" => orbit.p = nums(rest)?,
            "t" => orbit.t = nums(rest)?,
            "x" => orbit.x.push(nums(rest)?),
            _ => {}
        }
    }
    Ok((names, orbit))
}

/// The model of `cfg` with `seq` imposed and `free` (path, lo, hi) free.
fn model_of(cfg: &WalkerConfig, seq: &str, free: &[(String, f64, f64)]) -> Res<ImposedWalker> {
    let sim = Simulator::new(cfg.clone())?;
    let spec = SequenceSpec::parse(seq, sim.walker())?;
    let labels: Vec<PaperLabel> = free.iter().filter_map(|f| torque_label(&f.0)).collect();
    let paths: Vec<String> = free
        .iter()
        .filter(|f| torque_label(&f.0).is_none())
        .map(|f| f.0.clone())
        .collect();
    Ok(ImposedWalker::new(sim, spec, labels).with_free_paths(paths))
}

/// Print the margins, the step and, for a positive margin, the free engine's check; write
/// `out.toml` and `out.orbit`.
fn report(
    model: &ImposedWalker,
    base: &WalkerConfig,
    names: &[String],
    orbit: &Orbit,
    m: &Margins,
    out: &str,
) -> Res<()> {
    let mut cfg = base.clone();
    let values: Vec<(String, f64)> = names.iter().cloned().zip(orbit.p.iter().copied()).collect();
    params::set_many(&mut cfg, &values)?;
    let section = model.section_state(orbit)?;
    let w = model.simulator().walker().clone();
    let (trailing, z) = section_from_state(&w, &section);
    cfg.start.trailing = trailing;
    cfg.start.z = z.clone();
    cfg.description = format!(
        "{}: imposed-sequence orbit (examples/gait1_near.rs), margin {:.5} at {}",
        model.spec().text(),
        m.margin,
        m.binding
    );
    std::fs::write(format!("{out}.toml"), cfg.to_toml_string()?)?;
    write_orbit(&format!("{out}.orbit"), names, orbit)?;
    println!("sequence   {}", model.spec().text());
    println!(
        "margin     {:.5} at {} (t = {:.4} s)",
        m.margin, m.binding, m.binding.t
    );
    let mut e = m.entries.clone();
    e.sort_by(|a, b| a.value.total_cmp(&b.value));
    // All entries with `GAIT1_NEAR_ALL_ENTRIES=1`, else the ten smallest.
    let all = std::env::var_os("GAIT1_NEAR_ALL_ENTRIES").is_some();
    for x in e.iter().take(if all { e.len() } else { 10 }) {
        println!("  entry    {:+.5}  {}  (t = {:.4} s)", x.value, x, x.t);
    }
    if m.scuff_depth > 0.0 {
        println!("scuff      {:.4} m", m.scuff_depth);
    }
    for (p, v) in &values {
        println!("free       {p} = {v:.6}");
    }
    let sl = model.step_length(orbit)?;
    let st = orbit.period();
    println!(
        "step       length {sl:.5} l, time {st:.5} s, velocity {:.5} l/s",
        sl / st
    );
    println!(
        "durations  {}",
        orbit
            .t
            .iter()
            .map(|t| format!("{t:.4}"))
            .collect::<Vec<_>>()
            .join(" ")
    );
    println!("wrote      {out}.toml {out}.orbit");
    if m.margin > 0.0 {
        let sim = Simulator::new(cfg.clone())?;
        match sim.step(&section) {
            Ok((rec, next)) => {
                let diff = next.map_or(f64::INFINITY, |n| {
                    let (_, zn) = section_from_state(&w, &n);
                    zn.iter()
                        .zip(&z)
                        .map(|(a, b)| (a - b).abs())
                        .fold(0.0, f64::max)
                });
                println!(
                    "free step  {} (section state back to {diff:.1e}), SR {:?}",
                    sequence_text(&rec.phases),
                    rec.specific_resistance
                );
            }
            Err(e) => println!("free step  failed: {e}"),
        }
        let memory = trailing == ContactKind::Flat
            && z.len() == section_names(ContactKind::Flat, true).len();
        let rtol = cfg.sim.rtol;
        let map = WalkerMap::with_options(
            cfg.clone(),
            WalkerMapOptions {
                rtol: Some(rtol),
                atol: Some(rtol),
                trailing: Some(trailing),
                memory: Some(memory),
            },
        )?;
        match find_fixed_point(&map, &z, &NewtonOptions::default()) {
            Ok(fp) => {
                let f = fp.floquet()?;
                let ms: Vec<String> = f
                    .multipliers
                    .iter()
                    .map(|c| format!("{:.5}{:+.5}i", c.re, c.im))
                    .collect();
                println!(
                    "fixed pt   free engine: |z* - z| = {:.1e}; multipliers {} ({})",
                    fp.z.iter()
                        .zip(&z)
                        .map(|(a, b)| (a - b).abs())
                        .fold(0.0, f64::max),
                    ms.join(" "),
                    if f.stable { "stable" } else { "unstable" }
                );
            }
            Err(e) => println!("fixed pt   free engine: none ({e:?})"),
        }
    }
    Ok(())
}

fn set_rule(cfg: &mut WalkerConfig, o: &HashMap<String, String>) -> Res<()> {
    match o.get("rule").map(String::as_str) {
        None => {}
        Some("all") => cfg.sim.impulse_rule = ImpulseRule::All,
        Some("new-contact") => cfg.sim.impulse_rule = ImpulseRule::NewContact,
        Some(r) => return Err(format!("--rule {r}: all or new-contact").into()),
    }
    Ok(())
}

/// Guided flows from the configuration's start (or the lead-in's foot-strike), the solver,
/// and the orbit's margin at the flow's torques.
fn stage_survey(o: &HashMap<String, String>) -> Res<()> {
    let seq = o.get("sequence").ok_or("--sequence")?;
    let out = o.get("out").ok_or("--out")?;
    let mut cfg = match (o.get("config"), o.get("preset")) {
        (Some(f), _) => WalkerConfig::from_toml_str(&std::fs::read_to_string(f)?)?,
        (None, p) => WalkerConfig::preset(p.map_or("gait2", String::as_str))?,
    };
    let m0 = cfg.walker.total_mass;
    let mass: f64 = o.get("mass").map_or(Ok(m0), |m| m.parse())?;
    params::set(&mut cfg, "walker.total_mass", mass)?;
    set_rule(&mut cfg, o)?;
    let rtol: f64 = o.get("rtol").map_or(Ok(1e-11), |r| r.parse())?;
    cfg.sim.rtol = rtol;
    cfg.sim.atol = rtol;
    let sim = Simulator::new(cfg.clone())?;
    let spec = SequenceSpec::parse(seq, sim.walker())?;
    let mut names: Vec<String> = Vec::new();
    for s in &spec.segments {
        if let Some(l) = s.label.paper().filter(|l| !l.is_impact()) {
            let n = format!("hip_torque.{}", l.letter().to_ascii_lowercase());
            if !names.contains(&n) {
                names.push(n);
            }
        }
    }
    // The torques of the configuration, scaled with the mass.
    let p0: Vec<f64> = names
        .iter()
        .map(|n| params::get(&cfg, n).unwrap_or(0.0) * mass / m0)
        .collect();
    for (n, v) in names.iter().zip(&p0) {
        params::set(&mut cfg, n, *v)?;
    }
    let free: Vec<(String, f64, f64)> = names.iter().map(|n| (n.clone(), 0.0, 0.0)).collect();
    let mut model = model_of(&cfg, seq, &free)?;
    let lead_spec = match o.get("lead-in") {
        Some(t) => Some(SequenceSpec::parse(t, sim.walker())?),
        None => None,
    };
    let first = lead_spec.as_ref().unwrap_or(&spec);
    // The start: where the free engine's step first has the contacts of one of `first`'s
    // segments (as `biped survey` does), else the configuration's start.
    let start = sim.start_state()?;
    let (start, from) = free_step_start(&sim, &start, first).unwrap_or((start, 0));
    println!("start      segment {from} of {}", first.text());
    let mut opts = SurveyOptions::default_for(names.len(), mass);
    opts.flows = o.get("flows").map_or(Ok(24), |v| v.parse())?;
    opts.seed = o.get("seed").map_or(Ok(1), |v| v.parse())?;
    opts.candidates = o.get("candidates").map_or(Ok(4), |v| v.parse())?;
    opts.best.budget = 1;
    opts.t_max = o.get("tmax").map_or(Ok(2.0), |v| v.parse())?;
    let s = survey(&mut model, &start, from, lead_spec.as_ref(), &p0, &opts);
    println!(
        "flows      {} tried, {} followed, best gap {:?}, {} solves, last stop {:?}",
        s.flows, s.followed, s.best_gap, s.solves, s.last_stop
    );
    for (w, n) in &s.stops {
        println!("  stop     {n} x {w}");
    }
    let Some((orbit, m)) = &s.orbit else {
        println!("no orbit");
        std::process::exit(1);
    };
    report(&model, &cfg, &names, orbit, m, out)
}

/// The compass search of the margin over `--free` from a converged orbit.
fn stage_search(o: &HashMap<String, String>) -> Res<()> {
    let seq = o.get("sequence").ok_or("--sequence")?;
    let out = o.get("out").ok_or("--out")?;
    let from = o.get("from").ok_or("--from")?;
    let mut cfg = WalkerConfig::from_toml_str(&std::fs::read_to_string(format!("{from}.toml"))?)?;
    set_rule(&mut cfg, o)?;
    if let Some(r) = o.get("rtol") {
        cfg.sim.rtol = r.parse()?;
        cfg.sim.atol = cfg.sim.rtol;
    }
    let (old_names, mut orbit) = read_orbit(&format!("{from}.orbit"))?;
    let values: Vec<(String, f64)> = old_names
        .iter()
        .cloned()
        .zip(orbit.p.iter().copied())
        .collect();
    params::set_many(&mut cfg, &values)?;
    let free = free_list(o.get("free").ok_or("--free")?)?;
    let names: Vec<String> = free.iter().map(|f| f.0.clone()).collect();
    orbit.p = names
        .iter()
        .map(|n| params::get(&cfg, n))
        .collect::<Result<_, _>>()?;
    let mut model = model_of(&cfg, seq, &free)?;
    // An orbit solved without a heel pad, continued in a configuration with one: the guided
    // flow from its first segment's start gives the pad phase (and the rest of the cycle
    // from the hand-over on).
    if model.spec().has_pad() && orbit.x.len() < model.spec().segments.len() {
        let start = model.segment_start(&orbit, 0)?;
        let tmax = o.get("tmax").map_or(Ok(5.0), |v| v.parse())?;
        let (guided, gap) = model.guided(&start, 0, &orbit.p, 0.01, tmax)?;
        println!("pad guess  guided flow from the orbit's first segment, gap {gap:.3e}");
        orbit = guided;
    }
    model.derive_plan(&orbit)?;
    let mass = cfg.walker.total_mass;
    let opts = BestMarginOptions {
        bounds: free.iter().map(|f| (f.1, f.2)).collect(),
        budget: o.get("budget").map_or(Ok(40), |v| v.parse())?,
        step: o.get("step").map_or(Ok(0.25), |v| v.parse())?,
        ..BestMarginOptions::default_for(free.len(), mass)
    };
    // The start re-solved with everything held (a changed rule or tolerance moves it).
    // If it does not solve held, the free parameters are let go (minimum-norm Gauss-Newton).
    model.pin(Some(orbit.p.clone()));
    let mut sol = solve_imposed(&mut model, &orbit, &ShootingOptions::default())?;
    model.pin(None);
    if !sol.converged() {
        println!(
            "held start: {:?}; solving with the free parameters let go",
            sol.stop
        );
        sol = solve_imposed(&mut model, &orbit, &ShootingOptions::default())?;
    }
    if !sol.converged() {
        println!("the start does not solve: {:?}", sol.stop);
        std::process::exit(1);
    }
    let m0 = model.margins(&sol.orbit, &MarginOptions::default())?;
    println!("start      margin {:.5} at {}", m0.margin, m0.binding);
    // With `--target NAME=VALUE`: the orbit with that target and the free parameters let go
    // (minimum-norm Gauss-Newton), no margin search.
    if let Some(t) = o.get("target") {
        let (name, value) = t.split_once('=').ok_or("--target NAME=VALUE")?;
        let target: Target = name
            .parse()
            .map_err(|_| format!("--target {name}: step_length, velocity or step_time"))?;
        model.set_targets(vec![(target, value.parse()?)]);
        let ts = solve_imposed(&mut model, &sol.orbit, &ShootingOptions::default())?;
        if !ts.converged() {
            println!("the target does not solve: {:?}", ts.stop);
            std::process::exit(1);
        }
        let m = model.margins(&ts.orbit, &MarginOptions::default())?;
        return report(&model, &cfg, &names, &ts.orbit, &m, out);
    }
    let best = best_margin(&mut model, &sol.orbit, &opts)?;
    println!(
        "search     {} solves ({} gave no orbit)",
        best.solves, best.failed
    );
    report(&model, &cfg, &names, &best.orbit, &best.margins, out)
}

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(stage) = args.first() else {
        return Err("usage: gait1_near survey|search --key value ...".into());
    };
    let o = options(&args[1..])?;
    match stage.as_str() {
        "survey" => stage_survey(&o),
        "search" => stage_search(&o),
        s => Err(format!("unknown stage {s}").into()),
    }
}
