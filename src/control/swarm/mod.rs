//! [`SwarmController`]: one control tick for the whole swarm (the order of
//! the stages is documented in `control`'s module doc). Owns the references,
//! the link ODE states and the scratch buffers that keep a tick
//! allocation-free; the laws themselves live in the sibling modules. The
//! tick's stages are split by file: `leader` (pace, waiting, the APF step),
//! `follower` (links, slots, the follower's own way round), `trade` (two
//! followers swapping slots), `separation` (drone–drone discs and push),
//! `hold` (stage 9 and the hold before landing); this file owns the state,
//! the set-up and the tick's order.

use super::apf::{self, LeaderInput, LeaderPlanner};
use super::config::tuning::SIGHT_CLEARANCE_FRACTION;
use super::config::ControlConfig;
use super::formation;
use super::gate::GatePassage;
use super::impedance::{LinkModel, LinkParams, LinkState};
use super::obstacle_link::{Deflection, Demand, ObstacleLinks};
use super::passage;
use super::placement;
use super::safety::{self, Disc, Fence};
use super::{AgentState, ControlError, ObstacleView, TickInput, TickOutput};
use crate::geometry::Grid;
use crate::params::ImpedanceParams;
use crate::scene::{Arena, Gate};
use crate::setpoint::OnboardIntegral;
use nalgebra::{Vector2, Vector3};

mod follower;
mod hold;
mod leader;
mod separation;
mod trade;

pub use leader::cruise_speed_mps;

/// A reference: where a drone is told to be, and how fast that point moves.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Ref {
    p: Vector2<f64>,
    v: Vector2<f64>,
}

/// The swarm controller: leader APF, follower impedance links, obstacle
/// links, separation and safety. Create once per mission, tick at the
/// control rate.
#[derive(Debug, Clone)]
pub struct SwarmController {
    cfg: ControlConfig,
    params: ImpedanceParams,
    altitude_m: f64,
    leader_start_m: Vector2<f64>,
    /// The formation's ring offsets (`formation`), and the offsets flown
    /// now (the ring folded toward the gate's column block), with how fast
    /// they move (m/s) and last tick's offsets.
    ring: Vec<Vector2<f64>>,
    slots: Vec<Vector2<f64>>,
    slot_vel: Vec<Vector2<f64>>,
    slots_prev: Vec<Vector2<f64>>,
    gate: Option<GatePassage>,
    placement: placement::Placement,
    /// Per follower: how far its reference is from where its link puts it
    /// (m, beyond the deflection), where it was when it last moved on, and
    /// how long it has lagged beyond the free stretch held still (s).
    lag_m: Vec<f64>,
    /// The lags as the tick began: who gives way to whom (`separation`).
    row_lag_m: Vec<f64>,
    /// Per follower: the part of its lag the leader waits for (m): the lag
    /// less what of it lies ahead along the leader's way (`follower`).
    wait_lag_m: Vec<f64>,
    /// Scratch for the leader's wait (`leader::wait_cap`).
    wait_scratch: Vec<f64>,
    /// Scratch for `push_drone_discs`: the discs of drones giving way.
    yield_discs: Vec<Disc>,
    stuck_anchor_m: Vec<Vector2<f64>>,
    /// … its smallest lag while the leader waited, and for how long the
    /// leader has waited without it shrinking (s).
    stuck_best_m: Vec<f64>,
    waited_s: Vec<f64>,
    stuck_s: Vec<f64>,
    /// The leader's cruise speed its links allow (m/s; `cruise_speed_mps`).
    cruise_mps: f64,
    /// References repel each other within this distance (m) …
    sep_m: f64,
    /// … and the safety stage keeps them at least this far apart (m); both
    /// from the ring's spacing (`drone_spacing_m`).
    gap_m: f64,
    link: LinkModel,
    obstacle_links: ObstacleLinks,
    leader: Ref,
    /// The leader's planned (acceleration-limited) velocity.
    leader_plan_v: Vector2<f64>,
    followers: Vec<Ref>,
    links: Vec<LinkState>,
    deflections: Vec<Deflection>,
    /// Scratch for `separation::keep_paths_apart`: the drones' measured
    /// positions [leader, followers…], their grid and the pairs near.
    body_pts: Vec<Vector2<f64>>,
    body_grid: Grid,
    body_pairs: Vec<(usize, usize)>,
    /// Scratch for `follower::detour`: the circles, and which are grouped.
    detour_circles: Vec<(Vector2<f64>, f64)>,
    detour_grouped: Vec<bool>,
    /// Per follower, the side its detour took last tick (+1 left, −1
    /// right, 0 none).
    detour_side: Vec<f64>,
    planner: LeaderPlanner,
    prev_goal_m: Option<Vector2<f64>>,
    started: bool,
    // Scratch, reused every tick.
    obstacle_pts: Vec<Vector2<f64>>,
    obstacle_grid: Grid,
    /// Query radius that finds every obstacle able to affect a drone.
    near_reach_m: f64,
    drone_pts: Vec<Vector2<f64>>,
    drone_grid: Grid,
    /// Scratch for `trade`: the slots' positions and their grid.
    trade_pts: Vec<Vector2<f64>>,
    trade_grid: Grid,
    near: Vec<ObstacleView>,
    /// This tick's obstacles with their narrow passages marked (`passage`).
    views: Vec<ObstacleView>,
    discs: Vec<Disc>,
    staged: Vec<Ref>,
    /// Stage 9, [leader, followers…]: the estimate of each drone's onboard
    /// position-error integral (m·s), the drone's last measured position and
    /// the setpoint last sent (the reference less the integral's pull).
    onboard_i: Vec<Vector2<f64>>,
    last_meas: Vec<Option<Vector2<f64>>>,
    setpoints: Vec<Vector2<f64>>,
    /// Where `hold_tick` holds each drone.
    hold_pts: Vec<Vector2<f64>>,
    /// Scratch for `hold_tick`: the setpoints before `unpull_crowded`.
    setpoints_pulled: Vec<Vector2<f64>>,
    /// Where each follower takes off (`placement::takeoff_spots`), once the
    /// ground is checked; its slot around the start before that.
    takeoff_m: Option<Vec<Vector2<f64>>>,
    /// The drones' onboard position integral (a property of the fleet).
    onboard: OnboardIntegral,
}

