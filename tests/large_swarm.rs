//! Large swarms in the full simulator: 100 followers crossing a 30 × 30 m
//! hall with stands and people (one walking across the swarm's way, one
//! standing beside it), with hard and with soft parameters, and 1000
//! followers crossing a 60 × 60 m hall with soft parameters (people are in
//! it). Each must reach the goal with no collision, at least 0.3 m from
//! every person. The scenes are files (`assets/scenes/large/`) a user can fly
//! with `simulate`; the 100-follower hall starts 3 m from two walls, closer
//! than a soft formation's 4.2 m radius, so some followers take off from
//! spots inside the room instead of their slots.
//!
//! The 1000-follower flight takes about half a minute in a release build
//! and far longer in the test profile, so it is `#[ignore]`d here; run it
//! with `cargo test --release --test large_swarm -- --ignored --nocapture`
//! (it prints the wall time).

use impedancegpt::flight::{fly, Flight, FlightConfig};
use impedancegpt::params::{ImpedanceParams, EXAMPLE_HARD, EXAMPLE_SOFT};
use impedancegpt::scene::Scene;
use rayon::prelude::*;
use std::path::Path;
use std::time::Instant;

/// The 0.3 m the paper keeps from every person (m).
const PERSON_CLEARANCE_M: f64 = 0.3;

fn hall(name: &str) -> Scene {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("assets/scenes/large/{name}.json"));
    Scene::load(&p).unwrap()
}

fn check(name: &str, kind: &str, f: &Flight, followers: usize) {
    let m = &f.metrics;
    eprintln!(
        "{name} ({kind}, {followers} followers): ok={} t={:?} s, collisions {}, \
         clearance person {:?} m, stand {:?} m, drones {:?} m, formation rms {:?} m, \
         final {:?} m; {:?}",
        f.succeeded(),
        m.time_to_goal_s,
        m.collisions,
        m.min_clearance_soft_m,
        m.min_clearance_hard_m,
        m.min_drone_distance_m,
        m.formation.as_ref().map(|x| x.rms_error_m),
        m.formation.as_ref().map(|x| x.final_error_m),
        f.failure
    );
    assert!(f.succeeded(), "{name} ({kind}): {:?}", f.failure);
    assert_eq!(m.collisions, 0, "{name} ({kind})");
    let person = m.min_clearance_soft_m.expect("the hall has people");
    assert!(
        person >= PERSON_CLEARANCE_M,
        "{name} ({kind}): {person:.3} m from a person"
    );
    assert_eq!(f.outcome.trajectory.drones(), followers + 1, "{name}");
}

#[test]
fn a_hundred_followers_cross_a_hall_with_stands_and_people() {
    let scene = hall("hall-100");
    assert_eq!(scene.swarm.followers, 100);
    let runs: Vec<(&str, ImpedanceParams)> = vec![("hard", EXAMPLE_HARD), ("soft", EXAMPLE_SOFT)];
    let flights: Vec<(&str, Flight)> = runs
        .into_par_iter()
        .map(|(kind, p)| (kind, fly(&scene, p, &FlightConfig::default()).unwrap()))
        .collect();
    for (kind, f) in &flights {
        check("hall-100", kind, f, 100);
    }
}

#[test]
#[ignore = "about 30 s in a release build; run with --release -- --ignored"]
fn a_thousand_followers_cross_a_large_hall() {
    let scene = hall("hall-1000");
    assert_eq!(scene.swarm.followers, 1000);
    // The lower end of the soft separation range: a 7.2 m formation radius.
    let p = ImpedanceParams {
        separation: 0.6,
        ..EXAMPLE_SOFT
    };
    let t0 = Instant::now();
    let f = fly(&scene, p, &FlightConfig::default()).unwrap();
    let wall_s = t0.elapsed().as_secs_f64();
    check("hall-1000", "soft", &f, 1000);
    eprintln!(
        "hall-1000: {:.1} simulated seconds to the goal in {wall_s:.1} s of wall time",
        f.metrics.time_to_goal_s.unwrap_or(f64::NAN)
    );
}
