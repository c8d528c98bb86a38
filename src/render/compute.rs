//! The compute path: small tets rasterized in compute, past the fixed-function
//! ceiling (glsl/compute.comp). The per-tet data are the modern path's — the
//! same device-local buffer, built by a `ModernRenderer` this path holds — and
//! so is the math per pixel (modern_segment.glsl). Per frame:
//!
//! 1. clear the accumulation words (a compute pass);
//! 2. one invocation per tet: footprint, exact segments, atomic accumulation —
//!    tets whose footprint exceeds `--compute-max-px` are listed instead;
//! 3. the modern raster pass draws the listed tets (an indirect draw whose
//!    count the compute pass wrote), into its own target — or, with
//!    `--large-tets group`, a compute pass of a work group per listed tet (an
//!    indirect dispatch of that count) accumulates them into the same words;
//! 4. resolve, on the device in the frame's last timed submission: the raster
//!    part's image copied into the target, the words to values (fixed point
//!    decoded, isosurfaces shaded), combined with the raster part (sums,
//!    maxima), and absorption's `exp(−τ)` applied — exact, unlike
//!    multiplicative blending. The frame ends with the finished image in
//!    device memory; `read` only copies it back.
//!
//! Commutative models only: sorted `volume` needs the legacy or modern path.

use super::common::{check_model, Sphere};
use super::modern::RasterPass;
use super::tet_data::{self, Push, TetData};
use super::{PathEntry, PathStats, Prepared, RenderPath, Session};
use crate::camera::Camera;
use crate::error::{Error, Limit, Result};
use crate::gpu::{
    self, Binding, BindingKind, ComputeDesc, Dispatch, Gpu, Groups, ImageIn, MemoryKind,
    TexelFormat,
};
use crate::image::Image;
use crate::knobs::{Accumulate, Integration, Knobs, LargeTets, Probe};
use crate::optics::{Bound, Composite, Model};
use crate::scene::Scene;
use bytemuck::{Pod, Zeroable};

pub static PATH: PathEntry = PathEntry {
    kind: &crate::paths::COMPUTE,
    build,
    advise,
};

/// The data are the modern path's, so are the limits they meet.
/// What a limit error about the image's accumulation words begins with.
const ACCUMULATION: &str = "the compute path's accumulation";

fn advise(l: &Limit) -> Option<String> {
    if l.what.starts_with(ACCUMULATION) {
        let side = ((l.available / 16) as f64).sqrt() as u64;
        return Some(format!(
            "use a smaller --size (one binding holds {} pixels, {side}x{side}), or --path modern",
            l.available / 16
        ));
    }
    (super::modern::PATH.advise)(l)
}

fn build<'a>(
    session: &'a Session,
    scene: &Scene,
    prep: &'a Prepared,
) -> Result<Box<dyn RenderPath + 'a>> {
    Ok(Box::new(ComputeRenderer::new(session.gpu()?, scene, prep)?))
}

/// Invocations per work group in glsl/compute.comp.
const GROUP: u32 = 64;
/// The list region's header: counts, the indirect draw and the large-tet
/// pass's indirect dispatch (bytes).
const LIST_HEADER: u64 = 48;
/// The counters at the head of the list region that a frame reads back: listed
/// tets, footprint pixels (per-tet and large-tet passes), overflowed additions.
const HEADER_READ: u64 = 16;
/// Where in the header the raster pass's `VkDrawIndirectCommand` is.
const DRAW_ARGS: u64 = 16;
/// Where in the header the large-tet pass's `VkDispatchIndirectCommand` is.
const GROUP_ARGS: u64 = 32;

/// The modern path's push constants and the compute pass's own.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct ComputePush {
    base: Push,
    /// x: cells (u32 bits); y: the footprint limit (u32 bits); z: fixed-point scale.
    compute: [f32; 4],
}

/// The host's layout of compute.comp's `Push`: the modern path's members, then `compute`.
pub(super) fn layouts() -> Vec<super::common::BlockLayout> {
    let mut offsets = tet_data::push_offsets();
    offsets.push(std::mem::offset_of!(ComputePush, compute));
    vec![super::common::BlockLayout::new(
        &["compute.comp"],
        "Push",
        offsets,
    )]
}

