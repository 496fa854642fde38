//! The phase system: the ODE of one continuous phase and its guards (paper section 3.1, eq. 11;
//! MODEL.md 4 and 6), callable alone.
//!
//! A [`PhaseSystem`] is built for a walker and a [`HybridState`] (each foot's contact, the knee
//! state, the ankle modes, whether the swing foot is armed). Its state is `y = (q, qdot, W)`
//! with `W` the [`WORK_INTEGRALS`] work integrals of the energy ledger (hip work signed and
//! absolute, each ankle law's work, damper work). The constraint set follows from the hybrid
//! state ([`HybridState::constraints`]); the accelerations and contact forces come from the KKT
//! solve of eq. (11), `[M_q, -Phi^T; Phi, 0] [q''; F_f] = [F_q; -gamma]`. The joint torques are
//! the hip torque of the phase's label ([`hip_torque`]) and the ankle law of each foot's mode
//! ([`ankle_torques`], MODEL.md 4 item 3).
//!
//! The guards of a phase ([`GuardKind`]) are:
//! - each active contact point's normal force falling to 0 (release: heel-off, toe-off);
//! - the knee stop's reaction rising through 0 (knee release, phase B), or the free knee's
//!   angle rising through 0 (knee-lock impact C);
//! - touchdown of points not in contact (a partly supported foot's other end; the swing foot's
//!   heel and toe once armed, i.e. once the swing ankle has passed the stance ankle);
//! - the arming itself; a flat foot's ankle deflection rising through 0 in mode 1 (mode 2);
//! - failures: leg angle out of range, kinetic energy below the stop threshold.
//!
//! With a heel pad in contact ([`PadContext`], MODEL.md 6b variant 5) the pad's force on the
//! swing heel is an external force of the KKT solve, its work a sixth integral `W[5]`, and the
//! guards include the pad's settling and the heel leaving it (the heel's touchdown guard is off).
//!
//! The force guards need the KKT solve: they are evaluated at the integrator's step ends only
//! (`unsampled`); the position-level ones also at interior samples.

use biped_model::{
    Constraint, ConstraintSet, FeetKind, JointTorques, Leg, ModelError, Point, Pose, RowId,
    Stabilization, Walker, Workspace,
};
use integrators::{Direction, Guard, System};

use crate::config::{Arming, ArrivalAnkle, HeelPad, HipSchedule, TouchdownRule};
use crate::hybrid::{contact_points, AnkleMode, FootContact, FootPoint, HybridState, KneeState};

/// The swing foot is armed once its ankle is `ARM_MARGIN * l` ahead of the stance ankle. For
/// knee-less legs the swing foot passes ground level exactly when the ankles pass each other
/// (`theta2 = theta1`); without a margin, rounding and the constraint projection decide on
/// which side of the ground the armed foot starts, and a spurious "emerging" strike with both
/// feet on the same point can follow. 1e-6 l is physically nothing and clear of the noise.
pub const ARM_MARGIN: f64 = 1e-6;

/// Number of work integrals appended to `(q, qdot)` in a phase system's state.
pub const WORK_INTEGRALS: usize = 5;
/// Index in `W` of the hip work `integral tau_h (dtheta2 - dtheta1) dt`, J.
pub const W_HIP: usize = 0;
/// Index in `W` of the absolute hip work `integral |tau_h (dtheta2 - dtheta1)| dt`, J (eq. 16).
///
/// Not integrated by the phase system: its integrand has a kink wherever the hip's relative
/// rate changes sign, and the error control of a high-order method rejects step after step
/// there. The phase system's derivative of this slot is 0; the step loop sums `|Delta W_HIP|`
/// over the pieces between the non-terminal [`GuardKind::HipRateSign`] crossings (on each piece
/// the power keeps its sign, so `|Delta W_HIP|` is its absolute work) and keeps the sum here.
pub const W_HIP_ABS: usize = 1;
/// Index in `W` of the stance ankle law's work `integral tau_a ddelta`, J (the swing ankle's
/// follows at `W_ANKLE + 1`).
pub const W_ANKLE: usize = 2;
/// Index in `W` of the dampers' work (<= 0), J.
pub const W_DAMP: usize = 4;
/// Index of the heel pad's work `integral F . v_heel dt`, J, in the state of a phase with a
/// heel pad in contact (one integral more than [`WORK_INTEGRALS`]; MODEL.md 6b variant 5).
pub const W_PAD: usize = WORK_INTEGRALS;

