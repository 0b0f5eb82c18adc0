//! The side of the gate a clause speaks of (`side_of`: "before", "in front
//! of", "past", "the far side", "near the goal", "on each side of the
//! gate" …), the words for the room's start and goal ends, the sides of
//! the room (spacing, not sides of the gate), and two questions `parse`
//! asks of a clause: does "there" point at a place (`deictic_there`), and
//! is the goal the clause's subject (`goal_is_subject`). Reads one
//! clause's words; places no group (`parse` and `Reading::place` do).

use super::Side;

/// Does "there" point at a place ("nothing there") rather than start a
/// sentence ("there is nothing …")?
pub(super) fn deictic_there(c: &[&str]) -> bool {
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
pub(super) fn goal_is_subject(c: &[&str]) -> bool {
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

/// The side of the gate a clause speaks of, if any.
pub(super) fn side_of(c: &[&str]) -> Option<Side> {
    let has = |w: &str| c.contains(&w);
    let seq = |a: &str, b: &str| c.windows(2).any(|p| p[0] == a && p[1] == b);
    // "from the start to the gate", "between the gate and the goal".
    let span = c
        .iter()
        .any(|w| matches!(*w, "between" | "from" | "to" | "till" | "until" | "towards"));
    // "the start side", "the goal end", "the far half": an end of the room
    // and a part of it.
    let region = |end: fn(&str) -> bool| c.windows(2).any(|p| end(p[0]) && is_region_word(p[1]));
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

/// A word naming a part of the room ("the far side", "the other end").
pub(super) fn is_region_word(w: &str) -> bool {
    matches!(
        w,
        "side"
            | "sides"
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
pub(super) fn room_side(c: &[&str], i: usize) -> bool {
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
