//! The controller's settings ([`ControlConfig`]): control rate, the paper's
//! APF gains and obstacle-link constants, speed and acceleration limits,
//! safety margins, and the constants of this project's additions (obstacle
//! link dynamics, the leader waiting for stretched links, the stall
//! detector). `Default` gives the paper's values where the paper has one.
//! The stages' other constants (resolutions, step sizes, hysteresis, search
//! limits) are in [`tuning`], so every tuning constant of the controller is
//! in this file with its unit and reason. Owns validation of the settings;
//! nothing else. Pure.

use super::impedance::LinkParams;
use crate::params::ObstacleKind;

/// How the temporary link a drone forms with one kind of obstacle (see
/// `obstacle_link`) follows from the retrieved parameters.
///
/// The rule: an obstacle link is the retrieved leader–follower link sped up
/// by `speedup` s, keeping its mass and its damping ratio (but never below
/// [`MIN_OBSTACLE_DAMPING_RATIO`]):
///
/// m_obs = m,  k_obs = s²·k,  d_obs = s·max(d, 2ζ_min·√(k·m)).
///
/// So its natural frequency is s·√(k/m) and its damping ratio
/// max(d/(2√(k·m)), ζ_min). The link's time scale is the swarm's own: slow,
/// heavy links (which also fly slowly, see `pace_c_per_rad`) swerve slowly
/// and gently; stiff, light ones quickly. Every retrieved m, k, d therefore
/// shapes the deflection too, and a database tuned by simulation tunes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObstacleLinkRule {
    /// Natural frequency of the obstacle link over the retrieved link's (—).
    pub speedup: f64,
    /// Static deflection as a fraction of k_impF·r_imp (1 → up to 0.29 m).
    pub gain: f64,
}

/// The smallest damping ratio an obstacle link gets (—): below 0.5 its
/// deflection overshoots the demand by more than 16 % and swings back toward
/// the obstacle it has just avoided.
pub const MIN_OBSTACLE_DAMPING_RATIO: f64 = 0.5;

impl ObstacleLinkRule {
    /// The obstacle link for the retrieved link `l` (see the rule above).
    pub fn link(&self, l: &LinkParams) -> LinkParams {
        let s = self.speedup;
        let critical = 2.0 * (l.stiffness * l.mass).sqrt();
        LinkParams {
            mass: l.mass,
            stiffness: s * s * l.stiffness,
            damping: s * l.damping.max(MIN_OBSTACLE_DAMPING_RATIO * critical),
        }
    }
}

