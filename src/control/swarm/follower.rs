//! The followers' stage of a tick: the gate fold of the slots, each
//! follower's link and target, its own way round obstacles, other drones and
//! the gate's posts, and its safety.

use super::*;
use crate::control::config::tuning::{
    DETOUR_GROUP_GAP_M, DETOUR_SLACK_M, DETOUR_STILL_MPS, DETOUR_SWITCH_RAD, WAY_MIN_MPS,
};

/// Two ways round that turn within this (rad) of each other turn alike.
const TIE_RAD: f64 = 1e-9;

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
        let posts = self.gate.as_ref().map(|g| g.posts());
        let (mut v, side) = detour(
            &cfg,
            prev.p,
            v_aim,
            aim,
            &self.near,
            &self.discs[n_obstacle_discs..n_obstacle_discs + n_blocking],
            &mut self.detour_circles,
            &mut self.detour_grouped,
            self.detour_side[i],
            posts.as_ref().map_or(&[], |q| &q[..]),
        );
        self.detour_side[i] = side;
        v += self.separation_push(i + 1, prev.p);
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
        let p = self.safe_step(prev.p, step, dt, fence);
        // How far the reference is from where its link puts it, beyond the
        // deflection around obstacles: what the leader waits for.
        let lag = p - slot_m - defl.offset_m();
        self.lag_m[i] = lag.norm();
        self.wait_lag_m[i] = wait_lag_m(lag, self.leader_plan_v);
        Ref {
            p,
            v: (p - prev.p) / dt,
        }
    }
}

