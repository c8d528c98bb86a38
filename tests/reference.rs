//! The exact reference renderer against closed forms.

mod common;
use cellproj::camera::{Camera, Projection};
use cellproj::mesh::{cells::kuhn_hex, ScalarField, TetMesh};
use cellproj::optics::tf::TransferFunction;
use cellproj::optics::Model;
use cellproj::reference::{Params, Reference};
use common::*;
use glam::DVec3;

fn params(model: Model, tf: TransferFunction, density: f64) -> Params {
    Params {
        model,
        tf,
        density,
        isovalues: vec![],
        lights: vec![],
        tolerance: 1e-10,
        clip: vec![],
        depth_cue: 0.0,
    }
}

fn ortho(view: (f64, f64)) -> Camera {
    Camera::framing([0.0, 0.0, 0.0, 1.0, 1.0, 1.0], Some(view))
}

fn persp() -> Camera {
    Camera::new(
        DVec3::new(2.1, 1.7, 2.6),
        DVec3::new(0.5, 0.45, 0.55),
        DVec3::Y,
        Projection::Perspective { fov_deg: 40.0 },
    )
    .unwrap()
}

/// Max relative error over covered pixels (truth > 1e-9).
fn max_rel(img: &[f32], truth: &[f64], channel_of: impl Fn(usize) -> f64) -> f64 {
    let _ = img;
    truth
        .iter()
        .enumerate()
        .filter(|(_, &t)| t > 1e-9)
        .map(|(i, &t)| (channel_of(i) - t).abs() / t)
        .fold(0.0, f64::max)
}

fn render_f64(r: &Reference, cam: &Camera, w: usize, h: usize, p: &Params) -> Vec<[f64; 4]> {
    // f64 per pixel (the image stores f32; closed-form checks at 1e-9 need f64).
    let f = cam.view(w, h).unwrap();
    let mut segs = Vec::new();
    let mut out = Vec::new();
    for j in 0..h {
        for i in 0..w {
            let (o, d) = f.ray(i, j);
            out.push(r.integrate(o, d, p, &mut segs));
        }
    }
    out
}

#[test]
fn cube_thickness_matches_chord_ortho_and_perspective() {
    let mesh = cellproj::synth::build("cube:5").unwrap();
    let r = Reference::new(&mesh, None);
    let p = params(
        Model::Thickness,
        TransferFunction::preset("unit").unwrap(),
        1.0,
    );
    for cam in [
        ortho((31.0, 23.0)),
        ortho((0.0, 0.0)),
        ortho((45.0, 35.264)),
        persp(),
    ] {
        let (w, h) = (64, 48);
        let truth = cube_thickness(&cam, w, h);
        let img = render_f64(&r, &cam, w, h, &p);
        let e = max_rel(&[], &truth, |i| img[i][0]);
        assert!(e <= 1e-9, "max rel error {e} for {}", cam.describe());
        // Alpha: 1 exactly where the ray meets the mesh.
        for (i, t) in truth.iter().enumerate() {
            if *t > 1e-9 {
                assert_eq!(img[i][3], 1.0);
            } else if *t == 0.0 {
                assert_eq!(img[i][3], 0.0, "pixel {i}");
            }
        }
        assert!(
            truth.iter().filter(|&&t| t > 0.0).count() > w * h / 4,
            "the cube covers the image"
        );
    }
}

