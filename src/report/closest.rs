//! Drone–drone proximity over a flight: the smallest centre distance and the
//! contact events (the crate's one contact rule, [`crate::geometry::contact`]),
//! tick by tick, without measuring all N² pairs. Pure; used by `metrics`.
//!
//! Each tick only pairs closer than a window w = max(smallest distance so
//! far, contact distance) matter: the airborne drones go into the crate's
//! one spatial index ([`Grid`], in 3-D) with cells of w, and only pairs
//! within w are measured, so a tick costs O(N) at bounded density whatever
//! the swarm's shape (lines, sheets, blocks, columns). Until a first
//! distance is known the window starts at the contact distance and doubles
//! until a pair is found (a few rounds, each O(N)).

use super::metrics::airborne;
use super::trajectory::Trajectory;
use crate::geometry::contact::{drones_touch, ContactEvents, Pair, DRONE_CONTACT_M};
use crate::geometry::Grid;
use nalgebra::Vector3;

/// The window for a smallest distance so far of `best_m` (infinite: none
/// yet): a hair wider, so rounding never drops a pair at it, and never
/// below the contact distance, which is also where the first search starts.
fn window_m(best_m: f64) -> f64 {
    let w = if best_m.is_finite() {
        best_m.max(DRONE_CONTACT_M)
    } else {
        DRONE_CONTACT_M
    };
    w * (1.0 + 1e-9)
}

/// Ticks gathered per read of the log: each drone's samples are read a
/// block at a time (consecutive in memory) instead of one sample per drone
/// per tick, which is what the pass spends most of its time on otherwise.
const TICKS_PER_READ: usize = 16;

/// The airborne drones of one tick: positions and drone indices.
#[derive(Default)]
struct Tick {
    pos_m: Vec<Vector3<f64>>,
    drone: Vec<usize>,
}

