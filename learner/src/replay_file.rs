//! The replay buffer on disk, so that a restarted learner does not start from an empty one.
//!
//! # Format (version 3), all integers little-endian
//! ```text
//! magic       8 bytes  "YANARPLY"
//! version     u32      FORMAT_VERSION
//! reserved    u32      zero
//! count       u64      transitions that follow, oldest first
//! per transition: the `transition_codec` layout (actor, agents, incarnation, policy
//!                 version, sequence number, then each of the scene's agents)
//! checksum    u32      CRC-32 (IEEE) of every byte before it
//! ```
//! Only the scene's agents are stored (a 3-robot scene takes 746 bytes, not the 1.9 KB of the
//! in-memory record); the replay journal stores transitions the same way. Loading checks the size against the count before reading anything,
//! validates every transition as a received one is, checks the checksum, and keeps at most
//! the buffer's capacity (the newest), so a damaged or foreign file is a typed error naming
//! the file, never a panic or an allocation sized by a number in the file. Saving streams
//! through [`write_atomic_with`]: a crash or a full disk leaves the old file whole. Versions
//! 1 (an FNV-1a checksum) and 2 (no incarnation) are refused as foreign.

use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Write};
use std::path::{Path, PathBuf};

use yana_shared::run::write_atomic_with;
use yana_shared::{MAX_AGENTS, MAX_STRANGERS};

use crate::replay::Replay;
use crate::transition_codec::{self, AGENT_BYTES, META_BYTES, STRANGER_BYTES};

/// The first 8 bytes of every replay file.
pub const MAGIC: &[u8; 8] = b"YANARPLY";
/// The version this build writes and reads.
pub const FORMAT_VERSION: u32 = 3;

const HEADER: u64 = 8 + 4 + 4 + 8;
/// The CRC-32 at the end.
const CHECKSUM: u64 = 4;
const META: u64 = META_BYTES as u64;
const AGENT: u64 = AGENT_BYTES as u64;
const STRANGER: u64 = STRANGER_BYTES as u64;
const MAX_TRANSITION_BYTES: usize = transition_codec::MAX_ENCODED_BYTES;

/// Why a replay file could not be saved or loaded. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum ReplayFileError {
    /// Reading, writing, syncing or renaming failed (a full disk is this).
    #[error("replay file {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// Not a replay file of this format version.
    #[error("{path} is not a yana replay file of format version {FORMAT_VERSION}")]
    Foreign {
        /// The file.
        path: PathBuf,
    },
    /// Shorter or longer than its transitions, or a transition fails validation, or the
    /// checksum does not match.
    #[error("replay file {path} is corrupt: {why}")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        why: String,
    },
}

/// A reader or writer that keeps the CRC-32 of the bytes through it.
struct Hashing<W> {
    inner: W,
    hash: crc32fast::Hasher,
}

impl<W> Hashing<W> {
    fn new(inner: W) -> Self {
        Self { inner, hash: crc32fast::Hasher::new() }
    }
    fn feed(&mut self, bytes: &[u8]) {
        self.hash.update(bytes);
    }
}

impl<W: Write> Hashing<W> {
    fn put(&mut self, bytes: &[u8]) -> std::io::Result<()> {
        self.feed(bytes);
        self.inner.write_all(bytes)
    }
}

impl<R: Read> Hashing<R> {
    fn take<const N: usize>(&mut self) -> std::io::Result<[u8; N]> {
        let mut b = [0u8; N];
        self.inner.read_exact(&mut b)?;
        self.feed(&b);
        Ok(b)
    }
    fn u32(&mut self) -> std::io::Result<u32> {
        self.take::<4>().map(u32::from_le_bytes)
    }
    fn u64(&mut self) -> std::io::Result<u64> {
        self.take::<8>().map(u64::from_le_bytes)
    }
    fn fill(&mut self, buf: &mut [u8]) -> std::io::Result<()> {
        self.inner.read_exact(buf)?;
        self.feed(buf);
        Ok(())
    }
}

/// Writes every transition `replay` holds to `path`, atomically.
pub fn save(replay: &Replay, path: &Path) -> Result<(), ReplayFileError> {
    write_atomic_with(path, |f| {
        let mut w = Hashing::new(BufWriter::with_capacity(1 << 20, f));
        w.put(MAGIC)?;
        w.put(&FORMAT_VERSION.to_le_bytes())?;
        w.put(&0u32.to_le_bytes())?;
        w.put(&(replay.len() as u64).to_le_bytes())?;
        let mut buf = Vec::with_capacity(MAX_TRANSITION_BYTES);
        for t in replay.iter() {
            buf.clear();
            transition_codec::encode(&t, &mut buf);
            w.put(&buf)?;
        }
        let hash = w.hash.finalize();
        w.inner.write_all(&hash.to_le_bytes())?;
        w.inner.flush()
    })
    .map_err(|source| ReplayFileError::Io { path: path.to_path_buf(), source })
}

