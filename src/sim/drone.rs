//! One simulated Crazyflie: the cf2x model, the DSL PID controller and the
//! onboard commander, stepped together at the physics rate. Owns the control
//! decimation (the controller runs every physics_hz / ctrl_hz steps and its
//! command is held in between, as in the peer) and the divergence guard (a
//! step that would make a non-finite state is refused; the drone is marked
//! crashed and keeps its last finite state). Pure: time is passed in.

use super::commander::{Commander, DroneStatus, Reference};
use super::pid::DslPid;
use super::quadrotor::{Cf2x, DroneState, Quadrotor};
use super::{SimConfig, SimError};
use crate::setpoint::{HighLevel, Setpoint};
use nalgebra::Vector3;

/// A simulated drone. Create it, send it commands, call [`SimDrone::step`]
/// once per physics step with the current time.
#[derive(Debug, Clone)]
pub struct SimDrone {
    model: Quadrotor,
    pid: DslPid,
    commander: Commander,
    rpm: [f64; 4],
    /// Physics steps until the next control step (0: this one).
    ctrl_countdown: u32,
    ctrl_every: u32,
    dt_s: f64,
    ctrl_dt_s: f64,
    /// Whether the controller ran (motors on) at the last control step.
    pid_active: bool,
}

impl SimDrone {
    /// A drone at rest, level, motors off (Idle) at `pos_m` (in the air it
    /// falls until a command arrives: send a Position setpoint for `pos_m`
    /// before the first step to start it hovering there). See
    /// [`SimConfig::check`] for the rates; out-of-range rates are clamped
    /// (physics_hz ≥ 1, control every ⌊physics_hz / ctrl_hz⌋ ≥ 1 steps).
    pub fn new(pos_m: Vector3<f64>, cfg: &SimConfig) -> Self {
        let params = Cf2x::default();
        let physics_hz = cfg.physics_hz.max(1);
        let ctrl_every = (physics_hz / cfg.ctrl_hz.max(1)).max(1);
        let dt_s = 1.0 / f64::from(physics_hz);
        SimDrone {
            model: Quadrotor::new(params, cfg.physics, DroneState::at_rest(pos_m)),
            pid: DslPid::for_missions(&params),
            commander: Commander::default(),
            rpm: [0.0; 4],
            ctrl_countdown: 0,
            ctrl_every,
            dt_s,
            ctrl_dt_s: dt_s * f64::from(ctrl_every),
            pid_active: false,
        }
    }

    /// Send a low-level setpoint at `now_s` (stream these; the watchdog
    /// levels the drone out after 0.5 s without one and locks it after 2 s).
    /// Err only for a non-finite setpoint, which is ignored.
    pub fn send_setpoint(&mut self, sp: Setpoint, now_s: f64) -> Result<(), SimError> {
        self.commander.on_setpoint(sp, now_s, self.model.state())
    }

    /// Send a high-level command at `now_s`; the drone plans and flies it.
    /// Err only for non-finite numbers or a duration ≤ 0 (then ignored).
    pub fn send_high_level(&mut self, cmd: HighLevel, now_s: f64) -> Result<(), SimError> {
        self.commander.on_high_level(cmd, now_s, self.model.state())
    }

    /// One physics step of 1/physics_hz starting at `now_s`. On a control
    /// step the commander and controller run first. A step that would make
    /// the state non-finite is not taken: Err(Diverged), drone crashed.
    pub fn step(&mut self, now_s: f64) -> Result<(), SimError> {
        if self.ctrl_countdown == 0 {
            self.control(now_s);
            self.ctrl_countdown = self.ctrl_every;
        }
        self.ctrl_countdown -= 1;
        let before = *self.model.state();
        self.model.step(&self.rpm, self.dt_s);
        if !self.model.state().is_finite() {
            self.model.set_state(before);
            self.commander.mark_crashed();
            self.rpm = [0.0; 4];
            return Err(SimError::Diverged { t_s: now_s });
        }
        self.commander
            .check_tumble(now_s + self.dt_s, self.model.state());
        Ok(())
    }

    fn control(&mut self, now_s: f64) {
        let reference = self.commander.reference(now_s, self.model.state());
        let state = *self.model.state();
        let active = reference != Reference::Off;
        if active && !self.pid_active {
            // Fresh integrators on arming (last_rpy = now: no derivative kick).
            self.pid.reset(state.rpy_rad());
        }
        self.pid_active = active;
        let rpm = match reference {
            Reference::Off => [0.0; 4],
            Reference::Track(t) => self.pid.compute(self.ctrl_dt_s, &state, &t),
            Reference::Level { z_m, yaw_rad } => {
                self.pid.compute_level(self.ctrl_dt_s, &state, z_m, yaw_rad)
            }
        };
        self.rpm = if rpm.iter().all(|r| r.is_finite()) {
            rpm
        } else {
            [0.0; 4]
        };
    }

