//! Sorted emission–absorption (`volume`, paper §5) on both GPU paths and depth
//! cueing on every path: closed forms (a constant-colour box, `C = c(1 − T)`;
//! a depth-cued slab), the reference, a non-convex mesh where the unsorted
//! image is wrong and the sorted one right, two components one behind the
//! other, the camera inside, and the bad input of the flags.

mod common;
use cellproj::image::Image;
use cellproj::scene::SceneSettings;
use common::rel_rmse_rgb as rel_rmse;
use common::*;

fn volume(name: &str, path: &str, view: [f64; 2], sort: Option<&str>) -> SceneSettings {
    SceneSettings {
        density: Some(12.0),
        sort: sort.map(String::from),
        ..synth(name, path, "volume", 64, view)
    }
}

#[test]
fn a_constant_colour_box_is_c_times_one_minus_t() {
    // TF constant (c, a): C = c·(1 − exp(−k·a·l)), A = 1 − exp(−k·a·l), in any order.
    let (c, a, k) = ([0.9, 0.5, 0.2], 0.8, 2.5);
    let tf = format!("0,{0},{1},{2},{a};10,{0},{1},{2},{a}", c[0], c[1], c[2]);
    for path in ["legacy", "modern"] {
        for sort in ["mpvo", "none"] {
            let out = render(SceneSettings {
                tf: Some(cellproj::scene::TfSetting::Spec(tf.clone())),
                tf_range: None,
                density: Some(k),
                sort: Some(sort.into()),
                ..synth("cube:4", path, "volume", 64, [30.0, 20.0])
            });
            let cam = out.report.camera.unwrap();
            let chord = cube_thickness(&cam, 64, 64);
            let mut worst: f64 = 0.0;
            for (px, l) in out.image.data.iter().zip(&chord) {
                let alpha = 1.0 - (-k * a * l).exp();
                for ch in 0..3 {
                    worst = worst.max((px[ch] as f64 - c[ch] * alpha).abs());
                }
                worst = worst.max((px[3] as f64 - alpha).abs());
            }
            // The legacy path's l comes from the 8-bit minimum texture.
            let bound = if path == "modern" { 2e-3 } else { 2e-2 };
            assert!(worst < bound, "{path} {sort}: max error {worst}");
        }
    }
}

#[test]
fn sorted_volume_matches_the_reference_on_a_convex_mesh() {
    for view in [[30.0, 20.0], [200.0, -30.0]] {
        let reference = render(volume("sphere:10", "reference", view, None));
        for path in ["modern", "legacy"] {
            let mpvo = render(volume("sphere:10", path, view, Some("mpvo")));
            let e = rel_rmse(&mpvo.image, &reference.image);
            let bound = if path == "modern" { 1e-3 } else { 5e-3 };
            assert!(e < bound, "{path} {view:?} mpvo: rel RMSE {e}");
            assert!(
                mpvo.report.notes.iter().any(|n| n.contains("sort mpvo")),
                "{:?}",
                mpvo.report.notes
            );
            assert!(
                mpvo.report.cpu_ms.as_ref().unwrap().contains_key("sort"),
                "the sort is timed as its own pass"
            );
        }
    }
    // The default is MPVO, and a convex mesh says it is exact.
    let out = render(volume("cube:6", "modern", [30.0, 20.0], None));
    assert!(
        out.report
            .notes
            .iter()
            .any(|n| n.contains("sort mpvo (the default") && n.contains("convex")),
        "{:?}",
        out.report.notes
    );
}

/// The mesh file `mesh` as volume on `path` from `view`, 96×72, density 3.
fn mesh_volume(
    mesh: &std::path::Path,
    path: &str,
    view: [f64; 2],
    sort: Option<&str>,
) -> SceneSettings {
    SceneSettings {
        mesh: Some(mesh.to_path_buf()),
        path: Some(path.into()),
        model: Some("volume".into()),
        size: Some("96x72".into()),
        view: Some(view),
        density: Some(3.0),
        sort: sort.map(String::from),
        ..Default::default()
    }
}

