//! A tetrahedral mesh cut exactly at an axis-aligned plane (issue 33's bricks):
//! every cell that crosses the plane is replaced by the tets of its two parts,
//! and every scalar field is interpolated linearly at the cut, so a linear
//! field stays exact and the two sides together draw the cells they came from.
//!
//! The parts stay conforming: a new point on an edge is made once for the mesh
//! (keyed by the edge), and every quadrilateral face a part has is split by its
//! diagonal through its lowest vertex, which the part on the other side of that
//! face (a neighbour's part, cut at the same points) splits the same way. Each
//! part is convex, and a convex polytope is split into tets by coning from its
//! lowest vertex to the (so triangulated) faces that do not hold it. "Lowest"
//! and an edge's direction are by position (x, then y, then z), not by index, so
//! the same cell cut on two ranks (each numbering its own points) gives the same
//! points and the same tets.

use glam::DVec3;
use std::collections::HashMap;

/// Cells as vertex indices, points and per-point fields: what the cut reads and
/// writes (a `TetMesh` is built from it afterwards, with its checks).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Cells {
    pub points: Vec<DVec3>,
    pub tets: Vec<[u32; 4]>,
    /// Per field, one value a point.
    pub fields: Vec<Vec<f64>>,
}

impl Cells {
    /// The centroid of tet `t`.
    pub fn centroid(&self, t: &[u32; 4]) -> DVec3 {
        t.iter().map(|&v| self.points[v as usize]).sum::<DVec3>() / 4.0
    }
}

/// An axis-aligned plane: `x[axis] = at`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    pub axis: usize,
    pub at: f64,
}

impl Plane {
    fn distance(&self, p: DVec3) -> f64 {
        p[self.axis] - self.at
    }
}

/// The cut: new points are appended to `cells.points` (and every field) once an
/// edge; `below` and `above` receive the tets of the two sides. A vertex on the
/// plane belongs to both sides; a cell wholly on one side (on the plane
/// included) goes there as it is.
pub struct Cut<'c> {
    cells: &'c mut Cells,
    plane: Plane,
    on_edge: HashMap<(u32, u32), u32>,
}

