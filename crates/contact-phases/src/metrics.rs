//! Step metrics and the energy ledger (MODEL.md 7): what a step tallies as it goes (work
//! integrals, impact and foot-reset energy, friction needed, scuffing, complementarity, contact
//! chatter) and the [`StepRecord`] made of it at the end.

use biped_model::{FeetKind, Leg, ModelError, Point, RowId, Walker};

use crate::config::SimOptions;
use crate::hybrid::{contact_points, FootContact, FootPoint, HybridState};
use crate::label::PhaseLabel;
use crate::phase_system::{height, PhaseSystem, WORK_INTEGRALS, W_ANKLE, W_DAMP, W_HIP, W_HIP_ABS};
use crate::record::{
    classify, sequence_text, Chatter, EventRecord, Failure, Ledger, PhaseEntry, StepRecord,
};

/// `(kinetic, potential, knee spring)` energy at `(q, qd)`, J.
pub fn energies(walker: &Walker, q: &[f64], qd: &[f64]) -> Result<(f64, f64, f64), ModelError> {
    Ok((
        walker.kinetic_energy(q, qd)?,
        walker.potential_energy(q)?,
        walker.knee_spring_energy(q)?,
    ))
}

/// The energy ledger of a step from its energies at the start `e0` and the end `e1`
/// (`(kinetic, potential, knee spring)`, J), the work integrals `w` of the phase system
/// ([`WORK_INTEGRALS`] values), and the impact and foot-reset energy changes, J. The residual
/// is what the balance leaves.
pub fn ledger(
    e0: (f64, f64, f64),
    e1: (f64, f64, f64),
    w: &[f64],
    impacts: f64,
    foot_resets: f64,
) -> Ledger {
    let (k0, p0, s0) = e0;
    let (k1, p1, s1) = e1;
    let mut l = Ledger {
        d_kinetic: k1 - k0,
        d_potential: p1 - p0,
        d_spring: s1 - s0,
        w_hip: w[W_HIP],
        w_ankle: [w[W_ANKLE], w[W_ANKLE + 1]],
        w_damping: w[W_DAMP],
        impacts,
        foot_resets,
        pad: 0.0,
        residual: 0.0,
    };
    l.residual = l.d_kinetic + l.d_potential + l.d_spring
        - (l.w_hip + l.w_ankle[0] + l.w_ankle[1] + l.w_damping + l.impacts + l.foot_resets);
    l
}

/// One entry of a step's contact log: a point, the time (s since the step's start), and
/// whether the contact was made (else lost).
pub type ContactEvent = (Point, f64, bool);

/// Contacts made and lost (or lost and made again) within `threshold` seconds.
pub fn chatter(log: &[ContactEvent], threshold: f64) -> Chatter {
    let mut c = Chatter::default();
    for (k, (name, t, _)) in log.iter().enumerate() {
        if let Some((_, t2, _)) = log[k + 1..].iter().find(|(n2, _, _)| n2 == name) {
            let dt = t2 - t;
            if dt < threshold {
                c.count += 1;
                c.duration += dt;
            }
        }
    }
    c
}

/// What a step tallies as it goes.
#[derive(Debug, Clone)]
pub(crate) struct StepMetrics {
    /// The work integrals at the last event.
    pub w: [f64; WORK_INTEGRALS],
    /// `(kinetic, potential, knee spring)` at the start.
    pub e0: (f64, f64, f64),
    /// Sum of the kinetic-energy changes at impacts, J.
    pub impacts: f64,
    /// Sum of the foot resets' energy changes, J.
    pub foot_resets: f64,
    /// The heel pad's work and hand-over energy, J (the ledger's `pad`).
    pub pad: f64,
    /// Largest complementarity violation.
    pub violation: f64,
    /// Largest `|F_t| / F_n`.
    pub friction: f64,
    /// Deepest swing-foot penetration, m.
    pub scuff: f64,
    /// Contacts made and lost.
    pub contacts: Vec<ContactEvent>,
    /// Right-hand-side evaluations.
    pub rhs_evals: usize,
}

/// What the step loop hands over at the end of a step, besides its tallies.
pub(crate) struct StepEnd {
    pub index: usize,
    pub t0: f64,
    pub t_end: f64,
    pub phases: Vec<PhaseEntry>,
    pub events: Vec<EventRecord>,
    /// Stance-ankle advance, leg lengths (NaN if the step did not end).
    pub step_length: f64,
    /// `(kinetic, potential, knee spring)` at the end (just before the swap).
    pub e1: (f64, f64, f64),
    pub failure: Option<Failure>,
    pub section: Option<Vec<f64>>,
    pub stopped: Option<PhaseLabel>,
}

