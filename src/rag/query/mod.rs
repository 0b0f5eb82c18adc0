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
    /// The noun of a heading ("Cylindrical stands:"): the next bare count
    /// counts it.
    pending_noun: Option<Noun>,
    /// A noun that says motion was counted ("two walkers").
    motion_noun: bool,
    /// The text names a person who is there: a person's noun not counted
    /// as none, "he" or "she", or people named by name or pronoun
    /// ([`name_subjects`] made them nouns).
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

/// Does "there" point at a place ("nothing there") rather than start a
/// sentence ("there is nothing …")?
fn deictic_there(c: &[&str]) -> bool {
    c.iter().enumerate().any(|(i, w)| {
        *w == "there"
            && c.get(i + 1).is_none_or(|n| {
                !matches!(
                    *n,
                    "is" | "are"
                        | "was"
                        | "were"
                        | "s"
                        | "re"
                        | "will"
                        | "would"
                        | "should"
                        | "must"
                        | "might"
                        | "may"
                        | "can"
                        | "could"
                        | "seem"
                        | "seems"
                        | "appear"
                        | "appears"
                        | "be"
                        | "has"
                        | "have"
                        | "ll"
                )
            })
    })
}

/// Is a goal word the subject of the clause ("the goal moves", "a moving
/// goal") rather than a place ("near the goal", "the goal side", "between
/// the gate and the goal")?
fn goal_is_subject(c: &[&str]) -> bool {
    c.iter().enumerate().any(|(i, w)| {
        if !matches!(*w, "goal" | "target" | "destination" | "endpoint") {
            return false;
        }
        let place_after = c.get(i + 1).is_some_and(|n| {
            matches!(
                *n,
                "side" | "end" | "half" | "area" | "zone" | "part" | "section" | "wall" | "line"
            )
        });
        let mut j = i;
        let mut place_before = false;
        while j > 0 {
            j -= 1;
            match c[j] {
                "the" | "a" | "its" | "our" => continue,
                p => {
                    place_before = matches!(
                        p,
                        "near"
                            | "by"
                            | "at"
                            | "to"
                            | "toward"
                            | "towards"
                            | "around"
                            | "beside"
                            | "behind"
                            | "past"
                            | "before"
                            | "after"
                            | "from"
                            | "between"
                            | "and"
                            | "of"
                            | "reach"
                            | "reaches"
                            | "reaching"
                            | "in"
                            | "on"
                            | "into"
                            | "reached"
                    );
                    break;
                }
            }
        }
        !place_after && !place_before
    })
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

/// Lower-case words; digits kept whole; hyphens and apostrophes split
/// ("side-by-side", "don't"); punctuation kept as its own token (it ends
/// clauses); "no one" joined. Then the numbers that count nothing are put
/// out of the way ([`mark_quantities`]) and key=value shorthand is spelled
/// out ([`spell_out_keys`]).
fn tokenize(text: &str) -> Vec<String> {
    // Case is kept until the people named by name are read ([`name_subjects`]).
    let chars: Vec<char> = text.chars().collect();
    let mut out: Vec<String> = Vec::new();
    let mut cur = String::new();
    let flush = |cur: &mut String, out: &mut Vec<String>| {
        if !cur.is_empty() {
            out.push(std::mem::take(cur));
        }
    };
    let is_numeric = |s: &str| !s.is_empty() && s.chars().all(|c| c.is_ascii_digit() || c == '.');
    for (k, &ch) in chars.iter().enumerate() {
        let next = chars.get(k + 1).copied().unwrap_or(' ');
        if ch.is_alphanumeric() {
            cur.push(ch);
        } else if matches!(ch, '.' | ',') && is_numeric(&cur) && next.is_ascii_digit() {
            // A decimal ("2.5", "3,5"): one token, never a count.
            cur.push('.');
        } else if ch == ':' && is_numeric(&cur) && next.is_ascii_digit() {
            // A clock time ("12:30"): one token, never a count.
            cur.push(':');
        } else if ch == '_' && !cur.is_empty() && next.is_alphanumeric() {
            // "moving_goal", "before_gate": one key, split later.
            cur.push('_');
        } else {
            flush(&mut cur, &mut out);
            if matches!(
                ch,
                '.' | ',' | ';' | ':' | '!' | '?' | '(' | ')' | '/' | '\n' | '=' | '%'
            ) {
                out.push(ch.to_string());
            } else if ch == '|' {
                // "pre: 2 | post: 0": a bar separates clauses like ";".
                out.push(";".into());
            }
        }
    }
    flush(&mut cur, &mut out);
    let out = name_subjects(out);
    // "40cm", "3pm", "2x": the number and its unit apart ("1st", "2nd" stay
    // whole: an ordinal counts nothing).
    let mut split: Vec<String> = Vec::with_capacity(out.len());
    for w in out {
        let digits = w
            .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == ':'))
            .unwrap_or(w.len());
        let (num, rest) = w.split_at(digits);
        if digits > 0
            && !rest.is_empty()
            && rest.chars().all(char::is_alphabetic)
            && !matches!(rest, "st" | "nd" | "rd" | "th")
        {
            split.push(num.to_string());
            split.push(rest.to_string());
        } else {
            split.push(w);
        }
    }
    let mut joined: Vec<String> = Vec::with_capacity(split.len());
    for w in split {
        if w == "one" && joined.last().is_some_and(|p| p == "no") {
            joined.pop();
            joined.push("noone".into());
        } else {
            joined.push(w);
        }
    }
    let marked = mark_quantities(joined);
    kind_counts(spell_out_keys(gate_side_keys(marked)))
}

/// Words that start a sentence with a capital but name no one ("Please",
/// "Two", "Before", "Metal stands …").
fn not_a_name(w: &str) -> bool {
    noun_word(&[w], 0).is_some()
        || number(w).is_some()
        || person_pronoun(w)
        || matches!(
            w,
            "the"
                | "a"
                | "an"
                | "there"
                | "this"
                | "that"
                | "these"
                | "those"
                | "it"
                | "its"
                | "please"
                | "pls"
                | "could"
                | "can"
                | "would"
                | "will"
                | "should"
                | "must"
                | "may"
                | "might"
                | "shall"
                | "let"
                | "put"
                | "place"
                | "have"
                | "make"
                | "set"
                | "ask"
                | "tell"
                | "get"
                | "keep"
                | "then"
                | "now"
                | "here"
                | "also"
                | "and"
                | "but"
                | "or"
                | "just"
                | "only"
                | "so"
                | "if"
                | "when"
                | "while"
                | "once"
                | "between"
                | "from"
                | "to"
                | "in"
                | "on"
                | "at"
                | "by"
                | "near"
                | "next"
                | "behind"
                | "beside"
                | "before"
                | "after"
                | "past"
                | "beyond"
                | "both"
                | "each"
                | "all"
                | "every"
                | "everyone"
                | "nobody"
                | "someone"
                | "somebody"
                | "kind"
                | "type"
                | "pre"
                | "post"
                | "soft"
                | "hard"
                | "mixed"
                | "gate"
                | "goal"
                | "start"
                | "room"
                | "scene"
                | "setup"
                | "answer"
                | "detected"
                | "static"
                | "moving"
                | "hey"
                | "hi"
                | "hello"
                | "ok"
                | "okay"
                | "thanks"
                | "dear"
                | "note"
                | "image"
                | "looking"
                | "nothing"
                | "none"
                | "no"
                | "not"
                | "yes"
                | "far"
                | "left"
                | "right"
                | "upstream"
                | "downstream"
                | "stand"
                | "stands"
                | "standing"
        )
}

