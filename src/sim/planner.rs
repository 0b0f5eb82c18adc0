//! The high-level commander's trajectory planner, as the Crazyflie firmware
//! plans `takeoff`, `go_to` and `land`: one 7th-order polynomial per axis (x,
//! y, z, yaw) from the current position, velocity and acceleration to the goal
//! at rest, with zero jerk at both ends, held at the goal afterwards. Pure:
//! times are passed in.

use nalgebra::Vector3;

/// The inverse of the end-condition matrix for the coefficients c4…c7 of a
/// septic on s ∈ [0, 1] (position, velocity, acceleration, jerk at s = 1).
const END_INV: [[f64; 4]; 4] = [
    [35.0, -15.0, 2.5, -1.0 / 6.0],
    [-84.0, 39.0, -7.0, 0.5],
    [70.0, -34.0, 6.5, -0.5],
    [-20.0, 10.0, -2.0, 1.0 / 6.0],
];

/// One axis: coefficients in normalised time s = (t − t0) / T.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Septic {
    c: [f64; 8],
}

impl Septic {
    fn new(p0: f64, v0: f64, a0: f64, p1: f64, duration_s: f64) -> Self {
        let t = duration_s;
        let (c0, c1, c2) = (p0, v0 * t, 0.5 * a0 * t * t);
        let rhs = [p1 - (c0 + c1 + c2), -(c1 + 2.0 * c2), -2.0 * c2, 0.0];
        let mut c = [c0, c1, c2, 0.0, 0.0, 0.0, 0.0, 0.0];
        for (k, row) in END_INV.iter().enumerate() {
            c[4 + k] = row.iter().zip(rhs.iter()).map(|(a, b)| a * b).sum();
        }
        Septic { c }
    }

    /// (position, d/ds, d²/ds²) at s ∈ [0, 1].
    fn eval(&self, s: f64) -> (f64, f64, f64) {
        let c = &self.c;
        let mut p = 0.0;
        let mut d = 0.0;
        let mut dd = 0.0;
        for i in (0..8).rev() {
            p = p * s + c[i];
            if i >= 1 {
                d = d * s + i as f64 * c[i];
            }
            if i >= 2 {
                dd = dd * s + (i * (i - 1)) as f64 * c[i];
            }
        }
        (p, d, dd)
    }
}

/// Where a trajectory puts the drone at one time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrajPoint {
    pub pos_m: Vector3<f64>,
    pub vel_mps: Vector3<f64>,
    pub acc_mps2: Vector3<f64>,
    pub yaw_rad: f64,
    pub yaw_rate_radps: f64,
}

/// A planned flight from one state to a goal at rest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trajectory {
    axes: [Septic; 4],
    start_s: f64,
    duration_s: f64,
}

impl Trajectory {
    /// Plan from `from` (at time `start_s`) to `to_m` with `to_yaw_rad` in
    /// `duration_s` (> 0). Yaw turns the short way.
    pub fn plan(
        from: &TrajPoint,
        to_m: Vector3<f64>,
        to_yaw_rad: f64,
        start_s: f64,
        duration_s: f64,
    ) -> Self {
        let yaw_end = from.yaw_rad + super::pid::wrap_pi(to_yaw_rad - from.yaw_rad);
        let axis = |i: usize| {
            Septic::new(
                from.pos_m[i],
                from.vel_mps[i],
                from.acc_mps2[i],
                to_m[i],
                duration_s,
            )
        };
        Trajectory {
            axes: [
                axis(0),
                axis(1),
                axis(2),
                Septic::new(from.yaw_rad, from.yaw_rate_radps, 0.0, yaw_end, duration_s),
            ],
            start_s,
            duration_s,
        }
    }

    /// The time the goal is reached.
    pub fn end_s(&self) -> f64 {
        self.start_s + self.duration_s
    }

    /// The reference at `t_s` (the start before it, the goal after it).
    pub fn eval(&self, t_s: f64) -> TrajPoint {
        let s = ((t_s - self.start_s) / self.duration_s).clamp(0.0, 1.0);
        let inv_t = 1.0 / self.duration_s;
        let mut out = [(0.0, 0.0, 0.0); 4];
        for (o, a) in out.iter_mut().zip(self.axes.iter()) {
            let (p, d, dd) = a.eval(s);
            *o = (p, d * inv_t, dd * inv_t * inv_t);
        }
        TrajPoint {
            pos_m: Vector3::new(out[0].0, out[1].0, out[2].0),
            vel_mps: Vector3::new(out[0].1, out[1].1, out[2].1),
            acc_mps2: Vector3::new(out[0].2, out[1].2, out[2].2),
            yaw_rad: out[3].0,
            yaw_rate_radps: out[3].1,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(p: Vector3<f64>, v: Vector3<f64>) -> TrajPoint {
        TrajPoint {
            pos_m: p,
            vel_mps: v,
            acc_mps2: Vector3::zeros(),
            yaw_rad: 0.0,
            yaw_rate_radps: 0.0,
        }
    }

    #[test]
    fn starts_where_it_is_and_ends_at_rest_on_the_goal() {
        let from = at(Vector3::new(0.0, 0.0, 0.3), Vector3::new(0.5, 0.0, 0.0));
        let goal = Vector3::new(1.0, -1.0, 1.0);
        let tr = Trajectory::plan(&from, goal, 1.0, 2.0, 3.0);
        let a = tr.eval(2.0);
        assert!((a.pos_m - from.pos_m).norm() < 1e-12);
        assert!((a.vel_mps - from.vel_mps).norm() < 1e-12);
        let b = tr.eval(5.0);
        assert!((b.pos_m - goal).norm() < 1e-12);
        assert!(b.vel_mps.norm() < 1e-12 && b.acc_mps2.norm() < 1e-12);
        assert!((b.yaw_rad - 1.0).abs() < 1e-12);
        assert_eq!(tr.eval(9.0).pos_m, b.pos_m);
    }

    #[test]
    fn velocity_is_the_derivative_of_position() {
        let tr = Trajectory::plan(
            &at(Vector3::zeros(), Vector3::zeros()),
            Vector3::new(2.0, 1.0, 1.0),
            0.0,
            0.0,
            4.0,
        );
        let h = 1e-6;
        for t in [0.5, 1.7, 3.1] {
            let fd = (tr.eval(t + h).pos_m - tr.eval(t - h).pos_m) / (2.0 * h);
            assert!((fd - tr.eval(t).vel_mps).norm() < 1e-6);
        }
    }

    #[test]
    fn yaw_turns_the_short_way() {
        let mut from = at(Vector3::zeros(), Vector3::zeros());
        from.yaw_rad = 3.0;
        let tr = Trajectory::plan(&from, Vector3::zeros(), -3.0, 0.0, 1.0);
        let end = tr.eval(1.0).yaw_rad;
        assert!((end - (2.0 * std::f64::consts::PI - 3.0)).abs() < 1e-12);
    }
}
