//! Where a plan breaks its tension limits: every interval of time in
//! which a cable's tension is below the admissible minimum or above its
//! cable's maximum ([`Robot::tension_limit_n`]), and where the structure
//! matrix is singular (no tensions at all), collected in the output
//! stage's single pass over the verification samples.
//!
//! Bounded: per cable and bound the first [`KEPT_PER_CABLE`] intervals are
//! kept and the rest only counted ("… and N more"); the union shaded in
//! `tensions.svg` keeps at most [`KEPT_SHADED`] intervals (later ones are
//! merged into the last).
//!
//! The samples are the verification's uniform grid; the verification also
//! refines the extremes between grid points, so a violation it finds only
//! there (a dip narrower than a sample spacing) is added as the interval
//! of that instant, and a refined extreme inside an interval becomes its
//! worst value.

use cspr_core::feasibility::{Extremum, OverLimit, Sample, Verification};
use cspr_core::robot::{MAX_CABLES, Robot, within_lower, within_upper};
use serde_json::{Value, json};
use std::fmt::Write as _;

/// Intervals kept per cable and bound (the rest are counted).
pub const KEPT_PER_CABLE: usize = 10;
/// Intervals kept in the union over all cables (shaded in `tensions.svg`).
pub const KEPT_SHADED: usize = 1000;

/// Which limit an interval violates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bound {
    /// Below the admissible minimum `min_tension_n`.
    Min,
    /// Above the cable's maximum tension.
    Max,
}

impl Bound {
    pub fn name(self) -> &'static str {
        match self {
            Bound::Min => "min",
            Bound::Max => "max",
        }
    }
}

/// One interval of consecutive violating samples of one cable and bound.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    /// Numbered from 1.
    pub cable: usize,
    pub bound: Bound,
    pub limit_n: f64,
    pub start_s: f64,
    pub end_s: f64,
    /// The lowest (below the minimum) or highest (above the maximum) tension.
    pub worst_n: f64,
    pub worst_at_s: f64,
}

impl Interval {
    fn deeper(&self, value_n: f64) -> bool {
        match self.bound {
            Bound::Min => value_n < self.worst_n,
            Bound::Max => value_n > self.worst_n,
        }
    }
}

/// The intervals of one cable and bound (or of the singular poses).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Track {
    /// The first [`KEPT_PER_CABLE`] intervals, in time order.
    pub kept: Vec<Interval>,
    /// Intervals after those.
    pub more: usize,
    open: Option<Interval>,
}

impl Track {
    /// Extend the open interval by a violating sample at `t_s` (or open one).
    fn violate(&mut self, base: Interval, t_s: f64, value_n: f64) {
        match &mut self.open {
            Some(i) => {
                i.end_s = t_s;
                if i.deeper(value_n) {
                    i.worst_n = value_n;
                    i.worst_at_s = t_s;
                }
            }
            None => {
                self.open = Some(Interval {
                    start_s: t_s,
                    end_s: t_s,
                    worst_n: value_n,
                    worst_at_s: t_s,
                    ..base
                })
            }
        }
    }

    /// A sample within the limit: the open interval (if any) is closed.
    fn close(&mut self) {
        if let Some(i) = self.open.take() {
            if self.kept.len() < KEPT_PER_CABLE {
                self.kept.push(i);
            } else {
                self.more += 1;
            }
        }
    }

    /// Every interval found, kept or counted.
    pub fn count(&self) -> usize {
        self.kept.len() + self.more
    }

    /// A refined extreme `value_n` at `t_s`: the worst value of the kept
    /// interval within `slack_s` of it, else an interval of that instant.
    fn refine(&mut self, base: Interval, t_s: f64, value_n: f64, slack_s: f64) {
        let near = self
            .kept
            .iter_mut()
            .find(|i| i.start_s - slack_s <= t_s && t_s <= i.end_s + slack_s);
        match near {
            Some(i) => {
                if i.deeper(value_n) {
                    i.worst_n = value_n;
                    i.worst_at_s = t_s;
                }
            }
            None if self.more == 0 => {
                let at = self.kept.partition_point(|i| i.start_s < t_s);
                self.kept.insert(
                    at,
                    Interval {
                        start_s: t_s,
                        end_s: t_s,
                        worst_n: value_n,
                        worst_at_s: t_s,
                        ..base
                    },
                );
                if self.kept.len() > KEPT_PER_CABLE {
                    self.kept.pop();
                    self.more += 1;
                }
            }
            // Beyond the kept intervals: counted among the others.
            None => self.more += 1,
        }
    }
}

