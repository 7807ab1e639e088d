//! `launcher drive`: a ROS 2 node that drives one robot with a trained policy, over DDS
//! (RustDDS through `ros2-client`; no installed ROS). The worker: topics, the poll loop,
//! recording, shutdown. What it decides is [`super::pilot`]'s, pure.
//!
//! Under the robot's namespace it takes `scan`, `odom`, `goal_pose` and `plan` (or, with
//! `--follow-path`, serves Nav2's `follow_path` action instead of those two: [`super::follow_path`]),
//! each neighbour's `<ns>/odom`, behind the stranger shield each stranger's `<ns>/odom` and a
//! people tracker's `people_msgs/People` (`--people`), and `/tf` and `/tf_static`; it publishes `cmd_vel` (`--cmd-vel`, a `Twist` or with `--stamped`
//! a `TwistStamped`). [`super::topics`] has the QoS of each.

use super::follow_path::{self, FollowPathFeedback, FollowPathGoal, FollowPathResult, Goals, Start};
use super::msgs::{Header, LaserScan, Odometry, Path, People, PoseStamped, Stamped, TFMessage, Time, Twist, TwistStamped, Vector3};
use super::pilot::{Command, MessageError, Pilot, PilotConfig, Why};
use super::recording::{self, Recorder};
use super::topics;
use anyhow::{Context as _, Result, anyhow, bail};
use clap::Args;
use ros2_client::dds::rustdds::mio1::{Events, Interest, Poll, Token};
use ros2_client::action::{ActionServer, GoalInfo, GoalStatusEnum, SendGoalResponse};
use ros2_client::{ActionTypeName, Name, Node, Publisher, RmwRequestId, ServiceMapping, Subscription};
use serde::Serialize;
use std::path::PathBuf;
use std::time::{Duration, Instant};
use crate::evaluate::model::ShieldFor;
use yana_actor::policy::Policy;
use yana_shared::config::RunConfig;

/// Arguments of `launcher drive`.
#[derive(Clone, Debug, Args)]
pub struct DriveArgs {
    /// The model: a directory holding `actor.bpk` and `model.toml` (e.g. `results/models/yana`),
    /// or a run directory (its `best/`).
    #[arg(long)]
    pub model: PathBuf,
    /// A run configuration whose `[sim]` gives the control period, the v and ω limits, the
    /// lidar cap and the goal threshold; by default the model's own `config.toml` (beside
    /// `actor.bpk`), else the embedded defaults (Table 3).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// The robot's namespace (`robot_1`): its topics are `/robot_1/scan`, ...; empty for none.
    #[arg(long, default_value = "")]
    pub namespace: String,
    /// The other robots' namespaces, comma-separated: each one's `odom` is an edge.
    #[arg(long, value_delimiter = ',')]
    pub neighbours: Vec<String>,
    /// The machines' and people's namespaces, comma-separated: each one's `odom` (a machine's
    /// own, or a person tracker's) is a stranger the stranger shield keeps the robot out of the
    /// way of. Needs a model evaluated behind the shield (`shield = true` in its `model.toml`,
    /// or `--model DIR+shield`); `DIR+noshield` drives the network alone.
    #[arg(long, value_delimiter = ',')]
    pub strangers: Vec<String>,
    /// A people tracker's topic of `people_msgs/msg/People` (the ROS `people` stack's message,
    /// which its leg-detector tracker and Nav2's social costmap layers use; a name without a
    /// leading `/` is under the namespace): every person on it is a stranger for the shield,
    /// its velocity its heading and speed. Needs a model behind the shield, as `--strangers`.
    #[arg(long, value_name = "TOPIC")]
    pub people: Option<String>,
    /// The disc each stranger is kept out of, metres (a person's, with room to spare; the
    /// simulator's walkers are 0.25 m, its machines' footprints 0.3–0.6 m across).
    #[arg(long, default_value_t = yana_actor::shield::NODE_STRANGER_RADIUS_M)]
    pub stranger_radius_m: f32,
    /// The DDS domain (default: `ROS_DOMAIN_ID`, else 0).
    #[arg(long)]
    pub domain_id: Option<u16>,
    /// No scan or no odometry for this long (seconds) stops the robot.
    #[arg(long, default_value_t = 0.5)]
    pub timeout_s: f64,
    /// A neighbour (or a stranger) not heard from for this long (seconds) is no longer there.
    #[arg(long, default_value_t = 1.0)]
    pub neighbour_timeout_s: f64,
    /// With a `plan`: the waypoint at least this far ahead is the policy's goal, metres.
    #[arg(long, default_value_t = 1.0)]
    pub lookahead_m: f32,
    /// Write every message the node takes and sends to this MCAP file (ROS 2 bag format).
    #[arg(long, value_name = "FILE")]
    pub record: Option<PathBuf>,
    /// Stop after this many seconds (default: run until Ctrl-C or SIGTERM).
    #[arg(long)]
    pub max_runtime_s: Option<f64>,
    /// Serve Nav2's `follow_path` action (`nav2_msgs/action/FollowPath`) under the namespace,
    /// as Nav2's controller server does, and take goals only from it (`goal_pose` and `plan`
    /// are not read: Nav2's navigator reacts to `goal_pose` itself).
    #[arg(long)]
    pub follow_path: bool,
    /// With `--follow-path`: the action's name (Nav2's controller server: `follow_path`).
    #[arg(long, default_value = topics::FOLLOW_PATH)]
    pub action_name: String,
    /// With `--follow-path`: the controller id goals may name (an empty id means this one;
    /// any other is aborted with `INVALID_CONTROLLER`, as Nav2 does). Nav2's default
    /// behaviour trees ask for `FollowPath`.
    #[arg(long, default_value = "FollowPath")]
    pub controller_id: String,
    /// How the DDS carries the action's services: `cyclonedds` (rmw_cyclonedds_cpp) or
    /// `fastrtps` (rmw_fastrtps_cpp); by default from `RMW_IMPLEMENTATION`, else `cyclonedds`.
    #[arg(long)]
    pub rmw: Option<String>,
    /// The topic commands go out on: `cmd_vel`, or in a Nav2 set-up `cmd_vel_nav` (the
    /// velocity smoother and the collision monitor come after the controller).
    #[arg(long, default_value = topics::CMD_VEL)]
    pub cmd_vel: String,
    /// Publish `geometry_msgs/TwistStamped` (Nav2 from Kilted on: `enable_stamped_cmd_vel`)
    /// instead of `Twist`, stamped with the scan's time in the robot's base frame.
    #[arg(long)]
    pub stamped: bool,
    /// A transform from `/tf` is good for this long after it arrived (seconds); a pose that
    /// needs an older one stops the robot.
    #[arg(long, default_value_t = 1.0)]
    pub tf_timeout_s: f64,
}

