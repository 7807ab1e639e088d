#!/usr/bin/env python3
"""Nav2's behaviour tree as the drive node meets it, played by Cyclone DDS (the PyPI
`cyclonedds` package, not yana's DDS): a `follow_path` action client on ROS 2's action wire
format as rmw_cyclonedds_cpp lays it out (the `send_goal`, `get_result` and `cancel_goal`
services on `rq/<ns>/follow_path/_action/<service>Request` and `rr/...Reply`, each sample led
by the client's 8-byte GUID and a sequence number; the `feedback` and `status` topics), with
ROS 2's action QoS. It also plays the localiser (`map→odom` on `/tf`), and with `"relay"` the
velocity smoother (a `TwistStamped` on `cmd_vel_nav` goes on as a `Twist` on `cmd_vel`).

    nav2_bt.py SPEC.json OUT.json

SPEC.json: {"domain": D, "ns": "robot_1", "phase": "follow" | "cancel", "map_to_odom":
[x, y, yaw], "path": [[x, y], ...] (in map), "decoy": [[x, y], ...], "relay": bool}, or
{"domain": D, "phase": "plans", "robots": ["robot_1", ...]}.

- "follow": sends the decoy path, waits for its feedback, sends the path (which replaces the
  decoy: the decoy's result must be ABORTED), waits for the path's result.
- "cancel": sends the path, waits until the robot moves, cancels it (result CANCELED, a zero
  command); sends it again, waits until the robot moves, stops publishing `/tf` (the node must
  stop the robot), then publishes it again (it must drive again).
- "plans": for each robot, as Nav2's navigator does with its planner's path: takes the
  robot's `plan` (`sim --ros2 --waypoints` publishes it) and sends it as a `follow_path` goal;
  waits for every result. No `/tf` (everything is in `map`).

OUT.json: what it saw (statuses, results, feedback, the commands and when).
"""
import json
import math
import os
import signal
import sys
import time
import uuid
from dataclasses import dataclass, field

import cyclonedds.idl.annotations as annotate
from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import array, float32, int8, int64, sequence, uint8, uint16, uint64
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from ros2_robot import LOCAL_PEERS, Header, Point, PoseStamped, Quaternion, Time, Twist, Vector3, stamp_of, wait_matched


@dataclass
@annotate.final
class UUID(IdlStruct, typename="unique_identifier_msgs::msg::dds_::UUID_"):
    uuid: array[uint8, 16] = field(default_factory=lambda: [0] * 16)


@dataclass
@annotate.final
class GoalInfo(IdlStruct, typename="action_msgs::msg::dds_::GoalInfo_"):
    goal_id: UUID = field(default_factory=UUID)
    stamp: Time = field(default_factory=Time)


@dataclass
@annotate.final
class GoalStatus(IdlStruct, typename="action_msgs::msg::dds_::GoalStatus_"):
    goal_info: GoalInfo = field(default_factory=GoalInfo)
    status: int8 = 0


@dataclass
@annotate.final
class GoalStatusArray(IdlStruct, typename="action_msgs::msg::dds_::GoalStatusArray_"):
    status_list: sequence[GoalStatus] = field(default_factory=list)


@dataclass
@annotate.final
class Path(IdlStruct, typename="nav_msgs::msg::dds_::Path_"):
    header: Header = field(default_factory=Header)
    poses: sequence[PoseStamped] = field(default_factory=list)


@dataclass
@annotate.final
class FollowPathGoal(IdlStruct, typename="nav2_msgs::action::dds_::FollowPath_Goal_"):
    path: Path = field(default_factory=Path)
    controller_id: str = ""
    goal_checker_id: str = ""
    progress_checker_id: str = ""


# A service sample as rmw_cyclonedds_cpp writes it: {uint64 guid; int64 seq} before the fields.
@dataclass
@annotate.final
class SendGoalRequest(IdlStruct, typename="nav2_msgs::action::dds_::FollowPath_SendGoal_Request_"):
    client_guid: uint64 = 0
    seq: int64 = 0
    goal_id: UUID = field(default_factory=UUID)
    goal: FollowPathGoal = field(default_factory=FollowPathGoal)


