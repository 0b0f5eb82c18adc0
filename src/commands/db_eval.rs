//! `db eval`: every labelled query retrieved both ways (hybrid, and the
//! paper's embedding-only nearest neighbour) from one embedding each, scored
//! by `rag::eval`; a table, or one JSON document with `--json`.

use crate::cli::GlobalArgs;
use crate::commands::common::{load_retriever, Query};
use crate::commands::db::EvalArgs;
use crate::error;
use crate::rag::eval::{self, Score};
use crate::rag::retrieve;
use anyhow::Context;
use serde::Serialize;

#[derive(Debug, Serialize)]
struct Miss {
    text: String,
    truth: String,
    chosen: String,
    query_features: crate::rag::query::QueryFeatures,
    #[serde(rename = "unsafe")]
    unsafe_: bool,
}

#[derive(Debug, Serialize)]
struct Report {
    cases_file: String,
    cases: usize,
    hybrid: Score,
    embedding_only: Score,
    misses: Vec<Miss>,
}

pub fn run(args: EvalArgs, global: &GlobalArgs) -> anyhow::Result<u8> {
    let origin = args.cases.display().to_string();
    let text = std::fs::read_to_string(&args.cases)
        .map_err(|e| error::input(anyhow::anyhow!("{origin}: cannot read the cases: {e}")))?;
    let cases = eval::parse_cases(&text, &origin).map_err(error::input)?;
    let r = load_retriever(global)?;
    let texts: Vec<&str> = cases.iter().map(|c| c.text.as_str()).collect();
    let vectors = r
        .embedder
        .embed_many(&texts)
        .map_err(error::input)
        .context("embedding the cases")?;
    let id = |i: usize| r.db.scenarios[i].id.clone();
    let (mut hybrid, mut plain) = (Score::default(), Score::default());
    let mut misses = Vec::new();
    for (c, v) in cases.iter().zip(&vectors) {
        let q = Query::text(c.text.clone()).features();
        let (h, _) =
            retrieve::retrieve_hybrid(&r.db, &r.index, &v.vector, &q, 1).map_err(error::input)?;
        let e = retrieve::retrieve(&r.db, &r.index, &v.vector, 1).map_err(error::input)?;
        let vh = eval::judge(&c.features, &r.db.scenarios[h.scenario].features);
        hybrid.add(vh);
        plain.add(eval::judge(
            &c.features,
            &r.db.scenarios[e.scenario].features,
        ));
        if !vh.exact {
            let truth =
                r.db.scenarios
                    .iter()
                    .find(|s| s.features == c.features)
                    .map_or_else(|| "(not in the database)".to_string(), |s| s.id.clone());
            misses.push(Miss {
                text: c.text.clone(),
                truth,
                chosen: id(h.scenario),
                query_features: q,
                unsafe_: vh.unsafe_,
            });
        }
    }
    let report = Report {
        cases_file: origin,
        cases: cases.len(),
        hybrid,
        embedding_only: plain,
        misses,
    };
    if global.json {
        println!("{}", serde_json::to_string(&report)?);
        return Ok(0);
    }
    println!("{} labelled queries ({})", report.cases, report.cases_file);
    println!(
        "{:<16} {:>14} {:>14} {:>8}",
        "retrieval", "exact", "kind right", "unsafe"
    );
    for (name, s) in [
        ("hybrid", &report.hybrid),
        ("embedding-only", &report.embedding_only),
    ] {
        println!(
            "{:<16} {:>5} ({:>5.1} %) {:>5} ({:>5.1} %) {:>8}",
            name,
            s.exact,
            100.0 * s.exact_rate,
            s.kind,
            100.0 * s.kind_rate,
            s.unsafe_
        );
    }
    if args.show_misses {
        for m in &report.misses {
            println!(
                "miss: {:?}\n      truth {}, chose {}{}; read {}",
                m.text,
                m.truth,
                m.chosen,
                if m.unsafe_ { " (UNSAFE)" } else { "" },
                serde_json::to_string(&m.query_features)?
            );
        }
    }
    Ok(0)
}
