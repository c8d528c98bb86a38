//! Rendering a resolved scene on one of the registered paths, and the report
//! every path prints (GUIDE.md §7: `render --json`).
//!
//! A path is a [`RenderPath`]: built once from the view-independent data of a
//! scene, then drawn for any camera. [`PATHS`] registers them; adding a path is
//! a new file here plus one line there (docs/architecture.md has the recipe).
//! GPU paths borrow the one [`Gpu`] of a [`Session`].

pub mod common;
pub mod compute;
pub mod glsl;
pub mod gpu_sort;
pub mod legacy;
pub mod modern;
pub mod options;
pub mod reference;
pub mod sort;

/// Every `#[repr(C)]` struct the host writes into a GLSL push-constant or
/// uniform block, with its layout (checked against the compiled shaders by
/// tests/layouts.rs).
pub fn block_layouts() -> Vec<common::BlockLayout> {
    let mut v = modern::layouts();
    v.extend(compute::layouts());
    v.extend(legacy::layouts());
    v.extend(gpu_sort::layouts());
    v.push(common::Lighting::layout());
    v
}

use crate::camera::Camera;
use crate::error::{Error, Limit, Result};
use crate::gpu::{DeviceInfo, Gpu};
use crate::image::Image;
use crate::mesh::TetMesh;
use crate::optics::tf::TransferFunction;
use crate::scene::Scene;
use serde::Serialize;
use std::cell::OnceCell;
use std::collections::BTreeMap;
use std::time::Instant;

/// The paths, by name. Adding a path: a file under `src/render/` with its
/// `PathEntry`, and one line here.
pub static PATHS: [&PathEntry; 4] = [
    &legacy::PATH,
    &modern::PATH,
    &compute::PATH,
    &reference::PATH,
];

/// A registered render path.
pub struct PathEntry {
    /// Its `--path` name.
    pub name: &'static str,
    /// Whether it draws on the GPU (else it never opens a device).
    pub gpu: bool,
    /// Builds the view-independent data of a scene (checking first what the path
    /// cannot do, as clear errors).
    pub build: for<'a> fn(&'a Session, &Scene, &'a Prepared) -> Result<Box<dyn RenderPath + 'a>>,
    /// The user's sentence for a device limit this path's data ran into.
    pub advise: fn(&Limit) -> Option<String>,
}

impl PathEntry {
    /// A GPU path's entry.
    pub const fn gpu(
        name: &'static str,
        build: for<'a> fn(&'a Session, &Scene, &'a Prepared) -> Result<Box<dyn RenderPath + 'a>>,
        advise: fn(&Limit) -> Option<String>,
    ) -> PathEntry {
        PathEntry {
            name,
            gpu: true,
            build,
            advise,
        }
    }
}

impl std::fmt::Debug for PathEntry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "PathEntry({})", self.name)
    }
}

impl PartialEq for PathEntry {
    fn eq(&self, other: &Self) -> bool {
        self.name == other.name
    }
}

/// The registered path of a name.
pub fn path_entry(name: &str) -> Result<&'static PathEntry> {
    PATHS
        .iter()
        .copied()
        .find(|p| p.name == name)
        .ok_or_else(|| {
            let names: Vec<&str> = PATHS.iter().map(|p| p.name).collect();
            Error::usage(format!("unknown path '{name}' ({})", names.join(", ")))
        })
}

/// A path built for one scene: draws frames for any camera.
pub trait RenderPath {
    /// Draws one frame for `camera`; returns the draw pass's time (GPU ms from
    /// timestamps; CPU ms for a CPU path).
    fn draw(&mut self, camera: &Camera) -> Result<f64>;
    /// The last frame in GUIDE.md §4 values, and the read-back time (ms).
    fn read(&mut self) -> Result<(Image, f64)>;
    /// What the path built and what a report should say about it.
    fn stats(&self) -> PathStats;
    /// Draws the same triangles with a pass-through shader: the device's raster
    /// ceiling for this path's geometry, where it has one.
    fn draw_ceiling(&mut self, _camera: &Camera) -> Option<Result<f64>> {
        None
    }
    /// The vertex data the ceiling reads per tet (bytes), where the path has one.
    fn ceiling_bytes_per_tet(&self) -> Option<f64> {
        None
    }
    /// The last frame's passes besides the draw (a visibility sort, an order
    /// upload).
    fn frame_passes(&self) -> Vec<Pass> {
        Vec::new()
    }
    /// The camera of the frame after the next `draw`, where the caller knows
    /// it (a benchmark's turning camera): the path may prepare that frame's
    /// work during the next draw (the CPU sorts the cells ahead, frames in
    /// flight). `None`: nothing ahead.
    fn plan_next(&mut self, _next: Option<&Camera>) {}
    /// Applies `change` (already in `scene`) in place, rebuilding only what
    /// depends on it; returns what was rebuilt, or `None` when the path must be
    /// built anew for it.
    fn retune(
        &mut self,
        _scene: &Scene,
        _prep: &Prepared,
        _change: &Retune,
    ) -> Result<Option<String>> {
        Ok(None)
    }
}

