//! Walker parameters: Table I of the paper plus the choices of `MODEL.md` sections 1, 2 and 9.
//!
//! Masses are given as **fractions of the total mass** [`WalkerParams::total_mass`] (Table I
//! normalizes every mass by it); lengths are in **metres** (with the default leg length
//! `l = 1 m` they equal Table I's fractions of the leg length). Angles are in radians,
//! stiffness in N m/rad, damping in N m s/rad.
//!
//! # The total mass is a scale, not a sum
//! `total_mass` multiplies every fraction; the walker's actual mass is
//! [`WalkerParams::total_point_mass`], `M (m_h + m_b + 2 (m_t + m_s + m_f))` (0.9999 M with
//! Table I). A heavier foot (MODEL.md 6b, variant 2) is a larger `foot.mass` fraction: with
//! `foot.mass = 0.1` and the other fractions of Table I the walker weighs
//! `M (0.9999 + 2 (0.1 - 0.0355)) = 1.1289 M`, every other body keeping its mass in kg. To
//! keep the total at `M` instead, lower the other fractions so that they sum to 1 with the
//! feet. The foot's own rotational inertia [`Foot::inertia`] is in kg m^2 (not a fraction).

use serde::{Deserialize, Serialize};

use crate::error::ModelError;

/// Foot geometry of the walker's topology.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FeetKind {
    /// Flat feet with a heel behind and a toe ahead of the ankle (paper, Fig. 1).
    Flat,
    /// Point feet: the ankle is the contact point (compass gait, MODEL.md 9).
    Point,
}

/// Upper body of the walker's topology.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BodyKind {
    /// An upper body kept midway between the legs by a bisecting coupling
    /// `theta3 = (theta1 + theta2) / 2` (paper, section 2.1, after Wisse et al. 2004).
    Bisecting,
    /// No upper body (the coordinate `theta3` is absent).
    None,
}

/// Topology options: which bodies and joints exist. The coordinate vector follows from them
/// (see [`crate::Coordinates`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Topology {
    /// Swing-leg knee present (`theta2s` is a coordinate). The stance leg's knee is always
    /// locked (paper, section 2.1). Default `true`.
    pub knees: bool,
    /// Foot geometry. Default [`FeetKind::Flat`].
    pub feet: FeetKind,
    /// Upper body. Default [`BodyKind::Bisecting`].
    pub upper_body: BodyKind,
}

impl Default for Topology {
    fn default() -> Self {
        Topology {
            knees: true,
            feet: FeetKind::Flat,
            upper_body: BodyKind::Bisecting,
        }
    }
}

/// A leg segment (thigh or shank) carrying one point mass.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Segment {
    /// Point mass, fraction of the total mass (Table I).
    pub mass: f64,
    /// Segment length, m (Table I, times the leg length).
    pub length: f64,
    /// Distance from the segment's proximal joint (hip for the thigh, knee for the shank) to its
    /// point mass, m (Table I). Must lie on the segment: `0 <= com <= length`.
    pub com: f64,
}

/// The upper body: a point mass on a stick above the hip.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Body {
    /// Point mass, fraction of the total mass (Table I: 0.355).
    pub mass: f64,
    /// Stick length, m (Table I: 0.75).
    pub length: f64,
    /// Hip-to-CoM distance, m (Table I: 0.375); `0 <= com <= length`.
    pub com: f64,
}

/// A foot: a point mass on the sole line, with the ankle on the sole (paper, eq. 5).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Foot {
    /// Point mass, fraction of the total mass (Table I: 0.0355). With point feet it sits at
    /// the ankle and may be zero (no foot mass).
    pub mass: f64,
    /// Heel distance behind the ankle, m. **\[choice\]** 0.10 (MODEL.md 2: the split that makes
    /// the foot CoM the midpoint of the foot).
    pub heel: f64,
    /// Toe distance ahead of the ankle, m. **\[choice\]** 0.15 (MODEL.md 2).
    pub toe: f64,
    /// Foot length `l_f = heel + toe`, m (Table I: 0.25); checked against `heel + toe`.
    pub length: f64,
    /// Signed distance of the foot CoM ahead of the ankle along the sole, m (Table I: 0.025);
    /// must lie on the foot: `-heel <= com <= toe`.
    pub com: f64,
    /// Rotational inertia of the foot about its CoM, kg m^2 (absolute, not a fraction of `M`):
    /// MODEL.md 6b, variant 2. Default 0, the paper's point-mass foot (MODEL.md 2). It adds
    /// `inertia * dtheta_f^2 / 2` to the kinetic energy and `inertia` to the mass matrix's
    /// diagonal entry of the foot angle, so it enters every KKT and impact solve, the energy
    /// ledger and the angular momentum. Flat feet only (a point foot has no angle): at most
    /// [`MAX_FOOT_INERTIA`].
    #[serde(default)]
    pub inertia: f64,
}

