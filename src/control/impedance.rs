//! Virtual mass–spring–damper links, m·ẍ + d·ẋ + k·x = f(t), in the plane,
//! integrated *exactly*: the linear ODE is discretised with the matrix
//! exponential of its augmented system under a zero-order hold on f, so one
//! step is the true solution over dt for a force held constant over the step.
//! The discrete poles are e^{λ·dt} with Re λ < 0 for every m, k, d > 0: the
//! step is stable at any control rate and for every Table 1 parameter (the
//! public code's explicit overwrite diverged with the hard set at 24 Hz).
//! Owns the integrator and the link state; knows nothing about leaders,
//! obstacles or formations. Pure.

use nalgebra::{Matrix3, Vector2};

/// Mass (kg), stiffness (N/m) and damping (N·s/m) of one link.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkParams {
    pub mass: f64,
    pub stiffness: f64,
    pub damping: f64,
}

/// Parameters that do not make a stable link.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("link {field} = {value} must be finite and > 0")]
pub struct LinkError {
    pub field: &'static str,
    pub value: f64,
}

impl LinkParams {
    pub fn validate(&self) -> Result<(), LinkError> {
        for (field, value) in [
            ("mass", self.mass),
            ("stiffness", self.stiffness),
            ("damping", self.damping),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(LinkError { field, value });
            }
        }
        Ok(())
    }

    /// ½·m·v² + ½·k·x²: never grows while the force is zero.
    pub fn energy(&self, s: &LinkState) -> f64 {
        0.5 * self.mass * s.v_mps.norm_squared() + 0.5 * self.stiffness * s.x_m.norm_squared()
    }

    /// The slowest decay rate of the free response (1/s): d/2m when
    /// under-damped, the slow real pole otherwise.
    pub fn slowest_decay_per_s(&self) -> f64 {
        let (m, k, d) = (self.mass, self.stiffness, self.damping);
        let disc = d * d - 4.0 * m * k;
        if disc <= 0.0 {
            d / (2.0 * m)
        } else {
            // (d - √disc)/2m, written without cancellation.
            2.0 * k / (d + disc.sqrt())
        }
    }

    /// ∫|h(t)|dt of the force→position impulse response: the largest |x| a
    /// force of norm ≤ 1 can ever cause from rest. (1/k)·coth(πσ/2ω_d) when
    /// under-damped, 1/k otherwise.
    pub fn peak_gain_m_per_n(&self) -> f64 {
        let (m, k, d) = (self.mass, self.stiffness, self.damping);
        let sigma = d / (2.0 * m);
        let wd2 = k / m - sigma * sigma;
        if wd2 <= 0.0 {
            return 1.0 / k;
        }
        let a = std::f64::consts::PI * sigma / (2.0 * wd2.sqrt());
        1.0 / (k * a.tanh())
    }
}

/// Offset and its rate, per axis of the plane.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LinkState {
    pub x_m: Vector2<f64>,
    pub v_mps: Vector2<f64>,
}

impl LinkState {
    /// Keep |x| ≤ `max_m`: scale x back and drop the outward part of v
    /// (a hard end stop; it only ever removes energy).
    pub fn saturate(&mut self, max_m: f64) {
        let n = self.x_m.norm();
        if n > max_m && n > 0.0 {
            let u = self.x_m / n;
            self.x_m = u * max_m;
            let out = self.v_mps.dot(&u);
            if out > 0.0 {
                self.v_mps -= u * out;
            }
        }
    }

    pub fn is_finite(&self) -> bool {
        self.x_m
            .iter()
            .chain(self.v_mps.iter())
            .all(|v| v.is_finite())
    }
}

/// A link discretised for one dt: x' = φ₀₀x + φ₀₁v + γ₀f, v' = φ₁₀x + φ₁₁v + γ₁f.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkModel {
    params: LinkParams,
    dt_s: f64,
    phi: [[f64; 2]; 2],
    gamma: [f64; 2],
}

