//! Fuzzing of every parser of bytes from outside the process (files, frames, shared memory),
//! on stable Rust, with the seeded generator of [`yana_tests::fuzz`]: 10,000 inputs per
//! parser, 1,000,000 with `YANA_FUZZ_LONG=1`; `YANA_FUZZ_CASE=i` reruns case `i` alone.
//!
//! Invariants: no panic; every refusal is the parser's typed error and names the file; no
//! single allocation larger than a small multiple of the input (a length read from the input
//! is never allocated before it is checked against the input's size); what is accepted is
//! usable (it validates, re-serialises to itself, lays out).

use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::Instant;

use burn::tensor::Device;
use yana_launcher::gateway::wire::{self, Down, Grant, JoinReply, JoinRequest, Up};
use yana_learner::arrivals::ActorCounts;
use yana_learner::checkpoint::{self, CheckpointError};
use yana_learner::learner_state::{self, LearnerState};
use yana_learner::replay::Replay;
use yana_learner::replay_file::{self, ReplayFileError};
use yana_learner::td3::Td3;
use yana_shared::config::{RewardConfig, RunConfig, SimConfig, Td3Config};
use yana_shared::ipc::{ActorReport, Control, Progress, WeightsHeader};
use yana_shared::model_info::ModelInfo;
use yana_shared::rng::Rng;
use yana_shared::state::{SceneTransition, TransitionMeta};
use yana_shared::MAX_AGENTS;
use yana_tests::fuzz::{self, LengthField, PeakAlloc, Target, Verdict, names};

#[global_allocator]
static ALLOC: PeakAlloc = PeakAlloc;

/// One allocation may be this much larger than 4 times the input: the parsers' own fixed
/// buffers (a 1 MB `BufReader`, serde's 1 MB preallocation of a sequence).
const SLACK: usize = 4 << 20;

fn within(len: usize) -> usize {
    4 * len + SLACK
}

/// A fresh directory for one test's inputs.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("yana-fuzz-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

fn write(path: &Path, bytes: &[u8]) {
    std::fs::write(path, bytes).expect("write input");
}

fn report(name: &str, stats: &fuzz::Stats, start: Instant) {
    eprintln!(
        "fuzz {name}: {} cases, {} accepted, largest allocation {} KB, {:.1} s",
        stats.cases,
        stats.accepted,
        stats.peak_alloc >> 10,
        start.elapsed().as_secs_f64()
    );
}

/// A text format: its keys and values worth splicing in.
const TOML_TOKENS: &[&[u8]] = &[
    b"=", b"\"", b"'", b"[", b"]", b"[[", b"]]", b"{", b"}", b",", b"\n", b"#", b".", b"\"\"\"", b"true", b"false", b"nan", b"-nan", b"inf",
    b"-inf", b"0", b"-0", b"-1", b"1e999", b"-1e999", b"1e-999", b"9223372036854775807", b"9223372036854775808", b"18446744073709551615",
    b"18446744073709551616", b"-9223372036854775808", b"4294967296", b"0x7fffffff", b"1979-05-27T07:32:00Z", b"\\u0000", b"\xff", b"\xc3\x28",
];

// ---------------------------------------------------------------------------------------------
// Checkpoints

const CKPT_HEADER: usize = 8 + 4 + 4 + 3 * 8 + 6 * 8;

fn repair_crc(b: &mut Vec<u8>) {
    if b.len() >= 4 {
        let body = b.len() - 4;
        let crc = crc32fast::hash(&b[..body]);
        b[body..].copy_from_slice(&crc.to_le_bytes());
    }
}

/// The checkpoint of fresh networks of the default config and seed 1, made once for both
/// checkpoint tests before either loads anything: loading seeds the device's generator too,
/// and the weights must not depend on the tests' interleaving. (burn draws parameter ids
/// from the OS, so the file still differs between processes in those bytes: a failing case
/// is kept in a file, see [`fuzz::run`].)
fn valid_checkpoint() -> &'static [u8] {
    static BYTES: OnceLock<Vec<u8>> = OnceLock::new();
    BYTES.get_or_init(|| {
        let dir = scratch("ckpt-valid");
        let path = dir.join("valid.ckpt");
        checkpoint::save(&Td3::new(Td3Config::default(), 1, &Device::flex()), &path).expect("save");
        let bytes = std::fs::read(&path).expect("read");
        std::fs::remove_dir_all(&dir).expect("clean");
        bytes
    })
}

