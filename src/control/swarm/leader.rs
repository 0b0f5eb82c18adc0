//! The leader's stage of a tick: its pace from the links, the wait for
//! lagging followers (and when one counts as stuck), and the APF step with
//! its guard and safety.

use super::*;
use crate::control::config::tuning::{STUCK_AFTER_S, STUCK_MOVE_M, STUCK_RATE_MPS, WAIT_RANK_PER};

impl SwarmController {
    /// Update how long each lagging follower has been stuck: its reference
    /// has not got `STUCK_MOVE_M` away from where it was when it last did
    /// (pinned behind an obstacle, against the fence), or, while the leader
    /// waits for it, its lag has not shrunk by `STUCK_MOVE_M` (dithering
    /// between two keep-outs). A follower that moves but loses ground while
    /// the leader flies on (slowed near a person) is not stuck: the leader
    /// slows and waits for it.
    pub(super) fn watch_stuck(&mut self, dt: f64) {
        let free = self.cfg.stretch_free_frac * self.params.separation;
        let leader_waits = self.leader.v.norm() < STUCK_RATE_MPS;
        for i in 0..self.followers.len() {
            let (lag, p) = (self.lag_m[i], self.followers[i].p);
            if lag <= free {
                self.stuck_anchor_m[i] = p;
                self.stuck_best_m[i] = lag;
                self.stuck_s[i] = 0.0;
                self.waited_s[i] = 0.0;
                continue;
            }
            if (p - self.stuck_anchor_m[i]).norm() > STUCK_MOVE_M {
                self.stuck_anchor_m[i] = p;
                self.stuck_s[i] = 0.0;
            } else {
                self.stuck_s[i] += dt;
            }
            if !leader_waits || lag < self.stuck_best_m[i] - STUCK_MOVE_M {
                self.stuck_best_m[i] = lag;
                self.waited_s[i] = 0.0;
            } else {
                self.waited_s[i] += dt;
            }
            self.stuck_s[i] = self.stuck_s[i].max(self.waited_s[i]);
        }
    }

    /// Move the leader's reference toward `target`.
    pub(super) fn step_leader(&mut self, inp: &TickInput, fence: &Fence, target: Target, dt: f64) {
        let cfg = self.cfg;
        let prev = self.leader;
        self.watch_stuck(dt);

        // The gate's line beside the posts, across the whole fence.
        let reach_m = (fence.max_m - fence.min_m).norm();
        let walls = self.gate.as_ref().map(|g| g.walls(reach_m));
        let walls = walls.as_ref().map_or(&[][..], |w| &w[..]);
        let cap = wait_cap(
            &self.params,
            &cfg,
            &self.wait_lag_m,
            &self.stuck_s,
            &mut self.wait_scratch,
        ) * apf::soft_speed_cap(&cfg, prev.p, self.cruise_mps, inp.obstacles);
        let v_des = self.planner.desired_velocity(
            &cfg,
            &LeaderInput {
                t_s: inp.t_s,
                pos_m: prev.p,
                vel_mps: prev.v,
                goal_m: target.pos_m,
                goal_vel_mps: target.vel_mps,
                waypoint: target.waypoint,
                obstacles: inp.obstacles,
                speed_cap_mps: cap,
                fence,
                walls,
                cruise_mps: self.cruise_mps,
                extent_m: self.ring.iter().map(|o| o.norm()).fold(0.0, f64::max),
                ring_m: &self.slots,
            },
        );
        // The planned velocity is the state (acceleration-limited); the
        // reactive terms (separation, guard) act on top of it each tick
        // without accumulating into it.
        let plan_prev = self.leader_plan_v;
        let plan = plan_prev + cap_norm(v_des - plan_prev, cfg.max_accel_mps2 * dt);
        self.leader_plan_v = plan;
        // The leader has right of way: no separation push from its
        // followers (they yield; the safety stage's discs still keep it off
        // them), so a follower held in a corner cannot hold it off its goal.
        let mut v = apf::guard_velocity(&cfg, prev.p, plan, inp.obstacles);
        v = cap_norm(
            fence.brake_velocity(prev.p, v, cfg.fence_brake_per_s),
            cfg.safety_speed_mps,
        );
        self.discs.clear();
        for o in inp.obstacles {
            self.discs.push(keep_out(&cfg, o, prev.p));
        }
        self.push_drone_discs(0, prev.p);
        // Pushed off its plan (a post's keep-out, the fence, its guard), it
        // still does not cross the gate's line beside a post: as for a
        // follower, such a step slides along the line toward the opening.
        let step = self.between_posts(prev.p, prev.p + v * dt);
        let p = self.safe_step(prev.p, step, dt, fence);
        let v_new = (p - prev.p) / dt;
        self.leader = Ref { p, v: v_new };
    }
}

/// The leader's cruise speed its links allow (m/s): `pace_c_per_rad`
/// separations per radian of the link's natural frequency √(k/m), capped at
/// the cruise limit (see [`ControlConfig::pace_c_per_rad`]).
pub fn cruise_speed_mps(p: &ImpedanceParams, cfg: &ControlConfig) -> f64 {
    let v = cfg.pace_c_per_rad * p.separation * (p.stiffness / p.mass).sqrt();
    if v.is_finite() {
        v.min(cfg.max_speed_mps)
    } else {
        cfg.max_speed_mps
    }
}

/// The leader's waiting factor (0–1): 1 while the links are stretched less
/// than `stretch_free_frac` × c, falling to 0 at `stretch_stop_frac` × c;
/// the stretch is the `WAIT_RANK_PER` rank of the followers not stuck for
/// `STUCK_AFTER_S`, of their lags as waited for (`lags_m`: without the part
/// ahead along the leader's way). `scratch` is reused between ticks.
pub(super) fn wait_cap(
    p: &ImpedanceParams,
    cfg: &ControlConfig,
    lags_m: &[f64],
    stuck_s: &[f64],
    scratch: &mut Vec<f64>,
) -> f64 {
    scratch.clear();
    scratch.extend(
        lags_m
            .iter()
            .zip(stuck_s)
            .filter(|(l, s)| **s < STUCK_AFTER_S && l.is_finite())
            .map(|(l, _)| *l),
    );
    let rank = lags_m.len().div_ceil(WAIT_RANK_PER).max(1);
    let stretch = if scratch.len() < rank {
        0.0
    } else {
        let k = scratch.len() - rank;
        *scratch.select_nth_unstable_by(k, f64::total_cmp).1
    };
    let (free, stop) = (
        cfg.stretch_free_frac * p.separation,
        cfg.stretch_stop_frac * p.separation,
    );
    (1.0 - (stretch - free) / (stop - free)).clamp(0.0, 1.0)
}
