//! Thin publisher/subscriber wrappers over iceoryx2 publish-subscribe.
//!
//! # Real-time notes
//!
//! * **Setup is not real-time.** `new` creates an iceoryx2 node, opens or creates the service
//!   and creates the port: it allocates, creates files under `/tmp/iceoryx2/` and shared memory
//!   under `/dev/shm/`, and may wait up to the global `creation_timeout` (1 s) for a service that
//!   another process is creating. Do it before the control loop starts.
//! * **`latest` / `next_sample` do not allocate.** `receive` pops a chunk offset from a lock-free
//!   queue in shared memory; the payload is copied out and the chunk released at once. No
//!   serialisation. Measured: 0 heap operations in 40 000 calls (`tests/alloc_behaviour.rs`).
//! * **`publish` does not allocate either.** It is `loan_uninit` → `write_payload` → `send`
//!   (the payload is copied once into a shared-memory chunk from the publisher's pre-allocated
//!   pool; the chunk's offset is pushed into each subscriber's queue; no serialisation), then
//!   `notify` on the event service beside the sample service (an atomic bit in shared memory,
//!   and one datagram to a listener only when it has no signal pending). Published iceoryx2
//!   0.10 allocates the chunk's bookkeeping (an `Arc`) per loan (eclipse-iceoryx/iceoryx2#101);
//!   the workspace's iceoryx2 (`third_party/iceoryx2/PATCHES.md`) reuses one per publisher, so
//!   after the first publish a publish makes no heap operation (a loan made while an earlier
//!   sample is still held allocates, as before). Measured: 0 heap operations in 23,333
//!   publishes (`tests/alloc_behaviour.rs`).
//! * **`wait_for_signal` does not allocate**: `ppoll` on the listener's socket, then a
//!   non-blocking drain (`tests/alloc_behaviour.rs`).
//! * **Exception: connection changes.** The first `send`/`receive` after a port of the other
//!   side appeared or disappeared updates the connections (`update_connections`): it opens or
//!   unmaps the peer's shared memory (`shm_open`, `mmap`, `munmap`) and formats a log message
//!   (allocates). This happens once per peer start or stop, not per tick.
//! * **Error paths log.** iceoryx2's `fail!` macro formats and writes a log line on every error
//!   it returns (allocation + `write` to stderr). Errors from `publish`/`latest` are rare
//!   (pool exhausted, corrupted connection) and should not be retried in a tight loop.
//! * The ports are of the `ipc_threadsafe` service type: they are `Send` (create them at startup,
//!   move them into the real-time thread) and take an uncontended mutex per call (tens of ns).
//!   Shared memory is identical to the `ipc` type used by the Python binding and other
//!   iceoryx2 programs; both interoperate.

use core::fmt::Debug;
use core::time::Duration;

use iceoryx2::node::{NodeCreationFailure, NodeWaitFailure};
use iceoryx2::port::listener::{Listener, ListenerCreateError, ListenerWaitError};
use iceoryx2::port::notifier::{Notifier, NotifierCreateError, NotifierNotifyError};
use iceoryx2::port::publisher::{Publisher, PublisherCreateError};
use iceoryx2::port::subscriber::{Subscriber, SubscriberCreateError};
use iceoryx2::port::{LoanError, ReceiveError, SendError};
use iceoryx2::prelude::*;
use iceoryx2::service::builder::event::EventOpenOrCreateError;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenOrCreateError;
use iceoryx2::service::port_factory::event::PortFactory as EventFactory;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;
use iceoryx2::service::service_name::ServiceNameError;

use crate::config::{ServiceConfig, ENABLE_SAFE_OVERFLOW, MAX_NODES, SUBSCRIBER_MAX_BORROWED_SAMPLES};
use crate::payload::{ContactState, ContactStateV2, ForceSetpoints};

/// The iceoryx2 service type of all helicoid clients.
pub type IpcService = iceoryx2::service::ipc_threadsafe::Service;

