//! Contacts and world queries for a simulated swarm in a scene: drone–obstacle
//! contact (obstacles and gate posts are vertical cylinders of their radius,
//! moving obstacles where `Scene::obstacle_at` puts them; a drone is its
//! centre point, so clearance = horizontal centre distance − radius and
//! contact is clearance < 0) and drone–drone contact (centres closer than
//! 0.1 m), with the smallest clearances per kind. Drone pairs are found with
//! a uniform spatial hash grid, so a query costs O(N) at bounded density.
//! Pure; buffers are reused, so queries do not allocate once warm. It reports
//! contacts; what they mean for the mission is the caller's business.

use crate::params::ObstacleKind;
use crate::scene::{v2, Scene};
use nalgebra::{Vector2, Vector3};

/// Two drones whose centres are closer than this have collided (spec/cli.md).
pub const DRONE_CONTACT_M: f64 = 0.1;

/// One contact found by a query.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Contact {
    /// Drone inside `scene.obstacles[obstacle]`.
    Obstacle {
        drone: usize,
        obstacle: usize,
        clearance_m: f64,
    },
    /// Drone inside gate post `post` (0 or 1).
    GatePost {
        drone: usize,
        post: usize,
        clearance_m: f64,
    },
    /// Drones `a` < `b` closer than [`DRONE_CONTACT_M`].
    Drones { a: usize, b: usize, distance_m: f64 },
}

/// The smallest clearances of one query (None: nothing of that kind).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Clearances {
    /// Smallest clearance to a hard obstacle's surface (m).
    pub hard_m: Option<f64>,
    /// Smallest clearance to a soft obstacle's surface (m).
    pub soft_m: Option<f64>,
    /// Smallest clearance to a gate post's surface (m).
    pub gate_m: Option<f64>,
    /// Smallest distance between two drones' centres, among pairs closer
    /// than the world's pair radius (None when no pair is that close).
    pub drones_m: Option<f64>,
}

fn keep_min(slot: &mut Option<f64>, v: f64) {
    if slot.is_none_or(|m| v < m) {
        *slot = Some(v);
    }
}

/// Reusable query state: the spatial grid and its radius.
#[derive(Debug, Clone)]
pub struct World {
    grid: SpatialGrid,
}

impl World {
    /// Drone pairs are examined up to `pair_radius_m` apart (at least the
    /// contact distance); a larger radius costs more per query.
    pub fn new(pair_radius_m: f64) -> Self {
        let r = if pair_radius_m.is_finite() {
            pair_radius_m.max(DRONE_CONTACT_M)
        } else {
            1.0
        };
        World {
            grid: SpatialGrid::new(r),
        }
    }

    /// Contacts (appended to `contacts`, which is cleared first) and the
    /// smallest clearances of drones at `pos_m` in `scene` at time `t_s`.
    pub fn query(
        &mut self,
        scene: &Scene,
        t_s: f64,
        pos_m: &[Vector3<f64>],
        contacts: &mut Vec<Contact>,
    ) -> Clearances {
        contacts.clear();
        let mut out = Clearances::default();
        for (drone, p) in pos_m.iter().enumerate() {
            let xy = Vector2::new(p.x, p.y);
            for (i, o) in scene.obstacles.iter().enumerate() {
                let clearance_m = (xy - scene.obstacle_at(i, t_s)).norm() - o.radius;
                match o.kind {
                    ObstacleKind::Hard => keep_min(&mut out.hard_m, clearance_m),
                    ObstacleKind::Soft => keep_min(&mut out.soft_m, clearance_m),
                }
                if clearance_m < 0.0 {
                    contacts.push(Contact::Obstacle {
                        drone,
                        obstacle: i,
                        clearance_m,
                    });
                }
            }
            if let Some(g) = &scene.gate {
                for (post, c) in g.posts.iter().enumerate() {
                    let clearance_m = (xy - v2(*c)).norm() - g.post_radius;
                    keep_min(&mut out.gate_m, clearance_m);
                    if clearance_m < 0.0 {
                        contacts.push(Contact::GatePost {
                            drone,
                            post,
                            clearance_m,
                        });
                    }
                }
            }
        }
        self.grid.build(pos_m);
        let radius = self.grid.cell_m;
        self.grid.for_each_pair_within(pos_m, radius, |a, b, d| {
            keep_min(&mut out.drones_m, d);
            if d < DRONE_CONTACT_M {
                contacts.push(Contact::Drones {
                    a,
                    b,
                    distance_m: d,
                });
            }
        });
        out
    }
}

