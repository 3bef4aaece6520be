//! The node's setup and run errors ([`NodeError`]): every failure keeps its source.
//!
//! ```
//! use helicoid_node::error::NodeError;
//! let e = NodeError::Spawn { thread: "helicoid-rt", source: std::io::Error::other("no threads") };
//! assert_eq!(e.to_string(), "cannot start the helicoid-rt thread");
//! assert!(std::error::Error::source(&e).is_some());
//! ```

use crate::config::ConfigError;
use std::path::PathBuf;

/// Setup failures of the node.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// The configuration.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The allocator.
    #[error(transparent)]
    Allocator(#[from] helicoid_qp::SetupError),
    /// iceoryx2.
    #[error("iceoryx2: {0}")]
    Ipc(#[from] helicoid_ipc::IpcError),
    /// ROS 2.
    #[error("ros: {0}")]
    Ros(#[from] crate::ros::RosError),
    /// A thread could not be started.
    #[error("cannot start the {thread} thread")]
    Spawn {
        /// The thread's name.
        thread: &'static str,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A thread panicked (a bug).
    #[error("the {0} thread panicked")]
    Panicked(&'static str),
    /// The latency trace (`RunOptions::trace_path`) could not be written.
    #[error("cannot write the trace {}", path.display())]
    Trace {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
}
