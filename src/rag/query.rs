//! What a query's text says about the scene, read by rules, not by a model:
//! counts (digits and words), people and stands under their many names, the
//! side of the gate (before / in front of / past / beyond …), spacing words,
//! negation ("none before it", "nobody past the gate"), walking or moving
//! obstacles and a moving goal. Sentence embeddings are weak at exactly
//! these; hybrid retrieval (`hybrid`) ranks the scenarios by them first. A
//! field is None where the text says nothing about it. Pure, total: any
//! text gives an answer, never a panic.
//!
//! The text is cut into clauses (at punctuation and at "and", "but",
//! "while" …). In each clause a count (a digit, a number word, "a", "a pair
//! of", "no" …) before a noun (a person's or a stand's name, or "obstacle")
//! makes a group; a side word puts the clause's groups on that side of the
//! gate. A clause with a side but no noun of its own ("and one after it",
//! "both before the gate") takes the noun of the clause before it, or
//! places the groups that had no side yet.

use crate::describe::{Features, Spacing};
use crate::params::SceneKind;
use serde::Serialize;

/// The scene as a query describes it (or as perception saw it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct QueryFeatures {
    pub kind: Option<SceneKind>,
    pub before_gate: Option<u32>,
    pub after_gate: Option<u32>,
    /// How many obstacles in all, where the sides are not both known.
    pub total: Option<u32>,
    pub spacing_before: Option<Spacing>,
    pub spacing_after: Option<Spacing>,
    pub moving: Option<bool>,
    pub moving_goal: Option<bool>,
    /// The text names at least one person who is there (not "no people"):
    /// the safety rule then never gives stiff parameters.
    pub people: bool,
}

impl QueryFeatures {
    /// Features known exactly (a scene's ground truth, or perception).
    pub fn exact(f: &Features) -> QueryFeatures {
        QueryFeatures {
            kind: f.kind,
            before_gate: Some(f.before_gate),
            after_gate: Some(f.after_gate),
            total: Some(f.before_gate + f.after_gate),
            spacing_before: f.spacing_before,
            spacing_after: f.spacing_after,
            moving: Some(f.moving),
            moving_goal: Some(f.moving_goal),
            people: matches!(f.kind, Some(SceneKind::Soft | SceneKind::Mixed)),
        }
    }

    /// How many of kind, before and after the text determined (0–3).
    pub fn known_core(&self) -> u32 {
        u32::from(self.kind.is_some())
            + u32::from(self.before_gate.is_some())
            + u32::from(self.after_gate.is_some())
    }
}

/// What a noun names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Noun {
    Person,
    Stand,
    /// "obstacle", "object", "thing": a count without a kind.
    Generic,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Side {
    Before,
    After,
    /// "on each side of the gate", "both sides".
    Both,
}

impl Side {
    /// Does this side count toward `s` (Before or After)?
    fn covers(self, s: Side) -> bool {
        self == s || self == Side::Both
    }
}

/// One counted group: "2 tripods", "nobody", "a man".
#[derive(Debug, Clone, Copy)]
struct Group {
    noun: Noun,
    count: u32,
    side: Option<Side>,
    /// Counted from a plural alone ("people before the gate": two); a
    /// counted group on the same side replaces it.
    guess: bool,
}

/// Everything read so far.
#[derive(Debug, Default)]
struct Reading {
    groups: Vec<Group>,
    /// Sides said to hold nothing ("none before it", "the far side is clear").
    empty_sides: Vec<Side>,
    people_absent: bool,
    kind_hint: Option<SceneKind>,
    spacing: Vec<(Option<Side>, Spacing)>,
    moving: Option<bool>,
    moving_goal: Option<bool>,
    last_noun: Option<Noun>,
    last_side: Option<Side>,
    /// A clause that was only a side ("near side:", "once you're through,"):
    /// the next clause with no side of its own is on it.
    pending_side: Option<Side>,
}

impl Reading {
    /// "Both are before the gate": the groups counted so far go on side
    /// `s` when none has a side yet (otherwise the unplaced ones are totals,
    /// as in "three stands: one before the gate, two after it").
    fn place(&mut self, s: Side) {
        if self.groups.iter().all(|g| g.side.is_none()) {
            for g in self.groups.iter_mut() {
                g.side = Some(s);
            }
        }
    }
}