/// A frame's pass besides the draw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pass {
    /// Its report key (`sort`, `order`, `sort_ahead`).
    pub name: &'static str,
    pub ms: f64,
    /// Timed on the GPU (else the CPU).
    pub on_gpu: bool,
    /// Run during the previous frame's draw (the sort ahead): reported, and not
    /// part of this frame's time.
    pub ahead: bool,
}

impl Pass {
    /// A pass of this frame's time.
    pub fn new(name: &'static str, ms: f64, on_gpu: bool) -> Pass {
        Pass {
            name,
            ms,
            on_gpu,
            ahead: false,
        }
    }
}

/// The ms of `passes` that count in their frame's time (not those run ahead).
pub fn frame_ms_of(passes: &[Pass]) -> f64 {
    passes.iter().filter(|p| !p.ahead).map(|p| p.ms).sum()
}

/// A change of a built path's scene that may not need the whole path rebuilt
/// (the viewer's keys).
#[derive(Debug, Clone, PartialEq)]
pub enum Retune {
    Sort(options::Sort),
    MinTexture(u32),
    Isovalues,
}

/// What a built path reports: sizes, where its data lives, its preprocessing.
#[derive(Debug, Clone)]
pub struct PathStats {
    pub device: DeviceInfo,
    /// Tets drawn per frame.
    pub tets: usize,
    pub bytes_per_tet: f64,
    pub buffer_bytes: u64,
    pub device_local: bool,
    /// The buffer's memory-type flags (`DEVICE_LOCAL|HOST_VISIBLE…`), empty for CPU paths.
    pub memory_flags: String,
    /// One-time preprocessing stages: name, ms, and whether timed on the GPU.
    pub preprocess: Vec<(&'static str, f64, bool)>,
    pub notes: Vec<String>,
}

impl PathStats {
    /// All preprocessing (CPU and GPU stages), ms.
    pub fn preprocess_ms(&self) -> f64 {
        self.preprocess.iter().map(|p| p.1).sum()
    }
}

/// The device of a run, opened on first use and borrowed by every GPU path:
/// `render`, `bench`, `sweep` and the viewer open it once per process. This is
/// the one place a Vulkan device is opened.
pub struct Session {
    device: Option<String>,
    /// The viewer's window, which the device must also present to.
    window: Option<crate::gpu::WindowHandles>,
    gpu: OnceCell<Gpu>,
}

impl Session {
    /// A session for the first device whose name contains `device` (else the best).
    pub fn new(device: Option<String>) -> Session {
        Session {
            device,
            window: None,
            gpu: OnceCell::new(),
        }
    }
    /// A session whose device also presents to `window` (the viewer).
    pub fn presenting(device: Option<String>, window: crate::gpu::WindowHandles) -> Session {
        Session {
            device,
            window: Some(window),
            gpu: OnceCell::new(),
        }
    }
    /// The device, opened now if it is not yet.
    pub fn gpu(&self) -> Result<&Gpu> {
        if self.gpu.get().is_none() {
            let g = match self.window {
                Some(w) => Gpu::presenting(self.device.as_deref(), w)?,
                None => Gpu::new(self.device.as_deref())?,
            };
            let _ = self.gpu.set(g);
        }
        self.gpu
            .get()
            .ok_or_else(|| Error::Device("the device did not open".into()))
    }
    /// The device if a path opened it.
    pub fn opened(&self) -> Option<&Gpu> {
        self.gpu.get()
    }
    /// An error if the device's validation layer reported anything.
    pub fn check_validation(&self) -> Result<()> {
        self.opened().map_or(Ok(()), |g| g.check_validation())
    }
    /// Whether a scene's `--device` agrees with this session's.
    pub fn serves(&self, device: &Option<String>) -> Result<()> {
        if device.is_some() && *device != self.device {
            return Err(Error::usage(format!(
                "--device {}: one run uses one device ({})",
                device.as_deref().unwrap_or_default(),
                self.device.as_deref().unwrap_or("the default")
            )));
        }
        Ok(())
    }
}

#[derive(Debug, Clone, Serialize, Default)]
pub struct Report {
    pub device: String,
    pub driver: String,
    /// The machine (under lavapipe, the processor that is the device).
    pub host: crate::host::Host,
    pub path: String,
    pub model: String,
    pub mesh: String,
    pub tets: usize,
    pub size: [usize; 2],
    pub camera: Option<Camera>,
    /// GPU time per pass from timestamp queries (ms): upload, build, draw, readback.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gpu_ms: Option<BTreeMap<String, f64>>,
    /// CPU time per stage (ms), for the reference path.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cpu_ms: Option<BTreeMap<String, f64>>,
    pub tets_per_s: f64,
    pub bytes_per_tet: f64,
    pub buffer_bytes: u64,
    /// Vertex/storage data read per frame / draw time.
    pub mb_per_s: f64,
    pub device_local: bool,
    /// The memory-type flags of the path's buffer.
    #[serde(skip_serializing_if = "String::is_empty")]
    pub memory_flags: String,
    /// Fragment-shader invocations of the frame (pipeline statistics), GPU paths.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fragments: Option<u64>,
    /// Whether the Vulkan validation layer was on (and reported nothing).
    pub validation: bool,
    /// The process's peak resident memory when the frame was read back (bytes;
    /// on lavapipe the device's memory is host memory, so it counts too).
    pub peak_rss_bytes: Option<u64>,
    /// Anything the user should know (a knob that does not apply, a limitation).
    pub notes: Vec<String>,
}

impl Report {
    /// Adds a frame's passes besides the draw (the sort) to the times, and
    /// counts them in the frame's tets/s (all but a sort run ahead).
    pub fn add_passes(&mut self, passes: &[Pass]) {
        for p in passes {
            let into = if p.on_gpu {
                &mut self.gpu_ms
            } else {
                &mut self.cpu_ms
            };
            into.get_or_insert_with(BTreeMap::new)
                .insert(p.name.into(), p.ms);
        }
        let extra = frame_ms_of(passes);
        if extra > 0.0 && self.tets_per_s > 0.0 {
            let frame_s = self.tets as f64 / self.tets_per_s + extra / 1e3;
            self.tets_per_s = self.tets as f64 / frame_s;
        }
    }

