//! Meshes past the device's buffer limits (issue 32): `CELLPROJ_LIMITS` lowers
//! maxStorageBufferRange and maxMemoryAllocationSize so that a small mesh splits
//! into many chunks and buffers, as a large one does on a real device. The
//! image must not change, on every path and model; what splitting cannot meet
//! is refused up front naming the bytes and the limit.

mod common;
use common::*;

/// 64 KiB bindings (1024 cells' planes) and 1 MiB allocations: sphere:10's
/// 6000 cells take 6 to 24 chunks and several buffers.
const TINY: &str = "storage-range=65536,allocation=1048576";

fn render_raw(
    dir: &std::path::Path,
    name: &str,
    args: &[&str],
    limits: Option<&str>,
) -> (Vec<u8>, String) {
    // The report (stdout) and the image.
    let p = dir.join(name);
    let mut a = vec!["render", "--synthetic", "sphere:10", "--size", "48x48"];
    a.extend(args);
    a.extend(["--raw", p.to_str().unwrap()]);
    let env: Vec<(&str, &str)> = limits
        .map(|l| vec![("CELLPROJ_LIMITS", l)])
        .unwrap_or_default();
    let r = run_env(&a, &env);
    assert_eq!(r.code, 0, "{args:?} {limits:?}: {}", r.stderr);
    (std::fs::read(p).unwrap(), r.stdout)
}

/// Renders `args` whole and under the tiny limits: the report must say `says`
/// (how the data was split) and the image must be the same bytes.
fn assert_split_says_and_unchanged(args: &[&str], says: &str) {
    let d = tmp();
    let (whole, _) = render_raw(d.path(), "whole.npy", args, None);
    let (split, said) = render_raw(d.path(), "split.npy", args, Some(TINY));
    assert!(
        said.contains(says),
        "{args:?}: not reported ({says}): {said}"
    );
    assert!(whole == split, "{args:?}: splitting changed the image");
}

fn assert_split_unchanged(args: &[&str]) {
    assert_split_says_and_unchanged(args, "chunks of");
}

/// A 16² render of sphere:10 with `args` under `limits`.
fn small(args: &[&str], limits: &str) -> Run {
    let mut a = vec!["render", "--synthetic", "sphere:10", "--size", "16x16"];
    a.extend(args);
    run_env(&a, &[("CELLPROJ_LIMITS", limits)])
}

const INSIDE: [&str; 10] = [
    "--eye",
    "0.1,0.05,0.2",
    "--target",
    "0,0,0",
    "--up",
    "0,1,0",
    "--fov",
    "70",
    "--clip",
    "1,0.2,0,0.1",
];

#[test]
fn the_modern_path_split_draws_the_same_image_for_every_unsorted_model() {
    for args in [
        &["--path", "modern", "--model", "emission", "--view", "30,20"][..],
        &[
            "--path",
            "modern",
            "--model",
            "thickness",
            "--view",
            "30,20",
            "--segment",
            "gathered",
        ],
        &["--path", "modern", "--model", "mip", "--view", "200,-30"],
        &[
            "--path", "modern", "--model", "iso", "--iso", "0.5", "--view", "30,20",
        ],
        &[
            "--path",
            "modern",
            "--model",
            "absorption",
            "--hull-corners",
            "vertex",
        ],
    ] {
        assert_split_unchanged(args);
    }
    // Perspective from inside the mesh, a clip plane: the near pass over the chunks.
    let mut inside = vec!["--path", "modern", "--model", "absorption"];
    inside.extend(INSIDE);
    assert_split_unchanged(&inside);
}

#[test]
fn the_compute_path_split_draws_the_same_image_for_every_model_it_sums() {
    for args in [
        &[
            "--path", "compute", "--model", "emission", "--view", "30,20",
        ][..],
        &[
            "--path",
            "compute",
            "--model",
            "absorption",
            "--view",
            "30,20",
        ],
        &[
            "--path",
            "compute",
            "--model",
            "thickness",
            "--view",
            "200,-30",
        ],
        &["--path", "compute", "--model", "mip", "--view", "30,20"],
    ] {
        assert_split_unchanged(args);
    }
}

#[test]
fn the_legacy_records_split_draw_the_same_image_in_mesh_and_visibility_order() {
    // Chunks of whole tets in buffers of their own; sorted volume draws its
    // order run by run, each run from its chunk's arrays.
    for args in [
        &["--path", "legacy", "--model", "emission", "--view", "30,20"][..],
        &["--path", "legacy", "--model", "iso", "--iso", "0.5"],
        &[
            "--path",
            "legacy",
            "--model",
            "thickness",
            "--vertex-format",
            "i16",
            "--depth-cue",
            "0.5",
        ],
        &["--path", "legacy", "--model", "volume", "--view", "30,20"],
        &[
            "--path",
            "legacy",
            "--model",
            "volume",
            "--sort",
            "centroid",
            "--depth-cue",
            "0.3",
        ],
    ] {
        assert_split_unchanged(args);
    }
}

