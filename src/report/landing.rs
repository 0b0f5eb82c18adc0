//! Where the followers touched down against their formation slots, from a
//! flight's trajectory and its scene alone. The slot is the offset from the
//! leader the mission recorded (slot − leader) at the last sample that has
//! slots for every follower, laid from where the leader touched down: the
//! hold before the landing stops each drone one onboard-integral pull short
//! of its reference and the landing carries it there (`control::swarm::
//! hold`), so the whole swarm moves on by that pull after the last slot was
//! recorded (0.13–0.16 m where a fast leader braked at its goal), and a slot
//! taken from the leader before that move was missed by a follower that
//! landed in formation. A slot counts only where it is clear at touchdown —
//! inside the geofence and clear of every obstacle's surface (gate posts as
//! stands) by [`PERSON_CLEAR_M`] for a person or the hard margin for a
//! stand. Slots that were not clear are counted apart: no follower can land
//! on them. Pure. Used by `db build`'s objective; `tests/mission_random.rs`
//! measures the same on its own, so that the test does not rest on this
//! code.

use super::trajectory::Trajectory;
use crate::control::ControlConfig;
use crate::params::ObstacleKind;
use crate::scene::Scene;

/// A landing slot this close to a person's body is not clear (m): the
/// closest a drone may come to a person (the tuning's and the tests' bound).
pub const PERSON_CLEAR_M: f64 = 0.3;

/// A follower lands on its slot when it touches down this close to it (m).
pub const LANDING_SLOT_M: f64 = 0.15;

/// The landing against the slots: the furthest follower's distance from its
/// clear slot where it touched down (m; 0 with no clear slot) and how many
/// slots were not clear.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Landing {
    pub off_clear_slot_m: f64,
    pub blocked_slots: usize,
}

