//! Every hyperparameter of a run, documented, with the paper's defaults (Table 3).
//!
//! A run's configuration is one TOML file with a section per concern; every key is optional
//! (missing keys take the defaults below) and unknown keys are errors. [`RunConfig::load`]
//! parses and then validates, and every error names the file and the field.

use crate::{MAX_AGENTS, MAX_STRANGERS};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

mod observation;
pub use observation::{EdgeSource, MAX_EDGE_LATENCY, ObservationConfig};

/// The room, the robots and their sensor: the simulator's parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimConfig {
    /// Side of the square walled room in metres; walls at ±half of it (Section 5.1: 10 m).
    pub room_size: f32,
    /// Robots sharing one training scene (Section 5.1: 3); with `robots_min`, the most.
    pub robots: usize,
    /// Not in the paper. When set, every episode draws its robot count uniformly from
    /// `robots_min..=robots` (the in-training evaluation too, from its own seeded stream), so
    /// one policy sees the 2-, 3- and 4-robot scenes it is evaluated on. Unset (the default):
    /// every episode has exactly `robots` robots, as in the paper.
    pub robots_min: Option<usize>,
    /// Not in the paper. The probability that an episode is an encounter: every robot's
    /// straight path to its goal runs through one meeting point, at about the same time
    /// (`actor/src/sim/layout.rs`). In `[0, 1]`; 0 (the default) keeps the paper's free
    /// placement and its random stream. The in-training evaluation draws encounters at the
    /// same rate, so its episodes test what the runs are trained for.
    pub encounter_rate: f32,
    /// Radius of each robot's disc in metres; the other robots' lidars see this disc.
    pub robot_radius: f32,
    /// Simulation time step in seconds (the ROS pipeline acted every 0.1 s).
    pub dt: f32,
    /// Minimum linear velocity v_min in m/s (Table 3).
    pub v_min: f32,
    /// Maximum linear velocity v_max in m/s (Table 3).
    pub v_max: f32,
    /// Minimum angular velocity ω_min in rad/s (Table 3).
    pub omega_min: f32,
    /// Maximum angular velocity ω_max in rad/s (Table 3).
    pub omega_max: f32,
    /// Lidar range cap in metres.
    pub lidar_range: f32,
    /// Goal reached when the distance to it is below this, η_δ in metres.
    pub goal_threshold: f32,
    /// Episode length limit in scene steps (Table 3: 500).
    pub max_episode_steps: u32,
    /// Number of randomly placed boxes per episode.
    pub boxes: usize,
    /// Range of a box's half extent along each of its axes, metres.
    pub box_half_extent: [f32; 2],
    /// Number of randomly placed cylinders per episode.
    pub cylinders: usize,
    /// Range of a cylinder's radius, metres.
    pub cylinder_radius: [f32; 2],
    /// Free space required around a start position: distance from the robot's centre to any
    /// obstacle or wall surface, metres. Above η_c so that no robot starts in collision.
    pub start_clearance: f32,
    /// Free space required around a goal: distance from the goal to any obstacle or wall, m.
    pub goal_clearance: f32,
    /// Minimum distance between the centres of two robots' starts, and between two goals, m.
    pub agent_spacing: f32,
}

impl SimConfig {
    /// The fewest and the most robots of a training episode: `(robots, robots)` unless
    /// `robots_min` is set.
    pub fn robot_counts(&self) -> (usize, usize) {
        (self.robots_min.unwrap_or(self.robots), self.robots)
    }

    /// The robot count of a training episode for logs: `3`, or `2..=4` with `robots_min`.
    pub fn robots_label(&self) -> String {
        match self.robot_counts() {
            (lo, hi) if lo < hi => format!("{lo}..={hi}"),
            (_, hi) => hi.to_string(),
        }
    }
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            room_size: 10.0,
            robots: 3,
            robots_min: None,
            encounter_rate: 0.0,
            robot_radius: 0.2,
            dt: 0.1,
            v_min: 0.0,
            v_max: 0.5,
            omega_min: -1.0,
            omega_max: 1.0,
            lidar_range: 10.0,
            goal_threshold: 0.3,
            max_episode_steps: 500,
            boxes: 3,
            box_half_extent: [0.25, 0.75],
            cylinders: 3,
            cylinder_radius: [0.2, 0.5],
            start_clearance: 0.6,
            goal_clearance: 0.5,
            agent_spacing: 1.0,
        }
    }
}

/// Agents in training scenes that are not learning (not in the paper; its closing section
/// names them as the next step): machinery that follows a route and never yields, and walkers
/// that avoid each other with ORCA (`actor/src/sim/{machinery,walkers}.rs`). Counts are drawn
/// per episode, uniformly in `[lo, hi]`; the default, none, keeps the paper's scenes and
/// their random streams. Robots see them through their lidars and as edges (Eq. 6, from the
/// pose and velocity a robot could measure), and a collision with one ends a robot's episode
/// like any other.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StrangersConfig {
    /// Machines per episode, `[lo, hi]`.
    pub machinery: [usize; 2],
    /// A machine's speed, drawn in `[lo, hi]` m/s.
    pub machinery_speed: [f32; 2],
    /// A machine's turn-rate limit, rad/s.
    pub machinery_omega_max: f32,
    /// A machine's box footprint, `[length, width]` in metres (a small loader: 0.8 × 0.5).
    pub machinery_size: [f32; 2],
    /// Waypoints of a machine's random route (driven back and forth).
    pub machinery_waypoints: usize,
    /// Seconds a machine stands at each waypoint, drawn in `[lo, hi]`.
    pub machinery_wait_s: [f32; 2],
    /// Walkers per episode, `[lo, hi]`.
    pub walkers: [usize; 2],
    /// A walker's preferred speed, drawn in `[lo, hi]` m/s.
    pub walker_speed: [f32; 2],
    /// A walker's radius, metres.
    pub walker_radius: f32,
    /// The share of walkers that avoid the robots (the others ignore them: CrowdNav's
    /// "invisible robot"), in `[0, 1]`.
    pub walkers_see_robots: f32,
    /// A density curriculum (0: off, every episode draws from `walkers`): a training scene's
    /// episode `e` draws its walkers in `[lo, lo + ⌈(hi − lo)·e / walkers_ramp_episodes⌉]`, so
    /// the crowd grows from `walkers[0]` to `walkers[1]` over each scene's first this many
    /// episodes. Evaluation and validation episodes draw from the whole range. Not in the
    /// paper; the crowd-navigation literature trains on density curricula.
    pub walkers_ramp_episodes: u64,
    /// The share of training episodes drawn as the crowd suite's (0: none, the paper's rooms):
    /// an empty room, the scene's robots evenly spaced on a 4 m circle each bound for the
    /// opposite point, `walkers` walkers (as ramped) crossing the circle or a square, half
    /// blind to the robots, at 0.8–1.0 m/s (`yana_actor::sim::crowd`); no machinery. Not in
    /// the paper: CrowdNav trains on its test scenario's distribution (other episodes), as
    /// this does on the crowd suite's. In `[0, 1]`.
    pub crowd_episodes: f32,
    /// Walkers of a crowd episode, `[lo, hi]`, grown by `walkers_ramp_episodes` as `walkers`
    /// is; unset: `walkers`. Lets one recipe train the rooms with the standard suite's few
    /// walkers and the crowd episodes with the crowd suite's many. Needs `crowd_episodes`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub crowd_walkers: Option<[usize; 2]>,
}

