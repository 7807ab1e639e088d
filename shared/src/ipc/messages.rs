//! The messages of a run's services: plain `#[repr(C)]` records that shared memory carries
//! as they are (and the gateway as bytes between hosts).

use iceoryx2::prelude::*;
use serde::{Deserialize, Serialize};

/// The most actor processes one run can have (on one host, or bridged in from others).
pub const MAX_ACTORS: usize = 32;
/// The `actor_id` of the evaluator's heartbeat reports (no actor has it): the launcher
/// watches the evaluator by them, the learner ignores them.
pub const EVALUATOR_ID: u32 = u32::MAX;

/// The learner sends a progress message at least this often, as its heartbeat.
pub const PROGRESS_HEARTBEAT_MS: u64 = 250;

/// Header of a `weights` sample.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, ZeroCopySend)]
#[type_name("yana::WeightsHeader.v1")]
pub struct WeightsHeader {
    /// Version of these weights; the learner's first broadcast is 1, each later one larger.
    pub version: u64,
    /// The epoch these weights close (1, 2, ...), or 0 for an ordinary mid-epoch broadcast.
    /// The evaluator evaluates closing weights.
    pub epoch: u32,
    /// 1 if the network has the edge embedder (YANA), 0 for the ablation.
    pub edge_embedder: u32,
    /// Learner updates done when these weights were taken.
    pub updates: u64,
}

/// What an [`ActorReport`] reports.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReportKind {
    /// The actor is up, its publishers exist, and it waits for the learner's ack.
    Hello = 1,
    /// An episode ended; the episode fields are set.
    Episode = 2,
    /// The actor stopped cleanly; `sent` is final.
    Goodbye = 3,
    /// Still alive (sent when nothing else was sent for a while).
    Heartbeat = 4,
}

/// A message from an actor to the learner.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize, ZeroCopySend)]
#[type_name("yana::ActorReport.v4")]
pub struct ActorReport {
    /// A [`ReportKind`] as u32.
    pub kind: u32,
    /// The actor's index.
    pub actor_id: u32,
    /// Which start of this actor index this is (0 first, +1 per restart).
    pub incarnation: u32,
    /// Robots in the episode.
    pub robots: u32,
    /// Transitions this incarnation has published so far.
    pub sent: u64,
    /// Scene steps of the episode.
    pub episode_steps: u32,
    /// Robots that reached their goal.
    pub goals: u32,
    /// Robots that collided.
    pub collisions: u32,
    /// Robots still driving at the step limit.
    pub timeouts: u32,
    /// Sum of all robots' returns.
    pub episode_return: f32,
    /// The curriculum's max goal distance after the episode, metres.
    pub max_goal_distance: f32,
    /// Standard deviation of the exploration noise at the end of the episode.
    pub noise_std: f32,
    /// Policy version in use.
    pub policy_version: u64,
    /// Episodes this actor index's scene has finished, over all its incarnations (a restarted
    /// actor goes on counting from its [`ActorSchedule`]): what `strangers.walkers_ramp_episodes`
    /// counts.
    pub episodes: u64,
    /// In a hello: the lowest sequence number this incarnation can still send again (it
    /// keeps every transition the learner has not acknowledged). A learner that restarted
    /// counts those below it that it never received as lost, and the actor sends the rest
    /// again.
    pub resend_from: u64,
    /// Under `shield.in_training`, robot-steps of the episode the stranger shield filtered
    /// (robots driving in a scene with strangers); 0 without it.
    pub shield_steps: u32,
    /// Of those, the robot-steps it replaced the explored action with ORCA's.
    pub shield_changed: u32,
}

impl ActorReport {
    /// The kind, if it is a known one.
    pub fn kind(&self) -> Option<ReportKind> {
        match self.kind {
            1 => Some(ReportKind::Hello),
            2 => Some(ReportKind::Episode),
            3 => Some(ReportKind::Goodbye),
            4 => Some(ReportKind::Heartbeat),
            _ => None,
        }
    }
}

/// Where an actor index's schedules stood at its latest episode report: the exploration
/// noise, the goal-distance curriculum and the walkers' density ramp. The learner keeps it
/// over the actor's incarnations and in its checkpoint, so that an actor that restarts (a
/// crash, or a resumed run) goes on where the index stood instead of from the schedules'
/// start. All zero: nothing reported yet, start fresh.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize, ZeroCopySend)]
#[type_name("yana::ActorSchedule.v1")]
pub struct ActorSchedule {
    /// Episodes finished ([`ActorReport::episodes`]).
    pub episodes: u64,
    /// The curriculum's max goal distance, metres ([`ActorReport::max_goal_distance`]).
    pub max_goal_distance: f32,
    /// Standard deviation of the exploration noise ([`ActorReport::noise_std`]).
    pub noise_std: f32,
}

