//! The command line, parsed by clap and then validated into configs by each subcommand.

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

/// yana: multi-robot navigation policies trained with TD3 and an edge embedder (YANA).
#[derive(Debug, Parser)]
#[command(name = "launcher", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run simulated episodes with a hand-written go-to-goal controller and print how each
    /// robot's episode ended: a quick look at the simulator, no learning involved.
    Sim(SimArgs),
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
}
