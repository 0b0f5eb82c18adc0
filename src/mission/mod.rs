//! The mission: a pure state machine (take-off → cruise → settle → hold →
//! land → done, or → abort and land) that turns telemetry and the time into
//! fleet actions, flying the swarm controller (`crate::control`) during
//! cruise with the retrieved parameters. Every tick it checks the telemetry
//! (count, finiteness, faults, age, the arena, the battery) and every
//! setpoint passes the host-side [`guard`] before it leaves. It never
//! touches the physics, a clock or the radio itself; the runners do:
//! [`sync::run_sync`] against the simulator as fast as the CPU allows,
//! [`realtime::run_realtime`] on the wall clock against any fleet, with
//! Ctrl-C. Obstacles come from an [`obstacles::ObstacleSource`] (the scene's
//! scripted paths, or a live feed).

pub mod abort;
pub mod battery;
pub mod guard;
pub mod obstacles;
pub mod realtime;
pub mod sync;

pub use abort::{Abort, AbortReason};
pub use realtime::{run_realtime, Pace};
pub use sync::{run_sync, RunOutcome};

use crate::control::{AgentState, ControlConfig, ObstacleView, SwarmController};
use crate::control::{TickInput, TickOutput};
use crate::fleet::DroneTelemetry;
use crate::params::ImpedanceParams;
use crate::scene::{v2, Scene};
use crate::setpoint::{OnboardIntegral, Setpoint};
use battery::{BatteryPolicy, BatteryWatch};
use guard::{GuardLimits, GuardStats, SetpointGuard};
use nalgebra::{Vector2, Vector3};
use obstacles::{ObstacleSource, Scripted};

/// Timing, tolerances and safety limits of a mission.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MissionConfig {
    /// Setpoint streaming rate (Hz); the paper's simulation: 48.
    pub control_hz: f64,
    /// High-level take-off duration (s).
    pub takeoff_s: f64,
    /// High-level landing duration (s).
    pub land_s: f64,
    /// The mission ends when the leader is this close to the goal (m).
    pub goal_tolerance_m: f64,
    /// Cruise longer than this aborts the mission (s) …
    pub cruise_timeout_s: f64,
    /// … or longer than this per metre from start to goal, if that is more
    /// (s/m): a long hall takes longer to cross. 4 s/m is an average of
    /// 0.25 m/s, a quarter of the hard cruise and under half the soft.
    pub cruise_timeout_s_per_m: f64,
    /// After the leader arrives, followers get this long to reach their
    /// slots (s) — or `settle_link_taus` time constants of their link's
    /// decay (2m/d) if that is longer: a soft link settles slowly.
    pub settle_timeout_s: f64,
    pub settle_link_taus: f64,
    /// Drones count as settled within this distance of their references (m)
    pub settle_tolerance_m: f64,
    /// … and below this horizontal speed (m/s); landing starts from rest.
    pub settle_speed_mps: f64,
    /// Before landing, the drones are held still for at most this long (s)
    /// to come to rest where their landing ends on their references.
    pub hold_timeout_s: f64,
    /// Telemetry older than this lands the swarm (s): at 48 Hz that is
    /// about 14 missed samples, and well inside the firmware's 500 ms
    /// level-out, so the swarm lands before a drone starts drifting.
    pub max_telemetry_age_s: f64,
    /// A live obstacle feed older than this lands the swarm (s): people
    /// walk about 0.7 m in that time, the soft margin.
    pub max_obstacle_age_s: f64,
    /// A measured position this far outside the arena (or above the
    /// ceiling) lands the swarm (m): the controller's geofence is 0.1 m
    /// inside, so this is an overshoot of 0.25 m past it.
    pub arena_breach_m: f64,
    /// Before take-off each drone must stand this close to its start (m).
    pub start_tolerance_m: f64,
    /// Land on a low battery (filtered, sustained); see [`BatteryPolicy`].
    /// crazyflie.md §1.11: under load the voltage sags; 3.4 V for 2 s leaves
    /// a margin over the firmware's 3.2 V low and 3.0 V cut-off.
    pub battery: BatteryPolicy,
    /// The host-side guard's speed limit (m/s): above the controller's own
    /// 1.5 m/s safety limit, so it only ever catches a controller fault.
    pub guard_speed_mps: f64,
    /// The guard's minimum setpoint separation (m): above the 0.1 m at which
    /// two drones count as colliding.
    pub guard_min_separation_m: f64,
}

