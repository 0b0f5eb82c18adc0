//! Tuning a scenario's impedance parameters by simulation (`db build`): a
//! coarse-to-fine search over the Table 1 box of the scenario's kind, every
//! candidate flown in the full simulator with 2 and with 4 followers over
//! several seeds (start jitter, and people who set off later), and judged
//! by one objective with hard constraints. Deterministic for a seed; the
//! flights of a round run on every core. No I/O.
//!
//! The objective, in one place ([`objective`]), lower is better:
//! - constraints, every flight: goal reached, no collision, at least
//!   [`MIN_PERSON_CLEARANCE_M`] from every person, every drone through the
//!   gate; and a soft (or mixed) set's cruise speed at least
//!   [`SOFT_MIN_CRUISE_MPS`], the paper's soft pace (not flown if below),
//!   unless no set at that pace meets the flights' constraints. A
//!   candidate that breaks one is infeasible, ranked by how much.
//! - soft (people; mixed scenes too): clearance from people first (the
//!   worst flight's closest approach), then compliant, smooth motion — a
//!   larger mean deflection around obstacles, a lower RMS jerk — and a
//!   little for time to goal.
//! - hard (stands): a tight formation (RMS slot error in the cruise), small
//!   deflection, a short time to goal.
//! - both: followers landing on their clear slots (each size's worst
//!   landing beyond `report::LANDING_SLOT_M`, `report::landing`).

use crate::control::{cruise_speed_mps, ControlConfig};
use crate::flight::{self, FlightConfig};
use crate::params::{ImpedanceParams, ObstacleKind, SafeRanges, SceneKind};
use crate::report::{self, Trajectory};
use crate::scene::Scene;
use rayon::prelude::*;
use serde::Serialize;

/// The closest a drone may come to a person in any tuning flight (m): the
/// bound a landing slot is judged clear by, too (`report::PERSON_CLEAR_M`).
pub const MIN_PERSON_CLEARANCE_M: f64 = report::PERSON_CLEAR_M;
/// The slowest cruise speed a soft or mixed set may have (m/s; the
/// leader's pace its links allow, `control::cruise_speed_mps`): the paper's
/// real soft flights peaked at 0.6 m/s (a person walking) and 0.7 m/s
/// (standing people). Without it the search, which weighs smooth, compliant
/// motion far above time, chose links that fly at 0.43 m/s (the paper's
/// scene 2: 19.9 s to the goal).
pub const SOFT_MIN_CRUISE_MPS: f64 = 0.6;
/// Follower counts every candidate is flown with (the paper: 2, then 4).
pub const FOLLOWERS: [u32; 2] = [2, 4];
/// A walking person sets off up to this much later on another seed (s).
pub const WALK_DELAY_MAX_S: f64 = 1.0;

/// Objective weights (per unit of each metric).
/// Soft: 0.1 m more clearance is worth 0.2; 0.1 m more deflection 0.05;
/// 1 m/s³ less RMS jerk 0.01; 10 s less to the goal 0.1.
/// Both kinds: each 0.1 m a follower lands beyond [`report::LANDING_SLOT_M`]
/// from its clear slot costs 0.2 (a link so soft it has not settled by the
/// landing is not compliant but loose; the missions require the slot).
const SOFT_CLEARANCE_PER_M: f64 = 2.0;
const SOFT_DEFLECTION_PER_M: f64 = 0.5;
const SOFT_JERK_PER_MPS3: f64 = 0.01;
const SOFT_TIME_PER_S: f64 = 0.01;
/// Hard: 0.05 m less RMS slot error is worth 0.1, 0.1 m less deflection
/// 0.05, 1 s less to the goal 0.05.
const HARD_FORMATION_PER_M: f64 = 2.0;
const HARD_DEFLECTION_PER_M: f64 = 0.5;
const HARD_TIME_PER_S: f64 = 0.05;
const LANDING_PER_M: f64 = 2.0;

/// How hard the search looks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SearchConfig {
    /// Seeds each candidate is flown with (per follower count).
    pub seeds: u32,
    /// Coarse candidates (a Halton sequence over the box, and its centre).
    pub coarse: usize,
    /// Rounds of local refinement (±step along each parameter, the step
    /// halving when no move improves).
    pub refine_rounds: usize,
    /// Where that found no set meeting every constraint: this many more
    /// coarse points (the Halton sequence continued), then the refinement
    /// again from the best of all. A scenario with a narrow feasible region
    /// (two people close together on each side of the gate) is searched
    /// harder instead of left without a justified set.
    pub retry_coarse: usize,
}

