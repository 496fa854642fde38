//! Configuration of a simulation: the walker, the hip-torque schedule, the simulation options
//! and a starting section state. TOML (unknown fields rejected), with embedded presets.

use biped_model::{FeetKind, WalkerParams};
use serde::{Deserialize, Serialize};

use crate::error::{PhaseError, StartError};
use crate::hybrid::ContactKind;

/// Piecewise-constant hip torque (paper section 3.4, MODEL.md 4): one value per phase label,
/// N m, positive swinging leg 2 forward. In H, I, J leg 2 is the leading leg, so pushing the
/// trailing leg forward is a negative value.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HipSchedule {
    /// Phase A (push-off), N m.
    pub a: f64,
    /// Phase B (free swing, knee flexed), N m.
    pub b: f64,
    /// Phase D (free swing, knee latched), N m.
    pub d: f64,
    /// Phase E (free swing on the trailing toe), N m.
    pub e: f64,
    /// Phase H (double support, trailing foot flat), N m.
    pub h: f64,
    /// Phase I (double support, trailing toe), N m.
    pub i: f64,
    /// Phase J (leading heel only), N m.
    pub j: f64,
    /// Configurations without a paper label, N m; `None` (the default) uses the B value.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub other: Option<f64>,
}

impl Default for HipSchedule {
    fn default() -> Self {
        HipSchedule {
            a: 0.0,
            b: 0.0,
            d: 0.0,
            e: 0.0,
            h: 0.0,
            i: 0.0,
            j: 0.0,
            other: None,
        }
    }
}

impl HipSchedule {
    /// The torque of a phase label (`None`: an unlabelled configuration).
    pub fn torque(&self, label: Option<char>) -> f64 {
        match label {
            Some('A') => self.a,
            Some('B') => self.b,
            Some('D') => self.d,
            Some('E') => self.e,
            Some('H') => self.h,
            Some('I') => self.i,
            Some('J') => self.j,
            _ => self.other.unwrap_or(self.b),
        }
    }

    fn validate(&self) -> Result<(), PhaseError> {
        let vals = [
            ("hip_torque.a", self.a),
            ("hip_torque.b", self.b),
            ("hip_torque.d", self.d),
            ("hip_torque.e", self.e),
            ("hip_torque.h", self.h),
            ("hip_torque.i", self.i),
            ("hip_torque.j", self.j),
            ("hip_torque.other", self.other.unwrap_or(0.0)),
        ];
        for (field, v) in vals {
            if !v.is_finite() {
                return Err(PhaseError::invalid(field, v, "is not finite"));
            }
        }
        Ok(())
    }
}

/// When a swing-foot point counts as touching down (MODEL.md 6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TouchdownRule {
    /// An armed point coming down to ground level (default with knees).
    Descend,
    /// An armed point's first return to ground level, from either side (default without
    /// knees: the compass-gait and simplest-walker convention).
    Emerge,
}

/// When the swing foot's touchdown guards are armed (MODEL.md 6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Arming {
    /// Once the swing ankle is ahead of the stance ankle (MODEL.md 6; the default).
    #[default]
    AnkleAhead,
    /// Once the swing ankle is ahead and the swing knee has latched (C): a swing foot that
    /// meets the ground while the knee is still free is scuffing, not a (shank-releasing)
    /// heel-strike. An alternative reading of the paper's "we allow \[scuffing\] if the foot
    /// travels below the floor not very seriously"; not MODEL.md's default.
    KneeLatched,
}

/// The arriving foot's ankle during its touchdown impact (MODEL.md 6, "Impacts").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ArrivalAnkle {
    /// Locked to its shank for the impulse solve, freed right after (MODEL.md's choice; the
    /// default).
    #[default]
    Rigid,
    /// Rigid, except when the other foot is flat on the ground. Then a rigid arriving ankle
    /// closes the loop ground - trailing ankle - hip - arriving heel into a rigid triangle
    /// (8 constraint rows on 8 coordinates with the knee latched), so the impulse rule must
    /// release the trailing heel and a heel-strike F can never be followed by H (the paper's
    /// gaits 1, 2 and 3); with the ankle a spring for that impact the loop keeps one degree of
    /// freedom. Not MODEL.md's default: an alternative for studying those gaits.
    RigidUnlessTrailingFlat,
    /// Always a spring: no impulsive ankle torque (the light foot takes the impulse and spins;
    /// MODEL.md's reason for its choice).
    Spring,
}