impl ActorSchedule {
    /// The schedule an episode report leaves.
    pub fn of(r: &ActorReport) -> Self {
        Self { episodes: r.episodes, max_goal_distance: r.max_goal_distance, noise_std: r.noise_std }
    }

    /// Whether anything was reported: a fresh actor index has nothing to go on from.
    pub fn is_started(&self) -> bool {
        self.episodes > 0
    }
}

/// The learner's progress, broadcast after every update batch; actors throttle on it.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize, ZeroCopySend)]
#[type_name("yana::Progress.v5")]
pub struct Progress {
    /// The publishing learner process (its pid): a change tells the actors that a restarted
    /// learner took over and that they must say hello again.
    pub learner_id: u32,
    /// Incremented with every message; the learner sends one at least every
    /// [`PROGRESS_HEARTBEAT_MS`] ms, so the launcher can tell a hung learner.
    pub heartbeat: u32,
    /// TD3 updates done (critic steps).
    pub updates: u64,
    /// Scene steps inserted into replay so far.
    pub inserted: u64,
    /// The rate limiter: scene steps the learner lets into replay in all, so far. Each live
    /// actor takes an equal share of what lies above `inserted`.
    pub step_ceiling: u64,
    /// Scene transitions the replay buffer holds (after a restart, fewer than `inserted`
    /// until it refills).
    pub replay_len: u64,
    /// Scene steps of the whole run's budget.
    pub total_steps: u64,
    /// Current epoch (1-based).
    pub epoch: u32,
    /// Episodes reported so far.
    pub episodes: u32,
    /// Success rate (robots reaching their goal) over recent episodes.
    pub success_rate: f32,
    /// Collision rate over recent episodes.
    pub collision_rate: f32,
    /// Latest weights version published.
    pub weights_version: u64,
    /// Actors heard from recently that have not said goodbye, on every host: each actor
    /// takes this share of the steps the learner allows (0 before any actor was heard).
    pub actors: u32,
    /// Per actor index, the transitions of its current incarnation received so far.
    pub received: [u64; MAX_ACTORS],
    /// Per actor index, the acknowledgement: every transition of its current incarnation
    /// below this sequence number is in the learner's replay journal on disk (or lost for
    /// good), so the actor may forget it; a copy of one that arrives again is dropped. An
    /// actor, or a gateway, sends again from here what a restarted learner or the network
    /// lost.
    pub next_seq: [u64; MAX_ACTORS],
    /// Per actor index, the incarnation those counts belong to.
    pub incarnation: [u32; MAX_ACTORS],
    /// Per actor index, 1 once the learner has accepted its hello.
    pub acked: [u8; MAX_ACTORS],
    /// Per actor index, where its schedules stood at its latest episode report (of any
    /// incarnation, or from the checkpoint of a resumed run): a new incarnation starts from it.
    pub schedule: [ActorSchedule; MAX_ACTORS],
}

/// A command to every process of the run.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, ZeroCopySend)]
#[type_name("yana::Control.v1")]
pub struct Control {
    /// 0: keep going; 1: stop now (flush, say goodbye, exit).
    pub stop: u32,
    /// Why, for the logs: a [`StopReason`] as its number.
    pub reason: u32,
}

/// Why a run's processes are told to stop ([`Control::reason`] on the wire).
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopReason {
    /// Not said (an unknown number on the wire reads as this too).
    Unspecified = 0,
    /// The run reached its budget of scene steps.
    Finished = 1,
    /// Ctrl-C or SIGTERM: a clean stop with a checkpoint.
    Interrupted = 2,
    /// A failure the launcher stops the run for.
    Failed = 3,
}

impl Control {
    /// The message that tells every process to stop, for `reason`.
    pub fn stop(reason: StopReason) -> Self {
        Self { stop: 1, reason: reason as u32 }
    }

    /// Why this message stops the run.
    pub fn reason(&self) -> StopReason {
        match self.reason {
            1 => StopReason::Finished,
            2 => StopReason::Interrupted,
            3 => StopReason::Failed,
            _ => StopReason::Unspecified,
        }
    }
}