@dataclass
@annotate.final
class SendGoalResponse(IdlStruct, typename="nav2_msgs::action::dds_::FollowPath_SendGoal_Response_"):
    client_guid: uint64 = 0
    seq: int64 = 0
    accepted: bool = False
    stamp: Time = field(default_factory=Time)


@dataclass
@annotate.final
class GetResultRequest(IdlStruct, typename="nav2_msgs::action::dds_::FollowPath_GetResult_Request_"):
    client_guid: uint64 = 0
    seq: int64 = 0
    goal_id: UUID = field(default_factory=UUID)


@dataclass
@annotate.final
class Empty(IdlStruct, typename="std_msgs::msg::dds_::Empty_"):
    structure_needs_at_least_one_member: uint8 = 0


@dataclass
@annotate.final
class FollowPathResult(IdlStruct, typename="nav2_msgs::action::dds_::FollowPath_Result_"):
    result: Empty = field(default_factory=Empty)
    error_code: uint16 = 0
    error_msg: str = ""


@dataclass
@annotate.final
class GetResultResponse(IdlStruct, typename="nav2_msgs::action::dds_::FollowPath_GetResult_Response_"):
    client_guid: uint64 = 0
    seq: int64 = 0
    status: int8 = 0
    result: FollowPathResult = field(default_factory=FollowPathResult)


@dataclass
@annotate.final
class CancelGoalRequest(IdlStruct, typename="action_msgs::srv::dds_::CancelGoal_Request_"):
    client_guid: uint64 = 0
    seq: int64 = 0
    goal_info: GoalInfo = field(default_factory=GoalInfo)


@dataclass
@annotate.final
class CancelGoalResponse(IdlStruct, typename="action_msgs::srv::dds_::CancelGoal_Response_"):
    client_guid: uint64 = 0
    seq: int64 = 0
    return_code: int8 = 0
    goals_canceling: sequence[GoalInfo] = field(default_factory=list)


@dataclass
@annotate.final
class FollowPathFeedback(IdlStruct, typename="nav2_msgs::action::dds_::FollowPath_Feedback_"):
    distance_to_goal: float32 = 0.0
    speed: float32 = 0.0


@dataclass
@annotate.final
class FeedbackMessage(IdlStruct, typename="nav2_msgs::action::dds_::FollowPath_FeedbackMessage_"):
    goal_id: UUID = field(default_factory=UUID)
    feedback: FollowPathFeedback = field(default_factory=FollowPathFeedback)


@dataclass
@annotate.final
class Transform(IdlStruct, typename="geometry_msgs::msg::dds_::Transform_"):
    translation: Vector3 = field(default_factory=Vector3)
    rotation: Quaternion = field(default_factory=Quaternion)


@dataclass
@annotate.final
class TransformStamped(IdlStruct, typename="geometry_msgs::msg::dds_::TransformStamped_"):
    header: Header = field(default_factory=Header)
    child_frame_id: str = ""
    transform: Transform = field(default_factory=Transform)


@dataclass
@annotate.final
class TFMessage(IdlStruct, typename="tf2_msgs::msg::dds_::TFMessage_"):
    transforms: sequence[TransformStamped] = field(default_factory=list)


@dataclass
@annotate.final
class TwistStamped(IdlStruct, typename="geometry_msgs::msg::dds_::TwistStamped_"):
    header: Header = field(default_factory=Header)
    twist: Twist = field(default_factory=Twist)


STATUS = {0: "UNKNOWN", 1: "ACCEPTED", 2: "EXECUTING", 3: "CANCELING", 4: "SUCCEEDED", 5: "CANCELED", 6: "ABORTED"}


