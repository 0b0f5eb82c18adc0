//! The Crazyflie 2.x (cf2x) rigid-body model in both of gym-pybullet-drones'
//! physics modes, written out in docs/sim-reference.md: `dyn` (the peer's
//! explicit model) and `pyb` (what Bullet does for the URDF body: thrust along
//! the previous sub-step's body axes, the propellers' moment arms, default
//! damping, world-frame quaternion update). Owns the model constants, the
//! state, the hidden state each mode carries, the rotation helpers the peer
//! uses (Bullet's matrix and Euler conventions) and the ground contact.
//! Pure and allocation-free: no controller, no commander, no clock.

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

/// Bullet's default linear and angular damping, 0.04 stored as a 32-bit float.
pub const BULLET_DAMPING: f64 = 0.04f32 as f64;
/// The propellers' positions in the body frame (the URDF's prop links), motors
/// 0…3: front-right (+x, −y), back-right, back-left, front-left.
pub const PROP_ARMS_M: [[f64; 2]; 4] = [
    [0.028, -0.028],
    [-0.028, -0.028],
    [-0.028, 0.028],
    [0.028, 0.028],
];

/// The drone's physical constants (cf2x.urdf and BaseAviary's g).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cf2x {
    pub mass_kg: f64,
    pub arm_m: f64,
    /// Diagonal of the inertia tensor (kg·m²).
    pub inertia_kgm2: Vector3<f64>,
    /// Thrust per RPM² (N).
    pub kf: f64,
    /// Drag torque per RPM² (N·m).
    pub km: f64,
    pub thrust2weight: f64,
    pub g_mps2: f64,
}

impl Default for Cf2x {
    fn default() -> Self {
        Cf2x {
            mass_kg: 0.027,
            arm_m: 0.0397,
            inertia_kgm2: Vector3::new(1.4e-5, 1.4e-5, 2.17e-5),
            kf: 3.16e-10,
            km: 7.94e-12,
            thrust2weight: 2.25,
            g_mps2: 9.8,
        }
    }
}

impl Cf2x {
    /// Weight m·g (N), computed as the peer does (g·m).
    pub fn weight_n(&self) -> f64 {
        self.g_mps2 * self.mass_kg
    }
    /// The motor speed limit the peer clips commands to (≈ 21 703 RPM).
    pub fn max_rpm(&self) -> f64 {
        ((self.thrust2weight * self.weight_n()) / (4.0 * self.kf)).sqrt()
    }
    /// The motor speed at which four motors carry the weight.
    pub fn hover_rpm(&self) -> f64 {
        (self.weight_n() / (4.0 * self.kf)).sqrt()
    }
    /// True when every constant is finite and positive.
    pub fn is_valid(&self) -> bool {
        [
            self.mass_kg,
            self.arm_m,
            self.inertia_kgm2.x,
            self.inertia_kgm2.y,
            self.inertia_kgm2.z,
            self.kf,
            self.km,
            self.thrust2weight,
            self.g_mps2,
        ]
        .iter()
        .all(|v| v.is_finite() && *v > 0.0)
    }
}

/// Which of the peer's physics updates to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Physics {
    /// The peer's explicit model: no drag, no damping, body-frame quaternion update.
    Dyn,
    /// Bullet's update of the URDF body (the peer's default).
    #[default]
    Pyb,
}

impl Physics {
    /// As the command line spells it.
    pub fn name(self) -> &'static str {
        match self {
            Physics::Dyn => "dyn",
            Physics::Pyb => "pyb",
        }
    }
}

/// The observable state of one drone, world frame, SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DroneState {
    pub pos_m: Vector3<f64>,
    pub vel_mps: Vector3<f64>,
    /// Body to world. Unit up to rounding: `dyn` does not re-normalise (as the peer).
    pub quat: UnitQuaternion<f64>,
    /// Angular velocity in the world frame (body rates are Rᵀ·ω).
    pub ang_vel_radps: Vector3<f64>,
}

