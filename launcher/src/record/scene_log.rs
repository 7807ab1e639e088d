//! Draws scene frames into a Rerun recording stream, under the entity paths of
//! [`super`]: the room, obstacles and goals when an episode starts; robots, trails, lidar rays,
//! machinery, walkers and events at every step, on the `step` timeline.

use super::frame::{EpisodeFrame, Event, StepFrame, circle_outline, footprint_outline, lidar_rays, obstacle_outline};
use re_sdk::RecordingStream;
use re_sdk_types::archetypes::{Arrows2D, Clear, LineStrips2D, Points2D, TextLog};
use re_sdk_types::components::{Color, TextLogLevel};
use super::style::{LidarRays, SceneStyle};
use yana_actor::sim::robot::Status;

/// A trail is logged every this many steps (and at each event and episode end): trails are
/// the bulk of a recording, and a viewer redraws the latest one anyway.
const TRAIL_EVERY: u32 = 5;
/// Heading arrows are this long, metres.
const ARROW_M: f32 = 0.4;

/// One recording stream and what it remembers between frames (the trails).
pub struct SceneLog {
    rec: RecordingStream,
    style: SceneStyle,
    trails: Vec<Vec<[f32; 2]>>,
    collisions: Vec<[f32; 2]>,
    robots: usize,
    machines: usize,
    walkers: usize,
}

fn colour(i: usize) -> Color {
    let [r, g, b] = crate::plot::colour(i);
    Color::from_rgb(r, g, b)
}

impl SceneLog {
    /// A log into `rec`.
    pub fn new(rec: RecordingStream, style: SceneStyle) -> Self {
        Self { rec, style, trails: Vec::new(), collisions: Vec::new(), robots: 0, machines: 0, walkers: 0 }
    }

    /// The stream it logs into.
    pub fn stream(&self) -> &RecordingStream {
        &self.rec
    }

    /// A new episode at timeline position `at`: clears what the last episode drew, then draws
    /// the room, obstacles, goals and machinery routes, and step 0.
    pub fn episode(&mut self, f: &EpisodeFrame, at: i64) -> re_sdk::RecordingStreamResult<()> {
        let rec = &self.rec;
        rec.set_time_sequence("step", at);
        rec.set_time_sequence("episode", f.episode as i64);
        rec.log("world", &Clear::recursive())?;
        let h = f.half;
        rec.log("world/room", &LineStrips2D::new([[[-h, -h], [h, -h], [h, h], [-h, h], [-h, -h]]]).with_colors([Color::from_rgb(60, 60, 60)]))?;
        for (k, o) in f.obstacles.iter().enumerate() {
            rec.log(format!("world/obstacles/{k}"), &LineStrips2D::new([obstacle_outline(o)]).with_colors([Color::from_rgb(90, 90, 90)]))?;
        }
        for (i, g) in f.goals.iter().enumerate() {
            rec.log(format!("world/goals/{i}"), &Points2D::new([*g]).with_radii([0.1]).with_colors([colour(i)]).with_labels([format!("goal {i}")]))?;
        }
        for (k, (route, looped)) in f.routes.iter().enumerate() {
            let mut strip = route.clone();
            if *looped && let Some(&first) = route.first() {
                strip.push(first);
            }
            rec.log(format!("world/machinery/{k}/route"), &LineStrips2D::new([strip]).with_colors([Color::from_rgb(200, 160, 40)]))?;
        }
        rec.log("events", &TextLog::new(format!("episode {} started: {} robots, {} obstacles, {} machines, {} walkers", f.episode, f.goals.len(), f.obstacles.len(), f.routes.len(), f.step.walkers.len())).with_level(TextLogLevel::INFO))?;
        self.trails = f.step.robots.iter().map(|r| vec![[r.pose.x, r.pose.y]]).collect();
        self.collisions.clear();
        (self.robots, self.machines, self.walkers) = (f.goals.len(), f.routes.len(), f.step.walkers.len());
        self.step(&f.step, at)
    }

