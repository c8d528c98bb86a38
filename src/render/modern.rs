//! The modern path (§8 future work): front faces rasterized from shared mesh
//! vertices (vertex pulling, a strip of 4 triangles per tet), the exit point per
//! fragment from the tet's planes in the same device-local buffer, perspective
//! as well as orthographic, the camera inside the mesh, clip planes, and table
//! or closed-form integration.

use super::common::{
    check_model, clear_for, color_target, pass_desc, read_values, table_texture, Bindings,
    GpuStats, Lighting, Scales, Sphere,
};
use super::gpu_sort;
use super::ordering::{FrameOrder, Ordering};
use super::{glsl, PathEntry, PathStats, Prepared, RenderPath, Retune, Session};
use crate::camera::Camera;
use crate::error::{Error, Limit, Result};
use crate::gpu::{self, Binding, Cull, Draw, DrawCall, Gpu, PipelineDesc, Target, Texture};
use crate::image::Image;
use crate::knobs::{Integration, Knobs, Probe, Segment};
use crate::layout::modern::{
    self as layout, HULL_INDICES_PER_TET, STRIP_BATCH, STRIP_VERTICES_PER_TET,
};
use crate::optics::{Cue, Model};
use crate::scene::Scene;
use bytemuck::{Pod, Zeroable};
use glam::DVec3;
use std::collections::HashMap;
use std::time::Instant;

pub static PATH: PathEntry = PathEntry {
    kind: &crate::paths::MODERN,
    build,
    advise,
};

fn advise(l: &Limit) -> Option<String> {
    match l.limit {
        "maxStorageBufferRange" => Some(format!(
            "one storage binding holds {} cells' planes ({} of sorted volume's cell records; sorted volume and compute-path isosurfaces need every cell's at once) and {} cells' vertex indices; use --path legacy --vertex-format i16",
            l.available / 64,
            l.available / 128,
            l.available / 16
        )),
        _ => super::common::advise(l),
    }
}

fn build<'a>(
    session: &'a Session,
    scene: &Scene,
    prep: &'a Prepared,
) -> Result<Box<dyn RenderPath + 'a>> {
    Ok(Box::new(ModernRenderer::new(session.gpu()?, scene, prep)?))
}

/// Cells per chunk of planes: as many as one storage binding holds
/// (`cell_bytes` a cell: 64, or 128 in cell records), a multiple of the binding
/// offset alignment; `CELLPROJ_PLANES_CHUNK`
/// (cells) makes it smaller, for tests of the chunking on small meshes.
fn planes_chunk(max_range: u64, align: u64, cell_bytes: u64) -> u32 {
    let step = (align.max(cell_bytes) / cell_bytes).max(1);
    let fit = (max_range / cell_bytes / step * step).max(step);
    let asked = std::env::var("CELLPROJ_PLANES_CHUNK")
        .ok()
        .and_then(|v| v.parse::<u64>().ok())
        .map(|c| (c / step * step).max(step));
    asked.unwrap_or(fit).min(fit).min(u32::MAX as u64) as u32
}

/// How far out (in NDC, where the image spans −1…1) a cell's vertices may
/// project for the main pass's interpolated terms: the image itself. A
/// triangle reaching outside may be clipped, and the clipper's noperspective
/// interpolation (on lavapipe: NaNs from 2× the image out, measured) or f32
/// extrapolation from vertex values that dwarf the pixel's lose the segment.
/// Such cells — in views zoomed in, or very close to a perspective eye — are
/// drawn by the near pass, which gathers the planes; a framed mesh has none.
pub const INTERPOLATION_GUARD_NDC: f64 = 1.0;

/// Which pass draws a cell in a frame.
#[derive(Clone, Copy, PartialEq, Eq)]
enum CellPass {
    /// Front faces, the terms interpolated or gathered as asked.
    Main,
    /// The near pass: the cell straddles the near plane.
    NearCut,
    /// The near pass: a vertex projects outside the image (interpolated terms).
    Outside,
}

/// Runs `(first, count)` of the slots whose flag is set.
fn runs(flags: impl Iterator<Item = bool>) -> Vec<(u32, u32)> {
    let mut out: Vec<(u32, u32)> = Vec::new();
    for (k, _) in flags.enumerate().filter(|&(_, f)| f) {
        match out.last_mut() {
            Some(r) if r.0 + r.1 == k as u32 => r.1 += 1,
            _ => out.push((k as u32, 1)),
        }
    }
    out
}

/// Near-plane depth of perspective views, as a fraction of the bounding radius.
pub const PERSPECTIVE_NEAR: f64 = 1e-4;
/// The closed-form integration's variant: its TF's point count is a
/// compile-time constant (the loops over the pieces unroll).
pub fn analytic_defines(prep: &Prepared) -> [(String, String); 2] {
    [
        ("INTEGRATION_ANALYTIC".into(), "1".into()),
        ("TF_POINTS".into(), prep.tf.points.len().max(1).to_string()),
    ]
}

