//! `cellproj view`: the scene in a window, turned with the mouse, its knobs
//! switched with keys, the speed of every pass in the title.
//!
//! One device (a `Session` that also presents to the window), one built path;
//! a frame draws, reads the values back and shows exactly the bytes `render`
//! writes to its PNG (`Image::display_rgb`), so a screenshot is comparable to
//! `render --out`. Turning the camera changes push constants only; a key rebuilds
//! what its knob feeds (`RenderPath::retune`: the sort, the minimum texture, the
//! isosurface table or constants) or, where the records themselves depend on it
//! (path, model, edge fix, record format), the path.

use crate::camera::{Camera, Projection};
use crate::error::{Error, Result};
use crate::gpu::{Presented, WindowHandles};
use crate::knobs::{Integration, LargeTets, Segment, Sort};
use crate::layout::legacy::{EdgeFix, VertexFormat};
use crate::optics::{Isovalue, Model};
use crate::render::{self, Prepared, Retune, Session};
use crate::scene::Scene;
use glam::DVec3;
use std::path::PathBuf;
use std::time::{Duration, Instant};
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, EventLoop};
use winit::keyboard::{Key, NamedKey};
use winit::platform::pump_events::{EventLoopExtPumpEvents, PumpStatus};
use winit::raw_window_handle::{HasDisplayHandle, HasWindowHandle};
use winit::window::{Window, WindowId};