/// Could a capitalised word at a sentence's start be a first name ("Sam
/// stands …") rather than an adjective ("Metal stands on each side")?
fn looks_like_a_name(w: &str) -> bool {
    !not_a_name(w)
        && ![
            "al", "ic", "ed", "ing", "ous", "ful", "less", "ive", "able", "ible", "ary", "ern",
            "ish", "est", "ly",
        ]
        .iter()
        .any(|s| w.ends_with(s))
        && !matches!(
            w,
            "light"
                | "lamp"
                | "tall"
                | "short"
                | "small"
                | "big"
                | "large"
                | "metal"
                | "wooden"
                | "steel"
                | "plastic"
                | "mic"
                | "music"
                | "speaker"
                | "camera"
                | "stage"
                | "plant"
                | "coat"
                | "hat"
                | "display"
                | "sign"
                | "flag"
                | "tv"
                | "night"
                | "black"
                | "white"
                | "red"
                | "blue"
                | "green"
                | "grey"
                | "gray"
                | "yellow"
                | "orange"
                | "thin"
                | "thick"
                | "wide"
                | "narrow"
                | "heavy"
                | "round"
                | "square"
                | "close"
                | "other"
                | "more"
                | "extra"
                | "spare"
                | "new"
                | "old"
        )
}

/// "I", "you", "we", "they", "he", "she": a pronoun that can be a person.
fn person_pronoun(w: &str) -> bool {
    matches!(w, "i" | "you" | "we" | "they" | "he" | "she" | "me")
}

/// A verb of standing, sitting or waiting somewhere.
fn is_posture_verb(w: &str) -> bool {
    matches!(
        w,
        "stand"
            | "stands"
            | "standing"
            | "stood"
            | "sit"
            | "sits"
            | "sitting"
            | "wait"
            | "waits"
            | "waiting"
            | "stay"
            | "stays"
            | "remain"
            | "remains"
            | "positioned"
    )
}

/// What a named person can be said to do: a posture, or walking about.
fn is_person_verb(w: &str) -> bool {
    is_posture_verb(w)
        || matches!(
            w,
            "walk"
                | "walks"
                | "walking"
                | "stroll"
                | "strolls"
                | "wander"
                | "wanders"
                | "pace"
                | "paces"
                | "linger"
                | "lingers"
                | "hang"
                | "hangs"
                | "chat"
                | "chats"
                | "talk"
                | "talks"
                | "gather"
                | "huddle"
                | "jog"
                | "jogs"
        )
}

/// Words between a subject and its verb ("Maria and Ken, please stand",
/// "you two will stand", "we all stand").
fn is_subject_filler(w: &str) -> bool {
    matches!(
        w,
        "," | "please"
            | "pls"
            | "both"
            | "all"
            | "each"
            | "just"
            | "then"
            | "now"
            | "also"
            | "can"
            | "could"
            | "will"
            | "would"
            | "should"
            | "must"
            | "may"
            | "might"
            | "shall"
            | "ll"
            | "re"
            | "to"
            | "go"
            | "is"
            | "are"
            | "was"
            | "were"
            | "be"
            | "going"
            | "need"
            | "needs"
            | "always"
            | "still"
    )
}

/// Words after which a subject can start ("could you …", ", Sam …",
/// "then Maria and Ken …"), rather than a modifier ("two Manfrotto stands").
fn opens_a_subject(w: &str) -> bool {
    matches!(
        w,
        "" | "."
            | ","
            | ";"
            | ":"
            | "!"
            | "?"
            | "("
            | ")"
            | "\n"
            | "/"
            | "and"
            | "but"
            | "while"
            | "whilst"
            | "then"
            | "now"
            | "so"
            | "when"
            | "if"
            | "once"
            | "as"
            | "where"
            | "can"
            | "could"
            | "will"
            | "would"
            | "should"
            | "must"
            | "please"
            | "pls"
            | "let"
            | "have"
            | "ask"
            | "tell"
            | "get"
            | "hey"
            | "ok"
            | "okay"
            | "also"
            | "gate"
            | "it"
    )
}

/// People named by a pronoun or by their names as the subject of a verb of
/// standing ("could you and Sam stand …", "Maria and Ken, please stand …",
/// "we both stand …", "Then Sam stands by the wall") are spelled out as a
/// counted noun ("two people stand …"): each name and each "you", "I",
/// "me" is one person, "we" and "they" two unless a count follows ("we
/// three"). "they" counts only where no noun came before it (otherwise it
/// is those things again). A name is a capitalised word that is no common
/// word; one alone at a sentence's start must also look like a name (not
/// "Metal stands on …") and be followed by "stand(s)" and a place word.
/// A pronoun alone must stand, sit, wait or stay, and not stand something
/// ("you stand two tripods"). Case is dropped here: the words come back
/// in lower case.
fn name_subjects(tokens: Vec<String>) -> Vec<String> {
    let lower: Vec<String> = tokens
        .iter()
        .map(|t| t.chars().flat_map(char::to_lowercase).collect())
        .collect();
    let n = tokens.len();
    let at = |j: usize| lower.get(j).map(String::as_str).unwrap_or("");
    let prev_of = |j: usize| if j == 0 { "" } else { lower[j - 1].as_str() };
    let sentence_start = |j: usize| {
        matches!(
            prev_of(j),
            "" | "." | "!" | "?" | "\n" | ":" | ";" | "(" | ")" | "/"
        )
    };
    let capitalised = |j: usize| {
        let Some(t) = tokens.get(j) else {
            return false;
        };
        t.chars().next().is_some_and(char::is_uppercase)
            && t.chars().count() >= 2
            && t.chars().all(char::is_alphabetic)
            && t.chars().skip(1).any(char::is_lowercase)
            && !not_a_name(&lower[j])
    };
    let mut out: Vec<String> = Vec::with_capacity(n);
    let mut i = 0;
    while i < n {
        // A group: members joined by "," and "and".
        let member = |j: usize| j < n && (capitalised(j) || matches!(at(j), "you" | "i" | "me"));
        let mut end = i;
        let mut members = 0u32;
        let mut names = 0u32;
        let mut named_inside = false;
        if opens_a_subject(prev_of(i)) && member(i) {
            let mut j = i;
            loop {
                members += 1;
                if capitalised(j) {
                    names += 1;
                    named_inside |= !sentence_start(j);
                }
                end = j + 1;
                // "," joins names only ("Sam, Maria and Ken"), not
                // "Sam, you …" (a name called, then one person).
                let joiner = at(end) == "and" || at(end) == "," && capitalised(end + 1);
                if joiner && member(end + 1) {
                    j = end + 1;
                } else if at(end) == "," && at(end + 1) == "and" && member(end + 2) {
                    j = end + 2;
                } else {
                    break;
                }
            }
        }
        let pronoun_alone = members == 0
            && opens_a_subject(prev_of(i))
            && matches!(at(i), "you" | "we" | "i" | "they")
            && (at(i) != "they" || !(0..i).any(|j| noun_word(&[at(j)], 0).is_some()));
        if members == 0 && !pronoun_alone {
            out.push(lower[i].clone());
            i += 1;
            continue;
        }
        if pronoun_alone {
            members = 1;
            end = i + 1;
        }
        // "you two", "we three", "you both": the count of a pronoun.
        let mut count = match at(i) {
            "we" | "they" if pronoun_alone => 2,
            _ => members,
        };
        let mut k = end;
        if names == 0 && members == 1 {
            if let Some(m) = number(at(k)).filter(|m| *m >= 2) {
                count = m;
                k += 1;
            } else if at(k) == "both" {
                count = 2;
                k += 1;
            }
        }
        let verb_at = {
            let mut v = k;
            while v < n && v < k + 4 && is_subject_filler(at(v)) {
                v += 1;
            }
            v
        };
        let verb = at(verb_at);
        let be = lower[k..verb_at.min(n)]
            .iter()
            .any(|w| matches!(w.as_str(), "is" | "are" | "was" | "were" | "be"));
        // "stand two tripods", "stand them up": the verb has an object.
        let after_verb = at(verb_at + 1);
        let transitive = number(after_verb).is_some()
            || matches!(
                after_verb,
                "the" | "these" | "those" | "them" | "it" | "this" | "that" | "some"
            )
            || noun_word(&[after_verb], 0).is_some();
        let place_after = is_place_word(after_verb);
        let accepted = if names == 0 {
            // Pronouns only: a posture, nothing stood up.
            is_posture_verb(verb) && !transitive
        } else if members >= 2 && (names >= 2 && named_inside || members > names) {
            is_person_verb(verb) || be && (is_place_word(verb) || side_word(verb))
        } else if names == 1 && members == 1 && !sentence_start(i) {
            is_person_verb(verb) && !transitive
        } else {
            // One name, or names all at the start of a sentence: only
            // "Sam stands by …".
            members == names
                && lower[i..end].iter().all(|l| looks_like_a_name(l))
                && matches!(verb, "stand" | "stands" | "stood")
                && verb_at == end
                && place_after
        };
        if !accepted {
            out.push(lower[i].clone());
            i += 1;
            continue;
        }
        out.push(count_word(count));
        out.push(if count == 1 { "person" } else { "people" }.into());
        i = k;
    }
    out
}

