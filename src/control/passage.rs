//! Narrow passages: where two still obstacles stand closer than their drone
//! margins (and the planner's slack) allow a drone to pass, yet far enough
//! apart that a drone between them keeps the safety clearance from both, the
//! margins kept from each shrink to share the gap, never below the clearance
//! the safety stage enforces. Without this a gap that is legal to fly (two
//! people 0.8 m apart in front of a gate: 0.34 m from each, 0.13 m to spare)
//! is sealed for the planner, the APF and the followers' detours alike, and
//! the swarm goes round the gate instead of through it. Owns the rule; pure
//! (views in, each view's `room_m` out).

use super::config::tuning::{PASSAGE_WIDTH_M, PLAN_SLACK_TIGHT_M, STILL_MPS};
use super::config::ControlConfig;
use super::ObstacleView;

/// Set each view's `room_m`: the most its keep-out may reach beyond its
/// radius without closing a passage to a still neighbour. A pair is a
/// passage when the gap between their bodies is less than both margins, the
/// tight planner's slack and `PASSAGE_WIDTH_M` (so it would be sealed or
/// nearly so), but at least both clearances and `PASSAGE_WIDTH_M` (so a
/// drone may legally pass). The gap is shared in proportion to the two
/// margins, less half the passage width each. Moving obstacles open no
/// passage: a gap that is closing is not one to plan through.
pub fn mark(cfg: &ControlConfig, views: &mut [ObstacleView]) {
    for v in views.iter_mut() {
        v.room_m = f64::INFINITY;
    }
    let n = views.len();
    for i in 0..n {
        let a = views[i];
        if a.vel_mps.norm() > STILL_MPS {
            continue;
        }
        for j in i + 1..n {
            let b = views[j];
            if b.vel_mps.norm() > STILL_MPS {
                continue;
            }
            let gap = (a.pos_m - b.pos_m).norm() - a.radius_m - b.radius_m;
            let (ma, mb) = (cfg.margin_m(a.kind), cfg.margin_m(b.kind));
            let open = ma + mb + 2.0 * PLAN_SLACK_TIGHT_M + PASSAGE_WIDTH_M;
            if gap.is_nan() || gap >= open {
                continue;
            }
            let room_a = gap * ma / (ma + mb) - 0.5 * PASSAGE_WIDTH_M;
            let room_b = gap * mb / (ma + mb) - 0.5 * PASSAGE_WIDTH_M;
            if room_a < cfg.clearance_m(a.kind) || room_b < cfg.clearance_m(b.kind) {
                continue; // too narrow to fly legally: stays sealed
            }
            views[i].room_m = views[i].room_m.min(room_a);
            views[j].room_m = views[j].room_m.min(room_b);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::ObstacleKind;
    use nalgebra::Vector2;

    fn person(x: f64, y: f64) -> ObstacleView {
        ObstacleView::new(
            Vector2::new(x, y),
            Vector2::zeros(),
            0.25,
            ObstacleKind::Soft,
        )
    }

    #[test]
    fn a_legal_gap_between_two_people_is_opened_and_shared() {
        let cfg = ControlConfig::default();
        // 0.8 m between the bodies: sealed by 0.40 m margins + slack, legal
        // at 0.34 m clearance each.
        let mut v = [person(0.0, 0.0), person(1.3, 0.0)];
        mark(&cfg, &mut v);
        let room = 0.4 - 0.5 * PASSAGE_WIDTH_M;
        for o in &v {
            assert!((o.room_m - room).abs() < 1e-12, "{}", o.room_m);
            assert!(cfg.keep_out_m(o, PLAN_SLACK_TIGHT_M) <= room + 1e-12);
            assert!(cfg.keep_out_m(o, 0.0) >= cfg.clearance_soft_m);
        }
        // Both keep-outs together leave the passage's width free.
        let free = 0.8 - 2.0 * cfg.keep_out_m(&v[0], PLAN_SLACK_TIGHT_M);
        assert!((free - PASSAGE_WIDTH_M).abs() < 1e-12);
    }

    #[test]
    fn wide_gaps_illegal_gaps_and_moving_people_are_left_alone() {
        let cfg = ControlConfig::default();
        let mut wide = [person(0.0, 0.0), person(2.0, 0.0)];
        mark(&cfg, &mut wide);
        assert!(wide.iter().all(|o| o.room_m.is_infinite()));
        // 0.6 m between bodies: under 2 × 0.34 m clearance, no legal way.
        let mut tight = [person(0.0, 0.0), person(1.1, 0.0)];
        mark(&cfg, &mut tight);
        assert!(tight.iter().all(|o| o.room_m.is_infinite()));
        let mut walking = [person(0.0, 0.0), person(1.3, 0.0)];
        walking[1].vel_mps = Vector2::new(0.0, 0.5);
        mark(&cfg, &mut walking);
        assert!(walking.iter().all(|o| o.room_m.is_infinite()));
    }

    #[test]
    fn a_person_beside_a_post_shares_by_margin() {
        let cfg = ControlConfig::default();
        let post = ObstacleView::new(
            Vector2::new(0.0, 0.0),
            Vector2::zeros(),
            0.05,
            ObstacleKind::Hard,
        );
        let mut v = [person(0.9, 0.0), post];
        mark(&cfg, &mut v);
        let gap = 0.9 - 0.3;
        let (ms, mh) = (cfg.margin_soft_m, cfg.margin_hard_m);
        assert!((v[0].room_m - (gap * ms / (ms + mh) - 0.5 * PASSAGE_WIDTH_M)).abs() < 1e-12);
        assert!((v[1].room_m - (gap * mh / (ms + mh) - 0.5 * PASSAGE_WIDTH_M)).abs() < 1e-12);
        assert!(v[0].room_m >= cfg.clearance_soft_m && v[1].room_m >= cfg.clearance_hard_m);
    }
}
