//! The coverage grid of the retrieval database (docs/scenarios.md): the 40
//! designed scenarios — 15 static layouts × {hard, soft} plus 10 dynamic ones —
//! each as a concrete scene whose measured features are the scenario's
//! features, so descriptions come from `describe` exactly as for perceived
//! scenes. Also the provisional parameters used until the simulation-tuned
//! database lands. Pure: building the files is `commands::db`'s job.

use crate::describe::{self, Features, Spacing};
use crate::params::{ImpedanceParams, ObstacleKind, SceneKind};
use crate::scene::{Arena, Gate, Obstacle, Scene, Swarm};

/// One designed scenario: its id, the scene it is flown on and its features.
#[derive(Debug, Clone)]
pub struct Design {
    pub id: String,
    pub scene: Scene,
    pub features: Features,
}

/// A side of the gate in a layout: count and spacing.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Side {
    n: u32,
    spacing: Option<Spacing>,
}

const X_BEFORE_M: f64 = -0.9;
const X_AFTER_M: f64 = 0.9;
const HUMAN_RADIUS_M: f64 = 0.25;
const STAND_RADIUS_M: f64 = 0.10;

/// The 15 static layouts: 0–2 obstacles per side (at least one in all), two
/// obstacles either close or wide.
fn static_layouts() -> Vec<(Side, Side)> {
    let options = [
        Side {
            n: 0,
            spacing: None,
        },
        Side {
            n: 1,
            spacing: None,
        },
        Side {
            n: 2,
            spacing: Some(Spacing::Close),
        },
        Side {
            n: 2,
            spacing: Some(Spacing::Wide),
        },
    ];
    let mut out = Vec::new();
    for b in options {
        for a in options {
            if b.n + a.n > 0 {
                out.push((b, a));
            }
        }
    }
    out
}

fn side_tag(prefix: char, s: Side) -> String {
    let sp = match s.spacing {
        Some(Spacing::Close) => "c",
        Some(Spacing::Wide) => "w",
        None => "",
    };
    format!("{prefix}{}{sp}", s.n)
}

/// Positions of the obstacles on one side (x of that side's column).
fn side_positions(x: f64, s: Side) -> Vec<[f64; 2]> {
    match (s.n, s.spacing) {
        (0, _) => vec![],
        (1, _) => vec![[x, 0.25]],
        // 0.6 m apart: below the 1.2 m threshold of a 6 m arena.
        (_, Some(Spacing::Close)) => vec![[x, 0.35], [x, -0.25]],
        // ~1.36 m apart: above it.
        _ => vec![[x - 0.2, 0.75], [x + 0.2, -0.55]],
    }
}

fn obstacle(kind: ObstacleKind, pos: [f64; 2]) -> Obstacle {
    let (label, radius) = match kind {
        ObstacleKind::Soft => ("human", HUMAN_RADIUS_M),
        ObstacleKind::Hard => ("cylindrical stand", STAND_RADIUS_M),
    };
    Obstacle {
        kind,
        label: label.to_string(),
        pos,
        radius,
        path: None,
    }
}

/// The scene template every database scenario is flown in: a 6 × 4 m arena
/// (spacing threshold 1.2 m), start and goal on the x axis 1.7 m beyond the
/// obstacle columns so that even the widest formation (c = 0.9 m) stands clear
/// of a person at take-off and landing, a gate at x = 0.
pub fn base_scene(name: &str) -> Scene {
    Scene {
        version: 1,
        name: name.to_string(),
        arena: Arena {
            min: [-3.0, -2.0],
            max: [3.0, 2.0],
            ceiling: 2.5,
        },
        altitude: 1.0,
        start: [-2.6, 0.0],
        goal: [2.6, 0.0],
        goal_path: None,
        gate: Some(Gate {
            posts: [[0.0, 0.8], [0.0, -0.8]],
            post_radius: 0.05,
        }),
        swarm: Swarm { followers: 4 },
        obstacles: vec![],
    }
}

struct Spec {
    kind: SceneKind,
    before: Side,
    after: Side,
    moving: bool,
    moving_goal: bool,
}

fn build(spec: &Spec) -> Design {
    let mut id = format!(
        "{}-{}-{}",
        spec.kind,
        side_tag('b', spec.before),
        side_tag('a', spec.after)
    );
    if spec.moving {
        id.push_str("-mov");
    }
    if spec.moving_goal {
        id.push_str("-goal");
    }
    let mut scene = base_scene(&id);
    let positions: Vec<[f64; 2]> = side_positions(X_BEFORE_M, spec.before)
        .into_iter()
        .chain(side_positions(X_AFTER_M, spec.after))
        .collect();
    for (i, p) in positions.into_iter().enumerate() {
        let kind = match spec.kind {
            SceneKind::Hard => ObstacleKind::Hard,
            SceneKind::Soft => ObstacleKind::Soft,
            // Mixed: alternate, a human first.
            SceneKind::Mixed if i % 2 == 0 => ObstacleKind::Soft,
            SceneKind::Mixed => ObstacleKind::Hard,
        };
        scene.obstacles.push(obstacle(kind, p));
    }
    if spec.moving {
        // The first obstacle walks across the start→goal axis and stays there.
        if let Some(o) = scene.obstacles.first_mut() {
            let [x, y] = o.pos;
            o.path = Some(vec![[0.0, x, y], [6.0, x, -y - 0.6]]);
        }
    }
    if spec.moving_goal {
        scene.goal_path = Some(vec![[0.0, 2.6, 0.0], [8.0, 2.4, -1.0]]);
    }
    let features = describe::features(&scene);
    Design {
        id,
        scene,
        features,
    }
}

