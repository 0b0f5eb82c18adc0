//! One mission flown in the simulator, start to finish: the mission state
//! machine and the synchronous runner against a SimFleet, then the metrics.
//! What `simulate`, `demo`, `batch`, the database build and the tests share.
//! Pure computation: no files, no clock (a seed jitters the start positions).

use crate::control::ControlConfig;
use crate::fleet::sim::SimFleet;
use crate::mission::{self, Mission, MissionConfig, MissionError};
use crate::params::ImpedanceParams;
use crate::report::{self, Metrics};
use crate::scene::Scene;
use crate::sim::SimConfig;
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};

/// Everything a simulated flight can be tuned with.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FlightConfig {
    pub mission: MissionConfig,
    pub control: ControlConfig,
    pub sim: SimConfig,
    /// 0: drones start exactly on their slots; otherwise each start is
    /// jittered by up to 2 cm, reproducibly for the seed.
    pub seed: u64,
}

/// The result of one simulated flight.
#[derive(Debug)]
pub struct Flight {
    pub outcome: mission::RunOutcome,
    pub metrics: Metrics,
    /// Why the flight failed (None: goal reached, no collision).
    pub failure: Option<String>,
}

impl Flight {
    pub fn succeeded(&self) -> bool {
        self.failure.is_none()
    }
}

/// Where the simulated drones stand before take-off: the mission's start
/// positions, each jittered by up to `START_JITTER_M` (2 cm) in x and y for
/// a non-zero `seed`.
pub fn jittered_starts(m: &Mission, seed: u64) -> Vec<Vector3<f64>> {
    use crate::control::config::tuning::START_JITTER_M;
    let mut starts: Vec<Vector3<f64>> = m.start_positions().to_vec();
    if seed != 0 {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        for s in &mut starts {
            s.x += rng.random_range(-START_JITTER_M..START_JITTER_M);
            s.y += rng.random_range(-START_JITTER_M..START_JITTER_M);
        }
    }
    starts
}

/// Why a simulated flight failed (None: goal reached, no collision).
pub fn failure(
    fleet: &SimFleet,
    metrics: &Metrics,
    outcome: &mission::RunOutcome,
    fleet_error: Option<&str>,
) -> Option<String> {
    if let Some(e) = fleet_error {
        Some(format!("the simulation failed: {e}"))
    } else if let Some(c) = fleet.first_collision() {
        Some(match &outcome.abort {
            Some(a) => format!("collision: {c} (the mission had ended: {a})"),
            None => format!("collision: {c}"),
        })
    } else if metrics.collisions > 0 {
        Some(format!("{} collisions", metrics.collisions))
    } else if let Some(a) = &outcome.abort {
        Some(if a.stopped_motors() {
            format!("stopped: {a}")
        } else {
            format!("aborted and landed: {a}")
        })
    } else if outcome.reached_goal_at_s.is_none() {
        Some("the goal was not reached".to_string())
    } else {
        None
    }
}

/// Fly `scene` with `params` in the simulator.
pub fn fly(
    scene: &Scene,
    params: ImpedanceParams,
    cfg: &FlightConfig,
) -> Result<Flight, MissionError> {
    let mut m = Mission::new(scene, params, cfg.mission, cfg.control, SimFleet::ONBOARD)?;
    let starts = jittered_starts(&m, cfg.seed);
    let mut fleet = SimFleet::new(scene, &starts, cfg.sim);
    let (outcome, fleet_error) = match mission::run_sync(&mut m, &mut fleet) {
        Ok(o) => (o, None),
        Err((e, o)) => (*o, Some(e.to_string())),
    };
    let mut metrics = report::metrics(scene, &outcome.trajectory, outcome.reached_goal_at_s);
    // The simulator checks contacts at every physics step, finer than the
    // recorded trajectory: its count is the one reported.
    metrics.collisions = metrics.collisions.max(fleet.collisions());
    let failure = failure(&fleet, &metrics, &outcome, fleet_error.as_deref());
    Ok(Flight {
        outcome,
        metrics,
        failure,
    })
}
