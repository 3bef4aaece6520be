//! Removal of the stale resources that dead iceoryx2 nodes leave behind.
//!
//! A process that dies without running its destructors (SIGKILL, a crash, power loss of a
//! container) leaves its iceoryx2 nodes behind: the node's files under `/tmp/iceoryx2/nodes/`,
//! the shared-memory data segment and connections of each of its ports under `/dev/shm/`, and
//! its ports stay registered in the services it had open, where they count against
//! `max_publishers` / `max_subscribers` and keep the service alive. iceoryx2 0.10 notices that
//! a node is dead (its monitor token, a file lock, is no longer held) and removes the stale
//! resources only when some process creates or drops a node or opens a service
//! (`Config::global.node.cleanup_dead_nodes_on_creation` / `..._on_destruction`,
//! `global.service.cleanup_dead_nodes_on_open`). A long-running process that creates nothing
//! after its start-up — the force-allocation node — would otherwise keep a dead publisher's
//! resources mapped for as long as it runs when that publisher never comes back.
//!
//! [`remove_dead_nodes`] does the same sweep on demand. It is **not real-time**: it lists a
//! directory, reads files, takes file locks and removes files and shared memory. Call it from a
//! housekeeping thread (the node runs it once a second), never from a control loop. The ports of
//! live processes notice the removal at their next `send` / `receive` (iceoryx2's connection
//! update, which happens anyway whenever a peer comes or goes).

use core::fmt;

use iceoryx2::node::{NodeCleanupFailure, NodeListFailure, NodeState, NodeView};
use iceoryx2::prelude::*;

use crate::client::{config_with_prefix, IpcError, IpcService};

/// One dead node whose resources a sweep removed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DeadNode {
    /// The node's name (helicoid's clients name theirs, e.g. `helicoid-py-contact-state-pub`;
    /// empty when the node had no name or its details could not be read).
    pub name: String,
    /// Process id of the process that owned the node (0 when unknown).
    pub pid: i32,
    /// iceoryx2's unique node id (hexadecimal, as iceoryx2 prints it).
    pub id: String,
}

impl fmt::Display for DeadNode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = if self.name.is_empty() { "(unnamed)" } else { &self.name };
        write!(f, "{name} (pid {}, node {})", self.pid, self.id)
    }
}

/// What one [`remove_dead_nodes`] sweep found.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct SweepReport {
    /// Nodes whose process is alive (this process's own nodes included).
    pub alive: usize,
    /// Dead nodes whose stale resources this sweep removed.
    pub removed: Vec<DeadNode>,
    /// Dead nodes another process or thread was cleaning up at the same time, or had just
    /// finished with (nothing left to do for this sweep).
    pub cleaned_elsewhere: usize,
    /// Dead nodes whose resources could not be removed (permissions, another iceoryx2 version,
    /// an internal error of iceoryx2); the next sweep tries again.
    pub failed: usize,
    /// Nodes whose state could not be determined (no permission to read them, or a node
    /// half-created or half-removed at this very moment); left alone.
    pub unknown: usize,
}

impl SweepReport {
    /// Whether the sweep removed anything or failed to: worth a log line.
    pub fn is_noteworthy(&self) -> bool {
        !self.removed.is_empty() || self.failed > 0
    }
}

