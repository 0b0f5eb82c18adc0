//! The whole mission on seeded random layouts (`impedancegpt::scenegen`) in
//! the full simulator (`flight::fly`: cf2x model, onboard PID and commander,
//! pyb physics at 240 Hz, setpoints at 48 Hz, contacts at every physics
//! step), with the parameters the real retrieval pipeline picks: each scene
//! is described (`describe`), embedded with the real model and matched
//! against scenarios.json. Every flight must reach the goal without a
//! contact, keep every drone ≥ 0.3 m from every person's body, and keep
//! every drone's centre inside the arena.
//!
//! 200 layouts × {2, 4} followers by default; `MISSION_LAYOUTS=N` runs more
//! (`MISSION_SEED0=S` starts at another seed). `MISSION_DUMP=DIR` writes the
//! scene, trajectory CSV and top-down plot of every failed flight there (of
//! every flight with `MISSION_DUMP_ALL=1`). Also reported, not asserted: how
//! far the furthest follower was from its slot when the swarm landed.

use impedancegpt::control::ControlConfig;
use impedancegpt::describe;
use impedancegpt::flight::{fly, Flight, FlightConfig};
use impedancegpt::params::ImpedanceParams;
use impedancegpt::params::ObstacleKind;
use impedancegpt::rag::db::Database;
use impedancegpt::rag::embed::Embedder;
use impedancegpt::rag::{index, model, retrieve};
use impedancegpt::report;
use impedancegpt::scene::Scene;
use impedancegpt::scenegen::random_layout;
use rayon::prelude::*;
use std::collections::HashMap;
use std::path::Path;

#[path = "support/env.rs"]
mod env;
#[path = "support/gate.rs"]
mod gate_check;
use env::env_u64;
use gate_check::missed_gate;

/// A follower lands this close to its formation slot when the slot is clear
/// (m), in all but `LANDING_MISS_FRAC` of the flights; none lands further
/// than `LANDING_SLOT_MAX_M` from it. (The misses measured: a follower
/// crowded against the fence by its neighbours, mostly where the goal moves
/// and the ring was placed for where the goal started. Since a shrunk ring
/// keeps its own spacing, 10 of the six seed sets' 3400 flights miss, the
/// furthest by 0.84 m: the bounds were 2 % and 1.5 m before.)
const LANDING_SLOT_M: f64 = 0.15;
const LANDING_MISS_FRAC: f64 = 0.01;
const LANDING_SLOT_MAX_M: f64 = 1.0;

/// Retrieved parameters and scenario id for each distinct description.
fn retrieve_all(descriptions: &[&str]) -> HashMap<String, (ImpedanceParams, String)> {
    let db_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios.json");
    let text = std::fs::read_to_string(&db_path).expect("scenarios.json is readable");
    let db = Database::from_json_str(&text, "scenarios.json").expect("the database is valid");
    let files = model::resolve(None).unwrap_or_else(|e| panic!("{e}"));
    let embedder = Embedder::load(&files).unwrap_or_else(|e| panic!("{e}"));
    let idx = index::build_index(&db, &text, "scenarios.json", &embedder, None)
        .unwrap_or_else(|e| panic!("{e}"));
    let mut out = HashMap::new();
    for d in descriptions {
        if out.contains_key(*d) {
            continue;
        }
        let e = embedder.embed(d).expect("the description embeds");
        let r = retrieve::retrieve(&db, &idx, &e.vector, 1).expect("retrieval succeeds");
        let id = db.scenarios[r.scenario].id.clone();
        out.insert(d.to_string(), (r.params, id));
    }
    out
}

/// How far the furthest airborne drone centre got outside the arena (m; ≤ 0
/// when every one stayed inside).
fn arena_excursion_m(scene: &Scene, f: &Flight) -> f64 {
    let a = &scene.arena;
    let mut worst = f64::NEG_INFINITY;
    for samples in &f.outcome.trajectory.samples {
        for s in samples {
            if s.pos_m[2] <= report::AIRBORNE_MIN_Z_M {
                continue;
            }
            let (x, y) = (s.pos_m[0], s.pos_m[1]);
            let out = (a.min[0] - x)
                .max(x - a.max[0])
                .max(a.min[1] - y)
                .max(y - a.max[1]);
            worst = worst.max(out);
        }
    }
    worst
}

