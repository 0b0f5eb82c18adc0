//! Nearest-neighbour search over the scenario embeddings and the guardrail on
//! what it returns. Exact brute force by squared L2 between unit vectors (what
//! FAISS IndexFlatL2 reports), exact at any size; ties go to the earlier
//! scenario. Hybrid retrieval re-ranks the same distances by the query's
//! stated features (`hybrid`). The parameters of the match are checked
//! against the safe range of the scenario's kind before anyone prints or
//! flies them. Pure.

use crate::params::{ImpedanceParams, RangeError};
use crate::rag::db::Database;
use crate::rag::embed::EMBEDDING_DIM;
use crate::rag::hybrid::{self, Choice};
use crate::rag::query::QueryFeatures;

/// Row-major matrix of unit embeddings, one row per scenario.
#[derive(Debug, Clone)]
pub struct Index {
    data: Vec<f32>,
}

/// One search hit: the row and its squared L2 distance to the query.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Match {
    pub index: usize,
    pub distance: f32,
}

/// What retrieval returns: the best scenario, its distance and checked
/// parameters, and the top-k matches.
#[derive(Debug, Clone, PartialEq)]
pub struct Retrieval {
    pub scenario: usize,
    pub distance: f32,
    pub params: ImpedanceParams,
    pub matches: Vec<Match>,
}

#[derive(Debug, thiserror::Error)]
pub enum RetrieveError {
    #[error("the query embedding has {0} numbers, expected {EMBEDDING_DIM}")]
    QueryDim(usize),
    #[error("the query embedding is not finite")]
    QueryNotFinite,
    #[error("the index is empty")]
    Empty,
    #[error("scenario {id}: refusing its parameters")]
    Guardrail {
        id: String,
        #[source]
        source: RangeError,
    },
}

impl Index {
    /// Build from rows of length [`EMBEDDING_DIM`] (callers validated them).
    pub fn from_rows<'a>(rows: impl IntoIterator<Item = &'a [f32]>) -> Index {
        let mut data = Vec::new();
        for r in rows {
            debug_assert_eq!(r.len(), EMBEDDING_DIM);
            data.extend_from_slice(r);
        }
        Index { data }
    }

    pub fn len(&self) -> usize {
        self.data.len() / EMBEDDING_DIM
    }

    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    pub fn row(&self, i: usize) -> &[f32] {
        &self.data[i * EMBEDDING_DIM..(i + 1) * EMBEDDING_DIM]
    }

    /// The `k` nearest rows by squared L2, nearest first (k clipped to the size).
    pub fn search(&self, query: &[f32], k: usize) -> Result<Vec<Match>, RetrieveError> {
        if query.len() != EMBEDDING_DIM {
            return Err(RetrieveError::QueryDim(query.len()));
        }
        if !query.iter().all(|v| v.is_finite()) {
            return Err(RetrieveError::QueryNotFinite);
        }
        if self.is_empty() {
            return Err(RetrieveError::Empty);
        }
        let mut all: Vec<Match> = self
            .data
            .chunks_exact(EMBEDDING_DIM)
            .enumerate()
            .map(|(index, row)| Match {
                index,
                distance: squared_l2(row, query),
            })
            .collect();
        // Stable sort: equal distances keep database order.
        all.sort_by(|a, b| a.distance.total_cmp(&b.distance));
        all.truncate(k.max(1));
        Ok(all)
    }
}

/// Squared Euclidean distance, accumulated in f64 for stability.
pub fn squared_l2(a: &[f32], b: &[f32]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| {
            let d = f64::from(*x) - f64::from(*y);
            d * d
        })
        .sum::<f64>() as f32
}

/// Search and apply the guardrail to the nearest scenario's parameters
/// (the paper's plain nearest neighbour).
pub fn retrieve(
    db: &Database,
    index: &Index,
    query: &[f32],
    top_k: usize,
) -> Result<Retrieval, RetrieveError> {
    let matches = index.search(query, top_k)?;
    checked(db, matches)
}

/// Hybrid retrieval: every scenario's embedding distance, re-ranked by the
/// features the query states (`hybrid::choose`), the guardrail on the
/// chosen one; the top `top_k` of the hybrid ranking are the matches.
pub fn retrieve_hybrid(
    db: &Database,
    index: &Index,
    query: &[f32],
    features: &QueryFeatures,
    top_k: usize,
) -> Result<(Retrieval, Choice), RetrieveError> {
    let all = index.search(query, index.len())?;
    let choice = hybrid::choose(db, features, &all);
    let matches: Vec<Match> = choice
        .ranked
        .iter()
        .take(top_k.max(1))
        .map(|&(index, _, distance)| Match { index, distance })
        .collect();
    if matches.is_empty() {
        return Err(RetrieveError::Empty);
    }
    Ok((checked(db, matches)?, choice))
}

/// The first of `matches` (non-empty) with its parameters checked.
fn checked(db: &Database, matches: Vec<Match>) -> Result<Retrieval, RetrieveError> {
    let best = *matches.first().ok_or(RetrieveError::Empty)?;
    let scenario = db.scenarios.get(best.index).ok_or(RetrieveError::Empty)?;
    // Validated on load, checked again here: nothing unchecked is ever flown.
    let kind = scenario
        .features
        .kind
        .map(|k| k.range_kind())
        .unwrap_or(crate::params::ObstacleKind::Soft);
    scenario
        .params
        .check(kind)
        .map_err(|source| RetrieveError::Guardrail {
            id: scenario.id.clone(),
            source,
        })?;
    Ok(Retrieval {
        scenario: best.index,
        distance: best.distance,
        params: scenario.params,
        matches,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn unit(seed: u64) -> Vec<f32> {
        let mut x = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
        let mut v: Vec<f32> = (0..EMBEDDING_DIM)
            .map(|_| {
                x = x
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((x >> 33) as f32 / (1u64 << 31) as f32) - 0.5
            })
            .collect();
        let n = v.iter().map(|a| a * a).sum::<f32>().sqrt();
        v.iter_mut().for_each(|a| *a /= n);
        v
    }

    #[test]
    fn finds_itself_first_at_zero() {
        let rows: Vec<Vec<f32>> = (0..40).map(unit).collect();
        let index = Index::from_rows(rows.iter().map(|r| r.as_slice()));
        for (i, r) in rows.iter().enumerate() {
            let m = index.search(r, 3).unwrap();
            assert_eq!(m[0].index, i);
            assert!(m[0].distance < 1e-10);
            assert!(m[1].distance >= m[0].distance && m[2].distance >= m[1].distance);
        }
        assert!(matches!(
            index.search(&[0.0; 3], 1),
            Err(RetrieveError::QueryDim(3))
        ));
        let mut nan = rows[0].clone();
        nan[5] = f32::NAN;
        assert!(matches!(
            index.search(&nan, 1),
            Err(RetrieveError::QueryNotFinite)
        ));
    }

    proptest! {
        /// Brute force agrees with a direct argmin for any database size.
        #[test]
        fn search_is_exact(n in 1usize..300, q in 0u64..1000, k in 1usize..10) {
            let rows: Vec<Vec<f32>> = (0..n as u64).map(|i| unit(i + 7)).collect();
            let index = Index::from_rows(rows.iter().map(|r| r.as_slice()));
            let query = unit(q + 100_000);
            let m = index.search(&query, k).unwrap();
            prop_assert_eq!(m.len(), k.min(n));
            let best = (0..n)
                .min_by(|&a, &b| squared_l2(&rows[a], &query).total_cmp(&squared_l2(&rows[b], &query)))
                .unwrap();
            prop_assert_eq!(m[0].index, best);
        }
    }
}
