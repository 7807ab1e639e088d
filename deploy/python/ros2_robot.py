#!/usr/bin/env python3
"""A robot played by Cyclone DDS (the PyPI `cyclonedds` package, not yana's DDS) for
`launcher drive`: it publishes LaserScan, Odometry and a goal with ROS 2's DDS type names and
QoS (`sensor_msgs::msg::dds_::LaserScan_` on `rt/<ns>/scan`, ...) and the neighbours' Odometry,
and takes the node's `cmd_vel`.

    ros2_robot.py CASES.json OUT.json

CASES.json: {"domain": D, "ns": "robot_1", "neighbours": ["robot_2", ...], "goal": [x, y],
"cases": [{"stamp": s, "own": [x, y, yaw], "neighbours": [[x, y, yaw, v, w], ...] (the first
len of the list above), "scan": {"angle_min", "angle_increment", "range_min", "range_max",
"ranges"}}, ...]}. Ranges may be the strings "nan", "inf", "-inf".

OUT.json: {"twists": [[linear.x, angular.z], ...] (one per case), "stop_after_s": seconds from
the last scan sent to a zero Twist, "stop": [linear.x, angular.z]}.
"""
import json
import os
import sys
import time
from dataclasses import dataclass, field

import cyclonedds.idl.annotations as annotate
from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import array, float32, float64, int32, sequence, uint32
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration


# ROS 2 messages as their DDS types: @final (plain CDR, what ROS 2 RMWs use).
@dataclass
@annotate.final
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32 = 0
    nanosec: uint32 = 0


@dataclass
@annotate.final
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
@annotate.final
class LaserScan(IdlStruct, typename="sensor_msgs::msg::dds_::LaserScan_"):
    header: Header = field(default_factory=Header)
    angle_min: float32 = 0.0
    angle_max: float32 = 0.0
    angle_increment: float32 = 0.0
    time_increment: float32 = 0.0
    scan_time: float32 = 0.0
    range_min: float32 = 0.0
    range_max: float32 = 0.0
    ranges: sequence[float32] = field(default_factory=list)
    intensities: sequence[float32] = field(default_factory=list)


@dataclass
@annotate.final
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
@annotate.final
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
@annotate.final
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0
    w: float64 = 1.0


@dataclass
@annotate.final
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point = field(default_factory=Point)
    orientation: Quaternion = field(default_factory=Quaternion)


@dataclass
@annotate.final
class PoseWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::PoseWithCovariance_"):
    pose: Pose = field(default_factory=Pose)
    covariance: array[float64, 36] = field(default_factory=lambda: [0.0] * 36)


@dataclass
@annotate.final
class Twist(IdlStruct, typename="geometry_msgs::msg::dds_::Twist_"):
    linear: Vector3 = field(default_factory=Vector3)
    angular: Vector3 = field(default_factory=Vector3)


@dataclass
@annotate.final
class TwistWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::TwistWithCovariance_"):
    twist: Twist = field(default_factory=Twist)
    covariance: array[float64, 36] = field(default_factory=lambda: [0.0] * 36)


@dataclass
@annotate.final
class Odometry(IdlStruct, typename="nav_msgs::msg::dds_::Odometry_"):
    header: Header = field(default_factory=Header)
    child_frame_id: str = ""
    pose: PoseWithCovariance = field(default_factory=PoseWithCovariance)
    twist: TwistWithCovariance = field(default_factory=TwistWithCovariance)


@dataclass
@annotate.final
class PoseStamped(IdlStruct, typename="geometry_msgs::msg::dds_::PoseStamped_"):
    header: Header = field(default_factory=Header)
    pose: Pose = field(default_factory=Pose)


def stamp_of(s):
    sec = int(s)
    return Time(sec=sec, nanosec=int(round((s - sec) * 1e9)))


def odom(ns, x, y, yaw, v, w, s):
    import math

    o = Odometry(header=Header(stamp=stamp_of(s), frame_id="map"), child_frame_id=ns + "/base_link")
    o.pose.pose.position = Point(x=x, y=y)
    o.pose.pose.orientation = Quaternion(z=math.sin(yaw / 2), w=math.cos(yaw / 2))
    o.twist.twist.linear = Vector3(x=v)
    o.twist.twist.angular = Vector3(z=w)
    return o


def wait_matched(what, entities, matched, timeout_s=30.0):
    start = time.monotonic()
    while not all(len(matched(e)) > 0 for e in entities):
        if time.monotonic() - start > timeout_s:
            sys.exit(f"ros2_robot: {what} did not match the drive node within {timeout_s} s")
        time.sleep(0.05)


