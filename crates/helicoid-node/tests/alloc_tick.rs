//! The loop's own tick ([`RtLoop::tick`], what `helicoid-rt` runs) under a counting global
//! allocator, 10,000 ticks per configuration after warm-up: wait (input mode: the input's
//! signal, or the deadline when no sample comes) → read (iceoryx2 `latest`, the live-config
//! slot) → update (`Controller::step`) → write (`fill_setpoints`, iceoryx2 `publish` and its
//! signal, the wait-free slots to the ROS thread) → statistics. Nothing allocates: the wait,
//! the fast path, the exact path, Clarabel's solves (the workspace's Clarabel keeps its timer
//! tree between solves: third_party/clarabel) and iceoryx2's publish (the workspace's
//! iceoryx2 reuses the per-loan shared state that 0.10 allocates, upstream
//! eclipse-iceoryx/iceoryx2#101: third_party/iceoryx2). The ticks run once with the shipped configuration (solver ticks
//! answered by the exact path), once with the exact path off (answered by Clarabel), once with
//! a two-iteration budget (every solve answered by a fallback), once in timer mode, and once
//! with every other sample sent as payload version 2 (its own service; contact 0 with a
//! per-tick normal range and a leg), so the tick reads and waits on both inputs, and once
//! on simulated time (`use_sim_time`: the control clock and the stamps from `/clock`'s
//! shared slot, 2 ms of ROS time per tick, one backwards jump in the counted ticks).
//! Frees are counted too. A second test drives every live parameter through the node's
//! `LiveConfig` (twice each, then a file reload): the ticks that take the changes over,
//! allocator settings and the objective included, neither allocate nor free.

use helicoid_config::schema;
use helicoid_ipc::{
    ContactState, ContactStatePublisher, ContactStateSubscriber, ContactStateV2, ContactStateV2Publisher,
    ContactStateV2Subscriber, ForceSetpointsPublisher, ServiceConfig,
};
use helicoid_node::config::LiveUpdate;
use helicoid_node::config::{NodeConfig, Trigger, DEFAULT_CONFIG};
use helicoid_node::controller::Controller;
use helicoid_node::live::{FileOutcome, LiveConfig};
use helicoid_node::node::{LoopIo, LoopParams, RtLoop};
use helicoid_node::params;
use helicoid_node::reload::ReloadCounters;
use helicoid_node::result::{StatsSnapshot, Status, TickResult};
use helicoid_node::sim_time::RosTime;
use ros2_client::parameters::{Parameter, ParameterValue};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);
static FREES: AtomicUsize = AtomicUsize::new(0);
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
        if COUNTING.with(|c| c.get()) {
            FREES.fetch_add(1, Ordering::Relaxed);
        }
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

/// The inputs, by tick: standing (fast path), a lateral push on ice under the middle feet (a
/// solve), a swing phase, a rejected sample, a stale one, and no sample at all (the loop
/// waits to its deadline and repeats the last answer).
fn input(base: &ContactState, k: u64) -> Option<ContactState> {
    let mut s = *base;
    s.sequence = k + 1;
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
        9 => return None,
        _ => {}
    }
    Some(s)
}

/// What the counted ticks did.
#[derive(Debug, Default)]
struct Counted {
    ticks: usize,
    allocs: usize,
    frees: usize,
    fast: usize,
    exact: usize,
    clarabel: usize,
    fallbacks: usize,
    deadline_ticks: usize,
}

