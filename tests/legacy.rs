//! The GeForce3-faithful legacy path on lavapipe, validation layer on.

mod common;
use cellproj::scene::SceneSettings;
use common::*;

const VIEW: [f64; 2] = [31.0, 23.0];

fn thickness(
    n: usize,
    size: usize,
    f: impl FnOnce(&mut SceneSettings),
) -> (cellproj::image::Image, Vec<f64>, cellproj::render::Report) {
    let mut s = synth(&format!("cube:{n}"), "legacy", "thickness", size, VIEW);
    f(&mut s);
    let out = render(s);
    let cam = out.report.camera.expect("camera");
    let truth = cube_thickness(&cam, size, size);
    (out.image, truth, out.report)
}

#[test]
fn thickness_matches_the_chord_of_the_cube() {
    let (img, truth, rep) = thickness(4, 128, |s| {
        s.min_format = Some("r32f".into());
        s.min_texture = Some(256);
    });
    let (median, _) = rel_errors(&img, &truth, 0.0);
    assert!(median < 0.005, "median relative error {median}");
    assert_eq!(
        rep.bytes_per_tet, 528.0,
        "thickness carries no scalar attribute"
    );
    assert!(rep.device_local);
    assert!(
        rep.gpu_ms.as_ref().unwrap()["draw"] > 0.0,
        "draw timed by timestamps"
    );
    // Coverage: alpha is 1 exactly on the cube's silhouette (interior pixels).
    let covered = img.data.iter().filter(|p| p[3] == 1.0).count();
    let truly = truth.iter().filter(|&&t| t > 0.0).count();
    assert!(
        (covered as f64 - truly as f64).abs() < 0.03 * truly as f64,
        "{covered} vs {truly}"
    );
}

#[test]
fn edge_fix_removes_the_seams() {
    let size = 256;
    let tets = 6 * 4 * 4 * 4;
    let run = |fix: &str| {
        let (img, truth, _) = thickness(4, size, |s| {
            s.edge_fix = Some(fix.into());
            s.big_value = Some(10.0);
        });
        (img, truth)
    };
    let (off_img, truth) = run("off");
    let (on_img, _) = run("on");
    let (full_img, _) = run("full");
    let all = |_| true;
    let off = wrong_pixels(&off_img, &truth, 0.05, all);
    let on = wrong_pixels(&on_img, &truth, 0.05, all);
    eprintln!("wrong pixels at B = 10: off {off}, on {on}");
    assert!(
        on <= tets,
        "the paper's claim: at most one wrong pixel per tet ({on} > {tets})"
    );
    assert!(
        off >= 10 * on.max(1),
        "without the fix the seams appear: {off} vs {on}"
    );
    // With the full fix nothing is wrong away from the silhouette.
    let interior = |i: usize| {
        let (x, y) = ((i % size) as i64, (i / size) as i64);
        (-1..=1).all(|dy| {
            (-1..=1).all(|dx| {
                let (a, b) = (x + dx, y + dy);
                a >= 0
                    && b >= 0
                    && a < size as i64
                    && b < size as i64
                    && truth[(b as usize) * size + a as usize] > 0.0
            })
        })
    };
    let full = wrong_pixels(&full_img, &truth, 0.05, interior);
    assert_eq!(full, 0, "full fix: wrong interior pixels");
}

#[test]
fn the_minimum_texture_is_really_used() {
    let err = |n: u32, fmt: &str| {
        let (img, truth, _) = thickness(3, 96, |s| {
            s.min_texture = Some(n);
            s.min_format = Some(fmt.into());
            s.edge_fix = Some("full".into());
        });
        let tmax = truth.iter().copied().fold(0.0, f64::max);
        let se: f64 = truth
            .iter()
            .enumerate()
            .filter(|(_, &t)| t > 0.0)
            .map(|(i, &t)| (img.data[i][0] as f64 - t).powi(2))
            .sum();
        (se / truth.iter().filter(|&&t| t > 0.0).count() as f64).sqrt() / tmax
    };
    let best = err(256, "r32f");
    let coarse = err(16, "r32f");
    let eight_bit = err(256, "r8");
    eprintln!("relative RMSE: 256/r32f {best:.2e}, 16/r32f {coarse:.2e}, 256/r8 {eight_bit:.2e}");
    assert!(
        coarse > 2.0 * best,
        "16³ must be measurably worse: {coarse} vs {best}"
    );
    assert!(
        eight_bit > 2.0 * best,
        "8 bits must be measurably worse: {eight_bit} vs {best}"
    );
}

