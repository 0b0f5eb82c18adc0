//! The spacing words of a clause (`spacing_of`): close ("close together",
//! "side by side", a stated distance under 0.6 m), wide ("far apart", "at
//! opposite walls", over 1.2 m) or neither. Only what the clause's words
//! say: the side the spacing is on is decided by `parse` and `resolve`.

use super::sides::room_side;
use crate::describe::Spacing;

/// Spacing words of a clause.
pub(super) fn spacing_of(c: &[&str]) -> Option<Spacing> {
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
