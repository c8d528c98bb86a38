//! The legacy path, faithful to the GeForce3 (§4, ALGORITHM.md §3): the paper's
//! 12-vertex records as separate vertex arrays in one device-local buffer, the
//! vertex program computing per-vertex ray parameters, the 3D minimum texture
//! and the dependent-lookup chain, one draw call for the whole mesh, unsorted.

use super::common::{blend_for, clear_for, push_bytes, table_texture, Scales, Sphere};
use super::options::{ComponentSelect, GpuOptions};
use super::{glsl, Prepared};
use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::gpu::{
    self, Binding, BindingKind, Cull, Draw, Gpu, MemoryKind, PipelineDesc, ShaderSource, Stage,
    Target, Texture, TextureDesc,
};
use crate::image::Image;
use crate::layout::legacy::{self as layout, EdgeFix, VertexFormat};
use crate::optics::tables;
use crate::optics::Model;
use glam::DMat4;
use std::time::Instant;

/// Everything built once per scene; a frame only changes push constants.
pub struct LegacyRenderer {
    pub gpu: Gpu,
    buffer: gpu::Buffer,
    /// Offset of each vertex array in the one buffer.
    offsets: Vec<u64>,
    _min_texture: Texture,
    _table: Option<Texture>,
    target: Target,
    pipeline: gpu::Pipeline,
    /// The benchmark's pass-through pipeline over the same vertices, made on first use.
    ceiling: Option<gpu::Pipeline>,
    position_binding: gpu::VertexBinding,
    model: Model,
    decode: layout::Decode,
    coords: [f64; 4],
    scales: Scales,
    big_value: f64,
    min_n: u32,
    sphere: Sphere,
    vertex_count: u32,
    pub tets: usize,
    pub bytes_per_tet: usize,
    pub buffer_bytes: u64,
    pub device_local: bool,
    /// The one-time passes.
    pub timings: super::Timings,
    opts: GpuOptions,
}

pub const ORTHO_ONLY: &str = "the legacy path is orthographic only, as on the GeForce3 (§4: t_i is linear across a face only under parallel projection); use --path modern for perspective";

impl LegacyRenderer {
    pub fn new(
        prep: &Prepared,
        model: Model,
        density: f64,
        width: usize,
        height: usize,
        opts: &GpuOptions,
        memory: MemoryKind,
    ) -> Result<LegacyRenderer> {
        if !super::common::unsorted_model(model) {
            return Err(Error::usage(format!("the legacy path renders thickness, emission, absorption and mip (unsorted, §5); '{}' needs the reference path", model.name())));
        }
        let t0 = Instant::now();
        let lay = layout::build(
            &prep.mesh,
            prep.scalar.as_deref(),
            opts.vertex_format,
            opts.edge_fix,
        )?;
        let layout_cpu_ms = t0.elapsed().as_secs_f64() * 1e3;
        let gpu = Gpu::new(opts.device.as_deref())?;
        let parts: Vec<&[u8]> = lay.streams.iter().map(|s| s.data.as_slice()).collect();
        let (buffer, offsets, upload_ms) = gpu.upload_parts(
            &parts,
            gpu::BufferUsage::Vertex,
            memory,
            "legacy vertex arrays",
        )?;
        let bindings: Vec<gpu::VertexBinding> =
            lay.streams.iter().map(|s| s.binding.clone()).collect();
        let (buffer_bytes, vertex_count, bytes_per_tet, tets, decode) = (
            lay.bytes() as u64,
            lay.vertex_count(),
            lay.bytes_per_tet(),
            lay.tets,
            lay.decode,
        );
        drop(lay);

        // The minimum texture, and the table only if the model needs one.
        let t1 = Instant::now();
        let n = opts.min_texture;
        let min_bytes = opts.min_format.encode(&tables::min_texture(n));
        let min_cpu_ms = t1.elapsed().as_secs_f64() * 1e3;
        let (min_texture, min_ms) = gpu.upload_texture(
            TextureDesc {
                extent: [n, n, n],
                format: opts.min_format,
                filter: opts.min_filter,
            },
            &min_bytes,
            "minimum texture",
        )?;
        let table = table_texture(&gpu, model, prep, density, opts)?;
        let sphere = Sphere::of_bounds(prep.mesh.bounds());
        let scales = Scales::new(
            model,
            &prep.tf,
            density,
            &sphere,
            opts.framebuffer.is_unorm(),
            table.scale,
        );

        let target = gpu.create_target(width as u32, height as u32, opts.framebuffer)?;
        let mut defines: Vec<(String, String)> =
            vec![(format!("MODEL_{}", model.name().to_uppercase()), "1".into())];
        if opts.vertex_format == VertexFormat::I16 {
            defines.push(("VERTEX_I16".into(), "1".into()));
        }
        match opts.edge_fix {
            EdgeFix::On => defines.push(("EDGE_FIX_ON".into(), "1".into())),
            EdgeFix::Full => defines.push(("EDGE_FIX_FULL".into(), "1".into())),
            EdgeFix::Off => {}
        }
        if opts.component_select == ComponentSelect::Slt {
            defines.push(("COMPONENT_SELECT_SLT".into(), "1".into()));
        }
        let src = ShaderSource {
            lookup: &glsl::lookup,
        };
        let vert = gpu::shader::compile(&src, "legacy.vert", Stage::Vertex, &defines)?;
        let frag = gpu::shader::compile(&src, "legacy.frag", Stage::Fragment, &defines)?;
        let mut kinds = vec![BindingKind::Texture];
        let mut res = vec![Binding::Texture(&min_texture)];
        if let Some(t) = &table.texture {
            kinds.push(BindingKind::Texture);
            res.push(Binding::Texture(t));
        }
        let desc = PipelineDesc {
            vert: &vert,
            frag: &frag,
            vertex_bindings: &bindings,
            blend: blend_for(model),
            cull: Cull::Back,
            strip: false,
            bindings: &kinds,
            push_constant_bytes: PUSH_BYTES,
        };
        let pipeline = gpu.create_pipeline(&desc, &target, &res)?;
        drop(res);
        Ok(LegacyRenderer {
            device_local: buffer.device_local,
            gpu,
            buffer,
            offsets,
            _min_texture: min_texture,
            _table: table.texture,
            target,
            pipeline,
            ceiling: None,
            position_binding: bindings[0].clone(),
            model,
            decode,
            coords: table.coords,
            scales,
            big_value: opts.big_value,
            min_n: n,
            opts: opts.clone(),
            sphere,
            vertex_count,
            tets,
            bytes_per_tet,
            buffer_bytes,
            timings: super::Timings {
                upload_ms,
                build_ms: min_ms + table.gpu_ms,
                layout_cpu_ms,
                tables_cpu_ms: min_cpu_ms + table.cpu_ms,
            },
        })
    }

