//! `cspr region`: where the target after point `N` of a point-to-point spec
//! may go (thesis Sec. 5.5.1, 6.4.2).
//!
//! The history is planned first (points `1..=N`, with the spec's automatic
//! intermediate points), which fixes the previous point and the
//! acceleration carried in. Then:
//! - point mass with three cables: exact polygons at height `z` ([`cspr_core::region`]): the
//!   attainable region of the next target, and, when the spec has a target
//!   `N + 1`, the feasible region of an intermediate point before it
//!   (Eq. 5.28) and its intersection with the attainable region;
//! - rigid platform: a grid over two or three chosen coordinates (default
//!   `x, y, θ` at height `z`, tilt axis along the position and no torsion,
//!   Sec. 6.4.2), each candidate's legs screened in parallel; the same grid
//!   (default `x, y`) for a redundant point mass (more than three cables),
//!   whose feasible set is not cut by half-planes (Eq. 5.35 needs Cramer's
//!   rule on a square structure matrix).

use crate::plots::{Region, regions_svg};
use crate::point_to_point::{linspace, plan_legs, search_window, searched_orientation};
use crate::spec::{PointToPointSpec, Spec, SpecError, TrajectorySpec};
use crate::view::{Marker, MarkerKind, workspace_slices};
use cspr_core::feasibility::{VerifyOptions, screen};
use cspr_core::quat;
use cspr_core::region::{Polygon, attainable_region, intermediate_region};
use cspr_core::trajectory::Leg;
use cspr_core::trajectory::point_to_point::natural_frequency_rps;
use cspr_core::{PlatformKind, Pose, Robot};
use nalgebra::{Vector2, Vector3};
use rayon::prelude::*;
use serde_json::{Value, json};
use std::fmt::Write as _;

/// A coordinate of a candidate pose that a grid can span.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axis {
    X,
    Y,
    Z,
    /// Tilt θ (tilt-and-torsion, Eq. 6.45).
    Tilt,
    /// Azimuth φ of the tilt axis (default: along the position).
    Azimuth,
    /// Torsion σ (default 0).
    Torsion,
}

impl Axis {
    pub fn parse(s: &str) -> Option<Axis> {
        Some(match s {
            "x" => Axis::X,
            "y" => Axis::Y,
            "z" => Axis::Z,
            "tilt" | "theta" => Axis::Tilt,
            "azimuth" | "phi" => Axis::Azimuth,
            "torsion" | "sigma" => Axis::Torsion,
            _ => return None,
        })
    }

    pub fn name(self) -> &'static str {
        match self {
            Axis::X => "x_m",
            Axis::Y => "y_m",
            Axis::Z => "z_m",
            Axis::Tilt => "tilt_rad",
            Axis::Azimuth => "azimuth_rad",
            Axis::Torsion => "torsion_rad",
        }
    }
}

/// What `cspr region` was asked for.
#[derive(Debug, Clone, PartialEq)]
pub struct RegionRequest {
    /// The previous point, numbered from 1 as in the spec.
    pub after: usize,
    /// Height of the next point; default: the spec's target `N + 1`, else point `N`.
    pub z_m: Option<f64>,
    /// Grid axes (rigid platforms and redundant point masses): default
    /// `x, y, tilt` (`x, y` for a point mass).
    pub axes: Vec<Axis>,
    /// Candidates per axis; default: the spec's `search.grid`.
    pub grid: Option<Vec<usize>>,
    /// `--swings K`: instead, the reach map — where the platform can be
    /// brought to rest from point `after` with at most `K` swing points
    /// ([`crate::swing::reach_map`]).
    pub swings: Option<usize>,
}

/// The files `cspr region` writes and its summary.
#[derive(Debug)]
pub struct RegionOutput {
    pub files: Vec<(String, Vec<u8>)>,
    pub summary: String,
}

/// One screened grid candidate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridCell {
    pub pose: Pose,
    /// `[x, y, z, φ, θ, σ]`.
    pub coords: [f64; 6],
    /// The leg from the previous point to here is feasible (Eq. 6.43).
    pub attainable: bool,
    /// The leg from here to the next target is feasible, given the
    /// acceleration the first leg brings (Eq. 6.44); `None` without a next target.
    pub reaches_next: Option<bool>,
    /// Max/min tension over the legs that are feasible (∞ otherwise).
    pub ratio: f64,
}