/// RGB = 1 and opacity a(s) = s/6 with `lin` ∈ [0, 6]: along any ray `lin` is
/// linear, so the integrals follow from the chord and the end scalars.
#[test]
fn cube_emission_absorption_mip_closed_forms() {
    let mesh = cellproj::synth::build("cube:4").unwrap();
    let lin = mesh.scalar("lin").unwrap().values.clone();
    let r = Reference::new(&mesh, Some(&lin));
    let tf = TransferFunction::parse_spec("0,1,1,1,0;6,1,1,1,1")
        .unwrap()
        .0;
    let k = 1.7;
    let cam = ortho((27.0, 19.0));
    let (w, h) = (48, 48);
    let f = cam.view(w, h).unwrap();
    let lin_at = |x: DVec3| x.x + 2.0 * x.y + 3.0 * x.z;
    let em = render_f64(&r, &cam, w, h, &params(Model::Emission, tf.clone(), k));
    let ab = render_f64(&r, &cam, w, h, &params(Model::Absorption, tf.clone(), k));
    let mx = render_f64(&r, &cam, w, h, &params(Model::Mip, tf.clone(), k));
    let mut checked = 0;
    for j in 0..h {
        for i in 0..w {
            let (o, d) = f.ray(i, j);
            let Some((t0, t1)) = box_chord(o, d, DVec3::ZERO, DVec3::ONE) else {
                continue;
            };
            let (sf, sb) = (lin_at(o + t0 * d), lin_at(o + t1 * d));
            let l = t1 - t0;
            let tau = k * l * (sf + sb) / 12.0;
            let px = j * w + i;
            let rel = |a: f64, b: f64| (a - b).abs() / b.abs().max(1e-300);
            if tau > 1e-9 {
                assert!(
                    rel(em[px][0], tau) <= 1e-9 && rel(em[px][3], tau) <= 1e-9,
                    "emission {:?} vs {tau}",
                    em[px]
                );
                assert!(rel(ab[px][0], (-tau).exp()) <= 1e-9, "absorption");
                assert!(
                    rel(ab[px][3], 1.0 - (-tau).exp()) <= 1e-9,
                    "absorption alpha"
                );
                assert!(
                    rel(mx[px][3], sf.max(sb) / 6.0) <= 1e-9,
                    "mip alpha {} vs {}",
                    mx[px][3],
                    sf.max(sb) / 6.0
                );
                assert!(rel(mx[px][0], 1.0) <= 1e-12, "mip rgb");
                checked += 1;
            }
        }
    }
    assert!(checked > 500, "{checked}");
}

/// A U-shaped mesh of unit cube cells: rays along x leave and re-enter.
fn u_shape() -> (TetMesh, Vec<(DVec3, DVec3)>) {
    let (ni, nj, nk) = (4usize, 3usize, 2usize); // points
    let mut pts = Vec::new();
    for k in 0..nk {
        for j in 0..nj {
            for i in 0..ni {
                pts.push(DVec3::new(i as f64, j as f64, k as f64));
            }
        }
    }
    let cells = [(0, 0), (1, 0), (2, 0), (0, 1), (2, 1)]; // (i, j) cells, k = 0
    let mut tets = Vec::new();
    let mut boxes = Vec::new();
    for (ci, cj) in cells {
        kuhn_hex(
            |a, b, c| ((ci + a) + ni * ((cj + b) + nj * c)) as u32,
            &mut tets,
        );
        boxes.push((
            DVec3::new(ci as f64, cj as f64, 0.0),
            DVec3::new(ci as f64 + 1.0, cj as f64 + 1.0, 1.0),
        ));
    }
    let s = ScalarField {
        name: "one".into(),
        values: vec![1.0; pts.len()],
    };
    (TetMesh::new("u-shape", pts, tets, vec![s]).unwrap(), boxes)
}

