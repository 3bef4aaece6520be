//! Hot reload: a non-real-time thread polls the config file every 20 ms. A valid new
//! content goes to [`LiveConfig::file_changed`], which applies the live fields it changed
//! (the loop takes them at its next tick) or refuses it; anything else (an unreadable,
//! truncated, deleted or garbage file) is refused with one log line and counted, and the
//! running configuration stays active.
//!
//! `--set` overrides ([`Override`]) are applied again to every new content before it is
//! parsed, so an override beats the file for as long as the node runs: editing an
//! overridden key in the file changes nothing, and no reload drops an override (nor sees a
//! restart field "change" back to the file's value). A ROS 2 parameter set of an overridden
//! live key applies like any other set (last valid change wins, see [`crate::live`]); the
//! next file edit keeps it, since the file's overridden value does not change. The ROS
//! arguments (`--ros-args -r`, `-p`, `--params-file`) are applied after `--set` in the same
//! way ([`crate::ros_args`]).

use crate::config::{NodeConfig, Override};
use crate::live::LiveConfig;
use crate::ros_args::RosArgs;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// How often the file is checked.
pub const POLL: Duration = Duration::from_millis(20);

pub use crate::counters::ReloadCounters;

/// What one look at the file found.
#[derive(Debug, PartialEq)]
pub enum Outcome {
    /// Unchanged since the last look.
    Unchanged,
    /// A new content that parses and validates on its own.
    Read(Box<NodeConfig>),
    /// Unreadable or invalid, with the log line.
    Rejected(String),
}

/// Watches one file.
pub struct Watcher {
    path: PathBuf,
    overrides: Vec<Override>,
    ros: RosArgs,
    last_text: Option<String>,
}

impl Watcher {
    /// A watcher of `path`, whose content under `overrides` and the ROS arguments `ros` is
    /// in effect now; both are applied to every new content ([`crate::ros_args::configure`]).
    pub fn new(path: PathBuf, overrides: Vec<Override>, ros: RosArgs) -> Watcher {
        let last_text = std::fs::read_to_string(&path).ok();
        Watcher {
            path,
            overrides,
            ros,
            last_text,
        }
    }

    /// The file, as log lines name it.
    pub fn path(&self) -> String {
        self.path.display().to_string()
    }

    /// Looks once. The file is read and compared every time: its metadata (time stamp,
    /// size) can stay the same across an edit within the file system's time resolution.
    pub fn poll(&mut self) -> Outcome {
        let text = match std::fs::read_to_string(&self.path) {
            Ok(t) => t,
            Err(e) => {
                if self.last_text.take().is_none() {
                    return Outcome::Unchanged; // still missing or unreadable: said once
                }
                return Outcome::Rejected(format!(
                    "config {}: {e}; keeping the running configuration",
                    self.path.display()
                ));
            }
        };
        if self.last_text.as_deref() == Some(text.as_str()) {
            return Outcome::Unchanged;
        }
        let cfg = crate::ros_args::configure(&text, &self.overrides, &self.ros);
        self.last_text = Some(text);
        match cfg {
            Ok((c, _)) => Outcome::Read(Box::new(c)),
            Err(e) => Outcome::Rejected(format!(
                "config {} refused: {}; keeping the running configuration",
                self.path.display(),
                e.to_string().replace('\n', " ")
            )),
        }
    }
}

