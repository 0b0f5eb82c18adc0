//! Seeded random layouts for tests and sweeps: one arena, a start and a goal
//! on opposite sides, a gate between them and 1–4 people or stands, some of
//! them walking, sometimes a moving goal. Every layout is passable by
//! construction. Owns only the drawing of layouts; it never flies one. Pure
//! and reproducible: the same seed and swarm size give the same scene.
//!
//! # The rules (all distances in metres, on the ground plane)
//! - **Arena**: width (x) drawn in [2, 6], depth (y) in [2, 4], ceiling 2.5,
//!   flight altitude 1.0. A draw where no obstacle or no gate fits is drawn
//!   again (arena included), so arenas shorter than about 3.3 m along the
//!   start→goal line are rare in practice: the clear zones below need room.
//! - **Start and goal** lie 0.35 in from two opposite walls (left/right or
//!   bottom/top, either way round), at random across.
//! - **Gate**: two posts (radius 0.05) across the start→goal line within
//!   ±0.2 of its middle, 0.9–1.4 apart, inside the arena.
//! - **Obstacles**: 1–4 (fewer when no place fits after 400 tries each),
//!   each a human (soft, r = 0.25) or a cylindrical stand (hard, r = 0.10)
//!   with equal odds, and with probability 0.4 walking: from its position
//!   along one straight segment of 0.6–2.5 in a random direction at
//!   0.15–0.5 m/s, setting off at a random time 2–8 s into the mission
//!   (the swarm cruises from about 3.5 s), then standing. Its *sweep* is
//!   that segment (a point for a static one). Kind and motion are drawn once
//!   per obstacle, then up to 400 positions are tried.
//! - **Moving goal**: with probability 0.25 the goal walks 0.3–1.0 at
//!   0.1–0.3 m/s from t = 0 along a segment that stays 0.35 inside the walls.
//! - **Passable**: every obstacle has a keep-out circle of radius
//!   r + the controller's APF margin of its kind + 0.05 (`keep_out_m`).
//!   Two sweeps' keep-out circles stay ≥ [`GAP_M`] apart, a sweep's stays
//!   ≥ `GAP_M` off each gate post's keep-out (0.05 + hard margin + 0.05),
//!   and at every end of a sweep the keep-out circle leaves ≥ `GAP_M` to
//!   the geofence on at least one side along each axis, so a way around
//!   always exists.
//! - **Clear start and goal**: no point of any sweep, and neither gate post,
//!   is within [`FORMATION_MAX_M`] + r + [`CLEAR_SLACK_M`] of the start or
//!   of any point of the goal's path, nor within `FORMATION_MAX_M` + its
//!   keep-out + 0.05 of them: the formation's slots (radius ≤ 0.9, the
//!   Table-1 maximum) are clear of people during take-off and landing.

use crate::control::ControlConfig;
use crate::params::{ObstacleKind, SOFT_RANGES};
use crate::scene::{Arena, Gate, Obstacle, Scene, Swarm};
use nalgebra::Vector2;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// A person's body radius (m).
pub const HUMAN_RADIUS_M: f64 = 0.25;
/// A cylindrical stand's radius (m).
pub const STAND_RADIUS_M: f64 = 0.10;
/// Gate post radius (m).
pub const POST_RADIUS_M: f64 = 0.05;
/// Smallest gap between two keep-out circles, or a keep-out circle and the
/// geofence on the open side (m).
pub const GAP_M: f64 = 0.3;
/// The largest formation radius a retrieved parameter set may have (m).
pub const FORMATION_MAX_M: f64 = SOFT_RANGES.separation.max;
/// Slack between the formation's outer slots and an obstacle's body (m).
pub const CLEAR_SLACK_M: f64 = 0.4;
/// Fastest walking obstacle (m/s).
pub const MAX_WALK_MPS: f64 = 0.5;

const INSET_M: f64 = 0.35;
const TRIES_PER_OBSTACLE: usize = 400;
/// Length of a walking obstacle's segment (m).
const WALK_MIN_M: f64 = 0.6;
const WALK_MAX_M: f64 = 2.5;
/// A walking obstacle sets off between these mission times (s); take-off
/// ends at about 3.5 s.
const WALK_START_S: (f64, f64) = (2.0, 8.0);

