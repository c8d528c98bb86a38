//! The tet data every per-fragment path reads (the modern path's raster passes
//! and the compute path's kernels): the per-tet arrays of `layout::modern` in
//! one buffer, bound a chunk of planes at a time; the per-scene constants; the
//! pre-integration table and the storage scales; the push constants of a view;
//! the visibility order where the model needs one; the shader variant's
//! defines the data decides. No pass is drawn here.

use super::cell_texels::CellReading;
use super::common::{table_texture, Bindings, GpuStats, Lighting, Scales, Sphere};
use super::hull_corners::HullCornerRoom;
use super::ordering::Ordering;
use super::tet_chunks::{self, Addresses, Bound, Chunking, Extra};
use super::{glsl, PathStats, Prepared};
use crate::error::{Error, Result};
use crate::gpu::{self, Binding, Gpu, Texture};
use crate::knobs::{Integration, Knobs, Probe, Segment};
use crate::layout::modern as layout;
use crate::optics::{Cue, Model};
use crate::scene::Scene;
use bytemuck::{Pod, Zeroable};
use glam::DVec3;
use std::time::Instant;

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
pub struct Push {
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
    addresses: Addresses,
}

/// The host's layouts of the modern shaders' blocks: `Push` and `Constants`
/// (glsl/modern_common.glsl).
pub fn layouts() -> Vec<super::common::BlockLayout> {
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
                offset_of!(Constants, addresses),
                offset_of!(Constants, addresses) + offset_of!(Addresses, order),
            ],
        ),
    ]
}

/// The members of `Push` in order: the frame's four rows (eye_near, u_sx, v_sy,
/// w_far), coords, misc, cue.
pub fn push_offsets() -> Vec<usize> {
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

/// The per-scene constants of a scene (clip planes relative to `origin`), with
/// the arrays' device `addresses`.
fn constants(
    scene: &Scene,
    prep: &Prepared,
    origin: DVec3,
    integration: Integration,
    addresses: &Addresses,
) -> Result<Constants> {
    let mut c = Constants::zeroed();
    c.addresses = *addresses;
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

/// The defines of passes that read the cells by address, `by_address` cells a
/// chunk (glsl/modern_common.glsl's `CELLS_BY_ADDRESS`); none where they do not.
pub fn address_defines(by_address: Option<u32>) -> Vec<(String, String)> {
    by_address.map_or(Vec::new(), |cells| {
        vec![
            ("CELLS_BY_ADDRESS".into(), "1".into()),
            ("CHUNK_CELLS".into(), format!("{cells}u")),
        ]
    })
}

/// The variant's defines the data decides: the model, the integration, clip
/// planes, the order, the cells read by address (`by_address`: cells a chunk),
/// cell records, the depth cue, a probe.
fn variant_defines(
    scene: &Scene,
    prep: &Prepared,
    knobs: &Knobs,
    (ordered, by_address): (bool, Option<u32>),
    cell_bytes: u64,
) -> Result<Vec<(String, String)>> {
    let model = scene.model;
    let mut defines = vec![glsl::model_define(model)];
    if knobs.integration == Some(Integration::Analytic) {
        defines.extend(analytic_defines(prep));
    }
    if !knobs.clip.is_empty() {
        defines.push(("CLIP".into(), "1".into()));
    }
    if ordered {
        defines.push(("ORDERED".into(), "1".into()));
    }
    defines.extend(address_defines(by_address));
    if cell_bytes != 64 {
        defines.push(("CELL_RECORD".into(), "1".into()));
        defines.push(("PLANE_STRIDE".into(), format!("{}u", cell_bytes / 16)));
    }
    if scene.depth_cue > 0.0 {
        defines.push(("DEPTH_CUE".into(), "1".into()));
    }
    defines.extend(Probe::define_for(knobs.probe, "modern", model, knobs)?);
    Ok(defines)
}

/// The per-cell arrays of a scene (layout/modern.rs). Sorted scenes read each
/// cell from one record, where one storage binding holds every cell's or the
/// records are read by address (the order spans them all); else from the plain
/// arrays, as unsorted scenes do.
fn layout_of<'p>(gpu: &Gpu, model: Model, prep: &'p Prepared) -> Result<layout::ModernLayout<'p>> {
    let _step = crate::progress::step("building the modern per-tet arrays");
    let scalar = prep.scalar.as_deref().filter(|_| model.uses_scalar());
    let max = gpu.caps.limits.max_storage_buffer_range as u64;
    let fits = |bytes: u64| bytes <= max.min(gpu.caps.max_allocation);
    let records = model.needs_order()
        && (fits(prep.mesh.tets.len() as u64 * 128) || gpu.caps.buffer_device_address);
    layout::build(&prep.mesh, scalar, records)
}

