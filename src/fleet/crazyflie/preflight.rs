//! Pre-flight checks of one connected Crazyflie, each a named pass/fail
//! with a detail a person can act on: firmware (CRTP protocol and version
//! string), supervisor (not locked, crashed or tumbled; can fly, arming it
//! where the platform needs that), battery at rest, and the Kalman estimator
//! reset and settled (cflib's criterion: over 10 samples each position
//! variance moves by less than 0.001). Every library call is bounded.

use super::link::{self, bits, DroneLink, StatusSample, CALL_TIMEOUT};
use serde::Serialize;
use std::time::Duration;
use tokio::time::{timeout, Instant};

/// One check's result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Check {
    pub name: &'static str,
    pub ok: bool,
    pub detail: String,
}

/// Every check of one drone.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DronePreflight {
    pub uri: String,
    pub name: String,
    pub protocol_version: Option<u8>,
    pub firmware: Option<String>,
    pub battery_v: Option<f64>,
    pub supervisor_bits: Option<u16>,
    pub checks: Vec<Check>,
}

impl DronePreflight {
    pub fn ok(&self) -> bool {
        self.checks.iter().all(|c| c.ok)
    }

    /// The failed checks, one line.
    pub fn failures(&self) -> String {
        self.checks
            .iter()
            .filter(|c| !c.ok)
            .map(|c| format!("{}: {}", c.name, c.detail))
            .collect::<Vec<_>>()
            .join("; ")
    }
}

/// What to check and how.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PreflightOptions {
    /// Refuse below this battery voltage at rest (V).
    pub min_battery_v: f64,
    /// Send an arming request to a drone that needs one (not in a dry run:
    /// an armed brushless drone idles its motors).
    pub arm: bool,
    /// Reset the Kalman estimator and wait for it to settle.
    pub reset_estimator: bool,
    /// How long the estimator may take to settle (s).
    pub estimator_timeout_s: f64,
}

/// Variance spread below which the estimator counts as settled (cflib).
const SETTLED_SPREAD: f64 = 0.001;
/// Samples the spread is measured over (cflib).
const SETTLED_WINDOW: usize = 10;
/// The estimator's variances are logged this often while it settles (ms).
const VARIANCE_PERIOD_MS: u64 = 50;
/// How long an arming request may take to show (s).
const ARM_TIMEOUT_S: f64 = 3.0;

/// Run every check on `d`.
pub async fn check(d: &DroneLink, opts: &PreflightOptions) -> DronePreflight {
    let mut r = DronePreflight {
        uri: d.spec.uri.clone(),
        name: d.spec.name.clone(),
        protocol_version: None,
        firmware: None,
        battery_v: None,
        supervisor_bits: None,
        checks: Vec::new(),
    };
    // Firmware: crazyflie-lib only connects to protocol 12–13.
    let proto = timeout(CALL_TIMEOUT, d.cf.platform.protocol_version()).await;
    let fw = timeout(CALL_TIMEOUT, d.cf.platform.firmware_version()).await;
    r.protocol_version = proto.ok().and_then(Result::ok);
    r.firmware = fw
        .ok()
        .and_then(Result::ok)
        .map(|s| s.trim_end_matches('\0').to_string());
    r.checks.push(match r.protocol_version {
        Some(p) => Check {
            name: "firmware",
            ok: true,
            detail: format!(
                "CRTP protocol {p}, firmware {}",
                r.firmware.as_deref().unwrap_or("(version unknown)")
            ),
        },
        None => Check {
            name: "firmware",
            ok: false,
            detail: "no answer to the protocol-version request".into(),
        },
    });
    r.checks
        .push(supervisor(d, opts, &mut r.supervisor_bits).await);
    // Battery, from the status log block (at rest: before take-off).
    let status = first_status(d, Duration::from_secs(2)).await;
    r.battery_v = status.map(|s| s.battery_v);
    r.checks.push(match status {
        Some(s) if s.battery_v >= opts.min_battery_v => Check {
            name: "battery",
            ok: true,
            detail: format!("{:.2} V at rest", s.battery_v),
        },
        Some(s) => Check {
            name: "battery",
            ok: false,
            detail: format!(
                "{:.2} V at rest, below --min-battery-v {:.2} V: charge or swap it",
                s.battery_v, opts.min_battery_v
            ),
        },
        None => Check {
            name: "battery",
            ok: false,
            detail: "no battery reading (pm.vbat) within 2 s".into(),
        },
    });
    if opts.reset_estimator {
        r.checks.push(estimator(d, opts.estimator_timeout_s).await);
    }
    r
}

/// The latest status sample, waiting up to `wait` for the first one.
pub async fn first_status(d: &DroneLink, wait: Duration) -> Option<StatusSample> {
    let mut rx = d.status.clone();
    let found = match timeout(wait, rx.wait_for(|s| s.is_some())).await {
        Ok(Ok(s)) => s.map(|s| s.value),
        _ => None,
    };
    found
}

