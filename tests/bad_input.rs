//! The bad-input corpus: every broken file gets a one-line error that names the
//! file and the place, exit status 2, no panic, and no allocation sized by an
//! unchecked header (huge counts fail at once instead of exhausting memory).

mod common;
use common::*;
use std::path::Path;

/// Runs `info` on `file` and checks the error contract; returns stderr.
fn expect_bad(file: &Path, extra: &[&str], place: &str) -> String {
    let mut args = vec!["info", file.to_str().unwrap()];
    args.extend_from_slice(extra);
    let r = run(&args);
    let err = r.stderr.trim().to_string();
    assert_eq!(
        r.code,
        2,
        "{}: exit {} (stderr: {err})",
        file.display(),
        r.code
    );
    assert!(!err.contains("panicked"), "panic: {err}");
    assert_eq!(err.lines().count(), 1, "one line expected: {err}");
    let name = file.file_name().unwrap().to_str().unwrap();
    assert!(
        err.contains(name),
        "error does not name the file {name}: {err}"
    );
    assert!(
        err.contains(place),
        "error does not name the place '{place}': {err}"
    );
    err
}

fn cube_vtk() -> String {
    let (pts, tets) = cube_tets();
    ascii_vtk_tets(&pts, &tets, &lin(&pts))
}

#[test]
fn truncated_ascii_vtk_at_several_points() {
    let d = tmp();
    let full = cube_vtk();
    for frac in [0.05, 0.2, 0.35, 0.5, 0.65, 0.8, 0.95] {
        let cut = (full.len() as f64 * frac) as usize;
        let p = write(d.path(), &format!("cut{cut}.vtk"), &full[..cut]);
        let r = run(&["info", p.to_str().unwrap()]);
        assert_eq!(r.code, 2, "cut at {cut}: {}", r.stderr);
        assert!(!r.stderr.contains("panicked"));
        assert!(r.stderr.contains(&format!("cut{cut}.vtk")), "{}", r.stderr);
        assert!(
            r.stderr.contains("line") || r.stderr.contains("byte") || r.stderr.contains("file:"),
            "{}",
            r.stderr
        );
    }
}

#[test]
fn truncated_binary_files() {
    let d = tmp();
    // PLOT3D grid cut short: the header's counts no longer fit.
    let mut g = Vec::new();
    for v in [40i32, 32, 32] {
        g.extend(v.to_be_bytes());
    }
    g.extend(vec![0u8; 1000]);
    let p = write(d.path(), "short.xyz", &g);
    expect_bad(&p, &[], "byte");
    // Binary VTK with POINTS data cut off.
    let mut b =
        b"# vtk DataFile Version 3.0\nx\nBINARY\nDATASET UNSTRUCTURED_GRID\nPOINTS 8 float\n"
            .to_vec();
    b.extend(vec![0u8; 50]);
    let p = write(d.path(), "short.vtk", &b);
    let e = expect_bad(&p, &[], "byte");
    assert!(e.contains("truncated"), "{e}");
    // Binary Gmsh cut in the middle of $Nodes.
    let mut m = b"$MeshFormat\n4.1 1 8\n".to_vec();
    m.extend(1i32.to_le_bytes());
    m.extend(b"\n$EndMeshFormat\n$Nodes\n");
    for v in [1u64, 8, 1, 8] {
        m.extend(v.to_le_bytes());
    }
    m.extend([3, 0, 0, 0, 1, 0]);
    let p = write(d.path(), "short.msh", &m);
    expect_bad(&p, &[], "byte");
}

#[test]
fn wrong_magic() {
    let d = tmp();
    expect_bad(&write(d.path(), "a.vtk", "hello\nworld\n"), &[], "line 1");
    expect_bad(&write(d.path(), "a.vtu", "this is not xml <"), &[], "line");
    expect_bad(
        &write(d.path(), "b.vtu", "<?xml version=\"1.0\"?><Other/>"),
        &[],
        "line 1",
    );
    expect_bad(&write(d.path(), "a.msh", "$Mesh\n"), &[], "line 1");
    expect_bad(&write(d.path(), "a.xyz", "abc"), &[], "byte");
    expect_bad(
        &write(
            d.path(),
            "c.vtk",
            "# vtk DataFile Version 3.0\nt\nASCII\nDATASET POLYDATA\n",
        ),
        &[],
        "line 4",
    );
}

