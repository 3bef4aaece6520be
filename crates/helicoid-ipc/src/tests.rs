use core::mem::{align_of, offset_of, size_of};
use std::sync::atomic::{AtomicU32, Ordering};

use iceoryx2::prelude::{SemanticString, ZeroCopySend};

use crate::*;

/// An iceoryx2 prefix no other test or process uses. Dropping it removes the prefix's
/// persistent 16-byte "global management segment" (`/dev/shm/<prefix>…node.0_10_0.global_mgmt`),
/// which iceoryx2 creates per prefix and never removes itself; declare it *before* the clients
/// so that it is dropped after them.
pub(crate) struct TestPrefix(pub String);

impl TestPrefix {
    pub(crate) fn new(tag: &str) -> Self {
        static N: AtomicU32 = AtomicU32::new(0);
        Self(format!(
            "hxut_{}_{}_{}_{}_",
            tag,
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed),
            monotonic_now_ns() % 1_000_000_007
        ))
    }
}

impl Drop for TestPrefix {
    fn drop(&mut self) {
        let mut config = crate::iceoryx2_config().0.clone();
        config.global.prefix = iceoryx2::prelude::FileName::new(self.0.as_bytes()).unwrap();
        // SAFETY: the prefix is unique to this test and all its nodes are gone.
        let _ = unsafe { iceoryx2::testing::remove_global_mgmt_segment::<IpcService>(&config) };
    }
}

#[test]
fn layout_sizes_and_offsets() {
    assert_eq!(size_of::<ContactSample>(), 64);
    assert_eq!(size_of::<ContactState>(), 584);
    assert_eq!(size_of::<ForceSetpoints>(), 432);
    assert_eq!(align_of::<ContactState>(), 8);
    assert_eq!(align_of::<ForceSetpoints>(), 8);
    assert_eq!(offset_of!(ContactSample, mu), 56);
    assert_eq!(offset_of!(ContactState, contacts), 72);
    assert_eq!(offset_of!(ContactState, wrench_torque), 48);
    assert_eq!(offset_of!(ForceSetpoints, in_contact), 360);
    assert_eq!(offset_of!(ForceSetpoints, solve_time_us), 424);
}

#[test]
fn type_names() {
    // SAFETY: type_name has no preconditions; it is `unsafe` only to discourage overriding.
    unsafe {
        assert_eq!(<ContactState as ZeroCopySend>::type_name(), CONTACT_STATE_TYPE_NAME);
        assert_eq!(<ForceSetpoints as ZeroCopySend>::type_name(), FORCE_SETPOINTS_TYPE_NAME);
    }
    assert_eq!(CONTACT_STATE_TYPE_NAME, "helicoid::ContactState");
    assert_eq!(FORCE_SETPOINTS_TYPE_NAME, "helicoid::ForceSetpoints");
}

#[test]
fn byte_image_of_a_contact_state() {
    let mut s = ContactState::standing_hexapod(4.4);
    s.sequence = 0x0102_0304_0506_0708;
    s.contacts[2].has_mu = 1;
    s.contacts[2].mu = 0.3;
    // SAFETY: ContactState is repr(C) without implicit padding: every byte is initialised.
    let bytes: &[u8] =
        unsafe { core::slice::from_raw_parts((&s as *const ContactState).cast::<u8>(), size_of::<ContactState>()) };
    assert_eq!(&bytes[0..4], &1u32.to_le_bytes());
    assert_eq!(&bytes[4..8], &6u32.to_le_bytes());
    assert_eq!(&bytes[8..16], &0x0102_0304_0506_0708u64.to_le_bytes());
    assert_eq!(&bytes[40..48], &(4.4f64 * 9.81).to_le_bytes());
    let c2 = 72 + 2 * 64;
    assert_eq!(&bytes[c2..c2 + 8], &(-0.25f64).to_le_bytes());
    assert_eq!(bytes[c2 + 48], 1);
    assert_eq!(bytes[c2 + 49], 1);
    assert_eq!(&bytes[c2 + 56..c2 + 64], &0.3f64.to_le_bytes());
}

#[test]
fn status_codes() {
    let mut out = ForceSetpoints::default();
    assert_eq!(out.status(), Some(Status::NoInput));
    for code in 0..8u32 {
        out.status = code;
        let st = out.status().unwrap();
        assert_eq!(st.code() as u32, code);
        out.set_status(st);
        assert_eq!(out.status, code);
    }
    out.status = 8;
    assert_eq!(out.status(), None);
}

