//! `cargo run --release --example thread_wake [-- TRIES]`: what it costs this
//! machine to start work on an idle thread, the fixed part of every one-time
//! stage's time on a small mesh (tools/stage-scaling.sh, issue 32). Two
//! Markdown tables, medians with the 10th and 90th percentiles over TRIES
//! (1 to 100000, default 40; another is refused with exit 2):
//!
//! - the wake: a thread asleep on a condition variable for a gap (0.1, 1, 5 ms)
//!   is notified; the time until it runs;
//! - a parallel region after the pool has idled 5 ms: `threads × 4` items of a
//!   fixed spin each (50 µs to 1 ms), the time against its ideal (the items'
//!   sum over the threads), which is what a stage's parallel steps pay on a
//!   small mesh: on a pool whose workers the scheduler places (the pool
//!   `cellproj` runs on), and on one whose workers each keep a processor of
//!   their own, the two interleaved try by try.
//!
//! Pinning the workers was tried for the one-time stages and not kept
//! (docs/results.md, "Tried and not kept"): it brought these regions near their
//! ideal but the stages no closer to linear.

use rayon::prelude::*;
use std::sync::{Arc, Condvar, Mutex};

/// The processors this process may run on.
fn allowed() -> Vec<usize> {
    // SAFETY: a zeroed cpu_set_t is the empty set; sched_getaffinity fills
    // at most its size.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        if libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) != 0 {
            return Vec::new();
        }
        (0..libc::CPU_SETSIZE as usize)
            .filter(|&c| libc::CPU_ISSET(c, &set))
            .collect()
    }
}

/// A pool of one worker a processor of `cpus`, worker `i` kept on `cpus[i]`
/// where `pin`.
fn pool(cpus: &[usize], pin: bool) -> Result<rayon::ThreadPool, rayon::ThreadPoolBuildError> {
    let cpus = cpus.to_vec();
    let b = rayon::ThreadPoolBuilder::new().num_threads(cpus.len().max(1));
    if !pin || cpus.is_empty() {
        return b.build();
    }
    b.start_handler(move |i| {
        // SAFETY: a set of one processor this process may run on; a failure
        // leaves the worker where it was.
        unsafe {
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            libc::CPU_SET(cpus[i % cpus.len()], &mut set);
            libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set);
        }
    })
    .build()
}
use std::time::{Duration, Instant};

fn spin(d: Duration) {
    let t = Instant::now();
    while t.elapsed() < d {
        std::hint::spin_loop();
    }
}

/// Median, 10th and 90th percentiles.
fn spread(mut v: Vec<f64>) -> (f64, f64, f64) {
    v.sort_by(f64::total_cmp);
    let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    (at(0.5), at(0.1), at(0.9))
}

/// Microseconds from notifying a thread asleep for `gap` until it runs.
fn wake(gap: Duration) -> f64 {
    // (whether the sleeper waits, when it was notified)
    let state = Arc::new((Mutex::new((false, None::<Instant>)), Condvar::new()));
    let theirs = state.clone();
    let sleeper = std::thread::spawn(move || {
        let (lock, cv) = &*theirs;
        let mut s = lock.lock().unwrap_or_else(|e| e.into_inner());
        s.0 = true;
        cv.notify_one();
        while s.1.is_none() {
            s = cv.wait(s).unwrap_or_else(|e| e.into_inner());
        }
        s.1.map_or(f64::NAN, |t| t.elapsed().as_secs_f64() * 1e6)
    });
    let (lock, cv) = &*state;
    let mut s = lock.lock().unwrap_or_else(|e| e.into_inner());
    while !s.0 {
        s = cv.wait(s).unwrap_or_else(|e| e.into_inner());
    }
    drop(s);
    std::thread::sleep(gap);
    lock.lock().unwrap_or_else(|e| e.into_inner()).1 = Some(Instant::now());
    cv.notify_one();
    sleeper.join().unwrap_or(f64::NAN)
}

/// A region of `items` spins of `each` on `pool` after 5 ms idle: its time
/// over the ideal (the spins' sum shared by every thread).
fn region(pool: &rayon::ThreadPool, items: usize, each: Duration) -> f64 {
    std::thread::sleep(Duration::from_millis(5));
    let t = Instant::now();
    pool.install(|| (0..items).into_par_iter().for_each(|_| spin(each)));
    let ideal = items as f64 * each.as_secs_f64() / pool.current_num_threads() as f64;
    t.elapsed().as_secs_f64() / ideal
}

fn main() {
    let tries: usize = match std::env::args().nth(1) {
        None => 40,
        Some(a) => match a.parse() {
            Ok(n) if (1..=100_000).contains(&n) => n,
            _ => {
                eprintln!("thread_wake: TRIES must be a whole number from 1 to 100000, not '{a}'");
                std::process::exit(2);
            }
        },
    };
    let cpus = allowed();
    let (Ok(free), Ok(pinned)) = (pool(&cpus, false), pool(&cpus, true)) else {
        eprintln!("thread_wake: no thread pool");
        std::process::exit(1);
    };
    let threads = pinned.current_num_threads();
    println!(
        "host: {}; pools of {threads} threads; {tries} tries each",
        cellproj::host::Host::this().line()
    );
    println!();
    println!("| a thread asleep for | wakes in (µs): median | p10 | p90 |");
    println!("|---|---|---|---|");
    for gap_us in [100u64, 1000, 5000] {
        let gap = Duration::from_micros(gap_us);
        let (m, lo, hi) = spread((0..tries).map(|_| wake(gap)).collect());
        println!(
            "| {} ms | {m:.0} | {lo:.0} | {hi:.0} |",
            gap_us as f64 / 1e3
        );
    }
    println!();
    let items = 4 * threads;
    println!("| {items} items after 5 ms idle, each | region / ideal, the scheduler's placing: median (p10–p90) | each worker on its own processor |");
    println!("|---|---|---|");
    for each_us in [50u64, 200, 1000] {
        let each = Duration::from_micros(each_us);
        // The two pools interleaved, try by try.
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for _ in 0..tries {
            a.push(region(&free, items, each));
            b.push(region(&pinned, items, each));
        }
        let cell = |v: Vec<f64>| {
            let (m, lo, hi) = spread(v);
            format!("{m:.2} ({lo:.2}–{hi:.2})")
        };
        println!("| {each_us} µs | {} | {} |", cell(a), cell(b));
    }
}
