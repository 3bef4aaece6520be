//! Latency benchmark of the node, both trigger modes one after the other in one run, each
//! beside a bare clock_nanosleep (TIMER_ABSTIME) loop with the same timer slack running at the
//! same time:
//! - wake-up: the node's lateness after its deadline (timer), or from the input's stamp to the
//!   loop running (input), next to the bare loop's lateness;
//! - compute time per tick, fast-path and solver ticks apart;
//! - input-to-output latency: a 1 kHz publisher stamps each ContactState with CLOCK_MONOTONIC
//!   (in timer mode 200 µs before the node's tick, as a simulator synchronised to it would); an
//!   iceoryx2 subscriber sleeping on the node's answer signal and a ros2-client subscriber on
//!   /foot_forces take now − input stamp for every input sequence they see answered first,
//!   fast-path and solver answers apart.
//!
//! `cargo bench -p helicoid-node --bench latency -- --seconds 60`
//! (`cargo test --benches` runs it for 2 s as a smoke test.)

use helicoid_ipc::{ContactState, ContactStatePublisher, ForceSetpointsSubscriber, ServiceConfig, Status};
use helicoid_msgs::{FootForces, RosMessage};
use helicoid_node::config::{NodeConfig, Trigger, DEFAULT_CONFIG};
use helicoid_node::node::{run, RunOptions, TRACE_FAST_PATH, TRACE_INPUT_WOKE, TRACE_SOLVED};
use helicoid_node::rt;
use helicoid_node::stats::Histogram;
use ros2_client::{
    dds::rustdds::DomainParticipantBuilder, Context, Name as RosName, NodeName, NodeOptions, QosProfile,
};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

const PERIOD_NS: u64 = 1_000_000;

/// p50, p99, p99.9 and max in µs of values in ns, by the node's own histogram (NaN when
/// there are none).
fn percentiles(v: &[u64]) -> [f64; 4] {
    if v.is_empty() {
        return [f64::NAN; 4];
    }
    let mut h = Histogram::new();
    for &x in v {
        h.record(x);
    }
    h.summary_us()
}

/// Latency benchmark of the node (`cargo bench` passes `--bench`).
#[derive(clap::Parser)]
struct Cli {
    /// Measured time per mode, s (default 60 under `cargo bench`, 2 otherwise).
    #[arg(long)]
    seconds: Option<f64>,
    /// Run the node's loop thread with SCHED_FIFO at this priority (`realtime.priority`, 1-99;
    /// 0: the default scheduler, as shipped). Needs CAP_SYS_NICE; refused, the node warns and
    /// runs unprivileged.
    #[arg(long, default_value_t = 0, value_parser = clap::value_parser!(u8).range(0..=99))]
    priority: u8,
    /// Passed by `cargo bench`.
    #[arg(long)]
    bench: bool,
}

/// The bare loop: what this machine gives a thread that does nothing but sleep.
fn bare_loop(seconds: f64, slack_ns: u64) -> Vec<u64> {
    // SAFETY: plain prctl on the calling thread.
    unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, slack_ns as libc::c_ulong, 0, 0, 0) };
    let n = (seconds * 1e3) as usize;
    let mut late = Vec::with_capacity(n);
    let mut deadline = rt::now_ns() + PERIOD_NS;
    for _ in 0..n {
        rt::sleep_until_ns(deadline);
        late.push(rt::now_ns().saturating_sub(deadline));
        deadline += PERIOD_NS;
        let now = rt::now_ns();
        if now > deadline {
            deadline += ((now - deadline) / PERIOD_NS + 1) * PERIOD_NS;
        }
    }
    late
}

/// An answer seen by a consumer: latency (ns) and whether a solver made it.
type Seen = (u64, bool);

/// Answers made by a solver (not the fast path, not a repeat).
fn solver_status(code: u32) -> bool {
    Status::from_code(code).is_some_and(|s| s != Status::FastPath && s.is_allocation())
}

