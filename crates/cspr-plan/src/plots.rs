//! SVG plots of a result (plotters' SVG backend: text stays `<text>`, no
//! fonts are rasterised). Every function returns the SVG document; the CLI
//! writes the files.
//!
//! | file | shows | thesis figures |
//! |---|---|---|
//! | `tensions.svg` | `f_j(t)` of every cable, the admissible minimum and maximum, violations shaded, numbered segments, the lowest tension | 2.7, 5.6a, 6.7, 7.5 |
//! | `motion.svg` | position and orientation, velocity and acceleration, translational and (where the orientation moves) angular | 5.6b, 6.9, 7.6 |
//! | `cables.svg` | cable lengths `ρ_j(t)` and speeds `ρ̇_j(t)` with the winches' speed limits | — (what a winch builder checks first) |
//! | `path.svg` | top and side views (planar: the plane) with anchors, static workspace, markers, start and direction of travel; tilts of rigid platforms; planar platform at several instants | 5.4, 6.5, 7.7, 3.8, 3.10 |
//! | `region.svg` | attainable / intermediate-point regions as filled polygons (or screened grid cells) with their points | 5.3, 5.5, 6.8 |
//! | `sweep.svg` | `T_min(δ)` of each transition with the chosen optimum | 7.4 |
//! | `path_speed.svg` | a `path`'s speed `ṡ(s)` against its limit curves, the active limit coloured | (TOPP-RA, beyond the thesis) |
//!
//! What every plot keeps to, so it can be trusted at a glance:
//! - colours are fixed per cable (cable 1 blue, 2 orange, 3 green, …) and
//!   per marker kind, the same in every plot; cable lines also differ in
//!   dash pattern, so a cable hidden under another still shows;
//! - tick labels have the decimals their ticks need and never read `-0`;
//! - segment boundaries are dotted dark lines numbered `#1, #2, …`, unlike
//!   the solid light grid;
//! - labels are placed where they overlap no other label (coincident
//!   points share one label, far labels get a leader line): the boxes
//!   are estimated as [`crate::svg_check`] measures them;
//! - text asks for common fonts and falls back to the generic `sans-serif`.

use crate::svg_check::{CHAR_WIDTH_EM, is_negative_zero};
use crate::view::{Marker, MarkerKind, View, WorkspaceSlice};
use cspr_core::feasibility::{Sample, Verification};
use cspr_core::winch::WinchModel;
use cspr_core::{PlatformKind, Robot};
use nalgebra::{UnitQuaternion, Vector3};
use plotters::coord::Shift;
use plotters::coord::ranged1d::Ranged;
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
/// Dash pattern (SVG `stroke-dasharray`) of cable `j`'s line: cable 1
/// solid, the others dashed differently, so equal tensions (a cable under
/// another) still show both colours.
const CABLE_DASHES: [&str; cspr_core::robot::MAX_CABLES] = [
    "",
    "12 4",
    "7 3",
    "3 3",
    "16 4 3 4",
    "9 3 2 3",
    "5 5",
    "20 4",
    "2 4",
    "11 3 2 3 2 3",
    "6 2",
    "14 6",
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
/// The admissible minimum tension (long red dashes).
pub const MIN_LIMIT_COLOR: RGBColor = RGBColor(200, 0, 0);
/// The admissible maximum tension and winch limits (dark magenta dots).
pub const MAX_LIMIT_COLOR: RGBColor = RGBColor(130, 0, 110);
/// Shading of the time intervals where a limit is violated.
const VIOLATION_COLOR: RGBColor = RGBColor(255, 60, 60);
const GUIDE_COLOR: RGBColor = RGBColor(150, 150, 150);
/// Segment boundaries: dotted and dark, unlike the light solid grid.
const BOUNDARY_COLOR: RGBColor = RGBColor(70, 70, 70);
const PLATFORM_COLOR: RGBColor = RGBColor(90, 90, 100);
const START_COLOR: RGBColor = RGBColor(0, 0, 0);
const TILT_COLOR: RGBColor = RGBColor(120, 40, 140);
/// Common fonts first, then the generic family every renderer maps to a
/// font it has (a browser with none of the named ones still shows text).
pub const FONT: &str = "DejaVu Sans, Helvetica, Arial, sans-serif";
/// Bold tick labels per axis (the mesh's and [`tick_format`]'s).
const TICKS: usize = 10;

/// A plotting failure (only possible through a plotters bug: the SVG goes
/// into a string).
#[derive(Debug, thiserror::Error)]
#[error("drawing a plot: {0}")]
pub struct PlotError(String);

fn perr<E: std::fmt::Debug>(e: E) -> PlotError {
    PlotError(format!("{e:?}"))
}

type PlotResult<T = ()> = Result<T, PlotError>;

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

/// Sutherland–Hodgman: the part of the closed polygon `poly` inside the
/// rectangle `x × y` (so an outline larger than the frame closes along
/// its edge instead of running off it).
fn clip_to_rect(poly: &[(f64, f64)], x: &Range<f64>, y: &Range<f64>) -> Vec<(f64, f64)> {
    type Edge = (
        fn(&(f64, f64), f64) -> bool,
        fn(&(f64, f64), &(f64, f64), f64) -> (f64, f64),
    );
    let cut_x = |a: &(f64, f64), b: &(f64, f64), c: f64| {
        let t = (c - a.0) / (b.0 - a.0);
        (c, a.1 + t * (b.1 - a.1))
    };
    let cut_y = |a: &(f64, f64), b: &(f64, f64), c: f64| {
        let t = (c - a.1) / (b.1 - a.1);
        (a.0 + t * (b.0 - a.0), c)
    };
    let edges: [(Edge, f64); 4] = [
        ((|p, c| p.0 >= c, cut_x), x.start),
        ((|p, c| p.0 <= c, cut_x), x.end),
        ((|p, c| p.1 >= c, cut_y), y.start),
        ((|p, c| p.1 <= c, cut_y), y.end),
    ];
    let mut out = poly.to_vec();
    for ((inside, cut), c) in edges {
        let input = std::mem::take(&mut out);
        for (i, cur) in input.iter().enumerate() {
            let prev = &input[(i + input.len() - 1) % input.len()];
            match (inside(cur, c), inside(prev, c)) {
                (true, true) => out.push(*cur),
                (true, false) => {
                    out.push(cut(prev, cur, c));
                    out.push(*cur);
                }
                (false, true) => out.push(cut(prev, cur, c)),
                (false, false) => {}
            }
        }
    }
    out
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
    /// Per sample, per cable: the length the winch winds `ρ_j` [m].
    pub length_m: Vec<Vec<f64>>,
    /// Per sample, per cable: the cable speed `ρ̇_j` [m/s].
    pub length_rate_mps: Vec<Vec<f64>>,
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
    length_m: [f64; cspr_core::robot::MAX_CABLES],
    length_rate_mps: [f64; cspr_core::robot::MAX_CABLES],
}

/// Signals whose extremes a column keeps: every tension, then the 15
/// motion components, then every cable length and cable speed.
const SIGNALS: usize = 3 * cspr_core::robot::MAX_CABLES + 15;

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
        let c = self.cables;
        out[n + 15..n + 15 + c].copy_from_slice(&self.length_m[..c]);
        out[2 * n + 15..2 * n + 15 + c].copy_from_slice(&self.length_rate_mps[..c]);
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
            length_m: s.kin.length_m,
            length_rate_mps: s.kin.rate_mps,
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
            self.length_m.push(k.length_m[..k.cables].to_vec());
            self.length_rate_mps
                .push(k.length_rate_mps[..k.cables].to_vec());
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

/// The exact span `[first, last]` of `t` (a time axis ends with its data).
fn span(t: &[f64]) -> Range<f64> {
    let lo = t.first().copied().unwrap_or(0.0);
    let hi = t.last().copied().unwrap_or(1.0);
    if hi > lo { lo..hi } else { lo..lo + 1e-9 }
}

/// Widen `x` or `y` so one metre is as long on both axes of a `w × h` area.
fn equal_aspect(x: Range<f64>, y: Range<f64>, w: f64, h: f64) -> (Range<f64>, Range<f64>) {
    let (dx, dy) = (x.end - x.start, y.end - y.start);
    let (cx, cy) = (0.5 * (x.start + x.end), 0.5 * (y.start + y.end));
    let scale = (dx / w).max(dy / h);
    let (hx, hy) = (0.5 * scale * w, 0.5 * scale * h);
    ((cx - hx)..(cx + hx), (cy - hy)..(cy + hy))
}

/// `v` with `decimals` decimals, never `-0…` (a value that rounds to zero is `0`).
pub fn fmt_num(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    if is_negative_zero(&s) {
        s[1..].to_string()
    } else {
        s
    }
}

/// Decimals `v` needs (at most 6).
fn decimals_of(v: f64) -> usize {
    (0..=6)
        .find(|&d| {
            let s = v * 10f64.powi(d as i32);
            (s - s.round()).abs() < 1e-6 * s.abs().max(1.0)
        })
        .unwrap_or(6)
}

/// The tick label formatter of an axis over `r`: the decimals the ticks
/// plotters draws there need (the same key points the mesh asks for), the
/// same for every tick, never `-0`.
fn tick_format(r: &Range<f64>) -> impl Fn(&f64) -> String + use<> {
    let ticks = RangedCoordf64::from(r.clone()).key_points(TICKS);
    let decimals = ticks.iter().map(|t| decimals_of(*t)).max().unwrap_or(0);
    move |v: &f64| fmt_num(*v, decimals)
}

/// Axes, tick labels and axis titles of `chart` over `x × y` (no light grid).
fn draw_mesh(
    chart: &mut Chart<'_, '_>,
    (x, y): (&Range<f64>, &Range<f64>),
    (x_desc, y_desc): (&str, &str),
    large: bool,
) -> PlotResult {
    let (fx, fy) = (tick_format(x), tick_format(y));
    let (desc, label) = if large { (16, 13) } else { (14, 12) };
    chart
        .configure_mesh()
        .x_labels(TICKS)
        .y_labels(TICKS)
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .x_desc(x_desc)
        .y_desc(y_desc)
        .axis_desc_style((FONT, desc))
        .label_style((FONT, label))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(perr)
}

/// `c` at opacity `alpha` over white, as one opaque colour (so a legend
/// swatch and a fill look the same).
fn tint(c: RGBColor, alpha: f64) -> RGBColor {
    let m = |v: u8| (alpha * v as f64 + (1.0 - alpha) * 255.0).round() as u8;
    RGBColor(m(c.0), m(c.1), m(c.2))
}

/// `#RRGGBB` as the SVG backend writes a colour.
fn hex(c: RGBColor) -> String {
    format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2)
}

