//! Checkpoints: the actor, both critics, their targets, both optimizers' state and the
//! counters in one file, so that a run resumes exactly where it stopped.
//!
//! # Format (version 2), all integers little-endian
//! ```text
//! magic       8 bytes  "YANACKPT"
//! version     u32      FORMAT_VERSION
//! variant     u8       1: edge embedder (YANA), 0: without (YA(n)A, TD3)
//! reserved    3 bytes  zero
//! seed        u64
//! updates     u64      critic updates done
//! actor_upd   u64      actor updates done
//! lengths     6 × u64  byte lengths of the parts below
//! parts                actor, critics, target actor, target critics, actor Adam, critic Adam
//!                      (each burnpack bytes)
//! checksum    u32      CRC-32 (IEEE) of every byte before it
//! ```
//! Reading checks the file size against [`MAX_FILE_BYTES`] before reading, the checksum before
//! parsing anything, and every length against the bytes actually present, so a truncated,
//! corrupt or foreign file is a typed error naming the file, never a panic or an allocation
//! sized by a number read from the file.
//!
//! Saving goes through [`write_atomic`]: a crash leaves either the old checkpoint or the new
//! one. Version 1 (an FNV-1a checksum) is refused as another version.

use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};

use burn::tensor::Device;
use yana_shared::config::Td3Config;
use yana_shared::model::{module_from_bytes, module_to_bytes, NetConfig};
use yana_shared::run::write_atomic;

use crate::td3::{Networks, Td3};

/// The first 8 bytes of every checkpoint.
pub const MAGIC: &[u8; 8] = b"YANACKPT";
/// The version this build writes and reads.
pub const FORMAT_VERSION: u32 = 2;
/// Largest file accepted (the paper's networks with Adam state take about 8 MB).
pub const MAX_FILE_BYTES: u64 = 1 << 30;

const PARTS: [&str; 6] = ["actor", "critics", "target actor", "target critics", "actor optimizer", "critic optimizer"];
const HEADER: usize = 8 + 4 + 4 + 3 * 8 + PARTS.len() * 8;
/// The CRC-32 at the end.
const CHECKSUM: usize = 4;

/// Why a checkpoint could not be saved or loaded. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// Reading, writing, syncing or renaming failed (a missing file is this).
    #[error("checkpoint {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// Larger than [`MAX_FILE_BYTES`]: not a checkpoint of these networks.
    #[error("checkpoint {path}: {size} bytes is more than the {MAX_FILE_BYTES} a checkpoint can be")]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// Its size.
        size: u64,
    },
    /// Shorter than its header or its parts say it must be.
    #[error("checkpoint {path} is truncated: {size} bytes, {needed} needed")]
    Truncated {
        /// The file.
        path: PathBuf,
        /// Its size.
        size: usize,
        /// The size its header requires.
        needed: usize,
    },
    /// Does not start with [`MAGIC`].
    #[error("{path} is not a yana checkpoint (bad magic bytes)")]
    BadMagic {
        /// The file.
        path: PathBuf,
    },
    /// Written in another format version.
    #[error("checkpoint {path} has format version {found}; this build reads version {FORMAT_VERSION}")]
    Version {
        /// The file.
        path: PathBuf,
        /// The version in the file.
        found: u32,
    },
    /// The checksum does not match the content.
    #[error("checkpoint {path} is corrupt (checksum mismatch)")]
    Corrupt {
        /// The file.
        path: PathBuf,
    },
    /// The file's network variant is not the configured one.
    #[error("checkpoint {path} holds networks with edge_embedder = {in_file}, the config asks for {configured}")]
    Variant {
        /// The file.
        path: PathBuf,
        /// The variant in the file.
        in_file: bool,
        /// The configured variant.
        configured: bool,
    },
    /// A network holds a NaN or an infinite weight: [`save`] refuses to write one (the file
    /// already there stays as it was), and [`load`] refuses a file that holds one (made
    /// elsewhere, or damaged with its checksum).
    #[error("checkpoint {path}: non-finite weights")]
    NonFinite {
        /// The file.
        path: PathBuf,
    },
    /// A part could not be serialised, or does not fit the networks.
    #[error("checkpoint {path}: {part}: {message}")]
    Record {
        /// The file.
        path: PathBuf,
        /// Which part.
        part: &'static str,
        /// burn's message.
        message: String,
    },
}

/// Writes `td3` to `path` atomically; networks with a non-finite weight are refused
/// ([`CheckpointError::NonFinite`]) and the good checkpoint already at `path` is kept.
pub fn save(td3: &Td3, path: &Path) -> Result<(), CheckpointError> {
    if !td3.is_finite() {
        return Err(CheckpointError::NonFinite { path: path.to_path_buf() });
    }
    let out = encode(td3, path)?;
    write_atomic(path, &out).map_err(|source| CheckpointError::Io { path: path.to_path_buf(), source })
}

