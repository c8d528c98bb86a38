//! A GPU path's per-frame cell order (`volume`): the sort chosen for the scene
//! (`crate::visibility`), where it runs, the order sorted ahead for the next
//! frame during this one's draw, and the passes a frame reports for it.

use super::{Pass, PathStats};
use crate::camera::View;
use crate::knobs::Sort;
use crate::mesh::TetMesh;
use crate::visibility::{SortInfo, Sorter};
use glam::DVec3;

/// A frame's order sorted ahead: for the camera of the frame after the one
/// drawing meanwhile, on a thread of its own (frames in flight: the CPU sorts
/// frame k + 1 while the device draws frame k).
pub struct Ahead {
    camera: crate::camera::Camera,
    order: Vec<u32>,
    info: SortInfo,
}

/// A GPU path's per-frame cell order: the sort chosen for the scene, its data,
/// where it runs, and what the last frame's sort did.
pub struct Ordering {
    pub sorter: Sorter,
    pub sort: Sort,
    asked: bool,
    /// Whether the centroid sort runs on the device (`gpu_sort.rs`).
    pub on_gpu: bool,
    why_device: String,
    /// The device sort, once the path has built it.
    pub device_sort: Option<super::gpu_sort::GpuSort>,
    /// The submission of the frame's device sort, when it ran (taken by the
    /// frame in flight, which reads its time when it finishes).
    pub device_sorted: Option<crate::gpu::Ticket>,
    /// Why the last frame fell back to the CPU sort, if it did.
    pub fell_back: Option<&'static str>,
    pub last: Option<SortInfo>,
    /// The next frame's order, when it was sorted ahead.
    ahead: Option<Ahead>,
    /// The camera of the frame after the next draw, where the caller knows it
    /// (`RenderPath::plan_next`).
    planned: Option<crate::camera::Camera>,
    /// CPU time of building the sort's face planes and testing convexity
    /// (once; the report's `faces` stage).
    setup_ms: f64,
    /// CPU time of taking and touching the rooms the sort keeps from frame to
    /// frame (once; part of the report's `first_touch`).
    rooms_ms: f64,
    /// CPU time of staging the last frame's order (expanding it, the write);
    /// the frame's submission copies it (its `order` pass on the GPU).
    pub write_cpu_ms: f64,
}

/// Cells from which a frame's CPU sort shows progress.
const SORT_PROGRESS_CELLS: usize = 5_000_000;

impl Ordering {
    /// The order of a scene whose model needs one, else `None`; `device_type`
    /// (Vulkan's, e.g. "CPU") decides where `--sort-device auto` sorts.
    pub fn of_scene(
        scene: &crate::scene::Scene,
        mesh: &std::sync::Arc<TetMesh>,
        device_type: &str,
    ) -> crate::error::Result<Option<Ordering>> {
        use crate::knobs::SortDevice;
        if !scene.model.needs_order() {
            return Ok(None);
        }
        let _step = crate::progress::step("building the visibility sort's face planes");
        let t0 = std::time::Instant::now();
        // The set-up's own arrays' first touch, the system's, goes with the
        // kept rooms' (`first_touch`).
        let (sorter, _, arrays_ms) = crate::mem::timed_apart(|| Sorter::new(mesh.clone()));
        let sort = scene.knobs.sort.unwrap_or_else(|| sorter.default_sort());
        let (on_gpu, why_device) = match (scene.knobs.sort_device, sort) {
            (SortDevice::Gpu, Sort::Centroid) => (true, "asked for".to_string()),
            (SortDevice::Gpu, other) => {
                return Err(crate::error::Error::usage(format!(
                "--sort-device gpu: only the centroid sort runs on the device (--sort {} is {})",
                other.name(),
                if other == Sort::Mpvo {
                    "a topological sort, on the CPU"
                } else {
                    "no sort"
                }
            )))
            }
            (SortDevice::Cpu, _) => (false, "asked for".to_string()),
            (SortDevice::Auto, Sort::Centroid) => {
                let gpu = device_type != "CPU";
                (
                    gpu,
                    format!(
                        "auto: the faster on a {} device (docs/results.md)",
                        if gpu { "GPU" } else { "CPU" }
                    ),
                )
            }
            (SortDevice::Auto, _) => (false, "auto".to_string()),
        };
        // The cells' centroids where the CPU sort will need depths: set-up,
        // view-independent, not a frame's sort.
        let rooms_ms = arrays_ms + if on_gpu { 0.0 } else { sorter.prepare(sort) };
        let setup_ms = t0.elapsed().as_secs_f64() * 1e3 - rooms_ms;
        Ok(Some(Ordering {
            sorter,
            sort,
            asked: scene.knobs.sort.is_some(),
            on_gpu,
            why_device,
            device_sort: None,
            device_sorted: None,
            fell_back: None,
            last: None,
            ahead: None,
            planned: None,
            setup_ms,
            rooms_ms,
            write_cpu_ms: 0.0,
        }))
    }

