//! Reference traces (docs/sim-reference.md, format
//! `impedancegpt-sim-reference/1`): parsed once and checked at the edge, with
//! an error that names the field (`steps[12].quat[3]`). Inside, a [`Trace`]
//! is trusted: every number finite, rates consistent, quaternions unit.
//! Parsing only; the checks against the model live in `validate`.

use super::quadrotor::{quat_from_euler, Cf2x, DroneState, Physics};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use serde_json::Value;

pub const FORMAT: &str = "impedancegpt-sim-reference/1";

/// A trace that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum TraceError {
    #[error("not valid JSON: {0}")]
    Json(#[from] serde_json::Error),
    #[error("{field}: {message}")]
    Field { field: String, message: String },
}

fn bad(field: &str, message: impl Into<String>) -> TraceError {
    TraceError::Field {
        field: field.to_string(),
        message: message.into(),
    }
}

/// One control step of the trace.
#[derive(Debug, Clone, PartialEq)]
pub struct TraceStep {
    pub t_s: f64,
    pub target_pos_m: Vector3<f64>,
    pub target_vel_mps: Vector3<f64>,
    pub target_rpy_rad: Vector3<f64>,
    /// The observed state at the start of the step.
    pub state: DroneState,
    /// The command the peer's controller returned.
    pub rpm: [f64; 4],
}

/// A whole trace.
#[derive(Debug, Clone, PartialEq)]
pub struct Trace {
    pub physics: Physics,
    pub physics_hz: u32,
    pub ctrl_hz: u32,
    pub drone: Cf2x,
    pub initial: DroneState,
    pub steps: Vec<TraceStep>,
}

impl Trace {
    /// Parse and check trace JSON.
    pub fn from_json_str(text: &str) -> Result<Trace, TraceError> {
        let v: Value = serde_json::from_str(text)?;
        let format = get(&v, "", "format")?
            .as_str()
            .ok_or_else(|| bad("format", "must be a string"))?;
        if format != FORMAT {
            return Err(bad(
                "format",
                format!("must be \"{FORMAT}\", found \"{format}\""),
            ));
        }
        let physics = match get(&v, "", "physics")?.as_str() {
            Some("dyn") => Physics::Dyn,
            Some("pyb") => Physics::Pyb,
            _ => return Err(bad("physics", "must be \"dyn\" or \"pyb\"")),
        };
        let physics_hz = rate(&v, "physics_hz")?;
        let ctrl_hz = rate(&v, "ctrl_hz")?;
        if physics_hz % ctrl_hz != 0 {
            return Err(bad(
                "ctrl_hz",
                format!("{ctrl_hz} does not divide physics_hz {physics_hz}"),
            ));
        }
        let d = get(&v, "", "drone")?;
        let num_d = |k: &str| num(get(d, "drone.", k)?, &format!("drone.{k}"));
        let drone = Cf2x {
            mass_kg: num_d("mass")?,
            arm_m: num_d("arm")?,
            inertia_kgm2: Vector3::new(num_d("ixx")?, num_d("iyy")?, num_d("izz")?),
            kf: num_d("kf")?,
            km: num_d("km")?,
            thrust2weight: num_d("thrust2weight")?,
            g_mps2: num(get(&v, "", "g")?, "g")?,
        };
        num_d("max_rpm")?;
        if !drone.is_valid() {
            return Err(bad("drone", "every constant (and g) must be > 0"));
        }
        let ini = get(&v, "", "initial")?;
        let vec_i = |k: &str| vec3(get(ini, "initial.", k)?, &format!("initial.{k}"));
        let initial = DroneState {
            pos_m: vec_i("pos")?,
            vel_mps: vec_i("vel")?,
            quat: quat_from_euler(&vec_i("rpy")?),
            ang_vel_radps: vec_i("ang_vel")?,
        };
        let raw = get(&v, "", "steps")?
            .as_array()
            .ok_or_else(|| bad("steps", "must be an array"))?;
        if raw.len() < 2 {
            return Err(bad("steps", "needs at least 2 entries"));
        }
        let steps = raw
            .iter()
            .enumerate()
            .map(|(i, s)| step(s, i))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Trace {
            physics,
            physics_hz,
            ctrl_hz,
            drone,
            initial,
            steps,
        })
    }

    /// Physics sub-steps per control step.
    pub fn substeps(&self) -> u32 {
        self.physics_hz / self.ctrl_hz
    }
}