impl<'c> Cut<'c> {
    pub fn new(cells: &'c mut Cells, plane: Plane) -> Cut<'c> {
        Cut {
            cells,
            plane,
            on_edge: HashMap::new(),
        }
    }

    /// The points' and fields' arrays, for the caller to read between cuts.
    pub fn cells(&self) -> &Cells {
        self.cells
    }

    /// Sorts the tets `cells` (indices into `cells.tets`, or new tets) into the
    /// two sides: `(below, above)`.
    pub fn split(&mut self, tets: &[[u32; 4]]) -> (Vec<[u32; 4]>, Vec<[u32; 4]>) {
        let (mut below, mut above) = (Vec::new(), Vec::new());
        for &t in tets {
            let d = t.map(|v| self.plane.distance(self.cells.points[v as usize]));
            let (pos, neg) = (d.iter().any(|&x| x > 0.0), d.iter().any(|&x| x < 0.0));
            match (neg, pos) {
                (false, _) => above.push(t),
                (true, false) => below.push(t),
                (true, true) => {
                    self.part(t, d, -1.0, &mut below);
                    self.part(t, d, 1.0, &mut above);
                }
            }
        }
        (below, above)
    }

    /// Whether point `a` comes before point `b` by position (then index).
    fn before(&self, a: u32, b: u32) -> bool {
        lower(&self.cells.points, a, b)
    }

    /// The point where edge (a, b) crosses the plane (`d`: their distances,
    /// of opposite signs), made once for the edge: computed from its lower
    /// end by position, so the same numbers whichever cell (or rank) asks.
    fn crossing(&mut self, a: u32, b: u32, da: f64, db: f64) -> u32 {
        let (a, b, da, db) = if self.before(a, b) {
            (a, b, da, db)
        } else {
            (b, a, db, da)
        };
        let key = (a.min(b), a.max(b));
        if let Some(&v) = self.on_edge.get(&key) {
            return v;
        }
        let t = da / (da - db);
        let c = &mut *self.cells;
        let (pa, pb) = (c.points[a as usize], c.points[b as usize]);
        let mut p = pa + (pb - pa) * t;
        p[self.plane.axis] = self.plane.at; // on the plane exactly
        let v = c.points.len() as u32;
        c.points.push(p);
        for f in &mut c.fields {
            let (sa, sb) = (f[a as usize], f[b as usize]);
            f.push(sa + (sb - sa) * t);
        }
        self.on_edge.insert(key, v);
        v
    }

    /// The part of tet `t` on `side` (−1 below, +1 above) as tets into `out`.
    fn part(&mut self, t: [u32; 4], d: [f64; 4], side: f64, out: &mut Vec<[u32; 4]>) {
        let inside = |k: usize| d[k] * side >= 0.0;
        // The part's faces: each face of the tet clipped to the side (a
        // Sutherland–Hodgman pass), and the cut itself.
        let mut faces: Vec<Vec<u32>> = Vec::with_capacity(5);
        let mut cut: Vec<u32> = Vec::with_capacity(4);
        for face in crate::mesh::FACE_VERTS {
            let mut poly = Vec::with_capacity(4);
            for e in 0..3 {
                let (i, j) = (face[e], face[(e + 1) % 3]);
                if inside(i) {
                    poly.push(t[i]);
                }
                if d[i] * d[j] < 0.0 {
                    poly.push(self.crossing(t[i], t[j], d[i], d[j]));
                }
            }
            if poly.len() >= 3 {
                faces.push(poly);
            }
        }
        for k in 0..4 {
            if d[k] == 0.0 {
                cut.push(t[k]);
            }
            for j in k + 1..4 {
                if d[k] * d[j] < 0.0 {
                    cut.push(self.crossing(t[k], t[j], d[k], d[j]));
                }
            }
        }
        faces.push(self.convex_order(cut));
        let points = &self.cells.points;
        let apex = faces
            .iter()
            .flatten()
            .copied()
            .reduce(|a, b| if lower(points, a, b) { a } else { b })
            .expect("a part has faces");
        for face in &faces {
            if face.contains(&apex) {
                continue;
            }
            for tri in fan_from_lowest(points, face) {
                out.push([apex, tri[0], tri[1], tri[2]]);
            }
        }
    }

    /// The cut's points (3 or 4, on the plane, of one convex polygon) in order
    /// around it.
    fn convex_order(&self, mut cut: Vec<u32>) -> Vec<u32> {
        let (u, v) = ((self.plane.axis + 1) % 3, (self.plane.axis + 2) % 3);
        let p = |i: u32| self.cells.points[i as usize];
        let centre = cut.iter().map(|&i| p(i)).sum::<DVec3>() / cut.len() as f64;
        let angle = |i: u32| {
            let q = p(i) - centre;
            q[v].atan2(q[u])
        };
        cut.sort_by(|&a, &b| angle(a).total_cmp(&angle(b)));
        cut
    }
}

/// Whether point `a` comes before point `b`: by x, y, z, then index (a
/// repeated position).
fn lower(points: &[DVec3], a: u32, b: u32) -> bool {
    let (p, q) = (points[a as usize], points[b as usize]);
    let by =
        p.x.total_cmp(&q.x)
            .then(p.y.total_cmp(&q.y))
            .then(p.z.total_cmp(&q.z))
            .then(a.cmp(&b));
    by == std::cmp::Ordering::Less
}

/// A convex polygon's triangles, fanned from its lowest vertex: the diagonal
/// of a quadrilateral through its lowest vertex, so the two polytopes sharing
/// the face split it alike.
fn fan_from_lowest(points: &[DVec3], face: &[u32]) -> Vec<[u32; 3]> {
    let n = face.len();
    let low = (0..n)
        .reduce(|a, b| {
            if lower(points, face[a], face[b]) {
                a
            } else {
                b
            }
        })
        .unwrap_or(0);
    (1..n - 1)
        .map(|k| [face[low], face[(low + k) % n], face[(low + k + 1) % n]])
        .collect()
}

/// The signed volume of a tet (positive when `FACE_VERTS` faces point out).
pub fn volume(p: [DVec3; 4]) -> f64 {
    (p[1] - p[0]).dot((p[2] - p[0]).cross(p[3] - p[0])) / 6.0
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Cells with the linear field `g · p + 1` at their points.
    fn with_linear(points: Vec<DVec3>, tets: Vec<[u32; 4]>, g: DVec3) -> Cells {
        let fields = vec![points.iter().map(|p| g.dot(*p) + 1.0).collect()];
        Cells {
            points,
            tets,
            fields,
        }
    }

    fn total_volume(c: &Cells, tets: &[[u32; 4]]) -> f64 {
        tets.iter()
            .map(|t| volume(t.map(|v| c.points[v as usize])).abs())
            .sum()
    }

    /// Every way a plane can cross a tet (one vertex off, two and two, a
    /// vertex on the plane, a face on it): the parts' volumes add up to the
    /// tet's, each lies on its side, and the linear field is exact at every
    /// new point.
    #[test]
    fn a_cut_keeps_the_volume_the_sides_and_a_linear_field() {
        let g = DVec3::new(2.0, -1.0, 0.5);
        let unit = vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z];
        let tilted = vec![
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(0.1, 1.0, 0.0),
            DVec3::new(1.0, 0.0, 0.2),
            DVec3::new(0.9, 0.8, 1.0),
        ];
        let mut through = tilted.clone();
        through[1].x = 0.5; // vertex 1 on the plane x = 0.5
        let cases = [
            (unit.clone(), Plane { axis: 0, at: 0.3 }, 2), // one vertex above
            (unit.clone(), Plane { axis: 0, at: 0.0 }, 1), // a face on the plane
            (unit.clone(), Plane { axis: 2, at: 0.6 }, 2),
            (tilted, Plane { axis: 0, at: 0.5 }, 2), // two and two
            (through, Plane { axis: 0, at: 0.5 }, 2), // through a vertex
        ];
        for (points, plane, sides) in cases {
            let mut cells = with_linear(points, vec![[0, 1, 2, 3]], g);
            let whole = total_volume(&cells, &cells.tets);
            let tets = cells.tets.clone();
            let mut cut = Cut::new(&mut cells, plane);
            let (below, above) = cut.split(&tets);
            let c = cut.cells();
            let parts = total_volume(c, &below) + total_volume(c, &above);
            assert!(
                (parts - whole).abs() < 1e-12,
                "{plane:?}: {parts} against {whole}"
            );
            let nonempty = [&below, &above].iter().filter(|s| !s.is_empty()).count();
            assert_eq!(nonempty, sides, "{plane:?}");
            for (side, tets) in [(-1.0, &below), (1.0, &above)] {
                for &v in tets.iter().flatten() {
                    let d = plane.distance(c.points[v as usize]);
                    assert!(d * side >= 0.0, "{plane:?}: a vertex on the wrong side");
                }
            }
            for (v, p) in c.points.iter().enumerate() {
                let want = g.dot(*p) + 1.0;
                assert!(
                    (c.fields[0][v] - want).abs() < 1e-12,
                    "{plane:?}: point {v}"
                );
            }
        }
    }

