//! How well the followers held their formation, from the slots the mission
//! recorded (docs/json.md `formation`, `settle_time_s`). Rules, in one place:
//! - Only the cruise counts (after the take-off, before the landing:
//!   [`Trajectory::cruise_s`]), and only follower samples with a slot.
//! - A follower's error is the horizontal distance from its slot; RMS and
//!   max over every follower and sample; the mean radius is the mean
//!   horizontal follower–leader distance at the same ticks; the final error
//!   is the largest error at the last cruise sample (as the landing begins).
//! - Settling: after the leader's last turn or stop (the last cruise sample
//!   where its velocity changed faster than [`MANOEUVRE_MPS2`]), the time
//!   until every follower is within [`SETTLED_M`] of its slot; None if that
//!   never happens before the landing.
//!
//! Pure: reads the log, no smoothing.

use super::trajectory::{Role, Trajectory};
use serde::Serialize;

/// A follower counts as settled this close to its slot (m).
pub const SETTLED_M: f64 = 0.1;
/// A change of the leader's velocity faster than this (m/s²) is a turn or a
/// stop (its cruise accelerations are up to 2.5 m/s²; a straight cruise
/// holds well below this).
pub const MANOEUVRE_MPS2: f64 = 0.5;

/// The formation figures of one flight.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FormationMetrics {
    pub rms_error_m: f64,
    pub max_error_m: f64,
    pub mean_radius_m: f64,
    pub final_error_m: f64,
}

/// The formation figures, None without followers or without a cruise.
pub fn formation(traj: &Trajectory) -> Option<FormationMetrics> {
    let [t0, t1] = traj.cruise_s?;
    let leader = traj.roles.iter().position(|r| *r == Role::Leader)?;
    let lead = &traj.samples[leader];
    let (mut sum2, mut n, mut max) = (0.0, 0_u64, 0.0_f64);
    let (mut rsum, mut rn) = (0.0, 0_u64);
    let mut final_tick: Option<usize> = None;
    for (d, samples) in traj.samples.iter().enumerate() {
        if d == leader {
            continue;
        }
        for (k, s) in samples.iter().enumerate() {
            if s.t_s < t0 || s.t_s > t1 {
                continue;
            }
            let Some(slot) = s.slot_m else { continue };
            let e = (s.pos_m[0] - slot[0]).hypot(s.pos_m[1] - slot[1]);
            if !e.is_finite() {
                continue;
            }
            sum2 += e * e;
            n += 1;
            max = max.max(e);
            if let Some(l) = lead.get(k) {
                let r = (s.pos_m[0] - l.pos_m[0]).hypot(s.pos_m[1] - l.pos_m[1]);
                if r.is_finite() {
                    rsum += r;
                    rn += 1;
                }
            }
            final_tick = Some(final_tick.map_or(k, |f| f.max(k)));
        }
    }
    if n == 0 {
        return None;
    }
    let last = final_tick?;
    let final_error_m = traj
        .samples
        .iter()
        .enumerate()
        .filter(|(d, _)| *d != leader)
        .filter_map(|(_, s)| s.get(last))
        .filter_map(|s| {
            s.slot_m
                .map(|slot| (s.pos_m[0] - slot[0]).hypot(s.pos_m[1] - slot[1]))
        })
        .filter(|e| e.is_finite())
        .fold(0.0, f64::max);
    Some(FormationMetrics {
        rms_error_m: (sum2 / n as f64).sqrt(),
        max_error_m: max,
        mean_radius_m: if rn > 0 { rsum / rn as f64 } else { 0.0 },
        final_error_m,
    })
}

/// After the leader's last turn or stop in the cruise, how long until every
/// follower was within [`SETTLED_M`] of its slot (s).
pub fn settle_time_s(traj: &Trajectory) -> Option<f64> {
    let [t0, t1] = traj.cruise_s?;
    let leader = traj.roles.iter().position(|r| *r == Role::Leader)?;
    let lead = &traj.samples[leader];
    if traj.samples.len() < 2 {
        return None;
    }
    let in_cruise = |t: f64| t >= t0 && t <= t1;
    // The last tick at which the leader manoeuvred.
    let mut last = None;
    for k in 1..lead.len() {
        let (a, b) = (&lead[k - 1], &lead[k]);
        if !in_cruise(b.t_s) || b.t_s <= a.t_s {
            continue;
        }
        let dv = (b.vel_mps[0] - a.vel_mps[0]).hypot(b.vel_mps[1] - a.vel_mps[1]);
        if dv / (b.t_s - a.t_s) > MANOEUVRE_MPS2 {
            last = Some(k);
        }
    }
    let from = last?;
    let t_from = lead[from].t_s;
    (from..lead.len())
        .take_while(|&k| in_cruise(lead[k].t_s))
        .find(|&k| {
            traj.samples
                .iter()
                .enumerate()
                .filter(|(d, _)| *d != leader)
                .all(|(_, s)| {
                    s.get(k)
                        .and_then(|s| {
                            s.slot_m
                                .map(|slot| (s.pos_m[0] - slot[0]).hypot(s.pos_m[1] - slot[1]))
                        })
                        .is_some_and(|e| e < SETTLED_M)
                })
        })
        .map(|k| lead[k].t_s - t_from)
}

#[cfg(test)]
mod tests {
    use super::super::trajectory::Sample;
    use super::*;

    fn sample(t: f64, x: f64, vx: f64, slot: Option<[f64; 2]>) -> Sample {
        Sample {
            t_s: t,
            pos_m: [x, 0.0, 1.0],
            vel_mps: [vx, 0.0, 0.0],
            setpoint_m: [x, 0.0, 1.0],
            deflection_m: 0.0,
            slot_m: slot,
        }
    }

    #[test]
    fn errors_radius_and_settling_from_the_slots() {
        // The leader cruises at 1 m/s, stops at t = 1 s; the follower, 0.55 m
        // behind, has its slot 0.4 m behind the leader and closes the gap
        // 0.07 m per tick after the stop.
        let mut t = Trajectory::new(vec![Role::Leader, Role::Follower]);
        for k in 0..20 {
            let ts = k as f64 * 0.1;
            let (lx, lv) = if k < 10 { (ts, 1.0) } else { (1.0, 0.0) };
            let gap = if k < 10 {
                0.55
            } else {
                (0.55 - 0.07 * (k - 10) as f64).max(0.4)
            };
            t.push(0, sample(ts, lx, lv, None));
            t.push(1, sample(ts, lx - gap, lv, Some([lx - 0.4, 0.0])));
        }
        assert_eq!(formation(&t), None, "no cruise recorded: no figures");
        t.cruise_s = Some([0.0, 1.9]);
        let f = formation(&t).unwrap();
        assert!((f.max_error_m - 0.15).abs() < 1e-9);
        assert!(f.final_error_m.abs() < 1e-9);
        assert!(f.mean_radius_m > 0.4 && f.mean_radius_m < 0.55);
        assert!(f.rms_error_m > 0.05 && f.rms_error_m < 0.15);
        // Stopped at t = 1.0 (the manoeuvre), within 0.1 m from t = 1.1 on.
        let s = settle_time_s(&t).unwrap();
        assert!((s - 0.1).abs() < 1e-9, "{s}");
        // A cruise that ends before the followers settle: none.
        t.cruise_s = Some([0.0, 1.0]);
        assert_eq!(settle_time_s(&t), None);
    }
}