    pub fn text(&self) -> String {
        let mut s = format!(
            "{} path, {} model, {} ({} tets), {}×{}\ndevice: {} ({})\nhost: {}\n",
            self.path,
            self.model,
            self.mesh,
            self.tets,
            self.size[0],
            self.size[1],
            self.device,
            self.driver,
            self.host.line()
        );
        if let Some(c) = &self.camera {
            s += &format!("camera: {}\n", c.describe());
        }
        for (label, m) in [("GPU", &self.gpu_ms), ("CPU", &self.cpu_ms)] {
            if let Some(m) = m {
                let parts: Vec<String> = m.iter().map(|(k, v)| format!("{k} {v:.3} ms")).collect();
                s += &format!("{label} time: {}\n", parts.join(", "));
            }
        }
        s += &format!("{:.3} M tets/s", self.tets_per_s / 1e6);
        if self.buffer_bytes > 0 {
            s += &format!(
                ", {:.1} bytes/tet, buffer {:.2} MB ({}), {:.1} MB/s",
                self.bytes_per_tet,
                self.buffer_bytes as f64 / 1e6,
                if self.device_local {
                    "device-local"
                } else {
                    "host-visible"
                },
                self.mb_per_s
            );
        }
        for n in &self.notes {
            s += &format!("\nnote: {n}");
        }
        s
    }
}

pub struct RenderOutput {
    pub image: Image,
    pub report: Report,
}

impl RenderOutput {
    /// Writes the scene's outputs: the PNG people look at (the camera of GUIDE.md
    /// §3 and what made the image in its metadata) and the raw values. Returns a
    /// line per file written.
    pub fn write_outputs(&self, scene: &Scene) -> Result<Vec<String>> {
        let mut wrote = Vec::new();
        if let Some(p) = &scene.out {
            let r = &self.report;
            let camera = r.camera.map(|c| c.describe()).unwrap_or_default();
            let meta = [
                ("cellproj-camera", camera),
                ("cellproj-path", r.path.clone()),
                ("cellproj-model", r.model.clone()),
                ("cellproj-mesh", r.mesh.clone()),
                ("cellproj-device", r.device.clone()),
            ];
            self.image.write_png(p, scene.model, &meta)?;
            wrote.push(format!("wrote image to {}", p.display()));
        }
        if let Some(p) = &scene.raw {
            self.image.write_raw(p)?;
            wrote.push(format!("wrote raw values to {}", p.display()));
        }
        Ok(wrote)
    }
}

/// The mesh, its scalar and TF, and the camera of a scene, loaded and resolved.
pub struct Prepared {
    pub mesh: TetMesh,
    pub scalar: Option<Vec<f64>>,
    pub scalar_range: [f64; 2],
    pub tf: TransferFunction,
    pub camera: Camera,
    pub load_ms: f64,
    /// What the report should say about the data and the TF.
    pub notes: Vec<String>,
}

pub fn prepare(scene: &Scene) -> Result<Prepared> {
    // Checked when the scene is resolved too; the viewer's model key comes here.
    scene.model.require_isovalues(scene.isovalues.len())?;
    let t0 = Instant::now();
    let mesh = scene.source.load()?;
    let load_ms = t0.elapsed().as_secs_f64() * 1e3;
    mesh.check_drawable()?;
    let (scalar, scalar_range, name) = if scene.model.uses_scalar() {
        let f = mesh.scalar_or_default(scene.scalar.as_deref())?;
        (Some(f.values.clone()), f.range(), f.name.clone())
    } else {
        (None, [0.0, 1.0], String::new())
    };
    let (tf, mut notes) = scene.transfer_function(scalar_range);
    // A constant field: its tables span a range about the constant, like its TF.
    let scalar_range = match crate::scene::widened(scalar_range[0], scalar_range[1]) {
        Some((a, b)) if scene.model.uses_scalar() => {
            notes.push(format!(
                "'{name}' is constant ({}) over the mesh",
                scalar_range[0]
            ));
            [a, b]
        }
        _ => scalar_range,
    };
    check_optical_range(scene, &mesh, &tf)?;
    let analytic = scene.knobs.integration == Some(crate::render::options::Integration::Analytic);
    if scene.model.spec().table == crate::optics::TableKind::EmissionAbsorption
        && scene.path.gpu
        && !analytic
        && crate::optics::tables::volume_samples(&tf, scene.knobs.table)
    {
        notes.push(format!(
            "the transfer function's {} points are sampled at the volume table's {} scalars (a map of at most {} points is integrated exactly; --table raises it)",
            tf.points.len(),
            scene.knobs.table,
            scene.knobs.table
        ));
    }
    let camera = scene.camera.resolve(&mesh);
    Ok(Prepared {
        mesh,
        scalar,
        scalar_range,
        tf,
        camera,
        load_ms,
        notes,
    })
}

/// The largest emission or optical depth a ray may gather: beyond it an image
/// value (f32) or an integral would overflow.
pub const MAX_OPTICAL: f64 = 1e30;

/// Refuses a density and TF whose emission or optical depth along a ray through
/// this mesh could overflow (a finite image is promised, not an inf or NaN).
fn check_optical_range(scene: &Scene, mesh: &TetMesh, tf: &TransferFunction) -> Result<()> {
    if !scene.model.spec().uses_density {
        return Ok(());
    }
    let diameter = 2.0 * mesh.bounding_sphere().1;
    let strongest = tf.peak_emission();
    let reach = diameter * scene.density * strongest;
    if !(reach <= MAX_OPTICAL) {
        // The larger of the two factors is named first: a map whose opacity reaches
        // 1e30 is the map's fault, not the default density's.
        let (first, second) = if strongest > scene.density {
            ("the transfer function's opacity", "--density")
        } else {
            ("--density", "the transfer function's opacity")
        };
        return Err(Error::usage(format!(
            "{first}: with --density {} and the transfer function's opacity × colour up to {strongest:e}, a ray through the mesh (diameter {diameter:e}) gathers up to {reach:e}, beyond {MAX_OPTICAL:e}; lower {first} or {second}",
            crate::error::short(scene.density)
        )));
    }
    Ok(())
}

/// Builds a scene's path on `session`'s device, a device limit worded for the user.
pub fn build<'a>(
    session: &'a Session,
    scene: &Scene,
    prep: &'a Prepared,
) -> Result<Box<dyn RenderPath + 'a>> {
    if scene.path.gpu {
        session.serves(&scene.knobs.device)?;
    }
    (scene.path.build)(session, scene, prep).map_err(|e| e.advise(scene.path.advise))
}

