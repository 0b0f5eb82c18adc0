//! Image → arena: where a point Molmo gave (percent of the image sent) lies
//! on the arena floor, in metres. Owns the camera file format
//! (`examples/camera-ceiling.json`), its validation, and the homography
//! solve. Two maps:
//!
//! - default: the image actually sent (after `--crop`) spans the arena
//!   rectangle, its top-left corner at (min x, max y), x to the right, y up;
//! - `--camera FILE`: a calibration of the *original, uncropped* frame, from
//!   pixels to metres: an `affine` 2×3 matrix, or a homography solved from
//!   four or more `correspondences` (normalised DLT, nalgebra's SVD). A crop
//!   and the downscale are undone before the map is applied, so one
//!   calibration serves any crop; a frame of another resolution with the same
//!   aspect ratio is scaled to the calibrated one.
//!
//! Reading the file is the only I/O; the mapping itself is pure.

use super::image::FrameGeometry;
use super::points::PctPoint;
use nalgebra::{DMatrix, Matrix3, Vector3};
use serde::Deserialize;
use std::path::Path;

/// Largest reprojection error accepted for a correspondence (m).
pub const MAX_REPROJECTION_M: f64 = 0.10;

/// The camera file (version 1).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraFile {
    version: u32,
    #[serde(default)]
    #[allow(dead_code)]
    description: Option<String>,
    /// Width and height (px) of the frames the calibration was made on.
    image_size: [u32; 2],
    /// x = a·u + b·v + c, y = d·u + e·v + f (u, v in pixels; x, y in metres).
    #[serde(default)]
    affine: Option<[[f64; 3]; 2]>,
    /// Pixel ↔ arena pairs for a homography (4 or more).
    #[serde(default)]
    correspondences: Option<Vec<Correspondence>>,
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
struct Correspondence {
    pixel: [f64; 2],
    arena: [f64; 2],
}

/// A camera file that could not be read or is invalid.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {field}: {message}")]
pub struct CameraError {
    pub path: String,
    pub field: String,
    pub message: String,
}

/// How image points become arena points.
#[derive(Debug, Clone, PartialEq)]
pub enum CameraMap {
    /// The sent image spans this rectangle (min, max) of the arena.
    Arena { min: [f64; 2], max: [f64; 2] },
    /// Original-frame pixels (of a frame `image_px` in size) → metres.
    Calibrated {
        image_px: [u32; 2],
        world_from_pixel: Matrix3<f64>,
    },
}

impl CameraMap {
    /// The default map for an arena.
    pub fn spanning(min: [f64; 2], max: [f64; 2]) -> CameraMap {
        CameraMap::Arena { min, max }
    }

