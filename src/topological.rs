//! The topological sort of the cells' face graph (Kahn's algorithm) behind
//! MPVO (`visibility.rs`), and the queues of cells ready to be drawn it takes
//! them from: Williams' FIFO for a convex mesh, far slabs first for one that
//! is not. A stall (a cycle) draws the farthest cell not yet drawn.

use rayon::prelude::*;

/// The cells ready to be drawn (nothing left behind them): Kahn's algorithm
/// may take any of them next.
pub trait Ready {
    fn push(&mut self, t: u32);
    fn pop(&mut self) -> Option<u32>;
    /// The cell `k` pops from now, where the queue knows it (FIFO does): its
    /// memory can be fetched while the cells before it are drawn.
    fn ahead(&self, _k: usize) -> Option<u32> {
        None
    }
}

/// Slabs of the depth range the non-convex queue orders ready cells by. Within
/// one slab the ready cells go last in, first out: a cell's front neighbours
/// follow it while their vertex data is still cached, where a strict far-to-near
/// queue jumps across the mesh at every cell (on Bluntfin its sorted draw took
/// up to 30% longer, and its heap made the sort ~27 ms against ~15). Fewer
/// slabs, more locality: 64 drew Bluntfin 5–8% faster than 256, and 16 no
/// faster than 64. Measured against the reference (docs/volume.md): on the heat
/// sink of boxes one slab (a plain stack) leaves thousands of wrong pixels, 2
/// slabs none, and 16 give the strict queue's image; on Bluntfin 64 give its
/// relative RMSE to within 1.1e-7 and its wrong pixels in four views.
pub const MPVO_SLABS: usize = 64;
const _: () = assert!(MPVO_SLABS <= 256, "a cell's slab is kept in a u8");

/// Ready cells far to near by centroid depth, to within a slab of the depth
/// range (`MPVO_SLABS`): the non-convex fix (cells no chain of faces orders come
/// out far to near), as a bucket queue (O(1) a cell).
pub struct FarSlabsFirst {
    slabs: Vec<Vec<u32>>,
    /// Each cell's slab (its centroid depth's), found in parallel up front.
    slab_of: Vec<u8>,
    /// The farthest slab that may hold a ready cell.
    top: usize,
    count: usize,
}

impl FarSlabsFirst {
    pub fn new(depths: &[f32]) -> FarSlabsFirst {
        let (near, far) = depths
            .par_iter()
            .fold(|| (f32::MAX, f32::MIN), |(a, b), &d| (a.min(d), b.max(d)))
            .reduce(|| (f32::MAX, f32::MIN), |x, y| (x.0.min(y.0), x.1.max(y.1)));
        let range = far - near;
        let per_depth = if range > 0.0 && range.is_finite() {
            MPVO_SLABS as f32 / range
        } else {
            0.0
        };
        // Larger depth = farther = a higher slab; NaN goes to the nearest.
        let slab_of = depths
            .par_iter()
            .map(|&d| (((d - near) * per_depth).max(0.0) as usize).min(MPVO_SLABS - 1) as u8)
            .collect();
        FarSlabsFirst {
            slabs: vec![Vec::new(); MPVO_SLABS],
            slab_of,
            top: 0,
            count: 0,
        }
    }
}

impl Ready for FarSlabsFirst {
    fn push(&mut self, t: u32) {
        let slab = self.slab_of[t as usize] as usize;
        self.slabs[slab].push(t);
        self.top = if self.count == 0 {
            slab
        } else {
            self.top.max(slab)
        };
        self.count += 1;
    }
    fn pop(&mut self) -> Option<u32> {
        if self.count == 0 {
            return None;
        }
        while self.slabs[self.top].is_empty() {
            self.top -= 1;
        }
        self.count -= 1;
        self.slabs[self.top].pop()
    }
}

/// Ready cells first in, first out: on a convex mesh every topological order
/// is exact, and this one is O(1) a cell and sweeps the mesh from the back in
/// waves, so a step's memory is the wavefront's. Last in, first out (a depth
/// first walk) left a ragged front that outgrew the caches: its per-cell cost
/// rose 2.4× from cube:16 to cube:180 (docs/results.md, "The per-cell cost of
/// each one-time stage"). Each cell is pushed once, so a vector and its head
/// are the queue.
#[derive(Default)]
pub struct FirstFirst {
    cells: Vec<u32>,
    head: usize,
}

