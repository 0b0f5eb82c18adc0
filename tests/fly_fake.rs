//! `fly` end to end through the REAL crazyflie-lib 0.8.2 and the real
//! `CrazyflieFleet`, against fake Crazyflies (tests/support/fake_cf.rs: CRTP
//! over an in-process link, this project's cf2x model underneath, the
//! firmware's priorities and watchdogs), under tokio's paused clock. One
//! full mission and one test per fault: link loss mid-flight, stale
//! telemetry, packet delay, low battery, a locked drone, one that refuses to
//! arm, old firmware, Ctrl-C, a second Ctrl-C, and the dry run. Each asserts
//! what every drone received (a land for every airborne drone, notify
//! immediately followed by the land so the motors never stop in the air, no
//! setpoint after the land) and that nothing is lost (trajectory.csv and
//! report.json written, aborted or not).

mod support;

use crazyflie_lib::Crazyflie;
use impedancegpt::commands::fly::{fly_connected, FlightEnd, RadioPlan};
use impedancegpt::commands::run_info::RunInfo;
use impedancegpt::control::ControlConfig;
use impedancegpt::fleet::crazyflie::preflight::PreflightOptions;
use impedancegpt::fleet::crazyflie::radio::RadioError;
use impedancegpt::fleet::crazyflie::toc_cache::FileTocCache;
use impedancegpt::fleet::crazyflie::uri::{from_uris, DroneSpec};
use impedancegpt::fleet::crazyflie::{ConnectOptions, Connector, CrazyflieFleet};
use impedancegpt::mission::{Mission, MissionConfig};
use impedancegpt::params::EXAMPLE_HARD;
use impedancegpt::rag::report::{Given, RetrievalReport};
use impedancegpt::scene::Scene;
use impedancegpt::setpoint::OnboardIntegral;
use serde_json::Value;
use std::sync::Arc;
use support::fake_cf::{FakeConfig, FakeCrazyflie, Received};
use tokio::time::{sleep, Duration};

/// A 4 × 3 m room, a stand beside the path, three drones.
const SCENE: &str = r#"{ "version": 1, "name": "fake-room",
  "arena": { "min": [-2.0, -1.5], "max": [2.0, 1.5], "ceiling": 2.5 },
  "start": [-1.3, 0.0], "goal": [1.3, 0.0],
  "swarm": { "followers": 2 },
  "obstacles": [ { "kind": "hard", "label": "stand", "pos": [0.0, 1.0], "radius": 0.15 } ] }"#;

fn scene() -> Scene {
    Scene::from_json_str(SCENE, "fake-room").unwrap()
}

fn chosen() -> RetrievalReport {
    Given::File {
        file: "test".into(),
        params: EXAMPLE_HARD,
    }
    .into()
}

struct Rig {
    fakes: Vec<FakeCrazyflie>,
    specs: Vec<DroneSpec>,
    dir: tempfile::TempDir,
}

/// One fake per drone, standing on its start slot; `tweak` sets drone i's faults.
fn rig(tweak: impl Fn(usize, &mut FakeConfig)) -> Rig {
    let s = scene();
    let m = Mission::new(
        &s,
        EXAMPLE_HARD,
        MissionConfig::default(),
        ControlConfig::default(),
        OnboardIntegral::NONE,
    )
    .unwrap();
    let fakes = m
        .start_positions()
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let mut c = FakeConfig {
                start_m: [p.x, p.y, 0.0],
                ..FakeConfig::default()
            };
            tweak(i, &mut c);
            FakeCrazyflie::new(c)
        })
        .collect::<Vec<_>>();
    let uris: Vec<String> = (1..=fakes.len())
        .map(|i| format!("radio://0/80/2M/E7E7E7E70{i}"))
        .collect();
    Rig {
        fakes,
        specs: from_uris(&uris).unwrap(),
        dir: tempfile::tempdir().unwrap(),
    }
}

