//! The command line, parsed by clap and then validated into configs by each subcommand.

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;
pub use crate::train::args::{HostRole, TrainArgs};

/// yana: multi-robot navigation policies trained with TD3 and an edge embedder (YANA).
///
/// Without a subcommand, trains (same options as `launcher train`).
#[derive(Debug, Parser)]
#[command(name = "launcher", version, about, args_conflicts_with_subcommands = true)]
pub struct Cli {
    /// What to do; `train` when absent.
    #[command(subcommand)]
    pub command: Option<Command>,
    /// Options of `train` when no subcommand is given.
    #[command(flatten)]
    pub train: TrainArgs,
    /// More log lines: `-v` debug, `-vv` trace (everything, Zenoh's too). `RUST_LOG`, if set,
    /// decides instead (e.g. `RUST_LOG=info,zenoh=debug`).
    #[arg(short = 'v', long = "verbose", action = clap::ArgAction::Count, global = true)]
    pub verbose: u8,
    /// Fewer log lines: `-q` warnings and errors only, `-qq` errors only. (`--quiet` of
    /// `train` is another thing: no progress bar.)
    #[arg(short = 'q', action = clap::ArgAction::Count, global = true)]
    pub less: u8,
}

/// `-v`/`-q` before a subcommand (`launcher -v eval ...`) moved after it: they are global
/// flags, but clap refuses any option in front of a subcommand here, since the training
/// options there conflict with subcommands.
pub fn hoist_log_flags(args: Vec<std::ffi::OsString>) -> Vec<std::ffi::OsString> {
    use clap::CommandFactory;
    let is_log_flag = |a: &std::ffi::OsString| {
        let a = a.to_string_lossy();
        a == "--verbose" || (a.len() > 1 && a.starts_with('-') && a[1..].chars().all(|c| c == 'v' || c == 'q'))
    };
    let leading = args.iter().skip(1).take_while(|a| is_log_flag(a)).count();
    let Some(next) = args.get(1 + leading) else { return args };
    let command = Cli::command();
    let is_subcommand = command.get_subcommands().any(|c| c.get_name() == next.to_string_lossy());
    if leading == 0 || !is_subcommand {
        return args;
    }
    let mut out = vec![args[0].clone(), next.clone()];
    out.extend(args[1..1 + leading].iter().cloned());
    out.extend(args[2 + leading..].iter().cloned());
    out
}

