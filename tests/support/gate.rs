//! Gate crossings of a flight (shared by the mission tests): the library's
//! measure from the trajectory and the scene alone.

use impedancegpt::flight::Flight;
use impedancegpt::scene::Scene;

/// The drones that missed the gate (see `report::missed_gate`).
pub fn missed_gate(scene: &Scene, f: &Flight) -> Vec<String> {
    impedancegpt::report::missed_gate(scene, &f.outcome.trajectory)
}
