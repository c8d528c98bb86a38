//! The tetrahedral mesh: f64 positions, named point scalars, tets as `[u32; 4]`,
//! validated on construction, with face adjacency computed once.
//!
//! Conventions: face `i` of a tet is the face opposite its vertex `i` (ALGORITHM.md §2).
//! After validation every tet has positive orientation:
//! `(p1 − p0) · ((p2 − p0) × (p3 − p0)) > 0`.

pub mod adjacency;
pub mod cells;
pub mod cursor;
pub mod gmsh;
pub mod plot3d;
pub mod pvtu;
pub mod reader;
pub mod tetgen;
pub mod vtk;
pub mod vtu;

pub use adjacency::{BOUNDARY, FACE_VERTS};
pub use reader::{load, Format, LoadOptions};

use crate::error::{Error, Location, Result};
use glam::DVec3;
use rayon::prelude::*;

/// Relative volume below which a tet counts as degenerate:
/// `|6·V| < DEGENERATE_REL · (max edge)³`. A regular tet has `6V/e³ ≈ 0.707`.
pub const DEGENERATE_REL: f64 = 1e-9;

#[derive(Debug, Clone)]
pub struct ScalarField {
    pub name: String,
    pub values: Vec<f64>,
}

impl ScalarField {
    /// The fields of an array of `ncomp` interleaved components: `name` itself
    /// for one, `name_0`, `name_1`, … for more.
    pub fn components(name: &str, v: &[f64], ncomp: usize) -> Vec<ScalarField> {
        (0..ncomp)
            .map(|k| ScalarField {
                name: if ncomp == 1 {
                    name.to_string()
                } else {
                    format!("{name}_{k}")
                },
                values: v.iter().skip(k).step_by(ncomp).copied().collect(),
            })
            .collect()
    }
}

impl ScalarField {
    pub fn range(&self) -> [f64; 2] {
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for &v in &self.values {
            lo = lo.min(v);
            hi = hi.max(v);
        }
        [lo, hi]
    }
}

/// What validation changed or found.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ValidationReport {
    /// Tets whose vertex order was swapped to make their orientation positive.
    pub reoriented: usize,
    /// Tets whose volume is tiny relative to their edge lengths (kept, but they
    /// contribute nothing and the render layouts skip them).
    pub degenerate: usize,
}

#[derive(Debug, Clone)]
pub struct TetMesh {
    pub points: Vec<DVec3>,
    pub tets: Vec<[u32; 4]>,
    pub scalars: Vec<ScalarField>,
    pub report: ValidationReport,
    /// `neighbors[t][i]`: the tet across face `i` of tet `t`, or [`BOUNDARY`].
    pub neighbors: Vec<[u32; 4]>,
    /// Degenerate flag per tet.
    pub degenerate: Vec<bool>,
    /// The file (or synthetic scene) it came from, for later errors.
    pub source: String,
    /// Milliseconds its face adjacency took to find (part of reading it), less
    /// the first touch of its fresh memory ([`crate::mem::backed_ms`]).
    pub adjacency_ms: f64,
}

/// The index of the first item of `items` for which `bad` holds: on every
/// thread, or on this one below [`crate::mem::SERIAL_BELOW`] items (waking the
/// threads would cost more than the search).
fn first_where<T: Sync>(items: &[T], bad: impl Fn(&T) -> bool + Sync + Send) -> Option<usize> {
    if items.len() < crate::mem::SERIAL_BELOW {
        items.iter().position(bad)
    } else {
        items.par_iter().position_first(bad)
    }
}

/// Each tet's degenerate flag, its orientation made positive where it was
/// negative (two vertices swapped), and the count of each, on every thread.
fn orient(points: &[DVec3], tets: &mut [[u32; 4]]) -> (Vec<bool>, ValidationReport) {
    let mut degenerate = crate::mem::backed_vec(tets.len(), false);
    let one = |(t, flag): (&mut [u32; 4], &mut bool)| {
        let repeated = adjacency::collapsed(t);
        let p = t.map(|v| points[v as usize]);
        let vol6 = (p[1] - p[0]).dot((p[2] - p[0]).cross(p[3] - p[0]));
        let e = max_edge(&p);
        *flag = repeated || !(vol6.abs() >= DEGENERATE_REL * e * e * e) || e == 0.0;
        let swap = !*flag && vol6 < 0.0;
        if swap {
            t.swap(2, 3);
        }
        (*flag as usize, swap as usize)
    };
    let add = |a: (usize, usize), b: (usize, usize)| (a.0 + b.0, a.1 + b.1);
    // A tet's test is some 40 ns (its edges' square roots): past a few
    // thousand, the threads earn their waking.
    let (degenerate_count, reoriented) = if tets.len() < 1 << 12 {
        tets.iter_mut()
            .zip(degenerate.iter_mut())
            .map(one)
            .fold((0, 0), add)
    } else {
        tets.par_iter_mut()
            .zip(degenerate.par_iter_mut())
            .map(one)
            .reduce(|| (0, 0), add)
    };
    let report = ValidationReport {
        reoriented,
        degenerate: degenerate_count,
    };
    (degenerate, report)
}

