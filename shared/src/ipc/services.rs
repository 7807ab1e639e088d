//! The iceoryx2 side of a run's services: their names, capacities and settings, and the
//! ports each process opens (see the table in [`super`]).

use super::messages::*;
use crate::state::SceneTransition;
use iceoryx2::node::Node;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::{event, publish_subscribe};


/// The most transitions one `transitions` sample carries: actors batch consecutive steps.
pub const MAX_TRANSITION_BATCH: usize = 64;
/// Samples a subscriber of `transitions` buffers before its publishers have to wait.
pub const TRANSITION_BUFFER: usize = 64;
/// Samples a subscriber of `reports` buffers before its publishers have to wait.
pub const REPORT_BUFFER: usize = 256;
/// Subscribers of the broadcast services: every actor plus learner, launcher, evaluator and a
/// gateway.
pub const MAX_LISTENERS: usize = MAX_ACTORS + 4;
/// Publishers of the actor services: every actor plus a restarted one overlapping a dying
/// one, plus a gateway or bench publisher.
pub const MAX_SENDERS: usize = MAX_ACTORS + 4;
/// Nodes (processes) that may attach to one service.
pub const MAX_NODES: usize = MAX_ACTORS + 8;
/// Initial room for a weights blob; a larger one grows the publisher's segment (power of two).
pub const WEIGHTS_INITIAL_BYTES: usize = 1 << 20;

/// The iceoryx2 service flavour yana uses: inter-process.
pub type Ipc = ipc::Service;
/// The launcher's (or learner's) port that tells every process to stop.
pub type ControlPublisher = Publisher<Ipc, Control, ()>;
/// A port that wakes the processes waiting on an event service.
pub type WakeNotifier = Notifier<Ipc>;

/// Why yana's shared memory could not be set up or used.
#[derive(Debug, thiserror::Error)]
pub enum IpcError {
    /// The run id makes an invalid service name.
    #[error("invalid service name {name:?}: {message}")]
    Name {
        /// The name.
        name: String,
        /// iceoryx2's reason.
        message: String,
    },
    /// iceoryx2 refused an operation.
    #[error("iceoryx2: {what}: {message}")]
    Iceoryx {
        /// What was attempted, e.g. "open service yana/ab12/transitions".
        what: String,
        /// iceoryx2's reason.
        message: String,
    },
}

fn ice<E: std::fmt::Debug>(what: impl Into<String>) -> impl FnOnce(E) -> IpcError {
    move |e| IpcError::Iceoryx { what: what.into(), message: format!("{e:?}") }
}

/// The full name of one of a run's services.
pub fn service_name(run_id: &str, service: &str) -> String {
    format!("yana/{run_id}/{service}")
}

fn name(run_id: &str, service: &str) -> Result<ServiceName, IpcError> {
    let n = service_name(run_id, service);
    ServiceName::new(&n).map_err(|e| IpcError::Name { name: n, message: format!("{e:?}") })
}

/// Silences iceoryx2's "no config file" warning and info chatter; errors still print.
pub fn quiet_logs() {
    set_log_level(LogLevel::Error);
}

/// The environment variable that gives a run's processes iceoryx2 files of their own: with
/// `YANA_IPC_PREFIX=p`, shared memory is `/dev/shm/iox2_p_*` and the rest under
/// `/tmp/iceoryx2-p/`. Children inherit it from the launcher. Tests give each run its own, so
/// that they check exactly their own files. Unset: iceoryx2's defaults (`iox2_`,
/// `/tmp/iceoryx2/`). A letters, digits, `-` and `_` value of at most 32 characters.
pub const IPC_PREFIX_ENV: &str = "YANA_IPC_PREFIX";

/// The iceoryx2 configuration of this process: the defaults, or the files of
/// [`IPC_PREFIX_ENV`].
pub fn config() -> Result<Config, IpcError> {
    config_with_prefix(std::env::var(IPC_PREFIX_ENV).ok().as_deref())
}

