//! The synchronous runner: drives a [`Mission`] against a fleet as fast as
//! the CPU allows (the simulator steps its physics between ticks), one tick
//! per 1/control_hz of mission time, recording every drone at every tick.
//! What `simulate`, `demo`, `batch`, the database build and the tests use.
//! Also owns what both runners share: applying an [`Action`] to a fleet and
//! recording a tick.

use super::{Abort, AbortReason, Action, Mission, Phase};
use crate::fleet::{DroneTelemetry, Fleet, FleetError};
use crate::report::{Role, Sample, Trajectory};

/// What a run of the mission produced.
#[derive(Debug)]
pub struct RunOutcome {
    pub trajectory: Trajectory,
    pub reached_goal_at_s: Option<f64>,
    /// Why the mission aborted (None when it completed).
    pub abort: Option<Abort>,
    /// Mission time when the run ended (s).
    pub end_s: f64,
}

/// Drive `mission` against `fleet` as fast as the fleet allows. A fleet
/// error (a diverged simulation) stops the drones and is returned with the
/// trajectory so far.
pub fn run_sync(
    mission: &mut Mission,
    fleet: &mut dyn Fleet,
) -> Result<RunOutcome, (FleetError, Box<RunOutcome>)> {
    let n = fleet.len();
    let dt = 1.0 / mission.config().control_hz;
    let max_s = mission.config().max_duration_s();
    let mut traj = new_trajectory(n, max_s, dt);
    let mut tel = Vec::with_capacity(n);
    let mut k: u64 = 0;
    let result = loop {
        let t = k as f64 * dt;
        if let Err(e) = fleet.telemetry(&mut tel) {
            break Err(e);
        }
        let action = mission.tick(&tel, t);
        if let Err(e) = apply(fleet, action) {
            break Err(e);
        }
        record(&mut traj, mission, &tel, t);
        if mission.is_finished() {
            break Ok(());
        }
        if t > max_s {
            // Cannot happen with a consistent config (every phase times
            // out); land rather than loop forever if it does.
            let a = Abort::new(t, None, AbortReason::Overrun { limit_s: max_s });
            let act = mission.interrupt(a.clone());
            let _ = apply(fleet, act);
            mission.stopped(a);
            let _ = fleet.emergency_stop();
            break Ok(());
        }
        k += 1;
        if let Err(e) = fleet.advance_to(k as f64 * dt) {
            break Err(e);
        }
    };
    let end_s = k as f64 * dt;
    match result {
        Ok(()) => Ok(RunOutcome {
            trajectory: traj,
            reached_goal_at_s: mission.reached_goal_at_s(),
            abort: mission.abort().cloned(),
            end_s,
        }),
        Err(e) => {
            let _ = fleet.emergency_stop();
            let a = Abort::new(end_s, None, AbortReason::Fleet(e.to_string()));
            mission.stopped(a.clone());
            Err((
                e,
                Box::new(RunOutcome {
                    trajectory: traj,
                    reached_goal_at_s: mission.reached_goal_at_s(),
                    abort: Some(a),
                    end_s,
                }),
            ))
        }
    }
}

/// Carry out one action on the fleet.
pub(crate) fn apply(fleet: &mut dyn Fleet, action: Action<'_>) -> Result<(), FleetError> {
    match action {
        Action::Wait => Ok(()),
        Action::TakeOff {
            height_m,
            duration_s,
        } => fleet.take_off(height_m, duration_s),
        Action::Stream(sps) => fleet.send_setpoints(sps),
        Action::Land { duration_s } => fleet.land(duration_s),
        Action::MotorsOff => fleet.motors_off(),
        Action::EmergencyStop => fleet.emergency_stop(),
    }
}

/// An empty trajectory for `n` drones (index 0 the leader), sized for a
/// mission of `max_s` recorded every `dt_s`.
pub(crate) fn new_trajectory(n: usize, max_s: f64, dt_s: f64) -> Trajectory {
    let roles = (0..n)
        .map(|i| if i == 0 { Role::Leader } else { Role::Follower })
        .collect();
    Trajectory::with_capacity(roles, (max_s / dt_s) as usize + 2)
}

/// Record one tick: every drone's state, the setpoint it was sent, its
/// obstacle-link deflection.
pub(crate) fn record(traj: &mut Trajectory, mission: &Mission, tel: &[DroneTelemetry], t_s: f64) {
    let targets = mission.targets_m();
    let defl = mission.deflections_m();
    let offsets = mission.slot_offsets();
    let cruising = matches!(
        mission.phase(),
        Phase::Cruise { .. } | Phase::Settle { .. } | Phase::Hold { .. }
    );
    if cruising {
        let from = traj.cruise_s.map_or(t_s, |c| c[0]);
        traj.cruise_s = Some([from, t_s]);
    }
    let leader_xy = tel.first().map(|d| [d.pos_m.x, d.pos_m.y]);
    for (i, d) in tel.iter().enumerate().take(traj.drones()) {
        let slot_m = match (
            cruising,
            i.checked_sub(1).and_then(|f| offsets.get(f)),
            leader_xy,
        ) {
            (true, Some(o), Some(l)) => Some([l[0] + o.x, l[1] + o.y]),
            _ => None,
        };
        let sp = if cruising {
            targets.get(i).copied()
        } else {
            None
        }
        .unwrap_or(d.pos_m);
        traj.push(
            i,
            Sample {
                t_s,
                pos_m: [d.pos_m.x, d.pos_m.y, d.pos_m.z],
                vel_mps: [d.vel_mps.x, d.vel_mps.y, d.vel_mps.z],
                setpoint_m: [sp.x, sp.y, sp.z],
                deflection_m: if cruising {
                    defl.get(i).copied().unwrap_or(0.0)
                } else {
                    0.0
                },
                slot_m,
            },
        );
    }
}
