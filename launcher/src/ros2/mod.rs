//! yana on a ROS 2 robot (issue #32, in progress): the pure parts of the drive node so far.
//!
//! - [`scan`]: any `sensor_msgs/msg/LaserScan` as the network's 20 lidar sectors (REP 103
//!   frames, REP 117 readings);
//! - [`follow`]: a `nav_msgs/msg/Path` as the policy's goal, the next waypoint beyond a
//!   lookahead;
//! - [`msgs`]: the ROS 2 messages it reads and writes, in their CDR layout.

pub mod follow;
pub mod msgs;
pub mod scan;
