//! What crosses between hosts, in one place: the Zenoh key expressions of a run, the frames
//! on them, and the join handshake. Pure: no sessions, no sockets; unit-tested below.
//!
//! | key expression | from → to | payload |
//! |---|---|---|
//! | `yana/join` | actor host → learner host (query) | [`JoinRequest`] → [`JoinReply`] |
//! | `yana/<run>/up/<host>` | actor host → learner host | [`Up`]: a batch of transitions, or of reports |
//! | `yana/<run>/down/progress` | learner host → actor hosts | [`Progress`] |
//! | `yana/<run>/down/control` | learner host → actor hosts | [`Control`] |
//! | `yana/<run>/down/weights` | learner host → actor hosts, once per version | [`WeightsHeader`] + the flat f32 weights (`yana_shared::flat_weights`) |
//! | `yana/<run>/weights/latest` | actor host → learner host (query) | the latest weights, for a host that joins |
//! | `yana/<run>/alive/learner` | learner host (liveliness token) | — |
//! | `yana/<run>/alive/host/<host>` | actor host (liveliness token) | — |
//!
//! Every frame starts with [`MAGIC`] and [`WIRE_VERSION`], then its body in bincode
//! (little-endian whatever the hosts' own byte order); a weights frame carries the record's
//! bytes raw after its header; transitions travel in the replay journal's compact encoding
//! (`yana_learner::transition_codec`: only the scene's agents, and the robots' views only
//! when a run trains on observations). A frame of another version or shape is refused with a
//! [`WireError`] that says which, never half-read.

use serde::{Deserialize, Serialize, de::DeserializeOwned};
use yana_shared::ipc::{ActorReport, Control, Progress, WeightsHeader};
use yana_shared::state::SceneTransition;

/// The first bytes of every frame.
pub const MAGIC: [u8; 4] = *b"YANA";
/// The version of the frames and of the records inside them. A host that speaks another
/// one is refused at join; its frames are refused too. 5: scenes of up to 12 robots and 16
/// machines and walkers (`MAX_AGENTS`, `MAX_STRANGERS`), which a version-4 host refuses.
/// 6: each agent of a robot's view says what it is (`EgoView::others`, `td3.edge_types`).
/// 7: an actor's episode report says how often the stranger shield stepped in
/// (`ActorReport::shield_changed`, `shield.in_training`). 8: an actor host's liveliness
/// token names its session (`Keys::host_alive`), which a version-7 learner host does not see.
/// 9: an episode report counts the actor's episodes and the progress carries each actor
/// index's schedules (`ActorReport::episodes`, `Progress::schedule`), so that a restarted
/// actor goes on from them.
pub const WIRE_VERSION: u32 = 9;
/// Where a learner host answers joins. Not run-scoped: a joining host learns the run here.
pub const JOIN_KEY: &str = "yana/join";
/// The most transitions one `up` frame carries (about 0.5 MB): a gateway batches what its
/// actors published since the last frame, up to this.
pub const MAX_FRAME_TRANSITIONS: usize = 256;
/// The largest frame a gateway accepts (a weights frame is about 0.7 MB).
pub const MAX_FRAME_BYTES: usize = 64 << 20;

/// The key expressions of one run.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Keys {
    run_id: String,
}

impl Keys {
    /// The keys of run `run_id`.
    pub fn new(run_id: &str) -> Self {
        Self { run_id: run_id.to_string() }
    }
    /// What host `host` sends up.
    pub fn up(&self, host: &str) -> String {
        format!("yana/{}/up/{host}", self.run_id)
    }
    /// What every host sends up (the learner host subscribes to it).
    pub fn up_all(&self) -> String {
        format!("yana/{}/up/*", self.run_id)
    }
    /// Progress, down.
    pub fn progress(&self) -> String {
        format!("yana/{}/down/progress", self.run_id)
    }
    /// Control, down.
    pub fn control(&self) -> String {
        format!("yana/{}/down/control", self.run_id)
    }
    /// Weights, down.
    pub fn weights(&self) -> String {
        format!("yana/{}/down/weights", self.run_id)
    }
    /// Everything down (an actor host subscribes to it).
    pub fn down_all(&self) -> String {
        format!("yana/{}/down/*", self.run_id)
    }
    /// The latest weights, on request.
    pub fn weights_latest(&self) -> String {
        format!("yana/{}/weights/latest", self.run_id)
    }
    /// The learner host's liveliness token.
    pub fn learner_alive(&self) -> String {
        format!("yana/{}/alive/learner", self.run_id)
    }
    /// The liveliness token of an actor host's session `session` (a host opens a new session
    /// each time it lost the learner host; the learner host tells them apart by this).
    pub fn host_alive(&self, host: &str, session: u64) -> String {
        format!("yana/{}/alive/host/{host}/{session}", self.run_id)
    }
    /// Every actor host's liveliness tokens.
    pub fn hosts_alive(&self) -> String {
        format!("yana/{}/alive/host/*/*", self.run_id)
    }
}