impl Cli {
    /// The log verbosity of `-v` and `-q`: 0 is info.
    pub fn verbosity(&self) -> i8 {
        (self.verbose.min(8) as i8) - (self.less.min(8) as i8)
    }
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Train: start a learner, an evaluator and N actors, supervise them, stop them cleanly.
    Train(TrainArgs),
    /// Run simulated episodes with a hand-written go-to-goal controller and print how each
    /// robot's episode ended: a quick look at the simulator, no learning involved.
    Sim(SimArgs),
    /// Drive one robot with a trained policy as a ROS 2 node over DDS: takes `scan`, `odom`,
    /// `goal_pose`/`plan` and the neighbours' `odom`, publishes `cmd_vel` (docs/ROS2.md).
    #[cfg(feature = "ros2")]
    Drive(crate::ros2::drive::DriveArgs),
    /// Drive one robot with a trained policy as a ROS 2 node (docs/ROS2.md): this launcher
    /// was built without the `ros2` feature, which the node needs.
    #[cfg(not(feature = "ros2"))]
    Drive(crate::unbuilt::Unbuilt),
    /// Evaluate trained models on the experiment scenarios (Tables 4–6 of the paper):
    /// every scenario with each robot count, repeated with a seeded perturbation.
    Eval(EvalArgs),
    /// Write the actor of a run's latest checkpoint as a model directory (`actor.bpk`,
    /// `model.toml`) for `launcher eval`, beside the best model the evaluator keeps in `best/`.
    ExportModel(ExportArgs),
    /// Score models on seeded random episodes drawn like training ones, at any size: the
    /// validation set `select` chooses checkpoints by (or the in-training evaluation's
    /// episodes), apart from the test scenarios of `eval`.
    Validate(crate::evaluate::validate::ValidateArgs),
    /// Check a model on a short fixed suite of test episodes (the paper's 18 experiments, 5
    /// repeats; 100 random episodes per robot count without and with strangers) beside the
    /// recommended model's figures on the same episodes: what a finished run prints.
    Check(crate::evaluate::check::CheckArgs),
    /// Choose a run's `best/` by its validation set: the epochs with the best evaluation
    /// scores and the last epoch, scored again on validation episodes of their own
    /// (`runner.select_*`); writes `best/` and `selection.csv`. Training runs it when a run
    /// finishes its budget.
    Select(crate::evaluate::select::SelectArgs),
    /// Measure the simulator, the transport, the learner, the weight broadcast and end-to-end
    /// training on this machine; print a table, write bench.csv and bench.png.
    Bench(crate::bench::BenchArgs),
    /// (internal) A publisher process of the transport bench.
    #[command(hide = true)]
    BenchPublisher(crate::bench::PublisherArgs),
    /// (internal) A publisher process of the Zenoh link bench.
    #[command(hide = true)]
    #[cfg(feature = "hosts")]
    BenchZenohPublisher(crate::gateway::bench::ZenohPublisherArgs),
    /// (internal) A publisher process of the Zenoh link bench (needs the `hosts` feature).
    #[command(hide = true)]
    #[cfg(not(feature = "hosts"))]
    BenchZenohPublisher(crate::unbuilt::Unbuilt),
    /// (internal) An actor process of the weights-latency bench.
    #[command(hide = true)]
    BenchWeightsActor(crate::bench::WeightsActorArgs),
    /// (internal) Run one actor process of a run.
    #[command(hide = true)]
    Actor(RoleArgs),
    /// (internal) Run the learner process of a run.
    #[command(hide = true)]
    Learner(RoleArgs),
    /// (internal) Run the evaluator process of a run.
    #[command(hide = true)]
    Evaluator(RoleArgs),
    /// (internal) Run the gateway of a host of a multi-host run.
    #[command(hide = true)]
    Gateway(crate::gateway::GatewayArgs),
}

/// Arguments of `launcher sim`.
#[derive(Debug, Args)]
pub struct SimArgs {
    /// Run configuration (TOML); the embedded defaults (Table 3 of the paper) if absent.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Episodes to run.
    #[arg(long, default_value_t = 3)]
    pub episodes: u32,
    /// Robots per scene (overrides `sim.robots`).
    #[arg(long)]
    pub robots: Option<usize>,
    /// Seed of the episodes (overrides `train.seed`).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Write each episode as a Rerun recording, `DIR/episode_NNN.rrd` (open it with
    /// `rerun FILE.rrd`), and how it ended beside it, `DIR/episode_NNN.json`.
    #[arg(long, value_name = "DIR")]
    pub record: Option<PathBuf>,
    /// Whose lidar rays a recording draws.
    #[arg(long, value_enum, default_value_t = crate::record::LidarRays::Ego)]
    pub lidar: crate::record::LidarRays,
    /// Drive the robots over ROS 2 (DDS) instead of the built-in controller: publish each
    /// robot's `scan`, `odom` and goal under `robot_K` and `/clock`, take each robot's
    /// `cmd_vel` (from `launcher drive` nodes), one episode of `--scenario`.
    #[arg(long, requires = "scenario")]
    pub ros2: bool,
    /// With `--ros2`: the scenario, a file or the name of a built-in one (`head-on`,
    /// `crossing`, ...: the paper's six, as in `deploy/scenarios/`).
    #[arg(long)]
    pub scenario: Option<String>,
    /// With `--ros2`: the DDS domain (default: `ROS_DOMAIN_ID`, else 0).
    #[arg(long)]
    pub domain_id: Option<u16>,
    /// With `--ros2`: how long a step waits for every driving robot's `cmd_vel`, seconds
    /// (the first step waits at least 30 s, for the nodes to be discovered).
    #[arg(long, default_value_t = 2.0)]
    pub answer_timeout_s: f64,
    /// With `--ros2`: give each robot a global path on `plan`, planned on the scenario's
    /// static map (the drive nodes then follow it as local planners).
    #[arg(long)]
    pub waypoints: bool,
    /// With `--ros2`: publish every odometry in the frame `odom`, which lies at (X, Y, YAW)
    /// (metres, radians) in `map`, the scenario's frame, as a robot's odometry drifts from
    /// its map; goals and paths stay in `map`, and `/tf` carries `map→odom` every step (as a
    /// localiser would), unless `--no-tf`.
    #[arg(long, value_delimiter = ',', value_name = "X,Y,YAW", allow_negative_numbers = true, requires = "ros2")]
    pub map_to_odom: Option<Vec<f64>>,
    /// With `--map-to-odom`: publish no `/tf` (a localiser of your own, or a test, does).
    #[arg(long, requires = "map_to_odom")]
    pub no_tf: bool,
    /// With `--ros2`: step no faster than the control period (`sim.dt` of wall time a step),
    /// as a real robot would, instead of as fast as the nodes answer.
    #[arg(long, requires = "ros2")]
    pub real_time: bool,
    /// With `--ros2`: write every message sent and received to this MCAP file.
    #[arg(long, value_name = "FILE")]
    pub mcap: Option<PathBuf>,
}

