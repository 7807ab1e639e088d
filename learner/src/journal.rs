//! The replay journal: every transition the learner takes is appended here, and synced to
//! disk, before the learner acknowledges it (`Progress.next_seq`). A restarted learner
//! restores its checkpoint, then reads the journal's tail into replay and into its counts, so
//! a learner crash loses nothing it acknowledged. Segments that a replay checkpoint covers
//! are removed.
//!
//! Each record has an *index*: its position in the learner's stream of accepted transitions
//! (the value of the learner's `inserted` counter when it took it), so the checkpoint's
//! counters say which records it already holds.
//!
//! # Files, little-endian
//! ```text
//! checkpoint/journal/<first index, 16 digits>.seg
//!   magic "YANAJRNL", version u32 (1), reserved u32, first_index u64
//!   groups, one per commit:
//!     magic u32 "YJGR", count u32, first_index u64, payload_len u32,
//!     crc32 u32 of (count, first_index, payload_len, payload),
//!     payload: `count` transitions, `transition_codec` layout
//! ```
//! A crash can tear only the group being written, which was never acknowledged: reading
//! stops there and cuts it off, so that the next writer appends after whole groups.

use crate::transition_codec;
use std::fs::{self, File, OpenOptions};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use yana_shared::state::SceneTransition;

/// First bytes of a segment file.
pub const SEGMENT_MAGIC: &[u8; 8] = b"YANAJRNL";
/// The segment format this build writes and reads.
pub const FORMAT_VERSION: u32 = 1;
const GROUP_MAGIC: u32 = u32::from_le_bytes(*b"YJGR");
const SEGMENT_HEADER: u64 = 8 + 4 + 4 + 8;
const GROUP_HEADER: usize = 4 + 4 + 8 + 4 + 4;
/// A segment is closed, and a new one started, after this many records (about 3 MB of
/// 3-robot scenes), so that removal can free space while the run goes on.
pub const SEGMENT_RECORDS: u64 = 4096;
/// The largest group a reader accepts: a group holds what arrived within one commit interval.
const MAX_GROUP_BYTES: usize = 64 << 20;

/// Why the journal could not be written or read. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum JournalError {
    /// Creating, writing, syncing, reading or removing failed (a full disk is this).
    #[error("replay journal {path}: {source}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> JournalError + '_ {
    move |source| JournalError::Io { path: path.to_path_buf(), source }
}

fn segment_name(first: u64) -> String {
    format!("{first:016}.seg")
}

/// The segments in `dir`, by first index, ascending (an absent directory has none).
fn segments(dir: &Path) -> Result<Vec<(u64, PathBuf)>, JournalError> {
    let mut out = Vec::new();
    let entries = match fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(out),
        Err(e) => return Err(io(dir)(e)),
    };
    for e in entries {
        let e = e.map_err(io(dir))?;
        let name = e.file_name().to_string_lossy().into_owned();
        if let Some(first) = name.strip_suffix(".seg").and_then(|n| n.parse::<u64>().ok()) {
            out.push((first, e.path()));
        }
    }
    out.sort();
    Ok(out)
}

fn sync_dir(dir: &Path) -> Result<(), JournalError> {
    File::open(dir).and_then(|d| d.sync_all()).map_err(io(dir))
}

/// The writing end of the journal.
#[derive(Debug)]
pub struct Journal {
    dir: PathBuf,
    file: File,
    path: PathBuf,
    /// Records in the current segment.
    in_segment: u64,
    /// Index of the next record appended.
    next_index: u64,
    /// Encoded records not yet written, and the index of the first.
    pending: Vec<u8>,
    pending_count: u32,
    pending_first: u64,
    /// Every segment on disk, by first index, the current one last.
    segments: Vec<(u64, PathBuf)>,
}

impl Journal {
    /// Opens the journal in `dir` for appending records from `next_index` on, in a new
    /// segment. Segments already there are kept (until [`Journal::remove_below`] covers them);
    /// any that hold records at or past `next_index` are removed, since the learner goes on
    /// from `next_index` (what they held was never acknowledged, or was read already).
    pub fn open(dir: &Path, next_index: u64) -> Result<Self, JournalError> {
        fs::create_dir_all(dir).map_err(io(dir))?;
        let mut segs = segments(dir)?;
        for (_, p) in segs.iter().filter(|(f, _)| *f >= next_index) {
            fs::remove_file(p).map_err(io(p))?;
        }
        segs.retain(|(f, _)| *f < next_index);
        let (file, path) = Self::new_segment(dir, next_index)?;
        segs.push((next_index, path.clone()));
        Ok(Self { dir: dir.to_path_buf(), file, path, in_segment: 0, next_index, pending: Vec::new(), pending_count: 0, pending_first: next_index, segments: segs })
    }

