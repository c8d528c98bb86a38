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
//! - **Centroid**: a radix sort (`radix`) of the cells' centroid depths, farthest
//!   first (what VTK's projected-tetrahedra mapper does each frame).
//! - **None**: the drawn order, to show the error.

use crate::camera::View;
use crate::knobs::Sort;
use crate::mesh::{TetMesh, BOUNDARY, FACE_VERTS};
use crate::radix::{sortable, Workspace};
use glam::DVec3;
use std::sync::{Arc, Mutex, OnceLock};

pub use crate::convexity::{convexity, Convexity};
pub use crate::topological::{graph_order, FarSlabsFirst, FirstFirst, MpvoRoom, Ready, MPVO_SLABS};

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
    /// Each cell's centroid, computed on the first sort that needs depths (the
    /// centroid sort, non-convex MPVO): view-independent, so a frame's depths
    /// stream 24 bytes a cell instead of gathering four points a cell from
    /// wherever they lie (the same numbers: the same sum, once).
    centroids: OnceLock<Vec<DVec3>>,
    /// The centroid sort's pairs and scratch, kept from frame to frame.
    workspace: Mutex<Workspace>,
    /// MPVO's masks, cell states and queue, kept from frame to frame.
    mpvo_room: Mutex<MpvoRoom>,
    /// Orders given back once drawn ([`Sorter::give_back`]): the room of the
    /// next frames' orders, which then take no fresh memory (at most
    /// [`SPARE_ORDERS`], one a frame in flight).
    spare_orders: Mutex<Vec<Vec<u32>>>,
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

/// `f` on the room kept in `kept`, or on a fresh one where another sort holds
/// it (sorting ahead while a frame sorts): never waits for it.
fn with_kept<T: Default, R>(kept: &Mutex<T>, f: impl FnOnce(&mut T) -> R) -> R {
    match kept.try_lock() {
        Ok(mut room) => f(&mut room),
        Err(_) => f(&mut T::default()),
    }
}

/// Orders a sorter keeps for the next frames: one a frame in flight.
const SPARE_ORDERS: usize = 2;

