//! The compute path (`--path compute`) against closed forms and the reference:
//! thickness and emission on the cube (orthographic and perspective, all in
//! compute, all rastered, and the hybrid split), no seams where rays run in
//! shared faces, the camera inside with a clip plane, MIP, absorption and
//! isosurfaces, the fixed-point mode's identical bytes run to run, and the
//! clear errors of what it cannot do.

mod common;
use cellproj::scene::SceneSettings;
use common::rel_rmse_rgb as rel_rmse;
use common::*;

fn compute(
    name: &str,
    model: &str,
    size: usize,
    view: [f64; 2],
    max_px: u32,
    acc: &str,
) -> SceneSettings {
    SceneSettings {
        compute_max_px: Some(max_px),
        accumulate: Some(acc.into()),
        ..synth(name, "compute", model, size, view)
    }
}

#[test]
fn thickness_and_emission_are_the_chord_in_every_split() {
    // max_px 1: every tet of more than one pixel rastered (or, with the large
    // tets in work groups, shared among a group's invocations); 1<<28: all in
    // compute, one invocation a tet.
    for (max_px, acc, large) in [
        (1 << 28, "fixed", "raster"),
        (64, "fixed", "raster"),
        (1, "fixed", "raster"),
        (64, "float", "raster"),
        (1, "fixed", "group"),
        (64, "float", "group"),
    ] {
        let compute = |name: &str, model: &str, size, view, max_px, acc: &str| SceneSettings {
            large_tets: Some(large.into()),
            ..compute(name, model, size, view, max_px, acc)
        };
        for view in [[30.0, 20.0], [0.0, 0.0]] {
            let out = render(compute("cube:4", "thickness", 64, view, max_px, acc));
            let cam = out.report.camera.unwrap();
            let truth = cube_thickness(&cam, 64, 64);
            let (_, max) = rel_errors(&out.image, &truth, 0.01);
            assert!(
                max <= 1e-4,
                "{max_px} {acc} {large} {view:?}: max rel error {max}"
            );
            // Every pixel once: no seam, no double count where rays run in faces.
            let wrong = wrong_pixels(&out.image, &truth, 1e-4, |_| true);
            assert_eq!(wrong, 0, "{max_px} {acc} {large} {view:?}");
        }
        // Emission of a constant TF (1, 1, 1, a) with density k: k·a·l in every channel.
        let out = render(SceneSettings {
            tf: Some(cellproj::scene::TfSetting::Spec(
                "0,1,1,1,0.5;100,1,1,1,0.5".into(),
            )),
            density: Some(2.0),
            ..compute("cube:4", "emission", 64, [30.0, 20.0], max_px, acc)
        });
        let cam = out.report.camera.unwrap();
        let truth: Vec<f64> = cube_thickness(&cam, 64, 64)
            .iter()
            .map(|l| l * 2.0 * 0.5)
            .collect();
        let (_, max) = rel_errors(&out.image, &truth, 0.01);
        assert!(
            max <= 1e-4,
            "emission {max_px} {acc} {large}: max rel error {max}"
        );
    }
}

