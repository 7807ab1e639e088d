//! yana's launcher: the command line and what each subcommand does. `supervise` starts and
//! watches the processes of a training run; the process roles themselves live in the actor
//! and learner crates and are reached through hidden subcommands of this same binary, so one
//! `cargo run -p yana-launcher` builds everything a run needs.

pub mod bench;
pub mod cli;
pub mod demo;
pub mod eval;
pub mod export;
pub mod onnx;
pub mod gateway;
pub mod overrides;
pub mod plot;
pub mod record;
pub mod select;
pub mod suite;
pub mod supervise;
pub mod supervisor;
pub mod validate;
pub mod watchdog;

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
        // An interrupted or diverged run says so by its exit status (the table in README).
        if let Some(stopped) = e.downcast_ref::<supervise::RunStopped>() {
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
        None => supervise::train(&cli.train),
        Some(Command::Train(args)) => supervise::train(&args),
        Some(Command::Sim(args)) => demo::run(&args),
        Some(Command::Eval(args)) => eval_command(&args),
        Some(Command::ExportModel(args)) => export_model(&args),
        Some(Command::Validate(args)) => validate::run(&args),
        Some(Command::Select(args)) => select::run(&args),
        Some(Command::Bench(args)) => bench::run(&args),
        Some(Command::BenchPublisher(a)) => bench::publisher(&a),
        Some(Command::BenchWeightsActor(a)) => bench::weights_actor(&a),
        Some(Command::BenchZenohPublisher(a)) => gateway::bench::publisher(&a, bench::template()),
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

fn eval_command(args: &cli::EvalArgs) -> Result<()> {
    use anyhow::bail;
    let cfg = yana_shared::config::RunConfig::load_or_default(args.config.as_deref())?;
    if args.repeats == 0 {
        bail!("--repeats must be at least 1");
    }
    if let Some(&k) = args.robots.iter().find(|&&k| k == 0 || k > yana_shared::MAX_AGENTS) {
        bail!("--robots {k}: each count must be in 1..={}", yana_shared::MAX_AGENTS);
    }
    let models: Vec<eval::Model> = args.models.iter().map(|m| eval::Model::load_all(m)).collect::<Result<Vec<_>>>()?.into_iter().flatten().collect();
    let parts = match args.suite {
        Some(cli::Suite::Standard) => suite::standard(&cfg)?,
        None => vec![suite::Part::of_scenarios(eval::load_scenarios(args.scenarios.as_deref(), &cfg)?, &args.robots)],
    };
    let start = std::time::Instant::now();
    let rows = eval::evaluate(&eval::EvalPlan {
        models: &models,
        parts: &parts,
        repeats: args.repeats,
        seed: args.seed,
        cfg: &cfg,
        out: &args.out,
        record: args.record.as_deref().map(|dir| (dir, record::SceneStyle { robot_radius: cfg.sim.robot_radius, lidar: args.lidar })),
    })?;
    println!("{}", eval::parts_markdown(&rows, &parts));
    tracing::info!(
        "{} experiments in {:.1} s ({} repeats of each scenario); eval.csv, eval.md and trajectories_*.png in {}",
        rows.len(), start.elapsed().as_secs_f64(), args.repeats, args.out.display()
    );
    Ok(())
}

fn export_model(args: &cli::ExportArgs) -> Result<()> {
    use anyhow::Context;
    use yana_shared::model::NetConfig;
    let (actor, info, cfg, source) = match (&args.run_dir, &args.model) {
        (Some(run_dir), _) => {
            let paths = yana_shared::run::RunPaths::new(run_dir);
            let cfg = yana_shared::config::RunConfig::load(&paths.config())?;
            let td3 = yana_learner::checkpoint::load(&paths.checkpoint(), &cfg.td3, &burn::tensor::Device::flex())?;
            let info = yana_shared::model_info::ModelInfo { edge_embedder: cfg.td3.edge_embedder, updates: Some(td3.updates()), ..Default::default() };
            (td3.actor(), info, cfg, format!("the latest checkpoint of {} ({} updates)", run_dir.display(), td3.updates()))
        }
        (None, Some(dir)) => {
            let info = yana_shared::model_info::ModelInfo::load(&dir.join("model.toml")).with_context(|| format!("--model {}", dir.display()))?;
            let bytes = std::fs::read(dir.join("actor.bpk")).with_context(|| format!("--model {}: cannot read actor.bpk", dir.display()))?;
            let actor = yana_shared::flat_weights::load_any(NetConfig { edge_embedder: info.edge_embedder }.init_actor(&burn::tensor::Device::flex()), &bytes)
                .map_err(|e| anyhow::anyhow!("--model {}: actor.bpk: {e}", dir.display()))?;
            let (cfg, from) = export::config_near(dir)?;
            (actor, info, cfg, format!("{} (limits from {from})", dir.display()))
        }
        (None, None) => anyhow::bail!("export-model needs --run-dir DIR or --model DIR"),
    };
    std::fs::create_dir_all(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?;
    let write = |name: &str, data: &[u8]| {
        let p = args.out.join(name);
        yana_shared::run::write_atomic(&p, data).with_context(|| format!("cannot write {}", p.display()))
    };
    match args.format {
        export::Format::Burnpack => {
            write("actor.bpk", &actor.to_bytes().map_err(|e| anyhow::anyhow!("serialise the actor of {source}: {e}"))?)?;
            info.save(&args.out.join("model.toml"), &format!("the actor of {source}; weights in actor.bpk"))?;
        }
        export::Format::Safetensors => write("actor.safetensors", &export::to_safetensors(&actor, &export::metadata(&actor, &cfg, &source))?)?,
        export::Format::Onnx => write("actor.onnx", &onnx::to_onnx(&actor, &export::metadata(&actor, &cfg, &source)))?,
    }
    tracing::info!("the actor of {source} in {} ({:?})", args.out.display(), args.format);
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn an_error_report_names_each_cause_once() {
        let io = || std::io::Error::new(std::io::ErrorKind::NotFound, "No such file or directory (os error 2)");
        // A library error that prints its source in its own message, under a context.
        let e = anyhow::Error::new(yana_shared::csv_file::CsvError::Io { path: "runs/x/eval.csv".into(), source: io() }).context("choosing best/");
        assert_eq!(super::error_report(&e), "choosing best/: runs/x/eval.csv: No such file or directory (os error 2)");
        // A context over a bare cause keeps both.
        let e = anyhow::Error::new(io()).context("cannot read runs/x/config.toml");
        assert_eq!(super::error_report(&e), "cannot read runs/x/config.toml: No such file or directory (os error 2)");
    }
}
