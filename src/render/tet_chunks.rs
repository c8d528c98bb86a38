//! The modern path's tet data in chunks and buffers: which parts every chunk
//! binds whole (points, constants, order, index patterns) and which a chunk of
//! cells at a time (indices, planes, linear fields, hull corners); how many
//! cells a chunk holds so that each fits one binding and one allocation; and
//! the upload that places them (`gpu::upload_set`) and says where each went.

use super::gpu_sort;
use super::hull_corners::HullCornerRoom;
use super::ordering::Ordering;
use crate::error::{Error, Result};
use crate::gpu::{self, Binding, Gpu, MemoryKind, Part};
use crate::layout::modern as layout;
use bytemuck::{Pod, Zeroable};

/// The buffer's shared parts after the points and constants: the device
/// sort's pairs, room for the frame's order (a cell id per drawn slot) where
/// the model is sorted, and last the index patterns, the strips' then the
/// hulls' (drawn from, never bound).
pub(super) struct Extra {
    pub(super) scratch: u64,
    /// Where the model is sorted.
    pub(super) order_room: Option<u64>,
    pattern: Vec<u8>,
    /// Byte offset of the hull pattern within `pattern`.
    pub(super) hull_at: u64,
}

impl Extra {
    pub(super) fn new(ordering: Option<&Ordering>, drawn: usize) -> Extra {
        let scratch = match ordering {
            Some(o) if o.on_gpu => gpu_sort::scratch_bytes(drawn),
            _ => 0,
        };
        let order_room = ordering.map(|_| drawn as u64 * 4);
        let mut pattern = layout::strip_indices();
        let hull_at = pattern.len() as u64;
        pattern.extend(layout::hull_indices());
        Extra {
            scratch,
            order_room,
            pattern,
            hull_at,
        }
    }

    /// Appends the parts that exist: pairs first, then the order, then the patterns.
    fn append<'a>(&'a self, parts: &mut Vec<Part<'a>>) {
        if self.scratch > 0 {
            parts.push(Part::Room(self.scratch));
        }
        if let Some(room) = self.order_room {
            parts.push(Part::Room(room));
        }
        parts.push(Part::Data(&self.pattern));
    }
}

/// Where a binding's data lies: one range every chunk binds (the points, the
/// constants), or a range per chunk of cells (the cells' indices, planes and
/// linear fields).
#[derive(Debug, Clone)]
pub(super) enum Bound {
    Whole(gpu::Place),
    PerChunk(Vec<gpu::Place>),
}

impl Bound {
    pub(super) fn at(&self, chunk: u32) -> gpu::Place {
        match self {
            Bound::Whole(p) => *p,
            Bound::PerChunk(v) => v[chunk as usize],
        }
    }
}

/// Cells per chunk and the chunks: every per-cell array (`strides`: its bytes a
/// cell; the indices, the planes — 64 bytes a tet, or a 128-byte record — the
/// linear fields, the hull's corners) is bound a chunk of cells at a time, each
/// chunk drawn with its own binding set and in an allocation of its own where
/// the whole would pass one. (Tests make the limits small with
/// `CELLPROJ_LIMITS`: `gpu::capabilities::LIMITS_VAR`.)
pub(super) fn chunks_of(gpu: &Gpu, cells: usize, strides: &[u64]) -> (u32, u32) {
    let range = gpu.caps.limits.max_storage_buffer_range as u64;
    let max = range.min(gpu.caps.max_allocation);
    let align = gpu.caps.limits.min_storage_buffer_offset_alignment;
    let bound = || strides.iter().copied().filter(|&b| b > 0);
    // Every chunk of every array fits a binding and starts aligned: as many
    // cells as the widest array fits, a multiple of each array's step (the
    // strides and alignments are powers of two: the largest step is a multiple
    // of every other).
    let step = bound()
        .map(|b| (align.max(b) / b).max(1))
        .max()
        .unwrap_or(1);
    let fit = bound().map(|b| max / b).min().unwrap_or(1);
    let chunk = ((fit / step) * step).max(step).min(u32::MAX as u64) as u32;
    let chunks = (cells as u64).div_ceil(chunk as u64).max(1) as u32;
    (chunk, chunks)
}

/// The most chunks whose device addresses the uniform block holds.
pub const MAX_ADDRESSED_CHUNKS: usize = 256;