/// Collects the violations of a plan sample by sample ([`Violations::push`]).
#[derive(Debug, Clone)]
pub struct Violations {
    min_n: f64,
    limits_n: [f64; MAX_CABLES],
    cables: usize,
    /// Per cable: below the minimum, above the maximum.
    tracks: Vec<[Track; 2]>,
    /// Singular poses (no tensions): `cable` 0, bound `Min`, limit NaN.
    pub singular: Track,
    /// The union over cables and bounds, for shading.
    shaded: Vec<(f64, f64)>,
    /// Whether the previous sample violated anything.
    was_bad: bool,
    spacing_s: f64,
    last_t_s: Option<f64>,
}

impl Violations {
    pub fn new(robot: &Robot, min_tension_n: f64) -> Violations {
        let mut limits_n = [f64::INFINITY; MAX_CABLES];
        for (j, l) in limits_n.iter_mut().enumerate().take(robot.cables.len()) {
            *l = robot.tension_limit_n(j);
        }
        Violations {
            min_n: min_tension_n,
            limits_n,
            cables: robot.cables.len(),
            tracks: vec![Default::default(); robot.cables.len()],
            singular: Track::default(),
            shaded: Vec::new(),
            was_bad: false,
            spacing_s: 0.0,
            last_t_s: None,
        }
    }

    fn base(&self, cable: usize, bound: Bound) -> Interval {
        Interval {
            cable,
            bound,
            limit_n: match bound {
                Bound::Min => self.min_n,
                Bound::Max => self.limits_n[cable - 1],
            },
            start_s: 0.0,
            end_s: 0.0,
            worst_n: f64::NAN,
            worst_at_s: 0.0,
        }
    }

    /// The next sample (in time order).
    pub fn push(&mut self, s: &Sample) {
        if let Some(t) = self.last_t_s {
            self.spacing_s = self.spacing_s.max(s.t_s - t);
        }
        self.last_t_s = Some(s.t_s);
        let mut bad = false;
        match &s.tensions {
            None => {
                bad = true;
                let base = self.base_singular();
                self.singular.violate(base, s.t_s, f64::NAN);
            }
            Some(t) => {
                self.singular.close();
                for j in 0..self.cables.min(t.n) {
                    let f = t.tension_n[j];
                    let checks = [
                        (Bound::Min, !within_lower(f, self.min_n)),
                        (Bound::Max, !within_upper(f, self.limits_n[j])),
                    ];
                    for (k, (bound, violated)) in checks.into_iter().enumerate() {
                        if violated {
                            bad = true;
                            let base = self.base(j + 1, bound);
                            self.tracks[j][k].violate(base, s.t_s, f);
                        } else {
                            self.tracks[j][k].close();
                        }
                    }
                }
            }
        }
        if bad {
            let full = self.shaded.len() >= KEPT_SHADED;
            match self.shaded.last_mut() {
                Some(last) if self.was_bad || full => last.1 = s.t_s,
                _ => self.shaded.push((s.t_s, s.t_s)),
            }
        }
        self.was_bad = bad;
    }

    fn base_singular(&self) -> Interval {
        Interval {
            cable: 0,
            bound: Bound::Min,
            limit_n: f64::NAN,
            start_s: 0.0,
            end_s: 0.0,
            worst_n: f64::NAN,
            worst_at_s: 0.0,
        }
    }

    /// After the last sample: close the open intervals and add what the
    /// verification's refinement found between samples.
    pub fn finish(self, v: &Verification) -> Violations {
        self.finish_extremes(v.min_tension, v.over_limit)
    }

    /// [`Violations::finish`] with the verification's refined lowest
    /// tension `m` and highest excess `over`.
    fn finish_extremes(mut self, m: Extremum, over: Option<OverLimit>) -> Violations {
        self.singular.close();
        for t in self.tracks.iter_mut().flatten() {
            t.close();
        }
        let slack = self.spacing_s;
        if (1..=self.cables).contains(&m.cable) && !within_lower(m.value_n, self.min_n) {
            let base = self.base(m.cable, Bound::Min);
            self.tracks[m.cable - 1][0].refine(base, m.t_s, m.value_n, slack);
            self.shade(m.t_s, slack);
        }
        if let Some(o) = over
            && (1..=self.cables).contains(&o.tension.cable)
        {
            let base = self.base(o.tension.cable, Bound::Max);
            self.tracks[o.tension.cable - 1][1].refine(
                base,
                o.tension.t_s,
                o.tension.value_n,
                slack,
            );
            self.shade(o.tension.t_s, slack);
        }
        self
    }