# Discovery also by unicast to this host's well-known ports, so that the robot finds the node
# on a machine whose network has no multicast (RustDDS announces itself to localhost too).
# A CYCLONEDDS_URI already set wins.
LOCAL_PEERS = (
    "<CycloneDDS><Domain Id='any'><Discovery><Peers><Peer Address='127.0.0.1'/></Peers>"
    "<ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>30</MaxAutoParticipantIndex>"
    "</Discovery></Domain></CycloneDDS>"
)


def main():
    os.environ.setdefault("CYCLONEDDS_URI", LOCAL_PEERS)
    spec = json.load(open(sys.argv[1]))
    ns = spec["ns"]
    dp = DomainParticipant(spec["domain"])
    sensor = Qos(Policy.Reliability.BestEffort, Policy.Durability.Volatile, Policy.History.KeepLast(5))
    reliable = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.Durability.Volatile, Policy.History.KeepLast(10))
    scan_w = DataWriter(dp, Topic(dp, f"rt/{ns}/scan", LaserScan), qos=sensor)
    odom_w = DataWriter(dp, Topic(dp, f"rt/{ns}/odom", Odometry), qos=reliable)
    goal_w = DataWriter(dp, Topic(dp, f"rt/{ns}/goal_pose", PoseStamped), qos=reliable)
    neighbour_w = [DataWriter(dp, Topic(dp, f"rt/{n}/odom", Odometry), qos=reliable) for n in spec["neighbours"]]
    cmd_r = DataReader(dp, Topic(dp, f"rt/{ns}/cmd_vel", Twist), qos=reliable)
    wait_matched("the writers", [scan_w, odom_w, goal_w] + neighbour_w, lambda w: w.get_matched_subscriptions())
    wait_matched("cmd_vel", [cmd_r], lambda r: r.get_matched_publications())
    time.sleep(0.3)

    goal = PoseStamped(header=Header(frame_id="map"))
    goal.pose.position = Point(x=spec["goal"][0], y=spec["goal"][1])
    goal_w.write(goal)
    time.sleep(0.2)

    # A malformed scan first (no angle increment): the node must drop it, say so, go on.
    scan_w.write(LaserScan(header=Header(frame_id=ns + "/base_scan"), angle_increment=0.0, range_max=10.0, ranges=[1.0] * 10))
    time.sleep(0.1)

    twists = []
    for case in spec["cases"]:
        s = case["stamp"]
        for w, n, (x, y, yaw, v, om) in zip(neighbour_w, spec["neighbours"], case["neighbours"]):
            w.write(odom(n, x, y, yaw, v, om, s))
        x, y, yaw = case["own"]
        odom_w.write(odom(ns, x, y, yaw, 0.0, 0.0, s))
        time.sleep(0.1)
        sc = case["scan"]
        ranges = [float(r) for r in sc["ranges"]]
        n = len(ranges)
        msg = LaserScan(
            header=Header(stamp=stamp_of(s), frame_id=ns + "/base_scan"),
            angle_min=sc["angle_min"],
            angle_max=sc["angle_min"] + (n - 1) * sc["angle_increment"],
            angle_increment=sc["angle_increment"],
            scan_time=0.1,
            range_min=sc["range_min"],
            range_max=sc["range_max"],
            ranges=ranges,
        )
        answer = None
        deadline = time.monotonic() + 10.0
        while answer is None and time.monotonic() < deadline:
            # Best effort: a scan lost on the way is sent again (same stamp: the same answer).
            scan_w.write(msg)
            last_scan = time.monotonic()
            until = time.monotonic() + 0.5
            while answer is None and time.monotonic() < until:
                got = cmd_r.take(N=16)
                if got:
                    answer = got[-1]
                time.sleep(0.005)
        if answer is None:
            sys.exit(f"ros2_robot: no cmd_vel for the scan at {s} s")
        twists.append([answer.linear.x, answer.angular.z])
        time.sleep(0.05)
        cmd_r.take(N=16)

    # The scans stop; odometry goes on. The node must stop the robot: measured from the last
    # scan sent.
    last = last_scan
    stop, stop_after = None, None
    while time.monotonic() - last < 3.0 and stop is None:
        x, y, yaw = spec["cases"][-1]["own"]
        odom_w.write(odom(ns, x, y, yaw, 0.0, 0.0, spec["cases"][-1]["stamp"] + time.monotonic() - last))
        for t in cmd_r.take(N=16):
            if t.linear.x == 0.0 and t.angular.z == 0.0:
                stop, stop_after = [t.linear.x, t.angular.z], time.monotonic() - last
        time.sleep(0.02)
    json.dump({"twists": twists, "stop": stop, "stop_after_s": stop_after}, open(sys.argv[2], "w"))


if __name__ == "__main__":
    main()
