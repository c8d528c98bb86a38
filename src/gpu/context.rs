//! Instance and device selection (headless, any Vulkan 1.2+ device), the
//! validation layer and its messages, the queue, one-shot submissions and GPU
//! timestamp queries around every pass.

use super::vkerr;
use crate::error::{Error, Result};
use ash::vk;
use gpu_allocator::vulkan::{Allocator, AllocatorCreateDesc};
use std::cell::RefCell;
use std::ffi::{c_void, CStr};
use std::rc::Rc;
use std::sync::{Arc, Mutex};

const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";
/// Timestamps one submission may write.
pub(crate) const MAX_TIMESTAMPS: u32 = 16;

/// The messages one instance's validation layer reported (warnings and errors):
/// each `Gpu` has its own, so tests running in parallel cannot blame each other.
type Sink = Arc<Mutex<Vec<String>>>;

/// Called by the validation layer with the instance's sink as user data.
///
/// SAFETY (of the body): the layer passes a valid callback-data pointer whose
/// `p_message` is a NUL-terminated string for the duration of the call, and
/// `user` is the `Mutex` of the sink that `Shared` keeps alive until after the
/// messenger is destroyed.
unsafe extern "system" fn debug_callback(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    _ty: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user: *mut c_void,
) -> vk::Bool32 {
    // SAFETY: see the function comment; a null pointer is checked.
    let msg = unsafe {
        if data.is_null() || (*data).p_message.is_null() {
            "(no message)".to_string()
        } else {
            CStr::from_ptr((*data).p_message)
                .to_string_lossy()
                .into_owned()
        }
    };
    if user.is_null() {
        return vk::FALSE;
    }
    // SAFETY: see the function comment.
    let sink = unsafe { &*(user as *const Mutex<Vec<String>>) };
    if let Ok(mut v) = sink.lock() {
        v.push(format!("{severity:?}: {msg}"));
    }
    vk::FALSE
}

/// The device and driver, as printed and written into reports.
#[derive(Debug, Clone, serde::Serialize)]
pub struct DeviceInfo {
    pub name: String,
    pub driver: String,
    pub api_version: String,
    pub validation: bool,
    pub device_type: String,
}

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

/// What the device can do, queried once when it is opened (as wgpu-hal does):
/// every later check reads these instead of asking the driver again.
#[derive(Debug, Clone)]
pub struct Capabilities {
    pub limits: vk::PhysicalDeviceLimits,
    /// The largest single allocation (Vulkan 1.1 maintenance3).
    pub max_allocation: u64,
    /// Property flags of each memory type.
    pub memory_types: Vec<vk::MemoryPropertyFlags>,
    /// Memory types that are host-visible and coherent but not device-local (a
    /// discrete GPU's system memory); 0 where the device has none (lavapipe).
    pub host_only_memory_types: u32,
    /// Pipeline-statistics queries (fragment-shader invocations).
    pub pipeline_statistics: bool,
    /// More than one draw per indirect call.
    pub multi_draw_indirect: bool,
    /// `atomicAdd` on f32 in storage buffers (VK_EXT_shader_atomic_float).
    pub float_atomic_add: bool,
    /// 64-bit integers and their atomics in storage buffers (shaderInt64,
    /// Vulkan 1.2's shaderBufferInt64Atomics).
    pub int64_atomics: bool,
    /// Invocations a subgroup runs in lockstep (Vulkan 1.1): the compute
    /// path's work group for a large tet.
    pub subgroup_size: u32,
    /// Format properties of every format `gpu/` uses.
    pub formats: Vec<(vk::Format, vk::FormatProperties)>,
}

