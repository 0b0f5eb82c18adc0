//! The real-time runner: the same [`Mission::tick`] as [`super::run_sync`],
//! on a tokio interval at the control rate (missed ticks skipped, never
//! bunched), against any fleet — Crazyflies over the radio (`fly`) or the
//! simulator stepped to the wall clock (`fly --sim`, the dress rehearsal);
//! [`Pace::Fast`] runs the very same loop on a virtual clock as fast as the
//! machine allows. The operator's interrupts (Ctrl-C, passed in as a
//! channel) are honoured at once: the first lands every drone, the second
//! cuts every motor. Nothing here awaits anything but the next tick and the
//! interrupts, so no await can hang; the fleet's own awaits are bounded
//! inside it. The trajectory of every tick is kept whatever happens.

use super::sync::{apply, new_trajectory, record};
use super::{Abort, AbortReason, Mission, Phase, RunOutcome};
use crate::fleet::{Fleet, FleetError};
use std::time::Duration;
use tokio::sync::mpsc;
use tokio::time::{Instant, MissedTickBehavior};

/// How mission time advances.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pace {
    /// One tick per control period of the wall clock (tokio's, so a paused
    /// test clock works too).
    RealTime,
    /// Ticks back to back on a virtual clock (`fly --sim --fast`): the same
    /// loop, interrupts included, as fast as the machine allows.
    Fast,
}

/// The operator's requests: each message is one Ctrl-C.
pub type Interrupts = mpsc::UnboundedReceiver<()>;

/// Drive `mission` against `fleet` at `pace` until it ends. A fleet error
/// lands what can still land, then is returned with the trajectory so far.
/// `on_phase` hears every change of phase with its mission time (progress
/// for a person watching).
pub async fn run_realtime(
    mission: &mut Mission,
    fleet: &mut dyn Fleet,
    interrupts: &mut Interrupts,
    pace: Pace,
    on_phase: &mut (dyn FnMut(&Phase, f64) + Send),
) -> Result<RunOutcome, (FleetError, Box<RunOutcome>)> {
    let n = fleet.len();
    let dt = 1.0 / mission.config().control_hz;
    let max_s = mission.config().max_duration_s();
    let mut traj = new_trajectory(n, max_s, dt);
    let mut tel = Vec::with_capacity(n);
    let start = Instant::now();
    let mut ticker = tokio::time::interval(Duration::from_secs_f64(dt));
    ticker.set_missed_tick_behavior(MissedTickBehavior::Skip);
    let mut presses = 0u32;
    let mut interrupts_open = true;
    let mut k: u64 = 0;
    let mut t = 0.0;
    let mut failure: Option<FleetError> = None;
    let mut shown = std::mem::discriminant(mission.phase());
    while !mission.is_finished() {
        let now = std::mem::discriminant(mission.phase());
        if now != shown {
            shown = now;
            on_phase(mission.phase(), t);
        }
        // Wait for the next tick, or act on a Ctrl-C at once.
        let pressed = match pace {
            Pace::RealTime => {
                tokio::select! {
                    biased;
                    p = interrupts.recv(), if interrupts_open => {
                        interrupts_open = p.is_some();
                        p.is_some()
                    }
                    _ = ticker.tick() => false,
                }
            }
            Pace::Fast => {
                tokio::task::yield_now().await;
                match interrupts.try_recv() {
                    Ok(()) => true,
                    Err(mpsc::error::TryRecvError::Empty) => false,
                    Err(mpsc::error::TryRecvError::Disconnected) => false,
                }
            }
        };
        t = match pace {
            Pace::RealTime => start.elapsed().as_secs_f64(),
            Pace::Fast => k as f64 * dt,
        };
        if pressed {
            presses += 1;
            if presses == 1 {
                let action = mission.interrupt(Abort::new(t, None, AbortReason::Interrupted));
                if let Err(e) = apply(fleet, action) {
                    failure.get_or_insert(e);
                }
            } else {
                let _ = fleet.emergency_stop();
                mission.stopped(Abort::new(t, None, AbortReason::EmergencyStop));
                break;
            }
            continue;
        }
        let step = fleet.advance_to(t).and_then(|()| fleet.telemetry(&mut tel));
        let step = match step {
            Ok(()) => {
                let action = mission.tick(&tel, t);
                apply(fleet, action)
            }
            Err(e) => Err(e),
        };
        if let Err(e) = step {
            if matches!(e, FleetError::Diverged { .. }) {
                // A simulation that diverged is no longer trustworthy: stop.
                let _ = fleet.emergency_stop();
                mission.stopped(Abort::new(t, None, AbortReason::Fleet(e.to_string())));
                failure.get_or_insert(e);
                break;
            }
            // Anything else: land what still listens and keep ticking until
            // the landing is over (the last telemetry stands in if none
            // comes), so no drone is left in the air when the run returns.
            let action = mission.interrupt(Abort::new(t, None, AbortReason::Fleet(e.to_string())));
            let _ = apply(fleet, action);
            failure.get_or_insert(e);
        }
        record(&mut traj, mission, &tel, t);
        if t > max_s && !mission.is_finished() {
            let a = Abort::new(t, None, AbortReason::Overrun { limit_s: max_s });
            let act = mission.interrupt(a.clone());
            let _ = apply(fleet, act);
            mission.stopped(a);
            break;
        }
        k += 1;
    }
    on_phase(mission.phase(), t);
    let outcome = RunOutcome {
        trajectory: traj,
        reached_goal_at_s: mission.reached_goal_at_s(),
        abort: mission.abort().cloned(),
        end_s: t,
    };
    match failure {
        None => Ok(outcome),
        Some(e) => Err((e, Box::new(outcome))),
    }
}
