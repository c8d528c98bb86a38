//! Numerical stability at the extremes: huge offsets, tiny cells, constant
//! fields, grazing rays and slivers, on every path (validation layer on).

mod common;
use cellproj::scene::{SceneSettings, TfSetting};
use common::*;
use glam::DVec3;

/// Writes `cube:n`'s mesh mapped by `p ↦ p·scale + offset` as a VTK file.
fn transformed_cube(
    dir: &std::path::Path,
    n: usize,
    scale: f64,
    offset: DVec3,
) -> std::path::PathBuf {
    let m = cellproj::synth::build(&format!("cube:{n}")).unwrap();
    let pts: Vec<[f64; 3]> = m
        .points
        .iter()
        .map(|p| (*p * scale + offset).to_array())
        .collect();
    let lin: Vec<f64> = m.scalar("lin").unwrap().values.clone();
    write(dir, "cube.vtk", ascii_vtk_tets(&pts, &m.tets, &lin))
}

fn settings(mesh: &std::path::Path, path: &str, size: usize) -> SceneSettings {
    SceneSettings {
        mesh: Some(mesh.to_path_buf()),
        path: Some(path.into()),
        model: Some("thickness".into()),
        size: Some(format!("{size}x{size}")),
        view: Some([31.0, 23.0]),
        ..Default::default()
    }
}

/// Thickness truth: the chord of the box `[lo, hi]` seen by the render's camera.
fn truth(out: &cellproj::render::RenderOutput, size: usize, lo: DVec3, hi: DVec3) -> Vec<f64> {
    box_thickness(&out.report.camera.unwrap(), size, size, lo, hi)
}

fn check_all_paths(mesh: &std::path::Path, lo: DVec3, hi: DVec3, what: &str) {
    let size = 64;
    for (path, median_bound, max_bound) in [
        ("reference", 1e-6, 1e-5),
        ("modern", 1e-5, 1e-3),
        ("legacy", 5e-3, f64::INFINITY),
    ] {
        let mut s = settings(mesh, path, size);
        if path == "legacy" {
            s.min_format = Some("r32f".into());
            s.min_texture = Some(256);
            s.edge_fix = Some("full".into());
        }
        let out = render(s);
        let t = truth(&out, size, lo, hi);
        let (median, max) = rel_errors(&out.image, &t, 0.01);
        eprintln!("{what} {path}: median {median:.2e} max {max:.2e}");
        assert!(
            median < median_bound && max < max_bound,
            "{what} {path}: median {median}, max {max}"
        );
    }
}

#[test]
fn huge_offsets() {
    let d = tmp();
    let off = DVec3::new(1e6, -2e6, 3e6);
    let mesh = transformed_cube(d.path(), 3, 1.0, off);
    check_all_paths(&mesh, off, off + DVec3::ONE, "offset 1e6");
}

#[test]
fn tiny_cells() {
    let d = tmp();
    let mesh = transformed_cube(d.path(), 3, 1e-6, DVec3::ZERO);
    check_all_paths(&mesh, DVec3::ZERO, DVec3::splat(1e-6), "scale 1e-6");
}

/// A constant field: Δs = 0 everywhere, so every segment's scalar interval is a
/// point. Emission = k·a·rgb·L with the TF's constant colour.
#[test]
fn constant_field() {
    let size = 64;
    for path in ["reference", "modern", "legacy"] {
        let mut s = synth("cube:3", path, "emission", size, [31.0, 23.0]);
        s.scalar = Some("one".into());
        s.tf = Some(TfSetting::Spec("0,1,0.5,0.25,0.8;2,1,0.5,0.25,0.8".into()));
        s.density = Some(2.0);
        if path == "legacy" {
            s.min_format = Some("r32f".into());
            s.min_texture = Some(256);
            s.edge_fix = Some("full".into());
        }
        let out = render(s);
        let t: Vec<f64> = truth(&out, size, DVec3::ZERO, DVec3::ONE)
            .iter()
            .map(|l| 2.0 * 0.8 * 0.5 * l)
            .collect();
        let g = cellproj::image::Image {
            width: size,
            height: size,
            data: out
                .image
                .data
                .iter()
                .map(|p| [p[1], 0.0, 0.0, 0.0])
                .collect(),
        };
        let (median, _) = rel_errors(&g, &t, 0.01);
        eprintln!("constant field {path}: median {median:.2e}");
        assert!(median < 5e-3, "{path}: {median}");
        assert!(
            out.image
                .data
                .iter()
                .all(|p| p.iter().all(|v| v.is_finite())),
            "{path}: no NaN from Δs = 0"
        );
    }
}