impl DroneState {
    /// At rest, level, yaw 0, at `pos_m`.
    pub fn at_rest(pos_m: Vector3<f64>) -> Self {
        DroneState {
            pos_m,
            vel_mps: Vector3::zeros(),
            quat: UnitQuaternion::identity(),
            ang_vel_radps: Vector3::zeros(),
        }
    }
    /// True when every number is finite.
    pub fn is_finite(&self) -> bool {
        self.pos_m.iter().all(|v| v.is_finite())
            && self.vel_mps.iter().all(|v| v.is_finite())
            && self.quat.coords.iter().all(|v| v.is_finite())
            && self.ang_vel_radps.iter().all(|v| v.is_finite())
    }
    /// Body-to-world rotation matrix (Bullet's formula, which divides by |q|²).
    pub fn rotation(&self) -> Matrix3<f64> {
        rotation(self.quat.quaternion())
    }
    /// Roll, pitch, yaw with R = Rz·Ry·Rx (pybullet's getEulerFromQuaternion).
    pub fn rpy_rad(&self) -> Vector3<f64> {
        euler_from_quat(self.quat.quaternion())
    }
    /// Tilt of the body z axis from the vertical (rad).
    pub fn tilt_rad(&self) -> f64 {
        self.cos_tilt().clamp(-1.0, 1.0).acos()
    }
    /// Cosine of the tilt: R[2][2], the body z axis's world z component.
    pub fn cos_tilt(&self) -> f64 {
        let q = self.quat.quaternion();
        1.0 - 2.0 * (q.i * q.i + q.j * q.j) / q.norm_squared()
    }
}

/// Bullet's quaternion → matrix (b3Matrix3x3::setRotation): R for (x, y, z, w).
pub fn rotation(q: &Quaternion<f64>) -> Matrix3<f64> {
    let (x, y, z, w) = (q.i, q.j, q.k, q.w);
    let d = x * x + y * y + z * z + w * w;
    // 2 / d; for |q| ≈ 1 (always, but for rounding) by its first-order
    // expansion, exact to the last bit there and free of a division.
    let s = if (d - 1.0).abs() < 1e-9 {
        2.0 * (2.0 - d)
    } else {
        2.0 / d
    };
    let (xs, ys, zs) = (x * s, y * s, z * s);
    let (wx, wy, wz) = (w * xs, w * ys, w * zs);
    let (xx, xy, xz) = (x * xs, x * ys, x * zs);
    let (yy, yz, zz) = (y * ys, y * zs, z * zs);
    Matrix3::new(
        1.0 - (yy + zz),
        xy - wz,
        xz + wy,
        xy + wz,
        1.0 - (xx + zz),
        yz - wx,
        xz - wy,
        yz + wx,
        1.0 - (xx + yy),
    )
}

/// pybullet's getEulerFromQuaternion: (roll, pitch, yaw), R = Rz·Ry·Rx.
pub fn euler_from_quat(q: &Quaternion<f64>) -> Vector3<f64> {
    let (x, y, z, w) = (q.i, q.j, q.k, q.w);
    let (sqx, sqy, sqz, squ) = (x * x, y * y, z * z, w * w);
    let sarg = -2.0 * (x * z - w * y);
    if sarg <= -0.99999 {
        Vector3::new(0.0, -0.5 * std::f64::consts::PI, 2.0 * x.atan2(-y))
    } else if sarg >= 0.99999 {
        Vector3::new(0.0, 0.5 * std::f64::consts::PI, 2.0 * (-x).atan2(y))
    } else {
        Vector3::new(
            (2.0 * (y * z + w * x)).atan2(squ - sqx - sqy + sqz),
            sarg.asin(),
            (2.0 * (x * y + w * z)).atan2(squ + sqx - sqy - sqz),
        )
    }
}

/// pybullet's getQuaternionFromEuler (R = Rz·Ry·Rx), normalised.
pub fn quat_from_euler(rpy: &Vector3<f64>) -> UnitQuaternion<f64> {
    let (sp, cp) = (rpy.x / 2.0).sin_cos();
    let (st, ct) = (rpy.y / 2.0).sin_cos();
    let (ss, cs) = (rpy.z / 2.0).sin_cos();
    UnitQuaternion::from_quaternion(Quaternion::new(
        cp * ct * cs + sp * st * ss,
        sp * ct * cs - cp * st * ss,
        cp * st * cs + sp * ct * ss,
        cp * ct * ss - sp * st * cs,
    ))
}