/// The parts of a checkpoint file, as [`checkpoint::save`] lays them out.
fn parts(file: &[u8]) -> Vec<&[u8]> {
    let mut at = CKPT_HEADER;
    (0..6)
        .map(|i| {
            let len = u64::from_le_bytes(file[40 + 8 * i..48 + 8 * i].try_into().expect("8 bytes")) as usize;
            let p = &file[at..at + len];
            at += len;
            p
        })
        .collect()
}

/// A checkpoint file of `parts` under the header of `like`.
fn framed(like: &[u8], parts: &[&[u8]]) -> Vec<u8> {
    let mut out = like[..40].to_vec();
    for p in parts {
        out.extend_from_slice(&(p.len() as u64).to_le_bytes());
    }
    for p in parts {
        out.extend_from_slice(p);
    }
    out.extend_from_slice(&[0; 4]);
    repair_crc(&mut out);
    out
}

/// The offsets where a checkpoint's header and parts begin, and its length fields.
fn ckpt_structure(file: &[u8]) -> (Vec<usize>, Vec<LengthField>) {
    let mut bounds = vec![8, 12, 16, 40, CKPT_HEADER];
    let mut at = CKPT_HEADER;
    for p in parts(file) {
        // A burnpack part: its header (magic, version, metadata size), then CBOR metadata.
        bounds.extend([at, at + 4, at + 6, at + 10]);
        at += p.len();
    }
    bounds.push(file.len() - 4);
    let fields = (0..6).map(|i| LengthField::le(40 + 8 * i, 8)).chain(parts_meta_fields(file)).collect();
    (bounds, fields)
}

/// The metadata-size fields of the burnpack parts.
fn parts_meta_fields(file: &[u8]) -> Vec<LengthField> {
    let mut at = CKPT_HEADER;
    parts(file)
        .iter()
        .map(|p| {
            let f = LengthField::le(at + 6, 4);
            at += p.len();
            f
        })
        .collect()
}

/// Loads `bytes` as the checkpoint `path`; counts in `deep` the cases that got past the
/// framing to burn's reader.
fn check_checkpoint(path: &Path, name: &str, cfg: &Td3Config, bytes: &[u8], deep: &mut usize) -> Verdict {
    write(path, bytes);
    let verified = checkpoint::verify(path, cfg);
    *deep += usize::from(verified.is_ok());
    let loaded = checkpoint::load(path, cfg, &Device::flex());
    match (&verified, &loaded) {
        (_, Ok(td3)) if verified.is_ok() => {
            if td3.is_finite() { Ok(true) } else { Err("a checkpoint loaded with non-finite weights".into()) }
        }
        // What only building the networks can find.
        (Ok(()), Err(e @ (CheckpointError::Record { .. } | CheckpointError::NonFinite { .. }))) => names(e, name),
        (Err(v), Err(l)) if v.to_string() == l.to_string() => match l {
            CheckpointError::Io { .. } => Err(format!("damage reported as an I/O error: {l}")),
            _ => names(l, name),
        },
        _ => Err(format!("verify and load disagree: {verified:?} / {:?}", loaded.as_ref().err())),
    }
}