/// Read the features a query's text states.
pub fn parse(text: &str) -> QueryFeatures {
    let words = tokenize(text);
    let mut r = Reading::default();
    let mut prev_joined_unsided: Option<usize> = None;
    for (clause, joined) in split_clauses(&words) {
        let c: Vec<&str> = clause.iter().map(String::as_str).collect();
        let own_side = side_of(&c);
        let side = own_side.or(r.pending_side);
        let first_new = r.groups.len();
        let mut nouns_here = false;
        let mut referential = false;
        let mut negated = false;
        for (i, w) in c.iter().enumerate() {
            if let Some(h) = kind_word(&c, i) {
                r.kind_hint = Some(merge_kind(r.kind_hint, h));
            }
            if matches!(
                *w,
                "both" | "all" | "they" | "them" | "these" | "those" | "each"
            ) {
                referential = true;
            }
            if is_negation(&c, i) {
                negated = true;
            }
            if matches!(*w, "nobody" | "noone") {
                r.people_absent = true;
                if let Some(s) = side {
                    r.groups.push(Group {
                        noun: Noun::Person,
                        count: 0,
                        side: Some(s),
                        guess: false,
                    });
                }
                nouns_here = true;
                continue;
            }
            if matches!(*w, "someone" | "somebody") {
                r.groups.push(Group {
                    noun: Noun::Person,
                    count: 1,
                    side,
                    guess: false,
                });
                nouns_here = true;
                r.last_noun = Some(Noun::Person);
                continue;
            }
            let Some((noun, plural)) = noun_at(&c, i) else {
                continue;
            };
            nouns_here = true;
            r.last_noun = Some(noun);
            match count_before(&c, i) {
                Some(Count::N(n)) => {
                    if n == 0 && noun == Noun::Person {
                        r.people_absent = true;
                    }
                    if n > 0 || side.is_some() {
                        r.groups.push(Group {
                            noun,
                            count: n,
                            side,
                            guess: false,
                        });
                    } else if noun == Noun::Generic {
                        // "no obstacles" with no side: an empty room.
                        r.empty_sides.push(Side::Both);
                    }
                }
                Some(Count::Referential) => {
                    referential = true;
                    // "all tripods", "the obstacles are humans": what the
                    // bare counts were.
                    if noun != Noun::Generic {
                        for g in r.groups.iter_mut().filter(|g| g.noun == Noun::Generic) {
                            g.noun = noun;
                        }
                    }
                }
                None if plural => {
                    // "people before the gate": some (the database holds at
                    // most two a side).
                    if !referential {
                        r.groups.push(Group {
                            noun,
                            count: 2,
                            side,
                            guess: false,
                        });
                    }
                }
                None => {
                    // "tripod on a wheeled base": one.
                    if !r.groups.iter().any(|g| g.noun == noun && g.count > 0) {
                        r.groups.push(Group {
                            noun,
                            count: 1,
                            side,
                            guess: false,
                        });
                    }
                }
            }
        }
        let counted_here = r.groups.len() > first_new;
        if !nouns_here {
            // "and one after it", "two past the gate": the last noun again.
            let bare = (0..c.len()).find_map(|i| bare_count(&c, i));
            match (bare, side) {
                (Some(n), Some(s)) if n > 0 => r.groups.push(Group {
                    noun: r.last_noun.unwrap_or(Noun::Generic),
                    count: n,
                    side: Some(s),
                    guess: false,
                }),
                (Some(n), None) if n > 0 && r.last_noun.is_some() => r.groups.push(Group {
                    noun: r.last_noun.unwrap_or(Noun::Generic),
                    count: n,
                    side: None,
                    guess: false,
                }),
                (Some(0), Some(s)) => r.empty_sides.push(s),
                (None, Some(s)) if negated => r.empty_sides.push(s),
                (None, Some(s)) if own_side.is_some() => {
                    r.place(s);
                    // A side alone ("near side:"): the next clause is on it.
                    if c.len() <= 4 && !referential {
                        r.pending_side = Some(s);
                    }
                }
                _ => {}
            }
        } else if let Some(s) = side {
            if referential || !counted_here {
                r.place(s);
            }
            // "a man and a woman before the gate": the groups of the clause
            // joined to this one by "and" share its side.
            if let Some(from) = prev_joined_unsided.filter(|_| own_side.is_some()) {
                for g in r.groups[from..first_new].iter_mut() {
                    if g.side.is_none() {
                        g.side = Some(s);
                    }
                }
            }
        }
        if nouns_here || r.groups.len() > first_new {
            r.pending_side = None;
        }
        if let Some(sp) = spacing_of(&c) {
            let at = side.or(if nouns_here || referential {
                None
            } else {
                r.last_side
            });
            r.spacing.push((at, sp));
        }
        if let Some(m) = motion_of(&c) {
            let goal = c
                .iter()
                .any(|w| matches!(*w, "goal" | "target" | "destination" | "endpoint"));
            let obstacles_named = (0..c.len()).any(|i| noun_at(&c, i).is_some())
                || c.iter().any(|w| {
                    matches!(
                        *w,
                        "they"
                            | "them"
                            | "both"
                            | "someone"
                            | "somebody"
                            | "everyone"
                            | "nothing"
                            | "nobody"
                            | "noone"
                    )
                });
            if goal && !obstacles_named {
                r.moving_goal = Some(m || r.moving_goal.unwrap_or(false));
            } else {
                r.moving = Some(m || r.moving.unwrap_or(false));
            }
        }
        if side.is_some() {
            r.last_side = side;
        }
        prev_joined_unsided = (joined && counted_here && side.is_none()).then_some(first_new);
    }
    resolve(&r)
}

