//! SimFleet: the fleet as simulated Crazyflies — the cf2x model with its
//! onboard commander and PID (`crate::sim`) in a scene, with contacts checked
//! at every physics step. A drone that touches an obstacle or another drone
//! is stopped (motors off, as a real one would fall) and reported unhealthy;
//! contacts are counted as events by the crate's one contact rule
//! ([`ContactEvents`]: once per pair, when it begins, airborne drones only),
//! the same count the flight report makes from the trajectory.

use super::{DroneFault, DroneReport, DroneTelemetry, Fleet, FleetError};
use crate::geometry::{ContactEvents, Pair};
use crate::scene::Scene;
use crate::setpoint::{HighLevel, OnboardIntegral, Setpoint};
use crate::sim::{Contact, SimConfig, SimError, SimSwarm, World};
use nalgebra::Vector3;

pub struct SimFleet {
    scene: Scene,
    swarm: SimSwarm,
    world: World,
    dt_s: f64,
    steps: u64,
    crashed: Vec<bool>,
    positions: Vec<Vector3<f64>>,
    contacts: Vec<Contact>,
    events: ContactEvents,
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
            events: ContactEvents::new(),
            first_collision: None,
        }
    }

    /// Contact events so far (drone–obstacle, drone–gate-post, drone–drone).
    pub fn collisions(&self) -> u32 {
        self.events.events()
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
        self.world
            .query(&self.scene, t_s, &self.positions, &mut self.contacts);
        // Drones on the ground (before take-off, after landing) touch nothing.
        let positions = &self.positions;
        let (crashed, first) = (&mut self.crashed, &mut self.first_collision);
        self.events.check(
            self.contacts.iter().map(Contact::pair),
            |d| positions[d].z,
            |pair| {
                if first.is_none() {
                    let what = match pair {
                        Pair::Obstacle { drone, obstacle } => {
                            format!("drone {drone} hit obstacle {obstacle}")
                        }
                        Pair::GatePost { drone, post } => {
                            format!("drone {drone} hit gate post {post}")
                        }
                        Pair::Drones { a, b } => format!("drones {a} and {b} touched"),
                    };
                    *first = Some(format!("{what} at t = {t_s:.2} s"));
                }
                for d in pair.drones_involved() {
                    crashed[d] = true;
                }
            },
        );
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