/// Every constant of the control laws. SI units; see each field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlConfig {
    /// Control rate the mission calls `tick` at (Hz); the paper's simulation: 48.
    pub control_hz: f64,
    /// APF attractive gain on the unit vector to the goal (paper: 1.5).
    pub k_att: f64,
    /// APF repulsive gain (paper: 1.5).
    pub k_rep: f64,
    /// APF influence distance d₀ beyond the keep-out circle (paper: 0.45 m).
    pub d0_m: f64,
    /// Tangential (circulation) gain around a blocking obstacle, × the
    /// repulsive magnitude; escapes the APF's local minima.
    pub k_tangent: f64,
    /// Drone margin added to a hard obstacle's radius for the APF and the
    /// velocity guard: D is measured from radius + margin.
    pub margin_hard_m: f64,
    /// Same for a soft (alive) obstacle; keeps drones well off people.
    pub margin_soft_m: f64,
    /// Minimum clearance from a hard obstacle's surface enforced on every
    /// final target (the safety stage).
    pub clearance_hard_m: f64,
    /// Same for soft obstacles (the 0.3 m around a person, plus tracking slack).
    pub clearance_soft_m: f64,
    /// How far ahead a moving obstacle's approach is anticipated by the APF (s).
    pub predict_s: f64,
    /// How far the drone lags its reference (s): the safety stage grows a
    /// moving obstacle's keep-out disc by its approach speed × this. The
    /// DSL PID trails a moving setpoint by D/P = 0.5 s (a person walking up
    /// behind a drone is that much nearer the drone than its reference).
    pub tracking_lag_s: f64,
    /// Cruise speed of the leader's reference (m/s).
    pub max_speed_mps: f64,
    /// Top speed of a follower's reference (m/s): it may overshoot the leader.
    pub follower_max_speed_mps: f64,
    /// Speed cap near soft obstacles (m/s), within `soft_slow_inner_m` of
    /// their surface, blending back to full speed at `soft_slow_outer_m`.
    pub soft_speed_mps: f64,
    pub soft_slow_inner_m: f64,
    pub soft_slow_outer_m: f64,
    /// Acceleration limit of the leader's reference (m/s²); followers get 1.5×.
    pub max_accel_mps2: f64,
    /// Hard speed limit on every reference, applied by the safety stage (m/s).
    pub safety_speed_mps: f64,
    /// Gain of the final approach (1/s): speed ≤ gain · distance to goal.
    pub goal_gain_per_s: f64,
    /// Within this distance of the goal the repulsion takes the GNRON form
    /// (fades quadratically and pulls toward the goal), so an obstacle beside
    /// the goal cannot hold the leader off it.
    pub goal_fade_m: f64,
    /// Obstacle-link reach r_imp, from the obstacle's surface (paper: 0.65 m).
    pub r_imp_m: f64,
    /// Obstacle-link deflection factor k_impF (paper: 0.45).
    pub k_imp_f: f64,
    /// The obstacle links' rule per kind. Soft: 4× the retrieved link's
    /// natural frequency (the paper's soft set, √(0.5/5) = 0.32 rad/s, gives
    /// 1.3 rad/s: the swerve builds over the second or so a drone takes to
    /// pass a person at 0.5 m/s); the full k_impF·r_imp deflection. Hard:
    /// 8× (a stand's link is twice as quick as a person's in the same
    /// swarm: rigid compliance) and half the deflection.
    pub soft_link: ObstacleLinkRule,
    pub hard_link: ObstacleLinkRule,
    /// Beyond this stretch of a follower's link (m) an end stop engages: an
    /// extra spring of natural frequency `end_stop_rad_s`, critically damped
    /// outward, pulls the follower back smoothly (no jump).
    pub max_stretch_m: f64,
    pub end_stop_rad_s: f64,
    /// The leader's cruise speed follows from its links: it moves
    /// `pace_c_per_rad` separations per radian of the link's natural
    /// oscillation, v = pace · c · √(k/m), never above `max_speed_mps`. So a
    /// follower's steady trail F·v/k = pace · F · c / √(k·m) shrinks with
    /// stiffness and mass and grows with the force coefficient, and a wider
    /// formation flies proportionally faster. Hard parameters allow the full
    /// 1 m/s; the paper's soft ones (m 5, k 0.5, c 0.7) about 0.64 m/s, as
    /// its real flights (0.6–0.7 m/s away from people).
    pub pace_c_per_rad: f64,
    /// The leader waits for a follower that lags: a reference further than
    /// `stretch_free_frac` × c from its slot (beyond its obstacle
    /// deflection: its link's trail plus whatever holds it back; less any
    /// part of that ahead along the leader's way, which the leader's flying
    /// on closes) lowers the leader's speed cap linearly, to zero at
    /// `stretch_stop_frac` × c. No
    /// floor: the wait ends when the follower closes in, or when it is
    /// stuck (held still, or not closing in while waited for, for 1.5 s).
    pub stretch_free_frac: f64,
    pub stretch_stop_frac: f64,
    /// References repel each other within this fraction of the formation's
    /// spacing (the retrieved separation c for any swarm size, times the
    /// scale of a ring placement shrank): the drone spacing follows c.
    pub drone_sep_frac: f64,
    /// The safety stage keeps references at least this fraction of the
    /// formation's spacing apart …
    pub min_drone_gap_frac: f64,
    /// … and never less than this (m): 0.1 m is a collision, the drones
    /// track their references to a few centimetres, and the mission's
    /// setpoint guard holds two setpoints at 0.15 m
    /// (`MissionConfig::guard_min_separation_m`): 2 cm more, so the guard
    /// only ever catches a controller fault.
    pub min_drone_gap_floor_m: f64,
    /// Gain of the drone–drone repulsion (1/s).
    pub k_sep_per_s: f64,
    /// Geofence: the arena shrunk by this margin (m), and the ceiling lowered by
    /// `ceiling_margin_m`.
    pub geofence_margin_m: f64,
    pub ceiling_margin_m: f64,
    /// A reference's speed toward a side of the geofence is at most this ×
    /// its distance to it (1/s), so drones slow down before the fence.
    pub fence_brake_per_s: f64,
    /// A reference never runs further than this from its drone (m); near a
    /// person, no further than the speed cap there × `tracking_lag_s` (a
    /// position-only setpoint that far ahead pulls its drone at about the
    /// cap, so a drone that fell behind does not rush past the person to
    /// catch up).
    pub leash_m: f64,
    /// Stall detector: less than `stall_progress_m` of progress toward the
    /// goal in `stall_window_s` → escape (flip circulation, wall-follow) for
    /// `escape_s`.
    pub stall_window_s: f64,
    pub stall_progress_m: f64,
    pub escape_s: f64,
}

