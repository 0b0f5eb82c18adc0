//! `sim bench`: the peer benchmark's manoeuvre (docs/sim-reference.md). N
//! drones start at rest on a square grid 0.5 m apart at z = 0.1 m; each
//! follows its start + (1, 0, 1) m along a straight ramp over the first 4 s
//! (the ramp's velocity given as feed-forward, as in the reference traces),
//! then holds; pyb physics (dyn on request) at 240 Hz, DSL PID at 48 Hz, no
//! obstacles. The
//! drones are independent, so they are split into chunks flown in parallel
//! across cores for the whole flight. The only place in `sim` that reads a
//! clock (it measures itself); the flight is allocation-free.

use super::peer::PeerFlight;
use super::pid::PidTarget;
use super::quadrotor::{Cf2x, DroneState, Physics};
use nalgebra::Vector3;
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

pub const PHYSICS_HZ: u32 = 240;
pub const CTRL_HZ: u32 = 48;
pub const GRID_SPACING_M: f64 = 0.5;
pub const START_Z_M: f64 = 0.1;
pub const RAMP_S: f64 = 4.0;
pub const RAMP_M: Vector3<f64> = Vector3::new(1.0, 0.0, 1.0);

/// What `sim bench --json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    pub drones: usize,
    pub seconds: f64,
    pub physics: &'static str,
    pub physics_hz: u32,
    pub ctrl_hz: u32,
    pub threads: usize,
    pub physics_steps: u64,
    pub wall_s: f64,
    pub drone_steps_per_s: f64,
    pub real_time_factor: f64,
    pub final_error_m: f64,
}

/// Drone i's start: row-major on a square grid.
pub fn start_of(i: usize, drones: usize) -> Vector3<f64> {
    let side = (drones as f64).sqrt().ceil().max(1.0) as usize;
    Vector3::new(
        (i % side) as f64 * GRID_SPACING_M,
        (i / side) as f64 * GRID_SPACING_M,
        START_Z_M,
    )
}

/// The target at control step k for a drone that started at `start`.
pub fn target_at(start: &Vector3<f64>, k: u64) -> PidTarget {
    let t = k as f64 / f64::from(CTRL_HZ);
    let (u, vel) = if t < RAMP_S {
        (t / RAMP_S, RAMP_M / RAMP_S)
    } else {
        (1.0, Vector3::zeros())
    };
    PidTarget {
        pos_m: start + RAMP_M * u,
        vel_mps: vel,
        rpy_rad: Vector3::zeros(),
        rpy_rates_radps: Vector3::zeros(),
    }
}

/// Fly a chunk of drones in lockstep: drones are independent, so stepping
/// them side by side lets the CPU overlap one drone's arithmetic with the
/// next one's (one drone alone is a chain of dependent operations).
fn fly(chunk: &mut [(Vector3<f64>, PeerFlight)], ctrl_steps: u64, substeps: u32) {
    for k in 0..ctrl_steps {
        for (start, flight) in chunk.iter_mut() {
            flight.command(&target_at(start, k));
        }
        for _ in 0..substeps {
            for (_, flight) in chunk.iter_mut() {
                flight.physics_step();
            }
        }
    }
}

/// Fly the manoeuvre with `drones` drones for `seconds` and time it.
pub fn run(drones: usize, seconds: f64, physics: Physics) -> BenchReport {
    let params = Cf2x::default();
    let substeps = PHYSICS_HZ / CTRL_HZ;
    let ctrl_steps = (seconds.max(0.0) * f64::from(CTRL_HZ)).round() as u64;
    let mut fleet: Vec<(Vector3<f64>, PeerFlight)> = (0..drones)
        .map(|i| {
            let start = start_of(i, drones);
            (
                start,
                PeerFlight::new(
                    params,
                    physics,
                    DroneState::at_rest(start),
                    PHYSICS_HZ,
                    substeps,
                ),
            )
        })
        .collect();
    let threads = rayon::current_num_threads().max(1);
    let chunk = drones.div_ceil(threads).max(1);
    // Start the pool before the clock.
    rayon::broadcast(|_| ());
    let t0 = Instant::now();
    fleet
        .par_chunks_mut(chunk)
        .for_each(|c| fly(c, ctrl_steps, substeps));
    let wall_s = t0.elapsed().as_secs_f64().max(1e-9);
    let final_error_m = fleet
        .iter()
        .map(|(start, f)| (f.state().pos_m - (start + RAMP_M)).norm())
        .fold(
            0.0,
            |a: f64, e| if e.is_nan() { f64::INFINITY } else { a.max(e) },
        );
    let physics_steps = ctrl_steps * u64::from(substeps);
    let sim_s = physics_steps as f64 / f64::from(PHYSICS_HZ);
    BenchReport {
        drones,
        seconds: sim_s,
        physics: match physics {
            Physics::Pyb => "pyb",
            Physics::Dyn => "dyn",
        },
        physics_hz: PHYSICS_HZ,
        ctrl_hz: CTRL_HZ,
        threads: threads.min(drones.max(1)),
        physics_steps,
        wall_s,
        drone_steps_per_s: drones as f64 * physics_steps as f64 / wall_s,
        real_time_factor: sim_s / wall_s,
        final_error_m,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_is_square_and_spaced() {
        assert_eq!(start_of(0, 10), Vector3::new(0.0, 0.0, 0.1));
        assert_eq!(start_of(5, 10), Vector3::new(0.5, 0.5, 0.1));
        assert_eq!(start_of(3, 4), Vector3::new(0.5, 0.5, 0.1));
    }

    #[test]
    fn the_manoeuvre_ends_on_target() {
        let r = run(4, 8.0, Physics::Pyb);
        assert_eq!(r.physics_steps, 8 * 240);
        assert!(r.final_error_m < 0.05, "{}", r.final_error_m);
    }
}
