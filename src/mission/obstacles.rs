//! Where the mission learns where the obstacles are: an [`ObstacleSource`]
//! answers "the obstacles at mission time t". Two sources: [`Scripted`] (the
//! scene's obstacles along their waypoint paths, what simulations fly) and
//! [`Live`] (timestamped snapshots pushed from outside — motion capture, a
//! tracker on the camera, a perception loop — through a channel; between
//! snapshots each obstacle is carried along its reported velocity). The gate
//! posts never move and always come from the scene. Pure apart from the
//! channel: no clock, no I/O (the feeder owns those).

use crate::control::{obstacle_views, ObstacleView};
use crate::params::ObstacleKind;
use crate::scene::Scene;
use nalgebra::Vector2;
use tokio::sync::watch;

/// The obstacles at a mission time.
pub trait ObstacleSource: Send {
    /// The obstacles at mission time `t_s`, gate posts last, into `out`
    /// (cleared first).
    fn obstacles_at(&mut self, t_s: f64, out: &mut Vec<ObstacleView>);
    /// How old the newest information is at `t_s` (s); None for a source
    /// that is never stale (a script).
    fn age_s(&self, t_s: f64) -> Option<f64>;
}

/// The scene's own obstacles along their scripted paths.
#[derive(Debug, Clone)]
pub struct Scripted {
    scene: Scene,
}

impl Scripted {
    pub fn new(scene: &Scene) -> Scripted {
        Scripted {
            scene: scene.clone(),
        }
    }
}

impl ObstacleSource for Scripted {
    fn obstacles_at(&mut self, t_s: f64, out: &mut Vec<ObstacleView>) {
        obstacle_views(&self.scene, t_s, out);
    }

    fn age_s(&self, _t_s: f64) -> Option<f64> {
        None
    }
}

/// One measurement of every (non-gate) obstacle, taken at mission time `t_s`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ObstacleSnapshot {
    pub t_s: f64,
    pub obstacles: Vec<ObstacleView>,
}

/// The sending half of a live feed: publish a snapshot whenever one is
/// measured (the latest wins; nothing queues).
#[derive(Debug, Clone)]
pub struct LiveFeed {
    tx: std::sync::Arc<watch::Sender<ObstacleSnapshot>>,
}

impl LiveFeed {
    /// Publish a snapshot. Obstacles with non-finite numbers or a radius ≤ 0
    /// are dropped (a feed must never put NaN into the controller); returns
    /// how many were dropped.
    pub fn publish(&self, mut snap: ObstacleSnapshot) -> usize {
        let before = snap.obstacles.len();
        snap.obstacles.retain(|o| {
            o.pos_m
                .iter()
                .chain(o.vel_mps.iter())
                .all(|v| v.is_finite())
                && o.radius_m.is_finite()
                && o.radius_m > 0.0
        });
        let dropped = before - snap.obstacles.len();
        if snap.t_s.is_finite() {
            self.tx.send_replace(snap);
        }
        dropped
    }
}

/// Obstacles from a live feed, extrapolated along their velocities for at
/// most `max_extrapolation_s`, plus the scene's gate posts.
#[derive(Debug)]
pub struct Live {
    rx: watch::Receiver<ObstacleSnapshot>,
    posts: Vec<ObstacleView>,
    max_extrapolation_s: f64,
}

impl Live {
    /// A live source for `scene` (its gate posts are kept) and its feed. Until
    /// the first snapshot, the scene's obstacles at their start positions
    /// stand in, stamped at time 0.
    pub fn new(scene: &Scene, max_extrapolation_s: f64) -> (LiveFeed, Live) {
        let mut views = Vec::new();
        obstacle_views(scene, 0.0, &mut views);
        let n_obstacles = scene.obstacles.len();
        let posts = views.split_off(n_obstacles);
        for v in &mut views {
            v.vel_mps = Vector2::zeros();
        }
        let (tx, rx) = watch::channel(ObstacleSnapshot {
            t_s: 0.0,
            obstacles: views,
        });
        (
            LiveFeed {
                tx: std::sync::Arc::new(tx),
            },
            Live {
                rx,
                posts,
                max_extrapolation_s: max_extrapolation_s.max(0.0),
            },
        )
    }
}

