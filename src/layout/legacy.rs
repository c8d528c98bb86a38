//! The paper's vertex layout (§6, ALGORITHM.md §5): 12 vertex instances per tet
//! (4 faces × 3), each carrying the one plane it needs — the face opposite its
//! own vertex — plus what the edge fix (§4.3) needs.
//!
//! Vertex instance `k` (0, 1, 2 in counter-clockwise order) of face `f` is vertex
//! `v = FACE_VERTS[f][k]`; its component index is `k`, and its own `t` is the
//! distance along the ray to the plane opposite `v`. The edge it starts,
//! `(c_k, c_{k+1})`, is shared with the face opposite `c_{k+2}` (slot `k + 2`);
//! the full fix also needs the face opposite `c_{k+1}` (slot `k + 1`).
//!
//! The paper's four attributes (§6: "four separate vertex arrays") are fewer
//! vertex arrays here, all in one device-local buffer, drawn with one call
//! (`Arrays`). In mesh order, two: the positions alone (what the ceiling draws)
//! and the ray parameters of each vertex instance interleaved in one record;
//! every array streams. In a visibility order (sorted `volume`) the draw jumps
//! from cell to cell through the records, and each jump costs the vertex stage
//! a cache miss per array it reads, so a sorted scene gets one array: each
//! vertex instance's position and parameters in one record, a cell's 12 in a
//! row (docs/results.md: four arrays → two → one, each a few points of
//! emission's speed in the sorted draw).
//!
//! | `Arrays::Two` array | location | f32 (720 B/tet) | i16 (456 B/tet) |
//! |---|---|---|---|
//! | 0 | 0 | position xyz (relative to the mesh centre) + `h` | same, 4 × f32 |
//! | 1 | 1 | `n_0, n_1` (Eq. 4 sign convention), index, `q` = max edge | 4 × snorm16: `n_0, n_1, index/4, q/q_max` |
//! | 1 | 2 | gradient xyz + scalar | 4 × snorm16: `g/g_max`, `(s − s_min)/Δs` |
//! | 1 | 3 | adjacent-face normal xyz | 3 × snorm16 |
//! | 1 | 4 (`full` only) | second adjacent normal | 3 × snorm16 |
//!
//! `Arrays::One` holds the same attributes in the same order in one record; an
//! i16 record is padded from 38 to 40 bytes (480 B/tet), since the f32 position
//! of the next record must start on 4 bytes.
//!
//! Only what the scene needs is built: `thickness` has no scalar, so no location 2
//! (528 / 336 B/tet); `--edge-fix off` needs no adjacent normal, so no location 3;
//! `full` adds location 4 (864 / 528 B/tet).
//!
//! `h = a − n·v`, the distance from the vertex to its opposite plane, is what
//! Eq. 3's numerator is at the vertex itself. It is view-independent, so it is
//! computed here in f64 instead of on the GPU from `a` and the position in f32,
//! which would cancel catastrophically for meshes far from the origin; the shader
//! then computes `t = h / (n·d)`.

use crate::error::{Error, Result};
use crate::gpu::{AttrFormat, VertexAttr, VertexBinding};
use crate::mem::FirstTouch;
use crate::mesh::{max_edge, tet_gradient, tet_planes, TetMesh, FACE_VERTS};
use glam::DVec3;
use rayon::prelude::*;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VertexFormat {
    F32,
    I16,
}

impl VertexFormat {
    pub fn name(self) -> &'static str {
        match self {
            VertexFormat::F32 => "f32",
            VertexFormat::I16 => "i16",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EdgeFix {
    Off,
    On,
    Full,
}

impl EdgeFix {
    pub fn name(self) -> &'static str {
        match self {
            EdgeFix::Off => "off",
            EdgeFix::On => "on",
            EdgeFix::Full => "full",
        }
    }
}

pub const VERTICES_PER_TET: usize = 12;

/// How the attributes of a vertex instance are split into vertex arrays.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Arrays {
    /// The positions alone, the rest of each vertex instance in one record:
    /// for draws in mesh order, where every array streams.
    Two,
    /// Everything of a vertex instance in one record: for draws in a
    /// visibility order, which jump from cell to cell.
    One,
}

/// Values the shader needs to decode the records.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decode {
    /// Centre subtracted from positions.
    pub origin: DVec3,
    /// i16: `q = q_max · stored`, `g = g_max · stored`, `s = s_min + Δs · stored`.
    pub q_max: f64,
    pub g_max: f64,
    pub s_min: f64,
    pub s_range: f64,
}

