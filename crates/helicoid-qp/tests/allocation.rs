//! Optimality (KKT from Clarabel's primal and dual solution, checked against the
//! problem rebuilt here from the contacts), property tests over random stance sets,
//! slopes and friction, and persistent-versus-fresh agreement. The exact path is off
//! where a test reads Clarabel's own solution (`tests/exact.rs` tests it against
//! Clarabel).

mod common;

use common::*;
use helicoid::{ContactSet, EquilibratingOperator, Wrench};
use helicoid_qp::{cone, Allocation, Allocator, AllocatorConfig, Stage, Status};
use nalgebra::Vector3;
use proptest::prelude::*;

/// Default settings with a budget large enough for a loaded test machine: these
/// tests are about answers, not time.
fn relaxed() -> AllocatorConfig {
    AllocatorConfig {
        time_budget_us: 1e6,
        ..AllocatorConfig::default()
    }
}

/// Clarabel alone, at its defaults' budget relaxed.
fn clarabel() -> AllocatorConfig {
    let mut c = relaxed();
    c.exact.enabled = false;
    c
}

fn hexapod_on(angle: f64, mu: f64) -> ContactSet<CAP> {
    let pts: Vec<_> = HEXAPOD.iter().map(|p| Vector3::from(*p)).collect();
    let normals = vec![slope_normal(angle, 0.0); 6];
    contacts(&pts, &normals, &[mu; 6], 0.0, 150.0)
}

/// 20° slope in a body frame aligned with the ground: gravity appears tilted, the
/// field gives every foot the same tangential share tan 20° = 0.36, and two feet
/// stand on ice (μ 0.2). Interaction forces must move their load to the others.
#[test]
fn ice_on_a_slope_needs_interaction_forces_and_is_optimal() {
    let pts: Vec<_> = HEXAPOD.iter().map(|p| Vector3::from(*p)).collect();
    let mu = [0.8, 0.2, 0.8, 0.8, 0.2, 0.8];
    let set = contacts(&pts, &[Vector3::z(); 6], &mu, 0.0, 150.0);
    let g = nalgebra::Rotation3::new(Vector3::x() * 20f64.to_radians()) * Vector3::new(0.0, 0.0, 196.2);
    let w = Wrench::new(g, Vector3::zeros());
    let mut alloc: Allocator<CAP> = Allocator::new(&tight_clarabel()).unwrap();
    let mut out = Allocation::default();
    let r = alloc.allocate(&set, &w, &mut out).unwrap();
    assert_eq!((r.status, r.stage), (Status::Solved, Stage::Primary), "{r:?}");
    assert!(r.max_violation < 1e-6, "{r:?}");
    assert!(max_rel_residual(&set, &out.forces, &w) < 1e-6);
    check_kkt(&alloc, &set, &w, &out, 1e-6);
    // The ice feet sit on their cone surface; the field alone would have slipped.
    let op = EquilibratingOperator::new(&set);
    let mut f_eq = [Vector3::zeros(); CAP];
    op.field(&w, &mut f_eq).unwrap();
    for i in [1, 4] {
        assert!(
            cone::utilization(set.get(i).unwrap(), &f_eq[i]) > 1.2,
            "{}",
            cone::utilization(set.get(i).unwrap(), &f_eq[i])
        );
        assert!((out.utilization[i] - 1.0).abs() < 1e-4, "{}", out.utilization[i]);
    }
    // The equilibrating part of the answer is the field; the interaction part moved it.
    for (e, f) in out.equilibrating.iter().zip(&f_eq) {
        assert!((e - f).norm() < 1e-6);
    }
    assert!(out.interaction.iter().map(|v| v.norm()).sum::<f64>() > 1.0);
    // Standing upright on the same feet: the field is inside every cone.
    let upright = Wrench::new(Vector3::new(0.0, 0.0, 196.2), Vector3::zeros());
    let r = alloc.allocate(&set, &upright, &mut out).unwrap();
    assert_eq!((r.status, r.iterations), (Status::FastPath, 0));
}

