//! The step loop's heel-pad events (MODEL.md 6b variant 5, [`HeelPad`]): the swing heel
//! reaching the ground on its pad, the hand-over to the rigid contact once it has settled, and
//! the heel leaving its pad before that.

use biped_model::{Leg, ModelError, Point};

use super::{event, StepRun};
use crate::config::{HeelPad, SectionEvent};
use crate::event::EventKind;
use crate::hybrid::{AnkleMode, FootContact, FootPoint, KneeState};
use crate::impact::{
    arrival, impact_label, reset_foot, resolve_impact, ImpactOptions, PostImpactSet,
};
use crate::metrics::energies;
use crate::phase_system::{PadContext, ARM_MARGIN};
use crate::record::FailureKind;

impl StepRun<'_> {
    /// The swing heel reaches the ground on its pad (MODEL.md 6b variant 5, [`HeelPad`]): the
    /// pad phase begins (or, as for a rigid strike, a scuff or a shank release). The knee is
    /// latched for it (the rigid touchdown's rule; `heel_strike_knee` applies at the hand-over),
    /// the ankle is a spring in mode 1 if the arriving ankle is one (`sim.arrival_ankle`).
    pub(super) fn pad_contact(&mut self, pad: HeelPad) -> Result<bool, ModelError> {
        let sim = self.sim;
        let w = &sim.walker;
        let heel = Point::Heel(Leg::Two);
        let q = &self.st.q;
        let ahead =
            w.position(Point::Ankle(Leg::Two), q)?[0] - w.position(Point::Ankle(Leg::One), q)?[0];
        if ahead < ARM_MARGIN * w.params().leg_length {
            self.st.hybrid.armed = false;
            self.events
                .push(event(self.rel_t(), EventKind::Scuff(heel), vec![]));
            return Ok(false);
        }
        let knees = w.coords().theta2s.is_some();
        if knees && self.st.hybrid.knee == KneeState::Free {
            self.fail(
                FailureKind::ShankRelease,
                "heel2 struck with the swing knee flexed",
            );
            return Ok(false);
        }
        if knees {
            self.st.hybrid.knee = KneeState::Latched;
        }
        let trailing_flat = matches!(self.st.hybrid.contact[0], FootContact::Flat { .. });
        let ctx = PadContext::at_touchdown(pad, w, sim.config.sim.arrival_ankle, trailing_flat);
        if ctx.spring_ankle {
            self.st.hybrid.ankle[1] = AnkleMode::Loading;
        }
        let label = impact_label(&self.st.hybrid, Leg::Two, FootPoint::Heel, false);
        self.pad = Some((ctx, label));
        let released = self.settle()?;
        self.events
            .push(event(self.rel_t(), EventKind::PadContact(heel), released));
        self.relabel();
        Ok(false)
    }

    /// The heel on its pad has settled (or a point strikes during the pad phase): the rigid
    /// contact takes over. The configuration is projected onto the heel's contact (heel at
    /// height 0, its x kept; the energy change booked as the pad's), then the velocity left
    /// (at most `settle_speed` at the heel) is resolved as the rigid touchdown's impact: the
    /// contacts of [`arrival`] (the knee and arriving-ankle rules of the rigid heel-strike),
    /// eq. (15) with every contact kept whatever the signs of its impulses (they are of the
    /// order of `settle_speed`), then the force check, which releases what pulls. Booked as the heel-strike (F, G), its phase entry the pad phase's. Returns
    /// whether the step ended.
    pub(super) fn pad_handover(&mut self) -> Result<bool, ModelError> {
        let Some((_, label)) = self.pad.take() else {
            return Ok(false);
        };
        let sim = self.sim;
        let w = &sim.walker;
        let sum = |e: (f64, f64, f64)| e.0 + e.1 + e.2;
        let e0 = sum(energies(w, &self.st.q, &self.st.qd)?);
        let o = &sim.config.sim;
        let pre = self.st.hybrid;
        let arr = arrival(
            w,
            &pre,
            &self.st.q,
            Leg::Two,
            FootPoint::Heel,
            o.arrival_ankle,
            o.heel_strike_knee,
        )?;
        let set = arr.hybrid.constraints(w)?;
        w.project_positions(&set, &mut self.st.q, 1e-12, 10, &mut self.ws)?;
        self.m.pad += sum(energies(w, &self.st.q, &self.st.qd)?) - e0;
        let kinetic_before = w.kinetic_energy(&self.st.q, &self.st.qd)?;
        let opts = ImpactOptions {
            // Nothing is released by the sign of an impulse, under either impulse rule: the
            // impulses resolve at most `settle_speed` at the heel (they vanish with it, their
            // signs do not), and the heel has been in contact all along. The force check
            // after it decides, as MODEL.md 6b's probe judged a clean F H ("H consistent").
            post: PostImpactSet::Imposed,
            tol_impulse: sim.tol_impulse,
            arriving: None,
            rigid_ankle: arr.rigid_ankle,
        };
        let mut out = resolve_impact(w, arr.hybrid, &self.st.q, &self.st.qd, &opts, &mut self.ws)?
            .ok_or(ModelError::SingularConstraints {
                row: "heel pad hand-over".into(),
                value: 0.0,
            })?;
        arr.latch_knee(&mut out.hybrid);
        // From now on the arriving ankle is a spring (mode 1), as after a rigid touchdown (the
        // pad phase's spring ankle kept its mode-1 law, delta measured from the same zero).
        if w.coords().foot(Leg::Two).is_some() {
            out.hybrid.ankle[1] = AnkleMode::Loading;
        }
        let heel = Point::Heel(Leg::Two);
        let impact = (EventKind::Touchdown(heel), label, kinetic_before);
        self.handover = true;
        let rec = self.book_impact(&pre, out, impact, Some((Leg::Two, FootPoint::Heel)));
        self.handover = false;
        let mut rec = rec?;
        rec.released.extend(self.settle()?);
        if self.stop_at == SectionEvent::HeelStrike {
            self.stopped = Some(label);
        }
        self.events.push(rec);
        self.relabel();
        Ok(false)
    }

    /// The heel left its pad before settling: in the air again (its foot relocked to its
    /// shank, the reset booked, if its ankle was a spring).
    pub(super) fn pad_left(&mut self) -> Result<(), ModelError> {
        let Some((ctx, _)) = self.pad.take() else {
            return Ok(());
        };
        if ctx.spring_ankle {
            if let Some(e) = reset_foot(&self.sim.walker, &mut self.st, Leg::Two) {
                self.m.foot_resets += e;
            }
        }
        let released = self.settle()?;
        let kind = EventKind::PadLeft(Point::Heel(Leg::Two));
        self.events.push(event(self.rel_t(), kind, released));
        self.relabel();
        Ok(())
    }
}