impl Capabilities {
    /// The properties of `format` (queried at open; empty if never listed).
    pub fn format(&self, format: vk::Format) -> vk::FormatProperties {
        self.formats
            .iter()
            .find(|(f, _)| *f == format)
            .map(|(_, p)| *p)
            .unwrap_or_default()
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

fn device_type_name(t: vk::PhysicalDeviceType) -> &'static str {
    match t {
        vk::PhysicalDeviceType::DISCRETE_GPU => "discrete GPU",
        vk::PhysicalDeviceType::INTEGRATED_GPU => "integrated GPU",
        vk::PhysicalDeviceType::VIRTUAL_GPU => "virtual GPU",
        vk::PhysicalDeviceType::CPU => "CPU",
        _ => "other",
    }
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
        // SAFETY: enumeration on a valid instance.
        let pdevs = match unsafe { instance.enumerate_physical_devices() } {
            Ok(p) => p,
            Err(e) => {
                return Err(fail(
                    &instance,
                    &debug,
                    vkerr("vkEnumeratePhysicalDevices")(e),
                ))
            }
        };
        let mut candidates = Vec::new();
        let mut all_names = Vec::new();
        for pd in pdevs {
            // SAFETY: pd comes from this instance.
            let props = unsafe { instance.get_physical_device_properties(pd) };
            let name = props
                .device_name_as_c_str()
                .map(|c| c.to_string_lossy().into_owned())
                .unwrap_or_default();
            all_names.push(name.clone());
            if props.api_version < vk::API_VERSION_1_2 {
                continue;
            }
            if let Some(f) = filter {
                if !name.to_lowercase().contains(&f.to_lowercase()) {
                    continue;
                }
            }
            // SAFETY: as above.
            let families = unsafe { instance.get_physical_device_queue_family_properties(pd) };
            let presents = |i: usize| match &surface {
                // SAFETY: the surface and pd belong to this instance.
                Some((l, sf)) => unsafe {
                    l.get_physical_device_surface_support(pd, i as u32, *sf)
                        .unwrap_or(false)
                },
                None => true,
            };
            let Some(qfi) = families.iter().enumerate().position(|(i, q)| {
                q.queue_flags
                    .contains(vk::QueueFlags::GRAPHICS | vk::QueueFlags::COMPUTE)
                    && q.timestamp_valid_bits > 0
                    && presents(i)
            }) else {
                continue;
            };
            let rank = match props.device_type {
                vk::PhysicalDeviceType::DISCRETE_GPU => 0,
                vk::PhysicalDeviceType::INTEGRATED_GPU => 1,
                vk::PhysicalDeviceType::VIRTUAL_GPU => 2,
                vk::PhysicalDeviceType::CPU => 3,
                _ => 4,
            };
            candidates.push((
                rank,
                pd,
                qfi as u32,
                props,
                name,
                families[qfi].timestamp_valid_bits,
            ));
        }
        candidates.sort_by_key(|c| c.0);
        let Some((_, pdev, qfi, props, name, ts_bits)) = candidates.into_iter().next() else {
            let e = match filter {
                // A name the user chose that matches no device: their input (exit 2).
                Some(f) if !all_names.is_empty() => Error::usage(format!(
                    "no Vulkan 1.2 device whose name contains '{f}' (devices: {})",
                    all_names.join(", ")
                )),
                _ => Error::Device("no Vulkan 1.2 device with graphics, compute and timestamps; is mesa-vulkan-drivers (lavapipe) installed? run tools/setup.sh".into()),
            };
            return Err(fail(&instance, &debug, e));
        };
        let mut driver_props = vk::PhysicalDeviceDriverProperties::default();
        let mut m3 = vk::PhysicalDeviceMaintenance3Properties::default();
        let mut subgroup = vk::PhysicalDeviceSubgroupProperties::default();
        let mut props2 = vk::PhysicalDeviceProperties2::default()
            .push_next(&mut driver_props)
            .push_next(&mut m3)
            .push_next(&mut subgroup);
        // SAFETY: Vulkan 1.2 device; the chain points at a local.
        unsafe { instance.get_physical_device_properties2(pdev, &mut props2) };
        let driver = format!(
            "{} {}",
            driver_props
                .driver_name_as_c_str()
                .map(|c| c.to_string_lossy().into_owned())
                .unwrap_or_default(),
            driver_props
                .driver_info_as_c_str()
                .map(|c| c.to_string_lossy().into_owned())
                .unwrap_or_default()
        );
        let v = props.api_version;
        let info = DeviceInfo {
            name: name.clone(),
            driver: driver.trim().to_string(),
            api_version: format!(
                "{}.{}.{}",
                vk::api_version_major(v),
                vk::api_version_minor(v),
                vk::api_version_patch(v)
            ),
            validation,
            device_type: device_type_name(props.device_type).to_string(),
        };
        // Capabilities, once.
        // SAFETY: queries on a physical device of this instance.
        let (features, memory, formats) = unsafe {
            (
                instance.get_physical_device_features(pdev),
                instance.get_physical_device_memory_properties(pdev),
                super::KNOWN_FORMATS
                    .iter()
                    .map(|&f| (f, instance.get_physical_device_format_properties(pdev, f)))
                    .collect::<Vec<_>>(),
            )
        };
        let memory_types: Vec<vk::MemoryPropertyFlags> = memory.memory_types
            [..memory.memory_type_count as usize]
            .iter()
            .map(|t| t.property_flags)
            .collect();
        let host = vk::MemoryPropertyFlags::HOST_VISIBLE | vk::MemoryPropertyFlags::HOST_COHERENT;
        let host_only_memory_types = memory_types
            .iter()
            .enumerate()
            .filter(|(_, f)| f.contains(host) && !f.contains(vk::MemoryPropertyFlags::DEVICE_LOCAL))
            .fold(0u32, |m, (i, _)| m | (1 << i));
        // Atomics of the compute path: asked once, enabled where present.
        // SAFETY: enumeration on a physical device of this instance.
        let exts =
            unsafe { instance.enumerate_device_extension_properties(pdev) }.unwrap_or_default();
        let has_ext = |name: &std::ffi::CStr| {
            exts.iter().any(|e| {
                e.extension_name_as_c_str()
                    .map(|n| n == name)
                    .unwrap_or(false)
            })
        };
        let atomic_float_ext = has_ext(ash::ext::shader_atomic_float::NAME);
        let mut af = vk::PhysicalDeviceShaderAtomicFloatFeaturesEXT::default();
        let mut v12 = vk::PhysicalDeviceVulkan12Features::default();
        {
            let mut f2 = vk::PhysicalDeviceFeatures2::default().push_next(&mut v12);
            if atomic_float_ext {
                f2 = f2.push_next(&mut af);
            }
            // SAFETY: Vulkan 1.2 device; the chain points at locals.
            unsafe { instance.get_physical_device_features2(pdev, &mut f2) };
        }
        let float_atomic_add = atomic_float_ext && af.shader_buffer_float32_atomic_add == vk::TRUE;
        let int64_atomics =
            v12.shader_buffer_int64_atomics == vk::TRUE && features.shader_int64 == vk::TRUE;
        let caps = Capabilities {
            float_atomic_add,
            int64_atomics,
            limits: props.limits,
            max_allocation: m3.max_memory_allocation_size,
            memory_types,
            host_only_memory_types,
            pipeline_statistics: features.pipeline_statistics_query == vk::TRUE,
            multi_draw_indirect: features.multi_draw_indirect == vk::TRUE,
            subgroup_size: subgroup.subgroup_size.max(1),
            formats,
        };
        let enabled = vk::PhysicalDeviceFeatures::default()
            .shader_int64(caps.int64_atomics)
            .pipeline_statistics_query(caps.pipeline_statistics)
            .multi_draw_indirect(caps.multi_draw_indirect);
        let prio = [1.0f32];
        let qci = [vk::DeviceQueueCreateInfo::default()
            .queue_family_index(qfi)
            .queue_priorities(&prio)];
        let mut device_exts: Vec<*const i8> = if surface.is_some() {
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
        let device = match unsafe { instance.create_device(pdev, &dci, None) } {
            Ok(d) => d,
            Err(e) => return Err(fail(&instance, &debug, vkerr("vkCreateDevice")(e))),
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