/// Knee joint of the swing leg (leg 2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Knee {
    /// Torsional stiffness, N m/rad. **\[choice\]** 0.1 (MODEL.md 2; the paper: "very low").
    pub stiffness: f64,
    /// Viscous damping, N m s/rad. Default 0 (the paper has none; MODEL.md 2).
    pub damping: f64,
    /// Rest angle `kappa0` of the knee spring `-k (kappa - kappa0)`, rad, with the knee angle
    /// `kappa = theta2s - theta2`. Default 0 (straight leg, MODEL.md 8); a simulation
    /// (`contact-phases`) requires 0. The knee's stop and lock are at [`Knee::lock_angle`].
    pub rest_angle: f64,
    /// The knee-lock angle `kappa_lock`, rad (MODEL.md 6b, variant 4): the angle of the swing
    /// knee's stop and of its lock (`knee2.lock` is `kappa - kappa_lock = 0`; the knee-lock
    /// impact C happens when a free knee rises through it), and so the angle at which the rigid
    /// stance leg is bent: leg 1's shank is at `theta1 + kappa_lock` (`theta1` is its thigh).
    /// Default 0, the straight leg of MODEL.md 4. The paper locks the knee "at a relatively
    /// small angle to the thigh": a flexed knee is negative (the shank behind the thigh);
    /// it must lie in `[-MAX_LOCK_ANGLE, 0]` (a lock beyond straight would be a
    /// hyperextended knee). Knees only.
    #[serde(default)]
    pub lock_angle: f64,
}

/// Ankle springs (Fig. 9b, MODEL.md 4). The spring law itself lives in `contact-phases`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ankle {
    /// Stiffness before mid-stance and after heel-off, N m/rad (paper section 3.4, `K_a`).
    pub k_a: f64,
    /// Stiffness after mid-stance while the foot is flat, N m/rad (paper section 3.4, `K_b`).
    pub k_b: f64,
    /// Viscous damping, N m s/rad. Default 0 (MODEL.md 2).
    pub damping: f64,
}

/// All parameters of a planar point-mass walker.
///
/// `Default` is the paper's seven-link walker (Table I) with MODEL.md's choices and the gait-2
/// ankle stiffness (`K_a = 50`, `K_b = 90`). See [`WalkerParams::compass_gait`] for the
/// reference walker of MODEL.md 9.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WalkerParams {
    /// Total mass `M`, kg. Every body mass is a fraction of it. **\[choice\]** 10 kg (MODEL.md 1).
    pub total_mass: f64,
    /// Leg length `l`, hip to ankle, m (Table I: 1). Must equal `thigh.length + shank.length`.
    pub leg_length: f64,
    /// Gravitational acceleration, m/s^2 (Table I: 9.8).
    pub gravity: f64,
    /// Ground slope `gamma`, rad, downhill in +x; gravity in the ground frame is
    /// `g (sin gamma, -cos gamma)` (MODEL.md 1). Default 0 (level ground, as the paper).
    pub slope: f64,
    /// Hip point mass, fraction of the total mass (Table I: 0.2663).
    pub hip_mass: f64,
    /// Which bodies and joints exist.
    pub topology: Topology,
    /// Upper body (ignored when `topology.upper_body` is `none`).
    pub body: Body,
    /// Thigh of each leg (Table I).
    pub thigh: Segment,
    /// Shank of each leg (Table I).
    pub shank: Segment,
    /// Foot of each leg (Table I and MODEL.md 2).
    pub foot: Foot,
    /// Knee joint of the swing leg.
    pub knee: Knee,
    /// Ankle springs.
    pub ankle: Ankle,
}

impl Default for WalkerParams {
    fn default() -> Self {
        WalkerParams::seven_link()
    }
}

/// Relative tolerance for the length identities `l_t + l_s = l` and `l_fh + l_ft = l_f`.
pub const LENGTH_IDENTITY_TOL: f64 = 1e-9;

