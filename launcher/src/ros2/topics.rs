//! Every topic the drive node and `sim --ros2` speak, with its message type and QoS, and the
//! DDS participant they share: named in one place, as `shared/src/ipc/services.rs` names
//! the iceoryx2 services.
//!
//! | topic (under a robot's namespace) | type | QoS | who writes |
//! |---|---|---|---|
//! | `scan` | `sensor_msgs/msg/LaserScan` | best effort, volatile, keep last 5 (the sensor-data profile lidar drivers publish with) | the robot's lidar driver, `sim --ros2` |
//! | `odom` | `nav_msgs/msg/Odometry` | reliable, volatile, keep last 10 | the robot base, `sim --ros2` |
//! | `goal_pose` | `geometry_msgs/msg/PoseStamped` | reliable, volatile, keep last 10 (RViz's "2D Goal Pose") | an operator, `sim --ros2` |
//! | `plan` | `nav_msgs/msg/Path` | reliable, volatile, keep last 10 (Nav2's planner) | a global planner, `sim --ros2 --waypoints` |
//! | `cmd_vel` (`--cmd-vel`; Nav2: `cmd_vel_nav`) | `geometry_msgs/msg/Twist`, or `TwistStamped` with `--stamped` | reliable, volatile, keep last 10 | `launcher drive` |
//! | `follow_path` (action, with `--follow-path`) | `nav2_msgs/action/FollowPath` | services reliable, volatile, keep last 10; `feedback` the same; `status` reliable, transient local, keep last 1 (ROS 2's action defaults) | Nav2's behaviour tree calls `launcher drive` |
//! | `/tf` (global) | `tf2_msgs/msg/TFMessage` | reliable, volatile, keep last 100 (tf2's listener) | a localiser (`map→odom`), the base (`odom→base_link`), `sim --ros2 --map-to-odom` |
//! | `/tf_static` (global) | `tf2_msgs/msg/TFMessage` | reliable, transient local, keep last 100 | `robot_state_publisher` |
//! | `/clock` (global) | `rosgraph_msgs/msg/Clock` | best effort, keep last 1 | `sim --ros2` |
//! | `--people TOPIC` (`/people` from `sim --ros2`) | `people_msgs/msg/People` | taken best effort (matches a reliable tracker) | a people tracker, `sim --ros2` (its walkers) |
//!
//! A subscriber that asks for best effort matches a reliable writer too, so the node takes
//! `odom` best effort (a base that publishes it either way reaches it) and everything else as
//! the table says. On the wire the topics are `rt/<namespace>/<name>` and the types
//! `<pkg>::msg::dds_::<Name>_` (ROS 2's DDS mapping; [`super::msgs::dds_type_name`]).

use super::msgs::RosMessage;
use anyhow::{Context as _, Result, bail};
use ros2_client::action::ActionServerQosPolicies;
use ros2_client::{Context, ContextOptions, MessageTypeName, Name, Node, NodeName, NodeOptions, QosProfile};
use ros2_client::dds::rustdds::Topic;
use ros2_client::qos::{Durability, History, WhenFull};

/// A robot's lidar scan.
pub const SCAN: &str = "scan";
/// A robot's odometry.
pub const ODOM: &str = "odom";
/// A robot's goal.
pub const GOAL: &str = "goal_pose";
/// A robot's global path.
pub const PLAN: &str = "plan";
/// A robot's velocity command.
pub const CMD_VEL: &str = "cmd_vel";
/// A robot's velocity command where Nav2's velocity smoother and collision monitor come
/// after the controller (Nav2's name for the controller's output).
pub const CMD_VEL_NAV: &str = "cmd_vel_nav";
/// The simulated time (global).
pub const CLOCK: &str = "clock";
/// The transforms between frames (global).
pub const TF: &str = "tf";
/// The transforms that never change (global).
pub const TF_STATIC: &str = "tf_static";
/// The walkers as a people tracker gives them (global; `sim --ros2`).
pub const PEOPLE: &str = "people";
/// Nav2's controller action (under the robot's namespace).
pub const FOLLOW_PATH: &str = "follow_path";

/// The QoS lidar drivers publish `scan` with (ROS 2's `SensorDataQoS`).
pub fn sensor_qos() -> QosProfile {
    QosProfile::subscription_default().reliability_best_effort().durability(Durability::Volatile).history(History::KeepLast { depth: 5 })
}

/// The QoS of commands, odometry, goals and paths (ROS 2's default: reliable, volatile,
/// keep last 10).
pub fn reliable_qos() -> QosProfile {
    QosProfile::publisher_default().reliability_reliable(WhenFull::DEFAULT).durability(Durability::Volatile).history(History::KeepLast { depth: 10 })
}

