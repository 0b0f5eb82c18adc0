//! Gate passage: the swarm flies *through* the gate, not around it. The
//! leader's plan gets two waypoints on the gate's centre line — an approach
//! point before the gate, then an exit point beyond it — so it crosses the
//! gate along its normal; and where the formation is wider than the gate
//! leaves room for (the free width between the posts less the hard margin on
//! each side), it folds into a block of columns, one column per `c` of free
//! width (a single file for a narrow gate), the leader in front, before the
//! first drone reaches the posts, and unfolds once the last one is through.
//! The fold is driven by the leader's position along the normal, eased in
//! and out, so slots move smoothly. Owns the passage's geometry and stage;
//! pure (positions in, waypoints and slot offsets out).

use super::config::tuning::{
    ARRIVE_M, BEFORE_M, LINE_MARGIN_M, LINE_STEP_M, LOOKAHEAD_M, STILL_MPS, TRAIL_AHEAD_M,
    TRAIL_JOIN_SEPARATIONS, WAYPOINT_SLACK_M,
};
use super::config::ControlConfig;
use super::nav::Wall;
use super::trail::Trail;
use super::ObstacleView;
use crate::scene::Gate;
use nalgebra::Vector2;

/// Where the leader is in the passage.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// Heading for the approach point.
    Approach,
    /// On the centre line, through the gate to the exit point.
    Through,
    /// Past the exit point: the goal again.
    Done,
}

/// A gate the swarm cannot fly through.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "gate: posts at ({:.2}, {:.2}) and ({:.2}, {:.2}) leave {clear_m:.2} m between them; a drone \
     needs {needed_m:.2} m (the {margin_m:.2} m hard margin on each side)",
    posts[0][0], posts[0][1], posts[1][0], posts[1][1]
)]
pub struct GateTooNarrow {
    pub posts: [[f64; 2]; 2],
    pub clear_m: f64,
    pub needed_m: f64,
    pub margin_m: f64,
}

/// One gate's passage for one swarm.
#[derive(Debug, Clone, PartialEq)]
pub struct GatePassage {
    /// The posts' centres (m).
    posts: [Vector2<f64>; 2],
    centre: Vector2<f64>,
    /// Unit normal, from the start's side to the goal's.
    normal: Vector2<f64>,
    /// Unit vector along the posts.
    along: Vector2<f64>,
    /// The fold is complete this far before the gate (m, along the normal).
    approach_m: f64,
    /// … and held until the leader is this far past it (m).
    hold_m: f64,
    /// Length of each ease in and out (m).
    ramp_m: f64,
    /// Where the leader leaves the centre line (m past the gate).
    exit_m: f64,
    /// … which is at most this (m: just short of the goal's distance).
    exit_goal_m: f64,
    /// Half the free width between the posts, less the hard margin (m).
    half_width_m: f64,
    /// Half the distance between the posts' centres (m).
    half_span_m: f64,
    /// Where the approach point is (m before the gate): the fold's distance,
    /// or closer to the gate where an obstacle stands there.
    waypoint_m: f64,
    /// The folded offsets, one per follower (equal to the ring when the
    /// ring fits through): a row's distance behind the leader along −normal
    /// and a lane's offset along the posts.
    folded: Vec<Vector2<f64>>,
    /// The ring does not fit: the rows take their places along the leader's
    /// trail (so the column bends round what the leader went round).
    column: bool,
    trail: Trail,
    /// ±1: the posts' direction is the normal turned this way by 90°.
    lane_sign: f64,
    /// The formation's separation c (m).
    separation_m: f64,
    stage: Stage,
}