#[test]
fn non_convex_thickness_is_the_sum_of_box_chords() {
    let (mesh, boxes) = u_shape();
    assert_eq!(mesh.tets.len(), 30);
    let r = Reference::new(&mesh, None);
    let p = params(
        Model::Thickness,
        TransferFunction::preset("unit").unwrap(),
        1.0,
    );
    // Looking along −x (through both arms of the U) and obliquely.
    let views = [
        Camera::new(
            DVec3::new(8.0, 1.3, 0.5),
            DVec3::new(0.0, 1.3, 0.5),
            DVec3::Z,
            Projection::Ortho { height: 4.0 },
        )
        .unwrap(),
        Camera::new(
            DVec3::new(7.0, 2.9, 1.9),
            DVec3::new(1.5, 1.2, 0.5),
            DVec3::Z,
            Projection::Ortho { height: 4.5 },
        )
        .unwrap(),
        Camera::new(
            DVec3::new(7.0, 2.0, 3.0),
            DVec3::new(1.5, 1.0, 0.5),
            DVec3::Z,
            Projection::Perspective { fov_deg: 50.0 },
        )
        .unwrap(),
    ];
    let mut reentering = 0;
    for cam in views {
        let (w, h) = (40, 40);
        let f = cam.view(w, h).unwrap();
        let img = render_f64(&r, &cam, w, h, &p);
        let mut segs = Vec::new();
        for j in 0..h {
            for i in 0..w {
                let (o, d) = f.ray(i, j);
                let truth: f64 = boxes
                    .iter()
                    .filter_map(|(lo, hi)| box_chord(o, d, *lo, *hi))
                    .map(|(a, b)| b - a)
                    .sum();
                let got = img[j * w + i][0];
                assert!(
                    (got - truth).abs() <= 1e-9 * truth.max(1e-3),
                    "{got} vs {truth}"
                );
                r.segments(o, d, &[], &mut segs);
                // A gap between consecutive segments: the ray left and re-entered.
                if segs.windows(2).any(|s| s[1].t0 > s[0].t1 + 1e-9) {
                    reentering += 1;
                }
            }
        }
    }
    assert!(
        reentering > 100,
        "views must include re-entering rays ({reentering})"
    );
}

#[test]
fn camera_inside_the_cube_gives_eye_to_exit_distance() {
    let mesh = cellproj::synth::build("cube:6").unwrap();
    let r = Reference::new(&mesh, None);
    let p = params(
        Model::Thickness,
        TransferFunction::preset("unit").unwrap(),
        1.0,
    );
    let eye = DVec3::new(0.43, 0.52, 0.61);
    let cam = Camera::new(
        eye,
        DVec3::new(0.9, 0.1, 0.2),
        DVec3::Z,
        Projection::Perspective { fov_deg: 90.0 },
    )
    .unwrap();
    let (w, h) = (40, 30);
    let f = cam.view(w, h).unwrap();
    let img = render_f64(&r, &cam, w, h, &p);
    for j in 0..h {
        for i in 0..w {
            let (o, d) = f.ray(i, j);
            let (t0, t1) = box_chord(o, d, DVec3::ZERO, DVec3::ONE).unwrap();
            assert_eq!(t0, 0.0);
            let got = img[j * w + i][0];
            assert!((got - t1).abs() <= 1e-9 * t1, "{got} vs {t1}");
        }
    }
}

#[test]
fn volume_converges_and_matches_the_constant_closed_form() {
    let mesh = cellproj::synth::build("sphere:8").unwrap();
    let radius = mesh.scalar("radius").unwrap().values.clone();
    let r = Reference::new(&mesh, Some(&radius));
    let cam = Camera::framing(mesh.bounds(), Some((20.0, 10.0)));
    let (w, h) = (32, 32);
    let tf = TransferFunction::preset("cool-to-warm")
        .unwrap()
        .rescaled(0.0, 1.0);
    let tol = 1e-8;
    let mut p = params(Model::Volume, tf, 3.0);
    p.tolerance = tol;
    let a = render_f64(&r, &cam, w, h, &p);
    p.tolerance = tol / 2.0;
    let b = render_f64(&r, &cam, w, h, &p);
    // The tolerance is per TF piece of a segment; a ray has at most a few
    // hundred pieces here, so the pixel changes by less than 1000·tol.
    let max_diff = a
        .iter()
        .zip(&b)
        .flat_map(|(x, y)| (0..3).map(move |c| (x[c] - y[c]).abs()))
        .fold(0.0, f64::max);
    assert!(
        max_diff < 1000.0 * tol,
        "halving the tolerance changed a pixel by {max_diff}"
    );
    assert!(a.iter().any(|p| p[3] > 0.5), "the volume is visible");
    // Constant TF (rgb c, opacity α): C = c·(1 − exp(−k·α·L)), L the total chord.
    let tf = TransferFunction::parse_spec("0,0.2,0.5,0.9,0.7").unwrap().0;
    let p = params(Model::Volume, tf.clone(), 2.0);
    let vol = render_f64(&r, &cam, w, h, &p);
    let th = render_f64(&r, &cam, w, h, &params(Model::Thickness, tf, 1.0));
    for (v, t) in vol.iter().zip(&th) {
        let tr = (-2.0 * 0.7 * t[0]).exp();
        assert!(
            (v[2] - 0.9 * (1.0 - tr)).abs() < 1e-9,
            "{} vs {}",
            v[2],
            0.9 * (1.0 - tr)
        );
        assert!((v[3] - (1.0 - tr)).abs() < 1e-12);
    }
}

