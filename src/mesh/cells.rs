//! Splitting other cell types into tetrahedra so that neighbours agree on the
//! diagonals of their shared quadrilateral faces (no cracks).
//!
//! - Structured grids (VTK `STRUCTURED_GRID`, PLOT3D): the Kuhn/Freudenthal split,
//!   6 tets per hexahedron along its main diagonal `(i,j,k) → (i+1,j+1,k+1)`. Every
//!   face of the grid is cut along the diagonal through its lowest `(i,j,k)` corner,
//!   the same from both sides, so the mesh is conforming, and no points are added.
//! - Unstructured cells: each quadrilateral face is cut along the diagonal through
//!   its vertex of smallest global index — a rule that depends only on the face, so
//!   both cells sharing it agree. Pyramids need nothing more (2 tets); hexahedra and
//!   wedges get one new point at their centroid (scalars averaged) and become
//!   pyramids/tets around it: 12 tets per hexahedron, 8 per wedge.

/// The Kuhn split of the grid cell whose lowest corner has grid index `(i, j, k)`.
/// `idx(i, j, k)` gives the point index.
pub fn kuhn_hex(corner: impl Fn(usize, usize, usize) -> u32, out: &mut Vec<[u32; 4]>) {
    // The six monotone lattice paths from (0,0,0) to (1,1,1), one per axis order.
    const ORDERS: [[usize; 3]; 6] = [
        [0, 1, 2],
        [0, 2, 1],
        [1, 0, 2],
        [1, 2, 0],
        [2, 0, 1],
        [2, 1, 0],
    ];
    for ord in ORDERS {
        let mut c = [0usize; 3];
        let mut tet = [0u32; 4];
        tet[0] = corner(0, 0, 0);
        for (step, &axis) in ord.iter().enumerate() {
            c[axis] = 1;
            tet[step + 1] = corner(c[0], c[1], c[2]);
        }
        out.push(tet);
    }
}

/// All tets of a structured grid of `ni × nj × nk` points (i fastest).
pub fn structured_grid_tets(ni: usize, nj: usize, nk: usize) -> Vec<[u32; 4]> {
    let cells = ni.saturating_sub(1) * nj.saturating_sub(1) * nk.saturating_sub(1);
    let mut tets = crate::mem::backed_room(cells * 6);
    for k in 0..nk.saturating_sub(1) {
        for j in 0..nj.saturating_sub(1) {
            for i in 0..ni.saturating_sub(1) {
                kuhn_hex(
                    |a, b, c| ((i + a) + ni * ((j + b) + nj * (k + c))) as u32,
                    &mut tets,
                );
            }
        }
    }
    tets
}

/// Splits a quadrilateral `q` (in cyclic order) into two triangles along the
/// diagonal through its smallest global index.
fn split_quad(q: [u32; 4]) -> [[u32; 3]; 2] {
    let m = (0..4).min_by_key(|&i| q[i]).unwrap_or(0);
    let a = q[m];
    let b = q[(m + 1) % 4];
    let c = q[(m + 2) % 4];
    let d = q[(m + 3) % 4];
    [[a, b, c], [a, c, d]]
}

/// Pyramid with base `b0..b3` (cyclic) and apex `a`.
pub fn pyramid(base: [u32; 4], apex: u32, out: &mut Vec<[u32; 4]>) {
    for t in split_quad(base) {
        out.push([t[0], t[1], t[2], apex]);
    }
}

/// Hexahedron in VTK order (bottom 0-1-2-3, top 4-5-6-7) with a centroid point `c`.
pub fn hexahedron(v: [u32; 8], c: u32, out: &mut Vec<[u32; 4]>) {
    const QUADS: [[usize; 4]; 6] = [
        [0, 1, 2, 3],
        [4, 5, 6, 7],
        [0, 1, 5, 4],
        [1, 2, 6, 5],
        [2, 3, 7, 6],
        [3, 0, 4, 7],
    ];
    for q in QUADS {
        pyramid(q.map(|i| v[i]), c, out);
    }
}

/// Wedge in VTK order (triangle 0-1-2, triangle 3-4-5) with a centroid point `c`.
pub fn wedge(v: [u32; 6], c: u32, out: &mut Vec<[u32; 4]>) {
    out.push([v[0], v[1], v[2], c]);
    out.push([v[3], v[4], v[5], c]);
    const QUADS: [[usize; 4]; 3] = [[0, 1, 4, 3], [1, 2, 5, 4], [2, 0, 3, 5]];
    for q in QUADS {
        pyramid(q.map(|i| v[i]), c, out);
    }
}

/// Collects cells of mixed types and the centroid points they need, then yields
/// tets plus extra points (with averaged scalars).
#[derive(Default)]
pub struct CellSplitter {
    pub tets: Vec<[u32; 4]>,
    /// New points: the original vertices they average.
    pub centroids: Vec<Vec<u32>>,
    base_points: usize,
}

impl CellSplitter {
    pub fn new(base_points: usize) -> Self {
        CellSplitter {
            base_points,
            ..Default::default()
        }
    }

    fn centroid(&mut self, verts: &[u32]) -> u32 {
        self.centroids.push(verts.to_vec());
        (self.base_points + self.centroids.len() - 1) as u32
    }

    pub fn tet(&mut self, v: [u32; 4]) {
        self.tets.push(v);
    }
    pub fn pyramid(&mut self, v: [u32; 5]) {
        pyramid([v[0], v[1], v[2], v[3]], v[4], &mut self.tets);
    }
    pub fn wedge(&mut self, v: [u32; 6]) {
        let c = self.centroid(&v);
        wedge(v, c, &mut self.tets);
    }
    pub fn hexahedron(&mut self, v: [u32; 8]) {
        let c = self.centroid(&v);
        hexahedron(v, c, &mut self.tets);
    }
    /// VTK voxel: like a hexahedron but with vertices in (i,j,k) lattice order.
    pub fn voxel(&mut self, v: [u32; 8]) {
        self.hexahedron([v[0], v[1], v[3], v[2], v[4], v[5], v[7], v[6]]);
    }

    /// Appends the centroid points to `points` and averaged values to each field.
    /// Call only after every index was checked against `points.len()`.
    pub fn finish(
        self,
        points: &mut Vec<glam::DVec3>,
        fields: &mut [super::ScalarField],
    ) -> Vec<[u32; 4]> {
        for c in &self.centroids {
            let n = c.len() as f64;
            let p = c.iter().map(|&i| points[i as usize]).sum::<glam::DVec3>() / n;
            points.push(p);
            for f in fields.iter_mut() {
                let v = c.iter().map(|&i| f.values[i as usize]).sum::<f64>() / n;
                f.values.push(v);
            }
        }
        self.tets
    }
}