/// What one mode measured.
struct ModeRun {
    trigger: Trigger,
    bare: Vec<u64>,
    /// The node's trace, every tick of the run: [wake, compute, input age, flags]; the ticks
    /// that answered a new sample have TRACE_FAST_PATH or TRACE_SOLVED.
    rows: Vec<[u64; 4]>,
    iox: Vec<Seen>,
    dds: Vec<Seen>,
    overruns: u64,
    ticks: u64,
    input_ticks: u64,
    statuses: String,
    /// SCHED_FIFO took effect.
    fifo: bool,
}

fn measure(trigger: Trigger, seconds: f64, domain: u16, priority: u8) -> ModeRun {
    let prefix = format!("hlclat{}{}_", trigger.as_str(), std::process::id());
    let mut cfg = NodeConfig::from_yaml(DEFAULT_CONFIG).unwrap();
    cfg.control.trigger = trigger;
    cfg.realtime.priority = priority;
    cfg.ipc.prefix = Some(prefix.clone());
    cfg.ros.domain_id = Some(domain);
    cfg.ros.localhost_only = true;
    let slack = cfg.realtime.timer_slack_ns.unwrap_or(50_000);
    let trace = std::env::temp_dir().join(format!(
        "helicoid-latency-{}-{}.csv",
        trigger.as_str(),
        std::process::id()
    ));

    let stop = Arc::new(AtomicBool::new(false));
    let node_cfg = cfg.clone();
    let node_trace = trace.clone();
    let node_stop = Arc::clone(&stop);
    let node = std::thread::spawn(move || {
        run(
            node_cfg,
            RunOptions {
                config_path: None,
                duration_s: Some(seconds + 3.0),
                trace_path: Some(node_trace),
                ..RunOptions::default()
            },
            node_stop,
        )
    });

    // DDS subscriber on its own participant.
    let participant = DomainParticipantBuilder::new(domain)
        .with_only_networks([std::net::Ipv4Addr::LOCALHOST])
        .build()
        .unwrap();
    let ctx = Context::from_domain_participant(participant).unwrap();
    let mut ros_node = ctx
        .new_node(
            NodeName::new("/", "latency_probe").unwrap(),
            NodeOptions::new().enable_rosout(false),
        )
        .unwrap();
    let qos = QosProfile::subscription_default()
        .reliability_best_effort()
        .history(ros2_client::qos::History::KeepLast { depth: 16 });
    let topic = ros_node
        .create_topic(
            &RosName::new("/", "foot_forces").unwrap(),
            FootForces::type_name(),
            &qos,
        )
        .unwrap();
    let dds_sub = ros_node.create_subscription::<FootForces>(&topic, Some(qos)).unwrap();
    let done = Arc::new(AtomicBool::new(false));
    let dds_done = Arc::clone(&done);
    let dds = std::thread::spawn(move || {
        let mut lat: Vec<Seen> = Vec::new();
        let mut last_seq = 0u64;
        while !dds_done.load(Ordering::Relaxed) {
            while let Ok(Some((m, _))) = dds_sub.take() {
                let now = rt::now_ns();
                let stamp = m.input_stamp.sec as u64 * 1_000_000_000 + m.input_stamp.nanosec as u64;
                if m.input_sequence > last_seq && stamp > 0 {
                    last_seq = m.input_sequence;
                    lat.push((now.saturating_sub(stamp), solver_status(m.status as u32)));
                }
            }
            std::thread::sleep(Duration::from_micros(100));
        }
        lat
    });

    // iceoryx2 output consumer, sleeping on the node's answer signal.
    let out_cfg = ServiceConfig::foot_forces().prefix(prefix.clone());
    let mut out = loop {
        match ForceSetpointsSubscriber::new(&out_cfg) {
            Ok(s) => break s,
            Err(_) => std::thread::sleep(Duration::from_millis(20)),
        }
    };
    let iox_done = Arc::clone(&done);
    // The node's tick phase, from one output's stamp (CLOCK_MONOTONIC at its read).
    let phase = loop {
        if let Ok(Some(s)) = out.latest() {
            break s.stamp_ns;
        }
        std::thread::sleep(Duration::from_millis(1));
    };
    let iox = std::thread::spawn(move || {
        // SAFETY: plain prctl on this thread: short sleeps below stay short.
        unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong, 0, 0, 0) };
        let mut lat: Vec<Seen> = Vec::new();
        let mut last_seq = 0u64;
        while !iox_done.load(Ordering::Relaxed) {
            let _ = out.wait_for_signal(Duration::from_millis(5));
            while let Ok(Some(s)) = out.next_sample() {
                let now = rt::now_ns();
                if s.input_sequence > last_seq && s.input_stamp_ns > 0 {
                    last_seq = s.input_sequence;
                    lat.push((now.saturating_sub(s.input_stamp_ns), solver_status(s.status)));
                }
            }
        }
        lat
    });

    std::thread::sleep(Duration::from_secs(2)); // discovery
    let bare = std::thread::spawn(move || bare_loop(seconds, slack));

    // The publisher: 1 kHz. In timer mode phase-aligned to publish LEAD_NS before each node
    // tick (as a simulator in lockstep or an estimator synchronised to the controller would),
    // so that input → output measures the node, not a random phase wait; in input mode the
    // phase does not matter.
    // SAFETY: plain prctl on this thread.
    unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong, 0, 0, 0) };
    let publisher = ContactStatePublisher::new(&ServiceConfig::contact_state().prefix(prefix.clone())).unwrap();
    let mut s = ContactState::standing_hexapod(20.0);
    // Ice (μ 0.15) under the middle feet: the lateral load then needs the solver on
    // about half the ticks.
    for i in [1, 4] {
        s.contacts[i].has_mu = 1;
        s.contacts[i].mu = 0.15;
    }
    let now = rt::now_ns();
    let mut deadline = phase + ((now - phase) / PERIOD_NS + 2) * PERIOD_NS - LEAD_NS;
    let n = (seconds * 1e3) as u64;
    for k in 1..=n {
        rt::sleep_until_ns(deadline);
        s.sequence = k;
        s.wrench_force[1] = 40.0 * ((k as f64) * 0.01).sin();
        s.stamp_ns = rt::now_ns();
        publisher.publish(&s).unwrap();
        deadline += PERIOD_NS;
    }
    let bare = bare.join().unwrap();
    stop.store(true, Ordering::Relaxed);
    let summary = node.join().unwrap().unwrap();
    done.store(true, Ordering::Relaxed);
    let iox = iox.join().unwrap();
    let dds = dds.join().unwrap();
    drop(publisher);

    let text = std::fs::read_to_string(&trace).unwrap();
    let _ = std::fs::remove_file(&trace);
    let rows: Vec<[u64; 4]> = text
        .lines()
        .skip(1)
        .filter_map(|l| {
            let v: Vec<u64> = l.split(',').filter_map(|x| x.parse().ok()).collect();
            (v.len() == 4).then(|| [v[0], v[1], v[2], v[3]])
        })
        .collect();
    let st = summary.stats;
    let names = Status::ALL.map(|s| s.as_str());
    let statuses: Vec<String> = names
        .iter()
        .zip(st.status_counts)
        .filter(|(_, c)| *c > 0)
        .map(|(n, c)| format!("{n} {c}"))
        .collect();
    // SAFETY: every port of the prefix is gone (node joined, subscribers dropped).
    unsafe { helicoid_ipc::remove_prefix_segment(&prefix) };
    ModeRun {
        trigger,
        bare,
        rows,
        iox,
        dds,
        overruns: st.overruns,
        ticks: st.ticks,
        input_ticks: st.input_ticks,
        statuses: statuses.join(", "),
        fifo: st.realtime[1],
    }
}

