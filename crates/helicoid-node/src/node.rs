//! The node: a fixed-rate real-time loop between iceoryx2 input and the output
//! threads, in the manner of ros2_control: real-time setup (warn when refused), then
//! read → update → write against absolute deadlines, overruns counted and skipped.
//!
//! The input comes on two services, payload version 1 (`ipc.contact_state_service`) and
//! version 2 (`ipc.contact_state_v2_service`); the loop reads both every tick and takes the
//! newer sample (by `stamp_ns`) when both bring one, and counts the samples per version.
//!
//! The loop wakes on the inputs' iceoryx2 signals (`control.trigger: input`, the default;
//! one `ppoll` on both listeners) and answers at once, or at the latest 1.25 periods after its previous tick; or on a fixed grid
//! of deadlines (`timer`). [`RtLoop::tick`] is one tick, whichever wakes it.
//!
//! Threads: `helicoid-rt` (the loop: no locks shared with other threads, no blocking
//! calls but the bounded wait for its trigger; results leave through wait-free single-slot buffers), `helicoid-ros` (the
//! ROS 2 publisher and parameter server, [`crate::ros`]), `helicoid-reload` (hot reload;
//! both change the configuration through [`crate::live::LiveConfig`]), `helicoid-sweep`
//! (removes the iceoryx2 resources of dead peers once a second), plus RustDDS's own.
//!
//! With `ros.lifecycle: true` the node is a managed one (`node/managed.rs`): the ROS thread starts
//! first, and the loop with its controller and ports is built, started, gated and released
//! as its lifecycle transitions ask.

mod managed;

use crate::config::{Live, LiveUpdate, NodeConfig, Override, Trigger};
use crate::controller::{Controller, Input};
use crate::error::NodeError;
use crate::live::LiveConfig;
use crate::reload::{self, ReloadCounters, Watcher};
use crate::result::{StatsSnapshot, Status, TickResult};
use crate::rt;
use crate::sim_time::{RosTime, SimClock};
use crate::stats::Histogram;
use crate::wake::Wake;
use helicoid_ipc::{
    ContactState, ContactStateSubscriber, ContactStateV2, ContactStateV2Subscriber, ForceSetpoints,
    ForceSetpointsPublisher, ServiceConfig,
};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// What a run did, returned when the loop stops.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RunSummary {
    /// The final statistics (of a managed node: of its last loop).
    pub stats: StatsSnapshot,
    /// A managed node's final state and transition counts (`ros.lifecycle`).
    pub lifecycle: Option<crate::lifecycle::Report>,
}

/// Options of one run besides the configuration.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// The file the configuration came from: watched for hot reload.
    pub config_path: Option<PathBuf>,
    /// The `--set` overrides the configuration was loaded with: applied again to every new
    /// content of `config_path` (see [`crate::reload`]).
    pub overrides: Vec<Override>,
    /// The ROS arguments the configuration was loaded with, applied again after the
    /// overrides to every new content of `config_path`.
    pub ros_args: crate::ros_args::RosArgs,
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
    if cfg.ros.lifecycle {
        return managed::run(cfg, opts, stop);
    }
    cfg.validate()?;
    let controller = Controller::new(&cfg)?;
    let (sub, sub_v2, publ) = open_ports(&cfg)?;

    let w = Wiring::new(&cfg, controller.live())?;
    let ros = crate::ros::RosOutput::spawn(
        &cfg.ros,
        &cfg.legs.names(),
        w.results_out,
        w.stats_out,
        Some(Arc::clone(&w.live)),
        Arc::clone(&w.ros_stop),
    )?;

    let helpers = Helpers::spawn(&cfg, &opts, &w.live, ros.logger(), &w.reload_stop, &w.sweep_stop)?;

    let loop_cfg = LoopParams::new(&cfg, opts.duration_s, opts.trace_path.is_some());
    let rt_stop = Arc::clone(&stop);
    let io = LoopIo::new(
        sub,
        sub_v2,
        publ,
        w.results_in,
        w.stats_in,
        w.live_out,
        Arc::clone(&w.counters),
        Some(ros.waker()),
    )
    .with_ros_time(ros.ros_time());
    let handle = std::thread::Builder::new()
        .name("helicoid-rt".into())
        .spawn(move || run_loop(controller, io, loop_cfg, &rt_stop))
        .map_err(|source| NodeError::Spawn {
            thread: "helicoid-rt",
            source,
        })?;
    let (stats, trace) = handle.join().map_err(|_| NodeError::Panicked("helicoid-rt"))?;

    helpers.join();
    // The loop's final result is already in the slot; Release pairs with the ROS
    // thread's Acquire so that it sees it.
    w.ros_stop.store(true, Ordering::Release);
    ros.join()?;
    if let (Some(path), Some(trace)) = (&opts.trace_path, trace) {
        write_trace(path, &trace).map_err(|source| NodeError::Trace {
            path: path.clone(),
            source,
        })?;
    }
    Ok(RunSummary { stats, lifecycle: None })
}