#[test]
fn validate_accepts_standing_hexapod_and_flight() {
    assert_eq!(ContactState::standing_hexapod(4.4).validate(), Ok(()));
    assert_eq!(ContactState::default().validate(), Ok(()));
    let mut s = ContactState::standing_hexapod(4.4);
    // Swing foot with a zero normal is fine.
    s.contacts[1].in_contact = 0;
    s.contacts[1].normal = [0.0; 3];
    // Entries past contact_count are ignored.
    s.contacts[7].position = [f64::NAN; 3];
    s.contacts[7].in_contact = 9;
    // mu = 0 override is allowed (frictionless contact).
    s.contacts[0].has_mu = 1;
    s.contacts[0].mu = 0.0;
    assert_eq!(s.validate(), Ok(()));
}

#[test]
fn validate_rejects() {
    let base = ContactState::standing_hexapod(4.4);

    let mut s = base;
    s.version = 2;
    assert_eq!(
        s.validate(),
        Err(PayloadError::UnknownVersion { found: 2, expected: 1 })
    );

    let mut s = base;
    s.contact_count = 9;
    assert_eq!(s.validate(), Err(PayloadError::TooManyContacts(9)));

    let mut s = base;
    s.wrench_force[1] = f64::NAN;
    assert_eq!(
        s.validate(),
        Err(PayloadError::NonFinite {
            field: PayloadField::WrenchForce,
            contact: None
        })
    );

    let mut s = base;
    s.wrench_torque[2] = f64::NEG_INFINITY;
    assert_eq!(
        s.validate(),
        Err(PayloadError::NonFinite {
            field: PayloadField::WrenchTorque,
            contact: None
        })
    );

    let mut s = base;
    s.contacts[3].position[0] = f64::INFINITY;
    assert_eq!(
        s.validate(),
        Err(PayloadError::NonFinite {
            field: PayloadField::Position,
            contact: Some(3)
        })
    );

    let mut s = base;
    s.contacts[4].normal[2] = f64::NAN;
    assert_eq!(
        s.validate(),
        Err(PayloadError::NonFinite {
            field: PayloadField::Normal,
            contact: Some(4)
        })
    );

    let mut s = base;
    s.contacts[5].normal = [0.0, 0.0, 1e-9];
    assert_eq!(s.validate(), Err(PayloadError::ZeroNormal { contact: 5 }));

    let mut s = base;
    s.contacts[0].in_contact = 2;
    assert_eq!(
        s.validate(),
        Err(PayloadError::InvalidFlag {
            field: PayloadField::InContact,
            contact: 0,
            value: 2
        })
    );

    let mut s = base;
    s.contacts[1].has_mu = 255;
    assert_eq!(
        s.validate(),
        Err(PayloadError::InvalidFlag {
            field: PayloadField::HasMu,
            contact: 1,
            value: 255
        })
    );

    let mut s = base;
    s.contacts[2].has_mu = 1;
    s.contacts[2].mu = f64::NAN;
    assert_eq!(
        s.validate(),
        Err(PayloadError::NonFinite {
            field: PayloadField::Mu,
            contact: Some(2)
        })
    );

    let mut s = base;
    s.contacts[2].has_mu = 1;
    s.contacts[2].mu = -0.1;
    assert_eq!(s.validate(), Err(PayloadError::NegativeMu { contact: 2 }));

    // A NaN mu without the override flag is ignored.
    let mut s = base;
    s.contacts[2].mu = f64::NAN;
    assert_eq!(s.validate(), Ok(()));

    // Error messages name the problem.
    assert_eq!(
        PayloadError::NonFinite {
            field: PayloadField::Normal,
            contact: Some(4)
        }
        .to_string(),
        "non-finite value in contacts[4].normal"
    );
}

// The clients can move to another thread: checked at compile time, not by a test.
const _: () = {
    const fn is_send<T: Send>() {}
    is_send::<ContactStatePublisher>();
    is_send::<ContactStateSubscriber>();
    is_send::<ForceSetpointsPublisher>();
    is_send::<ForceSetpointsSubscriber>();
};

