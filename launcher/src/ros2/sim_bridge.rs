//! `launcher sim --ros2`: the simulator as a ROS 2 robot team. Robot k (1-based) is namespace
//! `robot_k`; each step the simulator publishes `/clock`, every robot's `odom` and then its
//! `scan`, and takes each driving robot's `cmd_vel`. Machinery and walkers, where the scenario
//! has them, are `stranger_k` (the machines first, then the walkers, as in the scene's stranger
//! records), each publishing its `odom` before the robots' (and the walkers together on
//! `/people` as a people tracker's `people_msgs/People`) (what a machine's base or a person
//! tracker would give a drive node's `--strangers`). Goals go out on `goal_pose` (and with
//! `--waypoints` a `plan`), so `drive` nodes that talk to it through DDS only run a whole
//! episode.
//!
//! It steps in lockstep: step t+1 is simulated once every robot still driving has answered
//! step t's scan (a robot's first command to arrive after the scan), so an episode runs as fast
//! as the nodes answer and the same way every time (with `--real-time`, no faster than one
//! control period of wall time a step). Before the first step it resends the goals
//! and the first step's messages every 0.2 s until every node has answered (DDS discovery takes
//! a moment), then lets late copies settle for 0.3 s.
//!
//! Frames: every `odom` pose is in one world frame `map` (the scenario's coordinates: x, y in
//! metres, yaw counter-clockwise from x), or with `--map-to-odom` in a frame `odom` placed in
//! `map` as given (with `map→odom` on `/tf` every step unless `--no-tf`), its twist in
//! `robot_k/base_link` (the command the
//! robot executed last: the simulator's v_{t−1}, ω_{t−1}). The simulator's lidar is exact per
//! sector ([`yana_actor::sim::lidar`]), so each `scan` holds one beam per 9° sector at the
//! sector's centre, right to left, `range_max` the lidar's cap: the drive node's sectors are
//! then the simulator's to the bit.

use super::msgs::{Clock, Header, LaserScan, Odometry, Path, People, Person, Point, PoseStamped, Quaternion, TFMessage, Time, Transform, TransformStamped, Twist, Vector3};
use super::tf::Planar;
use super::recording::{self, Recorder};
use super::topics;
use anyhow::{Context as _, Result, bail};
use ros2_client::dds::rustdds::mio1::{Events, Interest, Poll, Token};
use ros2_client::{Node, Publisher, Subscription};
use std::time::{Duration, Instant};
use yana_actor::sim::Scene;
use yana_actor::sim::robot::action_from_command;
use yana_shared::config::SimConfig;
use yana_shared::ACTION_DIM;

/// Robot `k`'s namespace (0-based index, 1-based name).
pub fn robot_namespace(k: usize) -> String {
    format!("/robot_{}", k + 1)
}

/// Stranger `k`'s namespace (0-based index, 1-based name).
pub fn stranger_namespace(k: usize) -> String {
    format!("/stranger_{}", k + 1)
}

struct RobotTopics {
    ns: String,
    odom: Publisher<Odometry>,
    scan: Publisher<LaserScan>,
    goal: Publisher<PoseStamped>,
    plan: Publisher<Path>,
    cmd_vel: Subscription<Twist>,
}

/// The simulator's DDS side: a publisher set and a `cmd_vel` subscription per robot.
pub struct SimBridge {
    clock: Publisher<Clock>,
    robots: Vec<RobotTopics>,
    /// Each stranger's namespace and `odom`.
    strangers: Vec<(String, Publisher<Odometry>)>,
    poll: Poll,
    events: Events,
    sim: SimConfig,
    answer_timeout: Duration,
    recorder: Option<Recorder>,
    /// Each robot's path to publish on `plan` (with `--waypoints`).
    paths: Vec<Option<Vec<[f32; 2]>>>,
    /// With `--map-to-odom`: where `odom` lies in `map`, and `/tf`'s publisher (none with
    /// `--no-tf`).
    odom_frame: Option<(Planar, Option<Publisher<TFMessage>>)>,
    /// The walkers (the strangers from this index on) on `/people`.
    people: Option<(usize, Publisher<People>)>,
    steps: u64,
    // Last: dropped after the entities that live on it.
    _node: Node,
}

