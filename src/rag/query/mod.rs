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
//!
//! People named by name or pronoun as the subject of standing ("could you
//! and Sam stand …", "Maria and Ken, please stand …", "we both stand …")
//! are counted as people; "stand(s)" after such a subject, a modal or a
//! plural noun, or before a word only a verb takes ("still", "together",
//! "apart" …), is the verb, not the noun. A noun counted as none ("no
//! stands", "stands=0", "zero tripods", "without any poles", "humans=0") is
//! no evidence of a kind; neither is "no soft obstacles". Key=value counts
//! ("humans=2") count their noun, on the side the clause or an enclosing
//! key names ("pre_gate", "post-gate", "pre:", "upstream" …); "2 soft" in
//! shorthand is two soft obstacles; "|" separates clauses like ";".
//!
//! The safety net (in `resolve`): a text that names a person who is there
//! (a person's noun not counted as none, "he"/"she", people named as
//! above) reads `people: true` whatever else it says, and a kind it would
//! read as hard becomes mixed.
//!
//! One file a stage: `tokens` (the words, and the passes that rewrite them
//! before any clause is read; `names` for the people named by name or
//! pronoun), `clauses`, then, on each clause, `sides`, `nouns` (nouns and
//! their counts), `motion` and `spacing`. `parse` gathers what they read
//! into a `Reading`; `resolve` turns it into the features.

mod clauses;
mod motion;
mod names;
mod nouns;
mod sides;
mod spacing;
mod tokens;

#[cfg(test)]
mod tests;

use crate::describe::{Features, Spacing};
use crate::params::SceneKind;
use clauses::{split_clauses, Cut};
use motion::{is_motion_noun, motion_of};
use nouns::{bare_count, count_before, is_negation, kind_denied, kind_word, noun_at, Count};
use serde::Serialize;
use sides::{deictic_there, goal_is_subject, side_of};
use spacing::spacing_of;
use tokens::tokenize;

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
    /// The noun of a heading ("Cylindrical stands:"): the next bare count
    /// counts it.
    pending_noun: Option<Noun>,
    /// A noun that says motion was counted ("two walkers").
    motion_noun: bool,
    /// The text names a person who is there: a person's noun not counted
    /// as none, "he" or "she", or people named by name or pronoun
    /// ([`name_subjects`](names::name_subjects) made them nouns).
    person_named: bool,
}