#[test]
fn default_settings() {
    let c = ServiceConfig::default();
    assert_eq!(c.service_name, "helicoid/contact_state");
    assert_eq!(c.prefix, None);
    assert_eq!(
        (
            c.history_size,
            c.subscriber_max_buffer_size,
            c.max_publishers,
            c.max_subscribers
        ),
        (1, 4, 2, 8)
    );
    assert!(!c.handle_signals);
    assert_eq!(ServiceConfig::foot_forces().service_name, "helicoid/foot_forces");
}

fn state(seq: u64) -> ContactState {
    let mut s = ContactState::standing_hexapod(4.4);
    s.sequence = seq;
    s.stamp_ns = monotonic_now_ns();
    s.wrench_torque = [seq as f64, 0.5, -0.25];
    s
}

#[test]
fn roundtrip_latest_drains_older_samples() {
    let prefix_rt = TestPrefix::new("rt");
    let cfg = ServiceConfig::contact_state().prefix(prefix_rt.0.clone());
    let mut sub = ContactStateSubscriber::new(&cfg).unwrap();
    let publisher = ContactStatePublisher::new(&cfg).unwrap();
    assert_eq!(sub.latest().unwrap(), None);
    assert_eq!(sub.publisher_count(), 1);
    assert_eq!(publisher.subscriber_count(), 1);

    for seq in 1..=3 {
        assert_eq!(publisher.publish(&state(seq)).unwrap(), 1);
    }
    let got = sub.latest().unwrap().expect("a sample");
    assert_eq!(got.sequence, 3);
    assert_eq!(got.wrench_torque, [3.0, 0.5, -0.25]);
    assert_eq!(got.contacts, state(3).contacts);
    let st = sub.stats();
    assert_eq!(
        (st.received, st.skipped, st.last_skipped, st.sequence_gaps),
        (3, 2, 2, 0)
    );
    assert_eq!(sub.latest().unwrap(), None);
    assert_eq!(sub.stats().last_skipped, 0);

    // Overflow of the 4-sample buffer: the oldest are overwritten and show up as gaps.
    for seq in 4..=10 {
        publisher.publish(&state(seq)).unwrap();
    }
    let got = sub.latest().unwrap().unwrap();
    assert_eq!(got.sequence, 10);
    let st = sub.stats();
    assert_eq!(st.received, 3 + 4, "buffer holds 4");
    assert_eq!(st.sequence_gaps, 3, "samples 4, 5, 6 were overwritten");
    assert_eq!(st.last_sequence, Some(10));

    // next_sample() returns every queued sample in order.
    for seq in 11..=13 {
        publisher.publish(&state(seq)).unwrap();
    }
    for seq in 11..=13 {
        assert_eq!(sub.next_sample().unwrap().unwrap().sequence, seq);
    }
    assert_eq!(sub.next_sample().unwrap(), None);
}

#[test]
fn a_publish_signals_waiting_subscribers() {
    use std::time::{Duration, Instant};
    let prefix = TestPrefix::new("sig");
    let cfg = ServiceConfig::contact_state().prefix(prefix.0.clone());
    let mut sub = ContactStateSubscriber::new(&cfg).unwrap();
    let publisher = ContactStatePublisher::new(&cfg).unwrap();

    // Nothing published: the wait runs to its timeout and reports no signal.
    let t = Instant::now();
    assert!(!sub.wait_for_signal(Duration::from_millis(20)).unwrap());
    assert!(
        t.elapsed() >= Duration::from_millis(19),
        "returned early: {:?}",
        t.elapsed()
    );
    assert!(!sub.wait_for_signal(Duration::ZERO).unwrap());

    // A signal given before the wait is kept: the wait returns at once, and consumes it
    // (two publishes, one wake-up).
    publisher.publish(&state(1)).unwrap();
    publisher.publish(&state(2)).unwrap();
    let t = Instant::now();
    assert!(sub.wait_for_signal(Duration::from_secs(5)).unwrap());
    assert!(t.elapsed() < Duration::from_secs(4));
    assert_eq!(sub.latest().unwrap().unwrap().sequence, 2);
    assert!(!sub.wait_for_signal(Duration::ZERO).unwrap(), "both signals consumed");

    // Another thread publishes while this one sleeps: the wait wakes long before its timeout.
    let publisher = std::thread::scope(|scope| {
        let waiter = scope.spawn(|| {
            let t = Instant::now();
            let signalled = sub.wait_for_signal(Duration::from_secs(10)).unwrap();
            (signalled, t.elapsed())
        });
        std::thread::sleep(Duration::from_millis(30));
        publisher.publish(&state(3)).unwrap();
        let (signalled, waited) = waiter.join().unwrap();
        assert!(signalled);
        assert!(
            waited >= Duration::from_millis(25) && waited < Duration::from_secs(9),
            "{waited:?}"
        );
        publisher
    });
    assert_eq!(sub.latest().unwrap().unwrap().sequence, 3);
    drop(publisher);
}

