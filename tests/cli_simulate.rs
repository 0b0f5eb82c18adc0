//! End-to-end tests of `simulate` and `demo` through the binary: the JSON of
//! spec/cli.md, the files written, exit codes for failed missions and for bad
//! scene files.

use serde_json::Value;
use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_impedancegpt"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .expect("the binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn simulate_auto_writes_json_csv_and_plots() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s1");
    let o = run(&[
        "simulate",
        "--scene",
        "assets/scenes/scenario-3-dynamic-hard.json",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    let v: Value =
        serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}", stderr(&o)));
    assert_eq!(v["scene"], "scenario-3-dynamic-hard");
    assert_eq!(v["retrieval"]["scenario"]["id"], "hard-b2c-a0-goal");
    assert!(v["retrieval"]["observed"].is_object());
    for k in [
        "reached_goal",
        "collisions",
        "min_clearance_m",
        "max_speed_mps",
        "mean_deflection_m",
    ] {
        assert!(v.get(k).is_some(), "missing {k}");
    }
    // The paper's scenario 3 is flown to the goal without a collision.
    assert_eq!(v["reached_goal"], true, "{}", stderr(&o));
    assert_eq!(v["collisions"], 0);
    assert!(v["failure"].is_null());
    assert_eq!(o.status.code(), Some(0));
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    assert!(csv.lines().count() > 100);
    for f in ["trajectory.svg", "trajectory.png", "speed.svg", "speed.png"] {
        assert!(std::fs::metadata(out.join(f)).unwrap().len() > 1000, "{f}");
    }
}

