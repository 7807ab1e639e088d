//! The goal-distance curriculum of Section 5.3: goals start close and move out as robots
//! learn to reach them.

use yana_shared::config::CurriculumConfig;

/// Current maximum distance of a new goal from its robot's start.
#[derive(Clone, Debug, PartialEq)]
pub struct Curriculum {
    cfg: CurriculumConfig,
    max_distance: f32,
}

impl Curriculum {
    /// Starts at `cfg.start`.
    pub fn new(cfg: &CurriculumConfig) -> Self {
        Self { cfg: cfg.clone(), max_distance: cfg.start }
    }

    /// Goes on from a given distance (where an earlier incarnation of the actor stood),
    /// clamped into the configured range.
    pub fn resume_at(&mut self, max_distance: f32) {
        self.max_distance = max_distance.clamp(self.cfg.start, self.cfg.end);
    }

    /// The maximum goal distance in metres.
    pub fn max_distance(&self) -> f32 {
        self.max_distance
    }

    /// A robot reached its goal: move the limit out by one increment, up to the end.
    pub fn goal_reached(&mut self) {
        self.max_distance = (self.max_distance + self.cfg.increment).min(self.cfg.end);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grows_by_the_increment_up_to_the_end() {
        let mut c = Curriculum::new(&CurriculumConfig::default());
        assert_eq!(c.max_distance(), 1.5);
        c.goal_reached();
        assert!((c.max_distance() - 1.6).abs() < 1e-6);
        for _ in 0..100 {
            c.goal_reached();
        }
        assert_eq!(c.max_distance(), 4.5);
        c.resume_at(2.35);
        assert_eq!(c.max_distance(), 2.35);
        c.resume_at(9.0);
        assert_eq!(c.max_distance(), 4.5);
        c.resume_at(f32::MIN);
        assert_eq!(c.max_distance(), 1.5);
    }
}
