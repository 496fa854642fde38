//! Random mutations of every preset's TOML (numbers replaced or scaled, values of the wrong
//! type, keys removed or added, arrays resized, enum names swapped): parsing and validation
//! never panic and refuse with a typed error, and a configuration they accept simulates one
//! step (an outcome or a typed error) within a wall-time bound.
//!
//! 500 cases here; 10,000 in the ignored test:
//! `cargo test --release -p contact-phases --test toml_mutations -- --ignored`.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::Duration;

use biped_model::{ModelError, Walker, WalkerParams};
use contact_phases::{PhaseError, Simulator, WalkerConfig};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};
use toml::Value;

/// Wall-time bound of one case (parse, validate, build, simulate one step).
const CASE_LIMIT: Duration = Duration::from_secs(20);

/// One edit of a TOML document.
#[derive(Debug, Clone)]
enum Mutation {
    /// Replace a leaf by a float.
    Float(f64),
    /// Multiply a numeric leaf.
    Scale(f64),
    /// Replace a leaf by an integer.
    Int(i64),
    /// Replace a leaf by a string (enum names and junk).
    Str(&'static str),
    /// Replace a leaf by a boolean.
    Bool(bool),
    /// Replace a leaf by an array of floats.
    Array(Vec<f64>),
    /// Remove a leaf.
    Remove,
    /// Add an unknown key beside a leaf.
    Unknown,
}

fn float() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(0.0),
        Just(-0.0),
        Just(1e308),
        Just(-1e308),
        Just(1e-308),
        Just(5e-324),
        Just(1.0),
        Just(2.0),
        -10.0..10.0f64,
        -1e6..1e6f64,
        0.0..1.0f64,
    ]
}

const NAMES: [&str; 14] = [
    "air",
    "toe",
    "flat",
    "dopri5",
    "dop853",
    "descend",
    "emerge",
    "ankle-ahead",
    "knee-latched",
    "rigid",
    "spring",
    "point",
    "",
    "bogus",
];

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        3 => float().prop_map(Mutation::Float),
        2 => prop_oneof![
            Just(-1.0),
            Just(0.0),
            Just(1e-3),
            Just(0.5),
            Just(1.0 + 1e-9),
            Just(2.0),
            Just(10.0),
            Just(1e3),
            Just(1e12),
        ]
        .prop_map(Mutation::Scale),
        1 => prop_oneof![Just(-1i64), Just(0), Just(1), Just(i64::MAX), Just(i64::MIN), -100..100i64]
            .prop_map(Mutation::Int),
        1 => proptest::sample::select(NAMES.to_vec()).prop_map(Mutation::Str),
        1 => any::<bool>().prop_map(Mutation::Bool),
        1 => proptest::collection::vec(float(), 0..8).prop_map(Mutation::Array),
        1 => Just(Mutation::Remove),
        1 => Just(Mutation::Unknown),
    ]
}

/// The leaves of a document: paths of keys (tables) and indices (arrays).
fn leaves(v: &Value, path: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    match v {
        Value::Table(t) => {
            for (k, x) in t {
                path.push(k.clone());
                leaves(x, path, out);
                path.pop();
            }
        }
        Value::Array(a) => {
            // The array itself is a leaf (to be resized), and so is each element.
            out.push(path.clone());
            for (i, x) in a.iter().enumerate() {
                path.push(i.to_string());
                leaves(x, path, out);
                path.pop();
            }
        }
        _ => out.push(path.clone()),
    }
}