/// Whether `name` can name a host (or a run) inside a key expression: 1 to 64 of ASCII
/// letters, digits, `-`, `_` and `.`.
pub fn valid_name(name: &str) -> bool {
    !name.is_empty() && name.len() <= 64 && name.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_' || b == b'.')
}

/// An actor host asks to take part in a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JoinRequest {
    /// The host's name in the run (stable across its restarts: it keeps its actor indices).
    pub host: String,
    /// A number that is new at each start of the host's launcher: a new launch gets new
    /// incarnations for its actors, a reconnect of the same launch keeps them.
    pub launch: u64,
    /// Actor processes the host runs.
    pub actors: u32,
    /// The run the host belongs to, once it has joined one (or was told to, `--run`): a
    /// learner host of another run refuses it.
    pub run_id: Option<String>,
}

/// What an actor host gets when it may join.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Grant {
    /// The run id: it names the services on both hosts and the keys between them.
    pub run_id: String,
    /// The host's actors are `first_actor .. first_actor + actors`.
    pub first_actor: u32,
    /// The first incarnation of each of those actors in this launch.
    pub first_incarnation: u32,
    /// The run's `config.toml`, which the host's actors run with.
    pub config_toml: String,
}

/// The learner host's answer to a [`JoinRequest`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum JoinReply {
    /// Welcome.
    Accepted(Grant),
    /// Not this host, and why (shown to its user as it is).
    Refused(String),
}

/// What an actor host sends to the learner host.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Up {
    /// Transitions, in the order the host's gateway received them.
    Transitions(#[serde(with = "compact")] Vec<SceneTransition>),
    /// Actor reports (hello, episode, heartbeat, goodbye).
    Reports(Vec<ActorReport>),
}

/// Transitions as one byte string of their compact encodings, one after the other.
mod compact {
    use serde::de::{Error, SeqAccess, Visitor};
    use serde::{Deserializer, Serializer};
    use yana_learner::transition_codec::{decode, encode};
    use yana_shared::state::SceneTransition;

    pub fn serialize<S: Serializer>(ts: &[SceneTransition], s: S) -> Result<S::Ok, S::Error> {
        let mut bytes = Vec::new();
        for t in ts {
            encode(t, &mut bytes);
        }
        s.serialize_bytes(&bytes)
    }

    struct Bytes;

    impl<'de> Visitor<'de> for Bytes {
        type Value = Vec<u8>;

        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("encoded transitions")
        }

        fn visit_bytes<E: Error>(self, v: &[u8]) -> Result<Vec<u8>, E> {
            Ok(v.to_vec())
        }

        fn visit_byte_buf<E: Error>(self, v: Vec<u8>) -> Result<Vec<u8>, E> {
            Ok(v)
        }

        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<u8>, A::Error> {
            let mut v = Vec::new();
            while let Some(b) = seq.next_element::<u8>()? {
                v.push(b);
            }
            Ok(v)
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<SceneTransition>, D::Error> {
        let bytes = d.deserialize_byte_buf(Bytes)?;
        let mut out = Vec::new();
        let mut at = 0;
        while at < bytes.len() {
            let (t, used) = decode(&bytes[at..]).map_err(|e| D::Error::custom(format!("transition {}: {e}", out.len())))?;
            out.push(t);
            at += used;
        }
        Ok(out)
    }
}

/// What the learner host sends to the actor hosts, besides weights.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Down {
    /// The learner's latest progress.
    Progress(Progress),
    /// A command to every process.
    Control(Control),
}

/// Why a frame was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WireError {
    /// It does not start with [`MAGIC`].
    #[error("not a yana frame ({0} bytes without the YANA mark)")]
    NotYana(usize),
    /// Another wire version.
    #[error("wire version {got}, this host speaks version {WIRE_VERSION}: run the same yana release on every host")]
    Version {
        /// The frame's version.
        got: u32,
    },
    /// The body does not decode as what the key carries.
    #[error("malformed {what} frame: {message}")]
    Malformed {
        /// What the frame should hold.
        what: &'static str,
        /// bincode's reason.
        message: String,
    },
}

