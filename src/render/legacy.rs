//! The legacy path, faithful to the GeForce3 (§4, ALGORITHM.md §3): the paper's
//! 12-vertex records (two vertex arrays, positions and the ray parameters
//! interleaved; one array in a visibility order) in one device-local buffer, the
//! vertex program computing per-vertex ray parameters, the 3D minimum texture
//! and the dependent-lookup chain, one draw call for the whole mesh — unsorted,
//! or for `volume` indexed through the frame's visibility order (§5), whose
//! indices live in the same buffer.

use super::common::{
    check_model, clear_for, color_target, pass_desc, read_values, table_texture, target_display,
    Bindings, GpuStats, Lighting, Scales, Sphere,
};
use super::gpu_sort;
use super::legacy_chunks::{self, Run};
use super::ordering::{FrameOrder, Ordering};
use super::{glsl, PathEntry, PathStats, Prepared, RenderPath, Retune, Session};
use crate::camera::{Camera, View};
use crate::error::{Error, Limit, Result};
use crate::gpu::{self, Binding, Draw, Gpu, PipelineDesc, Target, Texture, TextureDesc};
use crate::image::Image;
use crate::knobs::{ComponentSelect, Knobs, Probe};
use crate::layout::legacy::{self as layout, EdgeFix, VertexFormat};
use crate::optics::tables;
use crate::optics::{Cue, Model};
use crate::scene::Scene;
use bytemuck::{Pod, Zeroable};
use glam::DMat4;
use rayon::prelude::*;
use std::time::Instant;

pub static PATH: PathEntry = PathEntry {
    kind: &crate::paths::LEGACY,
    build,
    advise,
};

/// The records' size is what a large mesh runs into.
fn advise(l: &Limit) -> Option<String> {
    (l.limit == "maxMemoryAllocationSize")
        .then(|| "the legacy records take 720 bytes per tet (456 with --vertex-format i16, 480 for sorted volume); use i16 records or a smaller mesh".to_string())
        .or_else(|| super::common::advise(l))
}

/// A frame's order as staged: the staging buffer's index, the bytes, the runs.
type StagedOrder = (usize, usize, Vec<Run>);

/// The one buffer's name (in allocation errors and debuggers).
const NAME: &str = "legacy vertex arrays";

pub const ORTHO_ONLY: &str = "the legacy path is orthographic only, as on the GeForce3 (§4: t_i is linear across a face only under parallel projection); use --path modern for perspective";

/// What the legacy path cannot do, as clear errors, before anything is built.
fn check(scene: &Scene, prep: &Prepared) -> Result<()> {
    check_model("legacy", scene.model)?;
    if !prep.camera.is_ortho() {
        return Err(Error::usage(ORTHO_ONLY));
    }
    if !scene.knobs.clip.is_empty() {
        return Err(Error::usage(
            "clip planes need the modern path (--path modern)",
        ));
    }
    if scene.knobs.integration.is_some() {
        return Err(Error::usage(
            "--integration applies to the modern path; the legacy path always uses the tables",
        ));
    }
    Ok(())
}

/// The fog constants of depth cueing (std140), mirrored by `Fog` in
/// glsl/legacy_push.glsl: x the depth cue C, y z0 with a vertex's depth
/// `z = x·d + z0`. A uniform in the one buffer, written per frame (the push
/// constants' 128 bytes are taken).
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Fog {
    cz: glam::Vec4,
}

/// The minimum texture of the knobs (§3.2), uploaded: the texture, its GPU
/// upload ms and its CPU build ms.
fn min_texture(gpu: &Gpu, opts: &Knobs) -> Result<(Texture, f64, f64)> {
    let t = Instant::now();
    let n = opts.min_texture;
    let bytes = opts.min_format.encode(&tables::min_texture(n));
    let cpu_ms = t.elapsed().as_secs_f64() * 1e3;
    let (tex, ms) = gpu.upload_texture(
        TextureDesc {
            extent: [n, n, n],
            format: opts.min_format,
            filter: opts.min_filter,
        },
        &bytes,
        "minimum texture",
    )?;
    Ok((tex, ms, cpu_ms))
}