/// One vertex array: how the pipeline reads it (its attributes, at their
/// offsets in a vertex's record).
pub struct Stream {
    pub binding: VertexBinding,
}

/// The records of a mesh's drawn tets, written on demand (`fill`) straight
/// into the memory they are drawn from: a mesh never has its records in host
/// memory twice.
pub struct LegacyLayout<'m> {
    pub streams: Vec<Stream>,
    /// Tets in the buffer (degenerate ones are skipped).
    pub tets: usize,
    pub decode: Decode,
    pub format: VertexFormat,
    pub edge_fix: EdgeFix,
    mesh: &'m TetMesh,
    scalar: Option<&'m [f64]>,
    /// The mesh tet of each drawn tet.
    kept: Vec<u32>,
    arrays: Vec<(u32, usize)>,
    split: Arrays,
}

impl LegacyLayout<'_> {
    /// Bytes of array `a` a tet (its 12 records).
    pub fn tet_bytes(&self, a: usize) -> usize {
        self.streams[a].binding.stride as usize * VERTICES_PER_TET
    }

    /// Writes the records of the drawn tets from `first` into `dst`: one slice
    /// per array, each a whole number of tets long (the same number), in
    /// parallel blocks, each written through `touch` (which backs fresh memory
    /// apart).
    pub fn fill(&self, first: usize, dst: &mut [&mut [u8]], touch: &FirstTouch) {
        let per: Vec<usize> = (0..self.streams.len()).map(|a| self.tet_bytes(a)).collect();
        let n = dst.first().map_or(0, |d| d.len() / per[0]);
        let kept = &self.kept[first..first + n];
        let w = Writer {
            format: self.format,
            decode: self.decode,
            arrays: &self.arrays,
            split: self.split,
        };
        // Each block of tets fills its own piece of every array.
        let mut blocks: Vec<Vec<&mut [u8]>> = (0..n.div_ceil(BLOCK)).map(|_| Vec::new()).collect();
        for (a, d) in dst.iter_mut().enumerate() {
            for (b, piece) in d.chunks_mut(BLOCK * per[a]).enumerate() {
                blocks[b].push(piece);
            }
        }
        let bindings: Vec<&VertexBinding> = self.streams.iter().map(|s| &s.binding).collect();
        blocks
            .into_par_iter()
            .zip(kept.par_chunks(BLOCK))
            .for_each(|(mut pieces, block)| {
                touch.block(&mut pieces, || {
                    let mut out: Vec<Vec<u8>> = (per.iter())
                        .map(|p| Vec::with_capacity(block.len() * p))
                        .collect();
                    for &t in block {
                        let geo = TetGeometry::of(self.mesh, self.scalar, t as usize);
                        for fv in FACE_VERTS {
                            for k in 0..3 {
                                w.vertex(&mut out, &geo, fv, k);
                                // Each record padded to its stride.
                                for (o, b) in out.iter_mut().zip(&bindings) {
                                    o.resize(o.len().next_multiple_of(b.stride as usize), 0);
                                }
                            }
                        }
                    }
                    out
                })
            });
    }

    pub fn bytes_per_tet(&self) -> usize {
        self.streams
            .iter()
            .map(|s| s.binding.stride as usize)
            .sum::<usize>()
            * VERTICES_PER_TET
    }
    pub fn vertex_count(&self) -> u32 {
        (self.tets * VERTICES_PER_TET) as u32
    }
    pub fn bytes(&self) -> usize {
        self.bytes_per_tet() * self.tets
    }
}

/// Which attributes a scene needs: (location, components).
fn arrays(with_scalar: bool, fix: EdgeFix) -> Vec<(u32, usize)> {
    let mut v = vec![(0, 4), (1, 4)];
    if with_scalar {
        v.push((2, 4));
    }
    if fix != EdgeFix::Off {
        v.push((3, 3));
    }
    if fix == EdgeFix::Full {
        v.push((4, 3));
    }
    v
}

