//! The node: a fixed-rate real-time loop between iceoryx2 input and the output
//! threads, in the manner of ros2_control: real-time setup (warn when refused), then
//! read → update → write against absolute deadlines, overruns counted and skipped.
//!
//! Threads: `helicoid-rt` (the loop: no locks shared with other threads, no blocking
//! calls; results leave through wait-free single-slot buffers), `helicoid-ros` (the
//! ROS 2 publisher and parameter server, [`crate::ros`]), `helicoid-reload` (hot reload;
//! both change the configuration through [`crate::live::LiveConfig`]), `helicoid-sweep`
//! (removes the iceoryx2 resources of dead peers once a second), plus RustDDS's own.

use crate::config::{Live, NodeConfig, Override};
use crate::controller::Controller;
use crate::error::NodeError;
use crate::live::LiveConfig;
use crate::reload::{self, ReloadCounters, Watcher};
use crate::result::{StatsSnapshot, Status, TickResult};
use crate::rt;
use crate::stats::Histogram;
use helicoid_ipc::{ContactStateSubscriber, ForceSetpoints, ForceSetpointsPublisher, ServiceConfig};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// What a run did, returned when the loop stops.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RunSummary {
    /// The final statistics.
    pub stats: StatsSnapshot,
}

/// Options of one run besides the configuration.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// The file the configuration came from: watched for hot reload.
    pub config_path: Option<PathBuf>,
    /// The `--set` overrides the configuration was loaded with: applied again to every new
    /// content of `config_path` (see [`crate::reload`]).
    pub overrides: Vec<Override>,
    /// Stop after this many seconds (tests, benchmarks); none = until a signal.
    pub duration_s: Option<f64>,
    /// Write every tick's wake-up lateness, compute time and input age (ns) as CSV
    /// here at exit (latency benchmark). The samples are kept in a buffer allocated
    /// before the loop starts.
    pub trace_path: Option<PathBuf>,
}

fn service(cfg: &NodeConfig, name: &str, base: ServiceConfig) -> ServiceConfig {
    let s = base.service_name(name);
    match &cfg.ipc.prefix {
        Some(p) => s.prefix(p.clone()),
        None => s,
    }
}

/// Fills the iceoryx2 output payload from a tick result. Real-time safe.
pub fn fill_setpoints(r: &TickResult, out: &mut ForceSetpoints) {
    out.version = helicoid_ipc::FORCE_SETPOINTS_VERSION;
    out.set_status(r.status);
    out.contact_count = r.contact_count as u32;
    out.input_sequence = r.input_sequence;
    out.input_stamp_ns = r.input_stamp_ns;
    out.stamp_ns = r.mono_ns;
    for i in 0..crate::result::MAX_CONTACTS {
        out.forces[i] = r.forces[i].into();
        out.normal_force[i] = r.normal_force[i];
        out.utilization[i] = r.utilization[i];
        out.in_contact[i] = r.in_contact[i] as u8;
    }
    out.residual_force = r.residual.force.into();
    out.residual_torque = r.residual.torque.into();
    out.iterations = r.iterations;
    out.solve_time_us = r.solve_time_us;
}

