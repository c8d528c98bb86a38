//! `cargo run --release --example fuzz -- N [SEED] [TARGET]`: N mutated cases per
//! target (every reader, the scene, TF and `.npy` parsers), then a report of
//! cases, accepted, rejected, failures (panics, unclear errors, non-finite
//! values, allocations past the bound), slowest case and peak memory. A hang ends
//! the run with exit 3 naming the target. `tools/fuzz.sh N` runs it.

#[path = "../tests/common/formats.rs"]
mod formats;
#[path = "../tests/common/harness.rs"]
mod harness;

#[global_allocator]
static ALLOC: harness::Counting = harness::Counting;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let cases: usize = args.first().and_then(|a| a.parse().ok()).unwrap_or(10_000);
    let seed: u64 = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(1);
    let only = args.get(2).cloned();
    let dir = std::env::temp_dir().join(format!("cellproj-fuzz-{}", std::process::id()));
    let t0 = std::time::Instant::now();
    println!(
        "| target | cases | accepted | rejected | failures | slowest ms | peak MB | peak / input |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    let mut failed = 0;
    for t in harness::targets() {
        if only.as_deref().is_some_and(|o| o != t.name) {
            continue;
        }
        let d = dir.join(t.name);
        std::fs::create_dir_all(&d).expect("fuzz folder");
        let st = harness::fuzz(&t, cases, seed, None, &d);
        println!("{}", st.row());
        for f in &st.failures {
            eprintln!("{}: {f}", st.target);
        }
        failed += st.failures.len();
    }
    println!(
        "\n{failed} failures; {:.0} s; inputs of failures kept under {}",
        t0.elapsed().as_secs_f64(),
        dir.display()
    );
    if failed > 0 {
        std::process::exit(1);
    }
    let _ = std::fs::remove_dir_all(&dir);
}
