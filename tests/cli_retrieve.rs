//! End-to-end tests of `retrieve`, `db check` and the database file: the real
//! binary, the real model (fetched by `impedancegpt model fetch`, as
//! scripts/test.sh does first), the repository's scenarios.json.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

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

fn json(o: &Output) -> Value {
    assert!(o.status.success(), "failed: {}", stderr(o));
    serde_json::from_slice(&o.stdout).expect("stdout is one JSON document")
}

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

#[test]
fn text_query_prints_the_spec_json() {
    let v = json(&run(&[
        "retrieve",
        "--text",
        "There are 2 soft obstacles (alive): 2 humans before the gate and no obstacles after the gate. The humans before the gate are widely spaced.",
        "--json",
        "--top-k",
        "4",
    ]));
    assert_eq!(v["scenario"]["id"], "soft-b2w-a0");
    assert!(v["distance"].as_f64().unwrap() < 1e-6);
    assert!(v.get("observed").is_none());
    let p = &v["params"];
    for k in ["mass", "stiffness", "damping", "force", "separation"] {
        assert!(p[k].is_number(), "params.{k}");
    }
    // Soft scenario: soft ranges.
    assert!(p["mass"].as_f64().unwrap() >= 3.0);
    let m = v["matches"].as_array().unwrap();
    assert_eq!(m.len(), 4);
    assert_eq!(m[0]["id"], "soft-b2w-a0");
    // Hybrid retrieval: what it read and why.
    assert_eq!(v["query_features"]["kind"], "soft");
    assert_eq!(v["query_features"]["before_gate"], 2);
    assert!(v["confidence"].as_f64().unwrap() > 0.9);
    assert!(v["reason"].as_str().is_some_and(|r| !r.is_empty()));
}

#[test]
fn embedding_only_is_the_papers_nearest_neighbour() {
    let v = json(&run(&[
        "retrieve",
        "--text",
        "two humans before the gate, close together",
        "--json",
        "--top-k",
        "5",
        "--embedding-only",
    ]));
    assert!(v.get("query_features").is_none() && v.get("reason").is_none());
    let m = v["matches"].as_array().unwrap();
    let d: Vec<f64> = m.iter().map(|x| x["distance"].as_f64().unwrap()).collect();
    assert!(d.windows(2).all(|w| w[0] <= w[1]), "nearest first: {d:?}");
}

/// Texts the describer did not write (so no zero distance to lean on):
/// the layout each one states is retrieved exactly, and one that matches no
/// scenario's counts (three people) still gets soft parameters, with a low
/// confidence that says so.
#[test]
fn hand_written_queries_retrieve_their_layout() {
    for (text, id) in [
        (
            "a couple of people waiting just before the gate, far apart from each other, nothing beyond it",
            "soft-b2w-a0",
        ),
        ("a single tripod past the gate and nothing in front of it", "hard-b0-a1"),
        ("one man standing in front of the gate and a light stand behind it", "mixed-b1-a1"),
    ] {
        let v = json(&run(&["retrieve", "--text", text, "--json"]));
        assert_eq!(v["scenario"]["id"], id, "{text:?}");
        assert!(v["distance"].as_f64().unwrap() > 0.1, "{text:?}: not the describer's words");
    }
    let v = json(&run(&[
        "retrieve",
        "--text",
        "three people walking around after the gate; none before it",
        "--json",
    ]));
    let id = v["scenario"]["id"].as_str().unwrap();
    assert!(id.starts_with("soft"), "people, so soft: {id}");
    assert!(v["confidence"].as_f64().unwrap() < 0.5, "{v}");
}

#[test]
fn paraphrases_retrieve_the_right_kind() {
    for (text, kind) in [
        (
            "Two humans stand in front of the gate, one of them is walking.",
            "soft",
        ),
        (
            "There are 4 hard obstacles: 2 before the gate and 2 after the gate.",
            "hard",
        ),
        (
            "three cylindrical stands after the gate, widely spaced",
            "hard",
        ),
    ] {
        let v = json(&run(&["retrieve", "--text", text, "--json"]));
        let id = v["scenario"]["id"].as_str().unwrap();
        assert!(id.starts_with(kind), "{text:?} retrieved {id}");
    }
}

