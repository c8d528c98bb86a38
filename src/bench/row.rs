//! A benchmark's rows and report: what each configuration measured, and the
//! Markdown and CSV tables of them.

use super::frames::{frame_cameras, median_of, timing_gap, Frames};
use super::path::CEILING_HULL;
use super::spec::BenchSpec;
use super::{coverage, plot, repeat, stats, table};
use crate::camera::Camera;
use crate::error::Result;
use crate::gpu::MemoryKind;
use crate::render::{self, PathStats};
use crate::scene::Scene;
use serde::Serialize;

/// How `--breakdown` measures a frame's geometry (the report states it).
pub const BREAKDOWN_METHOD: &str = "geometry_ms: each timed frame drawn again at the same camera with a one-pixel scissor (raster passes: every vertex shaded, every primitive clipped, set up and culled by its bounds) and footprints clipped to one pixel (compute passes: every tet projected, split and set up); fragment_ms: the draw's median less geometry_ms (at least 0)";

/// One configuration's measurements.
#[derive(Debug, Clone, Serialize)]
pub struct BenchRow {
    pub scene: String,
    pub path: String,
    /// A bound probe's row (`probe-…`): a shader with part of its work left out,
    /// not an image.
    pub probe: bool,
    /// Whether its path rasterizes the modern path's hulls (`PathKind::hulls`), so
    /// that `ceiling-hull` is its ceiling too (not in the report).
    #[serde(skip)]
    pub hulls: bool,
    pub device: String,
    pub driver: String,
    /// The machine that measured the row (GUIDE §7 `host`).
    pub host: crate::host::Host,
    pub model: String,
    pub size: [usize; 2],
    pub vertex_memory: String,
    pub tets: usize,
    pub frames: usize,
    pub draw_ms_median: f64,
    pub draw_ms_min: f64,
    pub draw_ms_max: f64,
    pub wall_ms_median: f64,
    pub fps: f64,
    pub tets_per_s: f64,
    pub mb_per_s: f64,
    pub bytes_per_tet: f64,
    pub buffer_bytes: u64,
    /// Bytes of every device buffer the path's data took (`buffer_bytes` and
    /// the rooms its passes write), as `render --json`'s `device_bytes`.
    pub device_bytes: u64,
    pub device_local: bool,
    /// The memory-type flags of the path's buffer (what `vertex_memory` got).
    pub memory_flags: String,
    pub preprocess_ms: f64,
    pub preprocess_tets_per_s: f64,
    pub peak_rss_mb: f64,
    /// The same peak in bytes (the whole bench process so far: it keeps its
    /// peak across configurations).
    pub peak_rss_bytes: Option<u64>,
    /// tets/s as a fraction of the ceiling's, measured in the same run (with
    /// `--repeat`, the median of the repetitions' ratios).
    pub of_ceiling: Option<f64>,
    /// tets/s as a fraction of `ceiling-hull`'s (the hull with a constant fragment),
    /// for the paths that draw hulls: each compared with its own triangles.
    pub of_ceiling_hull: Option<f64>,
    /// Repetitions measured (`--repeat`; 1 without it).
    pub repeats: usize,
    /// With `--repeat`: an interval of `of_ceiling`'s median over the repetitions
    /// (`stats::median_interval`; its coverage in `interval_coverage`).
    pub of_ceiling_lo: Option<f64>,
    pub of_ceiling_hi: Option<f64>,
    /// Sorted volume: tets/s as a fraction of emission's on the same path, scene,
    /// size and memory, measured in the same run; its interval with `--repeat`.
    pub of_emission: Option<f64>,
    pub of_emission_lo: Option<f64>,
    pub of_emission_hi: Option<f64>,
    /// Where the peer ran: tets/s as a multiple of the peer's at the same scene and
    /// size (1 on the peer's own row); its interval with `--repeat`.
    pub of_peer: Option<f64>,
    pub of_peer_lo: Option<f64>,
    pub of_peer_hi: Option<f64>,
    /// The probability that each `_lo`–`_hi` interval holds the true median (at least
    /// 0.95 from six repetitions; the whole range, with less, below).
    pub interval_coverage: Option<f64>,
    /// Fragment-shader invocations per tet (median frame), from a
    /// pipeline-statistics query where the device counts them.
    pub fragments_per_tet: Option<f64>,
    /// Fragment-shader invocations per second of draw time (median frame).
    pub fragments_per_s: Option<f64>,
    /// Vertex-shader invocations and clipping primitives of the median frame
    /// (pipeline statistics, where the device counts them).
    pub vertex_invocations: Option<f64>,
    pub primitives: Option<f64>,
    /// Pixel centres covered by the tets' front faces per tet, counted exactly on
    /// the CPU at the row's cameras (`coverage`): what the frame's per-pixel work
    /// is per, beside the device's `fragments_per_tet` (on lavapipe, shaded lanes).
    pub covered_px_per_tet: Option<f64>,
    /// `--breakdown`: the draw's geometry (the same frame with next to no
    /// rasterization, `BREAKDOWN_METHOD`) and the rest of it (median ms).
    pub geometry_ms: Option<f64>,
    pub fragment_ms: Option<f64>,
    /// The frame's passes besides the draw (visibility sort, order upload),
    /// median ms; counted in `tets_per_s`.
    pub sort_ms_median: Option<f64>,
    /// The sort's share of the frame (median sort / (median draw + median sort)).
    pub sort_share: Option<f64>,
    /// The CPU time of the sort run ahead, during the previous frame's draw
    /// (median ms): not in `tets_per_s`, which counts only the wait for it (in
    /// `sort_ms_median`). `None` where each frame sorted in its own time.
    pub sort_ahead_ms_median: Option<f64>,
    /// Why this configuration could not run (a device limit, say); the numbers are then NaN.
    pub error: Option<String>,
    /// What the row is, where the path alone does not say (the peer's renderer).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
    /// `--target-error`: the relative RMSE predicted for the row's configuration,
    /// which the dial chose (`crate::dial`), and that configuration (knob name as
    /// its flag without dashes → value).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub predicted_error: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub chosen: Option<std::collections::BTreeMap<String, String>>,
    /// Under `mpirun` (`--features mpi`): the ranks' figures, medians over
    /// the frames, as fields of the row (GUIDE §7).
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub ranked: Option<render::RankFigures>,
}

