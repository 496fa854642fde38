//! The kinds of a step's discrete events ([`crate::EventRecord`]), typed; shown and read back
//! exactly as `biped simulate` prints them (`Display`, `FromStr`, serde as the text).

use std::fmt;
use std::str::FromStr;

use biped_model::{Leg, Point};

/// What happened at an event of a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum EventKind {
    /// `start: force check`: the force check at the start of a step released constraints.
    StartForceCheck,
    /// `release heel1`: a contact point's normal force fell to 0 and it left the ground.
    Release(Point),
    /// `knee-release`: the knee stop's reaction fell to 0 (phase B begins).
    KneeRelease,
    /// `knee-lock`: the knee-lock impact C.
    KneeLock,
    /// `touchdown heel2`: a point touched down with an impact (not a foot-strike).
    Touchdown(Point),
    /// `touchdown heel2 (released again: no impact)`: the impulse rule released the arriving
    /// contact again, a graze.
    Graze(Point),
    /// `scuff toe2 (not ahead of the stance ankle)`: the swing foot came down not ahead of the
    /// stance ankle, disarmed.
    Scuff(Point),
    /// `foot-strike toe2`: the swing foot became flat (or its point came down): the step ends.
    FootStrike(Point),
    /// `arm`: the swing ankle passed the stance ankle; the swing foot may strike.
    Arm,
    /// `ankle-mode2 foot1`: a flat foot's ankle law switched to mode 2 (stiff).
    AnkleStiff(Leg),
    /// `pad-contact heel2`: the swing heel reached the ground on its compliant pad
    /// (`sim.heel_pad`, MODEL.md 6b variant 5): the pad phase begins. Its end is either the
    /// rigid contact taking over (`touchdown heel2`, labelled F or G) or `pad-left`.
    PadContact(Point),
    /// `pad-left heel2`: the heel left its pad before settling (a bounce): in the air again.
    PadLeft(Point),
}

impl EventKind {
    /// Whether the event changes the constraint set: a release, the knee leaving its stop or
    /// locking, a touchdown with an impact, the foot-strike, the start's force check (the
    /// events an imposed phase sequence's transitions stand for). Grazes, scuffs, arming and
    /// ankle-mode switches do not.
    pub fn changes_constraints(&self) -> bool {
        matches!(
            self,
            EventKind::StartForceCheck
                | EventKind::Release(_)
                | EventKind::KneeRelease
                | EventKind::KneeLock
                | EventKind::Touchdown(_)
                | EventKind::FootStrike(_)
        )
    }
}

const GRAZE: &str = " (released again: no impact)";
const SCUFF: &str = " (not ahead of the stance ankle)";

impl fmt::Display for EventKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let text = match self {
            EventKind::StartForceCheck => "start: force check".to_string(),
            EventKind::Release(p) => format!("release {}", p.name()),
            EventKind::KneeRelease => "knee-release".to_string(),
            EventKind::KneeLock => "knee-lock".to_string(),
            EventKind::Touchdown(p) => format!("touchdown {}", p.name()),
            EventKind::Graze(p) => format!("touchdown {}{GRAZE}", p.name()),
            EventKind::Scuff(p) => format!("scuff {}{SCUFF}", p.name()),
            EventKind::FootStrike(p) => format!("foot-strike {}", p.name()),
            EventKind::Arm => "arm".to_string(),
            EventKind::AnkleStiff(leg) => format!("ankle-mode2 foot{}", leg.number()),
            EventKind::PadContact(p) => format!("pad-contact {}", p.name()),
            EventKind::PadLeft(p) => format!("pad-left {}", p.name()),
        };
        f.pad(&text)
    }
}

/// Compares the text (`record.kind == "arm"`), as `simulate` prints it.
impl PartialEq<&str> for EventKind {
    fn eq(&self, other: &&str) -> bool {
        other.parse::<EventKind>().is_ok_and(|k| k == *self)
    }
}

