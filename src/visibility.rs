//! The visibility order of the cells (paper §5: "with a visibility sort of the
//! cells, the full emission–absorption model … can be reproduced with the same
//! vertex data"), on the CPU: the algorithms alone, for one view. The GPU paths'
//! per-frame ordering (`render::ordering`: sorting ahead, the uploads) and
//! `cellproj info` (the convexity test) use them; `render/gpu_sort.rs` computes
//! the centroid order on the device instead.
//!
//! - **MPVO** (Williams 1992): every interior face orders the two cells it
//!   separates — the one on the eye's side is in front. A topological sort of
//!   that graph (Kahn's algorithm, with Williams' FIFO queue) is an exact visibility order for a convex
//!   mesh without cycles. On a non-convex mesh cells that no chain of faces
//!   relates (across a gap, or two components) are left unordered by the graph;
//!   here the cells ready to go are taken far to near by centroid depth, in
//!   `MPVO_SLABS` slabs of the depth range and last in, first out within one (a
//!   bucket queue instead of Williams' FIFO), which orders them as the centroid
//!   sort would, to within a slab, while keeping every face constraint. A cycle (possible
//!   on non-convex or degenerate meshes) stalls the queue: the farthest cell not
//!   yet drawn is then drawn anyway, counted, and the sort goes on — it never
//!   loops and never drops a cell.
//! - **Centroid**: an LSD radix sort of the cells' centroid depths, farthest
//!   first (what VTK's projected-tetrahedra mapper does each frame).
//! - **None**: the drawn order, to show the error.

use crate::camera::View;
use crate::knobs::Sort;
use crate::mesh::{TetMesh, BOUNDARY, FACE_VERTS};
use glam::DVec3;
use rayon::prelude::*;
use std::sync::Arc;

pub use crate::convexity::{convexity, Convexity};

/// What a frame's sort did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SortInfo {
    pub sort: Sort,
    /// CPU time of the sort (ms).
    pub ms: f64,
    /// Cells drawn out of MPVO order to break a cycle (0 for a DAG).
    pub cycles_broken: usize,
    /// Sorted ahead, during the previous frame's draw: how long that frame then
    /// waited for the sort (ms, the part its draw did not hide). `None`: sorted
    /// in its own frame.
    pub ahead_wait_ms: Option<f64>,
}

/// The view-independent data of the sorts, built once per scene: the mesh
/// itself (shared, not copied) and four bits a cell. A frame's face order is
/// computed from the points: each interior face's normal from its vertices in
/// ascending index order, so the two cells of the face compute the same
/// numbers and take them with opposite signs, and always agree on which is in
/// front.
pub struct Sorter {
    mesh: Arc<TetMesh>,
    /// Per cell, bit i: face i's normal in ascending vertex order points out of
    /// the cell (else into it). Read from the vertex order alone: validation
    /// orients every cell positively, so face i in `FACE_VERTS` order is
    /// counter-clockwise from outside, and an even permutation of it keeps that.
    /// Each interior face's bit comes from one cell (the non-degenerate one,
    /// else the lower index) and is inverted for the other.
    outward: Vec<u8>,
    /// Mesh tet → drawn slot (`u32::MAX` for degenerate tets, which are not
    /// drawn); `None` where no tet is degenerate (the slot is the tet).
    slot: Option<Vec<u32>>,
    drawn: usize,
    pub convexity: Convexity,
}

/// Whether face `i` of a positively oriented cell with vertices `tv`, taken
/// in ascending vertex order, is counter-clockwise seen from outside: its
/// `FACE_VERTS` order is, and an even permutation keeps the orientation.
fn ascending_is_outward(tv: [u32; 4], i: usize) -> bool {
    let [x, y, z] = FACE_VERTS[i].map(|k| tv[k]);
    let inversions = (x > y) as u8 + (x > z) as u8 + (y > z) as u8;
    inversions.is_multiple_of(2)
}

/// An f32's bits as a u32 whose unsigned order is the float's order.
pub fn sortable(f: f32) -> u32 {
    let b = f.to_bits();
    if b & 0x8000_0000 != 0 {
        !b
    } else {
        b | 0x8000_0000
    }
}