#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    pub device: String,
    pub driver: String,
    pub host: crate::host::Host,
    /// With `--breakdown`: how `geometry_ms` was measured.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub breakdown: Option<String>,
    pub lp_num_threads: Option<String>,
    pub cpus: usize,
    /// Whether the device has host memory that is not device-local.
    pub host_only_memory: bool,
    pub rows: Vec<BenchRow>,
}

/// One configuration's row from its measured frames.
pub(crate) fn row(
    scene: &Scene,
    path: &str,
    memory: MemoryKind,
    stats: &PathStats,
    frames: &Frames,
) -> BenchRow {
    let (gpu, wall, fragments) = (&frames.draw[..], &frames.wall[..], &frames.fragments[..]);
    let sort = (!frames.extra.is_empty()).then(|| stats::median(&frames.extra));
    let ahead = (!frames.ahead.is_empty()).then(|| stats::median(&frames.ahead));
    let med = stats::median(gpu);
    let frame_ms = med + sort.unwrap_or(0.0);
    let frags = (!fragments.is_empty()).then(|| stats::median(fragments));
    let wmed = stats::median(wall);
    let preprocess_ms = stats.preprocess_ms();
    let model = if path == CEILING_HULL {
        "pass-through (hull)".to_string()
    } else {
        scene.model.name().to_string()
    };
    BenchRow {
        scene: scene.source.describe(),
        path: path.to_string(),
        // The hull ceiling is drawn by a probe's shader, but it is a ceiling.
        probe: scene.knobs.probe.is_some() && path != CEILING_HULL,
        hulls: scene.path.hulls,
        device: stats.device.name.clone(),
        driver: stats.device.driver.clone(),
        host: crate::host::Host::this().clone(),
        model,
        size: [scene.width, scene.height],
        vertex_memory: memory.name().into(),
        tets: stats.tets,
        frames: gpu.len(),
        draw_ms_median: med,
        draw_ms_min: stats::min(gpu),
        draw_ms_max: stats::max(gpu),
        wall_ms_median: wmed,
        fps: 1e3 / wmed,
        tets_per_s: stats.tets as f64 / (frame_ms / 1e3),
        mb_per_s: stats.buffer_bytes as f64 / 1e6 / (frame_ms / 1e3),
        bytes_per_tet: stats.bytes_per_tet,
        buffer_bytes: stats.buffer_bytes,
        device_bytes: stats.device_bytes,
        device_local: stats.device_local,
        memory_flags: stats.memory_flags.clone(),
        preprocess_ms,
        preprocess_tets_per_s: stats.tets as f64 / (preprocess_ms / 1e3),
        peak_rss_mb: stats::peak_rss_mb().unwrap_or(f64::NAN),
        peak_rss_bytes: crate::mem::peak_rss_bytes(),
        of_ceiling: None,
        of_ceiling_hull: None,
        repeats: 1,
        of_ceiling_lo: None,
        of_ceiling_hi: None,
        of_emission: None,
        of_emission_lo: None,
        of_emission_hi: None,
        of_peer: None,
        of_peer_lo: None,
        of_peer_hi: None,
        interval_coverage: None,
        fragments_per_tet: frags.map(|f| f / stats.tets.max(1) as f64),
        fragments_per_s: frags.map(|f| f / (med / 1e3)),
        covered_px_per_tet: None,
        vertex_invocations: median_of(&frames.vertices),
        primitives: median_of(&frames.primitives),
        geometry_ms: median_of(&frames.geometry),
        // The parts add up to the draw's median (a geometry timed above it, in a
        // noisy frame, leaves no rest).
        fragment_ms: median_of(&frames.geometry).map(|g| (med - g).max(0.0)),
        sort_ms_median: sort,
        sort_share: sort.map(|x| x / frame_ms),
        sort_ahead_ms_median: ahead,
        error: None,
        note: timing_gap(frame_ms, wmed),
        predicted_error: None,
        chosen: None,
        ranked: None,
    }
}

