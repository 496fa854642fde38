//! The variational integration of one phase inside the engine with the saltation at its
//! terminal crossing ([`segment_sensitivity`]) against central differences of the plain
//! segment ([`segment`]: the same phase integrated by the engine's solver options to its
//! crossing, then the step loop's handling of it) as a function of the segment's start, the
//! event time's dependence included: every segment of one step of the `gait5` preset.
//!
//! - With the anchors fixed, `Phi0 = I`: the derivative with respect to an arbitrary
//!   perturbation of the start (off the constraints too), [`Anchors::Fixed`].
//! - Along the constraints (`Phi0` the projection's Jacobian at the start, the perturbed
//!   starts projected back), [`Anchors::Consistent`], the reset Jacobians without the
//!   projection's.

use biped_model::Workspace;
use contact_phases::reset_jacobian::{crossings, projection_jacobian};
use contact_phases::variational::{
    segment, segment_sensitivity, step_segments, step_sensitivity, Anchors,
};
use contact_phases::{FullState, Simulator, WalkerConfig};
use nalgebra::DMatrix;

mod sensitivity_common;
use sensitivity_common::{with_x, x_of};

const H: f64 = 1e-5;

fn kinds(s: &FullState) -> String {
    format!(
        "{:?} {:?} {:?}",
        s.hybrid.contact[0].kind(),
        s.hybrid.contact[1].kind(),
        s.hybrid.knee
    )
}

/// Fourth-order central differences of the segment's post-event state along the columns of
/// `dirs`, the perturbed starts mapped by `start_of`, with the step `h`; `None` if the
/// segment's crossing or outcome changes within `2 h`.
fn differences_at(
    sim: &Simulator,
    start: &FullState,
    dirs: &DMatrix<f64>,
    start_of: &dyn Fn(&[f64]) -> FullState,
    h: f64,
) -> Option<DMatrix<f64>> {
    let x = x_of(start);
    let (_, kind, base) = segment(sim, start).ok()?;
    let m = x.len();
    let mut d = DMatrix::zeros(m, dirs.ncols());
    for j in 0..dirs.ncols() {
        let at = |s: f64| {
            let z: Vec<f64> = x
                .iter()
                .zip(dirs.column(j).iter())
                .map(|(a, b)| a + s * h * b)
                .collect();
            let (_, k, out) = segment(sim, &start_of(&z)).ok()?;
            (k == kind && kinds(&out.state) == kinds(&base.state)).then(|| x_of(&out.state))
        };
        // Fourth order: the segment is strongly nonlinear in some directions (the
        // second-order difference's truncation error is 3e-6 of the column at h = 1e-5).
        let (p2, p1, m1, m2) = (at(2.0)?, at(1.0)?, at(-1.0)?, at(-2.0)?);
        for i in 0..m {
            d[(i, j)] = (-p2[i] + 8.0 * p1[i] - 8.0 * m1[i] + m2[i]) / (12.0 * h);
        }
    }
    Some(d)
}

/// [`differences_at`] with `h = 1e-5`, or smaller where a guard near its threshold at the
/// start (the ankle switch right after the trailing foot lands flat) fires first within `2 h`
/// of the start: down to `1e-7`. Returns the step used.
fn differences(
    sim: &Simulator,
    start: &FullState,
    dirs: &DMatrix<f64>,
    start_of: &dyn Fn(&[f64]) -> FullState,
) -> (DMatrix<f64>, f64) {
    for h in [H, 1e-6, 1e-7] {
        if let Some(d) = differences_at(sim, start, dirs, start_of, h) {
            return (d, h);
        }
    }
    panic!("the outcome changes within 2e-7 of the start");
}

fn rel(a: &DMatrix<f64>, d: &DMatrix<f64>) -> f64 {
    (a - d).amax() / d.amax().max(1.0)
}