impl GatePassage {
    /// The passage through `gate` for a swarm going from `start` to `goal`
    /// in the formation `ring` (offsets from the leader) of separation `c`.
    /// None when the gate is not between them; an error when no drone fits.
    pub fn plan(
        gate: &Gate,
        start: Vector2<f64>,
        goal: Vector2<f64>,
        ring: &[Vector2<f64>],
        separation_m: f64,
        cfg: &ControlConfig,
        obstacles: &[ObstacleView],
    ) -> Result<Option<GatePassage>, GateTooNarrow> {
        let a = Vector2::new(gate.posts[0][0], gate.posts[0][1]);
        let b = Vector2::new(gate.posts[1][0], gate.posts[1][1]);
        let margin = cfg.margin_hard_m;
        let clear = (b - a).norm() - 2.0 * gate.post_radius;
        let width = clear - 2.0 * margin;
        if width.is_nan() || width < 0.0 {
            return Err(GateTooNarrow {
                posts: gate.posts,
                clear_m: clear.max(0.0),
                needed_m: 2.0 * margin,
                margin_m: margin,
            });
        }
        let (Some(along), Some((centre, normal))) =
            ((b - a).try_normalize(1e-9), crossing(gate, start, goal))
        else {
            return Ok(None);
        };
        let s_start = (start - centre).dot(&normal);
        let s_goal = (goal - centre).dot(&normal);
        let extent = ring.iter().map(|o| o.norm()).fold(0.0, f64::max);
        let lateral = ring.iter().map(|o| o.dot(&along).abs()).fold(0.0, f64::max);
        let slack = margin + gate.post_radius;
        let approach_m = extent + slack;
        let ramp_m = extent.max(separation_m).max(0.5);
        // Still obstacles in front of the opening or just past it narrow the
        // way the folded swarm flies: it folds to what they leave free.
        let fold_width = width.min(free_width(
            centre,
            normal,
            along,
            0.5 * width,
            (-(approach_m + ramp_m), approach_m),
            obstacles,
            cfg,
        ));
        let fits = lateral <= 0.5 * fold_width;
        let folded = if fits {
            ring.to_vec()
        } else {
            column_block(ring, normal, along, fold_width, separation_m)
        };
        let depth = folded
            .iter()
            .map(|o| (-o.dot(&normal)).max(0.0))
            .fold(0.0, f64::max);
        // Folded before a ring drone ahead of the leader reaches the posts;
        // unfolded once the last row is a ring's reach past them.
        let hold_m = depth + extent + slack;
        // Re-formed by the time the leader reaches a goal close past the
        // gate (the swarm lands in its ring, not in the column).
        let hold_m = hold_m.min((s_goal - ramp_m).max(0.0));
        // The approach and exit points, on the centre line, with the line
        // between each and the gate clear of every obstacle's keep-out
        // circle (the gate's posts are not in the way on the line): an
        // obstacle on the line brings the point closer to the gate.
        let clear = |d: f64| {
            let q = centre + normal * d;
            obstacles
                .iter()
                .all(|o| (q - o.pos_m).norm() >= o.radius_m + cfg.keep_out_m(o, WAYPOINT_SLACK_M))
        };
        let reach = |want: f64, dir: f64| {
            let mut d = 0.0;
            while d + LINE_STEP_M <= want && clear(dir * (d + LINE_STEP_M)) {
                d += LINE_STEP_M;
            }
            if d + LINE_STEP_M > want && clear(dir * want) {
                want
            } else {
                d
            }
        };
        let waypoint_m = reach(approach_m.min(-s_start).max(0.0), -1.0);
        let exit_goal_m = s_goal - 0.05;
        let exit_m = reach(hold_m.min(exit_goal_m).max(0.0), 1.0);
        Ok(Some(GatePassage {
            posts: [a, b],
            centre,
            normal,
            along,
            approach_m,
            hold_m,
            ramp_m,
            exit_m,
            exit_goal_m,
            waypoint_m,
            half_width_m: 0.5 * width,
            half_span_m: 0.5 * (b - a).norm(),
            folded,
            column: !fits,
            // The whole passage's way: from where the fold starts to where
            // it ends, with the column's depth behind.
            trail: Trail::new(depth + approach_m + 2.0 * ramp_m + hold_m),
            separation_m,
            lane_sign: if perp(normal).dot(&along) >= 0.0 {
                1.0
            } else {
                -1.0
            },
            stage: Stage::Approach,
        }))
    }

    /// Length of each ease in and out of the fold (m).
    pub fn ramp_m(&self) -> f64 {
        self.ramp_m
    }

    pub fn stage(&self) -> Stage {
        self.stage
    }

    /// The posts' centres (m).
    pub fn posts(&self) -> [Vector2<f64>; 2] {
        self.posts
    }

    /// Whether an obstacle at `pos_m` is one of the posts.
    pub fn is_post(&self, pos_m: Vector2<f64>) -> bool {
        is_post(&self.posts, pos_m)
    }

    /// The posts' centre line: centre and unit normal (start → goal side).
    pub fn centre_line(&self) -> (Vector2<f64>, Vector2<f64>) {
        (self.centre, self.normal)
    }

    /// How far past the gate `p` is along the normal (m, negative before it).
    pub fn progress_m(&self, p: Vector2<f64>) -> f64 {
        (p - self.centre).dot(&self.normal)
    }

