//! Hybrid retrieval against the paper's embedding-only nearest neighbour on
//! the three hand-written labelled sets shipped in `assets/eval/` (the real
//! binary and model): `retrieval-cases.jsonl`, the set the text reader was
//! first developed against; `retrieval-heldout.jsonl`, written afterwards by
//! someone who saw neither the code nor the first set — held out at first,
//! the reader was later extended with its misses in view, so it is now a
//! development set too; `retrieval-heldout2.jsonl`, written after that by
//! someone who saw neither the code nor the other sets, measured once
//! (3 unsafe picks, fixed since by general rules for how people are named)
//! and otherwise not tuned on. None may ever give a person stiff parameters.

use serde_json::Value;

#[path = "support/bin.rs"]
mod bin;
use bin::{json, run};

fn eval(cases: &str) -> Value {
    json(&run(&["db", "eval", "--cases", cases, "--json"]))
}

fn rate(v: &Value, way: &str, what: &str) -> f64 {
    v[way][what].as_f64().expect("a rate")
}

#[test]
fn hybrid_retrieval_beats_the_embedding_alone_and_is_never_unsafe() {
    // (set, least exact rate, least kind rate of the hybrid)
    for (cases, min_exact, min_kind) in [
        ("assets/eval/retrieval-cases.jsonl", 0.95, 1.0),
        ("assets/eval/retrieval-heldout.jsonl", 0.95, 1.0),
        ("assets/eval/retrieval-heldout2.jsonl", 0.7, 0.95),
    ] {
        let v = eval(cases);
        assert!(v["cases"].as_u64().unwrap() >= 70, "{cases}");
        assert_eq!(
            v["hybrid"]["unsafe"], 0,
            "{cases}: a person given stiff parameters"
        );
        let (h, e) = (
            rate(&v, "hybrid", "exact_rate"),
            rate(&v, "embedding_only", "exact_rate"),
        );
        assert!(h >= min_exact, "{cases}: hybrid exact {h}");
        let k = rate(&v, "hybrid", "kind_rate");
        assert!(k >= min_kind, "{cases}: hybrid kind {k}");
        assert!(
            h > e + 0.3,
            "{cases}: hybrid {h} against embedding-only {e}"
        );
        assert!(
            rate(&v, "hybrid", "kind_rate") >= rate(&v, "embedding_only", "kind_rate"),
            "{cases}"
        );
    }
}

#[test]
fn counts_sides_and_people_are_read_from_free_wording() {
    // The two texts the issue found retrieved wrongly, one of them unsafely.
    let v = json(&run(&[
        "retrieve",
        "--json",
        "--text",
        "a man before the gate and a stand after it",
    ]));
    assert_eq!(v["scenario"]["id"], "mixed-b1-a1");
    assert!(
        v["params"]["mass"].as_f64().unwrap() >= 3.0,
        "soft parameters"
    );
    let v = json(&run(&[
        "retrieve",
        "--json",
        "--text",
        "two people chatting near the gate entrance, and a tripod after it",
    ]));
    let q = &v["query_features"];
    assert_eq!(q["kind"], "mixed");
    assert_eq!(
        (q["before_gate"].as_u64(), q["after_gate"].as_u64()),
        (Some(2), Some(1))
    );
    assert_eq!(q["spacing_before"], "close");
    assert_ne!(v["scenario"]["features"]["kind"], "hard");
    assert!(
        v["params"]["mass"].as_f64().unwrap() >= 3.0,
        "soft parameters"
    );
}

#[test]
fn a_bad_case_file_is_refused_by_line() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("cases.jsonl");
    std::fs::write(
        &p,
        "{\"text\": \"a man\", \"features\": {\"kind\": \"soft\"}}\n",
    )
    .unwrap();
    let o = run(&["db", "eval", "--cases", p.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("cases.jsonl:1:"));
}