/// Builds the loop of `cfg` on its own prefix and runs `warm` uncounted then `counted`
/// counted ticks of it, publishing each tick's input from this thread first.
/// With `v2`, the odd ticks' samples go out as payload version 2; with `sim`, the loop runs
/// on simulated time that this thread advances by 2 ms before each tick (and sets back once).
fn run(cfg: &NodeConfig, tag: &str, warm: u64, counted: u64, v2: bool, sim: bool) -> Counted {
    let ros_time = sim.then(|| Arc::new(RosTime::new()));
    let Rig {
        mut l,
        publisher,
        publisher_v2,
        prefix,
        live_in: _,
    } = rig(cfg, tag, ros_time.clone());
    let jump_at = warm + counted / 2;
    let ros_ns = |k: u64| {
        if k < jump_at {
            2_000_000 * (k as i64 + 1)
        } else {
            2_000_000 * (k - jump_at) as i64
        }
    };
    let stop = AtomicBool::new(false);
    let base = ContactState::standing_hexapod(20.0);
    let mut c = Counted::default();
    let mut fallbacks_before = 0;
    for k in 0..warm + counted {
        if k == warm {
            fallbacks_before = l.stats().fallback_answers.iter().sum::<u64>();
        }
        if let Some(mut s) = input(&base, k) {
            s.stamp_ns = helicoid_ipc::monotonic_now_ns();
            // the test's publishers, not the tick
            if v2 && k % 2 == 1 {
                let mut s2 = ContactStateV2::from_v1(&s);
                s2.contacts[0].set_normal_range(Some((1.0, 120.0)));
                s2.contacts[0].set_leg(Some(&helicoid::Leg::new(
                    nalgebra::Matrix3::identity() * 0.1,
                    nalgebra::Vector3::repeat(1e3),
                )));
                publisher_v2.publish(&s2).unwrap();
            } else {
                publisher.publish(&s).unwrap();
            }
        }
        if let Some(t) = &ros_time {
            t.set(ros_ns(k));
        }
        let counting = k >= warm;
        let before = (ALLOCS.load(Ordering::Relaxed), FREES.load(Ordering::Relaxed));
        COUNTING.with(|on| on.set(counting));
        assert!(l.tick(&stop));
        COUNTING.with(|on| on.set(false));
        if !counting {
            continue;
        }
        let r = l.last_result();
        if sim {
            assert_eq!(r.wall_ns, ros_ns(k), "tick {k}: stamped in ROS time");
        }
        if v2 && k % 10 < 7 {
            // A fresh, valid sample: answered from the version it came in.
            let want = if k % 2 == 1 { 2 } else { 1 };
            assert_eq!(r.input_version, want, "tick {k}: {:?}", r.status);
        }
        c.ticks += 1;
        c.allocs += ALLOCS.load(Ordering::Relaxed) - before.0;
        c.frees += FREES.load(Ordering::Relaxed) - before.1;
        let fresh = k % 10 < 7;
        c.fast += (fresh && r.status == Status::FastPath) as usize;
        c.exact += (fresh && r.exact) as usize;
        c.clarabel += (fresh && r.iterations > 0 && !r.exact) as usize;
        c.fallbacks += (fresh && r.fallback.is_some()) as usize;
        c.deadline_ticks += (k % 10 == 9) as usize;
    }
    let stats = l.stats();
    // The statistics count every fallback answer (by kind) the test saw.
    let fallbacks = stats.fallback_answers.iter().sum::<u64>() - fallbacks_before;
    assert_eq!(fallbacks as usize, c.fallbacks, "{stats:?}");
    if cfg.control.trigger == Trigger::Input {
        // A tick with a sample was woken by it (its signal, or the sample already there),
        // unless this thread was preempted past the loop's deadline between two ticks (a
        // loaded machine): then the deadline tick took it.
        let with_sample = (warm + counted) * 9 / 10;
        assert!(
            stats.input_ticks <= with_sample && stats.input_ticks >= with_sample * 3 / 4,
            "{} of {with_sample} ticks with a sample woken by it ({stats:?})",
            stats.input_ticks
        );
    }
    if sim {
        assert!(stats.use_sim_time);
        assert_eq!(stats.clock_jumps, 1, "{stats:?}");
    }
    if v2 {
        let n = stats.samples_by_version;
        assert!(n[0] > 0 && n[1] > 0 && n[0].abs_diff(n[1]) <= n[0] / 4 + 2, "{n:?}");
    }
    drop((l, publisher, publisher_v2));
    // SAFETY: unique prefix, every port of it dropped above.
    unsafe { helicoid_ipc::remove_prefix_segment(&prefix) };
    println!("{tag}: {c:?}");
    c
}