    /// The leader's waypoint this tick (None: fly to the goal). Advances the
    /// stage as the leader reaches each point.
    pub fn waypoint(&mut self, leader: Vector2<f64>) -> Option<Vector2<f64>> {
        let s = self.progress_m(leader);
        let approach = self.centre - self.normal * self.waypoint_m;
        if self.stage == Stage::Approach
            && ((leader - approach).norm() < ARRIVE_M || s >= -self.waypoint_m)
        {
            self.stage = Stage::Through;
        }
        // Through once at the exit point; where an obstacle just past the gate
        // brought that point close (short of the hold), once across the line
        // and within `ARRIVE_M` of it: the guard holds the leader off the
        // obstacle's keep-out a little before the point itself.
        let exit = self.centre + self.normal * self.exit_m;
        let shortened = self.exit_m < self.hold_m.min(self.exit_goal_m) - LINE_STEP_M;
        if self.stage == Stage::Through
            && (s >= self.exit_m - 0.05
                || (shortened && s > 0.0 && (leader - exit).norm() < ARRIVE_M))
        {
            self.stage = Stage::Done;
        }
        match self.stage {
            Stage::Approach => Some(approach),
            Stage::Through => {
                // Not yet across and outside the opening: first onto the
                // centre line just before the gate, so the crossing is
                // between the posts.
                let lateral = (leader - self.centre).dot(&self.along).abs();
                if s < 0.0 && lateral > self.half_width_m {
                    return Some(
                        self.centre - self.normal * BEFORE_M.min(self.waypoint_m.max(0.0)),
                    );
                }
                let ahead = (s.max(-self.waypoint_m) + LOOKAHEAD_M).min(self.exit_m);
                Some(self.centre + self.normal * ahead)
            }
            Stage::Done => None,
        }
    }

    /// Where a drone at `p` heading for `target` must aim so that it crosses
    /// the gate's line between the posts: unchanged once it is across, or
    /// when its way already crosses inside the opening; otherwise the mouth
    /// of the gate, just before it, on the drone's side of the centre line.
    pub fn through(&self, p: Vector2<f64>, target: Vector2<f64>) -> Vector2<f64> {
        let (sp, st) = (self.progress_m(p), self.progress_m(target));
        if sp >= BEFORE_M || st < -BEFORE_M {
            return target;
        }
        let lp = (p - self.centre).dot(&self.along);
        let keep = lp.clamp(-0.5 * self.half_width_m, 0.5 * self.half_width_m);
        let in_mouth = sp > -BEFORE_M && lp.abs() <= self.half_width_m;
        if sp >= 0.0 {
            // Just across: on out of the mouth first, clear of the posts'
            // keep-outs, before turning toward the target (no dithering on
            // the line beside a post).
            return if in_mouth {
                self.centre + self.along * keep + self.normal * BEFORE_M
            } else {
                target
            };
        }
        // Where the straight way crosses the line s = 0.
        let u = (-sp / (st - sp)).clamp(0.0, 1.0);
        let at = p + (target - p) * u;
        let lateral = (at - self.centre).dot(&self.along);
        if st >= 0.0 && lateral.abs() <= self.half_width_m {
            return target;
        }
        if in_mouth {
            // In the mouth already: straight through.
            return self.centre + self.along * keep + self.normal * BEFORE_M;
        }
        self.centre + self.along * keep - self.normal * BEFORE_M
    }

    /// A drone's step from `from` to `to`, kept from crossing the gate's
    /// line beside the posts (outside the opening, either way): such a step
    /// keeps only the length of its part along the line, turned toward the
    /// opening, so the drone slides toward it instead of passing round a post
    /// (a step along the line away from the opening would take it round the
    /// post's far side). Beside the posts a step that would come within
    /// `LINE_MARGIN_M` of the line keeps its distance from the line and its
    /// part along it, so the drone, which holds its reference only to within
    /// its tracking error, does not cross either.
    pub fn keep_between(&self, from: Vector2<f64>, to: Vector2<f64>) -> Vector2<f64> {
        let (s0, s1) = (self.progress_m(from), self.progress_m(to));
        if (s0 < 0.0) == (s1 < 0.0) {
            let closer = s1.abs() < s0.abs() && s1.abs() < LINE_MARGIN_M;
            let beside = (to - self.centre).dot(&self.along).abs() > self.half_span_m;
            return if closer && beside {
                to - self.normal * (s1 - s0)
            } else {
                to
            };
        }
        let u = (s0 / (s0 - s1)).clamp(0.0, 1.0);
        let at = from + (to - from) * u;
        let lateral = (at - self.centre).dot(&self.along);
        if lateral.abs() <= self.half_span_m {
            return to;
        }
        from - self.along * ((to - from).dot(&self.along).abs() * lateral.signum())
    }

