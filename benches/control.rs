//! One control tick of the swarm controller (leader APF + wavefront replans,
//! follower links, obstacle links, separation, safety) for 4, 100 and 1000
//! followers in a 4 × 4 m arena with four obstacles and a gate.
//! Run: `cargo bench --bench control`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use impedancegpt::control::{
    AgentState, ControlConfig, ObstacleView, SwarmController, TickInput, TickOutput,
};
use impedancegpt::params::{ImpedanceParams, ObstacleKind};
use impedancegpt::scene::Arena;
use nalgebra::{Vector2, Vector3};
use std::hint::black_box;

fn obstacles() -> Vec<ObstacleView> {
    let o = |x: f64, y: f64, vx: f64, r: f64, kind| {
        ObstacleView::new(Vector2::new(x, y), Vector2::new(vx, 0.0), r, kind)
    };
    vec![
        o(-0.8, 0.45, 0.0, 0.1, ObstacleKind::Hard),
        o(0.8, -0.5, 0.0, 0.25, ObstacleKind::Soft),
        o(0.2, 1.2, 0.3, 0.25, ObstacleKind::Soft),
        o(1.2, 0.8, 0.0, 0.1, ObstacleKind::Hard),
        o(-0.1, 0.6, 0.0, 0.05, ObstacleKind::Hard),
        o(-0.1, -0.6, 0.0, 0.05, ObstacleKind::Hard),
    ]
}

fn tick(c: &mut Criterion) {
    let params = ImpedanceParams {
        mass: 1.2,
        stiffness: 8.5,
        damping: 4.0,
        force: 0.55,
        separation: 0.35,
    };
    let arena = Arena {
        min: [-2.0, -2.0],
        max: [2.0, 2.0],
        ceiling: 2.5,
    };
    let obs = obstacles();
    let mut group = c.benchmark_group("control_tick");
    for n in [4usize, 100, 1000] {
        let start = Vector2::new(-1.5, 0.0);
        let mut ctl = SwarmController::new(params, n, ControlConfig::default(), start, 1.0)
            .expect("controller");
        let at = |p: Vector2<f64>| AgentState {
            pos_m: Vector3::new(p.x, p.y, 1.0),
            vel_mps: Vector3::zeros(),
        };
        let followers: Vec<AgentState> = ctl.start_positions(&arena)[1..]
            .iter()
            .map(|p| at(*p))
            .collect();
        let mut out = TickOutput::default();
        let mut k = 0u64;
        let mut input = TickInput {
            t_s: 0.0,
            dt_s: 1.0 / 48.0,
            leader: at(start),
            followers: &followers,
            goal_m: Vector2::new(1.5, -1.0),
            obstacles: &obs,
            arena: &arena,
        };
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| {
                k += 1;
                input.t_s = k as f64 / 48.0;
                ctl.tick(black_box(&input), &mut out);
                black_box(&out);
            })
        });
    }
    group.finish();
}

criterion_group!(benches, tick);
criterion_main!(benches);