/// What a run wires between its threads: the loop's wait-free slots (results and statistics
/// out, live parameters in), the running configuration, and the helper threads' stop flags.
struct Wiring {
    results_in: triple_buffer::Input<TickResult>,
    results_out: triple_buffer::Output<TickResult>,
    stats_in: triple_buffer::Input<StatsSnapshot>,
    stats_out: triple_buffer::Output<StatsSnapshot>,
    live_out: triple_buffer::Output<LiveUpdate>,
    counters: Arc<ReloadCounters>,
    /// File edits (helicoid-reload) and parameter sets (helicoid-ros) change it; the loop
    /// only reads `live_out`.
    live: Arc<Mutex<LiveConfig>>,
    ros_stop: Arc<AtomicBool>,
    reload_stop: Arc<AtomicBool>,
    sweep_stop: Arc<AtomicBool>,
    /// A setup step that fails, or a panicking loop, stops the threads already started.
    _stop_helpers: StopOnDrop,
}

impl Wiring {
    /// The wiring of `cfg`, its live parameters `live` first in the slot. Not real-time.
    fn new(cfg: &NodeConfig, live: &Live) -> Result<Wiring, NodeError> {
        let (results_in, results_out) = triple_buffer::TripleBuffer::new(&TickResult::default()).split();
        let (stats_in, stats_out) = triple_buffer::TripleBuffer::new(&StatsSnapshot::default()).split();
        let (live_in, live_out) = triple_buffer::TripleBuffer::new(&LiveUpdate::new(live)?).split();
        let counters = Arc::new(ReloadCounters::default());
        let live = Arc::new(Mutex::new(LiveConfig::new(cfg.clone(), live_in, Arc::clone(&counters))));
        let flags: [Arc<AtomicBool>; 3] = std::array::from_fn(|_| Arc::new(AtomicBool::new(false)));
        let stop_helpers = StopOnDrop(flags.clone());
        let [ros_stop, reload_stop, sweep_stop] = flags;
        Ok(Wiring {
            results_in,
            results_out,
            stats_in,
            stats_out,
            live_out,
            counters,
            live,
            ros_stop,
            reload_stop,
            sweep_stop,
            _stop_helpers: stop_helpers,
        })
    }
}

/// The loop's iceoryx2 ports: the two input subscribers and the output publisher.
type Ports = (
    ContactStateSubscriber,
    ContactStateV2Subscriber,
    ForceSetpointsPublisher,
);

/// Opens the loop's [`Ports`]. Not real-time: creates iceoryx2 nodes and services.
fn open_ports(cfg: &NodeConfig) -> Result<Ports, NodeError> {
    let sub = ContactStateSubscriber::new(&service(
        cfg,
        &cfg.ipc.contact_state_service,
        ServiceConfig::contact_state(),
    ))?;
    let sub_v2 = ContactStateV2Subscriber::new(&service(
        cfg,
        &cfg.ipc.contact_state_v2_service,
        ServiceConfig::contact_state_v2(),
    ))?;
    let publ = ForceSetpointsPublisher::new(&service(
        cfg,
        &cfg.ipc.foot_forces_service,
        ServiceConfig::foot_forces(),
    ))?;
    Ok((sub, sub_v2, publ))
}

/// The helper threads: `helicoid-reload` (when the configuration came from a file) and
/// `helicoid-sweep`, with their stop flags.
struct Helpers {
    reloader: Option<std::thread::JoinHandle<()>>,
    sweeper: std::thread::JoinHandle<()>,
    stops: [Arc<AtomicBool>; 2],
}

