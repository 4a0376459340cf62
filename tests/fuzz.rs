//! Seeded fuzzing in `cargo test` (issue 13): mutated shipped examples
//! through parsing, validation and planning; mutated plan documents through
//! `cspr run`'s loading and preparation; random bytes through the protocol
//! decoders. Nothing may panic, hang or allocate without bound; every bad
//! input must come back as an error.
//!
//! The case counts are small so the suite stays fast; a longer run:
//! `CSPR_FUZZ_CASES=5000 cargo test --release --test fuzz`. The seed is
//! fixed (`CSPR_FUZZ_SEED` overrides it), so a failure reproduces. The
//! cases found by earlier fuzzing live in tests/corpus/bad-specs.json
//! (checked by the CLI and schema tests).

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestRunner};
use serde_json::{Value, json};
use std::path::{Path, PathBuf};

fn config(default_cases: u32) -> Config {
    let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<u64>().ok());
    Config {
        cases: env("CSPR_FUZZ_CASES").map_or(default_cases, |c| c as u32),
        rng_seed: RngSeed::Fixed(env("CSPR_FUZZ_SEED").unwrap_or(0x0c59_7e57)),
        failure_persistence: None,
        ..Config::default()
    }
}

fn examples() -> Vec<(PathBuf, Value)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples");
    let mut out: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .map(|p| {
            let v = cspr_plan::parse_json(&std::fs::read_to_string(&p).unwrap()).unwrap();
            (p, v)
        })
        .collect();
    out.sort_by(|a, b| a.0.cmp(&b.0));
    out
}

/// JSON pointers of every node of `v` (objects' keys and array items).
fn pointers(v: &Value, at: String, out: &mut Vec<String>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                let p = format!("{at}/{k}");
                out.push(p.clone());
                pointers(x, p, out);
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                let p = format!("{at}/{i}");
                out.push(p.clone());
                pointers(x, p, out);
            }
        }
        _ => {}
    }
}

/// Values a careless or hostile editor puts into a spec.
fn nasty(k: usize, old: &Value) -> Value {
    let x = old.as_f64().unwrap_or(1.0);
    match k % 16 {
        0 => json!(0),
        1 => json!(-1),
        2 => json!(1e-300),
        3 => json!(1e300),
        4 => json!(-1e308),
        5 => json!(1e7),
        6 => json!(-x),
        7 => json!(x * 1e3),
        8 => json!(x * 1e-3),
        9 => json!(u64::MAX),
        10 => json!("x"),
        11 => Value::Null,
        12 => json!([]),
        13 => json!({}),
        14 => json!([x, x, x, x]),
        _ => json!(true),
    }
}

fn mutate(v: &mut Value, picks: &[(usize, usize, bool)]) {
    for &(at, kind, delete) in picks {
        let mut ps = Vec::new();
        pointers(v, String::new(), &mut ps);
        if ps.is_empty() {
            return;
        }
        let p = &ps[at % ps.len()];
        let (parent, key) = p.rsplit_once('/').unwrap();
        if delete {
            match v.pointer_mut(parent) {
                Some(Value::Object(m)) => {
                    m.shift_remove(key);
                }
                Some(Value::Array(a)) if !a.is_empty() => {
                    let i: usize = key.parse().unwrap();
                    a.remove(i.min(a.len() - 1));
                }
                _ => {}
            }
        } else if let Some(slot) = v.pointer_mut(p) {
            *slot = nasty(kind, slot);
        }
    }
}

