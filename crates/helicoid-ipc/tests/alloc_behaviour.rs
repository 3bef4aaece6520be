//! Heap use of the steady-state calls, measured with a counting global allocator that counts the
//! heap operations (alloc, realloc, dealloc) made by *this thread* while counting is on.
//!
//! Facts pinned here (iceoryx2 0.10 with helicoid's patch, third_party/iceoryx2/PATCHES.md):
//! * `latest()` / `next_sample()` (i.e. `Subscriber::receive` + dropping the sample): **no** heap
//!   operation, whether a sample is queued or not.
//! * `publish()` (`loan_uninit` → `write_payload` → `send`), of a `ContactStatePublisher` and a
//!   `ForceSetpointsPublisher`, after a warm-up publish: **no** heap operation either. The
//!   published iceoryx2 0.10 `loan_uninit` allocated the sample's reference-counted shared state
//!   each time (one `Arc::new` and one free per publish, eclipse-iceoryx/iceoryx2#101); the
//!   patched publisher reuses one that it created with the port. `send_copy` goes through the
//!   same loan.
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use iceoryx2::prelude::SemanticString;

use helicoid_ipc::{
    monotonic_now_ns, ContactState, ContactStatePublisher, ContactStateSubscriber, ForceSetpoints,
    ForceSetpointsPublisher, ForceSetpointsSubscriber, ServiceConfig,
};

struct Counting;

thread_local! {
    static ON: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<u64> = const { Cell::new(0) };
}