/// Contact events (pairs entering contact) and the smallest 3-D distance
/// between two airborne drones at the same tick (None if never two).
pub(super) fn drone_pass(traj: &Trajectory) -> (u32, Option<f64>) {
    let mut best_m = f64::INFINITY;
    let mut events = ContactEvents::new();
    let mut grid = Grid::<3>::new();
    let mut block: Vec<Tick> = (0..TICKS_PER_READ).map(|_| Tick::default()).collect();
    let mut touching = Vec::new();
    let ticks = traj.ticks();
    for k0 in (0..ticks).step_by(TICKS_PER_READ) {
        let k1 = (k0 + TICKS_PER_READ).min(ticks);
        for t in &mut block {
            t.pos_m.clear();
            t.drone.clear();
        }
        for (d, samples) in traj.samples.iter().enumerate() {
            let read = samples.get(k0..k1.min(samples.len())).unwrap_or(&[]);
            for (t, s) in block.iter_mut().zip(read) {
                let p = s.pos_m;
                if airborne(p) && p.iter().all(|v| v.is_finite()) {
                    t.pos_m.push(Vector3::from(p));
                    t.drone.push(d);
                }
            }
        }
        for (k, t) in (k0..k1).zip(&block) {
            let (pts, ids) = (&t.pos_m, &t.drone);
            if pts.len() >= 2 {
                let mut w = window_m(best_m);
                loop {
                    grid.rebuild(pts, w);
                    grid.for_each_pair_within(pts, w, |a, b, d| {
                        best_m = best_m.min(d);
                        if drones_touch(d) {
                            touching.push(Pair::drones(ids[a], ids[b]));
                        }
                    });
                    // With a known minimum one round finds every pair that
                    // matters; before that, widen until some pair is found
                    // (every contact is within the first round's window).
                    if best_m.is_finite() || !w.is_finite() {
                        break;
                    }
                    w *= 2.0;
                }
            }
            let z_m = |d: usize| traj.samples[d].get(k).map_or(f64::NAN, |s| s.pos_m[2]);
            events.check(touching.drain(..), z_m, |_| {});
        }
    }
    (events.drone_events(), best_m.is_finite().then_some(best_m))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::{Role, Sample};
    use proptest::prelude::*;
    use std::collections::HashSet;

    fn at(t_s: f64, p: [f64; 3]) -> Sample {
        Sample {
            t_s,
            pos_m: p,
            vel_mps: [0.0; 3],
            setpoint_m: p,
            deflection_m: 0.0,
            slot_m: None,
        }
    }

    fn dist3(a: [f64; 3], b: [f64; 3]) -> f64 {
        let (dx, dy, dz) = (a[0] - b[0], a[1] - b[1], a[2] - b[2]);
        (dx * dx + dy * dy + dz * dz).sqrt()
    }

    /// The O(N²) definition the fast pass must agree with.
    fn brute(traj: &Trajectory) -> (u32, Option<f64>) {
        let mut best = f64::INFINITY;
        let mut events = 0;
        let mut prev: HashSet<(usize, usize)> = HashSet::new();
        for k in 0..traj.ticks() {
            let mut now = HashSet::new();
            for i in 0..traj.drones() {
                for j in i + 1..traj.drones() {
                    let (Some(a), Some(b)) = (traj.samples[i].get(k), traj.samples[j].get(k))
                    else {
                        continue;
                    };
                    if !airborne(a.pos_m) || !airborne(b.pos_m) {
                        continue;
                    }
                    let d = dist3(a.pos_m, b.pos_m);
                    best = best.min(d);
                    if d < DRONE_CONTACT_M {
                        now.insert((i, j));
                    }
                }
            }
            events += now.difference(&prev).count() as u32;
            prev = now;
        }
        (events, best.is_finite().then_some(best))
    }

    fn agree(traj: &Trajectory) -> Result<(), TestCaseError> {
        let (ev, best) = drone_pass(traj);
        let (ev_b, best_b) = brute(traj);
        prop_assert_eq!(ev, ev_b);
        match (best, best_b) {
            (Some(a), Some(b)) => prop_assert!((a - b).abs() < 1e-12, "{} vs {}", a, b),
            (a, b) => prop_assert_eq!(a, b),
        }
        Ok(())
    }

    proptest! {
        #[test]
        fn agrees_with_all_pairs(
            ticks in prop::collection::vec(
                prop::collection::vec((-0.6..0.6_f64, -0.6..0.6_f64, 0.0..0.4_f64), 12),
                1..12,
            ),
            squash in 0.05..1.0_f64,
        ) {
            let mut traj = Trajectory::new(vec![Role::Follower; 12]);
            for (k, tick) in ticks.iter().enumerate() {
                for (d, (x, y, z)) in tick.iter().enumerate() {
                    traj.push(d, at(k as f64 * 0.1, [*x * squash, *y, *z]));
                }
            }
            agree(&traj)?;
        }

        #[test]
        fn agrees_on_jittered_lattices(
            jitter in prop::collection::vec((-0.1..0.1_f64, -0.1..0.1_f64), 64 * 3),
            spacing in 0.08..0.5_f64,
        ) {
            // An 8 x 8 sheet over three ticks: many drones share a cell.
            let mut traj = Trajectory::new(vec![Role::Follower; 64]);
            for (n, (jx, jy)) in jitter.iter().enumerate() {
                let (k, d) = (n / 64, n % 64);
                let p = [(d % 8) as f64 * spacing + jx, (d / 8) as f64 * spacing + jy, 1.0];
                traj.push(d, at(k as f64, p));
            }
            agree(&traj)?;
        }
    }

    #[test]
    fn a_line_of_drones_along_one_axis() {
        // All drones share x and z: the pass must bin along y, and be exact.
        let mut traj = Trajectory::new(vec![Role::Follower; 50]);
        for k in 0..3 {
            for d in 0..50 {
                let y = d as f64 * 0.2 + if d == 17 && k == 2 { 0.03 } else { 0.0 };
                traj.push(d, at(k as f64, [0.3, y, 1.0]));
            }
        }
        let (ev, best) = drone_pass(&traj);
        assert_eq!(ev, 0);
        assert!((best.unwrap() - 0.17).abs() < 1e-12);
    }

    #[test]
    fn a_column_of_drones_and_a_contact_in_it() {
        // Stacked in z (one cell in x and y): the 3-D grid still measures
        // neighbours only, and the contact at tick 1 is one event.
        let mut traj = Trajectory::new(vec![Role::Follower; 40]);
        for k in 0..3 {
            for d in 0..40 {
                let z = 0.5 + d as f64 * 0.2 - if d == 9 && k == 1 { 0.16 } else { 0.0 };
                traj.push(d, at(k as f64, [1.0, -0.5, z]));
            }
        }
        let (ev, best) = drone_pass(&traj);
        assert_eq!(ev, 1);
        assert!((best.unwrap() - 0.04).abs() < 1e-9);
        agree(&traj).unwrap();
    }
}
