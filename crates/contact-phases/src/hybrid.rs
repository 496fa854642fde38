//! The discrete part of the walker's state: each foot's ground contact, the swing knee, the
//! ankle-spring modes; the constraint set they imply; the ankle-spring law; phase labels.
//!
//! Sources: paper sections 3.1-3.4 and Fig. 9(b); `MODEL.md` sections 4 and 6.

use biped_model::{Constraint, ConstraintSet, FeetKind, Leg, ModelError, Point, Walker};
use serde::{Deserialize, Serialize};

use crate::label::{PaperLabel, PhaseLabel};

/// Ground contact of one foot (MODEL.md 6). Anchors are the ground points, m.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum FootContact {
    /// The whole sole on the ground: heel fixed in x and y, toe at height 0 (3 rows).
    Flat {
        /// Where the heel is held.
        heel: [f64; 2],
    },
    /// Rotating about the heel (2 rows).
    Heel {
        /// Where the heel is held.
        at: [f64; 2],
    },
    /// Rotating about the toe (2 rows).
    Toe {
        /// Where the toe is held.
        at: [f64; 2],
    },
    /// A point foot on the ground (2 rows).
    Point {
        /// Where the foot is held.
        at: [f64; 2],
    },
    /// No ground contact: the foot is locked perpendicular to its shank (1 row; none for
    /// point feet). MODEL.md 4, item 4.
    Air,
}

/// The kind of a [`FootContact`], without anchors.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ContactKind {
    /// Whole sole.
    Flat,
    /// Heel only.
    Heel,
    /// Toe only.
    Toe,
    /// Point foot on the ground.
    Point,
    /// In the air.
    Air,
}

impl ContactKind {
    /// `Flat`, `Heel`, `Toe`, `Point`, `Air`.
    pub fn name(self) -> &'static str {
        match self {
            ContactKind::Flat => "Flat",
            ContactKind::Heel => "Heel",
            ContactKind::Toe => "Toe",
            ContactKind::Point => "Point",
            ContactKind::Air => "Air",
        }
    }
}

impl FootContact {
    /// The kind.
    pub fn kind(&self) -> ContactKind {
        match self {
            FootContact::Flat { .. } => ContactKind::Flat,
            FootContact::Heel { .. } => ContactKind::Heel,
            FootContact::Toe { .. } => ContactKind::Toe,
            FootContact::Point { .. } => ContactKind::Point,
            FootContact::Air => ContactKind::Air,
        }
    }
    /// Whether the foot touches the ground at all.
    pub fn on_ground(&self) -> bool {
        !matches!(self, FootContact::Air)
    }
}

/// Which point of a foot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FootPoint {
    /// The heel of a flat foot.
    Heel,
    /// The toe of a flat foot.
    Toe,
    /// A point foot.
    Point,
}

impl FootPoint {
    /// The walker point of this foot point on `leg`.
    pub fn point(self, leg: Leg) -> Point {
        match self {
            FootPoint::Heel => Point::Heel(leg),
            FootPoint::Toe => Point::Toe(leg),
            FootPoint::Point => Point::Foot(leg),
        }
    }
}

/// The swing knee (leg 2), MODEL.md 4 "Knee stop".
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum KneeState {
    /// On its straight-leg stop: a unilateral constraint, held while its reaction pushes into
    /// hyperextension (a non-positive torque on the shank).
    Stop,
    /// Flexed and free (phase B).
    Free,
    /// Latched by the knee-lock impact C: bilateral until the next foot-strike.
    Latched,
}

impl KneeState {
    /// `stop`, `free`, `latched`.
    pub fn name(self) -> &'static str {
        match self {
            KneeState::Stop => "stop",
            KneeState::Free => "free",
            KneeState::Latched => "latched",
        }
    }
}