#[test]
fn counts_larger_than_the_file() {
    let d = tmp();
    expect_bad(&write(d.path(), "big.vtk", "# vtk DataFile Version 3.0\nt\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 4000000000 float\n0 0 0\n"), &[], "line");
    expect_bad(&write(d.path(), "bigb.vtk", "# vtk DataFile Version 3.0\nt\nBINARY\nDATASET UNSTRUCTURED_GRID\nPOINTS 1000000000 double\n\0\0\0\0"), &[], "byte");
    expect_bad(&write(d.path(), "bigc.vtk", "# vtk DataFile Version 3.0\nt\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 1 float\n0 0 0\nCELLS 2000000000 10000000000\n4 0 0 0 0\n"), &[], "line");
    let vtu = "<?xml version=\"1.0\"?><VTKFile type=\"UnstructuredGrid\"><UnstructuredGrid><Piece NumberOfPoints=\"999999999999\" NumberOfCells=\"1\"></Piece></UnstructuredGrid></VTKFile>";
    expect_bad(&write(d.path(), "big.vtu", vtu), &[], "line");
    let mut m = b"$MeshFormat\n4.1 1 8\n".to_vec();
    m.extend(1i32.to_le_bytes());
    m.extend(b"\n$EndMeshFormat\n$Nodes\n");
    for v in [1u64, u64::MAX / 2, 1, 8] {
        m.extend(v.to_le_bytes());
    }
    expect_bad(&write(d.path(), "big.msh", &m), &[], "byte");
    expect_bad(&write(d.path(), "big.msh2", "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Nodes\n1 900000000000 1 8\n3 1 0 900000000000\n1\n"), &["--format", "msh"], "line");
    expect_bad(
        &write(d.path(), "big.node", "100000000000 3 0 0\n1 0 0 0\n"),
        &[],
        "line",
    );
    let mut g = Vec::new();
    for v in [1_000_000i32, 1_000_000, 1_000_000] {
        g.extend(v.to_be_bytes());
    }
    expect_bad(&write(d.path(), "huge.xyz", &g), &[], "byte");
}

#[test]
fn negative_counts() {
    let d = tmp();
    expect_bad(
        &write(
            d.path(),
            "neg.vtk",
            "# vtk DataFile Version 3.0\nt\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS -5 float\n",
        ),
        &[],
        "line 5",
    );
    expect_bad(&write(d.path(), "neg.node", "-3 3 0 0\n"), &[], "line 1");
    let mut g = Vec::new();
    for v in [-4i32, 2, 2] {
        g.extend(v.to_be_bytes());
    }
    g.extend(vec![0u8; 200]);
    expect_bad(&write(d.path(), "neg.xyz", &g), &[], "byte");
}

#[test]
fn nan_positions_and_scalars() {
    let d = tmp();
    let (mut pts, tets) = cube_tets();
    pts[3][1] = f64::NAN;
    let e = expect_bad(
        &write(
            d.path(),
            "nanp.vtk",
            ascii_vtk_tets(&pts, &tets, &lin(&pts)),
        ),
        &[],
        "point 3",
    );
    assert!(e.contains("not finite"), "{e}");
    let (pts, tets) = cube_tets();
    let mut s = lin(&pts);
    s[5] = f64::NAN;
    expect_bad(
        &write(d.path(), "nans.vtk", ascii_vtk_tets(&pts, &tets, &s)),
        &[],
        "point 5",
    );
    let mut t = lin(&pts);
    t[2] = f64::INFINITY;
    expect_bad(
        &write(d.path(), "infs.vtk", ascii_vtk_tets(&pts, &tets, &t)),
        &[],
        "point 2",
    );
}

#[test]
fn index_out_of_range() {
    let d = tmp();
    let (pts, mut tets) = cube_tets();
    tets[4][2] = 99;
    let e = expect_bad(
        &write(d.path(), "oob.vtk", ascii_vtk_tets(&pts, &tets, &lin(&pts))),
        &[],
        "cell 4",
    );
    assert!(e.contains("99"), "{e}");
    write(
        d.path(),
        "oob.node",
        "4 3 0 0\n0 0 0 0\n1 1 0 0\n2 0 1 0\n3 0 0 1\n",
    );
    expect_bad(
        &write(d.path(), "oob.ele", "1 4 0\n0 0 1 2 7\n"),
        &[],
        "cell 0",
    );
    let msh = "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Nodes\n1 4 1 4\n3 1 0 4\n1\n2\n3\n4\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n$EndNodes\n$Elements\n1 1 1 1\n3 1 4 1\n1 1 2 3 9\n$EndElements\n";
    expect_bad(&write(d.path(), "oob.msh", msh), &[], "cell 0");
}

#[test]
fn non_manifold_face() {
    let d = tmp();
    // Three tets on the face (0, 1, 2).
    let pts = vec![
        [0., 0., 0.],
        [1., 0., 0.],
        [0., 1., 0.],
        [0., 0., 1.],
        [0., 0., -1.],
        [0.3, 0.3, 2.],
    ];
    let tets = vec![[0, 1, 2, 3], [0, 1, 2, 4], [0, 1, 2, 5]];
    let e = expect_bad(
        &write(d.path(), "nm.vtk", ascii_vtk_tets(&pts, &tets, &lin(&pts))),
        &[],
        "cell",
    );
    assert!(e.contains("shared by 3"), "{e}");
}

