//! `cellproj bench`: frames per second, tets/s and MB/s of the GPU paths, in the
//! shape of the paper's Tables 1–3, with the device's rasterization ceiling
//! measured in the same run.

pub mod coverage;
pub mod pareto;
pub mod peer;
pub mod plot;
pub mod repeat;
pub mod source;
pub mod stats;
pub mod sweep;
pub mod table;

/// The most timed frames a configuration takes (`--frames`): ten thousand frames of
/// even a small scene are minutes; the timings are kept per frame.
pub const MAX_FRAMES: usize = 10_000;
/// The most untimed frames first (`--warmup`).
pub const MAX_WARMUP: usize = 1_000;
/// The most `--repeat` takes.
pub const MAX_REPEAT: usize = 1_000;

use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::gpu::MemoryKind;
use crate::layout::legacy::VertexFormat;
use crate::optics::Model;
use crate::render::{self, PathStats, Session};
use crate::scene::Scene;
use serde::Serialize;
pub use source::{scaling_series, Source};
use std::time::Instant;

/// A path as the benchmark names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum BenchPath {
    #[serde(rename = "legacy-f32")]
    LegacyF32,
    #[serde(rename = "legacy-i16")]
    LegacyI16,
    #[serde(rename = "modern")]
    Modern,
    /// The modern path with its fragment stage gathering the planes from memory.
    #[serde(rename = "modern-gathered")]
    ModernGathered,
    #[serde(rename = "compute")]
    Compute,
    /// The compute path with every tet in compute (no raster pass).
    #[serde(rename = "compute-all")]
    ComputeAll,
    /// The compute path with the tets over the limit in work groups (`--large-tets group`).
    #[serde(rename = "compute-group")]
    ComputeGroup,
    /// A bound probe: a path's shader with part of its work left out (`probe-…`).
    #[serde(serialize_with = "probe_name")]
    Probe(crate::knobs::Probe),
    /// The second ceiling (`ceiling-hull`): the modern/compute footprint geometry
    /// (the hull) with a constant fragment, added beside `ceiling` wherever a path
    /// draws hulls.
    #[serde(rename = "ceiling-hull")]
    CeilingHull,
}

fn probe_name<S: serde::Serializer>(
    p: &crate::knobs::Probe,
    s: S,
) -> std::result::Result<S::Ok, S::Error> {
    s.serialize_str(p.name())
}

/// The second ceiling's path name.
pub const CEILING_HULL: &str = "ceiling-hull";

impl BenchPath {
    /// Whether the path draws the modern path's footprint hulls (its own or the
    /// compute path's raster part), so that `ceiling-hull` is its own ceiling.
    pub fn draws_hulls(self) -> bool {
        use crate::knobs::Probe;
        matches!(
            self,
            BenchPath::Modern
                | BenchPath::ModernGathered
                | BenchPath::Compute
                | BenchPath::ComputeAll
                | BenchPath::ComputeGroup
                | BenchPath::Probe(Probe::HullConstant | Probe::HullTable | Probe::ComputeNoTable)
        )
    }
}

impl BenchSpec {
    /// The spec as run: with the ceiling asked and a path that draws hulls,
    /// `ceiling-hull` follows the paths.
    fn with_hull_ceiling(&self) -> BenchSpec {
        let mut s = self.clone();
        if s.ceiling
            && s.paths.iter().any(|p| p.draws_hulls())
            && !s.paths.contains(&BenchPath::CeilingHull)
        {
            s.paths.push(BenchPath::CeilingHull);
        }
        s
    }
}

/// The bound probes, as `bench --paths` names them (never in a default set).
pub const PROBES: [crate::knobs::Probe; 4] = [
    crate::knobs::Probe::HullConstant,
    crate::knobs::Probe::HullTable,
    crate::knobs::Probe::Legacy3d,
    crate::knobs::Probe::ComputeNoTable,
];

