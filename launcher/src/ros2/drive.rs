//! `launcher drive`: a ROS 2 node that drives one robot with a trained policy, over DDS
//! (RustDDS through `ros2-client`; no installed ROS). The worker: topics, the poll loop,
//! recording, shutdown. What it decides is [`super::pilot`]'s, pure.
//!
//! Under the robot's namespace it takes `scan`, `odom`, `goal_pose` and `plan`, each
//! neighbour's `<ns>/odom`, and behind the stranger shield each stranger's `<ns>/odom`, and
//! publishes `cmd_vel` ([`super::topics`] has the QoS of each).

use super::msgs::{LaserScan, Odometry, Path, PoseStamped, Stamped, Twist, Vector3};
use super::pilot::{Command, MessageError, Pilot, PilotConfig, Why};
use super::recording::{self, Recorder};
use super::topics;
use anyhow::{Context as _, Result, anyhow, bail};
use clap::Args;
use ros2_client::dds::rustdds::mio1::{Events, Interest, Poll, Token};
use ros2_client::{Node, Publisher, Subscription};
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
}

/// Token of the own topics; neighbour `i` is `NEIGHBOUR + i`, stranger `j` follows them.
const SCAN: Token = Token(0);
const ODOM: Token = Token(1);
const GOAL: Token = Token(2);
const PLAN: Token = Token(3);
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
    goal: Subscription<PoseStamped>,
    plan: Subscription<Path>,
    neighbours: Vec<(String, Subscription<Odometry>)>,
    strangers: Vec<(String, Subscription<Odometry>)>,
    cmd_vel: Publisher<Twist>,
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
    let mut out = Vec::new();
    loop {
        match sub.take() {
            Ok(Some((m, _))) => out.push(Ok(m)),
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
    pub fn open(pilot: Pilot, domain: u16, ns: &str, neighbours: &[String], strangers: &[String], record: Option<&std::path::Path>) -> Result<Self> {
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
        let goal_t = topics::topic::<PoseStamped>(&node, &ns, topics::GOAL, &reliable)?;
        let mut goal = node.create_subscription(&goal_t, Some(reliable.clone())).context("subscribing goal_pose")?;
        let plan_t = topics::topic::<Path>(&node, &ns, topics::PLAN, &reliable)?;
        let mut plan = node.create_subscription(&plan_t, Some(reliable.clone())).context("subscribing plan")?;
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
        let cmd_t = topics::topic::<Twist>(&node, &ns, topics::CMD_VEL, &reliable)?;
        let cmd_vel = node.create_publisher(&cmd_t, Some(reliable.clone())).context("publishing cmd_vel")?;
        let poll = Poll::new().context("mio poll")?;
        let reg = poll.registry();
        reg.register(&mut scan, SCAN, Interest::READABLE)?;
        reg.register(&mut odom, ODOM, Interest::READABLE)?;
        reg.register(&mut goal, GOAL, Interest::READABLE)?;
        reg.register(&mut plan, PLAN, Interest::READABLE)?;
        for (i, (_, s)) in subs.iter_mut().enumerate() {
            reg.register(s, Token(NEIGHBOUR + i), Interest::READABLE)?;
        }
        for (j, (_, s)) in stranger_subs.iter_mut().enumerate() {
            reg.register(s, Token(NEIGHBOUR + subs.len() + j), Interest::READABLE)?;
        }
        let recorder = record.map(Recorder::create).transpose()?;
        Ok(Self {
            pilot,
            _node: node,
            ns,
            scan,
            odom,
            goal,
            plan,
            neighbours: subs,
            strangers: stranger_subs,
            cmd_vel,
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
    fn take<M>(&mut self, sub: impl Fn(&Self) -> &Subscription<M>, what: &'static str, topic: &str, mut handle: impl FnMut(&mut Self, &M) -> Result<(), MessageError>)
    where
        M: 'static + serde::de::DeserializeOwned + super::msgs::RosMessage + Serialize + Stamped,
    {
        for m in drain(sub(self)) {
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
        self.take(|n| &n.scan, "scan", &scan, |n, m| {
            n.pilot.scan(m, n.now())?;
            n.scan_taken = Some(Instant::now());
            Ok(())
        });
        self.take(|n| &n.odom, "odom", &odom, |n, m| n.pilot.odom(m, n.now()));
        self.take(|n| &n.goal, "goal_pose", &goal, |n, m| {
            n.pilot.goal(m)?;
            // One line per new goal (a goal sent again is not news).
            let at = [m.pose.position.x, m.pose.position.y];
            if n.last_goal != Some(at) {
                tracing::info!("{}: goal ({:.2}, {:.2})", n.ns, at[0], at[1]);
                n.last_goal = Some(at);
            }
            Ok(())
        });
        self.take(|n| &n.plan, "plan", &plan, |n, m| {
            n.pilot.path(m)?;
            tracing::info!("{}: a path of {} waypoints", n.ns, m.poses.len());
            Ok(())
        });
        for i in 0..self.neighbours.len() {
            let topic = self.neighbours[i].0.clone();
            self.take(|n| &n.neighbours[i].1, "neighbour odom", &topic, |n, m| n.pilot.neighbour_odom(i, m, n.now()));
        }
        for j in 0..self.strangers.len() {
            let topic = self.strangers[j].0.clone();
            self.take(|n| &n.strangers[j].1, "stranger odom", &topic, |n, m| n.pilot.stranger_odom(j, m, n.now()));
        }
    }

    fn send(&mut self, c: Command) {
        let twist = Twist { linear: Vector3 { x: f64::from(c.v), ..Default::default() }, angular: Vector3 { z: f64::from(c.omega), ..Default::default() } };
        if let Err(e) = self.cmd_vel.publish(twist) {
            tracing::warn!("{}: cmd_vel not sent: {e:?}", self.ns);
            return;
        }
        self.summary.commands += 1;
        self.summary.shielded += u64::from(c.why == Why::Shielded);
        if let Some(t) = self.scan_taken.take() {
            self.summary.answer_us.push(t.elapsed().as_secs_f64() * 1e6);
        }
        recording::write_or_stop(&mut self.recorder, &topics::full_name(&self.ns, topics::CMD_VEL), &twist, None);
        if self.why != Some(c.why) {
            let text = match c.why {
                Why::Driving => format!("driving ({} neighbour(s) heard from)", c.edges),
                Why::Shielded => format!("shielded: ORCA's velocity instead of the policy's ({} neighbour(s) heard from)", c.edges),
                Why::GoalReached => "goal reached: stopped".into(),
                Why::NoGoal => "no goal: stopped".into(),
                Why::NoScan => format!("no scan for {:.2} s: stopped", self.pilot.config().timeout_s),
                Why::NoOdom => format!("no odometry for {:.2} s: stopped", self.pilot.config().timeout_s),
            };
            if matches!(c.why, Why::NoScan | Why::NoOdom) {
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
    if !(args.timeout_s > 0.0 && args.neighbour_timeout_s > 0.0 && args.lookahead_m >= 0.0) {
        bail!("--timeout-s and --neighbour-timeout-s must be positive and --lookahead-m not negative");
    }
    if !(args.stranger_radius_m > 0.0 && args.stranger_radius_m.is_finite()) {
        bail!("--stranger-radius-m must be positive, got {}", args.stranger_radius_m);
    }
    if !args.strangers.is_empty() && shield.is_none() {
        bail!("--strangers: --model {} drives without the stranger shield (its model.toml says no shield); give --model DIR+shield to drive it behind one", args.model.display());
    }
    if shield.is_some_and(|w| !w.robots) && args.strangers.is_empty() {
        tracing::warn!("--model {} is evaluated behind the stranger shield, but no --strangers are given: it has nothing to keep out of the way of, and the network drives alone", args.model.display());
    }
    let pilot_cfg = PilotConfig {
        timeout_s: args.timeout_s,
        neighbour_timeout_s: args.neighbour_timeout_s,
        lookahead_m: args.lookahead_m,
        stranger_radius_m: args.stranger_radius_m,
        ..PilotConfig::new(cfg.sim.clone())
    };
    let mut pilot = Pilot::new(pilot_cfg, policy, args.neighbours.len());
    let shielded = shield.is_some_and(|w| w.robots || !args.strangers.is_empty());
    if let Some(w) = shield.filter(|_| shielded) {
        pilot = pilot.with_shield(w.shield(&cfg), args.strangers.len());
    }
    let domain = topics::domain_id(args.domain_id)?;
    let node = DriveNode::open(pilot, domain, &args.namespace, &args.neighbours, &args.strangers, args.record.as_deref())?;
    tracing::info!(
        "drive: {} on domain {domain}, model {}, {} neighbour(s), {} stranger(s){}; v in [{}, {}] m/s, omega in [{}, {}] rad/s, every {} s",
        node.ns,
        args.model.display(),
        args.neighbours.len(),
        args.strangers.len(),
        match shield {
            Some(ShieldFor { robots: true, room: false }) => " behind the stranger shield, for the neighbours too",
            Some(ShieldFor { robots: true, room: true }) => " behind the stranger shield, for the neighbours and the walls its scan sees too",
            Some(ShieldFor { robots: false, room: true }) if shielded => " behind the stranger shield, for the walls its scan sees too",
            Some(_) if shielded => " behind the stranger shield",
            _ => "",
        },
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