/// The 40 designed scenarios, in a stable order.
pub fn designs() -> Vec<Design> {
    let mut specs = Vec::new();
    for kind in [SceneKind::Hard, SceneKind::Soft] {
        for (before, after) in static_layouts() {
            specs.push(Spec {
                kind,
                before,
                after,
                moving: false,
                moving_goal: false,
            });
        }
    }
    let one = Side {
        n: 1,
        spacing: None,
    };
    let none = Side {
        n: 0,
        spacing: None,
    };
    let close = Side {
        n: 2,
        spacing: Some(Spacing::Close),
    };
    let wide = Side {
        n: 2,
        spacing: Some(Spacing::Wide),
    };
    let dynamic = [
        (SceneKind::Soft, one, none, true, false),
        (SceneKind::Soft, close, none, true, false),
        (SceneKind::Soft, wide, none, true, false),
        (SceneKind::Soft, none, one, true, false),
        (SceneKind::Soft, one, one, true, false),
        (SceneKind::Hard, one, none, true, false),
        (SceneKind::Hard, wide, none, true, false),
        (SceneKind::Hard, close, none, false, true),
        (SceneKind::Mixed, one, one, false, false),
        (SceneKind::Mixed, wide, none, true, false),
    ];
    for (kind, before, after, moving, moving_goal) in dynamic {
        specs.push(Spec {
            kind,
            before,
            after,
            moving,
            moving_goal,
        });
    }
    specs.iter().map(build).collect()
}

/// Parameters inside the Table 1 range of the scenario's kind, until the
/// simulation-tuned database replaces them: the middle of the paper's box,
/// a tighter formation where obstacles stand close, more damping per
/// obstacle and around moving ones.
pub fn provisional_params(f: &Features) -> ImpedanceParams {
    let n = f.before_gate + f.after_gate;
    let close = f.spacing_before == Some(Spacing::Close) || f.spacing_after == Some(Spacing::Close);
    let hard = f.kind == Some(SceneKind::Hard);
    let mut p = if hard {
        ImpedanceParams {
            mass: 1.2,
            stiffness: 8.5,
            damping: 3.8,
            force: 0.55,
            separation: 0.4,
        }
    } else {
        ImpedanceParams {
            mass: 5.0,
            stiffness: 0.5,
            damping: 1.4,
            force: 0.3,
            separation: 0.75,
        }
    };
    p.damping += if hard { 0.2 } else { 0.1 } * f64::from(n.min(4));
    if close {
        p.separation -= 0.1;
    }
    if f.moving || f.moving_goal {
        if hard {
            p.mass += 0.2;
        } else {
            p.mass += 1.0;
            p.force -= 0.05;
        }
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    #[test]
    fn forty_distinct_scenarios_with_measured_features() {
        let d = designs();
        assert_eq!(d.len(), 40);
        let ids: HashSet<_> = d.iter().map(|s| s.id.clone()).collect();
        assert_eq!(ids.len(), 40);
        let texts: HashSet<_> = d
            .iter()
            .map(|s| describe::description(&s.features))
            .collect();
        assert_eq!(texts.len(), 40, "descriptions must be distinct");
        let statics = d
            .iter()
            .filter(|s| !s.features.moving && !s.features.moving_goal);
        assert_eq!(
            statics
                .filter(|s| s.features.kind != Some(SceneKind::Mixed))
                .count(),
            30
        );
        for s in &d {
            s.scene.validate().unwrap();
            let p = provisional_params(&s.features);
            p.check(s.features.kind.unwrap().range_kind()).unwrap();
        }
    }

    #[test]
    fn layout_features_match_the_grid() {
        let d = designs();
        let hard_b2w_a1 = d.iter().find(|s| s.id == "hard-b2w-a1").unwrap();
        let f = hard_b2w_a1.features;
        assert_eq!((f.before_gate, f.after_gate), (2, 1));
        assert_eq!(f.spacing_before, Some(Spacing::Wide));
        let c = d.iter().find(|s| s.id == "soft-b0-a2c").unwrap();
        assert_eq!(c.features.spacing_after, Some(Spacing::Close));
        assert_eq!(c.features.kind, Some(SceneKind::Soft));
        let m = d.iter().find(|s| s.id == "mixed-b1-a1").unwrap();
        assert_eq!(m.features.kind, Some(SceneKind::Mixed));
        let g = d.iter().find(|s| s.id == "hard-b2c-a0-goal").unwrap();
        assert!(g.features.moving_goal && !g.features.moving);
    }
}
