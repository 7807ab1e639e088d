//! One scene transition as bytes on disk: only the scene's agents are stored (a 3-robot
//! scene takes 746 bytes, not the 1.9 KB of the in-memory record). Used by the replay
//! journal; decoding never panics and never trusts a count it has not checked.
//!
//! # Layout, little-endian
//! ```text
//! actor_id u32, n_agents u32, incarnation u32, n_strangers u32, policy_version u64, seq u64
//! per agent i < n_agents: state (28 f32), action (2 f32), reward f32,
//!                         terminal u8, completed u8, next_state (28 f32)
//! per stranger j < n_strangers: before (x, y, heading, v, ω f32, kind u32),
//!                               after (the same 6 values)
//! only if the views are set: per agent i < n_agents, its view of s then of s':
//!                               me (28 f32), n_others u32 | KINDS_FLAG,
//!                               n_others × (x, y, heading, v, ω, kind f32)
//! ```
//! The views' flag is the top bit of the `n_strangers` word ([`VIEWS_FLAG`]): a run that
//! observes the truth writes what it always wrote. Files written before machinery and walkers
//! existed hold 0 where `n_strangers` is, so they read as scenes without them. A view's count
//! word has its top bit ([`KINDS_FLAG`]) set when each other agent carries its kind (an
//! `EdgeKind` number): files written before edge kinds existed hold five values an agent and
//! read as robots.

use yana_shared::state::{AgentRecord, EgoView, MAX_OTHERS, SceneTransition, StrangerRecord};
use yana_shared::{LIDAR_SECTORS, MAX_AGENTS, MAX_STRANGERS};

/// The bit of the header's `n_strangers` word that says the robots' views follow.
pub const VIEWS_FLAG: u32 = 1 << 31;
/// The bit of a view's count word that says each other agent carries its kind (6 values, not
/// the 5 of files written before edge kinds).
pub const KINDS_FLAG: u32 = 1 << 31;

/// Bytes of the header of one encoded transition.
pub const META_BYTES: usize = 4 * 4 + 8 + 8;
const RECORD_F32: usize = LIDAR_SECTORS + 8;
/// Bytes of one agent of an encoded transition.
pub const AGENT_BYTES: usize = (2 * RECORD_F32 + 3) * 4 + 2;
/// Bytes of one non-learning agent of an encoded transition (before and after the step).
pub const STRANGER_BYTES: usize = 2 * 6 * 4;

/// Bytes `t` takes encoded.
pub fn encoded_len(t: &SceneTransition) -> usize {
    META_BYTES + t.n_agents() * AGENT_BYTES + t.n_strangers() * STRANGER_BYTES + views_len(t)
}

/// Bytes of one encoded view before its other agents (its own record and their count).
pub const VIEW_HEAD_BYTES: usize = (RECORD_F32 + 1) * 4;
/// Bytes of one other agent of an encoded view.
pub const VIEW_OTHER_BYTES: usize = 6 * 4;
/// Bytes of one other agent of a view written before edge kinds (no [`KINDS_FLAG`]).
const VIEW_OTHER_BYTES_UNKINDED: usize = 5 * 4;
/// The most bytes one encoded transition takes.
pub const MAX_ENCODED_BYTES: usize =
    META_BYTES + MAX_AGENTS * AGENT_BYTES + MAX_STRANGERS * STRANGER_BYTES + 2 * MAX_AGENTS * (VIEW_HEAD_BYTES + MAX_OTHERS * VIEW_OTHER_BYTES);

fn view_len(v: &EgoView) -> usize {
    VIEW_HEAD_BYTES + VIEW_OTHER_BYTES * (v.n_others as usize).min(MAX_OTHERS)
}

/// The bytes of the encoded view whose first [`VIEW_HEAD_BYTES`] are `head`: its head and the
/// other agents it announces (checked against [`MAX_OTHERS`]).
pub fn view_len_from_head(head: &[u8]) -> Result<usize, DecodeError> {
    let (count, per_other) = view_count(head)?;
    Ok(VIEW_HEAD_BYTES + per_other * count)
}

