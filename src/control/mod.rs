//! The swarm's control laws, one pure tick at a time: an APF leader, followers
//! on impedance links, temporary obstacle links, drone–drone separation, and a
//! safety stage that always runs last. Owns the controller's state (link ODEs,
//! references, the stall detector); it never talks to a drone, reads a file or
//! looks at the clock: time and dt come in with every [`TickInput`].
//!
//! # Using it
//! ```text
//! let mut ctl = SwarmController::new(params, followers, ControlConfig::default(),
//!                                    leader_start_m, altitude_m)?;
//! let starts = ctl.start_positions(&scene.arena);  // [leader, followers…], fenced
//! loop at cfg.control_hz:
//!     obstacle_views(&scene, t_s, &mut obstacles);   // obstacles + gate posts at t
//!     ctl.tick(&TickInput { t_s, dt_s, leader, followers: &f, goal_m: scene.goal_at(t_s),
//!                           obstacles: &obstacles, arena: &scene.arena }, &mut out);
//!     send Setpoint::Position { pos_m: out.targets_m[i], .. } to drone i (0 = leader)
//! before a high-level landing: ctl.hold_tick(&input, &mut out) until every
//!     drone rests at out.ref_pos_m[i] (references stopped, stage 9)
//! ```
//! Each drone has a smooth *reference* (`out.ref_pos_m[i]`), integrated from
//! the previous reference (never a jump off the measured position), with
//! velocity `out.ref_vel_mps[i]`. A real Crazyflie's position setpoint has no
//! velocity feed-forward, so the onboard PID trails a moving setpoint (by
//! D/P = 0.5 s for the DSL PID) and, in a long cruise, winds up its position
//! integral; the setpoint sent, `out.targets_m[i]`, is the reference less
//! that integral's estimated pull (stage 9), so drones stop on their
//! references instead of overshooting them. Before the first tick a mission
//! stands the formation on clear ground (`with_clear_ground`, see
//! `placement`) and plans the gate passage (`with_gate`, see `gate`).
//!
//! # The laws (one tick)
//! 1. **Leader** (`apf`): the paper's APF — unit attraction × 1.5, repulsion
//!    1.5·(1/D − 1/d₀)/D² for obstacles (gate posts included) within
//!    d₀ = 0.45 m, D measured from the obstacle's radius + a drone margin
//!    (0.15 m hard, 0.40 m soft) and shrunk by a moving obstacle's approach.
//!    Each repulsion is weighted by how much its obstacle blocks the way
//!    (1 head-on, 0 beside), so passages stay passable; a tangential term
//!    circulates around blocking obstacles; near the goal the repulsion
//!    takes the GNRON form so an obstacle beside the goal cannot hold the
//!    leader off it. The attraction points at the goal when it is in sight,
//!    else at the carrot of a wavefront planner (`nav`) over the inflated
//!    obstacles (moving ones swept 2 s ahead) and the gate's line beside
//!    its posts (a wall: no drone crosses it there), so pockets are not
//!    local minima and, once across, the way never leads back round the
//!    gate; a stall detector flips the circulation and wall-follows as a
//!    last resort. Speed: cruise cap (1 m/s) × the waiting factor (3),
//!    0.5 m/s near people, braking to the goal (≤ √(1.2·a·dist),
//!    ≤ 1.5·dist); acceleration ≤ 2.5 m/s². Like a follower's, its step
//!    never crosses the gate's line beside a post (it slides along the
//!    line toward the opening), before the safety stage and again after
//!    it, whose push out of a disc could carry it over.
//! 2. **Followers** (`impedance`, `formation`, `gate`): slots on rings
//!    around the leader (radius c, the retrieved separation; turned or
//!    shrunk at take-off by `placement`), folded into columns that fit
//!    between a gate's posts (and between the still obstacles before and
//!    just past it) while the swarm passes it, each row its distance back
//!    along the leader's trail (`trail`), so the column bends round what
//!    the leader went round. Two followers that stand nearer each other's
//!    slots than their own trade them (`swarm::trade`). Each follower has a
//!    link, the paper's ODE m·Δẍ + d·Δẋ + k·Δx = −F·v_leader (plus a damped
//!    end stop beyond `max_stretch_m`), integrated exactly (matrix
//!    exponential, stable for every m, k, d > 0 at any rate) and driven by
//!    the leader's motion alone: the constraints never write into it. Its
//!    offset is where the follower should be: target = slot + Δx +
//!    obstacle deflection. The reference tracks the target (its velocity
//!    plus `goal_gain_per_s` × the way to go, at most the leader's cruise ×
//!    follower_max / max_speed), round the first obstacle keep-out or other
//!    drone's disc in the way (on a free side; an obstacle together with
//!    the still obstacles nearly touching it, as one group, keeping the side
//!    taken round still ones; a gate post alone), through the gate's mouth
//!    and never across the gate's line beside a post (checked again after the
//!    safety stage, as for the leader).
//! 3. **Pace and waiting**: the leader cruises at `pace_c_per_rad` · c ·
//!    √(k/m) (at most 1 m/s), so the steady trail F·v/k shrinks with k and
//!    m and grows with F. It waits for a follower lagging more than
//!    `stretch_free_frac` × c behind where its link puts it (full stop at
//!    `stretch_stop_frac` × c), unless that follower is stuck (held still,
//!    or not closing in while waited for, for 1.5 s); of a follower ahead
//!    of its place only the part of the lag across the leader's way counts
//!    (flying on closes the rest). Separately, every
//!    drone is capped at `soft_speed_mps` near people (the obstacle kinds
//!    nearby, not the parameters).
//! 4. **Obstacle links** (`obstacle_link`): within r_imp = 0.65 m of an
//!    obstacle's surface a follower's target is pushed away by up to
//!    gain·k_impF·r_imp (0.29 m for soft, half for hard) through a second
//!    ODE per kind, derived from the retrieved link by `ObstacleLinkRule`
//!    (its mass and damping ratio, 4× its natural frequency for people, 8×
//!    for stands).
//! 5. **Separation**: references repel within `drone_sep_frac` × the
//!    formation's spacing (c; found with `geometry::Grid`, so a tick is
//!    O(N)); the leader has right of way.
//! 6. **Narrow passages** (`passage`): where two still obstacles stand too
//!    close for their margins but far enough apart for a drone to keep the
//!    safety clearance from both, the margins (APF, guard, detours, the
//!    approach point) shrink to share the gap, never below the clearance;
//!    the leader plans through such a passage only where the margins leave
//!    no way at all.
//! 7. **Guard**: a velocity filter removes, progressively within d₀, the part
//!    of each reference's velocity (relative to a moving obstacle) that heads
//!    into an obstacle's keep-out circle, turning it tangential at the same
//!    speed.
//! 8. **Safety, always last** (`safety`): a leash to the measured drone,
//!    speed limit on the step, projection out of every obstacle's radius +
//!    clearance (0.10 m hard, 0.34 m soft, + its approach × 0.25 s) and of
//!    the other references' gap discs, geofence (arena − margin, ceiling −
//!    margin; the velocity toward a side is at most `fence_brake_per_s` ×
//!    the distance to it, so references slow down before the fence), and
//!    no NaN: a non-finite result holds the last good target. Then the
//!    drones' own paths (`swarm::separation::keep_paths_apart`): where two
//!    drones flying straight to their references would come within
//!    `min_drone_gap_floor_m` of each other (their references apart, the
//!    drones trailing them through each other), the reference of the one
//!    that gives way, else the other's, else both, is drawn back toward its
//!    drone, at most at the safety speed and never within the floor of
//!    another reference.
//! 9. **Onboard integral compensation** (only for a fleet whose drones have
//!    a horizontal position integral: the simulator's DSL PID; see
//!    [`OnboardIntegral`](crate::setpoint::OnboardIntegral), set with
//!    `SwarmController::with_onboard`): the controller integrates each
//!    drone's setpoint − measured position (trapezoid, clipped like the
//!    onboard PID) and sends setpoint = reference − `per_s` × that
//!    estimate, drawn back where its way from the reference meets an
//!    obstacle's keep-out (`safety::pulled_target`; at the posts the gate
//!    rule keeps it), then made safe like a reference (fence, keep-out
//!    discs). Its pull is small (≤ 0.25 m) and slow (an integral), so the
//!    setpoints of drones flying together move together.