    /// The gate's line beside each post, from the post's centre outward
    /// `reach_m` along the line: what `keep_between` never lets a drone
    /// cross, as walls for the leader's planner, so that its way neither
    /// goes round a post's outside nor, once across, back round the gate.
    pub fn walls(&self, reach_m: f64) -> [Wall; 2] {
        self.posts.map(|post| {
            let out = if (post - self.centre).dot(&self.along) >= 0.0 {
                self.along
            } else {
                -self.along
            };
            Wall {
                from_m: post,
                to_m: post + out * reach_m,
            }
        })
    }

    /// How folded the formation is with the leader at `leader` (0: the ring,
    /// 1: the column block), eased in and out.
    pub fn fold(&self, leader: Vector2<f64>) -> f64 {
        let s = self.progress_m(leader);
        let rise = (s + self.approach_m + self.ramp_m) / self.ramp_m;
        let fall = (self.hold_m + self.ramp_m - s) / self.ramp_m;
        smoothstep(rise.min(fall))
    }

    /// Record the leader's position (each tick, for the column's trail),
    /// until the formation has unfolded past the gate.
    pub fn record(&mut self, leader: Vector2<f64>) {
        if self.column && self.progress_m(leader) <= self.hold_m + self.ramp_m {
            self.trail.record(leader);
        }
    }

    /// Where a follower at `p` that has not crossed the gate yet aims when
    /// the swarm flies it in a column: `TRAIL_AHEAD_M` along the leader's
    /// trail from the trail's point nearest to it, so it goes the way the
    /// leader went (between the people before the gate, round what the
    /// leader went round) instead of straight at its place. None (aim at
    /// `target`) when there is no column, the follower is across, off the
    /// trail by more than `TRAIL_JOIN_SEPARATIONS` × c, or already ahead
    /// of its target.
    pub fn trail_aim(&self, p: Vector2<f64>, target: Vector2<f64>) -> Option<Vector2<f64>> {
        if !self.column || self.progress_m(p) >= 0.0 {
            return None;
        }
        let (dist, aim) = self.trail.ahead_of_nearest(p, TRAIL_AHEAD_M)?;
        let onward = (aim - p).dot(&(target - p)) > 0.0;
        (dist <= TRAIL_JOIN_SEPARATIONS * self.separation_m && onward).then_some(aim)
    }

    /// Follower offsets from the leader at `leader` for a fold `sigma`
    /// between `ring` and the column block, into `out`. In a column each row
    /// stands its distance back along the leader's trail, each lane its
    /// offset across the trail there.
    pub fn offsets(
        &self,
        ring: &[Vector2<f64>],
        sigma: f64,
        leader: Vector2<f64>,
        out: &mut Vec<Vector2<f64>>,
    ) {
        out.clear();
        let s = sigma.clamp(0.0, 1.0);
        if s == 0.0 {
            out.extend_from_slice(ring);
            return;
        }
        out.extend(ring.iter().zip(&self.folded).map(|(r, f)| {
            let folded = if self.column {
                self.on_trail(leader, *f, *r)
            } else {
                *f
            };
            r * (1.0 - s) + folded * s
        }));
    }

    /// Offset `f` of the column block, laid along the leader's trail. A row
    /// farther back than the leader has flown yet (a gate close to the
    /// start) waits at its place `ring_offset` in the ring round where the
    /// leader started — clear ground — and moves onto the trail's end as the
    /// trail reaches back to it (blended over the ring's radius, so the slot
    /// moves smoothly), instead of standing on the straight line back, which
    /// may leave the arena or end in a corner the drone is then trapped in.
    fn on_trail(
        &self,
        leader: Vector2<f64>,
        f: Vector2<f64>,
        ring_offset: Vector2<f64>,
    ) -> Vector2<f64> {
        let back = -f.dot(&self.normal);
        let lane = f.dot(&self.along);
        let Some((p, dir)) = self.trail.behind(leader, back, self.normal) else {
            return f;
        };
        let lane_offset = perp(dir) * (self.lane_sign * lane);
        let past_m = back - self.trail.length_m(leader);
        match self.trail.oldest() {
            Some(start) if past_m > 0.0 => {
                let w = (past_m / ring_offset.norm().max(1e-9)).min(1.0);
                (start + lane_offset) * (1.0 - w) + (start + ring_offset) * w - leader
            }
            _ => p + lane_offset - leader,
        }
    }

