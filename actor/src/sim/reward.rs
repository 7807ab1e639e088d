//! The reward of Eqs. (8)–(10), and the terms beyond the paper a recipe may add (discomfort,
//! a time penalty), each off by default.

use yana_shared::config::RewardConfig;

/// What a step did for one robot, in the priority order of Eq. (8).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepEvent {
    /// d_t < η_δ: the goal was reached (checked first).
    Goal,
    /// l_min < η_c, or the robot's disc overlaps a wall, an obstacle or another robot.
    Collision,
    /// Neither: the immediate reward applies.
    Moving,
}

/// r_l of Eq. (10): how far the closest obstacle is inside the band η_c + η_l.
pub fn closeness(cfg: &RewardConfig, lidar_min: f32) -> f32 {
    let band = cfg.eta_l + cfg.eta_c;
    if lidar_min < band { band - lidar_min } else { 0.0 }
}

/// The discomfort term for a moving robot whose disc is `walker_gap` metres from the nearest
/// walker's (not in the paper; 0 when `discomfort_m` is 0 or no walker is that close).
pub fn discomfort(cfg: &RewardConfig, walker_gap: f32) -> f32 {
    if cfg.discomfort_m > 0.0 && walker_gap < cfg.discomfort_m { -cfg.discomfort_penalty * (cfg.discomfort_m - walker_gap.max(0.0)) } else { 0.0 }
}

/// The intrusion term for a moving robot whose disc first overlaps a stranger's predicted
/// footprint at horizon `first_horizon` (an index into `yana_shared::PREDICTION_HORIZONS_S`;
/// `None`: at none): `−intrusion_penalty / 2^(k+1)`, CrowdNav++'s `r_c / 2^k` with k from 1
/// (not in the paper; 0 when `intrusion_penalty` is 0).
pub fn intrusion(cfg: &RewardConfig, first_horizon: Option<usize>) -> f32 {
    match first_horizon {
        Some(k) if cfg.intrusion_penalty > 0.0 => -cfg.intrusion_penalty / (1u32 << (k + 1).min(31)) as f32,
        _ => 0.0,
    }
}

/// r(s_t, a_t) of Eq. (8), with the immediate reward of Eq. (9) for executed command (v, ω).
pub fn reward(cfg: &RewardConfig, event: StepEvent, v: f32, omega: f32, lidar_min: f32) -> f32 {
    match event {
        StepEvent::Goal => cfg.goal,
        StepEvent::Collision => cfg.collision,
        StepEvent::Moving => {
            cfg.beta_v * v - cfg.beta_omega * omega.abs() - cfg.beta_l * closeness(cfg, lidar_min) - cfg.step_penalty
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_branch_of_eqs_8_to_10() {
        let c = RewardConfig::default();
        assert_eq!(reward(&c, StepEvent::Goal, 0.5, 1.0, 0.1), 100.0);
        assert_eq!(reward(&c, StepEvent::Collision, 0.5, 1.0, 5.0), -100.0);
        // Far from everything: r_l = 0, r = 1·0.4 − 0.5·|−0.6|.
        assert!((reward(&c, StepEvent::Moving, 0.4, -0.6, 3.0) - 0.1).abs() < 1e-6);
        // Inside the band: l_min = 0.85 < 1.35, r_l = 0.5, r = 0.5 − 0 − 0.5·0.5.
        assert!((closeness(&c, 0.85) - 0.5).abs() < 1e-6);
        assert!((reward(&c, StepEvent::Moving, 0.5, 0.0, 0.85) - 0.25).abs() < 1e-6);
        // At the band's edge the penalty is zero.
        assert_eq!(closeness(&c, 1.35), 0.0);
        // The time penalty (off by default) costs every moving step, standing still included,
        // and nothing at the goal or a collision.
        let t = RewardConfig { step_penalty: 0.2, ..c };
        assert!((reward(&t, StepEvent::Moving, 0.0, 0.0, 3.0) + 0.2).abs() < 1e-6);
        assert!((reward(&t, StepEvent::Moving, 0.4, -0.6, 3.0) - (0.1 - 0.2)).abs() < 1e-6);
        assert_eq!(reward(&t, StepEvent::Goal, 0.0, 0.0, 3.0), 100.0);
        assert_eq!(reward(&t, StepEvent::Collision, 0.0, 0.0, 3.0), -100.0);
    }

    #[test]
    fn the_intrusion_term_is_off_by_default_and_halves_with_each_horizon() {
        let off = RewardConfig::default();
        assert_eq!(intrusion(&off, Some(0)), 0.0);
        let c = RewardConfig { intrusion_penalty: 8.0, ..off };
        assert_eq!((intrusion(&c, Some(0)), intrusion(&c, Some(1)), intrusion(&c, None)), (-4.0, -2.0, 0.0));
    }

    #[test]
    fn the_discomfort_term_is_off_by_default_and_grows_inside_its_distance() {
        let off = RewardConfig::default();
        assert_eq!(discomfort(&off, 0.01), 0.0);
        let c = RewardConfig { discomfort_m: 0.3, discomfort_penalty: 2.0, ..off };
        assert_eq!(discomfort(&c, 0.5), 0.0);
        assert!((discomfort(&c, 0.1) + 0.4).abs() < 1e-6, "2 per metre, 0.2 m inside");
        assert!((discomfort(&c, -0.1) + 0.6).abs() < 1e-6, "an overlap counts as touching");
        assert_eq!(discomfort(&c, f32::INFINITY), 0.0, "no walker");
    }
}