/// The part of a follower's lag `lag` (its reference less its place, m)
/// that the leader waits for, flying at `plan_v` (m/s): the lag without its
/// part ahead along the leader's way. A follower ahead of its place (a ring
/// drone in front of the leader that the fold puts in a row behind it) has
/// that part closed by the leader flying on, not by the leader waiting:
/// waited for, it stays in front, held there by the leader it must let by
/// (between two people before a gate the leader crawled for 6 s so).
fn wait_lag_m(lag: Vector2<f64>, plan_v: Vector2<f64>) -> f64 {
    match plan_v.try_normalize(WAY_MIN_MPS) {
        Some(way) => {
            let ahead = lag.dot(&way).max(0.0);
            (lag.norm_squared() - ahead * ahead).max(0.0).sqrt()
        }
        None => lag.norm(),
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
/// group of circles that blocks the straight way: an obstacle's keep-out
/// (its radius, the margin of its kind and a little) or another drone's disc
/// (`drones`, grown by the same little). The group is the first circle the
/// way enters and every circle joined to it by a gap narrower than
/// `DETOUR_GROUP_GAP_M` (a person beside a stand, a walker stopped by the
/// leader): the follower goes round the group's outer edge, on the side that
/// turns it least, instead of round whichever of them it meets first — which
/// changes from tick to tick where they nearly touch, and turned it back and
/// forth between the two ways. Only obstacles group, and not the gate's
/// posts. A side whose tangent runs straight into another circle is taken
/// only when the other is as blocked; where both turn alike, the target's
/// side of the line to the first circle's centre. Round a group of still
/// obstacles the side taken is kept (`DETOUR_SWITCH_RAD`), and a drone's
/// disc on its tangent does not close it; round a drone's disc or a walker
/// no side is kept. A gate's post is gone round alone, on its
/// target's side, keeping no side. Unchanged when the way is clear or the
/// drone is already inside the circle (the guard and the slide push it
/// out). `prefer` is the side taken last tick (+1 to the left, −1 to the
/// right, 0 none), returned for the next; `circles` and `grouped` are
/// scratch; `posts` are the gate's posts' centres (none without a gate).
#[allow(clippy::too_many_arguments)]
pub(super) fn detour(
    cfg: &ControlConfig,
    p: Vector2<f64>,
    v: Vector2<f64>,
    target: Vector2<f64>,
    near: &[ObstacleView],
    drones: &[Disc],
    circles: &mut Vec<(Vector2<f64>, f64)>,
    grouped: &mut Vec<bool>,
    prefer: f64,
    posts: &[Vector2<f64>],
) -> (Vector2<f64>, f64) {
    circles.clear();
    circles.extend(
        near.iter()
            .map(|o| (o.pos_m, o.radius_m + cfg.keep_out_m(o, DETOUR_SLACK_M))),
    );
    circles.extend(
        drones
            .iter()
            .map(|d| (d.centre_m, d.radius_m + DETOUR_SLACK_M)),
    );
    let to = target - p;
    let len = to.norm();
    let Some(dir) = to.try_normalize(1e-9) else {
        return (v, 0.0);
    };
    let circles = &*circles;
    // The first circle outside `skip` and among the first `upto` (the
    // obstacles come first, then the drones' discs) the ray p + t·dir
    // (0 < t ≤ len) enters.
    let first_hit = |dir: Vector2<f64>, len: f64, skip: &[bool], upto: usize| {
        let mut first: Option<(f64, usize)> = None;
        for (k, &(c, r)) in circles.iter().enumerate().take(upto) {
            if skip.get(k).copied().unwrap_or(false) {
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
            if first.is_none_or(|(a, _)| along < a) {
                first = Some((along, k));
            }
        }
        first
    };
    let Some((_, k)) = first_hit(dir, len, &[], circles.len()) else {
        return (v, 0.0);
    };
    grouped.clear();
    grouped.resize(circles.len(), false);
    grouped[k] = true;
    let n_obstacles = near.len();
    let is_post = |j: usize| j < n_obstacles && crate::control::gate::is_post(posts, circles[j].0);
    // The group: circles linked to the first by gaps too narrow to use,
    // those the drone is inside and those wholly beyond the target left out.
    // Only obstacles group, and of them not the gate's posts: a drone's
    // disc moves with the drone, and a group that takes it in changes as it
    // moves; a post's group would close the opening. A post is gone round
    // alone, on its target's side (through the opening, which `through`
    // aims at), and keeps no side: a side kept round a post can hold a
    // follower on its outside, where the gate's line stops it.
    let keeps_side = k < n_obstacles && !is_post(k);
    let mut grew = keeps_side;
    while grew {
        grew = false;
        for j in 0..n_obstacles {
            let (cj, rj) = circles[j];
            let d = cj - p;
            if grouped[j] || is_post(j) || d.norm() <= rj || d.dot(&dir) - rj > len {
                continue;
            }
            let joined = circles
                .iter()
                .zip(grouped.iter())
                .take(n_obstacles)
                .any(|(&(ci, ri), &g)| g && (cj - ci).norm() < ri + rj + DETOUR_GROUP_GAP_M);
            if joined {
                grouped[j] = true;
                grew = true;
            }
        }
    }
    // The group's angular extent seen from the drone, each side's edge as
    // the angle from `dir` (counter-clockwise positive) and the length of
    // its tangent.
    let mut left = (f64::NEG_INFINITY, 0.0);
    let mut right = (f64::INFINITY, 0.0);
    for (&(c, r), _) in circles.iter().zip(grouped.iter()).filter(|(_, g)| **g) {
        let d = c - p;
        let l = d.norm();
        let theta = dir.perp(&d).atan2(dir.dot(&d));
        let alpha = (r / l).clamp(-1.0, 1.0).asin();
        let reach = (l * l - r * r).max(0.0).sqrt();
        if theta + alpha > left.0 {
            left = (theta + alpha, reach);
        }
        if theta - alpha < right.0 {
            right = (theta - alpha, reach);
        }
    }
    let turn = |angle: f64| {
        let (s, c) = angle.sin_cos();
        Vector2::new(dir.x * c - dir.y * s, dir.x * s + dir.y * c)
    };
    // The side taken last tick keeps its place unless the other turns
    // less by `DETOUR_SWITCH_RAD`: where both turn about as much (the
    // target straight behind the group) the choice would flip each tick.
    // Only round still obstacles: a drone's disc moves, and a side kept
    // round it can send two followers circling each other; a walker moves
    // across, and the side kept becomes the long way round.
    let still = near
        .iter()
        .zip(grouped.iter())
        .all(|(o, &g)| !g || o.vel_mps.norm() < DETOUR_STILL_MPS);
    let prefer = if keeps_side && still { prefer } else { 0.0 };
    // A side whose edge lies behind the drone (the group wraps round it)
    // is no way round; of the others, the one that turns least, unless its
    // tangent runs into another circle and the other's does not. The side
    // kept is not left for a drone's disc on its tangent (the slide goes
    // round a drone): a disc that crosses one tick and is gone the next
    // would turn the follower to the long way round and back each tick.
    let sides = [
        (left.0, left.0, left.1, prefer > 0.0),
        (-right.0, right.0, right.1, prefer < 0.0),
    ]
    .map(|(a, angle, reach, kept)| {
        let open = a < std::f64::consts::PI;
        let upto = if kept { n_obstacles } else { circles.len() };
        let clear = open && first_hit(turn(angle), reach, grouped, upto).is_none();
        (a, angle, open, clear)
    });
    let bias = |k: usize| {
        let kept = (k == 0 && prefer > 0.0) || (k == 1 && prefer < 0.0);
        sides[k].0 - if kept { DETOUR_SWITCH_RAD } else { 0.0 }
    };
    // Where both turn alike (a circle dead ahead) the target's side of the
    // line to the first circle's centre decides, as it does for a lone
    // circle: the turns differ there only by rounding.
    let target_left = (circles[k].0 - p).perp(&to) >= 0.0;
    let left_first = if (bias(0) - bias(1)).abs() <= TIE_RAD {
        target_left
    } else {
        bias(0) < bias(1)
    };
    let by_turn = if left_first {
        [sides[0], sides[1]]
    } else {
        [sides[1], sides[0]]
    };
    let pick = by_turn
        .iter()
        .find(|s| s.3)
        .or_else(|| by_turn.iter().find(|s| s.2))
        .map(|s| s.1);
    match pick {
        Some(angle) if keeps_side => (turn(angle) * v.norm(), angle.signum()),
        Some(angle) => (turn(angle) * v.norm(), 0.0),
        // Wrapped round on both sides (a pocket): along the first circle's
        // nearer edge, as far as the way goes.
        None => {
            let (c, r) = circles[k];
            let d = c - p;
            let l = d.norm();
            let theta = dir.perp(&d).atan2(dir.dot(&d));
            let alpha = (r / l).clamp(-1.0, 1.0).asin();
            let angle = if theta >= 0.0 {
                theta - alpha
            } else {
                theta + alpha
            };
            (turn(angle) * v.norm(), 0.0)
        }
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::apf::tests::stand;
    use crate::params::ObstacleKind;

    #[test]
    fn the_leader_waits_for_a_lag_its_flying_on_would_lengthen_not_for_one_it_closes() {
        let east = Vector2::new(0.4, 0.0);
        // Behind its place (the reference west of it): all of it.
        assert!((wait_lag_m(Vector2::new(-1.0, 0.0), east) - 1.0).abs() < 1e-12);
        // Ahead of its place (a ring drone in front folding into a row
        // behind): the leader flying on closes it, nothing to wait for.
        assert_eq!(wait_lag_m(Vector2::new(1.0, 0.0), east), 0.0);
        // Ahead and beside it: only the part across the way.
        assert!((wait_lag_m(Vector2::new(0.6, 0.8), east) - 0.8).abs() < 1e-12);
        assert!((wait_lag_m(Vector2::new(-0.6, 0.8), east) - 1.0).abs() < 1e-12);
        // A leader at rest has no way: the whole lag.
        let rest = Vector2::new(WAY_MIN_MPS / 2.0, 0.0);
        assert!((wait_lag_m(Vector2::new(1.0, 0.0), rest) - 1.0).abs() < 1e-12);
    }

    /// The detour's heading from (−1.5, 0) toward (1.5, 0) at 1 m/s: its
    /// angle from +x (counter-clockwise positive) and the side returned.
    fn heading(near: &[ObstacleView], drones: &[Disc], prefer: f64) -> (f64, f64) {
        heading_posts(near, drones, prefer, &[])
    }

    /// As `heading`, with the gate's posts at `posts`.
    fn heading_posts(
        near: &[ObstacleView],
        drones: &[Disc],
        prefer: f64,
        posts: &[Vector2<f64>],
    ) -> (f64, f64) {
        let cfg = ControlConfig::default();
        let (v, side) = detour(
            &cfg,
            Vector2::new(-1.5, 0.0),
            Vector2::new(1.0, 0.0),
            Vector2::new(1.5, 0.0),
            near,
            drones,
            &mut Vec::new(),
            &mut Vec::new(),
            prefer,
            posts,
        );
        assert!((v.norm() - 1.0).abs() < 1e-12, "same speed: {v:?}");
        (v.y.atan2(v.x), side)
    }

    /// The angle (rad) at which the tangent from (−1.5, 0) grazes the circle
    /// a stand at `y` (x = 0) keeps, on its far side from the x axis.
    fn grazing_rad(y: f64) -> f64 {
        let cfg = ControlConfig::default();
        let r = 0.1 + cfg.keep_out_m(&stand(0.0, y), DETOUR_SLACK_M);
        let l = (1.5f64 * 1.5 + y * y).sqrt();
        (y.abs() / 1.5).atan() + (r / l).asin()
    }

    #[test]
    fn a_row_of_nearly_touching_stands_is_gone_round_as_one() {
        let cfg = ControlConfig::default();
        let r = 0.1 + cfg.keep_out_m(&stand(0.0, 0.0), DETOUR_SLACK_M);
        // Three stands across the way, their circles 0.04 m apart (less
        // than `DETOUR_GROUP_GAP_M`): round the outer one, not into the
        // gap beside the middle one that the way meets first.
        let pitch = 2.0 * r + 0.04;
        let row = [stand(0.0, -pitch), stand(0.0, 0.0), stand(0.0, pitch)];
        let (angle, side) = heading(&row, &[], 0.0);
        assert!(
            (angle.abs() - grazing_rad(pitch)).abs() < 1e-9,
            "{angle} vs {}",
            grazing_rad(pitch)
        );
        assert_eq!(side, angle.signum());
        // Far enough apart to fly between (a wide gap), the middle one is
        // passed alone.
        let pitch = 2.0 * r + 0.5;
        let apart = [stand(0.0, -pitch), stand(0.0, 0.0), stand(0.0, pitch)];
        let (angle, _) = heading(&apart, &[], 0.0);
        assert!((angle.abs() - (r / 1.5f64).asin()).abs() < 1e-9, "{angle}");
    }

    #[test]
    fn the_side_taken_is_kept_unless_the_other_turns_clearly_less() {
        let cfg = ControlConfig::default();
        let r = 0.1 + cfg.keep_out_m(&stand(0.0, 0.0), DETOUR_SLACK_M);
        let pitch = 2.0 * r + 0.04;
        let row = |up: f64| {
            [
                stand(0.0, up - pitch),
                stand(0.0, up),
                stand(0.0, up + pitch),
            ]
        };
        // Shifted 3 cm up, the right (lower) side turns a little less.
        let (angle, side) = heading(&row(0.03), &[], 0.0);
        assert!(angle < 0.0 && side == -1.0, "{angle} {side}");
        // Having gone left last tick, it stays left …
        let (angle, side) = heading(&row(0.03), &[], 1.0);
        assert!(angle > 0.0 && side == 1.0, "{angle} {side}");
        // … unless the right turns less by more than `DETOUR_SWITCH_RAD`.
        let up = 0.5;
        let gain = grazing_rad(up + pitch) - grazing_rad(up - pitch);
        assert!(gain > DETOUR_SWITCH_RAD, "{gain}");
        let (angle, side) = heading(&row(up), &[], 1.0);
        assert!(angle < 0.0 && side == -1.0, "{angle} {side}");
        // Round another drone's disc no side is kept: it moves.
        let disc = Disc {
            centre_m: Vector2::new(0.0, 0.03),
            radius_m: 0.25,
        };
        let (angle, side) = heading(&[], &[disc], 1.0);
        assert!(angle < 0.0 && side == 0.0, "{angle} {side}");
    }

    #[test]
    fn a_drone_on_the_kept_sides_tangent_does_not_turn_it_the_long_way() {
        let cfg = ControlConfig::default();
        // A stand 3 cm above the way: going below turns less. A drone's
        // disc 0.9 m along that side's tangent, well clear of the straight
        // way, closes it to a follower that has not taken a side yet …
        let s = stand(0.0, 0.03);
        let r = 0.1 + cfg.keep_out_m(&s, DETOUR_SLACK_M);
        let l = (1.5f64 * 1.5 + 0.03 * 0.03).sqrt();
        let below = (0.03f64 / 1.5).atan() - (r / l).asin();
        let tangent = Vector2::new(below.cos(), below.sin());
        let disc = Disc {
            centre_m: Vector2::new(-1.5, 0.0) + tangent * 0.9,
            radius_m: 0.05,
        };
        let off_way = disc.centre_m.y.abs() - disc.radius_m - DETOUR_SLACK_M;
        assert!(
            off_way > 0.05,
            "the disc is off the straight way: {off_way}"
        );
        let (angle, side) = heading(&[s], &[disc], 0.0);
        assert!(angle > 0.0 && side == 1.0, "fresh: {angle} {side}");
        // … but one already going below keeps going below, round the disc
        // by the slide: the disc that crossed this tick may be gone the
        // next, and leaving for the long way would flip it back and forth.
        let (angle, side) = heading(&[s], &[disc], -1.0);
        assert!(
            (angle - below).abs() < 1e-9 && side == -1.0,
            "kept: {angle} {side}"
        );
    }

    #[test]
    fn an_obstacle_beyond_the_drone_still_closes_the_kept_side() {
        let cfg = ControlConfig::default();
        // A wide stand across the way from (0, 0) to (10, 0); the side below
        // kept; a drone's disc 0.8 m along its tangent and a post 1.5 m
        // along it, both clear of the straight way and of the stand's group.
        let wide = ObstacleView::new(
            Vector2::new(3.0, 0.0),
            Vector2::zeros(),
            1.0,
            ObstacleKind::Hard,
        );
        let r = 1.0 + cfg.keep_out_m(&wide, DETOUR_SLACK_M);
        let below = -(r / 3.0f64).asin();
        let along = |t: f64| Vector2::new(below.cos(), below.sin()) * t;
        let disc = Disc {
            centre_m: along(0.8),
            radius_m: 0.05,
        };
        let post = ObstacleView::new(along(1.5), Vector2::zeros(), 0.02, ObstacleKind::Hard);
        let r_post = 0.02 + cfg.keep_out_m(&post, DETOUR_SLACK_M);
        assert!(post.pos_m.y.abs() > r_post, "the post is off the way");
        let gap = (post.pos_m - wide.pos_m).norm() - r - r_post;
        assert!(gap > DETOUR_GROUP_GAP_M, "not grouped: {gap}");
        let go = |near: &[ObstacleView]| {
            let (v, side) = detour(
                &cfg,
                Vector2::zeros(),
                Vector2::new(1.0, 0.0),
                Vector2::new(10.0, 0.0),
                near,
                &[disc],
                &mut Vec::new(),
                &mut Vec::new(),
                -1.0,
                &[],
            );
            (v.y.atan2(v.x), side)
        };
        // The drone alone does not close the kept side …
        let (angle, side) = go(&[wide]);
        assert!(
            (angle - below).abs() < 1e-9 && side == -1.0,
            "{angle} {side}"
        );
        // … the post beyond it does.
        let (angle, side) = go(&[wide, post]);
        assert!(angle > 0.0 && side == 1.0, "{angle} {side}");
    }

    #[test]
    fn a_gate_post_is_gone_round_on_its_targets_side_whatever_was_kept() {
        // A post just below the way: its target's side is above it (toward
        // the opening). A stand there would keep the side taken last tick
        // (below: it turns only 0.04 rad more); a post does not, and keeps
        // no side for the next tick.
        let post_at = Vector2::new(0.0, -0.03);
        let post = ObstacleView::new(post_at, Vector2::zeros(), 0.05, ObstacleKind::Hard);
        let (angle, side) = heading(&[post], &[], -1.0);
        assert!(angle < 0.0 && side == -1.0, "as a stand: {angle} {side}");
        let (angle, side) = heading_posts(&[post], &[], -1.0, &[post_at]);
        assert!(angle > 0.0 && side == 0.0, "as a post: {angle} {side}");
        // A stand joined to a post is not grouped with it (their group
        // would close the opening): the post alone is gone round, on its
        // target's side, where the pair's group would be gone round on the
        // other.
        let post_at = Vector2::new(0.0, 0.03);
        let post = ObstacleView::new(post_at, Vector2::zeros(), 0.05, ObstacleKind::Hard);
        let cfg = ControlConfig::default();
        let r_post = 0.05 + cfg.keep_out_m(&post, DETOUR_SLACK_M);
        let r_stand = 0.1 + cfg.keep_out_m(&stand(0.0, 0.0), DETOUR_SLACK_M);
        let below = stand(0.0, post_at.y - (r_post + r_stand + 0.04));
        let (angle, _) = heading(&[post, below], &[], 0.0);
        assert!(angle > 0.0, "as a stand, grouped: {angle}");
        let (angle, _) = heading_posts(&[post, below], &[], 0.0, &[post_at]);
        assert!(angle < 0.0, "as a post: {angle}");
    }

    #[test]
    fn no_side_is_kept_round_a_walker() {
        // A person 3 cm above the way: going below turns a little less. A
        // still one keeps the side taken last tick (above); a walking one
        // does not, since the side kept becomes the long way round as it
        // crosses.
        let person = |vy: f64| {
            ObstacleView::new(
                Vector2::new(0.0, 0.03),
                Vector2::new(0.0, vy),
                0.25,
                ObstacleKind::Soft,
            )
        };
        let (angle, _) = heading(&[person(0.0)], &[], 1.0);
        assert!(angle > 0.0, "still: {angle}");
        let (angle, _) = heading(&[person(0.5)], &[], 1.0);
        assert!(angle < 0.0, "walking: {angle}");
    }

    #[test]
    fn a_circle_dead_ahead_is_gone_round_to_the_left() {
        // Both ways turn alike: the tie goes to the left (the target's side
        // of the line to the centre, counted as left on the line), not to
        // whichever rounding favours.
        for x in [-0.7, 0.0, 0.9] {
            let (angle, side) = heading(&[stand(x, 0.0)], &[], 0.0);
            assert!(angle > 0.0 && side == 1.0, "{x}: {angle} {side}");
        }
    }
}