/// The ankle-spring mode of one foot (Fig. 9b, MODEL.md 4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "mode", rename_all = "kebab-case")]
pub enum AnkleMode {
    /// Foot in the air, locked to its shank; no spring torque.
    Locked,
    /// Mode 1, from touchdown: `tau = -K_a delta` (O->A toe-down, A->O foot-flat).
    Loading,
    /// Mode 2, after mid-stance while flat: `tau = -K_b delta` (O->B).
    Stiff,
    /// Mode 3, after heel-off: `tau = tau_off - K_a (delta - delta_off)` (B->C, parallel to A->O).
    HeelOff {
        /// Deflection at heel-off, rad.
        delta_off: f64,
        /// Torque at heel-off, N m.
        tau_off: f64,
    },
}

impl AnkleMode {
    /// The spring torque on the foot (reaction on the shank) at deflection `delta`, N m.
    pub fn torque(&self, delta: f64, k_a: f64, k_b: f64) -> f64 {
        match *self {
            AnkleMode::Locked => 0.0,
            AnkleMode::Loading => -k_a * delta,
            AnkleMode::Stiff => -k_b * delta,
            AnkleMode::HeelOff { delta_off, tau_off } => tau_off - k_a * (delta - delta_off),
        }
    }
    /// The slope `d tau / d delta` of [`AnkleMode::torque`], N m/rad: `-K_a` in modes 1 and
    /// 3, `-K_b` in mode 2, 0 locked (the law is affine in `delta` in every mode).
    pub fn slope(&self, k_a: f64, k_b: f64) -> f64 {
        match *self {
            AnkleMode::Locked => 0.0,
            AnkleMode::Loading | AnkleMode::HeelOff { .. } => -k_a,
            AnkleMode::Stiff => -k_b,
        }
    }
    /// Short name: `locked`, `1`, `2`, `3`.
    pub fn name(&self) -> &'static str {
        match self {
            AnkleMode::Locked => "locked",
            AnkleMode::Loading => "1",
            AnkleMode::Stiff => "2",
            AnkleMode::HeelOff { .. } => "3",
        }
    }
}

/// The whole discrete state. Leg 1 is the stance (trailing) leg, leg 2 the swing (leading) leg.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HybridState {
    /// Ground contact of each foot (index 0: leg 1).
    pub contact: [FootContact; 2],
    /// The swing knee (ignored without knees).
    pub knee: KneeState,
    /// Ankle-spring mode of each foot.
    pub ankle: [AnkleMode; 2],
    /// Whether the swing foot's touchdown guards are armed (its ankle has passed the stance
    /// ankle in this step).
    pub armed: bool,
}

impl HybridState {
    /// The constraint set of this discrete state (MODEL.md 6): body coupling (with a body), the
    /// knee lock while the knee is on its stop or latched (with knees), and each foot's rows.
    pub fn constraints(&self, walker: &Walker) -> Result<ConstraintSet, ModelError> {
        let mut list: Vec<Constraint> = Vec::with_capacity(8);
        let c = walker.coords();
        if c.theta3.is_some() {
            list.push(Constraint::BodyCoupling);
        }
        if c.theta2s.is_some() && self.knee != KneeState::Free {
            list.push(Constraint::KneeLock);
        }
        for leg in [Leg::One, Leg::Two] {
            push_foot(&mut list, walker, leg, self.contact[leg.index()]);
        }
        ConstraintSet::new(walker, &list)
    }

    /// The phase label of this configuration (MODEL.md 6 table), or a descriptive label for
    /// configurations the paper does not name, e.g. `E*[Toe,Air,free]` (the paper label with the
    /// same feet, if any, starred) or `*[Heel,Air,stop]`.
    pub fn label(&self, walker: &Walker) -> PhaseLabel {
        let k1 = self.contact[0].kind();
        let k2 = self.contact[1].kind();
        let knees = walker.coords().theta2s.is_some();
        let latched = !knees || self.knee == KneeState::Latched;
        let paper = |latched| paper_label(k1, k2, latched).and_then(PaperLabel::from_letter);
        match paper(latched) {
            Some(l) => PhaseLabel::Paper(l),
            None => PhaseLabel::Unlabelled {
                near: paper(!latched),
                contacts: [k1, k2],
                knee: knees.then_some(self.knee),
            },
        }
    }
}

