//! Temporary obstacle links (the paper's local deflection): within r_imp of
//! an obstacle's surface, a drone's target is pushed away from it. The push a
//! drone at surface distance D asks for is gain·k_impF·r_imp·(1 − D/r_imp),
//! pointing away (at most k_impF·r_imp ≈ 0.29 m with the paper's constants);
//! the deflection follows it through a mass–spring–damper per obstacle kind
//! (soft: heavy and slow, so the swerve is large and gentle; hard: light and
//! stiff, so it is small and quick), and relaxes back to zero, so the drone
//! rejoins its slot, once the obstacle is out of reach. Owns the demand law
//! and the deflection state; safety and avoidance guarantees live elsewhere.

use super::config::ControlConfig;
use super::impedance::{LinkError, LinkModel, LinkState};
use super::ObstacleView;
use crate::params::ObstacleKind;
use nalgebra::Vector2;

/// One drone's deflection: one link per obstacle kind, added together.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Deflection {
    pub soft: LinkState,
    pub hard: LinkState,
}

impl Deflection {
    pub fn offset_m(&self) -> Vector2<f64> {
        self.soft.x_m + self.hard.x_m
    }
    pub fn rate_mps(&self) -> Vector2<f64> {
        self.soft.v_mps + self.hard.v_mps
    }
}

/// The discretised obstacle links for one dt, and the demand law.
#[derive(Debug, Clone, Copy)]
pub struct ObstacleLinks {
    soft: LinkModel,
    hard: LinkModel,
    soft_gain: f64,
    hard_gain: f64,
    r_imp_m: f64,
    k_imp_f: f64,
}

/// The accumulated pushes from obstacles of each kind near one drone.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Demand {
    pub soft_m: Vector2<f64>,
    pub hard_m: Vector2<f64>,
}

impl ObstacleLinks {
    pub fn new(cfg: &ControlConfig, dt_s: f64) -> Result<Self, LinkError> {
        Ok(ObstacleLinks {
            soft: LinkModel::new(cfg.soft_link.link, dt_s)?,
            hard: LinkModel::new(cfg.hard_link.link, dt_s)?,
            soft_gain: cfg.soft_link.gain,
            hard_gain: cfg.hard_link.gain,
            r_imp_m: cfg.r_imp_m,
            k_imp_f: cfg.k_imp_f,
        })
    }

    pub fn dt_s(&self) -> f64 {
        self.soft.dt_s()
    }

    /// The largest static deflection an obstacle of `kind` asks for (m).
    pub fn max_deflection_m(&self, kind: ObstacleKind) -> f64 {
        self.gain(kind) * self.k_imp_f * self.r_imp_m
    }

    fn gain(&self, kind: ObstacleKind) -> f64 {
        match kind {
            ObstacleKind::Soft => self.soft_gain,
            ObstacleKind::Hard => self.hard_gain,
        }
    }

    /// Reach of the links from an obstacle's centre: r_imp + its radius.
    pub fn reach_m(&self, o: &ObstacleView) -> f64 {
        self.r_imp_m + o.radius_m
    }

    /// Add the push obstacle `o` asks of a drone at `p` to `demand`.
    pub fn add_demand(&self, p: Vector2<f64>, o: &ObstacleView, demand: &mut Demand) {
        let r = p - o.pos_m;
        let c = r.norm();
        let surface = c - o.radius_m;
        if surface >= self.r_imp_m || c < 1e-9 {
            return;
        }
        let w = 1.0 - surface.max(0.0) / self.r_imp_m;
        let push = r / c * (self.max_deflection_m(o.kind) * w);
        match o.kind {
            ObstacleKind::Soft => demand.soft_m += push,
            ObstacleKind::Hard => demand.hard_m += push,
        }
    }

    /// Advance `d` one dt toward the (capped) demand: the static solution of
    /// each link is its demand.
    pub fn step(&self, d: &mut Deflection, demand: &Demand) {
        let cap = |v: Vector2<f64>, max: f64| {
            let n = v.norm();
            if n > max {
                v * (max / n)
            } else {
                v
            }
        };
        let soft = cap(demand.soft_m, self.max_deflection_m(ObstacleKind::Soft));
        let hard = cap(demand.hard_m, self.max_deflection_m(ObstacleKind::Hard));
        self.soft
            .step(&mut d.soft, soft * self.soft.params().stiffness);
        self.hard
            .step(&mut d.hard, hard * self.hard.params().stiffness);
        if !d.soft.is_finite() {
            d.soft = LinkState::default();
        }
        if !d.hard.is_finite() {
            d.hard = LinkState::default();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn view(kind: ObstacleKind, radius_m: f64) -> ObstacleView {
        ObstacleView {
            pos_m: Vector2::zeros(),
            vel_mps: Vector2::zeros(),
            radius_m,
            kind,
        }
    }

    /// Settle against a fixed obstacle; return (final deflection, time to 90 %).
    fn settle(kind: ObstacleKind) -> (f64, f64) {
        let cfg = ControlConfig::default();
        let links = ObstacleLinks::new(&cfg, 1.0 / 48.0).unwrap();
        let o = view(kind, 0.1);
        let p = Vector2::new(0.1, 0.0); // on the surface
        let mut d = Deflection::default();
        let mut demand = Demand::default();
        links.add_demand(p, &o, &mut demand);
        let target = demand.soft_m.norm() + demand.hard_m.norm();
        let mut t90 = f64::NAN;
        for k in 0..48 * 30 {
            links.step(&mut d, &demand);
            if t90.is_nan() && d.offset_m().norm() >= 0.9 * target {
                t90 = k as f64 / 48.0;
            }
        }
        (d.offset_m().norm(), t90)
    }

    #[test]
    fn soft_deflection_is_larger_and_slower_than_hard() {
        let (soft, t_soft) = settle(ObstacleKind::Soft);
        let (hard, t_hard) = settle(ObstacleKind::Hard);
        assert!(
            (soft - 0.45 * 0.65).abs() < 1e-3,
            "soft settles at k_impF·r_imp: {soft}"
        );
        assert!(soft > 1.5 * hard, "soft {soft} vs hard {hard}");
        assert!(t_soft > 2.0 * t_hard, "soft {t_soft} s vs hard {t_hard} s");
    }

    #[test]
    fn out_of_reach_asks_nothing_and_relaxes_to_zero() {
        let cfg = ControlConfig::default();
        let links = ObstacleLinks::new(&cfg, 1.0 / 48.0).unwrap();
        let o = view(ObstacleKind::Soft, 0.25);
        let mut demand = Demand::default();
        links.add_demand(Vector2::new(0.25 + 0.66, 0.0), &o, &mut demand);
        assert_eq!(demand, Demand::default());
        let mut d = Deflection::default();
        d.soft.x_m = Vector2::new(0.2, 0.0);
        for _ in 0..48 * 20 {
            links.step(&mut d, &demand);
        }
        assert!(d.offset_m().norm() < 1e-4);
    }
}
