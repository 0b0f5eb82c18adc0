//! Hybrid retrieval: the paper's embedding nearest neighbour, re-ranked by
//! the features the query states (`query`). Each scenario gets a penalty
//! for every stated feature it contradicts (weights below, in one place);
//! the smallest penalty wins and the embedding distance breaks ties. Then
//! the safety rule: a query that names people never gets a hard scenario's
//! stiff parameters, and where the best candidates tie across kinds the
//! softer one is taken; the reason says so. Pure: the embedding distances
//! come in, the choice goes out.

use crate::describe::Features;
use crate::params::SceneKind;
use crate::rag::db::Database;
use crate::rag::query::QueryFeatures;
use crate::rag::retrieve::Match;

/// Penalty for a stated kind the scenario does not have.
pub const KIND_PENALTY: f64 = 3.0;
/// Per obstacle of difference in a stated count on one side of the gate.
pub const COUNT_PENALTY: f64 = 2.0;
/// Per obstacle of difference in a stated total (sides not both known).
pub const TOTAL_PENALTY: f64 = 1.0;
/// A stated spacing the scenario's side (of two) does not have.
pub const SPACING_PENALTY: f64 = 1.0;
/// Stated motion (of the obstacles, of the goal) the scenario contradicts.
pub const MOTION_PENALTY: f64 = 2.0;
/// Motion the text does not mention: a static scene is the likelier reading.
pub const UNSTATED_MOTION_PENALTY: f64 = 0.5;
/// Per obstacle on a side the text does not mention while it counts the
/// other ("one human before the gate"): an empty side is the likelier
/// reading.
pub const UNSTATED_SIDE_PENALTY: f64 = 0.5;
/// A hard scenario for a text that names people: never chosen while any
/// other is left (the safety rule).
pub const UNSAFE_PENALTY: f64 = 100.0;

/// What hybrid retrieval chose and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Choice {
    /// Every scenario, best first: (row, penalty, embedding distance).
    pub ranked: Vec<(usize, f64, f32)>,
    /// 0–1: how much the text said (kind and both sides) × how well the
    /// best scenario fits it × whether it stands alone at its penalty.
    pub confidence: f64,
    /// One line: why this scenario, and whether the safety rule acted.
    pub reason: String,
}

/// The penalty of scenario features `s` against the query `q`.
pub fn penalty(q: &QueryFeatures, s: &Features) -> f64 {
    let mut p = 0.0;
    if let (Some(k), Some(sk)) = (q.kind, s.kind) {
        if k != sk {
            p += KIND_PENALTY;
        }
    }
    let diff = |a: u32, b: u32| f64::from(a.abs_diff(b));
    if let Some(b) = q.before_gate {
        p += COUNT_PENALTY * diff(b, s.before_gate);
    }
    if let Some(a) = q.after_gate {
        p += COUNT_PENALTY * diff(a, s.after_gate);
    }
    if q.total.is_none() {
        match (q.before_gate, q.after_gate) {
            (Some(_), None) => p += UNSTATED_SIDE_PENALTY * f64::from(s.after_gate),
            (None, Some(_)) => p += UNSTATED_SIDE_PENALTY * f64::from(s.before_gate),
            _ => {}
        }
    }
    if let (Some(t), true) = (q.total, q.before_gate.is_none() || q.after_gate.is_none()) {
        p += TOTAL_PENALTY * diff(t, s.before_gate + s.after_gate);
    }
    for (qs, ss) in [
        (q.spacing_before, s.spacing_before),
        (q.spacing_after, s.spacing_after),
    ] {
        if let (Some(a), Some(b)) = (qs, ss) {
            if a != b {
                p += SPACING_PENALTY;
            }
        }
    }
    for (qm, sm) in [(q.moving, s.moving), (q.moving_goal, s.moving_goal)] {
        p += match qm {
            Some(m) if m != sm => MOTION_PENALTY,
            None if sm => UNSTATED_MOTION_PENALTY,
            _ => 0.0,
        };
    }
    if q.people && s.kind == Some(SceneKind::Hard) {
        p += UNSAFE_PENALTY;
    }
    p
}