    /// Followers `i` and `j` trade their rows (see `swarm::trade`).
    pub fn swap_rows(&mut self, i: usize, j: usize) {
        if i < self.folded.len() && j < self.folded.len() {
            self.folded.swap(i, j);
        }
    }

    /// The folded offsets (for tests and plots).
    pub fn folded(&self) -> &[Vector2<f64>] {
        &self.folded
    }

    /// Unit vector along the posts.
    pub fn along(&self) -> Vector2<f64> {
        self.along
    }
}

/// An obstacle this near a post's centre (m) is that post: the obstacle
/// views carry the posts' positions unchanged.
const POST_MATCH_M: f64 = 1e-6;

/// Whether an obstacle at `pos_m` is one of `posts` (their centres).
pub fn is_post(posts: &[Vector2<f64>], pos_m: Vector2<f64>) -> bool {
    posts.iter().any(|q| (pos_m - q).norm() < POST_MATCH_M)
}

/// The gate's centre and its unit normal from the start's side to the
/// goal's, when the gate lies between `start` and `goal` (the only gate a
/// swarm flies through); None otherwise, or for posts on top of each other.
pub fn crossing(
    gate: &Gate,
    start: Vector2<f64>,
    goal: Vector2<f64>,
) -> Option<(Vector2<f64>, Vector2<f64>)> {
    let a = Vector2::new(gate.posts[0][0], gate.posts[0][1]);
    let b = Vector2::new(gate.posts[1][0], gate.posts[1][1]);
    let along = (b - a).try_normalize(1e-9)?;
    let centre = (a + b) * 0.5;
    let mut normal = Vector2::new(-along.y, along.x);
    if normal.dot(&(goal - start)) < 0.0 {
        normal = -normal;
    }
    let s_start = (start - centre).dot(&normal);
    let s_goal = (goal - centre).dot(&normal);
    (s_start < 0.0 && s_goal > 0.0).then_some((centre, normal))
}

/// The widest free stretch across the opening (m, within `half_width_m` of
/// the centre line) that the keep-outs of the still obstacles leave, of
/// those that reach into the opening's band from `band_m.0` to `band_m.1`
/// along the normal (m, negative before the gate).
fn free_width(
    centre: Vector2<f64>,
    normal: Vector2<f64>,
    along: Vector2<f64>,
    half_width_m: f64,
    band_m: (f64, f64),
    obstacles: &[ObstacleView],
    cfg: &ControlConfig,
) -> f64 {
    let mut blocked: Vec<(f64, f64)> = obstacles
        .iter()
        .filter(|o| o.vel_mps.norm() <= STILL_MPS)
        .filter_map(|o| {
            let r = o.radius_m + cfg.keep_out_m(o, 0.0);
            let d = o.pos_m - centre;
            let s = d.dot(&normal);
            (s + r >= band_m.0 && s - r <= band_m.1).then(|| {
                let l = d.dot(&along);
                (l - r, l + r)
            })
        })
        .collect();
    blocked.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut best = 0.0f64;
    let mut at = -half_width_m;
    for (lo, hi) in blocked {
        if lo > at {
            best = best.max(lo.min(half_width_m) - at);
        }
        at = at.max(hi);
        if at >= half_width_m {
            break;
        }
    }
    best.max(half_width_m - at)
}

fn perp(v: Vector2<f64>) -> Vector2<f64> {
    Vector2::new(-v.y, v.x)
}