/// The most TF points the analytic integration's uniform block holds.
pub const MAX_TF_POINTS: usize = 256;
/// The most isovalues the uniform block holds.
pub const MAX_ISOVALUES: usize = 64;

/// Push constants, mirrored by `Push` in glsl/modern_common.glsl: the camera
/// frame of GUIDE.md §3 relative to the layout origin, each axis with the
/// view's clip scale or a depth in w — the eye E with the near-plane depth, u
/// with sx, v with sy, w (the camera looks along −w) with the far-plane depth;
/// then the table coordinates (scalar a, b; length a, b), `misc`: output
/// scale, density k, image width and height; and the depth cue.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub(super) struct Push {
    frame: [[f32; 4]; 4],
    coords: [f32; 4],
    /// x: output scale; y: density; z, w: image width and height.
    pub(super) misc: [f32; 4],
    /// x: the depth cue C; y: the first cell of the planes binding (u32 bits);
    /// z: the image's extent (width plus height, world units; per unit of view
    /// depth for perspective).
    pub(super) cue: [f32; 4],
}

/// The per-scene constants (std140), mirrored by `SceneConstants` in
/// glsl/modern_common.glsl: values, never `#define`s.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Constants {
    /// The reference's tie-break direction for rays in a shared face (xyz).
    tie_break: [f32; 4],
    /// x: clip planes; z: isovalues (y unused: the TF's point count is compiled in).
    counts: [u32; 4],
    /// Clip planes relative to the layout origin, unit normals.
    clip: [[f32; 4]; crate::knobs::MAX_CLIP_PLANES],
    /// TF positions, four to a vec4.
    tf_s: [[f32; 4]; MAX_TF_POINTS / 4],
    /// TF colours (r, g, b, a).
    tf_c: [[f32; 4]; MAX_TF_POINTS],
    /// Isovalues and their material colours.
    iso: [[f32; 4]; MAX_ISOVALUES],
    lighting: Lighting,
}

/// The host's layouts of the modern shaders' blocks: `Push` and `Constants`
/// (glsl/modern_common.glsl).
pub(super) fn layouts() -> Vec<super::common::BlockLayout> {
    use super::common::BlockLayout;
    use std::mem::offset_of;
    vec![
        BlockLayout::new(&["modern.vert", "modern.frag"], "Push", push_offsets()),
        BlockLayout::new(
            &["modern.vert", "modern.frag", "compute.comp"],
            "Constants",
            [
                offset_of!(Constants, tie_break),
                offset_of!(Constants, counts),
                offset_of!(Constants, clip),
                offset_of!(Constants, tf_s),
                offset_of!(Constants, tf_c),
                offset_of!(Constants, iso),
                offset_of!(Constants, lighting),
            ],
        ),
    ]
}

/// The members of `Push` in order: the frame's four rows (eye_near, u_sx, v_sy,
/// w_far), coords, misc, cue.
pub(super) fn push_offsets() -> Vec<usize> {
    use std::mem::offset_of;
    let frame = offset_of!(Push, frame);
    let row = std::mem::size_of::<[f32; 4]>();
    (0..4)
        .map(|i| frame + i * row)
        .chain([
            offset_of!(Push, coords),
            offset_of!(Push, misc),
            offset_of!(Push, cue),
        ])
        .collect()
}

/// Whether a pass draws each cell's footprint hull (two triangles, the hull
/// pattern) instead of its faces: the orthographic main pass, but for
/// isosurfaces. Fewer triangles, the same pixels each covered once
/// (docs/results.md measures it). The hull's triangles round the interpolated
/// terms differently from the faces': perspective close-ups measured above the
/// closed-form bound, and isosurfaces on shared faces flipped a tie
/// (docs/modern.md), so those keep the faces.
fn draws_hull(model: Model, perspective: bool, near_pass: bool) -> bool {
    !perspective && !near_pass && !model.spec().isosurfaces
}