/// The keys, as `h` prints them.
pub const KEYS: &str = "\
mouse: left drag orbits about the target, right drag pans, wheel zooms
j l      turn left / right 15° (azimuth)
i k      turn up / down 15° (elevation)
, .      zoom in / out
p        path: legacy → modern → compute
m        model: thickness → emission → absorption → mip → volume → iso
e        edge fix: off → on → full (legacy)
[  ]     minimum texture: half / double (legacy)
f        records: f32 ↔ i16 (legacy)
g        segment terms: interpolated ↔ gathered (modern, compute's raster part)
a        integration: table ↔ analytic (modern, compute)
t        large tets: raster pass ↔ compute work groups (compute)
s        sort: mpvo → centroid → none (volume)
+  -     isovalue up / down (iso)
r        the exact reference of this view (a still, with a progress bar)
h        these keys
q, Esc   quit";

/// What `view` was asked for besides the scene.
pub struct ViewArgs {
    /// Render this many frames, then stop (scripted use).
    pub frames: Option<usize>,
    /// Save the last frame shown (the swapchain image) as a PNG.
    pub screenshot: Option<PathBuf>,
    /// Keys pressed one per frame after the first (scripted use: `--keys p[`).
    pub keys: String,
}

/// The window's events, gathered while the event loop is pumped.
struct Collector {
    attrs: winit::window::WindowAttributes,
    window: Option<Window>,
    events: Vec<WindowEvent>,
    error: Option<String>,
}

impl ApplicationHandler for Collector {
    fn resumed(&mut self, el: &ActiveEventLoop) {
        if self.window.is_none() {
            match el.create_window(self.attrs.clone()) {
                Ok(w) => self.window = Some(w),
                Err(e) => self.error = Some(e.to_string()),
            }
        }
    }
    fn window_event(&mut self, _el: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        self.events.push(event);
    }
}

fn no_display(why: &str) -> Error {
    Error::usage(format!("no display ({why}); use `cellproj render`"))
}

/// The camera as an orbit about its target: azimuth about +y, elevation, distance.
#[derive(Debug, Clone, Copy)]
struct Orbit {
    target: DVec3,
    dist: f64,
    az: f64,
    el: f64,
    projection: Projection,
}

impl Orbit {
    fn of(c: &Camera) -> Orbit {
        let (e, t) = (DVec3::from_array(c.eye), DVec3::from_array(c.target));
        let d = e - t;
        let dist = d.length().max(1e-300);
        let n = d / dist;
        Orbit {
            target: t,
            dist,
            az: n.x.atan2(n.z),
            el: n.y.clamp(-1.0, 1.0).asin(),
            projection: c.projection,
        }
    }
    fn camera(&self) -> Result<Camera> {
        let (az, el) = (self.az, self.el);
        let dir = DVec3::new(az.sin() * el.cos(), el.sin(), az.cos() * el.cos());
        let up = DVec3::new(-az.sin() * el.sin(), el.cos(), -az.cos() * el.sin());
        Camera::new(
            self.target + dir * self.dist,
            self.target,
            up,
            self.projection,
        )
    }
    /// Zooms by `f` (< 1: closer): the orthographic height, or the distance.
    fn zoom(&mut self, f: f64) {
        match &mut self.projection {
            Projection::Ortho { height } => *height *= f,
            Projection::Perspective { .. } => self.dist *= f,
        }
    }
    /// The world length of one pixel at the target, for panning.
    fn pixel(&self, height: u32) -> f64 {
        match self.projection {
            Projection::Ortho { height: h } => h / height as f64,
            Projection::Perspective { fov_deg } => {
                2.0 * self.dist * (fov_deg.to_radians() * 0.5).tan() / height as f64
            }
        }
    }
}

/// What a key asks for.
enum Change {
    /// Retune the built path in place where it can.
    Retune(Retune),
    /// Build the path anew (the records depend on the knob).
    Rebuild,
    /// Prepare the scene anew (the model decides the scalar and TF) and build.
    Reprepare,
    Reference,
    Help,
    Quit,
    /// Turn the camera: azimuth and elevation (degrees), zoom factor.
    Turn(f64, f64, f64),
    None,
}

/// Applies a key to the scene; says what must be rebuilt.
fn key(scene: &mut Scene, prep: &Prepared, k: &str) -> Change {
    let kn = &mut scene.knobs;
    match k {
        "q" => Change::Quit,
        "h" => Change::Help,
        "r" => Change::Reference,
        // The camera from the keyboard, in the mouse's steps.
        "j" => Change::Turn(-15.0, 0.0, 1.0),
        "l" => Change::Turn(15.0, 0.0, 1.0),
        "i" => Change::Turn(0.0, 15.0, 1.0),
        "k" => Change::Turn(0.0, -15.0, 1.0),
        "," => Change::Turn(0.0, 0.0, 0.8),
        "." => Change::Turn(0.0, 0.0, 1.25),
        "p" => {
            scene.path = crate::paths::next_gpu(scene.path);
            Change::Rebuild
        }
        "m" => {
            let order: Vec<Model> = crate::optics::MODELS.iter().map(|s| s.model).collect();
            let i = order.iter().position(|&m| m == scene.model).unwrap_or(0);
            scene.model = order[(i + 1) % order.len()];
            if scene.model.spec().isosurfaces && scene.isovalues.is_empty() {
                let [lo, hi] = prep.scalar_range;
                scene.isovalues.push(Isovalue {
                    value: 0.5 * (lo + hi),
                    color: [0.9, 0.6, 0.3],
                });
            }
            Change::Reprepare
        }
        "e" => {
            kn.edge_fix = match kn.edge_fix {
                EdgeFix::Off => EdgeFix::On,
                EdgeFix::On => EdgeFix::Full,
                EdgeFix::Full => EdgeFix::Off,
            };
            Change::Rebuild
        }
        "g" => {
            kn.segment = Some(match kn.segment_for(!prep.camera.is_ortho()).0 {
                Segment::Interpolated => Segment::Gathered,
                Segment::Gathered => Segment::Interpolated,
            });
            Change::Rebuild
        }
        "a" => {
            kn.integration = Some(match kn.integration.unwrap_or(Integration::Table) {
                Integration::Table => Integration::Analytic,
                Integration::Analytic => Integration::Table,
            });
            Change::Rebuild
        }
        "t" => {
            kn.large_tets = match kn.large_tets {
                LargeTets::Raster => LargeTets::Group,
                LargeTets::Group => LargeTets::Raster,
            };
            Change::Rebuild
        }
        "f" => {
            kn.vertex_format = match kn.vertex_format {
                VertexFormat::F32 => VertexFormat::I16,
                VertexFormat::I16 => VertexFormat::F32,
            };
            Change::Rebuild
        }
        "[" | "]" => {
            let n = if k == "]" {
                kn.min_texture * 2
            } else {
                kn.min_texture / 2
            };
            kn.min_texture = n.clamp(16, 512);
            Change::Retune(Retune::MinTexture(kn.min_texture))
        }
        "s" => {
            let next = match kn.sort.unwrap_or(Sort::Mpvo) {
                Sort::Mpvo => Sort::Centroid,
                Sort::Centroid => Sort::None,
                Sort::None => Sort::Mpvo,
            };
            kn.sort = Some(next);
            Change::Retune(Retune::Sort(next))
        }
        "+" | "=" | "-" => {
            let [lo, hi] = prep.scalar_range;
            let step = 0.02 * (hi - lo) * if k == "-" { -1.0 } else { 1.0 };
            for iv in &mut scene.isovalues {
                iv.value = (iv.value + step).clamp(lo, hi);
            }
            Change::Retune(Retune::Isovalues)
        }
        _ => Change::None,
    }
}

/// The active configuration, for the title.
fn configuration(scene: &Scene) -> String {
    let k = &scene.knobs;
    let mut s = format!("{} {}", scene.path.name, scene.model.name());
    if scene.path.name == "legacy" {
        s += &format!(
            ", {} records, edge fix {}, min {}³",
            k.vertex_format.name(),
            k.edge_fix.name(),
            k.min_texture
        );
    }
    if scene.path.name != "legacy" {
        s += &format!(
            ", segment {}",
            k.segment.map_or("by the projection", |x| x.name())
        );
        if scene.model.spec().integrates() {
            s += &format!(
                ", integration {}",
                k.integration.unwrap_or(Integration::Table).name()
            );
        }
    }
    if scene.path.name == "compute" {
        s += &format!(", large tets {}", k.large_tets.name());
    }
    if scene.model.needs_order() {
        s += &format!(", sort {}", k.sort.unwrap_or(Sort::Mpvo).name());
    }
    if scene.model.spec().isosurfaces {
        let v: Vec<String> = scene
            .isovalues
            .iter()
            .map(|i| format!("{:.4}", i.value))
            .collect();
        s += &format!(", iso {}", v.join(" "));
    }
    s
}

/// Runs the viewer on `scene` until the window closes (or `frames` are drawn).
pub fn run(mut scene: Scene, args: ViewArgs) -> Result<()> {
    let set = |v: &str| std::env::var_os(v).is_some_and(|x| !x.is_empty());
    if !set("DISPLAY") && !set("WAYLAND_DISPLAY") {
        return Err(no_display("DISPLAY is not set"));
    }
    if args.screenshot.is_some() && args.frames.is_none() {
        return Err(Error::usage("--screenshot needs --frames N"));
    }
    if args.frames == Some(0) {
        return Err(Error::usage("--frames must be at least 1"));
    }
    if !scene.path.gpu {
        return Err(Error::usage(
            "the viewer draws the GPU paths (legacy, modern, compute); `r` shows the reference of a view",
        ));
    }
    let mut prep = render::prepare(&scene)?;
    let mut event_loop = EventLoop::new().map_err(|e| {
        // winit's message starts with its source location; the reason is last.
        let e = e.to_string();
        let reason = e.rsplit(": ").next().unwrap_or(&e).to_string();
        let shown = std::env::var("DISPLAY").unwrap_or_default();
        no_display(&format!("DISPLAY={shown}: {reason}"))
    })?;
    let mut input = Collector {
        attrs: Window::default_attributes()
            .with_title("cellproj")
            .with_inner_size(winit::dpi::PhysicalSize::new(
                scene.width as u32,
                scene.height as u32,
            ))
            .with_resizable(true),
        window: None,
        events: Vec::new(),
        error: None,
    };
    let start = Instant::now();
    while input.window.is_none() {
        if let PumpStatus::Exit(_) =
            event_loop.pump_app_events(Some(Duration::from_millis(10)), &mut input)
        {
            return Err(no_display("the event loop ended"));
        }
        if let Some(e) = input.error.take() {
            return Err(no_display(&e));
        }
        if start.elapsed() > Duration::from_secs(10) {
            return Err(no_display("no window after 10 s"));
        }
    }
    let window = input.window.take().ok_or_else(|| no_display("no window"))?;
    let handles = WindowHandles {
        display: window
            .display_handle()
            .map_err(|e| no_display(&e.to_string()))?
            .as_raw(),
        window: window
            .window_handle()
            .map_err(|e| no_display(&e.to_string()))?
            .as_raw(),
    };
    let result = {
        let session = Session::presenting(scene.knobs.device.clone(), handles);
        let r = frames(
            &session,
            &window,
            &mut event_loop,
            &mut input,
            &mut scene,
            &mut prep,
            &args,
        );
        // Whatever happened, the validation layer has its say.
        r.and_then(|_| session.check_validation())
    };
    drop(window);
    result
}

/// The frame loop: events, then (when something changed) a frame.
#[allow(clippy::too_many_arguments)]
fn frames(
    session: &Session,
    window: &Window,
    event_loop: &mut EventLoop<()>,
    input: &mut Collector,
    scene: &mut Scene,
    prep: &mut Prepared,
    args: &ViewArgs,
) -> Result<()> {
    let gpu = session.gpu()?;
    let size = window.inner_size();
    let mut swap = gpu.create_swapchain(size.width, size.height, None)?;
    // The render size follows the window.
    (scene.width, scene.height) = (swap.width as usize, swap.height as usize);
    let mut camera = prep.camera;
    let mut orbit = Orbit::of(&camera);
    let mut drawn = 0usize;
    let (mut dragging, mut panning) = (false, false);
    let mut last_mouse: Option<(f64, f64)> = None;
    let mut status = String::new();
    let mut still: Option<(Vec<u8>, usize, usize)> = None;
    let mut scripted = args.keys.chars();
    // The settings before the last key, restored when its change cannot be
    // drawn (a path that refuses the model or camera, say): the reason shows in
    // the title and the viewer goes on.
    let mut before: Option<Scene> = None;
    'prepare: loop {
        let prep_now: &Prepared = prep;
        let built = render::build(session, scene, prep_now);
        if before.is_some() && matches!(&built, Err(e) if e.exit_code() == 2) {
            let why = built.err().map(|e| e.to_string()).unwrap_or_default();
            if let Some(b) = before.take() {
                *scene = b;
            }
            status = format!("not drawn ({why}); kept the previous settings");
            *prep = render::prepare(scene)?;
            continue 'prepare;
        }
        let mut path = built?;
        let mut dirty = true;
        loop {
            let timeout = if dirty || args.frames.is_some() {
                Duration::ZERO
            } else {
                Duration::from_millis(50)
            };
            if let PumpStatus::Exit(_) = event_loop.pump_app_events(Some(timeout), input) {
                return Ok(());
            }
            let mut change = Change::None;
            // A scripted key per frame, after the first frame.
            if drawn > 0 {
                if let Some(c) = scripted.next() {
                    before = Some(scene.clone());
                    change = key(scene, prep_now, &c.to_string());
                }
            }
            for ev in input.events.drain(..) {
                match ev {
                    WindowEvent::CloseRequested | WindowEvent::Destroyed => return Ok(()),
                    WindowEvent::Resized(s) if s.width > 0 && s.height > 0 => {
                        swap = gpu.create_swapchain(s.width, s.height, Some(&swap))?;
                        (scene.width, scene.height) = (swap.width as usize, swap.height as usize);
                        before = None;
                        change = Change::Rebuild;
                    }
                    WindowEvent::KeyboardInput { event, .. }
                        if event.state == ElementState::Pressed =>
                    {
                        let k = match &event.logical_key {
                            Key::Named(NamedKey::Escape) => "q".to_string(),
                            Key::Character(c) => c.to_string(),
                            _ => String::new(),
                        };
                        before = Some(scene.clone());
                        change = key(scene, prep_now, &k);
                    }
                    WindowEvent::MouseInput { state, button, .. } => {
                        let down = state == ElementState::Pressed;
                        match button {
                            MouseButton::Left => dragging = down,
                            MouseButton::Right | MouseButton::Middle => panning = down,
                            _ => {}
                        }
                        if !down {
                            last_mouse = None;
                        }
                    }
                    WindowEvent::CursorMoved { position, .. } => {
                        let p = (position.x, position.y);
                        if let (Some(q), true) = (last_mouse, dragging || panning) {
                            let (dx, dy) = (p.0 - q.0, p.1 - q.1);
                            if dragging {
                                orbit.az -= dx * 0.01;
                                orbit.el = (orbit.el + dy * 0.01).clamp(-1.55, 1.55);
                            } else {
                                let f = camera.frame()?;
                                let px = orbit.pixel(swap.height);
                                orbit.target += (-dx * f.u + dy * f.v) * px;
                            }
                            camera = orbit.camera()?;
                            still = None;
                            dirty = true;
                        }
                        last_mouse = Some(p);
                    }
                    WindowEvent::MouseWheel { delta, .. } => {
                        let lines = match delta {
                            MouseScrollDelta::LineDelta(_, y) => y as f64,
                            MouseScrollDelta::PixelDelta(p) => p.y / 40.0,
                        };
                        orbit.zoom(0.9f64.powf(lines));
                        camera = orbit.camera()?;
                        still = None;
                        dirty = true;
                    }
                    WindowEvent::RedrawRequested => dirty = true,
                    _ => {}
                }
            }
            match change {
                Change::Quit => return Ok(()),
                Change::Help => {
                    eprintln!("cellproj view keys:\n{KEYS}");
                    window.set_title("cellproj — keys printed on the terminal (h)");
                }
                Change::Turn(az, el, zoom) => {
                    orbit.az += az.to_radians();
                    orbit.el = (orbit.el + el.to_radians()).clamp(-1.55, 1.55);
                    orbit.zoom(zoom);
                    camera = orbit.camera()?;
                    still = None;
                    dirty = true;
                }
                Change::Retune(r) => {
                    let t = Instant::now();
                    status = match path.retune(scene, prep_now, &r)? {
                        Some(what) => {
                            format!("rebuilt {what}, {:.0} ms", t.elapsed().as_secs_f64() * 1e3)
                        }
                        None => {
                            path = render::build(session, scene, prep_now)?;
                            "rebuilt the path".into()
                        }
                    };
                    dirty = true;
                }
                Change::Rebuild => {
                    let t = Instant::now();
                    drop(path);
                    path = match (render::build(session, scene, prep_now), before.take()) {
                        (Ok(p), _) => {
                            status = format!(
                                "rebuilt the path, {:.0} ms",
                                t.elapsed().as_secs_f64() * 1e3
                            );
                            p
                        }
                        (Err(e), Some(b)) if e.exit_code() == 2 => {
                            *scene = b;
                            status = format!("not drawn ({e}); kept the previous settings");
                            render::build(session, scene, prep_now)?
                        }
                        (Err(e), _) => return Err(e),
                    };
                    still = None;
                    dirty = true;
                }
                Change::Reprepare => match render::prepare(scene) {
                    Ok(p) => {
                        drop(path);
                        *prep = p;
                        status = "rebuilt the scene (model)".into();
                        still = None;
                        continue 'prepare;
                    }
                    Err(e) => match before.take() {
                        Some(b) if e.exit_code() == 2 => {
                            *scene = b;
                            status = format!("not drawn ({e}); kept the previous settings");
                            dirty = true;
                        }
                        _ => return Err(e),
                    },
                },
                Change::Reference => {
                    let mut rs = scene.clone();
                    rs.path = &crate::paths::REFERENCE;
                    window.set_title(
                        "cellproj — the reference of this view (progress on the terminal)",
                    );
                    let mut r = render::build(session, &rs, prep_now)?;
                    let ms = r.draw(&camera)?;
                    let (img, _) = r.read()?;
                    still = Some((img.display_rgb(scene.model).0, img.width, img.height));
                    status = format!("reference still, {ms:.0} ms (move to go back)");
                    dirty = true;
                }
                Change::None => {}
            }
            if !dirty && args.frames.is_none() {
                continue;
            }
            // A frame: draw, read back, show.
            let t = Instant::now();
            let (rgb, w, h, title) = match &still {
                Some((rgb, w, h)) => (rgb.clone(), *w, *h, format!("reference — {status}")),
                None => {
                    let draw_ms = path.draw(&camera)?;
                    let passes = path.frame_passes();
                    let (img, read_ms) = path.read()?;
                    let extra = crate::render::frame_ms_of(&passes);
                    let tets = path.stats().tets as f64;
                    let mut times = format!("draw {draw_ms:.1} ms");
                    for p in &passes {
                        let on = if p.on_gpu { "" } else { " (CPU)" };
                        times += &format!(", {} {:.1} ms{on}", p.name, p.ms);
                    }
                    times += &format!(", readback {read_ms:.1} ms");
                    let rate = tets / ((draw_ms + extra) / 1e3).max(1e-9);
                    let (rgb, _) = img.display_rgb(scene.model);
                    let title = format!(
                        "{} | {times} | {:.2} M tets/s{}",
                        configuration(scene),
                        rate / 1e6,
                        if status.is_empty() {
                            String::new()
                        } else {
                            format!(" | {status}")
                        }
                    );
                    (rgb, img.width, img.height, title)
                }
            };
            if gpu.present(&mut swap, &rgb, w as u32, h as u32)? == Presented::OutOfDate {
                let s = window.inner_size();
                swap = gpu.create_swapchain(s.width, s.height, Some(&swap))?;
                if (swap.width as usize, swap.height as usize) != (scene.width, scene.height) {
                    (scene.width, scene.height) = (swap.width as usize, swap.height as usize);
                    path = render::build(session, scene, prep_now)?;
                }
                continue;
            }
            let fps = 1.0 / t.elapsed().as_secs_f64().max(1e-9);
            let title = format!("cellproj — {fps:.1} fps | {title}");
            window.set_title(&title);
            dirty = false;
            drawn += 1;
            if let Some(n) = args.frames {
                if drawn >= n {
                    // Scripted runs have no one reading the title: print it.
                    eprintln!("title: {title}");
                    if let Some(p) = &args.screenshot {
                        let shot = gpu.read_presented(&swap)?;
                        let meta = [
                            ("cellproj-camera", camera.describe()),
                            ("cellproj-path", scene.path.name.to_string()),
                            ("cellproj-model", scene.model.name().to_string()),
                        ];
                        crate::image::write_png_with_text(
                            p,
                            swap.width as usize,
                            swap.height as usize,
                            &shot,
                            &meta,
                        )?;
                        eprintln!("wrote screenshot to {}", p.display());
                    }
                    return Ok(());
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_orbit_gives_back_the_framing_camera_and_moves_as_asked() {
        let c = Camera::framing([0.0, 0.0, 0.0, 1.0, 2.0, 3.0], Some((30.0, 20.0)));
        let o = Orbit::of(&c);
        let back = o.camera().unwrap();
        for i in 0..3 {
            assert!((back.eye[i] - c.eye[i]).abs() < 1e-12, "{back:?} vs {c:?}");
            assert!((back.up[i] - c.up[i]).abs() < 1e-12);
        }
        // Half a turn of azimuth puts the eye on the other side of the target.
        let mut turned = o;
        turned.az += std::f64::consts::PI;
        let t = turned.camera().unwrap();
        let (e0, e1, tg) = (
            DVec3::from_array(c.eye),
            DVec3::from_array(t.eye),
            DVec3::from_array(c.target),
        );
        assert!(((e0 - tg).dot(e1 - tg) / (e0 - tg).length_squared()) < 0.0);
        // A pixel of pan at the target is the ortho height over the image rows.
        let Projection::Ortho { height } = c.projection else {
            panic!("framing is orthographic")
        };
        assert!((o.pixel(100) - height / 100.0).abs() < 1e-12);
    }
}
