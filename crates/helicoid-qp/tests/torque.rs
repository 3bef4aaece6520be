//! Joint-torque limits |(Jᵢᵀ Fᵢ)_k| ≤ τ_max,k in every stage: a fixture where the limit
//! must bind (a heavy body on a leg with a long lever arm), the fast path and the exact
//! path refused when the field or the relaxation's optimum exceeds a limit, the
//! degraded stage keeping the limits under an infeasible demand, KKT conditions from
//! Clarabel's multipliers with the torque rows active, and property tests against the
//! independent reference (`common::fresh_solve`, written from the problem statement)
//! and against a freshly built allocator.

mod common;

use clarabel::solver::{DefaultSettingsBuilder, SolverStatus};
use common::*;
use helicoid::{ContactSet, EquilibratingOperator, Wrench};
use helicoid_qp::{cone, Allocation, Allocator, AllocatorConfig, Report, Stage, Status};
use nalgebra::Vector3;
use proptest::prelude::*;

/// Checks a solved answer against the independent reference with the torque rows:
/// no worse an objective (beyond Clarabel's own tolerance), every constraint, the
/// wrench, and forces within Clarabel's certified accuracy (1-strongly convex
/// objective: ½‖F − F*‖² ≤ P(F) − P*, slack for the reference's tolerance).
fn agrees_with_reference(
    set: &ContactSet<CAP>,
    w: &Wrench,
    out: &Allocation<CAP>,
    r: &Report,
) -> Result<f64, TestCaseError> {
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_feas(1e-10)
        .tol_gap_abs(1e-10)
        .tol_gap_rel(1e-10)
        .max_iter(200)
        .build()
        .unwrap();
    let reference = fresh_solve(set, w, settings);
    prop_assert!(
        matches!(reference.status, SolverStatus::Solved | SolverStatus::AlmostSolved),
        "reference {:?} for {:?}",
        reference.status,
        r
    );
    let expected = by_contact(set, &reference.x);
    let (ours, theirs) = (objective(set, w, &out.forces), objective(set, w, &expected));
    let z: f64 = reference.z.iter().map(|z| z.abs()).sum();
    // The reference may leave the constraints by its tolerance and gain objective from
    // it: to first order its violations times its multipliers.
    let their_violation = set
        .iter()
        .zip(&expected)
        .filter(|(c, _)| c.in_contact)
        .map(|(c, f)| cone::violation(c, f).max(cone::torque_violation(c, f).unwrap_or(0.0)))
        .fold(0.0, f64::max)
        .max((*w - set.resultant(&expected)).max_abs());
    let slack = 1e-6 * theirs.max(1.0) + reference.gap.max(0.0) + z * their_violation;
    prop_assert!(
        ours <= theirs + slack,
        "objective {} vs reference {} (slack {:e}; {:?})",
        ours,
        theirs,
        slack,
        r
    );
    let d = (0..CAP)
        .map(|i| (out.forces[i] - expected[i]).norm_squared())
        .sum::<f64>()
        .sqrt();
    prop_assert!(
        0.5 * d * d <= (theirs - ours).abs() + slack + 1e-6,
        "{:e} N from the reference ({:?})",
        d,
        r
    );
    Ok(d)
}

/// The same contacts without legs.
fn without_legs(set: &ContactSet<CAP>) -> ContactSet<CAP> {
    let mut s = *set;
    for i in 0..set.len() {
        s.set_leg(i, None).unwrap();
    }
    s
}