impl SwarmController {
    /// A controller for one leader and `followers` followers flying the
    /// retrieved `params` (every field used: m, k, d in the link ODE, F in its
    /// forcing, c as the formation radius). `leader_start_m` and
    /// `altitude_m` place the references until the first tick measures the
    /// drones.
    pub fn new(
        params: ImpedanceParams,
        followers: usize,
        cfg: ControlConfig,
        leader_start_m: Vector2<f64>,
        altitude_m: f64,
    ) -> Result<Self, ControlError> {
        cfg.validate()?;
        for (field, value) in params.fields() {
            if !(value.is_finite() && value > 0.0) {
                return Err(ControlError::Params { field, value });
            }
        }
        for (what, value) in [
            ("leader_start_m.x", leader_start_m.x),
            ("leader_start_m.y", leader_start_m.y),
            ("altitude_m", altitude_m),
        ] {
            if !value.is_finite() {
                return Err(ControlError::NotFinite { what, value });
            }
        }
        let link_params = LinkParams {
            mass: params.mass,
            stiffness: params.stiffness,
            damping: params.damping,
        };
        let dt = cfg.dt_s();
        let link = LinkModel::new(link_params, dt).map_err(|e| ControlError::Params {
            field: e.field,
            value: e.value,
        })?;
        let obstacle_links =
            ObstacleLinks::new(&cfg, &link_params, dt).map_err(|e| ControlError::Params {
                field: e.field,
                value: e.value,
            })?;
        let mut slots = Vec::with_capacity(followers);
        formation::slot_offsets(followers, params.separation, &mut slots);
        let (sep_m, gap_m) = drone_spacing_m(&cfg, followers, params.separation, 1.0);
        let leader = Ref {
            p: leader_start_m,
            v: Vector2::zeros(),
        };
        let setpoints = std::iter::once(leader_start_m)
            .chain(slots.iter().map(|o| leader_start_m + o))
            .collect();
        Ok(SwarmController {
            cfg,
            params,
            altitude_m,
            leader_start_m,
            followers: slots
                .iter()
                .map(|o| Ref {
                    p: leader_start_m + o,
                    v: Vector2::zeros(),
                })
                .collect(),
            links: vec![LinkState::default(); followers],
            deflections: vec![Deflection::default(); followers],
            body_pts: Vec::with_capacity(followers + 1),
            body_grid: Grid::new(),
            body_pairs: Vec::new(),
            detour_circles: Vec::new(),
            detour_grouped: Vec::new(),
            detour_side: vec![0.0; followers],
            staged: Vec::with_capacity(followers),
            drone_pts: Vec::with_capacity(followers + 1),
            ring: slots.clone(),
            slot_vel: vec![Vector2::zeros(); followers],
            slots_prev: slots.clone(),
            gate: None,
            placement: placement::Placement::AS_IS,
            takeoff_m: None,
            lag_m: vec![0.0; followers],
            row_lag_m: vec![0.0; followers],
            wait_lag_m: vec![0.0; followers],
            wait_scratch: Vec::with_capacity(followers),
            yield_discs: Vec::new(),
            stuck_anchor_m: vec![Vector2::zeros(); followers],
            stuck_best_m: vec![f64::INFINITY; followers],
            waited_s: vec![0.0; followers],
            stuck_s: vec![0.0; followers],
            slots,
            cruise_mps: cruise_speed_mps(&params, &cfg),
            sep_m,
            gap_m,
            link,
            obstacle_links,
            leader,
            leader_plan_v: Vector2::zeros(),
            planner: LeaderPlanner::new(),
            prev_goal_m: None,
            started: false,
            obstacle_pts: Vec::new(),
            obstacle_grid: Grid::new(),
            near_reach_m: 0.0,
            drone_grid: Grid::new(),
            trade_pts: Vec::with_capacity(followers),
            trade_grid: Grid::new(),
            near: Vec::new(),
            views: Vec::new(),
            discs: Vec::new(),
            onboard_i: vec![Vector2::zeros(); followers + 1],
            last_meas: vec![None; followers + 1],
            setpoints,
            hold_pts: Vec::with_capacity(followers + 1),
            setpoints_pulled: Vec::with_capacity(followers + 1),
            onboard: OnboardIntegral::NONE,
        })
    }

