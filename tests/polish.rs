//! Ecosystem polish: ParaView presets as ParaView applies them, a constant field
//! that shows, data named by file name, and OpenEXR out and in.

mod common;
use cellproj::scene::SceneSettings;
use common::*;

/// A preset file in the shape of ParaView's own `ColorMaps.json`: a list of
/// presets, positions in [0, 1], no opacity points.
const PRESETS: &str = r#"[
 {"ColorSpace": "Diverging", "Name": "Cool to Warm", "NanColor": [1, 1, 0],
  "RGBPoints": [0, 0.23, 0.299, 0.754, 0.5, 0.865, 0.865, 0.865, 1, 0.706, 0.016, 0.15]},
 {"ColorSpace": "RGB", "Name": "Black-Body Radiation",
  "RGBPoints": [0, 0, 0, 0, 0.4, 0.9, 0.1, 0.1, 0.8, 0.9, 0.9, 0.1, 1, 1, 1, 1]}
]"#;

fn reference(tf: &str, extra: impl FnOnce(&mut SceneSettings)) -> cellproj::render::RenderOutput {
    let mut s = SceneSettings {
        synthetic: Some("cube:3".into()),
        scalar: Some("lin".into()),
        path: Some("reference".into()),
        size: Some("24x24".into()),
        view: Some([30.0, 20.0]),
        tf: Some(cellproj::scene::TfSetting::Spec(tf.into())),
        ..Default::default()
    };
    extra(&mut s);
    render(s)
}

