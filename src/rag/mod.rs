//! Retrieval-augmented generation half of the pipeline: the MiniLM embedder
//! (`model` finds and verifies its files, `bert` is the encoder's forward
//! pass, `embed` tokenizes, runs it and pools), the
//! scenario database (`db`), the nearest-neighbour search with guardrails
//! (`retrieve`) and the typed result every command reports (`report`).

pub mod bert;
pub mod catalog;
pub mod db;
pub mod embed;
pub mod eval;
pub mod hybrid;
pub mod index;
pub mod model;
pub mod query;
pub mod report;
pub mod retrieve;