fn request_error(message: String) -> SpecError {
    SpecError {
        path: String::new(),
        message,
    }
}

/// The previous point, the acceleration it carries, and the next target.
#[derive(Debug, Clone, Copy)]
pub struct History {
    pub from: Pose,
    pub accel: Vector3<f64>,
    pub next: Option<Pose>,
}

/// Plan points `1..=after` of the spec and return where they leave the platform.
pub fn history(p: &PointToPointSpec, robot: &Robot, after: usize) -> Result<History, SpecError> {
    if after == 0 || after > p.targets.len() {
        return Err(request_error(format!(
            "--after {after}: the spec has points 1 to {}; give one of them",
            p.targets.len()
        )));
    }
    let next = p.targets.get(after).map(|t| t.pose);
    if after == 1 {
        return Ok(History {
            from: p.targets[0].pose,
            accel: Vector3::zeros(),
            next,
        });
    }
    let prefix = PointToPointSpec {
        targets: p.targets[..after].to_vec(),
        return_to_rest: false,
        ..p.clone()
    };
    let plan = plan_legs(robot, &prefix)?;
    let last = plan.legs[plan.legs.len() - 1].leg;
    Ok(History {
        from: last.end,
        accel: last.end_accel_mps2(),
        next,
    })
}

fn omega(robot: &Robot, za: f64, zb: f64) -> Result<f64, SpecError> {
    natural_frequency_rps(robot, 0.5 * (za + zb)).map_err(|e| {
        request_error(format!(
            "no natural frequency at mid-height {:.3} m ({e}); choose another --z",
            0.5 * (za + zb)
        ))
    })
}

/// A candidate pose from grid coordinates (unset ones at their defaults).
fn candidate(robot: &Robot, axes: &[Axis], values: &[f64], z: f64) -> (Pose, [f64; 6]) {
    let get = |a: Axis| axes.iter().position(|&b| b == a).map(|i| values[i]);
    let x = get(Axis::X).unwrap_or(0.0);
    let y = get(Axis::Y).unwrap_or(0.0);
    let z = get(Axis::Z).unwrap_or(z);
    let tilt = get(Axis::Tilt).unwrap_or(0.0);
    let torsion = get(Axis::Torsion).unwrap_or(0.0);
    let (orientation, phi) = match get(Axis::Azimuth) {
        Some(phi) => (quat::from_tilt_torsion(phi, tilt, torsion), phi),
        None if torsion == 0.0 => (searched_orientation(robot, x, y, tilt), y.atan2(x)),
        None => (
            quat::from_tilt_torsion(y.atan2(x), tilt, torsion),
            y.atan2(x),
        ),
    };
    let pose = Pose {
        position_m: Vector3::new(x, y, z),
        orientation,
    };
    (pose, [x, y, z, phi, tilt, torsion])
}

/// Screen every candidate of the grid (rigid platforms, or any robot when asked).
#[allow(clippy::too_many_arguments)]
pub fn grid_region(
    robot: &Robot,
    h: &History,
    z: f64,
    axes: &[Axis],
    counts: &[usize],
    tilt_max_rad: f64,
    opts: &VerifyOptions,
) -> Result<Vec<GridCell>, SpecError> {
    let (wx, wy) = search_window(robot);
    let range = |a: Axis| -> (f64, f64) {
        match a {
            Axis::X => (wx[0], wx[1]),
            Axis::Y => (wy[0], wy[1]),
            Axis::Z => (z - 0.3, z + 0.3),
            Axis::Tilt => (0.0, tilt_max_rad),
            Axis::Azimuth => (-std::f64::consts::PI, std::f64::consts::PI),
            Axis::Torsion => (-0.5, 0.5),
        }
    };
    let mut values: Vec<Vec<f64>> = vec![vec![]];
    for (&a, &n) in axes.iter().zip(counts) {
        let (lo, hi) = range(a);
        values = values
            .into_iter()
            .flat_map(|v| {
                linspace(lo, hi, n).map(move |x| {
                    let mut v = v.clone();
                    v.push(x);
                    v
                })
            })
            .collect();
    }
    let from_z = h.from.position_m.z;
    Ok(values
        .par_iter()
        .map(|v| {
            let (pose, coords) = candidate(robot, axes, v, z);
            let zc = pose.position_m.z;
            let (Ok(w1), w2) = (
                natural_frequency_rps(robot, 0.5 * (from_z + zc)),
                h.next
                    .map(|n| natural_frequency_rps(robot, 0.5 * (zc + n.position_m.z))),
            ) else {
                return GridCell {
                    pose,
                    coords,
                    attainable: false,
                    reaches_next: h.next.map(|_| false),
                    ratio: f64::INFINITY,
                };
            };
            let first = Leg::new(h.from, pose, w1, h.accel);
            let a = screen(robot, &first, opts);
            let b = match (h.next, w2) {
                (Some(next), Some(Ok(w2))) => Some(screen(
                    robot,
                    &Leg::new(pose, next, w2, first.end_accel_mps2()),
                    opts,
                )),
                (Some(_), _) => None,
                (None, _) => None,
            };
            let reaches_next = h.next.map(|_| b.is_some_and(|b| b.feasible));
            let ratio = match b {
                Some(b) if a.feasible && b.feasible => {
                    a.max_tension_n.max(b.max_tension_n) / a.min_tension_n.min(b.min_tension_n)
                }
                None if a.feasible && h.next.is_none() => a.tension_ratio(),
                _ => f64::INFINITY,
            };
            GridCell {
                pose,
                coords,
                attainable: a.feasible,
                reaches_next,
                ratio,
            }
        })
        .collect())
}

