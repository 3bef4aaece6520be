//! Arbitrary contact sets and wrenches through the core and the allocator: no panic;
//! every output finite; inside every cone, limit and joint-torque limit whenever the status
//! promises it.
#![no_main]

use arbitrary::Arbitrary;
use helicoid::{Contact, ContactSet, Leg, Wrench};
use nalgebra::Matrix3;
use helicoid_qp::{cone, Allocation, Allocator, AllocatorConfig, Status};
use libfuzzer_sys::fuzz_target;
use nalgebra::Vector3;
use std::cell::RefCell;

#[derive(Arbitrary, Debug)]
struct In {
    /// Position, normal, μ, safety, normal_min, normal_max, stance, and a leg (Jacobian
    /// row-major, torque limits).
    contacts: Vec<([f64; 3], [f64; 3], f64, f64, f64, f64, bool, Option<([f64; 9], [f64; 3])>)>,
    force: [f64; 3],
    torque: [f64; 3],
}

thread_local! {
    static ALLOC: RefCell<Allocator> = RefCell::new(Allocator::new(&AllocatorConfig { time_budget_us: 1e6, ..AllocatorConfig::default() }).unwrap());
}

fuzz_target!(|input: In| {
    let mut set: ContactSet = ContactSet::new();
    for (p, n, mu, s, lo, hi, stance, leg) in input.contacts.iter().take(10) {
        let c = Contact {
            name: Default::default(),
            position: Vector3::from(*p),
            normal: Vector3::from(*n),
            mu: *mu,
            friction_safety: *s,
            normal_min: *lo,
            normal_max: *hi,
            in_contact: *stance,
            leg: leg.map(|(j, t)| Leg::new(Matrix3::from_row_slice(&j), Vector3::from(t))),
        };
        // Invalid contacts must be refused with an error, never admitted.
        let _ = set.push(c);
    }
    let w = Wrench::new(Vector3::from(input.force), Vector3::from(input.torque));
    let mut out = Allocation::default();
    ALLOC.with(|a| {
        let Ok(report) = a.borrow_mut().allocate(&set, &w, &mut out) else {
            return;
        };
        let finite = |v: &Vector3<f64>| v.iter().all(|x| x.is_finite());
        assert!(out
            .forces
            .iter()
            .chain(&out.equilibrating)
            .chain(&out.interaction)
            .all(finite));
        assert!(out.normal_force.iter().chain(&out.utilization).all(|x| x.is_finite()));
        assert!(out.joint_torques.iter().all(finite) && out.torque_utilization.iter().all(|x| x.is_finite()));
        assert!(finite(&report.residual.force) && finite(&report.residual.torque));
        assert!(report.solve_time_us.is_finite());
        if matches!(report.status, Status::FastPath | Status::Solved | Status::Degraded) {
            let scale = set.iter().map(|c| c.normal_max).fold(1.0, f64::max);
            for (c, f) in set.iter().zip(&out.forces) {
                if c.in_contact {
                    // A degraded answer gives up a normal_min the leg's motors cannot hold
                    // (down to cone::torque_normal_cap): torque limits win.
                    let mut k = *c;
                    if report.status == Status::Degraded {
                        k.normal_min = k.normal_min.min(cone::torque_normal_cap(c));
                    }
                    assert!(cone::violation(&k, f) <= 1e-5 * scale, "{:?} {:?} {:?}", report, c, f);
                    if let (Some(v), Some(leg)) = (cone::torque_violation(c, f), &c.leg) {
                        assert!(v <= 1e-5 * leg.torque_max.max().max(1.0), "{:?} {:?} {:?}", report, c, f);
                    }
                }
            }
        }
    });
});