/// `lin` ∈ [0, 6] with RGB = 1 and opacity s/6: along a ray `lin` is linear, so
/// emission = k·l·(s_f + s_b)/12, absorption = exp(−that), mip alpha = max(s_f, s_b)/6.
///
/// Error bound: with a 256³ r32f minimum texture the trilinear interpolant of
/// min(r,s,t) is off by at most half a texel spacing, 1/510 of a tet's max edge q,
/// at each of the ≤ 3N tets a ray crosses: a relative thickness error ≤ ~0.6% at
/// the worst pixel (0.1% typical). The rgba32f emission and MIP tables are exact
/// under bilinear interpolation (the mean and the max of a linear opacity are
/// bilinear in (s_f, s_b)); the absorption table's trilinear error is
/// O(h²·τ²) ≈ 1e-4. So: max relative error ≤ 2%, median ≤ 0.3%.
#[test]
fn emission_absorption_mip_match_closed_forms() {
    use glam::DVec3;
    let size = 96;
    let k = 1.3;
    for model in ["emission", "absorption", "mip"] {
        let mut s = synth("cube:4", "legacy", model, size, VIEW);
        s.scalar = Some("lin".into());
        s.tf = Some(cellproj::scene::TfSetting::Spec(
            "0,1,1,1,0;6,1,1,1,1".into(),
        ));
        s.density = Some(k);
        s.min_format = Some("r32f".into());
        s.min_texture = Some(256);
        s.table_format = Some("rgba32f".into());
        s.edge_fix = Some("full".into());
        let out = render(s);
        let cam = out.report.camera.unwrap();
        let f = cam.view(size, size).unwrap();
        let mut errs = Vec::new();
        for j in 0..size {
            for i in 0..size {
                let (o, d) = f.ray(i, j);
                let Some((t0, t1)) = box_chord(o, d, DVec3::ZERO, DVec3::ONE) else {
                    continue;
                };
                if t1 - t0 < 0.05 {
                    continue; // grazing the silhouette
                }
                let lin = |x: DVec3| x.x + 2.0 * x.y + 3.0 * x.z;
                let (sf, sb) = (lin(o + t0 * d), lin(o + t1 * d));
                let tau = k * (t1 - t0) * (sf + sb) / 12.0;
                let px = out.image.data[j * size + i];
                let (got, want) = match model {
                    "emission" => (px[0] as f64, tau),
                    "absorption" => (px[3] as f64, 1.0 - (-tau).exp()),
                    _ => (px[3] as f64, sf.max(sb) / 6.0),
                };
                if want > 1e-3 {
                    errs.push((got - want).abs() / want);
                }
            }
        }
        errs.sort_by(f64::total_cmp);
        let (median, max) = (errs[errs.len() / 2], errs[errs.len() - 1]);
        eprintln!(
            "{model}: median {median:.2e}, max {max:.2e} over {} pixels",
            errs.len()
        );
        assert!(errs.len() > 2000);
        assert!(
            median < 0.003 && max < 0.02,
            "{model}: median {median}, max {max}"
        );
    }
}

#[test]
fn slt_and_arl_agree_and_i16_is_close_to_f32() {
    let base = |f: &dyn Fn(&mut SceneSettings)| {
        let mut s = synth("sphere:10", "legacy", "emission", 96, [20.0, 10.0]);
        f(&mut s);
        render(s)
    };
    let slt = base(&|s| s.component_select = Some("slt".into()));
    let arl = base(&|s| s.component_select = Some("arl".into()));
    let m = cellproj::metrics::compare(&arl.image, &slt.image, 'r', 0.05).unwrap();
    assert_eq!(m.max_abs, 0.0, "SLT and ARL select the same component");
    let i16 = base(&|s| s.vertex_format = Some("i16".into()));
    assert_eq!(i16.report.bytes_per_tet, 456.0);
    assert_eq!(slt.report.bytes_per_tet, 720.0);
    let m = cellproj::metrics::compare(&i16.image, &slt.image, 'r', 0.05).unwrap();
    eprintln!("i16 vs f32: rel_rmse {:.2e}", m.rel_rmse);
    assert!(m.rel_rmse < 0.01, "i16 vs f32 relative RMSE {}", m.rel_rmse);
    assert!(m.max_abs > 0.0, "i16 really is a different layout");
    let full = base(&|s| s.edge_fix = Some("full".into()));
    assert_eq!(full.report.bytes_per_tet, 864.0);
    let full16 = base(&|s| {
        s.edge_fix = Some("full".into());
        s.vertex_format = Some("i16".into());
    });
    assert_eq!(full16.report.bytes_per_tet, 528.0);
}