impl Default for ControlConfig {
    fn default() -> Self {
        ControlConfig {
            control_hz: 48.0,
            k_att: 1.5,
            k_rep: 1.5,
            d0_m: 0.45,
            k_tangent: 1.0,
            margin_hard_m: 0.15,
            margin_soft_m: 0.40,
            clearance_hard_m: 0.10,
            clearance_soft_m: 0.34,
            predict_s: 0.5,
            tracking_lag_s: 0.5,
            max_speed_mps: 1.0,
            follower_max_speed_mps: 1.4,
            soft_speed_mps: 0.5,
            soft_slow_inner_m: 0.6,
            soft_slow_outer_m: 1.0,
            max_accel_mps2: 2.5,
            safety_speed_mps: 1.5,
            goal_gain_per_s: 1.5,
            goal_fade_m: 0.5,
            r_imp_m: 0.65,
            k_imp_f: 0.45,
            soft_link: ObstacleLinkRule {
                speedup: 4.0,
                gain: 1.0,
            },
            hard_link: ObstacleLinkRule {
                speedup: 8.0,
                gain: 0.5,
            },
            max_stretch_m: 0.8,
            end_stop_rad_s: 2.0,
            pace_c_per_rad: 2.9,
            stretch_free_frac: 1.0,
            stretch_stop_frac: 2.0,
            drone_sep_frac: 0.9,
            min_drone_gap_frac: 0.6,
            min_drone_gap_floor_m: 0.17,
            k_sep_per_s: 3.0,
            geofence_margin_m: 0.10,
            fence_brake_per_s: 2.0,
            ceiling_margin_m: 0.3,
            leash_m: 0.6,
            stall_window_s: 2.0,
            stall_progress_m: 0.15,
            escape_s: 3.0,
        }
    }
}

/// A setting that cannot work (non-finite, non-positive, or inconsistent).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("control setting {field} = {value} is invalid: {why}")]
pub struct ConfigError {
    pub field: &'static str,
    pub value: f64,
    pub why: &'static str,
}

impl ControlConfig {
    /// The APF/guard margin for an obstacle kind.
    pub fn margin_m(&self, kind: ObstacleKind) -> f64 {
        match kind {
            ObstacleKind::Hard => self.margin_hard_m,
            ObstacleKind::Soft => self.margin_soft_m,
        }
    }

    /// The margin (+ `slack_m`) kept from obstacle `o`'s surface by the APF,
    /// the guard, the planners and the detours: its kind's, capped by the room
    /// a narrow passage leaves it (`passage`), never below its clearance.
    pub fn keep_out_m(&self, o: &super::ObstacleView, slack_m: f64) -> f64 {
        (self.margin_m(o.kind) + slack_m)
            .min(o.room_m)
            .max(self.clearance_m(o.kind))
    }

    /// The clearance the safety stage enforces for an obstacle kind.
    pub fn clearance_m(&self, kind: ObstacleKind) -> f64 {
        match kind {
            ObstacleKind::Hard => self.clearance_hard_m,
            ObstacleKind::Soft => self.clearance_soft_m,
        }
    }

