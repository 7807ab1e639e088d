//! `[observation]`: what a robot's sensors and radio make of the world (not in the paper).
//!
//! The paper's robots observe exactly: an exact lidar, their exact pose, and every other
//! robot's exact pose and last command at every step (Eq. 6 from shared ground truth). Each
//! knob below makes one part of that imperfect; all are off by default, and with all off a
//! scene draws nothing more and every observation is the paper's, bit for bit. The "realistic"
//! value in each field's documentation is the level the robustness study calls realistic
//! (RESULTS.md): a 2D lidar of the RPLIDAR/Hokuyo class, wheel odometry with a localiser, and a
//! Wi-Fi or DDS link between robots.
//!
//! What a robot observes goes to its policy (and ORCA's, when ORCA is evaluated under the same
//! noise); the reward, collisions and goals always come from the true state.

use serde::{Deserialize, Serialize};

/// The most control steps an edge may lag behind the truth (`edge_latency_steps`): the depth
/// of the scene's history of true states.
pub const MAX_EDGE_LATENCY: u32 = 10;

/// Where a robot's edges (the other agents of Eq. 6) come from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EdgeSource {
    /// The paper: every robot shares its pose and last command, and machinery and walkers
    /// are tracked by the infrastructure; each robot knows every other agent (within
    /// `perception_range_m` and `field_of_view_deg`, when set).
    #[default]
    Shared,
    /// No communication: a robot sees another agent only when its own lidar does (within the
    /// lidar's range and 180° field of view, in line of sight: a box or another agent between
    /// them hides it), and estimates its position from the lidar's hits and its velocity and
    /// heading by an α–β tracker over those positions.
    Perceived,
}

/// The noise, delay and loss of a robot's observations and of its actuation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ObservationConfig {
    /// Gaussian noise of each lidar sector's range, σ in metres (clamped to `[0, range]`).
    /// Realistic: 0.02.
    pub lidar_std_m: f32,
    /// Share of lidar sectors that return nothing at a step (read as the range cap), in
    /// `[0, 1]`. Realistic: 0.02.
    pub lidar_dropout: f32,
    /// A constant added to every lidar range, metres (a miscalibrated sensor). Realistic: 0.
    pub lidar_bias_m: f32,
    /// White noise of the robot's own position as its localiser reports it, σ in metres: the
    /// goal's distance and bearing, and the ego side of every edge, come from that position.
    /// Realistic: 0.02.
    pub pose_std_m: f32,
    /// White noise of the robot's own heading, σ in radians. Realistic: 0.02.
    pub heading_std_rad: f32,
    /// White noise of the robot's own last command as odometry reads it back (v in m/s, ω in
    /// rad/s, both with this σ). Realistic: 0.02.
    pub velocity_std: f32,
    /// Where edges come from: `"shared"` (the paper) or `"perceived"`.
    pub edges: EdgeSource,
    /// Noise of another agent's position in an edge, σ in metres. Realistic: 0.1.
    pub edge_position_std_m: f32,
    /// Noise of another agent's heading in an edge, σ in radians. Realistic: 0.1.
    pub edge_heading_std_rad: f32,
    /// Noise of another agent's velocities in an edge (v in m/s, ω in rad/s, both with this
    /// σ). Realistic: 0.05.
    pub edge_velocity_std: f32,
    /// How many control steps old the other agents' states are when a robot uses them
    /// (0..=`MAX_EDGE_LATENCY`; 2 = 0.2 s at the paper's dt). Realistic: 2.
    pub edge_latency_steps: u32,
    /// Probability that an update of another agent is missing at a step, in `[0, 1]`: the robot
    /// then uses its last estimate moved on at its last velocity and turn rate, as a tracker
    /// would; an agent not heard of for `track_timeout_steps` is dropped. Realistic: 0.1.
    pub edge_loss: f32,
    /// Steps an agent stays an edge after its last update (missing updates, out of sight).
    pub track_timeout_steps: u32,
    /// Beyond this distance, metres, another agent is not an edge; unset: any distance.
    pub perception_range_m: Option<f32>,
    /// Field of view for edges, degrees, centred on the heading: another agent outside it is
    /// not an edge. 360: all around (shared states); perceived edges are also limited to the
    /// lidar's 180°.
    pub field_of_view_deg: f32,
    /// Noise of the executed command, as a gain: `v · (1 + σ·n₁)`, `ω · (1 + σ·n₂)`, σ
    /// dimensionless (clamped to the robot's limits). Realistic: 0.05.
    pub actuation_gain_std: f32,
    /// Additive noise of the executed command (v in m/s, ω in rad/s, both with this σ).
    /// Realistic: 0.01.
    pub actuation_std: f32,
    /// Control steps between a command and its execution, 0 or 1: with 1, a robot executes
    /// the command of the step before. Realistic: 0 (the paper's ROS pipeline also acted at once).
    pub control_delay_steps: u32,
    /// Domain randomisation for training: at each episode every level above (each σ, the
    /// bias, the dropout and loss shares, the edge latency, rounded) is scaled by a factor
    /// drawn uniformly in `[lo, hi]` (shares capped at 1, the latency at `MAX_EDGE_LATENCY`);
    /// the ranges, field of view, edge source and delays stay as written. `[1, 1]`: the levels
    /// as written, nothing drawn. The noise-trained recipe uses `[0, 2.5]` around the
    /// realistic level: from exact to 2.5 times realistic (edge σ 0.25 m, latency 5 steps,
    /// 25 % loss).
    pub level_range: [f32; 2],
}

