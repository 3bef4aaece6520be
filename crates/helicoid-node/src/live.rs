//! The configuration in effect while the node runs, and the two ways it changes: an edit
//! of the YAML file (`helicoid-reload`) and a ROS 2 parameter set (`helicoid-ros`). Both go
//! through [`LiveConfig`], behind one mutex that only those two non-real-time threads take;
//! the loop receives each new [`LiveUpdate`] (the [`crate::config::Live`] values and the
//! allocator settings made ready for them here) through a wait-free single-slot buffer at
//! its next tick.
//!
//! Precedence: each change sets the fields it names, and the last valid change of a field
//! wins. A parameter set names its parameters; a file edit names the fields whose values
//! differ from the file's previous valid content, so editing `allocator.time_budget_us` in
//! the file keeps a `legs.defaults.mu` set through a parameter, and editing `mu` in the
//! file overrides it. The file's content is taken with the `--set` overrides applied, so a
//! file edit never changes an overridden field, while a parameter set still can (see
//! [`crate::reload`]). Either is refused as a whole when the configuration it gives is
//! invalid or needs a restart; both kinds are logged (tracing and `/rosout`, at most
//! [`LOG_LINES_PER_SECOND`] lines a second and then a summary) and counted in the same
//! [`ReloadCounters`].
//!
//! ```
//! use std::sync::Arc;
//! use helicoid_node::{config::{LiveUpdate, NodeConfig, DEFAULT_CONFIG}, live::LiveConfig, reload::ReloadCounters};
//! use ros2_client::parameters::{Parameter, ParameterValue};
//!
//! let cfg = NodeConfig::from_yaml(DEFAULT_CONFIG).unwrap();
//! let (live_in, mut live_out) = triple_buffer::triple_buffer(&LiveUpdate::new(&cfg.live().unwrap()).unwrap());
//! let counters = Arc::new(ReloadCounters::default());
//! let mut live = LiveConfig::new(cfg.clone(), live_in, Arc::clone(&counters));
//!
//! let mu = Parameter { name: "legs.defaults.mu".into(), value: ParameterValue::Double(0.3) };
//! live.set_parameters(&[mu]).unwrap();
//! assert_eq!(live_out.read().live().legs[0].mu, 0.3); // what the loop reads at its next tick
//!
//! // The file's own edit of another field keeps the parameter's value.
//! let edited = DEFAULT_CONFIG.replace("time_budget_us: 500.0", "time_budget_us: 400.0");
//! live.file_changed("hexapod.yaml", NodeConfig::from_yaml(&edited).unwrap());
//! assert_eq!(live_out.read().live().legs[0].mu, 0.3);
//! assert_eq!(live_out.read().live().allocator.time_budget_us, 400.0);
//! assert_eq!(counters.applied.load(std::sync::atomic::Ordering::Relaxed), 2);
//! ```

use std::collections::VecDeque;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::{Duration, Instant};

use ros2_client::parameters::Parameter;

use crate::config::{LiveUpdate, NodeConfig};
use crate::counters::ReloadCounters;
use crate::log_level::{trace_log, LogLevel};
use crate::params::{self, ParamError, Shown};

/// Log lines about configuration changes per second; further changes in the same second
/// are summed up in one line (a flood of parameter sets must not flood the log).
pub const LOG_LINES_PER_SECOND: u32 = 20;

/// Notices waiting for the ROS thread beyond this many are dropped (and counted).
pub const NOTICE_QUEUE: usize = 256;

/// Something the ROS thread publishes for [`LiveConfig`]: a `/rosout` line, or parameters
/// whose values changed (a `/parameter_events` message).
#[derive(Clone, Debug)]
pub enum Notice {
    /// A log line for `/rosout`.
    Log(LogLevel, String),
    /// Parameters with their new values.
    Changed(Vec<Parameter>),
}

/// What [`LiveConfig::file_changed`] did.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum FileOutcome {
    /// The fields it changed were applied (possibly none).
    Applied(Vec<String>),
    /// Refused, with the log line.
    Refused(String),
}

struct LogLimiter {
    window_start: Instant,
    lines: u32,
    suppressed_applied: u64,
    suppressed_refused: u64,
}

/// The running configuration and its one way to change. Not for the real-time thread (it
/// allocates and logs); see the module documentation.
pub struct LiveConfig {
    running: NodeConfig,
    file: NodeConfig,
    live_in: triple_buffer::Input<LiveUpdate>,
    counters: Arc<ReloadCounters>,
    notices: VecDeque<Notice>,
    notices_dropped: u64,
    limiter: LogLimiter,
}

impl LiveConfig {
    /// `running` is in effect now (the loop started with its [`NodeConfig::live`]); new
    /// live parameters go to `live_in`; outcomes are counted in `counters`.
    pub fn new(
        running: NodeConfig,
        live_in: triple_buffer::Input<LiveUpdate>,
        counters: Arc<ReloadCounters>,
    ) -> LiveConfig {
        LiveConfig {
            file: running.clone(),
            running,
            live_in,
            counters,
            notices: VecDeque::new(),
            notices_dropped: 0,
            limiter: LogLimiter {
                window_start: Instant::now(),
                lines: 0,
                suppressed_applied: 0,
                suppressed_refused: 0,
            },
        }
    }