impl StrangersConfig {
    /// Whether any episode can hold a non-learning agent.
    pub fn any(&self) -> bool {
        self.machinery[1] > 0 || self.walkers[1] > 0 || (self.crowd_episodes > 0.0 && self.crowd_walker_range()[1] > 0)
    }

    /// The walkers' range of a crowd episode: `crowd_walkers`, else `walkers`.
    pub fn crowd_walker_range(&self) -> [usize; 2] {
        self.crowd_walkers.unwrap_or(self.walkers)
    }

    /// The config a training scene's episode `episode` (counting from 0) draws from: this one,
    /// with the upper ends of `walkers` and `crowd_walkers` where `walkers_ramp_episodes` has
    /// them grown to by then.
    pub fn at_episode(&self, episode: u64) -> Self {
        if self.walkers_ramp_episodes == 0 || episode >= self.walkers_ramp_episodes {
            return self.clone();
        }
        let ramp = |[lo, hi]: [usize; 2]| [lo, lo + ((hi - lo) as u64 * episode).div_ceil(self.walkers_ramp_episodes) as usize];
        Self { walkers: ramp(self.walkers), crowd_walkers: self.crowd_walkers.map(ramp), ..self.clone() }
    }
}

impl Default for StrangersConfig {
    fn default() -> Self {
        Self {
            machinery: [0, 0],
            machinery_speed: [0.3, 0.6],
            machinery_omega_max: 1.0,
            machinery_size: [0.8, 0.5],
            machinery_waypoints: 2,
            machinery_wait_s: [0.0, 2.0],
            walkers: [0, 0],
            walker_speed: [0.5, 1.3],
            walker_radius: 0.25,
            walkers_see_robots: 0.5,
            walkers_ramp_episodes: 0,
            crowd_episodes: 0.0,
            crowd_walkers: None,
        }
    }
}

/// Reward of Eqs. (8)–(10), Table 3.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RewardConfig {
    /// r_g: reward for reaching the goal (+100).
    pub goal: f32,
    /// r_c: reward for a collision (−100).
    pub collision: f32,
    /// η_c: collision when the minimum lidar value is below this, metres (0.35).
    pub eta_c: f32,
    /// η_l: width of the band beyond η_c in which closeness to obstacles is penalised, m (1).
    pub eta_l: f32,
    /// β_v: weight of the linear velocity in the immediate reward (1).
    pub beta_v: f32,
    /// β_ω: weight of |ω| in the immediate reward (0.5).
    pub beta_omega: f32,
    /// β_l: weight of the obstacle-closeness penalty r_l (0.5).
    pub beta_l: f32,
    /// Not in the paper: CrowdNav's discomfort distance, metres. A moving robot whose disc
    /// comes closer than this to a walker's is penalised by `discomfort_penalty` per metre
    /// inside it, each step. 0 (the default): off, the paper's reward.
    pub discomfort_m: f32,
    /// Weight of the discomfort term, per metre inside `discomfort_m` (CrowdNav: 0.5 per
    /// metre and second at its 0.25 s step; 0 off).
    pub discomfort_penalty: f32,
    /// Not in the paper: a time penalty, subtracted from a moving robot's reward every step
    /// (issue #42: in a crowd the paper's reward pays nothing for waiting, so a robot learned
    /// to stand still until the timeout rather than risk a collision). 0 (the default): off.
    pub step_penalty: f32,
    /// Not in the paper: CrowdNav++'s intrusion penalty on the strangers' predicted positions.
    /// A moving robot whose disc overlaps a machine's or walker's footprint where it will be
    /// at constant velocity after `yana_shared::PREDICTION_HORIZONS_S[k]` (1 s, 2 s) loses
    /// `intrusion_penalty / 2^(k+1)` that step, for the earliest such horizon: standing in a
    /// stranger's way costs before the collision does (a blind walker does not step aside).
    /// 0 (the default): off.
    pub intrusion_penalty: f32,
}

impl Default for RewardConfig {
    fn default() -> Self {
        Self { goal: 100.0, collision: -100.0, eta_c: 0.35, eta_l: 1.0, beta_v: 1.0, beta_omega: 0.5, beta_l: 0.5, discomfort_m: 0.0, discomfort_penalty: 0.0, step_penalty: 0.0, intrusion_penalty: 0.0 }
    }
}

/// The goal-distance curriculum of Section 5.3.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CurriculumConfig {
    /// Starting max goal distance from the robot's start, metres (1.5).
    pub start: f32,
    /// Final max goal distance, metres (4.5).
    pub end: f32,
    /// Increment of the max goal distance each time a robot reaches its goal, metres (0.1).
    pub increment: f32,
}

impl Default for CurriculumConfig {
    fn default() -> Self {
        Self { start: 1.5, end: 4.5, increment: 0.1 }
    }
}

/// Exploration of Section 5.3: decaying Gaussian noise plus occasional uniform actions.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExplorationConfig {
    /// p of Eq. (7): probability of a uniformly random action in a step (0.1).
    pub random_action_prob: f32,
    /// Starting variance of the Gaussian action noise, in normalised action units (1).
    pub noise_start: f32,
    /// Final variance of the Gaussian action noise (0.1).
    pub noise_end: f32,
    /// Decrement of the variance per scene step (0.0001).
    pub noise_decrement: f32,
}

impl Default for ExplorationConfig {
    fn default() -> Self {
        Self { random_action_prob: 0.1, noise_start: 1.0, noise_end: 0.1, noise_decrement: 1e-4 }
    }
}

