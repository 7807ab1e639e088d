//! Nav2's `follow_path` action (`nav2_msgs/action/FollowPath`, Jazzy and later), served the
//! way Nav2's controller server serves it, so that Nav2's behaviour tree can drive the robot
//! through the drive node. Pure: the goals, their states and the answers owed; the node
//! ([`super::drive`]) moves them over DDS (ROS 2's action wire format: the `send_goal`,
//! `cancel_goal` and `get_result` services under `<action>/_action/`, the `feedback` and
//! `status` topics).
//!
//! As in Nav2 (`nav2_util::SimpleActionServer`, `nav2_controller::ControllerServer`):
//! - every goal is accepted; one that cannot be followed (an empty path, an unknown
//!   `controller_id`) is then aborted with its error code;
//! - a new goal replaces the one in progress (the behaviour tree sends the path again on every
//!   replan): the old one ends ABORTED with an empty result, the robot keeps driving on the new
//!   path;
//! - a cancel of the goal in progress ends it CANCELED (the node stops the robot);
//! - the goal in progress ends SUCCEEDED when the robot is within the goal tolerance of the
//!   path's end (yana's goal checker: the model's `goal_threshold`, no heading), error code
//!   `NONE`.
//!
//! A `get_result` request for a goal in progress is answered when it ends; for one that has
//! ended, at once (the last [`KEPT`] ended goals are remembered, as ROS 2 keeps results for a
//! while); for one never seen, with status UNKNOWN.

use super::msgs::Path;
use ros2_client::action::{CancelGoalResponse, GetResultResponse, GoalId, GoalInfo, GoalStatusEnum};
use ros2_client::action_msgs::{CancelGoalResponseEnum, GoalStatus, GoalStatusArray};
use ros2_client::builtin_interfaces::Time;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// The action's type.
pub const ACTION_TYPE: (&str, &str) = ("nav2_msgs", "FollowPath");

/// How many ended goals are remembered for late `get_result` requests and the status topic.
pub const KEPT: usize = 16;

/// `nav2_msgs/action/FollowPath` goal.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FollowPathGoal {
    /// The path, in any frame the node can look up on `/tf`.
    pub path: Path,
    /// The controller plugin to follow it with (empty: the default one).
    pub controller_id: String,
    /// The goal checker plugin (yana has one: the model's `goal_threshold`).
    pub goal_checker_id: String,
    /// The progress checker plugin (yana has none).
    pub progress_checker_id: String,
}
impl ros2_client::Message for FollowPathGoal {}

/// `std_msgs/Empty` (CDR needs a byte where a struct has no field).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Empty {
    /// Always 0.
    pub structure_needs_at_least_one_member: u8,
}

/// `nav2_msgs/action/FollowPath` result.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FollowPathResult {
    /// Nothing.
    pub result: Empty,
    /// [`error_code`]: `NONE` on success.
    pub error_code: u16,
    /// What went wrong, for a person.
    pub error_msg: String,
}
impl ros2_client::Message for FollowPathResult {}

/// `nav2_msgs/action/FollowPath` feedback.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FollowPathFeedback {
    /// Along the path from the robot to its end, metres.
    pub distance_to_goal: f32,
    /// The commanded speed, m/s.
    pub speed: f32,
}
impl ros2_client::Message for FollowPathFeedback {}

/// The result's error codes (`FollowPath.action`).
pub mod error_code {
    /// Success.
    pub const NONE: u16 = 0;
    /// Anything else.
    pub const UNKNOWN: u16 = 100;
    /// `controller_id` names no controller of this node.
    pub const INVALID_CONTROLLER: u16 = 101;
    /// A transform was missing or stale.
    pub const TF_ERROR: u16 = 102;
    /// The path is empty or not finite.
    pub const INVALID_PATH: u16 = 103;
}

/// What the node must do about a new goal.
#[derive(Clone, Debug, PartialEq)]
pub enum Start {
    /// Follow its path (the goal in progress, if any, has been replaced).
    Follow,
    /// Nothing: it was aborted at once with this code and message.
    Aborted(u16, String),
}

