//! The leader's artificial potential field and the obstacle guard every
//! reference passes through. The APF is the paper's: a unit attractive
//! vector × k_att and a repulsion k_rep·(1/D − 1/d₀)·(1/D)² away from each
//! obstacle with D < d₀, here with D measured from the obstacle's radius + a
//! drone margin (so a big person is avoided by their body, not their centre)
//! and shrunk by a moving obstacle's approach. Added here, each to remove a
//! failure of the plain APF: the repulsion weighted by how much its obstacle
//! blocks the way (narrow passages), a tangential circulation around
//! blocking obstacles and a GNRON form near the goal (local minima, goals
//! beside obstacles), the attraction aimed at a wavefront planner's carrot
//! when the goal is out of sight (pockets), a way that also keeps the
//! followers' slots off people (small rings), a stall detector that flips the
//! circulation and wall-follows, and the speed profile (cruise cap, braking
//! to the goal). Owns the planner's memory (circulation sides, stall window,
//! wavefront grids); never touches followers.

use super::config::tuning::{
    DETOUR_FACTOR, DETOUR_M, D_MIN_M, ESCAPE_ATTRACTION, ESCAPE_TANGENT, GUARD_PUSH_OUT_PER_S,
    PLAN_LEADER_CLEAR_M, PLAN_SLACK_TIGHT_M, PLAN_SLACK_WIDE_M, REPLAN_GOAL_MOVE_M, REPLAN_S,
    RING_MAX_SLOTS, RING_SLACK_M, STALL_MIN_CAP_MPS, STILL_MPS, SWEEP_MAX_S, SWEEP_STEP_S,
};
use super::config::ControlConfig;
use super::nav::{Blocker, NavGrid, Wall};
use super::safety::Fence;
use super::ObstacleView;
use crate::params::ObstacleKind;
use nalgebra::Vector2;

/// Clearance `D` of a point from obstacle `o`'s keep-out circle (radius +
/// `margin_m`), less `predict_s` × the obstacle's approach speed; and the
/// outward unit normal. None when the point sits on the centre.
pub fn clearance(
    p: Vector2<f64>,
    o: &ObstacleView,
    margin_m: f64,
    predict_s: f64,
) -> Option<(f64, Vector2<f64>)> {
    let r = p - o.pos_m;
    let c = r.norm();
    if c < 1e-9 {
        return None;
    }
    let n = r / c;
    let closing = o.vel_mps.dot(&n).max(0.0);
    Some((c - o.radius_m - margin_m - closing * predict_s, n))
}

fn perp(n: Vector2<f64>) -> Vector2<f64> {
    Vector2::new(-n.y, n.x)
}

/// Speed cap at `p` from the soft obstacles around it: `soft_speed_mps`
/// within `soft_slow_inner_m` of a soft surface, `cruise_mps` beyond
/// `soft_slow_outer_m`, linear between. A person counts where it is or
/// where it will be a `tracking_lag_s` later, whichever is nearer: a drone
/// trails its reference by about that lag, so a cap read only where a
/// walker is now let a drone the walker was coming up to fly 0.62 m/s
/// within 0.6 m of it (`tests/control_kinematic.rs`).
pub fn soft_speed_cap<'a>(
    cfg: &ControlConfig,
    p: Vector2<f64>,
    cruise_mps: f64,
    near: impl IntoIterator<Item = &'a ObstacleView>,
) -> f64 {
    let d = near
        .into_iter()
        .filter(|o| o.kind == ObstacleKind::Soft)
        .map(|o| {
            let later = o.pos_m + o.vel_mps * cfg.tracking_lag_s;
            (p - o.pos_m).norm().min((p - later).norm()) - o.radius_m
        })
        .fold(f64::INFINITY, f64::min);
    let slow = cfg.soft_speed_mps.min(cruise_mps);
    let u = ((d - cfg.soft_slow_inner_m) / (cfg.soft_slow_outer_m - cfg.soft_slow_inner_m))
        .clamp(0.0, 1.0);
    slow + (cruise_mps - slow) * u
}

