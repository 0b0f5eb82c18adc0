//! The leader's recent path, for a column that follows it: a follower in a
//! folded column takes its place a given distance back *along the way the
//! leader flew*, not on a straight line behind it, so the column bends round
//! what the leader went round (a pair of people before a gate, a stand in
//! front of it) instead of cutting through. Owns the breadcrumbs; pure.

use crate::geometry::segment_fraction;
use nalgebra::Vector2;
use std::collections::VecDeque;

/// Breadcrumbs closer than this are not kept (m): fine enough for a column
/// whose rows are at least one separation (≥ 0.3 m) apart.
pub const STEP_M: f64 = 0.05;

/// The leader's path, newest point last, no longer than it needs to be.
#[derive(Debug, Clone, PartialEq)]
pub struct Trail {
    points: VecDeque<Vector2<f64>>,
    /// How much path to keep behind the newest point (m).
    keep_m: f64,
    /// Path length between consecutive points (m), oldest first.
    lengths: VecDeque<f64>,
    total_m: f64,
}

impl Trail {
    /// A trail that keeps `keep_m` of path behind the leader.
    pub fn new(keep_m: f64) -> Self {
        Trail {
            points: VecDeque::new(),
            keep_m: keep_m.max(0.0),
            lengths: VecDeque::new(),
            total_m: 0.0,
        }
    }

    /// Record the leader at `p` (ignored when not finite).
    pub fn record(&mut self, p: Vector2<f64>) {
        if !(p.x.is_finite() && p.y.is_finite()) {
            return;
        }
        match self.points.back() {
            Some(last) => {
                let d = (p - last).norm();
                if d < STEP_M {
                    return;
                }
                self.points.push_back(p);
                self.lengths.push_back(d);
                self.total_m += d;
            }
            None => self.points.push_back(p),
        }
        while let Some(&first) = self.lengths.front() {
            if self.total_m - first < self.keep_m + STEP_M {
                break;
            }
            self.lengths.pop_front();
            self.points.pop_front();
            self.total_m -= first;
        }
    }

    /// The point `back_m` behind `leader` along the path (the leader, then
    /// the breadcrumbs newest first), and the unit direction of travel
    /// there. Beyond the oldest breadcrumb the path is extended straight
    /// back along −`before` (the way the swarm came from). None before the
    /// first record.
    pub fn behind(
        &self,
        leader: Vector2<f64>,
        back_m: f64,
        before: Vector2<f64>,
    ) -> Option<(Vector2<f64>, Vector2<f64>)> {
        let newest = *self.points.back()?;
        let mut left = back_m.max(0.0);
        let mut head = leader;
        let mut tail = newest;
        let mut k = self.points.len() - 1;
        loop {
            let seg = tail - head;
            let len = seg.norm();
            if len > 1e-9 {
                let dir = -seg / len; // direction of travel on this segment
                if left <= len {
                    return Some((head + seg * (left / len), dir));
                }
                left -= len;
            }
            if k == 0 {
                break;
            }
            k -= 1;
            head = tail;
            tail = self.points[k];
        }
        let dir = before.try_normalize(1e-9).unwrap_or(Vector2::x());
        Some((tail - dir * left, dir))
    }
}

impl Trail {
    /// The oldest breadcrumb: where the recorded path begins.
    pub fn oldest(&self) -> Option<Vector2<f64>> {
        self.points.front().copied()
    }

    /// Length of the path from `leader` back to the oldest breadcrumb (m;
    /// 0 before the first record).
    pub fn length_m(&self, leader: Vector2<f64>) -> f64 {
        self.points
            .back()
            .map_or(0.0, |newest| (leader - newest).norm() + self.total_m)
    }

