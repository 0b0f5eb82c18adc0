//! An in-process fake Crazyflie for tests: it speaks enough CRTP for the real
//! crazyflie-lib 0.8.2 (`Crazyflie::connect_from_link`) to connect, fetch the
//! log and param TOCs (with a stable CRC, so a `TocCache` works), run log
//! blocks, set and read params, read the supervisor bitfield and send
//! low-level, high-level and supervisor commands. Underneath it flies the
//! project's own simulated quadrotor (`impedancegpt::sim::SimDrone`: cf2x
//! model, DSL PID and simulated onboard commander with the 500 ms / 2 s
//! setpoint watchdog), and adds the firmware (≥ 2026.04) behaviour the sim
//! does not model: low-level vs high-level priority (HL commands ignored while
//! a low-level stream holds priority; after `notify_setpoint_stop` the
//! stopped HL outputs motors-off until the next HL command), emergency stop
//! and its 1 s watchdog (→ Locked for good), arming, battery sag and the
//! Kalman variance after a reset. Faults: old protocol version, link drop,
//! telemetry stall, packet delay (see [`FakeConfig`]).
//!
//! Time: everything uses `tokio::time` (made for
//! `#[tokio::test(start_paused = true)]`); time 0 is [`FakeCrazyflie::new`].
//! The physics is stepped lazily in fixed 1/240 s steps up to
//! `tokio::time::Instant::now()` whenever something looks at the drone (a
//! packet arrives, a log block is due, a test calls an accessor), so an idle
//! fake costs nothing and no task ticks for the physics.
//!
//! Not recorded in [`FakeCrazyflie::received`]: queries (platform version,
//! TOC, log control, param reads, memory, supervisor bitfield reads, link
//! echo). Everything else that is not decoded is `Received::Other`.

use std::collections::{BTreeMap, HashMap};
use std::sync::{Arc, Mutex, MutexGuard, Weak};

use async_trait::async_trait;
use crazyflie_lib::crazyflie_link::{
    self, Connection, ConnectionStatus, ConnectionTrait, Packet, RadioLinkStatistics,
};
use impedancegpt::setpoint::{HighLevel, Setpoint};
use impedancegpt::sim::{DroneStatus, SimConfig, SimDrone};
use nalgebra::Vector3;
use tokio::sync::{mpsc, watch};
use tokio::time::{Duration, Instant};

// CRTP ports (crazyflie-lib crazyflie.rs).
const PORT_CONSOLE: u8 = 0;
const PORT_PARAM: u8 = 2;
const PORT_COMMANDER: u8 = 3;
const PORT_MEMORY: u8 = 4;
const PORT_LOG: u8 = 5;
const PORT_LOCALIZATION: u8 = 6;
const PORT_SETPOINT: u8 = 7;
const PORT_HL: u8 = 8;
const PORT_SUPERVISOR: u8 = 9;
const PORT_PLATFORM: u8 = 13;
const PORT_LINK: u8 = 15;

// TOC commands (crtp_utils.rs, v2).
const TOC_GET_ITEM: u8 = 2;
const TOC_INFO: u8 = 3;

// Log control commands (log.rs).
const LOG_DELETE: u8 = 2;
const LOG_START: u8 = 3;
const LOG_STOP: u8 = 4;
const LOG_RESET: u8 = 5;
const LOG_CREATE: u8 = 6;
const LOG_APPEND: u8 = 7;

// Firmware errno values used in replies.
const ENOENT: u8 = 2;
const E2BIG: u8 = 7;
const ENOMEM: u8 = 12;
const EEXIST: u8 = 17;
const EINVAL: u8 = 22;

/// Firmware log.c limits.
const LOG_MAX_LEN: usize = 26;
const LOG_MAX_BLOCKS: usize = 16;
const LOG_MAX_OPS: usize = 128;

/// DEFAULT_EMERGENCY_STOP_WATCHDOG_TIMEOUT (1000 ms).
pub const ESTOP_WATCHDOG_S: f64 = 1.0;
/// Above this height (m), with the motors on, the drone counts as airborne.
pub const AIRBORNE_Z_M: f64 = 0.05;
/// The "Connection timeout" reason the real radio link gives on link loss.
pub const LINK_TIMEOUT_REASON: &str = "Connection timeout";
/// The reason after `close()`.
pub const LINK_CLOSED_REASON: &str = "Connection closed";

/// Log TOC: (group, name, log type: 1 u8, 2 u16, 3 u32, 4 i8, 5 i16, 6 i32, 7 f32).
const LOG_TOC: &[(&str, &str, u8)] = &[
    ("stateEstimate", "x", 7),
    ("stateEstimate", "y", 7),
    ("stateEstimate", "z", 7),
    ("stateEstimate", "vx", 7),
    ("stateEstimate", "vy", 7),
    ("stateEstimate", "vz", 7),
    ("stateEstimate", "roll", 7),
    ("stateEstimate", "pitch", 7),
    ("stateEstimate", "yaw", 7),
    ("stateEstimateZ", "x", 5),
    ("stateEstimateZ", "y", 5),
    ("stateEstimateZ", "z", 5),
    ("stateEstimateZ", "vx", 5),
    ("stateEstimateZ", "vy", 5),
    ("stateEstimateZ", "vz", 5),
    ("pm", "vbat", 7),
    ("pm", "vbatMV", 2),
    ("pm", "state", 4),
    ("pm", "batteryLevel", 1),
    ("supervisor", "info", 2),
    ("kalman", "varPX", 7),
    ("kalman", "varPY", 7),
    ("kalman", "varPZ", 7),
    ("radio", "rssi", 1),
];

const PT_U8: u8 = 0x08;
const PT_F32: u8 = 0x06;

/// Param TOC: (group, name, param type as in `ParamItemInfo::try_from`, boot value).
const PARAM_TOC: &[(&str, &str, u8, f64)] = &[
    ("stabilizer", "estimator", PT_U8, 0.0),
    ("stabilizer", "controller", PT_U8, 0.0),
    ("stabilizer", "stop", PT_U8, 0.0),
    ("kalman", "resetEstimation", PT_U8, 0.0),
    ("commander", "enHighLevel", PT_U8, 0.0),
    ("supervisor", "tmblChckEn", PT_U8, 1.0),
    ("pm", "lowVoltage", PT_F32, 3.2),
    ("pm", "criticalLowVoltage", PT_F32, 3.0),
    ("locSrv", "extPosStdDev", PT_F32, 0.01),
    ("locSrv", "extQuatStdDev", PT_F32, 4.5e-3),
];