/// Rays almost parallel to the cube's faces: the chord changes fast across the
/// image, and planes are hit at grazing angles.
#[test]
fn grazing_rays() {
    let size = 64;
    for path in ["reference", "modern"] {
        let out = render(synth("cube:4", path, "thickness", size, [0.01, 0.01]));
        let t = truth(&out, size, DVec3::ZERO, DVec3::ONE);
        let (median, max) = rel_errors(&out.image, &t, 0.01);
        let wrong = wrong_pixels(&out.image, &t, 0.05, |_| true);
        eprintln!("grazing {path}: median {median:.2e} max {max:.2e} wrong {wrong}");
        assert!(
            median < 1e-5 && wrong == 0,
            "{path}: median {median}, wrong {wrong}"
        );
    }
}

/// Slivers: a flat tet (height 1e-4 of its width) alone, and a cube whose cells
/// are squashed 1000:1; GPU paths against the reference.
#[test]
fn slivers() {
    let d = tmp();
    let pts = vec![
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.4, 0.3, 1e-4],
    ];
    let s = write(
        d.path(),
        "sliver.vtk",
        ascii_vtk_tets(&pts, &[[0, 1, 2, 3]], &[0.0, 1.0, 2.0, 3.0]),
    );
    let m = cellproj::mesh::load(&s, &Default::default()).unwrap();
    assert_eq!(m.report.degenerate, 0, "thin, but not degenerate");
    let m = cellproj::synth::build("cube:4").unwrap();
    let squashed: Vec<[f64; 3]> = m.points.iter().map(|p| [p.x, p.y, p.z * 1e-3]).collect();
    let c = write(
        d.path(),
        "flat.vtk",
        ascii_vtk_tets(&squashed, &m.tets, &m.scalar("lin").unwrap().values),
    );
    // Legacy bound per mesh: the minimum texture is indexed by l/q (q = the max
    // edge), so cells squashed 1000:1 use only ~1/1000 of its range along their
    // short axis (the paper's remark, ALGORITHM.md §3.2): its texel spacing, not
    // f32, limits the flat cube to a few percent.
    for (mesh, legacy_bound) in [(s, 0.02), (c, 0.15)] {
        let exact = render(settings(&mesh, "reference", 64));
        let modern = render(settings(&mesh, "modern", 64));
        let mm = cellproj::metrics::compare(&modern.image, &exact.image, 'r', 0.05).unwrap();
        let mut ls = settings(&mesh, "legacy", 64);
        ls.min_format = Some("r32f".into());
        ls.edge_fix = Some("full".into());
        let legacy = render(ls);
        let lm = cellproj::metrics::compare(&legacy.image, &exact.image, 'r', 0.05).unwrap();
        eprintln!(
            "{}: modern rel_rmse {:.2e}, legacy rel_rmse {:.2e}",
            mesh.display(),
            mm.rel_rmse,
            lm.rel_rmse
        );
        // The pixel ray's position is f32 (~1e-7 of the eye distance); across a
        // sliver's edge the chord changes steeply with that position, so a few
        // edge pixels carry f32-sized position errors amplified by the slope.
        assert!(mm.rel_rmse < 1e-3, "modern {}", mm.rel_rmse);
        assert!(lm.rel_rmse < legacy_bound, "legacy {}", lm.rel_rmse);
        assert!(modern
            .image
            .data
            .iter()
            .chain(&legacy.image.data)
            .all(|p| p.iter().all(|v| v.is_finite())));
    }
}
