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

impl SwarmController {
    /// The drones' own paths apart over the next tracking lag, after every
    /// reference has moved (`safety::lead_kept`): the references keep
    /// their discs apart, but the drones trail them, and two drones trading
    /// sides (a follower going round its leader as the leader turns back)
    /// can be sent through each other. Of two drones whose straight paths
    /// to their references would come nearer than `min_drone_gap_floor_m`,
    /// the one that gives way (a follower to its leader, by the lags as for
    /// the discs, else the later one) has its reference drawn back toward
    /// it, just enough; where that cannot part them, or would bring its
    /// reference within the floor of another, the other's is drawn back
    /// instead, or both (the one giving way held where its drone is);
    /// where none of these can, the references' own discs stand.
    pub(super) fn keep_paths_apart(&mut self, dt: f64) {
        let n = self.followers.len() + 1;
        let need = self.cfg.min_drone_gap_floor_m;
        self.body_pts.clear();
        let mut lead = 0.0f64;
        for i in 0..n {
            let r = self.drone_ref(i).p;
            let m = self.last_meas.get(i).copied().flatten().unwrap_or(r);
            lead = lead.max((r - m).norm());
            self.body_pts.push(m);
        }
        let reach = need + 2.0 * lead;
        if !(reach.is_finite() && reach > 0.0) {
            return;
        }
        self.body_grid.rebuild(&self.body_pts, reach);
        let mut pairs = std::mem::take(&mut self.body_pairs);
        pairs.clear();
        self.body_grid
            .for_each_pair_within(&self.body_pts, reach, |a, b, _| pairs.push((a, b)));
        let yield_lag_m = YIELD_LAG_FRAC * self.params.separation;
        for &(a, b) in &pairs {
            let (give, keep) = if a == 0 {
                (b, a)
            } else if gives_way(&self.row_lag_m, yield_lag_m, a - 1, b - 1) {
                (a, b)
            } else {
                (b, a)
            };
            // The one that gives way draws its reference back; if that is
            // not enough, or would bring the two references nearer than the
            // floor (the setpoint guard's distance and a little), the other
            // does; failing that both (the one giving way holds still); if
            // none of these can, the reference stages' discs stand.
            let (mg, mk) = (self.body_pts[give], self.body_pts[keep]);
            let (rg, rk) = (self.drone_ref(give).p, self.drone_ref(keep).p);
            let give_alone = safety::lead_kept(mg, rg, mk, rk, need);
            if give_alone == Some(1.0) {
                continue;
            }
            // Each drawn back no faster than the safety stage lets a
            // reference move (from where it was last tick), so the setpoints
            // never jump: a crossing seen a tracking lag ahead is parted over
            // a few ticks.
            let (g, k) = (self.within_step(give, dt), self.within_step(keep, dt));
            let tries = [
                give_alone.map(|s| (g(mg + (rg - mg) * s), rk)),
                safety::lead_kept(mk, rk, mg, rg, need).map(|s| (rg, k(mk + (rk - mk) * s))),
                safety::lead_kept(mk, rk, mg, mg, need).map(|s| (g(mg), k(mk + (rk - mk) * s))),
            ];
            if let Some((pg, pk)) = tries.into_iter().flatten().find(|(pg, pk)| {
                (pg - pk).norm() >= need
                    && self.refs_clear_of(*pg, give, keep, need, reach)
                    && self.refs_clear_of(*pk, keep, give, need, reach)
            }) {
                self.move_ref(give, pg, dt);
                self.move_ref(keep, pk, dt);
            }
        }
        self.body_pairs = pairs;
    }

    /// True when `p` keeps `floor_m` from every reference but those of
    /// `me` and `pair` (the references near: their drones within `reach_m`
    /// of `p`).
    fn refs_clear_of(
        &self,
        p: Vector2<f64>,
        me: usize,
        pair: usize,
        floor_m: f64,
        reach_m: f64,
    ) -> bool {
        let mut clear = true;
        self.body_grid
            .for_each_within(&self.body_pts, p, reach_m, |j, _| {
                if j != me && j != pair && (self.drone_ref(j).p - p).norm() < floor_m {
                    clear = false;
                }
            });
        clear
    }

    /// Where reference `i` may be moved to on its way to a point: no
    /// further from where it was last tick than `safety_speed_mps` × `dt`.
    fn within_step(&self, i: usize, dt: f64) -> impl Fn(Vector2<f64>) -> Vector2<f64> {
        let r = self.drone_ref(i);
        let before = r.p - r.v * dt;
        let max_m = self.cfg.safety_speed_mps * dt;
        move |to: Vector2<f64>| before + cap_norm(to - before, max_m)
    }

    /// Put reference `i` at `p`, its velocity changed by the move.
    fn move_ref(&mut self, i: usize, p: Vector2<f64>, dt: f64) {
        let r = self.drone_ref_mut(i);
        r.v += (p - r.p) / dt;
        r.p = p;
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
