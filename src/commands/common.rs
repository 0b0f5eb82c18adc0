//! What several commands share: loading the embedder, the database and its
//! index with the right exit classes, the one retrieval path every command
//! calls (query → embed → nearest → [`Retrieved`]), and the human rendering
//! of a retrieval. Printing lives in the commands; these build values.

use crate::cli::GlobalArgs;
use crate::describe::{self, Observed};
use crate::error;
use crate::perception::{self, Perception};
use crate::rag::db::{self, Database};
use crate::rag::embed::Embedder;
use crate::rag::index;
use crate::rag::model;
use crate::rag::query::{self, QueryFeatures};
use crate::rag::report::Retrieved;
use crate::rag::retrieve::{self, Index};
use crate::scene::Scene;
use anyhow::Context;
use std::path::PathBuf;

/// Everything retrieval needs, loaded and validated once.
pub struct Retriever {
    pub embedder: Embedder,
    pub db: Database,
    pub db_origin: String,
    pub index: Index,
    /// The paper's plain nearest neighbour instead of hybrid retrieval.
    pub embedding_only: bool,
}

/// Where verified databases are stamped (see `rag::index`).
pub fn stamp_dir() -> Option<PathBuf> {
    dirs::cache_dir().map(|d| d.join("impedancegpt").join("verified-db"))
}

/// Find the database file: `--db`, else the default places.
/// The database committed with this build (the repository's
/// scenarios.json), used when no file is found: the binary works from any
/// directory.
pub const BUILTIN_DB: &str = include_str!("../../scenarios.json");
/// How reports and errors name the built-in database.
pub const BUILTIN_DB_ORIGIN: &str = "the built-in scenarios.json";

/// The database's text and how to name it: `--db`, else the first
/// scenarios.json of [`db::default_paths`], else the built-in copy (said on
/// stderr once, unless `--quiet`).
pub fn read_db(global: &GlobalArgs) -> anyhow::Result<(String, String)> {
    let path = match &global.db {
        Some(p) => Some(p.clone()),
        None => db::default_paths().into_iter().find(|p| p.is_file()),
    };
    let Some(path) = path else {
        // Once per process: a batch reads the database for every job.
        static SAID: std::sync::Once = std::sync::Once::new();
        if !global.quiet {
            SAID.call_once(|| {
                eprintln!("note: no scenarios.json here or installed; using {BUILTIN_DB_ORIGIN}")
            });
        }
        return Ok((BUILTIN_DB.to_string(), BUILTIN_DB_ORIGIN.to_string()));
    };
    let origin = path.display().to_string();
    if global.verbose > 0 {
        eprintln!("database: {origin}");
    }
    let text = std::fs::read_to_string(&path)
        .map_err(|e| error::input(anyhow::anyhow!("{origin}: cannot read the database: {e}")))?;
    Ok((text, origin))
}

pub fn load_embedder(global: &GlobalArgs) -> anyhow::Result<Embedder> {
    let files = model::resolve(global.model_dir.as_deref()).map_err(error::input)?;
    Embedder::load(&files)
        .map_err(error::input)
        .context("loading the embedding model")
}

/// Load the embedder, the database and its index.
pub fn load_retriever(global: &GlobalArgs) -> anyhow::Result<Retriever> {
    let (text, origin) = read_db(global)?;
    let db = Database::from_json_str(&text, &origin).map_err(error::input)?;
    let embedder = load_embedder(global)?;
    let index = index::build_index(&db, &text, &origin, &embedder, stamp_dir().as_deref())
        .map_err(error::input)?;
    Ok(Retriever {
        embedder,
        db,
        db_origin: origin,
        index,
        embedding_only: false,
    })
}

/// How many nearest scenarios a retrieval lists unless told otherwise.
pub const DEFAULT_TOP_K: usize = 3;

/// What is embedded, and what was seen to write it (none for a typed text).
#[derive(Debug, Clone, PartialEq)]
pub struct Query {
    pub description: String,
    pub observed: Option<Observed>,
}

impl Query {
    /// A text typed by the user: embedded as it is.
    pub fn text(text: impl Into<String>) -> Query {
        Query {
            description: text.into(),
            observed: None,
        }
    }

    /// A scene's ground truth: its canonical description and what it holds.
    pub fn of_scene(scene: &Scene) -> Query {
        let observed = Observed::of_scene(scene);
        Query {
            description: describe::description(&observed.features),
            observed: Some(observed),
        }
    }

    /// The features hybrid retrieval ranks by: those of what was seen,
    /// exactly, or else those its text states.
    pub fn features(&self) -> QueryFeatures {
        match &self.observed {
            Some(o) => QueryFeatures::exact(&o.features),
            None => query::parse(&self.description),
        }
    }

    /// What perception saw: its description and its obstacles.
    pub fn of_perception(p: &Perception) -> Query {
        Query {
            description: p.description.clone(),
            observed: Some(perception::observed(p)),
        }
    }
}