/// Renders one frame of a prepared scene on `session` and reports it.
pub fn render_with(session: &Session, scene: &Scene, prep: &Prepared) -> Result<RenderOutput> {
    let mut r = build(session, scene, prep)?;
    let draw_ms = r.draw(&prep.camera)?;
    let fragments = session.opened().and_then(|g| g.last_fragments());
    let (image, readback_ms) = r.read()?;
    session.check_validation()?;
    let stats = r.stats();
    let mut report = report(scene, prep, &stats, draw_ms, readback_ms);
    report.add_passes(&r.frame_passes());
    report.fragments = fragments.filter(|_| scene.path.gpu);
    Ok(RenderOutput { image, report })
}

/// Renders a scene on its path.
pub fn render(scene: &Scene) -> Result<RenderOutput> {
    let prep = prepare(scene)?;
    render_with(&Session::new(scene.knobs.device.clone()), scene, &prep)
}

/// The report of one frame: GPU paths time the draw and read-back on the GPU,
/// CPU paths the render on the CPU.
pub fn report(
    scene: &Scene,
    prep: &Prepared,
    stats: &PathStats,
    draw_ms: f64,
    readback_ms: f64,
) -> Report {
    let mut cpu: BTreeMap<String, f64> = BTreeMap::new();
    let mut gpu: BTreeMap<String, f64> = BTreeMap::new();
    cpu.insert("load".into(), prep.load_ms);
    for &(k, v, on_gpu) in &stats.preprocess {
        let into = if on_gpu { &mut gpu } else { &mut cpu };
        into.insert(k.into(), v);
    }
    if scene.path.gpu {
        gpu.insert("draw".into(), draw_ms);
        gpu.insert("readback".into(), readback_ms);
    } else {
        cpu.insert("render".into(), draw_ms);
    }
    let mut notes = prep.notes.clone();
    notes.extend(stats.notes.iter().cloned());
    if scene.model.spec().isosurfaces {
        let [lo, hi] = prep.scalar_range;
        for iv in scene
            .isovalues
            .iter()
            .filter(|v| v.value < lo || v.value > hi)
        {
            notes.push(format!(
                "isovalue {} lies outside the scalar range [{lo}, {hi}]: it draws nothing",
                iv.value
            ));
        }
    }
    if let Some(sort) = scene.knobs.sort {
        if !sort::needs_order(scene.model) {
            notes.push(format!(
                "--sort {}: the {} model composites in any order, so nothing is sorted",
                sort.name(),
                scene.model.name()
            ));
        } else if !scene.path.gpu {
            notes.push(format!(
                "--sort {}: the reference orders each ray's segments exactly, so it needs no cell sort",
                sort.name()
            ));
        }
    }
    if prep.mesh.report.degenerate > 0 {
        notes.push(format!(
            "{} degenerate tets skipped",
            prep.mesh.report.degenerate
        ));
    }
    let draw_s = (draw_ms / 1e3).max(1e-12);
    Report {
        device: stats.device.name.clone(),
        driver: stats.device.driver.clone(),
        host: crate::host::Host::this().clone(),
        path: scene.path.name.into(),
        model: scene.model.name().into(),
        mesh: scene.source.describe(),
        tets: stats.tets,
        size: [scene.width, scene.height],
        camera: Some(prep.camera),
        gpu_ms: scene.path.gpu.then_some(gpu),
        cpu_ms: Some(cpu),
        tets_per_s: stats.tets as f64 / draw_s,
        bytes_per_tet: stats.bytes_per_tet,
        buffer_bytes: stats.buffer_bytes,
        mb_per_s: stats.buffer_bytes as f64 / 1e6 / draw_s,
        device_local: stats.device_local,
        memory_flags: stats.memory_flags.clone(),
        fragments: None,
        validation: stats.device.validation,
        peak_rss_bytes: crate::mem::peak_rss_bytes(),
        notes,
    }
}
