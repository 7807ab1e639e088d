//! yana's launcher: the command line and what each subcommand does.

pub mod cli;
pub mod demo;

use anyhow::Result;
use cli::{Cli, Command};

/// Runs a parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Sim(args) => demo::run(&args),
    }
}
