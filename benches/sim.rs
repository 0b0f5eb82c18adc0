//! Simulator hot paths: one physics step of a swarm (N = 1, 10, 100, 1000;
//! mission settings: pyb physics and onboard control at 240 Hz, drones
//! hovering on a high-level trajectory), one control step of the peer loop
//! (`sim bench`'s 48 Hz DSL PID + 5 pyb sub-steps), and a world query.
//! Run: `cargo bench --bench sim`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use impedancegpt::scene::Scene;
use impedancegpt::setpoint::HighLevel;
use impedancegpt::sim::bench::{start_of, target_at};
use impedancegpt::sim::peer::PeerFlight;
use impedancegpt::sim::{Cf2x, DroneState, Physics, SimConfig, SimSwarm, World};
use nalgebra::Vector3;
use std::hint::black_box;
use std::time::Duration;

fn hovering_swarm(n: usize) -> (SimSwarm, f64) {
    let starts: Vec<_> = (0..n).map(|i| start_of(i, n)).collect();
    let mut swarm = SimSwarm::new(&starts, &SimConfig::default());
    for d in swarm.drones.iter_mut() {
        d.send_high_level(
            HighLevel::Takeoff {
                height_m: 1.0,
                duration_s: 1.0,
            },
            0.0,
        )
        .unwrap();
    }
    let dt = 1.0 / 240.0;
    let mut t = 0.0;
    for _ in 0..360 {
        swarm.step(t).unwrap();
        t += dt;
    }
    (swarm, t)
}

fn swarm_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("swarm_step");
    for n in [1usize, 10, 100, 1000] {
        let (mut swarm, mut t) = hovering_swarm(n);
        g.throughput(Throughput::Elements(n as u64));
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| {
                swarm.step(t).unwrap();
                t += 1.0 / 240.0;
            })
        });
    }
    g.finish();
}

fn peer_control_step(c: &mut Criterion) {
    let start = Vector3::new(0.0, 0.0, 0.1);
    let mut f = PeerFlight::new(
        Cf2x::default(),
        Physics::Pyb,
        DroneState::at_rest(start),
        240,
        5,
    );
    let mut k = 0u64;
    let mut g = c.benchmark_group("peer_control_step");
    g.throughput(Throughput::Elements(5));
    g.bench_function("pyb_48hz", |b| {
        b.iter(|| {
            f.control_step(black_box(&target_at(&start, k % 480)));
            k += 1;
        })
    });
    g.finish();
}

fn world_query(c: &mut Criterion) {
    let scene = Scene::from_json_str(
        r#"{"version": 1, "name": "bench", "arena": {"min": [-20, -20], "max": [20, 20], "ceiling": 3},
            "start": [-1, 0], "goal": [1, 0], "swarm": {"followers": 2},
            "gate": {"posts": [[0, 0.5], [0, -0.5]], "post_radius": 0.05},
            "obstacles": [{"kind": "soft", "label": "human", "pos": [1, 1], "radius": 0.25, "path": [[0, 1, 1], [5, 1, -1]]},
                          {"kind": "hard", "label": "stand", "pos": [-1, 1], "radius": 0.1}]}"#,
        "bench",
    )
    .unwrap();
    let mut g = c.benchmark_group("world_query");
    for n in [10usize, 100, 1000] {
        let pos: Vec<_> = (0..n).map(|i| start_of(i, n)).collect();
        let mut world = World::new(0.5);
        let mut contacts = Vec::new();
        g.throughput(Throughput::Elements(n as u64));
        g.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| black_box(world.query(&scene, 2.0, &pos, &mut contacts)))
        });
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(20)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    targets = swarm_step, peer_control_step, world_query
}
criterion_main!(benches);
