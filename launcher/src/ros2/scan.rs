//! Any ROS `sensor_msgs/msg/LaserScan` as the 20 lidar sectors the network expects.
//!
//! Frames are REP 103: x forward, y left, angles counter-clockwise from x, so a beam at
//! −90° looks right. yana's sectors run the same way: index 0 is the rightmost
//! (−90°..−81° from the heading), index 19 the leftmost (81°..90°), each the minimum range over
//! its 9° and capped at the policy's lidar range (`sim.lidar_range`), as the simulator's lidar
//! (`actor/src/sim/lidar.rs`) gives them. A beam exactly on a sector boundary counts for both
//! sectors, as the simulator's edge rays do. Beams beyond ±90° are not used.
//!
//! Readings follow REP 117: `+inf` is no return (nothing within range: the cap), `-inf` is too
//! close (`range_min`), NaN and values outside `[range_min, range_max]` are invalid and skipped.
//! A sector with no usable beam reads the cap: nothing seen there.

use yana_shared::LIDAR_SECTORS;

/// The geometry and readings of one scan, as `LaserScan` carries them.
#[derive(Clone, Copy, Debug)]
pub struct Scan<'a> {
    /// Angle of the first beam, radians (REP 103: counter-clockwise from x forward).
    pub angle_min: f32,
    /// Angle between beams, radians (negative for a clockwise scan).
    pub angle_increment: f32,
    /// The sensor's shortest valid range, metres.
    pub range_min: f32,
    /// The sensor's longest valid range, metres.
    pub range_max: f32,
    /// One reading per beam, metres.
    pub ranges: &'a [f32],
}

/// Why a scan cannot be mapped.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ScanError {
    /// `angle_increment` is zero or not finite, or `angle_min` is not finite.
    #[error("scan geometry: angle_min {angle_min}, angle_increment {angle_increment}")]
    Geometry {
        /// The scan's angle_min.
        angle_min: f32,
        /// The scan's angle_increment.
        angle_increment: f32,
    },
}