impl Helpers {
    /// Starts both. Not real-time.
    fn spawn(
        cfg: &NodeConfig,
        opts: &RunOptions,
        live: &Arc<Mutex<LiveConfig>>,
        rosout: crate::ros::RosLogger,
        reload_stop: &Arc<AtomicBool>,
        sweep_stop: &Arc<AtomicBool>,
    ) -> Result<Helpers, NodeError> {
        let reloader = match &opts.config_path {
            Some(p) => Some(
                reload::spawn(
                    Watcher::new(p.clone(), opts.overrides.clone(), opts.ros_args.clone()),
                    Arc::clone(live),
                    Arc::clone(reload_stop),
                )
                .map_err(|source| NodeError::Spawn {
                    thread: "helicoid-reload",
                    source,
                })?,
            ),
            None => None,
        };
        let sweeper = spawn_sweeper(cfg.ipc.prefix.clone(), rosout, Arc::clone(sweep_stop)).map_err(|source| {
            NodeError::Spawn {
                thread: "helicoid-sweep",
                source,
            }
        })?;
        Ok(Helpers {
            reloader,
            sweeper,
            stops: [Arc::clone(reload_stop), Arc::clone(sweep_stop)],
        })
    }

    /// Stops both and waits for them.
    fn join(self) {
        for f in &self.stops {
            f.store(true, Ordering::Relaxed);
        }
        if let Some(r) = self.reloader {
            let _ = r.join();
        }
        let _ = self.sweeper.join();
    }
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

/// The loop's fixed parameters, from the configuration.
#[derive(Clone, Debug)]
pub struct LoopParams {
    /// What wakes the loop.
    pub trigger: Trigger,
    /// The period, ns: the timer's, and in input mode the longest time between two ticks.
    pub period_ns: u64,
    /// Statistics are handed on every this many ticks.
    pub stats_every: u64,
    /// The configured rate, Hz (for the statistics).
    pub rate_hz: f64,
    /// Real-time setup of the loop thread ([`run`] applies it; [`RtLoop`] does not).
    pub realtime: crate::config::RealtimeConfig,
    /// Stop after this long, ns; none = until the stop flag is set.
    pub duration_ns: Option<u64>,
    /// Keep a per-tick [`Trace`] (needs `duration_ns` to size it).
    pub trace: bool,
}

impl LoopParams {
    /// The parameters of `cfg`'s loop.
    pub fn new(cfg: &NodeConfig, duration_s: Option<f64>, trace: bool) -> LoopParams {
        LoopParams {
            trigger: cfg.control.trigger,
            period_ns: (1e9 / cfg.control.rate_hz).round() as u64,
            stats_every: ((cfg.control.stats_period_ms / 1e3) * cfg.control.rate_hz)
                .round()
                .max(1.0) as u64,
            rate_hz: cfg.control.rate_hz,
            realtime: cfg.realtime,
            duration_ns: duration_s.map(|s| (s * 1e9) as u64),
            trace,
        }
    }
}

/// Everything the loop reads and writes besides the controller: the iceoryx2 ports and the
/// wait-free slots to the other threads.
pub struct LoopIo {
    sub: ContactStateSubscriber,
    sub_v2: ContactStateV2Subscriber,
    publ: ForceSetpointsPublisher,
    results_in: triple_buffer::Input<TickResult>,
    stats_in: triple_buffer::Input<StatsSnapshot>,
    live_out: triple_buffer::Output<LiveUpdate>,
    counters: Arc<ReloadCounters>,
    ros_wake: Option<Wake>,
    ros_time: Option<Arc<RosTime>>,
    /// A managed node's output gate ([`LoopIo::with_gate`]); none: always on.
    gate: Option<Arc<AtomicBool>>,
}

impl LoopIo {
    /// Gathers the loop's ports and slots. Not real-time safe (moves only; the ports are made
    /// before).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        sub: ContactStateSubscriber,
        sub_v2: ContactStateV2Subscriber,
        publ: ForceSetpointsPublisher,
        results_in: triple_buffer::Input<TickResult>,
        stats_in: triple_buffer::Input<StatsSnapshot>,
        live_out: triple_buffer::Output<LiveUpdate>,
        counters: Arc<ReloadCounters>,
        ros_wake: Option<Wake>,
    ) -> LoopIo {
        LoopIo {
            sub,
            sub_v2,
            publ,
            results_in,
            stats_in,
            live_out,
            counters,
            ros_wake,
            ros_time: None,
            gate: None,
        }
    }