/// The velocity guard: for each obstacle within d₀ of its keep-out circle,
/// remove (progressively, fully at the circle) the part of `u` relative to
/// the obstacle's motion that points into it, turning it tangential, and
/// push back out of the circle if already inside.
pub fn guard_velocity<'a>(
    cfg: &ControlConfig,
    p: Vector2<f64>,
    mut u: Vector2<f64>,
    near: impl IntoIterator<Item = &'a ObstacleView>,
) -> Vector2<f64> {
    for o in near {
        let Some((d, n)) = clearance(p, o, cfg.keep_out_m(o, 0.0), 0.0) else {
            continue;
        };
        if d >= cfg.d0_m {
            continue;
        }
        let mut rel = u - o.vel_mps;
        let un = rel.dot(&n);
        let lambda = (1.0 - d / cfg.d0_m).clamp(0.0, 1.0);
        if un < 0.0 {
            // Turn the inward part tangential, keeping the speed.
            let t = perp(n);
            let ut = rel.dot(&t);
            let side = if ut >= 0.0 { 1.0 } else { -1.0 };
            let un_new = (1.0 - lambda) * un;
            let ut_new = side * (ut * ut + un * un - un_new * un_new).max(0.0).sqrt();
            rel = n * un_new + t * ut_new;
        }
        if d < 0.0 {
            rel += n * (-d * GUARD_PUSH_OUT_PER_S);
        }
        u = rel + o.vel_mps;
    }
    u
}

/// What the leader's planner sees at one tick.
#[derive(Debug, Clone, Copy)]
pub struct LeaderInput<'a> {
    pub t_s: f64,
    pub pos_m: Vector2<f64>,
    pub vel_mps: Vector2<f64>,
    pub goal_m: Vector2<f64>,
    pub goal_vel_mps: Vector2<f64>,
    pub obstacles: &'a [ObstacleView],
    /// Speed cap from the cruise limit, the waiting factor and soft obstacles.
    pub speed_cap_mps: f64,
    /// The goal is a waypoint to fly through (a gate's), not to stop at: no
    /// braking toward it.
    pub waypoint: bool,
    pub fence: &'a Fence,
    /// Lines no way may cross: a gate's line beside its posts, which the
    /// safety stage never lets a drone cross (`GatePassage::keep_between`).
    pub walls: &'a [Wall],
    /// The leader's cruise speed (m/s) and the formation's reach round it
    /// (m): how soon the swarm can be somewhere, and how wide a berth it
    /// needs, when a walker's way is swept (`fill_blockers`).
    pub cruise_mps: f64,
    pub extent_m: f64,
    /// The followers' slots round the leader (offsets, m): the planner
    /// looks first for a way on which none of them runs into a person
    /// (`RING_MAX_SLOTS`).
    pub ring_m: &'a [Vector2<f64>],
}

/// The leader's planner memory.
#[derive(Debug, Clone, Default)]
pub struct LeaderPlanner {
    /// Circulation side (+1 counter-clockwise, −1 clockwise, 0 not chosen)
    /// per obstacle index, kept while the obstacle stays within reach.
    sides: Vec<f64>,
    /// Default side for ties; flipped by every stall.
    tie_side: f64,
    window_t0_s: f64,
    window_dist0_m: f64,
    /// The goal when the window opened: progress toward a goal that moves
    /// (a gate's look-ahead point, a moving goal) is not measured.
    window_goal_m: Vector2<f64>,
    window_open: bool,
    escape_until_s: f64,
    stalls: u32,
    /// Wavefront fields around generously inflated obstacles (room for the
    /// APF), around tightly inflated ones (any way with the margins), and —
    /// planned only while the tight one has no way — around keep-outs that
    /// leave narrow passages open (`passage`: any legal way at all).
    nav_wide: NavGrid,
    nav_tight: NavGrid,
    nav_passage: NavGrid,
    passage_planned: bool,
    /// The roomy field with every person's disc also round each place the
    /// leader would put a follower's slot on it (planned only for a ring of at most `RING_MAX_SLOTS`).
    nav_ring: NavGrid,
    ring_planned: bool,
    blockers: Vec<Blocker>,
    planned_at_s: f64,
    planned_goal_m: Vector2<f64>,
}