#[test]
fn downward_pull_is_infeasible_and_degraded_keeps_the_cones() {
    let set = hexapod_on(0.0, 0.6);
    let w = Wrench::new(Vector3::new(0.0, 0.0, -50.0), Vector3::new(2.0, 0.0, 0.0));
    let mut alloc: Allocator<CAP> = Allocator::new(&relaxed()).unwrap();
    let mut out = Allocation::default();
    let r = alloc.allocate(&set, &w, &mut out).unwrap();
    assert_eq!(r.status, Status::Degraded, "{r:?}");
    assert!(r.max_violation <= 1e-6);
    // Nothing can pull: the best vertical force is zero, so the residual is −50 N.
    assert!((r.residual.force.z + 50.0).abs() < 1e-3, "{:?}", r.residual);
    assert!(out.forces.iter().all(|v| v.iter().all(|x| x.is_finite())));
}

/// Found by the `allocate` fuzz target: one nearly frictionless foot (μ s ≈ 2e-7, at
/// most 0.15 N) asked for 8578 N·m of yaw. Clarabel's tolerance, relative to that
/// scale, left the degraded answer 0.27 mN outside the cone. Such a μ is now refused
/// (below `MU_MIN`); at the smallest accepted μ s the allocator still keeps the cone,
/// clipping what the solver leaves outside.
#[test]
fn an_extreme_demand_on_a_nearly_frictionless_foot_stays_inside_the_cone() {
    let mut c = helicoid::Contact {
        name: Default::default(),
        position: Vector3::new(2.705689811944757e-305, 3.0517578125e-5, 0.0004767922794117647),
        normal: Vector3::new(0.00023839613970588235, 0.0004767922794117647, 0.00014684340533088235),
        mu: 0.0004767922794117647,
        friction_safety: 0.0004767922794117647,
        normal_min: 1.1391278118307234e-302,
        normal_max: 0.1484375,
        in_contact: true,
        leg: None,
    };
    let mut set: ContactSet<CAP> = ContactSet::new();
    assert!(matches!(
        set.push(c),
        Err(helicoid::InputError::OutOfRange {
            field: helicoid::Quantity::Mu,
            ..
        })
    ));
    c.mu = helicoid::MU_MIN;
    c.friction_safety = helicoid::FRICTION_SAFETY_MIN;
    set.push(c).unwrap();
    let w = Wrench::new(
        Vector3::new(0.0004767924017423548, 0.0004767922226086884, 0.00047679227918706943),
        Vector3::new(0.0004767922794117647, 0.0004767922794117647, -8577.50588235317),
    );
    let mut alloc: Allocator<CAP> = Allocator::new(&relaxed()).unwrap();
    let mut out = Allocation::default();
    let r = alloc.allocate(&set, &w, &mut out).unwrap();
    assert_eq!(r.status, Status::Degraded, "{r:?}");
    let k = set.get(0).unwrap();
    // Within the clip tolerance (1e-6 N per N of normal_max, at least 1 N).
    assert!(cone::violation(k, &out.forces[0]) <= 1e-6, "{r:?} {:?}", out.forces[0]);
    assert!(r.max_violation <= 1e-6, "{r:?}");
}

#[test]
fn vertical_force_has_priority_over_yaw() {
    // A yaw moment beyond what friction allows, with weight support that is feasible.
    let set = hexapod_on(0.0, 0.3);
    let w = Wrench::new(Vector3::new(0.0, 0.0, 196.2), Vector3::new(0.0, 0.0, 40.0));
    let mut alloc: Allocator<CAP> = Allocator::new(&relaxed()).unwrap();
    let mut out = Allocation::default();
    let r = alloc.allocate(&set, &w, &mut out).unwrap();
    assert_eq!(r.status, Status::Degraded, "{r:?}");
    assert!(r.residual.force.z.abs() < 0.05, "vertical force kept: {:?}", r.residual);
    assert!(r.residual.torque.z.abs() > 1.0, "yaw given up: {:?}", r.residual);
}