class BehaviourTree:
    def __init__(self, spec):
        self.spec = spec
        ns = spec["ns"]
        dp = DomainParticipant(spec["domain"])
        self.dp = dp
        services = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.Durability.Volatile, Policy.History.KeepLast(10))
        status_qos = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.Durability.TransientLocal, Policy.History.KeepLast(1))
        tf_qos = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.Durability.Volatile, Policy.History.KeepLast(100))
        base = f"{ns}/follow_path/_action"
        self.guid = int.from_bytes(os.urandom(8), "little")
        self.seq = 0
        self.w = {}
        self.r = {}
        for name, req, rep in [("send_goal", SendGoalRequest, SendGoalResponse), ("get_result", GetResultRequest, GetResultResponse), ("cancel_goal", CancelGoalRequest, CancelGoalResponse)]:
            self.w[name] = DataWriter(dp, Topic(dp, f"rq/{base}/{name}Request", req), qos=services)
            self.r[name] = DataReader(dp, Topic(dp, f"rr/{base}/{name}Reply", rep), qos=services)
        self.feedback_r = DataReader(dp, Topic(dp, f"rt/{base}/feedback", FeedbackMessage), qos=services)
        self.status_r = DataReader(dp, Topic(dp, f"rt/{base}/status", GoalStatusArray), qos=status_qos)
        self.tf_w = DataWriter(dp, Topic(dp, "rt/tf", TFMessage), qos=tf_qos)
        self.relay = spec.get("relay", False)
        if self.relay:
            self.cmd_r = DataReader(dp, Topic(dp, f"rt/{ns}/cmd_vel_nav", TwistStamped), qos=services)
            self.cmd_w = DataWriter(dp, Topic(dp, f"rt/{ns}/cmd_vel", Twist), qos=services)
        else:
            self.cmd_r = DataReader(dp, Topic(dp, f"rt/{ns}/cmd_vel", Twist), qos=services)
        self.tf_on = "map_to_odom" in spec
        self.last_tf = 0.0
        self.t0 = time.monotonic()
        self.commands = []  # [t, v, w, frame]
        self.feedback = {}  # goal hex -> [[t, d, speed]]
        self.statuses = {}  # goal hex -> [status names in order seen]
        self.replies = {}  # (service, seq) -> reply
        self.log = []

    def now(self):
        return time.monotonic() - self.t0

    def say(self, what):
        self.log.append([round(self.now(), 3), what])

    def pump(self):
        """Everything that arrived, and `/tf` at 20 Hz while it is on."""
        if self.tf_on and time.monotonic() - self.last_tf > 0.05:
            x, y, yaw = self.spec["map_to_odom"]
            t = TransformStamped(header=Header(stamp=stamp_of(time.time()), frame_id="map"), child_frame_id="odom")
            t.transform.translation = Vector3(x=x, y=y)
            t.transform.rotation = Quaternion(z=math.sin(yaw / 2), w=math.cos(yaw / 2))
            self.tf_w.write(TFMessage(transforms=[t]))
            self.last_tf = time.monotonic()
        for m in self.cmd_r.take(N=64):
            tw = m.twist if self.relay else m
            frame = m.header.frame_id if self.relay else ""
            self.commands.append([round(self.now(), 3), tw.linear.x, tw.angular.z, frame])
            if self.relay:
                self.cmd_w.write(Twist(linear=Vector3(x=tw.linear.x), angular=Vector3(z=tw.angular.z)))
        for m in self.feedback_r.take(N=64):
            key = bytes(m.goal_id.uuid).hex()
            self.feedback.setdefault(key, []).append([round(self.now(), 3), m.feedback.distance_to_goal, m.feedback.speed])
        for m in self.status_r.take(N=16):
            for s in m.status_list:
                key = bytes(s.goal_info.goal_id.uuid).hex()
                seen = self.statuses.setdefault(key, [])
                name = STATUS.get(s.status, str(s.status))
                if not seen or seen[-1] != name:
                    seen.append(name)
        for name, r in self.r.items():
            for m in r.take(N=16):
                if m.client_guid == self.guid:
                    self.replies[(name, m.seq)] = m

    def wait(self, what, cond, timeout_s):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            self.pump()
            got = cond()
            if got:
                return got
            time.sleep(0.01)
        self.finish(error=f"timed out after {timeout_s} s waiting for {what}")

    def call(self, name, request, timeout_s=10.0):
        self.seq += 1
        request.client_guid, request.seq = self.guid, self.seq
        self.w[name].write(request)
        seq = self.seq
        return self.wait(f"the {name} reply", lambda: self.replies.pop((name, seq), None), timeout_s)

    def path_msg(self, points):
        header = Header(stamp=stamp_of(time.time()), frame_id="map")
        poses = [PoseStamped(header=header) for _ in points]
        for p, (x, y) in zip(poses, points):
            p.pose.position = Point(x=x, y=y)
        return Path(header=header, poses=poses)

    def send_goal(self, points, controller_id="FollowPath"):
        gid = uuid.uuid4().bytes
        goal = FollowPathGoal(path=self.path_msg(points), controller_id=controller_id, goal_checker_id="general_goal_checker", progress_checker_id="progress_checker")
        reply = self.call("send_goal", SendGoalRequest(goal_id=UUID(uuid=list(gid)), goal=goal))
        self.say(f"goal {gid.hex()} of {len(points)} waypoints: accepted={reply.accepted}")
        return gid, reply.accepted

    def result(self, gid, timeout_s):
        reply = self.call("get_result", GetResultRequest(goal_id=UUID(uuid=list(gid))), timeout_s)
        r = {"status": STATUS.get(reply.status, str(reply.status)), "error_code": reply.result.error_code, "error_msg": reply.result.error_msg}
        self.say(f"result of {gid.hex()}: {r}")
        return r

    def moving_feedback(self, gid, n):
        return lambda: len([f for f in self.feedback.get(gid.hex(), []) if f[2] > 0.0]) >= n

    def finish(self, error=None, **out):
        out.update({"error": error, "commands": self.commands, "feedback": self.feedback, "statuses": self.statuses, "log": self.log})
        json.dump(out, open(sys.argv[2], "w"))
        sys.exit(f"nav2_bt: {error}" if error else 0)