fn connector(fakes: &[FakeCrazyflie], cache: Option<FileTocCache>) -> Connector {
    let fakes: Arc<Vec<FakeCrazyflie>> = Arc::new(fakes.to_vec());
    Arc::new(move |i| {
        let (fakes, cache) = (fakes.clone(), cache.clone());
        Box::pin(async move {
            let link = fakes[i].connection();
            match cache {
                Some(c) => Crazyflie::connect_from_link(link, c).await,
                None => Crazyflie::connect_from_link(link, crazyflie_lib::NoTocCache).await,
            }
        })
    })
}

async fn connect(r: &Rig) -> Result<CrazyflieFleet, RadioError> {
    let opts = ConnectOptions {
        attempts: 1,
        // A slow link needs long: ~35 TOC entries, one round trip each.
        timeout_s: 120.0,
        ..ConnectOptions::default()
    };
    CrazyflieFleet::connect(&r.specs, connector(&r.fakes, None), &opts).await
}

fn plan<'a>(
    r: &Rig,
    scene: &'a Scene,
    chosen: &'a RetrievalReport,
    dry_run: bool,
) -> RadioPlan<'a> {
    RadioPlan {
        scene,
        chosen,
        cfg: MissionConfig::default(),
        preflight: PreflightOptions {
            min_battery_v: 3.7,
            arm: !dry_run,
            reset_estimator: true,
            estimator_timeout_s: 10.0,
        },
        dry_run,
        watchdog: true,
        no_plots: true,
        out_dir: r.dir.path().join("flight"),
        progress: false,
        run: RunInfo {
            tool: impedancegpt::commands::run_info::TOOL,
            command_line: vec!["fly_fake".into()],
            scene: None,
            db: None,
            params: chosen.params(),
            seed: 0,
            physics: None,
            followers: scene.swarm.followers,
        },
    }
}

/// Connect and fly; Ctrl-C is pressed `presses` times, the first
/// `after_cruise_s` after the leader's first streamed setpoint, the next
/// half a second later.
async fn fly(r: &Rig, presses: usize, after_cruise_s: f64) -> anyhow::Result<FlightEnd> {
    let fleet = connect(r).await?;
    let (tx, rx) = tokio::sync::mpsc::unbounded_channel();
    let leader = r.fakes[0].clone();
    let presser = tokio::spawn(async move {
        if presses == 0 {
            sleep(Duration::from_secs(3600)).await;
        }
        while !leader
            .received()
            .iter()
            .any(|(_, c)| matches!(c, Received::Position { .. }))
        {
            sleep(Duration::from_millis(20)).await;
        }
        sleep(Duration::from_secs_f64(after_cruise_s)).await;
        for _ in 0..presses {
            let _ = tx.send(());
            sleep(Duration::from_millis(500)).await;
        }
        sleep(Duration::from_secs(3600)).await;
    });
    let (s, c) = (scene(), chosen());
    let end = fly_connected(fleet, &plan(r, &s, &c, false), rx, None).await;
    presser.abort();
    end
}

/// Fake time of the first command matching `f` on drone `fake`.
fn first(fake: &FakeCrazyflie, f: impl Fn(&Received) -> bool) -> Option<f64> {
    fake.received().iter().find(|(_, c)| f(c)).map(|(t, _)| *t)
}

