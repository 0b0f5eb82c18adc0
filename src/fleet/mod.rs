//! The fleet: the drones the mission flies, behind one trait so that the same
//! mission loop drives the simulator (`sim::SimFleet`) and real Crazyflies
//! over the radio. A fleet takes commands of the kinds a Crazyflie accepts
//! (`crate::setpoint`), reports telemetry, and owns time: the simulator steps
//! its physics up to the requested time, a real fleet sleeps until it. The
//! mission never calls the physics directly.

pub mod sim;

use crate::setpoint::Setpoint;
use nalgebra::Vector3;

/// What a fleet reports about one drone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DroneTelemetry {
    pub pos_m: Vector3<f64>,
    pub vel_mps: Vector3<f64>,
    /// False when the drone crashed, collided, lost its link or was locked
    /// by its watchdog: the mission must abort.
    pub healthy: bool,
}

#[derive(Debug, thiserror::Error)]
pub enum FleetError {
    /// A drone's simulation diverged (NaN state): a failed run, not a panic.
    #[error("drone {drone}: the simulation diverged at t = {t_s:.3} s")]
    Diverged { drone: usize, t_s: f64 },
    /// The fleet cannot talk to a drone (radio link lost, timeouts).
    #[error("drone {drone}: {message}")]
    Link { drone: usize, message: String },
    #[error("{0}")]
    Invalid(String),
}

/// The drones of one mission, index 0 the leader.
pub trait Fleet {
    /// Number of drones (leader included).
    fn len(&self) -> usize;
    /// True when the fleet has no drone.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// The fleet's clock (s since the mission started).
    fn now_s(&self) -> f64;
    /// Telemetry of every drone, into `out` (cleared first).
    fn telemetry(&mut self, out: &mut Vec<DroneTelemetry>) -> Result<(), FleetError>;
    /// High-level take-off of every drone to `height_m` over `duration_s`.
    fn take_off(&mut self, height_m: f64, duration_s: f64) -> Result<(), FleetError>;
    /// One low-level setpoint per drone (stream these at a fixed rate).
    fn send_setpoints(&mut self, setpoints: &[Setpoint]) -> Result<(), FleetError>;
    /// High-level landing of every drone where it is, over `duration_s`.
    fn land(&mut self, duration_s: f64) -> Result<(), FleetError>;
    /// Motors off on every drone, now.
    fn emergency_stop(&mut self) -> Result<(), FleetError>;
    /// Let time pass until `t_s` (the simulator steps its physics).
    fn wait_until(&mut self, t_s: f64) -> Result<(), FleetError>;
}