impl LinkModel {
    /// Discretise `params` for steps of `dt_s` (> 0).
    pub fn new(params: LinkParams, dt_s: f64) -> Result<Self, LinkError> {
        params.validate()?;
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(LinkError {
                field: "dt",
                value: dt_s,
            });
        }
        let (m, k, d) = (params.mass, params.stiffness, params.damping);
        // exp([[A, B], [0, 0]]·dt) = [[Φ, Γ], [0, 1]].
        #[rustfmt::skip]
        let aug = Matrix3::new(
            0.0,     1.0,     0.0,
            -k / m,  -d / m,  1.0 / m,
            0.0,     0.0,     0.0,
        ) * dt_s;
        let e = aug.exp();
        let phi = [[e[(0, 0)], e[(0, 1)]], [e[(1, 0)], e[(1, 1)]]];
        let gamma = [e[(0, 2)], e[(1, 2)]];
        if !phi
            .iter()
            .flatten()
            .chain(gamma.iter())
            .all(|v| v.is_finite())
        {
            return Err(LinkError {
                field: "dt",
                value: dt_s,
            });
        }
        Ok(LinkModel {
            params,
            dt_s,
            phi,
            gamma,
        })
    }

    pub fn params(&self) -> &LinkParams {
        &self.params
    }

    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// Advance `s` by one dt under the force `f_n` held over the step.
    pub fn step(&self, s: &mut LinkState, f_n: Vector2<f64>) {
        let [[a, b], [c, d]] = self.phi;
        let [g0, g1] = self.gamma;
        let x = s.x_m * a + s.v_mps * b + f_n * g0;
        let v = s.x_m * c + s.v_mps * d + f_n * g1;
        s.x_m = x;
        s.v_mps = v;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::{HARD_RANGES, SOFT_RANGES};
    use proptest::prelude::*;

    fn rk4_reference(p: &LinkParams, s0: LinkState, f: Vector2<f64>, t_s: f64) -> LinkState {
        let n = 20_000;
        let h = t_s / n as f64;
        let acc = |x: Vector2<f64>, v: Vector2<f64>| (f - x * p.stiffness - v * p.damping) / p.mass;
        let (mut x, mut v) = (s0.x_m, s0.v_mps);
        for _ in 0..n {
            let (k1x, k1v) = (v, acc(x, v));
            let (k2x, k2v) = (v + k1v * h / 2.0, acc(x + k1x * h / 2.0, v + k1v * h / 2.0));
            let (k3x, k3v) = (v + k2v * h / 2.0, acc(x + k2x * h / 2.0, v + k2v * h / 2.0));
            let (k4x, k4v) = (v + k3v * h, acc(x + k3x * h, v + k3v * h));
            x += (k1x + k2x * 2.0 + k3x * 2.0 + k4x) * h / 6.0;
            v += (k1v + k2v * 2.0 + k3v * 2.0 + k4v) * h / 6.0;
        }
        LinkState { x_m: x, v_mps: v }
    }

    #[test]
    fn one_step_is_the_exact_solution() {
        for p in [
            LinkParams {
                mass: 1.2,
                stiffness: 8.5,
                damping: 4.0,
            },
            LinkParams {
                mass: 5.0,
                stiffness: 0.5,
                damping: 1.5,
            },
            LinkParams {
                mass: 1.0,
                stiffness: 1.0,
                damping: 2.0,
            }, // critical
        ] {
            for dt in [1.0 / 24.0, 1.0 / 48.0, 0.7] {
                let model = LinkModel::new(p, dt).unwrap();
                let s0 = LinkState {
                    x_m: Vector2::new(0.3, -0.1),
                    v_mps: Vector2::new(-0.2, 0.5),
                };
                let f = Vector2::new(0.4, -0.25);
                let mut s = s0;
                model.step(&mut s, f);
                let r = rk4_reference(&p, s0, f, dt);
                assert!((s.x_m - r.x_m).norm() < 1e-10, "{p:?} dt {dt}");
                assert!((s.v_mps - r.v_mps).norm() < 1e-10, "{p:?} dt {dt}");
            }
        }
    }

    #[test]
    fn rejects_invalid_parameters() {
        let bad = LinkParams {
            mass: 0.0,
            stiffness: 1.0,
            damping: 1.0,
        };
        assert_eq!(LinkModel::new(bad, 0.02).unwrap_err().field, "mass");
        let ok = LinkParams {
            mass: 1.0,
            stiffness: 1.0,
            damping: f64::NAN,
        };
        assert_eq!(LinkModel::new(ok, 0.02).unwrap_err().field, "damping");
        let ok = LinkParams {
            mass: 1.0,
            stiffness: 1.0,
            damping: 1.0,
        };
        assert_eq!(LinkModel::new(ok, 0.0).unwrap_err().field, "dt");
    }

    #[test]
    fn saturation_bounds_and_removes_outward_rate() {
        let mut s = LinkState {
            x_m: Vector2::new(3.0, 4.0),
            v_mps: Vector2::new(0.6, 0.8),
        };
        s.saturate(1.0);
        assert!((s.x_m.norm() - 1.0).abs() < 1e-12);
        assert!(s.v_mps.norm() < 1e-12);
    }

    /// A (mass, stiffness, damping, force) point anywhere in the Table 1 box of
    /// either kind.
    fn table1_point() -> impl Strategy<Value = (LinkParams, f64)> {
        (
            any::<bool>(),
            0.0f64..=1.0,
            0.0f64..=1.0,
            0.0f64..=1.0,
            0.0f64..=1.0,
        )
            .prop_map(|(hard, a, b, c, e)| {
                let r = if hard { HARD_RANGES } else { SOFT_RANGES };
                let at =
                    |range: crate::params::Range, u: f64| range.min + u * (range.max - range.min);
                let p = LinkParams {
                    mass: at(r.mass, a),
                    stiffness: at(r.stiffness, b),
                    damping: at(r.damping, c),
                };
                (p, at(r.force, e))
            })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(96))]

        /// The follower link, forced as the controller forces it
        /// (f = −F·v_leader − m·a_leader) by any bounded leader motion, stays
        /// within the analytic bound ‖h‖₁·sup|f|; once the forcing stops its
        /// energy never grows and decays to 1e-6 of its value.
        #[test]
        fn follower_link_is_bounded_and_decays(
            (p, force) in table1_point(),
            dt_pick in 0usize..3,
            inputs in prop::collection::vec(
                ((-1.5f64..1.5, -1.5f64..1.5), (-3.0f64..3.0, -3.0f64..3.0), 1usize..40),
                1..40,
            ),
        ) {
            let dt = [1.0 / 24.0, 1.0 / 48.0, 1.0 / 240.0][dt_pick];
            let model = LinkModel::new(p, dt).unwrap();
            let mut s = LinkState::default();
            let mut sup_f: f64 = 0.0;
            for ((vx, vy), (ax, ay), hold) in inputs {
                let v = Vector2::new(vx, vy);
                let a = Vector2::new(ax, ay);
                let f = -v * force - a * p.mass;
                sup_f = sup_f.max(f.norm());
                for _ in 0..hold {
                    model.step(&mut s, f);
                    prop_assert!(s.is_finite());
                    let bound = p.peak_gain_m_per_n() * sup_f * (1.0 + 1e-9) + 1e-12;
                    prop_assert!(s.x_m.norm() <= bound, "|x| {} > bound {}", s.x_m.norm(), bound);
                }
            }
            let e0 = p.energy(&s);
            let mut e_prev = e0;
            let t_decay = 16.0 / p.slowest_decay_per_s();
            let steps = (t_decay / dt).ceil() as usize;
            for _ in 0..steps {
                model.step(&mut s, Vector2::zeros());
                let e = p.energy(&s);
                prop_assert!(e <= e_prev * (1.0 + 1e-12) + 1e-300, "energy grew {e_prev} -> {e}");
                e_prev = e;
            }
            prop_assert!(e_prev <= 1e-6 * e0 + 1e-30, "energy {e_prev} of {e0} after {t_decay} s");
        }
    }
}