pub struct ModernRenderer<'g> {
    gpu: &'g Gpu,
    buffer: gpu::Buffer,
    /// (offset, size) of the points, tets, planes, linear arrays and constants.
    ranges: Vec<(u64, u64)>,
    table: Option<Texture>,
    target: Target,
    /// Byte offset of the strip's u16 index pattern (`layout::strip_indices`).
    strips: u64,
    /// Byte offset of the hull pattern (`layout::hull_indices`).
    hulls: u64,
    /// Pipelines by (perspective, near pass, planes chunk).
    pipelines: HashMap<(bool, bool, u32), gpu::Pipeline>,
    /// Cells per planes chunk, and the chunks (1 where every plane fits one binding).
    chunk: u32,
    chunks: u32,
    /// Bytes a cell in the planes array (64, or 128 in cell records).
    cell_bytes: u64,
    defines: Vec<(String, String)>,
    model: Model,
    density: f64,
    origin: DVec3,
    coords: [f64; 4],
    scales: Scales,
    sphere: Sphere,
    /// For choosing the cells the near plane cuts: drawn tets' vertex indices and points.
    tets_cpu: Vec<[u32; 4]>,
    points: &'g [DVec3],
    stats: GpuStats,
    /// Cells drawn by the near-plane pass in the last frame.
    pub near_cells: usize,
    /// CPU time of the last frame's split of the cells between the passes
    /// (ms), where the mesh reaches the near plane or far outside the image.
    near_split_ms: Option<f64>,
    /// The compute path's pass over a list of cells (projection, pipeline).
    listed: Option<(bool, gpu::Pipeline)>,
    /// The knobs as given (the segment's source resolved is `segment`).
    knobs: Knobs,
    /// Where the main pass gets Eq. 3's terms, and why the projection chose
    /// it, where `--segment` was not given.
    segment: (Segment, Option<&'static str>),
    integration: Integration,
    /// Sorted volume: the visibility order and its range in the buffer (bound after the data and the table).
    ordering: Option<(Ordering, (u64, u64))>,
    depth_cue: f64,
}

/// The per-scene constants of a scene (clip planes relative to `origin`).
fn constants(
    scene: &Scene,
    prep: &Prepared,
    origin: DVec3,
    integration: Integration,
) -> Result<Constants> {
    let mut c = Constants::zeroed();
    let tb = crate::reference::TIE_BREAK;
    c.tie_break = [tb.x as f32, tb.y as f32, tb.z as f32, 0.0];
    let clip = &scene.knobs.clip;
    for (dst, p) in c.clip.iter_mut().zip(clip) {
        // Relative to the layout origin: A·(x' + o) + D = A·x' + (A·o + D).
        let a = DVec3::new(p[0], p[1], p[2]);
        let len = a.length().max(1e-300);
        let d = a.dot(origin) + p[3];
        *dst = [p[0] / len, p[1] / len, p[2] / len, d / len].map(|x| x as f32);
    }
    let tf = &prep.tf.points;
    if integration == Integration::Analytic {
        if tf.len() > MAX_TF_POINTS {
            return Err(Error::usage(format!(
                "--integration analytic holds at most {MAX_TF_POINTS} transfer-function points, this one has {}; use --integration table",
                tf.len()
            )));
        }
        for (i, (s, col)) in tf.iter().enumerate() {
            c.tf_s[i / 4][i % 4] = *s as f32;
            c.tf_c[i] = col.map(|x| x as f32);
        }
    }
    // Isovalues and lights only where the model draws them.
    let iso: &[_] = if scene.model.spec().isosurfaces {
        &scene.isovalues
    } else {
        &[]
    };
    if iso.len() > MAX_ISOVALUES {
        return Err(Error::usage(format!(
            "--iso: the modern path takes at most {MAX_ISOVALUES} isovalues, {} given",
            iso.len()
        )));
    }
    for (dst, v) in c.iso.iter_mut().zip(iso) {
        *dst = [v.value, v.color[0], v.color[1], v.color[2]].map(|x| x as f32);
    }
    if scene.model.spec().isosurfaces {
        c.lighting = Lighting::of(scene)?;
    }
    c.counts = [clip.len() as u32, 0, iso.len() as u32, 0];
    Ok(c)
}

