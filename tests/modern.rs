//! The modern path (exit points per fragment) on lavapipe, validation layer on.

mod common;
use cellproj::scene::{SceneSettings, TfSetting};
use common::*;
use glam::DVec3;

/// The thickness of synthetic `cube` at `size`² seen from `eye` towards
/// `target` (`up`), perspective with `fov` or orthographic with `height`.
fn cube_seen(
    cube: &str,
    size: usize,
    [eye, target, up]: [[f64; 3]; 3],
    fov: Option<f64>,
    height: Option<f64>,
) -> SceneSettings {
    SceneSettings {
        view: None,
        eye: Some(eye),
        target: Some(target),
        up: Some(up),
        fov,
        ortho_height: height,
        ..synth(cube, "modern", "thickness", size, [0.0, 0.0])
    }
}

/// Whether a render of `s` has a note containing `needle`.
fn assert_note(s: &SceneSettings, needle: &str) {
    let out = render(s.clone());
    assert!(
        out.report.notes.iter().any(|n| n.contains(needle)),
        "{needle}: {:?}",
        out.report.notes
    );
}

/// The thickness image against the box's chord lengths, with the segment's
/// terms interpolated (the default) and gathered from memory.
fn check_thickness(s: SceneSettings, size: usize, lo: DVec3, hi: DVec3, what: &str) {
    for segment in ["interpolated", "gathered"] {
        let out = render(SceneSettings {
            segment: Some(segment.into()),
            ..s.clone()
        });
        assert!(
            out.report.notes[0].contains(&format!("segment terms {segment}")),
            "{:?}",
            out.report.notes
        );
        let truth = box_thickness(&out.report.camera.unwrap(), size, size, lo, hi);
        let (median, max) = rel_errors(&out.image, &truth, 0.01);
        let wrong = wrong_pixels(&out.image, &truth, 0.05, |_| true);
        eprintln!("{what}, {segment}: median {median:.2e}, max {max:.2e}, wrong {wrong}");
        assert!(max <= 1e-4, "{what}, {segment}: max relative error {max}");
        assert_eq!(wrong, 0, "{what}, {segment}: no seams on any edge");
    }
}

#[test]
fn cube_thickness_orthographic_and_perspective() {
    let size = 128;
    check_thickness(
        synth("cube:4", "modern", "thickness", size, [31.0, 23.0]),
        size,
        DVec3::ZERO,
        DVec3::ONE,
        "ortho",
    );
    let s = cube_seen(
        "cube:4",
        size,
        [[2.1, 1.7, 2.6], [0.5, 0.45, 0.55], [0.0, 1.0, 0.0]],
        Some(40.0),
        None,
    );
    check_thickness(s, size, DVec3::ZERO, DVec3::ONE, "perspective");
}

#[test]
fn eye_inside_the_cube_gives_the_distance_to_the_exit() {
    let size = 96;
    let s = cube_seen(
        "cube:6",
        size,
        [[0.43, 0.52, 0.61], [0.9, 0.1, 0.2], [0.0, 0.0, 1.0]],
        Some(90.0),
        None,
    );
    // The split of the cells between the passes is CPU work of the frame: timed,
    // and counted in its tets/s.
    let r = render(s.clone()).report;
    assert!(
        r.notes.iter().any(|n| n.contains("near plane")),
        "{:?}",
        r.notes
    );
    let cpu = r.cpu_ms.clone().unwrap_or_default();
    let split = *cpu.get("near_split").unwrap_or_else(|| panic!("{cpu:?}"));
    let draw = r.gpu_ms.as_ref().map_or(0.0, |g| g["draw"]);
    assert!(split > 0.0 && draw > 0.0, "{cpu:?}");
    let frame_s = (draw + split) / 1e3;
    assert!((r.tets_per_s - r.tets as f64 / frame_s).abs() < 1e-6 * r.tets_per_s);
    check_thickness(s, size, DVec3::ZERO, DVec3::ONE, "perspective, eye inside");
    // Orthographic with the eye plane inside: rays start on the eye plane.
    let s = cube_seen(
        "cube:6",
        size,
        [[0.43, 0.52, 0.61], [0.9, 0.1, 0.2], [0.0, 0.0, 1.0]],
        None,
        Some(0.8),
    );
    check_thickness(
        s,
        size,
        DVec3::ZERO,
        DVec3::ONE,
        "orthographic, eye plane inside",
    );
}