/// The 20 sector minima of `scan`, each capped at `cap` metres.
pub fn sectors(scan: &Scan<'_>, cap: f32) -> Result<[f32; LIDAR_SECTORS], ScanError> {
    if !(scan.angle_min.is_finite() && scan.angle_increment.is_finite() && scan.angle_increment != 0.0) {
        return Err(ScanError::Geometry { angle_min: scan.angle_min, angle_increment: scan.angle_increment });
    }
    let sector = std::f64::consts::PI / LIDAR_SECTORS as f64;
    let half = std::f64::consts::FRAC_PI_2;
    let mut out = [cap; LIDAR_SECTORS];
    for (i, &r) in scan.ranges.iter().enumerate() {
        let range = if r == f32::INFINITY {
            continue;
        } else if r == f32::NEG_INFINITY {
            scan.range_min.max(0.0)
        } else if r.is_nan() || r < scan.range_min || r > scan.range_max {
            continue;
        } else {
            r
        };
        // In f64, so that a beam meant to lie on a boundary (9°·k) lands on it.
        let angle = f64::from(scan.angle_min) + i as f64 * f64::from(scan.angle_increment);
        let angle = (angle + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
        let x = (angle + half) / sector;
        // Within a thousandth of a degree of ±90°: in the field of view (f32 angles drift).
        if !(-1e-4..=LIDAR_SECTORS as f64 + 1e-4).contains(&x) {
            continue;
        }
        let k = x.floor();
        // Within a thousandth of a degree of a boundary: on it.
        let on_boundary = (x - x.round()).abs() < 1e-4;
        let mut put = |s: i64| {
            if (0..LIDAR_SECTORS as i64).contains(&s) {
                let s = s as usize;
                out[s] = out[s].min(range);
            }
        };
        if on_boundary {
            put(x.round() as i64 - 1);
            put(x.round() as i64);
        } else {
            put(k as i64);
        }
    }
    Ok(out.map(|v| v.min(cap)))
}

/// Every beam of `scan` as (angle from the scan's x axis, radians in (−π, π]; range, metres),
/// for the stranger shield's [`yana_actor::shield::ScanWalls`]: a beam with no return, one
/// beyond `cap` or the sensor's range, and a NaN see nothing (`+inf`); a `-inf` reading (too
/// close) is `range_min`.
pub fn beams(scan: &Scan<'_>, cap: f32) -> Vec<(f32, f32)> {
    scan.ranges
        .iter()
        .enumerate()
        .map(|(i, &r)| {
            let angle = f64::from(scan.angle_min) + i as f64 * f64::from(scan.angle_increment);
            let angle = (angle + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
            let range = if r == f32::NEG_INFINITY {
                scan.range_min.max(0.0)
            } else if r.is_nan() || r < scan.range_min || r > scan.range_max || r >= cap {
                f32::INFINITY
            } else {
                r
            };
            (angle as f32, range)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `angle_min` and `angle_increment` of `n` beams over `lo..=hi` degrees.
    fn scan(lo: f32, hi: f32, n: usize) -> (f32, f32) {
        (lo.to_radians(), ((hi - lo) / (n - 1) as f32).to_radians())
    }

    #[test]
    fn a_360_beam_scan_maps_to_the_sector_each_beam_falls_in() {
        // A 360° scan at 1° from −180°: the beam at −85° is in sector 0, +85° in 19, 0° in 9
        // and 10 (a boundary), 180° in none.
        let (angle_min, angle_increment) = scan(-180.0, 179.0, 360);
        let mut ranges = vec![f32::INFINITY; 360];
        let at = |deg: i32| (deg + 180) as usize;
        ranges[at(-85)] = 1.0;
        ranges[at(85)] = 2.0;
        ranges[at(0)] = 3.0;
        ranges[at(179)] = 0.5;
        let s = sectors(&Scan { angle_min, angle_increment, range_min: 0.1, range_max: 12.0, ranges: &ranges }, 3.5).expect("scan");
        assert_eq!(s[0], 1.0, "{s:?}");
        assert_eq!(s[19], 2.0, "{s:?}");
        assert_eq!((s[9], s[10]), (3.0, 3.0), "a beam on a boundary counts for both sectors");
        assert!(s.iter().enumerate().all(|(k, &v)| [0, 9, 10, 19].contains(&k) || v == 3.5), "the rest see nothing: {s:?}");
    }

    #[test]
    fn a_clockwise_scan_maps_the_same_as_a_counter_clockwise_one() {
        let n = 181;
        let ranges: Vec<f32> = (0..n).map(|i| 0.5 + i as f32 * 0.01).collect();
        let (lo, inc) = scan(-90.0, 90.0, n);
        let ccw = sectors(&Scan { angle_min: lo, angle_increment: inc, range_min: 0.0, range_max: 10.0, ranges: &ranges }, 3.5).expect("ccw");
        let reversed: Vec<f32> = ranges.iter().rev().copied().collect();
        let cw = sectors(&Scan { angle_min: -lo, angle_increment: -inc, range_min: 0.0, range_max: 10.0, ranges: &reversed }, 3.5).expect("cw");
        assert_eq!(ccw, cw);
        // The rightmost sector holds the beams −90°..−81°: its minimum is the −90° beam's 0.5.
        assert_eq!(ccw[0], 0.5);
    }

    #[test]
    fn rep_117_readings_and_out_of_range_values_are_handled() {
        let (angle_min, angle_increment) = scan(-90.0, 90.0, 181);
        let mut ranges = vec![f32::INFINITY; 181];
        ranges[2] = f32::NAN; // sector 0: invalid, skipped
        ranges[12] = f32::NEG_INFINITY; // sector 1: too close, reads range_min
        ranges[22] = 0.05; // sector 2: below range_min, invalid
        ranges[32] = 40.0; // sector 3: beyond range_max, invalid
        ranges[42] = 9.0; // sector 4: valid, beyond the cap
        let s = sectors(&Scan { angle_min, angle_increment, range_min: 0.12, range_max: 30.0, ranges: &ranges }, 3.5).expect("scan");
        assert_eq!(&s[..5], &[3.5, 0.12, 3.5, 3.5, 3.5]);
        let bad = Scan { angle_min, angle_increment: 0.0, range_min: 0.1, range_max: 10.0, ranges: &ranges };
        assert!(matches!(sectors(&bad, 3.5), Err(ScanError::Geometry { .. })));
        assert_eq!(sectors(&Scan { ranges: &[], angle_increment, ..bad }, 3.5).expect("empty"), [3.5; LIDAR_SECTORS], "no beams: nothing seen");
    }
}
