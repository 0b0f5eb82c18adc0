//! `batch` end to end: JSON Lines in job order, a failing job that does not
//! stop the others (exit 1), shards, --out, and a malformed batch file (exit 2).

use serde_json::Value;
use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_impedancegpt"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .expect("the binary runs")
}

fn lines(o: &Output) -> Vec<Value> {
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).expect("one JSON document per line"))
        .collect()
}

fn write_batch(dir: &std::path::Path) -> std::path::PathBuf {
    let root = env!("CARGO_MANIFEST_DIR");
    let p = dir.join("b.json");
    std::fs::write(
        &p,
        format!(
            r#"{{ "jobs": [
          {{ "id": "s1", "command": "simulate", "scene": "{root}/assets/scenes/db/hard-b1-a0.json", "params": "hard-b1-a0", "out": "s1" }},
          {{ "id": "q1", "command": "retrieve", "text": "two humans before the gate" }},
          {{ "id": "bad", "command": "simulate", "scene": "missing.json" }},
          {{ "id": "q2", "command": "retrieve", "scene": "{root}/assets/scenes/scenario-2-static-soft.json" }},
          {{ "id": "weird", "command": "fly" }}
        ] }}"#
        ),
    )
    .unwrap();
    p
}

#[test]
fn jobs_run_in_order_and_a_failure_stops_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let b = write_batch(dir.path());
    let o = run(&["batch", b.to_str().unwrap(), "--jobs", "2"]);
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let l = lines(&o);
    let ids: Vec<&str> = l.iter().map(|v| v["id"].as_str().unwrap()).collect();
    assert_eq!(ids, ["s1", "q1", "bad", "q2", "weird"]);
    assert_eq!(l[0]["ok"], true);
    assert!(l[0]["result"]["reached_goal"].is_boolean());
    assert!(
        dir.path().join("s1/trajectory.csv").exists(),
        "relative out is relative to the batch file"
    );
    assert_eq!(l[1]["ok"], true);
    assert!(l[1]["result"]["scenario"]["id"]
        .as_str()
        .unwrap()
        .starts_with("soft"));
    assert_eq!(l[2]["ok"], false);
    assert!(l[2]["error"].as_str().unwrap().contains("missing.json"));
    assert_eq!(l[3]["result"]["scenario"]["id"], "soft-b2w-a0");
    assert_eq!(l[4]["ok"], false);
}

#[test]
fn shards_split_the_jobs_and_out_writes_a_file() {
    let dir = tempfile::tempdir().unwrap();
    let b = write_batch(dir.path());
    let out = dir.path().join("r.jsonl");
    let o = run(&[
        "batch",
        b.to_str().unwrap(),
        "--shard",
        "2/2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(o.stdout.is_empty());
    let text = std::fs::read_to_string(&out).unwrap();
    let ids: Vec<String> = text
        .lines()
        .map(|l| {
            serde_json::from_str::<Value>(l).unwrap()["id"]
                .as_str()
                .unwrap()
                .to_string()
        })
        .collect();
    assert_eq!(ids, ["q1", "q2"]);
    for bad in ["0/2", "3/2", "x/2"] {
        let o = run(&["batch", b.to_str().unwrap(), "--shard", bad]);
        assert_eq!(o.status.code(), Some(2), "{bad}");
    }
}

#[test]
fn a_malformed_batch_file_exits_2() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("b.json");
    std::fs::write(&p, r#"{ "job": [] }"#).unwrap();
    let o = run(&["batch", p.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("b.json"));
}