/// A checkpoint whose parts are cut to their burnpack header and metadata: small enough for
/// 10,000 cases, and with the checksum repaired half the time, mutations reach burn's reader
/// (CBOR metadata, tensor descriptors, offsets) behind the framing.
#[test]
fn checkpoint_loader_with_parts_cut_to_their_metadata() {
    let start = Instant::now();
    let dir = scratch("ckpt-small");
    let cfg = Td3Config::default();
    let real = valid_checkpoint();
    let cut: Vec<&[u8]> = parts(real)
        .into_iter()
        .map(|p| {
            let meta = u32::from_le_bytes(p[6..10].try_into().expect("4 bytes")) as usize;
            &p[..(10 + meta + 16).min(p.len())]
        })
        .collect();
    let small = framed(real, &cut);
    let (boundaries, length_fields) = ckpt_structure(&small);
    let repair = repair_crc;
    // Every case that gets past the framing builds the networks (a few ms): one in three.
    let target = Target { valid: small, boundaries, length_fields, tokens: vec![], text: false, repair: Some(&repair), repair_one_in: 3 };
    let path = dir.join("fuzzed-small.ckpt");
    let mut deep = 0;
    let stats = fuzz::run("checkpoint (parts cut)", &target, 0xc4_0001, within, |b| check_checkpoint(&path, "fuzzed-small.ckpt", &cfg, b, &mut deep));
    report("checkpoint (parts cut)", &stats, start);
    eprintln!("fuzz checkpoint (parts cut): {deep} cases past the framing, into burn's reader");
    assert!(deep >= stats.cases / 40, "too few cases reach burn's reader: {deep}");
    std::fs::remove_dir_all(&dir).expect("clean");
}

/// The whole checkpoint of the paper's networks (about 3.7 MB): a tenth of the cases, each
/// through the whole file.
#[test]
fn checkpoint_loader_with_whole_parts() {
    let start = Instant::now();
    let dir = scratch("ckpt-real");
    let cfg = Td3Config::default();
    let real = valid_checkpoint();
    let (boundaries, length_fields) = ckpt_structure(real);
    let repair = repair_crc;
    let target = Target { valid: real.to_vec(), boundaries, length_fields, tokens: vec![], text: false, repair: Some(&repair), repair_one_in: 2 };
    let path = dir.join("fuzzed-real.ckpt");
    let mut deep = 0;
    let stats = fuzz::run_n("checkpoint (whole)", &target, 0xc4_0002, fuzz::fuzz_cases() / 10, within, |b| check_checkpoint(&path, "fuzzed-real.ckpt", &cfg, b, &mut deep));
    report("checkpoint (whole)", &stats, start);
    eprintln!("fuzz checkpoint (whole): {deep} cases past the framing, into burn's reader");
    std::fs::remove_dir_all(&dir).expect("clean");
}

// ---------------------------------------------------------------------------------------------
// Replay files

fn transition(rng: &mut Rng, seq: u64) -> SceneTransition {
    let mut t = yana_learner::bench::random_scene(rng, 1 + (seq % MAX_AGENTS as u64) as usize);
    let m = (seq % 4) as usize;
    t.meta = TransitionMeta { actor_id: 1, n_agents: t.meta.n_agents, n_strangers: m as u32, incarnation: (seq % 3) as u32, policy_version: seq / 2, seq };
    for j in 0..m {
        for s in [&mut t.strangers[j], &mut t.next_strangers[j]] {
            *s = yana_shared::state::StrangerRecord { x: rng.range(-5.0, 5.0), y: rng.range(-5.0, 5.0), heading: rng.range(-3.0, 3.0), v: rng.range(0.0, 1.3), omega: rng.range(-1.0, 1.0), kind: 1 + (j % 2) as u32 };
        }
    }
    t
}

#[test]
fn replay_file_loader() {
    let start = Instant::now();
    let dir = scratch("replay");
    let mut rng = Rng::new(4);
    let mut replay = Replay::new(8);
    for s in 0..4 {
        replay.push(transition(&mut rng, s));
    }
    let good = dir.join("good.bin");
    replay_file::save(&replay, &good).expect("save");
    let valid = std::fs::read(&good).expect("read");
    // Header, then per transition its meta and agents.
    let mut boundaries = vec![8, 12, 16, 24];
    let mut at = 24;
    for t in replay.iter() {
        boundaries.push(at);
        at += yana_learner::transition_codec::encoded_len(&t);
    }
    boundaries.push(valid.len() - 4);
    let mut length_fields = vec![LengthField::le(16, 8)];
    length_fields.extend(boundaries[4..boundaries.len() - 1].iter().map(|&b| LengthField::le(b + 4, 4)));
    let repair = repair_crc;
    let target = Target { valid, boundaries, length_fields, tokens: vec![], text: false, repair: Some(&repair), repair_one_in: 2 };
    let path = dir.join("fuzzed-replay.bin");
    let stats = fuzz::run("replay file", &target, 0x4e_0001, within, |b| {
        write(&path, b);
        match replay_file::load(&path, 3) {
            Ok(r) if r.len() <= 3 && r.iter().all(|t| t.validate().is_ok()) => Ok(true),
            Ok(_) => Err("loaded more than its capacity, or an invalid transition".into()),
            Err(e @ ReplayFileError::Io { .. }) => Err(format!("damage reported as an I/O error: {e}")),
            Err(e) => names(&e, "fuzzed-replay.bin"),
        }
    });
    report("replay file", &stats, start);
    std::fs::remove_dir_all(&dir).expect("clean");
}

