//! The mission report on hand-made trajectories with known answers: metrics
//! (clearances, moving obstacles, gate posts, contacts as events, speeds),
//! the CSV, and the plots (valid, non-blank PNG and SVG).
//!
//! Set `IMPEDANCEGPT_REPORT_DIR=DIR` to keep the plots for viewing.

use impedancegpt::report::{
    goal_arrival_s, metrics, metrics_json, plot_speeds, plot_top_down, write_csv, Role, Sample,
    Trajectory, CSV_HEADER,
};
use impedancegpt::scene::Scene;
use std::path::PathBuf;

const EPS: f64 = 1e-9;

fn scene(obstacles: &str, gate: bool) -> Scene {
    let gate = if gate {
        r#""gate": { "posts": [[0.0, 0.8], [0.0, -0.8]], "post_radius": 0.05 },"#
    } else {
        ""
    };
    let text = format!(
        r#"{{ "version": 1, "name": "t",
        "arena": {{ "min": [-2.0, -2.0], "max": [2.0, 2.0], "ceiling": 2.5 }},
        "start": [-1.6, 0.0], "goal": [1.6, 0.0], {gate}
        "swarm": {{ "followers": 2 }}, "obstacles": [{obstacles}] }}"#
    );
    Scene::from_json_str(&text, "test").unwrap()
}

fn sample(t_s: f64, pos_m: [f64; 3], vel_mps: [f64; 3]) -> Sample {
    Sample {
        t_s,
        pos_m,
        vel_mps,
        setpoint_m: pos_m,
        deflection_m: 0.0,
        slot_m: None,
    }
}

/// One drone flying along y = `y` from x = -1 to x = 1 at 1 m/s, z = 1.
fn straight_pass(y: f64) -> Trajectory {
    let mut t = Trajectory::new(vec![Role::Leader]);
    for k in 0..=200 {
        let ts = k as f64 * 0.01;
        t.push(0, sample(ts, [-1.0 + ts, y, 1.0], [1.0, 0.0, 0.0]));
    }
    t
}

const HARD_AT_ORIGIN: &str =
    r#"{ "kind": "hard", "label": "stand", "pos": [0.0, 0.0], "radius": 0.1 }"#;

#[test]
fn clearance_of_a_pass_at_a_known_distance() {
    let m = metrics(&scene(HARD_AT_ORIGIN, false), &straight_pass(0.4), None);
    assert!((m.min_clearance_hard_m.unwrap() - 0.3).abs() < EPS);
    assert_eq!(m.min_clearance_soft_m, None);
    assert_eq!(m.min_drone_distance_m, None);
    assert_eq!(m.collisions, 0);
    assert!(!m.reached_goal);
    assert_eq!(m.time_to_goal_s, None);
}

#[test]
fn gate_posts_are_hard_obstacles() {
    // Posts at (0, ±0.8), radius 0.05; the pass along y = 0.5 is 0.3 from the upper one.
    let m = metrics(&scene("", true), &straight_pass(0.5), None);
    assert!((m.min_clearance_hard_m.unwrap() - 0.25).abs() < EPS);
    assert_eq!(m.min_clearance_soft_m, None);
    let through = metrics(&scene("", true), &straight_pass(0.78), None);
    assert_eq!(through.collisions, 1);
}

#[test]
fn a_moving_obstacle_is_measured_where_it_is_at_each_time() {
    // The human walks from (-1, 0) to (1, 0) in 2 s, past a drone hovering at (0, 0.5).
    let soft = r#"{ "kind": "soft", "label": "human", "pos": [-1.0, 0.0], "radius": 0.25,
                    "path": [[0.0, -1.0, 0.0], [2.0, 1.0, 0.0]] }"#;
    let mut t = Trajectory::new(vec![Role::Leader]);
    for k in 0..=200 {
        t.push(0, sample(k as f64 * 0.01, [0.0, 0.5, 1.0], [0.0; 3]));
    }
    let m = metrics(&scene(soft, false), &t, None);
    assert!((m.min_clearance_soft_m.unwrap() - 0.25).abs() < EPS);
    assert_eq!(m.min_clearance_hard_m, None);
    assert_eq!(m.collisions, 0);

    // A drone hovering where the human stood at t = 0 is hit only at the start.
    let mut t = Trajectory::new(vec![Role::Leader]);
    for k in 0..=200 {
        t.push(0, sample(k as f64 * 0.01, [-1.0, 0.0, 1.0], [0.0; 3]));
    }
    let m = metrics(&scene(soft, false), &t, None);
    assert_eq!(m.collisions, 1);
    assert!((m.min_clearance_soft_m.unwrap() + 0.25).abs() < EPS);
}

