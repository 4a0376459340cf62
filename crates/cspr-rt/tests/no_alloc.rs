//! Nothing on the tick path allocates: a counting global allocator counts
//! the allocations made by the loop's thread while `runner::run` runs. The
//! only ones are the two timing histograms set up before the first tick, so
//! the count is the same for runs of any length, with or without a stop
//! (on a signal, a drive fault, a following error), with rest confirmed or
//! an alarm, on the simulated winches and through the serial transport to the
//! emulator on a pseudo-terminal.

mod support;

use cspr_core::trajectory::Rest;
use cspr_rt::clock::{MonotonicClock, SteppedClock};
use cspr_rt::emulator::{self, Emulator, Protocol};
use cspr_rt::log;
use cspr_rt::program::Program;
use cspr_rt::runner::{self, Outcome, RunConfig};
use cspr_rt::session;
use cspr_rt::transport::Transport;
use cspr_rt::transport::serial::SerialTransport;
use cspr_rt::transport::sim::{SimFaults, SimTransport};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

struct Counting;

static COUNT: AtomicU64 = AtomicU64::new(0);

thread_local! {
    static ARMED: Cell<bool> = const { Cell::new(false) };
}

#[allow(unsafe_code)]
// SAFETY: forwards to the system allocator; only adds a counter.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if ARMED.with(Cell::get) {
            COUNT.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if ARMED.with(Cell::get) {
            COUNT.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations made by this thread during `f`.
fn counted<T>(f: impl FnOnce() -> T) -> (T, u64) {
    let before = COUNT.load(Ordering::Relaxed);
    ARMED.with(|a| a.set(true));
    let r = f();
    ARMED.with(|a| a.set(false));
    (r, COUNT.load(Ordering::Relaxed) - before)
}

/// Allocations of one run on the simulated winches, stopping at `signal_at` calls.
fn sim_run(
    program: &Program,
    signal_at: Option<u64>,
    with_faults: SimFaults,
) -> (Outcome, u64, u64) {
    let n = program.n_cables();
    let (speed, accel) = session::count_limits(&program.winches);
    let mut t = SimTransport::new(
        &program.start_counts()[..n],
        &speed,
        &accel,
        1.0 / 250.0,
        with_faults,
    );
    let (mut tx, _rx) = log::ring(1 << 17);
    let cfg = RunConfig {
        rate_hz: 250.0,
        ..RunConfig::default()
    };
    // A deadline miss every 50 ticks (below the stop policy) covers that path too.
    let mut late = vec![0; 50];
    late[49] = 9_000_000;
    let mut clock = SteppedClock::new(late, 500);
    let mut calls = 0;
    let (r, allocs) = counted(|| {
        runner::run(program, &cfg, &mut clock, &mut t, Some(&mut tx), || {
            calls += 1;
            signal_at.filter(|&k| calls >= k).map(|_| libc::SIGINT)
        })
    });
    (r.outcome, r.stats.ticks, allocs)
}

#[test]
fn the_tick_path_does_not_allocate() {
    let p = support::program(0.5);
    // Setup of a run (two histograms), independent of its length.
    let (o1, ticks1, a1) = sim_run(&p, None, SimFaults::default());
    let (o2, ticks2, a2) = sim_run(&p, Some(700), SimFaults::default());
    let fault = SimFaults {
        drive_fault_at: Some((300, 1)),
        ..SimFaults::default()
    };
    let (o3, _, a3) = sim_run(&p, None, fault);
    // A silent stall: following error, stop, rest alarm.
    let stall = SimFaults {
        stall_at: Some((300, 2)),
        ..SimFaults::default()
    };
    let (o4, _, a4) = sim_run(&p, None, stall);
    assert!(matches!(
        o4,
        Outcome::StoppedOnFault(cspr_rt::log::StopReason::FollowingError(_))
    ));
    assert_eq!(a4, a1);
    assert_eq!(o1, Outcome::Completed);
    assert!(matches!(o2, Outcome::StoppedOnRequest(_)));
    assert!(matches!(o3, Outcome::StoppedOnFault(_)));
    assert!(ticks1 > 1000 && ticks2 > 500 && ticks1 != ticks2);
    assert!(a1 <= 2, "{a1} allocations in a run of {ticks1} ticks");
    assert_eq!((a1, a1), (a2, a3));

    // The serial transport: encoding, non-blocking writes and reads,
    // frame reassembly, against the emulator on a pty (its own thread).
    let emu = Emulator::open(emulator::Options {
        once: true,
        ..emulator::Options::new(Protocol::Serial, 3)
    })
    .unwrap();
    let path = emu.path().to_string();
    let server = std::thread::spawn(move || emu.run());
    let mut rest = p.clone();
    let home = rest.rest;
    rest.main = Arc::new(Rest {
        pose: home,
        duration_s: 0.4,
    });
    rest.stops.clear();
    let mut serial = SerialTransport::open(&path, 1_000_000, 3).unwrap();
    serial.start().unwrap();
    let (mut tx, _rx) = log::ring(1 << 12);
    let cfg = RunConfig {
        rate_hz: 1000.0,
        ack_timeout_s: 1.0,
        max_misses: 64,
        // Noisy machine: count misses, never stop on them.
        miss_window_s: 1e-9,
        ..RunConfig::default()
    };
    let (r, allocs) = counted(|| {
        runner::run(
            &rest,
            &cfg,
            &mut MonotonicClock,
            &mut serial,
            Some(&mut tx),
            || None,
        )
    });
    serial.finish().unwrap();
    assert_eq!(server.join().unwrap(), Ok(emulator::End::SessionEnded));
    assert_eq!(r.outcome, Outcome::Completed);
    // 400 ticks unless a loaded machine made the loop miss deadlines (the
    // schedule then shifts and the trajectory takes longer, never fewer ticks
    // than it has setpoints): the run must at least have streamed.
    assert!(r.stats.ticks > 100, "{}", r.stats.ticks);
    assert_eq!(allocs, a1, "serial run of {} ticks", r.stats.ticks);
}
