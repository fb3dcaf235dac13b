//! Giving freed memory back to the system between a build's phases.

/// Returns the allocator's free pages to the system. glibc keeps freed memory in the arena of
/// the thread that freed it: without this, what the reduce step frees (the cell reservoirs) does
/// not serve the read-back on the other threads, and the two phases' peaks add up.
pub fn release_free_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: malloc_trim only walks the allocator's own free lists; it has no preconditions.
    unsafe {
        libc::malloc_trim(0);
    }
}
