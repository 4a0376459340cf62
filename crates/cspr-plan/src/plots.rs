//! SVG plots of a result (plotters' SVG backend: text stays `<text>`, no
//! fonts are rasterised, so nothing needs system fonts). Every function
//! returns the SVG document; the CLI writes the files.
//!
//! | file | shows | thesis figures |
//! |---|---|---|
//! | `tensions.svg` | `f_j(t)` of every cable, the admissible minimum, segment boundaries, the verified minimum | 2.7, 5.6a, 6.7, 7.5 |
//! | `motion.svg` | velocity and acceleration, translational and (rigid bodies) angular | 5.6b, 6.9, 7.6 |
//! | `path.svg` | top and side views (planar: the plane) with anchors, static workspace, markers; planar platform at several instants | 5.4, 6.5, 7.7, 3.8, 3.10 |
//! | `regions.svg` | attainable / intermediate-point regions as filled polygons with their points | 5.3, 5.5, 6.8 |
//! | `sweep.svg` | `T_min(δ)` of each transition with the chosen optimum | 7.4 |
//! | `path_speed.svg` | a `path`'s speed `ṡ(s)` against its limit curves, the active limit coloured | (TOPP-RA, beyond the thesis) |
//!
//! Colours are fixed per cable (cable 1 blue, 2 orange, 3 green, …) and per
//! marker kind, the same in every plot.

use crate::view::{Marker, View};
use cspr_core::feasibility::{Sample, Verification};
use cspr_core::{PlatformKind, Robot};
use nalgebra::{UnitQuaternion, Vector3};
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use std::ops::Range;

/// Columns of the plotted time series: each column keeps the samples at
/// which any plotted signal has its minimum or maximum over the column, so
/// every extremum survives the decimation ([`Series`]).
pub const PLOT_COLUMNS: usize = 1000;

/// Cable colours (Tableau 10, then the light tones of Tableau 20), cable
/// `j` (from 0) is `CABLE_COLORS[j]`. One per cable up to `MAX_CABLES`
/// (grey is skipped: it is the anchors').
pub const CABLE_COLORS: [RGBColor; cspr_core::robot::MAX_CABLES] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
    RGBColor(174, 199, 232),
    RGBColor(255, 187, 120),
    RGBColor(152, 223, 138),
];
/// Colours of the x, y, z components.
const AXIS_COLORS: [RGBColor; 3] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
];
const PATH_COLOR: RGBColor = RGBColor(31, 119, 180);
const WORKSPACE_COLOR: RGBColor = RGBColor(44, 160, 44);
const ANCHOR_COLOR: RGBColor = RGBColor(60, 60, 60);
const LIMIT_COLOR: RGBColor = RGBColor(200, 0, 0);
const GUIDE_COLOR: RGBColor = RGBColor(150, 150, 150);
const PLATFORM_COLOR: RGBColor = RGBColor(90, 90, 100);
const FONT: &str = "sans-serif";

/// A plotting failure (only possible through a plotters bug: the SVG goes
/// into a string).
#[derive(Debug, thiserror::Error)]
#[error("drawing a plot: {0}")]
pub struct PlotError(String);

fn perr<E: std::fmt::Debug>(e: E) -> PlotError {
    PlotError(format!("{e:?}"))
}

type PlotResult<T = ()> = Result<T, PlotError>;

/// Every chart here: an SVG with metres, seconds or newtons on both axes.
/// The outline of edge-on slices (each a horizontal segment in the view):
/// left ends top to bottom, then right ends back up.
fn edge_on_outline(slices: &[Vec<(f64, f64)>]) -> Vec<(f64, f64)> {
    let ends: Vec<((f64, f64), (f64, f64))> = slices
        .iter()
        .filter(|s| !s.is_empty())
        .map(|s| {
            let v = s.iter().map(|p| p.1).sum::<f64>() / s.len() as f64;
            let lo = s.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
            let hi = s.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max);
            ((lo, v), (hi, v))
        })
        .collect();
    ends.iter()
        .map(|e| e.0)
        .chain(ends.iter().rev().map(|e| e.1))
        .collect()
}

type Chart<'a, 'b> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The samples a plot needs, decimated to [`PLOT_COLUMNS`] columns of
/// time: per column, the samples where any plotted signal (every tension,
/// every component of position, velocity, acceleration and the angular
/// rates) reaches its minimum or its maximum over the column, in time
/// order. A line through the kept samples passes through every column's
/// extremes, so no peak is lost however long the plan; memory is bounded
/// by the column count, not the plan length. Call [`Series::finish`]
/// after the last sample.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Series {
    expected: usize,
    seen: usize,
    column: Option<usize>,
    /// The current column's samples (reused; at most a column's worth).
    buffer: Vec<Kept>,
    /// Per signal: `(min, index of min, max, index of max)` in `buffer`.
    extremes: Vec<(f64, usize, f64, usize)>,
    pub t_s: Vec<f64>,
    pub position_m: Vec<Vector3<f64>>,
    pub orientation: Vec<UnitQuaternion<f64>>,
    pub velocity_mps: Vec<Vector3<f64>>,
    pub acceleration_mps2: Vec<Vector3<f64>>,
    pub angular_velocity_rps: Vec<Vector3<f64>>,
    pub angular_acceleration_rps2: Vec<Vector3<f64>>,
    /// Per sample, per cable; `None` where singular.
    pub tension_n: Vec<Option<Vec<f64>>>,
}

/// One sample as a plot keeps it.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Kept {
    t_s: f64,
    position_m: Vector3<f64>,
    orientation: UnitQuaternion<f64>,
    velocity_mps: Vector3<f64>,
    acceleration_mps2: Vector3<f64>,
    angular_velocity_rps: Vector3<f64>,
    angular_acceleration_rps2: Vector3<f64>,
    cables: usize,
    tension_n: Option<[f64; cspr_core::robot::MAX_CABLES]>,
}