    /// The configuration in effect.
    pub fn running(&self) -> &NodeConfig {
        &self.running
    }

    /// Applies a parameter request (all or nothing): on success the loop takes the new
    /// values at its next tick. Refused requests change nothing.
    pub fn set_parameters(&mut self, sets: &[Parameter]) -> Result<(), ParamError> {
        match params::apply(&self.running, sets) {
            Ok(new) => {
                let line = format!(
                    "parameters set: {}",
                    sets.iter()
                        .map(|p| format!("{} = {}", p.name, Shown(&p.value)))
                        .collect::<Vec<_>>()
                        .join(", ")
                );
                self.commit(new, sets.to_vec(), line);
                Ok(())
            }
            Err(e) => {
                self.refused(format!("parameter set refused: {e}"));
                Err(e)
            }
        }
    }

    /// Takes a new valid content of the YAML file `path`: the fields whose values differ from
    /// the file's previous valid content are applied to the running configuration, as a
    /// parameter set of them would be. Refused (and counted) when a restart-only field
    /// differs from the running one or the result is invalid.
    pub fn file_changed(&mut self, path: &str, file_cfg: NodeConfig) -> FileOutcome {
        if let Some(field) = file_cfg.restart_fields_differ(&self.running) {
            let line = format!(
                "config {path} refused: {field} changed and needs a restart; keeping the running configuration"
            );
            self.refused(line.clone());
            return FileOutcome::Refused(line);
        }
        let changes = params::diff(&self.file, &file_cfg);
        match params::apply(&self.running, &changes) {
            Ok(new) => {
                let names: Vec<String> = changes.iter().map(|p| p.name.clone()).collect();
                let line = if changes.is_empty() {
                    format!("config {path} reloaded: no live value changed")
                } else {
                    format!(
                        "config {path} reloaded: {}",
                        changes
                            .iter()
                            .map(|p| format!("{} = {}", p.name, Shown(&p.value)))
                            .collect::<Vec<_>>()
                            .join(", ")
                    )
                };
                self.file = file_cfg;
                self.commit(new, changes, line);
                FileOutcome::Applied(names)
            }
            Err(e) => {
                let reason = match e {
                    ParamError::Invalid { source, .. } => source.to_string(),
                    other => other.to_string(),
                };
                let line = format!("config {path} refused: {reason}; keeping the running configuration");
                self.refused(line.clone());
                FileOutcome::Refused(line)
            }
        }
    }

    /// Counts and logs a refusal found before a configuration could be built (the file
    /// could not be read or parsed).
    pub fn refused(&mut self, line: String) {
        self.counters.rejected.fetch_add(1, Ordering::Relaxed);
        self.log(LogLevel::Warn, line, false);
    }

    fn commit(&mut self, new: NodeConfig, changed: Vec<Parameter>, line: String) {
        // Built here, off the real-time thread: the loop only swaps the allocator's
        // settings in. What the slot held before (the settings the loop swapped out) is
        // dropped here too.
        let update = match new
            .live()
            .map_err(|e| e.to_string())
            .and_then(|l| LiveUpdate::new(&l).map_err(|e| e.to_string()))
        {
            Ok(u) => u,
            Err(e) => {
                // Validated above; a failure here is a bug, refused rather than applied.
                self.refused(format!("configuration change refused: {e}"));
                return;
            }
        };
        self.live_in.write(update);
        self.running = new;
        self.counters.applied.fetch_add(1, Ordering::Relaxed);
        if !changed.is_empty() {
            self.push(Notice::Changed(changed));
        }
        self.log(LogLevel::Info, line, true);
    }

    fn push(&mut self, n: Notice) {
        if self.notices.len() >= NOTICE_QUEUE {
            self.notices.pop_front();
            self.notices_dropped += 1;
        }
        self.notices.push_back(n);
    }

    fn log(&mut self, level: LogLevel, line: String, applied: bool) {
        self.flush_summary(Instant::now());
        let l = &mut self.limiter;
        if l.lines >= LOG_LINES_PER_SECOND {
            if applied {
                l.suppressed_applied += 1;
            } else {
                l.suppressed_refused += 1;
            }
            return;
        }
        l.lines += 1;
        trace_log!(level, line);
        self.push(Notice::Log(level, line));
    }

    /// Ends the current one-second log window when it is over, writing the summary of the
    /// changes it did not log one by one.
    fn flush_summary(&mut self, now: Instant) {
        let l = &mut self.limiter;
        if now.duration_since(l.window_start) < Duration::from_secs(1) {
            return;
        }
        let (a, r) = (l.suppressed_applied, l.suppressed_refused);
        l.window_start = now;
        l.lines = 0;
        l.suppressed_applied = 0;
        l.suppressed_refused = 0;
        if a + r > 0 {
            let line = format!(
                "{} more configuration changes in the last second not logged one by one: {a} applied, {r} refused",
                a + r
            );
            trace_log!(LogLevel::Warn, line);
            self.push(Notice::Log(LogLevel::Warn, line));
        }
    }