/// From what was read to the features.
fn resolve(r: &Reading) -> QueryFeatures {
    // A guessed count gives way to a counted group on the same side.
    let counted = |side: Option<Side>| {
        r.groups.iter().any(|g| {
            !g.guess
                && match (g.side, side) {
                    (Some(a), Some(b)) => a.covers(b) || b.covers(a),
                    (a, b) => a == b,
                }
        })
    };
    let groups: Vec<Group> = r
        .groups
        .iter()
        .filter(|g| !(g.guess && counted(g.side)))
        .copied()
        .collect();
    let groups = &groups;
    let on = |side: Side| -> u32 {
        groups
            .iter()
            .filter(|g| g.side.is_some_and(|s| s.covers(side)))
            .map(|g| g.count)
            .sum()
    };
    let said = |side: Side| {
        groups
            .iter()
            .any(|g| g.side.is_some_and(|s| s.covers(side)))
            || r.empty_sides.iter().any(|s| s.covers(side))
    };
    let mut before = said(Side::Before).then(|| on(Side::Before));
    let mut after = said(Side::After).then(|| on(Side::After));
    // Groups with no side are totals ("three stands: one before the gate …")
    // or the whole count when no side is said at all.
    let unplaced: u32 = groups
        .iter()
        .filter(|g| g.side.is_none())
        .map(|g| g.count)
        .sum();
    let placed = before.unwrap_or(0) + after.unwrap_or(0);
    let total = if unplaced > placed {
        Some(unplaced)
    } else if before.is_some() && after.is_some() {
        Some(placed)
    } else {
        None
    };
    if let Some(t) = total {
        match (before, after) {
            (Some(b), None) => after = Some(t.saturating_sub(b)),
            (None, Some(a)) => before = Some(t.saturating_sub(a)),
            _ => {}
        }
    }
    let count_of = |noun: Noun| {
        groups
            .iter()
            .filter(|g| g.noun == noun)
            .map(|g| g.count)
            .sum::<u32>()
    };
    let (people, stands) = (count_of(Noun::Person), count_of(Noun::Stand));
    let kind = match (people > 0, stands > 0) {
        (true, true) => Some(SceneKind::Mixed),
        (true, false) => Some(match r.kind_hint {
            Some(SceneKind::Hard | SceneKind::Mixed) => SceneKind::Mixed,
            _ => SceneKind::Soft,
        }),
        (false, true) => Some(match r.kind_hint {
            Some(SceneKind::Soft | SceneKind::Mixed) => SceneKind::Mixed,
            _ => SceneKind::Hard,
        }),
        (false, false) => match r.kind_hint {
            Some(SceneKind::Soft) if r.people_absent => None,
            h => h,
        },
    };
    let mut spacing_before = None;
    let mut spacing_after = None;
    for (side, sp) in &r.spacing {
        match side {
            Some(Side::Before) => spacing_before = Some(*sp),
            Some(Side::After) => spacing_after = Some(*sp),
            Some(Side::Both) => {
                spacing_before = Some(*sp);
                spacing_after = Some(*sp);
            }
            None => {
                // To the side (or sides) holding two.
                let two_before = before.is_some_and(|b| b >= 2);
                let two_after = after.is_some_and(|a| a >= 2);
                if two_before || !two_after {
                    spacing_before = spacing_before.or(Some(*sp));
                }
                if two_after {
                    spacing_after = spacing_after.or(Some(*sp));
                }
            }
        }
    }
    if before.is_some_and(|b| b < 2) {
        spacing_before = None;
    }
    if after.is_some_and(|a| a < 2) {
        spacing_after = None;
    }
    QueryFeatures {
        kind,
        before_gate: before,
        after_gate: after,
        total,
        spacing_before,
        spacing_after,
        moving: r.moving,
        moving_goal: r.moving_goal,
        people: people > 0 || (r.kind_hint == Some(SceneKind::Soft) && !r.people_absent),
    }
}