/// Bullet's exponential-map increment for a world angular velocity over `dt_s`
/// (btMultiBody's quaternion update, with its motion limit and small-angle series).
pub fn bullet_dq(omega: &Vector3<f64>, dt_s: f64) -> Quaternion<f64> {
    // Written on |ω|² so that the usual small step needs no square root.
    let angle2 = omega.norm_squared();
    let limit = 0.25 * std::f64::consts::PI / dt_s;
    let half2 = angle2 * (dt_s * dt_s * 0.25);
    if angle2 > limit * limit || half2 >= SERIES_MAX * SERIES_MAX {
        let mut angle = angle2.sqrt();
        if angle * dt_s > 0.25 * std::f64::consts::PI {
            angle = limit;
        }
        let (sin_half, cos_half) = (angle * dt_s * 0.5).sin_cos();
        let axis = omega * (sin_half / angle);
        return Quaternion::new(cos_half, axis.x, axis.y, axis.z);
    }
    let scale = if angle2 < 0.001 * 0.001 {
        0.5 * dt_s - (dt_s * dt_s * dt_s) * 0.020833333333 * angle2
    } else {
        // sin(half) / |ω| = (dt / 2) · sin(half) / half.
        0.5 * dt_s * sinc_series(half2)
    };
    let axis = omega * scale;
    Quaternion::new(cos_series(half2), axis.x, axis.y, axis.z)
}

/// 1 / √d: for d within 1e-9 of 1 (a unit quaternion after one step) by the
/// first-order expansion 1.5 − d/2, whose error (3/8)(d − 1)² is far below
/// an ulp there; else exactly. Bullet divides by the norm: ≤ 1 ulp apart.
#[inline]
fn inv_sqrt_near_one(d: f64) -> f64 {
    if (d - 1.0).abs() < 1e-9 {
        1.5 - 0.5 * d
    } else {
        1.0 / d.sqrt()
    }
}

/// Below this |x| the series below are used: their first omitted terms are
/// under 1e-20 there, so they agree with the library to about one ulp.
const SERIES_MAX: f64 = 0.02;

/// sin(x) / x by its Taylor series, from x².
#[inline]
fn sinc_series(x2: f64) -> f64 {
    const S3: f64 = 1.0 / 6.0;
    const S5: f64 = 1.0 / 20.0;
    const S7: f64 = 1.0 / 42.0;
    1.0 - x2 * S3 * (1.0 - x2 * S5 * (1.0 - x2 * S7))
}

/// cos(x) by its Taylor series, from x².
#[inline]
fn cos_series(x2: f64) -> f64 {
    const C4: f64 = 1.0 / 12.0;
    const C6: f64 = 1.0 / 30.0;
    const C8: f64 = 1.0 / 56.0;
    1.0 - x2 * 0.5 * (1.0 - x2 * C4 * (1.0 - x2 * C6 * (1.0 - x2 * C8)))
}

/// sin and cos: the series for the small angles of a physics step, else the
/// library's.
#[inline]
pub fn small_sin_cos(x: f64) -> (f64, f64) {
    if x.abs() < SERIES_MAX {
        let x2 = x * x;
        (x * sinc_series(x2), cos_series(x2))
    } else {
        x.sin_cos()
    }
}

/// The quadrotor: state, hidden state, constants. One [`Quadrotor::step`] is
/// one physics sub-step.
#[derive(Debug, Clone)]
pub struct Quadrotor {
    params: Cf2x,
    physics: Physics,
    state: DroneState,
    /// pyb: R(q_prev)·e_z, the body z axis at the start of the previous
    /// sub-step (the thrust direction Bullet applies).
    z_prev: Vector3<f64>,
    /// dyn: the body rates the peer integrates (its `rpy_rates`).
    omega_body: Vector3<f64>,
    inv_inertia: Vector3<f64>,
    inv_mass: f64,
    max_rpm: f64,
}