/// The loop of `cfg` on its own prefix (`tag` and the pid), its input publishers, and the
/// writing end of its live-parameter slot.
struct Rig {
    l: RtLoop,
    publisher: ContactStatePublisher,
    publisher_v2: ContactStateV2Publisher,
    prefix: String,
    live_in: triple_buffer::Input<LiveUpdate>,
}

fn rig(cfg: &NodeConfig, tag: &str, ros_time: Option<Arc<RosTime>>) -> Rig {
    let prefix = format!("hlcalloc{tag}{}_", std::process::id());
    let in_cfg = ServiceConfig::contact_state().prefix(prefix.clone());
    let in_v2_cfg = ServiceConfig::contact_state_v2().prefix(prefix.clone());
    let out_cfg = ServiceConfig::foot_forces().prefix(prefix.clone());
    let publisher = ContactStatePublisher::new(&in_cfg).unwrap();
    let publisher_v2 = ContactStateV2Publisher::new(&in_v2_cfg).unwrap();
    let (results_in, _results_out) = triple_buffer::TripleBuffer::new(&TickResult::default()).split();
    let (stats_in, _stats_out) = triple_buffer::TripleBuffer::new(&StatsSnapshot::default()).split();
    let ctrl = Controller::new(cfg).unwrap();
    let (live_in, live_out) = triple_buffer::TripleBuffer::new(&LiveUpdate::new(ctrl.live()).unwrap()).split();
    let io = LoopIo::new(
        ContactStateSubscriber::new(&in_cfg).unwrap(),
        ContactStateV2Subscriber::new(&in_v2_cfg).unwrap(),
        ForceSetpointsPublisher::new(&out_cfg).unwrap(),
        results_in,
        stats_in,
        live_out,
        Arc::new(ReloadCounters::default()),
        Some(helicoid_node::wake::Wake::new().unwrap()),
    )
    .with_ros_time(ros_time);
    Rig {
        l: RtLoop::new(ctrl, io, LoopParams::new(cfg, None, false), [false; 4]),
        publisher,
        publisher_v2,
        prefix,
        live_in,
    }
}

#[test]
fn the_tick_allocates_only_what_is_documented() {
    let mut cfg = NodeConfig::from_yaml(DEFAULT_CONFIG).unwrap();
    assert_eq!(cfg.control.trigger, Trigger::Input, "the default is tested");
    let shipped = run(&cfg, "in", 100, 10_000, false, false);
    let both_versions = run(&cfg, "v2", 100, 2_000, true, false);
    let sim_time = run(&cfg, "st", 100, 2_000, false, true);
    cfg.allocator.exact.enabled = false;
    let clarabel_only = run(&cfg, "cl", 100, 10_000, false, false);
    // Two interior-point iterations: every solve runs out of budget and a fallback answers.
    let mut starved = cfg.clone();
    starved.allocator.iteration_budget = 2;
    let fallback = run(&starved, "fb", 100, 2_000, false, false);
    cfg.control.trigger = Trigger::Timer;
    cfg.control.rate_hz = 5_000.0;
    let timer = run(&cfg, "tm", 100, 2_000, false, false);

    assert!(
        shipped.fast > 3_000 && clarabel_only.fast > 3_000,
        "fast-path ticks exercised"
    );
    assert!(shipped.exact > 1_500, "the exact path was exercised ({shipped:?})");
    assert!(
        clarabel_only.clarabel > 1_500,
        "the Clarabel path was exercised ({clarabel_only:?})"
    );
    assert!(timer.clarabel > 300 && timer.fast > 600, "{timer:?}");
    assert!(fallback.fallbacks > 300, "the fallbacks were exercised ({fallback:?})");
    assert!(
        both_versions.fast > 600 && both_versions.exact + both_versions.clarabel > 200,
        "both versions answered ({both_versions:?})"
    );
    assert_eq!(
        shipped.deadline_ticks, 1_000,
        "ticks woken by their deadline, not a sample"
    );
    assert!(
        sim_time.fast > 600 && sim_time.exact > 300 && sim_time.deadline_ticks == 200,
        "simulated time: the same ticks ({sim_time:?})"
    );
    for (name, c) in [
        ("shipped", &shipped),
        ("Clarabel only", &clarabel_only),
        ("fallbacks", &fallback),
        ("timer", &timer),
        ("both payload versions", &both_versions),
        ("simulated time", &sim_time),
    ] {
        assert_eq!(
            (c.allocs, c.frees),
            (0, 0),
            "{name}: {} allocations and {} frees in {} ticks ({c:?})",
            c.allocs,
            c.frees,
            c.ticks
        );
    }
}