fn merge_kind(a: Option<SceneKind>, b: SceneKind) -> SceneKind {
    match a {
        None => b,
        Some(k) if k == b => k,
        Some(_) => SceneKind::Mixed,
    }
}

/// Lower-case words; digits kept whole; hyphens and apostrophes split
/// ("side-by-side", "don't"); punctuation kept as its own token (it ends
/// clauses); "no one" joined.
fn tokenize(text: &str) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    let mut cur = String::new();
    let flush = |cur: &mut String, out: &mut Vec<String>| {
        if !cur.is_empty() {
            out.push(std::mem::take(cur));
        }
    };
    for ch in text.chars().flat_map(char::to_lowercase) {
        if ch.is_alphanumeric() {
            cur.push(ch);
        } else {
            flush(&mut cur, &mut out);
            if matches!(
                ch,
                '.' | ',' | ';' | ':' | '!' | '?' | '(' | ')' | '/' | '\n'
            ) {
                out.push(ch.to_string());
            }
        }
    }
    flush(&mut cur, &mut out);
    let mut joined: Vec<String> = Vec::with_capacity(out.len());
    for w in out {
        if w == "one" && joined.last().is_some_and(|p| p == "no") {
            joined.pop();
            joined.push("noone".into());
        } else {
            joined.push(w);
        }
    }
    joined
}

/// Clauses: cut at punctuation and at words that join clauses; each with
/// whether a conjunction ("and", "plus", "with") joins it to the next.
fn split_clauses(words: &[String]) -> Vec<(Vec<String>, bool)> {
    let mut out = Vec::new();
    let mut cur: Vec<String> = Vec::new();
    for w in words {
        let joins = matches!(w.as_str(), "and" | "plus" | "with" | "alongside");
        let cut = joins
            || matches!(
                w.as_str(),
                "." | ","
                    | ";"
                    | ":"
                    | "!"
                    | "?"
                    | "("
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
            );
        if cut {
            if !cur.is_empty() {
                out.push((std::mem::take(&mut cur), joins));
            }
        } else {
            cur.push(w.clone());
        }
    }
    if !cur.is_empty() {
        out.push((cur, false));
    }
    out
}