    /// The nominal control period (s).
    pub fn dt_s(&self) -> f64 {
        1.0 / self.control_hz
    }

    pub fn validate(&self) -> Result<(), ConfigError> {
        let positive = [
            ("control_hz", self.control_hz),
            ("k_att", self.k_att),
            ("d0_m", self.d0_m),
            ("max_speed_mps", self.max_speed_mps),
            ("follower_max_speed_mps", self.follower_max_speed_mps),
            ("soft_speed_mps", self.soft_speed_mps),
            ("max_accel_mps2", self.max_accel_mps2),
            ("safety_speed_mps", self.safety_speed_mps),
            ("goal_gain_per_s", self.goal_gain_per_s),
            ("goal_fade_m", self.goal_fade_m),
            ("r_imp_m", self.r_imp_m),
            ("pace_c_per_rad", self.pace_c_per_rad),
            ("max_stretch_m", self.max_stretch_m),
            ("end_stop_rad_s", self.end_stop_rad_s),
            ("leash_m", self.leash_m),
            ("soft_link.speedup", self.soft_link.speedup),
            ("hard_link.speedup", self.hard_link.speedup),
            ("fence_brake_per_s", self.fence_brake_per_s),
            ("stall_window_s", self.stall_window_s),
        ];
        let non_negative = [
            ("k_rep", self.k_rep),
            ("k_tangent", self.k_tangent),
            ("margin_hard_m", self.margin_hard_m),
            ("margin_soft_m", self.margin_soft_m),
            ("clearance_hard_m", self.clearance_hard_m),
            ("clearance_soft_m", self.clearance_soft_m),
            ("predict_s", self.predict_s),
            ("tracking_lag_s", self.tracking_lag_s),
            ("soft_slow_inner_m", self.soft_slow_inner_m),
            ("k_imp_f", self.k_imp_f),
            ("soft_link.gain", self.soft_link.gain),
            ("hard_link.gain", self.hard_link.gain),
            ("stretch_free_frac", self.stretch_free_frac),
            ("drone_sep_frac", self.drone_sep_frac),
            ("min_drone_gap_frac", self.min_drone_gap_frac),
            ("min_drone_gap_floor_m", self.min_drone_gap_floor_m),
            ("k_sep_per_s", self.k_sep_per_s),
            ("geofence_margin_m", self.geofence_margin_m),
            ("ceiling_margin_m", self.ceiling_margin_m),
            ("stall_progress_m", self.stall_progress_m),
            ("escape_s", self.escape_s),
        ];
        for (field, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(ConfigError {
                    field,
                    value,
                    why: "must be finite and > 0",
                });
            }
        }
        for (field, value) in non_negative {
            if !(value.is_finite() && value >= 0.0) {
                return Err(ConfigError {
                    field,
                    value,
                    why: "must be finite and ≥ 0",
                });
            }
        }
        let bad = |field, value, why| Err(ConfigError { field, value, why });
        if self.soft_slow_outer_m <= self.soft_slow_inner_m {
            return bad(
                "soft_slow_outer_m",
                self.soft_slow_outer_m,
                "must exceed soft_slow_inner_m",
            );
        }
        if self.stretch_stop_frac <= self.stretch_free_frac {
            return bad(
                "stretch_stop_frac",
                self.stretch_stop_frac,
                "must exceed stretch_free_frac",
            );
        }
        for (field, c, m) in [
            (
                "clearance_hard_m",
                self.clearance_hard_m,
                self.margin_hard_m,
            ),
            (
                "clearance_soft_m",
                self.clearance_soft_m,
                self.margin_soft_m,
            ),
        ] {
            if c > m {
                return bad(field, c, "must not exceed the APF margin of its kind");
            }
        }
        Ok(())
    }
}

/// The constants of the control stages that are not settings (resolutions,
/// step sizes, hysteresis, search limits), each with its unit and reason,
/// by stage: every tuning constant of the controller is in this file.
pub mod tuning {
    // The leader's planner (`apf`).