#[test]
fn segments_agree_with_differences() {
    let sim = Simulator::new(WalkerConfig::preset("gait5").unwrap()).unwrap();
    let w = sim.walker();
    let m = 2 * w.dof();
    let list = crossings(&sim, &sim.start_state().unwrap()).unwrap();
    let mut worst: Vec<(String, f64, f64)> = Vec::new();
    for (i, c) in list.iter().enumerate() {
        let (_, kind, _) = segment(&sim, &c.start).unwrap();
        assert_eq!(kind, c.kind);
        if i > 0 && list[i - 1].kind == c.kind {
            // The segment starts on the guard that ends it (a graze of the swing heel, no
            // impact, then its strike): no derivative of the segment alone; the step's chain
            // below covers it.
            eprintln!(
                "{:?} from the graze at t = {:.4}: skipped",
                c.kind, c.start.t
            );
            continue;
        }
        // Fixed anchors, Phi0 = I.
        let eye = DMatrix::identity(m, m);
        let sens = segment_sensitivity(&sim, &c.start, &eye, Anchors::Fixed).unwrap();
        let (d, h1) = differences(&sim, &c.start, &eye, &|z| with_x(&c.start, z));
        let e_fixed = rel(&sens.state.rows(0, m).into_owned(), &d);
        // Along the constraints.
        let set = c.start.hybrid.constraints(w).unwrap();
        let mut ws = Workspace::new();
        let p = projection_jacobian(w, &set, &c.start.q, &c.start.qd, &mut ws)
            .unwrap()
            .jacobian;
        let sens = segment_sensitivity(&sim, &c.start, &p, Anchors::Consistent).unwrap();
        let project = |z: &[f64]| {
            let s = with_x(&c.start, z);
            let pr = projection_jacobian(w, &set, &s.q, &s.qd, &mut Workspace::new()).unwrap();
            FullState {
                q: pr.q,
                qd: pr.qd,
                ..s
            }
        };
        let (d, h2) = differences(&sim, &c.start, &p, &project);
        let e_cons = rel(&sens.state.rows(0, m).into_owned(), &d);
        let label = format!("{:?} from [{}]", c.kind, kinds(&c.start));
        eprintln!(
            "{label}: fixed {e_fixed:.2e} (h {h1:.0e}), consistent {e_cons:.2e} (h {h2:.0e})"
        );
        worst.push((label, e_fixed, e_cons));
    }
    let bad: Vec<_> = worst
        .iter()
        .filter(|(_, a, b)| *a > 1e-7 || *b > 1e-7)
        .collect();
    assert!(bad.is_empty(), "{bad:#?}");
}

/// The chain of the segments over the rest of the step (the graze included) against
/// fourth-order differences of the plain segments chained ([`step_segments`]), from the
/// first segment's start (after the step's initial force check).
#[test]
fn the_step_chain_agrees_with_differences() {
    let sim = Simulator::new(WalkerConfig::preset("gait5").unwrap()).unwrap();
    let w = sim.walker();
    let m = 2 * w.dof();
    let list = crossings(&sim, &sim.start_state().unwrap()).unwrap();
    let start = &list[0].start;
    let (end, kinds0) = step_segments(&sim, start).unwrap();
    let set = start.hybrid.constraints(w).unwrap();
    let p = projection_jacobian(w, &set, &start.q, &start.qd, &mut Workspace::new())
        .unwrap()
        .jacobian;
    let sens = step_sensitivity(&sim, start, &p, Anchors::Consistent).unwrap();
    // The same step to the integrator's accuracy (the augmented solver's first step differs).
    let gap = x_of(&sens.end)
        .iter()
        .zip(x_of(&end))
        .fold(0.0f64, |g, (a, b)| g.max((a - b).abs()));
    eprintln!("end state: variational vs plain {gap:.1e}");
    assert!(gap < 1e-8, "{gap:e}");
    let x = x_of(start);
    let mut worst: f64 = 0.0;
    let mut d = DMatrix::zeros(m, m);
    for h in [1e-5, 1e-6] {
        let mut ok = true;
        for j in 0..m {
            let at = |s: f64| {
                let z: Vec<f64> = x
                    .iter()
                    .zip(p.column(j).iter())
                    .map(|(a, b)| a + s * h * b)
                    .collect();
                let st = with_x(start, &z);
                let pr =
                    projection_jacobian(w, &set, &st.q, &st.qd, &mut Workspace::new()).unwrap();
                let st = FullState {
                    q: pr.q,
                    qd: pr.qd,
                    ..st
                };
                let (e, k) = step_segments(&sim, &st).ok()?;
                (k == kinds0).then(|| x_of(&e))
            };
            match (at(2.0), at(1.0), at(-1.0), at(-2.0)) {
                (Some(p2), Some(p1), Some(m1), Some(m2)) => {
                    for i in 0..m {
                        d[(i, j)] = (-p2[i] + 8.0 * p1[i] - 8.0 * m1[i] + m2[i]) / (12.0 * h);
                    }
                }
                _ => {
                    ok = false;
                    break;
                }
            }
        }
        if ok {
            worst = rel(&sens.state.rows(0, m).into_owned(), &d);
            eprintln!(
                "step chain ({} segments), h {h:.0e}: {worst:.2e}",
                sens.segments.len()
            );
            break;
        }
        worst = f64::INFINITY;
    }
    assert!(worst < 1e-7, "worst {worst:e}");
}