/// Covered pixel centres per tet of one scene's mesh at the timed frames' cameras,
/// counted once per image size (every model and memory kind of the scene shares
/// the mesh and the cameras).
#[derive(Default)]
pub(crate) struct Covered(std::collections::BTreeMap<(usize, usize), Option<f64>>);

impl Covered {
    pub(crate) fn at(
        &mut self,
        spec: &BenchSpec,
        prep: &render::Prepared,
        size: (usize, usize),
    ) -> Option<f64> {
        *self.0.entry(size).or_insert_with(|| {
            let cameras: Vec<Camera> = frame_cameras(prep.mesh.bounds(), spec.warmup, spec.frames)
                .into_iter()
                .filter(|c| c.0)
                .map(|c| c.1)
                .collect();
            coverage::per_tet(&prep.mesh, &cameras, size.0, size.1)
        })
    }
}

/// The first line of a `bench --out` file written while the run goes on.
pub const PARTIAL: &str =
    "partial: the rows measured so far; the run had not finished when this was written";

/// The row of a configuration the device cannot run, with the reason.
pub(crate) fn failed_row(
    scene: &Scene,
    path: &str,
    memory: MemoryKind,
    tets: usize,
    why: String,
) -> BenchRow {
    let stats = no_path_stats(tets);
    let nan = Frames {
        draw: vec![f64::NAN],
        wall: vec![f64::NAN],
        ..Default::default()
    };
    let mut x = row(scene, path, memory, &stats, &nan);
    x.error = Some(why);
    x
}