/// Sorts `(key, value)` pairs by key, ascending and stable: four 8-bit LSD
/// passes of counting sort.
pub fn radix_sort(pairs: &mut Vec<(u32, u32)>) {
    let mut tmp = vec![(0u32, 0u32); pairs.len()];
    for pass in 0..4 {
        let shift = 8 * pass;
        let mut count = [0usize; 257];
        for &(k, _) in pairs.iter() {
            count[((k >> shift) & 0xff) as usize + 1] += 1;
        }
        if count.contains(&pairs.len()) {
            continue; // every key has this digit: the pass changes nothing
        }
        for i in 0..256 {
            count[i + 1] += count[i];
        }
        for &p in pairs.iter() {
            let d = ((p.0 >> shift) & 0xff) as usize;
            tmp[count[d]] = p;
            count[d] += 1;
        }
        std::mem::swap(pairs, &mut tmp);
    }
}

impl Sorter {
    pub fn new(mesh: Arc<TetMesh>) -> Sorter {
        let m = &*mesh;
        // The owner of an interior face: the non-degenerate cell, else the
        // lower index.
        let owner = |t: usize, nb: usize| -> bool {
            match (m.degenerate[t], m.degenerate[nb]) {
                (false, true) => true,
                (true, false) => false,
                _ => t < nb,
            }
        };
        let outward = (0..m.tets.len())
            .into_par_iter()
            .map(|t| {
                let mut bits = 0u8;
                for i in 0..4 {
                    let nb = m.neighbors[t][i];
                    let out = if nb == BOUNDARY || owner(t, nb as usize) {
                        ascending_is_outward(m.tets[t], i)
                    } else {
                        let j = m.neighbors[nb as usize]
                            .iter()
                            .position(|&x| x as usize == t)
                            .unwrap_or(0);
                        !ascending_is_outward(m.tets[nb as usize], j)
                    };
                    bits |= (out as u8) << i;
                }
                bits
            })
            .collect();
        let slot = (m.report.degenerate > 0).then(|| {
            let mut drawn = 0u32;
            m.degenerate
                .iter()
                .map(|&d| {
                    if d {
                        u32::MAX
                    } else {
                        drawn += 1;
                        drawn - 1
                    }
                })
                .collect()
        });
        let drawn = m.degenerate.iter().filter(|&&d| !d).count();
        let convexity = convexity(m);
        Sorter {
            mesh,
            outward,
            slot,
            drawn,
            convexity,
        }
    }

    /// The sort a model gets when none is asked for: MPVO, exact where the
    /// mesh is convex, and measured better than the centroid sort on the
    /// non-convex meshes of docs/results.md.
    /// The cells it orders (the drawn ones).
    pub fn cells(&self) -> usize {
        self.drawn
    }

    pub fn default_sort(&self) -> Sort {
        Sort::Mpvo
    }

    /// The report's sentence on a sort for this mesh.
    pub fn note(&self, sort: Sort, asked: bool) -> String {
        let why = if asked {
            "asked for"
        } else {
            "the default for volume"
        };
        match (sort, self.convexity.convex) {
            (Sort::Mpvo, true) => format!(
                "sort mpvo ({why}): the mesh is convex ({}), so the face order is an exact visibility order",
                self.convexity.why
            ),
            (Sort::Mpvo, false) => format!(
                "sort mpvo ({why}): the mesh is not convex ({}); cells the faces do not order are taken far to near by centroid ({MPVO_SLABS} depth slabs), cycles broken at the farthest cell",
                self.convexity.why
            ),
            (Sort::Centroid, _) => format!(
                "sort centroid ({why}): cells far to near by centroid depth, not exact where cells of different sizes overlap"
            ),
            (Sort::None, _) => format!(
                "sort none ({why}): cells drawn unsorted, so the volume image is wrong where cells overlap"
            ),
        }
    }

    /// Depth of each cell's centroid for the view: along the view axis
    /// (orthographic) or the distance from the eye (perspective).
    fn depths(&self, view: &View) -> Vec<f32> {
        let (eye, w, ortho) = (view.frame.eye, view.frame.w, view.is_ortho());
        let m = &*self.mesh;
        (0..m.tets.len())
            .into_par_iter()
            .map(|t| {
                let c = m.tet_points(t).iter().sum::<DVec3>() * 0.25;
                if ortho {
                    (eye - c).dot(w) as f32
                } else {
                    (c - eye).length() as f32
                }
            })
            .collect()
    }

    /// Mesh cells far to near by centroid depth (every cell, drawn or not).
    fn centroid_order(&self, depths: &[f32]) -> Vec<u32> {
        // Descending depth = ascending complement of the sortable bits.
        let mut pairs: Vec<(u32, u32)> = depths
            .par_iter()
            .enumerate()
            .map(|(t, &d)| (!sortable(d), t as u32))
            .collect();
        radix_sort(&mut pairs);
        pairs.into_iter().map(|p| p.1).collect()
    }