struct Run {
    name: String,
    scene: Scene,
    scenario: String,
    flight: Flight,
    excursion_m: f64,
    off_slot_m: f64,
    /// Landing slots that were not clear (outside the fence, on an obstacle).
    blocked_slots: usize,
}

/// How far the furthest follower was from its formation slot where it
/// touched down (the offset from the leader the mission recorded at the
/// last cruising sample, laid from where the leader touched down), over the
/// slots that were clear there: inside the geofence and
/// clear of every obstacle's surface by 0.3 m (a person) or the hard margin
/// (a stand, a post). Slots that were not clear are counted apart. Measured
/// from the trajectory and the scene alone.
fn off_slot_at_landing_m(scene: &Scene, f: &Flight) -> (f64, usize) {
    let cfg = ControlConfig::default();
    let samples = &f.outcome.trajectory.samples;
    let Some(k) = samples
        .iter()
        .skip(1)
        .filter_map(|d| d.iter().rposition(|s| s.slot_m.is_some()))
        .min()
    else {
        return (0.0, 0);
    };
    // The leader then and where it touched down: the swarm lands one
    // onboard-integral pull on from where it was held, so the slot is laid
    // from the leader's touchdown.
    let (Some(then), Some(down)) = (samples[0].get(k), samples[0].last()) else {
        return (0.0, 0);
    };
    let t = down.t_s;
    let moved = [down.pos_m[0] - then.pos_m[0], down.pos_m[1] - then.pos_m[1]];
    let m = cfg.geofence_margin_m;
    let a = &scene.arena;
    let inside =
        |p: [f64; 2]| (0..2).all(|i| p[i] >= a.min[i] + m - 1e-9 && p[i] <= a.max[i] - m + 1e-9);
    let need = |kind: ObstacleKind| match kind {
        ObstacleKind::Soft => 0.3,
        ObstacleKind::Hard => cfg.margin_hard_m,
    };
    let bodies = bodies_at(scene, t);
    let clear = |p: [f64; 2]| {
        bodies
            .iter()
            .all(|(c, r, kind)| (p[0] - c[0]).hypot(p[1] - c[1]) - r >= need(*kind))
    };
    let (mut worst, mut blocked) = (0.0f64, 0);
    for d in &samples[1..] {
        let Some(slot) = d.get(k).and_then(|s| s.slot_m) else {
            continue;
        };
        let slot = [slot[0] + moved[0], slot[1] + moved[1]];
        // Where it touched down: its last sample.
        let Some(s) = d.last() else { continue };
        if inside(slot) && clear(slot) {
            worst = worst.max((s.pos_m[0] - slot[0]).hypot(s.pos_m[1] - slot[1]));
        } else {
            blocked += 1;
        }
    }
    (worst, blocked)
}

/// Every obstacle at time `t_s` and the gate's posts (as stands): centre,
/// radius, kind. From the scene alone.
fn bodies_at(scene: &Scene, t_s: f64) -> Vec<([f64; 2], f64, ObstacleKind)> {
    let mut bodies: Vec<_> = (0..scene.obstacles.len())
        .map(|i| {
            let p = scene.obstacle_at(i, t_s);
            (
                [p.x, p.y],
                scene.obstacles[i].radius,
                scene.obstacles[i].kind,
            )
        })
        .collect();
    if let Some(g) = &scene.gate {
        bodies.extend(
            g.posts
                .iter()
                .map(|p| (*p, g.post_radius, ObstacleKind::Hard)),
        );
    }
    bodies
}

/// The smallest clearance of any follower's take-off position (its first
/// sample) from a person's body, and from a stand's or post's surface
/// (∞ when there is none of that kind).
fn takeoff_clearance_m(scene: &Scene, f: &Flight) -> (f64, f64) {
    let (mut soft, mut hard) = (f64::INFINITY, f64::INFINITY);
    let bodies = bodies_at(scene, 0.0);
    for d in &f.outcome.trajectory.samples[1..] {
        let Some(s) = d.first() else { continue };
        for (c, r, kind) in &bodies {
            let clear = (s.pos_m[0] - c[0]).hypot(s.pos_m[1] - c[1]) - r;
            match kind {
                ObstacleKind::Soft => soft = soft.min(clear),
                ObstacleKind::Hard => hard = hard.min(clear),
            }
        }
    }
    (soft, hard)
}

