//! Molmo's answer text → points in image percent (0–100 of width and height,
//! from the top-left corner). Owns the tolerant, total parser of every answer
//! shape Molmo is known to produce:
//!
//! - Molmo v1 single point: `<point x="61.5" y="40.6" alt="human">human</point>`
//! - Molmo v1 several points: `<points x1=".." y1=".." x2=".." y2=".." alt="..">..</points>`
//!   (pairs matched by index, any number of them, in index order)
//! - Molmo2: `<points coords="1 1 300 450 2 700 520">` — an image index, then
//!   `id x y` triplets with integer coordinates 0–1000; `;` separates groups
//!   (one per image or frame), each starting with its own index
//! - with no tag at all, the fallbacks of Molmo's own `extract_points`:
//!   `(61.5, 40.6)` tuples in percent (also `Click(61.5, 40.6)`) and
//!   `p=615,406` in tenths of a percent
//! - the counting sentence ("Counting the <points …> shows a total of 3."),
//!   "There are none.", several tags in one answer, a leading space, and an
//!   unclosed tag cut off by `max_tokens` (its complete attributes are kept).
//!
//! Out-of-range or non-finite values are dropped, near-duplicates removed.
//! It never panics on any input and never fails: the worst answer yields no
//! points. Pure: no I/O, no logging; it must not interpret what the points mean.

use regex::Regex;
use serde::Serialize;
use std::sync::LazyLock;

/// Two points closer than this (in percent units) are one point.
pub const DUPLICATE_PCT: f64 = 0.5;

/// One point, in percent of the image's width and height from the top-left.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PctPoint {
    pub x_pct: f64,
    pub y_pct: f64,
}

/// What was read from one answer.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct ParsedAnswer {
    /// Distinct valid points, in the order they appeared.
    pub points: Vec<PctPoint>,
    /// The number in "shows a total of N", when the answer states one.
    pub stated_count: Option<u32>,
    /// The answer says there is nothing ("There are none.").
    pub said_none: bool,
    /// A point tag was cut off before its closing `>`.
    pub unclosed_tag: bool,
    /// Values dropped because they were out of range, not numbers, or unpaired.
    pub dropped: u32,
    /// Near-duplicate points removed.
    pub duplicates: u32,
}

/// Parse one answer. Total: any string gives a result.
pub fn parse_answer(text: &str) -> ParsedAnswer {
    let mut out = ParsedAnswer::default();
    let bytes = text.as_bytes();
    let mut i = 0;
    let mut saw_tag = false;
    while let Some(off) = bytes
        .get(i..)
        .and_then(|b| b.iter().position(|&c| c == b'<'))
    {
        let start = i + off + 1;
        let name_end = scan(bytes, start, |c| c.is_ascii_alphanumeric());
        let name = text.get(start..name_end).unwrap_or("");
        if name.eq_ignore_ascii_case("point") || name.eq_ignore_ascii_case("points") {
            saw_tag = true;
            let (attrs, end, closed) = parse_attrs(text, name_end);
            if !closed {
                out.unclosed_tag = true;
            }
            points_from_attrs(&attrs, &mut out);
            i = end;
        } else {
            i = start;
        }
    }
    if !saw_tag {
        legacy_points(text, &mut out);
    }
    let lower = text.to_ascii_lowercase();
    out.said_none = out.points.is_empty()
        && [
            "there are none",
            "there is none",
            "there are no ",
            "there is no ",
        ]
        .iter()
        .any(|p| lower.contains(p));
    out.stated_count = stated_count(&lower);
    out
}

/// The older forms Molmo's own `extract_points` falls back to, read only
/// from an answer with no point tag: `(x, y)` in percent with decimals
/// (also inside `Click(x, y)`), and `p=xxx,yyy` (or `1=xxx,yyy`) in tenths
/// of a percent. Each value out of range is dropped, as in a tag.
fn legacy_points(text: &str, out: &mut ParsedAnswer) {
    static TUPLE: LazyLock<Regex> = LazyLock::new(|| {
        Regex::new(r"\(\s*([0-9]+\.[0-9]+)\s*,?\s*([0-9]+\.[0-9]+)\s*\)").expect("a valid pattern")
    });
    static TENTHS: LazyLock<Regex> = LazyLock::new(|| {
        Regex::new(r"(?:\b\d+|\bp)\s*=\s*([0-9]{3})\s*,\s*([0-9]{3})\b").expect("a valid pattern")
    });
    let num = |c: &regex::Captures, k: usize| c.get(k).and_then(|m| m.as_str().parse::<f64>().ok());
    for c in TUPLE.captures_iter(text) {
        push_pct(num(&c, 1), num(&c, 2), 100.0, out);
    }
    for c in TENTHS.captures_iter(text) {
        push_pct(num(&c, 1), num(&c, 2), 1000.0, out);
    }
}

