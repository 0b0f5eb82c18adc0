//! Drone–drone separation: the keep-out discs of the other references and
//! the repulsion between them, and who gives way to whom. The leader has
//! right of way over every follower; a follower lagging its place by
//! `YIELD_LAG_FRAC` × c more than another has right of way over that one
//! (by the lags of the last tick, so the order of updates does not matter):
//! inside a large formation the drones on their slots step aside for one
//! making its way back in, instead of walling it out.

use super::*;
use crate::control::config::tuning::{LEADER_GAP_FRAC, YIELD_LAG_FRAC};

impl SwarmController {
    /// Keep-out discs around the other references near `p`, so the safety
    /// stage never lets two targets meet. Followers keep `gap_m` from each
    /// other (previous positions) and from the leader (its new position:
    /// followers yield); the leader keeps only `LEADER_GAP_FRAC` of it (but
    /// at least `min_drone_gap_floor_m`), so its own followers cannot wall
    /// it in.
    ///
    /// Drones that give way to `me` get a smaller disc too (the leader's, but
    /// at least halfway from `min_drone_gap_floor_m` to the gap), after the
    /// others; it returns how many discs it pushed before them, so a
    /// follower's detour plans round only the drones that do not give way.
    pub(super) fn push_drone_discs(&mut self, me: usize, p: Vector2<f64>) -> usize {
        let gap = self.gap_m;
        let floor = self.cfg.min_drone_gap_floor_m;
        let small = (LEADER_GAP_FRAC * gap).max(floor).min(gap);
        // Halfway between the floor and the full gap: never at the floor
        // itself, the distance the mission's setpoint guard holds drones at.
        let yielding_r = small.max(0.5 * (floor + gap)).min(gap);
        let first = self.discs.len();
        let leader = self.leader.p;
        let yield_lag_m = YIELD_LAG_FRAC * self.params.separation;
        let dt = self.cfg.dt_s();
        let Self {
            drone_grid,
            drone_pts,
            discs,
            yield_discs,
            row_lag_m,
            followers,
            ..
        } = self;
        // Each disc grows by the other drone's step this tick (at its last
        // speed): both move at once, each against the other's last position.
        let step_m = |j: usize| followers.get(j - 1).map_or(0.0, |r| r.v.norm() * dt);
        // The leader's own small disc is not giving way: it has right of way.
        let gives_way = |j: usize| me != 0 && gives_way(row_lag_m, yield_lag_m, j - 1, me - 1);
        // One pass over the neighbours: blocking discs straight in, those of
        // drones that give way set aside to go after the leader's.
        yield_discs.clear();
        drone_grid.for_each_within(drone_pts, p, 2.0 * gap, |j, _| {
            if j == me || j == 0 {
                return;
            }
            if gives_way(j) {
                yield_discs.push(Disc {
                    centre_m: drone_pts[j],
                    radius_m: yielding_r + step_m(j),
                });
            } else {
                discs.push(Disc {
                    centre_m: drone_pts[j],
                    radius_m: if me == 0 { small } else { gap } + step_m(j),
                });
            }
        });
        if me != 0 {
            discs.push(Disc {
                centre_m: leader,
                radius_m: gap,
            });
        }
        let yielding = discs.len();
        discs.extend_from_slice(yield_discs);
        yielding - first
    }

    /// Repulsion of reference `me` (0 = leader) from the others within the
    /// separation distance: followers' previous positions (so the order of
    /// updates does not matter) and, for a follower, the leader's new one.
    pub(super) fn separation_push(&self, me: usize, p: Vector2<f64>) -> Vector2<f64> {
        let mut push = Vector2::zeros();
        let sep = self.sep_m;
        let yield_lag_m = YIELD_LAG_FRAC * self.params.separation;
        if sep <= 0.0 {
            return push;
        }
        let mut add = |q: Vector2<f64>, j: usize| {
            let d = (p - q).norm();
            if d >= sep {
                return;
            }
            let away = (p - q).try_normalize(1e-12).unwrap_or_else(|| {
                // Coincident: split deterministically by index.
                Vector2::new((me as f64 - j as f64).signum(), 0.0)
            });
            push += away * (self.cfg.k_sep_per_s * (sep - d));
        };
        // Only drones that do not give way to `me` push it.
        self.drone_grid
            .for_each_within(&self.drone_pts, p, sep, |j, _| {
                if j != me
                    && j != 0
                    && (me == 0 || !gives_way(&self.row_lag_m, yield_lag_m, j - 1, me - 1))
                {
                    add(self.drone_pts[j], j);
                }
            });
        if me != 0 {
            add(self.leader.p, 0);
        }
        push
    }
}

/// Follower `j` gives way to follower `me` (both 0-based): it lags its
/// place by `yield_lag_m` less than `me` does (by the lags in `lags_m`).
fn gives_way(lags_m: &[f64], yield_lag_m: f64, j: usize, me: usize) -> bool {
    match (lags_m.get(me), lags_m.get(j)) {
        (Some(a), Some(b)) => *b + yield_lag_m < *a,
        _ => false,
    }
}