#[test]
fn cells_across_the_image_border_keep_their_exact_chord() {
    // Zoomed in (orthographic) and close up (perspective): many cells reach
    // outside the image, where the main pass's interpolated terms are not used
    // (the near pass gathers them); the chord stays exact on both variants.
    // Interpolated across the border, the zoomed view measured a max relative
    // error of 1.4e-3 on lavapipe (its clipped triangles' interpolation).
    let size = 96;
    let s = cube_seen(
        "cube:6",
        size,
        [[2.3, 1.9, 2.7], [0.55, 0.4, 0.5], [0.0, 1.0, 0.0]],
        None,
        Some(0.45),
    );
    assert_note(&s, "outside the image");
    check_thickness(s, size, DVec3::ZERO, DVec3::ONE, "zoomed in");
    let s = cube_seen(
        "cube:6",
        size,
        [[1.25, 1.1, 1.3], [0.5, 0.45, 0.55], [0.0, 1.0, 0.0]],
        Some(70.0),
        None,
    );
    check_thickness(s, size, DVec3::ZERO, DVec3::ONE, "close up");
}

#[test]
fn clip_planes_cut_the_cube_exactly() {
    let size = 128;
    let mut s = synth("cube:5", "modern", "thickness", size, [31.0, 23.0]);
    // Keep x ≥ 0.3 and z ≤ 0.8: the box [0.3, 1] × [0, 1] × [0, 0.8].
    s.clip = Some(vec![[1.0, 0.0, 0.0, -0.3], [0.0, 0.0, -2.0, 1.6]]);
    check_thickness(
        s,
        size,
        DVec3::new(0.3, 0.0, 0.0),
        DVec3::new(1.0, 1.0, 0.8),
        "clipped",
    );
}

fn compare_with_reference(
    scene: &str,
    scalar: &str,
    model: &str,
    f: impl Fn(&mut SceneSettings),
) -> cellproj::metrics::Metrics {
    let mut s = synth(scene, "modern", model, 96, [25.0, 15.0]);
    s.scalar = Some(scalar.into());
    s.density = Some(4.0);
    f(&mut s);
    let gpu = render(s.clone());
    s.path = Some("reference".into());
    s.integration = None;
    let exact = render(s);
    let channel = if model == "absorption" { 'a' } else { 'r' };
    cellproj::metrics::compare(&gpu.image, &exact.image, channel, 0.05).unwrap()
}

/// Bounds. Table: a 256-texel rgba32f table, bilinear (trilinear for the 3D
/// absorption table with l on its third axis). The TF is piecewise linear with
/// knots at 0, ½, 1 of the range, so the tabulated means are smooth except along
/// the knot lines, where bilinear interpolation errs by at most ~h·|Δ slope|/4,
/// h = 1/255 of the range: ≤ 0.5% of the value; averaged over the image the
/// relative RMSE is well below 1%. MIP tables hold a max (piecewise linear in
/// s_f, s_b), whose interpolation error is h-sized at the kinks: same bound.
/// Analytic: f32 arithmetic only (~1e-7 per operation, ~100 segments a ray).
#[test]
fn sphere_and_orbital_agree_with_the_reference() {
    for (scene, scalar) in [("sphere:12", "shell"), ("orbital:12", "density")] {
        for model in ["emission", "absorption", "mip"] {
            let m = compare_with_reference(scene, scalar, model, |s| {
                s.table = Some(256);
                s.table_format = Some("rgba32f".into());
            });
            eprintln!(
                "{scene} {model} table: rel_rmse {:.2e} max_rel {:.2e} wrong {}",
                m.rel_rmse, m.max_rel, m.wrong_pixels
            );
            assert!(m.rel_rmse < 0.01, "{scene} {model}: {}", m.rel_rmse);
            assert_eq!(m.wrong_pixels, 0, "{scene} {model}");
            let a = compare_with_reference(scene, scalar, model, |s| {
                s.integration = Some("analytic".into())
            });
            eprintln!(
                "{scene} {model} analytic: rel_rmse {:.2e} max_abs {:.2e}",
                a.rel_rmse, a.max_abs
            );
            assert!(
                a.rel_rmse < 1e-5,
                "{scene} {model} analytic: {}",
                a.rel_rmse
            );
        }
    }
}

#[test]
fn analytic_thickness_and_emission_match_to_f32_precision() {
    let t = compare_with_reference("sphere:12", "radius", "thickness", |s| {
        s.integration = Some("analytic".into())
    });
    let e = compare_with_reference("sphere:12", "radius", "emission", |s| {
        s.integration = Some("analytic".into());
        s.tf = Some(TfSetting::Spec(
            "0,0.2,0.4,1,0;0.5,1,0.5,0.1,0.6;1,1,1,1,0.1".into(),
        ));
    });
    eprintln!(
        "analytic thickness rel_rmse {:.2e}, emission rel_rmse {:.2e}",
        t.rel_rmse, e.rel_rmse
    );
    assert!(
        t.rel_rmse < 2e-6 && e.rel_rmse < 2e-6,
        "{} {}",
        t.rel_rmse,
        e.rel_rmse
    );
}

