//! The exact derivatives of the KKT solve (eq. 11) and of the impact solve (eq. 15)
//! (`biped_model::derivatives`) against differences of the solves themselves.
//!
//! For every topology (the seven-link walker, with foot inertia, a knee-lock angle, knee and
//! ankle dampers; no knees; point feet; no upper body; the compass gait) and every contact
//! configuration the phase engine builds (stance foot flat, on its toe, on its heel, in the
//! air; swing foot in the air, on its heel, on its toe, flat; knee locked or free; the body
//! coupling; a heel pad's external force), at several seeded random states off the
//! constraint manifold (anchors away from the points, so `xi != 0`) and with and without
//! Baumgarte terms:
//!
//! - `d(q'', F_f)/d(q, qdot)` against the fourth-order central difference
//!   `(-f(x+2h) + 8 f(x+h) - 8 f(x-h) + f(x-2h)) / 12h` of `kkt_solve_into`, `h = 1e-4`:
//!   truncation `~h^4 f^(5) / 30`, rounding `~eps kappa |f| / h`. The step is set by the
//!   fully constrained double supports (as many rows as coordinates, anchors off the points),
//!   whose solutions vary fastest: there the disagreement falls as `h^4` from 6e-7 at
//!   `h = 1e-3` to 7e-11 at `1e-4` (seven-link, both feet flat) and from 8e-6 to 8e-10 (the
//!   compass gait in double support), the signature of truncation, not of a wrong derivative;
//!   elsewhere it is 1e-12 to 2e-9 at `h = 1e-4` (rounding) and no worse at `1e-3`;
//! - `d(q'', F_f)/du` against the same difference in each torque input with the step
//!   `1e3`: the solve is affine in the inputs, so there is no truncation and a large step
//!   only divides the rounding;
//! - `d(qdot^+, I)/d(q, qdot^-)` likewise against `impact_solve_into`;
//! - the tangent solves of `kkt_tangents_into` along three random directions of `(q, qdot,
//!   u)`, with the factors the solve left in its workspace: against the exact derivatives
//!   above contracted with the direction (to `TOL / 100`: the same partials, another solve)
//!   and against the fourth-order difference of the solve along the direction, step `h`
//!   (to `TOL`, relative to the largest entry).
//!   `kkt_tangent_accelerations_into` gives the same `dq''`, bit for bit.
//!
//! The disagreement is measured row by row: `max_j |exact_ij - diff_ij| / max_j |diff_ij|`
//! (rows whose largest entry is below `1e-8` of the whole matrix's are measured against that
//! floor instead). Every one must be below `TOL = 1e-7`.

mod common;
use biped_model::{
    BodyKind, Constraint, ConstraintSet, FeetKind, JointTorques, KktTangent, Leg, Point,
    Stabilization, TorqueInput, Walker, WalkerParams, Workspace, TORQUE_INPUTS,
};
use common::*;
use rand::Rng;

const TOL: f64 = 1e-7;
const H: f64 = 1e-4;
const HU: f64 = 1e3;
const STATES: usize = 4;

/// A foot's contact in a test case.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Contact {
    Flat,
    Heel,
    Toe,
    /// Point feet on the ground.
    Point,
    /// In the air: locked to its shank for flat feet.
    Air,
    /// In the air with a spring ankle (no lock): the heel-pad phase.
    AirSpring,
}

#[derive(Debug, Clone, Copy)]
struct Case {
    contacts: [Contact; 2],
    knee_locked: bool,
    /// The heel pad's force on the swing heel.
    pad: bool,
}

fn case(c1: Contact, c2: Contact, knee_locked: bool) -> Case {
    Case {
        contacts: [c1, c2],
        knee_locked,
        pad: false,
    }
}

