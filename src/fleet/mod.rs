//! The fleet: the drones the mission flies, behind one trait so that the same
//! mission loop drives the simulator (`sim::SimFleet`) and real Crazyflies
//! over the radio (`crazyflie::CrazyflieFleet`). A fleet takes commands of
//! the kinds a Crazyflie accepts (`crate::setpoint`), reports telemetry (with
//! its age, the battery and any fault), and says what the host must model
//! of its drones' onboard controller. Every method returns at once: commands
//! are queued, never awaited. Time is the runner's: the synchronous runner
//! steps the simulator with [`Fleet::advance_to`]; the real-time runner sleeps
//! on the wall clock and calls it too (a no-op for real drones, whose time
//! passes on its own). The mission never calls the physics or the radio.

pub mod crazyflie;
pub mod sim;

use crate::setpoint::{OnboardIntegral, Setpoint};
use nalgebra::Vector3;
use serde::Serialize;

/// What a fleet reports about one drone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DroneTelemetry {
    pub pos_m: Vector3<f64>,
    pub vel_mps: Vector3<f64>,
    /// How old this sample is (s): 0 in the simulator; for a real drone the
    /// time since its last state-estimate packet arrived.
    pub age_s: f64,
    /// Battery voltage (V), where the drone reports one.
    pub battery_v: Option<f64>,
    /// What is wrong with the drone; None while it is healthy.
    pub fault: Option<DroneFault>,
}

impl DroneTelemetry {
    /// A fresh, healthy sample with no battery reading.
    pub fn at(pos_m: Vector3<f64>, vel_mps: Vector3<f64>) -> Self {
        DroneTelemetry {
            pos_m,
            vel_mps,
            age_s: 0.0,
            battery_v: None,
            fault: None,
        }
    }

    pub fn healthy(&self) -> bool {
        self.fault.is_none()
    }
}

/// Why a drone can no longer fly the mission.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DroneFault {
    /// It touched an obstacle or another drone (the simulator's contacts).
    Collided,
    /// Its firmware (or the simulator) reports a crash.
    Crashed,
    /// Tilted over (the firmware's tumble detector).
    Tumbled,
    /// Its firmware locked it (setpoint watchdog, emergency stop): motors off
    /// until a reboot.
    Locked,
    /// Its radio link dropped.
    LinkLost,
    /// Its simulation became non-finite.
    Diverged,
}

impl std::fmt::Display for DroneFault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            DroneFault::Collided => "collided",
            DroneFault::Crashed => "crashed",
            DroneFault::Tumbled => "tumbled",
            DroneFault::Locked => "was locked by its firmware",
            DroneFault::LinkLost => "lost its radio link",
            DroneFault::Diverged => "diverged in the simulation",
        })
    }
}

#[derive(Debug, thiserror::Error)]
pub enum FleetError {
    /// A drone's simulation diverged (NaN state): a failed run, not a panic.
    #[error("drone {drone}: the simulation diverged at t = {t_s:.3} s")]
    Diverged { drone: usize, t_s: f64 },
    /// The fleet cannot talk to a drone (radio link lost, timeouts).
    #[error("{name}: {message}")]
    Link { name: String, message: String },
    #[error("{0}")]
    Invalid(String),
}

/// One drone's side of a flight, for the report (`fly`'s `"drones"`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DroneReport {
    /// The URI (or "sim:<index>" in the simulator).
    pub uri: String,
    pub name: String,
    /// Battery at take-off and at the end of the flight (V), where reported.
    pub battery_takeoff_v: Option<f64>,
    pub battery_landing_v: Option<f64>,
    /// How often its link dropped (0 or 1: a lost Crazyflie link is not
    /// reopened during a flight), and when (mission time, s).
    pub link_losses: u32,
    pub link_lost_at_s: Option<f64>,
    /// Age of its last telemetry sample when the flight ended (s).
    pub last_telemetry_age_s: Option<f64>,
}

/// The drones of one mission, index 0 the leader.
pub trait Fleet {
    /// Number of drones (leader included).
    fn len(&self) -> usize;
    /// True when the fleet has no drone.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// What the host's controller must model of the drones' onboard position
    /// controller (see [`OnboardIntegral`]).
    fn onboard_integral(&self) -> OnboardIntegral;
    /// Telemetry of every drone, into `out` (cleared first).
    fn telemetry(&mut self, out: &mut Vec<DroneTelemetry>) -> Result<(), FleetError>;
    /// High-level take-off of every drone to `height_m` over `duration_s`.
    fn take_off(&mut self, height_m: f64, duration_s: f64) -> Result<(), FleetError>;
    /// One low-level setpoint per drone (stream these at a fixed rate).
    fn send_setpoints(&mut self, setpoints: &[Setpoint]) -> Result<(), FleetError>;
    /// End the low-level stream and land every drone where it is, over
    /// `duration_s`, all at once (on a Crazyflie: `notify_setpoint_stop`
    /// immediately followed by a high-level land). No setpoint follows.
    fn land(&mut self, duration_s: f64) -> Result<(), FleetError>;
    /// After a landing: motors off on every drone (a high-level stop).
    fn motors_off(&mut self) -> Result<(), FleetError>;
    /// Motors off on every drone now, at any height (on a Crazyflie this
    /// latches: the drone needs a reboot).
    fn emergency_stop(&mut self) -> Result<(), FleetError>;
    /// Bring the fleet up to mission time `t_s`: the simulator steps its
    /// physics; a real fleet, whose time passes by itself, does nothing.
    fn advance_to(&mut self, t_s: f64) -> Result<(), FleetError>;
}