#[test]
fn less_data_per_tet_in_one_device_local_buffer() {
    let out = render(synth("sphere:10", "modern", "emission", 32, [0.0, 0.0]));
    assert!(out.report.device_local);
    assert!(
        out.report.bytes_per_tet < 110.0 && out.report.bytes_per_tet > 96.0,
        "{}",
        out.report.bytes_per_tet
    );
    let t = render(synth("sphere:10", "modern", "thickness", 32, [0.0, 0.0]));
    assert!(
        t.report.bytes_per_tet < 90.0,
        "thickness builds no scalar arrays: {}",
        t.report.bytes_per_tet
    );
    // An iso scene without isovalues is refused when it is resolved, before any upload.
    match cellproj::scene::Scene::resolve(synth("cube:2", "modern", "iso", 32, [0.0, 0.0])) {
        Err(cellproj::Error::Usage(m)) => assert!(m.contains("iso"), "{m}"),
        Err(e) => panic!("expected a usage error, got {e}"),
        Ok(_) => panic!("iso without isovalues must fail"),
    }
    let mut s = synth("cube:2", "modern", "emission", 32, [0.0, 0.0]);
    s.integration = Some("magic".into());
    match cellproj::scene::Scene::resolve(s) {
        Err(cellproj::Error::Usage(m)) => assert!(m.contains("--integration 'magic'"), "{m}"),
        other => panic!("expected a usage error naming --integration, got {other:?}"),
    }
}

#[test]
fn an_unknown_segment_source_is_refused() {
    for (args, says) in [
        (
            vec![
                "render",
                "--synthetic",
                "cube:2",
                "--path",
                "modern",
                "--segment",
                "both",
            ],
            "--segment 'both': expected interpolated, gathered",
        ),
        (
            vec!["bench", "--synthetic", "cube:2", "--paths", "modern-both"],
            "expected legacy-f32, legacy-i16, modern, modern-gathered",
        ),
    ] {
        assert_refused(&run(&args), says, &format!("{args:?}"));
    }
}

#[test]
fn rays_in_faces_seen_edge_on_count_once_on_both_variants() {
    // The default framing of sphere:16 sees a diagonal of faces edge-on, and
    // cube:10 from straight above its vertical faces: rays in them must go to
    // one of the two tets sharing each face. With a tolerance local to each tet
    // only, the interpolated terms' rounding (anchored far from the triangle)
    // made 25 pixels of sphere:16's diagonal wrong by 5–15%, and the gathered
    // variant lost one pixel of cube:10 (both tets gave it away).
    for (scene, size, view, segment) in [
        ("sphere:16", 128, None, "interpolated"),
        ("sphere:16", 128, None, "gathered"),
        ("cube:10", 64, Some([30.0, 90.0]), "interpolated"),
        ("cube:10", 64, Some([30.0, 90.0]), "gathered"),
    ] {
        let s = |path: &str| SceneSettings {
            view,
            segment: Some(segment.into()),
            ..synth(scene, path, "emission", size, [0.0, 0.0])
        };
        let gpu = render(s("modern"));
        let exact = render(s("reference"));
        let m = cellproj::metrics::compare(&gpu.image, &exact.image, 'r', 0.05).unwrap();
        assert_eq!(m.wrong_pixels, 0, "{scene} {segment}: {m:?}");
        assert!(m.rel_rmse < 1e-4, "{scene} {segment}: {m:?}");
    }
}

