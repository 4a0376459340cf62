//! The CANopen network of `cspr run --canopen FILE`: bit rate, which PDOs
//! carry the cyclic data, heartbeat times, timeouts, per drive its node id
//! and following-error window. In two steps like the spec: serde types
//! close to the JSON (unknown fields are errors), then [`CanOpenConfig::validate`]
//! with every error naming its field and the fix. Every field is optional;
//! the defaults ([`CanOpenConfig::defaults`]) suit drives with CiA 402's
//! predefined connection set at 1 Mbit/s. Documented in `docs/canopen.md`.

use crate::protocol::cia402;
use cspr_plan::spec::{self, SpecError};
use serde::Deserialize;
use std::time::Duration;

/// Bit rates an slcan adapter can be set to (`S0`…`S8`).
pub const BIT_RATES: [u32; 9] = [
    10_000, 20_000, 50_000, 100_000, 125_000, 250_000, 500_000, 800_000, 1_000_000,
];

/// One drive (one cable).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DriveConfig {
    /// CANopen node id (1–127).
    pub node: u8,
    /// RPDO number (1–4) for controlword + target position.
    pub rpdo: u8,
    /// TPDO number (1–4) for statusword + position actual value.
    pub tpdo: u8,
    /// 0x6065 following error window [position units = winch counts]
    /// (`None`: left as the drive has it).
    pub following_error_window: Option<u32>,
    /// 0x6066 following error time out [ms].
    pub following_error_timeout_ms: Option<u16>,
}

/// The whole network, one [`DriveConfig`] per cable in cable order.
#[derive(Debug, Clone, PartialEq)]
pub struct CanOpenConfig {
    /// CAN bit rate [bit/s] (one of [`BIT_RATES`]).
    pub bit_rate: u32,
    /// Producer heartbeat time written to every drive (0x1017) [ms].
    pub heartbeat_ms: u16,
    /// The host's consumer time: a drive silent this long is lost [ms].
    pub heartbeat_timeout_ms: u32,
    /// Longest wait for one SDO answer [ms].
    pub sdo_timeout_ms: u32,
    /// Longest wait for each CiA 402 state transition [ms].
    pub state_timeout_ms: u32,
    /// Longest wait from NMT start until every drive is operational [ms].
    pub boot_timeout_ms: u32,
    /// Highest share of the cycle the tick's frames may take on the bus.
    pub max_bus_load: f64,
    /// Write 0x60C2 (interpolation time period) from the loop rate.
    pub interpolation_period: bool,
    pub drives: Vec<DriveConfig>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawConfig {
    bit_rate: Option<u32>,
    rpdo: Option<u32>,
    tpdo: Option<u32>,
    heartbeat_ms: Option<u32>,
    heartbeat_timeout_ms: Option<u32>,
    sdo_timeout_ms: Option<u32>,
    state_timeout_ms: Option<u32>,
    boot_timeout_ms: Option<u32>,
    max_bus_load: Option<f64>,
    interpolation_period: Option<bool>,
    following_error_window: Option<u32>,
    following_error_timeout_ms: Option<u32>,
    drives: Option<Vec<RawDrive>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDrive {
    cable: usize,
    node: Option<u32>,
    rpdo: Option<u32>,
    tpdo: Option<u32>,
    following_error_window: Option<u32>,
    following_error_timeout_ms: Option<u32>,
}

fn bad<T>(path: impl Into<String>, message: impl Into<String>) -> Result<T, SpecError> {
    Err(SpecError {
        path: path.into(),
        message: message.into(),
    })
}

fn in_range(path: &str, v: u32, lo: u32, hi: u32, what: &str) -> Result<u32, SpecError> {
    if (lo..=hi).contains(&v) {
        Ok(v)
    } else {
        bad(
            path,
            format!("{v} is out of range: give {what} from {lo} to {hi}"),
        )
    }
}

fn pdo(path: &str, v: Option<u32>, default: u8) -> Result<u8, SpecError> {
    match v {
        None => Ok(default),
        Some(v) => in_range(
            path,
            v,
            1,
            4,
            "a PDO number (predefined COB-IDs exist for 1–4)",
        )
        .map(|v| v as u8),
    }
}

/// Bits and time one tick takes on the bus.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BusBudget {
    /// Frames per tick: an RPDO per drive, the SYNC, a TPDO per drive.
    pub frames: u32,
    /// Worst-case bits per tick (bit stuffing included), heartbeats averaged in.
    pub bits: f64,
    /// Their time at the bit rate [s].
    pub time_s: f64,
    /// `time_s` over the cycle.
    pub load: f64,
}

impl CanOpenConfig {
    /// The defaults for `n` cables: nodes 1…n, RPDO3/TPDO3, 1 Mbit/s,
    /// heartbeat 100 ms (lost after 350 ms), SDO answers within 500 ms,
    /// state transitions within 1 s, operational within 2 s, bus load ≤ 60 %.
    pub fn defaults(n: usize) -> CanOpenConfig {
        CanOpenConfig {
            bit_rate: 1_000_000,
            heartbeat_ms: 100,
            heartbeat_timeout_ms: 350,
            sdo_timeout_ms: 500,
            state_timeout_ms: 1000,
            boot_timeout_ms: 2000,
            max_bus_load: 0.6,
            interpolation_period: true,
            drives: (1..=n)
                .map(|j| DriveConfig {
                    node: j as u8,
                    rpdo: 3,
                    tpdo: 3,
                    following_error_window: None,
                    following_error_timeout_ms: None,
                })
                .collect(),
        }
    }

