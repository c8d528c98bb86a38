//! The contract every render path keeps: [`RenderPath`] (built once per scene,
//! drawn for any camera), its [`PathEntry`] (how the registry builds it), the
//! passes of a frame and the stats a path reports. It names no path; the
//! registry (`registry.rs`) sits above the paths.

use super::prepare::Prepared;
use super::session::Session;
use crate::camera::Camera;
use crate::error::{Limit, Result};
use crate::gpu::DeviceInfo;
use crate::image::Image;
use crate::paths::PathKind;
use crate::scene::Scene;

/// A render path's builder: what the registry holds for each [`PathKind`].
pub struct PathEntry {
    pub kind: &'static PathKind,
    /// Builds the view-independent data of a scene (checking first what the path
    /// cannot do, as clear errors).
    pub build: for<'a> fn(&'a Session, &Scene, &'a Prepared) -> Result<Box<dyn RenderPath + 'a>>,
    /// The user's sentence for a device limit this path's data ran into.
    pub advise: fn(&Limit) -> Option<String>,
}

impl std::fmt::Debug for PathEntry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "PathEntry({})", self.kind.name)
    }
}

/// A path built for one scene: draws frames for any camera.
pub trait RenderPath {
    /// Records and submits one frame for `camera` without waiting for it
    /// (frames in flight: the caller submits the next before it finishes this
    /// one; a CPU path draws it here).
    fn submit(&mut self, camera: &Camera) -> Result<()>;
    /// Waits for the oldest frame submitted and not yet finished: its draw
    /// pass's time (GPU ms from timestamps; CPU ms for a CPU path). From then
    /// on `frame_passes` and the device's last counts are that frame's.
    /// `None` where no frame is in flight.
    fn finish(&mut self) -> Result<Option<f64>>;
    /// Draws one frame for `camera` and waits for it: its draw pass's time (ms).
    fn draw(&mut self, camera: &Camera) -> Result<f64> {
        while self.finish()?.is_some() {}
        self.submit(camera)?;
        self.finish()?.ok_or_else(|| {
            crate::error::Error::Device("a frame was finished that was never submitted".into())
        })
    }
    /// Finishes every frame in flight (before the path is changed or read).
    fn settle(&mut self) -> Result<()> {
        while self.finish()?.is_some() {}
        Ok(())
    }
    /// The last frame in GUIDE.md §4 values, and the read-back time (ms).
    fn read(&mut self) -> Result<(Image, f64)>;
    /// What the path built and what a report should say about it.
    fn stats(&self) -> PathStats;
    /// Draws the same triangles with a pass-through shader: the device's raster
    /// ceiling for this path's geometry, where it has one.
    fn draw_ceiling(&mut self, _camera: &Camera) -> Option<Result<f64>> {
        None
    }
    /// Where the last frame submitted leaves its finished values on the
    /// device, for the viewer's display pass (`None`: read back instead).
    fn display_source(&self) -> Option<DisplaySource<'_>> {
        None
    }
    /// The vertex data the ceiling reads per tet (bytes), where the path has one.
    fn ceiling_bytes_per_tet(&self) -> Option<f64> {
        None
    }
    /// The last finished frame's passes besides the draw (a visibility sort,
    /// an order upload).
    fn frame_passes(&self) -> Vec<Pass> {
        Vec::new()
    }
    /// The camera of the frame after the next `draw`, where the caller knows
    /// it (a benchmark's turning camera): the path may prepare that frame's
    /// work during the next draw (the CPU sorts the cells ahead, frames in
    /// flight). `None`: nothing ahead.
    fn plan_next(&mut self, _next: Option<&Camera>) {}
    /// Applies `change` (already in `scene`) in place, rebuilding only what
    /// depends on it; returns what was rebuilt, or `None` when the path must be
    /// built anew for it.
    fn retune(
        &mut self,
        _scene: &Scene,
        _prep: &Prepared,
        _change: &Retune,
    ) -> Result<Option<String>> {
        Ok(None)
    }
}

/// A frame's pass besides the draw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pass {
    /// Its report key (`sort`, `order`, `sort_ahead`).
    pub name: &'static str,
    pub ms: f64,
    /// Timed on the GPU (else the CPU).
    pub on_gpu: bool,
    /// Run during the previous frame's draw (the sort ahead): reported, and not
    /// part of this frame's time.
    pub ahead: bool,
}

impl Pass {
    /// A pass of this frame's time.
    pub fn new(name: &'static str, ms: f64, on_gpu: bool) -> Pass {
        Pass {
            name,
            ms,
            on_gpu,
            ahead: false,
        }
    }
}

/// The ms of `passes` that count in their frame's time (not those run ahead).
pub fn frame_ms_of(passes: &[Pass]) -> f64 {
    passes.iter().filter(|p| !p.ahead).map(|p| p.ms).sum()
}

pub use crate::knobs::Retune;

/// What a built path reports: sizes, where its data lives, its preprocessing.
#[derive(Debug, Clone)]
pub struct PathStats {
    pub device: DeviceInfo,
    /// Tets drawn per frame.
    pub tets: usize,
    pub bytes_per_tet: f64,
    pub buffer_bytes: u64,
    /// Bytes of every buffer the path's data took (its arrays, the rooms its
    /// passes write, every chunk's buffer); 0 for CPU paths.
    pub device_bytes: u64,
    pub device_local: bool,
    /// The buffer's memory-type flags (`DEVICE_LOCAL|HOST_VISIBLE…`), empty for CPU paths.
    pub memory_flags: String,
    /// One-time preprocessing stages: name, ms, and whether timed on the GPU.
    pub preprocess: Vec<(&'static str, f64, bool)>,
    pub notes: Vec<String>,
}

impl PathStats {
    /// All preprocessing (CPU and GPU stages), ms.
    pub fn preprocess_ms(&self) -> f64 {
        self.preprocess.iter().map(|p| p.1).sum()
    }
}

/// A frame's finished values on the device, as the viewer's display pass reads
/// them: in a render target's texels (copied out first) or a buffer of f32
/// RGBA values; each RGB value times `mul` is the model's (GUIDE.md §4), shown
/// scaled to the image's largest where `to_max` (`Image::display_rgb`).
pub struct DisplaySource<'a> {
    pub values: DisplayValues<'a>,
    pub mul: [f32; 3],
    pub to_max: bool,
}

/// Where a frame's values are.
pub enum DisplayValues<'a> {
    Image(&'a crate::gpu::Target),
    /// `width × height` f32 RGBA values at byte `offset` of the buffer.
    Buffer {
        buffer: &'a crate::gpu::Buffer,
        offset: u64,
        width: u32,
        height: u32,
    },
}

impl DisplaySource<'_> {
    /// The image's size.
    pub fn size(&self) -> (u32, u32) {
        match &self.values {
            DisplayValues::Image(t) => (t.width, t.height),
            DisplayValues::Buffer { width, height, .. } => (*width, *height),
        }
    }
}