impl Default for MissionConfig {
    fn default() -> Self {
        MissionConfig {
            control_hz: 48.0,
            takeoff_s: 3.0,
            land_s: 3.0,
            goal_tolerance_m: 0.1,
            cruise_timeout_s: 60.0,
            cruise_timeout_s_per_m: 4.0,
            settle_timeout_s: 4.0,
            settle_link_taus: 3.0,
            settle_tolerance_m: 0.15,
            settle_speed_mps: 0.1,
            hold_timeout_s: 2.0,
            max_telemetry_age_s: 0.3,
            max_obstacle_age_s: 1.0,
            arena_breach_m: 0.15,
            start_tolerance_m: 0.3,
            battery: BatteryPolicy {
                land_below_v: 3.4,
                for_s: 2.0,
                filter_s: 0.5,
            },
            guard_speed_mps: 2.0,
            guard_min_separation_m: 0.15,
        }
    }
}

impl MissionConfig {
    /// The longest a mission can last before a runner gives up on it (s).
    pub fn max_duration_s(&self) -> f64 {
        self.takeoff_s
            + TAKEOFF_GRACE_S
            + self.cruise_timeout_s
            + self
                .settle_timeout_s
                .max(self.settle_link_taus * MAX_LINK_TAU_S)
            + self.hold_timeout_s
            + self.land_s
            + LANDING_GRACE_S
            + 2.0
    }
}

/// The slowest link decay time 2m/d in the safe ranges (s): soft, 7 kg, 1 N·s/m.
const MAX_LINK_TAU_S: f64 = 14.0;

/// A take-off may take this much longer than its planned duration (s).
const TAKEOFF_GRACE_S: f64 = 5.0;
/// A landing may take this much longer than its planned duration (s).
const LANDING_GRACE_S: f64 = 3.0;
/// A drone counts as down below this height (m).
const DOWN_M: f64 = 0.05;

/// Where the mission is.
#[derive(Debug, Clone, PartialEq)]
pub enum Phase {
    Start,
    TakingOff {
        since_s: f64,
    },
    Cruise {
        since_s: f64,
    },
    Settle {
        since_s: f64,
    },
    /// Before landing: the references stopped, every drone brought to rest
    /// where its landing will end on its reference
    /// (`SwarmController::hold_tick`).
    Hold {
        since_s: f64,
    },
    Landing {
        since_s: f64,
        abort: Option<Abort>,
    },
    Done,
    Aborted(Abort),
}

/// What the fleet must do this tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Action<'a> {
    /// Nothing new (a high-level manoeuvre is under way).
    Wait,
    TakeOff {
        height_m: f64,
        duration_s: f64,
    },
    /// One setpoint per drone, index 0 the leader.
    Stream(&'a [Setpoint]),
    /// End the stream and land every drone where it is.
    Land {
        duration_s: f64,
    },
    /// Landed: motors off.
    MotorsOff,
    /// Motors off now, at any height.
    EmergencyStop,
}

#[derive(Debug, thiserror::Error)]
pub enum MissionError {
    /// The controller's reason is in the message, not chained as a source
    /// (an error chain printed with `{:#}` would say it twice).
    #[error("cannot set up the controller: {0}")]
    Control(crate::control::ControlError),
    #[error("the control rate must be a positive number of Hz, found {0}")]
    Rate(f64),
    #[error("the fleet's onboard-integral model is invalid: {0:?}")]
    Onboard(OnboardIntegral),
}

impl From<crate::control::ControlError> for MissionError {
    fn from(e: crate::control::ControlError) -> Self {
        MissionError::Control(e)
    }
}