impl WalkerParams {
    /// The paper's seven-link walker: Table I, `M = 10 kg`, `l = 1 m`, `g = 9.8`, level
    /// ground, foot split 0.10 / 0.15, knee stiffness 0.1 N m/rad, gait-2 ankle stiffness.
    pub fn seven_link() -> Self {
        WalkerParams {
            total_mass: 10.0,
            leg_length: 1.0,
            gravity: 9.8,
            slope: 0.0,
            hip_mass: 0.2663,
            topology: Topology::default(),
            body: Body {
                mass: 0.355,
                length: 0.75,
                com: 0.375,
            },
            thigh: Segment {
                mass: 0.1077,
                length: 0.55,
                com: 0.275,
            },
            shank: Segment {
                mass: 0.0461,
                length: 0.45,
                com: 0.225,
            },
            foot: Foot {
                mass: 0.0355,
                heel: 0.10,
                toe: 0.15,
                length: 0.25,
                com: 0.025,
                inertia: 0.0,
            },
            knee: Knee {
                stiffness: 0.1,
                damping: 0.0,
                rest_angle: 0.0,
                lock_angle: 0.0,
            },
            ankle: Ankle {
                k_a: 50.0,
                k_b: 90.0,
                damping: 0.0,
            },
        }
    }

    /// The compass gait of MODEL.md 9 (Goswami, Thuilot & Espiau 1998): no knees, point feet,
    /// no body; hip mass 10 kg, each leg 5 kg at 0.5 m from the hip, `l = 1 m`, `g = 9.81`,
    /// slope 0.0525 rad, no springs.
    ///
    /// Each leg's 5 kg is carried as two point masses of 2.5 kg (thigh and shank) that both sit
    /// at the knee, 0.5 m from the hip (`l_t = 0.5`, `c_t = 0.5`, `c_s = 0`): the same single
    /// point mass as the textbook model, in the seven-link machinery.
    pub fn compass_gait() -> Self {
        WalkerParams {
            total_mass: 20.0,
            leg_length: 1.0,
            gravity: 9.81,
            slope: 0.0525,
            hip_mass: 0.5,
            topology: Topology {
                knees: false,
                feet: FeetKind::Point,
                upper_body: BodyKind::None,
            },
            body: Body {
                mass: 0.0,
                length: 0.0,
                com: 0.0,
            },
            thigh: Segment {
                mass: 0.125,
                length: 0.5,
                com: 0.5,
            },
            shank: Segment {
                mass: 0.125,
                length: 0.5,
                com: 0.0,
            },
            foot: Foot {
                mass: 0.0,
                heel: 0.0,
                toe: 0.0,
                length: 0.0,
                com: 0.0,
                inertia: 0.0,
            },
            knee: Knee {
                stiffness: 0.0,
                damping: 0.0,
                rest_angle: 0.0,
                lock_angle: 0.0,
            },
            ankle: Ankle {
                k_a: 0.0,
                k_b: 0.0,
                damping: 0.0,
            },
        }
    }

    /// A preset by name: `seven-link` or `compass-gait`.
    pub fn preset(name: &str) -> Result<Self, ModelError> {
        match name {
            "seven-link" => Ok(Self::seven_link()),
            "compass-gait" => Ok(Self::compass_gait()),
            other => Err(ModelError::UnknownPreset {
                name: other.to_string(),
                known: PRESETS.join(", "),
            }),
        }
    }

    /// Parse TOML (unknown fields rejected) and validate.
    pub fn from_toml_str(text: &str) -> Result<Self, ModelError> {
        let p: WalkerParams = toml::from_str(text).map_err(|e| ModelError::Toml {
            message: e.to_string(),
        })?;
        p.validate()?;
        Ok(p)
    }

    /// Serialize to TOML; [`WalkerParams::from_toml_str`] reads it back to the same values.
    pub fn to_toml_string(&self) -> Result<String, ModelError> {
        toml::to_string(self).map_err(|e| ModelError::Toml {
            message: e.to_string(),
        })
    }

    /// Mass of a body in kg from its fraction.
    pub fn kg(&self, fraction: f64) -> f64 {
        fraction * self.total_mass
    }

    /// Mass of one leg's thigh and shank point masses, kg (Table I's `m_l`, derived).
    pub fn leg_mass(&self) -> f64 {
        self.kg(self.thigh.mass + self.shank.mass)
    }

    /// Distance from the hip to the CoM of one straight leg's thigh and shank masses, m.
    pub fn leg_com_from_hip(&self) -> f64 {
        let (mt, ms) = (self.thigh.mass, self.shank.mass);
        (mt * self.thigh.com + ms * (self.thigh.length + self.shank.com)) / (mt + ms)
    }

    /// Moment of inertia of one straight leg's thigh and shank point masses about the hip,
    /// kg m^2.
    pub fn leg_inertia_about_hip(&self) -> f64 {
        let rs = self.thigh.length + self.shank.com;
        self.kg(self.thigh.mass) * self.thigh.com.powi(2) + self.kg(self.shank.mass) * rs * rs
    }

