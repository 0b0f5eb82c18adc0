//! The radio's failure modes, made into errors: no USB subsystem (every
//! container and CI machine: crazyflie-lib then panics inside rusb instead
//! of returning an error), no Crazyradio plugged in, no permission, a
//! firmware too old for crazyflie-lib, a drone that does not answer. Owns
//! [`RadioError`] (exit 3 at the command layer, bad URIs exit 2), the
//! pre-check for a USB stack, and the containment of the library's panics
//! (run in a spawned task, with a quiet panic hook while radio calls are in
//! flight, so no panic message leaks onto the terminal).

use std::sync::{Arc, Mutex};

/// Why the fleet could not be brought up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RadioError {
    #[error("no Crazyradio found ({0})")]
    NoRadio(String),
    #[error(
        "{name} ({uri}): firmware too old: it speaks CRTP protocol {found}, crazyflie-lib needs \
         {min}–{max} (Crazyflie firmware 2026.04 or newer); flash a newer firmware (cfloader or \
         the Crazyflie client)"
    )]
    OldFirmware {
        name: String,
        uri: String,
        found: u8,
        min: u8,
        max: u8,
    },
    #[error("{name} ({uri}): cannot connect after {attempts} attempt(s): {last}")]
    Connect {
        name: String,
        uri: String,
        attempts: u32,
        last: String,
    },
    #[error("pre-flight checks failed: {0}")]
    Preflight(String),
    /// Several drones failed; each error in fleet order.
    #[error("{} of the drones cannot be used: {}", .0.len(), join(.0))]
    Several(Vec<RadioError>),
    /// A bad URI or option (exit 2, not 3).
    #[error("{0}")]
    Invalid(String),
}

impl RadioError {
    /// Bad input (exit 2) rather than a radio failure (exit 3).
    pub fn is_input(&self) -> bool {
        matches!(self, RadioError::Invalid(_))
    }
}

fn join(errors: &[RadioError]) -> String {
    errors
        .iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("; ")
}

/// Where Linux exposes USB devices; without it libusb cannot start.
const USB_FS: &str = "/dev/bus/usb";

/// Set to 1 to skip the USB pre-check (to exercise the panic containment).
pub const SKIP_USB_CHECK_ENV: &str = "IMPEDANCEGPT_SKIP_USB_CHECK";

/// Before any radio call: is there a USB subsystem at all? (libusb cannot
/// initialise without one and crazyflie-lib then panics.)
pub fn check_usb_present() -> Result<(), RadioError> {
    if std::env::var(SKIP_USB_CHECK_ENV).is_ok_and(|v| v == "1") {
        return Ok(());
    }
    if cfg!(target_os = "linux") && !std::path::Path::new(USB_FS).exists() {
        return Err(RadioError::NoRadio(format!(
            "this machine has no USB subsystem: {USB_FS} does not exist (a container or CI \
             machine?); plug in a Crazyradio on a machine with USB, or rehearse with `fly --sim`"
        )));
    }
    Ok(())
}

/// What a crazyflie-lib error means for a connection attempt.
pub enum ConnectFailure {
    /// Retrying will not help (no dongle, no permission, old firmware).
    Fatal(RadioError),
    /// Worth another attempt (no answer yet, a timeout).
    Retry(String),
}

/// Classify an error of `connect_from_uri`/`connect_from_link`.
pub fn classify(name: &str, uri: &str, e: &crazyflie_lib::Error) -> ConnectFailure {
    use crazyflie_lib::crazyflie_link::crazyradio;
    use crazyflie_lib::crazyflie_link::Error as LinkError;
    use crazyflie_lib::Error as E;
    match e {
        E::ProtocolVersionNotSupported {
            min_supported,
            max_supported,
            found,
        } => ConnectFailure::Fatal(RadioError::OldFirmware {
            name: name.into(),
            uri: uri.into(),
            found: *found,
            min: *min_supported,
            max: *max_supported,
        }),
        E::LinkError(LinkError::CrazyradioError(crazyradio::Error::NotFound)) => {
            ConnectFailure::Fatal(RadioError::NoRadio(format!(
                "no Crazyradio dongle is plugged in (needed for {uri}), or it is not readable: \
                 install Bitcraze's udev rules"
            )))
        }
        E::LinkError(LinkError::CrazyradioError(crazyradio::Error::UsbError(u)))
        | E::LinkError(LinkError::USBSubsystemError(u)) => {
            let hint = match u {
                rusb::Error::Access => {
                    ": permission denied; install Bitcraze's udev rules (Crazyradio 1915:7777)"
                }
                rusb::Error::Busy => ": the dongle is used by another program",
                _ => "",
            };
            ConnectFailure::Fatal(RadioError::NoRadio(format!("USB error {u:?}{hint}")))
        }
        E::LinkError(LinkError::InvalidUri) | E::LinkError(LinkError::InvalidUriScheme) => {
            ConnectFailure::Fatal(RadioError::Invalid(format!(
                "{name}: crazyflie-lib cannot open {uri:?}"
            )))
        }
        other => ConnectFailure::Retry(other.to_string()),
    }
}