#[test]
fn unknown_cell_types() {
    let d = tmp();
    let s = "# vtk DataFile Version 3.0\nt\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 4 float\n0 0 0 1 0 0 0 1 0 0 0 1\nCELLS 2 9\n4 0 1 2 3\n3 0 1 2\nCELL_TYPES 2\n10\n5\n";
    let e = expect_bad(&write(d.path(), "tri.vtk", s), &[], "cell 1");
    assert!(e.contains("triangle"), "{e}");
    let s = s
        .replace("\n5\n", "\n42\n")
        .replace("3 0 1 2\n", "4 0 1 2 3\n")
        .replace("CELLS 2 9", "CELLS 2 10");
    expect_bad(&write(d.path(), "t42.vtk", s), &[], "cell 1");
    let msh = "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Nodes\n1 4 1 4\n3 1 0 4\n1\n2\n3\n4\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n$EndNodes\n$Elements\n1 1 1 1\n3 1 77 1\n1 1 2 3 4\n$EndElements\n";
    expect_bad(&write(d.path(), "t77.msh", msh), &[], "line");
}

#[test]
fn empty_mesh() {
    let d = tmp();
    let s = "# vtk DataFile Version 3.0\nt\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 0 float\nCELLS 0 0\nCELL_TYPES 0\n";
    expect_bad(&write(d.path(), "empty.vtk", s), &[], "empty.vtk");
    let s = "# vtk DataFile Version 3.0\nt\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 4 float\n0 0 0 1 0 0 0 1 0 0 0 1\nCELLS 0 0\nCELL_TYPES 0\n";
    let e = expect_bad(&write(d.path(), "nocells.vtk", s), &[], "file");
    assert!(e.contains("empty mesh"), "{e}");
    expect_bad(&write(d.path(), "empty.node", ""), &[], "line 1");
}

#[test]
fn bad_vtu_payloads() {
    let d = tmp();
    let head = "<?xml version=\"1.0\"?><VTKFile type=\"UnstructuredGrid\" header_type=\"UInt32\"><UnstructuredGrid><Piece NumberOfPoints=\"4\" NumberOfCells=\"1\"><Points>";
    // base64 that decodes to a header claiming more bytes than present.
    let claim = {
        use base64::Engine;
        let mut b = 1_000_000u32.to_le_bytes().to_vec();
        b.extend([0u8; 8]);
        base64::engine::general_purpose::STANDARD.encode(b)
    };
    let s = format!("{head}<DataArray type=\"Float32\" NumberOfComponents=\"3\" format=\"binary\">{claim}</DataArray></Points></Piece></UnstructuredGrid></VTKFile>");
    let e = expect_bad(&write(d.path(), "claim.vtu", s), &[], "line 1");
    // The claim is checked against what the counts need, before any allocation.
    assert!(
        e.contains("header says 1000000 bytes, the counts need 48"),
        "{e}"
    );
    let s = format!("{head}<DataArray type=\"Float32\" NumberOfComponents=\"3\" format=\"ascii\">0 0 0 1 0 x</DataArray></Points></Piece></UnstructuredGrid></VTKFile>");
    expect_bad(&write(d.path(), "nan.vtu", s), &[], "line 1");
    let s = format!("{head}<DataArray type=\"Float32\" NumberOfComponents=\"3\" format=\"appended\" offset=\"5000\"/></Points></Piece></UnstructuredGrid><AppendedData encoding=\"raw\">_abc</AppendedData></VTKFile>");
    expect_bad(&write(d.path(), "off.vtu", s), &[], "byte");
}

#[test]
fn missing_file_and_bad_flags() {
    let r = run(&["info", "/nonexistent/mesh.vtk"]);
    assert_eq!(r.code, 2);
    assert!(r.stderr.contains("/nonexistent/mesh.vtk"));
    let r = run(&["info", "--synthetic", "torus"]);
    assert_eq!(r.code, 2);
    assert!(r.stderr.contains("torus"));
    let r = run(&["info", "--bogus-flag"]);
    assert_eq!(r.code, 2);
}

#[test]
fn an_output_named_for_the_other_kind_is_refused() {
    let d = tmp();
    let npy = d.path().join("image.npy");
    let png = d.path().join("values.png");
    let base = [
        "render",
        "--synthetic",
        "cube:2",
        "--size",
        "8x8",
        "--path",
        "reference",
    ];
    let with = |flag: &str, p: &Path| {
        let mut a: Vec<&str> = base.to_vec();
        a.extend([flag, p.to_str().unwrap()]);
        run(&a)
    };
    assert_refused(&with("--out", &npy), "--out writes a PNG", "--out x.npy");
    assert_refused(
        &with("--raw", &png),
        "--raw writes linear values",
        "--raw x.png",
    );
    assert!(!npy.exists() && !png.exists(), "nothing is written");
    // The right kinds still write.
    let mut a: Vec<&str> = base.to_vec();
    a.extend([
        "--out",
        png.to_str().unwrap(),
        "--raw",
        npy.to_str().unwrap(),
    ]);
    let r = run(&a);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(npy.exists() && png.exists());
}