#[test]
fn degenerate_stance_goes_to_the_degraded_stage() {
    // Two feet: no moment about their line.
    let pts = [Vector3::new(0.2, 0.0, 0.0), Vector3::new(-0.2, 0.0, 0.0)];
    let set = contacts(&pts, &[Vector3::z(); 2], &[0.6; 2], 0.0, 200.0);
    let w = Wrench::new(Vector3::new(0.0, 0.0, 100.0), Vector3::new(3.0, 0.0, 0.0));
    let mut alloc: Allocator<CAP> = Allocator::new(&relaxed()).unwrap();
    let mut out = Allocation::default();
    let r = alloc.allocate(&set, &w, &mut out).unwrap();
    assert_eq!((r.status, r.stage), (Status::Degraded, Stage::Degraded));
    assert!((r.residual.torque.x - 3.0).abs() < 1e-3);
    assert!(r.residual.force.z.abs() < 1e-3);
}

#[test]
fn timeout_falls_back_inside_the_cones() {
    let set = hexapod_on(0.0, 0.2);
    let mut cfg = AllocatorConfig::default();
    cfg.exact.enabled = false; // it would answer in time
    cfg.time_budget_us = 10.0; // far too short for a Clarabel solve on this machine
    let mut alloc: Allocator<CAP> = Allocator::new(&cfg).unwrap();
    let mut out = Allocation::default();
    let w = Wrench::new(Vector3::new(30.0, 10.0, 196.2), Vector3::new(1.0, 1.0, 2.0));
    let r = alloc.allocate(&set, &w, &mut out).unwrap();
    assert_eq!(r.status, Status::Timeout, "{r:?}");
    assert!(r.max_violation <= 1e-6, "{r:?}");
    // The budget cut the solve short: fewer iterations than the same solve given time.
    let mut full: Allocator<CAP> = Allocator::new(&clarabel()).unwrap();
    let f = full.allocate(&set, &w, &mut Allocation::default()).unwrap();
    assert_eq!(f.status, Status::Solved, "{f:?}");
    assert!(r.iterations < f.iterations, "{r:?} against {f:?}");
}

#[test]
fn without_cones_the_field_is_returned_as_is() {
    let pts: Vec<_> = HEXAPOD.iter().map(|p| Vector3::from(*p)).collect();
    let set = contacts(&pts, &[Vector3::z(); 6], &[0.8, 0.2, 0.8, 0.8, 0.2, 0.8], 0.0, 150.0);
    let g = nalgebra::Rotation3::new(Vector3::x() * 20f64.to_radians()) * Vector3::new(0.0, 0.0, 196.2);
    let w = Wrench::new(g, Vector3::zeros());
    let mut cfg = relaxed();
    cfg.friction_cones = false;
    let mut alloc: Allocator<CAP> = Allocator::new(&cfg).unwrap();
    let mut out = Allocation::default();
    let r = alloc.allocate(&set, &w, &mut out).unwrap();
    assert_eq!((r.status, r.iterations), (Status::FastPath, 0));
    assert!(r.max_violation > 0.0, "the ice feet are outside their cones");
    assert!(out.utilization[1] > 1.0);
    assert!(out.interaction.iter().all(|v| v.norm() < 1e-9));
}

#[test]
fn invalid_wrench_is_an_error() {
    let set = hexapod_on(0.0, 0.6);
    let mut alloc: Allocator<CAP> = Allocator::new(&relaxed()).unwrap();
    let mut out = Allocation::default();
    let w = Wrench::new(Vector3::new(f64::NAN, 0.0, 1.0), Vector3::zeros());
    assert!(alloc.allocate(&set, &w, &mut out).is_err());
}

#[test]
fn more_contacts_than_the_programs_hold_is_an_error() {
    let set = hexapod_on(0.0, 0.6);
    let mut alloc: Allocator<CAP> = Allocator::with_contacts(&relaxed(), 4).unwrap();
    let mut out = Allocation::default();
    let w = Wrench::new(Vector3::new(0.0, 0.0, 100.0), Vector3::zeros());
    assert_eq!(
        alloc.allocate(&set, &w, &mut out),
        Err(helicoid::InputError::TooManyContacts { capacity: 4 })
    );
    assert!(Allocator::<CAP>::with_contacts(&relaxed(), 9).is_err());
    assert!(Allocator::<CAP>::with_contacts(&relaxed(), 0).is_err());
}