impl SearchConfig {
    /// The full build.
    pub const FULL: SearchConfig = SearchConfig {
        seeds: 3,
        coarse: 12,
        refine_rounds: 3,
        retry_coarse: 24,
    };
    /// `--quick`: for tests.
    pub const QUICK: SearchConfig = SearchConfig {
        seeds: 1,
        coarse: 3,
        refine_rounds: 1,
        retry_coarse: 0,
    };
}

/// The measurements of one swarm size, over its seeds.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct SizeMetrics {
    pub followers: u32,
    pub flights: u32,
    pub succeeded: u32,
    /// Worst flight's closest approach to a person / a stand (m).
    pub min_clearance_soft_m: Option<f64>,
    pub min_clearance_hard_m: Option<f64>,
    pub mean_deflection_m: f64,
    pub formation_rms_m: f64,
    pub jerk_rms_mps3: f64,
    pub max_speed_leader_mps: f64,
    pub max_speed_followers_mps: f64,
    pub mean_time_to_goal_s: f64,
    pub gate_misses: u32,
    /// Worst flight's furthest follower from its clear slot at landing (m).
    pub landing_off_slot_m: f64,
}

/// One candidate, judged.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Evaluation {
    pub params: ImpedanceParams,
    /// 0 when every constraint holds; otherwise how badly they broke.
    pub violation: f64,
    /// The objective (lower is better), meaningful among feasible ones.
    pub score: f64,
    pub sizes: Vec<SizeMetrics>,
}

impl Evaluation {
    pub fn feasible(&self) -> bool {
        self.violation == 0.0
    }

    /// Feasible first, then by score (or by violation among infeasible).
    fn better_than(&self, other: &Evaluation) -> bool {
        match (self.feasible(), other.feasible()) {
            (true, false) => true,
            (false, true) => false,
            (true, true) => self.score < other.score,
            (false, false) => self.violation < other.violation,
        }
    }
}

/// The search's result for one scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Tuned {
    pub best: Evaluation,
    /// Whether the best set was searched for with the soft pace bound
    /// ([`SOFT_MIN_CRUISE_MPS`]); false where no set at that pace met the
    /// flights' constraints and the box was searched again without it.
    pub paced: bool,
    pub seeds: Vec<u64>,
    pub evaluations: usize,
    pub flights: usize,
}

/// The objective in words, as the database's provenance states it.
pub const OBJECTIVE: &str = "constraints on every flight: goal reached, no collision, \
    >= 0.3 m from every person, every drone through the gate; soft and mixed sets cruise at \
    >= 0.6 m/s (SOFT_MIN_CRUISE_MPS; the leader's pace its links allow) unless no set at that \
    pace meets the flights' constraints. Minimised: soft (people, mixed) \
    -2/m x the worst closest approach to a person - 0.5/m x mean deflection + 0.01 s^3/m x RMS \
    jerk + 0.01/s x time to goal; hard: 2/m x RMS slot error + 0.5/m x mean deflection + \
    0.05/s x time to goal; both + 2/m x (the worst follower's distance from its clear slot at \
    landing - 0.15 m, if positive) (means over the flights and the swarm sizes)";

/// The parameter box a scenario of `kind` is searched in (mixed: soft).
fn safe_box(kind: Option<SceneKind>) -> &'static SafeRanges {
    kind.map_or(ObstacleKind::Soft, SceneKind::range_kind)
        .safe_ranges()
}

/// A point of the unit cube, as parameters in the box.
fn params_at(b: &SafeRanges, u: [f64; 5]) -> ImpedanceParams {
    let at = |r: crate::params::Range, x: f64| r.min + (r.max - r.min) * x.clamp(0.0, 1.0);
    ImpedanceParams {
        mass: at(b.mass, u[0]),
        stiffness: at(b.stiffness, u[1]),
        damping: at(b.damping, u[2]),
        force: at(b.force, u[3]),
        separation: at(b.separation, u[4]),
    }
}