    /// The drawn slots of mesh cells in `order`, degenerate ones left out.
    fn slots(&self, order: Vec<u32>) -> Vec<u32> {
        match &self.slot {
            None => order,
            Some(slot) => order
                .into_iter()
                .map(|t| slot[t as usize])
                .filter(|&s| s != u32::MAX)
                .collect(),
        }
    }

    /// The drawn cells' slots back to front for `view`, and what the sort did.
    pub fn order(&self, sort: Sort, view: &View) -> (Vec<u32>, SortInfo) {
        let t0 = std::time::Instant::now();
        let mut cycles_broken = 0;
        let order = match sort {
            Sort::None => (0..self.drawn as u32).collect(),
            Sort::Centroid => {
                let d = self.depths(view);
                self.slots(self.centroid_order(&d))
            }
            Sort::Mpvo => {
                let (o, broken) = self.mpvo(view);
                cycles_broken = broken;
                self.slots(o)
            }
        };
        let info = SortInfo {
            sort,
            ms: t0.elapsed().as_secs_f64() * 1e3,
            cycles_broken,
            ahead_wait_ms: None,
        };
        (order, info)
    }

    /// MPVO: Kahn's topological sort of the "behind" relation of the faces;
    /// the ready cells taken far to near where the mesh is not convex, in
    /// any (the cheapest) order where it is. Centroid depths only where needed:
    /// for the non-convex queue, or on a stall.
    fn mpvo(&self, view: &View) -> (Vec<u32>, usize) {
        let m = &*self.mesh;
        let (ortho, eye, w) = (view.is_ortho(), view.frame.eye, view.frame.w);
        // Per cell: bit i set when the neighbour across face i is behind it
        // (low nibble) or in front of it (high nibble).
        let mut masks: Vec<u8> = Vec::with_capacity(m.tets.len());
        crate::mem::advise_huge(&masks);
        masks.par_extend((0..m.tets.len()).into_par_iter().map(|t| {
            let (tv, outward) = (m.tets[t], self.outward[t]);
            let mut mask = 0u8;
            for (i, slots) in FACE_VERTS.iter().enumerate() {
                if m.neighbors[t][i] == BOUNDARY {
                    continue; // orders nothing
                }
                // The face's normal n and a vertex a of it, in ascending
                // vertex order: the same numbers in both of its cells.
                let mut f = slots.map(|k| tv[k]);
                f.sort_unstable();
                let [a, b, c] = f.map(|v| m.points[v as usize]);
                let n = (b - a).cross(c - a);
                // Which side of the face the eye is on (the direction to
                // it, orthographic): > 0 the normal's.
                let s = if ortho { n.dot(w) } else { n.dot(eye - a) };
                // side < 0: the eye is on the cell's side of the face, so
                // the neighbour is behind it; > 0: in front; 0: unrelated.
                let side = if outward & (1 << i) != 0 { s } else { -s };
                if side < 0.0 {
                    mask |= 1 << i;
                } else if side > 0.0 {
                    mask |= 16 << i;
                }
            }
            mask
        }));
        if self.convexity.convex {
            graph_order(
                &masks,
                &m.neighbors,
                FirstFirst::for_cells(masks.len()),
                || self.centroid_order(&self.depths(view)),
            )
        } else {
            let depths = self.depths(view);
            graph_order(&masks, &m.neighbors, FarSlabsFirst::new(&depths), || {
                self.centroid_order(&depths)
            })
        }
    }
}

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
    /// A queue for `n` cells, its room taken once (huge pages where the
    /// system gives them: [`crate::mem::advise_huge`]).
    pub fn for_cells(n: usize) -> FirstFirst {
        let cells = Vec::with_capacity(n);
        crate::mem::advise_huge(&cells);
        FirstFirst { cells, head: 0 }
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
/// (called once, on the first stall). Returns the order of every cell and the
/// number of cells drawn to break cycles.
pub fn graph_order(
    masks: &[u8],
    neighbors: &[[u32; 4]],
    mut ready: impl Ready,
    far_to_near: impl FnOnce() -> Vec<u32>,
) -> (Vec<u32>, usize) {
    let n = masks.len();
    // Per cell: how many neighbours behind it are not yet drawn, or DRAWN;
    // and which neighbours are in front of it (bits 0-3): two bytes a cell in
    // one array, so a step reads one line for a cell's state and its front.
    const DRAWN: u8 = u8::MAX;
    let mut cell: Vec<[u8; 2]> = Vec::with_capacity(n);
    crate::mem::advise_huge(&cell);
    cell.par_extend(
        masks
            .par_iter()
            .map(|m| [(m & 15).count_ones() as u8, m >> 4]),
    );
    for t in (0..n).filter(|&t| cell[t][0] == 0) {
        ready.push(t as u32);
    }
    let mut out = Vec::with_capacity(n);
    crate::mem::advise_huge(&out);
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
    use crate::mesh::tet_planes;

    /// Every interior face orders its two cells as its own plane says (the
    /// old per-cell unit planes, in f64 here): the cell on the eye's side comes
    /// after the other, on a convex mesh from outside and inside, orthographic
    /// and perspective, with no cycle broken.
    #[test]
    fn mpvo_keeps_every_face_constraint() {
        use crate::camera::{Camera, Projection};
        let mesh = Arc::new(crate::synth::build("cube:6").unwrap());
        let sorter = Sorter::new(mesh.clone());
        assert!(sorter.convexity.convex, "{}", sorter.convexity.why);
        assert!(sorter.slot.is_none(), "no degenerate cell, no slot table");
        let cases = [
            (DVec3::new(3.0, 1.7, 2.6), Projection::Ortho { height: 2.0 }),
            (
                DVec3::new(-2.0, 2.5, 1.2),
                Projection::Perspective { fov_deg: 40.0 },
            ),
            (
                DVec3::new(0.53, 0.47, 0.56),
                Projection::Perspective { fov_deg: 60.0 },
            ),
        ];
        let target = DVec3::splat(0.5);
        for (eye, projection) in cases {
            let camera = Camera::new(eye, target, DVec3::Y, projection).unwrap();
            let view = camera.view(32, 32).unwrap();
            let (order, info) = sorter.order(Sort::Mpvo, &view);
            assert_eq!(info.cycles_broken, 0, "{eye}");
            let mut at = vec![usize::MAX; mesh.tets.len()];
            for (k, &t) in order.iter().enumerate() {
                at[t as usize] = k;
            }
            assert!(at.iter().all(|&k| k != usize::MAX), "every cell once");
            let (mut checked, to) = (0, |p: DVec3| {
                if view.is_ortho() {
                    view.frame.w
                } else {
                    view.frame.eye - p
                }
            });
            for t in 0..mesh.tets.len() {
                let planes = tet_planes(&mesh.tet_points(t));
                for (i, &(n, a)) in planes.iter().enumerate() {
                    let nb = mesh.neighbors[t][i];
                    if nb == BOUNDARY {
                        continue;
                    }
                    let p = n * a; // a point of the face's plane
                    let side = n.dot(to(p));
                    if side.abs() < 1e-9 {
                        continue; // edge-on: unordered
                    }
                    // The eye outside the face (side > 0): the neighbour is in
                    // front, so drawn after this cell (back to front).
                    assert_eq!(
                        side > 0.0,
                        at[nb as usize] > at[t],
                        "{eye}: cells {t} and {nb}, side {side}"
                    );
                    checked += 1;
                }
            }
            assert!(checked > 1000, "{checked} faces checked");
        }
    }

    #[test]
    fn radix_sort_is_a_stable_sort() {
        let mut v: Vec<(u32, u32)> = (0..5000u32)
            .map(|i| (i.wrapping_mul(2654435761) % 977, i))
            .collect();
        let mut want = v.clone();
        want.sort_by_key(|p| p.0);
        radix_sort(&mut v);
        assert_eq!(v, want);
        let mut f: Vec<f32> = vec![-3.5, 2.0, -0.0, 0.0, 1e-30, -1e30, 7.25];
        let mut keyed: Vec<(u32, u32)> = f
            .iter()
            .enumerate()
            .map(|(i, &x)| (sortable(x), i as u32))
            .collect();
        radix_sort(&mut keyed);
        let sorted: Vec<f32> = keyed.iter().map(|p| f[p.1 as usize]).collect();
        f.sort_by(f32::total_cmp);
        assert_eq!(sorted, f);
    }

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
                graph_order(&masks, &neighbors, FirstFirst::default(), || {
                    vec![3, 0, 1, 2]
                })
            } else {
                graph_order(&masks, &neighbors, FarSlabsFirst::new(&depths), || {
                    vec![3, 0, 1, 2]
                })
            };
            let mut seen = order.clone();
            seen.sort();
            assert_eq!(seen, vec![0, 1, 2, 3], "every cell exactly once: {order:?}");
            assert_eq!(order[0], 3, "the only source goes first");
            assert_eq!(broken, 1, "one cell drawn to break the ring: {order:?}");
        }
    }
}
