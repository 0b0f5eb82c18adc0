//! The motion words of a clause (`motion_of`): something moves, stays
//! still, or neither, a negation turning one into the other ("not
//! walking", "won't stay put"); and the names of people that say motion
//! ("walkers"). Whether the obstacles or the goal move is not decided here
//! (`parse` does, with `goal_is_subject`).

/// Whether a clause says something moves (Some(true)), stays still
/// (Some(false)), or neither. A motion word under a negation earlier in
/// its clause ("not walking", "neither moves", "don't move them", "no
/// walking") says stillness; a stillness word under one ("not static",
/// "won't stay put") says motion.
pub(super) fn motion_of(c: &[&str]) -> Option<bool> {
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
pub(super) fn is_motion_noun(w: &str) -> bool {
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
