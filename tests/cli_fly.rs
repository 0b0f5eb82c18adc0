//! `fly` through the binary: no radio on this machine is exit 3 with a
//! message and no panic (also when the USB pre-check is skipped and the
//! library's panic has to be contained); `fly --sim --fast` flies the very
//! mission `simulate` flies and prints simulate's JSON plus its own keys;
//! `fly --sim` in real time lands on SIGINT (exit 1, "aborted and landed");
//! bad flags are exit 2.

use serde_json::Value;
use std::process::{Command, Output, Stdio};

const SCENE: &str = "assets/scenes/scenario-1-static-hard.json";
const URIS: [&str; 4] = [
    "--uri",
    "radio://0/80/2M/E7E7E7E701",
    "--uri",
    "radio://0/80/2M/E7E7E7E702",
];

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_impedancegpt"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("the binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn no_radio_is_exit_3_with_a_message_and_no_panic() {
    if std::path::Path::new("/dev/bus/usb").exists() {
        eprintln!("skipped: this machine has a USB subsystem");
        return;
    }
    let mut args = vec!["fly", "--scene", SCENE, "--params", "hard-b2w-a2w"];
    args.extend(URIS);
    let o = run(&args);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(3), "{e}");
    assert!(
        e.contains("no Crazyradio found") && e.contains("/dev/bus/usb"),
        "{e}"
    );
    assert!(!e.contains("panicked"), "{e}");
    // Past the pre-check, the library panics inside rusb: contained.
    let o = bin()
        .args(&args)
        .env("IMPEDANCEGPT_SKIP_USB_CHECK", "1")
        .output()
        .unwrap();
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(3), "{e}");
    assert!(e.contains("no Crazyradio found"), "{e}");
    assert!(!e.contains("panicked at"), "a panic message leaked: {e}");
    assert!(stdout(&o).is_empty());
}

#[test]
fn fly_sim_fast_flies_the_simulated_mission_and_prints_its_json() {
    let dir = tempfile::tempdir().unwrap();
    let fly_out = dir.path().join("fly");
    let sim_out = dir.path().join("sim");
    let o = run(&[
        "fly",
        "--sim",
        "--fast",
        "--scene",
        SCENE,
        "--json",
        "--no-plots",
        "--out",
        fly_out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let fly: Value = serde_json::from_slice(&o.stdout).unwrap();
    let o = run(&[
        "simulate",
        "--scene",
        SCENE,
        "--json",
        "--no-plots",
        "--out",
        sim_out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let sim: Value = serde_json::from_slice(&o.stdout).unwrap();
    // The same mission: every figure simulate reports is the same.
    for k in [
        "scene",
        "retrieval",
        "reached_goal",
        "time_to_goal_s",
        "collisions",
        "min_clearance_m",
        "max_speed_mps",
        "mean_deflection_m",
        "failure",
    ] {
        assert_eq!(fly[k], sim[k], "{k}");
    }
    assert_eq!(fly["reached_goal"], true);
    assert_eq!(fly["mode"], "sim-fast");
    assert_eq!(fly["aborted"], Value::Null);
    assert_eq!(fly["drones"].as_array().unwrap().len(), 5);
    assert!(fly["guard"]["fence"].is_number());
    let traj = |d: &std::path::Path| std::fs::read_to_string(d.join("trajectory.csv")).unwrap();
    assert_eq!(traj(&fly_out), traj(&sim_out));
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(fly_out.join("report.json")).unwrap())
            .unwrap();
    assert_eq!(report["reached_goal"], true);
}

#[test]
fn fly_sim_lands_on_sigint() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("f");
    let child = bin()
        .args([
            "fly",
            "--sim",
            "--scene",
            "assets/scenes/scenario-2-static-soft.json",
            "--no-plots",
            "--out",
            out.to_str().unwrap(),
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Take-off takes 3 s; interrupt during the cruise.
    std::thread::sleep(std::time::Duration::from_millis(4500));
    let killed = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let o = child.wait_with_output().unwrap();
    let (so, se) = (stdout(&o), stderr(&o));
    assert_eq!(o.status.code(), Some(1), "{so}\n{se}");
    assert!(se.contains("Ctrl-C: landing every drone"), "{se}");
    assert!(
        so.contains("aborted and landed: interrupted by the operator"),
        "{so}"
    );
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["reached_goal"], false);
    assert!(report["aborted"].as_str().unwrap().contains("Ctrl-C"));
    // Landed: every drone's last recorded height is on the ground.
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let last: Vec<&str> = csv.lines().rev().take(5).collect();
    for row in last {
        let z: f64 = row.split(',').nth(5).unwrap().parse().unwrap();
        assert!(z < 0.05, "{row}");
    }
}

#[test]
fn bad_flags_are_exit_2() {
    for (args, says) in [
        (
            vec!["fly", "--scene", SCENE, "--rate-hz", "5", "--sim"],
            "--rate-hz",
        ),
        (
            vec!["fly", "--scene", SCENE, "--uri", "radio://0/80/2M/E7E7"],
            "10 hex digits",
        ),
        (
            vec!["fly", "--scene", SCENE, "--uri", "udp://127.0.0.1:19850"],
            "radio://",
        ),
        (vec!["fly", "--scene", SCENE], "no drones"),
        (vec!["fly", "--scene", SCENE, "--fast"], "--sim"),
        (
            vec![
                "fly",
                "--scene",
                SCENE,
                "--sim",
                "--min-battery-v",
                "3.3",
                "--land-battery-v",
                "3.4",
            ],
            "--land-battery-v",
        ),
        (
            vec!["fly", "--scene", "no/such.json", "--sim"],
            "no/such.json",
        ),
        (
            vec!["fly", "--scene", SCENE, "--fleet", "no/such-fleet.json"],
            "no/such-fleet.json",
        ),
    ] {
        let o = run(&args);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        assert!(e.contains(says), "{args:?}: {e}");
    }
}

#[test]
fn real_drones_fly_only_their_kinds_parameters() {
    // Soft parameters for a scene of stands: allowed in simulation (with a
    // warning), refused for real drones (before any radio is touched).
    let mut args = vec!["fly", "--scene", SCENE, "--params", "soft-b1-a0"];
    args.extend(URIS);
    let o = run(&args);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("real drones fly only parameters"), "{e}");
}

#[test]
fn a_silent_obstacle_feed_lands_the_swarm() {
    // A feed that never says anything: 1 s after the start the obstacles
    // could be anywhere, so the swarm lands (during its take-off here).
    let dir = tempfile::tempdir().unwrap();
    let feed = dir.path().join("feed.jsonl");
    std::fs::write(&feed, "").unwrap();
    let o = run(&[
        "fly",
        "--sim",
        "--scene",
        "assets/scenes/scenario-4-dynamic-soft.json",
        "--obstacle-feed",
        feed.to_str().unwrap(),
        "--json",
        "--no-plots",
        "--out",
        dir.path().join("f").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let why = v["aborted"].as_str().unwrap();
    assert!(why.contains("the obstacle feed is"), "{why}");
    assert_eq!(v["reached_goal"], false);
}