    /// Model the drones' onboard position integral (stage 9); the default is
    /// [`OnboardIntegral::NONE`]. A property of the fleet that flies the
    /// setpoints, so the mission sets it from the fleet. An invalid model
    /// (negative or non-finite) is ignored.
    pub fn with_onboard(mut self, onboard: OnboardIntegral) -> Self {
        if onboard.is_valid() {
            self.onboard = onboard;
        }
        self
    }

    /// The onboard integral modelled.
    pub fn onboard(&self) -> OnboardIntegral {
        self.onboard
    }

    /// Stand the formation on clear ground (see `control::placement`): the
    /// start and goal checked against the obstacles, the ring turned (or
    /// shrunk) so every take-off slot — and where it can, every landing
    /// slot — is clear. Call before [`SwarmController::with_gate`].
    pub fn with_clear_ground(mut self, ground: &placement::Ground) -> Result<Self, ControlError> {
        let (pl, takeoff_m) = placement::place(
            &self.cfg,
            ground,
            &self.ring,
            self.params.separation,
            self.gap_m,
            self.sep_m,
        )?;
        if pl != placement::Placement::AS_IS {
            self.ring = pl.apply(&self.ring);
            // A shrunk ring's drones keep its own spacing, as placement
            // measured it: repelled at the full ring's, its followers
            // would hover out of their slots all the way.
            (self.sep_m, self.gap_m) =
                drone_spacing_m(&self.cfg, self.ring.len(), self.params.separation, pl.scale);
            self.slots = self.ring.clone();
            self.slots_prev = self.ring.clone();
            for (r, o) in self.followers.iter_mut().zip(&self.ring) {
                r.p = self.leader_start_m + o;
            }
            self.setpoints.truncate(1);
            let start = self.leader_start_m;
            self.setpoints.extend(self.ring.iter().map(|o| start + o));
        }
        self.placement = pl;
        self.takeoff_m = Some(takeoff_m);
        Ok(self)
    }

