//! The `helicoid-ros` thread: the spawn handshake ([`RosOutput::spawn`]), the one loop the
//! [`Schedule`] drives, and the orderly shutdown.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use helicoid_msgs::FootForces;
use ros2_client::Publisher;
use triple_buffer::Output;

use super::clock::CLOCK_TOPIC;
use super::convert::time_from_ns;
use super::diagnostics::DiagnosticsBuilder;
use super::foot_forces::FootForcesFill;
use super::lifecycle::LifecycleLink;
use super::logging::{LogLevel, LogRecord, RosLogger};
use super::markers::{MarkerBuilder, MarkerSettings};
use super::report::{Counters, ErrorReport, PublisherCounts};
use super::schedule::{self, Schedule, OUTPUTS};
use super::setup::{setup, Setup};
use super::{RosConfig, RosError, THREAD_NAME};
use crate::live::{LiveConfig, Notice};
use crate::result::{StatsSnapshot, TickResult, MAX_CONTACTS};
use crate::sim_time::RosTime;
use crate::wake::Wake;

/// The longest the publisher thread sleeps between passes when the loop does not wake it
/// ([`RosOutput::waker`]): a quarter of the default 1 ms tick. The loop wakes it after each
/// result, so an answer does not wait for this period.
pub const POLL_PERIOD: Duration = Duration::from_micros(250);

/// How long the thread lingers after its final publication so that DDS sends it.
pub const FLUSH_DELAY: Duration = Duration::from_millis(200);

/// The running ROS 2 output: the `helicoid-ros` thread and its log queue.
#[derive(Debug)]
pub struct RosOutput {
    thread: JoinHandle<()>,
    logger: RosLogger,
    wake: Wake,
    domain_id: u16,
    ros_time: Option<Arc<RosTime>>,
}

impl RosOutput {
    /// Validates `cfg`, creates the DDS participant (domain
    /// [`RosConfig::effective_domain_id`], loopback only when
    /// [`RosConfig::effective_localhost_only`]), the node and its publishers, and starts
    /// the `helicoid-ros` thread. Returns once the thread is publishing, or with the error
    /// that stopped it.
    ///
    /// `leg_names` are the contacts in configuration order (the message's names, set once);
    /// `results` and `stats` are the read ends of the loop's triple buffers; `live`, the
    /// running configuration, is served as parameters (unless [`RosConfig::parameters`] is
    /// `off`) and its notices published; the thread exits when `stop` becomes true, after
    /// publishing the newest result a last time.
    pub fn spawn(
        cfg: &RosConfig,
        leg_names: &[String],
        results: Output<TickResult>,
        stats: Output<StatsSnapshot>,
        live: Option<Arc<Mutex<LiveConfig>>>,
        stop: Arc<AtomicBool>,
    ) -> Result<RosOutput, RosError> {
        Self::spawn_with(cfg, leg_names, results, stats, live, stop, None)
    }

    /// [`spawn`](Self::spawn) for a managed node: the thread also serves the lifecycle
    /// services ([`super::lifecycle`]), running each transition's callback through `link`,
    /// and publishes `/foot_forces` and the markers only while `active`.
    pub fn spawn_managed(
        cfg: &RosConfig,
        leg_names: &[String],
        results: Output<TickResult>,
        stats: Output<StatsSnapshot>,
        live: Option<Arc<Mutex<LiveConfig>>>,
        stop: Arc<AtomicBool>,
        link: LifecycleLink,
    ) -> Result<RosOutput, RosError> {
        Self::spawn_with(cfg, leg_names, results, stats, live, stop, Some(link))
    }

