//! Docs that cannot drift from the tree: ARCHITECTURE.md's table of rooms names every source
//! file of the four crates; the figures README.md, RESULTS.md and the guides in docs/ quote
//! match the committed files they come from (`results/bench.csv`, the committed `eval.md`
//! tables); README stays short and its links, and the guides', lead to files that exist.

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Every `.rs` file under `dir` (relative to the root), recursively.
fn sources(dir: &str, out: &mut Vec<String>) {
    let mut entries: Vec<_> = std::fs::read_dir(root().join(dir)).expect("source dir").filter_map(|e| e.ok()).collect();
    entries.sort_by_key(|e| e.path());
    for e in entries {
        let name = e.file_name().to_string_lossy().into_owned();
        let rel = format!("{dir}/{name}");
        if e.path().is_dir() {
            sources(&rel, out);
        } else if name.ends_with(".rs") {
            out.push(rel);
        }
    }
}

/// Whether a line of the table names `file` (`a/src/b/c.rs`): by its whole path; as `c` in
/// braces after its folder (`a/src/b/{x,c}.rs`); or as its folder in backticks followed by
/// its stem in backticks on the line (`` `a/src/b/` (`x`, `c`) ``), or by the folder alone
/// when the line lists no stems after it (every file of that folder).
fn names(line: &str, file: &str) -> bool {
    let (dir, stem) = file.rsplit_once('/').map(|(d, f)| (format!("{d}/"), f.trim_end_matches(".rs"))).expect("a path");
    if line.contains(file) {
        return true;
    }
    if let Some(i) = line.find(&format!("{dir}{{")) {
        let rest = &line[i + dir.len() + 1..];
        if rest.split('}').next().is_some_and(|list| list.split(',').any(|s| s.trim() == stem)) {
            return true;
        }
    }
    let folder = format!("`{dir}`");
    match line.find(&folder) {
        Some(i) => {
            let after = &line[i + folder.len()..];
            let listed = after.trim_start().starts_with("(`");
            !listed || after.contains(&format!("`{stem}`"))
        }
        None => false,
    }
}

#[test]
fn architecture_lists_every_room() {
    let doc = std::fs::read_to_string(root().join("ARCHITECTURE.md")).expect("ARCHITECTURE.md");
    let table: Vec<&str> = doc.lines().filter(|l| l.starts_with('|')).collect();
    let mut files = Vec::new();
    for c in ["shared/src", "actor/src", "learner/src", "launcher/src"] {
        sources(c, &mut files);
    }
    assert!(files.len() > 100, "{} files", files.len());
    // A crate's root, a binary's main, a folder's mod.rs and its tests.rs are not rooms.
    let rooms = files.iter().filter(|f| !["lib.rs", "main.rs", "mod.rs", "tests.rs"].iter().any(|n| f.ends_with(&format!("/{n}"))));
    let missing: Vec<&String> = rooms.filter(|f| !table.iter().any(|l| names(l, f))).collect();
    assert!(missing.is_empty(), "ARCHITECTURE.md's table does not name: {missing:?}");
}

#[test]
fn the_rule_reads_each_form() {
    assert!(names("| x | `a/src/b.rs` |", "a/src/b.rs"));
    assert!(names("| x | `a/src/{b,c}.rs` |", "a/src/c.rs"));
    assert!(!names("| x | `a/src/{b,c}.rs` |", "a/src/d.rs"));
    assert!(names("| x | `a/src/s/` (`world`, `robot`) |", "a/src/s/robot.rs"));
    assert!(!names("| x | `a/src/s/` (`world`, `robot`) |", "a/src/s/lidar.rs"));
    assert!(names("| x | `a/src/dense/` |", "a/src/dense/gemm.rs"));
}

/// Where a figure quoted in a doc comes from.
enum From {
    /// A row of a committed `name,value,unit` CSV (`results/bench.csv` and its like), rounded
    /// to this many decimals (thousands separated when 0).
    Row(&'static str, &'static str, usize),
    /// Text that a committed table (an `eval.md`, a CSV) holds.
    Table(&'static str, &'static str),
}

const BENCH: &str = "results/bench.csv";
const OBS: &str = "results/bench-observation.csv";
const ROS2: &str = "results/ros2/bench-ros2.csv";
const VARIANTS: &str = "results/bench-variants.csv";
const DIRECT: &str = "results/waypoints/direct/eval.csv";
const PLANNED: &str = "results/waypoints/planned/eval.csv";
const ALONE_CROWD_STRAIGHT: &str = "results/waypoints/alone/crowd-straight/eval.csv";
const ALONE_CROWD_PLANNED: &str = "results/waypoints/alone/crowd-planned/eval.csv";

