//! Ego-frame features, Eqs. (3)–(6): one function for the actor at run time and for the
//! learner on replayed transitions, so the two can never disagree.
//!
//! No scaling is applied: lidar and distances stay in metres, velocities in m/s and rad/s,
//! angles as cosine/sine pairs, as in the authors' TD3 code. The node features are the first
//! 25 values of the stored record; the edge features are computed from the ego's and the other
//! agent's stored pose and last velocities, and depend only on their relative pose, so they
//! are invariant to any rotation and translation of the whole scene.
//!
//! Each edge is computed [`EDGE_WIDTH`] values wide: the paper's 7, then a one-hot of what
//! the other agent is (robot, machine, walker; not in the paper), then where it will be at
//! constant velocity after each of [`PREDICTION_HORIZONS_S`] (not in the paper). A network
//! reads the paper's 7, with `td3.edge_types` the kinds and with `td3.edge_prediction` the
//! prediction too (`model::NetConfig::edge_columns`; `model::ObsBatch::push` copies those).

use crate::state::{AgentRecord, EdgeKind, EgoView, StrangerRecord};
use crate::{EDGE_DIM, EDGE_KINDS, EDGE_WIDTH, LIDAR_SECTORS, NODE_DIM, PREDICTION_HORIZONS_S};

/// One edge's values: Eq. (6)'s 7, the kinds one-hot, the constant-velocity prediction.
pub type Edge = [f32; EDGE_WIDTH];

/// Node features N, Eq. (5): `(l, d, cos θ, sin θ, v_{t−1}, ω_{t−1})`.
pub fn node_features(rec: &AgentRecord) -> [f32; NODE_DIM] {
    let mut n = [0.0; NODE_DIM];
    n[..LIDAR_SECTORS].copy_from_slice(&rec.lidar);
    n[LIDAR_SECTORS] = rec.goal_dist;
    n[LIDAR_SECTORS + 1] = rec.cos_theta;
    n[LIDAR_SECTORS + 2] = rec.sin_theta;
    n[LIDAR_SECTORS + 3] = rec.v_prev;
    n[LIDAR_SECTORS + 4] = rec.omega_prev;
    n
}

/// cos and sin of the angle from the unit heading `(hx, hy)` to the vector `(tx, ty)`,
/// Eqs. (3)–(4). A zero-length target gives (1, 0): straight ahead.
pub fn relative_bearing(hx: f32, hy: f32, tx: f32, ty: f32) -> (f32, f32) {
    let norm = (tx * tx + ty * ty).sqrt();
    if norm < 1e-6 {
        return (1.0, 0.0);
    }
    ((hx * tx + hy * ty) / norm, (hx * ty - hy * tx) / norm)
}

/// `rec`'s goal features (distance and bearing, Eqs. 3–4) toward `target`, from its pose: the
/// simulator's toward the goal, or a global path's waypoint as the policy's goal.
pub fn retarget(rec: &mut AgentRecord, target: [f32; 2]) {
    let (dx, dy) = (target[0] - rec.x, target[1] - rec.y);
    let (s, c) = rec.heading.sin_cos();
    (rec.cos_theta, rec.sin_theta) = relative_bearing(c, s, dx, dy);
    rec.goal_dist = (dx * dx + dy * dy).sqrt();
}

