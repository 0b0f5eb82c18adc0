//! The safety stage, run last on every reference every tick: a speed limit
//! on the step, projection out of every obstacle's keep-out disc (radius +
//! clearance), the geofence (arena shrunk by a margin; altitude below the
//! ceiling) and a NaN guard that holds the last good target. Also the
//! velocity-level fence guard that lets a reference slide along the fence
//! and brakes it as it nears a side, and the sight line that keeps a
//! reference where its drone can fly straight to it.
//! Owns no state; it must not plan (it only ever moves a target the least it
//! can to make it safe).

use crate::scene::Arena;
use nalgebra::Vector2;

/// The flyable rectangle for references and the flight height.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fence {
    pub min_m: Vector2<f64>,
    pub max_m: Vector2<f64>,
    pub z_m: f64,
}

impl Fence {
    /// The arena shrunk by `margin_m` (collapsing to its centre line if the
    /// arena is narrower than twice the margin); the altitude kept below
    /// `ceiling − ceiling_margin_m` and above 0.
    pub fn new(arena: &Arena, margin_m: f64, ceiling_margin_m: f64, altitude_m: f64) -> Fence {
        let (mut min, mut max) = (Vector2::zeros(), Vector2::zeros());
        for a in 0..2 {
            let (lo, hi) = (arena.min[a], arena.max[a]);
            if hi - lo > 2.0 * margin_m {
                min[a] = lo + margin_m;
                max[a] = hi - margin_m;
            } else {
                min[a] = 0.5 * (lo + hi);
                max[a] = min[a];
            }
        }
        let top = arena.ceiling - ceiling_margin_m;
        let z = if altitude_m.is_finite() {
            altitude_m.min(top)
        } else {
            top
        };
        Fence {
            min_m: min,
            max_m: max,
            z_m: z.max(0.0),
        }
    }

    pub fn clamp(&self, p: Vector2<f64>) -> Vector2<f64> {
        Vector2::new(
            p.x.clamp(self.min_m.x, self.max_m.x),
            p.y.clamp(self.min_m.y, self.max_m.y),
        )
    }

    /// Drop the components of `v` that would carry `p` out through a side
    /// of the fence it touches, so a reference slides along the fence.
    pub fn guard_velocity(&self, p: Vector2<f64>, v: Vector2<f64>) -> Vector2<f64> {
        self.brake_velocity(p, v, f64::INFINITY)
    }

    /// Like [`Fence::guard_velocity`], and also cap the component of `v`
    /// toward each side at `gain_per_s` × the distance to that side, so a
    /// reference slows down smoothly (exponentially) as it nears the fence
    /// instead of stopping dead on it, which the drone would overshoot.
    pub fn brake_velocity(
        &self,
        p: Vector2<f64>,
        mut v: Vector2<f64>,
        gain_per_s: f64,
    ) -> Vector2<f64> {
        const TOUCH_M: f64 = 1e-6;
        for a in 0..2 {
            let (to_min, to_max) = (p[a] - self.min_m[a], self.max_m[a] - p[a]);
            if v[a] < 0.0 {
                v[a] = if to_min <= TOUCH_M {
                    0.0
                } else {
                    v[a].max(-gain_per_s * to_min)
                };
            } else if v[a] > 0.0 {
                v[a] = if to_max <= TOUCH_M {
                    0.0
                } else {
                    v[a].min(gain_per_s * to_max)
                };
            }
        }
        v
    }
}

/// A keep-out disc: no target may lie inside it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disc {
    pub centre_m: Vector2<f64>,
    pub radius_m: f64,
}

impl Disc {
    /// How deep `p` is inside the disc (negative outside).
    pub fn depth_m(&self, p: Vector2<f64>) -> f64 {
        self.radius_m - (p - self.centre_m).norm()
    }
}

/// How deep `p` is inside the deepest disc (0 when clear of all).
pub fn violation_m(p: Vector2<f64>, discs: &[Disc]) -> f64 {
    discs.iter().map(|d| d.depth_m(p)).fold(0.0, f64::max)
}