    fn spawn_with(
        cfg: &RosConfig,
        leg_names: &[String],
        results: Output<TickResult>,
        stats: Output<StatsSnapshot>,
        live: Option<Arc<Mutex<LiveConfig>>>,
        stop: Arc<AtomicBool>,
        link: Option<LifecycleLink>,
    ) -> Result<RosOutput, RosError> {
        cfg.validate()?;
        if leg_names.len() > MAX_CONTACTS {
            return Err(RosError::TooManyContacts(leg_names.len()));
        }
        let domain_id = cfg.effective_domain_id();
        let localhost = cfg.effective_localhost_only();
        let topic = cfg.foot_forces_topic.clone();
        let cfg = cfg.clone();
        let legs = leg_names.to_vec();
        let counters = Arc::new(Counters::default());
        let (logger, log_queue) = RosLogger::new(Arc::clone(&counters));
        let wake = Wake::new().map_err(RosError::Wake)?;
        let thread_wake = wake.clone();
        let ros_time = cfg.use_sim_time.then(|| Arc::new(RosTime::new()));
        let thread_time = ros_time.clone();
        let lifecycle = link.map(|l| (l, logger.clone()));
        let (ready_tx, ready_rx) = mpsc::channel::<Result<(), RosError>>();
        let thread = std::thread::Builder::new()
            .name(THREAD_NAME.into())
            .spawn(move || {
                let s = match setup(&cfg, domain_id, localhost, live, thread_time, lifecycle) {
                    Ok(s) => s,
                    Err(e) => {
                        // `spawn` returns it.
                        let _ = ready_tx.send(Err(e));
                        return;
                    }
                };
                let _ = ready_tx.send(Ok(()));
                drop(ready_tx);
                let inbox = Inbox {
                    results,
                    stats,
                    wake: thread_wake,
                    log_queue,
                    counters,
                };
                let mut publisher = PublisherThread::new(&cfg, &legs, s, inbox);
                publisher.run(&stop);
                publisher.shut_down();
            })
            .map_err(RosError::Spawn)?;
        match ready_rx.recv() {
            Ok(Ok(())) => {}
            Ok(Err(e)) => {
                let _ = thread.join();
                return Err(e);
            }
            Err(_) => {
                // The thread ended without a word: it panicked during set-up.
                return Err(match thread.join() {
                    Err(p) => RosError::Panicked(panic_text(&p)),
                    Ok(()) => RosError::Panicked("set-up ended early".into()),
                });
            }
        }
        tracing::info!(
            domain_id,
            localhost_only = localhost,
            contacts = leg_names.len(),
            foot_forces_topic = %topic,
            "ROS 2 output started"
        );
        if ros_time.is_some() {
            let line = format!(
                "use_sim_time: waiting for {CLOCK_TOPIC}; until the first one the node uses no input \
                 (status no_input)"
            );
            tracing::info!("{line}");
            logger.log(super::LogLevel::Info, line);
        }
        Ok(RosOutput {
            thread,
            logger,
            wake,
            domain_id,
            ros_time,
        })
    }

    /// Simulated time (`ros.use_sim_time`): the ROS time of `/clock` this thread receives,
    /// for the real-time loop ([`crate::node::LoopIo::with_ros_time`]); `None`: the system
    /// clocks.
    pub fn ros_time(&self) -> Option<Arc<RosTime>> {
        self.ros_time.clone()
    }

    /// Queues a `/rosout` record (see [`RosLogger::log`]). Not for the real-time thread.
    #[track_caller]
    pub fn log(&self, level: LogLevel, msg: impl Into<String>) {
        self.logger.log(level, msg)
    }

    /// A handle for other threads to log to `/rosout`.
    pub fn logger(&self) -> RosLogger {
        self.logger.clone()
    }

    /// The wake-up the loop gives after handing over each result, so that `/foot_forces`
    /// goes out at once instead of at the thread's next pass ([`POLL_PERIOD`]).
    pub fn waker(&self) -> Wake {
        self.wake.clone()
    }

    /// The DDS domain in use.
    pub fn domain_id(&self) -> u16 {
        self.domain_id
    }

    /// The publisher thread's counters so far.
    pub fn counts(&self) -> PublisherCounts {
        self.logger.counters.snapshot()
    }

    /// Waits for the thread to end (it ends once `stop` is set and the final message is
    /// out).
    pub fn join(self) -> Result<(), RosError> {
        self.thread.join().map_err(|p| RosError::Panicked(panic_text(&p)))
    }
}

fn panic_text(p: &Box<dyn std::any::Any + Send>) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic payload".into()
    }
}

/// The publisher thread's state: the endpoints, the message builders, the schedule.
/// Everything here runs on `helicoid-ros`, never on the real-time thread, which only
/// writes the triple buffers this reads (wait-free).
struct PublisherThread {
    s: Setup,
    results: Output<TickResult>,
    stats: Output<StatsSnapshot>,
    log_queue: mpsc::Receiver<LogRecord>,
    counters: Arc<Counters>,
    fill: FootForcesFill,
    diagnostics: DiagnosticsBuilder,
    markers: MarkerBuilder,
    schedule: Schedule<OUTPUTS>,
    errors: ErrorReport,
    /// A result arrived that `/foot_forces` has not carried yet.
    pending: bool,
    /// The loop's wake-up after each result.
    wake: Wake,
    warned_names: bool,
}

