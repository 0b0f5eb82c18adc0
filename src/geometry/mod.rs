//! Where things are and when they touch, shared by the controller, the
//! simulator and the report: the crate's one spatial index ([`Grid`]) and
//! its one contact rule ([`contact`]: what touching is, and how touching
//! becomes counted contact events).
//!
//! It lives here, beside and not inside `control`, `sim` or `report`,
//! because all three (and `mission`'s setpoint guard) use it and none of
//! them owns it: the simulator and the report must not depend on the
//! controller to find neighbours, and the report must count contacts
//! exactly as the simulator does. Pure: no I/O, no clock, no allocation
//! once the buffers have grown. It must not know what the points are
//! (drones, obstacles, setpoints) or what a contact means for a mission.

pub mod contact;
pub mod grid;

pub use contact::{ContactEvents, Pair};
pub use grid::Grid;

use nalgebra::Vector2;

/// Where along the segment a–b (0 at a, 1 at b) the point nearest to `p`
/// lies; 0 for a segment of no length.
pub fn segment_fraction(p: Vector2<f64>, a: Vector2<f64>, b: Vector2<f64>) -> f64 {
    let ab = b - a;
    ((p - a).dot(&ab) / ab.norm_squared().max(1e-12)).clamp(0.0, 1.0)
}

/// Distance from `p` to the segment a–b.
pub fn segment_distance(p: Vector2<f64>, a: Vector2<f64>, b: Vector2<f64>) -> f64 {
    (a + (b - a) * segment_fraction(p, a, b) - p).norm()
}
