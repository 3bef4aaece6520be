//! Service settings shared by every opener of a helicoid service.
//!
//! iceoryx2 checks, when a process *opens* an existing service, that every setting the opener
//! asks for explicitly is supported by the service as it was created (e.g. an opener asking for
//! a larger subscriber buffer than the creator made fails with
//! `DoesNotSupportRequestedMinBufferSize`). Whoever comes first creates the service, so every
//! program — Rust through this crate, Python through `python/helicoid_ipc` — asks for exactly
//! the values below. Change them only together with `python/helicoid_ipc/contact_state.py`.

/// Default iceoryx2 service name of the [`ContactState`](crate::ContactState) input.
pub const DEFAULT_CONTACT_STATE_SERVICE: &str = "helicoid/contact_state";
/// Default iceoryx2 service name of the [`ContactStateV2`](crate::ContactStateV2) input (payload
/// version 2, its own service beside the version-1 one).
pub const DEFAULT_CONTACT_STATE_V2_SERVICE: &str = "helicoid/contact_state_v2";
/// Default iceoryx2 service name of the [`ForceSetpoints`](crate::ForceSetpoints) output.
pub const DEFAULT_FOOT_FORCES_SERVICE: &str = "helicoid/foot_forces";

/// Samples a late-joining subscriber receives from the publisher's history (1: the latest).
pub const DEFAULT_HISTORY_SIZE: usize = 1;
/// Samples buffered per subscriber before the oldest is overwritten (safe overflow).
pub const DEFAULT_SUBSCRIBER_MAX_BUFFER_SIZE: usize = 4;
/// Publishers per service (e.g. the estimator plus a test tool).
pub const DEFAULT_MAX_PUBLISHERS: usize = 2;
/// Subscribers per service.
pub const DEFAULT_MAX_SUBSCRIBERS: usize = 8;

/// Fixed, not configurable: a full subscriber buffer overwrites its oldest sample instead of
/// blocking or failing the publisher. The real-time reader only wants the newest sample anyway.
pub const ENABLE_SAFE_OVERFLOW: bool = true;
/// Fixed: samples a subscriber may hold at once (the client copies out and releases at once).
pub const SUBSCRIBER_MAX_BORROWED_SAMPLES: usize = 2;
/// Fixed: iceoryx2 nodes (one per client object) that may have the service open at once.
pub const MAX_NODES: usize = 20;

/// Settings of one publish-subscribe service and of the iceoryx2 node behind a client object.
///
/// `Default` is [`ServiceConfig::contact_state`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServiceConfig {
    /// iceoryx2 service name, e.g. [`DEFAULT_CONTACT_STATE_SERVICE`].
    pub service_name: String,
    /// iceoryx2 global prefix (`config.global.prefix`, default `"iox2_"`) of every file and
    /// shared-memory object. Processes see each other only with the same prefix, so a unique
    /// prefix isolates a test from everything else on the machine. `None` keeps the prefix of
    /// the iceoryx2 global config (the config file, else `"iox2_"`). Must be a valid file name.
    pub prefix: Option<String>,
    /// See [`DEFAULT_HISTORY_SIZE`].
    pub history_size: usize,
    /// See [`DEFAULT_SUBSCRIBER_MAX_BUFFER_SIZE`].
    pub subscriber_max_buffer_size: usize,
    /// See [`DEFAULT_MAX_PUBLISHERS`].
    pub max_publishers: usize,
    /// See [`DEFAULT_MAX_SUBSCRIBERS`].
    pub max_subscribers: usize,
    /// Whether the client's iceoryx2 node installs its SIGINT/SIGTERM handler (iceoryx2's
    /// `SignalHandlingMode::HandleTerminationRequests`). Default `false`
    /// (`SignalHandlingMode::Disabled`): with the handler installed, Ctrl-C no longer ends the
    /// process but only makes `Node::wait` (the clients' `wait`) report it, which a program
    /// that never calls it would silently ignore. Not a service setting: it need not match
    /// between processes.
    pub handle_signals: bool,
}

impl ServiceConfig {
    /// Settings of the contact-state input service.
    pub fn contact_state() -> Self {
        Self::with_name(DEFAULT_CONTACT_STATE_SERVICE)
    }

    /// Settings of the version-2 contact-state input service.
    pub fn contact_state_v2() -> Self {
        Self::with_name(DEFAULT_CONTACT_STATE_V2_SERVICE)
    }

    /// Settings of the foot-force output service.
    pub fn foot_forces() -> Self {
        Self::with_name(DEFAULT_FOOT_FORCES_SERVICE)
    }

    fn with_name(name: &str) -> Self {
        Self {
            service_name: name.to_owned(),
            prefix: None,
            history_size: DEFAULT_HISTORY_SIZE,
            subscriber_max_buffer_size: DEFAULT_SUBSCRIBER_MAX_BUFFER_SIZE,
            max_publishers: DEFAULT_MAX_PUBLISHERS,
            max_subscribers: DEFAULT_MAX_SUBSCRIBERS,
            handle_signals: false,
        }
    }

    /// Builder: sets the iceoryx2 global prefix.
    pub fn prefix(mut self, prefix: impl Into<String>) -> Self {
        self.prefix = Some(prefix.into());
        self
    }

    /// Builder: sets the service name.
    pub fn service_name(mut self, name: impl Into<String>) -> Self {
        self.service_name = name.into();
        self
    }

    /// Builder: sets [`ServiceConfig::handle_signals`].
    pub fn handle_signals(mut self, on: bool) -> Self {
        self.handle_signals = on;
        self
    }
}

impl Default for ServiceConfig {
    fn default() -> Self {
        Self::contact_state()
    }
}

/// Removes the persistent 16-byte node-counter segment that iceoryx2 leaves in
/// `/dev/shm` for every prefix it has seen (tests with a unique prefix use this to
/// leave nothing behind).
///
/// # Safety
/// No process may still use `prefix`: every node, service and port of it, in this
/// and in every other process, must be gone.
pub unsafe fn remove_prefix_segment(prefix: &str) {
    let mut config = crate::iceoryx2_config().0.clone();
    use iceoryx2::prelude::SemanticString;
    if let Ok(name) = iceoryx2::prelude::FileName::new(prefix.as_bytes()) {
        config.global.prefix = name;
        // SAFETY: forwarded to the caller.
        let _ = unsafe { iceoryx2::testing::remove_global_mgmt_segment::<crate::IpcService>(&config) };
    }
}
