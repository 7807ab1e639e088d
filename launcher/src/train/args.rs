//! The arguments of `launcher train` (and of `launcher` with no subcommand).

use clap::Args;
use std::path::PathBuf;

/// A host's part in a run that spans several machines.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum HostRole {
    /// The learner, the evaluator and `--actors` local actors; actor hosts join at `--listen`.
    Learner,
    /// Only `--actors` actors, which join the learner host at `--connect`.
    Actors,
}

/// Arguments of `launcher train`.
#[derive(Debug, Args, Clone, Default)]
pub struct TrainArgs {
    /// Actor processes (overrides `runner.actors`; default 2).
    #[arg(long)]
    pub actors: Option<usize>,
    /// Run configuration (TOML); if absent, the recommended recipe built into the binary
    /// (`deploy/configs/recommended.toml`: the recipe of `results/models/yana`). The paper's
    /// Table 3 is `deploy/configs/paper.toml`.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Total scene steps to train for (overrides `train.total_steps`).
    #[arg(long)]
    pub steps: Option<u64>,
    /// Seed of the run (overrides `train.seed`).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Several seeds, comma-separated, trained one after the other into `RUN_DIR/seed-K/`
    /// (needs `--run-dir`). Run the same command again to go on: a seed whose run finished
    /// is skipped, one that stopped is resumed. `launcher eval --model NAME=RUN_DIR` then
    /// evaluates every seed and aggregates over them.
    #[arg(long, value_delimiter = ',', conflicts_with_all = ["seed", "resume"])]
    pub seeds: Vec<u64>,
    /// Where the run writes its config, metrics, checkpoints and models
    /// (default: runs/<run id>).
    #[arg(long)]
    pub run_dir: Option<PathBuf>,
    /// Override one config key, e.g. `--set td3.batch_scenes=30` (repeatable). The value is
    /// TOML: numbers, booleans, "strings", [arrays].
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub overrides: Vec<String>,
    /// No progress bar, one status line every few seconds instead.
    #[arg(long)]
    pub quiet: bool,
    /// Continue the run in RUN_DIR (after a crash, a kill or Ctrl-C) with its config.toml and
    /// its latest checkpoint, under a new run id; its actors go on with their exploration
    /// noise, goal curriculum and walker ramp where they stood. Of the config options only
    /// `--set` combines with it, for learning rates, `td3.preactivation_l2`,
    /// `sim.encounter_rate`, `sim.robots_min`, `runner.eval_episodes`, `train.epochs` and
    /// `train.total_steps` (recorded in RUN_DIR/resumes.log).
    #[arg(long, value_name = "RUN_DIR")]
    pub resume: Option<PathBuf>,
    /// This host's part in a run over several machines (see deploy/README.md): `learner`
    /// (needs --listen) or `actors` (needs --connect). Without it, one host does everything
    /// and no network port is opened.
    #[arg(long, value_enum)]
    pub role: Option<HostRole>,
    /// Learner host: the Zenoh endpoint where actor hosts join, e.g. `tls/0.0.0.0:7447`
    /// (with `--tls`) or `tcp/0.0.0.0:7447` (with `--insecure`).
    /// `--actors 0` then leaves all acting to the other hosts.
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: Option<String>,
    /// Actor host: the learner host's endpoint, e.g. `tls/10.0.0.1:7447`. The run's
    /// configuration comes from there.
    #[arg(long, value_name = "ENDPOINT")]
    pub connect: Option<String>,
    /// Actor host: this host's name in the run (default: the machine's host name). A host
    /// that comes back under the same name gets the same actor indices.
    #[arg(long)]
    pub host: Option<String>,
    /// Actor host: join only the run with this id; a learner host running another one
    /// refuses this host.
    #[arg(long = "run", value_name = "RUN_ID")]
    pub join_run: Option<String>,
    /// Actor host: how long to wait for the learner host to answer, seconds (default 60).
    #[arg(long, value_name = "SECONDS")]
    pub connect_timeout: Option<f64>,
    /// Between hosts: mutual TLS with the certificates in DIR (`ca.pem`, the run's
    /// certificate authority; `host.pem` and `host.key`, this host's certificate and key,
    /// signed by it), as `deploy/make-certs.sh` makes them. Every host of the run needs one: a
    /// host whose certificate the run's CA did not sign is refused. Endpoints are `tls/...`.
    #[arg(long, value_name = "DIR", conflicts_with = "insecure")]
    pub tls: Option<PathBuf>,
    /// Between hosts: plain TCP, unauthenticated and unencrypted (`tcp/...` endpoints), for a
    /// network you trust entirely. A multi-host run needs this or `--tls`.
    #[arg(long)]
    pub insecure: bool,
    /// Stream actor 0's scenes live to a running Rerun viewer at this gRPC address, e.g.
    /// `rerun+http://127.0.0.1:9876/proxy` (start one with `rerun`). Frames the viewer cannot
    /// take in time are dropped, so the actor does not slow down.
    #[arg(long, value_name = "ADDR")]
    pub viewer: Option<String>,
}
