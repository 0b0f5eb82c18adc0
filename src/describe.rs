//! Scene → features → canonical description. The one function that turns
//! structured features into the text that is embedded, used both to build the
//! database (scenarios.json) and to describe perceived or loaded scenes, so a
//! scene whose features match a scenario retrieves it at distance ~0.
//! Counting, before/after the gate and spacing follow docs/scene.md. Pure.

use crate::params::{ObstacleKind, SceneKind};
use crate::scene::{v2, Obstacle, Scene};
use serde::{Deserialize, Serialize};

/// How the obstacles on one side of the gate are spaced.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Spacing {
    Close,
    Wide,
}

/// The structured features of a scene (docs/scenarios.md `features`).
/// `moving_goal` extends the spec's set so that a moving-goal scenario can be
/// told apart from a static one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Features {
    /// hard, soft, mixed; None (JSON null) when the scene has no obstacles.
    pub kind: Option<SceneKind>,
    pub before_gate: u32,
    pub after_gate: u32,
    pub spacing_before: Option<Spacing>,
    pub spacing_after: Option<Spacing>,
    pub moving: bool,
    #[serde(default)]
    pub moving_goal: bool,
}

/// The spacing threshold: 20 % of the arena's width (0.4 m for a 2 m arena).
pub fn spacing_threshold_m(arena_width_m: f64) -> f64 {
    0.2 * arena_width_m
}

/// Features of a scene from its ground truth at t = 0.
pub fn features(scene: &Scene) -> Features {
    let start = v2(scene.start);
    let axis = v2(scene.goal) - start;
    // Projection of a point on the start→goal line (unnormalised: only order matters).
    let proj = |p: nalgebra::Vector2<f64>| (p - start).dot(&axis);
    let gate_proj = scene.gate_center().map(proj);
    let mut before = Vec::new();
    let mut after = Vec::new();
    for o in &scene.obstacles {
        let p = v2(o.pos);
        match gate_proj {
            Some(g) if proj(p) >= g => after.push(p),
            _ => before.push(p),
        }
    }
    let threshold = spacing_threshold_m(scene.arena_width_m());
    let spacing = |side: &[nalgebra::Vector2<f64>]| -> Option<Spacing> {
        if side.len() < 2 {
            return None;
        }
        let mut min_d = f64::INFINITY;
        for (i, a) in side.iter().enumerate() {
            for b in &side[i + 1..] {
                min_d = min_d.min((a - b).norm());
            }
        }
        Some(if min_d > threshold {
            Spacing::Wide
        } else {
            Spacing::Close
        })
    };
    Features {
        kind: scene.kind(),
        before_gate: before.len() as u32,
        after_gate: after.len() as u32,
        spacing_before: spacing(&before),
        spacing_after: spacing(&after),
        moving: scene.obstacles.iter().any(|o| o.path.is_some()),
        moving_goal: scene.goal_path.is_some(),
    }
}

/// What was seen of a scene when it was described: its features and its
/// obstacles (the `observed` object of docs/json.md, features flattened). Built
/// from a scene's ground truth or from what perception saw; the same value
/// whichever command asks.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Observed {
    #[serde(flatten)]
    pub features: Features,
    pub obstacles: Vec<ObservedObstacle>,
}

/// One obstacle as seen: its kind, label and position in arena metres.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ObservedObstacle {
    pub kind: ObstacleKind,
    pub label: String,
    pub pos: [f64; 2],
}

impl Observed {
    /// The features (already computed) and these obstacles.
    pub fn new(features: Features, obstacles: &[Obstacle]) -> Observed {
        Observed {
            features,
            obstacles: obstacles
                .iter()
                .map(|o| ObservedObstacle {
                    kind: o.kind,
                    label: o.label.clone(),
                    pos: o.pos,
                })
                .collect(),
        }
    }

    /// A scene's ground truth at t = 0.
    pub fn of_scene(scene: &Scene) -> Observed {
        Observed::new(features(scene), &scene.obstacles)
    }
}

/// The noun for `n` obstacles of a scene of this kind.
fn noun(kind: Option<SceneKind>, n: u32) -> &'static str {
    match (kind, n == 1) {
        (Some(SceneKind::Hard), true) => "cylindrical stand",
        (Some(SceneKind::Hard), false) => "cylindrical stands",
        (Some(SceneKind::Soft), true) => "human",
        (Some(SceneKind::Soft), false) => "humans",
        (_, true) => "obstacle",
        (_, false) => "obstacles",
    }
}

fn side(kind: Option<SceneKind>, n: u32, where_: &str) -> String {
    if n == 0 {
        format!("no obstacles {where_} the gate")
    } else {
        format!("{n} {} {where_} the gate", noun(kind, n))
    }
}

fn spacing_sentence(
    kind: Option<SceneKind>,
    spacing: Option<Spacing>,
    where_: &str,
) -> Option<String> {
    spacing.map(|s| {
        let how = match s {
            Spacing::Close => "closely",
            Spacing::Wide => "widely",
        };
        format!("The {} {where_} the gate are {how} spaced.", noun(kind, 2))
    })
}