/// The bytes of a checkpoint of `td3` (`path` names it in errors).
fn encode(td3: &Td3, path: &Path) -> Result<Vec<u8>, CheckpointError> {
    let record = |part: &'static str| {
        let p = path.to_path_buf();
        move |e: burn::store::RecordError| CheckpointError::Record { path: p, part, message: e.to_string() }
    };
    let nets = td3.networks();
    let (actor_optim, critic_optim) = td3.optimizers();
    let parts: [Vec<u8>; 6] = [
        module_to_bytes(&nets.actor).map_err(record(PARTS[0]))?,
        module_to_bytes(&nets.critic).map_err(record(PARTS[1]))?,
        module_to_bytes(&nets.target_actor).map_err(record(PARTS[2]))?,
        module_to_bytes(&nets.target_critic).map_err(record(PARTS[3]))?,
        actor_optim.into_bytes().map_err(record(PARTS[4]))?.to_vec(),
        critic_optim.into_bytes().map_err(record(PARTS[5]))?.to_vec(),
    ];
    let mut out = Vec::with_capacity(HEADER + parts.iter().map(Vec::len).sum::<usize>() + CHECKSUM);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&[u8::from(td3.cfg.edge_embedder), 0, 0, 0]);
    for v in [td3.seed, td3.updates, td3.actor_updates] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    for p in &parts {
        out.extend_from_slice(&(p.len() as u64).to_le_bytes());
    }
    for p in &parts {
        out.extend_from_slice(p);
    }
    out.extend_from_slice(&crc32fast::hash(&out).to_le_bytes());
    Ok(out)
}

/// Checks that `path` is a whole, uncorrupted checkpoint of this format version and of the
/// network variant `cfg` asks for, without building any network: what a launcher resuming a
/// run checks before it starts anything.
pub fn verify(path: &Path, cfg: &Td3Config) -> Result<(), CheckpointError> {
    read_checked(path, cfg).map(|_| ())
}

fn read_checked(path: &Path, cfg: &Td3Config) -> Result<(Vec<u8>, [usize; 6]), CheckpointError> {
    let p = || path.to_path_buf();
    let io = |source| CheckpointError::Io { path: p(), source };
    let mut f = File::open(path).map_err(io)?;
    let size = f.metadata().map_err(io)?.len();
    if size > MAX_FILE_BYTES {
        return Err(CheckpointError::TooLarge { path: p(), size });
    }
    let mut bytes = Vec::with_capacity(size as usize);
    Read::by_ref(&mut f).take(MAX_FILE_BYTES + 1).read_to_end(&mut bytes).map_err(io)?;
    let size = bytes.len();
    let truncated = |needed| CheckpointError::Truncated { path: p(), size, needed };
    if size < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
        return Err(if size < MAGIC.len() && MAGIC.starts_with(&bytes) { truncated(HEADER + CHECKSUM) } else { CheckpointError::BadMagic { path: p() } });
    }
    if size < HEADER + CHECKSUM {
        return Err(truncated(HEADER + CHECKSUM));
    }
    let u32_at = |o: usize| u32::from_le_bytes(bytes[o..o + 4].try_into().expect("4 bytes"));
    let u64_at = |o: usize| u64::from_le_bytes(bytes[o..o + 8].try_into().expect("8 bytes"));
    let version = u32_at(8);
    if version != FORMAT_VERSION {
        return Err(CheckpointError::Version { path: p(), found: version });
    }
    let mut lengths = [0usize; 6];
    let mut needed = (HEADER + CHECKSUM) as u64;
    for (i, len) in lengths.iter_mut().enumerate() {
        let l = u64_at(40 + 8 * i);
        needed = needed.saturating_add(l);
        *len = usize::try_from(l).unwrap_or(usize::MAX);
    }
    if needed > size as u64 {
        return Err(truncated(usize::try_from(needed).unwrap_or(usize::MAX)));
    }
    let body = size - CHECKSUM;
    if needed != size as u64 || crc32fast::hash(&bytes[..body]) != u32_at(body) {
        return Err(CheckpointError::Corrupt { path: p() });
    }
    let in_file = match bytes[12] {
        0 => false,
        1 => true,
        _ => return Err(CheckpointError::Corrupt { path: p() }),
    };
    if in_file != cfg.edge_embedder {
        return Err(CheckpointError::Variant { path: p(), in_file, configured: cfg.edge_embedder });
    }
    Ok((bytes, lengths))
}

