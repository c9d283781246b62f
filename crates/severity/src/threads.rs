//! The bound on worker-thread counts the workspace takes (`--threads N` of
//! `analyze`, `simulate --ensemble`, `study run`).
//!
//! A thread costs a stack (2 MB reserved, some of it touched) and a share of
//! the cores; `--threads 100000` once took 6 s and 880 MB before any work.
//! More threads than four per core buy nothing in CPU-bound work, so that
//! (and never more than [`THREADS_CEILING`]) is the limit; `0` means one per
//! core.

/// The most threads asked for on any machine.
pub const THREADS_CEILING: usize = 1024;

/// The cores this process may use (1 if unknown).
pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// The most threads a `--threads` may ask for here: four per core, at most
/// [`THREADS_CEILING`].
pub fn max_threads() -> usize {
    (4 * cores()).min(THREADS_CEILING)
}

/// The thread count `n` stands for (`0`: one per core), or why it is
/// refused.
pub fn resolve_threads(n: usize) -> Result<usize, String> {
    match n {
        0 => Ok(cores()),
        n if n <= max_threads() => Ok(n),
        n => Err(format!(
            "{n} threads are more than the {} this machine takes (four per core on its {} core(s), at most {THREADS_CEILING}): each costs a stack and none adds speed (0: one per core)",
            max_threads(),
            cores()
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thread_counts_are_bounded() {
        assert_eq!(resolve_threads(0), Ok(cores()));
        assert_eq!(resolve_threads(1), Ok(1));
        assert_eq!(resolve_threads(max_threads()), Ok(max_threads()));
        let e = resolve_threads(100_000).unwrap_err();
        assert!(
            e.contains("100000 threads") && e.contains("four per core"),
            "{e}"
        );
    }
}
