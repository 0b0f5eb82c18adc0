//! SimFleet: the fleet as simulated Crazyflies — the cf2x model with its
//! onboard commander and PID (`crate::sim`) in a scene, with contacts checked
//! at every physics step. A drone that touches an obstacle or another drone
//! is stopped (motors off, as a real one would fall) and reported unhealthy;
//! each contact is counted once per pair, when it begins.

use super::{DroneFault, DroneReport, DroneTelemetry, Fleet, FleetError};
use crate::scene::Scene;
use crate::setpoint::{HighLevel, OnboardIntegral, Setpoint};
use crate::sim::{Contact, SimConfig, SimError, SimSwarm, World};
use nalgebra::Vector3;
use std::collections::HashSet;

pub struct SimFleet {
    scene: Scene,
    swarm: SimSwarm,
    world: World,
    dt_s: f64,
    steps: u64,
    crashed: Vec<bool>,
    positions: Vec<Vector3<f64>>,
    contacts: Vec<Contact>,
    /// Pairs in contact at the last check, to count each contact once.
    touching: HashSet<(usize, usize, u8)>,
    touching_now: HashSet<(usize, usize, u8)>,
    collisions: u32,
    first_collision: Option<String>,
}

impl SimFleet {
    /// What the host must model of the simulated drones' onboard controller:
    /// the DSL PID's position integral.
    pub const ONBOARD: OnboardIntegral = crate::sim::pid::ONBOARD_INTEGRAL;

    /// Drones at rest at `starts_m` (index 0 the leader) in `scene`.
    pub fn new(scene: &Scene, starts_m: &[Vector3<f64>], cfg: SimConfig) -> Self {
        let swarm = SimSwarm::new(starts_m, &cfg);
        SimFleet {
            scene: scene.clone(),
            swarm,
            world: World::new(0.5),
            dt_s: 1.0 / f64::from(cfg.physics_hz.max(1)),
            steps: 0,
            crashed: vec![false; starts_m.len()],
            positions: Vec::with_capacity(starts_m.len()),
            contacts: Vec::new(),
            touching: HashSet::new(),
            touching_now: HashSet::new(),
            collisions: 0,
            first_collision: None,
        }
    }

    /// Contact events so far (drone–obstacle, drone–gate-post, drone–drone).
    pub fn collisions(&self) -> u32 {
        self.collisions
    }

    /// A description of the first contact, if any.
    pub fn first_collision(&self) -> Option<&str> {
        self.first_collision.as_deref()
    }

    /// The fleet's clock (s since the mission started).
    pub fn now_s(&self) -> f64 {
        self.steps as f64 * self.dt_s
    }

    /// One report per drone (`fly --sim`): simulated drones have no battery
    /// and no link to lose.
    pub fn reports(&self) -> Vec<DroneReport> {
        (0..self.swarm.drones.len())
            .map(|i| DroneReport {
                uri: format!("sim:{i}"),
                name: if i == 0 {
                    "leader".into()
                } else {
                    format!("follower {i}")
                },
                battery_takeoff_v: None,
                battery_landing_v: None,
                link_losses: 0,
                link_lost_at_s: None,
                last_telemetry_age_s: Some(0.0),
            })
            .collect()
    }

    fn check_contacts(&mut self, t_s: f64) {
        self.swarm.positions_into(&mut self.positions);
        // Drones still on the ground (before take-off, after landing) touch nothing.
        self.world
            .query(&self.scene, t_s, &self.positions, &mut self.contacts);
        self.touching_now.clear();
        for c in &self.contacts {
            let (key, drones, what) = match *c {
                Contact::Obstacle {
                    drone, obstacle, ..
                } => (
                    (drone, obstacle, 0u8),
                    [Some(drone), None],
                    format!("drone {drone} hit obstacle {obstacle}"),
                ),
                Contact::GatePost { drone, post, .. } => (
                    (drone, post, 1u8),
                    [Some(drone), None],
                    format!("drone {drone} hit gate post {post}"),
                ),
                Contact::Drones { a, b, .. } => (
                    (a, b, 2u8),
                    [Some(a), Some(b)],
                    format!("drones {a} and {b} touched"),
                ),
            };
            let airborne = drones.iter().flatten().any(|&d| self.positions[d].z > 0.05);
            if !airborne {
                continue;
            }
            self.touching_now.insert(key);
            if !self.touching.contains(&key) {
                self.collisions += 1;
                if self.first_collision.is_none() {
                    self.first_collision = Some(format!("{what} at t = {t_s:.2} s"));
                }
                for d in drones.into_iter().flatten() {
                    self.crashed[d] = true;
                }
            }
        }
        std::mem::swap(&mut self.touching, &mut self.touching_now);
        for (d, crashed) in self.crashed.iter().enumerate() {
            if *crashed {
                let _ = self.swarm.drones[d].send_setpoint(Setpoint::Stop, t_s);
            }
        }
    }
}

