//! Gate crossings measured from a flight's trajectory and its scene alone:
//! where a gate stands between the start and the goal, which drones' airborne
//! paths never crossed the segment between the posts, or crossed the gate's
//! line beside them. Pure.

use super::trajectory::Trajectory;
use crate::scene::Scene;

/// A drone is airborne above this height (m): take-off and landing paths
/// on the ground do not count as crossings.
const AIRBORNE_M: f64 = 0.2;

/// One line per drone that missed the gate (empty when every drone flew
/// through it, or when there is no gate between the start and the goal).
pub fn missed_gate(scene: &Scene, traj: &Trajectory) -> Vec<String> {
    let Some(g) = &scene.gate else {
        return Vec::new();
    };
    let (a, b) = (g.posts[0], g.posts[1]);
    let along = [b[0] - a[0], b[1] - a[1]];
    let len = along[0].hypot(along[1]);
    if len <= 0.0 {
        return Vec::new();
    }
    let n = [-along[1] / len, along[0] / len];
    let side = |p: [f64; 2]| (p[0] - a[0]) * n[0] + (p[1] - a[1]) * n[1];
    if side(scene.start) * side(scene.goal) >= 0.0 {
        return Vec::new();
    }
    let mut out = Vec::new();
    for (d, samples) in traj.samples.iter().enumerate() {
        let (mut through, mut beside) = (0, 0);
        let air: Vec<[f64; 2]> = samples
            .iter()
            .filter(|s| s.pos_m[2] > AIRBORNE_M)
            .map(|s| [s.pos_m[0], s.pos_m[1]])
            .collect();
        for w in air.windows(2) {
            let (s0, s1) = (side(w[0]), side(w[1]));
            if s0 * s1 >= 0.0 && !(s1 == 0.0 && s0 != 0.0) {
                continue;
            }
            let u = s0 / (s0 - s1);
            let x = [
                w[0][0] + (w[1][0] - w[0][0]) * u,
                w[0][1] + (w[1][1] - w[0][1]) * u,
            ];
            let t = ((x[0] - a[0]) * along[0] + (x[1] - a[1]) * along[1]) / (len * len);
            if (0.0..=1.0).contains(&t) {
                through += 1;
            } else {
                beside += 1;
            }
        }
        if through == 0 || beside > 0 {
            out.push(format!(
                "drone {d} crossed the gate line {through}× between the posts, {beside}× beside them"
            ));
        }
    }
    out
}