/// Signals whose extremes a column keeps: every tension, then the 15
/// motion components.
const SIGNALS: usize = cspr_core::robot::MAX_CABLES + 15;

impl Kept {
    fn signals(&self) -> [f64; SIGNALS] {
        let n = cspr_core::robot::MAX_CABLES;
        let mut out = [f64::NAN; SIGNALS];
        if let Some(t) = self.tension_n {
            out[..self.cables].copy_from_slice(&t[..self.cables]);
        }
        let motion = [
            self.position_m,
            self.velocity_mps,
            self.acceleration_mps2,
            self.angular_velocity_rps,
            self.angular_acceleration_rps2,
        ];
        for (i, v) in motion.iter().enumerate() {
            out[n + 3 * i..n + 3 * i + 3].copy_from_slice(v.as_slice());
        }
        out
    }
}

impl Series {
    /// A series for about `expected_samples` samples (uniform in time).
    pub fn new(expected_samples: usize) -> Series {
        Series {
            expected: expected_samples.max(1),
            ..Series::default()
        }
    }

    /// Take the next sample (pass every sample, in time order).
    pub fn push(&mut self, s: &Sample) {
        let column = self.seen * PLOT_COLUMNS / self.expected;
        self.seen += 1;
        if self.column != Some(column) {
            self.flush();
            self.column = Some(column);
        }
        let m = &s.motion;
        let kept = Kept {
            t_s: s.t_s,
            position_m: m.pose.position_m,
            orientation: m.pose.orientation,
            velocity_mps: m.velocity_mps,
            acceleration_mps2: m.acceleration_mps2,
            angular_velocity_rps: m.angular_velocity_rps,
            angular_acceleration_rps2: m.angular_acceleration_rps2,
            cables: s.kin.n,
            tension_n: s.tensions.map(|t| t.tension_n),
        };
        let i = self.buffer.len();
        self.buffer.push(kept);
        let values = kept.signals();
        if i == 0 {
            self.extremes.clear();
            self.extremes.extend(values.iter().map(|&v| (v, 0, v, 0)));
            return;
        }
        for (e, &v) in self.extremes.iter_mut().zip(&values) {
            // NaN (singular, or no such cable) never replaces a number.
            if v < e.0 || (e.0.is_nan() && !v.is_nan()) {
                (e.0, e.1) = (v, i);
            }
            if v > e.2 || (e.2.is_nan() && !v.is_nan()) {
                (e.2, e.3) = (v, i);
            }
        }
    }

    /// Keep the current column's samples; call after the last sample.
    pub fn finish(&mut self) {
        self.flush();
        self.column = None;
    }

    fn flush(&mut self) {
        if self.buffer.is_empty() {
            return;
        }
        // The column's first and last samples keep the lines joined.
        let mut keep: Vec<usize> = vec![0, self.buffer.len() - 1];
        keep.extend(self.extremes.iter().flat_map(|e| [e.1, e.3]));
        keep.sort_unstable();
        keep.dedup();
        for i in keep {
            let k = self.buffer[i];
            self.t_s.push(k.t_s);
            self.position_m.push(k.position_m);
            self.orientation.push(k.orientation);
            self.velocity_mps.push(k.velocity_mps);
            self.acceleration_mps2.push(k.acceleration_mps2);
            self.angular_velocity_rps.push(k.angular_velocity_rps);
            self.angular_acceleration_rps2
                .push(k.angular_acceleration_rps2);
            self.tension_n
                .push(k.tension_n.map(|t| t[..k.cables].to_vec()));
        }
        self.buffer.clear();
    }
}

/// `[lo, hi]` of `values` padded by 5 %, never empty.
fn padded(values: impl IntoIterator<Item = f64>) -> Range<f64> {
    let (lo, hi) = values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return -1.0..1.0;
    }
    let pad = ((hi - lo) * 0.05).max(1e-3 * (1.0 + lo.abs().max(hi.abs())));
    (lo - pad)..(hi + pad)
}

/// Widen `x` or `y` so one metre is as long on both axes of a `w × h` area.
fn equal_aspect(x: Range<f64>, y: Range<f64>, w: f64, h: f64) -> (Range<f64>, Range<f64>) {
    let (dx, dy) = (x.end - x.start, y.end - y.start);
    let (cx, cy) = (0.5 * (x.start + x.end), 0.5 * (y.start + y.end));
    let scale = (dx / w).max(dy / h);
    let (hx, hy) = (0.5 * scale * w, 0.5 * scale * h);
    ((cx - hx)..(cx + hx), (cy - hy)..(cy + hy))
}

/// A legend entry's sample.
#[derive(Debug, Clone, Copy)]
enum Swatch {
    Line(RGBColor),
    Dashed(RGBColor),
    Dot(RGBColor),
    Triangle(RGBColor),
    Cross(RGBColor),
    Fill(RGBColor),
}

/// A legend drawn in a strip under the chart, so it never hides data:
/// entries flow left to right in rows.
#[derive(Debug, Default)]
struct Legend(Vec<(String, Swatch)>);

const LEGEND_ROW_PX: i32 = 20;
const LEGEND_FONT_PX: u32 = 13;

impl Legend {
    fn add(&mut self, label: impl Into<String>, swatch: Swatch) {
        self.0.push((label.into(), swatch));
    }

    /// `(x, row)` of every entry in a strip `width` pixels wide.
    fn layout(&self, width: i32) -> Vec<(i32, i32)> {
        let (mut x, mut row) = (70, 0);
        self.0
            .iter()
            .map(|(label, _)| {
                // ≈0.6 em per character of the (scaled) sans-serif font.
                let text_px = label.chars().count() as f64 * 0.6 * LEGEND_FONT_PX as f64 / 1.24;
                let w = 30 + text_px as i32 + 16;
                if x + w > width && x > 70 {
                    (x, row) = (70, row + 1);
                }
                let at = (x, row);
                x += w;
                at
            })
            .collect()
    }

