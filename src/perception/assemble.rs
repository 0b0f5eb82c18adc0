//! Points → scene: the pure half of perception. Maps each class's points to
//! arena metres, turns humans into soft and stands into hard obstacles, turns
//! the gate's points into two posts, builds a valid [`Scene`], and computes
//! its features and description with `crate::describe`. Every oddity (a point
//! off the arena, a truncated answer, a count that disagrees) becomes a
//! warning string, never a print. No I/O.
//!
//! Gate rule: Molmo is asked to point to each post of the gate. Two points are
//! the posts. One point is the gate's centre: the posts are put
//! `gate_width_m / 2` either side of it, perpendicular to start → goal. More
//! than two: the two farthest apart are the posts. A stand closer than
//! [`POST_MERGE_M`] to a post is that post (a gate built of stands), not an
//! obstacle.

use super::camera::CameraMap;
use super::image::FrameGeometry;
use super::points::{parse_answer, ParsedAnswer, PctPoint};
use super::{ObjectClass, PerceptionError, SceneSetup};
use crate::describe::{self, Features};
use crate::params::ObstacleKind;
use crate::scene::{Arena, Gate, Obstacle, Scene, Swarm};
use nalgebra::Vector2;
use serde::Serialize;

/// The most points one class's answer may hold: a room this tool flies holds
/// a few people and stands (and `max_tokens` leaves room for about 40
/// points); an answer with more is a model gone wrong, not a scene.
pub const MAX_POINTS_PER_ANSWER: usize = 100;

/// A stand this close to a gate post (m) is taken as the post itself.
pub const POST_MERGE_M: f64 = 0.15;

/// One class's answer, as the server gave it.
#[derive(Debug, Clone, Serialize)]
pub struct ClassAnswer {
    pub class: ObjectClass,
    pub prompt: String,
    pub answer: String,
    pub finish_reason: Option<String>,
}

/// One point Molmo gave, where it lands, and what became of it.
#[derive(Debug, Clone, Serialize)]
pub struct SeenPoint {
    pub class: ObjectClass,
    #[serde(flatten)]
    pub image: PctPoint,
    /// Arena (x, y) in metres; None when the camera map sends it nowhere.
    pub pos: Option<[f64; 2]>,
    /// `obstacle`, `gate post`, `gate centre`, or why it was ignored.
    pub used_as: String,
}

/// What perception saw, as a scene.
#[derive(Debug, Clone, Serialize)]
pub struct Perception {
    pub model: String,
    pub image: FrameGeometry,
    pub answers: Vec<ClassAnswer>,
    pub points: Vec<SeenPoint>,
    pub obstacles: Vec<Obstacle>,
    pub gate: Option<Gate>,
    pub scene: Scene,
    pub features: Features,
    pub description: String,
    pub warnings: Vec<String>,
}

