//! Progress bars on stderr, only when stderr is a terminal (pipes, files
//! and CI logs stay quiet), for the tasks cspr-plan reports
//! ([`cspr_plan::progress`]).

use cspr_plan::progress::{Reporter, TaskSink, set_reporter};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;

struct Bars;

struct Bar(ProgressBar);

impl Reporter for Bars {
    fn begin(&self, label: &str, total: u64) -> Box<dyn TaskSink> {
        let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
        let style = ProgressStyle::with_template("{msg:>12} [{bar:40}] {percent:>3}% {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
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
