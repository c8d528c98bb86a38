//! Instance and device selection (headless, any Vulkan 1.2+ device), the
//! validation layer and its messages, the queue, one-shot submissions and GPU
//! timestamp queries around every pass.

use super::capabilities::{choose_device, query, Capabilities, Chosen, DeviceInfo};
use super::validation::{debug_callback, Sink, VALIDATION_LAYER};
use super::vkerr;
use crate::error::{Error, Result};
use ash::vk;
use gpu_allocator::vulkan::{Allocator, AllocatorCreateDesc};
use std::cell::RefCell;
use std::ffi::c_void;
use std::rc::Rc;
use std::sync::{Arc, Mutex};

/// State shared by the context and every resource, destroyed last.
/// A window to present to, by its platform handles (raw-window-handle 0.6).
#[derive(Debug, Clone, Copy)]
pub struct WindowHandles {
    pub display: raw_window_handle::RawDisplayHandle,
    pub window: raw_window_handle::RawWindowHandle,
}

pub(crate) struct Shared {
    _entry: ash::Entry,
    pub(crate) instance: ash::Instance,
    pub(crate) device: ash::Device,
    pub(crate) allocator: RefCell<Option<Allocator>>,
    debug: Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    /// Outlives the messenger (dropped after `Drop::drop` destroyed it).
    sink: Sink,
    /// The window surface of a presenting device (the viewer), with its loader.
    pub(crate) surface: Option<(ash::khr::surface::Instance, vk::SurfaceKHR)>,
    /// Serials: one past the last submitted, one past the last known complete
    /// (a fence signals after all earlier work on the queue).
    submitted: std::cell::Cell<u64>,
    done_upto: std::cell::Cell<u64>,
}

impl Shared {
    pub(crate) fn submitted(&self, serial: u64) {
        self.submitted.set(self.submitted.get().max(serial + 1));
    }

    pub(crate) fn completed(&self, serial: u64) {
        self.done_upto.set(self.done_upto.get().max(serial + 1));
    }

    /// Waits for the device to finish every submission in flight, if any: a
    /// resource is destroyed only after the frames that use it (in its `Drop`).
    pub(crate) fn quiesce(&self) {
        if self.done_upto.get() < self.submitted.get() {
            // SAFETY: waiting for the device has no preconditions.
            let _ = unsafe { self.device.device_wait_idle() };
            self.done_upto.set(self.submitted.get());
        }
    }

    /// Returns a resource's memory to the allocator (in a resource's `Drop`).
    pub(crate) fn free(&self, alloc: Option<gpu_allocator::vulkan::Allocation>) {
        if let (Some(a), Some(al)) = (alloc, self.allocator.borrow_mut().as_mut()) {
            let _ = al.free(a);
        }
    }
}

impl Drop for Shared {
    fn drop(&mut self) {
        // SAFETY: every resource holds an Rc<Shared>, so none is alive now; the
        // device is idle before it and the instance are destroyed, in that order.
        unsafe {
            let _ = self.device.device_wait_idle();
            self.allocator.borrow_mut().take();
            self.device.destroy_device(None);
            if let Some((l, surface)) = self.surface.take() {
                l.destroy_surface(surface, None);
            }
            if let Some((d, m)) = self.debug.take() {
                d.destroy_debug_utils_messenger(m, None);
            }
            self.instance.destroy_instance(None);
        }
    }
}

