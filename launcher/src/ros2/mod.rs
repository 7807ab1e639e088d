//! yana on a ROS 2 robot: `launcher drive` (a node per robot, over DDS in pure Rust: RustDDS
//! through `ros2-client`, no installed ROS) and `launcher sim --ros2` (the simulator as a
//! robot team on the same topics).
//!
//! - [`topics`]: every topic, its type and QoS, the DDS participant and domain;
//! - [`msgs`]: the ROS 2 messages, in their CDR layout, with their `.msg` schemas;
//! - [`scan`]: any `sensor_msgs/msg/LaserScan` as the 20 lidar sectors (REP 103 frames,
//!   REP 117 readings);
//! - [`pilot`]: the node's decisions, pure: messages in, one command per control period out,
//!   and when to stop;
//! - [`tf`]: `/tf` and `/tf_static`, frames in the plane;
//! - [`follow_path`]: Nav2's `follow_path` action, its goals and answers, pure;
//! - [`drive`]: the node worker (subscriptions, poll loop, shutdown);
//! - [`sim_bridge`]: `sim --ros2`, the simulator stepping in lockstep with the nodes;
//! - [`recording`]: what a node or the simulator sent and received, as MCAP.

pub mod drive;
pub mod follow_path;
pub mod msgs;
pub mod pilot;
pub mod recording;
pub mod scan;
pub mod sim_bridge;
pub mod tf;
pub mod topics;
