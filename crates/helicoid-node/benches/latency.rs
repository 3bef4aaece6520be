//! Latency benchmark of the node, in one run:
//! - wake-up lateness of the node's 1 kHz loop next to a bare clock_nanosleep
//!   (TIMER_ABSTIME) loop with the same timer slack, running at the same time;
//! - compute time per tick;
//! - input-to-output latency: a publisher stamps each ContactState with
//!   CLOCK_MONOTONIC; a busy-polling iceoryx2 subscriber and a ros2-client
//!   subscriber on /foot_forces take now − input stamp for every input sequence
//!   they see answered first.
//!
//! `cargo bench -p helicoid-node --bench latency -- --seconds 60`
//! (`cargo test --benches` runs it for 2 s as a smoke test.)

use helicoid_ipc::{ContactState, ContactStatePublisher, ForceSetpointsSubscriber, ServiceConfig};
use helicoid_msgs::{FootForces, RosMessage};
use helicoid_node::config::{NodeConfig, DEFAULT_CONFIG};
use helicoid_node::node::{run, RunOptions};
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
    /// Measured time, s (default 60 under `cargo bench`, 2 otherwise).
    #[arg(long)]
    seconds: Option<f64>,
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

fn main() {
    let cli: Cli = clap::Parser::parse();
    let seconds = cli.seconds.unwrap_or(if cli.bench { 60.0 } else { 2.0 });
    let domain: u16 = std::env::var("HELICOID_BENCH_DOMAIN")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(97);
    let prefix = format!("hlclat{}_", std::process::id());

    let mut cfg = NodeConfig::from_yaml(DEFAULT_CONFIG).unwrap();
    cfg.ipc.prefix = Some(prefix.clone());
    cfg.ros.domain_id = Some(domain);
    cfg.ros.localhost_only = true;
    let slack = cfg.realtime.timer_slack_ns.unwrap_or(50_000);
    let trace = std::env::temp_dir().join(format!("helicoid-latency-{}.csv", std::process::id()));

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
        let mut lat = Vec::new();
        let mut last_seq = 0u64;
        while !dds_done.load(Ordering::Relaxed) {
            while let Ok(Some((m, _))) = dds_sub.take() {
                let now = rt::now_ns();
                let stamp = m.input_stamp.sec as u64 * 1_000_000_000 + m.input_stamp.nanosec as u64;
                if m.input_sequence > last_seq && stamp > 0 {
                    last_seq = m.input_sequence;
                    lat.push(now.saturating_sub(stamp));
                }
            }
            std::thread::sleep(Duration::from_micros(100));
        }
        lat
    });

    // iceoryx2 output consumer, busy-polling with short sleeps.
    let out_cfg = ServiceConfig::foot_forces().prefix(prefix.clone());
    let mut out = loop {
        match ForceSetpointsSubscriber::new(&out_cfg) {
            Ok(s) => break s,
            Err(_) => std::thread::sleep(Duration::from_millis(20)),
        }
    };
    let iox_done = Arc::clone(&done);
    // The node's tick phase, from one output's stamp (CLOCK_MONOTONIC at its wake-up).
    let phase = loop {
        if let Ok(Some(s)) = out.latest() {
            break s.stamp_ns;
        }
        std::thread::sleep(Duration::from_millis(1));
    };
    let iox = std::thread::spawn(move || {
        // (input stamp → received, tick wake-up → received)
        // SAFETY: plain prctl on this thread: short sleeps below stay short.
        unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong, 0, 0, 0) };
        let mut lat = Vec::new();
        let mut tick = Vec::new();
        let mut wait = Vec::new();
        let mut last_seq = 0u64;
        while !iox_done.load(Ordering::Relaxed) {
            while let Ok(Some(s)) = out.next_sample() {
                let now = rt::now_ns();
                if s.input_sequence > last_seq && s.input_stamp_ns > 0 {
                    last_seq = s.input_sequence;
                    lat.push(now.saturating_sub(s.input_stamp_ns));
                    tick.push(now.saturating_sub(s.stamp_ns));
                    wait.push(s.stamp_ns.saturating_sub(s.input_stamp_ns));
                }
            }
            std::thread::sleep(Duration::from_micros(10));
        }
        (lat, tick, wait)
    });

    std::thread::sleep(Duration::from_secs(2)); // discovery
    let bare = std::thread::spawn(move || bare_loop(seconds, slack));

    // The publisher: 1 kHz, phase-aligned to publish LEAD_NS before each node tick
    // (as a simulator in lockstep or an estimator synchronised to the controller
    // would), so that input → output measures the node, not a random phase wait.
    const LEAD_NS: u64 = 200_000;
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
    let (iox, iox_tick, iox_wait) = iox.join().unwrap();
    let dds = dds.join().unwrap();
    drop(publisher);

    let text = std::fs::read_to_string(&trace).unwrap();
    let _ = std::fs::remove_file(&trace);
    let rows: Vec<[u64; 3]> = text
        .lines()
        .skip(1)
        .filter_map(|l| {
            let v: Vec<u64> = l.split(',').filter_map(|x| x.parse().ok()).collect();
            (v.len() == 3).then(|| [v[0], v[1], v[2]])
        })
        .collect();
    // The node's ticks while the publisher ran (skip the first 2 s of discovery).
    let skip = 2000.min(rows.len());
    let span = &rows[skip..(skip + n as usize).min(rows.len())];
    let node_wake = percentiles(&span.iter().map(|r| r[0]).collect::<Vec<_>>());
    let compute = percentiles(&span.iter().map(|r| r[1]).collect::<Vec<_>>());
    let bare_wake = percentiles(&bare);
    let iox_lat = percentiles(&iox);
    let dds_lat = percentiles(&dds);
    let st = summary.stats;
    println!(
        "latency benchmark: {seconds} s at 1 kHz, {} node ticks measured, {} overruns in the whole run",
        span.len(),
        st.overruns
    );
    println!();
    println!("| µs | p50 | p99 | p99.9 | max |");
    println!("|---|---|---|---|---|");
    let row = |name: &str, p: [f64; 4]| println!("| {name} | {:.1} | {:.1} | {:.1} | {:.1} |", p[0], p[1], p[2], p[3]);
    row("bare loop wake-up lateness", bare_wake);
    row("node wake-up lateness", node_wake);
    row("node compute per tick", compute);
    row(
        &format!(
            "input → iceoryx2 output, input published {} µs before the tick ({} samples)",
            LEAD_NS / 1000,
            iox.len()
        ),
        iox_lat,
    );
    row("input published → tick wake-up that took it", percentiles(&iox_wait));
    row("tick wake-up → iceoryx2 output received", percentiles(&iox_tick));
    row(
        &format!("input → DDS /foot_forces, same ({} samples)", dds.len()),
        dds_lat,
    );
    println!();
    println!(
        "node / bare wake-up: p50 {:.2}x, p99 {:.2}x, p99.9 {:.2}x",
        node_wake[0] / bare_wake[0].max(0.1),
        node_wake[1] / bare_wake[1],
        node_wake[2] / bare_wake[2]
    );
    let names = helicoid_node::result::Status::ALL.map(|s| s.as_str());
    let counts: Vec<String> = names
        .iter()
        .zip(st.status_counts)
        .filter(|(_, c)| *c > 0)
        .map(|(n, c)| format!("{n} {c}"))
        .collect();
    println!("statuses over the whole run: {}", counts.join(", "));
    // SAFETY: every port of the prefix is gone (node joined, subscribers dropped).
    unsafe { helicoid_ipc::remove_prefix_segment(&prefix) };
}
