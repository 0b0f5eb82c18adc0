//! [`SwarmController`]: one control tick for the whole swarm (the order of
//! the stages is documented in `control`'s module doc). Owns the references,
//! the link ODE states and the scratch buffers that keep a tick
//! allocation-free; the laws themselves live in the sibling modules.

use super::apf::{self, LeaderInput, LeaderPlanner};
use super::config::ControlConfig;
use super::formation;
use super::gate::GatePassage;
use super::impedance::{LinkModel, LinkParams, LinkState};
use super::obstacle_link::{Deflection, Demand, ObstacleLinks};
use super::placement;
use super::safety::{self, Disc, Fence};
use super::{ControlError, ObstacleView, TickInput, TickOutput};
use crate::geometry::Grid;
use crate::params::ImpedanceParams;
use crate::scene::{Arena, Gate};
use crate::setpoint::OnboardIntegral;
use nalgebra::{Vector2, Vector3};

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
    stuck_anchor_m: Vec<Vector2<f64>>,
    /// … its smallest lag while the leader waited, and for how long the
    /// leader has waited without it shrinking (s).
    stuck_best_m: Vec<f64>,
    waited_s: Vec<f64>,
    stuck_s: Vec<f64>,
    sep_m: f64,
    /// The smallest distance the safety stage keeps between references.
    gap_m: f64,
    link: LinkModel,
    obstacle_links: ObstacleLinks,
    leader: Ref,
    /// The leader's planned (acceleration-limited) velocity.
    leader_plan_v: Vector2<f64>,
    followers: Vec<Ref>,
    links: Vec<LinkState>,
    deflections: Vec<Deflection>,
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
    near: Vec<ObstacleView>,
    discs: Vec<Disc>,
    staged: Vec<Ref>,
    /// Stage 8, [leader, followers…]: the estimate of each drone's onboard
    /// position-error integral (m·s), the drone's last measured position and
    /// the setpoint last sent (the reference less the integral's pull).
    onboard_i: Vec<Vector2<f64>>,
    last_meas: Vec<Option<Vector2<f64>>>,
    setpoints: Vec<Vector2<f64>>,
    /// Where `hold_tick` holds each drone.
    hold_pts: Vec<Vector2<f64>>,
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
        let obstacle_links = ObstacleLinks::new(&cfg, dt).map_err(|e| ControlError::Params {
            field: e.field,
            value: e.value,
        })?;
        let mut slots = Vec::with_capacity(followers);
        formation::slot_offsets(followers, params.separation, &mut slots);
        let spacing = formation::min_spacing_m(followers, params.separation).min(params.separation);
        let sep_m = cfg.drone_sep_frac * spacing;
        let gap_m = (cfg.min_drone_gap_frac * spacing).max(cfg.min_drone_gap_floor_m);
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
            staged: Vec::with_capacity(followers),
            drone_pts: Vec::with_capacity(followers + 1),
            ring: slots.clone(),
            slot_vel: vec![Vector2::zeros(); followers],
            slots_prev: slots.clone(),
            gate: None,
            placement: placement::Placement::AS_IS,
            lag_m: vec![0.0; followers],
            stuck_anchor_m: vec![Vector2::zeros(); followers],
            stuck_best_m: vec![f64::INFINITY; followers],
            waited_s: vec![0.0; followers],
            stuck_s: vec![0.0; followers],
            slots,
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
            near: Vec::new(),
            discs: Vec::new(),
            onboard_i: vec![Vector2::zeros(); followers + 1],
            last_meas: vec![None; followers + 1],
            setpoints,
            hold_pts: Vec::with_capacity(followers + 1),
            onboard: OnboardIntegral::NONE,
        })
    }

    /// Model the drones' onboard position integral (stage 8); the default is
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
        let pl = placement::place(
            &self.cfg,
            ground,
            &self.ring,
            self.params.separation,
            self.gap_m,
        )?;
        if pl != placement::Placement::AS_IS {
            self.ring = pl.apply(&self.ring);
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
        self.gate = GatePassage::plan(
            gate,
            self.leader_start_m,
            goal_m,
            &self.ring,
            self.params.separation,
            &self.cfg,
            obstacles,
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
    /// k stands at `leader_start + slot_offsets()[k]`.
    pub fn slot_offsets(&self) -> &[Vector2<f64>] {
        &self.slots
    }

    /// Where to put the drones before take-off, [leader, followers…]: the
    /// leader's start and its slots, each clamped into the geofence of
    /// `arena` (a slot may fall outside a small arena).
    pub fn start_positions(&self, arena: &Arena) -> Vec<Vector2<f64>> {
        let fence = Fence::new(
            arena,
            self.cfg.geofence_margin_m,
            self.cfg.ceiling_margin_m,
            self.altitude_m,
        );
        std::iter::once(self.leader_start_m)
            .chain(self.ring.iter().map(|o| self.leader_start_m + o))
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
        if !self.started {
            self.start(inp);
        }
        self.observe(inp, dt);
        self.leash(inp);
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
        for i in 0..self.followers.len() {
            let r = self.step_follower(i, inp, &fence, leader_prev.p, dt);
            self.staged.push(r);
        }
        for (r, s) in self.followers.iter_mut().zip(self.staged.drain(..)) {
            *r = s;
        }
        self.compensate(inp, &fence);
        self.write(out, &fence, inp.t_s, true);
    }

    fn ensure_models(&mut self, dt: f64) {
        if (self.link.dt_s() - dt).abs() > 1e-12 {
            if let Ok(m) = LinkModel::new(*self.link.params(), dt) {
                self.link = m;
            }
        }
        if (self.obstacle_links.dt_s() - dt).abs() > 1e-12 {
            if let Ok(m) = ObstacleLinks::new(&self.cfg, dt) {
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
            self.stuck_anchor_m[i] = p;
        }
        self.setpoints.clear();
        self.setpoints.push(self.leader.p);
        self.setpoints.extend(self.followers.iter().map(|r| r.p));
        self.onboard_i.fill(Vector2::zeros());
        self.last_meas.fill(None);
    }

    /// Keep every reference within `leash_m` of its measured drone.
    fn leash(&mut self, inp: &TickInput) {
        let leash = self.cfg.leash_m;
        let pull = |r: &mut Ref, meas: Option<Vector2<f64>>| {
            if let Some(m) = meas {
                let d = r.p - m;
                let n = d.norm();
                if n > leash {
                    r.p = m + d * (leash / n);
                }
            }
        };
        pull(&mut self.leader, xy(&inp.leader.pos_m));
        for (i, r) in self.followers.iter_mut().enumerate() {
            pull(r, inp.followers.get(i).and_then(|s| xy(&s.pos_m)));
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

    /// Update how long each lagging follower has been stuck: its reference
    /// has not got `STUCK_MOVE_M` away from where it was when it last did
    /// (pinned behind an obstacle, against the fence), or, while the leader
    /// waits for it, its lag has not shrunk by `STUCK_MOVE_M` (dithering
    /// between two keep-outs). A follower that moves but loses ground while
    /// the leader flies on (slowed near a person) is not stuck: the leader
    /// slows and waits for it.
    fn watch_stuck(&mut self, dt: f64) {
        let free = self.cfg.stretch_free_frac * self.params.separation;
        let leader_waits = self.leader.v.norm() < 0.05;
        for i in 0..self.followers.len() {
            let (lag, p) = (self.lag_m[i], self.followers[i].p);
            if lag <= free {
                self.stuck_anchor_m[i] = p;
                self.stuck_best_m[i] = lag;
                self.stuck_s[i] = 0.0;
                self.waited_s[i] = 0.0;
                continue;
            }
            if (p - self.stuck_anchor_m[i]).norm() > STUCK_MOVE_M {
                self.stuck_anchor_m[i] = p;
                self.stuck_s[i] = 0.0;
            } else {
                self.stuck_s[i] += dt;
            }
            if !leader_waits || lag < self.stuck_best_m[i] - STUCK_MOVE_M {
                self.stuck_best_m[i] = lag;
                self.waited_s[i] = 0.0;
            } else {
                self.waited_s[i] += dt;
            }
            self.stuck_s[i] = self.stuck_s[i].max(self.waited_s[i]);
        }
    }

    /// The slots for the leader's new position (folding toward the gate's
    /// column block and back), and how fast they moved.
    /// Past the gate and near the goal (a moving goal caught early, a goal
    /// just beyond the gate) the ring re-forms whatever the fold: the swarm
    /// lands in its ring.
    fn fold_slots(&mut self, goal_m: Vector2<f64>, dt: f64) {
        let Some(g) = &self.gate else {
            return;
        };
        std::mem::swap(&mut self.slots_prev, &mut self.slots);
        let mut sigma = g.fold(self.leader.p);
        if g.stage() == super::gate::Stage::Done {
            sigma = sigma.min((goal_m - self.leader.p).norm() / g.ramp_m());
        }
        g.offsets(&self.ring, sigma, &mut self.slots);
        for ((v, now), before) in self
            .slot_vel
            .iter_mut()
            .zip(&self.slots)
            .zip(&self.slots_prev)
        {
            *v = (now - before) / dt;
        }
    }

    /// Move the leader's reference toward `target`.
    fn step_leader(&mut self, inp: &TickInput, fence: &Fence, target: Target, dt: f64) {
        let cfg = self.cfg;
        let prev = self.leader;
        self.watch_stuck(dt);

        let cap = wait_cap(&self.params, &cfg, &self.lag_m, &self.stuck_s)
            * apf::soft_speed_cap(
                &cfg,
                prev.p,
                cruise_speed_mps(&self.params, &cfg),
                inp.obstacles,
            );
        let v_des = self.planner.desired_velocity(
            &cfg,
            &LeaderInput {
                t_s: inp.t_s,
                pos_m: prev.p,
                vel_mps: prev.v,
                goal_m: target.pos_m,
                goal_vel_mps: target.vel_mps,
                waypoint: target.waypoint,
                obstacles: inp.obstacles,
                speed_cap_mps: cap,
                fence,
            },
        );
        // The planned velocity is the state (acceleration-limited); the
        // reactive terms (separation, guard) act on top of it each tick
        // without accumulating into it.
        let plan_prev = self.leader_plan_v;
        let plan = plan_prev + cap_norm(v_des - plan_prev, cfg.max_accel_mps2 * dt);
        self.leader_plan_v = plan;
        // The leader has right of way: no separation push from its
        // followers (they yield; the safety stage's discs still keep it off
        // them), so a follower held in a corner cannot hold it off its goal.
        let mut v = apf::guard_velocity(&cfg, prev.p, plan, inp.obstacles);
        v = cap_norm(
            fence.brake_velocity(prev.p, v, cfg.fence_brake_per_s),
            cfg.safety_speed_mps,
        );
        self.discs.clear();
        for o in inp.obstacles {
            self.discs.push(keep_out(&cfg, o, prev.p));
        }
        self.push_drone_discs(0, prev.p);
        let p = safety::safe_target(
            prev.p,
            prev.p + v * dt,
            dt,
            cfg.safety_speed_mps,
            &self.discs,
            fence,
        );
        let v_new = (p - prev.p) / dt;
        self.leader = Ref { p, v: v_new };
    }

    /// Move follower `i`'s reference (returned, committed after all moved).
    ///
    /// The link is the paper's ODE driven by the leader's motion alone
    /// (F·v, plus the end stop): its offset is where the follower should be
    /// relative to its slot, and the constraints never write into it. The
    /// reference tracks slot + link + obstacle deflection — the target's own
    /// velocity plus `goal_gain_per_s` × the way still to go — around
    /// obstacles and other drones, so a follower held back by a person
    /// rejoins as soon as it is free rather than at the soft link's pace.
    fn step_follower(
        &mut self,
        i: usize,
        inp: &TickInput,
        fence: &Fence,
        _leader_prev_m: Vector2<f64>,
        dt: f64,
    ) -> Ref {
        let cfg = self.cfg;
        let prev = self.followers[i];
        let slot = self.slots[i];
        self.gather(inp.obstacles, prev.p);
        let mut demand = Demand::default();
        for o in &self.near {
            self.obstacle_links.add_demand(prev.p, o, &mut demand);
        }
        self.obstacle_links.step(&mut self.deflections[i], &demand);
        let v_leader = self.leader.v;
        let m = self.params.mass;
        let mut f_ext = -v_leader * self.params.force;
        f_ext += end_stop(&self.links[i], m, cfg.max_stretch_m, cfg.end_stop_rad_s);
        self.link.step(&mut self.links[i], f_ext);
        if !self.links[i].is_finite() {
            self.links[i] = LinkState::default();
        }
        let n_obstacle_discs = self.discs.len();
        self.push_drone_discs(i + 1, prev.p);
        let defl = self.deflections[i];
        let slot_m = fence.clamp(self.leader.p + slot);
        let free = slot_m + self.links[i].x_m + defl.offset_m();
        let v_slot = v_leader + self.slot_vel.get(i).copied().unwrap_or_default();
        let v_free = v_slot + self.links[i].v_mps + defl.rate_mps();

        // Through the gate, not round a post: a follower whose way crosses
        // the gate's line outside the opening aims at its mouth first.
        let aim = self.gate.as_ref().map_or(free, |g| g.through(prev.p, free));
        let v_track = v_free + (free - prev.p) * cfg.goal_gain_per_s;
        let v_aim = if aim == free {
            v_track
        } else {
            (aim - prev.p).try_normalize(1e-9).unwrap_or_default() * v_track.norm()
        };
        // Around an obstacle that stands between the follower and its target,
        // not into it: the follower plans its own way round.
        let mut v = detour(
            &cfg,
            prev.p,
            v_aim,
            aim,
            &self.near,
            &self.discs[n_obstacle_discs..],
        ) + self.separation_push(i + 1, prev.p);
        // A follower may outrun its leader's cruise speed by the ratio
        // follower_max / max_speed to catch up (so soft swarms rejoin
        // gently, hard ones briskly). Near a person it slows as the leader
        // does, from the cruise speed (the drone must be able to brake to
        // the person's cap within the zone's width).
        let cruise = cruise_speed_mps(&self.params, &cfg);
        let near_person = apf::soft_speed_cap(&cfg, prev.p, cruise, &self.near);
        let cap = if near_person < cruise {
            near_person
        } else {
            cruise * cfg.follower_max_speed_mps / cfg.max_speed_mps
        };
        v = cap_norm(v, cap);
        v = prev.v + cap_norm(v - prev.v, 1.5 * cfg.max_accel_mps2 * dt);
        v = apf::guard_velocity(&cfg, prev.p, v, &self.near);
        // Around another drone's keep-out disc rather than into it, on the
        // side of the slot: a follower behind the leader goes round it.
        let toward = slot_m - prev.p;
        v = slide_around(
            prev.p,
            v,
            &self.discs[n_obstacle_discs..],
            toward,
            self.gap_m,
        );
        // The guard and the slide turn the velocity; neither may lift it
        // above the cap (the slow-down near a person holds whatever the way).
        v = cap_norm(v, cap.max(guard_floor_mps(&cfg, prev.p, &self.near)));
        v = cap_norm(
            fence.brake_velocity(prev.p, v, cfg.fence_brake_per_s),
            cfg.safety_speed_mps,
        );
        let step = prev.p + v * dt;
        let step = self
            .gate
            .as_ref()
            .map_or(step, |g| g.keep_between(prev.p, step));
        let p = safety::safe_target(prev.p, step, dt, cfg.safety_speed_mps, &self.discs, fence);
        // How far the reference is from where its link puts it, beyond the
        // deflection around obstacles: what the leader waits for.
        self.lag_m[i] = (p - slot_m - defl.offset_m()).norm();
        Ref {
            p,
            v: (p - prev.p) / dt,
        }
    }

    /// Keep-out discs around the other references near `p`, so the safety
    /// stage never lets two targets meet. Followers keep `gap_m` from each
    /// other (previous positions) and from the leader (its new position:
    /// followers yield); the leader keeps only `LEADER_GAP_FRAC` of it, so
    /// its own followers cannot wall it in.
    fn push_drone_discs(&mut self, me: usize, p: Vector2<f64>) {
        let gap = self.gap_m;
        let r = if me == 0 { LEADER_GAP_FRAC * gap } else { gap };
        let leader = self.leader.p;
        let Self {
            drone_grid,
            drone_pts,
            discs,
            ..
        } = self;
        drone_grid.for_each_within(drone_pts, p, 2.0 * gap, |j, _| {
            if j != me && j != 0 {
                discs.push(Disc {
                    centre_m: drone_pts[j],
                    radius_m: r,
                });
            }
        });
        if me != 0 {
            discs.push(Disc {
                centre_m: leader,
                radius_m: r,
            });
        }
    }

    /// Repulsion of reference `me` (0 = leader) from the others within the
    /// separation distance: followers' previous positions (so the order of
    /// updates does not matter) and, for a follower, the leader's new one.
    fn separation_push(&self, me: usize, p: Vector2<f64>) -> Vector2<f64> {
        let mut push = Vector2::zeros();
        let sep = self.sep_m;
        if sep <= 0.0 {
            return push;
        }
        let mut add = |q: Vector2<f64>, j: usize| {
            let d = (p - q).norm();
            if d >= sep {
                return;
            }
            let away = (p - q).try_normalize(1e-12).unwrap_or_else(|| {
                // Coincident: split deterministically by index.
                Vector2::new((me as f64 - j as f64).signum(), 0.0)
            });
            push += away * (self.cfg.k_sep_per_s * (sep - d));
        };
        self.drone_grid
            .for_each_within(&self.drone_pts, p, sep, |j, _| {
                if j != me && j != 0 {
                    add(self.drone_pts[j], j);
                }
            });
        if me != 0 {
            add(self.leader.p, 0);
        }
        push
    }

    /// Hold the swarm still before a high-level landing (after the goal was
    /// reached): the references stop where they are and each drone is
    /// brought to rest one onboard-integral pull (see [`OnboardIntegral`])
    /// short of its reference, because a landing planned from where the
    /// drone hovers hands it to a trajectory that the wound-up integral
    /// then carries that pull further: so it lands on its reference.
    /// `out.ref_pos_m` holds where each drone is held; `out.targets_m` the
    /// setpoints (reference − 2 × pull), both made safe like any target.
    pub fn hold_tick(&mut self, inp: &TickInput, out: &mut TickOutput) {
        let (fence, dt, usable) = self.begin_tick(inp);
        if !usable || !self.started {
            self.write(out, &fence, inp.t_s, false);
            return;
        }
        self.observe(inp, dt);
        self.leader.v = Vector2::zeros();
        for r in &mut self.followers {
            r.v = Vector2::zeros();
        }
        let ratio = self.onboard.per_s;
        let n = self.followers.len() + 1;
        self.hold_pts.clear();
        for i in 0..n {
            let r = if i == 0 {
                self.leader.p
            } else {
                self.followers[i - 1].p
            };
            let pull = self.onboard_i.get(i).copied().unwrap_or_default() * ratio;
            self.gather(inp.obstacles, r);
            let safe = |to: Vector2<f64>, discs: &[Disc]| {
                safety::safe_target(r, to, 1.0, (to - r).norm(), discs, &fence)
            };
            self.hold_pts.push(safe(r - pull, &self.discs));
            self.setpoints[i] = safe(r - pull * 2.0, &self.discs);
        }
        self.write(out, &fence, inp.t_s, true);
        for (o, h) in out.ref_pos_m.iter_mut().zip(&self.hold_pts) {
            o.x = h.x;
            o.y = h.y;
        }
    }

    /// Stage 8, first half: integrate what each drone's onboard controller
    /// has integrated since the last tick, the setpoint it held minus its
    /// position (trapezoid over the two measurements), clipped as it clips.
    fn observe(&mut self, inp: &TickInput, dt: f64) {
        let n = self.followers.len() + 1;
        self.onboard_i.resize(n, Vector2::zeros());
        self.last_meas.resize(n, None);
        let clip = self.onboard.clip_m_s;
        for i in 0..n {
            let meas = if i == 0 {
                xy(&inp.leader.pos_m)
            } else {
                inp.followers.get(i - 1).and_then(|s| xy(&s.pos_m))
            };
            if let (Some(now), Some(before), Some(sp)) =
                (meas, self.last_meas[i], self.setpoints.get(i))
            {
                let e = sp - (now + before) * 0.5;
                let acc = (self.onboard_i[i] + e * dt).map(|v| v.clamp(-clip, clip));
                if acc.x.is_finite() && acc.y.is_finite() {
                    self.onboard_i[i] = acc;
                }
            }
            self.last_meas[i] = meas;
        }
    }

    /// Stage 8, second half: each setpoint is its reference less the pull
    /// of the drone's onboard integral (`onboard.per_s` × the estimate), so
    /// the drone settles on the reference instead of overshooting it; then
    /// made safe from the reference (fence, obstacle keep-out discs).
    fn compensate(&mut self, inp: &TickInput, fence: &Fence) {
        let ratio = self.onboard.per_s;
        let n = self.followers.len() + 1;
        self.setpoints.resize(n, Vector2::zeros());
        for i in 0..n {
            let r = if i == 0 {
                self.leader
            } else {
                self.followers[i - 1]
            };
            let pull = self.onboard_i.get(i).copied().unwrap_or_default() * ratio;
            if pull.norm() < 1e-9 {
                self.setpoints[i] = r.p;
                continue;
            }
            self.gather(inp.obstacles, r.p);
            self.setpoints[i] =
                safety::safe_target(r.p, r.p - pull, 1.0, pull.norm(), &self.discs, fence);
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

/// The leader's cruise speed its links allow (m/s): `pace_c_per_rad`
/// separations per radian of the link's natural frequency √(k/m), capped at
/// the cruise limit (see [`ControlConfig::pace_c_per_rad`]).
pub fn cruise_speed_mps(p: &ImpedanceParams, cfg: &ControlConfig) -> f64 {
    let v = cfg.pace_c_per_rad * p.separation * (p.stiffness / p.mass).sqrt();
    if v.is_finite() {
        v.min(cfg.max_speed_mps)
    } else {
        cfg.max_speed_mps
    }
}

/// Waiting helps a follower that is catching up; one held still for
/// `STUCK_AFTER_S` (see `watch_stuck`: behind a person, against the fence)
/// is not waited for: the leader moving on moves its slot, which frees it.
const STUCK_AFTER_S: f64 = 1.5;
/// … that is, less than 0.05 m/s on average over that time (m).
const STUCK_MOVE_M: f64 = 0.05 * STUCK_AFTER_S;

/// The leader's waiting factor (0–1): 1 while every link is stretched less
/// than `stretch_free_frac` × c, falling to 0 at `stretch_stop_frac` × c;
/// followers stuck for `STUCK_AFTER_S` do not count.
fn wait_cap(p: &ImpedanceParams, cfg: &ControlConfig, lags_m: &[f64], stuck_s: &[f64]) -> f64 {
    let stretch = lags_m
        .iter()
        .zip(stuck_s)
        .filter(|(_, s)| **s < STUCK_AFTER_S)
        .map(|(l, _)| *l)
        .fold(0.0, f64::max);
    let (free, stop) = (
        cfg.stretch_free_frac * p.separation,
        cfg.stretch_stop_frac * p.separation,
    );
    (1.0 - (stretch - free) / (stop - free)).clamp(0.0, 1.0)
}

/// The leader's keep-out from its followers, as a fraction of `gap_m`.
const LEADER_GAP_FRAC: f64 = 0.6;

/// The end stop's force on a link stretched beyond `max_m`: a spring of
/// natural frequency `w_rad_s` on the excess, critically damped while the
/// stretch still grows.
fn end_stop(l: &LinkState, mass: f64, max_m: f64, w_rad_s: f64) -> Vector2<f64> {
    let n = l.x_m.norm();
    if n <= max_m {
        return Vector2::zeros();
    }
    let u = l.x_m / n;
    let outward = l.v_mps.dot(&u).max(0.0);
    -u * (mass * w_rad_s * w_rad_s * (n - max_m) + 2.0 * mass * w_rad_s * outward)
}

/// A follower's velocity toward `target`, turned along the tangent of the
/// first circle that blocks the straight way: an obstacle's keep-out (its
/// radius, the margin of its kind and a little) or another drone's disc
/// (`drones`, grown by the same little). It goes round on the side the target lies, unless
/// that side's tangent runs straight into another circle (squeezed between
/// a post and a parked drone): then the other way. The follower goes round
/// stands, people and drones the leader passed instead of pressing against
/// them. Unchanged when the way is clear or the drone is already inside the
/// circle (the guard and the slide push it out).
fn detour(
    cfg: &ControlConfig,
    p: Vector2<f64>,
    v: Vector2<f64>,
    target: Vector2<f64>,
    near: &[ObstacleView],
    drones: &[Disc],
) -> Vector2<f64> {
    const SLACK_M: f64 = 0.05;
    let circles = near
        .iter()
        .map(|o| (o.pos_m, o.radius_m + cfg.margin_m(o.kind) + SLACK_M))
        .chain(drones.iter().map(|d| (d.centre_m, d.radius_m + SLACK_M)));
    let to = target - p;
    let len = to.norm();
    let Some(dir) = to.try_normalize(1e-9) else {
        return v;
    };
    // The first circle the ray p + t·dir (0 < t ≤ len) enters, if any.
    let first_hit = |dir: Vector2<f64>, len: f64, skip: Option<usize>| {
        let mut first: Option<(f64, usize, Vector2<f64>, f64)> = None;
        for (k, (c, r)) in circles.clone().enumerate() {
            if Some(k) == skip {
                continue;
            }
            let d = c - p;
            let along = d.dot(&dir);
            if d.norm() <= r || along <= 0.0 || along - r > len {
                continue;
            }
            if (d - dir * along).norm() >= r {
                continue;
            }
            if first.is_none_or(|(a, ..)| along < a) {
                first = Some((along, k, c, r));
            }
        }
        first
    };
    let Some((_, k, c, r)) = first_hit(dir, len, None) else {
        return v;
    };
    let d = c - p;
    let l = d.norm();
    let alpha = (r / l).clamp(-1.0, 1.0).asin();
    let u = d / l;
    let tangent = |side: f64| {
        let (sa, ca) = (side * alpha).sin_cos();
        Vector2::new(u.x * ca - u.y * sa, u.x * sa + u.y * ca)
    };
    // The target's side of the line to the circle's centre first.
    let side = if d.perp(&to) >= 0.0 { 1.0 } else { -1.0 };
    let reach = (l * l - r * r).max(0.0).sqrt();
    let pick = [side, -side]
        .into_iter()
        .find(|s| first_hit(tangent(*s), reach, Some(k)).is_none())
        .unwrap_or(side);
    tangent(pick) * v.norm()
}

/// Turn the part of `v` that heads into a disc tangential (same speed),
/// progressively within `band_m` of the disc's edge, on the side `toward`
/// points to: a drone slides around another drone's keep-out disc instead
/// of stopping against it.
fn slide_around(
    p: Vector2<f64>,
    mut v: Vector2<f64>,
    discs: &[Disc],
    toward: Vector2<f64>,
    band_m: f64,
) -> Vector2<f64> {
    for d in discs {
        let r = p - d.centre_m;
        let Some(n) = r.try_normalize(1e-9) else {
            continue;
        };
        let gap = r.norm() - d.radius_m;
        let inward = -v.dot(&n);
        if gap >= band_m || inward <= 0.0 {
            continue;
        }
        let lambda = (1.0 - gap / band_m).clamp(0.0, 1.0);
        // On the side the velocity already turns to (the detour's choice);
        // head-on, on the side `toward` points to.
        let mut t = Vector2::new(-n.y, n.x);
        let along = t.dot(&v);
        let side = if along.abs() > 0.1 * v.norm() {
            along
        } else {
            t.dot(&toward)
        };
        if side < 0.0 {
            t = -t;
        }
        v += (n + t) * (inward * lambda);
    }
    v
}

/// The least speed a drone must keep near moving obstacles whatever its cap:
/// that of the fastest one within d₀ of its keep-out circle (m/s), so a
/// drone can always step out of the way of a person walking into it.
fn guard_floor_mps(cfg: &ControlConfig, p: Vector2<f64>, near: &[ObstacleView]) -> f64 {
    near.iter()
        .filter(|o| (p - o.pos_m).norm() - o.radius_m - cfg.margin_m(o.kind) < cfg.d0_m)
        .map(|o| o.vel_mps.norm())
        .fold(0.0, f64::max)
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
#[path = "swarm_tests.rs"]
mod tests;