/// How a node is wired beyond its inputs: where its commands go, and whether it serves
/// `follow_path`.
#[derive(Clone, Debug)]
pub struct Wiring {
    /// The command topic's name (under the namespace).
    pub cmd_vel: String,
    /// `TwistStamped` instead of `Twist`.
    pub stamped: bool,
    /// Serve `follow_path` under this name, accepting this controller id, over this service
    /// mapping.
    pub follow_path: Option<(String, String, ServiceMapping)>,
    /// Take a people tracker's `People` from this topic (absolute, or under the namespace).
    pub people: Option<String>,
}

impl Default for Wiring {
    fn default() -> Self {
        Self { cmd_vel: topics::CMD_VEL.into(), stamped: false, follow_path: None, people: None }
    }
}

/// The service mapping of `--rmw` (or `RMW_IMPLEMENTATION`).
pub fn service_mapping(rmw: Option<&str>) -> Result<ServiceMapping> {
    let env = std::env::var("RMW_IMPLEMENTATION").ok();
    let (name, from) = match rmw {
        Some(r) => (r.to_string(), "--rmw"),
        None => match env.as_deref().map(str::trim) {
            Some(e) if !e.is_empty() => (e.to_string(), "RMW_IMPLEMENTATION"),
            _ => return Ok(ServiceMapping::Cyclone),
        },
    };
    match name.trim_start_matches("rmw_").trim_end_matches("_cpp") {
        "cyclonedds" => Ok(ServiceMapping::Cyclone),
        "fastrtps" | "fastdds" => Ok(ServiceMapping::Enhanced),
        other => bail!("{from} {name}: the action's services are mapped for cyclonedds (rmw_cyclonedds_cpp) or fastrtps (rmw_fastrtps_cpp), not {other}"),
    }
}

/// The `follow_path` action server and its goals.
struct FollowPathServer {
    server: ActionServer<FollowPathGoal, FollowPathResult, FollowPathFeedback>,
    goals: Goals<RmwRequestId>,
}

/// Where commands go.
enum CmdVel {
    Plain(Publisher<Twist>),
    Stamped(Publisher<TwistStamped>),
}

/// Token of the own topics; neighbour `i` is `NEIGHBOUR + i`, stranger `j` follows them.
const SCAN: Token = Token(0);
const ODOM: Token = Token(1);
const GOAL: Token = Token(2);
const PLAN: Token = Token(3);
const TF: Token = Token(4);
const TF_STATIC: Token = Token(5);
const SEND_GOAL: Token = Token(6);
const CANCEL_GOAL: Token = Token(7);
const GET_RESULT: Token = Token(8);
const PEOPLE: Token = Token(9);
const NEIGHBOUR: usize = 16;

