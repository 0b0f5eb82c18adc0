//! `fly`: the whole mission on real Crazyflies (`--uri`… or `--fleet FILE`),
//! or its dress rehearsal on the simulator in real time (`--sim`, `--sim
//! --fast`) — the same inputs, the same real-time runner, the same report.
//! The scene comes from a file or from an image through perception, the
//! parameters from retrieval (or `--params`), exactly as `retrieve` and
//! `simulate` get them. Glue only: connecting is `fleet::crazyflie`, the
//! loop is `mission::realtime`; this file parses flags, wires Ctrl-C,
//! prints progress and writes the trajectory and report of every flight,
//! aborted or not. Exit codes per docs/exit-codes.md: 0 done and landed, 1 aborted
//! and landed or goal not reached, 2 bad input, 3 radio, connection or
//! pre-flight failure.

use crate::cli::GlobalArgs;
use crate::commands::common::Seen;
use crate::commands::describe::{parse_xy, PerceptionFlags};
use crate::commands::fly_feed;
use crate::commands::run_info::{Input, RunInfo};
use crate::commands::simulate::{choose_params_with, flight_json, write_outputs, Guardrail};
use crate::error;
use crate::fleet::crazyflie::preflight::{Check, DronePreflight, PreflightOptions};
use crate::fleet::crazyflie::radio::{self, QuietPanics, RadioError};
use crate::fleet::crazyflie::uri::{self, DroneSpec, LinkUri};
use crate::fleet::crazyflie::{ConnectOptions, CrazyflieFleet};
use crate::fleet::sim::SimFleet;
use crate::fleet::{DroneReport, DroneTelemetry, Fleet};
use crate::flight::{self, Flight};
use crate::mission::realtime::Interrupts;
use crate::mission::{self, Mission, MissionConfig, Pace, Phase};
use crate::perception;
use crate::rag::report::RetrievalReport;
use crate::report;
use crate::scene::Scene;
use crate::sim::{Physics, SimConfig};
use anyhow::Context;
use clap::ArgGroup;
use serde_json::json;
use std::path::PathBuf;

/// The control rate may not go below this (Hz): at 10 Hz a setpoint is
/// already 100 ms old when the next one comes, a fifth of the firmware's
/// 500 ms level-out.
pub const MIN_RATE_HZ: f64 = 10.0;
/// … nor above the state-estimate log rate it is computed from (Hz).
pub const MAX_RATE_HZ: f64 = 100.0;