impl FirstFirst {
    /// An empty queue in `room` (its capacity kept: a kept `MpvoRoom`'s).
    pub fn in_room(mut room: Vec<u32>) -> FirstFirst {
        room.clear();
        FirstFirst {
            cells: room,
            head: 0,
        }
    }

    /// The queue's room back, for the next frame.
    pub fn into_room(self) -> Vec<u32> {
        self.cells
    }
}

/// The memory one MPVO sort works in, kept from one frame to the next (one a
/// `Sorter`): the face masks, the cells' states and the FIFO queue, 7 bytes a
/// cell. A page the process has not touched costs a fault and the system's
/// zeroing on first use, which at 35M cells cost as much as the sort.
#[derive(Default)]
pub struct MpvoRoom {
    pub masks: Vec<u8>,
    pub cell: Vec<[u8; 2]>,
    pub queue: Vec<u32>,
}

impl MpvoRoom {
    /// Room for `n` cells in each, taken and touched now on every thread
    /// (huge pages where the system gives them).
    pub fn reserve(&mut self, n: usize) {
        use crate::mem::touched_room;
        if self.masks.capacity() < n {
            self.masks = touched_room(n, 0);
        }
        if self.cell.capacity() < n {
            self.cell = touched_room(n, [0, 0]);
        }
        if self.queue.capacity() < n {
            self.queue = touched_room(n, 0);
        }
    }
}

impl Ready for FirstFirst {
    fn push(&mut self, t: u32) {
        self.cells.push(t);
    }
    fn pop(&mut self) -> Option<u32> {
        let t = self.cells.get(self.head).copied();
        self.head += t.is_some() as usize;
        t
    }
    fn ahead(&self, k: usize) -> Option<u32> {
        self.cells.get(self.head + k).copied()
    }
}

/// How far ahead in a queue that knows its order (`Ready::ahead`) a cell's
/// state and neighbours are fetched, and (nearer, once its neighbours have
/// arrived) its front neighbours' states: each step of the sort is a few
/// scattered reads, which a large mesh's wavefront takes from memory rather
/// than the caches, and fetching them ahead overlaps them.
const FETCH_CELL_AHEAD: usize = 48;
const FETCH_NEIGHBOURS_AHEAD: usize = 24;

