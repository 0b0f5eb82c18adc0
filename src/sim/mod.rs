//! The quadrotor simulator with Crazyflie fidelity: the cf2x model in both of
//! gym-pybullet-drones' physics modes, its DSL PID controller, an onboard
//! commander with the firmware's setpoint handling and safety, contacts and
//! world queries, and the checks against the peer (`sim validate`, `sim
//! bench`). Pure core: every time is passed in (only `bench` reads a clock, to
//! time itself); stepping does not allocate. It never talks to a radio or
//! reads files (the command layer parses traces from text).
//!
//! Use: build a [`SimSwarm`] (or one [`SimDrone`]) with a [`SimConfig`],
//! send each drone [`Setpoint`](crate::setpoint::Setpoint)s or
//! [`HighLevel`](crate::setpoint::HighLevel) commands with the current time,
//! and call `step(now_s)` once per physics step (1 / physics_hz):
//!
//! ```
//! use impedancegpt::setpoint::HighLevel;
//! use impedancegpt::sim::{DroneStatus, SimConfig, SimDrone};
//! use nalgebra::Vector3;
//!
//! let cfg = SimConfig::default(); // pyb physics, 240 Hz physics and control
//! let mut drone = SimDrone::new(Vector3::zeros(), &cfg);
//! drone.send_high_level(HighLevel::Takeoff { height_m: 1.0, duration_s: 2.0 }, 0.0)?;
//! let dt_s = drone.dt_s();
//! for k in 0..(3.0 / dt_s) as usize {
//!     drone.step(k as f64 * dt_s)?;
//! }
//! assert_eq!(drone.status(), DroneStatus::Flying);
//! assert!((drone.state().pos_m.z - 1.0).abs() < 0.05);
//! # Ok::<(), impedancegpt::sim::SimError>(())
//! ```

pub mod bench;
pub mod commander;
pub mod drone;
pub mod peer;
pub mod pid;
pub mod planner;
pub mod quadrotor;
pub mod swarm;
pub mod trace;
pub mod validate;
pub mod world;

pub use commander::DroneStatus;
pub use drone::SimDrone;
pub use quadrotor::{Cf2x, DroneState, Physics};
pub use swarm::SimSwarm;
pub use world::{Clearances, Contact, World};

/// How a simulation runs. The controller runs every physics_hz / ctrl_hz
/// physics steps (240/240 for missions, as the real attitude loop runs fast;
/// 240/48 only to match the peer).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SimConfig {
    pub physics: Physics,
    pub physics_hz: u32,
    pub ctrl_hz: u32,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            physics: Physics::Pyb,
            physics_hz: 240,
            ctrl_hz: 240,
        }
    }
}

impl SimConfig {
    /// Rates that make sense: physics_hz ≥ 1, ctrl_hz ≥ 1 dividing it.
    pub fn check(&self) -> Result<(), SimError> {
        if self.physics_hz == 0 || self.ctrl_hz == 0 {
            return Err(SimError::InvalidConfig("rates must be at least 1 Hz"));
        }
        if self.ctrl_hz > self.physics_hz || self.physics_hz % self.ctrl_hz != 0 {
            return Err(SimError::InvalidConfig("ctrl_hz must divide physics_hz"));
        }
        Ok(())
    }
}

/// What can go wrong in the simulator.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// A step would have made the state non-finite; it was not taken and the
    /// drone is marked crashed (its last finite state is kept).
    #[error("the simulation diverged at t = {t_s} s; the drone is marked crashed")]
    Diverged { t_s: f64 },
    /// As `Diverged`, for drone `drone` of a swarm.
    #[error("drone {drone} diverged at t = {t_s} s and is marked crashed")]
    DroneDiverged { drone: usize, t_s: f64 },
    /// A command with non-finite numbers or a bad duration (ignored).
    #[error("invalid command: {0}")]
    InvalidCommand(&'static str),
    #[error("invalid simulator configuration: {0}")]
    InvalidConfig(&'static str),
}