/// The layout with its points and vertex indices where a pass reads them: the
/// compute path's footprints (`footprints`), the device sort's keys, and the
/// passes without cell records. Cell records sorted on the CPU and drawn by
/// the raster passes read neither ([`layout::ModernLayout::unindexed`]).
fn indexed_for<'p>(
    lay: layout::ModernLayout<'p>,
    footprints: bool,
    ordering: Option<&Ordering>,
) -> layout::ModernLayout<'p> {
    match footprints || ordering.is_some_and(|o| o.on_gpu) {
        true => lay,
        false => lay.unindexed(),
    }
}

/// The table a scene's model needs (none for isosurfaces: the crossing is
/// exact per fragment, or for the closed-form integration), the mesh's
/// bounding sphere and the storage scales.
fn table_and_scales(
    gpu: &Gpu,
    scene: &Scene,
    prep: &Prepared,
    integration: Integration,
) -> Result<(Option<super::common::TableTexture>, Sphere, Scales)> {
    let table = (integration == Integration::Table && !scene.model.spec().isosurfaces)
        .then(|| table_texture(gpu, scene, prep))
        .transpose()?;
    let sphere = Sphere::of_bounds(prep.mesh.bounds());
    let table_scale = table.as_ref().map(|t| t.scale).unwrap_or(1.0);
    let scales = Scales::new(scene, &prep.tf, &sphere, table_scale);
    Ok((table, sphere, scales))
}

/// A scene's tet data on the device, built once.
pub struct TetData<'g> {
    pub gpu: &'g Gpu,
    /// How the shaders read the per-cell arrays: its texel views (dropped
    /// before the buffers they view).
    pub reading: CellReading,
    /// One buffer where everything fits one allocation; else the shared parts
    /// (points, constants, order, patterns) in the first, the chunks' arrays after.
    pub buffers: Vec<gpu::Buffer>,
    /// Where bindings 0–4 lie: points, tets, planes, constants, linear arrays.
    bound: Vec<Bound>,
    pub table: Option<Texture>,
    /// Byte offset of the strip's u16 index pattern (`layout::strip_indices`), main buffer.
    pub strips: u64,
    /// Byte offset of the hull pattern (`layout::hull_indices`), main buffer.
    pub hulls: u64,
    /// How the cells are stored: cells a chunk, chunks, and read by address.
    pub stored: Chunking,
    /// The chunks' device addresses, where read by address (in the constants).
    addresses: Addresses,
    /// Bytes a cell in the planes array (64, or 128 in cell records).
    pub cell_bytes: u64,
    /// The variant's defines the data decides (model, integration, clip, order,
    /// cell records, depth cue, probe).
    pub defines: Vec<(String, String)>,
    pub model: Model,
    pub density: f64,
    pub origin: DVec3,
    pub coords: [f64; 4],
    pub scales: Scales,
    pub sphere: Sphere,
    pub stats: GpuStats,
    /// The knobs as given.
    pub knobs: Knobs,
    pub integration: Integration,
    /// Where the fragment stage gets Eq. 3's terms, and why where the
    /// projection chose it (`Knobs::segment_for`), resolved once for every pass.
    pub segment: (Segment, Option<&'static str>),
    /// Where the hull pass's corners are computed ahead: their room, a place a
    /// chunk, and vec4s a corner, or why not (`HullCorners::Vertex`).
    pub corners: HullCornerRoom,
    /// Sorted volume: the visibility order and its range in the main buffer
    /// (bound after the data and the table).
    pub ordering: Option<(Ordering, (u64, u64))>,
    pub depth_cue: f64,
    /// The mesh tet of each drawn slot.
    pub drawn: Vec<u32>,
}