/// Reads a checkpoint written by [`save`] into a [`Td3`] configured by `cfg` on `device`
/// (pass `Device::flex()`). The network variant must match `cfg.edge_embedder`, and every
/// weight must be finite.
pub fn load(path: &Path, cfg: &Td3Config, device: &Device) -> Result<Td3, CheckpointError> {
    let (bytes, lengths) = read_checked(path, cfg)?;
    let p = || path.to_path_buf();
    let u64_at = |o: usize| u64::from_le_bytes(bytes[o..o + 8].try_into().expect("8 bytes"));
    let (seed, updates, actor_updates) = (u64_at(16), u64_at(24), u64_at(32));
    let mut parts = Vec::with_capacity(6);
    let mut at = HEADER;
    for len in lengths {
        parts.push(&bytes[at..at + len]);
        at += len;
    }
    let record = |part: &'static str| move |e: burn::store::RecordError| CheckpointError::Record { path: p(), part, message: e.to_string() };

    let net = NetConfig::from(cfg);
    let dev = device.clone().inner().autodiff();
    let nets = Networks {
        actor: module_from_bytes(net.init_actor(&dev), parts[0]).map_err(record(PARTS[0]))?,
        critic: module_from_bytes(net.init_critics(&dev), parts[1]).map_err(record(PARTS[1]))?,
        target_actor: module_from_bytes(net.init_actor(&dev), parts[2]).map_err(record(PARTS[2]))?,
        target_critic: module_from_bytes(net.init_critics(&dev), parts[3]).map_err(record(PARTS[3]))?,
    };
    let td3 = Td3::from_parts(cfg.clone(), seed, (updates, actor_updates), nets, parts[4], parts[5])
        .map_err(|(part, e)| CheckpointError::Record { path: p(), part, message: e.to_string() })?;
    if !td3.is_finite() {
        return Err(CheckpointError::NonFinite { path: p() });
    }
    Ok(td3)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::batch::EgoBatch;
    use std::fs;
    use burn::module::Module;
    use burn::tensor::Tensor;
    use yana_shared::model::ObsBatch;
    use yana_shared::rng::Rng;
    use yana_shared::{EDGE_DIM, NODE_DIM};

    fn tmp(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("yana-ckpt-{}-{name}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).expect("temp dir");
        dir
    }

    fn batch(rng: &mut Rng, n: usize) -> EgoBatch {
        let nodes: Vec<[f32; NODE_DIM]> = (0..n).map(|_| std::array::from_fn(|_| rng.range(-1.0, 1.0))).collect();
        let edges: Vec<Vec<[f32; EDGE_DIM]>> =
            (0..n).map(|i| (0..i % 3).map(|_| std::array::from_fn(|_| rng.range(-1.0, 1.0))).collect()).collect();
        let obs = ObsBatch::pack(nodes.iter().zip(&edges).map(|(n, e)| (n, e.as_slice())));
        EgoBatch {
            scenes: n,
            next_obs: obs.clone(),
            obs,
            action: (0..2 * n).map(|_| rng.range(-1.0, 1.0)).collect(),
            reward: (0..n).map(|_| rng.range(-1.0, 1.0)).collect(),
            terminal: (0..n).map(|i| (i % 4 == 0) as u8 as f32).collect(),
            observed: None,
        }
    }

    fn outputs(td3: &Td3, b: &EgoBatch) -> Vec<Vec<f32>> {
        let dev = Device::flex();
        let obs = b.obs.to_tensors(&dev);
        let a = Tensor::<2>::from_data(burn::tensor::TensorData::new(b.action.clone(), [b.len(), 2]), &dev);
        let v = |t: Tensor<3>| t.into_data().try_to_vec::<f32>().expect("f32");
        let nets = td3.networks();
        vec![
            td3.act(&obs).into_data().try_to_vec::<f32>().expect("f32"),
            nets.target_actor.valid().forward(&obs).into_data().try_to_vec::<f32>().expect("f32"),
            v(nets.critic.valid().forward(&obs, a.clone())),
            v(nets.target_critic.valid().forward(&obs, a)),
        ]
    }

    #[test]
    fn round_trip_gives_bit_identical_outputs_and_training_continues_identically() {
        let dir = tmp("roundtrip");
        let path = dir.join("td3.ckpt");
        let mut rng = Rng::new(3);
        let cfg = Td3Config::default();
        let mut td3 = Td3::new(cfg.clone(), 17, &Device::flex());
        for _ in 0..3 {
            td3.update(&batch(&mut rng, 20)).expect("update");
        }
        save(&td3, &path).expect("save");
        let mut loaded = load(&path, &cfg, &Device::flex()).expect("load");
        let probe = batch(&mut rng, 9);
        assert_eq!(outputs(&td3, &probe), outputs(&loaded, &probe));
        assert_eq!((loaded.updates(), loaded.actor_updates(), loaded.seed), (3, 2, 17));
        // Optimizer moments and the noise streams came back too: the next updates agree.
        for _ in 0..2 {
            let b = batch(&mut rng, 20);
            assert_eq!(td3.update(&b).expect("update"), loaded.update(&b).expect("update"));
        }
        assert_eq!(outputs(&td3, &probe), outputs(&loaded, &probe));
        // Saving again replaces the file and leaves no temporary behind.
        save(&loaded, &path).expect("save again");
        let names: Vec<_> = fs::read_dir(&dir).expect("dir").map(|e| e.expect("entry").file_name()).collect();
        assert_eq!(names, vec![std::ffi::OsString::from("td3.ckpt")]);
        fs::remove_dir_all(&dir).expect("cleanup");
    }

    #[test]
    fn bad_files_give_typed_errors_naming_the_file() {
        let dir = tmp("corrupt");
        let good = dir.join("good.ckpt");
        let cfg = Td3Config::default();
        save(&Td3::new(cfg.clone(), 1, &Device::flex()), &good).expect("save");
        let bytes = fs::read(&good).expect("read");
        let try_bytes = |name: &str, b: &[u8]| {
            let p = dir.join(name);
            fs::write(&p, b).expect("write");
            let e = load(&p, &cfg, &Device::flex()).err().expect("must fail");
            assert!(e.to_string().contains(name), "{e}");
            e
        };
        let missing = load(&dir.join("missing.ckpt"), &cfg, &Device::flex()).err().expect("missing");
        assert!(matches!(missing, CheckpointError::Io { .. }) && missing.to_string().contains("missing.ckpt"));
        assert!(matches!(try_bytes("empty", &[]), CheckpointError::Truncated { .. }));
        assert!(matches!(try_bytes("half", &bytes[..bytes.len() / 2]), CheckpointError::Truncated { .. }));
        assert!(matches!(try_bytes("header", &bytes[..20]), CheckpointError::Truncated { .. }));
        let mut rng = Rng::new(9);
        let noise: Vec<u8> = (0..100_000).map(|_| rng.below(256) as u8).collect();
        assert!(matches!(try_bytes("noise", &noise), CheckpointError::BadMagic { .. }));
        let mut flipped = bytes.clone();
        flipped[bytes.len() / 3] ^= 0x10;
        assert!(matches!(try_bytes("flipped", &flipped), CheckpointError::Corrupt { .. }));
        let mut version = bytes.clone();
        version[8] = 9;
        assert!(matches!(try_bytes("version", &version), CheckpointError::Version { found: 9, .. }));
        version[8] = 1;
        assert!(matches!(try_bytes("version1", &version), CheckpointError::Version { found: 1, .. }), "the FNV-1a format is another version");
        // A length field claiming far more than the file holds is refused, not allocated.
        let mut huge = bytes.clone();
        huge[40..48].copy_from_slice(&u64::MAX.to_le_bytes());
        assert!(matches!(try_bytes("huge", &huge), CheckpointError::Truncated { .. }));
        let mut extra = bytes.clone();
        extra.extend_from_slice(b"trailing");
        assert!(matches!(try_bytes("extra", &extra), CheckpointError::Corrupt { .. }));
        // A non-finite weight: save refuses it and keeps the good file; a file that holds one
        // (written elsewhere) does not load.
        let mut poisoned = Td3::new(cfg.clone(), 3, &Device::flex());
        poisoned.target_actor.iter_mut().for_each(|w| *w = f32::NAN);
        let kept = std::fs::read(&good).expect("good file");
        let e = save(&poisoned, &good).err().expect("a non-finite save is refused");
        assert!(matches!(e, CheckpointError::NonFinite { .. }) && e.to_string().contains(&good.display().to_string()), "{e}");
        assert_eq!(std::fs::read(&good).expect("good file"), kept, "the good checkpoint is kept whole");
        load(&good, &cfg, &Device::flex()).expect("and still loads");
        std::fs::write(dir.join("nan.ckpt"), encode(&poisoned, &dir.join("nan.ckpt")).expect("encode")).expect("write");
        let e = load(&dir.join("nan.ckpt"), &cfg, &Device::flex()).err().expect("non-finite");
        assert!(matches!(e, CheckpointError::NonFinite { .. }) && e.to_string().contains("nan.ckpt"), "{e}");
        let ablated = Td3Config { edge_embedder: false, ..cfg.clone() };
        let e = load(&good, &ablated, &Device::flex()).err().expect("variant");
        assert!(matches!(e, CheckpointError::Variant { in_file: true, configured: false, .. }), "{e}");
        // A failed save (into a directory that cannot be made: a file is in the way) leaves
        // the good file alone.
        assert!(save(&Td3::new(cfg.clone(), 2, &Device::flex()), &good.join("dir.ckpt")).is_err());
        assert!(load(&good, &cfg, &Device::flex()).is_ok());
        fs::remove_dir_all(&dir).expect("cleanup");
    }
}
