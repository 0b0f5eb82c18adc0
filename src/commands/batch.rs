//! `batch FILE`: many simulate/retrieve jobs from a batch file (docs/batch.md),
//! in parallel, with progress on a terminal; JSON Lines out, one line per job
//! in job order, each written whole. A failing job (an error, or a simulate
//! job whose mission failed) never stops the others, and makes the exit
//! status 1;
//! `--shard K/N` runs every N-th job so several machines can split a sweep;
//! Ctrl-C stops after the last whole line and `--resume` continues from the
//! output file (see `batch_out`).

use crate::cli::GlobalArgs;
use crate::commands::common::{load_retriever, Query, Retriever, Seen, DEFAULT_TOP_K};
use crate::commands::describe::PerceptionFlags;
use crate::commands::run_info::{Input, RunInfo};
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
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::time::Duration;

use super::batch_out;

/// Exit status after Ctrl-C (128 + SIGINT, as shells report it).
const INTERRUPTED_EXIT: i32 = 130;
/// How often the writer looks for a Ctrl-C while no job reports (s).
const INTERRUPT_POLL_S: f64 = 0.1;

#[derive(Debug, clap::Args)]
pub struct BatchArgs {
    /// The batch file: {"jobs": [{"id": …, "command": "simulate"|"retrieve", …}]}
    /// (docs/batch.md).
    pub file: PathBuf,
    /// Write the JSON Lines here instead of stdout (each line whole, so an
    /// interrupted batch can be resumed).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Continue an interrupted batch: keep the jobs already in --out (a torn
    /// last line is dropped), run the rest, append their lines. Refused if
    /// the batch file or the shard changed since. Without an --out file yet,
    /// starts from the first job.
    #[arg(long, requires = "out")]
    pub resume: bool,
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

/// Read a batch file's text: the file as a whole, then each job on its own
/// (a bad job is that job's error when it runs, not the batch's). Used by
/// the fuzz targets; `run` reads the same way.
pub fn parse_batch(text: &str) -> Result<Vec<Result<(), String>>, serde_json::Error> {
    let file: BatchFile = serde_json::from_str(text)?;
    Ok(file
        .jobs
        .into_iter()
        .map(|v| {
            serde_json::from_value::<Job>(v)
                .map(|_| ())
                .map_err(|e| e.to_string())
        })
        .collect())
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
    let batch_sha256 = hex::encode(<sha2::Sha256 as sha2::Digest>::digest(text.as_bytes()));
    let (k, n) = args.shard.unwrap_or((1, 1));
    let mut selected: Vec<(usize, &Value)> = file
        .jobs
        .iter()
        .enumerate()
        .filter(|(i, _)| i % n == k - 1)
        .collect();
    let total = selected.len();
    // A resumed job that failed keeps the exit status at 1.
    let mut all_ok = true;
    let mut sink: Box<dyn Write> = match &args.out {
        Some(p) => {
            let ids: Vec<(usize, String)> =
                selected.iter().map(|(i, v)| (*i, job_id(v, *i))).collect();
            let (f, done) = open_out(p, args.resume, &batch_sha256, &ids, global)?;
            selected.drain(..done.jobs);
            all_ok = done.all_ok;
            Box::new(f)
        }
        None => Box::new(std::io::stdout().lock()),
    };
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
        let b = indicatif::ProgressBar::new(total as u64);
        b.set_position((total - selected.len()) as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:40} {pos}/{len} jobs, {elapsed} (eta {eta}) {msg}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    });
    let interrupted = watch_ctrl_c();
    let db = Input::db(global);
    let record = batch_record(db.as_ref());
    let (tx, rx) = mpsc::channel::<(usize, Value)>();
    let todo = selected.len();
    let done_before = total - todo;
    std::thread::scope(|s| -> anyhow::Result<()> {
        let retriever = retriever.as_ref();
        let base = &base;
        let selected = &selected;
        let (sha, stop, vlm) = (&batch_sha256, &interrupted, &args.perception);
        let (record, db) = (&record, db.as_ref());
        s.spawn(move || {
            pool.install(|| {
                selected
                    .par_iter()
                    .enumerate()
                    .for_each_with(tx, |tx, (slot, (i, v))| {
                        if stop.load(Ordering::Relaxed) {
                            return;
                        }
                        let id = job_id(v, *i);
                        let mut line = match run_job(v, base, retriever, db, global, vlm) {
                            Ok(result) => json!({ "id": id, "ok": true, "result": result }),
                            Err(e) => json!({ "id": id, "ok": false, "error": format!("{e:#}") }),
                        };
                        line["run"] = batch_out::run_record(*i, sha, record);
                        let _ = tx.send((slot, line));
                    });
            });
        });
        // Print in job order as results arrive, each line in one write.
        let mut pending = BTreeMap::new();
        let mut next = 0;
        while next < todo {
            if interrupted.load(Ordering::Relaxed) {
                if let Some(b) = &bar {
                    b.abandon();
                }
                stop_interrupted(&args, done_before + next, total);
            }
            match rx.recv_timeout(Duration::from_secs_f64(INTERRUPT_POLL_S)) {
                Ok((slot, line)) => {
                    pending.insert(slot, line);
                }
                Err(mpsc::RecvTimeoutError::Timeout) => continue,
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            }
            while let Some(line) = pending.remove(&next) {
                all_ok &= batch_out::succeeded(&line);
                sink.write_all(format!("{line}\n").as_bytes())?;
                sink.flush()?;
                next += 1;
                if let Some(b) = &bar {
                    b.inc(1);
                }
            }
        }
        if next != todo {
            anyhow::bail!("only {next} of {todo} jobs reported back");
        }
        Ok(())
    })?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    Ok(if all_ok { 0 } else { 1 })
}