/// The device addresses of every chunk's arrays (std140, in the constants),
/// where a pass reads any cell across chunks (`CELLS_BY_ADDRESS`): per chunk
/// (planes, linear fields) then (indices, 0), each address as two u32s; and
/// the order's.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub struct Addresses {
    chunks: [[u32; 4]; 2 * MAX_ADDRESSED_CHUNKS],
    pub(super) order: [u32; 4],
}

/// How a scene's cells are stored and read: cells a chunk and chunks, and
/// whether its passes read every chunk by address (one draw across them all).
#[derive(Debug, Clone, Copy)]
pub struct Chunking {
    pub chunk: u32,
    pub chunks: u32,
    pub addressed: bool,
}

/// The chunking of `cells` whose arrays take `strides` bytes a cell;
/// `any_cell`: a pass reads any cell (a sorted draw's order, the compute path's
/// isosurface resolve), which past one chunk reads every chunk by address —
/// refused, naming the limit, where the device cannot.
pub(super) fn chunking(
    gpu: &Gpu,
    cells: usize,
    strides: &[u64],
    any_cell: bool,
) -> Result<Chunking> {
    let (chunk, chunks) = chunks_of(gpu, cells, strides);
    let addressed = chunks > 1 && any_cell;
    let cell_bytes = strides.iter().copied().max().unwrap_or(64);
    if addressed && !gpu.caps.buffer_device_address {
        return Err(Error::limit(
            "the cells' planes, read in any order across their chunks, on a device without bufferDeviceAddress,",
            "maxStorageBufferRange",
            cells as u64 * cell_bytes,
            cell_bytes * chunk as u64,
        ));
    }
    if addressed && chunks as usize > MAX_ADDRESSED_CHUNKS {
        return Err(Error::limit(
            format!("the cells' planes, read by address in at most {MAX_ADDRESSED_CHUNKS} chunks,"),
            "maxStorageBufferRange",
            cells as u64 * cell_bytes,
            cell_bytes * chunk as u64 * MAX_ADDRESSED_CHUNKS as u64,
        ));
    }
    Ok(Chunking {
        chunk,
        chunks,
        addressed,
    })
}

/// The chunking of `cells` whose arrays take `strides` bytes a cell, with the
/// hull's `corners` where they fit; past one chunk, where a pass reads any cell
/// (`any_cell`, or a sorted draw), every chunk is read by address: the corners
/// are then computed in the vertex stage and the order sorted on the CPU
/// (`sort_device` gpu there is refused).
pub(super) fn plan(
    gpu: &Gpu,
    (cells, strides): (usize, [u64; 3]),
    corners: HullCornerRoom,
    (ordering, sort_device): (&mut Option<Ordering>, crate::knobs::SortDevice),
    any_cell: bool,
) -> Result<(Chunking, HullCornerRoom)> {
    let any_cell = any_cell || ordering.is_some();
    let [a, b, c] = strides;
    let with_corners = [a, b, c, corners.cell_bytes()];
    let plan = chunking(gpu, cells, &with_corners, any_cell)?;
    if !plan.addressed {
        return Ok((plan, corners));
    }
    let plan = chunking(gpu, cells, &strides, any_cell)?;
    if let Some(o) = ordering.as_mut() {
        o.sort_on_cpu(sort_device, plan.chunks)?;
    }
    Ok((plan, corners.read_by_address(plan.chunks)))
}

/// The order placed: its range in the main buffer and, where it sorts on the
/// device, the device sort on the pairs (`at`: the pairs' and the order's places).
pub(super) fn ordering_placed(
    gpu: &Gpu,
    ordering: Option<Ordering>,
    (buffers, bound): (&[gpu::Buffer], &[Bound]),
    at: (Option<gpu::Place>, Option<gpu::Place>),
    cells: usize,
) -> Result<Option<(Ordering, (u64, u64))>> {
    let (Some(mut o), Some(order)) = (ordering, at.1) else {
        return Ok(None);
    };
    if let Some(pairs) = at.0 {
        let data = (buffers, &bound[0], &bound[1]);
        o.device_sort = Some(device_sort(data, pairs, order, gpu, cells)?);
    }
    Ok(Some((o, (order.offset, order.len))))
}

