//! Writers for small mesh files in every supported format, shared by the
//! readers' tests and the fuzzer's seeds (`tests/common/harness.rs`). Only
//! std and the project's dependencies: `examples/fuzz.rs` includes this file.
#![allow(dead_code)]

use base64::Engine;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The unit cube's 8 corners in VTK hexahedron order, with x offset `dx`.
pub fn hex_points(dx: f64) -> Vec<[f64; 3]> {
    vec![
        [dx, 0., 0.],
        [dx + 1., 0., 0.],
        [dx + 1., 1., 0.],
        [dx, 1., 0.],
        [dx, 0., 1.],
        [dx + 1., 0., 1.],
        [dx + 1., 1., 1.],
        [dx, 1., 1.],
    ]
}

/// Two unit hexahedra side by side sharing the face x = 1 (12 points).
pub fn two_hexes() -> (Vec<[f64; 3]>, Vec<Vec<u32>>) {
    let mut pts = hex_points(0.0);
    pts.extend([[2., 0., 0.], [2., 1., 0.], [2., 0., 1.], [2., 1., 1.]]);
    // second hex: 1, 8, 9, 2, 5, 10, 11, 6
    (
        pts,
        vec![vec![0, 1, 2, 3, 4, 5, 6, 7], vec![1, 8, 9, 2, 5, 10, 11, 6]],
    )
}

/// The unit cube as 6 Kuhn tets on 8 corners in lattice order (i fastest).
pub fn cube_tets() -> (Vec<[f64; 3]>, Vec<[u32; 4]>) {
    let mut pts = Vec::new();
    for k in 0..2 {
        for j in 0..2 {
            for i in 0..2 {
                pts.push([i as f64, j as f64, k as f64]);
            }
        }
    }
    let tets = vec![
        [0, 1, 3, 7],
        [0, 1, 5, 7],
        [0, 2, 3, 7],
        [0, 2, 6, 7],
        [0, 4, 5, 7],
        [0, 4, 6, 7],
    ];
    (pts, tets)
}

/// Unit cubes at integer lattice positions `cells` (each split into the 6 Kuhn
/// tets of [`cube_tets`], corners shared between touching cubes), with the
/// point scalar `scalar(x, y, z)`: an ASCII legacy VTK file. Cubes that share
/// no corner make separate components; a U of cubes makes a non-convex mesh.
pub fn blocks_vtk(cells: &[[usize; 3]], scalar: impl Fn([f64; 3]) -> f64) -> String {
    let dims = [0, 1, 2].map(|a| cells.iter().map(|c| c[a]).max().unwrap_or(0) + 2);
    let idx = |i: usize, j: usize, k: usize| (k * dims[1] * dims[0] + j * dims[0] + i) as u32;
    let mut pts = Vec::new();
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                pts.push([i as f64, j as f64, k as f64]);
            }
        }
    }
    let (_, local) = cube_tets();
    let mut tets = Vec::new();
    for c in cells {
        let corner = |v: u32| {
            idx(
                c[0] + (v & 1) as usize,
                c[1] + ((v >> 1) & 1) as usize,
                c[2] + ((v >> 2) & 1) as usize,
            )
        };
        for t in &local {
            tets.push(t.map(corner));
        }
    }
    // Points no cube uses stay in the file: readers must not care.
    let s: Vec<f64> = pts.iter().map(|&p| scalar(p)).collect();
    ascii_vtk_tets(&pts, &tets, &s)
}

/// A U of five unit cubes on a 4×3×2 lattice: rays along x at 1 < y < 2
/// cross one arm, the gap, and the other arm.
pub const U_CELLS: [[usize; 3]; 5] = [[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0], [2, 1, 0]];

/// `lin = x + 2y + 3z` at the given points.
pub fn lin(pts: &[[f64; 3]]) -> Vec<f64> {
    pts.iter().map(|p| p[0] + 2.0 * p[1] + 3.0 * p[2]).collect()
}

