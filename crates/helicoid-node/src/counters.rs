//! The counters of configuration changes, shared by [`crate::live`] (which counts),
//! [`crate::reload`] and the loop's statistics (which read them).

use std::sync::atomic::AtomicU64;

/// Counters of configuration changes (file edits and parameter sets), shared with the loop
/// (for the statistics).
#[derive(Debug, Default)]
pub struct ReloadCounters {
    /// Changes handed to the loop.
    pub applied: AtomicU64,
    /// Changes refused.
    pub rejected: AtomicU64,
}