/// The other agents an encoded view's head announces, and the bytes each takes.
fn view_count(head: &[u8]) -> Result<(usize, usize), DecodeError> {
    let word = u32::from_le_bytes(head[RECORD_F32 * 4..VIEW_HEAD_BYTES].try_into().expect("4 bytes"));
    let count = word & !KINDS_FLAG;
    if count as usize > MAX_OTHERS {
        return Err(DecodeError::ViewCount(count));
    }
    Ok((count as usize, if word & KINDS_FLAG != 0 { VIEW_OTHER_BYTES } else { VIEW_OTHER_BYTES_UNKINDED }))
}

fn views_len(t: &SceneTransition) -> usize {
    if !t.views.is_set() {
        return 0;
    }
    let n = t.n_agents();
    t.views.views[..n].iter().chain(&t.views.next_views[..n]).map(view_len).sum()
}

fn stranger_bytes(s: &StrangerRecord, out: &mut Vec<u8>) {
    for v in [s.x, s.y, s.heading, s.v, s.omega] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out.extend_from_slice(&s.kind.to_le_bytes());
}

fn stranger_from(b: &[u8]) -> StrangerRecord {
    let f = |k: usize| f32::from_le_bytes(b[4 * k..4 * k + 4].try_into().expect("4 bytes"));
    StrangerRecord { x: f(0), y: f(1), heading: f(2), v: f(3), omega: f(4), kind: u32::from_le_bytes(b[20..24].try_into().expect("4 bytes")) }
}

fn record_values(r: &AgentRecord) -> [f32; RECORD_F32] {
    let mut v = [0.0; RECORD_F32];
    v[..LIDAR_SECTORS].copy_from_slice(&r.lidar);
    v[LIDAR_SECTORS..].copy_from_slice(&[r.goal_dist, r.cos_theta, r.sin_theta, r.v_prev, r.omega_prev, r.x, r.y, r.heading]);
    v
}

fn record_from(v: &[f32]) -> AgentRecord {
    let mut r = AgentRecord::default();
    r.lidar.copy_from_slice(&v[..LIDAR_SECTORS]);
    let t = &v[LIDAR_SECTORS..];
    (r.goal_dist, r.cos_theta, r.sin_theta, r.v_prev, r.omega_prev, r.x, r.y, r.heading) = (t[0], t[1], t[2], t[3], t[4], t[5], t[6], t[7]);
    r
}