/// Figures the docs quote, each with the committed file it must match: (doc, the figure as the
/// doc writes it, where it comes from).
const QUOTES: &[(&str, &str, From)] = &[
    ("RESULTS.md", "| circle crossing, 12 robots | **0.96** | 0.05 |", From::Table("results/crowd/eval.csv", "YANA,12,circle-crossing-12,20,0.9625,")),
    ("RESULTS.md", "(2.30 with walls) | **0.74** | 1.05 |", From::Table("results/crowd/eval.csv", "ORCA,4,walkers-16,20,0.7375,")),
    ("README.md", "whole command took **27 min** then", From::Table("results/default-run/wall_time.csv", "total,1598,")),
    ("RESULTS.md", "in all (setup 2 s, build 884 s, training 686 s at about 430 updates/s", From::Table("results/default-run/wall_time.csv", "training,686,")),
    ("RESULTS.md", "| 1 | 1,872 s; best/ epoch 61 | **0.787 ± 0.008** (0.879 / 0.092 / 0.028) |", From::Table("results/recipes/validation.csv", "YANA-discomfort,2000,6040,0.879")),
    ("RESULTS.md", "| 1 | 2,097 s beside tests; best/ epoch 59 | 0.765 ± 0.009 (0.873 / 0.108 / 0.019) |", From::Table("results/recipes/validation.csv", "YANA-discomfort-s2,2000,6040,0.873")),
    ("RESULTS.md", "| 1 | 2,663 s beside builds and tests; best/ epoch 54 | 0.744 ± 0.009 (0.854 / 0.110 / 0.035) |", From::Table("results/recipes/validation.csv", "YANA-types,2000,6040,0.854")),
    ("RESULTS.md", "| 1 | 1,822 s; best/ epoch 46 | 0.733 ± 0.009 (0.828 / 0.096 / 0.076) |", From::Table("results/recipes/validation.csv", "YANA-crowded,2000,6040,0.828")),
    ("BENCHMARKS.md", "| inside the node (sectors, features, forward pass, DDS write) | 115 µs | 227 µs |", From::Row(ROS2, "ros2_node_scan_to_cmd_vel_us_p50", 0)),
    ("BENCHMARKS.md", "| inside the node (sectors, features, forward pass, DDS write) | 115 µs | 227 µs |", From::Row(ROS2, "ros2_node_scan_to_cmd_vel_us_p99", 0)),
    ("BENCHMARKS.md", "| the robot's round trip over DDS (loopback, both ways) | 427 µs | 816 µs |", From::Row(ROS2, "ros2_round_trip_us_p99", 0)),
    ("BENCHMARKS.md", "| inside the node as Nav2's controller (tf lookups, action feedback) | 108 µs | 182 µs |", From::Row(ROS2, "ros2_nav2_node_scan_to_cmd_vel_us_p50", 0)),
    ("BENCHMARKS.md", "| inside the node as Nav2's controller (tf lookups, action feedback) | 108 µs | 182 µs |", From::Row(ROS2, "ros2_nav2_node_scan_to_cmd_vel_us_p99", 0)),
    ("BENCHMARKS.md", "| its round trip over DDS | 391 µs | 597 µs |", From::Row(ROS2, "ros2_nav2_round_trip_us_p50", 0)),
    ("BENCHMARKS.md", "| the forward pass alone | 28.6 µs | 67.6 µs |", From::Row(ROS2, "ros2_forward_pass_us_p50", 1)),
    ("BENCHMARKS.md", "| the forward pass alone | 28.6 µs | 67.6 µs |", From::Row(ROS2, "ros2_forward_pass_us_p99", 1)),
    ("RESULTS.md", "| preset = realistic | 1.81 [1.64, 1.93] | 1.79 [1.71, 1.87] | 3.51 |", From::Table("results/robustness-noisy/perturb/preset=realistic/eval.md", "YANA 1.81 [1.64, 1.93], YANA-noisy 1.79 [1.71, 1.87], ORCA 3.51.")),
    ("RESULTS.md", "| preset = exact | 1.65 [1.54, 1.75] | 1.70 [1.61, 1.85] | 1.19 |", From::Table("results/robustness-noisy/perturb/preset=exact/eval.md", "YANA 1.65 [1.54, 1.75], YANA-noisy 1.70 [1.61, 1.85], ORCA 1.19.")),
    ("RESULTS.md", "| … of which with machinery and walkers | 1.64 [1.49, 1.76] | 1.63 [1.55, 1.70] | 2.15 |", From::Table("results/robustness-noisy/robustness.md", "| YANA-noisy | random-strangers | 1.55 [1.48, 1.69]; 0.805 | 1.63 [1.55, 1.70]; 0.796 |")),
    ("RESULTS.md", "| edges = perceived (no communication) | 1.73 [1.60, 1.88] | 1.81 [1.69, 1.89] | 2.13 |", From::Table("results/robustness-noisy/perturb/edges=perceived/eval.md", "YANA 1.73 [1.60, 1.88], YANA-noisy 1.81 [1.69, 1.89], ORCA 2.13.")),
    ("RESULTS.md", "| 1.66 / 1.66 / 1.77 | 1.70 / 1.70 / 1.75 | 2.72 / 4.39 / 6.32 |", From::Table("results/robustness-noisy/perturb/edge_position_std_m=0.3/eval.md", "YANA 1.77 [1.56, 1.91], YANA-noisy 1.75 [1.66, 1.89], ORCA 6.32.")),
    ("RESULTS.md", "| edge_latency_steps = 2 / 5 | 1.70 / 1.88 | 1.75 / 1.84 | 1.27 / 2.33 |", From::Table("results/robustness-noisy/perturb/edge_latency_steps=5/eval.md", "YANA 1.88 [1.71, 2.00], YANA-noisy 1.84 [1.78, 1.92], ORCA 2.33.")),
    ("RESULTS.md", "| edge_loss = 0.1 / 0.3 / 0.5 | 1.62 / 1.63 / 1.64 | 1.73 / 1.71 / 1.70 | 1.19 / 1.27 / 1.34 |", From::Table("results/robustness-noisy/perturb/edge_loss=0.5/eval.md", "YANA 1.64 [1.50, 1.76], YANA-noisy 1.70 [1.64, 1.83], ORCA 1.34.")),
    ("RESULTS.md", "| lidar_std_m = 0.05 / 0.1 | 1.65 / 1.66 | 1.72 / 1.70 | 1.18 / 1.18 |", From::Table("results/robustness-noisy/perturb/lidar_std_m=0.1/eval.md", "YANA 1.66 [1.53, 1.76], YANA-noisy 1.70 [1.63, 1.83], ORCA 1.18.")),
    ("RESULTS.md", "| **YANA, shielded** | **0.75 [0.72, 0.80]; 0.883** | **1.03 [0.94, 1.08]; 0.859** |", From::Table("results/shield/robustness/robustness.md", "| YANA-shield | random-strangers | 0.75 [0.72, 0.80]; 0.883 | 1.03 [0.94, 1.08]; 0.859 |")),
    ("RESULTS.md", "| ORCA | 1.03; 0.866 | 2.15; 0.761 |", From::Table("results/shield/robustness/robustness.md", "| ORCA | random-strangers | 1.03; 0.866 | 2.15; 0.761 |")),
    ("RESULTS.md", "| **the recommended network, shielded** | **0.864 ± 0.006** (0.915 / 0.051 / 0.035) | best |", From::Table("results/shield/validation.csv", "YANA-study-shield,2000,6040,0.9147")),
    ("RESULTS.md", "| ORCA (privileged) | 0.861 ± 0.007 (0.917 / 0.056 / 0.027) | 0.003 ± 0.008 |", From::Table("results/shield/validation.csv", "ORCA,2000,6040,0.917")),
    ("RESULTS.md", "with 5.25 [1.05, 8.00] summed collisions against ORCA's 6.30", From::Table("results/shield/shared-spaces-waypoints/eval.md", "YANA-shield 5.25 [1.05, 8.00], ORCA 6.30.")),
    ("RESULTS.md", "runs (ORCA 0.875) with 5.25", From::Table("results/shield/shared-spaces-waypoints/lookahead.csv", "1.0,scenarios-shared,ORCA,6.30,0.10,6.05,0.875")),
    ("RESULTS.md", "arrive in 0.866 of their", From::Table("results/shield/shared-spaces-waypoints/lookahead.csv", "1.0,scenarios-shared,YANA-shield,5.25,3.08,1.44,0.866")),
    ("RESULTS.md", "2 m costs YANA success (0.788 against 0.984)", From::Table("results/shield/shared-spaces-waypoints/lookahead.csv", "2.0,scenarios-waypoints,YANA,2.30,0.00,0.00,0.788")),
    ("docs/ROS2.md", "in 246 scene steps (60 and 57 of the two nodes' commands the\nshield's)", From::Table("results/ros2/two-loaders.txt", "sim --ros2: 2 of 2 at their goals, 0 collided, 246 scene steps")),
    ("RESULTS.md", "strangers 0.175 / 0.278 / 0.443 mean collisions", From::Table("results/shield/node/standard/eval.csv", "YANA-nodeshield,2,random-strangers,1500,0.8890,")),
    ("RESULTS.md", "strangers 0.175 / 0.278 / 0.443 mean collisions", From::Table("results/shield/node/standard/eval.csv", "YANA-nodeshield,4,random-strangers,1500,0.8402,")),
    ("RESULTS.md", "`deploy/scenarios-shared/` 2.18 [0.80, 4.45] summed collisions", From::Table("results/shield/node/shared-spaces/eval.md", "YANA-nodeshield 2.18 [0.80, 4.45], ORCA 5.60.")),
    ("RESULTS.md", "| 0.814 ± 0.007 shielded (0.875 / 0.060 / 0.065) | 0.050 ± 0.008 below", From::Table("results/recipes/validation-shielded-training.csv", "YANA-shielded-training,2000,6040,0.8745033,0.060099337,0.065397")),
    ("README.md", "paper's 18 experiments: summed collisions              0.00          0.00 [0.00, 0.60]  within", From::Table("results/default-run/check-eval.md", "all 18 experiments of this part: this run 0.00.")),
    ("README.md", "with machinery and walkers: summed collisions          0.42          0.41 [0.29, 0.53]  within", From::Table("results/default-run/check-eval.md", "all 6 experiments of this part: this run 0.42.")),
    ("README.md", "with machinery and walkers: success                    0.90          0.93 [0.91, 0.94]  worse", From::Table("results/default-run/check.txt", "with machinery and walkers: success                    0.90          0.93 [0.91, 0.94]  worse")),
    ("README.md", "checked **every figure within**: 0.00, 0.00, success 0.97, 0.38\namong machinery and walkers, success 0.94", From::Table("results/default-run/repeat/check.txt", "with machinery and walkers: success                    0.94          0.93 [0.91, 0.94]  within")),
    ("RESULTS.md", "**0.38 among machinery and walkers,\nsuccess 0.94**", From::Table("results/default-run/repeat/check-eval.md", "all 6 experiments of this part: this run 0.38.")),
    ("RESULTS.md", "with machinery and walkers **0.42 against 0.41**", From::Table("results/default-run/check-eval.md", "all 6 experiments of this part: this run 0.42.")),
    ("RESULTS.md", "`check-room-eval.csv`): 0.00 / 0.00 (success 0.97)\n/ 0.42 (success 0.92)", From::Table("results/default-run-2026-12-22/check-room-eval.md", "all 18 experiments of this part: model 0.00.")),
    ("README.md", "summed collisions          0.42          0.41 [0.29, 0.53]  within\n  with machinery and walkers: success                    0.90          0.93 [0.91, 0.94]", From::Table("results/models/yana/check.toml", "strangers_collisions = 0.41000000000000003\nstrangers_success = 0.927")),
    ("RESULTS.md", "`check-room-eval.csv`): 0.00 / 0.00 (success 0.97)\n/ 0.42 (success 0.92)", From::Table("results/default-run-2026-12-22/check-room-eval.csv", "model,4,random-strangers,100,0.8875,")),
    ("README.md", "**0.43 [0.38, 0.46]; 0.912** (`results/shield/room/robustness/robustness.md`)", From::Table("results/shield/room/robustness/robustness.md", "| YANA-shield-room | random-strangers | 0.43 [0.38, 0.46]; 0.912 | 0.72 [0.67, 0.78]; 0.887 |")),
    ("README.md", "summed\ncollisions 0.00 over 5 repeats of the paper's 18 experiments, 0.00 over 100 random test\nepisodes per robot count (success 0.97) and 0.41 among machinery and walkers (success\n0.93)", From::Table("results/models/yana/check.toml", "paper_collisions = 0.0\nrandom_collisions = 0.0\nrandom_success = 0.968")),
    ("RESULTS.md", "YA(n)A sums **0.53** collisions against YANA's 0.43", From::Table("results/shield/room/ablation/eval.csv", "YA(n)A-shield-room,4,random-strangers,1500,0.8348,")),
    ("RESULTS.md", "**0.908 ± 0.005** (success 0.933, collisions 0.025, timeouts 0.041) against 0.879 ± 0.006", From::Table("results/shield/room/validation.csv", "YANA-shield-room,2000,6040,0.9334437,0.025331127,0.041225165,0.9081126,0.0050")),
    ("RESULTS.md", "| random episodes with strangers: summed collisions; success | 0.62 [0.57, 0.65]; 0.897 | **0.43 [0.38, 0.46]; 0.912** | 1.03; 0.866 |", From::Table("results/shield/room/robustness/robustness.md", "| YANA-shield-room | random-strangers | 0.43 [0.38, 0.46]; 0.912 | 0.72 [0.67, 0.78]; 0.887 |")),
    ("RESULTS.md", "| random episodes without strangers | 0.09 [0.07, 0.11]; 0.965 | **0.00 [0.00, 0.00]; 0.972** | 0.16; 0.937 |", From::Table("results/shield/room/robustness/robustness.md", "| YANA-shield-room | random | 0.00 [0.00, 0.00]; 0.972 | 0.02 [0.02, 0.03]; 0.981 |")),
    ("RESULTS.md", "| `deploy/scenarios-shared/` on waypoints, summed; success | 1.98 [0.40, 3.25]; 0.911 | **1.67 [0.20, 2.70]; 0.921** | 6.30; 0.875 |", From::Table("results/shield/room/shared-spaces-waypoints/eval.md", "YANA-shield-robots 1.98 [0.40, 3.25], YANA-shield-room 1.67 [0.20, 2.70], ORCA 6.30.")),
    ("RESULTS.md", "| … the drive node's shield (`+nodeshield`), on waypoints | 2.98 [2.40, 3.35]; 0.860 | 2.55 [1.55, 3.35]; **0.872** | |", From::Table("results/shield/room/node-shared-spaces-waypoints/eval.md", "YANA-nodeshield-robots 2.98 [2.40, 3.35], YANA-nodeshield-room 2.55 [1.55, 3.35], ORCA 6.30.")),
    ("RESULTS.md", "| … 4 robots among 16 walkers | 2.70; 0.125 | 1.15; 0.125 | 1.05; 0.738 |", From::Table("results/shield/room/crowd/eval.csv", "YANA-shield-room,4,walkers-16,20,0.1250,")),
    ("RESULTS.md", "scores **0.879 ± 0.006** (success 0.921, collisions 0.042, timeouts 0.037)", From::Table("results/shield/robots/validation.csv", "YANA-shield-robots,2000,6040,0.92086095,0.042218544,0.03692053,0.8786424,0.0058")),
    ("RESULTS.md", "| random episodes with strangers: summed collisions; success | 0.75 [0.72, 0.80]; 0.883 | **0.62 [0.57, 0.65]; 0.897** | 1.03; 0.866 |", From::Table("results/shield/robots/robustness/robustness.md", "| YANA-shield-robots | random-strangers | 0.62 [0.57, 0.65]; 0.897 | 0.89 [0.86, 0.92]; 0.871 |")),
    ("RESULTS.md", "| the paper's 18 experiments, summed | 0.08 [0.00, 0.25] | **0.00 [0.00, 0.00]** | 0.00 |", From::Table("results/shield/robots/standard/eval.md", "all 18 experiments of this part: YANA-shield 0.08 [0.00, 0.25], YANA-shield-robots 0.00 [0.00, 0.00], ORCA 0.00.")),
    ("RESULTS.md", "| `deploy/scenarios-shared/`, summed; success | 2.97 [2.50, 3.40]; 0.728 | 2.68 [1.85, 3.40]; 0.731 | 5.60; 0.898 |", From::Table("results/shield/robots/shared-spaces/eval.md", "YANA-shield 2.97 [2.50, 3.40], YANA-shield-robots 2.68 [1.85, 3.40], ORCA 5.60.")),
    ("RESULTS.md", "| **YANA behind the shield for the robots too, 3 seeds** | **1.98 [0.40, 3.25]** | 1.57 | **0.911** | 0.83 / 0.88 / 0.68 |", From::Table("results/shield/robots/shared-spaces-waypoints/eval.md", "all 18 experiments of this part: YANA-shield-robots 1.98 [0.40, 3.25], ORCA 6.30.")),
    ("RESULTS.md", "0.83 / 0.88 / 0.68 |", From::Table("results/shield/robots/shared-spaces-waypoints/eval.csv", "YANA-shield-robots,4,loader-aisle,60,0.6792,")),
    ("RESULTS.md", "(`+nodeshield+robots`) | 2.98 [2.40, 3.35] |", From::Table("results/shield/robots/node-shared-spaces-waypoints/eval.md", "YANA-nodeshield-robots 2.98 [2.40, 3.35], ORCA 6.30.")),
    ("RESULTS.md", "1.67 [0.20, 2.70] collisions against ORCA's 6.30", From::Table("results/shield/room/shared-spaces-waypoints/eval.md", "YANA-shield-room 1.67 [0.20, 2.70], ORCA 6.30.")),
    ("RESULTS.md", "without strangers 0.12 against 0.17; the\npaper's 18 experiments and circle and square crossing 0.00 (ORCA 0.00)", From::Table("results/shield/robots/standard-waypoints/eval.md", "all 18 experiments of this part: YANA-shield-robots 0.00 [0.00, 0.00], ORCA 0.00.")),
    ("RESULTS.md", "| 4 robots among 16 walkers (half ignore them) | 0.01 | 3.65 (all with walkers) | 0.15 | 2.60 (2.30 with walls) |", From::Table("results/crowd/eval.csv", "YANA-shield,4,walkers-16,20,0.1500,")),
    ("docs/ROS2.md", "p50\n115 µs, p99 227 µs", From::Row(ROS2, "ros2_node_scan_to_cmd_vel_us_p50", 0)),
    ("docs/ROS2.md", "p50\n115 µs, p99 227 µs", From::Row(ROS2, "ros2_node_scan_to_cmd_vel_us_p99", 0)),
    ("docs/ROS2.md", "p50 427 µs, p99 816 µs", From::Row(ROS2, "ros2_round_trip_us_p50", 0)),
    ("docs/ROS2.md", "p50 427 µs, p99 816 µs", From::Row(ROS2, "ros2_round_trip_us_p99", 0)),
    ("docs/ROS2.md", "p50 108 µs, p99 182 µs inside the node", From::Row(ROS2, "ros2_nav2_node_scan_to_cmd_vel_us_p50", 0)),
    ("RESULTS.md", "| circle-16, 1 robot | 0.34 / 0.11 / 0.55 | 0.30 / 0.49 / 0.21 | 0.35 / 0.65 / 0.00 |", From::Table("results/crowd/suite/eval.csv", "YANA-alone,1,circle-16,500,0.3000")),
    ("RESULTS.md", "| circle-16, 4 robots | 0.37 / 0.56 / 0.49 | 0.32 / 2.08 / 0.16 | 0.23 / 3.08 / 0.01 |", From::Table("results/crowd/suite/eval.csv", "ORCA,4,circle-16,500,0.2255")),
    ("results/crowd/validation/README.md", "| `crowded` (`strangers-crowded.toml`) | 1–2 machines, 1–6 walkers, discomfort | 0.374 | 0.39 / 0.61 |", From::Table("results/crowd/validation/eval.csv", "crowded,1,square-16,500,0.6080")),
    ("results/crowd/validation/README.md", "the same, with a time penalty of 0.1 a step | 0.082 | 0.37 / 0.39 |", From::Table("results/crowd/validation/crowd-16-time.csv", "crowd-16-time,1,circle-16,500,0.3740,")),
    ("results/crowd/validation/README.md", "the same, with a time penalty of 0.1 a step | 0.082 | 0.37 / 0.39 |", From::Table("results/crowd/validation/crowd-16-time.csv", "crowd-16-time,1,square-16,500,0.3920,")),
    ("results/crowd/validation/README.md", "chose epoch 2 (score 0.3221 ± 0.0331 on 300", From::Table("results/recipes/crowd-16-warm/selection.csv", "2,184,9000,0.2759,300,916,0.6299,0.3079,0.0622,0.3221,0.0331,true")),
    ("results/crowd/validation/README.md", "(epoch 11: success 0.40, collisions 0.57)", From::Table("results/recipes/crowd-16-warm-critic/epochs.csv", "11,1093,54006,30,87,0.4023,0.5747,")),
    ("results/crowd/validation/README.md", "over epoch\n30 (0.1594)", From::Table("results/recipes/crowd-16-warm-critic/selection.csv", "30,3012,149016,0.1609,300,916,0.5742,0.4148,0.0109,0.1594,")),
    ("results/crowd/validation/README.md", "epochs 28 and 30 (0.1408, 0.1583;", From::Table("results/recipes/crowd-16-warm/selection.csv", "28,2810,139004,0.2069,300,916,0.5502,0.4094,0.0404,0.1408,")),
    ("results/crowd/validation/README.md", "(in-training success 0.13, collisions\n0.86", From::Table("results/recipes/crowd-16-warm/epochs.csv", "3,285,14010,30,87,0.1264,0.8621,")),
    ("RESULTS.md", "| 0.543 ± 0.007 | 0.66 / 0.65 |", From::Table("results/crowd/validation/scores.csv", "crowded-crowds,results/crowd/validation/crowded-crowds.csv,12,0.5425,0.0073")),
    ("RESULTS.md", "| 0.543 ± 0.007 | 0.66 / 0.65 |", From::Table("results/crowd/validation/crowded-crowds.csv", "crowded-crowds,1,circle-16,500,0.6580,")),
    ("RESULTS.md", "| 0.726 ± 0.007 | 0.78 / 0.78 |", From::Table("results/crowd/validation/scores.csv", "crowded-crowds-ramp,results/crowd/validation/crowded-crowds-ramp.csv,12,0.7263,0.0065")),
    ("RESULTS.md", "| circle-16, 1 robot | 0.79 / 0.19 / 0.02 | 0.64 / 0.19 / 0.17 | 0.35 / 0.65 / 0.00 |", From::Table("results/crowd/search-test/eval.csv", "crowded-crowds-ramp,1,circle-16,500,0.7880,")),
    ("RESULTS.md", "success\n0.25, collisions 2.90 against ORCA's 0.75 and 1.00", From::Table("results/crowd/search-walkers-16/eval.csv", "crowded-crowds-ramp,4,walkers-16,20,0.2500,")),
    ("results/crowd/validation/README.md", "was then the best: **0.726 ±\n0.007**", From::Table("results/crowd/validation/scores.csv", "crowded-crowds-ramp,results/crowd/validation/crowded-crowds-ramp.csv,12,0.7263,0.0065")),
    ("RESULTS.md", "| 0.607 ± 0.007 | 0.62 / 0.68 |", From::Table("results/crowd/validation/scores.csv", "crowded-crowds-ramp-seed2,results/crowd/validation/crowded-crowds-ramp-seed2.csv,12,0.6071,0.0074")),
    ("RESULTS.md", "| 0.607 ± 0.007 | 0.62 / 0.68 |", From::Table("results/crowd/validation/crowded-crowds-ramp-seed2.csv", "crowded-crowds-ramp-seed2,1,circle-16,500,0.6200,")),
    ("RESULTS.md", "| 0.876 ± 0.005 | 0.92 / 0.89 |", From::Table("results/crowd/validation/scores.csv", "crowded-crowds-ramp-attention,results/crowd/validation/crowded-crowds-ramp-attention.csv,12,0.8763,0.0047")),
    ("RESULTS.md", "| 0.876 ± 0.005 | 0.92 / 0.89 |", From::Table("results/crowd/validation/crowded-crowds-ramp-attention.csv", "crowded-crowds-ramp-attention,1,circle-16,500,0.9220,")),
    ("results/crowd/validation/README.md", "was then the best: **0.876 ± 0.005**", From::Table("results/crowd/validation/scores.csv", "crowded-crowds-ramp-attention,results/crowd/validation/crowded-crowds-ramp-attention.csv,12,0.8763,0.0047")),
    ("RESULTS.md", "| circle-16, 1 robot | **0.94 / 0.06** / 0.00 | 0.97 / 0.02 / 0.01 |", From::Table("results/crowd/search-test-attention/eval.csv", "attention,1,circle-16,500,0.9420,")),
    ("RESULTS.md", "| circle-16, 1 robot | **0.94 / 0.06** / 0.00 | 0.97 / 0.02 / 0.01 |", From::Table("results/crowd/search-test-attention/eval.csv", "attention-shield,1,circle-16,500,0.9720,")),
    ("RESULTS.md", "| square-16, 1 robot | **0.85 / 0.15** / 0.00 |", From::Table("results/crowd/search-test-attention/eval.csv", "attention,1,square-16,500,0.8500,")),
    ("RESULTS.md", "behind the shield 0.975 success, 0.10\ncollisions", From::Table("results/crowd/search-walkers-16-attention/eval.csv", "attention-shield,4,walkers-16,20,0.9750,")),
    ("RESULTS.md", "alone 0.66 success, 1.35 collisions", From::Table("results/crowd/search-walkers-16-attention/eval.csv", "attention,4,walkers-16,20,0.6625,")),
    ("RESULTS.md", "| 0.733 ± 0.006 | 0.73 / 0.76 |", From::Table("results/crowd/validation/scores.csv", "crowded-crowds-ramp-attention-seed2,results/crowd/validation/crowded-crowds-ramp-attention-seed2.csv,12,0.7330,0.0062")),
    ("RESULTS.md", "| 0.733 ± 0.006 | 0.73 / 0.76 |", From::Table("results/crowd/validation/crowded-crowds-ramp-attention-seed2.csv", "crowded-crowds-ramp-attention-seed2,1,circle-16,500,0.7260,")),
    ("results/crowd/validation/README.md", "scores **0.733 ± 0.006**, against the", From::Table("results/crowd/validation/scores.csv", "crowded-crowds-ramp-attention-seed2,results/crowd/validation/crowded-crowds-ramp-attention-seed2.csv,12,0.7330,0.0062")),
    ("RESULTS.md", "| 0.705 ± 0.006 | 0.71 / 0.66 |", From::Table("results/crowd/validation/scores.csv", "crowded-crowds-ramp-attention-seed3,results/crowd/validation/crowded-crowds-ramp-attention-seed3.csv,12,0.7054,0.0061")),
    ("RESULTS.md", "| 0.705 ± 0.006 | 0.71 / 0.66 |", From::Table("results/crowd/validation/crowded-crowds-ramp-attention-seed3.csv", "crowded-crowds-ramp-attention-seed3,1,square-16,500,0.6580,")),
    ("results/crowd/validation/README.md", "scores **0.705 ±\n0.006**", From::Table("results/crowd/validation/scores.csv", "crowded-crowds-ramp-attention-seed3,results/crowd/validation/crowded-crowds-ramp-attention-seed3.csv,12,0.7054,0.0061")),
    ("RESULTS.md", "| 0.749 ± 0.006 | 0.79 / 0.85 |", From::Table("results/crowd/validation/scores.csv", "crowded-crowds-ramp-attention-intrusion,results/crowd/validation/crowded-crowds-ramp-attention-intrusion.csv,12,0.7486,0.0063")),
    ("RESULTS.md", "| 0.749 ± 0.006 | 0.79 / 0.85 |", From::Table("results/crowd/validation/crowded-crowds-ramp-attention-intrusion.csv", "crowded-crowds-ramp-attention-intrusion,1,square-16,500,0.8540,")),
    ("results/crowd/validation/README.md", "| 0.749 | 0.79 / 0.85 |", From::Table("results/crowd/validation/scores.csv", "crowded-crowds-ramp-attention-intrusion,results/crowd/validation/crowded-crowds-ramp-attention-intrusion.csv,12,0.7486,0.0063")),
    ("RESULTS.md", "| 0.418 ± 0.008 | 0.47 / 0.56 |", From::Table("results/crowd/validation/scores.csv", "strangers-discomfort-attention,results/crowd/validation/strangers-discomfort-attention.csv,12,0.4175,0.0079")),
    ("RESULTS.md", "| 0.418 ± 0.008 | 0.47 / 0.56 |", From::Table("results/crowd/validation/strangers-discomfort-attention.csv", "strangers-discomfort-attention,1,square-16,500,0.5580,")),
    ("results/crowd/validation/README.md", "| 0.418 | 0.47 / 0.56 |", From::Table("results/crowd/validation/scores.csv", "strangers-discomfort-attention,results/crowd/validation/strangers-discomfort-attention.csv,12,0.4175,0.0079")),
    ("RESULTS.md", "| 0.342 ± 0.009 | 0.51 / 0.52 |", From::Table("results/crowd/validation/scores.csv", "strangers-intrusion,results/crowd/validation/strangers-intrusion.csv,12,0.3416,0.0085")),
    ("RESULTS.md", "| 0.342 ± 0.009 | 0.51 / 0.52 |", From::Table("results/crowd/validation/strangers-intrusion.csv", "strangers-intrusion,1,square-16,500,0.5200,")),
    ("results/crowd/validation/README.md", "| 0.342 | 0.51 / 0.52 |", From::Table("results/crowd/validation/scores.csv", "strangers-intrusion,results/crowd/validation/strangers-intrusion.csv,12,0.3416,0.0085")),
    ("RESULTS.md", "| 0.702 ± 0.007 | 0.77 / 0.69 |", From::Table("results/crowd/validation/scores.csv", "rooms-crowds-attention,results/crowd/validation/rooms-crowds-attention.csv,12,0.7018,0.0065")),
    ("RESULTS.md", "| 0.702 ± 0.007 | 0.77 / 0.69 |", From::Table("results/crowd/validation/rooms-crowds-attention.csv", "rooms-crowds-attention,1,square-16,500,0.6940,")),
    ("results/crowd/validation/README.md", "| 0.702 | 0.77 / 0.69 |", From::Table("results/crowd/validation/scores.csv", "rooms-crowds-attention,results/crowd/validation/rooms-crowds-attention.csv,12,0.7018,0.0065")),
    ("RESULTS.md", "| 0.765 ± 0.009 | 0.418 ± 0.008 |", From::Table("results/recipes/validation-one-recipe.csv", "YANA-discomfort-attention,2000,6040,0.85546356,0.09056292,0.05397351,0.7649006,0.0088")),
    ("RESULTS.md", "| 0.765 ± 0.009 | 0.418 ± 0.008 |", From::Table("results/crowd/validation/scores.csv", "strangers-discomfort-attention,results/crowd/validation/strangers-discomfort-attention.csv,12,0.4175,0.0079")),
    ("RESULTS.md", "| 0.664 ± 0.011 | 0.342 ± 0.009 |", From::Table("results/recipes/validation-one-recipe.csv", "YANA-intrusion,2000,6040,0.81672186,0.15281457,0.030463576,0.6639073,0.0109")),
    ("RESULTS.md", "| 0.664 ± 0.011 | 0.342 ± 0.009 |", From::Table("results/crowd/validation/scores.csv", "strangers-intrusion,results/crowd/validation/strangers-intrusion.csv,12,0.3416,0.0085")),
    ("RESULTS.md", "| 0.735 ± 0.009 | 0.702 ± 0.007 |", From::Table("results/recipes/validation-one-recipe.csv", "rooms-crowds-attention,2000,6040,0.8415563,0.10678808,0.051655628,0.7347682,0.0094")),
    ("RESULTS.md", "| 0.735 ± 0.009 | 0.702 ± 0.007 |", From::Table("results/crowd/validation/scores.csv", "rooms-crowds-attention,results/crowd/validation/rooms-crowds-attention.csv,12,0.7018,0.0065")),
    ("RESULTS.md", "| 0.600 ± 0.010 | 0.876 ± 0.005 |", From::Table("results/recipes/validation-one-recipe.csv", "crowded-crowds-ramp-attention,2000,6040,0.7509934,0.15099338,0.098013245,0.6,0.0104")),
    ("RESULTS.md", "| 0.600 ± 0.010 | 0.876 ± 0.005 |", From::Table("results/crowd/validation/scores.csv", "crowded-crowds-ramp-attention,results/crowd/validation/crowded-crowds-ramp-attention.csv,12,0.8763,0.0047")),
    ("RESULTS.md", "| **0.904 ± 0.004** | **0.92 / 0.92** |", From::Table("results/crowd/validation/scores.csv", "crowded-crowds-ramp-attention-ratio,results/crowd/validation/crowded-crowds-ramp-attention-ratio.csv,12,0.9040,0.0041")),
    ("RESULTS.md", "| **0.904 ± 0.004** | **0.92 / 0.92** |", From::Table("results/crowd/validation/crowded-crowds-ramp-attention-ratio.csv", "crowded-crowds-ramp-attention-ratio,1,square-16,500,0.9200,")),
    ("RESULTS.md", "| square-16, 1 robot | **0.89 / 0.10** / 0.02 | 0.86 / 0.09 / 0.05 | 0.85 / 0.15 / 0.00 |", From::Table("results/crowd/search-test-ratio/eval.csv", "ratio,1,square-16,500,0.8860,")),
    ("RESULTS.md", "| circle-16, 1 robot | **0.93 / 0.06** / 0.01 | 0.95 / 0.01 / 0.04 | 0.94 / 0.06 / 0.00 |", From::Table("results/crowd/search-test-ratio/eval.csv", "ratio,1,circle-16,500,0.9320,")),
    ("RESULTS.md", "alone 0.28\nsuccess, 2.85 collisions, 2.00 of them with walkers", From::Table("results/crowd/search-walkers-16-ratio/eval.csv", "ratio,4,walkers-16,20,0.2750,")),
    ("RESULTS.md", "behind the shield 0.82 /\n0.15", From::Table("results/crowd/search-walkers-16-ratio/eval.csv", "ratio-shield,4,walkers-16,20,0.8250,")),
    ("RESULTS.md", "| 0.722 ± 0.006 | 0.77 / 0.67 |", From::Table("results/crowd/validation/scores.csv", "crowded-crowds-ramp-attention-long,results/crowd/validation/crowded-crowds-ramp-attention-long.csv,12,0.7222,0.0060")),
    ("RESULTS.md", "| 0.722 ± 0.006 | 0.77 / 0.67 |", From::Table("results/crowd/validation/crowded-crowds-ramp-attention-long.csv", "crowded-crowds-ramp-attention-long,1,square-16,500,0.6660,")),
    ("results/crowd/validation/README.md", "| **0.904** | 0.92 / 0.92 |", From::Table("results/crowd/validation/scores.csv", "crowded-crowds-ramp-attention-ratio,results/crowd/validation/crowded-crowds-ramp-attention-ratio.csv,12,0.9040,0.0041")),
    ("results/crowd/validation/README.md", "| 0.722 | 0.77 / 0.67 |", From::Table("results/crowd/validation/scores.csv", "crowded-crowds-ramp-attention-long,results/crowd/validation/crowded-crowds-ramp-attention-long.csv,12,0.7222,0.0060")),
    ("RESULTS.md", "| 0.707 ± 0.009 | **0.904 ± 0.004** | 1.52; 0.77 |", From::Table("results/recipes/validation-one-recipe.csv", "crowded-crowds-ramp-attention-ratio,2000,6040,0.80745035,0.10033113,0.09221854,0.7071192,0.0090,0.0798,0.0099")),
    ("RESULTS.md", "| 0.720 ± 0.009 | 0.722 ± 0.006 | 1.51; 0.77 |", From::Table("results/recipes/validation-one-recipe.csv", "crowded-crowds-ramp-attention-long,2000,6040,0.8147351,0.09486755,0.09039735,0.7198676,0.0086,0.0671,0.0100")),
    ("RESULTS.md", "Still 0.080 ± 0.010 below `strangers-discomfort`", From::Table("results/recipes/validation-one-recipe.csv", "crowded-crowds-ramp-attention-ratio,2000,6040,0.80745035,0.10033113,0.09221854,0.7071192,0.0090,0.0798,0.0099")),
    ("RESULTS.md", "| 0.701 ± 0.010 | 0.268 ± 0.008 | 1.70; 0.76 |", From::Table("results/recipes/validation-one-recipe.csv", "YANA-discomfort-predicted,2000,6040,0.82003313,0.11903974,0.060927153,0.7009934,0.0103,0.0859,0.0103")),
    ("RESULTS.md", "| 0.701 ± 0.010 | 0.268 ± 0.008 | 1.70; 0.76 |", From::Table("results/crowd/validation/scores.csv", "strangers-discomfort-predicted,results/crowd/validation/strangers-discomfort-predicted.csv,12,0.2684,0.0083")),
    ("results/crowd/validation/README.md", "| 0.268 | 0.31 / 0.44 |", From::Table("results/crowd/validation/strangers-discomfort-predicted.csv", "strangers-discomfort-predicted,1,circle-16,500,0.3120,")),
    ("RESULTS.md", "| 0.716 ± 0.006 | 0.73 / 0.76 |", From::Table("results/crowd/validation/scores.csv", "crowded-crowds-ramp-attention-predicted,results/crowd/validation/crowded-crowds-ramp-attention-predicted.csv,12,0.7160,0.0064")),
    ("RESULTS.md", "| 0.716 ± 0.006 | 0.73 / 0.76 |", From::Table("results/crowd/validation/crowded-crowds-ramp-attention-predicted.csv", "crowded-crowds-ramp-attention-predicted,1,square-16,500,0.7560,")),
    ("results/crowd/validation/README.md", "| 0.716 | 0.73 / 0.76 |", From::Table("results/crowd/validation/scores.csv", "crowded-crowds-ramp-attention-predicted,results/crowd/validation/crowded-crowds-ramp-attention-predicted.csv,12,0.7160,0.0064")),
    ("RESULTS.md", "| 0.750 ± 0.008 | 0.716 ± 0.006 |", From::Table("results/recipes/validation-one-recipe.csv", "crowded-crowds-ramp-attention-predicted,2000,6040,0.8445364,0.0942053,0.06125828,0.7503311,0.0084")),
    ("RESULTS.md", "| 0.750 ± 0.008 | 0.716 ± 0.006 |", From::Table("results/crowd/validation/scores.csv", "crowded-crowds-ramp-attention-predicted,results/crowd/validation/crowded-crowds-ramp-attention-predicted.csv,12,0.7160,0.0064")),
    ("RESULTS.md", "| 0.469 ± 0.012 | 0.749 ± 0.006 |", From::Table("results/recipes/validation-one-recipe.csv", "crowded-crowds-ramp-attention-intrusion,2000,6040,0.68195367,0.21258278,0.10546358,0.4693709,0.0123")),
    ("RESULTS.md", "| 0.469 ± 0.012 | 0.749 ± 0.006 |", From::Table("results/crowd/validation/scores.csv", "crowded-crowds-ramp-attention-intrusion,results/crowd/validation/crowded-crowds-ramp-attention-intrusion.csv,12,0.7486,0.0063")),
    ("RESULTS.md", "| 0.414 ± 0.007 | 0.29 / 0.27 |", From::Table("results/crowd/validation/scores.csv", "crowded-crowds-ramp-seed3,results/crowd/validation/crowded-crowds-ramp-seed3.csv,12,0.4143,0.0066")),
    ("RESULTS.md", "| 0.414 ± 0.007 | 0.29 / 0.27 |", From::Table("results/crowd/validation/crowded-crowds-ramp-seed3.csv", "crowded-crowds-ramp-seed3,1,circle-16,500,0.2860,")),
    ("results/crowd/validation/README.md", "scores **0.607 ± 0.007**, against seed 1's 0.726", From::Table("results/crowd/validation/scores.csv", "crowded-crowds-ramp-seed2,results/crowd/validation/crowded-crowds-ramp-seed2.csv,12,0.6071,0.0074")),
    ("RESULTS.md", "| 0.252 ± 0.008 | 0.41 / 0.47 |", From::Table("results/crowd/validation/scores.csv", "crowded-far,results/crowd/validation/crowded-far.csv,12,0.2520,0.0080")),
    ("RESULTS.md", "| 0.196 ± 0.009 | 0.37 / 0.44 |", From::Table("results/crowd/validation/scores.csv", "crowded-far-predicted,results/crowd/validation/crowded-far-predicted.csv,12,0.1957,0.0088")),
    ("RESULTS.md", "| 0.64 / 0.19 / 0.17 | 0.35 / 0.65 / 0.00 |", From::Table("results/crowd/search-test/eval.csv", "crowded-crowds,1,circle-16,500,0.6360,")),
    ("RESULTS.md", "| square-16, 1 robot | 0.75 / 0.18 / 0.06 | 0.70 / 0.23 / 0.07 | 0.22 / 0.78 / 0.00 |", From::Table("results/crowd/search-test/eval.csv", "crowded-crowds,1,square-16,500,0.6980,")),
    ("results/crowd/validation/README.md", "was the best so far by far: **0.543 ± 0.007**", From::Table("results/crowd/validation/scores.csv", "crowded-crowds,results/crowd/validation/crowded-crowds.csv,12,0.5425,0.0073")),
    ("results/crowd/validation/README.md", "(`launcher select --run-dir\nruns/recipes/crowded-crowds`, 40 s: 0.6296 ± 0.0156", From::Table("results/recipes/crowded-crowds/selection.csv", "51,5133,254001,0.4027,1000,3024,0.7900,0.1604,0.0496,0.6296,0.0156,true")),
    ("docs/ROS2.md", "every one of the 18 robots at its goal", From::Table("results/ros2/follow-path-vs-plan.csv", "2-two-rooms,4,follow_path,4,0,225,4")),
    ("RESULTS.md", "| wall detour | 0.50 / 0.33 / 0.38 | 1.00 / 1.00 / 1.00 |", From::Table(DIRECT, "YANA,3,wall detour,20,0.3333")),
    ("RESULTS.md", "| two rooms | 0.55 / 0.57 / 0.45 | 1.00 / 1.00 / 1.00 | 0.00 / 0.00 / 0.00 | 1.00 / 1.00 / 0.93 |", From::Table(PLANNED, "YANA,3,two rooms,20,1.0000")),
    ("RESULTS.md", "| two rooms | 0.55 / 0.57 / 0.45 | 1.00 / 1.00 / 1.00 | 0.00 / 0.00 / 0.00 | 1.00 / 1.00 / 0.93 |", From::Table(PLANNED, "ORCA,4,two rooms,20,0.9250")),
    ("RESULTS.md", "| 12-robot circle crossing | 0.96 | 0.99 | 0.00 (11.85 of 12 collide) |", From::Table(ALONE_CROWD_STRAIGHT, "YANA,12,circle-crossing-12,20,0.9625")),
    ("RESULTS.md", "| 12-robot circle crossing | 0.96 | 0.99 | 0.00 (11.85 of 12 collide) |", From::Table(ALONE_CROWD_PLANNED, "YANA,12,circle-crossing-12,20,0.9875")),
    ("results/waypoints/reach/README.md", "| mean score | 0.653 | 0.821 | **0.966** | 0.925 | 0.924 | 0.822 | 0.516 |", From::Table("results/waypoints/reach/validation.csv", "2,8,circle-crossing-8,20,1.0000")),
    ("docs/ROS2.md", "arrives in 0.33–0.57 of its\nruns alone and 1.00 with waypoints", From::Table(DIRECT, "YANA,3,two rooms,20,0.5667")),
    ("docs/TRAINING.md", "30,741 ego samples/s on 2 threads", From::Row(BENCH, "learner_ego_samples_per_s_2thread", 0)),
    ("docs/TRAINING.md", "18,172 on 1 at the paper's batch", From::Row(BENCH, "learner_ego_samples_per_s_1thread", 0)),
    ("docs/TRAINING.md", "1.47× and 1.13× burn's autodiff update", From::Row(BENCH, "learner_speedup_over_burn_2thread", 2)),
    ("docs/TRAINING.md", "1.47× and 1.13× burn's autodiff update", From::Row(BENCH, "learner_speedup_over_burn_1thread", 2)),
    ("docs/TRAINING.md", "trains at 227 updates/s", From::Row(BENCH, "e2e_default_run_updates_per_s", 0)),
    ("docs/TRAINING.md", "491 updates/s on this one", From::Table("results/default-run/speed-2026-12-24/epochs.csv", "2,184,9014,100,286,0.1399,0.0035,0.8566,56.038,18.1,ok")),
    ("docs/TRAINING.md", "491 updates/s on this one", From::Table("results/default-run/speed-2026-12-24/epochs.csv", "6,588,29005,100,286,0.1434,0.0035,0.8531,48.343,58.8,ok")),
    ("docs/TRAINING.md", "0.26 ms p50 with one actor", From::Row(BENCH, "weights_latency_ms_p50_1actors", 2)),
    ("docs/TRAINING.md", "0.25 ms with two", From::Row(BENCH, "weights_latency_ms_p50_2actors", 2)),
    ("RESULTS.md", "summed 1.65 [1.54, 1.75] against 2.05 [2.01, 2.06]", From::Table("results/study/eval/eval.md", "YANA 1.65 [1.54, 1.75], YA(n)A 2.05 [2.01, 2.06]")),
    ("RESULTS.md", "YANA sums 0.08 [0.00, 0.25] against 0.50 [0.10, 0.75]", From::Table("results/study/eval/eval.md", "18 experiments of this part: YANA 0.08 [0.00, 0.25], YA(n)A 0.50 [0.10, 0.75]")),
    ("RESULTS.md", "| **0.08 [0.00, 0.25]** | 0.50 [0.10, 0.75] | 4.75 | 0.00 |", From::Table("results/study/eval/eval.md", "YANA 0.08 [0.00, 0.25], YA(n)A 0.50 [0.10, 0.75], TD3 4.75, ORCA 0.00.")),
    ("RESULTS.md", "| **1.65 [1.54, 1.75]** | 2.05 [2.01, 2.06] | 2.73 | 1.19 |", From::Table("results/study/eval/eval.md", "YANA 1.65 [1.54, 1.75], YA(n)A 2.05 [2.01, 2.06], TD3 2.73, ORCA 1.19.")),
    ("docs/IMPERFECT-WORLD.md", "from 1.65 [1.54, 1.75] to 1.81 [1.64, 1.93] (1.10×), ORCA's from 1.19 to\n3.51", From::Table("results/robustness/perturb/preset=realistic/eval.md", "YANA 1.81 [1.64, 1.93], YA(n)A 2.18 [2.10, 2.26], TD3 2.85, ORCA 3.51.")),
    ("BENCHMARKS.md", "| exact (the paper's world) | 264,313 |", From::Row(OBS, "sim_robot_steps_per_s_3robots_2machinery_6walkers_exact", 0)),
    ("BENCHMARKS.md", "| 3 | 25,054 |", From::Row(VARIANTS, "learner_ego_samples_per_s_2thread_3robots_max", 0)),
    ("BENCHMARKS.md", "| 25,054 | 24,962 | 1.00 |", From::Row(VARIANTS, "learner_ego_samples_per_s_2thread_3robots_attention", 0)),
    ("BENCHMARKS.md", "| 24,962 | 1.00 |", From::Row(VARIANTS, "learner_attention_over_max_3robots", 2)),
    ("BENCHMARKS.md", "| 6 | 29,260 |", From::Row(VARIANTS, "learner_ego_samples_per_s_2thread_6robots_max", 0)),
    ("BENCHMARKS.md", "| 29,260 | 28,844 |", From::Row(VARIANTS, "learner_ego_samples_per_s_2thread_6robots_attention", 0)),
    ("BENCHMARKS.md", "| 28,844 | 0.99 |", From::Row(VARIANTS, "learner_attention_over_max_6robots", 2)),
    ("BENCHMARKS.md", "| realistic, shared edges | 136,186 |", From::Row(OBS, "sim_robot_steps_per_s_3robots_2machinery_6walkers_realistic", 0)),
    ("BENCHMARKS.md", "| realistic, perceived edges | 149,739 |", From::Row(OBS, "sim_robot_steps_per_s_3robots_2machinery_6walkers_perceived", 0)),
    ("BENCHMARKS.md", "| iceoryx2 into replay, 1 publisher, transitions/s | 876,723 | 422,955 | 0.48× |", From::Row("results/limits/transport-8-robots-8-strangers.csv", "transport_transitions_per_s_1pub", 0)),
    ("BENCHMARKS.md", "| iceoryx2 into replay, 1 publisher, transitions/s | 876,723 | 422,955 | 0.48× |", From::Row("results/limits/transport-12-robots-16-strangers.csv", "transport_transitions_per_s_1pub", 0)),
    ("BENCHMARKS.md", "| 4 publishers, transitions/s | 840,191 | 329,594 | 0.39× |", From::Row("results/limits/transport-12-robots-16-strangers.csv", "transport_transitions_per_s_4pub", 0)),
    ("BENCHMARKS.md", "| the Zenoh link, 1 publisher, transitions/s (wire bytes the same, 746) | 373,759 | 181,424 | 0.49× |", From::Row("results/limits/transport-12-robots-16-strangers.csv", "zenoh_transitions_per_s_1pub", 0)),
    ("BENCHMARKS.md", "| the shared-memory slot (`SceneTransition`, every run) | 22,000 bytes |", From::Row(OBS, "transition_slot_bytes", 0)),
    ("BENCHMARKS.md", "| sampling and building one batch (60 scenes) | 120 µs | 178 µs |", From::Row(OBS, "learner_batch_build_us_observed", 0)),
    ("BENCHMARKS.md", "| 1,130 bytes | 3,266 bytes |", From::Row(OBS, "transition_encoded_bytes_3robots_2machinery_6walkers_observed", 0)),
    ("BENCHMARKS.md", "| 32,339 | 33,146 (1.02×) |", From::Row(OBS, "learner_ego_samples_per_s_2thread_observed", 0)),
    ("BENCHMARKS.md", "| 32,339 | 33,146 (1.02×) |", From::Row(OBS, "learner_ego_samples_per_s_2thread_exact", 0)),
    ("RESULTS.md", "(2.10 in all, against 6.45 and 15.80)", From::Table("results/appendix/eval.md", "YANA 2.10, YA(n)A 6.45, TD3 15.80,")),
    ("RESULTS.md", "| all | 2.10 | 6.45 | 15.80 | 2.70 | 1.95 | 1.95 | **0.00** | 0.15 | **0.00** |", From::Table("results/appendix/eval.md", "YANA-54ep 2.70, YANA 2.10, YA(n)A 6.45, TD3 15.80, YANA-mixed 1.95, YANA-mixed-lr 1.95, YANA-encounter 0.00, YANA-enc-61ep 0.15, YANA-enc-61ep-best 0.00.")),
    ("docs/SCALING.md", "| rate limiter off: scene steps/s (updates/s) | 14,182 (82.8) |", From::Table("results/scaling/scaling.csv", "rate limiter off,1,1,3,off,2,14182.13,82.79,")),
    ("docs/SCALING.md", "| 275 (314) | 267 (308) |", From::Table("results/scaling/scaling.csv", "\"rate limiter on, 1 update per step (default)\",2,1,3,1,2,267.49,308.11")),
    ("docs/SCALING.md", "| 9,953 (19.9) | 12,343 (25.3) |", From::Table("results/scaling/scaling.csv", "\"rate limiter on, 0.002 updates per step, 8 robots\",1,1,8,0.002,2,9953.19,19.91")),
    ("docs/SCALING.md", "| … two hosts on this machine, one actor each | | 14,552 (29.4) |", From::Table("results/scaling/scaling.csv", "\"two hosts on this machine, 0.002 updates per step, 8 robots\",2,2,8,0.002,2,14551.71,29.38")),
    ("RESULTS.md", "YANA sums 1.73 [1.60, 1.88], below YA(n)A (no edges) at 2.05 [2.01, 2.06]", From::Table("results/robustness/perturb/edges=perceived/eval.md", "YANA 1.73 [1.60, 1.88], YA(n)A 2.05 [2.01, 2.06], TD3 2.73, ORCA 2.13.")),
    // README's headline table and the wall time of the committed default run.
    ("README.md", "**0.00 [0.00, 0.00]** (`results/shield/room/standard/eval.md`)", From::Table("results/shield/room/standard/eval.md", "all 18 experiments of this part: YANA-shield-robots 0.00 [0.00, 0.00], YANA-shield-room 0.00 [0.00, 0.00], ORCA 0.00.")),
    ("README.md", "0.08 [0.00, 0.25] (`results/study/eval/eval.md`) | 0.00 (`results/study/eval/eval.md`)", From::Table("results/study/eval/eval.md", "18 experiments of this part: YANA 0.08 [0.00, 0.25], YA(n)A 0.50 [0.10, 0.75], TD3 4.75, ORCA 0.00.")),
    ("README.md", "1.53 [1.43, 1.59]; 0.810 (`results/shield/robustness/robustness.md`)", From::Table("results/shield/robustness/robustness.md", "| YANA | random-strangers | 1.53 [1.43, 1.59]; 0.810 | 1.64 [1.49, 1.76]; 0.799 |")),
    ("README.md", "1.64 [1.49, 1.76]; 0.799 (`results/shield/robustness/robustness.md`)", From::Table("results/shield/robustness/robustness.md", "| YANA | random-strangers | 1.53 [1.43, 1.59]; 0.810 | 1.64 [1.49, 1.76]; 0.799 |")),
    ("README.md", "1.03; 0.866 (`results/shield/room/robustness/robustness.md`)", From::Table("results/shield/room/robustness/robustness.md", "| ORCA | random-strangers | 1.03; 0.866 | 2.15; 0.761 |")),
    ("README.md", "2.15; 0.761 (`results/shield/room/robustness/robustness.md`)", From::Table("results/shield/room/robustness/robustness.md", "| ORCA | random-strangers | 1.03; 0.866 | 2.15; 0.761 |")),
    ("README.md", "**0.72 [0.67, 0.78]; 0.887** (`results/shield/room/robustness/robustness.md`)", From::Table("results/shield/room/robustness/robustness.md", "| YANA-shield-room | random-strangers | 0.43 [0.38, 0.46]; 0.912 | 0.72 [0.67, 0.78]; 0.887 |")),
    ("README.md", "Training then took 686 s (11.4 min", From::Table("results/default-run/wall_time.csv", "training,686,")),
    ("README.md", "22 s to choose `best/`, 3 s to check it", From::Table("results/default-run/wall_time.csv", "selection,22,")),
    ("README.md", "22 s to choose `best/`, 3 s to check it", From::Table("results/default-run/wall_time.csv", "check,3,")),
    ("README.md", "when the build still took 884 s", From::Table("results/default-run/wall_time.csv", "build,884,")),
    ("README.md", "2.8 s of set-up, 263.5 s of building", From::Table("results/build-time/first-run.csv", "set-up (deploy/setup.sh),2.8,")),
    ("README.md", "2.8 s of set-up, 263.5 s of building", From::Table("results/build-time/first-run.csv", "\"build (cargo, to `Running`)\",263.5,")),
    ("README.md", "comes **276 s** (4.6 min) after", From::Table("results/build-time/first-run.csv", "total: the first progress line,276.4,")),
    ("README.md", "10.1 s to start", From::Table("results/build-time/first-run.csv", "start to the first progress line,10.1,")),
    ("results/build-time/README.md", "`yana-shared` 35.1 s, `burn-flex` 28.9 s, `yana-launcher` 28.2 s, `yana-learner` 17.8 s", From::Table("results/build-time/first-build-units.csv", "yana-shared,0.1.0,,179.3,35.1,214.4\nburn-flex,0.22.1,,111.7,28.9,140.5\nyana-launcher,0.1.0,,234.2,28.2,262.4\nyana-learner,0.1.0,,230.4,17.8,248.2")),
    // RESULTS.md's summary table.
    ("RESULTS.md", "| 0.15 | **0.00 [0.00, 0.00]** | 0.08 [0.00, 0.25] | 0.00 [0.00, 0.00] | 0.00 |", From::Table("results/shield/room/ablation/eval.md", "all 18 experiments of this part: YA(n)A-shield-room 0.00 [0.00, 0.00], YANA-shield-room 0.00 [0.00, 0.00], ORCA 0.00.")),
    ("RESULTS.md", "| 0.15 | **0.00 [0.00, 0.00]** | 0.08 [0.00, 0.25] | 0.00 [0.00, 0.00] | 0.00 |", From::Table("results/study/eval/eval.md", "18 experiments of this part: YANA 0.08 [0.00, 0.25], YA(n)A 0.50 [0.10, 0.75], TD3 4.75, ORCA 0.00.")),
    ("RESULTS.md", "| **0.43 [0.38, 0.46]; 0.912** | 1.53 [1.43, 1.59]; 0.810 | 0.53; 0.853 | 1.03; 0.866 |", From::Table("results/shield/room/robustness/robustness.md", "| YANA-shield-room | random-strangers | 0.43 [0.38, 0.46]; 0.912 | 0.72 [0.67, 0.78]; 0.887 |")),
    ("RESULTS.md", "| **0.43 [0.38, 0.46]; 0.912** | 1.53 [1.43, 1.59]; 0.810 | 0.53; 0.853 | 1.03; 0.866 |", From::Table("results/shield/robustness/robustness.md", "| YANA | random-strangers | 1.53 [1.43, 1.59]; 0.810 |")),
    ("RESULTS.md", "| **0.43 [0.38, 0.46]; 0.912** | 1.53 [1.43, 1.59]; 0.810 | 0.53; 0.853 | 1.03; 0.866 |", From::Table("results/shield/room/robustness/robustness.md", "| ORCA | random-strangers | 1.03; 0.866 |")),
    ("RESULTS.md", "| **0.72 [0.67, 0.78]; 0.887** | 1.64 [1.49, 1.76]; 0.799 | | 2.15; 0.761 |", From::Table("results/shield/robustness/robustness.md", "| YANA | random-strangers | 1.53 [1.43, 1.59]; 0.810 | 1.64 [1.49, 1.76]; 0.799 |")),
    ("RESULTS.md", "| **0.00 [0.00, 0.00]; 0.972** | 0.13 [0.11, 0.16]; 0.962 | | 0.16; 0.937 |", From::Table("results/shield/room/robustness/robustness.md", "| YANA-shield-room | random | 0.00 [0.00, 0.00]; 0.972 |")),
    ("RESULTS.md", "| **0.00 [0.00, 0.00]; 0.972** | 0.13 [0.11, 0.16]; 0.962 | | 0.16; 0.937 |", From::Table("results/shield/robustness/robustness.md", "| YANA | random | 0.13 [0.11, 0.16]; 0.962 |")),
    ("RESULTS.md", "| **0.00 [0.00, 0.00]; 0.972** | 0.13 [0.11, 0.16]; 0.962 | | 0.16; 0.937 |", From::Table("results/shield/room/robustness/robustness.md", "| ORCA | random | 0.16; 0.937 |")),
    ("RESULTS.md", "| **1.67 [0.20, 2.70]; 0.921** | 20.00 [13.45, 24.25] | | 6.30; 0.875 |", From::Table("results/shield/shared-spaces-waypoints/eval.md", "YANA 20.00 [13.45, 24.25], YANA-shield 5.25 [1.05, 8.00], ORCA 6.30.")),
    ("RESULTS.md", "0.908 ± 0.005 against ORCA's 0.861 ±", From::Table("results/shield/room/validation.csv", "YANA-shield-room,2000,6040,0.9334437,0.025331127,0.041225165,0.9081126,0.0050")),
];

