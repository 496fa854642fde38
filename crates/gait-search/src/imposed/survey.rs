//! A survey of one imposed sequence (issue 13, item 3): does an admissible periodic orbit of
//! this sequence exist for this walker, and if not, which constraint forbids it?
//!
//! The free engine gives no first guess for a sequence it does not walk, so the survey makes
//! its own, in the manner of single shooting: guided flows ([`ImposedWalker::guided`]) from
//! deterministic perturbations of a start state and of the free torques. The flows with the
//! smallest periodicity gap are handed to the multiple-shooting solver ([`solve_imposed`]),
//! first with the torques held, then free (minimum-norm Gauss-Newton); the first orbit that
//! converges is the start of the margin search ([`best_margin`]) over the free torques.
//!
//! A sequence whose first segment has the trailing foot on the ground (gaits 1, 2 and 4 start
//! with `A`, just after a foot-strike with the trailing foot flat or on its toe) starts from
//! the state a *lead-in* sequence reaches at its foot-strike ([`ImposedWalker::section_state`]
//! of the lead-in's guided flow: the same step with the trailing foot in the air at its start).
//!
//! What a survey shows is bounded by what it searched: the number of flows, the spreads, the
//! solves and the margin search's budget, all in [`SurveyOptions`] and in the result. A survey
//! that finds no orbit, or only orbits of negative margin, is not a proof that none exists.

use contact_phases::record::sequence_text;
use contact_phases::sequence::SequenceSpec;
use contact_phases::{AnkleMode, FullState, Simulator};

use super::{best_margin, solve_imposed, BestMargin, BestMarginOptions, ImposedWalker, Margins};
use crate::shooting::{Orbit, ShootingOptions, ShootingStop};

/// Where the free engine's step from `start` first enters the shape (contacts and knee) of
/// one of `spec`'s segments, the earliest of them in `spec`: that state and the segment
/// (`None` where the free step fails or enters none of them). The start of a survey cell.
/// With a heel pad (`sim.heel_pad`) the segment is counted among `spec`'s segments with their
/// pad phases ([`SequenceSpec::with_heel_pad`]), as an [`ImposedWalker`] of `spec` has them.
pub fn free_step_start(
    sim: &Simulator,
    start: &FullState,
    spec: &SequenceSpec,
) -> Option<(FullState, usize)> {
    let (rec, _) = sim.step(start).ok()?;
    let text = sequence_text(&rec.phases);
    let fspec = SequenceSpec::parse(&text, sim.walker()).ok()?;
    let mut fm = ImposedWalker::new(sim.clone(), fspec, vec![]);
    let orbit = fm.guess_from_step(start).ok()?;
    // With a heel pad both are taken with their pad phases, as an imposed walker has them.
    let spec = match sim.config().sim.heel_pad {
        Some(_) => spec.with_heel_pad(),
        None => spec.clone(),
    };
    let (j, i) = (0..spec.segments.len()).find_map(|j| {
        let want = spec.segments[j].shape;
        fm.spec()
            .segments
            .iter()
            .position(|s| s.shape == want)
            .map(|i| (j, i))
    })?;
    Some((fm.segment_start(&orbit, i).ok()?, j))
}

/// Options of [`survey`].
#[derive(Debug, Clone, PartialEq)]
pub struct SurveyOptions {
    /// Guided flows tried (the first unperturbed).
    pub flows: usize,
    /// Seed of the perturbations.
    pub seed: u64,
    /// Each free torque is perturbed uniformly within `+/- torque_spread * M / 10 kg`, N m.
    pub torque_spread: f64,
    /// Each coordinate of the start is perturbed within `+/- angle_spread`, rad (m).
    pub angle_spread: f64,
    /// Each rate of the start is scaled by `1 + u rate_spread`, `u` in `[-1, 1]`.
    pub rate_spread: f64,
    /// The guided flow's scan step and longest segment, s.
    pub dt: f64,
    /// See `dt`.
    pub t_max: f64,
    /// The flows with the smallest gaps handed to the solver, at most.
    pub candidates: usize,
    /// The solver's options.
    pub shooting: ShootingOptions,
    /// The margin search (its bounds are set per sequence from the free torques if empty).
    pub best: BestMarginOptions,
}

impl SurveyOptions {
    /// Defaults for a walker of total mass `total_mass` with `n` free torques: 40 flows, seed
    /// 1, torques within +/- 3 N m per 10 kg, angles +/- 0.03 rad, rates +/- 30%, scan step
    /// 0.01 s up to 2 s, 6 candidates, the solver's defaults but 12 iterations (a solve from a
    /// flow that closes converges in a few; one that does not would spend the rest on central
    /// differences of every segment), the default margin search.
    pub fn default_for(n: usize, total_mass: f64) -> Self {
        SurveyOptions {
            flows: 40,
            seed: 1,
            torque_spread: 3.0,
            angle_spread: 0.03,
            rate_spread: 0.3,
            dt: 0.01,
            t_max: 2.0,
            candidates: 6,
            shooting: ShootingOptions {
                max_iterations: 12,
                ..ShootingOptions::default()
            },
            best: BestMarginOptions::default_for(n, total_mass),
        }
    }
}