/// Give every polyline stroked in cable `j`'s colour cable `j`'s dash
/// pattern (plotters has no dash style for a whole polyline).
fn dash_cable_lines(svg: String, cables: usize) -> String {
    let styles: Vec<(String, &str)> = (1..cables.min(CABLE_COLORS.len()))
        .map(|j| {
            (
                format!("stroke=\"{}\"", hex(CABLE_COLORS[j])),
                CABLE_DASHES[j],
            )
        })
        .collect();
    let mut out = String::with_capacity(svg.len() + 64 * cables);
    for line in svg.split_inclusive('\n') {
        match line.strip_prefix("<polyline ") {
            Some(rest) => match styles.iter().find(|(s, _)| rest.contains(s.as_str())) {
                Some((_, dash)) => {
                    out.push_str("<polyline stroke-dasharray=\"");
                    out.push_str(dash);
                    out.push_str("\" ");
                    out.push_str(rest);
                }
                None => out.push_str(line),
            },
            None => out.push_str(line),
        }
    }
    out
}

/// Rendered height of a font asked for at `px` (the SVG backend writes `px / 1.24`).
fn font_h(px: u32) -> f64 {
    px as f64 / 1.24
}

/// Estimated `(w, h)` of `text` at `px` (see [`crate::svg_check::TextBox::extent`]).
fn text_size(text: &str, px: u32) -> (f64, f64) {
    let h = font_h(px);
    (text.chars().count() as f64 * CHAR_WIDTH_EM * h, h)
}

/// Boxes `[x0, y0, x1, y1]` [backend px].
type PxBox = [f64; 4];

fn boxes_overlap(a: &PxBox, b: &PxBox) -> bool {
    a[0].max(b[0]) < a[2].min(b[2]) && a[1].max(b[1]) < a[3].min(b[3])
}

/// Distances tried between a point and its label [px], nearest first; past
/// the third a leader line joins them.
const LABEL_RADII_PX: [f64; 9] = [3.0, 8.0, 15.0, 26.0, 40.0, 58.0, 80.0, 108.0, 140.0];
const LABEL_DIRECTIONS: usize = 16;
/// Grid step of the last-resort search for a free spot [px].
const LABEL_SCAN_PX: f64 = 6.0;

/// Where the labels of one picture go: every box placed or blocked so far,
/// inside a frame; a new label takes the nearest free spot around its point.
#[derive(Debug)]
struct Placer {
    taken: Vec<PxBox>,
    frame: PxBox,
}

impl Placer {
    fn new(frame: PxBox) -> Placer {
        Placer {
            taken: Vec::new(),
            frame,
        }
    }

    /// Keep labels off `(x, y) ± r` (a marker).
    fn block_point(&mut self, (x, y): (f64, f64), r: f64) {
        self.taken.push([x - r, y - r, x + r, y + r]);
    }

    fn free(&self, b: &PxBox) -> bool {
        let f = &self.frame;
        b[0] >= f[0]
            && b[1] >= f[1]
            && b[2] <= f[2]
            && b[3] <= f[3]
            && !self.taken.iter().any(|t| boxes_overlap(t, b))
    }

    /// A free `w × h` box near `at` (upper right first, then round the
    /// point, then further out; last, the nearest free spot anywhere in the
    /// frame), taken; and whether it is far enough to need a leader line.
    fn place(&mut self, at: (f64, f64), (w, h): (f64, f64)) -> Option<(PxBox, bool)> {
        // Whole pixels, as the text is drawn; 1 px of air each way.
        let (w, h) = (w.ceil() + 2.0, h.ceil() + 2.0);
        let at_box = |cx: f64, cy: f64| {
            let (x0, y0) = ((cx - 0.5 * w).round(), (cy - 0.5 * h).round());
            [x0, y0, x0 + w, y0 + h]
        };
        for (i, r) in LABEL_RADII_PX.iter().enumerate() {
            for k in 0..LABEL_DIRECTIONS {
                let a = -std::f64::consts::FRAC_PI_4
                    + std::f64::consts::TAU * k as f64 / LABEL_DIRECTIONS as f64;
                let (dy, dx) = a.sin_cos();
                let b = at_box(at.0 + dx * (r + 0.5 * w), at.1 + dy * (r + 0.5 * h));
                if self.free(&b) {
                    self.taken.push(b);
                    return Some((b, i >= 3));
                }
            }
        }
        let f = self.frame;
        let mut best: Option<(f64, PxBox)> = None;
        let mut cy = f[1] + 0.5 * h;
        while cy + 0.5 * h <= f[3] {
            let mut cx = f[0] + 0.5 * w;
            while cx + 0.5 * w <= f[2] {
                let b = at_box(cx, cy);
                let d = (cx - at.0).hypot(cy - at.1);
                if best.is_none_or(|(e, _)| d < e) && self.free(&b) {
                    best = Some((d, b));
                }
                cx += LABEL_SCAN_PX;
            }
            cy += LABEL_SCAN_PX;
        }
        let (_, b) = best?;
        self.taken.push(b);
        Some((b, true))
    }
}

/// The plotting frame of `chart` [backend px].
fn frame_of(chart: &Chart<'_, '_>) -> PxBox {
    let (x, y) = chart.plotting_area().get_pixel_range();
    [x.start as f64, y.start as f64, x.end as f64, y.end as f64]
}

fn px(chart: &Chart<'_, '_>, p: (f64, f64)) -> (f64, f64) {
    let c = chart.backend_coord(&p);
    (c.0 as f64, c.1 as f64)
}