/// Room an obstacle of `kind` needs around its centre so that a passage next
/// to it stays open: its radius + the controller's margin + 0.05.
pub fn keep_out_m(kind: ObstacleKind) -> f64 {
    let c = ControlConfig::default();
    radius_m(kind) + c.margin_m(kind) + 0.05
}

/// Body radius of an obstacle of `kind` in these layouts.
pub fn radius_m(kind: ObstacleKind) -> f64 {
    match kind {
        ObstacleKind::Soft => HUMAN_RADIUS_M,
        ObstacleKind::Hard => STAND_RADIUS_M,
    }
}

/// The random layout of `seed` for a swarm of `followers` (see the module
/// rules). The swarm size does not change the layout itself.
pub fn random_layout(seed: u64, followers: u32) -> Scene {
    let mut rng = StdRng::seed_from_u64(seed);
    loop {
        if let Some(s) = try_layout(&mut rng, seed, followers) {
            return s;
        }
    }
}

fn v(x: f64, y: f64) -> Vector2<f64> {
    Vector2::new(x, y)
}

/// Distance from `p` to the segment a–b.
pub fn seg_dist(p: Vector2<f64>, a: Vector2<f64>, b: Vector2<f64>) -> f64 {
    crate::geometry::segment_distance(p, a, b)
}

/// Distance between the segments a–b and c–d (points when the ends meet).
pub fn seg_seg_dist(a: Vector2<f64>, b: Vector2<f64>, c: Vector2<f64>, d: Vector2<f64>) -> f64 {
    let cross = |p: Vector2<f64>, q: Vector2<f64>| p.x * q.y - p.y * q.x;
    let (r, s) = (b - a, d - c);
    let den = cross(r, s);
    if den.abs() > 1e-12 {
        let t = cross(c - a, s) / den;
        let u = cross(c - a, r) / den;
        if (0.0..=1.0).contains(&t) && (0.0..=1.0).contains(&u) {
            return 0.0;
        }
    }
    seg_dist(a, c, d)
        .min(seg_dist(b, c, d))
        .min(seg_dist(c, a, b))
        .min(seg_dist(d, a, b))
}

/// A drawn obstacle: kind and sweep (start, end; equal when static).
struct Placed {
    kind: ObstacleKind,
    p0: Vector2<f64>,
    p1: Vector2<f64>,
}