/// What one node did.
#[derive(Clone, Debug, Default)]
pub struct DriveSummary {
    /// Commands sent.
    pub commands: u64,
    /// Messages dropped as malformed.
    pub dropped: u64,
    /// Commands the stranger shield chose instead of the policy.
    pub shielded: u64,
    /// Per command answering a scan: from taking the scan to publishing the command, µs.
    pub answer_us: Vec<f64>,
}

/// A drive node: its DDS entities, its pilot, its recording.
pub struct DriveNode {
    pilot: Pilot,
    ns: String,
    scan: Subscription<LaserScan>,
    odom: Subscription<Odometry>,
    goal: Option<Subscription<PoseStamped>>,
    plan: Option<Subscription<Path>>,
    tf: Subscription<TFMessage>,
    tf_static: Subscription<TFMessage>,
    /// The people tracker's topic (full name) and subscription.
    people: Option<(String, Subscription<People>)>,
    action: Option<FollowPathServer>,
    neighbours: Vec<(String, Subscription<Odometry>)>,
    strangers: Vec<(String, Subscription<Odometry>)>,
    cmd_vel: CmdVel,
    cmd_topic: String,
    /// The newest scan's stamp and the robot's base frame (a `TwistStamped`'s header).
    scan_stamp: Time,
    base_frame: String,
    poll: Poll,
    events: Events,
    recorder: Option<Recorder>,
    clock: Instant,
    /// When the pending scan was taken (for the answer time).
    scan_taken: Option<Instant>,
    why: Option<Why>,
    warned: Option<Instant>,
    last_goal: Option<[f64; 2]>,
    summary: DriveSummary,
    // Last: the entities above are dropped before the participant they live on (RustDDS
    // complains of every entity left when its participant stops first).
    _node: Node,
}

/// Everything that has arrived on `sub`, a message that does not decode as its error. Stops at
/// the first error (RustDDS moves past a sample that fails to decode; the rest is taken at
/// the next turn of the loop, at most 10 ms later).
fn drain<M: 'static + serde::de::DeserializeOwned>(sub: &Subscription<M>) -> Vec<Result<M, ros2_client::ReadError>> {
    drain_with(|| sub.take().map(|m| m.map(|(m, _)| m)))
}

/// Everything `next` has ready (a subscription's messages, a service's requests), stopping at
/// the first error, which is the last item.
fn drain_with<T, E>(mut next: impl FnMut() -> Result<Option<T>, E>) -> Vec<Result<T, E>> {
    let mut out = Vec::new();
    loop {
        match next() {
            Ok(Some(m)) => out.push(Ok(m)),
            Ok(None) => break,
            Err(e) => {
                out.push(Err(e));
                break;
            }
        }
    }
    out
}

/// A model directory's weights, variant and config, and whether it drives behind the
/// stranger shield (`Some(what it steps in for besides the strangers)`): `--model`
/// (`DIR+shield`, `DIR+noshield`, ... too) and `--config` of `drive`.
pub fn load_model(model: &std::path::Path, config: Option<&std::path::Path>) -> Result<(Policy, RunConfig, Option<ShieldFor>)> {
    let m = crate::evaluate::model::Model::load(&model.display().to_string())?;
    let crate::evaluate::model::Method::Network { weights, net, shield } = m.method else { bail!("--model {}: drive needs a trained network, not ORCA", model.display()) };
    // The node has one shield, its own: `DIR+shield` and `DIR+nodeshield` both ask for it.
    let shield = shield.options();
    let (model, _) = crate::evaluate::model::shield_suffix(model);
    let model = model.as_path();
    let mut policy = Policy::new(net);
    policy.load(1, &weights).map_err(|e| anyhow!("--model {}: {e}", model.display()))?;
    let own = crate::evaluate::model::own_config(model);
    let cfg = RunConfig::load_or_default(config.or(own.as_deref()))?;
    Ok((policy, cfg, shield))
}

