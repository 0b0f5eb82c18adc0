//! Temporary obstacle links (the paper's local deflection): within r_imp of
//! an obstacle's surface, a drone's target is pushed away from it. The push a
//! drone at surface distance D asks for is gain·k_impF·r_imp·(1 − D/r_imp),
//! pointing away (at most k_impF·r_imp ≈ 0.29 m with the paper's constants);
//! the deflection follows it through a mass–spring–damper per obstacle kind,
//! derived from the retrieved link by [`super::ObstacleLinkRule`] (the same mass and
//! damping ratio, a natural frequency 4× the retrieved one's for people, 8×
//! for stands: a person's swerve is larger and gentler, a stand's smaller and
//! quicker), and relaxes back to zero, so the drone rejoins its slot, once
//! the obstacle is out of reach. Owns the demand law
//! and the deflection state; safety and avoidance guarantees live elsewhere.

use super::config::ControlConfig;
use super::impedance::{LinkError, LinkModel, LinkParams, LinkState};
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
    /// The links a swarm flying the retrieved link `retrieved` forms with
    /// obstacles, discretised for `dt_s`.
    pub fn new(cfg: &ControlConfig, retrieved: &LinkParams, dt_s: f64) -> Result<Self, LinkError> {
        Ok(ObstacleLinks {
            soft: LinkModel::new(cfg.soft_link.link(retrieved), dt_s)?,
            hard: LinkModel::new(cfg.hard_link.link(retrieved), dt_s)?,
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
    use crate::params::{ImpedanceParams, EXAMPLE_HARD, EXAMPLE_SOFT};

    fn view(kind: ObstacleKind, radius_m: f64) -> ObstacleView {
        ObstacleView::new(Vector2::zeros(), Vector2::zeros(), radius_m, kind)
    }

    fn link(p: &ImpedanceParams) -> LinkParams {
        LinkParams {
            mass: p.mass,
            stiffness: p.stiffness,
            damping: p.damping,
        }
    }

    /// Settle against a fixed obstacle; return (final deflection, time to 90 %,
    /// largest deflection on the way).
    fn settle(kind: ObstacleKind, p: &ImpedanceParams) -> (f64, f64, f64) {
        let cfg = ControlConfig::default();
        let links = ObstacleLinks::new(&cfg, &link(p), 1.0 / 48.0).unwrap();
        let o = view(kind, 0.1);
        let p = Vector2::new(0.1, 0.0); // on the surface
        let mut d = Deflection::default();
        let mut demand = Demand::default();
        links.add_demand(p, &o, &mut demand);
        let target = demand.soft_m.norm() + demand.hard_m.norm();
        let (mut t90, mut peak) = (f64::NAN, 0.0f64);
        for k in 0..48 * 60 {
            links.step(&mut d, &demand);
            peak = peak.max(d.offset_m().norm());
            if t90.is_nan() && d.offset_m().norm() >= 0.9 * target {
                t90 = k as f64 / 48.0;
            }
        }
        (d.offset_m().norm(), t90, peak)
    }

    #[test]
    fn soft_deflection_is_larger_and_slower_than_hard() {
        for p in [EXAMPLE_SOFT, EXAMPLE_HARD] {
            let (soft, t_soft, _) = settle(ObstacleKind::Soft, &p);
            let (hard, t_hard, _) = settle(ObstacleKind::Hard, &p);
            assert!(
                (soft - 0.45 * 0.65).abs() < 1e-3,
                "soft settles at k_impF·r_imp: {soft}"
            );
            assert!(soft > 1.5 * hard, "soft {soft} vs hard {hard}");
            assert!(t_soft > 1.5 * t_hard, "soft {t_soft} s vs hard {t_hard} s");
        }
    }

    /// The rule: the retrieved mass and damping ratio (at least 0.5), the
    /// natural frequency sped up per kind.
    #[test]
    fn obstacle_links_follow_the_retrieved_link() {
        let cfg = ControlConfig::default();
        let l = link(&EXAMPLE_SOFT);
        let o = cfg.soft_link.link(&l);
        let omega = |l: &LinkParams| (l.stiffness / l.mass).sqrt();
        let zeta = |l: &LinkParams| l.damping / (2.0 * (l.stiffness * l.mass).sqrt());
        assert_eq!(o.mass, l.mass);
        assert!((omega(&o) - 4.0 * omega(&l)).abs() < 1e-12);
        assert!((zeta(&o) - zeta(&l).max(0.5)).abs() < 1e-12);
        // A well-damped link keeps its damping ratio.
        let damped = LinkParams {
            damping: 3.0 * l.damping,
            ..l
        };
        assert!((zeta(&cfg.soft_link.link(&damped)) - zeta(&damped)).abs() < 1e-12);
    }

    /// Heavier retrieved links swerve more slowly; stiffer ones more quickly;
    /// more damping overshoots less.
    #[test]
    fn the_retrieved_parameters_shape_the_deflection() {
        let t = |p: ImpedanceParams| settle(ObstacleKind::Soft, &p).1;
        let heavy = ImpedanceParams {
            mass: 7.0,
            ..EXAMPLE_SOFT
        };
        let light = ImpedanceParams {
            mass: 3.0,
            ..EXAMPLE_SOFT
        };
        assert!(t(heavy) > t(light), "{} vs {}", t(heavy), t(light));
        let stiff = ImpedanceParams {
            stiffness: 0.9,
            ..EXAMPLE_SOFT
        };
        let limp = ImpedanceParams {
            stiffness: 0.1,
            ..EXAMPLE_SOFT
        };
        assert!(t(stiff) < t(limp), "{} vs {}", t(stiff), t(limp));
        let peak = |p: ImpedanceParams| settle(ObstacleKind::Hard, &p).2;
        let loose = ImpedanceParams {
            damping: 3.0,
            ..EXAMPLE_HARD
        };
        let firm = ImpedanceParams {
            damping: 5.0,
            ..EXAMPLE_HARD
        };
        assert!(
            peak(loose) > peak(firm),
            "{} vs {}",
            peak(loose),
            peak(firm)
        );
    }

    #[test]
    fn out_of_reach_asks_nothing_and_relaxes_to_zero() {
        let cfg = ControlConfig::default();
        let links = ObstacleLinks::new(&cfg, &link(&EXAMPLE_SOFT), 1.0 / 48.0).unwrap();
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