    /// Closest D is clamped here so the 1/D² term stays finite (m).
    pub const D_MIN_M: f64 = 0.02;
    /// Below this speed cap (m/s) the leader is held back on purpose, and the
    /// stall detector does not count its slow progress.
    pub const STALL_MIN_CAP_MPS: f64 = 0.3;
    /// Escape mode: circulation × this, attraction × `ESCAPE_ATTRACTION`.
    pub const ESCAPE_TANGENT: f64 = 3.0;
    pub const ESCAPE_ATTRACTION: f64 = 0.3;
    /// How often the wavefront field is rebuilt (s), and how far the goal may
    /// move before it is rebuilt early (m).
    pub const REPLAN_S: f64 = 0.2;
    pub const REPLAN_GOAL_MOVE_M: f64 = 0.05;
    /// Extra inflation of keep-out circles for the wavefront planner (m): it
    /// first looks for a way with room for the APF's repulsion (`WIDE`), and
    /// settles for a tight one (`TIGHT`) when there is none or it is a long detour.
    pub const PLAN_SLACK_WIDE_M: f64 = 0.2;
    pub const PLAN_SLACK_TIGHT_M: f64 = 0.05;
    /// An obstacle slower than this is still (m/s): it opens narrow passages
    /// (`passage`) and is not swept ahead in the planner's grid.
    pub const STILL_MPS: f64 = 0.02;
    /// The free width a narrow passage keeps between the two shrunk keep-outs
    /// (m): two cells of the planner's grid, so its field always gets through.
    pub const PASSAGE_WIDTH_M: f64 = 2.0 * CELL_M;
    /// A moving obstacle blocks the planner's grid along its way ahead
    /// wherever the swarm, flying there straight at its cruise speed, would
    /// meet it: arriving less than the time the obstacle takes to move its
    /// keep-out plus the formation's reach (`clear`) before or after it. So
    /// the way in front of a walker stays shut until the swarm would be past
    /// with that time to spare, and its wake opens as the walker moves on:
    /// the leader passes behind a walker crossing its way, and its choice
    /// holds as the walker walks (a sweep of fixed length, 6 s, left the
    /// front open where the walker would be met, and a leader that took it
    /// turned back: 1.5–3 m detours in the real-flight rooms of
    /// `tests/mission_sim.rs`). Sampled every `SWEEP_STEP_S` (s; closer for
    /// a fast obstacle, so neighbouring discs overlap by a radius) up to `SWEEP_MAX_S`
    /// (s): beyond it a walker's course is a guess, and a walker slower than
    /// the swarm is passed in front well within it.
    pub const SWEEP_MAX_S: f64 = 15.0;
    pub const SWEEP_STEP_S: f64 = 0.5;
    /// A disc the planner adds ahead (a walker's way, a follower's slot's
    /// place) is left out where it reaches within this of the leader (m):
    /// the leader is there already.
    pub const PLAN_LEADER_CLEAR_M: f64 = 0.1;
    /// The roomy way is taken unless it is longer than this × the tight way + `DETOUR_M`.
    pub const DETOUR_FACTOR: f64 = 1.3;
    pub const DETOUR_M: f64 = 0.5;
    /// The leader first looks for a way on which no follower's slot comes
    /// within a person's margin (+ `RING_SLACK_M`, m, for a standing one):
    /// the roomy field with each person's disc also round each place the
    /// leader would put a slot on it (`apf::add_ring_blockers`), taken
    /// unless it is longer than `DETOUR_FACTOR` × the roomy way +
    /// `DETOUR_M`. A follower whose slot ran into a person took the long
    /// way round it at a person's pace, or was cut off behind a walker, and
    /// the leader waited for it (real-flight room 1 of 16: 19.1 s; rooms
    /// 27, 28 and 43 of 64: 24.1, 22.2 and 18.4 s). Planned only for rings
    /// of at most `RING_MAX_SLOTS` followers: a bigger ring covers so much
    /// ground that some slot always meets a person, and its discs
    /// (followers × people) would cost more than the rest of the plan.
    pub const RING_SLACK_M: f64 = 0.3;
    pub const RING_MAX_SLOTS: usize = 8;
    /// The velocity guard pushes a reference already inside a keep-out
    /// circle back out at this rate × its depth (1/s): out of a 5 cm
    /// intrusion at 0.1 m/s, gently, so the push cannot throw it into the
    /// next obstacle.
    pub const GUARD_PUSH_OUT_PER_S: f64 = 2.0;

