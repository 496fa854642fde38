//! Imposed phase sequences: a step's sequence of labels, as `biped simulate` prints it,
//! turned into the contact set and knee state of every continuous phase and the event that
//! ends it (issue 12, item 1). A multiple-shooting solver imposes this sequence instead of
//! letting the contacts switch by the sign of their forces.
//!
//! The labels are those of [`PhaseLabel`]: paper letters (MODEL.md 6: `A B D E H I J` are
//! continuous phases, `C F G K L M` impacts) and the engine's descriptive labels
//! (`*[Heel,Air,stop]`, `E*[Toe,Air,free]`, `*touchdown(toe1)`). A printed label can stand for
//! more than one constraint set, because the label does not change when something it does not
//! show changes:
//! - `A` is a flat trailing foot with the leading foot on its toe *or flat* (just after the
//!   foot-strike K), so `K A B` hides the leading heel's release inside `A`;
//! - `A` and `B` have the swing knee "unlatched": on its stop or flexed. The knee leaves its
//!   stop (its reaction falls to zero) inside the phase right before the first label that
//!   needs it free: the knee lock `C`, or a label that shows the knee free
//!   (`E*[Toe,Air,free]`). Where the knee is shown (`*[Heel,Air,stop]`), its release is a
//!   visible change of label.
//!
//! [`SequenceSpec::parse`] resolves these by a search over the discrete states the engine can
//! reach, with the engine's own transition rules (MODEL.md 6):
//! - a continuous phase ends when a contact's normal force falls to zero (a flat foot
//!   releasing its heel rolls onto its toe, and the other way round; a foot on one point
//!   leaves the ground), or the knee's stop reaction does;
//! - an impact is the knee lock `C` (the knee must be free), or a touchdown of a point not in
//!   contact (eq. 15). Its post-impact contact set is imposed: the points the printed sequence
//!   shows released at that instant are the impact's releases, not decided by impulse signs.
//!   The force check right after an impact may let go of more, even the struck point (`E G E`).
//!   The swing foot arriving from the air latches a knee on its stop; arriving with the knee
//!   flexed is a shank release, a failure, and no sequence contains it;
//! - the touchdown that leaves the swing foot flat (a point foot: on the ground) is the
//!   foot-strike (`K L M`, or `*touchdown(..)` for a point foot). The legs swap there, the new
//!   swing knee goes onto its stop, and the step ends: a printed step ends with its
//!   foot-strike, and the state after the swap must be the one the step starts from.
//!
//! Among the expansions that match, the cheapest is taken: each event or impact costs the
//! square of the number of constraints it lets go (plus one for an impact), so one force
//! reaching zero at a time, the generic case, is preferred to several at once. The search
//! runs in a fixed order, so the result is deterministic.
//!
//! ```
//! use biped_model::{Leg, Walker};
//! use contact_phases::sequence::{SequenceSpec, Transition};
//! use contact_phases::{FootPoint, WalkerConfig};
//!
//! let walker = Walker::new(WalkerConfig::preset("gait1")?.walker)?;
//! let spec = SequenceSpec::parse("A B C D F H K", &walker)?;
//! // `A` is two constraint sets: the leading foot flat after K, then on its toe.
//! assert_eq!(spec.segments[0].label.to_string(), "A");
//! assert_eq!(spec.segments[1].label.to_string(), "A");
//! assert_eq!(spec.transitions[0], Transition::Release(vec![(Leg::Two, FootPoint::Heel).into()]));
//! assert_eq!(spec.text(), "A B C D F H K");
//! assert!(SequenceSpec::parse("A B C D F H", &walker).is_err()); // no foot-strike
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::fmt;

use biped_model::{FeetKind, Leg, Point, Walker};

use crate::event::EventKind;
use crate::hybrid::{
    release, touch, AnkleMode, ContactKind, FootContact, FootPoint, HybridState, KneeState,
};
use crate::impact::{impact_label, Unilateral};
use crate::label::{LabelError, PaperLabel, PhaseLabel};