/// Arguments of `launcher eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// A model: `NAME=DIR` or `DIR`, where DIR holds `actor.bpk` and `model.toml` or is a run
    /// directory (its `best/` is used). Repeat to compare methods.
    #[arg(long = "model", required_unless_present = "replot")]
    pub models: Vec<String>,
    /// Evaluate nothing: draw `--perturb`'s figures again from the `robustness.csv` in `--out`.
    #[arg(long)]
    pub replot: bool,
    /// Directory of scenario files (`*.toml`, in file-name order). Without it, the paper's six
    /// scenarios built into the binary (the same as `deploy/scenarios/`).
    #[arg(long, conflicts_with = "suite")]
    pub scenarios: Option<PathBuf>,
    /// Robot counts, comma-separated; experiment k uses each scenario's first k robots.
    #[arg(long, value_delimiter = ',', default_value = "2,3,4", conflicts_with = "suite")]
    pub robots: Vec<usize>,
    /// A suite of experiments instead of `--scenarios`/`--robots`: `standard` is the paper's
    /// six scenarios (2, 3, 4 robots), circle and square crossing (4, 8 robots) and 500 seeded
    /// random test episodes of the suite's own fixed distribution (2, 3, 4 robots), without
    /// and with machinery and walkers (`launcher/src/evaluate/suite.rs`); none of it moves with a
    /// training field of `--config`.
    #[arg(long, value_enum)]
    pub suite: Option<Suite>,
    /// Repeats of each experiment.
    #[arg(long, default_value_t = 20)]
    pub repeats: usize,
    /// Seed of the perturbations and of the random test episodes.
    #[arg(long, default_value_t = 42)]
    pub seed: u64,
    /// Simulator configuration (step limit, radii, thresholds); defaults if absent.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Where `eval.csv`, `eval.md` and the figures go.
    #[arg(long, default_value = "results")]
    pub out: PathBuf,
    /// Write every trial as a Rerun recording,
    /// `DIR/<model>/<scenario>_<k>robots_r<repeat>.rrd` (open one with `rerun FILE.rrd`).
    #[arg(long, value_name = "DIR")]
    pub record: Option<PathBuf>,
    /// Whose lidar rays a recording draws.
    #[arg(long, value_enum, default_value_t = crate::record::LidarRays::Ego)]
    pub lidar: crate::record::LidarRays,
    /// Sweep one `[observation]` knob over levels, `KEY=V1,V2,...` (e.g.
    /// `lidar_std_m=0,0.05,0.1`, `edges=shared,perceived`, or `preset=exact,realistic` for the
    /// whole section at once); repeat for more knobs. Every method,
    /// ORCA included, meets the same test episodes at each level (with `--suite standard`, its
    /// random test episodes only), on top of `--config`'s world; writes `robustness.csv`,
    /// `robustness.md`, `robustness_<KEY>_*.png`, and each level's tables in
    /// `perturb/<KEY>=<V>/`.
    #[arg(long = "perturb", value_name = "KEY=V1,V2,...", conflicts_with = "record")]
    pub perturb: Vec<String>,
    /// Every robot follows a global path planned on the scene's static map (A* over the
    /// obstacles inflated by the collision distance): the policy (or ORCA) heads for the
    /// path's next waypoint beyond 1 m, a local planner. Without it nothing changes.
    #[arg(long)]
    pub waypoints: bool,
    /// With `--waypoints`: the policy's goal lies toward the next waypoint, as far as the
    /// path still runs but at most this far, metres (chosen by validation: 2;
    /// `yana_actor::sim::follow::TARGET_REACH_M`).
    #[arg(long, requires = "waypoints", default_value_t = yana_actor::sim::follow::TARGET_REACH_M)]
    pub waypoint_reach_m: f32,
}