/// The swing knee at a touchdown of the swing foot from the air (MODEL.md 6b, variant 3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum HeelStrikeKnee {
    /// The knee, latched by the knee lock C or never off its stop, is latched (bilateral) for
    /// the impact and after it (MODEL.md 4: "a knee that never left its stop counts as latched
    /// at heel-strike"; the default).
    #[default]
    Latched,
    /// The knee, latched by C or on its stop, enters the impact on its unilateral stop: the
    /// `knee2.lock` row is checked by the impulse rule like a contact row, and released if
    /// its impulse would have to pull the shank forward (the impact flexes the knee; the knee
    /// is then free, and the knee lock C can latch it again); latched after the impact if it
    /// holds. A knee still free at the foot-strike is a shank release (the leg swap needs the
    /// new stance leg rigid at its lock). A knee already free before the touchdown is a shank
    /// release under either rule. Not MODEL.md's default.
    Unilateral,
}

/// A compliant heel pad at the swing heel's touchdown (MODEL.md 6b, variant 5): `[sim]
/// heel_pad = { stiffness = 1e6, damping = 5.0, friction = 1.0 }`. Absent (the default), the
/// touchdown is the rigid impact of eq. (15).
///
/// From the instant the armed swing heel reaches the ground from the air, it is held by a
/// Hunt-Crossley spring-damper instead of an impact, unless that touchdown is a graze of the
/// rigid rule (the heel's impulse would pull, so the rigid engine makes it no impact and the
/// heel scuffs on under the floor, as MODEL.md 6 allows): the pad replaces the heel-strike's
/// impact, not the rigid rule's grazes. (Without this exception the mid-swing graze of the
/// `gait5` preset's straight-kneed swing leg became a pad contact, and from that preset no
/// step walked gait 5 with any of the 18 pads and ankle rules tried: docs/gait-survey.md.) In the pad phase: with the penetration `d = -y_heel > 0`,
/// `F_n = k d^1.5 (1 + c dd/dt)` (clipped at 0: a pad never pulls), and Coulomb friction
/// regularized, `F_t = -mu F_n v_t / sqrt(v_t^2 + v_s^2)` (`v_t` the heel's sliding speed,
/// `v_s` = `slip_speed`): a smooth law the integrator resolves, which slides at any speed well
/// above `v_s` with `|F_t| = mu F_n` and creeps at a speed of order `v_s` under a tangential
/// load below `mu F_n`. This relaxes the paper's no-slip assumption (3) for the touchdown only.
/// The arriving ankle during the pad phase is as in the rigid impact (`sim.arrival_ankle`):
/// rigid, the foot stays locked to its shank; a spring, the ankle law acts in mode 1 from the
/// first contact. The trailing foot's contact forces come from the KKT solve throughout, so a
/// trailing contact can be released by its force during the pad phase.
///
/// **Settled**: the pad phase ends when the heel is loaded (`d > 0`) and at rest, i.e. its
/// speed `|v_heel|` falls through `settle_speed`. Then the rigid contact takes over: the
/// configuration is projected onto the heel constraint (heel at height 0, its x kept; the
/// energy this changes is the pad's), and the touchdown is resolved as the rigid impact of
/// the small velocity left (the knee and ankle rules of the rigid touchdown; every contact
/// kept through that impulse whatever its sign, since it is of the order of `settle_speed`:
/// the force check right after it releases what pulls), labelled F, G as the rigid
/// heel-strike. If the heel leaves the pad first (`d` back to 0),
/// it is in the air again (the foot relocked to its shank if its ankle was a spring), and the
/// next crossing starts another pad phase. A toe touchdown during the pad phase first hands
/// the heel over to the rigid contact, then strikes. The pad phase is a continuous phase
/// labelled with the heel-strike it replaces (F, G). The pad's work (`integral F . v_heel dt`,
/// dissipation and the elastic energy left at the hand-over) and the hand-over projection are
/// booked in the ledger's `pad` term. In the limit of a stiff pad the post-touchdown velocities
/// tend to the rigid impact's (`tests/heel_pad.rs`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HeelPad {
    /// Hunt-Crossley stiffness `k`, N/m^1.5 (positive, at most 1e12).
    pub stiffness: f64,
    /// Hunt-Crossley damping `c`, s/m (non-negative, at most 1e4): the restitution of a
    /// collision at speed `v` is about `1 - 2 c v / 3` for small `c v`; `c v >> 1` is
    /// nearly inelastic.
    pub damping: f64,
    /// Coulomb friction coefficient `mu` at the heel (non-negative, at most 1e3).
    pub friction: f64,
    /// The heel speed below which the loaded heel is at rest and the rigid contact takes
    /// over, m/s. Default 1e-3.
    #[serde(default = "default_settle_speed")]
    pub settle_speed: f64,
    /// The regularization speed `v_s` of the friction law, m/s. Default 1e-4.
    #[serde(default = "default_slip_speed")]
    pub slip_speed: f64,
}