#[test]
fn replay_journal_reader() {
    use yana_learner::journal::{self, Journal};
    let start = Instant::now();
    let dir = scratch("journal");
    let mut rng = Rng::new(6);
    // Three groups of one, two and three transitions in one segment.
    let src = dir.join("src");
    let mut j = Journal::open(&src, 0).expect("open");
    let mut boundaries = vec![8, 12, 16, 24];
    let mut length_fields = Vec::new();
    let mut at = 24;
    let mut seq = 0;
    for group in 1..=3u64 {
        boundaries.push(at);
        length_fields.extend([LengthField::le(at + 4, 4), LengthField::le(at + 16, 4)]);
        at += 24;
        for _ in 0..group {
            let t = transition(&mut rng, seq);
            boundaries.push(at);
            length_fields.push(LengthField::le(at + 4, 4));
            at += yana_learner::transition_codec::encoded_len(&t);
            j.append(&t);
            seq += 1;
        }
        j.commit().expect("commit");
    }
    drop(j);
    let valid = std::fs::read(src.join("0000000000000000.seg")).expect("segment");
    assert_eq!(valid.len(), at);
    let target = Target { valid, boundaries, length_fields, tokens: vec![], text: false, repair: None, repair_one_in: 2 };
    let case_dir = dir.join("case");
    let stats = fuzz::run("replay journal", &target, 0x4e_0002, within, |b| {
        let _ = std::fs::remove_dir_all(&case_dir);
        std::fs::create_dir_all(&case_dir).expect("dir");
        write(&case_dir.join("0000000000000000.seg"), b);
        let mut got = Vec::new();
        match journal::read(&case_dir, |i, t| got.push((i, t))) {
            // Whatever it reads are whole records in order from the segment's start; damage
            // and torn tails are reported, not errors.
            Ok(r) if got.iter().enumerate().all(|(k, (i, _))| *i == k as u64) && r.records == got.len() as u64 && got.len() <= 6 => {
                // What is left on disk reads again without damage, to the same records.
                let mut again = 0u64;
                let r2 = journal::read(&case_dir, |_, _| again += 1).map_err(|e| e.to_string())?;
                if r2.damage.is_some() || again != r.records { Err(format!("a second read differs: {r2:?} after {r:?}")) } else { Ok(r.damage.is_none() && r.torn_bytes == 0) }
            }
            Ok(r) => Err(format!("records out of order or too many: {r:?}")),
            Err(e) => Err(format!("an I/O error on a readable file: {e}")),
        }
    });
    report("replay journal", &stats, start);
    std::fs::remove_dir_all(&dir).expect("clean");
}

// ---------------------------------------------------------------------------------------------
// TOML files

/// A text file parsed by `parse`, which must accept or refuse with an error naming the file;
/// what it accepts must come back the same through `again` (its own writer, then parser).
fn text_file(name: &str, file: &str, valid: String, seed: u64, mut parse: impl FnMut(&Path) -> Result<Option<String>, String>) {
    let start = Instant::now();
    let dir = scratch(name);
    let path = dir.join(file);
    let boundaries = valid.match_indices('\n').map(|(i, _)| i + 1).collect();
    let target = Target { valid: valid.into_bytes(), boundaries, length_fields: vec![], tokens: TOML_TOKENS.to_vec(), text: true, repair: None, repair_one_in: 1 };
    let stats = fuzz::run(name, &target, seed, within, |b| {
        write(&path, b);
        match parse(&path) {
            Ok(Some(why)) => Err(why),
            Ok(None) => Ok(true),
            Err(message) => if message.contains(file) { Ok(false) } else { Err(format!("the error does not name {file}: {message}")) },
        }
    });
    report(name, &stats, start);
    std::fs::remove_dir_all(&dir).expect("clean");
}

