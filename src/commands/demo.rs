//! `demo`: the paper's four scenarios (bundled in the binary) flown in the
//! simulator with retrieval — describe, embed, retrieve, fly — with a results
//! table like the paper's and the plots of every flight in one folder.

use crate::cli::GlobalArgs;
use crate::commands::common::load_retriever;
use crate::commands::run_info::{Input, RunInfo};
use crate::commands::simulate::{flight_json, write_outputs};
use crate::error;
use crate::flight::{self, FlightConfig};
use crate::rag::report::RetrievalReport;
use crate::scene::Scene;
use rayon::prelude::*;
use serde_json::json;
use std::path::PathBuf;

/// The paper's four scenarios, as shipped in assets/scenes/.
pub const PAPER_SCENES: [(&str, &str); 4] = [
    (
        "scenario-1-static-hard",
        include_str!("../../assets/scenes/scenario-1-static-hard.json"),
    ),
    (
        "scenario-2-static-soft",
        include_str!("../../assets/scenes/scenario-2-static-soft.json"),
    ),
    (
        "scenario-3-dynamic-hard",
        include_str!("../../assets/scenes/scenario-3-dynamic-hard.json"),
    ),
    (
        "scenario-4-dynamic-soft",
        include_str!("../../assets/scenes/scenario-4-dynamic-soft.json"),
    ),
];

#[derive(Debug, clap::Args)]
pub struct DemoArgs {
    /// Folder for the plots and trajectories (one subfolder per scenario).
    #[arg(long, default_value = "out/demo", value_name = "DIR")]
    pub out: PathBuf,
    /// Fly these scene files instead of the paper's four.
    #[arg(long, value_name = "S.json")]
    pub scene: Vec<PathBuf>,
}

pub fn run(args: DemoArgs, global: &GlobalArgs) -> anyhow::Result<u8> {
    let scenes: Vec<Scene> = if args.scene.is_empty() {
        PAPER_SCENES
            .iter()
            .map(|(name, text)| Scene::from_json_str(text, name).map_err(error::input))
            .collect::<Result<_, _>>()?
    } else {
        args.scene
            .iter()
            .map(|p| Scene::load(p).map_err(error::input))
            .collect::<Result<_, _>>()?
    };
    let inputs: Vec<Option<Input>> = if args.scene.is_empty() {
        PAPER_SCENES
            .iter()
            .map(|(name, text)| Some(Input::text(name, text)))
            .collect()
    } else {
        args.scene.iter().map(|p| Input::file(p)).collect()
    };
    let retriever = load_retriever(global)?;
    let mut rows: Vec<Row> = Vec::new();
    for scene in &scenes {
        let retrieved = retriever.for_scene(scene)?;
        if !global.quiet && !global.json {
            eprintln!(
                "{}: retrieved {} (distance {:.4})",
                scene.name, retrieved.scenario.id, retrieved.distance
            );
        }
        rows.push((scene, retrieved.into()));
    }
    if !global.quiet && !global.json {
        eprintln!("flying {} missions in the simulator…", rows.len());
    }
    let cfg = FlightConfig::default();
    let flights: Vec<_> = rows
        .par_iter()
        .map(|(scene, r)| flight::fly(scene, r.params(), &cfg))
        .collect::<Result<_, _>>()
        .map_err(error::input)?;
    let db = Input::db(global);
    let mut results = Vec::new();
    let mut all_ok = true;
    for (((scene, retrieval), f), input) in rows.iter().zip(&flights).zip(inputs) {
        let outputs = write_outputs(&args.out.join(&scene.name), scene, f, false)?;
        all_ok &= f.succeeded();
        let run = RunInfo::of_flight(
            db.as_ref(),
            input,
            retrieval,
            cfg.seed,
            Some(cfg.sim.physics),
            scene.swarm.followers,
        );
        results.push(flight_json(scene, retrieval, f, &outputs, &run));
    }
    if global.json {
        println!(
            "{}",
            json!({ "out": args.out, "all_succeeded": all_ok, "missions": results })
        );
    } else {
        print!("{}", table(&rows, &flights));
        println!("plots and trajectories: {}/", args.out.display());
    }
    Ok(if all_ok { 0 } else { 1 })
}

/// A scene and the parameters retrieved for it.
type Row<'a> = (&'a Scene, RetrievalReport);

fn table(rows: &[Row], flights: &[flight::Flight]) -> String {
    let mut s = String::new();
    s.push_str(&format!(
        "\n{:<25} {:<18} {:>5} {:>5} {:>6} {:>7} {:>7} {:>7} {:>7} {:>6} {:>5}  {}\n",
        "scenario",
        "retrieved",
        "k",
        "m",
        "c (m)",
        "vL m/s",
        "vF m/s",
        "hard m",
        "soft m",
        "goal s",
        "coll",
        "result"
    ));
    let opt = |v: Option<f64>| v.map_or("—".to_string(), |x| format!("{x:.2}"));
    for ((scene, r), f) in rows.iter().zip(flights) {
        let m = &f.metrics;
        let p = r.params();
        s.push_str(&format!(
            "{:<25} {:<18} {:>5.2} {:>5.2} {:>6.2} {:>7.2} {:>7.2} {:>7} {:>7} {:>6} {:>5}  {}\n",
            scene.name,
            r.scenario().map_or("?", |s| s.id.as_str()),
            p.stiffness,
            p.mass,
            p.separation,
            m.max_speed_leader_mps,
            m.max_speed_followers_mps,
            opt(m.min_clearance_hard_m),
            opt(m.min_clearance_soft_m),
            m.time_to_goal_s.map_or("—".into(), |t| format!("{t:.1}")),
            m.collisions,
            f.failure.as_deref().unwrap_or("ok"),
        ));
    }
    s.push_str(
        "\nvL/vF: peak horizontal speed of the leader / of any follower, from the raw \
         simulated velocities (no smoothing).\nhard/soft: smallest distance from a drone's centre to \
         an obstacle's surface (gate posts count as hard).\n",
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::commands::simulate::tests::{retrieved, short_flight};

    /// Each row of the results table names the retrieved scenario.
    #[test]
    fn the_table_shows_the_retrieved_scenario_id() {
        let (scene, f) = short_flight();
        let rows: Vec<Row> = vec![(&scene, retrieved(&scene, "hard-b1-a0"))];
        let t = table(&rows, std::slice::from_ref(&f));
        let row = t
            .lines()
            .find(|l| l.starts_with("short-room"))
            .unwrap_or_else(|| panic!("no row for the scene: {t}"));
        let cells: Vec<&str> = row.split_whitespace().collect();
        assert_eq!(cells[1], "hard-b1-a0", "{row}");
        assert_eq!(cells[2], "8.50", "stiffness: {row}");
    }
}
