//! Isosurfaces on both GPU paths (§5.2) against the reference and closed
//! forms: a plane of a linear field, two isovalues whose order flips with the
//! view, a non-convex mesh, the camera inside, a clip plane, the legacy table's
//! gaps and their thickening, and the bad input of the flags.

mod common;
use cellproj::image::Image;
use cellproj::metrics::iso_errors;
use cellproj::scene::SceneSettings;
use common::*;
use glam::DVec3;

fn iso_scene(
    name: &str,
    path: &str,
    size: usize,
    view: [f64; 2],
    iso: &[[f64; 4]],
) -> SceneSettings {
    SceneSettings {
        scalar: Some(
            if name.starts_with("cube") {
                "lin"
            } else {
                "radius"
            }
            .into(),
        ),
        isovalues: Some(iso.to_vec()),
        ..synth(name, path, "iso", size, view)
    }
}

fn pixel(img: &Image, i: usize, j: usize) -> [f32; 4] {
    img.data[j * img.width + i]
}

#[test]
fn a_linear_field_gives_a_flat_plane_of_one_shade() {
    let iv = [3.0, 0.9, 0.6, 0.3];
    let reference = render(iso_scene("cube:6", "reference", 64, [30.0, 20.0], &[iv]));
    let cam = reference.report.camera.unwrap();
    // Closed form: the plane x + 2y + 3z = 3, its normal turned to the viewer,
    // under the default light.
    let d = cam.view(64, 64).unwrap().ray(32, 32).1;
    let scene =
        cellproj::scene::Scene::resolve(iso_scene("cube:6", "modern", 64, [30.0, 20.0], &[iv]))
            .unwrap();
    let shade = cellproj::reference::shade(
        DVec3::new(1.0, 2.0, 3.0),
        d,
        &scene.isovalues[0],
        &scene.lights,
    )
    .map(|x| x as f32);
    for path in ["modern", "legacy"] {
        let out = render(iso_scene("cube:6", path, 64, [30.0, 20.0], &[iv]));
        let hits: Vec<[f32; 4]> = out
            .image
            .data
            .iter()
            .copied()
            .filter(|p| p[3] > 0.5)
            .collect();
        assert!(hits.len() > 500, "{path}: {} pixels hit", hits.len());
        for p in &hits {
            for c in 0..3 {
                assert!((p[c] - shade[c]).abs() < 2e-3, "{path}: {p:?} vs {shade:?}");
            }
        }
        let e = iso_errors(&out.image, &reference.image, 0.05).unwrap();
        eprintln!("{path}: {}", e.text());
        assert_eq!(e.colour_wrong, 0, "{path}");
        // The legacy path's surface may widen by the thickening at the mesh's
        // boundary: a few pixels of the rim.
        let allowed = if path == "modern" { 0 } else { e.covered / 25 };
        assert!(e.coverage_wrong <= allowed, "{path}: {}", e.text());
    }
}

#[test]
fn two_isovalues_occlude_in_the_order_of_the_ray() {
    // lin = x + 2y + 3z. Seen from +z the scalar falls along the ray, so the
    // larger isovalue (green) is met first; seen from −z the smaller (red).
    let iso = [[2.5, 1.0, 0.0, 0.0], [3.5, 0.0, 1.0, 0.0]];
    // Oblique views: faces seen edge-on would add the legacy path's edge
    // artifacts to what this test measures.
    for (view, first) in [([15.0, 10.0], 1), ([195.0, -10.0], 0)] {
        let reference = render(iso_scene("cube:6", "reference", 48, view, &iso));
        let centre = pixel(&reference.image, 24, 24);
        assert!(centre[3] > 0.5);
        assert!(
            centre[first] > 0.0 && centre[1 - first] == 0.0,
            "{view:?}: {centre:?}"
        );
        for path in ["modern", "legacy"] {
            let out = render(iso_scene("cube:6", path, 48, view, &iso));
            let p = pixel(&out.image, 24, 24);
            assert!(
                p[first] > 0.0 && p[1 - first] == 0.0,
                "{path} {view:?}: {p:?}"
            );
            let e = iso_errors(&out.image, &reference.image, 0.05).unwrap();
            let allowed = if path == "modern" { 0 } else { e.covered / 25 };
            assert!(
                e.coverage_wrong + e.colour_wrong <= allowed,
                "{path} {view:?}: {}",
                e.text()
            );
        }
    }
}

/// The U of [`U_CELLS`] with `s = y + x/4 + z/2`.
fn u_mesh_file(dir: &std::path::Path) -> std::path::PathBuf {
    let vtk = blocks_vtk(&U_CELLS, |p| p[1] + 0.25 * p[0] + 0.5 * p[2]);
    write(dir, "u.vtk", vtk)
}

