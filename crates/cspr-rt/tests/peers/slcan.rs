//! An slcan (LAWICEL ASCII) adapter with a CAN bus of CiA 402 drives behind
//! it: one pty = one adapter.
//!
//! Commands (each ends with `\r`; the answer is `\r` for OK, BEL `0x07` for
//! an error, as in the LAWICEL CAN232/CANUSB manual):
//! `Sn` (n = 0…8: 10k, 20k, 50k, 100k, 125k, 250k, 500k, 800k, 1M; only
//! while closed), `sxxyy` (BTR, only while closed), `O` (open; error if
//! open), `L` (listen only), `C` (close; error if closed), `V` → `V1013\r`,
//! `N` → `NCSPR\r`, `F` → `Fxx\r` status flags (open only; bit 7 bus error
//! when the bit rate disagrees with the bus), `Z0`/`Z1` timestamps (closed
//! only), `Mxxxxxxxx`/`mxxxxxxxx`/`X0`/`X1` accepted and ignored.
//! Frames: `tIIIL<data>`, `TIIIIIIIIL<data>`, `rIIIL`, `RIIIIIIIIL` (open
//! only) answered `z\r` / `Z\r` ([`TxAck`]), then put on the bus. Received
//! frames go to the host as `tIIIL<data>[TTTT]\r` while the channel is open.
//! With the adapter at another bit rate than the bus nothing gets through.

use super::cia402::{Drive, DriveOptions};
use super::pty::{Device, Peer};
use super::wire::{self, CanFrame};
use std::time::Duration;

/// Bit rates of `S0`…`S8` [bit/s].
pub const SLCAN_RATES: [u32; 9] = [
    10_000, 20_000, 50_000, 100_000, 125_000, 250_000, 500_000, 800_000, 1_000_000,
];

/// What the adapter answers to a transmitted frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TxAck {
    /// `z\r` (`Z\r` for extended), as LAWICEL documents.
    Z,
    /// `\r` only (some adapters).
    Cr,
}

/// Options of the adapter and its bus.
#[derive(Debug, Clone, PartialEq)]
pub struct BusOptions {
    pub drives: Vec<DriveOptions>,
    /// The bus's bit rate [bit/s]; the adapter must be set to it (`S8` = 1 Mbit/s).
    pub bitrate: u32,
    pub tx_ack: TxAck,
    /// The adapter is unplugged (the pty closed) after this many SYNCs from
    /// the host.
    pub unplug_after_syncs: Option<u64>,
}

impl BusOptions {
    /// `n` drives, node ids 1…n, factory settings, at 1 Mbit/s.
    pub fn drives(n: u8, each: impl Fn(u8) -> DriveOptions) -> Self {
        BusOptions {
            drives: (1..=n).map(each).collect(),
            bitrate: 1_000_000,
            tx_ack: TxAck::Z,
            unplug_after_syncs: None,
        }
    }
}

/// Which way a frame went through the adapter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dir {
    /// Host → bus.
    FromHost,
    /// Bus (a drive) → host.
    ToHost,
}

/// What the adapter saw.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct AdapterRecord {
    /// Every command line (frames excluded) with the time and whether it was OK.
    pub commands: Vec<(Duration, String, bool)>,
    /// Every frame on the bus (both directions) with its time.
    pub frames: Vec<(Duration, Dir, CanFrame)>,
    /// Frame lines the adapter could not parse, or sent while closed.
    pub rejected_lines: Vec<(Duration, String)>,
    pub opened: u32,
    pub closed: u32,
    /// SYNC frames (0x080, no data) from the host.
    pub host_syncs: u64,
}

impl AdapterRecord {
    /// Bus time of the frames between consecutive SYNCs from the host
    /// [s of worst-case stuffed bits at `bitrate`], one entry per interval.
    pub fn bus_time_per_sync_s(&self, bitrate: u32) -> Vec<f64> {
        let mut out = Vec::new();
        let mut acc: Option<u32> = None;
        for (_, dir, f) in &self.frames {
            if *dir == Dir::FromHost && f.id == 0x80 && f.len == 0 {
                if let Some(bits) = acc {
                    out.push(f64::from(bits) / f64::from(bitrate));
                }
                acc = Some(0);
            }
            if let Some(a) = acc.as_mut() {
                *a += f.bits_worst_case();
            }
        }
        out
    }
}

/// The adapter and its drives (sans-IO).
#[derive(Debug)]
pub struct Bus {
    pub options: BusOptions,
    pub drives: Vec<Drive>,
    pub record: AdapterRecord,
    open: bool,
    listen_only: bool,
    adapter_rate: Option<u32>,
    timestamps: bool,
    rx: Vec<u8>,
}

impl Bus {
    pub fn new(options: BusOptions) -> Self {
        Bus {
            drives: options.drives.iter().cloned().map(Drive::new).collect(),
            options,
            record: AdapterRecord::default(),
            open: false,
            listen_only: false,
            adapter_rate: None,
            timestamps: false,
            rx: Vec::new(),
        }
    }

    /// The drive with this node id.
    pub fn drive(&self, node: u8) -> &Drive {
        self.drives
            .iter()
            .find(|d| d.node() == node)
            .expect("no such node")
    }

    pub fn is_open(&self) -> bool {
        self.open
    }

    fn connected(&self) -> bool {
        self.open && self.adapter_rate == Some(self.options.bitrate)
    }