fn build<'a>(
    session: &'a Session,
    scene: &Scene,
    prep: &'a Prepared,
) -> Result<Box<dyn RenderPath + 'a>> {
    check(scene, prep)?;
    Ok(Box::new(LegacyRenderer::new(session.gpu()?, scene, prep)?))
}

/// Push constants, mirrored by `Push` in glsl/legacy_push.glsl (128 bytes, the
/// Vulkan minimum): `clip_from_world` maps the world (relative to the layout
/// origin) to clip space, column-major; `view_dir_big` is the unit ray
/// direction d and the large value B (units of q); `coords` map a scalar and a
/// length to table coordinates (a, b each); `decode` holds the i16 records'
/// q_max, g_max, s_min, s_range; `misc` the output scale and the
/// minimum-texture texel-centre map (N−1)/N, 0.5/N.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Push {
    clip_from_world: glam::Mat4,
    view_dir_big: glam::Vec4,
    coords: glam::Vec4,
    decode: glam::Vec4,
    misc: glam::Vec4,
}

/// The host's layouts of glsl/legacy_push.glsl's `Push` and `Fog`.
pub(super) fn layouts() -> Vec<super::common::BlockLayout> {
    use super::common::BlockLayout;
    use std::mem::offset_of;
    const SHADERS: &[&str] = &["legacy.vert", "legacy.frag"];
    vec![
        BlockLayout::new(
            SHADERS,
            "Push",
            [
                offset_of!(Push, clip_from_world),
                offset_of!(Push, view_dir_big),
                offset_of!(Push, coords),
                offset_of!(Push, decode),
                offset_of!(Push, misc),
            ],
        ),
        BlockLayout::new(SHADERS, "Fog", [offset_of!(Fog, cz)]),
    ]
}

/// Everything built once per scene; a frame only changes push constants.
pub struct LegacyRenderer<'g> {
    gpu: &'g Gpu,
    /// The records: one buffer where they fit one allocation, else in chunks.
    records: legacy_chunks::Records,
    min_texture: Texture,
    table: Option<Texture>,
    target: Target,
    /// The pass's pipeline (made after the textures it binds).
    pipeline: Option<gpu::Pipeline>,
    /// The benchmark's pass-through pipeline over the same vertices, made on first use.
    ceiling: Option<gpu::Pipeline>,
    /// The vertex arrays (`layout::Arrays`): the positions, then the ray
    /// parameters interleaved; or one array of both (sorted on the CPU).
    vertex_bindings: Vec<gpu::VertexBinding>,
    /// The shader variant.
    defines: Vec<(String, String)>,
    /// Offset of the lights (isosurfaces) in the buffer.
    lights_at: Option<u64>,
    model: Model,
    decode: layout::Decode,
    coords: [f64; 4],
    scales: Scales,
    sphere: Sphere,
    stats: GpuStats,
    knobs: Knobs,
    /// The visibility order of `volume` and the offset of its indices in the buffer.
    ordering: Option<(Ordering, u64)>,
    depth_cue: f64,
    /// Offset of the fog constants in the buffer (depth cueing).
    fog_at: Option<u64>,
    /// The frames' order, staged per frame in flight.
    staging: gpu::FrameStaging,
    in_flight: super::in_flight::InFlight,
}

/// The chain's variant: the model, the record format, the edge fix, the
/// component select, a probe, the depth cue's fog block at `fog_binding`.
fn variant_defines(scene: &Scene, fog_binding: usize) -> Result<Vec<(String, String)>> {
    let opts = &scene.knobs;
    let mut defines = vec![glsl::model_define(scene.model)];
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
    defines.extend(Probe::define_for(opts.probe, "legacy", scene.model, opts)?);
    if scene.depth_cue > 0.0 {
        defines.push(("DEPTH_CUE".into(), "1".into()));
        defines.push(("FOG_BINDING".into(), fog_binding.to_string()));
    }
    Ok(defines)
}

