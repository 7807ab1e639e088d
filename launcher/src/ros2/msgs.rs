//! The ROS 2 messages the drive node reads and writes, as serde structs whose fields follow
//! their `.msg` definitions in order (what CDR, the ROS 2 wire encoding, is laid out by), with
//! each type's DDS name. Only what yana needs: `sensor_msgs/LaserScan`, `nav_msgs/Odometry`,
//! `nav_msgs/Path`, `geometry_msgs/{PoseStamped, Twist, TwistStamped}`, `tf2_msgs/TFMessage`,
//! `people_msgs/People`, `rosgraph_msgs/Clock`.

use serde::de::{SeqAccess, Visitor};
use serde::ser::SerializeTuple;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// `builtin_interfaces/Time`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Time {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds within the second.
    pub nanosec: u32,
}

impl Time {
    /// `seconds` as a ROS time.
    pub fn from_secs(seconds: f64) -> Self {
        let sec = seconds.floor();
        Self { sec: sec as i32, nanosec: ((seconds - sec) * 1e9).round().min(999_999_999.0) as u32 }
    }

    /// The time in seconds.
    pub fn as_secs(&self) -> f64 {
        f64::from(self.sec) + f64::from(self.nanosec) * 1e-9
    }

    /// The time in nanoseconds (an MCAP record's publish time); a time before 0 is 0.
    pub fn as_nanos(&self) -> u64 {
        (self.as_secs() * 1e9) as u64
    }
}

/// `std_msgs/Header`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// When the data was taken.
    pub stamp: Time,
    /// The frame it is in (REP 105: `base_scan`, `odom`, `map`, ...).
    pub frame_id: String,
}

/// `sensor_msgs/LaserScan`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LaserScan {
    /// Stamp and the scanner's frame.
    pub header: Header,
    /// Angle of the first beam, radians.
    pub angle_min: f32,
    /// Angle of the last beam, radians.
    pub angle_max: f32,
    /// Angle between beams, radians.
    pub angle_increment: f32,
    /// Time between beams, seconds.
    pub time_increment: f32,
    /// Time between scans, seconds.
    pub scan_time: f32,
    /// Shortest valid range, metres.
    pub range_min: f32,
    /// Longest valid range, metres.
    pub range_max: f32,
    /// Ranges, metres (REP 117: ±inf and NaN have meanings).
    pub ranges: Vec<f32>,
    /// Intensities (device units), may be empty.
    pub intensities: Vec<f32>,
}

/// `geometry_msgs/Vector3`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

/// `geometry_msgs/Point`.
pub type Point = Vector3;

/// `geometry_msgs/Quaternion`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Self { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }
    }
}

impl Quaternion {
    /// A rotation of `yaw` radians about z.
    pub fn from_yaw(yaw: f64) -> Self {
        Self { x: 0.0, y: 0.0, z: (yaw / 2.0).sin(), w: (yaw / 2.0).cos() }
    }

    /// The rotation's yaw about z, radians (REP 103: counter-clockwise from x).
    pub fn yaw(&self) -> f64 {
        (2.0 * (self.w * self.z + self.x * self.y)).atan2(1.0 - 2.0 * (self.y * self.y + self.z * self.z))
    }
}

/// `geometry_msgs/Pose`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Position, metres.
    pub position: Point,
    /// Orientation.
    pub orientation: Quaternion,
}

/// A row-major 6 × 6 covariance: CDR writes a fixed array without a length, as a tuple.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Covariance(pub [f64; 36]);

impl Default for Covariance {
    fn default() -> Self {
        Self([0.0; 36])
    }
}

impl Serialize for Covariance {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut t = s.serialize_tuple(36)?;
        for v in &self.0 {
            t.serialize_element(v)?;
        }
        t.end()
    }
}