    fn new_segment(dir: &Path, first: u64) -> Result<(File, PathBuf), JournalError> {
        let path = dir.join(segment_name(first));
        let mut f = File::create(&path).map_err(io(&path))?;
        let mut header = Vec::with_capacity(SEGMENT_HEADER as usize);
        header.extend_from_slice(SEGMENT_MAGIC);
        header.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        header.extend_from_slice(&0u32.to_le_bytes());
        header.extend_from_slice(&first.to_le_bytes());
        f.write_all(&header).and_then(|_| f.sync_all()).map_err(io(&path))?;
        sync_dir(dir)?;
        Ok((f, path))
    }

    /// Adds `t` as the next record; it is on disk after the next [`Journal::commit`].
    pub fn append(&mut self, t: &SceneTransition) {
        if self.pending_count == 0 {
            self.pending_first = self.next_index;
        }
        transition_codec::encode(t, &mut self.pending);
        self.pending_count += 1;
        self.next_index += 1;
    }

    /// Writes the pending records as one group and syncs it to disk (group commit); starts a
    /// new segment when the current one is full. Returns whether anything was written. On an
    /// error, nothing written since the last commit may be acknowledged.
    pub fn commit(&mut self) -> Result<bool, JournalError> {
        if self.pending_count == 0 {
            return Ok(false);
        }
        let mut group = Vec::with_capacity(GROUP_HEADER + self.pending.len());
        group.extend_from_slice(&GROUP_MAGIC.to_le_bytes());
        let fields_at = group.len();
        group.extend_from_slice(&self.pending_count.to_le_bytes());
        group.extend_from_slice(&self.pending_first.to_le_bytes());
        group.extend_from_slice(&(self.pending.len() as u32).to_le_bytes());
        let mut crc = crc32fast::Hasher::new();
        crc.update(&group[fields_at..]);
        crc.update(&self.pending);
        group.extend_from_slice(&crc.finalize().to_le_bytes());
        group.extend_from_slice(&self.pending);
        self.file.write_all(&group).and_then(|_| self.file.sync_data()).map_err(io(&self.path))?;
        self.in_segment += self.pending_count as u64;
        self.pending.clear();
        self.pending_count = 0;
        if self.in_segment >= SEGMENT_RECORDS {
            let (file, path) = Self::new_segment(&self.dir, self.next_index)?;
            (self.file, self.path, self.in_segment) = (file, path.clone(), 0);
            self.segments.push((self.next_index, path));
        }
        Ok(true)
    }

    /// Removes every closed segment whose records all lie below `index` (a replay checkpoint
    /// holds them, or the replay ring overwrote them). Returns how many were removed.
    pub fn remove_below(&mut self, index: u64) -> Result<usize, JournalError> {
        let mut removed = 0;
        // Segment k holds [first_k, first_{k+1}); the current (last) one is never removed.
        while self.segments.len() > 1 && self.segments[1].0 <= index {
            let (_, p) = self.segments.remove(0);
            fs::remove_file(&p).map_err(io(&p))?;
            removed += 1;
        }
        if removed > 0 {
            sync_dir(&self.dir)?;
        }
        Ok(removed)
    }

    /// Segments on disk, the current one included.
    pub fn segment_count(&self) -> usize {
        self.segments.len()
    }
}

/// What reading a journal found.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Recovered {
    /// Index of the first record read, if any.
    pub first: Option<u64>,
    /// One past the last record read (0 if none).
    pub end: u64,
    /// Records read.
    pub records: u64,
    /// Bytes of a torn last group that were cut off (a crash mid-commit; never acknowledged).
    pub torn_bytes: u64,
    /// Damage other than a torn tail (a checksum, a gap in the indices, a foreign file): what
    /// follows it was not read and has been removed, so a writer continues after the good part.
    pub damage: Option<String>,
}

