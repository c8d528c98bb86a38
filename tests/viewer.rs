//! `cellproj view` under a real, headless X server (Xvfb, installed by
//! tools/setup.sh): the screenshot of a scene is `render`'s PNG of the same
//! scene and camera, keys switch path, knobs and model live (each screenshot
//! against `render` with the same settings), the reference still, and the clear
//! errors without a display. The validation layer is on for every run.

mod common;
use common::*;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// An Xvfb server on a free display number, stopped when dropped.
struct Xvfb {
    child: Child,
    display: String,
}

impl Xvfb {
    /// Starts Xvfb on a display number it chooses itself (`-displayfd`), so
    /// tests running at once never share one.
    fn start() -> Xvfb {
        use std::io::BufRead;
        let which = Command::new("sh")
            .args(["-c", "command -v Xvfb"])
            .output()
            .expect("sh");
        assert!(
            which.status.success(),
            "Xvfb is not installed: run tools/setup.sh (it installs xvfb and xauth)"
        );
        let mut child = Command::new("Xvfb")
            .args([
                "-displayfd",
                "1",
                "-screen",
                "0",
                "640x480x24",
                "-nolisten",
                "tcp",
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("Xvfb starts");
        let mut line = String::new();
        let out = child.stdout.take().expect("Xvfb's stdout");
        std::io::BufReader::new(out)
            .read_line(&mut line)
            .expect("Xvfb reports its display");
        let num: u32 = line
            .trim()
            .parse()
            .unwrap_or_else(|_| panic!("Xvfb said {line:?}"));
        let socket = format!("/tmp/.X11-unix/X{num}");
        let t = Instant::now();
        while !std::path::Path::new(&socket).exists() && t.elapsed() < Duration::from_secs(10) {
            std::thread::sleep(Duration::from_millis(50));
        }
        Xvfb {
            child,
            display: format!(":{num}"),
        }
    }
}

impl Xvfb {
    /// Runs xdotool on this display; its standard output.
    fn xdo(&self, args: &[&str]) -> String {
        let out = Command::new("timeout")
            .arg("60")
            .arg("xdotool")
            .args(args)
            .env("DISPLAY", &self.display)
            .output()
            .expect("xdotool is installed (tools/setup.sh)");
        String::from_utf8_lossy(&out.stdout).trim().to_string()
    }

    /// The viewer's window, once it is there (at most 60 s: a viewer that
    /// failed to start fails the test, it does not hang it).
    fn viewer_window(&self) -> String {
        let found = self.xdo(&["search", "--sync", "--name", "cellproj"]);
        let win = found.lines().next().unwrap_or_default().to_string();
        assert!(!win.is_empty(), "no viewer window appeared");
        win
    }
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The RGB bytes of a PNG.
fn rgb(path: &std::path::Path) -> (u32, u32, Vec<u8>) {
    let dec = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())),
    ));
    let mut r = dec.read_info().expect("png header");
    let mut buf = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut buf).expect("png data");
    assert_eq!(info.color_type, png::ColorType::Rgb);
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

const SCENE: [&str; 6] = [
    "--synthetic",
    "sphere:8",
    "--size",
    "96x72",
    "--view",
    "30,20",
];

/// `view` with `keys` pressed one per frame, its screenshot; asserts exit 0.
fn view(
    x: &Xvfb,
    dir: &std::path::Path,
    name: &str,
    extra: &[&str],
    keys: &str,
) -> std::path::PathBuf {
    view_titled(x, dir, name, extra, keys).0
}

/// The same, and the last frame's title (printed by scripted runs).
fn view_titled(
    x: &Xvfb,
    dir: &std::path::Path,
    name: &str,
    extra: &[&str],
    keys: &str,
) -> (std::path::PathBuf, String) {
    let shot = dir.join(format!("{name}.png"));
    let frames = (keys.chars().count() + 2).to_string();
    let mut args = vec!["view"];
    args.extend(SCENE);
    args.extend(extra);
    args.extend(["--frames", &frames, "--keys", keys, "--screenshot"]);
    let shot_s = shot.display().to_string();
    args.push(&shot_s);
    let r = run_env(
        &args,
        &[("DISPLAY", &x.display), ("CELLPROJ_VALIDATION", "1")],
    );
    assert_eq!(r.code, 0, "view {extra:?} keys {keys:?}: {}", r.stderr);
    assert!(r.stderr.contains("wrote screenshot"), "{}", r.stderr);
    let title = r
        .stderr
        .lines()
        .find_map(|l| l.strip_prefix("title: "))
        .unwrap_or_default()
        .to_string();
    (shot, title)
}