fn default_settle_speed() -> f64 {
    1e-3
}

fn default_slip_speed() -> f64 {
    1e-4
}

impl HeelPad {
    /// A pad of stiffness `k` (N/m^1.5), damping `c` (s/m) and friction `mu`, with the default
    /// `settle_speed` (1e-3 m/s) and `slip_speed` (1e-4 m/s). Not validated here: a
    /// configuration that holds it is ([`WalkerConfig::validate`]).
    pub fn new(stiffness: f64, damping: f64, friction: f64) -> Self {
        HeelPad {
            stiffness,
            damping,
            friction,
            settle_speed: default_settle_speed(),
            slip_speed: default_slip_speed(),
        }
    }

    /// The pad's force on the heel at height `y` with velocity `v` (ground frame), N:
    /// `(F_t, F_n)` of the law above; zero when the heel is not under the ground.
    pub fn force(&self, y: f64, v: [f64; 2]) -> [f64; 2] {
        let d = -y;
        if d <= 0.0 {
            return [0.0, 0.0];
        }
        let fn_ = (self.stiffness * d * d.sqrt() * (1.0 - self.damping * v[1])).max(0.0);
        let ft = -self.friction * fn_ * v[0] / (v[0] * v[0] + self.slip_speed.powi(2)).sqrt();
        [ft, fn_]
    }

    /// [`HeelPad::force`] and its derivatives with respect to `(y, v_x, v_y)`: row `k` of the
    /// second value is `d F_k / d(y, v_x, v_y)` (`F = (F_t, F_n)`). With `d = -y`,
    /// `dF_n/dd = 1.5 k d^0.5 (1 - c v_y)`, `dF_n/dv_y = -c k d^1.5`, and with
    /// `s = sqrt(v_x^2 + v_s^2)`, `dF_t/dF_n = -mu v_x / s`, `dF_t/dv_x = -mu F_n v_s^2 / s^3`.
    /// Zero where the force is zero (heel above the ground, or the normal force clipped at 0;
    /// the law has a kink there and this is its one-sided derivative from the zero side).
    pub fn force_derivatives(&self, y: f64, v: [f64; 2]) -> ([f64; 2], [[f64; 3]; 2]) {
        let d = -y;
        let f = self.force(y, v);
        if d <= 0.0 || f[1] <= 0.0 {
            return (f, [[0.0; 3]; 2]);
        }
        let sd = d.sqrt();
        let (k, c, mu) = (self.stiffness, self.damping, self.friction);
        let dn_dd = 1.5 * k * sd * (1.0 - c * v[1]);
        let dn = [-dn_dd, 0.0, -c * k * d * sd];
        let vs2 = self.slip_speed.powi(2);
        let s2 = v[0] * v[0] + vs2;
        let s = s2.sqrt();
        let dt_dn = -mu * v[0] / s;
        let dt_dvx = -mu * f[1] * vs2 / (s2 * s);
        let dt = [dt_dn * dn[0], dt_dn * dn[1] + dt_dvx, dt_dn * dn[2]];
        (f, [dt, dn])
    }

