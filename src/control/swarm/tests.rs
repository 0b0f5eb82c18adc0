//! Tests of a whole control tick: drones that sit exactly on their targets
//! fly the controller through free space and around obstacles.

use super::*;
use crate::control::AgentState;
use crate::params::ObstacleKind;

const HARD: ImpedanceParams = crate::params::EXAMPLE_HARD;
const SOFT: ImpedanceParams = crate::params::EXAMPLE_SOFT;

fn arena() -> Arena {
    Arena {
        min: [-2.0, -2.0],
        max: [2.0, 2.0],
        ceiling: 2.5,
    }
}

fn agent(p: Vector3<f64>) -> AgentState {
    AgentState {
        pos_m: p,
        vel_mps: Vector3::zeros(),
    }
}

/// The drones hovering at 1 m over their start positions.
fn hovering_at_start(ctl: &SwarmController, a: &Arena) -> Vec<Vector3<f64>> {
    ctl.start_positions(a)
        .into_iter()
        .map(|p| Vector3::new(p.x, p.y, 1.0))
        .collect()
}

/// Fly with drones that sit exactly on their targets; returns the
/// outputs of every tick.
fn fly(
    params: ImpedanceParams,
    n: usize,
    obstacles: &[ObstacleView],
    ticks: usize,
) -> Vec<TickOutput> {
    fly_with(params, n, obstacles, ticks, true)
}

/// Fly from (−1.5, 0) toward (1.5, 0) with drones that sit on their targets
/// (`drones_follow`) or never leave their starts.
fn fly_with(
    params: ImpedanceParams,
    n: usize,
    obstacles: &[ObstacleView],
    ticks: usize,
    drones_follow: bool,
) -> Vec<TickOutput> {
    let start = Vector2::new(-1.5, 0.0);
    let mut ctl = SwarmController::new(params, n, ControlConfig::default(), start, 1.0).unwrap();
    let goal = Vector2::new(1.5, 0.0);
    fly_controller(&mut ctl, goal, obstacles, ticks, drones_follow)
}

/// Fly `ctl` toward `goal` in `arena()` from its start positions, the
/// drones on their targets (`drones_follow`) or never leaving their starts.
fn fly_controller(
    ctl: &mut SwarmController,
    goal: Vector2<f64>,
    obstacles: &[ObstacleView],
    ticks: usize,
    drones_follow: bool,
) -> Vec<TickOutput> {
    let a = arena();
    let mut pos = hovering_at_start(ctl, &a);
    let mut out = TickOutput::default();
    let mut all = Vec::new();
    for k in 0..ticks {
        let followers: Vec<AgentState> = pos[1..].iter().map(|p| agent(*p)).collect();
        let inp = TickInput {
            t_s: k as f64 / 48.0,
            dt_s: 1.0 / 48.0,
            leader: agent(pos[0]),
            followers: &followers,
            goal_m: goal,
            obstacles,
            arena: &a,
        };
        ctl.tick(&inp, &mut out);
        if drones_follow {
            pos.copy_from_slice(&out.targets_m);
        }
        all.push(out.clone());
    }
    all
}

#[test]
fn free_flight_reaches_the_goal_in_formation() {
    let outs = fly(HARD, 3, &[], 48 * 15);
    let last = outs.last().unwrap();
    assert!((last.targets_m[0].xy() - Vector2::new(1.5, 0.0)).norm() < 0.05);
    let ctl =
        SwarmController::new(HARD, 3, ControlConfig::default(), Vector2::zeros(), 1.0).unwrap();
    for (t, o) in last.targets_m[1..].iter().zip(ctl.slot_offsets()) {
        let want = last.targets_m[0].xy() + o;
        assert!(
            (t.xy() - want).norm() < 0.05,
            "follower off its slot: {t:?} vs {want:?}"
        );
        assert!((t.z - 1.0).abs() < 1e-12);
    }
}

