//! yana's launcher: the command line and what each subcommand does, one room per command:
//!
//! | command | room |
//! |---|---|
//! | `launcher` / `launcher train` | [`train`]: the run directory and resume, spawning, the actor-host join, the supervision loop ([`train::supervisor`], [`train::watchdog`]) |
//! | `launcher eval`, `validate`, `select` | [`evaluate`]: models, suite and scenarios, trials, metrics, statistics, tables, curves |
//! | `launcher export-model` | [`export`]: safetensors, ONNX |
//! | `launcher sim` | [`sim`]; `sim --ros2` in [`ros2::sim_bridge`] |
//! | `launcher drive` | [`ros2`]: the ROS 2 node, its topics, its decisions, recordings |
//! | `launcher bench` | [`bench`] |
//! | the multi-host gateway (hidden `gateway`) | [`gateway`] |
//!
//! beside them the figures ([`plot`]), the Rerun recordings ([`record`]), `--set` overrides of
//! a config ([`overrides`]) and the command line ([`cli`]). The process roles themselves live
//! in the actor and learner crates and are reached through hidden subcommands of this same
//! binary, so one `cargo run -p yana-launcher` builds everything a run needs.

pub mod bench;
pub mod cli;
pub mod evaluate;
pub mod export;
pub mod gateway;
pub(crate) mod overrides;
pub(crate) mod plot;
pub(crate) mod record;
#[cfg(feature = "ros2")]
pub mod ros2;
pub(crate) mod sim;
pub(crate) mod train;
pub mod unbuilt;

use anyhow::Result;
use cli::{Cli, Command};
use yana_shared::exit::Exit;

/// The whole binary: parses the command line, runs it, prints an error with its causes and
/// exits non-zero on failure. Shared by `launcher` and the test harness's copy of it.
pub fn main_entry() {
    use clap::Parser;
    let cli = Cli::parse_from(cli::hoist_log_flags(std::env::args_os().collect()));
    // The processes a launcher starts tell it, by their exit status, what kind of failure
    // stopped them; the launcher itself exits 1 on any failure.
    let child = matches!(cli.command, Some(Command::Learner(_) | Command::Evaluator(_) | Command::Actor(_) | Command::Gateway(_)));
    // Every process logs with its role and run id (shared/src/log.rs); children get the
    // launcher's filter through RUST_LOG.
    let (role, run_id) = match &cli.command {
        Some(Command::Learner(a)) => ("learner".to_string(), Some(a.run_id.clone())),
        Some(Command::Evaluator(a)) => ("evaluator".to_string(), Some(a.run_id.clone())),
        Some(Command::Actor(a)) => (format!("actor-{}", a.actor_id), Some(a.run_id.clone())),
        Some(Command::Gateway(a)) => ("gateway".to_string(), Some(a.run_id.clone())),
        _ => ("launcher".to_string(), None),
    };
    yana_shared::log::init(&role, run_id.as_deref(), cli.verbosity());
    if let Err(e) = run(cli) {
        // An interrupted or diverged run says so by its exit status (the table in docs/TRAINING.md).
        if let Some(stopped) = e.downcast_ref::<train::RunStopped>() {
            tracing::info!("{stopped}");
            std::process::exit(stopped.exit().code());
        }
        eprintln!("error: {}", error_report(&e));
        std::process::exit(exit_status(&e, child).code());
    }
}

/// The exit status of a failed command ([`Exit`]): a child process says what kind of failure
/// stopped it, so that its launcher restarts it or not; the launcher itself exits 1.
fn exit_status(e: &anyhow::Error, child: bool) -> Exit {
    if e.downcast_ref::<yana_learner::worker::Diverged>().is_some() {
        // A diverged learner says so, so that the launcher does not restart it.
        Exit::Diverged
    } else if matches!(e.downcast_ref::<gateway::JoinError>(), Some(gateway::JoinError::Refused(_))) {
        // A gateway refused by the learner host says so, so that its host stops.
        Exit::Refused
    } else if e.downcast_ref::<gateway::LinkLost>().is_some() {
        // So does one that gave up on an unreachable learner host (a restart would wait again).
        Exit::Unreachable
    } else if child && e.chain().filter_map(|c| c.downcast_ref::<std::io::Error>()).any(yana_shared::run::is_recurring) {
        // No space, a read-only file system, a permission: a restart would fail the same way.
        Exit::Recurring
    } else {
        Exit::Failure
    }
}

