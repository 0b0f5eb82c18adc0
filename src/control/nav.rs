//! The leader's way around concave traps: a wavefront (distance-to-goal)
//! field on a coarse occupancy grid of the geofenced arena, obstacles
//! inflated by their keep-out radius and walls (a gate's line beside its
//! posts) two cells thick, and a "carrot" — the farthest point
//! along the field's descent that the leader can see in a straight line. The
//! APF's unit attraction points at the carrot instead of the goal whenever
//! the goal itself is out of sight, so pockets formed by obstacles, posts and
//! walls are not local minima. Owns only the grid; the APF, the guard and the
//! safety stage still decide how the leader moves. Allocation-free once its
//! buffers have grown.

use super::config::tuning::{CELL_M, LOOKAHEAD_CELLS, MAX_CELLS_PER_AXIS};
use super::safety::Fence;
use nalgebra::Vector2;

/// Dial's algorithm costs: orthogonal and diagonal steps (≈ 1 : √2).
const COST_STRAIGHT: u32 = 2;
const COST_DIAGONAL: u32 = 3;
const BUCKETS: usize = 4;
const UNREACHED: u32 = u32::MAX;

/// A disc the planner must route around (centre, inflated radius).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Blocker {
    pub centre_m: Vector2<f64>,
    pub radius_m: f64,
}

/// A segment no way may cross (a gate's line beside its posts): the cells
/// within one cell of it are blocked, a band two cells wide that no step
/// between neighbouring cells, diagonal ones included, can jump.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wall {
    pub from_m: Vector2<f64>,
    pub to_m: Vector2<f64>,
}

#[derive(Debug, Clone, Default)]
pub struct NavGrid {
    origin: Vector2<f64>,
    cell_m: f64,
    nx: usize,
    ny: usize,
    blocked: Vec<bool>,
    dist: Vec<u32>,
    buckets: [Vec<u32>; BUCKETS],
    goal_cell: Option<usize>,
}

impl NavGrid {
    pub fn new() -> Self {
        Self::default()
    }

    /// Rebuild the occupancy of `fence` from `blockers` and `walls`, and the
    /// distance field toward `goal_m`.
    pub fn plan(
        &mut self,
        fence: &Fence,
        blockers: &[Blocker],
        walls: &[Wall],
        goal_m: Vector2<f64>,
    ) {
        let span = fence.max_m - fence.min_m;
        let cell = CELL_M.max(span.max() / MAX_CELLS_PER_AXIS as f64).max(1e-3);
        self.origin = fence.min_m;
        self.cell_m = cell;
        self.nx = (span.x / cell).floor() as usize + 1;
        self.ny = (span.y / cell).floor() as usize + 1;
        let n = self.nx * self.ny;
        self.blocked.clear();
        self.blocked.resize(n, false);
        for b in blockers {
            let r = b.radius_m;
            let (x0, y0) = self.cell_of(b.centre_m - Vector2::repeat(r));
            let (x1, y1) = self.cell_of(b.centre_m + Vector2::repeat(r));
            for iy in y0..=y1 {
                for ix in x0..=x1 {
                    if (self.centre(ix, iy) - b.centre_m).norm() < r {
                        self.blocked[iy * self.nx + ix] = true;
                    }
                }
            }
        }
        for w in walls {
            let lo = w.from_m.inf(&w.to_m) - Vector2::repeat(cell);
            let hi = w.from_m.sup(&w.to_m) + Vector2::repeat(cell);
            let ((x0, y0), (x1, y1)) = (self.cell_of(lo), self.cell_of(hi));
            for iy in y0..=y1 {
                for ix in x0..=x1 {
                    if distance_to_segment(self.centre(ix, iy), w) < cell {
                        self.blocked[iy * self.nx + ix] = true;
                    }
                }
            }
        }
        self.dist.clear();
        self.dist.resize(n, UNREACHED);
        for b in &mut self.buckets {
            b.clear();
        }
        let (gx, gy) = self.cell_of(goal_m);
        let g = gy * self.nx + gx;
        self.goal_cell = Some(g);
        // The goal cell is a source even when blocked, so a goal inside a
        // keep-out still gives a field around it.
        self.dist[g] = 0;
        self.buckets[0].push(g as u32);
        let mut d = 0u32;
        let mut pending = 1usize;
        while pending > 0 {
            let slot = d as usize % BUCKETS;
            while let Some(c) = self.buckets[slot].pop() {
                pending -= 1;
                let c = c as usize;
                if self.dist[c] != d {
                    continue; // stale entry
                }
                let (cx, cy) = (c % self.nx, c / self.nx);
                for (dx, dy) in NEIGHBOURS {
                    let (x, y) = (cx as i64 + dx, cy as i64 + dy);
                    if x < 0 || y < 0 || x >= self.nx as i64 || y >= self.ny as i64 {
                        continue;
                    }
                    let nb = y as usize * self.nx + x as usize;
                    if self.blocked[nb] {
                        continue;
                    }
                    let step = if dx != 0 && dy != 0 {
                        COST_DIAGONAL
                    } else {
                        COST_STRAIGHT
                    };
                    let nd = d + step;
                    if nd < self.dist[nb] {
                        self.dist[nb] = nd;
                        self.buckets[nd as usize % BUCKETS].push(nb as u32);
                        pending += 1;
                    }
                }
            }
            d += 1;
        }
    }

