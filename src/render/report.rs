//! The report every path prints (GUIDE.md §7: `render --json`) and the image
//! it comes with.

use super::path::{frame_ms_of, Pass, PathStats};
use super::prepare::Prepared;
use crate::camera::Camera;
use crate::error::Result;
use crate::image::Image;
use crate::scene::Scene;
use serde::Serialize;
use std::collections::BTreeMap;

/// What K ranks under `mpirun` measured of a frame (GUIDE §7): `render
/// --json` and every `bench` row gain these fields.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RankFigures {
    /// The ranks that drew.
    pub ranks: usize,
    /// Each rank's frame (ms; a row's median), in rank order, 0 for a rank
    /// with no cells.
    pub rank_draw_ms: Vec<f64>,
    /// The composite's time on rank 0 (ms; a row's median).
    pub composite_ms: f64,
    /// The image bytes the collectives move between ranks at the least.
    pub composite_bytes: u64,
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
    /// Bytes of every buffer the path's data took (`buffer_bytes` and the rooms
    /// its passes write, in every chunk's buffer).
    pub device_bytes: u64,
    /// Bytes the mesh takes in host memory (points, cells, neighbours, fields).
    pub mesh_bytes: u64,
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
    /// `--target-error`: the relative RMSE predicted for the chosen configuration.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub predicted_error: Option<f64>,
    /// `--verify`: the relative RMSE measured against the exact image; null with
    /// `--target-error` alone, absent with neither.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub measured_error: Option<Option<f64>>,
    /// `--target-error`: the chosen configuration, knob name (its flag without
    /// dashes, `path` among them) → value.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub chosen: Option<BTreeMap<String, String>>,
    /// Under `mpirun` (`--features mpi`): the ranks' figures, as fields of
    /// the report (GUIDE §7).
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub ranked: Option<RankFigures>,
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
        s += &format!(
            "\nmemory: mesh {:.2} MB on the host",
            self.mesh_bytes as f64 / 1e6
        );
        if self.device_bytes > 0 {
            s += &format!(
                ", {:.2} MB of device buffers",
                self.device_bytes as f64 / 1e6
            );
        }
        if let Some(peak) = self.peak_rss_bytes {
            s += &format!(", peak resident {:.2} MB", peak as f64 / 1e6);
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
    cpu.insert("adjacency".into(), prep.mesh.adjacency_ms);
    for &(k, v, on_gpu) in &stats.preprocess {
        let into = if on_gpu { &mut gpu } else { &mut cpu };
        into.insert(k.into(), v);
    }
    cpu.insert("load_first_touch".into(), prep.first_touch_ms);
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
        if !scene.model.needs_order() {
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
        device_bytes: stats.device_bytes,
        mesh_bytes: prep.mesh.bytes() as u64,
        mb_per_s: stats.buffer_bytes as f64 / 1e6 / draw_s,
        device_local: stats.device_local,
        memory_flags: stats.memory_flags.clone(),
        fragments: None,
        predicted_error: None,
        measured_error: None,
        chosen: None,
        validation: stats.device.validation,
        peak_rss_bytes: crate::mem::peak_rss_bytes(),
        ranked: None,
        notes,
    }
}