#[test]
fn the_parameters_drive_the_flight() {
    // Soft links trail more and the swarm flies slower.
    let peak = |outs: &[TickOutput]| {
        outs.iter()
            .flat_map(|o| o.ref_vel_mps[1..].iter().map(|v| v.norm()))
            .fold(0.0, f64::max)
    };
    let stretch = |outs: &[TickOutput]| {
        outs.iter()
            .flat_map(|o| o.stretch_m.iter().copied())
            .fold(0.0, f64::max)
    };
    let hard = fly(HARD, 2, &[], 48 * 6);
    let soft = fly(SOFT, 2, &[], 48 * 6);
    assert!(
        peak(&hard) > 1.3 * peak(&soft),
        "{} vs {}",
        peak(&hard),
        peak(&soft)
    );
    assert!(
        stretch(&soft) > 2.0 * stretch(&hard),
        "{} vs {}",
        stretch(&soft),
        stretch(&hard)
    );
    // Separation sets the formation radius.
    let wide = SwarmController::new(
        ImpedanceParams {
            separation: 0.5,
            ..HARD
        },
        2,
        ControlConfig::default(),
        Vector2::zeros(),
        1.0,
    )
    .unwrap();
    assert!((wide.slot_offsets()[0].norm() - 0.5).abs() < 1e-12);
}

#[test]
fn targets_keep_clear_of_obstacles() {
    let cfg = ControlConfig::default();
    let obstacles = [
        ObstacleView::new(
            Vector2::new(0.0, 0.05),
            Vector2::zeros(),
            0.25,
            ObstacleKind::Soft,
        ),
        ObstacleView::new(
            Vector2::new(0.9, -0.3),
            Vector2::zeros(),
            0.1,
            ObstacleKind::Hard,
        ),
    ];
    let outs = fly(HARD, 4, &obstacles, 48 * 20);
    for o in &outs {
        for t in &o.targets_m {
            for ob in &obstacles {
                let clear = (t.xy() - ob.pos_m).norm() - ob.radius_m;
                assert!(
                    clear >= cfg.clearance_m(ob.kind) - 1e-6,
                    "{t:?} within {clear} of {ob:?}"
                );
            }
        }
    }
    assert!((outs.last().unwrap().targets_m[0].xy() - Vector2::new(1.5, 0.0)).norm() < 0.1);
    assert!(
        outs.iter()
            .any(|o| o.deflection_m.iter().any(|d| *d > 0.01)),
        "obstacle links engaged"
    );
}

#[test]
fn bad_input_never_produces_nan() {
    let a = arena();
    let mut ctl = SwarmController::new(
        SOFT,
        2,
        ControlConfig::default(),
        Vector2::new(-1.0, 0.0),
        1.0,
    )
    .unwrap();
    let nan = Vector3::repeat(f64::NAN);
    let followers = [agent(nan), agent(Vector3::new(-1.0, 0.7, 1.0))];
    let mut out = TickOutput::default();
    for (k, dt) in [1.0 / 48.0, f64::NAN, 0.0, 1.0 / 48.0, -1.0]
        .into_iter()
        .enumerate()
    {
        let inp = TickInput {
            t_s: k as f64 / 48.0,
            dt_s: dt,
            leader: agent(nan),
            followers: &followers[..1], // one follower missing
            goal_m: Vector2::new(f64::NAN, 0.0),
            obstacles: &[],
            arena: &a,
        };
        ctl.tick(&inp, &mut out);
        assert_eq!(out.targets_m.len(), 3);
        assert_eq!(out.fresh, dt.is_finite() && dt > 0.0);
        assert!(out
            .targets_m
            .iter()
            .chain(&out.ref_vel_mps)
            .all(|v| v.iter().all(|x| x.is_finite())));
    }
    let bad = ImpedanceParams {
        stiffness: 0.0,
        ..SOFT
    };
    assert!(SwarmController::new(bad, 2, ControlConfig::default(), Vector2::zeros(), 1.0).is_err());
}

