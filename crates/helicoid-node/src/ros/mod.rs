//! ROS 2 output of the node over DDS (ros2-client 0.12 / RustDDS 0.15): one non-real-time
//! thread, `helicoid-ros`, reads the real-time loop's newest answer from a triple buffer
//! and publishes
//!
//! * `helicoid_msgs/msg/FootForces` on [`RosConfig::foot_forces_topic`] (every new answer,
//!   or decimated to [`RosConfig::publish_rate_hz`]), QoS [`RosConfig::foot_forces_qos`];
//! * `diagnostic_msgs/msg/DiagnosticArray` on [`RosConfig::diagnostics_topic`] with the
//!   statuses `helicoid: loop` and `helicoid: allocator`;
//! * `visualization_msgs/msg/MarkerArray` on [`RosConfig::markers_topic`]: force arrows,
//!   friction cones and the screw axis in [`RosConfig::frame_id`];
//! * `rcl_interfaces/msg/Log` on `/rosout`, from [`RosOutput::log`] / [`RosLogger::log`]
//!   (for other non-real-time threads: start-up information, removed iceoryx2 peers) and
//!   from [`LiveConfig`] (configuration changes);
//! * the ROS 2 parameter services and `/parameter_events` ([`params`]): the running
//!   configuration as parameters, live fields writable ([`RosConfig::parameters`]).
//!
//! Every endpoint announces its type's REP 2011 hash in its USER_DATA, as ROS 2 Jazzy's
//! rmw implementations do (`helicoid_msgs::type_description`; RustDDS is patched for it,
//! `third_party/rustdds/PATCHES.md`).
//!
//! The real-time thread only writes the triple buffers (wait-free); it never touches DDS.
//! Diagnostics, markers and `/rosout` are reliable with `WhenFull::Fail`, so no `publish`
//! of this thread ever blocks; a failed publish is counted and reported once a second.
//!
//! ```no_run
//! use std::sync::{atomic::AtomicBool, Arc};
//! use helicoid_node::result::{StatsSnapshot, TickResult};
//! use helicoid_node::ros::{LogLevel, RosConfig, RosOutput};
//!
//! let (mut results_in, results_out) = triple_buffer::triple_buffer(&TickResult::default());
//! let (_stats_in, stats_out) = triple_buffer::triple_buffer(&StatsSnapshot::default());
//! let stop = Arc::new(AtomicBool::new(false));
//! let legs = vec!["lf".to_string(), "rf".into(), "lh".into(), "rh".into()];
//! let ros = RosOutput::spawn(&RosConfig::default(), &legs, results_out, stats_out, None, stop.clone())?;
//! ros.log(LogLevel::Info, "helicoid: started");
//! results_in.write(TickResult::default()); // the real-time loop, every tick
//! stop.store(true, std::sync::atomic::Ordering::Release);
//! ros.join()?;
//! # Ok::<(), helicoid_node::ros::RosError>(())
//! ```

mod config;
pub mod fill;
pub mod params;

pub use config::{
    check_absolute_name, ParameterAccess, QosConfig, Reliability, RosConfig, RosConfigError, MAX_DOMAIN_ID,
    MAX_PUBLISH_RATE_HZ, MAX_SIDE_RATE_HZ,
};
pub use fill::PublisherCounts;

use std::{
    net::Ipv4Addr,
    panic::Location,
    sync::{
        atomic::{AtomicBool, AtomicU64, Ordering},
        mpsc, Arc, Mutex,
    },
    thread::JoinHandle,
    time::{Duration, Instant},
};

use helicoid_msgs::{
    diagnostic_msgs::DiagnosticArray,
    type_description::{endpoint_type_hashes, UnknownType},
    visualization_msgs::MarkerArray,
    FootForces, RosMessage,
};
use ros2_client::{
    dds::rustdds::DomainParticipantBuilder,
    qos::Durability,
    qos::{History, WhenFull},
    Context, Log, MessageTypeName, Name, Node, NodeName, NodeOptions, Publisher, QosProfile,
};
use triple_buffer::Output;

use crate::live::{LiveConfig, Notice};
use crate::result::{StatsSnapshot, TickResult, MAX_CONTACTS};
use fill::{DiagnosticsBuilder, FootForcesFill, MarkerBuilder, MarkerSettings};
use params::{ParamServer, PARAM_POLL};