#[test]
fn paraview_presets_are_rescaled_to_the_data_as_paraview_applies_them() {
    let d = tmp();
    let file = write(d.path(), "ColorMaps.json", PRESETS);
    let f = file.to_str().unwrap();
    // The first preset, stretched over lin's range [0, 6], with ParaView's default
    // opacity ramp: the same image as the equivalent map in data values.
    let out = reference(f, |_| {});
    let notes = out.report.notes.join(" | ");
    assert!(
        notes.contains("2 presets") && notes.contains("'Cool to Warm'"),
        "{notes}"
    );
    assert!(
        notes.contains("rescaled to the data range [0, 6]"),
        "{notes}"
    );
    assert!(notes.contains("default ramp"), "{notes}");
    let same = reference(
        "0,0.23,0.299,0.754,0;3,0.865,0.865,0.865,0.5;6,0.706,0.016,0.15,1",
        |_| {},
    );
    assert_eq!(out.image, same.image, "the preset as ParaView applies it");
    // By name, with a space in it.
    let bb = reference(&format!("{f}:Black-Body Radiation"), |_| {});
    assert_ne!(bb.image, out.image);
    assert!(
        !bb.report.notes.iter().any(|n| n.contains("presets")),
        "{:?}",
        bb.report.notes
    );
    // --tf-range decides when given.
    let ranged = reference(f, |s| s.tf_range = Some([1.0, 2.0]));
    assert!(!ranged
        .report
        .notes
        .iter()
        .any(|n| n.contains("rescaled to the data")));
    let same = reference(
        "1,0.23,0.299,0.754,0;1.5,0.865,0.865,0.865,0.5;2,0.706,0.016,0.15,1",
        |_| {},
    );
    assert_eq!(ranged.image, same.image);
    // A name that is not there: exit 2, listing the names.
    let r = run(&[
        "render",
        "--synthetic",
        "cube:3",
        "--tf",
        &format!("{f}:Viridis"),
        "--size",
        "8x8",
    ]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(
        r.stderr.contains("ColorMaps.json")
            && r.stderr.contains("Cool to Warm, Black-Body Radiation"),
        "{}",
        r.stderr
    );
}

#[test]
fn a_map_saved_from_a_session_keeps_its_data_values() {
    let d = tmp();
    let file = write(
        d.path(),
        "session.json",
        r#"{"Name": "saved", "RGBPoints": [0, 0, 0, 1, 6, 1, 0, 0], "Points": [0, 0, 0.5, 0, 6, 1, 0.5, 0]}"#,
    );
    let out = reference(file.to_str().unwrap(), |_| {});
    assert!(
        out.report
            .notes
            .iter()
            .all(|n| !n.contains("rescaled") && !n.contains("ramp")),
        "{:?}",
        out.report.notes
    );
    let same = reference("0,0,0,1,0;6,1,0,0,1", |_| {});
    assert_eq!(out.image, same.image);
}

#[test]
fn a_constant_field_shows_the_mesh_on_every_path() {
    // cube's scalar `one` is 1 everywhere.
    let mut images = Vec::new();
    for path in ["reference", "legacy", "modern"] {
        let out = render(SceneSettings {
            scalar: Some("one".into()),
            ..synth("cube:3", path, "emission", 32, [30.0, 20.0])
        });
        let notes = out.report.notes.join(" | ");
        assert!(notes.contains("'one' is constant (1)"), "{path}: {notes}");
        assert!(notes.contains("centred on it"), "{path}: {notes}");
        let lit = out.image.data.iter().filter(|p| p[3] > 0.0).count();
        assert!(lit > 300, "{path}: {lit} pixels show the mesh");
        images.push(out.image);
    }
    for (k, img) in images[1..].iter().enumerate() {
        let m = cellproj::metrics::compare(img, &images[0], 'a', 0.05).unwrap();
        assert!(
            m.rel_rmse < 0.05,
            "{}: {}",
            ["legacy", "modern"][k],
            m.rel_rmse
        );
    }
    // A TF range of zero width is centred the same way.
    let out = render(SceneSettings {
        tf_range: Some([3.0, 3.0]),
        scalar: Some("lin".into()),
        ..synth("cube:3", "reference", "emission", 16, [30.0, 20.0])
    });
    assert!(
        out.report
            .notes
            .iter()
            .any(|n| n.contains("--tf-range has zero width")),
        "{:?}",
        out.report.notes
    );
}

#[test]
fn exr_round_trip_and_compare_reads_both() {
    let d = tmp();
    let (exr, npy) = (d.path().join("a.exr"), d.path().join("a.npy"));
    for raw in [&exr, &npy] {
        let r = run(&[
            "render",
            "--synthetic",
            "sphere:6",
            "--path",
            "modern",
            "--size",
            "20x14",
            "--raw",
            raw.to_str().unwrap(),
        ]);
        assert_eq!(r.code, 0, "{}", r.stderr);
    }
    assert_eq!(
        &std::fs::read(&exr).unwrap()[..4],
        &[0x76, 0x2f, 0x31, 0x01],
        "OpenEXR magic"
    );
    let a = cellproj::image::Image::read_raw(&exr).unwrap();
    let b = cellproj::image::Image::read_raw(&npy).unwrap();
    assert_eq!((a.width, a.height), (20, 14));
    assert_eq!(a, b, "32-bit float EXR keeps every value");
    let r = run(&[
        "compare",
        exr.to_str().unwrap(),
        npy.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let j: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    assert_eq!(j["rmse"], 0.0);
    let bad = write(d.path(), "bad.exr", b"not an exr");
    let r = run(&["compare", bad.to_str().unwrap(), npy.to_str().unwrap()]);
    assert_eq!(r.code, 2);
    assert!(
        r.stderr.contains("bad.exr") && r.stderr.contains("OpenEXR"),
        "{}",
        r.stderr
    );
}

#[test]
fn data_is_named_by_its_file_name() {
    let d = tmp();
    let (pts, tets) = cube_tets();
    let p = write(
        d.path(),
        "named.vtk",
        ascii_vtk_tets(&pts, &tets, &lin(&pts)),
    );
    let r = run(&[
        "render",
        "--mesh",
        p.to_str().unwrap(),
        "--path",
        "reference",
        "--size",
        "8x8",
        "--json",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let j: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    assert_eq!(j["mesh"], "named.vtk", "no machine path in reports");
    // The machine is named beside the device, in the JSON and the text.
    assert_host_sane(&j);
    assert_peak_sane(&j);
    let cpu = j["host"]["cpu"].as_str().unwrap();
    assert!(r.stderr.contains(&format!("host: {cpu}")), "{}", r.stderr);
    // --json: stdout is one JSON object, stderr the human text without progress.
    assert!(!r.stderr.contains('\r'), "{:?}", r.stderr);
}