impl SimBridge {
    /// A bridge for `robots` robots and `strangers` machines and walkers on `domain`.
    pub fn open(domain: u16, robots: usize, strangers: usize, sim: &SimConfig, answer_timeout: Duration, record: Option<&std::path::Path>) -> Result<Self> {
        let mut node = topics::node(domain, "/", "yana_sim")?;
        let sensor = topics::sensor_qos();
        let reliable = topics::reliable_qos();
        let clock_t = topics::topic::<Clock>(&node, "/", topics::CLOCK, &topics::clock_qos())?;
        let clock = node.create_publisher(&clock_t, Some(topics::clock_qos())).context("publishing /clock")?;
        let poll = Poll::new().context("mio poll")?;
        let mut list = Vec::new();
        for k in 0..robots {
            let ns = robot_namespace(k);
            let odom_t = topics::topic::<Odometry>(&node, &ns, topics::ODOM, &reliable)?;
            let scan_t = topics::topic::<LaserScan>(&node, &ns, topics::SCAN, &sensor)?;
            let goal_t = topics::topic::<PoseStamped>(&node, &ns, topics::GOAL, &reliable)?;
            let plan_t = topics::topic::<Path>(&node, &ns, topics::PLAN, &reliable)?;
            let cmd_t = topics::topic::<Twist>(&node, &ns, topics::CMD_VEL, &reliable)?;
            let mut cmd_vel = node.create_subscription(&cmd_t, Some(reliable.clone())).with_context(|| format!("subscribing {ns}/cmd_vel"))?;
            poll.registry().register(&mut cmd_vel, Token(k), Interest::READABLE)?;
            list.push(RobotTopics {
                odom: node.create_publisher(&odom_t, Some(reliable.clone())).with_context(|| format!("publishing {ns}/odom"))?,
                scan: node.create_publisher(&scan_t, Some(sensor.clone())).with_context(|| format!("publishing {ns}/scan"))?,
                goal: node.create_publisher(&goal_t, Some(reliable.clone())).with_context(|| format!("publishing {ns}/goal_pose"))?,
                plan: node.create_publisher(&plan_t, Some(reliable.clone())).with_context(|| format!("publishing {ns}/plan"))?,
                cmd_vel,
                ns,
            });
        }
        let mut others = Vec::new();
        for k in 0..strangers {
            let ns = stranger_namespace(k);
            let odom_t = topics::topic::<Odometry>(&node, &ns, topics::ODOM, &reliable)?;
            others.push((ns.clone(), node.create_publisher(&odom_t, Some(reliable.clone())).with_context(|| format!("publishing {ns}/odom"))?));
        }
        let recorder = record.map(Recorder::create).transpose()?;
        Ok(Self { _node: node, clock, robots: list, strangers: others, poll, events: Events::with_capacity(64), sim: sim.clone(), answer_timeout, recorder, paths: vec![None; robots], odom_frame: None, people: None, steps: 0 })
    }

    /// The strangers from `first_walker` on (the walkers) also on `/people`, each step.
    pub fn with_people(mut self, first_walker: usize) -> Result<Self> {
        let t = topics::topic::<People>(&self._node, "/", topics::PEOPLE, &topics::reliable_qos())?;
        self.people = Some((first_walker, self._node.create_publisher(&t, Some(topics::reliable_qos())).context("publishing /people")?));
        Ok(self)
    }

    /// Odometry in `odom`, which lies at `map_to_odom` in `map`; `map→odom` on `/tf` every
    /// step if `publish_tf`.
    pub fn with_odom_frame(mut self, map_to_odom: Planar, publish_tf: bool) -> Result<Self> {
        let tf = if publish_tf {
            let t = topics::topic::<TFMessage>(&self._node, "/", topics::TF, &topics::tf_qos())?;
            Some(self._node.create_publisher(&t, Some(topics::tf_qos())).context("publishing /tf")?)
        } else {
            None
        };
        self.odom_frame = Some((map_to_odom, tf));
        Ok(self)
    }

