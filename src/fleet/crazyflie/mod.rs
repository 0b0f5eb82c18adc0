//! CrazyflieFleet: real Crazyflies over crazyflie-lib 0.8 (tokio), the
//! second [`Fleet`]. One `LinkContext` for the whole fleet, one `Crazyflie`
//! per URI (the first is the leader), connected in parallel with a timeout,
//! retries and a persistent TOC cache; pre-flight checks per drone
//! ([`preflight`]); telemetry drained into latest-value channels with each
//! sample's age; commands queued per drone (never awaited by the mission);
//! the emergency-stop watchdog kept alive from connection to the end. No
//! geofence exists in the firmware: the mission's guard enforces it on the
//! host before every setpoint. Tests drive the very same code through
//! [`CrazyflieFleet::connect`] with links to a fake Crazyflie.

pub mod link;
pub mod preflight;
pub mod radio;
pub mod toc_cache;
pub mod uri;

use super::{DroneFault, DroneReport, DroneTelemetry, Fleet, FleetError};
use crate::setpoint::{OnboardIntegral, Setpoint};
use crazyflie_lib::Crazyflie;
use link::{bits, Command, DroneLink};
use nalgebra::Vector3;
use preflight::{DronePreflight, PreflightOptions};
use radio::{ConnectFailure, RadioError};
use std::future::Future;
use std::pin::Pin;
use std::sync::Arc;
use std::time::Duration;
use tokio::time::{timeout, Instant};
use uri::DroneSpec;

/// A future that connects drone i.
pub type ConnectFuture = Pin<Box<dyn Future<Output = crazyflie_lib::Result<Crazyflie>> + Send>>;
/// Makes a connection attempt to drone i (its index in the spec list).
pub type Connector = Arc<dyn Fn(usize) -> ConnectFuture + Send + Sync>;

/// How to bring the fleet up.
#[derive(Debug, Clone, PartialEq)]
pub struct ConnectOptions {
    /// One connection attempt may take this long (s): the first connect
    /// fetches about 300 TOC entries, one radio round trip each.
    pub timeout_s: f64,
    /// Attempts per drone before giving up.
    pub attempts: u32,
    /// Log period of position and velocity (ms, 10–2550).
    pub state_period_ms: u64,
    /// Log period of battery and supervisor bits (ms).
    pub status_period_ms: u64,
}

impl Default for ConnectOptions {
    fn default() -> Self {
        ConnectOptions {
            timeout_s: 20.0,
            attempts: 3,
            // 50 Hz: one fresh sample per 48 Hz control tick.
            state_period_ms: 20,
            status_period_ms: 100,
        }
    }
}

/// Real drones, index 0 the leader.
pub struct CrazyflieFleet {
    drones: Vec<DroneLink>,
    /// Land sent (or motors stopped): no setpoint may follow.
    landing: Vec<bool>,
    epoch: Option<Instant>,
    battery_takeoff_v: Vec<Option<f64>>,
    battery_end_v: Vec<Option<f64>>,
}

impl CrazyflieFleet {
    /// A connector for real radios: one shared `LinkContext`, the TOC cache
    /// in `toc_dir` (none: no cache).
    pub fn radio_connector(specs: &[DroneSpec], toc_dir: Option<std::path::PathBuf>) -> Connector {
        let ctx = Arc::new(crazyflie_lib::crazyflie_link::LinkContext::new());
        let uris: Arc<Vec<String>> = Arc::new(specs.iter().map(|s| s.uri.clone()).collect());
        match toc_dir {
            Some(dir) => {
                let cache = toc_cache::FileTocCache::new(dir);
                Arc::new(move |i| {
                    let (ctx, uris, cache) = (ctx.clone(), uris.clone(), cache.clone());
                    Box::pin(async move {
                        let uri = uris.get(i).cloned().unwrap_or_default();
                        Crazyflie::connect_from_uri(&ctx, &uri, cache).await
                    })
                })
            }
            None => Arc::new(move |i| {
                let (ctx, uris) = (ctx.clone(), uris.clone());
                Box::pin(async move {
                    let uri = uris.get(i).cloned().unwrap_or_default();
                    Crazyflie::connect_from_uri(&ctx, &uri, crazyflie_lib::NoTocCache).await
                })
            }),
        }
    }

