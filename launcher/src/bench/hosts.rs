//! The scaling sweep's two-host points (`bench --scaling --hosts`): a learner host and an actor
//! host, each in a network namespace of its own (a veth pair between them) with private shared
//! memory, so that transitions cross only over Zenoh, as between two machines. What the two
//! "hosts" still share is this machine: its cores, its memory bandwidth and its disk. Needs
//! root and iproute2 (the multi-host tests' set-up, `tests/tests/multihost.rs`).

use super::bench_id;
use super::e2e::{E2e, read_metrics};
use anyhow::{Context, Result, bail};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

/// Two network namespaces joined by a veth pair; removed on drop.
struct Net {
    learner: String,
    actors: String,
    learner_ip: String,
}

fn ip(args: &[&str]) -> Result<()> {
    let out = Command::new("ip").args(args).output().context("cannot run ip (install iproute2: bash deploy/setup.sh)")?;
    if !out.status.success() {
        bail!("ip {}: {}", args.join(" "), String::from_utf8_lossy(&out.stderr).trim());
    }
    Ok(())
}

impl Net {
    fn new() -> Result<Self> {
        let uid = std::fs::read_to_string("/proc/self/status")
            .ok()
            .and_then(|s| s.lines().find(|l| l.starts_with("Uid:")).and_then(|l| l.split_whitespace().nth(1).map(str::to_string)));
        if uid.as_deref() != Some("0") {
            bail!("bench --scaling --hosts needs root for network namespaces (uid {})", uid.unwrap_or_default());
        }
        let tag = format!("{}", std::process::id() % 100_000);
        let net = Net { learner: format!("ybl{tag}"), actors: format!("yba{tag}"), learner_ip: "10.77.251.1".into() };
        let (lif, aif) = (format!("vbl{tag}"), format!("vba{tag}"));
        ip(&["netns", "add", &net.learner])?;
        ip(&["netns", "add", &net.actors])?;
        ip(&["link", "add", &lif, "type", "veth", "peer", "name", &aif])?;
        ip(&["link", "set", &lif, "netns", &net.learner])?;
        ip(&["link", "set", &aif, "netns", &net.actors])?;
        ip(&["-n", &net.learner, "addr", "add", &format!("{}/24", net.learner_ip), "dev", &lif])?;
        ip(&["-n", &net.actors, "addr", "add", "10.77.251.2/24", "dev", &aif])?;
        for (ns, dev) in [(&net.learner, &lif), (&net.actors, &aif)] {
            ip(&["-n", ns, "link", "set", dev, "up"])?;
            ip(&["-n", ns, "link", "set", "lo", "up"])?;
        }
        Ok(net)
    }

    /// This executable in namespace `ns` with private `/dev/shm` and `/tmp/iceoryx2`.
    fn launcher(&self, ns: &str, log: &std::path::Path, args: &[String]) -> Result<Child> {
        std::fs::create_dir_all("/tmp/iceoryx2").context("/tmp/iceoryx2")?;
        let exe = std::env::current_exe().context("own executable")?;
        let log = std::fs::File::create(log).with_context(|| format!("cannot create {}", log.display()))?;
        let script = "mount -t tmpfs tmpfs /dev/shm && mount -t tmpfs tmpfs /tmp/iceoryx2 && exec \"$0\" \"$@\"";
        Command::new("ip")
            .args(["netns", "exec", ns, "unshare", "-m", "sh", "-c", script])
            .arg(exe)
            .args(args)
            // Each host's iceoryx2 files go to its private /tmp/iceoryx2 and /dev/shm, not to
            // a prefix of the caller's that both hosts would see.
            .env_remove(yana_shared::ipc::IPC_PREFIX_ENV)
            .stdin(Stdio::null())
            .stdout(log.try_clone()?)
            .stderr(log)
            .spawn()
            .context("cannot start ip netns exec")
    }
}

impl Drop for Net {
    fn drop(&mut self) {
        for ns in [&self.learner, &self.actors] {
            let _ = Command::new("ip").args(["netns", "del", ns]).status();
        }
    }
}

/// A training run across two hosts on this machine: `local` actors on the learner host,
/// `remote` on the actor host, `--set` of each of `sets`, measured for `seconds` after the
/// actor host has joined and a warm-up, then both stopped with SIGINT. The rates are the
/// learner's (every host's transitions).
pub(super) fn two_host_run(local: usize, remote: usize, seconds: f64, sets: &[&str]) -> Result<E2e> {
    let net = Net::new()?;
    let root = std::env::temp_dir().join(bench_id("h"));
    std::fs::create_dir_all(&root)?;
    let (ldir, adir) = (root.join("learner"), root.join("actors"));
    let endpoint = format!("tcp/{}:7447", net.learner_ip);
    let mut largs: Vec<String> = ["--role", "learner", "--listen", &endpoint, "--insecure", "--quiet", "--steps", "1000000000"].map(String::from).to_vec();
    largs.extend(["--actors".into(), local.to_string(), "--run-dir".into(), ldir.display().to_string()]);
    let mut aargs: Vec<String> = ["--role", "actors", "--connect", &endpoint, "--insecure", "--quiet", "--host", "bench-b"].map(String::from).to_vec();
    aargs.extend(["--actors".into(), remote.to_string(), "--run-dir".into(), adir.display().to_string()]);
    for s in ["train.steps_per_epoch=1000000000", "runner.metrics_every=20"].iter().chain(sets) {
        largs.extend(["--set".into(), s.to_string()]);
    }
    let mut learner = net.launcher(&net.learner, &root.join("learner.log"), &largs)?;
    let mut actors = net.launcher(&net.actors, &root.join("actors.log"), &aargs)?;
    // The actor host joins within a second or two (deploy/README: 0.1-0.2 s on loopback);
    // the window starts after that and the warm-up.
    let warm = (seconds * 0.25).max(1.0) + 3.0;
    std::thread::sleep(Duration::from_secs_f64(warm + seconds));
    for c in [&actors, &learner] {
        let _ = Command::new("kill").args(["-INT", &c.id().to_string()]).status();
    }
    let (ls, as_) = (learner.wait()?, actors.wait()?);
    let interrupted = |s: std::process::ExitStatus| s.success() || s.code() == Some(yana_shared::exit::Exit::Interrupted.code());
    if !interrupted(ls) || !interrupted(as_) {
        bail!("two-host bench run failed (learner host {ls}, actor host {as_}); see {}", root.display());
    }
    let e = read_metrics(&ldir, warm, false, Vec::new())?;
    let _ = std::fs::remove_dir_all(&root);
    Ok(e)
}