fn polygon_csv(p: &Polygon) -> Vec<u8> {
    let mut s = String::from("x_m,y_m\n");
    for v in &p.vertices {
        let _ = writeln!(s, "{:.9},{:.9}", v.x, v.y);
    }
    s.into_bytes()
}

fn polygon_json(name: &str, description: &str, p: &Polygon) -> Value {
    json!({
        "name": name,
        "description": description,
        "area_m2": p.area(),
        "vertices_m": p.vertices.iter().map(|v| [v.x, v.y]).collect::<Vec<_>>(),
    })
}

fn pose_json(p: &Pose) -> Value {
    let q = p.orientation;
    json!({
        "position": [p.position_m.x, p.position_m.y, p.position_m.z],
        "quaternion": [q.w, q.i, q.j, q.k],
        "tilt_torsion_rad": quat::to_tilt_torsion(&q),
    })
}

fn marker(kind: MarkerKind, p: &Pose, label: String) -> Marker {
    Marker {
        kind,
        position_m: p.position_m,
        t_s: None,
        label,
    }
}

/// Colours of the attainable, intermediate-point and intersection regions
/// (the intersection is drawn last, on top, in its own colour).
const REGION_COLOURS: [(u8, u8, u8); 3] = [(31, 119, 180), (255, 127, 14), (148, 103, 189)];

/// `region.svg`: the regions, the static workspace slice at height `z`
/// (at the previous point's orientation), the previous point and the next target.
fn region_picture(
    robot: &Robot,
    h: &History,
    z: f64,
    n: usize,
    shapes: &[Region],
    title: &str,
) -> Result<String, SpecError> {
    let at_z = |p: &Pose| Vector3::new(p.position_m.x, p.position_m.y, z);
    let mut near = vec![at_z(&h.from)];
    near.extend(h.next.as_ref().map(at_z));
    let workspace: Vec<(f64, f64)> = workspace_slices(robot, &h.from.orientation, &near, None)
        .first()
        .map(|s| s.boundary_m.iter().map(|p| (p.x, p.y)).collect())
        .unwrap_or_default();
    let mut marks = vec![marker(MarkerKind::Previous, &h.from, format!("P{n}"))];
    if let Some(next) = &h.next {
        marks.push(marker(MarkerKind::Target, next, format!("P{}", n + 1)));
    }
    regions_svg(shapes, &marks, robot, &workspace, title)
        .map_err(|e| request_error(format!("drawing region.svg: {e}")))
}

