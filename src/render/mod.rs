//! Rendering a resolved scene on one of the paths, and the report every path
//! prints (GUIDE.md §7: `render --json`).

pub mod common;
pub mod glsl;
pub mod legacy;
pub mod modern;
pub mod options;

use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::gpu::MemoryKind;
use crate::image::Image;

use crate::mesh::TetMesh;
use crate::optics::tf::TransferFunction;
use crate::reference::{Params, Reference};
use crate::scene::{PathKind, Scene};
use common::GpuRun;
use legacy::LegacyRenderer;
use modern::{Integration, ModernRenderer};
use options::GpuOptions;
use serde::Serialize;
use std::collections::BTreeMap;
use std::time::Instant;

#[derive(Debug, Clone, Serialize, Default)]
pub struct Report {
    pub device: String,
    pub driver: String,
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
    /// Whether the Vulkan validation layer was on (and reported nothing).
    pub validation: bool,
    /// Anything the user should know (a knob that does not apply, a limitation).
    pub notes: Vec<String>,
}

impl Report {
    pub fn text(&self) -> String {
        let mut s = format!(
            "{} path, {} model, {} ({} tets), {}×{}\ndevice: {} ({})\n",
            self.path,
            self.model,
            self.mesh,
            self.tets,
            self.size[0],
            self.size[1],
            self.device,
            self.driver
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

/// The mesh, its scalar and TF, and the camera of a scene, loaded and resolved.
pub struct Prepared {
    pub mesh: TetMesh,
    pub scalar: Option<Vec<f64>>,
    pub scalar_range: [f64; 2],
    pub tf: TransferFunction,
    pub camera: Camera,
    pub load_ms: f64,
}

pub fn prepare(scene: &Scene) -> Result<Prepared> {
    let t0 = Instant::now();
    let mesh = scene.source.load()?;
    let load_ms = t0.elapsed().as_secs_f64() * 1e3;
    let (scalar, scalar_range) = if scene.model.uses_scalar() {
        let f = mesh.scalar_or_default(scene.scalar.as_deref())?;
        (Some(f.values.clone()), f.range())
    } else {
        (None, [0.0, 1.0])
    };
    let tf = scene.transfer_function(scalar_range);
    let camera = scene.camera.resolve(&mesh);
    if scene.model == crate::optics::Model::Iso && scene.isovalues.is_empty() {
        return Err(Error::usage(
            "the iso model needs isovalues (scene file: isovalues = [[value, r, g, b], …])",
        ));
    }
    Ok(Prepared {
        mesh,
        scalar,
        scalar_range,
        tf,
        camera,
        load_ms,
    })
}

pub fn reference_params(scene: &Scene, tf: &TransferFunction) -> Params {
    Params {
        model: scene.model,
        tf: tf.clone(),
        density: scene.density,
        isovalues: scene.isovalues.clone(),
        lights: scene.lights.clone(),
        tolerance: scene.tolerance,
        clip: scene.settings.clip.clone().unwrap_or_default(),
    }
}

/// Renders with the exact CPU reference.
pub fn render_reference(scene: &Scene, prep: &Prepared) -> Result<RenderOutput> {
    let t0 = Instant::now();
    let r = Reference::new(&prep.mesh, prep.scalar.as_deref());
    let build_ms = t0.elapsed().as_secs_f64() * 1e3;
    let t1 = Instant::now();
    let image = r.render(
        &prep.camera,
        scene.width,
        scene.height,
        &reference_params(scene, &prep.tf),
    )?;
    let render_ms = t1.elapsed().as_secs_f64() * 1e3;
    let mut cpu = BTreeMap::new();
    cpu.insert("load".to_string(), prep.load_ms);
    cpu.insert("build".to_string(), build_ms);
    cpu.insert("render".to_string(), render_ms);
    let report = Report {
        device: "CPU".into(),
        driver: format!("reference f64, {} threads", rayon::current_num_threads()),
        path: PathKind::Reference.name().into(),
        model: scene.model.name().into(),
        mesh: scene.source.describe(),
        tets: prep.mesh.tets.len(),
        size: [scene.width, scene.height],
        camera: Some(prep.camera),
        cpu_ms: Some(cpu),
        tets_per_s: prep.mesh.tets.len() as f64 / (render_ms / 1e3),
        ..Default::default()
    };
    Ok(RenderOutput { image, report })
}

fn gpu_cpu_ms(prep: &Prepared, layout_ms: f64, tables_ms: f64) -> BTreeMap<String, f64> {
    [
        ("load", prep.load_ms),
        ("layout", layout_ms),
        ("tables", tables_ms),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect()
}

/// What the legacy path cannot do, as clear errors.
fn check_legacy(scene: &Scene, prep: &Prepared) -> Result<()> {
    if !prep.camera.is_ortho() {
        return Err(Error::usage(legacy::ORTHO_ONLY));
    }
    if scene.settings.clip.as_ref().is_some_and(|c| !c.is_empty()) {
        return Err(Error::usage(
            "clip planes need the modern path (--path modern)",
        ));
    }
    if scene.settings.integration.is_some() {
        return Err(Error::usage(
            "--integration applies to the modern path; the legacy path always uses the tables",
        ));
    }
    Ok(())
}

/// Renders with a GPU path (legacy or modern): build, draw, read back, report.
pub fn render_gpu(scene: &Scene, prep: &Prepared) -> Result<RenderOutput> {
    if scene.path == PathKind::Legacy {
        check_legacy(scene, prep)?;
    }
    let mut r = gpu_renderer(scene, prep, MemoryKind::Device)?;
    let draw_ms = r.draw(&prep.camera)?;
    let (image, readback_ms) = r.read()?;
    r.gpu().check_validation()?;
    let mut notes = r.notes();
    if prep.mesh.report.degenerate > 0 {
        notes.push(format!(
            "{} degenerate tets skipped",
            prep.mesh.report.degenerate
        ));
    }
    let t = r.timings();
    let run = GpuRun {
        path: scene.path.name(),
        device: &r.gpu().info,
        tets: r.tets(),
        bytes_per_tet: r.bytes_per_tet(),
        buffer_bytes: r.buffer_bytes(),
        device_local: r.device_local(),
        upload_ms: t.upload_ms,
        build_ms: t.build_ms,
        draw_ms,
        readback_ms,
        cpu_ms: gpu_cpu_ms(prep, t.layout_cpu_ms, t.tables_cpu_ms),
        notes,
    };
    Ok(RenderOutput {
        image,
        report: run.report(scene, prep.camera),
    })
}

/// Renders a scene on its path.
pub fn render(scene: &Scene) -> Result<RenderOutput> {
    let prep = prepare(scene)?;
    match scene.path {
        PathKind::Reference => render_reference(scene, &prep),
        PathKind::Legacy | PathKind::Modern => render_gpu(scene, &prep),
    }
}

/// GPU times of the one-time passes and CPU times of the preprocessing (ms).
#[derive(Debug, Clone, Copy)]
pub struct Timings {
    pub upload_ms: f64,
    pub build_ms: f64,
    pub layout_cpu_ms: f64,
    pub tables_cpu_ms: f64,
}

/// A GPU renderer of either path, built once and drawn many times (the
/// benchmark turns the camera between frames; the buffer never changes).
pub enum Renderer {
    Legacy(Box<LegacyRenderer>),
    Modern(Box<ModernRenderer>),
}

impl Renderer {
    pub fn draw(&mut self, camera: &Camera) -> Result<f64> {
        match self {
            Renderer::Legacy(r) => r.draw(camera),
            Renderer::Modern(r) => r.draw(camera),
        }
    }
    pub fn read(&mut self) -> Result<(Image, f64)> {
        match self {
            Renderer::Legacy(r) => r.read(),
            Renderer::Modern(r) => r.read(),
        }
    }
    pub fn gpu(&self) -> &crate::gpu::Gpu {
        match self {
            Renderer::Legacy(r) => &r.gpu,
            Renderer::Modern(r) => &r.gpu,
        }
    }
    pub fn tets(&self) -> usize {
        match self {
            Renderer::Legacy(r) => r.tets,
            Renderer::Modern(r) => r.tets,
        }
    }
    pub fn bytes_per_tet(&self) -> f64 {
        match self {
            Renderer::Legacy(r) => r.bytes_per_tet as f64,
            Renderer::Modern(r) => r.bytes_per_tet,
        }
    }
    pub fn buffer_bytes(&self) -> u64 {
        match self {
            Renderer::Legacy(r) => r.buffer_bytes,
            Renderer::Modern(r) => r.buffer_bytes,
        }
    }
    pub fn device_local(&self) -> bool {
        match self {
            Renderer::Legacy(r) => r.device_local,
            Renderer::Modern(r) => r.device_local,
        }
    }
    pub fn notes(&self) -> Vec<String> {
        match self {
            Renderer::Legacy(r) => r.notes(),
            Renderer::Modern(r) => r.notes(),
        }
    }
    /// The one-time passes' times.
    pub fn timings(&self) -> Timings {
        match self {
            Renderer::Legacy(r) => r.timings,
            Renderer::Modern(r) => r.timings,
        }
    }
    /// Preprocessing: CPU layout + table building and the GPU upload/build passes (ms).
    pub fn preprocess_ms(&self) -> f64 {
        let t = self.timings();
        t.layout_cpu_ms + t.tables_cpu_ms + t.upload_ms + t.build_ms
    }
}

/// Builds the GPU renderer of a scene's path (legacy or modern).
pub fn gpu_renderer(scene: &Scene, prep: &Prepared, memory: MemoryKind) -> Result<Renderer> {
    let opts = GpuOptions::from_settings(&scene.settings)?;
    match scene.path {
        PathKind::Legacy => Ok(Renderer::Legacy(Box::new(LegacyRenderer::new(
            prep,
            scene.model,
            scene.density,
            scene.width,
            scene.height,
            &opts,
            memory,
        )?))),
        PathKind::Modern => {
            let integration = Integration::parse(scene.settings.integration.as_deref())?;
            let clip = scene.settings.clip.clone().unwrap_or_default();
            Ok(Renderer::Modern(Box::new(ModernRenderer::new(
                prep,
                scene.model,
                scene.density,
                scene.width,
                scene.height,
                &opts,
                integration,
                &clip,
                memory,
            )?)))
        }
        PathKind::Reference => Err(Error::usage("the reference path is not a GPU path")),
    }
}
