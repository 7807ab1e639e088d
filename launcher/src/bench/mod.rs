//! `launcher bench`: the numbers users choose an actor–learner system by, measured on the
//! machine at hand, each against a baseline run in the same invocation. Prints a table and
//! writes `bench.csv` (`name,value,unit`) and `bench.png`.
//!
//! 1. simulator: robot-steps/s on the calling thread (one core), random actions, and with the
//!    actor's real step (policy inference + exploration);
//! 2. transport: whole-scene transitions/s from 1, 2, 4 publisher processes into a replay
//!    buffer, lossless, zero-copy through iceoryx2; and the same traffic through a Unix domain
//!    socket with bincode, as the baseline; and from one publisher across a Zenoh link on
//!    loopback in the multi-host gateways' frames;
//! 3. learner: TD3 updates/s and ego samples/s at the default batch, achieved GFLOP/s, and
//!    burn's matrix-product rate in the same run;
//! 4. weight broadcast: latency from publishing a version to every actor process having
//!    adopted it (loaded into its policy), 1, 2, 4 actors;
//! 5. end to end: `launcher train --actors 1,2,4` with the rate limiter off for a fixed wall
//!    time: scene steps/s into replay, updates/s, CPU per process, policy lag.
//!
//! Every figure is a median over several runs (or, for latencies, over many versions). The
//! bench never asserts a time; `--quick` only checks that everything runs and is well-formed.
//!
//! One file per benchmark, each beside its baseline: [`sim`], [`transport`], [`learner`],
//! [`weights`], [`e2e`] and [`journal`] (`--journal`); [`report`] writes the table, the CSV
//! and the plot. `--scaling` is a sweep of training runs of its own ([`scaling`]) beside a
//! calibrated model of the system ([`model`]).

mod e2e;
mod hosts;
mod journal;
mod learner;
mod markdown;
mod model;
mod observation;
mod variants;
#[cfg(feature = "ros2")]
mod ros2;
mod report;
mod scaling;
mod sim;
mod transport;
mod weights;
#[cfg(feature = "rerun")]
mod viewer;

pub use report::{check_csv, plot_scaling};
pub use scaling::SCALING_CSV_HEADER;
pub use transport::{PublisherArgs, publisher, template};
pub use weights::{WeightsActorArgs, weights_actor};

use anyhow::{Context, Result, bail};
use report::Table;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::Instant;
use yana_learner::bench::median;

/// Options of `launcher bench`.
#[derive(Debug, Clone, clap::Args)]
pub struct BenchArgs {
    /// Tiny sizes: checks that every part runs and the output is well-formed (CI).
    #[arg(long)]
    pub quick: bool,
    /// Where `bench.csv` and `bench.png` go.
    #[arg(long, default_value = "results")]
    pub out: PathBuf,
    /// Seconds of each end-to-end training run.
    #[arg(long)]
    pub e2e_seconds: Option<f64>,
    /// Measure nothing: redraw `bench.png` from the `bench.csv` in `--out`.
    #[arg(long)]
    pub replot: bool,
    /// Measure nothing: rewrite the generated tables of this Markdown file (BENCHMARKS.md)
    /// from the `bench.csv` in `--out`.
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
    /// Only the replay journal's cost: the default configuration (rate limiter on, 2 actors)
    /// with `runner.replay_journal` on and off, interleaved, `--rounds` times each for
    /// `--e2e-seconds` (default 40); prints the medians and the cost in percent.
    #[arg(long)]
    pub journal: bool,
    /// Only the scaling sweep: training runs over actor counts (1, 2, 4, ... up to
    /// `--max-actors`), robots per scene, `rate.updates_per_step`, learner threads, the rate
    /// limiter on and off, each beside the model's prediction from costs measured first;
    /// writes `scaling.csv`, `scaling.png`, `scaling_learner.png`, `scaling_model.png`.
    #[arg(long)]
    pub scaling: bool,
    /// Only the imperfect world's costs (`[observation]`), each beside the exact world's in the
    /// same run: the simulator, a transition's bytes with the robots' views, the learner's
    /// update with the actor on observations; writes `bench-observation.csv` in `--out`.
    #[arg(long)]
    pub observation: bool,
    /// Only the network variants' costs: the learner's update with the edge embedder by max
    /// (the paper) and by attention (`td3.edge_attention`), interleaved, at 3 and 6 robots a
    /// scene; writes `bench-variants.csv` in `--out`.
    #[arg(long)]
    pub variants: bool,
    /// Only the ROS 2 drive node's latency: scan in to `cmd_vel` out (inside the node and the
    /// robot's round trip over DDS), p50 and p99 over 1,000 scans; writes `bench-ros2.csv`.
    #[arg(long)]
    pub ros2: bool,
    /// With `--scaling`: also two-host points, the actors split over two network namespaces
    /// of this machine (needs root and iproute2), beside one host at the same settings.
    #[arg(long)]
    pub hosts: bool,
    /// The most actor processes of `--scaling`.
    #[arg(long, default_value_t = 4)]
    pub max_actors: usize,
    /// Rounds of `--journal`'s A/B.
    #[arg(long, default_value_t = 3)]
    pub rounds: usize,
    /// Only these sections, comma-separated: `sim`, `transport`, `learner`, `weights`,
    /// `e2e`. The table is printed, and nothing is written (a part of the table would
    /// replace the whole `bench.csv`).
    /// `viewer` runs only when named here, with `--viewer`.
    #[arg(long, value_delimiter = ',', value_parser = ["sim", "transport", "learner", "weights", "e2e", "viewer"])]
    pub only: Vec<String>,
    /// The Rerun viewer (gRPC address, e.g. `rerun+http://127.0.0.1:9876/proxy`) that
    /// `--only viewer` streams to.
    #[arg(long, value_name = "ADDR")]
    pub viewer: Option<String>,
}

