//! `sim validate`'s three checks of the model and controller against a
//! reference trace (docs/sim-reference.md): one-step transitions with the
//! hidden state rebuilt (teacher forcing), the controller replayed over the
//! recorded history, and the free-running closed loop compared statistically.
//! Pure: a parsed [`Trace`] in, a [`ValidationReport`] out.

use super::peer::PeerFlight;
use super::pid::{DslPid, PidTarget};
use super::quadrotor::{Physics, Quadrotor};
use super::trace::Trace;
use serde::Serialize;

/// Largest controller error allowed (RPM).
pub const CONTROLLER_TOLERANCE_RPM: f64 = 0.01;
/// The closed loop's RMS tracking error may differ from the trace's by this.
pub const RMS_TOLERANCE_M: f64 = 0.01;
/// The closed loop may stray this far from the recorded positions.
pub const MAX_DIFF_TOLERANCE_M: f64 = 0.05;

/// One-step tolerances (position m, velocity m/s) for a physics mode.
pub fn one_step_tolerances(physics: Physics) -> (f64, f64) {
    match physics {
        Physics::Dyn => (1e-6, 1e-5),
        Physics::Pyb => (1e-5, 1e-4),
    }
}

/// What `sim validate --json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct ValidationReport {
    pub physics: &'static str,
    pub entries: usize,
    pub transitions: usize,
    pub one_step_max_position_error_m: f64,
    pub one_step_max_velocity_error_mps: f64,
    pub one_step_max_ang_vel_error_radps: f64,
    pub one_step_position_tolerance_m: f64,
    pub one_step_velocity_tolerance_mps: f64,
    pub one_step_pass: bool,
    pub controller_max_rpm_error: f64,
    pub controller_tolerance_rpm: f64,
    pub controller_pass: bool,
    pub closed_loop_rms_tracking_error_m: f64,
    pub reference_rms_tracking_error_m: f64,
    pub closed_loop_max_position_diff_m: f64,
    pub closed_loop_pass: bool,
    pub pass: bool,
}

/// Run the three checks.
pub fn validate(trace: &Trace) -> ValidationReport {
    let (pos_tol, vel_tol) = one_step_tolerances(trace.physics);
    let (pos_e, vel_e, ang_e) = one_step(trace);
    let rpm_e = controller(trace);
    let (rms_sim, rms_ref, max_diff) = closed_loop(trace);
    let one_step_pass = pos_e <= pos_tol && vel_e <= vel_tol;
    let controller_pass = rpm_e <= CONTROLLER_TOLERANCE_RPM;
    let closed_loop_pass =
        (rms_sim - rms_ref).abs() <= RMS_TOLERANCE_M && max_diff < MAX_DIFF_TOLERANCE_M;
    ValidationReport {
        physics: match trace.physics {
            Physics::Dyn => "dyn",
            Physics::Pyb => "pyb",
        },
        entries: trace.steps.len(),
        transitions: trace.steps.len() - 1,
        one_step_max_position_error_m: pos_e,
        one_step_max_velocity_error_mps: vel_e,
        one_step_max_ang_vel_error_radps: ang_e,
        one_step_position_tolerance_m: pos_tol,
        one_step_velocity_tolerance_mps: vel_tol,
        one_step_pass,
        controller_max_rpm_error: rpm_e,
        controller_tolerance_rpm: CONTROLLER_TOLERANCE_RPM,
        controller_pass,
        closed_loop_rms_tracking_error_m: rms_sim,
        reference_rms_tracking_error_m: rms_ref,
        closed_loop_max_position_diff_m: max_diff,
        closed_loop_pass,
        pass: one_step_pass && controller_pass && closed_loop_pass,
    }
}

/// NaN-safe running maximum: a NaN error makes the maximum infinite.
fn worst(acc: f64, e: f64) -> f64 {
    if e.is_nan() {
        f64::INFINITY
    } else {
        acc.max(e)
    }
}

/// Largest position, velocity and angular-velocity errors over k → k+1.
fn one_step(trace: &Trace) -> (f64, f64, f64) {
    let dt = 1.0 / f64::from(trace.physics_hz);
    let (mut pe, mut ve, mut ae) = (0.0f64, 0.0f64, 0.0f64);
    for (k, w) in trace.steps.windows(2).enumerate() {
        let (from, to) = (&w[0], &w[1]);
        let mut m = if k == 0 {
            Quadrotor::new(trace.drone, trace.physics, from.state)
        } else {
            Quadrotor::from_observation(trace.drone, trace.physics, from.state, dt)
        };
        for _ in 0..trace.substeps() {
            m.step(&from.rpm, dt);
        }
        let s = m.state();
        pe = worst(pe, (s.pos_m - to.state.pos_m).norm());
        ve = worst(ve, (s.vel_mps - to.state.vel_mps).norm());
        ae = worst(ae, (s.ang_vel_radps - to.state.ang_vel_radps).norm());
    }
    (pe, ve, ae)
}

fn target(step: &super::trace::TraceStep) -> PidTarget {
    PidTarget {
        pos_m: step.target_pos_m,
        vel_mps: step.target_vel_mps,
        rpy_rad: step.target_rpy_rad,
        rpy_rates_radps: nalgebra::Vector3::zeros(),
    }
}

/// Largest difference between a fresh controller's commands and the trace's.
fn controller(trace: &Trace) -> f64 {
    let mut pid = DslPid::new(&trace.drone);
    let dt = 1.0 / f64::from(trace.ctrl_hz);
    trace.steps.iter().fold(0.0, |acc, s| {
        let rpm = pid.compute(dt, &s.state, &target(s));
        rpm.iter()
            .zip(s.rpm.iter())
            .fold(acc, |a, (x, y)| worst(a, (x - y).abs()))
    })
}

/// (our RMS tracking error, the trace's, our largest distance from the trace).
fn closed_loop(trace: &Trace) -> (f64, f64, f64) {
    let mut flight = PeerFlight::new(
        trace.drone,
        trace.physics,
        trace.initial,
        trace.physics_hz,
        trace.substeps(),
    );
    let (mut sq_sim, mut sq_ref, mut max_diff) = (0.0, 0.0, 0.0f64);
    for s in &trace.steps {
        let p = flight.state().pos_m;
        sq_sim += (p - s.target_pos_m).norm_squared();
        sq_ref += (s.state.pos_m - s.target_pos_m).norm_squared();
        max_diff = worst(max_diff, (p - s.state.pos_m).norm());
        flight.control_step(&target(s));
    }
    let n = trace.steps.len() as f64;
    let rms = |sq: f64| {
        if sq.is_nan() {
            f64::INFINITY
        } else {
            (sq / n).sqrt()
        }
    };
    (rms(sq_sim), rms(sq_ref), max_diff)
}