    /// Split `area` into the chart above and the legend strip below.
    fn split<'a>(
        &self,
        area: &DrawingArea<SVGBackend<'a>, Shift>,
    ) -> (
        DrawingArea<SVGBackend<'a>, Shift>,
        DrawingArea<SVGBackend<'a>, Shift>,
    ) {
        let (w, h) = area.dim_in_pixel();
        let rows = self.layout(w as i32).last().map_or(0, |l| l.1 + 1);
        let strip = (rows * LEGEND_ROW_PX + 8) as u32;
        area.split_vertically(h.saturating_sub(strip))
    }

    fn draw(&self, area: &DrawingArea<SVGBackend<'_>, Shift>) -> PlotResult {
        let (w, _) = area.dim_in_pixel();
        let font = (FONT, LEGEND_FONT_PX).into_font();
        for ((label, swatch), (x, row)) in self.0.iter().zip(self.layout(w as i32)) {
            let y = row * LEGEND_ROW_PX + LEGEND_ROW_PX / 2;
            let (a, b) = ((x, y), (x + 22, y));
            match *swatch {
                Swatch::Line(c) => area.draw(&PathElement::new(vec![a, b], c.stroke_width(2))),
                Swatch::Dashed(c) => {
                    area.draw(&PathElement::new(vec![a, (x + 8, y)], c.stroke_width(2)))
                        .map_err(perr)?;
                    area.draw(&PathElement::new(vec![(x + 14, y), b], c.stroke_width(2)))
                }
                Swatch::Dot(c) => area.draw(&Circle::new((x + 11, y), 4, c.filled())),
                Swatch::Triangle(c) => area.draw(&TriangleMarker::new((x + 11, y), 5, c.filled())),
                Swatch::Cross(c) => area.draw(&Cross::new((x + 11, y), 5, c.stroke_width(2))),
                Swatch::Fill(c) => area.draw(&Rectangle::new(
                    [(x, y - 6), (x + 22, y + 6)],
                    c.mix(0.45).filled(),
                )),
            }
            .map_err(perr)?;
            area.draw(&Text::new(
                label.clone(),
                (x + 28, y - 7),
                font.clone().color(&BLACK),
            ))
            .map_err(perr)?;
        }
        Ok(())
    }
}

/// Tensions of all cables against time (Figs. 2.7, 5.6a, 6.7, 7.5): one
/// line per cable, the admissible minimum (and maximum, if in range),
/// dashed segment boundaries, and the verified minimum as a dot.
pub fn tensions_svg(series: &Series, v: &Verification, title: &str) -> PlotResult<String> {
    let mut out = String::new();
    {
        let page = SVGBackend::with_string(&mut out, (960, 560)).into_drawing_area();
        page.fill(&WHITE).map_err(perr)?;
        let n = series
            .tension_n
            .iter()
            .flatten()
            .map(Vec::len)
            .next()
            .unwrap_or(0);
        let all = series.tension_n.iter().flatten().flatten().copied();
        let mut y = padded(all.chain([v.min_tension_limit_n, v.min_tension.value_n]));
        if v.max_tension_limit_n.is_finite() && v.max_tension_limit_n < y.end * 1.5 {
            y = padded([y.start, y.end, v.max_tension_limit_n]);
        }
        let x = 0.0..v.duration_s.max(1e-9);
        let show_max = v.max_tension_limit_n.is_finite() && v.max_tension_limit_n < y.end;
        let mut legend = Legend::default();
        for j in 0..n {
            legend.add(
                format!("cable {}", j + 1),
                Swatch::Line(CABLE_COLORS[j % CABLE_COLORS.len()]),
            );
        }
        legend.add(
            format!("minimum {:.3} N", v.min_tension_limit_n),
            Swatch::Dashed(LIMIT_COLOR),
        );
        if show_max {
            legend.add(
                format!("maximum {:.3} N", v.max_tension_limit_n),
                Swatch::Dashed(LIMIT_COLOR),
            );
        }
        let m = v.min_tension;
        if m.value_n.is_finite() {
            legend.add(
                format!(
                    "verified min {:.4} N (cable {}, t = {:.3} s)",
                    m.value_n, m.cable, m.t_s
                ),
                Swatch::Dot(BLACK),
            );
        }
        if v.segments.len() > 1 {
            legend.add("segment boundaries", Swatch::Dashed(GUIDE_COLOR));
        }
        let (root, strip) = legend.split(&page);
        let mut chart = ChartBuilder::on(&root)
            .caption(title, (FONT, 22))
            .margin(14)
            .x_label_area_size(46)
            .y_label_area_size(64)
            .build_cartesian_2d(x.clone(), y.clone())
            .map_err(perr)?;
        chart
            .configure_mesh()
            .x_desc("time t [s]")
            .y_desc("cable tension f [N]")
            .axis_desc_style((FONT, 16))
            .label_style((FONT, 13))
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(perr)?;
        for s in v.segments.iter().skip(1) {
            chart
                .draw_series(DashedLineSeries::new(
                    [(s.start_s, y.start), (s.start_s, y.end)],
                    6,
                    4,
                    GUIDE_COLOR.stroke_width(1),
                ))
                .map_err(perr)?;
        }
        for j in 0..n {
            let color = CABLE_COLORS[j % CABLE_COLORS.len()];
            let pts = series
                .t_s
                .iter()
                .zip(&series.tension_n)
                .filter_map(|(t, f)| f.as_ref().map(|f| (*t, f[j])));
            chart
                .draw_series(LineSeries::new(pts, color.stroke_width(2)))
                .map_err(perr)?;
        }
        chart
            .draw_series(DashedLineSeries::new(
                [
                    (x.start, v.min_tension_limit_n),
                    (x.end, v.min_tension_limit_n),
                ],
                8,
                5,
                LIMIT_COLOR.stroke_width(2),
            ))
            .map_err(perr)?;
        if show_max {
            chart
                .draw_series(DashedLineSeries::new(
                    [
                        (x.start, v.max_tension_limit_n),
                        (x.end, v.max_tension_limit_n),
                    ],
                    8,
                    5,
                    LIMIT_COLOR.stroke_width(2),
                ))
                .map_err(perr)?;
        }
        if m.value_n.is_finite() {
            chart
                .draw_series([Circle::new((m.t_s, m.value_n), 5, BLACK.filled())])
                .map_err(perr)?;
        }
        legend.draw(&strip)?;
        page.present().map_err(perr)?;
    }
    Ok(out)
}