    /// Parse and validate the text of a config file for `n` cables.
    pub fn from_json(text: &str, n: usize) -> Result<CanOpenConfig, SpecError> {
        let v = spec::parse_json(text)?;
        let raw: RawConfig = spec::from_value(&v, "")?;
        CanOpenConfig::validate(raw, n)
    }

    fn validate(raw: RawConfig, n: usize) -> Result<CanOpenConfig, SpecError> {
        let d = CanOpenConfig::defaults(n);
        let bit_rate = raw.bit_rate.unwrap_or(d.bit_rate);
        if !BIT_RATES.contains(&bit_rate) {
            return bad(
                "bit_rate",
                format!("{bit_rate} bit/s is not a CANopen bit rate: give one of {BIT_RATES:?}"),
            );
        }
        let heartbeat_ms = match raw.heartbeat_ms {
            None => d.heartbeat_ms,
            Some(v) => in_range(
                "heartbeat_ms",
                v,
                10,
                10_000,
                "a producer heartbeat time in ms",
            )? as u16,
        };
        let heartbeat_timeout_ms = raw
            .heartbeat_timeout_ms
            .unwrap_or(u32::from(heartbeat_ms) * 7 / 2);
        if heartbeat_timeout_ms <= u32::from(heartbeat_ms) || heartbeat_timeout_ms > 60_000 {
            return bad(
                "heartbeat_timeout_ms",
                format!(
                    "{heartbeat_timeout_ms} ms: the consumer time must be longer than heartbeat_ms ({heartbeat_ms} ms; \
                     3–4 times is usual) and at most 60000 ms"
                ),
            );
        }
        let ms = |path: &str, v: Option<u32>, default: u32| match v {
            None => Ok(default),
            Some(v) => in_range(path, v, 10, 60_000, "a time in ms"),
        };
        let max_bus_load = raw.max_bus_load.unwrap_or(d.max_bus_load);
        if !(max_bus_load > 0.0 && max_bus_load <= 0.9) {
            return bad(
                "max_bus_load",
                format!("{max_bus_load}: give a share of the cycle above 0 and at most 0.9"),
            );
        }
        let rpdo = pdo("rpdo", raw.rpdo, 3)?;
        let tpdo = pdo("tpdo", raw.tpdo, 3)?;
        let window = raw.following_error_window;
        let timeout = match raw.following_error_timeout_ms {
            None => None,
            Some(v) => {
                Some(in_range("following_error_timeout_ms", v, 0, 65_535, "a time in ms")? as u16)
            }
        };
        let mut drives: Vec<DriveConfig> = d
            .drives
            .iter()
            .map(|dc| DriveConfig {
                rpdo,
                tpdo,
                following_error_window: window,
                following_error_timeout_ms: timeout,
                ..*dc
            })
            .collect();
        let mut seen = vec![false; n];
        for (k, rd) in raw.drives.unwrap_or_default().into_iter().enumerate() {
            let at = |f: &str| format!("drives[{k}].{f}");
            if !(1..=n).contains(&rd.cable) {
                return bad(
                    at("cable"),
                    format!(
                        "cable {} does not exist: the robot has cables 1 to {n}",
                        rd.cable
                    ),
                );
            }
            if std::mem::replace(&mut seen[rd.cable - 1], true) {
                return bad(
                    at("cable"),
                    format!("cable {} is listed twice: give each cable once", rd.cable),
                );
            }
            let dc = &mut drives[rd.cable - 1];
            if let Some(node) = rd.node {
                dc.node = in_range(&at("node"), node, 1, 127, "a CANopen node id")? as u8;
            }
            dc.rpdo = pdo(&at("rpdo"), rd.rpdo, dc.rpdo)?;
            dc.tpdo = pdo(&at("tpdo"), rd.tpdo, dc.tpdo)?;
            if rd.following_error_window.is_some() {
                dc.following_error_window = rd.following_error_window;
            }
            if let Some(v) = rd.following_error_timeout_ms {
                dc.following_error_timeout_ms = Some(in_range(
                    &at("following_error_timeout_ms"),
                    v,
                    0,
                    65_535,
                    "a time in ms",
                )? as u16);
            }
        }
        for (j, a) in drives.iter().enumerate() {
            if let Some(k) = drives[..j].iter().position(|b| b.node == a.node) {
                return bad(
                    "drives",
                    format!(
                        "cables {} and {} both have node id {}: give every drive its own node id",
                        k + 1,
                        j + 1,
                        a.node
                    ),
                );
            }
        }
        Ok(CanOpenConfig {
            bit_rate,
            heartbeat_ms,
            heartbeat_timeout_ms,
            sdo_timeout_ms: ms("sdo_timeout_ms", raw.sdo_timeout_ms, d.sdo_timeout_ms)?,
            state_timeout_ms: ms("state_timeout_ms", raw.state_timeout_ms, d.state_timeout_ms)?,
            boot_timeout_ms: ms("boot_timeout_ms", raw.boot_timeout_ms, d.boot_timeout_ms)?,
            max_bus_load,
            interpolation_period: raw.interpolation_period.unwrap_or(true),
            drives,
        })
    }

