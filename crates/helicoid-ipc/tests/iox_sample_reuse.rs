//! The semantics of helicoid's iceoryx2 patch (third_party/iceoryx2/PATCHES.md): a publisher
//! keeps one sample shared state and reuses it for the next loan once no sample refers to it.
//! Pinned here, through the raw iceoryx2 API, for both service types (`ipc_threadsafe`, which
//! helicoid uses, and `ipc`):
//! * a sample held while others are loaned and sent is not aliased by them: each subscriber
//!   sees the payload its sample was written with, in send order;
//! * every loan is returned when its sample is sent or dropped unsent (with
//!   `max_loaned_samples(2)`, thousands of publishes never hit `ExceedsMaxLoans`);
//! * a publisher shared by threads (`ipc_threadsafe`) delivers every sample intact, in order.

use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::LoanError;
use iceoryx2::prelude::*;

use helicoid_ipc::{iceoryx2_config, monotonic_now_ns};

type Payload = [u64; 4];

fn payload(tag: u64) -> Payload {
    [tag, !tag, tag.wrapping_mul(0x9e37_79b9_7f4a_7c15), 0xfeed]
}

fn intact(p: &Payload) -> u64 {
    assert_eq!(
        *p,
        payload(p[0]),
        "a received sample is not the one its publisher wrote"
    );
    p[0]
}

/// A node on a unique prefix; removes the prefix's global management segment afterwards.
struct Domain<S: Service> {
    node: Option<Node<S>>,
    config: iceoryx2::config::Config,
}

impl<S: Service> Domain<S> {
    fn new(tag: &str) -> Self {
        let prefix = format!(
            "hxsr_{tag}_{}_{}_",
            std::process::id(),
            monotonic_now_ns() % 1_000_000_007
        );
        let mut config = iceoryx2_config().0.clone();
        config.global.prefix = FileName::new(prefix.as_bytes()).unwrap();
        let node = NodeBuilder::new()
            .config(&config)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<S>()
            .unwrap();
        Self {
            node: Some(node),
            config,
        }
    }

    fn service(&self, max_loans: usize) -> (Publisher<S, Payload, ()>, Subscriber<S, Payload, ()>) {
        let service = self
            .node
            .as_ref()
            .unwrap()
            .service_builder(&"helicoid/test/sample_reuse".try_into().unwrap())
            .publish_subscribe::<Payload>()
            .subscriber_max_buffer_size(64)
            .history_size(0)
            .open_or_create()
            .unwrap();
        let subscriber = service.subscriber_builder().buffer_size(64).create().unwrap();
        let publisher = service
            .publisher_builder()
            .max_loaned_samples(max_loans)
            .create()
            .unwrap();
        (publisher, subscriber)
    }
}

impl<S: Service> Drop for Domain<S> {
    fn drop(&mut self) {
        drop(self.node.take());
        // SAFETY: unique prefix, its only node has been dropped.
        let _ = unsafe { iceoryx2::testing::remove_global_mgmt_segment::<S>(&self.config) };
    }
}

fn drain<S: Service>(subscriber: &Subscriber<S, Payload, ()>) -> Vec<u64> {
    let mut got = Vec::new();
    while let Some(sample) = subscriber.receive().unwrap() {
        got.push(intact(sample.payload()));
    }
    got
}

fn held_sample_is_not_aliased<S: Service>(tag: &str) {
    let domain = Domain::<S>::new(tag);
    let (publisher, subscriber) = domain.service(3);
    for round in 0..50u64 {
        let base = 100 * round;
        // A is loaned (the publisher's kept shared state, when it is free) and held ...
        let a = publisher.loan_uninit().unwrap().write_payload(payload(base + 1));
        // ... while B and C are loaned, written and sent ...
        let b = publisher.loan_uninit().unwrap().write_payload(payload(base + 2));
        b.send().unwrap();
        let c = publisher.loan_uninit().unwrap().write_payload(payload(base + 3));
        c.send().unwrap();
        assert_eq!(*a.payload(), payload(base + 1), "the held sample was overwritten");
        // ... and a sample dropped unsent returns its loan too.
        drop(publisher.loan_uninit().unwrap().write_payload(payload(base + 4)));
        a.send().unwrap();
        // Every loan was returned: the next loans succeed up to the limit, then fail.
        let held: Vec<_> = (0..3).map(|_| publisher.loan_uninit().unwrap()).collect();
        assert!(matches!(publisher.loan_uninit(), Err(LoanError::ExceedsMaxLoans)));
        drop(held);
        assert_eq!(drain(&subscriber), [base + 2, base + 3, base + 1]);
    }
    // Steady publishing keeps returning the loans (max 3 loans, thousands of publishes).
    for i in 0..5_000u64 {
        publisher.send_copy(payload(i)).unwrap();
        if i % 16 == 15 {
            assert_eq!(drain(&subscriber), (i - 15..=i).collect::<Vec<_>>());
        }
    }
}