impl Default for ObservationConfig {
    fn default() -> Self {
        Self {
            lidar_std_m: 0.0,
            lidar_dropout: 0.0,
            lidar_bias_m: 0.0,
            pose_std_m: 0.0,
            heading_std_rad: 0.0,
            velocity_std: 0.0,
            edges: EdgeSource::Shared,
            edge_position_std_m: 0.0,
            edge_heading_std_rad: 0.0,
            edge_velocity_std: 0.0,
            edge_latency_steps: 0,
            edge_loss: 0.0,
            track_timeout_steps: 10,
            perception_range_m: None,
            field_of_view_deg: 360.0,
            actuation_gain_std: 0.0,
            actuation_std: 0.0,
            control_delay_steps: 0,
            level_range: [1.0, 1.0],
        }
    }
}

impl ObservationConfig {
    /// The level the robustness study calls realistic (each field's documentation).
    pub fn realistic() -> Self {
        Self {
            lidar_std_m: 0.02,
            lidar_dropout: 0.02,
            pose_std_m: 0.02,
            heading_std_rad: 0.02,
            velocity_std: 0.02,
            edge_position_std_m: 0.1,
            edge_heading_std_rad: 0.1,
            edge_velocity_std: 0.05,
            edge_latency_steps: 2,
            edge_loss: 0.1,
            actuation_gain_std: 0.05,
            actuation_std: 0.01,
            ..Self::default()
        }
    }

    /// Whether the robots observe exactly what the paper's do (nothing to draw, no history).
    pub fn is_exact(&self) -> bool {
        self.observes_exactly() && self.actuates_exactly()
    }

    /// Whether observations are the paper's (the actuation may still be noisy).
    pub fn observes_exactly(&self) -> bool {
        let zero = [
            self.lidar_std_m,
            self.lidar_dropout,
            self.lidar_bias_m,
            self.pose_std_m,
            self.heading_std_rad,
            self.velocity_std,
            self.edge_position_std_m,
            self.edge_heading_std_rad,
            self.edge_velocity_std,
            self.edge_loss,
        ];
        zero.iter().all(|&v| v == 0.0)
            && self.edges == EdgeSource::Shared
            && self.edge_latency_steps == 0
            && self.perception_range_m.is_none()
            && self.field_of_view_deg >= 360.0
    }

    /// Whether an episode's levels are drawn ([`Self::level_range`] is a range).
    pub fn randomises(&self) -> bool {
        self.level_range[0] != self.level_range[1]
    }

    /// These levels scaled by `factor` (see [`Self::level_range`]); the range itself is kept.
    pub fn scaled(&self, factor: f32) -> Self {
        let f = factor.max(0.0);
        let share = |p: f32| (p * f).min(1.0);
        Self {
            lidar_std_m: self.lidar_std_m * f,
            lidar_dropout: share(self.lidar_dropout),
            lidar_bias_m: self.lidar_bias_m * f,
            pose_std_m: self.pose_std_m * f,
            heading_std_rad: self.heading_std_rad * f,
            velocity_std: self.velocity_std * f,
            edge_position_std_m: self.edge_position_std_m * f,
            edge_heading_std_rad: self.edge_heading_std_rad * f,
            edge_velocity_std: self.edge_velocity_std * f,
            edge_latency_steps: ((self.edge_latency_steps as f32 * f).round() as u32).min(MAX_EDGE_LATENCY),
            edge_loss: share(self.edge_loss),
            actuation_gain_std: self.actuation_gain_std * f,
            actuation_std: self.actuation_std * f,
            ..*self
        }
    }

    /// Whether commands are executed exactly and at once.
    pub fn actuates_exactly(&self) -> bool {
        self.actuation_gain_std == 0.0 && self.actuation_std == 0.0 && self.control_delay_steps == 0
    }

