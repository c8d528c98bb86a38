//! Every reader, on files the test writes itself (ASCII and binary where the
//! format has both). Counts, bounds and scalar ranges are checked through the
//! library and through `cellproj info --json`.

mod common;
use cellproj::mesh::{self, LoadOptions};
use common::*;

fn load(p: &std::path::Path) -> cellproj::mesh::TetMesh {
    mesh::load(p, &LoadOptions::default()).unwrap_or_else(|e| panic!("load {}: {e}", p.display()))
}

fn assert_close(a: f64, b: f64) {
    assert!((a - b).abs() <= 1e-6 * (1.0 + b.abs()), "{a} vs {b}");
}

#[test]
fn vtk_ascii_classic_tets_with_scalars_and_field() {
    let d = tmp();
    let (pts, tets) = cube_tets();
    let mut s = ascii_vtk_tets(&pts, &tets, &lin(&pts));
    s += "FIELD FieldData 2\nheat 1 8 double\n0 1 2 3 4 5 6 7\nvec 3 8 float\n";
    s += &"0 0 0\n".repeat(8);
    let p = write(d.path(), "cube.vtk", s);
    let m = load(&p);
    assert_eq!(m.tets.len(), 6);
    assert_eq!(m.points.len(), 8);
    assert_eq!(m.scalar("lin").unwrap().range(), [0.0, 6.0]);
    assert_eq!(m.scalar("heat").unwrap().range(), [0.0, 7.0]);
    assert!(
        m.scalar("vec").is_none(),
        "3-component FIELD arrays are not scalars"
    );
    assert_eq!(m.boundary_faces().len(), 12);
    let j = info_json(&p, &[]);
    assert_eq!(j["tets"], 6);
    assert_eq!(j["boundary_faces"], 12);
    // A unit cube: convex, which is when MPVO's face order is exact.
    assert_eq!(j["convex"], true, "{}", j["convexity"]);
    assert_eq!(
        j["bounds"],
        serde_json::json!([0.0, 0.0, 0.0, 1.0, 1.0, 1.0])
    );
}

#[test]
fn vtk_binary_hexahedra_classic_and_v5_are_conforming() {
    let d = tmp();
    for (v5, name) in [(false, "classic.vtk"), (true, "v5.vtk")] {
        let p = write(d.path(), name, binary_vtk_hexes(v5));
        let m = load(&p);
        // Each hexahedron becomes 12 tets around its centroid.
        assert_eq!(m.tets.len(), 24, "{name}");
        assert_eq!(m.points.len(), 14, "{name}");
        // 10 outer quads × 2 triangles: the shared face is split the same way
        // from both sides, or it would show up as 4 more boundary triangles.
        assert_eq!(m.boundary_faces().len(), 20, "{name}");
        assert_eq!(m.scalar("x").unwrap().range(), [0.0, 2.0]);
        // Centroid scalars are averages: 0.5 and 1.5.
        let x = &m.scalar("x").unwrap().values;
        assert_close(x[12], 0.5);
        assert_close(x[13], 1.5);
        assert_eq!(m.report.degenerate, 0);
    }
}

#[test]
fn vtk_wedge_pyramid_voxel() {
    let d = tmp();
    // wedge: triangle (0,1,2) at z=0, (3,4,5) at z=1; pyramid on a unit square; voxel.
    let s = "# vtk DataFile Version 3.0\nt\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 19 double\n\
0 0 0 1 0 0 0 1 0 0 0 1 1 0 1 0 1 1\n\
5 0 0 6 0 0 6 1 0 5 1 0 5.5 0.5 1\n\
10 0 0 11 0 0 10 1 0 11 1 0 10 0 1 11 0 1 10 1 1 11 1 1\n\
CELLS 3 22\n6 0 1 2 3 4 5\n5 6 7 8 9 10\n8 11 12 13 14 15 16 17 18\nCELL_TYPES 3\n13\n14\n11\n";
    let p = write(d.path(), "mixed.vtk", s);
    let m = load(&p);
    // wedge 8 + pyramid 2 + voxel 12
    assert_eq!(m.tets.len(), 22);
    assert_eq!(m.report.degenerate, 0);
    // Total volume is preserved: wedge 0.5, pyramid 1/3, voxel 1.
    let vol: f64 = (0..m.tets.len())
        .map(|t| {
            let q = m.tet_points(t);
            (q[1] - q[0]).dot((q[2] - q[0]).cross(q[3] - q[0])) / 6.0
        })
        .sum();
    assert_close(vol, 0.5 + 1.0 / 3.0 + 1.0);
}

