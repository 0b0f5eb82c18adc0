//! Drone–drone proximity over a flight: the smallest centre distance and the
//! contact events (centres closer than [`DRONE_CONTACT_M`]), tick by tick,
//! without measuring all N² pairs. Pure; used by `metrics`.
//!
//! Each tick only pairs closer than a window w = max(smallest distance so
//! far, contact distance) matter. Drones are binned in strips of width w
//! along the axis of widest spread and sorted by the second-widest axis
//! inside a strip; a drone is then measured only against drones in its own
//! and the next strip that are within w along that second axis. Swarms in
//! lines, sheets or blocks all stay near N log N per tick. Until a first
//! distance is known (w is infinite) a one-axis sort-and-sweep is used.

use super::metrics::{airborne, DRONE_CONTACT_M};
use super::trajectory::Trajectory;
use std::collections::HashSet;

type Point = ([f64; 3], u32);

/// The running minimum and this tick's contacts.
struct Closest {
    best_m: f64,
    best2: f64,
    contacts: HashSet<(u32, u32)>,
}

impl Closest {
    fn window_m(&self) -> f64 {
        // A hair wider than the minimum, so rounding never drops a pair at it.
        self.best_m.max(DRONE_CONTACT_M) * (1.0 + 1e-9)
    }

    /// Measure one pair; `w` prunes on the axes not yet compared.
    fn consider(&mut self, (p, i): Point, (q, j): Point, w: f64) {
        let (dx, dy, dz) = (q[0] - p[0], q[1] - p[1], q[2] - p[2]);
        if dx.abs() >= w || dy.abs() >= w || dz.abs() >= w {
            return;
        }
        let d2 = dx * dx + dy * dy + dz * dz;
        if d2 < self.best2 {
            self.best2 = d2;
            self.best_m = d2.sqrt();
        }
        if d2 < DRONE_CONTACT_M * DRONE_CONTACT_M {
            self.contacts.insert((i.min(j), i.max(j)));
        }
    }
}

/// Contact events (pairs entering contact) and the smallest 3-D distance
/// between two airborne drones at the same tick (None if never two).
pub(super) fn drone_pass(traj: &Trajectory) -> (u32, Option<f64>) {
    let mut c = Closest {
        best_m: f64::INFINITY,
        best2: f64::INFINITY,
        contacts: HashSet::new(),
    };
    let mut prev: HashSet<(u32, u32)> = HashSet::new();
    let mut events = 0_u32;
    let mut pts: Vec<Point> = Vec::with_capacity(traj.drones());
    let mut keyed: Vec<(i64, Point)> = Vec::with_capacity(traj.drones());
    for k in 0..traj.ticks() {
        pts.clear();
        for (d, samples) in traj.samples.iter().enumerate() {
            if let Some(s) = samples.get(k) {
                let p = s.pos_m;
                if airborne(p) && p.iter().all(|v| v.is_finite()) {
                    pts.push((p, d as u32));
                }
            }
        }
        c.contacts.clear();
        if pts.len() >= 2 {
            if c.best_m.is_finite() {
                strips(&pts, &mut keyed, &mut c);
            } else {
                sweep(&mut pts, &mut c);
            }
        }
        let fresh = c.contacts.iter().filter(|p| !prev.contains(p)).count();
        events = events.saturating_add(u32::try_from(fresh).unwrap_or(u32::MAX));
        std::mem::swap(&mut prev, &mut c.contacts);
    }
    (events, c.best_m.is_finite().then_some(c.best_m))
}

/// Axes ordered by the spread of the points along them, widest first.
fn axes_by_spread(pts: &[Point]) -> [usize; 3] {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for (p, _) in pts {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let mut axes = [0, 1, 2];
    axes.sort_by(|&a, &b| (hi[b] - lo[b]).total_cmp(&(hi[a] - lo[a])));
    axes
}

/// One-axis sort-and-sweep with a shrinking window (first tick only).
fn sweep(pts: &mut [Point], c: &mut Closest) {
    let a = axes_by_spread(pts)[0];
    pts.sort_unstable_by(|p, q| p.0[a].total_cmp(&q.0[a]));
    for i in 0..pts.len() {
        for j in i + 1..pts.len() {
            let w = c.window_m();
            if pts[j].0[a] - pts[i].0[a] >= w {
                break;
            }
            c.consider(pts[i], pts[j], w);
        }
    }
}

/// Strips of width w along the widest axis, sorted along the second.
fn strips(pts: &[Point], keyed: &mut Vec<(i64, Point)>, c: &mut Closest) {
    let w = c.window_m();
    let [a, b, _] = axes_by_spread(pts);
    let lo = pts.iter().map(|p| p.0[a]).fold(f64::INFINITY, f64::min);
    keyed.clear();
    // Positions are finite and w > 0; `as` saturates on absurd ratios.
    keyed.extend(pts.iter().map(|p| (((p.0[a] - lo) / w).floor() as i64, *p)));
    keyed.sort_unstable_by(|p, q| p.0.cmp(&q.0).then(p.1 .0[b].total_cmp(&q.1 .0[b])));
    let mut start = 0;
    while start < keyed.len() {
        let strip = keyed[start].0;
        let end = start + keyed[start..].partition_point(|p| p.0 == strip);
        let next_end = end + keyed[end..].partition_point(|p| p.0 == strip + 1);
        let mut from = end;
        for i in start..end {
            let pi = keyed[i].1;
            for &(_, pj) in &keyed[i + 1..end] {
                if pj.0[b] - pi.0[b] >= w {
                    break;
                }
                c.consider(pi, pj, w);
            }
            while from < next_end && keyed[from].1 .0[b] <= pi.0[b] - w {
                from += 1;
            }
            for &(_, pj) in &keyed[from..next_end] {
                if pj.0[b] - pi.0[b] >= w {
                    break;
                }
                c.consider(pi, pj, w);
            }
        }
        start = end;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::{Role, Sample};
    use proptest::prelude::*;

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
            // An 8 x 8 sheet over three ticks: many drones share a strip.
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
}
