//! `batch FILE`: many simulate/retrieve jobs from a batch file (spec/cli.md),
//! in parallel, with progress on a terminal; JSON Lines out, one line per job
//! in job order. A failing job never stops the others; `--shard K/N` runs
//! every N-th job so several machines can split a sweep.

use crate::cli::GlobalArgs;
use crate::commands::common::{load_retriever, Query, Retriever, Seen, DEFAULT_TOP_K};
use crate::commands::describe::PerceptionFlags;
use crate::commands::simulate::{choose_params_with, flight_json, write_outputs, Guardrail};
use crate::error;
use crate::flight::{self, FlightConfig};
use crate::perception;
use crate::scene::Scene;
use rayon::prelude::*;
use serde::Deserialize;
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc;

#[derive(Debug, clap::Args)]
pub struct BatchArgs {
    /// The batch file: {"jobs": [{"id": …, "command": "simulate"|"retrieve", …}]}.
    pub file: PathBuf,
    /// Write the JSON Lines here instead of stdout.
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Run only the jobs whose index i (from 0) has i mod N = K − 1.
    #[arg(long, value_name = "K/N", value_parser = parse_shard)]
    pub shard: Option<(usize, usize)>,
    /// At most this many jobs at once [default: the number of cores].
    #[arg(long, value_name = "J", value_parser = clap::value_parser!(u64).range(1..=4096))]
    pub jobs: Option<u64>,
    /// How image jobs reach the VLM (as for `retrieve --image`).
    #[command(flatten)]
    pub perception: PerceptionFlags,
}

fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let (k, n) = s.split_once('/').ok_or("expected K/N, e.g. 2/4")?;
    let k: usize = k
        .trim()
        .parse()
        .map_err(|_| format!("K in {s:?} is not a number"))?;
    let n: usize = n
        .trim()
        .parse()
        .map_err(|_| format!("N in {s:?} is not a number"))?;
    if n == 0 || k == 0 || k > n {
        return Err(format!("need 1 ≤ K ≤ N, got {k}/{n}"));
    }
    Ok((k, n))
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct BatchFile {
    jobs: Vec<Value>,
}

/// One job, parsed.
#[derive(Debug, Deserialize)]
#[serde(tag = "command", rename_all = "lowercase", deny_unknown_fields)]
enum Job {
    Simulate {
        id: String,
        scene: PathBuf,
        #[serde(default = "auto")]
        params: String,
        #[serde(default)]
        seed: u64,
        #[serde(default)]
        followers: Option<u32>,
        #[serde(default)]
        out: Option<PathBuf>,
    },
    Retrieve {
        #[allow(dead_code)] // read by `job_id` from the raw value
        id: String,
        #[serde(default)]
        text: Option<String>,
        #[serde(default)]
        scene: Option<PathBuf>,
        #[serde(default)]
        image: Option<PathBuf>,
        #[serde(default)]
        start: Option<[f64; 2]>,
        #[serde(default)]
        goal: Option<[f64; 2]>,
        #[serde(default)]
        top_k: Option<usize>,
    },
}

fn auto() -> String {
    "auto".into()
}

fn job_id(v: &Value, i: usize) -> String {
    v.get("id")
        .and_then(Value::as_str)
        .map(String::from)
        .unwrap_or_else(|| format!("job-{i}"))
}

