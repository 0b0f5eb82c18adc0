//! Clear ground for take-off and landing: where the formation's ring stands
//! around the start and the goal. The leader's start and goal must be clear
//! of every obstacle; each follower's take-off slot too — the ring is turned
//! (in 5° steps, the smallest turn first) and, where turning is not enough,
//! shrunk down to the smallest separation of the parameters' kind, until
//! every slot keeps its clearance from every obstacle (and, where it can,
//! stays inside the geofence). The same turn and scale are chosen so the ring
//! also fits around the goal when one exists; the formation keeps them for
//! the whole mission (slots are fixed in the world frame). Otherwise the
//! scene is refused, naming the follower and the obstacle.
//!
//! Where the formation is wider than the room around the start (a large
//! swarm by a wall), the slots the fence cuts off cannot be taken off from:
//! those followers take off from the nearest free spot inside the fence
//! instead ([`takeoff_spots`]), a spot clear of every obstacle and spaced
//! from every other drone as the formation spaces them, and join their slots
//! as the leader moves off. A turn and scale whose cut-off followers find
//! no such spot is passed over for the next that fits as well, so such a
//! ring is shrunk before the scene is refused. Pure.

use super::config::tuning::{
    SHRINK_STEPS, SPOT_MAX_SPACINGS, SPOT_STEP_FRAC, TAKEOFF_TOLERANCE_M, TURN_MAX_DEG,
    TURN_STEP_DEG,
};
use super::config::ControlConfig;
use super::safety::Fence;
use super::ObstacleView;
use crate::params::{ObstacleKind, HARD_RANGES, SOFT_RANGES};
use nalgebra::{Rotation2, Vector2};

/// How the ring is placed: turned by `turn_rad` (counter-clockwise) and
/// scaled by `scale` (≤ 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    pub turn_rad: f64,
    pub scale: f64,
}

impl Placement {
    pub const AS_IS: Placement = Placement {
        turn_rad: 0.0,
        scale: 1.0,
    };

    /// The ring turned and scaled.
    pub fn apply(&self, ring: &[Vector2<f64>]) -> Vec<Vector2<f64>> {
        let r = Rotation2::new(self.turn_rad);
        ring.iter().map(|o| (r * o) * self.scale).collect()
    }
}

/// What must be clear of what, in the world at the start.
#[derive(Debug, Clone, Copy)]
pub struct Ground<'a> {
    pub start_m: Vector2<f64>,
    pub goal_m: Vector2<f64>,
    /// The obstacles at the start (scene obstacles, then gate posts).
    pub obstacles: &'a [ObstacleView],
    /// Per obstacle: it stands still (so the goal must be clear of it).
    pub fixed: &'a [bool],
    /// Per obstacle: how an error names it (`obstacles[2]`, `gate post 1`).
    pub names: &'a [String],
    pub fence: &'a Fence,
    /// The gate the swarm must fly through, as its centre and unit normal
    /// toward the goal (`gate::crossing`): a follower moved off its slot
    /// takes off on the start's side of its line, not beyond it, where it
    /// could not cross between the posts.
    pub gate: Option<(Vector2<f64>, Vector2<f64>)>,
}

/// The ground is not clear.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GroundError {
    #[error(
        "the {what} ({x:.2}, {y:.2}) is {clear_m:.2} m from the surface of {obstacle} \
         ({kind}); it must be at least {need_m:.2} m clear"
    )]
    Point {
        what: &'static str,
        x: f64,
        y: f64,
        obstacle: String,
        kind: ObstacleKind,
        clear_m: f64,
        need_m: f64,
    },
    #[error(
        "follower {follower}'s take-off slot ({x:.2}, {y:.2}) is {clear_m:.2} m from the \
         surface of {obstacle} ({kind}), which needs {need_m:.2} m, and no turn of the \
         formation (nor shrinking it to separation {min_separation_m:.2} m) clears it: \
         move the start or the obstacle"
    )]
    Slot {
        follower: usize,
        x: f64,
        y: f64,
        obstacle: String,
        kind: ObstacleKind,
        clear_m: f64,
        need_m: f64,
        min_separation_m: f64,
    },
    /// A follower whose slot lies outside the fence found no free take-off
    /// spot inside it.
    #[error(
        "follower {follower} has no free take-off spot inside the arena near its slot \
         ({x:.2}, {y:.2}): the formation is wider than the room around the start; move \
         the start away from the walls or fly fewer followers"
    )]
    NoSpot { follower: usize, x: f64, y: f64 },
}