    /// Every robot's whole trail, at the last step logged (an episode's end).
    pub fn trails(&mut self) -> re_sdk::RecordingStreamResult<()> {
        for (i, trail) in self.trails.iter().enumerate() {
            self.rec.log(format!("world/robots/{i}/trail"), &LineStrips2D::new([trail.clone()]).with_colors([colour(i)]))?;
        }
        Ok(())
    }

    /// The scene after a step, at timeline position `at`.
    pub fn step(&mut self, f: &StepFrame, at: i64) -> re_sdk::RecordingStreamResult<()> {
        let rec = &self.rec;
        rec.set_time_sequence("step", at);
        // A frame of another episode than the one drawn (a live stream that lost frames) is
        // drawn without trails rather than with a wrong one.
        let same = f.robots.len() == self.robots && f.machines.len() == self.machines && f.walkers.len() == self.walkers;
        if !same {
            self.trails = vec![Vec::new(); f.robots.len()];
        }
        for (i, r) in f.robots.iter().enumerate() {
            let p = [r.pose.x, r.pose.y];
            let (s, c) = r.pose.heading.sin_cos();
            let label = match r.status {
                Status::Driving => format!("{i}"),
                Status::ReachedGoal => format!("{i} at goal"),
                Status::Collided => format!("{i} collided"),
            };
            rec.log(format!("world/robots/{i}"), &Points2D::new([p]).with_radii([self.style.robot_radius]).with_colors([colour(i)]).with_labels([label]))?;
            rec.log(format!("world/robots/{i}/heading"), &Arrows2D::from_vectors([[c * ARROW_M, s * ARROW_M]]).with_origins([p]).with_colors([colour(i)]))?;
            let trail = &mut self.trails[i];
            if trail.last() != Some(&p) {
                trail.push(p);
            }
            if f.episode_step % TRAIL_EVERY == 0 || !f.events.is_empty() || r.status != Status::Driving && trail.len() > 1 {
                rec.log(format!("world/robots/{i}/trail"), &LineStrips2D::new([trail.clone()]).with_colors([colour(i)]))?;
            }
            if self.style.lidar == LidarRays::All || self.style.lidar == LidarRays::Ego && i == 0 {
                rec.log(format!("world/robots/{i}/lidar"), &LineStrips2D::new(lidar_rays(&r.pose, &r.lidar)).with_colors([Color::from_unmultiplied_rgba(255, 80, 80, 90)]))?;
            }
        }
        for (k, (pose, footprint)) in f.machines.iter().enumerate() {
            rec.log(format!("world/machinery/{k}"), &LineStrips2D::new([footprint_outline(pose, footprint)]).with_colors([Color::from_rgb(230, 170, 0)]))?;
        }
        for (k, (p, heading, radius)) in f.walkers.iter().enumerate() {
            rec.log(format!("world/walkers/{k}"), &LineStrips2D::new([circle_outline(*p, *radius)]).with_colors([Color::from_rgb(120, 60, 160)]))?;
            let (s, c) = heading.sin_cos();
            rec.log(format!("world/walkers/{k}/heading"), &Arrows2D::from_vectors([[c * radius * 1.5, s * radius * 1.5]]).with_origins([*p]).with_colors([Color::from_rgb(120, 60, 160)]))?;
        }
        for &(i, e) in &f.events {
            let p = f.robots.get(i).map_or([0.0, 0.0], |r| [r.pose.x, r.pose.y]);
            match e {
                Event::Goal => rec.log("events", &TextLog::new(format!("step {}: robot {i} reached its goal", f.episode_step)).with_level(TextLogLevel::INFO))?,
                Event::Collision(kind) => {
                    rec.log("events", &TextLog::new(format!("step {}: robot {i} collided with {} at ({:.2}, {:.2})", f.episode_step, kind.name(), p[0], p[1])).with_level(TextLogLevel::WARN))?;
                    self.collisions.push(p);
                    rec.log("world/collisions", &Points2D::new(self.collisions.clone()).with_radii([0.15]).with_colors([Color::from_rgb(255, 0, 0)]))?;
                }
            }
        }
        Ok(())
    }
}