    /// Simulated time: the loop's control clock and stamps become the ROS time of `/clock`
    /// that `ros_time` carries (see [`RtLoop::tick`]). Not real-time safe (moves only).
    pub fn with_ros_time(mut self, ros_time: Option<Arc<RosTime>>) -> LoopIo {
        self.ros_time = ros_time;
        self
    }

    /// Gates the outputs with `gate`: while it is false the loop still reads, computes and
    /// counts every tick but hands out nothing (no iceoryx2 output, no result for the ROS
    /// thread). A managed node's `activate` sets it, `deactivate` clears it. Not real-time
    /// safe (a move); the loop only loads the flag.
    pub fn with_gate(mut self, gate: Arc<AtomicBool>) -> LoopIo {
        self.gate = Some(gate);
        self
    }
}

// The grace of an input-woken tick (defined beside `control.trigger`, which it is part of).
pub use helicoid_config::control::INPUT_GRACE_DIV;

/// One tick of the trace: `[wake_ns, compute_ns, input_age_ns, flags]`. `wake_ns` is the
/// lateness after the deadline of a deadline tick, or the time from the input's stamp to the
/// loop running on a tick a sample woke; `flags` has [`TRACE_INPUT_WOKE`] and
/// [`TRACE_FAST_PATH`] / [`TRACE_SOLVED`].
pub type TraceRow = [u64; 4];
/// Per-tick samples for the latency benchmark.
pub type Trace = Vec<TraceRow>;
/// Trace flag: a sample came before this tick's deadline and woke it (input mode: its signal,
/// or it was already waiting); otherwise the deadline did.
pub const TRACE_INPUT_WOKE: u64 = 1;
/// Trace flag: the tick allocated a new sample on the fast path (no solver).
pub const TRACE_FAST_PATH: u64 = 2;
/// Trace flag: the tick allocated a new sample with a solver (exact path or Clarabel, any
/// outcome but `fast_path`).
pub const TRACE_SOLVED: u64 = 4;

fn write_trace(path: &PathBuf, t: &Trace) -> std::io::Result<()> {
    use std::io::Write;
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(f, "wake_ns,compute_ns,input_age_ns,flags")?;
    for r in t {
        writeln!(f, "{},{},{},{}", r[0], r[1], r[2], r[3])?;
    }
    f.flush()
}

/// The newest sample of a tick, of either payload version (a copy out of shared memory).
/// On the stack by design: boxing the large variant would allocate in the tick.
#[derive(Clone, Copy, Debug)]
#[allow(clippy::large_enum_variant)]
enum Sample {
    V1(ContactState),
    V2(ContactStateV2),
}

impl Sample {
    fn input(&self) -> Input<'_> {
        match self {
            Sample::V1(s) => Input::V1(s),
            Sample::V2(s) => Input::V2(s),
        }
    }

    fn stamp_ns(&self) -> u64 {
        self.input().stamp_ns()
    }
}

/// The loop's state: the controller, its I/O and every buffer a tick touches, allocated once
/// in [`RtLoop::new`]. [`run`] drives it on `helicoid-rt`; the allocation test drives the same
/// [`RtLoop::tick`].
pub struct RtLoop {
    ctrl: Controller,
    io: LoopIo,
    p: LoopParams,
    /// Simulated time (`use_sim_time`); `None`: the system clocks.
    sim: Option<SimClock>,
    trace: Option<Trace>,
    wake: Histogram,
    compute: Histogram,
    age: Histogram,
    snap: StatsSnapshot,
    result: TickResult,
    setpoints: ForceSetpoints,
    spin_ns: u64,
    start: u64,
    deadline: u64,
    ticks: u64,
    ipc_errors: u64,
}

