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

/// Timestamps one submission may write.
pub(crate) const MAX_TIMESTAMPS: u32 = 16;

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
}

impl Shared {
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
    pool: vk::CommandPool,
    pub(crate) cmd: vk::CommandBuffer,
    fence: vk::Fence,
    queries: vk::QueryPool,
    /// Fragment-shader invocations of the last draw pass, where the device
    /// counts them (pipeline-statistics queries).
    pub(crate) fragment_queries: Option<vk::QueryPool>,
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
            d.destroy_query_pool(self.queries, None);
            if let Some(q) = self.fragment_queries {
                d.destroy_query_pool(q, None);
            }
            d.destroy_fence(self.fence, None);
            d.destroy_command_pool(self.pool, None);
        }
    }
}

/// What the pipeline-statistics query counts, in the order of its results (by bit).
const PIPELINE_STATISTICS: vk::QueryPipelineStatisticFlags =
    vk::QueryPipelineStatisticFlags::from_raw(
        vk::QueryPipelineStatisticFlags::VERTEX_SHADER_INVOCATIONS.as_raw()
            | vk::QueryPipelineStatisticFlags::CLIPPING_PRIMITIVES.as_raw()
            | vk::QueryPipelineStatisticFlags::FRAGMENT_SHADER_INVOCATIONS.as_raw(),
    );
/// How many values one statistics query returns.
pub(crate) const STATISTICS: usize = 3;

/// A draw pass's geometry, counted by the device.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Geometry {
    pub vertex_invocations: u64,
    /// Primitives out of the clipping stage (Vulkan's clipping primitives).
    pub primitives: u64,
}

/// Timestamps inside one submission: `mark` after each pass.
pub struct Timer<'a> {
    gpu: &'a Gpu,
    next: u32,
}

impl Timer<'_> {
    pub(crate) fn mark(&mut self, cmd: vk::CommandBuffer) {
        if self.next < MAX_TIMESTAMPS {
            // SAFETY: the query index is within the pool, which was reset at the
            // start of this command buffer.
            unsafe {
                self.gpu.shared.device.cmd_write_timestamp(
                    cmd,
                    vk::PipelineStageFlags::BOTTOM_OF_PIPE,
                    self.gpu.queries,
                    self.next,
                );
            }
            self.next += 1;
        }
    }
}

/// The queue and what each submission uses: the command pool and its one
/// buffer, the fence, the timestamp queries, the pipeline-statistics query.
struct QueueObjects {
    queue: vk::Queue,
    pool: vk::CommandPool,
    cmd: vk::CommandBuffer,
    fence: vk::Fence,
    queries: vk::QueryPool,
    fragment_queries: Option<vk::QueryPool>,
}