fn component_panel(
    area: &DrawingArea<SVGBackend<'_>, Shift>,
    t: &[f64],
    values: &[Vector3<f64>],
    title: &str,
    y_desc: &str,
    boundaries: &[f64],
) -> PlotResult {
    let x = padded(t.iter().copied());
    let x = t.first().copied().unwrap_or(0.0)..x.end.max(1e-9);
    let y = padded(values.iter().flat_map(|v| [v.x, v.y, v.z]));
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, 17))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x, y.clone())
        .map_err(perr)?;
    chart
        .configure_mesh()
        .x_desc("time t [s]")
        .y_desc(y_desc)
        .axis_desc_style((FONT, 14))
        .label_style((FONT, 12))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(perr)?;
    for &b in boundaries {
        chart
            .draw_series(DashedLineSeries::new(
                [(b, y.start), (b, y.end)],
                6,
                4,
                GUIDE_COLOR.stroke_width(1),
            ))
            .map_err(perr)?;
    }
    for k in 0..3 {
        let color = AXIS_COLORS[k];
        chart
            .draw_series(LineSeries::new(
                t.iter().zip(values).map(|(t, v)| (*t, v[k])),
                color.stroke_width(2),
            ))
            .map_err(perr)?;
    }
    Ok(())
}

/// Velocity and acceleration against time, translational and, for rigid
/// platforms, angular in the body frame (Figs. 5.6b, 6.9, 7.6).
pub fn motion_svg(
    series: &Series,
    robot: &Robot,
    v: &Verification,
    title: &str,
) -> PlotResult<String> {
    let mut out = String::new();
    {
        let rigid = robot.kind != PlatformKind::PointMass;
        let h = if rigid { 840 } else { 480 };
        let page = SVGBackend::with_string(&mut out, (1100, h)).into_drawing_area();
        page.fill(&WHITE).map_err(perr)?;
        let mut legend = Legend::default();
        for (k, c) in ["x", "y", "z"].into_iter().enumerate() {
            let what = if rigid {
                format!("{c} (angular: about the body {c} axis)")
            } else {
                c.to_string()
            };
            legend.add(what, Swatch::Line(AXIS_COLORS[k]));
        }
        let b: Vec<f64> = v.segments.iter().skip(1).map(|s| s.start_s).collect();
        if !b.is_empty() {
            legend.add("segment boundaries", Swatch::Dashed(GUIDE_COLOR));
        }
        let (root, strip) = legend.split(&page);
        let root = root.titled(title, (FONT, 22)).map_err(perr)?;
        let rows = if rigid { 2 } else { 1 };
        let panels = root.split_evenly((rows, 2));
        let t = &series.t_s;
        let panel = |i: usize, values: &[Vector3<f64>], what: &str, desc: &str| {
            component_panel(&panels[i], t, values, what, desc, &b)
        };
        panel(0, &series.velocity_mps, "velocity", "velocity v [m/s]")?;
        panel(
            1,
            &series.acceleration_mps2,
            "acceleration",
            "acceleration a [m/s²]",
        )?;
        if rigid {
            panel(
                2,
                &series.angular_velocity_rps,
                "angular velocity (body frame)",
                "ω [rad/s]",
            )?;
            panel(
                3,
                &series.angular_acceleration_rps2,
                "angular acceleration (body frame)",
                "ω̇ [rad/s²]",
            )?;
        }
        legend.draw(&strip)?;
        page.present().map_err(perr)?;
    }
    Ok(out)
}

/// A 2-D projection for the path views: plot `(h, v)` of a fixed-frame point.
#[derive(Debug, Clone, Copy)]
struct Projection {
    h: fn(&Vector3<f64>) -> f64,
    v: fn(&Vector3<f64>) -> f64,
    h_desc: &'static str,
    v_desc: &'static str,
    title: &'static str,
    /// Slices lie in the view plane (drawn as loops), else edge-on (the
    /// workspace is drawn as the outline through the slices' extremes).
    in_plane: bool,
}

const TOP: Projection = Projection {
    h: |p| p.x,
    v: |p| p.y,
    h_desc: "x [m]",
    v_desc: "y [m]",
    title: "top view",
    in_plane: true,
};
const SIDE: Projection = Projection {
    h: |p| p.x,
    v: |p| p.z,
    h_desc: "x [m]",
    v_desc: "z [m]",
    title: "side view",
    in_plane: false,
};
/// The Ch. 3 plane drawn upright: `y` across, `x` (down) downwards.
const PLANE: Projection = Projection {
    h: |p| p.y,
    v: |p| -p.x,
    h_desc: "y [m]",
    v_desc: "−x [m] (x points down)",
    title: "motion plane",
    in_plane: true,
};

/// Instants at which the planar platform is drawn.
const PLATFORM_INSTANTS: usize = 9;