/// A uniform grid over x–y hashed into buckets (counting sort, no per-cell
/// allocation): pairs closer than the cell size are in neighbouring cells.
#[derive(Debug, Clone)]
pub struct SpatialGrid {
    cell_m: f64,
    bucket_start: Vec<u32>,
    entries: Vec<u32>,
    bucket_of: Vec<u32>,
}

impl SpatialGrid {
    /// A grid of square cells `cell_m` wide (> 0).
    pub fn new(cell_m: f64) -> Self {
        SpatialGrid {
            cell_m,
            bucket_start: Vec::new(),
            entries: Vec::new(),
            bucket_of: Vec::new(),
        }
    }

    fn cell(&self, p: &Vector3<f64>) -> (i64, i64) {
        // `as` saturates (NaN → 0): a bad position cannot panic here.
        (
            (p.x / self.cell_m).floor() as i64,
            (p.y / self.cell_m).floor() as i64,
        )
    }

    fn bucket(&self, cell: (i64, i64)) -> u32 {
        let h = (cell.0.wrapping_mul(73_856_093) ^ cell.1.wrapping_mul(19_349_663)) as u64;
        (h & (self.bucket_start.len() as u64 - 2)) as u32
    }

    /// Sort the drones at `pos_m` into buckets.
    pub fn build(&mut self, pos_m: &[Vector3<f64>]) {
        let buckets = (2 * pos_m.len()).next_power_of_two().max(16);
        self.bucket_start.clear();
        self.bucket_start.resize(buckets + 1, 0);
        self.bucket_of.clear();
        for p in pos_m {
            let b = self.bucket(self.cell(p));
            self.bucket_of.push(b);
            self.bucket_start[b as usize + 1] += 1;
        }
        for i in 1..self.bucket_start.len() {
            self.bucket_start[i] += self.bucket_start[i - 1];
        }
        self.entries.clear();
        self.entries.resize(pos_m.len(), 0);
        for i in 0..self.bucket_of.len() {
            let b = self.bucket_of[i] as usize;
            self.entries[self.bucket_start[b] as usize] = i as u32;
            self.bucket_start[b] += 1;
        }
        // Filling advanced each start to the next bucket's start: shift back.
        for i in (1..self.bucket_start.len()).rev() {
            self.bucket_start[i] = self.bucket_start[i - 1];
        }
        self.bucket_start[0] = 0;
    }

