//! `bench --calibrate-split FILE`: where this device's compute path should hand
//! a tet to the raster pass. A series of meshes whose tets cover fewer and
//! fewer pixels, each drawn with every tet in compute (`compute-all`) and with
//! every tet rasterized (`modern`) in one interleaved run; the footprint where
//! the two frames cost the same is the compute path's `--compute-max-px` for
//! `--split-profile FILE` (`knobs::SplitProfile`).

use super::path::BenchPath;
use super::row::BenchReport;
use crate::error::{Error, Result};
use crate::knobs::{SplitPoint, SplitProfile};

/// The meshes of the calibration when none are given: about 1,500 down to 17
/// covered pixels a tet at 512² (docs/results.md, "The compute path's crossover").
pub const SPLIT_SERIES: &[&str] = &["cube:6", "cube:12", "cube:24", "cube:40", "cube:56"];

/// The model the calibration draws.
pub const SPLIT_MODEL: &str = "emission";

/// The two configurations each mesh is drawn with: every tet in compute, every
/// tet rasterized.
pub fn split_paths() -> Result<Vec<BenchPath>> {
    ["compute-all", "modern"]
        .iter()
        .map(|p| BenchPath::parse(p))
        .collect()
}

/// The profile the run `report` measured: per mesh, the two frames' medians
/// and its covered pixels a tet; the threshold where they cross.
pub fn split_profile(report: &BenchReport) -> Result<SplitProfile> {
    let mut measured = Vec::new();
    for c in report.rows.iter().filter(|r| r.path == "compute-all") {
        let Some(r) = report
            .rows
            .iter()
            .find(|r| r.path == "modern" && r.scene == c.scene && r.size == c.size)
        else {
            continue;
        };
        let Some(px) = c.covered_px_per_tet.or(r.covered_px_per_tet) else {
            continue;
        };
        if c.error.is_none() && r.error.is_none() {
            measured.push(SplitPoint {
                scene: c.scene.clone(),
                covered_px_per_tet: px,
                compute_ms: c.draw_ms_median,
                raster_ms: r.draw_ms_median,
            });
        }
    }
    let points: Vec<(f64, f64, f64)> = measured
        .iter()
        .map(|p| (p.covered_px_per_tet, p.compute_ms, p.raster_ms))
        .collect();
    let (compute_max_px, how) = SplitProfile::crossover(&points).ok_or_else(|| {
        Error::Device(
            "the calibration measured no mesh on both sides (compute-all and modern)".into(),
        )
    })?;
    Ok(SplitProfile {
        device: report.device.clone(),
        driver: report.driver.clone(),
        host: format!(
            "{} ({}), {} cores",
            report.host.cpu, report.host.cpu_id, report.host.cores
        ),
        compute_max_px,
        how,
        measured,
    })
}
