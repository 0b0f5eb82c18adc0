//! The reference in docs/ against the code: every complete example in a
//! fenced block whose info string names its format is read with the crate's
//! own reader (scenes, scenarios.json, camera files, parameter files) or
//! checked for the shape the batch reader expects, outputs must be JSON,
//! every kind of example appears at least once, and every relative link
//! (and its #anchor) points at something that exists. No binary, no model.

use impedancegpt::params::{ImpedanceParams, ObstacleKind};
use impedancegpt::perception::camera::CameraMap;
use impedancegpt::rag::db::Database;
use impedancegpt::scene::Scene;
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Info strings of the blocks that are checked, one kind each.
const CHECKED: [&str; 7] = [
    "json scene",
    "json scenarios",
    "json batch",
    "json camera",
    "json params",
    "json output",
    "jsonl output",
];

/// The info string of a snippet that is not a complete document.
const PARTIAL: &str = "json-partial";

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn docs_dir() -> PathBuf {
    repo().join("docs")
}

/// Every docs/*.md as (file name, text), in name order.
fn pages() -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = std::fs::read_dir(docs_dir())
        .expect("docs/ exists")
        .map(|e| e.expect("a readable entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .map(|p| {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{name}: {e}"));
            (name, text)
        })
        .collect();
    out.sort();
    assert!(!out.is_empty(), "docs/ holds no .md page");
    out
}

/// One fenced code block.
struct Block {
    /// `page.md:line` of the opening fence.
    at: String,
    info: String,
    text: String,
}

/// Split a page into its fenced blocks and its prose (the lines outside
/// any fence, with their line numbers).
fn split(page: &str, text: &str) -> (Vec<Block>, Vec<(usize, String)>) {
    let mut blocks = Vec::new();
    let mut prose = Vec::new();
    let mut open: Option<(usize, String, Vec<&str>)> = None;
    for (i, line) in text.lines().enumerate() {
        let n = i + 1;
        let fence = line.trim_start().strip_prefix("```");
        match (&mut open, fence) {
            (None, Some(info)) => open = Some((n, info.trim().to_string(), Vec::new())),
            (None, None) => prose.push((n, line.to_string())),
            (Some(_), Some(rest)) if rest.trim().is_empty() => {
                let (start, info, body) = open.take().unwrap();
                blocks.push(Block {
                    at: format!("{page}:{start}"),
                    info,
                    text: body.join("\n"),
                });
            }
            (Some((_, _, body)), _) => body.push(line),
        }
    }
    if let Some((start, ..)) = open {
        panic!("{page}:{start}: a code fence is never closed");
    }
    (blocks, prose)
}

/// An error and its sources, on one line.
fn chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut cur = e.source();
    while let Some(c) = cur {
        s.push_str(": ");
        s.push_str(&c.to_string());
        cur = c.source();
    }
    s
}

/// A path named in an example, relative to the repository root or to docs/.
fn find(p: &str) -> Option<PathBuf> {
    let path = Path::new(p);
    if path.is_absolute() {
        return path.exists().then(|| path.to_path_buf());
    }
    [repo().join(p), docs_dir().join(p)]
        .into_iter()
        .find(|c| c.exists())
}

/// The scenario ids of the repository's database.
fn repo_ids() -> BTreeSet<String> {
    let db = Database::load(&repo().join("scenarios.json"))
        .unwrap_or_else(|e| panic!("scenarios.json: {}", chain(&e)));
    db.scenarios.into_iter().map(|s| s.id).collect()
}

fn check_scene_file(at: &str, what: &str, p: &str) {
    let path = find(p).unwrap_or_else(|| {
        panic!("{at}: {what} {p:?} exists neither from the repository root nor from docs/")
    });
    Scene::load(&path).unwrap_or_else(|e| panic!("{at}: {what} {p:?}: {}", chain(&e)));
}

fn is_xy(v: &Value) -> bool {
    v.as_array()
        .is_some_and(|a| a.len() == 2 && a.iter().all(Value::is_number))
}