/// What every drone must have seen of a flight that took off and ended in
/// a landing: a take-off; `notify_setpoint_stop` with the land right after
/// it (nothing between them, and no motors-off gap); no setpoint after the
/// land; a high-level stop at the end; on the ground with the motors off.
fn assert_landed_cleanly(r: &Rig, except: &[usize]) {
    for (i, f) in r.fakes.iter().enumerate() {
        if except.contains(&i) {
            continue;
        }
        let got: Vec<Received> = f.received().into_iter().map(|(_, c)| c).collect();
        assert!(
            got.iter().any(|c| matches!(c, Received::TakeOff { .. })),
            "drone {i}: no take-off"
        );
        let notify = got
            .iter()
            .position(|c| *c == Received::NotifySetpointStop)
            .unwrap_or_else(|| panic!("drone {i}: no notify_setpoint_stop: {got:?}"));
        assert!(
            matches!(got.get(notify + 1), Some(Received::Land { .. })),
            "drone {i}: the land must follow notify_setpoint_stop at once: {:?}",
            &got[notify..(notify + 3).min(got.len())]
        );
        assert!(
            !got[notify..].iter().any(|c| matches!(
                c,
                Received::Position { .. } | Received::VelocityWorld { .. }
            )),
            "drone {i}: a setpoint after the land"
        );
        assert!(
            got[notify..].contains(&Received::HlStop),
            "drone {i}: no stop after landing"
        );
        assert!(
            f.motors_off_gaps_s().is_empty(),
            "drone {i}: motors-off gaps {:?}",
            f.motors_off_gaps_s()
        );
        assert!(
            !f.airborne(),
            "drone {i} is still in the air at {:?}",
            f.pos_m()
        );
        assert!(f.pos_m()[2] < 0.05, "drone {i} at {:?}", f.pos_m());
    }
}

/// trajectory.csv (of at least `min_s` seconds) and report.json are on
/// disk, and the file is the report.
fn assert_nothing_lost_of(r: &Rig, end: &FlightEnd, min_s: f64) -> Value {
    let dir = r.dir.path().join("flight");
    let csv = std::fs::read_to_string(dir.join("trajectory.csv")).expect("trajectory.csv");
    let rows = csv.lines().count() - 1;
    let want = (min_s * 48.0) as usize * r.fakes.len();
    assert!(
        rows >= want.max(r.fakes.len()),
        "{rows} rows, expected {want}"
    );
    let text = std::fs::read_to_string(dir.join("report.json")).expect("report.json");
    assert_eq!(text, format!("{:#}\n", end.report));
    let report = end.report.clone();
    assert_eq!(
        report["drones"].as_array().map(Vec::len),
        Some(r.fakes.len())
    );
    report
}

/// As [`assert_nothing_lost_of`], for a flight that took off (≥ 3 s).
fn assert_nothing_lost(r: &Rig, end: &FlightEnd) -> Value {
    assert_nothing_lost_of(r, end, 3.0)
}

#[tokio::test(start_paused = true)]
async fn a_full_mission_reaches_the_goal_and_lands() {
    // Drone 2 is a brushless build that must be armed first.
    let r = rig(|i, c| c.requires_arming = i == 2);
    let end = fly(&r, 0, 0.0).await.expect("the flight runs");
    let report = assert_nothing_lost(&r, &end);
    assert_eq!(end.code, 0, "{}", end.human);
    assert_eq!(report["reached_goal"], true);
    assert_eq!(report["aborted"], Value::Null);
    assert_eq!(report["collisions"], 0);
    assert!(r.fakes[2]
        .received()
        .iter()
        .any(|(_, c)| *c == Received::Arm(true)));
    assert_landed_cleanly(&r, &[]);
    for (i, f) in r.fakes.iter().enumerate() {
        // The leader ended near the goal, every drone near the formation.
        let p = f.pos_m();
        assert!((p[0] - 1.3).abs() < 0.7, "drone {i} landed at {p:?}");
        // The emergency-stop watchdog was kept alive at about 4 Hz from the
        // connection to the end…
        let kicks: Vec<f64> = f
            .received()
            .iter()
            .filter(|(_, c)| *c == Received::WatchdogKeepAlive)
            .map(|(t, _)| *t)
            .collect();
        let gaps = kicks.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
        assert!(
            kicks.len() > 20 && gaps < 0.3,
            "drone {i}: {} kicks, largest gap {gaps}",
            kicks.len()
        );
        assert!(!f.locked(), "drone {i} locked: {:?}", f.lock_reason());
        let d = &report["drones"][i];
        assert_eq!(d["link_losses"], 0);
        assert!(d["battery_takeoff_v"].as_f64().unwrap() > 4.0);
    }
    // … so that once this program stops talking, the drones stop by themselves.
    sleep(Duration::from_millis(1500)).await;
    for f in &r.fakes {
        assert_eq!(f.lock_reason().as_deref(), Some("emergency-stop watchdog"));
    }
}