/// Edge features E_i, Eq. (6), of agent `other` (a `kind`) seen from `ego`:
/// `(v_i, ω_i, d_i, cos θ_o, sin θ_o, cos θ_α, sin θ_α)` where θ_o is the bearing of the other
/// agent from the ego's heading and θ_α the other's heading minus the ego's; then 1 at
/// `7 + kind` and 0 at the other two kinds; then, for each horizon h of
/// [`PREDICTION_HORIZONS_S`], the other's position after h seconds at its present velocity
/// (straight on along its heading at `v_i`: CrowdNav++'s constant-velocity prediction), in the
/// ego's present frame: `d_i (cos θ_o, sin θ_o) + h v_i (cos θ_α, sin θ_α)`, metres forward and
/// to the left.
pub fn edge_features(ego: &AgentRecord, other: &AgentRecord, kind: EdgeKind) -> Edge {
    let (hs, hc) = ego.heading.sin_cos();
    let (dx, dy) = (other.x - ego.x, other.y - ego.y);
    let dist = (dx * dx + dy * dy).sqrt();
    let (cos_o, sin_o) = relative_bearing(hc, hs, dx, dy);
    let (os, oc) = other.heading.sin_cos();
    let cos_a = hc * oc + hs * os;
    let sin_a = hc * os - hs * oc;
    let mut e = [0.0; EDGE_WIDTH];
    e[..EDGE_DIM].copy_from_slice(&[other.v_prev, other.omega_prev, dist, cos_o, sin_o, cos_a, sin_a]);
    e[EDGE_DIM + kind as usize] = 1.0;
    for (i, h) in PREDICTION_HORIZONS_S.iter().enumerate() {
        let at = EDGE_DIM + EDGE_KINDS + 2 * i;
        e[at] = dist * cos_o + h * other.v_prev * cos_a;
        e[at + 1] = dist * sin_o + h * other.v_prev * sin_a;
    }
    e
}

/// The edges of agent `ego` of a scene: one per other robot, in scene order, then one per
/// non-learning agent ([`StrangerRecord`], its measured velocity in the place of a robot's
/// last command), written into `edges` (which is cleared first).
pub fn edges_of(scene: &[AgentRecord], strangers: &[StrangerRecord], ego: usize, edges: &mut Vec<Edge>) {
    edges.clear();
    let me = &scene[ego];
    edges.extend(scene.iter().enumerate().filter(|&(i, _)| i != ego).map(|(_, other)| edge_features(me, other, EdgeKind::Robot)));
    edges.extend(strangers.iter().map(|s| edge_features(me, &s.as_agent(), s.edge_kind())));
}

/// The node features of a robot's observed view, and its edges (one per agent it believed
/// in, in the view's order) in `edges`: the actor's input when it acts on what it observes,
/// and the learner's when it trains the actor on the same view.
pub fn view_sample(view: &EgoView, edges: &mut Vec<Edge>) -> [f32; NODE_DIM] {
    edges.clear();
    edges.extend(view.others().map(|(o, kind)| edge_features(&view.me, &o, kind)));
    node_features(&view.me)
}