impl<'g> TetData<'g> {
    /// Builds and uploads a scene's data; `hull`: its path draws the orthographic
    /// hull main pass (and so may compute the hulls' corners ahead); `any_cell`:
    /// a pass reads any cell, not only its chunk's (sorted draws do too);
    /// `footprints`: its kernels find each cell's footprint through its vertex
    /// indices (the compute path), which cell records then keep.
    pub fn new(
        gpu: &'g Gpu,
        scene: &Scene,
        prep: &Prepared,
        (hull, any_cell, footprints): (bool, bool, bool),
    ) -> Result<TetData<'g>> {
        let (model, density) = (scene.model, scene.density);
        // The segment's terms as given, or as the projection chooses them
        // (the probes check them).
        let segment = scene.knobs.segment_for(!prep.camera.is_ortho());
        let knobs = &Knobs {
            segment: Some(segment.0),
            ..scene.knobs.clone()
        };
        let integration = knobs.integration.unwrap_or(Integration::Table);
        let t0 = Instant::now();
        let lay = layout_of(gpu, model, prep)?;
        let max = gpu.caps.limits.max_storage_buffer_range as u64;
        let cell_bytes = 16 * lay.plane_stride as u64;
        let no_addresses = Addresses::zeroed();
        let consts = constants(scene, prep, lay.origin, integration, &no_addresses)?;
        let layout_cpu_ms = t0.elapsed().as_secs_f64() * 1e3;
        let cells = lay.drawn.len();
        let mut ordering = Ordering::of_scene(scene, &prep.mesh, &gpu.info.device_type)?;
        let how = (model, segment.0, ordering.is_some());
        let corners = HullCornerRoom::of(hull, knobs, how, cells, max);
        let linear = lay.linear_bytes() as u64;
        let strides = [16, cell_bytes, linear];
        let sort_device = scene.knobs.sort_device;
        let (plan, corners) = tet_chunks::plan(
            gpu,
            (cells, strides),
            corners,
            (&mut ordering, sort_device),
            any_cell,
        )?;
        let lay = indexed_for(lay, footprints, ordering.as_ref());
        let extra = Extra::new(ordering.as_ref(), cells);
        let consts_bytes = bytemuck::bytes_of(&consts);
        let placed = tet_chunks::upload(
            gpu,
            (&lay, consts_bytes, &extra),
            (plan, cell_bytes),
            corners,
            knobs.memory,
        )?;
        let addresses = match plan.addressed {
            true => tet_chunks::addresses(gpu, &placed, plan.chunks)?,
            false => no_addresses,
        };
        let at = (placed.pairs_at, placed.order_at);
        let tet_chunks::Placed {
            buffers,
            bound,
            strips,
            corners,
            upload_ms,
            fill_cpu_ms,
            first_touch_ms,
            ..
        } = placed;
        let ordering = tet_chunks::ordering_placed(gpu, ordering, (&buffers, &bound), at, cells)?;
        let hull_at = extra.hull_at;
        drop(extra);
        let (bytes_per_tet, buffer_bytes) = (lay.bytes_per_tet(), lay.bytes() as u64);
        let (origin, drawn) = (lay.origin, lay.drawn.clone());
        drop(lay);
        let (table, sphere, scales) = table_and_scales(gpu, scene, prep, integration)?;
        let coords = table.as_ref().map(|t| t.coords).unwrap_or([0.0; 4]);
        let by_address = plan.addressed.then_some(plan.chunk);
        let ordered = ordering.is_some();
        let mut defines = variant_defines(scene, prep, knobs, (ordered, by_address), cell_bytes)?;
        let arrays = (&buffers[..], &bound[..]);
        let reading =
            CellReading::new(gpu, knobs.cell_reads, arrays, (plan.chunks, plan.addressed))?;
        defines.extend(reading.define());
        let (table_tex, table_gpu_ms, table_cpu_ms) =
            table.map_or((None, 0.0, 0.0), |t| (t.texture, t.gpu_ms, t.cpu_ms));
        let mut data = TetData {
            gpu,
            reading,
            buffers,
            bound,
            table: table_tex,
            strips,
            hulls: strips + hull_at,
            stored: plan,
            addresses,
            cell_bytes,
            defines,
            model,
            density,
            origin,
            coords,
            scales,
            sphere,
            stats: GpuStats {
                tets: cells,
                bytes_per_tet,
                buffer_bytes,
                upload_ms,
                build_ms: table_gpu_ms,
                layout_cpu_ms: layout_cpu_ms + fill_cpu_ms,
                tables_cpu_ms: table_cpu_ms,
                first_touch_cpu_ms: first_touch_ms,
            },
            knobs: scene.knobs.clone(),
            integration,
            segment,
            corners,
            ordering,
            depth_cue: scene.depth_cue,
            drawn,
        };
        // The chunks' addresses, known once uploaded, into the constants.
        if plan.addressed {
            data.rewrite_constants(scene, prep)?;
        }
        Ok(data)
    }

    /// The order's storage binding, where a pass binds it (not where the
    /// cells and the order are read by address).
    pub fn order_binding(&self) -> Option<(&gpu::Buffer, (u64, u64))> {
        let range = self.ordering.as_ref().map(|(_, r)| *r)?;
        (!self.stored.addressed).then(|| (self.main_buffer(), range))
    }

    /// The buffer of the shared parts: the points, constants, order and patterns.
    pub fn main_buffer(&self) -> &gpu::Buffer {
        &self.buffers[0]
    }

    /// A storage binding of the part at `p`.
    pub fn storage(&self, p: gpu::Place) -> Binding<'_> {
        Binding::Storage {
            buffer: &self.buffers[p.buffer],
            offset: p.offset,
            range: p.len,
        }
    }

    /// The push constants of a view (the camera frame with its near and far
    /// depths, table coordinates, scales, depth cue) and the near depth.
    pub fn push_for(&self, view: &crate::camera::View) -> (Push, f64) {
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
    pub fn table_scale(&self) -> f64 {
        self.scales.table
    }

    /// Cells per drawn chunk and the chunks a pass draws or dispatches, each
    /// with its own bindings: the stored chunks, or one of every cell where the
    /// passes read every chunk by address.
    pub fn chunking(&self) -> (u32, u32) {
        match self.stored.addressed {
            true => ((self.stats.tets as u32).max(1), 1),
            false => (self.stored.chunk, self.stored.chunks),
        }
    }

    /// Bindings 0–5: the storage ranges (the constants as a uniform) and the
    /// table, with the per-cell arrays of chunk `chunk` only (cells `chunk·C …`,
    /// C cells a chunk).
    /// The table's binding in [`TetData::chunk_bindings`]: after the arrays
    /// (4 with cell records, which hold the linear field; else 5, or 4 without
    /// a scalar).
    pub fn table_binding(&self) -> usize {
        self.bound.len()
    }

    pub fn chunk_bindings(&self, chunk: u32) -> Bindings<'_> {
        let mut b = Bindings::default();
        for (i, bound) in self.bound.iter().enumerate() {
            let p = bound.at(chunk);
            b.push(if let Some(texels) = self.reading.binding(chunk, i) {
                texels
            } else if i == 3 {
                Binding::Uniform {
                    buffer: &self.buffers[p.buffer],
                    offset: p.offset,
                    range: p.len,
                }
            } else {
                self.storage(p)
            });
        }
        b.table(self.table.as_ref());
        b
    }

    /// What a report says of the data: the table (or the isosurfaces' exact
    /// crossing), the order, the cell records, the depth cue.
    pub fn notes(&self) -> Vec<String> {
        let mut v = Vec::new();
        let stored = self.stored;
        if stored.chunks > 1 || self.buffers.len() > 1 {
            v.push(format!(
                "the per-cell arrays in {} chunks of {} cells, {} (maxStorageBufferRange {} bytes), in {} buffer{} (maxMemoryAllocationSize {} bytes)",
                stored.chunks,
                stored.chunk,
                if stored.addressed {
                    "read by their device addresses across the chunks (a pass reads any cell)"
                } else {
                    "each bound and drawn on its own"
                },
                self.gpu.caps.limits.max_storage_buffer_range,
                self.buffers.len(),
                if self.buffers.len() == 1 { "" } else { "s" },
                self.gpu.caps.max_allocation
            ));
        }
        v.extend(self.reading.note());
        if self.model.spec().isosurfaces {
            v.push("iso: the exact first crossing per fragment, no table".into());
        } else if self.integration == Integration::Table {
            v.extend(super::common::table_note(self.model, &self.knobs));
        } else if self.model.spec().table == crate::optics::TableKind::EmissionAbsorption {
            v.push("integration analytic, no table: on each TF piece a segment crosses the attenuation is exact (the exponential of a quadratic) and the emission a 4-point Gauss–Legendre sum over steps of optical depth at most 1/2".into());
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
        v
    }

    /// The stats of a path drawing this data, with the path's `notes`.
    pub fn path_stats(&self, notes: Vec<String>) -> PathStats {
        let mut s = self
            .stats
            .path_stats(self.gpu, &self.buffers, self.knobs.memory, notes);
        self.ordering.iter().for_each(|(o, _)| o.add_stages(&mut s));
        s
    }

    /// Rewrites the constants block in place (the isovalues changed).
    pub fn rewrite_constants(&mut self, scene: &Scene, prep: &Prepared) -> Result<()> {
        let c = constants(scene, prep, self.origin, self.integration, &self.addresses)?;
        let at = self.bound[3].at(0);
        self.gpu.write_buffer(
            &mut self.buffers[at.buffer],
            at.offset,
            bytemuck::bytes_of(&c),
        )?;
        Ok(())
    }
}
