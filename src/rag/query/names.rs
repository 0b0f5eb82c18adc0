//! People named by name or pronoun as the subject of standing ("could you
//! and Sam stand …", "Maria and Ken, please stand …", "we both stand …"):
//! `name_subjects` spells them out as a counted noun ("two people stand
//! …"), with the word lists it needs (words that are no name, verbs of
//! standing, words between a subject and its verb, words a subject can
//! follow, words of place after "stand"). It runs on the tokens while case
//! is still kept (a name is a capitalised word) and gives them back in
//! lower case. A word-to-word pass: it makes no group and reads no side;
//! the nouns it writes are read by `nouns` like any others.

use super::nouns::{noun_word, number};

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
pub(super) fn name_subjects(tokens: Vec<String>) -> Vec<String> {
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
pub(super) fn is_place_word(w: &str) -> bool {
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