#[test]
fn obstacle_contacts_are_counted_as_events() {
    // Fly through the stand (20 samples inside), back out, and through again.
    let mut t = Trajectory::new(vec![Role::Leader]);
    let xs: Vec<f64> = (0..=60)
        .chain((0..=60).rev())
        .map(|k| -0.3 + k as f64 * 0.01)
        .collect();
    for (k, x) in xs.iter().enumerate() {
        t.push(0, sample(k as f64 * 0.01, [*x, 0.0, 1.0], [0.0; 3]));
    }
    let m = metrics(&scene(HARD_AT_ORIGIN, false), &t, None);
    assert_eq!(m.collisions_obstacle, 2);
    assert_eq!(m.collisions, 2);
    assert!((m.min_clearance_hard_m.unwrap() + 0.1).abs() < EPS);
}

#[test]
fn two_drones_touching_twice_are_two_collisions() {
    let mut t = Trajectory::new(vec![Role::Leader, Role::Follower]);
    // B approaches A, stays 0.05 m away for 20 samples, leaves, and comes back.
    let gaps: Vec<f64> = [
        vec![0.5, 0.3],
        vec![0.05; 20],
        vec![0.3],
        vec![0.08; 5],
        vec![0.4],
    ]
    .concat();
    for (k, g) in gaps.iter().enumerate() {
        let ts = k as f64 * 0.1;
        t.push(0, sample(ts, [0.0, 0.0, 1.0], [0.0; 3]));
        t.push(1, sample(ts, [0.0, *g, 1.0], [0.0; 3]));
    }
    let m = metrics(&scene("", false), &t, None);
    assert_eq!(m.collisions_drone, 2);
    assert_eq!(m.collisions, 2);
    assert!((m.min_drone_distance_m.unwrap() - 0.05).abs() < EPS);
}

#[test]
fn drones_on_the_ground_do_not_count() {
    let mut t = Trajectory::new(vec![Role::Leader, Role::Follower]);
    // Side by side on the ground inside the stand's radius, then take off apart.
    for k in 0..10 {
        let ts = k as f64 * 0.1;
        t.push(0, sample(ts, [0.0, 0.0, 0.0], [0.0; 3]));
        t.push(1, sample(ts, [0.02, 0.0, 0.04], [0.0; 3]));
    }
    for k in 10..20 {
        let ts = k as f64 * 0.1;
        t.push(0, sample(ts, [0.0, 1.0, 1.0], [0.0; 3]));
        t.push(1, sample(ts, [0.0, 1.5, 1.0], [0.0; 3]));
    }
    let m = metrics(&scene(HARD_AT_ORIGIN, false), &t, None);
    assert_eq!(m.collisions, 0);
    assert!((m.min_drone_distance_m.unwrap() - 0.5).abs() < EPS);
    assert!((m.min_clearance_hard_m.unwrap() - 0.9).abs() < EPS);
}

#[test]
fn speeds_are_raw_maxima_per_role() {
    let mut t = Trajectory::new(vec![Role::Leader, Role::Follower, Role::Follower]);
    for k in 0..50 {
        let ts = k as f64 * 0.02;
        // One spike of (1.2, 1.6, 0) = 2.0 m/s for the leader at tick 17.
        let lead = if k == 17 {
            [1.2, 1.6, 0.0]
        } else {
            [0.5, 0.0, 0.0]
        };
        t.push(0, sample(ts, [ts, 0.0, 1.0], lead));
        t.push(
            1,
            sample(
                ts,
                [ts, 0.5, 1.0],
                [0.0, 0.0, if k == 3 { -0.9 } else { 0.1 }],
            ),
        );
        t.push(2, sample(ts, [ts, -0.5, 1.0], [0.3, 0.4, 0.0]));
    }
    let m = metrics(&scene("", false), &t, Some(0.98));
    assert!((m.max_speed_leader_mps - 2.0).abs() < EPS);
    // Horizontal speed: follower 1's vertical 0.9 m/s spike does not count,
    // follower 2's (0.3, 0.4) does.
    assert!((m.max_speed_followers_mps - 0.5).abs() < EPS);
    assert!(m.reached_goal);
    assert_eq!(m.time_to_goal_s, Some(0.98));
}