#[test]
fn iso_hits_the_nearest_crossing() {
    let mesh = cellproj::synth::build("cube:4").unwrap();
    let lin = mesh.scalar("lin").unwrap().values.clone();
    let r = Reference::new(&mesh, Some(&lin));
    let mut p = params(Model::Iso, TransferFunction::preset("unit").unwrap(), 1.0);
    p.isovalues = vec![cellproj::optics::Isovalue {
        value: 3.0,
        color: [1.0, 0.5, 0.25],
    }];
    let g = DVec3::new(1.0, 2.0, 3.0).normalize();
    p.lights = vec![cellproj::optics::Light {
        direction: g.to_array(),
        color: [1.0, 1.0, 1.0],
    }];
    // Looking down the gradient: the plane x + 2y + 3z = 3 faces the viewer head-on.
    let cam = Camera::new(
        DVec3::splat(0.5) + 3.0 * g,
        DVec3::splat(0.5),
        DVec3::Z,
        Projection::Ortho { height: 0.5 },
    )
    .unwrap();
    let img = render_f64(&r, &cam, 8, 8, &p);
    for px in &img {
        assert_eq!(px[3], 1.0);
        // n·L = 1: colour·(ambient + 1)
        assert!(
            (px[0] - 1.2).abs() < 1e-9 && (px[1] - 0.6).abs() < 1e-9,
            "{px:?}"
        );
    }
}

#[test]
fn compare_self_is_zero_and_a_known_perturbation_is_measured() {
    use cellproj::image::Image;
    use cellproj::metrics::compare;
    let mut b = Image::new(10, 10, [0.0; 4]);
    for (k, p) in b.data.iter_mut().enumerate() {
        p[0] = 1.0 + (k % 10) as f32 * 0.1; // 1.0 … 1.9
    }
    let m = compare(&b, &b, 'r', 0.05).unwrap();
    assert_eq!(
        (m.rmse, m.max_abs, m.max_rel, m.wrong_pixels, m.pixels),
        (0.0, 0.0, 0.0, 0, 100)
    );
    assert!(m.psnr.is_infinite());
    let mut a = b.clone();
    a.data[37][0] += 0.5; // one pixel off by 0.5 (b = 1.7 there)
    a.data[5][0] += 0.05; // one pixel off by 0.05: below 5% of max (0.095)
    let m = compare(&a, &b, 'r', 0.05).unwrap();
    let rmse = ((0.25f64 + 0.0025) / 100.0).sqrt();
    assert!((m.rmse - rmse).abs() < 1e-6, "{}", m.rmse);
    assert!((m.rel_rmse - rmse / 1.9).abs() < 1e-6);
    assert!((m.max_abs - 0.5).abs() < 1e-6);
    assert!((m.max_rel - 0.5 / 1.7).abs() < 1e-6);
    assert!((m.psnr - 20.0 * (0.9 / rmse).log10()).abs() < 1e-3);
    assert_eq!(m.wrong_pixels, 1);
    match compare(&a, &Image::new(5, 5, [0.0; 4]), 'r', 0.05) {
        Err(cellproj::Error::Usage(m)) => assert!(m.contains("shape"), "{m}"),
        Err(e) => panic!("expected a usage error about the shapes, got {e}"),
        Ok(_) => panic!("images of different shapes must not compare"),
    }
}