/// Runs the node until `stop` is set (by SIGINT/SIGTERM in the binary) or the
/// duration ends: the loop finishes its tick, the final status is published, and
/// the threads are joined. Not real-time safe itself; it starts the loop thread.
pub fn run(cfg: NodeConfig, opts: RunOptions, stop: Arc<AtomicBool>) -> Result<RunSummary, NodeError> {
    cfg.validate()?;
    let mut controller = Controller::new(&cfg)?;
    let sub = ContactStateSubscriber::new(&service(
        &cfg,
        &cfg.ipc.contact_state_service,
        ServiceConfig::contact_state(),
    ))?;
    let publ = ForceSetpointsPublisher::new(&service(
        &cfg,
        &cfg.ipc.foot_forces_service,
        ServiceConfig::foot_forces(),
    ))?;

    let (results_in, results_out) = triple_buffer::TripleBuffer::new(&TickResult::default()).split();
    let (stats_in, stats_out) = triple_buffer::TripleBuffer::new(&StatsSnapshot::default()).split();
    let (live_in, live_out) = triple_buffer::TripleBuffer::new(controller.live()).split();
    let counters = Arc::new(ReloadCounters::default());
    // File edits (helicoid-reload) and parameter sets (helicoid-ros) change it; the loop
    // only reads `live_out`.
    let live = Arc::new(Mutex::new(LiveConfig::new(cfg.clone(), live_in, Arc::clone(&counters))));

    let (ros_stop, reload_stop, sweep_stop) = (
        Arc::new(AtomicBool::new(false)),
        Arc::new(AtomicBool::new(false)),
        Arc::new(AtomicBool::new(false)),
    );
    // A setup step that fails, or a panicking loop, stops the threads already started.
    let _stop_helpers = StopOnDrop([&ros_stop, &reload_stop, &sweep_stop].map(Arc::clone));
    let ros = crate::ros::RosOutput::spawn(
        &cfg.ros,
        &cfg.legs.names(),
        results_out,
        stats_out,
        Some(Arc::clone(&live)),
        Arc::clone(&ros_stop),
    )?;

    let reloader = match &opts.config_path {
        Some(p) => Some(
            reload::spawn(
                Watcher::new(p.clone(), opts.overrides.clone()),
                Arc::clone(&live),
                Arc::clone(&reload_stop),
            )
            .map_err(|source| NodeError::Spawn {
                thread: "helicoid-reload",
                source,
            })?,
        ),
        None => None,
    };

    let sweeper = spawn_sweeper(cfg.ipc.prefix.clone(), ros.logger(), Arc::clone(&sweep_stop)).map_err(|source| {
        NodeError::Spawn {
            thread: "helicoid-sweep",
            source,
        }
    })?;

    let loop_cfg = LoopParams {
        period_ns: (1e9 / cfg.control.rate_hz).round() as u64,
        stats_every: ((cfg.control.stats_period_ms / 1e3) * cfg.control.rate_hz)
            .round()
            .max(1.0) as u64,
        rate_hz: cfg.control.rate_hz,
        realtime: cfg.realtime,
        duration_ns: opts.duration_s.map(|s| (s * 1e9) as u64),
        trace: opts.trace_path.is_some(),
    };
    let rt_stop = Arc::clone(&stop);
    let rt_counters = Arc::clone(&counters);
    let handle = std::thread::Builder::new()
        .name("helicoid-rt".into())
        .spawn(move || {
            let mut io = LoopIo {
                sub,
                publ,
                results_in,
                stats_in,
                live_out,
                counters: rt_counters,
            };
            run_loop(&mut controller, &mut io, &loop_cfg, &rt_stop)
        })
        .map_err(|source| NodeError::Spawn {
            thread: "helicoid-rt",
            source,
        })?;
    let (stats, trace) = handle.join().map_err(|_| NodeError::Panicked("helicoid-rt"))?;

    reload_stop.store(true, Ordering::Relaxed);
    sweep_stop.store(true, Ordering::Relaxed);
    if let Some(r) = reloader {
        let _ = r.join();
    }
    let _ = sweeper.join();
    // The loop's final result is already in the slot; Release pairs with the ROS
    // thread's Acquire so that it sees it.
    ros_stop.store(true, Ordering::Release);
    ros.join()?;
    if let (Some(path), Some(trace)) = (&opts.trace_path, trace) {
        write_trace(path, &trace).map_err(|source| NodeError::Trace {
            path: path.clone(),
            source,
        })?;
    }
    Ok(RunSummary { stats })
}

/// How often `helicoid-sweep` looks for dead iceoryx2 peers.
pub const DEAD_NODE_SWEEP_PERIOD: Duration = Duration::from_secs(1);

