//! Whether a mesh's boundary is convex (the visibility sort's default and its
//! report, `cellproj info`): one connected component whose boundary surface is
//! closed, manifold and locally convex at every edge.

use crate::mesh::{face_plane, TetMesh, BOUNDARY, FACE_VERTS};
use glam::DVec3;

/// Whether the mesh's boundary is convex, and if not, why (the default sort
/// and the report's note depend on it).
#[derive(Debug, Clone, PartialEq)]
pub struct Convexity {
    pub convex: bool,
    pub why: String,
}

/// Whether the boundary of `mesh` is convex: one connected component whose
/// boundary surface is closed, manifold and locally convex at every edge (a
/// closed connected locally convex surface bounds a convex body).
pub fn convexity(mesh: &TetMesh) -> Convexity {
    let no = |why: String| Convexity { convex: false, why };
    let components = components(mesh);
    if components > 1 {
        return no(format!("{components} separate components"));
    }
    let faces = mesh.boundary_faces();
    // Each boundary edge with the boundary faces on it: (edge, face) packed
    // as its two vertices, then the face's cell and number, sorted, so an
    // edge's faces come in the order found (cells, then faces, ascending).
    let mut edges: Vec<u128> = Vec::with_capacity(faces.len() * 3);
    for &(t, f) in &faces {
        let tv = mesh.tets[t as usize];
        let fv = FACE_VERTS[f as usize].map(|k| tv[k]);
        for k in 0..3 {
            let (a, b) = (fv[k], fv[(k + 1) % 3]);
            let edge = (a.min(b) as u128) << 96 | (a.max(b) as u128) << 64;
            edges.push(edge | (t as u128) << 8 | f as u128);
        }
    }
    edges.sort_unstable();
    let edge_of = |e: u128| ((e >> 96) as u32, (e >> 64) as u32);
    let face_of = |e: u128| ((e >> 8) as u32, e as u8);
    let scale = {
        let b = mesh.bounds();
        DVec3::new(b[3] - b[0], b[4] - b[1], b[5] - b[2]).length()
    };
    let mut concave = 0usize;
    for group in edges.chunk_by(|&x, &y| x >> 64 == y >> 64) {
        let &[first, second] = group else {
            let edge = edge_of(group[0]);
            return no(format!(
                "the boundary is not a closed manifold at edge {}–{}",
                edge.0, edge.1
            ));
        };
        let (edge, (t0, f0), (t1, f1)) = (edge_of(first), face_of(first), face_of(second));
        let (n, a) = face_plane(&mesh.tet_points(t0 as usize), f0 as usize);
        // The vertex of the other face that is not on the edge.
        let tv = mesh.tets[t1 as usize];
        let other = FACE_VERTS[f1 as usize]
            .map(|k| tv[k])
            .into_iter()
            .find(|&v| v != edge.0 && v != edge.1)
            .unwrap_or(edge.0);
        if n.dot(mesh.points[other as usize]) - a > 1e-9 * scale {
            concave += 1;
        }
    }
    if concave > 0 {
        return no(format!("{concave} concave boundary edges"));
    }
    Convexity {
        convex: true,
        why: format!(
            "one component, {} boundary faces, no concave edge",
            faces.len()
        ),
    }
}

