//! The legacy path's records past one allocation: the vertex arrays are cut
//! into chunks of whole tets, each chunk's slice of every array in one buffer
//! (`gpu::upload_set`), the shared parts (the lights, the frame's indices, the
//! device sort's pairs, the fog) in the first. A frame draws chunk by chunk in
//! mesh order, or, in a visibility order, run by run: a run is the longest
//! stretch of the order whose cells lie in one chunk, drawn from that chunk's
//! arrays through its stretch of the frame's indices. Where everything fits one
//! allocation this is one buffer, one chunk and one draw, as the paper's.

use crate::error::Result;
use crate::gpu::{self, DrawCall, Gpu, MemoryKind, Part, Place};
use crate::layout::legacy::{LegacyLayout, VERTICES_PER_TET};

/// The records on the device.
pub struct Records {
    /// The shared parts in the first, then the chunks' arrays.
    pub buffers: Vec<gpu::Buffer>,
    /// Per chunk: its tets, and each vertex array's place.
    pub chunks: Vec<(u32, Vec<Place>)>,
    /// Tets a chunk (the last may hold fewer).
    pub chunk_tets: u32,
    /// The shared parts' places, in the order given (all in the first buffer).
    pub shared: Vec<Place>,
    pub upload_ms: f64,
    /// CPU time of writing the records (part of the layout's), less the first
    /// touch of their memory.
    pub fill_cpu_ms: f64,
    /// CPU time of the first touch of the records' memory ([`gpu::Filled`]).
    pub first_touch_ms: f64,
}

/// Tets a chunk: every tet where the arrays fit one allocation of `max` bytes
/// (the shared parts go where `gpu::upload_set` finds room); else as many as
/// keep each chunk's slice of the widest array within one.
pub fn chunk_tets(lay: &LegacyLayout, max: u64) -> u32 {
    let align = gpu::buffer_set::PART_ALIGN;
    let whole = lay.bytes() as u64 + lay.streams.len() as u64 * align;
    if whole <= max || lay.tets == 0 {
        return lay.tets.max(1) as u32;
    }
    let widest = lay
        .streams
        .iter()
        .map(|s| s.binding.stride as u64 * VERTICES_PER_TET as u64)
        .max()
        .unwrap_or(1);
    ((max.saturating_sub(align) / widest).max(1)).min(u32::MAX as u64) as u32
}

/// Uploads `shared` (first buffer) and the layout's arrays in chunks of
/// `chunk` tets.
pub fn upload(
    gpu: &Gpu,
    lay: &LegacyLayout<'_>,
    shared: &[Part],
    chunk: u32,
    (memory, name): (MemoryKind, &str),
) -> Result<Records> {
    let chunks = lay.tets.div_ceil(chunk as usize).max(1);
    let mut parts: Vec<Part> = shared.to_vec();
    let mut tets = Vec::with_capacity(chunks);
    for c in 0..chunks {
        let first = c * chunk as usize;
        let n = (chunk as usize).min(lay.tets - first);
        tets.push(n as u32);
        for a in 0..lay.streams.len() {
            parts.push(Part::Room((n * lay.tet_bytes(a)) as u64));
        }
    }
    let usage = gpu::BufferUsage::Vertex;
    let (mut buffers, places, mut upload_ms) =
        gpu.upload_set(&parts, shared.len(), usage, memory, name)?;
    let per_chunk = places[shared.len()..].chunks(lay.streams.len());
    let chunks: Vec<(u32, Vec<Place>)> = tets
        .into_iter()
        .zip(per_chunk.map(<[Place]>::to_vec))
        .collect();
    // Each chunk's records written where they are drawn from, chunk by chunk.
    let _step = crate::progress::step("writing the legacy records");
    let t0 = std::time::Instant::now();
    let mut filled = gpu::Filled::default();
    for (c, (_, mine)) in chunks.iter().enumerate() {
        let first = c * chunk as usize;
        filled += gpu.fill_places(&mut buffers, mine, |dst, touch| lay.fill(first, dst, touch))?;
    }
    upload_ms += filled.copy_ms;
    let first_touch_ms = filled.first_touch_ms;
    let fill_cpu_ms = t0.elapsed().as_secs_f64() * 1e3 - first_touch_ms;
    Ok(Records {
        buffers,
        chunks,
        chunk_tets: chunk,
        shared: places[..shared.len()].to_vec(),
        upload_ms,
        fill_cpu_ms,
        first_touch_ms,
    })
}

