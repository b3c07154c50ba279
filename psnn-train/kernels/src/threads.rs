//! Whether a kernel may split its own work across threads. When a runner trains as many runs side by
//! side as the pool has threads, a split only adds overhead (each half repacks its operands); when one
//! run is alone (`bench`, `train`, the tail of an `eval`), it halves the serial part. The runner knows
//! which case holds and passes it down as a [`ThreadBudget`]. Kernels that consult it give
//! bit-identical results either way: the budget changes speed, never the model.

/// How a kernel decides whether to split its work in two.
#[derive(Clone, Copy, Debug, Default)]
pub enum ThreadBudget {
    /// The rayon pool is this run's alone: split when it has more than one thread.
    #[default]
    Pool,
    /// Split (`true`) or not, whatever the pool (tests compare both paths).
    Fixed(bool),
    /// Ask at every kernel call (a runner's count of the runs in flight: a run left alone at the
    /// end of an experiment gets the threads the others have left).
    Shared(fn() -> bool),
}

impl ThreadBudget {
    /// Whether the kernel called now should split its work across two threads.
    pub fn split(self) -> bool {
        match self {
            ThreadBudget::Pool => rayon::current_num_threads() > 1,
            ThreadBudget::Fixed(split) => split,
            ThreadBudget::Shared(spare) => spare(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_budget_answers_its_source() {
        assert!(ThreadBudget::Fixed(true).split());
        assert!(!ThreadBudget::Fixed(false).split());
        assert!(ThreadBudget::Shared(|| true).split());
        assert!(!ThreadBudget::Shared(|| false).split());
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            assert_eq!(pool.install(|| ThreadBudget::Pool.split()), threads > 1);
        }
    }
}