fn config() -> bincode::config::Configuration<bincode::config::LittleEndian, bincode::config::Varint, bincode::config::Limit<MAX_FRAME_BYTES>> {
    bincode::config::standard().with_limit::<MAX_FRAME_BYTES>()
}

/// Decodes `body` under a byte limit of `LIMIT`.
fn decode_limited<T: DeserializeOwned, const LIMIT: usize>(body: &[u8]) -> Result<(T, usize), bincode::error::DecodeError> {
    bincode::serde::decode_from_slice(body, bincode::config::standard().with_limit::<LIMIT>())
}

/// What bincode counts against its limit per byte of a good frame, at most: it counts a
/// `u64` as 8 bytes however few its varint took (a `u128` as 16).
const CLAIM_PER_BYTE: usize = 16;

/// Decodes `body` under the smallest of a few limits that is at least [`CLAIM_PER_BYTE`]
/// times its length. bincode allocates a string's bytes as soon as it has read its length
/// and checked it against the limit, before it reads them: under [`MAX_FRAME_BYTES`] alone a
/// frame of 20 bytes could make it allocate 64 MB. No good frame claims more than this
/// limit, and no length in a frame can make bincode allocate more than 64 times the frame
/// (at least 4 KB). (Sequences are serde's: it reserves at most 1 MB before elements arrive.)
fn decode_body<T: DeserializeOwned>(body: &[u8]) -> Result<(T, usize), bincode::error::DecodeError> {
    match body.len().saturating_mul(CLAIM_PER_BYTE) {
        n if n <= 1 << 12 => decode_limited::<T, { 1 << 12 }>(body),
        n if n <= 1 << 14 => decode_limited::<T, { 1 << 14 }>(body),
        n if n <= 1 << 16 => decode_limited::<T, { 1 << 16 }>(body),
        n if n <= 1 << 18 => decode_limited::<T, { 1 << 18 }>(body),
        n if n <= 1 << 20 => decode_limited::<T, { 1 << 20 }>(body),
        n if n <= 1 << 22 => decode_limited::<T, { 1 << 22 }>(body),
        n if n <= 1 << 24 => decode_limited::<T, { 1 << 24 }>(body),
        _ => decode_limited::<T, MAX_FRAME_BYTES>(body),
    }
}

/// A frame holding `body`.
pub fn encode<T: Serialize>(body: &T) -> Vec<u8> {
    let mut out = Vec::with_capacity(256);
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&WIRE_VERSION.to_le_bytes());
    // Encoding into a Vec cannot fail for these types (no maps with non-string keys, no
    // sizes past the limit that a sender builds).
    let body = bincode::serde::encode_to_vec(body, config()).unwrap_or_default();
    out.extend_from_slice(&body);
    out
}

/// The body of a frame, and the bytes after it.
pub fn decode<'a, T: DeserializeOwned>(frame: &'a [u8], what: &'static str) -> Result<(T, &'a [u8]), WireError> {
    if frame.len() < 8 || frame[..4] != MAGIC {
        return Err(WireError::NotYana(frame.len()));
    }
    let got = u32::from_le_bytes([frame[4], frame[5], frame[6], frame[7]]);
    if got != WIRE_VERSION {
        return Err(WireError::Version { got });
    }
    let (body, used) = decode_body(&frame[8..]).map_err(|e| WireError::Malformed { what, message: e.to_string() })?;
    Ok((body, &frame[8 + used..]))
}

/// A weights frame: the header, then the record's bytes.
pub fn encode_weights(header: &WeightsHeader, bytes: &[u8]) -> Vec<u8> {
    let mut out = encode(header);
    out.extend_from_slice(bytes);
    out
}

/// The header and record bytes of a weights frame.
pub fn decode_weights(frame: &[u8]) -> Result<(WeightsHeader, &[u8]), WireError> {
    let (h, rest): (WeightsHeader, _) = decode(frame, "weights")?;
    if rest.is_empty() {
        return Err(WireError::Malformed { what: "weights", message: "no record after the header".into() });
    }
    Ok((h, rest))
}