/// A heel pad holding the swing heel during a phase (MODEL.md 6b, variant 5; see
/// [`HeelPad`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PadContext {
    /// The pad's law.
    pub pad: HeelPad,
    /// The arriving ankle is a spring during the pad phase: the swing foot is not locked to its
    /// shank (its ankle law acts in the mode of the hybrid state, mode 1 from the contact).
    pub spring_ankle: bool,
}

impl PadContext {
    /// The pad phase's end guard (the `PadSettled` guard, [`HeelPad`]'s "settled"): the swing
    /// heel's speed `|v_heel|` less the pad's `settle_speed`, m/s; it falls through 0 when
    /// the loaded heel comes to rest.
    pub fn settle_guard(&self, walker: &Walker, q: &[f64], qd: &[f64]) -> Result<f64, ModelError> {
        let v = walker.velocity(Point::Heel(Leg::Two), q, qd)?;
        Ok(v[0].hypot(v[1]) - self.pad.settle_speed)
    }

    /// The pad phase of a touchdown of the swing heel on `pad`: its arriving ankle a spring
    /// if the walker has flat feet and `sim.arrival_ankle` (`arrival`) makes it one there
    /// (`Spring`; `RigidUnlessTrailingFlat` with the trailing foot flat), else held rigid.
    pub fn at_touchdown(
        pad: HeelPad,
        walker: &Walker,
        arrival: ArrivalAnkle,
        trailing_flat: bool,
    ) -> PadContext {
        let spring_ankle = walker.coords().foot(Leg::Two).is_some()
            && match arrival {
                ArrivalAnkle::Rigid => false,
                ArrivalAnkle::RigidUnlessTrailingFlat => trailing_flat,
                ArrivalAnkle::Spring => true,
            };
        PadContext { pad, spring_ankle }
    }

    /// The constraint set of `h` during the pad phase: `h`'s, without the swing foot's lock to
    /// its shank if the ankle is a spring.
    pub fn constraints(
        &self,
        walker: &Walker,
        h: &HybridState,
    ) -> Result<ConstraintSet, ModelError> {
        let set = h.constraints(walker)?;
        if !self.spring_ankle {
            return Ok(set);
        }
        let list: Vec<Constraint> = set
            .constraints()
            .iter()
            .copied()
            .filter(|c| *c != Constraint::FootLocked(Leg::Two))
            .collect();
        ConstraintSet::new(walker, &list)
    }

    /// The hip torque during the pad phase, N m: the schedule's value for the phase the
    /// hand-over leads to (the swing heel down: H, I or J).
    pub fn hip_torque(&self, walker: &Walker, schedule: &HipSchedule, h: &HybridState) -> f64 {
        let mut down = *h;
        down.contact[1] = FootContact::Heel { at: [0.0, 0.0] };
        hip_torque(walker, schedule, &down)
    }

    /// The pad's force on the swing heel at `(q, qd)`, ground frame, N ([`HeelPad::force`]).
    pub fn force(&self, walker: &Walker, q: &[f64], qd: &[f64]) -> [f64; 2] {
        let p = Point::Heel(Leg::Two);
        match (walker.position(p, q), walker.velocity(p, q, qd)) {
            (Ok(at), Ok(v)) => self.pad.force(at[1], v),
            _ => [f64::NAN, f64::NAN],
        }
    }