#[derive(Debug, clap::Args)]
#[command(group(ArgGroup::new("where").required(true).args(["scene", "image"])))]
#[command(group(ArgGroup::new("drones").args(["uri", "fleet"])))]
#[command(
    after_help = "Fly a dress rehearsal first (`--sim`, same flags, no radio), then \
    `--dry-run` against the real drones (connects, runs every pre-flight check, flies nothing). \
    Ctrl-C once lands every drone; twice cuts every motor. The trajectory and a report.json are \
    written for every flight, aborted or not."
)]
pub struct FlyArgs {
    /// The scene file (docs/scene.md) when the obstacles' positions are known.
    #[arg(long, value_name = "S.json")]
    pub scene: Option<PathBuf>,
    /// A top-down image of the arena: perception builds the scene (as
    /// `retrieve --image`).
    #[arg(long, value_name = "IMG", requires_all = ["start", "goal"])]
    pub image: Option<PathBuf>,
    /// The swarm's start in arena metres (with --image).
    #[arg(long, value_name = "X,Y", value_parser = parse_xy, allow_hyphen_values = true)]
    pub start: Option<[f64; 2]>,
    /// The goal in arena metres (with --image).
    #[arg(long, value_name = "X,Y", value_parser = parse_xy, allow_hyphen_values = true)]
    pub goal: Option<[f64; 2]>,
    #[command(flatten)]
    pub perception: PerceptionFlags,
    /// A Crazyflie, e.g. radio://0/80/2M/E7E7E7E701; repeat for each drone,
    /// the first is the leader (the swarm flies one follower per further URI).
    #[arg(long, value_name = "URI")]
    pub uri: Vec<String>,
    /// A fleet file instead of --uri: {"drones": [{"uri": "…", "name": "cf1"}, …]}.
    #[arg(long, value_name = "FILE")]
    pub fleet: Option<PathBuf>,
    /// Impedance parameters: `auto` (describe and retrieve), a JSON file or a
    /// scenario id. Real drones fly only parameters inside the safe range of
    /// the scene's kind.
    #[arg(long, default_value = "auto", value_name = "auto|FILE|ID")]
    pub params: String,
    /// Fly the simulator instead of radios, in real time (the dress rehearsal).
    #[arg(long)]
    pub sim: bool,
    /// With --sim: as fast as the machine allows.
    #[arg(long, requires = "sim")]
    pub fast: bool,
    /// Connect and run every pre-flight check, print them, fly nothing.
    #[arg(long)]
    pub dry_run: bool,
    /// Refuse to take off below this battery voltage at rest (V).
    #[arg(long, default_value_t = 3.7, value_name = "V")]
    pub min_battery_v: f64,
    /// Land when a drone's filtered battery voltage stays below this for 2 s in flight (V).
    #[arg(long, default_value_t = 3.4, value_name = "V")]
    pub land_battery_v: f64,
    /// Control (setpoint streaming) rate (Hz), 10–100.
    #[arg(long, default_value_t = 48.0, value_name = "HZ")]
    pub rate_hz: f64,
    /// Folder for trajectory.csv, report.json and the plots [default:
    /// out/fly/<scene>-<UTC time>, or out/fly-sim/<scene> with --sim].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Write only the trajectory and the report, no plots.
    #[arg(long)]
    pub no_plots: bool,
    /// With --sim: jitter the start positions by up to 2 cm, reproducibly (0: none).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// With --sim: the quadrotor model's physics mode.
    #[arg(long, value_enum, default_value = "pyb")]
    pub physics: crate::commands::simulate::PhysicsArg,
    /// Seconds one connection attempt may take (the first connection fetches
    /// the TOCs; later ones read them from the cache).
    #[arg(long, default_value_t = 20.0, value_name = "S")]
    pub connect_timeout_s: f64,
    /// Connection attempts per drone.
    #[arg(long, default_value_t = 3, value_name = "N")]
    pub connect_attempts: u32,
    /// Where to keep the drones' log/param TOCs [default: ~/.cache/impedancegpt/toc].
    #[arg(long, value_name = "DIR")]
    pub toc_cache: Option<PathBuf>,
    /// Do not arm the supervisor's emergency-stop watchdog. Armed (the
    /// default), a drone cuts its motors 1 s after this program stops
    /// talking to it — also on the ground after the flight, so reboot the
    /// drones before the next one.
    #[arg(long)]
    pub no_watchdog: bool,
    /// Live obstacle positions, JSON Lines ({"obstacles": [{"kind": "soft",
    /// "pos": [x, y], "vel": [vx, vy], "radius": r}, …]} per line) from a
    /// file, a FIFO or `-` (stdin), instead of the scene's scripted paths.
    #[arg(long, value_name = "FILE|-")]
    pub obstacle_feed: Option<PathBuf>,
}

pub fn run(args: FlyArgs, global: &GlobalArgs) -> anyhow::Result<u8> {
    check_flags(&args)?;
    let specs = drone_specs(&args)?;
    if !global.quiet {
        for w in specs
            .as_deref()
            .map(uri::fleet_warnings)
            .unwrap_or_default()
        {
            eprintln!("warning: {w}");
        }
    }
    let (mut scene, chosen) = scene_and_params(&args, global, specs.as_deref())?;
    if let Some(s) = &specs {
        let followers = (s.len() - 1) as u32;
        if followers != scene.swarm.followers && !global.quiet {
            eprintln!(
                "note: flying {followers} follower(s), one per further URI (the scene has {})",
                scene.swarm.followers
            );
        }
        scene.swarm.followers = followers;
    }
    let cfg = MissionConfig {
        control_hz: args.rate_hz,
        battery: mission::battery::BatteryPolicy {
            land_below_v: args.land_battery_v,
            ..MissionConfig::default().battery
        },
        ..MissionConfig::default()
    };
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("starting the async runtime")?;
    if args.sim {
        rt.block_on(fly_sim(&args, global, &scene, &chosen, cfg, specs))
    } else {
        let specs = specs.unwrap_or_default();
        rt.block_on(fly_radio(&args, global, &scene, &chosen, cfg, specs))
    }
}

