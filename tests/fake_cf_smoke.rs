//! Smoke test of the fake Crazyflie (tests/support/fake_cf.rs) through the
//! real crazyflie-lib 0.8.2, under tokio's paused, auto-advancing clock:
//! connect (and reconnect with a TOC cache), the protocol-version gate,
//! params, log blocks, the supervisor, HL and low-level flight, the
//! low-level → HL hand-off, the firmware's watchdogs and emergency stop, a
//! link drop, arming, packet delay, telemetry stall and battery sag.

mod support;

use std::collections::HashMap;
use std::sync::{Arc, RwLock};

use crazyflie_lib::subsystems::log::LogPeriod;
use crazyflie_lib::{Crazyflie, Error, NoTocCache, TocCache, ValueType};
use impedancegpt::sim::DroneStatus;
use support::fake_cf::{log_toc_len, param_toc_len, FakeConfig, FakeCrazyflie, Received};
use tokio::time::{interval, sleep, timeout, Duration, Instant};

#[derive(Clone, Default)]
struct MemCache(Arc<RwLock<HashMap<Vec<u8>, String>>>);

impl TocCache for MemCache {
    fn get_toc(&self, key: &[u8]) -> Option<String> {
        self.0.read().ok()?.get(key).cloned()
    }
    fn store_toc(&self, key: &[u8], toc: &str) {
        if let Ok(mut m) = self.0.write() {
            m.insert(key.to_vec(), toc.to_owned());
        }
    }
}

async fn connect_with<T: TocCache>(fake: &FakeCrazyflie, cache: T) -> Crazyflie {
    timeout(
        Duration::from_secs(30),
        Crazyflie::connect_from_link(fake.connection(), cache),
    )
    .await
    .expect("connect timed out")
    .expect("connect failed")
}

async fn connect(fake: &FakeCrazyflie) -> Crazyflie {
    connect_with(fake, NoTocCache).await
}

