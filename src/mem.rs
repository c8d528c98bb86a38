//! Memory the process can still take: checked before a large allocation, so a
//! size the machine cannot hold is a clear error up front, not an abort.

use crate::error::{Error, Result};

fn field_kb(text: &str, key: &str) -> Option<u64> {
    let line = text.lines().find(|l| l.starts_with(key))?;
    line[key.len()..].split_whitespace().next()?.parse().ok()
}

/// The peak resident memory of this process so far (bytes), from
/// `/proc/self/status` (VmHWM); `None` where it cannot be read.
pub fn peak_rss_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    field_kb(&status, "VmHWM:").map(|kb| kb * 1024)
}

/// Bytes this process can still allocate: the system's available memory, and
/// the address-space limit (`ulimit -v`) less what is mapped now, whichever is
/// smaller. `None` where neither can be read.
pub fn available() -> Option<u64> {
    let system = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|t| field_kb(&t, "MemAvailable:"))
        .map(|kb| kb * 1024);
    let limit = std::fs::read_to_string("/proc/self/limits")
        .ok()
        .and_then(|t| {
            let line = t.lines().find(|l| l.starts_with("Max address space"))?;
            line.split_whitespace().nth(3)?.parse::<u64>().ok()
        });
    let mapped = std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|t| field_kb(&t, "VmSize:"))
        .map(|kb| kb * 1024)
        .unwrap_or(0);
    let room = limit.map(|l| l.saturating_sub(mapped));
    match (system, room) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
}

/// Headroom over an estimate: vectors grow by doubling, and transient copies
/// exist while a structure is built.
const HEADROOM: f64 = 1.5;

/// An error when `bytes` (an estimate of what `what` will keep allocated, with
/// headroom for growth) exceed what is available.
pub fn check(what: &str, bytes: f64) -> Result<()> {
    match available() {
        Some(avail) if bytes * HEADROOM > avail as f64 => Err(Error::usage(format!(
            "{what} needs about {:.1} GB of memory, {:.1} GB are available",
            bytes * HEADROOM / 1e9,
            avail as f64 / 1e9
        ))),
        _ => Ok(()),
    }
}