    /// True when the field reaches a free cell next to `p` (within 2 cells).
    pub fn reachable(&self, p: Vector2<f64>) -> bool {
        self.best_cell_near(p).is_some()
    }

    /// Length of the way from `p` to the goal (m, grid approximation), if any.
    pub fn cost_m(&self, p: Vector2<f64>) -> Option<f64> {
        self.best_cell_near(p)
            .map(|c| self.dist[c] as f64 * self.cell_m / COST_STRAIGHT as f64)
    }

    fn best_cell_near(&self, p: Vector2<f64>) -> Option<usize> {
        if self.nx == 0 {
            return None;
        }
        let (px, py) = self.cell_of(p);
        let mut cur = None;
        let mut best = UNREACHED;
        for dy in -2i64..=2 {
            for dx in -2i64..=2 {
                let (x, y) = (px as i64 + dx, py as i64 + dy);
                if x < 0 || y < 0 || x >= self.nx as i64 || y >= self.ny as i64 {
                    continue;
                }
                let c = y as usize * self.nx + x as usize;
                if self.dist[c] < best {
                    best = self.dist[c];
                    cur = Some(c);
                }
            }
        }
        cur
    }

    /// Where the leader at `p` should head: the goal itself when it is in
    /// sight, else the farthest visible point along the descent of the
    /// field. None when there is no field or `p` cannot reach the goal.
    pub fn carrot(&self, p: Vector2<f64>, goal_m: Vector2<f64>) -> Option<Vector2<f64>> {
        if self.nx == 0 || self.goal_cell.is_none() {
            return None;
        }
        if self.visible(p, goal_m) {
            return Some(goal_m);
        }
        // Start from the best free cell around p (p may sit inside a margin).
        let mut cur = self.best_cell_near(p)?;
        let mut carrot = self.centre(cur % self.nx, cur / self.nx);
        for _ in 0..LOOKAHEAD_CELLS {
            let (cx, cy) = (cur % self.nx, cur / self.nx);
            let mut next = cur;
            for (dx, dy) in NEIGHBOURS {
                let (x, y) = (cx as i64 + dx, cy as i64 + dy);
                if x < 0 || y < 0 || x >= self.nx as i64 || y >= self.ny as i64 {
                    continue;
                }
                let nb = y as usize * self.nx + x as usize;
                if self.dist[nb] < self.dist[next] {
                    next = nb;
                }
            }
            if next == cur {
                break; // the goal cell
            }
            cur = next;
            let q = self.centre(cur % self.nx, cur / self.nx);
            if !self.visible(p, q) {
                break;
            }
            carrot = q;
        }
        Some(carrot)
    }

    /// True when the straight segment a→b crosses no blocked cell (cells
    /// containing a or b themselves excepted).
    pub fn visible(&self, a: Vector2<f64>, b: Vector2<f64>) -> bool {
        let len = (b - a).norm();
        let steps = (len / (0.5 * self.cell_m)).ceil() as usize;
        let ca = self.cell_of(a);
        let cb = self.cell_of(b);
        for k in 1..steps {
            let q = a + (b - a) * (k as f64 / steps as f64);
            let c = self.cell_of(q);
            if c == ca || c == cb {
                continue;
            }
            if self.blocked[c.1 * self.nx + c.0] {
                return false;
            }
        }
        true
    }

    fn cell_of(&self, p: Vector2<f64>) -> (usize, usize) {
        let rel = (p - self.origin) / self.cell_m;
        let fx = if rel.x.is_finite() { rel.x } else { 0.0 };
        let fy = if rel.y.is_finite() { rel.y } else { 0.0 };
        (
            fx.floor().clamp(0.0, (self.nx - 1) as f64) as usize,
            fy.floor().clamp(0.0, (self.ny - 1) as f64) as usize,
        )
    }

