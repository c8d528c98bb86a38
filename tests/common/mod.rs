//! Helpers shared by the integration tests: writers for small mesh files in every
//! supported format, and a runner for the `cellproj` binary.
#![allow(dead_code)]

pub mod formats;
pub mod harness;
#[allow(unused_imports)]
pub use formats::*;

use std::path::{Path, PathBuf};
use std::process::Command;

pub fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_cellproj")
}

pub struct Run {
    pub code: i32,
    pub stdout: String,
    pub stderr: String,
}

pub fn run(args: &[&str]) -> Run {
    run_env(args, &[])
}

/// Runs the binary (validation on) with extra environment variables.
pub fn run_env(args: &[&str], env: &[(&str, &str)]) -> Run {
    let out = Command::new(bin())
        .args(args)
        .env("CELLPROJ_VALIDATION", "1")
        .envs(env.iter().copied())
        .output()
        .expect("run cellproj");
    Run {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// Asserts that `run` was refused as bad input: exit 2, its message saying `says`.
pub fn assert_refused(r: &Run, says: &str, what: &str) {
    assert_eq!(r.code, 2, "{what}: {}", r.stderr);
    assert!(r.stderr.contains(says), "{what}: {}", r.stderr);
}

/// Asserts that a modern render of cube:2 refuses each of `bads` for the named
/// knob `flag`, exit 2 naming the flag and the value (`--flag 'bad'`).
pub fn assert_knob_refuses(flag: &str, bads: &[&str]) {
    for bad in bads {
        let r = run(&[
            "render",
            "--synthetic",
            "cube:2",
            "--path",
            "modern",
            "--size",
            "8x8",
            flag,
            bad,
        ]);
        assert_refused(&r, &format!("{flag} '{bad}'"), bad);
    }
}

/// Relative RMSE of the colour channels (RGB) of `a` against `b`.
pub fn rel_rmse_rgb(a: &cellproj::image::Image, b: &cellproj::image::Image) -> f64 {
    let (mut se, mut ss) = (0.0, 0.0);
    for (p, q) in a.data.iter().zip(&b.data) {
        for c in 0..3 {
            se += (p[c] as f64 - q[c] as f64).powi(2);
            ss += (q[c] as f64).powi(2);
        }
    }
    (se / ss.max(1e-300)).sqrt()
}

pub fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().expect("tempdir")
}

pub fn write(dir: &Path, name: &str, data: impl AsRef<[u8]>) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, data).expect("write test file");
    p
}

/// JSON of `cellproj info --json` for a file.
pub fn info_json(path: &Path, extra: &[&str]) -> serde_json::Value {
    let p = path.to_str().expect("utf-8 path");
    let mut args = vec!["info", p];
    args.extend_from_slice(extra);
    args.push("--json");
    let r = run(&args);
    assert_eq!(r.code, 0, "info failed: {}", r.stderr);
    serde_json::from_str(&r.stdout).expect("info json")
}

/// The chord `[t0, t1]` (t ≥ 0) of the ray `o + t·d` through the box `[lo, hi]`.
pub fn box_chord(
    o: glam::DVec3,
    d: glam::DVec3,
    lo: glam::DVec3,
    hi: glam::DVec3,
) -> Option<(f64, f64)> {
    let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
    for a in 0..3 {
        if d[a].abs() < 1e-300 {
            if o[a] < lo[a] || o[a] > hi[a] {
                return None;
            }
            continue;
        }
        let (u, v) = ((lo[a] - o[a]) / d[a], (hi[a] - o[a]) / d[a]);
        t0 = t0.max(u.min(v));
        t1 = t1.min(u.max(v));
    }
    (t1 > t0).then_some((t0, t1))
}

/// The closed-form thickness image of the box `[lo, hi]` for a camera:
/// the chord of each pixel's ray.
pub fn box_thickness(
    cam: &cellproj::camera::Camera,
    w: usize,
    h: usize,
    lo: glam::DVec3,
    hi: glam::DVec3,
) -> Vec<f64> {
    let f = cam.view(w, h).unwrap();
    (0..w * h)
        .map(|k| {
            let (o, d) = f.ray(k % w, k / w);
            box_chord(o, d, lo, hi).map(|(a, b)| b - a).unwrap_or(0.0)
        })
        .collect()
}

/// The closed-form thickness image of the unit cube for a camera.
pub fn cube_thickness(cam: &cellproj::camera::Camera, w: usize, h: usize) -> Vec<f64> {
    box_thickness(cam, w, h, glam::DVec3::ZERO, glam::DVec3::ONE)
}

/// Renders through the library with the validation layer on (any message is an error).
pub fn render(settings: cellproj::scene::SceneSettings) -> cellproj::render::RenderOutput {
    std::env::set_var("CELLPROJ_VALIDATION", "1");
    let scene = cellproj::scene::Scene::resolve(settings).expect("scene");
    let out = cellproj::render::render(&scene).unwrap_or_else(|e| panic!("render failed: {e}"));
    if out.report.path != "reference" && validation_layer_installed() {
        assert!(
            out.report.validation,
            "the validation layer must be on in tests"
        );
    }
    out
}

