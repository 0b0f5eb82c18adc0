//! The shipped database and scenes, without the model: scenarios.json must be
//! what the coverage grid and `describe` produce, its tuned entries carry the
//! measurements that justify them, and every shipped scene must parse.

use impedancegpt::describe;
use impedancegpt::rag::catalog;
use impedancegpt::rag::db::Database;
use impedancegpt::scene::Scene;
use std::path::Path;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn scenarios_json_is_the_coverage_grid() {
    let db = Database::load(&root().join("scenarios.json")).unwrap();
    let designs = catalog::designs();
    assert_eq!(db.scenarios.len(), 40);
    let mut provisional = 0;
    for (s, d) in db.scenarios.iter().zip(&designs) {
        assert_eq!(s.id, d.id);
        assert_eq!(s.features, d.features, "{}", s.id);
        assert_eq!(
            s.description,
            describe::description(&d.features),
            "{}",
            s.id
        );
        assert!(
            s.embedding.as_ref().is_some_and(|e| e.len() == 384),
            "{}",
            s.id
        );
        // Its scene file exists and has the scenario's features.
        let scene = Scene::load(&root().join(s.scene.as_deref().unwrap())).unwrap();
        assert_eq!(describe::features(&scene), s.features, "{}", s.id);
        // Tuned by simulation, with the measurements that justify the set
        // (every flight of both swarm sizes met the constraints), or
        // plainly marked provisional.
        let p = &s.provenance;
        if p.method == "provisional" {
            provisional += 1;
            continue;
        }
        assert!(p.method.starts_with("simulate"), "{}: {}", s.id, p.method);
        assert_eq!(p.followers, vec![2, 4], "{}", s.id);
        assert!(
            !p.seeds.is_empty() && p.score.is_some_and(f64::is_finite),
            "{}",
            s.id
        );
        for n in ["followers_2", "followers_4"] {
            let m = &p.metrics[n];
            assert_eq!(m["succeeded"], m["flights"], "{} {n}", s.id);
            assert_eq!(m["gate_misses"], 0, "{} {n}", s.id);
            if let Some(c) = m["min_clearance_soft_m"].as_f64() {
                assert!(c >= 0.3, "{} {n}: {c} m from a person", s.id);
            }
        }
    }
    // The six soft layouts for which no set met every constraint (README).
    assert!(provisional <= 6, "{provisional} untuned entries");
}

#[test]
fn every_shipped_scene_parses() {
    let mut n = 0;
    let mut stack = vec![root().join("assets/scenes")];
    while let Some(dir) = stack.pop() {
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "json") {
                Scene::load(&p).unwrap_or_else(|e| panic!("{e}"));
                n += 1;
            }
        }
    }
    assert!(n >= 44, "found only {n} scenes");
}