fn note() {
    if ON.with(|on| on.get()) {
        COUNT.with(|c| c.set(c.get() + 1));
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        note();
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn count<R>(f: impl FnOnce() -> R) -> (R, u64) {
    COUNT.with(|c| c.set(0));
    ON.with(|on| on.set(true));
    let r = f();
    ON.with(|on| on.set(false));
    (r, COUNT.with(|c| c.get()))
}

/// Removes the prefix's persistent global management segment after the clients are gone.
struct PrefixCleanup(String);

impl Drop for PrefixCleanup {
    fn drop(&mut self) {
        let mut config = iceoryx2::config::Config::global_config().clone();
        config.global.prefix = iceoryx2::prelude::FileName::new(self.0.as_bytes()).unwrap();
        // SAFETY: unique prefix, every node of it has been dropped.
        let _ = unsafe { iceoryx2::testing::remove_global_mgmt_segment::<helicoid_ipc::IpcService>(&config) };
    }
}

#[test]
fn steady_state_heap_use() {
    let prefix = format!("hxna_{}_{}_", std::process::id(), monotonic_now_ns() % 1_000_000_007);
    let _cleanup = PrefixCleanup(prefix.clone());
    let in_cfg = ServiceConfig::contact_state().prefix(prefix.clone());
    let out_cfg = ServiceConfig::foot_forces().prefix(prefix);
    let mut sub = ContactStateSubscriber::new(&in_cfg).unwrap();
    let publisher = ContactStatePublisher::new(&in_cfg).unwrap();
    let out_pub = ForceSetpointsPublisher::new(&out_cfg).unwrap();
    let mut out_sub = ForceSetpointsSubscriber::new(&out_cfg).unwrap();

    let mut state = ContactState::standing_hexapod(4.4);
    let out = ForceSetpoints::default();
    // Warm-up: the first send/receive establishes the connections (allocates).
    for i in 0..10 {
        state.sequence = i;
        publisher.publish(&state).unwrap();
        sub.latest().unwrap();
        out_pub.publish(&out).unwrap();
        out_sub.latest().unwrap();
    }

    const TICKS: u64 = 10_000;
    let mut publishes = 0u64;
    let mut contact_publish_ops = 0u64;
    let mut setpoint_publish_ops = 0u64;
    let mut receive_ops = 0u64;
    let mut received = 0u64;
    for i in 10..10 + TICKS {
        state.sequence = i;
        state.stamp_ns = monotonic_now_ns();
        let ((), ops) = count(|| {
            publisher.publish(&state).unwrap();
            if i % 3 == 0 {
                publisher.publish(&state).unwrap();
            }
        });
        publishes += 1 + u64::from(i % 3 == 0);
        contact_publish_ops += ops;

        let (got, ops) = count(|| {
            let s = sub.latest().unwrap();
            // Empty poll too.
            assert!(sub.latest().unwrap().is_none());
            s
        });
        receive_ops += ops;
        let s = got.expect("a sample each tick");
        s.validate().unwrap();
        received += 1;

        let ((), ops) = count(|| {
            out_pub
                .publish(&ForceSetpoints {
                    input_sequence: s.sequence,
                    ..out
                })
                .unwrap();
        });
        publishes += 1;
        setpoint_publish_ops += ops;
        let (got, ops) = count(|| {
            let r = out_sub.next_sample().unwrap();
            assert!(out_sub.latest().unwrap().is_none());
            r
        });
        receive_ops += ops;
        assert_eq!(got.unwrap().input_sequence, i);
        received += 1;
    }
    assert_eq!(received, 2 * TICKS);
    assert!(sub.stats().skipped >= TICKS / 3);
    eprintln!(
        "heap operations: receive side {receive_ops} in {} calls; publish side {contact_publish_ops} (ContactState) + {setpoint_publish_ops} (ForceSetpoints) in {publishes} publishes",
        4 * TICKS
    );
    assert_eq!(receive_ops, 0, "latest()/next_sample() must not touch the heap");
    assert_eq!(
        contact_publish_ops, 0,
        "ContactStatePublisher::publish() touched the heap in steady state"
    );
    assert_eq!(
        setpoint_publish_ops, 0,
        "ForceSetpointsPublisher::publish() touched the heap in steady state"
    );
}

/// `wait_for_signal`: a wait that a signal ends, a wait that times out, and a wait that finds a
/// signal already given make no heap operation; nor does the drain after each.
#[test]
fn waiting_for_a_signal_does_not_touch_the_heap() {
    use std::time::Duration;
    let prefix = format!("hxnw_{}_{}_", std::process::id(), monotonic_now_ns() % 1_000_000_007);
    let _cleanup = PrefixCleanup(prefix.clone());
    let cfg = ServiceConfig::contact_state().prefix(prefix);
    let mut sub = ContactStateSubscriber::new(&cfg).unwrap();
    let publisher = ContactStatePublisher::new(&cfg).unwrap();
    let own = ContactStatePublisher::new(&cfg).unwrap();
    let state = ContactState::standing_hexapod(4.4);
    for _ in 0..3 {
        publisher.publish(&state).unwrap();
        own.publish(&state).unwrap();
        sub.wait_for_signal(Duration::from_millis(1)).unwrap();
        sub.latest().unwrap();
    }
    let (mut ops, mut signalled, mut timeouts) = (0, 0, 0);
    std::thread::scope(|scope| {
        let (tx, rx) = std::sync::mpsc::sync_channel::<bool>(0);
        scope.spawn(move || {
            // A peer thread publishes when told to (true), or stays quiet (false).
            while let Ok(publish) = rx.recv() {
                std::thread::sleep(Duration::from_micros(300));
                if publish {
                    publisher.publish(&state).unwrap();
                }
            }
        });
        for i in 0..300 {
            // A peer's publish during the wait, none (the wait times out), or this thread's
            // own publish before it (the wait returns at once).
            let cross_thread = i % 3 == 0;
            let quiet = i % 3 == 1;
            if i % 3 == 2 {
                own.publish(&state).unwrap();
            }
            tx.send(cross_thread).unwrap();
            let (got, n) = count(|| {
                let got = sub
                    .wait_for_signal(Duration::from_millis(if quiet { 1 } else { 500 }))
                    .unwrap();
                (got, sub.latest().unwrap().is_some())
            });
            ops += n;
            signalled += got.0 as u32;
            timeouts += (!got.0) as u32;
            if !quiet {
                assert!(got.0 && got.1, "tick {i}: the publish woke the wait");
            }
        }
    });
    eprintln!("wait_for_signal: {ops} heap operations, {signalled} signalled, {timeouts} timed out");
    assert!(
        signalled >= 100 && timeouts >= 100,
        "{signalled} signalled, {timeouts} timeouts"
    );
    assert_eq!(ops, 0, "wait_for_signal + latest must not touch the heap");
}
