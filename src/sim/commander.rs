//! The simulated drone's onboard commander: what a Crazyflie's firmware does
//! with the commands it receives before its controller sees them. It holds
//! the last low-level [`Setpoint`] (with the firmware's watchdog: no setpoint
//! for 500 ms → level out and hold height; for 2 s → motors off and locked),
//! flies [`HighLevel`] commands along planned trajectories (as the high-level
//! commander does; `go_to`/`land` need a flying drone, `land` ends with the
//! motors off), and watches for a tumble (tilt > 60° for 1 s → crashed).
//! Its output is a [`Reference`] for the controller. Pure: every time is
//! passed in; it never runs the controller or the physics.

use super::pid::PidTarget;
use super::planner::{TrajPoint, Trajectory};
use super::quadrotor::DroneState;
use super::SimError;
use crate::setpoint::{HighLevel, Setpoint};
use nalgebra::Vector3;

/// No setpoint for this long: level out and hold height (firmware
/// COMMANDER_WDT_TIMEOUT_STABILIZE).
pub const WATCHDOG_LEVEL_S: f64 = 0.5;
/// No setpoint for this long: motors off, locked (COMMANDER_WDT_TIMEOUT_SHUTDOWN).
pub const WATCHDOG_SHUTDOWN_S: f64 = 2.0;
/// Tilt beyond this for [`TUMBLE_TIME_S`] is a crash.
pub const TUMBLE_TILT_RAD: f64 = std::f64::consts::FRAC_PI_3;
/// cos([`TUMBLE_TILT_RAD`]).
const TUMBLE_COS_TILT: f64 = 0.5;
pub const TUMBLE_TIME_S: f64 = 1.0;
/// How far the velocity-mode reference may run ahead of the drone.
pub const VELOCITY_LEASH_M: f64 = 0.3;

/// What the drone is doing, as its firmware would report it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DroneStatus {
    /// Motors off (on the ground, or falling after a stop); accepts commands.
    Idle,
    /// Motors on, following setpoints or a trajectory.
    Flying,
    /// The watchdog shut the motors off; commands are ignored until reset.
    Locked,
    /// Tumbled (or the simulation diverged); commands are ignored until reset.
    Crashed,
}

/// What the controller should do this control step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reference {
    /// Motors off.
    Off,
    /// Track a position (with velocity feed-forward) and attitude.
    Track(PidTarget),
    /// Level out: roll = pitch = 0, hold height and yaw.
    Level { z_m: f64, yaw_rad: f64 },
}

#[derive(Debug, Clone, Copy)]
struct VelocityRef {
    pos_m: Vector3<f64>,
    yaw_rad: f64,
    t_s: f64,
}

#[derive(Debug, Clone, Copy)]
enum Source {
    Nothing,
    Stream {
        setpoint: Setpoint,
        received_s: f64,
        vel_ref: Option<VelocityRef>,
    },
    Trajectory {
        traj: Trajectory,
        landing: bool,
    },
}

/// The commander's state.
#[derive(Debug, Clone)]
pub struct Commander {
    status: DroneStatus,
    source: Source,
    last_target: Option<PidTarget>,
    tumble_since_s: Option<f64>,
}

impl Default for Commander {
    fn default() -> Self {
        Commander {
            status: DroneStatus::Idle,
            source: Source::Nothing,
            last_target: None,
            tumble_since_s: None,
        }
    }
}

impl Commander {
    pub fn status(&self) -> DroneStatus {
        self.status
    }

    /// Back to a fresh, idle drone (the firmware after a reboot).
    pub fn reset(&mut self) {
        *self = Commander::default();
    }

    /// The simulation failed: treat it as a crash.
    pub fn mark_crashed(&mut self) {
        self.status = DroneStatus::Crashed;
        self.source = Source::Nothing;
    }

    fn motors_off(&mut self, status: DroneStatus) {
        self.status = status;
        self.source = Source::Nothing;
        self.last_target = None;
    }

    fn accepts_commands(&self) -> bool {
        matches!(self.status, DroneStatus::Idle | DroneStatus::Flying)
    }

