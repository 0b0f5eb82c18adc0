//! `db build` / `db check`: regenerate scenarios.json from the coverage grid
//! (`rag::catalog`) with its scene files and embedding cache, and check a
//! database fully (the embedding cache re-derived from the model, no stamps).

use crate::cli::GlobalArgs;
use crate::commands::common::{load_embedder, read_db};
use crate::dbtune;
use crate::describe;
use crate::error;
use crate::rag::catalog;
use crate::rag::db::{Database, EmbeddingInfo, Provenance, Scenario};
use crate::rag::embed::EMBEDDING_DIM;
use crate::rag::index;
use crate::rag::model::{MODEL_NAME, MODEL_SHA256};
use anyhow::Context;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

#[derive(Debug, clap::Subcommand)]
pub enum DbCommand {
    /// Regenerate the database from the 40-scenario coverage grid: writes one
    /// scene file per scenario and scenarios.json with canonical descriptions,
    /// parameters tuned by simulation (each scenario flown with 2 and 4
    /// followers over several seeds; see `--method`) and the embedding cache.
    Build(BuildArgs),
    /// Validate a database fully, re-embedding every description to check the cache.
    Check,
    /// Retrieval accuracy on a labelled set of queries: hybrid retrieval and
    /// the paper's embedding-only nearest neighbour side by side (exact
    /// features, kind, and unsafe choices: people given stiff parameters).
    Eval(EvalArgs),
}

#[derive(Debug, clap::Args)]
pub struct EvalArgs {
    /// The labelled queries, JSON Lines: {"text": …, "features": {"kind",
    /// "before_gate", "after_gate", "spacing_before", "spacing_after",
    /// "moving", "moving_goal"}, "note": …} (blank and # lines skipped).
    #[arg(long, value_name = "FILE", default_value = DEFAULT_CASES)]
    pub cases: PathBuf,
    /// List every case hybrid retrieval did not get exactly right.
    #[arg(long)]
    pub show_misses: bool,
}

/// The labelled set shipped with the project (hand-written queries).
pub const DEFAULT_CASES: &str = "assets/eval/retrieval-cases.jsonl";

