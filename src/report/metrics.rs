//! Flight metrics from a trajectory log and its scene (docs/json.md, the
//! `simulate` JSON). Pure: no I/O, no filtering of the recorded data.
//!
//! Rules, in one place:
//! - Only *airborne* samples (z > [`AIRBORNE_MIN_Z_M`]) count for clearances,
//!   drone distances and collisions, so drones resting on the ground before
//!   take-off or after landing are not contacts.
//! - Obstacles are vertical cylinders: clearance is the *horizontal* distance
//!   from a drone's centre to the obstacle's centre at that sample's time
//!   (obstacles may move along their path) minus the obstacle's radius.
//! - Gate posts are hard obstacles (radius `gate.post_radius`) for clearance
//!   and collisions, although the description does not count them.
//! - Drone distance is the 3-D distance between two drones' centres at the
//!   same tick (sample index).
//! - A collision is a contact *event*: a drone–obstacle pair going from
//!   clearance ≥ 0 to clearance < 0, or a drone–drone pair going from centres
//!   ≥ [`DRONE_CONTACT_M`] apart to closer. A contact lasting many samples is
//!   one collision for that pair; leaving and touching again is a second one.
//!   The rule and the counting are the simulator's own
//!   ([`crate::geometry::contact`]), applied here to the recorded ticks.
//! - Speeds are the norm of the recorded velocity, raw (never smoothed or
//!   clipped), over every sample; non-finite samples are skipped.

use super::trajectory::{Role, Trajectory};
use crate::geometry::contact::{cylinder_clearance_m, touches_cylinder, ContactEvents, Pair};
use crate::params::ObstacleKind;
use crate::scene::Scene;
use nalgebra::Vector2;

/// The contact rule's constants, defined (with their reasons) in
/// [`crate::geometry::contact`].
pub use crate::geometry::contact::{AIRBORNE_MIN_Z_M, DRONE_CONTACT_M};

/// What a flight achieved and how close it came to things.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Metrics {
    pub reached_goal: bool,
    pub time_to_goal_s: Option<f64>,
    /// Drone–obstacle plus drone–drone contact events.
    pub collisions: u32,
    pub collisions_obstacle: u32,
    pub collisions_drone: u32,
    /// Smallest surface clearance to a hard obstacle or gate post (None if none).
    pub min_clearance_hard_m: Option<f64>,
    /// Smallest surface clearance to a soft obstacle (None if none).
    pub min_clearance_soft_m: Option<f64>,
    /// Smallest centre distance between two airborne drones (None if < 2 drones).
    pub min_drone_distance_m: Option<f64>,
    /// Largest horizontal speed of the leader (see [`super::horizontal_speed_mps`]).
    pub max_speed_leader_mps: f64,
    /// Largest horizontal speed of any follower (0 when there are none).
    pub max_speed_followers_mps: f64,
    /// Mean obstacle-link deflection over the airborne samples with an
    /// active link (`deflection_m > 0`), all drones; 0 when no link formed.
    pub mean_deflection_m: f64,
    pub max_deflection_m: f64,
    /// Time of the last sample.
    pub duration_s: f64,
    /// How well the followers held their slots in the cruise (None without
    /// followers or cruise); see `report::formation`.
    pub formation: Option<super::formation::FormationMetrics>,
    /// After the leader's last turn or stop, the time until every follower
    /// was within 0.1 m of its slot (None if never).
    pub settle_time_s: Option<f64>,
}