/// Asserts, for each GPU path and view, that MPVO matches the reference and
/// that the unsorted image is visibly wrong from at least one view; returns the
/// default-sort report's notes (modern path, first view).
fn sorted_right_unsorted_wrong(mesh: &std::path::Path, views: &[[f64; 2]]) -> Vec<String> {
    for path in ["modern", "legacy"] {
        let mut worst_none: f64 = 0.0;
        for &view in views {
            let reference = render(mesh_volume(mesh, "reference", view, None)).image;
            let err = |sort| {
                rel_rmse(
                    &render(mesh_volume(mesh, path, view, Some(sort))).image,
                    &reference,
                )
            };
            let (mpvo, none) = (err("mpvo"), err("none"));
            eprintln!("{path} {view:?}: mpvo {mpvo:.2e}, none {none:.2e}");
            let bound = if path == "modern" { 2e-3 } else { 1e-2 };
            assert!(mpvo < bound, "{path} {view:?}: mpvo rel RMSE {mpvo}");
            worst_none = worst_none.max(none);
        }
        assert!(
            worst_none > 0.05,
            "{path}: unsorted should be visibly wrong somewhere ({worst_none})"
        );
    }
    render(mesh_volume(mesh, "modern", views[0], None))
        .report
        .notes
}

#[test]
fn a_non_convex_mesh_is_sorted_right_and_unsorted_wrong() {
    let d = tmp();
    let mesh = write(
        d.path(),
        "u.vtk",
        blocks_vtk(&U_CELLS, |p| p[1] + 0.25 * p[0] + 0.5 * p[2]),
    );
    let notes = sorted_right_unsorted_wrong(&mesh, &[[90.0, 15.0], [270.0, -15.0]]);
    // The report names the mesh non-convex.
    assert!(
        notes
            .iter()
            .any(|n| n.contains("not convex") && n.contains("concave")),
        "{notes:?}"
    );
}

#[test]
fn cells_across_the_heat_sinks_gaps_are_ordered_far_to_near() {
    // From these views a ray crosses several fins: the face order leaves the
    // fins unordered, and only the depth slabs of the ready queue put the far
    // fins first (one slab, a plain stack, leaves thousands of wrong pixels).
    for view in [[30.0, 20.0], [135.0, 0.0]] {
        let reference = render(volume("heatsink:16", "reference", view, None));
        let mpvo = render(volume("heatsink:16", "modern", view, Some("mpvo")));
        let e = rel_rmse(&mpvo.image, &reference.image);
        eprintln!("heatsink:16 {view:?}: mpvo {e:.2e}");
        assert!(e < 2e-3, "{view:?}: mpvo rel RMSE {e}");
    }
}

#[test]
fn two_components_one_behind_the_other() {
    let d = tmp();
    // Two cubes on the z axis with a gap of one between them.
    let mesh = write(
        d.path(),
        "two.vtk",
        blocks_vtk(&[[0, 0, 0], [0, 0, 2]], |p| p[2] + 0.3 * p[0]),
    );
    let notes = sorted_right_unsorted_wrong(&mesh, &[[10.0, 10.0], [190.0, -10.0]]);
    assert!(
        notes.iter().any(|n| n.contains("2 separate components")),
        "{notes:?}"
    );
}

#[test]
fn the_modern_path_composites_from_inside() {
    let inside = |path: &str| SceneSettings {
        eye: Some([0.5, 0.45, 0.55]),
        target: Some([0.0, 0.2, 0.0]),
        up: Some([0.0, 1.0, 0.0]),
        fov: Some(80.0),
        view: None,
        ..volume("cube:6", path, [0.0, 0.0], None)
    };
    let reference = render(inside("reference"));
    let out = render(inside("modern"));
    let e = rel_rmse(&out.image, &reference.image);
    assert!(e < 2e-3, "rel RMSE {e}");
    assert!(
        out.report
            .notes
            .iter()
            .any(|n| n.contains("cut by the near plane")),
        "{:?}",
        out.report.notes
    );
}

