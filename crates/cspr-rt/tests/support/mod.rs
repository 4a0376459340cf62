//! Shared helpers: short verified programs built from in-memory specs.

#![allow(dead_code)]

use cspr_rt::program::Program;
use cspr_rt::session::{self, Loaded, SessionError};
use cspr_rt::supervisor::StopOptions;
use serde_json::{Value, json};

/// A winch entry for the laval-3dof preset.
pub fn winch(max_speed_mps: f64) -> Value {
    json!({"drum_radius_m": 0.05, "counts_per_rev": 4096, "gear_ratio": 10,
           "home_length_m": 2.0, "max_speed_mps": max_speed_mps, "max_accel_mps2": 30.0})
}

/// A natural horizontal circle on laval-3dof (outside the static workspace
/// most of the time for radius ≥ 0.4 m).
pub fn circle_spec(radius_m: f64, cycles: f64, max_speed_mps: f64) -> Value {
    let w = winch(max_speed_mps);
    json!({"robot": {"preset": "laval-3dof", "winches": [w, w, w]},
           "trajectory": {"type": "periodic", "center": [0.0, 0.0, -1.2],
                          "circle": {"radius_m": radius_m}, "cycles": cycles},
           "sample_rate_hz": 500})
}

pub fn loaded(spec: &Value) -> Result<Loaded, SessionError> {
    let s = cspr_plan::spec::validate(spec).expect("valid spec");
    let planned = cspr_plan::plan(&s, "test").expect("plans");
    session::from_doc(planned.plan, None)
}

/// Program for a 2-cycle circle of `radius_m` with stops every 100 ms.
pub fn program(radius_m: f64) -> Program {
    let l = loaded(&circle_spec(radius_m, 2.0, 3.0)).unwrap();
    session::prepare(&l, &StopOptions::default()).unwrap()
}

/// The repository's examples directory.
pub fn example(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples")
        .join(name)
}

/// Plan an example spec file.
pub fn loaded_example(name: &str) -> Loaded {
    let text = std::fs::read_to_string(example(name)).unwrap();
    loaded(&serde_json::from_str(&text).unwrap()).unwrap()
}