    /// The first field out of its range, as `(field, problem)`.
    pub fn problem(&self) -> Option<(&'static str, String)> {
        let non_negative = [
            ("observation.lidar_std_m", self.lidar_std_m),
            ("observation.pose_std_m", self.pose_std_m),
            ("observation.heading_std_rad", self.heading_std_rad),
            ("observation.velocity_std", self.velocity_std),
            ("observation.edge_position_std_m", self.edge_position_std_m),
            ("observation.edge_heading_std_rad", self.edge_heading_std_rad),
            ("observation.edge_velocity_std", self.edge_velocity_std),
            ("observation.actuation_gain_std", self.actuation_gain_std),
            ("observation.actuation_std", self.actuation_std),
        ];
        for (field, v) in non_negative {
            if !(v >= 0.0) {
                return Some((field, format!("is a standard deviation and must be ≥ 0, got {v}")));
            }
        }
        for (field, v) in [("observation.lidar_dropout", self.lidar_dropout), ("observation.edge_loss", self.edge_loss)] {
            if !(0.0..=1.0).contains(&v) {
                return Some((field, format!("is a probability and must be in [0, 1], got {v}")));
            }
        }
        if self.edge_latency_steps > MAX_EDGE_LATENCY {
            return Some(("observation.edge_latency_steps", format!("must be at most {MAX_EDGE_LATENCY} (the scene's history of states), got {}", self.edge_latency_steps)));
        }
        if self.track_timeout_steps == 0 {
            return Some(("observation.track_timeout_steps", "must be at least 1".into()));
        }
        if let Some(r) = self.perception_range_m
            && !(r > 0.0)
        {
            return Some(("observation.perception_range_m", format!("must be a positive distance, got {r}")));
        }
        if !(self.field_of_view_deg > 0.0 && self.field_of_view_deg <= 360.0) {
            return Some(("observation.field_of_view_deg", format!("must be in (0, 360], got {}", self.field_of_view_deg)));
        }
        if self.control_delay_steps > 1 {
            return Some(("observation.control_delay_steps", format!("must be 0 or 1, got {}", self.control_delay_steps)));
        }
        let [lo, hi] = self.level_range;
        if !(lo >= 0.0 && lo <= hi && hi.is_finite()) {
            return Some(("observation.level_range", format!("must be [lo, hi] with 0 ≤ lo ≤ hi, got [{lo}, {hi}]")));
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_is_exact_and_the_realistic_level_is_not_and_both_are_valid() {
        assert!(ObservationConfig::default().is_exact());
        assert_eq!(ObservationConfig::default().problem(), None);
        let r = ObservationConfig::realistic();
        assert!(!r.observes_exactly() && !r.actuates_exactly());
        assert_eq!(r.problem(), None);
        assert!(!ObservationConfig { edges: EdgeSource::Perceived, ..Default::default() }.is_exact());
        assert!(!ObservationConfig { perception_range_m: Some(4.0), ..Default::default() }.is_exact());
    }

    #[test]
    fn bad_values_name_their_field() {
        let field = |c: ObservationConfig| c.problem().map(|(f, _)| f);
        assert_eq!(field(ObservationConfig { lidar_std_m: -0.1, ..Default::default() }), Some("observation.lidar_std_m"));
        assert_eq!(field(ObservationConfig { edge_loss: 1.5, ..Default::default() }), Some("observation.edge_loss"));
        assert_eq!(field(ObservationConfig { lidar_dropout: -0.01, ..Default::default() }), Some("observation.lidar_dropout"));
        assert_eq!(field(ObservationConfig { edge_latency_steps: MAX_EDGE_LATENCY + 1, ..Default::default() }), Some("observation.edge_latency_steps"));
        assert_eq!(field(ObservationConfig { perception_range_m: Some(0.0), ..Default::default() }), Some("observation.perception_range_m"));
        assert_eq!(field(ObservationConfig { field_of_view_deg: 400.0, ..Default::default() }), Some("observation.field_of_view_deg"));
        assert_eq!(field(ObservationConfig { control_delay_steps: 2, ..Default::default() }), Some("observation.control_delay_steps"));
        assert_eq!(field(ObservationConfig { level_range: [1.0, 0.5], ..Default::default() }), Some("observation.level_range"));
        assert_eq!(field(ObservationConfig { level_range: [-0.5, 1.0], ..Default::default() }), Some("observation.level_range"));
    }

    #[test]
    fn scaling_moves_every_level_and_nothing_else() {
        let r = ObservationConfig { perception_range_m: Some(5.0), field_of_view_deg: 270.0, level_range: [0.0, 2.5], ..ObservationConfig::realistic() };
        let twice = r.scaled(2.0);
        assert_eq!((twice.edge_position_std_m, twice.edge_latency_steps, twice.edge_loss, twice.lidar_dropout), (0.2, 4, 0.2, 0.04));
        assert_eq!((twice.perception_range_m, twice.field_of_view_deg, twice.edges, twice.level_range), (Some(5.0), 270.0, r.edges, r.level_range));
        let zero = ObservationConfig::realistic().scaled(0.0);
        assert!(zero.observes_exactly() && zero.actuates_exactly(), "a zero factor of the realistic level is the paper's world");
        assert!(!r.scaled(0.0).observes_exactly(), "the range and field of view are not levels");
        assert_eq!(r.scaled(20.0).edge_loss, 1.0);
        assert_eq!(r.scaled(20.0).edge_latency_steps, MAX_EDGE_LATENCY);
        assert_eq!(r.scaled(1.0), r);
        assert!(r.randomises() && !ObservationConfig::realistic().randomises());
    }
}