#[test]
fn depth_cue_of_thickness_is_the_integral_of_the_weight() {
    // Orthographic: z is the ray parameter from the image plane; along a ray
    // with chord [t0, t1] the cued thickness is (e^{−C t0} − e^{−C t1})/C.
    let c = 0.9;
    let view = [30.0, 20.0];
    let reference = render(SceneSettings {
        depth_cue: Some(c),
        ..synth("cube:4", "reference", "thickness", 48, view)
    });
    let cam = reference.report.camera.unwrap();
    let v = cam.view(48, 48).unwrap();
    let truth: Vec<f64> = (0..48 * 48)
        .map(|k| {
            let (o, d) = v.ray(k % 48, k / 48);
            box_chord(o, d, glam::DVec3::ZERO, glam::DVec3::ONE)
                .map(|(a, b)| ((-c * a).exp() - (-c * b).exp()) / c)
                .unwrap_or(0.0)
        })
        .collect();
    let (_, max) = rel_errors(&reference.image, &truth, 0.05);
    assert!(max < 1e-6, "reference: {max}");
    let modern = render(SceneSettings {
        depth_cue: Some(c),
        ..synth("cube:4", "modern", "thickness", 48, view)
    });
    let (_, max) = rel_errors(&modern.image, &truth, 0.05);
    assert!(max < 1e-4, "modern: {max}");
    // The legacy fog weights each segment at its entry: within C·l of the truth.
    let legacy = render(SceneSettings {
        depth_cue: Some(c),
        ..synth("cube:4", "legacy", "thickness", 48, view)
    });
    let (median, _) = rel_errors(&legacy.image, &truth, 0.05);
    assert!(median < 0.2, "legacy: {median}");
    assert!(legacy.report.notes.iter().any(|n| n.contains("fog")));
}

#[test]
fn depth_cue_on_every_model_follows_the_reference() {
    // Each model with a depth cue against the exact reference; volume's cue
    // is exact in the table, the others per segment (bounds from docs/results.md).
    let iso = Some(vec![[0.6, 0.9, 0.5, 0.2]]);
    for (model, modern_bound, legacy_bound) in [
        ("volume", 5e-4, 5e-3),
        ("emission", 2e-3, 0.06),
        ("absorption", 5e-4, 0.04),
        ("mip", 0.1, 0.1),
        ("iso", 1e-4, 0.12),
    ] {
        let s = |path: &str| SceneSettings {
            depth_cue: Some(0.5),
            density: Some(3.0),
            isovalues: iso.clone(),
            ..synth("sphere:8", path, model, 48, [40.0, 25.0])
        };
        let reference = render(s("reference"));
        let plain = render(SceneSettings {
            depth_cue: None,
            ..s("reference")
        });
        let cue_effect = rel_rmse(&plain.image, &reference.image);
        assert!(
            cue_effect > 0.05,
            "{model}: the cue should change the image ({cue_effect})"
        );
        for (path, bound) in [("modern", modern_bound), ("legacy", legacy_bound)] {
            let out = render(s(path));
            let e = rel_rmse(&out.image, &reference.image);
            eprintln!(
                "{model} {path}: rel RMSE {e:.2e} (cue changes the image by {cue_effect:.2e})"
            );
            assert!(e < bound, "{model} {path}: rel RMSE {e}");
        }
    }
}

/// Relative RMSE of the RGB of `a` against `b` over the pixels either covers.
fn covered_rel_rmse(a: &Image, b: &Image) -> f64 {
    let (mut se, mut ss) = (0.0f64, 0.0f64);
    for (p, q) in a.data.iter().zip(&b.data) {
        if p[..3].iter().chain(&q[..3]).all(|v| *v == 0.0) {
            continue;
        }
        for i in 0..3 {
            se += (p[i] as f64 - q[i] as f64).powi(2);
            ss += (q[i] as f64).powi(2);
        }
    }
    (se / ss.max(1e-300)).sqrt()
}