/// The supervisor bits, from the status log block. (crazyflie-lib's
/// `read_bitfield` caches its reply for 100 ms of wall-clock time, so a
/// poll loop would read stale bits; the logged `supervisor.info` is fresh.)
async fn read_bits(d: &DroneLink, newer_than: Option<Instant>) -> Result<u16, String> {
    let mut rx = d.status.clone();
    let fresh = |s: &Option<link::Stamped<StatusSample>>| {
        s.is_some_and(|s| newer_than.is_none_or(|t| s.at > t))
    };
    let r = match timeout(CALL_TIMEOUT, rx.wait_for(fresh)).await {
        Ok(Ok(s)) => s
            .map(|s| s.value.supervisor)
            .ok_or_else(|| "no reading".into()),
        Ok(Err(_)) => Err("the link closed".into()),
        Err(_) => Err("no supervisor.info reading within 2 s".into()),
    };
    r
}

async fn supervisor(d: &DroneLink, opts: &PreflightOptions, bits_out: &mut Option<u16>) -> Check {
    let fail = |detail: String| Check {
        name: "supervisor",
        ok: false,
        detail,
    };
    let b = match read_bits(d, None).await {
        Ok(b) => b,
        Err(e) => return fail(format!("cannot read the supervisor state: {e}")),
    };
    *bits_out = Some(b);
    if b & bits::LOCKED != 0 {
        return fail(
            "locked (an emergency stop or a setpoint timeout latched it): reboot the drone".into(),
        );
    }
    if b & bits::CRASHED != 0 {
        return fail("crashed: put it upright and reboot it".into());
    }
    if b & bits::TUMBLED != 0 {
        return fail("tumbled: put it upright".into());
    }
    if b & bits::FLYING != 0 {
        return fail("already flying".into());
    }
    if b & bits::CAN_FLY != 0 {
        return Check {
            name: "supervisor",
            ok: true,
            detail: "can fly".into(),
        };
    }
    if b & bits::CAN_BE_ARMED == 0 {
        return fail(
            "cannot fly and cannot be armed (its pre-flight checks did not pass: sensors, \
             propellers, battery?)"
                .into(),
        );
    }
    if !opts.arm {
        return Check {
            name: "supervisor",
            ok: true,
            detail: "needs arming; it will be armed before take-off".into(),
        };
    }
    let asked = Instant::now();
    match timeout(CALL_TIMEOUT, d.cf.supervisor.send_arming_request(true)).await {
        Ok(Ok(())) => {}
        _ => return fail("the arming request could not be sent".into()),
    }
    let deadline = asked + Duration::from_secs_f64(ARM_TIMEOUT_S);
    let mut since = asked;
    while Instant::now() < deadline {
        let Ok(b) = read_bits(d, Some(since)).await else {
            break;
        };
        since = Instant::now();
        *bits_out = Some(b);
        if b & bits::CAN_FLY != 0 {
            return Check {
                name: "supervisor",
                ok: true,
                detail: "armed, can fly".into(),
            };
        }
    }
    fail(format!(
        "refuses to arm: still not able to fly {ARM_TIMEOUT_S} s after the arming request"
    ))
}

async fn estimator(d: &DroneLink, timeout_s: f64) -> Check {
    let fail = |detail: String| Check {
        name: "estimator",
        ok: false,
        detail,
    };
    let started = Instant::now();
    for v in [1u8, 0u8] {
        match timeout(CALL_TIMEOUT, d.cf.param.set("kalman.resetEstimation", v)).await {
            Ok(Ok(())) => {}
            Ok(Err(e)) => return fail(format!("cannot reset the Kalman estimator: {e}")),
            Err(_) => return fail("no answer resetting the Kalman estimator".into()),
        }
    }
    let vars = ["kalman.varPX", "kalman.varPY", "kalman.varPZ"];
    let stream = match link::start_block(&d.cf, &vars, VARIANCE_PERIOD_MS).await {
        Ok(s) => s,
        Err(e) => return fail(format!("cannot log the estimator's variances: {e}")),
    };
    let mut window: Vec<[f64; 3]> = Vec::with_capacity(SETTLED_WINDOW + 1);
    let settle = async {
        loop {
            let Ok(data) = stream.next().await else {
                return false;
            };
            let mut s = [0.0; 3];
            for (slot, v) in s.iter_mut().zip(vars) {
                *slot = data.data.get(v).map_or(f64::NAN, |x| x.to_f64_lossy());
            }
            window.push(s);
            if window.len() > SETTLED_WINDOW {
                window.remove(0);
            }
            if window.len() == SETTLED_WINDOW
                && (0..3).all(|a| {
                    let (lo, hi) = window
                        .iter()
                        .fold((f64::INFINITY, f64::NEG_INFINITY), |m, s| {
                            (m.0.min(s[a]), m.1.max(s[a]))
                        });
                    hi - lo < SETTLED_SPREAD
                })
            {
                return true;
            }
        }
    };
    let settled = timeout(Duration::from_secs_f64(timeout_s.max(0.1)), settle)
        .await
        .unwrap_or(false);
    // Stop the block before dropping it: crazyflie-lib ends every other log
    // stream of the drone when a running one is dropped.
    let stopped = timeout(CALL_TIMEOUT, stream.stop()).await;
    if !matches!(stopped, Ok(Ok(_))) {
        return fail("the estimator's log block could not be stopped".into());
    }
    if settled {
        Check {
            name: "estimator",
            ok: true,
            detail: format!(
                "Kalman reset and settled in {:.1} s",
                started.elapsed().as_secs_f64()
            ),
        }
    } else {
        fail(format!(
            "the Kalman estimator did not settle within {timeout_s:.0} s (is the positioning \
             system tracking the drone?)"
        ))
    }
}
