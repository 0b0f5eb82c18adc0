//! `simulate`: fly one scene in the simulator with retrieved (`auto`), given
//! (a JSON file) or named (a scenario id) parameters; write the trajectory
//! CSV and the plots; print the metrics (the JSON of docs/json.md). Exit 1 when
//! the goal is not reached or anything collided.

use crate::cli::GlobalArgs;
use crate::commands::common::{load_retriever, read_db, Retriever, Seen};
use crate::commands::run_info::{Input, RunInfo};
use crate::error;
use crate::flight::{self, FlightConfig};
use crate::params::ImpedanceParams;
use crate::rag::db::Database;
use crate::rag::report::{Given, RetrievalReport};
use crate::report;
use crate::scene::Scene;
use crate::sim::Physics;
use anyhow::Context;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

#[derive(Debug, clap::Args)]
pub struct SimulateArgs {
    /// The scene file to fly (docs/scene.md).
    #[arg(long, value_name = "S.json")]
    pub scene: PathBuf,
    /// Impedance parameters: `auto` (describe the scene and retrieve), a JSON
    /// file ({"mass":…, "stiffness":…, "damping":…, "force":…, "separation":…}),
    /// or a scenario id of the database.
    #[arg(long, default_value = "auto", value_name = "auto|FILE|ID")]
    pub params: String,
    /// Folder for trajectory.csv, trajectory.svg/.png and speed.svg/.png
    /// [default: out/<scene name>].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Jitter the drones' start positions by up to 2 cm, reproducibly (0: none).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Override the scene's number of followers.
    #[arg(long)]
    pub followers: Option<u32>,
    /// Physics mode of the quadrotor model.
    #[arg(long, value_enum, default_value = "pyb")]
    pub physics: PhysicsArg,
    /// Write only the trajectory CSV, no plots.
    #[arg(long)]
    pub no_plots: bool,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum PhysicsArg {
    Pyb,
    Dyn,
}

/// Resolve `--params` for `scene` (in simulation: the other kind's safe
/// box is allowed, with a warning).
pub fn choose_params(
    spec: &str,
    scene: &Scene,
    global: &GlobalArgs,
) -> anyhow::Result<RetrievalReport> {
    choose_params_with(
        spec,
        Seen::Scene(scene),
        global,
        None,
        Guardrail::SimulationOnly,
    )
}

/// How strictly given parameters must fit the scene's kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Guardrail {
    /// Only the safe box of the scene's kind (real drones).
    Strict,
    /// Also the other kind's box, with a warning (to compare in simulation).
    SimulationOnly,
}

/// As [`choose_params`], for a scene however it is known (`auto` retrieves
/// for what was seen), reusing a loaded retriever for `auto`.
pub fn choose_params_with(
    spec: &str,
    seen: Seen,
    global: &GlobalArgs,
    loaded: Option<&Retriever>,
    guardrail: Guardrail,
) -> anyhow::Result<RetrievalReport> {
    let range_kind = seen
        .scene()
        .kind()
        .map(|k| k.range_kind())
        .unwrap_or(crate::params::ObstacleKind::Soft);
    if spec == "auto" {
        let retrieved = match loaded {
            Some(r) => r.for_seen(seen)?,
            None => load_retriever(global)?.for_seen(seen)?,
        };
        return Ok(retrieved.into());
    }
    let path = Path::new(spec);
    if path.is_file() {
        let text = std::fs::read_to_string(path)
            .map_err(|e| error::input(anyhow::anyhow!("{spec}: cannot read: {e}")))?;
        let params: ImpedanceParams = serde_json::from_str(&text)
            .map_err(|e| error::input(anyhow::anyhow!("{spec}: not a parameter file: {e}")))?;
        check_for_scene(&params, range_kind, spec, guardrail)?;
        return Ok(Given::File {
            file: spec.to_string(),
            params,
        }
        .into());
    }
    let (text, origin) = read_db(global)?;
    let db = Database::from_json_str(&text, &origin).map_err(error::input)?;
    let Some(s) = db.find(spec) else {
        return Err(error::input(anyhow::anyhow!(
            "--params: {spec:?} is neither `auto`, a file, nor a scenario id of {origin}"
        )));
    };
    check_for_scene(
        &s.params,
        range_kind,
        &format!("scenario {spec}"),
        guardrail,
    )?;
    Ok(Given::scenario(s).into())
}

