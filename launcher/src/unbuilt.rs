//! The parts of the launcher that a build may leave out (issue #45: what the main job does
//! not need is not compiled for it), and what a command that needs one says instead.
//!
//! | cargo feature | what it builds | commands and flags that need it |
//! |---|---|---|
//! | `hosts` | Zenoh (the gateways between hosts) | `--listen`, `--connect` (a run over several hosts), `bench`'s Zenoh rows |
//! | `ros2` | ros2-client, RustDDS, MCAP | `drive`, `sim --ros2`, `bench --ros2` |
//! | `rerun` | the Rerun SDK | `--record`, `train --viewer` ([`crate::record`]) |
//!
//! `--features full` builds them all; the test suite (`cargo test --release --workspace`)
//! builds and tests them all.

use anyhow::{Result, bail};
use clap::Args;

/// Whatever a left-out command was given: taken as it is, so that the command is still
/// known and says which feature it needs instead of an unknown-subcommand error.
#[derive(Debug, Args)]
pub struct Unbuilt {
    /// The command's arguments.
    #[arg(trailing_var_arg = true, allow_hyphen_values = true, hide = true)]
    pub args: Vec<String>,
}

/// `Ok` when this launcher was built with `feature`, else the error saying how to build it.
pub(crate) fn need(built: bool, feature: &str, what: &str) -> Result<()> {
    if built {
        return Ok(());
    }
    bail!(
        "this launcher was built without the `{feature}` feature, which {what}: run it as `cargo run --release -p yana-launcher --features {feature} -- ...` (or `--features full` for every part)"
    )
}

/// The gateways between hosts (Zenoh).
pub fn hosts() -> Result<()> {
    need(cfg!(feature = "hosts"), "hosts", "a run over several hosts needs (--listen, --connect)")
}

/// The Rerun SDK (recordings and the live viewer).
pub fn rerun() -> Result<()> {
    need(cfg!(feature = "rerun"), "rerun", "recording or viewing episodes needs (--record, --viewer)")
}

/// The ROS 2 node and bridge (ros2-client, RustDDS).
pub fn ros2() -> Result<()> {
    need(cfg!(feature = "ros2"), "ros2", "`drive`, `sim --ros2` and `bench --ros2` need")
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_left_out_part_names_its_feature_and_the_command_that_builds_it() {
        let e = super::need(false, "ros2", "`drive` needs").expect_err("not built");
        let m = e.to_string();
        assert!(m.contains("`ros2` feature") && m.contains("--features ros2"), "{m}");
        assert!(super::need(true, "ros2", "").is_ok());
    }

    /// A left-out command still parses whatever it is given (flags included), so that it can
    /// say which feature it needs.
    #[test]
    fn a_left_out_command_takes_any_arguments() {
        use clap::{CommandFactory, Parser, Subcommand};
        #[derive(Parser)]
        struct Cli {
            #[command(subcommand)]
            command: Command,
        }
        #[derive(Subcommand)]
        enum Command {
            Drive(super::Unbuilt),
        }
        Cli::command().debug_assert();
        let Command::Drive(u) = Cli::try_parse_from(["launcher", "drive", "--model", "m", "--follow-path", "x"]).expect("parses").command;
        assert_eq!(u.args, ["--model", "m", "--follow-path", "x"]);
        let Command::Drive(u) = Cli::try_parse_from(["launcher", "drive"]).expect("parses").command;
        assert!(u.args.is_empty());
    }
}