#[test]
fn one_tets_footprint_hull_covers_each_pixel_once() {
    // The orthographic main pass draws a cell's footprint as the convex hull
    // of its projected vertices (two triangles): seen along a face's normal
    // one vertex projects inside the silhouette (a triangle), seen along the
    // line through two opposite edges' midpoints the silhouette is a quad.
    // Either way every pixel of the footprint is covered once: its exact chord
    // against the reference, no pixel missing or counted twice.
    let pts = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
    ];
    let d = tmp();
    let mesh = write(
        d.path(),
        "one.vtk",
        ascii_vtk_tets(&pts, &[[0, 1, 2, 3]], &lin(&pts)),
    );
    let c = [0.25, 0.25, 0.25];
    // Along −(1, 1, 1): vertex 0 inside; along the midpoints of edges 01 and
    // 23, (0.5, −0.5, −0.5), tilted a little off the symmetric view.
    for (what, dir) in [("triangle", [1.0, 1.0, 1.0]), ("quad", [0.5, -0.52, -0.47])] {
        let size = 64;
        let s = SceneSettings {
            mesh: Some(mesh.clone()),
            model: Some("thickness".into()),
            size: Some(format!("{size}x{size}")),
            eye: Some([
                c[0] + 3.0 * dir[0],
                c[1] + 3.0 * dir[1],
                c[2] + 3.0 * dir[2],
            ]),
            target: Some(c),
            up: Some([0.0, 0.0, 1.0]),
            ortho_height: Some(2.4),
            ..Default::default()
        };
        let truth = render(SceneSettings {
            path: Some("reference".into()),
            ..s.clone()
        });
        let out = render(SceneSettings {
            path: Some("modern".into()),
            ..s
        });
        // Drawn by the main pass, not the near pass (cells cut by the near
        // plane or reaching outside the image).
        assert!(
            !out.report
                .notes
                .iter()
                .any(|n| n.contains("drawn by the near pass")),
            "{what}: {:?}",
            out.report.notes
        );
        let t: Vec<f64> = truth.image.data.iter().map(|p| p[0] as f64).collect();
        let covered = t.iter().filter(|&&x| x > 0.0).count();
        assert!(covered > 300, "{what}: {covered} pixels");
        let (_, max) = rel_errors(&out.image, &t, 0.01);
        let wrong = wrong_pixels(&out.image, &t, 0.01, |_| true);
        eprintln!("{what}: {covered} covered, max relative error {max:.2e}, wrong {wrong}");
        assert!(max <= 1e-4, "{what}: max relative error {max}");
        assert_eq!(wrong, 0, "{what}: every pixel once");
    }
}

#[test]
fn under_perspective_the_default_segment_keeps_the_thickness_bar() {
    // cube:16's small cells seen from afar, 256², fov 30: there the interpolated
    // terms lose accuracy (2.6e-4, 3.9e-4, 1.5e-4 max relative at these three
    // eyes), so with --segment not given the projection chooses the gathered
    // planes (5.0e-5, 6.1e-5, 2.7e-5), and the note says so; orthographic views
    // keep the interpolated terms. (The camera inside:
    // eye_inside_the_cube_gives_the_distance_to_the_exit, both sources.)
    let size = 256;
    for (fov, height) in [(Some(30.0), None), (None, Some(1.9))] {
        for eye in [[2.2, 1.6, 2.8], [3.5, 2.5, 4.5], [1.6, 1.3, 2.0]] {
            let s = cube_seen(
                "cube:16",
                size,
                [eye, [0.5, 0.5, 0.5], [0.0, 1.0, 0.0]],
                fov,
                height,
            );
            let out = render(s);
            let note = &out.report.notes[0];
            if fov.is_none() {
                assert!(note.contains("segment terms interpolated,"), "{note}");
                continue;
            }
            assert!(
                note.contains("segment terms gathered (chosen for the perspective projection"),
                "{note}"
            );
            let cam = out.report.camera.unwrap();
            let truth = box_thickness(&cam, size, size, DVec3::ZERO, DVec3::ONE);
            let (median, max) = rel_errors(&out.image, &truth, 0.01);
            eprintln!("perspective {eye:?}: median {median:.2e}, max {max:.2e}");
            assert!(
                max <= 1e-4,
                "perspective {eye:?}, default knobs: max relative error {max}"
            );
        }
    }
}

#[test]
fn the_hull_corners_computed_ahead_are_the_vertex_stage_s_byte_for_byte() {
    // The pre-pass (glsl/modern_hull.comp) and the vertex stage run the same
    // corner arithmetic (modern_corner.glsl): every model the hull draws, in
    // both segment modes, sorted volume through the order, gives the same bytes.
    for (model, extra) in [
        ("thickness", vec![]),
        ("emission", vec![]),
        ("emission", vec!["gathered"]),
        ("absorption", vec![]),
        ("mip", vec![]),
        ("volume", vec![]),
    ] {
        let image = |corners: &str| {
            let s = SceneSettings {
                hull_corners: Some(corners.into()),
                segment: extra.first().map(|x| x.to_string()),
                density: Some(2.0),
                ..synth("heatsink:4", "modern", model, 48, [30.0, 20.0])
            };
            let out = render(s);
            let vertex_note = out
                .report
                .notes
                .iter()
                .any(|n| n.contains("computed in the vertex stage"));
            assert_eq!(
                vertex_note,
                corners == "vertex",
                "{model}: {:?}",
                out.report.notes
            );
            out.image.data
        };
        let (ahead, vertex) = (image("compute"), image("vertex"));
        assert!(
            ahead.iter().any(|p| p[0] > 0.0 || p[3] > 0.0),
            "{model}: an image"
        );
        assert!(
            ahead == vertex,
            "{model} {extra:?}: the pre-pass's corners must be the vertex stage's"
        );
    }
}

#[test]
fn a_bad_hull_corners_value_is_refused_naming_the_flag() {
    assert_knob_refuses("--hull-corners", &["fast", "", "1"]);
}