/// The centroid sort on the device: its keys from the records' positions (in
/// `on`, which need not be the main buffer), its pairs and the frame's 12
/// indices a tet in the main buffer `main` (offset, length each).
fn device_sort(
    gpu: &Gpu,
    (on, offset, range): (&gpu::Buffer, u64, u64),
    main: &gpu::Buffer,
    (pairs, order): ((u64, u64), (u64, u64)),
    tets: usize,
) -> Result<gpu_sort::GpuSort> {
    let positions = gpu::Binding::Storage {
        buffer: on,
        offset,
        range,
    };
    gpu_sort::GpuSort::new(
        gpu,
        gpu_sort::KeySource::LegacyPositions(positions),
        main,
        pairs,
        order,
        tets,
        layout::VERTICES_PER_TET as u32,
    )
}

/// The records of a scene and the tets a chunk of them. A visibility order
/// written by the CPU reads the records cell by cell: one array. The device
/// sort reads the positions alone, as one storage binding: two arrays. Past
/// one allocation the records are drawn in chunks, and in a visibility order
/// run by run: sorted on the CPU, one array.
fn records_layout<'p>(
    gpu: &Gpu,
    scene: &Scene,
    prep: &'p Prepared,
    ordering: &mut Option<Ordering>,
) -> Result<(layout::LegacyLayout<'p>, u32)> {
    let _step = crate::progress::step("building the legacy records");
    let opts = &scene.knobs;
    let (format, fix) = (opts.vertex_format, opts.edge_fix);
    let build = |ordering: &Option<Ordering>| {
        let cpu_sorted = ordering.as_ref().is_some_and(|o| !o.on_gpu);
        let split = [layout::Arrays::Two, layout::Arrays::One][cpu_sorted as usize];
        layout::build(&prep.mesh, prep.scalar.as_deref(), format, fix, split)
    };
    let lay = build(ordering)?;
    let max = gpu.caps.max_allocation;
    let chunk = legacy_chunks::chunk_tets(&lay, max);
    match ordering.as_mut().filter(|o| o.on_gpu) {
        Some(o) if (chunk as usize) < lay.tets => {
            o.sort_on_cpu(opts.sort_device, lay.tets.div_ceil(chunk as usize) as u32)?;
            let lay = build(ordering)?;
            let chunk = legacy_chunks::chunk_tets(&lay, max);
            Ok((lay, chunk))
        }
        _ => Ok((lay, chunk)),
    }
}