#[derive(Clone, Debug)]
struct Ended {
    info: GoalInfo,
    status: GoalStatusEnum,
    result: FollowPathResult,
}

/// The action's goals: the one in progress, the ended ones, the result requests waiting.
/// `R` is the request id an answer goes back to.
pub struct Goals<R> {
    controller_id: String,
    current: Option<GoalInfo>,
    ended: VecDeque<Ended>,
    waiting: Vec<(R, GoalId)>,
    answers: Vec<(R, GetResultResponse<FollowPathResult>)>,
    changed: bool,
}

impl<R> Goals<R> {
    /// No goals yet; goals naming `controller_id` (or none) are followed.
    pub fn new(controller_id: &str) -> Self {
        Self { controller_id: controller_id.into(), current: None, ended: VecDeque::new(), waiting: Vec::new(), answers: Vec::new(), changed: false }
    }

    /// The goal in progress.
    pub fn current(&self) -> Option<GoalId> {
        self.current.as_ref().map(|g| g.goal_id)
    }

    /// A new goal `id` with `goal`, accepted at `stamp` (always accepted; see [`Start`]).
    pub fn goal(&mut self, id: GoalId, goal: &FollowPathGoal, stamp: Time) -> Start {
        let info = GoalInfo { goal_id: id, stamp };
        let why = if !goal.controller_id.is_empty() && goal.controller_id != self.controller_id {
            Some((error_code::INVALID_CONTROLLER, format!("FollowPath called with controller name {}, which does not exist here (this node is {})", goal.controller_id, self.controller_id)))
        } else if goal.path.poses.is_empty() {
            Some((error_code::INVALID_PATH, "the path is empty".to_string()))
        } else if goal.path.poses.iter().any(|p| !(p.pose.position.x.is_finite() && p.pose.position.y.is_finite())) {
            Some((error_code::INVALID_PATH, "the path has a waypoint that is not finite".to_string()))
        } else {
            None
        };
        match why {
            Some((code, msg)) => {
                // Accepted, then aborted: the goal in progress goes on.
                self.end(info, GoalStatusEnum::Aborted, code, msg.clone());
                Start::Aborted(code, msg)
            }
            None => {
                if let Some(old) = self.current.take() {
                    self.end(old, GoalStatusEnum::Aborted, error_code::NONE, String::new());
                }
                self.current = Some(info);
                self.changed = true;
                Start::Follow
            }
        }
    }

    /// A cancel request (`action_msgs/srv/CancelGoal`: a zero id cancels every goal accepted
    /// at or before the stamp, a zero stamp meaning any time). Returns the response and
    /// whether the goal in progress was canceled (the node then stops the robot).
    pub fn cancel(&mut self, request: &GoalInfo) -> (CancelGoalResponse, bool) {
        let all = request.goal_id == GoalId::ZERO;
        let by_time = |g: &GoalInfo| request.stamp != Time::ZERO && g.stamp <= request.stamp;
        let hits = self.current.as_ref().is_some_and(|g| (all && (request.stamp == Time::ZERO || by_time(g))) || g.goal_id == request.goal_id || (!all && by_time(g)));
        if hits {
            let g = self.current.take().expect("the goal in progress");
            self.end(g.clone(), GoalStatusEnum::Canceled, error_code::NONE, String::new());
            return (CancelGoalResponse { return_code: CancelGoalResponseEnum::None, goals_canceling: vec![g] }, true);
        }
        let code = if all {
            CancelGoalResponseEnum::Rejected
        } else if self.ended.iter().any(|e| e.info.goal_id == request.goal_id) {
            CancelGoalResponseEnum::GoalTerminated
        } else {
            CancelGoalResponseEnum::UnknownGoal
        };
        (CancelGoalResponse { return_code: code, goals_canceling: Vec::new() }, false)
    }