#[tokio::test(start_paused = true)]
async fn the_second_connection_reads_the_tocs_from_the_cache() {
    let r = rig(|_, _| {});
    let cache = FileTocCache::new(r.dir.path().join("toc"));
    let opts = ConnectOptions::default();
    let fleet = CrazyflieFleet::connect(&r.specs, connector(&r.fakes, Some(cache.clone())), &opts)
        .await
        .unwrap();
    fleet.close().await;
    let before: Vec<usize> = r
        .fakes
        .iter()
        .map(FakeCrazyflie::toc_item_requests)
        .collect();
    assert!(before.iter().all(|n| *n > 20), "{before:?}");
    let fleet = CrazyflieFleet::connect(&r.specs, connector(&r.fakes, Some(cache)), &opts)
        .await
        .unwrap();
    fleet.close().await;
    let after: Vec<usize> = r
        .fakes
        .iter()
        .map(FakeCrazyflie::toc_item_requests)
        .collect();
    assert_eq!(
        before, after,
        "the second connection fetched TOC items again"
    );
}

/// When the leader streamed its first setpoint (fake time, s).
fn cruise_start(r: &Rig) -> f64 {
    first(&r.fakes[0], |c| matches!(c, Received::Position { .. })).expect("the swarm cruised")
}

#[tokio::test(start_paused = true)]
async fn a_lost_link_mid_flight_lands_the_others() {
    let r = rig(|i, c| {
        if i == 2 {
            c.link_drop_after_s = Some(7.0);
        }
    });
    let end = fly(&r, 0, 0.0).await.expect("the flight runs");
    let report = assert_nothing_lost(&r, &end);
    assert_eq!(end.code, 1);
    assert!(
        cruise_start(&r) < 7.0,
        "the link must drop during the cruise"
    );
    let why = report["aborted"].as_str().unwrap();
    assert!(
        why.contains("follower 2") && why.contains("lost its radio link"),
        "{why}"
    );
    assert!(
        end.human.contains("radio://0/80/2M/E7E7E7E703"),
        "{}",
        end.human
    );
    assert_eq!(report["drones"][2]["link_losses"], 1);
    assert!(report["drones"][2]["link_lost_at_s"].as_f64().is_some());
    assert_eq!(report["drones"][0]["link_losses"], 0);
    assert_landed_cleanly(&r, &[2]);
    // The lost drone: its firmware levelled it out and locked it.
    let lost = &r.fakes[2];
    assert!(lost.locked(), "{:?}", lost.lock_reason());
}

#[tokio::test(start_paused = true)]
async fn stale_telemetry_lands_the_swarm() {
    let r = rig(|i, c| {
        if i == 1 {
            c.telemetry_stall_after_s = Some(7.0);
        }
    });
    let end = fly(&r, 0, 0.0).await.expect("the flight runs");
    let report = assert_nothing_lost(&r, &end);
    assert_eq!(end.code, 1);
    let why = report["aborted"].as_str().unwrap();
    assert!(
        why.contains("follower 1's telemetry") && why.contains("limit 300 ms"),
        "{why}"
    );
    // The stalled drone still hears the radio: it lands too, within about
    // 0.3 s of its last sample (plus a tick).
    assert_landed_cleanly(&r, &[]);
    let notify = first(&r.fakes[1], |c| *c == Received::NotifySetpointStop).unwrap();
    assert!((7.0..7.45).contains(&notify), "landed at {notify}");
}