    /// The sort on the CPU where the cells are read by address across
    /// `chunks` chunks (the device sort's key pass reads one binding of them);
    /// `--sort-device gpu` there is refused naming the flag.
    pub fn sort_on_cpu(
        &mut self,
        asked: crate::knobs::SortDevice,
        chunks: u32,
    ) -> crate::error::Result<()> {
        if !self.on_gpu {
            return Ok(());
        }
        if asked == crate::knobs::SortDevice::Gpu {
            return Err(crate::error::Error::usage(format!(
                "--sort-device gpu: the cells span {chunks} chunks, and the device sort reads one binding of them; use --sort-device cpu"
            )));
        }
        self.on_gpu = false;
        self.why_device =
            format!("auto: the cells span {chunks} chunks, which the device sort does not read");
        Ok(())
    }

    /// Sorts on the device when it is set up to and `allowed` (else the
    /// caller sorts on the CPU); `Ok(true)` when the device wrote the order.
    pub fn run_on_device(
        &mut self,
        gpu: &crate::gpu::Gpu,
        view: &View,
        origin: DVec3,
        allowed: Result<(), &'static str>,
    ) -> crate::error::Result<bool> {
        self.device_sorted = None;
        self.fell_back = None;
        let Some(ds) = self.device_sort.as_ref().filter(|_| self.on_gpu) else {
            return Ok(false);
        };
        if let Err(why) = allowed {
            self.fell_back = Some(why);
            return Ok(false);
        }
        self.device_sorted = Some(ds.submit(gpu, view, origin)?);
        self.last = Some(SortInfo {
            sort: self.sort,
            ms: 0.0,
            cycles_broken: 0,
            ahead_wait_ms: None,
        });
        self.write_cpu_ms = 0.0;
        Ok(true)
    }

    /// Another sort for the next frames (the face planes stay).
    pub fn set_sort(&mut self, sort: Sort) -> crate::error::Result<String> {
        if self.on_gpu && sort != Sort::Centroid {
            self.on_gpu = false;
            self.why_device = "the device sorts by centroid only".into();
        }
        self.sort = sort;
        self.asked = true;
        self.ahead = None;
        Ok(format!("the order only ({})", sort.name()))
    }

    /// The drawn cells' slots back to front for `camera` (its `view`): the
    /// order sorted ahead for it, or the CPU sort now.
    pub fn order(&mut self, camera: &crate::camera::Camera, view: &View) -> Vec<u32> {
        if let Some(a) = self.ahead.take().filter(|a| a.camera == *camera) {
            self.last = Some(a.info);
            return a.order;
        }
        // A spinner (a thread of its own) only where a sort can take a second:
        // MPVO takes 0.03-0.07 µs a cell here (docs/results.md), so not a
        // frame's sort of a mesh under a few million cells.
        let _step = (self.sorter.cells() >= SORT_PROGRESS_CELLS)
            .then(|| crate::progress::step(&format!("sorting the cells ({})", self.sort.name())));
        let (o, info) = self.sorter.order(self.sort, view);
        self.last = Some(info);
        o
    }

    /// The sort's one-time stages, added to a path's: its set-up (`faces`)
    /// and the first touch of its kept rooms (into `first_touch`).
    pub fn add_stages(&self, stats: &mut PathStats) {
        stats.preprocess.push(("faces", self.setup_ms, false));
        match stats.preprocess.iter_mut().find(|p| p.0 == "first_touch") {
            Some(p) => p.1 += self.rooms_ms,
            None => stats.preprocess.push(("first_touch", self.rooms_ms, false)),
        }
    }

    /// Runs `draw` (this frame's) while another thread sorts the cells for
    /// `next` (the next frame's camera and view), where the CPU sorts and the
    /// order is a sort; the next `order` call for that camera takes the result
    /// (`keep_ahead`). The sort reads only the view-independent face planes,
    /// so the draw and the sort share nothing but the machine's cores; the
    /// draw's own timing shows what the sort costs it.
    pub fn alongside<R>(
        &self,
        next: Option<(crate::camera::Camera, View)>,
        draw: impl FnOnce() -> R,
    ) -> (R, Option<Ahead>) {
        let Some((camera, view)) = next.filter(|_| !self.on_gpu && self.sort != Sort::None) else {
            return (draw(), None);
        };
        std::thread::scope(|s| {
            let (sorter, sort) = (&self.sorter, self.sort);
            let sorting = s.spawn(move || sorter.order(sort, &view));
            let r = draw();
            let t = std::time::Instant::now();
            let (order, mut info) = sorting
                .join()
                .unwrap_or_else(|panic| std::panic::resume_unwind(panic));
            info.ahead_wait_ms = Some(t.elapsed().as_secs_f64() * 1e3);
            (
                r,
                Some(Ahead {
                    camera,
                    order,
                    info,
                }),
            )
        })
    }

    /// Keeps an order sorted ahead for its frame.
    pub fn keep_ahead(&mut self, ahead: Option<Ahead>) {
        self.ahead = ahead;
    }

    /// The camera planned for the frame after the next draw (taken: one draw
    /// sorts ahead for it).
    pub fn take_planned(&mut self) -> Option<crate::camera::Camera> {
        self.planned.take()
    }

