//! `fly` against REAL Crazyflies and a Crazyradio: ignored by default (CI
//! has neither). With the drones on the floor at their start positions
//! (see `fly --dry-run`'s position check) and the URIs in the environment:
//!
//! ```sh
//! IMPEDANCEGPT_TEST_URIS=radio://0/80/2M/E7E7E7E701,radio://0/80/2M/E7E7E7E702 \
//!   cargo test --test fly_hardware -- --ignored --test-threads 1
//! ```
//!
//! The first test only connects and checks (nothing flies). The second flies
//! `IMPEDANCEGPT_TEST_SCENE` (a scene of your room) and runs only when
//! `IMPEDANCEGPT_TEST_FLY=1` is set too.

use std::process::Command;

fn uris() -> Vec<String> {
    let v = std::env::var("IMPEDANCEGPT_TEST_URIS")
        .expect("set IMPEDANCEGPT_TEST_URIS=radio://…,radio://… (the first is the leader)");
    v.split(',')
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .collect()
}

fn fly(extra: &[&str], scene: &str) -> std::process::Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_impedancegpt"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["fly", "--scene", scene])
        .args(extra);
    for u in uris() {
        c.args(["--uri", &u]);
    }
    c.output().expect("the binary runs")
}

#[test]
#[ignore = "needs Crazyflies and a Crazyradio (IMPEDANCEGPT_TEST_URIS)"]
fn dry_run_passes_every_preflight_check() {
    let scene = std::env::var("IMPEDANCEGPT_TEST_SCENE")
        .unwrap_or_else(|_| "assets/scenes/scenario-1-static-hard.json".into());
    let o = fly(&["--dry-run", "--json", "--params", "hard-b2w-a2w"], &scene);
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{out}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["ok"], true);
    // A second connection reads the TOCs from the cache: fast.
    let t = std::time::Instant::now();
    let o = fly(&["--dry-run", "--params", "hard-b2w-a2w"], &scene);
    assert_eq!(o.status.code(), Some(0));
    eprintln!("second dry run: {:.1} s", t.elapsed().as_secs_f64());
}

#[test]
#[ignore = "flies real Crazyflies (IMPEDANCEGPT_TEST_URIS, IMPEDANCEGPT_TEST_SCENE, IMPEDANCEGPT_TEST_FLY=1)"]
fn flies_the_mission_and_lands() {
    if std::env::var("IMPEDANCEGPT_TEST_FLY").as_deref() != Ok("1") {
        eprintln!("skipped: set IMPEDANCEGPT_TEST_FLY=1 to fly");
        return;
    }
    let scene = std::env::var("IMPEDANCEGPT_TEST_SCENE")
        .expect("IMPEDANCEGPT_TEST_SCENE: a scene file of the room the drones fly in");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("flight");
    let o = fly(&["--json", "--out", out.to_str().unwrap()], &scene);
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{text}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(out.join("report.json").exists() && out.join("trajectory.csv").exists());
}