/// The screened grid as regions of cells in the `x, y` plane (each cell
/// counted in the best outcome any of its other coordinates reaches):
/// attainable only, reaching the next target only, both. `None` unless
/// the grid spans `x` and `y`.
fn grid_shapes(cells: &[GridCell], axes: &[Axis]) -> Option<Vec<Region>> {
    if !(axes.contains(&Axis::X) && axes.contains(&Axis::Y)) {
        return None;
    }
    let step = |k: usize| {
        let mut v: Vec<f64> = cells.iter().map(|c| c.coords[k]).collect();
        v.sort_by(f64::total_cmp);
        v.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
        v.windows(2)
            .map(|w| w[1] - w[0])
            .fold(f64::INFINITY, f64::min)
    };
    let (dx, dy) = (step(0), step(1));
    if !(dx.is_finite() && dy.is_finite()) {
        return None;
    }
    // Best outcome per (x, y): 0 none, 1 reaches next only, 2 attainable only, 3 both.
    let mut best: Vec<((f64, f64), u8)> = Vec::new();
    let mut index: std::collections::HashMap<(u64, u64), usize> = Default::default();
    for c in cells {
        let score = match (c.attainable, c.reaches_next.unwrap_or(false)) {
            (true, true) => 3,
            (true, false) => 2,
            (false, true) => 1,
            (false, false) => 0,
        };
        // The grid's coordinates repeat exactly (one linspace per axis).
        let key = (c.coords[0], c.coords[1]);
        match index.entry((key.0.to_bits(), key.1.to_bits())) {
            std::collections::hash_map::Entry::Occupied(e) => {
                let s = &mut best[*e.get()].1;
                *s = (*s).max(score);
            }
            std::collections::hash_map::Entry::Vacant(e) => {
                e.insert(best.len());
                best.push((key, score));
            }
        }
    }
    let square = |(x, y): (f64, f64)| {
        vec![
            (x - 0.5 * dx, y - 0.5 * dy),
            (x + 0.5 * dx, y - 0.5 * dy),
            (x + 0.5 * dx, y + 0.5 * dy),
            (x - 0.5 * dx, y + 0.5 * dy),
        ]
    };
    let with_next = cells.iter().any(|c| c.reaches_next.is_some());
    let kinds: [(u8, &str, (u8, u8, u8)); 3] = [
        (
            2,
            if with_next {
                "attainable only"
            } else {
                "attainable"
            },
            REGION_COLOURS[0],
        ),
        (1, "reaches the next target only", REGION_COLOURS[1]),
        (
            3,
            "attainable and reaches the next target",
            REGION_COLOURS[2],
        ),
    ];
    Some(
        kinds
            .into_iter()
            .map(|(score, label, rgb)| Region {
                label: label.into(),
                polygons_m: best
                    .iter()
                    .filter(|(_, s)| *s == score)
                    .map(|(k, _)| square(*k))
                    .collect(),
                rgb,
            })
            .filter(|r| !r.polygons_m.is_empty())
            .collect(),
    )
}