/// Reads every record of the journal in `dir`, oldest first, into `visit(index, transition)`;
/// cuts off a torn last group, and on damage stops there and removes what follows (reported in
/// [`Recovered::damage`]). An absent directory is an empty journal. Records are not
/// validated here: the caller validates them as it validates arrivals.
pub fn read(dir: &Path, mut visit: impl FnMut(u64, SceneTransition)) -> Result<Recovered, JournalError> {
    let segs = segments(dir)?;
    let mut out = Recovered::default();
    let mut expected: Option<u64> = None;
    for (k, (first, path)) in segs.iter().enumerate() {
        if out.damage.is_some() {
            fs::remove_file(path).map_err(io(path))?;
            continue;
        }
        if let Some(e) = expected
            && *first != e
        {
            out.damage = Some(format!("{}: starts at record {first}, expected {e}", path.display()));
            fs::remove_file(path).map_err(io(path))?;
            continue;
        }
        let mut bytes = Vec::new();
        File::open(path).and_then(|mut f| f.read_to_end(&mut bytes)).map_err(io(path))?;
        let header_ok = bytes.len() as u64 >= SEGMENT_HEADER
            && &bytes[..8] == SEGMENT_MAGIC
            && bytes[8..12] == FORMAT_VERSION.to_le_bytes()
            && bytes[16..24] == first.to_le_bytes();
        if !header_ok {
            if k + 1 == segs.len() && (bytes.len() as u64) < SEGMENT_HEADER && SEGMENT_MAGIC.starts_with(&bytes[..bytes.len().min(8)]) {
                // A segment whose header was being written when the learner died.
                out.torn_bytes += bytes.len() as u64;
                fs::remove_file(path).map_err(io(path))?;
            } else {
                out.damage = Some(format!("{}: not a yana journal segment of format version {FORMAT_VERSION}", path.display()));
                fs::remove_file(path).map_err(io(path))?;
            }
            continue;
        }
        let mut at = SEGMENT_HEADER as usize;
        let mut next = *first;
        let last = k + 1 == segs.len();
        while at < bytes.len() {
            match group_at(&bytes[at..], next) {
                Ok((records, used)) => {
                    for t in records {
                        out.first.get_or_insert(next);
                        visit(next, t);
                        next += 1;
                        out.records += 1;
                    }
                    at += used;
                }
                Err(why) => {
                    let tail = (bytes.len() - at) as u64;
                    // The group being written when the learner died is the last one, and reaches
                    // (by what its header says, whatever that is worth) to the end of the file.
                    let rest = &bytes[at..];
                    let reaches_end = rest.len() < GROUP_HEADER
                        || GROUP_HEADER as u64 + u32::from_le_bytes(rest[16..20].try_into().expect("4 bytes")) as u64 >= rest.len() as u64;
                    if last && (why == GroupError::Short || reaches_end) {
                        out.torn_bytes += tail;
                    } else {
                        out.damage = Some(format!("{}: {} at byte {at}", path.display(), why.describe()));
                    }
                    OpenOptions::new().write(true).open(path).and_then(|f| {
                        f.set_len(at as u64)?;
                        f.sync_all()
                    }).map_err(io(path))?;
                    break;
                }
            }
        }
        expected = Some(next);
        out.end = next;
    }
    if out.records == 0 {
        out.end = 0;
    }
    Ok(out)
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum GroupError {
    /// Fewer bytes than the group announces: a torn write if it is the tail.
    Short,
    Magic,
    Checksum,
    Index { found: u64, expected: u64 },
    Record,
}

impl GroupError {
    fn describe(self) -> String {
        match self {
            GroupError::Short => "a truncated group".into(),
            GroupError::Magic => "no group header".into(),
            GroupError::Checksum => "a checksum mismatch".into(),
            GroupError::Index { found, expected } => format!("a group of record {found}, expected {expected}"),
            GroupError::Record => "a malformed record".into(),
        }
    }
}

fn group_at(bytes: &[u8], expected: u64) -> Result<(Vec<SceneTransition>, usize), GroupError> {
    if bytes.len() < GROUP_HEADER {
        return Err(GroupError::Short);
    }
    let u32_at = |o: usize| u32::from_le_bytes(bytes[o..o + 4].try_into().expect("4 bytes"));
    if u32_at(0) != GROUP_MAGIC {
        return Err(GroupError::Magic);
    }
    let count = u32_at(4) as usize;
    let first = u64::from_le_bytes(bytes[8..16].try_into().expect("8 bytes"));
    let len = u32_at(16) as usize;
    if len > MAX_GROUP_BYTES || count.saturating_mul(transition_codec::META_BYTES) > len {
        return Err(GroupError::Record);
    }
    if bytes.len() < GROUP_HEADER + len {
        return Err(GroupError::Short);
    }
    let payload = &bytes[GROUP_HEADER..GROUP_HEADER + len];
    let mut crc = crc32fast::Hasher::new();
    crc.update(&bytes[4..20]);
    crc.update(payload);
    if crc.finalize() != u32_at(20) {
        return Err(GroupError::Checksum);
    }
    if first != expected {
        return Err(GroupError::Index { found: first, expected });
    }
    let mut records = Vec::with_capacity(count);
    let mut at = 0;
    for _ in 0..count {
        let (t, used) = transition_codec::decode(&payload[at..]).map_err(|_| GroupError::Record)?;
        records.push(t);
        at += used;
    }
    if at != len {
        return Err(GroupError::Record);
    }
    Ok((records, GROUP_HEADER + len))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::transition_codec::tests::random_transition;
    use yana_shared::rng::Rng;

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("yana-journal-{name}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        d
    }

    fn read_all(dir: &Path) -> (Vec<(u64, SceneTransition)>, Recovered) {
        let mut got = Vec::new();
        let r = read(dir, |i, t| got.push((i, t))).expect("read");
        (got, r)
    }

    #[test]
    fn committed_records_come_back_in_order_across_segments_and_restarts() {
        let dir = tmp("order");
        let mut rng = Rng::new(1);
        let ts: Vec<SceneTransition> = (0..(2 * SEGMENT_RECORDS + 100)).map(|s| random_transition(&mut rng, s)).collect();
        let mut j = Journal::open(&dir, 0).expect("open");
        for (k, t) in ts[..5000].iter().enumerate() {
            j.append(t);
            if k % 37 == 0 {
                j.commit().expect("commit");
            }
        }
        j.commit().expect("commit");
        assert_eq!(j.segment_count(), 2);
        drop(j);
        let (got, r) = read_all(&dir);
        assert_eq!(r, Recovered { first: Some(0), end: 5000, records: 5000, torn_bytes: 0, damage: None });
        assert!(got.iter().enumerate().all(|(k, (i, t))| *i == k as u64 && *t == ts[k]));
        // A restarted writer continues after them; reading again gives everything.
        let mut j = Journal::open(&dir, r.end).expect("reopen");
        ts[5000..].iter().for_each(|t| j.append(t));
        j.commit().expect("commit");
        let (got, r) = read_all(&dir);
        assert_eq!((r.records, r.end, got.len()), (ts.len() as u64, ts.len() as u64, ts.len()));
        assert!(got.iter().all(|(i, t)| *t == ts[*i as usize]));
        // Removal frees only segments wholly below the index, never the current one.
        let before = j.segment_count();
        assert_eq!(j.remove_below(SEGMENT_RECORDS - 1).expect("rm"), 0);
        assert!(j.remove_below(u64::MAX).expect("rm") >= 1);
        assert_eq!(j.segment_count(), 1);
        assert!(before > 1);
        let (got, _) = read_all(&dir);
        assert!(got.iter().all(|(i, t)| *t == ts[*i as usize]), "what is left is still the tail");
        fs::remove_dir_all(&dir).expect("clean");
    }

    #[test]
    fn uncommitted_records_are_not_on_disk_and_a_torn_group_is_cut_off() {
        let dir = tmp("torn");
        let mut rng = Rng::new(2);
        let mut j = Journal::open(&dir, 10).expect("open");
        for s in 0..30 {
            j.append(&random_transition(&mut rng, s));
        }
        j.commit().expect("commit");
        j.append(&random_transition(&mut rng, 30));
        let path = j.path.clone();
        drop(j);
        let whole = fs::metadata(&path).expect("meta").len();
        // Tear a second group mid-write: half of its bytes.
        let mut f = OpenOptions::new().append(true).open(&path).expect("open");
        f.write_all(&GROUP_MAGIC.to_le_bytes()).expect("w");
        f.write_all(&[7u8; 100]).expect("w");
        drop(f);
        let (got, r) = read_all(&dir);
        assert_eq!((r.first, r.end, r.records, r.torn_bytes, r.damage.clone()), (Some(10), 40, 30, 104, None));
        assert_eq!(got.len(), 30);
        assert_eq!(fs::metadata(&path).expect("meta").len(), whole, "the torn group is cut off");
        fs::remove_dir_all(&dir).expect("clean");
    }

    #[test]
    fn a_flipped_byte_is_damage_and_what_follows_is_dropped() {
        let dir = tmp("flip");
        let mut rng = Rng::new(3);
        let mut j = Journal::open(&dir, 0).expect("open");
        for s in 0..20 {
            j.append(&random_transition(&mut rng, s));
            if s % 5 == 4 {
                j.commit().expect("commit");
            }
        }
        let path = j.path.clone();
        drop(j);
        let mut bytes = fs::read(&path).expect("read");
        let mid = bytes.len() / 2;
        bytes[mid] ^= 0x40;
        fs::write(&path, &bytes).expect("write");
        let (got, r) = read_all(&dir);
        assert!(r.damage.as_deref().is_some_and(|d| d.contains(&path.display().to_string())), "{r:?}");
        assert!(got.len() < 20 && got.len() % 5 == 0, "whole groups before the damage: {}", got.len());
        // Reading again finds a clean journal ending where the good part ended.
        let (again, r2) = read_all(&dir);
        assert_eq!((again.len(), r2.damage), (got.len(), None));
        fs::remove_dir_all(&dir).expect("clean");
    }
}