fn check_flags(a: &FlyArgs) -> anyhow::Result<()> {
    let bad = |m: String| Err(error::input(anyhow::anyhow!(m)));
    if !(a.rate_hz.is_finite() && (MIN_RATE_HZ..=MAX_RATE_HZ).contains(&a.rate_hz)) {
        return bad(format!(
            "--rate-hz {}: must be {MIN_RATE_HZ}–{MAX_RATE_HZ} Hz (the firmware levels a drone out \
             after 500 ms without a setpoint; telemetry arrives at 50 Hz)",
            a.rate_hz
        ));
    }
    for (flag, v) in [
        ("--min-battery-v", a.min_battery_v),
        ("--land-battery-v", a.land_battery_v),
    ] {
        if !(v.is_finite() && (2.5..=4.5).contains(&v)) {
            return bad(format!("{flag} {v}: a one-cell LiPo voltage is 2.5–4.5 V"));
        }
    }
    if a.land_battery_v >= a.min_battery_v {
        return bad(format!(
            "--land-battery-v {} must be below --min-battery-v {} (the voltage sags in flight)",
            a.land_battery_v, a.min_battery_v
        ));
    }
    if !(a.connect_timeout_s.is_finite()
        && a.connect_timeout_s > 0.0
        && a.connect_timeout_s <= 600.0)
    {
        return bad("--connect-timeout-s must be a positive number of seconds".into());
    }
    if a.connect_attempts == 0 {
        return bad("--connect-attempts must be at least 1".into());
    }
    if !a.sim && a.uri.is_empty() && a.fleet.is_none() {
        return bad(
            "no drones: give --uri URI (repeat it, the first is the leader) or --fleet FILE; \
             or rehearse with --sim"
                .into(),
        );
    }
    if a.fast && a.obstacle_feed.is_some() {
        return bad("--obstacle-feed needs real time: drop --fast".into());
    }
    Ok(())
}

fn drone_specs(a: &FlyArgs) -> anyhow::Result<Option<Vec<DroneSpec>>> {
    let specs = if let Some(f) = &a.fleet {
        uri::load_fleet_file(f).map_err(|e| error::input(anyhow::anyhow!(e)))?
    } else if !a.uri.is_empty() {
        uri::from_uris(&a.uri).map_err(|e| error::input(anyhow::anyhow!(e)))?
    } else {
        return Ok(None);
    };
    Ok(Some(specs))
}

/// The scene (a file, or perceived from the image) and its parameters.
fn scene_and_params(
    a: &FlyArgs,
    global: &GlobalArgs,
    specs: Option<&[DroneSpec]>,
) -> anyhow::Result<(Scene, RetrievalReport)> {
    let guardrail = if a.sim {
        Guardrail::SimulationOnly
    } else {
        Guardrail::Strict
    };
    let auto = a.params == "auto";
    // Load the model first: a missing model should not cost a VLM round trip.
    let retriever = if auto {
        Some(crate::commands::common::load_retriever(global)?)
    } else {
        None
    };
    let (scene, perceived) = match (&a.scene, &a.image, a.start, a.goal) {
        (Some(path), _, _, _) => (Scene::load(path).map_err(error::input)?, None),
        (None, Some(img), Some(start), Some(goal)) => {
            let mut flags = a.perception.clone();
            if let Some(s) = specs {
                flags.followers = (s.len() - 1) as u32;
            }
            let opts = flags.options(img.clone(), start, goal)?;
            let p = perception::perceive(&opts).map_err(|e| e.into_cli())?;
            if !global.quiet {
                for w in &p.warnings {
                    eprintln!("warning: {w}");
                }
            }
            (p.scene.clone(), Some(p))
        }
        _ => {
            return Err(error::input(anyhow::anyhow!(
                "give --scene S.json, or --image IMG with --start X,Y and --goal X,Y"
            )))
        }
    };
    if specs.is_some_and(|s| s.len() - 1 > crate::scene::MAX_REAL_FOLLOWERS as usize) {
        return Err(error::input(anyhow::anyhow!(
            "at most {} followers fly on real drones",
            crate::scene::MAX_REAL_FOLLOWERS
        )));
    }
    // Perceived: the retrieval reports what the camera saw.
    let seen = match &perceived {
        Some(p) => Seen::Perceived(p),
        None => Seen::Scene(&scene),
    };
    let chosen = choose_params_with(&a.params, seen, global, retriever.as_ref(), guardrail)?;
    Ok((scene, chosen))
}