impl<'g> ModernRenderer<'g> {
    pub fn new(gpu: &'g Gpu, scene: &Scene, prep: &'g Prepared) -> Result<ModernRenderer<'g>> {
        let (model, density) = (scene.model, scene.density);
        // The segment's terms as given, or as the projection chooses them.
        let segment = scene.knobs.segment_for(!prep.camera.is_ortho());
        let knobs = &Knobs {
            segment: Some(segment.0),
            ..scene.knobs.clone()
        };
        check_model("modern", model)?;
        let integration = knobs.integration.unwrap_or(Integration::Table);
        if !model.spec().analytic && integration == Integration::Analytic {
            return Err(Error::usage(format!(
                "--integration analytic: the {} model's in-segment attenuation has no closed form here; use --integration table (its 3D table is exact to the texel)",
                model.name()
            )));
        }
        let _step = crate::progress::step("building the modern per-tet arrays");
        let t0 = Instant::now();
        let scalar = if model.uses_scalar() {
            prep.scalar.as_deref()
        } else {
            None
        };
        // Sorted scenes read each cell from one record (layout/modern.rs),
        // where one storage binding holds every cell's (the order spans them
        // all); else from the plain arrays, as unsorted scenes do.
        let max = gpu.caps.limits.max_storage_buffer_range as u64;
        let records = model.needs_order() && prep.mesh.tets.len() as u64 * 128 <= max;
        let lay = layout::build(&prep.mesh, scalar, records)?;
        let cell_bytes = 16 * lay.plane_stride as u64;
        let consts = constants(scene, prep, lay.origin, integration)?;
        let layout_cpu_ms = t0.elapsed().as_secs_f64() * 1e3;
        // Bindings 0–4 (glsl/modern_common.glsl): points, tets, planes, the
        // constants, and the linear fields where the model uses a scalar.
        let mut parts: Vec<&[u8]> = vec![
            &lay.points,
            &lay.tets,
            &lay.planes,
            bytemuck::bytes_of(&consts),
        ];
        if !lay.linear.is_empty() {
            parts.push(&lay.linear);
        }
        // Sorted volume: room for the frame's order (a cell id per drawn slot).
        let ordering = Ordering::of_scene(scene, &prep.mesh, &gpu.info.device_type)?;
        let order_room = match &ordering {
            Some(_) => vec![0u8; lay.drawn.len() * 4],
            None => Vec::new(),
        };
        let scratch = match &ordering {
            Some(o) if o.on_gpu => vec![0u8; gpu_sort::scratch_bytes(lay.drawn.len()) as usize],
            _ => Vec::new(),
        };
        // The device sort's pairs first, then the order (the last part).
        if !scratch.is_empty() {
            parts.push(&scratch);
        }
        if ordering.is_some() {
            parts.push(&order_room);
        }
        // Last, the index patterns, the strips' then the hulls' (drawn from, never bound).
        let mut pattern = layout::strip_indices();
        let hull_at = pattern.len() as u64;
        pattern.extend(layout::hull_indices());
        parts.push(&pattern);
        // Each array is one storage binding: one that cannot be bound is refused
        // before anything is uploaded — except the planes (64 bytes a tet), bound
        // a chunk of cells at a time, each chunk drawn with its own binding.
        let chunk = planes_chunk(
            max,
            gpu.caps.limits.min_storage_buffer_offset_alignment,
            cell_bytes,
        );
        let chunks = (lay.drawn.len() as u64).div_ceil(chunk as u64) as u32;
        if chunks > 1 && ordering.is_some() {
            return Err(Error::limit(
                "the sorted cells' planes (the visibility order spans every chunk of them)",
                "maxStorageBufferRange",
                lay.planes.len() as u64,
                cell_bytes * chunk as u64,
            ));
        }
        if let Some((i, p)) = parts
            .iter()
            .enumerate()
            .find(|&(i, p)| i != 2 && p.len() as u64 > max)
        {
            return Err(Error::limit(
                format!("storage binding {i}"),
                "maxStorageBufferRange",
                p.len() as u64,
                max,
            ));
        }
        let (buffer, offsets, upload_ms) = gpu.upload_parts(
            &parts,
            gpu::BufferUsage::Storage,
            knobs.memory,
            "modern per-tet arrays",
        )?;
        let mut ranges: Vec<(u64, u64)> = offsets
            .iter()
            .zip(&parts)
            .map(|(&o, p)| (o, p.len() as u64))
            .collect();
        let strips = ranges
            .pop()
            .ok_or_else(|| Error::Device("no strip pattern range".into()))?
            .0;
        let mut ordering = match ordering {
            Some(o) => ranges.pop().map(|r| (o, r)),
            None => None,
        };
        let scratch_range = (!scratch.is_empty()).then(|| ranges.pop()).flatten();
        if let (Some((o, order_range)), Some(pairs)) = (ordering.as_mut(), scratch_range) {
            let storage = |(offset, range): (u64, u64)| Binding::Storage {
                buffer: &buffer,
                offset,
                range,
            };
            o.device_sort = Some(gpu_sort::GpuSort::new(
                gpu,
                gpu_sort::KeySource::ModernPointsTets(storage(ranges[0]), storage(ranges[1])),
                &buffer,
                pairs,
                *order_range,
                lay.drawn.len(),
                1,
            )?);
        }
        drop(order_room);
        drop(scratch);
        let tets_cpu: Vec<[u32; 4]> = lay
            .drawn
            .iter()
            .map(|&t| prep.mesh.tets[t as usize])
            .collect();
        let stats = GpuStats {
            tets: lay.drawn.len(),
            bytes_per_tet: lay.bytes_per_tet(),
            buffer_bytes: lay.bytes() as u64,
            upload_ms,
            build_ms: 0.0,
            layout_cpu_ms,
            tables_cpu_ms: 0.0,
        };
        let origin = lay.origin;
        drop(lay);

        // Isosurfaces need no table: the crossing is exact per fragment.
        let table = if integration == Integration::Table && !model.spec().isosurfaces {
            Some(table_texture(gpu, scene, prep)?)
        } else {
            None
        };
        let sphere = Sphere::of_bounds(prep.mesh.bounds());
        let table_scale = table.as_ref().map(|t| t.scale).unwrap_or(1.0);
        let scales = Scales::new(scene, &prep.tf, &sphere, table_scale);
        let coords = table.as_ref().map(|t| t.coords).unwrap_or([0.0; 4]);
        let target = color_target(gpu, scene)?;

