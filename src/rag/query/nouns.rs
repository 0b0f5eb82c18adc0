//! Nouns and their counts in a clause: a word naming a person, a stand or
//! an obstacle (`noun_word`; `noun_at` for compounds; "stand" the verb
//! told from the noun), the count before a noun (`count_before`) or with
//! none after it (`bare_count`), number words (`number`), negation
//! (`is_negation`), and the words that say a kind without counting
//! (`kind_word`, `kind_denied`). Reads a clause's words at a position;
//! makes no group and decides no side (`parse` does, from what these say).

use super::names::is_place_word;
use super::sides::is_region_word;
use super::Noun;
use crate::params::SceneKind;

/// Is word `i` a negation of what follows ("no", "none", "nothing", "zero",
/// "without", "empty", "clear", "free")?
pub(super) fn is_negation(c: &[&str], i: usize) -> bool {
    match c[i] {
        "no" | "none" | "nothing" | "zero" | "without" | "empty" | "neither" | "nor" => true,
        // "the far side is clear", "the approach is free" (not "a clear path to").
        "clear" | "free" | "unobstructed" => c
            .get(i + 1)
            .is_none_or(|n| !matches!(*n, "of" | "path" | "way")),
        _ => false,
    }
}

pub(super) enum Count {
    N(u32),
    /// "both", "the", "these": the ones already counted.
    Referential,
}

/// A number word or digit at `c[i]`.
pub(super) fn number(w: &str) -> Option<u32> {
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
pub(super) fn count_before(c: &[&str], i: usize) -> Option<Count> {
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
pub(super) fn bare_count(c: &[&str], i: usize) -> Option<u32> {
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
        // "the other side (is empty)" names a side, not an obstacle.
        if c.get(i + 1).is_some_and(|n| is_region_word(n)) {
            return None;
        }
        // "the other two" is two.
        return c.get(i + 1).and_then(|n| number(n)).or(Some(1));
    }
    number(w)
}

/// Is `c[i]` a noun naming an obstacle (and is it plural)? In a compound
/// the last noun is the head: "lamp stands" and "tripod stand" are one
/// stand each, "human obstacles" are people. A generic noun after "as"
/// ("two people as obstacles") names a role, not more obstacles.
pub(super) fn noun_at(c: &[&str], i: usize) -> Option<(Noun, bool)> {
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
pub(super) fn noun_word(c: &[&str], i: usize) -> Option<(Noun, bool)> {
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
        | "dude" | "friend" | "classmate" | "coworker" | "stranger" | "dog" | "cat" | "pet"
        | "animal" => person(false),
        "humans" | "persons" | "people" | "men" | "women" | "pedestrians" | "individuals"
        | "children" | "kids" | "visitors" | "operators" | "workers" | "guys" | "ladies"
        | "boys" | "girls" | "walkers" | "students" | "researchers" | "colleagues"
        | "technicians" | "engineers" | "pilots" | "spectators" | "bystanders" | "guests"
        | "passersby" | "onlookers" | "folks" | "staff" | "volunteers" | "participants"
        | "actors" | "testers" | "teammates" | "helpers" | "assistants" | "interns"
        | "attendees" | "joggers" | "runners" | "wanderers" | "dudes" | "friends"
        | "classmates" | "coworkers" | "strangers" | "dogs" | "cats" | "pets" | "animals" => {
            person(true)
        }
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
            })
                // "only stands here: …": opening the clause, the noun.
                || plural && i == 1 && matches!(prev, "only" | "just");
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
        | "post" | "pedestal" | "mast" | "stanchion" | "bin" | "canister" | "totem" | "chair"
        | "table" | "desk" | "shelf" | "cabinet" | "bucket" | "easel" | "cart" | "trolley"
        | "suitcase" | "statue" | "bench" => {
            if w == "post" && matches!(prev, "gate" | "gates") {
                return None;
            }
            stand(false)
        }
        "tripods" | "poles" | "columns" | "pillars" | "cylinders" | "bollards" | "cones"
        | "barrels" | "pylons" | "drums" | "tubes" | "pipes" | "racks" | "lamps" | "stools"
        | "crates" | "boxes" | "pedestals" | "masts" | "stanchions" | "bins" | "canisters"
        | "chairs" | "tables" | "desks" | "shelves" | "cabinets" | "buckets" | "easels"
        | "carts" | "trolleys" | "suitcases" | "statues" | "benches" => stand(true),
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
pub(super) fn kind_word(c: &[&str], i: usize) -> Option<SceneKind> {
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
pub(super) fn kind_denied(c: &[&str], i: usize) -> bool {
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