/// 0 below 0, 1 above 1, smooth (C¹) between.
fn smoothstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// Followers in rows behind the leader along −`normal`, `lanes` across
/// (as many columns `c` apart as `width` holds, at least one), rows `c`
/// apart. Followers keep their order: the ring's front-most slots take the
/// first rows, and within a row the order along the posts, so no two
/// followers' slots cross as the formation folds.
fn column_block(
    ring: &[Vector2<f64>],
    normal: Vector2<f64>,
    along: Vector2<f64>,
    width: f64,
    c: f64,
) -> Vec<Vector2<f64>> {
    let n = ring.len();
    let lanes = ((width / c).floor() as usize + 1).clamp(1, n.max(1));
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| {
        ring[j]
            .dot(&normal)
            .total_cmp(&ring[i].dot(&normal))
            .then(ring[i].dot(&along).total_cmp(&ring[j].dot(&along)))
    });
    let mut out = vec![Vector2::zeros(); n];
    for (row, chunk) in order.chunks(lanes).enumerate() {
        let mut chunk = chunk.to_vec();
        chunk.sort_by(|&i, &j| ring[i].dot(&along).total_cmp(&ring[j].dot(&along)));
        let k = chunk.len();
        for (lane, &i) in chunk.iter().enumerate() {
            let lat = (lane as f64 - (k as f64 - 1.0) / 2.0) * c;
            out[i] = -normal * (c * (row + 1) as f64) + along * lat;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::formation::slot_offsets;

    fn gate(w: f64) -> Gate {
        Gate {
            posts: [[0.0, w / 2.0], [0.0, -w / 2.0]],
            post_radius: 0.05,
        }
    }

    #[test]
    fn a_wide_ring_folds_into_columns_that_fit_the_gate() {
        let cfg = ControlConfig::default();
        let mut ring = Vec::new();
        slot_offsets(4, 0.75, &mut ring);
        let p = GatePassage::plan(
            &gate(1.6),
            Vector2::new(-2.5, 0.0),
            Vector2::new(2.5, 0.0),
            &ring,
            0.75,
            &cfg,
            &[],
        )
        .unwrap()
        .unwrap();
        // 1.6 − 0.1 − 0.3 = 1.2 m free: two columns 0.75 apart.
        let room = 0.5 * (1.6 - 0.1 - 2.0 * cfg.margin_hard_m);
        for o in p.folded() {
            assert!(o.y.abs() <= room + 1e-9, "{o:?}");
            assert!(o.x < 0.0, "behind the leader: {o:?}");
        }
        let mut all = vec![Vector2::zeros()];
        all.extend(p.folded().iter().copied());
        for i in 0..all.len() {
            for j in 0..i {
                assert!((all[i] - all[j]).norm() >= 0.75 - 1e-9);
            }
        }
        // Ring far before, column at the gate, ring again far after.
        assert_eq!(p.fold(Vector2::new(-3.0, 0.0)), 0.0);
        assert_eq!(p.fold(Vector2::new(-p.approach_m, 0.0)), 1.0);
        assert_eq!(p.fold(Vector2::new(p.hold_m, 0.0)), 1.0);
        assert_eq!(p.fold(Vector2::new(p.hold_m + p.ramp_m, 0.0)), 0.0);
    }

    #[test]
    fn the_walls_run_from_each_post_outward_along_the_line() {
        let cfg = ControlConfig::default();
        let mut ring = Vec::new();
        slot_offsets(2, 0.4, &mut ring);
        // An oblique gate: posts at (0.3, 0.6) and (-0.3, -0.6).
        let g = Gate {
            posts: [[0.3, 0.6], [-0.3, -0.6]],
            post_radius: 0.05,
        };
        let p = GatePassage::plan(
            &g,
            Vector2::new(-2.0, 0.5),
            Vector2::new(2.0, -0.5),
            &ring,
            0.4,
            &cfg,
            &[],
        )
        .unwrap()
        .unwrap();
        let walls = p.walls(5.0);
        for (w, post) in walls.iter().zip(g.posts) {
            let post = Vector2::new(post[0], post[1]);
            assert_eq!(w.from_m, post);
            assert!(((w.to_m - w.from_m).norm() - 5.0).abs() < 1e-12);
            // On the line, and away from the opening.
            assert!(p.progress_m(w.to_m).abs() < 1e-12);
            assert!((w.to_m - p.centre).norm() > (post - p.centre).norm() + 4.9);
        }
    }

    #[test]
    fn a_narrow_gate_is_a_single_file_and_a_closed_one_an_error() {
        let cfg = ControlConfig::default();
        let mut ring = Vec::new();
        slot_offsets(3, 0.4, &mut ring);
        let p = GatePassage::plan(
            &gate(0.5),
            Vector2::new(-2.0, 0.3),
            Vector2::new(2.0, -0.3),
            &ring,
            0.4,
            &cfg,
            &[],
        )
        .unwrap()
        .unwrap();
        for (k, o) in p.folded().iter().enumerate() {
            assert!(o.y.abs() < 1e-9, "single file: {o:?}");
            assert!(o.x < -0.39, "{k}: {o:?}");
        }
        let e = GatePassage::plan(
            &gate(0.35),
            Vector2::new(-2.0, 0.0),
            Vector2::new(2.0, 0.0),
            &ring,
            0.4,
            &cfg,
            &[],
        )
        .unwrap_err();
        assert!(e.to_string().contains("leave 0.25 m"), "{e}");
    }

    #[test]
    fn an_exit_brought_close_by_people_past_the_gate_is_reached_short_of_it() {
        let cfg = ControlConfig::default();
        let mut ring = Vec::new();
        slot_offsets(2, 0.65, &mut ring);
        let person = |y: f64| {
            ObstacleView::new(
                Vector2::new(0.9, y),
                Vector2::zeros(),
                0.25,
                crate::params::ObstacleKind::Soft,
            )
        };
        let people = [person(0.35), person(-0.25)];
        let (start, goal) = (Vector2::new(-2.6, 0.0), Vector2::new(2.6, 0.0));
        let plan = |obstacles: &[ObstacleView]| {
            GatePassage::plan(&gate(1.6), start, goal, &ring, 0.65, &cfg, obstacles)
                .unwrap()
                .unwrap()
        };
        let mut p = plan(&people);
        assert!(
            p.exit_m < p.hold_m - LINE_STEP_M,
            "the people shorten the exit: {} vs {}",
            p.exit_m,
            p.hold_m
        );
        p.waypoint(Vector2::new(-p.waypoint_m, 0.0));
        assert_eq!(p.stage(), Stage::Through);
        // Not across the line yet: still led through.
        assert!(p.waypoint(Vector2::new(-0.05, 0.0)).is_some());
        // Across, where the guard holds it short of the exit point: done.
        assert_eq!(p.waypoint(Vector2::new(p.exit_m - 0.1, 0.0)), None);
        assert_eq!(p.stage(), Stage::Done);
        // With nothing past the gate the full exit is flown.
        let mut free = plan(&[]);
        free.waypoint(Vector2::new(-free.waypoint_m, 0.0));
        assert!(free
            .waypoint(Vector2::new(free.exit_m - 0.1, 0.0))
            .is_some());
    }

    #[test]
    fn the_leader_is_led_along_the_normal_through_the_centre() {
        let cfg = ControlConfig::default();
        let mut ring = Vec::new();
        slot_offsets(2, 0.3, &mut ring);
        let mut p = GatePassage::plan(
            &gate(1.4),
            Vector2::new(-2.0, 1.0),
            Vector2::new(2.0, 1.0),
            &ring,
            0.3,
            &cfg,
            &[],
        )
        .unwrap()
        .unwrap();
        let w = p.waypoint(Vector2::new(-2.0, 1.0)).unwrap();
        assert!(w.y.abs() < 1e-12 && w.x < 0.0, "the approach point: {w:?}");
        assert_eq!(p.stage(), Stage::Approach);
        let w = p.waypoint(Vector2::new(-p.waypoint_m, 0.05)).unwrap();
        assert_eq!(p.stage(), Stage::Through);
        assert!(w.y.abs() < 1e-12 && w.x > 0.0, "{w:?}");
        assert_eq!(p.waypoint(Vector2::new(p.exit_m, 0.0)), None);
        assert_eq!(p.stage(), Stage::Done);
        // A gate behind the start is not flown.
        assert!(GatePassage::plan(
            &gate(1.4),
            Vector2::new(1.0, 0.0),
            Vector2::new(2.0, 0.0),
            &ring,
            0.3,
            &cfg,
            &[]
        )
        .unwrap()
        .is_none());
    }

    fn person(x: f64, y: f64) -> ObstacleView {
        ObstacleView::new(
            Vector2::new(x, y),
            Vector2::zeros(),
            0.25,
            crate::params::ObstacleKind::Soft,
        )
    }

    fn plan_with(obstacles: &[ObstacleView]) -> GatePassage {
        let cfg = ControlConfig::default();
        let mut ring = Vec::new();
        slot_offsets(4, 0.75, &mut ring);
        let mut views = obstacles.to_vec();
        crate::control::passage::mark(&cfg, &mut views);
        GatePassage::plan(
            &gate(1.6),
            Vector2::new(-2.5, 0.0),
            Vector2::new(2.5, 0.0),
            &ring,
            0.75,
            &cfg,
            &views,
        )
        .unwrap()
        .unwrap()
    }

    #[test]
    fn a_step_across_the_line_beside_a_post_slides_toward_the_opening() {
        // The gate of `plan_with`: posts at y = ±0.8 on x = 0, crossed in +x.
        let p = plan_with(&[]);
        let v = |x, y| Vector2::new(x, y);
        // Through the opening, or not across: unchanged.
        assert_eq!(p.keep_between(v(-0.05, 0.3), v(0.05, 0.35)), v(0.05, 0.35));
        assert_eq!(p.keep_between(v(-0.3, 1.2), v(-0.1, 1.3)), v(-0.1, 1.3));
        // Beside the upper post, heading on outward: the step keeps the
        // length of its part along the line, turned toward the opening.
        let kept = p.keep_between(v(-0.01, 0.95), v(0.03, 0.99));
        assert!((kept - v(-0.01, 0.91)).norm() < 1e-12, "{kept:?}");
        // … and heading inward, that part as it was; either way it does
        // not cross. The same beside the lower post, and from the far side.
        let kept = p.keep_between(v(-0.01, 0.95), v(0.03, 0.92));
        assert!((kept - v(-0.01, 0.92)).norm() < 1e-12, "{kept:?}");
        let kept = p.keep_between(v(-0.01, -0.95), v(0.02, -0.99));
        assert!((kept - v(-0.01, -0.91)).norm() < 1e-12, "{kept:?}");
        let kept = p.keep_between(v(0.01, 1.0), v(-0.02, 1.04));
        assert!((kept - v(0.01, 0.96)).norm() < 1e-12, "{kept:?}");
    }

    #[test]
    fn a_step_beside_a_post_keeps_its_distance_from_the_line() {
        // The gate of `plan_with` (posts at y = ±0.8 on x = 0, crossed in
        // +x); LINE_MARGIN_M is 0.05 m.
        let p = plan_with(&[]);
        let v = |x, y| Vector2::new(x, y);
        let near = |a: Vector2<f64>, b: Vector2<f64>| (a - b).norm() < 1e-12;
        // Beside the upper post, into the margin: the distance from the line
        // is kept, and the part along it (here outward) as it was.
        let kept = p.keep_between(v(-0.06, 1.0), v(-0.03, 1.02));
        assert!(near(kept, v(-0.06, 1.02)), "{kept:?}");
        // Already in the margin, no closer; beyond the gate beside the lower
        // post, the same.
        let kept = p.keep_between(v(-0.02, 1.0), v(-0.01, 0.99));
        assert!(near(kept, v(-0.02, 0.99)), "{kept:?}");
        let kept = p.keep_between(v(0.04, -1.0), v(0.02, -1.01));
        assert!(near(kept, v(0.04, -1.01)), "{kept:?}");
        // Not closer than the margin, moving away from the line, or in the
        // opening: unchanged.
        assert_eq!(p.keep_between(v(-0.2, 1.0), v(-0.17, 1.0)), v(-0.17, 1.0));
        assert_eq!(p.keep_between(v(-0.03, 1.0), v(-0.04, 1.0)), v(-0.04, 1.0));
        assert_eq!(p.keep_between(v(-0.06, 0.3), v(-0.03, 0.3)), v(-0.03, 0.3));
    }

    #[test]
    fn people_before_the_opening_narrow_the_column_to_what_they_leave() {
        // Two columns through the bare gate (see above); two people 0.8 m
        // apart before it leave a single file's width between them.
        let bare = plan_with(&[]);
        assert!(bare.folded().iter().any(|o| o.y.abs() > 0.3));
        let p = plan_with(&[person(-1.0, 0.65), person(-1.0, -0.65)]);
        for o in p.folded() {
            assert!(o.y.abs() < 1e-9, "single file: {o:?}");
        }
        // People well aside of the opening, or far before it, do not.
        let aside = plan_with(&[person(-1.0, 1.6), person(-4.0, 0.0)]);
        assert_eq!(aside.folded(), bare.folded());
    }

    #[test]
    fn a_column_stands_along_the_leader_s_trail() {
        let mut p = plan_with(&[person(-1.0, 0.65), person(-1.0, -0.65)]);
        // The leader came east along y = −1, then turned north-east to the
        // gate's approach: the column bends with it, rows 0.75 m apart along
        // the way flown.
        let mut way = Vec::new();
        for i in 0..=20 {
            way.push(Vector2::new(-4.0 + 0.1 * i as f64, -1.0));
        }
        for i in 1..=10 {
            way.push(Vector2::new(-2.0 + 0.1 * i as f64, -1.0 + 0.1 * i as f64));
        }
        for w in &way {
            p.record(*w);
        }
        let leader = *way.last().unwrap();
        let ring = vec![Vector2::zeros(); 4];
        let mut out = Vec::new();
        p.offsets(&ring, 1.0, leader, &mut out);
        let on_way = |q: Vector2<f64>| {
            way.windows(2)
                .map(|s| crate::geometry::segment_distance(q, s[0], s[1]))
                .fold(f64::INFINITY, f64::min)
        };
        for o in &out {
            let q = leader + o;
            assert!(on_way(q) < 1e-9, "{q:?} is off the way flown");
        }
        // The last row is back on the straight stretch, not cut across.
        let last = leader + out.iter().min_by(|a, b| a.x.total_cmp(&b.x)).unwrap();
        assert!((last.y + 1.0).abs() < 1e-9, "{last:?}");
    }
}