#[test]
fn vtk_structured_grid() {
    let d = tmp();
    let mut s = String::from("# vtk DataFile Version 3.0\ns\nASCII\nDATASET STRUCTURED_GRID\nDIMENSIONS 3 2 2\nPOINTS 12 float\n");
    for k in 0..2 {
        for j in 0..2 {
            for i in 0..3 {
                s += &format!("{i} {j} {k}\n");
            }
        }
    }
    s += "POINT_DATA 12\nSCALARS s float\nLOOKUP_TABLE default\n";
    for i in 0..12 {
        s += &format!("{i}\n");
    }
    let p = write(d.path(), "sg.vtk", s);
    let m = load(&p);
    assert_eq!(m.tets.len(), 12);
    assert_eq!(m.points.len(), 12, "the Kuhn split adds no points");
    assert_eq!(m.boundary_faces().len(), 20);
}

// ---------------------------------------------------------------- VTU

#[test]
fn vtu_every_encoding() {
    let d = tmp();
    for format in ["ascii", "binary", "appended_raw", "appended_b64"] {
        for compressed in [false, true] {
            for u64h in [false, true] {
                if format == "ascii" && (compressed || u64h) {
                    continue;
                }
                let name = format!("{format}_{compressed}_{u64h}.vtu");
                let p = write(d.path(), &name, vtu(format, compressed, u64h));
                let m = mesh::load(&p, &LoadOptions::default())
                    .unwrap_or_else(|e| panic!("{name}: {e}"));
                assert_eq!(m.tets.len(), 6, "{name}");
                assert_eq!(m.scalar("lin").unwrap().range(), [0.0, 6.0], "{name}");
                assert_eq!(m.bounds(), [0.0, 0.0, 0.0, 1.0, 1.0, 1.0], "{name}");
            }
        }
    }
}

// ---------------------------------------------------------------- PLOT3D

/// A 3×2×2 grid and solution; `markers`: Fortran records; `le`: little-endian.

#[test]
fn plot3d_every_layout() {
    let d = tmp();
    for markers in [false, true] {
        for le in [false, true] {
            let (g, q) = plot3d_files(markers, le, 484);
            let gp = write(d.path(), "g.xyz", g);
            let qp = write(d.path(), "g.q", q);
            let m = mesh::load(
                &gp,
                &LoadOptions {
                    format: None,
                    solution: Some(qp.clone()),
                },
            )
            .unwrap_or_else(|e| panic!("markers {markers} le {le}: {e}"));
            assert_eq!(m.tets.len(), 12);
            assert_eq!(m.bounds(), [0.0, 0.0, 0.0, 1.0, 0.5, 0.5]);
            assert_eq!(m.scalar("density").unwrap().range(), [1.0, 12.0]);
            let speed = m.scalar("velocity_magnitude").unwrap().range();
            assert_close(speed[0], 5.0);
            assert_close(speed[1], 5.0);
            // p = 0.4 (e − ½ρ·25): ρ = 1 → 0.4·87.5 = 35; ρ = 12 → 0.4·(100 − 150) = −20.
            let p = m.scalar("pressure").unwrap().range();
            assert_close(p[0], -20.0);
            assert_close(p[1], 35.0);
        }
    }
}

#[test]
fn plot3d_bluntfin_if_present() {
    // The real data set lives outside the project; check it when it is there.
    let Some((g, q)) = common::bluntfin() else {
        return;
    };
    let j = info_json(&g, &["--solution", q.to_str().unwrap()]);
    assert_eq!(j["tets"], 224_874);
    let r = &j["scalars"]["density"];
    assert!((r[0].as_f64().unwrap() - 0.1926).abs() < 1e-4);
    assert!((r[1].as_f64().unwrap() - 4.9775).abs() < 1e-4);
}

// ---------------------------------------------------------------- Gmsh

#[test]
fn gmsh_ascii_and_binary() {
    let d = tmp();
    for binary in [false, true] {
        let p = write(d.path(), "m.msh", gmsh(binary));
        let m = mesh::load(&p, &LoadOptions::default())
            .unwrap_or_else(|e| panic!("binary {binary}: {e}"));
        assert_eq!(m.tets.len(), 6, "surface elements are skipped");
        assert_eq!(m.points.len(), 8);
        assert_eq!(m.scalar("lin").unwrap().range(), [0.0, 6.0]);
        assert_eq!(m.scalar("lin").unwrap().values[7], 6.0);
    }
}

// ---------------------------------------------------------------- TetGen