impl BenchPath {
    pub fn parse(s: &str) -> Result<BenchPath> {
        match s {
            "legacy-f32" | "legacy" => Ok(BenchPath::LegacyF32),
            "legacy-i16" => Ok(BenchPath::LegacyI16),
            "modern" => Ok(BenchPath::Modern),
            "modern-gathered" => Ok(BenchPath::ModernGathered),
            "compute" => Ok(BenchPath::Compute),
            "compute-all" => Ok(BenchPath::ComputeAll),
            "compute-group" => Ok(BenchPath::ComputeGroup),
            CEILING_HULL => Ok(BenchPath::CeilingHull),
            other => match PROBES.iter().find(|p| p.name() == other) {
                Some(&p) => Ok(BenchPath::Probe(p)),
                None => Err(Error::usage(format!(
                    "--paths: bench path '{other}': expected legacy-f32, legacy-i16, modern, modern-gathered, compute, compute-all, compute-group or a probe ({})",
                    PROBES.map(|p| p.name()).join(", ")
                ))),
            },
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            BenchPath::LegacyF32 => "legacy-f32",
            BenchPath::LegacyI16 => "legacy-i16",
            BenchPath::Modern => "modern",
            BenchPath::ModernGathered => "modern-gathered",
            BenchPath::Compute => "compute",
            BenchPath::ComputeAll => "compute-all",
            BenchPath::ComputeGroup => "compute-group",
            BenchPath::Probe(p) => p.name(),
            BenchPath::CeilingHull => CEILING_HULL,
        }
    }
    /// The scene on this path (typed: the path and its record format).
    pub fn apply(self, s: &mut Scene) {
        match self {
            BenchPath::LegacyF32 | BenchPath::LegacyI16 => {
                s.path = &crate::paths::LEGACY;
                s.knobs.vertex_format = if self == BenchPath::LegacyI16 {
                    VertexFormat::I16
                } else {
                    VertexFormat::F32
                };
            }
            BenchPath::Modern => s.path = &crate::paths::MODERN,
            BenchPath::ModernGathered => {
                s.path = &crate::paths::MODERN;
                s.knobs.segment = Some(crate::knobs::Segment::Gathered);
            }
            BenchPath::Compute => s.path = &crate::paths::COMPUTE,
            BenchPath::ComputeAll => {
                s.path = &crate::paths::COMPUTE;
                s.knobs.compute_max_px = crate::knobs::MAX_COMPUTE_MAX_PX;
            }
            BenchPath::ComputeGroup => {
                s.path = &crate::paths::COMPUTE;
                s.knobs.large_tets = crate::knobs::LargeTets::Group;
            }
            BenchPath::CeilingHull => {
                BenchPath::Probe(crate::knobs::Probe::HullConstant).apply(s);
                // A ceiling draws in any order: no sort in its frame.
                s.knobs.sort = Some(crate::knobs::Sort::None);
            }
            BenchPath::Probe(p) => {
                use crate::knobs::Probe;
                match p {
                    Probe::HullConstant | Probe::HullTable => s.path = &crate::paths::MODERN,
                    // The chain of the default record format.
                    Probe::Legacy3d => {
                        s.path = &crate::paths::LEGACY;
                        s.knobs.vertex_format = VertexFormat::I16;
                    }
                    Probe::ComputeNoTable => s.path = &crate::paths::COMPUTE,
                }
                s.knobs.probe = Some(p);
            }
        }
    }
}

/// What to benchmark: every combination of scenes × paths × models × sizes × memories.
#[derive(Debug, Clone)]
pub struct BenchSpec {
    /// Resolved scenes (mesh or synthetic, scalar, TF, density …); the
    /// benchmark sets path, model, size and memory on copies.
    pub scenes: Vec<Scene>,
    pub paths: Vec<BenchPath>,
    pub models: Vec<Model>,
    pub sizes: Vec<(usize, usize)>,
    pub memories: Vec<MemoryKind>,
    pub frames: usize,
    pub warmup: usize,
    /// Also measure the rasterization ceiling (pass-through shader, legacy vertices).
    pub ceiling: bool,
    /// The device every configuration runs on (opened once).
    pub device: Option<String>,
    /// Also time VTK's projected-tetrahedra mapper on each scene and size
    /// (tools/peer_vtk.py), for the ratio in the same run.
    pub peer_vtk: bool,
    /// Take the frames of a scene's configurations at one size and memory kind
    /// (every model's paths and ceiling) in turn instead of one configuration
    /// after another, so that their medians cover the same seconds of a noisy
    /// machine (`interleaved_groups`).
    pub interleave: bool,
    /// Sort each frame's cells during the previous frame's draw (frames in
    /// flight: the turning camera is known ahead), as a renderer would; else
    /// in its own frame, after the previous draw.
    pub sort_ahead: bool,
    /// Interleaved repetitions of every group (`--repeat`, at least 1): each row the
    /// medians over them, each ratio with an interval (`repeat::merge`).
    pub repeat: usize,
    /// After each timed frame, the same frame again for its geometry alone
    /// (`Gpu::set_geometry_only`): `geometry_ms` and `fragment_ms` per row.
    pub breakdown: bool,
}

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

/// The camera of frame `k` of `n`: the default framing turned about +y.
pub fn turning_camera(bounds: [f64; 6], k: usize, n: usize) -> Camera {
    Camera::framing(bounds, Some((360.0 * k as f64 / n.max(1) as f64, 20.0)))
}

/// The cameras of `warmup` untimed and then `frames` timed frames, each with
/// the camera of the frame after it (`None` for the last): the warm-up turns
/// once round, then the timed frames do.
pub fn frame_cameras(
    bounds: [f64; 6],
    warmup: usize,
    frames: usize,
) -> Vec<(bool, Camera, Option<Camera>)> {
    let cams: Vec<(bool, Camera)> = (0..warmup)
        .map(|k| (false, turning_camera(bounds, k, warmup.max(1))))
        .chain((0..frames).map(|k| (true, turning_camera(bounds, k, frames))))
        .collect();
    (0..cams.len())
        .map(|i| (cams[i].0, cams[i].1, cams.get(i + 1).map(|c| c.1)))
        .collect()
}