impl Fleet for SimFleet {
    fn len(&self) -> usize {
        self.swarm.drones.len()
    }

    fn onboard_integral(&self) -> OnboardIntegral {
        SimFleet::ONBOARD
    }

    fn telemetry(&mut self, out: &mut Vec<DroneTelemetry>) -> Result<(), FleetError> {
        out.clear();
        for (i, d) in self.swarm.drones.iter().enumerate() {
            let s = d.state();
            let status = d.status();
            let fault = if self.crashed[i] {
                Some(DroneFault::Collided)
            } else {
                match status {
                    crate::sim::DroneStatus::Crashed => Some(DroneFault::Crashed),
                    crate::sim::DroneStatus::Locked => Some(DroneFault::Locked),
                    _ => None,
                }
            };
            out.push(DroneTelemetry {
                fault,
                ..DroneTelemetry::at(s.pos_m, s.vel_mps)
            });
        }
        Ok(())
    }

    fn take_off(&mut self, height_m: f64, duration_s: f64) -> Result<(), FleetError> {
        let now = self.now_s();
        for d in &mut self.swarm.drones {
            d.send_high_level(
                HighLevel::Takeoff {
                    height_m,
                    duration_s,
                },
                now,
            )
            .map_err(|e| FleetError::Invalid(e.to_string()))?;
        }
        Ok(())
    }

    fn send_setpoints(&mut self, setpoints: &[Setpoint]) -> Result<(), FleetError> {
        if setpoints.len() != self.len() {
            return Err(FleetError::Invalid(format!(
                "{} setpoints for {} drones",
                setpoints.len(),
                self.len()
            )));
        }
        let now = self.now_s();
        for (i, (d, sp)) in self.swarm.drones.iter_mut().zip(setpoints).enumerate() {
            if self.crashed[i] {
                continue;
            }
            d.send_setpoint(*sp, now)
                .map_err(|e| FleetError::Invalid(format!("drone {i}: {e}")))?;
        }
        Ok(())
    }

    fn land(&mut self, duration_s: f64) -> Result<(), FleetError> {
        let now = self.now_s();
        for (i, d) in self.swarm.drones.iter_mut().enumerate() {
            if self.crashed[i] {
                continue;
            }
            d.send_high_level(
                HighLevel::Land {
                    height_m: 0.0,
                    duration_s,
                },
                now,
            )
            .map_err(|e| FleetError::Invalid(e.to_string()))?;
        }
        Ok(())
    }

    fn motors_off(&mut self) -> Result<(), FleetError> {
        let now = self.now_s();
        for d in &mut self.swarm.drones {
            let _ = d.send_high_level(HighLevel::Stop, now);
        }
        Ok(())
    }

    fn emergency_stop(&mut self) -> Result<(), FleetError> {
        let now = self.now_s();
        for d in &mut self.swarm.drones {
            let _ = d.send_setpoint(Setpoint::Stop, now);
        }
        Ok(())
    }

    fn advance_to(&mut self, t_s: f64) -> Result<(), FleetError> {
        while self.now_s() + 0.5 * self.dt_s < t_s {
            let now = self.now_s();
            match self.swarm.step(now) {
                Ok(()) => {}
                Err(SimError::DroneDiverged { drone, t_s }) => {
                    return Err(FleetError::Diverged { drone, t_s })
                }
                Err(SimError::Diverged { t_s }) => {
                    return Err(FleetError::Diverged { drone: 0, t_s })
                }
                Err(e) => return Err(FleetError::Invalid(e.to_string())),
            }
            self.steps += 1;
            self.check_contacts(self.now_s());
        }
        Ok(())
    }
}
