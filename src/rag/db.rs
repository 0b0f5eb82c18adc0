//! scenarios.json, the retrieval database (docs/scenarios.md): its types, and
//! validation on load — version, unique well-formed ids, finite numbers,
//! parameters inside the safe range of each scenario's kind, embedding cache
//! of the right size. The check of the cache against the model's output lives
//! in `rag::index` (it needs the embedder). Reading the file is the only I/O.

use crate::describe::Features;
use crate::params::ImpedanceParams;
use crate::rag::embed::EMBEDDING_DIM;
use serde::{Deserialize, Serialize};
use std::collections::HashSet;
use std::path::Path;

/// Where to look for the database when `--db` is not given, in order: the
/// working directory, the user's data directory (an installed copy), and the
/// directory of the executable.
pub fn default_paths() -> Vec<std::path::PathBuf> {
    let mut out = vec![std::path::PathBuf::from("scenarios.json")];
    if let Some(d) = dirs::data_dir() {
        out.push(d.join("impedancegpt").join("scenarios.json"));
    }
    if let Some(dir) = std::env::current_exe()
        .ok()
        .and_then(|e| e.parent().map(Path::to_path_buf))
    {
        out.push(dir.join("scenarios.json"));
    }
    out
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Database {
    pub version: u32,
    pub embedding: EmbeddingInfo,
    pub scenarios: Vec<Scenario>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EmbeddingInfo {
    pub model: String,
    pub dim: usize,
    pub model_sha256: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    pub id: String,
    pub description: String,
    pub features: Features,
    pub params: ImpedanceParams,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scene: Option<String>,
    pub provenance: Provenance,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub embedding: Option<Vec<f32>>,
}

/// How a scenario's parameters were obtained.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Provenance {
    /// `provisional` (inside Table 1, not yet tuned) or the search method used.
    pub method: String,
    /// Follower counts simulated.
    #[serde(default)]
    pub followers: Vec<u32>,
    /// The flights' seeds (start jitter, when walking people set off).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub seeds: Vec<u64>,
    /// Objective score of the chosen parameters (None when not simulated).
    #[serde(default)]
    pub score: Option<f64>,
    /// The metrics that justified them.
    #[serde(default)]
    pub metrics: serde_json::Map<String, serde_json::Value>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

#[derive(Debug, thiserror::Error)]
pub enum DbError {
    #[error("{path}: cannot read the database")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: not a valid scenarios.json")]
    Json {
        path: String,
        #[source]
        source: serde_json::Error,
    },
    #[error("{path}: {field}: {message}")]
    Invalid {
        path: String,
        field: String,
        message: String,
    },
}

impl Database {
    /// Read and validate a database file.
    pub fn load(path: &Path) -> Result<Database, DbError> {
        let shown = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| DbError::Io {
            path: shown.clone(),
            source,
        })?;
        Database::from_json_str(&text, &shown)
    }

    /// Parse and validate; `origin` names the source in errors.
    pub fn from_json_str(text: &str, origin: &str) -> Result<Database, DbError> {
        let db: Database = serde_json::from_str(text).map_err(|source| DbError::Json {
            path: origin.to_string(),
            source,
        })?;
        db.validate().map_err(|(field, message)| DbError::Invalid {
            path: origin.to_string(),
            field,
            message,
        })?;
        Ok(db)
    }

    /// Structural rules; the error is (field, message).
    pub fn validate(&self) -> Result<(), (String, String)> {
        if self.version != 1 {
            return Err((
                "version".into(),
                format!("must be 1, found {}", self.version),
            ));
        }
        if self.embedding.dim != EMBEDDING_DIM {
            return Err((
                "embedding.dim".into(),
                format!("must be {EMBEDDING_DIM}, found {}", self.embedding.dim),
            ));
        }
        if self.scenarios.is_empty() {
            return Err(("scenarios".into(), "the database holds no scenario".into()));
        }
        let mut ids = HashSet::new();
        for (i, s) in self.scenarios.iter().enumerate() {
            let field = |name: &str| format!("scenarios[{i}] ({}).{name}", s.id);
            let id_ok = !s.id.is_empty()
                && s.id
                    .bytes()
                    .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'-');
            if !id_ok {
                return Err((field("id"), "must match [a-z0-9-]+".into()));
            }
            if !ids.insert(s.id.as_str()) {
                return Err((field("id"), "duplicate id".into()));
            }
            if s.description.trim().is_empty() {
                return Err((field("description"), "must not be empty".into()));
            }
            let Some(kind) = s.features.kind else {
                return Err((field("features.kind"), "must be hard, soft or mixed".into()));
            };
            if let Err(e) = s.params.check(kind.range_kind()) {
                return Err((field(&format!("params.{}", e.field)), e.to_string()));
            }
            if let Some(score) = s.provenance.score {
                if !score.is_finite() {
                    return Err((field("provenance.score"), "must be finite".into()));
                }
            }
            if let Some(e) = &s.embedding {
                if e.len() != EMBEDDING_DIM {
                    return Err((
                        field("embedding"),
                        format!("must hold {EMBEDDING_DIM} numbers, found {}", e.len()),
                    ));
                }
                if let Some(j) = e.iter().position(|v| !v.is_finite()) {
                    return Err((field(&format!("embedding[{j}]")), "must be finite".into()));
                }
            }
        }
        Ok(())
    }

    pub fn find(&self, id: &str) -> Option<&Scenario> {
        self.scenarios.iter().find(|s| s.id == id)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> String {
        r#"{ "version": 1,
          "embedding": { "model": "m", "dim": 384, "model_sha256": "x" },
          "scenarios": [ {
            "id": "hard-b1", "description": "d",
            "features": { "kind": "hard", "before_gate": 1, "after_gate": 0,
                          "spacing_before": null, "spacing_after": null, "moving": false },
            "params": { "mass": 1.2, "stiffness": 8.5, "damping": 4.0, "force": 0.55, "separation": 0.35 },
            "provenance": { "method": "provisional" } } ] }"#
            .to_string()
    }

    fn field_of(text: &str) -> String {
        match Database::from_json_str(text, "db.json").unwrap_err() {
            DbError::Invalid { field, .. } => field,
            e => format!("{:#}", anyhow::Error::from(e)),
        }
    }

    #[test]
    fn accepts_sample_and_names_bad_fields() {
        assert!(Database::from_json_str(&sample(), "db.json").is_ok());
        assert_eq!(
            field_of(&sample().replace("\"mass\": 1.2", "\"mass\": 5.0")),
            "scenarios[0] (hard-b1).params.mass"
        );
        assert_eq!(
            field_of(&sample().replace("\"hard-b1\"", "\"Hard_1\"")),
            "scenarios[0] (Hard_1).id"
        );
        assert_eq!(
            field_of(&sample().replace("\"version\": 1", "\"version\": 3")),
            "version"
        );
        assert!(
            field_of(&sample().replace("\"mass\": 1.2", "\"mass\": NaN")).contains("not a valid")
        );
        assert!(field_of(&sample().replace("\"id\"", "\"idx\"")).contains("unknown field"));
        let two = sample().replace("} ] }", "}, { \"id\": \"hard-b1\", \"description\": \"e\", \"features\": { \"kind\": \"soft\", \"before_gate\": 1, \"after_gate\": 0, \"spacing_before\": null, \"spacing_after\": null, \"moving\": false }, \"params\": { \"mass\": 5, \"stiffness\": 0.5, \"damping\": 1.5, \"force\": 0.3, \"separation\": 0.7 }, \"provenance\": { \"method\": \"provisional\" } } ] }");
        assert_eq!(field_of(&two), "scenarios[1] (hard-b1).id");
        let emb = sample().replace(
            "\"provenance\"",
            "\"embedding\": [0.1, 0.2], \"provenance\"",
        );
        assert_eq!(field_of(&emb), "scenarios[0] (hard-b1).embedding");
    }
}