    fn push_constants(&self, camera: &Camera) -> Result<Vec<u8>> {
        let f = camera.frame()?;
        let (near, far) = self.sphere.depth_range(&f, 0.0);
        let m = camera.clip_from_world(
            self.target.width as usize,
            self.target.height as usize,
            near,
            far,
        )? * DMat4::from_translation(self.decode.origin);
        let d = -f.w;
        let n = self.min_n as f64;
        let mut v: Vec<f32> = m.to_cols_array().iter().map(|&x| x as f32).collect();
        v.extend([d.x, d.y, d.z, self.big_value].map(|x| x as f32));
        v.extend(self.coords.map(|x| x as f32));
        v.extend(
            [
                self.decode.q_max,
                self.decode.g_max,
                self.decode.s_min,
                self.decode.s_range,
            ]
            .map(|x| x as f32),
        );
        // The combiner's scale (folded into tc3 by the vertex program) and the
        // texel-centre map of the minimum texture, (N − 1)/N and 0.5/N.
        v.extend([self.scales.out_scale(), (n - 1.0) / n, 0.5 / n, 0.0].map(|x| x as f32));
        Ok(push_bytes(&v))
    }

    /// What a report should say about this configuration.
    pub fn notes(&self) -> Vec<String> {
        let o = &self.opts;
        let mut v = vec![format!(
            "legacy: {} records, edge fix {}, B = {}, minimum texture {}³ {} ({:?}), framebuffer {}",
            o.vertex_format.name(),
            o.edge_fix.name(),
            o.big_value,
            o.min_texture,
            o.min_format.name(),
            o.min_filter,
            o.framebuffer.name()
        )];
        v.extend(super::common::table_note(self.model, o));
        v
    }

    /// Draws one frame for `camera` (orthographic only); returns the GPU draw time (ms).
    pub fn draw(&mut self, camera: &Camera) -> Result<f64> {
        if !camera.is_ortho() {
            return Err(Error::usage(ORTHO_ONLY));
        }
        let push = self.push_constants(camera)?;
        let arrays: Vec<(&gpu::Buffer, u64)> =
            self.offsets.iter().map(|&o| (&self.buffer, o)).collect();
        let draw = Draw {
            pipeline: &self.pipeline,
            vertex_buffers: &arrays,
            vertex_count: self.vertex_count,
            first_vertex: 0,
            instances: 1,
            first_instance: 0,
            push: &push,
        };
        self.gpu.draw(&self.target, clear_for(self.model), &[draw])
    }

    /// Draws the same vertices and triangles with a pass-through shader and no
    /// texture fetch: the rasterization ceiling of this device (GPU ms).
    pub fn draw_ceiling(&mut self, camera: &Camera) -> Result<f64> {
        if !camera.is_ortho() {
            return Err(Error::usage(ORTHO_ONLY));
        }
        if self.ceiling.is_none() {
            let src = ShaderSource {
                lookup: &glsl::lookup,
            };
            let vert = gpu::shader::compile(&src, "ceiling.vert", Stage::Vertex, &[])?;
            let frag = gpu::shader::compile(&src, "ceiling.frag", Stage::Fragment, &[])?;
            let bindings = [self.position_binding.clone()];
            let desc = PipelineDesc {
                vert: &vert,
                frag: &frag,
                vertex_bindings: &bindings,
                blend: gpu::Blend::Add,
                cull: Cull::Back,
                strip: false,
                bindings: &[],
                push_constant_bytes: 64,
            };
            self.ceiling = Some(self.gpu.create_pipeline(&desc, &self.target, &[])?);
        }
        let push = self.push_constants(camera)?;
        let arrays = [(&self.buffer, self.offsets[0])];
        let pipeline = self
            .ceiling
            .as_ref()
            .ok_or_else(|| Error::Device("no ceiling pipeline".into()))?;
        let draw = Draw {
            pipeline,
            vertex_buffers: &arrays,
            vertex_count: self.vertex_count,
            first_vertex: 0,
            instances: 1,
            first_instance: 0,
            push: &push[..64],
        };
        self.gpu.draw(&self.target, [0.0; 4], &[draw])
    }

    /// Reads the image back, in GUIDE.md §4 values.
    pub fn read(&mut self) -> Result<(Image, f64)> {
        let (px, ms) = self.gpu.readback(&mut self.target)?;
        let (w, h) = (self.target.width as usize, self.target.height as usize);
        Ok((self.scales.to_values(self.model, px, w, h), ms))
    }
}

const PUSH_BYTES: u32 = 128;
