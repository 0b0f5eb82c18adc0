//! One connected Crazyflie and the tasks that serve it: telemetry drained
//! from its log blocks into latest-value channels (crazyflie-lib queues
//! every sample, so a slow reader would get ever older ones), one uplink
//! task that sends the commands queued for it in order (a land is
//! `notify_setpoint_stop` and the high-level land back to back, with nothing
//! between them), the emergency-stop watchdog's keep-alive, a latency probe
//! (a sample's age is the time since it arrived plus half the round trip),
//! and a monitor that notices when the link drops. Every await on the library is bounded
//! by a timeout. Units are converted here and only here: crazyflie-lib's
//! low-level yaw is in degrees, the high-level commander's in radians.

use super::uri::DroneSpec;
use crazyflie_lib::subsystems::log::{LogData, LogPeriod, LogStream};
use crazyflie_lib::Crazyflie;
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tokio::sync::{mpsc, watch};
use tokio::task::JoinHandle;
use tokio::time::{timeout, Instant};

/// Every single library call (a queued packet, a param write) gets this long.
pub const CALL_TIMEOUT: Duration = Duration::from_millis(2000);
/// Commands are queued, so sending one takes no time; this is generous.
pub const SEND_TIMEOUT: Duration = Duration::from_millis(250);
/// How often the round trip is measured (a link-service echo).
pub const LATENCY_PROBE_PERIOD: Duration = Duration::from_millis(500);
/// A round trip slower than this counts as this slow.
pub const LATENCY_PROBE_TIMEOUT: Duration = Duration::from_millis(2000);
/// The supervisor's emergency-stop watchdog fires after 1000 ms without a
/// keep-alive; 4 Hz leaves three chances inside that window.
pub const WATCHDOG_PERIOD: Duration = Duration::from_millis(250);

/// A value and when it arrived (host clock).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stamped<T> {
    pub value: T,
    pub at: Instant,
}

/// Position and velocity from `stateEstimate` (world frame, m and m/s).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StateSample {
    pub pos_m: [f64; 3],
    pub vel_mps: [f64; 3],
    /// The firmware's timestamp of the sample (ms since boot).
    pub cf_ms: u32,
}

/// The slow block: battery, supervisor bits, power state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StatusSample {
    pub battery_v: f64,
    pub supervisor: u16,
    pub pm_state: i8,
}

/// Supervisor bits (crazyflie-lib's `SupervisorInfo` layout).
pub mod bits {
    pub const CAN_BE_ARMED: u16 = 1 << 0;
    pub const ARMED: u16 = 1 << 1;
    pub const CAN_FLY: u16 = 1 << 3;
    pub const FLYING: u16 = 1 << 4;
    pub const TUMBLED: u16 = 1 << 5;
    pub const LOCKED: u16 = 1 << 6;
    pub const CRASHED: u16 = 1 << 7;
}

pub const STATE_VARS: [&str; 6] = [
    "stateEstimate.x",
    "stateEstimate.y",
    "stateEstimate.z",
    "stateEstimate.vx",
    "stateEstimate.vy",
    "stateEstimate.vz",
];
pub const STATUS_VARS: [&str; 3] = ["pm.vbat", "supervisor.info", "pm.state"];

/// What the uplink task sends, in order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command {
    TakeOff {
        height_m: f64,
        duration_s: f64,
    },
    Position {
        pos_m: [f64; 3],
        yaw_rad: f64,
    },
    VelocityWorld {
        vel_mps: [f64; 3],
        yaw_rate_radps: f64,
    },
    SetpointStop,
    /// `notify_setpoint_stop` immediately followed by a high-level land.
    Land {
        duration_s: f64,
    },
    /// High-level stop: motors off once landed.
    HlStop,
}

/// Radians (this program) to degrees (crazyflie-lib's low-level yaw and
/// yaw rate), as the f32 the library takes.
pub fn deg_for_crazyflie(rad: f64) -> f32 {
    rad.to_degrees() as f32
}