/// Ctrl-C as interrupts: the first lands, the second stops the motors.
fn ctrl_c(quiet: bool) -> Interrupts {
    let (tx, rx) = tokio::sync::mpsc::unbounded_channel();
    tokio::spawn(async move {
        let mut presses = 0;
        while tokio::signal::ctrl_c().await.is_ok() {
            presses += 1;
            if !quiet {
                if presses == 1 {
                    eprintln!("Ctrl-C: landing every drone (press again to cut every motor)");
                } else {
                    eprintln!("Ctrl-C again: emergency stop, motors cut");
                }
            }
            if tx.send(()).is_err() {
                return;
            }
        }
    });
    rx
}

fn progress(quiet: bool) -> impl FnMut(&Phase, f64) + Send {
    move |p, t| {
        if quiet {
            return;
        }
        let what = match p {
            Phase::TakingOff { .. } => "taking off".to_string(),
            Phase::Cruise { .. } => "cruising to the goal".into(),
            Phase::Settle { .. } => "goal reached; followers settling".into(),
            Phase::Hold { .. } => "holding before landing".into(),
            Phase::Landing { abort: None, .. } => "landing".into(),
            Phase::Landing { abort: Some(a), .. } => format!("landing: {a}"),
            Phase::Done => "landed".into(),
            Phase::Aborted(a) => format!("ended: {a}"),
            Phase::Start => return,
        };
        eprintln!("[{t:6.2} s] {what}");
    }
}

fn mission_for(
    scene: &Scene,
    chosen: &RetrievalReport,
    cfg: MissionConfig,
    fleet_onboard: crate::setpoint::OnboardIntegral,
    feed: Option<Box<dyn crate::mission::obstacles::ObstacleSource>>,
) -> anyhow::Result<Mission> {
    let m = Mission::new(
        scene,
        chosen.params(),
        cfg,
        crate::control::ControlConfig::default(),
        fleet_onboard,
    )
    .map_err(error::input)?;
    Ok(match feed {
        Some(f) => m.with_obstacle_source(f),
        None => m,
    })
}