    /// Read and validate a camera file.
    pub fn load(path: &Path) -> Result<CameraMap, CameraError> {
        let shown = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| CameraError {
            path: shown.clone(),
            field: "(file)".into(),
            message: format!("cannot read: {e}"),
        })?;
        CameraMap::from_json_str(&text, &shown)
    }

    /// Parse and validate camera JSON; `origin` names the source in errors.
    pub fn from_json_str(text: &str, origin: &str) -> Result<CameraMap, CameraError> {
        let err = |field: &str, message: String| CameraError {
            path: origin.to_string(),
            field: field.to_string(),
            message,
        };
        let f: CameraFile = serde_json::from_str(text)
            .map_err(|e| err("(json)", format!("not a valid camera file: {e}")))?;
        if f.version != 1 {
            return Err(err("version", format!("must be 1, found {}", f.version)));
        }
        if f.image_size[0] == 0 || f.image_size[1] == 0 {
            return Err(err("image_size", "width and height must be > 0".into()));
        }
        let m =
            match (f.affine, f.correspondences) {
                (Some(a), None) => {
                    if a.iter().flatten().any(|v| !v.is_finite()) {
                        return Err(err("affine", "every number must be finite".into()));
                    }
                    let m = Matrix3::new(
                        a[0][0], a[0][1], a[0][2], a[1][0], a[1][1], a[1][2], 0.0, 0.0, 1.0,
                    );
                    let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
                    if det.abs() < 1e-12 {
                        return Err(err(
                            "affine",
                            "the map is singular (it flattens the image onto a line)".into(),
                        ));
                    }
                    m
                }
                (None, Some(c)) => {
                    solve_homography(&c).map_err(|(field, message)| err(&field, message))?
                }
                _ => return Err(err(
                    "affine",
                    "give exactly one of `affine` (a 2x3 matrix) and `correspondences` (4 or more)"
                        .into(),
                )),
            };
        // The horizon (w = 0) must not cross the frame: w is linear in (u, v),
        // so checking the four corners covers the whole rectangle.
        let [w, h] = f.image_size.map(|v| v as f64);
        let ws: Vec<f64> = [[0.0, 0.0], [w, 0.0], [0.0, h], [w, h]]
            .iter()
            .map(|c| (m * Vector3::new(c[0], c[1], 1.0)).z)
            .collect();
        if !(ws.iter().all(|&v| v > 1e-12) || ws.iter().all(|&v| v < -1e-12)) {
            return Err(err(
                "correspondences",
                "the map sends part of the image to infinity".into(),
            ));
        }
        Ok(CameraMap::Calibrated {
            image_px: f.image_size,
            world_from_pixel: m,
        })
    }

    /// Refuse a frame whose aspect ratio differs from the calibrated one.
    pub fn check_frame(&self, g: &FrameGeometry) -> Result<(), String> {
        if let CameraMap::Calibrated { image_px, .. } = self {
            let a = g.original_px[0] as f64 / g.original_px[1] as f64;
            let b = image_px[0] as f64 / image_px[1] as f64;
            if (a / b - 1.0).abs() > 0.01 {
                return Err(format!(
                    "the image is {}x{} but the camera file was calibrated on {}x{} frames",
                    g.original_px[0], g.original_px[1], image_px[0], image_px[1]
                ));
            }
        }
        Ok(())
    }

    /// Arena (x, y) in metres of a point in the sent image; None if the map
    /// sends it nowhere finite.
    pub fn to_arena(&self, g: &FrameGeometry, p: PctPoint) -> Option<[f64; 2]> {
        let out = match self {
            CameraMap::Arena { min, max } => [
                min[0] + p.x_pct / 100.0 * (max[0] - min[0]),
                max[1] - p.y_pct / 100.0 * (max[1] - min[1]),
            ],
            CameraMap::Calibrated {
                image_px,
                world_from_pixel,
            } => {
                let [u, v] = g.original_px_of(p.x_pct, p.y_pct);
                let su = image_px[0] as f64 / g.original_px[0] as f64;
                let sv = image_px[1] as f64 / g.original_px[1] as f64;
                let q = world_from_pixel * Vector3::new(u * su, v * sv, 1.0);
                if q.z.abs() < 1e-12 {
                    return None;
                }
                [q.x / q.z, q.y / q.z]
            }
        };
        out.iter().all(|v| v.is_finite()).then_some(out)
    }
}

/// Hartley normalisation: centroid to the origin, mean distance √2.
fn normaliser(pts: &[[f64; 2]]) -> Matrix3<f64> {
    let n = pts.len() as f64;
    let cx = pts.iter().map(|p| p[0]).sum::<f64>() / n;
    let cy = pts.iter().map(|p| p[1]).sum::<f64>() / n;
    let mean = pts
        .iter()
        .map(|p| (p[0] - cx).hypot(p[1] - cy))
        .sum::<f64>()
        / n;
    let s = if mean > 0.0 {
        std::f64::consts::SQRT_2 / mean
    } else {
        1.0
    };
    Matrix3::new(s, 0.0, -s * cx, 0.0, s, -s * cy, 0.0, 0.0, 1.0)
}

fn apply(m: &Matrix3<f64>, p: [f64; 2]) -> [f64; 2] {
    let q = m * Vector3::new(p[0], p[1], 1.0);
    [q.x / q.z, q.y / q.z]
}

