//! The only module with `unsafe`: thin wrappers over the POSIX calls the
//! runner needs (libc), each checked and turned into `io::Result`.
//!
//! - `clock_gettime` / `clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)` for
//!   absolute deadlines (no drift), restarted on `EINTR`;
//! - `mlockall`, `sched_setscheduler(SCHED_FIFO)`, `sched_setaffinity` for
//!   `--realtime`;
//! - `sigaction` for SIGINT/SIGTERM (the handler only stores the signal
//!   number in an atomic);
//! - `fcntl(O_NONBLOCK)` so transport writes never block the tick;
//! - raw CAN sockets for SocketCAN (Linux);
//! - `getrusage(RUSAGE_CHILDREN)` for the peak memory of child processes
//!   (the memory tests and benches of `cspr plan`).
#![allow(unsafe_code)]

use std::io;
use std::os::fd::RawFd;
use std::sync::atomic::{AtomicI32, Ordering};

fn check(rc: libc::c_int) -> io::Result<()> {
    if rc == -1 {
        Err(io::Error::last_os_error())
    } else {
        Ok(())
    }
}

/// The largest peak resident set size of this process's terminated and
/// waited-for children [bytes] (`getrusage(RUSAGE_CHILDREN).ru_maxrss`,
/// which Linux reports in KiB).
pub fn children_peak_rss_bytes() -> io::Result<u64> {
    // SAFETY: `getrusage` only writes the `rusage` we pass.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    check(unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut usage) })?;
    Ok(usage.ru_maxrss.max(0) as u64 * 1024)
}

/// CLOCK_MONOTONIC in nanoseconds.
#[inline]
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC always exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Sleep until CLOCK_MONOTONIC reaches `deadline_ns` (absolute), resuming
/// after signals (`EINTR`) with the same absolute deadline.
#[inline]
pub fn sleep_until_ns(deadline_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
    };
    loop {
        // SAFETY: `ts` is a valid timespec; the remaining-time pointer may be null with TIMER_ABSTIME.
        let rc = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &ts,
                std::ptr::null_mut(),
            )
        };
        // clock_nanosleep returns the error number instead of setting errno.
        if rc != libc::EINTR {
            return;
        }
    }
}

/// Lock all current and future pages in memory (no page faults on the tick).
pub fn lock_memory() -> io::Result<()> {
    // SAFETY: plain syscall with flag arguments.
    check(unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) })
}

/// Run the calling thread under SCHED_FIFO at `priority` (1–99).
pub fn set_fifo_priority(priority: i32) -> io::Result<()> {
    let param = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: `param` is valid for the call; pid 0 is the calling thread.
    check(unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) })
}

/// Pin the calling thread to one CPU.
pub fn pin_to_cpu(cpu: usize) -> io::Result<()> {
    if cpu >= libc::CPU_SETSIZE as usize {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("CPU {cpu} is out of range"),
        ));
    }
    // SAFETY: cpu_set_t is plain data; zeroed is the empty set; CPU_SET is
    // bounds-checked above; pid 0 is the calling thread.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(cpu, &mut set);
        check(libc::sched_setaffinity(
            0,
            std::mem::size_of::<libc::cpu_set_t>(),
            &set,
        ))
    }
}

static STOP_SIGNAL: AtomicI32 = AtomicI32::new(0);

extern "C" fn on_stop_signal(sig: libc::c_int) {
    // Async-signal-safe: a single atomic store.
    STOP_SIGNAL.store(sig, Ordering::SeqCst);
}

/// Route SIGINT and SIGTERM to an atomic flag read by [`stop_signal`].
pub fn install_stop_handler() -> io::Result<()> {
    for sig in [libc::SIGINT, libc::SIGTERM] {
        // SAFETY: the sigaction struct is zero-initialised then filled; the
        // handler is an `extern "C"` fn that only performs an atomic store.
        unsafe {
            let mut sa: libc::sigaction = std::mem::zeroed();
            sa.sa_sigaction = on_stop_signal as *const () as libc::sighandler_t;
            sa.sa_flags = libc::SA_RESTART;
            libc::sigemptyset(&mut sa.sa_mask);
            check(libc::sigaction(sig, &sa, std::ptr::null_mut()))?;
        }
    }
    Ok(())
}

