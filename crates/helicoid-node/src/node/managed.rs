//! A managed node (`ros.lifecycle: true`): the ROS thread starts first (serving the
//! parameters and the lifecycle services, [`crate::ros::lifecycle`]) and the calling thread
//! supervises, running each transition's callback as the ROS thread asks:
//!
//! | callback | does |
//! |---|---|
//! | `on_configure` | validates the running configuration, builds the controller (solvers) and the iceoryx2 ports, starts `helicoid-rt` with its outputs gated off; any failure: `transition_failure`, nothing kept |
//! | `on_activate` | opens the gate (an atomic flag the loop loads each tick) |
//! | `on_deactivate` | closes it: the loop still reads, computes and counts, nothing goes out on either transport |
//! | `on_cleanup`, `on_shutdown`, `on_error` | stop and join `helicoid-rt`, dropping its controller and ports (the wait-free slots to the ROS thread are kept for the next `configure`) |
//!
//! Building and dropping happen here, never on the real-time thread. The run ends as an
//! unmanaged one does (a signal or `--duration`), in whatever state; a finalized node keeps
//! serving its state until then. Each `configure` starts a new loop, whose statistics start
//! from zero; the summary carries the last loop's.

use std::sync::mpsc::{self, RecvTimeoutError};
use std::thread::JoinHandle;
use std::time::Instant;

use super::*;
use crate::lifecycle::{Callback, CallbackReturn, Report};
use crate::ros::{trace_log, LifecycleLink, LifecycleRequest, LogLevel, RosLogger, RosOutput};

/// How often the supervisor looks at the stop flag and the duration while no transition
/// comes.
const IDLE_WAIT: Duration = Duration::from_millis(20);

/// The loop's wait-free slots and the ROS thread's wake-up: made once, lent to each loop.
struct Slots {
    results_in: triple_buffer::Input<TickResult>,
    stats_in: triple_buffer::Input<StatsSnapshot>,
    live_out: triple_buffer::Output<LiveUpdate>,
}

impl Slots {
    /// The slots of a finished loop's I/O; its iceoryx2 ports are dropped (closed) here.
    fn keep(io: LoopIo) -> Slots {
        let LoopIo {
            results_in,
            stats_in,
            live_out,
            ..
        } = io;
        Slots {
            results_in,
            stats_in,
            live_out,
        }
    }
}

/// A running `helicoid-rt` and its own stop flag.
struct Running {
    /// Gives the loop back, so that its controller is dropped here, not on `helicoid-rt`.
    handle: JoinHandle<RtLoop>,
    stop: Arc<AtomicBool>,
}

struct Supervisor {
    live: Arc<Mutex<LiveConfig>>,
    counters: Arc<ReloadCounters>,
    wake: Wake,
    slots: Option<Slots>,
    running: Option<Running>,
    gate: Arc<AtomicBool>,
    rosout: RosLogger,
    last_stats: StatsSnapshot,
    /// Simulated time: the ROS time each configured loop runs on (none: the system clock).
    ros_time: Option<Arc<RosTime>>,
}

impl Supervisor {
    fn log(&self, level: LogLevel, line: String) {
        trace_log!(level, line);
        self.rosout.log(level, line);
    }

    /// `on_configure`: everything or nothing.
    fn configure(&mut self) -> CallbackReturn {
        if self.running.is_some() {
            return CallbackReturn::Failure;
        }
        let Some(cfg) = self.live.lock().ok().map(|l| l.running().clone()) else {
            return CallbackReturn::Error;
        };
        let built = cfg
            .validate()
            .map_err(NodeError::from)
            .and_then(|()| Ok((Controller::new(&cfg)?, open_ports(&cfg)?)));
        let (controller, (sub, sub_v2, publ)) = match built {
            Ok(b) => b,
            Err(e) => {
                self.log(LogLevel::Error, format!("lifecycle: configure failed: {e}"));
                return CallbackReturn::Failure;
            }
        };
        let Some(Slots {
            results_in,
            stats_in,
            live_out,
        }) = self.slots.take()
        else {
            self.log(
                LogLevel::Error,
                "lifecycle: configure: the loop's slots are lost".into(),
            );
            return CallbackReturn::Error;
        };
        self.gate.store(false, Ordering::Release);
        let io = LoopIo::new(
            sub,
            sub_v2,
            publ,
            results_in,
            stats_in,
            live_out,
            Arc::clone(&self.counters),
            Some(self.wake.clone()),
        )
        .with_gate(Arc::clone(&self.gate))
        .with_ros_time(self.ros_time.clone());
        let params = LoopParams::new(&cfg, None, false);
        let stop = Arc::new(AtomicBool::new(false));
        let loop_stop = Arc::clone(&stop);
        let spawned = std::thread::Builder::new().name("helicoid-rt".into()).spawn(move || {
            let outcome = rt::setup(&params.realtime);
            let mut l = RtLoop::new(controller, io, params, outcome.flags());
            while l.tick(&loop_stop) {}
            l
        });
        match spawned {
            Ok(handle) => {
                self.running = Some(Running { handle, stop });
                self.log(
                    LogLevel::Info,
                    format!(
                        "lifecycle: configured: controller for {} legs, iceoryx2 ports open, loop started (outputs off)",
                        cfg.legs.list.len()
                    ),
                );
                CallbackReturn::Success
            }
            Err(e) => {
                // The slots went with the closure: no later configure can succeed.
                self.log(LogLevel::Error, format!("lifecycle: cannot start helicoid-rt: {e}"));
                CallbackReturn::Error
            }
        }
    }

