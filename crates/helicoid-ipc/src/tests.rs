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
    assert_eq!(s.validate(), Err(PayloadError::UnknownVersion(2)));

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
