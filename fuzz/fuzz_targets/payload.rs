//! Arbitrary bytes as an iceoryx2 ContactState through validation and the node's
//! controller: no panic, every published value finite, stance forces inside their
//! cones whenever the status promises it. A byte after the payload steers half of the
//! inputs past the stamp, sequence and contact-count checks into the allocator.
#![no_main]

use helicoid_ipc::ContactState;
use helicoid_node::config::{NodeConfig, DEFAULT_CONFIG};
use helicoid_node::controller::Controller;
use helicoid_node::result::TickResult;
use libfuzzer_sys::fuzz_target;
use std::cell::RefCell;

thread_local! {
    static CTRL: RefCell<(Controller, u64)> = RefCell::new((Controller::new(&NodeConfig::from_yaml(DEFAULT_CONFIG).unwrap()).unwrap(), 0));
}

fuzz_target!(|data: &[u8]| {
    let size = std::mem::size_of::<ContactState>();
    if data.len() < size {
        return;
    }
    // SAFETY: ContactState is plain old data of f64, u64, u32 and u8 fields (repr(C),
    // no padding, every bit pattern a valid value); read unaligned from the input.
    let mut s: ContactState = unsafe { std::ptr::read_unaligned(data.as_ptr() as *const ContactState) };
    let _ = s.validate();
    let steer = data.get(size).copied().unwrap_or(0);
    CTRL.with(|c| {
        let (ctrl, now) = &mut *c.borrow_mut();
        *now += 1_000_000;
        if steer & 1 == 1 {
            s.stamp_ns = *now;
            s.sequence = *now;
        }
        if steer & 2 == 2 {
            s.contact_count = 6;
        }
        let mut out = TickResult::default();
        ctrl.step(Some(&s), *now, 0, &mut out);
        let finite = |v: &nalgebra::Vector3<f64>| v.iter().all(|x| x.is_finite());
        assert!(out
            .forces
            .iter()
            .chain(&out.equilibrating)
            .chain(&out.interaction)
            .chain(&out.positions)
            .all(finite));
        assert!(out.normal_force.iter().chain(&out.utilization).all(|x| x.is_finite()));
        assert!(finite(&out.residual.force) && finite(&out.residual.torque));
        assert!(out.solve_time_us.is_finite());
        use helicoid_node::result::Status::{Degraded, FastPath, Solved};
        if matches!(out.status, FastPath | Solved | Degraded) {
            // The default config's limits: 2 to 150 N; the allocator's tolerance.
            let tol = 1e-5 * 150.0;
            for i in 0..out.contact_count {
                if out.in_contact[i] {
                    let (f, n) = (out.forces[i], out.normals[i]);
                    let fn_ = n.dot(&f);
                    let ft = (f - n * fn_).norm();
                    assert!(ft - out.usable_mu[i] * fn_ <= tol, "cone {i}: {:?}", out);
                    assert!((2.0 - tol..=150.0 + tol).contains(&fn_), "limits {i}: {:?}", out);
                } else {
                    assert_eq!(out.forces[i], nalgebra::Vector3::zeros());
                }
            }
        }
    });
});