#[derive(Debug, clap::Args)]
pub struct BuildArgs {
    /// How parameters are chosen. `simulate`: a coarse-to-fine search of the
    /// Table 1 box of each scenario's kind, every candidate flown in the
    /// simulator (constraints: goal, no collision, 0.3 m from people,
    /// through the gate, and soft or mixed sets cruising at 0.6 m/s or more
    /// where any set that fast meets the others; objective: soft — clearance, compliant smooth
    /// motion; hard — tight formation, small deflection, short time).
    /// `provisional`: inside the box, untuned.
    #[arg(long, value_enum, default_value = "simulate")]
    pub method: Method,
    /// Seed of the search (its coarse points and the flights' seeds): the
    /// same seed gives the same database.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// A small search (one seed, few candidates): for tests.
    #[arg(long)]
    pub quick: bool,
    /// Tune only these scenario ids (repeat); the others keep the parameters
    /// of the database in --db (or the built-in one).
    #[arg(long, value_name = "ID")]
    pub only: Vec<String>,
    /// Where to write the database.
    #[arg(long, default_value = "scenarios.json")]
    pub out: PathBuf,
    /// Where to write the scenario scene files (one per scenario, generated
    /// from the coverage grid; paths in the database are relative to the
    /// database's folder).
    #[arg(long, visible_alias = "scenes", default_value = "assets/scenes/db")]
    pub scenes_dir: PathBuf,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum Method {
    Simulate,
    Provisional,
}

pub fn run(cmd: DbCommand, global: &GlobalArgs) -> anyhow::Result<u8> {
    match cmd {
        DbCommand::Build(args) => build(args, global),
        DbCommand::Check => check(global),
        DbCommand::Eval(args) => super::db_eval::run(args, global),
    }
}

fn relative_to(path: &Path, base: &Path) -> String {
    let base = base.canonicalize().unwrap_or_else(|_| base.to_path_buf());
    let p = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
    p.strip_prefix(&base)
        .unwrap_or(&p)
        .to_string_lossy()
        .replace('\\', "/")
}

fn write_file(path: &Path, text: &str) -> anyhow::Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    // Write then rename, so a failed run never leaves half a file.
    let tmp = path.with_extension("json.tmp");
    std::fs::write(&tmp, text).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

fn build(args: BuildArgs, global: &GlobalArgs) -> anyhow::Result<u8> {
    let embedder = load_embedder(global)?;
    let designs = catalog::designs();
    if let Some(bad) = args
        .only
        .iter()
        .find(|id| !designs.iter().any(|d| &d.id == *id))
    {
        return Err(error::input(anyhow::anyhow!(
            "--only: no scenario {bad:?} in the coverage grid"
        )));
    }
    // Scenarios not re-tuned keep what the current database holds.
    let previous = if args.only.is_empty() {
        None
    } else {
        let (text, origin) = read_db(global)?;
        Some(Database::from_json_str(&text, &origin).map_err(error::input)?)
    };
    let db_dir = args
        .out
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
        .to_path_buf();
    std::fs::create_dir_all(&args.scenes_dir)
        .with_context(|| format!("creating {}", args.scenes_dir.display()))?;
    let search = if args.quick {
        dbtune::SearchConfig::QUICK
    } else {
        dbtune::SearchConfig::FULL
    };
    let tuned_ids: Vec<&str> = designs
        .iter()
        .map(|d| d.id.as_str())
        .filter(|id| args.only.is_empty() || args.only.iter().any(|o| o == id))
        .collect();
    let bar = (matches!(args.method, Method::Simulate)
        && std::io::stderr().is_terminal()
        && !global.quiet)
        .then(|| {
            let b = indicatif::ProgressBar::new(tuned_ids.len() as u64);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:40} {pos}/{len} scenarios, {elapsed} (eta {eta}) {msg}",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            b
        });
    let started = std::time::Instant::now();
    let (mut flights, mut infeasible) = (0usize, Vec::new());
    let mut scenarios = Vec::with_capacity(designs.len());
    for d in &designs {
        let scene_path = args.scenes_dir.join(format!("{}.json", d.id));
        write_file(
            &scene_path,
            &(serde_json::to_string_pretty(&d.scene)? + "\n"),
        )?;
        let kept = previous
            .as_ref()
            .filter(|_| !tuned_ids.contains(&d.id.as_str()))
            .and_then(|db| db.find(&d.id));
        let (params, provenance) = match (kept, args.method) {
            (Some(s), _) => (s.params, s.provenance.clone()),
            (None, Method::Provisional) => (
                catalog::provisional_params(&d.features),
                Provenance {
                    method: "provisional".into(),
                    followers: vec![],
                    seeds: vec![],
                    score: None,
                    metrics: Default::default(),
                    note: Some(
                        "inside the paper's Table 1 range of the scenario's kind; not yet \
                         tuned by simulation"
                            .into(),
                    ),
                },
            ),
            (None, Method::Simulate) => {
                if let Some(b) = &bar {
                    b.set_message(d.id.clone());
                } else if !global.quiet {
                    eprintln!("tuning {} …", d.id);
                }
                let t = dbtune::tune(&d.scene, d.features.kind, search, args.seed);
                flights += t.flights;
                if let Some(b) = &bar {
                    b.inc(1);
                }
                if !t.best.feasible() {
                    infeasible.push(format!(
                        "{}: no set met every constraint (best violation {:.3} with {:?})",
                        d.id, t.best.violation, t.best.params
                    ));
                }
                let mut metrics = serde_json::Map::new();
                for m in &t.best.sizes {
                    metrics.insert(
                        format!("followers_{}", m.followers),
                        serde_json::to_value(m)?,
                    );
                }
                metrics.insert("evaluations".into(), t.evaluations.into());
                metrics.insert("flights".into(), t.flights.into());
                metrics.insert("soft_pace_bound".into(), t.paced.into());
                (
                    t.best.params,
                    Provenance {
                        method: format!(
                            "simulate: coarse-to-fine search of the Table 1 box ({} Halton \
                             points and the centre, {} rounds of ±step refinement; where no \
                             set met every constraint, {} more Halton points and the \
                             refinement again), search seed {}",
                            search.coarse, search.refine_rounds, search.retry_coarse, args.seed
                        ),
                        followers: dbtune::FOLLOWERS.to_vec(),
                        seeds: t.seeds.clone(),
                        score: Some(t.best.score),
                        metrics,
                        note: Some(dbtune::OBJECTIVE.into()),
                    },
                )
            }
        };
        scenarios.push(Scenario {
            id: d.id.clone(),
            description: describe::description(&d.features),
            features: d.features,
            params,
            scene: Some(relative_to(&scene_path, &db_dir)),
            provenance,
            embedding: None,
        });
    }
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    if !infeasible.is_empty() {
        return Err(anyhow::anyhow!(
            "no database written: {} scenario(s) without a set that meets the constraints:\n  {}",
            infeasible.len(),
            infeasible.join("\n  ")
        ));
    }
    let texts: Vec<&str> = scenarios.iter().map(|s| s.description.as_str()).collect();
    let embeddings = embedder
        .embed_many(&texts)
        .map_err(error::input)
        .context("embedding the descriptions")?;
    for (s, e) in scenarios.iter_mut().zip(embeddings) {
        s.embedding = Some(e.vector);
    }
    let db = Database {
        version: 1,
        embedding: EmbeddingInfo {
            model: MODEL_NAME.into(),
            dim: EMBEDDING_DIM,
            model_sha256: MODEL_SHA256.into(),
        },
        scenarios,
    };
    db.validate()
        .map_err(|(f, m)| anyhow::anyhow!("built an invalid database: {f}: {m}"))?;
    let db_text = serde_json::to_string_pretty(&db)? + "\n";
    write_file(&args.out, &db_text)?;
    let method = match args.method {
        Method::Simulate => "simulate",
        Method::Provisional => "provisional",
    };
    let wall_s = started.elapsed().as_secs_f64();
    if global.json {
        println!(
            "{}",
            serde_json::json!({ "out": args.out, "scenarios": db.scenarios.len(),
                                "scenes_dir": args.scenes_dir, "method": method,
                                "tuned": if matches!(args.method, Method::Simulate) { tuned_ids.len() } else { 0 },
                                "flights": flights,
                                "quick": args.quick, "seed": args.seed, "wall_s": wall_s,
                                "out_sha256": crate::commands::run_info::sha256_hex(db_text.as_bytes()),
                                "run": { "tool": crate::commands::run_info::TOOL,
                                         "command_line": std::env::args().collect::<Vec<_>>() } })
        );
    } else if !global.quiet {
        eprintln!(
            "wrote {} ({} scenarios, {} tuned by {} simulated flights in {:.0} s) and their scenes in {}",
            args.out.display(),
            db.scenarios.len(),
            if matches!(args.method, Method::Simulate) { tuned_ids.len() } else { 0 },
            flights,
            wall_s,
            args.scenes_dir.display()
        );
    }
    Ok(0)
}

fn check(global: &GlobalArgs) -> anyhow::Result<u8> {
    let (text, origin) = read_db(global)?;
    let db = Database::from_json_str(&text, &origin).map_err(error::input)?;
    let embedder = load_embedder(global)?;
    index::build_index(&db, &text, &origin, &embedder, None).map_err(error::input)?;
    if global.json {
        println!(
            "{}",
            serde_json::json!({ "db": origin, "scenarios": db.scenarios.len(), "ok": true })
        );
    } else if !global.quiet {
        println!("{origin}: {} scenarios, all valid", db.scenarios.len());
    }
    Ok(0)
}
