//! The DSL PID controller of gym-pybullet-drones (DSLPIDControl, cf2x), ported
//! detail for detail: the position PID with its clipped integrals, the target
//! attitude through scipy's 'XYZ' Euler angles, the attitude PID on rotation
//! and Euler-rate errors with its own clips, the mixer and the PWM↔RPM map.
//! Owns the controller's hidden state (integrals, last roll-pitch-yaw). Pure
//! and allocation-free: it sees a state and a target, returns motor RPMs.

use super::quadrotor::{Cf2x, DroneState};
use nalgebra::{Matrix3, Vector3};

/// Horizontal position gains of the force PID (DSLPIDControl's P_COEFF_FOR and
/// I_COEFF_FOR for x and y).
const P_XY: f64 = 0.4;
const I_XY: f64 = 0.05;
/// DSLPIDControl clips each axis of its position-error integral here (m·s).
const I_POS_CLIP_M_S: f64 = 2.0;
const P_FOR: Vector3<f64> = Vector3::new(P_XY, P_XY, 1.25);
const I_FOR: Vector3<f64> = Vector3::new(I_XY, I_XY, 0.05);

/// What the host's controller must know of this PID's horizontal position
/// integral (a property of the simulated fleet, see
/// [`OnboardIntegral`](crate::setpoint::OnboardIntegral)): it pulls with
/// I/P = 0.125 per second of integrated error, clipped at ±2 m·s per axis.
pub const ONBOARD_INTEGRAL: crate::setpoint::OnboardIntegral = crate::setpoint::OnboardIntegral {
    per_s: I_XY / P_XY,
    clip_m_s: I_POS_CLIP_M_S,
};
const D_FOR: Vector3<f64> = Vector3::new(0.2, 0.2, 0.5);
const P_TOR: Vector3<f64> = Vector3::new(70000.0, 70000.0, 60000.0);
const I_TOR: Vector3<f64> = Vector3::new(0.0, 0.0, 500.0);
const D_TOR: Vector3<f64> = Vector3::new(20000.0, 20000.0, 12000.0);
/// rpm = PWM2RPM_SCALE · pwm + PWM2RPM_CONST.
pub const PWM2RPM_SCALE: f64 = 0.2685;
pub const PWM2RPM_CONST: f64 = 4070.3;
pub const MIN_PWM: f64 = 20000.0;
pub const MAX_PWM: f64 = 65535.0;
/// Rows: motors 0…3; columns: roll, pitch, yaw torque (cf2x).
const MIXER: [[f64; 3]; 4] = [
    [-0.5, -0.5, -1.0],
    [-0.5, 0.5, 1.0],
    [0.5, 0.5, -1.0],
    [0.5, -0.5, 1.0],
];

/// What the controller tracks: world frame, SI units, radians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PidTarget {
    pub pos_m: Vector3<f64>,
    pub vel_mps: Vector3<f64>,
    pub rpy_rad: Vector3<f64>,
    pub rpy_rates_radps: Vector3<f64>,
}

impl PidTarget {
    /// Hold `pos_m` with yaw `yaw_rad`, no feed-forward.
    pub fn hold(pos_m: Vector3<f64>, yaw_rad: f64) -> Self {
        PidTarget {
            pos_m,
            vel_mps: Vector3::zeros(),
            rpy_rad: Vector3::new(0.0, 0.0, yaw_rad),
            rpy_rates_radps: Vector3::zeros(),
        }
    }
}

/// The controller with its hidden state.
#[derive(Debug, Clone)]
pub struct DslPid {
    weight_n: f64,
    kf: f64,
    integral_pos_e: Vector3<f64>,
    integral_rpy_e: Vector3<f64>,
    last_rpy: Vector3<f64>,
    wrap_rate_error: bool,
    /// (yaw, cos yaw, sin yaw) of the last target yaw.
    yaw_cache: (f64, f64, f64),
}

impl DslPid {
    /// Exactly the peer's controller, from zero integrators and last_rpy = 0.
    pub fn new(model: &Cf2x) -> Self {
        DslPid {
            weight_n: model.weight_n(),
            kf: model.kf,
            integral_pos_e: Vector3::zeros(),
            integral_rpy_e: Vector3::zeros(),
            last_rpy: Vector3::zeros(),
            wrap_rate_error: false,
            yaw_cache: (0.0, 1.0, 0.0),
        }
    }

    /// The peer's controller with one fix for long flights: the Euler-angle
    /// difference behind the rate error is wrapped into (−π, π], so a yaw
    /// crossing ±π is not a 2π jump (identical to the peer otherwise).
    pub fn for_missions(model: &Cf2x) -> Self {
        DslPid {
            wrap_rate_error: true,
            ..DslPid::new(model)
        }
    }

    /// Zero the integrators; `last_rpy` becomes `rpy` (the peer resets it to 0).
    pub fn reset(&mut self, rpy: Vector3<f64>) {
        self.integral_pos_e = Vector3::zeros();
        self.integral_rpy_e = Vector3::zeros();
        self.last_rpy = rpy;
    }