/// Twice the signed area of the triangle abc.
fn area2(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// Pixel → metre homography by the normalised DLT; errors are (field, message).
fn solve_homography(c: &[Correspondence]) -> Result<Matrix3<f64>, (String, String)> {
    let field = "correspondences".to_string();
    if c.len() < 4 {
        return Err((
            field,
            format!("a homography needs at least 4, found {}", c.len()),
        ));
    }
    for (i, k) in c.iter().enumerate() {
        if k.pixel.iter().chain(&k.arena).any(|v| !v.is_finite()) {
            return Err((
                format!("correspondences[{i}]"),
                "every number must be finite".into(),
            ));
        }
    }
    let px: Vec<[f64; 2]> = c.iter().map(|k| k.pixel).collect();
    let ar: Vec<[f64; 2]> = c.iter().map(|k| k.arena).collect();
    let (tp, ta) = (normaliser(&px), normaliser(&ar));
    if c.len() == 4 {
        for (name, pts, t) in [("pixel", &px, &tp), ("arena", &ar, &ta)] {
            let n: Vec<[f64; 2]> = pts.iter().map(|p| apply(t, *p)).collect();
            for (a, b, d) in [(0, 1, 2), (0, 1, 3), (0, 2, 3), (1, 2, 3)] {
                if area2(n[a], n[b], n[d]).abs() < 1e-6 {
                    return Err((
                        field,
                        format!(
                            "the {name} points {a}, {b} and {d} are on one line; pick four corners"
                        ),
                    ));
                }
            }
        }
    }
    let rows = (2 * c.len()).max(9);
    let mut a = DMatrix::<f64>::zeros(rows, 9);
    for (i, (p, q)) in px.iter().zip(&ar).enumerate() {
        let [u, v] = apply(&tp, *p);
        let [x, y] = apply(&ta, *q);
        let r = 2 * i;
        for (j, val) in [-u, -v, -1.0, 0.0, 0.0, 0.0, x * u, x * v, x]
            .into_iter()
            .enumerate()
        {
            a[(r, j)] = val;
        }
        for (j, val) in [0.0, 0.0, 0.0, -u, -v, -1.0, y * u, y * v, y]
            .into_iter()
            .enumerate()
        {
            a[(r + 1, j)] = val;
        }
    }
    let svd = a.svd(false, true);
    let v_t = svd
        .v_t
        .ok_or((field.clone(), "the solve failed".to_string()))?;
    let (k, _) =
        svd.singular_values
            .iter()
            .enumerate()
            .fold(
                (0, f64::INFINITY),
                |best, (i, &s)| if s < best.1 { (i, s) } else { best },
            );
    let h = v_t.row(k);
    let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
    let ta_inv = ta
        .try_inverse()
        .ok_or((field.clone(), "degenerate arena points".to_string()))?;
    let mut m = ta_inv * hn * tp;
    let norm = m.norm();
    if !norm.is_finite() || norm < 1e-300 || m.determinant().abs() < 1e-18 * norm.powi(3) {
        return Err((
            field,
            "the points do not define a usable map (degenerate)".into(),
        ));
    }
    m /= norm;
    for (i, (p, q)) in px.iter().zip(&ar).enumerate() {
        let r = apply(&m, *p);
        let e = (r[0] - q[0]).hypot(r[1] - q[1]);
        if !e.is_finite() || e > MAX_REPROJECTION_M {
            return Err((
                format!("correspondences[{i}]"),
                format!(
                    "maps to ({:.3}, {:.3}), {e:.3} m from its arena point: the pairs disagree",
                    r[0], r[1]
                ),
            ));
        }
    }
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::perception::image::Crop;
    use proptest::prelude::*;

    fn geometry(w: u32, h: u32) -> FrameGeometry {
        FrameGeometry {
            original_px: [w, h],
            crop: Crop {
                x_px: 0,
                y_px: 0,
                width_px: w,
                height_px: h,
            },
            sent_px: [w, h],
        }
    }

    fn pct(x: f64, y: f64) -> PctPoint {
        PctPoint { x_pct: x, y_pct: y }
    }

    #[test]
    fn default_map_puts_top_left_at_min_x_max_y() {
        let m = CameraMap::spanning([-1.0, -1.0], [1.0, 1.0]);
        let g = geometry(100, 100);
        assert_eq!(m.to_arena(&g, pct(0.0, 0.0)), Some([-1.0, 1.0]));
        assert_eq!(m.to_arena(&g, pct(100.0, 100.0)), Some([1.0, -1.0]));
        assert_eq!(m.to_arena(&g, pct(50.0, 25.0)), Some([0.0, 0.5]));
    }

    const QUAD: &str = r#"{ "version": 1, "image_size": [1000, 800], "correspondences": [
        {"pixel": [100, 50], "arena": [-1, 1]}, {"pixel": [900, 80], "arena": [1, 1]},
        {"pixel": [950, 780], "arena": [1, -1]}, {"pixel": [60, 700], "arena": [-1, -1]} ] }"#;

    #[test]
    fn homography_reproduces_its_correspondences_and_undoes_the_crop() {
        let m = CameraMap::from_json_str(QUAD, "cam.json").unwrap();
        let g = geometry(1000, 800);
        let p = m.to_arena(&g, pct(10.0, 50.0 / 8.0)).unwrap();
        assert!(
            (p[0] + 1.0).abs() < 1e-9 && (p[1] - 1.0).abs() < 1e-9,
            "{p:?}"
        );
        // The same frame at half resolution, cropped to its right half.
        let g2 = FrameGeometry {
            original_px: [500, 400],
            crop: Crop {
                x_px: 250,
                y_px: 0,
                width_px: 250,
                height_px: 400,
            },
            sent_px: [250, 400],
        };
        let q = m.to_arena(&g2, pct(90.0 * 2.0 - 100.0, 10.0)).unwrap();
        assert!(
            (q[0] - 1.0).abs() < 1e-9 && (q[1] - 1.0).abs() < 1e-9,
            "{q:?}"
        );
        assert!(m.check_frame(&g2).is_ok());
        assert!(m.check_frame(&geometry(1000, 1000)).is_err());
    }

    #[test]
    fn affine_file() {
        let m = CameraMap::from_json_str(
            r#"{"version": 1, "image_size": [200, 100], "affine": [[0.01, 0, -1], [0, -0.01, 0.5]]}"#,
            "a.json",
        )
        .unwrap();
        assert_eq!(
            m.to_arena(&geometry(200, 100), pct(50.0, 50.0)),
            Some([0.0, 0.0])
        );
    }

    fn field_of(text: &str) -> String {
        CameraMap::from_json_str(text, "c.json").unwrap_err().field
    }

    #[test]
    fn rejects_bad_files_by_field() {
        assert_eq!(
            field_of(&QUAD.replace("\"version\": 1", "\"version\": 2")),
            "version"
        );
        assert_eq!(
            field_of(&QUAD.replace("[950, 780]", "[500, 65]")),
            "correspondences"
        );
        assert_eq!(
            field_of(&QUAD.replace("\"image_size\"", "\"image_sise\"")),
            "(json)"
        );
        assert_eq!(
            field_of(r#"{"version": 1, "image_size": [2, 1], "affine": [[1, 2, 0], [2, 4, 0]]}"#),
            "affine"
        );
        assert_eq!(
            field_of(r#"{"version": 1, "image_size": [2, 1]}"#),
            "affine"
        );
        let five = QUAD.replace(
            r#"{"pixel": [60, 700], "arena": [-1, -1]} ]"#,
            r#"{"pixel": [60, 700], "arena": [-1, -1]}, {"pixel": [500, 400], "arena": [1.5, 1.5]} ]"#,
        );
        assert!(field_of(&five).starts_with("correspondences["));
    }

    #[test]
    fn the_shipped_example_is_valid() {
        let text = include_str!("../../examples/camera-ceiling.json");
        let m = CameraMap::from_json_str(text, "examples/camera-ceiling.json").unwrap();
        let g = geometry(1920, 1080);
        // The frame's centre is near the arena's centre; the corner markers are on the corners.
        let c = m.to_arena(&g, pct(50.0, 50.0)).unwrap();
        assert!(c[0].abs() < 0.05 && c[1].abs() < 0.05, "{c:?}");
        let tl = m.to_arena(&g, pct(472.0 / 19.2, 52.0 / 10.8)).unwrap();
        assert!(
            (tl[0] + 1.0).abs() < 1e-6 && (tl[1] - 1.0).abs() < 1e-6,
            "{tl:?}"
        );
    }

    proptest! {
        /// Any projective map of a square, sampled at four corners, is recovered.
        #[test]
        fn recovers_random_homographies(
            h in prop::array::uniform8(-0.3f64..0.3),
            px in prop::array::uniform2(0.5f64..2.0),
        ) {
            let truth = Matrix3::new(px[0], h[0], h[1], h[2], px[1], h[3], h[4] * 1e-3, h[5] * 1e-3, 1.0);
            let corners = [[0.0, 0.0], [640.0, 0.0], [640.0, 480.0], [0.0, 480.0]];
            let c: Vec<Correspondence> = corners
                .iter()
                .map(|p| Correspondence { pixel: *p, arena: apply(&truth, *p) })
                .collect();
            prop_assume!(c.iter().all(|k| k.arena.iter().all(|v| v.is_finite() && v.abs() < 1e4)));
            let m = solve_homography(&c);
            prop_assert!(m.is_ok(), "{:?}", m);
            if let Ok(m) = m {
                let p = apply(&m, [320.0, 240.0]);
                let t = apply(&truth, [320.0, 240.0]);
                prop_assert!((p[0] - t[0]).hypot(p[1] - t[1]) < 1e-6 * (1.0 + t[0].hypot(t[1])));
            }
        }
    }
}