/// The scene a mission flies, and how it is known: from a scene's ground
/// truth, or perceived in an image (then retrieval reports what was seen).
#[derive(Debug, Clone, Copy)]
pub enum Seen<'a> {
    Scene(&'a Scene),
    Perceived(&'a Perception),
}

impl<'a> Seen<'a> {
    pub fn scene(self) -> &'a Scene {
        match self {
            Seen::Scene(s) => s,
            Seen::Perceived(p) => &p.scene,
        }
    }
}

impl Retriever {
    /// The one retrieval path: embed the query's description, find the
    /// nearest scenarios, re-rank them by the features the query states
    /// (read from its text, or exactly those of what was seen) unless
    /// `embedding_only`, and report them with what was seen. The
    /// description must not be empty.
    pub fn retrieve(&self, query: Query, top_k: usize) -> anyhow::Result<Retrieved> {
        let vector = self.embed_query(&query.description)?;
        self.rank(query, &vector, top_k)
    }

    /// [`Retriever::retrieve`] for many queries, in order, with the same
    /// results: the descriptions are embedded in batches of similar length,
    /// so each batch streams the model's weights from memory once instead
    /// of once per query.
    pub fn retrieve_many(
        &self,
        queries: Vec<Query>,
        top_k: usize,
    ) -> anyhow::Result<Vec<Retrieved>> {
        if queries.iter().any(|q| q.description.trim().is_empty()) {
            return Err(error::input(anyhow::anyhow!("the query text is empty")));
        }
        let texts: Vec<&str> = queries.iter().map(|q| q.description.as_str()).collect();
        let vectors = self
            .embedder
            .embed_many(&texts)
            .map_err(error::input)
            .context("embedding the queries")?;
        queries
            .into_iter()
            .zip(vectors)
            .map(|(q, e)| self.rank(q, &e.vector, top_k))
            .collect()
    }

    /// Rank the database for a query whose description embeds to `vector`.
    fn rank(&self, query: Query, vector: &[f32], top_k: usize) -> anyhow::Result<Retrieved> {
        if self.embedding_only {
            let r =
                retrieve::retrieve(&self.db, &self.index, vector, top_k).map_err(error::input)?;
            return Ok(Retrieved::new(
                &self.db,
                query.description,
                query.observed,
                &r,
            ));
        }
        let features = query.features();
        let (r, choice) =
            retrieve::retrieve_hybrid(&self.db, &self.index, vector, &features, top_k)
                .map_err(error::input)?;
        Ok(
            Retrieved::new(&self.db, query.description, query.observed, &r)
                .with_hybrid(features, &choice),
        )
    }

    /// Describe a scene from its ground truth and retrieve (what `simulate`,
    /// `demo`, `batch` and `fly --scene` do with `--params auto`).
    pub fn for_scene(&self, scene: &Scene) -> anyhow::Result<Retrieved> {
        self.retrieve(Query::of_scene(scene), DEFAULT_TOP_K)
    }

    /// Retrieve for what perception saw (`fly --image` with `--params auto`).
    pub fn for_perception(&self, p: &Perception) -> anyhow::Result<Retrieved> {
        self.retrieve(Query::of_perception(p), DEFAULT_TOP_K)
    }

    /// Either of the above.
    pub fn for_seen(&self, seen: Seen) -> anyhow::Result<Retrieved> {
        match seen {
            Seen::Scene(s) => self.for_scene(s),
            Seen::Perceived(p) => self.for_perception(p),
        }
    }

    /// Embed a description; it must not be empty.
    fn embed_query(&self, description: &str) -> anyhow::Result<Vec<f32>> {
        if description.trim().is_empty() {
            return Err(error::input(anyhow::anyhow!("the query text is empty")));
        }
        let e = self
            .embedder
            .embed(description)
            .map_err(error::input)
            .context("embedding the query")?;
        Ok(e.vector)
    }
}

/// A few lines for a person.
pub fn human(r: &Retrieved) -> String {
    let p = &r.params;
    let others: Vec<String> = r
        .matches
        .iter()
        .map(|m| format!("{} ({:.4})", m.id, m.distance))
        .collect();
    let mut out = format!(
        "query:      {}\n\
         chosen:     {} (squared L2 distance {:.4})\n            {}\n\
         params:     mass {:.2} kg, stiffness {:.2} N/m, damping {:.2} N·s/m, \
         force {:.2} N, separation {:.2} m\n\
         matches:    {}\n",
        r.description,
        r.scenario.id,
        r.distance,
        r.scenario.description,
        p.mass,
        p.stiffness,
        p.damping,
        p.force,
        p.separation,
        others.join(", ")
    );
    if let (Some(c), Some(why)) = (r.confidence, &r.reason) {
        out.push_str(&format!("confidence: {c:.2} ({why})\n"));
    }
    out
}