impl LeaderPlanner {
    pub fn new() -> Self {
        LeaderPlanner {
            tie_side: 1.0,
            escape_until_s: f64::NEG_INFINITY,
            planned_at_s: f64::NEG_INFINITY,
            planned_goal_m: Vector2::repeat(f64::NAN),
            ..Default::default()
        }
    }

    /// True while escaping a detected stall.
    pub fn escaping(&self, t_s: f64) -> bool {
        t_s < self.escape_until_s
    }

    /// How many stalls have been detected so far.
    pub fn stalls(&self) -> u32 {
        self.stalls
    }

    /// The leader's desired velocity (before acceleration limit and guard).
    pub fn desired_velocity(&mut self, cfg: &ControlConfig, inp: &LeaderInput) -> Vector2<f64> {
        if self.sides.len() != inp.obstacles.len() {
            self.sides.clear();
            self.sides.resize(inp.obstacles.len(), 0.0);
        }
        let e = inp.goal_m - inp.pos_m;
        let dist = e.norm();
        self.replan(cfg, inp);
        // Progress is measured along the planned way when there is one (a
        // detour is not a stall).
        let to_go = self.way().cost_m(inp.pos_m).unwrap_or(dist);
        if inp.speed_cap_mps < STALL_MIN_CAP_MPS {
            // Told to go slow (waiting for a follower, near a person): slow
            // progress is not a stall.
            self.window_open = false;
        }
        self.watch_progress(cfg, inp.t_s, to_go, inp.goal_m);
        if dist < 1e-9 {
            return inp.goal_vel_mps;
        }
        // Attraction: the unit vector to the goal, or to the wavefront
        // planner's carrot when the goal is out of sight.
        let carrot = self.carrot(inp.pos_m, inp.goal_m);
        let to_goal = carrot
            .and_then(|c| (c - inp.pos_m).try_normalize(1e-9))
            .unwrap_or(e / dist);
        let escaping = self.escaping(inp.t_s);
        let (att_w, tan_w) = if escaping {
            (ESCAPE_ATTRACTION, cfg.k_tangent * ESCAPE_TANGENT)
        } else {
            (1.0, cfg.k_tangent)
        };
        // Near the goal the repulsion takes the GNRON form: the potential
        // ½·k_rep·(1/D − 1/d₀)²·u², u = dist/goal_fade, whose gradient has the
        // paper's term × u² plus a pull toward the goal, so the goal stays the
        // minimum even beside an obstacle. A waypoint too: the fade only
        // acts within goal_fade of it, so a gate's exit point that an
        // obstacle just past the gate brought close stays reachable (the
        // look-ahead point of the passage is always further than that).
        let u = (dist / cfg.goal_fade_m).min(1.0);
        let mut push = Vector2::zeros();
        for (j, o) in inp.obstacles.iter().enumerate() {
            let Some((d, n)) = clearance(inp.pos_m, o, cfg.keep_out_m(o, 0.0), cfg.predict_s)
            else {
                continue;
            };
            if d >= cfg.d0_m {
                self.sides[j] = 0.0;
                continue;
            }
            let dc = d.max(D_MIN_M);
            let excess = 1.0 / dc - 1.0 / cfg.d0_m;
            let mag = cfg.k_rep * excess / (dc * dc);
            // The paper's repulsion, weighted by how much the obstacle stands
            // in the way of the attraction (1 head-on, 0 beside or behind):
            // an obstacle beside the way does not shove the leader off it, so
            // narrow passages stay passable; the guard keeps it off the
            // keep-out circle whatever the weight.
            let blocking = (-n.dot(&to_goal)).max(0.0);
            push += n * (mag * u * u * blocking);
            if u < 1.0 {
                push += to_goal * (cfg.k_rep * excess * excess * u / cfg.goal_fade_m);
            }
            let t = perp(n);
            // A still obstacle keeps the side first chosen (no dithering); a
            // moving one is circled on the side the carrot is on now: the
            // planner's way round it changes as it moves (its wake opens), and
            // a side kept from before drove the leader along ahead of a walker
            // while the way went round its back.
            let moving = o.vel_mps.norm() > STILL_MPS;
            if self.sides[j] == 0.0 || moving {
                let s = if moving {
                    t.dot(&to_goal)
                } else {
                    t.dot(&to_goal) + 0.5 * t.dot(&inp.vel_mps)
                };
                self.sides[j] = if s.abs() >= 1e-3 {
                    s.signum()
                } else if self.sides[j] != 0.0 {
                    self.sides[j]
                } else {
                    self.tie_side
                };
            }
            // Circulate only as much as the obstacle stands in the way; when
            // escaping, follow the obstacle's wall regardless.
            let circulate = if escaping { 1.0 } else { blocking };
            push += t * (self.sides[j] * mag * tan_w * circulate * u * u);
        }
        let f = to_goal * (cfg.k_att * att_w) + push;
        let Some(dir) = f.try_normalize(1e-12) else {
            return Vector2::zeros();
        };
        if inp.waypoint {
            return dir * inp.speed_cap_mps;
        }
        let brake = (2.0 * 0.6 * cfg.max_accel_mps2 * dist).sqrt();
        let approach = cfg.goal_gain_per_s * dist + inp.goal_vel_mps.norm();
        dir * inp.speed_cap_mps.min(brake).min(approach)
    }

