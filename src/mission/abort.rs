//! Why a mission stopped early: a typed [`Abort`] (when, which drone, why)
//! that every runner, report and exit code reads the same way. Types and
//! their wording only.

use crate::fleet::DroneFault;

/// A mission that landed (or stopped) before finishing, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Abort {
    /// Mission time when it was decided (s).
    pub at_s: f64,
    /// The drone that caused it (0 the leader), when one did.
    pub drone: Option<usize>,
    pub reason: AbortReason,
}

/// What went wrong.
#[derive(Debug, Clone, PartialEq)]
pub enum AbortReason {
    /// The operator asked to land (first Ctrl-C).
    Interrupted,
    /// The operator asked for an emergency stop (second Ctrl-C): motors cut.
    EmergencyStop,
    /// A drone reports a fault (collision, crash, lock, lost link).
    Fault(DroneFault),
    /// A drone's telemetry is older than the limit.
    StaleTelemetry { age_s: f64, limit_s: f64 },
    /// Telemetry of the wrong size or with non-finite numbers.
    BadTelemetry(String),
    /// A drone's filtered battery voltage stayed below the threshold.
    LowBattery {
        filtered_v: f64,
        threshold_v: f64,
        for_s: f64,
    },
    /// A drone's measured position left the arena (or rose above the ceiling).
    LeftArena { pos_m: [f64; 3] },
    /// A drone is not where the mission places it before take-off.
    NotAtStart { distance_m: f64, limit_m: f64 },
    /// The live obstacle feed went silent.
    StaleObstacles { age_s: f64, limit_s: f64 },
    /// The take-off did not reach the flight altitude in time.
    TakeoffFailed,
    /// The leader did not reach the goal within the cruise limit.
    CruiseTimeout { limit_s: f64 },
    /// The controller produced a non-finite or mis-sized setpoint.
    NoValidSetpoint,
    /// The host-side guard could not make the setpoints safe.
    Guard(String),
    /// The mission did not end within its overall time limit.
    Overrun { limit_s: f64 },
    /// The fleet failed (a diverged simulation, a radio error).
    Fleet(String),
}

impl Abort {
    pub fn new(at_s: f64, drone: Option<usize>, reason: AbortReason) -> Abort {
        Abort {
            at_s,
            drone,
            reason,
        }
    }

    /// True when the motors were cut instead of a landing.
    pub fn stopped_motors(&self) -> bool {
        matches!(self.reason, AbortReason::EmergencyStop)
    }

    /// One line, naming drones by their role ("follower 2").
    pub fn describe(&self) -> String {
        self.describe_with(&[])
    }

    /// One line, naming drone i by `names[i]` where given (a URI, a name).
    pub fn describe_with(&self, names: &[String]) -> String {
        let who = self.drone.map(|i| {
            let role = role_name(i);
            match names.get(i) {
                Some(n) if !n.is_empty() && *n != role => format!("{role} ({n})"),
                _ => role,
            }
        });
        let what = match &self.reason {
            AbortReason::Interrupted => "interrupted by the operator (Ctrl-C)".to_string(),
            AbortReason::EmergencyStop => {
                "emergency stop by the operator (second Ctrl-C): motors cut".to_string()
            }
            AbortReason::Fault(f) => f.to_string(),
            AbortReason::StaleTelemetry { age_s, limit_s } => format!(
                "telemetry is {:.0} ms old (limit {:.0} ms)",
                age_s * 1e3,
                limit_s * 1e3
            ),
            AbortReason::BadTelemetry(m) => format!("bad telemetry: {m}"),
            AbortReason::LowBattery {
                filtered_v,
                threshold_v,
                for_s,
            } => format!(
                "battery low: {filtered_v:.2} V (filtered) below {threshold_v:.2} V for {for_s:.1} s"
            ),
            AbortReason::LeftArena { pos_m } => format!(
                "left the arena at ({:.2}, {:.2}, {:.2}) m",
                pos_m[0], pos_m[1], pos_m[2]
            ),
            AbortReason::NotAtStart {
                distance_m,
                limit_m,
            } => format!(
                "stands {distance_m:.2} m from its start position (limit {limit_m:.2} m): place it there"
            ),
            AbortReason::StaleObstacles { age_s, limit_s } => format!(
                "the obstacle feed is {age_s:.2} s old (limit {limit_s:.2} s)"
            ),
            AbortReason::TakeoffFailed => "the take-off did not reach the flight altitude".into(),
            AbortReason::CruiseTimeout { limit_s } => {
                format!("the leader did not reach the goal within {limit_s} s")
            }
            AbortReason::NoValidSetpoint => "the controller produced no valid setpoint".into(),
            AbortReason::Guard(m) => format!("the setpoint guard refused: {m}"),
            AbortReason::Overrun { limit_s } => {
                format!("the mission did not end within {limit_s:.0} s")
            }
            AbortReason::Fleet(m) => format!("the fleet failed: {m}"),
        };
        // "the leader's telemetry is …", "follower 2 lost its radio link".
        let possessive = matches!(
            self.reason,
            AbortReason::StaleTelemetry { .. } | AbortReason::LowBattery { .. }
        );
        match who {
            Some(w) if possessive => format!("{w}'s {what} at t = {:.2} s", self.at_s),
            Some(w) => format!("{w} {what} at t = {:.2} s", self.at_s),
            None => format!("{what} at t = {:.2} s", self.at_s),
        }
    }
}

impl std::fmt::Display for Abort {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.describe())
    }
}

/// "the leader" / "follower i" (drone index 0 is the leader).
pub fn role_name(drone: usize) -> String {
    if drone == 0 {
        "the leader".into()
    } else {
        format!("follower {drone}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_the_drone_and_the_time() {
        let a = Abort::new(12.345, Some(2), AbortReason::Fault(DroneFault::LinkLost));
        assert_eq!(
            a.describe(),
            "follower 2 lost its radio link at t = 12.35 s"
        );
        let names = vec!["a".into(), "b".into(), "radio://0/80/2M/E7E7E7E703".into()];
        assert_eq!(
            a.describe_with(&names),
            "follower 2 (radio://0/80/2M/E7E7E7E703) lost its radio link at t = 12.35 s"
        );
        let s = Abort::new(
            1.0,
            Some(0),
            AbortReason::StaleTelemetry {
                age_s: 0.42,
                limit_s: 0.3,
            },
        );
        assert_eq!(
            s.describe(),
            "the leader's telemetry is 420 ms old (limit 300 ms) at t = 1.00 s"
        );
        assert!(Abort::new(0.0, None, AbortReason::EmergencyStop).stopped_motors());
    }
}
