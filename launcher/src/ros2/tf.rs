//! The robot's frames, from `/tf` and `/tf_static` (`tf2_msgs/TFMessage`), in the plane:
//! what the drive node needs to take a path in `map` while its odometry is in `odom`. Pure:
//! the node feeds it every transform with the time it arrived and asks for one frame in
//! another.
//!
//! A transform from `/tf` is good for `max_age_s` after it arrived (a localiser that stops
//! publishing `map→odom` leaves the robot without a pose in `map`: the node stops it); one
//! from `/tf_static` for ever. The frames form a tree (each child has one parent, REP 105:
//! `map → odom → base_link → base_scan`); a lookup goes up from both frames to the first
//! frame they share. Only x, y and the yaw are kept: the robot drives in the plane.

use super::msgs::{TFMessage, TransformStamped};
use std::collections::HashMap;

/// A planar rigid transform: a point `p` in the child frame is `R(yaw)·p + (x, y)` in the
/// parent frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Planar {
    /// Translation x, metres.
    pub x: f64,
    /// Translation y, metres.
    pub y: f64,
    /// Rotation about z, radians.
    pub yaw: f64,
}

impl Planar {
    /// No transform.
    pub const IDENTITY: Planar = Planar { x: 0.0, y: 0.0, yaw: 0.0 };

    /// The point `p` (in the child frame) in the parent frame.
    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.yaw.sin_cos();
        [c * p[0] - s * p[1] + self.x, s * p[0] + c * p[1] + self.y]
    }

    /// `self ∘ inner`: first `inner` (child → middle), then `self` (middle → parent).
    pub fn then_from(&self, inner: &Planar) -> Planar {
        let [x, y] = self.apply([inner.x, inner.y]);
        Planar { x, y, yaw: wrap(self.yaw + inner.yaw) }
    }

    /// The inverse transform (parent → child).
    pub fn inverse(&self) -> Planar {
        let (s, c) = self.yaw.sin_cos();
        Planar { x: -(c * self.x + s * self.y), y: s * self.x - c * self.y, yaw: wrap(-self.yaw) }
    }
}

fn wrap(a: f64) -> f64 {
    let t = (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
    if t <= -std::f64::consts::PI { t + std::f64::consts::TAU } else { t }
}

/// Why a frame cannot be had in another.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TfError {
    /// No chain of transforms joins them (yet).
    #[error("no transform from {source_frame} to {target} on /tf or /tf_static")]
    Unconnected {
        /// The frame asked for.
        target: String,
        /// The frame the data is in.
        source_frame: String,
    },
    /// A transform of the chain came on `/tf` too long ago.
    #[error("the transform {parent} → {child} is stale: last heard {age_s:.2} s ago (longer than {max_age_s:.2} s)")]
    Stale {
        /// Its parent frame.
        parent: String,
        /// Its child frame.
        child: String,
        /// Since it arrived, seconds.
        age_s: f64,
        /// How long a transform is good for.
        max_age_s: f64,
    },
    /// A transform that is not finite (dropped).
    #[error("/tf: the transform {parent} → {child} is not finite")]
    NotFinite {
        /// Its parent frame.
        parent: String,
        /// Its child frame.
        child: String,
    },
}

#[derive(Clone, Debug)]
struct Link {
    parent: String,
    tf: Planar,
    /// Arrival time; `None` for a static transform.
    received: Option<f64>,
}

/// The transforms heard so far, each child's newest.
#[derive(Clone, Debug, Default)]
pub struct TfBuffer {
    links: HashMap<String, Link>,
    max_age_s: f64,
}

/// A frame's name as tf2 compares it: without a leading `/`.
fn frame(name: &str) -> &str {
    name.trim_start_matches('/')
}

impl TfBuffer {
    /// An empty buffer whose `/tf` transforms are good for `max_age_s` after they arrive.
    pub fn new(max_age_s: f64) -> Self {
        Self { links: HashMap::new(), max_age_s }
    }