    /// Make sure the instant `t_s` is shaded.
    fn shade(&mut self, t_s: f64, slack_s: f64) {
        if self
            .shaded
            .iter()
            .any(|&(a, b)| a - slack_s <= t_s && t_s <= b + slack_s)
        {
            return;
        }
        let at = self.shaded.partition_point(|i| i.0 < t_s);
        self.shaded.insert(at, (t_s, t_s));
    }

    /// Kept intervals of every cable, per cable then bound then time.
    pub fn intervals(&self) -> impl Iterator<Item = &Interval> {
        self.tracks.iter().flatten().flat_map(|t| t.kept.iter())
    }

    /// Every interval found (kept or counted), singular ones included.
    pub fn count(&self) -> usize {
        self.tracks
            .iter()
            .flatten()
            .map(Track::count)
            .sum::<usize>()
            + self.singular.count()
    }

    /// The union over cables of the violating times, each interval widened
    /// by half a sample spacing so that a single sample shows.
    pub fn shaded(&self) -> Vec<(f64, f64)> {
        let h = 0.5 * self.spacing_s;
        self.shaded.iter().map(|&(a, b)| (a - h, b + h)).collect()
    }

    /// `report.json`'s `violations`: the kept intervals per cable and how
    /// many more each cable has.
    pub fn json(&self) -> Value {
        let interval = |i: &Interval| {
            json!({
                "cable": i.cable,
                "bound": i.bound.name(),
                "limit_n": i.limit_n,
                "start_s": i.start_s,
                "end_s": i.end_s,
                "worst_n": i.worst_n,
                "worst_at_s": i.worst_at_s,
            })
        };
        let per_cable: Vec<Value> = self
            .tracks
            .iter()
            .enumerate()
            .filter(|(_, t)| t.iter().any(|t| t.count() > 0))
            .map(|(j, t)| {
                json!({
                    "cable": j + 1,
                    "intervals": t.iter().map(Track::count).sum::<usize>(),
                    "listed": t.iter().flat_map(|t| t.kept.iter()).map(interval).collect::<Vec<_>>(),
                    "more": t.iter().map(|t| t.more).sum::<usize>(),
                })
            })
            .collect();
        json!({
            "intervals": self.count(),
            "kept_per_cable_and_bound": KEPT_PER_CABLE,
            "per_cable": per_cable,
            "singular": self.singular.kept.iter().map(|i| json!({"start_s": i.start_s, "end_s": i.end_s})).collect::<Vec<_>>(),
            "singular_more": self.singular.more,
        })
    }