/// The largest coordinate magnitude accepted: beyond it a tet's geometry (edge
/// products, plane constants) would overflow, and no GPU path holds it in f32.
pub const MAX_COORDINATE: f64 = 1e30;

impl TetMesh {
    /// Bytes the mesh holds in host memory: its points (f64), cells and
    /// neighbours (u32), degenerate flags and scalar fields (f64 a point).
    pub fn bytes(&self) -> usize {
        use std::mem::size_of;
        self.points.len() * size_of::<DVec3>()
            + (self.tets.len() + self.neighbors.len()) * size_of::<[u32; 4]>()
            + self.degenerate.len()
            + self
                .scalars
                .iter()
                .map(|f| f.values.len() * 8)
                .sum::<usize>()
    }

    /// Validates and builds a mesh. `source_name` names the file (or synthetic scene)
    /// in error messages.
    pub fn new(
        source_name: &str,
        points: Vec<DVec3>,
        mut tets: Vec<[u32; 4]>,
        scalars: Vec<ScalarField>,
    ) -> Result<TetMesh> {
        let err = |location, message: String| Error::Mesh {
            source_name: source_name.to_string(),
            location,
            message,
        };
        if points.is_empty() || tets.is_empty() {
            return Err(err(
                Location::Whole,
                format!(
                    "empty mesh ({} points, {} tetrahedra)",
                    points.len(),
                    tets.len()
                ),
            ));
        }
        if points.len() > u32::MAX as usize - 1 {
            return Err(err(
                Location::Whole,
                "too many points for u32 indices".into(),
            ));
        }
        if tets.len() > adjacency::MOST_TETS {
            return Err(err(
                Location::Whole,
                format!(
                    "{} tetrahedra: at most {} have u32 face numbers",
                    tets.len(),
                    adjacency::MOST_TETS
                ),
            ));
        }
        let beyond = |v: f64| v.abs() > MAX_COORDINATE;
        if let Some(i) = first_where(&points, |p| !p.is_finite() || beyond(p.abs().max_element())) {
            let p = points[i];
            return Err(err(
                Location::Point(i),
                if !p.is_finite() {
                    format!("position is not finite ({}, {}, {})", p.x, p.y, p.z)
                } else {
                    format!(
                        "position ({:e}, {:e}, {:e}) is beyond ±{MAX_COORDINATE:e}, where its geometry would overflow",
                        p.x, p.y, p.z
                    )
                },
            ));
        }
        for f in &scalars {
            if f.values.len() != points.len() {
                return Err(err(
                    Location::Whole,
                    format!(
                        "scalar '{}' has {} values for {} points",
                        f.name,
                        f.values.len(),
                        points.len()
                    ),
                ));
            }
            if let Some(i) = first_where(&f.values, |v| !v.is_finite()) {
                return Err(err(
                    Location::Point(i),
                    format!("scalar '{}' is not finite ({})", f.name, f.values[i]),
                ));
            }
            if let Some(i) = first_where(&f.values, |&v| beyond(v)) {
                return Err(err(
                    Location::Point(i),
                    format!(
                        "scalar '{}' is {:e}, beyond ±{MAX_COORDINATE:e} (the GPU paths hold f32)",
                        f.name, f.values[i]
                    ),
                ));
            }
        }
        let n = points.len() as u32;
        if let Some(c) = first_where(&tets, |t| t.iter().any(|&v| v >= n)) {
            let bad = tets[c].iter().find(|&&v| v >= n).copied().unwrap_or(n);
            return Err(err(
                Location::Cell(c),
                format!("vertex index {bad} out of range (mesh has {n} points)"),
            ));
        }
        let (degenerate, report) = orient(&points, &mut tets);
        let (neighbors, adjacency_ms, _) =
            crate::mem::timed_apart(|| adjacency::face_adjacency(&tets, points.len()));
        let neighbors = neighbors.map_err(|(c, msg)| err(Location::Cell(c), msg))?;
        Ok(TetMesh {
            points,
            tets,
            scalars,
            report,
            neighbors,
            degenerate,
            source: source_name.to_string(),
            adjacency_ms,
        })
    }

    pub fn scalar(&self, name: &str) -> Option<&ScalarField> {
        self.scalars.iter().find(|f| f.name == name)
    }

    /// The scalar a scene uses when it names none: the first one.
    pub fn scalar_or_default(&self, name: Option<&str>) -> Result<&ScalarField> {
        match name {
            Some(n) => self.scalar(n).ok_or_else(|| {
                self.error(format!(
                    "no scalar named '{n}' (have: {})",
                    self.scalar_names().join(", ")
                ))
            }),
            None => self.scalars.first().ok_or_else(|| {
                self.error(
                    "the mesh has no point scalars; the model needs one (try --model thickness)"
                        .into(),
                )
            }),
        }
    }