    /// Every transform of a `TFMessage`, arrived at `now` (`is_static`: from `/tf_static`).
    /// A transform that is not finite is dropped (the others are kept) and returned as the
    /// error.
    pub fn insert(&mut self, m: &TFMessage, is_static: bool, now: f64) -> Result<(), TfError> {
        let mut bad = None;
        for t in &m.transforms {
            if let Err(e) = self.insert_one(t, is_static, now) {
                bad = Some(e);
            }
        }
        bad.map_or(Ok(()), Err)
    }

    fn insert_one(&mut self, t: &TransformStamped, is_static: bool, now: f64) -> Result<(), TfError> {
        let (parent, child) = (frame(&t.header.frame_id).to_string(), frame(&t.child_frame_id).to_string());
        let tr = &t.transform.translation;
        let yaw = t.transform.rotation.yaw();
        if ![tr.x, tr.y, yaw].iter().all(|v| v.is_finite()) || parent == child || parent.is_empty() || child.is_empty() {
            return Err(TfError::NotFinite { parent, child });
        }
        self.links.insert(child, Link { parent, tf: Planar { x: tr.x, y: tr.y, yaw }, received: (!is_static).then_some(now) });
        Ok(())
    }

    /// The transform taking points in `source` to `target` at `now`. Frames that are the
    /// same, or either one empty (a message that names no frame), need none.
    pub fn lookup(&self, target: &str, source: &str, now: f64) -> Result<Planar, TfError> {
        let (target, source) = (frame(target), frame(source));
        if target == source || target.is_empty() || source.is_empty() {
            return Ok(Planar::IDENTITY);
        }
        // Each frame's chain up to its root: (frame, transform from the start frame to it, the
        // link that led there if it is stale).
        let up = |start: &str| -> Vec<(String, Planar, Option<TfError>)> {
            let mut chain = vec![(start.to_string(), Planar::IDENTITY, None)];
            let mut at = start.to_string();
            let mut acc = Planar::IDENTITY;
            while let Some(link) = self.links.get(&at) {
                let stale = link.received.filter(|r| now - r > self.max_age_s).map(|r| TfError::Stale { parent: link.parent.clone(), child: at.clone(), age_s: now - r, max_age_s: self.max_age_s });
                acc = link.tf.then_from(&acc);
                at = link.parent.clone();
                if chain.iter().any(|(f, _, _)| *f == at) || chain.len() > 64 {
                    break; // a loop: tf2 refuses those too
                }
                chain.push((at.clone(), acc, stale));
            }
            chain
        };
        let from_source = up(source);
        let from_target = up(target);
        for (i, (f, source_to_f, _)) in from_source.iter().enumerate() {
            if let Some(j) = from_target.iter().position(|(g, _, _)| g == f) {
                // Only the links below the shared frame matter.
                if let Some(e) = from_source[..=i].iter().chain(&from_target[..=j]).find_map(|(_, _, s)| s.clone()) {
                    return Err(e);
                }
                return Ok(from_target[j].1.inverse().then_from(source_to_f));
            }
        }
        Err(TfError::Unconnected { target: target.to_string(), source_frame: source.to_string() })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros2::msgs::{Header, Quaternion, Transform, Vector3};

    fn tf(parent: &str, child: &str, x: f64, y: f64, yaw: f64) -> TransformStamped {
        TransformStamped {
            header: Header { frame_id: parent.into(), ..Default::default() },
            child_frame_id: child.into(),
            transform: Transform { translation: Vector3 { x, y, z: 0.0 }, rotation: Quaternion::from_yaw(yaw) },
        }
    }

    fn close(a: [f64; 2], b: [f64; 2]) -> bool {
        (a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9
    }

    #[test]
    fn a_point_goes_from_odom_to_map_through_the_chain_and_back() {
        let mut b = TfBuffer::new(0.5);
        b.insert(&TFMessage { transforms: vec![tf("map", "odom", 2.0, -1.0, std::f64::consts::FRAC_PI_2), tf("odom", "base_link", 1.0, 0.0, 0.0)] }, false, 0.0).expect("inserted");
        b.insert(&TFMessage { transforms: vec![tf("base_link", "base_scan", 0.1, 0.0, 0.0)] }, true, 0.0).expect("static");
        let m = b.lookup("map", "odom", 0.1).expect("map ← odom");
        // odom's (1, 0) is map's (2, -1) + R(90°)(1, 0) = (2, 0).
        assert!(close(m.apply([1.0, 0.0]), [2.0, 0.0]), "{:?}", m.apply([1.0, 0.0]));
        let back = b.lookup("odom", "map", 0.1).expect("odom ← map");
        assert!(close(back.apply([2.0, 0.0]), [1.0, 0.0]));
        // Up three links: base_scan's origin in map.
        let s = b.lookup("map", "/base_scan", 0.1).expect("map ← base_scan");
        // base_scan is (1.1, 0) in odom: (2, -1) + R(90°)(1.1, 0) = (2, 0.1) in map.
        assert!(close(s.apply([0.0, 0.0]), [2.0, 0.1]), "{s:?}");
        assert!((s.yaw - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        // Across branches: base_scan in odom.
        let o = b.lookup("odom", "base_scan", 0.1).expect("odom ← base_scan");
        assert!(close(o.apply([0.0, 0.0]), [1.1, 0.0]));
        assert_eq!(b.lookup("map", "map", 9.0).expect("same"), Planar::IDENTITY);
        assert_eq!(b.lookup("", "odom", 9.0).expect("unnamed"), Planar::IDENTITY);
    }

    #[test]
    fn a_stale_or_missing_transform_is_an_error_and_a_static_one_never_goes_stale() {
        let mut b = TfBuffer::new(0.5);
        b.insert(&TFMessage { transforms: vec![tf("map", "odom", 1.0, 1.0, 0.3)] }, false, 1.0).expect("inserted");
        b.insert(&TFMessage { transforms: vec![tf("odom", "base_link", 0.0, 0.0, 0.0)] }, true, 1.0).expect("static");
        assert!(b.lookup("map", "odom", 1.4).is_ok());
        let e = b.lookup("map", "odom", 1.6).expect_err("stale");
        assert!(matches!(&e, TfError::Stale { parent, child, .. } if parent == "map" && child == "odom"), "{e}");
        assert!(e.to_string().contains("map → odom is stale"), "{e}");
        assert!(b.lookup("odom", "base_link", 100.0).is_ok(), "static");
        assert!(matches!(b.lookup("map", "robot_2/odom", 1.1), Err(TfError::Unconnected { .. })));
        // A NaN transform is dropped; the good one in the same message is kept.
        let e = b.insert(&TFMessage { transforms: vec![tf("map", "odom", f64::NAN, 0.0, 0.0), tf("map", "robot_2/odom", 0.0, 0.0, 0.0)] }, false, 2.0);
        assert!(matches!(e, Err(TfError::NotFinite { .. })));
        assert!(b.lookup("map", "robot_2/odom", 2.1).is_ok());
        // Fresh again once it is heard again.
        b.insert(&TFMessage { transforms: vec![tf("map", "odom", 1.0, 1.0, 0.3)] }, false, 3.0).expect("again");
        assert!(b.lookup("map", "odom", 3.2).is_ok());
    }

    #[test]
    fn composing_and_inverting_agree() {
        let a = Planar { x: 0.3, y: -2.0, yaw: 2.9 };
        let c = Planar { x: -1.0, y: 0.5, yaw: 1.1 };
        let p = [0.7, -0.4];
        assert!(close(a.then_from(&c).apply(p), a.apply(c.apply(p))));
        assert!(close(a.inverse().apply(a.apply(p)), p));
        assert!((a.then_from(&c).yaw - wrap(4.0)).abs() < 1e-12 && wrap(4.0) < 0.0);
    }
}