/// The link's condition, shared by its tasks.
#[derive(Debug, Default)]
pub struct LinkState {
    /// Half the last measured round trip (s): how long a sample travelled
    /// before it arrived. A sample's age is this plus the time since it came.
    pub latency_s: Option<f64>,
    /// When and why the link dropped.
    pub lost: Option<(Instant, String)>,
    /// We are disconnecting on purpose: a close is not a loss.
    pub closing: bool,
}

impl LinkState {
    pub fn mark_lost(&mut self, why: String) {
        if !self.closing && self.lost.is_none() {
            self.lost = Some((Instant::now(), why));
        }
    }
}

/// One connected drone and its tasks.
pub struct DroneLink {
    pub spec: DroneSpec,
    pub cf: Arc<Crazyflie>,
    pub state: watch::Receiver<Option<Stamped<StateSample>>>,
    pub status: watch::Receiver<Option<Stamped<StatusSample>>>,
    pub link: Arc<Mutex<LinkState>>,
    cmd: Option<mpsc::UnboundedSender<Command>>,
    uplink: Option<JoinHandle<()>>,
    tasks: Vec<JoinHandle<()>>,
    watchdog: Option<JoinHandle<()>>,
}

impl DroneLink {
    /// Start the telemetry blocks and the tasks of a connected drone.
    pub async fn start(
        spec: DroneSpec,
        cf: Arc<Crazyflie>,
        state_period_ms: u64,
        status_period_ms: u64,
    ) -> Result<DroneLink, String> {
        let link = Arc::new(Mutex::new(LinkState::default()));
        let state_stream = start_block(&cf, &STATE_VARS, state_period_ms)
            .await
            .map_err(|e| format!("cannot log the state estimate: {e}"))?;
        let status_stream = start_block(&cf, &STATUS_VARS, status_period_ms)
            .await
            .map_err(|e| format!("cannot log the battery and supervisor: {e}"))?;
        let (state_tx, state) = watch::channel(None);
        let (status_tx, status) = watch::channel(None);
        let mut tasks = vec![
            spawn_drain(state_stream, state_tx, decode_state),
            spawn_drain(status_stream, status_tx, decode_status),
        ];
        // The link monitor: wait_disconnect returns when the link closes.
        {
            let (cf, link) = (cf.clone(), link.clone());
            tasks.push(tokio::spawn(async move {
                let reason = cf.wait_disconnect().await;
                if let Ok(mut l) = link.lock() {
                    l.mark_lost(reason);
                }
            }));
        }
        // The latency probe: a slow link delivers samples regularly but late,
        // which the time since arrival cannot show.
        {
            let (cf, link) = (cf.clone(), link.clone());
            tasks.push(tokio::spawn(async move {
                let mut tick = tokio::time::interval(LATENCY_PROBE_PERIOD);
                tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
                loop {
                    tick.tick().await;
                    // The link service's echo: a channel nothing else uses.
                    // (Timed here on tokio's clock; the library's own figure
                    // uses the wall clock.)
                    let sent = Instant::now();
                    let r = timeout(LATENCY_PROBE_TIMEOUT, cf.link_service.ping()).await;
                    let half = match r {
                        Ok(Ok(_)) => sent.elapsed().as_secs_f64() / 2.0,
                        Ok(Err(crazyflie_lib::Error::Disconnected)) => return,
                        // The library gives up on an echo after 1 s.
                        Ok(Err(crazyflie_lib::Error::Timeout)) | Err(_) => {
                            sent.elapsed().as_secs_f64() / 2.0
                        }
                        // A late echo of an earlier probe: measure again.
                        Ok(Err(_)) => continue,
                    };
                    if let Ok(mut l) = link.lock() {
                        l.latency_s = Some(half);
                    }
                }
            }));
        }
        let (cmd_tx, cmd_rx) = mpsc::unbounded_channel();
        let uplink = tokio::spawn(uplink(cf.clone(), cmd_rx, link.clone()));
        Ok(DroneLink {
            spec,
            cf,
            state,
            status,
            link,
            cmd: Some(cmd_tx),
            uplink: Some(uplink),
            tasks,
            watchdog: None,
        })
    }