/// The vertex arrays of the attributes `arrays` (location 0 first): the
/// positions and one record of every other attribute (`Arrays::Two`), or one
/// record of them all (`Arrays::One`, its stride a multiple of 4 bytes).
fn vertex_arrays(
    format: VertexFormat,
    arrays: &[(u32, usize)],
    split: Arrays,
) -> Vec<VertexBinding> {
    let record = |attrs: &[(u32, usize)]| {
        let mut r = VertexBinding {
            stride: 0,
            attrs: Vec::new(),
        };
        for &(loc, c) in attrs {
            let one = binding(format, loc, c);
            r.attrs.push(VertexAttr {
                offset: r.stride,
                ..one.attrs[0]
            });
            r.stride += one.stride;
        }
        r
    };
    match split {
        Arrays::Two => vec![binding(format, 0, 4), record(&arrays[1..])],
        Arrays::One => {
            let mut r = record(arrays);
            r.stride = r.stride.div_ceil(4) * 4;
            vec![r]
        }
    }
}

/// One attribute alone: its format at offset 0, its size as the stride.
fn binding(format: VertexFormat, location: u32, comps: usize) -> VertexBinding {
    let (f, size) = match (format, location, comps) {
        (_, 0, _) | (VertexFormat::F32, _, 4) => (AttrFormat::F32x4, 16),
        (VertexFormat::F32, _, _) => (AttrFormat::F32x3, 12),
        (VertexFormat::I16, _, 4) => (AttrFormat::Snorm16x4, 8),
        (VertexFormat::I16, _, _) => (AttrFormat::Snorm16x3, 6),
    };
    VertexBinding {
        stride: size,
        attrs: vec![VertexAttr {
            location,
            format: f,
            offset: 0,
        }],
    }
}

fn snorm(v: f64) -> [u8; 2] {
    ((v.clamp(-1.0, 1.0) * 32767.0).round() as i16).to_le_bytes()
}

/// Tets per parallel work item.
const BLOCK: usize = 4096;

/// The records of every non-degenerate tet, in the arrays `split` says (their
/// bytes written by `LegacyLayout::fill`). `scalar`: per point, or `None`
/// (thickness), which builds no scalar array.
pub fn build<'m>(
    mesh: &'m TetMesh,
    scalar: Option<&'m [f64]>,
    format: VertexFormat,
    fix: EdgeFix,
    split: Arrays,
) -> Result<LegacyLayout<'m>> {
    let kept: Vec<usize> = (0..mesh.tets.len())
        .filter(|&t| !mesh.degenerate[t])
        .collect();
    if kept.is_empty() {
        return Err(Error::usage("the mesh has no non-degenerate tets to draw"));
    }
    if kept.len() > (u32::MAX as usize) / VERTICES_PER_TET {
        return Err(Error::usage(format!(
            "{} tets are too many for one draw call",
            kept.len()
        )));
    }
    let arrays = arrays(scalar.is_some(), fix);
    let streams = vertex_arrays(format, &arrays, split)
        .into_iter()
        .map(|binding| Stream { binding })
        .collect();
    Ok(LegacyLayout {
        streams,
        tets: kept.len(),
        decode: decode_of(mesh, scalar, &kept),
        format,
        edge_fix: fix,
        mesh,
        scalar,
        kept: kept.into_iter().map(|t| t as u32).collect(),
        arrays,
        split,
    })
}

/// One tet's view-independent data: its points and scalars, its four face
/// planes, the gradient of its linear field and its longest edge.
struct TetGeometry {
    p: [DVec3; 4],
    s: [f64; 4],
    planes: [(DVec3, f64); 4],
    g: DVec3,
    q: f64,
}

impl TetGeometry {
    fn of(mesh: &TetMesh, scalar: Option<&[f64]>, t: usize) -> TetGeometry {
        let p = mesh.tet_points(t);
        let s = scalars_of(mesh, scalar, t);
        TetGeometry {
            p,
            s,
            planes: tet_planes(&p),
            g: tet_gradient(&p, s).0,
            q: max_edge(&p),
        }
    }
}

/// A tet's scalars at its vertices (zeros without a field).
fn scalars_of(mesh: &TetMesh, scalar: Option<&[f64]>, t: usize) -> [f64; 4] {
    scalar
        .map(|v| mesh.tets[t].map(|i| v[i as usize]))
        .unwrap_or([0.0; 4])
}

