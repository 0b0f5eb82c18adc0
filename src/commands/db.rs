//! `db build` / `db check`: regenerate scenarios.json from the coverage grid
//! (`rag::catalog`) with its scene files and embedding cache, and check a
//! database fully (the embedding cache re-derived from the model, no stamps).

use crate::cli::GlobalArgs;
use crate::commands::common::{db_path, load_embedder};
use crate::describe;
use crate::error;
use crate::rag::catalog;
use crate::rag::db::{Database, EmbeddingInfo, Provenance, Scenario};
use crate::rag::embed::EMBEDDING_DIM;
use crate::rag::index;
use crate::rag::model::{MODEL_NAME, MODEL_SHA256};
use anyhow::Context;
use std::path::{Path, PathBuf};

#[derive(Debug, clap::Subcommand)]
pub enum DbCommand {
    /// Regenerate the database from the 40-scenario coverage grid: writes one
    /// scene file per scenario and scenarios.json with canonical descriptions,
    /// parameters and the embedding cache.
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
    /// How parameters are chosen. `provisional`: inside the paper's Table 1 range
    /// of each scenario's kind, not yet tuned by simulation.
    #[arg(long, value_enum, default_value = "provisional")]
    pub method: Method,
    /// Where to write the database.
    #[arg(long, default_value = "scenarios.json")]
    pub out: PathBuf,
    /// Where to write the scenario scene files (paths in the database are
    /// relative to the database's folder).
    #[arg(long, default_value = "assets/scenes/db")]
    pub scenes_dir: PathBuf,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum Method {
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
    let Method::Provisional = args.method;
    let embedder = load_embedder(global)?;
    let designs = catalog::designs();
    let db_dir = args
        .out
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
        .to_path_buf();
    std::fs::create_dir_all(&args.scenes_dir)
        .with_context(|| format!("creating {}", args.scenes_dir.display()))?;
    let mut scenarios = Vec::with_capacity(designs.len());
    for d in &designs {
        let scene_path = args.scenes_dir.join(format!("{}.json", d.id));
        write_file(
            &scene_path,
            &(serde_json::to_string_pretty(&d.scene)? + "\n"),
        )?;
        scenarios.push(Scenario {
            id: d.id.clone(),
            description: describe::description(&d.features),
            features: d.features,
            params: catalog::provisional_params(&d.features),
            scene: Some(relative_to(&scene_path, &db_dir)),
            provenance: Provenance {
                method: "provisional".into(),
                followers: vec![],
                score: None,
                metrics: Default::default(),
                note: Some(
                    "inside the paper's Table 1 range of the scenario's kind; not yet tuned \
                     by simulation"
                        .into(),
                ),
            },
            embedding: None,
        });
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
    write_file(&args.out, &(serde_json::to_string_pretty(&db)? + "\n"))?;
    if global.json {
        println!(
            "{}",
            serde_json::json!({ "out": args.out, "scenarios": db.scenarios.len(),
                                "scenes_dir": args.scenes_dir, "method": "provisional" })
        );
    } else if !global.quiet {
        eprintln!(
            "wrote {} ({} scenarios) and their scenes in {}",
            args.out.display(),
            db.scenarios.len(),
            args.scenes_dir.display()
        );
    }
    Ok(0)
}

fn check(global: &GlobalArgs) -> anyhow::Result<u8> {
    let path = db_path(global)?;
    let origin = path.display().to_string();
    let text = std::fs::read_to_string(&path)
        .map_err(|e| error::input(anyhow::anyhow!("{origin}: cannot read: {e}")))?;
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