/// The constraint set of a case at `q`, anchors a little away from the points.
fn set_of(w: &Walker, case: Case, q: &[f64], r: &mut impl Rng) -> ConstraintSet {
    let c = w.coords();
    let mut list = Vec::new();
    if c.theta3.is_some() {
        list.push(Constraint::BodyCoupling);
    }
    if c.theta2s.is_some() && case.knee_locked {
        list.push(Constraint::KneeLock);
    }
    let mut off = |p: Point| {
        let at = w.position(p, q).unwrap();
        [
            at[0] + r.random_range(-0.01..0.01),
            at[1] + r.random_range(-0.01..0.01),
        ]
    };
    for leg in [Leg::One, Leg::Two] {
        match case.contacts[leg.index()] {
            Contact::Flat => {
                let heel = off(Point::Heel(leg));
                let toe = off(Point::Toe(leg));
                list.push(Constraint::PointFixed {
                    point: Point::Heel(leg),
                    anchor: heel,
                });
                list.push(Constraint::PointHeight {
                    point: Point::Toe(leg),
                    height: toe[1],
                });
            }
            Contact::Heel => list.push(Constraint::PointFixed {
                point: Point::Heel(leg),
                anchor: off(Point::Heel(leg)),
            }),
            Contact::Toe => list.push(Constraint::PointFixed {
                point: Point::Toe(leg),
                anchor: off(Point::Toe(leg)),
            }),
            Contact::Point => list.push(Constraint::PointFixed {
                point: Point::Foot(leg),
                anchor: off(Point::Foot(leg)),
            }),
            Contact::Air => {
                if c.foot(leg).is_some() {
                    list.push(Constraint::FootLocked(leg));
                }
            }
            Contact::AirSpring => {}
        }
    }
    ConstraintSet::new(w, &list).unwrap()
}

fn seven_link_variant() -> Walker {
    let mut p = WalkerParams::seven_link();
    p.foot.inertia = 1e-3;
    p.knee.lock_angle = -0.05;
    p.knee.damping = 0.3;
    p.knee.rest_angle = -0.1;
    p.ankle.damping = 0.2;
    p.slope = 0.03;
    Walker::new(p).unwrap()
}

fn topology(knees: bool, feet: FeetKind, body: BodyKind) -> Walker {
    let mut p = WalkerParams::seven_link();
    p.topology.knees = knees;
    p.topology.feet = feet;
    p.topology.upper_body = body;
    p.knee.damping = 0.1;
    p.ankle.damping = 0.1;
    Walker::new(p).unwrap()
}

/// The walkers and the cases the phase engine builds for each.
fn catalogue() -> Vec<(&'static str, Walker, Vec<Case>)> {
    use Contact::*;
    let flat_knees = vec![
        case(Flat, Toe, false),
        case(Flat, Flat, false),
        case(Flat, Air, false),
        case(Flat, Air, true),
        case(Toe, Air, true),
        case(Flat, Heel, true),
        case(Toe, Heel, true),
        case(Air, Heel, true),
        case(Heel, Air, true),
        Case {
            contacts: [Flat, AirSpring],
            knee_locked: true,
            pad: true,
        },
        Case {
            contacts: [Toe, AirSpring],
            knee_locked: true,
            pad: true,
        },
    ];
    vec![
        (
            "seven-link",
            Walker::new(WalkerParams::seven_link()).unwrap(),
            flat_knees.clone(),
        ),
        ("seven-link variant", seven_link_variant(), flat_knees),
        (
            "no knees",
            topology(false, FeetKind::Flat, BodyKind::Bisecting),
            vec![
                case(Flat, Air, true),
                case(Toe, Heel, true),
                case(Flat, Flat, true),
            ],
        ),
        (
            "point feet",
            topology(true, FeetKind::Point, BodyKind::Bisecting),
            vec![
                case(Point, Air, false),
                case(Point, Air, true),
                case(Point, Point, true),
            ],
        ),
        (
            "no upper body",
            topology(true, FeetKind::Flat, BodyKind::None),
            vec![
                case(Flat, Air, false),
                case(Toe, Air, true),
                case(Flat, Heel, true),
            ],
        ),
        (
            "compass gait",
            Walker::new(WalkerParams::compass_gait()).unwrap(),
            vec![
                case(Point, Air, true),
                case(Point, Point, true),
                case(Air, Air, true),
            ],
        ),
    ]
}

fn random_torques(w: &Walker, pad: bool, r: &mut impl Rng) -> JointTorques {
    let _ = w;
    JointTorques {
        hip: r.random_range(-1.0..1.0),
        ankle: [r.random_range(-5.0..5.0), r.random_range(-5.0..5.0)],
        knee: r.random_range(-0.5..0.5),
        point_force: pad.then(|| {
            (
                Point::Heel(Leg::Two),
                [r.random_range(-20.0..20.0), r.random_range(0.0..50.0)],
            )
        }),
    }
}