    /// The bus time of one tick at `period_s`: per drive an RPDO and a
    /// TPDO (6 bytes each), one SYNC, and the heartbeats (1 byte, one per
    /// drive every `heartbeat_ms`) averaged over the ticks.
    pub fn budget(&self, period_s: f64) -> BusBudget {
        let n = self.drives.len() as u32;
        let frames = 2 * n + 1;
        let pdo_bits = f64::from(2 * n * cia402::frame_bits(6) + cia402::frame_bits(0));
        let heartbeat_bits =
            f64::from(n * cia402::frame_bits(1)) * period_s / (f64::from(self.heartbeat_ms) * 1e-3);
        let bits = pdo_bits + heartbeat_bits;
        let time_s = bits / f64::from(self.bit_rate);
        BusBudget {
            frames,
            bits,
            time_s,
            load: time_s / period_s,
        }
    }

    /// Refuse a loop rate whose tick does not fit into `max_bus_load` of the cycle.
    pub fn check_budget(&self, rate_hz: f64) -> Result<BusBudget, String> {
        let period_s = 1.0 / rate_hz;
        let b = self.budget(period_s);
        if b.load > self.max_bus_load {
            let fits = self.max_bus_load / b.time_s;
            return Err(format!(
                "CAN bus budget: a tick is {} frames ({:.0} bits worst case) = {:.3} ms at {} kbit/s, \
                 {:.0} % of the {:.3} ms cycle at {rate_hz} Hz (limit {:.0} %, `max_bus_load`); \
                 lower the loop rate (--rate {:.0} or less fits), raise the bit rate, or put fewer drives on this bus",
                b.frames,
                b.bits,
                b.time_s * 1e3,
                self.bit_rate / 1000,
                b.load * 100.0,
                period_s * 1e3,
                self.max_bus_load * 100.0,
                fits.floor()
            ));
        }
        Ok(b)
    }