/// What the compute path refuses, as the user's sentence, before anything is built.
fn check(gpu: &Gpu, scene: &Scene) -> Result<()> {
    check_model("compute", scene.model)?;
    let need = |has: bool, feature: &str, why: &str| {
        if has {
            Ok(())
        } else {
            Err(Error::usage(format!(
                "the compute path needs {feature} for {why}, which this device ({}) lacks",
                gpu.info.name
            )))
        }
    };
    let composite = scene.model.spec().composite;
    if composite == Composite::Nearest {
        need(
            gpu.caps.int64_atomics,
            "shaderInt64 and shaderBufferInt64Atomics",
            "isosurfaces (a 64-bit atomic min of depth and tet)",
        )?;
    }
    if scene.knobs.accumulate == Accumulate::Float && composite != Composite::Max {
        need(
            gpu.caps.float_atomic_add,
            "shaderBufferFloat32AtomicAdd (VK_EXT_shader_atomic_float)",
            "--accumulate float",
        )?;
    }
    Ok(())
}

pub struct ComputeRenderer<'g> {
    gpu: &'g Gpu,
    /// The per-tet data and the table, which the kernels and the raster pass read.
    data: TetData<'g>,
    /// The modern raster pass, for the tets over the footprint limit.
    pass: RasterPass<'g>,
    /// The frame's target: accumulation words, the raster list, the resolved values.
    target: gpu::Buffer,
    /// The list header's counters, copied back in the frame's last submission.
    header: gpu::Buffer,
    list: (u64, u64),
    out: (u64, u64),
    /// Where the raster part's image is copied for the resolve, when there is one.
    raster: Option<u64>,
    clear: gpu::Pipeline,
    /// The per-tet pass, one per chunk of planes.
    /// The per-tet pass, and the binding sets of the planes chunks after the first.
    kernel: gpu::Pipeline,
    chunk_sets: Vec<gpu::BindingSet>,
    resolve: gpu::Pipeline,
    /// Cells per chunk of planes.
    chunk: u32,
    width: u32,
    height: u32,
    cells: u32,
    fixed_scale: f64,
    /// 1 / the table's storage scale (values come out unscaled).
    out_scale: f64,
    knobs: Knobs,
    /// Why every tet stays in compute, where the split by footprint is off
    /// (iso, cued absorption, planes over several bindings).
    split_off: Option<&'static str>,
    /// Whether the fixed-point words are added in pairs by 64-bit atomics.
    packed: bool,
    /// The pass of a work group per large tet (`--large-tets group`), instead of
    /// the raster pass.
    large: Option<gpu::Pipeline>,
    /// Its work group's invocations (the device's subgroup size).
    large_group: u32,
    /// The last frame's split.
    last: Option<Split>,
    raster_fragments: Option<u64>,
    /// The projection the kernel was compiled for.
    ortho: bool,
}

/// One frame's passes: their GPU times and what each did.
#[derive(Clone, Copy)]
struct Split {
    compute_ms: f64,
    large_ms: f64,
    raster_ms: f64,
    resolve_ms: f64,
    /// Tets over the footprint limit (to the raster pass or the large-tet pass).
    listed: u32,
    /// Footprint pixels the per-tet pass visited.
    visited: u32,
    /// Footprint pixels the large-tet pass visited.
    large_pixels: u32,
    /// Fixed-point additions that overflowed their word (0 for a valid mesh:
    /// `pixel_bound`).
    wrapped: u32,
}

/// The largest value a pixel can gather for the model: the bound of its sums,
/// which sets the fixed-point scale (chords are at most the mesh's diameter).
fn pixel_bound(scene: &Scene, prep: &Prepared, sphere: &Sphere) -> f64 {
    let diameter = 2.0 * sphere.radius;
    let tf = &prep.tf;
    let rgb_max = tf
        .points
        .iter()
        .map(|p| p.1[0].max(p.1[1]).max(p.1[2]))
        .fold(1.0f64, f64::max);
    match scene.model.spec().bound {
        Bound::Chord => diameter,
        _ => diameter * scene.density * tf.max_alpha() * rgb_max,
    }
    .max(1e-30)
}

