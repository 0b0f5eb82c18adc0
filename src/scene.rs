//! Scene files (docs/scene.md): the arena, start, goal, gate, swarm size and
//! obstacles (with optional linear waypoint paths), parsed once and validated
//! at the edge with errors that name the field. Inside the program a [`Scene`]
//! is trusted: every number finite, radii positive, paths well formed. Also
//! owns the time queries on the scene (where an obstacle or the goal is at
//! time t). Reading the file is the only I/O here.

use crate::params::{ObstacleKind, SceneKind};
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The largest swarm a scene may ask for when flown on real drones.
pub const MAX_REAL_FOLLOWERS: u32 = 64;
/// The largest swarm accepted at all (simulation only beyond 64).
pub const MAX_SIM_FOLLOWERS: u32 = 4096;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    pub version: u32,
    pub name: String,
    pub arena: Arena,
    #[serde(default = "default_altitude")]
    pub altitude: f64,
    pub start: [f64; 2],
    pub goal: [f64; 2],
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goal_path: Option<Vec<[f64; 3]>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gate: Option<Gate>,
    pub swarm: Swarm,
    #[serde(default)]
    pub obstacles: Vec<Obstacle>,
}

fn default_altitude() -> f64 {
    1.0
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Arena {
    pub min: [f64; 2],
    pub max: [f64; 2],
    pub ceiling: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gate {
    pub posts: [[f64; 2]; 2],
    pub post_radius: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Swarm {
    pub followers: u32,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Obstacle {
    pub kind: ObstacleKind,
    pub label: String,
    pub pos: [f64; 2],
    pub radius: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path: Option<Vec<[f64; 3]>>,
}

/// A scene file that could not be read or is invalid. `field` is a JSON path
/// such as `obstacles[1].radius`.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("{path}: cannot read")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: not a valid scene file")]
    Json {
        path: String,
        #[source]
        source: serde_json::Error,
    },
    #[error("{path}: {field}: {message}")]
    Invalid {
        path: String,
        field: String,
        message: String,
    },
}

impl Scene {
    /// Read and validate a scene file.
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        let shown = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| SceneError::Io {
            path: shown.clone(),
            source,
        })?;
        Scene::from_json_str(&text, &shown)
    }

    /// Parse and validate scene JSON; `origin` names the source in errors.
    pub fn from_json_str(text: &str, origin: &str) -> Result<Scene, SceneError> {
        let scene: Scene = serde_json::from_str(text).map_err(|source| SceneError::Json {
            path: origin.to_string(),
            source,
        })?;
        scene
            .validate()
            .map_err(|(field, message)| SceneError::Invalid {
                path: origin.to_string(),
                field,
                message,
            })?;
        Ok(scene)
    }

    /// Every rule of docs/scene.md; the error is (field, message).
    pub fn validate(&self) -> Result<(), (String, String)> {
        let bad = |field: &str, message: String| Err((field.to_string(), message));
        if self.version != 1 {
            return bad("version", format!("must be 1, found {}", self.version));
        }
        if self.name.trim().is_empty() {
            return bad("name", "must not be empty".into());
        }
        finite2("arena.min", self.arena.min)?;
        finite2("arena.max", self.arena.max)?;
        finite("arena.ceiling", self.arena.ceiling)?;
        for axis in 0..2 {
            if self.arena.max[axis] <= self.arena.min[axis] {
                return bad(
                    "arena.max",
                    format!(
                        "must exceed arena.min on every axis ({:?} vs {:?})",
                        self.arena.max, self.arena.min
                    ),
                );
            }
        }
        finite("altitude", self.altitude)?;
        if self.altitude <= 0.0 || self.altitude >= self.arena.ceiling {
            return bad(
                "altitude",
                format!(
                    "{} must be above 0 and below arena.ceiling ({})",
                    self.altitude, self.arena.ceiling
                ),
            );
        }
        self.inside("start", self.start)?;
        self.inside("goal", self.goal)?;
        if let Some(path) = &self.goal_path {
            self.check_path("goal_path", path, self.goal)?;
        }
        if let Some(gate) = &self.gate {
            for (i, p) in gate.posts.iter().enumerate() {
                self.inside(&format!("gate.posts[{i}]"), *p)?;
            }
            finite("gate.post_radius", gate.post_radius)?;
            if gate.post_radius <= 0.0 {
                return bad("gate.post_radius", "must be > 0".into());
            }
            let d = (v2(gate.posts[0]) - v2(gate.posts[1])).norm();
            if d <= 2.0 * gate.post_radius {
                return bad("gate.posts", "the two posts overlap".into());
            }
        }
        if self.swarm.followers > MAX_SIM_FOLLOWERS {
            return bad(
                "swarm.followers",
                format!(
                    "{} is more than the simulator accepts ({MAX_SIM_FOLLOWERS})",
                    self.swarm.followers
                ),
            );
        }
        for (i, o) in self.obstacles.iter().enumerate() {
            let f = |name: &str| format!("obstacles[{i}].{name}");
            self.inside(&f("pos"), o.pos)?;
            finite(&f("radius"), o.radius)?;
            if o.radius <= 0.0 {
                return bad(&f("radius"), format!("must be > 0, found {}", o.radius));
            }
            if let Some(path) = &o.path {
                self.check_path(&f("path"), path, o.pos)?;
            }
        }
        Ok(())
    }

    /// Refuse swarms too large to fly on real drones.
    pub fn check_flyable(&self) -> Result<(), (String, String)> {
        if self.swarm.followers > MAX_REAL_FOLLOWERS {
            return Err((
                "swarm.followers".into(),
                format!(
                    "{} followers cannot fly for real (at most {MAX_REAL_FOLLOWERS}); use simulation",
                    self.swarm.followers
                ),
            ));
        }
        Ok(())
    }

    fn inside(&self, field: &str, p: [f64; 2]) -> Result<(), (String, String)> {
        finite2(field, p)?;
        let a = &self.arena;
        if p[0] < a.min[0] || p[0] > a.max[0] || p[1] < a.min[1] || p[1] > a.max[1] {
            return Err((
                field.to_string(),
                format!(
                    "({}, {}) is outside the arena [{}, {}] x [{}, {}]",
                    p[0], p[1], a.min[0], a.max[0], a.min[1], a.max[1]
                ),
            ));
        }
        Ok(())
    }

    fn check_path(
        &self,
        field: &str,
        path: &[[f64; 3]],
        first: [f64; 2],
    ) -> Result<(), (String, String)> {
        if path.is_empty() {
            return Err((
                field.into(),
                "must hold at least one [t, x, y] waypoint".into(),
            ));
        }
        let mut last_t = f64::NEG_INFINITY;
        for (j, w) in path.iter().enumerate() {
            let wf = format!("{field}[{j}]");
            for v in w {
                finite(&wf, *v)?;
            }
            if j == 0 && w[0] != 0.0 {
                return Err((
                    wf,
                    format!("the first waypoint's time must be 0, found {}", w[0]),
                ));
            }
            if w[0] <= last_t {
                return Err((wf, "waypoint times must be strictly increasing".into()));
            }
            last_t = w[0];
            self.inside(&wf, [w[1], w[2]])?;
        }
        let d = (Vector2::new(path[0][1], path[0][2]) - v2(first)).norm();
        if d > 1e-9 {
            return Err((
                format!("{field}[0]"),
                format!(
                    "the first waypoint ({}, {}) must equal the position at t = 0 ({}, {})",
                    path[0][1], path[0][2], first[0], first[1]
                ),
            ));
        }
        Ok(())
    }

    /// Where the goal is at time `t_s`.
    pub fn goal_at(&self, t_s: f64) -> Vector2<f64> {
        match &self.goal_path {
            Some(p) => path_at(p, t_s),
            None => v2(self.goal),
        }
    }

    /// Where obstacle `i` is at time `t_s`.
    pub fn obstacle_at(&self, i: usize, t_s: f64) -> Vector2<f64> {
        let o = &self.obstacles[i];
        match &o.path {
            Some(p) => path_at(p, t_s),
            None => v2(o.pos),
        }
    }

    /// The gate's centre (midpoint of the posts), if there is a gate.
    pub fn gate_center(&self) -> Option<Vector2<f64>> {
        self.gate
            .as_ref()
            .map(|g| (v2(g.posts[0]) + v2(g.posts[1])) * 0.5)
    }

    /// hard, soft or mixed, from the obstacles present (None when there are none).
    pub fn kind(&self) -> Option<SceneKind> {
        let hard = self.obstacles.iter().any(|o| o.kind == ObstacleKind::Hard);
        let soft = self.obstacles.iter().any(|o| o.kind == ObstacleKind::Soft);
        match (hard, soft) {
            (true, true) => Some(SceneKind::Mixed),
            (true, false) => Some(SceneKind::Hard),
            (false, true) => Some(SceneKind::Soft),
            (false, false) => None,
        }
    }

    /// Width of the arena along x (m).
    pub fn arena_width_m(&self) -> f64 {
        self.arena.max[0] - self.arena.min[0]
    }
}

/// Linear interpolation over `[t, x, y]` waypoints, held after the last one
/// (and before the first). The path must be non-empty (validated).
pub fn path_at(path: &[[f64; 3]], t_s: f64) -> Vector2<f64> {
    let first = path[0];
    if t_s <= first[0] {
        return Vector2::new(first[1], first[2]);
    }
    for w in path.windows(2) {
        let (a, b) = (w[0], w[1]);
        if t_s <= b[0] {
            let u = (t_s - a[0]) / (b[0] - a[0]);
            return Vector2::new(a[1] + u * (b[1] - a[1]), a[2] + u * (b[2] - a[2]));
        }
    }
    let last = path[path.len() - 1];
    Vector2::new(last[1], last[2])
}

/// `[x, y]` as a vector.
pub fn v2(p: [f64; 2]) -> Vector2<f64> {
    Vector2::new(p[0], p[1])
}

fn finite(field: &str, v: f64) -> Result<(), (String, String)> {
    if v.is_finite() {
        Ok(())
    } else {
        Err((
            field.to_string(),
            format!("must be a finite number, found {v}"),
        ))
    }
}

fn finite2(field: &str, p: [f64; 2]) -> Result<(), (String, String)> {
    finite(field, p[0])?;
    finite(field, p[1])
}

#[cfg(test)]
mod tests {
    use super::*;

    const EXAMPLE: &str = r#"{
      "version": 1, "name": "scenario-2-static-soft",
      "arena": { "min": [-2.0, -2.0], "max": [2.0, 2.0], "ceiling": 2.5 },
      "altitude": 1.0, "start": [-1.8, 1.5], "goal": [1.7, -1.3],
      "goal_path": [[0.0, 1.7, -1.3], [6.0, 1.2, -1.6]],
      "gate": { "posts": [[-0.12, 0.65], [-0.88, -0.65]], "post_radius": 0.05 },
      "swarm": { "followers": 2 },
      "obstacles": [
        { "kind": "hard", "label": "cylindrical stand", "pos": [-0.9, 1.5], "radius": 0.10 },
        { "kind": "soft", "label": "human", "pos": [0.5, 0.2], "radius": 0.25,
          "path": [[0.0, 0.5, 0.2], [4.0, 0.5, -0.8], [8.0, 0.1, -0.8]] }
      ]
    }"#;

    #[test]
    fn parses_the_spec_example() {
        let s = Scene::from_json_str(EXAMPLE, "ex").unwrap();
        assert_eq!(s.obstacles.len(), 2);
        assert_eq!(s.kind(), Some(SceneKind::Mixed));
        let p = s.obstacle_at(1, 2.0);
        assert!((p - Vector2::new(0.5, -0.3)).norm() < 1e-12);
        assert!((s.obstacle_at(1, 100.0) - Vector2::new(0.1, -0.8)).norm() < 1e-12);
        assert!((s.goal_at(3.0) - Vector2::new(1.45, -1.45)).norm() < 1e-12);
    }

    fn err_field(text: &str) -> String {
        match Scene::from_json_str(text, "t.json").unwrap_err() {
            SceneError::Invalid { field, .. } => field,
            e => format!("{:#}", anyhow::Error::from(e)),
        }
    }

    #[test]
    fn rejects_bad_fields_by_name() {
        let unknown = EXAMPLE.replace("\"altitude\"", "\"altitud\"");
        assert!(err_field(&unknown).contains("unknown field `altitud`"));
        let neg = EXAMPLE.replace("\"radius\": 0.25", "\"radius\": -0.25");
        assert_eq!(err_field(&neg), "obstacles[1].radius");
        let outside = EXAMPLE.replace("[-0.9, 1.5]", "[-2.9, 1.5]");
        assert_eq!(err_field(&outside), "obstacles[0].pos");
        let times = EXAMPLE.replace("[8.0, 0.1, -0.8]", "[3.0, 0.1, -0.8]");
        assert_eq!(err_field(&times), "obstacles[1].path[2]");
        let first = EXAMPLE.replace("[[0.0, 0.5, 0.2]", "[[0.0, 0.4, 0.2]");
        assert_eq!(err_field(&first), "obstacles[1].path[0]");
        let version = EXAMPLE.replace("\"version\": 1", "\"version\": 2");
        assert_eq!(err_field(&version), "version");
        let huge = EXAMPLE.replace("\"ceiling\": 2.5", "\"ceiling\": 1e400");
        assert!(err_field(&huge).contains("not a valid scene"));
    }
}
