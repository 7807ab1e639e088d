//! The contract between yana's processes.
//!
//! Everything more than one process needs lives here, once: the run configuration with the
//! paper's defaults ([`config`]), the per-agent state record of Eq. (2) and the whole-scene
//! transition of Eq. (1) ([`state`]), the ego-frame node and edge features of Eqs. (3)–(6)
//! ([`features`]), and the deterministic random number generator every process seeds from
//! ([`rng`]), the networks ([`model`]) and the run directory's layout ([`run`]). The burn
//! backend operations the networks use live apart, in [`kernels`].

pub mod config;
pub mod csv_file;
pub mod dense;
pub mod exit;
pub mod features;
pub mod flat_weights;
pub mod ipc;
pub mod kernels;
pub mod log;
pub mod model;
pub mod model_info;
pub mod rng;
pub mod run;
pub mod state;

/// Number of lidar values per robot: 20 sectors of 9° over a 180° field of view (Section 4.1).
pub const LIDAR_SECTORS: usize = 20;
/// Node feature width, Eq. (5): 20 lidar values, d, cos θ, sin θ, v_{t−1}, ω_{t−1}.
pub const NODE_DIM: usize = LIDAR_SECTORS + 5;
/// Edge feature width, Eq. (6): v, ω, distance, cos/sin of the bearing, cos/sin of the heading
/// difference.
pub const EDGE_DIM: usize = 7;
/// Edge kinds of the optional one-hot after the paper's 7 values (`td3.edge_types`, not in the
/// paper): robot, machine, walker.
pub const EDGE_KINDS: usize = 3;
/// Values of the optional prediction after the kinds (`td3.edge_prediction`, not in the paper):
/// the other agent's position after each of [`PREDICTION_HORIZONS_S`] at constant velocity, in
/// the ego's frame, (forward, left) each.
pub const EDGE_PREDICTION: usize = 2 * PREDICTION_HORIZONS_S.len();
/// The horizons of the edges' constant-velocity prediction, seconds.
pub const PREDICTION_HORIZONS_S: [f32; 2] = [1.0, 2.0];
/// Width of an edge as [`features::edge_features`] computes it: the paper's [`EDGE_DIM`] values,
/// the [`EDGE_KINDS`] one-hot, then the [`EDGE_PREDICTION`] values. A network reads the first
/// [`EDGE_DIM`], and the kinds and the prediction where its variant has them
/// (`model::NetConfig::edge_columns`).
pub const EDGE_WIDTH: usize = EDGE_DIM + EDGE_KINDS + EDGE_PREDICTION;
/// Action width: linear and angular velocity, both normalised to [−1, 1].
pub const ACTION_DIM: usize = 2;
/// The most robots one scene (and so one transition) can hold: a 12-robot circle. Fixed so
/// that a transition is a plain fixed-size record that shared memory can carry without
/// serialisation (its size grows with the square of this: each robot's view has room for
/// every other agent).
pub const MAX_AGENTS: usize = 12;
/// The most non-learning agents (machinery and walkers) one scene can hold, for the same
/// reason: a crowd of 16 walkers.
pub const MAX_STRANGERS: usize = 16;
