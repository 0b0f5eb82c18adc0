//! The retrieved parameters shape the flight, in the direction the physics
//! of the link says. Each of m, k, d, F, c is moved from the low to the high
//! end of its Table 1 range (the others at the kind's example set) on two
//! 5 × 5 m rooms like the paper's real flights (a diagonal, two followers):
//! one with a person beside the way (soft parameters), one with a stand
//! (hard parameters). Every flight runs the full simulator (`flight::fly`).
//! The figures are measured here from the trajectory alone:
//! - `trail_m`: RMS of each follower's distance from its slot (leader +
//!   offset, as the mission recorded it) while the leader cruises;
//! - `radius_m`: mean follower–leader distance over the same samples;
//! - after the leader stops at the goal, the swarm hovers until every
//!   follower is within 1 cm of its slot and every drone still (the
//!   mission's settle stage with tight tolerances: the link's free response,
//!   seen whole, as in a step-response test); from the drones' measured
//!   positions, `overshoot_m`: how far a follower swings past its slot along
//!   the way the swarm was flying (largest); `settle_s`: how long until
//!   every follower stays within 1 cm + 10 % of its offset at the stop.
//!
//! Asserted, on both layouts unless said: a wider separation widens the
//! formation; a larger force coefficient makes followers trail more; stiffer
//! links trail less (hard layout); on the soft layout, heavier links settle
//! more slowly, more damping overshoots less and settles sooner, and stiffer
//! links settle sooner (the link's slowest decay rate, 0.10/s at k = 0.1
//! against 0.15/s at k = 0.9). `SWEEP_PRINT=1` prints the table (the
//! README's).
//!
//! Not asserted, because the mission does not show them (the table does):
//! - A soft link of the paper's box is slow (with k = 0.1 its slow mode
//!   decays in about 10 s, longer than the cruise): within one short flight
//!   its trail never builds up, so a stiffer soft link, which also lets the
//!   leader cruise faster (v ∝ √(k/m)), trails more here.
//! - Damping and mass on hard links: the leader's final approach slows it
//!   with a time constant of about 0.7 s, slow against a hard link's period
//!   (about 2.4 s / 2π), so a hard link follows it without overshoot and
//!   settles within the drones' own tracking either way (about 1.2 s).

use impedancegpt::flight::{fly, FlightConfig};
use impedancegpt::params::{ImpedanceParams, EXAMPLE_HARD, EXAMPLE_SOFT, HARD_RANGES, SOFT_RANGES};
use impedancegpt::scene::Scene;
use rayon::prelude::*;

/// A 5 × 5 m room, a diagonal from (−1.6, −1.6) to (1.6, 1.6), two
/// followers and one obstacle beside the way.
fn room(name: &str, obstacle: &str) -> Scene {
    let text = format!(
        r#"{{"version": 1, "name": "{name}",
  "arena": {{"min": [-2.5, -2.5], "max": [2.5, 2.5], "ceiling": 2.5}}, "altitude": 1.0,
  "start": [-1.6, -1.6], "goal": [1.6, 1.6], "swarm": {{"followers": 2}},
  "obstacles": [{obstacle}]}}"#
    );
    Scene::from_json_str(&text, name).expect("a valid room")
}

#[derive(Debug, Clone, Copy)]
struct Shape {
    time_s: f64,
    trail_m: f64,
    radius_m: f64,
    overshoot_m: f64,
    settle_s: f64,
}

/// The step-response protocol: after the leader stops at the goal the swarm
/// hovers until every follower's reference is within `STILL_M` of its slot
/// and every drone slower than `STILL_MPS` (the mission's settle stage, with
/// tolerances tight enough that a link swinging through its slot is not taken
/// for settled), so the link's free response is seen whole.
const STILL_M: f64 = 0.01;
const STILL_MPS: f64 = 0.01;

fn config() -> FlightConfig {
    let mut cfg = FlightConfig::default();
    cfg.mission.settle_tolerance_m = STILL_M;
    cfg.mission.settle_speed_mps = STILL_MPS;
    cfg
}