#[test]
fn held_sample_is_not_aliased_ipc_threadsafe() {
    held_sample_is_not_aliased::<iceoryx2::service::ipc_threadsafe::Service>("ts");
}

#[test]
fn held_sample_is_not_aliased_ipc() {
    held_sample_is_not_aliased::<iceoryx2::service::ipc::Service>("st");
}

/// Two threads publish through one `Publisher<ipc_threadsafe>` (it is `Sync`), holding their
/// samples for a moment, while the main thread receives; samples are sent on one thread and
/// their shared state is reused by loans on the other. The publishers keep fewer samples in
/// flight than the subscriber's queue holds (32 of 64), so none is overwritten however the
/// threads are scheduled, and every sample must arrive, intact and in order. (They wait
/// outside iceoryx2, and stop if the receiver does: a publisher blocked in a full queue would
/// hang the test when the receiver fails.)
#[test]
fn shared_publisher_across_threads() {
    use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
    type S = iceoryx2::service::ipc_threadsafe::Service;
    let domain = Domain::<S>::new("mt");
    let (publisher, subscriber) = domain.service(4);
    const PER_THREAD: u64 = 4_000;
    const IN_FLIGHT: u64 = 32;
    let (sent, taken, stop) = (AtomicU64::new(0), AtomicU64::new(0), AtomicBool::new(false));
    /// Tells the publishers to stop when the receiving loop ends, by success or panic.
    struct StopOnDrop<'a>(&'a AtomicBool);
    impl Drop for StopOnDrop<'_> {
        fn drop(&mut self) {
            self.0.store(true, Ordering::Relaxed);
        }
    }
    let mut last = [None::<u64>; 2];
    let mut received = 0u64;
    std::thread::scope(|scope| {
        for t in 0..2u64 {
            let (publisher, sent, taken, stop) = (&publisher, &sent, &taken, &stop);
            scope.spawn(move || {
                for i in 0..PER_THREAD {
                    while sent.load(Ordering::Acquire) - taken.load(Ordering::Acquire) >= IN_FLIGHT {
                        if stop.load(Ordering::Relaxed) {
                            return;
                        }
                        std::thread::yield_now();
                    }
                    let sample = loop {
                        match publisher.loan_uninit() {
                            Ok(s) => break s,
                            Err(LoanError::ExceedsMaxLoans) => std::thread::yield_now(),
                            Err(e) => panic!("loan failed: {e:?}"),
                        }
                    };
                    let sample = sample.write_payload(payload((t << 32) | i));
                    if i % 7 == 0 {
                        std::thread::yield_now();
                    }
                    sent.fetch_add(1, Ordering::AcqRel);
                    sample.send().unwrap();
                }
            });
        }
        let _stop = StopOnDrop(&stop);
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
        while std::time::Instant::now() < deadline {
            for v in drain(&subscriber) {
                let (t, i) = ((v >> 32) as usize, v & 0xffff_ffff);
                // Per thread, every sample arrives, in send order.
                let expected = last[t].map_or(0, |l| l + 1);
                assert_eq!(i, expected, "thread {t}: sample {i} after {:?}", last[t]);
                last[t] = Some(i);
                received += 1;
                taken.fetch_add(1, Ordering::AcqRel);
            }
            if last == [Some(PER_THREAD - 1); 2] {
                break;
            }
            std::thread::yield_now();
        }
    });
    assert_eq!(last, [Some(PER_THREAD - 1); 2], "received {received} samples");
    assert_eq!(received, 2 * PER_THREAD);
}
