//! The crate's one contact rule, used by the simulator (every physics step,
//! `fleet::SimFleet`) and by the flight report (every recorded tick,
//! `report::metrics`), so both count the same collisions (docs/json.md):
//!
//! - A drone is its centre point. Obstacles and gate posts are vertical
//!   cylinders: a drone's *clearance* is the horizontal distance from its
//!   centre to the cylinder's axis minus the radius, and it touches the
//!   cylinder when the clearance is negative ([`cylinder_clearance_m`],
//!   [`touches_cylinder`]).
//! - Two drones touch when their centres (3-D) are closer than
//!   [`DRONE_CONTACT_M`] ([`drones_touch`]).
//! - Only *airborne* drones (z > [`AIRBORNE_MIN_Z_M`]) touch anything: a
//!   pair with a drone on the ground does not count ([`airborne`]).
//! - A collision is a contact *event*: a pair counted once, at the check
//!   where it begins touching; a contact lasting many checks is one event,
//!   separating and touching again is a second ([`ContactEvents`]).
//!
//! Finding the candidate pairs is the callers' job (with
//! [`Grid`](super::Grid)); what a contact means for a mission (stopping the
//! drone, failing the flight) is theirs too.

use nalgebra::Vector2;
use std::collections::HashSet;

/// Two drones whose centres are closer than this (m) have collided
/// (docs/json.md). A Crazyflie 2.x is 92 mm from motor to motor, so two
/// centres this close mean overlapping frames or propellers.
pub const DRONE_CONTACT_M: f64 = 0.1;

/// A drone whose centre is at or below this height (m) is on the ground and
/// touches nothing: the simulator's floor is z = 0 and a real Crazyflie's
/// centre rests a few centimetres up (plus tracking noise), while every
/// flight height is well above 5 cm. So drones standing on their start pads
/// before take-off, after landing, or fallen after a crash are not contacts.
pub const AIRBORNE_MIN_Z_M: f64 = 0.05;

/// Whether a drone at height `z_m` counts as flying.
pub fn airborne(z_m: f64) -> bool {
    z_m > AIRBORNE_MIN_Z_M
}

/// Clearance (m) of a drone centred at `drone_xy` from a vertical cylinder
/// (an obstacle or a gate post) on `axis_xy` of radius `radius_m`: the
/// horizontal centre distance minus the radius, negative inside.
pub fn cylinder_clearance_m(drone_xy: Vector2<f64>, axis_xy: Vector2<f64>, radius_m: f64) -> f64 {
    (drone_xy - axis_xy).norm() - radius_m
}

/// Whether a drone with this clearance from an obstacle or gate post
/// touches it.
pub fn touches_cylinder(clearance_m: f64) -> bool {
    clearance_m < 0.0
}

/// Whether two drones whose centres are `distance_m` apart touch.
pub fn drones_touch(distance_m: f64) -> bool {
    distance_m < DRONE_CONTACT_M
}

/// What touches what: the key a contact event is counted under.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Pair {
    /// Drone `drone` touches obstacle `obstacle` (its index in the scene).
    Obstacle { drone: usize, obstacle: usize },
    /// Drone `drone` touches gate post `post` (0 or 1).
    GatePost { drone: usize, post: usize },
    /// Drones `a` < `b` touch.
    Drones { a: usize, b: usize },
}

impl Pair {
    /// Drones `a` and `b` (in either order).
    pub fn drones(a: usize, b: usize) -> Self {
        Pair::Drones {
            a: a.min(b),
            b: a.max(b),
        }
    }

    /// The drones involved (one or two).
    pub fn drones_involved(&self) -> impl Iterator<Item = usize> {
        let (a, b) = match *self {
            Pair::Obstacle { drone, .. } | Pair::GatePost { drone, .. } => (drone, None),
            Pair::Drones { a, b } => (a, Some(b)),
        };
        std::iter::once(a).chain(b)
    }
}

/// Counts contact events over a sequence of checks (physics steps or
/// recorded ticks): remembers the pairs touching at the last check, so each
/// contact is counted once, when it begins. Allocation-free once warm.
#[derive(Debug, Clone, Default)]
pub struct ContactEvents {
    touching: HashSet<Pair>,
    touching_now: HashSet<Pair>,
    obstacle: u32,
    drone: u32,
}

