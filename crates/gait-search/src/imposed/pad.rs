//! The heel pad in the imposed walker (MODEL.md 6b variant 5; `HeelPad`): which segments are
//! pad phases, their phase system, constraint set and end guard, the swing heel's arrival at
//! the pad contact and at the hand-over, and the rigid heel impulse the pad contact replaces
//! (the margin's graze check). The shooting itself is in the parent module.

use biped_model::{ConstraintSet, Leg, ModelError, Point, RowId, Walker, Workspace};
use contact_phases::impact::{
    arrival, resolve_impact, Arrival, ImpactOptions, PostImpactSet, Unilateral,
};
use contact_phases::phase_system::{hip_torque, PadContext};
use contact_phases::sequence::Transition;
use contact_phases::{
    ContactKind, FootPoint, FullState, HipSchedule, HybridState, ImpulseRule, PhaseSystem,
    Simulator,
};

use super::{let_go, transition_guard, ImposedWalker};

impl ImposedWalker {
    /// The heel pad holding the swing heel in segment `i`, if it is a pad phase
    /// ([`SequenceSpec::on_pad`]; the arriving ankle's rule as in the free engine,
    /// [`PadContext::at_touchdown`]).
    pub(super) fn pad(&self, i: usize) -> Option<PadContext> {
        if !self.spec.on_pad(i) {
            return None;
        }
        let cfg = self.sim.config();
        let trailing_flat = self.spec.segments[i].shape.contacts[0] == ContactKind::Flat;
        Some(PadContext::at_touchdown(
            cfg.sim.heel_pad?,
            self.walker(),
            cfg.sim.arrival_ankle,
            trailing_flat,
        ))
    }

    /// Segment `i`'s phase system in the hybrid state `h` (eq. 11): the hip torque of its
    /// label, the pad's force on the swing heel in a pad phase.
    pub(super) fn system<'s>(
        &self,
        sim: &'s Simulator,
        i: usize,
        h: &HybridState,
        schedule: &HipSchedule,
    ) -> Result<PhaseSystem<'s>, ModelError> {
        let w = sim.walker();
        let popts = sim.phase_options();
        match self.pad(i) {
            None => PhaseSystem::new(w, h, hip_torque(w, schedule, h), &popts),
            Some(ctx) => {
                PhaseSystem::new(w, h, ctx.hip_torque(w, schedule, h), &popts)?.with_heel_pad(ctx)
            }
        }
    }

    /// The constraint set of segment `i` in the hybrid state `h`: `h`'s, less the swing
    /// foot's lock to its shank in a pad phase with a spring ankle.
    pub(super) fn constraint_set(
        &self,
        w: &Walker,
        i: usize,
        h: &HybridState,
    ) -> Result<ConstraintSet, ModelError> {
        match self.pad(i) {
            Some(ctx) => ctx.constraints(w, h),
            None => h.constraints(w),
        }
    }

    /// The guard of segment `i`'s transition at `s` (`sys` the segment's phase system), scaled:
    /// [`transition_guard`], or in a pad phase the heel's speed less the pad's settling speed,
    /// over `sqrt(g l)` (the free engine's `PadSettled`).
    pub(super) fn guard_at(
        &self,
        w: &Walker,
        i: usize,
        s: &FullState,
        sys: &mut PhaseSystem<'_>,
    ) -> Result<f64, ModelError> {
        match self.pad(i) {
            Some(ctx) => {
                let prm = w.params();
                let scale = (prm.gravity * prm.leg_length).sqrt();
                Ok(ctx.settle_guard(w, &s.q, &s.qd)? / scale)
            }
            None => transition_guard(w, &self.spec.transitions[i], s, sys),
        }
    }

    /// The swing heel's normal impulse in the rigid heel-strike that the pad phase after
    /// segment `i` replaces, at `s` (the end of segment `i`): eq. (15) onto the arrival's
    /// contacts, with the heel-strike's imposed releases under the paper's impulse rule (the
    /// new-contact rule keeps every contact). `None` if the solve has no such row.
    pub(super) fn rigid_heel_impulse(
        &self,
        sim: &Simulator,
        i: usize,
        s: &FullState,
        ws: &mut Workspace,
    ) -> Result<Option<f64>, ModelError> {
        let w = sim.walker();
        let cfg = sim.config();
        let a = heel_arrival(sim, s)?;
        let mut h = a.hybrid;
        if cfg.sim.impulse_rule != ImpulseRule::NewContact {
            if let Some(Transition::Impact(imp)) = self.spec.transitions.get(i + 1) {
                for r in &imp.released {
                    let_go(w, &mut h, &s.q, Unilateral::from(*r));
                }
            }
        }
        let opts = ImpactOptions {
            post: PostImpactSet::Imposed,
            tol_impulse: 0.0,
            arriving: Some((Leg::Two, FootPoint::Heel)),
            rigid_ankle: a.rigid_ankle.filter(|l| h.contact[l.index()].on_ground()),
        };
        let heel = RowId::Normal(Point::Heel(Leg::Two));
        Ok(
            resolve_impact(w, h, &s.q, &s.qd, &opts, ws)?.and_then(|out| {
                out.impulses
                    .iter()
                    .find(|(r, _)| *r == heel)
                    .map(|(_, v)| *v)
            }),
        )
    }
}

/// The swing heel's arrival on the ground at `s`: the contacts, knee and arriving ankle of
/// `sim`'s rigid heel-strike ([`arrival`]).
pub(super) fn heel_arrival(sim: &Simulator, s: &FullState) -> Result<Arrival, ModelError> {
    let cfg = sim.config();
    arrival(
        sim.walker(),
        &s.hybrid,
        &s.q,
        Leg::Two,
        FootPoint::Heel,
        cfg.sim.arrival_ankle,
        cfg.sim.heel_strike_knee,
    )
}