/// The output file: created afresh, or with `resume` opened to append after
/// the jobs it already holds (its whole lines kept, a torn last line cut).
/// Returns what it held.
fn open_out(
    path: &Path,
    resume: bool,
    batch_sha256: &str,
    selected: &[(usize, String)],
    global: &GlobalArgs,
) -> anyhow::Result<(std::fs::File, batch_out::Finished)> {
    let shown = path.display();
    let text = match std::fs::read(path) {
        Ok(bytes) if resume => String::from_utf8_lossy(&bytes).into_owned(),
        Err(e) if resume && e.kind() != std::io::ErrorKind::NotFound => {
            return Err(error::input(anyhow::anyhow!("{shown}: cannot read: {e}")));
        }
        _ => {
            if resume && !global.quiet {
                eprintln!("{shown}: nothing to resume yet; starting from the first job");
            }
            let f = std::fs::File::create(path)
                .map_err(|e| error::input(anyhow::anyhow!("{shown}: cannot create: {e}")))?;
            return Ok((f, batch_out::Finished::nothing()));
        }
    };
    let done = batch_out::finished(&text, batch_sha256, selected).map_err(|why| {
        error::input(anyhow::anyhow!(
            "{shown}: cannot resume: {why}; run without --resume (or with another --out) to start afresh"
        ))
    })?;
    let f = std::fs::OpenOptions::new()
        .write(true)
        .open(path)
        .and_then(|f| {
            f.set_len(done.keep_bytes as u64)?;
            Ok(f)
        })
        .map_err(|e| error::input(anyhow::anyhow!("{shown}: cannot write: {e}")))?;
    let mut f = f;
    std::io::Seek::seek(&mut f, std::io::SeekFrom::End(0))?;
    if !global.quiet {
        eprintln!(
            "{shown}: {} of {} jobs already done{}; running the rest",
            done.jobs,
            selected.len(),
            if done.torn {
                " (a torn last line dropped)"
            } else {
                ""
            }
        );
    }
    Ok((f, done))
}

/// What every line of this batch records besides its job: the command line
/// and the database the retrieve and `auto` jobs read (its path and hash).
fn batch_record(db: Option<&Input>) -> Value {
    json!({ "command_line": std::env::args().collect::<Vec<_>>(), "db": db })
}

/// A flag that Ctrl-C raises (the writer stops after the last whole line);
/// a second Ctrl-C exits at once (every line written so far is whole).
fn watch_ctrl_c() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    let raised = flag.clone();
    std::thread::spawn(move || {
        let Ok(rt) = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
        else {
            return;
        };
        rt.block_on(async {
            if tokio::signal::ctrl_c().await.is_ok() {
                raised.store(true, Ordering::Relaxed);
            }
            if tokio::signal::ctrl_c().await.is_ok() {
                std::process::exit(INTERRUPTED_EXIT);
            }
        });
    });
    flag
}

/// Say how far an interrupted batch got and how to continue it, and exit
/// (jobs still running are abandoned: their lines were never written).
fn stop_interrupted(args: &BatchArgs, written: usize, total: usize) -> ! {
    let file = args.file.display();
    match &args.out {
        Some(out) => eprintln!(
            "interrupted: {written} of {total} jobs written whole to {}; continue with: \
             impedancegpt batch {file} --out {} --resume{}",
            out.display(),
            out.display(),
            args.shard
                .map(|(k, n)| format!(" --shard {k}/{n}"))
                .unwrap_or_default()
        ),
        None => eprintln!(
            "interrupted: {written} of {total} jobs printed; with --out FILE a batch can be resumed"
        ),
    }
    std::process::exit(INTERRUPTED_EXIT)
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
    db: Option<&Input>,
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
            let scene_path = scene;
            let mut scene = Scene::load(&resolve(base, &scene_path))?;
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
            let cfg = FlightConfig {
                seed,
                ..Default::default()
            };
            let f = flight::fly(&scene, retrieval.params(), &cfg)?;
            let run = RunInfo::of_flight(
                db,
                Input::file(&resolve(base, &scene_path)),
                &retrieval,
                seed,
                Some(cfg.sim.physics),
                scene.swarm.followers,
            );
            let dir = out
                .map(|o| resolve(base, &o))
                .unwrap_or_else(|| PathBuf::from("out").join("batch").join(&id));
            let outputs = write_outputs(&dir, &scene, &f, true)?;
            Ok(flight_json(&scene, &retrieval, &f, &outputs, &run))
        }
    }
}
