//! Phase labels as typed values: the paper's letters `A`..`M` (paper section 3.2, Fig. 5;
//! MODEL.md 6, the table of phases and impacts) and the descriptive labels of the
//! configurations and touchdowns the paper does not name. Each label is shown ([`Display`])
//! exactly as `biped simulate` prints it and read back ([`FromStr`]) from that text, so that a
//! printed sequence can be passed back verbatim.
//!
//! ```
//! use contact_phases::label::{PaperLabel, PhaseLabel};
//! use contact_phases::{ContactKind, KneeState};
//!
//! let rocking: PhaseLabel = "*[Heel,Air,stop]".parse()?;
//! assert_eq!(
//!     rocking,
//!     PhaseLabel::Unlabelled {
//!         near: None,
//!         contacts: [ContactKind::Heel, ContactKind::Air],
//!         knee: Some(KneeState::Stop),
//!     }
//! );
//! assert_eq!(rocking.to_string(), "*[Heel,Air,stop]");
//! assert_eq!("F".parse::<PhaseLabel>()?, PhaseLabel::Paper(PaperLabel::F));
//! assert!("Q".parse::<PhaseLabel>().is_err());
//! # Ok::<(), contact_phases::label::LabelError>(())
//! ```
//!
//! [`Display`]: std::fmt::Display
//! [`FromStr`]: std::str::FromStr

use std::fmt;
use std::str::FromStr;

use biped_model::{Leg, Point};

use crate::hybrid::{ContactKind, KneeState};

/// The paper's labels: continuous phases `A B D E H I J` and impacts `C F G K L M`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[allow(missing_docs)] // the letters are the paper's names
pub enum PaperLabel {
    A,
    B,
    C,
    D,
    E,
    F,
    G,
    H,
    I,
    J,
    K,
    L,
    M,
}

impl PaperLabel {
    /// Every label, in alphabetical order.
    pub const ALL: [PaperLabel; 13] = [
        PaperLabel::A,
        PaperLabel::B,
        PaperLabel::C,
        PaperLabel::D,
        PaperLabel::E,
        PaperLabel::F,
        PaperLabel::G,
        PaperLabel::H,
        PaperLabel::I,
        PaperLabel::J,
        PaperLabel::K,
        PaperLabel::L,
        PaperLabel::M,
    ];

    /// The letter.
    pub fn letter(self) -> char {
        (b'A' + self as u8) as char
    }

    /// The label of a letter `A`..`M`.
    pub fn from_letter(c: char) -> Option<PaperLabel> {
        PaperLabel::ALL.into_iter().find(|l| l.letter() == c)
    }

    /// Whether the label names an impact (`C F G K L M`) rather than a continuous phase.
    pub fn is_impact(self) -> bool {
        use PaperLabel::*;
        matches!(self, C | F | G | K | L | M)
    }
}

/// A label of a step's phase sequence.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PhaseLabel {
    /// One of the paper's labels.
    Paper(PaperLabel),
    /// A continuous configuration the paper does not name, shown `E*[Toe,Air,free]`: the
    /// paper label of the same feet with the other knee state, if there is one (`near`), then
    /// the stance and swing feet's contacts and the swing knee (`None` for a walker without
    /// knees, shown `none`).
    Unlabelled {
        /// The paper label of these contacts with the knee latched (or unlatched) instead.
        near: Option<PaperLabel>,
        /// Contacts of the stance foot (leg 1) and the swing foot (leg 2).
        contacts: [ContactKind; 2],
        /// The swing knee, `None` without knees.
        knee: Option<KneeState>,
    },
    /// A touchdown impact the paper does not name, shown `*touchdown(toe1)`.
    Touchdown(Point),
}

/// A label that is not one `biped simulate` prints.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("phase label `{label}`: {reason}")]
pub struct LabelError {
    /// The text given.
    pub label: String,
    /// Why it is not a label.
    pub reason: &'static str,
}

impl PhaseLabel {
    /// The paper label, if this is one.
    pub fn paper(&self) -> Option<PaperLabel> {
        match self {
            PhaseLabel::Paper(p) => Some(*p),
            _ => None,
        }
    }
}

impl From<PaperLabel> for PhaseLabel {
    fn from(p: PaperLabel) -> Self {
        PhaseLabel::Paper(p)
    }
}

impl fmt::Display for PaperLabel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.letter())
    }
}

impl fmt::Display for PhaseLabel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PhaseLabel::Paper(p) => write!(f, "{p}"),
            PhaseLabel::Unlabelled {
                near,
                contacts: [k1, k2],
                knee,
            } => {
                if let Some(n) = near {
                    write!(f, "{n}")?;
                }
                let knee = knee.map_or("none", KneeState::name);
                write!(f, "*[{},{},{knee}]", k1.name(), k2.name())
            }
            PhaseLabel::Touchdown(p) => write!(f, "*touchdown({})", p.name()),
        }
    }
}