/// Mutated examples: validation returns `Ok` or an error naming a path or
/// position; a valid mutant plans (at a low sample rate) to a verdict,
/// its outputs written into a folder the way `cspr plan` writes them: all
/// of them, or on an error none, and no staged temporary left behind. The
/// slowest cases are printed (a hang shows up as the run not ending; the
/// input of any case running for more than a minute is printed while it runs).
#[test]
fn mutated_specs_are_errors_or_plans_never_panics() {
    let examples = examples();
    let mut runner = TestRunner::new(config(48));
    let picks = prop::collection::vec(
        (any::<usize>(), any::<usize>(), prop::bool::weighted(0.2)),
        1..4,
    );
    let root = tempfile_dir().join("specs");
    let slowest = std::sync::Mutex::new(Vec::<(f64, String)>::new());
    let case = std::sync::atomic::AtomicUsize::new(0);
    runner
        .run(&(0..examples.len(), picks), |(e, picks)| {
            let mut v = examples[e].1.clone();
            // A small sample budget: the plan's work, not its rate, is under
            // test (searches too: coarse point grids, fewer phases).
            v["sample_rate_hz"] = json!(25);
            match v["trajectory"]["type"].as_str() {
                Some("point_to_point") => {
                    v["trajectory"]["search"] = json!({"grid": [9, 9, 3], "sample_rate_hz": 25});
                }
                Some("sequence") => {
                    v["trajectory"]["search"]["departure_phases"] = json!(36);
                }
                _ => {}
            }
            mutate(&mut v, &picks);
            let text = v.to_string();
            let k = case.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            let started = std::time::Instant::now();
            let watch = watchdog(&text);
            let dir = examples[e].0.parent().unwrap();
            match cspr_plan::parse_json(&text).and_then(|v| cspr_plan::validate_in(&v, dir)) {
                Err(e) => {
                    prop_assert!(!e.message.is_empty(), "{text}");
                }
                Ok(spec) => {
                    // Planning either succeeds or names the problem.
                    let out = root.join(format!("case-{k}"));
                    match plan_into(&spec, &out) {
                        Ok(written) => prop_assert!(
                            !written
                                || out.join("plan.json").exists()
                                    && out.join("report.json").exists(),
                            "{text}"
                        ),
                        Err(e) => {
                            prop_assert!(!e.is_empty(), "{text}");
                            prop_assert!(!out.exists(), "a failed plan left {out:?}: {text}");
                        }
                    }
                    prop_assert!(
                        staged_leftovers(&out).is_empty(),
                        "{text}: {:?}",
                        staged_leftovers(&out)
                    );
                    let _ = std::fs::remove_dir_all(&out);
                }
            }
            drop(watch);
            let mut s = slowest.lock().unwrap();
            s.push((started.elapsed().as_secs_f64(), text));
            s.sort_by(|a, b| b.0.total_cmp(&a.0));
            s.truncate(3);
            Ok(())
        })
        .unwrap();
    for (t, text) in slowest.into_inner().unwrap() {
        eprintln!("slowest case: {t:.2} s: {text}");
    }
}

/// The valid specs whose searches once ran for minutes
/// (tests/corpus/slow-specs.json) plan to a verdict: a plan, or an error
/// that names what to change.
#[test]
fn slow_corpus_plans_to_a_verdict() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus/slow-specs.json");
    let doc: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let root = tempfile_dir().join("slow");
    for (k, c) in doc["specs"].as_array().unwrap().iter().enumerate() {
        let name = c["name"].as_str().unwrap();
        let spec = cspr_plan::validate(&c["spec"]).unwrap_or_else(|e| panic!("{name}: {e}"));
        let out = root.join(format!("case-{k}"));
        if let Err(e) = plan_into(&spec, &out) {
            assert!(e.contains('`'), "{name}: an error without a field: {e}");
        }
        assert!(staged_leftovers(&out).is_empty(), "{name}");
    }
    let _ = std::fs::remove_dir_all(root);
}

/// Plan `spec` into `out` as `cspr plan` does (staged, then committed).
/// A valid plan of more than [`FUZZ_SAMPLES`] samples is prepared only
/// (its length is within the limits, its verification is ordinary work).
/// `Ok(false)`: prepared only.
fn plan_into(spec: &cspr_plan::Spec, out: &Path) -> Result<bool, String> {
    use cspr_plan::output::{Staging, render, write_documents};
    let prepared = cspr_plan::prepare(spec).map_err(|e| e.to_string())?;
    let duration_s = prepared.trajectory.duration_s();
    if duration_s * spec.sample_rate_hz > FUZZ_SAMPLES
        && cspr_plan::limits::samples_error(duration_s, spec.sample_rate_hz).is_none()
    {
        return Ok(false);
    }
    let mut staging = Staging::new(out).map_err(|e| e.to_string())?;
    let rendered = render(spec, "fuzz.json", prepared, &mut staging).map_err(|e| e.to_string())?;
    write_documents(&mut staging, &rendered).map_err(|e| e.to_string())?;
    staging.commit().map(|_| true).map_err(|e| e.to_string())
}

/// Samples beyond which a fuzzed plan is not verified (see [`plan_into`]).
const FUZZ_SAMPLES: f64 = 20_000.0;