/// Compute every metric. `goal_reached_at_s` is the mission's own verdict
/// (when the leader reached the goal); see [`goal_arrival_s`] to derive it.
pub fn metrics(scene: &Scene, traj: &Trajectory, goal_reached_at_s: Option<f64>) -> Metrics {
    let obstacles = Obstacles::of(scene);
    let (collisions_obstacle, min_hard, min_soft) = obstacle_pass(&obstacles, scene, traj);
    let (collisions_drone, min_drones) = super::closest::drone_pass(traj);
    let (mut lead, mut foll) = (0.0_f64, 0.0_f64);
    let (mut defl_sum, mut defl_n, mut defl_max) = (0.0, 0_u64, 0.0_f64);
    for (d, samples) in traj.samples.iter().enumerate() {
        let leader = traj.role(d) == Role::Leader;
        for s in samples {
            let v = s.vel_mps;
            let speed = super::horizontal_speed_mps(v);
            if speed.is_finite() {
                if leader {
                    lead = lead.max(speed);
                } else {
                    foll = foll.max(speed);
                }
            }
            if airborne(s.pos_m) && s.deflection_m.is_finite() && s.deflection_m > 0.0 {
                defl_sum += s.deflection_m;
                defl_n += 1;
                defl_max = defl_max.max(s.deflection_m);
            }
        }
    }
    Metrics {
        reached_goal: goal_reached_at_s.is_some(),
        time_to_goal_s: goal_reached_at_s,
        collisions: collisions_obstacle.saturating_add(collisions_drone),
        collisions_obstacle,
        collisions_drone,
        min_clearance_hard_m: min_hard,
        min_clearance_soft_m: min_soft,
        min_drone_distance_m: min_drones,
        max_speed_leader_mps: lead,
        max_speed_followers_mps: foll,
        mean_deflection_m: if defl_n > 0 {
            defl_sum / defl_n as f64
        } else {
            0.0
        },
        max_deflection_m: defl_max,
        duration_s: traj.duration_s(),
        formation: super::formation::formation(traj),
        settle_time_s: super::formation::settle_time_s(traj),
    }
}

/// The metric fields of the `simulate` JSON (docs/json.md); the caller adds
/// `scene`, `retrieval` and `outputs`.
pub fn metrics_json(m: &Metrics) -> serde_json::Value {
    serde_json::json!({
        "reached_goal": m.reached_goal,
        "time_to_goal_s": m.time_to_goal_s,
        "collisions": m.collisions,
        "min_clearance_m": {
            "hard": m.min_clearance_hard_m,
            "soft": m.min_clearance_soft_m,
            "drones": m.min_drone_distance_m,
        },
        "max_speed_mps": { "leader": m.max_speed_leader_mps, "followers": m.max_speed_followers_mps },
        "mean_deflection_m": m.mean_deflection_m,
        "formation": m.formation,
        "settle_time_s": m.settle_time_s,
    })
}

/// Time of the first leader sample within `tolerance_m` (horizontally) of
/// the goal at that time, if any (docs/scene.md: the mission ends when the
/// leader is within 0.1 m of the goal).
pub fn goal_arrival_s(scene: &Scene, traj: &Trajectory, tolerance_m: f64) -> Option<f64> {
    let leader = traj.roles.iter().position(|r| *r == Role::Leader)?;
    traj.samples.get(leader)?.iter().find_map(|s| {
        let g = scene.goal_at(s.t_s);
        let d = (Vector2::new(s.pos_m[0], s.pos_m[1]) - g).norm();
        (d <= tolerance_m).then_some(s.t_s)
    })
}

pub(super) fn airborne(p: [f64; 3]) -> bool {
    crate::geometry::contact::airborne(p[2])
}

/// The scene's obstacles plus gate posts, as (hard?, radius, path index).
struct Obstacles {
    hard: Vec<bool>,
    radius_m: Vec<f64>,
    /// `Some(i)`: scene obstacle i (may move); `None`: a static post at `fixed`.
    source: Vec<Option<usize>>,
    fixed: Vec<Vector2<f64>>,
    /// Index of the first gate post (they follow the scene's obstacles).
    first_post: usize,
}