/// A frame that decodes to a body and nothing more.
pub fn decode_exact<T: DeserializeOwned>(frame: &[u8], what: &'static str) -> Result<T, WireError> {
    let (body, rest) = decode(frame, what)?;
    if !rest.is_empty() {
        return Err(WireError::Malformed { what, message: format!("{} bytes after the body", rest.len()) });
    }
    Ok(body)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn transitions(n: usize) -> Vec<SceneTransition> {
        (0..n)
            .map(|i| {
                let mut t = SceneTransition::default();
                t.meta.actor_id = 3;
                t.meta.incarnation = 1 << 16;
                t.meta.n_agents = 3;
                t.meta.seq = i as u64;
                t.reward[1] = -0.5 * i as f32;
                t.state[2].lidar[7] = 1.25;
                t
            })
            .collect()
    }

    #[test]
    fn frames_round_trip() {
        let up = Up::Transitions(transitions(MAX_FRAME_TRANSITIONS));
        let frame = encode(&up);
        assert_eq!(decode_exact::<Up>(&frame, "up"), Ok(up));
        let mut p = Progress { updates: 7, actors: 3, ..Progress::default() };
        p.next_seq[31] = 99;
        p.schedule[31] = yana_shared::ipc::ActorSchedule { episodes: 12, max_goal_distance: 2.5, noise_std: 0.4 };
        let down = Down::Progress(p);
        assert_eq!(decode_exact::<Down>(&encode(&down), "down"), Ok(down));
        let h = WeightsHeader { version: 4, epoch: 2, edge_embedder: 1, updates: 100 };
        let record = vec![7u8; 1000];
        let frame = encode_weights(&h, &record);
        assert_eq!(decode_weights(&frame), Ok((h, &record[..])));
        let j = JoinReply::Accepted(Grant { run_id: "r1".into(), first_actor: 2, first_incarnation: 1 << 16, config_toml: "[sim]\n".into() });
        assert_eq!(decode_exact::<JoinReply>(&encode(&j), "join"), Ok(j));
    }

    #[test]
    fn another_version_or_shape_is_refused_with_the_reason() {
        let mut frame = encode(&Up::Reports(vec![ActorReport::default()]));
        frame[4] = 1;
        assert_eq!(decode_exact::<Up>(&frame, "up"), Err(WireError::Version { got: 1 }));
        assert!(decode_exact::<Up>(b"GARBAGE!!", "up").unwrap_err().to_string().contains("not a yana frame"));
        let frame = encode(&Up::Transitions(transitions(4)));
        let cut = &frame[..frame.len() - 10];
        let e = decode_exact::<Up>(cut, "up").unwrap_err();
        assert!(matches!(e, WireError::Malformed { what: "up", .. }), "{e}");
        // A progress frame is not a join reply.
        assert!(decode_exact::<JoinReply>(&encode(&Down::Control(Control::default())), "join").is_err());
        assert!(decode_weights(&encode(&WeightsHeader::default())).is_err());
        // A string length far beyond the frame is refused before anything is allocated for it
        // (bincode alone would allocate up to MAX_FRAME_BYTES first).
        let mut frame = encode(&JoinRequest { host: "h".into(), launch: 1, actors: 1, run_id: None });
        frame.splice(8..9, [252].into_iter().chain(60_000_000u32.to_le_bytes()));
        let e = decode_exact::<JoinRequest>(&frame, "join request").unwrap_err();
        assert!(matches!(e, WireError::Malformed { what: "join request", .. }), "{e}");
        // Frames whose small integers bincode counts at 4 or 8 bytes each still decode.
        let reports = Up::Reports(vec![ActorReport::default(); MAX_FRAME_TRANSITIONS]);
        assert_eq!(decode_exact::<Up>(&encode(&reports), "up"), Ok(reports));
        let r = JoinRequest { host: "x".repeat(5000), launch: 1, actors: 1, run_id: None };
        assert_eq!(decode_exact::<JoinRequest>(&encode(&r), "join request"), Ok(r));
    }

    #[test]
    fn keys_are_run_scoped_and_names_are_checked() {
        let k = Keys::new("abc");
        assert_eq!(k.up("host-1"), "yana/abc/up/host-1");
        assert_eq!(k.down_all(), "yana/abc/down/*");
        assert_eq!(k.host_alive("b", 3), "yana/abc/alive/host/b/3");
        assert!(k.hosts_alive().ends_with("/alive/host/*/*"));
        assert!(valid_name("lab-pc.2_b"));
        for bad in ["", "a/b", "a*", "$x", "a b", &"x".repeat(65)] {
            assert!(!valid_name(bad), "{bad:?}");
        }
    }
}