    /// The joint torques of the phase of `h` ([`ankle_torques`]) with the pad's force on the
    /// swing heel.
    pub fn torques(
        &self,
        walker: &Walker,
        h: &HybridState,
        q: &[f64],
        qd: &[f64],
        hip: f64,
    ) -> JointTorques {
        let mut tq = ankle_torques(walker, h, q, hip);
        tq.point_force = Some((Point::Heel(Leg::Two), self.force(walker, q, qd)));
        tq
    }
}

/// What a guard of a phase detects.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GuardKind {
    /// The normal force of a contact point falls through 0 (heel-off, toe-off, lift-off).
    Release {
        /// The foot's leg.
        leg: Leg,
        /// The point.
        point: FootPoint,
        /// Its normal row in the phase's constraint set.
        row: usize,
    },
    /// The knee stop's reaction rises through 0 (it would have to pull): knee release.
    KneeRelease {
        /// The `knee2.lock` row in the phase's constraint set.
        row: usize,
    },
    /// The free knee's angle rises through the stop: the knee-lock impact C.
    KneeLock,
    /// A point not in contact reaches the ground.
    Touchdown {
        /// The foot's leg.
        leg: Leg,
        /// The point.
        point: FootPoint,
    },
    /// The swing ankle passes [`ARM_MARGIN`] ahead of the stance ankle.
    Arm,
    /// A flat foot's ankle deflection rises through 0 in mode 1: mode 2 from here.
    AnkleSwitch {
        /// The foot's leg.
        leg: Leg,
    },
    /// A leg angle leaves `[-fall_angle, fall_angle]`.
    Fall {
        /// The leg.
        leg: Leg,
        /// Through the upper bound (else the lower).
        upper: bool,
    },
    /// The kinetic energy falls below the stop threshold.
    Stopped,
    /// The hip's relative rate `dtheta2 - dtheta1` crosses 0 (either way; non-terminal): the
    /// hip power `tau_h (dtheta2 - dtheta1)` changes sign there, and the step loop closes a
    /// piece of the absolute hip work ([`W_HIP_ABS`]). Only in phases with a hip torque.
    HipRateSign,
    /// The swing heel on its pad comes to rest: its speed falls through the pad's
    /// `settle_speed` (MODEL.md 6b variant 5); the rigid contact takes over.
    PadSettled,
    /// The swing heel rises out of its pad (height up through 0) before settling.
    PadLeft,
}

/// The options of a phase system that come from the configuration (`[sim]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhaseOptions {
    /// Which way a touchdown guard counts (`sim.touchdown_rule`).
    pub rule: TouchdownRule,
    /// When the swing foot is armed (`sim.arming`).
    pub arming: Arming,
    /// The kinetic energy below which the walker has stopped, J (0: no such guard).
    pub stop_energy: f64,
    /// The leg angle of a fall, rad (`sim.fall_angle`).
    pub fall_angle: f64,
}

/// The ODE of one continuous phase (eq. 11), with its guards: an [`integrators::System`].
pub struct PhaseSystem<'a> {
    walker: &'a Walker,
    set: ConstraintSet,
    hybrid: HybridState,
    hip: f64,
    ws: Workspace,
    guards: Vec<Guard>,
    kinds: Vec<GuardKind>,
    needs_forces: bool,
    /// The `(q, qdot)` of the last successful KKT solve held in `ws` (the integrator's FSAL
    /// stage is the accepted step's end, where the guards are evaluated next: one solve saved).
    solved_at: Vec<f64>,
    /// The joint torques of that solve (the right-hand side's work integrals use them too).
    torques: JointTorques,
    error: Option<ModelError>,
    stop_energy: f64,
    fall: f64,
    pad: Option<PadContext>,
}