/// A text that is not an event kind `biped simulate` prints.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("event kind `{text}`: not one of `release P`, `touchdown P`, `foot-strike P`, `scuff P ..`, `knee-release`, `knee-lock`, `arm`, `ankle-mode2 footN`, `start: force check`, `pad-contact P`, `pad-left P`")]
pub struct EventKindError {
    /// The text given.
    pub text: String,
}

/// The ground-contact points an event can name: heels, toes and point feet of both legs.
fn contact_point(name: &str) -> Option<Point> {
    [Leg::One, Leg::Two]
        .into_iter()
        .flat_map(|l| [Point::Heel(l), Point::Toe(l), Point::Foot(l)])
        .find(|p| p.name() == name)
}

/// An event kind that names a point.
type PointEvent = fn(Point) -> EventKind;

impl FromStr for EventKind {
    type Err = EventKindError;

    fn from_str(s: &str) -> Result<Self, EventKindError> {
        let fixed = match s {
            "start: force check" => Some(EventKind::StartForceCheck),
            "knee-release" => Some(EventKind::KneeRelease),
            "knee-lock" => Some(EventKind::KneeLock),
            "arm" => Some(EventKind::Arm),
            "ankle-mode2 foot1" => Some(EventKind::AnkleStiff(Leg::One)),
            "ankle-mode2 foot2" => Some(EventKind::AnkleStiff(Leg::Two)),
            _ => None,
        };
        if let Some(k) = fixed {
            return Ok(k);
        }
        let with_point: [(&str, &str, PointEvent); 7] = [
            ("pad-contact ", "", EventKind::PadContact),
            ("pad-left ", "", EventKind::PadLeft),
            ("touchdown ", GRAZE, EventKind::Graze),
            ("scuff ", SCUFF, EventKind::Scuff),
            ("release ", "", EventKind::Release),
            ("touchdown ", "", EventKind::Touchdown),
            ("foot-strike ", "", EventKind::FootStrike),
        ];
        for (prefix, suffix, make) in with_point {
            if let Some(p) = s
                .strip_prefix(prefix)
                .and_then(|r| r.strip_suffix(suffix))
                .and_then(contact_point)
            {
                return Ok(make(p));
            }
        }
        Err(EventKindError {
            text: s.to_string(),
        })
    }
}

serde_as_text!(EventKind);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_kind_reads_back_what_it_shows() {
        let mut all = vec![
            EventKind::StartForceCheck,
            EventKind::KneeRelease,
            EventKind::KneeLock,
            EventKind::Arm,
            EventKind::AnkleStiff(Leg::One),
            EventKind::AnkleStiff(Leg::Two),
        ];
        for leg in [Leg::One, Leg::Two] {
            for p in [Point::Heel(leg), Point::Toe(leg), Point::Foot(leg)] {
                all.extend([
                    EventKind::Release(p),
                    EventKind::Touchdown(p),
                    EventKind::Graze(p),
                    EventKind::Scuff(p),
                    EventKind::FootStrike(p),
                    EventKind::PadContact(p),
                    EventKind::PadLeft(p),
                ]);
            }
        }
        for k in all {
            let text = k.to_string();
            assert_eq!(text.parse::<EventKind>(), Ok(k), "{text}");
        }
        assert_eq!(
            EventKind::Graze(Point::Heel(Leg::Two)).to_string(),
            "touchdown heel2 (released again: no impact)"
        );
        assert_eq!(
            EventKind::Scuff(Point::Toe(Leg::Two)).to_string(),
            "scuff toe2 (not ahead of the stance ankle)"
        );
        assert_eq!(
            EventKind::AnkleStiff(Leg::One).to_string(),
            "ankle-mode2 foot1"
        );
        assert_eq!(format!("{:<10}|", EventKind::Arm), "arm       |");
        assert!("touchdown hip".parse::<EventKind>().is_err());
        assert!("arm ".parse::<EventKind>().is_err());
    }
}
