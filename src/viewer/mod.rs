//! `cellproj view`: the scene in a window, turned with the mouse, its knobs
//! switched with keys, the speed of every pass in the title.
//!
//! One device (a `Session` that also presents to the window), one built path;
//! a frame draws, and its display pass (`display.rs`) turns its values into
//! exactly the bytes `render` writes to its PNG (`Image::display_rgb`) on the
//! device and presents them — nothing read back, nothing uploaded, two frames
//! in flight — so a screenshot is comparable to `render --out`. Turning the camera changes push constants only; a key rebuilds
//! what its knob feeds (`RenderPath::retune`: the sort, the minimum texture, the
//! isosurface table or constants) or, where the records themselves depend on it
//! (path, model, edge fix, record format), the path.

use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::gpu::{Presented, WindowHandles};
use crate::render::{self, Prepared, Session};
use crate::scene::Scene;
use std::path::PathBuf;
use std::time::{Duration, Instant};
use winit::application::ApplicationHandler;
use winit::event::{ElementState, WindowEvent};
use winit::event_loop::{ActiveEventLoop, EventLoop};
use winit::platform::pump_events::{EventLoopExtPumpEvents, PumpStatus};
use winit::raw_window_handle::{HasDisplayHandle, HasWindowHandle};
use winit::window::{Window, WindowId};

mod display;
mod input;
pub use input::keys_help;
use input::{configuration, key, key_name, Change, Mouse, Orbit};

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

/// An image as shown: 8-bit RGB, width, height.
type Shown = (Vec<u8>, usize, usize);

/// The reference's image of this view, as shown, and the ms it took.
fn reference_still(
    session: &Session,
    scene: &Scene,
    prep: &Prepared,
    camera: &Camera,
) -> Result<(Shown, f64)> {
    let mut rs = scene.clone();
    rs.path = &crate::paths::REFERENCE;
    let mut r = render::build(session, &rs, prep)?;
    let ms = r.draw(camera)?;
    let (img, _) = r.read()?;
    Ok(((img.display_rgb(scene.model).0, img.width, img.height), ms))
}

/// The title of a frame the path finished in `draw_ms`: the configuration,
/// each pass's ms, tets/s, the status.
fn frame_title(
    path: &dyn crate::render::RenderPath,
    scene: &Scene,
    draw_ms: f64,
    status: &str,
) -> String {
    let passes = path.frame_passes();
    let extra = crate::render::frame_ms_of(&passes);
    let tets = path.stats().tets as f64;
    let mut times = format!("draw {draw_ms:.1} ms");
    for p in &passes {
        let on = if p.on_gpu { "" } else { " (CPU)" };
        times += &format!(", {} {:.1} ms{on}", p.name, p.ms);
    }
    let rate = tets / ((draw_ms + extra) / 1e3).max(1e-9);
    let status = if status.is_empty() {
        String::new()
    } else {
        format!(" | {status}")
    };
    format!(
        "{} | {times} | {:.2} M tets/s{status}",
        configuration(scene),
        rate / 1e6
    )
}

/// Presented frames the title's fps is counted over, at most.
const FPS_WINDOW: usize = 16;

/// The presented image, read back once, as a PNG with the view's camera, path
/// and model in its text chunks.
fn screenshot(
    gpu: &crate::gpu::Gpu,
    swap: &crate::gpu::Swapchain,
    p: &std::path::Path,
    camera: &Camera,
    scene: &Scene,
) -> Result<()> {
    let shot = gpu.read_presented(swap)?;
    let meta = [
        ("cellproj-camera", camera.describe()),
        ("cellproj-path", scene.path.name.to_string()),
        ("cellproj-model", scene.model.name().to_string()),
    ];
    let (w, h) = (swap.width as usize, swap.height as usize);
    crate::image::write_png_with_text(p, w, h, &shot, &meta)?;
    eprintln!("wrote screenshot to {}", p.display());
    Ok(())
}

/// The built path the frames draw with.
type Built<'p> = Box<dyn render::RenderPath + 'p>;

/// What the frame loop does next.
enum Flow {
    /// Go on with the built path.
    Go,
    /// Build the path anew (the records depend on the change).
    Rebuild,
    /// Build the path anew for the scene prepared anew (the model changed).
    Reprepare(Box<Prepared>),
    /// The window closed, or the scripted frames are drawn.
    Done,
}