impl StepMetrics {
    pub(crate) fn new(e0: (f64, f64, f64)) -> Self {
        StepMetrics {
            w: [0.0; WORK_INTEGRALS],
            e0,
            impacts: 0.0,
            foot_resets: 0.0,
            pad: 0.0,
            violation: 0.0,
            friction: 0.0,
            scuff: 0.0,
            contacts: Vec::new(),
            rhs_evals: 0,
        }
    }

    /// Friction needed and scuffing at `y` (an accepted integrator step or an event) in the
    /// phase of `sys`; the contact forces come from its KKT solve.
    pub(crate) fn observe(&mut self, sys: &mut PhaseSystem<'_>, y: &[f64], tol_force: f64) {
        let w = sys.walker();
        let n = w.dof();
        let q = &y[..n];
        let h: HybridState = *sys.hybrid();
        let on_pad = sys.pad().is_some();
        for leg in [Leg::One, Leg::Two] {
            if h.contact[leg.index()] == FootContact::Air {
                let pts: &[Point] = if w.params().topology.feet == FeetKind::Flat {
                    &[Point::Heel(leg), Point::Toe(leg)]
                } else {
                    &[Point::Foot(leg)]
                };
                for &p in pts {
                    if on_pad && p == Point::Heel(Leg::Two) {
                        continue; // in contact with its pad, not scuffing
                    }
                    let y = height(w, p, q);
                    if y < 0.0 {
                        self.scuff = self.scuff.max(-y);
                    }
                }
            }
        }
        if sys.solve_at(y).is_err() {
            return;
        }
        let set = sys.constraints();
        let lam = sys.multipliers();
        for leg in [Leg::One, Leg::Two] {
            let contact = h.contact[leg.index()];
            let tangential_pt = match contact {
                FootContact::Flat { .. } | FootContact::Heel { .. } => FootPoint::Heel,
                FootContact::Toe { .. } => FootPoint::Toe,
                FootContact::Point { .. } => FootPoint::Point,
                FootContact::Air => continue,
            };
            let ft = set
                .row_of(RowId::Tangential(tangential_pt.point(leg)))
                .map(|r| lam[r])
                .unwrap_or(0.0);
            let fn_: f64 = contact_points(contact)
                .iter()
                .filter_map(|p| set.row_of(RowId::Normal(p.point(leg))).map(|r| lam[r]))
                .sum();
            if fn_ > tol_force {
                self.friction = self.friction.max(ft.abs() / fn_);
            }
        }
    }

    /// The step's record.
    pub(crate) fn finish(
        self,
        walker: &Walker,
        opts: &SimOptions,
        energy_scale: f64,
        end: StepEnd,
    ) -> StepRecord {
        let p = walker.params();
        let step_time = end.t_end - end.t0;
        let mut ledger = ledger(self.e0, end.e1, &self.w, self.impacts, self.foot_resets);
        if self.pad != 0.0 {
            ledger.pad = self.pad;
            ledger.residual -= self.pad;
        }
        let e_hip = self.w[W_HIP_ABS];
        let e_ankle = self.w[W_ANKLE] + self.w[W_ANKLE + 1];
        let step_length = end.step_length;
        let d = if step_length.is_finite() {
            step_length * p.leg_length
        } else {
            0.0
        };
        let m = p.total_point_mass();
        let failed = end.failure.is_some();
        let specific_resistance = if d.abs() > 0.0 && !failed {
            Some((e_hip + e_ankle) / (m * p.gravity * d))
        } else {
            None
        };
        let threshold = opts.chatter_fraction * step_time;
        let chatter = chatter(&self.contacts, threshold);
        let gait = classify(&end.phases, threshold);
        let sequence = sequence_text(&end.phases);
        let walked = !failed && step_length.is_finite();
        StepRecord {
            index: end.index,
            t_start: end.t0,
            sequence,
            phases: end.phases,
            events: end.events,
            step_length: walked.then_some(step_length),
            step_time,
            velocity: walked.then(|| step_length / step_time),
            e_hip,
            e_ankle,
            specific_resistance,
            ledger,
            energy_scale,
            max_friction_ratio: self.friction,
            max_scuff_depth: self.scuff,
            complementarity_violation: self.violation,
            chatter,
            gait,
            failure: end.failure,
            section: end.section,
            stopped_at: end.stopped,
            rhs_evals: self.rhs_evals,
        }
    }
}