/// Rank every scenario of `db` for the query: `embedded` holds the embedding
/// distance of every row (any order).
pub fn choose(db: &Database, q: &QueryFeatures, embedded: &[Match]) -> Choice {
    let mut ranked: Vec<(usize, f64, f32)> = embedded
        .iter()
        .filter(|m| m.index < db.scenarios.len())
        .map(|m| {
            (
                m.index,
                penalty(q, &db.scenarios[m.index].features),
                m.distance,
            )
        })
        .collect();
    ranked.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.2.total_cmp(&b.2)));
    let Some(&(best, best_p, _)) = ranked.first() else {
        return Choice {
            ranked,
            confidence: 0.0,
            reason: "no scenario to choose from".into(),
        };
    };
    let kind_of = |i: usize| db.scenarios[i].features.kind;
    let tied: Vec<usize> = ranked
        .iter()
        .take_while(|r| r.1 == best_p)
        .map(|r| r.0)
        .collect();
    let mut safety = None;
    // Tied across kinds: the softer candidate (soft, then mixed) goes first.
    if tied.iter().any(|&i| kind_of(i) == Some(SceneKind::Hard))
        && tied.iter().any(|&i| kind_of(i) != Some(SceneKind::Hard))
        && kind_of(best) == Some(SceneKind::Hard)
    {
        if let Some(pos) = ranked
            .iter()
            .position(|r| r.1 == best_p && kind_of(r.0) != Some(SceneKind::Hard))
        {
            let soft = ranked.remove(pos);
            safety = Some(format!(
                "ambiguous between kinds: the softer {} instead of {}",
                db.scenarios[soft.0].id, db.scenarios[best].id
            ));
            ranked.insert(0, soft);
        }
    }
    let chosen = ranked[0].0;
    if q.people && kind_of(chosen) == Some(SceneKind::Hard) {
        // Only hard scenarios in the database: nothing softer to give.
        safety = Some("the text names people but the database has no soft scenario".into());
    } else if q.people {
        let nearest = embedded
            .iter()
            .min_by(|a, b| a.distance.total_cmp(&b.distance))
            .map(|m| m.index);
        if let Some(n) = nearest.filter(|&n| kind_of(n) == Some(SceneKind::Hard)) {
            safety = Some(format!(
                "the text names people, so not the embedding's nearest, {} (hard)",
                db.scenarios[n].id
            ));
        }
    }
    let alone = tied.len() == 1;
    let coverage = f64::from(q.known_core()) / 3.0;
    let fit = (-best_p / 2.0).exp();
    let confidence = (coverage * fit * if alone { 1.0 } else { 0.6 }).clamp(0.0, 1.0);
    let what = if best_p == 0.0 && q.known_core() == 3 {
        "every stated feature matches".to_string()
    } else if best_p == 0.0 {
        format!(
            "no stated feature contradicted ({} of kind, before, after stated)",
            q.known_core()
        )
    } else {
        format!("closest to the stated features (penalty {best_p:.1})")
    };
    let tie = if alone {
        String::new()
    } else {
        format!(", nearest embedding of {} candidates", tied.len())
    };
    let reason = match safety {
        Some(s) => format!("{what}{tie}; safety: {s}"),
        None => format!("{what}{tie}"),
    };
    Choice {
        ranked,
        confidence,
        reason,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::describe::Spacing;

    fn feat(kind: SceneKind, b: u32, a: u32) -> Features {
        Features {
            kind: Some(kind),
            before_gate: b,
            after_gate: a,
            spacing_before: None,
            spacing_after: None,
            moving: false,
            moving_goal: false,
        }
    }

    #[test]
    fn stated_features_outweigh_the_embedding() {
        let q = QueryFeatures {
            kind: Some(SceneKind::Soft),
            before_gate: Some(2),
            after_gate: Some(0),
            spacing_before: Some(Spacing::Close),
            ..QueryFeatures::default()
        };
        let mut s = feat(SceneKind::Soft, 2, 0);
        s.spacing_before = Some(Spacing::Close);
        assert_eq!(penalty(&q, &s), 0.0);
        s.spacing_before = Some(Spacing::Wide);
        assert_eq!(penalty(&q, &s), SPACING_PENALTY);
        assert_eq!(
            penalty(&q, &feat(SceneKind::Soft, 1, 1)),
            4.0 * COUNT_PENALTY / 2.0
        );
        let people = QueryFeatures {
            people: true,
            ..QueryFeatures::default()
        };
        assert!(penalty(&people, &feat(SceneKind::Hard, 1, 0)) >= UNSAFE_PENALTY);
        // Unstated motion leans static.
        let mut m = feat(SceneKind::Soft, 1, 0);
        m.moving = true;
        assert_eq!(
            penalty(&QueryFeatures::default(), &m),
            UNSTATED_MOTION_PENALTY
        );
    }
}