    /// The point of the path nearest to `p` (m away), and the point
    /// `ahead_m` further along it toward the newest breadcrumb (clamped
    /// there). None with fewer than two breadcrumbs.
    pub fn ahead_of_nearest(&self, p: Vector2<f64>, ahead_m: f64) -> Option<(f64, Vector2<f64>)> {
        if self.points.len() < 2 {
            return None;
        }
        let mut best: Option<(f64, usize, f64)> = None; // distance, segment, fraction
        for k in 0..self.points.len() - 1 {
            let (a, b) = (self.points[k], self.points[k + 1]);
            let u = segment_fraction(p, a, b);
            let d = (a + (b - a) * u - p).norm();
            if best.is_none_or(|(bd, ..)| d < bd) {
                best = Some((d, k, u));
            }
        }
        let (dist, mut k, u) = best?;
        let mut left = ahead_m.max(0.0) + u * self.lengths[k];
        loop {
            let len = self.lengths[k];
            if left <= len || k + 1 == self.lengths.len() {
                let f = (left / len.max(1e-12)).min(1.0);
                let (a, b) = (self.points[k], self.points[k + 1]);
                return Some((dist, a + (b - a) * f));
            }
            left -= len;
            k += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_point_behind_follows_the_bends_of_the_path() {
        let mut t = Trail::new(5.0);
        // East 1 m, then north 1 m.
        for i in 0..=10 {
            t.record(Vector2::new(i as f64 * 0.1, 0.0));
        }
        for i in 1..=10 {
            t.record(Vector2::new(1.0, i as f64 * 0.1));
        }
        let leader = Vector2::new(1.0, 1.0);
        let (p, d) = t.behind(leader, 0.5, Vector2::x()).unwrap();
        assert!((p - Vector2::new(1.0, 0.5)).norm() < 1e-9, "{p:?}");
        assert!((d - Vector2::y()).norm() < 1e-9);
        let (p, d) = t.behind(leader, 1.5, Vector2::x()).unwrap();
        assert!((p - Vector2::new(0.5, 0.0)).norm() < 1e-9, "{p:?}");
        assert!((d - Vector2::x()).norm() < 1e-9);
        // Past the oldest point: straight back along the way in.
        let (p, _) = t.behind(leader, 2.5, Vector2::x()).unwrap();
        assert!((p - Vector2::new(-0.5, 0.0)).norm() < 1e-9, "{p:?}");
        assert!((t.length_m(leader) - 2.0).abs() < 1e-9);
        assert_eq!(t.oldest(), Some(Vector2::zeros()));
        assert_eq!(Trail::new(1.0).length_m(leader), 0.0);
    }

    #[test]
    fn it_keeps_only_what_it_needs() {
        let mut t = Trail::new(1.0);
        for i in 0..1000 {
            t.record(Vector2::new(i as f64 * 0.1, 0.0));
        }
        assert!(t.points.len() <= 13, "{}", t.points.len());
        let leader = Vector2::new(99.9, 0.0);
        let (p, _) = t.behind(leader, 1.0, Vector2::x()).unwrap();
        assert!((p.x - 98.9).abs() < 1e-9, "{p:?}");
        assert!(Trail::new(1.0).behind(leader, 0.3, Vector2::x()).is_none());
    }

    #[test]
    fn a_straggler_is_led_along_the_path_from_its_nearest_point() {
        let mut t = Trail::new(5.0);
        for i in 0..=10 {
            t.record(Vector2::new(i as f64 * 0.1, 0.0));
        }
        for i in 1..=10 {
            t.record(Vector2::new(1.0, i as f64 * 0.1));
        }
        let (d, q) = t.ahead_of_nearest(Vector2::new(0.5, -0.2), 0.3).unwrap();
        assert!(
            (d - 0.2).abs() < 1e-9 && (q - Vector2::new(0.8, 0.0)).norm() < 1e-9,
            "{q:?}"
        );
        // Round the corner, and no further than the newest point.
        let (_, q) = t.ahead_of_nearest(Vector2::new(0.9, 0.0), 0.3).unwrap();
        assert!((q - Vector2::new(1.0, 0.2)).norm() < 1e-9, "{q:?}");
        let (_, q) = t.ahead_of_nearest(Vector2::new(1.0, 0.9), 0.5).unwrap();
        assert!((q - Vector2::new(1.0, 1.0)).norm() < 1e-9, "{q:?}");
    }
}