#[test]
fn perspective_inside_and_clipped_match_the_reference() {
    let inside = |path: &str, clip: Option<Vec<[f64; 4]>>| SceneSettings {
        eye: Some([0.5, 0.45, 0.55]),
        target: Some([0.0, 0.2, 0.0]),
        up: Some([0.0, 1.0, 0.0]),
        fov: Some(80.0),
        view: None,
        clip,
        ..synth("cube:4", path, "thickness", 48, [0.0, 0.0])
    };
    for clip in [None, Some(vec![[1.0, 0.0, 0.0, -0.3]])] {
        let reference = render(inside("reference", clip.clone()));
        let out = render(inside("compute", clip.clone()));
        let e = rel_rmse(&out.image, &reference.image);
        assert!(e < 1e-4, "{clip:?}: rel RMSE {e}");
    }
    // Perspective from outside, the hybrid split: the large tets rastered or
    // in work groups.
    let p = |path: &str, large: &str| SceneSettings {
        eye: Some([2.1, 1.7, 2.6]),
        target: Some([0.5, 0.45, 0.55]),
        up: Some([0.0, 1.0, 0.0]),
        fov: Some(40.0),
        view: None,
        compute_max_px: Some(16),
        large_tets: Some(large.into()),
        ..synth("cube:4", path, "thickness", 64, [0.0, 0.0])
    };
    let reference = render(p("reference", "raster"));
    for (large, says) in [("raster", "raster"), ("group", "large tets")] {
        let out = render(p("compute", large));
        let e = rel_rmse(&out.image, &reference.image);
        assert!(e < 1e-4, "perspective, {large}: rel RMSE {e}");
        assert!(
            out.report
                .notes
                .iter()
                .any(|n| n.starts_with("compute ") && n.contains(says) && !n.contains(" 0 tets")),
            "{:?}",
            out.report.notes
        );
    }
}

#[test]
fn every_commutative_model_follows_the_modern_path() {
    let iso = Some(vec![[0.6, 0.9, 0.5, 0.2], [0.85, 0.2, 0.5, 0.9]]);
    for model in ["emission", "absorption", "mip", "iso"] {
        let s = |path: &str| SceneSettings {
            isovalues: iso.clone(),
            density: Some(2.0),
            ..synth("sphere:8", path, model, 64, [30.0, 20.0])
        };
        let modern = render(s("modern"));
        let out = render(s("compute"));
        let e = rel_rmse(&out.image, &modern.image);
        // The same segments and tables; iso differs only where two tets tie.
        let bound = if model == "iso" { 2e-2 } else { 1e-4 };
        assert!(e < bound, "{model}: rel RMSE against modern {e}");
        if model == "iso" {
            let m = cellproj::metrics::iso_errors(&out.image, &modern.image, 0.05).unwrap();
            assert!(m.coverage_wrong <= 2, "{}", m.text());
        }
    }
}

#[test]
fn the_raster_part_is_combined_on_the_device_for_every_model() {
    // Nearly every tet over the footprint limit: the raster pass draws them and
    // the resolve adds its image in (and takes absorption's exp(−τ)) on the
    // device. The finished image must be the modern path's and the reference's,
    // in every framebuffer format the raster part can have.
    for (model, fb) in [
        ("thickness", "rgba32f"),
        ("emission", "rgba32f"),
        ("emission", "rgba16f"),
        ("absorption", "rgba32f"),
        ("mip", "rgba32f"),
        ("mip", "rgba8"),
    ] {
        let s = |path: &str| SceneSettings {
            density: Some(2.0),
            framebuffer: (path != "reference").then(|| fb.into()),
            ..synth("sphere:6", path, model, 64, [30.0, 20.0])
        };
        let modern = render(s("modern"));
        let reference = render(s("reference"));
        let out = render(SceneSettings {
            compute_max_px: Some(2),
            ..s("compute")
        });
        let listed = out
            .report
            .notes
            .iter()
            .find(|n| n.starts_with("compute ") && n.contains("raster "))
            .unwrap_or_else(|| panic!("{model} {fb}: {:?}", out.report.notes));
        assert!(!listed.contains("raster 0.00 ms (0 tets"), "{listed}");
        // In 8 or 16 bits the raster part is quantised as the modern path's
        // whole image is: no further from the reference than that.
        let bound = 1e-4 + rel_rmse(&modern.image, &reference.image);
        for (against, img) in [("modern", &modern.image), ("reference", &reference.image)] {
            let e = rel_rmse(&out.image, img);
            eprintln!("{model} {fb}: rel RMSE against {against} {e:.2e} (bound {bound:.2e})");
            assert!(e < bound, "{model} {fb}: rel RMSE against {against} {e}");
        }
        // Absorption's opacity (alpha: 1 − T) follows too.
        if model == "absorption" {
            let worst = out
                .image
                .data
                .iter()
                .zip(&reference.image.data)
                .map(|(p, q)| (p[3] - q[3]).abs())
                .fold(0.0f32, f32::max);
            assert!(worst < 1e-4, "absorption alpha off by {worst}");
        }
    }
}