#[test]
fn deflection_is_averaged_over_active_links() {
    let mut t = Trajectory::new(vec![Role::Leader, Role::Follower]);
    for k in 0..10 {
        let ts = k as f64 * 0.1;
        t.push(0, sample(ts, [0.0, 0.0, 1.0], [0.0; 3]));
        let mut s = sample(ts, [0.0, 0.5, 1.0], [0.0; 3]);
        s.deflection_m = if k < 4 { 0.1 * (k + 1) as f64 } else { 0.0 };
        t.push(1, s);
    }
    let m = metrics(&scene("", false), &t, None);
    assert!((m.mean_deflection_m - 0.25).abs() < EPS);
    assert!((m.max_deflection_m - 0.4).abs() < EPS);
}

#[test]
fn json_has_the_simulate_fields() {
    let m = metrics(
        &scene(HARD_AT_ORIGIN, false),
        &straight_pass(0.4),
        Some(1.5),
    );
    let j = metrics_json(&m);
    assert_eq!(j["reached_goal"], true);
    assert_eq!(j["time_to_goal_s"], 1.5);
    assert_eq!(j["collisions"], 0);
    assert!((j["min_clearance_m"]["hard"].as_f64().unwrap() - 0.3).abs() < EPS);
    assert!(j["min_clearance_m"]["soft"].is_null());
    assert!(j["min_clearance_m"]["drones"].is_null());
    assert_eq!(j["max_speed_mps"]["leader"], 1.0);
    assert_eq!(j["max_speed_mps"]["followers"], 0.0);
    assert_eq!(j["mean_deflection_m"], 0.0);
    // A lone leader: no formation to report.
    assert!(j["formation"].is_null());
    assert!(j["settle_time_s"].is_null());
    let keys: Vec<&String> = j.as_object().unwrap().keys().collect();
    assert_eq!(keys.len(), 8, "{keys:?}");
}

#[test]
fn goal_arrival_is_the_first_leader_sample_within_tolerance() {
    // The pass along y = 0 reaches x = 0.95 (0.05 from a goal at x = 1) at t = 1.95.
    let mut s = scene("", false);
    s.goal = [1.0, 0.0];
    let t = straight_pass(0.0);
    let at = goal_arrival_s(&s, &t, 0.055).unwrap();
    assert!((at - 1.95).abs() < 1e-6, "{at}");
    assert_eq!(goal_arrival_s(&s, &straight_pass(1.0), 0.1), None);
}

/// A grid of drones (spacing 0.3 m) drifting in x; drones 0 and 1 touch once.
fn swarm(drones: usize, ticks: usize) -> Trajectory {
    let mut roles = vec![Role::Follower; drones];
    roles[0] = Role::Leader;
    let mut t = Trajectory::with_capacity(roles, ticks);
    let cols = 40;
    for k in 0..ticks {
        let ts = k as f64 * 0.01;
        for d in 0..drones {
            let (c, r) = ((d % cols) as f64, (d / cols) as f64);
            let mut p = [-1.9 + 0.3 * c + 0.001 * ts, -1.9 + 0.3 * r, 1.0];
            if d == 1 && (100..120).contains(&k) {
                p[0] -= 0.25; // 0.05 m from drone 0
            }
            t.push(d, sample(ts, p, [0.001, 0.0, 0.0]));
        }
    }
    t
}

fn check_swarm(drones: usize, ticks: usize) {
    let traj = swarm(drones, ticks);
    let start = std::time::Instant::now();
    let m = metrics(&scene(HARD_AT_ORIGIN, false), &traj, None);
    eprintln!(
        "metrics for {drones} drones x {ticks} samples: {:.3} s",
        start.elapsed().as_secs_f64()
    );
    assert_eq!(m.collisions_drone, 1);
    assert!((m.min_drone_distance_m.unwrap() - 0.05).abs() < 1e-6);
}

#[test]
fn a_thousand_drones() {
    check_swarm(1000, 200);
}

/// The brief's size: `cargo test --test report -- --ignored --nocapture` prints the time.
#[test]
#[ignore]
fn a_thousand_drones_two_thousand_samples() {
    check_swarm(1000, 2000);
}

#[test]
fn csv_has_the_header_and_one_row_per_drone_per_tick() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("trajectory.csv");
    let t = swarm(3, 50);
    write_csv(&path, &t).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], CSV_HEADER);
    assert_eq!(
        CSV_HEADER,
        "t_s,drone,role,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps,sp_x_m,sp_y_m,sp_z_m,deflection_m,slot_x_m,slot_y_m"
    );
    assert_eq!(lines.len(), 1 + 3 * 50);
    assert!(lines[1].starts_with("0,0,leader,"));
    assert!(lines[2].starts_with("0,1,follower,"));
    assert!(lines.iter().all(|l| l.split(',').count() == 15));
    let err = write_csv(&dir.path().join("missing/dir/t.csv"), &t).unwrap_err();
    assert!(err.to_string().contains("missing"), "{err}");
}

