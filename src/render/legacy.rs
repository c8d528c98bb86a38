//! The legacy path, faithful to the GeForce3 (§4, ALGORITHM.md §3): the paper's
//! 12-vertex records in one device-local buffer, the vertex program computing
//! per-vertex ray parameters, the 3D minimum texture and the dependent-lookup
//! chain, one draw call for the whole mesh, without sorting.

use super::options::{ComponentSelect, GpuOptions};
use super::{glsl, Prepared};
use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::gpu::{
    self, Binding, BindingKind, Blend, Draw, Gpu, MemoryKind, PipelineDesc, ShaderSource, Stage,
    Target, Texture, TextureDesc,
};
use crate::image::Image;
use crate::layout::legacy::{self as layout, EdgeFix, VertexFormat};
use crate::optics::tables::{self, Table};
use crate::optics::Model;
use glam::{DMat4, DVec3};
use std::time::Instant;

/// Everything built once per scene; frames only change push constants.
pub struct LegacyRenderer {
    pub gpu: Gpu,
    buffer: gpu::Buffer,
    _min_texture: Texture,
    _table: Option<Texture>,
    target: Target,
    pipeline: gpu::Pipeline,
    /// Offset of each vertex array in the one buffer.
    offsets: Vec<u64>,
    model: Model,
    origin: DVec3,
    decode: layout::Decode,
    coords: [f64; 4],
    out_scale: f64,
    table_scale: f64,
    big_value: f64,
    min_n: u32,
    bounds_centre: DVec3,
    bounds_radius: f64,
    vertex_count: u32,
    pub tets: usize,
    pub bytes_per_tet: usize,
    pub buffer_bytes: u64,
    pub device_local: bool,
    /// GPU times (ms) of the one-time passes.
    pub upload_ms: f64,
    pub build_ms: f64,
    /// CPU time (ms) of the view-independent preprocessing and table building.
    pub layout_cpu_ms: f64,
    pub tables_cpu_ms: f64,
}

pub fn supports(model: Model) -> bool {
    matches!(
        model,
        Model::Thickness | Model::Emission | Model::Absorption | Model::Mip
    )
}

