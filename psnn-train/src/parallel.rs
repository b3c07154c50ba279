//! How many training runs of the runner share the thread pool right now, so a kernel can tell whether
//! splitting its own work across threads would pay: the runner hands [`spare_threads`] to its
//! learners as a `psnn_kernels::ThreadBudget::Shared`. When `eval` trains as many runs side by side
//! as there are threads, a split only adds overhead (each half repacks its operands); when one run is
//! alone (the tail of an `eval`), it halves the serial part. Kernels that consult this must give
//! bit-identical results either way — the decision changes speed, never the model.

use std::sync::atomic::{AtomicUsize, Ordering};

/// A count of runs in flight.
#[derive(Debug, Default)]
struct InFlight(AtomicUsize);

impl InFlight {
    const fn new() -> Self {
        InFlight(AtomicUsize::new(0))
    }

    fn enter(&'static self) -> RunSlot {
        self.0.fetch_add(1, Ordering::Relaxed);
        RunSlot(self)
    }

    fn spare_threads(&self, threads: usize) -> bool {
        self.0.load(Ordering::Relaxed).max(1) < threads
    }
}

static RUNS: InFlight = InFlight::new();

/// Marks one training run as in flight for as long as it lives.
#[derive(Debug)]
pub struct RunSlot(&'static InFlight);

impl RunSlot {
    /// Count a run as started; it ends when the slot is dropped.
    pub fn enter() -> RunSlot {
        RUNS.enter()
    }
}

impl Drop for RunSlot {
    fn drop(&mut self) {
        self.0 .0.fetch_sub(1, Ordering::Relaxed);
    }
}

/// Whether the current pool has threads that no run in flight is using (no run counts as one).
pub fn spare_threads() -> bool {
    RUNS.spare_threads(rayon::current_num_threads())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slots_count_runs_until_dropped() {
        static LOCAL: InFlight = InFlight::new();
        assert!(LOCAL.spare_threads(2), "a lone caller has a spare thread");
        assert!(!LOCAL.spare_threads(1), "one thread is never spare");
        let a = LOCAL.enter();
        assert!(LOCAL.spare_threads(2));
        let b = LOCAL.enter();
        assert!(
            !LOCAL.spare_threads(2),
            "two runs on two threads leave none spare"
        );
        assert!(LOCAL.spare_threads(3));
        drop(a);
        assert!(LOCAL.spare_threads(2));
        drop(b);
        assert_eq!(LOCAL.0.load(Ordering::Relaxed), 0);
    }
}
