//! What a result records about the run that made it, so that it can be run
//! again exactly: the tool's version, the command line, the SHA-256 of the
//! scene file and of the scenarios.json used, the parameters flown, the
//! seed, the physics mode and the swarm size. No clock and no host: the
//! same inputs give the same record (and `simulate` the same bytes).

use crate::cli::GlobalArgs;
use crate::commands::common::read_db;
use crate::params::ImpedanceParams;
use crate::rag::report::{Given, RetrievalReport};
use crate::sim::Physics;
use serde::Serialize;
use sha2::{Digest, Sha256};
use std::path::Path;

/// The tool and its version, as every record names it.
pub const TOOL: &str = concat!("impedancegpt ", env!("CARGO_PKG_VERSION"));

/// An input file and the SHA-256 of its bytes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Input {
    /// As the user named it (a path, or "the built-in scenarios.json").
    pub path: String,
    pub sha256: String,
}

/// The `run` object of `simulate`, `fly` and a batch's simulate results.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunInfo {
    pub tool: &'static str,
    /// The arguments as given (the program's own name first).
    pub command_line: Vec<String>,
    pub scene: Option<Input>,
    /// The database the parameters came from (null for a parameter file).
    pub db: Option<Input>,
    pub params: ImpedanceParams,
    pub seed: u64,
    /// The simulator's physics mode (null for real drones).
    pub physics: Option<&'static str>,
    pub followers: u32,
}

impl Input {
    /// The database the command reads (`--db`, ./scenarios.json, the
    /// installed or the built-in copy), hashed; None if it cannot be read.
    /// Read once per command: a batch's jobs share it.
    pub fn db(global: &GlobalArgs) -> Option<Input> {
        read_db(global).ok().map(|(text, origin)| Input {
            path: origin,
            sha256: sha256_hex(text.as_bytes()),
        })
    }

    /// A file, hashed as it is on disk now (None if it cannot be read).
    pub fn file(path: &Path) -> Option<Input> {
        let bytes = std::fs::read(path).ok()?;
        Some(Input {
            path: path.display().to_string(),
            sha256: sha256_hex(&bytes),
        })
    }

    /// Text built into the binary (the paper's scenes), under its name.
    pub fn text(name: &str, text: &str) -> Input {
        Input {
            path: name.to_string(),
            sha256: sha256_hex(text.as_bytes()),
        }
    }
}

/// SHA-256 of some bytes, in hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    hex::encode(Sha256::digest(bytes))
}

impl RunInfo {
    /// The record of a flight of `scene` (the scene file, or the image it
    /// was perceived from) with the parameters `chosen`; the database `db`
    /// (see [`Input::db`]) is named when the parameters came from it.
    pub fn of_flight(
        db: Option<&Input>,
        scene: Option<Input>,
        chosen: &RetrievalReport,
        seed: u64,
        physics: Option<Physics>,
        followers: u32,
    ) -> RunInfo {
        let db = match chosen {
            RetrievalReport::Given(Given::File { .. }) => None,
            _ => db.cloned(),
        };
        RunInfo {
            tool: TOOL,
            command_line: std::env::args().collect(),
            scene,
            db,
            params: chosen.params(),
            seed,
            physics: physics.map(Physics::name),
            followers,
        }
    }
}
