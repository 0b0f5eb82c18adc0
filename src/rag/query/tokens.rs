//! Words from a query's text. `tokenize` cuts the text into words and
//! punctuation (digits kept whole, hyphens and apostrophes split, "no one"
//! joined) and runs the passes that rewrite words before any clause is
//! read, in this order: people named by name or pronoun (`names`), numbers
//! that count nothing put out of the way (`mark_quantities`), the sides'
//! shorthand keys ("pre_gate", "post:" …: `gate_side_keys`), key=value
//! pairs spelled out as words (`spell_out_keys`) and "2 soft" made a
//! counted noun (`kind_counts`). Each pass takes words and gives words;
//! none cuts clauses, counts a group or decides a side: it only writes the
//! shorthand out as the words the later stages read.

use super::names::name_subjects;
use super::nouns::{noun_word, number};

/// Lower-case words; digits kept whole; hyphens and apostrophes split
/// ("side-by-side", "don't"); punctuation kept as its own token (it ends
/// clauses); "no one" joined. Then the numbers that count nothing are put
/// out of the way ([`mark_quantities`]) and key=value shorthand is spelled
/// out ([`spell_out_keys`]).
pub(super) fn tokenize(text: &str) -> Vec<String> {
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
