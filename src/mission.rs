//! The mission: a pure state machine (take-off → cruise → settle → hold →
//! land → done, or → abort and land) that turns telemetry and the time into
//! fleet actions, flying the swarm controller (`crate::control`) during cruise with
//! the retrieved parameters; and the synchronous runner that drives it
//! against any [`Fleet`] at a fixed control rate, recording the trajectory.
//! The same state machine will drive real Crazyflies through an async runner;
//! it never touches the physics, a clock or the radio itself.

use crate::control::{obstacle_views, AgentState, ControlConfig, ObstacleView, SwarmController};
use crate::control::{TickInput, TickOutput};
use crate::fleet::{DroneTelemetry, Fleet, FleetError};
use crate::params::ImpedanceParams;
use crate::report::{Role, Sample, Trajectory};
use crate::scene::{v2, Scene};
use crate::setpoint::Setpoint;
use nalgebra::{Vector2, Vector3};

/// Timing and tolerances of a mission.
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
    /// Cruise longer than this aborts the mission (s).
    pub cruise_timeout_s: f64,
    /// After the leader arrives, followers get this long to reach their slots.
    pub settle_timeout_s: f64,
    /// Drones count as settled within this distance of their references (m)
    pub settle_tolerance_m: f64,
    /// … and below this horizontal speed (m/s); landing starts from rest.
    pub settle_speed_mps: f64,
    /// Before landing, the drones are held still for at most this long (s)
    /// to come to rest where their landing ends on their references.
    pub hold_timeout_s: f64,
}

impl Default for MissionConfig {
    fn default() -> Self {
        MissionConfig {
            control_hz: 48.0,
            takeoff_s: 3.0,
            land_s: 3.0,
            goal_tolerance_m: 0.1,
            cruise_timeout_s: 60.0,
            settle_timeout_s: 4.0,
            settle_tolerance_m: 0.15,
            settle_speed_mps: 0.1,
            hold_timeout_s: 2.0,
        }
    }
}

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
        abort: Option<String>,
    },
    Done,
    Aborted(String),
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
    Land {
        duration_s: f64,
    },
    EmergencyStop,
}

#[derive(Debug, thiserror::Error)]
pub enum MissionError {
    #[error("cannot set up the controller: {0}")]
    Control(#[from] crate::control::ControlError),
    #[error("the control rate must be a positive number of Hz, found {0}")]
    Rate(f64),
}

/// The mission state machine. Drone 0 is the leader.
pub struct Mission {
    scene: Scene,
    cfg: MissionConfig,
    controller: SwarmController,
    phase: Phase,
    starts_m: Vec<Vector3<f64>>,
    followers: Vec<AgentState>,
    obstacles: Vec<ObstacleView>,
    out: TickOutput,
    setpoints: Vec<Setpoint>,
    reached_at_s: Option<f64>,
    last_tick_s: Option<f64>,
}

impl Mission {
    pub fn new(
        scene: &Scene,
        params: ImpedanceParams,
        cfg: MissionConfig,
        control: ControlConfig,
    ) -> Result<Mission, MissionError> {
        if !(cfg.control_hz.is_finite() && cfg.control_hz > 0.0) {
            return Err(MissionError::Rate(cfg.control_hz));
        }
        let control = ControlConfig {
            control_hz: cfg.control_hz,
            ..control
        };
        let n = scene.swarm.followers as usize;
        let controller = SwarmController::new(params, n, control, v2(scene.start), scene.altitude)?;
        let starts_m = controller
            .start_positions(&scene.arena)
            .into_iter()
            .map(|p| Vector3::new(p.x, p.y, 0.0))
            .collect();
        Ok(Mission {
            scene: scene.clone(),
            cfg,
            controller,
            phase: Phase::Start,
            starts_m,
            followers: Vec::with_capacity(n),
            obstacles: Vec::new(),
            out: TickOutput::default(),
            setpoints: Vec::with_capacity(n + 1),
            reached_at_s: None,
            last_tick_s: None,
        })
    }

    /// Where the drones stand before take-off, [leader, followers…].
    pub fn start_positions(&self) -> &[Vector3<f64>] {
        &self.starts_m
    }

    pub fn phase(&self) -> &Phase {
        &self.phase
    }

    pub fn config(&self) -> &MissionConfig {
        &self.cfg
    }

    /// When the leader first came within the goal tolerance (mission time).
    pub fn reached_goal_at_s(&self) -> Option<f64> {
        self.reached_at_s
    }

    /// The controller's targets of the last cruise tick, [leader, followers…].
    pub fn targets_m(&self) -> &[Vector3<f64>] {
        &self.out.targets_m
    }

