//! A training run as a Slurm job (issue #43): a real Slurm cluster of three nodes on this
//! machine (`deploy/slurm/local-cluster.sh`: munge, slurmctld and three slurmd, nodes n1..n3,
//! all of them 127.0.0.1), and `deploy/slurm/train.sbatch` submitted as a user submits it,
//! with the test launcher: the learner host on n1, actor hosts on n2 and n3, over Zenoh with
//! mutual TLS on loopback, each node with shared memory of its own (`YANA_IPC_PREFIX`).
//! Needs root (the cluster's daemons; CI runs as root) and Debian's slurm-wlm packages, which
//! the cluster script installs where they are missing (apt). The cluster is stopped when a
//! test ends, however it ends ([`Cluster`]).
//!
//! There is no accounting database on the test cluster (`sacct` does not work): a job's
//! state is read with `scontrol show job -o`, which keeps ended jobs for an hour.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};
use yana_tests::{exclusive, read_csv, root_or_skip, temp_dir};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_default()
}


/// A Slurm cluster on this machine, in a directory of its own; stopped on drop (the test
/// passed, failed or panicked): its jobs cancelled, its daemons ended, nothing left running.
struct Cluster {
    dir: PathBuf,
    conf: String,
}

impl Cluster {
    /// Starts the cluster (installing Slurm where it is missing), or `None` (with a message:
    /// the test is skipped) where this process is not root.
    fn start(tag: &str) -> Option<Self> {
        if !root_or_skip("the Slurm tests (the cluster's daemons)") {
            return None;
        }
        let dir = temp_dir(&format!("slurm-{tag}"));
        let t = Instant::now();
        let out = Self::script("start", &dir);
        // Made before the assertion, so that a cluster that half started is stopped too.
        let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
        let conf = stdout.lines().find_map(|l| l.strip_prefix("export SLURM_CONF=")).unwrap_or("").trim().to_string();
        let cluster = Cluster { conf, dir };
        assert!(out.status.success() && !cluster.conf.is_empty(), "local-cluster.sh start failed:\n{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
        eprintln!("the Slurm cluster is up in {:.1} s", t.elapsed().as_secs_f64());
        Some(cluster)
    }

    /// A directory to submit a job from (its output is written there, its run below it).
    fn job_dir(&self) -> PathBuf {
        let dir = self.dir.join("job");
        std::fs::create_dir_all(&dir).expect("job dir");
        dir
    }

    fn script(cmd: &str, dir: &Path) -> Output {
        Command::new("bash").arg(root().join("deploy/slurm/local-cluster.sh")).arg(cmd).arg(dir).stdin(Stdio::null()).output().expect("local-cluster.sh runs")
    }

    /// A Slurm command of this cluster.
    fn command(&self, program: &str) -> Command {
        let mut c = Command::new(program);
        c.env("SLURM_CONF", &self.conf).stdin(Stdio::null());
        c
    }

    fn run(&self, program: &str, args: &[&str]) -> String {
        let out = self.command(program).args(args).output().unwrap_or_else(|e| panic!("{program} runs: {e}"));
        assert!(out.status.success(), "{program} {}: {}", args.join(" "), String::from_utf8_lossy(&out.stderr));
        String::from_utf8_lossy(&out.stdout).into_owned()
    }

    /// `train.sbatch` submitted from `dir` (its SLURM_SUBMIT_DIR: the job's output
    /// `yana-JOBID.out` is written there) with the test launcher and the run in `dir/run`;
    /// `env` adds YANA_* settings. The job id.
    fn submit(&self, dir: &Path, env: &[(&str, &str)], sbatch_args: &[&str]) -> String {
        let out = self
            .command("sbatch")
            .arg("--parsable")
            .args(sbatch_args)
            .arg(root().join("deploy/slurm/train.sbatch"))
            .current_dir(dir)
            .env("YANA_BIN", env!("CARGO_BIN_EXE_yana-test-launcher"))
            .env("YANA_DEPLOY", root().join("deploy"))
            .env("YANA_RUN_DIR", dir.join("run"))
            .envs(env.iter().copied())
            .output()
            .expect("sbatch runs");
        assert!(out.status.success(), "sbatch: {}", String::from_utf8_lossy(&out.stderr));
        let id = String::from_utf8_lossy(&out.stdout).trim().split(';').next().unwrap_or("").to_string();
        assert!(!id.is_empty() && id.chars().all(|c| c.is_ascii_digit()), "sbatch --parsable said {:?}", String::from_utf8_lossy(&out.stdout));
        id
    }

    /// The job's fields, from `scontrol show job -o` (one line of KEY=VALUE).
    fn job(&self, id: &str) -> HashMap<String, String> {
        let line = self.run("scontrol", &["show", "job", "-o", id]);
        line.split_whitespace().filter_map(|kv| kv.split_once('=')).map(|(k, v)| (k.to_string(), v.to_string())).collect()
    }

    /// Waits until `f` holds for the job's fields; fails the test (with the job's output and
    /// its hosts' logs) past `limit`.
    fn wait_job(&self, run: &Submitted, what: &str, limit: Duration, f: impl Fn(&HashMap<String, String>) -> bool) -> HashMap<String, String> {
        let deadline = Instant::now() + limit;
        loop {
            let job = self.job(&run.id);
            if f(&job) {
                return job;
            }
            if Instant::now() > deadline {
                panic!("job {}: no {what} within {limit:?}; JobState={:?} Reason={:?}\n{}", run.id, job.get("JobState"), job.get("Reason"), run.report());
            }
            std::thread::sleep(Duration::from_millis(250));
        }
    }

    /// Waits for the job to end: its final fields.
    fn wait_end(&self, run: &Submitted, limit: Duration) -> HashMap<String, String> {
        const ENDED: [&str; 8] = ["COMPLETED", "FAILED", "CANCELLED", "TIMEOUT", "NODE_FAIL", "OUT_OF_MEMORY", "BOOT_FAIL", "DEADLINE"];
        self.wait_job(run, "end", limit, |j| j.get("JobState").is_some_and(|s| ENDED.contains(&s.as_str())))
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let out = Self::script("stop", &self.dir);
        if !out.status.success() {
            eprintln!("local-cluster.sh stop: {}", String::from_utf8_lossy(&out.stderr));
        }
        // A failed test keeps the cluster's logs and the run (DIR/log/, DIR/job/) to look at.
        if !std::thread::panicking() && out.status.success() {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
    }
}

/// A submitted job and where it writes.
struct Submitted {
    id: String,
    dir: PathBuf,
}

impl Submitted {
    fn run_dir(&self) -> PathBuf {
        self.dir.join("run")
    }
    fn learner(&self) -> PathBuf {
        self.run_dir().join("learner")
    }
    fn output(&self) -> String {
        read(&self.dir.join(format!("yana-{}.out", self.id)))
    }
    /// The job's output and every host's log, for a failure's message.
    fn report(&self) -> String {
        let mut s = format!("--- yana-{}.out:\n{}", self.id, self.output());
        for node in ["n1", "n2", "n3"] {
            let log = self.run_dir().join(format!("logs/slurm-{node}.log"));
            s += &format!("\n--- {}:\n{}", log.display(), read(&log));
        }
        s += &format!("\n--- learner gateway.log:\n{}", read(&self.learner().join("logs/gateway.log")));
        for node in ["n2", "n3"] {
            let log = self.run_dir().join(format!("actors-{node}/logs/gateway.log"));
            s += &format!("\n--- {}:\n{}", log.display(), read(&log));
        }
        s
    }

    /// Every actor's row of counts.csv: something sent, and all of it arrived (each once),
    /// at least `steps` in all.
    fn assert_nothing_lost(&self, actors: usize, steps: u64) -> Vec<HashMap<String, String>> {
        let counts = read_csv(&self.learner().join("counts.csv"));
        assert_eq!(counts.len(), actors, "{counts:?}\n{}", self.report());
        for row in &counts {
            let (sent, received): (u64, u64) = (row["sent"].parse().expect("sent"), row["received"].parse().expect("received"));
            assert!(sent > 0, "actor {} sent nothing: {counts:?}", row["actor"]);
            assert_eq!(sent, received, "actor {} lost transitions: {counts:?}\n{}", row["actor"], self.report());
            assert_eq!(row["lost"], "0", "{counts:?}");
        }
        let total: u64 = counts.iter().map(|r| r["received"].parse::<u64>().expect("received")).sum();
        assert!(total >= steps, "{total} transitions for a {steps}-step budget: {counts:?}");
        counts
    }

    /// No node left shared memory behind: the job's prefixes are `yana_<job>_<node>`.
    fn assert_no_shared_memory_left(&self) {
        let prefix = format!("yana_{}_", self.id);
        let mut left: Vec<String> = std::fs::read_dir("/dev/shm")
            .into_iter()
            .flatten()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with(&format!("iox2_{prefix}")) && !n.ends_with(".global_mgmt"))
            .collect();
        for e in std::fs::read_dir("/tmp").into_iter().flatten().flatten() {
            let n = e.file_name().to_string_lossy().into_owned();
            if n.starts_with(&format!("iceoryx2-{prefix}")) {
                let files = walk(&e.path());
                left.extend(files);
            }
        }
        assert!(left.is_empty(), "shared-memory files left behind: {left:?}");
    }

    fn remove_files(&self) {
        // Removes what iceoryx2's node counters (`*.global_mgmt`, kept by design) left too.
        let prefix = format!("yana_{}_", self.id);
        for e in std::fs::read_dir("/dev/shm").into_iter().flatten().flatten() {
            if e.file_name().to_string_lossy().starts_with(&format!("iox2_{prefix}")) {
                let _ = std::fs::remove_file(e.path());
            }
        }
        for e in std::fs::read_dir("/tmp").into_iter().flatten().flatten() {
            if e.file_name().to_string_lossy().starts_with(&format!("iceoryx2-{prefix}")) {
                let _ = std::fs::remove_dir_all(e.path());
            }
        }
    }
}

fn walk(p: &Path) -> Vec<String> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(p).into_iter().flatten().flatten() {
        let path = e.path();
        if path.is_dir() {
            out.extend(walk(&path));
        } else {
            out.push(path.display().to_string());
        }
    }
    out
}