/// What reaches the publisher thread from the other threads: the loop's two slots and its
/// wake-up, and the `/rosout` queue with its counters.
struct Inbox {
    results: Output<TickResult>,
    stats: Output<StatsSnapshot>,
    wake: Wake,
    log_queue: mpsc::Receiver<LogRecord>,
    counters: Arc<Counters>,
}

impl PublisherThread {
    /// Builds the messages and the schedule, starting now. Not real-time: allocates the
    /// reused `FootForces` once.
    fn new(cfg: &RosConfig, legs: &[String], s: Setup, inbox: Inbox) -> Self {
        let Inbox {
            results,
            stats,
            wake,
            log_queue,
            counters,
        } = inbox;
        let start = Instant::now();
        let diagnostics = DiagnosticsBuilder::new(
            &s.fq_name,
            schedule::period(cfg.diagnostics_rate_hz).max(Duration::from_secs(1)),
        );
        let markers = MarkerBuilder::new(
            &cfg.frame_id,
            MarkerSettings {
                force_scale_m_per_n: cfg.marker_force_scale_m_per_n,
                cone_height_m: cfg.marker_cone_height_m,
                axis_length_m: cfg.marker_axis_length_m,
                lifetime_s: (5.0 / cfg.markers_rate_hz).max(1.0),
            },
        );
        PublisherThread {
            fill: FootForcesFill::new(&cfg.frame_id, legs),
            diagnostics,
            markers,
            schedule: Schedule::new(cfg, start),
            errors: ErrorReport::new(start),
            s,
            results,
            stats,
            log_queue,
            counters,
            pending: false,
            wake,
            warned_names: false,
        }
    }

    /// The loop: each pass publishes the queued `/rosout` records, then whatever the
    /// schedule says is due, in its table order, then sleeps until the loop's wake-up or
    /// [`POLL_PERIOD`]. Ends after the
    /// pass that sees `stop` (which publishes the newest answer a last time). Not real-time;
    /// no `publish` blocks (see the module docs).
    fn run(&mut self, stop: &AtomicBool) {
        loop {
            let stopping = stop.load(Ordering::Acquire);
            let now = Instant::now();
            self.poll_clock(now);
            self.s.rosout.drain(&self.log_queue, &mut self.errors, &self.counters);
            if self.results.update() {
                self.pending = true;
            }
            // A managed node outside `active` publishes no answer; one left from before a
            // deactivation is never published after the next activation.
            let answering = self.answering();
            self.pending &= answering;
            for output in self.schedule.due(now, self.pending, stopping).into_iter().flatten() {
                match output {
                    schedule::Output::Parameters => self.serve_parameters(),
                    schedule::Output::FootForces if answering => self.publish_foot_forces(),
                    schedule::Output::Diagnostics => self.publish_diagnostics(now),
                    schedule::Output::Markers if answering => self.publish_markers(),
                    schedule::Output::FootForces | schedule::Output::Markers => {}
                }
            }
            self.errors.maybe_report(now);
            if stopping {
                break;
            }
            self.wake.wait(POLL_PERIOD);
        }
    }

    /// Simulated time: takes the `/clock` messages that arrived (the loop reads the newest
    /// through [`RosTime`]) and logs the first one and each backwards jump (tracing and
    /// `/rosout`). Not real-time; never blocks.
    fn poll_clock(&mut self, now: Instant) {
        let Some(clock) = self.s.clock.as_mut() else { return };
        let (rosout, errors, counters) = (&self.s.rosout, &mut self.errors, &self.counters);
        clock.poll(now, |level, line| {
            super::trace_log!(level, line);
            rosout.publish(errors, counters, level, &line, file!(), line!());
        });
    }

    /// Whether the node answers: always, or for a managed node while `active`.
    fn answering(&self) -> bool {
        self.s
            .lifecycle
            .as_ref()
            .is_none_or(|l| l.state() == crate::lifecycle::State::Active)
    }

