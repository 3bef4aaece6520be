//! Test fixture for the ROS 2 publisher thread alone (no real-time loop, no iceoryx2):
//! starts `helicoid_node::ros::RosOutput` on a given DDS domain (loopback only), feeds it
//! synthetic `TickResult`s through the triple buffer at a fixed rate, then a final result
//! with status `input_timeout`, sets the stop flag and joins.
//!
//! ```text
//! ros_publish_fixture --domain 17 [--rate 500] [--seconds 3] [--wait-seconds 0]
//!                     [--qos best_effort|reliable] [--log TEXT]
//! ```
//!
//! Synthetic values (tick k = 1, 2, ...; the Python test recomputes them):
//! * legs `left_front`, `rf`, `lh_leg`, `right_hind`; leg `i` is in swing when
//!   `(k + i) % 4 == 0`, else in stance;
//! * `input_sequence = k`, `input_stamp_ns = k * 1_000_000 + 7`, `wall_ns =
//!   1_700_000_000_000_000_000 + k * 1_000_000`;
//! * stance leg i: position `(0.3 - 0.2 i, 0.15 i, -0.4)`, force `(0.5 + i, -0.25 i,
//!   20 + i + k / 1000)`, equilibrating `(0.5, 0, 20 + i)`, interaction = force −
//!   equilibrating, normal force = force z, utilisation `0.01 i`, normal +z, usable μ 0.5;
//! * legs 0 and 2 have a leg (J = 0.1 I): in stance joint torques `−0.1 force`, torque
//!   limits 5 N·m (leg 0) and 2 N·m (leg 2), torque utilisation `max_k |τ_k| / limit`,
//!   limited when it is ≥ 1 − 1e-6 (leg 2 always, leg 0 never); fallback none;
//! * status `solved`, iterations `k % 50`, solve time `k / 100` µs, residual
//!   `((0, 0, 1e-9), (0, 0, -1e-9))`, screw helix u = z, L = 2, h = 0.01, ρ = (0.05, 0, 0);
//! * the final result (tick N + 1): status `input_timeout`, every force zero, the screw a
//!   translation along +z.
//!
//! Prints one JSON line when started and one with the counters when done.

use std::{
    sync::{
        atomic::{AtomicBool, Ordering},
        Arc,
    },
    time::{Duration, Instant},
};

use helicoid::{Name, Screw, Wrench};
use helicoid_node::{
    result::{StatsSnapshot, Status, TickResult},
    ros::{LogLevel, QosConfig, Reliability, RosConfig, RosOutput},
};
use nalgebra::Vector3;

const LEGS: [&str; 4] = ["left_front", "rf", "lh_leg", "right_hind"];

fn synthetic(k: u64) -> TickResult {
    let mut r = TickResult {
        tick: k,
        wall_ns: 1_700_000_000_000_000_000 + k as i64 * 1_000_000,
        mono_ns: k * 1_000_000,
        input_sequence: k,
        input_stamp_ns: k * 1_000_000 + 7,
        status: Status::Solved,
        contact_count: LEGS.len(),
        iterations: (k % 50) as u32,
        solve_time_us: k as f64 / 100.0,
        residual: Wrench::new(Vector3::new(0.0, 0.0, 1e-9), Vector3::new(0.0, 0.0, -1e-9)),
        screw: Screw::Helix {
            u: Vector3::z(),
            l: 2.0,
            h: 0.01,
            rho: Vector3::new(0.05, 0.0, 0.0),
        },
        ..TickResult::default()
    };
    for (i, leg) in LEGS.iter().enumerate() {
        let fi = i as f64;
        r.names[i] = Name::new(leg).expect("short name");
        r.positions[i] = Vector3::new(0.3 - 0.2 * fi, 0.15 * fi, -0.4);
        r.normals[i] = Vector3::z();
        r.usable_mu[i] = 0.5;
        let stance = !(k + i as u64).is_multiple_of(4);
        r.in_contact[i] = stance;
        if stance {
            r.forces[i] = Vector3::new(0.5 + fi, -0.25 * fi, 20.0 + fi + k as f64 / 1000.0);
            r.equilibrating[i] = Vector3::new(0.5, 0.0, 20.0 + fi);
            r.interaction[i] = r.forces[i] - r.equilibrating[i];
            r.normal_force[i] = r.forces[i].z;
            r.utilization[i] = 0.01 * fi;
        }
        r.has_leg[i] = i % 2 == 0;
        if stance && r.has_leg[i] {
            let f = r.forces[i];
            r.joint_torques[i] = Vector3::new(-0.1 * f.x, -0.1 * f.y, -0.1 * f.z);
            let limit = if i == 0 { 5.0 } else { 2.0 };
            r.torque_utilization[i] = r.joint_torques[i].abs().max() / limit;
            r.torque_limited[i] = helicoid_qp::torque_limit_active(r.torque_utilization[i]);
        }
    }
    r
}