    /// One control step of `dt_s`: motor RPMs for `target` from `state`.
    pub fn compute(&mut self, dt_s: f64, state: &DroneState, target: &PidTarget) -> [f64; 4] {
        let r = state.rotation();
        let pos_e = target.pos_m - state.pos_m;
        let vel_e = target.vel_mps - state.vel_mps;
        self.integral_pos_e += pos_e * dt_s;
        self.integral_pos_e = self
            .integral_pos_e
            .map(|v| v.clamp(-I_POS_CLIP_M_S, I_POS_CLIP_M_S));
        self.integral_pos_e.z = self.integral_pos_e.z.clamp(-0.15, 0.15);
        let thrust_w = P_FOR.component_mul(&pos_e)
            + I_FOR.component_mul(&self.integral_pos_e)
            + D_FOR.component_mul(&vel_e)
            + Vector3::new(0.0, 0.0, self.weight_n);
        let (thrust_pwm, target_rot) = self.thrust_and_attitude(&r, &thrust_w, target.rpy_rad.z);
        self.attitude(
            dt_s,
            state,
            &r,
            thrust_pwm,
            &target_rot,
            &target.rpy_rates_radps,
        )
    }

    /// The firmware's level-out: hold height `z_m` and yaw `yaw_rad` with roll
    /// and pitch 0 (no horizontal position control; x/y integrals frozen).
    pub fn compute_level(
        &mut self,
        dt_s: f64,
        state: &DroneState,
        z_m: f64,
        yaw_rad: f64,
    ) -> [f64; 4] {
        let r = state.rotation();
        let e_z = z_m - state.pos_m.z;
        self.integral_pos_e.z = (self.integral_pos_e.z + e_z * dt_s).clamp(-0.15, 0.15);
        let thrust_z = P_FOR.z * e_z + I_FOR.z * self.integral_pos_e.z - D_FOR.z * state.vel_mps.z
            + self.weight_n;
        let thrust_w = Vector3::new(0.0, 0.0, thrust_z);
        let (thrust_pwm, target_rot) = self.thrust_and_attitude(&r, &thrust_w, yaw_rad);
        self.attitude(dt_s, state, &r, thrust_pwm, &target_rot, &Vector3::zeros())
    }

    /// The collective thrust (as PWM) and the target rotation. The peer turns
    /// this matrix into scipy 'XYZ' Euler angles and back; away from gimbal
    /// lock (pitch ±90°: a horizontal thrust request) that round trip is the
    /// identity to rounding (~1e-16, see the test), so the matrix is used as is.
    fn thrust_and_attitude(
        &mut self,
        r: &Matrix3<f64>,
        thrust_w: &Vector3<f64>,
        yaw: f64,
    ) -> (f64, Matrix3<f64>) {
        let scalar = thrust_w.dot(&r.column(2)).max(0.0);
        let thrust_pwm = ((scalar / (4.0 * self.kf)).sqrt() - PWM2RPM_CONST) / PWM2RPM_SCALE;
        // The peer divides by these norms unguarded; a zero or horizontal
        // thrust request would make NaN, so fall back to level.
        let n = thrust_w.norm();
        let z_ax = if n > 1e-12 {
            thrust_w * (1.0 / n)
        } else {
            Vector3::z()
        };
        if yaw != self.yaw_cache.0 {
            self.yaw_cache = (yaw, yaw.cos(), yaw.sin());
        }
        let x_c = Vector3::new(self.yaw_cache.1, self.yaw_cache.2, 0.0);
        let y_raw = z_ax.cross(&x_c);
        let yn = y_raw.norm();
        let (z_ax, y_ax) = if yn > 1e-12 {
            (z_ax, y_raw * (1.0 / yn))
        } else {
            (Vector3::z(), Vector3::z().cross(&x_c))
        };
        let x_ax = y_ax.cross(&z_ax);
        (thrust_pwm, Matrix3::from_columns(&[x_ax, y_ax, z_ax]))
    }

