//! What the learner host's gateway knows of each actor host's link: connected, over which of
//! its sessions, or lost since when. Pure but for [`Links::load`] and [`Links::save`]; kept
//! in `RUN_DIR/links.toml`, rewritten on every change, so that the launcher's progress
//! watchdog can say which host a standing-still run waits for, and since when (and a user can
//! look).
//!
//! An actor host's gateway opens a new session each time it lost the learner host, and its
//! liveliness token carries the session's number (`.../alive/host/<name>/<session>`): the
//! token of a lost session may go after the new one's arrived, so a host is connected while
//! any of its sessions' tokens is alive.

use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::Duration;

/// One actor host's link.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HostLink {
    /// The host's name.
    pub name: String,
    /// Its sessions whose liveliness tokens are alive (none: the host is lost).
    #[serde(default)]
    pub sessions: Vec<String>,
    /// When it last became connected or lost, milliseconds since the Unix epoch.
    pub since_unix_ms: u64,
}

impl HostLink {
    /// Whether the host is connected.
    pub fn connected(&self) -> bool {
        !self.sessions.is_empty()
    }
}

/// Every actor host's link, in the order they first connected.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Links {
    /// The hosts.
    #[serde(default)]
    pub host: Vec<HostLink>,
}

/// What a liveliness sample changed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Change {
    /// The host was lost (or unknown) and is connected now.
    Connected,
    /// The host's last session went: it is lost now.
    Lost,
    /// Nothing a reader of the file would see (another session of a connected host).
    None,
}

impl Links {
    /// A host's session `session` is alive (its token arrived) at `now_ms`.
    pub fn put(&mut self, host: &str, session: &str, now_ms: u64) -> Change {
        let h = self.entry(host, now_ms);
        let was = h.connected();
        if !h.sessions.iter().any(|s| s == session) {
            h.sessions.push(session.to_string());
        }
        if was {
            return Change::None;
        }
        h.since_unix_ms = now_ms;
        Change::Connected
    }

    /// A host's session `session` went (its token was undeclared, or its lease ran out).
    pub fn delete(&mut self, host: &str, session: &str, now_ms: u64) -> Change {
        let h = self.entry(host, now_ms);
        let was = h.connected();
        h.sessions.retain(|s| s != session);
        if was && !h.connected() {
            h.since_unix_ms = now_ms;
            return Change::Lost;
        }
        Change::None
    }

    /// Every session is gone (a new gateway starts: the tokens still alive arrive again);
    /// the hosts connected until now are lost from `now_ms`.
    pub fn forget_sessions(&mut self, now_ms: u64) {
        for h in self.host.iter_mut().filter(|h| h.connected()) {
            h.sessions.clear();
            h.since_unix_ms = now_ms;
        }
    }

    fn entry(&mut self, host: &str, now_ms: u64) -> &mut HostLink {
        if let Some(i) = self.host.iter().position(|h| h.name == host) {
            return &mut self.host[i];
        }
        self.host.push(HostLink { name: host.to_string(), sessions: Vec::new(), since_unix_ms: now_ms });
        self.host.last_mut().expect("just pushed")
    }

    /// The hosts that are lost at `now_ms`, with how long they have been.
    pub fn lost(&self, now_ms: u64) -> Vec<(String, Duration)> {
        self.host.iter().filter(|h| !h.connected()).map(|h| (h.name.clone(), Duration::from_millis(now_ms.saturating_sub(h.since_unix_ms)))).collect()
    }

    /// The links in `path`; none if there is no such file yet (no host has connected).
    pub fn load(path: &Path) -> anyhow::Result<Self> {
        use anyhow::Context;
        match std::fs::read_to_string(path) {
            Ok(text) => toml::from_str(&text).with_context(|| format!("{}: not a links file", path.display())),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(Self::default()),
            Err(e) => Err(e).with_context(|| format!("cannot read {}", path.display())),
        }
    }

    /// Writes the links to `path` atomically.
    pub fn save(&self, path: &Path) -> anyhow::Result<()> {
        use anyhow::Context;
        let text = toml::to_string(self).context("serialise links")?;
        yana_shared::run::write_atomic(path, format!("# actor hosts' links as the learner host's gateway sees them (rewritten on every change)\n{text}").as_bytes())
            .with_context(|| format!("cannot write {}", path.display()))
    }
}

/// Milliseconds since the Unix epoch, now.
pub fn now_unix_ms() -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_millis() as u64).unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_host_is_connected_while_any_of_its_sessions_is_and_lost_from_when_the_last_went() {
        let mut l = Links::default();
        assert_eq!(l.put("b", "1", 1_000), Change::Connected);
        // The link breaks and the host opens session 2 before the learner host's lease on
        // session 1 ran out: still connected, throughout.
        assert_eq!(l.put("b", "2", 5_000), Change::None);
        assert_eq!(l.delete("b", "1", 6_000), Change::None);
        assert!(l.lost(7_000).is_empty());
        assert_eq!(l.delete("b", "2", 8_000), Change::Lost);
        assert_eq!(l.lost(20_000), vec![("b".to_string(), Duration::from_secs(12))]);
        // A late Delete of a session it no longer has changes nothing; the next session
        // connects it again.
        assert_eq!(l.delete("b", "1", 9_000), Change::None);
        assert_eq!(l.put("b", "3", 21_000), Change::Connected);
        assert!(l.lost(30_000).is_empty());
        // A new gateway: every session is gone, the connected host lost from then on.
        l.forget_sessions(40_000);
        assert_eq!(l.lost(41_000), vec![("b".to_string(), Duration::from_secs(1))]);
        assert_eq!(l.put("b", "3", 42_000), Change::Connected);
    }

    #[test]
    fn the_links_survive_a_save_and_load() {
        let dir = std::env::temp_dir().join(format!("yana-links-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join("links.toml");
        assert_eq!(Links::load(&path).expect("none yet"), Links::default());
        let mut l = Links::default();
        l.put("a", "1", 5);
        l.put("b", "1", 6);
        l.delete("b", "1", 7);
        l.save(&path).expect("save");
        assert_eq!(Links::load(&path).expect("load"), l);
        std::fs::write(&path, "host = 3").expect("write");
        assert!(Links::load(&path).unwrap_err().to_string().contains("links.toml"));
        std::fs::remove_dir_all(&dir).ok();
    }
}
