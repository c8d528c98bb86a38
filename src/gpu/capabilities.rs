//! Choosing the physical device (headless, any Vulkan 1.2+ device, a discrete
//! GPU first), and asking it once what it can do (as wgpu-hal does): every later
//! check reads its [`Capabilities`] instead of asking the driver again.

use super::vkerr;
use crate::error::{Error, Result};
use ash::vk;

/// The device and driver, as printed and written into reports.
#[derive(Debug, Clone, serde::Serialize)]
pub struct DeviceInfo {
    pub name: String,
    pub driver: String,
    pub api_version: String,
    pub validation: bool,
    pub device_type: String,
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
    /// Bytes of the largest device-local memory heap, what a path's buffers
    /// may take in all; none where the device's memory is the host's (lavapipe
    /// reports a nominal 2 GiB heap that allocations pass) unless
    /// `CELLPROJ_LIMITS` sets one.
    pub heap_bound: Option<u64>,
    /// Whether the device's memory is the host's (a CPU device: lavapipe), so
    /// that what the host has left bounds it too.
    pub memory_is_host: bool,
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
    /// Shaders read buffers through their device addresses (Vulkan 1.2's
    /// bufferDeviceAddress): how a pass reads any cell of a mesh whose arrays
    /// span several bindings.
    pub buffer_device_address: bool,
    /// Invocations a subgroup runs in lockstep (Vulkan 1.1): the compute
    /// path's work group for a large tet.
    pub subgroup_size: u32,
    /// Format properties of every format `gpu/` uses.
    pub formats: Vec<(vk::Format, vk::FormatProperties)>,
}

/// The test setting that lowers the device's buffer limits, so that small
/// meshes split as large ones do on a real device:
/// `CELLPROJ_LIMITS=storage-range=BYTES,allocation=BYTES,heap=BYTES` (any of
/// them; a limit is only ever lowered). docs/testing.md describes it.
pub const LIMITS_VAR: &str = "CELLPROJ_LIMITS";

impl Capabilities {
    /// Lowers `maxStorageBufferRange` and `maxMemoryAllocationSize` as
    /// [`LIMITS_VAR`] asks; a value it cannot read is a usage error naming it.
    pub(crate) fn lower_to_test_limits(&mut self) -> Result<()> {
        let Ok(spec) = std::env::var(LIMITS_VAR) else {
            return Ok(());
        };
        for item in spec.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let bad = || {
                Error::usage(format!(
                    "{LIMITS_VAR}: '{item}' is not storage-range=BYTES, allocation=BYTES or heap=BYTES (BYTES at least 256)"
                ))
            };
            let (key, value) = item.split_once('=').ok_or_else(bad)?;
            let bytes: u64 = value.trim().parse().map_err(|_| bad())?;
            if bytes < 256 {
                return Err(bad());
            }
            match key.trim() {
                "storage-range" => {
                    let r = &mut self.limits.max_storage_buffer_range;
                    *r = (*r as u64).min(bytes) as u32;
                }
                "allocation" => self.max_allocation = self.max_allocation.min(bytes),
                "heap" => self.heap_bound = Some(self.heap_bound.map_or(bytes, |h| h.min(bytes))),
                _ => return Err(bad()),
            }
        }
        Ok(())
    }

    /// The properties of `format` (queried at open; empty if never listed).
    pub fn format(&self, format: vk::Format) -> vk::FormatProperties {
        self.formats
            .iter()
            .find(|(f, _)| *f == format)
            .map(|(_, p)| *p)
            .unwrap_or_default()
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

/// The physical device chosen, with its queue family (graphics, compute,
/// timestamps, and presenting where a surface is given).
pub(crate) struct Chosen {
    pub pdev: vk::PhysicalDevice,
    pub qfi: u32,
    pub props: vk::PhysicalDeviceProperties,
    pub name: String,
    pub timestamp_bits: u32,
}

/// The best Vulkan 1.2 device whose name contains `filter` (discrete, then
/// integrated, virtual, CPU), with a queue family that draws, computes, writes
/// timestamps and presents to `surface` where given.
pub(crate) fn choose_device(
    instance: &ash::Instance,
    filter: Option<&str>,
    surface: Option<&(ash::khr::surface::Instance, vk::SurfaceKHR)>,
) -> Result<Chosen> {
    // SAFETY: enumeration on a valid instance.
    let pdevs = match unsafe { instance.enumerate_physical_devices() } {
        Ok(p) => p,
        Err(e) => return Err(vkerr("vkEnumeratePhysicalDevices")(e)),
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
        let presents = |i: usize| match surface {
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
    let Some((_, pdev, qfi, props, name, timestamp_bits)) = candidates.into_iter().next() else {
        let e = match filter {
            // A name the user chose that matches no device: their input (exit 2).
            Some(f) if !all_names.is_empty() => Error::usage(format!(
                "no Vulkan 1.2 device whose name contains '{f}' (devices: {})",
                all_names.join(", ")
            )),
            _ => Error::Device("no Vulkan 1.2 device with graphics, compute and timestamps; is mesa-vulkan-drivers (lavapipe) installed? run tools/setup.sh".into()),
        };
        return Err(e);
    };
    Ok(Chosen {
        pdev,
        qfi,
        props,
        name,
        timestamp_bits,
    })
}

/// The device's name, driver and API version, and its capabilities, queried once.
pub(crate) fn query(
    instance: &ash::Instance,
    c: &Chosen,
    validation: bool,
) -> (DeviceInfo, Capabilities) {
    let (pdev, props) = (c.pdev, c.props);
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
        name: c.name.clone(),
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
    let exts = unsafe { instance.enumerate_device_extension_properties(pdev) }.unwrap_or_default();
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
    let device_heap_bytes = memory.memory_heaps[..memory.memory_heap_count as usize]
        .iter()
        .filter(|h| h.flags.contains(vk::MemoryHeapFlags::DEVICE_LOCAL))
        .map(|h| h.size)
        .max()
        .unwrap_or(u64::MAX);
    let memory_is_host = props.device_type == vk::PhysicalDeviceType::CPU;
    let caps = Capabilities {
        heap_bound: (!memory_is_host).then_some(device_heap_bytes),
        memory_is_host,
        buffer_device_address: v12.buffer_device_address == vk::TRUE
            && features.shader_int64 == vk::TRUE,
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
    (info, caps)
}