/// Make `candidate` safe, starting from the previous (safe) target `prev_m`:
/// cap the step at `max_speed_mps · dt_s`, push it out of every disc along
/// the line from the disc's centre (alternating with the fence a few times),
/// clamp into the fence. A non-finite candidate holds `prev_m`; so does a
/// case with no safe point nearby, when `prev_m` is the less unsafe one,
/// unless the capped step goes no deeper into any disc than `prev_m` was
/// (then it is taken as it is).
pub fn safe_target(
    prev_m: Vector2<f64>,
    candidate_m: Vector2<f64>,
    dt_s: f64,
    max_speed_mps: f64,
    discs: &[Disc],
    fence: &Fence,
) -> Vector2<f64> {
    if !(candidate_m.x.is_finite() && candidate_m.y.is_finite()) {
        return prev_m;
    }
    let mut p = candidate_m;
    let step = p - prev_m;
    let max_step = max_speed_mps * dt_s;
    let n = step.norm();
    if n > max_step && n > 0.0 {
        p = prev_m + step * (max_step / n);
    }
    let capped = p;
    for _ in 0..4 {
        p = fence.clamp(p);
        let mut moved = false;
        for d in discs {
            let r = p - d.centre_m;
            let c = r.norm();
            if c < d.radius_m {
                // Out along the centre→point line; at the centre, toward prev.
                let dir = r
                    .try_normalize(1e-12)
                    .or_else(|| (prev_m - d.centre_m).try_normalize(1e-12))
                    .unwrap_or_else(|| Vector2::new(1.0, 0.0));
                p = d.centre_m + dir * (d.radius_m + 1e-9);
                moved = true;
            }
        }
        if !moved {
            break;
        }
    }
    p = fence.clamp(p);
    if !(p.x.is_finite() && p.y.is_finite()) {
        return prev_m;
    }
    let bad = violation_m(p, discs);
    if bad > 1e-9 && violation_m(prev_m, discs) < bad {
        // No safe point nearby (wedged between overlapping discs): the
        // capped step as it is, where it goes no deeper into any disc than
        // `prev_m` was, so two drones inside each other's discs in a narrow
        // gap can still slide along it instead of holding each other there.
        let raw = fence.clamp(capped);
        let no_deeper = discs
            .iter()
            .all(|d| d.depth_m(raw) <= d.depth_m(prev_m).max(0.0) + 1e-12);
        return if no_deeper { raw } else { prev_m };
    }
    p
}

/// A setpoint `to` (the reference `r` less the onboard integral's pull)
/// made safe from `r`: drawn back along the way from `r` to where it meets
/// the first disc of `sight` (`in_sight` with no room: the keep-outs the way
/// may not cross), then kept out of `discs` and in the fence, no further
/// from `r` than `max_m` (`safe_target`). Pushed out of a disc along the
/// line from its centre instead, a setpoint whose pull points across the
/// disc lands on its far side, and swings round it as the reference moves:
/// 7 m/s round a stand in the soft 100-follower hall, where the host guard's
/// speed limit then drew the sent setpoint straight through the stand.
pub fn pulled_target(
    r: Vector2<f64>,
    to: Vector2<f64>,
    max_m: f64,
    sight: impl IntoIterator<Item = Disc>,
    discs: &[Disc],
    fence: &Fence,
) -> Vector2<f64> {
    let to = in_sight(r, to, sight.into_iter().map(|d| (d, 0.0)));
    safe_target(r, to, 1.0, max_m, discs, fence)
}