/// The TD3 learner: networks, replay and update (Sections 4, 4.2, Table 3).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Td3Config {
    /// Use the edge embedder (YANA). `false` gives the ablation of Section 6 (YA(n)A, TD3):
    /// the decoders see only the 400 node features.
    pub edge_embedder: bool,
    /// Append a one-hot of what each edge is (robot, machine, walker) to the paper's 7 edge
    /// values (`false`, the paper's 7). Not in the paper: a robot running the same policy
    /// yields, a machine never does. Needs the edge embedder.
    pub edge_types: bool,
    /// Append to each edge where the other agent will be at constant velocity after 1 s and
    /// 2 s, in the ego's frame (4 values, `yana_shared::PREDICTION_HORIZONS_S`; `false`).
    /// Not in the paper: CrowdNav++ (Liu et al., ICRA 2023) gives its network the humans'
    /// predicted positions. Needs the edge embedder.
    pub edge_prediction: bool,
    /// Aggregate the other agents' edge embeddings by attention (a softmax over one learned
    /// score of each embedding, then the weighted sum) instead of the paper's max (`false`).
    /// Not in the paper: SARL (Chen et al., ICRA 2019) pools the humans by attention, against
    /// max pooling. Needs the edge embedder.
    pub edge_attention: bool,
    /// γ: discount factor (0.99).
    pub gamma: f32,
    /// Scenes per batch (60); each yields one ego sample per agent still driving.
    pub batch_scenes: usize,
    /// τ: soft target update rate (0.005).
    pub tau: f32,
    /// Standard deviation of the target policy smoothing noise (0.2).
    pub policy_noise: f32,
    /// Clip of the target policy smoothing noise (0.5, TD3's default).
    pub noise_clip: f32,
    /// The actor and the targets are updated every this many critic updates (2).
    pub policy_delay: u32,
    /// Adam learning rate of the actor. 1e-3: the authors' TD3 navigation code uses
    /// PyTorch's Adam default for both networks; the paper names none.
    pub actor_lr: f64,
    /// Adam learning rate of the critics (1e-3, as the actor's).
    pub critic_lr: f64,
    /// Replay capacity in whole-scene transitions; the oldest are overwritten (1e6).
    pub replay_capacity: usize,
    /// Weight of a penalty on the squared actor output before its tanh, added to the actor
    /// loss (0.01). Not in the paper, which trains with 0: without it, Adam drove the tanh
    /// into saturation within about 2,000 updates here (mean |pre-tanh| 9 after 2,000 and 24
    /// after 4,500 updates), where its gradient vanishes and the policy stays at the action
    /// bounds for good (a paper-exact run evaluated 0 % success, 100 % timeouts, for 6 epochs;
    /// with 0.01, 87 % success and no collision at epoch 9). Set 0 for the paper's loss.
    pub preactivation_l2: f32,
    /// Critic updates during which only the critics learn (0): no actor step, the target
    /// critics still follow every `policy_delay` updates. For a run whose actor starts trained
    /// (`train.init_actor`) beside fresh critics, whose first gradients would otherwise undo
    /// it. Not in the paper.
    pub critic_warmup: u64,
    /// TD3+BC's α (Fujimoto and Gu 2021; absent: off, the paper's loss): the actor's loss
    /// becomes `−λ·mean Q1(s, π(s)) + mean ‖π(s) − a‖²` with `λ = α / mean |Q1(s, π(s))|` (of
    /// the batch, not differentiated), `a` the batch's own actions. Holds a warm-started actor
    /// near what its data did while its critics are new; TD3+BC's default is 2.5.
    pub bc_alpha: Option<f32>,
}

impl Default for Td3Config {
    fn default() -> Self {
        Self {
            edge_embedder: true,
            edge_types: false,
            edge_prediction: false,
            edge_attention: false,
            gamma: 0.99,
            batch_scenes: 60,
            tau: 0.005,
            policy_noise: 0.2,
            noise_clip: 0.5,
            policy_delay: 2,
            actor_lr: 1e-3,
            critic_lr: 1e-3,
            replay_capacity: 1_000_000,
            preactivation_l2: 0.01,
            critic_warmup: 0,
            bc_alpha: None,
        }
    }
}

/// Schedule of a training run (Table 3).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainConfig {
    /// Seed of every random stream of the run (42).
    pub seed: u64,
    /// Number of epochs (100).
    pub epochs: u32,
    /// Scene steps per epoch (5000).
    pub steps_per_epoch: u64,
    /// Total scene steps of the run; `epochs × steps_per_epoch` when absent.
    pub total_steps: Option<u64>,
    /// Start the actor (and its target) from a saved actor instead of fresh weights: a model
    /// directory holding `actor.bpk` and `model.toml` (e.g. `results/models/yana`) or a run
    /// directory (its `best/`), relative to the working directory; its variant must be
    /// `td3.edge_embedder`'s. The critics start fresh (see `td3.critic_warmup`); a resumed run
    /// takes everything from its own checkpoint instead. Absent: fresh weights (the paper).
    pub init_actor: Option<PathBuf>,
}

impl TrainConfig {
    /// Scene steps the run trains for.
    pub fn total_steps(&self) -> u64 {
        self.total_steps.unwrap_or(self.epochs as u64 * self.steps_per_epoch)
    }

    /// Epochs the run has: `epochs`, or as many (the last possibly partial) as `total_steps`
    /// makes.
    pub fn epochs_total(&self) -> u32 {
        match self.total_steps {
            None => self.epochs,
            Some(t) => t.div_ceil(self.steps_per_epoch).max(1) as u32,
        }
    }
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self { seed: 42, epochs: 100, steps_per_epoch: 5000, total_steps: None, init_actor: None }
    }
}

/// Keeps learning and acting in step: the ratio of learner updates to scene steps inserted
/// into replay stays within a tolerance of a target, whichever process is faster.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RateConfig {
    /// Enforce the ratio. Off, actors and learner each run as fast as they can (benchmarks).
    pub enabled: bool,
    /// Target TD3 updates per inserted scene step (1: the paper trains one batch per step).
    pub updates_per_step: f64,
    /// How many scene steps either side may run ahead of the target before it waits.
    pub tolerance_steps: u64,
    /// Scene steps in replay before the first update.
    pub learning_starts: u64,
}

impl Default for RateConfig {
    fn default() -> Self {
        Self { enabled: true, updates_per_step: 1.0, tolerance_steps: 1000, learning_starts: 500 }
    }
}