    fn validate(&self) -> Result<(), PhaseError> {
        let checks: [(&'static str, f64, f64, f64); 5] = [
            (
                "sim.heel_pad.stiffness",
                self.stiffness,
                f64::MIN_POSITIVE,
                1e12,
            ),
            ("sim.heel_pad.damping", self.damping, 0.0, 1e4),
            ("sim.heel_pad.friction", self.friction, 0.0, 1e3),
            ("sim.heel_pad.settle_speed", self.settle_speed, 1e-9, 1.0),
            ("sim.heel_pad.slip_speed", self.slip_speed, 1e-9, 1.0),
        ];
        for (field, v, lo, hi) in checks {
            if !(v.is_finite() && v >= lo && v <= hi) {
                return Err(PhaseError::invalid(
                    field,
                    v,
                    &format!("must lie in [{lo:e}, {hi:e}]"),
                ));
            }
        }
        Ok(())
    }
}

/// Which unilateral constraints the impulse of an impact may release (MODEL.md 6b, variant 6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ImpulseRule {
    /// Every contact (and the knee stop) is checked: the one with the most negative impulse is
    /// released and the impact solved again, until none is negative (the paper's text; the
    /// default).
    #[default]
    All,
    /// Only the new contact is checked (a negative impulse there: a graze, no impact). The
    /// persisting contacts are kept through the impulse, whatever its sign, and released only by
    /// the continuous force check right after it. A plausible reading of how the paper's code
    /// ran; it lets the ground pull on a persisting contact for the instant of the impact.
    NewContact,
}

/// Where a Poincare section is taken (MODEL.md 7).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum SectionEvent {
    /// Just after foot-strike and the leg swap (the default).
    #[default]
    FootStrike,
    /// Just after the knee-lock impact C.
    KneeLock,
    /// Just after the swing heel strikes (F or G).
    HeelStrike,
}

/// The integrator of the continuous phases.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Dormand-Prince 5(4) with 4th-order dense output.
    Dopri5,
    /// Dormand-Prince 8(5,3) (Hairer's DOP853) with 7th-order dense output: fewer steps at
    /// tight tolerances (the default).
    #[default]
    Dop853,
}

impl From<Method> for integrators::Method {
    fn from(m: Method) -> Self {
        match m {
            Method::Dopri5 => integrators::Method::Dopri5,
            Method::Dop853 => integrators::Method::Dop853,
        }
    }
}

/// The integrator options of `sim` (method, tolerances, largest step, interior guard samples):
/// what the phases of a walk are integrated with, through one [`integrators::Solver`].
impl From<&SimOptions> for integrators::SolverOptions {
    fn from(o: &SimOptions) -> Self {
        integrators::SolverOptions {
            method: o.method.into(),
            rtol: o.rtol,
            atol: o.atol,
            h_max: o.max_step,
            events: integrators::EventOptions {
                samples: o.event_samples,
                ..integrators::EventOptions::default()
            },
            ..integrators::SolverOptions::default()
        }
    }
}