/// Runs `frames` timed draws (after `warmup`) with a turning camera, each
/// given the next frame's camera; returns per-frame GPU draw times and wall
/// times (ms).
pub fn time_frames(
    r: &mut impl FnMut(&Camera, Option<&Camera>) -> Result<f64>,
    bounds: [f64; 6],
    warmup: usize,
    frames: usize,
) -> Result<(Vec<f64>, Vec<f64>)> {
    let (mut gpu, mut wall) = (Vec::with_capacity(frames), Vec::with_capacity(frames));
    for (timed, cam, next) in frame_cameras(bounds, warmup, frames) {
        let t = Instant::now();
        let ms = r(&cam, next.as_ref())?;
        if timed {
            gpu.push(ms);
            wall.push(t.elapsed().as_secs_f64() * 1e3);
        }
    }
    Ok((gpu, wall))
}

/// One configuration's row from its measured frames.
fn row(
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
    }
}

/// Covered pixel centres per tet of one scene's mesh at the timed frames' cameras,
/// counted once per image size (every model and memory kind of the scene shares
/// the mesh and the cameras).
#[derive(Default)]
struct Covered(std::collections::BTreeMap<(usize, usize), Option<f64>>);

impl Covered {
    fn at(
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

/// The median of `v`, `None` where it is empty.
fn median_of(v: &[f64]) -> Option<f64> {
    (!v.is_empty()).then(|| stats::median(v))
}

/// A note where the GPU timestamps (and the CPU sort) account for much less of
/// a frame than its wall time, past the submission overhead: a pass was timed
/// short (lavapipe can date a compute submission's timestamps early after a
/// raster pass has run), and the row's rates overstate it.
fn timing_gap(frame_ms: f64, wall_ms: f64) -> Option<String> {
    (wall_ms > 5.0 && frame_ms < 0.8 * wall_ms).then(|| {
        format!(
            "the GPU timestamps cover {:.0}% of the frame's wall time ({wall_ms:.1} ms): compare this row by its wall time",
            100.0 * frame_ms / wall_ms
        )
    })
}

/// One configuration's timed frames: draw ms (GPU), wall ms, fragment counts,
/// the ms of the passes besides the draw counted in the frame, and of those
/// run ahead (each empty when there are none).
#[derive(Default)]
struct Frames {
    draw: Vec<f64>,
    wall: Vec<f64>,
    fragments: Vec<f64>,
    vertices: Vec<f64>,
    primitives: Vec<f64>,
    /// `--breakdown`: each timed frame's draw again, for its geometry alone.
    geometry: Vec<f64>,
    extra: Vec<f64>,
    ahead: Vec<f64>,
}

/// One frame's times: the draw's ms, the ms of its other passes (if any), and
/// of the passes run ahead, during the previous frame's draw (if any).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct FrameTimes {
    pub draw: f64,
    pub extra: Option<f64>,
    pub ahead: Option<f64>,
    /// Timed on the host by a program of its own (the peer): no device
    /// counters, no geometry pass.
    pub host: bool,
}

impl FrameTimes {
    /// The frame's time: the draw and the passes counted in it (ms).
    pub fn total(&self) -> f64 {
        self.draw + self.extra.unwrap_or(0.0)
    }
}

/// A frame's draw at a camera, given the next frame's camera where it is planned.
type FrameFn<'a> = dyn FnMut(&Camera, Option<&Camera>) -> Result<FrameTimes> + 'a;
/// The same for one of several configurations, by its slot.
type SlotFrameFn<'a> = dyn FnMut(usize, &Camera, Option<&Camera>) -> Result<FrameTimes> + 'a;

/// Times frames of `draw` and gathers each timed frame's fragment count.
fn measure(
    session: &Session,
    draw: &mut FrameFn,
    bounds: [f64; 6],
    sched: Schedule,
) -> Result<Frames> {
    let mut one = take_frames(session, 1, &mut |_, c, n| draw(c, n), bounds, sched)?;
    Ok(one.pop().unwrap_or_default())
}

/// The frames each configuration takes: untimed, timed, and whether each timed
/// frame is drawn again for its geometry.
#[derive(Debug, Clone, Copy)]
struct Schedule {
    warmup: usize,
    frames: usize,
    breakdown: bool,
}

impl BenchSpec {
    fn schedule(&self) -> Schedule {
        Schedule {
            warmup: self.warmup,
            frames: self.frames,
            breakdown: self.breakdown,
        }
    }
}

/// The frames of `slots` configurations taken in turn: each warm-up frame and
/// then each timed frame runs `draw(slot, camera, next)` for every slot before
/// the next camera (one slot: `measure`). Per slot, the timed frames' draw and
/// wall ms, fragment counts and the ms of the other passes.
fn take_frames(
    session: &Session,
    slots: usize,
    draw: &mut SlotFrameFn,
    bounds: [f64; 6],
    sched: Schedule,
) -> Result<Vec<Frames>> {
    let breakdown = sched.breakdown;
    let mut out: Vec<Frames> = (0..slots).map(|_| Frames::default()).collect();
    for (timed, cam, next) in frame_cameras(bounds, sched.warmup, sched.frames) {
        for (slot, f) in out.iter_mut().enumerate() {
            let t = Instant::now();
            let times = draw(slot, &cam, next.as_ref())?;
            if !timed {
                continue;
            }
            f.wall.push(t.elapsed().as_secs_f64() * 1e3);
            f.draw.push(times.draw);
            if times.host {
                continue;
            }
            if let Some(n) = session.opened().and_then(|g| g.last_fragments()) {
                f.fragments.push(n as f64);
            }
            if let Some(g) = session.opened().and_then(|g| g.last_geometry()) {
                f.vertices.push(g.vertex_invocations as f64);
                f.primitives.push(g.primitives as f64);
            }
            f.extra.extend(times.extra);
            f.ahead.extend(times.ahead);
            if let (true, Some(gpu)) = (breakdown, session.opened()) {
                // The same frame for its geometry: the next frame's order is
                // planned again, as the frame above planned it.
                gpu.set_geometry_only(true);
                let geometry = draw(slot, &cam, next.as_ref());
                gpu.set_geometry_only(false);
                f.geometry.push(geometry?.draw);
            }
        }
    }
    Ok(out)
}

/// `scene0` set up for one configuration: the path, the image size, the memory kind.
fn configured(scene0: &Scene, path: BenchPath, size: (usize, usize), memory: MemoryKind) -> Scene {
    let mut scene = scene0.clone();
    path.apply(&mut scene);
    (scene.width, scene.height) = size;
    scene.knobs.memory = memory;
    scene
}

/// The first line of a `bench --out` file written while the run goes on.
pub const PARTIAL: &str =
    "partial: the rows measured so far; the run had not finished when this was written";

/// The path whose renderer draws the ceiling of a group whose paths cannot
/// (only the legacy path draws it): built for the ceiling alone.
pub const CEILING_PATH: BenchPath = BenchPath::LegacyI16;

/// The ceiling row's note when it was drawn by [`CEILING_PATH`], not one of `--paths`.
pub const CEILING_ADDED: &str = "drawn with legacy-i16's triangles (not among --paths)";

/// Why a group asked for the ceiling has none: [`CEILING_PATH`] could not be built.
pub const NO_CEILING: &str = "no ceiling: the legacy path that draws it could not run this scene";

/// Each row's tets/s as a fraction of the group's ceiling row, where it has one;
/// where `asked` and it has none, each measured row says why.
fn relative_to_ceiling(rows: &mut [BenchRow], asked: bool) {
    // The hull paths against their own triangles too.
    if let Some(rate) = rows
        .iter()
        .find(|r| r.path == CEILING_HULL)
        .map(|r| r.tets_per_s)
    {
        for r in rows.iter_mut() {
            let hull =
                BenchPath::parse(&r.path).is_ok_and(|p| p.draws_hulls()) || r.path == CEILING_HULL;
            if hull {
                r.of_ceiling_hull = Some(r.tets_per_s / rate);
            }
        }
    }
    match rows
        .iter()
        .find(|r| r.path == "ceiling")
        .map(|r| r.tets_per_s)
    {
        Some(rate) => {
            for r in rows {
                r.of_ceiling = Some(r.tets_per_s / rate);
            }
        }
        None if asked => {
            for r in rows
                .iter_mut()
                .filter(|r| r.error.is_none() && r.path != repeat::PEER)
            {
                r.note = Some(match r.note.take() {
                    Some(n) => format!("{n}; {NO_CEILING}"),
                    None => NO_CEILING.to_string(),
                });
            }
        }
        None => {}
    }
}

/// The ceiling's row, measured on a path's renderer (`stats`: that path's).
fn ceiling_row(
    scene: &Scene,
    memory: MemoryKind,
    r: &dyn render::RenderPath,
    frames: &Frames,
) -> BenchRow {
    let mut stats = r.stats();
    let bytes_per_tet = r.ceiling_bytes_per_tet().unwrap_or(f64::NAN);
    // The ceiling reads the positions only, in the path's own record format.
    stats.bytes_per_tet = bytes_per_tet;
    stats.buffer_bytes = (stats.tets as f64 * bytes_per_tet) as u64;
    stats.preprocess.clear();
    let mut c = row(scene, "ceiling", memory, &stats, frames);
    // Drawn by a probe's renderer too: its own shaders, no probe.
    c.probe = false;
    c.model = "pass-through".into();
    c.preprocess_ms = 0.0;
    c.of_ceiling = Some(1.0);
    c
}

/// The rows of one scene at one size and memory kind — for each model its
/// paths, and the ceiling on the first path that has one — with their frames
/// taken in turn: every configuration is built first, then each warm-up and
/// each timed frame runs once per configuration before the next, at the same
/// camera. So the medians cover the same seconds, and a ratio between rows
/// (of the ceiling, or sorted volume against emission) does not follow the
/// machine's load from one configuration to the next (the default order
/// times each configuration's frames in one block). One list of rows per
/// model, in the default order's order.
fn interleaved_groups(
    session: &Session,
    spec: &BenchSpec,
    models: &[(Scene, render::Prepared)],
    size: (usize, usize),
    memory: MemoryKind,
) -> Result<Vec<Vec<BenchRow>>> {
    let Some(bounds) = models.first().map(|m| m.1.mesh.bounds()) else {
        return Ok(Vec::new());
    };
    // Every configuration, built; a device limit is its row's error.
    struct Built<'g> {
        model: usize,
        path: BenchPath,
        scene: Scene,
        r: Box<dyn render::RenderPath + 'g>,
        /// Built to draw the ceiling only (CEILING_PATH): no row, no frames of its own.
        ceiling_only: bool,
    }
    let mut built: Vec<Built> = Vec::new();
    // Per model: its rows in order, a built configuration's index or a failed row.
    let mut order: Vec<Vec<std::result::Result<usize, BenchRow>>> = Vec::new();
    for (m, (scene0, prep)) in models.iter().enumerate() {
        let mut rows = Vec::new();
        for &path in &spec.paths {
            let scene = configured(scene0, path, size, memory);
            match render::build(session, &scene, prep) {
                Ok(r) => {
                    rows.push(Ok(built.len()));
                    built.push(Built {
                        model: m,
                        path,
                        scene,
                        r,
                        ceiling_only: false,
                    });
                }
                Err(e) if e.is_device_limit() => rows.push(Err(failed_row(
                    &scene,
                    path.name(),
                    memory,
                    prep.mesh.tets.len(),
                    e.to_string(),
                ))),
                Err(e) => return Err(e),
            }
        }
        order.push(rows);
    }
    // Per model, the configuration whose renderer also draws the ceiling; where
    // none of the asked paths can, CEILING_PATH is built for it (its row last).
    let mut ceiling_of: Vec<Option<usize>> = vec![None; models.len()];
    if spec.ceiling {
        for (i, b) in built.iter_mut().enumerate() {
            let m = b.model;
            if ceiling_of[m].is_none()
                && b.r
                    .draw_ceiling(&models[m].1.camera)
                    .is_some_and(|r| r.is_ok())
            {
                ceiling_of[m] = Some(i);
            }
        }
        for (m, (scene0, prep)) in models.iter().enumerate() {
            if ceiling_of[m].is_some() {
                continue;
            }
            if let Some((scene, r)) = ceiling_renderer(session, scene0, prep, size, memory)? {
                ceiling_of[m] = Some(built.len());
                order[m].push(Ok(built.len()));
                built.push(Built {
                    model: m,
                    path: CEILING_PATH,
                    scene,
                    r,
                    ceiling_only: true,
                });
            }
        }
    }
    // The peer beside them, once per scene and size: the first model's scene.
    // Where it fails to start or in a frame, its row says why; the paths go on.
    let peer_scene = (spec.peer_vtk && memory == spec.memories[0]).then(|| {
        let mut scene = models[0].0.clone();
        (scene.width, scene.height) = size;
        scene
    });
    let mut peer = peer_scene
        .as_ref()
        .map(|scene| peer::Peer::start(scene, &models[0].1));
    // Slots: each configuration with a row, each model's ceiling, the peer.
    #[derive(Clone, Copy, PartialEq)]
    enum Slot {
        Row(usize),
        /// A model's ceiling, drawn by its owner's renderer.
        Ceiling(usize),
        Peer,
    }
    let slots: Vec<Slot> = (0..built.len())
        .filter(|&i| !built[i].ceiling_only)
        .map(Slot::Row)
        .chain(ceiling_of.iter().flatten().map(|&i| Slot::Ceiling(i)))
        .chain(matches!(peer, Some(Ok(_))).then_some(Slot::Peer))
        .collect();
    let frames = take_frames(
        session,
        slots.len(),
        &mut |slot, cam, next| match slots[slot] {
            Slot::Row(i) => frame(built[i].r.as_mut(), cam, next.filter(|_| spec.sort_ahead)),
            Slot::Ceiling(owner) => ceiling_frame(built[owner].r.as_mut(), cam),
            // After a failed frame the peer draws no more; its times are not used.
            Slot::Peer => {
                let draw = match &mut peer {
                    Some(Ok(p)) => p.frame(cam).unwrap_or_else(|e| {
                        peer = Some(Err(e));
                        f64::NAN
                    }),
                    _ => f64::NAN,
                };
                Ok(FrameTimes {
                    draw,
                    host: true,
                    ..Default::default()
                })
            }
        },
        bounds,
        spec.schedule(),
    )?;
    let peer_row = peer.zip(peer_scene.as_ref()).map(|(run, scene)| {
        let at = slots.iter().position(|s| *s == Slot::Peer);
        let ms = at.map(|k| frames[k].draw.clone()).unwrap_or_default();
        peer_row(scene, &models[0].1, run.and_then(|p| p.finish(ms)), true)
    });
    session.check_validation()?;
    let slot_of = |s: Slot| slots.iter().position(|x| *x == s);
    let mut groups: Vec<Vec<BenchRow>> = order
        .into_iter()
        .map(|rows| {
            let mut out = Vec::with_capacity(rows.len() + 1);
            for r in rows {
                match r {
                    Err(failed) => out.push(failed),
                    Ok(i) => {
                        let b = &built[i];
                        if let Some(own) = slot_of(Slot::Row(i)) {
                            out.push(row(
                                &b.scene,
                                b.path.name(),
                                memory,
                                &b.r.stats(),
                                &frames[own],
                            ));
                        }
                        if let Some(c) = slot_of(Slot::Ceiling(i)) {
                            let mut c = ceiling_row(&b.scene, memory, b.r.as_ref(), &frames[c]);
                            if b.ceiling_only {
                                c.note = Some(CEILING_ADDED.into());
                            }
                            out.push(c);
                        }
                    }
                }
            }
            out
        })
        .collect();
    // The peer's row beside the first model's, for its ratio to that ceiling (as blocked).
    if let (Some(r), Some(first)) = (peer_row, groups.first_mut()) {
        first.push(r);
    }
    Ok(groups)
}