    /// A pose of the scenario (`map`) as the odometry gives it: its frame's name and x, y, yaw.
    fn odom_pose(&self, x: f32, y: f32, yaw: f32) -> (&'static str, f64, f64, f64) {
        match &self.odom_frame {
            None => ("map", f64::from(x), f64::from(y), f64::from(yaw)),
            Some((t, _)) => {
                let inv = t.inverse();
                let [ox, oy] = inv.apply([f64::from(x), f64::from(y)]);
                ("odom", ox, oy, f64::from(yaw) + inv.yaw)
            }
        }
    }

    /// Robot `k` follows `waypoints` (published on its `plan` with its goal).
    pub fn set_path(&mut self, k: usize, waypoints: Vec<[f32; 2]>) {
        self.paths[k] = Some(waypoints);
    }

    fn record<M: super::msgs::RosMessage + serde::Serialize>(&mut self, topic: String, msg: &M, stamp: Time) {
        recording::write_or_stop(&mut self.recorder, &topic, msg, Some(stamp));
    }

    fn publish_goals(&mut self, scene: &Scene, stamp: Time) -> Result<()> {
        for (k, r) in scene.robots().iter().enumerate() {
            let header = Header { stamp, frame_id: "map".into() };
            let goal = PoseStamped::at(header.clone(), f64::from(r.goal.x), f64::from(r.goal.y));
            self.robots[k].goal.publish(goal.clone()).map_err(|e| anyhow::anyhow!("{}/goal_pose: {e:?}", self.robots[k].ns))?;
            self.record(topics::full_name(&self.robots[k].ns, topics::GOAL), &goal, stamp);
            if let Some(points) = self.paths[k].clone() {
                let poses = points.iter().map(|p| PoseStamped::at(header.clone(), f64::from(p[0]), f64::from(p[1]))).collect();
                let path = Path { header: header.clone(), poses };
                self.robots[k].plan.publish(path.clone()).map_err(|e| anyhow::anyhow!("{}/plan: {e:?}", self.robots[k].ns))?;
                self.record(topics::full_name(&self.robots[k].ns, topics::PLAN), &path, stamp);
            }
        }
        Ok(())
    }