/// How the processes of a run work together.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RunnerConfig {
    /// Actor processes on this host. 0 only on a learner host whose actors run on other
    /// hosts (`launcher --role learner --listen ...`).
    pub actors: usize,
    /// The learner broadcasts actor weights every this many updates (K).
    pub weights_every: u64,
    /// An actor publishes its transitions in batches of up to this many scene steps (it also
    /// flushes before it waits, at the end of an episode and when it stops).
    pub flush_steps: usize,
    /// The learner logs update metrics every this many updates.
    pub metrics_every: u64,
    /// Seeded episodes of the evaluation after each epoch (deterministic policy, goals at the
    /// curriculum's final distance).
    pub eval_episodes: u32,
    /// The checkpoint choice at the end of a run (`launcher select`): the epochs with the
    /// best `select_candidates` evaluation scores (and the last epoch) are scored again on
    /// `select_episodes` validation episodes of their own (drawn like training, never the
    /// test scenarios), and the best of them becomes `best/`. 0 keeps the evaluator's choice.
    pub select_candidates: u32,
    /// Validation episodes per candidate of the checkpoint choice (each run's
    /// `selection.csv` states the standard error of every score and of the chosen one's
    /// lead). They are cheap: 100 episodes of the encounter recipe took 0.8 s on 2 cores.
    pub select_episodes: u32,
    /// After a run finishes (and `best/` is chosen): check `best/` on a short fixed suite of
    /// test episodes beside the recommended model's figures on the same episodes, and print
    /// the comparison (`launcher check`; about a minute on 2 cores). Never a choice.
    pub end_check: bool,
    /// A process that sends nothing for this many seconds is treated as hung: the launcher
    /// kills it and restarts it like a crashed one (the learner's heartbeat is its progress
    /// message, an actor's its reports).
    pub heartbeat_timeout_s: f64,
    /// No scene-step progress (steps inserted or updates made) for this many seconds while
    /// every process is alive is a stall: the launcher logs what each side waits for (the
    /// rate limiter's state), restarts the side that is stuck, and stops the run with an
    /// error if it stalls again without progress in between.
    pub progress_timeout_s: f64,
    /// A multi-host run's patience with a lost link, seconds: an actor host whose learner
    /// host has been unreachable this long stops with an error (exit status 1; its gateway's
    /// is 6); a learner host whose run stands still while an actor host is lost stops with an
    /// error once that host has been lost this long (a checkpoint is kept: `--resume` goes on).
    /// The link itself is back within seconds of the network: an actor host opens a new
    /// session as soon as its learner host answers again.
    pub link_lost_timeout_s: f64,
    /// The replay buffer is checkpointed with the networks every this many epochs (and when
    /// the learner stops); 0 never. A restarted learner refills replay from it and from the
    /// replay journal.
    pub replay_checkpoint_every_epochs: u32,
    /// The replay journal (`checkpoint/journal/`): every transition the learner takes is
    /// appended there and synced to disk before the learner acknowledges it, so a restarted
    /// learner restores its checkpoint plus the journal's tail and loses nothing it
    /// acknowledged. Segments a replay checkpoint covers are removed. Off: a restarted
    /// learner loses what arrived since its last replay checkpoint.
    pub replay_journal: bool,
    /// Group commit of the journal: at most one sync to disk per this many milliseconds;
    /// acknowledgements wait for it.
    pub journal_commit_ms: u64,
    /// Restarts of one process (the learner, the evaluator, or one actor index) allowed within
    /// `restart_window_s`; one more failure stops the run with an error.
    pub max_restarts: u32,
    /// The window of `max_restarts`, seconds.
    pub restart_window_s: f64,
    /// A process is restarted after this delay, seconds, doubled for each further restart
    /// within `restart_window_s`, up to `restart_backoff_max_s`.
    pub restart_backoff_s: f64,
    /// The longest restart delay, seconds.
    pub restart_backoff_max_s: f64,
    /// Threads of the learner's update (rayon): its passes that do not depend on each other
    /// run side by side, and each critic's and the actor's steps split in halves
    /// (`learner/PERF.md`). 2 by default: the default run (`launcher --actors 2`, rate
    /// limiter on) measured 254.9 updates/s with 2 and 130.5 with 1 on this 2-core machine
    /// (150 s of a real run each, `BENCHMARKS.md`): the actors' and evaluator's share of the
    /// cores is small beside the update's.
    pub learner_threads: usize,
}

impl Default for RunnerConfig {
    fn default() -> Self {
        Self {
            actors: 2,
            weights_every: 50,
            flush_steps: 16,
            metrics_every: 100,
            eval_episodes: 10,
            select_candidates: 5,
            select_episodes: 1000,
            end_check: true,
            heartbeat_timeout_s: 30.0,
            progress_timeout_s: 120.0,
            link_lost_timeout_s: 600.0,
            replay_checkpoint_every_epochs: 5,
            replay_journal: true,
            journal_commit_ms: 50,
            max_restarts: 5,
            restart_window_s: 60.0,
            restart_backoff_s: 0.5,
            restart_backoff_max_s: 30.0,
            learner_threads: 2,
        }
    }
}

/// The stranger shield (not in the paper; off by default).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ShieldConfig {
    /// Drive the trained policy through the stranger shield (`actor/src/shield.rs`: where the
    /// policy's command would run into a machine or a walker within ORCA's look-ahead, ORCA's
    /// velocity nearest it instead) in the run's evaluations, so that `best/` is chosen
    /// shielded and its `model.toml` says `shield = true`, which `launcher eval`, `validate`
    /// and `check` then honour. The actors explore without it unless `in_training`.
    pub enabled: bool,
    /// The actors explore through it too: the transitions hold the shielded actions (the
    /// critics learn the value of what the robots did). Needs `enabled`.
    pub in_training: bool,
    /// It steps in for the other robots too (reciprocally: each of two robots in conflict
    /// takes half), not for the machinery and walkers only; `best/model.toml` then says
    /// `shield_robots = true`. Needs `enabled`.
    pub robots: bool,
    /// Where it acts at all (strangers about, or other robots under `robots`), it steps in for
    /// the room's walls and obstacles too: a command that would run into one within ORCA's
    /// 1 s obstacle look-ahead is replaced as one that runs into a stranger is;
    /// `best/model.toml` then says `shield_room = true`. Needs `enabled`.
    pub room: bool,
}

/// A whole run's configuration: one TOML file, one section per concern.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RunConfig {
    /// The simulator.
    pub sim: SimConfig,
    /// Machinery and walkers in the training scenes.
    pub strangers: StrangersConfig,
    /// The reward.
    pub reward: RewardConfig,
    /// The goal-distance curriculum.
    pub curriculum: CurriculumConfig,
    /// Exploration noise.
    pub exploration: ExplorationConfig,
    /// The TD3 learner.
    pub td3: Td3Config,
    /// The schedule.
    pub train: TrainConfig,
    /// The update-to-step ratio.
    pub rate: RateConfig,
    /// Processes and their cadence.
    pub runner: RunnerConfig,
    /// Sensor noise, latency, loss and perceived edges (not in the paper; all off by default).
    pub observation: ObservationConfig,
    /// The stranger shield between the policy and the wheels (not in the paper; off).
    pub shield: ShieldConfig,
}

/// Why a configuration was refused.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read config file {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The TOML is malformed, has an unknown key or a value of the wrong type.
    #[error("config file {path}: {message}")]
    Parse {
        /// The file.
        path: String,
        /// The parser's message, which names the key and the line.
        message: String,
    },
    /// A value is out of its range.
    #[error("config {origin}: field `{field}` {problem}")]
    Invalid {
        /// The file, or `built-in defaults`.
        origin: String,
        /// Dotted path of the field, e.g. `sim.v_max`.
        field: String,
        /// What is wrong with it.
        problem: String,
    },
}

