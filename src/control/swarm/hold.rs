//! Stage 9 (the drones' onboard integral, estimated and cancelled) and the
//! hold before a high-level landing.

use super::*;

impl SwarmController {
    /// Hold the swarm still before a high-level landing (after the goal was
    /// reached): the references stop where they are and each drone is
    /// brought to rest one onboard-integral pull (see [`OnboardIntegral`])
    /// short of its reference, because a landing planned from where the
    /// drone hovers hands it to a trajectory that the wound-up integral
    /// then carries that pull further: so it lands on its reference.
    /// `out.ref_pos_m` holds where each drone is held; `out.targets_m` the
    /// setpoints (reference − 2 × pull), both made safe like any target;
    /// two setpoints that this brings nearer than `min_drone_gap_floor_m`
    /// keep less of it (see `unpull_crowded`), and their holds half of what
    /// they keep.
    pub fn hold_tick(&mut self, inp: &TickInput, out: &mut TickOutput) {
        let (fence, dt, usable) = self.begin_tick(inp);
        if !usable || !self.started {
            self.write(out, &fence, inp.t_s, false);
            return;
        }
        self.observe(inp, dt);
        self.leader.v = Vector2::zeros();
        for r in &mut self.followers {
            r.v = Vector2::zeros();
        }
        let ratio = self.onboard.per_s;
        let n = self.followers.len() + 1;
        self.hold_pts.clear();
        for i in 0..n {
            let r = self.drone_ref(i).p;
            let pull = self.onboard_i.get(i).copied().unwrap_or_default() * ratio;
            self.gather(inp.obstacles, r);
            let held = self.pulled(r, pull, &fence);
            self.hold_pts.push(held);
            self.setpoints[i] = self.pulled(r, pull * 2.0, &fence);
        }
        // Two setpoints pulled nearer than the floor keep less of the
        // pull, as in stage 9, and so do their holds.
        let mut pulled = std::mem::take(&mut self.setpoints_pulled);
        pulled.clone_from(&self.setpoints);
        self.unpull_crowded();
        for (i, before) in pulled.iter().enumerate() {
            let r = self.drone_ref(i).p;
            if self.setpoints[i] != *before {
                self.hold_pts[i] = r + (self.setpoints[i] - r) * 0.5;
            }
        }
        self.setpoints_pulled = pulled;
        self.write(out, &fence, inp.t_s, true);
        for (o, h) in out.ref_pos_m.iter_mut().zip(&self.hold_pts) {
            o.x = h.x;
            o.y = h.y;
        }
    }

    /// Stage 9, first half: integrate what each drone's onboard controller
    /// has integrated since the last tick, the setpoint it held minus its
    /// position (trapezoid over the two measurements), clipped as it clips.
    pub(super) fn observe(&mut self, inp: &TickInput, dt: f64) {
        let n = self.followers.len() + 1;
        self.onboard_i.resize(n, Vector2::zeros());
        self.last_meas.resize(n, None);
        let clip = self.onboard.clip_m_s;
        for i in 0..n {
            let meas = if i == 0 {
                xy(&inp.leader.pos_m)
            } else {
                inp.followers.get(i - 1).and_then(|s| xy(&s.pos_m))
            };
            if let (Some(now), Some(before), Some(sp)) =
                (meas, self.last_meas[i], self.setpoints.get(i))
            {
                let e = sp - (now + before) * 0.5;
                let acc = (self.onboard_i[i] + e * dt).map(|v| v.clamp(-clip, clip));
                if acc.x.is_finite() && acc.y.is_finite() {
                    self.onboard_i[i] = acc;
                }
            }
            self.last_meas[i] = meas;
        }
    }

    /// Stage 9, second half: each setpoint is its reference less the pull
    /// of the drone's onboard integral (`onboard.per_s` × the estimate), so
    /// the drone settles on the reference instead of overshooting it; then
    /// made safe from the reference (`pulled`: the gate's line, keep-out
    /// discs, fence). Where that brings two setpoints nearer than
    /// `min_drone_gap_floor_m`, they keep less of the pull this tick
    /// (`unpull_crowded`; their references are kept apart).
    pub(super) fn compensate(&mut self, inp: &TickInput, fence: &Fence) {
        let ratio = self.onboard.per_s;
        let n = self.followers.len() + 1;
        self.setpoints.resize(n, Vector2::zeros());
        let mut pulled = false;
        for i in 0..n {
            let r = self.drone_ref(i);
            let pull = self.onboard_i.get(i).copied().unwrap_or_default() * ratio;
            if pull.norm() < 1e-9 {
                self.setpoints[i] = r.p;
                continue;
            }
            pulled = true;
            self.gather(inp.obstacles, r.p);
            self.setpoints[i] = self.pulled(r.p, pull, fence);
        }
        if pulled {
            self.unpull_crowded();
        }
    }