#[test]
fn fixed_point_accumulation_gives_the_same_bytes_every_run() {
    // All in compute, one invocation a tet; and the split with the large tets
    // in work groups (every tet in fixed point: no raster part, whose float
    // blending follows the list's order).
    let d = tmp();
    for (i, split) in [
        ["--compute-max-px", "100000000", "--large-tets", "raster"],
        ["--compute-max-px", "4", "--large-tets", "group"],
    ]
    .iter()
    .enumerate()
    {
        let run_to = |name: &str| {
            let p = d.path().join(format!("{i}{name}"));
            let mut a = vec![
                "render",
                "--synthetic",
                "sphere:10",
                "--path",
                "compute",
                "--model",
                "emission",
                "--size",
                "96x96",
                "--raw",
                p.to_str().unwrap(),
            ];
            a.extend(split);
            let r = run(&a);
            assert_eq!(r.code, 0, "{}", r.stderr);
            std::fs::read(p).unwrap()
        };
        let (a, b) = (run_to("a.npy"), run_to("b.npy"));
        assert!(
            a == b,
            "{split:?}: fixed-point accumulation must be bit-identical run to run"
        );
    }
}

#[test]
fn what_the_compute_path_cannot_do_is_said() {
    for (args, says) in [
        (vec!["--model", "volume"], "sorted volume"),
        (vec!["--accumulate", "double"], "--accumulate 'double'"),
        (vec!["--compute-max-px", "0"], "--compute-max-px 0"),
        (vec!["--large-tets", "tile"], "--large-tets 'tile'"),
    ] {
        let mut a = vec![
            "render",
            "--synthetic",
            "cube:2",
            "--path",
            "compute",
            "--size",
            "8x8",
        ];
        a.extend(args.iter());
        assert_refused(&run(&a), says, &format!("{args:?}"));
    }
}

#[test]
fn fixed_point_sums_that_overflow_are_reported() {
    // The fixed-point scale assumes that no ray meets more cells than fit in the
    // mesh's bounding sphere (cells do not overlap). Ten copies of one tet, each with
    // points of its own (so no face is shared and the reader takes them), break
    // that: along the view their chords add up to ten times the tet's, past 2³² in
    // the pixels near its long edge, and the frame must say so. One copy is silent.
    let d = tmp();
    let corners = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
    ];
    for (copies, wraps) in [(1, false), (10, true)] {
        let pts: Vec<[f64; 3]> = (0..copies).flat_map(|_| corners).collect();
        let tets: Vec<[u32; 4]> = (0..copies as u32)
            .map(|c| [4 * c, 4 * c + 1, 4 * c + 2, 4 * c + 3])
            .collect();
        let scalars: Vec<f64> = (0..pts.len()).map(|i| (i % 4) as f64).collect();
        let p = write(
            d.path(),
            &format!("stack{copies}.vtk"),
            ascii_vtk_tets(&pts, &tets, &scalars),
        );
        let r = run(&[
            "render",
            "--mesh",
            p.to_str().unwrap(),
            "--path",
            "compute",
            "--model",
            "thickness",
            "--view",
            "0,0",
            "--size",
            "32x32",
            // Every tet in compute (each covers about half the image).
            "--compute-max-px",
            "100000",
        ]);
        assert_eq!(r.code, 0, "{}", r.stderr);
        let all = format!("{}{}", r.stdout, r.stderr);
        assert_eq!(
            all.contains("fixed-point additions overflowed"),
            wraps,
            "{copies} copies: {all}"
        );
    }
}