/// The canonical description of a set of features: the text that is embedded.
/// It follows the paper's phrasing ("There are 4 hard obstacles: 2 before the
/// gate and 2 after the gate. The obstacles are closely spaced.") so that
/// free-text queries in that style land near the right scenario; the wording
/// was chosen by comparing retrieval of paraphrased queries across styles.
pub fn description(f: &Features) -> String {
    let total = f.before_gate + f.after_gate;
    let mut parts = Vec::new();
    if total == 0 {
        parts.push("There are no obstacles in the arena.".to_string());
    } else {
        let (is, s) = if total == 1 { ("is", "") } else { ("are", "s") };
        let kind = match f.kind {
            Some(SceneKind::Hard) => "hard",
            Some(SceneKind::Soft) => "soft",
            Some(SceneKind::Mixed) => "mixed",
            None => "unknown",
        };
        let what = match f.kind {
            Some(SceneKind::Hard) => "inanimate",
            Some(SceneKind::Soft) => "alive",
            _ => "humans and cylindrical stands",
        };
        parts.push(format!(
            "There {is} {total} {kind} obstacle{s} ({what}): {} and {}.",
            side(f.kind, f.before_gate, "before"),
            side(f.kind, f.after_gate, "after")
        ));
        parts.extend(spacing_sentence(f.kind, f.spacing_before, "before"));
        parts.extend(spacing_sentence(f.kind, f.spacing_after, "after"));
    }
    if f.moving {
        parts.push(
            match f.kind {
                Some(SceneKind::Soft) => "The humans are walking.",
                Some(SceneKind::Hard) => "The cylindrical stands are moving.",
                _ => "Some obstacles are moving.",
            }
            .to_string(),
        );
    }
    if f.moving_goal {
        parts.push("The goal is moving.".to_string());
    }
    parts.join(" ")
}

/// The kind an obstacle label most likely means, for perception: humans and
/// people are soft, everything else (stands, cylinders, boxes) is hard.
pub fn kind_of_label(label: &str) -> ObstacleKind {
    let l = label.to_ascii_lowercase();
    let alive = [
        "human",
        "person",
        "people",
        "man",
        "woman",
        "child",
        "pedestrian",
    ];
    if alive.iter().any(|w| l.contains(w)) {
        ObstacleKind::Soft
    } else {
        ObstacleKind::Hard
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(obstacles: &str, gate: bool) -> Scene {
        let gate = if gate {
            r#""gate": { "posts": [[0.0, 0.4], [0.0, -0.4]], "post_radius": 0.05 },"#
        } else {
            ""
        };
        let text = format!(
            r#"{{ "version": 1, "name": "t",
            "arena": {{ "min": [-1.0, -1.0], "max": [1.0, 1.0], "ceiling": 2.0 }},
            "start": [-0.9, 0.0], "goal": [0.9, 0.0], {gate}
            "swarm": {{ "followers": 2 }}, "obstacles": [{obstacles}] }}"#
        );
        Scene::from_json_str(&text, "t").unwrap()
    }

    const H: &str = r#"{ "kind": "soft", "label": "human", "radius": 0.2, "pos": "#;
    const S: &str = r#"{ "kind": "hard", "label": "stand", "radius": 0.1, "pos": "#;

    #[test]
    fn counts_sides_and_spacing() {
        let s = scene(
            &format!("{H}[-0.5, 0.3] }}, {H}[-0.5, -0.3] }}, {H}[0.5, 0.0] }}"),
            true,
        );
        let f = features(&s);
        assert_eq!(f.kind, Some(SceneKind::Soft));
        assert_eq!((f.before_gate, f.after_gate), (2, 1));
        // 0.6 m apart > 0.4 m threshold.
        assert_eq!(f.spacing_before, Some(Spacing::Wide));
        assert_eq!(f.spacing_after, None);
        assert_eq!(
            description(&f),
            "There are 3 soft obstacles (alive): 2 humans before the gate and 1 human after the gate. \
             The humans before the gate are widely spaced."
        );
        let close = scene(&format!("{S}[0.5, 0.1] }}, {S}[0.6, -0.1] }}"), true);
        let f = features(&close);
        assert_eq!((f.before_gate, f.after_gate), (0, 2));
        assert_eq!(f.spacing_after, Some(Spacing::Close));
        assert!(description(&f)
            .starts_with("There are 2 hard obstacles (inanimate): no obstacles before"));
    }

    #[test]
    fn no_gate_means_before_and_mixed_is_mixed() {
        let s = scene(&format!("{S}[0.5, 0.1] }}, {H}[-0.5, 0.0] }}"), false);
        let f = features(&s);
        assert_eq!((f.before_gate, f.after_gate), (2, 0));
        assert_eq!(f.kind, Some(SceneKind::Mixed));
        let empty = features(&scene("", true));
        assert_eq!(description(&empty), "There are no obstacles in the arena.");
    }

    #[test]
    fn distinct_features_give_distinct_text() {
        let mut seen = std::collections::HashSet::new();
        for kind in [SceneKind::Hard, SceneKind::Soft, SceneKind::Mixed] {
            for b in 0..3u32 {
                for a in 0..3u32 {
                    for moving in [false, true] {
                        let sp = |n| (n >= 2).then_some(Spacing::Close);
                        let f = Features {
                            kind: Some(kind),
                            before_gate: b,
                            after_gate: a,
                            spacing_before: sp(b),
                            spacing_after: sp(a),
                            moving,
                            moving_goal: false,
                        };
                        if a + b > 0 {
                            assert!(seen.insert(description(&f)));
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn labels_map_to_kinds() {
        assert_eq!(kind_of_label("Human"), ObstacleKind::Soft);
        assert_eq!(kind_of_label("cylindrical stand"), ObstacleKind::Hard);
    }
}
