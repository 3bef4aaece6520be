//! Hot reload: a non-real-time thread polls the config file every 20 ms. A valid
//! change that touches only live fields is handed to the loop through a wait-free
//! single-slot buffer and takes effect at the next tick; anything else (an invalid,
//! truncated, deleted or garbage file, or a change that needs a restart) is refused
//! with one log line and counted, and the previous configuration stays active.

use crate::config::{Live, NodeConfig};
use crate::ros::{LogLevel, RosLogger};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, SystemTime};

/// How often the file is checked.
pub const POLL: Duration = Duration::from_millis(20);

/// Reload counters shared with the loop (for the statistics).
#[derive(Debug, Default)]
pub struct ReloadCounters {
    /// Reloads handed to the loop.
    pub applied: AtomicU64,
    /// Reloads refused.
    pub rejected: AtomicU64,
}

/// What one look at the file found.
#[derive(Debug, PartialEq)]
pub enum Outcome {
    /// Unchanged since the last look.
    Unchanged,
    /// A valid live change, handed over.
    Applied,
    /// Refused, with the log line.
    Rejected(String),
}

/// Watches one file against the configuration the node started with.
pub struct Watcher {
    path: PathBuf,
    running: NodeConfig,
    last_seen: Option<(SystemTime, u64, u64)>,
    last_text_hash: u64,
}

fn hash(text: &str) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    text.hash(&mut h);
    h.finish()
}

impl Watcher {
    /// A watcher of `path`, whose content is `running` now.
    pub fn new(path: PathBuf, running: NodeConfig) -> Watcher {
        let last_seen = Self::stat(&path);
        let last_text_hash = std::fs::read_to_string(&path).map(|t| hash(&t)).unwrap_or(0);
        Watcher {
            path,
            running,
            last_seen,
            last_text_hash,
        }
    }

    fn stat(path: &PathBuf) -> Option<(SystemTime, u64, u64)> {
        use std::os::unix::fs::MetadataExt;
        let m = std::fs::metadata(path).ok()?;
        Some((m.modified().ok()?, m.len(), m.ino()))
    }

    /// Looks once; on a valid live change returns it.
    pub fn poll(&mut self) -> (Outcome, Option<Live>) {
        let seen = Self::stat(&self.path);
        if seen == self.last_seen {
            return (Outcome::Unchanged, None);
        }
        self.last_seen = seen;
        let text = match std::fs::read_to_string(&self.path) {
            Ok(t) => t,
            Err(e) => {
                return (
                    Outcome::Rejected(format!(
                        "config {}: {e}; keeping the running configuration",
                        self.path.display()
                    )),
                    None,
                )
            }
        };
        let h = hash(&text);
        if h == self.last_text_hash {
            return (Outcome::Unchanged, None);
        }
        self.last_text_hash = h;
        let reject = |msg: String| {
            (
                Outcome::Rejected(format!(
                    "config {} refused: {msg}; keeping the running configuration",
                    self.path.display()
                )),
                None,
            )
        };
        let cfg = match NodeConfig::from_yaml(&text) {
            Ok(c) => c,
            Err(e) => return reject(e.to_string().replace('\n', " ")),
        };
        if let Some(field) = cfg.restart_fields_differ(&self.running) {
            return reject(format!("{field} changed and needs a restart"));
        }
        match cfg.live() {
            Ok(live) => (Outcome::Applied, Some(live)),
            Err(e) => reject(e.to_string()),
        }
    }
}

/// Runs the watcher until `stop`: valid live changes go to `live_in`, every outcome
/// is logged with tracing and to `/rosout` through `rosout`, and counted in `counters`.
pub fn spawn(
    mut watcher: Watcher,
    mut live_in: triple_buffer::Input<Live>,
    counters: Arc<ReloadCounters>,
    rosout: Option<RosLogger>,
    stop: Arc<AtomicBool>,
) -> std::io::Result<std::thread::JoinHandle<()>> {
    std::thread::Builder::new()
        .name("helicoid-reload".into())
        .spawn(move || {
            while !stop.load(Ordering::Relaxed) {
                match watcher.poll() {
                    (Outcome::Applied, Some(live)) => {
                        live_in.write(live);
                        counters.applied.fetch_add(1, Ordering::Relaxed);
                        let line = format!("config {} reloaded: live parameters updated", watcher.path.display());
                        tracing::info!("{line}");
                        if let Some(l) = &rosout {
                            l.log(LogLevel::Info, line);
                        }
                    }
                    (Outcome::Rejected(line), _) => {
                        counters.rejected.fetch_add(1, Ordering::Relaxed);
                        tracing::warn!("{line}");
                        if let Some(l) = &rosout {
                            l.log(LogLevel::Warn, line);
                        }
                    }
                    _ => {}
                }
                std::thread::sleep(POLL);
            }
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::DEFAULT_CONFIG;

    fn write(path: &PathBuf, text: &str) {
        // Ensure a new mtime/size even within the file system's time resolution.
        std::thread::sleep(Duration::from_millis(15));
        std::fs::write(path, text).unwrap();
    }

    #[test]
    fn live_changes_apply_and_others_are_refused() {
        let dir = std::env::temp_dir().join(format!("helicoid-reload-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("node.yaml");
        std::fs::write(&path, DEFAULT_CONFIG).unwrap();
        let running = NodeConfig::from_yaml(DEFAULT_CONFIG).unwrap();
        let mut w = Watcher::new(path.clone(), running);
        assert_eq!(w.poll().0, Outcome::Unchanged);

        write(&path, &DEFAULT_CONFIG.replace("mu: 0.6 ", "mu: 0.3 "));
        let (o, live) = w.poll();
        assert_eq!(o, Outcome::Applied);
        assert!((live.unwrap().legs[0].mu - 0.3).abs() < 1e-12);

        write(&path, &DEFAULT_CONFIG.replace("rate_hz: 1000.0", "rate_hz: 500.0"));
        let (o, live) = w.poll();
        assert!(
            matches!(&o, Outcome::Rejected(l) if l.contains("control.rate_hz changed and needs a restart")),
            "{o:?}"
        );
        assert!(live.is_none());

        write(&path, &DEFAULT_CONFIG[..DEFAULT_CONFIG.len() / 3]);
        assert!(matches!(w.poll().0, Outcome::Rejected(_)), "truncated");
        write(&path, "\u{0}\u{1}garbage: [[[");
        assert!(matches!(w.poll().0, Outcome::Rejected(_)), "garbage");
        std::fs::remove_file(&path).unwrap();
        assert!(
            matches!(w.poll().0, Outcome::Rejected(l) if l.contains("keeping the running configuration")),
            "deleted"
        );
        write(&path, &DEFAULT_CONFIG.replace("normal_max: 150.0", "normal_max: 120.0"));
        assert_eq!(w.poll().0, Outcome::Applied, "recovers once the file is valid again");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