    /// A low-level setpoint arrives at `now_s`. Any setpoint but Stop starts
    /// the motors of an idle drone and pre-empts a running trajectory.
    pub fn on_setpoint(
        &mut self,
        sp: Setpoint,
        now_s: f64,
        state: &DroneState,
    ) -> Result<(), SimError> {
        if !sp.is_finite() || !now_s.is_finite() {
            return Err(SimError::InvalidCommand("setpoint or time is not finite"));
        }
        if !self.accepts_commands() {
            return Ok(());
        }
        if sp == Setpoint::Stop {
            self.motors_off(DroneStatus::Idle);
            return Ok(());
        }
        let vel_ref = match (sp, self.source) {
            (
                Setpoint::VelocityWorld { .. },
                Source::Stream {
                    vel_ref: Some(v), ..
                },
            ) => Some(v),
            (Setpoint::VelocityWorld { .. }, _) => {
                let from = self.current_point(now_s, state);
                Some(VelocityRef {
                    pos_m: from.pos_m,
                    yaw_rad: from.yaw_rad,
                    t_s: now_s,
                })
            }
            _ => None,
        };
        self.status = DroneStatus::Flying;
        self.source = Source::Stream {
            setpoint: sp,
            received_s: now_s,
            vel_ref,
        };
        Ok(())
    }

    /// A high-level command arrives at `now_s`.
    pub fn on_high_level(
        &mut self,
        cmd: HighLevel,
        now_s: f64,
        state: &DroneState,
    ) -> Result<(), SimError> {
        // (goal or None for "straight up/down to height_m", yaw, height, duration, landing)
        let (goal, yaw, height_m, duration_s, landing) = match cmd {
            HighLevel::Stop => {
                if self.accepts_commands() {
                    self.motors_off(DroneStatus::Idle);
                }
                return Ok(());
            }
            HighLevel::Takeoff {
                height_m,
                duration_s,
            } => (None, None, height_m, duration_s, false),
            HighLevel::GoTo {
                pos_m,
                yaw_rad,
                duration_s,
            } => (Some(pos_m), Some(yaw_rad), 0.0, duration_s, false),
            HighLevel::Land {
                height_m,
                duration_s,
            } => (None, None, height_m, duration_s, true),
        };
        let numbers_ok = goal.is_none_or(|p| p.iter().all(|v| v.is_finite()))
            && yaw.is_none_or(f64::is_finite)
            && height_m.is_finite()
            && now_s.is_finite()
            && duration_s.is_finite();
        if !numbers_ok || duration_s <= 0.0 {
            return Err(SimError::InvalidCommand(
                "high-level command needs finite numbers and a duration > 0",
            ));
        }
        let takeoff = matches!(cmd, HighLevel::Takeoff { .. });
        // As the firmware's planner: go_to and land need a flying drone.
        if !self.accepts_commands() || (!takeoff && self.status != DroneStatus::Flying) {
            return Ok(());
        }
        let from = self.current_point(now_s, state);
        let to = goal.unwrap_or(Vector3::new(from.pos_m.x, from.pos_m.y, height_m));
        let traj = Trajectory::plan(&from, to, yaw.unwrap_or(from.yaw_rad), now_s, duration_s);
        self.status = DroneStatus::Flying;
        self.source = Source::Trajectory { traj, landing };
        Ok(())
    }

    /// Where a new plan starts: the running trajectory's point, else the drone.
    fn current_point(&self, now_s: f64, state: &DroneState) -> TrajPoint {
        match (&self.source, self.status) {
            (Source::Trajectory { traj, .. }, DroneStatus::Flying) => traj.eval(now_s),
            _ => TrajPoint {
                pos_m: state.pos_m,
                vel_mps: if self.status == DroneStatus::Flying {
                    state.vel_mps
                } else {
                    Vector3::zeros()
                },
                acc_mps2: Vector3::zeros(),
                yaw_rad: self.last_target.map_or(state.rpy_rad().z, |t| t.rpy_rad.z),
                yaw_rate_radps: 0.0,
            },
        }
    }