fn try_layout(rng: &mut StdRng, seed: u64, followers: u32) -> Option<Scene> {
    let w = rng.random_range(2.0..=6.0);
    let h = rng.random_range(2.0..=4.0);
    let arena = Arena {
        min: [-w / 2.0, -h / 2.0],
        max: [w / 2.0, h / 2.0],
        ceiling: 2.5,
    };
    let inside = |p: Vector2<f64>, m: f64| {
        p.x > arena.min[0] + m
            && p.x < arena.max[0] - m
            && p.y > arena.min[1] + m
            && p.y < arena.max[1] - m
    };
    // Start on one side, goal on the opposite one.
    let along_x = rng.random_bool(0.5);
    let (len, wid) = if along_x { (w, h) } else { (h, w) };
    let a = rng.random_range(-wid / 2.0 + INSET_M..wid / 2.0 - INSET_M);
    let b = rng.random_range(-wid / 2.0 + INSET_M..wid / 2.0 - INSET_M);
    let (mut s, mut g) = (v(-len / 2.0 + INSET_M, a), v(len / 2.0 - INSET_M, b));
    if rng.random_bool(0.5) {
        std::mem::swap(&mut s, &mut g);
    }
    let orient = |p: Vector2<f64>| if along_x { p } else { v(p.y, p.x) };
    let (s, g) = (orient(s), orient(g));
    // The goal's path: a point, or a short walk.
    let mut g_end = g;
    let mut goal_path = None;
    if rng.random_bool(0.25) {
        let speed = rng.random_range(0.1..=0.3);
        for _ in 0..8 {
            let ang = rng.random_range(0.0..std::f64::consts::TAU);
            let q = g + v(ang.cos(), ang.sin()) * rng.random_range(0.3..=1.0);
            if inside(q, INSET_M) {
                goal_path = Some(vec![[0.0, g.x, g.y], [(q - g).norm() / speed, q.x, q.y]]);
                g_end = q;
                break;
            }
        }
    }
    // How far a point is from the start and from the goal's path.
    let from_ends = |p0: Vector2<f64>, p1: Vector2<f64>| {
        seg_dist(s, p0, p1).min(seg_seg_dist(p0, p1, g, g_end))
    };
    let clear_need = |kind: ObstacleKind| {
        FORMATION_MAX_M + (radius_m(kind) + CLEAR_SLACK_M).max(keep_out_m(kind) + 0.05)
    };
    // The gate, across the line start→goal near its middle.
    let mid = (s + g) * 0.5 + orient(v(rng.random_range(-0.2..0.2), 0.0));
    let dir = (g - s).try_normalize(1e-9)?;
    let across = v(-dir.y, dir.x);
    let half_gap = rng.random_range(0.45..0.7);
    let posts = [mid + across * half_gap, mid - across * half_gap];
    let post_clear = FORMATION_MAX_M
        + (POST_RADIUS_M + CLEAR_SLACK_M)
            .max(POST_RADIUS_M + ControlConfig::default().margin_hard_m + 0.1);
    let gate_ok = posts
        .iter()
        .all(|p| inside(*p, POST_RADIUS_M + 0.06) && from_ends(*p, *p) >= post_clear);
    if !gate_ok {
        return None;
    }
    let post_keep = POST_RADIUS_M + ControlConfig::default().margin_hard_m + 0.05;
    let fence = ControlConfig::default().geofence_margin_m;
    // A keep-out circle may close on at most one of two opposite walls.
    let walls_ok = |p: Vector2<f64>, k: f64| {
        let gw = [
            p.x - k - (arena.min[0] + fence),
            (arena.max[0] - fence) - p.x - k,
            p.y - k - (arena.min[1] + fence),
            (arena.max[1] - fence) - p.y - k,
        ];
        let open = |a: f64, b: f64| a >= GAP_M || b >= GAP_M;
        open(gw[0], gw[1]) && open(gw[2], gw[3])
    };
    let count = rng.random_range(1..=4);
    let mut placed: Vec<Placed> = Vec::new();
    let mut obstacles = Vec::new();
    for _ in 0..count {
        let kind = if rng.random_bool(0.5) {
            ObstacleKind::Soft
        } else {
            ObstacleKind::Hard
        };
        let moving = rng.random_bool(0.4);
        let (k, r) = (keep_out_m(kind), radius_m(kind));
        for _try in 0..TRIES_PER_OBSTACLE {
            let p0 = v(
                rng.random_range(arena.min[0] + r..arena.max[0] - r),
                rng.random_range(arena.min[1] + r..arena.max[1] - r),
            );
            let p1 = if moving {
                let ang = rng.random_range(0.0..std::f64::consts::TAU);
                p0 + v(ang.cos(), ang.sin()) * rng.random_range(WALK_MIN_M..=WALK_MAX_M)
            } else {
                p0
            };
            if !inside(p1, r) {
                continue;
            }
            let mut ok = walls_ok(p0, k) && walls_ok(p1, k);
            ok &= from_ends(p0, p1) >= clear_need(kind);
            ok &= posts
                .iter()
                .all(|q| seg_dist(*q, p0, p1) >= k + post_keep + GAP_M);
            ok &= placed
                .iter()
                .all(|o| seg_seg_dist(p0, p1, o.p0, o.p1) >= k + keep_out_m(o.kind) + GAP_M);
            if !ok {
                continue;
            }
            let path = (p1 != p0).then(|| {
                let speed = rng.random_range(0.15..=MAX_WALK_MPS);
                let t0 = rng.random_range(WALK_START_S.0..=WALK_START_S.1);
                vec![
                    [0.0, p0.x, p0.y],
                    [t0, p0.x, p0.y],
                    [t0 + (p1 - p0).norm() / speed, p1.x, p1.y],
                ]
            });
            placed.push(Placed { kind, p0, p1 });
            obstacles.push(Obstacle {
                kind,
                label: match kind {
                    ObstacleKind::Soft => "human".into(),
                    ObstacleKind::Hard => "cylindrical stand".into(),
                },
                pos: [p0.x, p0.y],
                radius: r,
                path,
            });
            break;
        }
    }
    if obstacles.is_empty() {
        return None;
    }
    let scene = Scene {
        version: 1,
        name: format!("random-{seed}"),
        arena,
        altitude: 1.0,
        start: [s.x, s.y],
        goal: [g.x, g.y],
        goal_path,
        gate: Some(Gate {
            posts: [[posts[0].x, posts[0].y], [posts[1].x, posts[1].y]],
            post_radius: POST_RADIUS_M,
        }),
        swarm: Swarm { followers },
        obstacles,
    };
    scene.validate().is_ok().then_some(scene)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::v2;

    #[test]
    fn segment_distances() {
        let (a, b) = (v(0.0, 0.0), v(2.0, 0.0));
        assert!((seg_dist(v(1.0, 1.0), a, b) - 1.0).abs() < 1e-12);
        assert!((seg_dist(v(3.0, 0.0), a, b) - 1.0).abs() < 1e-12);
        assert_eq!(seg_seg_dist(a, b, v(1.0, -1.0), v(1.0, 1.0)), 0.0);
        assert!((seg_seg_dist(a, b, v(3.0, 1.0), v(3.0, 2.0)) - 2f64.sqrt()).abs() < 1e-12);
        assert!((seg_seg_dist(a, a, v(0.0, 2.0), v(0.0, 2.0)) - 2.0).abs() < 1e-12);
    }

    #[test]
    fn layouts_follow_the_rules() {
        let (mut moving, mut moving_goal, mut hist) = (0, 0, [0usize; 5]);
        let mut lens = Vec::new();
        for seed in 0..300 {
            let s = random_layout(seed, 2);
            assert_eq!(s, random_layout(seed, 2), "reproducible");
            assert!(s.validate().is_ok());
            let w = s.arena.max[0] - s.arena.min[0];
            let h = s.arena.max[1] - s.arena.min[1];
            assert!((2.0..=6.0).contains(&w) && (2.0..=4.0).contains(&h));
            assert!((1..=4).contains(&s.obstacles.len()));
            hist[s.obstacles.len()] += 1;
            lens.push((v2(s.goal) - v2(s.start)).norm());
            let gate = s.gate.as_ref().expect("every layout has a gate");
            let start = v2(s.start);
            let (g0, g1) = match &s.goal_path {
                Some(p) => {
                    moving_goal += 1;
                    let last = p[p.len() - 1];
                    (v2(s.goal), v(last[1], last[2]))
                }
                None => (v2(s.goal), v2(s.goal)),
            };
            for p in gate.posts {
                let p = v2(p);
                assert!((p - start).norm() >= FORMATION_MAX_M + POST_RADIUS_M + CLEAR_SLACK_M);
                assert!(seg_dist(p, g0, g1) >= FORMATION_MAX_M + POST_RADIUS_M + CLEAR_SLACK_M);
            }
            let sweeps: Vec<(Vector2<f64>, Vector2<f64>, &Obstacle)> = s
                .obstacles
                .iter()
                .map(|o| {
                    let end = o.path.as_ref().map_or(o.pos, |p| {
                        let last = p[p.len() - 1];
                        [last[1], last[2]]
                    });
                    (v2(o.pos), v2(end), o)
                })
                .collect();
            for (i, (p0, p1, o)) in sweeps.iter().enumerate() {
                assert!(o.radius == HUMAN_RADIUS_M || o.radius == STAND_RADIUS_M);
                if let Some(p) = &o.path {
                    moving += 1;
                    let speed = (p1 - p0).norm() / (p[2][0] - p[1][0]);
                    assert!(speed <= MAX_WALK_MPS + 1e-9, "{speed}");
                }
                let need = FORMATION_MAX_M + o.radius + CLEAR_SLACK_M;
                assert!(seg_dist(start, *p0, *p1) >= need, "{}", s.name);
                assert!(seg_seg_dist(*p0, *p1, g0, g1) >= need, "{}", s.name);
                for (q0, q1, other) in &sweeps[i + 1..] {
                    let gap = seg_seg_dist(*p0, *p1, *q0, *q1)
                        - keep_out_m(o.kind)
                        - keep_out_m(other.kind);
                    assert!(gap >= GAP_M - 1e-9, "{}: {gap}", s.name);
                }
            }
        }
        lens.sort_by(f64::total_cmp);
        eprintln!(
            "300 layouts: {moving} moving obstacles, {moving_goal} moving goals, obstacles per \
             layout {hist:?}, start-goal distance min {:.2} median {:.2} max {:.2} m",
            lens[0],
            lens[lens.len() / 2],
            lens[lens.len() - 1]
        );
        assert!(moving > 30 && moving_goal > 30, "{moving} {moving_goal}");
        assert!(hist[1] > 0 && hist[4] > 0, "{hist:?}");
    }
}