/// The batch file's shape, key for key as `batch` reads it (its types are
/// private): `{"jobs": [...]}`, each job a simulate or a retrieve job with
/// only the keys that job takes, and every file it names present.
fn check_batch(at: &str, text: &str) {
    let v: Value = serde_json::from_str(text).unwrap_or_else(|e| panic!("{at}: not JSON: {e}"));
    let top = v
        .as_object()
        .unwrap_or_else(|| panic!("{at}: a batch file is a JSON object"));
    let keys: Vec<&str> = top.keys().map(String::as_str).collect();
    assert_eq!(keys, ["jobs"], "{at}: a batch file has only `jobs`");
    let jobs = top["jobs"]
        .as_array()
        .unwrap_or_else(|| panic!("{at}: `jobs` is an array"));
    assert!(!jobs.is_empty(), "{at}: an example batch holds jobs");
    let ids = repo_ids();
    let mut seen = BTreeSet::new();
    for (i, job) in jobs.iter().enumerate() {
        let at = format!("{at}: jobs[{i}]");
        let o = job
            .as_object()
            .unwrap_or_else(|| panic!("{at}: a job is an object"));
        let id = o
            .get("id")
            .and_then(Value::as_str)
            .unwrap_or_else(|| panic!("{at}: `id` is a string"));
        assert!(seen.insert(id.to_string()), "{at}: id {id:?} twice");
        let command = o.get("command").and_then(Value::as_str);
        let allowed: &[&str] = match command {
            Some("simulate") => &[
                "id",
                "command",
                "scene",
                "params",
                "seed",
                "followers",
                "out",
            ],
            Some("retrieve") => &[
                "id", "command", "text", "scene", "image", "start", "goal", "top_k",
            ],
            other => panic!("{at}: command {other:?} is neither simulate nor retrieve"),
        };
        for k in o.keys() {
            assert!(
                allowed.contains(&k.as_str()),
                "{at}: a {} job has no key {k:?}",
                command.unwrap()
            );
        }
        for k in ["seed", "followers", "top_k"] {
            if let Some(x) = o.get(k) {
                assert!(x.is_u64(), "{at}: `{k}` is a non-negative integer");
            }
        }
        if command == Some("simulate") {
            let scene = o
                .get("scene")
                .and_then(Value::as_str)
                .unwrap_or_else(|| panic!("{at}: a simulate job needs `scene`"));
            check_scene_file(&at, "scene", scene);
            if let Some(p) = o.get("params") {
                let p = p
                    .as_str()
                    .unwrap_or_else(|| panic!("{at}: `params` is a string"));
                assert!(
                    p == "auto" || ids.contains(p) || find(p).is_some(),
                    "{at}: params {p:?} is neither auto, a scenario id of scenarios.json, nor a file"
                );
            }
            if let Some(out) = o.get("out") {
                assert!(out.is_string(), "{at}: `out` is a path");
            }
        } else {
            let given: Vec<&str> = ["text", "scene", "image"]
                .into_iter()
                .filter(|k| o.contains_key(*k))
                .collect();
            assert_eq!(
                given.len(),
                1,
                "{at}: a retrieve job needs exactly one of text, scene, image"
            );
            match given[0] {
                "text" => assert!(
                    o["text"].as_str().is_some_and(|t| !t.trim().is_empty()),
                    "{at}: `text` is a non-empty string"
                ),
                "scene" => check_scene_file(&at, "scene", o["scene"].as_str().unwrap_or("")),
                _ => {
                    assert!(o["image"].is_string(), "{at}: `image` is a path");
                    for k in ["start", "goal"] {
                        assert!(
                            o.get(k).is_some_and(is_xy),
                            "{at}: an image job needs `{k}` as [x, y]"
                        );
                    }
                }
            }
        }
    }
}

fn check_block(b: &Block) {
    let at = b.at.as_str();
    match b.info.as_str() {
        "json scene" => {
            Scene::from_json_str(&b.text, at)
                .unwrap_or_else(|e| panic!("{at}: the scene is refused: {}", chain(&e)));
        }
        "json scenarios" => {
            let db = Database::from_json_str(&b.text, at)
                .unwrap_or_else(|e| panic!("{at}: the database is refused: {}", chain(&e)));
            for s in &db.scenarios {
                if let Some(p) = &s.scene {
                    assert!(
                        repo().join(p).is_file(),
                        "{at}: scenario {}: scene {p:?} is not a file of the repository",
                        s.id
                    );
                }
            }
        }
        "json batch" => check_batch(at, &b.text),
        "json camera" => {
            CameraMap::from_json_str(&b.text, at)
                .unwrap_or_else(|e| panic!("{at}: the camera file is refused: {e}"));
        }
        "json params" => {
            let p: ImpedanceParams = serde_json::from_str(&b.text)
                .unwrap_or_else(|e| panic!("{at}: not a parameter file: {e}"));
            let hard = p.check(ObstacleKind::Hard);
            let soft = p.check(ObstacleKind::Soft);
            assert!(
                hard.is_ok() || soft.is_ok(),
                "{at}: in neither safe box: {} / {}",
                hard.unwrap_err(),
                soft.unwrap_err()
            );
        }
        "json output" => {
            serde_json::from_str::<Value>(&b.text)
                .unwrap_or_else(|e| panic!("{at}: not one JSON document: {e}"));
        }
        "jsonl output" => {
            let mut n = 0;
            for (i, line) in b.text.lines().enumerate() {
                if line.trim().is_empty() {
                    continue;
                }
                let v: Value = serde_json::from_str(line)
                    .unwrap_or_else(|e| panic!("{at}: line {} is not JSON: {e}", i + 1));
                assert!(v.is_object(), "{at}: line {} is not an object", i + 1);
                n += 1;
            }
            assert!(n > 0, "{at}: an empty JSON Lines example");
        }
        other => unreachable!("{at}: {other:?} is not a checked kind"),
    }
}

