//! The winches' link: one trait, a backend per medium.
//!
//! | `--transport` | backend | wire |
//! |---|---|---|
//! | `sim` | [`sim::SimTransport`] | in-process winch models |
//! | `serial:PATH[?baud=N]` | [`serial::SerialTransport`] | cspr framed protocol (`docs/protocol.md`) |
//! | `slcan:PATH[?baud=N]` | [`canopen::CanOpenTransport`] over [`slcan::SlcanBus`] | CANopen CiA 402 CSP over serial-line CAN |
//! | `socketcan:IFACE` | [`canopen::CanOpenTransport`] over [`socketcan::SocketCanBus`] | CANopen CiA 402 CSP on a Linux CAN interface |
//!
//! `start` and `finish` run outside the loop and may block (bounded by
//! timeouts); `send` and `poll` run on the tick path: they never allocate
//! and never block (writes that do not fit are reported, not waited for).

pub mod canopen;
pub mod port;
pub mod serial;
pub mod sim;
pub mod slcan;
pub mod socketcan;

use cspr_core::robot::MAX_CABLES;
use std::fmt;

/// Winch fault bits (serial protocol and CiA 402 mapping alike).
pub mod fault {
    /// The drive reports a fault (CiA 402 statusword bit 3).
    pub const DRIVE: u8 = 0x01;
    /// The commanded speed exceeded the winch limit.
    pub const OVERSPEED: u8 = 0x02;
    /// The commanded acceleration exceeded the winch limit.
    pub const OVERACCEL: u8 = 0x04;
    /// Following error: the winch could not track the command.
    pub const FOLLOWING: u8 = 0x08;
    /// A frame failed its CRC (reported by the winch).
    pub const CRC: u8 = 0x10;
    /// Heartbeat lost (CANopen) or drive not enabled.
    pub const NOT_READY: u8 = 0x20;
}

/// One tick's command to all winches.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Setpoint {
    /// Tick sequence number (1, 2, …); 0 is never sent.
    pub seq: u32,
    /// Trajectory time of this command [µs].
    pub t_us: u64,
    /// Flags: [`Setpoint::STOPPING`], [`Setpoint::FINAL`].
    pub flags: u8,
    pub n: u8,
    /// Winch positions [counts].
    pub position: [i32; MAX_CABLES],
    /// Velocity feed-forward [counts/s].
    pub velocity: [i32; MAX_CABLES],
}

impl Setpoint {
    /// The runner is executing a stop trajectory.
    pub const STOPPING: u8 = 0x01;
    /// Last command of the run.
    pub const FINAL: u8 = 0x02;

    pub fn zero(n: usize) -> Setpoint {
        Setpoint {
            seq: 0,
            t_us: 0,
            flags: 0,
            n: n as u8,
            position: [0; MAX_CABLES],
            velocity: [0; MAX_CABLES],
        }
    }
}

/// What the winches last reported.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Feedback {
    /// Highest setpoint sequence number acknowledged (0: none yet).
    pub ack_seq: u32,
    /// Replies received in total.
    pub replies: u64,
    /// Replies rejected (CRC, framing, or a STATUS whose winch count or
    /// sequence disagrees: see [`ReplyError`]).
    pub bad_replies: u64,
    /// Why the last rejected reply was rejected.
    pub last_error: Option<ReplyError>,
    pub n: u8,
    /// Reported positions [counts].
    pub position: [i32; MAX_CABLES],
    /// Reported fault bits ([`fault`]) per winch.
    pub faults: [u8; MAX_CABLES],
}

impl Feedback {
    pub fn new(n: usize) -> Feedback {
        Feedback {
            ack_seq: 0,
            replies: 0,
            bad_replies: 0,
            last_error: None,
            n: n as u8,
            position: [0; MAX_CABLES],
            faults: [0; MAX_CABLES],
        }
    }

    /// The first winch (numbered from 1) reporting a fault, with its bits.
    pub fn first_fault(&self) -> Option<(usize, u8)> {
        self.faults[..self.n as usize]
            .iter()
            .position(|&f| f != 0)
            .map(|j| (j + 1, self.faults[j]))
    }
}

/// Why a reply was rejected (no heap data: built on the tick path).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReplyError {
    /// Not a valid frame: COBS, CRC, version, type or payload length.
    Frame(crate::protocol::frame::FrameError),
    /// A STATUS for `got` winches where `expected` are driven.
    WinchCount { got: u8, expected: u8 },
    /// A STATUS acknowledging a sequence never sent (`ack_seq > last_sent`)
    /// or older than one already acknowledged (`ack_seq < last_acked`).
    Sequence {
        ack_seq: u32,
        last_sent: u32,
        last_acked: u32,
    },
    /// A STATUS acknowledging `ack_seq` whose `t_us` is not the one sent
    /// with that setpoint.
    Echo {
        ack_seq: u32,
        t_us: u64,
        sent_us: u64,
    },
    /// A message of this type, which the winches never send.
    Unexpected(u8),
}