    pub fn state(&self) -> &DroneState {
        self.model.state()
    }
    pub fn status(&self) -> DroneStatus {
        self.commander.status()
    }
    /// The motor command being applied (RPM).
    pub fn motor_rpm(&self) -> [f64; 4] {
        self.rpm
    }
    /// The physics step (s).
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// Back to a fresh drone at rest at `pos_m`, Idle (a reboot: clears
    /// Locked and Crashed).
    pub fn reset(&mut self, pos_m: Vector3<f64>) {
        self.model.set_state(DroneState::at_rest(pos_m));
        self.commander.reset();
        self.pid.reset(Vector3::zeros());
        self.rpm = [0.0; 4];
        self.ctrl_countdown = 0;
        self.pid_active = false;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fly(
        d: &mut SimDrone,
        from_s: f64,
        to_s: f64,
        mut each: impl FnMut(&mut SimDrone, f64),
    ) -> f64 {
        let mut t = from_s;
        while t < to_s - 1e-12 {
            each(d, t);
            d.step(t).unwrap();
            t += d.dt_s();
        }
        t
    }

    #[test]
    fn takes_off_goes_to_and_lands() {
        let mut d = SimDrone::new(Vector3::zeros(), &SimConfig::default());
        d.send_high_level(
            HighLevel::Takeoff {
                height_m: 1.0,
                duration_s: 2.0,
            },
            0.0,
        )
        .unwrap();
        let t = fly(&mut d, 0.0, 3.0, |_, _| {});
        assert!(
            (d.state().pos_m - Vector3::new(0.0, 0.0, 1.0)).norm() < 0.05,
            "{:?}",
            d.state().pos_m
        );
        let goal = Vector3::new(1.0, -0.5, 1.2);
        d.send_high_level(
            HighLevel::GoTo {
                pos_m: goal,
                yaw_rad: 0.5,
                duration_s: 3.0,
            },
            t,
        )
        .unwrap();
        let t = fly(&mut d, t, t + 4.0, |_, _| {});
        assert!(
            (d.state().pos_m - goal).norm() < 0.05,
            "{:?}",
            d.state().pos_m
        );
        assert!((d.state().rpy_rad().z - 0.5).abs() < 0.05);
        d.send_high_level(
            HighLevel::Land {
                height_m: 0.0,
                duration_s: 3.0,
            },
            t,
        )
        .unwrap();
        fly(&mut d, t, t + 4.0, |_, _| {});
        assert_eq!(d.status(), DroneStatus::Idle);
        assert!(d.state().pos_m.z < 0.02);
    }

    #[test]
    fn streaming_position_setpoints_are_tracked_and_silence_locks() {
        let mut d = SimDrone::new(Vector3::new(0.0, 0.0, 0.0), &SimConfig::default());
        let target = Vector3::new(0.3, 0.2, 0.8);
        let sp = Setpoint::Position {
            pos_m: target,
            yaw_rad: 0.0,
        };
        let t = fly(&mut d, 0.0, 4.0, |d, t| d.send_setpoint(sp, t).unwrap());
        assert!(
            (d.state().pos_m - target).norm() < 0.03,
            "{:?}",
            d.state().pos_m
        );
        // Silence: the drone levels out and holds its height first…
        let t = fly(&mut d, t, t + 1.5, |_, _| {});
        assert_eq!(d.status(), DroneStatus::Flying);
        assert!((d.state().pos_m.z - target.z).abs() < 0.05);
        // …then the motors stop and it falls, locked.
        fly(&mut d, t, t + 2.0, |_, _| {});
        assert_eq!(d.status(), DroneStatus::Locked);
        assert_eq!(d.motor_rpm(), [0.0; 4]);
        assert_eq!(d.state().pos_m.z, 0.0);
    }

    #[test]
    fn velocity_setpoints_move_the_drone() {
        let mut d = SimDrone::new(Vector3::new(0.0, 0.0, 1.0), &SimConfig::default());
        let hold = Setpoint::Position {
            pos_m: Vector3::new(0.0, 0.0, 1.0),
            yaw_rad: 0.0,
        };
        let t = fly(&mut d, 0.0, 1.0, |d, t| d.send_setpoint(hold, t).unwrap());
        let sp = Setpoint::VelocityWorld {
            vel_mps: Vector3::new(0.5, 0.0, 0.0),
            yaw_rate_radps: 0.0,
        };
        fly(&mut d, t, t + 3.0, |d, t| d.send_setpoint(sp, t).unwrap());
        assert!(
            (d.state().vel_mps.x - 0.5).abs() < 0.05,
            "{:?}",
            d.state().vel_mps
        );
        assert!(d.state().pos_m.x > 1.2);
    }

    #[test]
    fn stop_cuts_the_motors() {
        let mut d = SimDrone::new(Vector3::new(0.0, 0.0, 1.0), &SimConfig::default());
        let sp = Setpoint::Position {
            pos_m: Vector3::new(0.0, 0.0, 1.0),
            yaw_rad: 0.0,
        };
        let t = fly(&mut d, 0.0, 0.5, |d, t| d.send_setpoint(sp, t).unwrap());
        d.send_setpoint(Setpoint::Stop, t).unwrap();
        fly(&mut d, t, t + 1.0, |_, _| {});
        assert_eq!(d.status(), DroneStatus::Idle);
        assert_eq!(d.state().pos_m.z, 0.0);
    }

    #[test]
    fn control_at_the_physics_rate_has_no_chatter() {
        // At 48 Hz the peer's attitude loop chatters (~1 rad/s); at 240 Hz it is calm.
        let calm = |ctrl_hz| {
            let cfg = SimConfig {
                ctrl_hz,
                ..SimConfig::default()
            };
            let mut d = SimDrone::new(Vector3::new(0.0, 0.0, 1.0), &cfg);
            let sp = Setpoint::Position {
                pos_m: Vector3::new(0.2, 0.0, 1.0),
                yaw_rad: 0.0,
            };
            let mut worst: f64 = 0.0;
            fly(&mut d, 0.0, 5.0, |d, t| {
                d.send_setpoint(sp, t).unwrap();
                if t > 3.0 {
                    worst = worst.max(d.state().ang_vel_radps.norm());
                }
            });
            worst
        };
        assert!(calm(240) < 0.05, "{}", calm(240));
        assert!(calm(48) > 0.3, "{}", calm(48));
    }
}