fn contact_kind(name: &str) -> Option<ContactKind> {
    [
        ContactKind::Flat,
        ContactKind::Heel,
        ContactKind::Toe,
        ContactKind::Point,
        ContactKind::Air,
    ]
    .into_iter()
    .find(|k| k.name() == name)
}

fn knee_state(name: &str) -> Option<Option<KneeState>> {
    match name {
        "none" => Some(None),
        _ => [KneeState::Stop, KneeState::Free, KneeState::Latched]
            .into_iter()
            .find(|k| k.name() == name)
            .map(Some),
    }
}

/// The ground-contact points a touchdown can name: heels, toes and point feet of both legs.
fn contact_point(name: &str) -> Option<Point> {
    [Leg::One, Leg::Two]
        .into_iter()
        .flat_map(|l| [Point::Heel(l), Point::Toe(l), Point::Foot(l)])
        .find(|p| p.name() == name)
}

impl FromStr for PhaseLabel {
    type Err = LabelError;

    fn from_str(s: &str) -> Result<Self, LabelError> {
        let err = |reason| LabelError {
            label: s.to_string(),
            reason,
        };
        let mut chars = s.chars();
        if let (Some(c), None) = (chars.next(), chars.next()) {
            return PaperLabel::from_letter(c)
                .map(PhaseLabel::Paper)
                .ok_or_else(|| err("not a paper label (A..M)"));
        }
        if let Some(point) = s
            .strip_prefix("*touchdown(")
            .and_then(|r| r.strip_suffix(')'))
        {
            return contact_point(point)
                .map(PhaseLabel::Touchdown)
                .ok_or_else(|| err("not a contact point (heel1, toe2, foot1, ...)"));
        }
        let (near, rest) = match s.split_once('*') {
            Some((n, rest)) => (n, rest),
            None => {
                return Err(err(
                    "expected a paper label A..M, X*[S,W,knee] or *touchdown(P)",
                ))
            }
        };
        let near = match near {
            "" => None,
            n => {
                let mut c = n.chars();
                match (c.next(), c.next()) {
                    (Some(l), None) => PaperLabel::from_letter(l),
                    _ => None,
                }
                .ok_or_else(|| err("the label before `*` must be a paper label A..M"))?
                .into()
            }
        };
        let inner = rest
            .strip_prefix('[')
            .and_then(|r| r.strip_suffix(']'))
            .ok_or_else(|| err("expected [stance,swing,knee] after `*`"))?;
        let parts: Vec<&str> = inner.split(',').collect();
        let [k1, k2, knee] = parts.as_slice() else {
            return Err(err("expected three fields: [stance,swing,knee]"));
        };
        let k1 = contact_kind(k1)
            .ok_or_else(|| err("unknown stance contact (Flat, Heel, Toe, Point, Air)"))?;
        let k2 = contact_kind(k2)
            .ok_or_else(|| err("unknown swing contact (Flat, Heel, Toe, Point, Air)"))?;
        let knee = knee_state(knee)
            .ok_or_else(|| err("unknown knee state (stop, free, latched, none)"))?;
        Ok(PhaseLabel::Unlabelled {
            near,
            contacts: [k1, k2],
            knee,
        })
    }
}

serde_as_text!(PhaseLabel);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_label_reads_back_what_it_shows() {
        let mut labels: Vec<PhaseLabel> = PaperLabel::ALL.map(PhaseLabel::Paper).to_vec();
        let kinds = [
            ContactKind::Flat,
            ContactKind::Heel,
            ContactKind::Toe,
            ContactKind::Point,
            ContactKind::Air,
        ];
        for near in [None, Some(PaperLabel::E)] {
            for k1 in kinds {
                for k2 in kinds {
                    for knee in [None, Some(KneeState::Stop), Some(KneeState::Free)] {
                        labels.push(PhaseLabel::Unlabelled {
                            near,
                            contacts: [k1, k2],
                            knee,
                        });
                    }
                }
            }
        }
        for leg in [Leg::One, Leg::Two] {
            for p in [Point::Heel(leg), Point::Toe(leg), Point::Foot(leg)] {
                labels.push(PhaseLabel::Touchdown(p));
            }
        }
        for l in labels {
            let text = l.to_string();
            assert_eq!(text.parse::<PhaseLabel>(), Ok(l), "{text}");
        }
        assert_eq!(
            PhaseLabel::Touchdown(Point::Toe(Leg::One)).to_string(),
            "*touchdown(toe1)"
        );
    }

    #[test]
    fn what_is_not_a_label_is_refused_by_name() {
        for bad in [
            "",
            "Q",
            "a",
            "AB",
            "*[Heel,Air]",
            "*[Heel,Air,bent]",
            "Z*[Toe,Air,free]",
            "*touchdown(hip)",
        ] {
            let e = bad.parse::<PhaseLabel>().unwrap_err();
            assert_eq!(e.label, bad);
        }
    }
}