#[test]
fn analytic_volume_meets_1e_4_on_a_steep_tf_where_the_table_cannot() {
    // A TF with an opaque band a seventy-sixth of the scalar range wide (the
    // heat sink's 0.1 in 7.6): the 3D table's texels cannot resolve it; the
    // per-piece integration can, on a convex mesh and a non-convex one (MPVO),
    // with and without the depth cue.
    for (mesh, view, cue) in [
        ("sphere:10", [30.0, 20.0], None),
        ("heatsink:8", [200.0, -30.0], None),
        ("sphere:10", [120.0, 10.0], Some(0.5)),
    ] {
        let base = volume(mesh, "reference", view, Some("mpvo"));
        let scene = cellproj::scene::Scene::resolve(base.clone()).unwrap();
        let [lo, hi] = cellproj::render::prepare(&scene).unwrap().scalar_range;
        let at = |f: f64| lo + f * (hi - lo);
        let w = (hi - lo) / 76.0;
        let tf = format!(
            "{},0.2,0.4,1,0.02;{},1,0.8,0.2,0.02;{},1,0.5,0.1,1;{},1,0.5,0.1,1;{},0.9,0.1,0.1,0.02;{},0.2,0.4,1,0.02",
            at(0.0),
            at(0.45) - 0.5 * w,
            at(0.45),
            at(0.45) + w,
            at(0.45) + 1.5 * w,
            at(1.0)
        );
        let with = |path: &str, integration: Option<&str>| SceneSettings {
            tf: Some(cellproj::scene::TfSetting::Spec(tf.clone())),
            depth_cue: cue,
            integration: integration.map(String::from),
            tolerance: Some(1e-7),
            ..volume(mesh, path, view, Some("mpvo"))
        };
        let exact = render(with("reference", None));
        let analytic = render(with("modern", Some("analytic")));
        let table = render(with("modern", None));
        let (ea, et) = (
            covered_rel_rmse(&analytic.image, &exact.image),
            covered_rel_rmse(&table.image, &exact.image),
        );
        assert!(
            ea <= 1e-4,
            "{mesh} {cue:?}: analytic rel RMSE {ea} (table {et})"
        );
        // The table's error on the same scene: the test can tell the two apart.
        assert!(
            et > 10.0 * ea.max(1e-6),
            "{mesh} {cue:?}: table {et}, analytic {ea}"
        );
        assert!(
            analytic
                .report
                .notes
                .iter()
                .any(|n| n.contains("Gauss–Legendre")),
            "{:?}",
            analytic.report.notes
        );
    }
}

#[test]
fn bad_sort_and_depth_cue_flags_exit_2() {
    for (args, says) in [
        (vec!["--sort", "bogus"], "--sort 'bogus'"),
        (vec!["--sort-device", "tpu"], "--sort-device 'tpu'"),
        (vec!["--depth-cue=-1"], "--depth-cue -1"),
        (vec!["--depth-cue", "nan"], "--depth-cue"),
        (
            vec!["--path", "legacy", "--integration", "analytic"],
            "--integration applies to the modern path",
        ),
    ] {
        let mut a = vec![
            "render",
            "--synthetic",
            "cube:2",
            "--model",
            "volume",
            "--size",
            "8x8",
        ];
        a.extend(args.iter());
        assert_refused(&run(&a), says, &format!("{args:?}"));
    }
    // A model that needs no order says the sort is ignored.
    let out = render(SceneSettings {
        sort: Some("centroid".into()),
        ..synth("cube:2", "modern", "emission", 8, [0.0, 0.0])
    });
    assert!(
        out.report
            .notes
            .iter()
            .any(|n| n.contains("--sort centroid") && n.contains("nothing is sorted")),
        "{:?}",
        out.report.notes
    );
}

