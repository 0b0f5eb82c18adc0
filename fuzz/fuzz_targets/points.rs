//! Fuzz the Molmo answer parser: any bytes (as lossy UTF-8) must parse without
//! panicking, and every point must be finite and inside 0–100 %.
#![no_main]

use impedancegpt::perception::points::parse_answer;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let parsed = parse_answer(&text);
    for p in &parsed.points {
        assert!(p.x_pct.is_finite() && (0.0..=100.0).contains(&p.x_pct));
        assert!(p.y_pct.is_finite() && (0.0..=100.0).contains(&p.y_pct));
    }
});