/// The joint torques of a phase at `q`: the hip torque `hip`, N m, and each foot's ankle law in
/// its mode (MODEL.md 4 item 3; `K_a`, `K_b` of the walker's parameters).
pub fn ankle_torques(walker: &Walker, h: &HybridState, q: &[f64], hip: f64) -> JointTorques {
    let c = walker.coords();
    let a = walker.params().ankle;
    let mut ankle = [0.0; 2];
    for leg in [Leg::One, Leg::Two] {
        if let Some(f) = c.foot(leg) {
            let delta = q[f] - q[c.shank(leg)] - walker.shank_offset(leg);
            ankle[leg.index()] = h.ankle[leg.index()].torque(delta, a.k_a, a.k_b);
        }
    }
    JointTorques {
        hip,
        ankle,
        knee: 0.0,
        point_force: None,
    }
}

/// The hip torque of the phase of `h`, N m: the schedule's value for its paper label (the
/// knee counting as latched on a knee-less walker).
pub fn hip_torque(walker: &Walker, schedule: &HipSchedule, h: &HybridState) -> f64 {
    let c = walker.coords();
    let knees = c.theta2s.is_some();
    let latched = !knees || h.knee == KneeState::Latched;
    let label = crate::hybrid::paper_label(h.contact[0].kind(), h.contact[1].kind(), latched);
    schedule.torque(label)
}

impl<'a> PhaseSystem<'a> {
    /// Build the ODE of the phase of `h`, with its guards, for the hip torque `hip` (N m; see
    /// [`hip_torque`]).
    pub fn new(
        walker: &'a Walker,
        h: &HybridState,
        hip: f64,
        opts: &PhaseOptions,
    ) -> Result<Self, ModelError> {
        let w = walker;
        let c = *w.coords();
        let set = h.constraints(w)?;
        let mut guards = Vec::new();
        let mut kinds = Vec::new();
        let mut needs_forces = false;
        let mut push = |g: Guard, k: GuardKind| {
            guards.push(g);
            kinds.push(k);
        };
        let falling = Guard::terminal(Direction::Falling);
        let rising = Guard::terminal(Direction::Rising);
        for leg in [Leg::One, Leg::Two] {
            let contact = h.contact[leg.index()];
            for &pt in contact_points(contact) {
                if let Some(row) = set.row_of(RowId::Normal(pt.point(leg))) {
                    push(
                        // Forces need the KKT solve: checked at step ends only.
                        falling.unsampled(),
                        GuardKind::Release {
                            leg,
                            point: pt,
                            row,
                        },
                    );
                    needs_forces = true;
                }
            }
            // Touchdown candidates.
            let candidates: &[FootPoint] = match contact {
                FootContact::Heel { .. } => &[FootPoint::Toe],
                FootContact::Toe { .. } => &[FootPoint::Heel],
                FootContact::Air if leg == Leg::Two && h.armed => {
                    if w.params().topology.feet == FeetKind::Flat {
                        &[FootPoint::Heel, FootPoint::Toe]
                    } else {
                        &[FootPoint::Point]
                    }
                }
                _ => &[],
            };
            for &pt in candidates {
                // `emerge`: the first return to ground level from either side (the restart
                // rule of the integrator keeps a crossing at the arming instant from counting);
                // `descend`: only coming down through it.
                let dir = match opts.rule {
                    TouchdownRule::Emerge => Direction::Either,
                    TouchdownRule::Descend => Direction::Falling,
                };
                push(
                    Guard::terminal(dir),
                    GuardKind::Touchdown { leg, point: pt },
                );
            }
            if matches!(contact, FootContact::Flat { .. })
                && h.ankle[leg.index()] == AnkleMode::Loading
                && c.foot(leg).is_some()
            {
                push(rising, GuardKind::AnkleSwitch { leg });
            }
            push(rising, GuardKind::Fall { leg, upper: true });
            push(falling, GuardKind::Fall { leg, upper: false });
        }
        let knee_ok = opts.arming == Arming::AnkleAhead
            || c.theta2s.is_none()
            || h.knee == KneeState::Latched;
        if h.contact[1] == FootContact::Air && !h.armed && knee_ok {
            push(rising, GuardKind::Arm);
        }
        if c.theta2s.is_some() {
            match h.knee {
                KneeState::Stop => {
                    if let Some(row) = set.row_of(RowId::KneeLock) {
                        push(rising.unsampled(), GuardKind::KneeRelease { row });
                        needs_forces = true;
                    }
                }
                KneeState::Free => push(rising, GuardKind::KneeLock),
                KneeState::Latched => {}
            }
        }
        if opts.stop_energy > 0.0 {
            push(falling.unsampled(), GuardKind::Stopped);
        }
        if hip != 0.0 {
            push(Guard::new(Direction::Either, false), GuardKind::HipRateSign);
        }
        Ok(PhaseSystem {
            walker: w,
            set,
            hybrid: *h,
            hip,
            ws: Workspace::new(),
            guards,
            kinds,
            needs_forces,
            solved_at: Vec::with_capacity(2 * w.dof()),
            torques: JointTorques::default(),
            error: None,
            stop_energy: opts.stop_energy,
            fall: opts.fall_angle,
            pad: None,
        })
    }