/// The clearance a drone standing (or taking off) next to an obstacle of
/// this kind needs from its surface (m): the keep-out the safety stage
/// enforces around a person (0.3 m plus tracking slack), the hard margin
/// around a stand.
pub fn ground_clearance_m(cfg: &ControlConfig, kind: ObstacleKind) -> f64 {
    match kind {
        ObstacleKind::Soft => cfg.clearance_soft_m,
        ObstacleKind::Hard => cfg.margin_hard_m,
    }
}

/// The smallest ring scale allowed for separation `c`: down to the lower
/// end of whichever Table 1 box holds c (no shrinking outside both).
pub fn min_scale(c: f64) -> f64 {
    [HARD_RANGES.separation, SOFT_RANGES.separation]
        .iter()
        .find(|r| r.contains(c))
        .map_or(1.0, |r| (r.min / c).min(1.0))
}

/// The worst obstacle for a point: (deficit m, obstacle index, clearance m);
/// deficit ≤ 0 when clear of all, by `slack_m` more than the kind needs.
fn worst(
    cfg: &ControlConfig,
    p: Vector2<f64>,
    obstacles: &[ObstacleView],
    only: impl Fn(usize) -> bool,
    slack_m: f64,
) -> Option<(f64, usize, f64)> {
    obstacles
        .iter()
        .enumerate()
        .filter(|(i, _)| only(*i))
        .map(|(i, o)| {
            let clear = (p - o.pos_m).norm() - o.radius_m;
            (ground_clearance_m(cfg, o.kind) + slack_m - clear, i, clear)
        })
        .max_by(|a, b| a.0.total_cmp(&b.0))
}

fn inside(fence: &Fence, p: Vector2<f64>) -> bool {
    (fence.clamp(p) - p).norm() < 1e-9
}