/// Draw `text` for the point `at` (data) where `placer` finds room, with a
/// leader line when it lands far from the point. Returns whether it was placed.
fn draw_label(
    chart: &mut Chart<'_, '_>,
    placer: &mut Placer,
    at: (f64, f64),
    text: &str,
    color: RGBColor,
    size_px: u32,
) -> PlotResult<bool> {
    let p = chart.backend_coord(&at);
    let Some((b, leader)) = placer.place((p.0 as f64, p.1 as f64), text_size(text, size_px)) else {
        return Ok(false);
    };
    // The box has 1 px of air each way.
    let off = (b[0] as i32 + 1 - p.0, b[1] as i32 + 1 - p.1);
    if leader {
        let nx = (p.0 as f64).clamp(b[0], b[2]) as i32 - p.0;
        let ny = (p.1 as f64).clamp(b[1], b[3]) as i32 - p.1;
        chart
            .draw_series([EmptyElement::at(at)
                + PathElement::new(vec![(0, 0), (nx, ny)], color.mix(0.6).stroke_width(1))])
            .map_err(perr)?;
    }
    // A light backing so a line under the label does not cross its text.
    let rel = |x: f64, y: f64| (x as i32 - p.0, y as i32 - p.1);
    chart
        .draw_series([EmptyElement::at(at)
            + Rectangle::new([rel(b[0], b[1]), rel(b[2], b[3])], WHITE.mix(0.7).filled())
            + Text::new(
                text.to_string(),
                off,
                (FONT, size_px).into_font().color(&color),
            )])
        .map_err(perr)?;
    Ok(true)
}

/// A legend entry's sample.
#[derive(Debug, Clone, Copy)]
enum Swatch {
    Line(RGBColor),
    Dashed(RGBColor),
    Dotted(RGBColor),
    Dot(RGBColor),
    Ring(RGBColor),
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
                let text_px = text_size(label, LEGEND_FONT_PX).0;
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
            let dashes = |on: i32, off: i32, c: RGBColor| -> PlotResult {
                let mut s = x;
                while s < x + 22 {
                    area.draw(&PathElement::new(
                        vec![(s, y), ((s + on).min(x + 22), y)],
                        c.stroke_width(2),
                    ))
                    .map_err(perr)?;
                    s += on + off;
                }
                Ok(())
            };
            match *swatch {
                Swatch::Line(c) => area
                    .draw(&PathElement::new(vec![a, b], c.stroke_width(2)))
                    .map_err(perr)?,
                Swatch::Dashed(c) => dashes(8, 6, c)?,
                Swatch::Dotted(c) => dashes(2, 3, c)?,
                Swatch::Dot(c) => area
                    .draw(&Circle::new((x + 11, y), 4, c.filled()))
                    .map_err(perr)?,
                Swatch::Ring(c) => area
                    .draw(&Circle::new((x + 11, y), 6, c.stroke_width(2)))
                    .map_err(perr)?,
                Swatch::Triangle(c) => area
                    .draw(&TriangleMarker::new((x + 11, y), 5, c.filled()))
                    .map_err(perr)?,
                Swatch::Cross(c) => area
                    .draw(&Cross::new((x + 11, y), 5, c.stroke_width(2)))
                    .map_err(perr)?,
                Swatch::Fill(c) => area
                    .draw(&Rectangle::new([(x, y - 6), (x + 22, y + 6)], c.filled()))
                    .map_err(perr)?,
            }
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

/// A dotted vertical line in `chart` at each segment boundary (the
/// segments' starts after the first) over `y`, and each segment's number
/// (`#1`, `#2`, …, as in report.json's `segments`) at the top of its span
/// where there is room.
fn draw_segments(
    chart: &mut Chart<'_, '_>,
    starts_s: &[f64],
    end_s: f64,
    y: &Range<f64>,
) -> PlotResult {
    if starts_s.len() < 2 {
        return Ok(());
    }
    for &b in &starts_s[1..] {
        chart
            .draw_series(DashedLineSeries::new(
                [(b, y.start), (b, y.end)],
                2,
                3,
                BOUNDARY_COLOR.stroke_width(1),
            ))
            .map_err(perr)?;
    }
    let mut placer = Placer::new(frame_of(chart));
    let top = chart.backend_coord(&(0.0, y.end)).1 as f64;
    for (k, &s) in starts_s.iter().enumerate() {
        let e = starts_s.get(k + 1).copied().unwrap_or(end_s);
        let text = format!("#{}", k + 1);
        let (w, h) = text_size(&text, 11);
        let (a, b) = (px(chart, (s, y.end)).0, px(chart, (e, y.end)).0);
        // Centred in the segment, in the top row (a second row if the first is taken).
        for row in 0..2 {
            let cy = top + 3.0 + (row as f64 + 0.5) * (h + 3.0);
            let cx = 0.5 * (a + b);
            let bx = [
                (cx - 0.5 * w).round() - 1.0,
                (cy - 0.5 * h).round() - 1.0,
                (cx + 0.5 * w).round() + 1.0,
                (cy + 0.5 * h).round() + 1.0,
            ];
            // 4 px between neighbouring numbers.
            let spaced = [bx[0] - 2.0, bx[1], bx[2] + 2.0, bx[3]];
            if placer.free(&spaced) {
                placer.taken.push(spaced);
                let at = chart.backend_coord(&(s, y.end));
                chart
                    .draw_series([EmptyElement::at((s, y.end))
                        + Text::new(
                            text.clone(),
                            (bx[0] as i32 + 1 - at.0, bx[1] as i32 + 1 - at.1),
                            (FONT, 11).into_font().color(&BOUNDARY_COLOR),
                        )])
                    .map_err(perr)?;
                break;
            }
        }
    }
    Ok(())
}

fn segment_starts(v: &Verification) -> Vec<f64> {
    v.segments.iter().map(|s| s.start_s).collect()
}

fn legend_segments(legend: &mut Legend, v: &Verification) {
    if v.segments.len() > 1 {
        legend.add(
            format!(
                "segment boundaries (#1…#{} as in report.json)",
                v.segments.len()
            ),
            Swatch::Dotted(BOUNDARY_COLOR),
        );
    }
}

/// Time intervals `[a, b]` of the series where a tension is below the
/// admissible minimum, above its cable's limit, or undefined (singular pose).
fn violations(series: &Series, robot: &Robot, min_n: f64) -> Vec<(f64, f64)> {
    let bad = |f: &Option<Vec<f64>>| match f {
        None => true,
        Some(f) => f.iter().enumerate().any(|(j, &t)| {
            t < min_n - 1e-9 * (1.0 + min_n.abs()) || t > robot.tension_limit_n(j) * (1.0 + 1e-9)
        }),
    };
    let t = &series.t_s;
    let mut out: Vec<(f64, f64)> = Vec::new();
    for (i, f) in series.tension_n.iter().enumerate() {
        if !bad(f) {
            continue;
        }
        // Half a sample spacing each side, so a single sample shows.
        let a = if i > 0 { 0.5 * (t[i - 1] + t[i]) } else { t[i] };
        let b = t.get(i + 1).map_or(t[i], |n| 0.5 * (t[i] + n));
        match out.last_mut() {
            Some(last) if last.1 >= a => last.1 = b,
            _ => out.push((a, b)),
        }
    }
    out
}

/// One horizontal limit line across `x` at `f` [N]: the minimum in long
/// red dashes, a maximum in dark magenta dots.
fn draw_limit(chart: &mut Chart<'_, '_>, x: &Range<f64>, f: f64, max: bool) -> PlotResult {
    let (color, on, off) = if max {
        (MAX_LIMIT_COLOR, 2, 4)
    } else {
        (MIN_LIMIT_COLOR, 10, 5)
    };
    chart
        .draw_series(DashedLineSeries::new(
            [(x.start, f), (x.end, f)],
            on,
            off,
            color.stroke_width(2),
        ))
        .map_err(perr)?;
    Ok(())
}

/// Tensions of all cables against time (Figs. 2.7, 5.6a, 6.7, 7.5): one
/// line per cable (each its own colour and dash), the admissible minimum
/// and (if in range) maximum as distinct lines, numbered segments, the
/// lowest tension as a dot. An infeasible plan says so in its title, and
/// the intervals where a limit is violated are shaded. The tension axis
/// starts at 0 (or below, where a tension is negative).
pub fn tensions_svg(
    series: &Series,
    robot: &Robot,
    v: &Verification,
    title: &str,
) -> PlotResult<String> {
    let mut out = String::new();
    let n = series
        .tension_n
        .iter()
        .flatten()
        .map(Vec::len)
        .next()
        .unwrap_or(robot.cables.len());
    {
        let page = SVGBackend::with_string(&mut out, (960, 580)).into_drawing_area();
        page.fill(&WHITE).map_err(perr)?;
        let all: Vec<f64> = series
            .tension_n
            .iter()
            .flatten()
            .flatten()
            .copied()
            .collect();
        let lo = all
            .iter()
            .copied()
            .chain([v.min_tension_limit_n, v.min_tension.value_n])
            .filter(|f| f.is_finite())
            .fold(0.0, f64::min);
        let mut hi = all
            .iter()
            .copied()
            .chain([v.min_tension_limit_n, v.min_tension.value_n])
            .filter(|f| f.is_finite())
            .fold(lo + 1e-6, f64::max);
        let show_max = v.max_tension_limit_n.is_finite() && v.max_tension_limit_n < 1.5 * hi;
        if show_max {
            hi = hi.max(v.max_tension_limit_n);
        }
        let pad = 0.05 * (hi - lo);
        let y = if lo < 0.0 { lo - pad } else { 0.0 }..hi + pad;
        let x = span(&series.t_s);
        let x = x.start.min(0.0)..x.end.max(v.duration_s.min(x.end + 1.0));
        let bad = violations(series, robot, v.min_tension_limit_n);
        let mut legend = Legend::default();
        for j in 0..n {
            legend.add(
                format!("cable {}", j + 1),
                Swatch::Line(CABLE_COLORS[j % CABLE_COLORS.len()]),
            );
        }
        legend.add(
            format!("minimum {} N", fmt_num(v.min_tension_limit_n, 3)),
            Swatch::Dashed(MIN_LIMIT_COLOR),
        );
        if show_max {
            legend.add(
                format!("maximum {} N", fmt_num(v.max_tension_limit_n, 3)),
                Swatch::Dotted(MAX_LIMIT_COLOR),
            );
        }
        let m = v.min_tension;
        if m.value_n.is_finite() {
            let what = if v.feasible {
                "verified minimum"
            } else {
                "lowest tension"
            };
            legend.add(
                format!(
                    "{what} {} N (cable {}, t = {} s)",
                    fmt_num(m.value_n, 4),
                    m.cable,
                    fmt_num(m.t_s, 3)
                ),
                Swatch::Dot(BLACK),
            );
        }
        if !bad.is_empty() {
            legend.add(
                format!("limit violated ({} intervals)", bad.len()),
                Swatch::Fill(tint(VIOLATION_COLOR, 0.25)),
            );
        }
        legend_segments(&mut legend, v);
        let (root, strip) = legend.split(&page);
        let (caption, color) = if v.feasible {
            (title.to_string(), BLACK)
        } else {
            (format!("INFEASIBLE — {title}"), RGBColor(190, 0, 0))
        };
        let mut chart = ChartBuilder::on(&root)
            .caption(caption, (FONT, 22).into_font().color(&color))
            .margin(14)
            .x_label_area_size(46)
            .y_label_area_size(64)
            .build_cartesian_2d(x.clone(), y.clone())
            .map_err(perr)?;
        draw_mesh(
            &mut chart,
            (&x, &y),
            ("time t [s]", "cable tension f [N]"),
            true,
        )?;
        chart
            .draw_series(bad.iter().map(|&(a, b)| {
                Rectangle::new(
                    [(a, y.start), (b, y.end)],
                    VIOLATION_COLOR.mix(0.25).filled(),
                )
            }))
            .map_err(perr)?;
        draw_segments(&mut chart, &segment_starts(v), x.end, &y)?;
        for j in 0..n {
            let color = CABLE_COLORS[j % CABLE_COLORS.len()];
            // Runs between singular samples.
            let mut run: Vec<(f64, f64)> = Vec::new();
            for (t, f) in series.t_s.iter().zip(&series.tension_n) {
                match f {
                    Some(f) => run.push((*t, f[j])),
                    None if !run.is_empty() => {
                        chart
                            .draw_series(LineSeries::new(
                                std::mem::take(&mut run),
                                color.stroke_width(2),
                            ))
                            .map_err(perr)?;
                    }
                    None => {}
                }
            }
            chart
                .draw_series(LineSeries::new(run, color.stroke_width(2)))
                .map_err(perr)?;
        }
        draw_limit(&mut chart, &x, v.min_tension_limit_n, false)?;
        if show_max {
            draw_limit(&mut chart, &x, v.max_tension_limit_n, true)?;
        }
        if m.value_n.is_finite() {
            chart
                .draw_series([Circle::new((m.t_s, m.value_n), 5, BLACK.filled())])
                .map_err(perr)?;
        }
        legend.draw(&strip)?;
        page.present().map_err(perr)?;
    }
    Ok(dash_cable_lines(out, n))
}

/// One chart of curves against time: `lines` are `(label colour, points)`.
struct Panel<'a> {
    title: String,
    y_desc: &'a str,
    lines: Vec<(RGBColor, Vec<(f64, f64)>)>,
    /// Horizontal limit lines (dotted, as a maximum's).
    limits: Vec<f64>,
}

