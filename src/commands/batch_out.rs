//! The batch's JSON Lines output: what each line records about its run (the
//! job's index and the batch file's hash), and reading an interrupted output
//! back for `batch --resume` — which of the batch's jobs are already done,
//! a torn last line dropped, a file written for another batch (or another
//! shard) refused. Pure: the command does the reading and writing.

use serde_json::Value;

/// What `--resume` found in an existing output file.
#[derive(Debug, Clone, PartialEq)]
pub struct Finished {
    /// How many of the selected jobs have their line (the first `jobs`).
    pub jobs: usize,
    /// Whether every one of them succeeded.
    pub all_ok: bool,
    /// Bytes of the file to keep: its whole lines (a torn last line, cut off
    /// by a crash or a full disk, is dropped and its job rerun).
    pub keep_bytes: usize,
    /// Whether a torn last line was dropped.
    pub torn: bool,
}

impl Finished {
    /// Nothing done yet: a fresh output.
    pub fn nothing() -> Finished {
        Finished {
            jobs: 0,
            all_ok: true,
            keep_bytes: 0,
            torn: false,
        }
    }
}

/// Whether a job succeeded: it ran (`ok`) and, for a simulate job, its
/// mission did not fail (`result.failure` is null), as `simulate`'s own exit
/// status says. The batch exits 1 unless every job succeeded.
pub fn succeeded(line: &Value) -> bool {
    line["ok"] == true && line["result"]["failure"].is_null()
}

/// The `run` object every output line carries: the job's index, the batch
/// file's hash, and the batch's own record (the tool, the command line, the
/// database's hash) given as `batch`.
pub fn run_record(job_index: usize, batch_sha256: &str, batch: &Value) -> Value {
    let mut v = serde_json::json!({
        "job": job_index,
        "batch_sha256": batch_sha256,
        "tool": super::run_info::TOOL,
    });
    if let (Some(out), Some(more)) = (v.as_object_mut(), batch.as_object()) {
        out.extend(more.clone());
    }
    v
}

/// Read an output file's text back against the jobs this run selected
/// (`(index in the batch file, id)`, in order) and the batch file's hash.
/// Its lines must be those jobs' lines, in order, written for this batch
/// file; the error says why not, in words for the user.
pub fn finished(
    text: &str,
    batch_sha256: &str,
    selected: &[(usize, String)],
) -> Result<Finished, String> {
    let mut done = Finished::nothing();
    let mut at = 0;
    while at < text.len() {
        let rest = &text[at..];
        let Some(end) = rest.find('\n') else {
            // No newline: the write was cut off.
            done.torn = true;
            break;
        };
        let line = &rest[..end];
        let n = done.jobs + 1;
        let v: Value = match serde_json::from_str(line) {
            Ok(v) => v,
            // The last line may be torn mid-way by a crash even with its
            // newline missing elsewhere; any other bad line is not ours.
            Err(_) if at + end + 1 == text.len() => {
                done.torn = true;
                break;
            }
            Err(e) => return Err(format!("line {n} is not JSON ({e}): not a batch output")),
        };
        let run = &v["run"];
        let Some(sha) = run["batch_sha256"].as_str() else {
            return Err(format!(
                "line {n} has no run.batch_sha256: not written by this version's batch"
            ));
        };
        if sha != batch_sha256 {
            return Err(format!(
                "line {n} was written for another batch file (sha256 {sha}; the file's is now \
                 {batch_sha256}): the batch changed since"
            ));
        }
        let Some((index, id)) = selected.get(done.jobs) else {
            return Err(format!(
                "it has {n} or more lines, but this run has only {} jobs (another --shard?)",
                selected.len()
            ));
        };
        if run["job"].as_u64() != Some(*index as u64) || v["id"].as_str() != Some(id.as_str()) {
            return Err(format!(
                "line {n} is job {} ({}), but this run's job {n} is job {index} ({id}) (another --shard?)",
                run["job"], v["id"]
            ));
        }
        done.all_ok &= succeeded(&v);
        done.jobs += 1;
        at += end + 1;
        done.keep_bytes = at;
    }
    Ok(done)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(index: usize, id: &str, ok: bool, sha: &str) -> String {
        let mut v = serde_json::json!({"id": id, "ok": ok, "result": {"x": [1, 2, 3]}});
        v["run"] = run_record(index, sha, &serde_json::json!({}));
        format!("{v}\n")
    }

    fn jobs(ids: &[(usize, &str)]) -> Vec<(usize, String)> {
        ids.iter().map(|(i, s)| (*i, s.to_string())).collect()
    }

    #[test]
    fn whole_lines_count_and_a_torn_last_line_is_dropped() {
        let sel = jobs(&[(0, "a"), (1, "b"), (2, "c")]);
        let text = line(0, "a", true, "h") + &line(1, "b", false, "h");
        let f = finished(&text, "h", &sel).unwrap();
        assert_eq!(
            (f.jobs, f.all_ok, f.keep_bytes, f.torn),
            (2, false, text.len(), false)
        );
        // Cut the second line anywhere: one job done, the rest kept out.
        let first = line(0, "a", true, "h").len();
        for cut in [first + 1, first + 20, text.len() - 1] {
            let f = finished(&text[..cut], "h", &sel).unwrap();
            assert_eq!(
                (f.jobs, f.keep_bytes, f.torn),
                (1, first, true),
                "cut at {cut}"
            );
        }
        let f = finished("", "h", &sel).unwrap();
        assert_eq!(
            (f.jobs, f.all_ok, f.keep_bytes, f.torn),
            (0, true, 0, false)
        );
    }

    #[test]
    fn a_failed_mission_is_a_failed_job() {
        let mut v = serde_json::json!({"id": "a", "ok": true, "result": {"failure": null}});
        assert!(succeeded(&v));
        v["result"]["failure"] = "the goal was not reached".into();
        assert!(!succeeded(&v));
        assert!(!succeeded(
            &serde_json::json!({"id": "a", "ok": false, "error": "x"})
        ));
        let retrieved = serde_json::json!({"id": "q", "ok": true, "result": {"scenario": {}}});
        assert!(succeeded(&retrieved));
    }

    #[test]
    fn another_batch_or_shard_is_refused() {
        let sel = jobs(&[(1, "b"), (3, "d")]);
        let e = finished(&line(1, "b", true, "old"), "new", &sel).unwrap_err();
        assert!(e.contains("batch changed"), "{e}");
        let e = finished(&line(0, "a", true, "h"), "h", &sel).unwrap_err();
        assert!(e.contains("shard"), "{e}");
        let three = line(1, "b", true, "h") + &line(3, "d", true, "h") + &line(5, "f", true, "h");
        let e = finished(&three, "h", &sel).unwrap_err();
        assert!(e.contains("only 2 jobs"), "{e}");
        let e = finished("not json\n{}\n", "h", &sel).unwrap_err();
        assert!(e.contains("line 1"), "{e}");
        let e = finished("{\"id\": \"b\"}\n", "h", &sel).unwrap_err();
        assert!(e.contains("batch_sha256"), "{e}");
    }
}
