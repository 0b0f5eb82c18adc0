//! The controller's spatial index is the crate's one grid,
//! [`crate::geometry::Grid`] (in the plane, `Grid<2>`, the default); it moved
//! there because the simulator and the report use it too. This re-export
//! keeps the controller's `control::grid::Grid` paths (`swarm`,
//! `mission::guard`) working; new code should name `crate::geometry::Grid`.

pub use crate::geometry::grid::Grid;