/// Name of the publisher thread.
pub const THREAD_NAME: &str = "helicoid-ros";

/// Poll period of the publisher thread (it sleeps this long between checks): a
/// quarter of the default 1 ms tick, so an answer waits at most ~250 µs for DDS.
pub const POLL_PERIOD: Duration = Duration::from_micros(250);

/// Log records waiting for `/rosout` beyond this many are dropped (and counted).
pub const LOG_QUEUE: usize = 256;

/// How long the thread lingers after its final publication so that DDS sends it.
pub const FLUSH_DELAY: Duration = Duration::from_millis(200);

/// Severity of a `/rosout` record (`rcl_interfaces/msg/Log` levels).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum LogLevel {
    /// 10.
    Debug,
    /// 20.
    Info,
    /// 30.
    Warn,
    /// 40.
    Error,
    /// 50.
    Fatal,
}

impl From<LogLevel> for ros2_client::ros2::LogLevel {
    fn from(l: LogLevel) -> Self {
        use ros2_client::ros2::LogLevel as L;
        match l {
            LogLevel::Debug => L::Debug,
            LogLevel::Info => L::Info,
            LogLevel::Warn => L::Warn,
            LogLevel::Error => L::Error,
            LogLevel::Fatal => L::Fatal,
        }
    }
}

/// Writes a log line to `tracing` at a [`LogLevel`] (`Error` and `Fatal` as errors), as
/// an event of the calling module (the target that `RUST_LOG` filters and the log shows).
/// The one mapping of every line that also goes to `/rosout`. Not real-time safe.
macro_rules! trace_log {
    ($level:expr, $line:expr) => {
        match $level {
            $crate::ros::LogLevel::Debug => ::tracing::debug!("{}", $line),
            $crate::ros::LogLevel::Info => ::tracing::info!("{}", $line),
            $crate::ros::LogLevel::Warn => ::tracing::warn!("{}", $line),
            $crate::ros::LogLevel::Error | $crate::ros::LogLevel::Fatal => ::tracing::error!("{}", $line),
        }
    };
}
pub(crate) use trace_log;