/// The reference `to` drawn back along the line from the drone at `from`
/// to the last point from which that line keeps `need_m` clear of every
/// body (`Disc`: a body's centre and radius; `need_m` per body). A drone
/// trails its reference by a tracking lag and flies roughly straight at it,
/// so a reference that has gone round a post while its drone is still
/// behind it has the drone cut the corner into the post; held in sight, the
/// reference goes round at the drone's pace. A body the drone is already
/// within `need_m` of, or that the line only nears at its ends, does not
/// hold it back (the other stages take the drone away from it).
pub fn in_sight(
    from: Vector2<f64>,
    to: Vector2<f64>,
    bodies: impl IntoIterator<Item = (Disc, f64)>,
) -> Vector2<f64> {
    let d = to - from;
    let dd = d.norm_squared();
    if dd.is_nan() || dd <= 1e-12 {
        return to;
    }
    let mut t_max = 1.0f64;
    for (body, need_m) in bodies {
        let reach = body.radius_m + need_m;
        let w = from - body.centre_m;
        if w.norm() <= reach {
            continue;
        }
        let s = crate::geometry::segment_fraction(body.centre_m, from, to);
        let nearest = (from + d * s - body.centre_m).norm();
        let end = (to - body.centre_m).norm();
        if nearest >= reach || s >= 1.0 || end <= nearest + 1e-12 {
            continue;
        }
        // First t with |w + t d| = reach.
        let b = w.dot(&d);
        let disc = b * b - dd * (w.norm_squared() - reach * reach);
        let t = (-b - disc.max(0.0).sqrt()) / dd;
        t_max = t_max.min(t.max(0.0));
    }
    from + d * t_max
}

/// The closest two drones come while each flies straight from where it is
/// (`from_*`) to its reference (`to_*`), both at a steady pace over the
/// same time (a tracking lag): the distance from the origin to the segment
/// their relative position sweeps.
pub fn closest_approach_m(
    from_a: Vector2<f64>,
    to_a: Vector2<f64>,
    from_b: Vector2<f64>,
    to_b: Vector2<f64>,
) -> f64 {
    crate::geometry::segment_distance(Vector2::zeros(), from_a - from_b, to_a - to_b)
}