    /// Arm the supervisor's emergency-stop watchdog and keep it alive at
    /// 4 Hz until [`DroneLink::close`]: if this program dies or the link
    /// drops, the drone cuts its motors within a second.
    pub fn keep_watchdog_alive(&mut self) {
        if self.watchdog.is_some() {
            return;
        }
        let (cf, link) = (self.cf.clone(), self.link.clone());
        self.watchdog = Some(tokio::spawn(async move {
            let mut tick = tokio::time::interval(WATCHDOG_PERIOD);
            tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
            loop {
                tick.tick().await;
                match timeout(SEND_TIMEOUT, cf.supervisor.send_emergency_stop_watchdog()).await {
                    Ok(Ok(())) => {}
                    Ok(Err(e)) => {
                        if let Ok(mut l) = link.lock() {
                            l.mark_lost(format!("watchdog keep-alive failed: {e}"));
                        }
                        return;
                    }
                    Err(_) => {}
                }
            }
        }));
    }

    /// Queue a command (dropped once the link is gone).
    pub fn send(&self, c: Command) {
        if let Some(tx) = &self.cmd {
            let _ = tx.send(c);
        }
    }

    pub fn is_lost(&self) -> bool {
        self.link.lock().map(|l| l.lost.is_some()).unwrap_or(true)
    }

    /// Half the last measured round trip (s), 0 until measured.
    pub fn latency_s(&self) -> f64 {
        self.link
            .lock()
            .ok()
            .and_then(|l| l.latency_s)
            .unwrap_or(0.0)
    }

    pub fn lost(&self) -> Option<(Instant, String)> {
        self.link.lock().ok().and_then(|l| l.lost.clone())
    }

    /// Emergency stop now, ahead of anything queued here.
    pub fn emergency_stop(&self) {
        let cf = self.cf.clone();
        tokio::spawn(async move {
            let _ = timeout(SEND_TIMEOUT, cf.supervisor.send_emergency_stop()).await;
        });
    }

    /// Send what is queued, stop the tasks, disconnect (bounded in time).
    pub async fn close(mut self) {
        if let Ok(mut l) = self.link.lock() {
            l.closing = true;
        }
        // Let the uplink send what is queued, then end it.
        self.cmd = None;
        if let Some(u) = self.uplink.take() {
            let _ = timeout(Duration::from_secs(1), u).await;
        }
        // The library's queue still holds the last commands (a stop after
        // the landing); a disconnect drops them, so give them a round trip.
        let drain = Duration::from_secs_f64(0.1 + 2.0 * self.latency_s().min(1.0));
        tokio::time::sleep(drain).await;
        if let Some(w) = self.watchdog.take() {
            w.abort();
        }
        for t in self.tasks.drain(..) {
            t.abort();
        }
        let cf = self.cf.clone();
        // In its own task: the library's disconnect unwraps its task joins.
        let _ = timeout(
            Duration::from_secs(2),
            tokio::spawn(async move { cf.disconnect().await }),
        )
        .await;
    }
}

impl Drop for DroneLink {
    fn drop(&mut self) {
        if let Some(w) = self.watchdog.take() {
            w.abort();
        }
        for t in self.tasks.drain(..) {
            t.abort();
        }
        if let Some(u) = self.uplink.take() {
            u.abort();
        }
    }
}