impl<'de> Deserialize<'de> for Covariance {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Covariance;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("36 f64")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Covariance, A::Error> {
                let mut c = [0.0; 36];
                for (i, v) in c.iter_mut().enumerate() {
                    *v = seq.next_element()?.ok_or_else(|| serde::de::Error::invalid_length(i, &self))?;
                }
                Ok(Covariance(c))
            }
        }
        d.deserialize_tuple(36, V)
    }
}

/// `geometry_msgs/PoseWithCovariance`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseWithCovariance {
    /// The pose.
    pub pose: Pose,
    /// Its covariance.
    pub covariance: Covariance,
}

/// `geometry_msgs/Twist`: what `cmd_vel` carries (linear.x m/s, angular.z rad/s for a
/// differential drive).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    /// Linear velocity, m/s.
    pub linear: Vector3,
    /// Angular velocity, rad/s.
    pub angular: Vector3,
}

/// `geometry_msgs/TwistWithCovariance`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TwistWithCovariance {
    /// The twist.
    pub twist: Twist,
    /// Its covariance.
    pub covariance: Covariance,
}

/// `nav_msgs/Odometry`: the pose in `header.frame_id` (odom), the twist in `child_frame_id`
/// (the robot's base).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Odometry {
    /// Stamp and the pose's frame.
    pub header: Header,
    /// The twist's frame.
    pub child_frame_id: String,
    /// The robot's pose.
    pub pose: PoseWithCovariance,
    /// The robot's velocity.
    pub twist: TwistWithCovariance,
}

impl Odometry {
    /// A planar robot's odometry: at (`x`, `y`) with heading `yaw` (radians, REP 103) in
    /// `frame`, moving at `v` m/s and turning at `omega` rad/s in `child`, stamped `stamp`.
    #[allow(clippy::too_many_arguments)]
    pub fn planar(stamp: Time, frame: &str, child: &str, x: f64, y: f64, yaw: f64, v: f64, omega: f64) -> Self {
        let mut o = Self { header: Header { stamp, frame_id: frame.into() }, child_frame_id: child.into(), ..Default::default() };
        o.pose.pose.position.x = x;
        o.pose.pose.position.y = y;
        o.pose.pose.orientation = Quaternion::from_yaw(yaw);
        o.twist.twist.linear.x = v;
        o.twist.twist.angular.z = omega;
        o
    }
}

impl LaserScan {
    /// A scan of one beam per lidar sector, at each 9° sector's centre from the right
    /// (−85.5°) to the left (85.5°), reading `sectors`: what the simulator's exact per-sector
    /// lidar is as a `LaserScan` (the drive node's sectors of it are `sectors` again, bit for
    /// bit, [`super::scan`]).
    pub fn of_sectors(header: Header, sectors: &[f32; yana_shared::LIDAR_SECTORS], range_min: f32, range_max: f32, scan_time: f32) -> Self {
        let inc = std::f32::consts::PI / yana_shared::LIDAR_SECTORS as f32;
        Self {
            header,
            angle_min: -std::f32::consts::FRAC_PI_2 + inc / 2.0,
            angle_max: std::f32::consts::FRAC_PI_2 - inc / 2.0,
            angle_increment: inc,
            time_increment: 0.0,
            scan_time,
            range_min,
            range_max,
            ranges: sectors.to_vec(),
            intensities: Vec::new(),
        }
    }
}

/// `geometry_msgs/PoseStamped`: a goal (`goal_pose`) or a path's waypoint.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseStamped {
    /// Stamp and frame.
    pub header: Header,
    /// The pose.
    pub pose: Pose,
}

impl PoseStamped {
    /// A pose at (`x`, `y`) (no rotation) with `header`: a goal or a path's waypoint.
    pub fn at(header: Header, x: f64, y: f64) -> Self {
        let mut p = Self { header, ..Default::default() };
        (p.pose.position.x, p.pose.position.y) = (x, y);
        p
    }
}

