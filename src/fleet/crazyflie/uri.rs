//! Which Crazyflies to fly: radio URIs (`--uri`, repeated) or a fleet file
//! (`--fleet FILE`), validated at the edge with errors that name the URI or
//! the JSON path. The first drone is the leader. Pure apart from reading the
//! fleet file.

use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

/// The most drones one flight may have: a leader and 64 followers (the
/// scene spec's cap for real swarms).
pub const MAX_DRONES: usize = 1 + crate::scene::MAX_REAL_FOLLOWERS as usize;
/// Streamed drones per Crazyradio beyond which latency grows (crazyflie.md
/// §1.2: users of cflib and Crazyswarm2 report trouble at 3–4 or more).
pub const STREAMED_PER_RADIO: usize = 4;

/// One drone: its URI and the name reports use.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DroneSpec {
    pub uri: String,
    pub name: String,
}

/// A parsed `radio://<n>/<channel>/<rate>/<address>[?options]` URI.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RadioUri {
    /// Which Crazyradio (0 = the first).
    pub radio: usize,
    pub channel: u8,
    /// Address, 5 bytes (10 hex digits).
    pub address: u64,
    pub rate: DataRate,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DataRate {
    K250,
    M1,
    M2,
}

/// A URI crazyflie-lib can open: a Crazyradio link or a Crazyflie on USB.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LinkUri {
    Radio(RadioUri),
    /// `usb://<serial>`.
    Usb(String),
}

/// Parse and check one URI; the error says what is wrong.
pub fn parse_uri(uri: &str) -> Result<LinkUri, String> {
    if let Some(serial) = uri.strip_prefix("usb://") {
        if serial.is_empty() || !serial.chars().all(|c| c.is_ascii_alphanumeric()) {
            return Err(format!(
                "{uri:?}: a USB URI is usb://<serial number> (crazyflie-lib does not take an index)"
            ));
        }
        return Ok(LinkUri::Usb(serial.to_string()));
    }
    let Some(rest) = uri.strip_prefix("radio://") else {
        return Err(format!(
            "{uri:?}: expected radio://<radio>/<channel>/<rate>/<address> (e.g. radio://0/80/2M/E7E7E7E701) or usb://<serial>"
        ));
    };
    let path = rest.split('?').next().unwrap_or(rest);
    let parts: Vec<&str> = path.split('/').collect();
    if parts.len() != 4 {
        return Err(format!(
            "{uri:?}: expected radio://<radio>/<channel>/<rate>/<address>, e.g. radio://0/80/2M/E7E7E7E701"
        ));
    }
    let radio: usize = parts[0]
        .parse()
        .map_err(|_| format!("{uri:?}: the radio index {:?} is not a number", parts[0]))?;
    let channel: u8 = parts[1]
        .parse()
        .ok()
        .filter(|c| *c <= 125)
        .ok_or_else(|| format!("{uri:?}: the channel {:?} must be 0–125", parts[1]))?;
    let rate = match parts[2].to_ascii_uppercase().as_str() {
        "250K" => DataRate::K250,
        "1M" => DataRate::M1,
        "2M" => DataRate::M2,
        _ => {
            return Err(format!(
                "{uri:?}: the data rate {:?} must be 250K, 1M or 2M",
                parts[2]
            ))
        }
    };
    let a = parts[3];
    if a.len() != 10 || !a.chars().all(|c| c.is_ascii_hexdigit()) {
        return Err(format!(
            "{uri:?}: the address {a:?} must be 10 hex digits (5 bytes), e.g. E7E7E7E701"
        ));
    }
    let address = u64::from_str_radix(a, 16).map_err(|_| format!("{uri:?}: bad address {a:?}"))?;
    Ok(LinkUri::Radio(RadioUri {
        radio,
        channel,
        address,
        rate,
    }))
}