#[tokio::test(start_paused = true)]
async fn a_slow_link_keeps_the_swarm_down_or_lands_it() {
    // 400 ms each way from the start: every sample is older than 300 ms,
    // so nothing takes off.
    let r = rig(|i, c| {
        if i == 0 {
            c.packet_delay_s = 0.4;
        }
    });
    let end = fly(&r, 0, 0.0).await.expect("the run ends cleanly");
    let report = assert_nothing_lost_of(&r, &end, 0.0);
    assert_eq!(end.code, 1);
    let why = report["aborted"].as_str().unwrap();
    assert!(why.contains("the leader's telemetry"), "{why}");
    for f in &r.fakes {
        assert!(first(f, |c| matches!(c, Received::TakeOff { .. })).is_none());
    }
    // The link slows down to 400 ms mid-flight: the swarm lands, the slow
    // drone too (its land arrives late, but inside the firmware's 500 ms).
    let r = rig(|i, c| {
        if i == 0 {
            c.packet_delay_s = 0.4;
            c.packet_delay_after_s = Some(7.0);
        }
    });
    let end = fly(&r, 0, 0.0).await.expect("the flight runs");
    let report = assert_nothing_lost(&r, &end);
    assert_eq!(end.code, 1);
    assert!(cruise_start(&r) < 7.0);
    let why = report["aborted"].as_str().unwrap();
    assert!(why.contains("the leader's telemetry"), "{why}");
    assert_landed_cleanly(&r, &[]);
    // 20 ms each way: flies.
    let r = rig(|_, c| c.packet_delay_s = 0.02);
    let end = fly(&r, 0, 0.0).await.expect("the flight runs");
    assert_eq!(end.code, 0, "{}", end.human);
    assert_landed_cleanly(&r, &[]);
}

#[tokio::test(start_paused = true)]
async fn a_draining_battery_lands_the_swarm() {
    // 3.9 V at rest, sagging 0.1 V per second of motor time: below 3.4 V
    // about 5 s after take-off.
    let r = rig(|i, c| {
        if i == 1 {
            c.battery_v = 3.9;
            c.battery_drain_v_per_s = 0.1;
        }
    });
    let end = fly(&r, 0, 0.0).await.expect("the flight runs");
    let report = assert_nothing_lost(&r, &end);
    assert_eq!(end.code, 1);
    let why = report["aborted"].as_str().unwrap();
    assert!(why.contains("follower 1's battery low"), "{why}");
    assert_landed_cleanly(&r, &[]);
    let d = &report["drones"][1];
    assert!(d["battery_landing_v"].as_f64().unwrap() < 3.4, "{d}");
}

#[tokio::test(start_paused = true)]
async fn a_locked_drone_or_one_that_refuses_to_arm_never_takes_off() {
    for (what, tweak) in [
        (
            "locked",
            (|i: usize, c: &mut FakeConfig| c.locked_at_boot = i == 1)
                as fn(usize, &mut FakeConfig),
        ),
        ("refuses to arm", |i, c| {
            if i == 0 {
                c.requires_arming = true;
                c.refuses_arming = true;
            }
        }),
    ] {
        let r = rig(tweak);
        let e = fly(&r, 0, 0.0).await.expect_err("pre-flight must fail");
        let msg = format!("{e:#}");
        // A drone that refuses to arm reports it cannot be armed.
        let (bad, said) = if what == "locked" {
            ("follower 1", "locked")
        } else {
            ("leader", "cannot be armed")
        };
        assert!(msg.contains(said) && msg.contains(bad), "{msg}");
        assert_eq!(impedancegpt::error::class_of(&e).exit_code(), 3);
        for f in &r.fakes {
            assert!(first(f, |c| matches!(c, Received::TakeOff { .. })).is_none());
        }
        assert!(!r.dir.path().join("flight").join("report.json").exists());
    }
}

#[tokio::test(start_paused = true)]
async fn old_firmware_is_named() {
    let r = rig(|i, c| {
        if i == 2 {
            c.protocol_version = 10;
        }
    });
    let e = match connect(&r).await {
        Ok(_) => panic!("protocol 10 must be refused"),
        Err(e) => e,
    };
    let msg = e.to_string();
    assert!(
        msg.contains("follower 2") && msg.contains("E7E7E7E703"),
        "{msg}"
    );
    assert!(
        msg.contains("protocol 10") && msg.contains("2026.04"),
        "{msg}"
    );
    assert!(!e.is_input());
}

