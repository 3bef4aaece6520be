//! Heap allocations per allocation, counted by a global allocator: after warm-up none on
//! any path — the fast path, the exact path, warm Clarabel solves (primary and degraded
//! stage, with the workspace's patched Clarabel: third_party/clarabel/PATCHES.md), with
//! joint-torque limits active, the friction-margin program (switched to live, its first
//! solve included) and the fallbacks after a budget runs out (docs/reliability.md).

mod common;

use helicoid::{ContactSet, Wrench};
use helicoid_qp::{Allocation, Allocator, AllocatorConfig, Fallback, Stage, Status};
use nalgebra::Vector3;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Only the test's own thread is counted: the test harness allocates on others.
    static COUNTED: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

fn count() {
    if COUNTED.with(|c| c.get()) {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn hexapod(mu: [f64; 6]) -> ContactSet {
    common::hexapod_with_mu(mu, 0.0)
}

/// One test function: the counter is global, so nothing else may run beside it.
#[test]
fn no_path_allocates_after_warm_up() {
    let mut cfg = AllocatorConfig {
        time_budget_us: 1e6,
        ..AllocatorConfig::default()
    };
    COUNTED.with(|c| c.set(true));
    let mut alloc: Allocator = Allocator::new(&cfg).unwrap();
    cfg.exact.enabled = false;
    let mut clarabel_only: Allocator = Allocator::new(&cfg).unwrap();
    let mut out = Allocation::default();
    let stand = hexapod([0.6; 6]);
    let ice = hexapod([0.8, 0.15, 0.8, 0.8, 0.15, 0.8]);
    let upright = Wrench::new(Vector3::new(0.0, 0.0, 196.2), Vector3::zeros());
    let push = Wrench::new(Vector3::new(0.0, 50.0, 196.2), Vector3::zeros());
    // Warm up both paths.
    alloc.allocate(&stand, &upright, &mut out).unwrap();
    alloc.allocate(&ice, &push, &mut out).unwrap();
    clarabel_only.allocate(&ice, &push, &mut out).unwrap();

    let before = ALLOCS.load(Ordering::Relaxed);
    for k in 0..10_000 {
        let w = Wrench::new(Vector3::new(0.0, 0.0, 150.0 + (k % 100) as f64), Vector3::zeros());
        let r = alloc.allocate(&stand, &w, &mut out).unwrap();
        assert_eq!(r.status, Status::FastPath);
    }
    assert_eq!(ALLOCS.load(Ordering::Relaxed) - before, 0, "the fast path allocated");

    // The exact path: none either, over a drifting push so that it takes steps.
    let before = ALLOCS.load(Ordering::Relaxed);
    for k in 0..10_000 {
        let w = Wrench::new(
            Vector3::new(0.0, 40.0 + (k % 100) as f64 * 0.2, 196.2),
            Vector3::zeros(),
        );
        let r = alloc.allocate(&ice, &w, &mut out).unwrap();
        assert_eq!((r.status, r.stage), (Status::Solved, Stage::Exact));
    }
    assert_eq!(ALLOCS.load(Ordering::Relaxed) - before, 0, "the exact path allocated");

    let before = ALLOCS.load(Ordering::Relaxed);
    let solves = 1000;
    for _ in 0..solves {
        let r = clarabel_only.allocate(&ice, &push, &mut out).unwrap();
        assert_eq!((r.status, r.stage), (Status::Solved, Stage::Primary));
    }
    // Clarabel 0.11.1 as published re-creates part of its timer tree in every solve() (one
    // allocation); the workspace's copy keeps it (third_party/clarabel/PATCHES.md).
    let made = ALLOCS.load(Ordering::Relaxed) - before;
    assert_eq!(made, 0, "{solves} warm Clarabel solves made {made} allocations");

    // An infeasible pull: Clarabel certifies it and the degraded stage's solver answers.
    let pull = Wrench::new(Vector3::new(0.0, 0.0, -50.0), Vector3::zeros());
    alloc.allocate(&stand, &pull, &mut out).unwrap(); // warms the degraded solver up
    let before = ALLOCS.load(Ordering::Relaxed);
    for _ in 0..200 {
        let r = alloc.allocate(&stand, &pull, &mut out).unwrap();
        assert_eq!((r.status, r.stage), (Status::Degraded, Stage::Degraded));
    }
    let made = ALLOCS.load(Ordering::Relaxed) - before;
    assert_eq!(made, 0, "200 degraded allocations made {made} allocations");

    // Joint-torque limits: the exact path's answer exceeds a limit of the left middle
    // leg and Clarabel answers with the torque rows active; motors too weak for the
    // body, the degraded stage with the torque rows (and a relaxed normal_min).
    let mut tau = [Vector3::repeat(30.0); 6];
    tau[1] = Vector3::repeat(5.0);
    let legged = common::with_legs(&common::hexapod_with_mu([0.6; 6], 2.0), 0.6, &tau);
    let weak = common::with_legs(
        &common::hexapod_with_mu([0.1; 6], 30.0),
        0.6,
        &[Vector3::repeat(2.0); 6],
    );
    let heavy = |k: usize| Wrench::new(Vector3::new(0.0, (k % 10) as f64 * 0.5, 400.0), Vector3::zeros());
    alloc.allocate(&legged, &heavy(0), &mut out).unwrap();
    alloc.allocate(&weak, &heavy(0), &mut out).unwrap();
    let before = ALLOCS.load(Ordering::Relaxed);
    for k in 0..200 {
        let r = alloc.allocate(&legged, &heavy(k), &mut out).unwrap();
        assert_eq!((r.status, r.stage), (Status::Solved, Stage::Primary), "{r:?}");
        assert!(out.torque_utilization[1] > 1.0 - 1e-6);
        let r = alloc.allocate(&weak, &heavy(k), &mut out).unwrap();
        assert_eq!((r.status, r.stage), (Status::Degraded, Stage::Degraded), "{r:?}");
    }
    let made = ALLOCS.load(Ordering::Relaxed) - before;
    assert_eq!(made, 0, "400 torque-limited allocations made {made} allocations");

    // The margin program (objective max_margin), switched to live on the warmed
    // allocator: its first solve after the switch included (it was solved once when
    // the allocator was built), none either.
    COUNTED.with(|c| c.set(false));
    let mut margin_cfg = *alloc.config();
    margin_cfg.objective = helicoid_qp::Objective::MaxMargin;
    alloc.update_config(&margin_cfg).unwrap(); // copies settings: not a tick
    COUNTED.with(|c| c.set(true));
    let before = ALLOCS.load(Ordering::Relaxed);
    for k in 0..1000 {
        let w = Wrench::new(
            Vector3::new(0.0, 40.0 + (k % 100) as f64 * 0.2, 196.2),
            Vector3::zeros(),
        );
        let r = alloc.allocate(&ice, &w, &mut out).unwrap();
        assert_eq!((r.status, r.stage), (Status::Solved, Stage::Margin));
    }
    let made = ALLOCS.load(Ordering::Relaxed) - before;
    assert_eq!(made, 0, "1000 margin allocations made {made} allocations");
    // The margin program with the torque rows active (the left middle leg at its
    // limit), legs on and off between ticks: no allocation either.
    let before = ALLOCS.load(Ordering::Relaxed);
    for k in 0..200 {
        let set = if k % 4 == 3 { &stand } else { &legged };
        let r = alloc.allocate(set, &heavy(k), &mut out).unwrap();
        assert_eq!((r.status, r.stage), (Status::Solved, Stage::Margin), "{r:?}");
        if k % 4 != 3 {
            assert!(out.torque_utilization[1] > 1.0 - 1e-6, "{:?}", out.torque_utilization);
            assert!(out.torque_utilization[1] < 1.0 + 1e-6, "{:?}", out.torque_utilization);
        }
    }
    let made = ALLOCS.load(Ordering::Relaxed) - before;
    assert_eq!(made, 0, "200 torque-limited margin allocations made {made} allocations");

    // Timeout ticks (a budget of two iterations) on drifting stressed cases: the
    // fallbacks, warm and cold, add nothing to what the one primary solve makes.
    COUNTED.with(|c| c.set(false));
    let cases = stressed_cases(400);
    cfg.iteration_budget = 2;
    let mut budgeted: Allocator = Allocator::new(&cfg).unwrap();
    let mut primary_only = 0usize;
    let mut kinds = [0usize; 3];
    for case in &cases[..10] {
        budgeted.allocate(&case.set, &case.w, &mut out).unwrap(); // warm-up
    }
    COUNTED.with(|c| c.set(true));
    for case in &cases[10..] {
        let before = ALLOCS.load(Ordering::Relaxed);
        let r = budgeted.allocate(&case.set, &case.w, &mut out).unwrap();
        let made = ALLOCS.load(Ordering::Relaxed) - before;
        if r.status == Status::Timeout && r.solver_status == Some(helicoid_qp::SolverStatus::CallbackTerminated) {
            // One Clarabel solve ran (the primary stage, cut at two iterations).
            assert_eq!(made, 0, "a timeout tick made {made} allocations: {r:?}");
            primary_only += 1;
            kinds[r.fallback.unwrap_or(Fallback::Cold).index()] += 1;
        }
    }
    COUNTED.with(|c| c.set(false));
    println!("timeout ticks: {primary_only} (iterate, warm, cold: {kinds:?})");
    assert!(
        kinds[1] > 10 && kinds[2] > 10,
        "warm and cold fallbacks both tested: {kinds:?}"
    );
}

/// Feasible hexapod cases with the feet's forces at 70-100 % of their cone radius,
/// from a fixed seed.
fn stressed_cases(count: usize) -> Vec<common::Case> {
    use proptest::prelude::*;
    use proptest::strategy::ValueTree;
    let strategy = (
        common::stance(),
        prop::collection::vec(common::leg_in(0.3..0.8, 0.05..0.95, 0.7..1.0), 6),
        prop::array::uniform3(-0.03..0.03f64),
    )
        .prop_map(|(st, legs, jitter)| common::build_case(st, &legs, jitter, 1.0, 2.0, 150.0));
    let mut runner = proptest::test_runner::TestRunner::deterministic();
    (0..count)
        .map(|_| strategy.new_tree(&mut runner).unwrap().current())
        .collect()
}