impl ContactEvents {
    pub fn new() -> Self {
        Self::default()
    }

    /// One check: `touching` are the pairs geometrically in contact now
    /// (each at most once) and `z_m(d)` is drone `d`'s height. Pairs with a
    /// drone on the ground are dropped; `began(pair)` is called for each
    /// remaining pair that was not touching at the previous check (an event,
    /// counted), in the order given. Returns how many began.
    pub fn check(
        &mut self,
        touching: impl IntoIterator<Item = Pair>,
        z_m: impl Fn(usize) -> f64,
        mut began: impl FnMut(Pair),
    ) -> u32 {
        self.touching_now.clear();
        let mut n = 0_u32;
        for pair in touching {
            if !pair.drones_involved().all(|d| airborne(z_m(d))) {
                continue;
            }
            if self.touching_now.insert(pair) && !self.touching.contains(&pair) {
                n = n.saturating_add(1);
                match pair {
                    Pair::Drones { .. } => self.drone = self.drone.saturating_add(1),
                    _ => self.obstacle = self.obstacle.saturating_add(1),
                }
                began(pair);
            }
        }
        std::mem::swap(&mut self.touching, &mut self.touching_now);
        n
    }

    /// Drone–obstacle and drone–gate-post events so far.
    pub fn obstacle_events(&self) -> u32 {
        self.obstacle
    }

    /// Drone–drone events so far.
    pub fn drone_events(&self) -> u32 {
        self.drone
    }

    /// All events so far.
    pub fn events(&self) -> u32 {
        self.obstacle.saturating_add(self.drone)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rule_at_its_boundaries() {
        assert!(!airborne(AIRBORNE_MIN_Z_M));
        assert!(airborne(AIRBORNE_MIN_Z_M + 1e-9));
        assert!(!airborne(f64::NAN));
        assert!(!drones_touch(DRONE_CONTACT_M));
        assert!(drones_touch(DRONE_CONTACT_M - 1e-9));
        assert!(!drones_touch(f64::NAN));
        let c = cylinder_clearance_m(Vector2::new(0.3, 0.4), Vector2::zeros(), 0.5);
        assert!(!touches_cylinder(c), "on the surface is not inside");
        let c = cylinder_clearance_m(Vector2::new(0.3, 0.39), Vector2::zeros(), 0.5);
        assert!(touches_cylinder(c));
        assert!(!touches_cylinder(f64::NAN));
    }

    #[test]
    fn a_contact_is_counted_once_when_it_begins() {
        let mut ev = ContactEvents::new();
        let up = |_: usize| 1.0;
        let hit = Pair::Obstacle {
            drone: 0,
            obstacle: 2,
        };
        let mut began = Vec::new();
        assert_eq!(ev.check([hit], up, |p| began.push(p)), 1);
        assert_eq!(ev.check([hit, hit], up, |p| began.push(p)), 0);
        assert_eq!(ev.check([], up, |p| began.push(p)), 0);
        assert_eq!(
            ev.check([hit, Pair::drones(3, 1)], up, |p| began.push(p)),
            2
        );
        assert_eq!(
            began,
            vec![hit, hit, Pair::Drones { a: 1, b: 3 }],
            "left and touched again is a second event"
        );
        assert_eq!(
            (ev.obstacle_events(), ev.drone_events(), ev.events()),
            (2, 1, 3)
        );
    }

    #[test]
    fn only_airborne_drones_touch() {
        let mut ev = ContactEvents::new();
        let z = |d: usize| if d == 0 { 0.0 } else { 1.0 };
        let pairs = [
            Pair::drones(0, 1),
            Pair::GatePost { drone: 0, post: 1 },
            Pair::drones(1, 2),
        ];
        assert_eq!(ev.check(pairs, z, |_| {}), 1);
        // Drone 0 takes off while still in contact: that contact begins now.
        assert_eq!(ev.check(pairs, |_| 1.0, |_| {}), 2);
        assert_eq!(ev.events(), 3);
    }
}
