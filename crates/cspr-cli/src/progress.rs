//! Progress bars on stderr, only when stderr is a terminal (pipes, files
//! and CI logs stay quiet) and `-q` was not given, for the tasks cspr-plan
//! reports ([`cspr_plan::progress`]): verification, the `δ` sweep of each
//! transition, the intermediate-point, rest-point and swing searches, and
//! `cspr region`'s grid and reach map.

use cspr_plan::progress::{Reporter, TaskSink, set_reporter};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressState, ProgressStyle};
use std::io::IsTerminal;

struct Bars;

struct Bar(ProgressBar);

/// The time left, extrapolated from the mean rate so far: `elapsed ·
/// (total − done) / done` (`…` before the first step, when there is no
/// rate yet). The mean over the whole task, not a short window, because
/// the searches' steps are uneven (a verification's refinement, a sweep's
/// infeasible phases) and a short window reads 0 s after a burst.
pub fn eta_text(elapsed_s: f64, done: u64, total: u64) -> String {
    if done == 0 || elapsed_s <= 0.0 {
        return "ETA …".into();
    }
    let left = elapsed_s * total.saturating_sub(done) as f64 / done as f64;
    let s = left.round() as u64;
    if s >= 60 {
        format!("ETA {} min {:02} s", s / 60, s % 60)
    } else {
        format!("ETA {s} s")
    }
}

impl Reporter for Bars {
    fn begin(&self, label: &str, total: u64) -> Box<dyn TaskSink> {
        let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
        let style = ProgressStyle::with_template("{msg:>12} [{bar:40}] {percent:>3}% {mean_eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .with_key(
                "mean_eta",
                |s: &ProgressState, w: &mut dyn std::fmt::Write| {
                    let _ = w.write_str(&eta_text(
                        s.elapsed().as_secs_f64(),
                        s.pos(),
                        s.len().unwrap_or(0),
                    ));
                },
            )
            .progress_chars("=> ");
        bar.set_style(style);
        bar.set_message(label.to_string());
        Box::new(Bar(bar))
    }
}

impl TaskSink for Bar {
    fn advance(&self, steps: u64) {
        self.0.inc(steps);
    }

    fn set_total(&self, total: u64) {
        self.0.set_length(total);
    }

    fn finish(&self) {
        self.0.finish_and_clear();
    }
}

/// Show progress bars if stderr is a terminal and the user did not ask
/// for quiet output.
pub fn install(quiet: bool) {
    if !quiet && std::io::stderr().is_terminal() {
        set_reporter(Box::new(Bars));
    }
}

#[cfg(test)]
mod tests {
    use super::eta_text;

    #[test]
    fn eta_extrapolates_the_mean_rate() {
        assert_eq!(eta_text(0.0, 0, 100), "ETA …");
        assert_eq!(eta_text(2.0, 0, 100), "ETA …");
        // 10 % in 2 s: 18 s left.
        assert_eq!(eta_text(2.0, 10, 100), "ETA 18 s");
        assert_eq!(eta_text(30.0, 25, 100), "ETA 1 min 30 s");
        assert_eq!(eta_text(5.0, 100, 100), "ETA 0 s");
        // More steps than announced never underflows.
        assert_eq!(eta_text(5.0, 120, 100), "ETA 0 s");
    }
}
