#![cfg_attr(not(feature = "rerun"), allow(missing_docs))]
#![cfg(feature = "rerun")]
//! Rerun recordings, read back with the Rerun SDK (`rerun-sdk`, deploy/setup.sh): `launcher
//! sim --record` against the simulator's own account of each episode, and `launcher train
//! --viewer` streaming actor 0 live into a headless Rerun server (`rerun --save`).

use std::path::Path;
use std::os::unix::process::CommandExt;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use yana_tests::{IpcFiles, exclusive, temp_dir};

fn launcher() -> Command {
    Command::new(env!("CARGO_BIN_EXE_yana-test-launcher"))
}

/// Runs `deploy/python/check_rerun.py ARGS...`; its output, or what it said when it failed.
fn check_rerun(args: &[&std::ffi::OsStr]) -> Result<String, String> {
    let out = Command::new("python3")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/python/check_rerun.py"))
        .args(args)
        .output()
        .map_err(|e| format!("python3 does not run ({e}); deploy/setup.sh installs it with rerun-sdk"))?;
    let said = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    if out.status.success() { Ok(said) } else { Err(said) }
}

#[test]
fn sim_recordings_read_back_by_the_rerun_sdk_match_the_simulators_episodes() {
    let dir = temp_dir("rerun-sim");
    let cfg = dir.join("config.toml");
    // Machinery and walkers too, so that their entities are checked.
    std::fs::write(&cfg, "[strangers]\nmachinery = [1, 1]\nwalkers = [2, 2]\n").expect("config");
    let rec = dir.join("rec");
    let out = launcher()
        .args(["sim", "--episodes", "2", "--robots", "3", "--seed", "5", "--config"])
        .arg(&cfg)
        .arg("--record")
        .arg(&rec)
        .output()
        .expect("launcher runs");
    let log = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "sim failed:\n{log}");
    assert!(log.contains("2 recordings in"), "{log}");
    for k in 1..=2 {
        let rrd = rec.join(format!("episode_{k:03}.rrd"));
        let size = std::fs::metadata(&rrd).map(|m| m.len()).unwrap_or(0);
        assert!(size > 1000 && size < 5_000_000, "{}: {size} bytes", rrd.display());
        // The JSON's steps are the ones `sim` printed.
        let json: serde_json::Value = serde_json::from_slice(&std::fs::read(rec.join(format!("episode_{k:03}.json"))).expect("json")).expect("parse");
        assert!(log.contains(&format!("episode {k} ({} scene steps)", json["steps"])), "{log}\n{json}");
        assert_eq!(json["robots"].as_array().map(Vec::len), Some(3));
    }
    let said = check_rerun(&[rec.as_os_str()]).unwrap_or_else(|e| panic!("check_rerun.py: {e}"));
    assert!(said.contains("2 of 2 recordings match the simulator"), "{said}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_recording_flag_of_a_bad_directory_names_it() {
    let dir = temp_dir("rerun-bad");
    let file = dir.join("not-a-dir");
    std::fs::write(&file, "x").expect("file");
    let out = launcher().args(["sim", "--episodes", "1", "--record"]).arg(&file).output().expect("launcher runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(err.contains("--record") && err.contains("not-a-dir"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A free local TCP port (the OS picks one; it is free again once the probe is dropped).
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").and_then(|l| l.local_addr()).map(|a| a.port()).expect("a free port")
}

#[test]
fn train_viewer_streams_actor_0_to_a_running_rerun_server() {
    let _lock = exclusive();
    let dir = temp_dir("rerun-live");
    let ipc = IpcFiles::new("rerunlive");
    let port = free_port();
    let saved = dir.join("live.rrd");
    // The SDK's own server, headless: it takes what SDKs send and writes it to a file. `rerun`
    // is pip's Python wrapper, which runs the native server as its child: in a process group
    // of their own, so that stopping it stops both and leaves no server behind.
    let mut server = Command::new("rerun")
        .process_group(0)
        .args(["--port", &port.to_string(), "--save"])
        .arg(&saved)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("`rerun` runs (pip install rerun-sdk, deploy/setup.sh)");
    let started = Instant::now();
    while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(started.elapsed() < Duration::from_secs(30), "the rerun server never listened on {port}");
        std::thread::sleep(Duration::from_millis(100));
    }
    let run = dir.join("run");
    let out = ipc
        .command(env!("CARGO_BIN_EXE_yana-test-launcher"))
        .args(["--actors", "1", "--steps", "800", "--quiet", "--run-dir"])
        .arg(&run)
        .args(["--set", "train.steps_per_epoch=400", "--set", "runner.eval_episodes=1", "--set", "runner.select_episodes=2", "--set", "runner.end_check=false"])
        .args(["--viewer", &format!("rerun+http://127.0.0.1:{port}/proxy")])
        .output()
        .expect("launcher runs");
    let log = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "train failed:\n{log}");
    assert!(log.contains("streams its scenes to the Rerun viewer"), "{log}");
    // The actor's own count of what it handed to the viewer thread.
    let actor_log = std::fs::read_to_string(run.join("logs/actor-0.log")).unwrap_or_default();
    assert!(actor_log.contains("frames sent"), "{actor_log}");
    stop_server(&mut server);
    let said = check_rerun(&[std::ffi::OsStr::new("--live"), saved.as_os_str()]).unwrap_or_else(|e| panic!("check_rerun.py --live: {e}\nactor log:\n{actor_log}"));
    assert!(said.contains("robots ['0'"), "{said}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Stops the `rerun --save` server the way a user would (Ctrl-C: it then closes its file),
/// then SIGTERM, then SIGKILL, each only if the one before did not stop it within its time,
/// each sent to its whole process group (the Python wrapper and the native server it runs:
/// signalling the wrapper alone left the server running, orphaned, where SIGINT is ignored),
/// and done only when no process of the group is left. A process started with SIGINT ignored
/// (`cargo test` from a background subshell without job control) keeps running on SIGINT;
/// the test then goes on after the SIGTERM, or fails saying so, instead of waiting forever.
fn stop_server(server: &mut std::process::Child) {
    let group = format!("-{}", server.id());
    let wait = |server: &mut std::process::Child, secs: u64| {
        let until = Instant::now() + Duration::from_secs(secs);
        while Instant::now() < until {
            let _ = server.try_wait();
            // `kill -0` fails once no process of the group is left (the wrapper reaped above).
            let left = Command::new("kill").args(["-0", "--", &group]).stderr(Stdio::null()).status().is_ok_and(|s| s.success());
            if !left {
                return true;
            }
            std::thread::sleep(Duration::from_millis(100));
        }
        false
    };
    for (signal, secs) in [("-INT", 10), ("-TERM", 10)] {
        let _ = Command::new("kill").args([signal, "--", &group]).status();
        if wait(server, secs) {
            if signal != "-INT" {
                eprintln!("the rerun server ignored SIGINT and stopped on SIGTERM: is SIGINT ignored where the tests run (a background shell without job control)?");
            }
            return;
        }
    }
    let _ = Command::new("kill").args(["-KILL", "--", &group]).status();
    let _ = server.wait();
    panic!("the rerun server stopped neither on SIGINT nor on SIGTERM; killed");
}