/// Asks the processor to bring `x`'s cache line in (a hint; nothing elsewhere).
#[inline(always)]
fn fetch<T>(x: &T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch reads nothing and faults on no address.
    unsafe {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        _mm_prefetch::<_MM_HINT_T0>(x as *const T as *const i8);
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = x;
}

/// Kahn's algorithm over cells whose `masks` say which neighbours are behind
/// (bits 0–3) and in front (bits 4–7), ready cells taken from `ready`. A
/// stall (a cycle) draws the farthest cell not yet drawn, from `far_to_near()`
/// (called once, on the first stall). Returns the order of every cell, in
/// `out`'s room (emptied first; a kept room takes no fresh memory), and the
/// number of cells drawn to break cycles.
pub fn graph_order(
    masks: &[u8],
    neighbors: &[[u32; 4]],
    ready: &mut impl Ready,
    (cell, mut out): (&mut Vec<[u8; 2]>, Vec<u32>),
    far_to_near: impl FnOnce() -> Vec<u32>,
) -> (Vec<u32>, usize) {
    let n = masks.len();
    // Per cell (in `cell`, its room kept by the caller): how many neighbours
    // behind it are not yet drawn, or DRAWN; and which neighbours are in front
    // of it (bits 0-3): two bytes a cell in one array, so a step reads one
    // line for a cell's state and its front.
    const DRAWN: u8 = u8::MAX;
    crate::mem::refill(cell, n, |t| {
        [(masks[t] & 15).count_ones() as u8, masks[t] >> 4]
    });
    for t in (0..n).filter(|&t| cell[t][0] == 0) {
        ready.push(t as u32);
    }
    out.clear();
    out.reserve(n);
    let mut fallback: Option<(Vec<u32>, usize)> = None;
    let mut far_to_near = Some(far_to_near);
    let mut broken = 0;
    while out.len() < n {
        let t = match ready.pop() {
            Some(t) if cell[t as usize][0] == DRAWN => continue,
            Some(t) => t,
            None => {
                // A cycle: the farthest cell not yet drawn goes now.
                let (order, at) = fallback.get_or_insert_with(|| {
                    let f = far_to_near.take().map(|f| f()).unwrap_or_default();
                    (f, 0)
                });
                while *at < order.len() && cell[order[*at] as usize][0] == DRAWN {
                    *at += 1;
                }
                match order.get(*at) {
                    Some(&t) => {
                        broken += 1;
                        t
                    }
                    None => break, // unreachable: every cell is in the order
                }
            }
        };
        if let Some(a) = ready.ahead(FETCH_CELL_AHEAD) {
            let a = a as usize;
            fetch(&cell[a]);
            fetch(&neighbors[a]);
        }
        if let Some(b) = ready.ahead(FETCH_NEIGHBOURS_AHEAD) {
            let front = cell[b as usize][1];
            for (i, &nb) in neighbors[b as usize].iter().enumerate() {
                if front & (1 << i) != 0 {
                    fetch(&cell[nb as usize]);
                }
            }
        }
        cell[t as usize][0] = DRAWN;
        out.push(t);
        // The neighbours in front of it (bits 4–7), one set bit at a time.
        let around = &neighbors[t as usize];
        let mut front = cell[t as usize][1];
        while front != 0 {
            let nb = around[front.trailing_zeros() as usize] as usize;
            front &= front - 1;
            match cell[nb][0] {
                DRAWN => {}
                1 => {
                    cell[nb][0] = 0;
                    ready.push(nb as u32);
                }
                k => cell[nb][0] = k.saturating_sub(1),
            }
        }
    }
    (out, broken)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::BOUNDARY;

    #[test]
    fn ready_cells_come_far_slabs_first_and_last_in_within_a_slab() {
        // Depths over [0, 64): one slab per unit. Cells 0 and 1 share the
        // far slab, 2 and 3 a near one; 4 is NaN (the nearest slab, no panic).
        let depths = [63.2f32, 63.9, 3.5, 3.1, f32::NAN, 0.0];
        let mut q = FarSlabsFirst::new(&depths);
        for t in [2, 0, 4, 3, 1] {
            q.push(t);
        }
        assert_eq!(q.pop(), Some(1), "the far slab, last in");
        assert_eq!(q.pop(), Some(0));
        // A cell pushed farther than the slab being drained goes next.
        q.push(5);
        q.push(0);
        assert_eq!(q.pop(), Some(0));
        assert_eq!(q.pop(), Some(3), "then the near slab, last in first");
        assert_eq!(q.pop(), Some(2));
        assert_eq!(q.pop(), Some(5));
        assert_eq!(q.pop(), Some(4));
        assert_eq!(q.pop(), None);
    }

    #[test]
    fn a_cycle_is_broken_at_the_farthest_cell_and_nothing_is_lost() {
        // Three cells in a ring, each behind the next (0 behind 1 behind 2
        // behind 0), and a fourth behind cell 0: no topological order exists.
        let neighbors = vec![
            [1, 2, 3, BOUNDARY],
            [0, 2, BOUNDARY, BOUNDARY],
            [1, 0, BOUNDARY, BOUNDARY],
            [0, BOUNDARY, BOUNDARY, BOUNDARY],
        ];
        // Bits 0–3: neighbour i is behind; 4–7: in front.
        let masks = vec![
            16 | (1 << 1) | (1 << 2), // 1 in front; 2 and 3 behind
            1 | (16 << 1),            // 0 behind; 2 in front
            1 | (16 << 1),            // 1 behind; 0 in front
            16,                       // 0 in front
        ];
        let depths = [5.0f32, 4.0, 3.0, 9.0];
        for convex in [false, true] {
            let (order, broken) = if convex {
                graph_order(
                    &masks,
                    &neighbors,
                    &mut FirstFirst::default(),
                    (&mut Vec::new(), vec![7; 9]),
                    || vec![3, 0, 1, 2],
                )
            } else {
                graph_order(
                    &masks,
                    &neighbors,
                    &mut FarSlabsFirst::new(&depths),
                    (&mut Vec::new(), Vec::new()),
                    || vec![3, 0, 1, 2],
                )
            };
            let mut seen = order.clone();
            seen.sort();
            assert_eq!(seen, vec![0, 1, 2, 3], "every cell exactly once: {order:?}");
            assert_eq!(order[0], 3, "the only source goes first");
            assert_eq!(broken, 1, "one cell drawn to break the ring: {order:?}");
        }
    }
}