/// The fourth-order central difference of `f` along coordinate `j` of `x`, step `h`.
fn difference(x: &[f64], j: usize, h: f64, f: &mut dyn FnMut(&[f64]) -> Vec<f64>) -> Vec<f64> {
    let mut at = |s: f64| {
        let mut y = x.to_vec();
        y[j] += s * h;
        f(&y)
    };
    let (p2, p1, m1, m2) = (at(2.0), at(1.0), at(-1.0), at(-2.0));
    (0..p1.len())
        .map(|i| (-p2[i] + 8.0 * p1[i] - 8.0 * m1[i] + m2[i]) / (12.0 * h))
        .collect()
}

/// Largest row-relative disagreement of two matrices (rows of equal length).
fn row_relative(exact: &[Vec<f64>], diff: &[Vec<f64>]) -> f64 {
    let all = diff.iter().map(|r| max_abs(r)).fold(0.0f64, f64::max);
    let floor = 1e-8 * all.max(f64::MIN_POSITIVE);
    let mut worst: f64 = 0.0;
    for (e, d) in exact.iter().zip(diff) {
        let scale = max_abs(d).max(floor);
        let err = e
            .iter()
            .zip(d)
            .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
        worst = worst.max(err / scale);
    }
    worst
}

/// Columns of differences (one per variable) as rows of outputs.
fn transpose(cols: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let rows = cols.first().map_or(0, |c| c.len());
    (0..rows)
        .map(|i| cols.iter().map(|c| c[i]).collect())
        .collect()
}

struct Worst {
    state: f64,
    torque: f64,
    impact: f64,
    /// The tangent solves (`kkt_tangents_into`) against the exact derivatives contracted
    /// with the direction and against a directional difference.
    tangent: f64,
}

fn check_case(w: &Walker, case: Case, stab: Stabilization, seed: u64) -> Worst {
    check_case_h(w, case, stab, seed, H, HU)
}