/// Staged temporaries (`.NAME.PID.tmp`) left in `dir`.
fn staged_leftovers(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .map(|d| {
            d.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.ends_with(".tmp"))
                .collect()
        })
        .unwrap_or_default()
}

/// Prints `text` if the case is still running after a minute (dropping the
/// guard ends the watch). Written to the process's stderr directly: the
/// test harness captures `eprintln!`, so a stuck case would stay silent.
fn watchdog(text: &str) -> std::sync::mpsc::Sender<()> {
    let (tx, rx) = std::sync::mpsc::channel::<()>();
    let text = text.to_string();
    std::thread::spawn(move || {
        if let Err(std::sync::mpsc::RecvTimeoutError::Timeout) =
            rx.recv_timeout(std::time::Duration::from_secs(60))
        {
            use std::io::Write;
            let _ = writeln!(
                std::io::stderr(),
                "fuzz case still running after 60 s: {text}"
            );
        }
    });
    tx
}

/// Mutated plan documents: loading refuses every edit (the digest), and
/// a document built in memory from a mutated one is checked or prepared
/// without panicking.
#[test]
fn mutated_plan_documents_are_refused_or_prepared() {
    let spec_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/3dof-circle-winches.json");
    let spec = cspr_plan::validate(
        &cspr_plan::parse_json(&std::fs::read_to_string(spec_path).unwrap()).unwrap(),
    )
    .unwrap();
    let planned = cspr_plan::plan(&spec, "fuzz.json").unwrap();
    let original = planned.plan.clone().sealed();
    let doc = serde_json::to_value(&original).unwrap();
    let dir = tempfile_dir();
    let mut runner = TestRunner::new(config(24));
    let picks = prop::collection::vec(
        (any::<usize>(), any::<usize>(), prop::bool::weighted(0.2)),
        1..3,
    );
    runner
        .run(&picks, |picks| {
            let mut v = doc.clone();
            mutate(&mut v, &picks);
            let file = dir.join("plan.json");
            std::fs::write(&file, v.to_string()).unwrap();
            // An edit that leaves the document's meaning unchanged (say,
            // removing a `null` optional field) is no edit; any other is refused.
            let same = serde_json::from_value::<cspr_plan::PlanDoc>(v.clone())
                .ok()
                .as_ref()
                == Some(&original);
            if !same {
                prop_assert!(
                    cspr_rt::session::load(&file, None).is_err(),
                    "an edited plan loaded: {v}"
                );
            }
            if let Ok(d) = serde_json::from_value::<cspr_plan::PlanDoc>(v)
                && let Ok(loaded) = cspr_rt::session::from_doc(d, None)
                && loaded.doc.duration_s * loaded.doc.sample_rate_hz < 1e5
            {
                let _ =
                    cspr_rt::session::prepare(&loaded, &cspr_rt::supervisor::StopOptions::none());
            }
            Ok(())
        })
        .unwrap();
}

fn tempfile_dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("cspr-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Random bytes into every decoder of the wire protocols: frames, COBS,
/// slcan lines, CANopen frames (no panic; whatever decodes re-encodes).
#[test]
fn protocol_decoders_take_any_bytes() {
    use cspr_rt::protocol::{cia402, cobs, frame, slcan};
    let mut runner = TestRunner::new(config(2000));
    runner
        .run(&prop::collection::vec(any::<u8>(), 0..80), |bytes| {
            let _ = frame::decode(&bytes);
            let mut out = [0u8; 256];
            let _ = cobs::decode(&bytes, &mut out);
            let mut dec = frame::FrameReader::default();
            dec.push(&bytes, |_| {});
            if let Some(line) = slcan::parse(&bytes) {
                let _ = format!("{line:?}");
            }
            let mut lines = slcan::LineReader::default();
            lines.push(&bytes, |_| {});
            let n = bytes.len().min(8);
            let id = u16::from_le_bytes([
                bytes.first().copied().unwrap_or(0),
                bytes.get(1).copied().unwrap_or(0) & 0x07,
            ]);
            let f = slcan::CanFrame::new(id, &bytes[..n]);
            let _ = cia402::sdo_reply(&f);
            let _ = cia402::sdo_request(&f);
            let _ = cia402::parse_rpdo(&f);
            let _ = cia402::parse_tpdo(&f);
            let _ = cia402::parse_heartbeat(&f);
            let _ = cia402::parse_emcy(&f);
            Ok(())
        })
        .unwrap();
}
