//! The per-tick path of the node under a counting global allocator, over 10,000
//! ticks after warm-up: read (iceoryx2 `latest`) → update (`Controller::step`) →
//! write (`fill_setpoints`, iceoryx2 `publish`, the wait-free slot to the ROS thread).
//! No tick allocates (0 allocations per tick), iceoryx2 `publish` included (the workspace's
//! iceoryx2 reuses the sample's shared state instead of a per-loan `Arc`, upstream
//! eclipse-iceoryx/iceoryx2#101: third_party/iceoryx2): the fast path, the exact path and Clarabel's solves included (the
//! workspace's Clarabel keeps its timer tree between solves: third_party/clarabel). The ticks run once with the shipped
//! configuration (solver ticks answered by the exact path) and once with the exact
//! path off (answered by Clarabel).

use helicoid_ipc::{
    ContactState, ContactStatePublisher, ContactStateSubscriber, ForceSetpoints, ForceSetpointsPublisher, ServiceConfig,
};
use helicoid_node::config::{NodeConfig, DEFAULT_CONFIG};
use helicoid_node::controller::Controller;
use helicoid_node::node::fill_setpoints;
use helicoid_node::result::{Status, TickResult};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);
thread_local! {
    /// Counting is on only on the test's thread, between the marks around the tick:
    /// the test harness and iceoryx2's own threads allocate elsewhere.
    static COUNTING: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if COUNTING.with(|c| c.get()) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        if COUNTING.with(|c| c.get()) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn the_tick_allocates_only_what_is_documented() {
    let prefix = format!("hlcalloc{}_", std::process::id());
    let mut cfg = NodeConfig::from_yaml(DEFAULT_CONFIG).unwrap();
    let mut shipped = Controller::new(&cfg).unwrap();
    cfg.allocator.exact.enabled = false;
    let mut clarabel_only = Controller::new(&cfg).unwrap();
    let in_cfg = ServiceConfig::contact_state().prefix(prefix.clone());
    let out_cfg = ServiceConfig::foot_forces().prefix(prefix.clone());
    let publisher = ContactStatePublisher::new(&in_cfg).unwrap();
    let mut sub = ContactStateSubscriber::new(&in_cfg).unwrap();
    let out_pub = ForceSetpointsPublisher::new(&out_cfg).unwrap();
    let (mut slot_in, _slot_out) = triple_buffer::TripleBuffer::new(&TickResult::default()).split();
    let mut result = TickResult::default();
    let mut setpoints = ForceSetpoints::default();

    // Inputs prepared beforehand: standing (fast path), a lateral push on ice under
    // the middle feet (a solve), swing phases, a rejected sample, a stale one.
    let base = ContactState::standing_hexapod(20.0);
    let mut inputs = Vec::with_capacity(10_100);
    for k in 0..10_100u64 {
        let mut s = base;
        s.sequence = k + 1;
        s.stamp_ns = 1_000_000 * (k + 1);
        match k % 10 {
            3 | 4 => {
                s.wrench_force[1] = 60.0;
                for i in [1, 4] {
                    s.contacts[i].has_mu = 1;
                    s.contacts[i].mu = 0.15;
                }
            }
            5 => {
                for i in [1, 3, 5] {
                    s.contacts[i].in_contact = 0;
                }
            }
            7 => s.wrench_force[2] = f64::NAN,
            8 => s.sequence = 1,
            _ => {}
        }
        inputs.push(s);
    }

    let (mut solves, mut exact, mut publishes) = (0usize, 0usize, 0usize);
    let mut tick = |ctrl: &mut Controller,
                    k: usize,
                    counting: bool,
                    solves: &mut usize,
                    exact: &mut usize,
                    publishes: &mut usize| {
        publisher.publish(&inputs[k]).unwrap(); // the test's publisher, not the tick
        COUNTING.with(|c| c.set(counting));
        let sample = sub.latest().unwrap();
        ctrl.step(sample.as_ref(), 1_000_000 * (k as u64 + 1), 0, &mut result);
        fill_setpoints(&result, &mut setpoints);
        out_pub.publish(&setpoints).unwrap();
        slot_in.write(result);
        COUNTING.with(|c| c.set(false));
        if counting {
            *publishes += 1;
            if result.iterations > 0 && result.status != Status::RejectedInput {
                *solves += 1;
            }
            *exact += result.exact as usize;
        }
    };
    for ctrl in [&mut shipped, &mut clarabel_only] {
        for k in 0..100 {
            tick(ctrl, k, false, &mut solves, &mut exact, &mut publishes);
        }
    }
    ALLOCS.store(0, Ordering::Relaxed);
    for k in 100..5_100 {
        tick(&mut shipped, k, true, &mut solves, &mut exact, &mut publishes);
    }
    let (exact_allocs, exact_publishes, exact_solves) = (ALLOCS.load(Ordering::Relaxed), publishes, solves);
    for k in 5_100..10_100 {
        tick(&mut clarabel_only, k, true, &mut solves, &mut exact, &mut publishes);
    }
    let allocs = ALLOCS.load(Ordering::Relaxed);
    println!("{publishes} ticks, {exact} exact answers, {solves} Clarabel solves, {allocs} allocations");
    assert!(exact > 800, "the exact path was exercised ({exact})");
    assert_eq!(
        exact_allocs, 0,
        "the shipped configuration's {exact_publishes} ticks ({exact_solves} solves)"
    );
    assert!(solves > 800, "the Clarabel path was exercised ({solves})");
    assert_eq!(allocs, 0, "allocations in {publishes} ticks ({solves} Clarabel solves)");
    drop((publisher, sub, out_pub));
    // SAFETY: unique prefix, every port of it dropped above.
    unsafe { helicoid_ipc::remove_prefix_segment(&prefix) };
}
