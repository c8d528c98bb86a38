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

mod build;

use super::common::check_model;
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
    if let Some((file, p)) = &scene.knobs.split {
        p.check_device(file, &gpu.info.name, &gpu.info.driver)?;
    }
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
    // The accumulation words are one storage binding: the image size decides it.
    let (w, h) = (scene.width, scene.height);
    Gpu::within(
        || format!("{ACCUMULATION} of a {w}×{h} image (16 bytes a pixel)"),
        "maxStorageBufferRange",
        w as u64 * h as u64 * 16,
        gpu.caps.limits.max_storage_buffer_range as u64,
    )?;
    Ok(())
}

/// The bindings of planes chunk `c`: the data's, then the target's `rest`.
fn chunk_resources<'a>(data: &'a TetData, c: u32, rest: &[Binding<'a>]) -> Vec<Binding<'a>> {
    let mut r = data.chunk_bindings(c).resources;
    r.extend_from_slice(rest);
    r
}

pub struct ComputeRenderer<'g> {
    gpu: &'g Gpu,
    /// The per-tet data and the table, which the kernels and the raster pass read.
    data: TetData<'g>,
    /// The modern raster pass, for the tets over the footprint limit.
    pass: RasterPass<'g>,
    /// The frame's target: accumulation words, the raster list, the resolved values.
    target: gpu::Buffer,
    /// The list header's counters, copied back in the frame's last
    /// submission: one read-back per frame in flight.
    headers: Vec<gpu::Buffer>,
    /// Frames submitted (which read-back the next one takes).
    submitted: usize,
    /// The frames in flight, oldest first.
    in_flight: std::collections::VecDeque<InFlight>,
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

/// A frame's submissions: all in one (the large-tet pass), or the per-tet
/// pass, the raster part (where the split is on) and the resolve.
enum Parts {
    One(gpu::Ticket),
    Three {
        compute: gpu::Ticket,
        raster: Option<gpu::Ticket>,
        resolve: gpu::Ticket,
    },
}

impl Parts {
    /// The frame's last submission (it completes after the others).
    fn last(&self) -> gpu::Ticket {
        match self {
            Parts::One(t) | Parts::Three { resolve: t, .. } => *t,
        }
    }
}

/// A compute frame in flight: its submissions, the read-back its counters
/// come back in (and the counters, once read), its per-tet dispatches.
struct InFlight {
    parts: Parts,
    header: usize,
    counters: Option<[u32; 4]>,
    per_tet: usize,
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

impl ComputeRenderer<'_> {
    /// Whether tets over the footprint limit are listed (the split is on).
    fn hybrid(&self) -> bool {
        self.split_off.is_none()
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

impl ComputeRenderer<'_> {
    /// The resolve over every pixel, with the frame's push constants `p`.
    fn resolve_dispatch<'a>(&'a self, p: &'a [u8]) -> Dispatch<'a> {
        Dispatch {
            pipeline: &self.resolve,
            set: None,
            groups: self.gpu.groups_covering(self.width * self.height, GROUP),
            push: p,
        }
    }

    /// Submits the raster part, where the split is on: it always runs then
    /// (an empty indirect draw clears its target).
    fn submit_raster(&mut self, camera: &Camera) -> Result<Option<gpu::Ticket>> {
        if !self.hybrid() {
            return Ok(None);
        }
        let ids = (self.list.0 + LIST_HEADER, self.list.1 - LIST_HEADER);
        self.pass
            .submit_listed(
                &self.data,
                camera,
                &self.target,
                ids,
                self.list.0 + DRAW_ARGS,
            )
            .map(Some)
    }

    /// The counters of the frame whose read-back is `header` (listed tets,
    /// footprint pixels visited, large tets' pixels, wrapped sums), which came
    /// back with its resolve: no submission of their own.
    fn counters(&self, header: usize) -> Result<[u32; 4]> {
        let header = self.headers[header]
            .mapped_ref()
            .ok_or_else(|| Error::Device("the counters' read-back is not host-mapped".into()))?;
        let word =
            |i: usize| u32::from_le_bytes([header[i], header[i + 1], header[i + 2], header[i + 3]]);
        Ok([word(0), word(4), word(8), word(12)])
    }

    /// Read-back `header` for the next frame: a frame in flight that copies
    /// its counters there has them read first (after it completed).
    fn claim_header(&mut self, header: usize) -> Result<()> {
        for i in 0..self.in_flight.len() {
            let f = &self.in_flight[i];
            if f.header == header && f.counters.is_none() {
                self.gpu.sync(f.parts.last())?;
                let c = self.counters(header)?;
                self.in_flight[i].counters = Some(c);
            }
        }
        Ok(())
    }

    /// One dispatch per chunk of planes: the push constants naming its cells,
    /// from its first.
    fn chunk_pushes(&self, push: ComputePush) -> Vec<ComputePush> {
        (0..1 + self.chunk_sets.len() as u32)
            .map(|c| {
                let first = c * self.chunk;
                let mut q = push;
                q.base.cue[1] = f32::from_bits(first);
                q.compute[0] = f32::from_bits(self.chunk.min(self.cells - first));
                q
            })
            .collect()
    }
}

impl RenderPath for ComputeRenderer<'_> {
    fn submit(&mut self, camera: &Camera) -> Result<()> {
        if camera.is_ortho() != self.ortho {
            return Err(Error::usage(
                "the compute path's variant is built for the scene's projection; build it again for another",
            ));
        }
        let header = self.submitted % gpu::FRAMES_IN_FLIGHT;
        self.submitted += 1;
        self.claim_header(header)?;
        let push = self.push(camera)?;
        let p = bytemuck::bytes_of(&push);
        let pixels = self.width * self.height;
        let per_chunk = self.chunk_pushes(push);
        let mut dispatches = vec![Dispatch {
            pipeline: &self.clear,
            set: None,
            groups: self.gpu.groups_covering(pixels, GROUP),
            push: p,
        }];
        for (c, q) in per_chunk.iter().enumerate() {
            dispatches.push(Dispatch {
                pipeline: &self.kernel,
                set: c.checked_sub(1).map(|k| &self.chunk_sets[k]),
                groups: self.gpu.groups_covering(self.chunk.min(self.cells), GROUP),
                push: bytemuck::bytes_of(q),
            });
        }
        let per_tet = dispatches.len();
        let readback = &self.headers[header];
        // Without a raster pass the frame is one submission: the listed tets
        // (a work group each, as many as the per-tet pass wrote, after its
        // barrier), then the resolve. (On lavapipe a compute pass submitted on
        // its own after a raster pass has run can be timed short; one
        // submission's total stays the frame's.)
        let parts = if let Some(large) = &self.large {
            dispatches.push(Dispatch {
                pipeline: large,
                set: None,
                groups: Groups::Indirect(&self.target, self.list.0 + GROUP_ARGS),
                push: p,
            });
            dispatches.push(self.resolve_dispatch(p));
            Parts::One(self.gpu.submit_dispatch_each_then_read(
                None,
                &dispatches,
                &self.target,
                self.list.0,
                HEADER_READ,
                readback,
            )?)
        } else {
            let compute = self.gpu.submit_dispatch_each(&dispatches)?;
            let raster = self.submit_raster(camera)?;
            // The raster part's image in, then the resolve.
            let image_in = self.raster.map(|offset| ImageIn {
                target: self.pass.listed_target(),
                buffer: &self.target,
                offset,
            });
            let resolve = self.gpu.submit_dispatch_each_then_read(
                image_in,
                &[self.resolve_dispatch(p)],
                &self.target,
                self.list.0,
                HEADER_READ,
                &self.headers[header],
            )?;
            Parts::Three {
                compute,
                raster,
                resolve,
            }
        };
        self.in_flight.push_back(InFlight {
            parts,
            header,
            counters: None,
            per_tet,
        });
        Ok(())
    }

    fn finish(&mut self) -> Result<Option<f64>> {
        let Some(f) = self.in_flight.pop_front() else {
            return Ok(None);
        };
        let (compute_ms, large_ms, resolve_ms, raster_ms) = match f.parts {
            Parts::One(t) => {
                let times = self.gpu.wait(t)?.ms;
                self.raster_fragments = Some(0);
                self.gpu
                    .record_geometry(Some(crate::gpu::Geometry::default()));
                let n = times.len();
                (
                    times[..f.per_tet.min(n)].iter().sum(),
                    times.get(f.per_tet).copied().unwrap_or(0.0),
                    times.get(f.per_tet + 1).copied().unwrap_or(0.0),
                    0.0,
                )
            }
            Parts::Three {
                compute,
                raster,
                resolve,
            } => {
                let compute_ms = self.gpu.wait(compute)?.total_ms();
                // The vertices and primitives of the frame are its raster part's.
                let raster_ms = match raster {
                    Some(t) => {
                        let ms = self.gpu.finish_draw(t)?;
                        self.raster_fragments = self.gpu.last_fragments();
                        ms
                    }
                    None => {
                        self.raster_fragments = Some(0);
                        self.gpu
                            .record_geometry(Some(crate::gpu::Geometry::default()));
                        0.0
                    }
                };
                let resolve_ms = self.gpu.wait(resolve)?.total_ms();
                (compute_ms, 0.0, resolve_ms, raster_ms)
            }
        };
        let [listed, visited, large_pixels, wrapped] = match f.counters {
            Some(c) => c,
            None => self.counters(f.header)?,
        };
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
        Ok(Some(compute_ms + large_ms + raster_ms + resolve_ms))
    }

    /// The resolved values, unscaled (the resolve applied the table's scale).
    fn display_source(&self) -> Option<super::DisplaySource<'_>> {
        Some(super::DisplaySource {
            values: super::DisplayValues::Buffer {
                buffer: &self.target,
                offset: self.out.0,
                width: self.width,
                height: self.height,
            },
            mul: [1.0; 3],
            to_max: self.data.model.spec().display == crate::optics::Display::ToMax,
        })
    }

    /// The finished image, as the frame's resolve left it on the device.
    fn read(&mut self) -> Result<(Image, f64)> {
        self.settle()?;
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
            "compute: {} accumulation{}, footprints over {} px{} {}",
            self.knobs.accumulate.name(),
            if self.packed {
                " (integer atomics, 64-bit in pairs of words: the same bytes every run)"
            } else if self.knobs.accumulate == Accumulate::Fixed {
                " (integer atomics: the same bytes every run)"
            } else {
                " (f32 atomics: the sum's rounding depends on the order)"
            },
            self.knobs.compute_max_px,
            match &self.knobs.split {
                Some((file, p)) if p.compute_max_px == self.knobs.compute_max_px =>
                    format!(" (the split measured on this device, {file}: {})", p.how),
                _ => String::new(),
            },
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