    fn replan(&mut self, cfg: &ControlConfig, inp: &LeaderInput) {
        let moved = (inp.goal_m - self.planned_goal_m).norm();
        if inp.t_s - self.planned_at_s < REPLAN_S && moved < REPLAN_GOAL_MOVE_M {
            return;
        }
        self.planned_at_s = inp.t_s;
        self.planned_goal_m = inp.goal_m;
        fill_blockers(&mut self.blockers, cfg, inp, PLAN_SLACK_WIDE_M, false);
        self.nav_wide
            .plan(inp.fence, &self.blockers, inp.walls, inp.goal_m);
        self.ring_planned =
            inp.ring_m.len() <= RING_MAX_SLOTS && add_ring_blockers(&mut self.blockers, cfg, inp);
        if self.ring_planned {
            self.nav_ring
                .plan(inp.fence, &self.blockers, inp.walls, inp.goal_m);
        }
        fill_blockers(&mut self.blockers, cfg, inp, PLAN_SLACK_TIGHT_M, false);
        self.nav_tight
            .plan(inp.fence, &self.blockers, inp.walls, inp.goal_m);
        // A squeeze through a narrow passage only where the margins leave no
        // way at all.
        self.passage_planned = inp.obstacles.iter().any(|o| o.room_m.is_finite())
            && !self.nav_tight.reachable(inp.pos_m);
        if self.passage_planned {
            fill_blockers(&mut self.blockers, cfg, inp, PLAN_SLACK_TIGHT_M, true);
            self.nav_passage
                .plan(inp.fence, &self.blockers, inp.walls, inp.goal_m);
        }
    }

    /// The field whose way the leader measures its progress along: the tight
    /// one, or the narrow passages' where the tight one has none.
    fn way(&self) -> &NavGrid {
        if self.passage_planned {
            &self.nav_passage
        } else {
            &self.nav_tight
        }
    }

    /// The carrot of the roomy field, unless its way is much longer than the
    /// tight field's (then the tight one's, or the narrow passages' where the
    /// tight one has no way); None when none reaches `p`.
    fn carrot(&self, p: Vector2<f64>, goal_m: Vector2<f64>) -> Option<Vector2<f64>> {
        let tight = self.way().cost_m(p);
        let wide = self.nav_wide.cost_m(p);
        if self.ring_planned {
            if let (Some(r), Some(w)) = (self.nav_ring.cost_m(p), wide) {
                if r <= DETOUR_FACTOR * w + DETOUR_M {
                    return self.nav_ring.carrot(p, goal_m);
                }
            }
        }
        let use_wide = match (wide, tight) {
            (Some(w), Some(t)) => w <= DETOUR_FACTOR * t + DETOUR_M,
            (Some(_), None) => true,
            _ => false,
        };
        if use_wide {
            self.nav_wide.carrot(p, goal_m)
        } else {
            self.way().carrot(p, goal_m)
        }
    }