    /// The goal in progress ends with `status` (SUCCEEDED at the path's end, ABORTED with an
    /// error code), if there is one.
    pub fn finish(&mut self, status: GoalStatusEnum, code: u16, msg: String) {
        if let Some(g) = self.current.take() {
            self.end(g, status, code, msg);
        }
    }

    /// A `get_result` request `r` for goal `id`.
    pub fn result_request(&mut self, r: R, id: GoalId) {
        if self.current.as_ref().is_some_and(|g| g.goal_id == id) {
            self.waiting.push((r, id));
        } else if let Some(e) = self.ended.iter().find(|e| e.info.goal_id == id) {
            self.answers.push((r, GetResultResponse { status: e.status, result: e.result.clone() }));
        } else {
            self.answers.push((r, GetResultResponse { status: GoalStatusEnum::Unknown, result: FollowPathResult::default() }));
        }
    }

    /// The `get_result` answers now due.
    pub fn take_answers(&mut self) -> Vec<(R, GetResultResponse<FollowPathResult>)> {
        std::mem::take(&mut self.answers)
    }

    /// Every known goal's status, newest last, if any changed since the last call (what
    /// `status` carries; ROS 2 publishes it on every change).
    pub fn statuses_if_changed(&mut self) -> Option<GoalStatusArray> {
        if !std::mem::take(&mut self.changed) {
            return None;
        }
        let mut status_list: Vec<GoalStatus> = self.ended.iter().map(|e| GoalStatus { goal_info: e.info.clone(), status: e.status }).collect();
        if let Some(g) = &self.current {
            status_list.push(GoalStatus { goal_info: g.clone(), status: GoalStatusEnum::Executing });
        }
        Some(GoalStatusArray { status_list })
    }