/// The drones of `--uri` flags (names "leader", "follower 1", …).
pub fn from_uris(uris: &[String]) -> Result<Vec<DroneSpec>, String> {
    let specs = uris
        .iter()
        .enumerate()
        .map(|(i, u)| DroneSpec {
            uri: u.trim().to_string(),
            name: crate::mission::abort::role_name(i).replace("the ", ""),
        })
        .collect::<Vec<_>>();
    check_all(&specs, "--uri")?;
    Ok(specs)
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FleetFile {
    drones: Vec<FleetEntry>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FleetEntry {
    uri: String,
    #[serde(default)]
    name: Option<String>,
}

/// Read a fleet file: `{"drones": [{"uri": "radio://0/80/2M/E7E7E7E701",
/// "name": "cf1"}, …]}`, the first drone the leader; names are optional.
pub fn load_fleet_file(path: &Path) -> Result<Vec<DroneSpec>, String> {
    let shown = path.display();
    let text = std::fs::read_to_string(path).map_err(|e| format!("{shown}: cannot read: {e}"))?;
    fleet_from_json(&text, &shown.to_string())
}

/// Parse a fleet file's text; `origin` names it in errors.
pub fn fleet_from_json(text: &str, origin: &str) -> Result<Vec<DroneSpec>, String> {
    let f: FleetFile =
        serde_json::from_str(text).map_err(|e| format!("{origin}: not a fleet file: {e}"))?;
    let specs: Vec<DroneSpec> = f
        .drones
        .into_iter()
        .enumerate()
        .map(|(i, d)| DroneSpec {
            uri: d.uri.trim().to_string(),
            name: d
                .name
                .map(|n| n.trim().to_string())
                .filter(|n| !n.is_empty())
                .unwrap_or_else(|| crate::mission::abort::role_name(i).replace("the ", "")),
        })
        .collect();
    check_all(&specs, &format!("{origin}: drones"))?;
    Ok(specs)
}

fn check_all(specs: &[DroneSpec], what: &str) -> Result<(), String> {
    if specs.is_empty() {
        return Err(format!(
            "{what}: no drone given (the first one is the leader)"
        ));
    }
    if specs.len() > MAX_DRONES {
        return Err(format!(
            "{what}: {} drones; at most {MAX_DRONES} (a leader and {} followers)",
            specs.len(),
            MAX_DRONES - 1
        ));
    }
    let mut seen_uri = BTreeMap::new();
    let mut seen_name = BTreeMap::new();
    for (i, s) in specs.iter().enumerate() {
        parse_uri(&s.uri).map_err(|e| format!("{what}[{i}]: {e}"))?;
        if let Some(j) = seen_uri.insert(s.uri.to_ascii_uppercase(), i) {
            return Err(format!("{what}[{i}]: {:?} is also drone {j}", s.uri));
        }
        if let Some(j) = seen_name.insert(s.name.clone(), i) {
            return Err(format!(
                "{what}[{i}]: the name {:?} is also drone {j}'s",
                s.name
            ));
        }
    }
    Ok(())
}

/// Warnings about a fleet that will fly but may fly badly: more streamed
/// drones on one Crazyradio than it carries well, data rates other than 2M
/// (crazyflie-lib resets the dongle to 2 Mbit/s, so such drones will not
/// answer), channels the Crazyradio 2.0 cannot reach.
pub fn fleet_warnings(specs: &[DroneSpec]) -> Vec<String> {
    let mut per_radio: BTreeMap<usize, usize> = BTreeMap::new();
    let mut out = Vec::new();
    for s in specs {
        if let Ok(LinkUri::Radio(r)) = parse_uri(&s.uri) {
            *per_radio.entry(r.radio).or_default() += 1;
            if r.rate != DataRate::M2 {
                out.push(format!(
                    "{} ({}): crazyflie-lib always uses 2M on the dongle; configure the drone for 2M",
                    s.name, s.uri
                ));
            }
            if r.channel > 100 {
                out.push(format!(
                    "{} ({}): channel {} is beyond the Crazyradio 2.0's 0–100",
                    s.name, s.uri, r.channel
                ));
            }
        }
    }
    for (radio, n) in per_radio {
        if n > STREAMED_PER_RADIO {
            out.push(format!(
                "{n} drones on Crazyradio {radio}: more than about {STREAMED_PER_RADIO} streamed drones \
                 per radio add latency; spread them over more dongles (radio://1/…)"
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_radio_and_usb_uris() {
        let u = parse_uri("radio://0/80/2M/E7E7E7E701?safelink=1&ackfilter=1").unwrap();
        assert_eq!(
            u,
            LinkUri::Radio(RadioUri {
                radio: 0,
                channel: 80,
                address: 0xE7E7E7E701,
                rate: DataRate::M2
            })
        );
        assert_eq!(
            parse_uri("usb://0123ABC").unwrap(),
            LinkUri::Usb("0123ABC".into())
        );
        for bad in [
            "udp://127.0.0.1:19850",
            "radio://0/126/2M/E7E7E7E701",
            "radio://0/80/3M/E7E7E7E701",
            "radio://0/80/2M/E7E7E7E7",
            "radio://x/80/2M/E7E7E7E701",
            "radio://0/80/2M",
            "usb://",
        ] {
            assert!(parse_uri(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn fleet_files_name_the_bad_entry() {
        let ok = r#"{"drones": [{"uri": "radio://0/80/2M/E7E7E7E701", "name": "cf1"},
                                {"uri": "radio://0/80/2M/E7E7E7E702"}]}"#;
        let f = fleet_from_json(ok, "f.json").unwrap();
        assert_eq!(f[0].name, "cf1");
        assert_eq!(f[1].name, "follower 1");
        let dup = r#"{"drones": [{"uri": "radio://0/80/2M/E7E7E7E701"},
                                 {"uri": "radio://0/80/2M/e7e7e7e701"}]}"#;
        let e = fleet_from_json(dup, "f.json").unwrap_err();
        assert!(e.contains("f.json: drones[1]"), "{e}");
        let e = fleet_from_json(r#"{"drones": [{"uri": "radio://0/80/2M/XX"}]}"#, "f.json")
            .unwrap_err();
        assert!(
            e.contains("drones[0]") && e.contains("10 hex digits"),
            "{e}"
        );
        let e = fleet_from_json(r#"{"drones": []}"#, "f.json").unwrap_err();
        assert!(e.contains("no drone"), "{e}");
        let e = fleet_from_json(r#"{"drone": []}"#, "f.json").unwrap_err();
        assert!(e.contains("not a fleet file"), "{e}");
    }

    #[test]
    fn warns_about_crowded_radios_and_rates() {
        let uris: Vec<String> = (1..=6)
            .map(|i| format!("radio://0/80/2M/E7E7E7E70{i}"))
            .chain(["radio://1/90/1M/E7E7E7E709".to_string()])
            .collect();
        let w = fleet_warnings(&from_uris(&uris).unwrap());
        assert!(
            w.iter().any(|m| m.contains("6 drones on Crazyradio 0")),
            "{w:?}"
        );
        assert!(w.iter().any(|m| m.contains("2M")), "{w:?}");
    }
}
