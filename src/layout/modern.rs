//! The modern path's records (§8 future work, realised): mesh vertices are
//! shared and pulled by index, and the per-tet data — the four face planes and
//! the scalar's linear form — is read per fragment. All arrays live in one
//! device-local buffer, bound as storage-buffer ranges.
//!
//! | array | per | bytes | content |
//! |---|---|---|---|
//! | `points` | point | 16 | position relative to the mesh centre, scalar; not built with unindexed cell records |
//! | `tets` | tet | 16 | the four vertex indices; not built with unindexed cell records |
//! | `planes` | tet | 64 | unit outward normals `n_0..n_3`; face 0's constant relative to vertex 0; vertex 0 (relative to the centre) in the w of `n_1..n_3` |
//! | `linear` | tet | 16 | `(g, c)` with `s(x) = g · x + c` (x relative to the centre); not built for `thickness`, nor with cell records (the record holds it) |
//!
//! About 96 B per tet plus 16 B per point (≈ 99 B/tet on a structured split),
//! against the legacy path's 720.
//!
//! A scene drawn in a visibility order (sorted `volume`) gets **cell records**:
//! each tet's `planes` entry grows to 128 bytes, its four planes followed by
//! vertices 1–3 (relative to the centre; vertex 0 is already in the planes) and
//! its linear field, so the vertex stage reads a cell from one place instead of
//! its indices, four shared points, its planes and its field from four arrays;
//! the `linear` array is then not built (the record's last vec4 is the field).
//! A depth order jumps from cell to cell, and each jump costs a miss in every
//! array it reads (docs/results.md, "A record per cell"); the mesh order streams
//! them alike. +48 B per tet (+64 in the planes, −16 of the linear array), for
//! the sorted scenes only. Where the CPU sorts and only the raster passes read
//! the cells, the records are all that is read: the layout is then
//! **unindexed** (`ModernLayout::unindexed`), without the points and the
//! indices, 128 B a tet in all (the device sort's keys and the compute path's
//! footprints read them, and keep them).
//!
//! Each tet is drawn as a triangle strip of its four faces, 8 vertices with the stitching repeats (`[a a b c d a b b]`),
//! instead of 12 vertex instances, or (the orthographic main pass) as its
//! footprint's convex hull, two triangles over the same four corners.

use crate::error::{Error, Result};
use crate::mem::FirstTouch;
use crate::mesh::{tet_gradient, tet_planes, TetMesh};
use glam::DVec3;
use rayon::prelude::*;

pub const STRIP_VERTICES_PER_TET: usize = 8;

/// Cells per indexed strip draw: the u16 index pattern below covers this many
/// (4 vertex ids a cell, all below 2^16), and each draw shifts it to its first
/// cell by the draw's vertex offset.
pub const STRIP_BATCH: u32 = 8192;

/// The strip of `STRIP_BATCH` cells as u16 indices (little-endian): cell k's
/// vertices are ids `4k + corner`, stitched `[a a b c d a b b]`. Indexed, the
/// vertex stage runs once per distinct id — once per corner instead of eight
/// times a cell — where the device caches shaded vertices (llvmpipe does).
pub fn strip_indices() -> Vec<u8> {
    pattern(&[0, 0, 1, 2, 3, 0, 1, 1])
}

/// Indices a cell in the hull pattern: the footprint's two triangles.
pub const HULL_INDICES_PER_TET: usize = 6;

/// The hull pattern of `STRIP_BATCH` cells as u16 indices: cell k's two
/// triangles over corners `4k + [0 1 2, 2 1 3]` (modern.vert's HULL picks
/// which vertex each corner is).
pub fn hull_indices() -> Vec<u8> {
    pattern(&[0, 1, 2, 2, 1, 3])
}

/// `corners` repeated for `STRIP_BATCH` cells, cell k's as `4k + corner`.
fn pattern(corners: &[u16]) -> Vec<u8> {
    (0..STRIP_BATCH as u16)
        .flat_map(|k| corners.iter().map(move |c| 4 * k + c))
        .flat_map(u16::to_le_bytes)
        .collect()
}