async fn fly_sim(
    a: &FlyArgs,
    global: &GlobalArgs,
    scene: &Scene,
    chosen: &RetrievalReport,
    cfg: MissionConfig,
    specs: Option<Vec<DroneSpec>>,
) -> anyhow::Result<u8> {
    let feed = fly_feed::start(a.obstacle_feed.as_deref(), scene)?;
    let clock = feed.as_ref().map(|f| f.0.clone());
    let mut m = mission_for(scene, chosen, cfg, SimFleet::ONBOARD, feed.map(|f| f.1))?;
    let starts = flight::jittered_starts(&m, a.seed);
    let sim_cfg = SimConfig {
        physics: match a.physics {
            crate::commands::simulate::PhysicsArg::Pyb => Physics::Pyb,
            crate::commands::simulate::PhysicsArg::Dyn => Physics::Dyn,
        },
        ..SimConfig::default()
    };
    let mut fleet = SimFleet::new(scene, &starts, sim_cfg);
    let mut reports = fleet.reports();
    if let Some(s) = &specs {
        for (r, s) in reports.iter_mut().zip(s) {
            r.name = s.name.clone();
            r.uri = format!("sim:{}", s.uri);
        }
    }
    if a.dry_run {
        let mut tel = Vec::new();
        fleet.telemetry(&mut tel)?;
        let checks = reports
            .iter()
            .enumerate()
            .map(|(i, r)| DronePreflight {
                uri: r.uri.clone(),
                name: r.name.clone(),
                protocol_version: None,
                firmware: Some("simulator".into()),
                battery_v: None,
                supervisor_bits: None,
                checks: vec![position_check(&m, &tel, i)],
            })
            .collect::<Vec<_>>();
        let ok = checks.iter().all(DronePreflight::ok);
        let (report, text) = dry_run_text(scene, chosen, &checks);
        if global.json {
            println!("{report}");
        } else {
            print!("{text}");
        }
        return Ok(if ok { 0 } else { 3 });
    }
    let mut interrupts = ctrl_c(global.quiet);
    if let Some(c) = &clock {
        c.start();
    }
    let pace = if a.fast { Pace::Fast } else { Pace::RealTime };
    let mut on_phase = progress(global.quiet || global.json || a.fast);
    let run = mission::run_realtime(&mut m, &mut fleet, &mut interrupts, pace, &mut on_phase).await;
    let (outcome, fleet_error) = match run {
        Ok(o) => (o, None),
        Err((e, o)) => (*o, Some(e.to_string())),
    };
    let mut metrics = report::metrics(scene, &outcome.trajectory, outcome.reached_goal_at_s);
    metrics.collisions = metrics.collisions.max(fleet.collisions());
    let failure = flight::failure(&fleet, &metrics, &outcome, fleet_error.as_deref());
    let f = Flight {
        outcome,
        metrics,
        failure,
    };
    let mode = if a.fast { "sim-fast" } else { "sim" };
    let dir = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join("fly-sim").join(&scene.name));
    let run = RunInfo::of_flight(
        Input::db(global).as_ref(),
        scene_input(a),
        chosen,
        a.seed,
        Some(sim_cfg.physics),
        scene.swarm.followers,
    );
    let (report, text) = finish(
        scene,
        chosen,
        &f,
        &m,
        &reports,
        &[],
        mode,
        &dir,
        a.no_plots,
        &run,
    )?;
    if global.json {
        println!("{report}");
    } else {
        print!("{text}");
    }
    Ok(if f.succeeded() { 0 } else { 1 })
}