/// Check the leader's start and goal, then place the ring (see the module
/// doc) and find each follower's take-off spot ([`takeoff_spots`]).
/// `ring` is the formation at scale 1, `separation_m` its c, `gap_m` the
/// distance the controller keeps between drones at scale 1 and `spacing_m`
/// the spacing a displaced follower's take-off spot keeps at scale 1. A
/// placement whose displaced followers find no spot is passed over for the
/// next that fits as well (a smaller scale, another turn), so a ring cut by
/// a wall is refused only when none has room.
pub fn place(
    cfg: &ControlConfig,
    ground: &Ground,
    ring: &[Vector2<f64>],
    separation_m: f64,
    gap_m: f64,
    spacing_m: f64,
) -> Result<(Placement, Vec<Vector2<f64>>), GroundError> {
    let obstacles = ground.obstacles;
    let name = |i: usize| {
        ground
            .names
            .get(i)
            .cloned()
            .unwrap_or_else(|| format!("obstacle {i}"))
    };
    let only = |fixed_only: bool| {
        move |i: usize| !fixed_only || ground.fixed.get(i).copied().unwrap_or(true)
    };
    let point = |what, p: Vector2<f64>, fixed_only: bool| match worst(
        cfg,
        p,
        obstacles,
        only(fixed_only),
        0.0,
    ) {
        Some((deficit, i, clear)) if deficit > 0.0 => {
            let kind = obstacles.get(i).map_or(ObstacleKind::Hard, |o| o.kind);
            Err(GroundError::Point {
                what,
                x: p.x,
                y: p.y,
                obstacle: name(i),
                kind,
                clear_m: clear,
                need_m: ground_clearance_m(cfg, kind),
            })
        }
        _ => Ok(()),
    };
    point("start", ground.start_m, false)?;
    point("goal", ground.goal_m, true)?;
    if ring.is_empty() {
        return Ok((Placement::AS_IS, Vec::new()));
    }
    let spots = |pl: &Placement| takeoff_spots(cfg, ground, &pl.apply(ring), spacing_m * pl.scale);
    // How well a candidate fits around one point (see `Fit`); at the start
    // (`fixed_only` false) the take-off spots keep `TAKEOFF_TOLERANCE_M`
    // more, for a drone set down off its spot.
    let fit = |pl: &Placement, at: Vector2<f64>, fixed_only: bool| {
        let slack = if fixed_only { 0.0 } else { TAKEOFF_TOLERANCE_M };
        let clear = |p: &Vector2<f64>| {
            worst(cfg, *p, obstacles, only(fixed_only), slack).is_none_or(|w| w.0 <= 0.0)
        };
        let slots: Vec<Vector2<f64>> = pl.apply(ring).iter().map(|o| at + o).collect();
        if slots.iter().all(|p| inside(ground.fence, *p) && clear(p)) {
            return Fit::Exact;
        }
        let clamped: Vec<Vector2<f64>> = slots.iter().map(|p| ground.fence.clamp(*p)).collect();
        if !clamped.iter().all(clear) {
            return Fit::None;
        }
        // Only a slot the fence moved can come too near the leader or
        // another slot: the ring itself keeps them its spacing apart.
        let gap = gap_m * pl.scale;
        let spaced = (0..clamped.len())
            .filter(|&k| (clamped[k] - slots[k]).norm() > 1e-12)
            .all(|k| {
                let p = clamped[k];
                (p - at).norm() >= gap
                    && clamped
                        .iter()
                        .enumerate()
                        .all(|(j, q)| j == k || (p - q).norm() >= gap)
            });
        if spaced {
            Fit::Spaced
        } else {
            Fit::Crowded
        }
    };
    let lo = min_scale(separation_m);
    let steps = (TURN_MAX_DEG / TURN_STEP_DEG) as i32;
    let candidates = (0..=SHRINK_STEPS).flat_map(|j| {
        let scale = 1.0 - (1.0 - lo) * j as f64 / SHRINK_STEPS as f64;
        (0..=2 * steps).map(move |k| {
            // 0, +5°, −5°, +10°, …
            let turn = if k % 2 == 1 { (k + 1) / 2 } else { -(k / 2) };
            Placement {
                turn_rad: (turn as f64 * TURN_STEP_DEG).to_radians(),
                scale,
            }
        })
    });
    // Each candidate's fit at the start and at the goal, measured once; the
    // first that fits both exactly wins at once (the ring as it is, usually).
    let mut fits = Vec::new();
    // Candidates whose spots were searched and not found, so that no
    // search is run twice (a candidate of one tier is in every lower one).
    let mut failed: Vec<(Placement, GroundError)> = Vec::new();
    for pl in candidates {
        let f = (
            fit(&pl, ground.start_m, false),
            fit(&pl, ground.goal_m, true),
        );
        if f == (Fit::Exact, Fit::Exact) {
            match spots(&pl) {
                Ok(s) => return Ok((pl, s)),
                Err(e) => failed.push((pl, e)),
            }
        }
        fits.push((pl, f));
    }
    // Then from the best fit to the least: the start must be clear of
    // obstacles in every tier; the goal only where some candidate allows it.
    // Within a tier the take-off spots are searched for the first
    // candidate of each scale only: a search costs O(N·M), and a smaller
    // scale is what makes room where a turn does not.
    use Fit::{Crowded, Exact, Spaced};
    let tiers: [(Fit, Fit); 5] = [
        (Exact, Spaced),
        (Spaced, Spaced),
        (Exact, Fit::None),
        (Spaced, Fit::None),
        (Crowded, Fit::None),
    ];
    let mut no_spot = None;
    for (at_start, at_goal) in tiers {
        let mut scales_tried: Vec<f64> = Vec::new();
        for (pl, _) in fits
            .iter()
            .filter(|(_, (s, g))| *s >= at_start && *g >= at_goal)
        {
            if scales_tried.contains(&pl.scale) {
                continue;
            }
            scales_tried.push(pl.scale);
            if let Some((_, e)) = failed.iter().find(|(q, _)| q == pl) {
                no_spot.get_or_insert_with(|| e.clone());
                continue;
            }
            match spots(pl) {
                Ok(s) => return Ok((*pl, s)),
                Err(e) => {
                    no_spot.get_or_insert_with(|| e.clone());
                    failed.push((*pl, e));
                }
            }
        }
    }
    if let Some(e) = no_spot {
        return Err(e);
    }
    // Name the follower furthest from clear, as the ring stands.
    let worst_slot = ring
        .iter()
        .enumerate()
        .filter_map(|(k, o)| {
            worst(
                cfg,
                ground.start_m + o,
                obstacles,
                |_| true,
                TAKEOFF_TOLERANCE_M,
            )
            .map(|w| (k, w))
        })
        .max_by(|a, b| a.1 .0.total_cmp(&b.1 .0));
    let (follower, (_, i, clear)) = worst_slot.unwrap_or((0, (0.0, 0, f64::INFINITY)));
    let kind = obstacles.get(i).map_or(ObstacleKind::Hard, |o| o.kind);
    let p = ground.start_m + ring[follower];
    Err(GroundError::Slot {
        follower: follower + 1,
        x: p.x,
        y: p.y,
        obstacle: name(i),
        kind,
        clear_m: clear,
        need_m: ground_clearance_m(cfg, kind) + TAKEOFF_TOLERANCE_M,
        min_separation_m: lo * separation_m,
    })
}