/// `v` rounded to `decimals`, with thousands separators when 0.
fn rounded(v: f64, decimals: usize) -> String {
    if decimals > 0 {
        return format!("{v:.decimals$}");
    }
    let s = format!("{v:.0}");
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if i > 0 && (s.len() - i) % 3 == 0 {
            out.push(',');
        }
        out.push(c);
    }
    out
}

#[test]
fn every_quoted_figure_matches_the_committed_file_it_comes_from() {
    let value = |file: &str, row: &str| -> f64 {
        let csv = std::fs::read_to_string(root().join(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
        csv.lines().find_map(|l| l.strip_prefix(&format!("{row},"))).and_then(|rest| rest.split(',').next()).and_then(|v| v.parse().ok()).unwrap_or_else(|| panic!("{file} has no row {row}"))
    };
    let mut wrong = Vec::new();
    for (doc, quote, from) in QUOTES {
        let text = std::fs::read_to_string(root().join(doc)).expect("doc");
        if !text.contains(quote) {
            wrong.push(format!("{doc} no longer says {quote:?}"));
            continue;
        }
        match from {
            From::Row(file, row, decimals) => {
                let figure = rounded(value(file, row), *decimals);
                if !quote.contains(&figure) {
                    wrong.push(format!("{doc}: {quote:?} quotes {file}'s {row}, which gives {figure}"));
                }
            }
            From::Table(file, holds) => {
                let table = std::fs::read_to_string(root().join(file)).expect("table");
                if !table.contains(holds) {
                    wrong.push(format!("{doc}: {quote:?} quotes {file}, which no longer holds {holds:?}"));
                }
            }
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

/// RESULTS.md's robustness table: each row is the committed sweep's level
/// (`results/robustness/perturb/<KEY>=<LEVEL>/eval.md`), its summed collisions over the random
/// test episodes as that file gives them.
#[test]
fn the_robustness_table_is_the_committed_sweep() {
    let results = std::fs::read_to_string(root().join("RESULTS.md")).expect("RESULTS.md");
    let lines: Vec<&str> = results.lines().collect();
    let start = lines.iter().position(|l| l.starts_with("| `[observation]` | YANA")).expect("the robustness table");
    let rows: Vec<&str> = lines[start + 2..].iter().take_while(|l| l.starts_with('|')).copied().collect();
    assert!(rows.len() >= 10, "{} rows", rows.len());
    for row in rows {
        let cells: Vec<&str> = row.split('|').map(str::trim).filter(|c| !c.is_empty()).collect();
        let (knob, level) = cells[0].split_once(" = ").expect("KEY = LEVEL");
        let file = root().join(format!("results/robustness/perturb/{knob}={level}/eval.md"));
        let md = std::fs::read_to_string(&file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        let sums = md.lines().find(|l| l.contains("all 6 experiments")).expect("the random part's sums");
        let want = format!("YANA {}, YA(n)A {}, TD3 {}, ORCA {}.", cells[1], cells[2], cells[3], cells[4]);
        assert!(sums.ends_with(&want), "RESULTS.md row {row:?} against {}: {sums}", file.display());
    }
}

/// The lines of `doc` outside fenced code blocks, with their 1-based numbers.
fn prose(doc: &str) -> Vec<(usize, &str)> {
    let mut fenced = false;
    let mut out = Vec::new();
    for (i, l) in doc.lines().enumerate() {
        if l.trim_start().starts_with("```") {
            fenced = !fenced;
            continue;
        }
        if !fenced {
            out.push((i + 1, l));
        }
    }
    out
}

/// Issue #45's promises for README.md: under 200 lines, none longer than 200 characters
/// outside code blocks and tables, and the two commands it starts with unchanged.
#[test]
fn readme_reads_in_two_minutes() {
    let readme = std::fs::read_to_string(root().join("README.md")).expect("README.md");
    let lines = readme.lines().count();
    assert!(lines < 200, "README.md has {lines} lines; the guides in docs/ take the rest");
    let long: Vec<String> = prose(&readme)
        .into_iter()
        .filter(|(_, l)| !l.starts_with('|') && l.chars().count() > 200)
        .map(|(n, l)| format!("line {n}: {} characters", l.chars().count()))
        .collect();
    assert!(long.is_empty(), "README.md's lines outside code and tables over 200 characters: {long:?}");
    let first: Vec<&str> = readme.lines().skip(2).take(4).collect();
    assert_eq!(
        first,
        [
            "```sh",
            "bash deploy/setup.sh && cargo run --release -p yana-launcher -- --actors 2   # main job: train YANA on the embedded default config",
            "bash deploy/setup.sh && cargo test --release --workspace                     # the tests (what CI runs)",
            "```",
        ],
        "README.md starts with its two commands, which CI and the other docs name"
    );
}

/// The relative links of `doc` (a path from the root): `[text](target)` and `![alt](target)`
/// outside code blocks, without web addresses and in-page anchors, the `#anchor` cut off.
fn relative_links(doc: &str) -> Vec<(usize, String)> {
    let text = std::fs::read_to_string(root().join(doc)).unwrap_or_else(|e| panic!("{doc}: {e}"));
    let mut out = Vec::new();
    for (n, line) in prose(&text) {
        let mut rest = line;
        while let Some(i) = rest.find("](") {
            let after = &rest[i + 2..];
            let Some(end) = after.find(')') else { break };
            let target = after[..end].split_whitespace().next().unwrap_or("");
            let path = target.split('#').next().unwrap_or("");
            if !path.is_empty() && !target.contains("://") && !target.starts_with("mailto:") {
                out.push((n, path.to_string()));
            }
            rest = &after[end..];
        }
    }
    out
}

/// Every relative link of README.md, RESULTS.md, ARCHITECTURE.md and the guides in docs/
/// leads to a file or folder that exists (relative to the doc's own folder).
#[test]
fn every_relative_link_leads_somewhere() {
    let mut docs = vec!["README.md".to_string(), "RESULTS.md".to_string(), "ARCHITECTURE.md".to_string()];
    let mut guides: Vec<String> = std::fs::read_dir(root().join("docs"))
        .expect("docs/")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".md"))
        .map(|n| format!("docs/{n}"))
        .collect();
    guides.sort();
    assert!(guides.len() >= 8, "the guides in docs/: {guides:?}");
    docs.extend(guides);
    let mut broken = Vec::new();
    for doc in &docs {
        let dir = Path::new(doc).parent().map(|p| root().join(p)).unwrap_or_else(root);
        for (n, link) in relative_links(doc) {
            if !dir.join(&link).exists() {
                broken.push(format!("{doc}:{n}: {link}"));
            }
        }
    }
    assert!(broken.is_empty(), "links to nothing: {broken:?}");
    // The README's index leads to a guide for each task.
    let readme: Vec<String> = relative_links("README.md").into_iter().map(|(_, l)| l).collect();
    for guide in ["docs/TRAINING.md", "docs/EVALUATION.md", "docs/WATCH.md", "docs/EXPORT.md", "docs/ROS2.md", "deploy/README.md", "BENCHMARKS.md", "docs/SCALING.md", "docs/SIMULATOR.md", "docs/FAULTS.md", "ARCHITECTURE.md", "RESULTS.md"] {
        assert!(readme.iter().any(|l| l == guide), "README.md's index does not link {guide}");
    }
}

/// RESULTS.md answers first: within its first 40 lines, the recommended model's figures beside
/// the paper's and ORCA's, in a table.
#[test]
fn results_answer_first() {
    let results = std::fs::read_to_string(root().join("RESULTS.md")).expect("RESULTS.md");
    let head: Vec<&str> = results.lines().take(40).collect();
    let header = head.iter().find(|l| l.starts_with("| test |")).expect("a table in RESULTS.md's first 40 lines");
    for column in ["the paper's YANA", "YANA behind its shield", "ORCA"] {
        assert!(header.contains(column), "the summary table's header lacks {column:?}: {header}");
    }
    assert!(head.iter().any(|l| l.contains("results/models/yana")), "the first 40 lines do not name the recommended model");
    assert!(head.iter().any(|l| l.starts_with("| the paper's 18 experiments")), "the summary has no row for the paper's experiments");
}