/// The origin and the i16 records' scales: the longest edge, the steepest
/// gradient component and the scalar range over the drawn tets.
fn decode_of(mesh: &TetMesh, scalar: Option<&[f64]>, kept: &[usize]) -> Decode {
    let range = match scalar {
        Some(s) => s.iter().fold([f64::INFINITY, f64::NEG_INFINITY], |r, &v| {
            [r[0].min(v), r[1].max(v)]
        }),
        None => [0.0, 0.0],
    };
    let (q_max, g_max) = kept
        .par_iter()
        .map(|&t| {
            // Only what the i16 scales need; the planes are computed once, per record.
            let p = mesh.tet_points(t);
            let g = tet_gradient(&p, scalars_of(mesh, scalar, t)).0;
            (max_edge(&p), g.abs().max_element())
        })
        .reduce(|| (0.0, 0.0), |a, b| (a.0.max(b.0), a.1.max(b.1)));
    Decode {
        origin: mesh.bounding_sphere().0,
        q_max,
        g_max: if g_max > 0.0 { g_max } else { 1.0 },
        s_min: range[0],
        s_range: crate::optics::tables::span(range),
    }
}

/// A face normal for the edge fix's attributes: three components (the fourth
/// is not written).
fn normal(n: DVec3) -> [f64; 4] {
    [n.x, n.y, n.z, 0.0]
}

/// How a vertex's record is written: the format (f32, or i16 by the decode
/// scales), its attributes by location, and the array each location goes to.
struct Writer<'a> {
    format: VertexFormat,
    decode: Decode,
    arrays: &'a [(u32, usize)],
    split: Arrays,
}

