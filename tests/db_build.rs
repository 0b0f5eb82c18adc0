//! `db build` by simulation, end to end (the real binary and model): a quick
//! search of two scenarios writes a valid database whose tuned entries say
//! how they were found and meet the constraints in every flight, keeps the
//! other entries, and is the same file for the same seed.

use serde_json::Value;
use std::path::Path;

#[path = "support/bin.rs"]
mod bin;
use bin::run;

fn build(dir: &Path) -> Value {
    let out = dir.join("scenarios.json");
    let scenes = dir.join("scenes");
    let o = run(&[
        "db",
        "build",
        "--quick",
        "--only",
        "hard-b1-a0",
        "--only",
        "soft-b1-a0",
        "--out",
        out.to_str().unwrap(),
        "--scenes-dir",
        scenes.to_str().unwrap(),
        "--json",
        "-q",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: Value = serde_json::from_slice(&o.stdout).expect("one JSON document");
    assert_eq!(summary["tuned"], 2);
    assert!(summary["flights"].as_u64().unwrap() >= 8);
    serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap()
}

#[test]
fn a_quick_build_tunes_by_simulation_and_is_reproducible() {
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let db = build(a.path());
    let shipped: Value =
        serde_json::from_str(&std::fs::read_to_string("scenarios.json").unwrap()).unwrap();
    for s in db["scenarios"].as_array().unwrap() {
        let id = s["id"].as_str().unwrap();
        let p = &s["provenance"];
        if id == "hard-b1-a0" || id == "soft-b1-a0" {
            assert!(
                p["method"].as_str().unwrap().starts_with("simulate"),
                "{id}"
            );
            assert_eq!(p["followers"], serde_json::json!([2, 4]), "{id}");
            assert!(p["score"].is_number(), "{id}");
            for n in ["followers_2", "followers_4"] {
                let m = &p["metrics"][n];
                assert_eq!(
                    m["succeeded"], m["flights"],
                    "{id} {n}: every flight succeeded"
                );
                assert_eq!(m["gate_misses"], 0, "{id} {n}");
                if id.starts_with("soft") {
                    assert!(
                        m["min_clearance_soft_m"].as_f64().unwrap() >= 0.3,
                        "{id} {n}"
                    );
                }
            }
        } else {
            let old = shipped["scenarios"]
                .as_array()
                .unwrap()
                .iter()
                .find(|o| o["id"] == s["id"])
                .expect("the same scenarios");
            assert_eq!(old["params"], s["params"], "{id} kept");
        }
    }
    // The written database loads and its embedding cache checks.
    let out = a.path().join("scenarios.json");
    let o = run(&["db", "check", "--db", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Same seed, same database.
    let again = build(b.path());
    assert_eq!(db["scenarios"], again["scenarios"]);
}