/// Where each follower takes off, given its slot offsets `ring` (placed)
/// around the start: at its slot where that lies inside the fence (and
/// before the gate's line); otherwise at the nearest spot inside it, before
/// the gate's line, that is clear of every obstacle and at
/// least `spacing_m` from the leader and every other follower's spot,
/// searched on circles around the fenced slot. Deterministic; O(N·M) for M
/// displaced followers.
pub fn takeoff_spots(
    cfg: &ControlConfig,
    ground: &Ground,
    ring: &[Vector2<f64>],
    spacing_m: f64,
) -> Result<Vec<Vector2<f64>>, GroundError> {
    let start = ground.start_m;
    let slots: Vec<Vector2<f64>> = ring.iter().map(|o| start + o).collect();
    let before_gate = |p: Vector2<f64>| {
        ground
            .gate
            .is_none_or(|(centre, normal)| (p - centre).dot(&normal) < 0.0)
    };
    let stays = |k: usize| inside(ground.fence, slots[k]) && before_gate(slots[k]);
    let displaced: Vec<usize> = (0..slots.len()).filter(|&k| !stays(k)).collect();
    let mut spots = slots.clone();
    if displaced.is_empty() {
        return Ok(spots);
    }
    // The spots that stay (the leader and the slots inside the fence), then
    // each displaced follower's spot as it is chosen, nearest slot first.
    let mut taken: Vec<Vector2<f64>> = std::iter::once(start)
        .chain((0..slots.len()).filter(|&k| stays(k)).map(|k| slots[k]))
        .collect();
    let mut order = displaced;
    let cut = |k: &usize| (ground.fence.clamp(slots[*k]) - slots[*k]).norm();
    order.sort_by(|a, b| cut(a).total_cmp(&cut(b)).then(a.cmp(b)));
    let step = SPOT_STEP_FRAC * spacing_m;
    let clear = |p: Vector2<f64>| {
        worst(cfg, p, ground.obstacles, |_| true, TAKEOFF_TOLERANCE_M).is_none_or(|w| w.0 <= 0.0)
    };
    for k in order {
        let centre = ground.fence.clamp(slots[k]);
        let free = |p: Vector2<f64>, taken: &[Vector2<f64>]| {
            inside(ground.fence, p)
                && clear(p)
                && before_gate(p)
                && taken.iter().all(|q| (p - q).norm() >= spacing_m)
        };
        let rings = (SPOT_MAX_SPACINGS as f64 / SPOT_STEP_FRAC) as usize;
        let found = (0..=rings).find_map(|j| {
            let r = j as f64 * step;
            let n = if j == 0 {
                1
            } else {
                (std::f64::consts::TAU * r / step).ceil() as usize
            };
            // Start on the side facing the start, so spots gather inward.
            let a0 = (start - centre).y.atan2((start - centre).x);
            (0..n)
                .map(|i| {
                    let a = a0 + std::f64::consts::TAU * i as f64 / n as f64;
                    centre + Vector2::new(a.cos(), a.sin()) * r
                })
                .filter(|p| free(*p, &taken))
                .min_by(|p, q| (p - slots[k]).norm().total_cmp(&(q - slots[k]).norm()))
        });
        match found {
            Some(p) => {
                spots[k] = p;
                taken.push(p);
            }
            None => {
                return Err(GroundError::NoSpot {
                    follower: k + 1,
                    x: slots[k].x,
                    y: slots[k].y,
                })
            }
        }
    }
    Ok(spots)
}