/// The `i`-th point of the Halton sequence in five dimensions.
fn halton(i: u64) -> [f64; 5] {
    let mut out = [0.0; 5];
    for (k, base) in [2u64, 3, 5, 7, 11].into_iter().enumerate() {
        let (mut f, mut r, mut n) = (1.0, 0.0, i);
        while n > 0 {
            f /= base as f64;
            r += f * (n % base) as f64;
            n /= base;
        }
        out[k] = r;
    }
    out
}

/// The scene a seed flies: `followers` followers, walking people setting
/// off up to [`WALK_DELAY_MAX_S`] later (start jitter is the flight's seed).
fn variant(scene: &Scene, followers: u32, seed: u64) -> Scene {
    let mut s = scene.clone();
    s.swarm.followers = followers;
    let delay = WALK_DELAY_MAX_S * (halton(seed + 1)[0]);
    for o in &mut s.obstacles {
        if let Some(path) = &mut o.path {
            for w in path.iter_mut().filter(|w| w[0] > 0.0) {
                w[0] += delay;
            }
        }
    }
    s
}

/// RMS of the horizontal jerk of every drone during the cruise (m/s³),
/// from the recorded velocities by finite differences.
fn jerk_rms(traj: &Trajectory) -> f64 {
    let Some([t0, t1]) = traj.cruise_s else {
        return 0.0;
    };
    let (mut sum, mut n) = (0.0, 0u64);
    for samples in &traj.samples {
        let cruise: Vec<_> = samples
            .iter()
            .filter(|s| s.t_s >= t0 && s.t_s <= t1)
            .collect();
        for w in cruise.windows(3) {
            let (dt1, dt2) = (w[1].t_s - w[0].t_s, w[2].t_s - w[1].t_s);
            if dt1 <= 0.0 || dt2 <= 0.0 {
                continue;
            }
            let a = |p: &report::Sample, q: &report::Sample, dt: f64| {
                [
                    (q.vel_mps[0] - p.vel_mps[0]) / dt,
                    (q.vel_mps[1] - p.vel_mps[1]) / dt,
                ]
            };
            let (a1, a2) = (a(w[0], w[1], dt1), a(w[1], w[2], dt2));
            let dt = 0.5 * (dt1 + dt2);
            let j = ((a2[0] - a1[0]) / dt).hypot((a2[1] - a1[1]) / dt);
            if j.is_finite() {
                sum += j * j;
                n += 1;
            }
        }
    }
    if n == 0 {
        0.0
    } else {
        (sum / n as f64).sqrt()
    }
}

/// One flight's contribution: (violation, metrics pieces).
struct FlightResult {
    followers: u32,
    violation: f64,
    succeeded: bool,
    clear_soft: Option<f64>,
    clear_hard: Option<f64>,
    deflection: f64,
    formation: f64,
    jerk: f64,
    v_leader: f64,
    v_followers: f64,
    time_s: f64,
    gate_misses: u32,
    landing_off_slot_m: f64,
}

fn fly_one(scene: &Scene, p: ImpedanceParams, followers: u32, seed: u64) -> FlightResult {
    let s = variant(scene, followers, seed);
    let cfg = FlightConfig {
        seed,
        ..FlightConfig::default()
    };
    let Ok(f) = flight::fly(&s, p, &cfg) else {
        // A set the mission refuses (a formation that does not fit) is
        // as bad as a failed flight.
        return FlightResult {
            followers,
            violation: 1.0,
            succeeded: false,
            clear_soft: None,
            clear_hard: None,
            deflection: 0.0,
            formation: 0.0,
            jerk: 0.0,
            v_leader: 0.0,
            v_followers: 0.0,
            time_s: f64::NAN,
            gate_misses: 0,
            landing_off_slot_m: 0.0,
        };
    };
    let m = &f.metrics;
    let misses = report::missed_gate(&s, &f.outcome.trajectory).len() as u32;
    let mut violation = if f.succeeded() { 0.0 } else { 1.0 };
    if let Some(c) = m.min_clearance_soft_m {
        violation += 10.0 * (MIN_PERSON_CLEARANCE_M - c).max(0.0);
    }
    violation += 0.5 * f64::from(misses);
    FlightResult {
        followers,
        violation,
        succeeded: f.succeeded(),
        clear_soft: m.min_clearance_soft_m,
        clear_hard: m.min_clearance_hard_m,
        deflection: m.mean_deflection_m,
        formation: m.formation.map_or(0.0, |x| x.rms_error_m),
        jerk: jerk_rms(&f.outcome.trajectory),
        v_leader: m.max_speed_leader_mps,
        v_followers: m.max_speed_followers_mps,
        time_s: m.time_to_goal_s.unwrap_or(f64::NAN),
        gate_misses: misses,
        landing_off_slot_m: report::landing(&s, &f.outcome.trajectory).off_clear_slot_m,
    }
}