pub mod apf;
pub mod config;
pub mod formation;
pub mod gate;
pub mod impedance;
pub mod nav;
pub mod obstacle_link;
pub mod passage;
pub mod placement;
pub mod safety;
mod swarm;
mod trail;

pub use config::{ConfigError, ControlConfig, ObstacleLinkRule, MIN_OBSTACLE_DAMPING_RATIO};
pub use swarm::{cruise_speed_mps, SwarmController};

use crate::params::ObstacleKind;
use crate::scene::{Arena, Scene};
use nalgebra::{Vector2, Vector3};

/// A drone as measured (world frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AgentState {
    pub pos_m: Vector3<f64>,
    pub vel_mps: Vector3<f64>,
}

/// An obstacle as the controller sees it at one instant: centre, velocity,
/// body radius and kind. Gate posts are hard obstacles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObstacleView {
    pub pos_m: Vector2<f64>,
    pub vel_mps: Vector2<f64>,
    pub radius_m: f64,
    pub kind: ObstacleKind,
    /// The most its keep-out may reach beyond its radius (m): infinite
    /// unless a narrow passage to a neighbour limits it. The controller sets
    /// it each tick (`passage::mark`); what a caller sets is overwritten.
    pub room_m: f64,
}

impl ObstacleView {
    pub fn new(
        pos_m: Vector2<f64>,
        vel_mps: Vector2<f64>,
        radius_m: f64,
        kind: ObstacleKind,
    ) -> Self {
        ObstacleView {
            pos_m,
            vel_mps,
            radius_m,
            kind,
            room_m: f64::INFINITY,
        }
    }
}