/// How a ring fits around a point, best first: every slot inside the fence
/// and clear of the obstacles (`Exact`); clamped into the fence (as the
/// controller flies it), clear, and each moved slot still the drone gap
/// from the leader and the others, so it can be reached (`Spaced`);
/// clamped and clear however crowded (`Crowded`); not clear (`None`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Fit {
    None,
    Crowded,
    Spaced,
    Exact,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::formation;
    use crate::scene::Arena;

    fn fence() -> Fence {
        let arena = Arena {
            min: [-2.5, -2.5],
            max: [2.5, 2.5],
            ceiling: 2.5,
        };
        Fence::new(&arena, 0.1, 0.3, 1.0)
    }

    fn person(x: f64, y: f64) -> ObstacleView {
        ObstacleView::new(
            Vector2::new(x, y),
            Vector2::zeros(),
            0.25,
            ObstacleKind::Soft,
        )
    }

    fn run(
        obstacles: &[ObstacleView],
        start: [f64; 2],
        c: f64,
        n: usize,
    ) -> Result<(Placement, Vec<Vector2<f64>>), GroundError> {
        let cfg = ControlConfig::default();
        let f = fence();
        let names: Vec<String> = (0..obstacles.len())
            .map(|i| format!("obstacles[{i}]"))
            .collect();
        let fixed = vec![true; obstacles.len()];
        let g = Ground {
            start_m: Vector2::new(start[0], start[1]),
            goal_m: Vector2::new(2.0, 2.0),
            obstacles,
            fixed: &fixed,
            names: &names,
            fence: &f,
            gate: None,
        };
        let mut ring = Vec::new();
        formation::slot_offsets(n, c, &mut ring);
        place(&cfg, &g, &ring, c, 0.4 * c, 0.3).map(|(pl, _)| (pl, pl.apply(&ring)))
    }

    /// Every slot's clearance from every obstacle's surface, measured here
    /// independently of `place`.
    fn min_clearance(obstacles: &[ObstacleView], start: [f64; 2], slots: &[Vector2<f64>]) -> f64 {
        slots
            .iter()
            .flat_map(|o| {
                obstacles.iter().map(move |ob| {
                    (Vector2::new(start[0], start[1]) + o - ob.pos_m).norm() - ob.radius_m
                })
            })
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn a_clear_start_keeps_the_ring_as_it_is() {
        let (pl, _) = run(&[person(1.5, 0.0)], [-1.0, -1.0], 0.7, 4).unwrap();
        assert_eq!(pl, Placement::AS_IS);
    }

    #[test]
    fn a_person_beside_the_start_turns_the_ring_away() {
        // A person 0.94 m from the start, where the first slot would be.
        let obstacles = [person(-1.0, -1.0 + 0.94)];
        let (pl, slots) = run(&obstacles, [-1.0, -1.0], 0.7, 2).unwrap();
        assert!(pl.turn_rad != 0.0, "{pl:?}");
        assert!(
            min_clearance(&obstacles, [-1.0, -1.0], &slots) >= 0.3,
            "{slots:?}"
        );
    }

    #[test]
    fn people_all_round_shrink_the_ring_or_refuse_it() {
        // Four people round the start at 1.0 m: a 0.7 m ring of 6 cannot turn
        // clear, but shrunk toward 0.6 m it may; at 0.9 m no ring fits.
        let ring_of = |r: f64| -> Vec<ObstacleView> {
            (0..4)
                .map(|k| {
                    let a = std::f64::consts::FRAC_PI_2 * k as f64 + 0.3;
                    person(r * a.cos(), r * a.sin())
                })
                .collect()
        };
        let near = ring_of(1.05);
        if let Ok((pl, slots)) = run(&near, [0.0, 0.0], 0.7, 6) {
            assert!(min_clearance(&near, [0.0, 0.0], &slots) >= 0.3);
            assert!(pl.scale >= 0.6 / 0.7 - 1e-9);
        }
        let tight = ring_of(0.9);
        let e = run(&tight, [0.0, 0.0], 0.7, 6).unwrap_err();
        let msg = e.to_string();
        assert!(matches!(e, GroundError::Slot { .. }), "{msg}");
        assert!(
            msg.contains("follower") && msg.contains("obstacles["),
            "{msg}"
        );
    }

    #[test]
    fn a_start_inside_a_keep_out_is_refused() {
        let e = run(&[person(0.2, 0.0)], [0.0, 0.0], 0.7, 2).unwrap_err();
        assert!(e.to_string().contains("the start"), "{e}");
    }

    #[test]
    fn min_scale_stays_in_the_kind_box() {
        assert!((min_scale(0.7) - 0.6 / 0.7).abs() < 1e-12);
        assert!((min_scale(0.35) - 0.2 / 0.35).abs() < 1e-12);
        assert_eq!(min_scale(0.55), 1.0);
    }

    /// A 100-follower formation (radius 6·0.35 m) by a room's corner: the
    /// slots inside the fence stay where they are; each cut-off one gets a
    /// spot inside, clear of the stand there, and every two drones stand at
    /// least the spacing apart (checked here over all pairs).
    #[test]
    fn followers_cut_off_by_the_walls_take_off_from_free_spots_inside() {
        let cfg = ControlConfig::default();
        let arena = Arena {
            min: [-10.0, -10.0],
            max: [10.0, 10.0],
            ceiling: 3.0,
        };
        let f = Fence::new(&arena, 0.1, 0.3, 1.0);
        let stand = ObstacleView::new(
            Vector2::new(-9.0, -6.0),
            Vector2::zeros(),
            0.15,
            ObstacleKind::Hard,
        );
        let obstacles = [stand];
        let g = Ground {
            start_m: Vector2::new(-8.5, -8.5),
            goal_m: Vector2::new(8.0, 8.0),
            obstacles: &obstacles,
            fixed: &[true],
            names: &["obstacles[0]".to_string()],
            fence: &f,
            gate: None,
        };
        let mut ring = Vec::new();
        formation::slot_offsets(100, 0.35, &mut ring);
        let spacing = 0.3;
        let spots = takeoff_spots(&cfg, &g, &ring, spacing).unwrap();
        assert_eq!(spots.len(), 100);
        let mut cut = 0;
        for (k, (s, o)) in spots.iter().zip(&ring).enumerate() {
            let slot = g.start_m + o;
            if inside(&f, slot) {
                assert_eq!(*s, slot, "follower {k} stays on its slot");
            } else {
                cut += 1;
                assert!(inside(&f, *s), "follower {k}: {s:?} outside the fence");
            }
            let clear = (s - stand.pos_m).norm() - stand.radius_m;
            assert!(
                clear >= cfg.margin_hard_m,
                "follower {k}: {clear} m from the stand"
            );
        }
        assert!(cut > 10, "the corner cuts off {cut} slots");
        let all: Vec<Vector2<f64>> = std::iter::once(g.start_m).chain(spots).collect();
        for i in 0..all.len() {
            for j in 0..i {
                let d = (all[i] - all[j]).norm();
                assert!(d >= spacing - 1e-9, "drones {j} and {i}: {d} m");
            }
        }
    }

    /// A swarm starting by a wall with a gate just ahead: the followers the
    /// wall cuts off take off before the gate's line, never past it.
    #[test]
    fn followers_cut_off_by_a_wall_take_off_before_the_gate() {
        let cfg = ControlConfig::default();
        let arena = Arena {
            min: [-2.0, -1.0],
            max: [2.0, 1.0],
            ceiling: 2.5,
        };
        let f = Fence::new(&arena, 0.1, 0.3, 1.0);
        // A gate 0.9 m ahead of the start, its line across the room.
        let (centre, normal) = (Vector2::new(-0.6, 0.0), Vector2::new(1.0, 0.0));
        let posts = [
            ObstacleView::new(
                Vector2::new(-0.6, 0.5),
                Vector2::zeros(),
                0.05,
                ObstacleKind::Hard,
            ),
            ObstacleView::new(
                Vector2::new(-0.6, -0.5),
                Vector2::zeros(),
                0.05,
                ObstacleKind::Hard,
            ),
        ];
        let names = ["gate post 1".to_string(), "gate post 2".to_string()];
        let mut ring = Vec::new();
        formation::slot_offsets(8, 0.7, &mut ring);
        for gate in [None, Some((centre, normal))] {
            let g = Ground {
                start_m: Vector2::new(-1.5, -0.6),
                goal_m: Vector2::new(1.5, 0.5),
                obstacles: &posts,
                fixed: &[true, true],
                names: &names,
                fence: &f,
                gate,
            };
            let spots = takeoff_spots(&cfg, &g, &ring, 0.3).unwrap();
            let past = spots
                .iter()
                .filter(|s| (*s - centre).dot(&normal) >= 0.0)
                .count();
            match gate {
                // Without the gate some spots land past its line here (the
                // case this guards against is real) …
                None => assert!(past > 0, "{spots:?}"),
                // … with it none does.
                Some(_) => assert_eq!(past, 0, "{spots:?}"),
            }
        }
    }

    /// A start in a room too small for the swarm is refused, naming a follower.
    #[test]
    fn a_swarm_too_large_for_the_room_is_refused() {
        let cfg = ControlConfig::default();
        let f = fence();
        let g = Ground {
            start_m: Vector2::new(0.0, 0.0),
            goal_m: Vector2::new(2.0, 2.0),
            obstacles: &[],
            fixed: &[],
            names: &[],
            fence: &f,
            gate: None,
        };
        let mut ring = Vec::new();
        formation::slot_offsets(1000, 0.6, &mut ring);
        let e = takeoff_spots(&cfg, &g, &ring, 0.5).unwrap_err();
        assert!(matches!(e, GroundError::NoSpot { .. }), "{e}");
        assert!(e.to_string().contains("no free take-off spot"), "{e}");
    }

    /// A start 0.35 m from a wall with a gate's line 1.3 m ahead (a layout
    /// of the random generator, `random-2026` with 4 followers at c =
    /// 0.89 m): at full size the followers the wall cuts off fill the strip
    /// before the gate's line, and the last finds no spot. The ring is
    /// shrunk instead of the scene being refused.
    #[test]
    fn a_ring_with_no_room_by_a_wall_is_shrunk_until_its_followers_have_spots() {
        let cfg = ControlConfig::default();
        let arena = Arena {
            min: [-1.7135, -1.9131],
            max: [1.7135, 1.9131],
            ceiling: 2.5,
        };
        let f = Fence::new(&arena, cfg.geofence_margin_m, cfg.ceiling_margin_m, 1.0);
        let post = |x: f64, y: f64| {
            ObstacleView::new(
                Vector2::new(x, y),
                Vector2::zeros(),
                0.05,
                ObstacleKind::Hard,
            )
        };
        let obstacles = [
            person(0.8745, 1.1844),
            post(-0.0403, -1.2007),
            post(0.2644, -0.1331),
        ];
        let names = ["obstacles[0]", "gate post 1", "gate post 2"].map(String::from);
        let (start, goal) = (
            Vector2::new(1.3635, -1.0559),
            Vector2::new(-1.3635, -0.2778),
        );
        let gate = crate::control::gate::crossing(
            &crate::scene::Gate {
                posts: [[-0.0403, -1.2007], [0.2644, -0.1331]],
                post_radius: 0.05,
            },
            start,
            goal,
        );
        assert!(gate.is_some());
        let g = Ground {
            start_m: start,
            goal_m: goal,
            obstacles: &obstacles,
            fixed: &[true; 3],
            names: &names,
            fence: &f,
            gate,
        };
        let c = 0.8926;
        let mut ring = Vec::new();
        formation::slot_offsets(4, c, &mut ring);
        let spacing = cfg.drone_sep_frac * c;
        // Some turns of the ring at full size leave a follower without a
        // spot (the one the placement used to choose among them) …
        let no_spot = (0..72).any(|k| {
            let pl = Placement {
                turn_rad: (5.0 * k as f64).to_radians(),
                scale: 1.0,
            };
            matches!(
                takeoff_spots(&cfg, &g, &pl.apply(&ring), spacing),
                Err(GroundError::NoSpot { .. })
            )
        });
        assert!(no_spot);
        // … and the placement passes them over: every spot is usable.
        let (pl, spots) = place(&cfg, &g, &ring, c, 0.6 * c, spacing).unwrap();
        let (centre, normal) = gate.unwrap();
        let all: Vec<Vector2<f64>> = std::iter::once(start).chain(spots).collect();
        for (k, p) in all.iter().enumerate() {
            assert!(inside(&f, *p), "drone {k} at {p:?}");
            assert!(
                (p - centre).dot(&normal) < 0.0,
                "drone {k} past the gate's line"
            );
            for o in &obstacles {
                let clear = (p - o.pos_m).norm() - o.radius_m;
                assert!(
                    clear >= ground_clearance_m(&cfg, o.kind),
                    "drone {k}: {clear} m"
                );
            }
            for q in &all[..k] {
                assert!((p - q).norm() >= spacing * pl.scale - 1e-9, "drone {k}");
            }
        }
    }
}
