//! Progress of long computations (verification of long plans, the `δ`
//! sweeps of transitions, the intermediate-point, rest-point and swing
//! searches, `cspr region`'s grid and reach map), reported to whatever the program installed:
//! the `cspr` binary draws bars on stderr when it is a terminal; libraries,
//! tests and pipes install nothing and pay one atomic load per task.
//!
//! The same pattern as the `log` crate: code calls [`task`] where work
//! starts and [`Task::advance`] as it goes; [`set_reporter`] decides where
//! it shows, once per process.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, OnceLock};

/// Where progress goes (e.g. a terminal progress bar).
pub trait Reporter: Send + Sync {
    /// A task `label` of `total` steps begins.
    fn begin(&self, label: &str, total: u64) -> Box<dyn TaskSink>;
}

/// One running task's display (advanced from the threads of a parallel
/// search too).
pub trait TaskSink: Send + Sync {
    fn advance(&self, steps: u64);
    /// The task turned out to take `total` steps (once known).
    fn set_total(&self, total: u64);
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
    /// The task takes `total` steps after all (e.g. once a search knows
    /// how many candidates its second stage tries).
    pub fn set_total(&self, total: u64) {
        if let Some(s) = &self.0 {
            s.set_total(total);
        }
    }

    /// `steps` more steps done.
    pub fn advance(&self, steps: u64) {
        if let Some(s) = &self.0 {
            s.advance(steps);
        }
    }
}

/// One step of a [`Task`], counted when dropped (whichever way the step's
/// code returns).
#[derive(Debug)]
pub struct Step<'a>(&'a Task);

impl Task {
    /// A step that advances the task by one when it ends.
    pub fn step(&self) -> Step<'_> {
        Step(self)
    }
}

impl Drop for Step<'_> {
    fn drop(&mut self) {
        self.0.advance(1);
    }
}

impl Drop for Task {
    fn drop(&mut self) {
        if let Some(s) = &self.0 {
            s.finish();
            SHOWING.store(false, Ordering::Release);
        }
    }
}

/// Whether a task is being shown: a search inside another (e.g. the
/// rest-point searches of a swing chain, run in parallel) stays silent so
/// the outer task's bar is the only one.
static SHOWING: AtomicBool = AtomicBool::new(false);

/// Begin a task of `total` steps (shown only if a reporter is installed
/// and no other task is being shown).
pub fn task(label: &str, total: u64) -> Task {
    match REPORTER.get() {
        Some(r)
            if SHOWING
                .compare_exchange(false, true, Ordering::AcqRel, Ordering::Acquire)
                .is_ok() =>
        {
            Task(Some(r.begin(label, total)))
        }
        _ => Task(None),
    }
}

/// One task as [`TaskLog`] records it.
#[derive(Debug, Clone, PartialEq)]
pub struct LoggedTask {
    pub label: String,
    pub total: u64,
    pub done: u64,
    pub finished: bool,
}

/// A reporter that records every task in memory (for tests, or a program
/// that shows progress its own way). Clones share the record.
#[derive(Debug, Clone, Default)]
pub struct TaskLog(Arc<Mutex<Record>>);

#[derive(Debug, Default)]
struct Record {
    /// Counts the [`TaskLog::take`]s: a task taken is no longer updated.
    generation: u64,
    tasks: Vec<LoggedTask>,
}

impl TaskLog {
    /// The tasks recorded so far, removed from the log.
    pub fn take(&self) -> Vec<LoggedTask> {
        let mut r = self.lock();
        r.generation += 1;
        std::mem::take(&mut r.tasks)
    }

    /// The tasks recorded so far labelled `label`.
    pub fn labelled(&self, label: &str) -> Vec<LoggedTask> {
        self.lock()
            .tasks
            .iter()
            .filter(|t| t.label == label)
            .cloned()
            .collect()
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Record> {
        self.0.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// One task of a [`TaskLog`]: the record's generation and its index.
struct LogEntry(TaskLog, u64, usize);

impl LogEntry {
    fn update(&self, f: impl FnOnce(&mut LoggedTask)) {
        let mut r = self.0.lock();
        if r.generation == self.1
            && let Some(t) = r.tasks.get_mut(self.2)
        {
            f(t);
        }
    }
}

impl Reporter for TaskLog {
    fn begin(&self, label: &str, total: u64) -> Box<dyn TaskSink> {
        let mut r = self.lock();
        r.tasks.push(LoggedTask {
            label: label.to_string(),
            total,
            done: 0,
            finished: false,
        });
        Box::new(LogEntry(self.clone(), r.generation, r.tasks.len() - 1))
    }
}

impl TaskSink for LogEntry {
    fn advance(&self, steps: u64) {
        self.update(|t| t.done += steps);
    }
    fn set_total(&self, total: u64) {
        self.update(|t| t.total = total);
    }
    fn finish(&self) {
        self.update(|t| t.finished = true);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The only test in this binary that installs a reporter (other tests
    /// may begin tasks meanwhile: only this test's labels are checked).
    #[test]
    fn tasks_reach_the_installed_reporter_finish_on_drop_and_do_not_nest() {
        let log = TaskLog::default();
        assert!(set_reporter(Box::new(log.clone())));
        assert!(!set_reporter(Box::new(log.clone())), "installed once");
        let done = |t: &LoggedTask| (t.total, t.done, t.finished);
        // Another test's task may be showing; wait for a free display.
        let outer = loop {
            let t = task("progress-test-sweep", 10);
            if t.0.is_some() {
                break t;
            }
            std::thread::yield_now();
        };
        outer.advance(3);
        {
            let inner = task("progress-test-inner", 5);
            inner.advance(5);
        }
        outer.advance(4);
        let sweep = || log.labelled("progress-test-sweep");
        assert_eq!(
            sweep().iter().map(done).collect::<Vec<_>>(),
            [(10, 7, false)]
        );
        outer.set_total(12);
        {
            let _step = outer.step();
        }
        drop(outer);
        assert_eq!(
            sweep().iter().map(done).collect::<Vec<_>>(),
            [(12, 8, true)]
        );
        assert!(
            log.labelled("progress-test-inner").is_empty(),
            "a task inside a shown task stays silent"
        );
    }
}
