//! Turning a loaded database into a search index: use its embedding cache
//! when that cache is known to match the model, compute what is missing, and
//! reject a stale cache (docs/scenarios.md: a cached embedding must match the
//! embedder's output for its description to 1e-4). Re-embedding 40
//! descriptions on every start would cost more than the whole query, so a
//! database file that passed the full check once is recorded by content hash
//! in a stamp directory and trusted afterwards; any edit changes the hash.

use crate::rag::db::{Database, DbError};
use crate::rag::embed::Embedder;
use crate::rag::model::MODEL_SHA256;
use crate::rag::retrieve::Index;
use sha2::{Digest, Sha256};
use std::path::Path;

/// Largest allowed difference between a cached and a fresh embedding component.
pub const STALE_TOLERANCE: f32 = 1e-4;

/// The stamp name of a database's content.
pub fn content_digest(db_text: &str) -> String {
    hex::encode(Sha256::digest(db_text.as_bytes()))
}

/// Build the index for `db` (read from `origin` with text `db_text`).
/// `stamp_dir`: where verified databases are recorded (None: always check).
pub fn build_index(
    db: &Database,
    db_text: &str,
    origin: &str,
    embedder: &Embedder,
    stamp_dir: Option<&Path>,
) -> Result<Index, DbError> {
    let invalid = |field: String, message: String| DbError::Invalid {
        path: origin.to_string(),
        field,
        message,
    };
    let cached = db.scenarios.iter().all(|s| s.embedding.is_some());
    if cached && db.embedding.model_sha256 != MODEL_SHA256 {
        return Err(invalid(
            "embedding.model_sha256".into(),
            format!(
                "the cached embeddings were made with model {} but the model is {MODEL_SHA256}; \
                 the cache is stale (rebuild it with `impedancegpt db build`)",
                db.embedding.model_sha256
            ),
        ));
    }
    let stamp = stamp_dir.map(|d| d.join(content_digest(db_text)));
    if cached && stamp.as_ref().is_some_and(|s| s.exists()) {
        return Ok(Index::from_rows(
            db.scenarios.iter().filter_map(|s| s.embedding.as_deref()),
        ));
    }
    let texts: Vec<&str> = db
        .scenarios
        .iter()
        .map(|s| s.description.as_str())
        .collect();
    let fresh = embedder.embed_many(&texts).map_err(|e| {
        invalid(
            "scenarios[].description".into(),
            format!("cannot embed the descriptions: {e}"),
        )
    })?;
    for (i, (s, f)) in db.scenarios.iter().zip(&fresh).enumerate() {
        if let Some(c) = &s.embedding {
            let worst = c
                .iter()
                .zip(&f.vector)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0f32, f32::max);
            if worst > STALE_TOLERANCE {
                return Err(invalid(
                    format!("scenarios[{i}] ({}).embedding", s.id),
                    format!(
                        "stale: differs from the model's embedding of the description by {worst:.2e} \
                         (> {STALE_TOLERANCE:.0e}); rebuild the cache with `impedancegpt db build`"
                    ),
                ));
            }
        }
    }
    if cached {
        if let Some(stamp) = stamp {
            // Best effort: a read-only cache only costs the check next time.
            if let Some(dir) = stamp.parent() {
                let _ = std::fs::create_dir_all(dir);
            }
            let _ = std::fs::write(&stamp, origin.as_bytes());
        }
    }
    Ok(Index::from_rows(fresh.iter().map(|e| e.vector.as_slice())))
}
