//! What a planning family hands to the output stage ([`crate::output`]):
//! the trajectory to verify, the points to mark, the family's own figures
//! as data, and a function that turns the verification into the family's
//! documents. Families depend on this module, never on the output stage,
//! so data flows one way: spec → family → [`Prepared`] → outputs.
//!
//! A new family returns a [`Prepared`] and writes no output code: the
//! output stage verifies its trajectory once, streaming `trajectory.csv`
//! and `trajectory.mcap` while it does, and renders the plots, `plan.json`,
//! `report.json` and the summary the same way for every family.

use crate::document::TrajectoryDoc;
use crate::plots::SpeedCurves;
use crate::spec::SpecError;
use crate::view::Marker;
use cspr_core::feasibility::Verification;
use cspr_core::trajectory::Trajectory;
use cspr_core::transition_search::CurvePoint;
use serde_json::{Map, Value};
use std::sync::Arc;

/// The analytic guarantee of the natural periodic family and its conditions.
#[derive(Debug, Clone)]
pub struct Guarantee {
    pub holds: bool,
    pub conditions: Vec<(String, bool)>,
}

impl Guarantee {
    /// No guarantee, for the reason `why`.
    pub fn none(why: impl Into<String>) -> Guarantee {
        Guarantee {
            holds: false,
            conditions: vec![(why.into(), false)],
        }
    }
}

/// A family's documents, made from the verification of its trajectory.
#[derive(Debug, Clone)]
pub struct Documents {
    /// The resolved trajectory for `plan.json`.
    pub trajectory: TrajectoryDoc,
    /// The plan's verdict: the verification's, and the family's own checks
    /// (e.g. every point-to-point leg within its margin).
    pub feasible: bool,
    pub guarantee: Guarantee,
    /// The equilibrium (or start) pose is inside the static workspace.
    pub equilibrium_inside: bool,
    /// Summary lines describing the trajectory (after the robot line,
    /// before the verdict), without trailing newlines.
    pub description: Vec<String>,
    /// Problems the family found besides the verification's.
    pub problems: Vec<String>,
    /// Keys the family adds to `report.json` (e.g. `transitions`).
    pub report: Map<String, Value>,
    /// Fields added to each of `report.json`'s `segments`, in order.
    pub segments: Vec<Map<String, Value>>,
}

impl Documents {
    /// Documents with the verification's verdict and nothing family-specific
    /// besides `trajectory`, `guarantee` and `description`.
    pub fn new(
        trajectory: TrajectoryDoc,
        v: &Verification,
        guarantee: Guarantee,
        description: Vec<String>,
    ) -> Documents {
        Documents {
            trajectory,
            feasible: v.feasible,
            guarantee,
            equilibrium_inside: true,
            description,
            problems: Vec::new(),
            report: Map::new(),
            segments: Vec::new(),
        }
    }
}

/// One transition's `(δ, T_min)` sweep (Fig. 7.4), written as
/// `transition-k-curve.csv` and drawn in `sweep.svg`.
#[derive(Debug, Clone, PartialEq)]
pub struct TransitionSweep {
    pub label: String,
    pub file: String,
    pub curve: Vec<CurvePoint>,
    /// The chosen optimum `(departure phase [rad], T [s])`.
    pub chosen: (f64, f64),
}

/// Figures only some families have, as data; the output stage draws them.
#[derive(Debug)]
pub enum Figure {
    /// A sequence's transition sweeps.
    Sweeps(Vec<TransitionSweep>),
    /// A path's speed against its limit curves.
    PathSpeed(SpeedCurves),
}

/// Turns the verification into the family's documents; an error (e.g. the
/// platform rising to an anchor) is a spec error and nothing is written.
pub type Finish<'a> = Box<dyn FnOnce(&Verification) -> Result<Documents, SpecError> + 'a>;

/// A planned trajectory, before verification and outputs.
pub struct Prepared<'a> {
    pub trajectory: Arc<dyn Trajectory>,
    /// Targets, inserted points, transition starts and arrivals.
    pub markers: Vec<Marker>,
    pub figures: Vec<Figure>,
    pub finish: Finish<'a>,
}

impl std::fmt::Debug for Prepared<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Prepared")
            .field("duration_s", &self.trajectory.duration_s())
            .field("markers", &self.markers.len())
            .field("figures", &self.figures)
            .finish_non_exhaustive()
    }
}

/// A platform that rises to an anchor is a spec error whose fix is `fix`.
pub fn check_below_anchors(v: &Verification, fix: &str) -> Result<(), SpecError> {
    match v.above_anchor {
        Some(a) => Err(SpecError {
            path: "trajectory".into(),
            message: format!(
                "the platform reaches the height of cable {}'s anchor at t = {:.4} s (position {:.3?}); \
                 the robot must stay suspended below its anchors: {fix}",
                a.cable, a.t_s, a.position_m
            ),
        }),
        None => Ok(()),
    }
}
