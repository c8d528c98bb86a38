//! `cellproj render --path reference` and `cellproj compare` from the command line.

mod common;
use common::*;

#[test]
fn render_reference_then_compare() {
    let d = tmp();
    let a = d.path().join("a.npy");
    let b = d.path().join("b.npy");
    let r = run(&[
        "render",
        "--synthetic",
        "cube:3",
        "--path",
        "reference",
        "--model",
        "thickness",
        "--size",
        "32x24",
        "--view",
        "20,30",
        "--raw",
        a.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let j: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    assert_eq!(j["path"], "reference");
    assert_eq!(j["size"], serde_json::json!([32, 24]));
    assert!(j["cpu_ms"]["render"].as_f64().unwrap() >= 0.0);
    assert!(
        r.stderr.contains("camera: --eye"),
        "human text goes to stderr with --json"
    );
    let r = run(&[
        "render",
        "--synthetic",
        "cube:3",
        "--path",
        "reference",
        "--model",
        "thickness",
        "--size",
        "32x24",
        "--view",
        "21,30",
        "--raw",
        b.to_str().unwrap(),
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    // The raw file is (H, W, 4) <f4.
    let img = cellproj::image::Image::read_npy(&a).unwrap();
    assert_eq!((img.width, img.height), (32, 24));
    let bytes = std::fs::read(&a).unwrap();
    let header = String::from_utf8_lossy(&bytes[..128]);
    assert!(
        header.contains("'descr': '<f4'") && header.contains("(24, 32, 4"),
        "{header}"
    );
    // Self-comparison is exact; a different view is not.
    let r = run(&[
        "compare",
        a.to_str().unwrap(),
        a.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let m: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    assert_eq!(m["rmse"], 0.0);
    assert_eq!(m["wrong_pixels"], 0);
    assert_eq!(m["pixels"], 32 * 24);
    let heat = d.path().join("heat.png");
    let r = run(&[
        "compare",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "--json",
        "--heatmap",
        heat.to_str().unwrap(),
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let m: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    for key in [
        "rmse",
        "rel_rmse",
        "psnr",
        "max_abs",
        "max_rel",
        "wrong_pixels",
        "pixels",
    ] {
        assert!(m.get(key).is_some(), "missing {key}");
    }
    assert!(m["rmse"].as_f64().unwrap() > 0.0);
    let png = std::fs::read(&heat).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    // Shapes that differ are a clear error.
    let c = d.path().join("c.npy");
    assert_eq!(
        run(&[
            "render",
            "--synthetic",
            "cube:2",
            "--path",
            "reference",
            "--model",
            "thickness",
            "--size",
            "8x8",
            "--raw",
            c.to_str().unwrap()
        ])
        .code,
        0
    );
    let r = run(&["compare", a.to_str().unwrap(), c.to_str().unwrap()]);
    assert_eq!(r.code, 2);
    assert!(r.stderr.contains("shape"), "{}", r.stderr);
    // Not a .npy file.
    let bad = write(d.path(), "bad.npy", "nope");
    let r = run(&["compare", bad.to_str().unwrap(), a.to_str().unwrap()]);
    assert_eq!(r.code, 2);
    assert!(r.stderr.contains("bad.npy"), "{}", r.stderr);
}