impl<'g> LegacyRenderer<'g> {
    pub fn new(gpu: &'g Gpu, scene: &Scene, prep: &Prepared) -> Result<LegacyRenderer<'g>> {
        let (model, opts) = (scene.model, &scene.knobs);
        let mut ordering = Ordering::of_scene(scene, &prep.mesh, &gpu.info.device_type)?;
        let t0 = Instant::now();
        let (lay, chunk) = records_layout(gpu, scene, prep, &mut ordering)?;
        let layout_cpu_ms = t0.elapsed().as_secs_f64() * 1e3;
        // The shared parts, in the first buffer: the lights (isosurfaces, a
        // uniform block), room for the frame's 12 indices per tet (sorted
        // volume), the device sort's pairs, the fog constants (depth cueing).
        let mut parts: Vec<gpu::Part> = Vec::new();
        let lighting = model.spec().isosurfaces.then(|| Lighting::of(scene));
        let lighting = lighting.transpose()?;
        if let Some(l) = &lighting {
            parts.push(gpu::Part::Data(bytemuck::bytes_of(l)));
        }
        let indices = ordering
            .as_ref()
            .map_or(0, |_| lay.vertex_count() as usize * 4);
        let on_gpu = ordering.as_ref().is_some_and(|o| o.on_gpu);
        let scratch = on_gpu as u64 * gpu_sort::scratch_bytes(lay.tets);
        for room in [indices as u64, scratch] {
            if room > 0 {
                parts.push(gpu::Part::Room(room));
            }
        }
        let fog = Fog::zeroed();
        if scene.depth_cue > 0.0 {
            parts.push(gpu::Part::Data(bytemuck::bytes_of(&fog)));
        }
        let records = legacy_chunks::upload(gpu, &lay, &parts, chunk, (opts.memory, NAME))?;
        let bindings: Vec<gpu::VertexBinding> =
            lay.streams.iter().map(|s| s.binding.clone()).collect();
        let mut shared = records.shared.iter().map(|p| p.offset);
        let lights_at = lighting.is_some().then(|| shared.next()).flatten();
        let index_at = ordering.is_some().then(|| shared.next()).flatten();
        let pairs_at = (scratch > 0).then(|| shared.next()).flatten();
        let fog_at = (scene.depth_cue > 0.0).then(|| shared.next()).flatten();
        let mut ordering = ordering.zip(index_at);
        if let Some((o, index_offset)) = ordering.as_mut().filter(|(o, _)| o.on_gpu) {
            let p = records.chunks[0].1[0];
            let positions = (&records.buffers[p.buffer], p.offset, p.len);
            let pairs = (pairs_at.unwrap_or(0), scratch);
            let order = (*index_offset, indices as u64);
            let main = records.main();
            o.device_sort = Some(device_sort(gpu, positions, main, (pairs, order), lay.tets)?);
        }
        let (buffer_bytes, bytes_per_tet, tets, decode) = (
            lay.bytes() as u64,
            lay.bytes_per_tet(),
            lay.tets,
            lay.decode,
        );
        drop(lay);
        let upload_ms = records.upload_ms;
        let layout_cpu_ms = layout_cpu_ms + records.fill_cpu_ms;
        let first_touch_cpu_ms = records.first_touch_ms;

        // The minimum texture, and the table only if the model needs one.
        let (min_texture, min_ms, min_cpu_ms) = min_texture(gpu, opts)?;
        let table = table_texture(gpu, scene, prep)?;
        let sphere = Sphere::of_bounds(prep.mesh.bounds());
        let scales = Scales::new(scene, &prep.tf, &sphere, table.scale);

        let target = color_target(gpu, scene)?;
        // The fog block follows the textures and lights.
        let fog_binding = 1 + table.texture.is_some() as usize + lights_at.is_some() as usize;
        let defines = variant_defines(scene, fog_binding)?;
        let mut r = LegacyRenderer {
            gpu,
            records,
            min_texture,
            table: table.texture,
            target,
            pipeline: None,
            ceiling: None,
            vertex_bindings: bindings,
            defines,
            lights_at,
            model,
            decode,
            coords: table.coords,
            scales,
            knobs: opts.clone(),
            sphere,
            ordering,
            depth_cue: scene.depth_cue,
            fog_at,
            staging: gpu::FrameStaging::default(),
            in_flight: Default::default(),
            stats: GpuStats {
                tets,
                bytes_per_tet: bytes_per_tet as f64,
                buffer_bytes,
                upload_ms,
                build_ms: min_ms + table.gpu_ms,
                layout_cpu_ms,
                tables_cpu_ms: min_cpu_ms + table.cpu_ms,
                first_touch_cpu_ms,
            },
        };
        r.pipeline = Some(r.make_pipeline()?);
        Ok(r)
    }

    /// The pass's pipeline over the current textures and uniforms.
    fn make_pipeline(&self) -> Result<gpu::Pipeline> {
        let (vert, frag) = glsl::compile_pair("legacy", &self.defines)?;
        let mut b = Bindings::default();
        b.push(Binding::Texture(&self.min_texture));
        b.table(self.table.as_ref());
        for (at, range) in [
            (self.lights_at, std::mem::size_of::<Lighting>()),
            (self.fog_at, std::mem::size_of::<Fog>()),
        ] {
            if let Some(offset) = at {
                b.push(Binding::Uniform {
                    buffer: self.records.main(),
                    offset,
                    range: range as u64,
                });
            }
        }
        let desc = PipelineDesc {
            vertex_bindings: &self.vertex_bindings,
            ..pass_desc(
                &vert,
                &frag,
                self.model,
                &b.kinds,
                std::mem::size_of::<Push>(),
            )
        };
        self.gpu.create_pipeline(&desc, &self.target, &b.resources)
    }

    fn pipeline(&self) -> Result<&gpu::Pipeline> {
        self.pipeline
            .as_ref()
            .ok_or_else(|| Error::Device("no legacy pipeline".into()))
    }

    /// The camera's view of the target (orthographic only: the legacy path's
    /// ray direction is one per frame).
    fn view_of(&self, camera: &Camera) -> Result<View> {
        if !camera.is_ortho() {
            return Err(Error::usage(ORTHO_ONLY));
        }
        camera.view(self.target.width as usize, self.target.height as usize)
    }

    fn push_constants(&self, view: &View) -> Push {
        let f = view.frame;
        let (near, far) = self.sphere.depth_range(&f, 0.0);
        let m = view.clip_from_world(near, far) * DMat4::from_translation(self.decode.origin);
        let d = -f.w;
        let n = self.knobs.min_texture as f64;
        let f32x4 = |v: [f64; 4]| glam::Vec4::from_array(v.map(|x| x as f32));
        Push {
            clip_from_world: m.as_mat4(),
            view_dir_big: f32x4([d.x, d.y, d.z, self.knobs.big_value]),
            coords: f32x4(self.coords),
            decode: f32x4([
                self.decode.q_max,
                self.decode.g_max,
                self.decode.s_min,
                self.decode.s_range,
            ]),
            // The combiner's scale (folded into tc3 by the vertex program) and the
            // texel-centre map of the minimum texture, (N − 1)/N and 0.5/N.
            misc: f32x4([self.scales.out_scale(), (n - 1.0) / n, 0.5 / n, 0.0]),
        }
    }

    /// What a report should say about this configuration.
    fn notes(&self) -> Vec<String> {
        let o = &self.knobs;
        let mut v = vec![format!(
            "legacy: {} records, edge fix {}, B = {}, minimum texture {}³ {} ({}), framebuffer {}",
            o.vertex_format.name(),
            o.edge_fix.name(),
            o.big_value,
            o.min_texture,
            o.min_format.name(),
            o.min_filter.name(),
            o.framebuffer.name()
        )];
        v.extend(super::common::table_note(self.model, o));
        let max = self.gpu.caps.max_allocation;
        v.extend(self.records.note(max, self.ordering.is_some()));
        if let Some((ord, _)) = &self.ordering {
            if self.vertex_bindings.len() == 1 {
                v.push("the records as one vertex array: a vertex instance's position and ray parameters together, read cell by cell in the visibility order".into());
            }
            v.extend(ord.notes());
        }
        if self.depth_cue > 0.0 {
            v.push(format!(
                "depth cue {}: the fixed-function fog per fragment, exp(−C·z) at the entry face{}",
                self.depth_cue,
                if self.model.spec().cue == Cue::InTable {
                    " (the table holds exp(−C·x) along the segment: exact)"
                } else {
                    " (an approximation: docs/results.md measures it)"
                }
            ));
        }
        v
    }

    /// Depth cueing: the frame's fog constants, written by its own submission.
    fn fog_upload(&self, view: &View) -> Option<gpu::Upload<'_>> {
        let offset = self.fog_at?;
        let d = -view.frame.w;
        let z0 = (self.decode.origin - view.frame.eye).dot(d);
        let fog = Fog {
            cz: glam::Vec4::new(self.depth_cue as f32, z0 as f32, 0.0, 0.0),
        };
        Some(gpu::Upload::Inline {
            dst: self.records.main(),
            offset,
            bytes: bytemuck::bytes_of(&fog).to_vec(),
        })
    }