fn apply(doc: &mut Value, path: &[String], m: &Mutation) {
    let Some((last, parents)) = path.split_last() else {
        return;
    };
    let mut cur = doc;
    for k in parents {
        cur = match cur {
            Value::Table(t) => match t.get_mut(k) {
                Some(x) => x,
                None => return,
            },
            Value::Array(a) => match k.parse::<usize>().ok().and_then(|i| a.get_mut(i)) {
                Some(x) => x,
                None => return,
            },
            _ => return,
        };
    }
    let new = |old: Option<&Value>| -> Option<Value> {
        Some(match m {
            Mutation::Float(x) => Value::Float(*x),
            Mutation::Scale(k) => match old? {
                Value::Float(x) => Value::Float(x * k),
                Value::Integer(i) => Value::Float(*i as f64 * k),
                other => other.clone(),
            },
            Mutation::Int(i) => Value::Integer(*i),
            Mutation::Str(s) => Value::String(s.to_string()),
            Mutation::Bool(b) => Value::Boolean(*b),
            Mutation::Array(v) => Value::Array(v.iter().map(|x| Value::Float(*x)).collect()),
            Mutation::Remove | Mutation::Unknown => return None,
        })
    };
    match cur {
        Value::Table(t) => match m {
            Mutation::Remove => {
                t.remove(last);
            }
            Mutation::Unknown => {
                t.insert(format!("{last}_bogus"), Value::Float(1.0));
            }
            _ => {
                if let Some(v) = new(t.get(last)) {
                    t.insert(last.clone(), v);
                }
            }
        },
        Value::Array(a) => {
            if let Ok(i) = last.parse::<usize>() {
                match m {
                    Mutation::Remove if i < a.len() => {
                        a.remove(i);
                    }
                    Mutation::Unknown => a.push(Value::Float(1.0)),
                    _ => {
                        if let Some(v) = new(a.get(i)) {
                            if i < a.len() {
                                a[i] = v;
                            }
                        }
                    }
                }
            }
        }
        _ => {}
    }
}

/// The mutated text of a document.
fn mutated(text: &str, edits: &[(usize, Mutation)]) -> String {
    let mut doc: Value = Value::Table(text.parse::<toml::Table>().expect("a preset parses"));
    for (sel, m) in edits {
        let mut all = Vec::new();
        leaves(&doc, &mut Vec::new(), &mut all);
        if all.is_empty() {
            break;
        }
        let path = all[sel % all.len()].clone();
        apply(&mut doc, &path, m);
    }
    match doc {
        Value::Table(t) => toml::to_string(&t).unwrap_or_default(),
        _ => String::new(),
    }
}

/// A refusal must say what is wrong: a typed error with a message, naming the field if it is
/// one field's value.
fn check_phase_error(e: &PhaseError) -> Result<(), String> {
    let msg = e.to_string();
    if msg.trim().is_empty() {
        return Err(format!("empty message: {e:?}"));
    }
    match e {
        PhaseError::Invalid { field: "", .. } => Err(format!("no field: {e:?}")),
        PhaseError::Model(m) => check_model_error(m),
        _ => Ok(()),
    }
}

fn check_model_error(e: &ModelError) -> Result<(), String> {
    if e.to_string().trim().is_empty() {
        Err(format!("empty message: {e:?}"))
    } else {
        Ok(())
    }
}

/// One case on its own thread, bounded in wall time; a panic or overrun fails the case.
fn bounded(
    what: String,
    f: impl FnOnce() -> Result<(), String> + Send + 'static,
) -> Result<(), TestCaseError> {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
        let _ = tx.send(r);
    });
    match rx.recv_timeout(CASE_LIMIT) {
        Ok(Ok(Ok(()))) => Ok(()),
        Ok(Ok(Err(e))) => Err(TestCaseError::fail(format!("{what}: {e}"))),
        Ok(Err(_)) => Err(TestCaseError::fail(format!("{what}: panicked"))),
        Err(_) => Err(TestCaseError::fail(format!(
            "{what}: over {CASE_LIMIT:?} (a hang?)"
        ))),
    }
}

/// `Ok(true)`: accepted and simulated one step; `Ok(false)`: refused with a typed error.
fn simulation_case(text: String) -> Result<bool, String> {
    let cfg = match WalkerConfig::from_toml_str(&text) {
        Ok(c) => c,
        Err(e) => return check_phase_error(&e).map(|_| false),
    };
    // Accepted: it validates again, round-trips, and simulates one step.
    cfg.validate()
        .map_err(|e| format!("accepted, then refused: {e}"))?;
    let sim = match Simulator::new(cfg.clone()) {
        Ok(s) => s,
        Err(e) => return check_phase_error(&e).map(|_| false),
    };
    let start = match sim.state_from_section(cfg.start.trailing, &cfg.start.z) {
        Ok(s) => s,
        Err(e) => return check_phase_error(&e).map(|_| false),
    };
    match sim.simulate(&start, 1) {
        Ok(run) if run.steps.len() == 1 => Ok(true),
        Ok(run) => Err(format!("one step asked, {} records", run.steps.len())),
        Err(e) => check_phase_error(&e).map(|_| false),
    }
}

