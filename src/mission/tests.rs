//! The mission's abort paths, each flown in the full simulator with a fault
//! injected between the fleet and the mission, and the runners' shared
//! behaviour (the real-time runner on a virtual clock gives the synchronous
//! runner's flight; Ctrl-C lands, a second cuts the motors; a live obstacle
//! feed flies like the script it carries).

use super::obstacles::{Live, ObstacleSnapshot};
use super::*;
use crate::fleet::sim::SimFleet;
use crate::fleet::{DroneFault, Fleet, FleetError};
use crate::params::{EXAMPLE_HARD, EXAMPLE_SOFT};
use crate::sim::SimConfig;

fn scene() -> Scene {
    Scene::from_json_str(
        r#"{ "version": 1, "name": "abort-paths",
          "arena": { "min": [-2.5, -2.0], "max": [2.5, 2.0], "ceiling": 2.5 },
          "start": [-1.8, 0.0], "goal": [1.8, 0.0],
          "swarm": { "followers": 2 },
          "obstacles": [ { "kind": "hard", "label": "stand", "pos": [0.0, 1.2], "radius": 0.15 } ] }"#,
        "abort-paths",
    )
    .unwrap()
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Fault {
    None,
    Stale(usize),
    Link(usize),
    NotFinite(usize),
    WrongCount,
    Battery(usize, f64),
    Away(usize),
    Tumble(usize),
    Diverge,
}

/// A SimFleet with a fault injected from `at_s` on, logging what the
/// mission asked of it. Every drone reports a 4.0 V battery.
struct Probe {
    inner: SimFleet,
    fault: Fault,
    at_s: f64,
    now_s: f64,
    log: Vec<(f64, &'static str)>,
}

impl Probe {
    fn new(m: &Mission, scene: &Scene, fault: Fault, at_s: f64) -> Probe {
        let starts = crate::flight::jittered_starts(m, 0);
        Probe {
            inner: SimFleet::new(scene, &starts, SimConfig::default()),
            fault,
            at_s,
            now_s: 0.0,
            log: Vec::new(),
        }
    }

    fn count(&self, what: &str) -> usize {
        self.log.iter().filter(|(_, w)| *w == what).count()
    }