/// Why the ROS output could not start, or failed.
#[derive(Debug, thiserror::Error)]
pub enum RosError {
    /// An invalid `ros:` setting.
    #[error(transparent)]
    Config(#[from] RosConfigError),
    /// More contact names than a message can carry.
    #[error("{0} contacts configured, at most {MAX_CONTACTS} are supported")]
    TooManyContacts(usize),
    /// DDS or ROS 2 refused to create an entity.
    #[error("cannot create the {what}: {reason}")]
    Create {
        /// What: "DDS participant (domain 7)", "node /helicoid", "topic /foot_forces", ...
        what: String,
        /// The error of ros2-client / RustDDS.
        reason: String,
    },
    /// A type the node publishes has no type description (a bug: every one is described).
    #[error(transparent)]
    TypeDescription(#[from] UnknownType),
    /// The thread could not be started.
    #[error("cannot start the {THREAD_NAME} thread: {0}")]
    Spawn(#[source] std::io::Error),
    /// The thread panicked (a bug).
    #[error("the {THREAD_NAME} thread panicked: {0}")]
    Panicked(String),
}

fn create_err(what: impl Into<String>, e: impl std::fmt::Display) -> RosError {
    RosError::Create {
        what: what.into(),
        reason: e.to_string(),
    }
}

/// One `/rosout` record on its way to the publisher thread.
#[derive(Debug)]
struct LogRecord {
    level: LogLevel,
    msg: String,
    file: &'static str,
    line: u32,
}

/// The publisher thread's counters, shared with [`RosOutput`].
#[derive(Debug, Default)]
struct Counters {
    foot_forces: AtomicU64,
    diagnostics: AtomicU64,
    markers: AtomicU64,
    logs: AtomicU64,
    logs_dropped: AtomicU64,
    publish_errors: AtomicU64,
}

impl Counters {
    fn snapshot(&self) -> PublisherCounts {
        PublisherCounts {
            foot_forces: self.foot_forces.load(Ordering::Relaxed),
            diagnostics: self.diagnostics.load(Ordering::Relaxed),
            markers: self.markers.load(Ordering::Relaxed),
            logs: self.logs.load(Ordering::Relaxed),
            logs_dropped: self.logs_dropped.load(Ordering::Relaxed),
            publish_errors: self.publish_errors.load(Ordering::Relaxed),
        }
    }
}

/// A cloneable, `Send` handle that queues `/rosout` records (never blocks: a full queue
/// drops the record and counts it). Not for the real-time thread: it allocates.
#[derive(Debug, Clone)]
pub struct RosLogger {
    tx: mpsc::SyncSender<LogRecord>,
    counters: Arc<Counters>,
}

impl RosLogger {
    /// Queues `msg` for `/rosout` at `level`, with the caller's file and line.
    #[track_caller]
    pub fn log(&self, level: LogLevel, msg: impl Into<String>) {
        let loc = Location::caller();
        let rec = LogRecord {
            level,
            msg: msg.into(),
            file: loc.file(),
            line: loc.line(),
        };
        if self.tx.try_send(rec).is_err() {
            self.counters.logs_dropped.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// The publisher thread's counters so far (also readable after the thread ended).
    pub fn counts(&self) -> PublisherCounts {
        self.counters.snapshot()
    }
}

/// The running ROS 2 output: the `helicoid-ros` thread and its log queue.
#[derive(Debug)]
pub struct RosOutput {
    thread: JoinHandle<Result<(), RosError>>,
    logger: RosLogger,
    domain_id: u16,
}

/// Everything the thread owns once started.
struct Setup {
    node: Node,
    // Keeps the participant alive for as long as the node (the node holds it too).
    _context: Context,
    // Published by reference (see `run`): `&'static` here, shortened per call by
    // covariance, so that the message is serialised straight from the reused buffer.
    foot_forces: Publisher<&'static FootForces>,
    diagnostics: Publisher<DiagnosticArray>,
    markers: Publisher<MarkerArray>,
    rosout: Publisher<Log>,
    params: Option<ParamServer>,
    live: Option<Arc<Mutex<LiveConfig>>>,
    logger_name: String,
    fq_name: String,
}

/// QoS of `/rosout`: rcl's (`rcl_qos_profile_rosout_default`): reliable, transient local,
/// keep last 1000, lifespan 10 s, so that a burst of log lines reaches every subscriber and
/// a late one still gets the recent lines. Never blocking (`WhenFull::Fail`).
fn rosout_qos() -> QosProfile {
    QosProfile::subscription_default()
        .history(History::KeepLast { depth: 1000 })
        .reliability_reliable(WhenFull::Fail)
        .durability(Durability::TransientLocal)
        .lifespan(Some(Duration::from_secs(10)))
}

/// QoS of diagnostics and markers: reliable without ever blocking (`WhenFull::Fail`),
/// volatile, keep last `depth`.
fn side_qos(depth: usize) -> QosProfile {
    QosProfile::subscription_default()
        .history(History::KeepLast { depth })
        .reliability_reliable(WhenFull::Fail)
}

fn setup(
    cfg: &RosConfig,
    domain_id: u16,
    localhost: bool,
    live: Option<Arc<Mutex<LiveConfig>>>,
) -> Result<Setup, RosError> {
    let mut builder = DomainParticipantBuilder::new(domain_id);
    if localhost {
        builder = builder.with_only_networks([Ipv4Addr::LOCALHOST]);
    }
    let participant = builder
        .build()
        .map_err(|e| create_err(format!("DDS participant (domain {domain_id})"), e))?;
    // REP 2011: every endpoint announces its type's hash in USER_DATA, as Jazzy's rmw
    // implementations do (set before any endpoint exists: the context creates some).
    for (dds_type, hash) in endpoint_type_hashes()? {
        participant.set_endpoint_user_data_for_type(&dds_type, hash.user_data().into_bytes());
    }
    let context = Context::from_domain_participant(participant)
        .map_err(|e| create_err(format!("ROS context (domain {domain_id})"), e))?;
    let node_name = NodeName::new(&cfg.namespace, &cfg.node_name)
        .map_err(|e| create_err(format!("node name {}", cfg.node_name), e))?;
    let fq_name = node_name.fully_qualified_name();
    // rcl's logger name: the fully qualified node name, '.'-separated, no leading dot.
    let logger_name = fq_name.trim_start_matches('/').replace('/', ".");
    // ros2-client's own parameter services stay off: `params` serves them. Its parameter
    // store only turns the changes `LiveConfig` reports into `/parameter_events`.
    let serve_params = cfg.parameters != ParameterAccess::Off;
    // `/rosout` is this node's own writer (`rosout_qos`): ros2-client's keeps only the
    // newest line.
    let mut options = NodeOptions::new()
        .enable_rosout(false)
        .start_parameter_services(false)
        .allow_undeclared_parameters(true);
    if let Some(l) = live.as_ref().filter(|_| serve_params) {
        let running = l
            .lock()
            .map_err(|_| create_err("parameters", "the configuration lock is poisoned"))?
            .running()
            .clone();
        for (name, value) in crate::params::flatten(&running) {
            options = options.declare_parameter(&name, value);
        }
    }
    let mut node = context
        .new_node(node_name, options)
        .map_err(|e| create_err(format!("node {fq_name}"), e))?;

    let topic_name =
        |key: &str, t: &str| check_absolute_name(t).map_err(|reason| create_err(format!("topic {key} {t}"), reason));
    let ff_name = topic_name("foot_forces_topic", &cfg.foot_forces_topic)?;
    let diag_name = topic_name("diagnostics_topic", &cfg.diagnostics_topic)?;
    let markers_name = topic_name("markers_topic", &cfg.markers_topic)?;

    let ff_qos = cfg.foot_forces_qos.profile();
    let ff_topic = node
        .create_topic(&ff_name, FootForces::type_name(), &ff_qos)
        .map_err(|e| create_err(format!("topic {}", cfg.foot_forces_topic), e))?;
    let foot_forces = node
        .create_publisher(&ff_topic, Some(ff_qos))
        .map_err(|e| create_err(format!("publisher {}", cfg.foot_forces_topic), e))?;
    let diag_topic = node
        .create_topic(&diag_name, DiagnosticArray::type_name(), &side_qos(1))
        .map_err(|e| create_err(format!("topic {}", cfg.diagnostics_topic), e))?;
    let diagnostics = node
        .create_publisher(&diag_topic, Some(side_qos(1)))
        .map_err(|e| create_err(format!("publisher {}", cfg.diagnostics_topic), e))?;
    let markers_topic = node
        .create_topic(&markers_name, MarkerArray::type_name(), &side_qos(1))
        .map_err(|e| create_err(format!("topic {}", cfg.markers_topic), e))?;
    let markers = node
        .create_publisher(&markers_topic, Some(side_qos(1)))
        .map_err(|e| create_err(format!("publisher {}", cfg.markers_topic), e))?;
    let rosout_name = Name::new("/", "rosout").map_err(|e| create_err("topic /rosout", e))?;
    let rosout_topic = node
        .create_topic(
            &rosout_name,
            MessageTypeName::new("rcl_interfaces", "Log"),
            &rosout_qos(),
        )
        .map_err(|e| create_err("topic /rosout", e))?;
    let rosout = node
        .create_publisher(&rosout_topic, Some(rosout_qos()))
        .map_err(|e| create_err("publisher /rosout", e))?;
    let params = match live.as_ref().filter(|_| serve_params) {
        Some(l) => Some(ParamServer::new(
            &mut node,
            context.domain_participant(),
            &fq_name,
            Arc::clone(l),
            cfg.parameters,
        )?),
        None => None,
    };
    Ok(Setup {
        node,
        _context: context,
        foot_forces,
        diagnostics,
        markers,
        rosout,
        params,
        live,
        logger_name,
        fq_name,
    })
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
        let (tx, rx) = mpsc::sync_channel(LOG_QUEUE);
        let (ready_tx, ready_rx) = mpsc::channel::<Result<(), RosError>>();
        let thread_counters = Arc::clone(&counters);
        let thread = std::thread::Builder::new()
            .name(THREAD_NAME.into())
            .spawn(move || {
                let s = match setup(&cfg, domain_id, localhost, live) {
                    Ok(s) => s,
                    Err(e) => {
                        let msg = e.to_string();
                        let _ = ready_tx.send(Err(e));
                        return Err(RosError::Create {
                            what: "ROS output".into(),
                            reason: msg,
                        });
                    }
                };
                let _ = ready_tx.send(Ok(()));
                drop(ready_tx);
                run(&cfg, &legs, s, results, stats, &stop, &rx, &thread_counters);
                Ok(())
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
                    Ok(Err(e)) => e,
                    Ok(Ok(())) => RosError::Panicked("set-up ended early".into()),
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
        Ok(RosOutput {
            thread,
            logger: RosLogger { tx, counters },
            domain_id,
        })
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
        match self.thread.join() {
            Ok(r) => r,
            Err(p) => Err(RosError::Panicked(panic_text(&p))),
        }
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

/// Rate-limited reporting of failed publications.
struct ErrorReport {
    since_report: u64,
    last: Option<String>,
    next_report: Instant,
}

impl ErrorReport {
    fn record(&mut self, counters: &Counters, what: &str, e: impl std::fmt::Display) {
        counters.publish_errors.fetch_add(1, Ordering::Relaxed);
        self.since_report += 1;
        if self.last.is_none() {
            self.last = Some(format!("{what}: {e}"));
        }
    }

    fn maybe_report(&mut self, now: Instant) {
        if now >= self.next_report {
            if self.since_report > 0 {
                tracing::warn!(
                    failed = self.since_report,
                    first = self.last.as_deref().unwrap_or(""),
                    "ROS 2 publications failed in the last second"
                );
            }
            self.since_report = 0;
            self.last = None;
            self.next_report = now + Duration::from_secs(1);
        }
    }
}

/// Period of a rate in Hz.
fn period(hz: f64) -> Duration {
    Duration::from_secs_f64(1.0 / hz)
}

/// Advances a deadline by one period, skipping missed periods instead of bursting.
fn advance(next: &mut Instant, period: Duration, now: Instant) {
    *next += period;
    if *next <= now {
        *next = now + period;
    }
}

#[allow(clippy::too_many_arguments)]
fn run(
    cfg: &RosConfig,
    legs: &[String],
    s: Setup,
    mut results: Output<TickResult>,
    mut stats: Output<StatsSnapshot>,
    stop: &AtomicBool,
    logs: &mpsc::Receiver<LogRecord>,
    counters: &Counters,
) {
    let Setup {
        node,
        _context: context,
        foot_forces: ff_pub,
        diagnostics: diag_pub,
        markers: markers_pub,
        rosout: rosout_pub,
        params: mut param_server,
        live,
        logger_name,
        fq_name,
    } = s;
    let mut fill = FootForcesFill::new(&cfg.frame_id, legs);
    // The message is filled in place and published by reference: a `Publisher<&FootForces>`
    // serialises straight from it (no clone, no per-tick allocation of our own).
    // `Publisher<M>` is covariant in `M`, so the `&'static` publisher serves short borrows.
    let ff: &Publisher<&FootForces> = &ff_pub;
    let mut diag = DiagnosticsBuilder::new(&fq_name, period(cfg.diagnostics_rate_hz).max(Duration::from_secs(1)));
    let mut markers = MarkerBuilder::new(
        &cfg.frame_id,
        MarkerSettings {
            force_scale_m_per_n: cfg.marker_force_scale_m_per_n,
            cone_height_m: cfg.marker_cone_height_m,
            axis_length_m: cfg.marker_axis_length_m,
            lifetime_s: (5.0 / cfg.markers_rate_hz).max(1.0),
        },
    );
    let ff_period = cfg.publish_rate_hz.map(period);
    let diag_period = period(cfg.diagnostics_rate_hz);
    let markers_period = period(cfg.markers_rate_hz);
    let start = Instant::now();
    let mut next_ff = start;
    // The first report after one period: at start the loop has not ticked yet, which
    // would read as an ERROR.
    let mut next_diag = start + diag_period;
    let mut next_markers = start;
    let mut pending = false;
    let mut errors = ErrorReport {
        since_report: 0,
        last: None,
        next_report: start + Duration::from_secs(1),
    };
    let mut warned_names = false;
    let mut next_params = start;
    let rosout = |errors: &mut ErrorReport, level: LogLevel, msg: &str, file: &str, line: u32| {
        let record = Log {
            stamp: ros2_client::builtin_interfaces::Time::now(),
            level: ros2_client::ros2::LogLevel::from(level) as u8,
            name: logger_name.clone(),
            msg: msg.to_string(),
            file: file.to_string(),
            function: String::new(),
            line,
        };
        match rosout_pub.publish(record) {
            Ok(()) => {
                counters.logs.fetch_add(1, Ordering::Relaxed);
            }
            Err(e) => errors.record(counters, "rosout", e),
        }
    };
    loop {
        let stopping = stop.load(Ordering::Acquire);
        let now = Instant::now();

        while let Ok(rec) = logs.try_recv() {
            rosout(&mut errors, rec.level, &rec.msg, rec.file, rec.line);
        }

        if now >= next_params {
            advance(&mut next_params, PARAM_POLL, now);
            if let Some(server) = &mut param_server {
                for (what, e) in server.poll() {
                    errors.record(counters, what, e);
                }
            }
            let notices = live.as_ref().and_then(|l| l.lock().ok().map(|mut l| l.take_notices()));
            if let Some((notices, dropped)) = notices {
                counters.logs_dropped.fetch_add(dropped, Ordering::Relaxed);
                for n in notices {
                    match n {
                        Notice::Log(level, msg) => rosout(&mut errors, level, &msg, file!(), line!()),
                        // Without parameter services, no parameter events either.
                        Notice::Changed(_) if param_server.is_none() => {}
                        Notice::Changed(changed) => {
                            for p in changed {
                                // Publishes the change on /parameter_events.
                                if let Err(e) = node.set_parameter(&p.name, p.value) {
                                    errors.record(counters, "parameter_events", e);
                                }
                            }
                        }
                    }
                }
            }
        }

        if results.update() {
            pending = true;
        }
        let due = match ff_period {
            None => true,
            Some(p) => {
                if pending && now >= next_ff {
                    advance(&mut next_ff, p, now);
                    true
                } else {
                    false
                }
            }
        };
        if (pending && due) || stopping {
            fill.fill(results.output_buffer());
            if fill.name_mismatch && !warned_names {
                warned_names = true;
                tracing::warn!(
                    "the loop's contact names differ from the configured ones; the \
                     configured names are published"
                );
            }
            match ff.publish(fill.msg()) {
                Ok(()) => {
                    counters.foot_forces.fetch_add(1, Ordering::Relaxed);
                }
                Err(e) => errors.record(counters, "foot_forces", e),
            }
            pending = false;
        }

        if now >= next_diag {
            advance(&mut next_diag, diag_period, now);
            let own = counters.snapshot();
            let arr = diag.build(now, fill::wall_now(), stats.read(), results.output_buffer(), &own);
            match diag_pub.publish(arr) {
                Ok(()) => {
                    counters.diagnostics.fetch_add(1, Ordering::Relaxed);
                }
                Err(e) => errors.record(counters, "diagnostics", e),
            }
        }

        if now >= next_markers {
            advance(&mut next_markers, markers_period, now);
            let r = results.output_buffer();
            let stamp = fill::time_from_ns(r.wall_ns);
            let arr = markers.build(stamp, r);
            match markers_pub.publish(arr) {
                Ok(()) => {
                    counters.markers.fetch_add(1, Ordering::Relaxed);
                }
                Err(e) => errors.record(counters, "markers", e),
            }
        }

        errors.maybe_report(now);
        if stopping {
            break;
        }
        std::thread::sleep(POLL_PERIOD);
    }
    // Let the DDS event loop send the final sample (and repair it, when reliable) before
    // the writers are dropped.
    std::thread::sleep(FLUSH_DELAY);
    errors.next_report = Instant::now();
    errors.maybe_report(Instant::now());
    // Writers before the node, the node before the participant: RustDDS logs errors when a
    // writer outlives its participant's event loop.
    drop(param_server);
    drop(ff_pub);
    drop(diag_pub);
    drop(markers_pub);
    drop(rosout_pub);
    drop(node);
    drop(context);
}

#[cfg(test)]
mod tests;