impl<'g> ComputeRenderer<'g> {
    pub fn new(gpu: &'g Gpu, scene: &Scene, prep: &'g Prepared) -> Result<ComputeRenderer<'g>> {
        check(gpu, scene)?;
        let model = scene.model;
        let composite = model.spec().composite;
        // The data are the modern path's; a product of transmittances is summed
        // as optical depths, read from the emission table, whose alpha is
        // k·mean(a): the segment's optical depth over l.
        let mut inner = scene.clone();
        inner.path = &crate::paths::MODERN;
        if composite == Composite::Product {
            inner.model = Model::Emission;
        }
        let (w, h) = (scene.width as u32, scene.height as u32);
        let pixels = w as u64 * h as u64;
        // The accumulation words are one storage binding: the image size decides it.
        Gpu::within(
            || format!("{ACCUMULATION} of a {w}×{h} image (16 bytes a pixel)"),
            "maxStorageBufferRange",
            pixels * 16,
            gpu.caps.limits.max_storage_buffer_range as u64,
        )?;
        let data = TetData::new(gpu, &inner, prep)?;
        let pass = RasterPass::new(gpu, &inner, prep, &data)?;
        let cells = data.stats.tets as u32;
        let acc_bytes = pixels * 16;
        let list_bytes = LIST_HEADER + 4 * cells as u64;
        let out_bytes = pixels * 16;
        let align = |x: u64| x.div_ceil(256) * 256;
        let acc = (0, acc_bytes);
        let list = (align(acc_bytes), list_bytes);
        let out = (list.0 + align(list_bytes), out_bytes);
        let sphere = Sphere::of_bounds(prep.mesh.bounds());
        let bound = pixel_bound(scene, prep, &sphere);
        // Sums stay below 2³¹ with the rounding of every contribution to spare.
        let fixed_scale = (1u64 << 31) as f64 / (bound * 1.01);
        let integration = scene.knobs.integration.unwrap_or(Integration::Table);
        // More cells than one planes binding holds: a dispatch per chunk, and
        // every tet in compute (the raster list would span the chunks).
        let (chunk, chunks) = data.chunking();
        if chunks > 1 && composite == Composite::Nearest {
            return Err(Error::limit(
                "isosurfaces on the compute path (their resolve reads any cell's planes)",
                "maxStorageBufferRange",
                64 * cells as u64,
                64 * chunk as u64,
            ));
        }
        // Why every tet stays in compute, where the split is off.
        let split_off = if composite == Composite::Nearest {
            Some("isosurfaces take the nearest crossing by one atomic min over all tets")
        } else if composite == Composite::Product && scene.depth_cue > 0.0 {
            Some("a raster part of depth-cued absorption would not combine exactly")
        } else if chunks > 1 {
            Some("the planes span several bindings, which one raster list cannot")
        } else {
            None
        };
        let hybrid = split_off.is_none();
        // The raster part's texels (at most 16 bytes a pixel), after the values,
        // where the listed tets go to the raster pass.
        let raster = (hybrid && scene.knobs.large_tets == LargeTets::Raster)
            .then(|| (out.0 + align(out_bytes), pass.listed_target().image_bytes()));
        let target = gpu.create_buffer(
            raster.map_or(out.0 + out.1, |r| r.0 + r.1),
            gpu::BufferUsage::Indirect,
            gpu::MemoryLocation::GpuOnly,
            Some(MemoryKind::Device),
            "compute target",
        )?;
        let out_scale = 1.0 / data.table_scale();
        // Bindings: the modern data (0–4) and its table (5, where the model has
        // one), then the target's.
        let mut b = data.chunk_bindings(0);
        let data_count = b.kinds.len();
        let mut defines = vec![
            super::glsl::model_define(model),
            ("COMPUTE".to_string(), "1".to_string()),
        ];
        if b.kinds.last() == Some(&BindingKind::Texture) {
            defines.push(("TABLE_BINDING".into(), (data_count - 1).to_string()));
        }
        let float = scene.knobs.accumulate == Accumulate::Float
            && !matches!(composite, Composite::Max | Composite::Nearest);
        if float {
            defines.push(("FLOAT_ATOMICS".into(), "1".into()));
        }
        // Emission and absorption add four words a pixel: where the device has
        // 64-bit atomics they go in two, a pair of words each (every word's sum
        // stays below 2³¹, so no carry crosses into its neighbour: the same bits).
        let packed = !float
            && gpu.caps.int64_atomics
            && matches!(composite, Composite::Sum | Composite::Product);
        if packed {
            defines.push(("PACKED_ATOMICS".into(), "1".into()));
        }
        // The target's ranges at the next bindings, their numbers as defines.
        let mut named = vec![("ACC_BINDING", acc)];
        if float {
            named.push(("ACCF_BINDING", acc)); // the same words, as floats
        }
        if packed {
            named.push(("ACCP_BINDING", acc)); // the same words, in pairs
        }
        named.extend([("LIST_BINDING", list), ("OUT_BINDING", out)]);
        if let Some(r) = raster {
            named.push(("RASTER_BINDING", r));
            let (t, scale) = (pass.listed_target(), pass.listed_scale(&data));
            let format = match t.format {
                TexelFormat::Rgba32f => "RASTER_RGBA32F",
                TexelFormat::Rgba16f => "RASTER_RGBA16F",
                TexelFormat::Rgba8 => "RASTER_RGBA8",
                f => {
                    return Err(Error::Device(format!(
                        "the compute path's resolve reads no {} raster part",
                        f.name()
                    )))
                }
            };
            // The multipliers exactly, as their bits.
            let bits = scale.map(|x| format!("{:#x}u", x.to_bits())).join(", ");
            defines.extend([
                ("RASTER_BINDING_ON".to_string(), "1".to_string()),
                (format.to_string(), "1".to_string()),
                (
                    "RASTER_SCALE".to_string(),
                    format!("uintBitsToFloat(uvec4({bits}))"),
                ),
            ]);
        }
        for (name, (offset, range)) in named {
            defines.push((name.to_string(), b.kinds.len().to_string()));
            b.push(Binding::Storage {
                buffer: &target,
                offset,
                range,
            });
        }
        let (kinds, res) = (b.kinds, b.resources);
        if integration == Integration::Analytic {
            defines.extend(tet_data::analytic_defines(prep));
        }
        if !scene.knobs.clip.is_empty() {
            defines.push(("CLIP".into(), "1".into()));
        }
        if scene.depth_cue > 0.0 {
            defines.push(("DEPTH_CUE".into(), "1".into()));
        }
        defines.extend(Probe::define_for(
            scene.knobs.probe,
            "compute",
            scene.model,
            &scene.knobs,
        )?);
        if !prep.camera.is_ortho() {
            defines.push(("PERSPECTIVE".into(), "1".into()));
        }
        // A large tet's work group: a subgroup, within the group-size limits.
        let limits = &gpu.caps.limits;
        let large_group = gpu.caps.subgroup_size.clamp(
            1,
            limits.max_compute_work_group_size[0].min(limits.max_compute_work_group_invocations),
        );
        defines.push(("LARGE_GROUP".into(), large_group.to_string()));
        if hybrid {
            defines.push(("HYBRID".into(), "1".into()));
            // The vertices each listed cell adds to the raster pass's draw.
            defines.push((
                "LISTED_VERTICES".into(),
                pass.listed_vertices(&data, !prep.camera.is_ortho())
                    .to_string(),
            ));
            // Cells projecting beyond the raster pass's interpolation guard stay in compute.
            defines.push((
                "INTERPOLATION_GUARD_NDC".into(),
                format!("{:.1}", super::modern::INTERPOLATION_GUARD_NDC),
            ));
        }
        let pipeline = |extra: Option<&str>, res: &[Binding]| -> Result<gpu::Pipeline> {
            let mut d = defines.clone();
            if let Some(e) = extra {
                d.push((e.to_string(), "1".to_string()));
            }
            let shader = super::glsl::compile_compute("compute.comp", &d)?;
            gpu.create_compute_pipeline(
                &ComputeDesc {
                    shader: &shader,
                    bindings: &kinds,
                    push_constant_bytes: std::mem::size_of::<ComputePush>() as u32,
                },
                res,
            )
        };
        let (clear, resolve) = (
            pipeline(Some("CLEAR"), &res)?,
            pipeline(Some("RESOLVE"), &res)?,
        );
        // The per-tet pass: one pipeline, a binding set per further chunk of
        // planes (the chunk's planes, the same target).
        let kernel = pipeline(None, &res)?;
        let chunk_sets = (1..chunks)
            .map(|c| {
                let mut r = data.chunk_bindings(c).resources;
                r.extend_from_slice(&res[data_count..]);
                gpu.bind_set(&kernel, &r)
            })
            .collect::<Result<Vec<_>>>()?;
        let large = if hybrid && scene.knobs.large_tets == LargeTets::Group {
            Some(pipeline(Some("LARGE_TETS"), &res)?)
        } else {
            None
        };
        drop(res);
        Ok(ComputeRenderer {
            gpu,
            data,
            pass,
            target,
            list,
            out,
            raster: raster.map(|r| r.0),
            clear,
            kernel,
            chunk_sets,
            resolve,
            chunk,
            width: w,
            height: h,
            cells,
            fixed_scale,
            out_scale,
            header: gpu.create_buffer(
                HEADER_READ,
                gpu::BufferUsage::Readback,
                gpu::MemoryLocation::GpuToCpu,
                None,
                "compute counters read-back",
            )?,
            knobs: scene.knobs.clone(),
            split_off,
            packed,
            large,
            large_group,
            last: None,
            raster_fragments: None,
            ortho: prep.camera.is_ortho(),
        })
    }

    /// Whether tets over the footprint limit are listed (the split is on).
    fn hybrid(&self) -> bool {
        self.split_off.is_none()
    }

    /// Work groups for `n` invocations, spread over x and y within the limits.
    fn groups(&self, n: u32) -> [u32; 3] {
        let g = n.div_ceil(GROUP).max(1);
        let max = self.gpu.caps.limits.max_compute_work_group_count[0].min(65535);
        [g.min(max), g.div_ceil(max), 1]
    }

    fn push(&self, camera: &Camera) -> Result<ComputePush> {
        let view = camera.view(self.width as usize, self.height as usize)?;
        let (mut base, _) = self.data.push_for(&view);
        base.misc[0] = self.out_scale as f32;
        Ok(ComputePush {
            base,
            compute: [
                f32::from_bits(self.cells),
                f32::from_bits(self.knobs.compute_max_px),
                self.fixed_scale as f32,
                // Footprints clipped to one pixel: the frame's geometry alone.
                if self.gpu.geometry_only() { 1.0 } else { 0.0 },
            ],
        })
    }
}