/// The QoS tf2's listener takes `/tf` with.
pub fn tf_qos() -> QosProfile {
    QosProfile::subscription_default().reliability_reliable(WhenFull::DEFAULT).durability(Durability::Volatile).history(History::KeepLast { depth: 100 })
}

/// The QoS tf2's static listener takes `/tf_static` with (transient local: the transforms
/// published before the node started arrive too).
pub fn tf_static_qos() -> QosProfile {
    QosProfile::subscription_default().reliability_reliable(WhenFull::DEFAULT).durability(Durability::TransientLocal).history(History::KeepLast { depth: 100 })
}

/// The QoS of an action's services and topics, as ROS 2's `rcl_action` sets them: the
/// services and `feedback` ROS 2's defaults, `status` transient local with the latest only.
pub fn action_qos() -> ActionServerQosPolicies {
    let status = QosProfile::publisher_default().reliability_reliable(WhenFull::DEFAULT).durability(Durability::TransientLocal).history(History::KeepLast { depth: 1 });
    ActionServerQosPolicies { goal_service: reliable_qos(), result_service: reliable_qos(), cancel_service: reliable_qos(), feedback_publisher: reliable_qos(), status_publisher: status }
}

/// The QoS of `/clock`.
pub fn clock_qos() -> QosProfile {
    QosProfile::subscription_default().reliability_best_effort().history(History::KeepLast { depth: 1 })
}

/// The DDS domain: `--domain-id`, else `ROS_DOMAIN_ID`, else 0 (as every ROS 2 node).
pub fn domain_id(flag: Option<u16>) -> Result<u16> {
    let id = match flag {
        Some(d) => d,
        None => match std::env::var("ROS_DOMAIN_ID") {
            Ok(v) if !v.trim().is_empty() => v.trim().parse().with_context(|| format!("ROS_DOMAIN_ID={v}: not a domain id"))?,
            _ => 0,
        },
    };
    // RTPS's port mapping holds domains 0..=232 (ROS 2's documented range).
    if id > 232 {
        bail!("domain id {id}: must be in 0..=232");
    }
    Ok(id)
}

/// A ROS 2 namespace as given on the command line (`robot_1`, `/robot_1`, or empty for
/// none) in its absolute form (`/robot_1`, `/`).
pub fn namespace(ns: &str) -> Result<String> {
    let trimmed = ns.trim_matches('/');
    if trimmed.is_empty() {
        return Ok("/".into());
    }
    for token in trimmed.split('/') {
        let ok = token.chars().next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_') && token.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
        if !ok {
            bail!("namespace {ns:?}: each part must start with a letter or '_' and hold only letters, digits and '_'");
        }
    }
    Ok(format!("/{trimmed}"))
}

/// The full name of topic `name` under namespace `ns` (absolute, [`namespace`]):
/// `/robot_1/scan`, or `/clock` under `/`.
pub fn full_name(ns: &str, name: &str) -> String {
    if ns == "/" { format!("/{name}") } else { format!("{ns}/{name}") }
}

/// A node `name` in `ns` (absolute, [`namespace`]) on its own DDS participant of `domain`.
pub fn node(domain: u16, ns: &str, name: &str) -> Result<Node> {
    let context = Context::with_options(ContextOptions::new().domain_id(domain)).context("cannot start a DDS participant")?;
    let node_name = NodeName::new(ns, name).with_context(|| format!("node name {ns}/{name}"))?;
    context.new_node(node_name, NodeOptions::new()).with_context(|| format!("cannot create the node {ns}/{name}"))
}

/// The topic `name` under namespace `ns` (absolute) for messages `M`.
pub fn topic<M: RosMessage>(node: &Node, ns: &str, name: &str, qos: &QosProfile) -> Result<Topic> {
    let full = Name::new(ns, name).with_context(|| format!("topic {ns}/{name}"))?;
    let (pkg, ty) = M::TYPE;
    node.create_topic(&full, MessageTypeName::new(pkg, ty), qos).with_context(|| format!("cannot create the topic {ns}/{name}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn namespaces_and_domains_are_checked() {
        assert_eq!(namespace("robot_1").expect("ok"), "/robot_1");
        assert_eq!(namespace("/team/robot_2/").expect("ok"), "/team/robot_2");
        assert_eq!(namespace("").expect("ok"), "/");
        assert_eq!(full_name("/robot_1", "scan"), "/robot_1/scan");
        assert_eq!(full_name("/", "clock"), "/clock");
        assert!(namespace("robot-1").is_err());
        assert!(namespace("1robot").is_err());
        assert_eq!(domain_id(Some(7)).expect("ok"), 7);
        assert!(domain_id(Some(233)).is_err());
    }
}