/// The queue objects of family `qfi` (destroyed in `Gpu::drop`).
fn queue_objects(d: &ash::Device, qfi: u32, caps: &Capabilities) -> Result<QueueObjects> {
    // SAFETY: straightforward object creation on a valid device; the handles
    // are destroyed in Gpu::drop.
    unsafe {
        let queue = d.get_device_queue(qfi, 0);
        let pool = d
            .create_command_pool(
                &vk::CommandPoolCreateInfo::default()
                    .queue_family_index(qfi)
                    .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER),
                None,
            )
            .map_err(vkerr("vkCreateCommandPool"))?;
        let cmd = d
            .allocate_command_buffers(
                &vk::CommandBufferAllocateInfo::default()
                    .command_pool(pool)
                    .command_buffer_count(1)
                    .level(vk::CommandBufferLevel::PRIMARY),
            )
            .map_err(vkerr("vkAllocateCommandBuffers"))?[0];
        let fence = d
            .create_fence(&vk::FenceCreateInfo::default(), None)
            .map_err(vkerr("vkCreateFence"))?;
        let queries = d
            .create_query_pool(
                &vk::QueryPoolCreateInfo::default()
                    .query_type(vk::QueryType::TIMESTAMP)
                    .query_count(MAX_TIMESTAMPS),
                None,
            )
            .map_err(vkerr("vkCreateQueryPool"))?;
        let fragment_queries = if caps.pipeline_statistics {
            Some(
                d.create_query_pool(
                    &vk::QueryPoolCreateInfo::default()
                        .query_type(vk::QueryType::PIPELINE_STATISTICS)
                        .query_count(1)
                        .pipeline_statistics(PIPELINE_STATISTICS),
                    None,
                )
                .map_err(vkerr("vkCreateQueryPool"))?,
            )
        } else {
            None
        };
        Ok(QueueObjects {
            queue,
            pool,
            cmd,
            fence,
            queries,
            fragment_queries,
        })
    }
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
        .shader_int64(caps.int64_atomics)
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
        .shader_buffer_int64_atomics(caps.int64_atomics);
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
        let (info, caps) = query(&instance, &chosen, validation);
        let device = match create_device(&instance, pdev, qfi, &caps, surface.is_some()) {
            Ok(d) => d,
            Err(e) => return Err(fail(&instance, &debug, e)),
        };
        let allocator = Allocator::new(&AllocatorCreateDesc {
            instance: instance.clone(),
            device: device.clone(),
            physical_device: pdev,
            debug_settings: Default::default(),
            buffer_device_address: false,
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
        });
        let allocator = allocator.map_err(|e| Error::Device(format!("gpu-allocator: {e}")))?;
        *shared.allocator.borrow_mut() = Some(allocator);
        let d = &shared.device;
        let QueueObjects {
            queue,
            pool,
            cmd,
            fence,
            queries,
            fragment_queries,
        } = queue_objects(d, qfi, &caps)?;
        Ok(Gpu {
            shared: shared.clone(),
            physical_device: pdev,
            queue,
            pool,
            cmd,
            fence,
            queries,
            fragment_queries,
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

    /// Records commands into the one command buffer, submits, waits, and returns
    /// the GPU time between consecutive `Timer::mark`s (ms) from timestamp queries.
    pub(crate) fn submit_timed(
        &self,
        record: impl FnOnce(vk::CommandBuffer, &mut Timer),
    ) -> Result<Vec<f64>> {
        self.submit_timed_with(record, &[], &[])
    }

    /// [`Gpu::submit_timed`] waiting on `waits` (semaphore, stage) and
    /// signalling `signals` (a swapchain image's acquire and present).
    pub(crate) fn submit_timed_with(
        &self,
        record: impl FnOnce(vk::CommandBuffer, &mut Timer),
        waits: &[(vk::Semaphore, vk::PipelineStageFlags)],
        signals: &[vk::Semaphore],
    ) -> Result<Vec<f64>> {
        let d = &self.shared.device;
        let cmd = self.cmd;
        let mut timer = Timer { gpu: self, next: 0 };
        // SAFETY: the command buffer is idle (every submission waits on the fence
        // before returning); the query pool and fence belong to this device.
        unsafe {
            d.reset_command_buffer(cmd, vk::CommandBufferResetFlags::empty())
                .map_err(vkerr("vkResetCommandBuffer"))?;
            d.begin_command_buffer(
                cmd,
                &vk::CommandBufferBeginInfo::default()
                    .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
            )
            .map_err(vkerr("vkBeginCommandBuffer"))?;
            d.cmd_reset_query_pool(cmd, self.queries, 0, MAX_TIMESTAMPS);
            d.cmd_write_timestamp(cmd, vk::PipelineStageFlags::TOP_OF_PIPE, self.queries, 0);
            timer.next = 1;
            record(cmd, &mut timer);
            d.end_command_buffer(cmd)
                .map_err(vkerr("vkEndCommandBuffer"))?;
            let cmds = [cmd];
            let (wait_sems, wait_stages): (Vec<_>, Vec<_>) = waits.iter().copied().unzip();
            let submit = [vk::SubmitInfo::default()
                .command_buffers(&cmds)
                .wait_semaphores(&wait_sems)
                .wait_dst_stage_mask(&wait_stages)
                .signal_semaphores(signals)];
            d.queue_submit(self.queue, &submit, self.fence)
                .map_err(vkerr("vkQueueSubmit"))?;
            d.wait_for_fences(&[self.fence], true, u64::MAX)
                .map_err(vkerr("vkWaitForFences"))?;
            d.reset_fences(&[self.fence])
                .map_err(vkerr("vkResetFences"))?;
            let n = timer.next as usize;
            let mut ts = vec![0u64; n];
            d.get_query_pool_results(
                self.queries,
                0,
                &mut ts,
                vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
            )
            .map_err(vkerr("vkGetQueryPoolResults"))?;
            Ok(ts
                .windows(2)
                .map(|w| {
                    (w[1].wrapping_sub(w[0]) & self.timestamp_mask) as f64
                        * self.timestamp_period_ns
                        * 1e-6
                })
                .collect())
        }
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
