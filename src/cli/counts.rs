//! The bounded counts the flags take (frames, repetitions, cells).

/// A count of frames within `lo..=hi`: a count is run, and timings kept, per frame,
/// so an absurd one is refused rather than allocated or waited for.
pub fn count(s: &str, what: &str, lo: usize, hi: usize) -> std::result::Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(n) if (lo..=hi).contains(&n) => Ok(n),
        _ => Err(format!(
            "'{s}': expected a whole number of {what} from {lo} to {hi}"
        )),
    }
}
pub fn timed_frames(s: &str) -> std::result::Result<usize, String> {
    count(s, "frames", 1, cellproj::bench::MAX_FRAMES)
}
pub fn warmup_frames(s: &str) -> std::result::Result<usize, String> {
    count(s, "frames", 0, cellproj::bench::MAX_WARMUP)
}
pub fn in_flight(s: &str) -> std::result::Result<usize, String> {
    count(s, "frames", 1, cellproj::gpu::FRAMES_IN_FLIGHT)
}
pub fn repetitions(s: &str) -> std::result::Result<usize, String> {
    count(s, "repetitions", 1, cellproj::bench::MAX_REPEAT)
}
pub fn cells(s: &str) -> std::result::Result<u64, String> {
    count(s, "cells", 1, usize::MAX).map(|n| n as u64)
}
