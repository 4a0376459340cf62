//! Progress of long computations (verification of long plans, transition
//! sweeps, region searches), reported to whatever the program installed:
//! the `cspr` binary draws bars on stderr when it is a terminal; libraries,
//! tests and pipes install nothing and pay one atomic load per task.
//!
//! The same pattern as the `log` crate: code calls [`task`] where work
//! starts and [`Task::advance`] as it goes; [`set_reporter`] decides where
//! it shows, once per process.

use std::sync::OnceLock;

/// Where progress goes (e.g. a terminal progress bar).
pub trait Reporter: Send + Sync {
    /// A task `label` of `total` steps begins.
    fn begin(&self, label: &str, total: u64) -> Box<dyn TaskSink>;
}

/// One running task's display.
pub trait TaskSink {
    fn advance(&self, steps: u64);
    fn finish(&self);
}

static REPORTER: OnceLock<Box<dyn Reporter>> = OnceLock::new();

/// Install the process-wide reporter; `false` if one was already installed.
pub fn set_reporter(r: Box<dyn Reporter>) -> bool {
    REPORTER.set(r).is_ok()
}

/// A task in progress; finished when dropped.
pub struct Task(Option<Box<dyn TaskSink>>);

impl std::fmt::Debug for Task {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_tuple("Task").field(&self.0.is_some()).finish()
    }
}

impl Task {
    /// `steps` more steps done.
    pub fn advance(&self, steps: u64) {
        if let Some(s) = &self.0 {
            s.advance(steps);
        }
    }
}

impl Drop for Task {
    fn drop(&mut self) {
        if let Some(s) = &self.0 {
            s.finish();
        }
    }
}

/// Begin a task of `total` steps (shown only if a reporter is installed).
pub fn task(label: &str, total: u64) -> Task {
    Task(REPORTER.get().map(|r| r.begin(label, total)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;
    use std::sync::atomic::{AtomicU64, Ordering};

    #[derive(Default)]
    struct Counts {
        begun: AtomicU64,
        steps: AtomicU64,
        finished: AtomicU64,
    }
    struct Counter(Arc<Counts>);
    impl Reporter for Counter {
        fn begin(&self, _: &str, _: u64) -> Box<dyn TaskSink> {
            self.0.begun.fetch_add(1, Ordering::SeqCst);
            Box::new(Counter(self.0.clone()))
        }
    }
    impl TaskSink for Counter {
        fn advance(&self, steps: u64) {
            self.0.steps.fetch_add(steps, Ordering::SeqCst);
        }
        fn finish(&self) {
            self.0.finished.fetch_add(1, Ordering::SeqCst);
        }
    }

    /// The only test in this binary that installs a reporter.
    #[test]
    fn tasks_reach_the_installed_reporter_and_finish_on_drop() {
        let counts = Arc::new(Counts::default());
        assert!(set_reporter(Box::new(Counter(counts.clone()))));
        assert!(
            !set_reporter(Box::new(Counter(counts.clone()))),
            "installed once"
        );
        {
            let t = task("sweep", 10);
            t.advance(3);
            t.advance(4);
            assert_eq!(counts.finished.load(Ordering::SeqCst), 0);
        }
        assert_eq!(counts.begun.load(Ordering::SeqCst), 1);
        assert_eq!(counts.steps.load(Ordering::SeqCst), 7);
        assert_eq!(counts.finished.load(Ordering::SeqCst), 1);
    }
}