    // The leader's wavefront grid (`nav`).

    /// Finest cell (m); coarser when the arena would need more than
    /// `MAX_CELLS_PER_AXIS` cells along an axis.
    pub const CELL_M: f64 = 0.05;
    pub const MAX_CELLS_PER_AXIS: usize = 160;
    /// How far along the descent the carrot may be sought (cells).
    pub const LOOKAHEAD_CELLS: usize = 120;

    // The followers' own way round (`swarm::follower`).

    /// A follower's detour plans round each circle grown by this (m): it
    /// passes a keep-out with a little room instead of grazing it.
    pub const DETOUR_SLACK_M: f64 = 0.05;
    /// Circles closer than this (m, between their grown edges) are one
    /// group to a follower's detour: too narrow a gap to fly through with
    /// room, so it goes round them together.
    pub const DETOUR_GROUP_GAP_M: f64 = 0.1;
    /// A follower keeps going round a group on the side it took unless the
    /// other side turns it less by this much (rad, about 20°).
    pub const DETOUR_SWITCH_RAD: f64 = 0.35;
    /// An obstacle slower than this (m/s) stands still to a follower's
    /// detour, which keeps its side only round still ones: round a walker
    /// the side kept becomes the long way as it crosses.
    pub const DETOUR_STILL_MPS: f64 = 0.02;
    /// The line from a drone to its reference keeps this fraction of the
    /// kind's safety clearance from every body (`safety::in_sight`): less
    /// than the clearance, so a reference sliding along a keep-out is not
    /// held back, enough that the drone cutting the corner does not touch.
    pub const SIGHT_CLEARANCE_FRACTION: f64 = 0.5;

    // The gate passage (`gate`).

    /// The leader counts as at the approach point within this distance (m).
    pub const ARRIVE_M: f64 = 0.25;
    /// A leader outside the opening is first brought this far before the gate
    /// on its centre line (m).
    pub const BEFORE_M: f64 = 0.3;
    /// The approach point keeps this much more than an obstacle's keep-out (m).
    pub const WAYPOINT_SLACK_M: f64 = 0.05;
    /// On the centre line the leader aims this far ahead of itself (m): far
    /// enough that the approach gain (1.5/s) never slows a 1 m/s cruise.
    pub const LOOKAHEAD_M: f64 = 1.0;
    /// Step along the centre line when checking it is clear (m).
    pub const LINE_STEP_M: f64 = 0.05;
    /// Beside the posts a reference keeps this far from the gate's line
    /// (m), on its own side: a drone holds its reference only to within its
    /// tracking error (millimetres in simulation, a few centimetres on a
    /// Crazyflie, more just after the reference stops), so a reference held
    /// on the line itself has its drone cross the line beside the post.
    pub const LINE_MARGIN_M: f64 = 0.05;
    /// A follower not yet through the gate in a column aims this far along
    /// the leader's trail past its nearest point (m): about a tracking lag
    /// at a soft swarm's cruise, so it keeps to the trail round bends.
    pub const TRAIL_AHEAD_M: f64 = 0.3;
    /// … when it is within this many separations c of the trail (—): a
    /// column's own rows are on it, a straggler pushed off it rejoins it.
    pub const TRAIL_JOIN_SEPARATIONS: f64 = 2.0;

    // Clear ground (`placement`).

    /// How far a drone may stand from its take-off spot in x and in y (m):
    /// a Crazyflie set down by hand, and the simulator's start jitter
    /// (`flight::jittered_starts`).
    pub const START_JITTER_M: f64 = 0.02;
    /// A follower's take-off spot keeps its clearance plus this (m): the
    /// farthest the jitter can move it, so it still stands clear.
    pub const TAKEOFF_TOLERANCE_M: f64 = START_JITTER_M * std::f64::consts::SQRT_2;