#[test]
fn late_subscriber_gets_history_sample() {
    let prefix_hist = TestPrefix::new("hist");
    let cfg = ServiceConfig::foot_forces().prefix(prefix_hist.0.clone());
    let publisher = ForceSetpointsPublisher::new(&cfg).unwrap();
    let mut out = ForceSetpoints {
        input_sequence: 42,
        ..Default::default()
    };
    out.forces[5] = [1.0, -2.0, 3.5];
    out.set_status(Status::Solved);
    assert_eq!(publisher.publish(&out).unwrap(), 0);

    let mut sub = ForceSetpointsSubscriber::new(&cfg).unwrap();
    // History is delivered when the publisher next updates its connections (on send).
    out.input_sequence = 43;
    publisher.publish(&out).unwrap();
    let got = sub.latest().unwrap().unwrap();
    assert_eq!(got.input_sequence, 43);
    assert_eq!(got.forces[5], [1.0, -2.0, 3.5]);
    assert_eq!(got.status(), Some(Status::Solved));
    assert_eq!(sub.stats().received, 2, "history sample 42 plus 43");
}

#[test]
fn prefixes_isolate() {
    let prefix_iso_a = TestPrefix::new("isoA");
    let prefix_iso_b = TestPrefix::new("isoB");
    let a = ServiceConfig::contact_state().prefix(prefix_iso_a.0.clone());
    let b = ServiceConfig::contact_state().prefix(prefix_iso_b.0.clone());
    let publisher = ContactStatePublisher::new(&a).unwrap();
    let mut sub_b = ContactStateSubscriber::new(&b).unwrap();
    assert_eq!(publisher.publish(&state(1)).unwrap(), 0);
    assert_eq!(sub_b.latest().unwrap(), None);
    assert_eq!(sub_b.publisher_count(), 0);
}

#[test]
fn mismatched_settings_are_refused() {
    let prefix_mis = TestPrefix::new("mis");
    let cfg = ServiceConfig::contact_state().prefix(prefix_mis.0.clone());
    let _publisher = ContactStatePublisher::new(&cfg).unwrap();
    let mut bigger = cfg.clone();
    bigger.subscriber_max_buffer_size = 16;
    match ContactStateSubscriber::new(&bigger) {
        Err(IpcError::Service { .. }) => {}
        Err(e) => panic!("unexpected error {e}"),
        Ok(_) => panic!("an opener asking for a larger buffer must be refused"),
    }
    // Same name, other payload type.
    match ForceSetpointsSubscriber::new(&cfg) {
        Err(IpcError::Service { .. }) => {}
        Err(e) => panic!("unexpected error {e}"),
        Ok(_) => panic!("a different payload type must be refused"),
    }
}

#[test]
fn invalid_names_are_reported() {
    let prefix_bad = TestPrefix::new("bad");
    let cfg = ServiceConfig::contact_state().prefix("bad/prefix");
    assert!(matches!(
        ContactStatePublisher::new(&cfg),
        Err(IpcError::InvalidPrefix { .. })
    ));
    let cfg = ServiceConfig::contact_state()
        .service_name("")
        .prefix(prefix_bad.0.clone());
    assert!(matches!(
        ContactStatePublisher::new(&cfg),
        Err(IpcError::InvalidServiceName { .. })
    ));
}

// ---------------------------------------------------------------------------------------------
// Payload version 2
// ---------------------------------------------------------------------------------------------

