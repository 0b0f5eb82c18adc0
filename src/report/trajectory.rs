//! The trajectory log: what each drone did at each control tick, kept in
//! memory while the mission runs and written once as CSV. Owns the sample
//! layout and the CSV columns; computes nothing.

use super::ReportError;
use std::io::{BufWriter, Write};
use std::path::Path;

/// What a drone does in the swarm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    Leader,
    Follower,
}

impl Role {
    /// `leader` or `follower` (the CSV's `role` column).
    pub fn as_str(self) -> &'static str {
        match self {
            Role::Leader => "leader",
            Role::Follower => "follower",
        }
    }
}

/// One drone at one tick, in the arena frame (m, m/s, s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Mission time of the tick.
    pub t_s: f64,
    /// Measured (or simulated) position of the drone's centre.
    pub pos_m: [f64; 3],
    /// Measured velocity; speeds in the metrics are its norm, unfiltered.
    pub vel_mps: [f64; 3],
    /// The position setpoint sent to the drone at this tick.
    pub setpoint_m: [f64; 3],
    /// How far the obstacle link displaced this drone's target (m); 0 when
    /// no obstacle link is active.
    pub deflection_m: f64,
    /// Where a follower's formation slot was (horizontally, m): the leader's
    /// measured position plus the slot's offset; None for the leader and
    /// outside the cruise.
    pub slot_m: Option<[f64; 2]>,
}

/// Samples of a whole swarm: `samples[drone][tick]`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trajectory {
    /// Role of each drone, by drone index.
    pub roles: Vec<Role>,
    /// `samples[drone]` in time order.
    pub samples: Vec<Vec<Sample>>,
    /// The cruise: from the end of the take-off to the start of the landing
    /// (mission time, s); None when the swarm never cruised. The end is the
    /// last sample's time while the swarm is still cruising.
    pub cruise_s: Option<[f64; 2]>,
}

impl Trajectory {
    /// An empty log for drones with these roles.
    pub fn new(roles: Vec<Role>) -> Self {
        let samples = vec![Vec::new(); roles.len()];
        Trajectory {
            roles,
            samples,
            cruise_s: None,
        }
    }

    /// An empty log with room for `ticks` samples per drone.
    pub fn with_capacity(roles: Vec<Role>, ticks: usize) -> Self {
        let samples = (0..roles.len())
            .map(|_| Vec::with_capacity(ticks))
            .collect();
        Trajectory {
            roles,
            samples,
            cruise_s: None,
        }
    }

    /// Append a sample for `drone`.
    ///
    /// # Panics
    /// If `drone` is not an index of `roles` (a bug in the caller, not input).
    pub fn push(&mut self, drone: usize, s: Sample) {
        self.samples[drone].push(s);
    }

    /// Number of drones.
    pub fn drones(&self) -> usize {
        self.roles.len()
    }

    /// The most samples any drone has.
    pub fn ticks(&self) -> usize {
        self.samples.iter().map(Vec::len).max().unwrap_or(0)
    }

    /// Role of `drone` (a follower if the log has no role for it).
    pub fn role(&self, drone: usize) -> Role {
        self.roles.get(drone).copied().unwrap_or(Role::Follower)
    }

    /// Time of the last sample of any drone (0 when empty).
    pub fn duration_s(&self) -> f64 {
        self.samples
            .iter()
            .filter_map(|s| s.last())
            .map(|s| s.t_s)
            .filter(|t| t.is_finite())
            .fold(0.0, f64::max)
    }
}

/// The CSV header line (without the newline).
/// `slot_x_m,slot_y_m` are empty where there is no slot (the leader; outside
/// the cruise).
pub const CSV_HEADER: &str = "t_s,drone,role,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps,sp_x_m,sp_y_m,sp_z_m,deflection_m,slot_x_m,slot_y_m";

/// Write the log as CSV: [`CSV_HEADER`], then one row per drone per tick,
/// tick-major (all drones at tick 0, then tick 1, …). Numbers are written in
/// Rust's shortest round-trip form, so reading the file back is exact.
pub fn write_csv(path: &Path, traj: &Trajectory) -> Result<(), ReportError> {
    let io = |source| ReportError::Io {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::create(path).map_err(io)?;
    let mut w = BufWriter::new(file);
    write_rows(&mut w, traj).map_err(io)?;
    w.flush().map_err(io)
}

fn write_rows(w: &mut impl Write, traj: &Trajectory) -> std::io::Result<()> {
    writeln!(w, "{CSV_HEADER}")?;
    for k in 0..traj.ticks() {
        for (d, samples) in traj.samples.iter().enumerate() {
            let Some(s) = samples.get(k) else { continue };
            let (p, v, sp) = (s.pos_m, s.vel_mps, s.setpoint_m);
            write!(
                w,
                "{},{d},{},{},{},{},{},{},{},{},{},{},{}",
                s.t_s,
                traj.role(d).as_str(),
                p[0],
                p[1],
                p[2],
                v[0],
                v[1],
                v[2],
                sp[0],
                sp[1],
                sp[2],
                s.deflection_m
            )?;
            match s.slot_m {
                Some([x, y]) => writeln!(w, ",{x},{y}")?,
                None => writeln!(w, ",,")?,
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(t_s: f64, x: f64) -> Sample {
        Sample {
            t_s,
            pos_m: [x, 0.5, 1.0],
            vel_mps: [0.25, 0.0, 0.0],
            setpoint_m: [x + 0.1, 0.5, 1.0],
            deflection_m: 0.0,
            slot_m: None,
        }
    }

    #[test]
    fn rows_are_tick_major_and_exact() {
        let mut t = Trajectory::new(vec![Role::Leader, Role::Follower]);
        for k in 0..3 {
            let ts = k as f64 * 0.1;
            t.push(0, sample(ts, ts));
            t.push(1, sample(ts, -ts));
        }
        let mut out = Vec::new();
        write_rows(&mut out, &t).unwrap();
        let text = String::from_utf8(out).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 1 + 6);
        assert_eq!(lines[0], CSV_HEADER);
        assert!(lines[1].starts_with("0,0,leader,0,0.5,1,"));
        assert!(lines[2].starts_with("0,1,follower,-0,0.5,1,"));
        let last: Vec<f64> = lines[6].split(',').filter_map(|f| f.parse().ok()).collect();
        assert_eq!(last[0], 0.2);
        assert_eq!(last[2], -0.2);
        assert_eq!(lines[6].split(',').count(), CSV_HEADER.split(',').count());
    }

    #[test]
    fn duration_and_ticks() {
        let mut t = Trajectory::new(vec![Role::Leader, Role::Follower]);
        assert_eq!(t.duration_s(), 0.0);
        t.push(0, sample(0.0, 0.0));
        t.push(0, sample(0.5, 0.0));
        t.push(1, sample(0.0, 0.0));
        assert_eq!(t.ticks(), 2);
        assert_eq!(t.duration_s(), 0.5);
        assert_eq!(t.role(5), Role::Follower);
    }
}
