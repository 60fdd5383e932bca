//! What a run tells its caller while it works, and how the caller stops it: the run prints
//! nothing itself. The binary's [`Watcher`] writes the log to stderr with a progress bar; the
//! Python package's forwards it to `logging` and a progress callback, and asks the run to stop
//! on Ctrl-C. A watcher is passed per run (not a process-wide logger), so two runs in one
//! process never mix their logs.

/// How much a log line matters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Level {
    /// A line of a listing under the line before (a trial found, a failed trial's reason).
    Detail,
    /// What the run is doing or did.
    Info,
    /// Something the user should look at (a duplicate input, failed trials).
    Warning,
}

/// The receiver of a run's log and progress.
pub trait Watcher: Sync {
    /// One log line (without a `legspring:` prefix or a level word).
    fn log(&self, level: Level, line: &str);
    /// Trial `done` of `total` finished; `line` says how (stances, warnings, or why it failed),
    /// `level` is [`Level::Warning`] for a failed trial or one with warnings.
    fn trial_done(&self, done: usize, total: usize, line: &str, level: Level);
    /// Whether the caller asks the run to stop: checked before each trial starts and before the
    /// report is written. Trials already running finish and are cached.
    fn stop_requested(&self) -> bool {
        false
    }
}

/// A watcher that drops everything and never stops the run (tests, embedding).
pub struct Silent;

impl Watcher for Silent {
    fn log(&self, _: Level, _: &str) {}
    fn trial_done(&self, _: usize, _: usize, _: &str, _: Level) {}
}

/// The error of a run its watcher stopped: the trials finished before the stop are in the
/// cache (a new run reuses them); no report was written.
#[derive(Debug, thiserror::Error)]
#[error("stopped on request after {done} of {total} trials; the finished trials are cached, no report was written")]
pub struct Stopped {
    /// Trials finished (analysed, looked up or failed) before the stop.
    pub done: usize,
    /// Trials of the run.
    pub total: usize,
}

/// What a finished run did (the binary's exit code comes from it).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunSummary {
    /// Trials of this run (of its shard, for a shard).
    pub trials: usize,
    /// Trials analysed now.
    pub analysed: usize,
    /// Trials whose cached result was used.
    pub cached: usize,
    /// Trials that failed (listed in failures.csv and run.json).
    pub failed: usize,
}

impl RunSummary {
    /// Whether every trial gave a result.
    pub fn all_succeeded(&self) -> bool {
        self.failed == 0
    }
}