pub struct Gpu {
    pub(crate) shared: Rc<Shared>,
    pub(crate) physical_device: vk::PhysicalDevice,
    pub(crate) queue: vk::Queue,
    /// The command buffers, fences and queries of submissions in flight.
    pub(crate) ring: super::ring::Ring,
    /// Fragment-shader invocations of the last draw pass, where the device
    /// counts them (pipeline-statistics queries).
    pub(crate) last_fragments: std::cell::Cell<Option<u64>>,
    /// Vertex-shader invocations and clipping primitives of the last draw pass,
    /// with the fragments (same queries).
    pub(crate) last_geometry: std::cell::Cell<Option<Geometry>>,
    /// Draw frames with next to no rasterization: raster passes under a one-pixel
    /// scissor, compute footprints clipped to one pixel (`bench --breakdown`).
    geometry_only: std::cell::Cell<bool>,
    /// The staging buffer of the last staged copy, kept for the next (a frame's order
    /// is written through it every frame); at most `STAGING_BYTES`.
    pub(crate) staging: std::cell::RefCell<Option<KeptBuffer>>,
    timestamp_period_ns: f64,
    timestamp_mask: u64,
    pub caps: Capabilities,
    pub info: DeviceInfo,
}

/// A buffer kept between uses (the staging buffer), as its raw parts:
/// `buffer.rs` makes a `Buffer` of them again, and the `Gpu` frees what it
/// still keeps when it closes.
pub(crate) struct KeptBuffer {
    pub raw: vk::Buffer,
    pub alloc: gpu_allocator::vulkan::Allocation,
    pub size: u64,
}

impl Drop for Gpu {
    fn drop(&mut self) {
        // SAFETY: waits for the queue, then destroys objects this struct created.
        unsafe {
            let d = &self.shared.device;
            let _ = d.device_wait_idle();
            if let Some(k) = self.staging.get_mut().take() {
                d.destroy_buffer(k.raw, None);
                self.shared.free(Some(k.alloc));
            }
            self.ring.destroy(d);
        }
    }
}

/// A draw pass's geometry, counted by the device.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Geometry {
    pub vertex_invocations: u64,
    /// Primitives out of the clipping stage (Vulkan's clipping primitives).
    pub primitives: u64,
}

/// The logical device: one queue of family `qfi`, the features and extensions
/// the capabilities found (64-bit and float atomics, pipeline statistics,
/// multi-draw indirect), and the swapchain's where it presents.
fn create_device(
    instance: &ash::Instance,
    pdev: vk::PhysicalDevice,
    qfi: u32,
    caps: &Capabilities,
    presents: bool,
) -> Result<ash::Device> {
    let enabled = vk::PhysicalDeviceFeatures::default()
        .shader_int64(caps.int64_atomics || caps.buffer_device_address)
        .pipeline_statistics_query(caps.pipeline_statistics)
        .multi_draw_indirect(caps.multi_draw_indirect);
    let prio = [1.0f32];
    let qci = [vk::DeviceQueueCreateInfo::default()
        .queue_family_index(qfi)
        .queue_priorities(&prio)];
    let mut device_exts: Vec<*const i8> = if presents {
        vec![ash::khr::swapchain::NAME.as_ptr()]
    } else {
        vec![]
    };
    if caps.float_atomic_add {
        device_exts.push(ash::ext::shader_atomic_float::NAME.as_ptr());
    }
    let mut af_on = vk::PhysicalDeviceShaderAtomicFloatFeaturesEXT::default()
        .shader_buffer_float32_atomic_add(caps.float_atomic_add);
    let mut v12_on = vk::PhysicalDeviceVulkan12Features::default()
        .shader_buffer_int64_atomics(caps.int64_atomics)
        .buffer_device_address(caps.buffer_device_address);
    let mut dci = vk::DeviceCreateInfo::default()
        .queue_create_infos(&qci)
        .enabled_extension_names(&device_exts)
        .enabled_features(&enabled)
        .push_next(&mut v12_on);
    if caps.float_atomic_add {
        dci = dci.push_next(&mut af_on);
    }
    // SAFETY: create info points at locals; the one place a device is created.
    unsafe { instance.create_device(pdev, &dci, None) }.map_err(vkerr("vkCreateDevice"))
}

impl Gpu {
    /// Whether `CELLPROJ_VALIDATION=1` asks for the validation layer.
    pub fn validation_requested() -> bool {
        std::env::var("CELLPROJ_VALIDATION")
            .map(|v| v == "1")
            .unwrap_or(false)
    }