/// A centroid's depth for `view` in f32: along the view axis (orthographic)
/// or its distance from the eye (perspective).
fn depth_of(view: &View) -> impl Fn(DVec3) -> f32 + Sync + Send {
    let (eye, w, ortho) = (view.frame.eye, view.frame.w, view.is_ortho());
    move |c| {
        if ortho {
            (eye - c).dot(w) as f32
        } else {
            (c - eye).length() as f32
        }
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
        let bits = |t: usize| {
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
        };
        // Fresh memory backed and timed apart (mem::backed_room), filled on
        // every thread, or on this one for a small mesh.
        let mut outward = crate::mem::backed_room(m.tets.len());
        crate::mem::refill(&mut outward, m.tets.len(), bits);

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
            centroids: OnceLock::new(),
            workspace: Mutex::default(),
            mpvo_room: Mutex::default(),
            spare_orders: Mutex::default(),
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
        let (centroids, depth) = (self.centroids(), depth_of(view));
        crate::mem::huge_map(centroids.len(), |t| depth(centroids[t]))
    }

    /// The cells' centroids, computed on first use.
    fn centroids(&self) -> &[DVec3] {
        self.centroids.get_or_init(|| {
            let m = &*self.mesh;
            // Streamed in order each frame, so small pages: backed and timed
            // apart (the system's first touch, not the set-up's work).
            let mut centroids = crate::mem::backed_room(m.tets.len());
            crate::mem::refill(&mut centroids, m.tets.len(), |t| {
                m.tet_points(t).iter().sum::<DVec3>() * 0.25
            });
            centroids
        })
    }

    /// Computes ahead what `sort`'s frames will read: the centroids, for the
    /// centroid sort and for MPVO on a non-convex mesh (its far-first queue),
    /// the centroid sort's workspace, MPVO's room, and the room of an order.
    /// Returns the time of taking and touching those rooms and of backing the
    /// centroids' fresh memory (ms): the system's cost rather than the sort's.
    pub fn prepare(&self, sort: Sort) -> f64 {
        let ((), _, centroids_touch) = crate::mem::timed_apart(|| {
            if sort == Sort::Centroid || (sort == Sort::Mpvo && !self.convexity.convex) {
                self.centroids();
            }
        });
        let rooms = std::time::Instant::now();
        if sort == Sort::Centroid {
            if let Ok(mut ws) = self.workspace.lock() {
                ws.reserve(self.mesh.tets.len());
            }
        }
        if sort == Sort::Mpvo {
            if let Ok(mut room) = self.mpvo_room.lock() {
                room.reserve(self.mesh.tets.len());
            }
        }
        if sort != Sort::None {
            self.give_back(crate::mem::touched_room(self.mesh.tets.len(), 0u32));
        }
        centroids_touch + rooms.elapsed().as_secs_f64() * 1e3
    }

    /// Mesh cells far to near by centroid depth (every cell, drawn or not),
    /// `depth(t)` cell t's.
    fn centroid_order(&self, depth: impl Fn(usize) -> f32 + Sync + Send) -> Vec<u32> {
        let n = self.mesh.tets.len();
        let mut order = self.order_room();
        with_kept(&self.workspace, |ws| {
            // Descending depth = ascending complement of the sortable bits.
            crate::mem::refill(&mut ws.pairs, n, |t| (!sortable(depth(t)), t as u32));
            ws.sort();
            let pairs = &ws.pairs;
            crate::mem::refill(&mut order, pairs.len(), |i| pairs[i].1);
        });
        order
    }

    /// Room for a frame's order, empty: one given back, or a fresh one.
    fn order_room(&self) -> Vec<u32> {
        let spare = self.spare_orders.lock().ok().and_then(|mut s| s.pop());
        let mut room =
            spare.unwrap_or_else(|| crate::mem::huge_with_capacity(self.mesh.tets.len()));
        room.clear();
        room
    }

    /// Takes back an order that has been drawn (written where the device reads
    /// it): its room serves a later frame's order, which then takes no fresh
    /// memory. Orders too small for the mesh's cells are dropped.
    pub fn give_back(&self, order: Vec<u32>) {
        if order.capacity() < self.mesh.tets.len() {
            return;
        }
        if let Ok(mut spare) = self.spare_orders.lock() {
            if spare.len() < SPARE_ORDERS {
                spare.push(order);
            }
        }
    }

    /// The drawn slots of mesh cells in `order`, degenerate ones left out.
    fn slots(&self, order: Vec<u32>) -> Vec<u32> {
        match &self.slot {
            None => order,
            Some(slot) => {
                let mut slots = self.order_room();
                slots.extend(
                    order
                        .iter()
                        .map(|&t| slot[t as usize])
                        .filter(|&s| s != u32::MAX),
                );
                self.give_back(order);
                slots
            }
        }
    }

    /// The drawn cells' slots back to front for `view`, and what the sort did.
    pub fn order(&self, sort: Sort, view: &View) -> (Vec<u32>, SortInfo) {
        let t0 = std::time::Instant::now();
        let mut cycles_broken = 0;
        let order = match sort {
            Sort::None => (0..self.drawn as u32).collect(),
            Sort::Centroid => {
                // The keys straight from the centroids: no depths array.
                let (centroids, depth) = (self.centroids(), depth_of(view));
                self.slots(self.centroid_order(|t| depth(centroids[t])))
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
        with_kept(&self.mpvo_room, |room| self.mpvo_in(room, view))
    }

    /// [`Sorter::mpvo`] in `room`.
    fn mpvo_in(&self, room: &mut MpvoRoom, view: &View) -> (Vec<u32>, usize) {
        let m = &*self.mesh;
        let (ortho, eye, w) = (view.is_ortho(), view.frame.eye, view.frame.w);
        // Per cell: bit i set when the neighbour across face i is behind it
        // (low nibble) or in front of it (high nibble).
        let mask_of = |t: usize| {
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
        };
        crate::mem::refill(&mut room.masks, m.tets.len(), mask_of);
        let MpvoRoom { masks, cell, queue } = room;
        if self.convexity.convex {
            let mut fifo = FirstFirst::in_room(std::mem::take(queue));
            let out = self.order_room();
            let sorted = graph_order(masks, &m.neighbors, &mut fifo, (cell, out), || {
                let depths = self.depths(view);
                self.centroid_order(|t| depths[t])
            });
            *queue = fifo.into_room();
            sorted
        } else {
            let depths = self.depths(view);
            let mut slabs = FarSlabsFirst::new(&depths);
            let out = self.order_room();
            graph_order(masks, &m.neighbors, &mut slabs, (cell, out), || {
                self.centroid_order(|t| depths[t])
            })
        }
    }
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

    /// An order given back is the room of the next: the same cells in the
    /// same order as a sorter that never had one back, in the same memory,
    /// for both sorts.
    #[test]
    fn a_given_back_order_is_the_next_ones_room() {
        use crate::camera::{Camera, Projection};
        let mesh = Arc::new(crate::synth::build("cube:5").unwrap());
        let camera = Camera::new(
            DVec3::new(2.0, 1.5, 2.5),
            DVec3::splat(0.5),
            DVec3::Y,
            Projection::Perspective { fov_deg: 40.0 },
        )
        .unwrap();
        let view = camera.view(16, 16).unwrap();
        for sort in [Sort::Mpvo, Sort::Centroid] {
            let (kept, fresh) = (Sorter::new(mesh.clone()), Sorter::new(mesh.clone()));
            let spares = || kept.spare_orders.lock().unwrap().len();
            kept.prepare(sort);
            assert_eq!(spares(), 1, "{sort:?}: the set-up's room");
            let (first, _) = kept.order(sort, &view);
            assert_eq!(spares(), 0, "{sort:?}: the first order took it");
            let at = first.as_ptr();
            kept.give_back(first);
            assert_eq!(spares(), 1);
            let (second, _) = kept.order(sort, &view);
            assert_eq!(spares(), 0);
            assert_eq!(
                second.as_ptr(),
                at,
                "{sort:?}: the room was not taken again"
            );
            assert_eq!(second, fresh.order(sort, &view).0, "{sort:?}");
            // Too small a room is not kept.
            kept.give_back(vec![0; 3]);
            assert_eq!(spares(), 0);
        }
    }
}
