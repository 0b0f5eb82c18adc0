//! The shipped database and scenes, without the model: scenarios.json must be
//! what the coverage grid and `describe` produce, and every shipped scene must
//! parse.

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
        assert_eq!(s.provenance.method, "provisional");
    }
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