/// The objective of a candidate from its flights' metrics (see the module
/// doc): lower is better.
pub fn objective(kind: Option<SceneKind>, sizes: &[SizeMetrics]) -> f64 {
    let n = sizes.len().max(1) as f64;
    let mean = |f: fn(&SizeMetrics) -> f64| sizes.iter().map(f).sum::<f64>() / n;
    let landing =
        LANDING_PER_M * mean(|s| (s.landing_off_slot_m - report::LANDING_SLOT_M).max(0.0));
    landing
        + match kind.map(SceneKind::range_kind) {
            Some(ObstacleKind::Hard) => {
                HARD_FORMATION_PER_M * mean(|s| s.formation_rms_m)
                    + HARD_DEFLECTION_PER_M * mean(|s| s.mean_deflection_m)
                    + HARD_TIME_PER_S * mean(|s| s.mean_time_to_goal_s)
            }
            _ => {
                let clearance = sizes
                    .iter()
                    .filter_map(|s| s.min_clearance_soft_m)
                    .fold(f64::INFINITY, f64::min);
                let clearance = if clearance.is_finite() {
                    clearance
                } else {
                    0.0
                };
                -SOFT_CLEARANCE_PER_M * clearance
                    - SOFT_DEFLECTION_PER_M * mean(|s| s.mean_deflection_m)
                    + SOFT_JERK_PER_MPS3 * mean(|s| s.jerk_rms_mps3)
                    + SOFT_TIME_PER_S * mean(|s| s.mean_time_to_goal_s)
            }
        }
}

/// How far a candidate's cruise speed falls short of the soft pace (m/s; 0
/// for hard scenes, whose links all allow the full cruise).
pub fn pace_shortfall_mps(kind: Option<SceneKind>, p: &ImpedanceParams) -> f64 {
    match kind.map(SceneKind::range_kind) {
        Some(ObstacleKind::Hard) => 0.0,
        _ => (SOFT_MIN_CRUISE_MPS - cruise_speed_mps(p, &ControlConfig::default())).max(0.0),
    }
}

/// Fly and judge a batch of candidates (all their flights in parallel); with
/// `pace`, one short of the soft pace is not flown, and is infeasible by more
/// than a failed flight.
fn evaluate_all(
    scene: &Scene,
    kind: Option<SceneKind>,
    candidates: &[ImpedanceParams],
    seeds: &[u64],
    pace: bool,
) -> Vec<Evaluation> {
    let slow: Vec<f64> = candidates
        .iter()
        .map(|p| {
            if pace {
                pace_shortfall_mps(kind, p)
            } else {
                0.0
            }
        })
        .collect();
    let jobs: Vec<(usize, u32, u64)> = (0..candidates.len())
        .filter(|&c| slow[c] == 0.0)
        .flat_map(|c| {
            FOLLOWERS
                .iter()
                .flat_map(move |&n| seeds.iter().map(move |&s| (c, n, s)))
        })
        .collect();
    let results: Vec<(usize, FlightResult)> = jobs
        .par_iter()
        .map(|&(c, n, s)| (c, fly_one(scene, candidates[c], n, s)))
        .collect();
    candidates
        .iter()
        .enumerate()
        .map(|(c, &params)| {
            let mine: Vec<&FlightResult> = results
                .iter()
                .filter(|(i, _)| *i == c)
                .map(|(_, r)| r)
                .collect();
            let violation: f64 = if slow[c] > 0.0 {
                (FOLLOWERS.len() * seeds.len()) as f64 + 10.0 * slow[c]
            } else {
                mine.iter().map(|r| r.violation).sum()
            };
            let sizes: Vec<SizeMetrics> = FOLLOWERS
                .iter()
                .map(|&n| size_metrics(n, mine.iter().copied().filter(|r| r.followers == n)))
                .collect();
            Evaluation {
                params,
                violation,
                score: objective(kind, &sizes),
                sizes,
            }
        })
        .collect()
}