/// The discrete shape of a continuous phase: each foot's contact kind (leg 1 the stance or
/// trailing leg) and the swing knee (`None` for a walker without knees).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Shape {
    /// Contact kind of leg 1's and leg 2's foot.
    pub contacts: [ContactKind; 2],
    /// The swing knee; `None` without knees.
    pub knee: Option<KneeState>,
}

impl Shape {
    /// The label the engine prints for this shape ([`HybridState::label`]).
    pub fn label(&self, walker: &Walker) -> PhaseLabel {
        self.hybrid().label(walker)
    }

    /// The shape of a hybrid state of `walker`.
    pub fn of(hybrid: &HybridState, walker: &Walker) -> Shape {
        Shape {
            contacts: hybrid.contact.map(|c| c.kind()),
            knee: walker.coords().theta2s.map(|_| hybrid.knee),
        }
    }

    /// A hybrid state of this shape: anchors at the origin, ankles locked, unarmed (the
    /// label and the constraint rows do not depend on them).
    pub fn hybrid(&self) -> HybridState {
        let contact = self.contacts.map(|k| match k {
            ContactKind::Flat => FootContact::Flat { heel: [0.0; 2] },
            ContactKind::Heel => FootContact::Heel { at: [0.0; 2] },
            ContactKind::Toe => FootContact::Toe { at: [0.0; 2] },
            ContactKind::Point => FootContact::Point { at: [0.0; 2] },
            ContactKind::Air => FootContact::Air,
        });
        HybridState {
            contact,
            knee: self.knee.unwrap_or(KneeState::Latched),
            ankle: [AnkleMode::Locked; 2],
            armed: false,
        }
    }

    /// The points of `leg`'s foot in contact.
    fn points(&self, leg: Leg) -> &'static [FootPoint] {
        match self.contacts[leg.index()] {
            ContactKind::Flat => &[FootPoint::Heel, FootPoint::Toe],
            ContactKind::Heel => &[FootPoint::Heel],
            ContactKind::Toe => &[FootPoint::Toe],
            ContactKind::Point => &[FootPoint::Point],
            ContactKind::Air => &[],
        }
    }

    /// This shape with `point` of `leg` released: the engine's rule ([`release`]; MODEL.md 6:
    /// a flat foot whose heel rises pivots on its toe, and the other way round; a foot on one
    /// point leaves the ground).
    fn released(mut self, leg: Leg, point: FootPoint) -> Shape {
        let i = leg.index();
        self.contacts[i] = release(self.hybrid().contact[i], point, [0.0; 2]).kind();
        self
    }

    /// This shape with `point` of `leg` touching down ([`touch`]), if it is not in contact.
    fn touched(mut self, leg: Leg, point: FootPoint) -> Option<Shape> {
        let i = leg.index();
        let old = self.hybrid().contact[i];
        let new = touch(old, point, [0.0; 2], [0.0; 2]).kind();
        if new == old.kind() {
            return None;
        }
        self.contacts[i] = new;
        Some(self)
    }

    /// The leg swap at foot-strike: contacts swap, the new swing knee goes onto its stop.
    fn swapped(self) -> Shape {
        Shape {
            contacts: [self.contacts[1], self.contacts[0]],
            knee: self.knee.map(|_| KneeState::Stop),
        }
    }
}

/// A constraint that lets go at an event or an impact.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Released {
    /// A foot point's contact.
    Point(Leg, FootPoint),
    /// The swing knee's stop.
    Knee,
}

impl From<Released> for Unilateral {
    /// The unilateral constraint that lets go.
    fn from(r: Released) -> Self {
        match r {
            Released::Point(leg, pt) => Unilateral::Contact(leg, pt),
            Released::Knee => Unilateral::Knee,
        }
    }
}

impl From<(Leg, FootPoint)> for Released {
    fn from((leg, point): (Leg, FootPoint)) -> Self {
        Released::Point(leg, point)
    }
}