/// Numerical and physical options of the simulation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimOptions {
    /// The integrator. Default `dop853`.
    pub method: Method,
    /// Relative tolerance of the integrator. Default 1e-10.
    pub rtol: f64,
    /// Absolute tolerance of Dormand-Prince. Default 1e-10.
    pub atol: f64,
    /// Largest integrator step, s. Default 0.02 (bounds missed double crossings of guards).
    pub max_step: f64,
    /// Interior points of each integrator step at which the guards are also checked, so that
    /// a guard crossing zero and back within one step (a swing foot passing under the ground
    /// and up again) is not missed (the integrators' `event_samples`). Default 0: signs at
    /// step ends only, `max_step` bounding what can be missed. At most 1000.
    pub event_samples: usize,
    /// Longest step of the walker, s; a step over it fails (`step-time`). Default 5.
    pub max_step_time: f64,
    /// Most events in one step; more fail (`too-many-events`). Default 200.
    pub max_events: usize,
    /// A leg angle outside `[-fall_angle, fall_angle]` rad is a fall (paper: 1 rad).
    pub fall_angle: f64,
    /// Kinetic energy below this fraction of `M g l` is "the walker stopped". Default 1e-8.
    pub stop_energy: f64,
    /// Make a complementarity violation after an impact or release a failure (default: record it).
    pub strict: bool,
    /// Contacts made and lost within this fraction of the step time are chatter, left out of
    /// the gait classification. Default 0.01 (MODEL.md 7).
    pub chatter_fraction: f64,
    /// Arming rule of the swing foot. Default `ankle-ahead` (MODEL.md 6).
    pub arming: Arming,
    /// The arriving foot's ankle during its touchdown impact. Default `rigid` (MODEL.md 6).
    pub arrival_ankle: ArrivalAnkle,
    /// The swing knee at a touchdown from the air: `latched` (default) or `unilateral`
    /// (MODEL.md 6b, variant 3; [`HeelStrikeKnee`]).
    pub heel_strike_knee: HeelStrikeKnee,
    /// A compliant heel pad at the swing heel's touchdown (MODEL.md 6b, variant 5;
    /// [`HeelPad`]). Default none: the rigid impact.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub heel_pad: Option<HeelPad>,
    /// Which contacts an impact's impulse may release. Default `all` (MODEL.md 6; 6b variant 6).
    pub impulse_rule: ImpulseRule,
    /// Touchdown rule; `None` picks by topology (descend with knees, emerge without).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub touchdown: Option<TouchdownRule>,
    /// Dense samples every `sample_dt` seconds (0: none). Default 0.
    pub sample_dt: f64,
}

impl Default for SimOptions {
    fn default() -> Self {
        SimOptions {
            method: Method::default(),
            rtol: 1e-10,
            atol: 1e-10,
            max_step: 0.02,
            event_samples: 0,
            max_step_time: 5.0,
            max_events: 200,
            fall_angle: 1.0,
            stop_energy: 1e-8,
            strict: false,
            chatter_fraction: 0.01,
            touchdown: None,
            arming: Arming::default(),
            arrival_ankle: ArrivalAnkle::default(),
            heel_strike_knee: HeelStrikeKnee::default(),
            heel_pad: None,
            impulse_rule: ImpulseRule::default(),
            sample_dt: 0.0,
        }
    }
}

/// The integrator tolerances (`sim.rtol`, `sim.atol`, and the step maps' `rtol`) that f64 can
/// deliver and that resolve the contact events: `[MIN_TOL, MAX_TOL]`. Below `MIN_TOL` (about
/// 45 ulps) the step-size control asks for more digits than f64 has and the integrator crawls.
pub const MIN_TOL: f64 = 1e-14;
/// See [`MIN_TOL`]: a tolerance over `MAX_TOL` does not resolve the walker's events.
pub const MAX_TOL: f64 = 1e-2;

/// Check an integrator tolerance against [`MIN_TOL`], [`MAX_TOL`]: `None` if it is usable,
/// else the reason.
pub fn tolerance_problem(v: f64) -> Option<String> {
    if !v.is_finite() || v <= 0.0 {
        Some("must be positive and finite".into())
    } else if v < MIN_TOL {
        Some(format!(
            "must be at least {MIN_TOL:e}: f64 cannot deliver a finer tolerance"
        ))
    } else if v > MAX_TOL {
        Some(format!(
            "must be at most {MAX_TOL:e}: a coarser tolerance does not resolve the contact events"
        ))
    } else {
        None
    }
}

