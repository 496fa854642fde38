//! The hot solves compiled twice: for the baseline `x86_64` target (SSE2, two lanes) and
//! with AVX2 enabled (four lanes, three-operand instructions), the copy chosen at run time.
//!
//! # Why the two copies give the same bits
//! Only `avx2` is enabled, not `fma`, and Rust never contracts `a * b + c` into a fused
//! multiply-add or reorders a floating-point sum: each operation is the same IEEE operation
//! in both copies, on the same operands in the same order; only how many run side by side
//! changes. So, by this argument, the results are bit for bit those of the baseline build on
//! any CPU. The test below checks it where the CPU has AVX2: both copies of each function on
//! 50 random states of each of 5 constraint sets.
//!
//! # What is dispatched
//! The KKT solve of eq. (11) ([`crate::Walker::kkt_solve_into`]: the pose, the constraint
//! rows, the assembly and the reduced factor and solve) and its tangents
//! ([`crate::Walker::kkt_tangents_into`], [`crate::Walker::kkt_tangent_accelerations_into`]),
//! the inner loop of every right-hand side and variational right-hand side (the README's
//! benchmark section gives the gain).
//!
//! The check itself (`is_x86_feature_detected!`) is an atomic load once the standard
//! library has probed the CPU on first use.

/// The AVX2 copy `avx` of each method `body` (`&self`, the same arguments): `body` is
/// `#[inline(always)]`, so it is compiled again here with the feature on. Calling a copy is
/// `unsafe`: only where [`avx2`] is true.
macro_rules! avx2_copies {
    ($(impl $ty:ident { $(fn $avx:ident => $body:ident($($arg:ident: $aty:ty),*) -> $ret:ty;)* })*) => {
        $(impl crate::$ty { $(
            #[doc = concat!("[`", stringify!($ty), "::", stringify!($body),
                "`] compiled with AVX2 ([`crate::simd`]: the same bits).")]
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2")]
            #[allow(clippy::too_many_arguments)]
            pub(crate) fn $avx(&self, $($arg: $aty),*) -> $ret {
                self.$body($($arg),*)
            }
        )* })*
    };
}

#[cfg(target_arch = "x86_64")]
use crate::{
    constraints::MAX_ROWS, walker::MAX_DOF, ConstraintSet, JointTorques, KktTangent, ModelError,
    Stabilization, Workspace,
};

