//! The modern path (§8 future work): front faces rasterized from shared mesh
//! vertices (vertex pulling, a strip of 4 triangles per tet), the exit point per
//! fragment from the tet's planes in the same device-local buffer, perspective
//! as well as orthographic, the camera inside the mesh, clip planes, and table
//! or closed-form integration.

use super::common::{blend_for, clear_for, push_bytes, table_texture, Scales, Sphere};
use super::options::GpuOptions;
use super::{glsl, Prepared};
use crate::camera::{Camera, Projection};
use crate::error::{Error, Result};
use crate::gpu::{
    self, Binding, BindingKind, Cull, Draw, Gpu, MemoryKind, PipelineDesc, ShaderSource, Stage,
    Target, Texture,
};
use crate::image::Image;
use crate::layout::modern::{self as layout, STRIP_VERTICES_PER_TET};
use crate::optics::tf::TransferFunction;
use crate::optics::Model;
use glam::DVec3;
use std::collections::HashMap;
use std::time::Instant;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Integration {
    /// The pre-integrated tables of the legacy path.
    Table,
    /// Closed forms per TF piece in the fragment shader (no table; exact up to f32).
    Analytic,
}

impl Integration {
    pub fn parse(s: Option<&str>) -> Result<Integration> {
        match s {
            None | Some("table") => Ok(Integration::Table),
            Some("analytic") => Ok(Integration::Analytic),
            Some(other) => Err(Error::usage(format!(
                "--integration '{other}': expected table or analytic"
            ))),
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Integration::Table => "table",
            Integration::Analytic => "analytic",
        }
    }
}

/// Near-plane depth of perspective views, as a fraction of the bounding radius.
pub const PERSPECTIVE_NEAR: f64 = 1e-4;

pub struct ModernRenderer {
    pub gpu: Gpu,
    buffer: gpu::Buffer,
    /// (offset, size) of the points, tets, planes and linear arrays.
    ranges: Vec<(u64, u64)>,
    table: Option<Texture>,
    target: Target,
    pipelines: HashMap<(bool, bool), gpu::Pipeline>,
    defines: Vec<(String, String)>,
    model: Model,
    density: f64,
    origin: DVec3,
    coords: [f64; 4],
    scales: Scales,
    sphere: Sphere,
    /// For choosing the cells the near plane cuts: drawn tets' vertex indices and points.
    tets_cpu: Vec<[u32; 4]>,
    points_cpu: Vec<DVec3>,
    pub tets: usize,
    pub bytes_per_tet: f64,
    pub buffer_bytes: u64,
    pub device_local: bool,
    /// The one-time passes.
    pub timings: super::Timings,
    /// Cells drawn by the near-plane pass in the last frame.
    pub near_cells: usize,
    opts: GpuOptions,
    integration: Integration,
    clip_count: usize,
}

fn glsl_float(x: f64) -> String {
    let x = x as f32;
    if x.is_finite() {
        format!("{x:e}")
    } else {
        "0.0".into()
    }
}