impl DriveNode {
    /// A node for the robot of namespace `ns` with neighbours `neighbours` and strangers
    /// `strangers` (namespaces as given; strangers for a pilot behind the shield), driving
    /// with `pilot`.
    pub fn open(pilot: Pilot, domain: u16, ns: &str, neighbours: &[String], strangers: &[String], wiring: &Wiring, record: Option<&std::path::Path>) -> Result<Self> {
        let ns = topics::namespace(ns)?;
        let mut node = topics::node(domain, &ns, "yana_drive")?;
        let sensor = topics::sensor_qos();
        let reliable = topics::reliable_qos();
        let sub = |node: &mut Node, ns: &str, name: &str| -> Result<Subscription<Odometry>> {
            let t = topics::topic::<Odometry>(node, ns, name, &sensor)?;
            node.create_subscription(&t, Some(sensor.clone())).with_context(|| format!("subscribing {ns}/{name}"))
        };
        let scan_t = topics::topic::<LaserScan>(&node, &ns, topics::SCAN, &sensor)?;
        let mut scan = node.create_subscription(&scan_t, Some(sensor.clone())).context("subscribing scan")?;
        let mut odom = sub(&mut node, &ns, topics::ODOM)?;
        let (mut goal, mut plan) = (None, None);
        if wiring.follow_path.is_none() {
            let goal_t = topics::topic::<PoseStamped>(&node, &ns, topics::GOAL, &reliable)?;
            goal = Some(node.create_subscription(&goal_t, Some(reliable.clone())).context("subscribing goal_pose")?);
            let plan_t = topics::topic::<Path>(&node, &ns, topics::PLAN, &reliable)?;
            plan = Some(node.create_subscription(&plan_t, Some(reliable.clone())).context("subscribing plan")?);
        }
        let tf_t = topics::topic::<TFMessage>(&node, "/", topics::TF, &topics::tf_qos())?;
        let mut tf = node.create_subscription(&tf_t, Some(topics::tf_qos())).context("subscribing /tf")?;
        let tf_static_t = topics::topic::<TFMessage>(&node, "/", topics::TF_STATIC, &topics::tf_static_qos())?;
        let mut tf_static = node.create_subscription(&tf_static_t, Some(topics::tf_static_qos())).context("subscribing /tf_static")?;
        let mut people = match &wiring.people {
            None => None,
            Some(t) => {
                let (pns, name) = match t.strip_prefix('/') {
                    Some(abs) => abs.rsplit_once('/').map_or(("/".to_string(), abs.to_string()), |(n, b)| (format!("/{n}"), b.to_string())),
                    None => (ns.clone(), t.clone()),
                };
                let topic = topics::topic::<People>(&node, &pns, &name, &sensor).with_context(|| format!("--people {t}"))?;
                Some((topics::full_name(&pns, &name), node.create_subscription(&topic, Some(sensor.clone())).with_context(|| format!("subscribing {t}"))?))
            }
        };
        let mut action = match &wiring.follow_path {
            None => None,
            Some((name, controller_id, mapping)) => {
                let action_name = Name::new(&ns, name).with_context(|| format!("--action-name {name}"))?;
                let (pkg, ty) = follow_path::ACTION_TYPE;
                let server = node.create_action_server(*mapping, &action_name, &ActionTypeName::new(pkg, ty), topics::action_qos()).with_context(|| format!("cannot serve the action {}", topics::full_name(&ns, name)))?;
                Some(FollowPathServer { server, goals: Goals::new(controller_id) })
            }
        };
        let mut subs = Vec::new();
        for n in neighbours {
            let nns = topics::namespace(n).with_context(|| format!("--neighbours {n}"))?;
            if nns == ns {
                bail!("--neighbours {n}: that is this robot's own namespace");
            }
            subs.push((topics::full_name(&nns, topics::ODOM), sub(&mut node, &nns, topics::ODOM)?));
        }
        let mut stranger_subs = Vec::new();
        for n in strangers {
            let sns = topics::namespace(n).with_context(|| format!("--strangers {n}"))?;
            if sns == ns || subs.iter().any(|(t, _)| *t == topics::full_name(&sns, topics::ODOM)) {
                bail!("--strangers {n}: that is this robot or one of its --neighbours");
            }
            stranger_subs.push((topics::full_name(&sns, topics::ODOM), sub(&mut node, &sns, topics::ODOM)?));
        }
        let cmd_vel = if wiring.stamped {
            let t = topics::topic::<TwistStamped>(&node, &ns, &wiring.cmd_vel, &reliable)?;
            CmdVel::Stamped(node.create_publisher(&t, Some(reliable.clone())).with_context(|| format!("publishing {}", wiring.cmd_vel))?)
        } else {
            let t = topics::topic::<Twist>(&node, &ns, &wiring.cmd_vel, &reliable)?;
            CmdVel::Plain(node.create_publisher(&t, Some(reliable.clone())).with_context(|| format!("publishing {}", wiring.cmd_vel))?)
        };
        let poll = Poll::new().context("mio poll")?;
        let reg = poll.registry();
        reg.register(&mut scan, SCAN, Interest::READABLE)?;
        reg.register(&mut odom, ODOM, Interest::READABLE)?;
        if let Some(g) = goal.as_mut() {
            reg.register(g, GOAL, Interest::READABLE)?;
        }
        if let Some(p) = plan.as_mut() {
            reg.register(p, PLAN, Interest::READABLE)?;
        }
        reg.register(&mut tf, TF, Interest::READABLE)?;
        reg.register(&mut tf_static, TF_STATIC, Interest::READABLE)?;
        if let Some((_, p)) = people.as_mut() {
            reg.register(p, PEOPLE, Interest::READABLE)?;
        }
        if let Some(a) = action.as_mut() {
            reg.register(a.server.goal_server(), SEND_GOAL, Interest::READABLE)?;
            reg.register(a.server.cancel_server(), CANCEL_GOAL, Interest::READABLE)?;
            reg.register(a.server.result_server(), GET_RESULT, Interest::READABLE)?;
        }
        for (i, (_, s)) in subs.iter_mut().enumerate() {
            reg.register(s, Token(NEIGHBOUR + i), Interest::READABLE)?;
        }
        for (j, (_, s)) in stranger_subs.iter_mut().enumerate() {
            reg.register(s, Token(NEIGHBOUR + subs.len() + j), Interest::READABLE)?;
        }
        let recorder = record.map(Recorder::create).transpose()?;
        let cmd_topic = topics::full_name(&ns, &wiring.cmd_vel);
        Ok(Self {
            pilot,
            _node: node,
            ns,
            scan,
            odom,
            goal,
            plan,
            tf,
            tf_static,
            people,
            action,
            neighbours: subs,
            strangers: stranger_subs,
            cmd_topic,
            cmd_vel,
            scan_stamp: Time::default(),
            base_frame: "base_link".into(),
            poll,
            events: Events::with_capacity(64),
            recorder,
            clock: Instant::now(),
            scan_taken: None,
            why: None,
            warned: None,
            last_goal: None,
            summary: DriveSummary::default(),
        })
    }