impl Quadrotor {
    /// A drone in `state` whose previous sub-step had the same orientation
    /// (a fresh start, as after the peer's reset).
    pub fn new(params: Cf2x, physics: Physics, state: DroneState) -> Self {
        let r = state.rotation();
        Quadrotor {
            params,
            physics,
            state,
            z_prev: r.column(2).into_owned(),
            omega_body: r.transpose() * state.ang_vel_radps,
            inv_inertia: params.inertia_kgm2.map(|v| 1.0 / v),
            inv_mass: 1.0 / params.mass_kg,
            max_rpm: params.max_rpm(),
        }
    }

    /// A drone observed in `state` at the end of a sub-step of `dt_s`: the
    /// hidden state is rebuilt as docs/sim-reference.md says (pyb: q_prev =
    /// dq(ω, dt)⁻¹ ⊗ q; dyn: ω_b = Rᵀ·ω).
    pub fn from_observation(params: Cf2x, physics: Physics, state: DroneState, dt_s: f64) -> Self {
        let mut model = Quadrotor::new(params, physics, state);
        if physics == Physics::Pyb {
            let dq = bullet_dq(&state.ang_vel_radps, dt_s);
            let q_prev = dq.conjugate() * state.quat.quaternion();
            model.z_prev = rotation(&q_prev).column(2).into_owned();
        }
        model
    }

    pub fn state(&self) -> &DroneState {
        &self.state
    }
    pub fn params(&self) -> &Cf2x {
        &self.params
    }
    pub fn physics(&self) -> Physics {
        self.physics
    }

    /// Put the drone in `state` as a fresh start (hidden state from it).
    pub fn set_state(&mut self, state: DroneState) {
        *self = Quadrotor::new(self.params, self.physics, state);
    }

    /// One physics sub-step of `dt_s` with motor speeds `rpm` (clipped to
    /// [0, max_rpm] as the peer's CtrlAviary does), then the ground contact.
    /// Non-finite input yields a non-finite state; the caller checks.
    pub fn step(&mut self, rpm: &[f64; 4], dt_s: f64) {
        let mut rpm2 = [0.0; 4];
        for (out, r) in rpm2.iter_mut().zip(rpm) {
            let c = r.clamp(0.0, self.max_rpm);
            *out = c * c;
        }
        match self.physics {
            Physics::Dyn => self.step_dyn(&rpm2, dt_s),
            Physics::Pyb => self.step_pyb(&rpm2, dt_s),
        }
        self.ground_contact();
    }

    fn step_dyn(&mut self, rpm2: &[f64; 4], dt: f64) {
        let p = &self.params;
        let r = self.state.rotation();
        let f = rpm2.map(|v| v * p.kf);
        let t = rpm2.map(|v| v * p.km);
        let sum_f = f[0] + f[1] + f[2] + f[3];
        let force = r * Vector3::new(0.0, 0.0, sum_f) - Vector3::new(0.0, 0.0, p.weight_n());
        let arm = p.arm_m / std::f64::consts::SQRT_2;
        let w = self.omega_body;
        let torque = Vector3::new(
            -(f[0] + f[1] - f[2] - f[3]) * arm,
            (-f[0] + f[1] + f[2] - f[3]) * arm,
            -t[0] + t[1] - t[2] + t[3],
        ) - w.cross(&w.component_mul(&p.inertia_kgm2));
        let w_dot = torque.component_mul(&self.inv_inertia);
        let accel = force / p.mass_kg;
        let s = &mut self.state;
        s.vel_mps += accel * dt;
        self.omega_body += w_dot * dt;
        s.pos_m += s.vel_mps * dt;
        s.quat = UnitQuaternion::new_unchecked(integrate_body(
            s.quat.quaternion(),
            &self.omega_body,
            dt,
        ));
        s.ang_vel_radps = r * self.omega_body;
    }