pub fn landing(scene: &Scene, traj: &Trajectory) -> Landing {
    let cfg = ControlConfig::default();
    let samples = &traj.samples;
    let Some(k) = samples
        .iter()
        .skip(1)
        .filter_map(|d| d.iter().rposition(|s| s.slot_m.is_some()))
        .min()
    else {
        return Landing::default();
    };
    // The leader when the slots were last recorded, and where (and when)
    // it touched down.
    let Some((lead_k, lead_down)) = samples.first().and_then(|d| Some((d.get(k)?, d.last()?)))
    else {
        return Landing::default();
    };
    let t = lead_down.t_s;
    let moved = [
        lead_down.pos_m[0] - lead_k.pos_m[0],
        lead_down.pos_m[1] - lead_k.pos_m[1],
    ];
    let m = cfg.geofence_margin_m;
    let a = &scene.arena;
    let inside =
        |p: [f64; 2]| (0..2).all(|i| p[i] >= a.min[i] + m - 1e-9 && p[i] <= a.max[i] - m + 1e-9);
    let need = |kind: ObstacleKind| match kind {
        ObstacleKind::Soft => PERSON_CLEAR_M,
        ObstacleKind::Hard => cfg.margin_hard_m,
    };
    let mut bodies: Vec<([f64; 2], f64, ObstacleKind)> = (0..scene.obstacles.len())
        .map(|i| {
            let p = scene.obstacle_at(i, t);
            (
                [p.x, p.y],
                scene.obstacles[i].radius,
                scene.obstacles[i].kind,
            )
        })
        .collect();
    if let Some(g) = &scene.gate {
        bodies.extend(
            g.posts
                .iter()
                .map(|p| (*p, g.post_radius, ObstacleKind::Hard)),
        );
    }
    let clear = |p: [f64; 2]| {
        bodies
            .iter()
            .all(|(c, r, kind)| (p[0] - c[0]).hypot(p[1] - c[1]) - r >= need(*kind))
    };
    let mut out = Landing::default();
    for d in samples.iter().skip(1) {
        let Some(slot) = d.get(k).and_then(|s| s.slot_m) else {
            continue;
        };
        let slot = [slot[0] + moved[0], slot[1] + moved[1]];
        // Where it touched down: its last sample.
        let Some(s) = d.last() else { continue };
        if inside(slot) && clear(slot) {
            let off = (s.pos_m[0] - slot[0]).hypot(s.pos_m[1] - slot[1]);
            out.off_clear_slot_m = out.off_clear_slot_m.max(off);
        } else {
            out.blocked_slots += 1;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::super::trajectory::{Role, Sample};
    use super::*;

    fn sample(t: f64, p: [f64; 2], slot: Option<[f64; 2]>) -> Sample {
        Sample {
            t_s: t,
            pos_m: [p[0], p[1], 0.0],
            vel_mps: [0.0; 3],
            setpoint_m: [p[0], p[1], 0.0],
            deflection_m: 0.0,
            slot_m: slot,
        }
    }

    #[test]
    fn only_clear_slots_count_and_the_last_slots_are_the_ones_landed_on() {
        let scene = Scene::from_json_str(
            r#"{"version": 1, "name": "t", "arena": {"min": [-2, -2], "max": [2, 2], "ceiling": 2.5},
                "altitude": 1.0, "start": [-1.5, 0], "goal": [1.0, 0],
                "swarm": {"followers": 3},
                "obstacles": [{"kind": "soft", "label": "human", "pos": [1.0, 1.0], "radius": 0.25}]}"#,
            "test",
        )
        .unwrap();
        let mut t = Trajectory::new(vec![
            Role::Leader,
            Role::Follower,
            Role::Follower,
            Role::Follower,
        ]);
        // Slots recorded until t = 1 s; the followers land after that.
        let slots = [[1.0, -0.5], [1.0, 0.8], [2.5, 0.0]];
        let landed = [[1.1, -0.5], [1.0, 0.5], [1.9, 0.0]];
        for k in 0..4 {
            let ts = k as f64 * 0.5;
            t.push(0, sample(ts, [1.0, 0.0], None));
            for f in 0..3 {
                let slot = (ts <= 1.0).then_some(slots[f]);
                let at = if ts <= 1.0 { slots[f] } else { landed[f] };
                t.push(f + 1, sample(ts, at, slot));
            }
        }
        // The second slot is 0.05 m from the person's body and the third
        // outside the fence: only the first counts, missed by 0.1 m.
        let l = landing(&scene, &t);
        assert_eq!(l.blocked_slots, 2);
        assert!((l.off_clear_slot_m - 0.1).abs() < 1e-9, "{l:?}");
    }

    #[test]
    fn the_slot_moves_with_the_leader_that_touched_down_further_on() {
        let scene = Scene::from_json_str(
            r#"{"version": 1, "name": "t", "arena": {"min": [-2, -2], "max": [2, 2], "ceiling": 2.5},
                "altitude": 1.0, "start": [-1.5, 0], "goal": [1.0, 0],
                "swarm": {"followers": 2}, "obstacles": []}"#,
            "test",
        )
        .unwrap();
        let mut t = Trajectory::new(vec![Role::Leader, Role::Follower, Role::Follower]);
        // The slots recorded until t = 1 s with the leader at x = 0.8; the
        // leader then touches down 0.15 m further on, follower 1 with it
        // (in formation), follower 2 0.05 m beyond its slot laid from there
        // (0.2 m beyond the slot as recorded).
        let slots = [[0.8, 0.5], [0.8, -0.5]];
        for k in 0..4 {
            let ts = k as f64 * 0.5;
            let on = if ts <= 1.0 { 0.0 } else { 0.15 };
            t.push(0, sample(ts, [0.8 + on, 0.0], None));
            let slot = |f: usize| (ts <= 1.0).then_some(slots[f]);
            t.push(1, sample(ts, [0.8 + on, 0.5], slot(0)));
            t.push(2, sample(ts, [0.8 + on * 4.0 / 3.0, -0.5], slot(1)));
        }
        let l = landing(&scene, &t);
        assert_eq!(l.blocked_slots, 0);
        assert!((l.off_clear_slot_m - 0.05).abs() < 1e-9, "{l:?}");
    }
}