/// Runs the watcher until `stop`: every new content goes to `live`, which applies or
/// refuses it, logs and counts.
pub fn spawn(
    mut watcher: Watcher,
    live: Arc<Mutex<LiveConfig>>,
    stop: Arc<AtomicBool>,
) -> std::io::Result<std::thread::JoinHandle<()>> {
    std::thread::Builder::new()
        .name("helicoid-reload".into())
        .spawn(move || {
            while !stop.load(Ordering::Relaxed) {
                let outcome = watcher.poll();
                if outcome != Outcome::Unchanged {
                    // A poisoned lock means the ROS thread panicked mid-change; the node is
                    // stopping then, and nothing is applied any more.
                    if let Ok(mut l) = live.lock() {
                        match outcome {
                            Outcome::Read(cfg) => {
                                l.file_changed(&watcher.path(), *cfg);
                            }
                            Outcome::Rejected(line) => l.refused(line),
                            Outcome::Unchanged => {}
                        }
                    }
                }
                std::thread::sleep(POLL);
            }
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::DEFAULT_CONFIG;
    use crate::live::FileOutcome;

    #[test]
    fn file_edits_are_seen_and_bad_files_refused() {
        let dir = std::env::temp_dir().join(format!("helicoid-reload-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("node.yaml");
        std::fs::write(&path, DEFAULT_CONFIG).unwrap();
        let running = NodeConfig::from_yaml(DEFAULT_CONFIG).unwrap();
        let (live_in, mut live_out) =
            triple_buffer::triple_buffer(&crate::config::LiveUpdate::new(&running.live().unwrap()).unwrap());
        let counters = Arc::new(ReloadCounters::default());
        let mut live = LiveConfig::new(running, live_in, Arc::clone(&counters));
        let mut w = Watcher::new(path.clone(), vec![], RosArgs::default());
        assert_eq!(w.poll(), Outcome::Unchanged);

        // Same size, written at once: seen (the content is compared, not the metadata).
        std::fs::write(&path, DEFAULT_CONFIG.replace("mu: 0.6 ", "mu: 0.3 ")).unwrap();
        let Outcome::Read(cfg) = w.poll() else {
            panic!("not seen")
        };
        assert_eq!(
            live.file_changed(&w.path(), *cfg),
            FileOutcome::Applied(vec!["legs.defaults.mu".into()])
        );
        assert!((live_out.read().live().legs[0].mu - 0.3).abs() < 1e-12);
        assert_eq!(w.poll(), Outcome::Unchanged);

        std::fs::write(&path, DEFAULT_CONFIG.replace("rate_hz: 1000.0", "rate_hz: 500.0")).unwrap();
        let Outcome::Read(cfg) = w.poll() else {
            panic!("not seen")
        };
        assert!(matches!(live.file_changed(&w.path(), *cfg),
            FileOutcome::Refused(l) if l.contains("control.rate_hz changed and needs a restart")));

        std::fs::write(&path, &DEFAULT_CONFIG[..DEFAULT_CONFIG.len() / 3]).unwrap();
        assert!(matches!(w.poll(), Outcome::Rejected(_)), "truncated");
        std::fs::write(&path, "\u{0}\u{1}garbage: [[[").unwrap();
        assert!(matches!(w.poll(), Outcome::Rejected(_)), "garbage");
        std::fs::remove_file(&path).unwrap();
        assert!(
            matches!(w.poll(), Outcome::Rejected(l) if l.contains("keeping the running configuration")),
            "deleted"
        );
        assert_eq!(w.poll(), Outcome::Unchanged, "a missing file is reported once");
        std::fs::write(&path, DEFAULT_CONFIG.replace("normal_max: 150.0", "normal_max: 120.0")).unwrap();
        let Outcome::Read(cfg) = w.poll() else {
            panic!("not seen")
        };
        assert!(
            matches!(live.file_changed(&w.path(), *cfg), FileOutcome::Applied(_)),
            "recovers once the file is valid again"
        );
        assert_eq!(live_out.read().live().legs[0].normal_max, 120.0);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    fn scratch(name: &str) -> (PathBuf, PathBuf) {
        let dir = std::env::temp_dir().join(format!("helicoid-reload-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("node.yaml");
        (dir, path)
    }

    #[test]
    fn two_same_size_versions_written_at_once_are_both_seen() {
        let (dir, path) = scratch("same-size");
        let version = |mu: &str| DEFAULT_CONFIG.replace("mu: 0.6 ", &format!("mu: {mu} "));
        std::fs::write(&path, version("0.6")).unwrap();
        let mut w = Watcher::new(path.clone(), vec![], RosArgs::default());
        // Two writes back to back (well within a millisecond and the file system's time
        // stamp resolution), each of the same size, each followed by one look.
        for mu in ["0.3", "0.4", "0.3"] {
            std::fs::write(&path, version(mu)).unwrap();
            match w.poll() {
                Outcome::Read(cfg) => assert_eq!(cfg.legs.defaults.mu.to_string(), mu),
                other => panic!("mu {mu} not seen: {other:?}"),
            }
        }
        assert_eq!(w.poll(), Outcome::Unchanged);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn overrides_beat_the_file_and_survive_every_reload() {
        let (dir, path) = scratch("overrides");
        std::fs::write(&path, DEFAULT_CONFIG).unwrap();
        let overrides: Vec<Override> = ["legs.defaults.mu=0.2", "control.rate_hz=250", "ipc.prefix=t_"]
            .iter()
            .map(|a| a.parse().unwrap())
            .collect();
        let running = NodeConfig::load_with(&path, &overrides).unwrap();
        assert_eq!((running.legs.defaults.mu, running.control.rate_hz), (0.2, 250.0));
        let (live_in, mut live_out) =
            triple_buffer::triple_buffer(&crate::config::LiveUpdate::new(&running.live().unwrap()).unwrap());
        let mut live = LiveConfig::new(running, live_in, Arc::new(ReloadCounters::default()));
        let mut w = Watcher::new(path.clone(), overrides, RosArgs::default());

        // The file changes an overridden key and another one: only the other one changes;
        // the restart fields the overrides set (rate, prefix) do not "change" back.
        let edited = DEFAULT_CONFIG
            .replace("mu: 0.6 ", "mu: 0.9 ")
            .replace("time_budget_us: 500.0", "time_budget_us: 400.0");
        std::fs::write(&path, &edited).unwrap();
        let Outcome::Read(cfg) = w.poll() else {
            panic!("not seen")
        };
        assert_eq!(
            live.file_changed(&w.path(), *cfg),
            FileOutcome::Applied(vec!["allocator.time_budget_us".into()])
        );
        assert_eq!(live_out.read().live().legs[0].mu, 0.2);
        assert_eq!(live_out.read().live().allocator.time_budget_us, 400.0);
        assert_eq!(live.running().control.rate_hz, 250.0);
        assert_eq!(live.running().ipc.prefix.as_deref(), Some("t_"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