    /// Sum of all point masses present in the topology, kg (Table I's fractions sum to
    /// 0.9999, used as given: MODEL.md 2): the walker's actual mass, which is `total_mass` only
    /// if the fractions sum to 1 (see the module docs for a heavier foot).
    pub fn total_point_mass(&self) -> f64 {
        let mut m = self.hip_mass + 2.0 * (self.thigh.mass + self.shank.mass + self.foot.mass);
        if self.topology.upper_body == BodyKind::Bisecting {
            m += self.body.mass;
        }
        self.kg(m)
    }

    /// Check every field; the error names the field and the reason.
    pub fn validate(&self) -> Result<(), ModelError> {
        let fields: [(&'static str, f64); 23] = [
            ("total_mass", self.total_mass),
            ("leg_length", self.leg_length),
            ("gravity", self.gravity),
            ("slope", self.slope),
            ("hip_mass", self.hip_mass),
            ("body.mass", self.body.mass),
            ("body.length", self.body.length),
            ("body.com", self.body.com),
            ("thigh.mass", self.thigh.mass),
            ("thigh.length", self.thigh.length),
            ("thigh.com", self.thigh.com),
            ("shank.mass", self.shank.mass),
            ("shank.length", self.shank.length),
            ("shank.com", self.shank.com),
            ("foot.mass", self.foot.mass),
            ("foot.heel", self.foot.heel),
            ("foot.toe", self.foot.toe),
            ("foot.length", self.foot.length),
            ("foot.com", self.foot.com),
            ("knee.stiffness", self.knee.stiffness),
            ("knee.rest_angle", self.knee.rest_angle),
            ("foot.inertia", self.foot.inertia),
            ("knee.lock_angle", self.knee.lock_angle),
        ];
        for (name, v) in fields {
            if !v.is_finite() {
                return Err(invalid(name, v, "is not finite"));
            }
        }
        for (name, v) in [
            ("knee.damping", self.knee.damping),
            ("ankle.k_a", self.ankle.k_a),
            ("ankle.k_b", self.ankle.k_b),
            ("ankle.damping", self.ankle.damping),
        ] {
            if !v.is_finite() {
                return Err(invalid(name, v, "is not finite"));
            }
            if v < 0.0 {
                return Err(invalid(name, v, "must not be negative"));
            }
        }
        // Far beyond any walker's springs, and a bound on how stiff the equations can get.
        for (name, v) in [
            ("knee.stiffness", self.knee.stiffness),
            ("knee.damping", self.knee.damping),
            ("ankle.k_a", self.ankle.k_a),
            ("ankle.k_b", self.ankle.k_b),
            ("ankle.damping", self.ankle.damping),
        ] {
            if v.abs() > MAX_SPRING {
                return Err(invalid(
                    name,
                    v,
                    &format!("must be at most {MAX_SPRING:e} (N m/rad, or N m s/rad)"),
                ));
            }
        }
        if self.knee.stiffness < 0.0 {
            return Err(invalid(
                "knee.stiffness",
                self.knee.stiffness,
                "must not be negative",
            ));
        }
        for (name, v) in [
            ("total_mass", self.total_mass),
            ("leg_length", self.leg_length),
            ("hip_mass", self.hip_mass),
            ("thigh.mass", self.thigh.mass),
            ("thigh.length", self.thigh.length),
            ("shank.mass", self.shank.mass),
            ("shank.length", self.shank.length),
        ] {
            if v <= 0.0 {
                return Err(invalid(name, v, "must be positive"));
            }
        }
        if self.gravity < 0.0 {
            return Err(invalid("gravity", self.gravity, "must not be negative"));
        }
        if self.slope.abs() >= std::f64::consts::FRAC_PI_2 {
            return Err(invalid(
                "slope",
                self.slope,
                "must lie strictly between -pi/2 and pi/2 rad (a wall is no ground)",
            ));
        }
        let l = self.thigh.length + self.shank.length;
        if (l - self.leg_length).abs() > LENGTH_IDENTITY_TOL * self.leg_length {
            return Err(invalid(
                "leg_length",
                self.leg_length,
                &format!("must equal thigh.length + shank.length = {l} (l = l_t + l_s, Table I)"),
            ));
        }
        check_on_segment("thigh.com", self.thigh.com, 0.0, self.thigh.length)?;
        check_on_segment("shank.com", self.shank.com, 0.0, self.shank.length)?;
        if self.thigh.com <= 0.0 {
            return Err(invalid(
                "thigh.com",
                self.thigh.com,
                "must be positive: a thigh mass at the hip leaves theta2 without inertia",
            ));
        }
        if self.topology.knees && self.shank.com <= 0.0 {
            return Err(invalid(
                "shank.com",
                self.shank.com,
                "must be positive with knees: a shank mass at the knee leaves theta2s without inertia",
            ));
        }
        if self.topology.upper_body == BodyKind::Bisecting {
            for (name, v) in [
                ("body.mass", self.body.mass),
                ("body.length", self.body.length),
            ] {
                if v <= 0.0 {
                    return Err(invalid(name, v, "must be positive with an upper body"));
                }
            }
            check_on_segment("body.com", self.body.com, 0.0, self.body.length)?;
            if self.body.com <= 0.0 {
                return Err(invalid(
                    "body.com",
                    self.body.com,
                    "must be positive: a body mass at the hip leaves theta3 without inertia",
                ));
            }
        }
        if !(0.0..=MAX_FOOT_INERTIA).contains(&self.foot.inertia) {
            return Err(invalid(
                "foot.inertia",
                self.foot.inertia,
                &format!("must lie in [0, {MAX_FOOT_INERTIA}] kg m^2"),
            ));
        }
        if self.topology.feet == FeetKind::Point && self.foot.inertia != 0.0 {
            return Err(invalid(
                "foot.inertia",
                self.foot.inertia,
                "must be 0 with point feet (a point foot has no angle to spin)",
            ));
        }
        if !(-MAX_LOCK_ANGLE..=0.0).contains(&self.knee.lock_angle) {
            return Err(invalid(
                "knee.lock_angle",
                self.knee.lock_angle,
                &format!(
                    "must lie in [-{MAX_LOCK_ANGLE}, 0] rad: flexed (negative) or straight, \
                     never hyperextended"
                ),
            ));
        }
        if !self.topology.knees && self.knee.lock_angle != 0.0 {
            return Err(invalid(
                "knee.lock_angle",
                self.knee.lock_angle,
                "must be 0 without knees",
            ));
        }
        match self.topology.feet {
            FeetKind::Flat => {
                for (name, v) in [
                    ("foot.mass", self.foot.mass),
                    ("foot.heel", self.foot.heel),
                    ("foot.toe", self.foot.toe),
                ] {
                    if v <= 0.0 {
                        return Err(invalid(name, v, "must be positive with flat feet"));
                    }
                }
                let lf = self.foot.heel + self.foot.toe;
                if (lf - self.foot.length).abs() > LENGTH_IDENTITY_TOL * self.foot.length.abs() {
                    return Err(invalid(
                        "foot.length",
                        self.foot.length,
                        &format!("must equal foot.heel + foot.toe = {lf} (l_f = l_fh + l_ft)"),
                    ));
                }
                check_on_segment("foot.com", self.foot.com, -self.foot.heel, self.foot.toe)?;
                if self.foot.com == 0.0 {
                    return Err(invalid(
                        "foot.com",
                        self.foot.com,
                        "must not be 0 with flat feet: a foot mass at the ankle leaves the foot angle without inertia",
                    ));
                }
            }
            FeetKind::Point => {
                if self.foot.mass < 0.0 {
                    return Err(invalid("foot.mass", self.foot.mass, "must not be negative"));
                }
            }
        }
        Ok(())
    }
}

/// The largest spring stiffness (N m/rad) or damping (N m s/rad) of knees and ankles.
pub const MAX_SPRING: f64 = 1e7;

/// The largest foot inertia about its CoM, kg m^2 ([`Foot::inertia`]): a solid 10 kg slab of
/// 1 m, far beyond any foot.
pub const MAX_FOOT_INERTIA: f64 = 1.0;

/// The largest knee flexion of the lock, rad ([`Knee::lock_angle`]): about 29 degrees, beyond
/// "a relatively small angle to the thigh".
pub const MAX_LOCK_ANGLE: f64 = 0.5;

/// The names accepted by [`WalkerParams::preset`].
pub const PRESETS: [&str; 2] = ["seven-link", "compass-gait"];

fn invalid(field: &'static str, value: f64, reason: &str) -> ModelError {
    ModelError::InvalidParameter {
        field,
        value,
        reason: reason.to_string(),
    }
}

fn check_on_segment(field: &'static str, v: f64, lo: f64, hi: f64) -> Result<(), ModelError> {
    if v < lo || v > hi {
        return Err(invalid(
            field,
            v,
            &format!("the centre of mass must lie on its segment, in [{lo}, {hi}]"),
        ));
    }
    Ok(())
}