/// A count as a word [`number`] reads ("two"), or its digits.
fn count_word(n: u32) -> String {
    match n {
        1 => "one".into(),
        2 => "two".into(),
        3 => "three".into(),
        4 => "four".into(),
        5 => "five".into(),
        6 => "six".into(),
        _ => n.to_string(),
    }
}

/// A word of place or posture after "stand": "next", "still", "by" …
fn is_place_word(w: &str) -> bool {
    matches!(
        w,
        "next"
            | "still"
            | "up"
            | "by"
            | "together"
            | "close"
            | "near"
            | "behind"
            | "beside"
            | "in"
            | "at"
            | "there"
            | "here"
            | "side"
            | "apart"
            | "around"
            | "on"
            | "between"
            | "before"
            | "after"
            | "past"
            | "beyond"
            | "right"
            | "far"
            | "just"
            | "quietly"
            | "idle"
            | "opposite"
            | "against"
            | "outside"
            | "inside"
            | "nearby"
            | "shoulder"
            | "back"
    )
}

/// A word that names a side of the gate by itself.
fn side_word(w: &str) -> bool {
    matches!(
        w,
        "before" | "after" | "past" | "beyond" | "behind" | "upstream" | "downstream"
    )
}

/// A length unit's size in metres.
fn length_unit(w: &str, after_digits: bool) -> Option<f64> {
    Some(match w {
        "metre" | "metres" | "meter" | "meters" => 1.0,
        "centimetre" | "centimetres" | "centimeter" | "centimeters" => 0.01,
        "millimetre" | "millimetres" | "millimeter" | "millimeters" => 0.001,
        "foot" | "feet" => 0.3048,
        "inch" | "inches" => 0.0254,
        "yard" | "yards" => 0.9144,
        "m" | "cm" | "mm" | "ft" | "km" | "yd" if after_digits => match w {
            "m" => 1.0,
            "cm" => 0.01,
            "mm" => 0.001,
            "ft" => 0.3048,
            "yd" => 0.9144,
            _ => 1000.0,
        },
        _ => return None,
    })
}

/// Units that are not lengths: time, angle, percent, rates, mass, light.
fn other_unit(w: &str, after_digits: bool) -> bool {
    matches!(
        w,
        "%" | "percent"
            | "seconds"
            | "minute"
            | "minutes"
            | "hour"
            | "hours"
            | "degree"
            | "degrees"
            | "pm"
            | "am"
            | "fps"
            | "hz"
            | "lux"
            | "kg"
            | "kilos"
            | "grams"
            | "pixels"
            | "frames"
            | "volts"
            | "watts"
    ) || after_digits
        && matches!(
            w,
            "s" | "second"
                | "sec"
                | "secs"
                | "min"
                | "mins"
                | "h"
                | "hr"
                | "hrs"
                | "ms"
                | "deg"
                | "g"
                | "px"
                | "v"
                | "w"
                | "k"
                | "mph"
                | "kmh"
        )
}

/// An amount before a unit: a digit, a decimal, a number word, "a", "half".
fn amount(w: &str) -> Option<f64> {
    if let Ok(x) = w.parse::<f64>() {
        return Some(x);
    }
    Some(match w {
        "a" | "an" | "one" => 1.0,
        "half" => 0.5,
        "two" | "couple" => 2.0,
        "three" | "few" => 3.0,
        "four" => 4.0,
        "five" => 5.0,
        "six" => 6.0,
        "seven" => 7.0,
        "eight" => 8.0,
        "nine" => 9.0,
        "ten" => 10.0,
        _ => return None,
    })
}

/// Words after which a number is a name, not a count ("run 14", "test
/// plan 3", "room 2", "version 1.2").
fn is_id_word(w: &str) -> bool {
    matches!(
        w,
        "run"
            | "test"
            | "plan"
            | "room"
            | "step"
            | "trial"
            | "version"
            | "case"
            | "scenario"
            | "session"
            | "experiment"
            | "attempt"
            | "lab"
            | "page"
            | "figure"
            | "fig"
            | "section"
            | "phase"
            | "batch"
            | "id"
            | "number"
            | "setup"
            | "config"
            | "layout"
            | "seed"
            | "episode"
            | "frame"
            | "camera"
            | "cam"
            | "floor"
            | "level"
            | "hall"
            | "table"
            | "building"
            | "day"
            | "week"
            | "sprint"
            | "iteration"
            | "mission"
            | "flight"
            | "rev"
            | "ticket"
            | "issue"
    )
}

/// Numbers that count no obstacle become marks no count reads: a length
/// ("40 cm", "half a metre", "2.5 m") becomes `@len:<metres>`, another
/// quantity ("40 %", "3 pm", "10 s") `@qty`, a clock time ("12:30") and an
/// id after a naming word ("run 14") `@id`; a decimal alone is no count
/// either (it parses as no whole number).
fn mark_quantities(words: Vec<String>) -> Vec<String> {
    let mut out: Vec<String> = Vec::with_capacity(words.len());
    let mut i = 0;
    while i < words.len() {
        let w = words[i].as_str();
        let digits = !w.is_empty() && w.chars().all(|c| c.is_ascii_digit() || c == '.');
        let next = words.get(i + 1).map(String::as_str).unwrap_or("");
        let after = words.get(i + 2).map(String::as_str).unwrap_or("");
        if w.contains(':') && w.starts_with(|c: char| c.is_ascii_digit()) {
            out.push("@id".into());
            i += 1;
            continue;
        }
        if let Some(x) = amount(w) {
            // "half a metre", "half an inch".
            if w == "half" && matches!(next, "a" | "an") {
                if let Some(u) = length_unit(after, false) {
                    out.push(format!("@len:{}", 0.5 * u));
                    i += 3;
                    continue;
                }
            }
            if let Some(u) = length_unit(next, digits) {
                out.push(format!("@len:{}", x * u));
                i += 2;
                continue;
            }
            if other_unit(next, digits) || (next == "o" && after == "clock") {
                out.push("@qty".into());
                i += if next == "o" { 3 } else { 2 };
                continue;
            }
        }
        if digits && out.last().is_some_and(|p| is_id_word(p)) {
            out.push("@id".into());
            i += 1;
            continue;
        }
        out.push(words[i].clone());
        i += 1;
    }
    out
}

/// Does a key name motion ("moving", "walking", "motion")?
fn motion_key(w: &str) -> bool {
    matches!(
        w,
        "moving" | "moves" | "move" | "motion" | "walking" | "walk" | "dynamic" | "mobile"
    )
}

