//! The simulator against gym-pybullet-drones' reference traces
//! (spec/sim-reference.md): the library's validation on both fixture traces,
//! `sim validate` end to end (JSON, exit codes), and malformed traces.

use impedancegpt::sim::trace::Trace;
use impedancegpt::sim::validate::{self, validate};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/sim")
        .join(name)
}

fn load(name: &str) -> Trace {
    let text = std::fs::read_to_string(fixture(name)).unwrap();
    Trace::from_json_str(&text).unwrap()
}

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_impedancegpt"))
}

#[test]
fn dyn_trace_passes_every_check() {
    let r = validate(&load("A_dyn_ramp.json"));
    assert_eq!((r.physics, r.entries), ("dyn", 481));
    assert!(r.one_step_max_position_error_m <= 1e-6, "{r:?}");
    assert!(r.one_step_max_velocity_error_mps <= 1e-5, "{r:?}");
    assert!(r.controller_max_rpm_error <= 0.01, "{r:?}");
    assert!((r.closed_loop_rms_tracking_error_m - r.reference_rms_tracking_error_m).abs() <= 0.01);
    assert!(r.closed_loop_max_position_diff_m < 0.05, "{r:?}");
    assert!(r.pass);
}

#[test]
fn pyb_trace_passes_every_check() {
    let r = validate(&load("B_pyb_ramp.json"));
    assert_eq!((r.physics, r.entries), ("pyb", 481));
    assert!(r.one_step_max_position_error_m <= 1e-5, "{r:?}");
    assert!(r.one_step_max_velocity_error_mps <= 1e-4, "{r:?}");
    assert!(r.controller_max_rpm_error <= 0.01, "{r:?}");
    assert!((r.closed_loop_rms_tracking_error_m - r.reference_rms_tracking_error_m).abs() <= 0.01);
    assert!(r.closed_loop_max_position_diff_m < 0.05, "{r:?}");
    assert!(r.pass);
}

#[test]
fn the_other_mode_does_not_pass_a_trace() {
    // The modes differ (damping, moment arms, lagged thrust axis): flying the
    // dyn trace with pyb physics must fail the one-step check.
    let mut t = load("A_dyn_ramp.json");
    t.physics = impedancegpt::sim::Physics::Pyb;
    let r = validate(&t);
    let (tol, _) = validate::one_step_tolerances(impedancegpt::sim::Physics::Dyn);
    assert!(r.one_step_max_position_error_m > tol, "{r:?}");
}

#[test]
fn binary_validates_both_traces_with_json() {
    for name in ["A_dyn_ramp.json", "B_pyb_ramp.json"] {
        let out = bin()
            .args(["--json", "sim", "validate"])
            .arg(fixture(name))
            .output()
            .unwrap();
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: Value = serde_json::from_slice(&out.stdout).expect("one JSON document on stdout");
        for key in [
            "one_step_max_position_error_m",
            "one_step_max_velocity_error_mps",
            "controller_max_rpm_error",
            "closed_loop_rms_tracking_error_m",
            "reference_rms_tracking_error_m",
            "closed_loop_max_position_diff_m",
        ] {
            assert!(v[key].is_f64(), "{name}: {key} missing in {v}");
        }
        assert_eq!(v["pass"], Value::Bool(true));
    }
}

fn write_variant(dir: &tempfile::TempDir, name: &str, edit: impl FnOnce(&mut Value)) -> PathBuf {
    let text = std::fs::read_to_string(fixture("B_pyb_ramp.json")).unwrap();
    let mut v: Value = serde_json::from_str(&text).unwrap();
    edit(&mut v);
    let path = dir.path().join(name);
    std::fs::write(&path, serde_json::to_string(&v).unwrap()).unwrap();
    path
}

#[test]
fn a_trace_the_controller_disagrees_with_fails_with_exit_1() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_variant(&dir, "bad_rpm.json", |v| {
        v["steps"][100]["rpm"][2] = Value::from(v["steps"][100]["rpm"][2].as_f64().unwrap() + 1.0);
    });
    let out = bin()
        .args(["--json", "sim", "validate"])
        .arg(&path)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["pass"], Value::Bool(false));
    assert!(v["controller_max_rpm_error"].as_f64().unwrap() > 0.9);
}

#[test]
fn malformed_traces_exit_2_naming_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let cases: Vec<(PathBuf, &str)> = vec![
        (
            write_variant(&dir, "format.json", |v| {
                v["format"] = "something-else/1".into()
            }),
            "format",
        ),
        (
            write_variant(&dir, "missing.json", |v| {
                v["steps"][7].as_object_mut().unwrap().remove("ang_vel");
            }),
            "steps[7].ang_vel",
        ),
        (
            write_variant(&dir, "nonfinite.json", |v| {
                v["steps"][3]["pos"][1] = "NaN".into()
            }),
            "steps[3].pos[1]",
        ),
        (
            write_variant(&dir, "null.json", |v| v["drone"]["kf"] = Value::Null),
            "drone.kf",
        ),
        (
            write_variant(&dir, "physics.json", |v| v["physics"] = "ode".into()),
            "physics",
        ),
    ];
    for (path, field) in cases {
        let out = bin().args(["sim", "validate"]).arg(&path).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{field}: {err}");
        assert!(err.contains(field), "{field} not named in: {err}");
        assert_eq!(err.trim().lines().count(), 1, "one-line error: {err}");
        assert!(out.stdout.is_empty());
    }
    let raw = dir.path().join("raw.json");
    std::fs::write(
        &raw,
        "{\"format\": \"impedancegpt-sim-reference/1\", \"physics\": NaN}",
    )
    .unwrap();
    let out = bin().args(["sim", "validate"]).arg(&raw).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let out = bin()
        .args(["sim", "validate", "/nonexistent/trace.json"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn bench_reports_its_figures() {
    let out = bin()
        .args(["--json", "sim", "bench", "--drones", "4", "--seconds", "6"])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["drones"], Value::from(4));
    assert_eq!(v["physics_steps"], Value::from(6 * 240));
    assert!(v["drone_steps_per_s"].as_f64().unwrap() > 0.0);
    assert!(v["real_time_factor"].as_f64().unwrap() > 0.0);
    assert!(v["final_error_m"].as_f64().unwrap() < 0.05);
    let out = bin()
        .args(["sim", "bench", "--drones", "0"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}