impl RenderPath for ComputeRenderer<'_> {
    fn draw(&mut self, camera: &Camera) -> Result<f64> {
        if camera.is_ortho() != self.ortho {
            return Err(Error::usage(
                "the compute path's variant is built for the scene's projection; build it again for another",
            ));
        }
        let push = self.push(camera)?;
        let p = bytemuck::bytes_of(&push);
        let pixels = self.width * self.height;
        // One dispatch per chunk of planes: its cells, from its first.
        let per_chunk: Vec<ComputePush> = (0..1 + self.chunk_sets.len() as u32)
            .map(|c| {
                let first = c * self.chunk;
                let mut q = push;
                q.base.cue[1] = f32::from_bits(first);
                q.compute[0] = f32::from_bits(self.chunk.min(self.cells - first));
                q
            })
            .collect();
        let mut dispatches = vec![Dispatch {
            pipeline: &self.clear,
            set: None,
            groups: Groups::Direct(self.groups(pixels)),
            push: p,
        }];
        for (c, q) in per_chunk.iter().enumerate() {
            dispatches.push(Dispatch {
                pipeline: &self.kernel,
                set: c.checked_sub(1).map(|k| &self.chunk_sets[k]),
                groups: Groups::Direct(self.groups(self.chunk.min(self.cells))),
                push: bytemuck::bytes_of(q),
            });
        }
        let per_tet = dispatches.len();
        let resolve = Dispatch {
            pipeline: &self.resolve,
            set: None,
            groups: Groups::Direct(self.groups(pixels)),
            push: p,
        };
        // Without a raster pass the frame is one submission: the listed tets
        // (a work group each, as many as the per-tet pass wrote, after its
        // barrier), then the resolve. (On lavapipe a compute pass submitted on
        // its own after a raster pass has run can be timed short; one
        // submission's total stays the frame's.)
        let (compute_ms, large_ms, resolve_ms, raster_ms) = if let Some(large) = &self.large {
            dispatches.push(Dispatch {
                pipeline: large,
                set: None,
                groups: Groups::Indirect(&self.target, self.list.0 + GROUP_ARGS),
                push: p,
            });
            dispatches.push(resolve);
            let times = self.gpu.dispatch_each_then_read(
                None,
                &dispatches,
                &self.target,
                self.list.0,
                HEADER_READ,
                &self.header,
            )?;
            self.raster_fragments = Some(0);
            self.gpu
                .record_geometry(Some(crate::gpu::Geometry::default()));
            let n = times.len();
            (
                times[..per_tet.min(n)].iter().sum(),
                times.get(per_tet).copied().unwrap_or(0.0),
                times.get(per_tet + 1).copied().unwrap_or(0.0),
                0.0,
            )
        } else {
            let compute_ms = self.gpu.dispatch(&dispatches)?;
            let mut raster_geometry = Some(crate::gpu::Geometry::default());
            // The raster pass always runs where the split is on (an empty
            // indirect draw clears its target).
            let raster_ms = if self.hybrid() {
                let ids = (self.list.0 + LIST_HEADER, self.list.1 - LIST_HEADER);
                let ms = self.pass.draw_listed(
                    &self.data,
                    camera,
                    &self.target,
                    ids,
                    self.list.0 + DRAW_ARGS,
                )?;
                self.raster_fragments = self.gpu.last_fragments();
                raster_geometry = self.gpu.last_geometry();
                ms
            } else {
                self.raster_fragments = Some(0);
                0.0
            };
            // The raster part's image in, then the resolve: one timed submission.
            let image_in = self.raster.map(|offset| ImageIn {
                target: self.pass.listed_target(),
                buffer: &self.target,
                offset,
            });
            let resolve_ms = self
                .gpu
                .dispatch_each_then_read(
                    image_in,
                    &[resolve],
                    &self.target,
                    self.list.0,
                    HEADER_READ,
                    &self.header,
                )?
                .iter()
                .sum();
            // The vertices and primitives of the frame are its raster part's.
            self.gpu.record_geometry(raster_geometry);
            (compute_ms, 0.0, resolve_ms, raster_ms)
        };
        // The counters came back with the resolve: no submission of their own.
        let header = self
            .header
            .mapped_ref()
            .ok_or_else(|| Error::Device("the counters' read-back is not host-mapped".into()))?;
        let word =
            |i: usize| u32::from_le_bytes([header[i], header[i + 1], header[i + 2], header[i + 3]]);
        let (listed, visited, large_pixels, wrapped) = (word(0), word(4), word(8), word(12));
        self.gpu.record_fragments(
            self.raster_fragments
                .map(|f| f + visited as u64 + large_pixels as u64),
        );
        self.last = Some(Split {
            compute_ms,
            large_ms,
            raster_ms,
            resolve_ms,
            listed,
            visited,
            large_pixels,
            wrapped,
        });
        Ok(compute_ms + large_ms + raster_ms + resolve_ms)
    }

    /// The finished image, as the frame's resolve left it on the device.
    fn read(&mut self) -> Result<(Image, f64)> {
        let (bytes, ms) = self
            .gpu
            .read_buffer_timed(&self.target, self.out.0, self.out.1)?;
        let vals: &[f32] = bytemuck::cast_slice(&bytes);
        Ok((
            Image {
                width: self.width as usize,
                height: self.height as usize,
                data: vals
                    .chunks_exact(4)
                    .map(|c| [c[0], c[1], c[2], c[3]])
                    .collect(),
            },
            ms,
        ))
    }

    fn stats(&self) -> PathStats {
        let mut notes = vec![format!(
            "compute: {} accumulation{}, footprints over {} px {}",
            self.knobs.accumulate.name(),
            if self.packed {
                " (integer atomics, 64-bit in pairs of words: the same bytes every run)"
            } else if self.knobs.accumulate == Accumulate::Fixed {
                " (integer atomics: the same bytes every run)"
            } else {
                " (f32 atomics: the sum's rounding depends on the order)"
            },
            self.knobs.compute_max_px,
            if let Some(why) = self.split_off {
                format!("stay in compute too: {why}")
            } else if self.large.is_some() {
                format!(
                    "to a compute work group each ({} invocations, --large-tets group)",
                    self.large_group
                )
            } else {
                "to the raster pass (its float blending follows the list's order, so the pixels it draws can differ in their last bits from run to run)".to_string()
            }
        )];
        notes.extend(self.data.notes());
        let mut s = self.data.path_stats(notes);
        if let Some(l) = self.last {
            let large = if self.large.is_some() {
                format!(
                    "large tets {:.2} ms ({} tets, {} footprint pixels)",
                    l.large_ms, l.listed, l.large_pixels
                )
            } else {
                format!(
                    "raster {:.2} ms ({} tets, {} fragments)",
                    l.raster_ms,
                    l.listed,
                    self.raster_fragments.unwrap_or(0)
                )
            };
            s.notes.push(format!(
                "compute {:.2} ms ({} tets, {} footprint pixels), {large}, resolve {:.2} ms",
                l.compute_ms,
                self.cells - l.listed,
                l.visited,
                l.resolve_ms
            ));
            if l.wrapped > 0 {
                s.notes.push(format!(
                    "compute: {} fixed-point additions overflowed their 32-bit sums in the last frame, so pixels there are wrong: the scale assumes no ray meets more than the mesh's bounding sphere of cells (overlapping cells break that); --accumulate float does not wrap",
                    l.wrapped
                ));
            }
        }
        s
    }
}