#[test]
fn every_paper_scene_retrieves_its_own_layout() {
    for (scene, id) in [
        ("scenario-1-static-hard", "hard-b2w-a2w"),
        ("scenario-2-static-soft", "soft-b2w-a0"),
        ("scenario-3-dynamic-hard", "hard-b2c-a0-goal"),
        ("scenario-4-dynamic-soft", "soft-b1-a1-mov"),
    ] {
        let path = format!("assets/scenes/{scene}.json");
        let v = json(&run(&["retrieve", "--scene", &path, "--json"]));
        assert_eq!(v["scenario"]["id"], id, "{scene}");
        assert!(v["distance"].as_f64().unwrap() < 1e-6, "{scene}");
        assert!(v["observed"]["obstacles"].as_array().unwrap().len() >= 2);
    }
}

#[test]
fn text_file_gives_json_lines_in_order() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("q.txt");
    std::fs::write(
        &f,
        "two humans before the gate\n\n  \na single stand after the gate\n",
    )
    .unwrap();
    let o = run(&["retrieve", "--text-file", f.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let lines: Vec<Value> = String::from_utf8(o.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 2);
    assert_eq!(lines[0]["description"], "two humans before the gate");
    assert_eq!(lines[1]["description"], "a single stand after the gate");
}

fn assert_input_error(o: &Output, needle: &str) {
    assert_eq!(o.status.code(), Some(2), "stderr: {}", stderr(o));
    let e = stderr(o);
    assert!(e.contains(needle), "expected {needle:?} in {e:?}");
    assert!(!e.contains("panicked"), "{e}");
    assert!(o.stdout.is_empty());
}

#[test]
fn bad_input_exits_2_with_a_named_field() {
    assert_input_error(&run(&["retrieve", "--text", "  "]), "--text");
    assert_input_error(
        &run(&["retrieve", "--text", "x", "--frobnicate"]),
        "--frobnicate",
    );
    assert_input_error(&run(&["retrieve"]), "required");
    assert_input_error(
        &run(&["retrieve", "--text", "x", "--db", "/nonexistent/db.json"]),
        "/nonexistent/db.json",
    );
    let bad_scene = run(&["retrieve", "--scene", "/nonexistent/scene.json"]);
    assert_input_error(&bad_scene, "/nonexistent/scene.json");
}

fn edited_db(edit: impl Fn(&mut Value)) -> (tempfile::TempDir, PathBuf) {
    let mut db: Value =
        serde_json::from_str(&std::fs::read_to_string(repo("scenarios.json")).unwrap()).unwrap();
    edit(&mut db);
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("db.json");
    std::fs::write(&p, serde_json::to_string(&db).unwrap()).unwrap();
    (dir, p)
}

#[test]
fn corrupt_databases_are_refused_by_field() {
    let (_d, p) = edited_db(|db| db["scenarios"][3]["params"]["stiffness"] = 42.0.into());
    let o = run(&["retrieve", "--text", "x", "--db", p.to_str().unwrap()]);
    assert_input_error(&o, "params.stiffness");
    let (_d, p) = edited_db(|db| db["version"] = 7.into());
    assert_input_error(
        &run(&["retrieve", "--text", "x", "--db", p.to_str().unwrap()]),
        "version",
    );
    let (_d, p) = edited_db(|db| {
        let id = db["scenarios"][0]["id"].clone();
        db["scenarios"][1]["id"] = id;
    });
    assert_input_error(
        &run(&["retrieve", "--text", "x", "--db", p.to_str().unwrap()]),
        "duplicate id",
    );
    // Stale cache: a description edited without re-embedding.
    let (_d, p) = edited_db(|db| {
        db["scenarios"][5]["description"] = "A completely different sentence about boats.".into()
    });
    let o = run(&["retrieve", "--text", "x", "--db", p.to_str().unwrap()]);
    assert_input_error(&o, "scenarios[5]");
    assert!(stderr(&o).contains("stale"));
    let (_d, p) = edited_db(|db| db["embedding"]["model_sha256"] = "0000".into());
    let o = run(&["retrieve", "--text", "x", "--db", p.to_str().unwrap()]);
    assert_input_error(&o, "embedding.model_sha256");
}

#[test]
fn a_missing_model_names_the_fetch_command() {
    let dir = tempfile::tempdir().unwrap();
    let o = run(&[
        "retrieve",
        "--text",
        "x",
        "--model-dir",
        dir.path().to_str().unwrap(),
    ]);
    assert_input_error(&o, "model fetch");
}

#[test]
fn db_check_passes_on_the_shipped_database() {
    let o = run(&["db", "check", "--json"]);
    assert_eq!(json(&o)["scenarios"], 40);
}

#[test]
fn works_from_any_directory_with_the_built_in_database() {
    // No scenarios.json in the working directory, none installed.
    let cwd = tempfile::tempdir().unwrap();
    let data = tempfile::tempdir().unwrap();
    let run_in = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_impedancegpt"))
            .current_dir(cwd.path())
            .env("XDG_DATA_HOME", data.path())
            .args(args)
            .output()
            .expect("the binary runs")
    };
    let o = run_in(&["retrieve", "--text", "one human before the gate", "--json"]);
    let v = json(&o);
    assert_eq!(v["scenario"]["id"], "soft-b1-a0");
    assert!(
        stderr(&o).contains("built-in"),
        "says which database: {}",
        stderr(&o)
    );
    // A scenarios.json in the working directory wins, and a broken one is an error.
    std::fs::write(cwd.path().join("scenarios.json"), "{").unwrap();
    let o = run_in(&["retrieve", "--text", "one human before the gate", "--json"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("scenarios.json"), "{}", stderr(&o));
}

fn json_lines(o: &Output) -> Vec<Value> {
    assert!(o.status.success(), "failed: {}", stderr(o));
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).expect("a JSON line"))
        .collect()
}