    fn watch_progress(&mut self, cfg: &ControlConfig, t_s: f64, dist_m: f64, goal_m: Vector2<f64>) {
        if !self.window_open || (goal_m - self.window_goal_m).norm() > cfg.stall_progress_m {
            self.window_open = true;
            self.window_t0_s = t_s;
            self.window_dist0_m = dist_m;
            self.window_goal_m = goal_m;
            return;
        }
        if t_s - self.window_t0_s < cfg.stall_window_s {
            return;
        }
        let progress = self.window_dist0_m - dist_m;
        if progress < cfg.stall_progress_m && dist_m > 0.3 && !self.escaping(t_s) {
            self.stalls += 1;
            self.escape_until_s = t_s + cfg.escape_s;
            self.tie_side = -self.tie_side;
            for s in &mut self.sides {
                *s = -*s;
            }
        }
        self.window_t0_s = t_s;
        self.window_dist0_m = dist_m;
        self.window_goal_m = goal_m;
    }
}

/// Add to `out` each person's disc (its margin, + `RING_SLACK_M` for a
/// standing one) round each place where the leader would put a follower's
/// slot on it: the leader at `person − offset`. A walker's disc is where it
/// is now, without its way ahead (it walks on before the slot gets there;
/// the way ahead is the leader's own sweep, `fill_blockers`). None round
/// where the leader already is (its slot is there already; the follower's
/// own detour takes it round). False when none was added.
fn add_ring_blockers(out: &mut Vec<Blocker>, cfg: &ControlConfig, inp: &LeaderInput) -> bool {
    let n0 = out.len();
    for o in inp.obstacles {
        if o.kind != ObstacleKind::Soft {
            continue;
        }
        let slack_m = if o.vel_mps.norm() > STILL_MPS {
            0.0
        } else {
            RING_SLACK_M
        };
        let radius_m = o.radius_m + cfg.margin_m(o.kind) + slack_m;
        for off in inp.ring_m {
            let c = o.pos_m - off;
            push_clear_of_leader(out, inp.pos_m, c, radius_m);
        }
    }
    out.len() > n0
}

/// Push a disc the planner adds for what is to come (a walker's way, a
/// slot's place) unless it covers the leader, with `PLAN_LEADER_CLEAR_M` to
/// spare: the leader is already there, and a disc on it would leave the
/// field no way out.
fn push_clear_of_leader(
    out: &mut Vec<Blocker>,
    leader_m: Vector2<f64>,
    centre_m: Vector2<f64>,
    radius_m: f64,
) {
    if (centre_m - leader_m).norm() > radius_m + PLAN_LEADER_CLEAR_M {
        out.push(Blocker { centre_m, radius_m });
    }
}

