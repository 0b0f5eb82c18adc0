//! The properties the fuzz targets (`fuzz/`, run by `scripts/fuzz.sh`) and
//! their replay test (`tests/fuzz_replay.rs`) check, one function per reader
//! of outside input: given any bytes, each reader returns a value or its
//! typed error and never panics, and what it accepts holds up (points inside
//! the image, a scene or database that passes its own validation, a camera
//! map that can be applied). Each function panics only when a property
//! fails: that is the crash a fuzzer reports.

use crate::perception::camera::CameraMap;
use crate::perception::image::{Crop, FrameGeometry};
use crate::perception::points::{parse_answer, PctPoint};
use crate::rag::db::Database;
use crate::scene::Scene;

/// One property check: panics only when the property fails.
pub type Check = fn(&[u8]);

/// The targets, by the names the fuzz binaries and corpus folders use.
pub const TARGETS: [(&str, Check); 5] = [
    ("points", points),
    ("scene", scene),
    ("scenarios", scenarios),
    ("batch", batch),
    ("camera", camera),
];

/// A Molmo answer: every point parsed is finite and inside 0–100 %.
pub fn points(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    for p in &parse_answer(&text).points {
        assert!(
            p.x_pct.is_finite() && (0.0..=100.0).contains(&p.x_pct),
            "{p:?}"
        );
        assert!(
            p.y_pct.is_finite() && (0.0..=100.0).contains(&p.y_pct),
            "{p:?}"
        );
    }
}

/// A scene file: an accepted scene passes its own validation again, and its
/// kind, gate and obstacle positions can be asked for.
pub fn scene(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(s) = Scene::from_json_str(text, "fuzz") else {
        return;
    };
    assert!(s.validate().is_ok(), "accepted, then invalid");
    let _ = s.check_flyable();
    let _ = (s.kind(), s.gate_center(), s.goal_at(1.0), s.arena_width_m());
    for i in 0..s.obstacles.len() {
        let _ = s.obstacle_at(i, 2.5);
    }
}

/// A scenarios.json: an accepted database passes its own validation again.
pub fn scenarios(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(db) = Database::from_json_str(text, "fuzz") {
        assert!(db.validate().is_ok(), "accepted, then invalid");
    }
}

/// A batch file: the file and each of its jobs parse or fail, no panic.
pub fn batch(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = crate::commands::batch::parse_batch(text);
    }
}

/// A camera file: an accepted map sends image points to finite arena
/// points or to none, and checks a frame, without panicking.
pub fn camera(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(map) = CameraMap::from_json_str(text, "fuzz") else {
        return;
    };
    let g = FrameGeometry {
        original_px: [1920, 1080],
        crop: Crop::whole(1920, 1080),
        sent_px: [1008, 567],
    };
    let _ = map.check_frame(&g);
    for (x_pct, y_pct) in [(0.0, 0.0), (50.0, 50.0), (100.0, 100.0), (12.5, 87.5)] {
        if let Some(p) = map.to_arena(&g, PctPoint { x_pct, y_pct }) {
            assert!(p.iter().all(|v| v.is_finite()), "{p:?}");
        }
    }
}