/// Number of items in the fake's log TOC.
pub fn log_toc_len() -> usize {
    LOG_TOC.len()
}
/// Number of items in the fake's param TOC.
pub fn param_toc_len() -> usize {
    PARAM_TOC.len()
}

/// What can go wrong, and how the fake is built. All fields have defaults
/// (a healthy CF 2.1 brushed on firmware 2026.04 at the origin).
#[derive(Debug, Clone)]
pub struct FakeConfig {
    /// CRTP protocol version (12; 10 = firmware too old: the lib refuses it).
    pub protocol_version: u8,
    /// Firmware version string (platform version channel).
    pub firmware: String,
    /// Device type string (platform version channel).
    pub device_type: String,
    /// Where the drone sits at rest, on the ground (m).
    pub start_m: [f64; 3],
    /// `pm.vbat` at rest (V).
    pub battery_v: f64,
    /// Battery sag per second of motor-on time (V/s).
    pub battery_drain_v_per_s: f64,
    /// Supervisor Locked from boot (every command ignored).
    pub locked_at_boot: bool,
    /// Brushless build: can fly only after an arming request.
    pub requires_arming: bool,
    /// Arming requests are ignored; can-fly stays false.
    pub refuses_arming: bool,
    /// After this long since `new()`, every link dies (errors, "Connection
    /// timeout"); the drone keeps flying on its last command.
    pub link_drop_after_s: Option<f64>,
    /// After this long since `new()`, log data stops (all else works).
    pub telemetry_stall_after_s: Option<f64>,
    /// Every packet, both directions, is delivered this much later (order kept).
    pub packet_delay_s: f64,
    /// The packet delay starts this long after `new()` (None: from the start).
    pub packet_delay_after_s: Option<f64>,
}

impl Default for FakeConfig {
    fn default() -> Self {
        FakeConfig {
            protocol_version: 12,
            firmware: "2026.04".to_owned(),
            device_type: "Crazyflie 2.1".to_owned(),
            start_m: [0.0; 3],
            battery_v: 4.1,
            battery_drain_v_per_s: 0.0,
            locked_at_boot: false,
            requires_arming: false,
            refuses_arming: false,
            link_drop_after_s: None,
            telemetry_stall_after_s: None,
            packet_delay_s: 0.0,
            packet_delay_after_s: None,
        }
    }
}

/// A decoded uplink command, as the fake received it (units as on the wire:
/// low-level yaw in degrees, HL yaw in radians).
#[derive(Debug, Clone, PartialEq)]
pub enum Received {
    Position {
        pos_m: [f64; 3],
        yaw_deg: f64,
    },
    VelocityWorld {
        vel_mps: [f64; 3],
        yaw_rate_deg_s: f64,
    },
    SetpointStop,
    NotifySetpointStop,
    TakeOff {
        height_m: f64,
        duration_s: f64,
    },
    Land {
        height_m: f64,
        duration_s: f64,
    },
    HlStop,
    GoTo {
        pos_m: [f64; 3],
        yaw_rad: f64,
        duration_s: f64,
        relative: bool,
        linear: bool,
    },
    SetGroupMask(u8),
    /// An HL command the firmware ignored: low-level priority held (no
    /// `notify_setpoint_stop` yet), or its group mask does not match.
    HlIgnored(Box<Received>),
    EmergencyStop,
    WatchdogKeepAlive,
    Arm(bool),
    CrashRecovery,
    ParamSet {
        name: String,
        value: f64,
    },
    Other {
        port: u8,
        channel: u8,
    },
}

/// Numeric wire types shared by log and param values.
#[derive(Debug, Clone, Copy)]
enum Num {
    U8,
    U16,
    U32,
    I8,
    I16,
    I32,
    F32,
}