#[test]
fn tick_reuses_its_buffers() {
    let a = arena();
    let mut ctl =
        SwarmController::new(HARD, 8, ControlConfig::default(), Vector2::zeros(), 1.0).unwrap();
    let followers = vec![agent(Vector3::new(0.0, 0.0, 1.0)); 8];
    let mut out = TickOutput::default();
    let inp = |k: usize| TickInput {
        t_s: k as f64 / 48.0,
        dt_s: 1.0 / 48.0,
        leader: agent(Vector3::new(0.0, 0.0, 1.0)),
        followers: &followers,
        goal_m: Vector2::new(1.0, 1.0),
        obstacles: &[],
        arena: &a,
    };
    ctl.tick(&inp(0), &mut out);
    let ptr = out.targets_m.as_ptr();
    for k in 1..20 {
        ctl.tick(&inp(k), &mut out);
    }
    assert_eq!(ptr, out.targets_m.as_ptr());
}

mod whole_box {
    use super::*;
    use crate::params::{Range, HARD_RANGES, SOFT_RANGES};
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(12))]

        /// With the nonlinear parts included (end stop, speed caps, the
        /// leader waiting), every Table 1 parameter set of either kind at
        /// 24, 48 or 240 Hz keeps the links bounded, and the stretch decays
        /// once the leader has arrived.
        #[test]
        fn links_stay_bounded_and_settle(
            hard in any::<bool>(),
            u in prop::array::uniform5(0.0f64..=1.0),
            hz in prop::sample::select(vec![24.0, 48.0, 240.0]),
        ) {
            let r = if hard { HARD_RANGES } else { SOFT_RANGES };
            let at = |x: Range, u: f64| x.min + u * (x.max - x.min);
            let p = ImpedanceParams {
                mass: at(r.mass, u[0]),
                stiffness: at(r.stiffness, u[1]),
                damping: at(r.damping, u[2]),
                force: at(r.force, u[3]),
                separation: at(r.separation, u[4]),
            };
            let a = arena();
            let start = Vector2::new(-1.5, 0.0);
            let mut ctl = SwarmController::new(p, 2, ControlConfig::default(), start, 1.0).unwrap();
            let mut pos: Vec<Vector3<f64>> =
                ctl.start_positions(&a).into_iter().map(|q| Vector3::new(q.x, q.y, 1.0)).collect();
            let mut out = TickOutput::default();
            let (mut peak, mut arrived, mut at_arrival) = (0.0f64, false, 0.0);
            let ticks = (60.0 * hz) as usize;
            for k in 0..ticks {
                let followers: Vec<AgentState> = pos[1..].iter().map(|q| agent(*q)).collect();
                let inp = TickInput {
                    t_s: k as f64 / hz,
                    dt_s: 1.0 / hz,
                    leader: agent(pos[0]),
                    followers: &followers,
                    goal_m: Vector2::new(1.5, 0.0),
                    obstacles: &[],
                    arena: &a,
                };
                ctl.tick(&inp, &mut out);
                pos.copy_from_slice(&out.targets_m);
                let s = out.stretch_m.iter().copied().fold(0.0, f64::max);
                prop_assert!(s.is_finite());
                peak = peak.max(s);
                if !arrived && (pos[0].xy() - Vector2::new(1.5, 0.0)).norm() < 0.01 {
                    arrived = true;
                    at_arrival = s.max(1e-3);
                }
            }
            let end = out.stretch_m.iter().copied().fold(0.0, f64::max);
            prop_assert!(peak <= ControlConfig::default().max_stretch_m + 0.5, "peak stretch {peak}");
            prop_assert!(arrived, "leader never arrived");
            prop_assert!(end < 0.5 * at_arrival.max(0.1), "stretch {end} did not decay from {at_arrival}");
        }
    }
}

