//! Pixel centres covered by the projected tets, counted exactly on the CPU
//! (`covered_px_per_tet`).
//!
//! A device's fragment-shader invocation count is not this number. llvmpipe (under
//! lavapipe) rasterizes in 4×4 blocks and counts them: its pipeline-statistics query
//! returns the blocks shaded times 16 (`LP_RASTER_BLOCK_SIZE²`, Mesa's lp_query.c),
//! so a triangle that touches a block counts 16 invocations however few of its
//! pixels it covers, and a small tet's `fragments_per_tet` is several times the
//! pixels it covers (≈3× on Bluntfin at 512²). The pixels a tet's front faces cover
//! are what the per-pixel costs are per, so bench rows state both.
//!
//! A tet's projected front faces tile its silhouette (the convex hull of its projected
//! vertices), and so do its back faces: with the faces of a positively oriented tet
//! listed counter-clockwise from outside (`mesh::FACE_VERTS`), the faces of one sign
//! of projected area cover each pixel centre inside the silhouette once. Each face is
//! counted with the rasterizer's top-left rule, so a centre on an edge shared by two
//! faces (or two tets) counts once.
use crate::camera::View;
use crate::mesh::{TetMesh, FACE_VERTS};
use glam::DVec3;
use rayon::prelude::*;

/// Pixel centres covered by the front faces of the non-degenerate tets of `mesh` in
/// `view`, and the tets skipped because a vertex lies at or behind a perspective eye
/// (their footprint is unbounded).
pub fn covered_pixels(mesh: &TetMesh, view: &View) -> (u64, usize) {
    let (w, h) = (view.width as f64, view.height as f64);
    // Pixel coordinates, y down (row 0 at the top); None behind a perspective eye.
    let to_px = |p: DVec3| -> Option<[f64; 2]> {
        if !view.is_ortho() && !(view.depth(p) > 0.0) {
            return None;
        }
        let [x, y] = view.ndc(p);
        Some([(x * 0.5 + 0.5) * w, (0.5 - y * 0.5) * h])
    };
    (0..mesh.tets.len())
        .into_par_iter()
        .filter(|&t| !mesh.degenerate.get(t).copied().unwrap_or(false))
        .map(|t| {
            let idx = mesh.tets[t];
            let mut px = [[0.0; 2]; 4];
            for (k, &i) in idx.iter().enumerate() {
                match to_px(mesh.points[i as usize]) {
                    Some(p) => px[k] = p,
                    None => return (0, 1),
                }
            }
            // The faces of one sign: with y down, a face counter-clockwise on screen
            // has a negative signed area.
            let covered: u64 = FACE_VERTS
                .iter()
                .map(|f| triangle_pixels(px[f[0]], px[f[1]], px[f[2]], view.width, view.height))
                .sum();
            (covered, 0)
        })
        .reduce(|| (0, 0), |a, b| (a.0 + b.0, a.1 + b.1))
}

/// Covered pixel centres per drawn tet, averaged over `cameras` at `width`×`height`
/// (the frames a bench row timed); `None` where nothing is drawn.
pub fn per_tet(
    mesh: &TetMesh,
    cameras: &[crate::camera::Camera],
    width: usize,
    height: usize,
) -> Option<f64> {
    let tets = mesh.degenerate.iter().filter(|&&d| !d).count();
    let mut sum = 0.0;
    let mut n = 0;
    for c in cameras {
        let view = c.view(width, height).ok()?;
        let (covered, skipped) = covered_pixels(mesh, &view);
        let drawn = tets - skipped;
        if drawn > 0 {
            sum += covered as f64 / drawn as f64;
            n += 1;
        }
    }
    (n > 0).then(|| sum / n as f64)
}

/// Pixel centres `(i + ½, j + ½)` of a `width`×`height` image inside triangle `abc`
/// if its signed area (x right, y down) is positive, by the top-left rule; 0 for the
/// other sign and for degenerate triangles.
fn triangle_pixels(a: [f64; 2], b: [f64; 2], c: [f64; 2], width: usize, height: usize) -> u64 {
    let cross = |o: [f64; 2], p: [f64; 2], q: [f64; 2]| {
        (p[0] - o[0]) * (q[1] - o[1]) - (p[1] - o[1]) * (q[0] - o[0])
    };
    if !(cross(a, b, c) > 0.0) {
        return 0;
    }
    // Edge p→q of a triangle with positive area (clockwise on screen, y down): a
    // point is inside where every edge function is positive, or zero on a top or
    // left edge (a top edge is horizontal with the inside below; a left edge runs up).
    let edges = [(a, b), (b, c), (c, a)];
    let owns_boundary = edges.map(|(p, q)| {
        let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
        (dy == 0.0 && dx > 0.0) || dy < 0.0
    });
    let lo_x = a[0].min(b[0]).min(c[0]);
    let hi_x = a[0].max(b[0]).max(c[0]);
    let lo_y = a[1].min(b[1]).min(c[1]);
    let hi_y = a[1].max(b[1]).max(c[1]);
    // Centres i + ½ in [lo, hi], clipped to the image.
    let first = |lo: f64| (lo - 0.5).ceil().max(0.0);
    let last = |hi: f64, n: usize| (hi - 0.5).floor().min(n as f64 - 1.0);
    let (i0, i1) = (first(lo_x), last(hi_x, width));
    let (j0, j1) = (first(lo_y), last(hi_y, height));
    if !(i1 >= i0 && j1 >= j0) {
        return 0;
    }
    let mut n = 0;
    let mut y = j0;
    while y <= j1 {
        let mut x = i0;
        while x <= i1 {
            let p = [x + 0.5, y + 0.5];
            let inside = edges.iter().zip(owns_boundary).all(|(&(e0, e1), owns)| {
                let e = cross(e0, e1, p);
                e > 0.0 || (e == 0.0 && owns)
            });
            n += inside as u64;
            x += 1.0;
        }
        y += 1.0;
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_triangles_of_a_square_cover_each_centre_once() {
        // The square [0, 4]² split along its diagonal: 16 centres, none twice,
        // whichever way the shared edge runs.
        let (a, b, c, d) = ([0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]);
        let n = triangle_pixels(a, b, c, 8, 8) + triangle_pixels(a, c, d, 8, 8);
        assert_eq!(n, 16);
        // The other orientation counts nothing; so does a sliver.
        assert_eq!(triangle_pixels(a, c, b, 8, 8), 0);
        assert_eq!(triangle_pixels(a, b, [8.0, 0.0], 8, 8), 0);
        // Edges through pixel centres: the square [0.5, 2.5]² has 9 centres on or
        // inside it; the top-left rule keeps its top and left sides only (4).
        let (a, b, c, d) = ([0.5, 0.5], [2.5, 0.5], [2.5, 2.5], [0.5, 2.5]);
        let n = triangle_pixels(a, b, c, 8, 8) + triangle_pixels(a, c, d, 8, 8);
        assert_eq!(n, 4);
        // A hypotenuse through centres (i + j = 3) is a right edge: 6 centres.
        assert_eq!(triangle_pixels([0.0, 0.0], [4.0, 0.0], [0.0, 4.0], 8, 8), 6);
        // Clipped to the image.
        assert_eq!(
            triangle_pixels([-8.0, -8.0], [16.0, -8.0], [-8.0, 16.0], 4, 4),
            16
        );
    }
}