/// Draw `p` into `area` over the time span `x`, with the segment boundaries.
fn draw_panel(
    area: &DrawingArea<SVGBackend<'_>, Shift>,
    p: &Panel<'_>,
    x: &Range<f64>,
    v: &Verification,
) -> PlotResult {
    let y = padded(
        p.lines
            .iter()
            .flat_map(|l| l.1.iter().map(|q| q.1))
            .chain(p.limits.iter().copied()),
    );
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, (FONT, 16))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(62)
        .build_cartesian_2d(x.clone(), y.clone())
        .map_err(perr)?;
    draw_mesh(&mut chart, (x, &y), ("time t [s]", p.y_desc), false)?;
    draw_segments(&mut chart, &segment_starts(v), x.end, &y)?;
    for (color, pts) in &p.lines {
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))
            .map_err(perr)?;
    }
    for &f in &p.limits {
        draw_limit(&mut chart, x, f, true)?;
    }
    Ok(())
}

/// The components `k` of `values` against `t`, one line each in its axis colour.
fn component_lines(
    t: &[f64],
    values: &[Vector3<f64>],
    comps: &[usize],
) -> Vec<(RGBColor, Vec<(f64, f64)>)> {
    comps
        .iter()
        .map(|&k| {
            (
                AXIS_COLORS[k],
                t.iter().zip(values).map(|(t, v)| (*t, v[k])).collect(),
            )
        })
        .collect()
}

/// Whether any of the components `comps` of `values` differs from 0.
fn moves(values: &[Vector3<f64>], comps: &[usize]) -> bool {
    values
        .iter()
        .any(|v| comps.iter().any(|&k| v[k].abs() > 1e-9))
}

