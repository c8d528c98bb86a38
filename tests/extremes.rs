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

/// One case of the extremes suite (`cellproj stability`, docs/stability.md) on
/// every GPU path and model it names: each passes its model's bar, or passes
/// with the fix the case names, or is refused as the model's spec says.
fn holds(name: &str) {
    let case = cellproj::stability::cases::all()
        .into_iter()
        .find(|c| c.name == name)
        .unwrap_or_else(|| panic!("no case {name}"));
    let session = cellproj::render::Session::new(None);
    let cells = cellproj::stability::run_case(&session, &case, cellproj::stability::SIZE)
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    assert!(!cells.is_empty());
    for c in &cells {
        eprintln!(
            "{name} {} {}: {:?} (bar {:e}) fix {:?} → {:?}",
            c.model, c.path, c.error, c.bar, c.fix, c.fixed_error
        );
        // A refusal is the model's own, or the path's of the scene, saying
        // what to use instead (a device's failure ends run_case with an error).
        if let (None, Some(why)) = (c.error, &c.refused) {
            let model: cellproj::optics::Model = c.model.parse().unwrap();
            assert!(
                model.refusal(&c.path) == Some(why.as_str()) || why.contains("use --path"),
                "{name} {} on {}: refused: {why}",
                c.model,
                c.path
            );
        }
        assert!(c.holds(), "{name} {} on {}: {c:?}", c.model, c.path);
    }
}

macro_rules! extremes {
    ($($test:ident => $case:literal),+ $(,)?) => {
        $(#[test] fn $test() { holds($case); })+
        /// Every case of the suite has its test here.
        const TESTED: &[&str] = &[$($case),+];
    };
}

extremes! {
    offset_1e6 => "offset-1e6",
    offset_1e6_perspective => "offset-1e6-perspective",
    tiny_cells_every_model => "tiny-cells",
    grazing_every_model => "grazing",
    sliver_every_model => "sliver",
    squashed_1000 => "squashed-1000",
    near_plane => "near-plane",
    constant_field_every_model => "constant-field",
    depth_10k => "depth-10k",
    depth_10k_rgba16f => "depth-10k-rgba16f",
    depth_10k_rgba8 => "depth-10k-rgba8",
    opaque_cell => "opaque-cell",
    faint => "faint",
    tf_step_in_cell => "tf-step-in-cell",
    iso_at_vertex => "iso-at-vertex",
    iso_at_face => "iso-at-face",
    scalars_1e30 => "scalars-1e30",
    range_1e_30 => "range-1e-30",
}

#[test]
fn the_suite_covers_every_model_and_path_with_a_test_a_case() {
    let cases = cellproj::stability::cases::all();
    assert!(cases.len() >= 12, "{} cases", cases.len());
    let names: Vec<&str> = cases.iter().map(|c| c.name).collect();
    assert_eq!(names, TESTED, "every case has its test, in order");
    for m in cellproj::optics::MODELS.iter() {
        let n = cases.iter().filter(|c| c.models.contains(&m.name)).count();
        assert!(n >= 8, "{}: in {n} cases", m.name);
    }
}

/// The depth case is what it says: a ray down the column crosses more than 10⁴
/// cells (the reference's own segments).
#[test]
fn the_depth_column_puts_ten_thousand_cells_on_a_ray() {
    let d = tmp();
    let case = cellproj::stability::cases::all()
        .into_iter()
        .find(|c| c.name == "depth-10k")
        .unwrap();
    let s = (case.scene)(d.path()).unwrap();
    let scene = cellproj::scene::Scene::resolve(SceneSettings {
        path: Some("reference".into()),
        ..s
    })
    .unwrap();
    let prep = cellproj::render::prepare(&scene).unwrap();
    let r = cellproj::reference::Reference::new(&prep.mesh, prep.scalar.as_deref());
    let view = prep.camera.view(64, 64).unwrap();
    let (o, dir) = view.ray(32, 32);
    let mut segs = Vec::new();
    r.segments(o, dir, &[], &mut segs);
    assert!(
        segs.len() > 10_000,
        "{} cells on the central ray",
        segs.len()
    );
}
