//! `cspr plan` in bounded memory (issue 13): the samples are streamed to
//! staged files while they are verified, so peak memory does not grow with
//! the plan's length, and a plan too long to verify is a clear limit error.
//!
//! - `a_long_plan_streams_in_flat_memory`: 400,000 samples (the old
//!   in-memory outputs took ~900 B per sample: 360 MB) under 100 MB;
//! - `cycles_100000_is_a_clear_limit_error`: a shipped example with
//!   `cycles: 100000` exits 1 naming the limit and the fix, writing nothing;
//! - `one_hour_6dof_plan_peaks_under_100_mb` (ignored: run it in release,
//!   `cargo test --release -p cspr-cli --test memory -- --ignored --nocapture`):
//!   `benches/one-hour-6dof.json`, 3.6 million samples, prints its time and
//!   peak memory.
//!
//! Peak memory is the child's `ru_maxrss` (`getrusage(RUSAGE_CHILDREN)`):
//! each test here runs at most one `cspr plan` child that gets that big.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

const LIMIT_BYTES: u64 = 100 * 1024 * 1024;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Run `cspr plan` on `spec` into a fresh folder; (exit code, stderr,
/// seconds, the folder).
fn plan(spec: &Path) -> (i32, String, f64, tempfile::TempDir) {
    let out = tempfile::tempdir().unwrap();
    let start = std::time::Instant::now();
    let o = Command::new(env!("CARGO_BIN_EXE_cspr"))
        .args(["plan", "-q", "-o"])
        .arg(out.path())
        .arg(spec)
        .output()
        .unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stderr).into_owned(),
        start.elapsed().as_secs_f64(),
        out,
    )
}

fn with_cycles(example: &str, cycles: f64, dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(root().join("examples").join(example)).unwrap();
    let mut v: Value = serde_json::from_str(&text).unwrap();
    v["trajectory"]["cycles"] = cycles.into();
    let path = dir.join(example);
    std::fs::write(&path, v.to_string()).unwrap();
    path
}

#[test]
fn a_long_plan_streams_in_flat_memory() {
    let dir = tempfile::tempdir().unwrap();
    // 3dof-horizontal-line: T = 2π/2.8592 s; 182 cycles ≈ 400 s at 1 kHz.
    let spec = with_cycles("3dof-horizontal-line.json", 182.0, dir.path());
    let (code, stderr, _, out) = plan(&spec);
    assert_eq!(code, 0, "{stderr}");
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(out.path().join("report.json")).unwrap())
            .unwrap();
    let samples = report["samples"].as_u64().unwrap();
    assert!(samples > 390_000, "{samples}");
    let rows = std::fs::read_to_string(out.path().join("trajectory.csv"))
        .unwrap()
        .lines()
        .count() as u64;
    assert_eq!(rows, samples + 1, "every sample streamed, and the header");
    let peak = cspr_rt::sys::children_peak_rss_bytes().unwrap();
    assert!(
        peak < LIMIT_BYTES,
        "peak {:.1} MB for {samples} samples",
        peak as f64 / 1e6
    );
}

#[test]
fn cycles_100000_is_a_clear_limit_error() {
    let dir = tempfile::tempdir().unwrap();
    let spec = with_cycles("3dof-elevated-ellipse.json", 100_000.0, dir.path());
    let (code, stderr, _, out) = plan(&spec);
    assert_eq!(code, 1, "{stderr}");
    assert!(
        stderr.contains("samples") && stderr.contains("sample_rate_hz"),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked") && !stderr.contains("memory allocation"));
    assert_eq!(
        std::fs::read_dir(out.path()).unwrap().count(),
        0,
        "nothing written"
    );
}

#[test]
#[ignore = "3.6 million samples: run in release (see the module doc)"]
fn one_hour_6dof_plan_peaks_under_100_mb() {
    let spec = root().join("benches/one-hour-6dof.json");
    let (code, stderr, seconds, out) = plan(&spec);
    assert_eq!(code, 0, "{stderr}");
    let peak = cspr_rt::sys::children_peak_rss_bytes().unwrap();
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(out.path().join("report.json")).unwrap())
            .unwrap();
    let size = |f: &str| std::fs::metadata(out.path().join(f)).unwrap().len() as f64 / 1e6;
    println!(
        "one-hour 6-DOF plan: {} samples in {seconds:.1} s, peak memory {:.1} MB; trajectory.csv {:.0} MB, trajectory.mcap {:.0} MB",
        report["samples"],
        peak as f64 / 1e6,
        size("trajectory.csv"),
        size("trajectory.mcap"),
    );
    assert!(report["samples"].as_u64().unwrap() >= 3_600_000);
    assert!(peak < LIMIT_BYTES, "peak {:.1} MB", peak as f64 / 1e6);
}