/// The side of the gate a clause speaks of, if any.
fn side_of(c: &[&str]) -> Option<Side> {
    let has = |w: &str| c.contains(&w);
    let seq = |a: &str, b: &str| c.windows(2).any(|p| p[0] == a && p[1] == b);
    let after = has("after")
        || has("past")
        || has("beyond")
        || has("behind")
        || has("exit")
        || has("downstream")
        || has("afterwards")
        || seq("far", "side")
        || seq("other", "side")
        || seq("once", "through")
        || seq("once", "you")
        || seq("gone", "through")
        || seq("went", "through")
        || seq("going", "through")
        || (has("between") && has("goal") && has("gate"))
        || near_word(c, "goal");
    let before = has("before")
        || seq("in", "front")
        || seq("ahead", "of")
        || has("entrance")
        || has("entry")
        || has("approach")
        || has("upstream")
        || seq("near", "side")
        || seq("this", "side")
        || seq("leading", "up")
        || seq("on", "the way")
        || seq("way", "to")
        || seq("prior", "to")
        || seq("short", "of")
        || has("nearside")
        || (has("between") && has("start") && has("gate"))
        || near_word(c, "start");
    let each = (has("each") || has("either") || has("both"))
        && c.iter().any(|w| matches!(*w, "side" | "sides"))
        && !seq("far", "side")
        && !seq("near", "side")
        || seq("both", "sides");
    if each {
        return Some(Side::Both);
    }
    match (before, after) {
        (true, false) => Some(Side::Before),
        (false, true) => Some(Side::After),
        // "before the gate, after the start": the gate decides.
        (true, true) if has("before") && !has("after") => Some(Side::Before),
        (true, true) if has("after") && !has("before") => Some(Side::After),
        _ => None,
    }
}

/// "near the goal", "by the start", "at the goal": a place word after a
/// preposition of place.
fn near_word(c: &[&str], place: &str) -> bool {
    c.windows(3).any(|w| {
        w[2] == place && w[1] == "the" && matches!(w[0], "near" | "by" | "at" | "to" | "around")
    }) && !c.contains(&"moving")
}

/// Is word `i` a negation of what follows ("no", "none", "nothing", "zero",
/// "without", "empty", "clear", "free")?
fn is_negation(c: &[&str], i: usize) -> bool {
    match c[i] {
        "no" | "none" | "nothing" | "zero" | "without" | "empty" | "neither" | "nor" => true,
        // "the far side is clear", "the approach is free" (not "a clear path to").
        "clear" | "free" | "unobstructed" => c
            .get(i + 1)
            .is_none_or(|n| !matches!(*n, "of" | "path" | "way")),
        _ => false,
    }
}

enum Count {
    N(u32),
    /// "both", "the", "these": the ones already counted.
    Referential,
}

/// A number word or digit at `c[i]`.
fn number(w: &str) -> Option<u32> {
    if let Ok(n) = w.parse::<u32>() {
        return Some(n.min(1000));
    }
    Some(match w {
        "zero" | "no" | "none" | "without" => 0,
        "a" | "an" | "one" | "single" | "lone" | "another" | "solitary" | "sole" => 1,
        "two" | "pair" | "couple" | "twin" | "twins" | "double" => 2,
        "three" | "trio" => 3,
        "four" => 4,
        "five" => 5,
        "six" => 6,
        "several" | "some" | "few" | "multiple" | "group" | "crowd" => 2,
        _ => return None,
    })
}

/// The count in the few words before noun `i` (adjectives between allowed).
fn count_before(c: &[&str], i: usize) -> Option<Count> {
    let from = i.saturating_sub(6);
    for j in (from..i).rev() {
        let w = c[j];
        if matches!(
            w,
            "both" | "these" | "those" | "the" | "each" | "all" | "its"
        ) {
            // "the two humans" is still two; "two of the visitors" too.
            if let Some(n) = c.get(j + 1).and_then(|n| number(n)).filter(|_| j + 1 < i) {
                return Some(Count::N(n));
            }
            if w == "the" && j >= 2 && c[j - 1] == "of" {
                if let Some(n) = number(c[j - 2]) {
                    return Some(Count::N(n));
                }
            }
            return Some(if w == "both" {
                Count::N(2)
            } else {
                Count::Referential
            });
        }
        if let Some(n) = number(w) {
            // "a couple of", "a pair of", "a group of": the second word counts.
            if matches!(w, "a" | "an" | "another") {
                if let Some(m) = c.get(j + 1).and_then(|n| number(n)).filter(|_| j + 1 < i) {
                    return Some(Count::N(m));
                }
            }
            return Some(Count::N(n));
        }
        if noun_at(c, j).is_some() || matches!(w, "is" | "are" | "was" | "were") {
            break;
        }
    }
    None
}