    /// Publishes `/clock`, every robot's odometry, then every robot's scan, of the scene as
    /// it stands.
    fn publish_step(&mut self, scene: &Scene) -> Result<()> {
        let stamp = self.stamp(scene);
        let clock = Clock { clock: stamp };
        self.clock.publish(clock).map_err(|e| anyhow::anyhow!("/clock: {e:?}"))?;
        self.record(topics::full_name("/", topics::CLOCK), &clock, stamp);
        let tf_sent = if let Some((t, Some(tf))) = &self.odom_frame {
            let m = TFMessage {
                transforms: vec![TransformStamped {
                    header: Header { stamp, frame_id: "map".into() },
                    child_frame_id: "odom".into(),
                    transform: Transform { translation: Vector3 { x: t.x, y: t.y, z: 0.0 }, rotation: Quaternion::from_yaw(t.yaw) },
                }],
            };
            tf.publish(m.clone()).map_err(|e| anyhow::anyhow!("/tf: {e:?}"))?;
            Some(m)
        } else {
            None
        };
        if let Some(m) = tf_sent {
            self.record(topics::full_name("/", topics::TF), &m, stamp);
        }
        if let Some(first) = self.people.as_ref().map(|(f, _)| *f) {
            let mut m = People { header: Header { stamp, frame_id: String::new() }, people: Vec::new() };
            for (k, rec) in scene.strangers().iter().enumerate().skip(first).take(self.strangers.len().saturating_sub(first)) {
                let (frame, x, y, yaw) = self.odom_pose(rec.x, rec.y, rec.heading);
                m.header.frame_id = frame.into();
                let v = f64::from(rec.v);
                m.people.push(Person { name: format!("stranger_{}", k + 1), position: Point { x, y, z: 0.0 }, velocity: Point { x: v * yaw.cos(), y: v * yaw.sin(), z: 0.0 }, reliability: 1.0, ..Default::default() });
            }
            if let Some((_, p)) = &self.people {
                p.publish(m.clone()).map_err(|e| anyhow::anyhow!("/people: {e:?}"))?;
            }
            self.record(topics::full_name("/", topics::PEOPLE), &m, stamp);
        }
        for (k, rec) in scene.strangers().iter().enumerate().take(self.strangers.len()) {
            let (frame, x, y, yaw) = self.odom_pose(rec.x, rec.y, rec.heading);
            let o = Odometry::planar(stamp, frame, &format!("stranger_{}/base_link", k + 1), x, y, yaw, f64::from(rec.v), f64::from(rec.omega));
            let (ns, publisher) = &self.strangers[k];
            publisher.publish(o.clone()).map_err(|e| anyhow::anyhow!("{ns}/odom: {e:?}"))?;
            let topic = topics::full_name(ns, topics::ODOM);
            self.record(topic, &o, stamp);
        }
        for (k, rec) in scene.records().iter().enumerate() {
            let (frame, x, y, yaw) = self.odom_pose(rec.x, rec.y, rec.heading);
            let o = Odometry::planar(stamp, frame, &format!("robot_{}/base_link", k + 1), x, y, yaw, f64::from(rec.v_prev), f64::from(rec.omega_prev));
            self.robots[k].odom.publish(o.clone()).map_err(|e| anyhow::anyhow!("{}/odom: {e:?}", self.robots[k].ns))?;
            self.record(topics::full_name(&self.robots[k].ns, topics::ODOM), &o, stamp);
        }
        for (k, rec) in scene.records().iter().enumerate() {
            let header = Header { stamp, frame_id: format!("robot_{}/base_scan", k + 1) };
            let s = LaserScan::of_sectors(header, &rec.lidar, 0.0, self.sim.lidar_range, self.sim.dt);
            self.robots[k].scan.publish(s.clone()).map_err(|e| anyhow::anyhow!("{}/scan: {e:?}", self.robots[k].ns))?;
            self.record(topics::full_name(&self.robots[k].ns, topics::SCAN), &s, stamp);
        }
        Ok(())
    }

    /// The stamp of the scene's current step: simulated time, `sim.dt` a step.
    fn stamp(&self, scene: &Scene) -> Time {
        Time::from_secs(f64::from(scene.episode_step()) * f64::from(self.sim.dt))
    }

    /// Takes every `cmd_vel` that has arrived: the latest per robot, if any.
    fn take_commands(&mut self, answers: &mut [Option<Twist>]) {
        for (robot, answer) in self.robots.iter().zip(answers.iter_mut()) {
            loop {
                match robot.cmd_vel.take() {
                    Ok(Some((t, _))) => {
                        let finite = [t.linear.x, t.angular.z].iter().all(|v| v.is_finite());
                        if finite {
                            *answer = Some(t);
                        } else {
                            tracing::warn!("{}/cmd_vel: dropped a command that is not finite", robot.ns);
                        }
                    }
                    Ok(None) => break,
                    Err(e) => {
                        tracing::warn!("{}/cmd_vel: dropped a malformed message: {e}", robot.ns);
                    }
                }
            }
        }
    }

    fn record_commands(&mut self, answers: &[Option<Twist>], stamp: Time) {
        for (k, a) in answers.iter().enumerate() {
            if let Some(t) = a {
                self.record(topics::full_name(&self.robots[k].ns, topics::CMD_VEL), t, stamp);
            }
        }
    }

