//! The followers' stage of a tick: the gate fold of the slots, each
//! follower's link and target, its own way round obstacles, other drones and
//! the gate's posts, and its safety.

use super::*;
use crate::control::config::tuning::DETOUR_SLACK_M;

impl SwarmController {
    /// The slots for the leader's new position (folding toward the gate's
    /// column block and back), and how fast they moved.
    /// Past the gate and near the goal (a moving goal caught early, a goal
    /// just beyond the gate) the ring re-forms whatever the fold: the swarm
    /// lands in its ring.
    pub(super) fn fold_slots(&mut self, goal_m: Vector2<f64>, dt: f64) {
        let Some(g) = &mut self.gate else {
            return;
        };
        std::mem::swap(&mut self.slots_prev, &mut self.slots);
        g.record(self.leader.p);
        let mut sigma = g.fold(self.leader.p);
        if g.stage() == crate::control::gate::Stage::Done {
            sigma = sigma.min((goal_m - self.leader.p).norm() / g.ramp_m());
        }
        g.offsets(&self.ring, sigma, self.leader.p, &mut self.slots);
        for ((v, now), before) in self
            .slot_vel
            .iter_mut()
            .zip(&self.slots)
            .zip(&self.slots_prev)
        {
            *v = (now - before) / dt;
        }
    }

    /// Move follower `i`'s reference (returned, committed after all moved).
    ///
    /// The link is the paper's ODE driven by the leader's motion alone
    /// (F·v, plus the end stop): its offset is where the follower should be
    /// relative to its slot, and the constraints never write into it. The
    /// reference tracks slot + link + obstacle deflection — the target's own
    /// velocity plus `goal_gain_per_s` × the way still to go — around
    /// obstacles and other drones, so a follower held back by a person
    /// rejoins as soon as it is free rather than at the soft link's pace.
    pub(super) fn step_follower(
        &mut self,
        i: usize,
        inp: &TickInput,
        fence: &Fence,
        dt: f64,
    ) -> Ref {
        let cfg = self.cfg;
        let prev = self.followers[i];
        let slot = self.slots[i];
        self.gather(inp.obstacles, prev.p);
        let mut demand = Demand::default();
        for o in &self.near {
            self.obstacle_links.add_demand(prev.p, o, &mut demand);
        }
        self.obstacle_links.step(&mut self.deflections[i], &demand);
        let v_leader = self.leader.v;
        let m = self.params.mass;
        let mut f_ext = -v_leader * self.params.force;
        f_ext += end_stop(&self.links[i], m, cfg.max_stretch_m, cfg.end_stop_rad_s);
        self.link.step(&mut self.links[i], f_ext);
        if !self.links[i].is_finite() {
            self.links[i] = LinkState::default();
        }
        let n_obstacle_discs = self.discs.len();
        let n_blocking = self.push_drone_discs(i + 1, prev.p);
        let defl = self.deflections[i];
        let slot_m = fence.clamp(self.leader.p + slot);
        let free = slot_m + self.links[i].x_m + defl.offset_m();
        let v_slot = v_leader + self.slot_vel.get(i).copied().unwrap_or_default();
        let v_free = v_slot + self.links[i].v_mps + defl.rate_mps();

        // Through the gate, not round a post: in a column a follower not yet
        // across keeps to the leader's trail, and one whose way crosses the
        // gate's line outside the opening aims at its mouth first.
        // (The trail is where the leader flew; an obstacle that moved onto
        // it since is not flown into.)
        let aim = self.gate.as_ref().map_or(free, |g| {
            let on_trail = g
                .trail_aim(prev.p, free)
                .filter(|a| segment_clear(&cfg, prev.p, *a, &self.near));
            g.through(prev.p, on_trail.unwrap_or(free))
        });
        let v_track = v_free + (free - prev.p) * cfg.goal_gain_per_s;
        let v_aim = if aim == free {
            v_track
        } else {
            (aim - prev.p).try_normalize(1e-9).unwrap_or_default() * v_track.norm()
        };
        // Around an obstacle that stands between the follower and its target,
        // not into it: the follower plans its own way round (round the drones
        // that do not give way to it; those that do step aside).
        let mut v = detour(
            &cfg,
            prev.p,
            v_aim,
            aim,
            &self.near,
            &self.discs[n_obstacle_discs..n_obstacle_discs + n_blocking],
        ) + self.separation_push(i + 1, prev.p);
        // A follower may outrun its leader's cruise speed by the ratio
        // follower_max / max_speed to catch up (so soft swarms rejoin
        // gently, hard ones briskly). Near a person it slows as the leader
        // does, to the same cap, from its own top speed (no step down to the
        // cruise speed at the edge of the zone).
        let cap = apf::soft_speed_cap(
            &cfg,
            prev.p,
            self.cruise_mps * cfg.follower_max_speed_mps / cfg.max_speed_mps,
            &self.near,
        );
        v = cap_norm(v, cap);
        v = prev.v + cap_norm(v - prev.v, 1.5 * cfg.max_accel_mps2 * dt);
        v = apf::guard_velocity(&cfg, prev.p, v, &self.near);
        // Around another drone's keep-out disc rather than into it, on the
        // side of the slot: a follower behind the leader goes round it.
        let toward = slot_m - prev.p;
        v = slide_around(
            prev.p,
            v,
            &self.discs[n_obstacle_discs..],
            toward,
            self.gap_m,
        );
        // The guard and the slide turn the velocity; neither may lift it
        // above the cap (the slow-down near a person holds whatever the way).
        v = cap_norm(v, cap.max(guard_floor_mps(&cfg, prev.p, &self.near)));
        // Beside a drone that gives way to it, moving relative to the
        // formation no faster than that drone's disc radius per tracking lag:
        // the drone trails its reference by about the lag, and a reference
        // swinging round a disc faster than that (pushing through a crowd
        // that steps aside) has its drone cut the corner into the other.
        if let Some(r) = self.discs[n_obstacle_discs + n_blocking..]
            .iter()
            .filter(|d| (prev.p - d.centre_m).norm() - d.radius_m < self.gap_m)
            .map(|d| d.radius_m)
            .reduce(f64::min)
        {
            v = v_slot + cap_norm(v - v_slot, r / cfg.tracking_lag_s);
        }
        v = cap_norm(
            fence.brake_velocity(prev.p, v, cfg.fence_brake_per_s),
            cfg.safety_speed_mps,
        );
        let step = self.between_posts(prev.p, prev.p + v * dt);
        let p = safety::safe_target(prev.p, step, dt, cfg.safety_speed_mps, &self.discs, fence);
        // How far the reference is from where its link puts it, beyond the
        // deflection around obstacles: what the leader waits for.
        self.lag_m[i] = (p - slot_m - defl.offset_m()).norm();
        Ref {
            p,
            v: (p - prev.p) / dt,
        }
    }
}