/// The modern arrays of a mesh: the points, and the per-tet arrays written on
/// demand (`fill`) straight into the memory they are read from — the vertex
/// indices (16 bytes a tet), `plane_stride` vec4s a tet of planes (and, in cell
/// records, the corners and the field), and the linear fields (16 bytes a tet,
/// none without a scalar): a mesh never has them in host memory twice.
pub struct ModernLayout<'m> {
    pub points: Vec<u8>,
    /// vec4s per tet in the planes: 4, or 8 in cell records.
    pub plane_stride: usize,
    /// Mesh tet index of each drawn tet (degenerate ones are skipped).
    pub drawn: Vec<u32>,
    pub origin: DVec3,
    mesh: &'m TetMesh,
    scalar: Option<&'m [f64]>,
    cell_records: bool,
    /// The vertex indices and the points are built (see [`ModernLayout::unindexed`]).
    indexed: bool,
}

impl ModernLayout<'_> {
    /// Bytes a tet of the linear fields: 16, or 0 without a scalar or with
    /// cell records (whose last vec4 is the field).
    pub fn linear_bytes(&self) -> usize {
        if self.scalar.is_some() && !self.cell_records {
            16
        } else {
            0
        }
    }

    /// Bytes a tet of the vertex indices: 16, or 0 where they are not built.
    pub fn index_bytes(&self) -> usize {
        if self.indexed {
            16
        } else {
            0
        }
    }

    /// Without the vertex indices and the points: where every pass reads a
    /// cell from its record (cell records, sorted on the CPU, drawn by the
    /// raster passes), the shared points and the indices into them are never
    /// read. −16 B a tet and −16 B a point. Layouts without cell records keep them.
    pub fn unindexed(mut self) -> Self {
        if self.cell_records {
            self.indexed = false;
            self.points = Vec::new();
        }
        self
    }

    pub fn bytes(&self) -> usize {
        self.points.len()
            + self.drawn.len() * (self.index_bytes() + 16 * self.plane_stride + self.linear_bytes())
    }
    /// Writes the per-tet arrays of the drawn tets from `first`, as many as
    /// `planes` holds (`16 · plane_stride` bytes a tet), into `tets` (empty
    /// where unindexed), `planes` and `linear` (empty without a scalar), in
    /// parallel blocks, each written through `touch` (which backs fresh memory
    /// apart).
    pub fn fill(
        &self,
        first: usize,
        (tets, planes, linear): (&mut [u8], &mut [u8], &mut [u8]),
        touch: &FirstTouch,
    ) {
        // Each block of tets writes its own piece of every array, in place: the
        // arrays are never in memory twice.
        const BLOCK: usize = 4096;
        let plane_stride = self.plane_stride;
        let n = planes.len() / (16 * plane_stride);
        let drawn = &self.drawn[first..first + n];
        // An array of `bytes` a tet in a piece a block (empty pieces for none).
        fn pieces(array: &mut [u8], bytes: usize, blocks: usize) -> Vec<&mut [u8]> {
            match bytes {
                0 => (0..blocks).map(|_| &mut [][..]).collect(),
                b => array.chunks_mut(BLOCK * b).collect(),
            }
        }
        let blocks = drawn.len().div_ceil(BLOCK);
        let mut tet_pieces = pieces(tets, self.index_bytes(), blocks);
        let mut linear_pieces = pieces(linear, self.linear_bytes(), blocks);
        tet_pieces
            .par_iter_mut()
            .zip(planes.par_chunks_mut(BLOCK * 16 * plane_stride))
            .zip(linear_pieces.par_iter_mut())
            .zip(drawn.par_chunks(BLOCK))
            .for_each(|(((t_out, pl_out), li_out), block)| {
                touch.block(&mut [t_out, pl_out, li_out], || self.block(block))
            });
    }

    /// The arrays of one block of drawn tets: their indices, planes (and in
    /// cell records corners and field) and linear fields, one vector each.
    fn block(&self, block: &[u32]) -> Vec<Vec<u8>> {
        let (mesh, scalar, origin) = (self.mesh, self.scalar, self.origin);
        let (plane_stride, cell_records) = (self.plane_stride, self.cell_records);
        let (mut t, mut pl, mut li) = (
            Vec::with_capacity(block.len() * self.index_bytes()),
            Vec::with_capacity(block.len() * 16 * plane_stride),
            Vec::with_capacity(block.len() * 16),
        );
        for &k in block {
            let k = k as usize;
            if self.indexed {
                for v in mesh.tets[k] {
                    t.extend_from_slice(&v.to_le_bytes());
                }
            }
            // Planes relative to the tet's vertex 0: faces 1–3 pass through it
            // (constant 0), so the record holds the four unit normals, face 0's
            // constant, and vertex 0 itself (in the w slots of normals 1–3). The
            // fragment shader then works in coordinates local to the tet, which
            // keeps Eq. 3 accurate for thin or distant cells.
            let p = mesh.tet_points(k).map(|x| x - origin);
            let local = p.map(|x| x - p[0]);
            let planes = tet_planes(&local);
            for (i, (n, a)) in planes.iter().enumerate() {
                let w = match i {
                    0 => *a,
                    1 => p[0].x,
                    2 => p[0].y,
                    _ => p[0].z,
                };
                f32s([n.x, n.y, n.z, w], &mut pl);
            }
            let field = scalar.map(|s| {
                let (g, c) = tet_gradient(&p, mesh.tets[k].map(|i| s[i as usize]));
                [g.x, g.y, g.z, c]
            });
            if let Some(f) = field.filter(|_| !cell_records) {
                f32s(f, &mut li);
            }
            if cell_records {
                for x in &p[1..] {
                    f32s([x.x, x.y, x.z, 0.0], &mut pl);
                }
                f32s(field.unwrap_or([0.0; 4]), &mut pl);
            }
        }
        vec![t, pl, li]
    }

    pub fn bytes_per_tet(&self) -> f64 {
        self.bytes() as f64 / self.drawn.len() as f64
    }
}