    /// The area of the faces that bound `tets` (each face that no other of
    /// them shares).
    fn boundary_area(c: &Cells, tets: &[[u32; 4]]) -> f64 {
        let mut count: HashMap<[u32; 3], usize> = HashMap::new();
        for t in tets {
            for f in crate::mesh::FACE_VERTS {
                let mut key = f.map(|k| t[k]);
                key.sort_unstable();
                *count.entry(key).or_default() += 1;
            }
        }
        assert!(count.values().all(|&n| n <= 2), "a face in three cells");
        count
            .iter()
            .filter(|(_, &n)| n == 1)
            .map(|(f, _)| {
                let [a, b, p] = f.map(|v| c.points[v as usize]);
                (b - a).cross(p - a).length() / 2.0
            })
            .sum()
    }

    /// The unit cube's cells cut at x = 0.37, then the lower part at
    /// y = 0.61: each part is a box, and the faces that bound its cells are its
    /// six sides exactly: had two neighbouring parts split a shared face apart
    /// (not conforming), its triangles would bound cells inside the box too.
    #[test]
    fn a_cut_mesh_stays_conforming() {
        let cube = crate::synth::build("cube:3").unwrap();
        let mut cells = with_linear(cube.points.clone(), cube.tets.clone(), DVec3::ONE);
        let tets = cells.tets.clone();
        let mut cut = Cut::new(&mut cells, Plane { axis: 0, at: 0.37 });
        let (left, right) = cut.split(&tets);
        let box_area = |x: f64, y: f64| 2.0 * (x * y + x + y);
        assert!((boundary_area(cut.cells(), &right) - box_area(0.63, 1.0)).abs() < 1e-12);
        let mut cut = Cut::new(&mut cells, Plane { axis: 1, at: 0.61 });
        let (front, back) = cut.split(&left);
        let c = cut.cells();
        for (tets, x, y) in [(&front, 0.37, 0.61), (&back, 0.37, 0.39)] {
            let area = boundary_area(c, tets);
            assert!((area - box_area(x, y)).abs() < 1e-12, "{x}×{y}: {area}");
            let vol: f64 = total_volume(c, tets);
            assert!((vol - x * y).abs() < 1e-12, "{x}×{y}: volume {vol}");
        }
    }
}
