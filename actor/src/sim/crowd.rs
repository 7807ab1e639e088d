//! CrowdNav's episodes in yana's room (issue #42): robots evenly spaced on a circle of
//! [`CROWD_RADIUS_M`] (the first at the bottom, as CrowdNav's robot), each bound for the point
//! opposite; walkers, every other one blind to the robots (CrowdNav's invisible robot), at
//! random on the same circle going to its opposite point ([`Crossing::Circle`]), or on one side
//! of a [`CROWD_SQUARE_M`] square going to a random point on the other ([`Crossing::Square`]),
//! back and forth, at 0.8–1.0 m/s; an empty room (CrowdNav has no obstacles). The crowd suite
//! (`launcher eval --suite crowd`) draws its test and validation episodes with
//! [`crowd_layout`] from random domains of their own; training draws a share of its episodes
//! with it from the scene's generator (`strangers.crowd_episodes`).

use super::layout::{Layout, Spawn};
use super::robot::{Pose, wrap_angle};
use super::walkers::WalkerSpec;
use yana_shared::rng::Rng;

/// The circle the robots (and, circle crossing, the walkers) start on, metres (CrowdNav's 4 m).
pub const CROWD_RADIUS_M: f32 = 4.0;
/// The square of square crossing, metres (CrowdNav's 10 m, less our room's margin).
pub const CROWD_SQUARE_M: f32 = 8.0;

/// How the walkers of a crowd episode cross.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Crossing {
    /// From a random point of the circle to the opposite one.
    Circle,
    /// From one side of the square to a random point on the other.
    Square,
}

/// A crowd episode: `k` robots on the circle, `n_walkers` walkers crossing as `crossing`
/// says, in an empty room of `room_size`, drawn from `rng`.
pub fn crowd_layout(room_size: f32, k: usize, n_walkers: usize, crossing: Crossing, rng: &mut Rng) -> Layout {
    let r = CROWD_RADIUS_M;
    let robots: Vec<Spawn> = (0..k)
        .map(|j| {
            let a = -std::f32::consts::FRAC_PI_2 + j as f32 * std::f32::consts::TAU / k as f32;
            let (s, c) = a.sin_cos();
            Spawn { start: Pose { x: r * c, y: r * s, heading: wrap_angle(a + std::f32::consts::PI) }, goal: [-r * c, -r * s].into() }
        })
        .collect();
    let radius = 0.25;
    // Starts and goals apart from the robots' and each other's (a disc, a robot and room).
    let clear = 2.0 * radius + 0.3;
    let mut taken: Vec<[f32; 2]> = robots.iter().flat_map(|s| [[s.start.x, s.start.y], [s.goal.x, s.goal.y]]).collect();
    let mut walkers = Vec::with_capacity(n_walkers);
    for i in 0..n_walkers {
        let mut pick = || -> ([f32; 2], [f32; 2]) {
            match crossing {
                Crossing::Circle => {
                    let a = rng.range(0.0, std::f32::consts::TAU);
                    let (nx, ny) = (rng.range(-0.5, 0.5), rng.range(-0.5, 0.5));
                    let p = [r * a.cos() + nx, r * a.sin() + ny];
                    (p, [-p[0], -p[1]])
                }
                Crossing::Square => {
                    let w = CROWD_SQUARE_M / 2.0;
                    let side = if rng.range(0.0, 1.0) < 0.5 { -1.0 } else { 1.0 };
                    let p = [side * rng.range(0.0, w), rng.range(-w, w)];
                    (p, [-side * rng.range(0.0, w), rng.range(-w, w)])
                }
            }
        };
        // Redraw until both ends are clear (a crowd of 16 fits: the circle holds 30).
        let mut ends = pick();
        for _ in 0..200 {
            if taken.iter().all(|q| (q[0] - ends.0[0]).hypot(q[1] - ends.0[1]) > clear && (q[0] - ends.1[0]).hypot(q[1] - ends.1[1]) > clear) {
                break;
            }
            ends = pick();
        }
        taken.extend([ends.0, ends.1]);
        let speed = rng.range(0.8, 1.0);
        walkers.push(WalkerSpec { start: ends.0, goals: vec![ends.1, ends.0], speed, sees_robots: i % 2 == 0, radius });
    }
    Layout { room_size, obstacles: Vec::new(), robots, machinery: Vec::new(), walkers }
}