        // Variants only: the model, the integration, whether clip planes exist.
        let mut defines = vec![glsl::model_define(model)];
        if integration == Integration::Analytic {
            defines.extend(analytic_defines(prep));
        }
        if !knobs.clip.is_empty() {
            defines.push(("CLIP".into(), "1".into()));
        }
        if ordering.is_some() {
            defines.push(("ORDERED".into(), "1".into()));
        }
        if cell_bytes != 64 {
            defines.push(("CELL_RECORD".into(), "1".into()));
            defines.push(("PLANE_STRIDE".into(), format!("{}u", cell_bytes / 16)));
        }
        if scene.depth_cue > 0.0 {
            defines.push(("DEPTH_CUE".into(), "1".into()));
        }
        defines.extend(Probe::define_for(knobs.probe, "modern", model, knobs)?);
        let (table_tex, table_gpu_ms, table_cpu_ms) = match table {
            Some(t) => (t.texture, t.gpu_ms, t.cpu_ms),
            None => (None, 0.0, 0.0),
        };
        Ok(ModernRenderer {
            gpu,
            buffer,
            ranges,
            table: table_tex,
            target,
            strips,
            hulls: strips + hull_at,
            pipelines: HashMap::new(),
            chunk,
            chunks,
            cell_bytes,
            defines,
            model,
            density,
            origin,
            coords,
            scales,
            sphere,
            tets_cpu,
            points: &prep.mesh.points,
            stats: GpuStats {
                build_ms: table_gpu_ms,
                tables_cpu_ms: table_cpu_ms,
                ..stats
            },
            near_cells: 0,
            near_split_ms: None,
            listed: None,
            knobs: scene.knobs.clone(),
            segment,
            integration,
            ordering,
            depth_cue: scene.depth_cue,
        })
    }

    /// What a report should say about this configuration and the last frame.
    fn notes(&self) -> Vec<String> {
        let mut v = vec![format!(
            "modern: segment terms {}{}, integration {}, {} clip planes, framebuffer {}",
            self.segment.0.name(),
            self.segment
                .1
                .map(|w| format!(" ({w})"))
                .unwrap_or_default(),
            self.integration.name(),
            self.knobs.clip.len(),
            self.knobs.framebuffer.name()
        )];
        if self.model.spec().isosurfaces {
            v.push("iso: the exact first crossing per fragment, no table".into());
        } else if self.integration == Integration::Table {
            v.extend(super::common::table_note(self.model, &self.knobs));
        }
        if let Some((o, _)) = &self.ordering {
            v.extend(o.notes());
            v.push(if self.cell_bytes == 128 {
                "cell records: each cell's planes, vertices and field in one 128-byte record (read in the visibility order)".into()
            } else {
                "no cell records: one storage binding cannot hold 128 bytes a cell for every cell; the cells' indices, points, planes and field are read from their arrays".into()
            });
        }
        if self.depth_cue > 0.0 {
            v.push(format!(
                "depth cue {}: per segment, {}",
                self.depth_cue,
                match self.model.spec().cue {
                    Cue::InTable =>
                        "the table holds exp(−C·x) along the segment, weighted at the entry: exact",
                    Cue::Exact => "exact",
                    Cue::AtEntry =>
                        "weighted at the entry (an upper bound; docs/results.md measures it)",
                    Cue::AtMidpoint => "weighted at the midpoint (docs/results.md measures it)",
                }
            ));
        }
        if self.near_cells > 0 {
            v.push(format!(
                "{} cells cut by the near plane or projecting far outside the image drawn by the near pass (back faces, gathered planes, from the ray origin)",
                self.near_cells
            ));
        }
        v
    }

    /// The pipeline for a projection and pass, compiled on first use.
    fn pipeline(&mut self, perspective: bool, near_pass: bool, chunk: u32) -> Result<()> {
        if self
            .pipelines
            .contains_key(&(perspective, near_pass, chunk))
        {
            return Ok(());
        }
        // Bindings 0–4: points, tets, planes (storage), the constants (uniform),
        // the linear fields (storage); 5: the table; then the order.
        let order = self
            .ordering
            .as_ref()
            .map(|(_, (offset, range))| (&self.buffer, (*offset, *range)));
        let p = self.strip_pipeline(perspective, near_pass, true, chunk, order)?;
        self.pipelines.insert((perspective, near_pass, chunk), p);
        Ok(())
    }

    /// A pipeline drawing tets as strips: main pass (back faces culled, or the
    /// footprint hulls, nothing culled: `draws_hull`) or the near-plane pass
    /// (front faces culled), over planes chunk `chunk`, with the
    /// cells read through `order` (a buffer range of cell ids) where given;
    /// `indexed`: the strips (or hulls) are drawn through the index pattern
    /// (vertex id `4·slot + corner`), else as 8 vertices a slot (6 for a hull).
    fn strip_pipeline(
        &self,
        perspective: bool,
        near_pass: bool,
        indexed: bool,
        chunk: u32,
        order: Option<(&gpu::Buffer, (u64, u64))>,
    ) -> Result<gpu::Pipeline> {
        let mut defines = self.defines.clone();
        if perspective {
            defines.push(("PERSPECTIVE".into(), "1".into()));
        }
        // The main pass takes Eq. 3's terms interpolated where asked; the near
        // pass always gathers them (its cells reach behind the eye or outside
        // the image, where the interpolated terms are not to be trusted).
        if !near_pass && self.interpolated() {
            defines.push(("SEGMENT_INTERPOLATED".into(), "1".into()));
        }
        let hull = draws_hull(self.model, perspective, near_pass);
        if hull {
            defines.push(("HULL".into(), "1".into()));
        }
        if indexed {
            defines.push(("STRIP_INDEXED".into(), "1".into()));
        }
        if order.is_some() && !defines.iter().any(|d| d.0 == "ORDERED") {
            defines.push(("ORDERED".into(), "1".into()));
        }
        let mut b = self.chunk_bindings(chunk);
        defines.push(("ORDER_BINDING".into(), b.kinds.len().to_string()));
        let (vert, frag) = glsl::compile_pair("modern", &defines)?;
        if let Some((buffer, (offset, range))) = order {
            b.push(Binding::Storage {
                buffer,
                offset,
                range,
            });
        }
        let desc = PipelineDesc {
            cull: if near_pass {
                Cull::Front
            } else if hull {
                Cull::None
            } else {
                Cull::Back
            },
            strip: !hull,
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

    /// The push constants of a view (the camera frame with its near and far
    /// depths, table coordinates, scales, depth cue) and the near depth.
    pub(super) fn push_for(&self, view: &crate::camera::View) -> (Push, f64) {
        let (w, h) = (view.width, view.height);
        let f = view.frame;
        let near_min = if view.is_ortho() {
            0.0
        } else {
            PERSPECTIVE_NEAR * self.sphere.radius
        };
        let (near, far) = self.sphere.depth_range(&f, near_min);
        let [sx, sy] = view.scale;
        let eye = f.eye - self.origin;
        let f32x4 = |v: [f64; 4]| v.map(|x| x as f32);
        let push = Push {
            frame: [
                f32x4([eye.x, eye.y, eye.z, near]),
                f32x4([f.u.x, f.u.y, f.u.z, sx]),
                f32x4([f.v.x, f.v.y, f.v.z, sy]),
                f32x4([f.w.x, f.w.y, f.w.z, far]),
            ],
            coords: f32x4(self.coords),
            misc: f32x4([self.scales.out_scale(), self.density, w as f64, h as f64]),
            // z: the image's width plus height in world units (orthographic) or
            // per unit of view depth (perspective): image_extent in GLSL.
            cue: f32x4([self.depth_cue, 0.0, 2.0 / sx + 2.0 / sy, 0.0]),
        };
        (push, near)
    }

    /// The table's storage scale (values come out of it multiplied by this).
    pub(super) fn table_scale(&self) -> f64 {
        self.scales.table
    }

    /// Draws the cells listed in `ids` (a cell id per strip slot) with the
    /// count in the indirect arguments at `args` — both written on the device
    /// (the compute path's large cells); returns the GPU ms. The pipeline (the
    /// main pass, reading the list after the data and the table) is made on first use.
    pub(super) fn draw_listed(
        &mut self,
        camera: &Camera,
        list: &gpu::Buffer,
        ids: (u64, u64),
        args: u64,
    ) -> Result<f64> {
        let view = camera.view(self.target.width as usize, self.target.height as usize)?;
        let persp = !view.is_ortho();
        if self.listed.is_none() {
            let p = self.strip_pipeline(persp, false, false, 0, Some((list, ids)))?;
            self.listed = Some((persp, p));
        }
        let (push, _) = self.push_for(&view);
        let Some((was_persp, pipeline)) = &self.listed else {
            return Err(Error::Device("no listed pipeline".into()));
        };
        if *was_persp != persp {
            return Err(Error::usage(
                "the projection changed after the path was built; build it again",
            ));
        }
        let draw = Draw {
            pipeline,
            vertex_buffers: &[],
            call: DrawCall::Indirect {
                args: list,
                offset: args,
                draws: 1,
            },
            push: bytemuck::bytes_of(&push),
        };
        self.gpu.draw(&self.target, clear_for(self.model), &[draw])
    }

    /// The target `draw_listed` draws into.
    pub(super) fn listed_target(&self) -> &Target {
        &self.target
    }

    /// The multipliers that turn `listed_target`'s texels into the model's
    /// values (its read-back's scales, which are linear for every model the
    /// compute path rasters).
    pub(super) fn listed_scale(&self) -> [f32; 4] {
        self.scales.to_values(self.model, vec![[1.0; 4]], 1, 1).data[0]
    }

    /// Vertices a listed cell takes in `draw_listed`'s draw (its hull's 6 or
    /// its strip's 8), for the device to write the draw's vertex count.
    pub(super) fn listed_vertices(&self, perspective: bool) -> u32 {
        if draws_hull(self.model, perspective, false) {
            HULL_INDICES_PER_TET as u32
        } else {
            STRIP_VERTICES_PER_TET as u32
        }
    }

    /// The chunks of the planes: cells per chunk and how many.
    pub(super) fn chunking(&self) -> (u32, u32) {
        (self.chunk, self.chunks)
    }

    /// Bindings 0–5: the storage ranges (the constants as a uniform) and the
    /// table, with the planes of chunk `chunk` only (cells `chunk·C …`, C cells a chunk).
    pub(super) fn chunk_bindings(&self, chunk: u32) -> Bindings<'_> {
        let mut b = Bindings::default();
        for (i, &(offset, range)) in self.ranges.iter().enumerate() {
            let buffer = &self.buffer;
            let (offset, range) = if i == 2 {
                let per = self.cell_bytes * self.chunk as u64;
                let start = per * chunk as u64;
                (offset + start, per.min(range - start))
            } else {
                (offset, range)
            };
            b.push(if i == 3 {
                Binding::Uniform {
                    buffer,
                    offset,
                    range,
                }
            } else {
                Binding::Storage {
                    buffer,
                    offset,
                    range,
                }
            });
        }
        b.table(self.table.as_ref());
        b
    }

    /// Whether the main pass interpolates Eq. 3's terms.
    fn interpolated(&self) -> bool {
        self.segment.0 == Segment::Interpolated
    }

    /// Which pass draws drawn cell `i` at view depth `near`.
    fn cell_pass(&self, view: &crate::camera::View, near: f64, i: usize) -> CellPass {
        let z = self.tets_cpu[i].map(|v| view.depth(self.points[v as usize]));
        let lo = z.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = z.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if hi < near {
            CellPass::Main // wholly before the near plane: clipped away by either pass
        } else if lo < near {
            CellPass::NearCut
        } else if self.interpolated()
            && self.tets_cpu[i].iter().any(|&v| {
                let [a, b] = view.ndc(self.points[v as usize]);
                a.abs().max(b.abs()) > INTERPOLATION_GUARD_NDC
            })
        {
            CellPass::Outside
        } else {
            CellPass::Main
        }
    }

    /// The pass of every drawn cell at view depth `near`, or `None` where the
    /// main pass draws them all (the bounding sphere lies beyond the near plane
    /// and, with interpolated terms, inside the image).
    fn cell_passes(&mut self, view: &crate::camera::View, near: f64) -> Option<Vec<CellPass>> {
        let (c, r) = (self.sphere.centre, self.sphere.radius);
        let reaches = view.depth(c) - r <= near
            || (self.interpolated() && view.ndc_bound(c, r) > INTERPOLATION_GUARD_NDC);
        let t0 = Instant::now();
        let passes = reaches.then(|| {
            (0..self.tets_cpu.len())
                .map(|i| self.cell_pass(view, near, i))
                .collect()
        });
        self.near_split_ms = passes.as_ref().map(|_| t0.elapsed().as_secs_f64() * 1e3);
        passes
    }

    /// Sorted volume: the frame's order written into the buffer, the cells cut
    /// by the near plane moved to the end in their order (nothing the main pass
    /// draws can lie in front of them along a ray they cover); cells the near
    /// pass draws for the interpolation guard keep their place. Returns the
    /// runs of slots the near pass draws.
    fn write_order(
        &mut self,
        camera: &Camera,
        view: &crate::camera::View,
        near: f64,
    ) -> Result<Vec<(u32, u32)>> {
        let passes = self.cell_passes(view, near);
        let Some((ord, _)) = &mut self.ordering else {
            return Ok(Vec::new());
        };
        // The device sorts unless some cells are the near pass's (their split
        // off the order is made on the CPU).
        let allowed = match passes {
            Some(_) => Err("cells may be cut by the near plane or project far outside the image"),
            None => Ok(()),
        };
        if ord.run_on_device(self.gpu, view, self.origin, allowed)? {
            return Ok(Vec::new());
        }
        let mut order = ord.order(camera, view);
        let t0 = Instant::now();
        let near_slots = match &passes {
            Some(p) => {
                let (main, cut): (Vec<u32>, Vec<u32>) = order
                    .into_iter()
                    .partition(|&c| p[c as usize] != CellPass::NearCut);
                order = main;
                order.extend(cut);
                runs(order.iter().map(|&c| p[c as usize] != CellPass::Main))
            }
            None => Vec::new(),
        };
        let Some((ord, (offset, _))) = &mut self.ordering else {
            return Ok(Vec::new());
        };
        let gpu_ms =
            self.gpu
                .write_buffer(&mut self.buffer, *offset, bytemuck::cast_slice(&order))?;
        ord.wrote(t0, gpu_ms);
        Ok(near_slots)
    }
}

