//! `cspr run`'s preparation before anything moves: re-verification of the
//! plan, the lead-in from rest and the lead-out to rest, and the stop table
//! (a verified stop every 100 ms, on a lead-in every 500 ms), for the
//! 8-cable, the 6-DOF and the slowest planar examples (target: under 1 s
//! each). Nothing is cached across iterations.
//!
//! The planar horizontal rotation has a 47.5 s lead-in (and lead-out): its
//! stop table is about a hundred join blends from the lead-in. The 6-DOF
//! sequence and 19-point tilts have no join: every stop is a blend
//! straight to rest of several seconds, verified in full.
//!
//! The planar translation line has a 23 s lead-in (and lead-out): its
//! stops join the lead-out, so the stop table verifies short blends
//! instead of ~20 s stops to rest.
//!
//! The 8-cable stop table is bound by the max-margin LP of every sample
//! (tension_distribution), several seconds on a loaded 2-core machine:
//! its full preparation runs only with `CSPR_BENCH_8CABLE_FULL=1`; its
//! lead-in and lead-out always.

use criterion::{Criterion, criterion_group, criterion_main};
use cspr_rt::session::{self, Loaded};
use cspr_rt::supervisor::StopOptions;
use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

fn loaded(example: &str) -> Loaded {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("examples")
        .join(example);
    let text = std::fs::read_to_string(&path).unwrap();
    let spec = cspr_plan::spec::validate(&cspr_plan::spec::parse_json(&text).unwrap()).unwrap();
    let planned = cspr_plan::plan(&spec, example).unwrap();
    session::from_doc(planned.plan, None).unwrap()
}

fn prepare(c: &mut Criterion) {
    let mut g = c.benchmark_group("prepare");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(10));
    for (name, example) in [
        ("8cable_rigid_ellipse", "8cable-rigid-ellipse.json"),
        (
            "6dof_constant_orientation_ellipse",
            "6dof-constant-orientation-ellipse.json",
        ),
        ("6dof_tilt_combined", "6dof-tilt-combined.json"),
        ("6dof_sequence", "6dof-sequence.json"),
        ("6dof_19_point_tilts", "6dof-19-point-tilts.json"),
        ("planar_translation_line", "planar-translation-line.json"),
        (
            "planar_horizontal_rotation",
            "planar-horizontal-rotation.json",
        ),
    ] {
        let l = loaded(example);
        let full =
            !name.starts_with("8cable") || std::env::var_os("CSPR_BENCH_8CABLE_FULL").is_some();
        if full {
            g.bench_function(name, |b| {
                b.iter(|| black_box(session::prepare(&l, &StopOptions::default()).unwrap()))
            });
        }
        // The lead-in and lead-out alone (what `cspr plan` adds to report.json).
        g.bench_function(format!("{name}/rest_to_rest"), |b| {
            b.iter(|| black_box(session::rest_to_rest(&l, &StopOptions::default()).unwrap()))
        });
    }
    g.finish();
}

criterion_group!(benches, prepare);
criterion_main!(benches);
