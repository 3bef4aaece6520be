//! Arbitrary bytes as an iceoryx2 ContactState (payload version 1) or ContactStateV2
//! (version 2: when the input holds one and its first four bytes are the version 2)
//! through validation and the node's controller: no panic, every published value finite,
//! stance forces inside their cones and normal ranges (a valid v2 range replaces the
//! configured one) whenever the status promises it. A byte after the payload steers half
//! of the inputs past the stamp, sequence and contact-count checks into the allocator.
#![no_main]

use helicoid_ipc::{ContactState, ContactStateV2, CONTACT_STATE_V2_VERSION, MAX_CONTACTS};
use helicoid_node::config::{NodeConfig, DEFAULT_CONFIG};
use helicoid_node::controller::{Controller, Input};
use helicoid_node::result::TickResult;
use libfuzzer_sys::fuzz_target;
use std::cell::RefCell;

thread_local! {
    /// The controller, the clock, and the normal ranges of the last answer computed.
    static CTRL: RefCell<(Controller, u64, [(f64, f64); MAX_CONTACTS])> = RefCell::new((Controller::new(&NodeConfig::from_yaml(DEFAULT_CONFIG).unwrap()).unwrap(), 0, [(2.0, 150.0); MAX_CONTACTS]));
}

/// Plain old data read from fuzz bytes.
enum Sample {
    V1(ContactState),
    V2(ContactStateV2),
}

fuzz_target!(|data: &[u8]| {
    let v2_size = std::mem::size_of::<ContactStateV2>();
    let is_v2 = data.len() >= v2_size && data[..4] == CONTACT_STATE_V2_VERSION.to_le_bytes();
    let size = if is_v2 { v2_size } else { std::mem::size_of::<ContactState>() };
    if data.len() < size {
        return;
    }
    // SAFETY: ContactState and ContactStateV2 are plain old data of f64, u64, u32 and u8
    // fields (repr(C), no padding, every bit pattern a valid value); read unaligned.
    let mut sample = unsafe {
        if is_v2 {
            Sample::V2(std::ptr::read_unaligned(data.as_ptr() as *const ContactStateV2))
        } else {
            Sample::V1(std::ptr::read_unaligned(data.as_ptr() as *const ContactState))
        }
    };
    let steer = data.get(size).copied().unwrap_or(0);
    CTRL.with(|c| {
        let (ctrl, now, answered_ranges) = &mut *c.borrow_mut();
        *now += 1_000_000;
        macro_rules! steer {
            ($s:expr) => {{
                let _ = $s.validate();
                if steer & 1 == 1 {
                    $s.stamp_ns = *now;
                    $s.sequence = *now;
                }
                if steer & 2 == 2 {
                    $s.contact_count = 6;
                }
            }};
        }
        // The normal-force range each contact must meet: the configured 2 to 150 N, or a
        // valid sample's own v2 range.
        let mut ranges = [(2.0, 150.0); MAX_CONTACTS];
        let input = match &mut sample {
            Sample::V1(s) => {
                steer!(s);
                Input::V1(s)
            }
            Sample::V2(s) => {
                steer!(s);
                for (r, c) in ranges.iter_mut().zip(s.contacts.iter()) {
                    if let Some(range) = c.normal_range() {
                        *r = range;
                    }
                }
                Input::V2(s)
            }
        };
        let mut out = TickResult::default();
        ctrl.step_input(Some(input), *now, 0, &mut out);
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
        // A status repeated from an earlier sample (this one refused or stale) met that
        // sample's ranges.
        if ctrl.answered() {
            *answered_ranges = ranges;
        }
        let ranges = *answered_ranges;
        if matches!(out.status, FastPath | Solved | Degraded) {
            // The allocator's tolerance, relative to the largest limit.
            let tol = 1e-5 * ranges.iter().map(|r| r.1).fold(150.0, f64::max);
            for i in 0..out.contact_count {
                if out.in_contact[i] {
                    let (f, n) = (out.forces[i], out.normals[i]);
                    let fn_ = n.dot(&f);
                    let ft = (f - n * fn_).norm();
                    assert!(ft - out.usable_mu[i] * fn_ <= tol, "cone {i}: {:?}", out);
                    let (mut lo, hi) = ranges[i];
                    // A degraded answer may give up a normal_min the leg's motors cannot
                    // hold (torque limits win, see helicoid_qp::cone::torque_normal_cap).
                    if out.status == Degraded && out.has_leg[i] {
                        lo = 0.0;
                    }
                    assert!((lo - tol..=hi + tol).contains(&fn_), "limits {i}: {:?}", out);
                } else {
                    assert_eq!(out.forces[i], nalgebra::Vector3::zeros());
                }
            }
        }
    });
});
