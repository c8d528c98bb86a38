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

/// The size of a huge page where the system has them (x86-64 and most
/// others: 2 MiB).
const HUGE_PAGE: usize = 2 << 20;

/// Asks the system to back the unused capacity of `v` (still untouched, so
/// not yet backed) with huge pages, where it has them on request
/// (transparent huge pages in `madvise` mode): an array read at random, as
/// the visibility sort reads its cells, then misses the TLB far less often.
/// A hint: where it is refused, or too small for a huge page, nothing changes.
fn advise_huge<T>(v: &Vec<T>) {
    let bytes = (v.capacity() - v.len()) * std::mem::size_of::<T>();
    if bytes < 2 * HUGE_PAGE {
        return;
    }
    #[cfg(target_os = "linux")]
    {
        let start = v.as_ptr() as usize + v.len() * std::mem::size_of::<T>();
        let (lo, hi) = (
            start.next_multiple_of(HUGE_PAGE),
            (start + bytes) / HUGE_PAGE * HUGE_PAGE,
        );
        if hi > lo {
            // SAFETY: advice on pages of this vector's own allocation; it
            // changes how they are backed, never their contents.
            unsafe {
                libc::madvise(lo as *mut libc::c_void, hi - lo, libc::MADV_HUGEPAGE);
            }
        }
    }
}

/// An empty vector with room for `n`, that room backed by huge pages where the
/// system gives them ([`advise_huge`]).
pub fn huge_with_capacity<T>(n: usize) -> Vec<T> {
    let v = Vec::with_capacity(n);
    advise_huge(&v);
    v
}

/// `n` copies of `value` in a vector backed by huge pages where the system
/// gives them.
pub fn huge_vec<T: Clone>(n: usize, value: T) -> Vec<T> {
    let mut v = huge_with_capacity(n);
    v.resize(n, value);
    v
}

/// Items below which [`huge_map`] works on the calling thread: waking the
/// thread pool (a few hundred microseconds after it has slept) would cost
/// more than the work.
pub const SERIAL_BELOW: usize = 1 << 16;

/// `f(i)` for every `i` in `0..n`, in order, in a vector backed by huge pages
/// where the system gives them: on every thread, or on this one below
/// [`SERIAL_BELOW`] items.
pub fn huge_map<T: Send>(n: usize, f: impl Fn(usize) -> T + Sync + Send) -> Vec<T> {
    let mut v = huge_with_capacity(n);
    refill(&mut v, n, f);
    v
}

/// `v` emptied and filled again with `f(i)` for every `i` in `0..n`, in
/// order, in the room it has (a kept array refilled each frame takes no fresh
/// memory once it has room for `n`): on every thread, or on this one below
/// [`SERIAL_BELOW`] items.
pub fn refill<T: Send>(v: &mut Vec<T>, n: usize, f: impl Fn(usize) -> T + Sync + Send) {
    use rayon::iter::{IntoParallelIterator, ParallelExtend, ParallelIterator};
    v.clear();
    if n < SERIAL_BELOW {
        v.extend((0..n).map(f));
    } else {
        v.par_extend((0..n).into_par_iter().map(f));
    }
}

/// An empty vector with room for `n` that is already backed: its pages
/// touched now, on every thread (huge pages where the system gives them), so
/// that a kept array's first frame takes no fresh memory either.
pub fn touched_room<T: Copy + Send + Sync>(n: usize, v: T) -> Vec<T> {
    let mut room = huge_map(n, |_| v);
    room.clear();
    room
}

/// The first touch of fresh memory that parallel blocks write, timed apart
/// from their work: each block's pieces of the memory are backed
/// (`MADV_POPULATE_WRITE`, Linux 5.14 on) just before its bytes are copied in,
/// so the pages are still in cache when they are written, as when the writes
/// themselves fault them in. That cost is the system's: on a virtual machine
/// that hands freed memory back to its host, fresh pages past what the guest
/// holds cost several times more each (docs/results.md).
#[derive(Default)]
pub struct FirstTouch {
    on: bool,
    touch_ns: std::sync::atomic::AtomicU64,
    all_ns: std::sync::atomic::AtomicU64,
}

impl FirstTouch {
    /// `on`: the memory written is fresh host memory (a CPU device's), whose
    /// pages are backed apart; else blocks only write.
    pub fn new(on: bool) -> FirstTouch {
        FirstTouch {
            on,
            ..FirstTouch::default()
        }
    }

    /// One block: `compute` makes its bytes, one vector a piece; the pieces
    /// are backed (where on) and the bytes copied in.
    pub fn block(&self, pieces: &mut [&mut [u8]], compute: impl FnOnce() -> Vec<Vec<u8>>) {
        use std::sync::atomic::Ordering::Relaxed;
        let t0 = std::time::Instant::now();
        let bytes = compute();
        let t1 = std::time::Instant::now();
        if self.on && pieces.iter_mut().all(|p| populate(p)) {
            let touch = t1.elapsed().as_nanos() as u64;
            self.touch_ns.fetch_add(touch, Relaxed);
        }
        for (piece, b) in pieces.iter_mut().zip(&bytes) {
            piece.copy_from_slice(b);
        }
        self.all_ns
            .fetch_add(t0.elapsed().as_nanos() as u64, Relaxed);
    }