    fn now(&self) -> f64 {
        self.clock.elapsed().as_secs_f64()
    }

    fn drop_message(&mut self, what: &str, e: &dyn std::fmt::Display) {
        self.summary.dropped += 1;
        // At most one warning a second: a flood of bad messages must not flood the log.
        if self.warned.is_none_or(|t| t.elapsed() >= Duration::from_secs(1)) {
            tracing::warn!("{}: dropped a malformed {what} message ({} so far): {e}", self.ns, self.summary.dropped);
            self.warned = Some(Instant::now());
        }
    }

    /// Takes everything that has arrived on the subscription `sub` picks: each message to
    /// `handle` (a message it refuses, or one that does not decode, is dropped with a warning
    /// as a `what`), then into the recording as `topic`.
    fn take<M>(&mut self, sub: impl Fn(&Self) -> Option<&Subscription<M>>, what: &'static str, topic: &str, mut handle: impl FnMut(&mut Self, &M) -> Result<(), MessageError>)
    where
        M: 'static + serde::de::DeserializeOwned + super::msgs::RosMessage + Serialize + Stamped,
    {
        let Some(sub) = sub(self) else { return };
        for m in drain(sub) {
            match m {
                Ok(m) => {
                    if let Err(e) = handle(self, &m) {
                        self.drop_message(what, &e);
                    }
                    recording::write_or_stop(&mut self.recorder, topic, &m, Some(m.stamp()));
                }
                Err(e) => self.drop_message(what, &e),
            }
        }
    }

    /// Takes everything that has arrived on every topic.
    fn take_all(&mut self) {
        let name = |n: &str| topics::full_name(&self.ns, n);
        let (scan, odom, goal, plan) = (name(topics::SCAN), name(topics::ODOM), name(topics::GOAL), name(topics::PLAN));
        let (tf, tf_static) = (topics::full_name("/", topics::TF), topics::full_name("/", topics::TF_STATIC));
        self.take(|n| Some(&n.tf), "/tf", &tf, |n, m| n.pilot.tf(m, false, n.now()));
        self.take(|n| Some(&n.tf_static), "/tf_static", &tf_static, |n, m| n.pilot.tf(m, true, n.now()));
        self.take(|n| Some(&n.scan), "scan", &scan, |n, m| {
            n.pilot.scan(m, n.now())?;
            n.scan_taken = Some(Instant::now());
            n.scan_stamp = m.header.stamp;
            Ok(())
        });
        self.take(|n| Some(&n.odom), "odom", &odom, |n, m| {
            n.pilot.odom(m, n.now())?;
            if !m.child_frame_id.is_empty() && m.child_frame_id != n.base_frame {
                n.base_frame = m.child_frame_id.clone();
            }
            Ok(())
        });
        self.serve_follow_path();
        self.take(|n| n.goal.as_ref(), "goal_pose", &goal, |n, m| {
            n.pilot.goal(m)?;
            // One line per new goal (a goal sent again is not news).
            let at = [m.pose.position.x, m.pose.position.y];
            if n.last_goal != Some(at) {
                tracing::info!("{}: goal ({:.2}, {:.2})", n.ns, at[0], at[1]);
                n.last_goal = Some(at);
            }
            Ok(())
        });
        self.take(|n| n.plan.as_ref(), "plan", &plan, |n, m| {
            n.pilot.path(m)?;
            tracing::info!("{}: a path of {} waypoints", n.ns, m.poses.len());
            Ok(())
        });
        for i in 0..self.neighbours.len() {
            let topic = self.neighbours[i].0.clone();
            self.take(|n| Some(&n.neighbours[i].1), "neighbour odom", &topic, |n, m| n.pilot.neighbour_odom(i, m, n.now()));
        }
        if let Some(topic) = self.people.as_ref().map(|(t, _)| t.clone()) {
            self.take(|n| n.people.as_ref().map(|(_, s)| s), "people", &topic, |n, m| n.pilot.people(m, n.now()));
        }
        for j in 0..self.strangers.len() {
            let topic = self.strangers[j].0.clone();
            self.take(|n| Some(&n.strangers[j].1), "stranger odom", &topic, |n, m| n.pilot.stranger_odom(j, m, n.now()));
        }
    }

    /// Takes the `follow_path` action's goals, cancels and result requests, if it serves it.
    fn serve_follow_path(&mut self) {
        let Some(a) = self.action.as_mut() else { return };
        let mut bad: Vec<(&'static str, String)> = Vec::new();
        for got in drain_with(|| a.server.receive_goal()) {
            match got {
                Ok((req, goal)) => {
                    let stamp = ros2_client::builtin_interfaces::Time::now();
                    let start = a.goals.goal(goal.goal_id, &goal.goal, stamp);
                    if let Err(e) = a.server.send_goal_response(req, SendGoalResponse { accepted: true, stamp }) {
                        tracing::warn!("{}: follow_path: the goal's response not sent: {e:?}", self.ns);
                    }
                    match start {
                        Start::Follow => {
                            let path = &goal.goal.path;
                            if let Err(e) = self.pilot.path(path) {
                                bad.push(("follow_path goal", e.to_string()));
                            }
                            tracing::info!("{}: follow_path: goal {:?}, a path of {} waypoints in {}", self.ns, goal.goal_id, path.poses.len(), if path.header.frame_id.is_empty() { "no frame" } else { &path.header.frame_id });
                        }
                        Start::Aborted(code, msg) => tracing::warn!("{}: follow_path: goal {:?} aborted ({code}): {msg}", self.ns, goal.goal_id),
                    }
                }
                Err(e) => bad.push(("follow_path goal", e.to_string())),
            }
        }
        for got in drain_with(|| a.server.receive_cancel_request()) {
            match got {
                Ok((req, cancel)) => {
                    // ros2-client keeps the request's fields to itself: read them from its CDR.
                    let info = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&cancel).ok().and_then(|b| cdr_encoding::from_bytes::<GoalInfo, byteorder::LittleEndian>(&b).ok()).map(|(g, _)| g);
                    let Some(info) = info else {
                        bad.push(("follow_path cancel", "does not decode as a GoalInfo".into()));
                        continue;
                    };
                    let (response, stop) = a.goals.cancel(&info);
                    if let Err(e) = a.server.send_cancel_response(req, response) {
                        tracing::warn!("{}: follow_path: the cancel's response not sent: {e:?}", self.ns);
                    }
                    if stop {
                        self.pilot.clear_goal();
                        tracing::info!("{}: follow_path: goal canceled: stopping", self.ns);
                    }
                }
                Err(e) => bad.push(("follow_path cancel", e.to_string())),
            }
        }
        for got in drain_with(|| a.server.receive_result_request()) {
            match got {
                Ok((req, r)) => a.goals.result_request(req, r.goal_id),
                Err(e) => bad.push(("follow_path get_result", e.to_string())),
            }
        }
        self.answer_follow_path();
        for (what, e) in bad {
            self.drop_message(what, &e);
        }
    }

    /// Sends the results now due and the goals' statuses if they changed.
    fn answer_follow_path(&mut self) {
        let Some(a) = self.action.as_mut() else { return };
        for (req, result) in a.goals.take_answers() {
            if let Err(e) = a.server.send_result(req, result) {
                tracing::warn!("{}: follow_path: a result not sent: {e:?}", self.ns);
            }
        }
        if let Some(st) = a.goals.statuses_if_changed()
            && let Err(e) = a.server.send_goal_statuses(st)
        {
            tracing::warn!("{}: follow_path: the status not sent: {e:?}", self.ns);
        }
    }

    /// After command `c`: the goal in progress gets its feedback, or ends at the path's end.
    fn follow_path_after(&mut self, c: &Command) {
        let Some(a) = self.action.as_mut() else { return };
        let Some(id) = a.goals.current() else { return };
        if c.why == Why::GoalReached {
            a.goals.finish(GoalStatusEnum::Succeeded, follow_path::error_code::NONE, String::new());
            self.pilot.clear_goal();
            tracing::info!("{}: follow_path: goal {id:?} succeeded", self.ns);
        } else if let Some(d) = self.pilot.distance_to_goal() {
            let _ = a.server.send_feedback(id, FollowPathFeedback { distance_to_goal: d, speed: c.v });
        }
        self.answer_follow_path();
    }

    fn send(&mut self, c: Command) {
        let twist = Twist { linear: Vector3 { x: f64::from(c.v), ..Default::default() }, angular: Vector3 { z: f64::from(c.omega), ..Default::default() } };
        // What went out: the Twist, or the TwistStamped it went out in.
        let sent = match &self.cmd_vel {
            CmdVel::Plain(p) => p.publish(twist).map(|()| None).map_err(|e| format!("{e:?}")),
            CmdVel::Stamped(p) => {
                let m = TwistStamped { header: Header { stamp: self.scan_stamp, frame_id: self.base_frame.clone() }, twist };
                p.publish(m.clone()).map(|()| Some(m)).map_err(|e| format!("{e:?}"))
            }
        };
        let stamped = match sent {
            Ok(s) => s,
            Err(e) => {
                tracing::warn!("{}: {} not sent: {e}", self.ns, self.cmd_topic);
                return;
            }
        };
        self.summary.commands += 1;
        self.summary.shielded += u64::from(c.why == Why::Shielded);
        if let Some(t) = self.scan_taken.take() {
            self.summary.answer_us.push(t.elapsed().as_secs_f64() * 1e6);
        }
        match stamped {
            Some(m) => recording::write_or_stop(&mut self.recorder, &self.cmd_topic, &m, Some(m.header.stamp)),
            None => recording::write_or_stop(&mut self.recorder, &self.cmd_topic, &twist, None),
        }
        if self.why != Some(c.why) {
            let text = match c.why {
                Why::Driving => format!("driving ({} neighbour(s) heard from)", c.edges),
                Why::Shielded => format!("shielded: ORCA's velocity instead of the policy's ({} neighbour(s) heard from)", c.edges),
                Why::GoalReached => "goal reached: stopped".into(),
                Why::NoGoal => "no goal: stopped".into(),
                Why::NoScan => format!("no scan for {:.2} s: stopped", self.pilot.config().timeout_s),
                Why::NoOdom => format!("no odometry for {:.2} s: stopped", self.pilot.config().timeout_s),
                Why::NoTransform => format!("{}: stopped", self.pilot.tf_problem().unwrap_or("no transform")),
            };
            if matches!(c.why, Why::NoScan | Why::NoOdom | Why::NoTransform) {
                tracing::warn!("{}: {text}", self.ns);
            } else {
                tracing::info!("{}: {text}", self.ns);
            }
            self.why = Some(c.why);
        }
    }

    /// Waits up to `timeout` for messages, takes them, and sends a command if one is due.
    pub fn spin_once(&mut self, timeout: Duration) -> Result<Option<Command>> {
        match self.poll.poll(&mut self.events, Some(timeout)) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e).context("mio poll"),
        }
        self.take_all();
        let c = self.pilot.poll(self.now());
        if let Some(c) = c {
            self.send(c);
            self.follow_path_after(&c);
        }
        Ok(c)
    }

    /// Spins until `stop` says so; then a robot that was moving gets a zero command, and the
    /// recording is finished.
    pub fn run_until(mut self, mut stop: impl FnMut() -> bool) -> Result<DriveSummary> {
        let mut moving = false;
        while !stop() {
            if let Some(c) = self.spin_once(Duration::from_millis(10))? {
                moving = c.v != 0.0 || c.omega != 0.0;
            }
        }
        if moving {
            self.send(Command { v: 0.0, omega: 0.0, why: Why::NoGoal, edges: 0 });
        }
        if let Some(r) = self.recorder.take() {
            let n = r.finish()?;
            tracing::info!("{}: recorded {n} messages", self.ns);
        }
        Ok(self.summary)
    }
}