/// `nav_msgs/Path`: a global plan.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Path {
    /// Stamp and frame.
    pub header: Header,
    /// The waypoints.
    pub poses: Vec<PoseStamped>,
}

/// `rosgraph_msgs/Clock`: the simulated time.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Clock {
    /// The time.
    pub clock: Time,
}

/// `geometry_msgs/TwistStamped`: `cmd_vel` as Nav2 publishes it from Kilted on
/// (`enable_stamped_cmd_vel`), in the robot's base frame.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TwistStamped {
    /// Stamp and the base frame.
    pub header: Header,
    /// The command.
    pub twist: Twist,
}

/// `geometry_msgs/Transform`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    /// Translation, metres.
    pub translation: Vector3,
    /// Rotation.
    pub rotation: Quaternion,
}

/// `geometry_msgs/TransformStamped`: where `child_frame_id` is in `header.frame_id`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TransformStamped {
    /// Stamp and the parent frame.
    pub header: Header,
    /// The child frame.
    pub child_frame_id: String,
    /// The child frame's pose in the parent frame.
    pub transform: Transform,
}

/// `tf2_msgs/TFMessage`: what `/tf` and `/tf_static` carry.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TFMessage {
    /// The transforms.
    pub transforms: Vec<TransformStamped>,
}

impl Stamped for TFMessage {
    /// The first transform's stamp (a message of none: zero).
    fn stamp(&self) -> Time {
        self.transforms.first().map(|t| t.header.stamp).unwrap_or_default()
    }
}

/// `people_msgs/Person` (the ROS `people` stack's, which leg detectors, its tracker and
/// Nav2's social costmap layers speak): a tracked person's position and velocity.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Person {
    /// The track's name or id.
    pub name: String,
    /// Where, metres, in the message's frame.
    pub position: Point,
    /// How fast, m/s, in the message's frame.
    pub velocity: Point,
    /// The tracker's confidence, 0..1.
    pub reliability: f64,
    /// Extra tags' names.
    pub tagnames: Vec<String>,
    /// Extra tags' values.
    pub tags: Vec<String>,
}

/// `people_msgs/People`: every person a tracker follows, in `header.frame_id`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct People {
    /// Stamp and frame.
    pub header: Header,
    /// The people.
    pub people: Vec<Person>,
}

/// A message with a header: its stamp.
pub trait Stamped {
    /// `header.stamp`.
    fn stamp(&self) -> Time;
}

macro_rules! stamped {
    ($($t:ty),*) => {
        $(impl Stamped for $t {
            fn stamp(&self) -> Time {
                self.header.stamp
            }
        })*
    };
}
stamped!(LaserScan, Odometry, PoseStamped, Path, TwistStamped, People);

/// A message's ROS package and name (its DDS type is `<pkg>::msg::dds_::<Name>_`), and its
/// `.msg` definition with the types it uses (what an MCAP file's `ros2msg` schema holds).
pub trait RosMessage {
    /// `(package, name)`, e.g. `("sensor_msgs", "LaserScan")`.
    const TYPE: (&'static str, &'static str);
    /// Its own `.msg` text (fields in order).
    const MSG: &'static str;
    /// The types its fields use, nested ones too, as `pkg/Name` ([`MSG_TEXTS`] has each).
    const USES: &'static [&'static str];
}