impl fmt::Display for Released {
    /// The engine's names: `heel1`, `toe2`, `foot1`, `knee2`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Released::Point(leg, p) => write!(f, "{}", p.point(*leg).name()),
            Released::Knee => write!(f, "knee2"),
        }
    }
}

/// What ends a continuous phase and leads into the next.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Transition {
    /// Normal forces falling to zero (the first is the guard; any others let go at the same
    /// instant, as the engine's force check after a release lets them go). The knee's stop
    /// reaction is one of them when the knee leaves its stop.
    Release(Vec<Released>),
    /// An impact (eq. 15) with the post-impact contact set imposed.
    Impact(Impact),
    /// The swing heel (leg 2) reaching the ground on its compliant pad (`sim.heel_pad`,
    /// MODEL.md 6b variant 5): no impulse; the next segment is the pad phase, whose
    /// transition is the heel-strike it replaces, made once the heel has settled (the rigid
    /// contact's hand-over). Only [`SequenceSpec::with_heel_pad`] makes it.
    PadContact,
}

/// An impact of an imposed sequence.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Impact {
    /// Its label, as printed.
    pub label: PhaseLabel,
    /// What strikes.
    pub kind: ImpactKind,
    /// Constraints the impact lets go (imposed, not decided by impulse signs).
    pub released: Vec<Released>,
    /// Whether this is the step's foot-strike: the legs swap after it and the step ends.
    pub foot_strike: bool,
}

/// What strikes in an impact.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ImpactKind {
    /// The knee lock `C`: the swing knee reaches straight while free and latches.
    KneeLock,
    /// `point` of `leg`'s foot reaches the ground.
    Touchdown {
        /// The leg whose foot touches down.
        leg: Leg,
        /// The point that touches.
        point: FootPoint,
    },
}

/// A continuous phase of an imposed sequence.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Segment {
    /// Its label, as printed (several segments may share one printed label).
    pub label: PhaseLabel,
    /// Index of that label in the sequence text (0-based).
    pub item: usize,
    /// Its contact set and knee state.
    pub shape: Shape,
}

/// A step's imposed phase sequence: continuous segments, each ended by its transition.
/// `transitions[i]` leads from `segments[i]` to `segments[i + 1]`; the last transition is the
/// foot-strike, after which (legs swapped) the walker is in `start`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SequenceSpec {
    /// The shape at the section, just after the foot-strike and the swap.
    pub start: Shape,
    /// Constraints let go at the very start by the force check, before `segments[0]`.
    pub start_released: Vec<Released>,
    /// The continuous segments, in order.
    pub segments: Vec<Segment>,
    /// The transition ending each segment.
    pub transitions: Vec<Transition>,
}

/// Why a sequence cannot be imposed. Each names the offending label.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SequenceError {
    /// No label at all.
    #[error("the phase sequence is empty")]
    Empty,
    /// A word that is not a label.
    #[error("label {index} of the sequence: {source}")]
    Label {
        /// Its position (1-based).
        index: usize,
        /// Why it is not a label.
        source: LabelError,
    },
    /// The step does not end with a foot-strike.
    #[error(
        "the sequence must end with its foot-strike (K, L, M, or the touchdown that lands the \
         swing foot flat), not `{last}`"
    )]
    NoFootStrike {
        /// The last label given.
        last: String,
    },
    /// A label this walker cannot be in, or that cannot follow the labels before it.
    #[error("label {index} `{label}` of the sequence: {reason}")]
    Impossible {
        /// Its position (1-based).
        index: usize,
        /// The label.
        label: String,
        /// Why.
        reason: String,
    },
}

/// A node of the expansion search: the item being matched and the shape the walker is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
struct Node {
    item: usize,
    shape: Shape,
}

/// A search path: each node with the edge that reached it.
type Path = Vec<(Node, Edge)>;

/// How the search reached a node.
#[derive(Debug, Clone)]
enum Edge {
    /// The section start: shape after the swap, constraints let go at once.
    Start(Vec<Released>),
    /// A release inside the same printed label, or into the next continuous label.
    Release(Vec<Released>),
    /// An impact (the next item), landing in the continuous item after it.
    Impact(Impact),
}