    /// The setpoint `pull` short of the reference `r`, made safe from it
    /// (`safety::pulled_target`): not across the gate's line beside a post,
    /// not across a keep-out disc (`self.discs`, gathered round `r`), into
    /// the fence. The posts' discs are left to the gate rule: the pull
    /// across a post's keep-out is pushed out of it as before. (Drawn back
    /// at the posts too, the setpoints changed which hard flights tangle at
    /// the gate: in two of the 3400 random flights a drone then crossed the
    /// line beside a post.)
    fn pulled(&self, r: Vector2<f64>, pull: Vector2<f64>, fence: &Fence) -> Vector2<f64> {
        let to = self.between_posts(r, r - pull);
        let not_post = |o: &ObstacleView| !self.gate.as_ref().is_some_and(|g| g.is_post(o.pos_m));
        let sight = self
            .discs
            .iter()
            .zip(&self.near)
            .filter(|(_, o)| not_post(o))
            .map(|(d, _)| *d);
        safety::pulled_target(r, to, pull.norm(), sight, &self.discs, fence)
    }

    /// Halve the pull of every two setpoints nearer than the floor, twice,
    /// then drop it, leaving them on their references (a pass each, which
    /// also settles chains). Halved rather than dropped at once: a drone
    /// that loses its whole pull rests that far past its reference, which
    /// by the fence is past the geofence (two followers holding each
    /// other's slots by a wall, 0.1705 m apart with a 0.17 m floor).
    fn unpull_crowded(&mut self) {
        let floor = self.cfg.min_drone_gap_floor_m;
        self.drone_pts.clear();
        self.drone_pts.push(self.leader.p);
        self.drone_pts.extend(self.followers.iter().map(|r| r.p));
        const PASSES: usize = 3;
        for pass in 0..PASSES {
            self.drone_grid.rebuild(&self.setpoints, floor);
            let mut changed = false;
            for i in 0..self.setpoints.len() {
                let mut crowded = false;
                let sp = self.setpoints[i];
                self.drone_grid
                    .for_each_within(&self.setpoints, sp, floor, |j, _| crowded |= j != i);
                if crowded && self.setpoints[i] != self.drone_pts[i] {
                    let r = self.drone_pts[i];
                    self.setpoints[i] = if pass + 1 < PASSES {
                        r + (sp - r) * 0.5
                    } else {
                        r
                    };
                    changed = true;
                }
            }
            if !changed {
                break;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two followers' setpoints pulled 0.1 m toward each other, under the
    /// 0.17 m floor: each keeps half its pull (0.2 m apart), where it used
    /// to drop all of it.
    #[test]
    fn crowded_setpoints_keep_half_their_pull_when_that_is_enough() {
        let start = Vector2::new(0.0, 0.0);
        let mut ctl = SwarmController::new(
            crate::params::EXAMPLE_HARD,
            2,
            ControlConfig::default(),
            start,
            1.0,
        )
        .unwrap();
        let floor = ctl.cfg.min_drone_gap_floor_m;
        assert!(floor > 0.1 && floor < 0.2, "{floor}");
        ctl.leader.p = Vector2::new(-1.0, 0.0);
        ctl.followers[0].p = Vector2::new(1.0, 0.0);
        ctl.followers[1].p = Vector2::new(1.3, 0.0);
        ctl.setpoints = vec![ctl.leader.p, Vector2::new(1.1, 0.0), Vector2::new(1.2, 0.0)];
        ctl.unpull_crowded();
        assert_eq!(ctl.setpoints[0], ctl.leader.p);
        assert!(
            (ctl.setpoints[1] - Vector2::new(1.05, 0.0)).norm() < 1e-12,
            "{:?}",
            ctl.setpoints
        );
        assert!(
            (ctl.setpoints[2] - Vector2::new(1.25, 0.0)).norm() < 1e-12,
            "{:?}",
            ctl.setpoints
        );
        // Pulled onto the same point: each keeps a share of its pull, on
        // the way from its setpoint to its reference, and they end the
        // floor apart.
        let (r1, r2) = (ctl.followers[0].p, ctl.followers[1].p);
        let sp = Vector2::new(1.15, 0.0);
        ctl.setpoints = vec![ctl.leader.p, sp, sp];
        ctl.unpull_crowded();
        let (a, b) = (ctl.setpoints[1], ctl.setpoints[2]);
        assert!((a - b).norm() >= floor, "{a:?} {b:?}");
        for (q, r) in [(a, r1), (b, r2)] {
            let along = (q - r).dot(&(sp - r)) / (sp - r).norm_squared();
            assert!((0.0..=1.0).contains(&along) && (q - r).perp(&(sp - r)).abs() < 1e-12);
        }
    }
}