    /// The summary's lines: one per kept interval, per cable, then
    /// "… and N more" where intervals were only counted.
    pub fn lines(&self, s: &mut String) {
        if self.count() == 0 {
            return;
        }
        let cables = self
            .tracks
            .iter()
            .filter(|t| t.iter().any(|t| t.count() > 0))
            .count();
        let _ = writeln!(
            s,
            "violations  {} interval(s) on {cables} cable(s){}:",
            self.count(),
            if self.singular.count() > 0 {
                " and at singular poses"
            } else {
                ""
            }
        );
        for (j, pair) in self.tracks.iter().enumerate() {
            for (t, (what, sign)) in pair.iter().zip([("below min", "≥"), ("above max", "≤")]) {
                for i in &t.kept {
                    let _ = writeln!(
                        s,
                        "  cable {}  {:<21}  {what}: worst {:.4} N at {:.4} s (needs {sign} {:.4} N)",
                        j + 1,
                        format!("{:.4}–{:.4} s", i.start_s, i.end_s),
                        i.worst_n,
                        i.worst_at_s,
                        i.limit_n
                    );
                }
                if t.more > 0 {
                    let _ = writeln!(
                        s,
                        "  cable {}  … and {} more interval(s) {what} (counted in report.json's violations)",
                        j + 1,
                        t.more,
                    );
                }
            }
        }
        for i in &self.singular.kept {
            let _ = writeln!(
                s,
                "  singular {:<21}  no tensions (structure matrix singular)",
                format!("{:.4}–{:.4} s", i.start_s, i.end_s)
            );
        }
        if self.singular.more > 0 {
            let _ = writeln!(
                s,
                "  singular  … and {} more interval(s)",
                self.singular.more
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cspr_core::dynamics::Tensions;
    use cspr_core::kinematics::CableKinematics;
    use cspr_core::motion::{Motion, Pose};

    /// A sample at `t_s` with tensions `f` (`None`: singular).
    fn sample(t_s: f64, f: Option<[f64; 3]>) -> Sample {
        let mut tension_n = [0.0; MAX_CABLES];
        Sample {
            t_s,
            motion: Motion::rest(Pose::at(nalgebra::Vector3::new(0.0, 0.0, -1.2))),
            kin: CableKinematics::ZERO,
            tensions: f.map(|f| {
                tension_n[..3].copy_from_slice(&f);
                Tensions {
                    n: 3,
                    tension_n,
                    pivot_ratio: 1.0,
                }
            }),
            outside_static_workspace: false,
        }
    }

    fn robot(max_n: f64) -> Robot {
        let mut r = Robot::laval_3dof();
        r.max_tension_n = max_n;
        r
    }

    #[test]
    fn every_interval_per_cable_is_listed_then_counted() {
        let mut v = Violations::new(&robot(10.0), 0.5);
        // Cable 1 dips below 0.5 N on every 4th sample (12 intervals),
        // cable 3 is above 10 N from 0.20 to 0.25 s, singular at 0.5 s.
        for i in 0..60 {
            let t = 0.01 * i as f64;
            let f1 = if i % 4 == 1 {
                0.1 + 0.001 * i as f64
            } else {
                1.0
            };
            let f3 = if (20..=25).contains(&i) {
                10.0 + i as f64
            } else {
                5.0
            };
            v.push(&sample(t, (i != 50).then_some([f1, 2.0, f3])));
        }
        let lowest = Extremum {
            value_n: 0.05,
            t_s: 0.0105,
            cable: 1,
        };
        let v = v.finish_extremes(lowest, None);
        let c1 = &v.tracks[0][0];
        assert_eq!((c1.kept.len(), c1.more), (KEPT_PER_CABLE, 5));
        // The refined minimum lands in the first interval (one sample wide).
        assert_eq!(
            (
                c1.kept[0].start_s,
                c1.kept[0].end_s,
                c1.kept[0].worst_n,
                c1.kept[0].worst_at_s
            ),
            (0.01, 0.01, 0.05, 0.0105)
        );
        let c3 = &v.tracks[2][1];
        assert_eq!(c3.kept.len(), 1);
        let i = c3.kept[0];
        assert!((i.start_s - 0.20).abs() < 1e-12 && (i.end_s - 0.25).abs() < 1e-12);
        assert_eq!((i.worst_n, i.limit_n, i.bound), (35.0, 10.0, Bound::Max));
        assert_eq!(v.tracks[1][0].count() + v.tracks[1][1].count(), 0);
        assert_eq!(v.singular.count(), 1);
        assert_eq!(v.count(), 15 + 1 + 1);

        let mut s = String::new();
        v.lines(&mut s);
        assert!(
            s.starts_with("violations  17 interval(s) on 2 cable(s) and at singular poses:"),
            "{s}"
        );
        assert_eq!(s.matches("  cable 1 ").count(), KEPT_PER_CABLE + 1, "{s}");
        assert!(
            s.contains("cable 1  … and 5 more interval(s) below min"),
            "{s}"
        );
        assert!(
            s.contains("above max: worst 35.0000 N at 0.2500 s (needs ≤ 10.0000 N)"),
            "{s}"
        );
        assert!(s.contains("  singular 0.5000–0.5000 s  "), "{s}");

        let j = v.json();
        assert_eq!(j["intervals"], 17);
        assert_eq!(j["per_cable"][0]["cable"], 1);
        assert_eq!(j["per_cable"][0]["intervals"], 15);
        assert_eq!(j["per_cable"][0]["listed"].as_array().unwrap().len(), 10);
        assert_eq!(j["per_cable"][1]["cable"], 3);
        assert_eq!(j["per_cable"][1]["listed"][0]["bound"], "max");

        // Shading: the union, every violating sample widened by half a spacing.
        let shaded = v.shaded();
        assert_eq!(shaded.len(), 12 + 1 + 1);
        assert!(shaded.windows(2).all(|w| w[0].1 < w[1].0));
    }

    #[test]
    fn a_violation_only_the_refinement_found_is_listed() {
        let mut v = Violations::new(&robot(f64::INFINITY), 0.5);
        for i in 0..10 {
            v.push(&sample(0.01 * i as f64, Some([1.0, 1.0, 1.0])));
        }
        let dip = Extremum {
            value_n: 0.4,
            t_s: 0.045,
            cable: 2,
        };
        let v = v.finish_extremes(dip, None);
        assert_eq!(v.count(), 1);
        let i = v.tracks[1][0].kept[0];
        assert_eq!((i.start_s, i.end_s, i.worst_n), (0.045, 0.045, 0.4));
        assert_eq!(v.shaded().len(), 1);
    }
}