/// The device addresses of `placed`'s chunks (`chunks` of them) and order.
pub(super) fn addresses(gpu: &Gpu, placed: &Placed, chunks: u32) -> Result<Addresses> {
    let mut a = Addresses::zeroed();
    let at = |p: gpu::Place| -> Result<[u32; 2]> {
        let v = gpu.device_address(&placed.buffers[p.buffer], p.offset)?;
        Ok([v as u32, (v >> 32) as u32])
    };
    let b = &placed.bound;
    for c in 0..chunks {
        let planes = at(b[2].at(c))?;
        let linear = b.get(4).map(|l| at(l.at(c))).transpose()?.unwrap_or([0; 2]);
        let tets = at(b[1].at(c))?;
        a.chunks[2 * c as usize] = [planes[0], planes[1], linear[0], linear[1]];
        a.chunks[2 * c as usize + 1] = [tets[0], tets[1], 0, 0];
    }
    if let Some(o) = placed.order_at {
        let o = at(o)?;
        a.order = [o[0], o[1], 0, 0];
    }
    Ok(a)
}

/// The shared parts (the points, the constants, the order and the device
/// sort's pairs) are each one storage binding: one that cannot be bound is
/// refused before anything is uploaded. The patterns (the last part) are never bound.
fn refuse_unbindable(shared: &[Part], max: u64, addressed: bool) -> Result<()> {
    let names = ["the points", "the constants"];
    // Read by address, the order is not bound (it is the last before the patterns).
    let bound = shared.len() - 1 - addressed as usize;
    match shared[..bound.max(2)]
        .iter()
        .enumerate()
        .find(|&(_, p)| p.len() > max)
    {
        Some((i, p)) => Err(Error::limit(
            names
                .get(i)
                .map_or(format!("storage binding {i}"), |n| n.to_string()),
            "maxStorageBufferRange",
            p.len(),
            max,
        )),
        None => Ok(()),
    }
}

/// The per-cell arrays of chunk `c` of `chunk` cells, in binding order (the
/// indices where the layout has them, the planes of `cell_bytes` a cell, the
/// linear fields where the model has them) and then the hull's corners where the pre-pass computes them
/// (`corners`: their bytes a cell): rooms, which `upload` fills from the layout
/// (the corners the pre-pass writes).
fn chunk_parts(
    lay: &layout::ModernLayout,
    (c, chunk, cells): (u32, u32, usize),
    (cell_bytes, corners): (u64, u64),
) -> Vec<Part<'static>> {
    let first = c as usize * chunk as usize;
    let n = (chunk as usize).min(cells - first) as u64;
    let mut v = Vec::with_capacity(4);
    if lay.index_bytes() > 0 {
        v.push(Part::Room(n * lay.index_bytes() as u64));
    }
    v.push(Part::Room(n * cell_bytes));
    if lay.linear_bytes() > 0 {
        v.push(Part::Room(n * lay.linear_bytes() as u64));
    }
    if corners > 0 {
        v.push(Part::Room(n * corners));
    }
    v
}

/// The centroid sort on the device, its keys from the points and tets
/// (bindings 0 and 1, one chunk), its pairs and order in the main buffer.
pub(super) fn device_sort(
    data: (&[gpu::Buffer], &Bound, &Bound),
    pairs: gpu::Place,
    order: gpu::Place,
    gpu: &Gpu,
    cells: usize,
) -> Result<gpu_sort::GpuSort> {
    let (buffers, points, tets) = data;
    let storage = |p: gpu::Place| Binding::Storage {
        buffer: &buffers[p.buffer],
        offset: p.offset,
        range: p.len,
    };
    gpu_sort::GpuSort::new(
        gpu,
        gpu_sort::KeySource::ModernPointsTets(storage(points.at(0)), storage(tets.at(0))),
        &buffers[0],
        (pairs.offset, pairs.len),
        (order.offset, order.len),
        cells,
        1,
    )
}

/// The data uploaded: its buffers, where bindings 0–4 lie, the sort's pairs and
/// the order (main buffer), the patterns' offset, the corners placed, and the
/// GPU copy time (ms).
pub(super) struct Placed {
    pub buffers: Vec<gpu::Buffer>,
    pub bound: Vec<Bound>,
    pub pairs_at: Option<gpu::Place>,
    pub order_at: Option<gpu::Place>,
    pub strips: u64,
    pub corners: HullCornerRoom,
    pub upload_ms: f64,
    /// CPU time of writing the per-tet arrays (part of the layout's), less
    /// the first touch of their memory.
    pub fill_cpu_ms: f64,
    /// CPU time of the first touch of the arrays' memory ([`gpu::Filled`]).
    pub first_touch_ms: f64,
}