#[test]
fn every_checked_example_is_read_by_the_code() {
    let mut count: BTreeMap<&str, usize> = CHECKED.iter().map(|k| (*k, 0)).collect();
    for (page, text) in pages() {
        for b in split(&page, &text).0 {
            assert!(
                !b.info.is_empty(),
                "{}: a code block without an info string (name its format, or use {PARTIAL} or text)",
                b.at
            );
            if let Some(n) = count.get_mut(b.info.as_str()) {
                *n += 1;
                check_block(&b);
            } else {
                assert!(
                    b.info == PARTIAL || !b.info.starts_with("json"),
                    "{}: info string {:?} is none of {CHECKED:?} nor {PARTIAL}",
                    b.at,
                    b.info
                );
            }
        }
    }
    let missing: Vec<&&str> = count
        .iter()
        .filter(|(_, n)| **n == 0)
        .map(|(k, _)| k)
        .collect();
    assert!(
        missing.is_empty(),
        "docs/ has no example of {missing:?}: {count:?}"
    );
}

/// GitHub's anchor for a heading: lower case, only letters, digits, spaces,
/// hyphens and underscores kept, spaces made hyphens.
fn slug(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || matches!(c, ' ' | '-' | '_'))
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

/// The anchors of a page's headings (repeated ones numbered as GitHub does).
fn anchors(page: &str, text: &str) -> BTreeSet<String> {
    let mut seen: BTreeMap<String, usize> = BTreeMap::new();
    let mut out = BTreeSet::new();
    for (_, line) in split(page, text).1 {
        let t = line.trim_start();
        let hashes = t.chars().take_while(|c| *c == '#').count();
        if (1..=6).contains(&hashes) && t[hashes..].starts_with(' ') {
            let s = slug(&t[hashes..]);
            let n = seen.entry(s.clone()).or_insert(0);
            out.insert(if *n == 0 {
                s.clone()
            } else {
                format!("{s}-{n}")
            });
            *n += 1;
        }
    }
    out
}

/// Every `](target)` in a line.
fn link_targets(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = line;
    while let Some(i) = rest.find("](") {
        rest = &rest[i + 2..];
        if let Some(j) = rest.find(')') {
            out.push(rest[..j].trim().to_string());
            rest = &rest[j + 1..];
        }
    }
    out
}

#[test]
fn every_relative_link_points_at_a_file_and_anchor() {
    let pages = pages();
    let by_name: BTreeMap<&str, &str> = pages
        .iter()
        .map(|(n, t)| (n.as_str(), t.as_str()))
        .collect();
    let mut links = 0;
    for (page, text) in &pages {
        for (n, line) in split(page, text).1 {
            for target in link_targets(&line) {
                if target.contains("://") || target.starts_with("mailto:") {
                    continue;
                }
                links += 1;
                let at = format!("{page}:{n}: ({target})");
                let (file, anchor) = match target.split_once('#') {
                    Some((f, a)) => (f, Some(a)),
                    None => (target.as_str(), None),
                };
                let file = if file.is_empty() { page.as_str() } else { file };
                let path = docs_dir().join(file);
                assert!(path.exists(), "{at}: {} does not exist", path.display());
                if let Some(a) = anchor {
                    let target_text =
                        by_name
                            .get(file)
                            .copied()
                            .map(String::from)
                            .unwrap_or_else(|| {
                                std::fs::read_to_string(&path)
                                    .unwrap_or_else(|e| panic!("{at}: {e}"))
                            });
                    let known = anchors(file, &target_text);
                    assert!(
                        known.contains(a),
                        "{at}: no heading #{a} there; it has {known:?}"
                    );
                }
            }
        }
    }
    assert!(links > 0, "docs/ links nothing");
}

#[test]
fn the_index_lists_every_page_and_no_page_needs_the_spec() {
    let pages = pages();
    let index = &pages
        .iter()
        .find(|(n, _)| n == "README.md")
        .expect("docs/README.md")
        .1;
    for (name, text) in &pages {
        if name != "README.md" {
            assert!(
                index.contains(&format!("]({name})")),
                "docs/README.md does not link {name}"
            );
        }
        assert!(
            !text.contains("shared/spec") && !text.contains("spec/"),
            "{name} points at the spec, which users do not have"
        );
    }
}