def plans(spec):
    """Each robot's `plan` as its `follow_path` goal; every result."""
    bts = [BehaviourTree(dict(spec, ns=ns)) for ns in spec["robots"]]
    reliable = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.Durability.Volatile, Policy.History.KeepLast(10))
    plan_r = [DataReader(bt.dp, Topic(bt.dp, f"rt/{bt.spec['ns']}/plan", Path), qos=reliable) for bt in bts]
    for bt in bts:
        wait_matched("the requests", list(bt.w.values()), lambda w: w.get_matched_subscriptions(), 60.0)
        wait_matched("the replies", list(bt.r.values()), lambda r: r.get_matched_publications(), 60.0)
    goals = [None] * len(bts)
    deadline = time.monotonic() + 60.0
    while any(g is None for g in goals):
        if time.monotonic() > deadline:
            bts[0].finish(error="no plan for every robot within 60 s")
        for k, (bt, r) in enumerate(zip(bts, plan_r)):
            got = r.take(N=16)
            if got and goals[k] is None:
                points = [[p.pose.position.x, p.pose.position.y] for p in got[-1].poses]
                goals[k] = bt.send_goal(points)[0]
        time.sleep(0.01)
    results = {}
    # A robot whose episode ended without reaching its goal never gets a result: whoever runs
    # the simulator stops this script with SIGTERM once it is done, and the results so far
    # are written.
    signal.signal(signal.SIGTERM, lambda *_: bts[0].finish(results=results))
    pending = {bt.spec["ns"]: (bt, g) for bt, g in zip(bts, goals)}
    # Ask for every result, then wait for all of them (each robot ends on its own).
    asked = {}
    for ns, (bt, g) in pending.items():
        bt.seq += 1
        bt.w["get_result"].write(GetResultRequest(client_guid=bt.guid, seq=bt.seq, goal_id=UUID(uuid=list(g))))
        asked[ns] = bt.seq
    deadline = time.monotonic() + 300.0
    while len(results) < len(pending):
        if time.monotonic() > deadline:
            bts[0].finish(error=f"results for {sorted(results)} only, within 300 s", results=results)
        for ns, (bt, g) in pending.items():
            bt.pump()
            reply = bt.replies.pop(("get_result", asked[ns]), None)
            if reply is not None:
                results[ns] = {"status": STATUS.get(reply.status, str(reply.status)), "error_code": reply.result.error_code}
        time.sleep(0.01)
    bts[0].finish(results=results)


