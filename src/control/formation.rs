//! The formation: follower slots evenly spaced on a circle of radius
//! `separation` around the leader, the first at 90° from the x axis, going
//! counter-clockwise (as the paper's code places them). Slots are fixed in
//! the world frame: the formation translates with the leader, it does not
//! turn. Owns only the geometry of the slots. Pure.

use nalgebra::Vector2;
use std::f64::consts::{FRAC_PI_2, PI};

/// Write the `n` slot offsets (relative to the leader) into `out`.
pub fn slot_offsets(n: usize, separation_m: f64, out: &mut Vec<Vector2<f64>>) {
    out.clear();
    for i in 0..n {
        let a = FRAC_PI_2 + 2.0 * PI * i as f64 / n as f64;
        out.push(Vector2::new(a.cos(), a.sin()) * separation_m);
    }
}

/// The smallest distance between two members of the formation (leader
/// included) when every drone sits on its slot; infinite for a lone leader.
pub fn min_spacing_m(n: usize, separation_m: f64) -> f64 {
    match n {
        0 => f64::INFINITY,
        1 => separation_m,
        _ => separation_m.min(2.0 * separation_m * (PI / n as f64).sin()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slots_start_at_ninety_degrees_and_are_even() {
        let mut s = Vec::new();
        slot_offsets(4, 0.5, &mut s);
        assert_eq!(s.len(), 4);
        assert!((s[0] - Vector2::new(0.0, 0.5)).norm() < 1e-12);
        assert!((s[1] - Vector2::new(-0.5, 0.0)).norm() < 1e-12);
        for w in s.windows(2) {
            assert!(((w[0] - w[1]).norm() - 0.5 * 2f64.sqrt()).abs() < 1e-12);
        }
        assert!((min_spacing_m(4, 0.5) - 0.5).abs() < 1e-12);
        assert!((min_spacing_m(8, 0.5) - 2.0 * 0.5 * (PI / 8.0).sin()).abs() < 1e-12);
    }
}
