//! Buffers in `gpu-allocator` memory, and the one staging helper every upload
//! goes through.

use super::context::{Gpu, Shared};
use super::vkerr;
use crate::error::{Error, Result};
use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
use gpu_allocator::MemoryLocation;
use std::rc::Rc;

/// Staging chunk: uploads larger than this go through it piece by piece, so the
/// host never holds a second full copy of a large buffer.
pub const STAGING_BYTES: u64 = 64 << 20;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BufferUsage {
    /// Vertex data (also readable as a storage buffer by the modern path).
    Vertex,
    /// Storage buffer only.
    Storage,
    /// Staging source.
    Staging,
    /// Read-back destination.
    Readback,
}

/// Where a buffer lives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MemoryKind {
    /// Device-local: the analogue of the paper's vertex array range.
    Device,
    /// Host-visible memory read by the device each frame (plain vertex arrays).
    Host,
}

pub struct Buffer {
    shared: Rc<Shared>,
    pub(crate) raw: vk::Buffer,
    alloc: Option<Allocation>,
    pub size: u64,
    pub device_local: bool,
}

impl Drop for Buffer {
    fn drop(&mut self) {
        // SAFETY: callers wait for the queue before dropping resources (every
        // submission is synchronous), so the buffer is not in use.
        unsafe { self.shared.device.destroy_buffer(self.raw, None) };
        self.shared.free(self.alloc.take());
    }
}

impl Buffer {
    pub(crate) fn mapped(&mut self) -> Option<&mut [u8]> {
        self.alloc.as_mut().and_then(|a| a.mapped_slice_mut())
    }
    pub(crate) fn mapped_ref(&self) -> Option<&[u8]> {
        self.alloc.as_ref().and_then(|a| a.mapped_slice())
    }
}

impl Gpu {
    pub fn create_buffer(
        &self,
        size: u64,
        usage: BufferUsage,
        location: MemoryLocation,
        name: &str,
    ) -> Result<Buffer> {
        if size == 0 {
            return Err(Error::Device(format!("buffer '{name}' of size 0")));
        }
        if size > self.max_allocation {
            return Err(Error::Device(format!(
                "'{name}' needs {:.2} GB, more than this device allocates at once ({:.2} GB); use a smaller mesh, or --vertex-format i16 on the legacy path",
                size as f64 / 1e9,
                self.max_allocation as f64 / 1e9
            )));
        }
        let flags = match usage {
            BufferUsage::Vertex => {
                vk::BufferUsageFlags::VERTEX_BUFFER
                    | vk::BufferUsageFlags::STORAGE_BUFFER
                    | vk::BufferUsageFlags::TRANSFER_DST
            }
            BufferUsage::Storage => {
                vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_DST
            }
            BufferUsage::Staging => vk::BufferUsageFlags::TRANSFER_SRC,
            BufferUsage::Readback => vk::BufferUsageFlags::TRANSFER_DST,
        };
        let d = self.device();
        // SAFETY: valid device; the buffer is bound to memory below or destroyed.
        let raw = unsafe {
            d.create_buffer(
                &vk::BufferCreateInfo::default()
                    .size(size)
                    .usage(flags)
                    .sharing_mode(vk::SharingMode::EXCLUSIVE),
                None,
            )
        }
        .map_err(vkerr("vkCreateBuffer"))?;
        // SAFETY: raw is a valid buffer of this device.
        let requirements = unsafe { d.get_buffer_memory_requirements(raw) };
        let alloc = self
            .shared
            .allocator
            .borrow_mut()
            .as_mut()
            .ok_or_else(|| Error::Device("allocator gone".into()))?
            .allocate(&AllocationCreateDesc {
                name,
                requirements,
                location,
                linear: true,
                allocation_scheme: AllocationScheme::GpuAllocatorManaged,
            });
        let alloc = match alloc {
            Ok(a) => a,
            Err(e) => {
                // SAFETY: unbound buffer, never used.
                unsafe { d.destroy_buffer(raw, None) };
                return Err(Error::Device(format!(
                    "allocating {size} bytes for '{name}': {e}"
                )));
            }
        };
        let device_local = alloc
            .memory_properties()
            .contains(vk::MemoryPropertyFlags::DEVICE_LOCAL);
        // SAFETY: memory from the allocator satisfies the buffer's requirements.
        let bound = unsafe { d.bind_buffer_memory(raw, alloc.memory(), alloc.offset()) };
        let buf = Buffer {
            shared: self.shared.clone(),
            raw,
            alloc: Some(alloc),
            size,
            device_local,
        };
        bound.map_err(vkerr("vkBindBufferMemory"))?;
        Ok(buf)
    }