    /// The normalised action of every robot of `scene` as its drive node commands it over DDS:
    /// publishes the scene, waits for every driving robot's answer.
    pub fn exchange(&mut self, scene: &Scene) -> Result<Vec<[f32; ACTION_DIM]>> {
        let n = scene.robots().len();
        let driving: Vec<bool> = scene.robots().iter().map(|r| r.is_driving()).collect();
        let mut answers: Vec<Option<Twist>> = vec![None; n];
        let stamp = self.stamp(scene);
        let first = self.steps == 0;
        // Copies of earlier answers must not count for this step.
        self.take_commands(&mut answers);
        answers.iter_mut().for_each(|a| *a = None);
        let start = Instant::now();
        let mut resent = Instant::now();
        if first {
            self.publish_goals(scene, stamp)?;
        }
        self.publish_step(scene)?;
        let limit = if first { self.answer_timeout.max(Duration::from_secs(30)) } else { self.answer_timeout };
        loop {
            let missing: Vec<usize> = (0..n).filter(|&k| driving[k] && answers[k].is_none()).collect();
            if missing.is_empty() {
                break;
            }
            if start.elapsed() > limit {
                let names: Vec<&str> = missing.iter().map(|&k| self.robots[k].ns.as_str()).collect();
                bail!("step {}: no cmd_vel from {} within {:.1} s (is a drive node running for each robot, on this domain?)", scene.episode_step(), names.join(", "), limit.as_secs_f64());
            }
            if first && resent.elapsed() > Duration::from_millis(200) {
                self.publish_goals(scene, stamp)?;
                self.publish_step(scene)?;
                resent = Instant::now();
            }
            match self.poll.poll(&mut self.events, Some(Duration::from_millis(20))) {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e).context("mio poll"),
            }
            self.take_commands(&mut answers);
        }
        if first {
            // Resent scans were answered again: let those copies arrive and drop them.
            std::thread::sleep(Duration::from_millis(300));
            let mut late = vec![None; n];
            self.take_commands(&mut late);
        }
        self.steps += 1;
        self.record_commands(&answers, stamp);
        Ok(answers.iter().map(|a| a.map_or([0.0, 0.0], |t| action_from_command(t.linear.x as f32, t.angular.z as f32, &self.sim))).collect())
    }

    /// After the episode: the scene as it ended, once, so that each node sees where its robot
    /// stopped (a robot at its goal must hear that it is there: a `follow_path` goal succeeds
    /// on it); waits up to a second for every robot's answer.
    pub fn last_look(&mut self, scene: &Scene) -> Result<()> {
        let n = scene.robots().len();
        let mut answers: Vec<Option<Twist>> = vec![None; n];
        self.take_commands(&mut answers);
        answers.iter_mut().for_each(|a| *a = None);
        self.publish_step(scene)?;
        let start = Instant::now();
        while answers.iter().any(Option::is_none) && start.elapsed() < Duration::from_secs(1) {
            let _ = self.poll.poll(&mut self.events, Some(Duration::from_millis(20)));
            self.take_commands(&mut answers);
        }
        self.record_commands(&answers, self.stamp(scene));
        Ok(())
    }

    /// Finishes the recording, if any.
    pub fn finish(mut self) -> Result<()> {
        if let Some(r) = self.recorder.take() {
            let n = r.finish()?;
            tracing::info!("sim --ros2: recorded {n} messages");
        }
        Ok(())
    }
}

/// How one robot's episode over DDS ended.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotEnding {
    /// Its namespace.
    pub namespace: String,
    /// `goal`, `collision` or `timeout`.
    pub ending: &'static str,
    /// Steps it drove.
    pub steps: u32,
}

/// The scenario `--scenario` names: a file, or a built-in scenario by its name or file name.
pub fn scenario(spec: &str, cfg: &yana_shared::config::RunConfig) -> Result<yana_actor::sim::scenario::Scenario> {
    use yana_actor::sim::scenario::Scenario;
    let path = std::path::Path::new(spec);
    if path.exists() {
        return Ok(Scenario::load(path, &cfg.sim, &cfg.reward)?);
    }
    let all = crate::evaluate::scenarios::built_in_scenarios(&crate::evaluate::scenarios::PAPER_SCENARIOS, cfg)?;
    let files = crate::evaluate::scenarios::PAPER_SCENARIOS.iter().map(|(f, _)| *f);
    for (s, file) in all.into_iter().zip(files) {
        if s.name == spec || file == spec || file.trim_end_matches(".toml") == spec {
            return Ok(s);
        }
    }
    let names: Vec<String> = crate::evaluate::scenarios::built_in_scenarios(&crate::evaluate::scenarios::PAPER_SCENARIOS, cfg)?.into_iter().map(|s| s.name).collect();
    bail!("--scenario {spec}: no such file, and no built-in scenario of that name (built in: {})", names.join(", "))
}