/// Runs `launcher drive`.
pub fn run(args: &DriveArgs) -> Result<()> {
    let (policy, cfg, shield) = load_model(&args.model, args.config.as_deref())?;
    if !(args.timeout_s > 0.0 && args.neighbour_timeout_s > 0.0 && args.lookahead_m >= 0.0 && args.tf_timeout_s > 0.0) {
        bail!("--timeout-s, --neighbour-timeout-s and --tf-timeout-s must be positive and --lookahead-m not negative");
    }
    let wiring = Wiring {
        cmd_vel: args.cmd_vel.trim_start_matches('/').to_string(),
        stamped: args.stamped,
        people: args.people.clone(),
        follow_path: if args.follow_path { Some((args.action_name.clone(), args.controller_id.clone(), service_mapping(args.rmw.as_deref())?)) } else { None },
    };
    if !args.follow_path && args.rmw.is_some() {
        bail!("--rmw: only the follow_path action's services depend on it; give --follow-path too");
    }
    if !(args.stranger_radius_m > 0.0 && args.stranger_radius_m.is_finite()) {
        bail!("--stranger-radius-m must be positive, got {}", args.stranger_radius_m);
    }
    if (!args.strangers.is_empty() || args.people.is_some()) && shield.is_none() {
        bail!("--strangers, --people: --model {} drives without the stranger shield (its model.toml says no shield); give --model DIR+shield to drive it behind one", args.model.display());
    }
    if shield.is_some_and(|w| !w.robots) && args.strangers.is_empty() && args.people.is_none() {
        tracing::warn!("--model {} is evaluated behind the stranger shield, but no --strangers or --people are given: it has nothing to keep out of the way of, and the network drives alone", args.model.display());
    }
    let pilot_cfg = PilotConfig {
        timeout_s: args.timeout_s,
        neighbour_timeout_s: args.neighbour_timeout_s,
        lookahead_m: args.lookahead_m,
        stranger_radius_m: args.stranger_radius_m,
        tf_timeout_s: args.tf_timeout_s,
        ..PilotConfig::new(cfg.sim.clone())
    };
    let mut pilot = Pilot::new(pilot_cfg, policy, args.neighbours.len());
    let shielded = shield.is_some_and(|w| w.robots || !args.strangers.is_empty() || args.people.is_some());
    if let Some(w) = shield.filter(|_| shielded) {
        pilot = pilot.with_shield(w.shield(&cfg), args.strangers.len());
    }
    let domain = topics::domain_id(args.domain_id)?;
    let node = DriveNode::open(pilot, domain, &args.namespace, &args.neighbours, &args.strangers, &wiring, args.record.as_deref())?;
    tracing::info!(
        "drive: {} on domain {domain}, model {}, {} neighbour(s), {} stranger(s){}{}; {}{} on {}; v in [{}, {}] m/s, omega in [{}, {}] rad/s, every {} s",
        node.ns,
        args.model.display(),
        args.neighbours.len(),
        args.strangers.len(),
        args.people.as_ref().map(|p| format!(" and the people on {p}")).unwrap_or_default(),
        match shield {
            Some(ShieldFor { robots: true, room: false }) => " behind the stranger shield, for the neighbours too",
            Some(ShieldFor { robots: true, room: true }) => " behind the stranger shield, for the neighbours and the walls its scan sees too",
            Some(ShieldFor { robots: false, room: true }) if shielded => " behind the stranger shield, for the walls its scan sees too",
            Some(_) if shielded => " behind the stranger shield",
            _ => "",
        },
        if args.follow_path { format!("serving follow_path as {}", topics::full_name(&node.ns, &args.action_name)) } else { "goals from goal_pose and plan".into() },
        if args.stamped { ", TwistStamped" } else { ", Twist" },
        node.cmd_topic,
        cfg.sim.v_min,
        cfg.sim.v_max,
        cfg.sim.omega_min,
        cfg.sim.omega_max,
        cfg.sim.dt
    );
    // Installs the SIGINT/SIGTERM handler (iceoryx2's, as every other yana process).
    let _ = iceoryx2_bb_posix::signal::SignalHandler::termination_requested();
    let start = Instant::now();
    let limit = args.max_runtime_s.map(Duration::from_secs_f64);
    let summary = node.run_until(|| iceoryx2_bb_posix::signal::SignalHandler::termination_requested() || limit.is_some_and(|l| start.elapsed() >= l))?;
    tracing::info!(
        "drive: stopped after {:.1} s: {} commands sent ({} of them the shield's), {} malformed messages dropped",
        start.elapsed().as_secs_f64(),
        summary.commands,
        summary.shielded,
        summary.dropped
    );
    Ok(())
}