impl Num {
    fn from_log(t: u8) -> Option<Num> {
        Some(match t {
            1 => Num::U8,
            2 => Num::U16,
            3 => Num::U32,
            4 => Num::I8,
            5 => Num::I16,
            6 => Num::I32,
            7 => Num::F32,
            _ => return None,
        })
    }
    fn from_param(t: u8) -> Option<Num> {
        Some(match t & 0x0f {
            0x08 => Num::U8,
            0x09 => Num::U16,
            0x0A => Num::U32,
            0x00 => Num::I8,
            0x01 => Num::I16,
            0x02 => Num::I32,
            0x06 => Num::F32,
            _ => return None,
        })
    }
    fn len(self) -> usize {
        match self {
            Num::U8 | Num::I8 => 1,
            Num::U16 | Num::I16 => 2,
            Num::U32 | Num::I32 | Num::F32 => 4,
        }
    }
    /// Little-endian bytes; integers are rounded and saturated.
    fn encode(self, v: f64) -> Vec<u8> {
        let r = if v.is_finite() { v.round() } else { 0.0 };
        match self {
            Num::U8 => vec![r as u8],
            Num::U16 => (r as u16).to_le_bytes().to_vec(),
            Num::U32 => (r as u32).to_le_bytes().to_vec(),
            Num::I8 => vec![(r as i8) as u8],
            Num::I16 => (r as i16).to_le_bytes().to_vec(),
            Num::I32 => (r as i32).to_le_bytes().to_vec(),
            Num::F32 => (v as f32).to_le_bytes().to_vec(),
        }
    }
    fn decode(self, b: &[u8]) -> Option<f64> {
        if b.len() < self.len() {
            return None;
        }
        Some(match self {
            Num::U8 => f64::from(b[0]),
            Num::U16 => f64::from(u16::from_le_bytes([b[0], b[1]])),
            Num::U32 => f64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            Num::I8 => f64::from(b[0] as i8),
            Num::I16 => f64::from(i16::from_le_bytes([b[0], b[1]])),
            Num::I32 => f64::from(i32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            Num::F32 => f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
        })
    }
}

/// CRC-32 (IEEE, reflected), as the firmware uses for its TOCs.
fn crc32(data: &[u8]) -> u32 {
    let mut c = 0xFFFF_FFFFu32;
    for &b in data {
        c ^= u32::from(b);
        for _ in 0..8 {
            let mask = (c & 1).wrapping_neg();
            c = (c >> 1) ^ (0xEDB8_8320 & mask);
        }
    }
    !c
}

/// A TOC as (type, group, name) items.
fn toc_items(port: u8) -> Vec<(u8, &'static str, &'static str)> {
    if port == PORT_LOG {
        LOG_TOC.iter().map(|&(g, n, t)| (t, g, n)).collect()
    } else {
        PARAM_TOC.iter().map(|&(g, n, t, _)| (t, g, n)).collect()
    }
}

fn toc_item_bytes(t: u8, group: &str, name: &str) -> Vec<u8> {
    let mut v = vec![t];
    v.extend_from_slice(group.as_bytes());
    v.push(0);
    v.extend_from_slice(name.as_bytes());
    v.push(0);
    v
}

fn f32_at(data: &[u8], at: usize) -> f64 {
    f64::from(f32::from_le_bytes([
        data[at],
        data[at + 1],
        data[at + 2],
        data[at + 3],
    ]))
}

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

fn arr(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// A log block as the firmware keeps it.
#[derive(Debug)]
struct Block {
    /// Indices into LOG_TOC, in add order.
    vars: Vec<usize>,
    bytes: usize,
    /// The connection that started it (data goes there).
    link: u64,
    /// Bumped on every start/stop so stale data tasks end.
    gen: u64,
    running: bool,
}

/// Downlink queue of one connection: (delivery time, packet).
type DownTx = mpsc::UnboundedSender<(Instant, Packet)>;

struct Inner {
    me: Weak<Mutex<Inner>>,
    cfg: FakeConfig,
    t0: Instant,
    drop_at: Option<Instant>,
    delay: Duration,
    delay_from: Instant,
    sim: SimDrone,
    dt_s: f64,
    /// Index of the next physics step (taken at next_step · dt).
    next_step: u64,
    received: Vec<(f64, Received)>,
    toc_requests: [usize; 16],
    /// Raw little-endian value per PARAM_TOC item.
    params: Vec<Vec<u8>>,
    blocks: BTreeMap<u8, Block>,
    block_gen: u64,
    links: HashMap<u64, DownTx>,
    next_link: u64,
    /// Supervisor lock set by the fake (e-stop, its watchdog, boot, stabilizer.stop).
    lock_reason: Option<String>,
    armed: bool,
    estop_wdt_deadline_s: Option<f64>,
    /// A low-level setpoint holds priority over the HL commander.
    ll_priority: bool,
    /// Since `notify_setpoint_stop` (with the HL stopped): the HL outputs motors-off.
    hl_null_since_s: Option<f64>,
    /// The motors were cut during the current null phase.
    hl_null_cut: bool,
    open_gap: Option<usize>,
    gaps: Vec<(f64, Option<f64>)>,
    hl_running: bool,
    hl_end_s: Option<f64>,
    group_mask: u8,
    motors_on_s: f64,
    kalman_reset_s: f64,
    sim_errors: usize,
}

impl Inner {
    fn new(me: Weak<Mutex<Inner>>, cfg: FakeConfig) -> Self {
        let t0 = Instant::now();
        let sim = SimDrone::new(v3(cfg.start_m), &SimConfig::default());
        let dt_s = sim.dt_s();
        let drop_at = cfg
            .link_drop_after_s
            .map(|s| t0 + Duration::from_secs_f64(s.max(0.0)));
        let delay = Duration::from_secs_f64(cfg.packet_delay_s.max(0.0));
        let delay_from =
            t0 + Duration::from_secs_f64(cfg.packet_delay_after_s.unwrap_or(0.0).max(0.0));
        let params = PARAM_TOC
            .iter()
            .map(|&(_, _, t, v)| Num::from_param(t).expect("param type").encode(v))
            .collect();
        Inner {
            me,
            t0,
            drop_at,
            delay,
            delay_from,
            sim,
            dt_s,
            next_step: 0,
            received: Vec::new(),
            toc_requests: [0; 16],
            params,
            blocks: BTreeMap::new(),
            block_gen: 0,
            links: HashMap::new(),
            next_link: 0,
            lock_reason: cfg.locked_at_boot.then(|| "locked at boot".to_owned()),
            armed: !cfg.requires_arming && !cfg.refuses_arming,
            estop_wdt_deadline_s: None,
            ll_priority: false,
            hl_null_since_s: None,
            hl_null_cut: false,
            open_gap: None,
            gaps: Vec::new(),
            hl_running: false,
            hl_end_s: None,
            group_mask: 0,
            motors_on_s: 0.0,
            kalman_reset_s: -100.0,
            sim_errors: 0,
            cfg,
        }
    }

    fn secs(&self, t: Instant) -> f64 {
        t.saturating_duration_since(self.t0).as_secs_f64()
    }

    fn link_dead(&self, now: Instant) -> bool {
        self.drop_at.is_some_and(|d| now >= d)
    }

    fn record(&mut self, now_s: f64, r: Received) {
        self.received.push((now_s, r));
    }

    /// Step the physics (and the fake's own timed events) up to `now_s`.
    fn advance(&mut self, now_s: f64) {
        loop {
            let t = self.next_step as f64 * self.dt_s;
            if t > now_s + 1e-9 {
                break;
            }
            self.pre_step(t);
            if self.sim.step(t).is_err() {
                self.sim_errors += 1;
            }
            if self.sim.status() == DroneStatus::Flying {
                self.motors_on_s += self.dt_s;
            }
            self.next_step += 1;
        }
    }

    fn advance_to_now(&mut self) {
        let now_s = self.secs(Instant::now());
        self.advance(now_s);
    }

    /// Timed firmware events, checked before the physics step at `t`.
    fn pre_step(&mut self, t: f64) {
        if let Some(deadline) = self.estop_wdt_deadline_s {
            if t >= deadline {
                self.lock("emergency-stop watchdog", t);
            }
        }
        if let Some(since) = self.hl_null_since_s {
            if !self.hl_null_cut && t > since + self.dt_s + 1e-9 {
                self.hl_null_cut = true;
                if self.sim.status() == DroneStatus::Flying {
                    let airborne = self.airborne();
                    let _ = self.sim.send_setpoint(Setpoint::Stop, t);
                    if airborne {
                        self.gaps.push((since, None));
                        self.open_gap = Some(self.gaps.len() - 1);
                    }
                }
            }
        }
    }

    /// Supervisor Locked for good: motors off now.
    fn lock(&mut self, reason: &str, t: f64) {
        if self.lock_reason.is_none() {
            self.lock_reason = Some(reason.to_owned());
        }
        let _ = self.sim.send_setpoint(Setpoint::Stop, t);
        self.hl_running = false;
        self.estop_wdt_deadline_s = None;
    }

    fn status(&self) -> DroneStatus {
        if self.lock_reason.is_some() {
            DroneStatus::Locked
        } else {
            self.sim.status()
        }
    }

    fn lock_reason(&self) -> Option<String> {
        self.lock_reason.clone().or_else(|| {
            (self.sim.status() == DroneStatus::Locked).then(|| "setpoint watchdog".to_owned())
        })
    }

    /// Commands move the drone (not locked or crashed, armed).
    fn accepts(&self) -> bool {
        self.lock_reason.is_none()
            && matches!(self.sim.status(), DroneStatus::Idle | DroneStatus::Flying)
            && self.armed
    }

    fn motors_on(&self) -> bool {
        self.lock_reason.is_none() && self.sim.status() == DroneStatus::Flying
    }

    fn airborne(&self) -> bool {
        self.motors_on() && self.sim.state().pos_m.z > AIRBORNE_Z_M
    }

    fn vbat(&self) -> f64 {
        self.cfg.battery_v - self.cfg.battery_drain_v_per_s * self.motors_on_s
    }

    fn kalman_var(&self, now_s: f64) -> f64 {
        let age = (now_s - self.kalman_reset_s).max(0.0);
        1e-6 + (1.0 - 1e-6) * 10f64.powf(-5.0 * age)
    }

    fn param_index(&self, name: &str) -> Option<usize> {
        PARAM_TOC
            .iter()
            .position(|&(g, n, _, _)| format!("{g}.{n}") == name)
    }

    fn param_value(&self, i: usize) -> f64 {
        Num::from_param(PARAM_TOC[i].2)
            .and_then(|n| n.decode(&self.params[i]))
            .unwrap_or(f64::NAN)
    }

    fn param_by_name(&self, name: &str) -> Option<f64> {
        self.param_index(name).map(|i| self.param_value(i))
    }

    fn bitfield(&self, now_s: f64) -> u16 {
        let st = self.status();
        let locked = st == DroneStatus::Locked;
        let crashed = st == DroneStatus::Crashed;
        let tumbled = self.sim.state().cos_tilt() < 0.5;
        let ok = !locked && !crashed && !tumbled;
        let can_be_armed = ok && !self.cfg.refuses_arming;
        let armed = ok && self.armed;
        let auto_armed = ok && !self.cfg.requires_arming && !self.cfg.refuses_arming;
        let can_fly = armed;
        let flying = ok && self.sim.status() == DroneStatus::Flying;
        let hl_active = flying && self.hl_running && !self.ll_priority;
        let hl_finished = !hl_active || self.hl_end_s.is_none_or(|e| now_s >= e);
        let hl_disabled = self.ll_priority;
        let bits = [
            can_be_armed,
            armed,
            auto_armed,
            can_fly,
            flying,
            tumbled,
            locked,
            crashed,
            hl_active,
            hl_finished,
            hl_disabled,
        ];
        bits.iter()
            .enumerate()
            .fold(0u16, |acc, (i, &b)| acc | (u16::from(b) << i))
    }

    /// The value of LOG_TOC item `i` now.
    fn log_value(&self, i: usize, now_s: f64) -> f64 {
        let s = self.sim.state();
        let rpy = s.rpy_rad();
        let (g, n, _) = LOG_TOC[i];
        match (g, n) {
            ("stateEstimate", "x") => s.pos_m.x,
            ("stateEstimate", "y") => s.pos_m.y,
            ("stateEstimate", "z") => s.pos_m.z,
            ("stateEstimate", "vx") => s.vel_mps.x,
            ("stateEstimate", "vy") => s.vel_mps.y,
            ("stateEstimate", "vz") => s.vel_mps.z,
            ("stateEstimate", "roll") => rpy.x.to_degrees(),
            // Legacy-inverted pitch, as the firmware logs it.
            ("stateEstimate", "pitch") => -rpy.y.to_degrees(),
            ("stateEstimate", "yaw") => rpy.z.to_degrees(),
            ("stateEstimateZ", "x") => s.pos_m.x * 1000.0,
            ("stateEstimateZ", "y") => s.pos_m.y * 1000.0,
            ("stateEstimateZ", "z") => s.pos_m.z * 1000.0,
            ("stateEstimateZ", "vx") => s.vel_mps.x * 1000.0,
            ("stateEstimateZ", "vy") => s.vel_mps.y * 1000.0,
            ("stateEstimateZ", "vz") => s.vel_mps.z * 1000.0,
            ("pm", "vbat") => self.vbat(),
            ("pm", "vbatMV") => self.vbat() * 1000.0,
            ("pm", "state") => {
                let low = self.param_by_name("pm.lowVoltage").unwrap_or(3.2);
                if self.vbat() < low {
                    3.0
                } else {
                    0.0
                }
            }
            ("pm", "batteryLevel") => ((self.vbat() - 3.0) / 1.2 * 100.0).clamp(0.0, 100.0),
            ("supervisor", "info") => f64::from(self.bitfield(now_s)),
            ("kalman", _) => self.kalman_var(now_s),
            ("radio", "rssi") => 40.0,
            _ => 0.0,
        }
    }

    /// Queue a packet to connection `link`, delivered after the packet delay.
    fn send_down(&mut self, link: u64, pk: Packet, now: Instant) {
        if self.link_dead(now) {
            return;
        }
        let due = now
            + if now >= self.delay_from {
                self.delay
            } else {
                Duration::ZERO
            };
        let gone = match self.links.get(&link) {
            Some(tx) => tx.send((due, pk)).is_err(),
            None => false,
        };
        if gone {
            self.links.remove(&link);
        }
    }

    /// One uplink packet from connection `link`, arriving now.
    fn handle_uplink(&mut self, link: u64, pk: Packet) {
        let now = Instant::now();
        if self.link_dead(now) {
            return;
        }
        let now_s = self.secs(now);
        self.advance(now_s);
        let (port, ch) = (pk.get_port(), pk.get_channel());
        let data = pk.get_data().clone();
        let replies = match (port, ch) {
            (PORT_PLATFORM, 1) => self.on_platform_version(&data),
            (PORT_LOG, 0) | (PORT_PARAM, 0) => self.on_toc(port, &data),
            (PORT_LOG, 1) => self.on_log_control(link, &data),
            (PORT_PARAM, 1) => self.on_param_read(&data),
            (PORT_PARAM, 2) => self.on_param_write(&data, now_s),
            (PORT_PARAM, 3) => Vec::new(),
            (PORT_MEMORY, 0) => match data.first() {
                Some(1) => vec![Packet::new(PORT_MEMORY, 0, vec![1, 0])],
                _ => Vec::new(),
            },
            (PORT_MEMORY, _) => Vec::new(),
            (PORT_SUPERVISOR, 0) => match data.first() {
                Some(0x0C) => {
                    let b = self.bitfield(now_s).to_le_bytes();
                    vec![Packet::new(PORT_SUPERVISOR, 0, vec![0x8C, b[0], b[1]])]
                }
                _ => Vec::new(),
            },
            (PORT_SUPERVISOR, 1) => {
                self.on_supervisor_command(&data, now_s);
                Vec::new()
            }
            (PORT_SETPOINT, 0) => {
                self.on_setpoint(&data, now_s);
                Vec::new()
            }
            (PORT_SETPOINT, 1) => {
                self.on_setpoint_meta(&data, now_s);
                Vec::new()
            }
            (PORT_HL, 0) => {
                self.on_high_level(&data, now_s);
                Vec::new()
            }
            (PORT_LINK, 0) => vec![Packet::new(PORT_LINK, 0, data.clone())],
            (PORT_LINK, _) => Vec::new(),
            (PORT_CONSOLE, _) => Vec::new(),
            // Legacy commander (3), localization (6), anything else.
            _ => {
                self.record(now_s, Received::Other { port, channel: ch });
                Vec::new()
            }
        };
        for r in replies {
            self.send_down(link, r, now);
        }
    }

    fn on_platform_version(&mut self, data: &[u8]) -> Vec<Packet> {
        let Some(&cmd) = data.first() else {
            return Vec::new();
        };
        let mut reply = vec![cmd];
        match cmd {
            0 => reply.push(self.cfg.protocol_version),
            1 => reply.extend_from_slice(self.cfg.firmware.as_bytes()),
            2 => reply.extend_from_slice(self.cfg.device_type.as_bytes()),
            _ => return Vec::new(),
        }
        reply.truncate(30);
        vec![Packet::new(PORT_PLATFORM, 1, reply)]
    }

    fn on_toc(&mut self, port: u8, data: &[u8]) -> Vec<Packet> {
        let items = toc_items(port);
        match data.first() {
            Some(&TOC_INFO) => {
                let all: Vec<u8> = items
                    .iter()
                    .flat_map(|&(t, g, n)| toc_item_bytes(t, g, n))
                    .collect();
                let n = (items.len() as u16).to_le_bytes();
                let mut reply = vec![TOC_INFO, n[0], n[1]];
                reply.extend_from_slice(&crc32(&all).to_le_bytes());
                if port == PORT_LOG {
                    reply.extend_from_slice(&[LOG_MAX_BLOCKS as u8, LOG_MAX_OPS as u8]);
                }
                vec![Packet::new(port, 0, reply)]
            }
            Some(&TOC_GET_ITEM) if data.len() >= 3 => {
                self.toc_requests[usize::from(port)] += 1;
                let id = u16::from_le_bytes([data[1], data[2]]);
                let Some(&(t, g, n)) = items.get(usize::from(id)) else {
                    return Vec::new();
                };
                let mut reply = vec![TOC_GET_ITEM, data[1], data[2]];
                reply.extend_from_slice(&toc_item_bytes(t, g, n));
                vec![Packet::new(port, 0, reply)]
            }
            _ => Vec::new(),
        }
    }

    fn on_log_control(&mut self, link: u64, data: &[u8]) -> Vec<Packet> {
        let Some(&cmd) = data.first() else {
            return Vec::new();
        };
        let reply = |id: u8, err: u8| vec![Packet::new(PORT_LOG, 1, vec![cmd, id, err])];
        if cmd == LOG_RESET {
            // Data tasks of the old blocks see them gone and end.
            self.blocks.clear();
            return reply(0, 0);
        }
        let Some(&id) = data.get(1) else {
            return Vec::new();
        };
        match cmd {
            LOG_CREATE => {
                if self.blocks.contains_key(&id) {
                    return reply(id, EEXIST);
                }
                if self.blocks.len() >= LOG_MAX_BLOCKS {
                    return reply(id, ENOMEM);
                }
                self.blocks.insert(
                    id,
                    Block {
                        vars: Vec::new(),
                        bytes: 0,
                        link,
                        gen: 0,
                        running: false,
                    },
                );
                reply(id, 0)
            }
            LOG_APPEND => {
                if data.len() < 5 {
                    return reply(id, EINVAL);
                }
                let var = usize::from(u16::from_le_bytes([data[3], data[4]]));
                let total_ops: usize = self.blocks.values().map(|b| b.vars.len()).sum();
                let Some(block) = self.blocks.get_mut(&id) else {
                    return reply(id, ENOENT);
                };
                let Some(&(_, _, t)) = LOG_TOC.get(var) else {
                    return reply(id, ENOENT);
                };
                let len = Num::from_log(t).map_or(0, Num::len);
                if block.bytes + len > LOG_MAX_LEN {
                    return reply(id, E2BIG);
                }
                if total_ops >= LOG_MAX_OPS {
                    return reply(id, ENOMEM);
                }
                block.vars.push(var);
                block.bytes += len;
                reply(id, 0)
            }
            LOG_START => {
                let Some(&period) = data.get(2) else {
                    return reply(id, EINVAL);
                };
                if period == 0 {
                    return reply(id, EINVAL);
                }
                self.block_gen += 1;
                let gen = self.block_gen;
                let Some(block) = self.blocks.get_mut(&id) else {
                    return reply(id, ENOENT);
                };
                block.gen = gen;
                block.running = true;
                block.link = link;
                self.spawn_log_task(id, gen, u64::from(period) * 10);
                reply(id, 0)
            }
            LOG_STOP => {
                self.block_gen += 1;
                let gen = self.block_gen;
                match self.blocks.get_mut(&id) {
                    Some(b) => {
                        b.running = false;
                        b.gen = gen;
                        reply(id, 0)
                    }
                    None => reply(id, ENOENT),
                }
            }
            LOG_DELETE => match self.blocks.remove(&id) {
                Some(_) => reply(id, 0),
                None => reply(id, ENOENT),
            },
            _ => Vec::new(),
        }
    }

    fn spawn_log_task(&self, id: u8, gen: u64, period_ms: u64) {
        let weak = self.me.clone();
        let period = Duration::from_millis(period_ms);
        tokio::spawn(async move {
            let mut next = Instant::now() + period;
            loop {
                tokio::time::sleep_until(next).await;
                let Some(arc) = weak.upgrade() else { return };
                let keep = {
                    let mut g = arc.lock().unwrap_or_else(|e| e.into_inner());
                    g.log_tick(id, gen)
                };
                if !keep {
                    return;
                }
                next += period;
            }
        });
    }

    /// A started block is due: send its data. False ends the block's task.
    fn log_tick(&mut self, id: u8, gen: u64) -> bool {
        let now = Instant::now();
        let link = match self.blocks.get(&id) {
            Some(b) if b.gen == gen && b.running => b.link,
            _ => return false,
        };
        if self.link_dead(now) || !self.links.contains_key(&link) {
            return false;
        }
        let now_s = self.secs(now);
        if self.cfg.telemetry_stall_after_s.is_some_and(|s| now_s >= s) {
            return false;
        }
        self.advance(now_s);
        let ts = (((now_s * 1000.0).round() as u64) & 0xFF_FFFF) as u32;
        let ts = ts.to_le_bytes();
        let mut data = vec![id, ts[0], ts[1], ts[2]];
        let vars = self.blocks[&id].vars.clone();
        for var in vars {
            let t = Num::from_log(LOG_TOC[var].2).expect("log type");
            data.extend_from_slice(&t.encode(self.log_value(var, now_s)));
        }
        self.send_down(link, Packet::new(PORT_LOG, 2, data), now);
        true
    }

    fn on_param_read(&mut self, data: &[u8]) -> Vec<Packet> {
        if data.len() < 2 {
            return Vec::new();
        }
        let id = usize::from(u16::from_le_bytes([data[0], data[1]]));
        let mut reply = vec![data[0], data[1]];
        match self.params.get(id) {
            Some(v) => {
                reply.push(0);
                reply.extend_from_slice(v);
            }
            None => reply.push(ENOENT),
        }
        vec![Packet::new(PORT_PARAM, 1, reply)]
    }

    fn on_param_write(&mut self, data: &[u8], now_s: f64) -> Vec<Packet> {
        if data.len() < 2 {
            return Vec::new();
        }
        let id = usize::from(u16::from_le_bytes([data[0], data[1]]));
        let err = |e: u8| vec![Packet::new(PORT_PARAM, 2, vec![data[0], data[1], e])];
        let Some(&(g, n, t, _)) = PARAM_TOC.get(id) else {
            return err(ENOENT);
        };
        let num = Num::from_param(t).expect("param type");
        let bytes = &data[2..];
        if bytes.len() != num.len() {
            return err(EINVAL);
        }
        self.params[id] = bytes.to_vec();
        let value = num.decode(bytes).unwrap_or(f64::NAN);
        let name = format!("{g}.{n}");
        match name.as_str() {
            "kalman.resetEstimation" if value != 0.0 => self.kalman_reset_s = now_s,
            "stabilizer.stop" if value != 0.0 => self.lock("stabilizer.stop", now_s),
            _ => {}
        }
        self.record(now_s, Received::ParamSet { name, value });
        vec![Packet::new(PORT_PARAM, 2, data.to_vec())]
    }

    fn on_supervisor_command(&mut self, data: &[u8], now_s: f64) {
        match data.first() {
            Some(1) => {
                let arm = data.get(1).is_some_and(|&b| b != 0);
                self.record(now_s, Received::Arm(arm));
                if self.cfg.refuses_arming || self.lock_reason.is_some() {
                    return;
                }
                if self.cfg.requires_arming {
                    if !arm && self.sim.status() == DroneStatus::Flying {
                        let _ = self.sim.send_setpoint(Setpoint::Stop, now_s);
                    }
                    self.armed = arm;
                }
            }
            Some(2) => {
                self.record(now_s, Received::CrashRecovery);
                if self.lock_reason.is_none()
                    && self.sim.status() == DroneStatus::Crashed
                    && self.sim.state().cos_tilt() >= 0.5
                {
                    let p = self.sim.state().pos_m;
                    self.sim.reset(Vector3::new(p.x, p.y, p.z.max(0.0)));
                    self.hl_running = false;
                }
            }
            Some(3) => {
                self.record(now_s, Received::EmergencyStop);
                self.lock("emergency stop", now_s);
            }
            Some(4) => {
                self.record(now_s, Received::WatchdogKeepAlive);
                if self.lock_reason.is_none() {
                    self.estop_wdt_deadline_s = Some(now_s + ESTOP_WATCHDOG_S);
                }
            }
            _ => self.record(
                now_s,
                Received::Other {
                    port: PORT_SUPERVISOR,
                    channel: 1,
                },
            ),
        }
    }

    /// A low-level setpoint takes priority and stops the HL planner.
    fn take_priority(&mut self, now_s: f64) {
        self.ll_priority = true;
        self.hl_running = false;
        self.end_null(now_s);
    }

    /// The HL null (motors-off) phase ends: close the open gap, if any.
    fn end_null(&mut self, now_s: f64) {
        if let Some(i) = self.open_gap.take() {
            self.gaps[i].1 = Some(now_s);
        }
        self.hl_null_since_s = None;
        self.hl_null_cut = false;
    }

    fn on_setpoint(&mut self, data: &[u8], now_s: f64) {
        let other = Received::Other {
            port: PORT_SETPOINT,
            channel: 0,
        };
        let (r, sp) = match data.first() {
            Some(7) if data.len() >= 17 => {
                let pos = [f32_at(data, 1), f32_at(data, 5), f32_at(data, 9)];
                let yaw_deg = f32_at(data, 13);
                (
                    Received::Position {
                        pos_m: pos,
                        yaw_deg,
                    },
                    Setpoint::Position {
                        pos_m: v3(pos),
                        yaw_rad: yaw_deg.to_radians(),
                    },
                )
            }
            Some(8) if data.len() >= 17 => {
                let vel = [f32_at(data, 1), f32_at(data, 5), f32_at(data, 9)];
                let yaw_rate_deg_s = f32_at(data, 13);
                (
                    Received::VelocityWorld {
                        vel_mps: vel,
                        yaw_rate_deg_s,
                    },
                    Setpoint::VelocityWorld {
                        vel_mps: v3(vel),
                        yaw_rate_radps: yaw_rate_deg_s.to_radians(),
                    },
                )
            }
            Some(0) => (Received::SetpointStop, Setpoint::Stop),
            _ => {
                self.record(now_s, other);
                return;
            }
        };
        self.record(now_s, r);
        if !self.accepts() {
            return;
        }
        self.take_priority(now_s);
        if self.sim.send_setpoint(sp, now_s).is_err() {
            self.sim_errors += 1;
        }
    }

    fn on_setpoint_meta(&mut self, data: &[u8], now_s: f64) {
        match data.first() {
            Some(0) => {
                self.record(now_s, Received::NotifySetpointStop);
                if self.ll_priority {
                    self.ll_priority = false;
                    self.hl_null_since_s = Some(now_s);
                    self.hl_null_cut = false;
                }
            }
            _ => self.record(
                now_s,
                Received::Other {
                    port: PORT_SETPOINT,
                    channel: 1,
                },
            ),
        }
    }

    fn on_high_level(&mut self, data: &[u8], now_s: f64) {
        let other = Received::Other {
            port: PORT_HL,
            channel: 0,
        };
        let (group, r) = match data.first() {
            Some(0) if data.len() >= 2 => {
                self.group_mask = data[1];
                self.record(now_s, Received::SetGroupMask(data[1]));
                return;
            }
            Some(3) if data.len() >= 2 => (data[1], Received::HlStop),
            Some(&c @ (7 | 8)) if data.len() >= 15 => {
                let height_m = f32_at(data, 2);
                let duration_s = f32_at(data, 11);
                let r = if c == 7 {
                    Received::TakeOff {
                        height_m,
                        duration_s,
                    }
                } else {
                    Received::Land {
                        height_m,
                        duration_s,
                    }
                };
                (data[1], r)
            }
            Some(12) if data.len() >= 24 => (
                data[1],
                Received::GoTo {
                    pos_m: [f32_at(data, 4), f32_at(data, 8), f32_at(data, 12)],
                    yaw_rad: f32_at(data, 16),
                    duration_s: f32_at(data, 20),
                    relative: data[2] != 0,
                    linear: data[3] != 0,
                },
            ),
            _ => {
                self.record(now_s, other);
                return;
            }
        };
        let in_group = group == 0 || (group & self.group_mask) != 0;
        if self.ll_priority || !in_group {
            self.record(now_s, Received::HlIgnored(Box::new(r)));
            return;
        }
        self.record(now_s, r.clone());
        if !self.accepts() {
            return;
        }
        let was_cut = self.hl_null_cut;
        self.end_null(now_s);
        let state = *self.sim.state();
        let (cmd, duration_s) = match r {
            Received::HlStop => (HighLevel::Stop, 0.0),
            Received::TakeOff {
                height_m,
                duration_s,
            } => (
                HighLevel::Takeoff {
                    height_m,
                    duration_s,
                },
                duration_s,
            ),
            Received::Land {
                height_m,
                duration_s,
            } => (
                HighLevel::Land {
                    height_m,
                    duration_s,
                },
                duration_s,
            ),
            Received::GoTo {
                pos_m,
                yaw_rad,
                duration_s,
                relative,
                ..
            } => {
                let (pos_m, yaw_rad) = if relative {
                    (state.pos_m + v3(pos_m), state.rpy_rad().z + yaw_rad)
                } else {
                    (v3(pos_m), yaw_rad)
                };
                (
                    HighLevel::GoTo {
                        pos_m,
                        yaw_rad,
                        duration_s,
                    },
                    duration_s,
                )
            }
            _ => return,
        };
        // Back from a motors-off gap in the air: the HL takes over again from
        // where the drone is (the sim's go_to/land need motors on).
        if was_cut
            && cmd != HighLevel::Stop
            && self.sim.status() == DroneStatus::Idle
            && state.pos_m.z > AIRBORNE_Z_M
        {
            let _ = self.sim.send_setpoint(
                Setpoint::Position {
                    pos_m: state.pos_m,
                    yaw_rad: state.rpy_rad().z,
                },
                now_s,
            );
        }
        match self.sim.send_high_level(cmd, now_s) {
            Ok(()) if cmd == HighLevel::Stop => {
                self.hl_running = false;
                self.hl_end_s = None;
            }
            Ok(()) => {
                self.hl_running = self.sim.status() == DroneStatus::Flying;
                self.hl_end_s = Some(now_s + duration_s);
            }
            Err(_) => self.sim_errors += 1,
        }
    }
}

/// The fake drone. Cheap to clone (shared state). See the module docs.
#[derive(Clone)]
pub struct FakeCrazyflie {
    inner: Arc<Mutex<Inner>>,
}

impl FakeCrazyflie {
    /// A fake drone at rest on the ground at `cfg.start_m`, time 0 now.
    /// Must be called inside a tokio runtime (it reads tokio's clock; each
    /// connection spawns a task).
    pub fn new(cfg: FakeConfig) -> Self {
        FakeCrazyflie {
            inner: Arc::new_cyclic(|me| Mutex::new(Inner::new(me.clone(), cfg))),
        }
    }

    fn lock(&self) -> MutexGuard<'_, Inner> {
        self.inner.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Locked and stepped up to now.
    fn now(&self) -> MutexGuard<'_, Inner> {
        let mut g = self.lock();
        g.advance_to_now();
        g
    }

    /// A fresh link to the drone (the lib uses a connection once). Replies
    /// go back on the link that asked; log data on the link that started the
    /// block. After `link_drop_after_s` every link is dead.
    pub fn connection(&self) -> Connection {
        let (up_tx, mut up_rx) = mpsc::unbounded_channel::<(Instant, Packet)>();
        let (down_tx, down_rx) = mpsc::unbounded_channel();
        let (id, drop_at, delay, delay_from) = {
            let mut g = self.lock();
            let id = g.next_link;
            g.next_link += 1;
            g.links.insert(id, down_tx);
            (id, g.drop_at, g.delay, g.delay_from)
        };
        let weak = Arc::downgrade(&self.inner);
        tokio::spawn(async move {
            while let Some((due, pk)) = up_rx.recv().await {
                if due > Instant::now() {
                    tokio::time::sleep_until(due).await;
                }
                let Some(arc) = weak.upgrade() else { return };
                let mut g = arc.lock().unwrap_or_else(|e| e.into_inner());
                g.handle_uplink(id, pk);
            }
        });
        let (closed, _) = watch::channel(None);
        Connection::new(Box::new(FakeLink {
            inner: self.inner.clone(),
            id,
            drop_at,
            delay,
            delay_from,
            up_tx,
            down: tokio::sync::Mutex::new(Down {
                pending: None,
                rx: down_rx,
            }),
            closed,
        }))
    }

    /// Every decoded uplink command, with the fake time (s since `new`) it arrived.
    pub fn received(&self) -> Vec<(f64, Received)> {
        self.lock().received.clone()
    }

    /// Seconds since `new()` (tokio time).
    pub fn time_s(&self) -> f64 {
        let g = self.lock();
        g.secs(Instant::now())
    }

    pub fn pos_m(&self) -> [f64; 3] {
        arr(&self.now().sim.state().pos_m)
    }

    pub fn vel_mps(&self) -> [f64; 3] {
        arr(&self.now().sim.state().vel_mps)
    }

    /// The sim's status, or Locked once the supervisor locked (e-stop, its
    /// watchdog, locked at boot, `stabilizer.stop`).
    pub fn status(&self) -> DroneStatus {
        self.now().status()
    }

    pub fn locked(&self) -> bool {
        self.status() == DroneStatus::Locked
    }

    /// Why it is locked: "emergency stop", "emergency-stop watchdog",
    /// "setpoint watchdog", "locked at boot", "stabilizer.stop".
    pub fn lock_reason(&self) -> Option<String> {
        self.now().lock_reason()
    }

    /// Motors-off gaps in the air between `notify_setpoint_stop` and the next
    /// command (s); a gap still open counts up to now.
    pub fn motors_off_gaps_s(&self) -> Vec<f64> {
        let g = self.now();
        let now_s = g.secs(Instant::now());
        g.gaps
            .iter()
            .map(|&(a, b)| b.unwrap_or(now_s) - a)
            .collect()
    }

    /// TOC item requests on the log and param ports together.
    pub fn toc_item_requests(&self) -> usize {
        let g = self.lock();
        g.toc_requests[usize::from(PORT_LOG)] + g.toc_requests[usize::from(PORT_PARAM)]
    }

    /// TOC item requests on one port (5 log, 2 param).
    pub fn toc_item_requests_on(&self, port: u8) -> usize {
        self.lock().toc_requests[usize::from(port & 0x0f)]
    }

    /// z > 0.05 m with the motors on.
    pub fn airborne(&self) -> bool {
        self.now().airborne()
    }

    pub fn motors_on(&self) -> bool {
        self.now().motors_on()
    }

    /// The supervisor bitfield the drone would report now.
    pub fn supervisor_info(&self) -> u16 {
        let g = self.now();
        let now_s = g.secs(Instant::now());
        g.bitfield(now_s)
    }

    /// The fake's current value of a param ("group.name").
    pub fn param(&self, name: &str) -> Option<f64> {
        self.lock().param_by_name(name)
    }

    /// `pm.vbat` now (V).
    pub fn battery_v(&self) -> f64 {
        self.now().vbat()
    }

    /// Log blocks the drone holds (created, started or not).
    pub fn log_blocks(&self) -> usize {
        self.lock().blocks.len()
    }

    /// Commands the sim refused (non-finite numbers, bad durations) and steps that diverged.
    pub fn sim_errors(&self) -> usize {
        self.lock().sim_errors
    }
}

struct Down {
    /// A packet taken from the queue but not yet due (kept across the lib's
    /// cancelled `recv_packet` calls: it wraps them in a 200 ms timeout).
    pending: Option<(Instant, Packet)>,
    rx: mpsc::UnboundedReceiver<(Instant, Packet)>,
}

struct FakeLink {
    inner: Arc<Mutex<Inner>>,
    id: u64,
    drop_at: Option<Instant>,
    delay: Duration,
    delay_from: Instant,
    up_tx: mpsc::UnboundedSender<(Instant, Packet)>,
    down: tokio::sync::Mutex<Down>,
    closed: watch::Sender<Option<String>>,
}

impl FakeLink {
    fn ended_now(&self) -> Option<String> {
        if let Some(r) = self.closed.borrow().clone() {
            return Some(r);
        }
        self.drop_at
            .is_some_and(|d| Instant::now() >= d)
            .then(|| LINK_TIMEOUT_REASON.to_owned())
    }