    fn step_pyb(&mut self, rpm2: &[f64; 4], dt: f64) {
        let p = &self.params;
        let k = BULLET_DAMPING;
        let r = self.state.rotation();
        let rt = r.transpose();
        let thrust_dir_w = self.z_prev;
        let mut sum_f = 0.0;
        let mut arm_sum = Vector3::zeros();
        for (rpm2_i, arm) in rpm2.iter().zip(PROP_ARMS_M.iter()) {
            let f = rpm2_i * p.kf;
            sum_f += f;
            arm_sum += Vector3::new(arm[0] * f, arm[1] * f, 0.0);
        }
        let tau_z = p.km * (-rpm2[0] + rpm2[1] - rpm2[2] + rpm2[3]);
        let force = thrust_dir_w * sum_f - Vector3::new(0.0, 0.0, p.weight_n());
        let u_b = rt * thrust_dir_w;
        let tau_b = arm_sum.cross(&u_b) + u_b * tau_z;
        let s = &mut self.state;
        let v = s.vel_mps;
        let v_dot = force * self.inv_mass - v * (k * (1.0 + v.norm()));
        let w_b = rt * s.ang_vel_radps;
        let w_dot_b = (tau_b - w_b.cross(&w_b.component_mul(&p.inertia_kgm2)))
            .component_mul(&self.inv_inertia)
            - w_b * (k * (1.0 + w_b.norm()));
        s.vel_mps += v_dot * dt;
        s.ang_vel_radps += r * w_dot_b * dt;
        s.pos_m += s.vel_mps * dt;
        let q_new = bullet_dq(&s.ang_vel_radps, dt) * s.quat.quaternion();
        s.quat = UnitQuaternion::new_unchecked(q_new * inv_sqrt_near_one(q_new.norm_squared()));
        self.z_prev = r.column(2).into_owned();
    }

    /// The floor at z = 0: a drone that reaches it moving down stops there,
    /// level (its yaw kept), at rest: an inelastic contact with friction.
    fn ground_contact(&mut self) {
        let s = &mut self.state;
        if s.pos_m.z >= 0.0 {
            return;
        }
        s.pos_m.z = 0.0;
        if s.vel_mps.z < 0.0 {
            let r = s.rotation();
            let yaw = r[(1, 0)].atan2(r[(0, 0)]);
            s.vel_mps = Vector3::zeros();
            s.ang_vel_radps = Vector3::zeros();
            s.quat = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw);
            self.omega_body = Vector3::zeros();
            self.z_prev = Vector3::z();
        }
    }
}