/// The mission state machine. Drone 0 is the leader.
pub struct Mission {
    scene: Scene,
    cfg: MissionConfig,
    controller: SwarmController,
    phase: Phase,
    starts_m: Vec<Vector3<f64>>,
    followers: Vec<AgentState>,
    obstacle_source: Box<dyn ObstacleSource>,
    obstacles: Vec<ObstacleView>,
    out: TickOutput,
    setpoints: Vec<Setpoint>,
    targets: Vec<Vector3<f64>>,
    guard: SetpointGuard,
    streaming: bool,
    batteries: Vec<BatteryWatch>,
    /// How long the followers may take to settle (see `settle_link_taus`).
    settle_timeout_s: f64,
    reached_at_s: Option<f64>,
    /// While settling: the followers' smallest total slot lag so far (m) and
    /// when it last shrank by `SETTLE_PROGRESS_M` (s).
    settle_best_m: f64,
    settle_progress_s: f64,
    last_tick_s: Option<f64>,
}

impl Mission {
    /// A mission over `scene` flying `params`, for a fleet whose drones'
    /// onboard position controller is `onboard` (`Fleet::onboard_integral`:
    /// the simulator's PID integrates its error, the Crazyflie firmware's
    /// does not). Obstacles follow the scene's scripted paths until
    /// [`Mission::with_obstacle_source`] says otherwise.
    pub fn new(
        scene: &Scene,
        params: ImpedanceParams,
        cfg: MissionConfig,
        control: ControlConfig,
        onboard: OnboardIntegral,
    ) -> Result<Mission, MissionError> {
        if !(cfg.control_hz.is_finite() && cfg.control_hz > 0.0) {
            return Err(MissionError::Rate(cfg.control_hz));
        }
        if !onboard.is_valid() {
            return Err(MissionError::Onboard(onboard));
        }
        let control = ControlConfig {
            control_hz: cfg.control_hz,
            ..control
        };
        // The cruise timeout as this scene's distance makes it (a NaN per-metre
        // setting keeps the fixed one).
        let distance_m = (v2(scene.goal) - v2(scene.start)).norm();
        let cfg = MissionConfig {
            cruise_timeout_s: cfg
                .cruise_timeout_s
                .max(cfg.cruise_timeout_s_per_m * distance_m),
            ..cfg
        };
        let n = scene.swarm.followers as usize;
        let mut controller =
            SwarmController::new(params, n, control, v2(scene.start), scene.altitude)?
                .with_onboard(onboard);
        let mut at_start = Vec::new();
        crate::control::obstacle_views(scene, 0.0, &mut at_start);
        let names: Vec<String> = (0..at_start.len())
            .map(|i| match i.checked_sub(scene.obstacles.len()) {
                None => format!("obstacles[{i}]"),
                Some(k) => format!("gate post {}", k + 1),
            })
            .collect();
        let fixed: Vec<bool> = (0..at_start.len())
            .map(|i| scene.obstacles.get(i).is_none_or(|o| o.path.is_none()))
            .collect();
        let fence = crate::control::safety::Fence::new(
            &scene.arena,
            control.geofence_margin_m,
            control.ceiling_margin_m,
            scene.altitude,
        );
        controller = controller.with_clear_ground(&crate::control::placement::Ground {
            start_m: v2(scene.start),
            goal_m: v2(scene.goal),
            obstacles: &at_start,
            fixed: &fixed,
            names: &names,
            fence: &fence,
            gate: scene
                .gate
                .as_ref()
                .and_then(|g| crate::control::gate::crossing(g, v2(scene.start), v2(scene.goal))),
        })?;
        if let Some(g) = &scene.gate {
            at_start.truncate(scene.obstacles.len());
            controller = controller.with_gate(g, v2(scene.goal), &at_start)?;
        }
        let starts_m = controller
            .start_positions(&scene.arena)
            .into_iter()
            .map(|p| Vector3::new(p.x, p.y, 0.0))
            .collect();
        let guard = SetpointGuard::new(
            &scene.arena,
            GuardLimits {
                fence_margin_m: control.geofence_margin_m,
                ceiling_margin_m: control.ceiling_margin_m,
                max_speed_mps: cfg.guard_speed_mps,
                min_separation_m: cfg.guard_min_separation_m,
            },
            n + 1,
        );
        Ok(Mission {
            scene: scene.clone(),
            cfg,
            controller,
            phase: Phase::Start,
            starts_m,
            followers: Vec::with_capacity(n),
            obstacle_source: Box::new(Scripted::new(scene)),
            obstacles: Vec::new(),
            out: TickOutput::default(),
            setpoints: Vec::with_capacity(n + 1),
            targets: Vec::with_capacity(n + 1),
            guard,
            streaming: false,
            batteries: vec![BatteryWatch::default(); n + 1],
            settle_timeout_s: cfg
                .settle_timeout_s
                .max(cfg.settle_link_taus * 2.0 * params.mass / params.damping)
                .min(
                    cfg.settle_timeout_s
                        .max(cfg.settle_link_taus * MAX_LINK_TAU_S),
                ),
            reached_at_s: None,
            settle_best_m: f64::INFINITY,
            settle_progress_s: 0.0,
            last_tick_s: None,
        })
    }

