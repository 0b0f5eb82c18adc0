//! The host-side setpoint guard: the last check every low-level setpoint
//! passes before it leaves the host, independent of the controller that made
//! it (the Crazyflie firmware has no geofence). It clamps each setpoint into
//! the geofence (the arena less the controller's margins), limits how far it
//! moves from the last one sent (a speed limit), and keeps setpoints apart:
//! where two are closer than the minimum separation, the later drone keeps
//! its previous, checked setpoint, or the other one where the later one did
//! not move (the leader has right of way: it is never held). Counts every
//! intervention. Pure; allocation-free once warm.

use crate::control::safety::Fence;
use crate::geometry::Grid;
use crate::scene::Arena;
use nalgebra::{Vector2, Vector3};
use serde::Serialize;

/// How often the guard had to change a setpoint.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct GuardStats {
    /// Setpoints clamped into the geofence.
    pub fence: u32,
    /// Setpoints held back to the speed limit.
    pub speed: u32,
    /// Setpoints replaced by the previous one to keep drones apart.
    pub separation: u32,
}

/// The guard's limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GuardLimits {
    /// The geofence is the arena shrunk by this (m) …
    pub fence_margin_m: f64,
    /// … and the ceiling lowered by this (m).
    pub ceiling_margin_m: f64,
    /// Largest speed a setpoint may move at (m/s).
    pub max_speed_mps: f64,
    /// Smallest distance between two drones' setpoints (m, centre to centre).
    pub min_separation_m: f64,
}

#[derive(Debug, Clone)]
pub struct SetpointGuard {
    lo: Vector3<f64>,
    hi: Vector3<f64>,
    limits: GuardLimits,
    last: Vec<Option<Vector3<f64>>>,
    stats: GuardStats,
    grid: Grid,
    pts: Vec<Vector2<f64>>,
}

impl SetpointGuard {
    pub fn new(arena: &Arena, limits: GuardLimits, drones: usize) -> SetpointGuard {
        let fence = Fence::new(
            arena,
            limits.fence_margin_m,
            limits.ceiling_margin_m,
            f64::INFINITY,
        );
        SetpointGuard {
            lo: Vector3::new(fence.min_m.x, fence.min_m.y, 0.0),
            hi: Vector3::new(fence.max_m.x, fence.max_m.y, fence.z_m),
            limits,
            last: vec![None; drones],
            stats: GuardStats::default(),
            grid: Grid::new(),
            pts: Vec::with_capacity(drones),
        }
    }

    pub fn stats(&self) -> GuardStats {
        self.stats
    }

    /// Start (or restart) a stream: the first setpoint's step is measured
    /// from where each drone is.
    pub fn begin(&mut self, positions_m: impl IntoIterator<Item = Vector3<f64>>) {
        for (l, p) in self.last.iter_mut().zip(positions_m) {
            *l = p.iter().all(|v| v.is_finite()).then_some(p);
        }
    }

    /// Make `setpoints` (one per drone) safe to send after `dt_s`. Err when
    /// the separation cannot be restored (then nothing should be sent).
    pub fn apply(&mut self, setpoints: &mut [Vector3<f64>], dt_s: f64) -> Result<(), String> {
        if setpoints.len() != self.last.len() {
            return Err(format!(
                "{} setpoints for {} drones",
                setpoints.len(),
                self.last.len()
            ));
        }
        let max_step = self.limits.max_speed_mps * dt_s.max(0.0);
        for (sp, last) in setpoints.iter_mut().zip(&self.last) {
            let clamped = sp.sup(&self.lo).inf(&self.hi);
            if clamped != *sp {
                self.stats.fence += 1;
                *sp = clamped;
            }
            if let Some(l) = last {
                let step = *sp - l;
                let n = step.norm();
                if n > max_step && n > 0.0 {
                    self.stats.speed += 1;
                    *sp = l + step * (max_step / n);
                }
            }
        }
        self.separate(setpoints)?;
        for (l, sp) in self.last.iter_mut().zip(setpoints.iter()) {
            *l = Some(*sp);
        }
        Ok(())
    }