    /// Whether `CELLPROJ_DEBUG=1` asks for debug lines on stderr (the device
    /// opened, say: a test counts them to show a benchmark opens it once).
    pub fn debug_requested() -> bool {
        std::env::var("CELLPROJ_DEBUG")
            .map(|v| v == "1")
            .unwrap_or(false)
    }

    /// Opens a headless device: the first Vulkan 1.2+ device whose name contains
    /// `filter` (case-insensitive), else the best by type (discrete first).
    /// A process opens one and every renderer borrows it.
    pub fn new(filter: Option<&str>) -> Result<Gpu> {
        Self::open(filter, None)
    }

    /// A device that can also present to `window` (the viewer): the surface
    /// extensions on the instance, a queue that presents, and the swapchain
    /// extension on the device.
    pub fn presenting(filter: Option<&str>, window: WindowHandles) -> Result<Gpu> {
        Self::open(filter, Some(window))
    }

    fn open(filter: Option<&str>, window: Option<WindowHandles>) -> Result<Gpu> {
        // SAFETY: loading the system Vulkan loader; failure is an error value.
        let entry = unsafe { ash::Entry::load() }.map_err(|e| {
            Error::Device(format!(
                "cannot load the Vulkan loader (libvulkan.so.1): {e}; run tools/setup.sh"
            ))
        })?;
        // SAFETY: plain enumeration calls on a loaded entry.
        let layers = unsafe { entry.enumerate_instance_layer_properties() }
            .map_err(vkerr("vkEnumerateInstanceLayerProperties"))?;
        let have_layer = layers.iter().any(|l| {
            l.layer_name_as_c_str()
                .map(|n| n == VALIDATION_LAYER)
                .unwrap_or(false)
        });
        let validation = Self::validation_requested() && have_layer;
        let app = vk::ApplicationInfo::default()
            .application_name(c"cellproj")
            .api_version(vk::API_VERSION_1_2);
        let layer_ptrs: Vec<*const i8> = if validation {
            vec![VALIDATION_LAYER.as_ptr()]
        } else {
            vec![]
        };
        let mut ext_ptrs: Vec<*const i8> = if validation {
            vec![ash::ext::debug_utils::NAME.as_ptr()]
        } else {
            vec![]
        };
        if let Some(w) = &window {
            let exts = ash_window::enumerate_required_extensions(w.display).map_err(|e| {
                Error::usage(format!(
                    "no Vulkan surface for this display ({e}); use `cellproj render`"
                ))
            })?;
            ext_ptrs.extend_from_slice(exts);
        }
        let ci = vk::InstanceCreateInfo::default()
            .application_info(&app)
            .enabled_layer_names(&layer_ptrs)
            .enabled_extension_names(&ext_ptrs);
        // SAFETY: the create info points at locals that outlive the call.
        let instance =
            unsafe { entry.create_instance(&ci, None) }.map_err(vkerr("vkCreateInstance"))?;
        let sink: Sink = Arc::new(Mutex::new(Vec::new()));
        let debug = if validation {
            let du = ash::ext::debug_utils::Instance::new(&entry, &instance);
            let info = vk::DebugUtilsMessengerCreateInfoEXT::default()
                .message_severity(
                    vk::DebugUtilsMessageSeverityFlagsEXT::WARNING
                        | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR,
                )
                .message_type(
                    vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                        | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                        | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
                )
                .pfn_user_callback(Some(debug_callback))
                .user_data(Arc::as_ptr(&sink) as *mut c_void);
            // SAFETY: valid instance with the debug-utils extension enabled; the
            // user data is the sink, which outlives the messenger (Shared).
            match unsafe { du.create_debug_utils_messenger(&info, None) } {
                Ok(m) => Some((du, m)),
                Err(e) => {
                    // SAFETY: nothing else refers to the instance yet.
                    unsafe { instance.destroy_instance(None) };
                    return Err(vkerr("vkCreateDebugUtilsMessengerEXT")(e));
                }
            }
        } else {
            None
        };
        let surface = match &window {
            None => None,
            Some(w) => {
                // SAFETY: the handles come from a live window that outlives the
                // device (the viewer drops the device first); the instance has
                // the surface extensions enabled.
                let made = unsafe {
                    ash_window::create_surface(&entry, &instance, w.display, w.window, None)
                };
                match made {
                    Ok(sf) => Some((ash::khr::surface::Instance::new(&entry, &instance), sf)),
                    Err(e) => {
                        // SAFETY: nothing else refers to the instance yet.
                        unsafe {
                            if let Some((d, m)) = &debug {
                                d.destroy_debug_utils_messenger(*m, None);
                            }
                            instance.destroy_instance(None);
                        }
                        return Err(vkerr("vkCreate*SurfaceKHR")(e));
                    }
                }
            }
        };
        let gpu = Self::open_device(entry, instance, debug, sink, filter, validation, surface)?;
        if Self::debug_requested() {
            eprintln!(
                "cellproj: debug: opened Vulkan device {} ({})",
                gpu.info.name, gpu.info.driver
            );
        }
        Ok(gpu)
    }

