//! `socketcan:IFACE`: a Linux CAN interface (raw `CAN_RAW` socket) as a
//! [`CanBus`]. Compiled on Linux; the build machines have no CAN kernel
//! support, so only its error path is tested here.

use super::canopen::CanBus;
use super::{LinkError, StartError};
use crate::protocol::slcan::CanFrame;

/// A SocketCAN interface.
#[derive(Debug)]
pub struct SocketCanBus {
    iface: String,
    #[cfg(target_os = "linux")]
    socket: crate::sys::CanSocket,
}

impl SocketCanBus {
    #[cfg(target_os = "linux")]
    pub fn open(iface: &str) -> Result<SocketCanBus, StartError> {
        let socket = crate::sys::CanSocket::open(iface).map_err(|e| {
            StartError(format!(
                "opening CAN interface {iface}: {e} (is the interface up? `ip link set {iface} up type can bitrate 1000000`)"
            ))
        })?;
        Ok(SocketCanBus {
            iface: iface.into(),
            socket,
        })
    }

    #[cfg(not(target_os = "linux"))]
    pub fn open(iface: &str) -> Result<SocketCanBus, StartError> {
        Err(StartError(format!(
            "SocketCAN ({iface}) is only available on Linux; use `slcan:PATH`"
        )))
    }
}

#[cfg(target_os = "linux")]
impl CanBus for SocketCanBus {
    fn name(&self) -> &'static str {
        "socketcan"
    }

    /// The interface and its bit rate are configured by the OS (`ip link
    /// set IFACE up type can bitrate N`, N = `bit_rate` of `--canopen`);
    /// nothing to do.
    fn open_bus(&mut self, _bit_rate: u32) -> Result<(), StartError> {
        Ok(())
    }

    #[inline]
    fn send(&mut self, f: &CanFrame) -> Result<(), LinkError> {
        match self.socket.send(f.id, f.payload()) {
            Ok(true) => Ok(()),
            Ok(false) => Err(LinkError::Busy),
            Err(e) => Err(LinkError::from_io(&e)),
        }
    }

    #[inline]
    fn recv(&mut self, on: &mut dyn FnMut(CanFrame)) -> Result<(), LinkError> {
        loop {
            match self.socket.recv() {
                Ok(Some((id, len, data))) => on(CanFrame::new(id, &data[..len as usize])),
                Ok(None) => return Ok(()),
                Err(e) => return Err(LinkError::from_io(&e)),
            }
        }
    }

    fn close_bus(&mut self) -> Result<(), StartError> {
        let _ = &self.iface;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// No CAN interface exists on the build machines: opening one fails
    /// with a message that names it.
    #[test]
    fn missing_interface_is_a_clear_error() {
        let e = SocketCanBus::open("nocan9").unwrap_err();
        assert!(e.0.contains("nocan9"), "{e}");
    }
}