#[test]
fn legacy_rejects_what_it_cannot_do() {
    let mut s = synth("cube:2", "legacy", "thickness", 32, VIEW);
    s.view = None;
    s.eye = Some([3.0, 3.0, 3.0]);
    s.target = Some([0.5, 0.5, 0.5]);
    s.up = Some([0.0, 1.0, 0.0]);
    s.fov = Some(40.0);
    let scene = cellproj::scene::Scene::resolve(s).unwrap();
    let e = cellproj::render::render(&scene)
        .err()
        .expect("perspective must fail")
        .to_string();
    assert!(e.contains("orthographic"), "{e}");
    let mut s = synth("cube:2", "legacy", "volume", 32, VIEW);
    s.clip = Some(vec![[1.0, 0.0, 0.0, -0.5]]);
    let scene = cellproj::scene::Scene::resolve(s).unwrap();
    let e = cellproj::render::render(&scene)
        .err()
        .expect("clip planes must fail")
        .to_string();
    assert!(e.contains("modern"), "{e}");
    let mut s = synth("cube:2", "legacy", "thickness", 32, VIEW);
    s.min_format = Some("rgba8".into());
    // Typed knobs: refused when the scene is resolved, before any mesh is read.
    match cellproj::scene::Scene::resolve(s) {
        Err(cellproj::Error::Usage(m)) => assert!(m.contains("--min-format"), "{m}"),
        other => panic!("expected a usage error naming --min-format, got {other:?}"),
    }
    // The CLI reports it with exit status 2.
    let r = run(&[
        "render",
        "--synthetic",
        "cube:2",
        "--path",
        "legacy",
        "--eye",
        "3,3,3",
        "--target",
        "0,0,0",
        "--up",
        "0,1,0",
        "--fov",
        "40",
    ]);
    assert_eq!(r.code, 2, "{}", r.stderr);
}

#[test]
fn faithful_formats_band_but_render() {
    let mut s = synth("sphere:8", "legacy", "emission", 64, [10.0, 10.0]);
    s.faithful = Some(true);
    let f = render(s);
    assert!(
        f.report
            .notes
            .iter()
            .any(|n| n.contains("framebuffer rgba8")),
        "{:?}",
        f.report.notes
    );
    let exact = render(synth("sphere:8", "reference", "emission", 64, [10.0, 10.0]));
    let m = cellproj::metrics::compare(&f.image, &exact.image, 'r', 0.05).unwrap();
    eprintln!("faithful (8-bit) vs reference: rel_rmse {:.3e}", m.rel_rmse);
    // 8 bits everywhere cost accuracy, but the image is still the volume.
    assert!(m.rel_rmse > 1e-4 && m.rel_rmse < 0.2, "{}", m.rel_rmse);
}

#[test]
fn bluntfin_renders_emission_and_mip_if_present() {
    let Some((g, q)) = common::bluntfin() else {
        return;
    };
    for model in ["emission", "mip"] {
        let s = |path: &str| SceneSettings {
            mesh: Some(g.clone()),
            solution: Some(q.clone()),
            scalar: Some("density".into()),
            model: Some(model.into()),
            path: Some(path.into()),
            size: Some("128x128".into()),
            view: Some([30.0, 25.0]),
            ..Default::default()
        };
        let leg = render(s("legacy"));
        let reference = render(s("reference"));
        assert_eq!(
            leg.report.tets,
            224_874 - 115,
            "degenerate tets are skipped"
        );
        let m = cellproj::metrics::compare(&leg.image, &reference.image, 'r', 0.05).unwrap();
        eprintln!(
            "bluntfin {model}: rel_rmse {:.2e}, wrong {}",
            m.rel_rmse, m.wrong_pixels
        );
        assert!(m.rel_rmse < 0.02, "{model}: {}", m.rel_rmse);
    }
}