fn check_case_h(w: &Walker, case: Case, stab: Stabilization, seed: u64, hx: f64, hu: f64) -> Worst {
    let n = w.dof();
    let mut r = rng(seed);
    let mut worst = Worst {
        state: 0.0,
        torque: 0.0,
        impact: 0.0,
        tangent: 0.0,
    };
    let mut ws = Workspace::new();
    for _ in 0..STATES {
        let q = random_q(w, &mut r);
        let qd = random_qd(w, &mut r);
        let set = set_of(w, case, &q, &mut r);
        let m = set.rows();
        let tq = random_torques(w, case.pad, &mut r);
        let d = w.kkt_derivatives(&q, &qd, &tq, &set, stab).unwrap();
        // The solve itself is unchanged.
        w.kkt_solve_into(&q, &qd, &tq, &set, stab, &mut ws).unwrap();
        assert_eq!(d.qdd(), ws.solution());
        assert_eq!(d.multipliers(), ws.multipliers());

        // Tangent solves along three random directions of (q, qdot, u), with the factors the
        // solve just left in `ws`.
        let dirs: Vec<(Vec<f64>, Vec<f64>, [f64; TORQUE_INPUTS])> = (0..3)
            .map(|_| {
                let dq: Vec<f64> = (0..n).map(|_| r.random_range(-1.0..1.0)).collect();
                let dqd: Vec<f64> = (0..n).map(|_| r.random_range(-1.0..1.0)).collect();
                let du = [0; TORQUE_INPUTS].map(|_| r.random_range(-1.0..1.0));
                (dq, dqd, du)
            })
            .collect();
        let tangents: Vec<KktTangent> = dirs
            .iter()
            .map(|(dq, dqd, du)| KktTangent { dq, dqd, du: *du })
            .collect();
        let mut tqdd = vec![0.0; 3 * n];
        let mut tlam = vec![0.0; 3 * m];
        w.kkt_tangents_into(
            &q, &qd, &tq, &set, stab, &ws, &tangents, &mut tqdd, &mut tlam,
        )
        .unwrap();
        // The accelerations alone (the variational equations' call): the same bits.
        let mut alone = vec![0.0; 3 * n];
        w.kkt_tangent_accelerations_into(&q, &qd, &tq, &set, stab, &ws, &tangents, &mut alone)
            .unwrap();
        assert_eq!(alone, tqdd, "dq'' without the multipliers' tangents");
        for (t, (dq, dqd, du)) in dirs.iter().enumerate() {
            let dx: Vec<f64> = dq.iter().chain(dqd).copied().collect();
            let contract = |row: &[f64], rowu: &[f64; TORQUE_INPUTS]| -> f64 {
                row.iter().zip(&dx).map(|(a, b)| a * b).sum::<f64>()
                    + rowu.iter().zip(du).map(|(a, b)| a * b).sum::<f64>()
            };
            let exact: Vec<f64> = (0..n)
                .map(|i| contract(d.dqdd_dx(i), d.dqdd_du(i)))
                .chain((0..m).map(|k| contract(d.dlambda_dx(k), d.dlambda_du(k))))
                .collect();
            let tangent: Vec<f64> = tqdd[t * n..(t + 1) * n]
                .iter()
                .chain(&tlam[t * m..(t + 1) * m])
                .copied()
                .collect();
            // A directional fourth-order difference in s of the solve at (x, u) + s (dx, du).
            let mut along = |s: &[f64]| -> Vec<f64> {
                let s = s[0];
                let qs: Vec<f64> = (0..n).map(|i| q[i] + s * dq[i]).collect();
                let qds: Vec<f64> = (0..n).map(|i| qd[i] + s * dqd[i]).collect();
                let mut t = tq;
                for (k, input) in TorqueInput::ALL.iter().enumerate() {
                    t = input.with_value(&t, input.value(&tq) + s * du[k]);
                }
                w.kkt_solve_into(&qs, &qds, &t, &set, stab, &mut ws)
                    .unwrap();
                ws.solution()
                    .iter()
                    .chain(ws.multipliers())
                    .copied()
                    .collect()
            };
            let diff = difference(&[0.0], 0, hx, &mut along);
            let rel = |a: &[f64], b: &[f64]| {
                let scale = max_abs(b).max(f64::MIN_POSITIVE);
                a.iter()
                    .zip(b)
                    .fold(0.0f64, |e, (x, y)| e.max((x - y).abs()))
                    / scale
            };
            worst.tangent = worst
                .tangent
                .max(rel(&tangent, &exact) * 1e2)
                .max(rel(&tangent, &diff));
        }

        // State derivatives.
        let x: Vec<f64> = q.iter().chain(&qd).copied().collect();
        let mut solve = |x: &[f64]| -> Vec<f64> {
            w.kkt_solve_into(&x[..n], &x[n..], &tq, &set, stab, &mut ws)
                .unwrap();
            ws.solution()
                .iter()
                .chain(ws.multipliers())
                .copied()
                .collect()
        };
        let cols: Vec<Vec<f64>> = (0..2 * n)
            .map(|j| difference(&x, j, hx, &mut solve))
            .collect();
        let diff = transpose(&cols);
        let exact: Vec<Vec<f64>> = (0..n)
            .map(|i| d.dqdd_dx(i).to_vec())
            .chain((0..m).map(|k| d.dlambda_dx(k).to_vec()))
            .collect();
        worst.state = worst.state.max(row_relative(&exact, &diff));

        // Torque derivatives (absent inputs must give zero columns).
        let u: Vec<f64> = TorqueInput::ALL.iter().map(|i| i.value(&tq)).collect();
        let mut solve_u = |u: &[f64]| -> Vec<f64> {
            let mut t = tq;
            for (k, input) in TorqueInput::ALL.iter().enumerate() {
                t = input.with_value(&t, u[k]);
            }
            w.kkt_solve_into(&q, &qd, &t, &set, stab, &mut ws).unwrap();
            ws.solution()
                .iter()
                .chain(ws.multipliers())
                .copied()
                .collect()
        };
        let cols: Vec<Vec<f64>> = (0..TORQUE_INPUTS)
            .map(|k| difference(&u, k, hu, &mut solve_u))
            .collect();
        let diff = transpose(&cols);
        let exact: Vec<Vec<f64>> = (0..n)
            .map(|i| d.dqdd_du(i).to_vec())
            .chain((0..m).map(|k| d.dlambda_du(k).to_vec()))
            .collect();
        worst.torque = worst.torque.max(row_relative(&exact, &diff));

        // The impact solve (eq. 15) onto the same set.
        if m > 0 {
            let di = w.impact_derivatives(&q, &qd, &set).unwrap();
            w.impact_solve_into(&q, &qd, &set, &mut ws).unwrap();
            assert_eq!(di.qd_plus(), ws.solution());
            assert_eq!(di.impulses(), ws.multipliers());
            let mut impact = |x: &[f64]| -> Vec<f64> {
                w.impact_solve_into(&x[..n], &x[n..], &set, &mut ws)
                    .unwrap();
                ws.solution()
                    .iter()
                    .chain(ws.multipliers())
                    .copied()
                    .collect()
            };
            let cols: Vec<Vec<f64>> = (0..2 * n)
                .map(|j| difference(&x, j, hx, &mut impact))
                .collect();
            let diff = transpose(&cols);
            let exact: Vec<Vec<f64>> = (0..n)
                .map(|i| di.dqd_plus_dx(i).to_vec())
                .chain((0..m).map(|k| di.dimpulse_dx(k).to_vec()))
                .collect();
            worst.impact = worst.impact.max(row_relative(&exact, &diff));
        }
    }
    worst
}