    /// How the ring was turned and scaled for clear ground.
    pub fn placement(&self) -> placement::Placement {
        self.placement
    }

    /// Fly through `gate` on the way to `goal` (see `control::gate`): the
    /// leader's plan crosses it along its normal and the formation folds to
    /// fit between the posts. An error when not even one drone fits.
    /// `obstacles` (as at the start) keep the approach point clear.
    pub fn with_gate(
        mut self,
        gate: &Gate,
        goal_m: Vector2<f64>,
        obstacles: &[ObstacleView],
    ) -> Result<Self, ControlError> {
        let mut views = obstacles.to_vec();
        passage::mark(&self.cfg, &mut views);
        self.gate = GatePassage::plan(
            gate,
            self.leader_start_m,
            goal_m,
            &self.ring,
            self.params.separation,
            &self.cfg,
            &views,
        )?;
        // The drones take off on the ring; the fold starts in the air.
        Ok(self)
    }

    /// The gate passage, when the swarm flies through a gate.
    pub fn gate(&self) -> Option<&GatePassage> {
        self.gate.as_ref()
    }

    /// Formation slots relative to the leader now, one per follower: the
    /// ring, folded where the swarm passes a gate. Before take-off, follower
    /// k stands at `leader_start + slot_offsets()[k]` (or, where that is
    /// outside the fence, at its take-off spot: see `start_positions`).
    pub fn slot_offsets(&self) -> &[Vector2<f64>] {
        &self.slots
    }

    /// Where to put the drones before take-off, [leader, followers…]: the
    /// leader's start and its slots, or, for a slot outside the fence, the
    /// free spot `with_clear_ground` found for it; each clamped into the
    /// geofence of `arena`.
    pub fn start_positions(&self, arena: &Arena) -> Vec<Vector2<f64>> {
        let fence = Fence::new(
            arena,
            self.cfg.geofence_margin_m,
            self.cfg.ceiling_margin_m,
            self.altitude_m,
        );
        let spots: Vec<Vector2<f64>> = match &self.takeoff_m {
            Some(t) => t.clone(),
            None => self.ring.iter().map(|o| self.leader_start_m + o).collect(),
        };
        std::iter::once(self.leader_start_m)
            .chain(spots)
            .map(|p| fence.clamp(p))
            .collect()
    }

    pub fn config(&self) -> &ControlConfig {
        &self.cfg
    }

    pub fn params(&self) -> &ImpedanceParams {
        &self.params
    }

    /// Number of stalls the leader's detector has seen.
    pub fn stalls(&self) -> u32 {
        self.planner.stalls()
    }

    /// A step from `from` to `to`, kept from crossing the gate's line beside
    /// a post (`GatePassage::keep_between`); unchanged without a gate.
    fn between_posts(&self, from: Vector2<f64>, to: Vector2<f64>) -> Vector2<f64> {
        self.gate.as_ref().map_or(to, |g| g.keep_between(from, to))
    }

    /// A reference's step from `from` to `step` (already kept between the
    /// posts) made safe (`safety::safe_target` with this tick's discs), and
    /// then kept between the posts again: the push out of a neighbour's disc
    /// can carry a reference beside a post across the gate's line (a
    /// follower crept over it 0.4 m beside a post, pushed 2 mm a tick by
    /// the disc of a drone closing in on it). Where that second keep would
    /// put it deeper into a disc than `from` is, it holds at `from`.
    fn safe_step(
        &self,
        from: Vector2<f64>,
        step: Vector2<f64>,
        dt: f64,
        fence: &Fence,
    ) -> Vector2<f64> {
        let speed = self.cfg.safety_speed_mps;
        let p = safety::safe_target(from, step, dt, speed, &self.discs, fence);
        let kept = fence.clamp(self.between_posts(from, p));
        if kept == p {
            return p;
        }
        let no_deeper = self
            .discs
            .iter()
            .all(|d| d.depth_m(kept) <= d.depth_m(from).max(0.0) + 1e-12);
        if no_deeper {
            kept
        } else {
            from
        }
    }