pub fn run(args: BatchArgs, global: &GlobalArgs) -> anyhow::Result<u8> {
    let shown = args.file.display().to_string();
    let text = std::fs::read_to_string(&args.file)
        .map_err(|e| error::input(anyhow::anyhow!("{shown}: cannot read: {e}")))?;
    let file: BatchFile = serde_json::from_str(&text)
        .map_err(|e| error::input(anyhow::anyhow!("{shown}: not a batch file: {e}")))?;
    let base = args
        .file
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default();
    let (k, n) = args.shard.unwrap_or((1, 1));
    let selected: Vec<(usize, &Value)> = file
        .jobs
        .iter()
        .enumerate()
        .filter(|(i, _)| i % n == k - 1)
        .collect();
    let needs_model = selected.iter().any(|(_, v)| {
        let cmd = v.get("command").and_then(Value::as_str);
        let params = v.get("params").and_then(Value::as_str).unwrap_or("auto");
        cmd == Some("retrieve") || (cmd == Some("simulate") && params == "auto")
    });
    let retriever = if needs_model {
        Some(load_retriever(global)?)
    } else {
        None
    };
    let threads = args
        .jobs
        .map(|j| j as usize)
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| anyhow::anyhow!("cannot start {threads} worker threads: {e}"))?;
    let bar = (std::io::stderr().is_terminal() && !global.quiet).then(|| {
        let b = indicatif::ProgressBar::new(selected.len() as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:40} {pos}/{len} jobs, {elapsed} (eta {eta}) {msg}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    });
    let mut sink: Box<dyn Write> = match &args.out {
        Some(p) => Box::new(std::io::BufWriter::new(std::fs::File::create(p).map_err(
            |e| error::input(anyhow::anyhow!("{}: cannot create: {e}", p.display())),
        )?)),
        None => Box::new(std::io::stdout().lock()),
    };
    let (tx, rx) = mpsc::channel::<(usize, Value)>();
    let total = selected.len();
    let mut all_ok = true;
    std::thread::scope(|s| -> anyhow::Result<()> {
        let retriever = retriever.as_ref();
        let base = &base;
        let selected = &selected;
        s.spawn(move || {
            pool.install(|| {
                selected
                    .par_iter()
                    .enumerate()
                    .for_each_with(tx, |tx, (slot, (i, v))| {
                        let id = job_id(v, *i);
                        let line = match run_job(v, base, retriever, global, &args.perception) {
                            Ok(result) => json!({ "id": id, "ok": true, "result": result }),
                            Err(e) => json!({ "id": id, "ok": false, "error": format!("{e:#}") }),
                        };
                        let _ = tx.send((slot, line));
                    });
            });
        });
        // Print in job order as results arrive.
        let mut pending = BTreeMap::new();
        let mut next = 0;
        for (slot, line) in rx {
            pending.insert(slot, line);
            while let Some(line) = pending.remove(&next) {
                all_ok &= line["ok"] == true;
                writeln!(sink, "{line}")?;
                next += 1;
                if let Some(b) = &bar {
                    b.inc(1);
                }
            }
        }
        if next != total {
            anyhow::bail!("only {next} of {total} jobs reported back");
        }
        Ok(())
    })?;
    sink.flush()?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    Ok(if all_ok { 0 } else { 1 })
}

fn resolve(base: &Path, p: &Path) -> PathBuf {
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        base.join(p)
    }
}

fn run_job(
    v: &Value,
    base: &Path,
    retriever: Option<&Retriever>,
    global: &GlobalArgs,
    vlm: &PerceptionFlags,
) -> anyhow::Result<Value> {
    let job: Job =
        serde_json::from_value(v.clone()).map_err(|e| anyhow::anyhow!("bad job: {e}"))?;
    match job {
        Job::Retrieve {
            text,
            scene,
            image,
            start,
            goal,
            top_k,
            ..
        } => {
            let r = retriever.ok_or_else(|| anyhow::anyhow!("no retriever loaded"))?;
            let query = match (text, scene, image) {
                (Some(t), None, None) => Query::text(t),
                (None, Some(s), None) => Query::of_scene(&Scene::load(&resolve(base, &s))?),
                (None, None, Some(img)) => {
                    let (Some(start), Some(goal)) = (start, goal) else {
                        anyhow::bail!("an image job needs `start` and `goal` ([x, y] in metres)");
                    };
                    let opts = vlm.options(resolve(base, &img), start, goal)?;
                    let p = perception::perceive(&opts).map_err(|e| e.into_cli())?;
                    Query::of_perception(&p)
                }
                _ => {
                    anyhow::bail!("a retrieve job needs exactly one of `text`, `scene` or `image`")
                }
            };
            let res = r.retrieve(query, top_k.unwrap_or(DEFAULT_TOP_K))?;
            Ok(json!(res))
        }
        Job::Simulate {
            id,
            scene,
            params,
            seed,
            followers,
            out,
        } => {
            let mut scene = Scene::load(&resolve(base, &scene))?;
            if let Some(n) = followers {
                scene.swarm.followers = n;
                scene
                    .validate()
                    .map_err(|(f, m)| anyhow::anyhow!("followers: {f}: {m}"))?;
            }
            let params_spec = if params == "auto" || Path::new(&params).is_absolute() {
                params
            } else if base.join(&params).is_file() {
                base.join(&params).display().to_string()
            } else {
                params
            };
            let retrieval = choose_params_with(
                &params_spec,
                Seen::Scene(&scene),
                global,
                retriever,
                Guardrail::SimulationOnly,
            )?;
            let f = flight::fly(
                &scene,
                retrieval.params(),
                &FlightConfig {
                    seed,
                    ..Default::default()
                },
            )?;
            let dir = out
                .map(|o| resolve(base, &o))
                .unwrap_or_else(|| PathBuf::from("out").join("batch").join(&id));
            let outputs = write_outputs(&dir, &scene, &f, true)?;
            Ok(flight_json(&scene, &retrieval, &f, &outputs))
        }
    }
}