impl SequenceSpec {
    /// Parse `text` (labels separated by white space, as `biped simulate` prints a step's
    /// sequence) and expand it for `walker`.
    pub fn parse(text: &str, walker: &Walker) -> Result<SequenceSpec, SequenceError> {
        let labels = text
            .split_whitespace()
            .enumerate()
            .map(|(i, w)| {
                w.parse::<PhaseLabel>()
                    .map_err(|source| SequenceError::Label {
                        index: i + 1,
                        source,
                    })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Self::expand(&labels, walker)
    }

    /// Expand a sequence of labels for `walker` (see the module docs).
    pub fn expand(labels: &[PhaseLabel], walker: &Walker) -> Result<SequenceSpec, SequenceError> {
        check_items(labels)?;
        let rules = Rules::of(walker);
        // A least-cost search over (item, shape) from every start shape, in a fixed order.
        let mut best: Option<(Path, usize, Shape)> = None;
        let mut furthest = 0usize;
        for start in rules.shapes() {
            match search(labels, walker, &rules, start, true) {
                Ok((path, cost)) => {
                    if best.as_ref().is_none_or(|(_, c, _)| cost < *c) {
                        best = Some((path, cost, start));
                    }
                }
                Err(reached) => furthest = furthest.max(reached),
            }
        }
        match best {
            Some((path, _, start)) => Ok(assemble(labels, path, start)),
            None => Err(unreachable_item(labels, furthest)),
        }
    }

    /// Expand a sequence that need not be periodic: one step from the section shape `start`
    /// (e.g. [`Shape::of`] a start state's hybrid part), ending in a foot-strike that may land
    /// anywhere. `start` is then the given shape, not the one the foot-strike leads to.
    pub fn expand_from(
        labels: &[PhaseLabel],
        walker: &Walker,
        start: Shape,
    ) -> Result<SequenceSpec, SequenceError> {
        check_items(labels)?;
        let rules = Rules::of(walker);
        match search(labels, walker, &rules, start, false) {
            Ok((path, _)) => Ok(assemble(labels, path, start)),
            Err(i) => Err(unreachable_item(labels, i)),
        }
    }

    /// The sequence as `biped simulate` prints it: one label per printed phase.
    pub fn text(&self) -> String {
        let mut out: Vec<String> = Vec::new();
        let mut last_item = usize::MAX;
        for (i, (seg, tr)) in self.segments.iter().zip(&self.transitions).enumerate() {
            // A pad phase is printed as the heel-strike it replaces, by its hand-over.
            if seg.item != last_item && !self.on_pad(i) {
                out.push(seg.label.to_string());
                last_item = seg.item;
            }
            if let Transition::Impact(imp) = tr {
                out.push(imp.label.to_string());
            }
        }
        out.join(" ")
    }

    /// The events of one step as the engine records them ([`crate::EventRecord::kind`]), in
    /// order: releases, the knee's release and lock, touchdowns, the foot-strike; the start's
    /// force check first when it lets something go. These are exactly the engine's events
    /// that change the constraint set ([`EventKind::changes_constraints`]).
    pub fn event_kinds(&self) -> Vec<EventKind> {
        let mut out = Vec::new();
        if !self.start_released.is_empty() {
            out.push(EventKind::StartForceCheck);
        }
        for tr in &self.transitions {
            out.push(match tr {
                Transition::Release(r) => match r[0] {
                    Released::Knee => EventKind::KneeRelease,
                    Released::Point(leg, p) => EventKind::Release(p.point(leg)),
                },
                Transition::Impact(imp) => match imp.kind {
                    ImpactKind::KneeLock => EventKind::KneeLock,
                    ImpactKind::Touchdown { leg, point } if imp.foot_strike => {
                        EventKind::FootStrike(point.point(leg))
                    }
                    ImpactKind::Touchdown { leg, point } => EventKind::Touchdown(point.point(leg)),
                },
                Transition::PadContact => EventKind::PadContact(Point::Heel(Leg::Two)),
            });
        }
        out
    }

    /// The same sequence with the swing heel touching down on a compliant pad (`sim.heel_pad`,
    /// MODEL.md 6b variant 5), as the free engine runs it: every heel-strike of the swing foot
    /// from the air (`F`, `G`; not a foot-strike) becomes a [`Transition::PadContact`] into a
    /// pad phase of the same contacts (the heel held by the pad's force, not by a constraint),
    /// ended by the heel-strike itself, the rigid contact's hand-over once the heel has
    /// settled. The printed text is unchanged ([`SequenceSpec::text`]). A sequence with no
    /// such heel-strike, or with its pad phases already, is returned as it is.
    pub fn with_heel_pad(&self) -> SequenceSpec {
        if self.has_pad() {
            return self.clone();
        }
        let mut out = SequenceSpec {
            start: self.start,
            start_released: self.start_released.clone(),
            segments: Vec::with_capacity(self.segments.len() + 1),
            transitions: Vec::with_capacity(self.transitions.len() + 1),
        };
        for (seg, tr) in self.segments.iter().zip(&self.transitions) {
            out.segments.push(*seg);
            let heel_strike = matches!(
                tr,
                Transition::Impact(Impact {
                    kind: ImpactKind::Touchdown {
                        leg: Leg::Two,
                        point: FootPoint::Heel,
                    },
                    foot_strike: false,
                    ..
                })
            ) && seg.shape.contacts[1] == ContactKind::Air;
            if heel_strike {
                out.transitions.push(Transition::PadContact);
                out.segments.push(Segment {
                    label: match tr {
                        Transition::Impact(imp) => imp.label,
                        _ => seg.label,
                    },
                    item: seg.item + 1,
                    shape: seg.shape,
                });
            }
            out.transitions.push(tr.clone());
        }
        out
    }

    /// Whether segment `i` is a pad phase: the one a [`Transition::PadContact`] leads into
    /// ([`SequenceSpec::with_heel_pad`]).
    pub fn on_pad(&self, i: usize) -> bool {
        i > 0 && matches!(self.transitions.get(i - 1), Some(Transition::PadContact))
    }

    /// Whether the sequence has a pad phase.
    pub fn has_pad(&self) -> bool {
        self.transitions
            .iter()
            .any(|t| matches!(t, Transition::PadContact))
    }
}

fn is_impact(l: &PhaseLabel) -> bool {
    match l {
        PhaseLabel::Paper(p) => p.is_impact(),
        PhaseLabel::Touchdown(_) => true,
        PhaseLabel::Unlabelled { .. } => false,
    }
}

/// The checks that need no search: not empty, a continuous phase first, a continuous phase
/// between two impacts, a foot-strike (an impact) last.
fn check_items(labels: &[PhaseLabel]) -> Result<(), SequenceError> {
    let Some(last) = labels.last() else {
        return Err(SequenceError::Empty);
    };
    let impossible = |i: usize, reason: &str| SequenceError::Impossible {
        index: i + 1,
        label: labels[i].to_string(),
        reason: reason.to_string(),
    };
    // The engine prints a label for the continuous phase after every impact but the
    // foot-strike, which ends the step.
    if is_impact(&labels[0]) {
        return Err(impossible(
            0,
            "a step starts with a continuous phase (just after the foot-strike)",
        ));
    }
    if let Some(i) = (1..labels.len()).find(|&i| is_impact(&labels[i]) && is_impact(&labels[i - 1]))
    {
        return Err(impossible(
            i,
            "two impacts in a row: a continuous phase (its label) comes between them",
        ));
    }
    if !is_impact(last) {
        return Err(SequenceError::NoFootStrike {
            last: last.to_string(),
        });
    }
    Ok(())
}

/// The error for a sequence whose item `i` (0-based) nothing leads to.
fn unreachable_item(labels: &[PhaseLabel], i: usize) -> SequenceError {
    let i = i.min(labels.len() - 1);
    let reason = if i == 0 {
        "no contact set of this walker has this label".to_string()
    } else if i == labels.len() - 1 {
        "no foot-strike with this label, from the phases before it, leads back (legs swapped) \
         to the phase the step starts in"
            .to_string()
    } else {
        format!(
            "cannot follow `{}`: no release or impact of this walker leads there",
            labels[i - 1]
        )
    };
    SequenceError::Impossible {
        index: i + 1,
        label: labels[i].to_string(),
        reason,
    }
}

/// What the walker's topology allows.
struct Rules {
    feet: FeetKind,
    knees: bool,
}

impl Rules {
    fn of(walker: &Walker) -> Self {
        Rules {
            feet: walker.params().topology.feet,
            knees: walker.coords().theta2s.is_some(),
        }
    }

    /// Every shape with at least one foot on the ground, in a fixed order.
    fn shapes(&self) -> Vec<Shape> {
        let kinds: &[ContactKind] = match self.feet {
            FeetKind::Flat => &[
                ContactKind::Flat,
                ContactKind::Toe,
                ContactKind::Heel,
                ContactKind::Air,
            ],
            FeetKind::Point => &[ContactKind::Point, ContactKind::Air],
        };
        let knees: &[Option<KneeState>] = if self.knees {
            &[
                Some(KneeState::Stop),
                Some(KneeState::Free),
                Some(KneeState::Latched),
            ]
        } else {
            &[None]
        };
        let mut out = Vec::new();
        for &k1 in kinds {
            for &k2 in kinds {
                for &knee in knees {
                    if k1 != ContactKind::Air || k2 != ContactKind::Air {
                        out.push(Shape {
                            contacts: [k1, k2],
                            knee,
                        });
                    }
                }
            }
        }
        out
    }

    /// Every way `shape` can let go of constraints at one instant: one guard point (or the
    /// knee) and, after it, any further set of points (the force check), each set listed once.
    /// Shapes with no foot on the ground are left out (the walker would be running).
    fn releases(&self, shape: Shape) -> Vec<(Vec<Released>, Shape)> {
        let mut single: Vec<Released> = Vec::new();
        for leg in [Leg::One, Leg::Two] {
            for &p in shape.points(leg) {
                single.push(Released::Point(leg, p));
            }
        }
        if shape.knee == Some(KneeState::Stop) {
            single.push(Released::Knee);
        }
        let mut out = Vec::new();
        // Subsets of the releasable constraints, non-empty, in a fixed order; each subset's
        // first element is the guard. A foot losing both its points is one subset.
        let n = single.len();
        for mask in 1u32..(1 << n) {
            let set: Vec<Released> = (0..n)
                .filter(|i| mask & (1 << i) != 0)
                .map(|i| single[i])
                .collect();
            let after = apply(shape, &set);
            if after.contacts != [ContactKind::Air; 2] {
                out.push((set, after));
            }
        }
        out.sort_by_key(|(set, _)| set.len());
        out
    }

    /// Every impact from `shape`, with every imposed post-impact release set.
    fn impacts(&self, shape: Shape) -> Vec<(Impact, Shape)> {
        let mut out = Vec::new();
        let mut strikes: Vec<(ImpactKind, Shape)> = Vec::new();
        if shape.knee == Some(KneeState::Free) {
            let mut after = shape;
            after.knee = Some(KneeState::Latched);
            strikes.push((ImpactKind::KneeLock, after));
        }
        let points: &[FootPoint] = match self.feet {
            FeetKind::Flat => &[FootPoint::Heel, FootPoint::Toe],
            FeetKind::Point => &[FootPoint::Point],
        };
        for leg in [Leg::One, Leg::Two] {
            for &point in points {
                let Some(mut after) = shape.touched(leg, point) else {
                    continue;
                };
                let from_air = shape.contacts[leg.index()] == ContactKind::Air;
                if leg == Leg::Two && from_air && self.knees {
                    match shape.knee {
                        // A swing foot arriving with the knee flexed is a shank release.
                        Some(KneeState::Free) => continue,
                        Some(KneeState::Stop) => after.knee = Some(KneeState::Latched),
                        _ => {}
                    }
                }
                strikes.push((ImpactKind::Touchdown { leg, point }, after));
            }
        }
        for (kind, after) in strikes {
            // The struck point may be let go too: not by its impulse (that would be no impact
            // at all) but by the force check right after it, when the printed sequence says so
            // (`E G E`: the heel strikes and lifts off at once).
            let mut candidates = vec![(Vec::new(), after)];
            candidates.extend(self.releases(after));
            for (released, post) in candidates {
                let foot_strike = matches!(kind, ImpactKind::Touchdown { leg: Leg::Two, .. })
                    && matches!(post.contacts[1], ContactKind::Flat | ContactKind::Point);
                let label = match kind {
                    ImpactKind::KneeLock => PaperLabel::C.into(),
                    ImpactKind::Touchdown { leg, point } => {
                        impact_label(&shape.hybrid(), leg, point, foot_strike)
                    }
                };
                let landed = if foot_strike { post.swapped() } else { post };
                out.push((
                    Impact {
                        label,
                        kind,
                        released,
                        foot_strike,
                    },
                    landed,
                ));
            }
        }
        out
    }
}

/// `shape` with every constraint of `set` let go.
fn apply(mut shape: Shape, set: &[Released]) -> Shape {
    for r in set {
        match *r {
            Released::Point(leg, p) => shape = shape.released(leg, p),
            Released::Knee => shape.knee = Some(KneeState::Free),
        }
    }
    shape
}

/// The cost of an instant that lets `released` constraints go: one force reaching zero at a
/// time is the generic case.
fn release_cost(released: usize) -> usize {
    released * released
}

/// Least-cost search (Dijkstra's, ties broken by discovery order) of one expansion from the
/// section shape `start` (`periodic`: ending in a foot-strike that leads back to it). Returns the path (nodes with the edge that reached them) and its
/// cost, or the furthest item reached.
fn search(
    labels: &[PhaseLabel],
    walker: &Walker,
    rules: &Rules,
    start: Shape,
    periodic: bool,
) -> Result<(Path, usize), usize> {
    use std::cmp::Reverse;
    use std::collections::{BinaryHeap, HashMap};
    // Settled nodes, with their parent and the edge that reached them.
    let mut parents: HashMap<Node, (Option<Node>, Edge)> = HashMap::new();
    // Candidates: (cost, discovery order), node, parent, edge.
    let mut found: Vec<(Node, Option<Node>, Edge)> = Vec::new();
    let mut heap: BinaryHeap<Reverse<(usize, usize)>> = BinaryHeap::new();
    let push = |heap: &mut BinaryHeap<Reverse<(usize, usize)>>,
                found: &mut Vec<(Node, Option<Node>, Edge)>,
                cost: usize,
                node: Node,
                parent: Option<Node>,
                edge: Edge| {
        heap.push(Reverse((cost, found.len())));
        found.push((node, parent, edge));
    };
    // The force check at the start may let constraints go before the first label.
    let mut firsts = vec![(Vec::new(), start)];
    firsts.extend(rules.releases(start));
    for (set, s) in firsts {
        if s.label(walker) == labels[0] {
            // What the impulse rule can let go at the foot-strike is let go there, not by the
            // force check after it: a release at the start costs a little more.
            let cost = release_cost(set.len()) + set.len();
            push(
                &mut heap,
                &mut found,
                cost,
                Node { item: 0, shape: s },
                None,
                Edge::Start(set),
            );
        }
    }
    let mut furthest: Option<usize> = None;
    let last = labels.len() - 1;
    while let Some(Reverse((cost, k))) = heap.pop() {
        let (node, parent, edge) = found[k].clone();
        if parents.contains_key(&node) {
            continue;
        }
        if let Edge::Impact(imp) = &edge {
            if imp.foot_strike {
                // Only pushed when it closes the cycle: the cheapest expansion.
                let mut path = match parent {
                    Some(p) => unwind(&parents, p),
                    None => Vec::new(),
                };
                path.push((node, edge));
                return Ok((path, cost));
            }
        }
        parents.insert(node, (parent, edge));
        furthest = Some(furthest.map_or(node.item, |f| f.max(node.item)));
        let here = labels[node.item];
        let ahead = labels.get(node.item + 1);
        // Releases: inside this label, or into the next continuous label.
        for (set, s) in rules.releases(node.shape) {
            let l = s.label(walker);
            let c = cost + release_cost(set.len());
            // The knee leaves its stop unseen only in the phase right before the first label
            // that needs it free: the knee lock, or a label that shows the knee free.
            let needs_free = matches!(
                ahead,
                Some(PhaseLabel::Paper(PaperLabel::C))
                    | Some(PhaseLabel::Unlabelled {
                        knee: Some(KneeState::Free),
                        ..
                    })
            );
            let hidden_knee = set.contains(&Released::Knee) && l == here && !needs_free;
            if l == here && !hidden_knee {
                let n = Node {
                    item: node.item,
                    shape: s,
                };
                push(&mut heap, &mut found, c, n, Some(node), Edge::Release(set));
            } else if ahead == Some(&l) && !is_impact(&l) {
                let n = Node {
                    item: node.item + 1,
                    shape: s,
                };
                push(&mut heap, &mut found, c, n, Some(node), Edge::Release(set));
            }
        }
        // Impacts: the next item, landing in the continuous item after it, or, for the
        // foot-strike that ends the sequence, back in the start shape.
        if let Some(imp_label) = ahead.filter(|l| is_impact(l)) {
            for (imp, landed) in rules.impacts(node.shape) {
                if imp.label != *imp_label {
                    continue;
                }
                let c = cost + 1 + release_cost(imp.released.len());
                let closes =
                    node.item + 1 == last && imp.foot_strike && (!periodic || landed == start);
                let inner = node.item + 1 < last
                    && !imp.foot_strike
                    && landed.label(walker) == labels[node.item + 2];
                if closes {
                    let n = Node {
                        item: last,
                        shape: landed,
                    };
                    push(&mut heap, &mut found, c, n, Some(node), Edge::Impact(imp));
                } else if inner {
                    let n = Node {
                        item: node.item + 2,
                        shape: landed,
                    };
                    push(&mut heap, &mut found, c, n, Some(node), Edge::Impact(imp));
                }
            }
        }
    }
    // The item after the furthest one reached is the one nothing leads to.
    Err(furthest.map_or(0, |f| f + 1))
}

fn unwind(
    parents: &std::collections::HashMap<Node, (Option<Node>, Edge)>,
    mut node: Node,
) -> Vec<(Node, Edge)> {
    let mut path = Vec::new();
    loop {
        let (parent, edge) = parents[&node].clone();
        path.push((node, edge));
        match parent {
            Some(p) => node = p,
            None => break,
        }
    }
    path.reverse();
    path
}

/// Turn a search path into segments and transitions.
fn assemble(labels: &[PhaseLabel], path: Path, start: Shape) -> SequenceSpec {
    let mut segments = Vec::new();
    let mut transitions = Vec::new();
    let mut start_released = Vec::new();
    for (node, edge) in path {
        match edge {
            Edge::Start(set) => start_released = set,
            Edge::Release(set) => transitions.push(Transition::Release(set)),
            Edge::Impact(imp) => {
                let end = imp.foot_strike;
                transitions.push(Transition::Impact(imp));
                if end {
                    break;
                }
            }
        }
        segments.push(Segment {
            label: labels[node.item],
            item: node.item,
            shape: node.shape,
        });
    }
    SequenceSpec {
        start,
        start_released,
        segments,
        transitions,
    }
}
