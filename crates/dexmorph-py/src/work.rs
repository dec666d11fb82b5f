//! Running the core's long operations without the GIL, and stopping them on Ctrl-C.

use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::{self, Thread};
use std::time::Duration;

use dexmorph::Progress;
use pyo3::prelude::*;

use crate::core_error;

/// How often the calling thread looks for pending signals (Ctrl-C) while the work runs.
const SIGNAL_POLL: Duration = Duration::from_millis(50);

/// Marks the work finished and wakes the waiting thread, also when the work panics.
struct Finished<'a> {
    done: &'a AtomicBool,
    waiter: Thread,
}

impl Drop for Finished<'_> {
    fn drop(&mut self) {
        self.done.store(true, Ordering::Release);
        self.waiter.unpark();
    }
}

/// Runs `work` on a worker thread with a fresh [`Progress`] while the calling thread waits
/// without the GIL, waking every [`SIGNAL_POLL`] to run Python's signal handlers.
///
/// When a handler raises (Ctrl-C raises `KeyboardInterrupt`), the progress is cancelled, the
/// worker is waited for (the core stops soon after a cancel) and that exception is returned.
/// Core errors become `DexmorphError`; a panic of the worker resumes on the calling thread.
pub(crate) fn cancellable<T, F>(py: Python<'_>, work: F) -> PyResult<T>
where
    T: Send,
    F: FnOnce(&Progress) -> dexmorph::Result<T> + Send,
{
    let progress = Progress::new();
    let done = AtomicBool::new(false);
    let waiter = thread::current();
    thread::scope(|scope| {
        let worker = scope.spawn(|| {
            let _finished = Finished { done: &done, waiter };
            work(&progress)
        });
        let mut interrupt = None;
        while !done.load(Ordering::Acquire) {
            py.detach(|| thread::park_timeout(SIGNAL_POLL));
            if interrupt.is_none() {
                if let Err(e) = py.check_signals() {
                    progress.cancel();
                    interrupt = Some(e);
                }
            }
        }
        let result =
            py.detach(|| worker.join()).unwrap_or_else(|panic| std::panic::resume_unwind(panic));
        match interrupt {
            Some(e) => Err(e),
            None => result.map_err(core_error),
        }
    })
}

/// Runs `work` without the GIL on the calling thread (for operations the core cannot cancel).
pub(crate) fn detached<T, F>(py: Python<'_>, work: F) -> PyResult<T>
where
    T: Send,
    F: FnOnce() -> dexmorph::Result<T> + Send,
{
    py.detach(work).map_err(core_error)
}