    fn centre(&self, ix: usize, iy: usize) -> Vector2<f64> {
        self.origin + Vector2::new(ix as f64 + 0.5, iy as f64 + 0.5) * self.cell_m
    }
}

fn distance_to_segment(p: Vector2<f64>, w: &Wall) -> f64 {
    let d = w.to_m - w.from_m;
    let len2 = d.norm_squared();
    let u = if len2 > 0.0 {
        ((p - w.from_m).dot(&d) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (w.from_m + d * u)).norm()
}

const NEIGHBOURS: [(i64, i64); 8] = [
    (1, 0),
    (-1, 0),
    (0, 1),
    (0, -1),
    (1, 1),
    (1, -1),
    (-1, 1),
    (-1, -1),
];

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Arena;

    fn fence() -> Fence {
        Fence::new(
            &Arena {
                min: [-2.0, -2.0],
                max: [2.0, 2.0],
                ceiling: 2.5,
            },
            0.05,
            0.3,
            1.0,
        )
    }

    #[test]
    fn goal_in_sight_is_its_own_carrot() {
        let mut g = NavGrid::new();
        let goal = Vector2::new(1.5, 0.0);
        g.plan(&fence(), &[], &[], goal);
        assert_eq!(g.carrot(Vector2::new(-1.5, 0.0), goal), Some(goal));
    }

    #[test]
    fn a_wall_with_a_gap_is_routed_through_the_gap() {
        // A wall of discs across x = 0 from y = -2 to y = 1.2; the gap is above.
        let wall: Vec<Blocker> = (0..17)
            .map(|i| Blocker {
                centre_m: Vector2::new(0.0, -2.0 + 0.2 * i as f64),
                radius_m: 0.15,
            })
            .collect();
        let mut g = NavGrid::new();
        let goal = Vector2::new(1.5, -1.5);
        g.plan(&fence(), &wall, &[], goal);
        let p = Vector2::new(-1.5, -1.5);
        let c = g.carrot(p, goal).unwrap();
        assert!(
            c.y > 0.5,
            "heads for the gap above the wall, not at the goal: {c:?}"
        );
        assert!(g.visible(p, c));
    }

    #[test]
    fn enclosed_start_gives_no_way() {
        let ring: Vec<Blocker> = (0..24)
            .map(|i| {
                let a = std::f64::consts::TAU * i as f64 / 24.0;
                Blocker {
                    centre_m: Vector2::new(a.cos(), a.sin()) * 0.6,
                    radius_m: 0.15,
                }
            })
            .collect();
        let mut g = NavGrid::new();
        let goal = Vector2::new(1.5, 1.5);
        g.plan(&fence(), &ring, &[], goal);
        assert_eq!(g.carrot(Vector2::zeros(), goal), None);
    }

    #[test]
    fn a_wall_is_never_crossed_and_its_end_is_gone_round() {
        // Oblique walls (no step along the grid's axes follows them) from
        // (0.2, 0.5) out past the fence, with a way round their inner end
        // only: none from the start on one side to a goal on the other
        // crosses, and both fields say so (cost and carrot).
        let mut g = NavGrid::new();
        let goal = Vector2::new(1.5, -1.0);
        let p = Vector2::new(-1.5, -1.0);
        for dir in [Vector2::new(-0.3, -1.0), Vector2::new(0.6, -1.0)] {
            let w = Wall {
                from_m: Vector2::new(0.2, 0.5),
                to_m: Vector2::new(0.2, 0.5) + dir.normalize() * 5.0,
            };
            g.plan(&fence(), &[], &[w], goal);
            let way = g.cost_m(p).expect("a way round the wall's end");
            assert!(
                way > (goal - p).norm() + 0.5,
                "goes round, not through: {way}"
            );
            let c = g.carrot(p, goal).unwrap();
            assert!(c.y > -0.9 && c != goal, "heads for the wall's end: {c:?}");
            assert!(g.visible(p, c) && !g.visible(p, goal));
        }
        // A wall across the whole fence leaves no way at all.
        let across = Wall {
            from_m: Vector2::new(0.3, -3.0),
            to_m: Vector2::new(-0.4, 3.0),
        };
        g.plan(&fence(), &[], &[across], goal);
        assert_eq!(g.cost_m(p), None);
        assert_eq!(g.carrot(p, goal), None);
    }
}