/// While alive, panics anywhere in the process are recorded instead of
/// printed (crazyflie-lib panics inside rusb on a machine without USB; the
/// caller reports it as an error). Restores the previous hook on drop.
pub struct QuietPanics {
    seen: Arc<Mutex<Vec<String>>>,
    previous: Option<PanicHook>,
}

type PanicHook = Box<dyn Fn(&std::panic::PanicHookInfo<'_>) + Sync + Send + 'static>;

impl QuietPanics {
    pub fn install() -> QuietPanics {
        let seen = Arc::new(Mutex::new(Vec::new()));
        let previous = std::panic::take_hook();
        let sink = seen.clone();
        std::panic::set_hook(Box::new(move |info| {
            let msg = panic_text(info.payload());
            if let Ok(mut v) = sink.lock() {
                v.push(msg);
            }
        }));
        QuietPanics {
            seen,
            previous: Some(previous),
        }
    }

    /// The panic messages recorded so far.
    pub fn messages(&self) -> Vec<String> {
        self.seen.lock().map(|v| v.clone()).unwrap_or_default()
    }
}

impl Drop for QuietPanics {
    fn drop(&mut self) {
        if let Some(p) = self.previous.take() {
            let _ = std::panic::take_hook();
            std::panic::set_hook(p);
        }
    }
}

/// The text of a panic payload.
pub fn panic_text(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "a panic without a message".into()
    }
}

/// A panic inside the radio stack as an error. crazyflie-lib panics in rusb
/// (then in crazyradio's unwrap of the dead USB thread) when libusb cannot
/// start, so a panic during a connection means no usable radio — unless the
/// message says the drone sent something malformed.
pub fn from_panic(name: &str, uri: &str, message: &str) -> RadioError {
    if message.contains("TOC") || message.contains("format") {
        RadioError::Connect {
            name: name.into(),
            uri: uri.into(),
            attempts: 1,
            last: format!("crazyflie-lib panicked on the drone's answer: {message}"),
        }
    } else {
        RadioError::NoRadio(format!(
            "the USB radio stack failed (crazyflie-lib panicked: {message}); a container \
             without /dev/bus/usb, or no permission?"
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn old_firmware_and_missing_dongles_are_not_retried() {
        let e = crazyflie_lib::Error::ProtocolVersionNotSupported {
            min_supported: 12,
            max_supported: 13,
            found: 10,
        };
        match classify("cf1", "radio://0/80/2M/E7E7E7E701", &e) {
            ConnectFailure::Fatal(r) => {
                let m = r.to_string();
                assert!(
                    m.contains("cf1") && m.contains("2026.04") && m.contains("protocol 10"),
                    "{m}"
                );
            }
            ConnectFailure::Retry(_) => panic!("must not retry"),
        }
        let e =
            crazyflie_lib::Error::LinkError(crazyflie_lib::crazyflie_link::Error::CrazyradioError(
                crazyflie_lib::crazyflie_link::crazyradio::Error::NotFound,
            ));
        assert!(matches!(
            classify("cf1", "radio://0/80/2M/E7E7E7E701", &e),
            ConnectFailure::Fatal(RadioError::NoRadio(_))
        ));
        assert!(matches!(
            classify("cf1", "u", &crazyflie_lib::Error::Disconnected),
            ConnectFailure::Retry(_)
        ));
    }

    #[test]
    fn usb_panics_read_as_no_radio() {
        for m in [
            "Can't init Global usb context, error Other",
            "called `Result::unwrap()` on an `Err` value: Disconnected",
        ] {
            let e = from_panic("cf1", "radio://0/80/2M/E7E7E7E701", m);
            assert!(e.to_string().starts_with("no Crazyradio found"), "{e}");
        }
        let e = from_panic(
            "cf1",
            "radio://0/80/2M/E7E7E7E701",
            "TOC packet format error",
        );
        assert!(e.to_string().contains("cf1"), "{e}");
    }
}
