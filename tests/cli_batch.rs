//! `batch` end to end: JSON Lines in job order, a failing job that does not
//! stop the others (exit 1), shards, --out, a malformed batch file (exit 2),
//! and Ctrl-C mid-batch followed by `--resume`.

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
    assert_eq!(l[0]["result"]["reached_goal"], true, "{}", l[0]);
    assert_eq!(l[0]["result"]["collisions"], 0);
    assert_eq!(l[0]["run"]["job"], 0);
    assert_eq!(l[3]["run"]["job"], 3);
    assert_eq!(l[1]["run"]["command_line"][1], "batch");
    assert_eq!(l[1]["run"]["db"]["sha256"].as_str().map(str::len), Some(64));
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

/// A simulate job whose mission fails is a failed job: its line holds the
/// result with the failure (`ok` true: the job ran), and the batch exits 1,
/// as `simulate` would.
#[test]
fn a_failed_mission_fails_the_batch() {
    let dir = tempfile::tempdir().unwrap();
    let b = dir.path().join("b.json");
    std::fs::write(
        &b,
        format!(
            r#"{{"jobs": [{{"id": "taken", "command": "simulate", "scene": "{}/tests/fixtures/goal-taken.json", "params": "soft-b0-a1-mov", "out": "t"}}]}}"#,
            env!("CARGO_MANIFEST_DIR")
        ),
    )
    .unwrap();
    let o = run(&["batch", b.to_str().unwrap()]);
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let l = lines(&o);
    assert_eq!(l[0]["ok"], true);
    assert_eq!(l[0]["result"]["reached_goal"], false);
    assert!(l[0]["result"]["failure"].is_string(), "{}", l[0]);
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

fn file_lines(p: &std::path::Path) -> Vec<Value> {
    std::fs::read_to_string(p)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: a torn line {l:?}")))
        .collect()
}

fn write_jobs(p: &std::path::Path, seed_of_s3: u64) {
    let root = env!("CARGO_MANIFEST_DIR");
    let jobs: Vec<String> = (0..40)
        .map(|i| {
            let seed = if i == 3 { seed_of_s3 } else { i };
            format!(
                r#"{{"id": "s{i}", "command": "simulate", "scene": "{root}/assets/scenes/db/hard-b1-a0.json", "params": "hard-b1-a0", "seed": {seed}, "out": "o{i}"}}"#
            )
        })
        .collect();
    std::fs::write(p, format!("{{\"jobs\": [{}]}}", jobs.join(",\n"))).unwrap();
}

/// Ctrl-C on a batch writing --out leaves only whole lines and says how to
/// go on (exit 130); `--resume` runs only the jobs not yet written (the
/// finished jobs' files are not rewritten), drops a torn last line, and is
/// refused once the batch file has changed.
#[test]
fn an_interrupted_batch_resumes_without_rerunning_finished_jobs() {
    let dir = tempfile::tempdir().unwrap();
    let b = dir.path().join("b.json");
    write_jobs(&b, 3);
    let out = dir.path().join("r.jsonl");
    let (bs, os) = (b.to_str().unwrap(), out.to_str().unwrap());
    let child = Command::new(env!("CARGO_BIN_EXE_impedancegpt"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["batch", bs, "--out", os, "--jobs", "1"])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("the binary runs");
    let t0 = std::time::Instant::now();
    while std::fs::read_to_string(&out).map_or(0, |t| t.lines().count()) < 2 {
        assert!(t0.elapsed().as_secs() < 300, "no two jobs in 300 s");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(err.contains("--resume"), "{err}");
    let first = file_lines(&out);
    let n = first.len();
    assert!((2..40).contains(&n), "{n} lines after Ctrl-C");
    let before = std::fs::read(&out).unwrap();
    let t_first = std::fs::metadata(dir.path().join("o0/trajectory.csv"))
        .unwrap()
        .modified()
        .unwrap();

    let o = run(&["batch", bs, "--out", os, "--resume"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(
        err.contains(&format!("{n} of 40 jobs already done")),
        "{err}"
    );
    let all = file_lines(&out);
    let ids: Vec<String> = all
        .iter()
        .map(|v| v["id"].as_str().unwrap().into())
        .collect();
    let want: Vec<String> = (0..40).map(|i| format!("s{i}")).collect();
    assert_eq!(ids, want);
    assert!(all.iter().all(|v| v["ok"] == true));
    let after = std::fs::read(&out).unwrap();
    assert_eq!(
        &after[..before.len()],
        &before[..],
        "finished lines kept as they were"
    );
    let t_again = std::fs::metadata(dir.path().join("o0/trajectory.csv"))
        .unwrap()
        .modified()
        .unwrap();
    assert_eq!(t_first, t_again, "a finished job was run again");

    // A line cut off mid-way (a crash, a full disk) is dropped and rerun.
    std::fs::write(&out, &after[..after.len() - 10]).unwrap();
    let o = run(&["batch", bs, "--out", os, "--resume"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(
        err.contains("39 of 40 jobs already done (a torn last line dropped)"),
        "{err}"
    );
    assert_eq!(file_lines(&out).len(), 40);

    // The batch changed since: refused, the output left alone.
    write_jobs(&b, 99);
    let kept = std::fs::read(&out).unwrap();
    let o = run(&["batch", bs, "--out", os, "--resume"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("the batch changed since"), "{err}");
    assert_eq!(std::fs::read(&out).unwrap(), kept);
}
