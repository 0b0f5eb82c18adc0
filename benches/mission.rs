//! A whole simulated mission as `simulate` flies it — take-off, cruise, land;
//! 4 followers; cf2x physics at 240 Hz with the onboard PID; the swarm
//! controller at 48 Hz; contacts at every physics step — without retrieval or
//! file output. Run: `cargo bench --bench mission`.

use criterion::{criterion_group, criterion_main, Criterion};
use impedancegpt::flight::{fly, FlightConfig};
use impedancegpt::scene::Scene;
use std::hint::black_box;
use std::path::Path;

fn scene(name: &str) -> Scene {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("assets/scenes/{name}.json"));
    Scene::load(&p).expect("a shipped scene")
}

fn bench(c: &mut Criterion) {
    let hard = impedancegpt::params::EXAMPLE_HARD;
    let soft = impedancegpt::params::EXAMPLE_SOFT;
    let mut g = c.benchmark_group("mission_4_followers");
    g.sample_size(20);
    for (name, params) in [
        ("scenario-1-static-hard", hard),
        ("scenario-4-dynamic-soft", soft),
    ] {
        let s = scene(name);
        let f = fly(&s, params, &FlightConfig::default()).expect("flies");
        eprintln!(
            "{name}: {:.1} s simulated, goal reached: {}",
            f.outcome.end_s,
            f.succeeded()
        );
        g.bench_function(name, |b| {
            b.iter(|| fly(black_box(&s), params, &FlightConfig::default()).expect("flies"))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