impl Reading {
    /// "Both are before the gate": the groups counted so far go on side
    /// `s` when none has a side yet (otherwise the unplaced ones are totals,
    /// as in "three stands: one before the gate, two after it").
    /// With `nouns` ("the human is before the gate"), only the groups of
    /// those nouns, when none of them has a side yet.
    fn place(&mut self, s: Side, nouns: &[Noun]) {
        let named: Vec<Noun> = nouns
            .iter()
            .copied()
            .filter(|n| *n != Noun::Generic)
            .collect();
        let of = |g: &Group| named.is_empty() || named.contains(&g.noun);
        if self
            .groups
            .iter()
            .filter(|g| of(g))
            .all(|g| g.side.is_none())
        {
            for g in self.groups.iter_mut().filter(|g| of(g)) {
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
    // Whether the clause before spoke of the goal's motion (Some(true)) or
    // the obstacles' (Some(false)), and whether "and" joined it to this one.
    let mut prev_subject: Option<bool> = None;
    let mut prev_cut = Cut::Other;
    for (clause, cut) in split_clauses(&words) {
        let joined = cut == Cut::Joined;
        // "Humans detected:", "Before the gate:": a heading; what follows
        // gives its count.
        let heading = cut == Cut::Colon;
        let c: Vec<&str> = clause.iter().map(String::as_str).collect();
        let own_side = side_of(&c);
        let side = own_side.or(r.pending_side);
        let first_new = r.groups.len();
        let mut nouns_here = false;
        let mut referential = false;
        let mut ref_nouns: Vec<Noun> = Vec::new();
        let mut negated = false;
        let mut heading_noun: Option<Noun> = None;
        for (i, w) in c.iter().enumerate() {
            if let Some(h) = kind_word(&c, i).filter(|_| !kind_denied(&c, i)) {
                r.kind_hint = Some(merge_kind(r.kind_hint, h));
            }
            // "she stands by the wall": a person, whoever she is.
            if matches!(*w, "he" | "she") {
                r.person_named = true;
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
            let count = count_before(&c, i);
            // A person named and not counted as none ("the visitor", "two
            // people", not "no people", nor a heading "Humans:" whose count
            // follows).
            if noun == Noun::Person
                && !matches!(count, Some(Count::N(0)))
                && !(heading && count.is_none())
            {
                r.person_named = true;
            }
            if is_motion_noun(w) && !matches!(count, Some(Count::N(0))) {
                r.motion_noun = true;
            }
            match count {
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
                    ref_nouns.push(noun);
                    // "all tripods", "the obstacles are humans": what the
                    // bare counts were.
                    if noun != Noun::Generic {
                        for g in r.groups.iter_mut().filter(|g| g.noun == Noun::Generic) {
                            g.noun = noun;
                        }
                    }
                    // "Counting the humans shows a total of 2", "the
                    // visitors by the gate" with none of them counted yet:
                    // the first mention, counted by a total that follows
                    // or, without one, as the noun alone.
                    if noun != Noun::Generic && !r.groups.iter().any(|g| g.noun == noun) {
                        let total = total_after(&c, i);
                        r.groups.push(Group {
                            noun,
                            count: total.unwrap_or(if plural { 2 } else { 1 }),
                            side,
                            guess: total.is_none() && plural,
                        });
                    }
                }
                // "Cylindrical stands: 3": the count comes after the colon.
                None if heading => heading_noun = Some(noun),
                None if plural => {
                    // "people before the gate": some (the database holds at
                    // most two a side).
                    if !referential {
                        r.groups.push(Group {
                            noun,
                            count: 2,
                            side,
                            guess: true,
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
        let motion = motion_of(&c);
        if !nouns_here {
            // "and one after it", "two past the gate": the last noun again
            // (or the noun of a heading: "Humans: 0").
            let bare = (0..c.len()).find_map(|i| bare_count(&c, i));
            let noun = r.pending_noun.or(r.last_noun);
            if bare == Some(0) && noun == Some(Noun::Person) && r.pending_noun.is_some() {
                r.people_absent = true;
            }
            match (bare, side) {
                (Some(n), Some(s)) if n > 0 => r.groups.push(Group {
                    noun: noun.unwrap_or(Noun::Generic),
                    count: n,
                    side: Some(s),
                    guess: false,
                }),
                (Some(n), None) if n > 0 && noun.is_some() => r.groups.push(Group {
                    noun: noun.unwrap_or(Noun::Generic),
                    count: n,
                    side: None,
                    guess: false,
                }),
                (Some(0), Some(s)) => r.empty_sides.push(s),
                (None, Some(s)) if negated => r.empty_sides.push(s),
                (None, Some(s)) if own_side.is_some() => {
                    // A heading ("Before the gate:") only names the side of
                    // what follows; otherwise "both before the gate".
                    if !heading {
                        r.place(s, &[]);
                    }
                    // A side alone ("near side:"): the next clause is on it.
                    if c.len() <= 6 && !referential {
                        r.pending_side = Some(s);
                    }
                }
                // "nothing there", "clear": the side just named is empty.
                (None, None) if negated && motion.is_none() && deictic_there(&c) => {
                    if let Some(s) = r.last_side {
                        r.empty_sides.push(s);
                    }
                }
                _ => {}
            }
        } else if let Some(s) = side {
            if referential || !counted_here {
                r.place(s, &ref_nouns);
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
            r.pending_noun = None;
        }
        if heading_noun.is_some() {
            r.pending_noun = heading_noun;
            if own_side.is_some() {
                r.pending_side = own_side;
            }
        }
        if let Some(sp) = spacing_of(&c) {
            let at = side.or(if nouns_here || referential {
                None
            } else {
                r.last_side
            });
            r.spacing.push((at, sp));
        }
        let goal = goal_is_subject(&c);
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
                        | "everything"
                        | "nothing"
                        | "nobody"
                        | "noone"
                        | "neither"
                        | "other"
                        | "others"
                )
            });
        // "… is carried and changes position": a clause with no subject
        // of its own goes on with the one "and" joined it to.
        let subject = if goal && !obstacles_named {
            Some(true)
        } else if obstacles_named {
            Some(false)
        } else if prev_cut == Cut::Joined {
            prev_subject
        } else {
            None
        };
        if let Some(m) = motion {
            if subject == Some(true) {
                r.moving_goal = Some(m || r.moving_goal.unwrap_or(false));
            } else {
                r.moving = Some(m || r.moving.unwrap_or(false));
            }
        }
        if side.is_some() {
            r.last_side = side;
        }
        prev_joined_unsided = (joined && counted_here && side.is_none()).then_some(first_new);
        prev_subject = subject;
        prev_cut = cut;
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
    // "a tripod on each side of the gate, one near and one far", "one
    // before, one after, so one each side": a count on each side says
    // again what the counts of the same noun on either side say.
    let restated = |g: &Group| {
        g.side == Some(Side::Both)
            && [Side::Before, Side::After].iter().all(|s| {
                groups
                    .iter()
                    .any(|h| h.side == Some(*s) && h.noun == g.noun && h.count > 0)
            })
    };
    let groups: Vec<Group> = groups.iter().filter(|g| !restated(g)).copied().collect();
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
    let mut kind = match (people > 0, stands > 0) {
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
    // The safety net: a text that names a person has people in it,
    // whatever else it says, and so is never read as stands only.
    let people =
        people > 0 || r.person_named || (r.kind_hint == Some(SceneKind::Soft) && !r.people_absent);
    if people && kind == Some(SceneKind::Hard) {
        kind = Some(SceneKind::Mixed);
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
        // "two walkers": moving, unless the text says otherwise.
        moving: r.moving.or(r.motion_noun.then_some(true)),
        moving_goal: r.moving_goal,
        people,
    }
}

fn merge_kind(a: Option<SceneKind>, b: SceneKind) -> SceneKind {
    match a {
        None => b,
        Some(k) if k == b => k,
        Some(_) => SceneKind::Mixed,
    }
}

/// The N of "a total of N" (or "in total N") after word `i` of a clause.
fn total_after(c: &[&str], i: usize) -> Option<u32> {
    let j = (i + 1..c.len()).find(|&j| c[j] == "total")?;
    let k = if c.get(j + 1) == Some(&"of") {
        j + 2
    } else {
        j + 1
    };
    c.get(k).and_then(|w| nouns::number(w))
}