    /// Connect every drone in parallel (each attempt in its own task, with a
    /// timeout; library panics are caught) and start its telemetry. On any
    /// failure the drones already connected are disconnected again.
    pub async fn connect(
        specs: &[DroneSpec],
        connector: Connector,
        opts: &ConnectOptions,
    ) -> Result<CrazyflieFleet, RadioError> {
        let mut set = tokio::task::JoinSet::new();
        for (i, spec) in specs.iter().enumerate() {
            let (spec, connector, opts) = (spec.clone(), connector.clone(), opts.clone());
            set.spawn(async move { (i, connect_one(i, spec, connector, &opts).await) });
        }
        let mut links: Vec<Option<DroneLink>> = (0..specs.len()).map(|_| None).collect();
        let mut errors: Vec<(usize, RadioError)> = Vec::new();
        while let Some(joined) = set.join_next().await {
            match joined {
                Ok((i, Ok(l))) => links[i] = Some(l),
                Ok((i, Err(e))) => errors.push((i, e)),
                Err(e) => errors.push((
                    usize::MAX,
                    RadioError::Connect {
                        name: "?".into(),
                        uri: "?".into(),
                        attempts: 1,
                        last: format!("a connection task failed: {e}"),
                    },
                )),
            }
        }
        if !errors.is_empty() {
            for l in links.into_iter().flatten() {
                l.close().await;
            }
            errors.sort_by_key(|(i, _)| *i);
            let mut errors: Vec<RadioError> = errors.into_iter().map(|(_, e)| e).collect();
            // No radio is one problem, however many drones it hits.
            if let Some(no_radio) = errors
                .iter()
                .position(|e| matches!(e, RadioError::NoRadio(_)))
            {
                return Err(errors.swap_remove(no_radio));
            }
            return Err(if errors.len() == 1 {
                errors.swap_remove(0)
            } else {
                RadioError::Several(errors)
            });
        }
        let drones: Vec<DroneLink> = links.into_iter().flatten().collect();
        let n = drones.len();
        Ok(CrazyflieFleet {
            drones,
            landing: vec![false; n],
            epoch: None,
            battery_takeoff_v: vec![None; n],
            battery_end_v: vec![None; n],
        })
    }

    /// The drones' specs, in fleet order.
    pub fn specs(&self) -> Vec<DroneSpec> {
        self.drones.iter().map(|d| d.spec.clone()).collect()
    }

    /// Keep every drone's emergency-stop watchdog alive from now on (4 Hz):
    /// should this program or a link die, the drone stops within 1 s.
    pub fn keep_watchdogs_alive(&mut self) {
        for d in &mut self.drones {
            d.keep_watchdog_alive();
        }
    }

    /// Every pre-flight check on every drone, in parallel.
    pub async fn preflight(&self, opts: &PreflightOptions) -> Vec<DronePreflight> {
        let checks = self.drones.iter().map(|d| preflight::check(d, opts));
        futures::future::join_all(checks).await
    }

    /// One report per drone; mission time 0 is the first `advance_to`.
    pub fn reports(&self) -> Vec<DroneReport> {
        let now = Instant::now();
        self.drones
            .iter()
            .enumerate()
            .map(|(i, d)| {
                let lost = d.lost();
                DroneReport {
                    uri: d.spec.uri.clone(),
                    name: d.spec.name.clone(),
                    battery_takeoff_v: self.battery_takeoff_v[i],
                    battery_landing_v: self.battery_end_v[i]
                        .or_else(|| d.status.borrow().map(|s| s.value.battery_v)),
                    link_losses: u32::from(lost.is_some()),
                    link_lost_at_s: lost.and_then(|(at, _)| {
                        self.epoch
                            .map(|e| at.saturating_duration_since(e).as_secs_f64())
                    }),
                    last_telemetry_age_s: d
                        .state
                        .borrow()
                        .map(|s| now.saturating_duration_since(s.at).as_secs_f64() + d.latency_s()),
                }
            })
            .collect()
    }

    /// Why each lost link was lost, by drone index.
    pub fn link_losses(&self) -> Vec<(usize, String)> {
        self.drones
            .iter()
            .enumerate()
            .filter_map(|(i, d)| d.lost().map(|(_, why)| (i, why)))
            .collect()
    }

    /// Send what is queued and disconnect every drone (bounded in time).
    pub async fn close(self) {
        let closes = self.drones.into_iter().map(DroneLink::close);
        futures::future::join_all(closes).await;
    }

    fn battery_now(&self, i: usize) -> Option<f64> {
        self.drones[i].status.borrow().map(|s| s.value.battery_v)
    }
}

/// Connect one drone: attempts in spawned tasks (a library panic becomes an
/// error), each bounded by the timeout; then its telemetry.
async fn connect_one(
    i: usize,
    spec: DroneSpec,
    connector: Connector,
    opts: &ConnectOptions,
) -> Result<DroneLink, RadioError> {
    let attempts = opts.attempts.max(1);
    let mut last = String::new();
    for _ in 0..attempts {
        let task = tokio::spawn(connector(i));
        let abort = task.abort_handle();
        let r = timeout(Duration::from_secs_f64(opts.timeout_s.max(0.1)), task).await;
        let cf = match r {
            Err(_) => {
                abort.abort();
                last = format!("no answer within {:.0} s", opts.timeout_s);
                continue;
            }
            Ok(Err(join)) if join.is_panic() => {
                let msg = radio::panic_text(&*join.into_panic());
                return Err(radio::from_panic(&spec.name, &spec.uri, &msg));
            }
            Ok(Err(join)) => {
                last = format!("the connection task ended: {join}");
                continue;
            }
            Ok(Ok(Err(e))) => match radio::classify(&spec.name, &spec.uri, &e) {
                ConnectFailure::Fatal(f) => return Err(f),
                ConnectFailure::Retry(m) => {
                    last = m;
                    continue;
                }
            },
            Ok(Ok(Ok(cf))) => cf,
        };
        let cf = Arc::new(cf);
        return DroneLink::start(
            spec.clone(),
            cf,
            opts.state_period_ms,
            opts.status_period_ms,
        )
        .await
        .map_err(|e| RadioError::Connect {
            name: spec.name.clone(),
            uri: spec.uri.clone(),
            attempts: 1,
            last: e,
        });
    }
    Err(RadioError::Connect {
        name: spec.name,
        uri: spec.uri,
        attempts,
        last,
    })
}

