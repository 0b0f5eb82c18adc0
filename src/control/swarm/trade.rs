//! Slot trades: two followers whose references stand nearer each other's
//! slots than their own swap slots (ring place and column row alike), so a
//! pair that ended up on each other's sides (one came through a gate's mouth
//! on the other's side, one was passed by another in a column) does not have
//! to get past the other, or past the leader between them, to reach its
//! own. Without it two hard followers in `random-5014-n2` each tried to pass
//! the leader to its own slot for 24 s, turned back every 2 s, while the
//! leader waited. Owns the rule; the tick calls it once the slots for the
//! leader's new position are known.

use super::*;
use crate::control::config::tuning::{TRADE_GAIN_FRAC, TRADE_REACH_SPACINGS};

impl SwarmController {
    /// Swap the slots of every pair of followers where that shortens the
    /// pair's summed squared distance from reference to slot by more than
    /// (`TRADE_GAIN_FRAC` × c)², each follower lagging beyond the free
    /// stretch taking the best such partner whose slot lies within its lag
    /// (at most `TRADE_REACH_SPACINGS` × c) of it. Each trade lowers the
    /// whole swarm's sum by that much, so trades cannot go round in a circle
    /// while the drones stand still.
    pub(super) fn trade_slots(&mut self) {
        let n = self.followers.len();
        if n < 2 {
            return;
        }
        let c = self.params.separation;
        let free = self.cfg.stretch_free_frac * c;
        let min_gain_m2 = (TRADE_GAIN_FRAC * c).powi(2);
        let reach_m = TRADE_REACH_SPACINGS * c;
        if !(free.is_finite() && reach_m.is_finite() && reach_m > 0.0) {
            return;
        }
        let leader = self.leader.p;
        self.trade_pts.clear();
        self.trade_pts.extend(self.slots.iter().map(|o| leader + o));
        self.trade_grid.rebuild(&self.trade_pts, reach_m);
        for i in 0..n {
            let p_i = self.followers[i].p;
            let own_m2 = (p_i - self.trade_pts[i]).norm_squared();
            if own_m2.is_nan() || own_m2 <= free * free {
                continue;
            }
            let radius_m = own_m2.sqrt().min(reach_m);
            let (pts, refs) = (&self.trade_pts, &self.followers);
            let mut best: Option<(usize, f64)> = None;
            self.trade_grid.for_each_within(pts, p_i, radius_m, |j, _| {
                if j == i {
                    return;
                }
                let p_j = refs[j].p;
                let gain_m2 = own_m2 + (p_j - pts[j]).norm_squared()
                    - (p_i - pts[j]).norm_squared()
                    - (p_j - pts[i]).norm_squared();
                if gain_m2 > min_gain_m2 && best.is_none_or(|(_, g)| gain_m2 > g) {
                    best = Some((j, gain_m2));
                }
            });
            if let Some((j, _)) = best {
                self.swap_slots(i, j);
            }
        }
    }

    /// Follower `i` takes `j`'s slot and `j` takes `i`'s: the ring place,
    /// the column row, and the slots' recent motion (so neither slot's
    /// velocity jumps).
    fn swap_slots(&mut self, i: usize, j: usize) {
        self.ring.swap(i, j);
        self.slots.swap(i, j);
        self.slots_prev.swap(i, j);
        self.slot_vel.swap(i, j);
        self.trade_pts.swap(i, j);
        if let Some(g) = &mut self.gate {
            g.swap_rows(i, j);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::EXAMPLE_HARD;

    fn two_followers() -> SwarmController {
        SwarmController::new(
            EXAMPLE_HARD,
            2,
            ControlConfig::default(),
            Vector2::zeros(),
            1.0,
        )
        .unwrap()
    }

    #[test]
    fn followers_on_each_others_sides_trade_slots() {
        let mut ctl = two_followers();
        let ring = ctl.ring.clone();
        // Each reference just beside the other's slot.
        ctl.followers[0].p = ring[1] + Vector2::new(-0.1, 0.0);
        ctl.followers[1].p = ring[0] + Vector2::new(-0.1, 0.0);
        ctl.trade_slots();
        assert_eq!(ctl.slots, vec![ring[1], ring[0]]);
        assert_eq!(ctl.ring, vec![ring[1], ring[0]]);
        // Now each is beside its own: no trade back.
        ctl.trade_slots();
        assert_eq!(ctl.slots, vec![ring[1], ring[0]]);
    }

    #[test]
    fn followers_near_their_own_slots_keep_them() {
        let mut ctl = two_followers();
        let ring = ctl.ring.clone();
        // One far behind its slot, the other on its own: a trade would
        // only move the far one's distance onto the other.
        ctl.followers[0].p = ring[0] + Vector2::new(-1.0, 0.0);
        ctl.trade_slots();
        assert_eq!(ctl.slots, ring);
        // Halfway between the two slots the gain is nil: kept.
        let mid = (ring[0] + ring[1]) * 0.5;
        ctl.followers[0].p = mid;
        ctl.followers[1].p = mid + Vector2::new(0.0, 1e-3);
        ctl.trade_slots();
        assert_eq!(ctl.slots, ring);
    }
}
