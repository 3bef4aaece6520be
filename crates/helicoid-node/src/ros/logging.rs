//! `/rosout`: the log levels, the queue other threads log through ([`RosLogger`]), and the
//! publisher thread's side of it ([`Rosout`]), plus the one mapping of a level to `tracing`
//! (`trace_log!`) for lines that go to both.

use std::panic::Location;
use std::sync::atomic::Ordering;
use std::sync::{mpsc, Arc};

use ros2_client::{Log, Publisher};

use super::clock::Stamper;
use super::report::{Counters, ErrorReport, PublisherCounts};

/// Log records waiting for `/rosout` beyond this many are dropped (and counted).
pub const LOG_QUEUE: usize = 256;

pub(crate) use crate::log_level::trace_log;
pub use crate::log_level::LogLevel;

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

/// One `/rosout` record on its way to the publisher thread.
#[derive(Debug)]
pub(super) struct LogRecord {
    level: LogLevel,
    msg: String,
    file: &'static str,
    line: u32,
}

/// A cloneable, `Send` handle that queues `/rosout` records (never blocks: a full queue
/// drops the record and counts it). Not for the real-time thread: it allocates.
#[derive(Debug, Clone)]
pub struct RosLogger {
    tx: mpsc::SyncSender<LogRecord>,
    pub(super) counters: Arc<Counters>,
}

impl RosLogger {
    /// A logger and the receiving end of its queue ([`LOG_QUEUE`] records), counting into
    /// `counters`.
    pub(super) fn new(counters: Arc<Counters>) -> (RosLogger, mpsc::Receiver<LogRecord>) {
        let (tx, rx) = mpsc::sync_channel(LOG_QUEUE);
        (RosLogger { tx, counters }, rx)
    }

    /// Queues `msg` for `/rosout` at `level`, with the caller's file and line. Not
    /// real-time safe (allocates the record); never blocks.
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

/// The publisher thread's `/rosout` writer: turns records into `rcl_interfaces/msg/Log`.
pub(super) struct Rosout {
    /// None with `ros.rosout: false` (`--disable-rosout-logs`): no `/rosout` publisher.
    pub(super) publisher: Option<Publisher<Log>>,
    /// rcl's logger name: the fully qualified node name, '.'-separated, no leading dot.
    pub(super) logger_name: String,
    /// The records' stamp: ROS time under simulated time.
    pub(super) stamper: Stamper,
}

impl Rosout {
    /// Publishes one record stamped now (ROS time under simulated time). Not real-time: allocates the message; never
    /// blocks (`WhenFull::Fail`): a failure is counted and reported by `errors`.
    pub(super) fn publish(
        &self,
        errors: &mut ErrorReport,
        counters: &Counters,
        level: LogLevel,
        msg: &str,
        file: &str,
        line: u32,
    ) {
        let Some(publisher) = &self.publisher else {
            return;
        };
        let record = Log {
            stamp: self.stamper.now().into(),
            level: ros2_client::ros2::LogLevel::from(level) as u8,
            name: self.logger_name.clone(),
            msg: msg.to_string(),
            file: file.to_string(),
            function: String::new(),
            line,
        };
        match publisher.publish(record) {
            Ok(()) => {
                counters.logs.fetch_add(1, Ordering::Relaxed);
            }
            Err(e) => errors.record(counters, "rosout", e),
        }
    }

    /// Publishes every record queued by the [`RosLogger`]s, oldest first. Not real-time:
    /// see [`Rosout::publish`].
    pub(super) fn drain(&self, queue: &mpsc::Receiver<LogRecord>, errors: &mut ErrorReport, counters: &Counters) {
        while let Ok(rec) = queue.try_recv() {
            self.publish(errors, counters, rec.level, &rec.msg, rec.file, rec.line);
        }
    }
}