/// Why a sweep could not run at all.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The prefix is not a valid file name.
    #[error(transparent)]
    Prefix(#[from] IpcError),
    /// iceoryx2 could not list the nodes (e.g. no access to its node directory).
    #[error("cannot list the iceoryx2 nodes: {0}")]
    List(#[from] NodeListFailure),
}

/// Finds every dead iceoryx2 node under the iceoryx2 global prefix `prefix` (`None`: the prefix
/// of the iceoryx2 global config, `"iox2_"` by default, as [`ServiceConfig::prefix`](
/// crate::ServiceConfig::prefix)) and removes its stale resources: its registration in every
/// service (its publishers and subscribers stop counting against the service limits, and a
/// service only it had open is removed), its ports' shared memory and its node files.
///
/// Nodes of live processes are never touched; a node is dead when the process that created it
/// no longer holds its monitor lock, which the kernel releases when the process ends in any way.
/// Works for nodes of any iceoryx2 0.10 program on the same prefix (Rust `ipc` or
/// `ipc_threadsafe`, Python, C, C++).
///
/// Not real-time (see the [module docs](self)): file-system work, milliseconds on a loaded
/// machine. Safe to call concurrently with other processes doing the same: iceoryx2 lets only
/// one of them clean a given node, the others see it in [`SweepReport::cleaned_elsewhere`].
pub fn remove_dead_nodes(prefix: Option<&str>) -> Result<SweepReport, SweepError> {
    let config = config_with_prefix(prefix)?;
    let mut report = SweepReport::default();
    Node::<IpcService>::list(&config, |state| {
        match state {
            NodeState::Alive(_) => report.alive += 1,
            NodeState::Dead(view) => {
                let (name, pid) = match view.details() {
                    Some(d) => (d.name().as_str().to_owned(), d.process_id().value()),
                    None => (String::new(), 0),
                };
                let dead = DeadNode {
                    name,
                    pid,
                    id: view.id().to_string(),
                };
                match view.try_remove_stale_resources() {
                    Ok(()) => report.removed.push(dead),
                    Err(
                        NodeCleanupFailure::ResourcesAlreadyCleanedUp
                        | NodeCleanupFailure::AnotherInstanceIsCleaningUpTheNode,
                    ) => report.cleaned_elsewhere += 1,
                    Err(_) => report.failed += 1,
                }
            }
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => report.unknown += 1,
        }
        CallbackProgression::Continue
    })?;
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tests::TestPrefix;
    use crate::{ContactState, ContactStatePublisher, ContactStateSubscriber, ServiceConfig};
    use std::io::{BufRead, BufReader};
    use std::process::{Command, Stdio};
    use std::time::{Duration, Instant};

    /// Set in the environment of the child process [`dead_publisher`] starts: the prefix.
    const CHILD_PREFIX: &str = "HELICOID_IPC_TEST_CHILD_PREFIX";
    /// What the child prints once it publishes.
    const READY: &str = "helicoid-ipc-child-ready";

    /// Not a test of its own, hence ignored in a normal run: [`dead_publisher`] runs it in a
    /// child process (this same test binary, `--ignored`) with [`CHILD_PREFIX`] set; it
    /// creates a contact-state publisher, publishes one sample, prints [`READY`] and waits to
    /// be killed.
    #[test]
    #[ignore = "the child process of dead_publisher, started by it"]
    fn child_process_publisher() {
        let prefix = std::env::var(CHILD_PREFIX).expect("run by dead_publisher, which sets the prefix");
        let publisher = ContactStatePublisher::new(&ServiceConfig::contact_state().prefix(prefix)).unwrap();
        let mut s = ContactState::standing_hexapod(4.4);
        s.sequence = 1;
        publisher.publish(&s).unwrap();
        println!("{READY}");
        std::thread::sleep(Duration::from_secs(60));
    }

    /// Starts [`child_process_publisher`] in a child process on `prefix`, waits until it is
    /// publishing and kills it with SIGKILL: its node is dead, its resources are left behind.
    fn dead_publisher(prefix: &str) {
        let mut child = Command::new(std::env::current_exe().unwrap())
            .args([
                "--exact",
                "--ignored",
                "cleanup::tests::child_process_publisher",
                "--nocapture",
                "--test-threads=1",
            ])
            .env(CHILD_PREFIX, prefix)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let out = BufReader::new(child.stdout.take().unwrap());
        let ready = out.lines().map_while(Result::ok).any(|l| l.contains(READY)); // libtest may print on the same line
        child.kill().unwrap(); // SIGKILL: no destructor runs
        child.wait().unwrap();
        assert!(ready, "the child publisher did not start");
    }

    fn node_files(prefix: &str) -> Vec<String> {
        let mut found = Vec::new();
        let mut walk = vec![std::path::PathBuf::from("/tmp/iceoryx2"), "/dev/shm".into()];
        while let Some(dir) = walk.pop() {
            let Ok(entries) = std::fs::read_dir(&dir) else { continue };
            for e in entries.flatten() {
                let p = e.path();
                if p.is_dir() {
                    walk.push(p);
                } else if e.file_name().to_string_lossy().starts_with(prefix) {
                    found.push(p.display().to_string());
                }
            }
        }
        found.sort();
        found
    }

    #[test]
    fn a_dead_publisher_is_removed_and_live_nodes_are_kept() {
        let prefix = TestPrefix::new("sweep");
        let cfg = ServiceConfig::contact_state().prefix(prefix.0.clone());
        // Our own subscriber, alive throughout: created before the child dies, so that no node
        // creation of ours cleans up the dead node before the sweep does.
        let mut sub = ContactStateSubscriber::new(&cfg).unwrap();
        let files_alone = node_files(&prefix.0);
        dead_publisher(&prefix.0);
        assert_eq!(sub.publisher_count(), 1, "the dead publisher still counts");
        assert!(
            node_files(&prefix.0).len() > files_alone.len(),
            "the dead node left files"
        );

        let report = remove_dead_nodes(Some(&prefix.0)).unwrap();
        assert_eq!(report.removed.len(), 1, "{report:?}");
        assert_eq!(report.removed[0].name, "helicoid-contact-state-pub");
        assert!(report.removed[0].pid > 0);
        assert_eq!(report.alive, 1, "our own subscriber node: {report:?}");
        assert_eq!((report.failed, report.unknown), (0, 0), "{report:?}");
        assert!(report.is_noteworthy());
        assert_eq!(sub.publisher_count(), 0, "the dead publisher no longer counts");
        // Its files are gone, ours are still there; the subscriber still works.
        let deadline = Instant::now() + Duration::from_secs(5);
        while node_files(&prefix.0) != files_alone && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(10));
        }
        assert_eq!(node_files(&prefix.0), files_alone);
        let _ = sub.latest().unwrap();

        // Nothing left to do: the next sweep removes nothing.
        let again = remove_dead_nodes(Some(&prefix.0)).unwrap();
        assert!(again.removed.is_empty() && !again.is_noteworthy(), "{again:?}");
        assert_eq!(again.alive, 1);

        // The service takes its full max_publishers (2) of new publishers.
        let p1 = ContactStatePublisher::new(&cfg).unwrap();
        let p2 = ContactStatePublisher::new(&cfg).unwrap();
        assert_eq!(sub.publisher_count(), 2);
        drop((p1, p2, sub));
    }

    #[test]
    fn a_prefix_without_nodes_and_a_bad_prefix() {
        let prefix = TestPrefix::new("empty");
        let report = remove_dead_nodes(Some(&prefix.0)).unwrap();
        assert_eq!(report, SweepReport::default());
        assert!(matches!(
            remove_dead_nodes(Some("bad/prefix")),
            Err(SweepError::Prefix(IpcError::InvalidPrefix { .. }))
        ));
    }
}