impl ObstacleSource for Live {
    fn obstacles_at(&mut self, t_s: f64, out: &mut Vec<ObstacleView>) {
        out.clear();
        let snap = self.rx.borrow();
        let dt = (t_s - snap.t_s).clamp(0.0, self.max_extrapolation_s);
        out.extend(snap.obstacles.iter().map(|o| ObstacleView {
            pos_m: o.pos_m + o.vel_mps * dt,
            ..*o
        }));
        out.extend(self.posts.iter().copied());
    }

    fn age_s(&self, t_s: f64) -> Option<f64> {
        Some((t_s - self.rx.borrow().t_s).max(0.0))
    }
}

/// An obstacle as a feed reports it (the JSON Lines form `fly
/// --obstacle-feed` reads): kind, centre, velocity, radius.
#[derive(Debug, Clone, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FedObstacle {
    pub kind: ObstacleKind,
    #[serde(default)]
    pub label: Option<String>,
    pub pos: [f64; 2],
    #[serde(default)]
    pub vel: [f64; 2],
    pub radius: f64,
}

impl FedObstacle {
    pub fn view(&self) -> ObstacleView {
        ObstacleView::new(
            Vector2::new(self.pos[0], self.pos[1]),
            Vector2::new(self.vel[0], self.vel[1]),
            self.radius,
            self.kind,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene() -> Scene {
        Scene::from_json_str(
            r#"{ "version": 1, "name": "t",
              "arena": { "min": [-2.0, -2.0], "max": [2.0, 2.0], "ceiling": 2.5 },
              "start": [-1.5, 0.0], "goal": [1.5, 0.0],
              "gate": { "posts": [[0.0, 0.6], [0.0, -0.6]], "post_radius": 0.05 },
              "swarm": { "followers": 2 },
              "obstacles": [ { "kind": "soft", "label": "human", "pos": [0.5, 1.0], "radius": 0.25,
                               "path": [[0.0, 0.5, 1.0], [4.0, 0.5, -1.0]] } ] }"#,
            "t",
        )
        .unwrap()
    }

    #[test]
    fn live_extrapolates_the_latest_snapshot_and_keeps_the_posts() {
        let s = scene();
        let (feed, mut live) = Live::new(&s, 0.5);
        let mut out = Vec::new();
        live.obstacles_at(0.0, &mut out);
        assert_eq!(out.len(), 3);
        assert_eq!(out[0].pos_m, Vector2::new(0.5, 1.0));
        let walker = ObstacleView::new(
            Vector2::new(0.5, 0.0),
            Vector2::new(0.0, -0.5),
            0.25,
            ObstacleKind::Soft,
        );
        let bad = ObstacleView {
            pos_m: Vector2::new(f64::NAN, 0.0),
            ..walker
        };
        let dropped = feed.publish(ObstacleSnapshot {
            t_s: 2.0,
            obstacles: vec![walker, bad],
        });
        assert_eq!(dropped, 1);
        live.obstacles_at(2.2, &mut out);
        assert_eq!(out.len(), 3);
        assert!((out[0].pos_m - Vector2::new(0.5, -0.1)).norm() < 1e-12);
        assert_eq!(out[1].kind, ObstacleKind::Hard);
        // Carried along for at most 0.5 s.
        live.obstacles_at(10.0, &mut out);
        assert!((out[0].pos_m - Vector2::new(0.5, -0.25)).norm() < 1e-12);
        assert!((live.age_s(10.0).unwrap() - 8.0).abs() < 1e-12);
    }

    #[test]
    fn scripted_matches_the_scene_and_is_never_stale() {
        let s = scene();
        let mut src = Scripted::new(&s);
        let mut a = Vec::new();
        let mut b = Vec::new();
        src.obstacles_at(1.0, &mut a);
        obstacle_views(&s, 1.0, &mut b);
        assert_eq!(a, b);
        assert_eq!(src.age_s(1.0), None);
    }
}
