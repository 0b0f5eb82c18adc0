//! One retrieval query end to end — tokenize, embed with MiniLM (rag::bert),
//! exact search over the 40 scenarios, guardrail — as `retrieve --text` runs
//! it after start-up; and the database load + index build (with the verified
//! embedding cache) that start-up costs. Needs the model (`impedancegpt model
//! fetch`). Run: `cargo bench --bench retrieve`.

use criterion::{criterion_group, criterion_main, Criterion};
use impedancegpt::rag::{db::Database, embed::Embedder, index, model, retrieve};
use std::hint::black_box;
use std::path::Path;

const QUERY: &str = "There are 4 hard obstacles: 2 before the gate and 2 after the gate. \
                     The obstacles are closely spaced.";

fn bench(c: &mut Criterion) {
    let files = model::resolve(None).expect("the model (run `impedancegpt model fetch`)");
    let embedder = Embedder::load(&files).expect("the model loads");
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios.json");
    let text = std::fs::read_to_string(&path).expect("scenarios.json");
    let db = Database::from_json_str(&text, "scenarios.json").expect("a valid database");
    let stamps = tempfile::tempdir().expect("a temp dir");
    // Verify once (this stamps the file), as the first run of the CLI does.
    let idx = index::build_index(&db, &text, "db", &embedder, Some(stamps.path())).expect("index");
    c.bench_function("query_end_to_end_24_tokens", |b| {
        b.iter(|| {
            let e = embedder.embed(black_box(QUERY)).expect("embeds");
            retrieve::retrieve(&db, &idx, &e.vector, 3).expect("retrieves")
        })
    });
    c.bench_function("search_40_scenarios", |b| {
        let q = embedder.embed(QUERY).expect("embeds").vector;
        b.iter(|| idx.search(black_box(&q), 3).expect("searches"))
    });
    c.bench_function("db_load_and_index_verified", |b| {
        b.iter(|| {
            let db = Database::from_json_str(black_box(&text), "db").expect("valid");
            index::build_index(&db, &text, "db", &embedder, Some(stamps.path())).expect("index")
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