fn plot_dir() -> (Option<tempfile::TempDir>, PathBuf) {
    match std::env::var_os("IMPEDANCEGPT_REPORT_DIR") {
        Some(d) => {
            std::fs::create_dir_all(&d).unwrap();
            (None, PathBuf::from(d))
        }
        None => {
            let t = tempfile::tempdir().unwrap();
            let p = t.path().to_path_buf();
            (Some(t), p)
        }
    }
}

/// A mission-like flight past a moving human, a stand and the gate, with
/// followers on a circle around the leader.
fn mission(followers: usize) -> (Scene, Trajectory) {
    let obstacles = r#"
        { "kind": "soft", "label": "human", "pos": [-0.8, 0.9], "radius": 0.25,
          "path": [[0.0, -0.8, 0.9], [6.0, -0.8, -0.9]] },
        { "kind": "hard", "label": "stand", "pos": [0.9, -0.3], "radius": 0.1 }"#;
    let mut s = scene(obstacles, true);
    s.goal_path = Some(vec![[0.0, 1.6, 0.0], [8.0, 1.5, 0.8]]);
    let mut roles = vec![Role::Follower; followers + 1];
    roles[0] = Role::Leader;
    let mut t = Trajectory::new(roles);
    let tau = std::f64::consts::TAU;
    for k in 0..=800 {
        let ts = k as f64 * 0.01;
        let u = ts / 8.0;
        for d in 0..=followers {
            let (ox, oy) = if d == 0 {
                (0.0, 0.0)
            } else {
                let a = tau * d as f64 / followers as f64 + tau / 4.0;
                (0.3 * a.cos(), 0.3 * a.sin())
            };
            let x = -1.6 + 3.2 * u + ox;
            let y = 0.35 * (u * tau).sin() + oy;
            let z = (ts * 2.0).min(1.0);
            let vx = 0.4 + 0.3 * (ts * 1.5 + d as f64).sin();
            t.push(d, sample(ts, [x, y, z], [vx, 0.2 * (ts * 2.0).cos(), 0.0]));
        }
    }
    (s, t)
}

fn check_png(path: &std::path::Path) -> image::RgbImage {
    let img = image::open(path).unwrap().to_rgb8();
    assert!(img.width() > 600 && img.height() > 300);
    let ink = img.pixels().filter(|p| p.0 != [255, 255, 255]).count();
    assert!(
        ink > 5000,
        "{}: only {ink} non-white pixels",
        path.display()
    );
    img
}

#[test]
fn plots_are_written_as_valid_svg_and_png() {
    let (_keep, dir) = plot_dir();
    let (s, t) = mission(2);
    let (svg, png) = (dir.join("trajectory.svg"), dir.join("trajectory.png"));
    plot_top_down(&s, &t, "test mission: top-down", &svg, &png).unwrap();
    let img = check_png(&png);
    // The leader's blue is on the picture.
    assert!(img.pixels().any(|p| p.0 == [0x1f, 0x77, 0xb4]));
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg") && text.trim_end().ends_with("</svg>"));
    assert!(text.contains("leader") && text.contains("x (m)"));

    let (svg, png) = (dir.join("speeds.svg"), dir.join("speeds.png"));
    plot_speeds(&t, "test mission: speeds", &svg, &png).unwrap();
    check_png(&png);
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("speed (m/s)") && text.contains("follower 2"));

    // A large swarm gets one legend entry, and followers' max and mean speeds.
    let (_, big) = mission(30);
    let (svg, png) = (dir.join("swarm.svg"), dir.join("swarm.png"));
    plot_top_down(&s, &big, "31 drones", &svg, &png).unwrap();
    check_png(&png);
    assert!(std::fs::read_to_string(&svg)
        .unwrap()
        .contains("followers (30)"));
    let (svg, png) = (dir.join("swarm-speeds.svg"), dir.join("swarm-speeds.png"));
    plot_speeds(&big, "31 drones", &svg, &png).unwrap();
    check_png(&png);
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("followers (30): mean"));
}

#[test]
fn a_plot_into_a_missing_folder_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let (s, t) = mission(2);
    let svg = dir.path().join("nope/trajectory.svg");
    let err = plot_top_down(&s, &t, "x", &svg, &dir.path().join("t.png")).unwrap_err();
    assert!(err.to_string().contains("nope"), "{err}");
}