    /// The controller's reference at `now_s` (called once per control step).
    pub fn reference(&mut self, now_s: f64, state: &DroneState) -> Reference {
        if self.status != DroneStatus::Flying {
            return Reference::Off;
        }
        let target = match &mut self.source {
            Source::Nothing => return Reference::Off,
            Source::Trajectory { traj, landing } => {
                if *landing && now_s >= traj.end_s() {
                    self.motors_off(DroneStatus::Idle);
                    return Reference::Off;
                }
                let p = traj.eval(now_s);
                PidTarget {
                    pos_m: p.pos_m,
                    vel_mps: p.vel_mps,
                    rpy_rad: Vector3::new(0.0, 0.0, p.yaw_rad),
                    rpy_rates_radps: Vector3::new(0.0, 0.0, p.yaw_rate_radps),
                }
            }
            Source::Stream {
                setpoint,
                received_s,
                vel_ref,
            } => {
                let age_s = now_s - *received_s;
                if age_s > WATCHDOG_SHUTDOWN_S {
                    self.motors_off(DroneStatus::Locked);
                    return Reference::Off;
                }
                if age_s > WATCHDOG_LEVEL_S {
                    let last = self
                        .last_target
                        .unwrap_or(PidTarget::hold(state.pos_m, state.rpy_rad().z));
                    if let Some(v) = vel_ref {
                        *v = VelocityRef {
                            pos_m: Vector3::new(state.pos_m.x, state.pos_m.y, last.pos_m.z),
                            yaw_rad: last.rpy_rad.z,
                            t_s: now_s,
                        };
                    }
                    return Reference::Level {
                        z_m: last.pos_m.z,
                        yaw_rad: last.rpy_rad.z,
                    };
                }
                match (*setpoint, vel_ref) {
                    (Setpoint::Position { pos_m, yaw_rad }, _) => PidTarget::hold(pos_m, yaw_rad),
                    (
                        Setpoint::VelocityWorld {
                            vel_mps,
                            yaw_rate_radps,
                        },
                        Some(v),
                    ) => {
                        // The firmware's velocity mode feeds the velocity to its velocity
                        // loop. The DSL PID has none (its velocity term has no integral and
                        // would leave a steady error), so velocity mode carries a reference
                        // position along at the commanded velocity and gives the velocity
                        // as feed-forward; the reference stays within a leash of the drone
                        // so that a blocked drone does not wind up a large position error.
                        let dt = (now_s - v.t_s).max(0.0);
                        let ahead = v.pos_m + vel_mps * dt - state.pos_m;
                        let n = ahead.norm();
                        let ahead = if n > VELOCITY_LEASH_M {
                            ahead * (VELOCITY_LEASH_M / n)
                        } else {
                            ahead
                        };
                        v.pos_m = state.pos_m + ahead;
                        v.yaw_rad = super::pid::wrap_pi(v.yaw_rad + yaw_rate_radps * dt);
                        v.t_s = now_s;
                        PidTarget {
                            pos_m: v.pos_m,
                            vel_mps,
                            rpy_rad: Vector3::new(0.0, 0.0, v.yaw_rad),
                            rpy_rates_radps: Vector3::new(0.0, 0.0, yaw_rate_radps),
                        }
                    }
                    _ => PidTarget::hold(state.pos_m, state.rpy_rad().z),
                }
            }
        };
        self.last_target = Some(target);
        Reference::Track(target)
    }

