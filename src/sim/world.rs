//! Contacts and world queries for a simulated swarm in a scene, at every
//! physics step: drone–obstacle and drone–gate-post contact (obstacles where
//! `Scene::obstacle_at` puts them) and drone–drone contact, by the crate's
//! one contact rule ([`crate::geometry::contact`]), with the smallest
//! clearances per kind. Drone pairs are found with the crate's one spatial
//! index ([`Grid`], in 3-D), so a query costs O(N) at bounded density.
//! Pure; buffers are reused, so queries do not allocate once warm. It
//! reports every geometric contact, grounded drones included; which of them
//! count, and what they mean for the mission, is the caller's business
//! ([`ContactEvents`](crate::geometry::ContactEvents)).

use crate::geometry::contact::{
    cylinder_clearance_m, drones_touch, touches_cylinder, Pair, DRONE_CONTACT_M,
};
use crate::geometry::Grid;
use crate::params::ObstacleKind;
use crate::scene::{v2, Scene};
use nalgebra::{Vector2, Vector3};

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

impl Contact {
    /// What touches what, the key its event is counted under.
    pub fn pair(&self) -> Pair {
        match *self {
            Contact::Obstacle {
                drone, obstacle, ..
            } => Pair::Obstacle { drone, obstacle },
            Contact::GatePost { drone, post, .. } => Pair::GatePost { drone, post },
            Contact::Drones { a, b, .. } => Pair::Drones { a, b },
        }
    }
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

/// Reusable query state: the spatial grid, its radius and the obstacles'
/// positions at the query's time.
#[derive(Debug, Clone)]
pub struct World {
    pair_radius_m: f64,
    grid: Grid<3>,
    obstacles_xy: Vec<Vector2<f64>>,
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
            pair_radius_m: r,
            grid: Grid::new(),
            obstacles_xy: Vec::new(),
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
        self.obstacles_xy.clear();
        self.obstacles_xy
            .extend((0..scene.obstacles.len()).map(|i| scene.obstacle_at(i, t_s)));
        for (drone, p) in pos_m.iter().enumerate() {
            let xy = Vector2::new(p.x, p.y);
            for (i, (o, c)) in scene.obstacles.iter().zip(&self.obstacles_xy).enumerate() {
                let clearance_m = cylinder_clearance_m(xy, *c, o.radius);
                match o.kind {
                    ObstacleKind::Hard => keep_min(&mut out.hard_m, clearance_m),
                    ObstacleKind::Soft => keep_min(&mut out.soft_m, clearance_m),
                }
                if touches_cylinder(clearance_m) {
                    contacts.push(Contact::Obstacle {
                        drone,
                        obstacle: i,
                        clearance_m,
                    });
                }
            }
            if let Some(g) = &scene.gate {
                for (post, c) in g.posts.iter().enumerate() {
                    let clearance_m = cylinder_clearance_m(xy, v2(*c), g.post_radius);
                    keep_min(&mut out.gate_m, clearance_m);
                    if touches_cylinder(clearance_m) {
                        contacts.push(Contact::GatePost {
                            drone,
                            post,
                            clearance_m,
                        });
                    }
                }
            }
        }
        let radius = self.pair_radius_m;
        self.grid.rebuild(pos_m, radius);
        self.grid.for_each_pair_within(pos_m, radius, |a, b, d| {
            if d >= radius {
                return;
            }
            keep_min(&mut out.drones_m, d);
            if drones_touch(d) {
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

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// Drone pairs and their smallest distance as the O(N²) definition.
        #[test]
        fn drone_contacts_equal_all_pairs(
            pts in prop::collection::vec((-1.0f64..1.0, -1.0f64..1.0, 0.0f64..0.6), 0..120),
        ) {
            let pos: Vec<_> = pts.iter().map(|p| Vector3::new(p.0, p.1, p.2)).collect();
            let mut w = World::new(0.5);
            let mut contacts = Vec::new();
            let c = w.query(&scene(), 0.0, &pos, &mut contacts);
            let mut got: Vec<_> = contacts
                .iter()
                .filter_map(|c| match *c {
                    Contact::Drones { a, b, .. } => Some((a, b)),
                    _ => None,
                })
                .collect();
            got.sort_unstable();
            let (mut want, mut best) = (Vec::new(), None::<f64>);
            for a in 0..pos.len() {
                for b in a + 1..pos.len() {
                    let d = (pos[b] - pos[a]).norm();
                    if d < 0.5 && best.is_none_or(|m| d < m) {
                        best = Some(d);
                    }
                    if d < DRONE_CONTACT_M {
                        want.push((a, b));
                    }
                }
            }
            prop_assert_eq!(got, want);
            prop_assert_eq!(c.drones_m, best);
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