impl RtLoop {
    /// Builds the loop; the first deadline is one period from now. Not real-time safe: it
    /// allocates the trace buffer.
    pub fn new(ctrl: Controller, io: LoopIo, p: LoopParams, realtime: [bool; 4]) -> RtLoop {
        let trace = p
            .duration_ns
            .filter(|_| p.trace)
            // Input mode ticks faster than the rate when samples come faster: room for 4×.
            .map(|d| Vec::with_capacity((d / p.period_ns) as usize * 4 + 16));
        let start = rt::now_ns();
        let sim = io
            .ros_time
            .as_ref()
            .map(|src| SimClock::new(Arc::clone(src), p.period_ns));
        RtLoop {
            snap: StatsSnapshot {
                rate_hz: p.rate_hz,
                realtime,
                trigger: p.trigger,
                use_sim_time: sim.is_some(),
                ..StatsSnapshot::default()
            },
            sim,
            spin_ns: (p.realtime.spin_us * 1e3) as u64,
            deadline: start + p.period_ns,
            start,
            ctrl,
            io,
            p,
            trace,
            wake: Histogram::new(),
            compute: Histogram::new(),
            age: Histogram::new(),
            result: TickResult::default(),
            setpoints: ForceSetpoints::default(),
            ticks: 0,
            ipc_errors: 0,
        }
    }

    /// The newest sample of both inputs, counting a receive error as none: when both
    /// services bring one, the one with the newer `stamp_ns` (version 2 on a tie). Each
    /// sample taken is counted under its version; the version of the one returned becomes
    /// the reported input version. Real-time safe.
    fn latest(&mut self) -> Option<Sample> {
        let v1 = match self.io.sub.latest() {
            Ok(s) => s,
            Err(_) => {
                self.ipc_errors += 1;
                None
            }
        };
        let v2 = match self.io.sub_v2.latest() {
            Ok(s) => s,
            Err(_) => {
                self.ipc_errors += 1;
                None
            }
        };
        self.snap.samples_by_version[0] += v1.is_some() as u64;
        self.snap.samples_by_version[1] += v2.is_some() as u64;
        let newest = match (v1, v2) {
            (Some(a), Some(b)) if a.stamp_ns > b.stamp_ns => Some(Sample::V1(a)),
            (_, Some(b)) => Some(Sample::V2(b)),
            (Some(a), None) => Some(Sample::V1(a)),
            (None, None) => None,
        };
        if let Some(s) = &newest {
            self.snap.input_version = s.input().version();
        }
        newest
    }

    /// Sleeps up to `timeout` for a signal on either input; returns whether one came (and
    /// consumes every pending signal of both). Real-time safe.
    fn wait_signals(&mut self, timeout: Duration) -> Result<bool, helicoid_ipc::IpcError> {
        let fds = [self.io.sub.signal_fd(), self.io.sub_v2.signal_fd()];
        if !helicoid_ipc::wait_readable_any(fds, timeout).map_err(helicoid_ipc::IpcError::Poll)? {
            return Ok(false);
        }
        let a = self.io.sub.wait_for_signal(Duration::ZERO)?;
        let b = self.io.sub_v2.wait_for_signal(Duration::ZERO)?;
        Ok(a || b)
    }

    /// Timer mode: sleeps to the deadline (the last `spin_us` spinning), then takes the
    /// newest sample. Real-time safe.
    fn wait_deadline(&mut self) -> Option<Sample> {
        if self.spin_ns > 0 {
            rt::sleep_until_ns(self.deadline.saturating_sub(self.spin_ns));
            while rt::now_ns() < self.deadline {
                std::hint::spin_loop();
            }
        } else {
            rt::sleep_until_ns(self.deadline);
        }
        self.latest()
    }

    /// Input mode: returns the first sample that arrives before the deadline on either input
    /// (woken by its publisher's signal: one `ppoll` on both listeners' sockets; the last
    /// `spin_us` before the deadline polled), or the newest one there at the deadline, and whether it woke the tick
    /// (it came on its signal, or was there before the deadline) rather than being found by
    /// the deadline tick (a publisher that does not signal). A signal whose sample was already
    /// taken makes one empty look and another wait. A failing wait is counted and sleeps
    /// instead, so it never spins. Real-time safe: no allocation, no lock shared with another
    /// thread.
    fn wait_input(&mut self) -> (Option<Sample>, bool) {
        // Whether the last wait ended by a signal: a sample found after it came on its
        // signal, even when the wake-up itself ran past the deadline.
        let mut signalled = false;
        loop {
            let sample = self.latest();
            let now = rt::now_ns();
            if sample.is_some() || now >= self.deadline {
                return (sample, sample.is_some() && (signalled || now < self.deadline));
            }
            let wake_at = self.deadline.saturating_sub(self.spin_ns);
            if now + 1_000 < wake_at {
                match self.wait_signals(Duration::from_nanos(wake_at - now)) {
                    Ok(s) => signalled = s,
                    Err(_) => {
                        self.ipc_errors += 1;
                        signalled = false;
                        rt::sleep_until_ns(wake_at);
                    }
                }
            } else {
                std::hint::spin_loop();
            }
        }
    }

