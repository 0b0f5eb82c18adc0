//! The swarm control laws flown against a kinematic stand-in for the drones:
//! each drone tracks its position setpoint through a first-order lag of
//! 0.25 s with a 1.5 m/s speed cap, integrated at 240 Hz, while the
//! controller ticks at 48 Hz. Checks, on the paper's four layouts and on
//! seeded random layouts (`impedancegpt::scenegen`): no collision (a drone centre inside an obstacle
//! or gate post, or two centres closer than 0.1 m), the leader reaches the
//! goal, every drone keeps ≥ 0.3 m from a person's body and flies slower
//! there, and hard parameters fly the swarm faster than soft ones (the
//! leader's cruise, the time to the goal).
//! Speeds are finite differences of the raw trajectory, never smoothed.

use impedancegpt::control::{
    obstacle_views, AgentState, ControlConfig, ObstacleView, SwarmController, TickInput, TickOutput,
};
use impedancegpt::params::{ImpedanceParams, ObstacleKind, HARD_RANGES, SOFT_RANGES};
use impedancegpt::scene::{Arena, Gate, Obstacle, Scene, Swarm};
use impedancegpt::scenegen::{random_layout, HUMAN_RADIUS_M, STAND_RADIUS_M};
use nalgebra::{Vector2, Vector3};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;

#[path = "support/env.rs"]
mod env;
use env::env_u64;

const PHYSICS_HZ: usize = 240;
const CONTROL_EVERY: usize = 5; // 48 Hz
const LAG_S: f64 = 0.25;
const DRONE_MAX_SPEED_MPS: f64 = 1.5;
const MAX_MISSION_S: f64 = 90.0;
/// "Near a person": within the controller's inner slow-down distance.
const NEAR_PERSON_M: f64 = 0.6;

const HARD: ImpedanceParams = impedancegpt::params::EXAMPLE_HARD;
const SOFT: ImpedanceParams = impedancegpt::params::EXAMPLE_SOFT;

/// What one flight measured.
#[derive(Debug, Clone)]
struct Flight {
    reached: bool,
    time_s: f64,
    collisions: usize,
    /// Smallest drone-centre to surface distance, per kind (∞ if none).
    min_clear_hard_m: f64,
    min_clear_soft_m: f64,
    min_drone_gap_m: f64,
    peak_leader_mps: f64,
    peak_follower_mps: f64,
    /// Peak speed of any drone while within `NEAR_PERSON_M` of a person's body.
    peak_near_soft_mps: f64,
    stalls: u32,
}