#[test]
fn v2_layout_and_type_names() {
    assert_eq!(size_of::<ContactSampleV2>(), 176);
    assert_eq!(size_of::<ContactStateV2>(), 1480);
    assert_eq!(align_of::<ContactStateV2>(), 8);
    assert_eq!(offset_of!(ContactSampleV2, has_normal_range), 50);
    assert_eq!(offset_of!(ContactSampleV2, has_leg), 51);
    assert_eq!(offset_of!(ContactSampleV2, normal_min), 64);
    assert_eq!(offset_of!(ContactSampleV2, jacobian), 80);
    assert_eq!(offset_of!(ContactSampleV2, torque_max), 152);
    assert_eq!(offset_of!(ContactStateV2, contacts), 72);
    // SAFETY: type_name has no preconditions.
    unsafe {
        assert_eq!(
            <ContactStateV2 as ZeroCopySend>::type_name(),
            CONTACT_STATE_V2_TYPE_NAME
        );
        assert_eq!(
            <ContactSampleV2 as ZeroCopySend>::type_name(),
            "helicoid::ContactSampleV2"
        );
    }
    assert_eq!(CONTACT_STATE_V2_TYPE_NAME, "helicoid::ContactStateV2");
    assert_eq!(CONTACT_STATE_V2_VERSION, 2);
    assert_eq!(
        ServiceConfig::contact_state_v2().service_name,
        "helicoid/contact_state_v2"
    );
    assert_eq!(DEFAULT_CONTACT_STATE_V2_SERVICE, "helicoid/contact_state_v2");
}

fn v2_leg() -> helicoid::Leg {
    helicoid::Leg::new(
        nalgebra::Matrix3::new(0.0, 0.1, 0.2, -0.1, 0.0, 0.3, 0.05, -0.2, 0.0),
        nalgebra::Vector3::new(5.0, 6.0, 7.0),
    )
}

#[test]
fn v2_byte_image_and_leg_round_trip() {
    let mut s = ContactStateV2::standing_hexapod(4.4);
    s.version = CONTACT_STATE_V2_VERSION;
    s.sequence = 77;
    s.contacts[3].set_normal_range(Some((1.5, 20.0)));
    s.contacts[3].set_leg(Some(&v2_leg()));
    // SAFETY: ContactStateV2 is repr(C) without implicit padding: every byte is initialised.
    let bytes: &[u8] =
        unsafe { core::slice::from_raw_parts((&s as *const ContactStateV2).cast::<u8>(), size_of::<ContactStateV2>()) };
    assert_eq!(&bytes[0..4], &2u32.to_le_bytes());
    assert_eq!(&bytes[4..8], &6u32.to_le_bytes());
    let c3 = 72 + 3 * 176;
    assert_eq!(&bytes[c3..c3 + 8], &0.25f64.to_le_bytes());
    assert_eq!(bytes[c3 + 48], 1);
    assert_eq!((bytes[c3 + 49], bytes[c3 + 50], bytes[c3 + 51]), (0, 1, 1));
    assert_eq!(&bytes[c3 + 52..c3 + 56], &[0; 4]);
    assert_eq!(&bytes[c3 + 64..c3 + 72], &1.5f64.to_le_bytes());
    assert_eq!(&bytes[c3 + 72..c3 + 80], &20.0f64.to_le_bytes());
    // J[1][2] = 0.3 at 80 + 8 (3·1 + 2), row-major.
    assert_eq!(&bytes[c3 + 80 + 8 * 5..c3 + 80 + 8 * 6], &0.3f64.to_le_bytes());
    assert_eq!(&bytes[c3 + 80 + 8 * 7..c3 + 80 + 8 * 8], &(-0.2f64).to_le_bytes());
    assert_eq!(&bytes[c3 + 152 + 16..c3 + 176], &7.0f64.to_le_bytes());
    assert_eq!(s.contacts[3].leg(), Some(v2_leg()));
    assert_eq!(s.contacts[3].normal_range(), Some((1.5, 20.0)));
    assert_eq!(s.contacts[2].leg(), None);
    assert_eq!(s.contacts[2].normal_range(), None);
    assert_eq!(s.validate(), Ok(()));
    s.contacts[3].set_leg(None);
    s.contacts[3].set_normal_range(None);
    assert_eq!(s.contacts[3], ContactSampleV2::stance(HEXAPOD_FEET[3], [0.0, 0.0, 1.0]));
}