    /// Resolves when the link is closed or dies, with the reason.
    async fn ended(&self) -> String {
        let mut rx = self.closed.subscribe();
        loop {
            if let Some(r) = rx.borrow_and_update().clone() {
                return r;
            }
            let drop_at = self.drop_at;
            let dead = async move {
                match drop_at {
                    Some(t) => tokio::time::sleep_until(t).await,
                    None => std::future::pending::<()>().await,
                }
            };
            let changed = tokio::select! {
                biased;
                r = rx.changed() => r.is_ok(),
                _ = dead => return LINK_TIMEOUT_REASON.to_owned(),
            };
            if !changed {
                // The sender lives in self: cannot happen; never spin.
                std::future::pending::<()>().await;
            }
        }
    }

    fn forget(&self) {
        let mut g = self.inner.lock().unwrap_or_else(|e| e.into_inner());
        g.links.remove(&self.id);
    }
}

impl Drop for FakeLink {
    fn drop(&mut self) {
        self.forget();
    }
}

#[async_trait]
impl ConnectionTrait for FakeLink {
    async fn wait_close(&self) -> String {
        self.ended().await
    }

    async fn close(&self) {
        self.closed.send_if_modified(|c| {
            if c.is_none() {
                *c = Some(LINK_CLOSED_REASON.to_owned());
                true
            } else {
                false
            }
        });
        self.forget();
    }