    /// Deliver frames produced by drives: to the other drives and the host.
    fn deliver(
        &mut self,
        mut frames: Vec<CanFrame>,
        from: Option<u8>,
        now: Duration,
        out: &mut Vec<u8>,
    ) {
        let mut hops = 0;
        while !frames.is_empty() && hops < 16 {
            hops += 1;
            let mut next = Vec::new();
            for f in frames {
                if self.connected() {
                    self.record.frames.push((now, Dir::ToHost, f));
                    let ts = self.timestamps.then_some((now.as_millis() % 60_000) as u16);
                    out.extend_from_slice(wire::slcan_line(&f, ts).as_bytes());
                }
                for d in &mut self.drives {
                    if Some(d.node()) != from {
                        d.on_frame(&f, now, &mut next);
                    }
                }
            }
            frames = next;
        }
    }

    fn host_frame(&mut self, f: CanFrame, now: Duration, out: &mut Vec<u8>) {
        self.record.frames.push((now, Dir::FromHost, f));
        if f.id == 0x80 && f.len == 0 && !f.extended && !f.rtr {
            self.record.host_syncs += 1;
        }
        for i in 0..self.drives.len() {
            let mut produced = Vec::new();
            self.drives[i].on_frame(&f, now, &mut produced);
            let node = self.drives[i].node();
            self.deliver(produced, Some(node), now, out);
        }
    }

    fn command(&mut self, line: &[u8], now: Duration, out: &mut Vec<u8>) {
        let text = String::from_utf8_lossy(line).into_owned();
        let Some(&c) = line.first() else {
            // An empty line: LAWICEL answers CR (used to flush).
            out.push(b'\r');
            return;
        };
        let mut reply: Option<String> = None;
        let ok = match c {
            b't' | b'T' | b'r' | b'R' => {
                let parsed = wire::parse_slcan_frame(line);
                match parsed {
                    Some(f) if self.open && !self.listen_only => {
                        let ack = match (self.options.tx_ack, f.extended) {
                            (TxAck::Z, false) => "z\r",
                            (TxAck::Z, true) => "Z\r",
                            (TxAck::Cr, _) => "\r",
                        };
                        out.extend_from_slice(ack.as_bytes());
                        if self.connected() {
                            self.host_frame(f, now, out);
                        }
                        return;
                    }
                    _ => {
                        self.record.rejected_lines.push((now, text));
                        out.push(0x07);
                        return;
                    }
                }
            }
            b'S' => {
                let n = (line.len() == 2)
                    .then(|| line[1].wrapping_sub(b'0') as usize)
                    .filter(|&n| n < SLCAN_RATES.len());
                match n {
                    Some(n) if !self.open => {
                        self.adapter_rate = Some(SLCAN_RATES[n]);
                        true
                    }
                    _ => false,
                }
            }
            b's' if line.len() == 5 && !self.open => {
                self.adapter_rate = Some(0);
                true
            }
            b'O' | b'L' if line.len() == 1 && !self.open && self.adapter_rate.is_some() => {
                self.open = true;
                self.listen_only = c == b'L';
                self.record.opened += 1;
                let mut boot = Vec::new();
                for d in &mut self.drives {
                    if d.options.boot_up_on_open {
                        d.boot_up(&mut boot);
                    }
                }
                out.push(b'\r');
                self.record.commands.push((now, text, true));
                self.deliver(boot, None, now, out);
                return;
            }
            b'C' if line.len() == 1 && self.open => {
                self.open = false;
                self.record.closed += 1;
                true
            }
            b'V' if line.len() == 1 => {
                reply = Some("V1013\r".into());
                true
            }
            b'N' if line.len() == 1 => {
                reply = Some("NCSPR\r".into());
                true
            }
            b'F' if line.len() == 1 && self.open => {
                let flags = if self.connected() { 0x00 } else { 0xA0 };
                reply = Some(format!("F{flags:02X}\r"));
                true
            }
            b'Z' if line.len() == 2 && !self.open && matches!(line[1], b'0' | b'1') => {
                self.timestamps = line[1] == b'1';
                true
            }
            b'M' | b'm' if line.len() == 9 => true,
            b'X' if line.len() == 2 => true,
            _ => false,
        };
        self.record.commands.push((now, text, ok));
        match (ok, reply) {
            (true, Some(r)) => out.extend_from_slice(r.as_bytes()),
            (true, None) => out.push(b'\r'),
            (false, _) => out.push(0x07),
        }
    }
}

impl Device for Bus {
    fn on_bytes(&mut self, bytes: &[u8], now: Duration, out: &mut Vec<u8>) {
        if self.hung_up() {
            return; // unplugged: the pty closes shortly
        }
        self.rx.extend_from_slice(bytes);
        for line in wire::take_lines(&mut self.rx) {
            self.command(&line, now, out);
        }
        if self.rx.len() > 64 {
            // No command is this long: garbage; answer it as an error.
            let junk = String::from_utf8_lossy(&self.rx).into_owned();
            self.record.rejected_lines.push((now, junk));
            self.rx.clear();
            out.push(0x07);
        }
    }

    fn hung_up(&self) -> bool {
        self.options
            .unplug_after_syncs
            .is_some_and(|n| self.record.host_syncs >= n)
    }

    fn poll(&mut self, now: Duration, out: &mut Vec<u8>) {
        for i in 0..self.drives.len() {
            let mut produced = Vec::new();
            self.drives[i].poll(now, &mut produced);
            let node = self.drives[i].node();
            self.deliver(produced, Some(node), now, out);
        }
    }
}

/// Start an slcan adapter with its drives on a new pty.
pub fn start(options: BusOptions) -> Peer<Bus> {
    Peer::spawn(Bus::new(options))
}