fn fly(scene: &Scene, params: ImpedanceParams) -> Flight {
    let n = scene.swarm.followers as usize;
    let start = Vector2::new(scene.start[0], scene.start[1]);
    // The stand-in has no onboard position integral to compensate (the
    // controller's default, `OnboardIntegral::NONE`).
    let cfg = ControlConfig::default();
    let mut ctl =
        SwarmController::new(params, n, cfg, start, scene.altitude).expect("valid controller");
    let alt = scene.altitude;
    let mut pos: Vec<Vector3<f64>> = ctl
        .start_positions(&scene.arena)
        .into_iter()
        .map(|p| Vector3::new(p.x, p.y, alt))
        .collect();
    let mut dump = std::env::var("CONTROL_DUMP").ok().map(|dir| {
        let name = format!("{dir}/{}-n{n}-{}.csv", scene.name, params.mass);
        std::io::BufWriter::new(std::fs::File::create(name).expect("dump file"))
    });
    let mut vel = vec![Vector3::zeros(); n + 1];
    let mut targets = pos.clone();
    let mut views: Vec<ObstacleView> = Vec::new();
    let mut out = TickOutput::default();
    let mut followers = vec![
        AgentState {
            pos_m: Vector3::zeros(),
            vel_mps: Vector3::zeros()
        };
        n
    ];
    let dt = 1.0 / PHYSICS_HZ as f64;
    let mut f = Flight {
        reached: false,
        time_s: f64::NAN,
        collisions: 0,
        min_clear_hard_m: f64::INFINITY,
        min_clear_soft_m: f64::INFINITY,
        min_drone_gap_m: f64::INFINITY,
        peak_leader_mps: 0.0,
        peak_follower_mps: 0.0,
        peak_near_soft_mps: 0.0,
        stalls: 0,
    };
    let steps = (MAX_MISSION_S * PHYSICS_HZ as f64) as usize;
    for k in 0..steps {
        let t = k as f64 * dt;
        if k % CONTROL_EVERY == 0 {
            obstacle_views(scene, t, &mut views);
            for (s, (p, v)) in followers.iter_mut().zip(pos.iter().zip(&vel).skip(1)) {
                *s = AgentState {
                    pos_m: *p,
                    vel_mps: *v,
                };
            }
            let input = TickInput {
                t_s: t,
                dt_s: CONTROL_EVERY as f64 * dt,
                leader: AgentState {
                    pos_m: pos[0],
                    vel_mps: vel[0],
                },
                followers: &followers,
                goal_m: scene.goal_at(t),
                obstacles: &views,
                arena: &scene.arena,
            };
            ctl.tick(&input, &mut out);
            if let Some(w) = dump.as_mut() {
                use std::io::Write;
                let mut line = format!("{t:.4},{}", out.stalled as u8);
                for (p, tg) in pos.iter().zip(&out.targets_m) {
                    line += &format!(",{:.4},{:.4},{:.4},{:.4}", p.x, p.y, tg.x, tg.y);
                }
                for o in &views {
                    line += &format!(",{:.4},{:.4},{:.3}", o.pos_m.x, o.pos_m.y, o.radius_m);
                }
                for st in &out.stretch_m {
                    line += &format!(",{st:.3}");
                }
                writeln!(w, "{line}").expect("dump");
            }
            assert!(out
                .targets_m
                .iter()
                .all(|p| p.iter().all(|v| v.is_finite())));
            targets.copy_from_slice(&out.targets_m);
        }
        // The drones: first-order lag with a speed cap.
        for i in 0..=n {
            let want = (targets[i] - pos[i]) / LAG_S;
            let s = want.norm();
            let v = if s > DRONE_MAX_SPEED_MPS {
                want * (DRONE_MAX_SPEED_MPS / s)
            } else {
                want
            };
            let before = pos[i];
            pos[i] += v * dt;
            vel[i] = v;
            let speed = (pos[i] - before).norm() / dt; // raw finite difference
            if i == 0 {
                f.peak_leader_mps = f.peak_leader_mps.max(speed);
            } else {
                f.peak_follower_mps = f.peak_follower_mps.max(speed);
            }
            obstacle_views(scene, t + dt, &mut views);
            for o in &views {
                let clear = (pos[i].xy() - o.pos_m).norm() - o.radius_m;
                if clear < 0.0 {
                    f.collisions += 1;
                }
                match o.kind {
                    ObstacleKind::Hard => f.min_clear_hard_m = f.min_clear_hard_m.min(clear),
                    ObstacleKind::Soft => {
                        f.min_clear_soft_m = f.min_clear_soft_m.min(clear);
                        if clear < NEAR_PERSON_M {
                            f.peak_near_soft_mps = f.peak_near_soft_mps.max(speed);
                        }
                    }
                }
            }
        }
        for i in 0..=n {
            for j in i + 1..=n {
                let d = (pos[i] - pos[j]).norm();
                f.min_drone_gap_m = f.min_drone_gap_m.min(d);
                if d < 0.1 {
                    f.collisions += 1;
                }
            }
        }
        let goal = scene.goal_at(t + dt);
        if (pos[0].xy() - goal).norm() < 0.1 {
            f.reached = true;
            f.time_s = t + dt;
            break;
        }
    }
    f.stalls = ctl.stalls();
    f
}

fn obstacle(kind: ObstacleKind, pos: [f64; 2], path: Option<Vec<[f64; 3]>>) -> Obstacle {
    let (label, radius) = match kind {
        ObstacleKind::Soft => ("human", HUMAN_RADIUS_M),
        ObstacleKind::Hard => ("cylindrical stand", STAND_RADIUS_M),
    };
    Obstacle {
        kind,
        label: label.into(),
        pos,
        radius,
        path,
    }
}