/// Appends `t` to `out`.
pub fn encode(t: &SceneTransition, out: &mut Vec<u8>) {
    let m = &t.meta;
    out.reserve(encoded_len(t));
    let strangers_word = m.n_strangers | if t.views.is_set() { VIEWS_FLAG } else { 0 };
    for v in [m.actor_id, m.n_agents, m.incarnation, strangers_word] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out.extend_from_slice(&m.policy_version.to_le_bytes());
    out.extend_from_slice(&m.seq.to_le_bytes());
    for i in 0..t.n_agents() {
        for v in record_values(&t.state[i]).iter().chain(&t.action[i]).chain([&t.reward[i]]) {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out.extend_from_slice(&[t.terminal[i], t.completed[i]]);
        for v in record_values(&t.next_state[i]) {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    for j in 0..t.n_strangers() {
        stranger_bytes(&t.strangers[j], out);
        stranger_bytes(&t.next_strangers[j], out);
    }
    if t.views.is_set() {
        let n = t.n_agents();
        for v in t.views.views[..n].iter().chain(&t.views.next_views[..n]) {
            let k = (v.n_others as usize).min(MAX_OTHERS);
            for x in record_values(&v.me) {
                out.extend_from_slice(&x.to_le_bytes());
            }
            out.extend_from_slice(&(k as u32 | KINDS_FLAG).to_le_bytes());
            for x in v.others[..k].iter().flatten() {
                out.extend_from_slice(&x.to_le_bytes());
            }
        }
    }
}

/// Why bytes are not an encoded transition.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// Fewer bytes than the header or the agents it announces.
    #[error("truncated: {needed} bytes needed, {have} left")]
    Truncated {
        /// Bytes the transition needs.
        needed: usize,
        /// Bytes there are.
        have: usize,
    },
    /// An agent count outside 1..=MAX_AGENTS.
    #[error("{0} agents (expected 1..={MAX_AGENTS})")]
    AgentCount(u32),
    /// More non-learning agents than MAX_STRANGERS.
    #[error("{0} machinery and walkers (expected at most {MAX_STRANGERS})")]
    StrangerCount(u32),
    /// A robot's view holds more agents than MAX_OTHERS.
    #[error("a view of {0} other agents (expected at most {MAX_OTHERS})")]
    ViewCount(u32),
}

/// Decodes the transition at the start of `bytes`; returns it and the bytes it took. The
/// caller validates the values (`SceneTransition::validate`).
pub fn decode(bytes: &[u8]) -> Result<(SceneTransition, usize), DecodeError> {
    let u32_at = |o: usize| u32::from_le_bytes(bytes[o..o + 4].try_into().expect("4 bytes"));
    let u64_at = |o: usize| u64::from_le_bytes(bytes[o..o + 8].try_into().expect("8 bytes"));
    if bytes.len() < META_BYTES {
        return Err(DecodeError::Truncated { needed: META_BYTES, have: bytes.len() });
    }
    let mut t = SceneTransition::default();
    t.meta.actor_id = u32_at(0);
    t.meta.n_agents = u32_at(4);
    t.meta.incarnation = u32_at(8);
    let strangers_word = u32_at(12);
    t.meta.n_strangers = strangers_word & !VIEWS_FLAG;
    t.meta.policy_version = u64_at(16);
    t.meta.seq = u64_at(24);
    let n = t.meta.n_agents as usize;
    if n == 0 || n > MAX_AGENTS {
        return Err(DecodeError::AgentCount(t.meta.n_agents));
    }
    let m = t.meta.n_strangers as usize;
    if m > MAX_STRANGERS {
        return Err(DecodeError::StrangerCount(t.meta.n_strangers));
    }
    let needed = META_BYTES + n * AGENT_BYTES + m * STRANGER_BYTES;
    if bytes.len() < needed {
        return Err(DecodeError::Truncated { needed, have: bytes.len() });
    }
    let f32s = |o: usize, k: usize| -> Vec<f32> { (0..k).map(|j| f32::from_le_bytes(bytes[o + 4 * j..o + 4 * j + 4].try_into().expect("4 bytes"))).collect() };
    for i in 0..n {
        let o = META_BYTES + i * AGENT_BYTES;
        let v = f32s(o, RECORD_F32 + 3);
        t.state[i] = record_from(&v[..RECORD_F32]);
        t.action[i] = [v[RECORD_F32], v[RECORD_F32 + 1]];
        t.reward[i] = v[RECORD_F32 + 2];
        let flags = o + (RECORD_F32 + 3) * 4;
        (t.terminal[i], t.completed[i]) = (bytes[flags], bytes[flags + 1]);
        t.next_state[i] = record_from(&f32s(flags + 2, RECORD_F32));
    }
    for j in 0..m {
        let o = META_BYTES + n * AGENT_BYTES + j * STRANGER_BYTES;
        t.strangers[j] = stranger_from(&bytes[o..o + STRANGER_BYTES / 2]);
        t.next_strangers[j] = stranger_from(&bytes[o + STRANGER_BYTES / 2..o + STRANGER_BYTES]);
    }
    if strangers_word & VIEWS_FLAG == 0 {
        return Ok((t, needed));
    }
    t.views.observed = 1;
    let mut at = needed;
    for k in 0..2 * n {
        let head = VIEW_HEAD_BYTES;
        if bytes.len() < at + head {
            return Err(DecodeError::Truncated { needed: at + head, have: bytes.len() });
        }
        let me = record_from(&f32s(at, RECORD_F32));
        let (count, per_other) = view_count(&bytes[at..at + head])?;
        let len = head + per_other * count;
        if bytes.len() < at + len {
            return Err(DecodeError::Truncated { needed: at + len, have: bytes.len() });
        }
        let view = if k < n { &mut t.views.views[k] } else { &mut t.views.next_views[k - n] };
        view.me = me;
        view.n_others = count as u32;
        let width = per_other / 4;
        let values = f32s(at + head, width * count);
        for (slot, v) in view.others.iter_mut().zip(values.chunks_exact(width)) {
            slot[..width].copy_from_slice(v);
        }
        at += len;
    }
    Ok((t, at))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use yana_shared::rng::Rng;

    /// A transition with every value drawn, for round trips.
    pub(crate) fn random_transition(rng: &mut Rng, seq: u64) -> SceneTransition {
        let mut t = SceneTransition::default();
        let n = 1 + rng.below(MAX_AGENTS);
        (t.meta.actor_id, t.meta.n_agents, t.meta.incarnation, t.meta.policy_version, t.meta.seq) = (rng.below(4) as u32, n as u32, rng.below(3) as u32, rng.below(100) as u64, seq);
        for i in 0..n {
            for r in [&mut t.state[i], &mut t.next_state[i]] {
                r.lidar.iter_mut().for_each(|x| *x = rng.range(0.0, 10.0));
                (r.goal_dist, r.cos_theta, r.sin_theta, r.v_prev, r.omega_prev, r.x, r.y, r.heading) =
                    (rng.range(0.0, 9.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(0.0, 0.5), rng.range(-1.0, 1.0), rng.range(-5.0, 5.0), rng.range(-5.0, 5.0), rng.range(-3.0, 3.0));
            }
            t.action[i] = [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)];
            t.reward[i] = rng.range(-100.0, 100.0);
            (t.terminal[i], t.completed[i]) = (rng.below(2) as u8, rng.below(2) as u8);
        }
        t.meta.n_strangers = rng.below(MAX_STRANGERS + 1) as u32;
        for j in 0..t.n_strangers() {
            for s in [&mut t.strangers[j], &mut t.next_strangers[j]] {
                *s = StrangerRecord { x: rng.range(-5.0, 5.0), y: rng.range(-5.0, 5.0), heading: rng.range(-3.0, 3.0), v: rng.range(0.0, 1.3), omega: rng.range(-1.0, 1.0), kind: 1 + rng.below(2) as u32 };
            }
        }
        t
    }

    /// [`random_transition`] with every robot's views of s and s' drawn too.
    pub(crate) fn random_observed_transition(rng: &mut Rng, seq: u64) -> SceneTransition {
        let mut t = random_transition(rng, seq);
        t.views.observed = 1;
        for i in 0..t.n_agents() {
            for k in 0..2 {
                let me = if k == 0 { t.state[i] } else { t.next_state[i] };
                let v = if k == 0 { &mut t.views.views[i] } else { &mut t.views.next_views[i] };
                v.me = me;
                v.me.lidar.iter_mut().for_each(|x| *x += rng.range(-0.05, 0.05));
                v.n_others = rng.below(MAX_OTHERS + 1) as u32;
                for o in &mut v.others[..v.n_others as usize] {
                    o[..5].iter_mut().for_each(|x| *x = rng.range(-5.0, 5.0));
                    o[5] = rng.below(3) as f32;
                }
            }
        }
        t
    }

    #[test]
    fn observed_views_round_trip_exactly_and_cost_only_their_agents() {
        let mut rng = Rng::new(5);
        let ts: Vec<SceneTransition> = (0..50).map(|s| random_observed_transition(&mut rng, s)).collect();
        let mut bytes = Vec::new();
        ts.iter().for_each(|t| encode(t, &mut bytes));
        let mut at = 0;
        for t in &ts {
            let (d, used) = decode(&bytes[at..]).expect("decode");
            assert_eq!(&d, t, "a view differs after the round trip");
            assert_eq!(used, encoded_len(t));
            at += used;
        }
        assert_eq!(at, bytes.len());
        // Truncated anywhere in the views: an error, not a panic.
        let one = encoded_len(&ts[0]);
        let plain = one - views_len(&ts[0]);
        for cut in [plain, plain + 3, one - 1] {
            assert!(matches!(decode(&bytes[..cut]), Err(DecodeError::Truncated { .. })), "cut at {cut}");
        }
        // A count beyond MAX_OTHERS is refused.
        let mut bad = bytes[..one].to_vec();
        bad[plain + RECORD_F32 * 4..plain + RECORD_F32 * 4 + 4].copy_from_slice(&(MAX_OTHERS as u32 + 1).to_le_bytes());
        assert_eq!(decode(&bad).unwrap_err(), DecodeError::ViewCount(MAX_OTHERS as u32 + 1));
        // A view written before edge kinds (five values an agent, no KINDS_FLAG) reads with
        // every agent a robot.
        let mut t = SceneTransition::default();
        t.meta.n_agents = 1;
        t.views.observed = 1;
        t.views.views[0].n_others = 2;
        t.views.views[0].others[..2].copy_from_slice(&[[1.0, 2.0, 0.5, 0.3, 0.1, 2.0], [-1.0, 0.5, 3.0, 1.2, 0.0, 1.0]]);
        let mut new = Vec::new();
        encode(&t, &mut new);
        let view0 = META_BYTES + AGENT_BYTES;
        let mut old = new[..view0 + RECORD_F32 * 4].to_vec();
        old.extend_from_slice(&2u32.to_le_bytes());
        for o in &t.views.views[0].others[..2] {
            o[..5].iter().for_each(|x| old.extend_from_slice(&x.to_le_bytes()));
        }
        let next_view = &new[new.len() - VIEW_HEAD_BYTES..];
        old.extend_from_slice(&next_view[..RECORD_F32 * 4]);
        old.extend_from_slice(&0u32.to_le_bytes());
        let (d, used) = decode(&old).expect("an old view decodes");
        assert_eq!(used, old.len());
        assert_eq!(d.views.views[0].n_others, 2);
        assert!(d.views.views[0].others().all(|(_, kind)| kind == yana_shared::state::EdgeKind::Robot));
        let values = |v: &EgoView| v.others[..2].iter().map(|o| o[..5].to_vec()).collect::<Vec<_>>();
        assert_eq!(values(&d.views.views[0]), values(&t.views.views[0]));
        assert_eq!(decode(&new).expect("new").0, t, "the kinds round trip");
        // Without views, the bytes are what they were.
        let mut t = ts[0];
        t.views = Default::default();
        assert_eq!(encoded_len(&t), plain);
    }

    #[test]
    fn round_trips_exactly_and_refuses_short_or_foreign_bytes() {
        let mut rng = Rng::new(3);
        let mut bytes = Vec::new();
        let ts: Vec<SceneTransition> = (0..50).map(|s| random_transition(&mut rng, s)).collect();
        ts.iter().for_each(|t| encode(t, &mut bytes));
        let mut at = 0;
        for t in &ts {
            let (d, used) = decode(&bytes[at..]).expect("decode");
            assert_eq!(&d, t);
            assert_eq!(used, encoded_len(t));
            at += used;
        }
        assert_eq!(at, bytes.len());
        let one = encoded_len(&ts[0]);
        for cut in [0, 3, META_BYTES - 1, META_BYTES, one - 1] {
            assert!(matches!(decode(&bytes[..cut]), Err(DecodeError::Truncated { .. })), "cut at {cut}");
        }
        let mut bad = bytes[..one].to_vec();
        bad[4..8].copy_from_slice(&(MAX_AGENTS as u32 + 1).to_le_bytes());
        assert_eq!(decode(&bad).unwrap_err(), DecodeError::AgentCount(MAX_AGENTS as u32 + 1));
        let mut bad = bytes[..one].to_vec();
        bad[12..16].copy_from_slice(&(MAX_STRANGERS as u32 + 1).to_le_bytes());
        assert_eq!(decode(&bad).unwrap_err(), DecodeError::StrangerCount(MAX_STRANGERS as u32 + 1));
    }

    #[test]
    fn bytes_written_before_strangers_existed_read_as_scenes_without_them() {
        let mut t = random_transition(&mut Rng::new(4), 9);
        t.meta.n_strangers = 0;
        (t.strangers, t.next_strangers) = Default::default();
        let mut bytes = Vec::new();
        encode(&t, &mut bytes);
        // The old layout: the same header with a reserved 0 where the count is, then agents.
        assert_eq!(&bytes[12..16], &[0, 0, 0, 0]);
        assert_eq!(bytes.len(), META_BYTES + t.n_agents() * AGENT_BYTES);
        assert_eq!(decode(&bytes).expect("decode").0, t);
    }
}