/// `render`'s PNG of the same scene with `extra` flags.
fn rendered(dir: &std::path::Path, name: &str, extra: &[&str]) -> std::path::PathBuf {
    let out = dir.join(format!("{name}_render.png"));
    let out_s = out.display().to_string();
    let mut args = vec!["render"];
    args.extend(SCENE);
    args.extend(extra);
    args.extend(["--out", &out_s]);
    let r = run_env(&args, &[("CELLPROJ_VALIDATION", "1")]);
    assert_eq!(r.code, 0, "render {extra:?}: {}", r.stderr);
    out
}

fn same_image(a: &std::path::Path, b: &std::path::Path, what: &str) {
    let (wa, ha, pa) = rgb(a);
    let (wb, hb, pb) = rgb(b);
    assert_eq!((wa, ha), (wb, hb), "{what}: sizes");
    let differ = pa.iter().zip(&pb).filter(|(x, y)| x != y).count();
    assert_eq!(differ, 0, "{what}: {differ} bytes differ");
}

#[test]
fn the_viewer_shows_what_render_writes_and_keys_switch_live() {
    let x = Xvfb::start();
    let d = tmp();
    let dir = d.path();
    // The scene as it opens: render's PNG of the same camera, byte for byte.
    let shot = view(&x, dir, "legacy", &[], "");
    same_image(&shot, &rendered(dir, "legacy", &[]), "legacy emission");
    // p: the modern path; ]: the minimum texture doubled (retuned in place).
    same_image(
        &view(&x, dir, "modern", &[], "p"),
        &rendered(dir, "modern", &["--path", "modern"]),
        "key p",
    );
    // p then g: the modern path with its segment terms gathered; p then a: its
    // closed-form integration; p p t: the compute path with its large tets in
    // work groups. Each title names the switch, each frame is render's.
    for (name, keys, says, flags) in [
        (
            "gathered",
            "pg",
            &["modern emission, segment gathered"][..],
            &["--path", "modern", "--segment", "gathered"][..],
        ),
        (
            "analytic",
            "pa",
            &["integration analytic"],
            &["--path", "modern", "--integration", "analytic"],
        ),
        (
            "groups",
            "ppt",
            &["compute emission", "large tets group"],
            &["--path", "compute", "--large-tets", "group"],
        ),
    ] {
        let (shot, title) = view_titled(&x, dir, name, &[], keys);
        assert!(
            says.iter().all(|w| title.contains(w)),
            "keys {keys}: {title}"
        );
        same_image(&shot, &rendered(dir, name, flags), &format!("keys {keys}"));
    }
    same_image(
        &view(&x, dir, "min128", &[], "]"),
        &rendered(dir, "min128", &["--min-texture", "128"]),
        "key ]",
    );
    // m three times: volume (sorted); s: the centroid sort.
    same_image(
        &view(&x, dir, "volume", &[], "mmms"),
        &rendered(dir, "volume", &["--model", "volume", "--sort", "centroid"]),
        "keys mmms",
    );
    // e then f: the full edge fix on i16 records (the path rebuilt).
    same_image(
        &view(&x, dir, "edge", &[], "ef"),
        &rendered(
            dir,
            "edge",
            &["--edge-fix", "full", "--vertex-format", "i16"],
        ),
        "keys ef",
    );
    // l twice: the camera turned 30° in azimuth, as --view 60,20 frames it (the
    // orbit's camera is the framing's to rounding: a few pixels may differ by one).
    let (_, _, a) = rgb(&view(&x, dir, "turned", &[], "ll"));
    let want = dir.join("turned_render.png");
    let r = run_env(
        &[
            "render",
            "--synthetic",
            "sphere:8",
            "--size",
            "96x72",
            "--view",
            "60,20",
            "--out",
            want.to_str().unwrap(),
        ],
        &[("CELLPROJ_VALIDATION", "1")],
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    let (_, _, b) = rgb(&want);
    let off = a
        .iter()
        .zip(&b)
        .filter(|(p, q)| p.abs_diff(**q) > 1)
        .count();
    assert!(off <= 3, "keys ll: {off} bytes off by more than 1");
    let (_, _, c) = rgb(&rendered(dir, "unturned", &[]));
    assert_ne!(a, c, "keys ll turned the camera");
    // r: the exact reference of the view, as a still.
    same_image(
        &view(&x, dir, "reference", &[], "r"),
        &rendered(dir, "reference", &["--path", "reference"]),
        "key r",
    );
}

#[test]
fn the_display_pass_shows_every_model_and_framebuffer_as_render_writes_it() {
    // The window's bytes are computed on the device (glsl/display.comp): for
    // models shown scaled to their maximum and shown as they are, and for each
    // framebuffer format's texels, the screenshot is render's PNG.
    let x = Xvfb::start();
    let d = tmp();
    let dir = d.path();
    for (name, flags) in [
        (
            "thickness16f",
            &[
                "--model",
                "thickness",
                "--path",
                "modern",
                "--framebuffer",
                "rgba16f",
            ][..],
        ),
        (
            "absorption8",
            &["--model", "absorption", "--framebuffer", "rgba8"],
        ),
        ("mip", &["--model", "mip", "--path", "compute"]),
        (
            "iso",
            &["--model", "iso", "--path", "modern", "--iso", "0.5"],
        ),
        (
            "thickness_compute",
            &["--model", "thickness", "--path", "compute"],
        ),
    ] {
        same_image(
            &view(&x, dir, name, flags, ""),
            &rendered(dir, name, flags),
            name,
        );
    }
}

#[test]
fn a_key_the_path_cannot_draw_keeps_the_previous_settings() {
    // Sorted volume on the modern path; p asks for the compute path, which
    // refuses volume: the viewer says so in its title and keeps drawing modern.
    let x = Xvfb::start();
    let d = tmp();
    let dir = d.path();
    let extra = ["--model", "volume", "--path", "modern"];
    let shot = dir.join("kept.png");
    let frames = "3";
    let mut args = vec!["view"];
    args.extend(SCENE);
    args.extend(extra);
    args.extend([
        "--frames",
        frames,
        "--keys",
        "p",
        "--screenshot",
        shot.to_str().unwrap(),
    ]);
    let r = run_env(
        &args,
        &[("DISPLAY", &x.display), ("CELLPROJ_VALIDATION", "1")],
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(
        r.stderr.contains("kept the previous settings") && r.stderr.contains("modern volume"),
        "{}",
        r.stderr
    );
    same_image(&shot, &rendered(dir, "kept", &extra), "kept modern volume");
}

#[test]
fn isovalue_keys_retune_the_surface() {
    let x = Xvfb::start();
    let d = tmp();
    let dir = d.path();
    for path in ["legacy", "modern"] {
        let base = ["--path", path, "--model", "iso", "--iso", "0.5:0.9,0.6,0.3"];
        // + twice: the isovalue up by 2 × 2% of the scalar range.
        let shot = view(&x, dir, &format!("iso_{path}"), &base, "++");
        let scene = cellproj::scene::Scene::resolve(cellproj::scene::SceneSettings {
            synthetic: Some("sphere:8".into()),
            model: Some("iso".into()),
            isovalues: Some(vec![[0.5, 1.0, 1.0, 1.0]]),
            ..Default::default()
        })
        .unwrap();
        let prep = cellproj::render::prepare(&scene).unwrap();
        let [lo, hi] = prep.scalar_range;
        let mut v: f64 = 0.5;
        for _ in 0..2 {
            v = (v + 0.02 * (hi - lo)).clamp(lo, hi);
        }
        let iso = format!("{v:?}:0.9,0.6,0.3");
        let want = rendered(
            dir,
            &format!("iso_{path}"),
            &["--path", path, "--model", "iso", "--iso", &iso],
        );
        same_image(&shot, &want, &format!("{path} iso ++"));
        let before = rendered(dir, &format!("iso0_{path}"), &base);
        let (_, _, a) = rgb(&shot);
        let (_, _, b) = rgb(&before);
        assert_ne!(a, b, "{path}: the surface moved");
    }
}

#[test]
fn the_mouse_orbits_and_the_window_resizes() {
    let x = Xvfb::start();
    let d = tmp();
    let shot = d.path().join("mouse.png");
    let viewer = Command::new(bin())
        .args([
            "view",
            "--synthetic",
            "sphere:8",
            "--size",
            "160x120",
            "--frames",
            "800",
            "--screenshot",
        ])
        .arg(&shot)
        .env("DISPLAY", &x.display)
        .env("CELLPROJ_VALIDATION", "1")
        .stderr(Stdio::piped())
        .spawn()
        .expect("the viewer starts");
    // Wait for the window, then resize it and drag across it with the left button.
    let win = x.viewer_window();
    x.xdo(&["windowsize", &win, "200", "150"]);
    std::thread::sleep(Duration::from_millis(300));
    x.xdo(&["mousemove", "--window", &win, "80", "60", "mousedown", "1"]);
    x.xdo(&["mousemove", "--window", &win, "130", "75", "mouseup", "1"]);
    let out = viewer.wait_with_output().expect("the viewer ends");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    // The screenshot has the window's new size, and the camera turned.
    let (w, h, turned) = rgb(&shot);
    assert_eq!((w, h), (200, 150), "{stderr}");
    let still = d.path().join("still.png");
    let r = run_env(
        &[
            "render",
            "--synthetic",
            "sphere:8",
            "--size",
            "200x150",
            "--out",
            still.to_str().unwrap(),
        ],
        &[],
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert_ne!(turned, rgb(&still).2, "the drag orbited the camera");
}

#[test]
fn quitting_ends_the_viewer_cleanly() {
    let x = Xvfb::start();
    // No --frames: it runs until told; q (and the window's close) end it with
    // exit 0 and a quiet validation layer.
    let mut viewer = Command::new(bin())
        .args(["view", "--synthetic", "cube:3", "--size", "64x48"])
        .env("DISPLAY", &x.display)
        .env("CELLPROJ_VALIDATION", "1")
        .stderr(Stdio::piped())
        .spawn()
        .expect("the viewer starts");
    let win = x.viewer_window();
    x.xdo(&["windowfocus", &win]);
    x.xdo(&["key", "q"]);
    let t = Instant::now();
    while viewer.try_wait().expect("wait").is_none() {
        assert!(
            t.elapsed() < Duration::from_secs(30),
            "q did not end the viewer"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let out = viewer.wait_with_output().expect("output");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn without_a_display_the_viewer_says_so() {
    let r = run_env(
        &["view", "--synthetic", "cube:2", "--frames", "1"],
        &[("DISPLAY", ""), ("WAYLAND_DISPLAY", "")],
    );
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(
        r.stderr.contains("no display") && r.stderr.contains("cellproj render"),
        "{}",
        r.stderr
    );
    assert!(!r.stderr.contains("panicked"), "{}", r.stderr);
    // A display that is not there: the same clear error.
    let r = run_env(
        &["view", "--synthetic", "cube:2", "--frames", "1"],
        &[("DISPLAY", ":9999")],
    );
    assert_refused(&r, "no display", "DISPLAY=:9999");
    // --screenshot needs --frames.
    let r = run_env(
        &["view", "--synthetic", "cube:2", "--screenshot", "x.png"],
        &[("DISPLAY", ":9999")],
    );
    assert_refused(&r, "--frames", "--screenshot without --frames");
}

/// `view --target-error` starts with the configuration the dial chose, as its
/// note says: the screenshot is render's PNG with the chosen flags.
#[test]
fn the_viewer_starts_with_the_configuration_the_dial_chose() {
    let x = Xvfb::start();
    let d = tmp();
    let dir = d.path();
    let shot = dir.join("dial.png");
    let shot_s = shot.display().to_string();
    let mut args = vec!["view"];
    args.extend(SCENE);
    args.extend(["--path", "auto", "--target-error", "1e-2"]);
    args.extend(["--frames", "2", "--screenshot", &shot_s]);
    let r = run_env(
        &args,
        &[("DISPLAY", &x.display), ("CELLPROJ_VALIDATION", "1")],
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    let note = r
        .stderr
        .lines()
        .find(|l| l.starts_with("--target-error 0.01: chose"))
        .unwrap_or_else(|| panic!("no choice in: {}", r.stderr));
    let flags = note
        .split_once("' (")
        .and_then(|(_, rest)| rest.split_once(')'))
        .map(|(f, _)| f)
        .unwrap_or_else(|| panic!("no flags in: {note}"));
    let chosen: Vec<&str> = flags.split_whitespace().collect();
    assert!(chosen.contains(&"--path"), "{note}");
    same_image(&shot, &rendered(dir, "dial", &chosen), note);
}