/// The `.msg` text of every type the messages above use.
pub const MSG_TEXTS: [(&str, &str); 14] = [
    ("builtin_interfaces/Time", "int32 sec\nuint32 nanosec\n"),
    ("std_msgs/Header", "builtin_interfaces/Time stamp\nstring frame_id\n"),
    ("geometry_msgs/Vector3", "float64 x\nfloat64 y\nfloat64 z\n"),
    ("geometry_msgs/Point", "float64 x\nfloat64 y\nfloat64 z\n"),
    ("geometry_msgs/Quaternion", "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"),
    ("geometry_msgs/Pose", "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n"),
    ("geometry_msgs/PoseWithCovariance", "geometry_msgs/Pose pose\nfloat64[36] covariance\n"),
    ("geometry_msgs/Twist", "geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular\n"),
    ("geometry_msgs/TwistWithCovariance", "geometry_msgs/Twist twist\nfloat64[36] covariance\n"),
    ("geometry_msgs/PoseStamped", "std_msgs/Header header\ngeometry_msgs/Pose pose\n"),
    ("rosgraph_msgs/Clock", "builtin_interfaces/Time clock\n"),
    ("people_msgs/Person", "string name\ngeometry_msgs/Point position\ngeometry_msgs/Point velocity\nfloat64 reliability\nstring[] tagnames\nstring[] tags\n"),
    ("geometry_msgs/Transform", "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n"),
    ("geometry_msgs/TransformStamped", "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n"),
];

/// The `ros2msg` schema of `M` as `ros2 bag` writes it into MCAP: its `.msg` text, then each
/// type it uses after a line of 80 `=` and a line `MSG: pkg/Name`.
pub fn schema<M: RosMessage>() -> String {
    let mut s = M::MSG.to_string();
    for used in M::USES {
        let text = MSG_TEXTS.iter().find(|(n, _)| n == used).map(|(_, t)| *t).unwrap_or_else(|| panic!("no .msg text for {used}"));
        s.push_str(&"=".repeat(80));
        s.push_str(&format!("\nMSG: {used}\n{text}"));
    }
    s
}

macro_rules! ros_type {
    ($t:ty, $pkg:literal, $name:literal, $msg:expr, [$($uses:literal),*]) => {
        impl RosMessage for $t {
            const TYPE: (&'static str, &'static str) = ($pkg, $name);
            const MSG: &'static str = $msg;
            const USES: &'static [&'static str] = &[$($uses),*];
        }
    };
}
ros_type!(
    LaserScan,
    "sensor_msgs",
    "LaserScan",
    "std_msgs/Header header\nfloat32 angle_min\nfloat32 angle_max\nfloat32 angle_increment\nfloat32 time_increment\nfloat32 scan_time\nfloat32 range_min\nfloat32 range_max\nfloat32[] ranges\nfloat32[] intensities\n",
    ["std_msgs/Header", "builtin_interfaces/Time"]
);
ros_type!(
    Odometry,
    "nav_msgs",
    "Odometry",
    "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\ngeometry_msgs/TwistWithCovariance twist\n",
    [
        "std_msgs/Header",
        "builtin_interfaces/Time",
        "geometry_msgs/PoseWithCovariance",
        "geometry_msgs/Pose",
        "geometry_msgs/Point",
        "geometry_msgs/Quaternion",
        "geometry_msgs/TwistWithCovariance",
        "geometry_msgs/Twist",
        "geometry_msgs/Vector3"
    ]
);
ros_type!(
    Path,
    "nav_msgs",
    "Path",
    "std_msgs/Header header\ngeometry_msgs/PoseStamped[] poses\n",
    ["std_msgs/Header", "builtin_interfaces/Time", "geometry_msgs/PoseStamped", "geometry_msgs/Pose", "geometry_msgs/Point", "geometry_msgs/Quaternion"]
);
ros_type!(
    PoseStamped,
    "geometry_msgs",
    "PoseStamped",
    "std_msgs/Header header\ngeometry_msgs/Pose pose\n",
    ["std_msgs/Header", "builtin_interfaces/Time", "geometry_msgs/Pose", "geometry_msgs/Point", "geometry_msgs/Quaternion"]
);
ros_type!(Twist, "geometry_msgs", "Twist", "geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular\n", ["geometry_msgs/Vector3"]);
ros_type!(Clock, "rosgraph_msgs", "Clock", "builtin_interfaces/Time clock\n", ["builtin_interfaces/Time"]);
ros_type!(
    TwistStamped,
    "geometry_msgs",
    "TwistStamped",
    "std_msgs/Header header\ngeometry_msgs/Twist twist\n",
    ["std_msgs/Header", "builtin_interfaces/Time", "geometry_msgs/Twist", "geometry_msgs/Vector3"]
);
ros_type!(People, "people_msgs", "People", "std_msgs/Header header\npeople_msgs/Person[] people\n", ["std_msgs/Header", "builtin_interfaces/Time", "people_msgs/Person", "geometry_msgs/Point"]);
ros_type!(
    TFMessage,
    "tf2_msgs",
    "TFMessage",
    "geometry_msgs/TransformStamped[] transforms\n",
    ["geometry_msgs/TransformStamped", "std_msgs/Header", "builtin_interfaces/Time", "geometry_msgs/Transform", "geometry_msgs/Vector3", "geometry_msgs/Quaternion"]
);