/// Starts `helicoid-sweep`: every [`DEAD_NODE_SWEEP_PERIOD`] it removes the stale iceoryx2
/// resources of dead nodes under `prefix` ([`helicoid_ipc::remove_dead_nodes`]), so that a
/// publisher or consumer killed with SIGKILL that never comes back does not keep its port in
/// the services (counted against their publisher and subscriber limits), its shared memory
/// mapped by the loop, or its files. iceoryx2 itself does that only when a node is created or
/// dropped, which the running node never does. Each removed node is logged (tracing and
/// `/rosout`); failures are logged when they change. Not real-time: file-system work on its
/// own thread; the loop's ports see the change at their next send or receive.
fn spawn_sweeper(
    prefix: Option<String>,
    rosout: crate::ros::RosLogger,
    stop: Arc<AtomicBool>,
) -> std::io::Result<std::thread::JoinHandle<()>> {
    use crate::ros::{trace_log, LogLevel};
    const STEP: Duration = Duration::from_millis(50);
    std::thread::Builder::new()
        .name("helicoid-sweep".into())
        .spawn(move || {
            let log = |level: LogLevel, line: String| {
                trace_log!(level, line);
                rosout.log(level, line);
            };
            let mut last_problem = String::new();
            'sweeps: loop {
                let mut waited = Duration::ZERO;
                while waited < DEAD_NODE_SWEEP_PERIOD {
                    if stop.load(Ordering::Relaxed) {
                        break 'sweeps;
                    }
                    std::thread::sleep(STEP);
                    waited += STEP;
                }
                let problem = match helicoid_ipc::remove_dead_nodes(prefix.as_deref()) {
                    Ok(report) => {
                        for dead in &report.removed {
                            log(
                                LogLevel::Info,
                                format!("iceoryx2: removed the stale resources of dead node {dead}"),
                            );
                        }
                        if report.failed > 0 {
                            format!(
                                "iceoryx2: the stale resources of {} dead node(s) could not be removed",
                                report.failed
                            )
                        } else {
                            String::new()
                        }
                    }
                    Err(e) => format!("iceoryx2: cannot look for dead nodes: {e}"),
                };
                if problem != last_problem && !problem.is_empty() {
                    log(LogLevel::Warn, problem.clone());
                }
                last_problem = problem;
            }
        })
}

/// Sets its flags when dropped: the helper threads' stop flags, so that an early return
/// from [`run`] does not leave them running.
struct StopOnDrop([Arc<AtomicBool>; 3]);

impl Drop for StopOnDrop {
    fn drop(&mut self) {
        for f in &self.0 {
            f.store(true, Ordering::Release);
        }
    }
}

struct LoopParams {
    period_ns: u64,
    stats_every: u64,
    rate_hz: f64,
    realtime: crate::config::RealtimeConfig,
    duration_ns: Option<u64>,
    trace: bool,
}

struct LoopIo {
    sub: ContactStateSubscriber,
    publ: ForceSetpointsPublisher,
    results_in: triple_buffer::Input<TickResult>,
    stats_in: triple_buffer::Input<StatsSnapshot>,
    live_out: triple_buffer::Output<Live>,
    counters: Arc<ReloadCounters>,
}

/// Per-tick samples for the latency benchmark: wake lateness, compute, input age (ns).
type Trace = Vec<[u64; 3]>;

fn write_trace(path: &PathBuf, t: &Trace) -> std::io::Result<()> {
    use std::io::Write;
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(f, "wake_late_ns,compute_ns,input_age_ns")?;
    for r in t {
        writeln!(f, "{},{},{}", r[0], r[1], r[2])?;
    }
    f.flush()
}