#[test]
fn v2_from_v1_keeps_every_v1_field() {
    let mut v1 = ContactState::standing_hexapod(3.0);
    v1.sequence = 9;
    v1.stamp_ns = 123;
    v1.wrench_torque = [1.0, 2.0, 3.0];
    v1.contacts[1].has_mu = 1;
    v1.contacts[1].mu = 0.3;
    v1.contacts[4].in_contact = 0;
    let v2 = ContactStateV2::from_v1(&v1);
    assert_eq!(v2.version, 2);
    assert_eq!(
        (
            v2.contact_count,
            v2.sequence,
            v2.stamp_ns,
            v2.wrench_force,
            v2.wrench_torque
        ),
        (
            v1.contact_count,
            v1.sequence,
            v1.stamp_ns,
            v1.wrench_force,
            v1.wrench_torque
        )
    );
    for (a, b) in v1.contacts.iter().zip(v2.contacts.iter()) {
        assert_eq!(
            (a.position, a.normal, a.in_contact, a.has_mu, a.mu),
            (b.position, b.normal, b.in_contact, b.has_mu, b.mu)
        );
        assert_eq!((b.has_normal_range, b.has_leg), (0, 0));
    }
    assert_eq!(v2.contacts[1].mu_override(), Some(0.3));
    assert!(!v2.contacts[4].is_in_contact());
    assert_eq!(v2.validate(), Ok(()));
}

#[test]
fn v2_validate_accepts_edges_and_ignores_unflagged_fields() {
    let mut s = ContactStateV2::standing_hexapod(4.4);
    // Range edges: [0, 0] (unloaded foot) and [0, 1e8]; a singular Jacobian; the largest limit.
    s.contacts[0].set_normal_range(Some((0.0, 0.0)));
    s.contacts[1].set_normal_range(Some((0.0, helicoid::FORCE_LIMIT)));
    s.contacts[2].set_leg(Some(&helicoid::Leg::new(
        nalgebra::Matrix3::zeros(),
        nalgebra::Vector3::repeat(helicoid::JOINT_TORQUE_LIMIT),
    )));
    s.contacts[3].set_leg(Some(&helicoid::Leg::new(
        nalgebra::Matrix3::repeat(-helicoid::JACOBIAN_LIMIT),
        nalgebra::Vector3::repeat(1e-9),
    )));
    // Garbage behind a 0 flag, and past contact_count.
    s.contacts[4].normal_min = f64::NAN;
    s.contacts[4].jacobian = [f64::INFINITY; 9];
    s.contacts[5].torque_max = [-1.0; 3];
    s.contacts[7].has_leg = 9;
    assert_eq!(s.validate(), Ok(()));
    // The wrong version for the type is refused in both directions.
    let mut w = s;
    w.version = 1;
    assert_eq!(
        w.validate(),
        Err(PayloadError::UnknownVersion { found: 1, expected: 2 })
    );
    assert_eq!(
        w.validate().unwrap_err().to_string(),
        "unknown ContactStateV2 version 1 (expected 2)"
    );
    let mut v1 = ContactState::standing_hexapod(1.0);
    v1.version = 2;
    assert_eq!(
        v1.validate().unwrap_err().to_string(),
        "unknown ContactState version 2 (expected 1)"
    );
}