impl RunConfig {
    /// Reads, parses and validates a TOML file.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let shown = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|source| ConfigError::Read { path: shown.clone(), source })?;
        Self::from_toml(&text, &shown)
    }

    /// The file's configuration, or the embedded defaults (Table 3) when there is no file:
    /// what every `--config` option of the launcher means.
    pub fn load_or_default(path: Option<&Path>) -> Result<Self, ConfigError> {
        path.map_or_else(|| Ok(Self::default()), Self::load)
    }

    /// Parses and validates TOML text; `origin` names it in errors.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let cfg: Self = toml::from_str(text)
            .map_err(|e| ConfigError::Parse { path: origin.to_string(), message: e.to_string() })?;
        cfg.validate(origin)?;
        Ok(cfg)
    }

    /// Every floating-point value of the configuration with its dotted path (`sim.v_max`,
    /// `sim.box_half_extent[1]`), read through serde so that a new field is never missed.
    pub fn floats(&self) -> Vec<(String, f64)> {
        fn walk(prefix: &str, v: &toml::Value, out: &mut Vec<(String, f64)>) {
            match v {
                toml::Value::Float(f) => out.push((prefix.to_string(), *f)),
                toml::Value::Array(a) => a.iter().enumerate().for_each(|(i, x)| walk(&format!("{prefix}[{i}]"), x, out)),
                toml::Value::Table(t) => t.iter().for_each(|(k, x)| walk(&if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") }, x, out)),
                _ => {}
            }
        }
        let mut out = Vec::new();
        if let Ok(v) = toml::Value::try_from(self) {
            walk("", &v, &mut out);
        }
        out
    }

    /// The configuration as TOML, as written into a run directory.
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("a RunConfig always serialises")
    }

    /// Checks every range; `origin` names the source in errors.
    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        let err = |field: &str, problem: String| {
            Err(ConfigError::Invalid { origin: origin.to_string(), field: field.to_string(), problem })
        };
        for (field, v) in self.floats() {
            if !v.is_finite() {
                return err(&field, format!("must be a finite number, got {v}"));
            }
        }
        let positive: [(&'static str, f32); 8] = [
            ("sim.room_size", self.sim.room_size),
            ("sim.robot_radius", self.sim.robot_radius),
            ("sim.dt", self.sim.dt),
            ("sim.lidar_range", self.sim.lidar_range),
            ("sim.goal_threshold", self.sim.goal_threshold),
            ("reward.eta_c", self.reward.eta_c),
            ("curriculum.start", self.curriculum.start),
            ("td3.tau", self.td3.tau),
        ];
        for (field, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return err(field, format!("must be a positive number, got {v}"));
            }
        }
        let w = &self.reward;
        for (field, v, term) in [
            ("reward.discomfort_m", w.discomfort_m, "the discomfort term"),
            ("reward.discomfort_penalty", w.discomfort_penalty, "the discomfort term"),
            ("reward.intrusion_penalty", w.intrusion_penalty, "the intrusion penalty"),
            ("reward.step_penalty", w.step_penalty, "the time penalty"),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return err(field, format!("must be ≥ 0 (0 turns {term} off), got {v}"));
            }
        }
        let s = &self.sim;
        if s.robots == 0 || s.robots > MAX_AGENTS {
            return err("sim.robots", format!("must be in 1..={MAX_AGENTS}, got {}", s.robots));
        }
        if let Some(lo) = s.robots_min
            && !(1..=s.robots).contains(&lo)
        {
            return err("sim.robots_min", format!("must be in 1..=sim.robots ({}), got {lo}", s.robots));
        }
        if !(0.0..=1.0).contains(&s.encounter_rate) {
            return err("sim.encounter_rate", format!("must be a probability in [0, 1], got {}", s.encounter_rate));
        }
        if !(s.v_min <= s.v_max) {
            return err("sim.v_min", format!("must not exceed sim.v_max ({} > {})", s.v_min, s.v_max));
        }
        if !(s.omega_min <= s.omega_max) {
            return err("sim.omega_min", format!("must not exceed sim.omega_max ({} > {})", s.omega_min, s.omega_max));
        }
        if s.max_episode_steps == 0 {
            return err("sim.max_episode_steps", "must be at least 1".into());
        }
        for (field, [lo, hi]) in [("sim.box_half_extent", s.box_half_extent), ("sim.cylinder_radius", s.cylinder_radius)] {
            if !(lo > 0.0 && lo <= hi && hi < s.room_size / 4.0) {
                return err(field, format!("must be [lo, hi] with 0 < lo <= hi < room_size/4, got [{lo}, {hi}]"));
            }
        }
        if !(s.start_clearance >= self.reward.eta_c && s.start_clearance.is_finite()) {
            return err("sim.start_clearance", format!("must be at least reward.eta_c ({}) so no robot starts in collision, got {}", self.reward.eta_c, s.start_clearance));
        }
        if !(s.agent_spacing > s.robot_radius + self.reward.eta_c && s.agent_spacing.is_finite()) {
            return err("sim.agent_spacing", format!("must exceed robot_radius + reward.eta_c ({}) so no robot starts in collision, got {}", s.robot_radius + self.reward.eta_c, s.agent_spacing));
        }
        if !(s.goal_clearance >= 0.0 && s.goal_clearance.is_finite()) {
            return err("sim.goal_clearance", format!("must be non-negative, got {}", s.goal_clearance));
        }
        let g = &self.strangers;
        let crowd = g.crowd_walkers.map(|r| ("strangers.crowd_walkers", r));
        for (field, [lo, hi]) in [("strangers.machinery", g.machinery), ("strangers.walkers", g.walkers)].into_iter().chain(crowd) {
            if lo > hi {
                return err(field, format!("must be [lo, hi] with lo <= hi, got [{lo}, {hi}]"));
            }
        }
        if g.machinery[1] + g.walkers[1] > MAX_STRANGERS {
            return err("strangers.walkers", format!("machinery and walkers together must be at most {MAX_STRANGERS}, got up to {} + {}", g.machinery[1], g.walkers[1]));
        }
        for (field, [lo, hi]) in [("strangers.machinery_speed", g.machinery_speed), ("strangers.walker_speed", g.walker_speed), ("strangers.machinery_size", [g.machinery_size[1], g.machinery_size[0]])] {
            if !(lo > 0.0 && lo <= hi) {
                return err(field, format!("must be positive with the first at most the second, got [{lo}, {hi}]"));
            }
        }
        if !(g.machinery_size[0] < s.room_size / 2.0) {
            return err("strangers.machinery_size", format!("a machine must be shorter than half the room, got {} m", g.machinery_size[0]));
        }
        if !(g.machinery_wait_s[0] >= 0.0 && g.machinery_wait_s[0] <= g.machinery_wait_s[1]) {
            return err("strangers.machinery_wait_s", format!("must be [lo, hi] with 0 <= lo <= hi, got {:?}", g.machinery_wait_s));
        }
        if g.machinery_waypoints < 2 {
            return err("strangers.machinery_waypoints", format!("a route needs at least 2 waypoints, got {}", g.machinery_waypoints));
        }
        if !(g.machinery_omega_max > 0.0) {
            return err("strangers.machinery_omega_max", format!("must be positive, got {}", g.machinery_omega_max));
        }
        if !(g.walker_radius > 0.0 && g.walker_radius < 1.0) {
            return err("strangers.walker_radius", format!("must be in (0, 1) m, got {}", g.walker_radius));
        }
        if !(0.0..=1.0).contains(&g.walkers_see_robots) {
            return err("strangers.walkers_see_robots", format!("must be a share in [0, 1], got {}", g.walkers_see_robots));
        }
        if !(0.0..=1.0).contains(&g.crowd_episodes) {
            return err("strangers.crowd_episodes", format!("must be a share in [0, 1], got {}", g.crowd_episodes));
        }
        if let Some([lo, hi]) = g.crowd_walkers {
            if hi > MAX_STRANGERS {
                return err("strangers.crowd_walkers", format!("must be at most {MAX_STRANGERS} walkers, got [{lo}, {hi}]"));
            }
            if g.crowd_episodes == 0.0 {
                return err("strangers.crowd_walkers", "sets the walkers of crowd episodes, and strangers.crowd_episodes = 0 draws none".to_string());
            }
        }
        let c = &self.curriculum;
        if !(c.end >= c.start && c.increment >= 0.0 && c.end.is_finite()) {
            return err("curriculum.end", format!("must be >= curriculum.start with a non-negative increment, got start {} end {} increment {}", c.start, c.end, c.increment));
        }
        let e = &self.exploration;
        if !(0.0..=1.0).contains(&e.random_action_prob) {
            return err("exploration.random_action_prob", format!("must be in [0, 1], got {}", e.random_action_prob));
        }
        if !(e.noise_start >= e.noise_end && e.noise_end >= 0.0 && e.noise_decrement >= 0.0) {
            return err("exploration.noise_start", format!("need noise_start >= noise_end >= 0 and noise_decrement >= 0, got {} {} {}", e.noise_start, e.noise_end, e.noise_decrement));
        }
        let t = &self.td3;
        if !(0.0..=1.0).contains(&t.gamma) {
            return err("td3.gamma", format!("must be in [0, 1], got {}", t.gamma));
        }
        if t.tau > 1.0 {
            return err("td3.tau", format!("must be in (0, 1], got {}", t.tau));
        }
        if t.batch_scenes == 0 {
            return err("td3.batch_scenes", "must be at least 1".into());
        }
        if t.policy_delay == 0 {
            return err("td3.policy_delay", "must be at least 1".into());
        }
        if !(t.policy_noise >= 0.0 && t.noise_clip >= 0.0) {
            return err("td3.policy_noise", "policy_noise and noise_clip must be non-negative".into());
        }
        for (field, lr) in [("td3.actor_lr", t.actor_lr), ("td3.critic_lr", t.critic_lr)] {
            if !(lr > 0.0 && lr.is_finite()) {
                return err(field, format!("must be a positive number, got {lr}"));
            }
        }
        if t.replay_capacity == 0 {
            return err("td3.replay_capacity", "must be at least 1".into());
        }
        for (field, on, what) in [
            ("td3.edge_types", t.edge_types, "edge types are features of the edge embedder's input: they need"),
            ("td3.edge_prediction", t.edge_prediction, "predicted positions are features of the edge embedder's input: they need"),
            ("td3.edge_attention", t.edge_attention, "attention is the edge embedder's aggregation: it needs"),
        ] {
            if on && !t.edge_embedder {
                return err(field, format!("{what} td3.edge_embedder = true"));
            }
        }
        if self.shield.robots && !self.shield.enabled {
            return err("shield.robots", "a shield for the other robots too needs shield.enabled = true".into());
        }
        if self.shield.room && !self.shield.enabled {
            return err("shield.room", "a shield for the room too needs shield.enabled = true".into());
        }
        if self.shield.in_training && !self.shield.enabled {
            return err("shield.in_training", "training behind the stranger shield needs shield.enabled = true (the run's evaluations and best/ use it too)".into());
        }
        if self.train.steps_per_epoch == 0 {
            return err("train.steps_per_epoch", "must be at least 1".into());
        }
        if self.train.total_steps() == 0 {
            return err("train.total_steps", "the run must have at least 1 step (train.epochs or train.total_steps)".into());
        }
        let r = &self.rate;
        if !(r.updates_per_step > 0.0 && r.updates_per_step.is_finite()) {
            return err("rate.updates_per_step", format!("must be a positive number, got {}", r.updates_per_step));
        }
        if r.learning_starts < self.td3.batch_scenes as u64 {
            return err("rate.learning_starts", format!("must be at least td3.batch_scenes ({}), got {}", self.td3.batch_scenes, r.learning_starts));
        }
        if r.enabled && r.tolerance_steps < r.learning_starts {
            return err("rate.tolerance_steps", format!("must be at least rate.learning_starts ({}) or the run cannot start, got {}", r.learning_starts, r.tolerance_steps));
        }
        let n = &self.runner;
        // 0 is for a learner host whose actors all run on other hosts; the launcher refuses it
        // for a single-host run.
        if n.actors > crate::ipc::MAX_ACTORS {
            return err("runner.actors", format!("must be in 0..={}, got {}", crate::ipc::MAX_ACTORS, n.actors));
        }
        if n.weights_every == 0 || n.metrics_every == 0 {
            return err("runner.weights_every", "runner.weights_every and runner.metrics_every must be at least 1".into());
        }
        if n.flush_steps == 0 || n.flush_steps > crate::ipc::MAX_TRANSITION_BATCH {
            return err("runner.flush_steps", format!("must be in 1..={}, got {}", crate::ipc::MAX_TRANSITION_BATCH, n.flush_steps));
        }
        // Seconds the launcher turns into durations: positive, and at most a year.
        const YEAR_S: f64 = 365.0 * 24.0 * 3600.0;
        for (field, v) in [
            ("runner.heartbeat_timeout_s", n.heartbeat_timeout_s),
            ("runner.progress_timeout_s", n.progress_timeout_s),
            ("runner.link_lost_timeout_s", n.link_lost_timeout_s),
            ("runner.restart_window_s", n.restart_window_s),
            ("runner.restart_backoff_max_s", n.restart_backoff_max_s),
        ] {
            if !(v > 0.0 && v <= YEAR_S) {
                return err(field, format!("must be a positive number of seconds, at most {YEAR_S} (a year), got {v}"));
            }
        }
        if !(n.restart_backoff_s >= 0.0 && n.restart_backoff_s <= n.restart_backoff_max_s) {
            return err("runner.restart_backoff_s", format!("must be in [0, runner.restart_backoff_max_s ({})], got {}", n.restart_backoff_max_s, n.restart_backoff_s));
        }
        if !(1..=60_000).contains(&n.journal_commit_ms) {
            return err("runner.journal_commit_ms", format!("must be in 1..=60000, got {}", n.journal_commit_ms));
        }
        if !(1..=256).contains(&n.learner_threads) {
            return err("runner.learner_threads", format!("must be in 1..=256, got {}", n.learner_threads));
        }
        if let Some((field, problem)) = self.observation.problem() {
            return err(field, problem);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_table_3_and_valid() {
        let c = RunConfig::default();
        c.validate("defaults").expect("defaults are valid");
        assert_eq!((c.reward.goal, c.reward.collision, c.reward.eta_l, c.reward.eta_c), (100.0, -100.0, 1.0, 0.35));
        assert_eq!((c.reward.beta_v, c.reward.beta_omega, c.reward.beta_l), (1.0, 0.5, 0.5));
        assert_eq!((c.train.epochs, c.train.steps_per_epoch, c.sim.max_episode_steps, c.train.seed), (100, 5000, 500, 42));
        assert_eq!((c.td3.gamma, c.td3.batch_scenes, c.td3.tau, c.td3.policy_noise), (0.99, 60, 0.005, 0.2));
        assert_eq!((c.sim.v_min, c.sim.v_max, c.sim.omega_min, c.sim.omega_max), (0.0, 0.5, -1.0, 1.0));
        assert_eq!((c.exploration.random_action_prob, c.curriculum.start, c.curriculum.end, c.curriculum.increment), (0.1, 1.5, 4.5, 0.1));
        assert_eq!((c.exploration.noise_start, c.exploration.noise_end, c.exploration.noise_decrement), (1.0, 0.1, 1e-4));
    }

    #[test]
    fn toml_round_trip_and_partial_files() {
        let c = RunConfig::default();
        assert_eq!(RunConfig::from_toml(&c.to_toml(), "x").expect("round trip"), c);
        let p = RunConfig::from_toml("[sim]\nrobots = 4\n", "p.toml").expect("partial");
        assert_eq!(p.sim.robots, 4);
        assert_eq!(p.td3, Td3Config::default());
    }

    #[test]
    fn the_density_curriculum_grows_the_walkers_upper_end() {
        let mut g = StrangersConfig { walkers: [1, 13], walkers_ramp_episodes: 4, ..StrangersConfig::default() };
        let ends: Vec<[usize; 2]> = (0..6).map(|e| g.at_episode(e).walkers).collect();
        assert_eq!(ends, [[1, 1], [1, 4], [1, 7], [1, 10], [1, 13], [1, 13]]);
        assert_eq!(g.at_episode(2).machinery, g.machinery, "nothing else changes");
        g.walkers_ramp_episodes = 0;
        assert_eq!(g.at_episode(0), g, "off: the whole range from the start");
        let cfg = RunConfig::from_toml("[strangers]\nwalkers = [0, 10]\nwalkers_ramp_episodes = 300\n", "ramp.toml").expect("parses");
        assert_eq!(cfg.strangers.at_episode(150).walkers, [0, 5]);
        assert_eq!(cfg.strangers.at_episode(150).crowd_walkers, None, "unset stays unset: the crowds take walkers' ramp");
        let text = "[strangers]\nwalkers = [0, 4]\ncrowd_walkers = [1, 14]\ncrowd_episodes = 0.5\nwalkers_ramp_episodes = 300\n";
        let cfg = RunConfig::from_toml(text, "ramp.toml").expect("parses");
        let half = cfg.strangers.at_episode(150);
        assert_eq!((half.walkers, half.crowd_walkers, half.crowd_walker_range()), ([0, 2], Some([1, 8]), [1, 8]), "both ranges grow together");
        assert_eq!(cfg.strangers.at_episode(300), cfg.strangers);
        assert_eq!(RunConfig::from_toml(&cfg.to_toml(), "x").expect("round trip"), cfg);
    }

    #[test]
    fn bad_files_name_the_file_and_the_field() {
        let e = RunConfig::from_toml("[sim]\nrobotz = 4\n", "bad.toml").unwrap_err().to_string();
        assert!(e.contains("bad.toml") && e.contains("robotz"), "{e}");
        let e = RunConfig::from_toml("[td3]\nbatch_scenes = \"many\"\n", "bad.toml").unwrap_err().to_string();
        assert!(e.contains("bad.toml") && e.contains("batch_scenes"), "{e}");
        let e = RunConfig::from_toml("[sim]\nv_min = 1.0\n", "bad.toml").unwrap_err().to_string();
        assert!(e.contains("bad.toml") && e.contains("sim.v_min"), "{e}");
        let e = RunConfig::from_toml(&format!("[sim]\nrobots = {}\n", MAX_AGENTS + 1), "bad.toml").unwrap_err().to_string();
        assert!(e.contains("sim.robots"), "{e}");
        let e = RunConfig::from_toml("[sim]\nrobots = 3\nrobots_min = 4\n", "bad.toml").unwrap_err().to_string();
        assert!(e.contains("bad.toml") && e.contains("sim.robots_min"), "{e}");
        let e = RunConfig::from_toml("[runner]\nlearner_threads = 0\n", "bad.toml").unwrap_err().to_string();
        assert!(e.contains("bad.toml") && e.contains("runner.learner_threads"), "{e}");
        let e = RunConfig::from_toml("[sim]\nencounter_rate = 1.5\n", "bad.toml").unwrap_err().to_string();
        assert!(e.contains("bad.toml") && e.contains("sim.encounter_rate"), "{e}");
        let e = RunConfig::from_toml("[sim]\nencounter_rate = nan\n", "bad.toml").unwrap_err().to_string();
        assert!(e.contains("sim.encounter_rate"), "{e}");
        let ok = RunConfig::from_toml("[sim]\nrobots = 4\nrobots_min = 2\n", "ok.toml").expect("range");
        assert_eq!(ok.sim.robots_min, Some(2));
        let e = RunConfig::from_toml("[td3]\nbatch_scenes = -1\n", "bad.toml").unwrap_err().to_string();
        assert!(e.contains("batch_scenes"), "{e}");
        let e = RunConfig::from_toml("[td3]\nedge_embedder = false\nedge_types = true\n", "bad.toml").unwrap_err().to_string();
        assert!(e.contains("bad.toml") && e.contains("td3.edge_types"), "{e}");
        let e = RunConfig::from_toml("[td3]\nedge_embedder = false\nedge_prediction = true\n", "bad.toml").unwrap_err().to_string();
        assert!(e.contains("bad.toml") && e.contains("td3.edge_prediction"), "{e}");
        let e = RunConfig::from_toml("[td3]\nedge_embedder = false\nedge_attention = true\n", "bad.toml").unwrap_err().to_string();
        assert!(e.contains("bad.toml") && e.contains("td3.edge_attention") && e.contains("td3.edge_embedder = true"), "{e}");
        let e = RunConfig::from_toml("[shield]\nin_training = true\n", "bad.toml").unwrap_err().to_string();
        assert!(e.contains("bad.toml") && e.contains("shield.in_training"), "{e}");
        let e = RunConfig::from_toml("[shield]\nrobots = true\n", "bad.toml").unwrap_err().to_string();
        assert!(e.contains("bad.toml") && e.contains("shield.robots"), "{e}");
        let e = RunConfig::from_toml("[shield]\nroom = true\n", "bad.toml").unwrap_err().to_string();
        assert!(e.contains("bad.toml") && e.contains("shield.room"), "{e}");
        let ok = RunConfig::from_toml("[shield]\nenabled = true\nin_training = true\n", "ok.toml").expect("both");
        assert!(ok.shield.enabled && ok.shield.in_training);
        let e = RunConfig::load(Path::new("/nonexistent/run.toml")).unwrap_err().to_string();
        assert!(e.contains("/nonexistent/run.toml"), "{e}");
        for (text, field) in [
            ("machinery = [2, 1]", "strangers.machinery"),
            ("walkers = [0, 17]", "strangers.walkers"),
            ("walker_speed = [1.0, 0.5]", "strangers.walker_speed"),
            ("machinery_speed = [0.0, 0.5]", "strangers.machinery_speed"),
            ("machinery_size = [6.0, 0.5]", "strangers.machinery_size"),
            ("machinery_waypoints = 1", "strangers.machinery_waypoints"),
            ("machinery_wait_s = [-1.0, 2.0]", "strangers.machinery_wait_s"),
            ("walker_radius = 0.0", "strangers.walker_radius"),
            ("walkers_see_robots = 1.5", "strangers.walkers_see_robots"),
            ("crowd_episodes = -0.1", "strangers.crowd_episodes"),
            ("crowd_episodes = 0.5\ncrowd_walkers = [3, 2]", "strangers.crowd_walkers"),
            ("crowd_episodes = 0.5\ncrowd_walkers = [0, 17]", "strangers.crowd_walkers"),
            ("crowd_walkers = [1, 14]", "strangers.crowd_walkers"),
            ("loaders = 1", "loaders"),
        ] {
            let e = RunConfig::from_toml(&format!("[strangers]\n{text}\n"), "bad.toml").unwrap_err().to_string();
            assert!(e.contains("bad.toml") && e.contains(field), "{text}: {e}");
        }
        for text in ["intrusion_penalty = -1.0", "intrusion_penalty = inf"] {
            let e = RunConfig::from_toml(&format!("[reward]\n{text}\n"), "bad.toml").unwrap_err().to_string();
            assert!(e.contains("bad.toml") && e.contains("reward.intrusion_penalty"), "{text}: {e}");
        }
        let ok = RunConfig::from_toml("[strangers]\nmachinery = [0, 2]\nwalkers = [1, 6]\n", "ok.toml").expect("strangers");
        assert!(ok.strangers.any() && !RunConfig::default().strangers.any());
    }

    #[test]
    fn every_float_must_be_finite_and_every_duration_in_range() {
        let floats = RunConfig::default().floats();
        assert!(floats.len() > 40, "serde walks every float: {}", floats.len());
        assert!(floats.iter().any(|(k, _)| k == "sim.box_half_extent[1]"));
        // Each float set to inf, -inf or nan is refused, naming that field.
        for (field, _) in &floats {
            let (section, key) = field.split_once('.').expect("dotted");
            for bad in ["inf", "-inf", "nan"] {
                let text = match key.split_once('[') {
                    Some((k, i)) => {
                        let i: usize = i.trim_end_matches(']').parse().expect("index");
                        let vals: Vec<String> = (0..2).map(|j| if j == i { bad.to_string() } else { "0.1".into() }).collect();
                        format!("[{section}]\n{k} = [{}]\n", vals.join(", "))
                    }
                    None => format!("[{section}]\n{key} = {bad}\n"),
                };
                let e = RunConfig::from_toml(&text, "f.toml").expect_err(&text).to_string();
                let name = field.split('[').next().expect("name");
                assert!(e.contains("f.toml") && e.contains(name), "{text}: {e}");
            }
        }
        for (text, field) in [
            ("[runner]\nheartbeat_timeout_s = 1e300\n", "runner.heartbeat_timeout_s"),
            ("[runner]\nprogress_timeout_s = 0\n", "runner.progress_timeout_s"),
            ("[runner]\nlink_lost_timeout_s = -1\n", "runner.link_lost_timeout_s"),
            ("[runner]\nrestart_backoff_s = 100\n", "runner.restart_backoff_s"),
            ("[runner]\njournal_commit_ms = 0\n", "runner.journal_commit_ms"),
        ] {
            let e = RunConfig::from_toml(text, "f.toml").expect_err(text).to_string();
            assert!(e.contains(field), "{text}: {e}");
        }
    }

    #[test]
    fn observation_values_out_of_range_name_the_file_and_the_field() {
        for (text, field) in [
            ("[observation]\nlidar_std_m = -0.1", "observation.lidar_std_m"),
            ("[observation]\nedge_loss = 1.5", "observation.edge_loss"),
            ("[observation]\nedge_latency_steps = 11", "observation.edge_latency_steps"),
            ("[observation]\nedges = \"radar\"", "edges"),
        ] {
            let e = RunConfig::from_toml(text, "noisy.toml").expect_err(text).to_string();
            assert!(e.contains(field) && e.contains("noisy.toml"), "{text}: {e}");
        }
        let cfg = RunConfig::from_toml("[observation]\nedges = \"perceived\"\nedge_latency_steps = 2\nperception_range_m = 4.0", "ok.toml").expect("valid");
        assert_eq!((cfg.observation.edges, cfg.observation.edge_latency_steps), (EdgeSource::Perceived, 2));
        assert_eq!(RunConfig::from_toml(&cfg.to_toml(), "again").expect("round trip"), cfg);
        assert!(RunConfig::default().observation.is_exact(), "the paper's world by default");
    }
}
