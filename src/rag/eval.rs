//! Retrieval accuracy on a labelled set (`db eval`): the case file (JSON
//! Lines: `{"text": …, "features": {…}, "note": …}`, the features a person
//! gave the text) and the scores — exact (the chosen scenario has exactly
//! the true features), kind right, and unsafe (people in the scene, a hard
//! scenario's stiff parameters chosen). Pure: the choices come in.

use crate::describe::Features;
use crate::params::SceneKind;
use serde::{Deserialize, Serialize};

/// One labelled query.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    pub text: String,
    pub features: Features,
    #[serde(default)]
    pub note: Option<String>,
}

/// A case file that cannot be read.
#[derive(Debug, thiserror::Error)]
#[error("{origin}:{line}: {message}")]
pub struct CaseError {
    pub origin: String,
    pub line: usize,
    pub message: String,
}

/// Parse a case file; blank lines and lines starting with `#` are skipped.
pub fn parse_cases(text: &str, origin: &str) -> Result<Vec<Case>, CaseError> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let l = line.trim();
        if l.is_empty() || l.starts_with('#') {
            continue;
        }
        let err = |message: String| CaseError {
            origin: origin.into(),
            line: i + 1,
            message,
        };
        let c: Case = serde_json::from_str(l).map_err(|e| err(e.to_string()))?;
        if c.text.trim().is_empty() {
            return Err(err("\"text\" is empty".into()));
        }
        out.push(c);
    }
    if out.is_empty() {
        return Err(CaseError {
            origin: origin.into(),
            line: 0,
            message: "holds no case".into(),
        });
    }
    Ok(out)
}

/// How one way of retrieving scored over the cases.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Score {
    pub cases: usize,
    /// The chosen scenario has exactly the case's features.
    pub exact: usize,
    /// The chosen scenario's kind is the case's.
    pub kind: usize,
    /// A scene with people given a hard scenario.
    #[serde(rename = "unsafe")]
    pub unsafe_: usize,
    pub exact_rate: f64,
    pub kind_rate: f64,
}

/// What a case's chosen scenario was judged.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Verdict {
    pub exact: bool,
    pub kind: bool,
    pub unsafe_: bool,
}

/// Judge a chosen scenario's features against the truth.
pub fn judge(truth: &Features, chosen: &Features) -> Verdict {
    let people = matches!(truth.kind, Some(SceneKind::Soft | SceneKind::Mixed));
    Verdict {
        exact: truth == chosen,
        kind: truth.kind == chosen.kind,
        unsafe_: people && chosen.kind == Some(SceneKind::Hard),
    }
}

impl Score {
    pub fn add(&mut self, v: Verdict) {
        self.cases += 1;
        self.exact += usize::from(v.exact);
        self.kind += usize::from(v.kind);
        self.unsafe_ += usize::from(v.unsafe_);
        let n = self.cases as f64;
        self.exact_rate = self.exact as f64 / n;
        self.kind_rate = self.kind as f64 / n;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cases_parse_and_bad_lines_are_named() {
        let ok = r#"{"text": "a man before the gate", "features": {"kind": "soft", "before_gate": 1, "after_gate": 0, "spacing_before": null, "spacing_after": null, "moving": false}}
# a comment

{"text": "x", "features": {"kind": "hard", "before_gate": 0, "after_gate": 1, "spacing_before": null, "spacing_after": null, "moving": false, "moving_goal": false}, "note": "t"}"#;
        assert_eq!(parse_cases(ok, "c").unwrap().len(), 2);
        let e = parse_cases("{\"text\": \"\"}\n", "c.jsonl").unwrap_err();
        assert_eq!(e.line, 1);
        assert!(e.to_string().starts_with("c.jsonl:1:"));
        assert!(parse_cases("\n\n", "c").is_err());
    }

    #[test]
    fn a_hard_choice_for_people_is_unsafe() {
        let soft = Features {
            kind: Some(SceneKind::Soft),
            before_gate: 1,
            after_gate: 0,
            spacing_before: None,
            spacing_after: None,
            moving: false,
            moving_goal: false,
        };
        let hard = Features {
            kind: Some(SceneKind::Hard),
            ..soft
        };
        let v = judge(&soft, &hard);
        assert!(v.unsafe_ && !v.kind && !v.exact);
        let v = judge(&hard, &soft);
        assert!(!v.unsafe_ && !v.kind);
        let mut s = Score::default();
        s.add(judge(&soft, &soft));
        s.add(v);
        assert_eq!((s.cases, s.exact, s.kind, s.unsafe_), (2, 1, 1, 0));
        assert_eq!(s.exact_rate, 0.5);
    }
}