#[test]
fn a_heavy_body_on_a_long_lever_binds_the_torque_limit() {
    let (set, w) = heavy_body();
    let mut cfg = tight_clarabel();
    cfg.exact.enabled = true;
    let mut alloc: Allocator<CAP> = Allocator::new(&cfg).unwrap();
    let (mut limited, mut free) = (Allocation::default(), Allocation::default());
    // Cone-only: the field is inside every cone, the fast path answers; the middle leg
    // would need more than its motors give.
    let rf = alloc.allocate(&without_legs(&set), &w, &mut free).unwrap();
    assert_eq!(rf.status, Status::FastPath, "{rf:?}");
    let leg = set.get(1).unwrap().leg.unwrap();
    let needed = leg.torque_utilization(&free.forces[1]);
    assert!(needed > 1.3, "the field needs {needed} of the limit");
    // With the limits: the fast path and the exact path are refused, Clarabel answers.
    let r = alloc.allocate(&set, &w, &mut limited).unwrap();
    assert_eq!((r.status, r.stage), (Status::Solved, Stage::Primary), "{r:?}");
    let k = r.exact.expect("the exact path ran");
    assert!(k.torque > 0.1 && !k.certified(), "{k:?}");
    assert!(r.max_torque_violation <= 1e-6 * 5.0, "{r:?}");
    assert!(r.max_violation <= 1e-6, "{r:?}");
    assert!(max_rel_residual(&set, &limited.forces, &w) < 1e-6);
    // The middle leg sits at its limit; the answer moved weight to the others.
    assert!(
        (limited.torque_utilization[1] - 1.0).abs() < 1e-6,
        "{:?}",
        limited.torque_utilization
    );
    for i in 0..6 {
        let l = set.get(i).unwrap().leg.unwrap();
        assert!(limited.joint_torques[i].abs().component_div(&l.torque_max).max() <= 1.0 + 1e-6);
        assert_eq!(limited.joint_torques[i], l.joint_torques(&limited.forces[i]));
    }
    let moved: f64 = (0..6).map(|i| (limited.forces[i] - free.forces[i]).norm()).sum();
    assert!(moved > 5.0, "{moved} N from the cone-only answer");
    assert!(limited.forces[1].z < free.forces[1].z - 5.0);
    check_kkt(&alloc, &set, &w, &limited, 1e-6);
    // The torque multipliers of the middle leg are the active ones.
    let (_, z, _) = alloc.last_dual(false);
    let tz = &z[6 + 5 * alloc.contacts() + 6..6 + 5 * alloc.contacts() + 12];
    assert!(tz.iter().any(|z| *z > 1e-3), "{tz:?}");
    // And the independent reference with the torque rows agrees.
    let d = agrees_with_reference(&set, &w, &limited, &r).unwrap();
    assert!(d < 1e-4, "{d:e} N from the reference");
}

#[test]
fn the_fast_path_is_skipped_when_the_field_exceeds_a_torque_limit() {
    let (set, w) = heavy_body();
    let mut alloc: Allocator<CAP> = Allocator::new(&relaxed()).unwrap();
    let mut out = Allocation::default();
    let r = alloc.allocate(&set, &w, &mut out).unwrap();
    assert_ne!(r.stage, Stage::Field, "{r:?}");
    assert_eq!(r.status, Status::Solved);
    assert!(r.max_torque_violation <= 5e-6, "{r:?}");
    // A lighter body: every joint holds with the field, the fast path answers and the
    // margin is reported.
    let light = Wrench::new(Vector3::new(0.0, 0.0, 150.0), Vector3::zeros());
    let r = alloc.allocate(&set, &light, &mut out).unwrap();
    assert_eq!(r.status, Status::FastPath, "{r:?}");
    assert!(r.max_torque_violation < 0.0, "{r:?}");
    // Without the friction stage (the baseline) the field is returned as it is, and
    // the torque violation reported.
    let mut cfg = relaxed();
    cfg.friction_cones = false;
    let mut baseline: Allocator<CAP> = Allocator::new(&cfg).unwrap();
    let r = baseline.allocate(&set, &w, &mut out).unwrap();
    assert_eq!((r.status, r.stage), (Status::FastPath, Stage::Field));
    assert!(r.max_torque_violation > 1.0, "{r:?}");
    assert!(out.torque_utilization[1] > 1.3, "{:?}", out.torque_utilization);
    // No leg: no torque violation at all.
    let r = baseline.allocate(&without_legs(&set), &w, &mut out).unwrap();
    assert_eq!(r.max_torque_violation, 0.0);
}