#[allow(clippy::too_many_arguments)]
fn path_panel(
    area: &DrawingArea<SVGBackend<'_>, Shift>,
    size: (f64, f64),
    proj: Projection,
    robot: &Robot,
    view: &View,
    series: &Series,
) -> PlotResult {
    let pt = |p: &Vector3<f64>| ((proj.h)(p), (proj.v)(p));
    let anchors: Vec<(f64, f64)> = robot.cables.iter().map(|c| pt(&c.base_m)).collect();
    let path: Vec<(f64, f64)> = view.path_m.iter().map(pt).collect();
    let mut slices: Vec<Vec<(f64, f64)>> = view
        .workspace
        .iter()
        .map(|s| s.boundary_m.iter().map(pt).collect())
        .collect();
    if !proj.in_plane {
        slices = vec![edge_on_outline(&slices)];
    }
    let marks: Vec<(f64, f64)> = view.markers.iter().map(|m| pt(&m.position_m)).collect();
    // Where the drawn platform instants reach (planar robots).
    let bodies: Vec<(f64, f64)> = if robot.kind == PlatformKind::Planar {
        distinct_instants(series)
            .into_iter()
            .flat_map(|i| {
                let (p, q) = (series.position_m[i], series.orientation[i]);
                robot.cables.iter().map(move |c| p + q * c.attach_m)
            })
            .map(|p| pt(&p))
            .collect()
    } else {
        Vec::new()
    };
    let all = || anchors.iter().chain(&path).chain(&marks).chain(&bodies);
    let (x, y) = equal_aspect(
        padded(all().map(|p| p.0)),
        padded(all().map(|p| p.1)),
        size.0 - 90.0,
        size.1 - 90.0,
    );
    let mut chart = ChartBuilder::on(area)
        .caption(proj.title, (FONT, 17))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d(x, y)
        .map_err(perr)?;
    chart
        .configure_mesh()
        .x_desc(proj.h_desc)
        .y_desc(proj.v_desc)
        .axis_desc_style((FONT, 14))
        .label_style((FONT, 12))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(perr)?;
    for s in &slices {
        let closed: Vec<(f64, f64)> = s.iter().chain(s.first()).copied().collect();
        chart
            .draw_series(LineSeries::new(
                closed,
                WORKSPACE_COLOR.mix(0.8).stroke_width(1),
            ))
            .map_err(perr)?;
    }
    if robot.kind == PlatformKind::Planar {
        draw_platform_instants(&mut chart, robot, series, &pt)?;
    }
    chart
        .draw_series(LineSeries::new(path, PATH_COLOR.stroke_width(2)))
        .map_err(perr)?;
    draw_anchors(&mut chart, &anchors)?;
    draw_markers(&mut chart, &view.markers, &marks)
}

/// The base anchors as triangles labelled `B1…`.
fn draw_anchors(chart: &mut Chart<'_, '_>, anchors: &[(f64, f64)]) -> PlotResult {
    chart
        .draw_series(
            anchors
                .iter()
                .map(|p| TriangleMarker::new(*p, 7, ANCHOR_COLOR.filled())),
        )
        .map_err(perr)?;
    chart
        .draw_series(anchors.iter().enumerate().map(|(j, p)| {
            EmptyElement::at(*p)
                + Text::new(
                    format!("B{}", j + 1),
                    LABEL_OFFSET,
                    (FONT, 12).into_font().color(&ANCHOR_COLOR),
                )
        }))
        .map_err(perr)?;
    Ok(())
}

/// Offset of a point label from its point [px]: above and right, clear of the marker.
const LABEL_OFFSET: (i32, i32) = (7, -17);

/// The marker kinds present, in order of first appearance.
fn marker_kinds(markers: &[Marker]) -> Vec<crate::view::MarkerKind> {
    let mut kinds = Vec::new();
    for m in markers {
        if !kinds.contains(&m.kind) {
            kinds.push(m.kind);
        }
    }
    kinds
}

fn marker_color(kind: crate::view::MarkerKind) -> RGBColor {
    let (r, g, b) = kind.rgb();
    RGBColor(r, g, b)
}

/// Legend entries of the marker kinds present.
fn legend_markers(legend: &mut Legend, markers: &[Marker]) {
    for kind in marker_kinds(markers) {
        legend.add(kind.name(), Swatch::Dot(marker_color(kind)));
    }
}

/// The markers as dots with their labels beside them.
fn draw_markers(chart: &mut Chart<'_, '_>, markers: &[Marker], at: &[(f64, f64)]) -> PlotResult {
    for kind in marker_kinds(markers) {
        let color = marker_color(kind);
        let pts: Vec<((f64, f64), &Marker)> = at
            .iter()
            .zip(markers)
            .filter(|(_, m)| m.kind == kind)
            .map(|(p, m)| (*p, m))
            .collect();
        chart
            .draw_series(pts.iter().map(|(p, _)| Circle::new(*p, 5, color.filled())))
            .map_err(perr)?;
        chart
            .draw_series(pts.iter().map(|(p, m)| {
                EmptyElement::at(*p)
                    + Text::new(
                        m.label.clone(),
                        LABEL_OFFSET,
                        (FONT, 12).into_font().color(&color),
                    )
            }))
            .map_err(perr)?;
    }
    Ok(())
}

/// Up to [`PLATFORM_INSTANTS`] sample indices spread over the motion whose
/// poses differ visibly (a periodic motion repeats itself: evenly spaced
/// instants over several cycles would coincide).
fn distinct_instants(series: &Series) -> Vec<usize> {
    let n = series.t_s.len();
    let pos = &series.position_m;
    let extent = pos
        .iter()
        .map(|p| (p - pos[0]).norm())
        .fold(0.0, f64::max)
        .max(1e-3);
    let mut kept: Vec<usize> = Vec::new();
    // Candidates in van der Corput order (0, ½, ¼, ¾, ⅛, …) so the kept
    // instants spread over the whole motion.
    const CANDIDATES: usize = 128;
    for k in 0..CANDIDATES {
        let f = (k as u32).reverse_bits() as f64 / 2f64.powi(32);
        let i = ((n - 1) as f64 * f).round() as usize;
        let apart = kept.iter().all(|&j| {
            (pos[i] - pos[j]).norm() > 0.15 * extent
                || series.orientation[i].angle_to(&series.orientation[j]) > 0.15
        });
        if apart {
            kept.push(i);
        }
        if kept.len() == PLATFORM_INSTANTS {
            break;
        }
    }
    kept.sort_unstable();
    kept
}

