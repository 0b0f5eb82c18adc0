//! Retrieval-augmented generation half of the pipeline: the MiniLM embedder
//! (`model` finds and verifies its files, `embed` runs it in candle), the
//! scenario database (`db`) and the nearest-neighbour search with guardrails
//! (`retrieve`).

pub mod catalog;
pub mod db;
pub mod embed;
pub mod index;
pub mod model;
pub mod retrieve;