#[test]
fn config_parser() {
    let mut valid = RunConfig::default().to_toml();
    valid.insert_str(0, "# a run's configuration\n");
    text_file("config", "fuzzed-config.toml", valid, 0xc0_0001, |p| match RunConfig::load(p) {
        Ok(cfg) => Ok((RunConfig::from_toml(&cfg.to_toml(), "again").map(|c| c.to_toml()).ok() != Some(cfg.to_toml())).then(|| "an accepted config does not survive its own writer".into())),
        Err(e) => Err(e.to_string()),
    });
}

#[test]
fn scenario_parser() {
    let valid = include_str!("../../deploy/scenarios/5-converge.toml").to_string()
        + "room_size = 9.0\n[[obstacles]]\nkind = \"box\"\ncenter = [3.0, 3.0]\nhalf_extents = [0.5, 0.25]\nangle_deg = 30.0\n[[obstacles]]\nkind = \"cylinder\"\ncenter = [-3.0, 3.0]\nradius = 0.4\n";
    // room_size after the [[robots]] tables belongs to the last robot: put it first.
    let valid = format!("room_size = 9.0\n{}", valid.replace("room_size = 9.0\n", ""));
    let (sim, reward) = (SimConfig::default(), RewardConfig::default());
    text_file("scenario", "fuzzed-scenario.toml", valid, 0x5c_0001, |p| match yana_actor::sim::scenario::Scenario::load(p, &sim, &reward) {
        Ok(s) => {
            // What is accepted lays out for every robot count it has.
            for k in 1..=s.robots.len() {
                let l = s.layout(k);
                if l.robots.len() != k {
                    return Ok(Some(format!("layout({k}) has {} robots", l.robots.len())));
                }
            }
            Ok(None)
        }
        Err(e) => Err(e.to_string()),
    });
}

#[test]
fn learner_state_parser() {
    let mut counts = learner_state::fresh_counts();
    counts[0] = ActorCounts { incarnation: 1, sent: 700, received: 698, rejected: 2, newest_policy: 3, ..ActorCounts::default() };
    counts[7] = ActorCounts { incarnation: 1 << 16, sent: 9, received: 9, past_sent: 40, past_received: 39, ..ActorCounts::default() };
    let valid = LearnerState { inserted: 1234, epoch: 2, weights_version: 17, time_s: 81.25, ..LearnerState::default() }.to_toml(&counts);
    text_file("learner state", "fuzzed-learner_state.toml", valid, 0x1e_0001, |p| {
        let mut counts = learner_state::fresh_counts();
        match learner_state::load(p, &mut counts) {
            Ok(Some(s)) => {
                let text = s.to_toml(&counts);
                let mut again = learner_state::fresh_counts();
                let back = LearnerState::from_toml(&text, p, &mut again).map(|b| b.to_toml(&again)).ok();
                Ok((back.as_deref() != Some(text.as_str())).then(|| "an accepted state does not survive its own writer".into()))
            }
            Ok(None) => Ok(Some("an existing file read as missing".into())),
            Err(e) => Err(e.to_string()),
        }
    });
}

#[test]
fn model_info_parser() {
    let info = ModelInfo {
        edge_embedder: true,
        edge_types: false,
        edge_prediction: true,
        edge_attention: true,
        shield: true,
        shield_robots: true,
        shield_room: true,
        version: Some(12),
        epoch: Some(4),
        updates: Some(2000),
        score: Some(0.25),
        success_rate: Some(0.5),
        collision_rate: Some(0.25),
        sources: Some(vec!["runs/a".into(), "runs/b".into()]),
        chosen_by: None,
    };
    text_file("model info", "fuzzed-model.toml", info.to_toml("the best evaluation so far"), 0x3d_0001, |p| match ModelInfo::load(p) {
        Ok(m) => Ok((ModelInfo::from_toml(&m.to_toml(""), p).map(|b| b.to_toml("")).ok() != Some(m.to_toml(""))).then(|| "accepted info does not survive its own writer".into())),
        Err(e) => Err(e.to_string()),
    });
}