    /// Drone `i`'s reference, [leader, followers…] (0 = the leader).
    fn drone_ref(&self, i: usize) -> Ref {
        if i == 0 {
            self.leader
        } else {
            self.followers[i - 1]
        }
    }

    fn drone_ref_mut(&mut self, i: usize) -> &mut Ref {
        if i == 0 {
            &mut self.leader
        } else {
            &mut self.followers[i - 1]
        }
    }

    /// What every tick starts with: the geofence of this arena, dt, and
    /// whether dt and the time are usable (finite, 0 < dt ≤ 1 s).
    fn begin_tick(&self, inp: &TickInput) -> (Fence, f64, bool) {
        let fence = Fence::new(
            inp.arena,
            self.cfg.geofence_margin_m,
            self.cfg.ceiling_margin_m,
            self.altitude_m,
        );
        let dt = inp.dt_s;
        let usable = dt.is_finite() && dt > 0.0 && dt <= 1.0 && inp.t_s.is_finite();
        (fence, dt, usable)
    }

    /// One control tick. Allocation-free after the first call (for a fixed
    /// number of obstacles).
    pub fn tick(&mut self, inp: &TickInput, out: &mut TickOutput) {
        let (fence, dt, usable) = self.begin_tick(inp);
        if !usable {
            self.write(out, &fence, inp.t_s, false);
            return;
        }
        self.ensure_models(dt);
        // Narrow passages open (`passage`) for every stage of this tick.
        let mut views = std::mem::take(&mut self.views);
        views.clear();
        views.extend_from_slice(inp.obstacles);
        passage::mark(&self.cfg, &mut views);
        let inp = &TickInput {
            obstacles: &views,
            ..*inp
        };
        if !self.started {
            self.start(inp);
        }
        self.observe(inp, dt);
        self.leash(inp, dt);
        let goal = self.goal(inp, &fence, dt);
        self.index_obstacles(inp.obstacles);
        self.drone_pts.clear();
        self.drone_pts.push(self.leader.p);
        self.drone_pts.extend(self.followers.iter().map(|r| r.p));
        self.drone_grid
            .rebuild(&self.drone_pts, self.sep_m.max(2.0 * self.gap_m));

        let leader_prev = self.leader;
        // Through a gate: its waypoints before the goal.
        let target = match self.gate.as_mut().and_then(|g| g.waypoint(leader_prev.p)) {
            Some(w) => Target {
                pos_m: w,
                vel_mps: Vector2::zeros(),
                waypoint: true,
            },
            None => Target {
                pos_m: goal.0,
                vel_mps: goal.1,
                waypoint: false,
            },
        };
        self.step_leader(inp, &fence, target, dt);
        self.fold_slots(goal.0, dt);
        self.trade_slots();
        self.row_lag_m.copy_from_slice(&self.lag_m);
        for i in 0..self.followers.len() {
            let r = self.step_follower(i, inp, &fence, dt);
            self.staged.push(r);
        }
        for (r, s) in self.followers.iter_mut().zip(self.staged.drain(..)) {
            *r = s;
        }
        self.keep_paths_apart(dt);
        self.compensate(inp, &fence);
        self.write(out, &fence, inp.t_s, true);
        self.views = views;
    }

    fn ensure_models(&mut self, dt: f64) {
        if (self.link.dt_s() - dt).abs() > 1e-12 {
            if let Ok(m) = LinkModel::new(*self.link.params(), dt) {
                self.link = m;
            }
        }
        if (self.obstacle_links.dt_s() - dt).abs() > 1e-12 {
            if let Ok(m) = ObstacleLinks::new(&self.cfg, self.link.params(), dt) {
                self.obstacle_links = m;
            }
        }
    }