/// The figures of a path that built nothing (of `tets` cells): no device, no
/// buffer, no preprocessing.
pub(crate) fn no_path_stats(tets: usize) -> PathStats {
    PathStats {
        device: crate::gpu::DeviceInfo {
            name: String::new(),
            driver: String::new(),
            api_version: String::new(),
            validation: false,
            device_type: String::new(),
        },
        tets,
        bytes_per_tet: f64::NAN,
        buffer_bytes: 0,
        device_bytes: 0,
        device_local: false,
        memory_flags: String::new(),
        preprocess: vec![("none", f64::NAN, false)],
        notes: Vec::new(),
    }
}

pub const HEADER: [&str; 19] = [
    "scene",
    "cells",
    "path",
    "model",
    "size",
    "memory",
    "fps",
    "tets/sec",
    "MB/sec",
    "B/tet",
    "draw ms (median, min–max)",
    "geometry + fragment ms",
    "sort ms (share)",
    "of ceiling",
    "of emission / of peer",
    "frags/tet (covered px)",
    "preprocess tets/s",
    "peak MB",
    "note",
];

/// The report in the paper's shape (cells, fps, tets/sec, MB/sec) plus the rest.
pub fn rows_as_cells(r: &BenchReport) -> Vec<Vec<String>> {
    r.rows
        .iter()
        .map(|x| {
            let head = vec![
                x.scene.clone(),
                table::thousands(x.tets as f64),
                x.path.clone(),
                x.model.clone(),
                format!("{}×{}", x.size[0], x.size[1]),
                if x.memory_flags.is_empty() {
                    x.vertex_memory.clone()
                } else {
                    format!("{} ({})", x.vertex_memory, x.memory_flags)
                },
            ];
            // A row without a buffer of ours (the peer's): no bytes to show.
            let bytes = |v: f64| {
                if x.bytes_per_tet.is_finite() {
                    format!("{v:.1}")
                } else {
                    "–".into()
                }
            };
            let measured = if x.error.is_some() {
                vec!["–".to_string(); 12]
            } else {
                vec![
                    format!("{:.2}", x.fps),
                    table::thousands(x.tets_per_s),
                    bytes(x.mb_per_s),
                    bytes(x.bytes_per_tet),
                    format!(
                        "{:.1} ({:.1}–{:.1})",
                        x.draw_ms_median, x.draw_ms_min, x.draw_ms_max
                    ),
                    match (x.geometry_ms, x.fragment_ms) {
                        (Some(g), Some(f)) => format!("{g:.1} + {f:.1}"),
                        _ => "–".into(),
                    },
                    match (x.sort_ms_median, x.sort_share) {
                        // The sort run during the previous draw: its wait is
                        // in the frame, its own time beside it.
                        (Some(m), Some(f)) => match x.sort_ahead_ms_median {
                            Some(a) => format!("{m:.2} ({:.0}%), {a:.2} ahead", 100.0 * f),
                            None => format!("{m:.2} ({:.0}%)", 100.0 * f),
                        },
                        _ => "–".into(),
                    },
                    match x.of_ceiling_hull.filter(|_| x.path != CEILING_HULL) {
                        Some(h) => format!(
                            "{}; {:.0}% of ceiling-hull",
                            ratio(x.of_ceiling, x.of_ceiling_lo, x.of_ceiling_hi, "%"),
                            100.0 * h
                        ),
                        None => ratio(x.of_ceiling, x.of_ceiling_lo, x.of_ceiling_hi, "%"),
                    },
                    match (x.of_emission, x.of_peer) {
                        (Some(e), _) => format!(
                            "{} of emission",
                            ratio(Some(e), x.of_emission_lo, x.of_emission_hi, "%")
                        ),
                        (None, Some(p)) if x.path != repeat::PEER => format!(
                            "{} of peer",
                            ratio(Some(p), x.of_peer_lo, x.of_peer_hi, "×")
                        ),
                        _ => "–".into(),
                    },
                    match (x.fragments_per_tet, x.covered_px_per_tet) {
                        (Some(f), Some(c)) => format!("{f:.1} ({c:.1} px)"),
                        (Some(f), None) => format!("{f:.1}"),
                        (None, Some(c)) => format!("– ({c:.1} px)"),
                        (None, None) => "–".into(),
                    },
                    if x.preprocess_ms > 0.0 {
                        table::thousands(x.preprocess_tets_per_s)
                    } else {
                        "–".into()
                    },
                    format!("{:.0}", x.peak_rss_mb),
                ]
            };
            let mut v = head;
            v.extend(measured);
            v.push(
                x.error
                    .clone()
                    .or_else(|| x.note.clone())
                    .unwrap_or_default(),
            );
            v
        })
        .collect()
}

