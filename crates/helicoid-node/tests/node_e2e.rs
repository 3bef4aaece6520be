//! The node as a separate process: iceoryx2 publisher (this test) → `helicoid run` →
//! iceoryx2 output (this test). Input timeout, publisher restart, hot reload and
//! SIGTERM. Each test isolates itself with its own iceoryx2 prefix and DDS domain.

use helicoid_ipc::{ContactState, ContactStatePublisher, ForceSetpoints, ForceSetpointsSubscriber, ServiceConfig};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

#[path = "common/bad_input.rs"]
mod matrix;

const DEFAULT: &str = include_str!("../../../config/hexapod.yaml");

struct Node {
    child: Child,
    dir: PathBuf,
    prefix: String,
    _serial: std::sync::MutexGuard<'static, ()>,
}

/// One node process at a time: five 1 kHz nodes at once on a 2-core machine would
/// test the machine, not the node.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

impl Node {
    fn start(name: &str, domain: u16, config: &str) -> Node {
        Node::start_with(name, domain, config, &[])
    }

    fn start_with(name: &str, domain: u16, config: &str, extra: &[&str]) -> Node {
        Node::spawn(name, domain, config, extra, |_| {})
    }

    /// `helicoid run --config DIR/node.yaml` (`config` written there) with its own iceoryx2
    /// prefix, the further arguments `extra`, ROS_DOMAIN_ID `domain` and loopback-only DDS;
    /// `adjust` changes the command last (its environment). stderr goes to DIR/stderr.log.
    fn spawn(name: &str, domain: u16, config: &str, extra: &[&str], adjust: impl FnOnce(&mut Command)) -> Node {
        let guard = SERIAL.lock().unwrap_or_else(|p| p.into_inner());
        let prefix = format!("hlc{}{}_", name, std::process::id());
        let dir = std::env::temp_dir().join(format!("helicoid-e2e-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("node.yaml"), config).unwrap();
        // stderr to a file: an unread pipe could fill up and stall the node's logging.
        let log = std::fs::File::create(dir.join("stderr.log")).unwrap();
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_helicoid"));
        cmd.args(["run", "--config"])
            .arg(dir.join("node.yaml"))
            .args(["--set", &format!("ipc.prefix={prefix}")])
            // These tests check behaviour, not timing: a solver budget that a loaded test
            // machine cannot miss, so that statuses are the allocator's, not `timeout`.
            // Both overrides hold across the hot-reload test's edits of the file.
            .args(["--set", "allocator.time_budget_us=100000"])
            .args(extra)
            .env("ROS_DOMAIN_ID", domain.to_string())
            .env("ROS_LOCALHOST_ONLY", "1")
            .stdout(Stdio::null())
            .stderr(log);
        adjust(&mut cmd);
        let child = cmd.spawn().unwrap();
        Node {
            child,
            dir,
            prefix,
            _serial: guard,
        }
    }

    fn log(&self) -> String {
        std::fs::read_to_string(self.dir.join("stderr.log")).unwrap_or_default()
    }

    /// Until the node logs that its ROS 2 output started (its file watcher runs from then);
    /// fails after [`HANG`] or when the node exits first.
    fn wait_started(&mut self) {
        let end = Instant::now() + HANG;
        while !self.log().contains("ROS 2 output started") {
            assert!(
                self.child.try_wait().unwrap().is_none(),
                "the node exited: {}",
                self.log()
            );
            assert!(Instant::now() < end, "the node did not start: {}", self.log());
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    fn config_path(&self) -> PathBuf {
        self.dir.join("node.yaml")
    }

    fn service(&self, base: ServiceConfig) -> ServiceConfig {
        base.prefix(self.prefix.clone())
    }

    /// SIGTERM, then the exit code and stderr.
    fn stop(self) -> (i32, String) {
        // SAFETY: plain kill(2) on our child.
        unsafe { libc::kill(self.child.id() as i32, libc::SIGTERM) };
        self.exit(Duration::from_secs(10))
    }

    /// The exit code (-2: killed after `timeout`) and stderr of a node that stops by itself.
    fn exit(mut self, timeout: Duration) -> (i32, String) {
        let deadline = Instant::now() + timeout;
        let code = loop {
            if let Some(st) = self.child.try_wait().unwrap() {
                break st.code().unwrap_or(-1);
            }
            if Instant::now() > deadline {
                let _ = self.child.kill();
                break -2;
            }
            std::thread::sleep(Duration::from_millis(10));
        };
        (code, self.log())
    }
}

impl Drop for Node {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// Removes what iceoryx2 keeps of a test's prefix once every port of it is dropped.
fn cleanup(prefix: &str) {
    // SAFETY: called at the end of a test, after the node exited and the test's ports
    // were dropped; the prefix is unique to the test.
    unsafe { helicoid_ipc::remove_prefix_segment(prefix) };
}

/// Opens the node's output, retrying while the node starts.
fn output(node: &Node) -> ForceSetpointsSubscriber {
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        match ForceSetpointsSubscriber::new(&node.service(ServiceConfig::foot_forces())) {
            Ok(s) => return s,
            Err(e) if Instant::now() < deadline => {
                let _ = e;
                std::thread::sleep(Duration::from_millis(50));
            }
            Err(e) => panic!("node output never appeared: {e}"),
        }
    }
}

fn publisher(node: &Node) -> ContactStatePublisher {
    ContactStatePublisher::new(&node.service(ServiceConfig::contact_state())).unwrap()
}

fn sample(seq: u64, lateral: f64) -> ContactState {
    let mut s = ContactState::standing_hexapod(20.0);
    s.sequence = seq;
    s.stamp_ns = helicoid_ipc::monotonic_now_ns();
    s.wrench_force[1] = lateral;
    s
}

/// Waits (sleeping on the node's answer signal) for the answer to `seq`, up to `timeout`.
fn answer_to(out: &mut ForceSetpointsSubscriber, seq: u64, timeout: Duration) -> Option<ForceSetpoints> {
    let end = Instant::now() + timeout;
    loop {
        while let Some(s) = out.next_sample().unwrap() {
            if s.input_sequence >= seq {
                return Some(s);
            }
        }
        let now = Instant::now();
        if now >= end {
            return None;
        }
        out.wait_for_signal((end - now).min(Duration::from_millis(100)))
            .unwrap();
    }
}

/// Publishes at ~500 Hz for `dur`, returning the outputs read meanwhile.
fn drive(
    p: &ContactStatePublisher,
    out: &mut ForceSetpointsSubscriber,
    seq: &mut u64,
    lateral: f64,
    dur: Duration,
) -> Vec<ForceSetpoints> {
    let mut got = vec![];
    let end = Instant::now() + dur;
    while Instant::now() < end {
        *seq += 1;
        p.publish(&sample(*seq, lateral)).unwrap();
        std::thread::sleep(Duration::from_millis(2));
        while let Some(s) = out.next_sample().unwrap() {
            got.push(s);
        }
    }
    got
}

fn collect(out: &mut ForceSetpointsSubscriber, dur: Duration) -> Vec<ForceSetpoints> {
    let mut got = vec![];
    let end = Instant::now() + dur;
    while Instant::now() < end {
        while let Some(s) = out.next_sample().unwrap() {
            got.push(s);
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    got
}

/// How long a test waits for an event before it fails: a hang guard, not a measure.
const HANG: Duration = Duration::from_secs(20);

/// A throughput bound (output rates and gaps, a reload's latency): they measure how the
/// machine schedules this test's thread, not the node's logic. Asserted with
/// `HELICOID_TIMING=1` (a quiet machine); otherwise printed as a figure.
fn timing_bound(ok: bool, what: impl FnOnce() -> String) {
    if std::env::var("HELICOID_TIMING").as_deref() == Ok("1") {
        assert!(ok, "{}", what());
    } else if !ok {
        println!(
            "timing bound missed (asserted only under HELICOID_TIMING=1): {}",
            what()
        );
    }
}

/// Runs `step` (which adds outputs) until `done(outputs so far)` or [`HANG`] (then fails,
/// naming `what`).
fn until(
    what: &str,
    mut step: impl FnMut(&mut Vec<ForceSetpoints>),
    mut done: impl FnMut(&[ForceSetpoints]) -> bool,
) -> Vec<ForceSetpoints> {
    let mut got = vec![];
    let end = Instant::now() + HANG;
    while !done(&got) {
        assert!(
            Instant::now() < end,
            "{what}: not within {HANG:?} ({} outputs)",
            got.len()
        );
        step(&mut got);
    }
    got
}

/// Reads outputs until `done(outputs so far)` or [`HANG`] (then fails, naming `what`).
fn collect_until(
    out: &mut ForceSetpointsSubscriber,
    what: &str,
    done: impl FnMut(&[ForceSetpoints]) -> bool,
) -> Vec<ForceSetpoints> {
    until(what, |got| got.extend(collect(out, Duration::from_millis(1))), done)
}

/// Publishes at ~500 Hz until `done(outputs so far)` or [`HANG`] (then fails).
fn drive_until(
    p: &ContactStatePublisher,
    out: &mut ForceSetpointsSubscriber,
    seq: &mut u64,
    lateral: f64,
    what: &str,
    done: impl FnMut(&[ForceSetpoints]) -> bool,
) -> Vec<ForceSetpoints> {
    until(
        what,
        |got| got.extend(drive(p, out, seq, lateral, Duration::from_millis(2))),
        done,
    )
}

fn fast_paths(got: &[ForceSetpoints]) -> usize {
    got.iter().filter(|s| status(s) == "fast_path").count()
}

fn total_z(s: &ForceSetpoints) -> f64 {
    s.forces[..s.contact_count as usize].iter().map(|f| f[2]).sum()
}

fn status(s: &ForceSetpoints) -> &'static str {
    s.status().map(|s| s.as_str()).unwrap_or("?")
}

#[test]
fn serves_forces_then_times_out_and_ramps_then_resumes_after_a_publisher_restart() {
    let node = Node::start("basic", 61, DEFAULT);
    let mut out = output(&node);
    // Before any input: no_input, zero forces, at deadline ticks.
    let idle = collect_until(&mut out, "30 outputs before any input", |g| g.len() > 30);
    assert!(idle.iter().all(|s| status(s) == "no_input" && total_z(s) == 0.0));

    let mut seq = 0;
    let p = publisher(&node);
    let got = drive_until(&p, &mut out, &mut seq, 0.0, "50 fast_path answers", |g| {
        fast_paths(g) > 50
    });
    let served: Vec<_> = got.iter().filter(|s| status(s) == "fast_path").collect();
    let last = served.last().unwrap();
    assert!((total_z(last) - 196.2).abs() < 1e-6);
    assert!(last.input_sequence + 100 > seq, "answers a recent sample");

    // The publisher goes away: input_timeout, hold, ramp to zero (50 + 100 + 400 ms).
    drop(p);
    let quiet = collect_until(&mut out, "the ramp to zero", |g| {
        g.last()
            .is_some_and(|s| status(s) == "input_timeout" && total_z(s) == 0.0)
    });
    let timeouts: Vec<_> = quiet.iter().filter(|s| status(s) == "input_timeout").collect();
    // 550 ms of input_timeout outputs at 1 kHz; the test reads through a queue of 4.
    assert!(timeouts.len() > 10, "{} input_timeout outputs", timeouts.len());
    timing_bound(timeouts.len() > 100, || {
        format!("{} input_timeout outputs read", timeouts.len())
    });
    assert!((total_z(timeouts[0]) - 196.2).abs() < 1e-6, "held first");
    assert_eq!(total_z(quiet.last().unwrap()), 0.0, "ramped to zero");
    let mut prev = f64::INFINITY;
    for s in &timeouts {
        assert!(total_z(s) <= prev + 1e-9, "the ramp only goes down");
        prev = total_z(s);
    }

    // A new publisher process would start its sequence again: resumes.
    let p = publisher(&node);
    let mut seq = 0;
    let got = drive_until(&p, &mut out, &mut seq, 0.0, "resumed: 30 fast_path answers", |g| {
        fast_paths(g) > 30
    });
    let resumed: Vec<_> = got.iter().filter(|s| status(s) == "fast_path").collect();
    assert!(resumed.last().unwrap().input_sequence <= seq);

    let prefix = node.prefix.clone();
    let (code, err) = node.stop();
    drop((p, out));
    cleanup(&prefix);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("stopped after"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

/// Publishes samples made by `make(seq)` at ~500 Hz for `dur`, returning the outputs
/// read meanwhile.
fn drive_with(
    p: &ContactStatePublisher,
    out: &mut ForceSetpointsSubscriber,
    seq: &mut u64,
    dur: Duration,
    mut make: impl FnMut(u64) -> ContactState,
) -> Vec<ForceSetpoints> {
    let mut got = vec![];
    let end = Instant::now() + dur;
    while Instant::now() < end {
        *seq += 1;
        p.publish(&make(*seq)).unwrap();
        std::thread::sleep(Duration::from_millis(2));
        while let Some(s) = out.next_sample().unwrap() {
            got.push(s);
        }
    }
    got
}

/// Every payload row of the bad-input matrix, sent to the node process over iceoryx2
/// between valid samples: each gets its status on the output, every output number
/// is finite, swing feet carry nothing, and the output never pauses.
#[test]
fn every_bad_input_row_through_the_node_process_keeps_it_at_rate() {
    use matrix::{NodeOnly, WEIGHT};
    // An input timeout three times the shipped one, so that this test's thread being
    // descheduled between two samples does not reach it (the rows are checked for their
    // own statuses, not input_timeout), and below the 200 ms of the old-stamp row.
    let config = DEFAULT.replace("input_timeout_ms: 50.0", "input_timeout_ms: 150.0");
    assert_ne!(config, DEFAULT);
    let node = Node::start("bad", 62, &config);
    let mut out = output(&node);
    let p = publisher(&node);
    let mut seq = 0;
    let mut all = drive(&p, &mut out, &mut seq, 0.0, Duration::from_millis(300));
    let mut rows: Vec<(String, ContactState, Vec<&str>, bool)> = vec![];
    for c in matrix::cases() {
        let (expect, keeps_forces) = match c.node {
            matrix::Node::Ok(allowed) => (allowed.to_vec(), false),
            matrix::Node::Reject(_) => (vec!["rejected_input"], true),
            matrix::Node::Config { .. } => continue,
        };
        rows.push((c.name.into(), matrix::payload(&c, 0, 0), expect, keeps_forces));
    }
    // Node-only rows: damaged relative to the sequence at send time (below).
    let node_only = matrix::node_only();
    let mut checked = 0;
    for k in 0..rows.len() + node_only.len() {
        let (name, expect, keeps) = if k < rows.len() {
            (rows[k].0.clone(), rows[k].2.clone(), rows[k].3)
        } else {
            let (n, _, e) = node_only[k - rows.len()];
            let expect = match e {
                NodeOnly::Reject(_) => vec!["rejected_input"],
                NodeOnly::Stale => vec!["fast_path"],
            };
            (n.to_string(), expect, true)
        };
        // 25 ms of the row (shorter than the 50 ms input timeout), then valid input.
        let last_good = seq;
        let got = drive_with(&p, &mut out, &mut seq, Duration::from_millis(25), |sq| {
            let now = helicoid_ipc::monotonic_now_ns();
            if k < rows.len() {
                ContactState {
                    sequence: sq,
                    stamp_ns: now,
                    ..rows[k].1
                }
            } else {
                matrix::damaged(node_only[k - rows.len()].1, sq, last_good, now)
            }
        });
        let after = drive(&p, &mut out, &mut seq, 0.0, Duration::from_millis(40));
        let statuses: Vec<&str> = got.iter().map(status).collect();
        // The outputs of the window: the row's status, after (at most) the valid
        // sample's fast_path still in flight.
        assert!(
            statuses.iter().all(|s| *s == "fast_path" || expect.contains(s)),
            "{name}: {statuses:?}, expected {expect:?}"
        );
        // A row that expects fast_path alone is met by fast_path alone; any other needs its status seen.
        let only_fast_path = expect == ["fast_path"] && statuses.iter().all(|s| *s == "fast_path");
        if !got.is_empty() && !only_fast_path {
            assert!(statuses.iter().any(|s| expect.contains(s)), "{name}: {statuses:?}");
        }
        checked += !got.is_empty() as usize;
        for s in &got {
            if keeps {
                assert!((total_z(s) - WEIGHT).abs() < 1e-6, "{name}: the sample was used");
            }
            for i in 0..s.contact_count as usize {
                if s.in_contact[i] == 0 {
                    assert_eq!(s.forces[i], [0.0; 3], "{name}: swing foot {i} loaded");
                } else if status(s) != "rejected_input" {
                    assert!(s.utilization[i] <= 1.0 + 1e-6, "{name}: foot {i} outside its cone");
                }
            }
        }
        assert!(
            after.iter().rev().take(3).all(|s| status(s) == "fast_path"),
            "{name}: not back to fast_path: {:?}",
            after.iter().map(status).collect::<Vec<_>>()
        );
        all.extend(got);
        all.extend(after);
    }
    assert!(
        checked * 10 >= (rows.len() + node_only.len()) * 9,
        "only {checked} rows saw outputs"
    );
    for s in &all {
        let nums = s.forces.iter().flatten().chain(&s.normal_force).chain(&s.utilization);
        assert!(nums
            .chain(&s.residual_force)
            .chain(&s.residual_torque)
            .all(|x| x.is_finite()));
        assert!(s.solve_time_us.is_finite());
    }
    // The output never paused (the subscriber's queue of 4 may drop some between reads).
    let worst = all
        .windows(2)
        .map(|w| w[1].stamp_ns.saturating_sub(w[0].stamp_ns))
        .max()
        .unwrap_or(u64::MAX);
    assert!(all.len() > 100, "{} outputs", all.len());
    timing_bound(worst < 50_000_000, || {
        format!("{} outputs, worst gap {worst} ns", all.len())
    });
    let prefix = node.prefix.clone();
    let (code, err) = node.stop();
    drop((p, out));
    cleanup(&prefix);
    assert_eq!(code, 0, "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn hot_reload_changes_friction_without_a_gap_and_refuses_restart_fields() {
    // An input timeout this test's thread cannot reach by being descheduled (the edits
    // below keep it: they change the file's own text).
    let config = DEFAULT.replace("input_timeout_ms: 50.0", "input_timeout_ms: 2000.0");
    let node = Node::start("reload", 63, &config);
    let mut out = output(&node);
    let p = publisher(&node);
    let mut seq = 0;
    // 60 N sideways on μ s = 0.6 · 0.9: inside the cones.
    let got = drive(&p, &mut out, &mut seq, 60.0, Duration::from_millis(300));
    assert_eq!(status(got.last().unwrap()), "fast_path");

    let path = node.config_path();
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(&path, text.replace("mu: 0.6 ", "mu: 0.2 ")).unwrap();
    let written = Instant::now();
    let mut got = drive_until(&p, &mut out, &mut seq, 60.0, "the new friction in effect", |g| {
        g.last().is_some_and(|s| status(s) == "degraded")
    });
    let after = written.elapsed();
    timing_bound(after < Duration::from_millis(100), || {
        format!("the reload took {after:?}")
    });
    got.extend(drive(&p, &mut out, &mut seq, 60.0, Duration::from_millis(100)));
    // Once in effect it stays.
    assert_eq!(status(got.last().unwrap()), "degraded");
    // No missed tick across the reload: consecutive outputs about 1 ms apart.
    let worst = got
        .windows(2)
        .map(|w| w[1].stamp_ns.saturating_sub(w[0].stamp_ns))
        .max()
        .unwrap_or(0);
    timing_bound(worst < 50_000_000, || format!("a gap of {worst} ns in the output"));

    // A rate change needs a restart: refused, the running config stays.
    std::fs::write(
        &path,
        text.replace("mu: 0.6 ", "mu: 0.2 ")
            .replace("rate_hz: 1000.0", "rate_hz: 250.0"),
    )
    .unwrap();
    let got = drive(&p, &mut out, &mut seq, 60.0, Duration::from_millis(200));
    assert_eq!(status(got.last().unwrap()), "degraded");
    // Garbage: refused too; still running.
    std::fs::write(&path, "legs: [[[").unwrap();
    let got = drive(&p, &mut out, &mut seq, 60.0, Duration::from_millis(200));
    assert_eq!(status(got.last().unwrap()), "degraded");
    timing_bound(got.len() > 100, || format!("{} outputs in 200 ms", got.len()));
    let prefix = node.prefix.clone();
    let (code, err) = node.stop();
    drop((p, out));
    cleanup(&prefix);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("control.rate_hz changed and needs a restart"), "{err}");
    assert!(err.contains("refused"), "{err}");
    assert!(err.contains("reloaded"), "{err}");
}

#[test]
fn check_config_validates_offline() {
    let ok = Command::new(env!("CARGO_BIN_EXE_helicoid"))
        .args(["check-config"])
        .arg(root().join("config/hexapod.yaml"))
        .output()
        .unwrap();
    assert!(ok.status.success(), "{}", String::from_utf8_lossy(&ok.stderr));
    let dir = std::env::temp_dir().join(format!("helicoid-check-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.yaml");
    std::fs::write(&bad, DEFAULT.replace("normal_max: 150.0", "normal_max: -1.0")).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_helicoid"))
        .args(["check-config"])
        .arg(&bad)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("normal_max"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

fn root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

/// iceoryx2 publisher (this test) → `helicoid run` → a ros2-client subscriber on
/// `/foot_forces` (this test, its own DDS participant).
#[test]
fn foot_forces_reach_a_ros2_client_subscriber() {
    use helicoid_msgs::{FootForces, RosMessage};
    use ros2_client::{
        dds::rustdds::DomainParticipantBuilder, Context, Name as RosName, NodeName, NodeOptions, QosProfile,
    };
    const DOMAIN: u16 = 64;
    let participant = DomainParticipantBuilder::new(DOMAIN)
        .with_only_networks([std::net::Ipv4Addr::LOCALHOST])
        .build()
        .unwrap();
    let ctx = Context::from_domain_participant(participant).unwrap();
    let mut ros = ctx
        .new_node(
            NodeName::new("/", "e2e_listener").unwrap(),
            NodeOptions::new().enable_rosout(false),
        )
        .unwrap();
    let qos = QosProfile::subscription_default()
        .reliability_best_effort()
        .history(ros2_client::qos::History::KeepLast { depth: 32 });
    let topic = ros
        .create_topic(
            &RosName::new("/", "foot_forces").unwrap(),
            FootForces::type_name(),
            &qos,
        )
        .unwrap();
    let sub = ros.create_subscription::<FootForces>(&topic, Some(qos)).unwrap();

    let node = Node::start("ros", DOMAIN, DEFAULT);
    let mut out = output(&node);
    let p = publisher(&node);
    let mut seq = 0;
    let mut got: Vec<FootForces> = vec![];
    let deadline = Instant::now() + Duration::from_secs(30);
    while Instant::now() < deadline && got.iter().filter(|m| m.status == FootForces::STATUS_FAST_PATH).count() < 20 {
        drive(&p, &mut out, &mut seq, 10.0, Duration::from_millis(10));
        while let Ok(Some((m, _))) = sub.take() {
            got.push(m);
        }
    }
    let served: Vec<_> = got
        .iter()
        .filter(|m| m.status == FootForces::STATUS_FAST_PATH)
        .collect();
    assert!(served.len() >= 20, "{} FootForces received over DDS", got.len());
    let m = served.last().unwrap();
    assert_eq!(m.header.frame_id, "base_link");
    assert_eq!(
        m.contacts.iter().map(|c| c.name.as_str()).collect::<Vec<_>>(),
        ["lf", "lm", "lr", "rf", "rm", "rr"]
    );
    let fy: f64 = m.contacts.iter().map(|c| c.force.y).sum();
    let fz: f64 = m.contacts.iter().map(|c| c.force.z).sum();
    assert!((fy - 10.0).abs() < 1e-6 && (fz - 196.2).abs() < 1e-6, "{fy} {fz}");
    assert!(m.input_sequence > 0 && m.input_sequence <= seq);
    let prefix = node.prefix.clone();
    let (code, err) = node.stop();
    drop((p, out));
    cleanup(&prefix);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn input_mode_answers_each_signalled_sample_and_a_silent_publisher_at_the_deadline() {
    // The summary outside the node's directory, which stopping the node removes.
    let summary_path = std::env::temp_dir().join(format!("helicoid-e2e-trig-{}.json", std::process::id()));
    let node = Node::start_with("trig", 64, DEFAULT, &["--summary", summary_path.to_str().unwrap()]);
    let mut out = output(&node);
    let p = publisher(&node);
    // The loop is running once it answers anything: a sample sent before a slow start
    // reaches its first tick would be older than the input timeout, stale, never answered.
    answer_to(&mut out, 0, Duration::from_secs(20)).expect("the node ticks");
    // Samples 3.7 ms apart (no multiple of the 1 ms period), each signalled: the answer to
    // each comes from a tick its signal woke.
    const N: u64 = 150;
    let mut missing = 0;
    for seq in 1..=N {
        p.publish(&sample(seq, 20.0)).unwrap();
        match answer_to(&mut out, seq, Duration::from_secs(2)) {
            Some(a) => assert_eq!(a.input_sequence, seq),
            None => missing += 1,
        }
        std::thread::sleep(Duration::from_micros(3_700));
    }
    assert_eq!(missing, 0, "answers missing");

    // A publisher that does not signal (raw iceoryx2: send, no notify) is answered at the
    // node's next deadline tick all the same.
    let mut config = helicoid_ipc::iceoryx2_config().0.clone();
    use iceoryx2::prelude::SemanticString;
    config.global.prefix = iceoryx2::prelude::FileName::new(node.prefix.as_bytes()).unwrap();
    let raw_node = iceoryx2::prelude::NodeBuilder::new()
        .config(&config)
        .signal_handling_mode(iceoryx2::prelude::SignalHandlingMode::Disabled)
        .create::<helicoid_ipc::IpcService>()
        .unwrap();
    let raw_service = raw_node
        .service_builder(&iceoryx2::prelude::ServiceName::new(helicoid_ipc::DEFAULT_CONTACT_STATE_SERVICE).unwrap())
        .publish_subscribe::<ContactState>()
        .open()
        .unwrap();
    let raw = raw_service.publisher_builder().create().unwrap();
    for seq in N + 1..=N + 20 {
        raw.send_copy(sample(seq, 20.0)).unwrap();
        let a = answer_to(&mut out, seq, Duration::from_secs(2)).expect("a silent publisher's sample is answered");
        assert_eq!(a.input_sequence, seq);
        std::thread::sleep(Duration::from_micros(3_700));
    }
    drop((raw, raw_service, raw_node));
    let prefix = node.prefix.clone();
    let (code, err) = node.stop();
    drop((p, out));
    cleanup(&prefix);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&summary_path).expect("summary written");
    let _ = std::fs::remove_file(&summary_path);
    let s: serde_json::Value = serde_json::from_str(&text).unwrap();
    let (ticks, woken) = (s["ticks"].as_u64().unwrap(), s["input_ticks"].as_u64().unwrap());
    assert_eq!(s["trigger"], "input");
    // Every signalled sample woke a tick (a few may have been taken by a deadline tick that
    // ran just before its signal). A silent sample counts only when it was already there as
    // the loop began to wait, before the deadline (it landed while the previous tick ran):
    // at most the 20 of them, never more ticks than samples.
    assert!(
        (N * 9 / 10..=N + 20).contains(&woken),
        "{woken} ticks woken by input for {N} signalled and 20 silent samples"
    );
    // And between samples the loop ticked on its own: the output never paused.
    assert!(ticks > woken + 2 * N, "{ticks} ticks, {woken} woken by input");
}

/// Payload version 2 through the node process: a v2 sample's per-tick range reaches the
/// allocation (normal_max 0 on the middle left foot: it carries nothing, the others the
/// weight), a v1 sample afterwards restores the configured range, each answer is woken by
/// its own service's signal, and the summary counts the samples per version and reports
/// the version last received.
#[test]
fn v2_ranges_reach_the_allocation_and_the_summary_reports_the_version() {
    use helicoid_ipc::{ContactStateV2, ContactStateV2Publisher};
    let summary_path = std::env::temp_dir().join(format!("helicoid-e2e-v2-{}.json", std::process::id()));
    let node = Node::start_with("v2", 65, DEFAULT, &["--summary", summary_path.to_str().unwrap()]);
    let mut out = output(&node);
    let p1 = publisher(&node);
    let p2 = ContactStateV2Publisher::new(&node.service(ServiceConfig::contact_state_v2())).unwrap();
    let v2 = |seq: u64| {
        let mut s = ContactStateV2::from_v1(&sample(seq, 0.0));
        s.contacts[1].set_normal_range(Some((0.0, 0.0)));
        // A leg on foot 0 with limits far above this load: accepted, never binding.
        s.contacts[0].set_leg(Some(&helicoid::Leg::new(
            nalgebra::Matrix3::identity() * 0.1,
            nalgebra::Vector3::repeat(100.0),
        )));
        s
    };
    // The loop is running once it answers anything (a sample sent before would be older
    // than the input timeout when a slow start reaches the first tick).
    answer_to(&mut out, 0, Duration::from_secs(20)).expect("the node ticks");
    let (mut n1, mut n2) = (0u64, 0u64);
    let mut seq = 0;
    // v1, then v2, then v1 again, then v2: 40 samples each, every one answered.
    for phase in 0..4 {
        for _ in 0..40 {
            seq += 1;
            if phase % 2 == 0 {
                p1.publish(&sample(seq, 0.0)).unwrap();
                n1 += 1;
            } else {
                p2.publish(&v2(seq)).unwrap();
                n2 += 1;
            }
            let Some(a) = answer_to(&mut out, seq, Duration::from_secs(2)) else {
                let seen: Vec<_> = collect(&mut out, Duration::from_millis(50))
                    .iter()
                    .map(|s| (status(s), s.input_sequence))
                    .collect();
                panic!("phase {phase}: sample {seq} not answered; then {seen:?}");
            };
            assert_eq!(a.input_sequence, seq);
            assert!(
                matches!(status(&a), "fast_path" | "solved"),
                "phase {phase}: {}",
                status(&a)
            );
            assert!((total_z(&a) - 196.2).abs() < 1e-4, "phase {phase}: {}", total_z(&a));
            if phase % 2 == 1 {
                assert!(
                    a.normal_force[1].abs() < 1e-6,
                    "phase {phase}: foot 1 carries {} N",
                    a.normal_force[1]
                );
                assert!(a.forces[1].iter().all(|f| f.abs() < 1e-6), "{:?}", a.forces[1]);
            } else {
                // The configured range [2, 150] N is back.
                assert!(
                    a.normal_force[1] > 2.0 - 1e-6,
                    "phase {phase}: foot 1 {} N",
                    a.normal_force[1]
                );
            }
            std::thread::sleep(Duration::from_millis(3));
        }
    }
    let prefix = node.prefix.clone();
    let (code, err) = node.stop();
    drop((p1, p2, out));
    cleanup(&prefix);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&summary_path).expect("summary written");
    let _ = std::fs::remove_file(&summary_path);
    let s: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(s["input_version"], 2, "{text}");
    assert_eq!(s["samples_by_version"], serde_json::json!([n1, n2]), "{text}");
    assert_eq!(s["rejected_samples"], 0, "{text}");
}

/// `helicoid run --config FILE --set ...` while the file is edited: the override beats the
/// file, and every reload keeps it (a dropped `control.rate_hz` override would make each
/// reload a refused restart change).
#[test]
fn set_beats_the_file_and_survives_reloads() {
    let summary = std::env::temp_dir().join(format!("helicoid-e2e-set-summary-{}.json", std::process::id()));
    let summary_arg = summary.to_str().unwrap().to_string();
    let mut node = Node::start_with(
        "cliset",
        71,
        DEFAULT,
        &["--set", "control.rate_hz=250", "--summary", &summary_arg],
    );
    // The watcher starts with the ROS output; then edit a live field, back and forth.
    node.wait_started();
    let config = node.config_path();
    for k in 0..20 {
        let mu = if k % 2 == 0 { "0.3" } else { "0.4" };
        // Written aside and renamed, so that the watcher never reads a half-written file.
        let tmp = config.with_extension("yaml.tmp");
        std::fs::write(&tmp, DEFAULT.replace("mu: 0.6 ", &format!("mu: {mu} "))).unwrap();
        std::fs::rename(&tmp, &config).unwrap();
        std::thread::sleep(Duration::from_millis(60));
    }
    let prefix = node.prefix.clone();
    let (code, err) = node.stop();
    cleanup(&prefix);
    assert_eq!(code, 0, "{err}");
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    std::fs::remove_file(&summary).unwrap();
    assert_eq!(s["rate_hz"], 250.0, "{s}");
    assert!(s["reloads_applied"].as_u64().unwrap() >= 1, "{s}\n{err}");
    assert_eq!(s["reloads_rejected"], 0, "{s}\n{err}");
    assert!(!err.contains("needs a restart"), "{err}");
}

#[test]
fn a_localhost_only_run_logs_no_misleading_noise_to_a_file() {
    // The log of a node run as the simulator and the tests run it (stderr to a file,
    // DDS on loopback): no colour codes, no iceoryx2 "No config file was loaded"
    // (the node says which iceoryx2 config it uses instead), no RustDDS errors at
    // shutdown, no "ROS_DISTRO is not set".
    let node = Node::spawn("quiet", 71, DEFAULT, &["--duration", "1.5"], |cmd| {
        cmd.env_remove("ROS_LOCALHOST_ONLY")
            .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
            .env_remove("ROS_DISTRO")
            .env_remove("NO_COLOR")
            .env_remove("RUST_LOG")
            .env_remove("IOX2_LOG_LEVEL");
    });
    let prefix = node.prefix.clone();
    let (code, log) = node.exit(HANG);
    cleanup(&prefix);
    assert_eq!(code, 0, "{log}");
    assert!(log.contains("stopped after"), "{log}");
    assert!(log.contains("localhost_only=true"), "{log}");
    assert!(log.contains("iceoryx2 config: "), "{log}");
    assert!(log.contains(&format!("prefix \"{prefix}\" (ipc.prefix)")), "{log}");
    for noise in ["\x1b[", "ERROR", "No config file was loaded", "ROS_DISTRO is not set"] {
        assert!(!log.contains(noise), "{noise:?} in the log:\n{log}");
    }
}