    /// First tick: references start where the drones are (when measured).
    fn start(&mut self, inp: &TickInput) {
        self.started = true;
        self.leader = Ref {
            p: xy(&inp.leader.pos_m).unwrap_or(self.leader_start_m),
            v: Vector2::zeros(),
        };
        self.leader_plan_v = Vector2::zeros();
        for (i, r) in self.followers.iter_mut().enumerate() {
            let slot = self.leader.p + self.slots[i];
            let p = inp
                .followers
                .get(i)
                .and_then(|s| xy(&s.pos_m))
                .unwrap_or(slot);
            *r = Ref {
                p,
                v: Vector2::zeros(),
            };
            self.links[i] = LinkState::default();
            self.lag_m[i] = (p - slot).norm();
            self.wait_lag_m[i] = self.lag_m[i];
            self.stuck_anchor_m[i] = p;
        }
        self.setpoints.clear();
        self.setpoints.push(self.leader.p);
        self.setpoints.extend(self.followers.iter().map(|r| r.p));
        self.onboard_i.fill(Vector2::zeros());
        self.last_meas.fill(None);
    }

    /// Keep every reference within `leash_m` of its measured drone (and,
    /// near a person, draw it in toward the person's leash; see `leash_m`),
    /// and where the drone can fly straight to it (`safety::in_sight`).
    fn leash(&mut self, inp: &TickInput, dt: f64) {
        let cfg = self.cfg;
        let top = self.cruise_mps * cfg.follower_max_speed_mps / cfg.max_speed_mps;
        let pull = |r: &mut Ref, state: &AgentState| {
            if let Some(m) = xy(&state.pos_m) {
                // Where the drone will be in a tracking lag: it slows before
                // it is there, not after.
                let ahead = xy(&state.vel_mps).map_or(m, |v| m + v * cfg.tracking_lag_s);
                let near_person = apf::soft_speed_cap(&cfg, ahead, top, inp.obstacles);
                let d = r.p - m;
                let n = d.norm();
                // Drawn in toward the person's leash no faster than the
                // speed limit (a person walking up does not make references
                // jump), the plain leash at once.
                let slow = (n - cfg.safety_speed_mps * dt).max(near_person * cfg.tracking_lag_s);
                let leash = cfg.leash_m.min(slow);
                if n > leash {
                    r.p = m + d * (leash / n);
                }
                // Where the drone can fly straight to it, not round a corner
                // it would cut.
                let bodies = inp.obstacles.iter().map(|o| {
                    let body = Disc {
                        centre_m: o.pos_m,
                        radius_m: o.radius_m,
                    };
                    (body, SIGHT_CLEARANCE_FRACTION * cfg.clearance_m(o.kind))
                });
                r.p = safety::in_sight(m, r.p, bodies);
            }
        };
        pull(&mut self.leader, &inp.leader);
        for (r, s) in self.followers.iter_mut().zip(inp.followers) {
            pull(r, s);
        }
    }

    /// The goal clamped into the fence (the last good one if not finite),
    /// and its velocity estimated from the previous tick.
    fn goal(&mut self, inp: &TickInput, fence: &Fence, dt: f64) -> (Vector2<f64>, Vector2<f64>) {
        let g = if inp.goal_m.x.is_finite() && inp.goal_m.y.is_finite() {
            fence.clamp(inp.goal_m)
        } else {
            self.prev_goal_m.unwrap_or(self.leader.p)
        };
        let v = self.prev_goal_m.map_or(Vector2::zeros(), |p| {
            cap_norm((g - p) / dt, self.cfg.max_speed_mps)
        });
        self.prev_goal_m = Some(g);
        (g, v)
    }

    /// Bucket the obstacles; cell = the farthest any obstacle acts.
    fn index_obstacles(&mut self, obstacles: &[ObstacleView]) {
        self.obstacle_pts.clear();
        self.obstacle_pts.extend(obstacles.iter().map(|o| o.pos_m));
        let reach = obstacles
            .iter()
            .map(|o| self.reach_m(o))
            .fold(0.0, f64::max);
        self.near_reach_m = reach;
        self.obstacle_grid.rebuild(&self.obstacle_pts, reach);
    }

    /// Farthest from its centre that obstacle `o` affects anything.
    fn reach_m(&self, o: &ObstacleView) -> f64 {
        let c = &self.cfg;
        let apf = c.margin_m(o.kind) + c.d0_m + c.predict_s * o.vel_mps.norm();
        o.radius_m + apf.max(c.r_imp_m).max(c.soft_slow_outer_m)
    }

