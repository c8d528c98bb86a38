//! Whether a mesh's boundary is convex (the visibility sort's default and its
//! report, `cellproj info`): one connected component whose boundary surface is
//! closed, manifold and locally convex at every edge.

use crate::mesh::{tet_planes, TetMesh, BOUNDARY, FACE_VERTS};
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
    // Each boundary edge with the boundary faces on it, grouped by a stable
    // sort (every face in the order found).
    let mut edges: Vec<((u32, u32), (u32, u8))> = Vec::with_capacity(faces.len() * 3);
    for &(t, f) in &faces {
        let tv = mesh.tets[t as usize];
        let fv = FACE_VERTS[f as usize].map(|k| tv[k]);
        for k in 0..3 {
            let (a, b) = (fv[k], fv[(k + 1) % 3]);
            edges.push(((a.min(b), a.max(b)), (t, f)));
        }
    }
    edges.sort_by_key(|e| e.0);
    let scale = {
        let b = mesh.bounds();
        DVec3::new(b[3] - b[0], b[4] - b[1], b[5] - b[2]).length()
    };
    let mut concave = 0usize;
    for group in edges.chunk_by(|x, y| x.0 == y.0) {
        let &[(edge, (t0, f0)), (_, (t1, f1))] = group else {
            let edge = group[0].0;
            return no(format!(
                "the boundary is not a closed manifold at edge {}–{}",
                edge.0, edge.1
            ));
        };
        let (n, a) = tet_planes(&mesh.tet_points(t0 as usize))[f0 as usize];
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

/// Connected components of the non-degenerate cells through shared faces.
fn components(mesh: &TetMesh) -> usize {
    let n = mesh.tets.len();
    let mut seen = vec![false; n];
    let mut count = 0;
    let mut stack = Vec::new();
    for start in 0..n {
        if seen[start] || mesh.degenerate[start] {
            continue;
        }
        count += 1;
        seen[start] = true;
        stack.push(start);
        while let Some(t) = stack.pop() {
            for &nb in &mesh.neighbors[t] {
                if nb != BOUNDARY && !seen[nb as usize] {
                    seen[nb as usize] = true;
                    stack.push(nb as usize);
                }
            }
        }
    }
    count
}
