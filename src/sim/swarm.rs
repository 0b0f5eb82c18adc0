//! Many simulated drones stepped together. Owns only the stepping (in
//! parallel across cores for large swarms, allocation-free) and the mapping
//! of a drone's divergence to its index; contacts and world queries live in
//! `world`, commands go to each drone directly.

use super::drone::SimDrone;
use super::{SimConfig, SimError};
use nalgebra::Vector3;
use rayon::prelude::*;

/// Swarms at least this large are stepped in parallel.
pub const PARALLEL_MIN_DRONES: usize = 256;
const CHUNK: usize = 64;

/// The drones of one simulation. Index i is drone i everywhere.
#[derive(Debug, Clone)]
pub struct SimSwarm {
    pub drones: Vec<SimDrone>,
}

impl SimSwarm {
    /// One idle drone at rest at each of `starts_m`.
    pub fn new(starts_m: &[Vector3<f64>], cfg: &SimConfig) -> Self {
        SimSwarm {
            drones: starts_m.iter().map(|p| SimDrone::new(*p, cfg)).collect(),
        }
    }

    /// One physics step of every drone at `now_s`. All drones are stepped
    /// even when one fails; the error names the lowest-numbered drone that
    /// diverged (it is marked crashed and frozen, the others fly on).
    pub fn step(&mut self, now_s: f64) -> Result<(), SimError> {
        let first_bad = if self.drones.len() >= PARALLEL_MIN_DRONES {
            self.drones
                .par_chunks_mut(CHUNK)
                .enumerate()
                .map(|(c, chunk)| step_all(chunk, now_s).map(|i| c * CHUNK + i))
                .reduce(|| None, |a, b| a.into_iter().chain(b).min())
        } else {
            step_all(&mut self.drones, now_s)
        };
        match first_bad {
            Some(drone) => Err(SimError::DroneDiverged { drone, t_s: now_s }),
            None => Ok(()),
        }
    }

    /// Copy every drone's position into `out` (cleared first; no allocation
    /// once `out` has the capacity).
    pub fn positions_into(&self, out: &mut Vec<Vector3<f64>>) {
        out.clear();
        out.extend(self.drones.iter().map(|d| d.state().pos_m));
    }
}

/// Step every drone; the index of the first that diverged.
fn step_all(drones: &mut [SimDrone], now_s: f64) -> Option<usize> {
    let mut first = None;
    for (i, d) in drones.iter_mut().enumerate() {
        if d.step(now_s).is_err() && first.is_none() {
            first = Some(i);
        }
    }
    first
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::setpoint::Setpoint;

    #[test]
    fn parallel_and_serial_stepping_agree() {
        let starts: Vec<_> = (0..PARALLEL_MIN_DRONES + 3)
            .map(|i| Vector3::new(i as f64 * 0.3, 0.0, 0.5))
            .collect();
        let mut swarm = SimSwarm::new(&starts, &SimConfig::default());
        let mut single = swarm.drones[PARALLEL_MIN_DRONES + 1].clone();
        let goal = Setpoint::Position {
            pos_m: Vector3::new(0.0, 0.0, 1.0),
            yaw_rad: 0.0,
        };
        for k in 0..100 {
            let t = k as f64 / 240.0;
            for d in swarm.drones.iter_mut() {
                d.send_setpoint(goal, t).unwrap();
            }
            single.send_setpoint(goal, t).unwrap();
            swarm.step(t).unwrap();
            single.step(t).unwrap();
        }
        assert_eq!(
            swarm.drones[PARALLEL_MIN_DRONES + 1].state(),
            single.state()
        );
        let mut pos = Vec::new();
        swarm.positions_into(&mut pos);
        assert_eq!(pos.len(), starts.len());
        assert!(pos[0].z > 0.5);
    }
}