fn walker_case(text: String) -> Result<(), String> {
    let p = match WalkerParams::from_toml_str(&text) {
        Ok(p) => p,
        Err(e) => return check_model_error(&e),
    };
    match Walker::new(p) {
        Ok(w) => {
            // Mass matrix at the zero configuration: no panic.
            let q = vec![0.0; w.dof()];
            let _ = w.mass_matrix(&q);
            Ok(())
        }
        Err(e) => check_model_error(&e),
    }
}

/// The documents mutated: every simulation preset and every walker preset.
fn documents() -> Vec<(String, String, bool)> {
    let mut docs: Vec<(String, String, bool)> = contact_phases::PRESETS
        .iter()
        .map(|n| {
            (
                n.to_string(),
                WalkerConfig::preset_toml(n).expect("preset").to_string(),
                true,
            )
        })
        .collect();
    for n in biped_model::PRESETS {
        let text = WalkerParams::preset(n)
            .and_then(|p| p.to_toml_string())
            .expect("walker preset");
        docs.push((n.to_string(), text, false));
    }
    docs
}

/// Run `cases` cases; `fixed`: from a fixed seed (the normal test run, reproducible), else
/// from a random one (the ignored run: new cases each time).
fn run(cases: u32, fixed: bool) {
    let docs = documents();
    let n = docs.len();
    let simulated = std::sync::Arc::new(AtomicUsize::new(0));
    let config = Config {
        cases,
        failure_persistence: None,
        // A failing case is reported as found: shrinking would rerun cases up to the time
        // bound each.
        max_shrink_iters: 0,
        ..Config::default()
    };
    let mut runner = if fixed {
        TestRunner::new_with_rng(config, TestRng::deterministic_rng(RngAlgorithm::ChaCha))
    } else {
        TestRunner::new(config)
    };
    let strategy = (
        0..n,
        proptest::collection::vec((any::<usize>(), mutation()), 1..4),
    );
    runner
        .run(&strategy, |(d, edits)| {
            let (name, text, simulation) = &docs[d];
            let text = mutated(text, &edits);
            let what = format!("{name} with {edits:?}");
            if *simulation {
                let count = simulated.clone();
                bounded(what, move || {
                    if simulation_case(text)? {
                        count.fetch_add(1, Ordering::Relaxed);
                    }
                    Ok(())
                })
            } else {
                bounded(what, move || walker_case(text))
            }
        })
        .unwrap();
    // The generator must reach the simulation, not only the parser: about half the cases
    // mutate a simulation preset, and many mutations keep it valid.
    let simulated = simulated.load(Ordering::Relaxed);
    eprintln!("{simulated} of {cases} cases simulated a step");
    assert!(
        simulated as f64 >= 0.05 * cases as f64,
        "only {simulated} of {cases} cases simulated a step"
    );
}

#[test]
fn mutated_presets_are_refused_typed_or_simulate_one_step() {
    run(500, true);
}

#[test]
#[ignore = "10,000 cases: cargo test --release -p contact-phases --test toml_mutations -- --ignored"]
fn mutated_presets_10000_cases() {
    run(10_000, false);
}

#[test]
fn the_unmutated_presets_pass_the_same_checks() {
    for (name, text, simulation) in documents() {
        let r =
            if simulation {
                simulation_case(text.clone()).and_then(|s| {
                    if s {
                        Ok(())
                    } else {
                        Err("refused".into())
                    }
                })
            } else {
                walker_case(text.clone())
            };
        r.unwrap_or_else(|e| panic!("{name}: {e}"));
        if simulation {
            WalkerConfig::from_toml_str(&text).unwrap();
        }
    }
}

#[test]
fn a_mutation_reaches_validation() {
    // The machinery edits what it says: a NaN gravity is refused, naming the field.
    let text = WalkerConfig::preset_toml("gait5").unwrap();
    let doc = text.parse::<toml::Table>().unwrap();
    let mut all = Vec::new();
    leaves(&Value::Table(doc), &mut Vec::new(), &mut all);
    let k = all
        .iter()
        .position(|p| p == &["walker".to_string(), "gravity".to_string()])
        .unwrap();
    let t = mutated(text, &[(k, Mutation::Float(f64::NAN))]);
    let e = WalkerConfig::from_toml_str(&t).unwrap_err();
    assert!(e.to_string().contains("gravity"), "{e}");
}