    /// Stops and joins the loop, keeps its slots and statistics, drops its controller and
    /// ports. Nothing running: nothing to do.
    fn release(&mut self) -> CallbackReturn {
        self.gate.store(false, Ordering::Release);
        let Some(Running { handle, stop }) = self.running.take() else {
            return CallbackReturn::Success;
        };
        stop.store(true, Ordering::Relaxed);
        match handle.join() {
            Ok(l) => {
                let (stats, io) = l.release();
                self.last_stats = stats;
                self.slots = Some(Slots::keep(io));
                self.log(
                    LogLevel::Info,
                    format!(
                        "lifecycle: loop stopped after {} ticks; controller and iceoryx2 ports released",
                        stats.ticks
                    ),
                );
                CallbackReturn::Success
            }
            Err(_) => {
                self.log(LogLevel::Error, "lifecycle: the helicoid-rt thread panicked".into());
                CallbackReturn::Error
            }
        }
    }

    fn handle(&mut self, callback: Callback) -> CallbackReturn {
        match callback {
            Callback::Configure => self.configure(),
            Callback::Activate | Callback::Deactivate if self.running.is_none() => CallbackReturn::Error,
            Callback::Activate => {
                self.gate.store(true, Ordering::Release);
                CallbackReturn::Success
            }
            Callback::Deactivate => {
                self.gate.store(false, Ordering::Release);
                CallbackReturn::Success
            }
            Callback::Cleanup | Callback::Shutdown | Callback::Error => self.release(),
        }
    }
}

/// [`super::run`] for `ros.lifecycle: true`.
pub(super) fn run(cfg: NodeConfig, opts: RunOptions, stop: Arc<AtomicBool>) -> Result<RunSummary, NodeError> {
    cfg.validate()?;
    let w = Wiring::new(&cfg, &cfg.live()?)?;
    let (requests, inbox) = mpsc::channel::<LifecycleRequest>();
    let report = Arc::new(Mutex::new(Report::default()));
    let ros = RosOutput::spawn_managed(
        &cfg.ros,
        &cfg.legs.names(),
        w.results_out,
        w.stats_out,
        Some(Arc::clone(&w.live)),
        Arc::clone(&w.ros_stop),
        LifecycleLink {
            requests,
            report: Arc::clone(&report),
        },
    )?;
    let helpers = Helpers::spawn(&cfg, &opts, &w.live, ros.logger(), &w.reload_stop, &w.sweep_stop)?;
    if opts.trace_path.is_some() {
        tracing::warn!("--trace is not recorded by a managed node (ros.lifecycle: true)");
    }
    let mut sup = Supervisor {
        live: w.live,
        counters: w.counters,
        wake: ros.waker(),
        slots: Some(Slots {
            results_in: w.results_in,
            stats_in: w.stats_in,
            live_out: w.live_out,
        }),
        running: None,
        gate: Arc::new(AtomicBool::new(false)),
        rosout: ros.logger(),
        last_stats: StatsSnapshot::default(),
        ros_time: ros.ros_time(),
    };
    sup.log(
        LogLevel::Info,
        "lifecycle: managed node, unconfigured: waiting for ~/change_state".into(),
    );
    let end = opts
        .duration_s
        .map(|s| Instant::now() + Duration::from_secs_f64(s.max(0.0)));
    while !stop.load(Ordering::Relaxed) && end.is_none_or(|e| Instant::now() < e) {
        match inbox.recv_timeout(IDLE_WAIT) {
            Ok(LifecycleRequest { callback, reply }) => {
                let r = sup.handle(callback);
                let _ = reply.send(r);
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => break,
        }
        if sup.running.as_ref().is_some_and(|r| r.handle.is_finished()) {
            // The loop ended by itself: only a panic does that.
            sup.release();
            return Err(NodeError::Panicked("helicoid-rt"));
        }
    }
    // A transition asked for from now on fails at once (its request cannot be sent).
    drop(inbox);
    sup.release();
    helpers.join();
    w.ros_stop.store(true, Ordering::Release);
    ros.join()?;
    let lifecycle = report.lock().map(|r| *r).unwrap_or_default();
    Ok(RunSummary {
        stats: sup.last_stats,
        lifecycle: Some(lifecycle),
    })
}