/// Drones that hover a constant 0.2 m short (−x) of the setpoint they were
/// sent, as a drone does whose onboard integral still has to build up.
fn lagging_ticks(ctl: &mut SwarmController, n: usize, ticks: usize, hold: bool) -> TickOutput {
    let a = arena();
    let lag = Vector3::new(-0.2, 0.0, 0.0);
    let mut sent = hovering_at_start(ctl, &a);
    let mut out = TickOutput::default();
    for k in 0..ticks {
        let pos: Vec<Vector3<f64>> = sent.iter().map(|p| p + lag).collect();
        let followers: Vec<AgentState> = pos[1..].iter().map(|p| agent(*p)).collect();
        let inp = TickInput {
            t_s: k as f64 / 48.0,
            dt_s: 1.0 / 48.0,
            leader: agent(pos[0]),
            followers: &followers,
            goal_m: Vector2::zeros(),
            obstacles: &[],
            arena: &a,
        };
        if hold {
            ctl.hold_tick(&inp, &mut out);
        } else {
            ctl.tick(&inp, &mut out);
        }
        assert_eq!(out.targets_m.len(), n + 1);
        sent.copy_from_slice(&out.targets_m);
    }
    out
}

#[test]
fn setpoints_cancel_the_estimated_onboard_integral() {
    let cfg = ControlConfig::default();
    let dsl = crate::sim::pid::ONBOARD_INTEGRAL;
    let mut ctl = SwarmController::new(HARD, 2, cfg, Vector2::zeros(), 1.0)
        .unwrap()
        .with_onboard(dsl);
    // The estimate integrates the 0.2 m error from the second tick on
    // (less the little the references drift, as the drones start off them).
    let ticks = 96;
    let out = lagging_ticks(&mut ctl, 2, ticks, false);
    let integral = 0.2 * (ticks - 1) as f64 / 48.0;
    for (t, r) in out.targets_m.iter().zip(&out.ref_pos_m) {
        let want = r.x - dsl.per_s * integral;
        assert!((t.x - want).abs() < 1e-3, "{} vs {want}", t.x);
        // Sideways, only the little the references drift (the drones follow
        // them one tick late).
        assert!((t.y - r.y).abs() < 1e-3, "{} vs {}", t.y, r.y);
    }
    // Clipped as the onboard PID clips it: the pull never exceeds ratio × clip.
    let out = lagging_ticks(&mut ctl, 2, 48 * 30, false);
    for (t, r) in out.targets_m.iter().zip(&out.ref_pos_m) {
        let pull = r.x - t.x;
        let max = dsl.per_s * dsl.clip_m_s;
        assert!(pull > 0.0 && pull <= max + 1e-9, "{pull}");
    }
    // A fleet without an onboard integral (real Crazyflies, the default):
    // the setpoints are the references.
    let mut ctl = SwarmController::new(HARD, 2, cfg, Vector2::zeros(), 1.0).unwrap();
    assert_eq!(ctl.onboard(), OnboardIntegral::NONE);
    let out = lagging_ticks(&mut ctl, 2, ticks, false);
    assert_eq!(out.targets_m, out.ref_pos_m);
}

#[test]
fn hold_stops_the_references_and_leads_the_landing_drift() {
    let cfg = ControlConfig::default();
    let mut ctl = SwarmController::new(HARD, 2, cfg, Vector2::zeros(), 1.0)
        .unwrap()
        .with_onboard(crate::sim::pid::ONBOARD_INTEGRAL);
    let before = lagging_ticks(&mut ctl, 2, 96, false);
    let held = lagging_ticks(&mut ctl, 2, 1, true);
    for i in 0..3 {
        let r = before.ref_pos_m[i];
        let pull = r.x - before.targets_m[i].x;
        assert!(pull > 0.01, "{pull}");
        // Held one pull short of the reference, the setpoint one more short.
        assert!((held.ref_pos_m[i].x - (r.x - pull)).abs() < 0.01);
        assert!((held.targets_m[i].x - (r.x - 2.0 * pull)).abs() < 0.02);
        assert_eq!(held.ref_vel_mps[i], Vector3::zeros());
    }
}

