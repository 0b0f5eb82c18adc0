//! Clauses: the words cut at punctuation and at the words that join
//! clauses ("and", "but", "while" …), each with how it ends (`Cut`: joined
//! to the next, a heading's colon, or other). Only where to cut: what a
//! clause says is read by `parse` and the stages it calls on each clause.

/// How a clause ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Cut {
    /// A conjunction ("and", "plus", "with") joins it to the next.
    Joined,
    /// A colon: it heads what follows ("Humans detected: 1", "After the gate:").
    Colon,
    Other,
}

/// Clauses: cut at punctuation and at words that join clauses; each with
/// how it ends. "between the start and the gate" is one place, not two
/// clauses: an "and" right after "between" and a place is kept. An opening
/// parenthesis does not cut: what it holds says more about the words before
/// it ("a tripod (before the gate)"), unless it holds a count ("Humans
/// (2)"); the closing one does.
pub(super) fn split_clauses(words: &[String]) -> Vec<(Vec<String>, Cut)> {
    let mut out = Vec::new();
    let mut cur: Vec<String> = Vec::new();
    for (k, w) in words.iter().enumerate() {
        // "Humans (2)": a count in parentheses is a clause of its own, read
        // as the count of the noun before it.
        let paren_count = w == "("
            && words
                .get(k + 1)
                .is_some_and(|n| super::nouns::number(n).is_some());
        let joins = matches!(w.as_str(), "and" | "plus" | "with" | "alongside");
        let between = w == "and"
            && cur.len() >= 2
            && cur[cur.len().saturating_sub(4)..cur.len() - 1]
                .iter()
                .any(|p| p == "between");
        let cut = paren_count
            || !between
                && (joins
                    || matches!(
                        w.as_str(),
                        "." | ","
                            | ";"
                            | ":"
                            | "!"
                            | "?"
                            | ")"
                            | "/"
                            | "\n"
                            | "but"
                            | "while"
                            | "whereas"
                            | "then"
                            | "also"
                            | "whilst"
                            | "except"
                            | "although"
                            | "though"
                    ));
        if cut {
            if !cur.is_empty() {
                let how = if joins {
                    Cut::Joined
                } else if w == ":" {
                    Cut::Colon
                } else {
                    Cut::Other
                };
                out.push((std::mem::take(&mut cur), how));
            }
        } else {
            cur.push(w.clone());
        }
    }
    if !cur.is_empty() {
        out.push((cur, Cut::Other));
    }
    out
}