    /// Called after each physics step: a flying drone tilted beyond 60° for
    /// 1 s has crashed.
    pub fn check_tumble(&mut self, now_s: f64, state: &DroneState) {
        if self.status != DroneStatus::Flying || state.cos_tilt() >= TUMBLE_COS_TILT {
            self.tumble_since_s = None;
            return;
        }
        let since = *self.tumble_since_s.get_or_insert(now_s);
        if now_s - since >= TUMBLE_TIME_S {
            self.motors_off(DroneStatus::Crashed);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hover() -> DroneState {
        DroneState::at_rest(Vector3::new(0.0, 0.0, 1.0))
    }

    fn pos_sp(x: f64) -> Setpoint {
        Setpoint::Position {
            pos_m: Vector3::new(x, 0.0, 1.0),
            yaw_rad: 0.0,
        }
    }

    #[test]
    fn watchdog_levels_out_then_locks() {
        let mut c = Commander::default();
        let s = hover();
        c.on_setpoint(pos_sp(0.5), 0.0, &s).unwrap();
        assert!(matches!(c.reference(0.4, &s), Reference::Track(_)));
        match c.reference(0.6, &s) {
            Reference::Level { z_m, .. } => assert_eq!(z_m, 1.0),
            r => panic!("expected level-out, got {r:?}"),
        }
        assert_eq!(c.status(), DroneStatus::Flying);
        assert_eq!(c.reference(2.1, &s), Reference::Off);
        assert_eq!(c.status(), DroneStatus::Locked);
        c.on_setpoint(pos_sp(0.0), 2.2, &s).unwrap();
        assert_eq!(c.status(), DroneStatus::Locked, "locked until reset");
        c.reset();
        assert_eq!(c.status(), DroneStatus::Idle);
    }

    #[test]
    fn a_fresh_setpoint_ends_the_level_out() {
        let mut c = Commander::default();
        let s = hover();
        c.on_setpoint(pos_sp(0.5), 0.0, &s).unwrap();
        assert!(matches!(c.reference(1.0, &s), Reference::Level { .. }));
        c.on_setpoint(pos_sp(0.7), 1.5, &s).unwrap();
        match c.reference(1.6, &s) {
            Reference::Track(t) => assert_eq!(t.pos_m.x, 0.7),
            r => panic!("{r:?}"),
        }
    }

    #[test]
    fn velocity_mode_carries_a_leashed_reference() {
        let mut c = Commander::default();
        let s = hover();
        let sp = Setpoint::VelocityWorld {
            vel_mps: Vector3::new(1.0, 0.0, 0.0),
            yaw_rate_radps: 0.0,
        };
        c.on_setpoint(sp, 0.0, &s).unwrap();
        let Reference::Track(t) = c.reference(0.1, &s) else {
            panic!()
        };
        assert!((t.pos_m.x - 0.1).abs() < 1e-12 && t.vel_mps.x == 1.0);
        c.on_setpoint(sp, 0.4, &s).unwrap();
        let Reference::Track(t) = c.reference(0.45, &s) else {
            panic!()
        };
        // The drone did not move: the reference stops at the leash.
        assert!((t.pos_m - s.pos_m).norm() <= VELOCITY_LEASH_M + 1e-12);
    }

    #[test]
    fn go_to_needs_a_flying_drone_and_land_switches_the_motors_off() {
        let mut c = Commander::default();
        let ground = DroneState::at_rest(Vector3::zeros());
        let go = HighLevel::GoTo {
            pos_m: Vector3::new(1.0, 0.0, 1.0),
            yaw_rad: 0.0,
            duration_s: 2.0,
        };
        c.on_high_level(go, 0.0, &ground).unwrap();
        assert_eq!(c.status(), DroneStatus::Idle);
        c.on_high_level(
            HighLevel::Takeoff {
                height_m: 1.0,
                duration_s: 2.0,
            },
            0.0,
            &ground,
        )
        .unwrap();
        assert_eq!(c.status(), DroneStatus::Flying);
        let Reference::Track(t) = c.reference(2.0, &ground) else {
            panic!()
        };
        assert!((t.pos_m.z - 1.0).abs() < 1e-12);
        // Trajectories feed the watchdog: no timeout long after the last command.
        assert!(matches!(c.reference(10.0, &ground), Reference::Track(_)));
        c.on_high_level(
            HighLevel::Land {
                height_m: 0.0,
                duration_s: 2.0,
            },
            10.0,
            &hover(),
        )
        .unwrap();
        assert!(matches!(c.reference(11.0, &hover()), Reference::Track(_)));
        assert_eq!(c.reference(12.0, &ground), Reference::Off);
        assert_eq!(c.status(), DroneStatus::Idle);
    }

    #[test]
    fn tumbling_for_a_second_is_a_crash() {
        let mut c = Commander::default();
        let mut s = hover();
        c.on_setpoint(pos_sp(0.0), 0.0, &s).unwrap();
        s.quat = nalgebra::UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 1.2);
        c.check_tumble(0.1, &s);
        c.check_tumble(0.9, &s);
        assert_eq!(c.status(), DroneStatus::Flying);
        c.check_tumble(1.1, &s);
        assert_eq!(c.status(), DroneStatus::Crashed);
    }

    #[test]
    fn non_finite_commands_are_refused() {
        let mut c = Commander::default();
        let s = hover();
        let bad = Setpoint::Position {
            pos_m: Vector3::new(f64::NAN, 0.0, 1.0),
            yaw_rad: 0.0,
        };
        assert!(c.on_setpoint(bad, 0.0, &s).is_err());
        let bad = HighLevel::Takeoff {
            height_m: 1.0,
            duration_s: 0.0,
        };
        assert!(c.on_high_level(bad, 0.0, &s).is_err());
        assert_eq!(c.status(), DroneStatus::Idle);
    }
}