/// Build the perception from the answers. Fails if an answer holds more
/// than [`MAX_POINTS_PER_ANSWER`] points (the server's fault: exit 3), or if
/// the setup itself is invalid (checked earlier by `SceneSetup::validate`).
pub fn assemble(
    model: &str,
    geometry: FrameGeometry,
    camera: &CameraMap,
    setup: &SceneSetup,
    answers: Vec<ClassAnswer>,
) -> Result<Perception, PerceptionError> {
    let mut warnings = Vec::new();
    let mut points = Vec::new();
    let (mut humans, mut stands, mut gate_pts) = (Vec::new(), Vec::new(), Vec::new());
    let a = &setup.arena;
    let inside =
        |p: [f64; 2]| p[0] >= a.min[0] && p[0] <= a.max[0] && p[1] >= a.min[1] && p[1] <= a.max[1];
    for ans in &answers {
        let parsed = parse_answer(&ans.answer);
        if parsed.points.len() > MAX_POINTS_PER_ANSWER {
            return Err(PerceptionError::Vlm(super::VlmError::TooManyPoints {
                class: ans.class.label().to_string(),
                points: parsed.points.len(),
                limit: MAX_POINTS_PER_ANSWER,
            }));
        }
        note_answer(ans, &parsed, setup, &mut warnings);
        for p in parsed.points {
            let mut pos = camera.to_arena(&geometry, p);
            let used_as = match pos {
                None => "ignored: the camera map sends it nowhere".to_string(),
                Some(q) if !inside(q) => {
                    format!("ignored: ({:.2}, {:.2}) m is off the arena", q[0], q[1])
                }
                Some(q) => {
                    let q = round_into(q, a);
                    pos = Some(q);
                    let idx = points.len();
                    match ans.class {
                        ObjectClass::Human => humans.push((idx, q)),
                        ObjectClass::Stand => stands.push((idx, q)),
                        ObjectClass::Gate => gate_pts.push((idx, q)),
                    }
                    "obstacle".to_string()
                }
            };
            if used_as.starts_with("ignored") {
                warnings.push(format!("a {} point {used_as}", ans.class.label()));
            }
            points.push(SeenPoint {
                class: ans.class,
                image: p,
                pos,
                used_as,
            });
        }
    }
    let gate = gate_from_points(&gate_pts, setup, &mut points, &mut warnings);
    let mut obstacles = Vec::new();
    for (_, q) in humans {
        obstacles.push(obstacle(
            ObstacleKind::Soft,
            ObjectClass::Human,
            q,
            setup.human_radius_m,
        ));
    }
    for (idx, q) in stands {
        let near_post = gate.as_ref().is_some_and(|g| {
            g.posts
                .iter()
                .any(|p| (Vector2::from(*p) - Vector2::from(q)).norm() < POST_MERGE_M)
        });
        if near_post {
            if let Some(sp) = points.get_mut(idx) {
                sp.used_as = "gate post (a stand at the gate)".into();
            }
            continue;
        }
        obstacles.push(obstacle(
            ObstacleKind::Hard,
            ObjectClass::Stand,
            q,
            setup.stand_radius_m,
        ));
    }
    let scene = Scene {
        version: 1,
        name: setup.name.clone(),
        arena: Arena {
            min: a.min,
            max: a.max,
            ceiling: a.ceiling,
        },
        altitude: setup.altitude_m,
        start: setup.start,
        goal: setup.goal,
        goal_path: None,
        gate: gate.clone(),
        swarm: Swarm {
            followers: setup.followers,
        },
        obstacles: obstacles.clone(),
    };
    scene.validate().map_err(|(field, message)| {
        PerceptionError::Args(format!(
            "the perceived scene is invalid: {field}: {message}"
        ))
    })?;
    let features = describe::features(&scene);
    let description = describe::description(&features);
    Ok(Perception {
        model: model.to_string(),
        image: geometry,
        answers,
        points,
        obstacles,
        gate,
        scene,
        features,
        description,
        warnings,
    })
}

/// Positions are kept to 0.1 mm (no float noise in scene files), inside the arena.
fn round_into(q: [f64; 2], a: &crate::scene::Arena) -> [f64; 2] {
    let r = |v: f64, lo: f64, hi: f64| ((v * 1e4).round() / 1e4).clamp(lo, hi);
    [r(q[0], a.min[0], a.max[0]), r(q[1], a.min[1], a.max[1])]
}

fn obstacle(kind: ObstacleKind, class: ObjectClass, pos: [f64; 2], radius: f64) -> Obstacle {
    Obstacle {
        kind,
        label: class.label().to_string(),
        pos,
        radius,
        path: None,
    }
}

fn note_answer(
    ans: &ClassAnswer,
    parsed: &ParsedAnswer,
    setup: &SceneSetup,
    warnings: &mut Vec<String>,
) {
    let what = format!("the answer to {:?}", ans.prompt);
    if ans.finish_reason.as_deref() == Some("length") {
        warnings.push(format!(
            "{what} was cut off at max_tokens ({}); using the {} point(s) that arrived",
            setup.max_tokens,
            parsed.points.len()
        ));
    } else if parsed.unclosed_tag {
        warnings.push(format!(
            "{what} holds an unclosed point tag; using its complete points"
        ));
    }
    if let Some(n) = parsed.stated_count {
        if n as usize != parsed.points.len() {
            warnings.push(format!(
                "{what} says {n} but gives {} distinct point(s); using the points",
                parsed.points.len()
            ));
        }
    }
    if parsed.points.is_empty() && !parsed.said_none && !ans.answer.trim().is_empty() {
        warnings.push(format!("{what} holds no point: {:?}", short(&ans.answer)));
    }
    if parsed.dropped > 0 {
        warnings.push(format!(
            "{what}: {} value(s) out of range or unpaired were dropped",
            parsed.dropped
        ));
    }
}