pub fn ascii_vtk_tets(pts: &[[f64; 3]], tets: &[[u32; 4]], scalars: &[f64]) -> String {
    let mut s =
        String::from("# vtk DataFile Version 3.0\ntest\nASCII\nDATASET UNSTRUCTURED_GRID\n");
    s += &format!("POINTS {} float\n", pts.len());
    for p in pts {
        s += &format!("{} {} {}\n", p[0], p[1], p[2]);
    }
    s += &format!("CELLS {} {}\n", tets.len(), tets.len() * 5);
    for t in tets {
        s += &format!("4 {} {} {} {}\n", t[0], t[1], t[2], t[3]);
    }
    s += &format!("CELL_TYPES {}\n", tets.len());
    for _ in tets {
        s += "10\n";
    }
    s += &format!(
        "POINT_DATA {}\nSCALARS lin float 1\nLOOKUP_TABLE default\n",
        pts.len()
    );
    for v in scalars {
        s += &format!("{v}\n");
    }
    s
}

pub fn be_f32(v: f32) -> [u8; 4] {
    v.to_be_bytes()
}

pub fn be_i32(v: i32) -> [u8; 4] {
    v.to_be_bytes()
}

pub fn binary_vtk_hexes(v5: bool) -> Vec<u8> {
    let (pts, cells) = two_hexes();
    let mut b: Vec<u8> =
        b"# vtk DataFile Version 5.1\nbin\nBINARY\nDATASET UNSTRUCTURED_GRID\n".to_vec();
    writeln!(b, "POINTS {} float", pts.len()).unwrap();
    for p in &pts {
        for c in p {
            b.extend(be_f32(*c as f32));
        }
    }
    b.push(b'\n');
    if v5 {
        write!(b, "CELLS 3 16\nOFFSETS vtktypeint64\n").unwrap();
        for o in [0i64, 8, 16] {
            b.extend(o.to_be_bytes());
        }
        b.push(b'\n');
        writeln!(b, "CONNECTIVITY vtktypeint64").unwrap();
        for c in &cells {
            for &v in c {
                b.extend((v as i64).to_be_bytes());
            }
        }
    } else {
        writeln!(b, "CELLS 2 18").unwrap();
        for c in &cells {
            b.extend(be_i32(8));
            for &v in c {
                b.extend(be_i32(v as i32));
            }
        }
    }
    b.push(b'\n');
    writeln!(b, "CELL_TYPES 2").unwrap();
    b.extend(be_i32(12));
    b.extend(be_i32(12));
    b.push(b'\n');
    write!(
        b,
        "POINT_DATA {}\nSCALARS x double\nLOOKUP_TABLE default\n",
        pts.len()
    )
    .unwrap();
    for p in &pts {
        b.extend(p[0].to_be_bytes());
    }
    b.push(b'\n');
    b
}