fn size_metrics<'a>(
    followers: u32,
    flights: impl Iterator<Item = &'a FlightResult>,
) -> SizeMetrics {
    let v: Vec<&FlightResult> = flights.collect();
    let n = v.len().max(1) as f64;
    let min_opt =
        |f: fn(&FlightResult) -> Option<f64>| v.iter().filter_map(|r| f(r)).reduce(f64::min);
    let mean = |f: fn(&FlightResult) -> f64| v.iter().map(|r| f(r)).sum::<f64>() / n;
    SizeMetrics {
        followers,
        flights: v.len() as u32,
        succeeded: v.iter().filter(|r| r.succeeded).count() as u32,
        min_clearance_soft_m: min_opt(|r| r.clear_soft),
        min_clearance_hard_m: min_opt(|r| r.clear_hard),
        mean_deflection_m: mean(|r| r.deflection),
        formation_rms_m: mean(|r| r.formation),
        jerk_rms_mps3: mean(|r| r.jerk),
        max_speed_leader_mps: v.iter().map(|r| r.v_leader).fold(0.0, f64::max),
        max_speed_followers_mps: v.iter().map(|r| r.v_followers).fold(0.0, f64::max),
        mean_time_to_goal_s: mean(|r| r.time_s),
        gate_misses: v.iter().map(|r| r.gate_misses).sum(),
        landing_off_slot_m: v.iter().map(|r| r.landing_off_slot_m).fold(0.0, f64::max),
    }
}

/// Search the box of `kind` for the parameters of `scene`: coarse Halton
/// candidates (and the box's centre), then local refinement around the best;
/// where that meets no constraint set, more coarse points and refinement
/// again (`SearchConfig::retry_coarse`). `seed` picks the flights' seeds and
/// the coarse points. Safety before pace: where no set at the soft pace
/// meets every flight's constraints (two people close together, whom only a
/// slower swarm passes), the whole search runs again without the pace bound.
pub fn tune(scene: &Scene, kind: Option<SceneKind>, search: SearchConfig, seed: u64) -> Tuned {
    let paced = search_box(scene, kind, search, seed, true);
    if paced.best.feasible() || kind == Some(SceneKind::Hard) {
        return paced;
    }
    let free = search_box(scene, kind, search, seed, false);
    Tuned {
        evaluations: paced.evaluations + free.evaluations,
        flights: paced.flights + free.flights,
        ..free
    }
}

fn search_box(
    scene: &Scene,
    kind: Option<SceneKind>,
    search: SearchConfig,
    seed: u64,
    pace: bool,
) -> Tuned {
    let b = safe_box(kind);
    let seeds: Vec<u64> = (0..u64::from(search.seeds.max(1)))
        .map(|k| seed * 1000 + k + 1)
        .collect();
    let (mut evaluations, mut flights) = (0, 0);
    let mut eval = |us: &[[f64; 5]]| {
        let cands: Vec<ImpedanceParams> = us.iter().map(|u| params_at(b, *u)).collect();
        evaluations += cands.len();
        let evals = evaluate_all(scene, kind, &cands, &seeds, pace);
        // Those below the pace were not flown: count what was.
        flights += evals
            .iter()
            .flat_map(|e| &e.sizes)
            .map(|s| s.flights as usize)
            .sum::<usize>();
        evals
    };
    let halton_from = |first: usize, count: usize| -> Vec<[f64; 5]> {
        (first as u64..(first + count) as u64)
            .map(|i| halton(seed * 97 + i + 1))
            .collect()
    };
    let mut points: Vec<[f64; 5]> = vec![[0.5; 5]];
    points.extend(halton_from(0, search.coarse));
    let evals = eval(&points);
    // The centre (points[0]) first, then any coarse point that beats it.
    let (mut best_u, mut best) = (points[0], evals[0].clone());
    better_of(&mut best_u, &mut best, points.into_iter().zip(evals));
    refine(&mut best_u, &mut best, search.refine_rounds, &mut eval);
    if !best.feasible() && search.retry_coarse > 0 {
        let more = halton_from(search.coarse, search.retry_coarse);
        let evals = eval(&more);
        better_of(&mut best_u, &mut best, more.into_iter().zip(evals));
        refine(&mut best_u, &mut best, search.refine_rounds, &mut eval);
    }
    Tuned {
        best,
        paced: pace,
        seeds,
        evaluations,
        flights,
    }
}