/// Connected components of the non-degenerate cells through shared faces: a
/// union–find over the cells in index order, which reads the neighbours in
/// the order they are stored (a search through the faces would jump through
/// memory, more of it the larger the mesh).
fn components(mesh: &TetMesh) -> usize {
    let n = mesh.tets.len();
    let mut parent: Vec<u32> = crate::mem::backed_room(n);
    parent.extend(0..n as u32);
    // An upper bound on each root's height: the lower tree goes under the
    // higher, so no path grows past log2 of the cells.
    let mut rank = crate::mem::backed_vec(n, 0u8);
    // The root of `t`'s set, halving its path on the way.
    let find = |parent: &mut [u32], mut t: u32| {
        while parent[t as usize] != t {
            let up = parent[parent[t as usize] as usize];
            parent[t as usize] = up;
            t = up;
        }
        t
    };
    let mut count = n - mesh.report.degenerate;
    for t in 0..n {
        if mesh.degenerate[t] {
            continue;
        }
        for &nb in &mesh.neighbors[t] {
            if nb == BOUNDARY || (nb as usize) < t || mesh.degenerate[nb as usize] {
                continue;
            }
            let (a, b) = (find(&mut parent, t as u32), find(&mut parent, nb));
            if a != b {
                let (low, high) = match rank[a as usize].cmp(&rank[b as usize]) {
                    std::cmp::Ordering::Less => (a, b),
                    std::cmp::Ordering::Greater => (b, a),
                    std::cmp::Ordering::Equal => {
                        rank[a as usize] += 1;
                        (b, a)
                    }
                };
                parent[low as usize] = high;
                count -= 1;
            }
        }
    }
    count
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::cells::structured_grid_tets;

    /// Cubes of 3×3×3 points, `cubes` of them 5 apart along x, and one lone tet
    /// beyond them, the cells' order reversed where `reversed`.
    fn cubes(cubes: u32, reversed: bool) -> TetMesh {
        let (mut points, mut tets) = (Vec::new(), Vec::new());
        for c in 0..cubes {
            let first = points.len() as u32;
            for k in 0..3 {
                for j in 0..3 {
                    for i in 0..3 {
                        points.push(DVec3::new(5.0 * c as f64 + i as f64, j as f64, k as f64));
                    }
                }
            }
            tets.extend(
                structured_grid_tets(3, 3, 3)
                    .iter()
                    .map(|t| t.map(|v| v + first)),
            );
        }
        let first = points.len() as u32;
        points.extend([
            DVec3::new(-9.0, 0.0, 0.0),
            DVec3::new(-8.0, 0.0, 0.0),
            DVec3::new(-9.0, 1.0, 0.0),
            DVec3::new(-9.0, 0.0, 1.0),
        ]);
        tets.push([first, first + 1, first + 2, first + 3]);
        if reversed {
            tets.reverse();
        }
        TetMesh::new("cubes", points, tets, Vec::new()).unwrap()
    }

    #[test]
    fn components_count_the_separate_pieces_in_any_cell_order() {
        for reversed in [false, true] {
            assert_eq!(components(&cubes(1, reversed)), 2);
            assert_eq!(components(&cubes(3, reversed)), 4);
        }
        assert!(convexity(&cubes(2, false))
            .why
            .contains("3 separate components"));
        // A lone cube is convex; a degenerate cell is no component of its own.
        let mut one = cubes(1, false);
        one.tets.pop();
        one.neighbors.pop();
        one.degenerate.pop();
        assert!(convexity(&one).convex, "{}", convexity(&one).why);
        one.degenerate[0] = true;
        one.report.degenerate = 1;
        assert_eq!(components(&one), 1);
    }

    /// A block of 3×2×1 unit cubes, without the cube at x 2–3, y 1–2 where
    /// `notched`: an L whose inner corner is one concave edge.
    fn block(notched: bool) -> TetMesh {
        let mut points = Vec::new();
        for k in 0..2 {
            for j in 0..3 {
                for i in 0..4 {
                    points.push(DVec3::new(i as f64, j as f64, k as f64));
                }
            }
        }
        let tets: Vec<[u32; 4]> = structured_grid_tets(4, 3, 2)
            .into_iter()
            .filter(|t| {
                let c = t.iter().map(|&v| points[v as usize]).sum::<DVec3>() / 4.0;
                !(notched && c.x > 2.0 && c.y > 1.0)
            })
            .collect();
        TetMesh::new("block", points, tets, Vec::new()).unwrap()
    }

    #[test]
    fn the_boundary_edges_tell_a_convex_block_from_a_notched_one() {
        let whole = convexity(&block(false));
        // 2 triangles a unit square: 2·(3·2 + 3·1 + 2·1) squares.
        assert!(whole.convex, "{}", whole.why);
        assert_eq!(
            whole.why,
            "one component, 44 boundary faces, no concave edge"
        );
        let notched = convexity(&block(true));
        assert!(!notched.convex);
        assert_eq!(notched.why, "1 concave boundary edges");
    }
}
