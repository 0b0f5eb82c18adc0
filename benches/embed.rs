//! Embedder speed: model load (resolve with a fresh stamp + mmap + tokenizer),
//! one 24-token query (tokenize + forward + pool), one 128-token text, and a
//! batch of the 8 reference sentences. Needs the model (`impedancegpt model
//! fetch`). Threads: set RAYON_NUM_THREADS to compare (the encoder's
//! products share rayon's pool).
//! The `cpu/` group times the same queries in CPU time of all the process's
//! threads (from /proc, Linux only), which a busy shared machine disturbs far
//! less than wall time.
//!
//!     cargo bench --bench embed
//!     RAYON_NUM_THREADS=1 cargo bench --bench embed

use criterion::measurement::{Measurement, ValueFormatter, WallTime};
use criterion::{criterion_group, criterion_main, Criterion};
use impedancegpt::rag::embed::Embedder;
use impedancegpt::rag::model;
use std::hint::black_box;

/// The 24-token reference sentence (fixture sentence 0).
const QUERY_24: &str = "There are 4 hard obstacles: 2 before the gate and 2 after the gate. \
                        The obstacles are closely spaced.";
/// 9 tokens a repetition; 14 repetitions + [CLS] [SEP] = 128 tokens.
const UNIT_9: &str = "The drone arena has cylindrical stands and people.";

fn texts() -> Vec<String> {
    let fixture: serde_json::Value =
        serde_json::from_str(include_str!("../tests/fixtures/minilm_reference.json"))
            .expect("fixture parses");
    fixture["sentences"]
        .as_array()
        .expect("sentences")
        .iter()
        .filter_map(|s| s["text"].as_str().map(String::from))
        .collect()
}

fn bench(c: &mut Criterion) {
    let files = model::resolve(None).unwrap_or_else(|e| panic!("{e}"));
    let embedder = Embedder::load(&files).unwrap_or_else(|e| panic!("{e}"));
    let long = vec![UNIT_9; 14].join(" ");
    assert_eq!(embedder.embed(QUERY_24).unwrap().tokens, 24);
    assert_eq!(embedder.embed(&long).unwrap().tokens, 128);

    c.bench_function("model_load", |b| {
        b.iter(|| {
            let files = model::resolve(None).unwrap();
            black_box(Embedder::load(&files).unwrap())
        })
    });
    c.bench_function("tokenize_24", |b| {
        b.iter(|| black_box(embedder.tokenize(black_box(QUERY_24)).unwrap()))
    });
    c.bench_function("embed_24_tokens", |b| {
        b.iter(|| black_box(embedder.embed(black_box(QUERY_24)).unwrap()))
    });
    c.bench_function("embed_128_tokens", |b| {
        b.iter(|| black_box(embedder.embed(black_box(&long)).unwrap()))
    });
    let texts = texts();
    let refs: Vec<&str> = texts.iter().map(String::as_str).collect();
    c.bench_function("embed_many_8_reference", |b| {
        b.iter(|| black_box(embedder.embed_many(black_box(&refs)).unwrap()))
    });
    c.bench_function("embed_8_reference_one_by_one", |b| {
        b.iter(|| {
            for t in &refs {
                black_box(embedder.embed(black_box(t)).unwrap());
            }
        })
    });
    let short: Vec<&str> = refs.iter().copied().filter(|t| t.len() < 200).collect();
    c.bench_function("embed_many_7_short_reference", |b| {
        b.iter(|| black_box(embedder.embed_many(black_box(&short)).unwrap()))
    });
    c.bench_function("embed_7_short_reference_one_by_one", |b| {
        b.iter(|| {
            for t in &short {
                black_box(embedder.embed(black_box(t)).unwrap());
            }
        })
    });
}

/// CPU time of every thread of this process, in ns (sum of the first field
/// of /proc/self/task/*/schedstat).
fn process_cpu_ns() -> f64 {
    let Ok(tasks) = std::fs::read_dir("/proc/self/task") else {
        return 0.0;
    };
    tasks
        .filter_map(|t| t.ok())
        .filter_map(|t| std::fs::read_to_string(t.path().join("schedstat")).ok())
        .filter_map(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .sum()
}

struct CpuTime;

impl Measurement for CpuTime {
    type Intermediate = f64;
    type Value = f64;
    fn start(&self) -> f64 {
        process_cpu_ns()
    }
    fn end(&self, start: f64) -> f64 {
        process_cpu_ns() - start
    }
    fn add(&self, a: &f64, b: &f64) -> f64 {
        a + b
    }
    fn zero(&self) -> f64 {
        0.0
    }
    fn to_f64(&self, v: &f64) -> f64 {
        *v
    }
    fn formatter(&self) -> &dyn ValueFormatter {
        static WALL: WallTime = WallTime;
        WALL.formatter()
    }
}

fn bench_cpu(c: &mut Criterion<CpuTime>) {
    let files = model::resolve(None).unwrap_or_else(|e| panic!("{e}"));
    let embedder = Embedder::load(&files).unwrap_or_else(|e| panic!("{e}"));
    let long = vec![UNIT_9; 14].join(" ");
    let mut group = c.benchmark_group("cpu");
    group.bench_function("model_load", |b| {
        b.iter(|| black_box(Embedder::load(&model::resolve(None).unwrap()).unwrap()))
    });
    group.bench_function("embed_24_tokens", |b| {
        b.iter(|| black_box(embedder.embed(black_box(QUERY_24)).unwrap()))
    });
    group.bench_function("embed_128_tokens", |b| {
        b.iter(|| black_box(embedder.embed(black_box(&long)).unwrap()))
    });
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30);
    targets = bench
}
criterion_group! {
    name = cpu_benches;
    config = Criterion::default().with_measurement(CpuTime).sample_size(30);
    targets = bench_cpu
}
criterion_main!(benches, cpu_benches);