async fn fly_radio(
    a: &FlyArgs,
    global: &GlobalArgs,
    scene: &Scene,
    chosen: &RetrievalReport,
    cfg: MissionConfig,
    specs: Vec<DroneSpec>,
) -> anyhow::Result<u8> {
    if specs
        .iter()
        .any(|s| matches!(uri::parse_uri(&s.uri), Ok(LinkUri::Radio(_))))
    {
        radio::check_usb_present().map_err(radio_error)?;
    }
    let toc_dir = a
        .toc_cache
        .clone()
        .or_else(crate::fleet::crazyflie::toc_cache::FileTocCache::default_dir);
    let connector = CrazyflieFleet::radio_connector(&specs, toc_dir);
    let opts = ConnectOptions {
        timeout_s: a.connect_timeout_s,
        attempts: a.connect_attempts,
        ..ConnectOptions::default()
    };
    if !global.quiet {
        eprintln!("connecting to {} drone(s)…", specs.len());
    }
    let fleet = {
        let quiet = QuietPanics::install();
        let r = CrazyflieFleet::connect(&specs, connector, &opts).await;
        let panics = quiet.messages();
        drop(quiet);
        r.map_err(|e| match (e, panics.first()) {
            // The first panic (inside rusb) says most.
            (RadioError::NoRadio(m), Some(first)) if !m.contains(first.as_str()) => {
                radio_error(RadioError::NoRadio(format!("{m}; first: {first}")))
            }
            (e, _) => radio_error(e),
        })?
    };
    let feed = fly_feed::start(a.obstacle_feed.as_deref(), scene)?;
    let plan = RadioPlan {
        scene,
        chosen,
        cfg,
        preflight: PreflightOptions {
            min_battery_v: a.min_battery_v,
            arm: !a.dry_run,
            reset_estimator: true,
            estimator_timeout_s: 10.0,
        },
        dry_run: a.dry_run,
        watchdog: !a.no_watchdog,
        no_plots: a.no_plots,
        out_dir: a.out.clone().unwrap_or_else(|| {
            let stamp = humantime::format_rfc3339_seconds(std::time::SystemTime::now())
                .to_string()
                .replace(':', "");
            PathBuf::from("out")
                .join("fly")
                .join(format!("{}-{stamp}", scene.name))
        }),
        progress: !(global.quiet || global.json),
        run: RunInfo::of_flight(
            Input::db(global).as_ref(),
            scene_input(a),
            chosen,
            a.seed,
            None,
            scene.swarm.followers,
        ),
    };
    let interrupts = ctrl_c(global.quiet);
    let end = fly_connected(fleet, &plan, interrupts, feed).await?;
    if global.json {
        println!("{}", end.report);
    } else {
        print!("{}", end.human);
    }
    if let Some(e) = end.radio_failure {
        return Err(error::external(anyhow::anyhow!(e)).context("the flight's radio failed"));
    }
    Ok(end.code)
}

/// A radio error with its exit class: a bad URI is input (2), the rest 3.
pub fn radio_error(e: RadioError) -> anyhow::Error {
    if e.is_input() {
        error::input(e)
    } else {
        error::external(e)
    }
}

/// Everything a flight of connected drones needs besides the drones.
pub struct RadioPlan<'a> {
    pub scene: &'a Scene,
    pub chosen: &'a RetrievalReport,
    pub cfg: MissionConfig,
    pub preflight: PreflightOptions,
    /// Run the checks, print them, fly nothing.
    pub dry_run: bool,
    /// Keep the supervisor's emergency-stop watchdog alive (and armed).
    pub watchdog: bool,
    pub no_plots: bool,
    pub out_dir: PathBuf,
    /// Phase changes on stderr.
    pub progress: bool,
    /// What the report records about this run.
    pub run: RunInfo,
}

/// How a flight of connected drones ended.
#[derive(Debug)]
pub struct FlightEnd {
    /// 0 done and landed, 1 aborted or goal missed; a dry run: 0 ready, 3 not.
    pub code: u8,
    /// What `--json` prints (and report.json holds, for a flight).
    pub report: serde_json::Value,
    /// What a person reads.
    pub human: String,
    /// The fleet failed mid-flight (the drones were told to land): exit 3.
    pub radio_failure: Option<String>,
}