fn scene(
    name: &str,
    arena: Arena,
    start: [f64; 2],
    goal: [f64; 2],
    gate: Option<Gate>,
    followers: u32,
    obstacles: Vec<Obstacle>,
) -> Scene {
    let s = Scene {
        version: 1,
        name: name.into(),
        arena,
        altitude: 1.0,
        start,
        goal,
        goal_path: None,
        gate,
        swarm: Swarm { followers },
        obstacles,
    };
    if let Err((field, msg)) = s.validate() {
        panic!("test scene {name} invalid: {field}: {msg}");
    }
    s
}

/// The paper's four experiments: static stands, static people, a moving
/// stand, a walking person, each with a gate between start and goal.
fn paper_layouts(followers: u32) -> Vec<Scene> {
    use ObstacleKind::{Hard, Soft};
    let arena = || Arena {
        min: [-2.0, -2.0],
        max: [2.0, 2.0],
        ceiling: 2.5,
    };
    let gate = || {
        Some(Gate {
            posts: [[-0.1, 0.6], [-0.1, -0.6]],
            post_radius: 0.05,
        })
    };
    let (start, goal) = ([-1.5, 1.0], [1.5, -1.0]);
    vec![
        scene(
            "paper-1-static-hard",
            arena(),
            start,
            goal,
            gate(),
            followers,
            vec![
                obstacle(Hard, [-0.8, 0.45], None),
                obstacle(Hard, [0.8, -0.45], None),
            ],
        ),
        scene(
            "paper-2-static-soft",
            arena(),
            start,
            goal,
            gate(),
            followers,
            vec![
                obstacle(Soft, [-0.9, 0.1], None),
                obstacle(Soft, [0.9, -0.2], None),
            ],
        ),
        scene(
            "paper-3-dynamic-hard",
            arena(),
            start,
            goal,
            gate(),
            followers,
            vec![
                obstacle(Hard, [-0.8, 0.45], None),
                obstacle(
                    Hard,
                    [0.8, 1.3],
                    Some(vec![[0.0, 0.8, 1.3], [10.0, 0.8, -1.5]]),
                ),
            ],
        ),
        scene(
            "paper-4-dynamic-soft",
            arena(),
            start,
            goal,
            gate(),
            followers,
            vec![
                obstacle(Soft, [-0.9, 0.1], None),
                obstacle(
                    Soft,
                    [0.8, -1.6],
                    Some(vec![[0.0, 0.8, -1.6], [12.0, 0.8, 1.4]]),
                ),
            ],
        ),
    ]
}

/// A parameter set drawn from anywhere in the Table 1 box of `kind`.
fn random_params(seed: u64, kind: ObstacleKind) -> ImpedanceParams {
    let mut rng = StdRng::seed_from_u64(seed ^ 0x9e37_79b9_7f4a_7c15);
    let r = match kind {
        ObstacleKind::Hard => HARD_RANGES,
        ObstacleKind::Soft => SOFT_RANGES,
    };
    let mut at = |x: impedancegpt::params::Range| rng.random_range(x.min..=x.max);
    ImpedanceParams {
        mass: at(r.mass),
        stiffness: at(r.stiffness),
        damping: at(r.damping),
        force: at(r.force),
        separation: at(r.separation),
    }
}

fn scene_params_kind(s: &Scene) -> ObstacleKind {
    if s.obstacles.iter().any(|o| o.kind == ObstacleKind::Soft) {
        ObstacleKind::Soft
    } else {
        ObstacleKind::Hard
    }
}

fn check(name: &str, f: &Flight, failures: &mut Vec<String>) {
    let mut why = Vec::new();
    if !f.reached {
        why.push("goal not reached".to_string());
    }
    if f.collisions > 0 {
        why.push(format!("{} collision samples", f.collisions));
    }
    if f.min_clear_soft_m < 0.3 {
        why.push(format!("{:.3} m from a person", f.min_clear_soft_m));
    }
    if !why.is_empty() {
        failures.push(format!("{name}: {} ({f:?})", why.join(", ")));
    }
}