    /// Sorts the cells for `camera` (its `view`) and stages their 12 vertex
    /// indices each, back to front: the frame's index buffer, copied by its own
    /// submission. The staging buffer's index, the bytes and the order's runs
    /// by chunk (`legacy_chunks::runs`), where the CPU sorted.
    fn stage_order(&mut self, camera: &Camera, view: &View) -> Result<Option<StagedOrder>> {
        let (Some((ord, _)), staging) = (&mut self.ordering, &mut self.staging) else {
            return Ok(None);
        };
        if ord.run_on_device(self.gpu, view, self.decode.origin, Ok(()))? {
            return Ok(None);
        }
        let order = ord.order(camera, view);
        let t0 = Instant::now();
        let per = layout::VERTICES_PER_TET;
        let len = order.len() * per * 4;
        // The 12 vertex indices of each cell (in parallel).
        let i = staging.stage(self.gpu, len, |bytes| {
            bytes
                .par_chunks_mut(per * 4)
                .zip(order.par_iter())
                .for_each(|(cell, &slot)| {
                    for (k, word) in cell.chunks_exact_mut(4).enumerate() {
                        word.copy_from_slice(&(slot * per as u32 + k as u32).to_le_bytes());
                    }
                })
        })?;
        let runs = legacy_chunks::runs(&order, self.records.chunk_tets);
        ord.wrote(t0, order);
        Ok(Some((i, len, runs)))
    }