/// The paper's label of a continuous phase, if it has one.
pub fn paper_label(k1: ContactKind, k2: ContactKind, latched: bool) -> Option<char> {
    use ContactKind::*;
    match (k1, k2, latched) {
        (Flat, Toe | Flat, false) => Some('A'),
        (Flat, Air, false) => Some('B'),
        (Flat, Air, true) => Some('D'),
        (Toe, Air, true) => Some('E'),
        (Flat, Heel, true) => Some('H'),
        (Toe, Heel, true) => Some('I'),
        (Air, Heel, true) => Some('J'),
        _ => None,
    }
}

fn push_foot(list: &mut Vec<Constraint>, walker: &Walker, leg: Leg, contact: FootContact) {
    match contact {
        FootContact::Flat { heel } => {
            list.push(Constraint::PointFixed {
                point: Point::Heel(leg),
                anchor: heel,
            });
            list.push(Constraint::PointHeight {
                point: Point::Toe(leg),
                height: heel[1],
            });
        }
        FootContact::Heel { at } => list.push(Constraint::PointFixed {
            point: Point::Heel(leg),
            anchor: at,
        }),
        FootContact::Toe { at } => list.push(Constraint::PointFixed {
            point: Point::Toe(leg),
            anchor: at,
        }),
        FootContact::Point { at } => list.push(Constraint::PointFixed {
            point: Point::Foot(leg),
            anchor: at,
        }),
        FootContact::Air => {
            if walker.params().topology.feet == FeetKind::Flat {
                list.push(Constraint::FootLocked(leg));
            }
        }
    }
}

/// The ground points of a foot in contact, with the names of their normal-force rows.
pub fn contact_points(contact: FootContact) -> &'static [FootPoint] {
    match contact {
        FootContact::Flat { .. } => &[FootPoint::Heel, FootPoint::Toe],
        FootContact::Heel { .. } => &[FootPoint::Heel],
        FootContact::Toe { .. } => &[FootPoint::Toe],
        FootContact::Point { .. } => &[FootPoint::Point],
        FootContact::Air => &[],
    }
}

/// Name of the normal-force row of a foot point (`heel1.normal`, ...).
pub fn normal_row(point: FootPoint, leg: Leg) -> String {
    format!("{}.normal", point.point(leg).name())
}

/// The contact left when `point` of a foot in `contact` leaves the ground, given the current
/// position of the foot's toe (a flat foot whose heel rises pivots on its toe).
pub fn release(contact: FootContact, point: FootPoint, toe: [f64; 2]) -> FootContact {
    match (contact, point) {
        (FootContact::Flat { heel }, FootPoint::Heel) => FootContact::Toe {
            at: [toe[0], heel[1]],
        },
        (FootContact::Flat { heel }, FootPoint::Toe) => FootContact::Heel { at: heel },
        _ => FootContact::Air,
    }
}

/// The contact made when `point` of a foot in `contact` touches the ground at `at`.
pub fn touch(contact: FootContact, point: FootPoint, at: [f64; 2], heel: [f64; 2]) -> FootContact {
    match (contact, point) {
        (FootContact::Air, FootPoint::Heel) => FootContact::Heel { at },
        (FootContact::Air, FootPoint::Toe) => FootContact::Toe { at },
        (FootContact::Air, FootPoint::Point) => FootContact::Point { at },
        (FootContact::Heel { at: h }, FootPoint::Toe) => FootContact::Flat { heel: h },
        (FootContact::Toe { .. }, FootPoint::Heel) => FootContact::Flat {
            heel: [heel[0], 0.0],
        },
        (other, _) => other,
    }
}