/// Hard parameters fly faster than soft ones: the leader cruises at least
/// 1.3× as fast (the pace its links allow: about 1 m/s against 0.6–0.7 m/s)
/// and reaches the goal sooner. (Followers' peaks are not compared: where
/// people line the way both kinds fly at the person's speed cap.)
fn faster(name: &str, hard: &Flight, soft: &Flight) -> Vec<String> {
    let mut why = Vec::new();
    let ratio = hard.peak_leader_mps / soft.peak_leader_mps;
    if !less(1.3, ratio) {
        why.push(format!(
            "{name}: hard/soft peak leader speed {ratio:.2} < 1.3"
        ));
    }
    if !less(hard.time_s, soft.time_s) {
        why.push(format!(
            "{name}: hard took {:.1} s, soft {:.1} s",
            hard.time_s, soft.time_s
        ));
    }
    why
}

#[test]
fn paper_layouts_are_flown_safely_and_hard_is_faster_than_soft() {
    let mut failures = Vec::new();
    for followers in [2, 4] {
        for s in paper_layouts(followers) {
            let hard = fly(&s, HARD);
            let soft = fly(&s, SOFT);
            eprintln!(
                "{} n={followers}: hard {:.1}s peak F {:.2} L {:.2} clr h {:.2} s {:.2} d {:.2} | soft {:.1}s peak F {:.2} L {:.2} clr h {:.2} s {:.2} d {:.2} | near people {:.2}/{:.2} m/s",
                s.name, hard.time_s, hard.peak_follower_mps, hard.peak_leader_mps, hard.min_clear_hard_m,
                hard.min_clear_soft_m, hard.min_drone_gap_m, soft.time_s, soft.peak_follower_mps,
                soft.peak_leader_mps, soft.min_clear_hard_m, soft.min_clear_soft_m, soft.min_drone_gap_m,
                hard.peak_near_soft_mps, soft.peak_near_soft_mps,
            );
            check(
                &format!("{} n={followers} hard", s.name),
                &hard,
                &mut failures,
            );
            check(
                &format!("{} n={followers} soft", s.name),
                &soft,
                &mut failures,
            );
            failures.extend(faster(&format!("{} n={followers}", s.name), &hard, &soft));
            // Slower around people: no drone near a person's body exceeds
            // the soft speed cap by more than the tracking slack.
            let cap = ControlConfig::default().soft_speed_mps;
            for (which, f) in [("hard", &hard), ("soft", &soft)] {
                if f.peak_near_soft_mps > cap + 0.1 {
                    failures.push(format!(
                        "{} n={followers} {which}: {:.2} m/s near a person",
                        s.name, f.peak_near_soft_mps
                    ));
                }
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// 200 layouts by default; `CONTROL_LAYOUTS=N` runs a bigger sweep.
#[test]
fn random_layouts_are_flown_safely() {
    let layouts = env_u64("CONTROL_LAYOUTS", 200);
    let runs: Vec<(String, Flight, usize)> = (0..layouts)
        .into_par_iter()
        .flat_map_iter(|seed| {
            [2u32, 4].into_iter().map(move |n| {
                let s = random_layout(seed, n);
                let p = random_params(seed * 7 + n as u64, scene_params_kind(&s));
                (
                    format!("{} n={n} {p:?}", s.name),
                    fly(&s, p),
                    s.obstacles.len(),
                )
            })
        })
        .collect();
    let mut failures = Vec::new();
    for (name, f, _) in &runs {
        check(name, f, &mut failures);
    }
    let ok = runs.len() - failures.len();
    let fold = |g: fn(&Flight) -> f64, init: f64, op: fn(f64, f64) -> f64| {
        runs.iter().map(|(_, f, _)| g(f)).fold(init, op)
    };
    let mut by_count = [0usize; 5];
    for (_, _, c) in &runs {
        by_count[(*c).min(4)] += 1;
    }
    let near = runs
        .iter()
        .map(|(_, f, _)| f.peak_near_soft_mps)
        .fold(0.0, f64::max);
    eprintln!("random layouts: peak speed of any drone within {NEAR_PERSON_M} m of a person {near:.2} m/s");
    eprintln!(
        "random layouts: {ok}/{} flights ok; obstacles per layout (0..4): {:?}; min clearance hard {:.3} m, soft {:.3} m, drones {:.3} m; peak follower {:.2} m/s; slowest {:.1} s; stalls {}",
        runs.len(),
        by_count,
        fold(|f| f.min_clear_hard_m, f64::INFINITY, f64::min),
        fold(|f| f.min_clear_soft_m, f64::INFINITY, f64::min),
        fold(|f| f.min_drone_gap_m, f64::INFINITY, f64::min),
        fold(|f| f.peak_follower_mps, 0.0, f64::max),
        fold(|f| f.time_s, 0.0, f64::max),
        runs.iter().map(|(_, f, _)| f.stalls).sum::<u32>(),
    );
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

/// The same random layouts flown with the example hard and soft sets.
#[test]
fn hard_flies_faster_than_soft_on_random_layouts() {
    const LAYOUTS: u64 = 40;
    let ratios: Vec<(u64, f64, Flight, Flight)> = (1000..1000 + LAYOUTS)
        .into_par_iter()
        .map(|seed| {
            let s = random_layout(seed, 2 + 2 * (seed % 2) as u32);
            let (h, f) = (fly(&s, HARD), fly(&s, SOFT));
            (seed, h.peak_leader_mps / f.peak_leader_mps, h, f)
        })
        .collect();
    let mut failures = Vec::new();
    for (seed, r, h, f) in &ratios {
        check(&format!("random-{seed} hard"), h, &mut failures);
        check(&format!("random-{seed} soft"), f, &mut failures);
        if *r < 1.3 {
            failures.push(format!(
                "random-{seed}: hard/soft peak leader speed {r:.2} < 1.3"
            ));
        }
    }
    // The time to the goal depends on the way each kind finds round the
    // obstacles: asserted over the set (on average, and on 9 layouts of 10).
    let mean_t = |g: fn(&(u64, f64, Flight, Flight)) -> f64| {
        ratios.iter().map(g).sum::<f64>() / ratios.len() as f64
    };
    let (t_hard, t_soft) = (mean_t(|r| r.2.time_s), mean_t(|r| r.3.time_s));
    let slower = ratios
        .iter()
        .filter(|r| !less(r.2.time_s, r.3.time_s))
        .count();
    eprintln!(
        "hard vs soft on {LAYOUTS} random layouts: mean time to goal {t_hard:.1} s vs {t_soft:.1} s; hard not sooner on {slower}"
    );
    if !less(t_hard, t_soft) || slower * 10 > ratios.len() {
        failures.push(format!(
            "hard mean {t_hard:.1} s vs soft {t_soft:.1} s; hard not sooner on {slower} of {}",
            ratios.len()
        ));
    }
    let min = ratios.iter().map(|r| r.1).fold(f64::INFINITY, f64::min);
    let mean = ratios.iter().map(|r| r.1).sum::<f64>() / ratios.len() as f64;
    let peak = |g: fn(&(u64, f64, Flight, Flight)) -> f64| ratios.iter().map(g).fold(0.0, f64::max);
    eprintln!(
        "hard vs soft on {LAYOUTS} random layouts: peak leader speed ratio min {min:.2}, mean {mean:.2}; highest follower peaks hard {:.2} m/s, soft {:.2} m/s",
        peak(|r| r.2.peak_follower_mps),
        peak(|r| r.3.peak_follower_mps),
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn a_moving_goal_is_caught() {
    let mut s = paper_layouts(2).swap_remove(0);
    s.goal_path = Some(vec![[0.0, 1.5, -1.0], [8.0, 1.2, 0.6]]);
    s.goal = [1.5, -1.0];
    assert!(s.validate().is_ok());
    let f = fly(&s, HARD);
    assert!(f.reached && f.collisions == 0, "{f:?}");
}

/// a < b, false when either is NaN (a flight that never got there).
fn less(a: f64, b: f64) -> bool {
    a < b
}