    /// Answers pending parameter requests and publishes the configuration's notices:
    /// `/rosout` lines and `/parameter_events`. Not real-time: takes the configuration
    /// lock (shared with the reload thread, never with the loop) and allocates.
    fn serve_parameters(&mut self) {
        if let Some(server) = &mut self.s.params {
            for (what, e) in server.poll() {
                self.errors.record(&self.counters, what, e);
            }
        }
        if let Some(server) = &mut self.s.type_description {
            for (what, e) in server.poll() {
                self.errors.record(&self.counters, what, e);
            }
        }
        if let Some(server) = &mut self.s.lifecycle {
            for (what, e) in server.poll() {
                self.errors.record(&self.counters, what, e);
            }
        }
        let notices = self
            .s
            .live
            .as_ref()
            .and_then(|l| l.lock().ok().map(|mut l| l.take_notices()));
        let Some((notices, dropped)) = notices else {
            return;
        };
        self.counters.logs_dropped.fetch_add(dropped, Ordering::Relaxed);
        for n in notices {
            match n {
                Notice::Log(level, msg) => {
                    self.s
                        .rosout
                        .publish(&mut self.errors, &self.counters, level, &msg, file!(), line!())
                }
                // Without parameter services, no parameter events either.
                Notice::Changed(_) if self.s.params.is_none() => {}
                Notice::Changed(changed) => {
                    for p in changed {
                        // Publishes the change on /parameter_events.
                        if let Err(e) = self.s.node.set_parameter(&p.name, p.value) {
                            self.errors.record(&self.counters, "parameter_events", e);
                        }
                    }
                }
            }
        }
    }

    /// Refills the one `FootForces` from the newest answer and publishes it by reference.
    /// Allocates nothing of its own (RustDDS serialises into its buffers); never blocks
    /// (best effort, or reliable KEEP_LAST with the patched RustDDS that keeps the newest
    /// samples instead of waiting for a slow reader, `third_party/rustdds/PATCHES.md`).
    fn publish_foot_forces(&mut self) {
        self.fill.fill(self.results.output_buffer());
        if self.fill.name_mismatch && !self.warned_names {
            self.warned_names = true;
            tracing::warn!(
                "the loop's contact names differ from the configured ones; the \
                 configured names are published"
            );
        }
        // `Publisher<M>` is covariant in `M`, so the `&'static` publisher serves a short
        // borrow: the message is serialised straight from it (no clone).
        let ff: &Publisher<&FootForces> = &self.s.foot_forces;
        match ff.publish(self.fill.msg()) {
            Ok(()) => {
                self.counters.foot_forces.fetch_add(1, Ordering::Relaxed);
            }
            Err(e) => self.errors.record(&self.counters, "foot_forces", e),
        }
        self.pending = false;
    }

    /// Builds and publishes `/diagnostics` from the loop's newest statistics. Not
    /// real-time: allocates the array (about once a second); never blocks.
    fn publish_diagnostics(&mut self, now: Instant) {
        let own = self.counters.snapshot();
        let clock = self.s.clock.as_ref().map(|c| c.status(now)).unwrap_or_default();
        let mut arr = self.diagnostics.build_at(
            now,
            self.s.stamper.now(),
            self.stats.read(),
            self.results.output_buffer(),
            &own,
            &clock,
        );
        if let Some(l) = &self.s.lifecycle {
            // Without a loop (unconfigured, finalized) its statuses would only say "stalled".
            if !matches!(
                l.state(),
                crate::lifecycle::State::Inactive | crate::lifecycle::State::Active
            ) {
                arr.status.clear();
            }
            arr.status.push(l.status(&self.s.fq_name));
        }
        match self.s.diagnostics.publish(arr) {
            Ok(()) => {
                self.counters.diagnostics.fetch_add(1, Ordering::Relaxed);
            }
            Err(e) => self.errors.record(&self.counters, "diagnostics", e),
        }
    }

    /// Builds and publishes the markers of the newest answer. Not real-time: allocates
    /// the array (about 10 Hz); never blocks.
    fn publish_markers(&mut self) {
        let r = self.results.output_buffer();
        let arr = self.markers.build(time_from_ns(r.wall_ns), r);
        match self.s.markers.publish(arr) {
            Ok(()) => {
                self.counters.markers.fetch_add(1, Ordering::Relaxed);
            }
            Err(e) => self.errors.record(&self.counters, "markers", e),
        }
    }

    /// Waits [`FLUSH_DELAY`] for DDS to send the final sample (and repair it, when
    /// reliable), reports pending failures, and drops the endpoints in order: writers
    /// before the node, the node before the participant (RustDDS logs errors when a writer
    /// outlives its participant's event loop). Not real-time: sleeps.
    fn shut_down(self) {
        std::thread::sleep(FLUSH_DELAY);
        let PublisherThread { s, mut errors, .. } = self;
        errors.flush();
        let Setup {
            node,
            context,
            foot_forces,
            diagnostics,
            markers,
            rosout,
            params,
            type_description,
            lifecycle,
            live,
            fq_name: _,
            clock,
            stamper: _,
        } = s;
        drop(lifecycle);
        drop(params);
        drop(clock);
        drop(type_description);
        drop(foot_forces);
        drop(diagnostics);
        drop(markers);
        drop(rosout);
        drop(node);
        drop(context);
        drop(live);
    }
}
