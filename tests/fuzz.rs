//! The mutation fuzzer (tests/common/harness.rs) over every reader and the
//! scene, TF and `.npy` parsers, bounded to about a minute in all; the long run
//! is `tools/fuzz.sh N` (docs/reliability.md). Any panic, hang, unbounded
//! allocation, unclear error or non-finite accepted value fails.

mod common;
use common::harness::{fuzz, targets, Counting};
use std::time::Duration;

#[global_allocator]
static ALLOC: Counting = Counting;

#[test]
fn every_reader_survives_mutated_input() {
    let d = common::tmp();
    let all = targets();
    // About a minute for the whole suite's run, shared by the targets.
    let budget = Duration::from_secs_f64(50.0 / all.len() as f64);
    let mut failures = Vec::new();
    eprintln!("{}", common::harness::REPORT_HEADER);
    for t in &all {
        let dir = d.path().join(t.name);
        std::fs::create_dir_all(&dir).unwrap();
        let st = fuzz(t, 5_000, 0xC0FFEE, Some(budget), &dir);
        eprintln!("{}", st.row());
        assert!(st.cases >= 20, "{}: only {} cases ran", st.target, st.cases);
        failures.extend(st.failures.iter().map(|f| format!("{}: {f}", st.target)));
    }
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
}