/// Uploads the layout's arrays, the constants and `extra`: the shared parts
/// first (refused before any upload where one cannot be bound), then each
/// chunk's arrays of `chunk` cells (the indices, planes of `cell_bytes` a
/// cell, linear fields, and the corners' room where `corners` has one).
pub(super) fn upload(
    gpu: &Gpu,
    (lay, consts, extra): (&layout::ModernLayout, &[u8], &Extra),
    (plan, cell_bytes): (Chunking, u64),
    corners: HullCornerRoom,
    memory: MemoryKind,
) -> Result<Placed> {
    let Chunking {
        chunk,
        chunks,
        addressed,
    } = plan;
    let max = gpu.caps.limits.max_storage_buffer_range as u64;
    let cells = lay.drawn.len();
    let corner_bytes = corners.cell_bytes();
    // The shared parts, bound whole by every chunk: points and constants
    // (bindings 0 and 3), the sort's pairs, the order; then the patterns. An
    // unindexed layout binds 16 unread bytes for the points and the indices.
    let indexed = lay.index_bytes() > 0;
    const UNREAD: [u8; 16] = [0; 16];
    let points: &[u8] = if indexed { &lay.points } else { &UNREAD };
    let mut parts: Vec<Part> = vec![Part::Data(points), Part::Data(consts)];
    extra.append(&mut parts);
    refuse_unbindable(&parts, max, addressed && extra.order_room.is_some())?;
    let shared = parts.len();
    // Then each chunk's arrays: tets (where indexed), planes, linear
    // (bindings 1, 2, 4) and the hull's corners.
    for c in 0..chunks {
        let at = (c, chunk, cells);
        parts.extend(chunk_parts(lay, at, (cell_bytes, corner_bytes)));
    }
    let usage = gpu::BufferUsage::Storage;
    let name = "modern per-tet arrays";
    let (mut buffers, places, mut upload_ms) =
        gpu.upload_set(&parts, shared, usage, memory, name)?;
    // Each chunk's places: its arrays (tets where indexed, planes, linear),
    // then its corners.
    let per_chunk = places[shared..].chunks((places.len() - shared) / chunks as usize);
    let linear = lay.linear_bytes() > 0;
    let arrays = indexed as usize + 1 + linear as usize;
    // Each chunk's arrays written where they are read from, chunk by chunk.
    let _step = crate::progress::step("writing the modern per-tet arrays");
    let t0 = std::time::Instant::now();
    let mut filled = gpu::Filled::default();
    for (c, at) in per_chunk.clone().enumerate() {
        let first = c * chunk as usize;
        filled += gpu.fill_places(&mut buffers, &at[..arrays], |d, touch| {
            let (t, rest): (&mut [u8], _) = match (indexed, d) {
                (true, [t, rest @ ..]) => (t, rest),
                (_, rest) => (&mut [], rest),
            };
            match rest {
                [p, l] => lay.fill(first, (t, p, l), touch),
                [p] => lay.fill(first, (t, p, &mut []), touch),
                _ => {}
            }
        })?;
    }
    upload_ms += filled.copy_ms;
    let first_touch_ms = filled.first_touch_ms;
    let fill_cpu_ms = t0.elapsed().as_secs_f64() * 1e3 - first_touch_ms;
    // Where each part went: the shared ones in order, then per chunk.
    let mut shared_at = places[..shared].iter().copied();
    let mut next = || {
        shared_at
            .next()
            .ok_or_else(|| Error::Device("a shared part was not placed".into()))
    };
    let (points_at, consts_at) = (next()?, next()?);
    let pairs_at = (extra.scratch > 0).then(&mut next).transpose()?;
    let order_at = extra.order_room.as_ref().map(|_| next()).transpose()?;
    let strips = next()?.offset;
    let column = |k: usize| per_chunk.clone().map(|c| c[k]).collect::<Vec<_>>();
    let k = indexed as usize;
    let mut bound = vec![
        Bound::Whole(points_at),
        match indexed {
            true => Bound::PerChunk(column(0)),
            false => Bound::Whole(points_at),
        },
        Bound::PerChunk(column(k)),
        Bound::Whole(consts_at),
    ];
    if linear {
        bound.push(Bound::PerChunk(column(k + 1)));
    }
    let corners = match corner_bytes {
        0 => corners,
        _ => corners.placed(column(arrays))?,
    };
    Ok(Placed {
        buffers,
        bound,
        pairs_at,
        order_at,
        strips,
        corners,
        upload_ms,
        fill_cpu_ms,
        first_touch_ms,
    })
}