fn dump(dir: &str, r: &Run) {
    let base = Path::new(dir).join(&r.name);
    let _ = std::fs::create_dir_all(dir);
    if let Err(e) = report::write_csv(&base.with_extension("csv"), &r.flight.outcome.trajectory) {
        eprintln!("{}: cannot write the CSV: {e}", r.name);
    }
    if let Ok(text) = serde_json::to_string_pretty(&r.scene) {
        let _ = std::fs::write(base.with_extension("json"), text);
    }
    let (svg, png) = (base.with_extension("svg"), base.with_extension("png"));
    if let Err(e) =
        report::plot_top_down(&r.scene, &r.flight.outcome.trajectory, &r.name, &svg, &png)
    {
        eprintln!("{}: cannot plot: {e}", r.name);
    }
}

fn min_of(runs: &[Run], g: impl Fn(&Run) -> Option<f64>) -> Option<(f64, &str)> {
    runs.iter()
        .filter_map(|r| g(r).map(|v| (v, r.name.as_str())))
        .min_by(|a, b| a.0.total_cmp(&b.0))
}

fn max_of(runs: &[Run], g: impl Fn(&Run) -> Option<f64>) -> Option<(f64, &str)> {
    runs.iter()
        .filter_map(|r| g(r).map(|v| (v, r.name.as_str())))
        .max_by(|a, b| a.0.total_cmp(&b.0))
}