/// The planner's discs: each obstacle inflated by its margin + `slack_m`
/// (capped by its narrow passages' room when `narrow`), and a moving one also
/// where it will be when the swarm would meet it there (see the loop below), so
/// the leader passes behind a walker, or in front only with time to spare;
/// never where the leader already is.
fn fill_blockers(
    out: &mut Vec<Blocker>,
    cfg: &ControlConfig,
    inp: &LeaderInput,
    slack_m: f64,
    narrow: bool,
) {
    out.clear();
    for o in inp.obstacles {
        let keep = if narrow {
            cfg.keep_out_m(o, slack_m)
        } else {
            cfg.margin_m(o.kind) + slack_m
        };
        let radius_m = o.radius_m + keep;
        out.push(Blocker {
            centre_m: o.pos_m,
            radius_m,
        });
        let speed = o.vel_mps.norm();
        if speed <= STILL_MPS {
            continue;
        }
        // Discs overlapping by at least a radius, up to the horizon or
        // until the obstacle is past the fence.
        let step_s = SWEEP_STEP_S.min(radius_m / speed);
        let clear_s = (radius_m + inp.extent_m) / speed;
        let mut ahead_s = step_s;
        while ahead_s <= SWEEP_MAX_S {
            let c = o.pos_m + o.vel_mps * ahead_s;
            if (c - inp.fence.clamp(c)).norm() > radius_m {
                break;
            }
            let arrive_s = (c - inp.pos_m).norm() / inp.cruise_mps.max(STILL_MPS);
            if arrive_s + clear_s < ahead_s {
                break; // from here on the swarm is past before the walker comes
            }
            if arrive_s < ahead_s + clear_s {
                push_clear_of_leader(out, inp.pos_m, c, radius_m);
            }
            ahead_s += step_s;
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    fn fence() -> Fence {
        let arena = crate::scene::Arena {
            min: [-3.0, -3.0],
            max: [3.0, 3.0],
            ceiling: 2.5,
        };
        Fence::new(&arena, 0.05, 0.3, 1.0)
    }

    /// A still stand (0.1 m radius) at (x, y), for the control tests.
    pub(crate) fn stand(x: f64, y: f64) -> ObstacleView {
        ObstacleView::new(
            Vector2::new(x, y),
            Vector2::zeros(),
            0.1,
            ObstacleKind::Hard,
        )
    }

    fn input<'a>(
        p: Vector2<f64>,
        obstacles: &'a [ObstacleView],
        fence: &'a Fence,
    ) -> LeaderInput<'a> {
        LeaderInput {
            fence,
            t_s: 0.0,
            pos_m: p,
            vel_mps: Vector2::zeros(),
            goal_m: Vector2::new(2.0, 0.0),
            goal_vel_mps: Vector2::zeros(),
            obstacles,
            speed_cap_mps: 1.0,
            waypoint: false,
            walls: &[],
            cruise_mps: 1.0,
            extent_m: 0.0,
            ring_m: &[],
        }
    }

    #[test]
    fn free_space_heads_to_goal_at_cruise_and_brakes() {
        let cfg = ControlConfig::default();
        let mut pl = LeaderPlanner::new();
        let f = fence();
        let v = pl.desired_velocity(&cfg, &input(Vector2::new(-2.0, 0.0), &[], &f));
        assert!((v - Vector2::new(1.0, 0.0)).norm() < 1e-12);
        let v = pl.desired_velocity(&cfg, &input(Vector2::new(1.95, 0.0), &[], &f));
        assert!(v.norm() <= 1.5 * 0.05 + 1e-12);
    }

    #[test]
    fn an_obstacle_dead_ahead_is_circled_not_stalled_on() {
        let cfg = ControlConfig::default();
        let mut pl = LeaderPlanner::new();
        let obs = [stand(0.0, 0.0)];
        // Inside d0 of the keep-out circle, exactly on the line to the goal.
        let f = fence();
        let v = pl.desired_velocity(&cfg, &input(Vector2::new(-0.5, 0.0), &obs, &f));
        assert!(
            v.y.abs() > 0.3,
            "a sideways component gets around it: {v:?}"
        );
    }

    /// A person walking across a soft swarm's way ahead is passed behind:
    /// its way is shut far enough that going round its front is the longer
    /// way. (With a 2 s sweep the way round its front was the shorter one,
    /// and the leader took it.)
    #[test]
    fn a_walker_crossing_the_way_is_passed_behind() {
        let cfg = ControlConfig::default();
        let mut pl = LeaderPlanner::new();
        let f = fence();
        // Walking +y at 0.45 m/s, 0.9 m below the line from (-2, 0) to the
        // goal at (2, 0): it is about to cross it.
        let walker = ObstacleView::new(
            Vector2::new(0.0, -0.9),
            Vector2::new(0.0, 0.45),
            0.25,
            ObstacleKind::Soft,
        );
        let obs = [walker];
        let mut inp = input(Vector2::new(-2.0, 0.0), &obs, &f);
        (inp.cruise_mps, inp.extent_m, inp.speed_cap_mps) = (0.6, 0.7, 0.6);
        let v = pl.desired_velocity(&cfg, &inp);
        assert!(v.norm() > 0.5, "it flies on: {v:?}");
        assert!(v.y < -0.1, "it heads for the walker's back (-y): {v:?}");
    }

    /// A follower's slot is kept off a standing person, not only the
    /// leader: the leader moves its ring away from a person its own way clears.
    #[test]
    fn a_standing_person_is_kept_off_the_followers_slots() {
        let cfg = ControlConfig::default();
        let f = fence();
        // A person 1 m beside the way from (-2, 0) to (2, 0): clear of the
        // leader's own discs, but a follower 0.7 m to its left would fly
        // 0.3 m from the person's centre.
        let person = ObstacleView::new(
            Vector2::new(0.0, 1.0),
            Vector2::zeros(),
            0.25,
            ObstacleKind::Soft,
        );
        let obs = [person];
        let ring = [Vector2::new(0.0, 0.7), Vector2::new(0.0, -0.7)];
        let mut inp = input(Vector2::new(-2.0, 0.0), &obs, &f);
        (inp.cruise_mps, inp.extent_m, inp.speed_cap_mps) = (0.6, 0.7, 0.6);
        let v = LeaderPlanner::new().desired_velocity(&cfg, &inp);
        assert!(v.y.abs() < 0.05, "alone, the leader flies straight: {v:?}");
        inp.ring_m = &ring;
        let v = LeaderPlanner::new().desired_velocity(&cfg, &inp);
        assert!(v.norm() > 0.5, "it flies on: {v:?}");
        assert!(
            v.y < -0.1,
            "it moves the ring away from the person (-y): {v:?}"
        );
    }

    /// The walker's way is blocked only where the swarm would meet it: up
    /// to where the leader, at its cruise speed, would be past with the
    /// walker's clearing time to spare, and not where the walker will have
    /// moved on by the time the leader gets there (its wake).
    #[test]
    fn a_walkers_way_is_blocked_where_the_swarm_would_meet_it() {
        let cfg = ControlConfig::default();
        let f = fence();
        let speed = 0.4;
        let walker = ObstacleView::new(
            Vector2::new(0.0, -2.0),
            Vector2::new(0.0, speed),
            0.25,
            ObstacleKind::Soft,
        );
        let obs = [walker];
        let radius = 0.25 + cfg.margin_m(ObstacleKind::Soft);
        let ahead = |p: Vector2<f64>, cruise: f64, extent: f64| {
            let mut inp = input(p, &obs, &f);
            inp.cruise_mps = cruise;
            inp.extent_m = extent;
            let mut out = Vec::new();
            fill_blockers(&mut out, &cfg, &inp, 0.0, false);
            assert_eq!(out[0].centre_m, walker.pos_m, "the walker itself");
            assert!(out.iter().all(|b| (b.radius_m - radius).abs() < 1e-12));
            out[1..]
                .iter()
                .map(|b| (b.centre_m.y - walker.pos_m.y) / speed)
                .collect::<Vec<f64>>()
        };
        // A leader 1 m beside the walker's way, 2 m on: blocked from just
        // ahead of the walker up to where the leader, at 1 m/s, would be
        // across first with the walker's clearing time (its keep-out and the
        // 0.7 m reach, at 0.4 m/s: 3.4 s) to spare: 4 s ahead, 0.4 m short
        // of the leader's side (0.2 m short, 4.5 s ahead, it would be there
        // in 1.0 s, 3.5 s before the walker).
        let near = ahead(Vector2::new(-1.0, 0.0), 1.0, 0.7);
        assert!(near[0] <= SWEEP_STEP_S + 1e-9, "{near:?}");
        let last = *near.last().unwrap();
        assert!((last - 4.0).abs() < 1e-9, "{near:?}");
        // The same leader twice as slow: the way stays shut for longer.
        let slow = ahead(Vector2::new(-1.0, 0.0), 0.5, 0.7);
        assert!(*slow.last().unwrap() > last + 0.4, "{slow:?}");
        // A lone leader 4 m to the side of the walker's way arrives after the
        // walker has left the first stretch of it: that stretch is open.
        let far = ahead(Vector2::new(-4.0, 0.0), 1.0, 0.0);
        // It arrives in about 4 s: blocked only where the walker will be
        // within its clearing time (1.6 s) of then.
        assert!(
            far[0] > 2.0 && *far.last().unwrap() < 6.0,
            "the wake is open: {far:?}"
        );
    }

    /// A moving obstacle is circled on the side its way round is now (the
    /// carrot's); a still one keeps the side it was first circled on.
    #[test]
    fn a_walker_is_circled_on_the_carrots_side_a_stand_on_its_first() {
        let cfg = ControlConfig::default();
        let f = fence();
        let circled = |vel: Vector2<f64>| {
            let mut pl = LeaderPlanner::new();
            let o = ObstacleView::new(Vector2::new(0.0, 0.0), vel, 0.25, ObstacleKind::Soft);
            let obs = [o];
            // First met heading +x with the goal up (+y)...
            let p = Vector2::new(-0.8, -0.05);
            let mut inp = input(p, &obs, &f);
            inp.goal_m = Vector2::new(-0.8, 2.0);
            inp.vel_mps = Vector2::new(0.5, 0.0);
            pl.desired_velocity(&cfg, &inp);
            let first = pl.sides[0];
            // ... then with the goal down (-y).
            inp.goal_m = Vector2::new(-0.8, -2.0);
            inp.vel_mps = Vector2::zeros();
            inp.t_s = 0.5;
            pl.desired_velocity(&cfg, &inp);
            (first, pl.sides[0])
        };
        let (first, then) = circled(Vector2::zeros());
        assert!(first != 0.0 && then == first, "a still one keeps its side");
        let (first, then) = circled(Vector2::new(0.0, 0.1));
        assert!(
            first != 0.0 && then == -first,
            "a walker follows the way round"
        );
    }

    #[test]
    fn guard_removes_inward_velocity_at_the_circle() {
        let cfg = ControlConfig::default();
        let o = stand(0.0, 0.0);
        let p = Vector2::new(-(0.1 + cfg.margin_hard_m), 0.0);
        let u = guard_velocity(&cfg, p, Vector2::new(1.0, 0.0), [&o]);
        assert!(u.x <= 1e-12, "no inward part left: {u:?}");
        assert!((u.norm() - 1.0).abs() < 1e-9, "turned tangential, not lost");
        // A moving obstacle approaching a still point pushes it away.
        let mut m = o;
        m.vel_mps = Vector2::new(-0.4, 0.0);
        let u = guard_velocity(&cfg, p, Vector2::zeros(), [&m]);
        assert!(u.x < -0.39, "{u:?}");
    }

    #[test]
    fn soft_obstacles_cap_speed() {
        let cfg = ControlConfig::default();
        let mut h = stand(0.0, 0.0);
        h.kind = ObstacleKind::Soft;
        h.radius_m = 0.25;
        assert_eq!(soft_speed_cap(&cfg, Vector2::new(0.5, 0.0), 1.0, [&h]), 0.5);
        assert_eq!(soft_speed_cap(&cfg, Vector2::new(2.0, 0.0), 1.0, [&h]), 1.0);
        assert_eq!(
            soft_speed_cap(&cfg, Vector2::new(0.5, 0.0), 1.0, [&stand(0.0, 0.0)]),
            1.0
        );
        // A walker 1.0 m from p (no slow-down) that will be 0.5 m from it a
        // tracking lag later caps the speed as a person standing there
        // would; one walking away as a person where it is.
        let p = Vector2::new(1.0 + 0.25, 0.0);
        let mut w = h;
        w.vel_mps = Vector2::new(0.5 / cfg.tracking_lag_s, 0.0);
        let mut there = h;
        there.pos_m = Vector2::new(0.5, 0.0);
        assert!(
            (soft_speed_cap(&cfg, p, 1.0, [&w]) - soft_speed_cap(&cfg, p, 1.0, [&there])).abs()
                < 1e-12
        );
        assert!(soft_speed_cap(&cfg, p, 1.0, [&w]) < soft_speed_cap(&cfg, p, 1.0, [&h]));
        w.vel_mps = -w.vel_mps;
        assert_eq!(
            soft_speed_cap(&cfg, p, 1.0, [&w]),
            soft_speed_cap(&cfg, p, 1.0, [&h])
        );
    }
}