/// The DDS type name of `M`, as ROS 2's RMWs and Cyclone DDS name it.
pub fn dds_type_name<M: RosMessage>() -> String {
    format!("{}::msg::dds_::{}_", M::TYPE.0, M::TYPE.1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use cdr_encoding::{from_bytes, to_vec};
    type Le = byteorder::LittleEndian;

    #[test]
    fn a_twist_is_six_doubles_and_a_scan_is_laid_out_as_its_msg() {
        let t = Twist { linear: Vector3 { x: 0.25, ..Default::default() }, angular: Vector3 { z: -0.5, ..Default::default() } };
        let bytes = to_vec::<_, Le>(&t).expect("encodes");
        assert_eq!(bytes.len(), 48);
        assert_eq!(&bytes[..8], &0.25f64.to_le_bytes());
        assert_eq!(&bytes[40..], &(-0.5f64).to_le_bytes());
        // Header: sec, nanosec, frame_id as u32 length (with its NUL) + bytes + NUL, then 7
        // f32 (aligned to 4), then two sequences as u32 count + f32s.
        let s = LaserScan { header: Header { stamp: Time { sec: 3, nanosec: 7 }, frame_id: "scan".into() }, angle_min: -1.5, ranges: vec![1.0, f32::INFINITY], ..Default::default() };
        let b = to_vec::<_, Le>(&s).expect("encodes");
        assert_eq!(&b[..8], &[3, 0, 0, 0, 7, 0, 0, 0]);
        assert_eq!(&b[8..17], &[5, 0, 0, 0, b's', b'c', b'a', b'n', 0]);
        // frame_id ends at 17; padding to 20; 7 floats to 48; ranges' count at 48.
        assert_eq!(&b[20..24], &(-1.5f32).to_le_bytes());
        assert_eq!(&b[48..52], &2u32.to_le_bytes());
        assert_eq!(&b[56..60], &f32::INFINITY.to_le_bytes());
        assert_eq!(from_bytes::<LaserScan, Le>(&b).expect("decodes").0, s);
    }

    #[test]
    fn odometry_round_trips_with_its_fixed_covariances_and_yaw_survives_a_quaternion() {
        let mut o = Odometry { child_frame_id: "base_link".into(), ..Default::default() };
        o.pose.pose.orientation = Quaternion::from_yaw(2.5);
        o.pose.covariance.0[35] = 0.01;
        o.twist.twist.angular.z = 0.3;
        let b = to_vec::<_, Le>(&o).expect("encodes");
        assert_eq!(from_bytes::<Odometry, Le>(&b).expect("decodes").0, o);
        assert!((o.pose.pose.orientation.yaw() - 2.5).abs() < 1e-12);
        assert!((Quaternion::from_yaw(-3.0).yaw() + 3.0).abs() < 1e-12);
        assert_eq!(dds_type_name::<LaserScan>(), "sensor_msgs::msg::dds_::LaserScan_");
        assert_eq!(Time::from_secs(12.25), Time { sec: 12, nanosec: 250_000_000 });
    }
}