/// A valid value of live parameter `name` other than `now` (its value in `cfg`): a flipped
/// flag, the other objective, a number moved inside its range; an unset leg override
/// becomes 0.9 × the leg default's value.
fn changed(cfg: &NodeConfig, field: &schema::Field, name: &str, now: &ParameterValue) -> ParameterValue {
    match (now, field.range) {
        (ParameterValue::Boolean(b), _) => ParameterValue::Boolean(!b),
        (ParameterValue::String(s), _) => {
            assert_eq!(name, "allocator.objective", "a live string parameter this test knows");
            let other = if s == "max_margin" {
                "min_interaction"
            } else {
                "max_margin"
            };
            ParameterValue::String(other.into())
        }
        (ParameterValue::Integer(v), schema::Range::Integer(a, b)) => {
            ParameterValue::Integer(if *v < b { v + 1 } else { (v - 1).max(a) })
        }
        (ParameterValue::Double(v), schema::Range::Float(a, b) | schema::Range::AboveFloat(a, b)) => {
            let w = if *v * 0.9 >= a && *v != 0.0 {
                v * 0.9
            } else {
                a + (b - a) * 1e-3
            };
            ParameterValue::Double(w)
        }
        (ParameterValue::NotSet, _) => {
            let default = name.replacen(&format!("legs.{}.", cfg.legs.names()[0]), "legs.defaults.", 1);
            match params::get(cfg, &default) {
                Some(ParameterValue::Double(v)) => ParameterValue::Double(v * 0.9),
                other => panic!("{name}: no default to derive from ({other:?})"),
            }
        }
        other => panic!("{name}: a live parameter of a kind this test does not know: {other:?}"),
    }
}