impl Records {
    /// The buffer of the shared parts.
    pub fn main(&self) -> &gpu::Buffer {
        &self.buffers[0]
    }

    /// Chunk `c`'s vertex arrays: (buffer, offset) per binding.
    pub fn arrays(&self, c: usize) -> Vec<(&gpu::Buffer, u64)> {
        self.chunks[c]
            .1
            .iter()
            .map(|p| (&self.buffers[p.buffer], p.offset))
            .collect()
    }

    /// A frame's draw calls, each with its chunk: chunk by chunk in mesh order;
    /// through the frame's 12 indices a cell at `order`'s offset, run by run
    /// where its runs are given (the CPU sorted), else in one draw (one chunk).
    pub fn calls(&self, order: Option<(u64, Option<&[Run]>)>) -> Vec<(usize, DrawCall<'_>)> {
        let per = VERTICES_PER_TET as u32;
        let tets = self.chunks.iter().map(|c| c.0).sum::<u32>();
        let indexed = |offset: u64, (c, first, n): Run| DrawCall::Indexed {
            indices: self.main(),
            offset,
            short: false,
            count: n * per,
            first: first * per,
            // The order's indices are the mesh's; the chunk's arrays start at its first.
            vertex_offset: -((c * self.chunk_tets * per) as i32),
            instances: 1,
        };
        match order {
            Some((offset, Some(runs))) => runs
                .iter()
                .map(|&r| (r.0 as usize, indexed(offset, r)))
                .collect(),
            Some((offset, None)) => vec![(0, indexed(offset, (0, 0, tets)))],
            None => (self.chunks.iter().enumerate())
                .map(|(c, &(n, _))| {
                    let call = DrawCall::Vertices {
                        count: n * per,
                        first: 0,
                        instances: 1,
                        first_instance: 0,
                    };
                    (c, call)
                })
                .collect(),
        }
    }

    /// What the report says of the chunks, where there are several (`max`: the
    /// allocation limit; `sorted`: drawn in a visibility order).
    pub fn note(&self, max: u64, sorted: bool) -> Option<String> {
        (self.chunks.len() > 1).then(|| {
            format!(
                "the records in {} chunks of {} tets in {} buffers (maxMemoryAllocationSize {max} bytes), drawn chunk by chunk{}",
                self.chunks.len(),
                self.chunk_tets,
                self.buffers.len(),
                if sorted {
                    ", in the visibility order run by run (a run: consecutive cells of one chunk)"
                } else {
                    ""
                }
            )
        })
    }

    /// Every chunk's vertex arrays (each draw borrows its chunk's).
    pub fn all_arrays(&self) -> Vec<Vec<(&gpu::Buffer, u64)>> {
        (0..self.chunks.len()).map(|c| self.arrays(c)).collect()
    }
}

/// A run of a frame's order: (chunk, position of its first cell in the order, cells).
pub type Run = (u32, u32, u32);

/// The runs of a visibility `order` (cell ids) by chunk of `chunk` cells, in order.
pub fn runs(order: &[u32], chunk: u32) -> Vec<Run> {
    let mut out: Vec<Run> = Vec::new();
    for (i, &cell) in order.iter().enumerate() {
        let c = cell / chunk;
        match out.last_mut() {
            Some(run) if run.0 == c => run.2 += 1,
            _ => out.push((c, i as u32, 1)),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_order_splits_into_runs_of_one_chunk_each() {
        assert_eq!(
            runs(&[0, 1, 5, 6, 2, 9], 4),
            vec![(0, 0, 2), (1, 2, 2), (0, 4, 1), (2, 5, 1)]
        );
        assert_eq!(runs(&[3, 2, 1, 0], 100), vec![(0, 0, 4)]);
        assert!(runs(&[], 4).is_empty());
    }
}