    /// An error about the whole mesh, naming its file.
    pub fn error(&self, message: String) -> Error {
        Error::Mesh {
            source_name: self.source.clone(),
            location: Location::Whole,
            message,
        }
    }

    /// An error unless some tet can be drawn (not every one is degenerate).
    pub fn check_drawable(&self) -> Result<()> {
        if self.degenerate.iter().all(|&d| d) {
            return Err(self.error(format!(
                "all {} tets are degenerate (zero volume); nothing to draw",
                self.tets.len()
            )));
        }
        Ok(())
    }

    pub fn scalar_names(&self) -> Vec<String> {
        self.scalars.iter().map(|f| f.name.clone()).collect()
    }

    /// `[xmin, ymin, zmin, xmax, ymax, zmax]`.
    pub fn bounds(&self) -> [f64; 6] {
        let mut lo = DVec3::splat(f64::INFINITY);
        let mut hi = DVec3::splat(f64::NEG_INFINITY);
        for p in &self.points {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        [lo.x, lo.y, lo.z, hi.x, hi.y, hi.z]
    }

    /// The tets that are drawn (every one but the degenerate).
    pub fn drawable_tets(&self) -> Vec<[u32; 4]> {
        (0..self.tets.len())
            .filter(|&t| !self.degenerate[t])
            .map(|t| self.tets[t])
            .collect()
    }

    pub fn tet_points(&self, t: usize) -> [DVec3; 4] {
        self.tets[t].map(|v| self.points[v as usize])
    }

    /// Faces with no neighbour, as `(tet, face)`.
    pub fn boundary_faces(&self) -> Vec<(u32, u8)> {
        let mut out = Vec::new();
        for (t, nb) in self.neighbors.iter().enumerate() {
            if self.degenerate[t] {
                continue;
            }
            for (f, &n) in nb.iter().enumerate() {
                if n == BOUNDARY {
                    out.push((t as u32, f as u8));
                }
            }
        }
        out
    }

    /// The centre and radius of the sphere around the bounding box.
    pub fn bounding_sphere(&self) -> (DVec3, f64) {
        bounding_sphere(self.bounds())
    }

    /// The longest edge of the whole mesh.
    pub fn max_edge_length(&self) -> f64 {
        (0..self.tets.len())
            .filter(|&t| !self.degenerate[t])
            .map(|t| max_edge(&self.tet_points(t)))
            .fold(0.0, f64::max)
    }
}

/// Centre and radius (half the diagonal) of the sphere around bounds
/// `[xmin, ymin, zmin, xmax, ymax, zmax]`.
pub fn bounding_sphere(b: [f64; 6]) -> (DVec3, f64) {
    let lo = DVec3::new(b[0], b[1], b[2]);
    let hi = DVec3::new(b[3], b[4], b[5]);
    ((lo + hi) * 0.5, (hi - lo).length() * 0.5)
}

/// The longest of a tet's six edges.
pub fn max_edge(p: &[DVec3; 4]) -> f64 {
    let mut m: f64 = 0.0;
    for i in 0..4 {
        for j in i + 1..4 {
            m = m.max(p[i].distance(p[j]));
        }
    }
    m
}

/// The four face planes of a positively oriented tet: unit outward normal `n_i`
/// and constant `a_i` with `n_i · x = a_i` on face `i` (opposite vertex `i`, §3.2).
pub fn tet_planes(p: &[DVec3; 4]) -> [(DVec3, f64); 4] {
    std::array::from_fn(|i| face_plane(p, i))
}

/// Face `i`'s plane of [`tet_planes`] alone.
pub fn face_plane(p: &[DVec3; 4], i: usize) -> (DVec3, f64) {
    let [a, b, c] = FACE_VERTS[i].map(|k| p[k]);
    let n = (b - a).cross(c - a).normalize_or_zero();
    (n, n.dot(a))
}

/// The constant gradient `g` of the linear scalar in a tet and the offset `c`
/// with `s(x) = g · x + c`.
pub fn tet_gradient(p: &[DVec3; 4], s: [f64; 4]) -> (DVec3, f64) {
    let (e1, e2, e3) = (p[1] - p[0], p[2] - p[0], p[3] - p[0]);
    let det = e1.dot(e2.cross(e3));
    if det == 0.0 {
        return (DVec3::ZERO, s[0]);
    }
    let g = ((s[1] - s[0]) * e2.cross(e3)
        + (s[2] - s[0]) * e3.cross(e1)
        + (s[3] - s[0]) * e1.cross(e2))
        / det;
    (g, s[0] - g.dot(p[0]))
}