    /// The draws of every vertex of the mesh from `arrays` (each chunk's), in
    /// mesh order or through the frame's order when `ordered` and the model
    /// has one (`Records::calls`).
    fn submit_all(
        &self,
        uploads: &[gpu::Upload],
        pipeline: &gpu::Pipeline,
        arrays: &[Vec<(&gpu::Buffer, u64)>],
        clear: [f32; 4],
        (push, ordered, runs): (&[u8], bool, Option<&[Run]>),
    ) -> Result<gpu::Ticket> {
        let order = match &self.ordering {
            Some((_, offset)) if ordered => Some((*offset, runs)),
            _ => None,
        };
        let draws: Vec<Draw> = (self.records.calls(order).into_iter())
            .map(|(c, call)| Draw {
                pipeline,
                set: None,
                vertex_buffers: &arrays[c],
                call,
                push,
            })
            .collect();
        self.gpu
            .submit_draw(uploads, &[], &self.target, clear, &draws)
    }
}

impl RenderPath for LegacyRenderer<'_> {
    /// Submits one frame for `camera` (orthographic only): its order and fog
    /// uploads, then its one draw.
    fn submit(&mut self, camera: &Camera) -> Result<()> {
        let view = self.view_of(camera)?;
        let push = self.push_constants(&view);
        let staged = self.stage_order(camera, &view)?;
        // The next frame's sort, where it is planned, while this one draws.
        let next = self
            .ordering
            .take_planned()
            .and_then(|c| self.view_of(&c).ok().map(|v| (c, v)));
        let arrays = self.records.all_arrays();
        let push = bytemuck::bytes_of(&push);
        let pipeline = self.pipeline()?;
        let mut uploads: Vec<gpu::Upload> = self.fog_upload(&view).into_iter().collect();
        if let (Some((i, len, _)), Some((_, offset))) = (&staged, &self.ordering) {
            uploads.push(self.staging.upload(*i, self.records.main(), *offset, *len));
        }
        let clear = clear_for(self.model);
        let runs = staged.as_ref().map(|s| s.2.as_slice());
        let submit = || self.submit_all(&uploads, pipeline, &arrays, clear, (push, true, runs));
        let (ticket, ahead) = self.ordering.alongside(next, submit);
        let ticket = ticket?;
        drop(uploads);
        self.ordering.keep_ahead(ahead);
        if let Some((i, _, _)) = staged {
            self.staging.used_by(i, ticket);
        }
        let (passes, sorted) = self.ordering.submitted();
        self.in_flight
            .push(ticket, staged.is_some(), passes, sorted);
        Ok(())
    }

    fn finish(&mut self) -> Result<Option<f64>> {
        self.in_flight.finish(self.gpu)
    }

    fn frame_passes(&self) -> Vec<super::Pass> {
        self.in_flight.passes()
    }

    fn plan_next(&mut self, next: Option<&Camera>) {
        self.ordering.plan(next);
    }

    fn retune(
        &mut self,
        scene: &Scene,
        prep: &Prepared,
        change: &Retune,
    ) -> Result<Option<String>> {
        // Nothing in flight reads what changes.
        self.settle()?;
        let what = match change {
            Retune::Sort(sort) => self.ordering.retune_sort(*sort)?,
            Retune::MinTexture(n) => {
                self.knobs.min_texture = *n;
                let (tex, _, _) = min_texture(self.gpu, &self.knobs)?;
                self.min_texture = tex;
                self.pipeline = Some(self.make_pipeline()?);
                format!("the minimum texture ({n}³) and the pipeline")
            }
            Retune::Isovalues if self.model.spec().isosurfaces => {
                self.table = table_texture(self.gpu, scene, prep)?.texture;
                self.pipeline = Some(self.make_pipeline()?);
                "the isosurface table and the pipeline".into()
            }
            Retune::Isovalues => "nothing (the model draws no isosurface)".into(),
        };
        Ok(Some(what))
    }

    /// Draws the same vertices and triangles with a pass-through shader and no
    /// texture fetch: the rasterization ceiling of this device (GPU ms).
    /// The positions alone, in the format the path's records hold them: 12
    /// vertices a tet.
    fn ceiling_bytes_per_tet(&self) -> Option<f64> {
        let position = self
            .vertex_bindings
            .first()?
            .attrs
            .iter()
            .find(|a| a.location == 0)?;
        Some((layout::VERTICES_PER_TET as u32 * position.format.bytes()) as f64)
    }

    fn draw_ceiling(&mut self, camera: &Camera) -> Option<Result<f64>> {
        Some((|| {
            let push = self.push_constants(&self.view_of(camera)?);
            if self.ceiling.is_none() {
                let (vert, frag) = glsl::compile_pair("ceiling", &[])?;
                // The positions alone, out of whichever record holds them.
                let first = &self.vertex_bindings[0];
                let bindings = [gpu::VertexBinding {
                    stride: first.stride,
                    attrs: first
                        .attrs
                        .iter()
                        .filter(|a| a.location == 0)
                        .cloned()
                        .collect(),
                }];
                let desc = PipelineDesc {
                    vertex_bindings: &bindings,
                    blend: gpu::Blend::Add,
                    depth: gpu::Depth::Off,
                    ..pass_desc(
                        &vert,
                        &frag,
                        self.model,
                        &[],
                        std::mem::size_of_val(&push.clip_from_world),
                    )
                };
                self.ceiling = Some(self.gpu.create_pipeline(&desc, &self.target, &[])?);
            }
            let pipeline = self
                .ceiling
                .as_ref()
                .ok_or_else(|| Error::Device("no ceiling pipeline".into()))?;
            // The positions alone, chunk by chunk.
            let arrays: Vec<Vec<_>> = (self.records.all_arrays().into_iter())
                .map(|a| a.into_iter().take(1).collect())
                .collect();
            let push = bytemuck::bytes_of(&push.clip_from_world);
            let t = self.submit_all(&[], pipeline, &arrays, [0.0; 4], (push, false, None))?;
            self.gpu.finish_draw(t)
        })())
    }

    fn display_source(&self) -> Option<super::DisplaySource<'_>> {
        Some(target_display(&self.target, &self.scales, self.model))
    }

    fn read(&mut self) -> Result<(Image, f64)> {
        self.settle()?;
        read_values(self.gpu, &mut self.target, &self.scales, self.model)
    }

    fn stats(&self) -> PathStats {
        let (buffers, memory) = (&self.records.buffers, self.knobs.memory);
        let mut s = self
            .stats
            .path_stats(self.gpu, buffers, memory, self.notes());
        self.ordering.iter().for_each(|(o, _)| o.add_stages(&mut s));
        s
    }
}