    pub fn notes(&self) -> Vec<String> {
        let mut v = vec![self.sorter.note(self.sort, self.asked)];
        if self.sort != Sort::None {
            v.push(format!(
                "the sort runs on the {} ({})",
                if self.on_gpu {
                    "device: keys, a bitonic network, the order in the buffer"
                } else {
                    "CPU"
                },
                self.why_device
            ));
        }
        if let Some(why) = self.fell_back {
            v.push(format!("this frame was sorted on the CPU: {why}"));
        }
        if let Some(i) = self.last.filter(|i| i.cycles_broken > 0) {
            v.push(format!(
                "sort mpvo: the face order had cycles for this view; {} cells drawn early (farthest first) to break them",
                i.cycles_broken
            ));
        }
        v
    }

    /// Records the frame's order staged, begun at `started` (the CPU's part),
    /// and takes the order back now that it is written where the device reads
    /// it: a later frame's order takes its room ([`Sorter::give_back`]).
    pub fn wrote(&mut self, started: std::time::Instant, order: Vec<u32>) {
        self.write_cpu_ms = started.elapsed().as_secs_f64() * 1e3;
        self.sorter.give_back(order);
    }

    /// The last frame's sort and its CPU part of the order write, as report
    /// passes (the copy on the GPU is the frame's own, `InFlight` reports it).
    pub fn passes(&self) -> Vec<Pass> {
        if self.device_sorted.is_some() {
            // The device's sort is the frame's own pass (`InFlight`).
            return Vec::new();
        }
        let Some(i) = self.last else {
            return Vec::new();
        };
        let mut v = vec![Pass::new("order", self.write_cpu_ms, false)];
        if i.sort != Sort::None {
            match i.ahead_wait_ms {
                None => v.push(Pass::new("sort", i.ms, false)),
                // Sorted during the previous draw: this frame's part of the
                // sort is the wait for it.
                Some(wait) => {
                    v.push(Pass::new("sort", wait, false));
                    v.push(Pass {
                        ahead: true,
                        ..Pass::new("sort_ahead", i.ms, false)
                    });
                }
            }
        }
        v
    }
}

/// What a path that may draw in visibility order does with its order, kept as
/// `Option<(Ordering, T)>` (`T`: what the path keeps beside it, e.g. its
/// uploads): each call is a no-op for a path whose model needs no order.
pub trait FrameOrder {
    /// `RenderPath::plan_next`: the camera of the frame after the next draw.
    fn plan(&mut self, next: Option<&crate::camera::Camera>);
    /// The camera planned ([`Ordering::take_planned`]).
    fn take_planned(&mut self) -> Option<crate::camera::Camera>;
    /// [`Ordering::alongside`]: without an order, just `draw`.
    fn alongside<R>(
        &self,
        next: Option<(crate::camera::Camera, View)>,
        draw: impl FnOnce() -> R,
    ) -> (R, Option<Ahead>);
    /// Keeps the order [`FrameOrder::alongside`] sorted ahead.
    fn keep_ahead(&mut self, ahead: Option<Ahead>);
    /// The last frame's sort passes.
    fn passes(&self) -> Vec<Pass>;
    /// The frame just submitted: its CPU sort passes and its device sort's
    /// submission (taken), for the frame in flight to report.
    fn submitted(&mut self) -> (Vec<Pass>, Option<crate::gpu::Ticket>);
    /// Another sort: what changed, for the viewer.
    fn retune_sort(&mut self, sort: Sort) -> crate::error::Result<String>;
}

impl<T> FrameOrder for Option<(Ordering, T)> {
    fn plan(&mut self, next: Option<&crate::camera::Camera>) {
        if let Some((o, _)) = self {
            o.planned = next.copied();
        }
    }
    fn take_planned(&mut self) -> Option<crate::camera::Camera> {
        self.as_mut().and_then(|(o, _)| o.take_planned())
    }
    fn alongside<R>(
        &self,
        next: Option<(crate::camera::Camera, View)>,
        draw: impl FnOnce() -> R,
    ) -> (R, Option<Ahead>) {
        match self {
            Some((ord, _)) => ord.alongside(next, draw),
            None => (draw(), None),
        }
    }
    fn keep_ahead(&mut self, ahead: Option<Ahead>) {
        if let Some((o, _)) = self {
            o.keep_ahead(ahead);
        }
    }
    fn passes(&self) -> Vec<Pass> {
        self.as_ref().map(|(o, _)| o.passes()).unwrap_or_default()
    }
    fn submitted(&mut self) -> (Vec<Pass>, Option<crate::gpu::Ticket>) {
        let passes = self.passes();
        (
            passes,
            self.as_mut().and_then(|(o, _)| o.device_sorted.take()),
        )
    }
    fn retune_sort(&mut self, sort: Sort) -> crate::error::Result<String> {
        match self {
            Some((o, _)) => o.set_sort(sort),
            None => Ok("nothing (the model needs no order)".into()),
        }
    }
}