impl SimOptions {
    fn validate(&self) -> Result<(), PhaseError> {
        for (field, v) in [("sim.rtol", self.rtol), ("sim.atol", self.atol)] {
            if let Some(reason) = tolerance_problem(v) {
                return Err(PhaseError::invalid(field, v, &reason));
            }
        }
        let pos = [
            ("sim.max_step", self.max_step),
            ("sim.max_step_time", self.max_step_time),
            ("sim.fall_angle", self.fall_angle),
        ];
        for (field, v) in pos {
            if !(v.is_finite() && v > 0.0) {
                return Err(PhaseError::invalid(field, v, "must be positive and finite"));
            }
        }
        // Bounds that keep one step's work finite: at least max_step_time / max_step
        // integrator steps, each checked for events.
        if self.max_step < 1e-6 {
            return Err(PhaseError::invalid(
                "sim.max_step",
                self.max_step,
                "must be at least 1e-6 s",
            ));
        }
        if self.max_step_time > 1000.0 {
            return Err(PhaseError::invalid(
                "sim.max_step_time",
                self.max_step_time,
                "must be at most 1000 s",
            ));
        }
        if self.max_step_time / self.max_step > 1e5 {
            return Err(PhaseError::invalid(
                "sim.max_step",
                self.max_step,
                &format!(
                    "must be at least sim.max_step_time / 1e5 = {} s: a step of the walker \
                     must not take over 1e5 integrator steps",
                    self.max_step_time / 1e5
                ),
            ));
        }
        if self.fall_angle > std::f64::consts::PI {
            return Err(PhaseError::invalid(
                "sim.fall_angle",
                self.fall_angle,
                "must be at most pi rad",
            ));
        }
        for (field, v) in [
            ("sim.stop_energy", self.stop_energy),
            ("sim.chatter_fraction", self.chatter_fraction),
            ("sim.sample_dt", self.sample_dt),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(PhaseError::invalid(
                    field,
                    v,
                    "must be non-negative and finite",
                ));
            }
        }
        if self.chatter_fraction >= 1.0 {
            return Err(PhaseError::invalid(
                "sim.chatter_fraction",
                self.chatter_fraction,
                "must be less than 1 (a fraction of the step time)",
            ));
        }
        if self.stop_energy >= 1.0 {
            return Err(PhaseError::invalid(
                "sim.stop_energy",
                self.stop_energy,
                "must be less than 1 (a fraction of M g l)",
            ));
        }
        if self.sample_dt != 0.0 && self.sample_dt < 1e-6 {
            return Err(PhaseError::invalid(
                "sim.sample_dt",
                self.sample_dt,
                "must be 0 (no samples) or at least 1e-6 s",
            ));
        }
        if self.max_events > 100_000 {
            return Err(PhaseError::invalid(
                "sim.max_events",
                self.max_events as f64,
                "must be at most 100000",
            ));
        }
        if self.event_samples > 1000 {
            return Err(PhaseError::invalid(
                "sim.event_samples",
                self.event_samples as f64,
                "must be at most 1000",
            ));
        }
        if self.max_events == 0 {
            return Err(PhaseError::invalid(
                "sim.max_events",
                0.0,
                "must be at least 1",
            ));
        }
        if let Some(pad) = &self.heel_pad {
            pad.validate()?;
        }
        Ok(())
    }

    /// The touchdown rule in force for a walker.
    pub fn touchdown_rule(&self, walker: &WalkerParams) -> TouchdownRule {
        self.touchdown.unwrap_or(if walker.topology.knees {
            TouchdownRule::Descend
        } else {
            TouchdownRule::Emerge
        })
    }
}

/// A starting section state (see [`crate::section`]): the trailing foot's contact and the
/// section coordinates `z`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Start {
    /// The trailing (swing) foot's contact at the section: `air`, `toe` or `flat`
    /// (`air` for point feet).
    pub trailing: ContactKind,
    /// Section coordinates, in the order of [`crate::section::section_names`].
    pub z: Vec<f64>,
}

/// Everything a simulation needs. TOML: `[walker]` (the parameters of `biped-model`),
/// `[hip_torque]`, `[sim]`, `[start]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WalkerConfig {
    /// What this configuration is (free text).
    #[serde(default)]
    pub description: String,
    /// The mechanics.
    pub walker: WalkerParams,
    /// The hip-torque schedule.
    #[serde(default)]
    pub hip_torque: HipSchedule,
    /// Simulation options.
    #[serde(default)]
    pub sim: SimOptions,
    /// The starting section state.
    pub start: Start,
}

