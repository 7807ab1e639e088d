//! `launcher bench --ros2`: the drive node's latency, scan in to `cmd_vel` out. A drive node
//! (the recommended model, 3 neighbours) runs in a thread on its own DDS participant; a robot
//! on another participant of this process publishes odometry, the neighbours' odometry and a
//! 360-beam scan, and waits for the command each time. Rows: inside the node (from taking the
//! scan to publishing the command: sector mapping, features, the forward pass, the write),
//! the robot's round trip (that, plus DDS both ways over the loopback), and the forward pass
//! alone; p50 and p99 over `--quick` 100 / 1,000 scans. Writes `bench-ros2.csv`.

use super::{BenchArgs, Table, percentile};
use crate::ros2::drive::{DriveNode, load_model};
use crate::ros2::msgs::{Header, LaserScan, Odometry, PoseStamped, Time, Twist};
use crate::ros2::pilot::{Pilot, PilotConfig};
use crate::ros2::topics;
use anyhow::{Context, Result, bail};
use ros2_client::dds::rustdds::mio1::{Events, Interest, Poll, Token};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

fn odom(x: f64, y: f64, yaw: f64, t: f64) -> Odometry {
    Odometry::planar(Time::from_secs(t), "map", "", x, y, yaw, 0.2, 0.0)
}

/// `launcher bench --ros2`.
pub(super) fn run(a: &BenchArgs) -> Result<()> {
    let n = if a.quick { 100 } else { 1000 };
    let model = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../results/models/yana");
    let model = if model.exists() { model } else { std::path::PathBuf::from("results/models/yana") };
    let (mut policy, cfg, _) = load_model(&model, None)?;
    // The forward pass alone, on the same input size (3 edges).
    let node_in = [1.0f32; yana_shared::NODE_DIM];
    let edges = [[0.5f32; yana_shared::EDGE_WIDTH]; 3];
    let forward: Vec<f64> = (0..n)
        .map(|_| {
            let t = Instant::now();
            std::hint::black_box(policy.act_one(&node_in, &edges));
            t.elapsed().as_secs_f64() * 1e6
        })
        .collect();
    let domain = 200 + (std::process::id() % 30) as u16;
    let neighbours: Vec<String> = ["robot_2", "robot_3", "robot_4"].map(String::from).to_vec();
    let pilot = Pilot::new(PilotConfig::new(cfg.sim.clone()), policy, neighbours.len());
    let node = DriveNode::open(pilot, domain, "robot_1", &neighbours, &[], None)?;
    let stop = Arc::new(AtomicBool::new(false));
    let stop_node = stop.clone();
    let worker = std::thread::spawn(move || node.run_until(|| stop_node.load(Ordering::Relaxed)));

    // The robot.
    let mut robot = topics::node(domain, "/", "bench_robot")?;
    let (sensor, reliable) = (topics::sensor_qos(), topics::reliable_qos());
    let scan_pub = robot.create_publisher::<LaserScan>(&topics::topic::<LaserScan>(&robot, "/robot_1", topics::SCAN, &sensor)?, Some(sensor.clone()))?;
    let odom_pub = robot.create_publisher::<Odometry>(&topics::topic::<Odometry>(&robot, "/robot_1", topics::ODOM, &reliable)?, Some(reliable.clone()))?;
    let goal_pub = robot.create_publisher::<PoseStamped>(&topics::topic::<PoseStamped>(&robot, "/robot_1", topics::GOAL, &reliable)?, Some(reliable.clone()))?;
    let mut n_pubs = Vec::new();
    for ns in &neighbours {
        n_pubs.push(robot.create_publisher::<Odometry>(&topics::topic::<Odometry>(&robot, &format!("/{ns}"), topics::ODOM, &reliable)?, Some(reliable.clone()))?);
    }
    let mut cmd = robot.create_subscription::<Twist>(&topics::topic::<Twist>(&robot, "/robot_1", topics::CMD_VEL, &reliable)?, Some(reliable.clone()))?;
    let mut poll = Poll::new()?;
    poll.registry().register(&mut cmd, Token(0), Interest::READABLE)?;
    let mut events = Events::with_capacity(8);
    let beams = 360;
    let inc = std::f32::consts::TAU / beams as f32;
    let mut goal = PoseStamped::default();
    goal.pose.position.x = 50.0;
    let mut round_trip = Vec::new();
    let warm = 20;
    let start = Instant::now();
    let mut k = 0usize;
    while round_trip.len() < n {
        if start.elapsed() > Duration::from_secs(120) {
            bail!("bench --ros2: only {} of {n} commands came back in 120 s", round_trip.len());
        }
        let t = 0.1 * (k + 1) as f64;
        k += 1;
        let _ = goal_pub.publish(goal.clone());
        for (j, p) in n_pubs.iter().enumerate() {
            let _ = p.publish(odom(1.0 + j as f64, 2.0, 0.5, t));
        }
        let _ = odom_pub.publish(odom(0.01 * k as f64, 0.0, 0.0, t));
        // Let the odometry land first: the node acts on the scan once its odometry is there.
        std::thread::sleep(Duration::from_millis(2));
        let scan = LaserScan {
            header: Header { stamp: Time::from_secs(t), frame_id: "base_scan".into() },
            angle_min: -std::f32::consts::PI,
            angle_max: std::f32::consts::PI - inc,
            angle_increment: inc,
            scan_time: 0.1,
            range_min: 0.1,
            range_max: 12.0,
            ranges: (0..beams).map(|b| 2.0 + (b as f32 * 0.1).sin()).collect(),
            ..Default::default()
        };
        while cmd.take().ok().flatten().is_some() {}
        let sent = Instant::now();
        scan_pub.publish(scan).map_err(|e| anyhow::anyhow!("scan: {e:?}"))?;
        let mut got = false;
        while sent.elapsed() < Duration::from_millis(500) && !got {
            poll.poll(&mut events, Some(Duration::from_millis(5))).context("poll")?;
            got = cmd.take().ok().flatten().is_some();
        }
        if got && k > warm {
            round_trip.push(sent.elapsed().as_secs_f64() * 1e6);
        }
    }
    stop.store(true, Ordering::Relaxed);
    let summary = worker.join().map_err(|_| anyhow::anyhow!("the drive node's thread panicked"))??;
    let inside: Vec<f64> = summary.answer_us.iter().copied().skip(warm).collect();
    let mut t = Table::default();
    eprintln!("the drive node's latency over {n} scans (360 beams, 3 neighbours)");
    t.push("ros2_node_scan_to_cmd_vel_us_p50", percentile(inside.clone(), 0.5), "us");
    t.push("ros2_node_scan_to_cmd_vel_us_p99", percentile(inside, 0.99), "us");
    t.push("ros2_round_trip_us_p50", percentile(round_trip.clone(), 0.5), "us");
    t.push("ros2_round_trip_us_p99", percentile(round_trip, 0.99), "us");
    t.push("ros2_forward_pass_us_p50", percentile(forward.clone(), 0.5), "us");
    t.push("ros2_forward_pass_us_p99", percentile(forward, 0.99), "us");
    t.push("cores", std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1) as f64, "cores");
    std::fs::create_dir_all(&a.out).with_context(|| format!("cannot create {}", a.out.display()))?;
    let csv = a.out.join("bench-ros2.csv");
    t.write_csv(&csv)?;
    eprintln!("{}", csv.display());
    Ok(())
}
