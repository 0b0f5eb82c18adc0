//! Unit tests of the reader: texts through `parse` and the features they
//! must give; and totality (any text gives an answer).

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
    let q = f("Session at 09:45, brightness 75%. A barrel after the gate, 3.5 m from the wall.");
    assert_eq!((q.before_gate, q.after_gate), (None, Some(1)));
    assert_eq!(q.total, None);
    let q = f("For trial 7 put one cone before the gate and nothing after it.");
    assert_eq!((q.before_gate, q.after_gate), (Some(1), Some(0)));
    let q = f("Version 2.1 of the layout: two humans before the gate, about 30 cm apart.");
    assert_eq!((q.before_gate, q.after_gate), (Some(2), None));
    assert_eq!(q.spacing_before, Some(Spacing::Close));
    let q = f("two poles after the gate, roughly 2.5 metres between them; the run starts at 3pm");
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
    let q =
        f("A lone woman waits between the gate and the goal. Nobody from the start to the gate.");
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
    let q = f("People found: 2 (before the gate, close together). After the gate: 0. Tripods: 0.");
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

/// Everyday furniture and things on wheels are inanimate obstacles: a room
/// a user describes is not furnished with tripods only.
#[test]
fn furniture_is_a_hard_obstacle() {
    let q = f("no obstacles at all before the gate, one chair after it");
    assert_eq!(q.kind, Some(SceneKind::Hard));
    assert_eq!((q.before_gate, q.after_gate), (Some(0), Some(1)));
    let q = f("two tables and a bench before the gate");
    assert_eq!(q.kind, Some(SceneKind::Hard));
    assert_eq!(q.before_gate, Some(3));
    let q = f("a cart rolling across before the gate");
    assert_eq!(q.kind, Some(SceneKind::Hard));
    assert_eq!(q.moving, Some(true));
    let q = f("a woman sitting on a chair past the gate");
    assert!(q.people);
}

/// An animal is alive: it counts with the people (soft), never as a stand.
#[test]
fn an_animal_is_soft() {
    let q = f("a dog before the gate");
    assert_eq!(q.kind, Some(SceneKind::Soft));
    assert_eq!(q.before_gate, Some(1));
    assert!(q.people);
}

/// "The other side" names a side: "the other side empty" is none there.
#[test]
fn the_other_side_is_a_side() {
    let q = f("a single tall lamp just ahead of the gate, the other side empty");
    assert_eq!((q.before_gate, q.after_gate), (Some(1), Some(0)));
    let q = f("one man before the gate, the other after it");
    assert_eq!((q.before_gate, q.after_gate), (Some(1), Some(1)));
}

/// A parenthesis says more about the words before it: its side is theirs.
#[test]
fn a_parenthesis_belongs_to_the_words_before_it() {
    let q = f("a tripod (before the gate) and a person (after the gate)");
    assert_eq!(q.kind, Some(SceneKind::Mixed));
    assert_eq!((q.before_gate, q.after_gate), (Some(1), Some(1)));
    let q = f("obstacles: tripod (before), person (after, walking)");
    assert_eq!((q.before_gate, q.after_gate), (Some(1), Some(1)));
    assert_eq!(q.moving, Some(true));
    let q = f("Humans (2) before the gate, stands (0)");
    assert_eq!(q.kind, Some(SceneKind::Soft));
    assert_eq!(q.before_gate, Some(2));
}

/// "Only stands" opening a clause are the noun, not the verb.
#[test]
fn only_stands_at_the_start_are_stands() {
    let q = f("only stands here: one before the gate, one after it");
    assert_eq!(q.kind, Some(SceneKind::Hard));
    assert_eq!((q.before_gate, q.after_gate), (Some(1), Some(1)));
    // The verb stays the verb after a subject.
    let q = f("a woman only stands there, before the gate");
    assert_eq!(q.kind, Some(SceneKind::Soft));
}

/// "The humans" with none counted before is their first mention: counted
/// by a total that follows ("Counting the humans shows a total of 2", the
/// wording of Molmo's counting answers), or as the noun alone.
#[test]
fn a_first_mention_with_the_is_counted() {
    let q = f("Counting the humans shows a total of 2. Both before the gate.");
    assert_eq!(q.kind, Some(SceneKind::Soft));
    assert_eq!(q.before_gate, Some(2));
    let q = f("the tripod before the gate");
    assert_eq!((q.kind, q.before_gate), (Some(SceneKind::Hard), Some(1)));
    // Referring back still adds nobody.
    let q = f("two men before the gate; the men are walking");
    assert_eq!((q.before_gate, q.after_gate), (Some(2), None));
}
