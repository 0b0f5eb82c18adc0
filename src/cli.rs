//! The command line (docs/README.md): clap definitions of the global flags and the
//! subcommands. Each subcommand's own flags live beside its code in
//! `commands/<name>.rs`; this file only lists them. Parsing only: nothing here
//! reads files or talks to the network.

use clap::{Parser, Subcommand};
use std::path::PathBuf;

#[derive(Debug, Parser)]
#[command(
    name = "impedancegpt",
    version,
    about = "Fly a Crazyflie swarm around people and objects, adapting how it avoids each \
             obstacle to what the obstacle is (ImpedanceGPT: VLM + RAG + impedance control).",
    long_about = None,
    after_help = "Exit codes: 0 success; 1 the mission ran but failed its goal; 2 bad input or \
                  usage; 3 an external service (VLM server, radio) failed after retries; 130 \
                  a batch interrupted by Ctrl-C. File formats, every JSON printed and the exit \
                  codes in full: docs/ in the repository (docs/README.md)."
)]
pub struct Cli {
    #[command(flatten)]
    pub global: GlobalArgs,
    #[command(subcommand)]
    pub command: Command,
}

/// Flags every subcommand accepts.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct GlobalArgs {
    /// Print one JSON document on stdout (nothing else on stdout).
    #[arg(long, global = true)]
    pub json: bool,
    /// The retrieval database [default: ./scenarios.json, then the installed copy].
    #[arg(long, global = true, value_name = "PATH")]
    pub db: Option<PathBuf>,
    /// Directory holding the embedding model (model.safetensors, tokenizer.json,
    /// config.json) [default: $IMPEDANCEGPT_MODEL_DIR, then the cache `model fetch` fills].
    #[arg(long, global = true, value_name = "DIR")]
    pub model_dir: Option<PathBuf>,
    /// More log output on stderr (repeat for more).
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    pub verbose: u8,
    /// Only errors on stderr.
    #[arg(short, long, global = true)]
    pub quiet: bool,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Describe a query (text, scene), embed it, print the nearest scenario and
    /// its impedance parameters (a dry run of retrieval).
    Retrieve(crate::commands::retrieve::RetrieveArgs),
    /// Fly a scene in the simulator with retrieved (or given) parameters; write
    /// the trajectory, metrics and plots. Exit 1 if the goal is not reached or
    /// anything collided.
    Simulate(crate::commands::simulate::SimulateArgs),
    /// Fly the mission on real Crazyflies (--uri …, the first the leader), or
    /// rehearse it on the simulator in real time (--sim; --sim --fast as fast
    /// as possible). Ctrl-C lands every drone; a second Ctrl-C cuts the motors.
    /// Exit 1 if the mission aborted or missed the goal, 3 if a radio, a
    /// connection or a pre-flight check failed.
    Fly(crate::commands::fly::FlyArgs),
    /// The paper's four scenarios flown in the simulator with retrieval: a
    /// results table and the plots (the README's first command).
    Demo(crate::commands::demo::DemoArgs),
    /// Run many simulate/retrieve jobs from a batch file in parallel, with
    /// progress; JSON Lines out, one per job, in job order.
    Batch(crate::commands::batch::BatchArgs),
    /// Build or check the retrieval database (scenarios.json).
    #[command(subcommand)]
    Db(crate::commands::db::DbCommand),
    /// Print the MiniLM embedding of a text (debugging; --json for the vector).
    Embed(crate::commands::embed::EmbedArgs),
    /// Install the pinned embedding model (`model fetch`) or show where it is.
    #[command(subcommand)]
    Model(crate::commands::model::ModelCommand),
    /// Perception only: ask the VLM about an image and print the points, the
    /// obstacles in arena metres, the features and the description.
    Describe(crate::commands::describe::DescribeArgs),
    /// Check the quadrotor simulator against a reference trace (`sim validate`)
    /// or time the peer benchmark's manoeuvre (`sim bench`).
    #[command(subcommand)]
    Sim(crate::commands::sim::SimCommand),
}