// ---------------------------------------------------------------------------------------------
// Frames between hosts

/// Every decoder on `frame`: none may panic; what an accepted frame holds survives encoding
/// and decoding again (bincode accepts varints that are longer than they need be, so the
/// frame itself need not come back byte for byte).
fn decode_all(frame: &[u8]) -> Verdict {
    fn exact<T: serde::de::DeserializeOwned + serde::Serialize>(frame: &[u8], what: &'static str) -> Result<bool, String> {
        match wire::decode_exact::<T>(frame, what) {
            Ok(v) => {
                let again = wire::encode(&v);
                match wire::decode_exact::<T>(&again, what) {
                    Ok(w) if wire::encode(&w) == again => Ok(true),
                    _ => Err(format!("an accepted {what} frame does not survive encoding again")),
                }
            }
            Err(wire::WireError::Malformed { what: w, .. }) if w != what => Err(format!("a {what} frame's error says {w}")),
            Err(_) => Ok(false),
        }
    }
    let mut any = exact::<Up>(frame, "up")?;
    any |= exact::<Down>(frame, "down")?;
    any |= exact::<JoinRequest>(frame, "join request")?;
    any |= exact::<JoinReply>(frame, "join")?;
    if let Ok((h, rest)) = wire::decode_weights(frame) {
        any = true;
        if wire::decode_weights(&wire::encode_weights(&h, rest)) != Ok((h, rest)) {
            return Err("an accepted weights frame does not survive encoding again".into());
        }
    }
    Ok(any)
}

#[test]
fn gateway_wire_frames() {
    let start = Instant::now();
    let mut rng = Rng::new(8);
    let transitions: Vec<SceneTransition> = (0..3).map(|s| transition(&mut rng, s)).collect();
    let mut progress = Progress { updates: 7, actors: 3, ..Progress::default() };
    progress.next_seq[2] = 99;
    let grant = Grant { run_id: "r1".into(), first_actor: 2, first_incarnation: 1 << 16, config_toml: RunConfig::default().to_toml() };
    let frames: Vec<(&str, Vec<u8>)> = vec![
        ("up transitions", wire::encode(&Up::Transitions(transitions))),
        ("up reports", wire::encode(&Up::Reports(vec![ActorReport { kind: 2, sent: 40, ..ActorReport::default() }, ActorReport::default()]))),
        ("down progress", wire::encode(&Down::Progress(progress))),
        ("down control", wire::encode(&Down::Control(Control::stop(yana_shared::ipc::StopReason::Interrupted)))),
        ("join request", wire::encode(&JoinRequest { host: "lab-pc".into(), launch: 77, actors: 4, run_id: Some("r1".into()) })),
        ("join accepted", wire::encode(&JoinReply::Accepted(grant))),
        ("join refused", wire::encode(&JoinReply::Refused("another run".into()))),
        ("weights", wire::encode_weights(&WeightsHeader { version: 4, epoch: 2, edge_embedder: 1, updates: 100 }, &[7u8; 300])),
    ];
    let mut total = 0;
    for (k, (name, frame)) in frames.into_iter().enumerate() {
        // Bincode's length prefixes are varints: the first bytes of the body hold the enum
        // tag and the first length.
        let length_fields = (8..frame.len().min(16)).map(LengthField::varint).collect();
        let target = Target { valid: frame, boundaries: vec![4, 8, 9, 10], length_fields, tokens: vec![], text: false, repair: None, repair_one_in: 1 };
        let stats = fuzz::run(name, &target, 0x9a_0000 + k as u64, within, decode_all);
        assert!(stats.accepted > 0, "{name}: the valid frame itself is among the cases");
        total += stats.cases;
    }
    eprintln!("fuzz wire frames: {total} cases in {:.1} s", start.elapsed().as_secs_f64());
}

// ---------------------------------------------------------------------------------------------
// Shared-memory payloads