avx2_copies! {
    impl Walker {
        fn kkt_body_avx2 => kkt_body(
            q: &[f64], qd: &[f64], torques: &JointTorques, set: &ConstraintSet,
            stab: Stabilization, ws: &mut Workspace
        ) -> Result<(), ModelError>;
        fn tangents_body_avx2 => tangents_body(
            q: &[f64], qd: &[f64], torques: &JointTorques, set: &ConstraintSet,
            stab: Stabilization, ws: &Workspace, tangents: &[KktTangent<'_>],
            dqdd: &mut [f64], dlambda: Option<&mut [f64]>
        ) -> Result<(), ModelError>;
    }
    impl Workspace {
        fn solve_factored_avx2 => solve_factored_body(
            a: &mut [[f64; MAX_DOF]], b: &mut [[f64; MAX_ROWS]], multipliers: bool
        ) -> ();
    }
}

/// Whether this CPU runs the AVX2 copies.
#[inline(always)]
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
pub(crate) fn avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use crate::{
        Constraint, ConstraintSet, JointTorques, KktTangent, Leg, Point, Stabilization, Walker,
        WalkerParams, Workspace, TORQUE_INPUTS,
    };
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The contact sets compared: phase B, heel only with the knee latched, double support,
    /// in the air, and the compass gait's stance.
    fn cases() -> Vec<(Walker, Vec<Constraint>)> {
        let seven = Walker::new(WalkerParams::seven_link()).unwrap();
        let compass = Walker::new(WalkerParams::compass_gait()).unwrap();
        let fixed = |point| Constraint::PointFixed {
            point,
            anchor: [0.1, 0.0],
        };
        let height = |point| Constraint::PointHeight { point, height: 0.0 };
        vec![
            (
                seven.clone(),
                vec![
                    Constraint::BodyCoupling,
                    fixed(Point::Heel(Leg::One)),
                    height(Point::Toe(Leg::One)),
                    Constraint::FootLocked(Leg::Two),
                ],
            ),
            (
                seven.clone(),
                vec![
                    Constraint::BodyCoupling,
                    Constraint::KneeLock,
                    fixed(Point::Heel(Leg::One)),
                    Constraint::FootLocked(Leg::Two),
                ],
            ),
            (
                seven.clone(),
                vec![
                    Constraint::BodyCoupling,
                    Constraint::KneeLock,
                    fixed(Point::Toe(Leg::One)),
                    fixed(Point::Heel(Leg::Two)),
                    height(Point::Toe(Leg::Two)),
                ],
            ),
            (seven, vec![Constraint::BodyCoupling, Constraint::KneeLock]),
            (compass, vec![fixed(Point::Foot(Leg::One))]),
        ]
    }

    /// Both copies of the KKT solve, of its tangents and of the factored solve, on 50 random
    /// states per set: the same bits (accelerations, multipliers, tangent accelerations and
    /// multipliers, solutions).
    #[test]
    fn the_avx2_copies_give_the_baseline_bits() {
        if !super::avx2() {
            eprintln!("no AVX2 on this CPU: nothing to compare");
            return;
        }
        let mut r = ChaCha8Rng::seed_from_u64(7);
        let stab = Stabilization::default();
        let mut compared = 0;
        for (w, items) in cases() {
            let set = ConstraintSet::new(&w, &items).unwrap();
            let (n, m) = (w.dof(), set.rows());
            for _ in 0..50 {
                let mut q: Vec<f64> = (0..n).map(|_| r.random_range(-0.6..0.6)).collect();
                q[1] += 1.0;
                let qd: Vec<f64> = (0..n).map(|_| r.random_range(-2.0..2.0)).collect();
                let tq = JointTorques {
                    hip: r.random_range(-3.0..3.0),
                    ankle: [r.random_range(-5.0..5.0), r.random_range(-5.0..5.0)],
                    knee: r.random_range(-1.0..1.0),
                    point_force: None,
                };
                let (mut base, mut fast) = (Workspace::new(), Workspace::new());
                w.kkt_body(&q, &qd, &tq, &set, stab, &mut base).unwrap();
                // SAFETY: the CPU has AVX2 (checked above).
                unsafe { w.kkt_body_avx2(&q, &qd, &tq, &set, stab, &mut fast) }.unwrap();
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(base.solution()), bits(fast.solution()));
                assert_eq!(bits(base.multipliers()), bits(fast.multipliers()));
                // Five tangent directions: the variational equations' chunked solves.
                let dirs: Vec<(Vec<f64>, Vec<f64>, [f64; TORQUE_INPUTS])> = (0..5)
                    .map(|_| {
                        let dq = (0..n).map(|_| r.random_range(-1.0..1.0)).collect();
                        let dqd = (0..n).map(|_| r.random_range(-1.0..1.0)).collect();
                        let du = std::array::from_fn(|_| r.random_range(-1.0..1.0));
                        (dq, dqd, du)
                    })
                    .collect();
                let tangents: Vec<KktTangent<'_>> = dirs
                    .iter()
                    .map(|(dq, dqd, du)| KktTangent { dq, dqd, du: *du })
                    .collect();
                let k = tangents.len();
                let (mut a0, mut l0) = (vec![0.0; k * n], vec![0.0; k * m]);
                let (mut a1, mut l1) = (vec![0.0; k * n], vec![0.0; k * m]);
                w.tangents_body(
                    &q,
                    &qd,
                    &tq,
                    &set,
                    stab,
                    &base,
                    &tangents,
                    &mut a0,
                    Some(&mut l0),
                )
                .unwrap();
                // SAFETY: as above.
                unsafe {
                    w.tangents_body_avx2(
                        &q,
                        &qd,
                        &tq,
                        &set,
                        stab,
                        &base,
                        &tangents,
                        &mut a1,
                        Some(&mut l1),
                    )
                }
                .unwrap();
                assert_eq!(bits(&a0), bits(&a1));
                assert_eq!(bits(&l0), bits(&l1));
                // The factored solve on its own (both tangent copies above call the dispatched
                // one): 8 random right-hand sides, with and without the multipliers.
                for multipliers in [false, true] {
                    let mut a = [[0.0; crate::walker::MAX_DOF]; 8];
                    let mut b = [[0.0; crate::constraints::MAX_ROWS]; 8];
                    for (ac, bc) in a.iter_mut().zip(b.iter_mut()) {
                        ac[..n]
                            .iter_mut()
                            .for_each(|v| *v = r.random_range(-1.0..1.0));
                        bc[..m]
                            .iter_mut()
                            .for_each(|v| *v = r.random_range(-1.0..1.0));
                    }
                    let (mut a2, mut b2) = (a, b);
                    base.solve_factored_body(&mut a, &mut b, multipliers);
                    // SAFETY: as above.
                    unsafe { base.solve_factored_avx2(&mut a2, &mut b2, multipliers) };
                    for c in 0..8 {
                        assert_eq!(bits(&a[c][..n]), bits(&a2[c][..n]));
                        assert_eq!(bits(&b[c][..m]), bits(&b2[c][..m]));
                    }
                }
                compared += 1;
            }
        }
        assert_eq!(compared, 250);
    }
}