#[test]
fn passes_that_read_any_cell_read_every_chunk_by_address_and_draw_the_same_image() {
    // Sorted volume draws its cells in the visibility order, across the chunks;
    // the compute path's isosurface resolve reads the nearest hit's cell.
    let mut inside = vec!["--path", "modern", "--model", "volume"];
    inside.extend(INSIDE);
    for args in [
        &["--path", "modern", "--model", "volume", "--view", "30,20"][..],
        &[
            "--path",
            "modern",
            "--model",
            "volume",
            "--integration",
            "analytic",
            "--sort",
            "centroid",
        ],
        &inside,
        &[
            "--path", "compute", "--model", "iso", "--iso", "0.5", "--view", "30,20",
        ],
    ] {
        assert_split_says_and_unchanged(args, "read by their device addresses");
    }
}

#[test]
fn what_splitting_cannot_meet_is_refused_naming_bytes_and_limit() {
    // The points are bound whole by every chunk: a binding too small for them.
    let r = small(&["--path", "modern"], "storage-range=4096");
    assert_refused(&r, "maxStorageBufferRange", "points past one binding");
    assert!(r.stderr.contains("the points needs"), "{}", r.stderr);
    // The device sort reads one binding of the cells: asked for past one, it says so.
    let sorted = [
        "--model",
        "volume",
        "--sort",
        "centroid",
        "--sort-device",
        "gpu",
    ];
    let r = small(&[&["--path", "modern"][..], &sorted].concat(), TINY);
    assert_refused(&r, "--sort-device", "the device sort across chunks");
    // What no split meets, the device's memory, is refused before any upload,
    // naming the bytes, the limit and the flags to change.
    for path in [
        &["--path", "legacy"][..],
        &["--path", "modern"],
        &["--path", "compute"],
    ] {
        let r = small(path, "heap=100000");
        assert_refused(&r, "memoryHeapSize is 100000", "past the heap");
        assert!(
            r.stderr.contains("needs") && r.stderr.contains("--vertex-format i16"),
            "{}",
            r.stderr
        );
    }
    // A value of the setting it cannot read names it.
    for bad in [
        "storage-range=abc",
        "allocation=12",
        "bogus=4096",
        "storage-range",
        "heap=-5",
    ] {
        let r = run_env(
            &["render", "--synthetic", "cube:2", "--size", "8x8"],
            &[("CELLPROJ_LIMITS", bad)],
        );
        assert_refused(&r, "CELLPROJ_LIMITS", bad);
    }
}

#[test]
fn the_first_touch_of_the_device_memory_is_timed_apart_from_the_layout() {
    // lavapipe's device memory is the host's: its fresh pages are backed before
    // the layout writes them, and that time is its own stage, on both layouts;
    // a sorted scene's kept rooms are touched in it too, not in its set-up.
    for (path, model) in [
        ("modern", "emission"),
        ("legacy", "emission"),
        ("modern", "volume"),
        ("legacy", "volume"),
    ] {
        let r = run(&[
            "render",
            "--synthetic",
            "sphere:10",
            "--size",
            "16x16",
            "--path",
            path,
            "--model",
            model,
            "--json",
        ]);
        assert_eq!(r.code, 0, "{path} {model}: {}", r.stderr);
        let j: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
        let cpu = &j["cpu_ms"];
        let (layout, touch) = (cpu["layout"].as_f64(), cpu["first_touch"].as_f64());
        assert!(layout.is_some_and(|l| l > 0.0), "{path} {model}: {cpu}");
        assert!(touch.is_some_and(|t| t > 0.0), "{path} {model}: {cpu}");
        let faces = cpu["faces"].as_f64();
        assert_eq!(faces.is_some(), model == "volume", "{path} {model}: {cpu}");
        assert!(faces.is_none_or(|f| f > 0.0), "{path} {model}: {cpu}");
    }
}

#[test]
fn reading_times_its_adjacency_and_its_first_touch_apart() {
    // The first touch of the mesh's own arrays (the synthetic grid's, the
    // adjacency's) is timed apart from reading, and the adjacency is a part
    // of reading; the reference path takes no device memory to touch.
    let r = run(&[
        "render",
        "--synthetic",
        "sphere:10",
        "--size",
        "8x8",
        "--path",
        "reference",
        "--json",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let j: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    let cpu = &j["cpu_ms"];
    let ms = |k: &str| cpu[k].as_f64().unwrap_or(-1.0);
    assert!(ms("load_first_touch") > 0.0, "{cpu}");
    assert!(cpu.get("first_touch").is_none(), "no device memory: {cpu}");
    assert!(
        ms("adjacency") > 0.0 && ms("adjacency") < ms("load"),
        "{cpu}"
    );
}
