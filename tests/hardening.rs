//! Regression tests for what mutation fuzzing found (issue: bad-input
//! hardening): each case exits 2 with the file and the place, or renders a
//! finite, right image — never a panic, a hang, an unbounded allocation or a
//! NaN pixel.

mod common;
use common::*;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Runs the binary with a deadline: a hang is a failure, not a stuck suite.
fn run_within(args: &[&str], secs: u64) -> Run {
    let mut child = Command::new(bin())
        .args(args)
        .env("CELLPROJ_VALIDATION", "1")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn cellproj");
    let t0 = Instant::now();
    while child.try_wait().expect("wait").is_none() {
        if t0.elapsed() > Duration::from_secs(secs) {
            let _ = child.kill();
            panic!("{args:?} hung past {secs} s");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = child.wait_with_output().expect("output");
    Run {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// Runs under an address-space limit (KiB), as `ulimit -v` sets it.
fn run_limited(args: &[&str], kib: u64) -> Run {
    let mut cmd = format!("ulimit -v {kib}; exec '{}'", bin());
    for a in args {
        cmd += &format!(" '{a}'");
    }
    let out = Command::new("bash")
        .arg("-c")
        .arg(cmd)
        .output()
        .expect("bash");
    Run {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

fn bad(r: &Run, needles: &[&str]) {
    assert_eq!(r.code, 2, "exit 2 expected: {}", r.stderr);
    assert!(!r.stderr.contains("panicked"), "{}", r.stderr);
    assert_eq!(r.stderr.trim().lines().count(), 1, "one line: {}", r.stderr);
    for n in needles {
        assert!(r.stderr.contains(n), "'{n}' missing: {}", r.stderr);
    }
}

fn cube_vtk(d: &Path) -> std::path::PathBuf {
    let (pts, tets) = cube_tets();
    write(d, "cube.vtk", ascii_vtk_tets(&pts, &tets, &lin(&pts)))
}

#[test]
fn hangs_end_with_a_clear_error() {
    let d = tmp();
    // A Gmsh $NodeData whose string-tag count is u64::MAX, at the end of the file.
    let mut m = String::from_utf8(gmsh(false)).unwrap();
    m = m.replace("$NodeData\n1\n", "$NodeData\n18446744073709551615\n");
    let p = write(d.path(), "tags.msh", m);
    bad(
        &run_within(&["info", p.to_str().unwrap()], 20),
        &["tags.msh", "string tags"],
    );
    // A quadrature tolerance that would never finish.
    let r = run_within(
        &[
            "render",
            "--synthetic",
            "sphere:4",
            "--path",
            "reference",
            "--model",
            "volume",
            "--tolerance",
            "1e-30",
        ],
        20,
    );
    bad(&r, &["--tolerance"]);
    // A FIFO as the mesh, scene or TF: refused, never waited on.
    let fifo = d.path().join("pipe.vtk");
    let ok = Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .expect("mkfifo")
        .success();
    assert!(ok, "mkfifo");
    let f = fifo.to_str().unwrap();
    bad(
        &run_within(&["info", f], 20),
        &["pipe.vtk", "not a regular file"],
    );
    bad(&run_within(&["render", f], 20), &["pipe.vtk"]);
    bad(
        &run_within(&["render", "--synthetic", "cube:2", "--tf", f], 20),
        &["pipe.vtk"],
    );
}

#[test]
fn meshes_with_nothing_drawable_or_huge_values_are_refused_on_every_path() {
    let d = tmp();
    let (pts, tets) = cube_tets();
    // All degenerate: every point on one plane.
    let flat: Vec<[f64; 3]> = pts.iter().map(|p| [p[0], p[1], 0.0]).collect();
    let p = write(
        d.path(),
        "flat.vtk",
        ascii_vtk_tets(&flat, &tets, &lin(&flat)),
    );
    for path in ["reference", "legacy", "modern"] {
        let r = run_within(
            &[
                "render",
                "--mesh",
                p.to_str().unwrap(),
                "--path",
                path,
                "--size",
                "8x8",
            ],
            30,
        );
        bad(&r, &["flat.vtk", "degenerate"]);
    }
    // A point at 1e38 (info and render agree), and at 1e-300 (degenerate).
    for (v, needle) in [(1e38, "point 7"), (1e-300, "degenerate")] {
        let mut q = pts.clone();
        q[7] = [v, v, v];
        let p = write(d.path(), "far.vtk", ascii_vtk_tets(&q, &tets, &lin(&pts)));
        if v > 1.0 {
            bad(
                &run_within(&["info", p.to_str().unwrap()], 20),
                &["far.vtk", needle],
            );
        }
        let r = run_within(
            &[
                "render",
                "--mesh",
                p.to_str().unwrap(),
                "--path",
                "reference",
                "--size",
                "8x8",
            ],
            30,
        );
        bad(&r, &["far.vtk", needle]);
    }
    // Scalars −1e308 and 1e308 in one mesh, and a TF range that overflows.
    let mut s = lin(&pts);
    (s[0], s[1]) = (-1e308, 1e308);
    let p = write(d.path(), "range.vtk", ascii_vtk_tets(&pts, &tets, &s));
    bad(
        &run_within(&["info", p.to_str().unwrap()], 20),
        &["range.vtk", "point 0", "beyond"],
    );
    for path in ["reference", "legacy", "modern"] {
        let r = run_within(
            &[
                "render",
                "--synthetic",
                "cube:2",
                "--path",
                path,
                "--tf-range=-1e308,1e308",
                "--size",
                "8x8",
            ],
            30,
        );
        bad(&r, &["--tf-range"]);
    }
}

/// A zlib stream of `n` zero bytes (deflate compresses them about 1000:1).
fn zeros_zlib(n: usize) -> Vec<u8> {
    use std::io::Write;
    let mut e = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::best());
    let chunk = vec![0u8; 1 << 20];
    let mut left = n;
    while left > 0 {
        let k = left.min(chunk.len());
        e.write_all(&chunk[..k]).unwrap();
        left -= k;
    }
    e.finish().unwrap()
}

#[test]
fn claimed_sizes_are_not_believed() {
    let d = tmp();
    // A .vtu whose zlib block inflates to 256 MiB for a 4-point array: refused
    // before inflating, well inside a 400 MB address space.
    let big = 256 << 20;
    let z = zeros_zlib(big);
    let mut stream = Vec::new();
    for v in [1u32, big as u32, big as u32, z.len() as u32] {
        stream.extend(v.to_le_bytes());
    }
    stream.extend(&z);
    let head = "<?xml version=\"1.0\"?><VTKFile type=\"UnstructuredGrid\" header_type=\"UInt32\" compressor=\"vtkZLibDataCompressor\"><UnstructuredGrid><Piece NumberOfPoints=\"4\" NumberOfCells=\"1\"><Points><DataArray type=\"Float32\" NumberOfComponents=\"3\" format=\"appended\" offset=\"0\"/></Points></Piece></UnstructuredGrid><AppendedData encoding=\"raw\">_";
    let mut f = head.as_bytes().to_vec();
    f.extend(&stream);
    f.extend(b"</AppendedData></VTKFile>");
    let p = write(d.path(), "bomb.vtu", &f);
    assert!(f.len() < 1 << 20, "{} bytes", f.len());
    let r = run_limited(&["info", p.to_str().unwrap()], 400_000);
    bad(&r, &["bomb.vtu", "the counts need 48"]);
    // /dev/zero as a mesh or a scene: refused at once, nothing read.
    bad(
        &run_within(&["info", "/dev/zero", "--format", "vtk"], 10),
        &["/dev/zero", "not a regular file"],
    );
    bad(&run_within(&["render", "/dev/zero"], 10), &["/dev/zero"]);
    // A .npy whose header length field is 0xFFFFFFF0.
    let mut n = npy_image(2, 2);
    n[6] = 2;
    n.splice(8..10, 0xFFFF_FFF0u32.to_le_bytes());
    let a = write(d.path(), "hdr.npy", &n);
    let b = write(d.path(), "ok.npy", npy_image(2, 2));
    let r = run_limited(
        &["compare", a.to_str().unwrap(), b.to_str().unwrap()],
        400_000,
    );
    bad(&r, &["hdr.npy", "header"]);
    // A valid file still reads under the same limit.
    let r = run_limited(&["info", cube_vtk(d.path()).to_str().unwrap()], 400_000);
    assert_eq!(r.code, 0, "{}", r.stderr);
}

fn finite_npy(p: &Path) -> cellproj::image::Image {
    let img = cellproj::image::Image::read_npy(p).unwrap();
    assert!(
        img.data.iter().flatten().all(|v| v.is_finite()),
        "{}: a non-finite pixel",
        p.display()
    );
    img
}

#[test]
fn huge_density_gives_a_finite_right_image_and_absurd_opacity_is_refused() {
    let d = tmp();
    let raw = |name: &str| d.path().join(name);
    let mut images = Vec::new();
    for path in ["reference", "legacy", "modern"] {
        let out = raw(&format!("{path}.npy"));
        let r = run_within(
            &[
                "render",
                "--synthetic",
                "sphere:6",
                "--density",
                "1e10",
                "--path",
                path,
                "--size",
                "32x32",
                "--view",
                "20,30",
                "--raw",
                out.to_str().unwrap(),
            ],
            60,
        );
        assert_eq!(r.code, 0, "{path}: {}", r.stderr);
        images.push(finite_npy(&out));
    }
    // Right: the GPU paths agree with the reference as at density 1.
    for (k, img) in images[1..].iter().enumerate() {
        let m = cellproj::metrics::compare(img, &images[0], 'r', 0.05).unwrap();
        assert!(
            m.rel_rmse < 0.02,
            "{}: rel. RMSE {}",
            ["legacy", "modern"][k],
            m.rel_rmse
        );
    }
    // Opacity 1e308, inline and in a ParaView file.
    let r = run_within(
        &[
            "render",
            "--synthetic",
            "cube:2",
            "--tf",
            "0,1,1,1,1e308;1,1,1,1,1",
            "--size",
            "8x8",
        ],
        20,
    );
    bad(&r, &["transfer function", "1e30"]);
    let j = write(
        d.path(),
        "opaque.json",
        r#"[{"Name": "x", "RGBPoints": [0, 1, 1, 1, 1, 1, 1, 1], "Points": [0, 1e308, 0.5, 0, 1, 1, 0.5, 0]}]"#,
    );
    let r = run_within(
        &[
            "render",
            "--synthetic",
            "cube:2",
            "--tf",
            j.to_str().unwrap(),
            "--size",
            "8x8",
        ],
        20,
    );
    bad(&r, &["opaque.json"]);
    // A density whose emission would overflow f32: refused, naming the flag.
    let r = run_within(
        &[
            "render",
            "--synthetic",
            "cube:2",
            "--density",
            "1e30",
            "--tf",
            "unit",
            "--size",
            "8x8",
        ],
        20,
    );
    bad(&r, &["--density"]);
}

#[test]
fn bad_paths_are_the_users_input_exit_2() {
    let d = tmp();
    let dir = d.path().to_str().unwrap();
    let mesh = cube_vtk(d.path());
    let m = mesh.to_str().unwrap();
    // A directory as the mesh, solution, TF or scene.
    bad(
        &run_within(&["info", dir, "--format", "vtk"], 10),
        &["a directory"],
    );
    bad(&run_within(&["render", dir], 10), &["a directory"]);
    bad(
        &run_within(&["render", "--synthetic", "cube:2", "--tf", dir], 10),
        &["a directory"],
    );
    let (g, _) = plot3d_files(true, false, 0);
    let gp = write(d.path(), "g.xyz", g);
    bad(
        &run_within(&["info", gp.to_str().unwrap(), "--solution", dir], 10),
        &["a directory"],
    );
    // A symlink loop.
    let lp = d.path().join("loop.vtk");
    std::os::unix::fs::symlink(&lp, &lp).unwrap();
    bad(
        &run_within(&["info", lp.to_str().unwrap()], 10),
        &["loop.vtk"],
    );
    // Outputs into a directory, or onto a full device.
    bad(
        &run_within(
            &[
                "render",
                "--mesh",
                m,
                "--path",
                "reference",
                "--size",
                "8x8",
                "--out",
                dir,
            ],
            20,
        ),
        &[dir],
    );
    bad(
        &run_within(
            &[
                "render",
                "--mesh",
                m,
                "--path",
                "reference",
                "--size",
                "8x8",
                "--raw",
                "/dev/full",
            ],
            20,
        ),
        &["/dev/full"],
    );
    // A device that does not exist.
    bad(
        &run_within(
            &[
                "render",
                "--mesh",
                m,
                "--device",
                "NoSuchGPU",
                "--size",
                "8x8",
            ],
            20,
        ),
        &["NoSuchGPU"],
    );
}

#[test]
fn messages_name_the_right_file_and_place() {
    let d = tmp();
    // A NaN in a PLOT3D solution names the solution, not the grid.
    let (g, mut q) = plot3d_files(true, false, 0);
    let at = q.len() - 8;
    q[at..at + 4].copy_from_slice(&f32::NAN.to_be_bytes());
    let gp = write(d.path(), "g.xyz", g);
    let qp = write(d.path(), "nan.q", q);
    bad(
        &run_within(
            &[
                "info",
                gp.to_str().unwrap(),
                "--solution",
                qp.to_str().unwrap(),
            ],
            10,
        ),
        &["nan.q", "point"],
    );
    // A bad value in a scene file names the file and its key, not a flag.
    let mesh = cube_vtk(d.path());
    let sc = write(
        d.path(),
        "bad.toml",
        format!(
            "mesh = \"{}\"\nmodel = \"emission\"\nsize = \"0x0\"\n",
            mesh.display()
        ),
    );
    let r = run_within(&["render", sc.to_str().unwrap()], 10);
    bad(&r, &["bad.toml", "line 3", "size"]);
    // … while the same value given as a flag names the flag.
    let r = run_within(&["render", "--synthetic", "cube:2", "--size", "0x0"], 10);
    bad(&r, &["--size"]);
    // A mesh without scalars, for a model that needs one, names the mesh.
    let (pts, tets) = cube_tets();
    let mut v = ascii_vtk_tets(&pts, &tets, &lin(&pts));
    v.truncate(v.find("POINT_DATA").unwrap());
    let p = write(d.path(), "noscalar.vtk", v);
    let r = run_within(
        &[
            "render",
            "--mesh",
            p.to_str().unwrap(),
            "--path",
            "reference",
            "--size",
            "8x8",
        ],
        10,
    );
    bad(&r, &["noscalar.vtk", "no point scalars"]);
    // compare names both images when their shapes differ.
    let a = write(d.path(), "a.npy", npy_image(2, 2));
    let b = write(d.path(), "b.npy", npy_image(3, 2));
    let r = run_within(&["compare", a.to_str().unwrap(), b.to_str().unwrap()], 10);
    bad(&r, &["a.npy", "b.npy", "shape"]);
}

#[test]
fn vtu_appended_base64_with_header_and_data_encoded_apart() {
    use base64::Engine;
    let b64 = |b: &[u8]| base64::engine::general_purpose::STANDARD.encode(b);
    let (pts, tets) = cube_tets();
    let coords: Vec<u8> = pts
        .iter()
        .flatten()
        .flat_map(|&v| (v as f32).to_le_bytes())
        .collect();
    let conn: Vec<u8> = tets
        .iter()
        .flatten()
        .flat_map(|&v| (v as i32).to_le_bytes())
        .collect();
    let offs: Vec<u8> = (1..=6).flat_map(|k: i32| (4 * k).to_le_bytes()).collect();
    let types = vec![10u8; 6];
    // Each array: its header (a UInt32 byte count) and its data as two runs.
    let mut appended = String::new();
    let mut array = |ty: &str, name: &str, nc: usize, data: &[u8]| {
        let off = appended.len();
        appended += &b64(&(data.len() as u32).to_le_bytes());
        appended += &b64(data);
        format!("<DataArray type=\"{ty}\" Name=\"{name}\" NumberOfComponents=\"{nc}\" format=\"appended\" offset=\"{off}\"/>")
    };
    let p = array("Float32", "Points", 3, &coords);
    let c = array("Int32", "connectivity", 1, &conn);
    let o = array("Int32", "offsets", 1, &offs);
    let t = array("UInt8", "types", 1, &types);
    let f = format!(
        "<?xml version=\"1.0\"?><VTKFile type=\"UnstructuredGrid\" header_type=\"UInt32\"><UnstructuredGrid><Piece NumberOfPoints=\"8\" NumberOfCells=\"6\"><Points>{p}</Points><Cells>{c}{o}{t}</Cells></Piece></UnstructuredGrid><AppendedData encoding=\"base64\">_{appended}</AppendedData></VTKFile>"
    );
    let d = tmp();
    let path = write(d.path(), "apart.vtu", f);
    let m = cellproj::mesh::load(&path, &Default::default()).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!((m.points.len(), m.tets.len()), (8, 6));
    assert_eq!(m.bounds(), [0.0, 0.0, 0.0, 1.0, 1.0, 1.0]);
}

#[test]
fn sizes_the_machine_cannot_hold_are_refused_up_front() {
    // Under a 1.5 GB address space the largest synthetic scene and the reference
    // of a 6M-tet mesh do not fit: a clear error, not an abort.
    let r = run_limited(&["info", "--synthetic", "cube:160"], 1_500_000);
    bad(&r, &["cube:160", "GB of memory"]);
    let r = run_limited(
        &[
            "render",
            "--synthetic",
            "cube:100",
            "--path",
            "reference",
            "--size",
            "8x8",
        ],
        1_500_000,
    );
    bad(&r, &["GB of memory"]);
}

// ---- The second adversarial round (issue 27) ----

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// Writes scene file `name` with `text` into `dir`, renders it (killed after `secs`),
/// and checks that it was refused as bad input saying each of `says`.
fn refused_scene(dir: &Path, name: &str, text: impl AsRef<[u8]>, secs: u64, says: &[&str]) -> Run {
    let p = write(dir, name, text);
    let r = run_within(&["render", s(&p)], secs);
    bad(&r, says);
    r
}

#[test]
fn numeric_flags_take_a_leading_minus() {
    let d = tmp();
    let raw = d.path().join("neg.npy");
    let r = run_within(
        &[
            "render",
            "--synthetic",
            "sphere:4",
            "--size",
            "16x16",
            "--eye",
            "-3,2,4",
            "--target",
            "0,0,0",
            "--up",
            "0,1,0",
            "--ortho-height",
            "3",
            "--tf-range",
            "-1,7",
            "--model",
            "iso",
            "--iso",
            "-0.5:1,0.5,0.2",
            "--iso",
            "0.5",
            "--light",
            "-1,0,1",
            "--raw",
            s(&raw),
        ],
        60,
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    let r = run_within(
        &[
            "render",
            "--synthetic",
            "sphere:4",
            "--size",
            "16x16",
            "--view",
            "-30,-20",
            "--path",
            "modern",
            "--clip",
            "-1,0,0,0.5",
            "--depth-cue",
            "0.1",
        ],
        60,
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    // A negative value where none has a meaning is the value's error, not clap's.
    let r = run_within(
        &["render", "--synthetic", "sphere:4", "--density", "-1"],
        20,
    );
    bad(&r, &["--density -1", "[0, 1e30]"]);
}

#[test]
fn scene_arrays_longer_than_their_shape_are_refused_with_key_and_line() {
    let d = tmp();
    for (body, key) in [
        (
            "eye = [0, 0, 3, 4]\ntarget = [0, 0, 0]\nup = [0, 1, 0]\northo_height = 2",
            "length 3",
        ),
        ("tf_range = [0, 1, 99]", "length 2"),
        ("view = [30, 20, 1e308]", "length 2"),
        ("clip = [[1, 0, 0, 0, 5]]", "row 1"),
        (
            "model = 'iso'\nisovalues = [[0.5, 1, 1, 1], [0.6, 1, 1, 1, 1]]",
            "row 2",
        ),
        ("lights = [[0, 0, 1, 1, 1, 1, 1]]", "row 1"),
        ("tf = [[0, 1, 1, 1, 1], [1, 1, 1, 1, 1, 1]]", "point 2"),
    ] {
        refused_scene(
            d.path(),
            "long.toml",
            format!("synthetic = 'sphere:4'\nsize = '8x8'\n{body}\n"),
            20,
            &["long.toml", "line", key],
        );
    }
}

/// A 2×2 OpenEXR written by cellproj, its windows patched to claim `side`², and its
/// compression byte set to `compression` (0 none, 3 ZIP).
fn claiming_exr(d: &Path, name: &str, side: i32, compression: u8) -> std::path::PathBuf {
    let small = d.join("small.exr");
    let r = run(&[
        "render",
        "--synthetic",
        "sphere:4",
        "--size",
        "2x2",
        "--raw",
        s(&small),
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let mut b = std::fs::read(&small).unwrap();
    let find = |b: &[u8], key: &[u8]| {
        b.windows(key.len())
            .position(|w| w == key)
            .expect("attribute")
            + key.len()
            + 4
    };
    for key in [&b"dataWindow\0box2i\0"[..], b"displayWindow\0box2i\0"] {
        let at = find(&b, key);
        for (k, v) in [0i32, 0, side - 1, side - 1].iter().enumerate() {
            b[at + 4 * k..at + 4 * k + 4].copy_from_slice(&v.to_le_bytes());
        }
    }
    let at = find(&b, b"compression\0compression\0");
    b[at] = compression;
    write(d, name, b)
}

#[test]
fn image_headers_that_claim_more_than_the_file_holds_are_refused() {
    let d = tmp();
    for (name, side, compression) in [
        ("plain.exr", 16384, 0u8),
        ("zip.exr", 16384, 3),
        ("wide.exr", 20000, 3),
    ] {
        let p = claiming_exr(d.path(), name, side, compression);
        // Under 1 GB (the size alone would ask for 4 GB) and without a limit.
        bad(&run_limited(&["compare", s(&p), s(&p)], 1_000_000), &[name]);
        bad(&run_within(&["compare", s(&p), s(&p)], 20), &[name]);
    }
    // An .npy of no pixels whose other side is huge: nothing to allocate a heat map by.
    for shape in ["(0, 1000000000)", "(1000000000, 0)", "(0, 1000000000, 4)"] {
        let mut hdr = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': {shape}, }}");
        while (hdr.len() + 11) % 64 != 0 {
            hdr.push(' ');
        }
        hdr.push('\n');
        let mut b = b"\x93NUMPY\x01\x00".to_vec();
        b.extend((hdr.len() as u16).to_le_bytes());
        b.extend(hdr.as_bytes());
        let p = write(d.path(), "empty.npy", b);
        let h = d.path().join("h.png");
        bad(
            &run_within(&["compare", s(&p), s(&p), "--heatmap", s(&h)], 20),
            &["empty.npy", "at least one pixel"],
        );
    }
}

#[test]
fn image_sizes_are_checked_against_memory_and_counts_are_bounded() {
    for args in [
        &["render", "--synthetic", "sphere:4", "--size", "8192x8192"][..],
        &[
            "render",
            "--synthetic",
            "sphere:4",
            "--size",
            "8192x8192",
            "--path",
            "modern",
            "--model",
            "volume",
        ],
        &[
            "render",
            "--synthetic",
            "sphere:4",
            "--size",
            "16384x16384",
            "--framebuffer",
            "rgba8",
        ],
        &[
            "render",
            "--synthetic",
            "sphere:4",
            "--size",
            "16384x16384",
            "--path",
            "reference",
        ],
    ] {
        bad(&run_limited(args, 4_000_000), &["--size", "GB of memory"]);
    }
    for (flag, value) in [
        ("--frames", "18446744073709551615"),
        ("--frames", "100000000"),
        ("--frames", "0"),
        ("--warmup", "4294967296"),
    ] {
        let r = run_within(&["bench", "--synthetic", "sphere:4", flag, value], 20);
        assert_refused(&r, flag, value);
    }
    assert_refused(
        &run_within(&["sweep", "--frames", "0"], 20),
        "--frames",
        "sweep",
    );
    assert_refused(
        &run_within(&["view", "--frames", "0"], 20),
        "--frames",
        "view",
    );
}

#[test]
fn colour_maps_of_100000_points_are_read_and_tabled_in_linear_time() {
    let d = tmp();
    let n = 100_000;
    let mut rgb = Vec::with_capacity(4 * n);
    let mut opacity = Vec::with_capacity(4 * n);
    for i in 0..n {
        let x = i as f64 / (n - 1) as f64;
        rgb.extend([x, (i % 7) as f64 / 6.0, 0.5, 1.0 - (i % 5) as f64 / 4.0]);
        opacity.extend([x, (i % 3) as f64 / 2.0, 0.5, 0.0]);
    }
    let map = serde_json::json!([{"Name": "big", "RGBPoints": rgb, "Points": opacity}]);
    let p = write(d.path(), "big.json", map.to_string());
    // A hang is what is tested: each ran 20 s to minutes before.
    for path in ["legacy", "modern", "reference"] {
        for model in ["emission", "absorption", "mip", "volume"] {
            if path == "reference" && model == "volume" {
                continue; // exact over 100,000 pieces a segment: the reference's own cost
            }
            let r = run_within(
                &[
                    "render",
                    "--synthetic",
                    "sphere:4",
                    "--size",
                    "16x16",
                    "--tf",
                    s(&p),
                    "--path",
                    path,
                    "--model",
                    model,
                ],
                60,
            );
            assert_eq!(r.code, 0, "{path} {model}: {}", r.stderr);
            if model == "volume" {
                assert!(
                    r.stdout.contains("100000 points are sampled"),
                    "{}",
                    r.stdout
                );
            }
        }
    }
    // Inline points and a scene file's rows of that size too.
    // (One argument holds at most 128 KiB on Linux: 5,000 points.)
    let inline: Vec<String> = (0..5_000)
        .map(|i| format!("{:.6},1,1,1,{}", i as f64 / 4999.0, (i % 3) as f64 / 2.0))
        .collect();
    let inline = inline.join(";");
    let r = run_within(
        &[
            "render",
            "--synthetic",
            "sphere:4",
            "--size",
            "16x16",
            "--tf",
            &inline,
        ],
        60,
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    let rows: Vec<String> = (0..20_000)
        .map(|i| {
            format!(
                "[{}, 1, 1, 1, {}]",
                i as f64 / 19999.0,
                (i % 3) as f64 / 2.0
            )
        })
        .collect();
    let scene = write(
        d.path(),
        "big.toml",
        format!(
            "synthetic = 'sphere:4'\nsize = '16x16'\ntf = [{}]\n",
            rows.join(", ")
        ),
    );
    let r = run_within(&["render", s(&scene)], 60);
    assert_eq!(r.code, 0, "{}", r.stderr);
}

#[test]
fn colours_and_opacities_that_have_no_finite_image_are_refused() {
    let d = tmp();
    let base = [
        "render",
        "--synthetic",
        "sphere:4",
        "--size",
        "8x8",
        "--model",
        "iso",
    ];
    for path in ["legacy", "modern", "compute", "reference"] {
        let mut a = base.to_vec();
        a.extend(["--path", path, "--iso", "0.5:1e308,1,1"]);
        bad(&run_within(&a, 20), &["--iso 0.5", "1e308", "[0, 1]"]);
        let mut a = base.to_vec();
        a.extend(["--path", path, "--iso", "0.5", "--light=0,0,1:1e308,1,1"]);
        bad(&run_within(&a, 20), &["--light 0,0,1", "1e308"]);
    }
    refused_scene(
        d.path(),
        "bright.toml",
        "synthetic = 'sphere:4'\nmodel = 'iso'\nisovalues = [[0.5, 1, 1, 1]]\nlights = [[0, 0, 1, 1e308, 1, 1]]\n",
        20,
        &["bright.toml", "line 4", "lights"],
    );
    refused_scene(
        d.path(),
        "shiny.toml",
        "synthetic = 'sphere:4'\nmodel = 'iso'\nisovalues = [[0.5, 2e300, 1, 1]]\n",
        20,
        &["shiny.toml", "line 3", "isovalues"],
    );
    // A negative opacity, in every form a TF takes.
    let r = run_within(
        &[
            "render",
            "--synthetic",
            "sphere:4",
            "--tf",
            "0,1,1,1,-1;6,1,1,1,-2",
            "--density",
            "1e20",
        ],
        20,
    );
    bad(&r, &["s = 0", "opacity -1", "negative"]);
    let j = write(
        d.path(),
        "neg.json",
        r#"{"RGBPoints": [0, 1, 1, 1, 1, 1, 1, 1], "Points": [0, 0.5, 0.5, 0, 1, -0.1, 0.5, 0]}"#,
    );
    bad(
        &run_within(&["render", "--synthetic", "sphere:4", "--tf", s(&j)], 20),
        &["neg.json", "negative"],
    );
}

#[test]
fn huge_and_tiny_values_give_the_right_image() {
    let d = tmp();
    // A light of length past f64's range: the same light as (1, 1, 1).
    let render_light = |light: &str, name: &str| {
        let raw = d.path().join(name);
        let r = run_within(
            &[
                "render",
                "--synthetic",
                "sphere:4",
                "--size",
                "16x16",
                "--model",
                "iso",
                "--iso",
                "0.5",
                "--path",
                "reference",
                &format!("--light={light}"),
                "--raw",
                s(&raw),
            ],
            30,
        );
        assert_eq!(r.code, 0, "{}", r.stderr);
        std::fs::read(raw).unwrap()
    };
    assert_eq!(
        render_light("1e308,1e308,1e308", "huge.npy"),
        render_light("1,1,1", "unit.npy")
    );
    // Emission at --density 1e-8 is 1e-8 times the image at density 1 on every GPU
    // path (the table is scaled into rgba16f's range instead of underflowing to 0).
    for path in ["legacy", "modern", "compute"] {
        let img = |density: &str| {
            let raw = d.path().join(format!("{path}_{density}.npy"));
            let r = run_within(
                &[
                    "render",
                    "--synthetic",
                    "sphere:6",
                    "--size",
                    "32x32",
                    "--path",
                    path,
                    "--density",
                    density,
                    "--raw",
                    s(&raw),
                ],
                30,
            );
            assert_eq!(r.code, 0, "{}", r.stderr);
            finite_npy(&raw)
        };
        let (tiny, unit) = (img("1e-8"), img("1"));
        let peak = unit.data.iter().map(|p| p[0]).fold(0.0f32, f32::max) as f64;
        assert!(peak > 0.0);
        let worst = tiny
            .data
            .iter()
            .zip(&unit.data)
            .map(|(a, b)| (a[0] as f64 - 1e-8 * b[0] as f64).abs() / (1e-8 * peak))
            .fold(0.0, f64::max);
        assert!(worst < 2e-3, "{path}: worst error {worst} of the peak");
    }
}

#[test]
fn silently_wrong_inputs_now_say_so() {
    let d = tmp();
    let j = write(
        d.path(),
        "unsorted.json",
        r#"{"RGBPoints": [0, 1, 0, 0, 1, 0, 1, 0, 0.5, 0, 0, 1]}"#,
    );
    bad(
        &run_within(&["render", "--synthetic", "sphere:4", "--tf", s(&j)], 20),
        &["unsorted.json", "'RGBPoints' point 3", "x = 0.5"],
    );
    for flag in ["--plot", "--plot-footprint"] {
        let r = run_within(
            &[
                "bench",
                "--synthetic",
                "sphere:4",
                "--sizes",
                "16x16",
                "--frames",
                "1",
                "--warmup",
                "0",
                "--paths",
                "modern",
                "--no-ceiling",
                flag,
                "/dev/full",
            ],
            60,
        );
        assert_refused(&r, "/dev/full", flag);
    }
}

#[test]
fn messages_point_at_what_the_user_gave() {
    let d = tmp();
    // The image size, not the mesh, is what the compute path's binding limit is about.
    let r = run_within(
        &[
            "render",
            "--synthetic",
            "sphere:4",
            "--path",
            "compute",
            "--size",
            "4096x4096",
        ],
        30,
    );
    bad(&r, &["--size"]);
    assert!(!r.stderr.contains("vertex-format"), "{}", r.stderr);
    bad(
        &run_within(&["bench", "--sizes", "0x1"], 20),
        &["--sizes '0x1'"],
    );
    // Values from a scene file: the file, its key and line, not a flag never typed.
    let lights = vec!["[0, 0, 1, 1, 1, 1]"; 20].join(", ");
    let r = refused_scene(d.path(), "lights.toml", format!("synthetic = 'sphere:4'\nsize = '8x8'\nmodel = 'iso'\nisovalues = [[0.5, 1, 1, 1]]\nlights = [{lights}]\n"), 30, &["lights.toml", "line 5", "lights"]);
    assert!(!r.stderr.contains("--light"), "{}", r.stderr);
    refused_scene(d.path(), "sort.toml", "synthetic = 'sphere:4'\nsize = '8x8'\nmodel = 'volume'\nsort = 'mpvo'\nsort_device = 'gpu'\n", 30, &["sort.toml", "line 5", "sort_device"]);
    refused_scene(
        d.path(),
        "iso.toml",
        "synthetic = 'sphere:4'\nmodel = 'iso'\nisovalues = []\n",
        20,
        &["iso.toml", "line 3", "isovalues"],
    );
    // A map whose opacity reaches 1e30 is the map's doing, not the default density's.
    let j = write(
        d.path(),
        "opaque30.json",
        r#"{"RGBPoints": [0, 1, 1, 1, 1, 1, 1, 1], "Points": [0, 1e30, 0.5, 0, 1, 1e30, 0.5, 0]}"#,
    );
    let r = run_within(
        &[
            "render",
            "--synthetic",
            "sphere:4",
            "--size",
            "8x8",
            "--tf",
            s(&j),
        ],
        20,
    );
    bad(
        &r,
        &[
            "transfer function's opacity:",
            "lower the transfer function's opacity",
        ],
    );
    // Large numbers are printed short.
    for args in [
        &["render", "--synthetic", "sphere:4", "--density", "1e308"][..],
        &["render", "--synthetic", "sphere:4", "--big-value", "1e308"],
        &[
            "render",
            "--synthetic",
            "sphere:4",
            "--tf-range",
            "1e308,1.5e308",
        ],
    ] {
        let r = run_within(args, 20);
        bad(&r, &["e308"]);
        assert!(!r.stderr.contains("0000000000"), "{}", r.stderr);
    }
}