#[test]
fn tetgen_node_ele_with_attributes() {
    let d = tmp();
    let (node, ele) = tetgen_files();
    write(d.path(), "c.node", node);
    let p = write(d.path(), "c.ele", ele);
    let m = load(&p);
    assert_eq!(m.tets.len(), 6);
    assert_eq!(m.scalar("attr0").unwrap().range(), [0.0, 6.0]);
    assert_eq!(m.scalar("attr1").unwrap().range(), [5.0, 5.0]);
    // Either file names the pair.
    assert_eq!(load(&d.path().join("c.node")).tets.len(), 6);
}

#[test]
fn format_flag_overrides_extension() {
    let d = tmp();
    let (pts, tets) = cube_tets();
    let p = write(
        d.path(),
        "cube.txt",
        ascii_vtk_tets(&pts, &tets, &lin(&pts)),
    );
    let j = info_json(&p, &["--format", "vtk"]);
    assert_eq!(j["tets"], 6);
    let r = run(&["info", p.to_str().unwrap()]);
    assert_eq!(r.code, 2);
    assert!(r.stderr.contains("--format"), "{}", r.stderr);
}

#[test]
fn validation_reorients_and_counts_degenerate() {
    let d = tmp();
    let (mut pts, mut tets) = cube_tets();
    tets[0].swap(0, 1); // inverted (Kuhn tets alternate orientation; flip one more)
    pts.push([0.5, 0.5, 0.5]);
    pts.push([0.25, 0.25, 0.25]);
    pts.push([0.75, 0.75, 0.75]);
    tets.push([0, 7, 9, 10]); // four collinear points: degenerate, far away from others
    let p = write(d.path(), "c.vtk", ascii_vtk_tets(&pts, &tets, &lin(&pts)));
    let m = load(&p);
    assert_eq!(m.report.degenerate, 1);
    let j = info_json(&p, &[]);
    assert_eq!(j["degenerate"], 1);
    // After validation every non-degenerate tet is positively oriented.
    for t in 0..6 {
        let q = m.tet_points(t);
        assert!((q[1] - q[0]).dot((q[2] - q[0]).cross(q[3] - q[0])) > 0.0);
    }
    let reoriented = j["reoriented"].as_u64().unwrap();
    let (_, orig) = cube_tets();
    let negatives = orig
        .iter()
        .enumerate()
        .filter(|(k, t)| {
            let mut t = **t;
            if *k == 0 {
                t.swap(0, 1);
            }
            let q = t.map(|v| glam::DVec3::from_array(pts[v as usize]));
            (q[1] - q[0]).dot((q[2] - q[0]).cross(q[3] - q[0])) < 0.0
        })
        .count();
    assert_eq!(reoriented as usize, negatives);
}

#[test]
fn synthetic_scenes() {
    let c = cellproj::synth::build("cube:3").unwrap();
    assert_eq!(c.tets.len(), 6 * 27);
    assert_eq!(c.scalar("lin").unwrap().range(), [0.0, 6.0]);
    assert_eq!(c.scalar("one").unwrap().range(), [1.0, 1.0]);
    assert_eq!(c.boundary_faces().len(), 6 * 9 * 2);
    let s = cellproj::synth::build("sphere").unwrap();
    assert_eq!(s.tets.len(), 146_334);
    assert_eq!(s.report.degenerate, 0);
    let o = cellproj::synth::build("orbital:10").unwrap();
    assert_eq!(o.tets.len(), 6000);
    assert!(o.scalar("psi").unwrap().range()[1] <= 1.0 + 1e-12);
    // Deterministic.
    assert_eq!(
        cellproj::synth::build("orbital:10").unwrap().points,
        o.points
    );
    for bad in ["torus", "cube:0", "cube:100000"] {
        match cellproj::synth::build(bad) {
            Err(cellproj::Error::Usage(m)) => {
                assert!(m.contains(&format!("'{bad}'")), "{bad}: {m}")
            }
            Err(e) => panic!("{bad}: expected a usage error, got {e}"),
            Ok(_) => panic!("{bad} must be refused"),
        }
    }
}

