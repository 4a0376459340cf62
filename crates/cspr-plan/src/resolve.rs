//! `cspr plan`'s first step: a validated spec to the planner of its family
//! ([`prepare`]), which returns data ([`Prepared`]); the output stage
//! ([`crate::output`]) verifies it and writes everything. [`plan`] does both
//! in memory.

use crate::document::PlanDoc;
use crate::family::Prepared;
use crate::output::{RenderError, render_in_memory};
use crate::spec::{Spec, SpecError, TrajectorySpec};
use serde_json::Value;

/// Plan `spec` with the planner of its family; nothing is verified or
/// written yet.
pub fn prepare(spec: &Spec) -> Result<Prepared<'_>, SpecError> {
    match &spec.trajectory {
        TrajectorySpec::Periodic(p) => crate::rotation::prepare(spec, p),
        TrajectorySpec::Sequence(s) => crate::sequence::prepare(spec, s),
        TrajectorySpec::PointToPoint(p) => crate::point_to_point::prepare(spec, p),
        TrajectorySpec::Path(p) => crate::path::prepare(spec, p),
    }
}

/// A plan with every output, in memory.
#[derive(Debug)]
pub struct Planned {
    pub plan: PlanDoc,
    pub report: Value,
    pub summary: String,
    pub feasible: bool,
    /// Every file `cspr plan` writes, `(name, contents)`.
    pub files: Vec<(String, Vec<u8>)>,
}

impl Planned {
    /// The contents of output file `name`.
    pub fn file(&self, name: &str) -> Option<&[u8]> {
        self.files
            .iter()
            .find(|f| f.0 == name)
            .map(|f| f.1.as_slice())
    }
}

/// Plan, verify and render `spec` in memory. Errors are spec errors (exit 1).
pub fn plan(spec: &Spec, spec_file: &str) -> Result<Planned, SpecError> {
    let prepared = prepare(spec)?;
    match render_in_memory(spec, spec_file, prepared) {
        Ok((r, files)) => Ok(Planned {
            plan: r.plan,
            report: r.report,
            summary: r.summary,
            feasible: r.feasible,
            files,
        }),
        Err(RenderError::Spec(e)) => Err(e),
        Err(e) => Err(SpecError {
            path: String::new(),
            message: format!("building the outputs: {e}"),
        }),
    }
}