/// The iceoryx2 configuration of the files of prefix `p` (see [`IPC_PREFIX_ENV`]), or the
/// defaults.
pub fn config_with_prefix(p: Option<&str>) -> Result<Config, IpcError> {
    let mut c = Config::global_config().clone();
    if let Some(p) = p {
        let bad = |message: String| IpcError::Name { name: format!("{IPC_PREFIX_ENV}={p}"), message };
        if p.is_empty() || p.len() > 32 || !p.chars().all(|ch| ch.is_ascii_alphanumeric() || ch == '-' || ch == '_') {
            return Err(bad("must be 1 to 32 letters, digits, '-' or '_'".into()));
        }
        c.global.prefix = FileName::new(format!("iox2_{p}_").as_bytes()).map_err(|e| bad(format!("{e:?}")))?;
        c.global.set_root_path(&Path::new(format!("/tmp/iceoryx2-{p}/").as_bytes()).map_err(|e| bad(format!("{e:?}")))?);
    }
    Ok(c)
}

/// A node for this process, named after its role (e.g. `actor-3`). Termination requests
/// (SIGINT, SIGTERM) are caught by iceoryx2 and reported by [`Node::wait`], so that every
/// process can shut down cleanly and remove its shared memory.
pub fn node(role: &str) -> Result<Node<Ipc>, IpcError> {
    node_in(role, &config()?)
}

/// A node for this process with the iceoryx2 configuration `config` (a test's own files).
pub fn node_in(role: &str, config: &Config) -> Result<Node<Ipc>, IpcError> {
    let name = NodeName::new(role).map_err(|e| IpcError::Name { name: role.into(), message: format!("{e:?}") })?;
    NodeBuilder::new()
        .config(config)
        .name(&name)
        .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
        .create::<Ipc>()
        .map_err(ice(format!("create node {role}")))
}

/// The `transitions` service.
pub fn transitions(node: &Node<Ipc>, run_id: &str) -> Result<publish_subscribe::PortFactory<Ipc, [SceneTransition], ()>, IpcError> {
    node.service_builder(&name(run_id, "transitions")?)
        .publish_subscribe::<[SceneTransition]>()
        .enable_safe_overflow(false)
        .subscriber_max_buffer_size(TRANSITION_BUFFER)
        .history_size(0)
        .max_publishers(MAX_SENDERS)
        .max_subscribers(4)
        .max_nodes(MAX_NODES)
        .open_or_create()
        .map_err(ice(service_name(run_id, "transitions")))
}

/// A publisher of transitions: lossless (waits for room rather than dropping).
pub fn transition_publisher(
    svc: &publish_subscribe::PortFactory<Ipc, [SceneTransition], ()>,
) -> Result<Publisher<Ipc, [SceneTransition], ()>, IpcError> {
    svc.publisher_builder()
        .initial_max_slice_len(MAX_TRANSITION_BATCH)
        .backpressure_strategy(BackpressureStrategy::RetryUntilDelivered)
        .max_loaned_samples(2)
        .create()
        .map_err(ice("create transitions publisher"))
}

/// The learner's subscriber of transitions.
pub fn transition_subscriber(
    svc: &publish_subscribe::PortFactory<Ipc, [SceneTransition], ()>,
) -> Result<Subscriber<Ipc, [SceneTransition], ()>, IpcError> {
    svc.subscriber_builder().buffer_size(TRANSITION_BUFFER).create().map_err(ice("create transitions subscriber"))
}

/// The `reports` service.
pub fn reports(node: &Node<Ipc>, run_id: &str) -> Result<publish_subscribe::PortFactory<Ipc, ActorReport, ()>, IpcError> {
    node.service_builder(&name(run_id, "reports")?)
        .publish_subscribe::<ActorReport>()
        .enable_safe_overflow(false)
        .subscriber_max_buffer_size(REPORT_BUFFER)
        .history_size(0)
        .max_publishers(MAX_SENDERS)
        .max_subscribers(4)
        .max_nodes(MAX_NODES)
        .open_or_create()
        .map_err(ice(service_name(run_id, "reports")))
}