/// A name for the shared-memory services (or socket) of one bench part, unique to this run.
fn bench_id(tag: &str) -> String {
    format!("bench{tag}{:x}{:x}", std::process::id(), Instant::now().elapsed().subsec_nanos())
}

/// The `p` quantile (0..=1) of `v` by the nearest rank; NaN for no values.
fn percentile(mut v: Vec<f64>, p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    v[((v.len() - 1) as f64 * p).round() as usize]
}

fn spawn_self(args: &[String]) -> Result<Child> {
    let exe = std::env::current_exe().context("own executable")?;
    Command::new(exe).args(args).stdin(Stdio::null()).stdout(Stdio::null()).stderr(Stdio::inherit()).spawn().context("spawn bench process")
}

/// Waits for the bench's helper processes; any that failed fails the bench.
fn wait_all(children: Vec<Child>) -> Result<()> {
    for mut c in children {
        let s = c.wait()?;
        if !s.success() {
            bail!("a bench process failed: {s}");
        }
    }
    Ok(())
}

/// The CPU's name, for the table's heading.
fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|c| c.lines().find(|l| l.starts_with("model name")).and_then(|l| l.split(':').nth(1)).map(|s| s.trim().to_string()))
        .unwrap_or_else(|| "unknown".into())
}

/// Runs every bench and writes the table, CSV and plot.
pub fn run(a: &BenchArgs) -> Result<()> {
    if let Some(doc) = &a.report {
        return markdown::report(&a.out.join("bench.csv"), doc);
    }
    if a.scaling {
        return if a.replot { scaling::replot(&a.out) } else { scaling::sweep(a) };
    }
    if a.replot {
        return plot_scaling(&a.out.join("bench.csv"), &a.out.join("bench.png"));
    }
    if a.journal {
        return journal::journal_cost(a);
    }
    if a.observation {
        return observation::run(a);
    }
    if a.variants {
        return variants::run(a);
    }
    if a.ros2 {
        #[cfg(feature = "ros2")]
        return ros2::run(a);
        #[cfg(not(feature = "ros2"))]
        return crate::unbuilt::ros2();
    }
    let q = a.quick;
    let runs = if q { 1 } else { 5 };
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    let mut table = Table::default();
    eprintln!("bench on {} ({cores} cores){}", cpu_model(), if q { ", quick mode" } else { "" });
    let on = |s: &str| a.only.is_empty() || a.only.iter().any(|o| o == s);
    if on("sim") {
        sim::rows(&mut table, q, runs);
    }
    if on("transport") {
        transport::rows(&mut table, q, runs)?;
    }
    if on("learner") {
        learner::rows(&mut table, q, runs);
    }
    if on("weights") {
        weights::rows(&mut table, q)?;
    }
    if on("e2e") {
        e2e::rows(&mut table, q, a.e2e_seconds, cores)?;
    }
    if a.only.iter().any(|o| o == "viewer") {
        crate::record::available().context("--only viewer")?;
        let Some(addr) = &a.viewer else { bail!("--only viewer needs --viewer ADDR, a running Rerun viewer's gRPC address") };
        #[cfg(feature = "rerun")]
        viewer::rows(&mut table, q, runs, addr)?;
        #[cfg(not(feature = "rerun"))]
        let _ = addr;
    }
    table.push("cores", cores as f64, "cores");
    if a.only.is_empty() { table.write(&a.out) } else { table.print() }
}