/// The peer's `_integrateQ`: q ← q ⊗ exp(ω_b·dt) in matrix form, skipped when
/// |ω_b| ≈ 0 (numpy's isclose: ≤ 1e-8), not re-normalised.
fn integrate_body(q: &Quaternion<f64>, w: &Vector3<f64>, dt: f64) -> Quaternion<f64> {
    let n = w.norm();
    if n <= 1e-8 {
        return *q;
    }
    let (p, qq, r) = (w.x, w.y, w.z);
    let theta = n * dt / 2.0;
    let (sn, c) = small_sin_cos(theta);
    let s = 2.0 / n * 0.5 * sn;
    let (x, y, z, qw) = (q.i, q.j, q.k, q.w);
    Quaternion::new(
        c * qw + s * (-p * x - qq * y - r * z),
        c * x + s * (r * y - qq * z + p * qw),
        c * y + s * (-r * x + p * z + qq * qw),
        c * z + s * (qq * x - p * y + r * qw),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hover_rpm_holds_the_weight_in_both_modes() {
        for physics in [Physics::Dyn, Physics::Pyb] {
            let params = Cf2x::default();
            let start = Vector3::new(0.0, 0.0, 1.0);
            let mut m = Quadrotor::new(params, physics, DroneState::at_rest(start));
            let h = params.hover_rpm();
            for _ in 0..240 {
                m.step(&[h; 4], 1.0 / 240.0);
            }
            assert!((m.state().pos_m - start).norm() < 1e-9, "{physics:?}");
        }
    }

    /// btMultiBody's update written plainly, to check the fast path against.
    fn bullet_dq_reference(omega: &Vector3<f64>, dt: f64) -> Quaternion<f64> {
        let mut angle = omega.norm();
        if angle * dt > 0.25 * std::f64::consts::PI {
            angle = 0.25 * std::f64::consts::PI / dt;
        }
        let axis = if angle < 0.001 {
            omega * (0.5 * dt - dt * dt * dt * 0.020833333333 * angle * angle)
        } else {
            omega * ((0.5 * angle * dt).sin() / angle)
        };
        Quaternion::new((angle * dt * 0.5).cos(), axis.x, axis.y, axis.z)
    }

    #[test]
    fn bullet_dq_matches_the_plain_formula_in_every_branch() {
        let dir = Vector3::new(0.3, -0.5, 0.8).normalize();
        for w in [
            0.0, 1e-5, 9e-4, 1.1e-3, 0.7, 3.0, 9.5, 9.7, 40.0, 187.0, 190.0, 5000.0,
        ] {
            let omega = dir * w;
            let (a, b) = (
                bullet_dq(&omega, 1.0 / 240.0),
                bullet_dq_reference(&omega, 1.0 / 240.0),
            );
            assert!((a - b).norm() < 4.0 * f64::EPSILON, "{w}: {a:?} vs {b:?}");
        }
    }

    #[test]
    fn small_sin_cos_matches_the_library() {
        for i in -400..=400 {
            let x = i as f64 * 5e-5 + 1e-7;
            let (s, c) = small_sin_cos(x);
            assert!((s - x.sin()).abs() <= 2.0 * f64::EPSILON * x.abs(), "{x}");
            assert!((c - x.cos()).abs() <= 2.0 * f64::EPSILON, "{x}");
        }
    }

    #[test]
    fn max_rpm_matches_the_peer() {
        assert!((Cf2x::default().max_rpm() - 21702.6438).abs() < 1e-3);
    }

    #[test]
    fn euler_and_matrix_agree() {
        let rpy = Vector3::new(0.3, -0.2, 2.5);
        let q = quat_from_euler(&rpy);
        assert!((euler_from_quat(q.quaternion()) - rpy).norm() < 1e-12);
        let r = rotation(q.quaternion());
        let expected = Matrix3::from(
            nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), rpy.z)
                * nalgebra::Rotation3::from_axis_angle(&Vector3::y_axis(), rpy.y)
                * nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), rpy.x),
        );
        assert!((r - expected).norm() < 1e-12);
    }

    #[test]
    fn a_roll_torque_rolls_the_right_way() {
        // More thrust on the left motors (2, 3) rolls right: positive roll rate.
        for physics in [Physics::Dyn, Physics::Pyb] {
            let params = Cf2x::default();
            let mut m = Quadrotor::new(params, physics, DroneState::at_rest(Vector3::z()));
            let h = params.hover_rpm();
            m.step(&[h - 100.0, h - 100.0, h + 100.0, h + 100.0], 1.0 / 240.0);
            m.step(&[h; 4], 1.0 / 240.0);
            assert!(m.state().ang_vel_radps.x > 0.0, "{physics:?}");
        }
    }

    #[test]
    fn the_ground_holds_a_drone_with_motors_off() {
        let mut m = Quadrotor::new(
            Cf2x::default(),
            Physics::Pyb,
            DroneState::at_rest(Vector3::new(0.0, 0.0, 0.05)),
        );
        for _ in 0..480 {
            m.step(&[0.0; 4], 1.0 / 240.0);
        }
        assert_eq!(m.state().pos_m.z, 0.0);
        assert_eq!(m.state().vel_mps, Vector3::zeros());
    }

    #[test]
    fn rebuilt_hidden_state_reproduces_a_pyb_step() {
        let params = Cf2x::default();
        let mut a = Quadrotor::new(params, Physics::Pyb, DroneState::at_rest(Vector3::z()));
        let rpm = [15000.0, 15500.0, 14800.0, 15200.0];
        for _ in 0..7 {
            a.step(&rpm, 1.0 / 240.0);
        }
        let mut b = Quadrotor::from_observation(params, Physics::Pyb, *a.state(), 1.0 / 240.0);
        a.step(&rpm, 1.0 / 240.0);
        b.step(&rpm, 1.0 / 240.0);
        assert!((a.state().pos_m - b.state().pos_m).norm() < 1e-14);
        assert!((a.state().ang_vel_radps - b.state().ang_vel_radps).norm() < 1e-10);
    }
}