/// A count with no noun after it ("one after it", "none before the gate",
/// "another couple beyond it").
fn bare_count(c: &[&str], i: usize) -> Option<u32> {
    let w = c[i];
    if matches!(w, "a" | "an" | "another") {
        return c.get(i + 1).and_then(|n| number(n)).or(if w == "another" {
            Some(1)
        } else {
            None
        });
    }
    if matches!(w, "some" | "group" | "crowd") {
        return None;
    }
    number(w)
}

/// Is `c[i]` a noun naming an obstacle (and is it plural)?
fn noun_at(c: &[&str], i: usize) -> Option<(Noun, bool)> {
    let w = c[i];
    let prev = if i > 0 { c[i - 1] } else { "" };
    let next = c.get(i + 1).copied().unwrap_or("");
    let person = |plural| Some((Noun::Person, plural));
    let stand = |plural| Some((Noun::Stand, plural));
    match w {
        "human" | "person" | "man" | "woman" | "pedestrian" | "individual" | "child" | "kid"
        | "visitor" | "operator" | "worker" | "guy" | "lady" | "boy" | "girl" | "walker"
        | "student" | "researcher" | "colleague" | "technician" | "engineer" | "pilot"
        | "spectator" | "bystander" | "guest" | "passerby" | "onlooker" | "member" => person(false),
        "humans" | "persons" | "people" | "men" | "women" | "pedestrians" | "individuals"
        | "children" | "kids" | "visitors" | "operators" | "workers" | "guys" | "ladies"
        | "boys" | "girls" | "walkers" | "students" | "researchers" | "colleagues"
        | "technicians" | "engineers" | "pilots" | "spectators" | "bystanders" | "guests"
        | "passersby" | "onlookers" | "folks" | "staff" => person(true),
        // The gate's own posts are not obstacles; a stand is, unless the
        // word is the verb ("a woman stands before the gate").
        "stand" | "stands" => {
            let verb = matches!(
                next,
                "still" | "up" | "around" | "there" | "by" | "right" | "just" | "quietly" | "idle"
            ) || noun_at_person(prev)
                || matches!(
                    prev,
                    "who" | "that" | "he" | "she" | "it" | "they" | "which" | "to"
                );
            if verb {
                None
            } else {
                stand(w == "stands")
            }
        }
        "tripod" | "pole" | "column" | "pillar" | "cylinder" | "bollard" | "cone" | "barrel"
        | "pylon" | "drum" | "tube" | "pipe" | "rack" | "lamp" | "stool" | "crate" | "box"
        | "post" | "pedestal" | "mast" | "stanchion" | "bin" | "canister" | "totem" => {
            if w == "post" && matches!(prev, "gate" | "gates") {
                return None;
            }
            stand(false)
        }
        "tripods" | "poles" | "columns" | "pillars" | "cylinders" | "bollards" | "cones"
        | "barrels" | "pylons" | "drums" | "tubes" | "pipes" | "racks" | "lamps" | "stools"
        | "crates" | "boxes" | "pedestals" | "masts" | "stanchions" | "bins" | "canisters" => {
            stand(true)
        }
        "posts" => {
            if matches!(prev, "gate" | "gates" | "its" | "the") || next == "of" {
                None
            } else {
                stand(true)
            }
        }
        "obstacle" | "object" | "thing" | "item" | "obstruction" => Some((Noun::Generic, false)),
        "obstacles" | "objects" | "things" | "items" | "obstructions" => {
            Some((Noun::Generic, true))
        }
        _ => None,
    }
}

fn noun_at_person(w: &str) -> bool {
    noun_at(&[w], 0).is_some_and(|(n, _)| n == Noun::Person)
}