fn short(s: &str) -> String {
    let t = s.trim();
    match t.char_indices().nth(80) {
        Some((i, _)) => format!("{}…", &t[..i]),
        None => t.to_string(),
    }
}

/// The gate rule of the module doc; marks the points it uses.
fn gate_from_points(
    pts: &[(usize, [f64; 2])],
    setup: &SceneSetup,
    points: &mut [SeenPoint],
    warnings: &mut Vec<String>,
) -> Option<Gate> {
    let mut mark = |idx: usize, what: &str| {
        if let Some(p) = points.get_mut(idx) {
            p.used_as = what.to_string();
        }
    };
    let posts = match pts {
        [] => return None,
        [(i, c)] => {
            mark(*i, "gate centre");
            let dir = Vector2::from(setup.goal) - Vector2::from(setup.start);
            let n = dir.try_normalize(1e-9).map(|d| Vector2::new(-d.y, d.x))?;
            let c = Vector2::from(*c);
            let h = n * (setup.gate_width_m / 2.0);
            [c + h, c - h]
        }
        _ => {
            if pts.len() > 2 {
                warnings.push(format!(
                    "{} gate points; the two farthest apart are taken as its posts",
                    pts.len()
                ));
            }
            let mut best = (0, 1, -1.0);
            for (i, a) in pts.iter().enumerate() {
                for (j, b) in pts.iter().enumerate().skip(i + 1) {
                    let d = (Vector2::from(a.1) - Vector2::from(b.1)).norm();
                    if d > best.2 {
                        best = (i, j, d);
                    }
                }
            }
            let (a, b) = (pts.get(best.0)?, pts.get(best.1)?);
            for (k, (idx, _)) in pts.iter().enumerate() {
                mark(
                    *idx,
                    if k == best.0 || k == best.1 {
                        "gate post"
                    } else {
                        "ignored: not a post"
                    },
                );
            }
            [Vector2::from(a.1), Vector2::from(b.1)]
        }
    };
    let a = &setup.arena;
    let clamp = |p: Vector2<f64>| [p.x.clamp(a.min[0], a.max[0]), p.y.clamp(a.min[1], a.max[1])];
    let clamped = [clamp(posts[0]), clamp(posts[1])];
    if clamped != [[posts[0].x, posts[0].y], [posts[1].x, posts[1].y]] {
        warnings.push("a gate post fell off the arena and was moved onto its edge".into());
    }
    let gap = (Vector2::from(clamped[0]) - Vector2::from(clamped[1])).norm();
    if gap <= 2.0 * setup.post_radius_m {
        warnings.push(format!(
            "the gate's posts are {gap:.2} m apart, too close to pass: no gate"
        ));
        return None;
    }
    Some(Gate {
        posts: clamped,
        post_radius: setup.post_radius_m,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::SceneKind;
    use crate::perception::image::Crop;

    fn geometry() -> FrameGeometry {
        FrameGeometry {
            original_px: [1000, 1000],
            crop: Crop {
                x_px: 0,
                y_px: 0,
                width_px: 1000,
                height_px: 1000,
            },
            sent_px: [1000, 1000],
        }
    }

    #[test]
    fn an_answer_with_too_many_points_is_the_servers_fault() {
        // `n` distinct human points on a 10-wide grid.
        let points = |n: usize| -> String {
            (0..n)
                .map(|i| {
                    format!(
                        "<point x=\"{:.1}\" y=\"{:.1}\" alt=\"human\">human</point> ",
                        (i % 10) as f64 * 9.0 + 1.0,
                        (i / 10) as f64 * 8.0 + 1.0
                    )
                })
                .collect()
        };
        let setup = SceneSetup::new([-0.9, 0.0], [0.9, 0.0]);
        let camera = CameraMap::spanning(setup.arena.min, setup.arena.max);
        let answers = vec![ClassAnswer {
            class: ObjectClass::Human,
            prompt: "p".into(),
            answer: points(MAX_POINTS_PER_ANSWER + 1),
            finish_reason: Some("stop".into()),
        }];
        let err = assemble("m", geometry(), &camera, &setup, answers).unwrap_err();
        assert!(err.to_string().contains("101 points"), "{err}");
        assert_eq!(err.class(), crate::error::ErrorClass::External);
        // Under the cap the same grid is still a scene.
        let _ = run(&[(ObjectClass::Human, points(30).as_str())]);
    }

    fn run(answers: &[(ObjectClass, &str)]) -> Perception {
        let setup = SceneSetup::new([-0.9, 0.0], [0.9, 0.0]);
        let camera = CameraMap::spanning(setup.arena.min, setup.arena.max);
        let answers = answers
            .iter()
            .map(|(class, text)| ClassAnswer {
                class: *class,
                prompt: class.default_prompt().into(),
                answer: text.to_string(),
                finish_reason: Some("stop".into()),
            })
            .collect();
        assemble("m", geometry(), &camera, &setup, answers).unwrap()
    }

    #[test]
    fn humans_soft_stands_hard_mixed_and_mapped() {
        let p = run(&[
            (
                ObjectClass::Human,
                r#"<point x="25" y="50" alt="h">h</point>"#,
            ),
            (
                ObjectClass::Stand,
                r#"<point x="75" y="25" alt="s">s</point>"#,
            ),
            (ObjectClass::Gate, "There are none."),
        ]);
        assert_eq!(p.obstacles.len(), 2);
        assert_eq!(p.obstacles[0].kind, ObstacleKind::Soft);
        assert_eq!(p.obstacles[0].pos, [-0.5, 0.0]);
        assert_eq!(p.obstacles[0].radius, 0.25);
        assert_eq!(p.obstacles[1].kind, ObstacleKind::Hard);
        assert_eq!(p.obstacles[1].pos, [0.5, 0.5]);
        assert_eq!(p.features.kind, Some(SceneKind::Mixed));
        assert!(
            p.gate.is_none() && p.warnings.is_empty(),
            "{:?}",
            p.warnings
        );
    }

    #[test]
    fn two_gate_points_are_posts_and_stands_on_them_merge() {
        let p = run(&[
            (
                ObjectClass::Human,
                r#"<points x1="20" y1="50" x2="80" y2="50">h</points>"#,
            ),
            (
                ObjectClass::Stand,
                r#"<points x1="50" y1="20" x2="50.5" y2="80.5" x3="10" y3="10">s</points>"#,
            ),
            (
                ObjectClass::Gate,
                r#"<points x1="50" y1="20" x2="50" y2="80">g</points>"#,
            ),
        ]);
        let g = p.gate.clone().unwrap();
        for (post, want) in g.posts.iter().zip([[0.0, 0.6], [0.0, -0.6]]) {
            assert!(
                (post[0] - want[0]).abs() < 1e-12 && (post[1] - want[1]).abs() < 1e-12,
                "{post:?}"
            );
        }
        // Two stands were the posts; one stand and two humans remain.
        assert_eq!(p.obstacles.len(), 3);
        assert_eq!((p.features.before_gate, p.features.after_gate), (2, 1));
        assert!(
            p.points
                .iter()
                .filter(|q| q.used_as.starts_with("gate post"))
                .count()
                == 4
        );
    }

    #[test]
    fn one_gate_point_is_the_centre_across_the_path() {
        let p = run(&[(ObjectClass::Gate, r#"<point x="50" y="50">g</point>"#)]);
        let g = p.gate.unwrap();
        for (post, want) in g.posts.iter().zip([[0.0, 0.4], [0.0, -0.4]]) {
            assert!(
                (post[0] - want[0]).abs() < 1e-12 && (post[1] - want[1]).abs() < 1e-12,
                "{post:?}"
            );
        }
    }

    #[test]
    fn truncation_and_miscount_warn_and_off_arena_points_are_dropped() {
        let setup = SceneSetup::new([-0.9, 0.0], [0.9, 0.0]);
        let camera = CameraMap::Arena {
            min: [-2.0, -2.0],
            max: [2.0, 2.0],
        };
        let answers = vec![ClassAnswer {
            class: ObjectClass::Human,
            prompt: "Point to each human.".into(),
            answer: r#"Counting the <points x1="50" y1="50" x2="99" y2="50" x3="60" y3="6"#.into(),
            finish_reason: Some("length".into()),
        }];
        let p = assemble("m", geometry(), &camera, &setup, answers).unwrap();
        assert_eq!(p.obstacles.len(), 1);
        assert_eq!(p.points.len(), 2);
        assert!(p.points[1].used_as.contains("off the arena"));
        assert!(
            p.warnings
                .iter()
                .any(|w| w.contains("cut off at max_tokens")),
            "{:?}",
            p.warnings
        );
        assert!(p.scene.validate().is_ok());
    }
}