/// The leader waits for its most stretched follower in a small swarm, but
/// a large one is not held to its single worst straggler: it waits for the
/// ⌈N/10⌉-th most stretched.
#[test]
fn the_leader_waits_for_the_tenth_percentile_straggler() {
    let cfg = ControlConfig::default();
    let c = HARD.separation;
    let mut scratch = Vec::new();
    let stretched = 2.0 * c;
    // Four followers, one stretched to the full stop: the leader stops.
    let mut lags = vec![0.0; 4];
    lags[2] = stretched;
    assert_eq!(
        leader::wait_cap(&HARD, &cfg, &lags, &[0.0; 4], &mut scratch),
        0.0
    );
    // The same follower stuck: not waited for.
    let mut stuck = vec![0.0; 4];
    stuck[2] = crate::control::config::tuning::STUCK_AFTER_S;
    assert_eq!(
        leader::wait_cap(&HARD, &cfg, &lags, &stuck, &mut scratch),
        1.0
    );
    // A hundred followers: nine stragglers do not stop the leader, ten do.
    let mut lags = vec![0.0; 100];
    for l in lags.iter_mut().take(9) {
        *l = stretched;
    }
    assert_eq!(
        leader::wait_cap(&HARD, &cfg, &lags, &[0.0; 100], &mut scratch),
        1.0
    );
    lags[9] = stretched;
    assert_eq!(
        leader::wait_cap(&HARD, &cfg, &lags, &[0.0; 100], &mut scratch),
        0.0
    );
}

/// A follower far behind its slot has right of way over one on its slot:
/// it does not feel the other's push, and plans no detour round it; the
/// one on its slot still keeps its full distance from it.
#[test]
fn a_lagging_follower_has_right_of_way() {
    let start = Vector2::new(0.0, 0.0);
    let mut ctl = SwarmController::new(HARD, 2, ControlConfig::default(), start, 1.0).unwrap();
    let c = HARD.separation;
    // Follower 0 lags by 2c, follower 1 sits on its slot, 0.8·gap apart.
    ctl.row_lag_m.copy_from_slice(&[2.0 * c, 0.0]);
    let p0 = Vector2::new(1.0, 1.0);
    let p1 = p0 + Vector2::new(0.8 * ctl.gap_m, 0.0);
    ctl.drone_pts = vec![start, p0, p1];
    ctl.drone_grid.rebuild(&ctl.drone_pts, 2.0 * ctl.gap_m);
    assert_eq!(ctl.separation_push(1, p0), Vector2::zeros());
    assert!(
        ctl.separation_push(2, p1).x > 0.0,
        "the one on its slot steps aside"
    );
    ctl.discs.clear();
    let blocking = ctl.push_drone_discs(1, p0);
    assert_eq!(
        blocking, 1,
        "only the leader's disc blocks: {:?}",
        ctl.discs
    );
    let yielding = ctl.discs[blocking];
    assert!(yielding.radius_m < ctl.gap_m);
    assert!(yielding.radius_m > ctl.cfg.min_drone_gap_floor_m);
    ctl.discs.clear();
    assert_eq!(
        ctl.push_drone_discs(2, p1),
        2,
        "the other keeps its full disc"
    );
    assert!(ctl.discs.iter().all(|d| d.radius_m >= ctl.gap_m));
}

/// How far the leader's reference has run ahead of a drone that never
/// leaves its start (m), after `ticks`.
fn lead_of_a_held_drone(obstacles: &[ObstacleView], ticks: usize) -> f64 {
    let outs = fly_with(HARD, 1, obstacles, ticks, false);
    let last = outs.last().expect("at least one tick");
    (last.ref_pos_m[0].xy() - Vector2::new(-1.5, 0.0)).norm()
}