    /// Simulated time: whether a deadline that passed without a sample should not make a
    /// tick, because ROS time has not advanced a period since the last tick (or there is no
    /// `/clock` yet), and the loop is not stopping. Then the next wall-clock deadline is set
    /// one period on (missed periods skipped, not counted as overruns) and counted as an
    /// idle look. Real-time safe.
    fn idle_in_sim_time(&mut self, stop: &AtomicBool) -> bool {
        let Some(clock) = &self.sim else { return false };
        let now = rt::now_ns();
        if clock.deadline_due(&clock.read())
            || stop.load(Ordering::Relaxed)
            || self.p.duration_ns.is_some_and(|d| now - self.start >= d)
        {
            return false;
        }
        self.snap.clock_idle_looks += 1;
        self.deadline = match self.p.trigger {
            Trigger::Timer => self.deadline + self.p.period_ns,
            Trigger::Input => now + self.p.period_ns,
        };
        if now > self.deadline {
            self.deadline += ((now - self.deadline) / self.p.period_ns + 1) * self.p.period_ns;
        }
        true
    }

    /// One tick: wait for its trigger (the deadline, or in input mode a sample's signal),
    /// then read → update → write, record the statistics, and set the next deadline. Returns
    /// `false` after the last tick (`stop` set, or the duration over), whose result is
    /// published like every other. Real-time safe: after the controller's warm-up it
    /// allocates nothing (`tests/alloc_tick.rs`; docs/reliability.md).
    ///
    /// Under simulated time ([`LoopIo::with_ros_time`]) the controller's control clock and
    /// the result's stamp are the ROS time of `/clock` (the samples' stamps are still judged
    /// on CLOCK_MONOTONIC), and a deadline without a sample makes a tick only once ROS time
    /// advanced a period (or jumped back): a paused simulation pauses the deadline ticks.
    /// Before the first `/clock` no sample is used (status `no_input`).
    pub fn tick(&mut self, stop: &AtomicBool) -> bool {
        let (sample, input_woke) = loop {
            let w = match self.p.trigger {
                Trigger::Timer => (self.wait_deadline(), false),
                Trigger::Input => self.wait_input(),
            };
            if w.0.is_some() || !self.idle_in_sim_time(stop) {
                break w;
            }
        };
        let woke = rt::now_ns();
        let late = if input_woke {
            sample.map_or(0, |s| woke.saturating_sub(s.stamp_ns()))
        } else {
            woke.saturating_sub(self.deadline)
        };
        let last_tick = stop.load(Ordering::Relaxed) || self.p.duration_ns.is_some_and(|d| woke - self.start >= d);

        // read
        if self.io.live_out.update() {
            // The settings the update replaces stay in its slot: the writer drops them.
            if self.ctrl.apply_update(self.io.live_out.output_buffer_mut()).is_err() {
                // Validated by the reload thread; Clarabel refusing is counted as a reject.
                self.io.counters.rejected.fetch_add(1, Ordering::Relaxed);
            }
        }
        // update. The sample is judged (age, stamps from the future) and the result
        // stamped at the time it was read, not at the wake-up: a loop preempted between
        // the two must not take a sample published meanwhile for one from the future.
        let read = rt::now_ns();
        let r = &mut self.result;
        let input = sample.as_ref().map(Sample::input);
        match &mut self.sim {
            None => self.ctrl.step_input(input, read, rt::wall_ns(), r),
            Some(clock) => {
                let now = clock.read();
                if clock.ticked(&now, input_woke) {
                    self.ctrl.clock_jumped_back();
                }
                self.snap.clock_jumps = now.jumps;
                match now.ns {
                    Some(ns) => self.ctrl.step_at(input, read, crate::sim_time::control_ns(ns), ns, r),
                    // No /clock yet: nothing to measure the sample's timing in.
                    None => self.ctrl.step_at(None, read, 0, 0, r),
                }
            }
        }
        r.tick = self.ticks;
        // write (a managed node: only while active)
        if self.io.gate.as_ref().is_none_or(|g| g.load(Ordering::Acquire)) {
            fill_setpoints(r, &mut self.setpoints);
            if self.io.publ.publish(&self.setpoints).is_err() {
                self.ipc_errors += 1;
            }
            self.io.results_in.write(*r);
            if let Some(w) = &self.io.ros_wake {
                w.notify();
            }
        }
        let done = rt::now_ns();

        let r = &self.result;
        self.ticks += 1;
        let snap = &mut self.snap;
        snap.status_counts[r.status as usize] += 1;
        snap.exact_answers += r.exact as u64;
        if let (true, Some(f)) = (self.ctrl.answered(), r.fallback) {
            snap.fallback_answers[f.index()] += 1;
        }
        snap.input_ticks += input_woke as u64;
        self.wake.record(late);
        self.compute.record(done - woke);
        let input_age = if r.input_stamp_ns > 0 {
            read.saturating_sub(r.input_stamp_ns)
        } else {
            0
        };
        if r.status != Status::NoInput {
            self.age.record(input_age);
        }
        if let Some(t) = self.trace.as_mut() {
            if t.len() < t.capacity() {
                let kind = match r.status {
                    _ if !self.ctrl.answered() => 0,
                    Status::FastPath => TRACE_FAST_PATH,
                    _ => TRACE_SOLVED,
                };
                t.push([
                    late,
                    done - woke,
                    input_age,
                    kind | (input_woke as u64 * TRACE_INPUT_WOKE),
                ]);
            }
        }
        if self.ticks.is_multiple_of(self.p.stats_every) || last_tick {
            let c = self.ctrl.counters();
            snap.ticks = self.ticks;
            snap.rejected_samples = c.rejected;
            snap.stale_samples = c.stale;
            snap.input_restarts = c.restarts;
            snap.ipc_errors = self.ipc_errors;
            snap.wakeup_us = self.wake.summary_us();
            snap.compute_us = self.compute.summary_us();
            snap.input_age_us = self.age.summary_us();
            snap.reloads_applied = self.io.counters.applied.load(Ordering::Relaxed);
            snap.reloads_rejected = self.io.counters.rejected.load(Ordering::Relaxed);
            self.io.stats_in.write(*snap);
        }
        if last_tick {
            return false;
        }
        // Next deadline: the timer's next period; in input mode one period after this tick,
        // plus a quarter period after a tick an input woke, so that a publisher at the
        // loop's rate with less jitter than that never races a deadline tick. Skip (and
        // count) the periods a long tick overran.
        self.deadline = match self.p.trigger {
            Trigger::Timer => self.deadline + self.p.period_ns,
            Trigger::Input if input_woke => woke + self.p.period_ns + self.p.period_ns / INPUT_GRACE_DIV,
            Trigger::Input => woke + self.p.period_ns,
        };
        let now = rt::now_ns();
        if now > self.deadline {
            let missed = (now - self.deadline) / self.p.period_ns + 1;
            snap.overruns += missed;
            self.deadline += missed * self.p.period_ns;
        }
        true
    }

    /// The statistics so far.
    pub fn stats(&self) -> StatsSnapshot {
        self.snap
    }

    /// The last tick's result.
    pub fn last_result(&self) -> &TickResult {
        &self.result
    }

    /// The controller the loop steps (its live parameters, its allocator). Real-time safe.
    pub fn controller(&self) -> &Controller {
        &self.ctrl
    }

    /// Ends the loop: its final statistics and trace.
    pub fn finish(self) -> (StatsSnapshot, Option<Trace>) {
        (self.snap, self.trace)
    }

    /// Ends the loop and gives back its I/O (a managed node's `cleanup` reuses the slots);
    /// the controller is dropped. Not real-time safe.
    fn release(self) -> (StatsSnapshot, LoopIo) {
        (self.snap, self.io)
    }
}

/// The loop thread's body: real-time setup, then ticks until the last one.
fn run_loop(ctrl: Controller, io: LoopIo, p: LoopParams, stop: &AtomicBool) -> (StatsSnapshot, Option<Trace>) {
    let outcome = rt::setup(&p.realtime);
    let mut l = RtLoop::new(ctrl, io, p, outcome.flags());
    while l.tick(stop) {}
    l.finish()
}