/// How much of drone a's lead (its reference `to_a` less its position
/// `from_a`) it may keep, as the largest fraction in [0, 1], so that it and
/// drone b (`from_b` to `to_b`) come no nearer than `need_m` — or, already
/// nearer, no nearer than they are. None when not even a drone a that holds
/// still is enough (b flies at it). Two references kept apart can still
/// send their drones, which trail them, through each other (trading sides
/// while one turns back): this keeps the drones' own paths apart.
pub fn lead_kept(
    from_a: Vector2<f64>,
    to_a: Vector2<f64>,
    from_b: Vector2<f64>,
    to_b: Vector2<f64>,
    need_m: f64,
) -> Option<f64> {
    let need = need_m.min((from_a - from_b).norm() - 1e-9);
    let closest = |s: f64| closest_approach_m(from_a, from_a + (to_a - from_a) * s, from_b, to_b);
    let whole = closest(1.0);
    if whole >= need || whole.is_nan() {
        return Some(1.0);
    }
    if closest(0.0) < need {
        return None;
    }
    let (mut ok, mut bad) = (0.0, 1.0);
    for _ in 0..20 {
        let mid = 0.5 * (ok + bad);
        if closest(mid) < need {
            bad = mid;
        } else {
            ok = mid;
        }
    }
    Some(ok)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn a_reference_round_a_post_is_held_where_its_drone_can_see_it() {
        let post = || Disc {
            centre_m: Vector2::new(0.0, 0.0),
            radius_m: 0.05,
        };
        // The drone below-left of the post, its reference past it above-right:
        // the straight line crosses the post.
        let from = Vector2::new(-0.3, -0.3);
        let to = Vector2::new(0.3, 0.3);
        let held = in_sight(from, to, [(post(), 0.05)]);
        let along = crate::geometry::segment_distance(post().centre_m, from, held);
        assert!((along - 0.10).abs() < 1e-9, "{held:?}: {along}");
        assert!((held - from).norm() < (to - from).norm());
        // A line that passes wide of it is left alone, and so is one that
        // only nears it at its far end.
        let wide = Vector2::new(0.3, -0.6);
        assert_eq!(in_sight(from, wide, [(post(), 0.05)]), wide);
        let ends_near = Vector2::new(0.0, -0.09);
        assert_eq!(in_sight(from, ends_near, [(post(), 0.05)]), ends_near);
        // A drone already too close is not pinned to itself.
        let close = Vector2::new(-0.07, 0.0);
        assert_eq!(in_sight(close, to, [(post(), 0.05)]), to);
        // The nearest of several bodies holds it.
        let second = Disc {
            centre_m: Vector2::new(-0.15, -0.1),
            radius_m: 0.02,
        };
        let both = in_sight(from, to, [(post(), 0.05), (second, 0.05)]);
        assert!((both - from).norm() < (held - from).norm());
        assert_eq!(in_sight(from, from, [(post(), 0.05)]), from);
    }

    fn arena() -> Arena {
        Arena {
            min: [-1.0, -1.0],
            max: [1.0, 1.0],
            ceiling: 2.0,
        }
    }

    #[test]
    fn fence_shrinks_and_caps_altitude() {
        let f = Fence::new(&arena(), 0.1, 0.3, 1.9);
        assert_eq!(f.clamp(Vector2::new(5.0, -5.0)), Vector2::new(0.9, -0.9));
        assert!((f.z_m - 1.7).abs() < 1e-12);
        let v = f.guard_velocity(Vector2::new(0.9, 0.0), Vector2::new(1.0, 1.0));
        assert_eq!(v, Vector2::new(0.0, 1.0));
        // Braking: the speed toward a side is at most gain × the distance.
        let v = f.brake_velocity(Vector2::new(0.7, -0.85), Vector2::new(1.0, -1.0), 2.0);
        assert!((v - Vector2::new(0.4, -0.1)).norm() < 1e-12, "{v:?}");
        let v = f.brake_velocity(Vector2::new(0.7, 0.0), Vector2::new(-1.0, 0.5), 2.0);
        assert_eq!(v, Vector2::new(-1.0, 0.5));
    }

    #[test]
    fn a_target_wedged_between_two_discs_may_slide_no_deeper_into_either() {
        let f = Fence::new(&arena(), 0.1, 0.3, 1.0);
        // Inside both: a drone's disc above (0.03 m deep) and a person's
        // keep-out below (0.05 m). Pushing a step out of one puts it deeper
        // into the other (0.063 m after the alternation), so no safe point
        // is near; a step along the wedge that goes no deeper into either is
        // taken as it is, instead of holding the target there.
        let disc = |x: f64, y: f64, r: f64| Disc {
            centre_m: Vector2::new(x, y),
            radius_m: r,
        };
        let wedge = [disc(0.0, 0.21, 0.24), disc(0.0, -0.49, 0.54)];
        let prev = Vector2::new(0.0, 0.0);
        let along = Vector2::new(0.01, 0.0);
        assert_eq!(safe_target(prev, along, 1.0, 0.8, &wedge, &f), along);
        // A step deeper into one of them is still held.
        let deeper = Vector2::new(0.01, 0.005);
        assert_eq!(safe_target(prev, deeper, 1.0, 0.8, &wedge, &f), prev);
    }

    #[test]
    fn a_pull_across_a_keep_out_is_shortened_not_swung_round_it() {
        let f = Fence::new(&arena(), 0.1, 0.3, 1.0);
        let stand = Disc {
            centre_m: Vector2::new(0.0, 0.0),
            radius_m: 0.3,
        };
        // A reference just east of the keep-out, pulled across it to the
        // west: the setpoint stops where the way meets the disc, on the
        // reference's side, where pushing it out put it on the far side.
        let r = Vector2::new(0.35, 0.0);
        let across = Vector2::new(-0.35, 0.05);
        assert_eq!(safe_target(r, across, 1.0, 0.8, &[stand], &f), across);
        let sp = pulled_target(r, across, 0.8, [stand], &[stand], &f);
        assert!(sp.x > 0.25, "{sp:?}");
        assert!((sp.norm() - 0.3).abs() < 1e-6, "{sp:?}");
        // As the reference slides north while its pull still points across
        // the disc, the setpoint slides along the near edge: no jumps.
        let mut last = sp;
        for k in 1..=20 {
            let r = Vector2::new(0.35, 0.01 * k as f64);
            let sp = pulled_target(
                r,
                r + (across - Vector2::new(0.35, 0.0)),
                0.8,
                [stand],
                &[stand],
                &f,
            );
            assert!(stand.radius_m - sp.norm() < 1e-6, "{k}: inside: {sp:?}");
            assert!((sp - last).norm() < 0.05, "{k}: jumped {last:?} -> {sp:?}");
            last = sp;
        }
        // A pull that ends in the disc's near half is pushed out as before;
        // one the way does not cross (not in `sight`) is only pushed out.
        let short = Vector2::new(0.25, 0.1);
        let sp = pulled_target(r, short, 0.8, [stand], &[stand], &f);
        assert_eq!(sp, safe_target(r, short, 1.0, 0.8, &[stand], &f));
        let sp = pulled_target(r, across, 0.8, [], &[stand], &f);
        assert_eq!(sp, across);
    }

    #[test]
    fn nan_holds_the_last_good_target() {
        let f = Fence::new(&arena(), 0.1, 0.3, 1.0);
        let prev = Vector2::new(0.2, 0.3);
        let p = safe_target(prev, Vector2::new(f64::NAN, 0.0), 0.02, 1.5, &[], &f);
        assert_eq!(p, prev);
    }

    proptest! {
        /// Wherever the candidate is, the result is inside the fence, within
        /// the speed limit of prev (unless a disc had to push it), and outside
        /// every disc whenever prev was.
        #[test]
        fn result_is_fenced_and_clear(
            prev in (-0.9f64..0.9, -0.9f64..0.9),
            cand in (-3.0f64..3.0, -3.0f64..3.0),
            discs in prop::collection::vec(((-1.0f64..1.0, -1.0f64..1.0), 0.05f64..0.3), 0..3),
        ) {
            let f = Fence::new(&arena(), 0.1, 0.3, 1.0);
            let discs: Vec<Disc> = discs.into_iter()
                .map(|((x, y), r)| Disc { centre_m: Vector2::new(x, y), radius_m: r }).collect();
            let prev = f.clamp(Vector2::new(prev.0, prev.1));
            let p = safe_target(prev, Vector2::new(cand.0, cand.1), 1.0 / 48.0, 1.5, &discs, &f);
            prop_assert!(p == f.clamp(p));
            prop_assert!(violation_m(p, &discs) <= violation_m(prev, &discs) + 1e-9);
            if discs.is_empty() {
                prop_assert!((p - prev).norm() <= 1.5 / 48.0 + 1e-12);
            }
        }
    }

    #[test]
    fn two_drones_trading_sides_keep_their_paths_apart() {
        // b holds still; a's reference lies beyond b: a flying there would
        // pass through b.
        let (a, b) = (Vector2::new(0.0, 0.0), Vector2::new(0.5, 0.02));
        let to_a = Vector2::new(1.0, 0.0);
        assert!(closest_approach_m(a, to_a, b, b) < 0.05);
        let s = lead_kept(a, to_a, b, b, 0.17).unwrap();
        let held = a + (to_a - a) * s;
        assert!((closest_approach_m(a, held, b, b) - 0.17).abs() < 1e-4);
        assert!(s > 0.3 && s < 0.36, "{s}");
        // Side by side at the same pace (a column, a ring): nothing held.
        let step = Vector2::new(0.3, 0.0);
        assert_eq!(lead_kept(a, a + step, b, b + step, 0.17), Some(1.0));
        // Moving apart, though already near: nothing held.
        let near = Vector2::new(0.1, 0.0);
        assert_eq!(lead_kept(a, a - step, near, near, 0.17), Some(1.0));
        // b flies at a holding still: a cannot help it alone.
        assert_eq!(lead_kept(a, a, b, a, 0.17), None);
    }
}
