//! How a step's loops share the thread pool. Each parallel loop hands out tasks of at least a
//! fixed number of items, so that a task is tens of microseconds of work: a smaller one costs
//! more in handing it to another worker (waking it, on a shared VM often tens of microseconds)
//! than it saves, and a small specimen of a few hundred particles then steps on one worker
//! without a hand-over. The results do not depend on where a loop is split: every loop writes
//! per item, and the sums add fixed chunks in order.

/// Items of a task of a loop over particles that does a few operations each (integration,
/// displacement checks): about 5 ns an item.
pub const PARTICLES_PER_TASK: usize = 4096;

/// Items of a task of a loop over pairs or over particles' pairs (bond and contact laws, the
/// pair-force gather, conductances): about 20–40 ns an item.
pub const PAIRS_PER_TASK: usize = 1024;

/// Runs `f` on a worker thread of the current rayon pool (the global one outside any pool). A
/// step's parallel loops called from any other thread each hand their work to the pool and
/// wait for a worker to wake and take it, a dozen hand-overs a step; on a worker, a loop too
/// short to split runs where it is. A caller that steps many times runs its whole loop here.
pub fn on_pool_worker<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    if rayon::current_thread_index().is_some() {
        f()
    } else {
        rayon::scope(|_| f())
    }
}