/// Runs `launcher sim --ros2`: one episode of the scenario, every robot driven over DDS.
pub fn run(args: &crate::cli::SimArgs, cfg: &yana_shared::config::RunConfig) -> Result<()> {
    let spec = args.scenario.as_deref().context("--ros2 needs --scenario")?;
    let sc = scenario(spec, cfg)?;
    let layout = sc.layout(args.robots.unwrap_or(usize::MAX));
    let domain = topics::domain_id(args.domain_id)?;
    if !(args.answer_timeout_s > 0.0) {
        bail!("--answer-timeout-s must be positive, got {}", args.answer_timeout_s);
    }
    let n = layout.robots.len();
    let strangers = layout.machinery.len() + layout.walkers.len();
    let mut bridge = SimBridge::open(domain, n, strangers, &cfg.sim, Duration::from_secs_f64(args.answer_timeout_s), args.mcap.as_deref())?;
    if let Some(m) = &args.map_to_odom {
        let [x, y, yaw] = m[..] else { bail!("--map-to-odom takes X,Y,YAW, got {} values", m.len()) };
        if !(x.is_finite() && y.is_finite() && yaw.is_finite()) {
            bail!("--map-to-odom {x},{y},{yaw}: not finite");
        }
        bridge = bridge.with_odom_frame(Planar { x, y, yaw }, !args.no_tf)?;
    }
    if !layout.walkers.is_empty() {
        bridge = bridge.with_people(layout.machinery.len())?;
    }
    let mut scene = Scene::with_layout(cfg, layout, cfg.train.seed);
    if args.waypoints {
        let planner = yana_actor::sim::planner::Planner::new(scene.layout(), &cfg.reward);
        for (k, r) in scene.robots().iter().enumerate() {
            let path = planner.path([r.pose.x, r.pose.y], [r.goal.x, r.goal.y]).with_context(|| format!("--waypoints: no path for {}", robot_namespace(k)))?;
            bridge.set_path(k, path);
        }
    }
    let names: Vec<String> = (0..n).map(robot_namespace).collect();
    let others: Vec<String> = (0..strangers).map(stranger_namespace).collect();
    let others = if others.is_empty() { String::new() } else { format!("; strangers {}", others.join(", ")) };
    println!("sim --ros2: {} with {n} robots on domain {domain}: {}{others} (waiting for their drive nodes)", sc.name, names.join(", "));
    let start = Instant::now();
    let period = Duration::from_secs_f64(f64::from(cfg.sim.dt));
    while !scene.episode_over() {
        let step_start = Instant::now();
        let actions = bridge.exchange(&scene)?;
        scene.step(&actions);
        if args.real_time
            && let Some(rest) = period.checked_sub(step_start.elapsed())
        {
            std::thread::sleep(rest);
        }
    }
    bridge.last_look(&scene)?;
    let endings: Vec<RobotEnding> = scene
        .stats()
        .iter()
        .enumerate()
        .map(|(k, s)| RobotEnding {
            namespace: robot_namespace(k),
            ending: match s.ending {
                Some(yana_actor::sim::Ending::Goal) => "goal",
                Some(yana_actor::sim::Ending::Collision) => "collision",
                _ => "timeout",
            },
            steps: s.steps,
        })
        .collect();
    for e in &endings {
        println!("{}: {} after {} steps", e.namespace, e.ending, e.steps);
    }
    let reached = endings.iter().filter(|e| e.ending == "goal").count();
    let collided = endings.iter().filter(|e| e.ending == "collision").count();
    println!("sim --ros2: {reached} of {n} at their goals, {collided} collided, {} scene steps in {:.2} s", scene.episode_step(), start.elapsed().as_secs_f64());
    bridge.finish()
}
