//! `launcher bench --quick`: every part runs, the CSV is well-formed, nothing is left in
//! shared memory. (No time is asserted: speed is reported by the full bench, not tested.)

use yana_tests::{IpcFiles, exclusive, temp_dir};

#[test]
fn bench_quick_mode_writes_a_well_formed_csv_and_plot() {
    let _lock = exclusive();
    let out = temp_dir("bench");
    let ipc = IpcFiles::new("bench");
    let run = ipc.command(env!("CARGO_BIN_EXE_yana-test-launcher"))
        .args(["bench", "--quick", "--e2e-seconds", "2", "--out"])
        .arg(&out)
        .output()
        .expect("launcher runs");
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    yana_launcher::bench::check_csv(&out.join("bench.csv")).expect("well-formed bench.csv");
    let png = std::fs::read(out.join("bench.png")).expect("plot");
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let table = String::from_utf8_lossy(&run.stdout);
    assert!(table.contains("| transport_transitions_per_s_1pub |"), "{table}");
    ipc.assert_none_left();
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn the_scaling_sweep_s_quick_mode_writes_its_csv_with_the_model_beside_each_point() {
    let _lock = exclusive();
    let out = temp_dir("scaling");
    let ipc = IpcFiles::new("scaling");
    // As root (CI), a two-host point too: network namespaces over Zenoh.
    let root = yana_tests::is_root();
    let run = ipc.command(env!("CARGO_BIN_EXE_yana-test-launcher"))
        .args(["bench", "--scaling", "--quick", "--e2e-seconds", "2", "--out"])
        .arg(&out)
        .args(root.then_some("--hosts"))
        .output()
        .expect("launcher runs");
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let t = yana_shared::csv_file::read(&out.join("scaling.csv")).expect("scaling.csv parses");
    assert_eq!(t.header, yana_launcher::bench::SCALING_CSV_HEADER);
    assert!(!t.rows.is_empty(), "no points");
    for r in &t.rows {
        assert_eq!(r.len(), t.header.len(), "{r:?}");
        for name in ["scene_steps_per_s", "predicted_scene_steps_per_s", "cores"] {
            let v: f64 = r[t.column(name).expect("column")].parse().unwrap_or_else(|_| panic!("{name}: {r:?}"));
            assert!(v.is_finite() && v > 0.0, "{name} = {v}");
        }
    }
    let hosts = t.column("hosts").expect("hosts");
    assert_eq!(t.rows.iter().any(|r| r[hosts] == "2"), root, "a two-host point exactly when run as root");
    for png in ["scaling.png", "scaling_learner.png", "scaling_model.png"] {
        assert_eq!(&std::fs::read(out.join(png)).expect(png)[..8], b"\x89PNG\r\n\x1a\n");
    }
    // --replot draws the measured figures again from the CSV, the same pixels.
    let drawn = std::fs::read(out.join("scaling.png")).expect("scaling.png");
    std::fs::remove_file(out.join("scaling.png")).expect("removed");
    let again = ipc.command(env!("CARGO_BIN_EXE_yana-test-launcher")).args(["bench", "--scaling", "--replot", "--out"]).arg(&out).output().expect("runs");
    assert!(again.status.success(), "{}", String::from_utf8_lossy(&again.stderr));
    assert_eq!(std::fs::read(out.join("scaling.png")).expect("redrawn"), drawn);
    ipc.assert_none_left();
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn the_imperfect_world_s_bench_writes_its_rows_each_beside_the_exact_world_s() {
    let _lock = exclusive();
    let out = temp_dir("observation-bench");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_yana-test-launcher")).args(["bench", "--observation", "--quick", "--out"]).arg(&out).output().expect("launcher runs");
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let t = yana_shared::csv_file::read(&out.join("bench-observation.csv")).expect("bench-observation.csv parses");
    let value = |name: &str| -> f64 { t.rows.iter().find(|r| r[0] == name).unwrap_or_else(|| panic!("no row {name}"))[1].parse().expect("a number") };
    for name in ["sim_robot_steps_per_s_3robots_2machinery_6walkers_exact", "sim_robot_steps_per_s_3robots_2machinery_6walkers_realistic", "learner_ego_samples_per_s_2thread_observed", "learner_batch_build_us_observed"] {
        assert!(value(name).is_finite() && value(name) > 0.0, "{name}");
    }
    let (exact, observed) = (value("transition_encoded_bytes_3robots_2machinery_6walkers_exact"), value("transition_encoded_bytes_3robots_2machinery_6walkers_observed"));
    assert!(observed > exact, "views cost bytes: {observed} vs {exact}");
    assert_eq!(value("transition_slot_bytes"), std::mem::size_of::<yana_shared::state::SceneTransition>() as f64);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn the_variants_bench_writes_attention_beside_max() {
    let _lock = exclusive();
    let out = temp_dir("variants-bench");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_yana-test-launcher")).args(["bench", "--variants", "--quick", "--out"]).arg(&out).output().expect("launcher runs");
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let t = yana_shared::csv_file::read(&out.join("bench-variants.csv")).expect("bench-variants.csv parses");
    let value = |name: &str| -> f64 { t.rows.iter().find(|r| r[0] == name).unwrap_or_else(|| panic!("no row {name}"))[1].parse().expect("a number") };
    for robots in [3, 6] {
        let (max, attention) = (value(&format!("learner_ego_samples_per_s_2thread_{robots}robots_max")), value(&format!("learner_ego_samples_per_s_2thread_{robots}robots_attention")));
        assert!(max > 0.0 && attention > 0.0, "{robots} robots: {max} {attention}");
        assert!((value(&format!("learner_attention_over_max_{robots}robots")) - attention / max).abs() < 1e-9 * (attention / max));
    }
    let _ = std::fs::remove_dir_all(&out);
}