impl RenderPath for ModernRenderer<'_> {
    fn draw(&mut self, camera: &Camera) -> Result<f64> {
        let (w, h) = (self.target.width as usize, self.target.height as usize);
        let view = camera.view(w, h)?;
        let persp = !view.is_ortho();
        let (push, near) = self.push_for(&view);
        let near_ranges = match self.ordering {
            Some(_) => self.write_order(camera, &view, near)?,
            None => self
                .cell_passes(&view, near)
                .map(|p| runs(p.iter().map(|&c| c != CellPass::Main)))
                .unwrap_or_default(),
        };
        self.near_cells = near_ranges.iter().map(|r| r.1 as usize).sum();
        for c in 0..self.chunks {
            self.pipeline(persp, false, c)?;
            if !near_ranges.is_empty() {
                self.pipeline(persp, true, c)?;
            }
        }
        // Per chunk of planes, the push constants name its first cell.
        let pushes: Vec<Push> = (0..self.chunks)
            .map(|c| {
                let mut p = push;
                p.cue[1] = f32::from_bits(c * self.chunk);
                p
            })
            .collect();
        let chunk = self.chunk;
        // A range of slots split at the chunks' bounds and into batches of the
        // index pattern: (chunk, first, count), one draw each.
        let split = |first: u32, count: u32| {
            let mut out = Vec::new();
            let (mut a, end) = (first, first + count);
            while a < end {
                let c = a / chunk;
                let b = end.min((c + 1) * chunk).min(a + STRIP_BATCH);
                out.push((c, a, b - a));
                a = b;
            }
            out
        };
        // The near pass's cells (cut by the near plane, or beyond the
        // interpolation guard) are drawn only by it (back faces, gathered
        // planes, the segment starting at the ray origin or at its true entry);
        // every other cell by the main pass: each cell is counted exactly once,
        // and the runs are drawn in slot order (the visibility order, sorted).
        // Through the index pattern, a batch of cells a draw.
        let (buffer, strips, hulls, model) = (&self.buffer, self.strips, self.hulls, self.model);
        let strip = |near: bool, first: u32, count: u32| {
            let (offset, per_cell) = if draws_hull(model, persp, near) {
                (hulls, HULL_INDICES_PER_TET)
            } else {
                (strips, STRIP_VERTICES_PER_TET)
            };
            DrawCall::Indexed {
                indices: buffer,
                offset,
                short: true,
                count: count * per_cell as u32,
                first: 0,
                vertex_offset: (4 * first) as i32,
                instances: 1,
            }
        };
        let mut draws = Vec::with_capacity(2 * near_ranges.len() + 1);
        let mut next = 0u32;
        let mut add = |near: bool, first: u32, count: u32| -> Result<()> {
            for (c, a, n) in split(first, count) {
                let pipeline = self
                    .pipelines
                    .get(&(persp, near, c))
                    .ok_or_else(|| Error::Device("no modern pipeline for a chunk".into()))?;
                draws.push(Draw {
                    pipeline,
                    vertex_buffers: &[],
                    call: strip(near, a, n),
                    push: bytemuck::bytes_of(&pushes[c as usize]),
                });
            }
            Ok(())
        };
        for &(first, count) in near_ranges
            .iter()
            .chain(std::iter::once(&(self.stats.tets as u32, 0)))
        {
            if first > next {
                add(false, next, first - next)?;
            }
            if count > 0 {
                add(true, first, count)?;
            }
            next = first + count;
        }
        // The next frame's sort, where it is planned, while this one draws.
        let next = self
            .ordering
            .take_planned()
            .and_then(|c| c.view(w, h).ok().map(|v| (c, v)));
        let draw = || self.gpu.draw(&self.target, clear_for(self.model), &draws);
        let (ms, ahead) = self.ordering.alongside(next, draw);
        self.ordering.keep_ahead(ahead);
        ms
    }

    fn read(&mut self) -> Result<(Image, f64)> {
        read_values(self.gpu, &mut self.target, &self.scales, self.model)
    }

    fn frame_passes(&self) -> Vec<super::Pass> {
        let mut v = self.ordering.passes();
        v.extend(
            self.near_split_ms
                .map(|ms| super::Pass::new("near_split", ms, false)),
        );
        v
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
        let what = match change {
            Retune::Sort(sort) => self.ordering.retune_sort(*sort)?,
            Retune::MinTexture(_) => "nothing (the modern path has no minimum texture)".into(),
            Retune::Isovalues => {
                // The isovalues are values in the constants block: rewritten in place.
                let c = constants(scene, prep, self.origin, self.integration)?;
                let at = self.ranges[3].0;
                self.gpu
                    .write_buffer(&mut self.buffer, at, bytemuck::bytes_of(&c))?;
                "the constants block (no pipeline, no table)".into()
            }
        };
        Ok(Some(what))
    }

    fn stats(&self) -> PathStats {
        self.stats
            .path_stats(self.gpu, &self.buffer, self.knobs.memory, self.notes())
    }
}