/// The planar platform (attachment segment/polygon) and its cables at
/// up to [`PLATFORM_INSTANTS`] visibly different instants (Figs. 3.8, 3.10).
fn draw_platform_instants(
    chart: &mut Chart<'_, '_>,
    robot: &Robot,
    series: &Series,
    pt: &dyn Fn(&Vector3<f64>) -> (f64, f64),
) -> PlotResult {
    for i in distinct_instants(series) {
        let (p, q) = (series.position_m[i], series.orientation[i]);
        let attach: Vec<(f64, f64)> = robot
            .cables
            .iter()
            .map(|c| pt(&(p + q * c.attach_m)))
            .collect();
        let cables: Vec<Vec<(f64, f64)>> = robot
            .cables
            .iter()
            .zip(&attach)
            .map(|(c, a)| vec![pt(&c.base_m), *a])
            .collect();
        for c in cables {
            chart
                .draw_series(LineSeries::new(c, GUIDE_COLOR.mix(0.5).stroke_width(1)))
                .map_err(perr)?;
        }
        let mut outline = attach.clone();
        outline.sort_by(|a, b| a.0.total_cmp(&b.0));
        chart
            .draw_series(LineSeries::new(outline, PLATFORM_COLOR.stroke_width(3)))
            .map_err(perr)?;
    }
    Ok(())
}

/// Top and side view of the path (Figs. 5.4, 6.5, 7.7) with the anchors,
/// the static workspace slices and the markers; for a planar robot the
/// motion plane with the platform drawn at several instants (Figs. 3.8, 3.10).
pub fn path_svg(series: &Series, robot: &Robot, view: &View, title: &str) -> PlotResult<String> {
    let mut out = String::new();
    {
        let planar = robot.kind == PlatformKind::Planar;
        let (w, h) = if planar {
            (720u32, 640u32)
        } else {
            (1200, 600)
        };
        let page = SVGBackend::with_string(&mut out, (w, h)).into_drawing_area();
        page.fill(&WHITE).map_err(perr)?;
        let mut legend = Legend::default();
        legend.add("path", Swatch::Line(PATH_COLOR));
        legend.add(
            "static workspace (at the start orientation)",
            Swatch::Line(WORKSPACE_COLOR),
        );
        legend.add("anchors B1…", Swatch::Triangle(ANCHOR_COLOR));
        if planar {
            legend.add(
                format!(
                    "platform and cables at {} instants",
                    distinct_instants(series).len()
                ),
                Swatch::Line(PLATFORM_COLOR),
            );
        }
        legend_markers(&mut legend, &view.markers);
        let (root, strip) = legend.split(&page);
        let root = root.titled(title, (FONT, 22)).map_err(perr)?;
        let (_, panel_h) = root.dim_in_pixel();
        if planar {
            path_panel(
                &root,
                (w as f64, panel_h as f64),
                PLANE,
                robot,
                view,
                series,
            )?;
        } else {
            let (a, b) = root.split_horizontally(w / 2);
            let half = (w as f64 / 2.0, panel_h as f64);
            path_panel(&a, half, TOP, robot, view, series)?;
            path_panel(&b, half, SIDE, robot, view, series)?;
        }
        legend.draw(&strip)?;
        page.present().map_err(perr)?;
    }
    Ok(out)
}

/// A region to draw as a filled polygon (attainable or intermediate-point
/// region, Figs. 5.3, 5.5, 6.8), in the horizontal plane.
#[derive(Debug, Clone, PartialEq)]
pub struct Region {
    pub label: String,
    /// Boundary points `(x, y)` [m], in order.
    pub boundary_m: Vec<(f64, f64)>,
    pub rgb: (u8, u8, u8),
}

/// Regions as translucent filled polygons with the points of interest.
pub fn regions_svg(
    regions: &[Region],
    points: &[Marker],
    robot: &Robot,
    title: &str,
) -> PlotResult<String> {
    let mut out = String::new();
    {
        let (w, h) = (760u32, 720u32);
        let page = SVGBackend::with_string(&mut out, (w, h)).into_drawing_area();
        page.fill(&WHITE).map_err(perr)?;
        let mut legend = Legend::default();
        for r in regions {
            legend.add(
                r.label.clone(),
                Swatch::Fill(RGBColor(r.rgb.0, r.rgb.1, r.rgb.2)),
            );
        }
        legend.add("anchors B1…", Swatch::Triangle(ANCHOR_COLOR));
        legend_markers(&mut legend, points);
        let (root, strip) = legend.split(&page);
        let (w, h) = root.dim_in_pixel();
        let anchors: Vec<(f64, f64)> = robot
            .cables
            .iter()
            .map(|c| (c.base_m.x, c.base_m.y))
            .collect();
        let marks: Vec<(f64, f64)> = points
            .iter()
            .map(|m| (m.position_m.x, m.position_m.y))
            .collect();
        let all = || {
            regions
                .iter()
                .flat_map(|r| r.boundary_m.iter())
                .chain(&anchors)
                .chain(&marks)
        };
        let (x, y) = equal_aspect(
            padded(all().map(|p| p.0)),
            padded(all().map(|p| p.1)),
            w as f64 - 90.0,
            h as f64 - 130.0,
        );
        let mut chart = ChartBuilder::on(&root)
            .caption(title, (FONT, 22))
            .margin(14)
            .x_label_area_size(44)
            .y_label_area_size(60)
            .build_cartesian_2d(x, y)
            .map_err(perr)?;
        chart
            .configure_mesh()
            .x_desc("x [m]")
            .y_desc("y [m]")
            .axis_desc_style((FONT, 15))
            .label_style((FONT, 12))
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(perr)?;
        for r in regions {
            let color = RGBColor(r.rgb.0, r.rgb.1, r.rgb.2);
            chart
                .draw_series([Polygon::new(r.boundary_m.clone(), color.mix(0.35).filled())])
                .map_err(perr)?;
            let closed: Vec<(f64, f64)> = r
                .boundary_m
                .iter()
                .chain(r.boundary_m.first())
                .copied()
                .collect();
            chart
                .draw_series(LineSeries::new(closed, color.stroke_width(1)))
                .map_err(perr)?;
        }
        draw_anchors(&mut chart, &anchors)?;
        draw_markers(&mut chart, points, &marks)?;
        legend.draw(&strip)?;
        page.present().map_err(perr)?;
    }
    Ok(out)
}