    pub fn heartbeat_timeout(&self) -> Duration {
        Duration::from_millis(u64::from(self.heartbeat_timeout_ms))
    }

    pub fn sdo_timeout(&self) -> Duration {
        Duration::from_millis(u64::from(self.sdo_timeout_ms))
    }

    pub fn state_timeout(&self) -> Duration {
        Duration::from_millis(u64::from(self.state_timeout_ms))
    }

    pub fn boot_timeout(&self) -> Duration {
        Duration::from_millis(u64::from(self.boot_timeout_ms))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_and_overrides() {
        let c = CanOpenConfig::from_json("{}", 3).unwrap();
        assert_eq!(c, CanOpenConfig::defaults(3));
        assert_eq!(c.drives[2].node, 3);
        assert_eq!((c.drives[0].rpdo, c.drives[0].tpdo), (3, 3));
        let c = CanOpenConfig::from_json(
            r#"{"bit_rate": 500000, "rpdo": 1, "heartbeat_ms": 50, "following_error_window": 4000,
                "drives": [{"cable": 2, "node": 12, "tpdo": 2, "following_error_timeout_ms": 20}]}"#,
            3,
        )
        .unwrap();
        assert_eq!(c.bit_rate, 500_000);
        assert_eq!(c.heartbeat_timeout_ms, 175);
        assert_eq!(
            c.drives[1],
            DriveConfig {
                node: 12,
                rpdo: 1,
                tpdo: 2,
                following_error_window: Some(4000),
                following_error_timeout_ms: Some(20)
            }
        );
        assert_eq!(c.drives[0].node, 1);
        assert_eq!(c.drives[0].following_error_timeout_ms, None);
    }

    #[test]
    fn errors_name_the_field_and_the_fix() {
        let e = |t: &str| CanOpenConfig::from_json(t, 3).unwrap_err().to_string();
        assert!(e(r#"{"bit_rate": 1000}"#).contains("at `bit_rate`"));
        assert!(e(r#"{"bitrate": 1000000}"#).contains("bitrate"));
        let m = e(r#"{"drives": [{"cable": 1}, {"cable": 2, "node": 200}]}"#);
        assert!(
            m.contains("drives[1].node") && m.contains("1 to 127"),
            "{m}"
        );
        let m = e(r#"{"drives": [{"cable": 4}]}"#);
        assert!(m.contains("drives[0].cable") && m.contains("1 to 3"), "{m}");
        let m = e(r#"{"drives": [{"cable": 2, "node": 1}]}"#);
        assert!(m.contains("cables 1 and 2 both have node id 1"), "{m}");
        assert!(e(r#"{"tpdo": 5}"#).contains("at `tpdo`"));
        assert!(
            e(r#"{"heartbeat_ms": 100, "heartbeat_timeout_ms": 100}"#)
                .contains("heartbeat_timeout_ms")
        );
        assert!(e(r#"{"max_bus_load": 1.5}"#).contains("max_bus_load"));
        assert!(e(r#"{"drives": [{"cable": 1, "nod": 2}]}"#).contains("nod"));
    }

    /// The issue's numbers: 8 drives at 500 Hz are 17 frames, about 1.9 ms
    /// of the 2 ms cycle at 1 Mbit/s: refused; 200 Hz fits.
    #[test]
    fn bus_budget() {
        let c = CanOpenConfig::defaults(8);
        let b = c.budget(0.002);
        assert_eq!(b.frames, 17);
        // 16 × 115 + 55 = 1895 bits, plus 8 heartbeats of 65 bits every 50 ticks.
        assert!(
            (b.bits - (1895.0 + 8.0 * 65.0 / 50.0)).abs() < 1e-9,
            "{b:?}"
        );
        let m = c.check_budget(500.0).unwrap_err();
        assert!(m.contains("17 frames") && m.contains("--rate"), "{m}");
        assert!(c.check_budget(200.0).is_ok());
        assert!(CanOpenConfig::defaults(3).check_budget(500.0).is_ok());
    }
}