/// What one tick needs. `followers` holds the followers' measured states in
/// slot order (entries beyond the controller's count are ignored; missing
/// or non-finite ones are treated as unknown).
#[derive(Debug, Clone, Copy)]
pub struct TickInput<'a> {
    pub t_s: f64,
    pub dt_s: f64,
    pub leader: AgentState,
    pub followers: &'a [AgentState],
    pub goal_m: Vector2<f64>,
    pub obstacles: &'a [ObstacleView],
    pub arena: &'a Arena,
}

/// What one tick produces, indexed [leader, follower 0, follower 1, …].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TickOutput {
    /// Position setpoints (m): each reference less the estimated pull of
    /// its drone's onboard integral (stage 9), inside the fence and outside
    /// every obstacle's keep-out disc (the reference itself when the fleet
    /// has no onboard integral).
    pub targets_m: Vec<Vector3<f64>>,
    /// The references (m): where the drones should be now.
    pub ref_pos_m: Vec<Vector3<f64>>,
    /// The references' velocities (m/s).
    pub ref_vel_mps: Vec<Vector3<f64>>,
    /// Current obstacle-link deflection of each target (m); 0 for the leader.
    pub deflection_m: Vec<f64>,
    /// How far each follower's reference is from its slot beyond its
    /// obstacle deflection (m): the link's trail plus what holds it back;
    /// 0 for the leader.
    pub stretch_m: Vec<f64>,
    /// The leader's stall detector has it escaping a local minimum.
    pub stalled: bool,
    /// False when this tick's input was unusable (bad dt) and the last
    /// targets were held.
    pub fresh: bool,
}

/// Errors constructing a controller.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControlError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("impedance params.{field} = {value} must be finite and > 0")]
    Params { field: &'static str, value: f64 },
    #[error("{what} must be finite, found {value}")]
    NotFinite { what: &'static str, value: f64 },
    #[error(transparent)]
    Gate(#[from] gate::GateTooNarrow),
    #[error(transparent)]
    Ground(#[from] placement::GroundError),
}

/// The scene's obstacles at time `t_s`, with their velocities along their
/// paths, followed by the gate posts as hard obstacles. Clears `out` first.
pub fn obstacle_views(scene: &Scene, t_s: f64, out: &mut Vec<ObstacleView>) {
    out.clear();
    for (i, o) in scene.obstacles.iter().enumerate() {
        let vel = o
            .path
            .as_deref()
            .map_or(Vector2::zeros(), |p| path_velocity(p, t_s));
        out.push(ObstacleView::new(
            scene.obstacle_at(i, t_s),
            vel,
            o.radius,
            o.kind,
        ));
    }
    if let Some(g) = &scene.gate {
        for p in g.posts {
            out.push(ObstacleView::new(
                Vector2::new(p[0], p[1]),
                Vector2::zeros(),
                g.post_radius,
                ObstacleKind::Hard,
            ));
        }
    }
}

/// Velocity along `[t, x, y]` waypoints at `t_s` (zero before the first and
/// from the last waypoint on).
pub fn path_velocity(path: &[[f64; 3]], t_s: f64) -> Vector2<f64> {
    for w in path.windows(2) {
        let (a, b) = (w[0], w[1]);
        if t_s >= a[0] && t_s < b[0] {
            let dt = b[0] - a[0];
            return Vector2::new(b[1] - a[1], b[2] - a[2]) / dt;
        }
    }
    Vector2::zeros()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn views_carry_path_velocity_and_gate_posts() {
        let text = r#"{ "version": 1, "name": "t",
          "arena": { "min": [-2.0, -2.0], "max": [2.0, 2.0], "ceiling": 2.5 },
          "start": [-1.5, 0.0], "goal": [1.5, 0.0],
          "gate": { "posts": [[0.0, 0.6], [0.0, -0.6]], "post_radius": 0.05 },
          "swarm": { "followers": 2 },
          "obstacles": [ { "kind": "soft", "label": "human", "pos": [0.5, 1.0], "radius": 0.25,
                           "path": [[0.0, 0.5, 1.0], [4.0, 0.5, -1.0]] } ] }"#;
        let scene = Scene::from_json_str(text, "t").unwrap();
        let mut v = Vec::new();
        obstacle_views(&scene, 1.0, &mut v);
        assert_eq!(v.len(), 3);
        assert!((v[0].pos_m - Vector2::new(0.5, 0.5)).norm() < 1e-12);
        assert!((v[0].vel_mps - Vector2::new(0.0, -0.5)).norm() < 1e-12);
        assert_eq!(v[1].kind, ObstacleKind::Hard);
        assert_eq!(v[2].radius_m, 0.05);
        obstacle_views(&scene, 9.0, &mut v);
        assert_eq!(v[0].vel_mps, Vector2::zeros());
    }
}