/// The lib caches the supervisor bitfield for 100 ms of std::time (wall
/// clock), which does not move under the paused tokio clock: wait that out
/// for real (a blocking task also stops tokio's clock from auto-advancing).
async fn expire_bitfield_cache() {
    tokio::task::spawn_blocking(|| std::thread::sleep(std::time::Duration::from_millis(110)))
        .await
        .unwrap();
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Position setpoints at 50 Hz for `secs`.
async fn stream_position(cf: &Crazyflie, target: [f32; 3], secs: f64) {
    let end = Instant::now() + Duration::from_secs_f64(secs);
    let mut tick = interval(Duration::from_millis(20));
    while Instant::now() < end {
        tick.tick().await;
        cf.commander
            .setpoint_position(target[0], target[1], target[2], 0.0)
            .await
            .unwrap();
    }
}

async fn take_off_and_hover(cf: &Crazyflie, fake: &FakeCrazyflie) {
    cf.high_level_commander
        .take_off(0.5, None, 2.0, None)
        .await
        .unwrap();
    sleep(Duration::from_secs(3)).await;
    let p = fake.pos_m();
    assert!((p[2] - 0.5).abs() < 0.05, "after take-off: {p:?}");
    assert!(fake.airborne());
}

#[tokio::test(start_paused = true)]
async fn connects_with_a_toc_cache_and_refuses_old_firmware() {
    let fake = FakeCrazyflie::new(FakeConfig::default());
    let cache = MemCache::default();
    let cf = connect_with(&fake, cache.clone()).await;
    let full = log_toc_len() + param_toc_len();
    assert_eq!(fake.toc_item_requests(), full);
    assert_eq!(fake.toc_item_requests_on(5), log_toc_len());
    assert_eq!(cf.platform.protocol_version().await.unwrap(), 12);
    assert_eq!(cf.platform.firmware_version().await.unwrap(), "2026.04");
    assert!(cf.log.names().iter().any(|n| n == "stateEstimate.vz"));
    assert_eq!(cf.param.get_type("pm.lowVoltage").unwrap(), ValueType::F32);
    cf.disconnect().await;

    // Same TOCs, same CRCs: everything comes from the cache.
    let cf = connect_with(&fake, cache.clone()).await;
    assert_eq!(
        fake.toc_item_requests(),
        full,
        "second connect fetched TOC items"
    );
    assert_eq!(cf.log.get_type("supervisor.info").unwrap(), ValueType::U16);
    assert_eq!(
        cf.param.get_type("stabilizer.estimator").unwrap(),
        ValueType::U8
    );
    cf.disconnect().await;

    let old = FakeCrazyflie::new(FakeConfig {
        protocol_version: 10,
        firmware: "2025.12.1".into(),
        ..FakeConfig::default()
    });
    match timeout(
        Duration::from_secs(5),
        Crazyflie::connect_from_link(old.connection(), NoTocCache),
    )
    .await
    .expect("connect timed out")
    {
        Err(Error::ProtocolVersionNotSupported { found, .. }) => assert_eq!(found, 10),
        Err(e) => panic!("unexpected error {e}"),
        Ok(_) => panic!("connected to a protocol-10 firmware"),
    }
}

#[tokio::test(start_paused = true)]
async fn params_and_log_blocks() {
    let start = [1.0, -0.5, 0.0];
    let fake = FakeCrazyflie::new(FakeConfig {
        start_m: start,
        ..FakeConfig::default()
    });
    let cf = connect(&fake).await;
    cf.param.set("stabilizer.estimator", 2u8).await.unwrap();
    assert!(cf.param.set("stabilizer.estimator", 2i32).await.is_err());
    assert_eq!(cf.param.get::<u8>("stabilizer.estimator").await.unwrap(), 2);
    assert_eq!(fake.param("stabilizer.estimator"), Some(2.0));
    assert!(fake.received().iter().any(|(_, r)| *r
        == Received::ParamSet {
            name: "stabilizer.estimator".into(),
            value: 2.0
        }));
    cf.disconnect().await;

    // A new connection reads the value from the drone (the first one cached its own write).
    let cf = connect(&fake).await;
    assert_eq!(cf.param.get::<u8>("stabilizer.estimator").await.unwrap(), 2);
    let low: f32 = cf.param.get("pm.lowVoltage").await.unwrap();
    assert!((low - 3.2).abs() < 1e-6);

    // Six floats fill a block (24 of 26 bytes); a seventh is E2BIG.
    let mut block = cf.log.create_block().await.unwrap();
    for v in ["x", "y", "z", "vx", "vy", "vz"] {
        block
            .add_variable(&format!("stateEstimate.{v}"))
            .await
            .unwrap();
    }
    match block.add_variable("pm.vbat").await {
        Err(Error::LogError(m)) => assert!(m.ends_with(": 7"), "{m}"),
        other => panic!("a 7th float was accepted: {other:?}"),
    }
    assert!(LogPeriod::from_millis(5).is_err());
    let stream = block
        .start(LogPeriod::from_millis(20).unwrap())
        .await
        .unwrap();
    let mut stamps = Vec::new();
    for _ in 0..5 {
        let d = timeout(Duration::from_secs(1), stream.next())
            .await
            .unwrap()
            .unwrap();
        stamps.push(d.timestamp);
        let x = d.data["stateEstimate.x"].to_f64_lossy();
        let y = d.data["stateEstimate.y"].to_f64_lossy();
        let z = d.data["stateEstimate.z"].to_f64_lossy();
        assert!(dist([x, y, z], start) < 1e-3, "{x} {y} {z}");
    }
    assert!(stamps.windows(2).all(|w| w[1] - w[0] == 20), "{stamps:?}");

    // Kalman reset: the variances jump, then settle below 1e-4 within ~1 s.
    cf.param.set("kalman.resetEstimation", 1u8).await.unwrap();
    cf.param.set("kalman.resetEstimation", 0u8).await.unwrap();
    let mut block = cf.log.create_block().await.unwrap();
    for v in [
        "kalman.varPX",
        "kalman.varPZ",
        "pm.vbat",
        "pm.state",
        "supervisor.info",
    ] {
        block.add_variable(v).await.unwrap();
    }
    let slow = block
        .start(LogPeriod::from_millis(100).unwrap())
        .await
        .unwrap();
    let first = timeout(Duration::from_secs(1), slow.next())
        .await
        .unwrap()
        .unwrap();
    assert!(
        first.data["kalman.varPX"].to_f64_lossy() > 0.01,
        "{:?}",
        first.data
    );
    let mut last = first;
    for _ in 0..12 {
        last = timeout(Duration::from_secs(1), slow.next())
            .await
            .unwrap()
            .unwrap();
    }
    assert!(
        last.data["kalman.varPX"].to_f64_lossy() < 1e-4,
        "{:?}",
        last.data
    );
    assert!((last.data["pm.vbat"].to_f64_lossy() - 4.1).abs() < 1e-3);
    assert_eq!(last.data["pm.state"].to_f64_lossy(), 0.0);
    let info = last.data["supervisor.info"].to_f64_lossy() as u16;
    assert_ne!(info & (1 << 3), 0, "can fly: {info:#x}");
    slow.stop().await.unwrap();
    stream.stop().await.unwrap();
    cf.disconnect().await;
}

/// A crazyflie-lib 0.8.2 hazard, pinned: dropping a running LogStream
/// without `stop()` ends *every* stream of that Crazyflie at the next data
/// packet of the dropped block (the lib's data dispatcher stops on the first
/// failed send and clears all channels).
#[tokio::test(start_paused = true)]
async fn dropping_a_running_log_stream_ends_the_others() {
    let fake = FakeCrazyflie::new(FakeConfig::default());
    let cf = connect(&fake).await;
    let mut a = cf.log.create_block().await.unwrap();
    a.add_variable("stateEstimate.z").await.unwrap();
    let a = a.start(LogPeriod::from_millis(20).unwrap()).await.unwrap();
    let mut b = cf.log.create_block().await.unwrap();
    b.add_variable("pm.vbat").await.unwrap();
    let b = b.start(LogPeriod::from_millis(20).unwrap()).await.unwrap();
    timeout(Duration::from_secs(1), a.next())
        .await
        .unwrap()
        .unwrap();
    drop(b);
    sleep(Duration::from_millis(100)).await;
    // `a` still has queued samples; drain them, then it reports Disconnected.
    let mut ended = false;
    for _ in 0..20 {
        match timeout(Duration::from_secs(1), a.next()).await {
            Ok(Err(Error::Disconnected)) => {
                ended = true;
                break;
            }
            Ok(Ok(_)) => {}
            other => panic!("{other:?}"),
        }
    }
    assert!(ended, "the surviving stream kept running");
}

#[tokio::test(start_paused = true)]
async fn high_level_flight_streaming_and_hand_off() {
    let fake = FakeCrazyflie::new(FakeConfig::default());
    let cf = connect(&fake).await;
    let info = cf.supervisor.read_bitfield().await.unwrap();
    assert!(
        info.can_fly() && info.is_auto_armed(),
        "{:?}",
        info.active_states()
    );
    assert!(!info.is_flying() && !info.is_locked());

    take_off_and_hover(&cf, &fake).await;
    expire_bitfield_cache().await;
    let info = cf.supervisor.read_bitfield().await.unwrap();
    assert!(info.is_flying() && info.hl_control_active() && info.hl_traj_finished());

    // Low-level streaming takes priority: an HL go_to in the middle is ignored.
    let target = [0.3, 0.0, 0.5];
    stream_position(&cf, target, 1.0).await;
    cf.high_level_commander
        .go_to(0.0, 0.0, 1.0, 0.0, 1.0, false, false, None)
        .await
        .unwrap();
    stream_position(&cf, target, 1.0).await;
    let p = fake.pos_m();
    assert!(dist(p, [0.3, 0.0, 0.5]) < 0.05, "streamed to {p:?}");
    assert!(fake
        .received()
        .iter()
        .any(|(_, r)| matches!(r, Received::HlIgnored(c) if matches!(**c, Received::GoTo { .. }))));
    expire_bitfield_cache().await;
    let info = cf.supervisor.read_bitfield().await.unwrap();
    assert!(
        info.is_flying() && info.hl_control_disabled(),
        "{:?}",
        info.active_states()
    );

    // Hand-off done right: notify, then land at once: no motors-off gap.
    cf.commander.notify_setpoint_stop(0).await.unwrap();
    cf.high_level_commander
        .land(0.0, None, 2.0, None)
        .await
        .unwrap();
    sleep(Duration::from_secs(3)).await;
    assert!(
        fake.motors_off_gaps_s().is_empty(),
        "{:?}",
        fake.motors_off_gaps_s()
    );
    let p = fake.pos_m();
    assert!(
        p[2] < 0.05 && dist(p, [0.3, 0.0, p[2]]) < 0.05,
        "landed at {p:?}"
    );
    assert_eq!(fake.status(), DroneStatus::Idle);
    let rx = fake.received();
    let notify = rx
        .iter()
        .position(|(_, r)| *r == Received::NotifySetpointStop)
        .unwrap();
    let land = rx
        .iter()
        .position(|(_, r)| matches!(r, Received::Land { .. }))
        .unwrap();
    assert!(notify < land && rx[land].0 - rx[notify].0 < 1e-3);
    cf.disconnect().await;
}

#[tokio::test(start_paused = true)]
async fn go_to_velocity_and_yaw_units() {
    let fake = FakeCrazyflie::new(FakeConfig::default());
    let cf = connect(&fake).await;
    take_off_and_hover(&cf, &fake).await;
    let hl = &cf.high_level_commander;
    hl.go_to(0.5, 0.0, 0.8, 0.0, 2.0, false, false, None)
        .await
        .unwrap();
    sleep(Duration::from_secs(3)).await;
    assert!(
        dist(fake.pos_m(), [0.5, 0.0, 0.8]) < 0.05,
        "{:?}",
        fake.pos_m()
    );
    hl.go_to(0.0, 0.3, 0.0, 0.0, 2.0, true, false, None)
        .await
        .unwrap();
    sleep(Duration::from_secs(3)).await;
    assert!(
        dist(fake.pos_m(), [0.5, 0.3, 0.8]) < 0.05,
        "{:?}",
        fake.pos_m()
    );

    // Low-level yaw is in degrees on the wire.
    let mut tick = interval(Duration::from_millis(20));
    for _ in 0..100 {
        tick.tick().await;
        cf.commander
            .setpoint_position(0.5, 0.3, 0.8, 90.0)
            .await
            .unwrap();
    }
    let mut block = cf.log.create_block().await.unwrap();
    block.add_variable("stateEstimate.yaw").await.unwrap();
    block.add_variable("stateEstimateZ.z").await.unwrap();
    let stream = block
        .start(LogPeriod::from_millis(10).unwrap())
        .await
        .unwrap();
    let d = timeout(Duration::from_secs(1), stream.next())
        .await
        .unwrap()
        .unwrap();
    let yaw = d.data["stateEstimate.yaw"].to_f64_lossy();
    assert!((yaw - 90.0).abs() < 5.0, "yaw {yaw} deg");
    let z_mm = d.data["stateEstimateZ.z"].to_f64_lossy();
    assert!((z_mm - 800.0).abs() < 50.0, "z {z_mm} mm");
    stream.stop().await.unwrap();

    // Velocity-world setpoints: 0.3 m/s along x for 1 s.
    let x0 = fake.pos_m()[0];
    for _ in 0..50 {
        tick.tick().await;
        cf.commander
            .setpoint_velocity_world(0.3, 0.0, 0.0, 0.0)
            .await
            .unwrap();
    }
    let dx = fake.pos_m()[0] - x0;
    assert!((dx - 0.3).abs() < 0.1, "moved {dx} m");
    assert!(
        (fake.vel_mps()[0] - 0.3).abs() < 0.1,
        "{:?}",
        fake.vel_mps()
    );
    assert!(fake.received().iter().any(|(_, r)| *r
        == Received::VelocityWorld {
            vel_mps: [0.3f32 as f64, 0.0, 0.0],
            yaw_rate_deg_s: 0.0
        }));
}

#[tokio::test(start_paused = true)]
async fn a_late_land_after_notify_leaves_a_motors_off_gap() {
    let fake = FakeCrazyflie::new(FakeConfig::default());
    let cf = connect(&fake).await;
    take_off_and_hover(&cf, &fake).await;
    stream_position(&cf, [0.0, 0.0, 0.5], 0.5).await;
    cf.commander.notify_setpoint_stop(0).await.unwrap();
    sleep(Duration::from_millis(200)).await;
    assert!(!fake.motors_on(), "the stopped HL must output motors-off");
    cf.high_level_commander
        .land(0.0, None, 2.0, None)
        .await
        .unwrap();
    sleep(Duration::from_secs(3)).await;
    let gaps = fake.motors_off_gaps_s();
    assert_eq!(gaps.len(), 1, "{gaps:?}");
    assert!((gaps[0] - 0.2).abs() < 0.01, "{gaps:?}");
    assert!(fake.pos_m()[2] < 0.05);
}

#[tokio::test(start_paused = true)]
async fn silence_while_streaming_levels_out_then_locks() {
    let fake = FakeCrazyflie::new(FakeConfig::default());
    let cf = connect(&fake).await;
    let info = cf.supervisor.read_bitfield().await.unwrap();
    assert!(!info.is_locked());
    take_off_and_hover(&cf, &fake).await;
    stream_position(&cf, [0.0, 0.0, 0.5], 1.0).await;
    sleep(Duration::from_secs(1)).await;
    assert!(
        fake.airborne() && !fake.locked(),
        "level-out holds its height"
    );
    sleep(Duration::from_millis(1500)).await;
    assert!(fake.locked());
    assert_eq!(fake.lock_reason().as_deref(), Some("setpoint watchdog"));
    expire_bitfield_cache().await;
    let info = cf.supervisor.read_bitfield().await.unwrap();
    assert!(
        info.is_locked() && !info.can_fly(),
        "{:?}",
        info.active_states()
    );
    // Locked ignores everything.
    cf.high_level_commander
        .take_off(0.5, None, 1.0, None)
        .await
        .unwrap();
    sleep(Duration::from_secs(1)).await;
    assert!(fake.pos_m()[2] < 0.01 && fake.locked());
}

#[tokio::test(start_paused = true)]
async fn emergency_stop_locks_for_good() {
    let fake = FakeCrazyflie::new(FakeConfig::default());
    let cf = connect(&fake).await;
    take_off_and_hover(&cf, &fake).await;
    cf.supervisor.send_emergency_stop().await.unwrap();
    sleep(Duration::from_millis(20)).await;
    assert!(fake.locked() && !fake.motors_on());
    assert_eq!(fake.lock_reason().as_deref(), Some("emergency stop"));
    let info = cf.supervisor.read_bitfield().await.unwrap();
    assert!(info.is_locked(), "{:?}", info.active_states());
    sleep(Duration::from_secs(1)).await;
    assert!(fake.pos_m()[2] < 0.01, "it fell: {:?}", fake.pos_m());
    cf.high_level_commander
        .take_off(0.5, None, 1.0, None)
        .await
        .unwrap();
    cf.commander
        .setpoint_position(0.0, 0.0, 0.5, 0.0)
        .await
        .unwrap();
    sleep(Duration::from_secs(1)).await;
    assert!(fake.pos_m()[2] < 0.01 && fake.locked());
    assert!(fake
        .received()
        .iter()
        .any(|(_, r)| *r == Received::EmergencyStop));
}

#[tokio::test(start_paused = true)]
async fn the_emergency_stop_watchdog_locks_when_not_kept_alive() {
    let fake = FakeCrazyflie::new(FakeConfig::default());
    let cf = connect(&fake).await;
    cf.supervisor.send_emergency_stop_watchdog().await.unwrap();
    cf.high_level_commander
        .take_off(0.5, None, 2.0, None)
        .await
        .unwrap();
    for _ in 0..12 {
        sleep(Duration::from_millis(250)).await;
        cf.supervisor.send_emergency_stop_watchdog().await.unwrap();
    }
    assert!(fake.airborne() && !fake.locked());
    sleep(Duration::from_millis(1200)).await;
    assert!(fake.locked());
    assert_eq!(
        fake.lock_reason().as_deref(),
        Some("emergency-stop watchdog")
    );
}

#[tokio::test(start_paused = true)]
async fn link_drop_disconnects_and_the_drone_locks_itself() {
    let fake = FakeCrazyflie::new(FakeConfig {
        link_drop_after_s: Some(4.0),
        ..FakeConfig::default()
    });
    let cf = connect(&fake).await;
    take_off_and_hover(&cf, &fake).await;
    // Stream through the drop (calls only queue packets, so they may still say Ok).
    let mut tick = interval(Duration::from_millis(20));
    while fake.time_s() < 4.5 {
        tick.tick().await;
        let _ = cf.commander.setpoint_position(0.0, 0.0, 0.5, 0.0).await;
    }
    let r = timeout(
        Duration::from_secs(1),
        cf.param.set("pm.criticalLowVoltage", 3.1f32),
    )
    .await;
    assert!(matches!(r, Ok(Err(Error::Disconnected))), "{r:?}");
    // crazyflie-lib 0.8.2 quirk, pinned: once the link is gone the param
    // value table is cleared, so get() says "not found", not Disconnected.
    let r = timeout(Duration::from_secs(1), cf.param.get::<f32>("pm.lowVoltage")).await;
    assert!(
        matches!(&r, Ok(Err(Error::ParamError(m))) if m.contains("not found")),
        "{r:?}"
    );
    assert!(matches!(
        cf.commander.setpoint_position(0.0, 0.0, 0.5, 0.0).await,
        Err(Error::Disconnected)
    ));
    let reason = timeout(Duration::from_secs(2), cf.wait_disconnect())
        .await
        .unwrap();
    assert_eq!(reason, "Connection timeout");
    // No setpoint since 4.0 s: level-out, then motors off and Locked after 2 s.
    let last = fake
        .received()
        .iter()
        .rev()
        .find(|(_, r)| matches!(r, Received::Position { .. }))
        .unwrap()
        .0;
    assert!(last <= 4.0 + 1e-9, "{last}");
    assert!(fake.airborne(), "still flying just after the drop");
    sleep(Duration::from_secs_f64(last + 2.6 - fake.time_s())).await;
    assert!(fake.locked() && fake.pos_m()[2] < 0.01);
    // A new connection to a dead link fails.
    let r = timeout(
        Duration::from_secs(5),
        Crazyflie::connect_from_link(fake.connection(), NoTocCache),
    )
    .await
    .expect("connect timed out");
    assert!(matches!(r, Err(Error::Disconnected)));
}

#[tokio::test(start_paused = true)]
async fn arming_delay_stall_and_battery() {
    // Brushless: no flight before an arming request.
    let fake = FakeCrazyflie::new(FakeConfig {
        requires_arming: true,
        ..FakeConfig::default()
    });
    let cf = connect(&fake).await;
    let info = cf.supervisor.read_bitfield().await.unwrap();
    assert!(info.can_be_armed() && !info.can_fly() && !info.is_auto_armed());
    cf.high_level_commander
        .take_off(0.5, None, 1.0, None)
        .await
        .unwrap();
    sleep(Duration::from_millis(1500)).await;
    assert!(fake.pos_m()[2] < 0.01);
    cf.supervisor.send_arming_request(true).await.unwrap();
    expire_bitfield_cache().await;
    let info = cf.supervisor.read_bitfield().await.unwrap();
    assert!(
        info.can_fly() && info.is_armed(),
        "{:?}",
        info.active_states()
    );
    cf.high_level_commander
        .take_off(0.5, None, 1.0, None)
        .await
        .unwrap();
    sleep(Duration::from_millis(1500)).await;
    assert!(fake.airborne());

    // An arming request the drone refuses.
    let fake = FakeCrazyflie::new(FakeConfig {
        requires_arming: true,
        refuses_arming: true,
        ..FakeConfig::default()
    });
    let cf = connect(&fake).await;
    cf.supervisor.send_arming_request(true).await.unwrap();
    sleep(Duration::from_millis(50)).await;
    let info = cf.supervisor.read_bitfield().await.unwrap();
    assert!(!info.can_fly(), "{:?}", info.active_states());

    // 50 ms each way: a param write takes a 100 ms round trip.
    let fake = FakeCrazyflie::new(FakeConfig {
        packet_delay_s: 0.05,
        telemetry_stall_after_s: Some(6.0),
        battery_drain_v_per_s: 0.2,
        ..FakeConfig::default()
    });
    let cf = connect(&fake).await;
    let t = Instant::now();
    cf.param.set("stabilizer.estimator", 2u8).await.unwrap();
    let rtt = t.elapsed();
    assert!(
        rtt >= Duration::from_millis(100) && rtt < Duration::from_millis(110),
        "{rtt:?}"
    );
    let mut block = cf.log.create_block().await.unwrap();
    block.add_variable("pm.vbat").await.unwrap();
    let stream = block
        .start(LogPeriod::from_millis(100).unwrap())
        .await
        .unwrap();
    cf.high_level_commander
        .take_off(0.5, None, 1.0, None)
        .await
        .unwrap();
    let mut last_v = f64::NAN;
    let mut last_ts = 0;
    while let Ok(Ok(d)) = timeout(Duration::from_millis(500), stream.next()).await {
        last_v = d.data["pm.vbat"].to_f64_lossy();
        last_ts = d.timestamp;
    }
    // Stalled at 6 s (samples every 100 ms before); the motors ran from the
    // take-off (after a connect of a few seconds at 100 ms per round trip).
    assert!(
        (5900..6000).contains(&last_ts),
        "last sample at {last_ts} ms"
    );
    assert!(last_v < 4.1 - 0.2 && last_v > 4.1 - 0.2 * 6.0, "{last_v}");
    assert!(fake.battery_v() < last_v);
    // Everything else still works.
    assert_eq!(cf.param.get::<f32>("pm.lowVoltage").await.unwrap(), 3.2);
}

/// The cost that matters for fleet tests: three drones with 100 Hz telemetry
/// each, 30 s of flight (HL take-off, 50 Hz streaming, notify + land).
#[tokio::test(start_paused = true)]
async fn three_drones_fly_30_s_cheaply() {
    let wall = std::time::Instant::now();
    let cache = MemCache::default();
    let fakes: Vec<FakeCrazyflie> = (0..3)
        .map(|i| {
            FakeCrazyflie::new(FakeConfig {
                start_m: [f64::from(i), 0.0, 0.0],
                ..FakeConfig::default()
            })
        })
        .collect();
    let mut cfs = Vec::new();
    let mut samples = Vec::new();
    for fake in &fakes {
        let cf = connect_with(fake, cache.clone()).await;
        let mut block = cf.log.create_block().await.unwrap();
        for v in ["x", "y", "z", "vx", "vy", "vz"] {
            block
                .add_variable(&format!("stateEstimate.{v}"))
                .await
                .unwrap();
        }
        let stream = block
            .start(LogPeriod::from_millis(10).unwrap())
            .await
            .unwrap();
        let count = Arc::new(std::sync::atomic::AtomicUsize::new(0));
        let c = count.clone();
        tokio::spawn(async move {
            while stream.next().await.is_ok() {
                c.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            }
        });
        samples.push(count);
        cfs.push(cf);
    }
    for cf in &cfs {
        cf.high_level_commander
            .take_off(0.5, None, 2.0, None)
            .await
            .unwrap();
    }
    sleep(Duration::from_secs(3)).await;
    let end = Instant::now() + Duration::from_secs(24);
    let mut tick = interval(Duration::from_millis(20));
    while Instant::now() < end {
        tick.tick().await;
        for (i, cf) in cfs.iter().enumerate() {
            cf.commander
                .setpoint_position(i as f32, 0.5, 0.5, 0.0)
                .await
                .unwrap();
        }
    }
    for cf in &cfs {
        cf.commander.notify_setpoint_stop(0).await.unwrap();
        cf.high_level_commander
            .land(0.0, None, 2.0, None)
            .await
            .unwrap();
    }
    sleep(Duration::from_secs(3)).await;
    for (i, fake) in fakes.iter().enumerate() {
        let p = fake.pos_m();
        assert!(dist(p, [i as f64, 0.5, 0.0]) < 0.05, "drone {i} at {p:?}");
        assert!(fake.motors_off_gaps_s().is_empty());
        assert_eq!(fake.status(), DroneStatus::Idle);
    }
    for s in &samples {
        let n = s.load(std::sync::atomic::Ordering::Relaxed);
        assert!(n > 2900, "{n} samples in 30 s at 100 Hz");
    }
    let wall = wall.elapsed();
    eprintln!("3 drones x 30 s: {wall:?} wall");
    assert!(wall < std::time::Duration::from_secs(3), "{wall:?}");
}