/// The loop. Everything it touches per tick is preallocated; see docs/reliability.md for the
/// one allocation iceoryx2's `loan` makes and the one Clarabel's `solve` makes.
fn run_loop(
    ctrl: &mut Controller,
    io: &mut LoopIo,
    p: &LoopParams,
    stop: &AtomicBool,
) -> (StatsSnapshot, Option<Trace>) {
    let outcome = rt::setup(&p.realtime);
    let mut trace: Option<Trace> = p
        .duration_ns
        .filter(|_| p.trace)
        .map(|d| Vec::with_capacity((d / p.period_ns) as usize + 16));
    let (mut wake, mut compute, mut age) = (Histogram::new(), Histogram::new(), Histogram::new());
    let mut snap = StatsSnapshot {
        rate_hz: p.rate_hz,
        realtime: outcome.flags(),
        ..StatsSnapshot::default()
    };
    let mut result = TickResult::default();
    let mut setpoints = ForceSetpoints::default();
    let spin_ns = (p.realtime.spin_us * 1e3) as u64;
    let start = rt::now_ns();
    let mut deadline = start + p.period_ns;
    let mut ticks = 0u64;
    let mut ipc_errors = 0u64;
    loop {
        if spin_ns > 0 {
            rt::sleep_until_ns(deadline.saturating_sub(spin_ns));
            while rt::now_ns() < deadline {
                std::hint::spin_loop();
            }
        } else {
            rt::sleep_until_ns(deadline);
        }
        let woke = rt::now_ns();
        let late = woke.saturating_sub(deadline);
        let last_tick = stop.load(Ordering::Relaxed) || p.duration_ns.is_some_and(|d| woke - start >= d);

        // read
        if io.live_out.update() {
            let live = *io.live_out.output_buffer();
            if ctrl.apply_live(&live).is_err() {
                // Validated by the reload thread; Clarabel refusing is counted as a reject.
                io.counters.rejected.fetch_add(1, Ordering::Relaxed);
            }
        }
        let sample = match io.sub.latest() {
            Ok(s) => s,
            Err(_) => {
                ipc_errors += 1;
                None
            }
        };
        // update. The sample is judged (age, stamps from the future) and the result
        // stamped at the time it was read, not at the wake-up: a loop preempted between
        // the two must not take a sample published meanwhile for one from the future.
        let read = rt::now_ns();
        ctrl.step(sample.as_ref(), read, rt::wall_ns(), &mut result);
        result.tick = ticks;
        // write
        fill_setpoints(&result, &mut setpoints);
        if io.publ.publish(&setpoints).is_err() {
            ipc_errors += 1;
        }
        io.results_in.write(result);
        let done = rt::now_ns();

        ticks += 1;
        snap.status_counts[result.status as usize] += 1;
        snap.exact_answers += result.exact as u64;
        wake.record(late);
        compute.record(done - woke);
        let input_age = if result.input_stamp_ns > 0 {
            read.saturating_sub(result.input_stamp_ns)
        } else {
            0
        };
        if result.status != Status::NoInput {
            age.record(input_age);
        }
        if let Some(t) = trace.as_mut() {
            if t.len() < t.capacity() {
                t.push([late, done - woke, input_age]);
            }
        }
        if ticks.is_multiple_of(p.stats_every) || last_tick {
            let c = ctrl.counters();
            snap.ticks = ticks;
            snap.rejected_samples = c.rejected;
            snap.stale_samples = c.stale;
            snap.input_restarts = c.restarts;
            snap.ipc_errors = ipc_errors;
            snap.wakeup_us = wake.summary_us();
            snap.compute_us = compute.summary_us();
            snap.input_age_us = age.summary_us();
            snap.reloads_applied = io.counters.applied.load(Ordering::Relaxed);
            snap.reloads_rejected = io.counters.rejected.load(Ordering::Relaxed);
            io.stats_in.write(snap);
        }
        if last_tick {
            break;
        }
        // Next deadline; skip (and count) the periods a long tick overran.
        deadline += p.period_ns;
        let now = rt::now_ns();
        if now > deadline {
            let missed = (now - deadline) / p.period_ns + 1;
            snap.overruns += missed;
            deadline += missed * p.period_ns;
        }
    }
    (snap, trace)
}