#[test]
fn near_a_person_a_reference_leads_its_drone_by_at_most_the_cap_times_the_lag() {
    let cfg = ControlConfig::default();
    // In the open the reference runs the whole leash ahead of a stuck drone
    // (the leash is applied before this tick's step, at most a cruise
    // step).
    let step = cfg.max_speed_mps / 48.0;
    let open = lead_of_a_held_drone(&[], 48 * 3);
    assert!(
        open >= cfg.leash_m - 1e-9 && open <= cfg.leash_m + step + 1e-9,
        "{open}"
    );
    // Beside a person (0.55 m from the body) no further than 0.5 m/s × 0.5 s:
    // a drone that fell behind is pulled on at about the slow speed.
    let person = ObstacleView::new(
        Vector2::new(-1.5, 0.8),
        Vector2::zeros(),
        0.25,
        ObstacleKind::Soft,
    );
    let near = lead_of_a_held_drone(&[person], 48 * 3);
    let want = cfg.soft_speed_mps * cfg.tracking_lag_s;
    assert!(
        near <= want + step + 1e-9 && near > 0.5 * want,
        "{near} vs {want}"
    );
}

/// Two drones whose references are driven straight through each other
/// (nearly head-on, 0.5 m/s each), the drones trailing them by the tracking
/// lag; with or without `keep_paths_apart`. Returns the drones' closest
/// approach and the references' largest step per tick.
fn trade_sides(part: bool) -> (f64, f64) {
    let cfg = ControlConfig::default();
    let mut ctl = SwarmController::new(HARD, 1, cfg, Vector2::zeros(), 1.0).unwrap();
    let dt = 1.0 / 48.0;
    let mut m = [Vector2::new(-0.4, 0.0), Vector2::new(0.4, -0.05)];
    let v = [Vector2::new(0.5, 0.0), Vector2::new(-0.5, 0.0)];
    ctl.leader.p = m[0];
    ctl.followers[0].p = m[1];
    let (mut closest, mut step) = (f64::INFINITY, 0.0f64);
    for _ in 0..(3.0 / dt) as usize {
        let before = [ctl.leader.p, ctl.followers[0].p];
        ctl.leader = Ref {
            p: before[0] + v[0] * dt,
            v: v[0],
        };
        ctl.followers[0] = Ref {
            p: before[1] + v[1] * dt,
            v: v[1],
        };
        ctl.last_meas = vec![Some(m[0]), Some(m[1])];
        if part {
            ctl.keep_paths_apart(dt);
        }
        let r = [ctl.leader.p, ctl.followers[0].p];
        for k in 0..2 {
            step = step.max((r[k] - before[k]).norm());
            m[k] += (r[k] - m[k]) * (dt / cfg.tracking_lag_s);
        }
        closest = closest.min((m[0] - m[1]).norm());
    }
    (closest, step)
}

#[test]
fn drones_trading_sides_are_not_sent_through_each_other() {
    let cfg = ControlConfig::default();
    let (crashed, _) = trade_sides(false);
    assert!(crashed < 0.1, "{crashed}");
    let (closest, step) = trade_sides(true);
    assert!(closest >= 0.15, "{closest}");
    assert!(step <= cfg.safety_speed_mps / 48.0 + 1e-9, "{step}");

    // Side by side at the same pace (a ring in cruise): nothing moves.
    let m0 = Vector2::zeros();
    let mut ctl = SwarmController::new(HARD, 1, cfg, Vector2::zeros(), 1.0).unwrap();
    let lead = Vector2::new(0.3, 0.0);
    ctl.last_meas = vec![Some(m0), Some(Vector2::new(0.0, 0.4))];
    ctl.leader.p = m0 + lead;
    ctl.followers[0].p = Vector2::new(0.0, 0.4) + lead;
    let before = (ctl.leader, ctl.followers[0]);
    ctl.keep_paths_apart(1.0 / 48.0);
    assert_eq!((ctl.leader, ctl.followers[0]), before);
}

