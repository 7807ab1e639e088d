//! Logs with levels, through `tracing`: every process of a run writes lines that carry the
//! time (UTC), its role, the run id and the level, e.g.
//!
//! ```text
//! 2026-12-17T13:45:00.123456Z learner run=6b23da274fd1  INFO update 1000: 231.9 updates/s
//! ```
//!
//! to standard error, which the launcher sends to `RUN_DIR/logs/<role>.log` for its children.
//! `RUST_LOG` (tracing's filter syntax, e.g. `RUST_LOG=debug` or `RUST_LOG=info,zenoh=debug`)
//! wins over the launcher's `-v`/`-q`; children inherit the launcher's filter. Zenoh logs
//! through `tracing` too, so its warnings and errors show in the same lines.

use tracing_subscriber::fmt::format::Writer;
use tracing_subscriber::fmt::time::{FormatTime, SystemTime};
use tracing_subscriber::EnvFilter;

/// The environment variable of the filter (tracing's own).
pub const FILTER_ENV: &str = "RUST_LOG";

/// The filter of verbosity `v` (`-q` is −1, `-qq` −2, `-v` 1, `-vv` 2): `info` by default,
/// Zenoh's own crates and RustDDS (with `ros2-client`) at `warn` below `-vv` (they are chatty
/// at `info`); RustDDS's publisher/subscriber module off (0.15 logs an error for each entity
/// removed after its participant's event loop stopped: at every exit of a ROS 2 node).
pub fn default_filter(verbosity: i8) -> String {
    let level = match verbosity {
        i8::MIN..=-2 => "error",
        -1 => "warn",
        0 => "info",
        1 => "debug",
        _ => "trace",
    };
    if verbosity >= 2 { level.to_string() } else { format!("{level},zenoh=warn,zenoh_transport=warn,zenoh_link_tcp=warn,zenoh_link_tls=warn,rustdds=warn,rustdds::dds::pubsub=off,ros2_client=warn") }
}

/// The time, then the process's role and run id, in front of every line.
struct Prefix {
    who: String,
}

impl FormatTime for Prefix {
    fn format_time(&self, w: &mut Writer<'_>) -> std::fmt::Result {
        SystemTime.format_time(w)?;
        w.write_char(' ')?;
        w.write_str(&self.who)
    }
}

/// The line prefix of `role` in run `run_id`.
fn who(role: &str, run_id: Option<&str>) -> String {
    match run_id {
        Some(r) => format!("{role} run={r}"),
        None => role.to_string(),
    }
}

/// The verbosity [`init`] was given, for [`children_filter`].
static VERBOSITY: std::sync::atomic::AtomicI8 = std::sync::atomic::AtomicI8::new(0);

/// The filter a process started by this one should log with: `RUST_LOG` as this process
/// got it, else the default of this process's verbosity.
pub fn children_filter() -> String {
    std::env::var(FILTER_ENV).unwrap_or_else(|_| default_filter(VERBOSITY.load(std::sync::atomic::Ordering::Relaxed)))
}

/// Installs the process's logger: `RUST_LOG` if set, else [`default_filter`] of
/// `verbosity`. A second call does nothing.
pub fn init(role: &str, run_id: Option<&str>, verbosity: i8) {
    VERBOSITY.store(verbosity, std::sync::atomic::Ordering::Relaxed);
    let filter = EnvFilter::try_from_env(FILTER_ENV).unwrap_or_else(|_| EnvFilter::new(default_filter(verbosity)));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_timer(Prefix { who: who(role, run_id) })
        .with_target(false)
        .with_ansi(false)
        .with_writer(std::io::stderr)
        .try_init();
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn verbosity_moves_the_level_and_keeps_zenoh_quiet_below_vv() {
        assert_eq!(default_filter(0), "info,zenoh=warn,zenoh_transport=warn,zenoh_link_tcp=warn,zenoh_link_tls=warn,rustdds=warn,rustdds::dds::pubsub=off,ros2_client=warn");
        assert!(default_filter(-1).starts_with("warn,") && default_filter(-5).starts_with("error,") && default_filter(1).starts_with("debug,"));
        assert_eq!(default_filter(2), "trace");
        for v in -3..=3 {
            assert!(EnvFilter::try_new(default_filter(v)).is_ok(), "{v}");
        }
        assert_eq!(who("learner", Some("6b23")), "learner run=6b23");
        assert_eq!(who("launcher", None), "launcher");
    }
}