/// Reads a file written by [`save`] into a new buffer of `capacity`, keeping the newest
/// transitions if the file holds more.
pub fn load(path: &Path, capacity: usize) -> Result<Replay, ReplayFileError> {
    let io = |source| ReplayFileError::Io { path: path.to_path_buf(), source };
    let corrupt = |why: String| ReplayFileError::Corrupt { path: path.to_path_buf(), why };
    let f = File::open(path).map_err(io)?;
    let size = f.metadata().map_err(io)?.len();
    let mut r = Hashing::new(BufReader::with_capacity(1 << 20, f));
    if size < HEADER + CHECKSUM {
        return Err(ReplayFileError::Foreign { path: path.to_path_buf() });
    }
    let magic: [u8; 8] = r.take().map_err(io)?;
    if &magic != MAGIC || r.u32().map_err(io)? != FORMAT_VERSION {
        return Err(ReplayFileError::Foreign { path: path.to_path_buf() });
    }
    let _reserved = r.u32().map_err(io)?;
    let count = r.u64().map_err(io)?;
    // Every transition takes at least META + AGENT bytes: a count the size cannot hold is
    // refused before anything is read or allocated.
    if count.saturating_mul(META + AGENT) > size - HEADER - CHECKSUM {
        return Err(corrupt(format!("{count} transitions cannot fit in {size} bytes")));
    }
    let mut replay = Replay::new(capacity);
    let mut read = HEADER;
    let mut buf = vec![0u8; MAX_TRANSITION_BYTES];
    for k in 0..count {
        // The count may claim more transitions than there are (each at least META + AGENT):
        // the end is found before a read runs past it.
        if read + META + CHECKSUM > size {
            return Err(corrupt(format!("truncated in transition {k}")));
        }
        r.fill(&mut buf[..META_BYTES]).map_err(io)?;
        let n = u32::from_le_bytes(buf[4..8].try_into().expect("4 bytes")) as usize;
        if n == 0 || n > MAX_AGENTS {
            return Err(corrupt(format!("transition {k} has {n} agents")));
        }
        let word = u32::from_le_bytes(buf[12..16].try_into().expect("4 bytes"));
        let m = (word & !transition_codec::VIEWS_FLAG) as usize;
        if m > MAX_STRANGERS {
            return Err(corrupt(format!("transition {k} has {m} machinery and walkers")));
        }
        read += META + n as u64 * AGENT + m as u64 * STRANGER;
        if read + CHECKSUM > size {
            return Err(corrupt(format!("truncated in transition {k}")));
        }
        let mut len = META_BYTES + n * AGENT_BYTES + m * STRANGER_BYTES;
        r.fill(&mut buf[META_BYTES..len]).map_err(io)?;
        if word & transition_codec::VIEWS_FLAG != 0 {
            // The robots' views of s and s': each its head, then as many others as it says.
            use transition_codec::VIEW_HEAD_BYTES;
            for _ in 0..2 * n {
                read += VIEW_HEAD_BYTES as u64;
                if read + CHECKSUM > size {
                    return Err(corrupt(format!("truncated in transition {k}")));
                }
                r.fill(&mut buf[len..len + VIEW_HEAD_BYTES]).map_err(io)?;
                let view = transition_codec::view_len_from_head(&buf[len..len + VIEW_HEAD_BYTES]).map_err(|e| corrupt(format!("transition {k}: {e}")))?;
                let others = view - VIEW_HEAD_BYTES;
                len += VIEW_HEAD_BYTES;
                read += others as u64;
                if read + CHECKSUM > size {
                    return Err(corrupt(format!("truncated in transition {k}")));
                }
                r.fill(&mut buf[len..len + others]).map_err(io)?;
                len += others;
            }
        }
        let (t, _) = transition_codec::decode(&buf[..len]).map_err(|e| corrupt(format!("transition {k}: {e}")))?;
        t.validate().map_err(|e| corrupt(format!("transition {k}: {e}")))?;
        replay.push(t);
    }
    let expected = r.hash.clone().finalize();
    let found = u32::from_le_bytes(r.take().map_err(io)?);
    if read + CHECKSUM != size {
        return Err(corrupt(format!("{} bytes after the last transition", size - read - CHECKSUM)));
    }
    if found != expected {
        return Err(corrupt("checksum mismatch".into()));
    }
    Ok(replay)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::fs;
    use yana_shared::state::SceneTransition;
    use yana_shared::rng::Rng;

    fn transition(rng: &mut Rng, seq: u64) -> SceneTransition {
        let mut t = crate::bench::random_scene(rng, 1 + (seq % 3) as usize);
        t.meta = yana_shared::state::TransitionMeta { actor_id: 1, n_agents: t.meta.n_agents, n_strangers: 0, incarnation: (seq % 2) as u32, policy_version: seq / 2, seq };
        t
    }

    fn tmp(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("yana-replay-{}-{name}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).expect("temp dir");
        dir
    }

    #[test]
    fn round_trip_keeps_every_transition_in_order_and_the_newest_when_smaller() {
        let dir = tmp("roundtrip");
        let path = dir.join("replay.bin");
        let mut rng = Rng::new(5);
        let mut replay = Replay::new(50);
        for s in 0..70 {
            replay.push(transition(&mut rng, s));
        }
        save(&replay, &path).expect("save");
        let back = load(&path, 50).expect("load");
        assert_eq!(back.iter().collect::<Vec<_>>(), replay.iter().collect::<Vec<_>>());
        let small = load(&path, 10).expect("load smaller");
        assert_eq!(small.iter().map(|t| t.meta.seq).collect::<Vec<_>>(), (60..70).collect::<Vec<_>>());
        assert_eq!(fs::read_dir(&dir).expect("dir").count(), 1, "no temporary left behind");
        fs::remove_dir_all(&dir).expect("cleanup");
    }

    #[test]
    fn observed_views_survive_a_save_and_load_and_a_cut_in_them_is_an_error() {
        let dir = tmp("views");
        let path = dir.join("replay.bin");
        let mut rng = Rng::new(6);
        let mut replay = Replay::new(20);
        for s in 0..20 {
            let t = crate::transition_codec::tests::random_observed_transition(&mut rng, s);
            t.validate().expect("a valid transition");
            replay.push(t);
        }
        save(&replay, &path).expect("save");
        let back = load(&path, 20).expect("load");
        assert_eq!(back.iter().collect::<Vec<_>>(), replay.iter().collect::<Vec<_>>());
        // Cut inside the last transition's views: the size no longer adds up.
        let bytes = fs::read(&path).expect("read");
        fs::write(&path, &bytes[..bytes.len() - 40]).expect("write");
        assert!(matches!(load(&path, 20), Err(ReplayFileError::Corrupt { .. })), "a cut file loads");
        fs::remove_dir_all(&dir).expect("cleanup");
    }

    #[test]
    fn damaged_files_give_typed_errors_naming_the_file() {
        let dir = tmp("damaged");
        let path = dir.join("replay.bin");
        let mut rng = Rng::new(6);
        let mut replay = Replay::new(20);
        for s in 0..20 {
            replay.push(transition(&mut rng, s));
        }
        save(&replay, &path).expect("save");
        let good = fs::read(&path).expect("read");
        let try_bytes = |name: &str, b: &[u8]| {
            let p = dir.join(name);
            fs::write(&p, b).expect("write");
            let e = load(&p, 20).err().expect("must fail");
            assert!(e.to_string().contains(name), "{e}");
            e
        };
        assert!(matches!(try_bytes("empty", &[]), ReplayFileError::Foreign { .. }));
        assert!(matches!(try_bytes("noise", &(0..5000).map(|_| rng.below(256) as u8).collect::<Vec<_>>()), ReplayFileError::Foreign { .. }));
        let mut version = good.clone();
        version[8] = 7;
        assert!(matches!(try_bytes("version", &version), ReplayFileError::Foreign { .. }));
        assert!(matches!(try_bytes("half", &good[..good.len() / 2]), ReplayFileError::Corrupt { .. }));
        let mut huge = good.clone();
        huge[16..24].copy_from_slice(&u64::MAX.to_le_bytes());
        assert!(matches!(try_bytes("huge", &huge), ReplayFileError::Corrupt { .. }));
        let mut flipped = good.clone();
        let at = good.len() - 20;
        flipped[at] ^= 0x01;
        assert!(matches!(try_bytes("flipped", &flipped), ReplayFileError::Corrupt { .. }));
        let mut extra = good.clone();
        extra.extend_from_slice(b"trailing");
        assert!(matches!(try_bytes("extra", &extra), ReplayFileError::Corrupt { .. }));
        version[8] = 1;
        assert!(matches!(try_bytes("version1", &version), ReplayFileError::Foreign { .. }), "the FNV-1a format is foreign");
        // A failed save (into a directory that cannot be made: a file is in the way) leaves
        // the good file alone.
        assert!(save(&replay, &path.join("replay.bin")).is_err());
        assert!(load(&path, 20).is_ok());
        fs::remove_dir_all(&dir).expect("cleanup");
    }
}