/// What a survey found.
#[derive(Debug, Clone, PartialEq)]
pub struct Survey {
    /// Guided flows tried, and how many followed the whole sequence.
    pub flows: usize,
    /// See `flows`.
    pub followed: usize,
    /// Why the flows that did not follow the sequence stopped, with how many stopped so, most
    /// frequent first (ties in the order first met).
    pub stops: Vec<(String, usize)>,
    /// The smallest periodicity gap of a guided flow (max norm over the coordinates and
    /// rates), if any flow followed the sequence.
    pub best_gap: Option<f64>,
    /// Orbit solves tried from the candidates.
    pub solves: usize,
    /// The first converged orbit and its margins (the torques of its flow, or free).
    pub orbit: Option<(Orbit, Margins)>,
    /// The margin search from that orbit, if it ran.
    pub best: Option<BestMargin>,
    /// How the last solve that did not converge stopped (when none converged).
    pub last_stop: Option<String>,
}

/// A deterministic generator (xorshift64*), so that a survey is the same bits on every run.
pub(crate) struct Rng(u64);

impl Rng {
    pub(crate) fn new(seed: u64) -> Self {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    /// Uniform in `[-1, 1)`.
    pub(crate) fn sym(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let v = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        2.0 * ((v >> 11) as f64 / (1u64 << 53) as f64) - 1.0
    }
}

/// Survey `model`'s sequence from `start` (a state of the shape of its segment `first`, or,
/// with `lead_in`, of the lead-in's segment `first`: the lead-in's foot-strike state then
/// starts each flow of the sequence from its first segment) with free torques starting at
/// `p0` (see the module docs).
pub fn survey(
    model: &mut ImposedWalker,
    start: &FullState,
    first: usize,
    lead_in: Option<&SequenceSpec>,
    p0: &[f64],
    opts: &SurveyOptions,
) -> Survey {
    let mass = model.simulator().walker().params().total_mass;
    let mut rng = Rng::new(opts.seed);
    // Each flow with the ankle plan it ran with (the next flow overwrites the model's).
    let mut flows: Vec<(f64, Orbit, Vec<[AnkleMode; 2]>)> = Vec::new();
    let mut stops: Vec<(String, usize)> = Vec::new();
    let count = |stops: &mut Vec<(String, usize)>, why: String| match stops
        .iter_mut()
        .find(|(w, _)| *w == why)
    {
        Some((_, n)) => *n += 1,
        None => stops.push((why, 1)),
    };
    let mut lead =
        lead_in.map(|spec| ImposedWalker::new(model.simulator().clone(), spec.clone(), vec![]));
    for k in 0..opts.flows {
        let mut st = start.clone();
        let mut p = p0.to_vec();
        if k > 0 {
            for v in &mut p {
                *v += opts.torque_spread * mass / 10.0 * rng.sym();
            }
            for v in &mut st.q {
                *v += opts.angle_spread * rng.sym();
            }
            for v in &mut st.qd {
                *v *= 1.0 + opts.rate_spread * rng.sym();
            }
        }
        if let Some(lw) = lead.as_mut() {
            let lead_start = lw
                .guided(&st, first, &[], opts.dt, opts.t_max)
                .and_then(|(o, _)| lw.section_state(&o));
            match lead_start {
                Ok(s) => st = s,
                Err(e) => {
                    count(&mut stops, format!("lead-in: {e}"));
                    continue;
                }
            }
        }
        let from = if lead.is_some() { 0 } else { first };
        match model.guided(&st, from, &p, opts.dt, opts.t_max) {
            Ok((o, gap)) if gap.is_finite() => flows.push((gap, o, model.plan.clone())),
            Ok(_) => count(&mut stops, "a gap that is not finite".into()),
            Err(e) => count(&mut stops, e.to_string()),
        }
    }
    let followed = flows.len();
    // Stable order: by gap, ties by the order tried.
    flows.sort_by(|a, b| a.0.total_cmp(&b.0));
    let best_gap = flows.first().map(|f| f.0);
    // Most frequent first; the sort is stable, so ties keep the order first met.
    stops.sort_by_key(|s| std::cmp::Reverse(s.1));
    let mut out = Survey {
        flows: opts.flows,
        followed,
        stops,
        best_gap,
        solves: 0,
        orbit: None,
        best: None,
        last_stop: None,
    };
    'candidates: for (_, o, plan) in flows.into_iter().take(opts.candidates) {
        for pinned in [true, false] {
            model.plan.clone_from(&plan);
            out.solves += 1;
            model.pin(pinned.then(|| o.p.clone()));
            let sol = solve_imposed(model, &o, &opts.shooting);
            model.pin(None);
            match sol {
                Ok(s) if s.stop == ShootingStop::Converged => {
                    let Ok(m) = model.margins(&s.orbit, &opts.best.margin) else {
                        continue;
                    };
                    out.orbit = Some((s.orbit, m));
                    break 'candidates;
                }
                Ok(s) => out.last_stop = Some(format!("{:?}", s.stop)),
                Err(e) => out.last_stop = Some(e.to_string()),
            }
        }
    }
    if let Some((orbit, _)) = &out.orbit {
        let mut bo = opts.best.clone();
        if bo.bounds.len() != orbit.p.len() {
            bo.bounds = BestMarginOptions::default_for(orbit.p.len(), mass).bounds;
        }
        out.best = best_margin(model, orbit, &bo).ok();
    }
    out
}
