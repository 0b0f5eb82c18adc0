//! The mission report: what a flight leaves behind for people and scripts.
//!
//! Owns the trajectory log (one [`Sample`] per drone per control tick, written
//! as CSV), the flight metrics of docs/json.md (computed from the log and the
//! scene, and turned into the `simulate` JSON fields), and the two plots
//! (top-down paths over the arena, speed over time), each as SVG and PNG.
//! It must not fly, simulate or decide anything: it only reads what the
//! mission loop recorded. Metrics are pure functions; files are written only
//! by [`write_csv`], [`plot_top_down`] and [`plot_speeds`].
//!
//! Use from a mission runner:
//!
//! ```ignore
//! let mut traj = Trajectory::new(roles);          // roles[0] = Role::Leader, …
//! for tick in … { for d in 0..n { traj.push(d, Sample { t_s, pos_m, vel_mps, setpoint_m, deflection_m, slot_m }); } }
//! write_csv(&out.join("trajectory.csv"), &traj)?;
//! let m = metrics(&scene, &traj, goal_reached_at_s);   // or goal_arrival_s(&scene, &traj, 0.1)
//! let fields = metrics_json(&m);                  // merge into the simulate JSON
//! plot_top_down(&scene, &traj, &scene.name, &svg, &png)?;
//! plot_speeds(&traj, &scene.name, &svg2, &png2)?;
//! ```
//!
//! Every drone is expected to be sampled at the same ticks (sample `k` of
//! every drone at the same time); drone–drone metrics pair samples by index.
//!
//! Text in plots uses DejaVu Sans, compiled in from `assets/fonts/` and
//! registered with plotters at first use, so no system font library is needed.

mod closest;
mod formation;
mod gate;
mod landing;
mod metrics;
mod plot;
mod trajectory;

pub use formation::{FormationMetrics, MANOEUVRE_MPS2, SETTLED_M};
pub use gate::missed_gate;
pub use landing::{landing, Landing, LANDING_SLOT_M, PERSON_CLEAR_M};
pub use metrics::{
    goal_arrival_s, metrics, metrics_json, Metrics, AIRBORNE_MIN_Z_M, DRONE_CONTACT_M,
};
pub use plot::{plot_speeds, plot_top_down};
pub use trajectory::{write_csv, Role, Sample, Trajectory, CSV_HEADER};

use std::path::PathBuf;
use std::sync::OnceLock;

/// A report file that could not be drawn or written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error("{path}: cannot write: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: cannot encode the PNG: {source}")]
    Encode {
        path: PathBuf,
        #[source]
        source: image::ImageError,
    },
    #[error("cannot draw the plot: {0}")]
    Draw(String),
    #[error("the bundled font could not be loaded")]
    Font,
}

/// The family name plots ask for; the bundled font is registered under it.
pub(crate) const FONT_FAMILY: &str = "sans-serif";

static FONT_BYTES: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Register the bundled font with plotters once per process.
pub(crate) fn ensure_font() -> Result<(), ReportError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT_FAMILY, plotters::style::FontStyle::Normal, FONT_BYTES)
            .is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(ReportError::Font)
    }
}

/// The speed the metrics and plots report: the norm of the recorded velocity
/// in the flight plane (x, y), raw — never smoothed or clipped. Take-off and
/// landing are vertical and the same for every parameter set, so the vertical
/// component would only hide how the swarm avoided its obstacles.
pub fn horizontal_speed_mps(vel_mps: [f64; 3]) -> f64 {
    vel_mps[0].hypot(vel_mps[1])
}