/// Fly connected drones: the pre-flight checks (a failing one refuses the
/// flight, exit 3), then the mission on the real-time runner with
/// `interrupts` (Ctrl-C), then the trajectory, the plots and report.json in
/// `plan.out_dir` — written for every flight, aborted or not — and the
/// drones disconnected. What `fly` does after connecting; the fake-Crazyflie
/// tests call it with links to fakes.
pub async fn fly_connected(
    mut fleet: CrazyflieFleet,
    plan: &RadioPlan<'_>,
    mut interrupts: Interrupts,
    feed: Option<(
        fly_feed::FeedClock,
        Box<dyn crate::mission::obstacles::ObstacleSource>,
    )>,
) -> anyhow::Result<FlightEnd> {
    if plan.progress {
        eprintln!("pre-flight checks…");
    }
    let mut checks = fleet.preflight(&plan.preflight).await;
    let clock = feed.as_ref().map(|f| f.0.clone());
    let mut m = match mission_for(
        plan.scene,
        plan.chosen,
        plan.cfg,
        fleet.onboard_integral(),
        feed.map(|f| f.1),
    ) {
        Ok(m) => m,
        Err(e) => {
            fleet.close().await;
            return Err(e);
        }
    };
    let mut tel = Vec::new();
    fleet.telemetry(&mut tel)?;
    for (i, c) in checks.iter_mut().enumerate() {
        c.checks.push(position_check(&m, &tel, i));
    }
    let all_ok = checks.iter().all(DronePreflight::ok);
    if plan.dry_run || !all_ok {
        fleet.close().await;
        let (report, human) = dry_run_text(plan.scene, plan.chosen, &checks);
        if plan.dry_run {
            return Ok(FlightEnd {
                code: if all_ok { 0 } else { 3 },
                report,
                human,
                radio_failure: None,
            });
        }
        eprint!("{human}");
        let failed: Vec<String> = checks
            .iter()
            .filter(|c| !c.ok())
            .map(|c| format!("{} ({}): {}", c.name, c.uri, c.failures()))
            .collect();
        return Err(error::external(RadioError::Preflight(failed.join(" | "))));
    }
    if plan.watchdog {
        fleet.keep_watchdogs_alive();
    }
    if let Some(c) = &clock {
        c.start();
    }
    let mut on_phase = progress(!plan.progress);
    let run = mission::run_realtime(
        &mut m,
        &mut fleet,
        &mut interrupts,
        Pace::RealTime,
        &mut on_phase,
    )
    .await;
    let (outcome, fleet_error) = match run {
        Ok(o) => (o, None),
        Err((e, o)) => (*o, Some(e.to_string())),
    };
    let reports = fleet.reports();
    // "follower 2 (radio://…)" or, for a named drone, "follower 2 (cf3, radio://…)".
    let names: Vec<String> = fleet
        .specs()
        .iter()
        .enumerate()
        .map(|(i, s)| {
            if s.name == crate::mission::abort::role_name(i).replace("the ", "") {
                s.uri.clone()
            } else {
                format!("{}, {}", s.name, s.uri)
            }
        })
        .collect();
    fleet.close().await;
    let metrics = report::metrics(plan.scene, &outcome.trajectory, outcome.reached_goal_at_s);
    let failure = if let Some(e) = &fleet_error {
        Some(format!("the radio failed: {e}"))
    } else if metrics.collisions > 0 {
        Some(format!("{} collisions", metrics.collisions))
    } else if let Some(ab) = &outcome.abort {
        Some(if ab.stopped_motors() {
            format!("stopped: {}", ab.describe_with(&names))
        } else {
            format!("aborted and landed: {}", ab.describe_with(&names))
        })
    } else if outcome.reached_goal_at_s.is_none() {
        Some("the goal was not reached".into())
    } else {
        None
    };
    let f = Flight {
        outcome,
        metrics,
        failure,
    };
    let (report, human) = finish(
        plan.scene,
        plan.chosen,
        &f,
        &m,
        &reports,
        &checks,
        "radio",
        &plan.out_dir,
        plan.no_plots,
        &plan.run,
    )?;
    Ok(FlightEnd {
        code: if f.succeeded() { 0 } else { 1 },
        report,
        human,
        radio_failure: fleet_error,
    })
}

/// Is drone `i` where the mission places it before take-off?
fn position_check(m: &Mission, tel: &[DroneTelemetry], i: usize) -> Check {
    let (Some(d), Some(s)) = (tel.get(i), m.start_positions().get(i)) else {
        return Check {
            name: "position",
            ok: false,
            detail: "no telemetry".into(),
        };
    };
    if !d.age_s.is_finite() {
        return Check {
            name: "position",
            ok: false,
            detail: "no position estimate yet (is the positioning system running?)".into(),
        };
    }
    let dist = (d.pos_m.xy() - s.xy()).norm();
    let limit = m.config().start_tolerance_m;
    Check {
        name: "position",
        ok: dist <= limit,
        detail: format!(
            "at ({:.2}, {:.2}), {dist:.2} m from its start ({:.2}, {:.2}){}",
            d.pos_m.x,
            d.pos_m.y,
            s.x,
            s.y,
            if dist <= limit {
                String::new()
            } else {
                format!(": more than {limit:.2} m, place it there")
            }
        ),
    }
}