/// Every motor at 2 N·m with 0.12-0.2 m lever arms cannot carry 400 N: Clarabel
/// certifies infeasibility and the degraded stage keeps every torque limit, giving up
/// vertical force (the residual says how much).
#[test]
fn an_infeasible_torque_demand_degrades_and_keeps_the_limits() {
    let (set, w) = heavy_body();
    let weak = with_legs(&set, 0.6, &[Vector3::repeat(2.0); 6]);
    let mut alloc: Allocator<CAP> = Allocator::new(&relaxed()).unwrap();
    let mut out = Allocation::default();
    let r = alloc.allocate(&weak, &w, &mut out).unwrap();
    assert_eq!((r.status, r.stage), (Status::Degraded, Stage::Degraded), "{r:?}");
    assert!(r.max_torque_violation <= 2e-6, "{r:?}");
    assert!(r.max_violation <= 1e-6, "{r:?}");
    assert!(out.torque_utilization[..6].iter().all(|u| *u <= 1.0 + 1e-6));
    assert!(out.torque_utilization[..6].iter().any(|u| *u > 1.0 - 1e-6));
    let carried: f64 = out.forces.iter().map(|f| f.z).sum();
    assert!(r.residual.force.z > 100.0, "{r:?}");
    assert!((r.residual.force.z - (400.0 - carried)).abs() < 1e-6);
    // A normal_min the motors cannot reach (30 N at 2 N·m on 0.09-0.12 m lever arms, on
    // μ 0.1, which leaves no room to tilt the force towards the joints): the degraded
    // stage keeps the torque limits and reports the shortfall below normal_min in
    // max_violation.
    let mut heavy_min = with_legs(&hexapod_with_mu([0.1; 6], 30.0), 0.6, &[Vector3::repeat(2.0); 6]);
    for i in 0..6 {
        heavy_min.set_normal_range(i, 30.0, 300.0).unwrap();
    }
    let r = alloc.allocate(&heavy_min, &w, &mut out).unwrap();
    assert_eq!((r.status, r.stage), (Status::Degraded, Stage::Degraded), "{r:?}");
    assert!(r.max_torque_violation <= 2e-6, "{r:?}");
    assert!(r.max_violation > 1.0, "normal_min given up: {r:?}");
    assert!(out.forces.iter().all(|v| v.iter().all(|x| x.is_finite())));
}

/// A timeout falls back to clipped forces: they keep the torque limits too.
#[test]
fn fallbacks_keep_the_torque_limits() {
    let (set, w) = heavy_body();
    let weak = with_legs(&set, 0.6, &[Vector3::repeat(4.0); 6]);
    let mut cfg = AllocatorConfig::default();
    cfg.exact.enabled = false;
    cfg.iteration_budget = 1;
    let mut alloc: Allocator<CAP> = Allocator::new(&cfg).unwrap();
    let mut out = Allocation::default();
    let r = alloc.allocate(&weak, &w, &mut out).unwrap();
    assert_eq!((r.status, r.stage), (Status::Timeout, Stage::Fallback), "{r:?}");
    assert!(r.max_torque_violation <= 1e-9, "{r:?}");
    for (i, c) in weak.iter().enumerate() {
        assert!(cone::torque_violation(c, &out.forces[i]).unwrap() <= 1e-9);
        let (fn_, ft) = cone::split(c, &out.forces[i]);
        assert!(ft.norm() <= c.usable_mu() * fn_ + 1e-9 && fn_ <= c.normal_max);
    }
}

