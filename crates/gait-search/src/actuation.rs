//! Actuation search: a hip-torque schedule (one value per phase label A, B, D, E, H, I, J) for
//! which a stable period-one gait with a target label sequence exists at given ankle
//! stiffnesses (paper section 3.4: "stable cyclic walking is searched for various combination
//! of actuation pattern and ankle stiffness"; the paper does not publish its torques).
//!
//! # Method (MODEL.md 8b: random search alone finds nothing stable; build on continuation)
//! 1. **Homotopy in stiffness.** From a base configuration that walks (default: the
//!    `prototype` preset, a stable gait at K = (90.8, 102.6)), the stiffness moves to the
//!    target `(K_a, K_b)` along a straight line in `stages` stages. At each stage the current
//!    schedule is kept while it still has a stable fixed point; otherwise the schedule is
//!    adapted (step 3) until it has one again: the gait is carried across stiffness by its
//!    neighbour's torques and fixed point.
//! 2. **Evaluation** of a schedule (warm-started from its parent's fixed point `z` and
//!    section): simulate up to [`SETTLE_STEPS`] steps (the section reached may change, e.g. the
//!    trailing foot ends on its toe instead of in the air: the last section reached is used),
//!    then Newton shooting on that section. The objective, minimized:
//!    `J = 10 d + 2 [inexact] + rho + 5 [rho >= 1] + 10 |v - v*| / v*`, with `d` the edit
//!    distance between the gait's paper-label sequence and the target gait's, `rho` the
//!    largest Floquet multiplier modulus, `v*` an optional target velocity; a schedule
//!    without a fixed point scores 60, one that does not even walk `200 - 10 k` (k steps
//!    walked). So the search moves from falling to walking, to a fixed point, to the target
//!    sequence, to stability ("from unstable fixed points toward stability: descend the
//!    largest multiplier modulus over the torque values").
//! 3. **Adaptation**: a (1 + lambda) evolution strategy on the seven torques, bounded by
//!    `|tau| <= bound`, with the 1/5th success rule for its step size; offspring come from a
//!    ChaCha8 stream seeded by `(seed, generation, child)` and are evaluated in parallel, then
//!    selected in order: the result is reproducible and independent of the thread count.

use contact_phases::{ContactKind, HipSchedule, Simulator, WalkerConfig, GAITS};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;

use crate::foot_strike_map::{WalkerMap, WalkerMapOptions};
use crate::newton::{find_fixed_point, NewtonOptions};

/// Steps simulated before Newton at each evaluation.
pub const SETTLE_STEPS: usize = 6;

/// What to search for.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ActuationSpec {
    /// Target gait, 1..5.
    pub gait: u8,
    /// Target ankle stiffness `K_a`, N m/rad.
    pub k_a: f64,
    /// Target ankle stiffness `K_b`, N m/rad.
    pub k_b: f64,
    /// Optional target velocity, leg lengths per second.
    pub velocity: Option<f64>,
    /// Seed of the random stream.
    pub seed: u64,
    /// Homotopy stages from the base stiffness to the target.
    pub stages: usize,
    /// Most evaluations spent adapting the schedule at one stage.
    pub stage_budget: usize,
    /// Evaluations at the target stiffness to reach the target gait.
    pub final_budget: usize,
    /// Offspring per generation.
    pub lambda: usize,
    /// Initial step of the evolution strategy, N m.
    pub sigma: f64,
    /// Bound on every torque, N m.
    pub bound: f64,
    /// Integrator tolerance during the search.
    pub rtol: f64,
}

impl Default for ActuationSpec {
    fn default() -> Self {
        ActuationSpec {
            gait: 5,
            k_a: 40.0,
            k_b: 95.0,
            velocity: None,
            seed: 1,
            stages: 10,
            stage_budget: 48,
            final_budget: 240,
            lambda: 4,
            sigma: 0.3,
            bound: 15.0,
            rtol: 1e-10,
        }
    }
}