/// Errors of the client API. Setup errors name what failed; the run-time variants
/// ([`IpcError::Loan`], [`IpcError::Send`], [`IpcError::Receive`]) wrap small `Copy` iceoryx2
/// errors and are built without allocation.
#[derive(Debug, thiserror::Error)]
pub enum IpcError {
    /// The service name is not a valid iceoryx2 service name.
    #[error("invalid iceoryx2 service name {name:?}: {reason}")]
    InvalidServiceName {
        /// The name given.
        name: String,
        /// iceoryx2's reason.
        reason: ServiceNameError,
    },
    /// The prefix is not a valid file name.
    #[error("invalid iceoryx2 prefix {prefix:?}: {reason}")]
    InvalidPrefix {
        /// The prefix given.
        prefix: String,
        /// iceoryx2's reason.
        reason: SemanticStringError,
    },
    /// The iceoryx2 node could not be created.
    #[error("cannot create iceoryx2 node: {0}")]
    NodeCreation(#[from] NodeCreationFailure),
    /// The service could not be opened or created, typically because an existing service has
    /// another payload type (type name, size or alignment) or smaller settings than requested.
    #[error("cannot open or create iceoryx2 service {service:?}: {source}")]
    Service {
        /// Service name.
        service: String,
        /// iceoryx2's error.
        #[source]
        source: PublishSubscribeOpenOrCreateError,
    },
    /// The event service beside the sample service (same name, the event messaging pattern)
    /// could not be opened or created, typically because it exists with smaller settings.
    #[error("cannot open or create iceoryx2 event service {service:?}: {source}")]
    EventService {
        /// Service name.
        service: String,
        /// iceoryx2's error.
        #[source]
        source: EventOpenOrCreateError,
    },
    /// The notifier port could not be created (e.g. `max_notifiers` reached).
    #[error("cannot create notifier: {0}")]
    NotifierCreate(#[from] NotifierCreateError),
    /// The listener port could not be created (e.g. `max_listeners` reached).
    #[error("cannot create listener: {0}")]
    ListenerCreate(#[from] ListenerCreateError),
    /// The sample was sent but its signal could not be given.
    #[error("sample sent, but its signal failed: {0}")]
    Notify(#[from] NotifierNotifyError),
    /// Draining the listener after a signal failed.
    #[error("waiting for a signal failed: {0}")]
    Wait(#[from] ListenerWaitError),
    /// Polling the listener's socket failed.
    #[error("polling for a signal failed: {0}")]
    Poll(#[source] std::io::Error),
    /// The publisher port could not be created (e.g. `max_publishers` reached).
    #[error("cannot create publisher: {0}")]
    PublisherCreate(#[from] PublisherCreateError),
    /// The subscriber port could not be created (e.g. `max_subscribers` reached).
    #[error("cannot create subscriber: {0}")]
    SubscriberCreate(#[from] SubscriberCreateError),
    /// No free shared-memory chunk to loan.
    #[error("loan failed: {0}")]
    Loan(#[from] LoanError),
    /// The sample could not be delivered.
    #[error("send failed: {0}")]
    Send(#[from] SendError),
    /// Receiving failed.
    #[error("receive failed: {0}")]
    Receive(#[from] ReceiveError),
}

/// Payload types carried by the clients.
pub trait Payload: Debug + Copy + ZeroCopySend + 'static {
    /// The publisher-side sequence number, if the payload has one (used to count lost samples).
    fn sequence(&self) -> Option<u64>;
}

impl Payload for ContactState {
    fn sequence(&self) -> Option<u64> {
        Some(self.sequence)
    }
}

impl Payload for ContactStateV2 {
    fn sequence(&self) -> Option<u64> {
        Some(self.sequence)
    }
}

impl Payload for ForceSetpoints {
    fn sequence(&self) -> Option<u64> {
        None
    }
}

/// Counters of a subscriber.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ReceiveStats {
    /// Samples taken from the iceoryx2 queue (including skipped ones).
    pub received: u64,
    /// Samples that [`latest`](LatestSubscriber::latest) received but dropped because a newer
    /// one was also queued.
    pub skipped: u64,
    /// How many were skipped by the most recent `latest()` call.
    pub last_skipped: u32,
    /// Samples missing from the sequence numbers seen (lost to buffer overflow *before*
    /// receive, plus samples the publisher never sent). Only for payloads with a sequence
    /// (ContactState); a sequence that goes backwards (publisher restart) is not counted.
    pub sequence_gaps: u64,
    /// Sequence number of the last sample received.
    pub last_sequence: Option<u64>,
}

/// The iceoryx2 global config with `prefix` as its global prefix (`None`: unchanged).
pub(crate) fn config_with_prefix(prefix: Option<&str>) -> Result<Config, IpcError> {
    let mut config = crate::iceoryx2_config().0.clone();
    if let Some(prefix) = prefix {
        config.global.prefix = FileName::new(prefix.as_bytes()).map_err(|reason| IpcError::InvalidPrefix {
            prefix: prefix.to_owned(),
            reason,
        })?;
    }
    Ok(config)
}

fn make_node(cfg: &ServiceConfig, name: &str) -> Result<Node<IpcService>, IpcError> {
    let config = config_with_prefix(cfg.prefix.as_deref())?;
    let mode = if cfg.handle_signals {
        SignalHandlingMode::HandleTerminationRequests
    } else {
        SignalHandlingMode::Disabled
    };
    let mut builder = NodeBuilder::new().config(&config).signal_handling_mode(mode);
    if let Ok(node_name) = NodeName::new(name) {
        builder = builder.name(&node_name);
    }
    Ok(builder.create::<IpcService>()?)
}

fn open_service<T: Payload>(
    node: &Node<IpcService>,
    cfg: &ServiceConfig,
) -> Result<PubSubFactory<IpcService, T, ()>, IpcError> {
    let name = ServiceName::new(&cfg.service_name).map_err(|reason| IpcError::InvalidServiceName {
        name: cfg.service_name.clone(),
        reason,
    })?;
    node.service_builder(&name)
        .publish_subscribe::<T>()
        .history_size(cfg.history_size)
        .subscriber_max_buffer_size(cfg.subscriber_max_buffer_size)
        .max_publishers(cfg.max_publishers)
        .max_subscribers(cfg.max_subscribers)
        .enable_safe_overflow(ENABLE_SAFE_OVERFLOW)
        .subscriber_max_borrowed_samples(SUBSCRIBER_MAX_BORROWED_SAMPLES)
        .max_nodes(MAX_NODES)
        .open_or_create()
        .map_err(|source| IpcError::Service {
            service: cfg.service_name.clone(),
            source,
        })
}

/// The event service beside a sample service: same name, the event messaging pattern. Its
/// notifiers are the publishers of the samples, its listeners their subscribers, so it asks for
/// `max_notifiers` = `max_publishers`, `max_listeners` = `max_subscribers` and `max_nodes` =
/// [`MAX_NODES`]; every other setting is iceoryx2's default (event id 0 is the only one used).
fn open_event_service(node: &Node<IpcService>, cfg: &ServiceConfig) -> Result<EventFactory<IpcService>, IpcError> {
    let name = ServiceName::new(&cfg.service_name).map_err(|reason| IpcError::InvalidServiceName {
        name: cfg.service_name.clone(),
        reason,
    })?;
    node.service_builder(&name)
        .event()
        .max_notifiers(cfg.max_publishers)
        .max_listeners(cfg.max_subscribers)
        .max_nodes(MAX_NODES)
        .open_or_create()
        .map_err(|source| IpcError::EventService {
            service: cfg.service_name.clone(),
            source,
        })
}

fn node_wait(node: &Node<IpcService>, cycle: Duration) -> bool {
    !matches!(
        node.wait(cycle),
        Err(NodeWaitFailure::Interrupt | NodeWaitFailure::TerminationRequest)
    )
}

/// Publisher of a fixed-size payload `T` (see [`ContactStatePublisher`],
/// [`ForceSetpointsPublisher`]).
pub struct SamplePublisher<T: Payload> {
    // Field order is drop order: ports, then services, then node.
    publisher: Publisher<IpcService, T, ()>,
    notifier: Notifier<IpcService>,
    service: PubSubFactory<IpcService, T, ()>,
    _events: EventFactory<IpcService>,
    node: Node<IpcService>,
}

impl<T: Payload> SamplePublisher<T> {
    fn create(cfg: &ServiceConfig, node_name: &str) -> Result<Self, IpcError> {
        let node = make_node(cfg, node_name)?;
        let service = open_service::<T>(&node, cfg)?;
        let events = open_event_service(&node, cfg)?;
        let publisher = service.publisher_builder().create()?;
        let notifier = events.notifier_builder().create()?;
        Ok(Self {
            publisher,
            notifier,
            service,
            _events: events,
            node,
        })
    }

    /// Publishes a copy of `value` and signals it: `loan_uninit` → `write_payload` → `send`,
    /// then `notify` on the event service beside the sample service, which wakes every
    /// subscriber waiting in [`LatestSubscriber::wait_for_signal`]. Returns the number of
    /// subscribers the sample was delivered to (0 is not an error: with `history_size` 1 a
    /// subscriber that connects later still gets it). The signal is one datagram per listener
    /// (a `sendto`) when the listener has none pending. No heap operation in steady state
    /// (see module docs).
    pub fn publish(&self, value: &T) -> Result<usize, IpcError> {
        let sample = self.publisher.loan_uninit()?;
        let sample = sample.write_payload(*value);
        let delivered = sample.send()?;
        self.notifier.notify()?;
        Ok(delivered)
    }

    /// Number of subscribers currently connected to the service (reads shared memory).
    pub fn subscriber_count(&self) -> usize {
        self.service.dynamic_config().number_of_subscribers()
    }

    /// Sleeps `cycle` through iceoryx2's `Node::wait`. Returns `false` when a SIGINT/SIGTERM was
    /// received (only reported with [`ServiceConfig::handle_signals`]).
    pub fn wait(&self, cycle: Duration) -> bool {
        node_wait(&self.node, cycle)
    }
}

/// Subscriber of a fixed-size payload `T` (see [`ContactStateSubscriber`],
/// [`ForceSetpointsSubscriber`]).
pub struct LatestSubscriber<T: Payload> {
    subscriber: Subscriber<IpcService, T, ()>,
    listener: Listener<IpcService>,
    /// The listener's socket, owned by `listener` (valid as long as it lives).
    listener_fd: i32,
    service: PubSubFactory<IpcService, T, ()>,
    _events: EventFactory<IpcService>,
    node: Node<IpcService>,
    stats: ReceiveStats,
}

impl<T: Payload> LatestSubscriber<T> {
    fn create(cfg: &ServiceConfig, node_name: &str) -> Result<Self, IpcError> {
        let node = make_node(cfg, node_name)?;
        let service = open_service::<T>(&node, cfg)?;
        let events = open_event_service(&node, cfg)?;
        let subscriber = service.subscriber_builder().create()?;
        let listener = events.listener_builder().create()?;
        // SAFETY: only read, never closed here; `listener` owns it and outlives every use.
        let listener_fd = unsafe { listener.file_descriptor().native_handle() };
        Ok(Self {
            subscriber,
            listener,
            listener_fd,
            service,
            _events: events,
            node,
            stats: ReceiveStats::default(),
        })
    }

    /// Sleeps until a publisher signals a sample ([`SamplePublisher::publish`]) or `timeout`
    /// has passed; returns whether a signal came. Every pending signal is consumed. A signal
    /// given before the call (a sample published since the last wait) returns at once, so a
    /// caller that drains with [`latest`](Self::latest) and waits only when it got nothing
    /// never misses a sample; a signal whose sample an earlier `latest` already took makes one
    /// wake-up that finds nothing. A caught signal (EINTR) also returns `false` early.
    ///
    /// The wait is `ppoll` on the listener's socket with the timeout to the nanosecond (the
    /// thread's timer slack applies), then a non-blocking drain of the listener. Not the
    /// listener's own `timed_wait`: that sets `SO_RCVTIMEO`, which Linux rounds up to whole
    /// scheduler ticks (a 1 ms wait took 4 ms here). No heap allocation
    /// (`tests/alloc_behaviour.rs`), no lock shared with another thread of this process
    /// (the port's own uncontended mutex); bounded by `timeout`. Real-time safe.
    pub fn wait_for_signal(&self, timeout: Duration) -> Result<bool, IpcError> {
        if !timeout.is_zero() && !crate::wait_readable(self.listener_fd, timeout).map_err(IpcError::Poll)? {
            return Ok(false);
        }
        match self.listener.try_wait(|_| {}) {
            Ok(n) => Ok(n > 0),
            Err(ListenerWaitError::InterruptSignal) => Ok(false),
            Err(e) => Err(e.into()),
        }
    }

    /// The listener's socket: readable while a signal is pending. For a caller that waits on
    /// several subscribers at once ([`crate::wait_readable_any`]) and then consumes each one's
    /// signals with `wait_for_signal(Duration::ZERO)`. Owned by the subscriber (valid while it
    /// lives); do not read from or close it.
    pub fn signal_fd(&self) -> std::os::fd::RawFd {
        self.listener_fd
    }

    #[inline]
    fn account(&mut self, value: &T) {
        self.stats.received += 1;
        if let Some(seq) = value.sequence() {
            if let Some(prev) = self.stats.last_sequence {
                if seq > prev {
                    self.stats.sequence_gaps += seq - prev - 1;
                }
            }
            self.stats.last_sequence = Some(seq);
        }
    }

    /// Drains the queue and returns the newest sample, or `None` if nothing arrived since the
    /// previous call. Older queued samples are counted in [`ReceiveStats::skipped`] /
    /// [`ReceiveStats::last_skipped`]. Each sample is copied out and released immediately.
    /// No allocation in steady state; at most `subscriber_max_buffer_size` + 1 iterations.
    pub fn latest(&mut self) -> Result<Option<T>, IpcError> {
        let mut newest: Option<T> = None;
        let mut taken: u32 = 0;
        while let Some(sample) = self.subscriber.receive()? {
            let value = *sample.payload();
            drop(sample);
            self.account(&value);
            newest = Some(value);
            taken += 1;
        }
        let skipped = taken.saturating_sub(1);
        self.stats.skipped += u64::from(skipped);
        self.stats.last_skipped = skipped;
        Ok(newest)
    }

    /// Returns the oldest queued sample (no skipping), or `None` if the queue is empty.
    pub fn next_sample(&mut self) -> Result<Option<T>, IpcError> {
        match self.subscriber.receive()? {
            Some(sample) => {
                let value = *sample.payload();
                drop(sample);
                self.account(&value);
                Ok(Some(value))
            }
            None => Ok(None),
        }
    }

    /// Counters since creation.
    pub fn stats(&self) -> ReceiveStats {
        self.stats
    }

    /// Number of publishers currently connected to the service (reads shared memory).
    pub fn publisher_count(&self) -> usize {
        self.service.dynamic_config().number_of_publishers()
    }

    /// Sleeps `cycle` through iceoryx2's `Node::wait`. Returns `false` when a SIGINT/SIGTERM was
    /// received (only reported with [`ServiceConfig::handle_signals`]).
    pub fn wait(&self, cycle: Duration) -> bool {
        node_wait(&self.node, cycle)
    }
}

/// Publishes [`ContactState`] (state estimator / simulator side).
pub struct ContactStatePublisher(SamplePublisher<ContactState>);
/// Subscribes to [`ContactState`] (force-allocation node side).
pub struct ContactStateSubscriber(LatestSubscriber<ContactState>);
/// Publishes [`ContactStateV2`] (payload version 2; state estimator / simulator side).
pub struct ContactStateV2Publisher(SamplePublisher<ContactStateV2>);
/// Subscribes to [`ContactStateV2`] (force-allocation node side).
pub struct ContactStateV2Subscriber(LatestSubscriber<ContactStateV2>);
/// Publishes [`ForceSetpoints`] (force-allocation node side).
pub struct ForceSetpointsPublisher(SamplePublisher<ForceSetpoints>);
/// Subscribes to [`ForceSetpoints`] (local consumers).
pub struct ForceSetpointsSubscriber(LatestSubscriber<ForceSetpoints>);

macro_rules! wrapper {
    ($name:ident, $inner:ident, $payload:ty, $node:literal) => {
        impl $name {
            /// Creates the iceoryx2 node, opens or creates the service with `cfg`'s settings and
            /// creates the port. Not real-time: call at startup.
            pub fn new(cfg: &ServiceConfig) -> Result<Self, IpcError> {
                Ok(Self($inner::create(cfg, $node)?))
            }
        }

        impl core::ops::Deref for $name {
            type Target = $inner<$payload>;
            fn deref(&self) -> &Self::Target {
                &self.0
            }
        }

        impl core::ops::DerefMut for $name {
            fn deref_mut(&mut self) -> &mut Self::Target {
                &mut self.0
            }
        }
    };
}

wrapper!(
    ContactStatePublisher,
    SamplePublisher,
    ContactState,
    "helicoid-contact-state-pub"
);
wrapper!(
    ContactStateSubscriber,
    LatestSubscriber,
    ContactState,
    "helicoid-contact-state-sub"
);
wrapper!(
    ContactStateV2Publisher,
    SamplePublisher,
    ContactStateV2,
    "helicoid-contact-state-v2-pub"
);
wrapper!(
    ContactStateV2Subscriber,
    LatestSubscriber,
    ContactStateV2,
    "helicoid-contact-state-v2-sub"
);
wrapper!(
    ForceSetpointsPublisher,
    SamplePublisher,
    ForceSetpoints,
    "helicoid-foot-forces-pub"
);
wrapper!(
    ForceSetpointsSubscriber,
    LatestSubscriber,
    ForceSetpoints,
    "helicoid-foot-forces-sub"
);