pub fn vtu(format: &str, compressed: bool, u64_header: bool) -> Vec<u8> {
    let (pts, tets) = cube_tets();
    let coords: Vec<f32> = pts.iter().flatten().map(|&v| v as f32).collect();
    let conn: Vec<i64> = tets.iter().flatten().map(|&v| v as i64).collect();
    let offs: Vec<i64> = (1..=6).map(|k| 4 * k).collect();
    let types: Vec<u8> = vec![10; 6];
    let scal: Vec<f64> = lin(&pts);
    let arrays: Vec<(&str, &str, usize, Vec<u8>)> = vec![
        (
            "Points",
            "Float32",
            3,
            coords.iter().flat_map(|v| v.to_le_bytes()).collect(),
        ),
        (
            "connectivity",
            "Int64",
            1,
            conn.iter().flat_map(|v| v.to_le_bytes()).collect(),
        ),
        (
            "offsets",
            "Int64",
            1,
            offs.iter().flat_map(|v| v.to_le_bytes()).collect(),
        ),
        ("types", "UInt8", 1, types.clone()),
        (
            "lin",
            "Float64",
            1,
            scal.iter().flat_map(|v| v.to_le_bytes()).collect(),
        ),
    ];
    let ascii_of = |name: &str| -> String {
        match name {
            "Points" => coords
                .iter()
                .map(|v| v.to_string())
                .collect::<Vec<_>>()
                .join(" "),
            "connectivity" => conn
                .iter()
                .map(|v| v.to_string())
                .collect::<Vec<_>>()
                .join(" "),
            "offsets" => offs
                .iter()
                .map(|v| v.to_string())
                .collect::<Vec<_>>()
                .join(" "),
            "types" => types
                .iter()
                .map(|v| v.to_string())
                .collect::<Vec<_>>()
                .join(" "),
            _ => scal
                .iter()
                .map(|v| v.to_string())
                .collect::<Vec<_>>()
                .join(" "),
        }
    };
    let hdr = |n: usize| -> Vec<u8> {
        if u64_header {
            (n as u64).to_le_bytes().to_vec()
        } else {
            (n as u32).to_le_bytes().to_vec()
        }
    };
    let block = |raw: &[u8]| -> Vec<u8> {
        if compressed {
            let mut e = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
            e.write_all(raw).unwrap();
            let c = e.finish().unwrap();
            let mut h = hdr(1);
            h.extend(hdr(raw.len()));
            h.extend(hdr(raw.len()));
            h.extend(hdr(c.len()));
            h.extend(c);
            h
        } else {
            let mut h = hdr(raw.len());
            h.extend_from_slice(raw);
            h
        }
    };
    let b64 = |b: &[u8]| base64::engine::general_purpose::STANDARD.encode(b);
    let mut appended: Vec<u8> = Vec::new();
    let mut el = |name: &str, ty: &str, nc: usize, raw: &[u8]| -> String {
        let nm = if name == "Points" {
            String::new()
        } else {
            format!(" Name=\"{name}\"")
        };
        let body = match format {
            "ascii" => format!(" format=\"ascii\">{}</DataArray>", ascii_of(name)),
            "binary" => format!(" format=\"binary\">{}</DataArray>", b64(&block(raw))),
            "appended_b64" => {
                let off = appended.len();
                appended.extend(b64(&block(raw)).into_bytes());
                format!(" format=\"appended\" offset=\"{off}\"/>")
            }
            _ => {
                let off = appended.len();
                appended.extend(block(raw));
                format!(" format=\"appended\" offset=\"{off}\"/>")
            }
        };
        format!("<DataArray type=\"{ty}\"{nm} NumberOfComponents=\"{nc}\"{body}\n")
    };
    let p = el(arrays[0].0, arrays[0].1, 3, &arrays[0].3);
    let c1 = el(arrays[1].0, arrays[1].1, 1, &arrays[1].3);
    let c2 = el(arrays[2].0, arrays[2].1, 1, &arrays[2].3);
    let c3 = el(arrays[3].0, arrays[3].1, 1, &arrays[3].3);
    let s1 = el(arrays[4].0, arrays[4].1, 1, &arrays[4].3);
    let comp = if compressed {
        " compressor=\"vtkZLibDataCompressor\""
    } else {
        ""
    };
    let ht = if u64_header { "UInt64" } else { "UInt32" };
    let mut out = format!(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"{ht}\"{comp}>\n<UnstructuredGrid>\n<Piece NumberOfPoints=\"8\" NumberOfCells=\"6\">\n<PointData>\n{s1}</PointData>\n<Points>\n{p}</Points>\n<Cells>\n{c1}{c2}{c3}</Cells>\n</Piece>\n</UnstructuredGrid>\n"
    )
    .into_bytes();
    match format {
        "appended_raw" => {
            out.extend(b"<AppendedData encoding=\"raw\">\n_");
            out.extend(&appended);
            out.extend(b"\n</AppendedData>\n");
        }
        "appended_b64" => {
            out.extend(b"<AppendedData encoding=\"base64\">\n_");
            out.extend(&appended);
            out.extend(b"\n</AppendedData>\n");
        }
        _ => {}
    }
    out.extend(b"</VTKFile>\n");
    out
}

