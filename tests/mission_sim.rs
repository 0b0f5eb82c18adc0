//! The swarm mission flown in the full simulator (cf2x model, onboard PID,
//! contacts at every physics step): the paper's four scenarios with the
//! parameters their scenarios carry, hard vs soft on the same layout, and
//! blow-ups reported as failed runs.

use impedancegpt::flight::{fly, FlightConfig};
use impedancegpt::params::ImpedanceParams;
use impedancegpt::rag::db::Database;
use impedancegpt::scene::Scene;
use std::path::Path;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn scene(name: &str) -> Scene {
    Scene::load(&root().join(format!("assets/scenes/{name}.json"))).unwrap()
}

fn params_of(id: &str) -> ImpedanceParams {
    let db = Database::load(&root().join("scenarios.json")).unwrap();
    db.find(id).unwrap().params
}

#[test]
fn paper_scenarios_reach_the_goal_without_collision() {
    for (name, id) in [
        ("scenario-1-static-hard", "hard-b2w-a2w"),
        ("scenario-2-static-soft", "soft-b2w-a0"),
        ("scenario-3-dynamic-hard", "hard-b2c-a0-goal"),
        ("scenario-4-dynamic-soft", "soft-b1-a1-mov"),
    ] {
        let s = scene(name);
        let f = fly(&s, params_of(id), &FlightConfig::default()).unwrap();
        let m = &f.metrics;
        eprintln!(
            "{name}: ok={} t={:?} coll={} hard={:?} soft={:?} drones={:?} vL={:.2} vF={:.2} defl={:.3} {:?}",
            f.succeeded(), m.time_to_goal_s, m.collisions, m.min_clearance_hard_m,
            m.min_clearance_soft_m, m.min_drone_distance_m, m.max_speed_leader_mps,
            m.max_speed_followers_mps, m.mean_deflection_m, f.failure
        );
        assert!(f.succeeded(), "{name}: {:?}", f.failure);
        assert_eq!(m.collisions, 0, "{name}");
        if let Some(c) = m.min_clearance_soft_m {
            assert!(c >= 0.3, "{name}: {c} m from a human's body");
        }
    }
}