/// `TF_N`, `TF_S`, `TF_C`: the TF's knots as GLSL array initializers.
fn tf_defines(tf: &TransferFunction) -> Vec<(String, String)> {
    let s: Vec<String> = tf.points.iter().map(|p| glsl_float(p.0)).collect();
    let c: Vec<String> = tf
        .points
        .iter()
        .map(|p| {
            format!(
                "vec4({})",
                p.1.iter()
                    .map(|&x| glsl_float(x))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })
        .collect();
    vec![
        ("TF_N".into(), tf.points.len().to_string()),
        (
            "TF_S".into(),
            format!("float[{}]({})", s.len(), s.join(", ")),
        ),
        (
            "TF_C".into(),
            format!("vec4[{}]({})", c.len(), c.join(", ")),
        ),
    ]
}

impl ModernRenderer {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        prep: &Prepared,
        model: Model,
        density: f64,
        width: usize,
        height: usize,
        opts: &GpuOptions,
        integration: Integration,
        clip: &[[f64; 4]],
        memory: MemoryKind,
    ) -> Result<ModernRenderer> {
        if !super::common::unsorted_model(model) {
            return Err(Error::usage(format!("the modern path renders thickness, emission, absorption and mip (unsorted); '{}' needs the reference path", model.name())));
        }
        if clip.len() > 16 {
            return Err(Error::usage("at most 16 clip planes"));
        }
        let t0 = Instant::now();
        let scalar = if model.uses_scalar() {
            prep.scalar.as_deref()
        } else {
            None
        };
        let lay = layout::build(&prep.mesh, scalar)?;
        let layout_cpu_ms = t0.elapsed().as_secs_f64() * 1e3;
        let gpu = Gpu::new(opts.device.as_deref())?;
        let largest = [
            lay.points.len(),
            lay.tets.len(),
            lay.planes.len(),
            lay.linear.len(),
        ]
        .into_iter()
        .max()
        .unwrap_or(0) as u64;
        if largest > gpu.max_storage_range() {
            return Err(Error::Device(format!(
                "the modern path's largest array ({:.1} MB: 64 bytes of planes per tet) exceeds this device's storage-buffer range of {:.1} MB; at most {} tets here",
                largest as f64 / 1e6,
                gpu.max_storage_range() as f64 / 1e6,
                gpu.max_storage_range() / 64
            )));
        }
        let mut parts: Vec<&[u8]> = vec![&lay.points, &lay.tets, &lay.planes];
        if !lay.linear.is_empty() {
            parts.push(&lay.linear);
        }
        let (buffer, offsets, upload_ms) = gpu.upload_parts(
            &parts,
            gpu::BufferUsage::Storage,
            memory,
            "modern per-tet arrays",
        )?;
        let ranges: Vec<(u64, u64)> = offsets
            .iter()
            .zip(&parts)
            .map(|(&o, p)| (o, p.len() as u64))
            .collect();
        let tets_cpu: Vec<[u32; 4]> = lay
            .drawn
            .iter()
            .map(|&t| prep.mesh.tets[t as usize])
            .collect();
        let points_cpu = prep.mesh.points.clone();
        let (tets, bytes_per_tet, buffer_bytes, origin) = (
            lay.drawn.len(),
            lay.bytes_per_tet(),
            lay.bytes() as u64,
            lay.origin,
        );
        drop(lay);

        let table = if integration == Integration::Table {
            Some(table_texture(&gpu, model, prep, density, opts)?)
        } else {
            None
        };
        let sphere = Sphere::of_bounds(prep.mesh.bounds());
        let table_scale = table.as_ref().map(|t| t.scale).unwrap_or(1.0);
        let scales = Scales::new(
            model,
            &prep.tf,
            density,
            &sphere,
            opts.framebuffer.is_unorm(),
            table_scale,
        );
        let coords = table.as_ref().map(|t| t.coords).unwrap_or([0.0; 4]);
        let target = gpu.create_target(width as u32, height as u32, opts.framebuffer)?;

        let mut defines: Vec<(String, String)> =
            vec![(format!("MODEL_{}", model.name().to_uppercase()), "1".into())];
        if integration == Integration::Analytic {
            defines.push(("INTEGRATION_ANALYTIC".into(), "1".into()));
            defines.extend(tf_defines(&prep.tf));
        }
        // The reference's tie-break for rays lying in a shared face, so both agree.
        let tb = crate::reference::TIE_BREAK;
        defines.push((
            "TIE_BREAK".into(),
            format!(
                "vec3({}, {}, {})",
                glsl_float(tb.x),
                glsl_float(tb.y),
                glsl_float(tb.z)
            ),
        ));
        defines.push(("CLIP_COUNT".into(), clip.len().to_string()));
        if !clip.is_empty() {
            // Relative to the layout origin: A·(x' + o) + D = A·x' + (A·o + D).
            let planes: Vec<String> = clip
                .iter()
                .map(|c| {
                    let a = DVec3::new(c[0], c[1], c[2]);
                    let len = a.length().max(1e-300);
                    let d = a.dot(origin) + c[3];
                    format!(
                        "vec4({}, {}, {}, {})",
                        glsl_float(c[0] / len),
                        glsl_float(c[1] / len),
                        glsl_float(c[2] / len),
                        glsl_float(d / len)
                    )
                })
                .collect();
            defines.push((
                "CLIP_PLANES".into(),
                format!("vec4[{}]({})", planes.len(), planes.join(", ")),
            ));
        }
        let (table_tex, table_gpu_ms, table_cpu_ms) = match table {
            Some(t) => (t.texture, t.gpu_ms, t.cpu_ms),
            None => (None, 0.0, 0.0),
        };
        Ok(ModernRenderer {
            device_local: buffer.device_local,
            gpu,
            buffer,
            ranges,
            table: table_tex,
            target,
            pipelines: HashMap::new(),
            defines,
            model,
            density,
            origin,
            coords,
            scales,
            sphere,
            tets_cpu,
            points_cpu,
            tets,
            bytes_per_tet,
            buffer_bytes,
            timings: super::Timings {
                upload_ms,
                build_ms: table_gpu_ms,
                layout_cpu_ms,
                tables_cpu_ms: table_cpu_ms,
            },
            near_cells: 0,
            opts: opts.clone(),
            integration,
            clip_count: clip.len(),
        })
    }

    /// What a report should say about this configuration and the last frame.
    pub fn notes(&self) -> Vec<String> {
        let mut v = vec![format!(
            "modern: integration {}, {} clip planes, framebuffer {}",
            self.integration.name(),
            self.clip_count,
            self.opts.framebuffer.name()
        )];
        if self.integration == Integration::Table {
            v.extend(super::common::table_note(self.model, &self.opts));
        }
        if self.near_cells > 0 {
            v.push(format!(
                "{} cells cut by the near plane drawn from the ray origin (back faces)",
                self.near_cells
            ));
        }
        v
    }

    /// The pipeline for a projection and pass, compiled on first use.
    fn pipeline(&mut self, perspective: bool, near_pass: bool) -> Result<()> {
        if self.pipelines.contains_key(&(perspective, near_pass)) {
            return Ok(());
        }
        let mut defines = self.defines.clone();
        if perspective {
            defines.push(("PERSPECTIVE".into(), "1".into()));
        }
        let src = ShaderSource {
            lookup: &glsl::lookup,
        };
        let vert = gpu::shader::compile(&src, "modern.vert", Stage::Vertex, &defines)?;
        let frag = gpu::shader::compile(&src, "modern.frag", Stage::Fragment, &defines)?;
        let mut kinds = vec![BindingKind::Storage; self.ranges.len()];
        let mut res: Vec<Binding> = self
            .ranges
            .iter()
            .map(|&(offset, range)| Binding::Storage {
                buffer: &self.buffer,
                offset,
                range,
            })
            .collect();
        if let Some(t) = &self.table {
            kinds.push(BindingKind::Texture);
            res.push(Binding::Texture(t));
        }
        let desc = PipelineDesc {
            vert: &vert,
            frag: &frag,
            vertex_bindings: &[],
            blend: blend_for(self.model),
            cull: if near_pass { Cull::Front } else { Cull::Back },
            strip: true,
            bindings: &kinds,
            push_constant_bytes: PUSH_BYTES,
        };
        let p = self.gpu.create_pipeline(&desc, &self.target, &res)?;
        self.pipelines.insert((perspective, near_pass), p);
        Ok(())
    }

    /// Ranges of drawn tets that straddle the near plane at view depth `near`.
    fn near_ranges(&self, camera: &Camera, near: f64) -> Result<Vec<(u32, u32)>> {
        let f = camera.frame()?;
        let dist = (f.eye - self.sphere.centre).dot(f.w);
        if dist - self.sphere.radius > near {
            return Ok(Vec::new()); // the whole mesh is beyond the near plane
        }
        let depth = |p: DVec3| (f.eye - p).dot(f.w);
        let mut ranges: Vec<(u32, u32)> = Vec::new();
        for (i, t) in self.tets_cpu.iter().enumerate() {
            let z = t.map(|v| depth(self.points_cpu[v as usize]));
            let lo = z.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = z.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            if lo < near && hi >= near {
                match ranges.last_mut() {
                    Some(r) if r.0 + r.1 == i as u32 => r.1 += 1,
                    _ => ranges.push((i as u32, 1)),
                }
            }
        }
        Ok(ranges)
    }

    pub fn draw(&mut self, camera: &Camera) -> Result<f64> {
        let persp = !camera.is_ortho();
        let f = camera.frame()?;
        let near_min = if persp {
            PERSPECTIVE_NEAR * self.sphere.radius
        } else {
            0.0
        };
        let (near, far) = self.sphere.depth_range(&f, near_min);
        let (w, h) = (self.target.width as f64, self.target.height as f64);
        let aspect = w / h;
        let (sx, sy) = match camera.projection {
            Projection::Ortho { height } => (2.0 / (height * aspect), 2.0 / height),
            Projection::Perspective { fov_deg } => {
                let t = (fov_deg.to_radians() * 0.5).tan();
                (1.0 / (t * aspect), 1.0 / t)
            }
        };
        let eye = f.eye - self.origin;
        let mut v: Vec<f32> = Vec::with_capacity(24);
        v.extend([eye.x, eye.y, eye.z, near].map(|x| x as f32));
        v.extend([f.u.x, f.u.y, f.u.z, sx].map(|x| x as f32));
        v.extend([f.v.x, f.v.y, f.v.z, sy].map(|x| x as f32));
        v.extend([f.w.x, f.w.y, f.w.z, far].map(|x| x as f32));
        v.extend(self.coords.map(|x| x as f32));
        v.extend([self.scales.out_scale(), self.density, w, h].map(|x| x as f32));
        let push = push_bytes(&v);
        let near_ranges = self.near_ranges(camera, near)?;
        self.near_cells = near_ranges.iter().map(|r| r.1 as usize).sum();
        self.pipeline(persp, false)?;
        if !near_ranges.is_empty() {
            self.pipeline(persp, true)?;
        }
        // Cells cut by the near plane are drawn only by the near pass (back
        // faces, the segment starting at the ray origin or at its true entry);
        // every other cell by the main pass: each cell is counted exactly once.
        let k = STRIP_VERTICES_PER_TET as u32;
        let main = &self.pipelines[&(persp, false)];
        let mut draws = Vec::with_capacity(2 * near_ranges.len() + 1);
        let mut next = 0u32;
        for &(first, count) in near_ranges
            .iter()
            .chain(std::iter::once(&(self.tets as u32, 0)))
        {
            if first > next {
                draws.push(Draw {
                    pipeline: main,
                    vertex_buffers: &[],
                    vertex_count: (first - next) * k,
                    first_vertex: next * k,
                    instances: 1,
                    first_instance: 0,
                    push: &push,
                });
            }
            next = first + count;
        }
        if let Some(np) = self.pipelines.get(&(persp, true)) {
            for &(first, count) in &near_ranges {
                draws.push(Draw {
                    pipeline: np,
                    vertex_buffers: &[],
                    vertex_count: count * k,
                    first_vertex: first * k,
                    instances: 1,
                    first_instance: 0,
                    push: &push,
                });
            }
        }
        self.gpu.draw(&self.target, clear_for(self.model), &draws)
    }

    pub fn read(&mut self) -> Result<(Image, f64)> {
        let (px, ms) = self.gpu.readback(&mut self.target)?;
        let (w, h) = (self.target.width as usize, self.target.height as usize);
        Ok((self.scales.to_values(self.model, px, w, h), ms))
    }
}

const PUSH_BYTES: u32 = 96;