    /// The same phase with the swing heel on its pad (MODEL.md 6b variant 5): the pad's force
    /// on the heel in the KKT solve, its work integrated as `W[W_PAD]` (the state has one
    /// integral more), the swing foot free of its shank if the ankle is a spring, the heel's
    /// touchdown guard replaced by [`GuardKind::PadSettled`] and [`GuardKind::PadLeft`].
    pub fn with_heel_pad(mut self, pad: PadContext) -> Result<Self, ModelError> {
        self.set = pad.constraints(self.walker, &self.hybrid)?;
        let heel = GuardKind::Touchdown {
            leg: Leg::Two,
            point: FootPoint::Heel,
        };
        if let Some(k) = self.kinds.iter().position(|g| *g == heel) {
            self.kinds.remove(k);
            self.guards.remove(k);
        }
        self.guards.push(Guard::terminal(Direction::Falling));
        self.kinds.push(GuardKind::PadSettled);
        self.guards.push(Guard::terminal(Direction::Rising));
        self.kinds.push(GuardKind::PadLeft);
        self.pad = Some(pad);
        self.solved_at.clear();
        Ok(self)
    }

    /// The heel pad of the phase, if the swing heel is on it.
    pub fn pad(&self) -> Option<&PadContext> {
        self.pad.as_ref()
    }