#[test]
fn simulate_with_a_params_file_and_an_id() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("p.json");
    std::fs::write(
        &p,
        r#"{"mass": 1.2, "stiffness": 8.5, "damping": 4.0, "force": 0.55, "separation": 0.35}"#,
    )
    .unwrap();
    let scene = "assets/scenes/db/hard-b1-a0.json";
    let o = run(&[
        "simulate",
        "--scene",
        scene,
        "--params",
        p.to_str().unwrap(),
        "--no-plots",
        "--out",
        dir.path().join("a").to_str().unwrap(),
        "--json",
    ]);
    let v: Value =
        serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}", stderr(&o)));
    assert_eq!(v["retrieval"]["source"], "file");
    let o = run(&[
        "simulate",
        "--scene",
        scene,
        "--params",
        "hard-b1-a0",
        "--no-plots",
        "--out",
        dir.path().join("b").to_str().unwrap(),
        "--json",
    ]);
    let v: Value =
        serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}", stderr(&o)));
    assert_eq!(v["retrieval"]["scenario"]["id"], "hard-b1-a0");
    // Outside both safe boxes: refused by the guardrail, naming the field.
    std::fs::write(
        &p,
        r#"{"mass": 1.2, "stiffness": 42.0, "damping": 4.0, "force": 0.55, "separation": 0.35}"#,
    )
    .unwrap();
    let o = run(&[
        "simulate",
        "--scene",
        scene,
        "--params",
        p.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("params.stiffness"), "{}", stderr(&o));
    // Soft parameters on a hard scene: allowed in simulation, with a warning.
    std::fs::write(
        &p,
        r#"{"mass": 5.0, "stiffness": 0.5, "damping": 1.5, "force": 0.3, "separation": 0.7}"#,
    )
    .unwrap();
    let o = run(&[
        "simulate",
        "--scene",
        scene,
        "--params",
        p.to_str().unwrap(),
        "--no-plots",
        "--out",
        dir.path().join("c").to_str().unwrap(),
    ]);
    assert!(stderr(&o).contains("warning"), "{}", stderr(&o));
    // Soft links fly a stand-only scene too, only more slowly.
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

/// A mission that runs but fails is exit 1 with the failure in the JSON
/// (and still writes its trajectory): a person walks onto the goal and
/// stays there, so the leader never reaches it and the cruise times out.
#[test]
fn a_failed_mission_exits_1_and_says_why() {
    let dir = tempfile::tempdir().unwrap();
    // A person walks onto the goal at 3 s and stays (shared with cli_batch).
    let scene =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/goal-taken.json");
    let out = dir.path().join("f");
    let o = run(&[
        "simulate",
        "--scene",
        scene.to_str().unwrap(),
        "--params",
        "soft-b0-a1-mov",
        "--no-plots",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["reached_goal"], false);
    assert_eq!(v["collisions"], 0, "it fails safely");
    let why = v["failure"].as_str().unwrap();
    assert!(why.contains("did not reach the goal"), "{why}");
    assert!(v["min_clearance_m"]["soft"].as_f64().unwrap() >= 0.3);
    assert!(out.join("trajectory.csv").exists());
}

#[test]
fn bad_scene_files_exit_2_naming_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let good = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("assets/scenes/scenario-2-static-soft.json"),
    )
    .unwrap();
    for (edit, needle) in [
        (
            good.replace("\"radius\": 0.25", "\"radius\": -1"),
            "obstacles[0].radius",
        ),
        (
            good.replace("\"altitude\"", "\"altitudes\""),
            "unknown field",
        ),
        (good.replace("[2.6, 0.1]", "[9.6, 0.1]"), "goal"),
        ("{ not json".to_string(), "not a valid scene"),
    ] {
        let p = dir.path().join("bad.json");
        std::fs::write(&p, &edit).unwrap();
        let o = run(&[
            "simulate",
            "--scene",
            p.to_str().unwrap(),
            "--params",
            "soft-b2w-a0",
        ]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{needle}: {}", stderr(&o));
        assert!(!stderr(&o).contains("panicked"));
    }
    let o = run(&[
        "simulate",
        "--scene",
        "assets/scenes/scenario-1-static-hard.json",
        "--params",
        "no-such-id",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no-such-id"));
}

#[test]
fn demo_flies_the_four_paper_scenarios() {
    let dir = tempfile::tempdir().unwrap();
    let o = run(&["demo", "--out", dir.path().to_str().unwrap(), "--json"]);
    let v: Value =
        serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}", stderr(&o)));
    let missions = v["missions"].as_array().unwrap();
    assert_eq!(missions.len(), 4);
    for m in missions {
        let name = m["scene"].as_str().unwrap();
        assert!(
            dir.path().join(name).join("trajectory.png").exists(),
            "{name}"
        );
    }
    for m in missions {
        assert_eq!(m["reached_goal"], true, "{}", m["scene"]);
        assert_eq!(m["collisions"], 0, "{}", m["scene"]);
    }
    assert_eq!(v["all_succeeded"], true);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

/// Ground that is not clear is a scene error (exit 2) caught before
/// take-off, naming what is in the way: a start inside a person's keep-out,
/// a goal on a stand, and a start whose every formation slot stands in
/// people (the ring cannot turn or shrink clear).
#[test]
fn ground_that_is_not_clear_is_refused_before_take_off() {
    let dir = tempfile::tempdir().unwrap();
    let scene = |start: [f64; 2], goal: [f64; 2], obstacles: &str| {
        format!(
            r#"{{"version": 1, "name": "room", "arena": {{"min": [-2.5, -2.5], "max": [2.5, 2.5], "ceiling": 2.5}},
"altitude": 1.0, "start": [{}, {}], "goal": [{}, {}], "swarm": {{"followers": 4}}, "obstacles": [{obstacles}]}}"#,
            start[0], start[1], goal[0], goal[1]
        )
    };
    let person = |x: f64, y: f64| {
        format!(r#"{{"kind": "soft", "label": "human", "pos": [{x}, {y}], "radius": 0.25}}"#)
    };
    let stand = |x: f64, y: f64| {
        format!(r#"{{"kind": "hard", "label": "stand", "pos": [{x}, {y}], "radius": 0.1}}"#)
    };
    let ring: Vec<String> = (0..8)
        .map(|k| {
            let a = std::f64::consts::FRAC_PI_4 * k as f64;
            person(-1.0 + 0.95 * a.cos(), -1.0 + 0.95 * a.sin())
        })
        .collect();
    let cases = [
        (
            scene([-1.0, -1.0], [1.5, 1.5], &person(-1.0, -0.6)),
            "the start",
        ),
        (
            scene([-1.0, -1.0], [1.5, 1.5], &stand(1.55, 1.5)),
            "the goal",
        ),
        (
            scene([-1.0, -1.0], [1.5, 1.5], &ring.join(",")),
            "take-off slot",
        ),
    ];
    for (i, (text, want)) in cases.iter().enumerate() {
        let p = dir.path().join(format!("s{i}.json"));
        std::fs::write(&p, text).unwrap();
        let out = dir.path().join(format!("o{i}"));
        let o = run(&[
            "simulate",
            "--scene",
            p.to_str().unwrap(),
            "--params",
            "soft-b0-a1",
            "--out",
            out.to_str().unwrap(),
            "--no-plots",
        ]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "case {i}: {e}");
        assert!(
            e.contains(want) && e.contains("obstacles["),
            "case {i}: {e}"
        );
        assert!(!e.contains("panicked"), "{e}");
    }
}

/// The same simulate command twice gives the same bytes (the JSON and the
/// trajectory), and the JSON records how to run it again: the tool, the
/// command line, the scene's and the database's SHA-256, the parameters,
/// the seed, the physics and the swarm size.
#[test]
fn simulate_is_reproducible_to_the_byte() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let scene = "assets/scenes/scenario-4-dynamic-soft.json";
    let args = [
        "simulate",
        "--scene",
        scene,
        "--seed",
        "7",
        "--no-plots",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ];
    let a = run(&args);
    let csv_a = std::fs::read(out.join("trajectory.csv")).unwrap();
    let b = run(&args);
    let csv_b = std::fs::read(out.join("trajectory.csv")).unwrap();
    assert_eq!(a.status.code(), Some(0), "{}", stderr(&a));
    assert_eq!(a.stdout, b.stdout, "the JSON differs between two runs");
    assert!(csv_a == csv_b, "the trajectory differs between two runs");
    let v: Value = serde_json::from_slice(&a.stdout).unwrap();
    let r = &v["run"];
    assert!(r["tool"].as_str().unwrap().starts_with("impedancegpt "));
    assert_eq!(r["command_line"][1], "simulate");
    assert_eq!(r["command_line"].as_array().unwrap().len(), args.len() + 1);
    let sha = |p: &str| {
        use sha2::Digest;
        hex::encode(sha2::Sha256::digest(std::fs::read(p).unwrap()))
    };
    assert_eq!(r["scene"]["sha256"], sha(scene));
    assert_eq!(r["db"]["sha256"], sha("scenarios.json"));
    assert_eq!(r["params"], v["retrieval"]["params"]);
    assert_eq!(r["seed"], 7);
    assert_eq!(r["physics"], "pyb");
    let file: Value = serde_json::from_slice(&std::fs::read(scene).unwrap()).unwrap();
    assert_eq!(r["followers"], file["swarm"]["followers"]);
}