/// Create, fill and start a log block; every call bounded by [`CALL_TIMEOUT`].
pub async fn start_block(
    cf: &Crazyflie,
    vars: &[&str],
    period_ms: u64,
) -> Result<LogStream, String> {
    let mut block = timeout(CALL_TIMEOUT, cf.log.create_block())
        .await
        .map_err(|_| "no answer creating a log block".to_string())?
        .map_err(|e| e.to_string())?;
    for v in vars {
        timeout(CALL_TIMEOUT, block.add_variable(v))
            .await
            .map_err(|_| format!("no answer adding {v}"))?
            .map_err(|e| format!("{v}: {e}"))?;
    }
    let period = LogPeriod::from_millis(period_ms).map_err(|e| e.to_string())?;
    timeout(CALL_TIMEOUT, block.start(period))
        .await
        .map_err(|_| "no answer starting a log block".to_string())?
        .map_err(|e| e.to_string())
}

fn spawn_drain<T: Send + Sync + 'static>(
    stream: LogStream,
    tx: watch::Sender<Option<Stamped<T>>>,
    decode: fn(&LogData) -> Option<T>,
) -> JoinHandle<()> {
    tokio::spawn(async move {
        while let Ok(d) = stream.next().await {
            if let Some(value) = decode(&d) {
                tx.send_replace(Some(Stamped {
                    value,
                    at: Instant::now(),
                }));
            }
        }
    })
}

fn var(d: &LogData, name: &str) -> Option<f64> {
    d.data
        .get(name)
        .map(|v| v.to_f64_lossy())
        .filter(|v| v.is_finite())
}

fn decode_state(d: &LogData) -> Option<StateSample> {
    let mut v = [0.0; 6];
    for (slot, name) in v.iter_mut().zip(STATE_VARS) {
        *slot = var(d, name)?;
    }
    Some(StateSample {
        pos_m: [v[0], v[1], v[2]],
        vel_mps: [v[3], v[4], v[5]],
        cf_ms: d.timestamp,
    })
}

fn decode_status(d: &LogData) -> Option<StatusSample> {
    Some(StatusSample {
        battery_v: var(d, STATUS_VARS[0])?,
        supervisor: var(d, STATUS_VARS[1])? as u16,
        pm_state: var(d, STATUS_VARS[2]).unwrap_or(0.0) as i8,
    })
}

async fn uplink(
    cf: Arc<Crazyflie>,
    mut rx: mpsc::UnboundedReceiver<Command>,
    link: Arc<Mutex<LinkState>>,
) {
    while let Some(c) = rx.recv().await {
        let sent = timeout(SEND_TIMEOUT, send(&cf, c)).await;
        let err = match sent {
            Ok(Ok(())) => continue,
            Ok(Err(e)) => e.to_string(),
            Err(_) => "a command could not be queued in time".to_string(),
        };
        if let Ok(mut l) = link.lock() {
            l.mark_lost(err);
        }
        return;
    }
}

async fn send(cf: &Crazyflie, c: Command) -> crazyflie_lib::Result<()> {
    match c {
        Command::TakeOff {
            height_m,
            duration_s,
        } => {
            cf.high_level_commander
                .take_off(height_m as f32, None, duration_s as f32, None)
                .await
        }
        Command::Position { pos_m, yaw_rad } => {
            cf.commander
                .setpoint_position(
                    pos_m[0] as f32,
                    pos_m[1] as f32,
                    pos_m[2] as f32,
                    deg_for_crazyflie(yaw_rad),
                )
                .await
        }
        Command::VelocityWorld {
            vel_mps,
            yaw_rate_radps,
        } => {
            cf.commander
                .setpoint_velocity_world(
                    vel_mps[0] as f32,
                    vel_mps[1] as f32,
                    vel_mps[2] as f32,
                    deg_for_crazyflie(yaw_rate_radps),
                )
                .await
        }
        Command::SetpointStop => cf.commander.setpoint_stop().await,
        Command::Land { duration_s } => {
            // Back to back: the stopped high-level commander outputs a
            // motors-off setpoint until its next command arrives.
            cf.commander.notify_setpoint_stop(0).await?;
            cf.high_level_commander
                .land(0.0, None, duration_s as f32, None)
                .await
        }
        Command::HlStop => cf.high_level_commander.stop(None).await,
    }
}
