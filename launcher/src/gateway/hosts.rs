//! The learner host's register of actor hosts: which actor indices each host's actors use,
//! and from which incarnation each launch of it counts. Pure but for [`Hosts::load`] and
//! [`Hosts::save`]; kept in `RUN_DIR/hosts.toml`, so that a restarted gateway, or a resumed
//! run, gives a returning host the same indices.
//!
//! Indices `0 .. local actors` belong to the learner host's own actors; each actor host
//! gets the next free block of the size it asks for at its first join, and keeps it. A new
//! launch of a host (a restarted launcher) gets fresh incarnations (`joins << 16`), so the
//! learner never mistakes its actors for the previous launch's; a reconnect of the same
//! launch keeps its incarnations.

use super::wire::{JoinRequest, valid_name};
use serde::{Deserialize, Serialize};
use std::path::Path;
use yana_shared::ipc::MAX_ACTORS;

/// One actor host.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HostEntry {
    /// Its name.
    pub name: String,
    /// Its actors' first index.
    pub first_actor: u32,
    /// How many indices it holds.
    pub actors: u32,
    /// Its latest launch.
    pub launch: u64,
    /// Launches seen so far.
    pub joins: u32,
}

/// Every actor host of a run.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Hosts {
    /// Actors of the learner host itself (indices below this).
    pub local_actors: u32,
    /// The actor hosts, in the order they first joined.
    #[serde(default)]
    pub host: Vec<HostEntry>,
}

/// Where a joining host's actors go.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Placement {
    /// First actor index.
    pub first_actor: u32,
    /// First incarnation.
    pub first_incarnation: u32,
    /// Whether this is a new launch (rather than a reconnect).
    pub new_launch: bool,
}

impl Hosts {
    /// An empty register for a learner host with `local_actors` actors of its own.
    pub fn new(local_actors: u32) -> Self {
        Self { local_actors, host: Vec::new() }
    }

    /// Admits `req` to run `run_id`, or says why not.
    pub fn join(&mut self, req: &JoinRequest, run_id: &str) -> Result<Placement, String> {
        if let Some(r) = &req.run_id {
            if r != run_id {
                return Err(format!("this learner host runs run {run_id}, not run {r}: start the actor host without --run, or point it at the host of run {r}"));
            }
        }
        if !valid_name(&req.host) {
            return Err(format!("host name {:?} is not 1 to 64 letters, digits, '-', '_' or '.'", req.host));
        }
        if req.actors == 0 {
            return Err(format!("host {} asks for 0 actors", req.host));
        }
        if let Some(e) = self.host.iter_mut().find(|e| e.name == req.host) {
            if req.actors > e.actors {
                return Err(format!(
                    "host {} joined this run with {} actor(s) (indices {}..{}); it may come back with at most that many, or join under another --host name",
                    e.name, e.actors, e.first_actor, e.first_actor + e.actors
                ));
            }
            let new_launch = e.launch != req.launch;
            if new_launch {
                e.launch = req.launch;
                e.joins += 1;
            }
            return Ok(Placement { first_actor: e.first_actor, first_incarnation: e.joins << 16, new_launch });
        }
        let first = self.host.iter().map(|e| e.first_actor + e.actors).max().unwrap_or(0).max(self.local_actors);
        if (first + req.actors) as usize > MAX_ACTORS {
            return Err(format!(
                "the run has room for {} more actor(s) ({} in use of at most {MAX_ACTORS}); host {} asks for {}",
                MAX_ACTORS as u32 - first.min(MAX_ACTORS as u32), first, req.host, req.actors
            ));
        }
        self.host.push(HostEntry { name: req.host.clone(), first_actor: first, actors: req.actors, launch: req.launch, joins: 1 });
        Ok(Placement { first_actor: first, first_incarnation: 1 << 16, new_launch: true })
    }

    /// The register in `path`, or a new one if there is none.
    pub fn load(path: &Path, local_actors: u32) -> anyhow::Result<Self> {
        use anyhow::Context;
        if !path.exists() {
            return Ok(Self::new(local_actors));
        }
        let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
        let hosts: Self = toml::from_str(&text).with_context(|| format!("{}: not a hosts register", path.display()))?;
        if hosts.local_actors != local_actors {
            anyhow::bail!("{}: local_actors = {} but this learner host runs {local_actors}; the indices would overlap", path.display(), hosts.local_actors);
        }
        Ok(hosts)
    }

    /// Writes the register to `path` atomically.
    pub fn save(&self, path: &Path) -> anyhow::Result<()> {
        use anyhow::Context;
        let text = toml::to_string(self).context("serialise hosts register")?;
        yana_shared::run::write_atomic(path, format!("# actor hosts of this run (written by the gateway)\n{text}").as_bytes())
            .with_context(|| format!("cannot write {}", path.display()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn req(host: &str, launch: u64, actors: u32) -> JoinRequest {
        JoinRequest { host: host.into(), launch, actors, run_id: None }
    }

    #[test]
    fn hosts_get_disjoint_blocks_after_the_local_actors_and_keep_them() {
        let mut h = Hosts::new(2);
        let a = h.join(&req("a", 1, 3), "r").expect("a");
        let b = h.join(&req("b", 1, 4), "r").expect("b");
        assert_eq!((a.first_actor, b.first_actor), (2, 5));
        // A reconnect of the same launch keeps everything; a new launch gets new incarnations.
        assert_eq!(h.join(&req("a", 1, 3), "r"), Ok(Placement { new_launch: false, ..a }));
        let a2 = h.join(&req("a", 2, 2), "r").expect("a again");
        assert_eq!((a2.first_actor, a2.first_incarnation, a2.new_launch), (2, 2 << 16, true));
    }

    #[test]
    fn refusals_say_why() {
        let mut h = Hosts::new(30);
        let e = h.join(&JoinRequest { run_id: Some("other".into()), ..req("a", 1, 1) }, "mine").unwrap_err();
        assert!(e.contains("runs run mine, not run other"), "{e}");
        assert!(h.join(&req("a/b", 1, 1), "mine").unwrap_err().contains("host name"));
        assert!(h.join(&req("a", 1, 0), "mine").unwrap_err().contains("0 actors"));
        assert!(h.join(&req("a", 1, 3), "mine").unwrap_err().contains("room for 2 more"));
        h.join(&req("a", 1, 2), "mine").expect("fits");
        assert!(h.join(&req("a", 2, 3), "mine").unwrap_err().contains("at most that many"));
    }

    #[test]
    fn the_register_survives_a_save_and_load() {
        let dir = std::env::temp_dir().join(format!("yana-hosts-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join("hosts.toml");
        let mut h = Hosts::new(1);
        h.join(&req("a", 9, 2), "r").expect("a");
        h.save(&path).expect("save");
        assert_eq!(Hosts::load(&path, 1).expect("load"), h);
        assert!(Hosts::load(&path, 3).unwrap_err().to_string().contains("overlap"));
        std::fs::write(&path, "local_actors = \"x\"").expect("write");
        assert!(Hosts::load(&path, 1).unwrap_err().to_string().contains("hosts.toml"));
        std::fs::remove_dir_all(&dir).ok();
    }
}