pub fn plot3d_files(markers: bool, le: bool, padding: usize) -> (Vec<u8>, Vec<u8>) {
    let (ni, nj, nk) = (3usize, 2usize, 2usize);
    let n = ni * nj * nk;
    let i32b = |v: i32| if le { v.to_le_bytes() } else { v.to_be_bytes() };
    let f32b = |v: f32| if le { v.to_le_bytes() } else { v.to_be_bytes() };
    let rec = |out: &mut Vec<u8>, body: Vec<u8>| {
        if markers {
            out.extend(i32b(body.len() as i32));
        }
        let len = body.len();
        out.extend(body);
        if markers {
            out.extend(i32b(len as i32));
        }
    };
    let dims: Vec<u8> = [ni, nj, nk].iter().flat_map(|&v| i32b(v as i32)).collect();
    let mut g = Vec::new();
    rec(&mut g, dims.clone());
    let mut xyz = Vec::new();
    for axis in 0..3 {
        for k in 0..nk {
            for j in 0..nj {
                for i in 0..ni {
                    let v = [i, j, k][axis] as f32 * 0.5;
                    xyz.extend(f32b(v));
                }
            }
        }
    }
    rec(&mut g, xyz);
    let mut q = Vec::new();
    rec(&mut q, dims);
    rec(
        &mut q,
        [2.95f32, 0.0, 2.1e6, 1.3911]
            .iter()
            .flat_map(|&v| f32b(v))
            .collect(),
    );
    let mut body = Vec::new();
    for var in 0..5 {
        for p in 0..n {
            let rho = 1.0 + p as f32;
            let v = match var {
                0 => rho,
                1 => rho * 3.0, // u = 3
                2 => rho * 4.0, // v = 4
                3 => 0.0,
                _ => 100.0,
            };
            body.extend(f32b(v));
        }
    }
    rec(&mut q, body);
    q.extend(vec![0u8; padding]);
    (g, q)
}

pub fn gmsh(binary: bool) -> Vec<u8> {
    let (pts, tets) = cube_tets();
    let mut b: Vec<u8> = Vec::new();
    if !binary {
        let mut s = String::from("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$PhysicalNames\n1\n3 1 \"vol\"\n$EndPhysicalNames\n");
        s += "$Nodes\n1 8 1 8\n3 1 0 8\n";
        for i in 1..=8 {
            s += &format!("{i}\n");
        }
        for p in &pts {
            s += &format!("{} {} {}\n", p[0], p[1], p[2]);
        }
        s += "$EndNodes\n$Elements\n2 8 1 8\n2 1 2 2\n1 1 2 3\n2 2 3 4\n3 1 4 6\n";
        for (k, t) in tets.iter().enumerate() {
            s += &format!(
                "{} {} {} {} {}\n",
                k + 3,
                t[0] + 1,
                t[1] + 1,
                t[2] + 1,
                t[3] + 1
            );
        }
        s += "$EndElements\n$NodeData\n1\n\"lin\"\n1\n0.0\n3\n0\n1\n8\n";
        for (i, v) in lin(&pts).iter().enumerate() {
            s += &format!("{} {v}\n", i + 1);
        }
        s += "$EndNodeData\n";
        return s.into_bytes();
    }
    b.extend(b"$MeshFormat\n4.1 1 8\n");
    b.extend(1i32.to_le_bytes());
    b.extend(b"\n$EndMeshFormat\n$Nodes\n");
    for v in [1u64, 8, 1, 8] {
        b.extend(v.to_le_bytes());
    }
    for v in [3i32, 1, 0] {
        b.extend(v.to_le_bytes());
    }
    b.extend(8u64.to_le_bytes());
    for i in 1..=8u64 {
        b.extend(i.to_le_bytes());
    }
    for p in &pts {
        for c in p {
            b.extend(c.to_le_bytes());
        }
    }
    b.extend(b"\n$EndNodes\n$Elements\n");
    for v in [1u64, 6, 1, 6] {
        b.extend(v.to_le_bytes());
    }
    for v in [3i32, 1, 4] {
        b.extend(v.to_le_bytes());
    }
    b.extend(6u64.to_le_bytes());
    for (k, t) in tets.iter().enumerate() {
        b.extend((k as u64 + 1).to_le_bytes());
        for &v in t {
            b.extend((v as u64 + 1).to_le_bytes());
        }
    }
    b.extend(b"\n$EndElements\n$NodeData\n1\n\"lin\"\n1\n0.0\n3\n0\n1\n8\n");
    for (i, v) in lin(&pts).iter().enumerate() {
        b.extend((i as i32 + 1).to_le_bytes());
        b.extend(v.to_le_bytes());
    }
    b.extend(b"\n$EndNodeData\n");
    b
}

