//! What several commands share: loading the embedder, the database and its
//! index with the right exit classes, and the JSON/human renderings of a
//! retrieval (spec/cli.md). Printing lives in the commands; these build values.

use crate::cli::GlobalArgs;
use crate::error;
use crate::rag::db::{self, Database};
use crate::rag::embed::Embedder;
use crate::rag::index;
use crate::rag::model;
use crate::rag::retrieve::{self, Index, Retrieval};
use anyhow::Context;
use serde_json::{json, Value};
use std::path::PathBuf;

/// Everything retrieval needs, loaded and validated once.
pub struct Retriever {
    pub embedder: Embedder,
    pub db: Database,
    pub db_origin: String,
    pub index: Index,
}

/// Where verified databases are stamped (see `rag::index`).
pub fn stamp_dir() -> Option<PathBuf> {
    dirs::cache_dir().map(|d| d.join("impedancegpt").join("verified-db"))
}

/// Find the database file: `--db`, else the default places.
pub fn db_path(global: &GlobalArgs) -> anyhow::Result<PathBuf> {
    if let Some(p) = &global.db {
        return Ok(p.clone());
    }
    let candidates = db::default_paths();
    candidates
        .iter()
        .find(|p| p.is_file())
        .cloned()
        .ok_or_else(|| {
            error::input(anyhow::anyhow!(
                "no scenarios.json found (looked in {}); pass --db PATH",
                candidates
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        })
}

pub fn load_embedder(global: &GlobalArgs) -> anyhow::Result<Embedder> {
    let files = model::resolve(global.model_dir.as_deref()).map_err(error::input)?;
    Embedder::load(&files)
        .map_err(error::input)
        .context("loading the embedding model")
}

/// Load the embedder, the database and its index.
pub fn load_retriever(global: &GlobalArgs) -> anyhow::Result<Retriever> {
    let path = db_path(global)?;
    let origin = path.display().to_string();
    let text = std::fs::read_to_string(&path)
        .map_err(|e| error::input(anyhow::anyhow!("{origin}: cannot read the database: {e}")))?;
    let db = Database::from_json_str(&text, &origin).map_err(error::input)?;
    let embedder = load_embedder(global)?;
    let index = index::build_index(&db, &text, &origin, &embedder, stamp_dir().as_deref())
        .map_err(error::input)?;
    Ok(Retriever {
        embedder,
        db,
        db_origin: origin,
        index,
    })
}

impl Retriever {
    /// Embed a description and retrieve; the query must not be empty.
    pub fn query(&self, description: &str, top_k: usize) -> anyhow::Result<Retrieval> {
        if description.trim().is_empty() {
            return Err(error::input(anyhow::anyhow!("the query text is empty")));
        }
        let e = self
            .embedder
            .embed(description)
            .map_err(error::input)
            .context("embedding the query")?;
        retrieve::retrieve(&self.db, &self.index, &e.vector, top_k).map_err(error::input)
    }

    /// The retrieval JSON of spec/cli.md (`observed` added by the caller).
    pub fn json(&self, description: &str, r: &Retrieval) -> Value {
        let s = &self.db.scenarios[r.scenario];
        json!({
            "description": description,
            "scenario": { "id": s.id, "description": s.description, "features": s.features },
            "distance": r.distance,
            "params": r.params,
            "matches": r.matches.iter().map(|m| json!({
                "id": self.db.scenarios[m.index].id, "distance": m.distance
            })).collect::<Vec<_>>(),
        })
    }

    /// A few lines for a person.
    pub fn human(&self, description: &str, r: &Retrieval) -> String {
        let s = &self.db.scenarios[r.scenario];
        let p = &r.params;
        let others: Vec<String> = r
            .matches
            .iter()
            .map(|m| format!("{} ({:.4})", self.db.scenarios[m.index].id, m.distance))
            .collect();
        format!(
            "query:      {description}\n\
             nearest:    {} (squared L2 distance {:.4})\n            {}\n\
             params:     mass {:.2} kg, stiffness {:.2} N/m, damping {:.2} N·s/m, \
             force {:.2} N, separation {:.2} m\n\
             matches:    {}\n",
            s.id,
            r.distance,
            s.description,
            p.mass,
            p.stiffness,
            p.damping,
            p.force,
            p.separation,
            others.join(", ")
        )
    }
}