fn f32s(v: impl IntoIterator<Item = f64>, out: &mut Vec<u8>) {
    for x in v {
        out.extend_from_slice(&(x as f32).to_le_bytes());
    }
}

/// The arrays of `mesh`; `cell_records`: each tet's planes, corners and field
/// together (the sorted scenes).
pub fn build<'m>(
    mesh: &'m TetMesh,
    scalar: Option<&'m [f64]>,
    cell_records: bool,
) -> Result<ModernLayout<'m>> {
    let plane_stride = if cell_records { 8 } else { 4 };
    let drawn: Vec<u32> = (0..mesh.tets.len() as u32)
        .filter(|&t| !mesh.degenerate[t as usize])
        .collect();
    if drawn.is_empty() {
        return Err(Error::usage("the mesh has no non-degenerate tets to draw"));
    }
    if drawn.len() > (u32::MAX as usize) / STRIP_VERTICES_PER_TET {
        return Err(Error::usage(format!(
            "{} tets are too many for one draw call",
            drawn.len()
        )));
    }
    let origin = mesh.bounding_sphere().0;
    let mut points = Vec::with_capacity(mesh.points.len() * 16);
    for (i, p) in mesh.points.iter().enumerate() {
        let q = *p - origin;
        f32s(
            [q.x, q.y, q.z, scalar.map(|s| s[i]).unwrap_or(0.0)],
            &mut points,
        );
    }
    Ok(ModernLayout {
        points,
        plane_stride,
        drawn,
        origin,
        mesh,
        scalar,
        cell_records,
        indexed: true,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::ScalarField;

    /// The per-tet arrays filled into host memory: (tets, planes, linear).
    fn arrays(l: &ModernLayout) -> (Vec<u8>, Vec<u8>, Vec<u8>) {
        let n = l.drawn.len();
        let mut t = vec![0u8; n * l.index_bytes()];
        let mut p = vec![0u8; n * 16 * l.plane_stride];
        let mut li = vec![0u8; n * l.linear_bytes()];
        l.fill(0, (&mut t, &mut p, &mut li), &FirstTouch::new(false));
        (t, p, li)
    }

    fn f32s(b: &[u8]) -> Vec<f32> {
        b.chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect()
    }

    #[test]
    fn planes_are_local_to_vertex_zero() {
        let far = DVec3::new(1e4, 2e4, -3e4);
        let p: Vec<DVec3> = [DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z]
            .iter()
            .map(|&v| v * 1e-3 + far)
            .collect();
        let s: Vec<f64> = p.iter().map(|v| v.x - v.z).collect();
        let m = TetMesh::new(
            "thin",
            p.clone(),
            vec![[0, 1, 2, 3]],
            vec![ScalarField {
                name: "s".into(),
                values: s,
            }],
        )
        .unwrap();
        let l = build(&m, Some(&m.scalars[0].values), false).unwrap();
        assert_eq!(l.drawn, vec![0]);
        assert_eq!(l.bytes(), 4 * 16 + 16 + 64 + 16);
        let (lt, lp, ll) = arrays(&l);
        let pl = f32s(&lp);
        // Face 0 (opposite vertex 0) is x + y + z = 1e-3 in local coordinates.
        let n0 = DVec3::new(pl[0] as f64, pl[1] as f64, pl[2] as f64);
        assert!((n0 - DVec3::ONE / 3f64.sqrt()).length() < 1e-6);
        assert!(
            (pl[3] as f64 - 1e-3 / 3f64.sqrt()).abs() < 1e-9,
            "{}",
            pl[3]
        );
        // Vertex 0 relative to the origin, in the w slots of planes 1–3.
        let v0 = DVec3::new(pl[7] as f64, pl[11] as f64, pl[15] as f64) + l.origin;
        assert!((v0 - p[0]).length() < 1e-2 * 1e-3 * 1e3, "{v0}");
        // The linear field s = g·x + c relative to the origin: g = (1, 0, −1).
        let li = f32s(&ll);
        assert_eq!([li[0], li[1], li[2]], [1.0, 0.0, -1.0]);
        // The tet record: its four vertex indices.
        assert_eq!(
            lt,
            [0u32, 1, 2, 3]
                .iter()
                .flat_map(|v| v.to_le_bytes())
                .collect::<Vec<_>>()
        );
        // A cell record: the same planes, then vertices 1–3 and the field.
        let r = build(&m, Some(&m.scalars[0].values), true).unwrap();
        assert_eq!(r.plane_stride, 8);
        assert_eq!(r.bytes(), l.bytes() + 64 - 16, "the record holds the field");
        assert_eq!(r.linear_bytes(), 0);
        let rp = f32s(&arrays(&r).1);
        assert_eq!(rp[..16], pl[..16], "the planes first");
        for (k, c) in p.iter().enumerate().skip(1) {
            let at = 16 + 4 * (k - 1);
            let v = DVec3::new(rp[at] as f64, rp[at + 1] as f64, rp[at + 2] as f64) + r.origin;
            assert!((v - *c).length() < 1e-2 * 1e-3 * 1e3, "vertex {k}: {v}");
        }
        assert_eq!(rp[28..32], li[..4], "the field last");
        // Unindexed, the same records, and no points nor indices.
        let u = build(&m, Some(&m.scalars[0].values), true)
            .unwrap()
            .unindexed();
        assert_eq!(u.bytes(), 128);
        assert!(u.points.is_empty());
        let (ut, up, _) = arrays(&u);
        assert!(ut.is_empty());
        assert_eq!(f32s(&up), rp);
        // Without cell records, the indices stay.
        let kept = build(&m, Some(&m.scalars[0].values), false)
            .unwrap()
            .unindexed();
        assert_eq!(kept.bytes(), l.bytes());
        assert_eq!(arrays(&kept).0, lt);
    }

    #[test]
    fn thickness_builds_no_scalar_arrays() {
        let p = vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z];
        let m = TetMesh::new("t", p, vec![[0, 1, 2, 3]], vec![]).unwrap();
        let l = build(&m, None, false).unwrap();
        assert!(arrays(&l).2.is_empty());
        assert_eq!(l.bytes_per_tet(), (4 * 16 + 16 + 64) as f64);
    }
}