/// What [`SceneTransition::validate`] promises, checked independently.
fn usable(t: &SceneTransition) -> bool {
    let n = t.meta.n_agents as usize;
    let m = t.meta.n_strangers as usize;
    let stranger_ok = |s: &yana_shared::state::StrangerRecord| [s.x, s.y, s.heading, s.v, s.omega].iter().all(|v| v.is_finite()) && (s.kind == 1 || s.kind == 2);
    (1..=MAX_AGENTS).contains(&n)
        && m <= yana_shared::MAX_STRANGERS
        && (0..m).all(|j| stranger_ok(&t.strangers[j]) && stranger_ok(&t.next_strangers[j]))
        && (0..n).all(|i| {
            t.state[i].is_finite()
                && t.next_state[i].is_finite()
                && t.action[i].iter().all(|v| v.is_finite())
                && t.reward[i].is_finite()
                && t.terminal[i] <= 1
                && t.completed[i] <= 1
        })
        && views_usable(&t.views, n)
}

/// The robots' views: unset, or set with every view of the scene's robots finite and holding
/// at most `MAX_OTHERS` agents, each of a known kind.
fn views_usable(v: &yana_shared::state::SceneViews, n: usize) -> bool {
    let view_ok = |e: &yana_shared::state::EgoView| {
        let k = e.n_others as usize;
        e.me.is_finite() && k <= yana_shared::state::MAX_OTHERS && e.others[..k].iter().all(|o| o.iter().all(|x| x.is_finite()) && [0.0, 1.0, 2.0].contains(&o[5]))
    };
    v.observed == 0 || (v.observed == 1 && v.views[..n.min(MAX_AGENTS)].iter().chain(&v.next_views[..n.min(MAX_AGENTS)]).all(view_ok))
}

#[test]
fn transition_payload_validation() {
    let start = Instant::now();
    let size = std::mem::size_of::<SceneTransition>();
    // A valid transition's bytes: zeros (every value finite, every flag 0) and 3 agents.
    let mut valid = vec![0u8; size];
    let n_at = std::mem::offset_of!(SceneTransition, meta) + std::mem::offset_of!(TransitionMeta, n_agents);
    valid[n_at..n_at + 4].copy_from_slice(&3u32.to_le_bytes());
    // and one walker before and after the step.
    let m_at = std::mem::offset_of!(SceneTransition, meta) + std::mem::offset_of!(TransitionMeta, n_strangers);
    valid[m_at..m_at + 4].copy_from_slice(&1u32.to_le_bytes());
    for field in [std::mem::offset_of!(SceneTransition, strangers), std::mem::offset_of!(SceneTransition, next_strangers)] {
        let kind = field + std::mem::offset_of!(yana_shared::state::StrangerRecord, kind);
        valid[kind..kind + 4].copy_from_slice(&2u32.to_le_bytes());
    }
    let floats = std::mem::offset_of!(SceneTransition, state);
    let target = Target {
        valid,
        boundaries: vec![
            n_at,
            m_at,
            floats,
            std::mem::offset_of!(SceneTransition, terminal),
            std::mem::offset_of!(SceneTransition, next_state),
            std::mem::offset_of!(SceneTransition, strangers),
            std::mem::offset_of!(SceneTransition, views),
            std::mem::offset_of!(SceneTransition, views) + std::mem::offset_of!(yana_shared::state::SceneViews, views),
        ],
        length_fields: vec![LengthField::le(n_at, 4), LengthField::le(m_at, 4)],
        tokens: vec![],
        text: false,
        repair: None,
        repair_one_in: 1,
    };
    let stats = fuzz::run("transition payloads", &target, 0x7a_0001, within, |b| {
        // What a subscriber sees: whole records, so pad or cut to a multiple of the size.
        let mut b = b.to_vec();
        b.resize(b.len().div_ceil(size).max(1) * size, 0);
        let mut accepted = false;
        for chunk in b.chunks_exact(size) {
            let t: SceneTransition = bytemuck::pod_read_unaligned(chunk);
            match t.validate() {
                Ok(()) if usable(&t) => {
                    accepted = true;
                    // The batch builder takes it without a panic.
                    let _ = yana_learner::batch::build(&[&t], yana_shared::model::NetConfig::ALL[4]);
                }
                Ok(()) => return Err("validate accepted an unusable transition".into()),
                Err(_) if usable(&t) => return Err("validate refused a usable transition".into()),
                Err(_) => {}
            }
        }
        Ok(accepted)
    });
    report("transition payloads", &stats, start);
}