/// A text file's lines are embedded in batches (of mixed lengths, in chunks
/// of lines); each line's answer must be the one it gets alone, one line at
/// a time from standard input (`--text-file -`).
#[test]
fn batched_lines_answer_as_one_at_a_time_does() {
    use std::io::Write;
    let words = ["two", "no", "a single", "three", "several", "4"];
    let things = ["people", "stands", "walking humans", "tripods and a person"];
    let places = [
        "before the gate",
        "after the gate, far apart",
        "on both sides of the gate, tightly packed, and one of them is moving slowly",
    ];
    let mut lines = Vec::new();
    for (i, w) in words.iter().enumerate() {
        for (j, t) in things.iter().enumerate() {
            for p in places {
                lines.push(format!("{w} {t} {p} (room {i}{j})"));
            }
        }
    }
    assert!(lines.len() > 64, "more than one chunk");
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("q.txt");
    std::fs::write(&f, lines.join("\n") + "\n").unwrap();
    let batched = json_lines(&run(&[
        "--json",
        "retrieve",
        "--text-file",
        f.to_str().unwrap(),
    ]));

    let mut child = bin()
        .args(["--json", "retrieve", "--text-file", "-"])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    {
        // The first answer comes while standard input is still open.
        let mut stdin = child.stdin.take().unwrap();
        let mut stdout = std::io::BufReader::new(child.stdout.take().unwrap());
        writeln!(stdin, "{}", lines[0]).unwrap();
        stdin.flush().unwrap();
        let mut first = String::new();
        std::io::BufRead::read_line(&mut stdout, &mut first).unwrap();
        let first: Value = serde_json::from_str(&first).unwrap();
        assert_eq!(first["description"], lines[0].as_str());
        writeln!(stdin, "\n  ").unwrap();
        for l in &lines[1..] {
            writeln!(stdin, "{l}").unwrap();
        }
        drop(stdin);
        let mut rest = String::new();
        std::io::Read::read_to_string(&mut stdout, &mut rest).unwrap();
        let one_by_one: Vec<Value> = std::iter::once(first)
            .chain(rest.lines().map(|l| serde_json::from_str(l).unwrap()))
            .collect();
        assert_eq!(one_by_one.len(), lines.len());
        for ((a, b), l) in batched.iter().zip(&one_by_one).zip(&lines) {
            assert_eq!(a["description"], l.as_str());
            assert_eq!(b["description"], l.as_str());
            assert_eq!(a["scenario"]["id"], b["scenario"]["id"], "{l}");
            let (da, db) = (
                a["distance"].as_f64().unwrap(),
                b["distance"].as_f64().unwrap(),
            );
            assert!((da - db).abs() < 1e-5, "{l}: {da} vs {db}");
        }
    }
    assert!(child.wait().unwrap().success());

    // Nothing to answer on standard input is an input error.
    let o = bin()
        .args(["retrieve", "--text-file", "-"])
        .stdin(std::process::Stdio::null())
        .output()
        .unwrap();
    assert_input_error(&o, "standard input");
}