/// An error and its causes on one line, `outer: cause: root`, each cause once: a cause whose
/// text the line already holds (an error type that prints its source in its own message, as
/// `{path}: {source}` does) is not repeated.
pub fn error_report(e: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if line.contains(&text) {
            continue;
        }
        if !line.is_empty() {
            line.push_str(": ");
        }
        line.push_str(&text);
    }
    line
}

/// Runs a parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        None => train::train(&cli.train),
        Some(Command::Train(args)) => train::train(&args),
        Some(Command::Sim(args)) => sim::run(&args),
        #[cfg(feature = "ros2")]
        Some(Command::Drive(args)) => ros2::drive::run(&args),
        #[cfg(not(feature = "ros2"))]
        Some(Command::Drive(_)) => unbuilt::ros2(),
        Some(Command::Eval(args)) => evaluate::run(&args),
        Some(Command::ExportModel(args)) => export::run(&args),
        Some(Command::Validate(args)) => evaluate::validate::run(&args),
        Some(Command::Select(args)) => evaluate::select::run(&args),
        Some(Command::Check(args)) => evaluate::check::run(&args),
        Some(Command::Bench(args)) => bench::run(&args),
        Some(Command::BenchPublisher(a)) => bench::publisher(&a),
        Some(Command::BenchWeightsActor(a)) => bench::weights_actor(&a),
        #[cfg(feature = "hosts")]
        Some(Command::BenchZenohPublisher(a)) => gateway::bench::publisher(&a, bench::template()),
        #[cfg(not(feature = "hosts"))]
        Some(Command::BenchZenohPublisher(_)) => unbuilt::hosts(),
        Some(Command::Actor(a)) => actor_command(a),
        Some(Command::Learner(a)) => {
            yana_learner::worker::run(&yana_learner::worker::LearnerArgs { run_dir: a.run_dir, run_id: a.run_id })
        }
        Some(Command::Evaluator(a)) => yana_actor::evaluator::run(&a.run_dir, &a.run_id),
        Some(Command::Gateway(a)) => gateway::run(&a),
    }
}

/// An actor process; with `--viewer`, its scene streams live to a Rerun viewer.
fn actor_command(a: cli::RoleArgs) -> Result<()> {
    let args = yana_actor::worker::ActorArgs { run_dir: a.run_dir, run_id: a.run_id, actor_id: a.actor_id, incarnation: a.incarnation };
    let Some(addr) = a.viewer else { return yana_actor::worker::run(&args) };
    let cfg = yana_shared::config::RunConfig::load(&yana_shared::run::RunPaths::new(&args.run_dir).config())?;
    let style = record::SceneStyle { robot_radius: cfg.sim.robot_radius, lidar: record::LidarRays::Ego };
    let id = format!("{}-actor-{}-{}", args.run_id, args.actor_id, args.incarnation);
    let mut viewer = record::LiveViewer::connect(&addr, &id, style)?;
    let r = yana_actor::worker::run_observed(&args, Some(&mut viewer));
    #[cfg(feature = "rerun")]
    {
        let c = viewer.close();
        eprintln!("actor {}: live viewer {addr}: {} frames sent, {} dropped, {} steps skipped (at most {} frames/s)", args.actor_id, c.sent, c.dropped, c.skipped, record::live::MAX_FRAMES_PER_S);
    }
    r
}

#[cfg(test)]
mod tests {
    #[test]
    fn an_error_report_names_each_cause_once() {
        let io = || std::io::Error::new(std::io::ErrorKind::NotFound, "No such file or directory (os error 2)");
        // A library error that prints its source in its own message, under a context.
        let e = anyhow::Error::new(yana_shared::csv_file::CsvError::Io { path: "runs/x/epochs.csv".into(), source: io() }).context("choosing best/");
        assert_eq!(super::error_report(&e), "choosing best/: runs/x/epochs.csv: No such file or directory (os error 2)");
        // A context over a bare cause keeps both.
        let e = anyhow::Error::new(io()).context("cannot read runs/x/config.toml");
        assert_eq!(super::error_report(&e), "cannot read runs/x/config.toml: No such file or directory (os error 2)");
    }
}