#[test]
fn a_push_out_of_a_disc_never_carries_a_reference_across_the_line_beside_a_post() {
    let gate = Gate {
        posts: [[0.0, 0.5], [0.0, -0.5]],
        post_radius: 0.05,
    };
    let mut ctl = SwarmController::new(
        SOFT,
        2,
        ControlConfig::default(),
        Vector2::new(-1.5, 0.0),
        1.0,
    )
    .unwrap()
    .with_gate(&gate, Vector2::new(1.5, 0.0), &[])
    .unwrap();
    let fence = Fence::new(&arena(), 0.05, 0.3, 1.0);
    let dt = 1.0 / 48.0;
    let speed = ctl.config().safety_speed_mps;
    let progress = |c: &SwarmController, p: Vector2<f64>| c.gate().unwrap().progress_m(p);
    // A reference 2 cm before the line, 0.4 m beside the lower post, steps
    // into a neighbour's disc that reaches up to the line: pushed out of
    // the disc, it would land on the line's far side.
    for y in [-0.9, 0.0] {
        let from = Vector2::new(-0.02, y);
        let step = Vector2::new(-0.021, y);
        ctl.discs = vec![Disc {
            centre_m: Vector2::new(-0.40, y),
            radius_m: 0.40,
        }];
        let pushed = safety::safe_target(from, step, dt, speed, &ctl.discs, &fence);
        assert!(progress(&ctl, pushed) >= 0.0, "the case is one: {pushed:?}");
        let p = ctl.safe_step(from, step, dt, &fence);
        if y == 0.0 {
            // In the opening the push stands.
            assert_eq!(p, pushed);
        } else {
            assert!(progress(&ctl, p) < 0.0, "crossed beside the post: {p:?}");
            assert!(ctl.discs[0].depth_m(p) <= ctl.discs[0].depth_m(from) + 1e-12);
        }
    }
}

/// A ring shrunk to land by a wall keeps its own spacing: with the full
/// ring's, the references repelled each other and the leader, and the
/// followers hovered ~0.14 m out of their slots to the landing.
#[test]
fn a_ring_shrunk_for_clear_ground_lands_its_followers_on_its_slots() {
    let params = ImpedanceParams {
        mass: 4.1,
        stiffness: 0.9,
        damping: 2.0,
        force: 0.2,
        separation: 0.9,
    };
    let cfg = ControlConfig::default();
    let a = arena();
    let fence = Fence::new(&a, cfg.geofence_margin_m, cfg.ceiling_margin_m, 1.0);
    let (start, goal) = (Vector2::new(-1.0, -1.0), Vector2::new(1.45, 1.45));
    let ground = placement::Ground {
        start_m: start,
        goal_m: goal,
        obstacles: &[],
        fixed: &[],
        names: &[],
        fence: &fence,
        gate: None,
    };
    let mut ctl = SwarmController::new(params, 2, cfg, start, 1.0)
        .unwrap()
        .with_clear_ground(&ground)
        .unwrap();
    let scale = ctl.placement().scale;
    assert!(scale < 0.8, "the corner shrinks the ring: {scale}");
    let slots = ctl.slot_offsets().to_vec();
    let outs = fly_controller(&mut ctl, goal, &[], 48 * 30, true);
    let pos = &outs.last().unwrap().targets_m;
    assert!((pos[0].xy() - goal).norm() < 0.05, "{:?}", pos[0]);
    for (p, o) in pos[1..].iter().zip(&slots) {
        let off = (p.xy() - (pos[0].xy() + o)).norm();
        assert!(off < 0.05, "a follower {off:.3} m off its slot");
    }
}