/// Index of the first byte at or after `from` that does not satisfy `keep`.
fn scan(bytes: &[u8], from: usize, keep: impl Fn(u8) -> bool) -> usize {
    let mut j = from;
    while bytes.get(j).is_some_and(|&c| keep(c)) {
        j += 1;
    }
    j
}

/// Attributes of a tag whose name ends at `from`, up to its `>`.
/// Returns (name → value pairs, index after the tag, whether `>` was found).
/// An attribute whose value has no closing quote is dropped (it was cut off).
fn parse_attrs(text: &str, from: usize) -> (Vec<(String, String)>, usize, bool) {
    let bytes = text.as_bytes();
    let mut attrs = Vec::new();
    let mut j = from;
    loop {
        j = scan(bytes, j, |c| c.is_ascii_whitespace() || c == b'/');
        match bytes.get(j) {
            None => return (attrs, j, false),
            Some(b'>') => return (attrs, j + 1, true),
            // A new tag starts before this one closed: treat this one as cut off.
            Some(b'<') => return (attrs, j, false),
            Some(_) => {}
        }
        let name_end = scan(bytes, j, |c| {
            c.is_ascii_alphanumeric() || c == b'_' || c == b'-'
        });
        if name_end == j {
            j += 1; // stray character (a quote, '=', punctuation): skip it
            continue;
        }
        let name = text.get(j..name_end).unwrap_or("").to_ascii_lowercase();
        let eq = scan(bytes, name_end, |c| c.is_ascii_whitespace());
        if bytes.get(eq) != Some(&b'=') {
            j = name_end; // attribute without a value
            continue;
        }
        let v = scan(bytes, eq + 1, |c| c.is_ascii_whitespace());
        match bytes.get(v) {
            Some(&q) if q == b'"' || q == b'\'' => {
                let body = v + 1;
                match bytes
                    .get(body..)
                    .and_then(|b| b.iter().position(|&c| c == q))
                {
                    Some(len) => {
                        let value = text.get(body..body + len).unwrap_or("");
                        attrs.push((name, value.to_string()));
                        j = body + len + 1;
                    }
                    None => return (attrs, bytes.len(), false),
                }
            }
            Some(_) => {
                let end = scan(bytes, v, |c| {
                    !c.is_ascii_whitespace() && c != b'>' && c != b'<'
                });
                if end == bytes.len() {
                    return (attrs, end, false); // value may be cut off
                }
                attrs.push((name, text.get(v..end).unwrap_or("").to_string()));
                j = end;
            }
            None => return (attrs, v, false),
        }
    }
}

fn points_from_attrs(attrs: &[(String, String)], out: &mut ParsedAnswer) {
    let get = |k: &str| attrs.iter().find(|(n, _)| n == k).map(|(_, v)| v.as_str());
    if let Some(coords) = get("coords") {
        molmo2_coords(coords, out);
        return;
    }
    if let (Some(x), Some(y)) = (get("x"), get("y")) {
        push_pct(x.trim().parse().ok(), y.trim().parse().ok(), 100.0, out);
    }
    // xN / yN pairs, matched by index.
    let mut xs: Vec<(u32, &str)> = Vec::new();
    let mut ys: Vec<(u32, &str)> = Vec::new();
    for (n, v) in attrs {
        let (axis, idx) = n.split_at(n.len().min(1));
        if let Ok(k) = idx.parse::<u32>() {
            match axis {
                "x" => xs.push((k, v)),
                "y" => ys.push((k, v)),
                _ => {}
            }
        }
    }
    xs.sort_by_key(|(k, _)| *k);
    for (k, x) in &xs {
        match ys.iter().find(|(ky, _)| ky == k) {
            Some((_, y)) => push_pct(x.trim().parse().ok(), y.trim().parse().ok(), 100.0, out),
            None => out.dropped += 1,
        }
    }
    out.dropped += ys
        .iter()
        .filter(|(k, _)| !xs.iter().any(|(kx, _)| kx == k))
        .count() as u32;
}

/// Molmo2 `coords`: groups separated by `;`, each `index (id x y)*`, 0–1000.
fn molmo2_coords(coords: &str, out: &mut ParsedAnswer) {
    for group in coords.split(';') {
        let nums: Vec<&str> = group
            .split(|c: char| c.is_whitespace() || c == ',')
            .filter(|s| !s.is_empty())
            .collect();
        let triplets = nums.get(1..).unwrap_or(&[]);
        for t in triplets.chunks(3) {
            match t {
                [_id, x, y] => push_pct(x.parse().ok(), y.parse().ok(), 1000.0, out),
                _ => out.dropped += 1,
            }
        }
    }
}