/// The guardrail for given parameters: inside the safe range of the scene's
/// kind, or — in simulation only, with a warning — inside the other kind's
/// range (to compare hard and soft parameters on one layout). Anything outside
/// both boxes is refused.
fn check_for_scene(
    params: &ImpedanceParams,
    scene_kind: crate::params::ObstacleKind,
    origin: &str,
    guardrail: Guardrail,
) -> anyhow::Result<()> {
    use crate::params::ObstacleKind;
    let Err(e) = params.check(scene_kind) else {
        return Ok(());
    };
    if guardrail == Guardrail::Strict {
        return Err(error::input(anyhow::anyhow!(
            "{origin}: {e} (real drones fly only parameters inside the safe range of the \
             scene's kind)"
        )));
    }
    let other = match scene_kind {
        ObstacleKind::Hard => ObstacleKind::Soft,
        ObstacleKind::Soft => ObstacleKind::Hard,
    };
    if params.check(other).is_ok() {
        eprintln!(
            "warning: {origin}: {other} parameters for a scene whose obstacles call for {scene_kind} \
             ones ({e}); allowed in simulation only"
        );
        return Ok(());
    }
    Err(error::input(anyhow::anyhow!("{origin}: {e}")))
}

/// Paths of the files a flight writes.
pub struct Outputs {
    pub trajectory: PathBuf,
    pub plot: Option<PathBuf>,
    pub plot_png: Option<PathBuf>,
    pub speed_plot: Option<PathBuf>,
    pub speed_plot_png: Option<PathBuf>,
}

/// Write the CSV and (unless `no_plots`) the plots of a flight into `dir`.
pub fn write_outputs(
    dir: &Path,
    scene: &Scene,
    f: &flight::Flight,
    no_plots: bool,
) -> anyhow::Result<Outputs> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let traj = &f.outcome.trajectory;
    let csv = dir.join("trajectory.csv");
    report::write_csv(&csv, traj).with_context(|| format!("writing {}", csv.display()))?;
    if no_plots {
        return Ok(Outputs {
            trajectory: csv,
            plot: None,
            plot_png: None,
            speed_plot: None,
            speed_plot_png: None,
        });
    }
    let (svg, png) = (dir.join("trajectory.svg"), dir.join("trajectory.png"));
    let (ssvg, spng) = (dir.join("speed.svg"), dir.join("speed.png"));
    let status = if f.succeeded() {
        "goal reached"
    } else {
        "FAILED"
    };
    report::plot_top_down(
        scene,
        traj,
        &format!("{} — {status}", scene.name),
        &svg,
        &png,
    )
    .with_context(|| format!("plotting {}", svg.display()))?;
    report::plot_speeds(
        traj,
        &format!("{}: speed of each drone", scene.name),
        &ssvg,
        &spng,
    )
    .with_context(|| format!("plotting {}", ssvg.display()))?;
    Ok(Outputs {
        trajectory: csv,
        plot: Some(svg),
        plot_png: Some(png),
        speed_plot: Some(ssvg),
        speed_plot_png: Some(spng),
    })
}

/// The simulate JSON of docs/json.md.
pub fn flight_json(
    scene: &Scene,
    retrieval: &RetrievalReport,
    f: &flight::Flight,
    out: &Outputs,
    run: &RunInfo,
) -> Value {
    let mut v = report::metrics_json(&f.metrics);
    if let Some(map) = v.as_object_mut() {
        map.insert("scene".into(), json!(scene.name));
        map.insert("retrieval".into(), json!(retrieval));
        map.insert("failure".into(), json!(f.failure));
        map.insert(
            "outputs".into(),
            json!({ "trajectory": out.trajectory, "plot": out.plot, "plot_png": out.plot_png,
                    "speed_plot": out.speed_plot, "speed_plot_png": out.speed_plot_png }),
        );
        map.insert("run".into(), json!(run));
    }
    // Put `scene` and `retrieval` first, as in the spec.
    let mut ordered = serde_json::Map::new();
    if let Value::Object(mut m) = v {
        for k in ["scene", "retrieval"] {
            if let Some(x) = m.shift_remove(k) {
                ordered.insert(k.into(), x);
            }
        }
        ordered.extend(m);
    }
    Value::Object(ordered)
}

