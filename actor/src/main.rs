//! The actor process. Normally started by `launcher`; runnable by hand for debugging:
//! `actor --run-dir DIR --run-id ID --actor-id 0`.

use clap::Parser;
use std::path::PathBuf;

/// yana's actor process.
#[derive(Parser)]
struct Args {
    /// The run directory (holds config.toml).
    #[arg(long)]
    run_dir: PathBuf,
    /// The run id that names the shared-memory services.
    #[arg(long)]
    run_id: String,
    /// This actor's index.
    #[arg(long)]
    actor_id: u32,
    /// Restart count of this index.
    #[arg(long, default_value_t = 0)]
    incarnation: u32,
}

fn main() {
    let a = Args::parse();
    let args = yana_actor::worker::ActorArgs { run_dir: a.run_dir, run_id: a.run_id, actor_id: a.actor_id, incarnation: a.incarnation };
    if let Err(e) = yana_actor::worker::run(&args) {
        eprintln!("actor {}: error: {e:#}", args.actor_id);
        std::process::exit(1);
    }
}