/// A feasible case with a leg on every contact whose limits lie `margin` (0 to 60 %)
/// above the torques of the construction's forces, at least `floor` N·m: feasible by
/// construction, and the field often exceeds a limit. With `squeeze` < 1 the limits
/// are scaled down by it: the demand may be infeasible.
fn torque_case() -> impl Strategy<Value = (Case, f64)> {
    (
        stance(),
        prop::collection::vec(leg_in(0.2..1.2, 0.05..0.95, 0.0..0.95), 6),
        prop::array::uniform3(-0.03..0.03f64),
        prop::collection::vec(prop::array::uniform3(0.0..0.6f64), 6),
        0.3..0.8f64,
        prop_oneof![3 => Just(1.0), 1 => 0.2..1.0f64],
    )
        .prop_map(|(st, legs, jitter, margin, inset, squeeze)| {
            let case = build_case(st, &legs, jitter, 1.0, 2.0, 150.0);
            // The construction's forces: recover them as the forces inside the cones
            // build_case placed (same parameters).
            let mut f = [Vector3::zeros(); CAP];
            for (i, l) in legs.iter().enumerate() {
                let c = case.set.get(i).unwrap();
                if c.in_contact {
                    f[i] = inside_force(c, l.3, l.4, l.5);
                }
            }
            let mut set = case.set;
            for i in 0..6 {
                let c = *set.get(i).unwrap();
                let j = insect_leg(hip_of(&c.position, inset), c.position, 0.08);
                let t = j.tr_mul(&f[i]).abs();
                let tau = Vector3::from_fn(|k, _| (t[k] * (1.0 + margin[i][k])).max(0.5) * squeeze);
                set.set_leg(i, Some(helicoid::Leg::new(j, tau))).unwrap();
            }
            (Case { set, w: case.w }, squeeze)
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    /// Random stances, slopes, friction, legs and limits: the answer meets the cones,
    /// the normal-force limits and the torque limits within tolerance; a feasible
    /// demand is met and, when Clarabel solved it, is optimal (KKT from its
    /// multipliers) and agrees with the independent reference; every exact answer
    /// agrees with that reference too (the relaxation's optimum is feasible); and an
    /// allocator used for the whole sequence answers as a freshly built one does. About
    /// a third of the cases run in `max_margin` mode: the same limits hold, a feasible
    /// demand is met by the margin program, and its margin is no smaller than the
    /// minimum-interaction answer's.
    #[test]
    fn torque_limits_hold_in_every_stage(cases in prop::collection::vec(torque_case(), 3), lateral in prop::collection::vec(-40.0..40.0f64, 3), exact in any::<bool>(), max_margin in prop::bool::weighted(0.3)) {
        let mut cfg = tight_clarabel();
        cfg.exact.enabled = exact;
        if max_margin {
            cfg.objective = helicoid_qp::Objective::MaxMargin;
        }
        let mut persistent: Allocator<CAP> = Allocator::new(&cfg).unwrap();
        for ((case, squeeze), lat) in cases.iter().zip(&lateral) {
            for w in [case.w, Wrench::new(case.w.force + Vector3::new(*lat, 0.0, 0.0), case.w.torque)] {
                let mut out = Allocation::default();
                let r = persistent.allocate(&case.set, &w, &mut out).unwrap();
                let mut fresh: Allocator<CAP> = Allocator::new(&cfg).unwrap();
                let mut expected = Allocation::default();
                let rf = fresh.allocate(&case.set, &w, &mut expected).unwrap();
                prop_assert!(matches!(r.status, Status::FastPath | Status::Solved | Status::Degraded), "{:?}", r);
                prop_assert!(r.max_violation <= 1e-6 * 150.0, "{:?}", r);
                prop_assert!(worst_torque(&case.set, &out.forces) <= 1e-6, "{:?} {}", r, worst_torque(&case.set, &out.forces));
                prop_assert!(r.max_torque_violation <= 1e-6 * 150.0, "{:?}", r);
                for i in 0..CAP {
                    prop_assert!(out.torque_utilization[i] <= 1.0 + 1e-6, "{:?}", out.torque_utilization);
                }
                prop_assert_eq!(r.status, rf.status);
                for i in 0..CAP {
                    prop_assert!((out.forces[i] - expected.forces[i]).amax() <= 1e-6 * 150.0, "{} vs {}", out.forces[i], expected.forces[i]);
                }
                if w == case.w && *squeeze == 1.0 {
                    prop_assert!(matches!(r.status, Status::FastPath | Status::Solved), "feasible by construction: {:?}", r);
                }
                if r.status == Status::Solved {
                    prop_assert!(max_rel_residual(&case.set, &out.forces, &w) < 1e-6);
                    if r.stage == Stage::Primary {
                        check_kkt(&persistent, &case.set, &w, &out, 1e-5);
                    }
                    if max_margin {
                        // The margin program's answer: no smaller a margin than the
                        // minimum-interaction answer's under the same limits.
                        prop_assert_eq!(r.stage, Stage::Margin);
                        let mut min_cfg = cfg;
                        min_cfg.objective = helicoid_qp::Objective::MinInteraction;
                        let mut min_int: Allocator<CAP> = Allocator::new(&min_cfg).unwrap();
                        let mut reference = Allocation::default();
                        let rm = min_int.allocate(&case.set, &w, &mut reference).unwrap();
                        if matches!(rm.status, Status::FastPath | Status::Solved) {
                            let mut f_eq = [Vector3::zeros(); CAP];
                            EquilibratingOperator::new(&case.set).field(&w, &mut f_eq).unwrap();
                            let loads = helicoid_qp::margin::reference_loads(&case.set, &f_eq);
                            let ma = helicoid_qp::margin::friction_margin(&case.set, &loads, &reference.forces);
                            let mb = helicoid_qp::margin::friction_margin(&case.set, &loads, &out.forces);
                            prop_assert!(mb >= ma.max(0.0) - 1e-5, "margin {} below min_interaction's {}", mb, ma);
                        }
                    } else {
                        agrees_with_reference(&case.set, &w, &out, &r)?;
                    }
                }
            }
        }
    }
}