/// A schedule and what it gives.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Candidate {
    /// Torques of A, B, D, E, H, I, J, N m.
    pub torques: [f64; 7],
    /// The fixed point (or the last section state reached).
    pub z: Vec<f64>,
    /// Its section's trailing contact.
    pub trailing: ContactKind,
    /// Whether a fixed point was found.
    pub fixed_point: bool,
    /// Gait of the fixed point (1..5), if a paper gait.
    pub gait: Option<u8>,
    /// Whether the match is exact (no long unlabelled phase).
    pub exact: bool,
    /// The paper-label sequence.
    pub sequence: String,
    /// The raw sequence.
    pub raw_sequence: String,
    /// Largest multiplier modulus (infinite if none).
    pub rho: f64,
    /// Velocity, l/s.
    pub velocity: f64,
    /// Specific resistance.
    pub specific_resistance: Option<f64>,
    /// The objective `J`.
    pub objective: f64,
}

impl Candidate {
    /// A stable fixed point with the target gait.
    pub fn success(&self, gait: u8) -> bool {
        self.fixed_point && self.gait == Some(gait) && self.rho < 1.0
    }
}

/// The search's result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ActuationResult {
    /// What was asked.
    pub spec: ActuationSpec,
    /// The best schedule found.
    pub best: Candidate,
    /// Whether it is a stable fixed point of the target gait at the target stiffness.
    pub success: bool,
    /// How far the stiffness homotopy got (1: the target stiffness).
    pub reached: f64,
    /// Objective of the parent after each generation.
    pub history: Vec<f64>,
    /// Evaluations spent.
    pub evaluations: usize,
    /// The configuration with the schedule, the target stiffness and the fixed point as start.
    #[serde(skip)]
    pub config: WalkerConfig,
}

fn schedule(t: &[f64; 7]) -> HipSchedule {
    HipSchedule {
        a: t[0],
        b: t[1],
        d: t[2],
        e: t[3],
        h: t[4],
        i: t[5],
        j: t[6],
        other: None,
    }
}

fn torques_of(h: &HipSchedule) -> [f64; 7] {
    [h.a, h.b, h.d, h.e, h.h, h.i, h.j]
}