    /// Obstacle-link deflections of the last cruise tick, per drone.
    pub fn deflections_m(&self) -> &[f64] {
        &self.out.deflection_m
    }

    pub fn is_finished(&self) -> bool {
        matches!(self.phase, Phase::Done | Phase::Aborted(_))
    }

    fn abort(&mut self, now_s: f64, reason: String) -> Action<'_> {
        self.phase = Phase::Landing {
            since_s: now_s,
            abort: Some(reason),
        };
        Action::Land {
            duration_s: self.cfg.land_s,
        }
    }

    /// One tick: telemetry of every drone (index 0 the leader) at `now_s`.
    pub fn tick(&mut self, tel: &[DroneTelemetry], now_s: f64) -> Action<'_> {
        let finite = tel.iter().all(|d| {
            d.pos_m
                .iter()
                .chain(d.vel_mps.iter())
                .all(|v| v.is_finite())
        });
        let in_air = !matches!(self.phase, Phase::Start | Phase::Landing { .. });
        if tel.len() != self.starts_m.len() || !finite {
            if matches!(self.phase, Phase::Landing { .. } | Phase::Aborted(_)) {
                self.phase = Phase::Aborted("telemetry lost or not finite".into());
                return Action::EmergencyStop;
            }
            return self.abort(now_s, "telemetry lost or not finite".into());
        }
        if in_air {
            if let Some(i) = tel.iter().position(|d| !d.healthy) {
                let role = if i == 0 {
                    "the leader".into()
                } else {
                    format!("follower {i}")
                };
                return self.abort(now_s, format!("{role} crashed, collided or lost its link"));
            }
        }
        match self.phase.clone() {
            Phase::Start => {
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
                if now_s - since_s > self.cfg.takeoff_s + 5.0 {
                    return self.abort(now_s, "take-off did not reach the flight altitude".into());
                }
                Action::Wait
            }
            Phase::Cruise { since_s } => {
                let goal = self.scene.goal_at(now_s);
                let leader = Vector2::new(tel[0].pos_m.x, tel[0].pos_m.y);
                if (leader - goal).norm() <= self.cfg.goal_tolerance_m {
                    self.reached_at_s = Some(now_s);
                    self.phase = Phase::Settle { since_s: now_s };
                } else if now_s - since_s > self.cfg.cruise_timeout_s {
                    return self.abort(
                        now_s,
                        format!(
                            "the leader did not reach the goal within {} s",
                            self.cfg.cruise_timeout_s
                        ),
                    );
                }
                self.control_tick(tel, now_s)
            }
            Phase::Settle { since_s } => {
                let settled = self.out.ref_pos_m.len() == tel.len()
                    && tel
                        .iter()
                        .zip(&self.out.ref_pos_m)
                        .all(|(d, t)| (d.pos_m - t).norm() < self.cfg.settle_tolerance_m)
                    && self.at_rest(tel);
                if settled || now_s - since_s > self.cfg.settle_timeout_s {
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
                    return self.land(now_s);
                }
                self.hold_tick(tel, now_s)
            }
            Phase::Landing { since_s, abort } => {
                let down = tel.iter().all(|d| d.pos_m.z < 0.05);
                if down || now_s - since_s > self.cfg.land_s + 3.0 {
                    self.phase = match abort {
                        Some(reason) => Phase::Aborted(reason),
                        None => Phase::Done,
                    };
                    // Motors off once down (or after the landing time).
                    return Action::EmergencyStop;
                }
                Action::Wait
            }
            Phase::Done | Phase::Aborted(_) => Action::Wait,
        }
    }

    /// Every drone slower than the settle speed (horizontally).
    fn at_rest(&self, tel: &[DroneTelemetry]) -> bool {
        tel.iter()
            .all(|d| d.vel_mps.xy().norm() < self.cfg.settle_speed_mps)
    }

    fn land(&mut self, now_s: f64) -> Action<'_> {
        self.phase = Phase::Landing {
            since_s: now_s,
            abort: None,
        };
        Action::Land {
            duration_s: self.cfg.land_s,
        }
    }

    fn control_tick(&mut self, tel: &[DroneTelemetry], now_s: f64) -> Action<'_> {
        self.drive(tel, now_s, false)
    }

    fn hold_tick(&mut self, tel: &[DroneTelemetry], now_s: f64) -> Action<'_> {
        self.drive(tel, now_s, true)
    }

    /// One controller tick (`hold`: the pre-landing hold) and its setpoints.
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
        obstacle_views(&self.scene, now_s, &mut self.obstacles);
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
        self.setpoints.clear();
        for t in &self.out.targets_m {
            self.setpoints.push(Setpoint::Position {
                pos_m: *t,
                yaw_rad: 0.0,
            });
        }
        if self.setpoints.len() != tel.len() || !self.setpoints.iter().all(Setpoint::is_finite) {
            // Never send a NaN: hold where the drones are and land.
            return self.abort(now_s, "the controller produced no valid setpoint".into());
        }
        Action::Stream(&self.setpoints)
    }
}