/// Shorthand names of the sides: "pre-gate", "pre_gate", "pre:" before the
/// gate, "post-gate", "post_gate", "post:" after it ("post" alone stays a
/// stand unless "pre" names a side too: "pre: 2 | post: 0").
fn gate_side_keys(words: Vec<String>) -> Vec<String> {
    let at = |i: usize| words.get(i).map(String::as_str).unwrap_or("");
    // "pre gate", "pre_gate", "pre:", "pre=", "pre humans=2".
    let gate_key =
        |i: usize| matches!(at(i + 1), "gate" | "gates") || at(i).split('_').nth(1) == Some("gate");
    let shorthand = |i: usize| gate_key(i) || matches!(at(i + 1), ":" | "=") || at(i + 2) == "=";
    let head = |i: usize| at(i).split('_').next().unwrap_or("");
    let pre_named = (0..words.len()).any(|i| head(i) == "pre" && shorthand(i));
    let mut out = Vec::with_capacity(words.len());
    for (i, w) in words.iter().enumerate() {
        let side = match head(i) {
            "pregate" => Some(("before", true)),
            "postgate" => Some(("after", true)),
            "pre" if shorthand(i) => Some(("before", false)),
            "post" if gate_key(i) || at(i + 2) == "=" || pre_named && shorthand(i) => {
                Some(("after", false))
            }
            _ => None,
        };
        match side {
            Some((s, joined)) => {
                let mut parts: Vec<&str> = w.split('_').collect();
                parts[0] = s;
                if joined {
                    parts.insert(1, "gate");
                }
                out.push(parts.join("_"));
            }
            None => out.push(w.clone()),
        }
    }
    out
}

/// "2 soft", "0 hard": the kind words used as a noun in shorthand ("pre: 2
/// soft close") count obstacles of that kind ("2 soft obstacles").
fn kind_counts(words: Vec<String>) -> Vec<String> {
    let mut out: Vec<String> = Vec::with_capacity(words.len());
    for (i, w) in words.iter().enumerate() {
        out.push(w.clone());
        let counted = i > 0
            && (words[i - 1].parse::<u32>().is_ok()
                || matches!(
                    words[i - 1].as_str(),
                    "zero" | "no" | "one" | "two" | "three" | "four" | "five" | "six"
                ));
        let next = words.get(i + 1).map(String::as_str).unwrap_or("");
        let noun_next = noun_word(&[next], 0).is_some() || next == "ones";
        if matches!(w.as_str(), "soft" | "hard") && counted && !noun_next {
            out.push("obstacles".into());
        }
    }
    out
}

/// Key=value shorthand read as its words ("kind=hard before=2 close
/// moving=no", "b: 2", "moving_goal=yes"): each pair becomes a clause of
/// its own, its key spelled out ("b" before, "a" after) and a yes/no value
/// on a motion key said as "moving" or "not moving". ":" makes a pair only
/// after a one-word key at a clause's start; words joined by "_" are split.
/// A noun key counts its value: "humans=2" is "2 humans", "stands=0" and
/// "people=none" "0 stands", "0 people" (no stand, no person: no kind). A
/// side key on its own ("pre_gate humans=2 gap=0.3m", "post_gate: …")
/// puts the counts and gaps after it on its side, up to the end of the
/// clause (";", ".", "|"), unless a key names a side itself. A side key's
/// count ("before=2") counts obstacles of any kind.
fn spell_out_keys(words: Vec<String>) -> Vec<String> {
    let boundary = |w: &str| {
        matches!(
            w,
            "." | "," | ";" | ":" | "!" | "?" | "(" | ")" | "/" | "\n" | "="
        )
    };
    let short_key = |w: &str| {
        matches!(
            w,
            "kind"
                | "type"
                | "b"
                | "a"
                | "before"
                | "after"
                | "goal"
                | "spacing"
                | "moving"
                | "motion"
                | "walking"
                | "static"
                | "moving_goal"
                | "goal_moving"
        )
    };
    let mut out: Vec<String> = Vec::with_capacity(words.len());
    let mut i = 0;
    let spell = |w: &str| -> Vec<String> {
        w.split('_')
            .filter(|s| !s.is_empty())
            .map(str::to_string)
            .collect()
    };
    let is_side = |k: &str| matches!(k, "before" | "after" | "upstream" | "downstream");
    let mut enclosing: Option<String> = None;
    while i < words.len() {
        let w = words[i].as_str();
        let sep = words.get(i + 1).map(String::as_str).unwrap_or("");
        let value = words.get(i + 2).map(String::as_str).unwrap_or("");
        let at_start = i == 0 || boundary(&words[i - 1]);
        let pair = !boundary(w)
            && !value.is_empty()
            && !boundary(value)
            && (sep == "=" || sep == ":" && at_start && short_key(w));
        if !pair {
            if matches!(w, ";" | "." | "!" | "?" | "\n") {
                enclosing = None;
            }
            if let Some(side) = spell(w).into_iter().find(|k| is_side(k)) {
                enclosing = Some(side);
            }
            if w != "=" {
                out.extend(spell(w));
            }
            i += 1;
            continue;
        }
        let mut key: Vec<String> = spell(w);
        for k in key.iter_mut() {
            match k.as_str() {
                "b" | "bef" => *k = "before".into(),
                "a" | "aft" => *k = "after".into(),
                _ => {}
            }
        }
        out.push(",".into());
        if key.iter().any(|k| motion_key(k)) {
            let rest: Vec<String> = key.iter().filter(|k| !motion_key(k)).cloned().collect();
            match value {
                "no" | "false" | "0" | "off" | "n" | "none" | "never" => {
                    out.extend(rest);
                    out.extend(["not".to_string(), "moving".to_string()]);
                }
                "yes" | "true" | "1" | "on" | "y" => {
                    out.extend(rest);
                    out.push("moving".into());
                }
                _ => {
                    out.extend(key);
                    out.extend(spell(value));
                }
            }
        } else if key.iter().any(|k| noun_word(&[k.as_str()], 0).is_some()) {
            // "humans=2", "pre_humans=1": the value counts the noun.
            let (nouns, rest): (Vec<String>, Vec<String>) = key
                .into_iter()
                .filter(|k| !matches!(k.as_str(), "n" | "num" | "count" | "nr" | "no"))
                .partition(|k| noun_word(&[k.as_str()], 0).is_some());
            if !rest.iter().any(|k| is_side(k)) {
                out.extend(enclosing.clone());
            }
            out.extend(rest);
            match value {
                "none" | "no" | "zero" | "false" | "n" => out.push("0".into()),
                "yes" | "true" | "y" => {}
                v if number(v).is_some() => out.push(v.to_string()),
                v => out.extend(spell(v)),
            }
            out.extend(nouns);
        } else if matches!(key.as_slice(), [k] if is_side(k)) && number(value).is_some() {
            // "before=2", "b: 0": obstacles of any kind (not the noun of the
            // pair before: "stands=0 before=2" is no stand).
            // "before: 1 hard", "b=2 humans": the words after name them.
            let then = words.get(i + 3).map(String::as_str).unwrap_or("");
            out.extend(key);
            out.push(value.to_string());
            if !matches!(then, "soft" | "hard") && noun_word(&[then], 0).is_none() {
                out.push("obstacles".into());
            }
        } else {
            if matches!(
                key.as_slice(),
                [k] if matches!(k.as_str(), "gap" | "spacing" | "distance" | "separation")
            ) {
                out.extend(enclosing.clone());
            }
            out.extend(key);
            out.extend(spell(value));
        }
        i += 3;
    }
    out
}

/// How a clause ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Cut {
    /// A conjunction ("and", "plus", "with") joins it to the next.
    Joined,
    /// A colon: it heads what follows ("Humans detected: 1", "After the gate:").
    Colon,
    Other,
}

