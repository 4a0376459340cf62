//! cspr-plan: the file formats of cspr and the step from a spec to a
//! verified plan.
//!
//! - [`spec`]: the JSON spec, parsed (unknown fields are errors) and
//!   validated into cspr-core values, errors naming the JSON path;
//! - [`resolve`]: spec → trajectory (natural frequency, equilibrium
//!   springs, guarantee) → verification → documents;
//! - [`document`]: `plan.json`, a typed document that rebuilds the verified
//!   trajectory (used by `cspr run`);
//! - [`report`]: `report.json`, `trajectory.csv`, the summary.

pub mod document;
pub mod report;
pub mod resolve;
pub mod spec;

pub use document::PlanDoc;
pub use resolve::{Planned, plan};
pub use spec::{Spec, SpecError, parse_json, validate};
