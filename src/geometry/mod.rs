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