/// A small run's settings (as `tests/tests/multihost.rs`'s), for YANA_SET.
const SMALL: &str = "train.steps_per_epoch=400 runner.eval_episodes=1 runner.select_episodes=4 runner.end_check=false runner.weights_every=20";

/// Both actor hosts joined the learner host, with 2 actors each (indices 0..2 and 2..4, in
/// the order they joined).
fn assert_hosts_joined(run: &Submitted) {
    let gw = read(&run.learner().join("logs/gateway.log"));
    for host in ["n2", "n3"] {
        assert!(gw.contains(&format!("host {host} joined with 2 actor(s)")), "host {host} never joined:\n{}", run.report());
    }
}

/// Waits until both actor hosts are in, their sessions up (one may have been started again
/// by the batch script), and the run's first epoch closed. The signal may then come within
/// the first second of the hosts' sessions, while Zenoh 1.10.2's TLS link may still flap
/// (docs/FAULTS.md); a gateway outlasts it on any of its threads.
fn wait_first_epoch(cluster: &Cluster, run: &Submitted) {
    let metrics = run.learner().join("metrics.csv");
    let gateway_log = run.learner().join("logs/gateway.log");
    let t = Instant::now();
    let joined = || ["n2", "n3"].iter().all(|h| read(&gateway_log).contains(&format!("host {h} is connected")));
    while !(read(&metrics).contains("charts/epoch") && joined()) {
        assert!(t.elapsed() < Duration::from_secs(180), "no epoch closed, or not both actor hosts in, in 180 s:\n{}", run.report());
        let state = cluster.job(&run.id).get("JobState").cloned().unwrap_or_default();
        assert!(state == "RUNNING" || state == "PENDING", "job {} is {state} before its first epoch:\n{}", run.id, run.report());
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// The learner stopped cleanly (its checkpoint written) and, at the stop, every transition
/// its actors had sent had arrived (the learner's own count, in its log).
fn assert_clean_stop(run: &Submitted) {
    assert!(run.learner().join("checkpoint/learner.ckpt").is_file(), "no checkpoint:\n{}", run.report());
    let learner_log = read(&run.learner().join("logs/learner.log"));
    let stop = learner_log.lines().rfind(|l| l.contains("interrupted after")).unwrap_or_else(|| panic!("no clean stop in learner.log:\n{learner_log}"));
    let number_after = |what: &str| -> u64 {
        let rest = &stop[stop.find(what).unwrap_or_else(|| panic!("{what:?} in {stop:?}")) + what.len()..];
        rest.chars().take_while(char::is_ascii_digit).collect::<String>().parse().unwrap_or_else(|e| panic!("{stop:?}: {e}"))
    };
    let (sent, received) = (number_after("transitions sent "), number_after(", received "));
    assert!(sent > 0 && sent == received, "at the stop: {stop}");
}

#[test]
fn a_run_as_a_slurm_job_trains_on_three_nodes_and_every_transition_crosses() {
    let _lock = exclusive();
    let Some(cluster) = Cluster::start("job") else { return };
    let dir = cluster.job_dir();
    let t = Instant::now();
    let id = cluster.submit(&dir, &[("YANA_STEPS", "1600"), ("YANA_SET", SMALL)], &["--time=10"]);
    let run = Submitted { id, dir };
    let job = cluster.wait_end(&run, Duration::from_secs(300));
    eprintln!("job {} ended in {:.1} s", run.id, t.elapsed().as_secs_f64());
    assert_eq!((job["JobState"].as_str(), job["ExitCode"].as_str()), ("COMPLETED", "0:0"), "{}", run.report());
    assert_eq!(job["Restarts"], "0");
    // The learner host on the first node, an actor host on each other one; each step in its
    // own shared-memory namespace, and the first node's address for the actor hosts.
    let out = run.output();
    assert!(out.contains("learner host n1 (127.0.0.1:7447)") && out.contains("actor hosts n2 n3"), "{out}");
    for node in ["n1", "n2", "n3"] {
        let log = read(&run.run_dir().join(format!("logs/slurm-{node}.log")));
        assert!(log.contains(&format!("YANA_IPC_PREFIX=yana_{}_{node}", run.id)), "{node}: {log}");
    }
    // Mutual TLS with the run's certificates.
    for host in ["learner", "n2", "n3"] {
        assert!(run.run_dir().join("certs").join(host).join("host.pem").is_file(), "no certificate for {host}");
    }
    assert!(out.contains("the run finished: best model in"), "{out}");
    assert!(run.learner().join("best/model.toml").is_file() && run.learner().join("best/actor.bpk").is_file(), "no best/:\n{}", run.report());
    assert!(run.run_dir().join("finished").is_file());
    assert_hosts_joined(&run);
    run.assert_nothing_lost(4, 1600);
    // Each actor host kept the learner host's configuration, with its own actor count.
    let cfg = read(&run.run_dir().join("actors-n2/config.toml"));
    assert!(cfg.contains("steps_per_epoch = 400") && cfg.contains("actors = 2"), "{cfg}");
    run.assert_no_shared_memory_left();
    run.remove_files();
}

/// The requeue drill: a job told that its time is nearly up (SIGUSR1 to the batch shell,
/// what `--signal=B:USR1@120` sends) once the first epoch closed stops every host cleanly,
/// requeues itself and comes back under the same job id, resumes the run from its
/// checkpoint, reaches its budget, and nothing any actor sent was lost.
#[test]
fn a_slurm_job_told_its_time_is_up_requeues_resumes_and_loses_nothing() {
    let _lock = exclusive();
    let Some(cluster) = Cluster::start("requeue") else { return };
    let dir = cluster.job_dir();
    let steps: u64 = 4000;
    let steps_arg = steps.to_string();
    let id = cluster.submit(&dir, &[("YANA_STEPS", steps_arg.as_str()), ("YANA_SET", SMALL)], &["--time=15"]);
    let run = Submitted { id, dir };
    wait_first_epoch(&cluster, &run);
    let stopped_at = Instant::now();
    cluster.run("scancel", &["--signal=USR1", "--batch", &run.id]);
    // Slurm holds a requeued job about 120 s (BeginTime) before it may start again.
    let job = cluster.wait_job(&run, "requeue", Duration::from_secs(180), |j| j.get("Restarts").is_some_and(|r| r == "1") && j.get("JobState").is_some_and(|s| s == "PENDING"));
    eprintln!("job {} stopped and requeued {:.1} s after SIGUSR1 (Reason={:?})", run.id, stopped_at.elapsed().as_secs_f64(), job.get("Reason"));
    let out = run.output();
    assert!(out.contains("stopped cleanly") && out.contains("requeueing job"), "{}", run.report());
    // The learner host stopped cleanly (the launcher's 130) and told the actor hosts to stop,
    // which then exited by themselves (0) once their last transitions were counted.
    assert!(out.contains("step yana-learner ended with status 130"), "{}", run.report());
    for step in ["yana-actors-n2", "yana-actors-n3"] {
        assert!(out.contains(&format!("step {step} ended with status 0")) && !out.contains(&format!("asked step {step} to stop")), "{step}:\n{}", run.report());
    }
    assert!(run.learner().join("checkpoint/learner.ckpt").is_file(), "no checkpoint:\n{}", run.report());
    assert_clean_stop(&run);
    // Start it now rather than in 120 s. Not at once: a job started again within the second
    // of its requeue finds its credential still revoked on the node and fails for good
    // ("Killing non-startable batch JobId=...: Job credential revoked", slurm 22.05).
    std::thread::sleep(Duration::from_secs(3));
    cluster.run("scontrol", &["update", &format!("jobid={}", run.id), "StartTime=now"]);
    let job = cluster.wait_end(&run, Duration::from_secs(400));
    assert_eq!((job["JobState"].as_str(), job["ExitCode"].as_str(), job["Restarts"].as_str()), ("COMPLETED", "0:0", "1"), "{}", run.report());
    let out = run.output();
    assert!(out.contains("resuming the run in") && out.contains("the run finished: best model in"), "{}", run.report());
    let n1 = read(&run.run_dir().join("logs/slurm-n1.log"));
    assert!(n1.contains("(restart 1)") && n1.contains("--resume"), "{n1}");
    assert_eq!(read(&run.learner().join("launches")).trim(), "2", "the run was launched twice, once resumed");
    assert!(run.learner().join("best/model.toml").is_file(), "no best/:\n{}", run.report());
    // The hosts came back under their names with their actor indices, as new incarnations
    // (the second join of each: 2 << 16, or later had a host failed and been started again);
    // every transition of both launches arrived, once.
    assert_hosts_joined(&run);
    let counts = run.assert_nothing_lost(4, steps);
    for row in &counts {
        assert!(row["incarnation"].parse::<u32>().expect("incarnation") >> 16 >= 2, "{counts:?}");
    }
    run.assert_no_shared_memory_left();
    run.remove_files();
}

/// `scancel`: Slurm's SIGTERM reaches every process of the job at once; the run stops
/// cleanly well within KillWait (30 s on the test cluster, Slurm's default), is not
/// requeued, and the same `sbatch` with the same run directory resumes it to its budget.
#[test]
fn a_cancelled_slurm_job_stops_cleanly_within_kill_wait_and_sbatch_resumes_it() {
    let _lock = exclusive();
    let Some(cluster) = Cluster::start("scancel") else { return };
    let dir = cluster.job_dir();
    let env = [("YANA_STEPS", "4000"), ("YANA_SET", SMALL)];
    let run = Submitted { id: cluster.submit(&dir, &env, &["--time=15"]), dir: dir.clone() };
    wait_first_epoch(&cluster, &run);
    let t = Instant::now();
    cluster.run("scancel", &[&run.id]);
    let job = cluster.wait_end(&run, Duration::from_secs(60));
    let took = t.elapsed();
    eprintln!("job {} stopped {:.1} s after scancel", run.id, took.as_secs_f64());
    if std::env::var_os("YANA_SLURM_REPORT").is_some() {
        eprintln!("{}", run.report());
    }
    assert_eq!((job["JobState"].as_str(), job["Restarts"].as_str()), ("CANCELLED", "0"), "{}", run.report());
    // Well within KillWait: the gateway no longer leaves at the signal, so the learner does
    // not wait for goodbyes that cannot cross (it took about 21 s of the 30 s when it did).
    assert!(took < Duration::from_secs(20), "{took:?} to stop after scancel:\n{}", run.report());
    let out = run.output();
    assert!(out.contains("SIGTERM: stopping cleanly, no requeue") && !out.contains("requeueing job"), "{}", run.report());
    assert_clean_stop(&run);
    run.assert_no_shared_memory_left();
    // The same submission again: it finds the run and resumes it.
    let again = Submitted { id: cluster.submit(&dir, &env, &["--time=15"]), dir };
    let job = cluster.wait_end(&again, Duration::from_secs(300));
    assert_eq!((job["JobState"].as_str(), job["ExitCode"].as_str()), ("COMPLETED", "0:0"), "{}", again.report());
    assert!(again.output().contains("resuming the run in") && again.output().contains("the run finished: best model in"), "{}", again.report());
    again.assert_nothing_lost(4, 4000);
    again.assert_no_shared_memory_left();
    run.remove_files();
    again.remove_files();
}