/// The frame loop's state: the window's swapchain, the camera and the orbit the
/// mouse turns, the frames shown, the title's status, a reference still, the
/// scripted keys, and the settings before the last key, restored when its change
/// cannot be drawn (a path that refuses the model or camera, say): the reason
/// shows in the title and the viewer goes on.
struct Viewing<'a> {
    session: &'a Session,
    window: &'a Window,
    args: &'a ViewArgs,
    swap: crate::gpu::Swapchain,
    camera: Camera,
    orbit: Orbit,
    drawn: usize,
    mouse: Mouse,
    status: String,
    still: Option<Shown>,
    scripted: std::str::Chars<'a>,
    before: Option<Scene>,
    /// Whether the window needs a frame.
    dirty: bool,
    display: display::DisplayPass,
    /// Frames of the path submitted and not yet finished.
    in_flight: usize,
    /// The last finished frame's title.
    frame_title: String,
    /// When the last frames were presented (the title's fps).
    presents: std::collections::VecDeque<Instant>,
    title: String,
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
    let swap = gpu.create_swapchain(size.width, size.height, None)?;
    // The render size follows the window.
    (scene.width, scene.height) = (swap.width as usize, swap.height as usize);
    let mut v = Viewing {
        session,
        window,
        args,
        swap,
        camera: prep.camera,
        orbit: Orbit::of(&prep.camera),
        drawn: 0,
        mouse: Mouse::default(),
        status: String::new(),
        still: None,
        scripted: args.keys.chars(),
        before: None,
        dirty: true,
        display: display::DisplayPass::new()?,
        in_flight: 0,
        frame_title: String::new(),
        presents: Default::default(),
        title: String::new(),
    };
    loop {
        let next = {
            let prep_now: &Prepared = prep;
            match v.build(scene, prep_now)? {
                Some(path) => v.run(path, event_loop, input, scene, prep_now)?,
                None => Flow::Reprepare(Box::new(render::prepare(scene)?)),
            }
        };
        match next {
            Flow::Reprepare(p) => *prep = *p,
            Flow::Go | Flow::Rebuild | Flow::Done => return Ok(()),
        }
    }
}