    fn open_device(
        entry: ash::Entry,
        instance: ash::Instance,
        debug: Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
        sink: Sink,
        filter: Option<&str>,
        validation: bool,
        surface: Option<(ash::khr::surface::Instance, vk::SurfaceKHR)>,
    ) -> Result<Gpu> {
        // On failure before the Shared exists, tear the instance down here.
        let fail =
            |instance: &ash::Instance,
             debug: &Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
             e: Error| {
                // SAFETY: nothing else refers to the instance yet.
                unsafe {
                    if let Some((l, sf)) = &surface {
                        l.destroy_surface(*sf, None);
                    }
                    if let Some((d, m)) = debug {
                        d.destroy_debug_utils_messenger(*m, None);
                    }
                    instance.destroy_instance(None);
                }
                e
            };
        let chosen = match choose_device(&instance, filter, surface.as_ref()) {
            Ok(c) => c,
            Err(e) => return Err(fail(&instance, &debug, e)),
        };
        let Chosen {
            pdev,
            qfi,
            props,
            timestamp_bits: ts_bits,
            ..
        } = chosen;
        let (info, mut caps) = query(&instance, &chosen, validation);
        if let Err(e) = caps.lower_to_test_limits() {
            return Err(fail(&instance, &debug, e));
        }
        let device = match create_device(&instance, pdev, qfi, &caps, surface.is_some()) {
            Ok(d) => d,
            Err(e) => return Err(fail(&instance, &debug, e)),
        };
        let allocator = Allocator::new(&AllocatorCreateDesc {
            instance: instance.clone(),
            device: device.clone(),
            physical_device: pdev,
            debug_settings: Default::default(),
            buffer_device_address: caps.buffer_device_address,
            allocation_sizes: Default::default(),
        });
        let shared = Rc::new(Shared {
            _entry: entry,
            instance,
            device,
            allocator: RefCell::new(None),
            debug,
            sink,
            surface,
            submitted: std::cell::Cell::new(0),
            done_upto: std::cell::Cell::new(0),
        });
        let allocator = allocator.map_err(|e| Error::Device(format!("gpu-allocator: {e}")))?;
        *shared.allocator.borrow_mut() = Some(allocator);
        let d = &shared.device;
        // SAFETY: the device's queue family `qfi` has one queue.
        let queue = unsafe { d.get_device_queue(qfi, 0) };
        let ring = super::ring::Ring::new(d, qfi, caps.pipeline_statistics)?;
        Ok(Gpu {
            shared: shared.clone(),
            physical_device: pdev,
            queue,
            ring,
            last_fragments: std::cell::Cell::new(None),
            last_geometry: std::cell::Cell::new(None),
            geometry_only: std::cell::Cell::new(false),
            staging: std::cell::RefCell::new(None),
            timestamp_period_ns: props.limits.timestamp_period as f64,
            timestamp_mask: if ts_bits >= 64 {
                u64::MAX
            } else {
                (1u64 << ts_bits) - 1
            },
            caps,
            info,
        })
    }