#[test]
fn invalid_settings_are_refused() {
    let cfg = AllocatorConfig {
        time_budget_us: f64::NAN,
        ..AllocatorConfig::default()
    };
    assert!(Allocator::<CAP>::new(&cfg).is_err());
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn feasible_demands_are_met_inside_the_cones(case in feasible_case(), sized in any::<bool>()) {
        // Programs built for the capacity (8) or for the hexapod's six legs.
        let mut alloc: Allocator<CAP> =
            if sized { Allocator::with_contacts(&clarabel(), 6).unwrap() } else { Allocator::new(&clarabel()).unwrap() };
        let mut out = Allocation::default();
        let r = alloc.allocate(&case.set, &case.w, &mut out).unwrap();
        prop_assert!(matches!(r.status, Status::FastPath | Status::Solved), "{:?}", r);
        let scale = 150.0;
        prop_assert!(r.max_violation <= 1e-6 * scale, "{:?}", r);
        prop_assert!(max_rel_residual(&case.set, &out.forces, &case.w) < 1e-6, "{:?}", r);
        for (i, c) in case.set.iter().enumerate() {
            if !c.in_contact { prop_assert_eq!(out.forces[i], Vector3::zeros()); }
            prop_assert!(out.utilization[i] <= 1.0 + 1e-6);
        }
        if r.status == Status::Solved {
            // Optimality from the dual solution.
            check_kkt(&alloc, &case.set, &case.w, &out, 1e-5);
        }
    }

    #[test]
    fn infeasible_demands_degrade_inside_the_cones(case in feasible_case(), push in 1.0..4.0f64, pull in any::<bool>()) {
        // Either pull on the ground, or ask for more than every normal-force limit allows.
        let w = if pull {
            Wrench::new(Vector3::new(0.0, 0.0, -20.0 * push), case.w.torque)
        } else {
            Wrench::new(case.w.force + Vector3::new(0.0, 0.0, 6.0 * 150.0 * push), case.w.torque)
        };
        let mut alloc: Allocator<CAP> = Allocator::new(&relaxed()).unwrap();
        let mut out = Allocation::default();
        let r = alloc.allocate(&case.set, &w, &mut out).unwrap();
        prop_assert_eq!(r.status, Status::Degraded, "{:?}", r);
        prop_assert!(r.max_violation <= 1e-6 * 150.0, "{:?}", r);
        prop_assert!(r.residual.max_abs() > 1.0);
        prop_assert!(out.forces.iter().all(|v| v.iter().all(|x| x.is_finite())));
    }

    /// One allocator updated in place across a sequence of problems agrees with an
    /// allocator built fresh for each (Clarabel updated in place; the exact path
    /// warm-started from the previous answer against a cold one).
    #[test]
    fn persistent_solver_matches_a_fresh_one(cases in prop::collection::vec(feasible_case(), 4), lateral in prop::collection::vec(-80.0..80.0f64, 4), exact in any::<bool>()) {
        let mut cfg = tight_clarabel();
        cfg.exact.enabled = exact;
        let mut persistent: Allocator<CAP> = Allocator::new(&cfg).unwrap();
        for (case, lat) in cases.iter().zip(&lateral) {
            // Push the demand outside the field's cones so the solver runs.
            let w = Wrench::new(case.w.force + Vector3::new(*lat, 0.0, 0.0), case.w.torque);
            let (mut a, mut b) = (Allocation::default(), Allocation::default());
            let ra = persistent.allocate(&case.set, &w, &mut a).unwrap();
            let mut fresh: Allocator<CAP> = Allocator::new(&cfg).unwrap();
            let rb = fresh.allocate(&case.set, &w, &mut b).unwrap();
            prop_assert_eq!(ra.status, rb.status);
            for i in 0..CAP {
                prop_assert!((a.forces[i] - b.forces[i]).amax() <= 1e-7 * 150.0, "{} vs {}", a.forces[i], b.forces[i]);
            }
        }
    }
}
