//! impedancegpt: fly a Crazyflie swarm around people and objects with impedance
//! parameters retrieved by a VLM-RAG pipeline (ImpedanceGPT, IROS 2025).
//!
//! The library holds the logic; `main.rs` is glue. Pure core: `params`,
//! `scene` (after parsing), `describe`, `rag::retrieve`, `geometry`, `control`,
//! `sim`, `mission`. I/O at the edges: `perception` (HTTP), `rag::embed` (model
//! files), `fleet` (radio), `report` (files), `commands` (the CLI).

pub mod cli;
pub mod commands;
pub mod control;
pub mod dbtune;
pub mod describe;
pub mod error;
pub mod fleet;
pub mod flight;
pub mod fuzzing;
pub mod geometry;
pub mod mission;
pub mod params;
pub mod perception;
pub mod rag;
pub mod report;
pub mod scene;
pub mod scenegen;
pub mod setpoint;
pub mod sim;
