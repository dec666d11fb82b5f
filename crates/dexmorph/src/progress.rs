//! Progress reporting and cancellation for long operations.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;

use crate::error::{Error, Result};

/// Callback receiving `(phase, done, total)` as work advances; called from worker threads.
pub type Observer = dyn Fn(&str, u64, u64) + Send + Sync;

/// Callback receiving `(step, steps, label)` when a sequence of steps moves on to step
/// `step` (from 1) of `steps`, e.g. `(3, 9, "dilate along (1,1,0)")`; the phases reported
/// after it belong to that step.
pub type StepObserver = dyn Fn(usize, usize, &str) + Send + Sync;

/// A handle shared by a caller and a long operation: the operation reports how far it got,
/// the caller may cancel it at any time from another thread.
///
/// Cloning shares the same cancellation flag and observer.
#[derive(Clone, Default)]
pub struct Progress {
    cancelled: Arc<AtomicBool>,
    observer: Option<Arc<Observer>>,
    step_observer: Option<Arc<StepObserver>>,
    done: Arc<AtomicU64>,
    total: Arc<AtomicU64>,
}

impl Progress {
    /// A handle that reports to nobody and is cancelled only through [`Progress::cancel`].
    pub fn new() -> Self {
        Self::default()
    }

    /// A handle that calls `observer(phase, done, total)` as work advances.
    pub fn with_observer(observer: Arc<Observer>) -> Self {
        Self { observer: Some(observer), ..Self::default() }
    }

    /// The same handle, also calling `observer(step, steps, label)` when an operation made
    /// of steps (an offset's chain) starts each of them.
    pub fn with_step_observer(self, observer: Arc<StepObserver>) -> Self {
        Self { step_observer: Some(observer), ..self }
    }

    /// Asks the running operation to stop; it returns [`Error::Cancelled`] soon after.
    pub fn cancel(&self) {
        self.cancelled.store(true, Ordering::Relaxed);
    }

    /// Whether [`Progress::cancel`] was called.
    pub fn is_cancelled(&self) -> bool {
        self.cancelled.load(Ordering::Relaxed)
    }

    /// Starts a phase of `total` units of work.
    pub(crate) fn start(&self, phase: &str, total: u64) {
        self.done.store(0, Ordering::Relaxed);
        self.total.store(total, Ordering::Relaxed);
        if let Some(observer) = &self.observer {
            observer(phase, 0, total);
        }
    }

    /// Starts step `step` (from 1) of `steps`, described by `label`.
    pub(crate) fn begin_step(&self, step: usize, steps: usize, label: &str) {
        if let Some(observer) = &self.step_observer {
            observer(step, steps, label);
        }
    }

    /// Records `units` more units done in `phase`, and fails if the operation was cancelled.
    pub(crate) fn advance(&self, phase: &str, units: u64) -> Result<()> {
        let done = self.done.fetch_add(units, Ordering::Relaxed) + units;
        if let Some(observer) = &self.observer {
            observer(phase, done, self.total.load(Ordering::Relaxed));
        }
        self.check()
    }

    /// Fails with [`Error::Cancelled`] if the operation was cancelled.
    pub(crate) fn check(&self) -> Result<()> {
        if self.is_cancelled() {
            Err(Error::Cancelled)
        } else {
            Ok(())
        }
    }
}

impl std::fmt::Debug for Progress {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Progress")
            .field("cancelled", &self.is_cancelled())
            .field("observer", &self.observer.is_some())
            .field("step_observer", &self.step_observer.is_some())
            .finish()
    }
}