    /// No setpoint streamed after the first land or stop.
    fn nothing_streamed_after_landing(&self) -> bool {
        let end = self
            .log
            .iter()
            .position(|(_, w)| *w == "land" || *w == "estop")
            .unwrap_or(self.log.len());
        self.log[end..].iter().all(|(_, w)| *w != "stream")
    }
}

impl Fleet for Probe {
    fn len(&self) -> usize {
        self.inner.len()
    }
    fn onboard_integral(&self) -> crate::setpoint::OnboardIntegral {
        self.inner.onboard_integral()
    }
    fn telemetry(&mut self, out: &mut Vec<DroneTelemetry>) -> Result<(), FleetError> {
        self.inner.telemetry(out)?;
        for d in out.iter_mut() {
            d.battery_v = Some(4.0);
        }
        if self.now_s < self.at_s {
            return Ok(());
        }
        match self.fault {
            Fault::None | Fault::Diverge => {}
            Fault::Stale(i) => out[i].age_s = 0.31 + (self.now_s - self.at_s),
            Fault::Link(i) => out[i].fault = Some(DroneFault::LinkLost),
            Fault::NotFinite(i) => out[i].vel_mps.x = f64::NAN,
            Fault::WrongCount => {
                out.pop();
            }
            Fault::Battery(i, v) => out[i].battery_v = Some(v),
            Fault::Away(i) => out[i].pos_m.y += 5.0,
            Fault::Tumble(i) => out[i].fault = Some(DroneFault::Tumbled),
        }
        Ok(())
    }
    fn take_off(&mut self, h: f64, d: f64) -> Result<(), FleetError> {
        self.log.push((self.now_s, "takeoff"));
        self.inner.take_off(h, d)
    }
    fn send_setpoints(&mut self, sps: &[Setpoint]) -> Result<(), FleetError> {
        self.log.push((self.now_s, "stream"));
        self.inner.send_setpoints(sps)
    }
    fn land(&mut self, d: f64) -> Result<(), FleetError> {
        self.log.push((self.now_s, "land"));
        self.inner.land(d)
    }
    fn motors_off(&mut self) -> Result<(), FleetError> {
        self.log.push((self.now_s, "motors_off"));
        self.inner.motors_off()
    }
    fn emergency_stop(&mut self) -> Result<(), FleetError> {
        self.log.push((self.now_s, "estop"));
        self.inner.emergency_stop()
    }
    fn advance_to(&mut self, t_s: f64) -> Result<(), FleetError> {
        self.now_s = t_s;
        if self.fault == Fault::Diverge && t_s >= self.at_s {
            return Err(FleetError::Diverged {
                drone: 1,
                t_s: self.at_s,
            });
        }
        self.inner.advance_to(t_s)
    }
}

fn mission(cfg: MissionConfig) -> Mission {
    Mission::new(
        &scene(),
        EXAMPLE_HARD,
        cfg,
        ControlConfig::default(),
        SimFleet::ONBOARD,
    )
    .unwrap()
}

/// Fly with `fault` from `at_s`; the outcome and the probe.
fn fly(fault: Fault, at_s: f64, cfg: MissionConfig) -> (RunOutcome, Probe) {
    let mut m = mission(cfg);
    let mut probe = Probe::new(&m, &scene(), fault, at_s);
    let out = match run_sync(&mut m, &mut probe) {
        Ok(o) => o,
        Err((_, o)) => *o,
    };
    (out, probe)
}

/// The flight aborted for `want` (drone and reason), decided within
/// `within_s` after `at_s`, landed once with nothing streamed after it,
/// switched the motors off at the end and kept the whole trajectory.
fn assert_landed_for(
    fault: Fault,
    at_s: f64,
    within_s: f64,
    want: fn(&AbortReason) -> bool,
    drone: Option<usize>,
) {
    let (out, probe) = fly(fault, at_s, MissionConfig::default());
    let a = out
        .abort
        .clone()
        .unwrap_or_else(|| panic!("{fault:?}: no abort"));
    assert!(want(&a.reason), "{fault:?}: {a}");
    assert_eq!(a.drone, drone, "{fault:?}: {a}");
    assert!(
        a.at_s >= at_s && a.at_s <= at_s + within_s,
        "{fault:?}: decided at {} (fault at {at_s})",
        a.at_s
    );
    assert_eq!(probe.count("land"), 1, "{fault:?}: {:?}", probe.log);
    assert!(probe.nothing_streamed_after_landing(), "{fault:?}");
    assert_eq!(probe.count("motors_off"), 1, "{fault:?}");
    assert_eq!(probe.count("estop"), 0, "{fault:?}");
    assert!(out.reached_goal_at_s.is_none(), "{fault:?}");
    let ticks = out.trajectory.ticks();
    assert!(
        ticks as f64 >= (a.at_s + 1.0) * 48.0,
        "{fault:?}: the trajectory ends early ({ticks} ticks)"
    );
}

#[test]
fn every_telemetry_fault_lands_the_swarm() {
    // Mid-cruise: the goal is reached at about 7.5 s.
    let t = 4.5;
    let dt = 1.5 / 48.0;
    assert_landed_for(
        Fault::Stale(2),
        t,
        dt,
        |r| matches!(r, AbortReason::StaleTelemetry { .. }),
        Some(2),
    );
    assert_landed_for(
        Fault::Link(1),
        t,
        dt,
        |r| *r == AbortReason::Fault(DroneFault::LinkLost),
        Some(1),
    );
    assert_landed_for(
        Fault::NotFinite(0),
        t,
        dt,
        |r| matches!(r, AbortReason::BadTelemetry(_)),
        Some(0),
    );
    assert_landed_for(
        Fault::WrongCount,
        t,
        dt,
        |r| matches!(r, AbortReason::BadTelemetry(_)),
        None,
    );
    assert_landed_for(
        Fault::Away(1),
        t,
        dt,
        |r| matches!(r, AbortReason::LeftArena { .. }),
        Some(1),
    );
    assert_landed_for(
        Fault::Tumble(2),
        t,
        dt,
        |r| *r == AbortReason::Fault(DroneFault::Tumbled),
        Some(2),
    );
    // A drained battery: 2 s below the threshold, after the filter's lag.
    assert_landed_for(
        Fault::Battery(1, 3.3),
        t,
        3.5,
        |r| matches!(r, AbortReason::LowBattery { for_s, .. } if *for_s >= 2.0),
        Some(1),
    );
}

#[test]
fn a_fault_during_take_off_lands_too() {
    assert_landed_for(
        Fault::Link(2),
        1.0,
        0.05,
        |r| *r == AbortReason::Fault(DroneFault::LinkLost),
        Some(2),
    );
}

#[test]
fn a_healthy_flight_reaches_the_goal_and_lands_once() {
    let (out, probe) = fly(Fault::None, 0.0, MissionConfig::default());
    assert!(out.abort.is_none(), "{:?}", out.abort);
    assert!(out.reached_goal_at_s.is_some());
    assert_eq!(probe.count("takeoff"), 1);
    assert_eq!(probe.count("land"), 1);
    assert_eq!(probe.count("motors_off"), 1);
    assert!(probe.nothing_streamed_after_landing());
}

/// The cruise timeout grows with the way from start to goal: 60 s for a
/// room, 4 s per metre across a hall.
#[test]
fn the_cruise_timeout_scales_with_the_distance() {
    assert_eq!(
        mission(MissionConfig::default()).config().cruise_timeout_s,
        60.0
    );
    let mut hall = scene();
    hall.arena.min = [-30.0, -30.0];
    hall.arena.max = [30.0, 30.0];
    hall.start = [-20.0, 0.0];
    hall.goal = [20.0, 0.0];
    let m = Mission::new(
        &hall,
        EXAMPLE_HARD,
        MissionConfig::default(),
        ControlConfig::default(),
        SimFleet::ONBOARD,
    )
    .unwrap();
    assert_eq!(m.config().cruise_timeout_s, 160.0);
    assert!(m.config().max_duration_s() > 160.0);
}

#[test]
fn cruise_timeout_lands() {
    let cfg = MissionConfig {
        cruise_timeout_s: 1.5,
        cruise_timeout_s_per_m: 0.0,
        ..MissionConfig::default()
    };
    let (out, probe) = fly(Fault::None, 0.0, cfg);
    let a = out.abort.expect("a timeout");
    assert!(matches!(a.reason, AbortReason::CruiseTimeout { .. }), "{a}");
    assert_eq!(probe.count("land"), 1);
    assert!(probe.nothing_streamed_after_landing());
}

#[test]
fn a_diverged_simulation_stops_and_keeps_the_trajectory() {
    let mut m = mission(MissionConfig::default());
    let mut probe = Probe::new(&m, &scene(), Fault::Diverge, 5.0);
    let Err((e, out)) = run_sync(&mut m, &mut probe) else {
        panic!("a diverged simulation must fail the run");
    };
    assert!(matches!(e, FleetError::Diverged { .. }));
    assert!(matches!(
        out.abort.as_ref().map(|a| &a.reason),
        Some(AbortReason::Fleet(_))
    ));
    assert_eq!(probe.count("estop"), 1);
    assert!(out.trajectory.ticks() >= 5 * 48);
    assert!(m.is_finished());
}

#[test]
fn a_misplaced_drone_never_takes_off() {
    let mut m = mission(MissionConfig::default());
    let mut tel: Vec<DroneTelemetry> = m
        .start_positions()
        .iter()
        .map(|p| DroneTelemetry::at(*p, Vector3::zeros()))
        .collect();
    tel[1].pos_m.x += 0.5;
    assert_eq!(m.tick(&tel, 0.0), Action::Wait);
    let a = m.abort().expect("refused").clone();
    assert_eq!(a.drone, Some(1));
    assert!(matches!(a.reason, AbortReason::NotAtStart { .. }), "{a}");
    assert!(m.is_finished());
}

#[test]
fn streamed_setpoints_stay_inside_the_geofence() {
    // A goal in the arena's corner, closer to the walls than the fence.
    let mut s = scene();
    s.goal = [2.48, 1.98];
    let mut m = Mission::new(
        &s,
        EXAMPLE_HARD,
        MissionConfig::default(),
        ControlConfig::default(),
        SimFleet::ONBOARD,
    )
    .unwrap();
    let starts = crate::flight::jittered_starts(&m, 0);
    let mut fleet = SimFleet::new(&s, &starts, SimConfig::default());
    let mut tel = Vec::new();
    let margin = ControlConfig::default().geofence_margin_m;
    for k in 0..(20 * 48) {
        let t = k as f64 / 48.0;
        fleet.advance_to(t).unwrap();
        fleet.telemetry(&mut tel).unwrap();
        if let Action::Stream(sps) = m.tick(&tel, t) {
            for sp in sps {
                let Setpoint::Position { pos_m, .. } = sp else {
                    panic!("position setpoints only")
                };
                assert!(pos_m.x <= 2.5 - margin + 1e-9 && pos_m.y <= 2.0 - margin + 1e-9);
            }
        }
        sync::apply(&mut fleet, m.tick(&tel, t)).unwrap();
    }
}

fn interrupts() -> (tokio::sync::mpsc::UnboundedSender<()>, realtime::Interrupts) {
    tokio::sync::mpsc::unbounded_channel()
}

#[tokio::test(start_paused = true)]
async fn the_fast_real_time_runner_flies_the_synchronous_flight() {
    let (sync_out, _) = fly(Fault::None, 0.0, MissionConfig::default());
    let mut m = mission(MissionConfig::default());
    let mut probe = Probe::new(&m, &scene(), Fault::None, 0.0);
    let (_tx, mut rx) = interrupts();
    let out = run_realtime(&mut m, &mut probe, &mut rx, Pace::Fast, &mut |_, _| {})
        .await
        .unwrap();
    assert_eq!(out.trajectory, sync_out.trajectory);
    assert_eq!(out.reached_goal_at_s, sync_out.reached_goal_at_s);
}

#[tokio::test(start_paused = true)]
async fn ctrl_c_lands_and_a_second_cuts_the_motors() {
    for presses in [1, 2] {
        let mut m = mission(MissionConfig::default());
        let mut probe = Probe::new(&m, &scene(), Fault::None, 0.0);
        let (tx, mut rx) = interrupts();
        let sender = tokio::spawn(async move {
            tokio::time::sleep(std::time::Duration::from_secs(5)).await;
            let _ = tx.send(());
            tokio::time::sleep(std::time::Duration::from_millis(500)).await;
            if presses == 2 {
                let _ = tx.send(());
            }
            // Keep the channel open until the run ends.
            tokio::time::sleep(std::time::Duration::from_secs(60)).await;
        });
        let mut phases = Vec::new();
        let out = run_realtime(&mut m, &mut probe, &mut rx, Pace::RealTime, &mut |p, t| {
            phases.push((std::mem::discriminant(p), t))
        })
        .await
        .unwrap();
        sender.abort();
        let a = out.abort.expect("interrupted");
        let pressed_s = if presses == 1 { 5.0 } else { 5.5 };
        assert!((pressed_s..pressed_s + 0.05).contains(&a.at_s), "{a}");
        assert_eq!(probe.count("land"), 1);
        assert!(probe.nothing_streamed_after_landing());
        if presses == 1 {
            assert_eq!(a.reason, AbortReason::Interrupted);
            assert_eq!(probe.count("estop"), 0);
            assert_eq!(probe.count("motors_off"), 1);
            // It waited for the landing: everyone is down.
            let mut tel = Vec::new();
            probe.telemetry(&mut tel).unwrap();
            assert!(tel.iter().all(|d| d.pos_m.z < 0.05));
        } else {
            assert_eq!(a.reason, AbortReason::EmergencyStop);
            assert_eq!(probe.count("estop"), 1);
            assert!(out.end_s < 5.6, "{}", out.end_s);
        }
        assert!(phases.len() >= 3, "{phases:?}");
    }
}

#[test]
fn a_live_feed_carrying_the_script_flies_the_same_flight() {
    let mut s = scene();
    s.obstacles.push(
        serde_json::from_str(
            r#"{ "kind": "soft", "label": "human", "pos": [0.6, -1.6], "radius": 0.25,
                 "path": [[0.0, 0.6, -1.6], [12.0, 0.6, 1.6]] }"#,
        )
        .unwrap(),
    );
    let run = |live: bool| {
        let mut m = Mission::new(
            &s,
            EXAMPLE_SOFT,
            MissionConfig::default(),
            ControlConfig::default(),
            SimFleet::ONBOARD,
        )
        .unwrap();
        let feed = if live {
            let (feed, src) = Live::new(&s, 0.5);
            m = m.with_obstacle_source(Box::new(src));
            Some(feed)
        } else {
            None
        };
        let starts = crate::flight::jittered_starts(&m, 0);
        let mut fleet = SimFleet::new(&s, &starts, SimConfig::default());
        let mut tel = Vec::new();
        let mut views = Vec::new();
        let mut traj = Vec::new();
        for k in 0..(40 * 48) {
            let t = k as f64 / 48.0;
            if let Some(f) = &feed {
                // Mocap measures every obstacle, half a tick before.
                crate::control::obstacle_views(&s, t - 0.01, &mut views);
                views.truncate(s.obstacles.len());
                f.publish(ObstacleSnapshot {
                    t_s: t - 0.01,
                    obstacles: views.clone(),
                });
            }
            fleet.advance_to(t).unwrap();
            fleet.telemetry(&mut tel).unwrap();
            let a = m.tick(&tel, t);
            sync::apply(&mut fleet, a).unwrap();
            traj.push(tel[0].pos_m);
            if m.is_finished() {
                break;
            }
        }
        (m.reached_goal_at_s(), m.abort().cloned(), traj)
    };
    let (r_script, a_script, t_script) = run(false);
    let (r_live, a_live, t_live) = run(true);
    assert!(
        a_script.is_none() && a_live.is_none(),
        "{a_script:?} {a_live:?}"
    );
    assert!(r_script.is_some() && r_live.is_some());
    // Extrapolated along the path velocity, the live positions are exact.
    let worst = t_script
        .iter()
        .zip(&t_live)
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max);
    assert!(worst < 1e-6, "{worst}");
}

#[test]
fn a_silent_obstacle_feed_lands_the_swarm() {
    let s = scene();
    let (_feed, src) = Live::new(&s, 0.5);
    let mut m = mission(MissionConfig::default()).with_obstacle_source(Box::new(src));
    let mut probe = Probe::new(&m, &s, Fault::None, 0.0);
    let out = run_sync(&mut m, &mut probe).unwrap();
    let a = out.abort.expect("stale feed");
    assert!(
        matches!(a.reason, AbortReason::StaleObstacles { .. }),
        "{a}"
    );
    // Stale 1 s after the feed's last (initial) snapshot at t = 0.
    assert!(a.at_s <= 1.1, "{a}");
    assert_eq!(probe.count("land"), 1);
}