/// The pre-flight checks as JSON and as text.
fn dry_run_text(
    scene: &Scene,
    chosen: &RetrievalReport,
    checks: &[DronePreflight],
) -> (serde_json::Value, String) {
    let ok = checks.iter().all(DronePreflight::ok);
    let report = json!({ "dry_run": true, "ok": ok, "scene": scene.name,
                         "params": chosen.params(), "drones": checks });
    let mut s = String::new();
    for c in checks {
        s.push_str(&format!(
            "{} ({}): {}\n",
            c.name,
            c.uri,
            if c.ok() { "ready" } else { "NOT READY" }
        ));
        for k in &c.checks {
            s.push_str(&format!(
                "  {} {:<10} {}\n",
                if k.ok { "ok  " } else { "FAIL" },
                k.name,
                k.detail
            ));
        }
    }
    let p = chosen.params();
    s.push_str(&format!(
        "scene {} with {} follower(s); params m {:.2} kg, k {:.2} N/m, d {:.2} N·s/m, F {:.2} N, c {:.2} m\n",
        scene.name, scene.swarm.followers, p.mass, p.stiffness, p.damping, p.force, p.separation
    ));
    s.push_str(if ok {
        "all pre-flight checks passed\n"
    } else {
        "pre-flight checks FAILED\n"
    });
    (report, s)
}

/// The input the flown scene came from: its file, or the image it was
/// perceived from.
fn scene_input(a: &FlyArgs) -> Option<Input> {
    a.scene
        .as_deref()
        .or(a.image.as_deref())
        .and_then(Input::file)
}

/// Write the trajectory, the plots and report.json; the report and the
/// text for a person.
#[allow(clippy::too_many_arguments)]
fn finish(
    scene: &Scene,
    chosen: &RetrievalReport,
    f: &Flight,
    m: &Mission,
    reports: &[DroneReport],
    checks: &[DronePreflight],
    mode: &str,
    dir: &std::path::Path,
    no_plots: bool,
    run: &RunInfo,
) -> anyhow::Result<(serde_json::Value, String)> {
    let outputs = write_outputs(dir, scene, f, no_plots)?;
    let mut v = flight_json(scene, chosen, f, &outputs, run);
    let report_path = dir.join("report.json");
    if let Some(map) = v.as_object_mut() {
        map.insert("mode".into(), json!(mode));
        map.insert(
            "aborted".into(),
            json!(f.outcome.abort.as_ref().map(|x| x.describe())),
        );
        map.insert("drones".into(), json!(reports));
        map.insert("guard".into(), json!(m.guard_stats()));
        if !checks.is_empty() {
            map.insert("preflight".into(), json!(checks));
        }
        map.insert("report".into(), json!(report_path));
    }
    std::fs::write(&report_path, format!("{v:#}\n"))
        .with_context(|| format!("writing {}", report_path.display()))?;
    let text = human(scene, chosen, f, reports, &outputs, dir);
    Ok((v, text))
}

/// `simulate`'s text plus each drone's battery and link, and the report.
fn human(
    scene: &Scene,
    c: &RetrievalReport,
    f: &Flight,
    reports: &[DroneReport],
    out: &crate::commands::simulate::Outputs,
    dir: &std::path::Path,
) -> String {
    let mut s = crate::commands::simulate::human(scene, c, f, out);
    for r in reports {
        let v = |x: Option<f64>| x.map_or("—".to_string(), |v| format!("{v:.2} V"));
        s.push_str(&format!(
            "drone:        {} ({}): battery {} → {}, link losses {}{}\n",
            r.name,
            r.uri,
            v(r.battery_takeoff_v),
            v(r.battery_landing_v),
            r.link_losses,
            r.link_lost_at_s
                .map_or(String::new(), |t| format!(" (at t = {t:.2} s)"))
        ));
    }
    s.push_str(&format!(
        "report:       {}\n",
        dir.join("report.json").display()
    ));
    s
}