    async fn status(&self) -> ConnectionStatus {
        match self.ended_now() {
            Some(r) => ConnectionStatus::Disconnected(r),
            None => ConnectionStatus::Connected,
        }
    }

    async fn wait_disconnect(&self) {
        self.ended().await;
    }

    async fn send_packet(&self, packet: Packet) -> crazyflie_link::error::Result<()> {
        if self.ended_now().is_some() {
            return Err(crazyflie_link::Error::Timeout);
        }
        let now = Instant::now();
        let due = now
            + if now >= self.delay_from {
                self.delay
            } else {
                Duration::ZERO
            };
        self.up_tx
            .send((due, packet))
            .map_err(|_| crazyflie_link::Error::Timeout)
    }

    async fn recv_packet(&self) -> crazyflie_link::error::Result<Packet> {
        let mut down = self.down.lock().await;
        if down.pending.is_none() {
            let got = tokio::select! {
                biased;
                _ = self.ended() => None,
                v = down.rx.recv() => v,
            };
            match got {
                Some(x) => down.pending = Some(x),
                None => return Err(crazyflie_link::Error::Timeout),
            }
        }
        let due = down.pending.as_ref().map(|p| p.0).expect("pending packet");
        if due > Instant::now() {
            let delivered = tokio::select! {
                biased;
                _ = self.ended() => false,
                _ = tokio::time::sleep_until(due) => true,
            };
            if !delivered {
                return Err(crazyflie_link::Error::Timeout);
            }
        }
        if self.ended_now().is_some() {
            return Err(crazyflie_link::Error::Timeout);
        }
        Ok(down.pending.take().expect("pending packet").1)
    }

    async fn link_statistics(&self) -> Option<RadioLinkStatistics> {
        if self.ended_now().is_some() {
            return None;
        }
        Some(RadioLinkStatistics {
            link_quality: 1.0,
            uplink_rate: 0.0,
            downlink_rate: 0.0,
            radio_send_rate: 0.0,
            avg_retries: 0.0,
            power_detector_rate: 0.0,
            rssi: Some(-40.0),
        })
    }
}