/// Every live parameter set twice (to another value, then back) through the node's own
/// [`LiveConfig`] (what a ROS parameter set and a file reload call, here on this thread,
/// as on helicoid-ros and helicoid-reload), then a file reload that changes an allocator
/// setting: the loop's tick that takes each change over allocates and frees nothing, and
/// the change is in force after it (the allocator's settings included). The ticks
/// between the changes run the usual inputs (fast path, exact path or Clarabel, swing,
/// rejected, stale and missing samples).
#[test]
fn live_changes_are_taken_over_without_heap_use() {
    let cfg = NodeConfig::from_yaml(DEFAULT_CONFIG).unwrap();
    let Rig {
        mut l,
        publisher,
        publisher_v2,
        prefix,
        live_in,
    } = rig(&cfg, "lv", None);
    let counters = Arc::new(ReloadCounters::default());
    let mut live = LiveConfig::new(cfg.clone(), live_in, Arc::clone(&counters));
    let stop = AtomicBool::new(false);
    let base = ContactState::standing_hexapod(20.0);
    let leg = cfg.legs.names()[0].clone();
    let mut k = 0u64;
    let mut tick = |l: &mut RtLoop, counted: bool| -> (usize, usize) {
        if let Some(mut s) = input(&base, k) {
            s.stamp_ns = helicoid_ipc::monotonic_now_ns();
            publisher.publish(&s).unwrap();
        }
        k += 1;
        let before = (ALLOCS.load(Ordering::Relaxed), FREES.load(Ordering::Relaxed));
        COUNTING.with(|on| on.set(counted));
        assert!(l.tick(&stop));
        COUNTING.with(|on| on.set(false));
        (
            ALLOCS.load(Ordering::Relaxed) - before.0,
            FREES.load(Ordering::Relaxed) - before.1,
        )
    };
    for _ in 0..100 {
        tick(&mut l, false);
    }
    let mut changes = Vec::new();
    for field in schema::FIELDS.iter().filter(|f| f.is_live()) {
        let name = field.parameter_name().replacen("legs.*.", &format!("legs.{leg}."), 1);
        let start = params::get(live.running(), &name).unwrap_or_else(|| panic!("{name}: no value"));
        let other = changed(live.running(), field, &name, &start);
        for v in [other, start] {
            changes.push(Parameter {
                name: name.clone(),
                value: v,
            });
        }
    }
    let (mut allocs, mut frees, mut ticks) = (0, 0, 0);
    let mut fields = std::collections::BTreeSet::new();
    let apply = |l: &mut RtLoop, tick: &mut dyn FnMut(&mut RtLoop, bool) -> (usize, usize), live: &LiveConfig| {
        // The tick that takes the change over, then a few more with it in force.
        let mut heap = (0, 0);
        for j in 0..5 {
            let (a, f) = tick(l, true);
            heap = (heap.0 + a, heap.1 + f);
            if j == 0 {
                let want = live.running().live().unwrap();
                assert_eq!(*l.controller().live(), want, "taken over at the next tick");
                assert_eq!(*l.controller().allocator_config(), want.allocator);
            }
        }
        heap
    };
    for p in &changes {
        live.set_parameters(std::slice::from_ref(p))
            .unwrap_or_else(|e| panic!("{} = {:?}: {e}", p.name, p.value));
        let (a, f) = apply(&mut l, &mut tick, &live);
        (allocs, frees, ticks) = (allocs + a, frees + f, ticks + 5);
        fields.insert(p.name.clone());
    }
    // A file reload (helicoid-reload's path) of an allocator setting and a friction value.
    let edited = DEFAULT_CONFIG
        .replace("time_budget_us: 500.0", "time_budget_us: 450.0")
        .replace("mu: 0.6", "mu: 0.55");
    assert_ne!(edited, DEFAULT_CONFIG, "the edit applies to the shipped file");
    let outcome = live.file_changed("hexapod.yaml", NodeConfig::from_yaml(&edited).unwrap());
    assert!(
        matches!(outcome, FileOutcome::Applied(ref f) if f.iter().any(|n| n == "allocator.time_budget_us") && f.iter().any(|n| n == "legs.defaults.mu")),
        "{outcome:?}"
    );
    let (a, f) = apply(&mut l, &mut tick, &live);
    (allocs, frees, ticks) = (allocs + a, frees + f, ticks + 5);
    drop((l, publisher, publisher_v2));
    // SAFETY: unique prefix, every port of it dropped above.
    unsafe { helicoid_ipc::remove_prefix_segment(&prefix) };

    let live_fields: Vec<_> = schema::FIELDS.iter().filter(|f| f.is_live()).collect();
    assert_eq!(fields.len(), live_fields.len(), "every live field changed: {fields:?}");
    assert!(fields.contains("allocator.objective") && fields.contains("allocator.solver.max_iter"));
    assert_eq!(counters.applied.load(Ordering::Relaxed), changes.len() as u64 + 1);
    assert_eq!(counters.rejected.load(Ordering::Relaxed), 0);
    println!("{} live changes and a reload over {ticks} ticks", changes.len());
    assert_eq!(
        (allocs, frees),
        (0, 0),
        "{allocs} allocations and {frees} frees in the {ticks} ticks around {} live changes",
        changes.len() + 1
    );
}