/// A held drone counts as in place this close to its hold point (m).
const HOLD_TOLERANCE_M: f64 = 0.05;

/// What a run of the mission produced.
#[derive(Debug)]
pub struct RunOutcome {
    pub trajectory: Trajectory,
    pub reached_goal_at_s: Option<f64>,
    /// Why the mission aborted (None when it completed).
    pub abort: Option<String>,
    /// Mission time when the run ended (s).
    pub end_s: f64,
}

/// Drive `mission` against `fleet` as fast as the fleet allows (the simulator
/// steps its physics between ticks), one tick per 1/control_hz, recording
/// every drone at every tick. A fleet error (a diverged simulation, a lost
/// link) stops the drones and is returned with the trajectory so far.
pub fn run_sync(
    mission: &mut Mission,
    fleet: &mut dyn Fleet,
) -> Result<RunOutcome, (FleetError, Box<RunOutcome>)> {
    let n = fleet.len();
    let roles = (0..n)
        .map(|i| if i == 0 { Role::Leader } else { Role::Follower })
        .collect();
    let dt = 1.0 / mission.config().control_hz;
    let max_s = mission.config().takeoff_s
        + 5.0
        + mission.config().cruise_timeout_s
        + mission.config().settle_timeout_s
        + mission.config().hold_timeout_s
        + mission.config().land_s
        + 5.0;
    let mut traj = Trajectory::with_capacity(roles, (max_s / dt) as usize + 2);
    let mut tel = Vec::with_capacity(n);
    let mut k: u64 = 0;
    let result = loop {
        let t = k as f64 * dt;
        if let Err(e) = fleet.telemetry(&mut tel) {
            break Err(e);
        }
        let action = mission.tick(&tel, t);
        let applied = match action {
            Action::Wait => Ok(()),
            Action::TakeOff {
                height_m,
                duration_s,
            } => fleet.take_off(height_m, duration_s),
            Action::Stream(sps) => fleet.send_setpoints(sps),
            Action::Land { duration_s } => fleet.land(duration_s),
            Action::EmergencyStop => fleet.emergency_stop(),
        };
        if let Err(e) = applied {
            break Err(e);
        }
        record(&mut traj, mission, &tel, t);
        if mission.is_finished() {
            break Ok(());
        }
        if t > max_s {
            break Err(FleetError::Invalid(format!(
                "the mission did not end within {max_s:.0} s"
            )));
        }
        k += 1;
        if let Err(e) = fleet.wait_until(k as f64 * dt) {
            break Err(e);
        }
    };
    let outcome = |traj: Trajectory, abort: Option<String>| RunOutcome {
        trajectory: traj,
        reached_goal_at_s: mission.reached_goal_at_s(),
        abort,
        end_s: k as f64 * dt,
    };
    match result {
        Ok(()) => {
            let abort = match mission.phase() {
                Phase::Aborted(r) => Some(r.clone()),
                _ => None,
            };
            Ok(outcome(traj, abort))
        }
        Err(e) => {
            let _ = fleet.emergency_stop();
            let reason = e.to_string();
            Err((e, Box::new(outcome(traj, Some(reason)))))
        }
    }
}

fn record(traj: &mut Trajectory, mission: &Mission, tel: &[DroneTelemetry], t_s: f64) {
    let targets = mission.targets_m();
    let defl = mission.deflections_m();
    let cruising = matches!(
        mission.phase(),
        Phase::Cruise { .. } | Phase::Settle { .. } | Phase::Hold { .. }
    );
    for (i, d) in tel.iter().enumerate() {
        let sp = if cruising {
            targets.get(i).copied()
        } else {
            None
        }
        .unwrap_or(d.pos_m);
        traj.push(
            i,
            Sample {
                t_s,
                pos_m: [d.pos_m.x, d.pos_m.y, d.pos_m.z],
                vel_mps: [d.vel_mps.x, d.vel_mps.y, d.vel_mps.z],
                setpoint_m: [sp.x, sp.y, sp.z],
                deflection_m: if cruising {
                    defl.get(i).copied().unwrap_or(0.0)
                } else {
                    0.0
                },
            },
        );
    }
}