impl Obstacles {
    fn of(scene: &Scene) -> Self {
        let mut o = Obstacles {
            hard: Vec::new(),
            radius_m: Vec::new(),
            source: Vec::new(),
            fixed: Vec::new(),
            first_post: scene.obstacles.len(),
        };
        for (i, ob) in scene.obstacles.iter().enumerate() {
            o.hard.push(ob.kind == ObstacleKind::Hard);
            o.radius_m.push(ob.radius);
            o.source.push(Some(i));
            o.fixed.push(Vector2::new(ob.pos[0], ob.pos[1]));
        }
        if let Some(g) = &scene.gate {
            for p in g.posts {
                o.hard.push(true);
                o.radius_m.push(g.post_radius);
                o.source.push(None);
                o.fixed.push(Vector2::new(p[0], p[1]));
            }
        }
        o
    }

    fn len(&self) -> usize {
        self.hard.len()
    }

    /// The contact key of `drone` touching obstacle or post `j`.
    fn pair(&self, drone: usize, j: usize) -> Pair {
        match self.source[j] {
            Some(obstacle) => Pair::Obstacle { drone, obstacle },
            None => Pair::GatePost {
                drone,
                post: j - self.first_post,
            },
        }
    }

    fn positions_at(&self, scene: &Scene, t_s: f64, out: &mut Vec<Vector2<f64>>) {
        out.clear();
        out.extend(
            self.source
                .iter()
                .zip(&self.fixed)
                .map(|(src, fixed)| match src {
                    Some(i) => scene.obstacle_at(*i, t_s),
                    None => *fixed,
                }),
        );
    }
}

/// Drone–obstacle contact events and the smallest hard / soft clearances.
fn obstacle_pass(
    obs: &Obstacles,
    scene: &Scene,
    traj: &Trajectory,
) -> (u32, Option<f64>, Option<f64>) {
    let n = obs.len();
    if n == 0 {
        return (0, None, None);
    }
    // Obstacle positions per tick (flat, `n` per tick) at the sample times of
    // the longest log; a sample at another time gets its own positions.
    let reference = traj.samples.iter().max_by_key(|s| s.len());
    let (mut times, mut cache) = (Vec::new(), Vec::new());
    let mut own = Vec::with_capacity(n);
    for s in reference.into_iter().flatten() {
        obs.positions_at(scene, s.t_s, &mut own);
        times.push(s.t_s.to_bits());
        cache.extend_from_slice(&own);
    }
    let mut min_clearance = vec![f64::INFINITY; n];
    let mut events = 0_u32;
    let mut touching = Vec::new();
    // Drone by drone, in memory order: a drone's obstacle pairs share no key
    // with another drone's, so its samples are a sequence of checks of its own.
    for (d, samples) in traj.samples.iter().enumerate() {
        let mut counter = ContactEvents::new();
        for (k, s) in samples.iter().enumerate() {
            if airborne(s.pos_m) {
                let positions = match times.get(k) {
                    Some(t) if *t == s.t_s.to_bits() => &cache[k * n..(k + 1) * n],
                    _ => {
                        obs.positions_at(scene, s.t_s, &mut own);
                        &own[..]
                    }
                };
                let xy = Vector2::new(s.pos_m[0], s.pos_m[1]);
                for (j, (c, r)) in positions.iter().zip(&obs.radius_m).enumerate() {
                    let clearance_m = cylinder_clearance_m(xy, *c, *r);
                    min_clearance[j] = min_clearance[j].min(clearance_m);
                    if touches_cylinder(clearance_m) {
                        touching.push(obs.pair(d, j));
                    }
                }
            }
            counter.check(touching.drain(..), |_| s.pos_m[2], |_| {});
        }
        events = events.saturating_add(counter.obstacle_events());
    }
    let (mut min_hard, mut min_soft) = (f64::INFINITY, f64::INFINITY);
    for (&clearance, hard) in min_clearance.iter().zip(&obs.hard) {
        if *hard {
            min_hard = min_hard.min(clearance);
        } else {
            min_soft = min_soft.min(clearance);
        }
    }
    let any_hard = obs.hard.iter().any(|h| *h);
    let any_soft = obs.hard.iter().any(|h| !*h);
    let seen = |v: f64, any: bool| (any && v.is_finite()).then_some(v);
    (events, seen(min_hard, any_hard), seen(min_soft, any_soft))
}