/// `spec`'s rows for scene `base` with `interleaved_groups`: every model's
/// data prepared first, then a size and memory kind at a time.
fn run_interleaved(
    session: &Session,
    spec: &BenchSpec,
    base: &Scene,
    rows: &mut Vec<BenchRow>,
    (done, total): (&mut usize, usize),
    progress: &mut impl FnMut(usize, usize, &str),
    partial: &mut impl FnMut(&[BenchRow]),
) -> Result<()> {
    let models: Vec<(Scene, render::Prepared)> = spec
        .models
        .iter()
        .map(|&model| {
            let mut scene0 = base.clone();
            scene0.model = model;
            let prep = render::prepare(&scene0)?;
            Ok((scene0, prep))
        })
        .collect::<Result<_>>()?;
    let name = base.source.describe();
    let mut covered_at = Covered::default();
    for &size in &spec.sizes {
        for &memory in &spec.memories {
            let covered = covered_at.at(spec, &models[0].1, size);
            let mut reps = Vec::with_capacity(spec.repeat);
            for rep in 0..spec.repeat {
                let of = if spec.repeat > 1 {
                    format!(", repetition {}/{}", rep + 1, spec.repeat)
                } else {
                    String::new()
                };
                progress(
                    *done,
                    total,
                    &format!("{name} {}×{} (interleaved{of})", size.0, size.1),
                );
                let groups = interleaved_groups(session, spec, &models, size, memory)?;
                let mut rep_rows = Vec::new();
                for mut group in groups {
                    relative_to_ceiling(&mut group, spec.ceiling);
                    for r in &mut group {
                        r.covered_px_per_tet = covered;
                    }
                    rep_rows.extend(group);
                }
                repeat::relate(&mut rep_rows);
                reps.push(rep_rows);
            }
            let merged = repeat::merge(reps);
            *done += merged.iter().filter(|r| r.path != repeat::PEER).count();
            rows.extend(merged);
            partial(rows);
        }
    }
    Ok(())
}

