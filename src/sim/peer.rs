//! The peer's own flight loop (gym-pybullet-drones' CtrlAviary + DSLPIDControl):
//! at each control step the controller sees the true state and a target, and
//! its command is held for the physics sub-steps of that control step. No
//! commander, no watchdog: this is what `sim validate` and `sim bench` fly.
//! Pure and allocation-free.

use super::pid::{DslPid, PidTarget};
use super::quadrotor::{Cf2x, DroneState, Physics, Quadrotor};

/// One drone flown the peer's way.
#[derive(Debug, Clone)]
pub struct PeerFlight {
    pub model: Quadrotor,
    pub pid: DslPid,
    /// The command being held.
    pub rpm: [f64; 4],
    substeps: u32,
    dt_s: f64,
    ctrl_dt_s: f64,
}

impl PeerFlight {
    /// A fresh drone in `state` (the peer's reset: zero integrators).
    /// `substeps` ≥ 1 physics steps of 1/`physics_hz` per control step.
    pub fn new(
        params: Cf2x,
        physics: Physics,
        state: DroneState,
        physics_hz: u32,
        substeps: u32,
    ) -> Self {
        let dt_s = 1.0 / f64::from(physics_hz.max(1));
        let substeps = substeps.max(1);
        PeerFlight {
            model: Quadrotor::new(params, physics, state),
            pid: DslPid::new(&params),
            rpm: [0.0; 4],
            substeps,
            dt_s,
            ctrl_dt_s: dt_s * f64::from(substeps),
        }
    }

    /// The controller's command for `target` from the current state, held
    /// from now on.
    pub fn command(&mut self, target: &PidTarget) {
        let state = *self.model.state();
        self.rpm = self.pid.compute(self.ctrl_dt_s, &state, target);
    }

    /// One physics sub-step with the held command.
    pub fn physics_step(&mut self) {
        self.model.step(&self.rpm, self.dt_s);
    }

    /// One control step: command, then hold it for the sub-steps.
    pub fn control_step(&mut self, target: &PidTarget) {
        self.command(target);
        for _ in 0..self.substeps {
            self.physics_step();
        }
    }

    pub fn state(&self) -> &DroneState {
        self.model.state()
    }
    pub fn substeps(&self) -> u32 {
        self.substeps
    }
}