    /// Take the obstacles from `source` (a live feed) instead of the scene's
    /// scripted paths.
    pub fn with_obstacle_source(mut self, source: Box<dyn ObstacleSource>) -> Mission {
        self.obstacle_source = source;
        self
    }

    /// Where the drones stand before take-off, [leader, followers…].
    pub fn start_positions(&self) -> &[Vector3<f64>] {
        &self.starts_m
    }

    /// The drone farthest (horizontally) from its start position and that
    /// distance, when it exceeds the start tolerance.
    pub fn misplaced(&self, tel: &[DroneTelemetry]) -> Option<(usize, f64)> {
        tel.iter()
            .zip(&self.starts_m)
            .map(|(d, s)| (d.pos_m.xy() - s.xy()).norm())
            .enumerate()
            .filter(|(_, d)| d.is_nan() || *d > self.cfg.start_tolerance_m)
            .max_by(|a, b| a.1.total_cmp(&b.1))
    }

    pub fn phase(&self) -> &Phase {
        &self.phase
    }

    pub fn config(&self) -> &MissionConfig {
        &self.cfg
    }

    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// When the leader first came within the goal tolerance (mission time).
    pub fn reached_goal_at_s(&self) -> Option<f64> {
        self.reached_at_s
    }

    /// The setpoints of the last streamed tick as sent (after the guard),
    /// [leader, followers…].
    pub fn targets_m(&self) -> &[Vector3<f64>] {
        &self.targets
    }

    /// Each follower's slot relative to the leader (m), in follower order.
    pub fn slot_offsets(&self) -> &[Vector2<f64>] {
        self.controller.slot_offsets()
    }

    /// Obstacle-link deflections of the last cruise tick, per drone.
    pub fn deflections_m(&self) -> &[f64] {
        &self.out.deflection_m
    }

    /// How often the host-side guard changed a setpoint.
    pub fn guard_stats(&self) -> GuardStats {
        self.guard.stats()
    }

    /// The abort, once the mission aborted (while landing or after).
    pub fn abort(&self) -> Option<&Abort> {
        match &self.phase {
            Phase::Landing { abort, .. } => abort.as_ref(),
            Phase::Aborted(a) => Some(a),
            _ => None,
        }
    }

    pub fn is_finished(&self) -> bool {
        matches!(self.phase, Phase::Done | Phase::Aborted(_))
    }

    /// True while drones may be in the air (take-off to the end of landing).
    pub fn airborne(&self) -> bool {
        !matches!(self.phase, Phase::Start | Phase::Done | Phase::Aborted(_))
    }