#[test]
fn the_device_centroid_sort_draws_the_cpu_order() {
    // The legacy path in both record formats: where the CPU sorts, its records
    // are one vertex array (i16 padded to 40 bytes); where the device sorts,
    // two arrays. The same order and the same attributes draw the same image.
    for (path, format) in [("legacy", "f32"), ("legacy", "i16"), ("modern", "f32")] {
        let s = |device: &str| SceneSettings {
            sort_device: Some(device.into()),
            vertex_format: Some(format.into()),
            ..volume("sphere:8", path, [200.0, -30.0], Some("centroid"))
        };
        let cpu = render(s("cpu"));
        let gpu = render(s("gpu"));
        assert!(
            gpu.report.gpu_ms.as_ref().unwrap().contains_key("sort"),
            "the device sort is timed on the GPU: {:?}",
            gpu.report.gpu_ms
        );
        assert!(cpu.report.cpu_ms.as_ref().unwrap().contains_key("sort"));
        assert_eq!(
            cpu.image.data, gpu.image.data,
            "{path} {format}: the same order, the same image"
        );
        if path == "legacy" {
            let one = |r: &cellproj::render::RenderOutput| {
                r.report
                    .notes
                    .iter()
                    .any(|n| n.contains("one vertex array"))
            };
            assert!(one(&cpu) && !one(&gpu), "{:?}", cpu.report.notes);
            let bytes = if format == "i16" { 480.0 } else { 720.0 };
            assert_eq!(cpu.report.bytes_per_tet, bytes, "{format}: one array");
            let two = if format == "i16" { 456.0 } else { 720.0 };
            assert_eq!(gpu.report.bytes_per_tet, two, "{format}: two arrays");
        } else {
            // Sorted on the CPU, every cell is read from its 128-byte record:
            // no points nor vertex indices, which the device sort's keys read.
            assert_eq!(cpu.report.bytes_per_tet, 128.0);
            assert!(
                gpu.report.bytes_per_tet > 128.0 + 16.0,
                "{}",
                gpu.report.bytes_per_tet
            );
        }
    }
    // MPVO is a topological sort: it does not run on the device.
    let r = run(&[
        "render",
        "--synthetic",
        "cube:2",
        "--model",
        "volume",
        "--size",
        "8x8",
        "--sort",
        "mpvo",
        "--sort-device",
        "gpu",
    ]);
    assert_refused(&r, "only the centroid sort", "mpvo on the device");
}

#[test]
fn an_order_sorted_ahead_is_the_order_of_its_own_frame() {
    // The bench's frames in flight: the CPU sorts frame k + 1 while frame k
    // draws. The frame that takes that order draws the image a fresh renderer
    // draws for its camera, byte for byte; a frame whose camera is not the
    // planned one sorts in its own time.
    use cellproj::camera::Camera;
    use cellproj::render::{self, Session};
    std::env::set_var("CELLPROJ_VALIDATION", "1");
    for path in ["legacy", "modern"] {
        let scene =
            cellproj::scene::Scene::resolve(volume("heatsink:8", path, [30.0, 20.0], Some("mpvo")))
                .unwrap();
        let prep = render::prepare(&scene).unwrap();
        let session = Session::new(None);
        let cam = |az| Camera::framing(prep.mesh.bounds(), Some((az, 20.0)));
        let (a, b, c) = (cam(30.0), cam(100.0), cam(250.0));
        let fresh = |camera: &Camera| {
            let mut r = render::build(&session, &scene, &prep).unwrap();
            r.draw(camera).unwrap();
            r.read().unwrap().0
        };
        let ahead_passes = |r: &dyn render::RenderPath| {
            r.frame_passes()
                .iter()
                .filter(|p| p.ahead)
                .map(|p| p.name)
                .collect::<Vec<_>>()
        };
        let mut r = render::build(&session, &scene, &prep).unwrap();
        r.plan_next(Some(&b));
        r.draw(&a).unwrap();
        assert!(
            ahead_passes(r.as_ref()).is_empty(),
            "{path}: a sorts in its frame"
        );
        r.draw(&b).unwrap();
        assert_eq!(ahead_passes(r.as_ref()), ["sort_ahead"], "{path}");
        let passes = r.frame_passes();
        let wait = passes.iter().find(|p| p.name == "sort" && !p.ahead);
        assert!(wait.is_some_and(|p| p.ms >= 0.0), "{path}: {passes:?}");
        assert_eq!(r.read().unwrap().0.data, fresh(&b).data, "{path}: b");
        // Planned for b, drawn for c: c's own sort.
        r.plan_next(Some(&b));
        r.draw(&a).unwrap();
        r.draw(&c).unwrap();
        assert!(
            ahead_passes(r.as_ref()).is_empty(),
            "{path}: c sorts in its frame"
        );
        let image_c = r.read().unwrap().0;
        assert_eq!(image_c.data, fresh(&c).data, "{path}: c");
        // The views differ: the comparison above can fail.
        assert_ne!(image_c.data, fresh(&b).data, "{path}");
        session.check_validation().unwrap();
    }
}
