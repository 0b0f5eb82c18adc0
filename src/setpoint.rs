//! The commands a drone accepts, exactly the kinds a real Crazyflie accepts
//! over the radio (crazyflie-lib's commander and high-level commander), shared
//! by the controller that produces them, the simulated onboard commander that
//! executes them and the radio fleet that sends them. World frame, SI units,
//! radians (degrees only inside the radio driver). Types only.

use nalgebra::Vector3;

/// A low-level setpoint, streamed at a fixed rate. A real Crazyflie holds the
/// last one and applies its safety timeouts when the stream stops.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Setpoint {
    /// Go to / hold a position (world, m) with a yaw (rad).
    Position { pos_m: Vector3<f64>, yaw_rad: f64 },
    /// Fly a velocity in the world frame (m/s) with a yaw rate (rad/s).
    VelocityWorld {
        vel_mps: Vector3<f64>,
        yaw_rate_radps: f64,
    },
    /// Motors off now (crazyflie-lib `setpoint_stop`).
    Stop,
}

/// A high-level command (crazyflie-lib's high-level commander): the drone
/// plans and flies a smooth trajectory itself.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HighLevel {
    Takeoff {
        height_m: f64,
        duration_s: f64,
    },
    GoTo {
        pos_m: Vector3<f64>,
        yaw_rad: f64,
        duration_s: f64,
    },
    Land {
        height_m: f64,
        duration_s: f64,
    },
    Stop,
}

/// What the host's controller must model of a drone's onboard position
/// controller: the integral of its horizontal position error. A position
/// setpoint carries no velocity feed-forward, so in a long cruise the drone
/// trails its setpoint, an integral winds up and the drone overshoots where
/// the setpoint stops. The controller integrates the same error from the
/// telemetry and sends each setpoint `per_s` × its estimate short of the
/// reference. This is a property of the fleet, not a tuning constant: the
/// simulator's DSL PID has one (`sim::pid::ONBOARD_INTEGRAL`); the Crazyflie
/// firmware's position PID has none horizontally (its x/y ki is 0), so real
/// drones get [`OnboardIntegral::NONE`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OnboardIntegral {
    /// Pull per unit of integrated error, I/P of the onboard PID (1/s).
    pub per_s: f64,
    /// The onboard clip of the integral, per axis (m·s).
    pub clip_m_s: f64,
}

impl OnboardIntegral {
    /// No position integral: setpoints are the references themselves.
    pub const NONE: OnboardIntegral = OnboardIntegral {
        per_s: 0.0,
        clip_m_s: 0.0,
    };

    /// Finite and non-negative.
    pub fn is_valid(&self) -> bool {
        self.per_s.is_finite()
            && self.per_s >= 0.0
            && self.clip_m_s.is_finite()
            && self.clip_m_s >= 0.0
    }
}

impl Setpoint {
    /// True when every number in the setpoint is finite: no NaN reaches a drone.
    pub fn is_finite(&self) -> bool {
        match self {
            Setpoint::Position { pos_m, yaw_rad } => {
                pos_m.iter().all(|v| v.is_finite()) && yaw_rad.is_finite()
            }
            Setpoint::VelocityWorld {
                vel_mps,
                yaw_rate_radps,
            } => vel_mps.iter().all(|v| v.is_finite()) && yaw_rate_radps.is_finite(),
            Setpoint::Stop => true,
        }
    }
}