fn step(s: &Value, i: usize) -> Result<TraceStep, TraceError> {
    let pre = format!("steps[{i}].");
    let field = |k: &str| format!("{pre}{k}");
    let v3 = |k: &str| vec3(get(s, &pre, k)?, &field(k));
    vec3(get(s, &pre, "rpy")?, &field("rpy"))?;
    let q = fixed::<4>(get(s, &pre, "quat")?, &field("quat"))?;
    let quat = Quaternion::new(q[3], q[0], q[1], q[2]);
    if (quat.norm() - 1.0).abs() > 1e-3 {
        return Err(bad(
            &field("quat"),
            format!(
                "must be a unit quaternion (x, y, z, w), norm is {}",
                quat.norm()
            ),
        ));
    }
    Ok(TraceStep {
        t_s: num(get(s, &pre, "t")?, &field("t"))?,
        target_pos_m: v3("target_pos")?,
        target_vel_mps: v3("target_vel")?,
        target_rpy_rad: v3("target_rpy")?,
        state: DroneState {
            pos_m: v3("pos")?,
            vel_mps: v3("vel")?,
            quat: UnitQuaternion::new_unchecked(quat),
            ang_vel_radps: v3("ang_vel")?,
        },
        rpm: fixed::<4>(get(s, &pre, "rpm")?, &field("rpm"))?,
    })
}

fn get<'a>(v: &'a Value, prefix: &str, key: &str) -> Result<&'a Value, TraceError> {
    v.get(key)
        .ok_or_else(|| bad(&format!("{prefix}{key}"), "missing"))
}

fn num(v: &Value, field: &str) -> Result<f64, TraceError> {
    match v.as_f64() {
        Some(x) if x.is_finite() => Ok(x),
        _ => Err(bad(field, format!("must be a finite number, found {v}"))),
    }
}

fn rate(v: &Value, key: &str) -> Result<u32, TraceError> {
    get(v, "", key)?
        .as_u64()
        .and_then(|r| u32::try_from(r).ok())
        .filter(|r| *r > 0)
        .ok_or_else(|| bad(key, "must be a positive integer (Hz)"))
}

fn fixed<const N: usize>(v: &Value, field: &str) -> Result<[f64; N], TraceError> {
    let a = v
        .as_array()
        .filter(|a| a.len() == N)
        .ok_or_else(|| bad(field, format!("must be an array of {N} numbers")))?;
    let mut out = [0.0; N];
    for (i, (o, x)) in out.iter_mut().zip(a).enumerate() {
        *o = num(x, &format!("{field}[{i}]"))?;
    }
    Ok(out)
}

fn vec3(v: &Value, field: &str) -> Result<Vector3<f64>, TraceError> {
    fixed::<3>(v, field).map(Vector3::from)
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINI: &str = r#"{"format": "impedancegpt-sim-reference/1", "physics": "pyb", "physics_hz": 240, "ctrl_hz": 48, "g": 9.8,
      "drone": {"mass": 0.027, "arm": 0.0397, "ixx": 1.4e-5, "iyy": 1.4e-5, "izz": 2.17e-5, "kf": 3.16e-10, "km": 7.94e-12, "thrust2weight": 2.25, "max_rpm": 21702.6438},
      "initial": {"pos": [0, 0, 0.1], "rpy": [0, 0, 0], "vel": [0, 0, 0], "ang_vel": [0, 0, 0]},
      "steps": [STEP, STEP]}"#;
    const STEP: &str = r#"{"t": 0, "target_pos": [0, 0, 0.1], "target_vel": [0, 0, 0], "target_rpy": [0, 0, 0], "pos": [0, 0, 0.1],
      "quat": [0, 0, 0, 1], "rpy": [0, 0, 0], "vel": [0, 0, 0], "ang_vel": [0, 0, 0], "rpm": [1, 2, 3, 4]}"#;

    fn mini() -> String {
        MINI.replace("STEP", STEP)
    }

    #[test]
    fn parses_a_minimal_trace() {
        let t = Trace::from_json_str(&mini()).unwrap();
        assert_eq!(t.physics, Physics::Pyb);
        assert_eq!(t.substeps(), 5);
        assert_eq!(t.steps[1].rpm, [1.0, 2.0, 3.0, 4.0]);
    }

    #[test]
    fn errors_name_the_field() {
        let cases = [
            (
                mini().replace("sim-reference/1", "sim-reference/2"),
                "format",
            ),
            (
                mini().replacen("\"rpm\": [1, 2, 3, 4]", "\"rpm\": [1, 2, 3]", 1),
                "steps[0].rpm",
            ),
            (
                mini().replacen("\"quat\": [0, 0, 0, 1]", "\"quat\": [0, 0, 0, \"NaN\"]", 1),
                "steps[0].quat[3]",
            ),
            (
                mini().replacen("\"quat\": [0, 0, 0, 1]", "\"quat\": [0, 0, 0, 2]", 1),
                "steps[0].quat",
            ),
            (mini().replacen("\"t\": 0, ", "", 1), "steps[0].t"),
            (
                mini().replace("\"ctrl_hz\": 48", "\"ctrl_hz\": 50"),
                "ctrl_hz",
            ),
            (mini().replace("\"kf\": 3.16e-10", "\"kf\": 1e999"), "JSON"),
        ];
        for (text, field) in cases {
            let e = Trace::from_json_str(&text).unwrap_err().to_string();
            assert!(e.starts_with(field) || e.contains(field), "{field}: {e}");
        }
    }
}