/// TetGen `.node` (with two attributes and a boundary marker) and `.ele` of the
/// unit cube's six tets, 1-based.
pub fn tetgen_files() -> (String, String) {
    let (pts, tets) = cube_tets();
    let mut node = String::from("# cube\n8 3 2 1\n");
    for (i, p) in pts.iter().enumerate() {
        node += &format!(
            "{} {} {} {} {} {} 0 # comment\n",
            i + 1,
            p[0],
            p[1],
            p[2],
            p[0] + 2.0 * p[1] + 3.0 * p[2],
            5.0
        );
    }
    let mut ele = String::from("6 4 0\n");
    for (k, t) in tets.iter().enumerate() {
        ele += &format!(
            "{} {} {} {} {}\n",
            k + 1,
            t[0] + 1,
            t[1] + 1,
            t[2] + 1,
            t[3] + 1
        );
    }
    (node, ele)
}

/// A ParaView colour-map JSON (one map, with opacity points).
pub fn paraview_tf() -> String {
    r#"[{"Name": "test", "ColorSpace": "RGB",
 "RGBPoints": [0.0, 0.0, 0.0, 1.0, 2.5, 1.0, 1.0, 1.0, 6.0, 1.0, 0.0, 0.0],
 "Points": [0.0, 0.0, 0.5, 0.0, 6.0, 1.0, 0.5, 0.0]}]"#
        .to_string()
}

/// A scene file naming `mesh` (relative to the scene) with most keys set.
pub fn scene_toml(mesh: &str) -> String {
    format!(
        "mesh = \"{mesh}\"\nscalar = \"lin\"\nmodel = \"emission\"\npath = \"reference\"\nsize = \"16x12\"\n\
         tf = [[0, 0, 0, 1, 0], [6, 1, 0, 0, 1]]\ntf_range = [0.0, 6.0]\ndensity = 1.5\nview = [30.0, 20.0]\n\
         min_texture = 64\ntable = 64\nclip = [[1, 0, 0, 0.1]]\nisovalues = [[3, 1, 0, 0]]\n\
         lights = [[0, 0, 1, 1, 1, 1]]\ntolerance = 1e-6\n"
    )
}

/// A `.npy` image `(h, w, 4)` of `<f4`, as `cellproj render --raw` writes it.
pub fn npy_image(w: usize, h: usize) -> Vec<u8> {
    let header = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': ({h}, {w}, 4), }}");
    let pad = 64 - (10 + header.len() + 1) % 64;
    let mut b = b"\x93NUMPY\x01\x00".to_vec();
    let hl = (header.len() + pad + 1) as u16;
    b.extend(hl.to_le_bytes());
    b.extend(header.as_bytes());
    b.extend(std::iter::repeat_n(b' ', pad));
    b.push(b'\n');
    for k in 0..w * h * 4 {
        b.extend(((k % 7) as f32 * 0.25).to_le_bytes());
    }
    b
}