#[test]
fn a_non_convex_mesh_shows_the_nearest_arm() {
    let d = tmp();
    let mesh = u_mesh_file(d.path());
    let s = |path: &str| SceneSettings {
        mesh: Some(mesh.clone()),
        path: Some(path.into()),
        model: Some("iso".into()),
        size: Some("128x96".into()),
        view: Some([90.0, 15.0]),
        // Along a ray at y = 1.7 the near arm crosses 2.6 and the far arm 2.1:
        // the near arm must win; at y = 1.3 only the near arm crosses (2.1);
        // where the near arm crosses nothing, the far one shows through the gap.
        isovalues: Some(vec![[2.1, 0.2, 0.7, 0.9], [2.6, 0.9, 0.5, 0.2]]),
        ..Default::default()
    };
    let reference = render(s("reference"));
    for path in ["modern", "legacy"] {
        let out = render(s(path));
        let e = iso_errors(&out.image, &reference.image, 0.05).unwrap();
        eprintln!("{path}: {}", e.text());
        assert!(e.covered > 600, "{}", e.text());
        let allowed = if path == "modern" { 0 } else { e.covered / 25 };
        assert!(
            e.coverage_wrong + e.colour_wrong <= allowed,
            "{path}: {}",
            e.text()
        );
    }
}

#[test]
fn the_modern_path_sees_from_inside_and_clips() {
    let iso = [[2.0, 1.0, 0.5, 0.2], [4.0, 0.2, 0.5, 1.0]];
    let inside = |path: &str, clip: Option<Vec<[f64; 4]>>| SceneSettings {
        eye: Some([0.5, 0.45, 0.55]),
        target: Some([0.0, 0.2, 0.0]),
        up: Some([0.0, 1.0, 0.0]),
        fov: Some(80.0),
        view: None,
        clip,
        ..iso_scene("cube:6", path, 48, [0.0, 0.0], &iso)
    };
    for clip in [None, Some(vec![[1.0, 0.0, 0.0, -0.3]])] {
        let reference = render(inside("reference", clip.clone()));
        let out = render(inside("modern", clip.clone()));
        let e = iso_errors(&out.image, &reference.image, 1e-3).unwrap();
        assert!(e.covered > 300, "{clip:?}: {}", e.text());
        assert_eq!(
            e.coverage_wrong + e.colour_wrong,
            0,
            "{clip:?}: {}",
            e.text()
        );
        assert!(
            out.report.notes.iter().any(|n| n.contains("near plane")),
            "{:?}",
            out.report.notes
        );
    }
}

#[test]
fn thickening_the_legacy_table_closes_its_gaps() {
    // With the paper's 128³ 8-bit minimum texture, whose error in l adds to
    // the table's band (the default 64³ r16 one leaves 2 pinholes here).
    let s = |path: &str, thicken: Option<f64>| SceneSettings {
        min_texture: Some(128),
        min_format: Some("r8".into()),
        table: Some(64),
        iso_thicken: thicken,
        ..iso_scene("cube:16", path, 96, [20.0, 30.0], &[[2.9, 0.9, 0.9, 0.9]])
    };
    let reference = render(s("reference", None));
    let gaps = iso_errors(
        &render(s("legacy", Some(0.0))).image,
        &reference.image,
        0.05,
    )
    .unwrap();
    let closed = iso_errors(
        &render(s("legacy", Some(0.5))).image,
        &reference.image,
        0.05,
    )
    .unwrap();
    eprintln!("thicken 0: {}\nthicken 0.5: {}", gaps.text(), closed.text());
    assert!(
        gaps.missed >= 5,
        "the thin table leaves pinholes: {}",
        gaps.text()
    );
    assert_eq!(closed.missed, 0, "{}", closed.text());
    assert!(closed.extra > gaps.extra, "the price: a widened surface");
}