impl fmt::Display for ReplyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use crate::protocol::frame::FrameError as E;
        match self {
            ReplyError::Frame(E::Framing) => {
                write!(f, "a frame that is not valid COBS or too long")
            }
            ReplyError::Frame(E::Crc) => write!(f, "a frame failing its CRC"),
            ReplyError::Frame(E::Version(v)) => {
                write!(
                    f,
                    "a frame of protocol version {v} (this host speaks {})",
                    crate::protocol::frame::VERSION
                )
            }
            ReplyError::Frame(E::UnknownType(t)) => write!(f, "a frame of unknown type {t:#04x}"),
            ReplyError::Frame(E::Length) => {
                write!(
                    f,
                    "a frame whose payload length does not match its type and winch count"
                )
            }
            ReplyError::WinchCount { got, expected } => {
                write!(f, "a STATUS for {got} winches where {expected} are driven")
            }
            ReplyError::Sequence {
                ack_seq,
                last_sent,
                last_acked,
            } => {
                if ack_seq > last_sent {
                    write!(
                        f,
                        "a STATUS acknowledging setpoint {ack_seq}, never sent (last sent {last_sent})"
                    )
                } else {
                    write!(
                        f,
                        "a STATUS acknowledging setpoint {ack_seq}, older than the acknowledged {last_acked}"
                    )
                }
            }
            ReplyError::Echo {
                ack_seq,
                t_us,
                sent_us,
            } => write!(
                f,
                "a STATUS acknowledging setpoint {ack_seq} with t_us {t_us}, but it was sent with t_us {sent_us}"
            ),
            ReplyError::Unexpected(t) => {
                write!(f, "a message of type {t:#04x}, which winches do not send")
            }
        }
    }
}

/// A link failure on the tick path (no heap data).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinkError {
    /// The other side is gone (hang-up, EIO, closed socket).
    Closed,
    /// The write did not fit into the OS buffer; the frame was dropped.
    Busy,
    /// Another IO error.
    Io(std::io::ErrorKind),
}

impl fmt::Display for LinkError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LinkError::Closed => write!(f, "link closed by the other side"),
            LinkError::Busy => write!(f, "link busy: a frame did not fit and was dropped"),
            LinkError::Io(k) => write!(f, "link IO error: {k}"),
        }
    }
}

impl LinkError {
    pub fn from_io(e: &std::io::Error) -> LinkError {
        use std::io::ErrorKind as K;
        match e.kind() {
            K::WouldBlock | K::TimedOut => LinkError::Busy,
            K::BrokenPipe | K::UnexpectedEof | K::ConnectionReset | K::NotConnected => {
                LinkError::Closed
            }
            // A pty whose other side closed reports EIO.
            _ if e.raw_os_error() == Some(libc::EIO) => LinkError::Closed,
            k => LinkError::Io(k),
        }
    }
}

/// A failure outside the loop (opening, start-up), with a message for the user.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct StartError(pub String);

/// The winches' link.
pub trait Transport: Send {
    /// Short name for messages and logs.
    fn name(&self) -> &'static str;
    /// Bring the link and the drives up (may block, bounded). Returns the
    /// drives' current positions when the medium reports them.
    fn start(&mut self) -> Result<Option<[i32; MAX_CABLES]>, StartError>;
    /// Tick path: send one setpoint without blocking.
    fn send(&mut self, sp: &Setpoint) -> Result<(), LinkError>;
    /// Tick path: take in whatever replies have arrived, without blocking.
    fn poll(&mut self, fb: &mut Feedback) -> Result<(), LinkError>;
    /// After the loop: flush and close (may block, bounded).
    fn finish(&mut self) -> Result<(), StartError>;
}

/// A parsed `--transport` argument.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TransportSpec {
    Sim,
    Serial { path: String, baud: u32 },
    Slcan { path: String, baud: u32 },
    SocketCan { iface: String },
}

/// Default serial line rate (ignored by pseudo-terminals).
pub const DEFAULT_BAUD: u32 = 1_000_000;

impl std::str::FromStr for TransportSpec {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let usage = "use `sim`, `serial:PATH[?baud=N]`, `slcan:PATH[?baud=N]` or `socketcan:IFACE`";
        let (kind, rest) = s.split_once(':').unwrap_or((s, ""));
        let (path, query) = rest.split_once('?').unwrap_or((rest, ""));
        let mut baud = DEFAULT_BAUD;
        for kv in query.split('&').filter(|q| !q.is_empty()) {
            match kv.split_once('=') {
                Some(("baud", v)) => {
                    baud = v.parse().ok().filter(|b| *b > 0).ok_or_else(|| {
                        format!("bad baud rate `{v}` in `{s}`: give a positive integer")
                    })?
                }
                _ => {
                    return Err(format!(
                        "unknown option `{kv}` in `{s}`: only `baud=N` is known"
                    ));
                }
            }
        }
        let need_path = |what: &str| {
            if path.is_empty() {
                Err(format!("`{kind}:` needs {what}; {usage}"))
            } else {
                Ok(path.to_string())
            }
        };
        match kind {
            "sim" if rest.is_empty() => Ok(TransportSpec::Sim),
            "serial" => Ok(TransportSpec::Serial {
                path: need_path("a device path such as /dev/ttyUSB0")?,
                baud,
            }),
            "slcan" => Ok(TransportSpec::Slcan {
                path: need_path("the adapter's device path such as /dev/ttyACM0")?,
                baud,
            }),
            "socketcan" if query.is_empty() => Ok(TransportSpec::SocketCan {
                iface: need_path("an interface name such as can0")?,
            }),
            _ => Err(format!("unknown transport `{s}`; {usage}")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transport_specs_parse() {
        assert_eq!("sim".parse::<TransportSpec>().unwrap(), TransportSpec::Sim);
        assert_eq!(
            "serial:/dev/pts/3?baud=115200"
                .parse::<TransportSpec>()
                .unwrap(),
            TransportSpec::Serial {
                path: "/dev/pts/3".into(),
                baud: 115200
            }
        );
        assert_eq!(
            "socketcan:can0".parse::<TransportSpec>().unwrap(),
            TransportSpec::SocketCan {
                iface: "can0".into()
            }
        );
        assert!("serial:".parse::<TransportSpec>().is_err());
        assert!("serial:/dev/x?bad=1".parse::<TransportSpec>().is_err());
        assert!("usb:/dev/x".parse::<TransportSpec>().is_err());
    }
}