/// True when the segment from `a` to `b` keeps out of every obstacle's
/// detour circle (its keep-out and `DETOUR_SLACK_M`).
fn segment_clear(
    cfg: &ControlConfig,
    a: Vector2<f64>,
    b: Vector2<f64>,
    near: &[ObstacleView],
) -> bool {
    near.iter().all(|o| {
        crate::geometry::segment_distance(o.pos_m, a, b)
            >= o.radius_m + cfg.keep_out_m(o, DETOUR_SLACK_M)
    })
}

/// The end stop's force on a link stretched beyond `max_m`: a spring of
/// natural frequency `w_rad_s` on the excess, critically damped while the
/// stretch still grows.
pub(super) fn end_stop(l: &LinkState, mass: f64, max_m: f64, w_rad_s: f64) -> Vector2<f64> {
    let n = l.x_m.norm();
    if n <= max_m {
        return Vector2::zeros();
    }
    let u = l.x_m / n;
    let outward = l.v_mps.dot(&u).max(0.0);
    -u * (mass * w_rad_s * w_rad_s * (n - max_m) + 2.0 * mass * w_rad_s * outward)
}

/// A follower's velocity toward `target`, turned along the tangent of the
/// first circle that blocks the straight way: an obstacle's keep-out (its
/// radius, the margin of its kind and a little) or another drone's disc
/// (`drones`, grown by the same little). It goes round on the side the target lies, unless
/// that side's tangent runs straight into another circle (squeezed between
/// a post and a parked drone): then the other way. The follower goes round
/// stands, people and drones the leader passed instead of pressing against
/// them. Unchanged when the way is clear or the drone is already inside the
/// circle (the guard and the slide push it out).
pub(super) fn detour(
    cfg: &ControlConfig,
    p: Vector2<f64>,
    v: Vector2<f64>,
    target: Vector2<f64>,
    near: &[ObstacleView],
    drones: &[Disc],
) -> Vector2<f64> {
    let circles = near
        .iter()
        .map(|o| (o.pos_m, o.radius_m + cfg.keep_out_m(o, DETOUR_SLACK_M)))
        .chain(
            drones
                .iter()
                .map(|d| (d.centre_m, d.radius_m + DETOUR_SLACK_M)),
        );
    let to = target - p;
    let len = to.norm();
    let Some(dir) = to.try_normalize(1e-9) else {
        return v;
    };
    // The first circle the ray p + t·dir (0 < t ≤ len) enters, if any.
    let first_hit = |dir: Vector2<f64>, len: f64, skip: Option<usize>| {
        let mut first: Option<(f64, usize, Vector2<f64>, f64)> = None;
        for (k, (c, r)) in circles.clone().enumerate() {
            if Some(k) == skip {
                continue;
            }
            let d = c - p;
            let along = d.dot(&dir);
            if d.norm() <= r || along <= 0.0 || along - r > len {
                continue;
            }
            if (d - dir * along).norm() >= r {
                continue;
            }
            if first.is_none_or(|(a, ..)| along < a) {
                first = Some((along, k, c, r));
            }
        }
        first
    };
    let Some((_, k, c, r)) = first_hit(dir, len, None) else {
        return v;
    };
    let d = c - p;
    let l = d.norm();
    let alpha = (r / l).clamp(-1.0, 1.0).asin();
    let u = d / l;
    let tangent = |side: f64| {
        let (sa, ca) = (side * alpha).sin_cos();
        Vector2::new(u.x * ca - u.y * sa, u.x * sa + u.y * ca)
    };
    // The target's side of the line to the circle's centre first.
    let side = if d.perp(&to) >= 0.0 { 1.0 } else { -1.0 };
    let reach = (l * l - r * r).max(0.0).sqrt();
    let pick = [side, -side]
        .into_iter()
        .find(|s| first_hit(tangent(*s), reach, Some(k)).is_none())
        .unwrap_or(side);
    tangent(pick) * v.norm()
}