#[test]
fn v2_validate_rejects_with_contact_and_field() {
    let base = ContactStateV2::standing_hexapod(4.4);
    let check = |mutate: &dyn Fn(&mut ContactStateV2), want: PayloadError, text: &str| {
        let mut s = base;
        mutate(&mut s);
        assert_eq!(s.validate(), Err(want), "{text}");
        assert_eq!(want.to_string(), text);
    };
    check(
        &|s| s.contacts[2].has_leg = 2,
        PayloadError::InvalidFlag {
            field: PayloadField::HasLeg,
            contact: 2,
            value: 2,
        },
        "contacts[2].has_leg = 2, expected 0 or 1",
    );
    check(
        &|s| s.contacts[5].has_normal_range = 255,
        PayloadError::InvalidFlag {
            field: PayloadField::HasNormalRange,
            contact: 5,
            value: 255,
        },
        "contacts[5].has_normal_range = 255, expected 0 or 1",
    );
    check(
        &|s| s.contacts[1].set_normal_range(Some((f64::NAN, 5.0))),
        PayloadError::NonFinite {
            field: PayloadField::NormalMin,
            contact: Some(1),
        },
        "non-finite value in contacts[1].normal_min",
    );
    check(
        &|s| s.contacts[1].set_normal_range(Some((0.0, f64::INFINITY))),
        PayloadError::NonFinite {
            field: PayloadField::NormalMax,
            contact: Some(1),
        },
        "non-finite value in contacts[1].normal_max",
    );
    check(
        &|s| s.contacts[0].set_normal_range(Some((-1.0, 5.0))),
        PayloadError::OutOfRange {
            field: PayloadField::NormalMin,
            contact: 0,
        },
        "contacts[0].normal_min outside [0, 1e8] N",
    );
    check(
        &|s| s.contacts[0].set_normal_range(Some((0.0, 2e8))),
        PayloadError::OutOfRange {
            field: PayloadField::NormalMax,
            contact: 0,
        },
        "contacts[0].normal_max outside [0, 1e8] N",
    );
    check(
        &|s| s.contacts[3].set_normal_range(Some((10.0, 5.0))),
        PayloadError::InvertedNormalRange { contact: 3 },
        "contacts[3].normal_min exceeds normal_max",
    );
    check(
        &|s| {
            s.contacts[4].set_leg(Some(&v2_leg()));
            s.contacts[4].jacobian[7] = f64::NAN;
        },
        PayloadError::NonFinite {
            field: PayloadField::Jacobian,
            contact: Some(4),
        },
        "non-finite value in contacts[4].jacobian",
    );
    check(
        &|s| {
            s.contacts[4].set_leg(Some(&v2_leg()));
            s.contacts[4].jacobian[0] = -100.5;
        },
        PayloadError::OutOfRange {
            field: PayloadField::Jacobian,
            contact: 4,
        },
        "contacts[4].jacobian has an entry beyond ±100 m (JACOBIAN_LIMIT)",
    );
    check(
        &|s| {
            s.contacts[4].set_leg(Some(&v2_leg()));
            s.contacts[4].torque_max[1] = f64::NEG_INFINITY;
        },
        PayloadError::NonFinite {
            field: PayloadField::TorqueMax,
            contact: Some(4),
        },
        "non-finite value in contacts[4].torque_max",
    );
    for bad in [0.0, -5.0, 1.5e6] {
        check(
            &|s| {
                s.contacts[4].set_leg(Some(&v2_leg()));
                s.contacts[4].torque_max[2] = bad;
            },
            PayloadError::OutOfRange {
                field: PayloadField::TorqueMax,
                contact: 4,
            },
            "contacts[4].torque_max outside (0, 1e6] N·m",
        );
    }
    // The checks shared with version 1 apply to version 2 unchanged.
    check(
        &|s| s.contacts[5].normal = [0.0; 3],
        PayloadError::ZeroNormal { contact: 5 },
        "contacts[5].normal is (near) zero for a contact in stance",
    );
    check(
        &|s| s.contact_count = 9,
        PayloadError::TooManyContacts(9),
        "contact_count 9 exceeds MAX_CONTACTS = 8",
    );
    check(
        &|s| {
            s.contacts[2].has_mu = 1;
            s.contacts[2].mu = -0.1;
        },
        PayloadError::NegativeMu { contact: 2 },
        "contacts[2].mu is negative",
    );
}

const _: () = {
    const fn is_send<T: Send>() {}
    is_send::<ContactStateV2Publisher>();
    is_send::<ContactStateV2Subscriber>();
};

#[test]
fn v2_roundtrip_on_its_own_service_beside_v1() {
    use std::time::Duration;
    let prefix = TestPrefix::new("v2");
    let v1_cfg = ServiceConfig::contact_state().prefix(prefix.0.clone());
    let v2_cfg = ServiceConfig::contact_state_v2().prefix(prefix.0.clone());
    let mut sub2 = ContactStateV2Subscriber::new(&v2_cfg).unwrap();
    let mut sub1 = ContactStateSubscriber::new(&v1_cfg).unwrap();
    let pub2 = ContactStateV2Publisher::new(&v2_cfg).unwrap();
    let mut s = ContactStateV2::standing_hexapod(4.4);
    s.sequence = 5;
    s.stamp_ns = monotonic_now_ns();
    s.contacts[0].set_normal_range(Some((0.0, 0.0)));
    s.contacts[1].set_leg(Some(&v2_leg()));
    assert_eq!(pub2.publish(&s).unwrap(), 1);
    assert!(sub2.wait_for_signal(Duration::from_secs(5)).unwrap());
    assert_eq!(sub2.latest().unwrap(), Some(s));
    assert_eq!(sub2.stats().last_sequence, Some(5));
    assert_eq!(sub1.latest().unwrap(), None, "v1 subscribers do not see v2 samples");
    assert!(!sub1.wait_for_signal(Duration::ZERO).unwrap());
    // Same service name, the other version's type: refused.
    match ContactStateSubscriber::new(&v2_cfg) {
        Err(IpcError::Service { .. }) => {}
        Err(e) => panic!("unexpected error {e}"),
        Ok(_) => panic!("a v1 subscriber on the v2 service must be refused"),
    }
}