/// Writes `data` to `dir/name`.
fn put(dir: &Path, name: &str, data: impl AsRef<[u8]>) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, data).expect("write a test file");
    p
}

/// An ASCII `.vtu` of tets with the point field `lin`.
pub fn ascii_vtu_tets(pts: &[[f64; 3]], tets: &[[u32; 4]], lin: &[f64]) -> String {
    let join = |v: Vec<String>| v.join(" ");
    let points = join(
        pts.iter()
            .map(|p| format!("{:?} {:?} {:?}", p[0], p[1], p[2]))
            .collect(),
    );
    let conn = join(tets.iter().flatten().map(|v| v.to_string()).collect());
    let offsets = join((1..=tets.len()).map(|i| (4 * i).to_string()).collect());
    let types = join(tets.iter().map(|_| "10".to_string()).collect());
    let field = join(lin.iter().map(|v| format!("{v:?}")).collect());
    format!(
        r#"<?xml version="1.0"?>
<VTKFile type="UnstructuredGrid" version="0.1" byte_order="LittleEndian">
<UnstructuredGrid><Piece NumberOfPoints="{}" NumberOfCells="{}">
<PointData Scalars="lin"><DataArray type="Float64" Name="lin" format="ascii">{field}</DataArray></PointData>
<Points><DataArray type="Float64" NumberOfComponents="3" format="ascii">{points}</DataArray></Points>
<Cells>
<DataArray type="Int32" Name="connectivity" format="ascii">{conn}</DataArray>
<DataArray type="Int32" Name="offsets" format="ascii">{offsets}</DataArray>
<DataArray type="UInt8" Name="types" format="ascii">{types}</DataArray>
</Cells></Piece></UnstructuredGrid></VTKFile>
"#,
        pts.len(),
        tets.len()
    )
}

/// A mesh written whole (`whole.vtu`) and as `parts` pieces named by
/// `mesh.pvtu` (consecutive runs of its cells, each piece with the points it
/// uses, repeated where pieces meet): (the .vtu, the .pvtu).
pub fn pvtu_pieces(
    dir: &Path,
    pts: &[[f64; 3]],
    tets: &[[u32; 4]],
    parts: usize,
) -> (PathBuf, PathBuf) {
    let lin = |p: &[f64; 3]| p[0] + 2.0 * p[1] + 3.0 * p[2];
    let all: Vec<f64> = pts.iter().map(lin).collect();
    let whole = put(dir, "whole.vtu", ascii_vtu_tets(pts, tets, &all));
    let mut names = Vec::new();
    for (i, chunk) in tets.chunks(tets.len().div_ceil(parts)).enumerate() {
        let mut local = std::collections::HashMap::new();
        let mut used = Vec::new();
        let renum: Vec<[u32; 4]> = chunk
            .iter()
            .map(|t| {
                t.map(|v| {
                    *local.entry(v).or_insert_with(|| {
                        used.push(pts[v as usize]);
                        (used.len() - 1) as u32
                    })
                })
            })
            .collect();
        let field: Vec<f64> = used.iter().map(lin).collect();
        let name = format!("piece_{i}.vtu");
        put(dir, &name, ascii_vtu_tets(&used, &renum, &field));
        names.push(name);
    }
    let pieces: String = names
        .iter()
        .map(|n| format!("<Piece Source=\"{n}\"/>\n"))
        .collect();
    let pvtu = put(
        dir,
        "mesh.pvtu",
        format!(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"PUnstructuredGrid\" version=\"0.1\">\n<PUnstructuredGrid GhostLevel=\"0\">\n<PPointData Scalars=\"lin\"><PDataArray type=\"Float64\" Name=\"lin\"/></PPointData>\n<PPoints><PDataArray type=\"Float64\" NumberOfComponents=\"3\"/></PPoints>\n{pieces}</PUnstructuredGrid>\n</VTKFile>\n"
        ),
    );
    (whole, pvtu)
}