fn shape(scene: &Scene, p: ImpedanceParams) -> Shape {
    let f = fly(scene, p, &config()).expect("the mission sets up");
    assert!(f.succeeded(), "{}: {:?} with {p:?}", scene.name, f.failure);
    let traj = &f.outcome.trajectory;
    let lead = &traj.samples[0];
    let arrived = f.outcome.reached_goal_at_s.expect("reached");
    let [t0, _] = traj.cruise_s.expect("cruised");
    let err = |s: &impedancegpt::report::Sample| {
        s.slot_m
            .map(|o| (s.pos_m[0] - o[0]).hypot(s.pos_m[1] - o[1]))
    };
    // While cruising to the goal.
    let (mut sum2, mut rsum, mut n) = (0.0, 0.0, 0usize);
    for d in &traj.samples[1..] {
        for (s, l) in d.iter().zip(lead) {
            if s.t_s < t0 || s.t_s > arrived {
                continue;
            }
            if let Some(e) = err(s) {
                sum2 += e * e;
                rsum += (s.pos_m[0] - l.pos_m[0]).hypot(s.pos_m[1] - l.pos_m[1]);
                n += 1;
            }
        }
    }
    // The link's free response after the stop, read from the references the
    // controller commanded (the drones' own tracking error left out): how far
    // a reference swings past its slot along the way the swarm was flying,
    // and how long until it stays within `STILL_M` + 10 % of its offset at the
    // stop.
    let (a, b) = (scene.start, scene.goal);
    let len = (b[0] - a[0]).hypot(b[1] - a[1]);
    let dir = [(b[0] - a[0]) / len, (b[1] - a[1]) / len];
    let off =
        |s: &impedancegpt::report::Sample| s.slot_m.map(|o| [s.pos_m[0] - o[0], s.pos_m[1] - o[1]]);
    let (mut overshoot, mut settle) = (0.0f64, 0.0f64);
    for d in &traj.samples[1..] {
        let after: Vec<_> = d
            .iter()
            .filter(|s| s.t_s >= arrived)
            .filter_map(|s| off(s).map(|o| (s.t_s, o)))
            .collect();
        let Some((_, o0)) = after.first() else {
            continue;
        };
        let band = STILL_M + 0.1 * o0[0].hypot(o0[1]);
        let mut last_out = arrived;
        for (t, o) in &after {
            overshoot = overshoot.max(o[0] * dir[0] + o[1] * dir[1]);
            if o[0].hypot(o[1]) > band {
                last_out = *t;
            }
        }
        settle = settle.max(last_out - arrived);
    }
    Shape {
        time_s: arrived,
        trail_m: (sum2 / n.max(1) as f64).sqrt(),
        radius_m: rsum / n.max(1) as f64,
        overshoot_m: overshoot,
        settle_s: settle,
    }
}

const FIELDS: [&str; 5] = ["mass", "stiffness", "damping", "force", "separation"];

fn with(p: ImpedanceParams, field: &str, v: f64) -> ImpedanceParams {
    let mut q = p;
    match field {
        "mass" => q.mass = v,
        "stiffness" => q.stiffness = v,
        "damping" => q.damping = v,
        "force" => q.force = v,
        _ => q.separation = v,
    }
    q
}

fn range(kind: &str, field: &str) -> (f64, f64) {
    let r = if kind == "hard" {
        &HARD_RANGES
    } else {
        &SOFT_RANGES
    };
    let x = match field {
        "mass" => r.mass,
        "stiffness" => r.stiffness,
        "damping" => r.damping,
        "force" => r.force,
        _ => r.separation,
    };
    (x.min, x.max)
}

#[test]
fn each_parameter_moves_the_formation_the_way_the_physics_says() {
    let layouts = [
        (
            "soft",
            room(
                "room-5x5-person",
                r#"{"kind": "soft", "label": "human", "pos": [0.3, -0.6], "radius": 0.25}"#,
            ),
            EXAMPLE_SOFT,
        ),
        (
            "hard",
            room(
                "room-5x5-stand",
                r#"{"kind": "hard", "label": "cylindrical stand", "pos": [0.3, -0.4], "radius": 0.10}"#,
            ),
            EXAMPLE_HARD,
        ),
    ];
    let jobs: Vec<(
        &str,
        &Scene,
        &str,
        f64,
        f64,
        ImpedanceParams,
        ImpedanceParams,
    )> = layouts
        .iter()
        .flat_map(|(kind, scene, base)| {
            FIELDS.iter().map(move |f| {
                let (lo, hi) = range(kind, f);
                (
                    *kind,
                    scene,
                    *f,
                    lo,
                    hi,
                    with(*base, f, lo),
                    with(*base, f, hi),
                )
            })
        })
        .collect();
    let rows: Vec<_> = jobs
        .par_iter()
        .map(|(kind, scene, f, lo, hi, plo, phi)| {
            (*kind, *f, *lo, *hi, shape(scene, *plo), shape(scene, *phi))
        })
        .collect();
    if std::env::var_os("SWEEP_PRINT").is_some() {
        println!("| layout | parameter | low → high | time to goal (s) | trail RMS (m) | mean radius (m) | overshoot (m) | settle (s) |");
        println!("|---|---|---|---|---|---|---|---|");
        for (kind, f, lo, hi, a, b) in &rows {
            println!(
                "| {kind} | {f} | {lo} → {hi} | {:.1} → {:.1} | {:.3} → {:.3} | {:.3} → {:.3} | {:.3} → {:.3} | {:.2} → {:.2} |",
                a.time_s, b.time_s, a.trail_m, b.trail_m, a.radius_m, b.radius_m,
                a.overshoot_m, b.overshoot_m, a.settle_s, b.settle_s
            );
        }
    }
    let mut failures = Vec::new();
    for (kind, f, lo, hi, a, b) in &rows {
        let (ok, what) = match (*f, *kind) {
            ("separation", _) => (
                b.radius_m > a.radius_m,
                "a wider separation widens the formation",
            ),
            ("force", _) => (
                b.trail_m > a.trail_m,
                "a larger force coefficient trails more",
            ),
            ("stiffness", "hard") => (b.trail_m < a.trail_m, "stiffer links trail less"),
            ("mass", "soft") => (b.settle_s > a.settle_s, "heavier links settle more slowly"),
            ("stiffness", "soft") => (b.settle_s < a.settle_s, "stiffer links settle sooner"),
            ("damping", "soft") => (
                b.overshoot_m < a.overshoot_m && b.settle_s < a.settle_s,
                "more damping overshoots less and settles sooner",
            ),
            _ => continue,
        };
        if !ok {
            failures.push(format!(
                "{kind} {f} {lo} → {hi}: not so: {what} ({a:?} → {b:?})"
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
