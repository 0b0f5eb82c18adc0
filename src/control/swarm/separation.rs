//! Drone–drone separation: the keep-out discs of the other references and
//! the repulsion between them.

use super::*;

impl SwarmController {
    /// Keep-out discs around the other references near `p`, so the safety
    /// stage never lets two targets meet. Followers keep `gap_m` from each
    /// other (previous positions) and from the leader (its new position:
    /// followers yield); the leader keeps only `LEADER_GAP_FRAC` of it, so
    /// its own followers cannot wall it in.
    pub(super) fn push_drone_discs(&mut self, me: usize, p: Vector2<f64>) {
        let gap = self.gap_m;
        let r = if me == 0 { LEADER_GAP_FRAC * gap } else { gap };
        let leader = self.leader.p;
        let Self {
            drone_grid,
            drone_pts,
            discs,
            ..
        } = self;
        drone_grid.for_each_within(drone_pts, p, 2.0 * gap, |j, _| {
            if j != me && j != 0 {
                discs.push(Disc {
                    centre_m: drone_pts[j],
                    radius_m: r,
                });
            }
        });
        if me != 0 {
            discs.push(Disc {
                centre_m: leader,
                radius_m: r,
            });
        }
    }

    /// Repulsion of reference `me` (0 = leader) from the others within the
    /// separation distance: followers' previous positions (so the order of
    /// updates does not matter) and, for a follower, the leader's new one.
    pub(super) fn separation_push(&self, me: usize, p: Vector2<f64>) -> Vector2<f64> {
        let mut push = Vector2::zeros();
        let sep = self.sep_m;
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
        self.drone_grid
            .for_each_within(&self.drone_pts, p, sep, |j, _| {
                if j != me && j != 0 {
                    add(self.drone_pts[j], j);
                }
            });
        if me != 0 {
            add(self.leader.p, 0);
        }
        push
    }
}

/// The leader's keep-out from its followers, as a fraction of `gap_m`.
pub(super) const LEADER_GAP_FRAC: f64 = 0.6;
