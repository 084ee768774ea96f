//! The memory allocator's settings for the network's work.
//!
//! glibc's malloc hands large freed blocks back to the system (blocks it
//! mapped on their own, and the heap's top beyond a trim threshold), so each
//! fine-tune or training step faults fresh, zeroed pages in for tensors the
//! step before had just freed. Keeping them makes `adapt-to-take`'s
//! fine-tune about 1.2–1.3 × faster on the bundled marker take
//! (docs/benchmarks.md: `gapless bench --network-only` measures it); the
//! numbers computed do not change. Elsewhere (other C libraries, 32-bit
//! targets, where glibc caps the mapping threshold far lower) nothing is done.

/// Keep freed memory for reuse rather than handing it back to the system.
/// Returns whether the settings took (only with glibc on a 64-bit target).
pub fn keep_freed_memory() -> bool {
    #[cfg(all(target_os = "linux", target_env = "gnu", target_pointer_width = "64"))]
    {
        /// Blocks up to this size come from the heap rather than a mapping of their own.
        const MMAP_THRESHOLD: i32 = 32 << 20;
        /// Free memory at the heap's top is kept up to this much.
        const TRIM_THRESHOLD: i32 = 1 << 30;
        // SAFETY: mallopt takes the allocator's own lock; these parameters
        // only change when memory is mapped or trimmed, never what is allocated.
        let mapped = unsafe { libc::mallopt(libc::M_MMAP_THRESHOLD, MMAP_THRESHOLD) };
        let trimmed = unsafe { libc::mallopt(libc::M_TRIM_THRESHOLD, TRIM_THRESHOLD) };
        mapped == 1 && trimmed == 1
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu", target_pointer_width = "64")))]
    {
        false
    }
}

#[cfg(test)]
mod tests {
    #[test]
    #[cfg(all(target_os = "linux", target_env = "gnu", target_pointer_width = "64"))]
    fn glibc_takes_the_settings() {
        assert!(super::keep_freed_memory());
    }
}