/// A ratio as a percentage (`unit` "%") or a multiple ("×"), with its interval over the
/// repetitions where there is one: "48% (46–50)".
pub(crate) fn ratio(x: Option<f64>, lo: Option<f64>, hi: Option<f64>, unit: &str) -> String {
    let show = |v: f64| match unit {
        "%" => format!("{:.0}", 100.0 * v),
        _ => format!("{v:.2}"),
    };
    match (x, lo, hi) {
        (Some(x), Some(lo), Some(hi)) => format!("{}{unit} ({}–{})", show(x), show(lo), show(hi)),
        (Some(x), _, _) => format!("{}{unit}", show(x)),
        _ => "–".into(),
    }
}

impl BenchReport {
    pub fn markdown(&self) -> String {
        format!(
            "device: {} ({}); host: {}; LP_NUM_THREADS={}\n\n{}{}",
            self.device,
            self.driver,
            self.host.line(),
            self.lp_num_threads.as_deref().unwrap_or("unset"),
            self.breakdown
                .as_ref()
                .map(|b| format!("breakdown: {b}\n\n"))
                .unwrap_or_default(),
            table::markdown(&HEADER, &rows_as_cells(self))
        )
    }
    pub fn csv(&self) -> String {
        table::csv(&HEADER, &rows_as_cells(self))
    }
    /// Plots tets/s against tets, one line per path and model (SVG).
    /// tets/s against the pixels a tet covers (fragment-shader invocations per
    /// tet, the compute pass's footprint pixels), per path: where compute
    /// overtakes the rasterizer.
    pub fn plot_footprint(&self, path: &std::path::Path) -> Result<()> {
        let mut series: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
        for r in self.rows.iter().filter(|r| r.error.is_none()) {
            let Some(f) = r.fragments_per_tet else {
                continue;
            };
            let name = format!("{} {}", r.path, r.model);
            match series.iter_mut().find(|s| s.0 == name) {
                Some(s) => s.1.push((f, r.tets_per_s)),
                None => series.push((name, vec![(f, r.tets_per_s)])),
            }
        }
        for s in &mut series {
            s.1.sort_by(|a, b| a.0.total_cmp(&b.0));
        }
        plot::lines(
            path,
            &format!("tets/s against pixels per tet — {}", self.device),
            "pixels (fragments) per tet",
            "tets/s",
            &series,
        )
    }

    pub fn plot(&self, path: &std::path::Path) -> Result<()> {
        let mut series: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
        for r in &self.rows {
            let name = format!("{} {}", r.path, r.model);
            match series.iter_mut().find(|s| s.0 == name) {
                Some(s) => s.1.push((r.tets as f64, r.tets_per_s)),
                None => series.push((name, vec![(r.tets as f64, r.tets_per_s)])),
            }
        }
        plot::lines(
            path,
            &format!("tets/s against mesh size — {}", self.device),
            "tets",
            "tets/s",
            &series,
        )
    }
}