/// Turn the part of `v` that heads into a disc tangential (same speed),
/// progressively within `band_m` of the disc's edge, on the side `toward`
/// points to: a drone slides around another drone's keep-out disc instead
/// of stopping against it.
pub(super) fn slide_around(
    p: Vector2<f64>,
    mut v: Vector2<f64>,
    discs: &[Disc],
    toward: Vector2<f64>,
    band_m: f64,
) -> Vector2<f64> {
    for d in discs {
        let r = p - d.centre_m;
        let Some(n) = r.try_normalize(1e-9) else {
            continue;
        };
        let gap = r.norm() - d.radius_m;
        let inward = -v.dot(&n);
        if gap >= band_m || inward <= 0.0 {
            continue;
        }
        let lambda = (1.0 - gap / band_m).clamp(0.0, 1.0);
        // On the side the velocity already turns to (the detour's choice);
        // head-on, on the side `toward` points to.
        let mut t = Vector2::new(-n.y, n.x);
        let along = t.dot(&v);
        let side = if along.abs() > 0.1 * v.norm() {
            along
        } else {
            t.dot(&toward)
        };
        if side < 0.0 {
            t = -t;
        }
        v += (n + t) * (inward * lambda);
    }
    v
}

/// The least speed a drone must keep near moving obstacles whatever its cap:
/// that of the fastest one within d₀ of its keep-out circle (m/s), so a
/// drone can always step out of the way of a person walking into it.
pub(super) fn guard_floor_mps(cfg: &ControlConfig, p: Vector2<f64>, near: &[ObstacleView]) -> f64 {
    near.iter()
        .filter(|o| (p - o.pos_m).norm() - o.radius_m - cfg.keep_out_m(o, 0.0) < cfg.d0_m)
        .map(|o| o.vel_mps.norm())
        .fold(0.0, f64::max)
}
