//! `sim`: in-process simulated winches for dry runs and tests (speed and
//! acceleration limits, position feedback, optional injected faults).

use super::{Feedback, LinkError, Setpoint, StartError, Transport};
use crate::drive::Drive;
use crate::transport::fault;
use cspr_core::robot::MAX_CABLES;

/// Faults to inject into a simulated run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SimFaults {
    /// Report a drive fault on this winch (numbered from 1) from this setpoint on.
    pub drive_fault_at: Option<(u32, usize)>,
    /// Close the link when this setpoint arrives.
    pub drop_link_at: Option<u32>,
    /// Stop acknowledging from this setpoint on (the link stays up).
    pub silent_from: Option<u32>,
    /// This winch (numbered from 1) stops moving from this setpoint on,
    /// silently: it keeps acknowledging, reports its stuck position, no fault bit.
    pub stall_at: Option<(u32, usize)>,
    /// The link is full for setpoints `from..to` (`send` answers
    /// [`LinkError::Busy`]: they never arrive), as when the winches stop
    /// reading for a while.
    pub busy: Option<(u32, u32)>,
}

/// Simulated winches driven once per setpoint.
#[derive(Debug, Clone)]
pub struct SimTransport {
    n: usize,
    period_s: f64,
    pub drives: [Drive; MAX_CABLES],
    last_seq: u32,
    ack_seq: u32,
    pub faults: SimFaults,
    closed: bool,
}

impl SimTransport {
    /// `n` drives at `initial` positions with limits in counts/s and counts/s².
    pub fn new(
        initial: &[i32],
        max_speed: &[f64],
        max_accel: &[f64],
        period_s: f64,
        faults: SimFaults,
    ) -> SimTransport {
        let mut drives = [Drive::new(0, f64::INFINITY, f64::INFINITY); MAX_CABLES];
        for (j, d) in drives.iter_mut().enumerate().take(initial.len()) {
            *d = Drive::new(initial[j], max_speed[j], max_accel[j]);
        }
        SimTransport {
            n: initial.len(),
            period_s,
            drives,
            last_seq: 0,
            ack_seq: 0,
            faults,
            closed: false,
        }
    }
}

impl Transport for SimTransport {
    fn name(&self) -> &'static str {
        "sim"
    }

    fn start(&mut self) -> Result<Option<[i32; MAX_CABLES]>, StartError> {
        let mut p = [0; MAX_CABLES];
        for (j, d) in self.drives.iter().enumerate().take(self.n) {
            p[j] = d.reported();
        }
        Ok(Some(p))
    }

    fn send(&mut self, sp: &Setpoint) -> Result<(), LinkError> {
        if self.closed || self.faults.drop_link_at.is_some_and(|s| sp.seq >= s) {
            self.closed = true;
            return Err(LinkError::Closed);
        }
        if self
            .faults
            .busy
            .is_some_and(|(from, to)| (from..to).contains(&sp.seq))
        {
            return Err(LinkError::Busy);
        }
        for j in 0..self.n {
            let stalled = self
                .faults
                .stall_at
                .is_some_and(|(seq, cable)| sp.seq >= seq && cable == j + 1);
            if !stalled {
                self.drives[j].step(sp.position[j], self.period_s);
            }
        }
        if let Some((seq, cable)) = self.faults.drive_fault_at
            && sp.seq >= seq
            && (1..=self.n).contains(&cable)
        {
            self.drives[cable - 1].faults |= fault::DRIVE;
        }
        self.last_seq = sp.seq;
        if self.faults.silent_from.is_none_or(|s| sp.seq < s) {
            self.ack_seq = sp.seq;
        }
        Ok(())
    }

    fn poll(&mut self, fb: &mut Feedback) -> Result<(), LinkError> {
        if self.closed {
            return Err(LinkError::Closed);
        }
        if self.ack_seq > fb.ack_seq {
            fb.ack_seq = self.ack_seq;
            fb.replies += 1;
            for j in 0..self.n {
                fb.position[j] = self.drives[j].reported();
                fb.faults[j] = self.drives[j].faults;
            }
        }
        Ok(())
    }

    fn finish(&mut self) -> Result<(), StartError> {
        Ok(())
    }
}