/// The ego sample of agent `ego` in a scene: its node features, and its edges ([`edges_of`])
/// in `edges`.
pub fn ego_sample(
    scene: &[AgentRecord],
    strangers: &[StrangerRecord],
    ego: usize,
    edges: &mut Vec<Edge>,
) -> [f32; NODE_DIM] {
    edges_of(scene, strangers, ego, edges);
    node_features(&scene[ego])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn random_record(rng: &mut Rng) -> AgentRecord {
        let mut r = AgentRecord::default();
        for l in &mut r.lidar {
            *l = rng.range(0.0, 10.0);
        }
        r.goal_dist = rng.range(0.0, 5.0);
        let th = rng.range(-3.1, 3.1);
        r.cos_theta = th.cos();
        r.sin_theta = th.sin();
        r.v_prev = rng.range(0.0, 0.5);
        r.omega_prev = rng.range(-1.0, 1.0);
        r.x = rng.range(-5.0, 5.0);
        r.y = rng.range(-5.0, 5.0);
        r.heading = rng.range(-3.1, 3.1);
        r
    }

    /// Rotates by `phi` about the origin, then translates by (tx, ty).
    fn transform(r: &AgentRecord, phi: f32, tx: f32, ty: f32) -> AgentRecord {
        let (s, c) = phi.sin_cos();
        AgentRecord {
            x: c * r.x - s * r.y + tx,
            y: s * r.x + c * r.y + ty,
            heading: r.heading + phi,
            ..*r
        }
    }

    #[test]
    fn node_features_are_the_first_25_record_values_in_order() {
        let r = random_record(&mut Rng::new(1));
        let n = node_features(&r);
        assert_eq!(&n[..20], &r.lidar);
        assert_eq!(n[20..], [r.goal_dist, r.cos_theta, r.sin_theta, r.v_prev, r.omega_prev]);
    }

    #[test]
    fn edge_of_an_agent_ahead_and_to_the_left() {
        let ego = AgentRecord { x: 1.0, y: 1.0, heading: std::f32::consts::FRAC_PI_2, ..Default::default() };
        // Other at (0, 1): 1 m to the ego's left... the ego faces +y, so -x is its left.
        let other = AgentRecord { x: 0.0, y: 1.0, heading: std::f32::consts::PI, v_prev: 0.3, omega_prev: -0.2, ..Default::default() };
        let e = edge_features(&ego, &other, EdgeKind::Robot);
        let want = [0.3, -0.2, 1.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 0.0];
        for (a, b) in e.iter().zip(want) {
            assert!((a - b).abs() < 1e-6, "{e:?}");
        }
    }

    #[test]
    fn features_are_invariant_to_rotating_and_translating_the_scene() {
        let mut rng = Rng::new(3);
        let mut e1 = Vec::new();
        let mut e2 = Vec::new();
        for _ in 0..200 {
            let n = 2 + rng.below(6);
            let scene: Vec<_> = (0..n).map(|_| random_record(&mut rng)).collect();
            let (phi, tx, ty) = (rng.range(-6.0, 6.0), rng.range(-20.0, 20.0), rng.range(-20.0, 20.0));
            let moved: Vec<_> = scene.iter().map(|r| transform(r, phi, tx, ty)).collect();
            for ego in 0..n {
                let n1 = ego_sample(&scene, &[], ego, &mut e1);
                let n2 = ego_sample(&moved, &[], ego, &mut e2);
                assert_eq!(n1, n2);
                for (a, b) in e1.iter().flatten().zip(e2.iter().flatten()) {
                    assert!((a - b).abs() < 1e-4, "ego {ego}: {a} vs {b}");
                }
            }
        }
    }

    #[test]
    fn permuting_the_others_permutes_the_edges_and_nothing_else() {
        let mut rng = Rng::new(5);
        let scene: Vec<_> = (0..5).map(|_| random_record(&mut rng)).collect();
        let perm = [0usize, 3, 1, 4, 2]; // ego 0 stays first
        let permuted: Vec<_> = perm.iter().map(|&i| scene[i]).collect();
        let (mut e1, mut e2) = (Vec::new(), Vec::new());
        let n1 = ego_sample(&scene, &[], 0, &mut e1);
        let n2 = ego_sample(&permuted, &[], 0, &mut e2);
        assert_eq!(n1, n2);
        // Edge k of the permuted scene is the edge of agent perm[k + 1] of the original.
        for (k, e) in e2.iter().enumerate() {
            assert_eq!(*e, e1[perm[k + 1] - 1]);
        }
    }

    #[test]
    fn strangers_are_edges_after_the_robots_and_move_with_the_scene() {
        let mut rng = Rng::new(11);
        let scene: Vec<_> = (0..3).map(|_| random_record(&mut rng)).collect();
        let walker = |r: &AgentRecord| StrangerRecord { x: r.x, y: r.y, heading: r.heading, v: 1.1, omega: -0.3, kind: crate::state::StrangerKind::Walker as u32 };
        let others: Vec<StrangerRecord> = (0..2).map(|_| walker(&random_record(&mut rng))).collect();
        let mut e = Vec::new();
        ego_sample(&scene, &others, 1, &mut e);
        assert_eq!(e.len(), 2 + 2, "two robots, then two strangers");
        assert_eq!(e[2], edge_features(&scene[1], &others[0].as_agent(), EdgeKind::Walker));
        assert_eq!((e[3][0], e[3][1]), (1.1, -0.3), "the measured speed and turn rate in the place of the last command");
        assert_eq!([&e[0][EDGE_DIM..EDGE_DIM + EDGE_KINDS], &e[2][EDGE_DIM..EDGE_DIM + EDGE_KINDS]], [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]], "a robot's one-hot, a walker's");
        let machine = StrangerRecord { kind: crate::state::StrangerKind::Machinery as u32, ..others[0] };
        ego_sample(&scene, &[machine], 1, &mut e);
        assert_eq!(e[2][EDGE_DIM..EDGE_DIM + EDGE_KINDS], [0.0, 1.0, 0.0], "a machine's");
        assert_eq!(e[2][..EDGE_DIM], edge_features(&scene[1], &others[0].as_agent(), EdgeKind::Walker)[..EDGE_DIM], "the paper's 7 values do not depend on the kind");
        // A view says what each agent is: its edges carry the same one-hot.
        let mut view = EgoView { me: scene[1], ..EgoView::default() };
        view.set_others([(&scene[0], EdgeKind::Robot), (&others[0].as_agent(), EdgeKind::Walker), (&machine.as_agent(), EdgeKind::Machinery)]);
        let mut from_view = Vec::new();
        view_sample(&view, &mut from_view);
        assert_eq!(from_view.iter().map(|e| e[EDGE_DIM..EDGE_DIM + EDGE_KINDS].to_vec()).collect::<Vec<_>>(), vec![vec![1.0, 0.0, 0.0], vec![0.0, 0.0, 1.0], vec![0.0, 1.0, 0.0]]);
        ego_sample(&scene, &others, 1, &mut e);
        // Moving the whole scene, strangers included, changes none of the edges.
        let (phi, tx, ty) = (1.3, -4.0, 2.5);
        let moved: Vec<_> = scene.iter().map(|r| transform(r, phi, tx, ty)).collect();
        let moved_others: Vec<_> = others.iter().map(|s| walker(&transform(&s.as_agent(), phi, tx, ty))).collect();
        let mut e2 = Vec::new();
        ego_sample(&moved, &moved_others, 1, &mut e2);
        for (a, b) in e.iter().flatten().zip(e2.iter().flatten()) {
            assert!((a - b).abs() < 1e-4, "{a} vs {b}");
        }
    }

    #[test]
    fn the_prediction_is_where_the_other_will_be_at_constant_velocity_in_the_egos_frame() {
        // The ego at (1, 1) facing +y; a walker 2 m ahead of it at (1, 3) walking at 1 m/s
        // toward -x, i.e. to the ego's left: after 1 s it is 1 m to the left of straight
        // ahead, after 2 s 2 m.
        let ego = AgentRecord { x: 1.0, y: 1.0, heading: std::f32::consts::FRAC_PI_2, ..AgentRecord::default() };
        let walker = AgentRecord { x: 1.0, y: 3.0, heading: std::f32::consts::PI, v_prev: 1.0, ..AgentRecord::default() };
        let e = edge_features(&ego, &walker, EdgeKind::Walker);
        let p = &e[EDGE_DIM + EDGE_KINDS..];
        for (got, want) in p.iter().zip([2.0, 1.0, 2.0, 2.0]) {
            assert!((got - want).abs() < 1e-5, "{p:?}");
        }
        // Standing still, it stays where it is: its present position forward and left.
        let still = AgentRecord { v_prev: 0.0, omega_prev: 0.7, ..walker };
        let e = edge_features(&ego, &still, EdgeKind::Walker);
        for (got, want) in e[EDGE_DIM + EDGE_KINDS..].iter().zip([2.0, 0.0, 2.0, 0.0]) {
            assert!((got - want).abs() < 1e-5, "{e:?}");
        }
    }

    #[test]
    fn an_agent_alone_has_no_edges() {
        let scene = [random_record(&mut Rng::new(9))];
        let mut e = vec![[1.0; EDGE_WIDTH]];
        ego_sample(&scene, &[], 0, &mut e);
        assert!(e.is_empty());
    }
}