    fn end(&mut self, info: GoalInfo, status: GoalStatusEnum, error_code: u16, error_msg: String) {
        let result = FollowPathResult { result: Empty::default(), error_code, error_msg };
        let (due, still): (Vec<_>, Vec<_>) = std::mem::take(&mut self.waiting).into_iter().partition(|(_, id)| *id == info.goal_id);
        self.waiting = still;
        self.answers.extend(due.into_iter().map(|(r, _)| (r, GetResultResponse { status, result: result.clone() })));
        self.ended.push_back(Ended { info, status, result });
        while self.ended.len() > KEPT {
            self.ended.pop_front();
        }
        self.changed = true;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros2::msgs::{Header, PoseStamped};

    fn path(n: usize) -> FollowPathGoal {
        FollowPathGoal { path: Path { header: Header { frame_id: "map".into(), ..Default::default() }, poses: (0..n).map(|i| PoseStamped::at(Header::default(), i as f64, 0.0)).collect() }, ..Default::default() }
    }

    fn status_of(a: &GoalStatusArray, id: GoalId) -> Option<GoalStatusEnum> {
        a.status_list.iter().find(|s| s.goal_info.goal_id == id).map(|s| s.status)
    }

    #[test]
    fn a_new_goal_replaces_the_one_in_progress_which_ends_aborted_and_the_new_one_succeeds() {
        let mut g: Goals<u32> = Goals::new("FollowPath");
        let (a, b) = (GoalId::new_random(), GoalId::new_random());
        assert_eq!(g.goal(a, &path(3), Time::new(1, 0)), Start::Follow);
        g.result_request(10, a);
        assert!(g.take_answers().is_empty(), "a result waits for its goal to end");
        assert_eq!(status_of(&g.statuses_if_changed().expect("changed"), a), Some(GoalStatusEnum::Executing));
        assert!(g.statuses_if_changed().is_none(), "nothing new");
        assert_eq!(g.goal(b, &FollowPathGoal { controller_id: "FollowPath".into(), ..path(4) }, Time::new(2, 0)), Start::Follow);
        assert_eq!(g.current(), Some(b));
        let answers = g.take_answers();
        assert_eq!(answers.len(), 1);
        assert_eq!((answers[0].0, answers[0].1.status, answers[0].1.result.error_code), (10, GoalStatusEnum::Aborted, error_code::NONE));
        g.result_request(11, b);
        g.finish(GoalStatusEnum::Succeeded, error_code::NONE, String::new());
        let answers = g.take_answers();
        assert_eq!((answers[0].0, answers[0].1.status), (11, GoalStatusEnum::Succeeded));
        let s = g.statuses_if_changed().expect("changed");
        assert_eq!((status_of(&s, a), status_of(&s, b)), (Some(GoalStatusEnum::Aborted), Some(GoalStatusEnum::Succeeded)));
        // Asked again after the end: answered at once; a goal never seen: UNKNOWN.
        g.result_request(12, b);
        g.result_request(13, GoalId::new_random());
        let answers = g.take_answers();
        assert_eq!((answers[0].1.status, answers[1].1.status), (GoalStatusEnum::Succeeded, GoalStatusEnum::Unknown));
    }

    #[test]
    fn an_empty_path_or_another_controller_is_aborted_with_its_code_and_the_goal_in_progress_goes_on() {
        let mut g: Goals<u32> = Goals::new("FollowPath");
        let a = GoalId::new_random();
        g.goal(a, &path(2), Time::new(1, 0));
        let empty = GoalId::new_random();
        assert!(matches!(g.goal(empty, &path(0), Time::new(2, 0)), Start::Aborted(error_code::INVALID_PATH, _)));
        let other = GoalId::new_random();
        let e = g.goal(other, &FollowPathGoal { controller_id: "RPP".into(), ..path(2) }, Time::new(2, 0));
        assert!(matches!(&e, Start::Aborted(error_code::INVALID_CONTROLLER, m) if m.contains("RPP")), "{e:?}");
        let mut nan = path(2);
        nan.path.poses[1].pose.position.y = f64::NAN;
        assert!(matches!(g.goal(GoalId::new_random(), &nan, Time::new(2, 0)), Start::Aborted(error_code::INVALID_PATH, _)));
        assert_eq!(g.current(), Some(a));
        g.result_request(1, empty);
        assert_eq!(g.take_answers()[0].1.result.error_code, error_code::INVALID_PATH);
    }

    #[test]
    fn a_cancel_ends_the_goal_in_progress_canceled_by_its_id_by_zero_id_or_by_time() {
        let mut g: Goals<u32> = Goals::new("FollowPath");
        let a = GoalId::new_random();
        g.goal(a, &path(2), Time::new(5, 0));
        let (r, stop) = g.cancel(&GoalInfo { goal_id: GoalId::new_random(), stamp: Time::ZERO });
        assert_eq!((r.return_code, stop), (CancelGoalResponseEnum::UnknownGoal, false));
        g.result_request(7, a);
        let (r, stop) = g.cancel(&GoalInfo { goal_id: a, stamp: Time::ZERO });
        assert_eq!((r.return_code, r.goals_canceling.len(), stop), (CancelGoalResponseEnum::None, 1, true));
        assert_eq!(g.take_answers()[0].1.status, GoalStatusEnum::Canceled);
        let (r, _) = g.cancel(&GoalInfo { goal_id: a, stamp: Time::ZERO });
        assert_eq!(r.return_code, CancelGoalResponseEnum::GoalTerminated);
        // Cancel all: with nothing in progress, rejected; with a goal, it goes.
        assert_eq!(g.cancel(&GoalInfo { goal_id: GoalId::ZERO, stamp: Time::ZERO }).0.return_code, CancelGoalResponseEnum::Rejected);
        let b = GoalId::new_random();
        g.goal(b, &path(2), Time::new(9, 0));
        assert!(!g.cancel(&GoalInfo { goal_id: GoalId::ZERO, stamp: Time::new(8, 0) }).1, "accepted after the stamp");
        assert!(g.cancel(&GoalInfo { goal_id: GoalId::ZERO, stamp: Time::new(9, 0) }).1);
        assert_eq!(g.current(), None);
    }
}