#[test]
fn the_split_measured_on_this_device_sets_the_footprint_limit() {
    // bench --calibrate-split measures compute-all against modern on small
    // meshes and writes the crossover; --split-profile makes it the compute
    // path's default, says so, and an explicit --compute-max-px still wins.
    let d = tmp();
    let file = d.path().join("split.toml");
    let f = file.to_str().unwrap();
    let r = run(&[
        "bench",
        "--synthetic",
        "cube:2,cube:4",
        "--sizes",
        "48x48",
        "--frames",
        "1",
        "--warmup",
        "0",
        "--calibrate-split",
        f,
        "--json",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(
        r.stderr.contains("wrote the split measured on this device"),
        "{}",
        r.stderr
    );
    let v: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    let paths: Vec<&str> = v["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x["path"].as_str().unwrap())
        .collect();
    assert!(
        paths.contains(&"compute-all") && paths.contains(&"modern"),
        "{paths:?}"
    );
    let profile = cellproj::knobs::SplitProfile::read(&file).unwrap();
    assert_eq!(profile.measured.len(), 2, "{profile:?}");
    let render = |extra: &[&str]| {
        let mut a = vec![
            "render",
            "--synthetic",
            "cube:3",
            "--path",
            "compute",
            "--size",
            "32x32",
            "--json",
            "--split-profile",
            f,
        ];
        a.extend(extra);
        let r = run(&a);
        assert_eq!(r.code, 0, "{}", r.stderr);
        serde_json::from_str::<serde_json::Value>(&r.stdout).unwrap()
    };
    let notes = |v: &serde_json::Value| v["notes"].to_string();
    let measured = render(&[]);
    let want = format!(
        "footprints over {} px (the split measured on this device",
        profile.compute_max_px
    );
    assert!(notes(&measured).contains(&want), "{}", notes(&measured));
    let asked = render(&["--compute-max-px", "7"]);
    assert!(
        notes(&asked).contains("footprints over 7 px to"),
        "{}",
        notes(&asked)
    );
}

#[test]
fn a_bad_split_profile_is_refused_naming_the_flag_and_the_file() {
    let d = tmp();
    let good = "device = \"x\"\ndriver = \"y\"\nhost = \"z\"\ncompute_max_px = 100\nhow = \"w\"\nmeasured = []\n";
    let cases = [
        ("missing.toml", None, "No such file"),
        ("dir", Some(""), "not a file"),
        ("garbage.toml", Some("compute_max_px = [1, 2"), "line 1"),
        (
            "zero.toml",
            Some(&good.replace("= 100", "= 0")[..]),
            "out of 1 to",
        ),
        (
            "other.toml",
            Some(good),
            "measured on x (y), this device is",
        ),
    ];
    for (name, text, says) in cases {
        let p = d.path().join(name);
        match text {
            Some("") => std::fs::create_dir(&p).unwrap(),
            Some(t) => std::fs::write(&p, t).unwrap(),
            None => {}
        }
        let ps = p.to_str().unwrap();
        let r = run(&[
            "render",
            "--synthetic",
            "cube:2",
            "--path",
            "compute",
            "--size",
            "8x8",
            "--split-profile",
            ps,
        ]);
        assert_refused(&r, &format!("--split-profile {ps}"), name);
        assert!(r.stderr.contains(says), "{name}: {}", r.stderr);
    }
}

#[test]
fn a_calibration_file_that_cannot_be_written_is_refused_before_the_run() {
    let d = tmp();
    let dir = d.path().to_str().unwrap().to_string();
    let missing = d.path().join("no/such/folder/split.toml");
    // An empty name clap refuses itself, naming the flag.
    for (bad, says) in [
        ("", "a value is required for '--calibrate-split"),
        (dir.as_str(), "a directory"),
        (missing.to_str().unwrap(), "its folder does not exist"),
    ] {
        let r = run(&[
            "bench",
            "--synthetic",
            "cube:2",
            "--sizes",
            "8x8",
            "--calibrate-split",
            bad,
        ]);
        assert_refused(&r, "--calibrate-split", bad);
        assert!(r.stderr.contains(says), "{bad}: {}", r.stderr);
    }
}