pub fn run(args: SimulateArgs, global: &GlobalArgs) -> anyhow::Result<u8> {
    let mut scene = Scene::load(&args.scene).map_err(error::input)?;
    if let Some(n) = args.followers {
        scene.swarm.followers = n;
        scene
            .validate()
            .map_err(|(f, m)| error::input(anyhow::anyhow!("--followers: {f}: {m}")))?;
    }
    let chosen = choose_params(&args.params, &scene, global)?;
    let mut cfg = FlightConfig {
        seed: args.seed,
        ..FlightConfig::default()
    };
    cfg.sim.physics = match args.physics {
        PhysicsArg::Pyb => Physics::Pyb,
        PhysicsArg::Dyn => Physics::Dyn,
    };
    let run = RunInfo::of_flight(
        Input::db(global).as_ref(),
        Input::file(&args.scene),
        &chosen,
        args.seed,
        Some(cfg.sim.physics),
        scene.swarm.followers,
    );
    let f = flight::fly(&scene, chosen.params(), &cfg).map_err(error::input)?;
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&scene.name));
    let outputs = write_outputs(&dir, &scene, &f, args.no_plots)?;
    if global.json {
        println!("{}", flight_json(&scene, &chosen, &f, &outputs, &run));
    } else {
        print!("{}", human(&scene, &chosen, &f, &outputs));
    }
    Ok(if f.succeeded() { 0 } else { 1 })
}

fn opt_m(v: Option<f64>) -> String {
    v.map_or("—".into(), |x| format!("{x:.2} m"))
}