impl Fleet for CrazyflieFleet {
    fn len(&self) -> usize {
        self.drones.len()
    }

    fn onboard_integral(&self) -> OnboardIntegral {
        // The firmware's position PID has no horizontal integral (x/y ki 0).
        OnboardIntegral::NONE
    }

    fn telemetry(&mut self, out: &mut Vec<DroneTelemetry>) -> Result<(), FleetError> {
        out.clear();
        let now = Instant::now();
        for d in &self.drones {
            let state = *d.state.borrow();
            let status = *d.status.borrow();
            let (pos, vel, age_s) = match state {
                Some(s) => (
                    Vector3::from(s.value.pos_m),
                    Vector3::from(s.value.vel_mps),
                    now.saturating_duration_since(s.at).as_secs_f64() + d.latency_s(),
                ),
                None => (Vector3::zeros(), Vector3::zeros(), f64::INFINITY),
            };
            let sup = status.map_or(0, |s| s.value.supervisor);
            let fault = if d.is_lost() {
                Some(DroneFault::LinkLost)
            } else if sup & bits::LOCKED != 0 {
                Some(DroneFault::Locked)
            } else if sup & bits::CRASHED != 0 {
                Some(DroneFault::Crashed)
            } else if sup & bits::TUMBLED != 0 {
                Some(DroneFault::Tumbled)
            } else {
                None
            };
            out.push(DroneTelemetry {
                pos_m: pos,
                vel_mps: vel,
                age_s,
                battery_v: status.map(|s| s.value.battery_v),
                fault,
            });
        }
        Ok(())
    }

    fn take_off(&mut self, height_m: f64, duration_s: f64) -> Result<(), FleetError> {
        for i in 0..self.drones.len() {
            self.battery_takeoff_v[i] = self.battery_now(i);
            self.drones[i].send(Command::TakeOff {
                height_m,
                duration_s,
            });
        }
        Ok(())
    }

    fn send_setpoints(&mut self, setpoints: &[Setpoint]) -> Result<(), FleetError> {
        if setpoints.len() != self.drones.len() {
            return Err(FleetError::Invalid(format!(
                "{} setpoints for {} drones",
                setpoints.len(),
                self.drones.len()
            )));
        }
        for ((d, sp), landing) in self.drones.iter().zip(setpoints).zip(&self.landing) {
            // Nothing after a land: the firmware would take it over.
            if *landing || !sp.is_finite() {
                continue;
            }
            d.send(match *sp {
                Setpoint::Position { pos_m, yaw_rad } => Command::Position {
                    pos_m: [pos_m.x, pos_m.y, pos_m.z],
                    yaw_rad,
                },
                Setpoint::VelocityWorld {
                    vel_mps,
                    yaw_rate_radps,
                } => Command::VelocityWorld {
                    vel_mps: [vel_mps.x, vel_mps.y, vel_mps.z],
                    yaw_rate_radps,
                },
                Setpoint::Stop => Command::SetpointStop,
            });
        }
        Ok(())
    }

    fn land(&mut self, duration_s: f64) -> Result<(), FleetError> {
        for (d, landing) in self.drones.iter().zip(&mut self.landing) {
            if !*landing {
                d.send(Command::Land { duration_s });
                *landing = true;
            }
        }
        Ok(())
    }

    fn motors_off(&mut self) -> Result<(), FleetError> {
        for i in 0..self.drones.len() {
            self.battery_end_v[i] = self.battery_now(i);
            self.landing[i] = true;
            self.drones[i].send(Command::HlStop);
        }
        Ok(())
    }

    fn emergency_stop(&mut self) -> Result<(), FleetError> {
        for (d, landing) in self.drones.iter().zip(&mut self.landing) {
            *landing = true;
            d.emergency_stop();
        }
        Ok(())
    }

    fn advance_to(&mut self, t_s: f64) -> Result<(), FleetError> {
        if self.epoch.is_none() {
            let back = Duration::from_secs_f64(t_s.max(0.0));
            let now = Instant::now();
            self.epoch = Some(now.checked_sub(back).unwrap_or(now));
        }
        Ok(())
    }
}