    /// Where two setpoints are too close, the higher-indexed drone keeps its
    /// previous setpoint; a few passes settle chains of such holds.
    fn separate(&mut self, setpoints: &mut [Vector3<f64>]) -> Result<(), String> {
        let min = self.limits.min_separation_m;
        if min <= 0.0 || setpoints.len() < 2 {
            return Ok(());
        }
        for _pass in 0..4 {
            self.pts.clear();
            self.pts.extend(setpoints.iter().map(|p| p.xy()));
            self.grid.rebuild(&self.pts, min);
            let mut changed = false;
            let mut conflict = None;
            for j in 1..setpoints.len() {
                let mut too_close = None;
                self.grid
                    .for_each_within(&self.pts, self.pts[j], min, |i, _| {
                        if i != j
                            && too_close.is_none()
                            && (setpoints[i] - setpoints[j]).norm() < min
                        {
                            too_close = Some(i);
                        }
                    });
                let Some(i) = too_close else { continue };
                // The later drone yields; where it is held already (it did
                // not move, the other moved into it), the other does, unless
                // that is the leader (which never yields).
                let (first, later) = (i.min(j), i.max(j));
                let moved = |k: usize| self.last[k].filter(|prev| *prev != setpoints[k]);
                let held = match (moved(later), moved(first)) {
                    (Some(prev), _) => Some((later, prev)),
                    (None, Some(prev)) if first != 0 => Some((first, prev)),
                    _ => None,
                };
                match held {
                    Some((k, prev)) => {
                        setpoints[k] = prev;
                        self.pts[k] = prev.xy();
                        self.stats.separation += 1;
                        changed = true;
                    }
                    None => conflict = Some((first, later)),
                }
            }
            if let Some((a, b)) = conflict {
                return Err(format!(
                    "drones {a} and {b} would be {:.2} m apart (minimum {min:.2} m)",
                    (setpoints[a] - setpoints[b]).norm()
                ));
            }
            if !changed {
                return Ok(());
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn guard(n: usize) -> SetpointGuard {
        let arena = Arena {
            min: [-2.0, -2.0],
            max: [2.0, 2.0],
            ceiling: 2.5,
        };
        SetpointGuard::new(
            &arena,
            GuardLimits {
                fence_margin_m: 0.1,
                ceiling_margin_m: 0.3,
                max_speed_mps: 2.0,
                min_separation_m: 0.15,
            },
            n,
        )
    }

    #[test]
    fn clamps_into_the_fence_and_under_the_ceiling() {
        let mut g = guard(1);
        let mut sp = [Vector3::new(5.0, -3.0, 4.0)];
        g.apply(&mut sp, 1.0).unwrap();
        assert_eq!(sp[0], Vector3::new(1.9, -1.9, 2.2));
        assert_eq!(g.stats().fence, 1);
    }

    #[test]
    fn limits_the_step_from_the_last_setpoint() {
        let mut g = guard(1);
        g.begin([Vector3::new(0.0, 0.0, 1.0)]);
        let mut sp = [Vector3::new(1.0, 0.0, 1.0)];
        g.apply(&mut sp, 0.1).unwrap();
        assert!((sp[0].x - 0.2).abs() < 1e-12);
        assert_eq!(g.stats().speed, 1);
        // Within the limit: untouched.
        let mut sp = [Vector3::new(0.3, 0.0, 1.0)];
        g.apply(&mut sp, 0.1).unwrap();
        assert_eq!(sp[0].x, 0.3);
        assert_eq!(g.stats().speed, 1);
    }

    #[test]
    fn the_later_drone_keeps_its_previous_setpoint() {
        let mut g = guard(3);
        let start = [
            Vector3::new(0.0, 0.0, 1.0),
            Vector3::new(0.5, 0.0, 1.0),
            Vector3::new(-0.5, 0.0, 1.0),
        ];
        g.begin(start);
        let mut sp = [
            Vector3::new(0.05, 0.0, 1.0),
            Vector3::new(0.12, 0.0, 1.0),
            Vector3::new(-0.4, 0.0, 1.0),
        ];
        // dt large enough that the speed limit does not interfere.
        g.apply(&mut sp, 1.0).unwrap();
        assert_eq!(sp[0], Vector3::new(0.05, 0.0, 1.0));
        assert_eq!(sp[1], start[1]);
        assert_eq!(sp[2], Vector3::new(-0.4, 0.0, 1.0));
        assert_eq!(g.stats().separation, 1);
        // Drones that were already too close cannot be fixed: refused.
        let mut g = guard(2);
        let mut sp = [Vector3::new(0.0, 0.0, 1.0), Vector3::new(0.05, 0.0, 1.0)];
        assert!(g.apply(&mut sp, 1.0).is_err());
    }

    #[test]
    fn a_follower_that_moves_into_a_still_one_is_held_not_the_still_one() {
        let mut g = guard(3);
        let start = [
            Vector3::new(-1.0, 0.0, 1.0),
            Vector3::new(0.0, 0.0, 1.0),
            Vector3::new(0.3, 0.0, 1.0),
        ];
        g.begin(start);
        // Follower 1 steps toward follower 2, which stays put.
        let mut sp = [start[0], Vector3::new(0.2, 0.0, 1.0), start[2]];
        g.apply(&mut sp, 1.0).unwrap();
        assert_eq!(
            sp[1], start[1],
            "the one that moved keeps its last setpoint"
        );
        assert_eq!(sp[2], start[2]);
        assert_eq!(g.stats().separation, 1);
        // The leader moving into a still follower is not held: refused.
        let mut g = guard(2);
        g.begin([Vector3::new(0.0, 0.0, 1.0), Vector3::new(0.3, 0.0, 1.0)]);
        let mut sp = [Vector3::new(0.2, 0.0, 1.0), Vector3::new(0.3, 0.0, 1.0)];
        assert!(g.apply(&mut sp, 1.0).is_err());
    }
}