    /// The walker.
    pub fn walker(&self) -> &'a Walker {
        self.walker
    }

    /// The hybrid state the phase was built for.
    pub fn hybrid(&self) -> &HybridState {
        &self.hybrid
    }

    /// The phase's constraint set (its rows index [`PhaseSystem::multipliers`]).
    pub fn constraints(&self) -> &ConstraintSet {
        &self.set
    }

    /// What each guard of [`System::guards`] detects, in the same order.
    pub fn guard_kinds(&self) -> &[GuardKind] {
        &self.kinds
    }

    /// The hip torque of the phase, N m.
    pub fn hip(&self) -> f64 {
        self.hip
    }

    /// The mechanics error met by the last right-hand side or guard evaluation, if any (the
    /// integrator then sees NaN), taken out.
    pub fn take_error(&mut self) -> Option<ModelError> {
        self.error.take()
    }

    /// The joint torques at `q`.
    pub fn torques(&self, q: &[f64]) -> JointTorques {
        ankle_torques(self.walker, &self.hybrid, q, self.hip)
    }

    /// KKT solve (eq. 11) at `(q, qd) = y[..2n]`, unless the last solve was at the same point.
    /// [`PhaseSystem::accelerations`] and [`PhaseSystem::multipliers`] then hold its result.
    pub fn solve_at(&mut self, y: &[f64]) -> Result<(), ModelError> {
        let n = self.walker.dof();
        if self.solved_at.len() == 2 * n && self.solved_at[..] == y[..2 * n] {
            return Ok(());
        }
        self.solved_at.clear();
        let mut tq = self.torques(&y[..n]);
        if let Some(pad) = &self.pad {
            tq.point_force = Some((
                Point::Heel(Leg::Two),
                pad.force(self.walker, &y[..n], &y[n..2 * n]),
            ));
        }
        self.torques = tq;
        self.walker.kkt_solve_into(
            &y[..n],
            &y[n..2 * n],
            &tq,
            &self.set,
            Stabilization::default(),
            &mut self.ws,
        )?;
        self.solved_at.extend_from_slice(&y[..2 * n]);
        Ok(())
    }

    /// The workspace and the torques of the last [`PhaseSystem::solve_at`] (its factors are
    /// what the tangent solves of the variational equations reuse).
    pub(crate) fn last_solve(&self) -> (&Workspace, &JointTorques) {
        (&self.ws, &self.torques)
    }

    /// The accelerations `q''` of the last [`PhaseSystem::solve_at`].
    pub fn accelerations(&self) -> &[f64] {
        self.ws.solution()
    }

    /// The contact forces and joint reactions `F_f` of the last [`PhaseSystem::solve_at`], one
    /// per row of [`PhaseSystem::constraints`], N (N m for joint rows).
    pub fn multipliers(&self) -> &[f64] {
        self.ws.multipliers()
    }

    /// The guard values at `y`; with `all == false` the unsampled ones (contact forces, from
    /// the last KKT solve, and the kinetic energy) are skipped.
    fn fill_guards(&self, y: &[f64], g: &mut [f64], all: bool) {
        let n = self.walker.dof();
        let (q, rest) = y.split_at(n);
        let qd = &rest[..n];
        let c = *self.walker.coords();
        // The sines and cosines of `q`, once for every point guard: those of the last KKT
        // solve when it was at this `q` (at a step's end and in the event location, where the
        // force guards have just solved there), else built on first use.
        let mut pose: Option<Pose> = self.ws.pose_at(q).copied();
        for ((gi, kind), spec) in g.iter_mut().zip(&self.kinds).zip(&self.guards) {
            if !(all || spec.sampled) {
                continue;
            }
            *gi = match *kind {
                GuardKind::Release { row, .. } | GuardKind::KneeRelease { row } => {
                    self.ws.multipliers()[row]
                }
                GuardKind::KneeLock => {
                    q[c.theta2s.unwrap_or(c.theta2)]
                        - q[c.theta2]
                        - self.walker.params().knee.lock_angle
                }
                GuardKind::Touchdown { leg, point } => {
                    let pose = pose.get_or_insert_with(|| Pose::new(q));
                    coordinate_at(self.walker, point.point(leg), pose, 1)
                }
                GuardKind::Arm => {
                    let pose = pose.get_or_insert_with(|| Pose::new(q));
                    coordinate_at(self.walker, Point::Ankle(Leg::Two), pose, 0)
                        - coordinate_at(self.walker, Point::Ankle(Leg::One), pose, 0)
                        - ARM_MARGIN * self.walker.params().leg_length
                }
                GuardKind::AnkleSwitch { leg } => {
                    q[c.foot(leg).unwrap_or(0)] - q[c.shank(leg)] - self.walker.shank_offset(leg)
                }
                GuardKind::Fall { leg, upper } => {
                    let th = q[c.thigh(leg)];
                    if upper {
                        th - self.fall
                    } else {
                        th + self.fall
                    }
                }
                GuardKind::HipRateSign => qd[c.theta2] - qd[c.theta1],
                GuardKind::Stopped => {
                    let pose = pose.get_or_insert_with(|| Pose::new(q));
                    self.walker.kinetic_energy_at(pose, qd).unwrap_or(f64::NAN) - self.stop_energy
                }
                GuardKind::PadSettled => match &self.pad {
                    Some(p) => p.settle_guard(self.walker, q, qd).unwrap_or(f64::NAN),
                    None => f64::NAN,
                },
                GuardKind::PadLeft => height(self.walker, Point::Heel(Leg::Two), q),
            };
        }
    }
}

