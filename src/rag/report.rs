//! Where a mission's impedance parameters came from, as a value: retrieved
//! (the text that was embedded, what was seen, the nearest scenario, its
//! distance and parameters, the top matches) or given (a parameter file, a
//! scenario id of the database). Commands read its fields; its `Serialize` is
//! the `retrieval` JSON of docs/json.md, key for key and in the spec's order,
//! and JSON is made from it only where it is printed or written. Built from a
//! [`Retrieval`] and the database; no I/O, no embedding (that is the
//! command layer's `Retriever`).

use crate::describe::{Features, Observed};
use crate::params::ImpedanceParams;
use crate::rag::db::{Database, Scenario};
use crate::rag::hybrid::Choice;
use crate::rag::query::QueryFeatures;
use crate::rag::retrieve::Retrieval;
use serde::Serialize;

/// The parameters a mission flies and where they came from (the `retrieval`
/// object of `simulate`/`fly`; a [`Retrieved`] alone is `retrieve`'s JSON).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum RetrievalReport {
    /// `--params auto`: described, embedded, retrieved (no `source` key).
    Retrieved(Retrieved),
    /// `--params FILE|ID`: `{"source": "file"|"id", …}`.
    Given(Given),
}

/// The result of embedding a description and finding its nearest scenarios.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Retrieved {
    /// The text that was embedded.
    pub description: String,
    /// What was seen (ground truth or perception); absent for a typed text.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub observed: Option<Observed>,
    /// The nearest scenario.
    pub scenario: ScenarioRef,
    /// Squared L2 distance between unit embeddings (what FAISS IndexFlatL2
    /// reports). The index computes it in f32; it is widened here so the JSON
    /// prints the same digits it always has.
    pub distance: f64,
    /// The nearest scenario's parameters, checked by the guardrail.
    pub params: ImpedanceParams,
    /// The top-k scenarios, best first (the first is `scenario`).
    pub matches: Vec<MatchRef>,
    /// Hybrid retrieval only: the features read from the text (or taken
    /// from what was seen), 0–1 confidence, and why this scenario.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub query_features: Option<QueryFeatures>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub confidence: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

/// Parameters given instead of retrieved.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "source", rename_all = "lowercase")]
pub enum Given {
    /// A parameter file, named as the user gave it.
    File {
        file: String,
        params: ImpedanceParams,
    },
    /// A scenario of the database, by id.
    Id {
        scenario: ScenarioRef,
        params: ImpedanceParams,
    },
}

/// A scenario of the database as reports name it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScenarioRef {
    pub id: String,
    pub description: String,
    pub features: Features,
}

/// One of the top-k matches.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MatchRef {
    pub id: String,
    /// Squared L2 distance, as [`Retrieved::distance`].
    pub distance: f64,
}

impl From<&Scenario> for ScenarioRef {
    fn from(s: &Scenario) -> ScenarioRef {
        ScenarioRef {
            id: s.id.clone(),
            description: s.description.clone(),
            features: s.features,
        }
    }
}

impl Retrieved {
    /// Name the rows of `r` from the database it was retrieved from.
    pub fn new(
        db: &Database,
        description: String,
        observed: Option<Observed>,
        r: &Retrieval,
    ) -> Retrieved {
        Retrieved {
            description,
            observed,
            scenario: ScenarioRef::from(&db.scenarios[r.scenario]),
            distance: f64::from(r.distance),
            params: r.params,
            matches: r
                .matches
                .iter()
                .map(|m| MatchRef {
                    id: db.scenarios[m.index].id.clone(),
                    distance: f64::from(m.distance),
                })
                .collect(),
            query_features: None,
            confidence: None,
            reason: None,
        }
    }

    /// With what hybrid retrieval read and decided.
    pub fn with_hybrid(mut self, features: QueryFeatures, choice: &Choice) -> Retrieved {
        self.query_features = Some(features);
        self.confidence = Some(choice.confidence);
        self.reason = Some(choice.reason.clone());
        self
    }
}

impl Given {
    /// A scenario's own parameters, chosen by its id.
    pub fn scenario(s: &Scenario) -> Given {
        Given::Id {
            scenario: ScenarioRef::from(s),
            params: s.params,
        }
    }
}

impl RetrievalReport {
    /// The parameters to fly.
    pub fn params(&self) -> ImpedanceParams {
        match self {
            RetrievalReport::Retrieved(r) => r.params,
            RetrievalReport::Given(Given::File { params, .. } | Given::Id { params, .. }) => {
                *params
            }
        }
    }

    /// The scenario the parameters are from (None for a parameter file).
    pub fn scenario(&self) -> Option<&ScenarioRef> {
        match self {
            RetrievalReport::Retrieved(r) => Some(&r.scenario),
            RetrievalReport::Given(Given::Id { scenario, .. }) => Some(scenario),
            RetrievalReport::Given(Given::File { .. }) => None,
        }
    }
}

impl From<Retrieved> for RetrievalReport {
    fn from(r: Retrieved) -> RetrievalReport {
        RetrievalReport::Retrieved(r)
    }
}