/// Words that say a kind without counting: "alive", "inanimate", "soft
/// obstacles", "mixed".
fn kind_word(c: &[&str], i: usize) -> Option<SceneKind> {
    let next = c.get(i + 1).copied().unwrap_or("");
    match c[i] {
        "alive" | "living" | "animate" => Some(SceneKind::Soft),
        "inanimate" | "rigid" => Some(SceneKind::Hard),
        "soft" if matches!(next, "obstacle" | "obstacles") => Some(SceneKind::Soft),
        "hard" if matches!(next, "obstacle" | "obstacles") => Some(SceneKind::Hard),
        "mixed" => Some(SceneKind::Mixed),
        _ => None,
    }
}

/// Spacing words of a clause.
fn spacing_of(c: &[&str]) -> Option<Spacing> {
    let has = |w: &str| c.contains(&w);
    let seq = |a: &str, b: &str| c.windows(2).any(|p| p[0] == a && p[1] == b);
    // "close together", "they are close" (not "close to the gate").
    let close_word = c.iter().enumerate().any(|(i, w)| {
        *w == "close"
            && (c
                .get(i + 1)
                .is_none_or(|n| !matches!(*n, "to" | "by" | "beside"))
                || c.get(i + 2).is_some_and(|n| matches!(*n, "each" | "one")))
    });
    let close = close_word
        || has("closely")
        || has("tightly")
        || has("tight")
        || has("packed")
        || has("huddled")
        || has("huddle")
        || has("clustered")
        || has("bunched")
        || has("together")
        || has("adjacent")
        || has("cramped")
        || has("chatting")
        || has("talking")
        || has("touching")
        || seq("side", "by")
        || seq("next", "to") && (has("each") || has("another"))
        || seq("near", "each")
        || seq("narrow", "gap")
        || seq("small", "gap")
        || seq("little", "gap")
        || has("shoulder");
    let wide = has("apart")
        || has("widely")
        || seq("wide", "gap")
        || seq("wide", "apart")
        || (has("wide") && !has("gate"))
        || has("spread")
        || seq("spaced", "out")
        || has("scattered")
        || has("opposite")
        || has("separated")
        || seq("far", "from")
        || seq("big", "gap")
        || seq("large", "gap")
        || seq("plenty", "of")
        || has("distant");
    match (close, wide) {
        (true, false) => Some(Spacing::Close),
        (false, true) => Some(Spacing::Wide),
        _ => None,
    }
}