/// The stop signal received so far (`SIGINT`, `SIGTERM`), if any.
#[inline]
pub fn stop_signal() -> Option<i32> {
    match STOP_SIGNAL.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// Put a file descriptor into non-blocking mode.
pub fn set_nonblocking(fd: RawFd) -> io::Result<()> {
    // SAFETY: fcntl on a descriptor the caller owns; flags are read then written back.
    unsafe {
        let flags = libc::fcntl(fd, libc::F_GETFL);
        if flags == -1 {
            return Err(io::Error::last_os_error());
        }
        check(libc::fcntl(fd, libc::F_SETFL, flags | libc::O_NONBLOCK))
    }
}

/// `read(2)` into `buf`; `Ok(0)` is end of file. Errors carry only the OS
/// code (no allocation), `EAGAIN` as `WouldBlock`.
#[inline]
pub fn read_fd(fd: RawFd, buf: &mut [u8]) -> io::Result<usize> {
    // SAFETY: reads at most `buf.len()` bytes into a valid, writable buffer.
    let n = unsafe { libc::read(fd, buf.as_mut_ptr() as *mut libc::c_void, buf.len()) };
    if n < 0 {
        Err(io::Error::last_os_error())
    } else {
        Ok(n as usize)
    }
}

/// `write(2)` from `buf`; may write fewer bytes than given.
#[inline]
pub fn write_fd(fd: RawFd, buf: &[u8]) -> io::Result<usize> {
    // SAFETY: writes at most `buf.len()` bytes from a valid buffer.
    let n = unsafe { libc::write(fd, buf.as_ptr() as *const libc::c_void, buf.len()) };
    if n < 0 {
        Err(io::Error::last_os_error())
    } else {
        Ok(n as usize)
    }
}

/// Raw SocketCAN (Linux): an owned `CAN_RAW` socket bound to an interface.
#[cfg(target_os = "linux")]
#[derive(Debug)]
pub struct CanSocket {
    fd: std::os::fd::OwnedFd,
}

#[cfg(target_os = "linux")]
impl CanSocket {
    /// Open a non-blocking raw CAN socket on `iface` (e.g. `can0`).
    pub fn open(iface: &str) -> io::Result<CanSocket> {
        use std::os::fd::FromRawFd;
        let name = std::ffi::CString::new(iface)
            .map_err(|_| io::Error::new(io::ErrorKind::InvalidInput, "interface name has a NUL"))?;
        // SAFETY: `name` is a valid C string for the call.
        let index = unsafe { libc::if_nametoindex(name.as_ptr()) };
        if index == 0 {
            return Err(io::Error::last_os_error());
        }
        // SAFETY: plain syscall; the result is checked before use.
        let raw = unsafe {
            libc::socket(
                libc::PF_CAN,
                libc::SOCK_RAW | libc::SOCK_NONBLOCK | libc::SOCK_CLOEXEC,
                libc::CAN_RAW,
            )
        };
        if raw == -1 {
            return Err(io::Error::last_os_error());
        }
        // SAFETY: `raw` is a fresh descriptor we own.
        let fd = unsafe { std::os::fd::OwnedFd::from_raw_fd(raw) };
        // SAFETY: sockaddr_can is plain data; zeroed then filled; the length matches the struct.
        unsafe {
            let mut addr: libc::sockaddr_can = std::mem::zeroed();
            addr.can_family = libc::AF_CAN as libc::sa_family_t;
            addr.can_ifindex = index as libc::c_int;
            check(libc::bind(
                std::os::fd::AsRawFd::as_raw_fd(&fd),
                &addr as *const libc::sockaddr_can as *const libc::sockaddr,
                std::mem::size_of::<libc::sockaddr_can>() as libc::socklen_t,
            ))?;
        }
        Ok(CanSocket { fd })
    }

    /// Send one classic frame; `Ok(false)` when the socket buffer is full.
    pub fn send(&self, id: u16, data: &[u8]) -> io::Result<bool> {
        // SAFETY: can_frame is plain data; zeroed then filled within bounds (data ≤ 8).
        let mut frame: libc::can_frame = unsafe { std::mem::zeroed() };
        let len = data.len().min(8);
        frame.can_id = u32::from(id);
        frame.can_dlc = len as u8;
        frame.data[..len].copy_from_slice(&data[..len]);
        // SAFETY: writes exactly one can_frame from a valid buffer.
        let n = unsafe {
            libc::write(
                std::os::fd::AsRawFd::as_raw_fd(&self.fd),
                &frame as *const libc::can_frame as *const libc::c_void,
                std::mem::size_of::<libc::can_frame>(),
            )
        };
        if n < 0 {
            let e = io::Error::last_os_error();
            return if e.kind() == io::ErrorKind::WouldBlock {
                Ok(false)
            } else {
                Err(e)
            };
        }
        Ok(true)
    }

    /// Receive one classic frame if one is waiting: `(id, dlc, data)`.
    pub fn recv(&self) -> io::Result<Option<(u16, u8, [u8; 8])>> {
        // SAFETY: can_frame is plain data.
        let mut frame: libc::can_frame = unsafe { std::mem::zeroed() };
        // SAFETY: reads at most one can_frame into a valid, writable buffer.
        let n = unsafe {
            libc::read(
                std::os::fd::AsRawFd::as_raw_fd(&self.fd),
                &mut frame as *mut libc::can_frame as *mut libc::c_void,
                std::mem::size_of::<libc::can_frame>(),
            )
        };
        if n < 0 {
            let e = io::Error::last_os_error();
            return if e.kind() == io::ErrorKind::WouldBlock {
                Ok(None)
            } else {
                Err(e)
            };
        }
        Ok(Some((
            (frame.can_id & libc::CAN_SFF_MASK) as u16,
            frame.can_dlc.min(8),
            frame.data,
        )))
    }
}