impl From<Given> for RetrievalReport {
    fn from(g: Given) -> RetrievalReport {
        RetrievalReport::Given(g)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::describe::Spacing;
    use crate::params::{ObstacleKind, SceneKind, EXAMPLE_SOFT};
    use crate::rag::db::{EmbeddingInfo, Provenance};
    use crate::rag::retrieve::Match;
    use crate::scene::Obstacle;
    use serde_json::Value;

    fn features() -> Features {
        Features {
            kind: Some(SceneKind::Soft),
            before_gate: 2,
            after_gate: 0,
            spacing_before: Some(Spacing::Close),
            spacing_after: None,
            moving: false,
            moving_goal: false,
        }
    }

    fn scenario(id: &str) -> Scenario {
        Scenario {
            id: id.into(),
            description: format!("the {id} scenario"),
            features: features(),
            params: EXAMPLE_SOFT,
            scene: None,
            provenance: Provenance {
                method: "provisional".into(),
                followers: vec![],
                seeds: vec![],
                score: None,
                metrics: serde_json::Map::new(),
                note: None,
            },
            embedding: None,
        }
    }

    fn db() -> Database {
        Database {
            version: 1,
            embedding: EmbeddingInfo {
                model: "test".into(),
                dim: 384,
                model_sha256: String::new(),
            },
            scenarios: vec![scenario("soft-b2w-a0"), scenario("soft-b2c-a0")],
        }
    }

    fn retrieval() -> Retrieval {
        Retrieval {
            scenario: 1,
            distance: 0.0123,
            params: EXAMPLE_SOFT,
            matches: vec![
                Match {
                    index: 1,
                    distance: 0.0123,
                },
                Match {
                    index: 0,
                    distance: 0.2,
                },
            ],
        }
    }

    fn observed() -> Observed {
        let human = |x: f64, y: f64| Obstacle {
            kind: ObstacleKind::Soft,
            label: "human".into(),
            pos: [x, y],
            radius: 0.25,
            path: None,
        };
        Observed::new(features(), &[human(-0.4, 0.1), human(-0.4, -0.2)])
    }

    /// The keys of a JSON object, in order.
    fn keys(v: &Value) -> Vec<&str> {
        v.as_object()
            .expect("an object")
            .keys()
            .map(String::as_str)
            .collect()
    }

    const FEATURE_KEYS: [&str; 7] = [
        "kind",
        "before_gate",
        "after_gate",
        "spacing_before",
        "spacing_after",
        "moving",
        "moving_goal",
    ];

    /// `auto`: docs/json.md's example, key for key and in order
    /// (`moving_goal` is the one feature the database adds to the spec's).
    #[test]
    fn retrieved_serialises_as_the_spec_example() {
        let r = Retrieved::new(&db(), "two humans".into(), Some(observed()), &retrieval());
        let v = serde_json::to_value(RetrievalReport::from(r.clone())).unwrap();
        assert_eq!(
            keys(&v),
            [
                "description",
                "observed",
                "scenario",
                "distance",
                "params",
                "matches"
            ]
        );
        assert_eq!(v["description"], "two humans");
        let mut observed_keys = FEATURE_KEYS.to_vec();
        observed_keys.push("obstacles");
        assert_eq!(keys(&v["observed"]), observed_keys);
        assert_eq!(v["observed"]["kind"], "soft");
        assert_eq!(v["observed"]["spacing_before"], "close");
        assert_eq!(v["observed"]["spacing_after"], Value::Null);
        let o = &v["observed"]["obstacles"][0];
        assert_eq!(keys(o), ["kind", "label", "pos"]);
        assert_eq!(
            *o,
            serde_json::json!({"kind": "soft", "label": "human", "pos": [-0.4, 0.1]})
        );
        assert_eq!(keys(&v["scenario"]), ["id", "description", "features"]);
        assert_eq!(v["scenario"]["id"], "soft-b2c-a0");
        assert_eq!(keys(&v["scenario"]["features"]), FEATURE_KEYS);
        assert_eq!(
            keys(&v["params"]),
            ["mass", "stiffness", "damping", "force", "separation"]
        );
        let m = v["matches"].as_array().unwrap();
        assert_eq!(m.len(), 2);
        assert_eq!(keys(&m[0]), ["id", "distance"]);
        assert_eq!(
            (m[0]["id"].as_str(), m[1]["id"].as_str()),
            (Some("soft-b2c-a0"), Some("soft-b2w-a0"))
        );
        // The distance prints the f32's value widened to f64, as before.
        assert_eq!(v["distance"], serde_json::json!(0.0123f32));
        assert_eq!(m[1]["distance"], serde_json::json!(0.2f32));
        // Printing the value and printing the struct give the same bytes.
        assert_eq!(serde_json::to_string(&r).unwrap(), v.to_string());
    }

    /// `--text`: no `observed` key at all.
    #[test]
    fn a_text_query_has_no_observed() {
        let r = Retrieved::new(&db(), "q".into(), None, &retrieval());
        let v = serde_json::to_value(&r).unwrap();
        assert_eq!(
            keys(&v),
            ["description", "scenario", "distance", "params", "matches"]
        );
    }

    #[test]
    fn a_file_serialises_as_source_file() {
        let g = RetrievalReport::from(Given::File {
            file: "p.json".into(),
            params: EXAMPLE_SOFT,
        });
        let v = serde_json::to_value(&g).unwrap();
        assert_eq!(keys(&v), ["source", "file", "params"]);
        assert_eq!(v["source"], "file");
        assert_eq!(v["file"], "p.json");
        assert_eq!(v["params"], serde_json::to_value(EXAMPLE_SOFT).unwrap());
        assert_eq!(g.params(), EXAMPLE_SOFT);
        assert!(g.scenario().is_none());
    }

    #[test]
    fn an_id_serialises_as_source_id() {
        let d = db();
        let g = RetrievalReport::from(Given::scenario(&d.scenarios[0]));
        let v = serde_json::to_value(&g).unwrap();
        assert_eq!(keys(&v), ["source", "scenario", "params"]);
        assert_eq!(v["source"], "id");
        assert_eq!(keys(&v["scenario"]), ["id", "description", "features"]);
        assert_eq!(v["scenario"]["id"], "soft-b2w-a0");
        assert_eq!(g.scenario().map(|s| s.id.as_str()), Some("soft-b2w-a0"));
        assert_eq!(g.params(), EXAMPLE_SOFT);
    }
}