/// A publisher of reports: lossless.
pub fn report_publisher(svc: &publish_subscribe::PortFactory<Ipc, ActorReport, ()>) -> Result<Publisher<Ipc, ActorReport, ()>, IpcError> {
    svc.publisher_builder()
        .backpressure_strategy(BackpressureStrategy::RetryUntilDelivered)
        .create()
        .map_err(ice("create reports publisher"))
}

/// A publisher of reports that may be lost rather than wait for room: the evaluator's
/// heartbeats, which must not block while the learner's subscriber is full (a stopped
/// learner), and which only the launcher needs.
pub fn heartbeat_publisher(svc: &publish_subscribe::PortFactory<Ipc, ActorReport, ()>) -> Result<Publisher<Ipc, ActorReport, ()>, IpcError> {
    svc.publisher_builder()
        .backpressure_strategy(BackpressureStrategy::DiscardData)
        .create()
        .map_err(ice("create heartbeat publisher"))
}

/// A subscriber of reports.
pub fn report_subscriber(svc: &publish_subscribe::PortFactory<Ipc, ActorReport, ()>) -> Result<Subscriber<Ipc, ActorReport, ()>, IpcError> {
    svc.subscriber_builder().buffer_size(REPORT_BUFFER).create().map_err(ice("create reports subscriber"))
}

/// The `weights` service.
pub fn weights(node: &Node<Ipc>, run_id: &str) -> Result<publish_subscribe::PortFactory<Ipc, [u8], WeightsHeader>, IpcError> {
    node.service_builder(&name(run_id, "weights")?)
        .publish_subscribe::<[u8]>()
        .user_header::<WeightsHeader>()
        .enable_safe_overflow(true)
        .subscriber_max_buffer_size(2)
        .history_size(1)
        .max_publishers(4)
        .max_subscribers(MAX_LISTENERS)
        .max_nodes(MAX_NODES)
        .open_or_create()
        .map_err(ice(service_name(run_id, "weights")))
}

/// The learner's publisher of weights.
pub fn weights_publisher(svc: &publish_subscribe::PortFactory<Ipc, [u8], WeightsHeader>) -> Result<Publisher<Ipc, [u8], WeightsHeader>, IpcError> {
    svc.publisher_builder()
        .initial_max_slice_len(WEIGHTS_INITIAL_BYTES)
        .allocation_strategy(AllocationStrategy::PowerOfTwo)
        .backpressure_strategy(BackpressureStrategy::DiscardData)
        .create()
        .map_err(ice("create weights publisher"))
}

/// A subscriber of weights that asks for the latest published version on joining.
pub fn weights_subscriber(svc: &publish_subscribe::PortFactory<Ipc, [u8], WeightsHeader>) -> Result<Subscriber<Ipc, [u8], WeightsHeader>, IpcError> {
    svc.subscriber_builder().buffer_size(2).history_request(1).create().map_err(ice("create weights subscriber"))
}

macro_rules! latest_wins_service {
    ($fn_name:ident, $pub_name:ident, $sub_name:ident, $ty:ty, $svc:literal) => {
        #[doc = concat!("The `", $svc, "` service: the latest value wins; late joiners get it.")]
        pub fn $fn_name(node: &Node<Ipc>, run_id: &str) -> Result<publish_subscribe::PortFactory<Ipc, $ty, ()>, IpcError> {
            node.service_builder(&name(run_id, $svc)?)
                .publish_subscribe::<$ty>()
                .enable_safe_overflow(true)
                .subscriber_max_buffer_size(4)
                .history_size(1)
                .max_publishers(4)
                .max_subscribers(MAX_LISTENERS)
                .max_nodes(MAX_NODES)
                .open_or_create()
                .map_err(ice(service_name(run_id, $svc)))
        }

        #[doc = concat!("A publisher of `", $svc, "`.")]
        pub fn $pub_name(svc: &publish_subscribe::PortFactory<Ipc, $ty, ()>) -> Result<Publisher<Ipc, $ty, ()>, IpcError> {
            svc.publisher_builder()
                .backpressure_strategy(BackpressureStrategy::DiscardData)
                .create()
                .map_err(ice(concat!("create ", $svc, " publisher")))
        }

        #[doc = concat!("A subscriber of `", $svc, "` that receives the latest value on joining.")]
        pub fn $sub_name(svc: &publish_subscribe::PortFactory<Ipc, $ty, ()>) -> Result<Subscriber<Ipc, $ty, ()>, IpcError> {
            svc.subscriber_builder()
                .buffer_size(4)
                .history_request(1)
                .create()
                .map_err(ice(concat!("create ", $svc, " subscriber")))
        }
    };
}