/// In timer mode the input is published this long before the node's tick.
const LEAD_NS: u64 = 200_000;

fn main() {
    let cli: Cli = clap::Parser::parse();
    let seconds = cli.seconds.unwrap_or(if cli.bench { 60.0 } else { 2.0 });
    let domain: u16 = std::env::var("HELICOID_BENCH_DOMAIN")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(97);
    let runs = [Trigger::Timer, Trigger::Input].map(|t| measure(t, seconds, domain, cli.priority));

    println!(
        "latency benchmark: {seconds} s per mode at 1 kHz, timer mode then input mode in one run; loop thread {}",
        match cli.priority {
            0 => "on the default scheduler".to_string(),
            p => format!("SCHED_FIFO {p} (taken: {})", runs.iter().all(|r| r.fifo)),
        }
    );
    println!();
    let head = runs
        .iter()
        .map(|r| format!(" {} p50 | p99 | p99.9 | max |", r.trigger.as_str()))
        .collect::<String>();
    println!("| µs |{head}");
    println!("|---|{}", "---|---|---|---|".repeat(runs.len()));
    let row = |name: &str, f: &dyn Fn(&ModeRun) -> Vec<u64>| {
        let cells: String = runs
            .iter()
            .map(|r| {
                let v = f(r);
                let p = percentiles(&v);
                format!(" {:.1} | {:.1} | {:.1} | {:.1} |", p[0], p[1], p[2], p[3])
            })
            .collect();
        println!("| {name} |{cells}");
    };
    let answered =
        |r: &ModeRun, flag: u64| -> Vec<[u64; 4]> { r.rows.iter().filter(|t| t[3] & flag != 0).copied().collect() };
    row("bare loop wake-up lateness", &|r| r.bare.clone());
    row(
        "node wake-up (timer: after the deadline; input: after the input's stamp), answering ticks",
        &|r| {
            r.rows
                .iter()
                .filter(|t| t[3] & (TRACE_FAST_PATH | TRACE_SOLVED) != 0)
                .map(|t| t[0])
                .collect()
        },
    );
    row("node compute, fast-path ticks", &|r| {
        answered(r, TRACE_FAST_PATH).iter().map(|t| t[1]).collect()
    });
    row("node compute, solver ticks", &|r| {
        answered(r, TRACE_SOLVED).iter().map(|t| t[1]).collect()
    });
    row("input → iceoryx2 output, fast-path answers", &|r| {
        r.iox.iter().filter(|a| !a.1).map(|a| a.0).collect()
    });
    row("input → iceoryx2 output, solver answers", &|r| {
        r.iox.iter().filter(|a| a.1).map(|a| a.0).collect()
    });
    row("input → DDS /foot_forces, fast-path answers", &|r| {
        r.dds.iter().filter(|a| !a.1).map(|a| a.0).collect()
    });
    row("input → DDS /foot_forces, solver answers", &|r| {
        r.dds.iter().filter(|a| a.1).map(|a| a.0).collect()
    });
    println!();
    for r in &runs {
        let woke = r.rows.iter().filter(|t| t[3] & TRACE_INPUT_WOKE != 0).count();
        println!(
            "{}: {} ticks, {} woken by input ({} in the trace), {} overruns; answers seen: iceoryx2 {}, DDS {}; statuses {}",
            r.trigger.as_str(),
            r.ticks,
            r.input_ticks,
            woke,
            r.overruns,
            r.iox.len(),
            r.dds.len(),
            r.statuses
        );
    }
    let (t, i) = (&runs[0], &runs[1]);
    let p50 = |v: Vec<u64>| percentiles(&v)[0];
    let fast = |r: &ModeRun| r.iox.iter().filter(|a| !a.1).map(|a| a.0).collect::<Vec<_>>();
    println!(
        "input / timer, input → iceoryx2 output p50 on fast-path answers: {:.2}x",
        p50(fast(i)) / p50(fast(t))
    );
}