fn blend_for(model: Model) -> Blend {
    match model {
        Model::Thickness => Blend::AddColorMaxAlpha,
        Model::Emission => Blend::Add,
        Model::Absorption => Blend::Multiply,
        _ => Blend::Max,
    }
}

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
        if !supports(model) {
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
        let buffer_bytes = lay.bytes() as u64;
        let vertex_count = lay.vertex_count();
        let bindings: Vec<gpu::VertexBinding> =
            lay.streams.iter().map(|s| s.binding.clone()).collect();
        let bytes_per_tet = lay.bytes_per_tet();
        let tets = lay.tets;
        let decode = lay.decode;
        drop(lay);

        // The minimum texture and the pre-integration table (only what the model needs).
        let t1 = Instant::now();
        let n = opts.min_texture;
        let min_values = tables::min_texture(n);
        let l_max = prep.mesh.max_edge_length();
        let table = Table::build(
            model,
            &prep.tf,
            density,
            prep.scalar_range,
            l_max,
            opts.table,
            opts.table_format.is_unorm(),
        );
        let tables_cpu_ms = t1.elapsed().as_secs_f64() * 1e3;
        let (min_texture, ms_min) = gpu.upload_texture(
            TextureDesc {
                extent: [n, n, n],
                format: opts.min_format,
                filter: opts.min_filter,
            },
            &opts.min_format.encode(&min_values),
            "minimum texture",
        )?;
        let mut build_ms = ms_min;
        let table_tex = match &table {
            Some(t) => {
                let (tex, ms) = gpu.upload_texture(
                    TextureDesc {
                        extent: t.extent,
                        format: opts.table_format,
                        filter: gpu::Filter::Linear,
                    },
                    &opts.table_format.encode(&t.values),
                    "pre-integration table",
                )?;
                build_ms += ms;
                Some(tex)
            }
            None => None,
        };
        let b = prep.mesh.bounds();
        let lo = DVec3::new(b[0], b[1], b[2]);
        let hi = DVec3::new(b[3], b[4], b[5]);
        let bounds_centre = (lo + hi) * 0.5;
        let bounds_radius = ((hi - lo).length() * 0.5).max(1e-300);
        // Unit-range framebuffers clamp to [0, 1]: scale by a bound on the pixel value.
        let out_bound = match model {
            Model::Thickness => 2.0 * bounds_radius,
            Model::Emission => {
                2.0 * bounds_radius
                    * density
                    * prep
                        .tf
                        .points
                        .iter()
                        .map(|p| (p.1[3] * p.1[0].max(p.1[1]).max(p.1[2])).max(p.1[3]))
                        .fold(0.0, f64::max)
            }
            _ => 1.0,
        };
        let fb_scale = if opts.framebuffer.is_unorm() && out_bound > 0.0 {
            1.0 / out_bound
        } else {
            1.0
        };
        let table_scale = table.as_ref().map(|t| t.scale).unwrap_or(1.0);
        let (s_map, l_map) = match &table {
            Some(t) => (t.s_coord(), t.l_coord()),
            None => (
                tables::coord_map(0.0, 1.0, 2),
                tables::coord_map(0.0, 1.0, 2),
            ),
        };
        let coords = [s_map.a, s_map.b, l_map.a, l_map.b];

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
        if let Some(t) = &table_tex {
            kinds.push(BindingKind::Texture);
            res.push(Binding::Texture(t));
        }
        let pipeline = gpu.create_pipeline(
            &PipelineDesc {
                vert: &vert,
                frag: &frag,
                vertex_bindings: &bindings,
                blend: blend_for(model),
                cull: gpu::pipeline::Cull::Back,
                bindings: &kinds,
                push_constant_bytes: PUSH_BYTES as u32,
            },
            &target,
            &res,
        )?;
        drop(res);
        Ok(LegacyRenderer {
            device_local: buffer.device_local,
            gpu,
            buffer,
            _min_texture: min_texture,
            _table: table_tex,
            target,
            pipeline,
            model,
            origin: decode.origin,
            decode,
            offsets,
            coords,
            out_scale: fb_scale / table_scale,
            table_scale,
            big_value: opts.big_value,
            min_n: n,
            bounds_centre,
            bounds_radius,
            vertex_count,
            tets,
            bytes_per_tet,
            buffer_bytes,
            upload_ms,
            build_ms,
            layout_cpu_ms,
            tables_cpu_ms,
        })
    }

    fn push_constants(&self, camera: &Camera) -> Result<Vec<u8>> {
        let f = camera.frame()?;
        // Depth range: the bounding sphere along the view, never behind the eye plane.
        let dist = (f.eye - self.bounds_centre).dot(f.w);
        let near = (dist - 1.01 * self.bounds_radius).max(0.0);
        let far = (dist + 1.01 * self.bounds_radius).max(near + 1e-9 * self.bounds_radius);
        let m = camera.clip_from_world(
            self.target.width as usize,
            self.target.height as usize,
            near,
            far,
        )? * DMat4::from_translation(self.origin);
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
        // The combiner's scale is folded into tc3 by the vertex program; the
        // texel-centre map of the minimum texture: (N − 1)/N and 0.5/N.
        v.extend([self.out_scale, (n - 1.0) / n, 0.5 / n, 0.0].map(|x| x as f32));
        Ok(v.iter().flat_map(|x| x.to_le_bytes()).collect())
    }

    /// Draws one frame for `camera` (orthographic only); returns the GPU draw time (ms).
    pub fn draw(&mut self, camera: &Camera) -> Result<f64> {
        if !camera.is_ortho() {
            return Err(Error::usage("the legacy path is orthographic only, as on the GeForce3 (§4: t_i is linear across a face only under parallel projection); use --path modern for perspective"));
        }
        let push = self.push_constants(camera)?;
        let clear = self.model.background().map(|x| x as f32);
        let clear = if self.model == Model::Absorption {
            [1.0; 4]
        } else {
            clear
        };
        let arrays: Vec<(&gpu::Buffer, u64)> =
            self.offsets.iter().map(|&o| (&self.buffer, o)).collect();
        self.gpu.draw(
            &self.target,
            clear,
            &[Draw {
                pipeline: &self.pipeline,
                vertex_buffers: &arrays,
                vertex_count: self.vertex_count,
                first_vertex: 0,
                push: &push,
            }],
        )
    }

    /// Reads the image back and undoes the storage scales (GUIDE.md §4 values).
    pub fn read(&mut self) -> Result<(Image, f64)> {
        let (px, ms) = self.gpu.readback(&mut self.target)?;
        let inv = (self.table_scale / self.out_scale) as f32; // = 1 / fb_scale
        let data = px
            .into_iter()
            .map(|p| match self.model {
                Model::Thickness => [p[0] * inv, p[1] * inv, p[2] * inv, p[3]],
                Model::Emission => p.map(|x| x * inv),
                Model::Absorption => [p[0], p[1], p[2], 1.0 - p[3]],
                _ => p.map(|x| x / self.table_scale as f32),
            })
            .collect();
        Ok((
            Image {
                width: self.target.width as usize,
                height: self.target.height as usize,
                data,
            },
            ms,
        ))
    }
}

const PUSH_BYTES: usize = 128;