    /// The first touch's share of the blocks' time (0 to 1): of a parallel
    /// fill's wall time, the part that was the system's.
    pub fn share(&self) -> f64 {
        use std::sync::atomic::Ordering::Relaxed;
        match self.all_ns.load(Relaxed) {
            0 => 0.0,
            all => self.touch_ns.load(Relaxed) as f64 / all as f64,
        }
    }
}

thread_local! {
    /// Nanoseconds this thread has waited in [`backed_room`].
    static BACKED_NS: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

/// Milliseconds this thread has waited so far for fresh memory to be backed
/// in [`backed_room`]: its difference across a stage is that stage's first
/// touch of fresh memory, timed apart from its own work.
pub fn backed_ms() -> f64 {
    BACKED_NS.with(|ns| ns.get()) as f64 * 1e-6
}

/// Runs `f`: what it returns, the milliseconds it took less this thread's
/// wait in it for fresh memory to be backed ([`backed_ms`]), and that wait.
pub fn timed_apart<T>(f: impl FnOnce() -> T) -> (T, f64, f64) {
    let (t0, before) = (std::time::Instant::now(), backed_ms());
    let out = f();
    let touch_ms = backed_ms() - before;
    (out, t0.elapsed().as_secs_f64() * 1e3 - touch_ms, touch_ms)
}

/// Bytes each thread backs at a time in [`backed_room`].
const BACKED_PIECE: usize = 16 << 20;

/// An empty vector with room for `n`, its pages backed now (on every thread
/// where they are many), the wait counted in [`backed_ms`]: for an array whose
/// size is known before it is written, the system's first touch of its fresh
/// memory timed apart from the writes ([`FirstTouch`] says why that can cost
/// more than the work). Small pages: an array written once and read in order
/// gains little from huge ones, and fresh huge pages can cost more to back
/// (`PAGES=both tools/first-touch.py` measures both; docs/results.md).
pub fn backed_room<T>(n: usize) -> Vec<T> {
    backed(Vec::with_capacity(n))
}

/// A [`backed_room`] in huge pages where the system gives them
/// ([`advise_huge`]): for an array read at random frame after frame.
pub fn huge_backed_room<T>(n: usize) -> Vec<T> {
    backed(huge_with_capacity(n))
}

/// `n` copies of `value` in a [`backed_room`], written on every thread.
pub fn backed_vec<T: Clone + Send + Sync>(n: usize, value: T) -> Vec<T> {
    filled(backed_room(n), n, value)
}

/// `n` copies of `value` in a [`huge_backed_room`], written on every thread.
pub fn huge_backed_vec<T: Clone + Send + Sync>(n: usize, value: T) -> Vec<T> {
    filled(huge_backed_room(n), n, value)
}

fn filled<T: Clone + Send + Sync>(mut v: Vec<T>, n: usize, value: T) -> Vec<T> {
    refill(&mut v, n, |_| value.clone());
    v
}

/// `v`'s room backed now, the wait counted in [`backed_ms`].
fn backed<T>(mut v: Vec<T>) -> Vec<T> {
    use rayon::iter::{IntoParallelIterator, ParallelIterator};
    let t0 = std::time::Instant::now();
    let (at, bytes) = (
        v.as_mut_ptr() as usize,
        v.capacity() * std::mem::size_of::<T>(),
    );
    // SAFETY (each piece): advice on pages of this vector's own room, which
    // backs them and changes nothing in them.
    let back = |lo: usize| unsafe { advise_populate(at + lo, BACKED_PIECE.min(bytes - lo)) };
    if bytes <= BACKED_PIECE {
        back(0);
    } else {
        (0..bytes.div_ceil(BACKED_PIECE))
            .into_par_iter()
            .for_each(|i| {
                back(i * BACKED_PIECE);
            });
    }
    BACKED_NS.with(|ns| ns.set(ns.get() + t0.elapsed().as_nanos() as u64));
    v
}

/// Backs every page of `bytes` now without changing what they hold
/// (`MADV_POPULATE_WRITE`, Linux 5.14 on). False where the system refused (an
/// older kernel, memory that is not ordinary pages); writes then back the
/// pages as before.
pub fn populate(piece: &mut [u8]) -> bool {
    // SAFETY: the piece's own bytes, mapped and writable (a mutable borrow).
    unsafe { advise_populate(piece.as_mut_ptr() as usize, piece.len()) }
}

/// Backs every page holding a byte of `len` bytes at `at` (see [`populate`]).
///
/// # Safety
/// The bytes are mapped writable memory of this process.
#[cfg(target_os = "linux")]
unsafe fn advise_populate(at: usize, len: usize) -> bool {
    const PAGE: usize = 4096;
    // Every page holding a byte of the range: a page that is mapped in part is
    // mapped whole, so the request is valid, and ranges that share a page
    // both cover it.
    let (lo, hi) = (at / PAGE * PAGE, (at + len).next_multiple_of(PAGE));
    // A request on mapped pages that backs them and never changes their
    // contents; nothing is read or written through it.
    len == 0 || libc::madvise(lo as *mut libc::c_void, hi - lo, libc::MADV_POPULATE_WRITE) == 0
}

#[cfg(not(target_os = "linux"))]
unsafe fn advise_populate(_: usize, _: usize) -> bool {
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pages of `bytes` (whole pages inside it) that are resident now.
    fn resident_pages(bytes: &[u8]) -> (usize, usize) {
        const PAGE: usize = 4096;
        let at = bytes.as_ptr() as usize;
        let (lo, hi) = (at.next_multiple_of(PAGE), (at + bytes.len()) / PAGE * PAGE);
        let mut v = vec![0u8; (hi - lo) / PAGE];
        // SAFETY: a query on whole pages of this slice's memory into a vector
        // of one byte a page.
        let rc = unsafe { libc::mincore(lo as *mut libc::c_void, hi - lo, v.as_mut_ptr()) };
        assert_eq!(rc, 0);
        (v.iter().filter(|&&b| b & 1 == 1).count(), v.len())
    }

    #[test]
    fn populate_backs_fresh_memory_and_keeps_what_it_holds() {
        // Zeroed memory past glibc's mmap threshold is fresh pages, untouched
        // until now (calloc knows they are zero).
        let n = 48 << 20;
        let mut fresh = vec![0u8; n];
        fresh[..4096].fill(7);
        fresh[n - 5] = 9;
        let (before, pages) = resident_pages(&fresh);
        assert!(before < pages / 4, "{before} of {pages} resident already");
        assert!(populate(&mut fresh), "the system refused to back the pages");
        assert_eq!(resident_pages(&fresh), (pages, pages));
        assert!(fresh[..4096].iter().all(|&b| b == 7));
        assert_eq!((fresh[n - 5], fresh[n - 6], fresh[n / 2]), (9, 0, 0));
    }

    #[test]
    fn a_backed_room_is_resident_before_it_is_written_and_its_wait_counted() {
        // Past glibc's mmap threshold and past one piece: fresh pages, backed
        // on every thread.
        for n in [1000usize, 5 << 20, 11 << 20] {
            let before = backed_ms();
            let room: Vec<[u32; 4]> = backed_room(n);
            assert!(room.is_empty() && room.capacity() >= n);
            // SAFETY: the room's own bytes, mapped; mincore reads no byte.
            let bytes = unsafe { std::slice::from_raw_parts(room.as_ptr() as *const u8, n * 16) };
            let (resident, pages) = resident_pages(bytes);
            assert_eq!(resident, pages, "{n}: {resident} of {pages} pages backed");
            assert!(backed_ms() > before, "{n}: the wait was not counted");
        }
        // timed_apart: the wait in it, and the rest of its time, apart.
        let (room, own_ms, touch_ms) = timed_apart(|| backed_room::<u64>(3 << 20));
        assert!(room.capacity() >= 3 << 20 && touch_ms > 0.0 && own_ms >= 0.0);
        let v = backed_vec(3 << 20, 7u16);
        assert!(v.len() == 3 << 20 && v.iter().all(|&x| x == 7));
        let huge: Vec<u64> = huge_backed_room(9 << 20);
        // SAFETY: as above.
        let bytes = unsafe { std::slice::from_raw_parts(huge.as_ptr() as *const u8, 9 << 23) };
        assert_eq!(resident_pages(bytes).0, resident_pages(bytes).1);
        assert_eq!(huge_backed_vec(70_000, 3u8), vec![3u8; 70_000]);
        assert_eq!(backed_vec(5, [1u8; 3]), vec![[1u8; 3]; 5]);
    }

    #[test]
    fn first_touch_backs_each_block_and_times_it_apart() {
        for on in [true, false] {
            let n = 48 << 20;
            let mut fresh = vec![0u8; n];
            let touch = FirstTouch::new(on);
            {
                let (a, b) = fresh.split_at_mut(n / 2);
                touch.block(&mut [a, b], || vec![vec![3; n / 2], vec![5; n / 2]]);
            }
            assert!(fresh[..n / 2].iter().all(|&x| x == 3));
            assert!(fresh[n / 2..].iter().all(|&x| x == 5));
            let share = touch.share();
            assert!((0.0..1.0).contains(&share), "{share}");
            assert_eq!(share > 0.0, on, "{share}");
        }
    }
}
