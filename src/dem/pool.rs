//! The engine's thread policy: small scenes step on one thread, large ones on the global pool.

/// Below this many bodies a step runs on one thread.
pub const SERIAL_BELOW: usize = 400;

/// Run `f` inside a thread pool (here, when already inside one): a `small` scene's on the
/// calling thread's own one-thread pool, a large one's on a worker of the global pool, the
/// caller asleep until it is done. Each calling thread has its own small pool, so small
/// engines stepped from different threads (tests, FMU instances) do not queue on one; without
/// a thread to start, `f` runs here. A loop of steps run this way starts each step's parallel
/// loops from inside the pool (no hand-over per loop), and its serial parts do not share the
/// cores with the pool's spinning workers.
pub fn run_in_pool<R: Send>(small: bool, f: impl FnOnce() -> R + Send) -> R {
    thread_local! {
        static POOL: Option<rayon::ThreadPool> =
            rayon::ThreadPoolBuilder::new().num_threads(1).build().ok();
    }
    if rayon::current_thread_index().is_some() {
        return f();
    }
    if !small {
        return rayon::scope(|_| f());
    }
    POOL.with(|p| match p {
        Some(pool) => pool.install(f),
        None => f(),
    })
}