impl System for PhaseSystem<'_> {
    fn dim(&self) -> usize {
        2 * self.walker.dof() + WORK_INTEGRALS + usize::from(self.pad.is_some())
    }

    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let n = self.walker.dof();
        if let Err(e) = self.solve_at(y) {
            self.error = Some(e);
            dy.iter_mut().for_each(|v| *v = f64::NAN);
            return;
        }
        let qd = &y[n..2 * n];
        // The torques of the solve just made (or found) at this `y`.
        let tq = self.torques;
        dy[..n].copy_from_slice(qd);
        dy[n..2 * n].copy_from_slice(self.ws.solution());
        let c = self.walker.coords();
        let p = self.walker.params();
        let rel = qd[c.theta2] - qd[c.theta1];
        let w = &mut dy[2 * n..];
        w[W_HIP] = tq.hip * rel;
        // Summed by the step loop over the pieces of constant sign (see `W_HIP_ABS`).
        w[W_HIP_ABS] = 0.0;
        let mut damp = 0.0;
        for leg in [Leg::One, Leg::Two] {
            w[W_ANKLE + leg.index()] = match c.foot(leg) {
                Some(f) => {
                    let dd = qd[f] - qd[c.shank(leg)];
                    damp -= p.ankle.damping * dd * dd;
                    tq.ankle[leg.index()] * dd
                }
                None => 0.0,
            };
        }
        if let Some(i2s) = c.theta2s {
            let dk = qd[i2s] - qd[c.theta2];
            damp -= p.knee.damping * dk * dk;
        }
        w[W_DAMP] = damp;
        if let Some(pad) = &self.pad {
            let q = &y[..n];
            let f = pad.force(self.walker, q, qd);
            let v = self
                .walker
                .velocity(Point::Heel(Leg::Two), q, qd)
                .unwrap_or([f64::NAN; 2]);
            w[W_PAD] = f[0] * v[0] + f[1] * v[1];
        }
    }

    fn guards(&self) -> &[Guard] {
        &self.guards
    }

    fn eval_guards(&mut self, _t: f64, y: &[f64], g: &mut [f64]) {
        if self.needs_forces {
            if let Err(e) = self.solve_at(y) {
                self.error = Some(e);
                g.iter_mut().for_each(|v| *v = f64::NAN);
                return;
            }
        }
        self.fill_guards(y, g, true);
    }

    /// At interior samples: the position-level guards only (touchdowns, knee lock, arming,
    /// ankle switch, falls), no KKT solve; the force and energy guards are unsampled.
    fn eval_sampled_guards(&mut self, _t: f64, y: &[f64], g: &mut [f64]) {
        self.fill_guards(y, g, false);
    }
}

/// Coordinate `k` (0: x, 1: y) of point `p` at `pose`, m (NaN if the walker has no such
/// point): [`height`] and [`height_x`] with the sines and cosines of `q` shared.
fn coordinate_at(w: &Walker, p: Point, pose: &Pose, k: usize) -> f64 {
    w.position_at(p, pose).map(|v| v[k]).unwrap_or(f64::NAN)
}

/// The height (y) of point `p` at `q`, m (NaN if the walker has no such point).
pub(crate) fn height(w: &Walker, p: Point, q: &[f64]) -> f64 {
    w.position(p, q).map(|v| v[1]).unwrap_or(f64::NAN)
}

/// The x of point `p` at `q`, m (NaN if the walker has no such point).
pub(crate) fn height_x(w: &Walker, p: Point, q: &[f64]) -> f64 {
    w.position(p, q).map(|v| v[0]).unwrap_or(f64::NAN)
}