/// Whether a clause says something moves (Some(true)), stays still
/// (Some(false)), or neither.
fn motion_of(c: &[&str]) -> Option<bool> {
    let has = |w: &str| c.contains(&w);
    let seq = |a: &str, b: &str| c.windows(2).any(|p| p[0] == a && p[1] == b);
    let still = has("stationary")
        || has("static")
        || has("motionless")
        || has("immobile")
        || has("fixed")
        || seq("standing", "still")
        || seq("stand", "still")
        || seq("stands", "still")
        || seq("not", "moving")
        || seq("don", "t")
        || seq("doesn", "t")
        || seq("isn", "t")
        || seq("aren", "t")
        || c.iter()
            .any(|w| matches!(*w, "nothing" | "nobody" | "noone" | "none"));
    let moves = c.iter().any(|w| {
        matches!(
            *w,
            "walk"
                | "walks"
                | "walking"
                | "walked"
                | "moving"
                | "moves"
                | "move"
                | "wander"
                | "wanders"
                | "wandering"
                | "pacing"
                | "paces"
                | "strolling"
                | "strolls"
                | "running"
                | "runs"
                | "jogging"
                | "crossing"
                | "crosses"
                | "roll"
                | "rolls"
                | "rolling"
                | "rolled"
                | "pushed"
                | "pushing"
                | "drifting"
                | "drifts"
                | "sliding"
                | "slides"
                | "dynamic"
                | "motion"
                | "mobile"
                | "relocating"
                | "shifting"
                | "shifts"
                | "travelling"
                | "traveling"
                | "roaming"
                | "roams"
                | "circling"
                | "dragged"
                | "wheeled"
        )
    });
    match (moves, still) {
        (true, false) => Some(true),
        (false, true) => Some(false),
        (true, true) => Some(false),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn f(t: &str) -> QueryFeatures {
        parse(t)
    }

    #[test]
    fn counts_sides_and_kinds() {
        let q = f("two people chatting near the gate entrance, and a tripod after it");
        assert_eq!(q.kind, Some(SceneKind::Mixed));
        assert_eq!((q.before_gate, q.after_gate), (Some(2), Some(1)));
        assert_eq!(q.spacing_before, Some(Spacing::Close));
        assert!(q.people);
        let q = f("a man before the gate and a stand after it");
        assert_eq!(q.kind, Some(SceneKind::Mixed));
        assert_eq!((q.before_gate, q.after_gate), (Some(1), Some(1)));
        let q = f("Three cylindrical stands: one before the gate, two far apart past it.");
        assert_eq!(q.kind, Some(SceneKind::Hard));
        assert_eq!((q.before_gate, q.after_gate), (Some(1), Some(2)));
        assert_eq!(q.spacing_after, Some(Spacing::Wide));
        assert!(!q.people);
    }

    #[test]
    fn negation_and_bare_counts() {
        let q = f("none before it; 2 poles after the gate, tightly packed");
        assert_eq!((q.before_gate, q.after_gate), (Some(0), Some(2)));
        assert_eq!(q.spacing_after, Some(Spacing::Close));
        assert_eq!(q.kind, Some(SceneKind::Hard));
        let q = f("one person before the gate and one after");
        assert_eq!(q.kind, Some(SceneKind::Soft));
        assert_eq!((q.before_gate, q.after_gate), (Some(1), Some(1)));
        let q = f("nobody past the gate, a woman stands in front of it");
        assert_eq!(q.kind, Some(SceneKind::Soft));
        assert_eq!((q.before_gate, q.after_gate), (Some(1), Some(0)));
        let q = f("two stands before the gate, no people anywhere");
        assert_eq!(q.kind, Some(SceneKind::Hard));
        assert!(!q.people);
    }

    #[test]
    fn the_canonical_descriptions_read_back() {
        let q = f("There are 3 hard obstacles (inanimate): 1 cylindrical stand before the gate and 2 cylindrical stands after the gate. The cylindrical stands after the gate are closely spaced.");
        assert_eq!(q.kind, Some(SceneKind::Hard));
        assert_eq!((q.before_gate, q.after_gate), (Some(1), Some(2)));
        assert_eq!(
            (q.spacing_before, q.spacing_after),
            (None, Some(Spacing::Close))
        );
        let q = f("There are 2 soft obstacles (alive): 2 humans before the gate and no obstacles after the gate. The humans before the gate are widely spaced. The humans are walking.");
        assert_eq!(q.kind, Some(SceneKind::Soft));
        assert_eq!((q.before_gate, q.after_gate), (Some(2), Some(0)));
        assert_eq!(q.spacing_before, Some(Spacing::Wide));
        assert_eq!(q.moving, Some(true));
    }

    #[test]
    fn motion_and_a_moving_goal() {
        let q = f("two stands close together before the gate, and the goal is moving");
        assert_eq!(q.moving_goal, Some(true));
        assert_ne!(q.moving, Some(true));
        let q = f("a pedestrian walking across before the gate");
        assert_eq!(q.moving, Some(true));
        assert_eq!(q.moving_goal, None);
        let q = f("a man standing still after the gate");
        assert_eq!(q.moving, Some(false));
        assert_eq!((q.before_gate, q.after_gate), (None, Some(1)));
    }

    proptest::proptest! {
        /// Total: any text gives an answer, and every count it gives is
        /// one the text could hold.
        #[test]
        fn parses_any_text(t in "\\PC{0,200}") {
            let q = parse(&t);
            if let (Some(b), Some(a), Some(n)) = (q.before_gate, q.after_gate, q.total) {
                proptest::prop_assert!(n >= b.min(a));
            }
        }
    }

    #[test]
    fn any_text_gives_an_answer() {
        for t in [
            "",
            "   ",
            "!!!",
            "the the the",
            "999999999999 stands",
            "ü ñ 中文",
            "and and ,,,",
        ] {
            let _ = parse(t);
        }
    }
}
