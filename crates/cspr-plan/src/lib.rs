//! cspr-plan: the file formats of cspr and the step from a spec to a
//! verified plan.
//!
//! - [`json`]: strict JSON reading (no BOM, UTF-8 checked, duplicate keys refused);
//! - [`limits`]: the range of every spec number and the limits on a plan's work;
//! - [`spec`]: the JSON spec, parsed (unknown fields are errors) and
//!   validated into cspr-core values, errors naming the JSON path;
//! - [`resolve`]: spec → the planner of its family → [`family::Prepared`];
//!   [`plan`] renders it in memory;
//! - [`family`]: what every planner returns (trajectory, markers, figures,
//!   documents from the verification), the contract with the output stage;
//! - [`rotation`]: the periodic family (natural frequency, equilibrium
//!   springs, rotations, guarantee);
//! - [`sequence`]: a `sequence` spec → optimised transitions (δ, T) →
//!   one piecewise trajectory (Ch. 7);
//! - [`point_to_point`]: planning point-to-point legs, rest and
//!   intermediate points (Ch. 5–6);
//! - [`budget`]: the work budget of those searches (screened samples);
//! - [`path`]: a path through waypoints, time-optimal (TOPP-RA, beyond the thesis);
//! - [`document`]: `plan.json`, a typed document that rebuilds the verified
//!   trajectory (used by `cspr run`);
//! - [`output`]: the output stage: one verification pass streaming
//!   `trajectory.csv` and `trajectory.mcap` to staged files, then plots,
//!   `plan.json`, `report.json` and the summary, the same for every family;
//! - [`report`]: `report.json`'s common keys, `trajectory.csv` rows, summary lines;
//! - [`foxglove`]: Foxglove JSON schemas, messages and an MCAP writer (no file IO);
//! - [`view`]: the overlays every picture shows (path, static workspace, markers);
//! - [`scene`]: the robot drawn as Foxglove scene entities;
//! - [`recording`]: `trajectory.mcap` from the verification's samples;
//! - [`plots`]: SVG plots (tensions, motion, path, regions, transition sweeps);
//! - [`schema`]: the spec's JSON Schema (`cspr schema`);
//! - [`progress`]: progress of long computations, shown where the program chose.

pub mod budget;
pub mod document;
pub mod family;
pub mod foxglove;
pub mod import;
pub mod json;
pub mod limits;
pub mod output;
pub mod path;
pub mod plots;
pub mod point_to_point;
pub mod progress;
pub mod recording;
pub mod region;
pub mod report;
pub mod resolve;
pub mod rotation;
pub mod scene;
pub mod schema;
pub mod sequence;
pub mod spec;
pub mod svg_check;
pub mod swing;
pub mod view;

pub use document::PlanDoc;
pub use resolve::{Planned, plan, prepare};
pub use spec::{Spec, SpecError, parse_json, parse_json_bytes, validate, validate_in};