/// One transition's `(δ, T_min)` curve (Fig. 7.4).
#[derive(Debug, Clone, PartialEq)]
pub struct SweepCurve {
    pub label: String,
    /// `(departure phase ω δ [rad], T_min [s])`; `None` where no feasible `T` was found.
    pub points: Vec<(f64, Option<f64>)>,
    /// The chosen optimum `(phase, T)`.
    pub chosen: (f64, f64),
}

/// `T_min` against the departure phase for each transition, the chosen
/// optimum marked (Fig. 7.4).
pub fn sweep_svg(curves: &[SweepCurve], title: &str) -> PlotResult<String> {
    let mut out = String::new();
    {
        let page = SVGBackend::with_string(&mut out, (960, 580)).into_drawing_area();
        page.fill(&WHITE).map_err(perr)?;
        let mut legend = Legend::default();
        for (k, c) in curves.iter().enumerate() {
            legend.add(
                format!(
                    "{} (T = {:.3} s at ωδ = {:.3} rad)",
                    c.label, c.chosen.1, c.chosen.0
                ),
                Swatch::Line(CABLE_COLORS[k % CABLE_COLORS.len()]),
            );
        }
        legend.add("chosen optimum", Swatch::Cross(BLACK));
        let (root, strip) = legend.split(&page);
        let ts = curves
            .iter()
            .flat_map(|c| c.points.iter().filter_map(|p| p.1).chain([c.chosen.1]));
        let y = padded(ts.chain([0.0]));
        let x = padded(
            curves
                .iter()
                .flat_map(|c| c.points.iter().map(|p| p.0))
                .chain([0.0]),
        );
        let mut chart = ChartBuilder::on(&root)
            .caption(title, (FONT, 22))
            .margin(14)
            .x_label_area_size(46)
            .y_label_area_size(64)
            .build_cartesian_2d(x, y)
            .map_err(perr)?;
        chart
            .configure_mesh()
            .x_desc("departure phase ωδ [rad]")
            .y_desc("shortest feasible duration T_min [s]")
            .axis_desc_style((FONT, 16))
            .label_style((FONT, 13))
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(perr)?;
        for (k, c) in curves.iter().enumerate() {
            let color = CABLE_COLORS[k % CABLE_COLORS.len()];
            // Break the line where no feasible T exists.
            let mut runs: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
            for p in &c.points {
                match (p.1, runs.last_mut()) {
                    (Some(t), Some(r)) => r.push((p.0, t)),
                    _ => runs.push(Vec::new()),
                }
            }
            runs.retain(|r| !r.is_empty());
            for r in runs {
                chart
                    .draw_series(LineSeries::new(r, color.stroke_width(2)))
                    .map_err(perr)?;
            }
            chart
                .draw_series([Cross::new(c.chosen, 7, color.stroke_width(3))])
                .map_err(perr)?;
        }
        legend.draw(&strip)?;
        page.present().map_err(perr)?;
    }
    Ok(out)
}

/// The curves of a time-optimal timing along a path, as `(s, ṡ)` points.
#[derive(Debug)]
pub struct SpeedCurves {
    /// The planned `ṡ(s)`, with the kind of limit active on each step
    /// (index into `active_names`).
    pub profile: Vec<(f64, f64)>,
    pub active: Vec<usize>,
    pub active_names: Vec<String>,
    /// The maximum velocity curve (largest `ṡ` any `s̈` allows at `s`).
    pub upper: Vec<(f64, f64)>,
    /// The smallest `ṡ` at which `s` can be passed (0 inside the static workspace).
    pub lower: Vec<(f64, f64)>,
    /// The upper end of the controllable set (largest `ṡ` from which the
    /// platform can still stop at the end).
    pub controllable: Vec<(f64, f64)>,
    /// `s` of the waypoints.
    pub waypoints_s: Vec<f64>,
}