    /// The ms between consecutive timestamps `ts` (device ticks).
    pub(crate) fn intervals_ms(&self, ts: &[u64]) -> Vec<f64> {
        ts.windows(2)
            .map(|w| {
                (w[1].wrapping_sub(w[0]) & self.timestamp_mask) as f64
                    * self.timestamp_period_ns
                    * 1e-6
            })
            .collect()
    }

    /// Messages this device's validation layer reported since the last call.
    pub fn take_validation_messages(&self) -> Vec<String> {
        self.shared
            .sink
            .lock()
            .map(|mut v| std::mem::take(&mut *v))
            .unwrap_or_default()
    }

    /// An error if the validation layer reported anything on this device.
    pub fn check_validation(&self) -> Result<()> {
        let m = self.take_validation_messages();
        if m.is_empty() {
            Ok(())
        } else {
            Err(Error::Device(format!(
                "the validation layer reported {} message(s); first: {}",
                m.len(),
                m[0]
            )))
        }
    }

    pub(crate) fn device(&self) -> &ash::Device {
        &self.shared.device
    }

    /// Fragment-shader invocations of the last draw pass (pipeline statistics),
    /// `None` where the device cannot count them.
    pub fn last_fragments(&self) -> Option<u64> {
        self.last_fragments.get()
    }

    /// The last draw pass's vertex-shader invocations and clipping primitives,
    /// `None` where the device cannot count them.
    pub fn last_geometry(&self) -> Option<Geometry> {
        self.last_geometry.get()
    }

    /// Records the geometry of a frame whose draw passes are not all counted by
    /// the statistics query (the compute path: its raster part's, or none).
    pub fn record_geometry(&self, g: Option<Geometry>) {
        self.last_geometry.set(g);
    }

    /// Whether frames are drawn for their geometry alone (`set_geometry_only`).
    pub fn geometry_only(&self) -> bool {
        self.geometry_only.get()
    }

    /// Draws the following frames with next to no rasterization (`on`), or
    /// whole: raster passes get a one-pixel scissor at the image's corner, so the
    /// device shades every vertex, clips and sets up every primitive and culls it
    /// by its bounds against the scissor; compute passes project every tet and
    /// clip its footprint to that pixel. What is left of a frame's time is its
    /// geometry; the rest is its per-pixel work.
    pub fn set_geometry_only(&self, on: bool) {
        self.geometry_only.set(on);
    }

    /// The scissor of a draw into a `width`×`height` target: all of it, or its
    /// corner pixel while [`Gpu::set_geometry_only`] is on.
    pub(crate) fn scissor(&self, width: u32, height: u32) -> vk::Rect2D {
        let (width, height) = if self.geometry_only() {
            (1, 1)
        } else {
            (width, height)
        };
        vk::Rect2D {
            offset: vk::Offset2D { x: 0, y: 0 },
            extent: vk::Extent2D { width, height },
        }
    }

    /// Records the work of a frame whose fragments are not all the
    /// rasterizer's (the compute path: its covered pixels plus the raster
    /// pass's invocations), as the frame's fragment count.
    pub fn record_fragments(&self, n: Option<u64>) {
        self.last_fragments.set(n);
    }

    /// An error naming `limit` when `asked` exceeds `available`.
    pub(crate) fn within(
        what: impl FnOnce() -> String,
        limit: &'static str,
        asked: u64,
        available: u64,
    ) -> Result<()> {
        if asked > available {
            Err(Error::limit(what(), limit, asked, available))
        } else {
            Ok(())
        }
    }
}