impl<'a> Viewing<'a> {
    /// The scene's path, or `None` where the last key's change cannot be drawn:
    /// the settings before it are restored (the scene then needs preparing anew).
    fn build<'p>(&mut self, scene: &mut Scene, prep: &'p Prepared) -> Result<Option<Built<'p>>>
    where
        'a: 'p,
    {
        let built = render::build(self.session, scene, prep);
        if self.before.is_some() && matches!(&built, Err(e) if e.exit_code() == 2) {
            let why = built.err().map(|e| e.to_string()).unwrap_or_default();
            if let Some(b) = self.before.take() {
                *scene = b;
            }
            self.status = format!("not drawn ({why}); kept the previous settings");
            return Ok(None);
        }
        built.map(Some)
    }

    /// The frames of one built path, until the model changes or the loop ends.
    fn run<'p>(
        &mut self,
        mut path: Built<'p>,
        event_loop: &mut EventLoop<()>,
        input: &mut Collector,
        scene: &mut Scene,
        prep: &'p Prepared,
    ) -> Result<Flow>
    where
        'a: 'p,
    {
        self.dirty = true;
        loop {
            let timeout = if self.dirty || self.args.frames.is_some() {
                Duration::ZERO
            } else {
                Duration::from_millis(50)
            };
            if let PumpStatus::Exit(_) = event_loop.pump_app_events(Some(timeout), input) {
                return Ok(Flow::Done);
            }
            let Some(change) = self.events(input, scene, prep)? else {
                return Ok(Flow::Done);
            };
            if !matches!(change, Change::None | Change::Turn(..) | Change::Help) {
                // What the change rebuilds is not in use by a frame in flight.
                self.settle(path.as_mut(), scene)?;
                self.display.forget();
            }
            match self.apply(change, &mut path, scene, prep)? {
                Flow::Go => {}
                Flow::Rebuild => {
                    // The old path's memory goes before the new one's is taken.
                    drop(path);
                    path = self.rebuild(scene, prep)?;
                }
                flow @ (Flow::Done | Flow::Reprepare(_)) => return Ok(flow),
            }
            if !self.dirty && self.args.frames.is_none() {
                // Idle: the frames in flight finish, the title shows the last.
                if self.in_flight > 0 {
                    self.settle(path.as_mut(), scene)?;
                    self.set_title();
                }
                continue;
            }
            if let Flow::Done = self.show(&mut path, scene, prep)? {
                return Ok(Flow::Done);
            }
        }
    }

    /// The change asked since the last frame: a scripted key (one a frame, after
    /// the first), the window's keys, its resizing and the mouse; `None` when the
    /// window closed.
    fn events(
        &mut self,
        input: &mut Collector,
        scene: &mut Scene,
        prep: &Prepared,
    ) -> Result<Option<Change>> {
        let mut change = Change::None;
        if self.drawn > 0 {
            if let Some(c) = self.scripted.next() {
                self.before = Some(scene.clone());
                change = key(scene, prep, &c.to_string());
            }
        }
        for ev in input.events.drain(..) {
            match ev {
                WindowEvent::CloseRequested | WindowEvent::Destroyed => return Ok(None),
                WindowEvent::Resized(s) if s.width > 0 && s.height > 0 => {
                    let gpu = self.session.gpu()?;
                    self.swap = gpu.create_swapchain(s.width, s.height, Some(&self.swap))?;
                    (scene.width, scene.height) =
                        (self.swap.width as usize, self.swap.height as usize);
                    self.before = None;
                    change = Change::Rebuild;
                }
                WindowEvent::KeyboardInput { event, .. }
                    if event.state == ElementState::Pressed =>
                {
                    self.before = Some(scene.clone());
                    change = key(scene, prep, &key_name(&event.logical_key));
                }
                WindowEvent::RedrawRequested => self.dirty = true,
                ev => {
                    if self
                        .mouse
                        .on(&ev, &mut self.orbit, &self.camera, self.swap.height)?
                    {
                        self.moved()?;
                    }
                }
            }
        }
        Ok(Some(change))
    }

    /// The camera follows the orbit; a reference still gives way to the path.
    fn moved(&mut self) -> Result<()> {
        self.camera = self.orbit.camera()?;
        self.still = None;
        self.dirty = true;
        Ok(())
    }

    /// Makes `change`: the camera turned, the path retuned or rebuilt (the
    /// previous settings restored where it cannot be drawn), the reference still.
    fn apply<'p>(
        &mut self,
        change: Change,
        path: &mut Built<'p>,
        scene: &mut Scene,
        prep: &'p Prepared,
    ) -> Result<Flow>
    where
        'a: 'p,
    {
        match change {
            Change::Quit => return Ok(Flow::Done),
            Change::Help => {
                eprintln!("cellproj view keys:\n{}", keys_help());
                self.window
                    .set_title("cellproj — keys printed on the terminal (h)");
            }
            Change::Turn(az, el, zoom) => {
                self.orbit.az += az.to_radians();
                self.orbit.el = (self.orbit.el + el.to_radians()).clamp(-1.55, 1.55);
                self.orbit.zoom(zoom);
                self.moved()?;
            }
            Change::Retune(r) => {
                let t = Instant::now();
                self.status = match path.retune(scene, prep, &r)? {
                    Some(what) => {
                        format!("rebuilt {what}, {:.0} ms", t.elapsed().as_secs_f64() * 1e3)
                    }
                    None => {
                        *path = render::build(self.session, scene, prep)?;
                        "rebuilt the path".into()
                    }
                };
                self.dirty = true;
            }
            Change::Rebuild => return Ok(Flow::Rebuild),
            Change::Reprepare => match render::prepare(scene) {
                Ok(p) => {
                    self.status = "rebuilt the scene (model)".into();
                    self.still = None;
                    return Ok(Flow::Reprepare(Box::new(p)));
                }
                Err(e) => match self.before.take() {
                    Some(b) if e.exit_code() == 2 => {
                        *scene = b;
                        self.status = format!("not drawn ({e}); kept the previous settings");
                        self.dirty = true;
                    }
                    _ => return Err(e),
                },
            },
            Change::Reference => {
                self.window
                    .set_title("cellproj — the reference of this view (progress on the terminal)");
                let (shown, ms) = reference_still(self.session, scene, prep, &self.camera)?;
                self.still = Some(shown);
                self.status = format!("reference still, {ms:.0} ms (move to go back)");
                self.dirty = true;
            }
            Change::None => {}
        }
        Ok(Flow::Go)
    }

    /// The path built anew for the scene, or, where the scene cannot be drawn,
    /// for the settings before the last key.
    fn rebuild<'p>(&mut self, scene: &mut Scene, prep: &'p Prepared) -> Result<Built<'p>>
    where
        'a: 'p,
    {
        let t = Instant::now();
        let path = match (render::build(self.session, scene, prep), self.before.take()) {
            (Ok(p), _) => {
                let ms = t.elapsed().as_secs_f64() * 1e3;
                self.status = format!("rebuilt the path, {ms:.0} ms");
                p
            }
            (Err(e), Some(b)) if e.exit_code() == 2 => {
                *scene = b;
                self.status = format!("not drawn ({e}); kept the previous settings");
                render::build(self.session, scene, prep)?
            }
            (Err(e), _) => return Err(e),
        };
        self.still = None;
        self.dirty = true;
        Ok(path)
    }

    /// Finishes the frames in flight; the title shows the last.
    fn settle(&mut self, path: &mut dyn render::RenderPath, scene: &Scene) -> Result<()> {
        while self.in_flight > 0 {
            self.finish_one(path, scene)?;
        }
        Ok(())
    }

    /// Finishes the oldest frame in flight, for the title.
    fn finish_one(&mut self, path: &mut dyn render::RenderPath, scene: &Scene) -> Result<()> {
        if let Some(ms) = path.finish()? {
            self.frame_title = frame_title(path, scene, ms, &self.status);
        }
        self.in_flight = self.in_flight.saturating_sub(1);
        Ok(())
    }

    /// Submits a frame of the path and presents it from the device (the
    /// display pass), keeping at most `FRAMES_IN_FLIGHT` in flight.
    fn present_frame(
        &mut self,
        path: &mut dyn render::RenderPath,
        scene: &Scene,
    ) -> Result<Presented> {
        let gpu = self.session.gpu()?;
        path.plan_next(None);
        path.submit(&self.camera)?;
        self.in_flight += 1;
        let shown = match path.display_source() {
            Some(src) => self.display.present(gpu, &mut self.swap, &src)?,
            None => {
                // A path with no values on the device: read back, converted here.
                self.settle(path, scene)?;
                let (img, _) = path.read()?;
                let (rgb, _) = img.display_rgb(scene.model);
                gpu.present(&mut self.swap, &rgb, img.width as u32, img.height as u32)?
            }
        };
        while self.in_flight >= crate::gpu::FRAMES_IN_FLIGHT {
            self.finish_one(path, scene)?;
        }
        Ok(shown)
    }

    /// The title: frames presented per second over the last few, and the last
    /// finished frame's report (or the still's).
    fn set_title(&mut self) {
        let fps = match (self.presents.front(), self.presents.back()) {
            (Some(a), Some(b)) if self.presents.len() > 1 => {
                (self.presents.len() - 1) as f64 / (*b - *a).as_secs_f64().max(1e-9)
            }
            _ => 0.0,
        };
        let what = match &self.still {
            Some(_) => format!("reference — {}", self.status),
            None => self.frame_title.clone(),
        };
        self.title = format!("cellproj — {fps:.1} fps | {what}");
        self.window.set_title(&self.title);
    }

    /// A frame: submitted and presented from the device (or the reference
    /// still, uploaded), the title's fps of presented frames; the scripted
    /// run's last frame finishes, prints its title and saves the screenshot.
    fn show<'p>(
        &mut self,
        path: &mut Built<'p>,
        scene: &mut Scene,
        prep: &'p Prepared,
    ) -> Result<Flow>
    where
        'a: 'p,
    {
        let gpu = self.session.gpu()?;
        let shown = match &self.still {
            Some((rgb, w, h)) => {
                let (rgb, w, h) = (rgb.clone(), *w as u32, *h as u32);
                self.settle(path.as_mut(), scene)?;
                gpu.present(&mut self.swap, &rgb, w, h)?
            }
            None => self.present_frame(path.as_mut(), scene)?,
        };
        if shown == Presented::OutOfDate {
            self.settle(path.as_mut(), scene)?;
            self.display.forget();
            let s = self.window.inner_size();
            self.swap = gpu.create_swapchain(s.width, s.height, Some(&self.swap))?;
            let size = (self.swap.width as usize, self.swap.height as usize);
            if size != (scene.width, scene.height) {
                (scene.width, scene.height) = size;
                *path = render::build(self.session, scene, prep)?;
            }
            return Ok(Flow::Go);
        }
        self.presents.push_back(Instant::now());
        while self.presents.len() > FPS_WINDOW {
            self.presents.pop_front();
        }
        self.dirty = false;
        self.drawn += 1;
        let last = self.args.frames.is_some_and(|n| self.drawn >= n);
        if last {
            self.settle(path.as_mut(), scene)?;
        }
        self.set_title();
        if last {
            // Scripted runs have no one reading the title: print it.
            eprintln!("title: {}", self.title);
            if let Some(p) = &self.args.screenshot {
                screenshot(gpu, &self.swap, p, &self.camera, scene)?;
            }
            return Ok(Flow::Done);
        }
        Ok(Flow::Go)
    }
}

#[cfg(test)]
mod tests {
    use super::input::*;
    use super::*;
    use crate::camera::Projection;
    use glam::DVec3;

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
