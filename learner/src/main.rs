//! The learner process. Normally started by `launcher`; runnable by hand for debugging:
//! `learner --run-dir DIR --run-id ID`.

use clap::Parser;
use std::path::PathBuf;

/// yana's learner process.
#[derive(Parser)]
struct Args {
    /// The run directory (holds config.toml).
    #[arg(long)]
    run_dir: PathBuf,
    /// The run id that names the shared-memory services.
    #[arg(long)]
    run_id: String,
}

fn main() {
    let a = Args::parse();
    if let Err(e) = yana_learner::worker::run(&yana_learner::worker::LearnerArgs { run_dir: a.run_dir, run_id: a.run_id }) {
        eprintln!("learner: error: {e:#}");
        std::process::exit(1);
    }
}