/// The regions for the target after point `req.after`.
pub fn regions(
    spec: &Spec,
    spec_file: &str,
    req: &RegionRequest,
) -> Result<RegionOutput, SpecError> {
    let TrajectorySpec::PointToPoint(p) = &spec.trajectory else {
        return Err(SpecError {
            path: "trajectory.type".into(),
            message: "`cspr region` needs a `point_to_point` trajectory".into(),
        });
    };
    let robot = &spec.robot;
    let h = history(p, robot, req.after)?;
    let z = req
        .z_m
        .or(h.next.map(|n| n.position_m.z))
        .unwrap_or(h.from.position_m.z);
    if !z.is_finite() {
        return Err(request_error("--z must be a finite height".into()));
    }
    let opts = VerifyOptions {
        sample_rate_hz: p.search.sample_rate_hz,
        min_tension_n: p
            .targets
            .get(req.after)
            .map_or(spec.min_tension_n, |t| t.min_tension_n),
    };
    let n = req.after;
    if let Some(k) = req.swings {
        return reach(spec, spec_file, p, &h, req, z, k, &opts);
    }
    let mut summary = String::new();
    let _ = writeln!(
        summary,
        "cspr region {spec_file} --after {n}: previous point {:.3?} m, carried acceleration {:.3?} m/s², z = {z:.3} m",
        h.from.position_m.as_slice(),
        h.accel.as_slice()
    );
    let mut doc = json!({
        "spec_file": spec_file,
        "after_point": n,
        "height_m": z,
        "previous": pose_json(&h.from),
        "carried_accel_mps2": [h.accel.x, h.accel.y, h.accel.z],
        "next_target": h.next.as_ref().map(pose_json),
        "screen_sample_rate_hz": opts.sample_rate_hz,
    });
    let mut files: Vec<(String, Vec<u8>)> = Vec::new();
    // Exact polygons need the square structure matrix of a 3-cable point
    // mass (Eq. 5.35); redundant point masses are screened on a grid.
    if robot.kind == PlatformKind::PointMass && robot.cables.len() == 3 {
        let w_in = omega(robot, h.from.position_m.z, z)?;
        let (wx, wy) = search_window(robot);
        let pad = (wx[1] - wx[0]) * 2.0;
        let window = Polygon::rectangle([wx[0] - pad, wx[1] + pad], [wy[0] - pad, wy[1] + pad]);
        let rate = spec.sample_rate_hz;
        let region_err = |e: cspr_core::region::RegionError| request_error(e.to_string());
        let attain = attainable_region(robot, &h.from, &h.accel, z, w_in, &window, rate)
            .map_err(region_err)?;
        let mut polys = vec![(
            "attainable",
            format!(
                "targets at z = {z:.3} m reachable from point {n} in one leg (Sec. 5.5.1, Eq. 5.35)"
            ),
            attain,
        )];
        if let Some(next) = h.next {
            let w_out = omega(robot, z, next.position_m.z)?;
            for (name, both, what) in [
                (
                    "intermediate",
                    false,
                    "intermediate points at this height from which the next target is reached (Eq. 5.28)",
                ),
                (
                    "intersection",
                    true,
                    "intermediate points reachable from the previous point that also reach the next target",
                ),
            ] {
                let poly = intermediate_region(
                    robot, &h.from, &h.accel, z, w_in, &next, w_out, both, &window, rate,
                )
                .map_err(region_err)?;
                polys.push((name, what.to_string(), poly));
            }
            let inside = polys[0]
                .2
                .contains(&Vector2::new(next.position_m.x, next.position_m.y), 1e-9);
            doc["next_target_attainable_at_its_height"] =
                json!(inside && (next.position_m.z - z).abs() < 1e-12);
        }
        for (name, what, poly) in &polys {
            let _ = writeln!(
                summary,
                "{name:<13} {} vertices, area {:.4} m²{}",
                poly.vertices.len(),
                poly.area(),
                if poly.is_empty() { " (empty)" } else { "" }
            );
            files.push((format!("{name}.csv"), polygon_csv(poly)));
            let _ = what;
        }
        doc["kind"] = json!("polygons");
        doc["regions"] = json!(
            polys
                .iter()
                .map(|(n, w, p)| polygon_json(n, w, p))
                .collect::<Vec<_>>()
        );
        let shapes: Vec<Region> = polys
            .iter()
            .zip(REGION_COLOURS)
            .filter(|((_, _, p), _)| !p.is_empty())
            .map(|((name, _, p), rgb)| Region {
                label: name.to_string(),
                polygons_m: vec![p.vertices.iter().map(|v| (v.x, v.y)).collect()],
                rgb,
            })
            .collect();
        let title = format!("regions after point {n} (z = {z:.2} m)");
        let svg = region_picture(robot, &h, z, n, &shapes, &title)?;
        files.push(("region.svg".into(), svg.into_bytes()));
    } else {
        let axes = if req.axes.is_empty() && robot.kind == PlatformKind::PointMass {
            vec![Axis::X, Axis::Y]
        } else if req.axes.is_empty() {
            vec![Axis::X, Axis::Y, Axis::Tilt]
        } else {
            req.axes.clone()
        };
        let counts = match &req.grid {
            Some(g) => g.clone(),
            None => axes
                .iter()
                .enumerate()
                .map(|(i, _)| p.search.grid[i.min(2)])
                .collect(),
        };
        if counts.len() != axes.len() {
            return Err(request_error(format!(
                "--grid gives {} counts for {} axes",
                counts.len(),
                axes.len()
            )));
        }
        let cells = grid_region(robot, &h, z, &axes, &counts, p.search.tilt_max_rad, &opts)?;
        let mut csv = String::from(
            "x_m,y_m,z_m,azimuth_rad,tilt_rad,torsion_rad,attainable,reaches_next,both,tension_ratio\n",
        );
        for c in &cells {
            let k = c.coords;
            let rn = c
                .reaches_next
                .map_or(String::new(), |b| (b as u8).to_string());
            let both = c.attainable && c.reaches_next.unwrap_or(true);
            let _ = writeln!(
                csv,
                "{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{},{rn},{},{}",
                k[0],
                k[1],
                k[2],
                k[3],
                k[4],
                k[5],
                c.attainable as u8,
                both as u8,
                if c.ratio.is_finite() {
                    format!("{:.6}", c.ratio)
                } else {
                    String::new()
                }
            );
        }
        files.push(("grid.csv".into(), csv.into_bytes()));
        let count = |f: &dyn Fn(&GridCell) -> bool| cells.iter().filter(|c| f(c)).count();
        let attainable = count(&|c| c.attainable);
        let reaches = count(&|c| c.reaches_next == Some(true));
        let both = count(&|c| c.attainable && c.reaches_next == Some(true));
        let best = cells
            .iter()
            .filter(|c| c.attainable && c.reaches_next.unwrap_or(true) && c.ratio.is_finite())
            .min_by(|a, b| a.ratio.total_cmp(&b.ratio));
        let _ = writeln!(
            summary,
            "grid          {} candidates over [{}]: {attainable} attainable, {reaches} reach the next target, {both} both",
            cells.len(),
            axes.iter().map(|a| a.name()).collect::<Vec<_>>().join(", ")
        );
        if let Some(b) = best {
            let _ = writeln!(
                summary,
                "best          (x, y, z, φ, θ, σ) = {:.3?}, max/min tension {:.3}",
                b.coords, b.ratio
            );
        }
        if let Some(shapes) = grid_shapes(&cells, &axes) {
            let title = format!("screened grid after point {n} (z = {z:.2} m)");
            let svg = region_picture(robot, &h, z, n, &shapes, &title)?;
            files.push(("region.svg".into(), svg.into_bytes()));
        }
        doc["kind"] = json!("grid");
        doc["axes"] = json!(axes.iter().map(|a| a.name()).collect::<Vec<_>>());
        doc["counts"] = json!(counts);
        doc["candidates"] = json!(cells.len());
        doc["attainable"] = json!(attainable);
        doc["reaches_next"] = json!(reaches);
        doc["both"] = json!(both);
        doc["best"] = json!(best.map(
            |b| json!({"coords": b.coords, "tension_ratio": b.ratio, "pose": pose_json(&b.pose)})
        ));
    }
    let mut json_bytes = serde_json::to_vec_pretty(&doc).unwrap_or_default();
    json_bytes.push(b'\n');
    files.push(("region.json".into(), json_bytes));
    Ok(RegionOutput { files, summary })
}