    /// Call `f(a, b, distance)` once for every pair a < b of the drones the
    /// grid was built from whose centres are closer than `radius_m` (≤ the
    /// cell size).
    pub fn for_each_pair_within(
        &self,
        pos_m: &[Vector3<f64>],
        radius_m: f64,
        mut f: impl FnMut(usize, usize, f64),
    ) {
        if pos_m.len() != self.bucket_of.len() || self.bucket_start.is_empty() {
            return;
        }
        for (a, pa) in pos_m.iter().enumerate() {
            let (cx, cy) = self.cell(pa);
            let mut seen = [u32::MAX; 9];
            let mut n = 0;
            for dx in -1..=1 {
                for dy in -1..=1 {
                    let b = self.bucket((cx.wrapping_add(dx), cy.wrapping_add(dy)));
                    if seen[..n].contains(&b) {
                        continue;
                    }
                    seen[n] = b;
                    n += 1;
                    let (lo, hi) = (
                        self.bucket_start[b as usize] as usize,
                        self.bucket_start[b as usize + 1] as usize,
                    );
                    for &j in &self.entries[lo..hi] {
                        let j = j as usize;
                        if j <= a {
                            continue;
                        }
                        let d = (pos_m[j] - pa).norm();
                        if d < radius_m {
                            f(a, j, d);
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn brute(pos: &[Vector3<f64>], r: f64) -> Vec<(usize, usize)> {
        let mut v = Vec::new();
        for a in 0..pos.len() {
            for b in a + 1..pos.len() {
                if (pos[a] - pos[b]).norm() < r {
                    v.push((a, b));
                }
            }
        }
        v
    }

    proptest! {
        #[test]
        fn grid_finds_exactly_the_close_pairs(pts in prop::collection::vec((-3.0f64..3.0, -3.0f64..3.0, 0.0f64..2.0), 0..120)) {
            let pos: Vec<_> = pts.iter().map(|p| Vector3::new(p.0, p.1, p.2)).collect();
            let mut grid = SpatialGrid::new(0.5);
            grid.build(&pos);
            let mut found = Vec::new();
            grid.for_each_pair_within(&pos, 0.5, |a, b, _| found.push((a, b)));
            found.sort_unstable();
            prop_assert_eq!(found, brute(&pos, 0.5));
        }
    }

    fn scene() -> Scene {
        let text = r#"{"version": 1, "name": "t", "arena": {"min": [-2, -2], "max": [2, 2], "ceiling": 2.5},
            "start": [-1.5, 0], "goal": [1.5, 0], "swarm": {"followers": 2},
            "gate": {"posts": [[0, 0.5], [0, -0.5]], "post_radius": 0.05},
            "obstacles": [{"kind": "soft", "label": "human", "pos": [1, 1], "radius": 0.25,
                           "path": [[0, 1, 1], [2, 1, -1]]},
                          {"kind": "hard", "label": "stand", "pos": [-1, 1], "radius": 0.1}]}"#;
        Scene::from_json_str(text, "test").unwrap()
    }

    #[test]
    fn contacts_with_moving_obstacles_posts_and_drones() {
        let s = scene();
        let mut w = World::new(1.0);
        let mut contacts = Vec::new();
        // At t = 1 the human is at (1, 0).
        let pos = [
            Vector3::new(1.1, 0.0, 1.0),
            Vector3::new(0.0, 0.52, 1.0),
            Vector3::new(0.05, 0.55, 1.0),
            Vector3::new(-1.0, 1.5, 1.0),
        ];
        let c = w.query(&s, 1.0, &pos, &mut contacts);
        assert!(contacts.iter().any(|c| matches!(
            c,
            Contact::Obstacle {
                drone: 0,
                obstacle: 0,
                ..
            }
        )));
        assert!(contacts.iter().any(|c| matches!(
            c,
            Contact::GatePost {
                drone: 1,
                post: 0,
                ..
            }
        )));
        assert!(contacts
            .iter()
            .any(|c| matches!(c, Contact::Drones { a: 1, b: 2, .. })));
        assert_eq!(contacts.len(), 3, "{contacts:?}");
        assert!((c.soft_m.unwrap() + 0.15).abs() < 1e-12);
        assert!((c.hard_m.unwrap() - 0.4).abs() < 1e-12);
        assert!((c.drones_m.unwrap() - (0.05f64.powi(2) + 0.03f64.powi(2)).sqrt()).abs() < 1e-12);
        // At t = 0 the human is at (1, 1): drone 0 is clear.
        w.query(&s, 0.0, &pos, &mut contacts);
        assert!(!contacts
            .iter()
            .any(|c| matches!(c, Contact::Obstacle { drone: 0, .. })));
    }
}
