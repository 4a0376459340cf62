//! Lateness of the real-time loop at 1 kHz against `winch-sim`'s emulator
//! on a pseudo-terminal (serial protocol, replies read every tick), compared
//! in the same process with a naive loop that sleeps one period
//! (`thread::sleep(period)`) between ticks. Lateness is measured against
//! the ideal schedule `t₀ + k·P` for both; the naive loop also drifts.
//!
//! `cargo bench --bench rt_lateness` (60 s per loop; `CSPR_LATENESS_S=10`
//! for a shorter run; `CSPR_LATENESS_RT=1` to run both loops under
//! SCHED_FIFO with memory locked, which needs the rights). The numbers are
//! reported, never asserted: these machines are shared and noisy.

use cspr_core::trajectory::Rest;
use cspr_rt::clock::MonotonicClock;
use cspr_rt::emulator::{self, Emulator, Protocol};
use cspr_rt::program::Program;
use cspr_rt::runner::{self, RunConfig};
use cspr_rt::stats::TimingStats;
use cspr_rt::sys;
use cspr_rt::transport::serial::SerialTransport;
use cspr_rt::transport::{Feedback, Setpoint, Transport};
use std::sync::Arc;
use std::time::Duration;

const RATE_HZ: f64 = 1000.0;

fn program(duration_s: f64) -> Program {
    let robot = cspr_core::Robot::laval_3dof();
    let rest = cspr_core::Pose::at(nalgebra::Vector3::new(0.0, 0.0, -1.2));
    Program {
        winches: vec![cspr_core::winch::WinchModel::ideal(); 3],
        main: Arc::new(Rest {
            pose: rest,
            duration_s,
        }),
        stops: vec![],
        stops_end_s: duration_s,
        rest,
        robot,
        plan_start_s: 0.0,
        plan_end_s: duration_s,
    }
}

fn emulator() -> (
    String,
    std::thread::JoinHandle<Result<emulator::End, String>>,
) {
    let emu = Emulator::open(emulator::Options::new(Protocol::Serial, 3)).expect("pty");
    let path = emu.path().to_string();
    (path, std::thread::spawn(move || emu.run()))
}

fn naive(p: &Program, transport: &mut dyn Transport, ticks: u64) -> TimingStats {
    let period = Duration::from_secs_f64(1.0 / RATE_HZ);
    let period_ns = period.as_nanos() as u64;
    let mut stats = TimingStats::default();
    let mut sp = Setpoint::zero(3);
    let mut fb = Feedback::new(3);
    let t0 = sys::monotonic_ns() + period_ns;
    std::thread::sleep(period);
    for k in 1..=ticks {
        let woke = sys::monotonic_ns();
        let late = woke.saturating_sub(t0 + (k - 1) * period_ns);
        stats.ticks += 1;
        stats.lateness.record(late);
        if late >= period_ns {
            stats.deadline_misses += 1;
        }
        sp.seq = k as u32;
        runner::command(p, &*p.main, (k - 1) as f64 / RATE_HZ, &mut sp);
        let _ = transport.send(&sp);
        let _ = transport.poll(&mut fb);
        stats.compute.record(sys::monotonic_ns() - woke);
        std::thread::sleep(period);
    }
    stats
}

fn main() {
    if std::env::args().any(|a| a == "--list") {
        return; // `cargo bench -- --list` / `cargo test --benches`
    }
    let seconds: f64 = std::env::var("CSPR_LATENESS_S")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(60.0);
    if std::env::var("CSPR_LATENESS_RT").is_ok_and(|v| v == "1") {
        sys::lock_memory().expect("mlockall (needs CAP_IPC_LOCK)");
        sys::set_fifo_priority(80).expect("SCHED_FIFO (needs CAP_SYS_NICE)");
        println!("SCHED_FIFO 80, memory locked");
    }
    let p = program(seconds);
    let (path, _server) = emulator();
    let mut serial = SerialTransport::open(&path, 1_000_000, 3).expect("open pty");
    serial.start().expect("emulator answers");
    let cfg = RunConfig {
        rate_hz: RATE_HZ,
        max_misses: 64,
        miss_window_s: 1e-9,
        ack_timeout_s: 1e9,
        ..RunConfig::default()
    };
    println!("{seconds} s at {RATE_HZ} Hz against the emulator on {path}");
    let r = runner::run(&p, &cfg, &mut MonotonicClock, &mut serial, None, || None);
    println!(
        "runner (clock_nanosleep TIMER_ABSTIME): {}",
        r.stats.summary()
    );
    let n = r.stats.ticks;
    let s = naive(&p, &mut serial, n);
    let drift_ms = s.lateness.max() as f64 / 1e6;
    println!("naive (thread::sleep(period)):          {}", s.summary());
    println!("naive loop drift after {n} ticks: ≈ {drift_ms:.1} ms behind the schedule");
    let _ = serial.finish();
}