/// Take the first candidate better than `best` in order, and each better
/// than that after it.
fn better_of(
    best_u: &mut [f64; 5],
    best: &mut Evaluation,
    candidates: impl IntoIterator<Item = ([f64; 5], Evaluation)>,
) {
    for (u, e) in candidates {
        if e.better_than(best) {
            *best_u = u;
            *best = e;
        }
    }
}

/// Rounds of ±step moves along each parameter from `best_u`, the step
/// halving when no move improves.
fn refine(
    best_u: &mut [f64; 5],
    best: &mut Evaluation,
    rounds: usize,
    eval: &mut impl FnMut(&[[f64; 5]]) -> Vec<Evaluation>,
) {
    let mut step = 0.25;
    for _ in 0..rounds {
        let mut moves: Vec<[f64; 5]> = Vec::new();
        for k in 0..5 {
            for sign in [-1.0, 1.0] {
                let mut u = *best_u;
                u[k] = (u[k] + sign * step).clamp(0.0, 1.0);
                if u != *best_u {
                    moves.push(u);
                }
            }
        }
        let evals = eval(&moves);
        let before = best.clone();
        better_of(best_u, best, moves.into_iter().zip(evals));
        if *best == before {
            step /= 2.0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_search_space_is_the_kinds_box() {
        let b = safe_box(Some(SceneKind::Hard));
        let lo = params_at(b, [0.0; 5]);
        let hi = params_at(b, [1.0; 5]);
        assert!(lo.check(ObstacleKind::Hard).is_ok() && hi.check(ObstacleKind::Hard).is_ok());
        let m = params_at(safe_box(Some(SceneKind::Mixed)), [0.3; 5]);
        assert!(m.check(ObstacleKind::Soft).is_ok());
        for i in 0..50 {
            assert!(halton(i).iter().all(|x| (0.0..1.0).contains(x)));
        }
        assert_ne!(halton(1), halton(2));
    }

    /// A soft or mixed set slower than the paper's soft pace is infeasible
    /// and not flown (its flights would be wasted); a hard one never is.
    #[test]
    fn soft_sets_below_the_papers_pace_are_infeasible_and_not_flown() {
        let soft = Some(SceneKind::Soft);
        // The paper's soft set cruises at 2.9 × 0.7 × √(0.5/5) = 0.64 m/s.
        assert_eq!(pace_shortfall_mps(soft, &crate::params::EXAMPLE_SOFT), 0.0);
        // The set the search chose for the paper's scene 2 without the
        // bound: 2.9 × 0.87 × √(0.11/3.84) = 0.43 m/s.
        let slow = ImpedanceParams {
            mass: 3.84,
            stiffness: 0.11,
            damping: 1.67,
            force: 0.28,
            separation: 0.87,
        };
        let short = pace_shortfall_mps(Some(SceneKind::Mixed), &slow);
        assert!((short - (0.6 - 0.427)).abs() < 0.005, "{short}");
        assert_eq!(pace_shortfall_mps(Some(SceneKind::Hard), &slow), 0.0);
        let scene = crate::scene::Scene::from_json_str(
            r#"{"version": 1, "name": "open", "arena": {"min": [-2, -2], "max": [2, 2],
                "ceiling": 2.5}, "altitude": 1.0, "start": [-1.5, 0], "goal": [1.5, 0],
                "swarm": {"followers": 2}, "obstacles": []}"#,
            "open",
        )
        .expect("a valid scene");
        let e = evaluate_all(&scene, soft, &[slow], &[1], true);
        assert!(!e[0].feasible() && e[0].violation > 2.0, "{:?}", e[0]);
        assert!(e[0].sizes.iter().all(|s| s.flights == 0), "{:?}", e[0]);
    }

    #[test]
    fn soft_scores_prefer_clearance_and_hard_ones_a_tight_formation() {
        let base = SizeMetrics {
            min_clearance_soft_m: Some(0.4),
            formation_rms_m: 0.1,
            mean_time_to_goal_s: 10.0,
            ..SizeMetrics::default()
        };
        let wider = SizeMetrics {
            min_clearance_soft_m: Some(0.5),
            ..base
        };
        assert!(
            objective(Some(SceneKind::Soft), &[wider]) < objective(Some(SceneKind::Soft), &[base])
        );
        let tighter = SizeMetrics {
            formation_rms_m: 0.05,
            ..base
        };
        assert!(
            objective(Some(SceneKind::Hard), &[tighter])
                < objective(Some(SceneKind::Hard), &[base])
        );
    }
}