/// A `.pvtu` of three pieces (points repeated where they meet) reads as the
/// whole mesh: the same cells, one point of each position, the field, the
/// faces shared again (its boundary the whole's); bad `.pvtu` files name the
/// file and the place.
#[test]
fn pvtu_pieces_merge_into_the_whole_mesh() {
    let dir = tmp();
    let cube = cellproj::synth::build("cube:3").unwrap();
    let pts: Vec<[f64; 3]> = cube.points.iter().map(|p| p.to_array()).collect();
    let (whole, pvtu) = pvtu_pieces(dir.path(), &pts, &cube.tets, 3);
    let (a, b) = (load(&whole), load(&pvtu));
    assert_eq!(b.tets.len(), a.tets.len());
    assert_eq!(b.points.len(), a.points.len(), "repeated points merged");
    assert_eq!(
        b.boundary_faces().len(),
        a.boundary_faces().len(),
        "faces shared"
    );
    let f = b
        .scalars
        .iter()
        .find(|f| f.name == "lin")
        .expect("the field");
    for (p, v) in b.points.iter().zip(&f.values) {
        assert_close(*v, p.x + 2.0 * p.y + 3.0 * p.z);
    }
    let cases = [
        ("empty.pvtu", "<VTKFile type=\"PUnstructuredGrid\"><PUnstructuredGrid></PUnstructuredGrid></VTKFile>", "no <Piece"),
        ("nosource.pvtu", "<VTKFile type=\"PUnstructuredGrid\"><PUnstructuredGrid><Piece/></PUnstructuredGrid></VTKFile>", "without a Source"),
        ("missing.pvtu", "<VTKFile type=\"PUnstructuredGrid\"><PUnstructuredGrid><Piece Source=\"gone.vtu\"/></PUnstructuredGrid></VTKFile>", "gone.vtu"),
        ("wrong.pvtu", "<VTKFile type=\"UnstructuredGrid\"></VTKFile>", "PUnstructuredGrid"),
        ("broken.pvtu", "<VTKFile type=\"PUnstructuredGrid\"><PUnstructured", "XML"),
    ];
    for (name, text, says) in cases {
        let p = write(dir.path(), name, text);
        let r = run(&["info", p.to_str().unwrap()]);
        assert_refused(&r, says, name);
        assert!(
            r.stderr.contains(name) || says == "gone.vtu",
            "{name}: {}",
            r.stderr
        );
    }
}

// ---------------------------------------------------------------- memory

/// The readers hold no copy of a file (issue 32): its bytes are mapped and the
/// pages a reader has passed are handed back as it goes, so a file with 64 MiB of
/// white space (a comment, in TetGen's) in it adds far less than 64 MiB to the
/// process's peak — ASCII VTK, binary VTK and TetGen. A comment right after a
/// number ends the number.
#[test]
fn a_file_is_not_held_whole_while_it_is_read() {
    const PAD: usize = 64 << 20;
    let d = tmp();
    // The peak of `info` on a file, and its cells.
    let peak = |p: &std::path::Path| {
        let j = info_json(p, &[]);
        let peak = j["peak_rss_bytes"].as_u64().expect("peak_rss_bytes");
        (peak, j["tets"].as_u64().unwrap())
    };
    // `bytes` with PAD bytes of `filler` (then a newline) before `at`.
    let padded = |bytes: &[u8], at: &[u8], filler: u8| {
        let i = bytes.windows(at.len()).position(|w| w == at).unwrap();
        let mut v = bytes[..i].to_vec();
        v.extend(std::iter::repeat_n(filler, PAD - 1));
        v.push(b'\n');
        v.extend_from_slice(&bytes[i..]);
        v
    };
    let (pts, tets) = cube_tets();
    let ascii = ascii_vtk_tets(&pts, &tets, &lin(&pts)).into_bytes();
    let binary = binary_vtk_hexes(false);
    let (node, ele) = tetgen_files();
    let node = node.replace(" 5 0 # comment", " 5 0#comment");
    let cases: [(&str, Vec<u8>, Vec<u8>); 3] = [
        ("ascii.vtk", ascii.clone(), padded(&ascii, b"CELLS", b' ')),
        (
            "binary.vtk",
            binary.clone(),
            padded(&binary, b"\nCELLS", b' '),
        ),
        (
            "c.node",
            node.clone().into_bytes(),
            padded(node.as_bytes(), b"8 3 2 1", b'#'),
        ),
    ];
    write(d.path(), "c.ele", ele);
    for (name, plain, big) in cases {
        let (small, cells) = peak(&write(d.path(), name, &plain));
        let (large, same) = peak(&write(d.path(), name, &big));
        assert_eq!(cells, same, "{name}: the same mesh");
        let added = large.saturating_sub(small);
        assert!(
            added < (PAD / 4) as u64,
            "{name}: {PAD} bytes more of file added {added} bytes to the peak ({small} → {large})"
        );
    }
    // The comment right after the attribute: 5, not a parse error.
    assert_eq!(
        load(&d.path().join("c.node"))
            .scalar("attr1")
            .unwrap()
            .range(),
        [5.0, 5.0]
    );
}