#[tokio::test(start_paused = true)]
async fn ctrl_c_lands_every_drone() {
    let r = rig(|_, _| {});
    let end = fly(&r, 1, 1.5).await.expect("the flight runs");
    let report = assert_nothing_lost(&r, &end);
    assert_eq!(end.code, 1);
    let why = report["aborted"].as_str().unwrap();
    assert!(why.contains("Ctrl-C"), "{why}");
    assert!(end.human.contains("aborted and landed"), "{}", end.human);
    assert_eq!(report["reached_goal"], false);
    assert_landed_cleanly(&r, &[]);
    // All three were told to land at the same moment.
    let lands: Vec<f64> = r
        .fakes
        .iter()
        .map(|f| first(f, |c| matches!(c, Received::Land { .. })).unwrap())
        .collect();
    let spread = lands.iter().cloned().fold(f64::MIN, f64::max)
        - lands.iter().cloned().fold(f64::MAX, f64::min);
    assert!(spread < 0.05, "{lands:?}");
}

#[tokio::test(start_paused = true)]
async fn a_second_ctrl_c_stops_every_motor() {
    let r = rig(|_, _| {});
    let end = fly(&r, 2, 1.5).await.expect("the flight runs");
    let report = assert_nothing_lost(&r, &end);
    assert_eq!(end.code, 1);
    let why = report["aborted"].as_str().unwrap();
    assert!(why.contains("emergency stop"), "{why}");
    for (i, f) in r.fakes.iter().enumerate() {
        let got: Vec<Received> = f.received().into_iter().map(|(_, c)| c).collect();
        let land = got
            .iter()
            .position(|c| matches!(c, Received::Land { .. }))
            .expect("a land first");
        let stop = got
            .iter()
            .position(|c| *c == Received::EmergencyStop)
            .expect("then the stop");
        assert!(land < stop, "drone {i}");
        assert!(f.locked(), "drone {i}");
        assert_eq!(f.lock_reason().as_deref(), Some("emergency stop"));
    }
}

#[tokio::test(start_paused = true)]
async fn a_dry_run_checks_everything_and_flies_nothing() {
    let r = rig(|i, c| {
        if i == 1 {
            c.battery_v = 3.6;
        }
    });
    let fleet = connect(&r).await.unwrap();
    let (_tx, rx) = tokio::sync::mpsc::unbounded_channel();
    let (s, c) = (scene(), chosen());
    let end = fly_connected(fleet, &plan(&r, &s, &c, true), rx, None)
        .await
        .unwrap();
    assert_eq!(end.code, 3, "{}", end.human);
    let drones = end.report["drones"].as_array().unwrap();
    let names = |d: &Value| -> Vec<String> {
        d["checks"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c["name"].as_str().unwrap().to_string())
            .collect()
    };
    for d in drones {
        assert_eq!(
            names(d),
            ["firmware", "supervisor", "battery", "estimator", "position"]
        );
    }
    let battery = &drones[1]["checks"][2];
    assert_eq!(battery["ok"], false);
    assert!(
        battery["detail"].as_str().unwrap().contains("3.60 V"),
        "{battery}"
    );
    assert!(drones[0]["checks"]
        .as_array()
        .unwrap()
        .iter()
        .all(|c| c["ok"] == true));
    assert!(end.human.contains("NOT READY"));
    for f in &r.fakes {
        assert!(first(f, |c| matches!(
            c,
            Received::TakeOff { .. } | Received::Arm(_)
        ))
        .is_none());
        assert!(
            first(f, |c| *c == Received::WatchdogKeepAlive).is_none(),
            "a dry run must not arm the watchdog"
        );
        assert!(first(
            f,
            |c| matches!(c, Received::ParamSet { name, .. } if name == "kalman.resetEstimation")
        )
        .is_some());
    }
}