#[test]
fn random_missions_with_retrieved_parameters_succeed() {
    let layouts = env_u64("MISSION_LAYOUTS", 200);
    let seed0 = env_u64("MISSION_SEED0", 0);
    let scenes: Vec<Scene> = (seed0..seed0 + layouts)
        .flat_map(|seed| [2u32, 4].map(|n| random_layout(seed, n)))
        .collect();
    let descriptions: Vec<String> = scenes
        .iter()
        .map(|s| describe::description(&describe::features(s)))
        .collect();
    let refs: Vec<&str> = descriptions.iter().map(String::as_str).collect();
    let retrieved = retrieve_all(&refs);
    let runs: Vec<Run> = scenes
        .into_par_iter()
        .zip(descriptions.into_par_iter())
        .enumerate()
        .map(|(i, (scene, d))| {
            let (params, scenario) = retrieved[&d].clone();
            // Start jitter, reproducible per layout and size: 2·seed + 1 for
            // 2 followers, 2·seed + 2 for 4, whatever MISSION_SEED0 is.
            let cfg = FlightConfig {
                seed: 2 * seed0 + i as u64 + 1,
                ..FlightConfig::default()
            };
            let flight = fly(&scene, params, &cfg).unwrap_or_else(|e| {
                // The layout that could not be set up, to fly it again.
                if let Ok(dir) = std::env::var("MISSION_DUMP") {
                    let _ = std::fs::create_dir_all(&dir);
                    if let Ok(text) = serde_json::to_string_pretty(&scene) {
                        let name = format!("{}-n{}.json", scene.name, scene.swarm.followers);
                        let _ = std::fs::write(Path::new(&dir).join(name), text);
                    }
                }
                panic!(
                    "{}-n{} ({scenario}): the mission sets up: {e}",
                    scene.name, scene.swarm.followers
                )
            });
            let excursion_m = arena_excursion_m(&scene, &flight);
            let (off_slot_m, blocked_slots) = off_slot_at_landing_m(&scene, &flight);
            Run {
                name: format!("{}-n{}", scene.name, scene.swarm.followers),
                scene,
                scenario,
                flight,
                excursion_m,
                off_slot_m,
                blocked_slots,
            }
        })
        .collect();

    let mut failures = Vec::new();
    for r in &runs {
        let m = &r.flight.metrics;
        let mut why = Vec::new();
        if let Some(f) = &r.flight.failure {
            why.push(f.clone());
        }
        if m.collisions > 0 {
            why.push(format!("{} collisions", m.collisions));
        }
        if let Some(c) = m.min_clearance_soft_m.filter(|c| *c < 0.3) {
            why.push(format!("{c:.3} m from a person's body"));
        }
        if std::env::var("MISSION_DUMP_ALL").is_ok() {
            if let Ok(dir) = std::env::var("MISSION_DUMP") {
                dump(&dir, r);
            }
        }
        if r.excursion_m > 0.0 {
            why.push(format!("{:.3} m outside the arena", r.excursion_m));
        }
        why.extend(missed_gate(&r.scene, &r.flight));
        let (soft, hard) = takeoff_clearance_m(&r.scene, &r.flight);
        let hard_margin = ControlConfig::default().margin_hard_m;
        if soft < 0.3 || hard < hard_margin - 1e-9 {
            why.push(format!(
                "took off {soft:.3} m from a person's body, {hard:.3} m from a stand"
            ));
        }
        if r.off_slot_m > LANDING_SLOT_MAX_M {
            why.push(format!(
                "a follower landed {:.3} m from its clear slot",
                r.off_slot_m
            ));
        }
        if !why.is_empty() {
            failures.push(format!(
                "{} ({}, {} obstacles): {}",
                r.name,
                r.scenario,
                r.scene.obstacles.len(),
                why.join("; ")
            ));
            if let Ok(dir) = std::env::var("MISSION_DUMP") {
                dump(&dir, r);
            }
        }
    }
    let show = |x: Option<(f64, &str)>, unit: &str| {
        x.map_or("none".to_string(), |(v, n)| format!("{v:.3} {unit} ({n})"))
    };
    let m = |r: &Run| r.flight.metrics.clone();
    eprintln!(
        "random missions: {}/{} succeeded ({:.1} %)",
        runs.len() - failures.len(),
        runs.len(),
        100.0 * (runs.len() - failures.len()) as f64 / runs.len().max(1) as f64
    );
    eprintln!(
        "  min clearance: hard {}, soft {}; min drone distance {}",
        show(min_of(&runs, |r| m(r).min_clearance_hard_m), "m"),
        show(min_of(&runs, |r| m(r).min_clearance_soft_m), "m"),
        show(min_of(&runs, |r| m(r).min_drone_distance_m), "m"),
    );
    eprintln!(
        "  peak horizontal speed: leader {}, followers {}; slowest flight {}; furthest out of the arena {}",
        show(max_of(&runs, |r| Some(m(r).max_speed_leader_mps)), "m/s"),
        show(max_of(&runs, |r| Some(m(r).max_speed_followers_mps)), "m/s"),
        show(max_of(&runs, |r| m(r).time_to_goal_s), "s to the goal"),
        show(max_of(&runs, |r| Some(r.excursion_m)), "m"),
    );
    let mut times: Vec<f64> = runs
        .iter()
        .filter_map(|r| r.flight.metrics.time_to_goal_s)
        .collect();
    times.sort_by(f64::total_cmp);
    if !times.is_empty() {
        eprintln!(
            "  time to the goal: mean {:.2} s, median {:.2} s, 90th percentile {:.2} s ({} flights)",
            times.iter().sum::<f64>() / times.len() as f64,
            times[times.len() / 2],
            times[(times.len() * 9 / 10).min(times.len() - 1)],
            times.len()
        );
    }
    let apart = |m: f64| runs.iter().filter(|r| r.off_slot_m > m).count();
    eprintln!(
        "  follower furthest from its (clear) slot at landing: {}; flights that landed with a follower \
         off its slot by > 0.3 m: {}, > 1 m: {}, > 2 m: {}",
        show(max_of(&runs, |r| Some(r.off_slot_m)), "m"),
        apart(0.3),
        apart(1.0),
        apart(2.0),
    );
    eprintln!(
        "  landing slots not clear (outside the fence or on an obstacle): {} in {} flights; \
         flights with a clear slot missed by > 0.15 m: {}",
        runs.iter().map(|r| r.blocked_slots).sum::<usize>(),
        runs.iter().filter(|r| r.blocked_slots > 0).count(),
        apart(0.15),
    );
    let mut by_scenario: HashMap<&str, usize> = HashMap::new();
    for r in &runs {
        *by_scenario.entry(r.scenario.as_str()).or_default() += 1;
    }
    let mut ids: Vec<_> = by_scenario.into_iter().collect();
    ids.sort();
    eprintln!("  retrieved scenarios: {ids:?}");
    let missed: Vec<&str> = runs
        .iter()
        .filter(|r| r.off_slot_m > LANDING_SLOT_M)
        .map(|r| r.name.as_str())
        .collect();
    if missed.len() as f64 > LANDING_MISS_FRAC * runs.len() as f64 {
        failures.push(format!(
            "{} flights landed a follower more than {LANDING_SLOT_M} m from its clear slot \
             (at most {:.0} % may): {missed:?}",
            missed.len(),
            100.0 * LANDING_MISS_FRAC
        ));
    }
    assert!(
        failures.is_empty(),
        "{} of {} flights failed:\n{}",
        failures.len(),
        runs.len(),
        failures.join("\n")
    );
}
