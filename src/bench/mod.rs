//! `cellproj bench`: frames per second, tets/s and MB/s of the GPU paths, in the
//! shape of the paper's Tables 1–3, with the device's rasterization ceiling
//! measured in the same run.
//!
//! One concept per file: `path` (what a row's path is), `spec` (what a run
//! measures), `frames` (cameras and timed frames), `row` (rows, report, tables),
//! `ceiling`, `interleave`, `run` (the run itself), `peer` (VTK beside it),
//! `repeat`, `source`, `coverage`, `stats`, `pareto`, `plot`, `table`, `sweep`.

pub mod ceiling;
pub mod coverage;
pub mod frames;
pub mod interleave;
pub mod pareto;
pub mod path;
pub mod peer;
pub mod plot;
pub mod repeat;
pub mod row;
pub mod run;
pub mod source;
pub mod spec;
pub mod split;
pub mod stats;
pub mod sweep;
pub mod table;

pub use ceiling::*;
pub use frames::*;
pub use path::*;
pub use row::*;
pub use run::*;
pub use source::{scaling_series, Source};
pub use spec::*;

#[cfg(test)]
mod tests {
    use super::frames::timing_gap;

    #[test]
    fn a_frame_the_timestamps_do_not_cover_is_noted() {
        assert_eq!(timing_gap(100.0, 101.0), None);
        assert_eq!(timing_gap(85.0, 100.0), None);
        let note = timing_gap(40.0, 100.0).expect("a 40% cover is noted");
        assert!(note.contains("40%") && note.contains("100.0 ms"), "{note}");
        // Small frames, where the submission itself is a large share: no note.
        assert_eq!(timing_gap(0.5, 2.0), None);
    }

    #[test]
    fn a_row_without_a_buffer_of_ours_shows_no_bytes() {
        // The peer's row (and a failed one) has no buffer: its MB/s and B/tet
        // are "–", not "0.0" and "NaN"; a measured row shows both.
        use super::row::*;
        use crate::gpu::MemoryKind;
        use crate::scene::Scene;
        let scene = Scene::resolve(crate::scene::SceneSettings {
            synthetic: Some("cube:2".into()),
            ..Default::default()
        })
        .unwrap();
        let mut peer = failed_row(&scene, "vtk-pt", MemoryKind::Device, 48, String::new());
        peer.error = None;
        let mut ours = peer.clone();
        ours.bytes_per_tet = 98.9;
        ours.mb_per_s = 12.5;
        let report = BenchReport {
            device: String::new(),
            driver: String::new(),
            host: crate::host::Host::default(),
            breakdown: None,
            lp_num_threads: None,
            cpus: 1,
            host_only_memory: false,
            rows: vec![peer, ours],
        };
        let cells = rows_as_cells(&report);
        let col = |name: &str| HEADER.iter().position(|h| *h == name).unwrap();
        for c in ["MB/sec", "B/tet"] {
            assert_eq!(cells[0][col(c)], "–", "{c}: {:?}", cells[0]);
        }
        assert_eq!(cells[1][col("MB/sec")], "12.5");
        assert_eq!(cells[1][col("B/tet")], "98.9");
    }
}