/// `scene0` configured for CEILING_PATH and its renderer, built to draw the
/// ceiling of a group whose paths cannot (one frame drawn to check it); `None`
/// where the device cannot hold it.
fn ceiling_renderer<'g>(
    session: &'g Session,
    scene0: &Scene,
    prep: &'g render::Prepared,
    size: (usize, usize),
    memory: MemoryKind,
) -> Result<Option<(Scene, Box<dyn render::RenderPath + 'g>)>> {
    let scene = configured(scene0, CEILING_PATH, size, memory);
    let built = render::build(session, &scene, prep).and_then(|mut r| {
        ceiling_frame(r.as_mut(), &prep.camera)?;
        Ok(r)
    });
    match built {
        Ok(r) => Ok(Some((scene, r))),
        Err(e) if e.is_device_limit() => Ok(None),
        Err(e) => Err(e),
    }
}

/// A frame of the ceiling on a path's renderer (no other passes), or an error
/// where the path has no ceiling pass.
fn ceiling_frame(r: &mut dyn render::RenderPath, c: &Camera) -> Result<FrameTimes> {
    r.draw_ceiling(c)
        .unwrap_or_else(|| Err(Error::usage("this path has no ceiling")))
        .map(|draw| FrameTimes {
            draw,
            ..Default::default()
        })
}