/// Levenshtein distance of two label strings.
pub fn edit_distance(a: &[char], b: &[char]) -> usize {
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.iter().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            cur[j + 1] = (prev[j] + usize::from(ca != cb))
                .min(prev[j + 1] + 1)
                .min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// The smallest edit distance of `seq` to a rotation of the target gait's sequence.
fn gait_distance(seq: &str, gait: u8) -> usize {
    let target: Vec<char> = GAITS[(gait as usize).clamp(1, 5) - 1]
        .split(' ')
        .filter_map(|s| s.chars().next())
        .collect();
    let s: Vec<char> = seq.split(' ').filter_map(|s| s.chars().next()).collect();
    (0..target.len().max(1))
        .map(|r| {
            let rot: Vec<char> = target
                .iter()
                .cycle()
                .skip(r)
                .take(target.len())
                .copied()
                .collect();
            edit_distance(&s, &rot)
        })
        .min()
        .unwrap_or(usize::MAX)
}

/// Evaluate a schedule at the stiffness of `cfg` from the section `(trailing, z)`.
pub fn evaluate(
    cfg: &WalkerConfig,
    torques: [f64; 7],
    trailing: ContactKind,
    z: &[f64],
    spec: &ActuationSpec,
) -> Candidate {
    let mut c = cfg.clone();
    c.hip_torque = schedule(&torques);
    c.sim.rtol = spec.rtol;
    c.sim.atol = spec.rtol;
    let mut cand = Candidate {
        torques,
        z: z.to_vec(),
        trailing,
        fixed_point: false,
        gait: None,
        exact: false,
        sequence: String::new(),
        raw_sequence: String::new(),
        rho: f64::INFINITY,
        velocity: 0.0,
        specific_resistance: None,
        objective: 1000.0,
    };
    let Ok(sim) = Simulator::new(c.clone()) else {
        return cand;
    };
    let Ok(start) = sim.state_from_section(trailing, z) else {
        return cand;
    };
    let Ok(run) = sim.simulate(&start, SETTLE_STEPS) else {
        return cand;
    };
    let walked = run.steps.iter().filter(|s| s.failure.is_none()).count();
    let Some(end) = run.final_state.as_ref() else {
        cand.objective = 200.0 - 10.0 * walked as f64;
        return cand;
    };
    let (kind, z_end) = contact_phases::section_from_state(sim.walker(), end);
    cand.trailing = kind;
    cand.z = z_end.clone();
    if walked < SETTLE_STEPS {
        cand.objective = 200.0 - 10.0 * walked as f64;
        return cand;
    }
    cand.objective = 60.0;
    let opts = WalkerMapOptions {
        rtol: Some(spec.rtol),
        atol: Some(spec.rtol),
        trailing: Some(kind),
        memory: None,
    };
    let Ok(map) = WalkerMap::with_options(c, opts) else {
        return cand;
    };
    let newton = NewtonOptions {
        tol: 1e-9,
        max_iterations: 8,
        ..NewtonOptions::default()
    };
    let Ok(fp) = find_fixed_point(&map, &z_end, &newton) else {
        return cand;
    };
    let rho = fp.floquet().map_or(f64::INFINITY, |f| f.dominant_modulus);
    let Some(rec) = fp.step.record.as_ref() else {
        return cand;
    };
    cand.fixed_point = true;
    cand.z = fp.z.clone();
    cand.gait = rec.gait.gait;
    cand.exact = rec.gait.exact;
    cand.sequence = rec.gait.sequence.clone();
    cand.raw_sequence = rec.sequence.clone();
    cand.rho = rho;
    cand.velocity = fp.step.step_length / fp.step.step_time;
    cand.specific_resistance = rec.specific_resistance;
    let d = gait_distance(&rec.gait.sequence, spec.gait) as f64;
    let mut j = 10.0 * d + if rec.gait.exact { 0.0 } else { 2.0 } + rho.min(20.0);
    if rho >= 1.0 {
        j += 5.0;
    }
    if let Some(v) = spec.velocity {
        j += 10.0 * (cand.velocity - v).abs() / v.abs().max(1e-9);
    }
    cand.objective = j;
    cand
}

/// Run the evolution strategy on `parent` at `cfg` for at most `budget` evaluations or until
/// `done(parent)`. Returns the evaluations spent.
#[allow(clippy::too_many_arguments)]
fn adapt(
    cfg: &WalkerConfig,
    parent: &mut Candidate,
    sigma: &mut f64,
    generation: &mut u64,
    budget: usize,
    spec: &ActuationSpec,
    history: &mut Vec<f64>,
    done: &dyn Fn(&Candidate) -> bool,
) -> usize {
    let mut spent = 0;
    while !done(parent) && spent < budget {
        *generation += 1;
        let g = *generation;
        let base = parent.clone();
        let sg = *sigma;
        let children: Vec<Candidate> = (0..spec.lambda.max(1))
            .into_par_iter()
            .map(|k| {
                let mut rng = ChaCha8Rng::seed_from_u64(
                    spec.seed
                        ^ g.wrapping_mul(0x9E37_79B9_7F4A_7C15)
                        ^ (k as u64 + 1).wrapping_mul(0xD1B5_4A32_D192_ED03),
                );
                let mut t = base.torques;
                for v in t.iter_mut() {
                    *v = (*v + sg * gauss(&mut rng)).clamp(-spec.bound, spec.bound);
                }
                evaluate(cfg, t, base.trailing, &base.z, spec)
            })
            .collect();
        spent += children.len();
        let best = children
            .into_iter()
            .min_by(|a, b| a.objective.total_cmp(&b.objective));
        match best {
            Some(b) if b.objective < parent.objective => {
                *parent = b;
                *sigma = (*sigma * 1.5).min(spec.bound);
            }
            _ => *sigma = (*sigma * 0.85).max(1e-4),
        }
        history.push(parent.objective);
    }
    spent
}

/// Search a schedule for `spec.gait` at `(spec.k_a, spec.k_b)` starting from `base` (which
/// should walk: its schedule, stiffness and start section are the homotopy's start).
///
/// The homotopy parameter `s` (0: the base stiffness, 1: the target) advances by `ds`
/// (initially `1 / stages`): a step is accepted when the schedule, adapted within
/// `stage_budget` evaluations if needed, keeps a stable fixed point; then `ds` grows by 1.5
/// and the gait is made robust (largest multiplier below 0.8) before the next step. A refused
/// step halves `ds`; below `1e-3` the homotopy stops where it is. At `s = 1` the full
/// objective is minimized with `final_budget` evaluations.
pub fn search_actuation(
    base: &WalkerConfig,
    spec: &ActuationSpec,
    progress: &(dyn Fn(&str) + Sync),
) -> ActuationResult {
    let k0 = (base.walker.ankle.k_a, base.walker.ankle.k_b);
    let at = |s: f64| {
        let mut c = base.clone();
        c.walker.ankle.k_a = k0.0 + s * (spec.k_a - k0.0);
        c.walker.ankle.k_b = k0.1 + s * (spec.k_b - k0.1);
        c
    };
    let mut parent = evaluate(
        &at(0.0),
        torques_of(&base.hip_torque),
        base.start.trailing,
        &base.start.z,
        spec,
    );
    let mut evaluations = 1;
    let mut history = vec![parent.objective];
    let mut sigma = spec.sigma;
    let mut generation: u64 = 0;
    let stable = |c: &Candidate| c.fixed_point && c.rho < 1.0;
    let robust = |c: &Candidate| c.fixed_point && c.rho < 0.8;
    evaluations += adapt(
        &at(0.0),
        &mut parent,
        &mut sigma,
        &mut generation,
        spec.stage_budget,
        spec,
        &mut history,
        &robust,
    );
    let mut s = 0.0;
    let mut ds = 1.0 / spec.stages.max(1) as f64;
    while s < 1.0 && stable(&parent) {
        let s_try = (s + ds).min(1.0);
        let cfg = at(s_try);
        let mut cand = evaluate(&cfg, parent.torques, parent.trailing, &parent.z, spec);
        evaluations += 1;
        if !stable(&cand) {
            let mut sg = spec.sigma;
            evaluations += adapt(
                &cfg,
                &mut cand,
                &mut sg,
                &mut generation,
                spec.stage_budget,
                spec,
                &mut history,
                &stable,
            );
        }
        if stable(&cand) {
            parent = cand;
            s = s_try;
            ds *= 1.5;
            evaluations += adapt(
                &cfg,
                &mut parent,
                &mut sigma,
                &mut generation,
                spec.stage_budget / 2,
                spec,
                &mut history,
                &robust,
            );
        } else {
            ds *= 0.5;
            if ds < 1e-3 {
                break;
            }
        }
        progress(&format!(
            "s = {s:.4} (K = {:.2}, {:.2}): J = {:.3}, gait {:?}, rho {:.3}, {}",
            k0.0 + s * (spec.k_a - k0.0),
            k0.1 + s * (spec.k_b - k0.1),
            parent.objective,
            parent.gait,
            parent.rho,
            parent.raw_sequence
        ));
    }
    let reached = s;
    let cfg = at(reached);
    let goal = |c: &Candidate| c.success(spec.gait) && c.exact && c.rho < 0.9;
    evaluations += adapt(
        &cfg,
        &mut parent,
        &mut sigma,
        &mut generation,
        spec.final_budget,
        spec,
        &mut history,
        &goal,
    );
    progress(&format!(
        "final at s = {reached:.4}: J = {:.3}, gait {:?}, rho {:.3}, {}",
        parent.objective, parent.gait, parent.rho, parent.raw_sequence
    ));
    let mut config = cfg;
    config.hip_torque = schedule(&parent.torques);
    config.start.trailing = parent.trailing;
    config.start.z = parent.z.clone();
    ActuationResult {
        spec: spec.clone(),
        success: parent.success(spec.gait) && reached >= 1.0,
        reached,
        best: parent,
        history,
        evaluations,
        config,
    }
}

/// A standard normal deviate (Box-Muller), from the seeded stream.
fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = rng.random_range(f64::EPSILON..1.0);
    let u2: f64 = rng.random_range(0.0..1.0);
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edit_distances() {
        let c = |s: &str| s.chars().collect::<Vec<_>>();
        assert_eq!(edit_distance(&c("BCDEGIJM"), &c("BCDEGIJM")), 0);
        assert_eq!(edit_distance(&c("BCDFHIJM"), &c("BCDEGIJM")), 2);
        assert_eq!(gait_distance("B C D E G I J M", 5), 0);
        assert_eq!(gait_distance("C D E G I J M B", 5), 0, "cyclic");
        assert_eq!(gait_distance("B C D F H I J M", 5), 2);
    }
}