latest_wins_service!(progress, progress_publisher, progress_subscriber, Progress, "progress");
latest_wins_service!(control, control_publisher, control_subscriber, Control, "control");

/// Which side an event wakes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Wake {
    /// The learner: new transitions or reports.
    Learner,
    /// The actors (and evaluator): new progress, weights or control.
    Actors,
}

/// One of the run's two wake-up event services.
pub fn wake(node: &Node<Ipc>, run_id: &str, which: Wake) -> Result<event::PortFactory<Ipc>, IpcError> {
    let svc = match which {
        Wake::Learner => "wake/learner",
        Wake::Actors => "wake/actors",
    };
    node.service_builder(&name(run_id, svc)?)
        .event()
        .max_notifiers(MAX_SENDERS)
        .max_listeners(MAX_LISTENERS)
        .max_nodes(MAX_NODES)
        .open_or_create()
        .map_err(ice(service_name(run_id, svc)))
}

/// A notifier of a wake-up event service (`RunServices::wake_learner` or `wake_actors`).
pub fn wake_notifier(svc: &event::PortFactory<Ipc>) -> Result<Notifier<Ipc>, IpcError> {
    svc.notifier_builder().create().map_err(ice("create wake notifier"))
}

/// A listener of a wake-up event service: wait on it with `timed_wait`.
pub fn wake_listener(svc: &event::PortFactory<Ipc>) -> Result<Listener<Ipc>, IpcError> {
    svc.listener_builder().create().map_err(ice("create wake listener"))
}

/// Every service of a run, opened (or created) by one process; the launcher holds one of
/// these for the whole run so the services, and their history, outlive any child.
pub struct RunServices {
    /// `transitions`.
    pub transitions: publish_subscribe::PortFactory<Ipc, [SceneTransition], ()>,
    /// `reports`.
    pub reports: publish_subscribe::PortFactory<Ipc, ActorReport, ()>,
    /// `weights`.
    pub weights: publish_subscribe::PortFactory<Ipc, [u8], WeightsHeader>,
    /// `progress`.
    pub progress: publish_subscribe::PortFactory<Ipc, Progress, ()>,
    /// `control`.
    pub control: publish_subscribe::PortFactory<Ipc, Control, ()>,
    /// `wake/learner`.
    pub wake_learner: event::PortFactory<Ipc>,
    /// `wake/actors`.
    pub wake_actors: event::PortFactory<Ipc>,
}

impl RunServices {
    /// Opens or creates every service of run `run_id`.
    pub fn open(node: &Node<Ipc>, run_id: &str) -> Result<Self, IpcError> {
        Ok(Self {
            transitions: transitions(node, run_id)?,
            reports: reports(node, run_id)?,
            weights: weights(node, run_id)?,
            progress: progress(node, run_id)?,
            control: control(node, run_id)?,
            wake_learner: wake(node, run_id, Wake::Learner)?,
            wake_actors: wake(node, run_id, Wake::Actors)?,
        })
    }
}

/// Removes the shared-memory resources of every dead yana (or other iceoryx2) node on this
/// machine: what a process killed with SIGKILL left behind. Returns how many were cleaned.
pub fn clean_dead_nodes() -> Result<usize, IpcError> {
    let mut dead = Vec::new();
    Node::<Ipc>::list(&config()?, |state| {
        if let NodeState::Dead(view) = state {
            dead.push(view);
        }
        CallbackProgression::Continue
    })
    .map_err(ice("list nodes"))?;
    let mut cleaned = 0;
    for view in dead {
        if view.try_remove_stale_resources().is_ok() {
            cleaned += 1;
        }
    }
    Ok(cleaned)
}