/// A path's frame at camera `c`, `next` planned for the frame after it (the
/// path may sort for it during this draw): the draw's ms, the sum of its other
/// passes (the sort, or the wait for the sort run ahead) and of those run
/// ahead.
pub(crate) fn frame(
    r: &mut dyn render::RenderPath,
    c: &Camera,
    next: Option<&Camera>,
) -> Result<FrameTimes> {
    r.plan_next(next);
    let draw = r.draw(c)?;
    let passes = r.frame_passes();
    let ahead: Vec<f64> = passes.iter().filter(|p| p.ahead).map(|p| p.ms).collect();
    Ok(FrameTimes {
        draw,
        extra: passes
            .iter()
            .any(|p| !p.ahead)
            .then(|| render::frame_ms_of(&passes)),
        ahead: (!ahead.is_empty()).then(|| ahead.iter().sum()),
        host: false,
    })
}

/// The peer's row: VTK's projected tetrahedra on the same mesh, size and
/// cameras (its own emission–absorption model), or why it could not run.
/// `interleaved`: its frames took their turn among the paths' (else a block of their own).
fn peer_row(
    scene: &Scene,
    prep: &render::Prepared,
    run: Result<peer::PeerRun>,
    interleaved: bool,
) -> BenchRow {
    let tets = prep.mesh.tets.len() - prep.mesh.report.degenerate;
    match run {
        Ok(p) => {
            let stats = PathStats {
                device: crate::gpu::DeviceInfo {
                    name: p.device.clone(),
                    driver: String::new(),
                    api_version: String::new(),
                    validation: false,
                    device_type: String::new(),
                },
                tets: p.cells.max(1),
                bytes_per_tet: f64::NAN,
                buffer_bytes: 0,
                device_local: false,
                memory_flags: String::new(),
                preprocess: Vec::new(),
                notes: Vec::new(),
            };
            let f = Frames {
                draw: p.ms.clone(),
                wall: p.ms,
                ..Default::default()
            };
            let mut x = row(scene, repeat::PEER, MemoryKind::Device, &stats, &f);
            x.model = "volume (VTK PT)".into();
            x.vertex_memory = "–".into();
            x.preprocess_ms = 0.0;
            x.note = Some(format!(
                "VTK vtkProjectedTetrahedraMapper on {} (frames timed on the CPU: its centroid sort and OpenGL draw, to completion; density {}, no multisampling; {} pixels lit; {})",
                p.device,
                scene.density,
                p.lit,
                if interleaved {
                    "its frames in turn with the paths'"
                } else {
                    "its frames in a block of their own"
                }
            ));
            x
        }
        Err(e) => {
            let why = match e {
                Error::Device(m) => m,
                other => other.to_string(),
            };
            let mut x = failed_row(scene, repeat::PEER, MemoryKind::Device, tets, why);
            x.model = "volume (VTK PT)".into();
            x
        }
    }
}