/// `ṡ` against `s`: the planned speed (coloured by the active limit), the
/// maximum velocity curve, the lower limit and the controllable set — the
/// familiar TOPP picture.
pub fn path_speed_svg(c: &SpeedCurves, title: &str) -> PlotResult<String> {
    let mut out = String::new();
    {
        let page = SVGBackend::with_string(&mut out, (960, 580)).into_drawing_area();
        page.fill(&WHITE).map_err(perr)?;
        let mut legend = Legend::default();
        for (k, name) in c.active_names.iter().enumerate() {
            legend.add(
                format!("ṡ(s), active: {name}"),
                Swatch::Line(CABLE_COLORS[k % CABLE_COLORS.len()]),
            );
        }
        legend.add("maximum velocity curve", Swatch::Line(LIMIT_COLOR));
        legend.add(
            "controllable set (can still stop)",
            Swatch::Dashed(GUIDE_COLOR),
        );
        legend.add(
            "lower limit (outside the static workspace)",
            Swatch::Line(ANCHOR_COLOR),
        );
        legend.add("waypoints", Swatch::Dashed(WORKSPACE_COLOR));
        let (root, strip) = legend.split(&page);
        let peak = c.profile.iter().map(|p| p.1).fold(0.0, f64::max);
        let top = (peak * 1.6).max(1e-6);
        let clip = |v: &[(f64, f64)]| -> Vec<(f64, f64)> {
            v.iter().map(|&(s, x)| (s, x.min(top))).collect()
        };
        let len = c.profile.last().map_or(1.0, |p| p.0).max(1e-9);
        let mut chart = ChartBuilder::on(&root)
            .caption(title, (FONT, 22))
            .margin(14)
            .x_label_area_size(46)
            .y_label_area_size(64)
            .build_cartesian_2d(0.0..len, 0.0..top)
            .map_err(perr)?;
        chart
            .configure_mesh()
            .x_desc("path coordinate s [m]")
            .y_desc("path speed ṡ [m/s]")
            .axis_desc_style((FONT, 16))
            .label_style((FONT, 13))
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(perr)?;
        for &s in &c.waypoints_s {
            chart
                .draw_series(DashedLineSeries::new(
                    [(s, 0.0), (s, top)],
                    4,
                    4,
                    WORKSPACE_COLOR.mix(0.6).stroke_width(1),
                ))
                .map_err(perr)?;
        }
        chart
            .draw_series(LineSeries::new(clip(&c.upper), LIMIT_COLOR.stroke_width(2)))
            .map_err(perr)?;
        chart
            .draw_series(DashedLineSeries::new(
                clip(&c.controllable),
                6,
                4,
                GUIDE_COLOR.stroke_width(2),
            ))
            .map_err(perr)?;
        chart
            .draw_series(LineSeries::new(
                clip(&c.lower),
                ANCHOR_COLOR.stroke_width(2),
            ))
            .map_err(perr)?;
        // One polyline per run of steps with the same active limit.
        let mut start = 0;
        while start + 1 < c.profile.len() {
            let kind = c.active.get(start).copied().unwrap_or(0);
            let mut end = start + 1;
            while end + 1 < c.profile.len() && c.active.get(end).copied().unwrap_or(0) == kind {
                end += 1;
            }
            let color = CABLE_COLORS[kind % CABLE_COLORS.len()];
            chart
                .draw_series(LineSeries::new(
                    c.profile[start..=end].to_vec(),
                    color.stroke_width(3),
                ))
                .map_err(perr)?;
            start = end;
        }
        legend.draw(&strip)?;
        page.present().map_err(perr)?;
    }
    Ok(out)
}

/// The plots `plan` writes for every trajectory: `(file name, SVG)`.
pub fn plan_plots(
    series: &Series,
    robot: &Robot,
    view: &View,
    v: &Verification,
    name: &str,
) -> PlotResult<Vec<(String, String)>> {
    Ok(vec![
        (
            "tensions.svg".into(),
            tensions_svg(series, v, &format!("Cable tensions — {name}"))?,
        ),
        (
            "motion.svg".into(),
            motion_svg(series, robot, v, &format!("Platform motion — {name}"))?,
        ),
        (
            "path.svg".into(),
            path_svg(
                series,
                robot,
                view,
                &format!("Path and static workspace — {name}"),
            )?,
        ),
    ])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::view::MarkerKind;

    fn elements(svg: &str, tag: &str) -> usize {
        let doc = roxmltree::Document::parse(svg).expect("well-formed XML");
        doc.descendants().filter(|n| n.has_tag_name(tag)).count()
    }

    fn texts(svg: &str) -> Vec<String> {
        let doc = roxmltree::Document::parse(svg).unwrap();
        doc.descendants()
            .filter(|n| n.has_tag_name("text"))
            .filter_map(|n| n.text().map(|t| t.trim().to_string()))
            .collect()
    }

    #[test]
    fn regions_are_filled_polygons_with_their_points() {
        let square = |c: f64, r: f64| vec![(c - r, -r), (c + r, -r), (c + r, r), (c - r, r)];
        let regions = [
            Region {
                label: "attainable".into(),
                boundary_m: square(0.0, 0.5),
                rgb: (44, 160, 44),
            },
            Region {
                label: "intermediate points".into(),
                boundary_m: square(0.8, 0.2),
                rgb: (255, 127, 14),
            },
        ];
        let points = [Marker {
            kind: MarkerKind::Target,
            position_m: Vector3::new(0.2, 0.1, -1.2),
            t_s: None,
            label: "P1".into(),
        }];
        let svg = regions_svg(&regions, &points, &Robot::laval_3dof(), "regions").unwrap();
        // Two region fills (+ their legend swatches are rects, not polygons).
        assert_eq!(
            elements(&svg, "polygon"),
            2 + 3 + 1,
            "fills, anchor triangles, legend triangle"
        );
        let labels = texts(&svg);
        for l in ["P1", "attainable", "intermediate points", "target"] {
            assert!(labels.iter().any(|t| t == l), "{l} missing from {labels:?}");
        }
    }

    #[test]
    fn sweep_breaks_where_infeasible_and_marks_the_optimum() {
        let pts: Vec<(f64, Option<f64>)> = (0..40)
            .map(|k| {
                let d = k as f64 * 0.15;
                (
                    d,
                    (!(10..14).contains(&k)).then_some(1.0 + (d - 3.0).powi(2) * 0.1),
                )
            })
            .collect();
        let curve = SweepCurve {
            label: "transition 1".into(),
            points: pts,
            chosen: (3.0, 1.0),
        };
        let svg = sweep_svg(&[curve], "sweep").unwrap();
        let doc = roxmltree::Document::parse(&svg).unwrap();
        let runs = doc
            .descendants()
            .filter(|n| n.has_tag_name("polyline"))
            .filter(|n| {
                n.attribute("points")
                    .is_some_and(|p| p.split_whitespace().count() > 5)
            })
            .count();
        assert_eq!(runs, 2, "the curve is split at the infeasible stretch");
        assert!(
            texts(&svg)
                .iter()
                .any(|t| t == "transition 1 (T = 1.000 s at ωδ = 3.000 rad)")
        );
    }
}