/// The suites of `launcher eval --suite`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Suite {
    /// The paper's scenarios, circle and square crossing, and random test episodes.
    Standard,
    /// Crowds (issue #42): circle and square crossing with 5, 10 and 16 walkers, 1 and 4
    /// robots, 500 test episodes each.
    Crowd,
    /// The crowd suite's validation episodes (the same distribution, other episodes).
    CrowdValidation,
}

/// Arguments of `launcher export-model`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// The run directory (its `checkpoint/learner.ckpt` and `config.toml` are read).
    #[arg(long, required_unless_present = "model", conflicts_with = "model")]
    pub run_dir: Option<PathBuf>,
    /// Or a model directory (`actor.bpk` and `model.toml`, e.g. a run's `best/`).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Where the files go (created if missing): `actor.bpk` and `model.toml`, or
    /// `actor.safetensors`.
    #[arg(long)]
    pub out: PathBuf,
    /// `burnpack` (what `launcher eval` loads), `safetensors` (PyTorch names and layouts) or
    /// `onnx` (inputs node [N, 25], edges [N, K, 7], mask [N, K]; output action [N, 2]).
    #[arg(long, value_enum, default_value_t = crate::export::Format::Burnpack)]
    pub format: crate::export::Format,
}

/// Arguments of the internal role subcommands.
#[derive(Debug, Args)]
pub struct RoleArgs {
    /// The run directory.
    #[arg(long)]
    pub run_dir: PathBuf,
    /// The run id.
    #[arg(long)]
    pub run_id: String,
    /// Actor index (actors only).
    #[arg(long, default_value_t = 0)]
    pub actor_id: u32,
    /// Restart count of this actor index (actors only).
    #[arg(long, default_value_t = 0)]
    pub incarnation: u32,
    /// Stream this actor's scenes to a Rerun viewer at this gRPC address (actors only).
    #[arg(long, value_name = "ADDR")]
    pub viewer: Option<String>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    fn parse(line: &str) -> Cli {
        let args: Vec<std::ffi::OsString> = line.split_whitespace().map(Into::into).collect();
        Cli::try_parse_from(hoist_log_flags(args)).unwrap_or_else(|e| panic!("{line}: {e}"))
    }

    #[test]
    fn log_flags_go_before_or_after_a_subcommand_and_with_training_options() {
        assert_eq!(parse("launcher -qq validate --model ORCA").verbosity(), -2);
        assert_eq!(parse("launcher validate -v --model ORCA").verbosity(), 1);
        assert_eq!(parse("launcher -v -q -v eval --model ORCA").verbosity(), 1);
        let train = parse("launcher -v --actors 2");
        assert_eq!((train.verbosity(), train.train.actors), (1, Some(2)));
        assert!(matches!(parse("launcher --verbose train --actors 1").command, Some(Command::Train(_))));
    }
}