/// The row of a configuration the device cannot run, with the reason.
fn failed_row(scene: &Scene, path: &str, memory: MemoryKind, tets: usize, why: String) -> BenchRow {
    let stats = PathStats {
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
        device_local: false,
        memory_flags: String::new(),
        preprocess: vec![("none", f64::NAN, false)],
        notes: Vec::new(),
    };
    let nan = Frames {
        draw: vec![f64::NAN],
        wall: vec![f64::NAN],
        ..Default::default()
    };
    let mut x = row(scene, path, memory, &stats, &nan);
    x.error = Some(why);
    x
}

/// Runs the benchmark on one device, opened once for every configuration;
/// `progress(done, total, label)` is called per configuration.
pub fn run(spec: &BenchSpec, progress: impl FnMut(usize, usize, &str)) -> Result<BenchReport> {
    run_reporting(spec, progress, |_| {})
}

/// [`run`], and `partial(report)` with the rows measured so far after each
/// group of configurations (a scene's paths and ceiling at one size and
/// memory kind): what a long run has to show if it is stopped.
pub fn run_reporting(
    spec: &BenchSpec,
    mut progress: impl FnMut(usize, usize, &str),
    mut partial: impl FnMut(&BenchReport),
) -> Result<BenchReport> {
    if spec.frames == 0 {
        return Err(Error::usage("--frames must be at least 1"));
    }
    if spec.repeat == 0 {
        return Err(Error::usage("--repeat must be at least 1"));
    }
    // Repetitions are interleaved: each ratio is taken within one.
    let interleave = spec.interleave || spec.repeat > 1;
    let spec = &spec.with_hull_ceiling();
    let session = Session::new(spec.device.clone());
    let total = spec.scenes.len()
        * spec.models.len()
        * spec.sizes.len()
        * spec.memories.len()
        * (spec.paths.len() + spec.ceiling as usize);
    let mut done = 0;
    let mut rows = Vec::new();
    let mut partial_rows = |rows: &[BenchRow]| partial(&report(&session, spec, rows.to_vec()));
    for base in &spec.scenes {
        if interleave {
            run_interleaved(
                &session,
                spec,
                base,
                &mut rows,
                (&mut done, total),
                &mut progress,
                &mut partial_rows,
            )?;
            continue;
        }
        let mut covered_at = Covered::default();
        for &model in &spec.models {
            // One load per scene and model.
            let mut scene0 = base.clone();
            scene0.model = model;
            let prep = render::prepare(&scene0)?;
            let bounds = prep.mesh.bounds();
            let name = scene0.source.describe();
            for &size in &spec.sizes {
                for &memory in &spec.memories {
                    let mut have_ceiling = false;
                    let first = rows.len();
                    for &path in &spec.paths {
                        let scene = configured(&scene0, path, size, memory);
                        progress(
                            done,
                            total,
                            &format!(
                                "{name} {} {} {}×{}",
                                path.name(),
                                model.name(),
                                size.0,
                                size.1
                            ),
                        );
                        let measured = (|| {
                            let mut r = render::build(&session, &scene, &prep)?;
                            let frames = measure(
                                &session,
                                &mut |c, n| frame(r.as_mut(), c, n.filter(|_| spec.sort_ahead)),
                                bounds,
                                spec.schedule(),
                            )?;
                            session.check_validation()?;
                            let x = row(&scene, path.name(), memory, &r.stats(), &frames);
                            Ok::<_, Error>((r, x))
                        })();
                        let mut r = match measured {
                            Ok((r, x)) => {
                                rows.push(x);
                                r
                            }
                            // A device that cannot hold this configuration: say so in its row, go on.
                            Err(e) if e.is_device_limit() => {
                                rows.push(failed_row(
                                    &scene,
                                    path.name(),
                                    memory,
                                    prep.mesh.tets.len(),
                                    e.to_string(),
                                ));
                                done += 1;
                                continue;
                            }
                            Err(e) => return Err(e),
                        };
                        done += 1;
                        if !spec.ceiling || have_ceiling {
                            continue;
                        }
                        progress(
                            done,
                            total,
                            &format!("{name} ceiling {}×{}", size.0, size.1),
                        );
                        let mut ceiling =
                            |c: &Camera, _: Option<&Camera>| ceiling_frame(r.as_mut(), c);
                        if ceiling(&prep.camera, None).is_err() {
                            continue; // a path without a ceiling pass: the next may have one
                        }
                        let frames = measure(&session, &mut ceiling, bounds, spec.schedule())?;
                        rows.push(ceiling_row(&scene, memory, r.as_ref(), &frames));
                        have_ceiling = true;
                        done += 1;
                    }
                    // None of the paths draws the ceiling: CEILING_PATH, built for it alone.
                    if spec.ceiling && !have_ceiling {
                        progress(
                            done,
                            total,
                            &format!("{name} ceiling {}×{}", size.0, size.1),
                        );
                        if let Some((scene, mut r)) =
                            ceiling_renderer(&session, &scene0, &prep, size, memory)?
                        {
                            let mut ceiling =
                                |c: &Camera, _: Option<&Camera>| ceiling_frame(r.as_mut(), c);
                            match measure(&session, &mut ceiling, bounds, spec.schedule())
                                .and_then(|f| session.check_validation().map(|()| f))
                            {
                                Ok(frames) => {
                                    let mut c = ceiling_row(&scene, memory, r.as_ref(), &frames);
                                    c.note = Some(CEILING_ADDED.into());
                                    rows.push(c);
                                }
                                Err(e) if e.is_device_limit() => {}
                                Err(e) => return Err(e),
                            }
                        }
                        done += 1;
                    }
                    // The peer once per scene and size (its own volume model,
                    // whatever --models asks), on the first memory kind.
                    if spec.peer_vtk && model == spec.models[0] && memory == spec.memories[0] {
                        let mut scene = scene0.clone();
                        (scene.width, scene.height) = size;
                        progress(
                            done,
                            total,
                            &format!("{name} peer vtk {}×{}", size.0, size.1),
                        );
                        rows.push(peer_row(
                            &scene,
                            &prep,
                            peer::run_vtk(&scene, &prep, spec.warmup, spec.frames),
                            false,
                        ));
                    }
                    relative_to_ceiling(&mut rows[first..], spec.ceiling);
                    let covered = covered_at.at(spec, &prep, size);
                    for r in &mut rows[first..] {
                        r.covered_px_per_tet = covered;
                    }
                    partial_rows(&rows);
                }
            }
        }
    }
    if !interleave {
        repeat::relate(&mut rows);
    }
    Ok(report(&session, spec, rows))
}

/// The report of `rows`, with the device the session opened.
fn report(session: &Session, spec: &BenchSpec, rows: Vec<BenchRow>) -> BenchReport {
    let info = session.opened().map(|g| g.info.clone());
    BenchReport {
        device: info.as_ref().map(|i| i.name.clone()).unwrap_or_default(),
        driver: info.map(|i| i.driver).unwrap_or_default(),
        host: crate::host::Host::this().clone(),
        breakdown: spec.breakdown.then(|| BREAKDOWN_METHOD.to_string()),
        lp_num_threads: std::env::var("LP_NUM_THREADS").ok(),
        cpus: std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1),
        host_only_memory: session
            .opened()
            .is_some_and(|g| g.caps.host_only_memory_types != 0),
        rows,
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
fn ratio(x: Option<f64>, lo: Option<f64>, hi: Option<f64>, unit: &str) -> String {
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

#[cfg(test)]
mod tests {
    use super::timing_gap;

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
        use super::*;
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
