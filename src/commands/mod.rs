//! One file per subcommand: each turns parsed flags into calls on the core,
//! prints human text or JSON, and returns the process exit code (0, or 1 when a
//! mission ran but failed). Errors carry their class (see `error`).

pub mod batch;
pub mod batch_out;
pub mod common;
pub mod db;
pub mod db_eval;
pub mod demo;
pub mod describe;
pub mod embed;
pub mod fly;
pub mod fly_feed;
pub mod model;
pub mod retrieve;
pub mod run_info;
pub mod sim;
pub mod simulate;

use crate::cli::{Cli, Command};

/// Run a parsed command line; Ok(exit code) or an error whose class gives it.
pub fn run(cli: Cli) -> anyhow::Result<u8> {
    let Cli { global, command } = cli;
    match command {
        Command::Retrieve(args) => retrieve::run(args, &global),
        Command::Db(cmd) => db::run(cmd, &global),
        Command::Batch(args) => batch::run(args, &global),
        Command::Demo(args) => demo::run(args, &global),
        Command::Simulate(args) => simulate::run(args, &global),
        Command::Fly(args) => fly::run(args, &global),
        Command::Embed(args) => embed::run(args, &global),
        Command::Model(cmd) => model::run(cmd, &global),
        Command::Describe(args) => describe::run(args, &global),
        Command::Sim(cmd) => sim::run(cmd, &global),
    }
}