impl Writer<'_> {
    /// `x` in the record's format: always f32 where `full_float`.
    fn enc(&self, x: f64, out: &mut Vec<u8>, full_float: bool) {
        if full_float || self.format == VertexFormat::F32 {
            out.extend_from_slice(&(x as f32).to_le_bytes());
        } else {
            out.extend_from_slice(&snorm(x));
        }
    }

    /// The record of vertex `k` of face `fv`: its attributes in location order,
    /// each into its array, one after another.
    fn vertex(&self, out: &mut [Vec<u8>], geo: &TetGeometry, fv: [usize; 3], k: usize) {
        let TetGeometry { p, s, planes, g, q } = geo;
        let d = &self.decode;
        let v = fv[k];
        let (mut n, a) = planes[v];
        // Eq. 3's numerator at the vertex itself: its height above the opposite plane.
        let mut h = a - n.dot(p[v]);
        // Eq. 4 sign convention: send the plane with n_2 >= 0; negating the
        // whole plane leaves t unchanged (h is negated with it).
        if n.z < 0.0 {
            n = -n;
            h = -h;
        }
        let pos = p[v] - d.origin;
        let i16 = self.format == VertexFormat::I16;
        for &(loc, _) in self.arrays {
            let values: [f64; 4] = match loc {
                0 => [pos.x, pos.y, pos.z, h],
                1 if i16 => [n.x, n.y, k as f64 / 4.0, q / d.q_max],
                1 => [n.x, n.y, k as f64, *q],
                2 if i16 => [
                    g.x / d.g_max,
                    g.y / d.g_max,
                    g.z / d.g_max,
                    (s[v] - d.s_min) / d.s_range,
                ],
                2 => [g.x, g.y, g.z, s[v]],
                // §4.3: the face across the edge this vertex starts (slot k + 2) …
                3 => normal(planes[fv[(k + 2) % 3]].0),
                // … and, for the full fix, the other neighbouring face (slot k + 1).
                _ => normal(planes[fv[(k + 1) % 3]].0),
            };
            // The edge fix's normals have three components (`normal`).
            let count = if loc >= 3 { 3 } else { 4 };
            let o = &mut out[self.array_of(loc)];
            for &x in &values[..count] {
                self.enc(x, o, loc == 0);
            }
        }
    }

    /// The array each location is written to.
    fn array_of(&self, loc: u32) -> usize {
        match self.split {
            Arrays::Two => (loc > 0) as usize,
            Arrays::One => 0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::ScalarField;

    /// The corner tet (0,0,0), (1,0,0), (0,1,0), (0,0,1), shifted by `offset`,
    /// with the scalar `s = x + 2y + 3z`.
    fn corner(offset: DVec3) -> TetMesh {
        let p: Vec<DVec3> = [DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z]
            .iter()
            .map(|&v| v + offset)
            .collect();
        let s = p.iter().map(|v| v.x + 2.0 * v.y + 3.0 * v.z).collect();
        TetMesh::new(
            "corner",
            p,
            vec![[0, 1, 2, 3]],
            vec![ScalarField {
                name: "s".into(),
                values: s,
            }],
        )
        .expect("valid tet")
    }

    /// Every array's bytes, filled into host memory.
    fn arrays_of(l: &LegacyLayout) -> Vec<Vec<u8>> {
        let mut v: Vec<Vec<u8>> = (0..l.streams.len())
            .map(|a| vec![0u8; l.tets * l.tet_bytes(a)])
            .collect();
        let mut dst: Vec<&mut [u8]> = v.iter_mut().map(|d| d.as_mut_slice()).collect();
        l.fill(0, &mut dst, &FirstTouch::new(false));
        v
    }

    /// The bytes of attribute `location` of every vertex, out of its array.
    fn attribute(l: &LegacyLayout, location: u32) -> Vec<u8> {
        let (i, a) = l
            .streams
            .iter()
            .enumerate()
            .find_map(|(i, s)| {
                let a = s.binding.attrs.iter().find(|a| a.location == location)?;
                Some((i, a))
            })
            .expect("the attribute is built");
        let s = &l.streams[i];
        let size = binding(l.format, location, if location > 2 { 3 } else { 4 }).stride as usize;
        arrays_of(l)[i]
            .chunks_exact(s.binding.stride as usize)
            .flat_map(|v| v[a.offset as usize..a.offset as usize + size].to_vec())
            .collect()
    }

    fn f32s(b: &[u8]) -> Vec<f32> {
        b.chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect()
    }

    #[test]
    fn records_have_the_papers_sizes() {
        let m = corner(DVec3::ZERO);
        let s = &m.scalars[0].values;
        let f = build(&m, Some(s), VertexFormat::F32, EdgeFix::On, Arrays::Two).unwrap();
        assert_eq!(
            f.bytes_per_tet(),
            720,
            "§6: 15 floats (here 60 bytes) × 12 vertices"
        );
        assert_eq!(f.bytes(), 720);
        assert_eq!(f.vertex_count(), 12);
        let i = build(&m, Some(s), VertexFormat::I16, EdgeFix::On, Arrays::Two).unwrap();
        assert_eq!(i.bytes_per_tet(), 456, "§6: 38 bytes × 12 vertices");
        let t = build(&m, None, VertexFormat::F32, EdgeFix::Off, Arrays::Two).unwrap();
        assert_eq!(t.bytes_per_tet(), 384, "thickness: position and plane only");
        let full = build(&m, Some(s), VertexFormat::F32, EdgeFix::Full, Arrays::Two).unwrap();
        assert_eq!(full.bytes_per_tet(), 864, "the full fix's second normal");
        // Two arrays: the positions alone, the rest of each vertex in one record.
        let locations = |l: &LegacyLayout| -> Vec<Vec<u32>> {
            l.streams
                .iter()
                .map(|s| s.binding.attrs.iter().map(|a| a.location).collect())
                .collect()
        };
        assert_eq!(locations(&full), [vec![0], vec![1, 2, 3, 4]]);
        assert_eq!(locations(&t), [vec![0], vec![1]]);
        assert_eq!(i.streams[1].binding.stride, 22, "8 + 8 + 6 bytes");
        let offsets: Vec<u32> = i.streams[1]
            .binding
            .attrs
            .iter()
            .map(|a| a.offset)
            .collect();
        assert_eq!(offsets, [0, 8, 16]);
    }

    #[test]
    fn each_vertex_holds_its_opposite_plane() {
        let offset = DVec3::new(1e3, -2e3, 5e2);
        let m = corner(offset);
        let l = build(
            &m,
            Some(&m.scalars[0].values),
            VertexFormat::F32,
            EdgeFix::On,
            Arrays::Two,
        )
        .unwrap();
        let pos = f32s(&arrays_of(&l)[0]);
        let plane = f32s(&attribute(&l, 1));
        let grad = f32s(&attribute(&l, 2));
        let corners = [DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z];
        for (f, fv) in FACE_VERTS.iter().enumerate() {
            let mut slots = Vec::new();
            for (k, &v) in fv.iter().enumerate() {
                let r = 4 * (3 * f + k);
                // Positions relative to the origin the shader adds back.
                let p = DVec3::new(pos[r] as f64, pos[r + 1] as f64, pos[r + 2] as f64)
                    + l.decode.origin;
                assert!(
                    (p - (corners[v] + offset)).length() < 1e-3,
                    "face {f} vertex {k}"
                );
                // Eq. 4: n_2 rebuilt from two components is non-negative; the
                // stored h is the vertex's signed height over its opposite plane.
                let (n0, n1) = (plane[r] as f64, plane[r + 1] as f64);
                assert!(n0 * n0 + n1 * n1 <= 1.0 + 1e-6);
                let height = if v == 0 { 1.0 / 3f64.sqrt() } else { 1.0 };
                assert!(
                    ((pos[r + 3] as f64).abs() - height).abs() < 1e-6,
                    "vertex {v}: h = {}",
                    pos[r + 3]
                );
                slots.push(plane[r + 2] as usize);
                assert!((plane[r + 3] - 2f32.sqrt()).abs() < 1e-6, "q = max edge");
                assert_eq!(
                    [grad[r], grad[r + 1], grad[r + 2]],
                    [1.0, 2.0, 3.0],
                    "the tet's gradient"
                );
            }
            slots.sort();
            assert_eq!(slots, vec![0, 1, 2], "face {f}: one r/s/t slot per vertex");
        }
    }

    #[test]
    fn i16_records_decode_to_the_f32_ones() {
        let m = corner(DVec3::new(0.3, 0.1, -0.2));
        let s = &m.scalars[0].values;
        let f = build(&m, Some(s), VertexFormat::F32, EdgeFix::Off, Arrays::Two).unwrap();
        let i = build(&m, Some(s), VertexFormat::I16, EdgeFix::Off, Arrays::Two).unwrap();
        assert_eq!(arrays_of(&f)[0], arrays_of(&i)[0], "positions stay f32");
        let snorm = |b: &[u8]| -> Vec<f64> {
            b.chunks_exact(2)
                .map(|c| i16::from_le_bytes([c[0], c[1]]) as f64 / 32767.0)
                .collect()
        };
        let (fp, ip) = (f32s(&attribute(&f, 1)), snorm(&attribute(&i, 1)));
        let (fg, ig) = (f32s(&attribute(&f, 2)), snorm(&attribute(&i, 2)));
        let d = i.decode;
        for r in (0..48).step_by(4) {
            assert!((fp[r] as f64 - ip[r]).abs() < 1e-4, "n_0");
            assert_eq!(fp[r + 2] as f64, (ip[r + 2] * 4.0).round(), "slot index");
            assert!((fp[r + 3] as f64 - ip[r + 3] * d.q_max).abs() < 1e-4, "q");
            assert!((fg[r] as f64 - ig[r] * d.g_max).abs() < 1e-3, "g_x");
            let s = d.s_min + d.s_range * ig[r + 3];
            assert!((fg[r + 3] as f64 - s).abs() < 1e-3, "s");
        }
    }

    #[test]
    fn one_array_holds_the_same_attributes_in_one_record() {
        let m = corner(DVec3::new(0.3, 0.1, -0.2));
        let s = &m.scalars[0].values;
        for (format, stride) in [(VertexFormat::F32, 60), (VertexFormat::I16, 40)] {
            for fix in [EdgeFix::Off, EdgeFix::On, EdgeFix::Full] {
                let two = build(&m, Some(s), format, fix, Arrays::Two).unwrap();
                let one = build(&m, Some(s), format, fix, Arrays::One).unwrap();
                assert_eq!(one.streams.len(), 1);
                let b = &one.streams[0].binding;
                assert_eq!(b.stride % 4, 0, "each record's f32 position on 4 bytes");
                if fix == EdgeFix::On {
                    assert_eq!(
                        b.stride, stride,
                        "{format:?}: 38 bytes padded to 40 for i16"
                    );
                }
                let locations: Vec<u32> = b.attrs.iter().map(|a| a.location).collect();
                let want: Vec<u32> = two
                    .streams
                    .iter()
                    .flat_map(|s| s.binding.attrs.iter().map(|a| a.location))
                    .collect();
                assert_eq!(locations, want, "every attribute, in location order");
                for &loc in &locations {
                    assert_eq!(
                        attribute(&one, loc),
                        attribute(&two, loc),
                        "{format:?} {fix:?}: location {loc}"
                    );
                }
                assert_eq!(one.vertex_count(), two.vertex_count());
                assert_eq!(one.bytes(), one.bytes_per_tet() * one.tets);
            }
        }
    }

    #[test]
    fn a_mesh_of_degenerate_tets_is_refused() {
        let p = vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::new(1.0, 1.0, 0.0)];
        let m = TetMesh::new("flat", p, vec![[0, 1, 2, 3]], vec![]).unwrap();
        match build(&m, None, VertexFormat::F32, EdgeFix::On, Arrays::Two) {
            Err(Error::Usage(msg)) => assert!(msg.contains("non-degenerate"), "{msg}"),
            Err(e) => panic!("expected a usage error, got {e}"),
            Ok(_) => panic!("a flat tet has nothing to draw"),
        }
    }
}