    /// Gather the obstacles that can affect a drone at `p` into `self.near`
    /// and their keep-out discs into `self.discs`.
    fn gather(&mut self, obstacles: &[ObstacleView], p: Vector2<f64>) {
        let Self {
            obstacle_grid,
            obstacle_pts,
            near,
            discs,
            cfg,
            near_reach_m,
            ..
        } = self;
        near.clear();
        discs.clear();
        let reach = *near_reach_m;
        obstacle_grid.for_each_within(obstacle_pts, p, reach, |j, _| {
            if let Some(o) = obstacles.get(j) {
                near.push(*o);
            }
        });
        for o in near.iter() {
            discs.push(keep_out(cfg, o, p));
        }
    }

    fn write(&self, out: &mut TickOutput, fence: &Fence, t_s: f64, fresh: bool) {
        let n = self.followers.len() + 1;
        out.targets_m.clear();
        out.ref_pos_m.clear();
        out.ref_vel_mps.clear();
        out.deflection_m.clear();
        out.stretch_m.clear();
        out.targets_m.reserve(n);
        let z = fence.z_m;
        let all = std::iter::once((&self.leader, None)).chain(
            self.followers
                .iter()
                .zip(self.lag_m.iter().zip(&self.deflections))
                .map(|(r, ld)| (r, Some(ld))),
        );
        for (i, (r, ld)) in all.enumerate() {
            let sp = self.setpoints.get(i).copied().unwrap_or(r.p);
            out.targets_m.push(Vector3::new(sp.x, sp.y, z));
            out.ref_pos_m.push(Vector3::new(r.p.x, r.p.y, z));
            out.ref_vel_mps.push(Vector3::new(r.v.x, r.v.y, 0.0));
            let (defl, stretch) = ld.map_or((0.0, 0.0), |(l, d)| (d.offset_m().norm(), *l));
            out.deflection_m.push(defl);
            out.stretch_m.push(stretch);
        }
        out.stalled = self.planner.escaping(t_s);
        out.fresh = fresh;
    }
}

/// Where the leader heads this tick: the goal, or a gate waypoint it flies
/// through without braking.
#[derive(Debug, Clone, Copy)]
struct Target {
    pos_m: Vector2<f64>,
    vel_mps: Vector2<f64>,
    waypoint: bool,
}

/// The references' repulsion distance and smallest gap (m) for `followers`
/// on a ring of separation `separation_m` scaled by `scale`: fractions of
/// the ring's closest spacing (`formation::min_spacing_m`, at most c), so
/// the drone spacing follows c and shrinks with the ring (the gap never
/// below `min_drone_gap_floor_m`).
fn drone_spacing_m(
    cfg: &ControlConfig,
    followers: usize,
    separation_m: f64,
    scale: f64,
) -> (f64, f64) {
    let spacing = scale * formation::min_spacing_m(followers, separation_m).min(separation_m);
    let gap = (cfg.min_drone_gap_frac * spacing).max(cfg.min_drone_gap_floor_m);
    (cfg.drone_sep_frac * spacing, gap)
}

/// The keep-out disc the safety stage enforces around `o` for a drone at
/// `p`: radius + clearance of its kind + its approach × the tracking lag.
fn keep_out(cfg: &ControlConfig, o: &ObstacleView, p: Vector2<f64>) -> Disc {
    let closing = (p - o.pos_m)
        .try_normalize(1e-12)
        .map_or(0.0, |n| o.vel_mps.dot(&n).max(0.0));
    Disc {
        centre_m: o.pos_m,
        radius_m: o.radius_m + cfg.clearance_m(o.kind) + closing * cfg.tracking_lag_s,
    }
}

fn xy(p: &Vector3<f64>) -> Option<Vector2<f64>> {
    (p.x.is_finite() && p.y.is_finite()).then(|| Vector2::new(p.x, p.y))
}

fn cap_norm(v: Vector2<f64>, max: f64) -> Vector2<f64> {
    let n = v.norm();
    if n > max && n > 0.0 {
        v * (max / n)
    } else {
        v
    }
}

#[cfg(test)]
mod tests;