/// The convex hull of `points` (Andrew's monotone chain), counter-clockwise.
fn convex_hull(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut pts = points.to_vec();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut hull: Vec<(f64, f64)> = Vec::with_capacity(2 * pts.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &(f64, f64)>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for &p in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// `cspr region --swings K`: the reach map from point `after` on its plane.
#[allow(clippy::too_many_arguments)]
fn reach(
    spec: &Spec,
    spec_file: &str,
    p: &PointToPointSpec,
    h: &History,
    req: &RegionRequest,
    z: f64,
    k: usize,
    opts: &VerifyOptions,
) -> Result<RegionOutput, SpecError> {
    let robot = &spec.robot;
    let n = req.after;
    if !crate::limits::SWINGS.contains(&k) && k != 0 {
        return Err(request_error(format!(
            "--swings {k}: give 0 to {}",
            crate::limits::SWINGS.end()
        )));
    }
    if req
        .z_m
        .is_some_and(|zr| (zr - h.from.position_m.z).abs() > 1e-12)
    {
        return Err(request_error(format!(
            "--swings maps the plane of point {n} (z = {:.3} m): every leg has its natural frequency there, \
             so a swing point's state is its position alone; remove --z or give --z {:.3}",
            h.from.position_m.z, h.from.position_m.z
        )));
    }
    let _ = z;
    let counts = match &req.grid {
        Some(g) if g.len() == 2 => [g[0], g[1]],
        Some(g) => {
            return Err(request_error(format!(
                "--grid gives {} counts; the reach map takes two (n_x, n_y)",
                g.len()
            )));
        }
        None => [p.search.grid[0], p.search.grid[1]],
    };
    let (wx, wy) = search_window(robot);
    let c = Vector2::new(0.5 * (wx[0] + wx[1]), 0.5 * (wy[0] + wy[1]));
    // The anchors' radius × (1.2 + 1.4 k): one swing adds about 4/3 of the
    // radius on the natural plane (Eqs. 5.36–5.37).
    let radius = 0.5 * (wx[1] - wx[0]) / 1.2;
    let r = radius * (1.2 + 1.4 * k as f64);
    let from = h.from;
    let cells: Vec<Pose> = linspace(c.x - r, c.x + r, counts[0])
        .flat_map(|x| {
            linspace(c.y - r, c.y + r, counts[1]).map(move |y| Pose {
                position_m: Vector3::new(x, y, from.position_m.z),
                orientation: from.orientation,
            })
        })
        .collect();
    let (map, screened) = crate::swing::reach_map(robot, &h.from, &h.accel, k, &cells, opts)
        .map_err(request_error)?;
    let mut csv = String::from("x_m,y_m,z_m,swings\n");
    for cell in &map {
        let q = cell.position_m;
        let sw = cell.swings.map_or(String::new(), |s| s.to_string());
        let _ = writeln!(csv, "{:.6},{:.6},{:.6},{sw}", q.x, q.y, q.z);
    }
    let per_level: Vec<usize> = (0..=k)
        .map(|l| map.iter().filter(|c| c.swings == Some(l)).count())
        .collect();
    let mut summary = String::new();
    let _ = writeln!(
        summary,
        "cspr region {spec_file} --after {n} --swings {k}: from {:.3?} m at rest ({:.3?} m/s² carried), plane z = {:.3} m",
        h.from.position_m.as_slice(),
        h.accel.as_slice(),
        h.from.position_m.z
    );
    let _ = writeln!(
        summary,
        "reach         {} cells over ±{r:.3} m ({}×{}), {screened} legs screened",
        map.len(),
        counts[0],
        counts[1]
    );
    let mut shapes = Vec::new();
    let colours = [
        (31, 119, 180),
        (44, 160, 44),
        (255, 127, 14),
        (148, 103, 189),
        (214, 39, 40),
        (140, 86, 75),
        (227, 119, 194),
    ];
    for (l, count) in per_level.iter().enumerate() {
        let within: Vec<(f64, f64)> = map
            .iter()
            .filter(|c| c.swings.is_some_and(|s| s <= l))
            .map(|c| (c.position_m.x, c.position_m.y))
            .collect();
        let farthest = within
            .iter()
            .map(|q| (Vector2::new(q.0, q.1) - from.position_m.xy()).norm())
            .fold(0.0, f64::max);
        let _ = writeln!(
            summary,
            "  {l} swing(s)  {count} new cells, {} within; farthest {farthest:.3} m from point {n}",
            within.len()
        );
        if within.len() >= 3 {
            shapes.push(Region {
                label: format!("≤ {l} swing(s)"),
                polygons_m: vec![convex_hull(&within)],
                rgb: colours[l % colours.len()],
            });
        }
    }
    // Largest first, so the smaller sets are drawn on top.
    shapes.reverse();
    let title = format!(
        "reach with up to {k} swing(s) from point {n} (z = {:.2} m)",
        from.position_m.z
    );
    let svg = region_picture(robot, h, from.position_m.z, n, &shapes, &title)?;
    let doc = json!({
        "spec_file": spec_file,
        "after_point": n,
        "kind": "reach",
        "height_m": from.position_m.z,
        "previous": pose_json(&h.from),
        "carried_accel_mps2": [h.accel.x, h.accel.y, h.accel.z],
        "max_swings": k,
        "counts": counts,
        "half_width_m": r,
        "legs_screened": screened,
        "cells_per_swings": per_level,
        "screen_sample_rate_hz": opts.sample_rate_hz,
        "method": "breadth-first search over the grid on the plane of the point (every leg at that plane's natural frequency; the state at a point is its position), each leg screened",
    });
    let mut json_bytes = serde_json::to_vec_pretty(&doc).unwrap_or_default();
    json_bytes.push(b'\n');
    Ok(RegionOutput {
        files: vec![
            ("reach.csv".into(), csv.into_bytes()),
            ("reach.svg".into(), svg.into_bytes()),
            ("region.json".into(), json_bytes),
        ],
        summary,
    })
}