    /// Land now for `abort` (an operator's Ctrl-C, a fleet error). From the
    /// ground the mission just ends; while landing it keeps landing (the
    /// first reason is kept); after the end nothing changes.
    pub fn interrupt(&mut self, abort: Abort) -> Action<'_> {
        match &mut self.phase {
            Phase::Start => {
                self.phase = Phase::Aborted(abort);
                Action::Wait
            }
            Phase::Landing { abort: a, .. } => {
                if a.is_none() {
                    *a = Some(abort);
                }
                Action::Wait
            }
            Phase::Done | Phase::Aborted(_) => Action::Wait,
            _ => self.land_for(abort),
        }
    }

    /// The motors were cut at any height (second Ctrl-C): the mission ends.
    pub fn stopped(&mut self, abort: Abort) {
        self.streaming = false;
        self.phase = Phase::Aborted(abort);
    }

    fn land_for(&mut self, abort: Abort) -> Action<'_> {
        self.phase = Phase::Landing {
            since_s: abort.at_s,
            abort: Some(abort),
        };
        self.streaming = false;
        Action::Land {
            duration_s: self.cfg.land_s,
        }
    }

    fn fail(&mut self, now_s: f64, drone: Option<usize>, reason: AbortReason) -> Action<'_> {
        self.land_for(Abort::new(now_s, drone, reason))
    }

    /// The first reason this telemetry must end the flight, if any.
    fn check(
        &mut self,
        tel: &[DroneTelemetry],
        now_s: f64,
    ) -> Option<(Option<usize>, AbortReason)> {
        if tel.len() != self.starts_m.len() {
            return Some((
                None,
                AbortReason::BadTelemetry(format!(
                    "{} drones reported, {} expected",
                    tel.len(),
                    self.starts_m.len()
                )),
            ));
        }
        for (i, d) in tel.iter().enumerate() {
            if let Some(f) = d.fault {
                return Some((Some(i), AbortReason::Fault(f)));
            }
            if !d
                .pos_m
                .iter()
                .chain(d.vel_mps.iter())
                .all(|v| v.is_finite())
            {
                return Some((
                    Some(i),
                    AbortReason::BadTelemetry("non-finite position or velocity".into()),
                ));
            }
            if d.age_s.is_nan() || d.age_s > self.cfg.max_telemetry_age_s {
                return Some((
                    Some(i),
                    AbortReason::StaleTelemetry {
                        age_s: d.age_s,
                        limit_s: self.cfg.max_telemetry_age_s,
                    },
                ));
            }
        }
        let a = &self.scene.arena;
        let m = self.cfg.arena_breach_m;
        for (i, d) in tel.iter().enumerate() {
            let p = d.pos_m;
            if p.x < a.min[0] - m
                || p.x > a.max[0] + m
                || p.y < a.min[1] - m
                || p.y > a.max[1] + m
                || p.z > a.ceiling
            {
                return Some((
                    Some(i),
                    AbortReason::LeftArena {
                        pos_m: [p.x, p.y, p.z],
                    },
                ));
            }
        }
        let policy = self.cfg.battery;
        for (i, (d, w)) in tel.iter().zip(&mut self.batteries).enumerate() {
            if let Some((filtered_v, for_s)) = w.update(d.battery_v, now_s, &policy) {
                return Some((
                    Some(i),
                    AbortReason::LowBattery {
                        filtered_v,
                        threshold_v: policy.land_below_v,
                        for_s,
                    },
                ));
            }
        }
        if let Some(age_s) = self.obstacle_source.age_s(now_s) {
            if age_s.is_nan() || age_s > self.cfg.max_obstacle_age_s {
                return Some((
                    None,
                    AbortReason::StaleObstacles {
                        age_s,
                        limit_s: self.cfg.max_obstacle_age_s,
                    },
                ));
            }
        }
        None
    }

    /// One tick: telemetry of every drone (index 0 the leader) at `now_s`.
    pub fn tick(&mut self, tel: &[DroneTelemetry], now_s: f64) -> Action<'_> {
        if self.airborne() && !matches!(self.phase, Phase::Landing { .. }) {
            if let Some((drone, reason)) = self.check(tel, now_s) {
                return self.fail(now_s, drone, reason);
            }
        }
        match self.phase.clone() {
            Phase::Start => {
                // Nothing takes off on bad telemetry (a fault, a stale or
                // slow link, a wrong count).
                if let Some((drone, reason)) = self.check(tel, now_s) {
                    self.phase = Phase::Aborted(Abort::new(now_s, drone, reason));
                    return Action::Wait;
                }
                if let Some((i, distance_m)) = self.misplaced(tel) {
                    self.phase = Phase::Aborted(Abort::new(
                        now_s,
                        Some(i),
                        AbortReason::NotAtStart {
                            distance_m,
                            limit_m: self.cfg.start_tolerance_m,
                        },
                    ));
                    return Action::Wait;
                }
                self.phase = Phase::TakingOff { since_s: now_s };
                Action::TakeOff {
                    height_m: self.scene.altitude,
                    duration_s: self.cfg.takeoff_s,
                }
            }
            Phase::TakingOff { since_s } => {
                let up = tel.iter().all(|d| {
                    (d.pos_m.z - self.scene.altitude).abs() < 0.1 && d.vel_mps.norm() < 0.3
                });
                if now_s - since_s >= self.cfg.takeoff_s && up {
                    self.phase = Phase::Cruise { since_s: now_s };
                    return self.control_tick(tel, now_s);
                }
                if now_s - since_s > self.cfg.takeoff_s + TAKEOFF_GRACE_S {
                    return self.fail(now_s, None, AbortReason::TakeoffFailed);
                }
                Action::Wait
            }
            Phase::Cruise { since_s } => {
                let goal = self.scene.goal_at(now_s);
                let leader = Vector2::new(tel[0].pos_m.x, tel[0].pos_m.y);
                if (leader - goal).norm() <= self.cfg.goal_tolerance_m {
                    self.reached_at_s = Some(now_s);
                    self.phase = Phase::Settle { since_s: now_s };
                    self.settle_best_m = f64::INFINITY;
                    self.settle_progress_s = now_s;
                } else if now_s - since_s > self.cfg.cruise_timeout_s {
                    let limit_s = self.cfg.cruise_timeout_s;
                    return self.fail(now_s, None, AbortReason::CruiseTimeout { limit_s });
                }
                self.control_tick(tel, now_s)
            }
            Phase::Settle { since_s } => {
                let settled = self.out.ref_pos_m.len() == tel.len()
                    && tel
                        .iter()
                        .zip(&self.out.ref_pos_m)
                        .all(|(d, t)| (d.pos_m - t).norm() < self.cfg.settle_tolerance_m)
                    && self.at_rest(tel)
                    && self.on_slots();
                // Past the settle time, followers still closing in on their
                // slots are waited for (up to `MAX_SETTLE_S`); once none has
                // made progress for `SETTLE_PATIENCE_S` the swarm lands.
                let lag: f64 = self.out.stretch_m.iter().skip(1).sum();
                if lag < self.settle_best_m - SETTLE_PROGRESS_M {
                    self.settle_best_m = lag;
                    self.settle_progress_s = now_s;
                }
                let waited = now_s - since_s;
                let gave_up = waited > self.settle_timeout_s
                    && (now_s - self.settle_progress_s > SETTLE_PATIENCE_S
                        || waited > MAX_SETTLE_S);
                if settled || gave_up {
                    // Bring every drone to rest where its landing will
                    // end on its reference (see `SwarmController::hold_tick`).
                    self.phase = Phase::Hold { since_s: now_s };
                    return self.hold_tick(tel, now_s);
                }
                self.control_tick(tel, now_s)
            }
            Phase::Hold { since_s } => {
                let held = self.out.ref_pos_m.len() == tel.len()
                    && tel
                        .iter()
                        .zip(&self.out.ref_pos_m)
                        .all(|(d, h)| (d.pos_m.xy() - h.xy()).norm() < HOLD_TOLERANCE_M);
                if (held && self.at_rest(tel)) || now_s - since_s > self.cfg.hold_timeout_s {
                    self.phase = Phase::Landing {
                        since_s: now_s,
                        abort: None,
                    };
                    self.streaming = false;
                    return Action::Land {
                        duration_s: self.cfg.land_s,
                    };
                }
                self.hold_tick(tel, now_s)
            }
            Phase::Landing { since_s, abort } => {
                // The drones fly their own landing; bad telemetry now only
                // means waiting out the landing time.
                let down = tel.len() == self.starts_m.len()
                    && tel.iter().all(|d| d.pos_m.z < DOWN_M || d.fault.is_some());
                if down || now_s - since_s > self.cfg.land_s + LANDING_GRACE_S {
                    self.phase = match abort {
                        Some(a) => Phase::Aborted(a),
                        None => Phase::Done,
                    };
                    return Action::MotorsOff;
                }
                Action::Wait
            }
            Phase::Done | Phase::Aborted(_) => Action::Wait,
        }
    }

    /// Every follower's reference on its slot (within `ON_SLOT_M`).
    /// (One that cannot get there — a slot outside the fence or taken — is
    /// given up on when the followers stop making progress: see `Settle`.)
    fn on_slots(&self) -> bool {
        self.out
            .stretch_m
            .iter()
            .skip(1)
            .all(|lag| *lag < ON_SLOT_M)
    }

    /// Every drone slower than the settle speed (horizontally).
    fn at_rest(&self, tel: &[DroneTelemetry]) -> bool {
        tel.iter()
            .all(|d| d.vel_mps.xy().norm() < self.cfg.settle_speed_mps)
    }

    fn control_tick(&mut self, tel: &[DroneTelemetry], now_s: f64) -> Action<'_> {
        self.drive(tel, now_s, false)
    }

    fn hold_tick(&mut self, tel: &[DroneTelemetry], now_s: f64) -> Action<'_> {
        self.drive(tel, now_s, true)
    }

    /// One controller tick (`hold`: the pre-landing hold), its setpoints
    /// through the guard.
    fn drive(&mut self, tel: &[DroneTelemetry], now_s: f64, hold: bool) -> Action<'_> {
        let dt_s = match self.last_tick_s {
            Some(t) if now_s > t => now_s - t,
            _ => 1.0 / self.cfg.control_hz,
        };
        self.last_tick_s = Some(now_s);
        let agent = |d: &DroneTelemetry| AgentState {
            pos_m: d.pos_m,
            vel_mps: d.vel_mps,
        };
        self.followers.clear();
        self.followers.extend(tel[1..].iter().map(agent));
        self.obstacle_source
            .obstacles_at(now_s, &mut self.obstacles);
        let input = TickInput {
            t_s: now_s,
            dt_s,
            leader: agent(&tel[0]),
            followers: &self.followers,
            goal_m: self.scene.goal_at(now_s),
            obstacles: &self.obstacles,
            arena: &self.scene.arena,
        };
        if hold {
            self.controller.hold_tick(&input, &mut self.out);
        } else {
            self.controller.tick(&input, &mut self.out);
        }
        let valid = self.out.targets_m.len() == tel.len()
            && self
                .out
                .targets_m
                .iter()
                .all(|t| t.iter().all(|v| v.is_finite()));
        if !valid {
            // Never send a NaN: land where the drones are.
            return self.fail(now_s, None, AbortReason::NoValidSetpoint);
        }
        if !self.streaming {
            self.guard.begin(tel.iter().map(|d| d.pos_m));
            self.streaming = true;
        }
        self.targets.clear();
        self.targets.extend_from_slice(&self.out.targets_m);
        if let Err(e) = self.guard.apply(&mut self.targets, dt_s) {
            return self.fail(now_s, None, AbortReason::Guard(e));
        }
        self.setpoints.clear();
        self.setpoints
            .extend(self.targets.iter().map(|t| Setpoint::Position {
                pos_m: *t,
                yaw_rad: 0.0,
            }));
        Action::Stream(&self.setpoints)
    }
}

/// Settling goes on past its time while the followers' total slot lag keeps
/// shrinking by this much (m) within `SETTLE_PATIENCE_S` (s), for at most
/// `MAX_SETTLE_S` (s) in all.
const SETTLE_PROGRESS_M: f64 = 0.05;
const SETTLE_PATIENCE_S: f64 = 2.0;
const MAX_SETTLE_S: f64 = 30.0;

/// A held drone counts as in place this close to its hold point (m).
const HOLD_TOLERANCE_M: f64 = 0.05;
/// A follower's reference is on its slot this close to it (m): the landing
/// bound less what the hold may leave, so a follower that lands where it
/// was held is within `report::LANDING_SLOT_M` of its slot.
const ON_SLOT_M: f64 = crate::report::LANDING_SLOT_M - HOLD_TOLERANCE_M;

#[cfg(test)]
mod tests;