pub fn validation_layer_installed() -> bool {
    [
        "/usr/share/vulkan/explicit_layer.d/VkLayer_khronos_validation.json",
        "/usr/local/share/vulkan/explicit_layer.d/VkLayer_khronos_validation.json",
    ]
    .iter()
    .any(|p| std::path::Path::new(p).exists())
}

/// Settings for a synthetic scene rendered at `size` from the default camera turned by `view`.
pub fn synth(
    name: &str,
    path: &str,
    model: &str,
    size: usize,
    view: [f64; 2],
) -> cellproj::scene::SceneSettings {
    cellproj::scene::SceneSettings {
        synthetic: Some(name.into()),
        path: Some(path.into()),
        model: Some(model.into()),
        size: Some(format!("{size}x{size}")),
        view: Some(view),
        ..Default::default()
    }
}

/// Relative errors of `img` channel 0 against `truth` over pixels whose truth is
/// at least `frac` of the maximum: (median, max).
pub fn rel_errors(img: &cellproj::image::Image, truth: &[f64], frac: f64) -> (f64, f64) {
    let tmax = truth.iter().copied().fold(0.0, f64::max);
    let mut e: Vec<f64> = truth
        .iter()
        .enumerate()
        .filter(|(_, &t)| t >= frac * tmax && t > 0.0)
        .map(|(i, &t)| (img.data[i][0] as f64 - t).abs() / t)
        .collect();
    e.sort_by(f64::total_cmp);
    (e[e.len() / 2], *e.last().unwrap())
}

/// Pixels whose error exceeds `tol` × the truth's maximum.
pub fn wrong_pixels(
    img: &cellproj::image::Image,
    truth: &[f64],
    tol: f64,
    keep: impl Fn(usize) -> bool,
) -> usize {
    let tmax = truth.iter().copied().fold(0.0, f64::max);
    truth
        .iter()
        .enumerate()
        .filter(|&(i, &t)| keep(i) && (img.data[i][0] as f64 - t).abs() > tol * tmax)
        .count()
}

/// The paper's Bluntfin grid and solution in `../shared/data`, when present.
/// Under CI (`CI` set, and CI has the data) a missing file fails the test
/// loudly; elsewhere the test says it is skipped.
pub fn bluntfin() -> Option<(PathBuf, PathBuf)> {
    let g = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/bluntfinxyz.bin");
    let q = g.with_file_name("bluntfinq.bin");
    if g.exists() && q.exists() {
        return Some((g, q));
    }
    if std::env::var_os("CI").is_some() {
        panic!(
            "CI runs with ../shared/data, but {} or {} is missing",
            g.display(),
            q.display()
        );
    }
    eprintln!("skipping: no Bluntfin data at {}", g.display());
    None
}

/// `v` (a render report or a bench row) states the process's peak resident
/// memory: more than the megabyte any process holds, less than the machine has.
#[allow(dead_code)]
pub fn assert_peak_sane(v: &serde_json::Value) {
    let peak = v["peak_rss_bytes"].as_u64().expect("peak_rss_bytes");
    let memory = v["host"]["memory_bytes"]
        .as_u64()
        .expect("host.memory_bytes");
    assert!(
        peak > 1 << 20 && peak < memory,
        "peak_rss_bytes {peak} in {v}"
    );
}

/// Checks a JSON `host` object (GUIDE §7): the processor named, this process's logical
/// processors, SIMD features from the known list, the memory and the kernel.
#[allow(dead_code)]
pub fn assert_host_sane(v: &serde_json::Value) {
    let host = &v["host"];
    let text = |k: &str| host[k].as_str().unwrap_or_default().to_string();
    assert!(!text("cpu").is_empty(), "host.cpu in {v}");
    assert!(!text("kernel").is_empty(), "host.kernel in {v}");
    let cores = host["cores"].as_u64().expect("host.cores");
    assert_eq!(
        cores as usize,
        std::thread::available_parallelism().unwrap().get(),
        "{host}"
    );
    let memory = host["memory_bytes"].as_u64().expect("host.memory_bytes");
    assert!(memory > 256 << 20, "{host}");
    let isa: Vec<&str> = host["isa"]
        .as_array()
        .expect("host.isa")
        .iter()
        .map(|x| x.as_str().unwrap())
        .collect();
    if cfg!(target_arch = "x86_64") {
        // Every x86-64 processor that runs lavapipe's AVX code has SSE4.2.
        assert!(isa.contains(&"sse4.2"), "{host}");
    }
    assert_eq!(
        isa.contains(&"avx2"),
        std::fs::read_to_string("/proc/cpuinfo")
            .unwrap_or_default()
            .split_whitespace()
            .any(|f| f == "avx2"),
        "{host}"
    );
}
