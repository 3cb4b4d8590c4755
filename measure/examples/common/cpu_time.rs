//! The calling thread's CPU time, for the timing examples.

/// CPU time of this thread in nanoseconds (first field of
/// `/proc/thread-self/schedstat`, Linux; 0 where it cannot be read).
pub fn thread_cpu_ns() -> u64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse().ok())
        .unwrap_or(0)
}