    /// The notices queued since the last call, oldest first, and how many were dropped
    /// because the queue was full. Also ends a finished log window.
    pub fn take_notices(&mut self) -> (Vec<Notice>, u64) {
        self.flush_summary(Instant::now());
        let dropped = std::mem::take(&mut self.notices_dropped);
        (self.notices.drain(..).collect(), dropped)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::DEFAULT_CONFIG;
    use ros2_client::parameters::ParameterValue;

    fn setup() -> (LiveConfig, triple_buffer::Output<LiveUpdate>, Arc<ReloadCounters>) {
        let cfg = NodeConfig::from_yaml(DEFAULT_CONFIG).unwrap();
        let (live_in, live_out) = triple_buffer::triple_buffer(&LiveUpdate::new(&cfg.live().unwrap()).unwrap());
        let counters = Arc::new(ReloadCounters::default());
        (LiveConfig::new(cfg, live_in, Arc::clone(&counters)), live_out, counters)
    }

    fn mu(v: f64) -> Parameter {
        Parameter {
            name: "legs.defaults.mu".into(),
            value: ParameterValue::Double(v),
        }
    }

    #[test]
    fn the_last_valid_change_of_a_field_wins() {
        let (mut live, mut out, counters) = setup();
        live.set_parameters(&[mu(0.3)]).unwrap();
        // The file sets mu itself: it wins over the parameter.
        let text = DEFAULT_CONFIG.replace("mu: 0.6 ", "mu: 0.5 ");
        assert_eq!(
            live.file_changed("f", NodeConfig::from_yaml(&text).unwrap()),
            FileOutcome::Applied(vec!["legs.defaults.mu".into()])
        );
        assert_eq!(out.read().live().legs[0].mu, 0.5);
        // Then a parameter again.
        live.set_parameters(&[mu(0.4)]).unwrap();
        assert_eq!(out.read().live().legs[0].mu, 0.4);
        // A file edit of nothing live changes nothing.
        let text2 = format!("{text}\n# a comment\n");
        assert_eq!(
            live.file_changed("f", NodeConfig::from_yaml(&text2).unwrap()),
            FileOutcome::Applied(vec![])
        );
        assert_eq!(out.read().live().legs[0].mu, 0.4);
        assert_eq!(counters.applied.load(Ordering::Relaxed), 4);
        assert_eq!(counters.rejected.load(Ordering::Relaxed), 0);
        let (notices, dropped) = live.take_notices();
        assert_eq!(dropped, 0);
        let changed: Vec<_> = notices
            .iter()
            .filter_map(|n| match n {
                Notice::Changed(p) => Some(p[0].value.clone()),
                _ => None,
            })
            .collect();
        assert_eq!(changed, [0.3, 0.5, 0.4].map(ParameterValue::Double));
    }

    #[test]
    fn refusals_are_counted_and_change_nothing() {
        let (mut live, mut out, counters) = setup();
        assert!(live.set_parameters(&[mu(-1.0)]).is_err());
        let restart = DEFAULT_CONFIG.replace("rate_hz: 1000.0", "rate_hz: 500.0");
        assert!(matches!(
            live.file_changed("f", NodeConfig::from_yaml(&restart).unwrap()),
            FileOutcome::Refused(l) if l.contains("control.rate_hz changed and needs a restart")
        ));
        // A parameter set first, then a file edit that the set makes invalid.
        let both = [Parameter {
            name: "legs.defaults.normal_min".into(),
            value: ParameterValue::Double(100.0),
        }];
        live.set_parameters(&both).unwrap();
        let text = DEFAULT_CONFIG.replace("normal_max: 150.0", "normal_max: 50.0");
        assert!(matches!(
            live.file_changed("f", NodeConfig::from_yaml(&text).unwrap()),
            FileOutcome::Refused(l) if l.contains("normal_min = 100 N is greater than normal_max = 50 N")
        ));
        assert_eq!(out.read().live().legs[0].normal_max, 150.0);
        assert_eq!(counters.rejected.load(Ordering::Relaxed), 3);
        assert_eq!(counters.applied.load(Ordering::Relaxed), 1);
    }

    #[test]
    fn a_flood_is_logged_in_summary() {
        let (mut live, _out, counters) = setup();
        for k in 0..200 {
            let _ = live.set_parameters(&[mu(if k % 2 == 0 { 0.5 } else { -1.0 })]);
        }
        assert_eq!(counters.applied.load(Ordering::Relaxed), 100);
        assert_eq!(counters.rejected.load(Ordering::Relaxed), 100);
        let (notices, _) = live.take_notices();
        let logs = notices.iter().filter(|n| matches!(n, Notice::Log(..))).count();
        assert_eq!(logs, LOG_LINES_PER_SECOND as usize);
        assert_eq!(notices.iter().filter(|n| matches!(n, Notice::Changed(_))).count(), 100);
        live.limiter.window_start -= Duration::from_secs(2);
        let (notices, _) = live.take_notices();
        assert!(
            matches!(&notices[..], [Notice::Log(LogLevel::Warn, l)] if l.starts_with("180 more configuration changes")),
            "{notices:?}"
        );
    }
}