    fn attitude(
        &mut self,
        dt_s: f64,
        state: &DroneState,
        r: &Matrix3<f64>,
        thrust_pwm: f64,
        rt: &Matrix3<f64>,
        target_rates: &Vector3<f64>,
    ) -> [f64; 4] {
        let cur_rpy = state.rpy_rad();
        // Rtᵀ·R − Rᵀ·Rt = A − Aᵀ with A = Rtᵀ·R, read off as the vee of the
        // skew matrix; only A's off-diagonal entries are needed.
        let a = |i: usize, j: usize| rt.column(i).dot(&r.column(j));
        let rot_e = Vector3::new(a(2, 1) - a(1, 2), a(0, 2) - a(2, 0), a(1, 0) - a(0, 1));
        let mut d_rpy = cur_rpy - self.last_rpy;
        if self.wrap_rate_error {
            d_rpy = d_rpy.map(wrap_pi);
        }
        let rates_e = target_rates - d_rpy / dt_s;
        self.last_rpy = cur_rpy;
        self.integral_rpy_e -= rot_e * dt_s;
        self.integral_rpy_e = self.integral_rpy_e.map(|v| v.clamp(-1500.0, 1500.0));
        self.integral_rpy_e.x = self.integral_rpy_e.x.clamp(-1.0, 1.0);
        self.integral_rpy_e.y = self.integral_rpy_e.y.clamp(-1.0, 1.0);
        let torques = (-P_TOR.component_mul(&rot_e)
            + D_TOR.component_mul(&rates_e)
            + I_TOR.component_mul(&self.integral_rpy_e))
        .map(|v| v.clamp(-3200.0, 3200.0));
        let mut rpm = [0.0; 4];
        for (out, row) in rpm.iter_mut().zip(MIXER.iter()) {
            let mix = row[0] * torques.x + row[1] * torques.y + row[2] * torques.z;
            let pwm = (thrust_pwm + mix).clamp(MIN_PWM, MAX_PWM);
            *out = PWM2RPM_SCALE * pwm + PWM2RPM_CONST;
        }
        rpm
    }
}

/// Wrap an angle difference into (−π, π].
pub fn wrap_pi(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    if a > PI || a <= -PI {
        a - TAU * ((a + PI) / TAU).floor()
    } else {
        a
    }
}

/// scipy `Rotation.from_matrix(m).as_euler('XYZ')`: intrinsic x-y-z angles
/// (a, b, c) with R = Rx(a)·Ry(b)·Rz(c). `m` is orthonormal here.
pub fn euler_xyz_from_matrix(m: &Matrix3<f64>) -> Vector3<f64> {
    let b = m[(0, 2)].clamp(-1.0, 1.0).asin();
    Vector3::new(
        (-m[(1, 2)]).atan2(m[(2, 2)]),
        b,
        (-m[(0, 1)]).atan2(m[(0, 0)]),
    )
}

/// scipy `Rotation.from_euler('XYZ', e).as_matrix()`: Rx(a)·Ry(b)·Rz(c).
pub fn matrix_from_euler_xyz(e: &Vector3<f64>) -> Matrix3<f64> {
    let (sa, ca) = e.x.sin_cos();
    let (sb, cb) = e.y.sin_cos();
    let (sc, cc) = e.z.sin_cos();
    Matrix3::new(
        cb * cc,
        -cb * sc,
        sb,
        ca * sc + sa * sb * cc,
        ca * cc - sa * sb * sc,
        -sa * cb,
        sa * sc - ca * sb * cc,
        sa * cc + ca * sb * sc,
        ca * cb,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hovering_at_the_target_asks_for_hover_thrust() {
        let model = Cf2x::default();
        let mut pid = DslPid::new(&model);
        let s = DroneState::at_rest(Vector3::new(0.0, 0.0, 1.0));
        let rpm = pid.compute(1.0 / 48.0, &s, &PidTarget::hold(s.pos_m, 0.0));
        for r in rpm {
            assert!((r - model.hover_rpm()).abs() < 1e-6, "{r}");
        }
    }

    proptest::proptest! {
        #[test]
        /// Thrust requests up to 55° from vertical.
        fn the_peers_euler_round_trip_is_the_identity(
            x in -1.0f64..1.0, y in -1.0f64..1.0, z in 1.0f64..5.0, yaw in -3.1f64..3.1,
        ) {
            let mut pid = DslPid::new(&Cf2x::default());
            let (_, m) = pid.thrust_and_attitude(&Matrix3::identity(), &Vector3::new(x, y, z), yaw);
            let round = matrix_from_euler_xyz(&euler_xyz_from_matrix(&m));
            proptest::prop_assert!((round - m).norm() < 1e-14);
        }
    }

    #[test]
    fn euler_xyz_round_trips() {
        let e = Vector3::new(0.2, -0.4, 1.3);
        assert!((euler_xyz_from_matrix(&matrix_from_euler_xyz(&e)) - e).norm() < 1e-12);
    }

    #[test]
    fn commands_stay_in_the_pwm_range() {
        let model = Cf2x::default();
        let mut pid = DslPid::new(&model);
        let s = DroneState::at_rest(Vector3::zeros());
        let far = PidTarget::hold(Vector3::new(50.0, -30.0, 20.0), 3.0);
        for _ in 0..10 {
            for r in pid.compute(1.0 / 48.0, &s, &far) {
                let lo = PWM2RPM_SCALE * MIN_PWM + PWM2RPM_CONST;
                let hi = PWM2RPM_SCALE * MAX_PWM + PWM2RPM_CONST;
                assert!(r.is_finite() && r >= lo - 1e-9 && r <= hi + 1e-9);
            }
        }
    }

    #[test]
    fn wrap_pi_wraps() {
        assert!(
            (wrap_pi(3.0 * std::f64::consts::PI / 2.0) + std::f64::consts::PI / 2.0).abs() < 1e-12
        );
        assert_eq!(wrap_pi(0.5), 0.5);
    }
}