/// The paper's ankle stiffness `(K_a, K_b)` of gaits 1..5, N m/rad (section 4; MODEL.md 5).
pub const PAPER_STIFFNESS: [(f64, f64); 5] = [
    (20.0, 36.0),
    (50.0, 90.0),
    (93.0, 100.0),
    (35.0, 95.0),
    (40.0, 95.0),
];

/// Preset names accepted by [`WalkerConfig::preset`].
pub const PRESETS: [&str; 7] = [
    "gait1",
    "gait2",
    "gait3",
    "gait4",
    "gait5",
    "prototype",
    "compass-gait",
];

fn preset_text(name: &str) -> Option<&'static str> {
    Some(match name {
        "gait1" => include_str!("../../../presets/gait1.toml"),
        "gait2" => include_str!("../../../presets/gait2.toml"),
        "gait3" => include_str!("../../../presets/gait3.toml"),
        "gait4" => include_str!("../../../presets/gait4.toml"),
        "gait5" => include_str!("../../../presets/gait5.toml"),
        "prototype" => include_str!("../../../presets/prototype.toml"),
        "compass-gait" => include_str!("../../../presets/compass-gait.toml"),
        _ => return None,
    })
}

impl WalkerConfig {
    /// An embedded preset (`presets/*.toml`).
    pub fn preset(name: &str) -> Result<Self, PhaseError> {
        let text = preset_text(name).ok_or_else(|| PhaseError::UnknownPreset {
            name: name.to_string(),
            known: PRESETS.join(", "),
        })?;
        Self::from_toml_str(text)
    }

    /// The TOML text of an embedded preset.
    pub fn preset_toml(name: &str) -> Option<&'static str> {
        preset_text(name)
    }

    /// Parse TOML and validate.
    pub fn from_toml_str(text: &str) -> Result<Self, PhaseError> {
        let c: WalkerConfig = toml::from_str(text)?;
        c.validate()?;
        Ok(c)
    }

    /// Serialize to TOML.
    pub fn to_toml_string(&self) -> Result<String, PhaseError> {
        Ok(toml::to_string(self)?)
    }

    /// Check every part.
    pub fn validate(&self) -> Result<(), PhaseError> {
        self.walker.validate()?;
        self.hip_torque.validate()?;
        self.sim.validate()?;
        // The energy scale M g l (ledger, stop energy, specific resistance) divides by gravity.
        if self.walker.gravity <= 0.0 {
            return Err(PhaseError::invalid(
                "walker.gravity",
                self.walker.gravity,
                "must be positive: a walker needs gravity (the energy scale is M g l)",
            ));
        }
        if self.walker.knee.rest_angle != 0.0 {
            return Err(PhaseError::invalid(
                "walker.knee.rest_angle",
                self.walker.knee.rest_angle,
                "must be 0: the stance leg is straight, and the leg swap maps the locked swing \
                 leg onto it",
            ));
        }
        let point = self.walker.topology.feet == FeetKind::Point;
        if let (true, Some(pad)) = (point, &self.sim.heel_pad) {
            return Err(PhaseError::invalid(
                "sim.heel_pad.stiffness",
                pad.stiffness,
                "a heel pad needs flat feet (point feet have no heel)",
            ));
        }
        let ok = match self.start.trailing {
            ContactKind::Air => true,
            ContactKind::Toe | ContactKind::Flat => !point,
            _ => false,
        };
        if !ok {
            return Err(StartError::NotATrailingContact {
                trailing: self.start.trailing,
            }
            .into());
        }
        if let Some((i, v)) = self
            .start
            .z
            .iter()
            .enumerate()
            .find(|(_, v)| !v.is_finite())
        {
            return Err(StartError::StartNotFinite {
                index: i,
                value: *v,
            }
            .into());
        }
        let max = crate::section::MAX_STATE_VALUE;
        if let Some((i, v)) = self.start.z.iter().enumerate().find(|(_, v)| v.abs() > max) {
            return Err(StartError::StartTooLarge {
                index: i,
                value: *v,
            }
            .into());
        }
        Ok(())
    }
}