/// Test fixture for the ROS 2 publisher thread alone.
#[derive(clap::Parser)]
struct Cli {
    /// DDS domain id (loopback only).
    #[arg(long)]
    domain: u16,
    /// Results per second.
    #[arg(long, default_value_t = 500.0)]
    rate: f64,
    /// Publishing time, s.
    #[arg(long, default_value_t = 3.0)]
    seconds: f64,
    /// Wait this long after starting before publishing, s.
    #[arg(long = "wait-seconds", default_value_t = 0.0)]
    wait_seconds: f64,
    /// /foot_forces reliability.
    #[arg(long, value_enum, default_value_t = Qos::BestEffort)]
    qos: Qos,
    /// A /rosout line to log every 500 ms (none when empty).
    #[arg(long, default_value = "")]
    log: String,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum Qos {
    #[value(name = "best_effort")]
    BestEffort,
    Reliable,
}

fn main() {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn,rustdds=error")),
        )
        .with_writer(std::io::stderr)
        .init();
    let Cli {
        domain,
        rate,
        seconds,
        wait_seconds: wait,
        qos,
        log,
    } = clap::Parser::parse();
    let reliability = match qos {
        Qos::BestEffort => Reliability::BestEffort,
        Qos::Reliable => Reliability::Reliable,
    };
    let cfg = RosConfig {
        domain_id: Some(domain),
        localhost_only: true,
        frame_id: "base_link".into(),
        foot_forces_qos: QosConfig { reliability, depth: 1 },
        diagnostics_rate_hz: 2.0,
        ..RosConfig::default()
    };
    let legs: Vec<String> = LEGS.iter().map(|s| s.to_string()).collect();
    let (mut results_in, results_out) = triple_buffer::triple_buffer(&TickResult::default());
    let (mut stats_in, stats_out) = triple_buffer::triple_buffer(&StatsSnapshot::default());
    let stop = Arc::new(AtomicBool::new(false));
    let ros = match RosOutput::spawn(&cfg, &legs, results_out, stats_out, None, Arc::clone(&stop)) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("ros_publish_fixture: {e}");
            std::process::exit(1);
        }
    };
    println!("{{\"event\": \"started\", \"domain\": {domain}, \"rate_hz\": {rate}, \"seconds\": {seconds}}}");
    std::thread::sleep(Duration::from_secs_f64(wait));
    let period = Duration::from_secs_f64(1.0 / rate);
    let n = (rate * seconds).round().max(1.0) as u64;
    let start = Instant::now();
    let mut last_log = start - Duration::from_secs(1);
    let mut stats = StatsSnapshot {
        rate_hz: rate,
        ..Default::default()
    };
    for k in 1..=n {
        let r = synthetic(k);
        results_in.write(r);
        stats.ticks = k;
        stats.status_counts[Status::Solved as usize] = k;
        stats.wakeup_us = [10.0, 50.0, 100.0, 200.0];
        if k % 50 == 0 {
            stats_in.write(stats);
        }
        if !log.is_empty() && last_log.elapsed() >= Duration::from_millis(500) {
            ros.log(LogLevel::Info, format!("{log} (tick {k})"));
            last_log = Instant::now();
        }
        let next = start + period * k as u32;
        if let Some(d) = next.checked_duration_since(Instant::now()) {
            std::thread::sleep(d);
        }
    }
    // The final answer: the loop stops after an input timeout ramped the forces to zero.
    let mut last = synthetic(n + 1);
    last.status = Status::InputTimeout;
    for i in 0..LEGS.len() {
        last.forces[i] = Vector3::zeros();
        last.equilibrating[i] = Vector3::zeros();
        last.interaction[i] = Vector3::zeros();
        last.normal_force[i] = 0.0;
        last.utilization[i] = 0.0;
        last.joint_torques[i] = Vector3::zeros();
        last.torque_utilization[i] = 0.0;
        last.torque_limited[i] = false;
    }
    last.screw = Screw::Translation {
        direction: Vector3::z(),
    };
    results_in.write(last);
    stop.store(true, Ordering::Release);
    let logger = ros.logger();
    if let Err(e) = ros.join() {
        eprintln!("ros_publish_fixture: {e}");
        std::process::exit(1);
    }
    let counts = logger.counts();
    println!(
        "{{\"event\": \"done\", \"ticks\": {n}, \"foot_forces\": {}, \"diagnostics\": {}, \
         \"markers\": {}, \"logs\": {}, \"publish_errors\": {}}}",
        counts.foot_forces, counts.diagnostics, counts.markers, counts.logs, counts.publish_errors
    );
}