/// The result for a person (`simulate`, and the start of `fly`'s).
pub(crate) fn human(
    scene: &Scene,
    c: &RetrievalReport,
    f: &flight::Flight,
    out: &Outputs,
) -> String {
    let m = &f.metrics;
    let p = c.params();
    let source = c
        .scenario()
        .map(|s| format!("scenario {}", s.id))
        .unwrap_or_else(|| "file".into());
    let mut s = format!(
        "scene:        {} ({} followers)\n\
         params:       {source}: m {:.2} kg, k {:.2} N/m, d {:.2} N·s/m, F {:.2} N, c {:.2} m\n\
         result:       {}\n\
         time to goal: {}\n\
         collisions:   {}\n\
         clearance:    hard {}, soft {}, drones {}\n\
         peak speed:   leader {:.2} m/s, followers {:.2} m/s\n\
         deflection:   mean {:.3} m\n\
         formation:    {}\n\
         trajectory:   {}\n",
        scene.name,
        scene.swarm.followers,
        p.mass,
        p.stiffness,
        p.damping,
        p.force,
        p.separation,
        f.failure.as_deref().unwrap_or("goal reached, no collision"),
        m.time_to_goal_s.map_or("—".into(), |t| format!("{t:.1} s")),
        m.collisions,
        opt_m(m.min_clearance_hard_m),
        opt_m(m.min_clearance_soft_m),
        opt_m(m.min_drone_distance_m),
        m.max_speed_leader_mps,
        m.max_speed_followers_mps,
        m.mean_deflection_m,
        m.formation.map_or("—".into(), |fm| format!(
            "slot error rms {:.2} m, max {:.2} m, at landing {:.2} m; settled in {}",
            fm.rms_error_m,
            fm.max_error_m,
            fm.final_error_m,
            m.settle_time_s.map_or("—".into(), |t| format!("{t:.1} s"))
        )),
        out.trajectory.display(),
    );
    if let (Some(a), Some(b)) = (&out.plot_png, &out.speed_plot_png) {
        s.push_str(&format!(
            "plots:        {} , {}\n",
            a.display(),
            b.display()
        ));
    }
    s
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::describe::{self, Observed};
    use crate::params::EXAMPLE_HARD;
    use crate::rag::report::{MatchRef, Retrieved, ScenarioRef};

    /// A short flight: a 2.6 m room crossing past one stand, two followers.
    pub(crate) fn short_flight() -> (Scene, flight::Flight) {
        let scene = Scene::from_json_str(
            r#"{ "version": 1, "name": "short-room",
              "arena": { "min": [-2.0, -1.5], "max": [2.0, 1.5], "ceiling": 2.5 },
              "start": [-1.3, 0.0], "goal": [1.3, 0.0], "swarm": { "followers": 2 },
              "obstacles": [ { "kind": "hard", "label": "stand", "pos": [0.0, 1.0], "radius": 0.15 } ] }"#,
            "short-room",
        )
        .unwrap();
        let f = flight::fly(&scene, EXAMPLE_HARD, &FlightConfig::default()).unwrap();
        (scene, f)
    }

    /// What `auto` reports for `scene`, as if `id` were its nearest scenario.
    pub(crate) fn retrieved(scene: &Scene, id: &str) -> RetrievalReport {
        let observed = Observed::of_scene(scene);
        Retrieved {
            description: describe::description(&observed.features),
            scenario: ScenarioRef {
                id: id.into(),
                description: describe::description(&observed.features),
                features: observed.features,
            },
            observed: Some(observed),
            distance: 0.0,
            params: EXAMPLE_HARD,
            matches: vec![MatchRef {
                id: id.into(),
                distance: 0.0,
            }],
            query_features: None,
            confidence: None,
            reason: None,
        }
        .into()
    }

    fn outputs() -> Outputs {
        Outputs {
            trajectory: PathBuf::from("out/t/trajectory.csv"),
            plot: None,
            plot_png: None,
            speed_plot: None,
            speed_plot_png: None,
        }
    }

    /// The human output names where the parameters came from: the retrieved
    /// or named scenario's id, or `file`.
    #[test]
    fn human_output_names_the_scenario() {
        let (scene, f) = short_flight();
        let auto = retrieved(&scene, "hard-b1-a0");
        let text = human(&scene, &auto, &f, &outputs());
        assert!(
            text.contains("params:       scenario hard-b1-a0: m 1.20 kg, k 8.50 N/m"),
            "{text}"
        );
        let by_id: RetrievalReport = Given::Id {
            scenario: auto.scenario().unwrap().clone(),
            params: EXAMPLE_HARD,
        }
        .into();
        let text = human(&scene, &by_id, &f, &outputs());
        assert!(
            text.contains("params:       scenario hard-b1-a0: m"),
            "{text}"
        );
        let file: RetrievalReport = Given::File {
            file: "p.json".into(),
            params: EXAMPLE_HARD,
        }
        .into();
        let text = human(&scene, &file, &f, &outputs());
        assert!(text.contains("params:       file: m 1.20 kg"), "{text}");
    }

    /// `simulate --json`: `scene` and `retrieval` first, and the retrieval
    /// object is the report's own JSON.
    #[test]
    fn flight_json_carries_the_report() {
        let (scene, f) = short_flight();
        let auto = retrieved(&scene, "hard-b1-a0");
        let run = RunInfo::of_flight(
            None,
            None,
            &auto,
            0,
            Some(Physics::Pyb),
            scene.swarm.followers,
        );
        let v = flight_json(&scene, &auto, &f, &outputs(), &run);
        assert_eq!(v["run"]["params"]["mass"], auto.params().mass);
        assert_eq!(v["run"]["physics"], "pyb");
        let keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
        assert_eq!(&keys[..2], ["scene", "retrieval"]);
        assert_eq!(v["retrieval"], serde_json::to_value(&auto).unwrap());
        assert_eq!(v["retrieval"]["scenario"]["id"], "hard-b1-a0");
    }
}
