//! The formation: where each follower's slot sits relative to the leader.
//! Up to six followers sit evenly on one circle of radius c (the retrieved
//! separation) around the leader, the first at 90° from the x axis, going
//! counter-clockwise (as the paper's code places them). Larger swarms fill
//! concentric rings, ring k at radius k·c holding ⌊2πk⌋ followers (6, 12,
//! 18, …), so every two neighbours stay at least c apart whatever the swarm
//! size; the outermost ring spreads its followers evenly. Slots are fixed in
//! the world frame: the formation translates with the leader, it does not
//! turn. Owns only the geometry of the slots. Pure.

use nalgebra::Vector2;
use std::f64::consts::{FRAC_PI_2, PI};

/// Followers ring `k` (1-based) holds: ⌊2πk⌋, so its chord 2kc·sin(π/n)
/// is never shorter than c.
pub fn ring_capacity(k: usize) -> usize {
    (2.0 * PI * k as f64).floor() as usize
}

/// Write the `n` slot offsets (relative to the leader) into `out`.
pub fn slot_offsets(n: usize, separation_m: f64, out: &mut Vec<Vector2<f64>>) {
    out.clear();
    let mut k = 1;
    while out.len() < n {
        let on_ring = ring_capacity(k).min(n - out.len());
        let r = k as f64 * separation_m;
        // Alternate rings are turned by half a step, so radial neighbours
        // are not lined up behind each other.
        let phase = if k % 2 == 0 { PI / on_ring as f64 } else { 0.0 };
        for j in 0..on_ring {
            let a = FRAC_PI_2 + phase + 2.0 * PI * j as f64 / on_ring as f64;
            out.push(Vector2::new(a.cos(), a.sin()) * r);
        }
        k += 1;
    }
}

/// How far the farthest slot is from the leader (m): the formation's radius.
pub fn extent_m(n: usize, separation_m: f64) -> f64 {
    if n == 0 {
        return 0.0;
    }
    let (mut k, mut placed) = (0, 0);
    while placed < n {
        k += 1;
        placed += ring_capacity(k);
    }
    k as f64 * separation_m
}

/// The smallest distance between two members of the formation (leader
/// included) when every drone sits on its slot; infinite for a lone leader.
pub fn min_spacing_m(n: usize, separation_m: f64) -> f64 {
    match n {
        0 => f64::INFINITY,
        1 => separation_m,
        2..=6 => separation_m.min(2.0 * separation_m * (PI / n as f64).sin()),
        // Ring 1 is full (chord c); outer rings' chords are ≥ c, rings c apart.
        _ => separation_m,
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
        assert_eq!(extent_m(4, 0.5), 0.5);
    }

    #[test]
    fn any_swarm_size_keeps_the_spacing() {
        for n in [1, 2, 5, 6, 7, 18, 19, 100, 1000] {
            let c = 0.4;
            let mut s = Vec::new();
            slot_offsets(n, c, &mut s);
            assert_eq!(s.len(), n);
            let mut pts = vec![Vector2::zeros()];
            pts.extend(s.iter().copied());
            let mut closest = f64::INFINITY;
            for i in 0..pts.len() {
                for j in 0..i {
                    closest = closest.min((pts[i] - pts[j]).norm());
                }
            }
            assert!(closest >= c - 1e-9, "n = {n}: closest {closest}");
            assert!(
                closest >= min_spacing_m(n, c) - 1e-9,
                "n = {n}: {closest} < {}",
                min_spacing_m(n, c)
            );
            let far = s.iter().map(|o| o.norm()).fold(0.0, f64::max);
            assert!((far - extent_m(n, c)).abs() < 1e-9, "n = {n}");
        }
        // 1000 followers fill 18 rings: a formation about 18 c across in radius.
        assert_eq!(extent_m(1000, 1.0), 18.0);
    }
}