def main():
    os.environ.setdefault("CYCLONEDDS_URI", LOCAL_PEERS)
    spec = json.load(open(sys.argv[1]))
    if spec["phase"] == "plans":
        return plans(spec)
    bt = BehaviourTree(spec)
    wait_matched("the requests", list(bt.w.values()), lambda w: w.get_matched_subscriptions(), 60.0)
    wait_matched("the replies and feedback", list(bt.r.values()) + [bt.feedback_r], lambda r: r.get_matched_publications(), 60.0)
    bt.wait("/tf to settle", lambda: bt.now() > 0.5, 5.0)
    out = {}
    if spec["phase"] == "follow":
        # A goal for another controller is aborted at once; the robot is not sent anywhere.
        wrong, accepted = bt.send_goal(spec["path"], controller_id="RegulatedPurePursuit")
        out["wrong_controller"] = dict(bt.result(wrong, 10.0), accepted=accepted)
        decoy, _ = bt.send_goal(spec["decoy"])
        bt.wait("the decoy's feedback", bt.moving_feedback(decoy, 3), 60.0)
        goal, _ = bt.send_goal(spec["path"])
        out["decoy"] = bt.result(decoy, 10.0)
        out["goal"] = bt.result(goal, 180.0)
        bt.wait("the status of the end", lambda: "SUCCEEDED" in bt.statuses.get(goal.hex(), []), 5.0)
        out["ids"] = {"decoy": decoy.hex(), "goal": goal.hex()}
    else:
        goal, _ = bt.send_goal(spec["path"])
        bt.wait("the robot to move", bt.moving_feedback(goal, 5), 60.0)
        cancel = bt.call("cancel_goal", CancelGoalRequest(goal_info=GoalInfo(goal_id=UUID(uuid=list(goal)))))
        out["cancel_at"] = bt.now()
        out["cancel"] = {"return_code": cancel.return_code, "canceling": [bytes(g.goal_id.uuid).hex() for g in cancel.goals_canceling]}
        out["canceled"] = bt.result(goal, 10.0)
        bt.wait("a zero command after the cancel", lambda: any(c[0] >= out["cancel_at"] and c[1] == 0.0 and c[2] == 0.0 for c in bt.commands), 5.0)
        again, _ = bt.send_goal(spec["path"])
        bt.wait("the robot to move again", bt.moving_feedback(again, 5), 60.0)
        bt.tf_on = False
        out["tf_off_at"] = bt.now()
        bt.say("/tf stops")
        bt.wait("a stop for the stale transform", lambda: any(c[0] >= out["tf_off_at"] and c[1] == 0.0 and c[2] == 0.0 for c in bt.commands), 10.0)
        bt.wait("2 s without /tf", lambda: bt.now() > out["tf_off_at"] + 2.0, 5.0)
        bt.tf_on = True
        out["tf_on_at"] = bt.now()
        bt.say("/tf again")
        bt.wait("driving again", lambda: any(c[0] >= out["tf_on_at"] and c[1] != 0.0 for c in bt.commands), 10.0)
    bt.finish(**out)


if __name__ == "__main__":
    main()
