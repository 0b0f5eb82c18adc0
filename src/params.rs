//! Impedance parameters (virtual mass, stiffness, damping, force, separation),
//! obstacle kinds, and the paper's safe ranges (Table 1, docs/scenarios.md).
//! Owns the guardrail check that every parameter set passes before it is
//! printed or flown. Pure: no I/O.

use serde::{Deserialize, Serialize};
use std::fmt;

/// What an obstacle is, for the controller: hard (inanimate: stands,
/// cylinders) or soft (alive: humans).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ObstacleKind {
    Hard,
    Soft,
}

impl fmt::Display for ObstacleKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            ObstacleKind::Hard => "hard",
            ObstacleKind::Soft => "soft",
        })
    }
}

/// What a scene holds, for retrieval: only hard, only soft, or both.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SceneKind {
    Hard,
    Soft,
    Mixed,
}

impl SceneKind {
    /// The parameter ranges a scene of this kind must respect. A mixed scene
    /// gets the soft (safe) ranges.
    pub fn range_kind(self) -> ObstacleKind {
        match self {
            SceneKind::Hard => ObstacleKind::Hard,
            SceneKind::Soft | SceneKind::Mixed => ObstacleKind::Soft,
        }
    }
}

impl fmt::Display for SceneKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            SceneKind::Hard => "hard",
            SceneKind::Soft => "soft",
            SceneKind::Mixed => "mixed",
        })
    }
}

/// The impedance parameters retrieval returns and the controller flies.
/// Field names are the JSON names of docs/scenarios.md; units are SI.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImpedanceParams {
    /// Virtual mass m, kg.
    pub mass: f64,
    /// Virtual stiffness k, N/m.
    pub stiffness: f64,
    /// Virtual damping d, N·s/m.
    pub damping: f64,
    /// External virtual force coefficient F, N.
    pub force: f64,
    /// Separation c between the drones' centres of mass, m.
    pub separation: f64,
}

/// Representative hard parameters (inside Table 1's hard box): what the tests
/// and benches compare soft parameters against.
pub const EXAMPLE_HARD: ImpedanceParams = ImpedanceParams {
    mass: 1.2,
    stiffness: 8.5,
    damping: 4.0,
    force: 0.55,
    separation: 0.35,
};

/// Representative soft parameters (inside Table 1's soft box).
pub const EXAMPLE_SOFT: ImpedanceParams = ImpedanceParams {
    mass: 5.0,
    stiffness: 0.5,
    damping: 1.5,
    force: 0.3,
    separation: 0.7,
};

/// An inclusive range [min, max].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    pub min: f64,
    pub max: f64,
}

impl Range {
    pub const fn new(min: f64, max: f64) -> Self {
        Range { min, max }
    }
    pub fn contains(&self, v: f64) -> bool {
        v.is_finite() && v >= self.min && v <= self.max
    }
    pub fn clamp(&self, v: f64) -> f64 {
        v.clamp(self.min, self.max)
    }
}

/// The safe box for one obstacle kind (Table 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafeRanges {
    pub mass: Range,
    pub stiffness: Range,
    pub damping: Range,
    pub force: Range,
    pub separation: Range,
}

pub const HARD_RANGES: SafeRanges = SafeRanges {
    mass: Range::new(1.0, 1.5),
    stiffness: Range::new(7.0, 10.0),
    damping: Range::new(3.0, 5.0),
    force: Range::new(0.4, 0.7),
    separation: Range::new(0.2, 0.5),
};

pub const SOFT_RANGES: SafeRanges = SafeRanges {
    mass: Range::new(3.0, 7.0),
    stiffness: Range::new(0.1, 0.9),
    damping: Range::new(1.0, 2.0),
    force: Range::new(0.2, 0.45),
    separation: Range::new(0.6, 0.9),
};

impl ObstacleKind {
    pub fn safe_ranges(self) -> &'static SafeRanges {
        match self {
            ObstacleKind::Hard => &HARD_RANGES,
            ObstacleKind::Soft => &SOFT_RANGES,
        }
    }
}

/// A parameter outside its safe range (or not finite).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("params.{field} = {value} is outside the safe {kind} range [{min}, {max}]")]
pub struct RangeError {
    pub field: &'static str,
    pub value: f64,
    pub kind: ObstacleKind,
    pub min: f64,
    pub max: f64,
}

impl ImpedanceParams {
    /// The fields with their JSON names, in order.
    pub fn fields(&self) -> [(&'static str, f64); 5] {
        [
            ("mass", self.mass),
            ("stiffness", self.stiffness),
            ("damping", self.damping),
            ("force", self.force),
            ("separation", self.separation),
        ]
    }

    /// The guardrail: every parameter finite and inside the safe range of `kind`.
    pub fn check(&self, kind: ObstacleKind) -> Result<(), RangeError> {
        let r = kind.safe_ranges();
        let ranges = [r.mass, r.stiffness, r.damping, r.force, r.separation];
        for ((field, value), range) in self.fields().into_iter().zip(ranges) {
            if !range.contains(value) {
                return Err(RangeError {
                    field,
                    value,
                    kind,
                    min: range.min,
                    max: range.max,
                });
            }
        }
        Ok(())
    }

    /// Clamp every parameter into the safe range of `kind` (for `--clamp`
    /// style flags; callers warn). A NaN becomes the range minimum.
    pub fn clamped(&self, kind: ObstacleKind) -> ImpedanceParams {
        let r = kind.safe_ranges();
        let c = |v: f64, range: Range| {
            if v.is_nan() {
                range.min
            } else {
                range.clamp(v)
            }
        };
        ImpedanceParams {
            mass: c(self.mass, r.mass),
            stiffness: c(self.stiffness, r.stiffness),
            damping: c(self.damping, r.damping),
            force: c(self.force, r.force),
            separation: c(self.separation, r.separation),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn soft_mid() -> ImpedanceParams {
        ImpedanceParams {
            mass: 5.0,
            stiffness: 0.5,
            damping: 1.5,
            force: 0.3,
            separation: 0.7,
        }
    }

    #[test]
    fn check_accepts_inside_and_rejects_outside() {
        assert!(soft_mid().check(ObstacleKind::Soft).is_ok());
        let e = soft_mid().check(ObstacleKind::Hard).unwrap_err();
        assert_eq!(e.field, "mass");
        let mut p = soft_mid();
        p.damping = f64::NAN;
        assert_eq!(p.check(ObstacleKind::Soft).unwrap_err().field, "damping");
        let c = p.clamped(ObstacleKind::Hard);
        assert!(c.check(ObstacleKind::Hard).is_ok());
    }

    #[test]
    fn mixed_scenes_get_soft_ranges() {
        assert_eq!(SceneKind::Mixed.range_kind(), ObstacleKind::Soft);
    }
}
