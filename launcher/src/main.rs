//! `launcher`: yana's one command. Thin: parse, run, report errors with their causes.

use clap::Parser;

fn main() {
    let cli = yana_launcher::cli::Cli::parse();
    if let Err(e) = yana_launcher::run(cli) {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
