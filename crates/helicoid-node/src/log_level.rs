//! The severity of a log line that goes to `tracing` and to `/rosout` ([`LogLevel`]), and
//! its one mapping to `tracing` (`trace_log!`). Outside [`crate::ros`] so that the
//! configuration's change log ([`crate::live`]) does not depend on the DDS side.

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

/// Writes a log line to `tracing` at a [`LogLevel`] (`Error` and `Fatal` as errors), as
/// an event of the calling module (the target that `RUST_LOG` filters and the log shows).
/// The one mapping of every line that also goes to `/rosout`. Not real-time safe.
macro_rules! trace_log {
    ($level:expr, $line:expr) => {
        match $level {
            $crate::log_level::LogLevel::Debug => ::tracing::debug!("{}", $line),
            $crate::log_level::LogLevel::Info => ::tracing::info!("{}", $line),
            $crate::log_level::LogLevel::Warn => ::tracing::warn!("{}", $line),
            $crate::log_level::LogLevel::Error | $crate::log_level::LogLevel::Fatal => ::tracing::error!("{}", $line),
        }
    };
}
pub(crate) use trace_log;