/// Add a point given on a 0–`scale` axis, if it is a valid, new one.
fn push_pct(x: Option<f64>, y: Option<f64>, scale: f64, out: &mut ParsedAnswer) {
    let (Some(x), Some(y)) = (x, y) else {
        out.dropped += 1;
        return;
    };
    let valid = |v: f64| v.is_finite() && (0.0..=scale).contains(&v);
    if !valid(x) || !valid(y) {
        out.dropped += 1;
        return;
    }
    let p = PctPoint {
        x_pct: x * 100.0 / scale,
        y_pct: y * 100.0 / scale,
    };
    let dup = out
        .points
        .iter()
        .any(|q| (q.x_pct - p.x_pct).hypot(q.y_pct - p.y_pct) < DUPLICATE_PCT);
    if dup {
        out.duplicates += 1;
    } else {
        out.points.push(p);
    }
}

/// "… a total of 3" → 3 (the last such statement wins).
fn stated_count(lower: &str) -> Option<u32> {
    let key = "total of";
    let at = lower.rfind(key)? + key.len();
    let rest = lower.get(at..)?.trim_start();
    let digits: String = rest.chars().take_while(|c| c.is_ascii_digit()).collect();
    digits.parse().ok()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn xy(a: &ParsedAnswer) -> Vec<(f64, f64)> {
        a.points.iter().map(|p| (p.x_pct, p.y_pct)).collect()
    }

    #[test]
    fn single_point_v1() {
        let a = parse_answer(r#" <point x="61.5" y="40.6" alt="human">human</point>"#);
        assert_eq!(xy(&a), vec![(61.5, 40.6)]);
        assert!(!a.unclosed_tag && !a.said_none);
    }

    #[test]
    fn several_points_v1_matched_by_index() {
        let a = parse_answer(
            r#"<points x1="10" y1="20" x3="30.5" y3="40" x2="50" y2="60" alt="h">h</points>"#,
        );
        assert_eq!(xy(&a), vec![(10.0, 20.0), (50.0, 60.0), (30.5, 40.0)]);
    }

    #[test]
    fn counting_sentence_and_none() {
        let a = parse_answer(
            r#"Counting the <points x1="1" y1="2" x2="3" y2="4" x3="5" y3="6" alt="stands">stands</points> shows a total of 3."#,
        );
        assert_eq!(a.points.len(), 3);
        assert_eq!(a.stated_count, Some(3));
        let n = parse_answer("There are none.");
        assert!(n.points.is_empty() && n.said_none);
    }

    #[test]
    fn out_of_range_unpaired_and_duplicates_dropped() {
        let a = parse_answer(
            r#"<points x1="101" y1="5" x2="-1" y2="5" x3="nan" y3="5" x4="7" x5="8" y5="9" x6="8.1" y6="9.1"></points>"#,
        );
        assert_eq!(xy(&a), vec![(8.0, 9.0)]);
        assert_eq!(a.dropped, 4);
        assert_eq!(a.duplicates, 1);
    }

    #[test]
    fn several_tags_in_one_answer() {
        let a = parse_answer(
            r#"<point x="10" y="10" alt="a">a</point> and <point x="90" y="90" alt="b">b</point>"#,
        );
        assert_eq!(xy(&a), vec![(10.0, 10.0), (90.0, 90.0)]);
    }

    #[test]
    fn truncated_tag_keeps_complete_pairs() {
        let a = parse_answer(r#"<points x1="10" y1="20" x2="30" y2="4"#);
        assert_eq!(xy(&a), vec![(10.0, 20.0)]);
        assert!(a.unclosed_tag);
        assert_eq!(a.dropped, 1);
    }

    #[test]
    fn legacy_forms_without_a_tag() {
        let a = parse_answer(" (61.5, 40.6) and (20.0,80.25)");
        assert_eq!(xy(&a), vec![(61.5, 40.6), (20.0, 80.25)]);
        let a = parse_answer("Click(12.5, 33.0)");
        assert_eq!(xy(&a), vec![(12.5, 33.0)]);
        let a = parse_answer("p=615,406 p = 100 , 900");
        assert_eq!(xy(&a), vec![(61.5, 40.6), (10.0, 90.0)]);
        // Out of range, dropped; integers are not read as a tuple (a
        // count, a page range) and a tag's answer is not read twice.
        let a = parse_answer("(161.5, 40.6) (3, 4)");
        assert!(a.points.is_empty());
        assert_eq!(a.dropped, 1);
        let a = parse_answer(r#"<point x="10.0" y="20.0" alt="h">h</point> (30.0, 40.0)"#);
        assert_eq!(xy(&a), vec![(10.0, 20.0)]);
    }

    #[test]
    fn molmo2_coords() {
        let a =
            parse_answer(r#"<points coords="1 1 300 450 2 700 520" alt="human">human</points>"#);
        assert_eq!(xy(&a), vec![(30.0, 45.0), (70.0, 52.0)]);
        let b = parse_answer(r#"<points coords="1 1 100 200;2 1 1001 5 2 900 1000">"#);
        assert_eq!(xy(&b), vec![(10.0, 20.0), (90.0, 100.0)]);
        assert_eq!(b.dropped, 1);
    }

    #[test]
    fn odd_spellings() {
        let a = parse_answer("<POINT X = '5' Y=6 alt=x>x</POINT>");
        assert_eq!(xy(&a), vec![(5.0, 6.0)]);
        assert!(parse_answer("<pointer x=\"1\" y=\"2\">").points.is_empty());
        assert!(parse_answer("<point x=\"1\" y=\"2\" <point x=\"3\" y=\"4\">").unclosed_tag);
    }

    fn tag_strategy() -> impl Strategy<Value = String> {
        let num = prop_oneof![
            (0.0f64..100.0).prop_map(|v| format!("{v:.1}")),
            Just("".to_string()),
            Just("1e400".to_string()),
            Just("-3".to_string()),
            Just("1 1 300 450 2 700 520".to_string()),
            "[0-9 ;]{0,20}",
            "[0-9.\\-]{0,6}",
        ];
        let attr = (
            prop_oneof![
                Just("x".to_string()),
                Just("y".to_string()),
                Just("coords".to_string()),
                Just("alt".to_string()),
                "[a-z]{1,3}",
            ],
            prop::option::of(0u32..5),
            num,
            prop_oneof![Just("\""), Just("'"), Just(""), Just("\"\"")],
        )
            .prop_map(|(n, i, v, q)| {
                let i = i.map(|i| i.to_string()).unwrap_or_default();
                format!("{n}{i}={q}{v}{q}")
            });
        (
            prop_oneof![Just("<point"), Just("<points"), Just("<Points"), Just("<")],
            prop::collection::vec(attr, 0..8),
            prop_oneof![Just(">"), Just(""), Just("/>"), Just("<")],
            "[ a-z0-9<>\"=]{0,12}",
        )
            .prop_map(|(open, attrs, close, tail)| {
                format!("{open} {}{close}{tail}", attrs.join(" "))
            })
    }

    fn check_invariants(a: &ParsedAnswer) {
        for p in &a.points {
            assert!(p.x_pct.is_finite() && (0.0..=100.0).contains(&p.x_pct));
            assert!(p.y_pct.is_finite() && (0.0..=100.0).contains(&p.y_pct));
        }
        for (i, p) in a.points.iter().enumerate() {
            for q in &a.points[i + 1..] {
                assert!((p.x_pct - q.x_pct).hypot(p.y_pct - q.y_pct) >= DUPLICATE_PCT);
            }
        }
    }

    proptest! {
        #[test]
        fn never_panics_on_any_string(s in any::<String>()) {
            check_invariants(&parse_answer(&s));
        }

        #[test]
        fn never_panics_on_near_valid_tags(tags in prop::collection::vec(tag_strategy(), 0..5)) {
            let s = tags.join(" ");
            check_invariants(&parse_answer(&s));
            // Every prefix is a possible truncation.
            for cut in (0..=s.len()).filter(|&c| s.is_char_boundary(c)) {
                check_invariants(&parse_answer(&s[..cut]));
            }
        }

        #[test]
        fn well_formed_points_are_read_back(pts in prop::collection::vec((0u32..=1000, 0u32..=1000), 1..12)) {
            let attrs: Vec<String> = pts.iter().enumerate()
                .map(|(i, (x, y))| format!("x{}=\"{:.1}\" y{}=\"{:.1}\"", i + 1, *x as f64 / 10.0, i + 1, *y as f64 / 10.0))
                .collect();
            let a = parse_answer(&format!("<points {} alt=\"h\">h</points>", attrs.join(" ")));
            prop_assert_eq!(a.points.len() as u32 + a.duplicates, pts.len() as u32);
            for p in &a.points {
                prop_assert!(pts.iter().any(|(x, y)| (*x as f64 / 10.0 - p.x_pct).abs() < 1e-9
                    && (*y as f64 / 10.0 - p.y_pct).abs() < 1e-9));
            }
        }
    }
}