#[test]
fn kkt_and_impact_derivatives_agree_with_differences() {
    let stabs = [
        Stabilization::default(),
        Stabilization {
            alpha: 5.0,
            beta: 7.0,
        },
    ];
    let mut failures = Vec::new();
    let mut seed = 1500;
    for (name, w, cases) in catalogue() {
        for case in cases {
            for stab in stabs {
                seed += 1;
                let worst = check_case(&w, case, stab, seed);
                let label = format!(
                    "{name:<18} {:?}/{:?} knee {} pad {} alpha {} beta {}",
                    case.contacts[0],
                    case.contacts[1],
                    if case.knee_locked { "locked" } else { "free" },
                    case.pad,
                    stab.alpha,
                    stab.beta
                );
                println!(
                    "{label:<72} kkt d/dx {:.1e}  kkt d/du {:.1e}  impact d/dx {:.1e}  \
                     tangents {:.1e}",
                    worst.state, worst.torque, worst.impact, worst.tangent
                );
                if !(worst.state < TOL
                    && worst.torque < TOL
                    && worst.impact < TOL
                    && worst.tangent < TOL)
                {
                    failures.push(label);
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "disagreement above {TOL:e}: {failures:#?}"
    );
}

#[test]
fn derivatives_report_bad_input_as_typed_errors() {
    use biped_model::{ImpactDerivatives, KktDerivatives, ModelError};
    let w = Walker::new(WalkerParams::seven_link()).unwrap();
    let n = w.dof();
    let mut r = rng(9);
    let q = random_q(&w, &mut r);
    let qd = random_qd(&w, &mut r);
    let tq = JointTorques::default();
    let stab = Stabilization::default();
    let heel = w.position(Point::Heel(Leg::One), &q).unwrap();
    let set = ConstraintSet::new(
        &w,
        &[Constraint::PointFixed {
            point: Point::Heel(Leg::One),
            anchor: heel,
        }],
    )
    .unwrap();
    let (mut ws, mut kd, mut id) = (
        Workspace::new(),
        KktDerivatives::new(),
        ImpactDerivatives::new(),
    );
    assert!(matches!(
        w.kkt_derivatives_into(&q[..n - 1], &qd, &tq, &set, stab, &mut ws, &mut kd),
        Err(ModelError::DimensionMismatch { .. })
    ));
    assert!(matches!(
        w.impact_derivatives_into(&q, &qd[..n - 1], &set, &mut ws, &mut id),
        Err(ModelError::DimensionMismatch { .. })
    ));
    let mut bad = q.clone();
    bad[2] = f64::NAN;
    assert!(w.kkt_derivatives(&bad, &qd, &tq, &set, stab).is_err());
    assert!(w.impact_derivatives(&bad, &qd, &set).is_err());
    // The same point held twice: dependent rows, named.
    let twice = ConstraintSet::new(
        &w,
        &[
            Constraint::PointFixed {
                point: Point::Heel(Leg::One),
                anchor: heel,
            },
            Constraint::PointHeight {
                point: Point::Heel(Leg::One),
                height: heel[1],
            },
        ],
    )
    .unwrap();
    assert!(matches!(
        w.kkt_derivatives(&q, &qd, &tq, &twice, stab),
        Err(ModelError::SingularConstraints { .. })
    ));
    assert!(matches!(
        w.impact_derivatives(&q, &qd, &twice),
        Err(ModelError::SingularConstraints { .. })
    ));
}