/// Lay `panels` out in rows of `cols`, the legend under them.
fn panel_page(
    panels: &[Panel<'_>],
    cols: usize,
    legend: &Legend,
    (w, row_h): (u32, u32),
    title: &str,
    x: &Range<f64>,
    v: &Verification,
) -> PlotResult<String> {
    let mut out = String::new();
    {
        let rows = panels.len().div_ceil(cols).max(1);
        let probe_h = 60 + rows as u32 * row_h;
        let page = SVGBackend::with_string(&mut out, (w, probe_h + 60)).into_drawing_area();
        page.fill(&WHITE).map_err(perr)?;
        let (root, strip) = legend.split(&page);
        let root = root.titled(title, (FONT, 22)).map_err(perr)?;
        let areas = root.split_evenly((rows, cols));
        for (p, a) in panels.iter().zip(&areas) {
            draw_panel(a, p, x, v)?;
        }
        legend.draw(&strip)?;
        page.present().map_err(perr)?;
    }
    Ok(out)
}

/// Position and orientation, velocity and acceleration against time,
/// translational and, where the orientation moves, angular (Figs. 5.6b,
/// 6.9, 7.6). Only the components that exist are drawn: a planar platform
/// has `x, y` and a rotation about `z`; a constant orientation gets no
/// angular panels.
pub fn motion_svg(
    series: &Series,
    robot: &Robot,
    v: &Verification,
    title: &str,
) -> PlotResult<String> {
    let planar = robot.kind == PlatformKind::Planar;
    let lin: &[usize] = if planar { &[0, 1] } else { &[0, 1, 2] };
    let ang: &[usize] = match robot.kind {
        PlatformKind::PointMass => &[],
        PlatformKind::Planar => &[2],
        PlatformKind::Rigid => &[0, 1, 2],
    };
    let t = &series.t_s;
    let rotation: Vec<Vector3<f64>> = series.orientation.iter().map(|q| q.scaled_axis()).collect();
    let rotates = !ang.is_empty()
        && (moves(&series.angular_velocity_rps, ang)
            || rotation.windows(2).any(|w| (w[1] - w[0]).norm() > 1e-9));
    let mut panels = vec![
        Panel {
            title: "position".into(),
            y_desc: "position p [m]",
            lines: component_lines(t, &series.position_m, lin),
            limits: vec![],
        },
        Panel {
            title: "velocity".into(),
            y_desc: "velocity v [m/s]",
            lines: component_lines(t, &series.velocity_mps, lin),
            limits: vec![],
        },
        Panel {
            title: "acceleration".into(),
            y_desc: "acceleration a [m/s²]",
            lines: component_lines(t, &series.acceleration_mps2, lin),
            limits: vec![],
        },
    ];
    if rotates {
        let (what, w_title, a_title) = if planar {
            (
                "orientation θ (rotation about z)",
                "angular velocity θ̇",
                "angular acceleration θ̈",
            )
        } else {
            (
                "orientation (rotation vector θ·u, fixed frame)",
                "angular velocity ω (body frame)",
                "angular acceleration ω̇ (body frame)",
            )
        };
        panels.push(Panel {
            title: what.into(),
            y_desc: "rotation [rad]",
            lines: component_lines(t, &rotation, ang),
            limits: vec![],
        });
        panels.push(Panel {
            title: w_title.into(),
            y_desc: "ω [rad/s]",
            lines: component_lines(t, &series.angular_velocity_rps, ang),
            limits: vec![],
        });
        panels.push(Panel {
            title: a_title.into(),
            y_desc: "ω̇ [rad/s²]",
            lines: component_lines(t, &series.angular_acceleration_rps2, ang),
            limits: vec![],
        });
    }
    let mut legend = Legend::default();
    for k in 0..3 {
        let c = ["x", "y", "z"][k];
        let text = match (lin.contains(&k), rotates && ang.contains(&k)) {
            (true, true) => format!("{c} (angular: about {c})"),
            (true, false) => c.to_string(),
            (false, true) => format!("about {c} (angular)"),
            (false, false) => continue,
        };
        legend.add(text, Swatch::Line(AXIS_COLORS[k]));
    }
    legend_segments(&mut legend, v);
    panel_page(&panels, 3, &legend, (1320, 300), title, &span(t), v)
}

/// Cable lengths and cable speeds against time, one line per cable, with
/// each winch's speed limit `±max_speed_mps` where the spec gives one —
/// the first thing a winch builder checks.
pub fn cables_svg(
    series: &Series,
    v: &Verification,
    winches: Option<&[WinchModel]>,
    title: &str,
) -> PlotResult<String> {
    let n = series.length_m.first().map_or(0, Vec::len);
    let t = &series.t_s;
    let per_cable = |values: &[Vec<f64>]| -> Vec<(RGBColor, Vec<(f64, f64)>)> {
        (0..n)
            .map(|j| {
                (
                    CABLE_COLORS[j % CABLE_COLORS.len()],
                    t.iter().zip(values).map(|(t, l)| (*t, l[j])).collect(),
                )
            })
            .collect()
    };
    let mut limits: Vec<f64> = winches
        .unwrap_or(&[])
        .iter()
        .map(|w| w.max_speed_mps)
        .filter(|s| s.is_finite())
        .flat_map(|s| [s, -s])
        .collect();
    limits.sort_by(f64::total_cmp);
    limits.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    let mut legend = Legend::default();
    for j in 0..n {
        legend.add(
            format!("cable {}", j + 1),
            Swatch::Line(CABLE_COLORS[j % CABLE_COLORS.len()]),
        );
    }
    if !limits.is_empty() {
        let top = limits.iter().copied().fold(0.0, f64::max);
        legend.add(
            format!("winch speed limit ±{} m/s", fmt_num(top, 3)),
            Swatch::Dotted(MAX_LIMIT_COLOR),
        );
    }
    legend_segments(&mut legend, v);
    let panels = [
        Panel {
            title: "cable length ρ (what the winch winds)".into(),
            y_desc: "length ρ [m]",
            lines: per_cable(&series.length_m),
            limits: vec![],
        },
        Panel {
            title: format!(
                "cable speed ρ̇ (largest |ρ̇| {} m/s)",
                fmt_num(v.cable_speed_max_mps, 3)
            ),
            y_desc: "speed ρ̇ [m/s]",
            lines: per_cable(&series.length_rate_mps),
            limits,
        },
    ];
    let svg = panel_page(&panels, 1, &legend, (1000, 300), title, &span(t), v)?;
    Ok(dash_cable_lines(svg, n))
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
/// Label font of points in the path views [px].
const POINT_LABEL_PX: u32 = 12;

/// Points closer than this on screen share one label [px].
const SAME_SPOT_PX: f64 = 4.0;

/// Group the points `at` [px] that fall on the same spot: each group's
/// first index and its members' labels joined (`P1,P11`).
fn same_spot_groups(at: &[(f64, f64)], labels: &[&str]) -> Vec<(usize, String)> {
    let mut groups: Vec<(usize, Vec<usize>)> = Vec::new();
    for (i, p) in at.iter().enumerate() {
        match groups.iter_mut().find(|(g, _)| {
            let q = at[*g];
            (p.0 - q.0).hypot(p.1 - q.1) < SAME_SPOT_PX
        }) {
            Some((_, members)) => members.push(i),
            None => groups.push((i, vec![i])),
        }
    }
    groups
        .into_iter()
        .map(|(g, members)| {
            let mut names: Vec<&str> = Vec::new();
            for m in members {
                if !names.contains(&labels[m]) {
                    names.push(labels[m]);
                }
            }
            (g, names.join(","))
        })
        .collect()
}

/// The sample of `series` nearest to `t` (the series is in time order).
fn nearest_sample(series: &Series, t: f64) -> Option<usize> {
    if series.t_s.is_empty() {
        return None;
    }
    let i = series.t_s.partition_point(|&s| s < t);
    Some(match i {
        0 => 0,
        i if i >= series.t_s.len() => series.t_s.len() - 1,
        i if t - series.t_s[i - 1] < series.t_s[i] - t => i - 1,
        i => i,
    })
}

/// Tilt needles of a spatial rigid platform: `(where, unit z axis of the
/// platform)` at the markers (else at spread instants); empty when the
/// platform never tilts.
fn tilt_needles(series: &Series, view: &View) -> Vec<(Vector3<f64>, Vector3<f64>)> {
    let mut at: Vec<usize> = view
        .markers
        .iter()
        .filter_map(|m| m.t_s.and_then(|t| nearest_sample(series, t)))
        .collect();
    if at.is_empty() {
        at = distinct_instants(series);
    }
    let needles: Vec<(Vector3<f64>, Vector3<f64>)> = at
        .into_iter()
        .map(|i| (series.position_m[i], series.orientation[i] * Vector3::z()))
        .collect();
    if needles.iter().all(|(_, n)| n.z > 1.0 - 1e-6) {
        return Vec::new();
    }
    needles
}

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
    let loops = |s: &[WorkspaceSlice]| -> Vec<Vec<(f64, f64)>> {
        s.iter()
            .map(|s| s.boundary_m.iter().map(pt).collect())
            .collect()
    };
    // Top view and plane: the slices as loops. Side view: the outline
    // through the slices over the whole height, anchors to below the path.
    let slices: Vec<Vec<(f64, f64)>> = if proj.in_plane {
        loops(&view.workspace)
    } else if view.profile.is_empty() {
        vec![edge_on_outline(&loops(&view.workspace))]
    } else {
        vec![edge_on_outline(&loops(&view.profile))]
    };
    let marks: Vec<(f64, f64)> = view.markers.iter().map(|m| pt(&m.position_m)).collect();
    let instants = if robot.kind == PlatformKind::Planar {
        distinct_instants(series)
    } else {
        Vec::new()
    };
    // Where the drawn platform instants reach (planar robots).
    let bodies: Vec<(f64, f64)> = instants
        .iter()
        .flat_map(|&i| {
            let (p, q) = (series.position_m[i], series.orientation[i]);
            robot.cables.iter().map(move |c| p + q * c.attach_m)
        })
        .map(|p| pt(&p))
        .collect();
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
        .build_cartesian_2d(x.clone(), y.clone())
        .map_err(perr)?;
    draw_mesh(&mut chart, (&x, &y), (proj.h_desc, proj.v_desc), false)?;
    // Outlines closed inside the frame.
    for s in &slices {
        let clipped = clip_to_rect(s, &x, &y);
        let closed: Vec<(f64, f64)> = clipped.iter().chain(clipped.first()).copied().collect();
        chart
            .draw_series(LineSeries::new(
                closed,
                WORKSPACE_COLOR.mix(0.8).stroke_width(1),
            ))
            .map_err(perr)?;
    }
    for &i in &instants {
        draw_platform(&mut chart, robot, series, i, &pt)?;
    }
    chart
        .draw_series(LineSeries::new(
            path.iter().copied(),
            PATH_COLOR.stroke_width(2),
        ))
        .map_err(perr)?;
    draw_direction(&mut chart, &path)?;
    if let Some(&start) = path.first() {
        chart
            .draw_series([Circle::new(start, 8, START_COLOR.stroke_width(2))])
            .map_err(perr)?;
    }
    let needles = if robot.kind == PlatformKind::Rigid && proj.in_plane {
        tilt_needles(series, view)
    } else {
        Vec::new()
    };
    if !needles.is_empty() {
        let longest = needles
            .iter()
            .map(|(_, n)| n.x.hypot(n.y))
            .fold(1e-9, f64::max);
        let scale = 0.08 * (x.end - x.start) / longest;
        for (p, n) in &needles {
            let a = pt(p);
            let b = (a.0 + scale * n.x, a.1 + scale * n.y);
            chart
                .draw_series(LineSeries::new([a, b], TILT_COLOR.stroke_width(2)))
                .map_err(perr)?;
        }
    }
    chart
        .draw_series(
            anchors
                .iter()
                .map(|p| TriangleMarker::new(*p, 7, ANCHOR_COLOR.filled())),
        )
        .map_err(perr)?;
    for kind in marker_kinds(&view.markers) {
        let color = marker_color(kind);
        chart
            .draw_series(
                marks
                    .iter()
                    .zip(&view.markers)
                    .filter(|(_, m)| m.kind == kind)
                    .map(|(p, _)| Circle::new(*p, 5, color.filled())),
            )
            .map_err(perr)?;
    }
    // Labels last, each where it overlaps no other label or point.
    let mut placer = Placer::new(frame_of(&chart));
    let anchors_px: Vec<(f64, f64)> = anchors.iter().map(|p| px(&chart, *p)).collect();
    let marks_px: Vec<(f64, f64)> = marks.iter().map(|p| px(&chart, *p)).collect();
    for p in anchors_px.iter().chain(&marks_px) {
        placer.block_point(*p, 6.0);
    }
    if let Some(&s) = path.first() {
        placer.block_point(px(&chart, s), 9.0);
    }
    let names: Vec<String> = (1..=anchors.len()).map(|j| format!("B{j}")).collect();
    let refs: Vec<&str> = names.iter().map(String::as_str).collect();
    for (i, text) in same_spot_groups(&anchors_px, &refs) {
        draw_label(
            &mut chart,
            &mut placer,
            anchors[i],
            &text,
            ANCHOR_COLOR,
            POINT_LABEL_PX,
        )?;
    }
    if let Some(&s) = path.first() {
        draw_label(
            &mut chart,
            &mut placer,
            s,
            "start",
            START_COLOR,
            POINT_LABEL_PX,
        )?;
    }
    let refs: Vec<&str> = view.markers.iter().map(|m| m.label.as_str()).collect();
    for (i, text) in same_spot_groups(&marks_px, &refs) {
        let color = marker_color(view.markers[i].kind);
        draw_label(
            &mut chart,
            &mut placer,
            marks[i],
            &text,
            color,
            POINT_LABEL_PX,
        )?;
    }
    if proj.in_plane && robot.kind != PlatformKind::Planar {
        // Slices with the same outline (a point mass's are) share a label.
        let tol = 0.005 * (x.end - x.start);
        let mut groups: Vec<(usize, Vec<f64>)> = Vec::new();
        for (i, w) in view.workspace.iter().enumerate() {
            let same = |g: &usize| {
                slices[*g].len() == slices[i].len()
                    && slices[*g]
                        .iter()
                        .zip(&slices[i])
                        .all(|(a, b)| (a.0 - b.0).hypot(a.1 - b.1) < tol)
            };
            match groups.iter_mut().find(|(g, _)| same(g)) {
                Some((_, hs)) => hs.push(w.height_m),
                None => groups.push((i, vec![w.height_m])),
            }
        }
        for (g, hs) in groups {
            let clipped = clip_to_rect(&slices[g], &x, &y);
            if let Some(&right) = clipped.iter().max_by(|a, b| a.0.total_cmp(&b.0)) {
                let zs: Vec<String> = hs.iter().map(|h| fmt_num(*h, 2)).collect();
                let text = match zs.len() {
                    1 => format!("slice z = {} m", zs[0]),
                    _ => format!("slices z = {} m", zs.join(", ")),
                };
                draw_label(&mut chart, &mut placer, right, &text, WORKSPACE_COLOR, 11)?;
            }
        }
    }
    for &i in &instants {
        let text = format!("t = {} s", fmt_num(series.t_s[i], 2));
        let at = pt(&series.position_m[i]);
        draw_label(&mut chart, &mut placer, at, &text, PLATFORM_COLOR, 11)?;
    }
    Ok(())
}

/// Arrowheads along `path` in its direction of travel, evenly spaced on
/// screen.
fn draw_direction(chart: &mut Chart<'_, '_>, path: &[(f64, f64)]) -> PlotResult {
    let p: Vec<(f64, f64)> = path.iter().map(|q| px(chart, *q)).collect();
    let mut arc = vec![0.0];
    for w in p.windows(2) {
        let d = (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1);
        arc.push(arc[arc.len() - 1] + d);
    }
    let total = arc.last().copied().unwrap_or(0.0);
    if total < 40.0 {
        return Ok(());
    }
    let count = ((total / 150.0) as usize).clamp(2, 12);
    for k in 0..count {
        let s = total * (k as f64 + 0.5) / count as f64;
        let i = arc.partition_point(|&a| a < s).clamp(1, p.len() - 1);
        // Direction over a few pixels of path either side.
        let (mut a, mut b) = (i - 1, i);
        while a > 0 && arc[i] - arc[a] < 4.0 {
            a -= 1;
        }
        while b + 1 < p.len() && arc[b] - arc[i] < 4.0 {
            b += 1;
        }
        let (dx, dy) = (p[b].0 - p[a].0, p[b].1 - p[a].1);
        let len = dx.hypot(dy);
        if len < 1e-9 {
            continue;
        }
        let (ux, uy) = (dx / len, dy / len);
        let wing = |side: f64| {
            (
                (-9.0 * ux - side * 5.0 * uy).round() as i32,
                (-9.0 * uy + side * 5.0 * ux).round() as i32,
            )
        };
        chart
            .draw_series([EmptyElement::at(path[i])
                + Polygon::new(vec![(0, 0), wing(1.0), wing(-1.0)], PATH_COLOR.filled())])
            .map_err(perr)?;
    }
    Ok(())
}

/// The marker kinds present, in order of first appearance.
fn marker_kinds(markers: &[Marker]) -> Vec<MarkerKind> {
    let mut kinds = Vec::new();
    for m in markers {
        if !kinds.contains(&m.kind) {
            kinds.push(m.kind);
        }
    }
    kinds
}

fn marker_color(kind: MarkerKind) -> RGBColor {
    let (r, g, b) = kind.rgb();
    RGBColor(r, g, b)
}

/// Legend entries of the marker kinds present, with how they are numbered.
fn legend_markers(legend: &mut Legend, markers: &[Marker]) {
    for kind in marker_kinds(markers) {
        let first = markers
            .iter()
            .find(|m| m.kind == kind)
            .map(|m| m.label.as_str());
        let prefix: String = first
            .unwrap_or("")
            .chars()
            .take_while(|c| c.is_alphabetic())
            .collect();
        let text = match prefix.as_str() {
            "" => kind.name().to_string(),
            p => format!("{} ({p}…)", kind.name()),
        };
        legend.add(text, Swatch::Dot(marker_color(kind)));
    }
}

/// Up to [`PLATFORM_INSTANTS`] sample indices spread over the motion whose
/// poses differ visibly (a periodic motion repeats itself: evenly spaced
/// instants over several cycles would coincide).
fn distinct_instants(series: &Series) -> Vec<usize> {
    let n = series.t_s.len();
    if n == 0 {
        return Vec::new();
    }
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
/// sample `i` (Figs. 3.8, 3.10), light so the path stays visible on top.
fn draw_platform(
    chart: &mut Chart<'_, '_>,
    robot: &Robot,
    series: &Series,
    i: usize,
    pt: &dyn Fn(&Vector3<f64>) -> (f64, f64),
) -> PlotResult {
    let (p, q) = (series.position_m[i], series.orientation[i]);
    let attach: Vec<(f64, f64)> = robot
        .cables
        .iter()
        .map(|c| pt(&(p + q * c.attach_m)))
        .collect();
    for (c, a) in robot.cables.iter().zip(&attach) {
        chart
            .draw_series(LineSeries::new(
                [pt(&c.base_m), *a],
                GUIDE_COLOR.mix(0.35).stroke_width(1),
            ))
            .map_err(perr)?;
    }
    let mut outline = attach.clone();
    outline.sort_by(|a, b| a.0.total_cmp(&b.0));
    chart
        .draw_series(LineSeries::new(
            outline,
            PLATFORM_COLOR.mix(0.45).stroke_width(3),
        ))
        .map_err(perr)?;
    Ok(())
}

/// Top and side view of the path (Figs. 5.4, 6.5, 7.7) with the anchors,
/// the static workspace (top: slices at labelled heights; side: its
/// outline from the anchors to below the path), the start and direction
/// of travel, the markers (coincident ones share a label) and, for a
/// tilting rigid platform, its tilt; for a planar robot the motion plane
/// with the platform drawn at several labelled instants (Figs. 3.8, 3.10).
pub fn path_svg(series: &Series, robot: &Robot, view: &View, title: &str) -> PlotResult<String> {
    let mut out = String::new();
    {
        let planar = robot.kind == PlatformKind::Planar;
        let (w, h) = if planar {
            (760u32, 700u32)
        } else {
            (1240, 640)
        };
        let page = SVGBackend::with_string(&mut out, (w, h)).into_drawing_area();
        page.fill(&WHITE).map_err(perr)?;
        let mut legend = Legend::default();
        legend.add(
            "path (arrows: direction of travel)",
            Swatch::Line(PATH_COLOR),
        );
        legend.add("start", Swatch::Ring(START_COLOR));
        let ws = match (robot.kind, planar) {
            (PlatformKind::PointMass, _) => "static workspace",
            (_, true) => "static workspace (at the start orientation)",
            _ => "static workspace (at the start orientation)",
        };
        let ws = if planar {
            ws.to_string()
        } else {
            format!("{ws}: top, slices at their z; side, its outline")
        };
        legend.add(ws, Swatch::Line(WORKSPACE_COLOR));
        legend.add("anchors B1…", Swatch::Triangle(ANCHOR_COLOR));
        if planar {
            legend.add(
                format!(
                    "platform and cables at {} instants (t labelled)",
                    distinct_instants(series).len()
                ),
                Swatch::Line(PLATFORM_COLOR),
            );
        }
        let needles = if robot.kind == PlatformKind::Rigid {
            tilt_needles(series, view)
        } else {
            Vec::new()
        };
        if let Some(max) = needles
            .iter()
            .map(|(_, n)| n.z.clamp(-1.0, 1.0).acos())
            .reduce(f64::max)
        {
            legend.add(
                format!(
                    "tilt: platform z axis seen from above (longest {} rad)",
                    fmt_num(max, 2)
                ),
                Swatch::Line(TILT_COLOR),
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

/// A region to draw as filled polygons (attainable or intermediate-point
/// region, Figs. 5.3, 5.5, 6.8, or the screened grid cells of one
/// outcome), in the horizontal plane.
#[derive(Debug, Clone, PartialEq)]
pub struct Region {
    pub label: String,
    /// Boundaries `(x, y)` [m] of its polygons, each in order.
    pub polygons_m: Vec<Vec<(f64, f64)>>,
    pub rgb: (u8, u8, u8),
}

/// Opacity of region fills: the fill is this tint of the region's colour
/// over white, drawn opaque in order, so what shows (also where regions
/// overlap: the later one is on top) is the legend's colour.
const REGION_ALPHA: f64 = 0.45;

/// Regions as filled polygons (drawn in order, each on top of the ones
/// before), the static workspace slice at their height, the anchors and
/// the points of interest.
pub fn regions_svg(
    regions: &[Region],
    points: &[Marker],
    robot: &Robot,
    workspace: &[(f64, f64)],
    title: &str,
) -> PlotResult<String> {
    let mut out = String::new();
    {
        let (w, h) = (800u32, 760u32);
        let page = SVGBackend::with_string(&mut out, (w, h)).into_drawing_area();
        page.fill(&WHITE).map_err(perr)?;
        let color = |r: &Region| RGBColor(r.rgb.0, r.rgb.1, r.rgb.2);
        let mut legend = Legend::default();
        for r in regions {
            legend.add(r.label.clone(), Swatch::Fill(tint(color(r), REGION_ALPHA)));
        }
        if !workspace.is_empty() {
            legend.add(
                "static workspace at this height",
                Swatch::Line(WORKSPACE_COLOR),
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
                .flat_map(|r| r.polygons_m.iter().flatten())
                .chain(&anchors)
                .chain(&marks)
                .chain(workspace)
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
            .build_cartesian_2d(x.clone(), y.clone())
            .map_err(perr)?;
        draw_mesh(&mut chart, (&x, &y), ("x [m]", "y [m]"), false)?;
        for r in regions {
            let c = color(r);
            chart
                .draw_series(
                    r.polygons_m
                        .iter()
                        .map(|p| Polygon::new(p.clone(), tint(c, REGION_ALPHA).filled())),
                )
                .map_err(perr)?;
            for p in r.polygons_m.iter().filter(|p| p.len() > 4) {
                let closed: Vec<(f64, f64)> = p.iter().chain(p.first()).copied().collect();
                chart
                    .draw_series(LineSeries::new(closed, c.stroke_width(1)))
                    .map_err(perr)?;
            }
        }
        if !workspace.is_empty() {
            let closed: Vec<(f64, f64)> =
                workspace.iter().chain(workspace.first()).copied().collect();
            chart
                .draw_series(LineSeries::new(closed, WORKSPACE_COLOR.stroke_width(2)))
                .map_err(perr)?;
        }
        chart
            .draw_series(
                anchors
                    .iter()
                    .map(|p| TriangleMarker::new(*p, 7, ANCHOR_COLOR.filled())),
            )
            .map_err(perr)?;
        for (p, m) in marks.iter().zip(points) {
            chart
                .draw_series([Circle::new(*p, 5, marker_color(m.kind).filled())])
                .map_err(perr)?;
        }
        let mut placer = Placer::new(frame_of(&chart));
        let anchors_px: Vec<(f64, f64)> = anchors.iter().map(|p| px(&chart, *p)).collect();
        let marks_px: Vec<(f64, f64)> = marks.iter().map(|p| px(&chart, *p)).collect();
        for p in anchors_px.iter().chain(&marks_px) {
            placer.block_point(*p, 6.0);
        }
        let names: Vec<String> = (1..=anchors.len()).map(|j| format!("B{j}")).collect();
        let refs: Vec<&str> = names.iter().map(String::as_str).collect();
        for (i, text) in same_spot_groups(&anchors_px, &refs) {
            draw_label(
                &mut chart,
                &mut placer,
                anchors[i],
                &text,
                ANCHOR_COLOR,
                POINT_LABEL_PX,
            )?;
        }
        let refs: Vec<&str> = points.iter().map(|m| m.label.as_str()).collect();
        for (i, text) in same_spot_groups(&marks_px, &refs) {
            let c = marker_color(points[i].kind);
            draw_label(&mut chart, &mut placer, marks[i], &text, c, POINT_LABEL_PX)?;
        }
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
/// optimum marked (Fig. 7.4). A transition swept at one phase only (it
/// leaves rest) is a dot, not a line; phases with no feasible `T` (the
/// gaps in a curve) are marked on the phase axis.
pub fn sweep_svg(curves: &[SweepCurve], title: &str) -> PlotResult<String> {
    let mut out = String::new();
    {
        let page = SVGBackend::with_string(&mut out, (960, 600)).into_drawing_area();
        page.fill(&WHITE).map_err(perr)?;
        let mut legend = Legend::default();
        let single = |c: &SweepCurve| c.points.len() < 2;
        for (k, c) in curves.iter().enumerate() {
            let color = CABLE_COLORS[k % CABLE_COLORS.len()];
            legend.add(
                format!(
                    "{} (T = {} s at ωδ = {} rad)",
                    c.label,
                    fmt_num(c.chosen.1, 3),
                    fmt_num(c.chosen.0, 3)
                ),
                if single(c) {
                    Swatch::Dot(color)
                } else {
                    Swatch::Line(color)
                },
            );
        }
        legend.add("chosen optimum", Swatch::Cross(BLACK));
        let gaps = curves
            .iter()
            .any(|c| c.points.iter().any(|p| p.1.is_none()));
        if gaps {
            legend.add(
                "no feasible T at this phase (curve gap)",
                Swatch::Triangle(GUIDE_COLOR),
            );
        }
        let (root, strip) = legend.split(&page);
        let ts = curves
            .iter()
            .flat_map(|c| c.points.iter().filter_map(|p| p.1).chain([c.chosen.1]));
        let top = ts.fold(1e-6, f64::max);
        let y = 0.0..top * 1.08;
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
            .build_cartesian_2d(x.clone(), y.clone())
            .map_err(perr)?;
        draw_mesh(
            &mut chart,
            (&x, &y),
            (
                "departure phase ωδ [rad]",
                "shortest feasible duration T_min [s]",
            ),
            true,
        )?;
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
                if r.len() == 1 {
                    chart
                        .draw_series([Circle::new(r[0], 5, color.filled())])
                        .map_err(perr)?;
                } else {
                    chart
                        .draw_series(LineSeries::new(r, color.stroke_width(2)))
                        .map_err(perr)?;
                }
            }
            chart
                .draw_series(
                    c.points
                        .iter()
                        .filter(|p| p.1.is_none())
                        .map(|p| TriangleMarker::new((p.0, 0.0), 4, GUIDE_COLOR.filled())),
                )
                .map_err(perr)?;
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
        legend.add("maximum velocity curve", Swatch::Line(MIN_LIMIT_COLOR));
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
        draw_mesh(
            &mut chart,
            (&(0.0..len), &(0.0..top)),
            ("path coordinate s [m]", "path speed ṡ [m/s]"),
            true,
        )?;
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
            .draw_series(LineSeries::new(
                clip(&c.upper),
                MIN_LIMIT_COLOR.stroke_width(2),
            ))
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
/// `winches` (the spec's, if any) give the speed limits in `cables.svg`.
pub fn plan_plots(
    series: &Series,
    robot: &Robot,
    view: &View,
    v: &Verification,
    winches: Option<&[WinchModel]>,
    name: &str,
) -> PlotResult<Vec<(String, String)>> {
    Ok(vec![
        (
            "tensions.svg".into(),
            tensions_svg(series, robot, v, &format!("Cable tensions — {name}"))?,
        ),
        (
            "motion.svg".into(),
            motion_svg(series, robot, v, &format!("Platform motion — {name}"))?,
        ),
        (
            "cables.svg".into(),
            cables_svg(
                series,
                v,
                winches,
                &format!("Cable lengths and speeds — {name}"),
            )?,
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
                polygons_m: vec![square(0.0, 0.5)],
                rgb: (44, 160, 44),
            },
            Region {
                label: "intermediate points".into(),
                polygons_m: vec![square(0.8, 0.2)],
                rgb: (255, 127, 14),
            },
        ];
        let points = [Marker {
            kind: MarkerKind::Target,
            position_m: Vector3::new(0.2, 0.1, -1.2),
            t_s: None,
            label: "P1".into(),
        }];
        let svg = regions_svg(&regions, &points, &Robot::laval_3dof(), &[], "regions").unwrap();
        // Two region fills (+ their legend swatches are rects, not polygons).
        assert_eq!(
            elements(&svg, "polygon"),
            2 + 3 + 1,
            "fills, anchor triangles, legend triangle"
        );
        let labels = texts(&svg);
        for l in ["P1", "attainable", "intermediate points", "target (P…)"] {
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

    #[test]
    fn tick_labels_never_read_negative_zero() {
        for r in [
            -1.0..1.0,
            -0.05..0.05,
            -0.3..0.0001,
            -2.0e-4..3.0e-4,
            -12.0..7.5,
        ] {
            let f = tick_format(&r);
            let ticks = RangedCoordf64::from(r.clone()).key_points(TICKS);
            let labels: Vec<String> = ticks.iter().map(&f).collect();
            assert!(
                labels.iter().all(|l| !is_negative_zero(l)),
                "{r:?}: {labels:?}"
            );
            // One number of decimals per axis, enough to tell ticks apart.
            let d: Vec<usize> = labels
                .iter()
                .map(|l| l.split('.').nth(1).map_or(0, str::len))
                .collect();
            assert!(d.windows(2).all(|w| w[0] == w[1]), "{labels:?}");
            let mut u = labels.clone();
            u.dedup();
            assert_eq!(u.len(), labels.len(), "{labels:?}");
        }
        assert_eq!(fmt_num(-0.0001, 2), "0.00");
        assert_eq!(fmt_num(-0.5, 1), "-0.5");
    }

    #[test]
    fn clipping_closes_an_outline_along_the_frame() {
        let big = [(-5.0, -5.0), (5.0, -5.0), (5.0, 5.0), (-5.0, 5.0)];
        let c = clip_to_rect(&big, &(-1.0..1.0), &(-2.0..2.0));
        assert_eq!(c.len(), 4);
        assert!(c.iter().all(|p| p.0.abs() <= 1.0 && p.1.abs() <= 2.0));
        let inside = [(0.0, 0.0), (0.5, 0.0), (0.0, 0.5)];
        assert_eq!(clip_to_rect(&inside, &(-1.0..1.0), &(-1.0..1.0)), inside);
    }

    #[test]
    fn labels_of_crowded_points_do_not_overlap() {
        let mut placer = Placer::new([0.0, 0.0, 400.0, 300.0]);
        let at: Vec<(f64, f64)> = (0..30).map(|k| (200.0 + (k % 5) as f64, 150.0)).collect();
        for p in &at {
            placer.block_point(*p, 6.0);
        }
        let n = placer.taken.len();
        for p in &at {
            assert!(placer.place(*p, text_size("P10", POINT_LABEL_PX)).is_some());
        }
        let labels = &placer.taken[n..];
        for (i, a) in labels.iter().enumerate() {
            for b in &labels[i + 1..] {
                assert!(!boxes_overlap(a, b), "{a:?} {b:?}");
            }
            for b in &placer.taken[..n] {
                assert!(!boxes_overlap(a, b), "label {a:?} on a point {b:?}");
            }
        }
        // Points on one spot share one label.
        let g = same_spot_groups(&[(0.0, 0.0), (50.0, 0.0), (1.0, 1.0)], &["P1", "P2", "P11"]);
        assert_eq!(g, vec![(0, "P1,P11".to_string()), (1, "P2".to_string())]);
    }

    #[test]
    fn a_single_point_sweep_is_a_dot() {
        let curve = SweepCurve {
            label: "transition 1: rest (start) → item 1".into(),
            points: vec![(0.0, Some(2.0))],
            chosen: (0.0, 2.0),
        };
        let svg = sweep_svg(&[curve], "sweep").unwrap();
        // The point and its legend swatch are circles; no data polyline.
        assert_eq!(elements(&svg, "circle"), 2);
        let doc = roxmltree::Document::parse(&svg).unwrap();
        assert!(
            !doc.descendants()
                .any(|n| n.has_tag_name("polyline") && n.attribute("stroke") == Some("#1F77B4"))
        );
    }
}