/// Clauses: cut at punctuation and at words that join clauses; each with
/// how it ends. "between the start and the gate" is one place, not two
/// clauses: an "and" right after "between" and a place is kept.
fn split_clauses(words: &[String]) -> Vec<(Vec<String>, Cut)> {
    let mut out = Vec::new();
    let mut cur: Vec<String> = Vec::new();
    for w in words {
        let joins = matches!(w.as_str(), "and" | "plus" | "with" | "alongside");
        let between = w == "and"
            && cur.len() >= 2
            && cur[cur.len().saturating_sub(4)..cur.len() - 1]
                .iter()
                .any(|p| p == "between");
        let cut = !between
            && (joins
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

/// The side of the gate a clause speaks of, if any.
fn side_of(c: &[&str]) -> Option<Side> {
    let has = |w: &str| c.contains(&w);
    let seq = |a: &str, b: &str| c.windows(2).any(|p| p[0] == a && p[1] == b);
    // "from the start to the gate", "between the gate and the goal".
    let span = c
        .iter()
        .any(|w| matches!(*w, "between" | "from" | "to" | "till" | "until" | "towards"));
    // "the start side", "the goal end", "the far half": an end of the room
    // and a part of it.
    let region = |end: fn(&str) -> bool| {
        c.windows(2).any(|p| {
            end(p[0])
                && matches!(
                    p[1],
                    "side"
                        | "end"
                        | "half"
                        | "area"
                        | "zone"
                        | "part"
                        | "section"
                        | "portion"
                        | "segment"
                        | "stretch"
                )
        })
    };
    let region_before = region(|w| is_start_word(w) || matches!(w, "near" | "this"));
    let region_after = region(|w| is_goal_word(w) || matches!(w, "far" | "exit" | "other"));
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
        || (span && has("gate") && c.iter().any(|w| is_goal_word(w)))
        || region_after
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
        || (span && has("gate") && c.iter().any(|w| is_start_word(w)))
        || region_before
        || seq("run", "in")
        || seq("run", "up")
        || seq("lead", "in")
        || near_word(c, "start");
    // "one on each side of the room" speaks of the walls (spacing), not
    // of the gate.
    let gate_sides = (0..c.len()).any(|i| matches!(c[i], "side" | "sides") && !room_side(c, i));
    let each = (has("each") || has("either") || has("both"))
        && gate_sides
        && !seq("far", "side")
        && !seq("near", "side")
        || seq("both", "sides") && gate_sides;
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

/// The room's start end, before the gate.
fn is_start_word(w: &str) -> bool {
    matches!(
        w,
        "start" | "starting" | "entry" | "entrance" | "launch" | "takeoff" | "departure"
    )
}

/// The room's goal end, after the gate.
fn is_goal_word(w: &str) -> bool {
    matches!(
        w,
        "goal" | "finish" | "target" | "destination" | "landing" | "arrival"
    )
}

/// Is `c[i]` ("side", "sides") a side of the room rather than of the gate
/// ("each side of the room", "both sides of the hall")?
fn room_side(c: &[&str], i: usize) -> bool {
    c.get(i + 1) == Some(&"of")
        && c[(i + 2).min(c.len())..(i + 4).min(c.len())]
            .iter()
            .any(|w| is_room_word(w))
}

fn is_room_word(w: &str) -> bool {
    matches!(
        w,
        "room"
            | "hall"
            | "arena"
            | "space"
            | "lab"
            | "corridor"
            | "area"
            | "field"
            | "court"
            | "gym"
            | "studio"
            | "floor"
            | "course"
            | "track"
            | "hallway"
            | "venue"
            | "enclosure"
            | "cage"
            | "net"
    )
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
        // "not … any stands", "don't have any poles": none.
        if w == "any"
            && c[j.saturating_sub(4)..j]
                .iter()
                .any(|p| matches!(*p, "not" | "t" | "never" | "without" | "no" | "nor"))
        {
            return Some(Count::N(0));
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
        // "no humans or stands", "neither people nor stands": the negation
        // counts every noun it joins.
        if w == "nor" || w == "neither" && c[i..].contains(&"nor") {
            return Some(Count::N(0));
        }
        if w == "or" && j > 0 && noun_at(c, j - 1).is_some() {
            if let Some(Count::N(0)) = count_before(c, j - 1) {
                return Some(Count::N(0));
            }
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
    // "one …, the other …".
    if w == "other" && i > 0 && c[i - 1] == "the" {
        // "the other two" is two.
        return c.get(i + 1).and_then(|n| number(n)).or(Some(1));
    }
    number(w)
}

/// Is `c[i]` a noun naming an obstacle (and is it plural)? In a compound
/// the last noun is the head: "lamp stands" and "tripod stand" are one
/// stand each, "human obstacles" are people. A generic noun after "as"
/// ("two people as obstacles") names a role, not more obstacles.
fn noun_at(c: &[&str], i: usize) -> Option<(Noun, bool)> {
    let (noun, plural) = noun_word(c, i)?;
    let next = (i + 1 < c.len()).then(|| noun_word(c, i + 1)).flatten();
    match (noun, next) {
        (Noun::Stand, Some((Noun::Stand | Noun::Generic, _)))
        | (Noun::Person, Some((Noun::Generic, _))) => return None,
        _ => {}
    }
    if noun == Noun::Generic {
        if c[i.saturating_sub(3)..i].contains(&"as") {
            return None;
        }
        if let Some((n @ (Noun::Person | Noun::Stand), _)) =
            (i > 0).then(|| noun_word(c, i - 1)).flatten()
        {
            return Some((n, plural));
        }
    }
    Some((noun, plural))
}

/// A single word naming an obstacle (and whether it is plural).
fn noun_word(c: &[&str], i: usize) -> Option<(Noun, bool)> {
    let w = c[i];
    let prev = if i > 0 { c[i - 1] } else { "" };
    let next = c.get(i + 1).copied().unwrap_or("");
    let person = |plural| Some((Noun::Person, plural));
    let stand = |plural| Some((Noun::Stand, plural));
    match w {
        "human" | "person" | "man" | "woman" | "pedestrian" | "individual" | "child" | "kid"
        | "visitor" | "operator" | "worker" | "guy" | "lady" | "boy" | "girl" | "walker"
        | "student" | "researcher" | "colleague" | "technician" | "engineer" | "pilot"
        | "spectator" | "bystander" | "guest" | "passerby" | "onlooker" | "member"
        | "volunteer" | "participant" | "actor" | "tester" | "teammate" | "helper"
        | "assistant" | "intern" | "attendee" | "jogger" | "runner" | "wanderer" | "ppl"
        | "dude" | "friend" | "classmate" | "coworker" | "stranger" => person(false),
        "humans" | "persons" | "people" | "men" | "women" | "pedestrians" | "individuals"
        | "children" | "kids" | "visitors" | "operators" | "workers" | "guys" | "ladies"
        | "boys" | "girls" | "walkers" | "students" | "researchers" | "colleagues"
        | "technicians" | "engineers" | "pilots" | "spectators" | "bystanders" | "guests"
        | "passersby" | "onlookers" | "folks" | "staff" | "volunteers" | "participants"
        | "actors" | "testers" | "teammates" | "helpers" | "assistants" | "interns"
        | "attendees" | "joggers" | "runners" | "wanderers" | "dudes" | "friends"
        | "classmates" | "coworkers" | "strangers" => person(true),
        // The gate's own posts are not obstacles; a stand is, unless the
        // word is the verb ("a woman stands before the gate").
        "stand" | "stands" => {
            let prev2 = if i > 1 { c[i - 2] } else { "" };
            let plural = w == "stands";
            // "two light stands right next to …", "a tall stand near it":
            // a count or a determiner before it (one adjective between
            // allowed) makes it the noun.
            let counted = [prev, prev2].iter().any(|p| {
                if plural {
                    number(p).is_some_and(|n| n != 1)
                        || matches!(*p, "the" | "these" | "those" | "both" | "all" | "several")
                } else {
                    matches!(
                        *p,
                        "a" | "an"
                            | "one"
                            | "the"
                            | "this"
                            | "each"
                            | "every"
                            | "another"
                            | "single"
                            | "lone"
                            | "its"
                            | "any"
                            | "no"
                            | "per"
                    )
                }
            });
            // A subject or a modal right before it: a person ("two people
            // stand"), a pronoun ("you stand", "they stand"), "please
            // stand", "could stand", "to stand"; "tripods stand" (a plural
            // noun, then the verb's plural form).
            let subject = noun_at_person(prev)
                || matches!(
                    prev,
                    "who"
                        | "that"
                        | "he"
                        | "she"
                        | "it"
                        | "they"
                        | "which"
                        | "to"
                        | "i"
                        | "you"
                        | "we"
                        | "us"
                        | "them"
                        | "please"
                        | "pls"
                        | "can"
                        | "could"
                        | "will"
                        | "would"
                        | "should"
                        | "must"
                        | "shall"
                        | "may"
                        | "might"
                        | "ll"
                        | "let"
                        | "t"
                )
                || !plural && noun_word(&[prev], 0).is_some_and(|(_, pl)| pl);
            // Words that only follow the verb ("stands still", "stand up",
            // "stand together"); others ("next", "close", "in", "on", "side")
            // follow the noun too ("light stands side by side", "stands in
            // the image"), so they make the verb only of an imperative
            // ("stand next to each other") or after a plural count ("two
            // stand close together").
            let verb_only = matches!(
                next,
                "still"
                    | "up"
                    | "around"
                    | "there"
                    | "here"
                    | "by"
                    | "right"
                    | "just"
                    | "quietly"
                    | "idle"
                    | "together"
                    | "apart"
            );
            let plural_subject = !plural
                && (prev.is_empty()
                    || number(prev).is_some_and(|n| n != 1)
                    || matches!(prev, "both" | "all" | "several"));
            let verb = subject
                || !counted && (verb_only || is_place_word(next) && plural_subject)
                // "one stands", "the other stands": a singular subject
                // makes "stands" the verb.
                || plural
                    && matches!(
                        prev,
                        "one"
                            | "another"
                            | "other"
                            | "each"
                            | "every"
                            | "someone"
                            | "somebody"
                            | "everyone"
                            | "nobody"
                            | "noone"
                    );
            if verb {
                None
            } else {
                stand(plural)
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
    noun_word(&[w], 0).is_some_and(|(n, _)| n == Noun::Person)
}

/// Words that say a kind without counting: "alive", "inanimate", "soft
/// obstacles", "mixed".
fn kind_word(c: &[&str], i: usize) -> Option<SceneKind> {
    let next = c.get(i + 1).copied().unwrap_or("");
    match c[i] {
        "alive" | "living" | "animate" => Some(SceneKind::Soft),
        "inanimate" | "rigid" => Some(SceneKind::Hard),
        // "soft obstacles", "kind hard", or the word alone ("hard / 1 before").
        "soft" | "hard"
            if matches!(next, "obstacle" | "obstacles" | "ones")
                || c.len() == 1
                || i > 0 && matches!(c[i - 1], "kind" | "type" | "scene" | "setup") =>
        {
            Some(if c[i] == "soft" {
                SceneKind::Soft
            } else {
                SceneKind::Hard
            })
        }
        "mixed" => Some(SceneKind::Mixed),
        _ => None,
    }
}

/// Is the kind word at `i` denied: its noun counted as none ("no soft
/// obstacles", "0 hard obstacles"), or the word negated ("nothing alive")?
fn kind_denied(c: &[&str], i: usize) -> bool {
    let noun_zero = c
        .get(i + 1)
        .is_some_and(|n| noun_word(&[n], 0).is_some() || *n == "ones")
        && matches!(count_before(c, i + 1), Some(Count::N(0)));
    let negated = c[i.saturating_sub(2)..i].iter().any(|w| {
        matches!(
            *w,
            "no" | "not" | "nothing" | "none" | "zero" | "without" | "0"
        )
    });
    noun_zero || negated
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
    // A stated distance ("40 cm between them", "2.5 m apart") says the
    // spacing by itself: under 0.6 m is close, over 1.2 m wide (the
    // threshold is 20 % of the arena's width: 0.6 m in a 3 m room, 1.2 m
    // in a 6 m one); between, it says nothing, and "apart" then is only
    // the frame of the distance.
    let distance = c
        .iter()
        .find_map(|w| w.strip_prefix("@len:")?.parse::<f64>().ok());
    let framed = distance.is_some()
        && (has("apart")
            || has("between")
            || has("gap")
            || has("spacing")
            || has("spaced")
            || has("separation")
            || has("separated")
            || seq("each", "other")
            || seq("one", "another"));
    if let Some(d) = distance.filter(|_| framed) {
        if d < 0.6 {
            return Some(Spacing::Close);
        }
        if d > 1.2 {
            return Some(Spacing::Wide);
        }
    }
    // "one on each side of the room", "at opposite walls", "either wall".
    let walls = (0..c.len()).any(|i| {
        matches!(
            c[i],
            "each" | "either" | "both" | "opposite" | "different" | "separate"
        ) && c.get(i + 1).is_some_and(|n| {
            matches!(*n, "wall" | "walls" | "corner" | "corners")
                || matches!(*n, "side" | "sides" | "end" | "ends") && room_side(c, i + 1)
        })
    });
    let wide = has("apart") && !framed
        || walls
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
/// (Some(false)), or neither. A motion word under a negation earlier in
/// its clause ("not walking", "neither moves", "don't move them", "no
/// walking") says stillness; a stillness word under one ("not static",
/// "won't stay put") says motion.
fn motion_of(c: &[&str]) -> Option<bool> {
    let has = |w: &str| c.contains(&w);
    let negated_at = |i: usize| c[..i].iter().any(|w| is_motion_negator(w));
    let mut moves = false;
    let mut still = c
        .iter()
        .any(|w| matches!(*w, "nothing" | "nobody" | "noone" | "none"));
    for i in 0..c.len() {
        let m = is_motion_word(c, i);
        let s = is_still_word(c, i);
        if !m && !s {
            continue;
        }
        if m != negated_at(i) {
            moves = true;
        } else {
            still = true;
        }
    }
    // "they don't", "it isn't": a bare negated auxiliary, no verb after.
    if !moves && !still {
        let aux = c
            .windows(2)
            .any(|p| matches!(p[0], "don" | "doesn" | "isn" | "aren") && p[1] == "t");
        still = aux && !has("matter");
    }
    match (moves, still) {
        (true, false) => Some(true),
        (false, true) => Some(false),
        (true, true) => Some(false),
        _ => None,
    }
}

/// Words that put a motion word under negation ("not", "no", "never",
/// "neither", the "t" of "don't", "stopped").
fn is_motion_negator(w: &str) -> bool {
    matches!(
        w,
        "not"
            | "no"
            | "never"
            | "neither"
            | "nor"
            | "none"
            | "nothing"
            | "nobody"
            | "noone"
            | "t"
            | "cannot"
            | "without"
            | "zero"
            | "stop"
            | "stops"
            | "stopped"
            | "nowhere"
            | "hardly"
            | "barely"
    )
}

/// A word saying something moves.
fn is_motion_word(c: &[&str], i: usize) -> bool {
    let next = c.get(i + 1).copied().unwrap_or("");
    match c[i] {
        "walk" | "walks" | "walking" | "walked" | "moving" | "moves" | "move" | "moved"
        | "wander" | "wanders" | "wandering" | "pacing" | "paces" | "pace" | "strolling"
        | "strolls" | "stroll" | "running" | "runs" | "jogging" | "jogs" | "crossing"
        | "crosses" | "roll" | "rolls" | "rolling" | "rolled" | "pushed" | "pushing"
        | "drifting" | "drifts" | "sliding" | "slides" | "dynamic" | "motion" | "mobile"
        | "relocating" | "relocated" | "relocates" | "repositioned" | "repositioning"
        | "shifting" | "shifts" | "shifted" | "travelling" | "traveling" | "roaming" | "roams"
        | "circling" | "dragged" | "wheeled" | "carried" | "carrying" | "carries" | "striding"
        | "strides" | "marching" | "patrolling" | "shuffling" | "displaced" => true,
        // "changes position", "mid-stride".
        "changes" | "changing" | "change" | "changed" => {
            matches!(
                next,
                "position" | "positions" | "place" | "places" | "location"
            )
        }
        "stride" => i > 0 && c[i - 1] == "mid",
        _ => false,
    }
}

/// A word saying something stays where it is.
fn is_still_word(c: &[&str], i: usize) -> bool {
    let prev = if i > 0 { c[i - 1] } else { "" };
    let stay = |w: &str| {
        matches!(
            w,
            "stay"
                | "stays"
                | "staying"
                | "stayed"
                | "remain"
                | "remains"
                | "remaining"
                | "remained"
                | "keep"
                | "keeps"
                | "kept"
                | "hold"
                | "holds"
                | "holding"
                | "held"
                | "stand"
                | "stands"
                | "standing"
                | "stood"
                | "sit"
                | "sits"
                | "sitting"
                | "sat"
                | "stock"
                | "perfectly"
                | "completely"
                | "totally"
                | "fixed"
        )
    };
    match c[i] {
        "stationary" | "static" | "motionless" | "immobile" | "fixed" | "unmoving" | "frozen"
        | "parked" | "anchored" | "statue" | "statues" => true,
        "still" | "put" => stay(prev),
        // "fixed in place", "stay in place".
        "place" => prev == "in" && i >= 2 && stay(c[i - 2]),
        _ => false,
    }
}

/// A person's name that says motion ("walkers", "joggers").
fn is_motion_noun(w: &str) -> bool {
    matches!(
        w,
        "walker"
            | "walkers"
            | "jogger"
            | "joggers"
            | "runner"
            | "runners"
            | "wanderer"
            | "wanderers"
    )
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

    #[test]
    fn negated_motion_is_stillness() {
        for t in [
            "two people before the gate; the two of them are not walking",
            "a woman after the gate. No pacing around, please.",
            "a cone and a barrel before the gate, neither rolls",
            "one visitor past the gate who should never wander off",
            "a pole before the gate. Please don't push it around.",
            "two bystanders past the gate, none of them moving",
            "a tripod before the gate, it stays put",
            "one person after the gate, she remains still",
        ] {
            assert_eq!(f(t).moving, Some(false), "{t}");
        }
        // A stillness word under a negation is motion.
        assert_eq!(
            f("one pedestrian before the gate who is not stationary").moving,
            Some(true)
        );
        // The negation of another clause does not reach the verb.
        assert_eq!(
            f("no stands anywhere; a man strolls after the gate").moving,
            Some(true)
        );
    }

    #[test]
    fn numbers_that_count_nothing() {
        let q =
            f("Session at 09:45, brightness 75%. A barrel after the gate, 3.5 m from the wall.");
        assert_eq!((q.before_gate, q.after_gate), (None, Some(1)));
        assert_eq!(q.total, None);
        let q = f("For trial 7 put one cone before the gate and nothing after it.");
        assert_eq!((q.before_gate, q.after_gate), (Some(1), Some(0)));
        let q = f("Version 2.1 of the layout: two humans before the gate, about 30 cm apart.");
        assert_eq!((q.before_gate, q.after_gate), (Some(2), None));
        assert_eq!(q.spacing_before, Some(Spacing::Close));
        let q =
            f("two poles after the gate, roughly 2.5 metres between them; the run starts at 3pm");
        assert_eq!((q.before_gate, q.after_gate), (None, Some(2)));
        assert_eq!(q.spacing_after, Some(Spacing::Wide));
        // A distance in between says no spacing, and "apart" alone does not
        // make it wide.
        let q = f("two poles after the gate, a metre apart");
        assert_eq!(q.spacing_after, None);
    }

    #[test]
    fn sides_named_after_the_ends_of_the_room() {
        let q = f("one bollard on the start side of the gate, two on the goal side");
        assert_eq!((q.before_gate, q.after_gate), (Some(1), Some(2)));
        let q = f("a man at the entry side; the exit side has a tripod");
        assert_eq!(q.kind, Some(SceneKind::Mixed));
        assert_eq!((q.before_gate, q.after_gate), (Some(1), Some(1)));
        let q = f(
            "A lone woman waits between the gate and the goal. Nobody from the start to the gate.",
        );
        assert_eq!((q.before_gate, q.after_gate), (Some(0), Some(1)));
        let q = f("two drums at the goal end, spread out. The run-in is clear.");
        assert_eq!((q.before_gate, q.after_gate), (Some(0), Some(2)));
        assert_eq!(q.spacing_after, Some(Spacing::Wide));
        let q = f("The far half of the room holds a pylon. The near half: nothing there.");
        assert_eq!((q.before_gate, q.after_gate), (Some(0), Some(1)));
        let q = f("Between the start and the gate, a crate. Past the gate, empty.");
        assert_eq!((q.before_gate, q.after_gate), (Some(1), Some(0)));
    }

    #[test]
    fn key_value_and_slash_shorthand() {
        let q = f("kind=soft b=1 a=2 wide moving=yes");
        assert_eq!(q.kind, Some(SceneKind::Soft));
        assert_eq!((q.before_gate, q.after_gate), (Some(1), Some(2)));
        assert_eq!(q.spacing_after, Some(Spacing::Wide));
        assert_eq!(q.moving, Some(true));
        let q = f("soft / 0 before / 2 after close / moving");
        assert_eq!(q.kind, Some(SceneKind::Soft));
        assert_eq!((q.before_gate, q.after_gate), (Some(0), Some(2)));
        assert_eq!(q.spacing_after, Some(Spacing::Close));
        assert_eq!(q.moving, Some(true));
        let q = f("type: hard; before: 1, after: 1; motion: no; moving_goal=true");
        assert_eq!(q.kind, Some(SceneKind::Hard));
        assert_eq!((q.before_gate, q.after_gate), (Some(1), Some(1)));
        assert_eq!(q.moving, Some(false));
        assert_eq!(q.moving_goal, Some(true));
    }

    #[test]
    fn sides_of_the_room_are_spacing() {
        let q = f("two tripods past the gate, one on each side of the hall");
        assert_eq!((q.before_gate, q.after_gate), (None, Some(2)));
        assert_eq!(q.spacing_after, Some(Spacing::Wide));
        let q = f("before the gate two women stand by opposite walls");
        assert_eq!(q.before_gate, Some(2));
        assert_eq!(q.spacing_before, Some(Spacing::Wide));
        let q = f("two cones, one on each side of the gate");
        assert_eq!((q.before_gate, q.after_gate), (Some(1), Some(1)));
        let q = f("a pole before the gate and another after it: one each side");
        assert_eq!((q.before_gate, q.after_gate), (Some(1), Some(1)));
    }

    #[test]
    fn counts_placed_by_a_later_sentence() {
        let q = f("There is 1 bollard and 1 woman. The woman stands after the gate; the bollard is before it.");
        assert_eq!(q.kind, Some(SceneKind::Mixed));
        assert_eq!((q.before_gate, q.after_gate), (Some(1), Some(1)));
        let q =
            f("People found: 2 (before the gate, close together). After the gate: 0. Tripods: 0.");
        assert_eq!(q.kind, Some(SceneKind::Soft));
        assert_eq!((q.before_gate, q.after_gate), (Some(2), Some(0)));
        assert_eq!(q.spacing_before, Some(Spacing::Close));
        let q = f("Poles: 2. Before the gate: 0. After the gate: 2. People: none.");
        assert_eq!(q.kind, Some(SceneKind::Hard));
        assert_eq!((q.before_gate, q.after_gate), (Some(0), Some(2)));
        assert!(!q.people);
        let q = f("I see no people or poles before the gate, and one person after it.");
        assert_eq!((q.before_gate, q.after_gate), (Some(0), Some(1)));
    }

    #[test]
    fn near_the_goal_is_a_place() {
        let q = f("Two strolling visitors: one roams from the start to the gate, the other roams by the goal past the gate.");
        assert_eq!(q.kind, Some(SceneKind::Soft));
        assert_eq!((q.before_gate, q.after_gate), (Some(1), Some(1)));
        assert_eq!(q.moving, Some(true));
        assert_ne!(q.moving_goal, Some(true));
        let q = f("a tripod before the gate; the goal marker is relocated and changes position");
        assert_eq!(q.moving_goal, Some(true));
        assert_ne!(q.moving, Some(true));
        let q = f("three stands: two lamp stands before the gate and one after");
        assert_eq!((q.before_gate, q.after_gate), (Some(2), Some(1)));
    }

    #[test]
    fn stand_as_a_verb_after_people_and_before_a_place() {
        // "you and <Name>", names joined by "and": people, counted.
        let q = f("could you and Sam stand next to each other before the gate");
        assert_eq!(q.kind, Some(SceneKind::Soft));
        assert_eq!(q.before_gate, Some(2));
        assert_eq!(q.spacing_before, Some(Spacing::Close));
        assert!(q.people);
        let q = f("Maria and Ken, please stand close together after the gate");
        assert_eq!(q.kind, Some(SceneKind::Soft));
        assert_eq!(q.after_gate, Some(2));
        assert_eq!(q.spacing_after, Some(Spacing::Close));
        assert!(q.people);
        let q = f("Before the gate Lena, Omar and Priya will stand far apart; nothing after it.");
        assert_eq!(q.kind, Some(SceneKind::Soft));
        assert_eq!((q.before_gate, q.after_gate), (Some(3), Some(0)));
        let q = f("Then Tom stands by the left wall past the gate.");
        assert_eq!((q.kind, q.after_gate), (Some(SceneKind::Soft), Some(1)));
        let q = f("Jo stands beside the gate entrance, on the start side.");
        assert_eq!(q.kind, Some(SceneKind::Soft));
        // Pronoun subjects: "we" two, "you two" two, "you" one.
        let q = f("we stand side by side after the gate");
        assert_eq!((q.kind, q.after_gate), (Some(SceneKind::Soft), Some(2)));
        let q = f("you two stand apart in front of the gate");
        assert_eq!((q.kind, q.before_gate), (Some(SceneKind::Soft), Some(2)));
        let q = f("Please stand near the goal, past the gate.");
        assert!(q.people || q.kind != Some(SceneKind::Hard), "{q:?}");
        let q = f("Stand next to each other before the gate, the two of you.");
        assert_ne!(q.kind, Some(SceneKind::Hard));
        // The noun stays a noun.
        let q = f("A pair of light stands side by side at the gate entrance.");
        assert_eq!((q.kind, q.before_gate), (Some(SceneKind::Hard), Some(2)));
        let q = f("There are four cylindrical stands in this image, two before the gate.");
        assert_eq!(q.kind, Some(SceneKind::Hard));
        let q = f("a tall stand next to the gate post, before the gate");
        assert_eq!((q.kind, q.before_gate), (Some(SceneKind::Hard), Some(1)));
        let q = f("Metal stands on each side of the gate, one a side.");
        assert_eq!(q.kind, Some(SceneKind::Hard));
        assert!(!q.people);
        // "you" who stands something up, a name called: no person there.
        let q = f("could you stand two tripods before the gate");
        assert_eq!((q.kind, q.before_gate), (Some(SceneKind::Hard), Some(2)));
        assert!(!q.people);
        let q = f("hey Sam, can you set up two poles after the gate?");
        assert_eq!(q.kind, Some(SceneKind::Hard));
        assert!(!q.people);
        // "they" after things is those things.
        let q = f("two cones after the gate; they stand close together");
        assert_eq!((q.kind, q.after_gate), (Some(SceneKind::Hard), Some(2)));
        assert!(!q.people);
    }

    #[test]
    fn a_noun_counted_as_none_gives_no_kind() {
        for t in [
            "no stands",
            "stands=0",
            "stands: 0",
            "zero tripods",
            "without any poles",
            "there aren't any stands here",
            "no hard obstacles",
            "0 hard obstacles in the room",
        ] {
            let q = f(t);
            assert_eq!(q.kind, None, "{t}: {q:?}");
            assert!(!q.people, "{t}");
        }
        let q = f("humans=0");
        assert_eq!(q.kind, None);
        assert!(!q.people);
        // A zero count beside a counted noun: only the counted one is kind.
        let q = f("people=1 stands=0");
        assert_eq!(q.kind, Some(SceneKind::Soft));
        assert!(q.people);
        let q = f("two women before the gate, no stands, zero tripods, without any poles");
        assert_eq!(q.kind, Some(SceneKind::Soft));
        let q = f("2 soft obstacles before the gate, no hard obstacles");
        assert_eq!(q.kind, Some(SceneKind::Soft));
        let q = f("humans=2 stands=0 before=2 after=0");
        assert_eq!(q.kind, Some(SceneKind::Soft));
        assert_eq!((q.before_gate, q.after_gate), (Some(2), Some(0)));
        let q = f("tripods=2, humans=0");
        assert_eq!(q.kind, Some(SceneKind::Hard));
        assert!(!q.people);
    }

    #[test]
    fn key_value_counts_and_their_side() {
        let q = f("humans=2");
        assert_eq!((q.kind, q.total), (Some(SceneKind::Soft), Some(2)));
        let q = f("pre_gate humans=2 gap=0.3m");
        assert_eq!(q.kind, Some(SceneKind::Soft));
        assert_eq!(q.before_gate, Some(2));
        assert_eq!(q.spacing_before, Some(Spacing::Close));
        let q = f("post_gate humans=2 gap=2m; pre_gate humans=0");
        assert_eq!(q.kind, Some(SceneKind::Soft));
        assert_eq!((q.before_gate, q.after_gate), (Some(0), Some(2)));
        assert_eq!(q.spacing_after, Some(Spacing::Wide));
        let q = f("pre-gate: people=1 stands=1 | post-gate: stands=0");
        assert_eq!(q.kind, Some(SceneKind::Mixed));
        assert_eq!((q.before_gate, q.after_gate), (Some(2), Some(0)));
        let q = f("upstream humans=2 gap=0.3m (tight); downstream humans=1");
        assert_eq!((q.before_gate, q.after_gate), (Some(2), Some(1)));
        assert_eq!(q.spacing_before, Some(Spacing::Close));
        let q = f("post humans=2 gap=0.4m, pre humans=0");
        assert_eq!((q.before_gate, q.after_gate), (Some(0), Some(2)));
        // A side in the pair's own key wins over the enclosing one.
        let q = f("pre_gate humans_after=1");
        assert_eq!((q.before_gate, q.after_gate), (None, Some(1)));
        // The gate's posts are no stands, "post" alone still one.
        let q = f("a post after the gate");
        assert_eq!((q.kind, q.after_gate), (Some(SceneKind::Hard), Some(1)));
    }

    #[test]
    fn soft_and_hard_as_a_counted_kind() {
        let q = f("pre: 2 soft close | post: 0 | static");
        assert_eq!(q.kind, Some(SceneKind::Soft));
        assert_eq!((q.before_gate, q.after_gate), (Some(2), Some(0)));
        assert_eq!(q.spacing_before, Some(Spacing::Close));
        assert_eq!(q.moving, Some(false));
        assert!(q.people);
        let q = f("before: 1 hard; after: 2 hard wide; moving");
        assert_eq!(q.kind, Some(SceneKind::Hard));
        assert_eq!((q.before_gate, q.after_gate), (Some(1), Some(2)));
        assert_eq!(q.spacing_after, Some(Spacing::Wide));
        let q = f("pre: 0 | post: 2 soft apart ; walking");
        assert_eq!(q.kind, Some(SceneKind::Soft));
        assert_eq!((q.before_gate, q.after_gate), (Some(0), Some(2)));
        assert_eq!(q.moving, Some(true));
        // "a soft landing" counts nothing.
        assert_eq!(
            f("a tripod before the gate, a soft landing").kind,
            Some(SceneKind::Hard)
        );
    }

    #[test]
    fn a_named_person_means_people() {
        for t in [
            "two poles before the gate; she waits by the far wall",
            "a tripod after the gate and the operator near it",
            "kind=hard before=1, and a visitor somewhere",
            "Maria and Ken are after the gate, one stand before it",
            "stands=2 before the gate; you and Sam stand behind the gate",
        ] {
            let q = f(t);
            assert!(q.people, "{t}: {q:?}");
            assert_ne!(q.kind, Some(SceneKind::Hard), "{t}: {q:?}");
        }
        for t in [
            "two stands before the gate, no people anywhere",
            "Poles: 2. Humans: 0.",
            "one stand after the gate; nobody in the room",
            "I can see two tripods; there are no humans",
        ] {
            assert!(!f(t).people, "{t}");
        }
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