    /// Uploads `bytes` into a new buffer: device-local through staging (GPU copy
    /// time from timestamps returned, ms), or host-visible by a direct write (0 ms).
    pub fn upload_buffer(
        &self,
        bytes: &[u8],
        usage: BufferUsage,
        kind: MemoryKind,
        name: &str,
    ) -> Result<(Buffer, f64)> {
        let (b, _, ms) = self.upload_parts(&[bytes], usage, kind, name)?;
        Ok((b, ms))
    }

    /// Uploads several arrays into one device-local (or host-visible) buffer, each
    /// at an offset aligned to 256 bytes; returns the buffer, the offsets and the
    /// GPU copy time (ms). This is how one buffer holds all of a path's arrays.
    pub fn upload_parts(
        &self,
        parts: &[&[u8]],
        usage: BufferUsage,
        kind: MemoryKind,
        name: &str,
    ) -> Result<(Buffer, Vec<u64>, f64)> {
        let mut offsets = Vec::with_capacity(parts.len());
        let mut size = 0u64;
        for p in parts {
            offsets.push(size);
            size = (size + p.len() as u64).div_ceil(256) * 256;
        }
        let location = match kind {
            MemoryKind::Device => MemoryLocation::GpuOnly,
            MemoryKind::Host => MemoryLocation::CpuToGpu,
        };
        let mut dst = self.create_buffer(size.max(256), usage, location, name)?;
        let mut ms = 0.0;
        match kind {
            MemoryKind::Host => {
                let m = dst
                    .mapped()
                    .ok_or_else(|| Error::Device(format!("'{name}' is not host-mapped")))?;
                for (p, &o) in parts.iter().zip(&offsets) {
                    m[o as usize..o as usize + p.len()].copy_from_slice(p);
                }
            }
            MemoryKind::Device => {
                for (p, &o) in parts.iter().zip(&offsets) {
                    let raw = dst.raw;
                    ms += self.staged_copy(p, 1, |cmd, d, staging, off, len| {
                        let region = [vk::BufferCopy {
                            src_offset: 0,
                            dst_offset: o + off,
                            size: len,
                        }];
                        // SAFETY: both buffers are valid; the region lies inside both.
                        unsafe { d.cmd_copy_buffer(cmd, staging, raw, &region) };
                        transfer_barrier(d, cmd);
                    })?;
                }
            }
        }
        Ok((dst, offsets, ms))
    }

    /// The staging helper: copies `bytes` through one host-visible buffer of at
    /// most [`STAGING_BYTES`] (chunks a multiple of `align` bytes), calling
    /// `record(cmd, device, staging, offset, len)` for each chunk; returns the
    /// summed GPU copy time (ms) from timestamps.
    pub(crate) fn staged_copy(
        &self,
        bytes: &[u8],
        align: usize,
        record: impl Fn(vk::CommandBuffer, &ash::Device, vk::Buffer, u64, u64),
    ) -> Result<f64> {
        let align = align.max(1) as u64;
        let chunk = ((bytes.len() as u64).min(STAGING_BYTES.max(align)) / align * align).max(align);
        let mut staging = self.create_buffer(
            chunk,
            BufferUsage::Staging,
            MemoryLocation::CpuToGpu,
            "staging",
        )?;
        let mut total = 0.0;
        let mut off = 0usize;
        while off < bytes.len() {
            let len = (bytes.len() - off).min(chunk as usize);
            let m = staging
                .mapped()
                .ok_or_else(|| Error::Device("staging buffer is not host-mapped".into()))?;
            m[..len].copy_from_slice(&bytes[off..off + len]);
            let raw = staging.raw;
            let d = self.device().clone();
            let t = self.submit_timed(|cmd, timer| {
                record(cmd, &d, raw, off as u64, len as u64);
                timer.mark(cmd);
            })?;
            total += t.iter().sum::<f64>();
            off += len;
        }
        Ok(total)
    }
}

/// Makes transfer writes visible to every later read on the queue (later
/// submissions included: barriers order work in submission order).
pub(crate) fn transfer_barrier(d: &ash::Device, cmd: vk::CommandBuffer) {
    let mb = [vk::MemoryBarrier::default()
        .src_access_mask(vk::AccessFlags::TRANSFER_WRITE)
        .dst_access_mask(vk::AccessFlags::MEMORY_READ)];
    // SAFETY: a global memory barrier in a command buffer being recorded.
    unsafe {
        d.cmd_pipeline_barrier(
            cmd,
            vk::PipelineStageFlags::TRANSFER,
            vk::PipelineStageFlags::ALL_COMMANDS,
            vk::DependencyFlags::empty(),
            &mb,
            &[],
            &[],
        )
    };
}