#[test]
fn bad_iso_input_is_refused_or_noted() {
    // An isovalue outside the scalar range: a note, an empty image, exit 0.
    let out = render(iso_scene(
        "cube:3",
        "modern",
        16,
        [0.0, 0.0],
        &[[99.0, 1.0, 1.0, 1.0]],
    ));
    assert!(out.image.data.iter().all(|p| p[3] == 0.0));
    assert!(
        out.report
            .notes
            .iter()
            .any(|n| n.contains("isovalue 99") && n.contains("outside")),
        "{:?}",
        out.report.notes
    );
    let d = tmp();
    let raw = d.path().join("x.npy");
    let r = run(&[
        "render",
        "--synthetic",
        "cube:3",
        "--model",
        "iso",
        "--iso",
        "99",
        "--path",
        "legacy",
        "--size",
        "16x16",
        "--raw",
        raw.to_str().unwrap(),
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(
        r.stdout.contains("outside the scalar range"),
        "{}",
        r.stdout
    );
    // Lights count only where the model draws them: 17 are refused for iso on
    // the GPU paths, and ignored by emission.
    let lights: Vec<&str> = std::iter::repeat_n(["--light", "0,0,1"], 17)
        .flatten()
        .collect();
    for path in ["legacy", "modern"] {
        let mut a = vec![
            "render",
            "--synthetic",
            "cube:3",
            "--size",
            "8x8",
            "--path",
            path,
        ];
        a.extend(&lights);
        assert_eq!(run(&a).code, 0, "{path}: emission ignores the lights");
        a.extend(["--model", "iso", "--iso", "3"]);
        assert_refused(&run(&a), "at most 16 lights", path);
    }
    for (args, needle) in [
        (vec!["--model", "iso"], "needs isovalues"),
        (
            vec!["--model", "iso", "--iso", "1", "--light", "0,0,0"],
            "--light",
        ),
        (vec!["--model", "iso", "--iso", "x"], "--iso"),
        (vec!["--model", "iso", "--iso", "1:1,1"], "--iso"),
        (
            vec!["--model", "iso", "--iso", "1", "--iso-thicken=-1"],
            "--iso-thicken",
        ),
    ] {
        let mut a = vec!["render", "--synthetic", "cube:3", "--size", "8x8"];
        a.extend(args);
        assert_refused(&run(&a), needle, &format!("{a:?}"));
    }
}

#[test]
fn an_isovalue_through_mesh_vertices_leaves_no_holes() {
    // sphere:10 puts its vertices on shells of radius 0.1, 0.2, …: the radius
    // 0.6 surface runs along faces shared by two tets, where each tet's f32
    // range may just miss it (holes) and either tet may claim the hit (another
    // flat shade). Before the crossing's reach and tie rule: 11–14 missed and
    // 142–327 colour-wrong pixels of ~1,450 on the modern and compute paths.
    let iso = [[0.3, 1.0, 0.3, 0.2], [0.6, 0.2, 0.6, 1.0]];
    for view in [[30.0, 20.0], [0.0, 0.0], [100.0, 40.0]] {
        let reference = render(iso_scene("sphere:10", "reference", 128, view, &iso));
        for path in ["modern", "compute"] {
            let out = render(iso_scene("sphere:10", path, 128, view, &iso));
            let e = iso_errors(&out.image, &reference.image, 0.05).unwrap();
            assert!(e.covered > 1400, "{path} {view:?}: {}", e.text());
            assert_eq!(
                e.coverage_wrong + e.colour_wrong,
                0,
                "{path} {view:?}: {}",
                e.text()
            );
        }
    }
}

#[test]
fn the_legacy_defaults_keep_the_surface_within_one_percent() {
    // With --table not given an isosurface gets a 1024-texel table: at 128 the
    // filtered table widens these surfaces by 2.3–3.5% of their pixels (the
    // field staying within a texel of an isovalue); the bar is 1%.
    for (name, iso, view) in [
        (
            "heatsink:12",
            vec![[0.4, 0.9, 0.6, 0.3], [0.8, 0.3, 0.6, 0.9]],
            [30.0, 25.0],
        ),
        (
            "heatsink:8",
            vec![[0.45, 0.9, 0.6, 0.3], [0.7, 0.3, 0.6, 0.9]],
            [200.0, -30.0],
        ),
        ("orbital:8", vec![[0.2, 0.9, 0.6, 0.3]], [30.0, 25.0]),
    ] {
        let s = |path: &str| SceneSettings {
            isovalues: Some(iso.clone()),
            ..synth(name, path, "iso", 256, view)
        };
        let reference = render(s("reference"));
        let out = render(s("legacy"));
        let e = iso_errors(&out.image, &reference.image, 0.05).unwrap();
        eprintln!("{name}: {}", e.text());
        assert!(e.covered > 5000, "{name}: {}", e.text());
        assert!(
            e.coverage_wrong * 100 <= e.covered,
            "{name}, default knobs: {}",
            e.text()
        );
        assert!(
            out.report
                .notes
                .iter()
                .any(|n| n.contains("1024 texels per axis (chosen for isosurfaces")),
            "{:?}",
            out.report.notes
        );
    }
}