    /// Turning step of the ring (degrees) and the largest turn tried either way.
    pub const TURN_STEP_DEG: f64 = 5.0;
    pub const TURN_MAX_DEG: f64 = 180.0;
    /// Scales tried between 1 and the kind's smallest separation / c.
    pub const SHRINK_STEPS: usize = 8;
    /// A displaced follower's take-off spot is searched on circles around its
    /// (fenced) slot this fraction of the drone spacing apart (—), …
    pub const SPOT_STEP_FRAC: f64 = 0.5;
    /// … out to this many spacings (—): far enough for every slot of a
    /// 1000-follower formation that a wall cuts in half.
    pub const SPOT_MAX_SPACINGS: usize = 60;

    // The leader's wait (`swarm::leader`).

    /// Waiting helps a follower that is catching up; one held still for
    /// `STUCK_AFTER_S` (see `watch_stuck`: behind a person, against the fence)
    /// is not waited for: the leader moving on moves its slot, which frees it.
    pub const STUCK_AFTER_S: f64 = 1.5;
    /// Slower than this on average over that time is held still (m/s); a
    /// leader slower than this is waiting.
    pub const STUCK_RATE_MPS: f64 = 0.05;
    /// … so a reference that moved less than this in `STUCK_AFTER_S` (m).
    pub const STUCK_MOVE_M: f64 = STUCK_RATE_MPS * STUCK_AFTER_S;
    /// Two followers trade slots (`swarm::trade`) when that shortens their
    /// summed squared distance to their slots by more than (this × c)²
    /// (—): a pair on each other's sides gains about 2·(2c)², one beside the
    /// other's slot on its way to its own gains nothing, and the margin keeps
    /// two drones near the middle between their slots from trading back and
    /// forth.
    pub const TRADE_GAIN_FRAC: f64 = 0.5;
    /// … looking for a partner among the slots within this many separations
    /// (—) of a lagging follower: the pairs it untangles are a formation's
    /// width apart; a follower farther off is flying to its slot anyway, and
    /// looking farther would make a 1000-follower tick quadratic.
    pub const TRADE_REACH_SPACINGS: f64 = 4.0;
    /// A leader's planned velocity below this (m/s) gives no way to judge
    /// which part of a lag lies ahead (at rest: the first tick, the goal);
    /// the whole lag is waited for. Any faster plan, however slow, has one.
    pub const WAY_MIN_MPS: f64 = 1e-3;
    /// The leader waits for the `⌈N / WAIT_RANK_PER⌉`-th most stretched of its
    /// N followers (—): for up to 10 followers the most stretched one, as a
    /// ring of links should; in a large swarm the formation's pace is not held
    /// to its single worst straggler among hundreds (each catches up on its own
    /// at the follower's catch-up speed, and one held still is stuck anyway).
    pub const WAIT_RANK_PER: usize = 10;

    // Right of way between drones (`swarm::separation`).

    /// The leader's keep-out from its followers, as a fraction of `gap_m`
    /// (and a follower's from those that give way to it).
    pub const LEADER_GAP_FRAC: f64 = 0.6;
    /// A follower lagging its place by this many separations c more than
    /// another has right of way over it (—): half a slot spacing, so two drones
    /// on or near their slots keep the symmetric repulsion.
    pub const YIELD_LAG_FRAC: f64 = 0.5;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_valid_and_has_the_paper_values() {
        let c = ControlConfig::default();
        assert!(c.validate().is_ok());
        assert_eq!((c.k_att, c.k_rep, c.d0_m), (1.5, 1.5, 0.45));
        assert_eq!((c.r_imp_m, c.k_imp_f, c.control_hz), (0.65, 0.45, 48.0));
    }

    #[test]
    fn rejects_inconsistent_settings() {
        let c = ControlConfig {
            clearance_soft_m: 0.5,
            ..Default::default()
        };
        assert_eq!(c.validate().unwrap_err().field, "clearance_soft_m");
        let c = ControlConfig {
            control_hz: f64::NAN,
            ..Default::default()
        };
        assert_eq!(c.validate().unwrap_err().field, "control_hz");
    }
}
