//! Buffers in `gpu-allocator` memory, and the one staging helper every upload
//! goes through.

use super::context::{Gpu, KeptBuffer, Shared};
use super::vkerr;
use crate::error::{Error, Result};
use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
pub use gpu_allocator::MemoryLocation;
use std::rc::Rc;

/// Staging chunk: uploads larger than this go through it piece by piece, so the
/// host never holds a second full copy of a large buffer.
pub const STAGING_BYTES: u64 = 64 << 20;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BufferUsage {
    /// Vertex data (also readable as a storage buffer by the modern path).
    Vertex,
    /// Storage buffer (read and written by shaders, copied from and to; also
    /// index data drawn with, such as a fixed strip pattern).
    Storage,
    /// Uniform buffer (small per-scene constants).
    Uniform,
    /// Index data (an order of vertices or cells).
    Index,
    /// Indirect draw or dispatch arguments (written by compute, read by draws).
    Indirect,
    /// Staging source.
    Staging,
    /// Read-back destination.
    Readback,
}

impl BufferUsage {
    fn flags(self) -> vk::BufferUsageFlags {
        use vk::BufferUsageFlags as F;
        // Every device buffer can be copied to (uploads) and from (read-back).
        let copies = F::TRANSFER_DST | F::TRANSFER_SRC;
        match self {
            BufferUsage::Vertex => {
                F::VERTEX_BUFFER | F::STORAGE_BUFFER | F::UNIFORM_BUFFER | F::INDEX_BUFFER | copies
            }
            BufferUsage::Storage => {
                F::STORAGE_BUFFER
                    | F::UNIFORM_BUFFER
                    | F::UNIFORM_TEXEL_BUFFER
                    | F::INDEX_BUFFER
                    | F::VERTEX_BUFFER
                    | copies
            }
            BufferUsage::Uniform => F::UNIFORM_BUFFER | copies,
            BufferUsage::Index => F::INDEX_BUFFER | F::STORAGE_BUFFER | copies,
            BufferUsage::Indirect => F::INDIRECT_BUFFER | F::STORAGE_BUFFER | copies,
            BufferUsage::Staging => F::TRANSFER_SRC,
            BufferUsage::Readback => F::TRANSFER_DST,
        }
    }
}

/// Where a buffer lives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MemoryKind {
    /// Device-local: the analogue of the paper's vertex array range.
    Device,
    /// Host memory read by the device each frame (plain vertex arrays): a memory
    /// type that is host-visible and *not* device-local where the device has one.
    Host,
}

impl MemoryKind {
    pub fn name(self) -> &'static str {
        match self {
            MemoryKind::Device => "device",
            MemoryKind::Host => "host",
        }
    }
}

/// The property flags of a buffer's memory, as reports name them.
pub fn memory_flags_name(f: vk::MemoryPropertyFlags) -> String {
    use vk::MemoryPropertyFlags as M;
    let names: Vec<&str> = [
        (M::DEVICE_LOCAL, "DEVICE_LOCAL"),
        (M::HOST_VISIBLE, "HOST_VISIBLE"),
        (M::HOST_COHERENT, "HOST_COHERENT"),
        (M::HOST_CACHED, "HOST_CACHED"),
    ]
    .iter()
    .filter(|(b, _)| f.contains(*b))
    .map(|(_, n)| *n)
    .collect();
    names.join("|")
}

pub struct Buffer {
    shared: Rc<Shared>,
    pub(crate) raw: vk::Buffer,
    alloc: Option<Allocation>,
    pub size: u64,
    pub device_local: bool,
    /// The memory type's property flags (`memory_flags_name` spells them).
    pub memory_flags: vk::MemoryPropertyFlags,
}

impl Drop for Buffer {
    fn drop(&mut self) {
        self.shared.quiesce();
        // SAFETY: the device finished every submission in flight (quiesce),
        // so the buffer is not in use.
        unsafe { self.shared.device.destroy_buffer(self.raw, None) };
        self.shared.free(self.alloc.take());
    }
}

impl Buffer {
    /// The buffer's raw parts, to keep for a later use; the `Buffer` is gone.
    pub(crate) fn into_kept(mut self) -> Option<KeptBuffer> {
        let raw = std::mem::replace(&mut self.raw, vk::Buffer::null());
        // Dropping `self` now destroys a null handle (a no-op) and frees nothing.
        self.alloc.take().map(|alloc| KeptBuffer {
            raw,
            alloc,
            size: self.size,
        })
    }

    /// A kept buffer in use again.
    pub(crate) fn from_kept(shared: &Rc<Shared>, k: KeptBuffer) -> Buffer {
        let memory_flags = k.alloc.memory_properties();
        Buffer {
            shared: shared.clone(),
            raw: k.raw,
            device_local: memory_flags.contains(vk::MemoryPropertyFlags::DEVICE_LOCAL),
            memory_flags,
            alloc: Some(k.alloc),
            size: k.size,
        }
    }

    pub(crate) fn mapped(&mut self) -> Option<&mut [u8]> {
        self.alloc.as_mut().and_then(|a| a.mapped_slice_mut())
    }
    pub(crate) fn mapped_ref(&self) -> Option<&[u8]> {
        self.alloc.as_ref().and_then(|a| a.mapped_slice())
    }
    /// Writes `bytes` at `offset` of a host-visible buffer (uniforms).
    pub fn write(&mut self, offset: u64, bytes: &[u8]) -> Result<()> {
        let end = offset as usize + bytes.len();
        let m = self
            .mapped()
            .ok_or_else(|| Error::Device("buffer is not host-mapped".into()))?;
        if end > m.len() {
            return Err(Error::Device(format!(
                "write of {} bytes at {offset} past a buffer of {}",
                bytes.len(),
                m.len()
            )));
        }
        m[offset as usize..end].copy_from_slice(bytes);
        Ok(())
    }
    pub fn memory_flags_name(&self) -> String {
        memory_flags_name(self.memory_flags)
    }
}

/// A part of a buffer being uploaded: bytes, or room of that many bytes that
/// no upload writes (its contents undefined until a pass writes them: a frame's
/// order, the device sort's pairs, the hull pre-pass's corners).
#[derive(Debug, Clone, Copy)]
pub enum Part<'a> {
    Data(&'a [u8]),
    Room(u64),
}

impl Part<'_> {
    pub fn len(&self) -> u64 {
        match self {
            Part::Data(d) => d.len() as u64,
            Part::Room(n) => *n,
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

impl Gpu {
    /// A buffer of `size` bytes in `location`; `kind` = `Some(Host)` restricts
    /// host memory to types that are not device-local where the device has them.
    pub fn create_buffer(
        &self,
        size: u64,
        usage: BufferUsage,
        location: MemoryLocation,
        kind: Option<MemoryKind>,
        name: &str,
    ) -> Result<Buffer> {
        if size == 0 {
            return Err(Error::Device(format!("buffer '{name}' of size 0")));
        }
        Gpu::within(
            || format!("buffer '{name}'"),
            "maxMemoryAllocationSize",
            size,
            self.caps.max_allocation,
        )?;
        let mut flags = usage.flags();
        if self.caps.buffer_device_address && flags.contains(vk::BufferUsageFlags::STORAGE_BUFFER) {
            flags |= vk::BufferUsageFlags::SHADER_DEVICE_ADDRESS;
        }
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
        let mut requirements = unsafe { d.get_buffer_memory_requirements(raw) };
        // Host memory that is not device-local, where the device has such a type:
        // gpu-allocator's CpuToGpu would prefer DEVICE_LOCAL|HOST_VISIBLE (VRAM
        // through a resizable BAR on a discrete GPU).
        if kind == Some(MemoryKind::Host) {
            let m = requirements.memory_type_bits & self.caps.host_only_memory_types;
            if m != 0 {
                requirements.memory_type_bits = m;
            }
        }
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
        let memory_flags = alloc.memory_properties();
        let device_local = memory_flags.contains(vk::MemoryPropertyFlags::DEVICE_LOCAL);
        // SAFETY: memory from the allocator satisfies the buffer's requirements.
        let bound = unsafe { d.bind_buffer_memory(raw, alloc.memory(), alloc.offset()) };
        let buf = Buffer {
            shared: self.shared.clone(),
            raw,
            alloc: Some(alloc),
            size,
            device_local,
            memory_flags,
        };
        bound.map_err(vkerr("vkBindBufferMemory"))?;
        Ok(buf)
    }

    /// The device address of byte `offset` of `buffer`, for shaders that read
    /// it through a pointer (`Capabilities::buffer_device_address`).
    pub fn device_address(&self, buffer: &Buffer, offset: u64) -> Result<u64> {
        if !self.caps.buffer_device_address {
            return Err(Error::Device("bufferDeviceAddress is not enabled".into()));
        }
        let info = vk::BufferDeviceAddressInfo::default().buffer(buffer.raw);
        // SAFETY: a storage buffer of this device, created with
        // SHADER_DEVICE_ADDRESS and bound to memory allocated with the address flag.
        let base = unsafe { self.device().get_buffer_device_address(&info) };
        Ok(base + offset)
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
        let (b, _, ms) = self.upload_parts(&[Part::Data(bytes)], usage, kind, name)?;
        Ok((b, ms))
    }

    /// Uploads several arrays (and rooms, left unwritten) into one device-local
    /// (or host-visible) buffer, each at an offset aligned to 256 bytes; returns the buffer, the offsets and the
    /// GPU copy time (ms). This is how one buffer holds all of a path's arrays.
    pub fn upload_parts(
        &self,
        parts: &[Part],
        usage: BufferUsage,
        kind: MemoryKind,
        name: &str,
    ) -> Result<(Buffer, Vec<u64>, f64)> {
        let mut offsets = Vec::with_capacity(parts.len());
        let mut size = 0u64;
        for p in parts {
            offsets.push(size);
            size = (size + p.len()).div_ceil(256) * 256;
        }
        // Rooms are allocated, never written here.
        let written = parts.iter().zip(&offsets).filter_map(|(p, &o)| match p {
            Part::Data(d) => Some((*d, o)),
            Part::Room(_) => None,
        });
        let location = match kind {
            MemoryKind::Device => MemoryLocation::GpuOnly,
            MemoryKind::Host => MemoryLocation::CpuToGpu,
        };
        let mut dst = self.create_buffer(size.max(256), usage, location, Some(kind), name)?;
        let mut ms = 0.0;
        let raw = dst.raw;
        match (kind, dst.mapped()) {
            (MemoryKind::Host, None) => {
                return Err(Error::Device(format!("'{name}' is not host-mapped")));
            }
            // Host-mapped memory is written where it is read, device memory
            // too where it is mapped (lavapipe's), as the layouts write
            // theirs: no staging buffer, no copy submitted and waited for.
            // Device memory's upload time is then the copy's on the CPU.
            (kind, Some(m)) => {
                let t0 = std::time::Instant::now();
                for (p, o) in written {
                    m[o as usize..o as usize + p.len()].copy_from_slice(p);
                }
                if kind == MemoryKind::Device {
                    ms = t0.elapsed().as_secs_f64() * 1e3;
                }
            }
            (MemoryKind::Device, None) => {
                for (p, o) in written {
                    ms += self.staged_write(raw, o, p, 1)?;
                }
            }
        }
        Ok((dst, offsets, ms))
    }

    /// Writes `bytes` at `offset` of an existing buffer (a per-frame order, say):
    /// a direct write where it is host-mapped, else a staged copy. Returns the
    /// GPU copy time (ms; 0 for a direct write).
    pub fn write_buffer(&self, buffer: &mut Buffer, offset: u64, bytes: &[u8]) -> Result<f64> {
        within_buffer(buffer, offset, bytes.len())?;
        if buffer.mapped().is_some() {
            buffer.write(offset, bytes)?;
            return Ok(0.0);
        }
        self.staged_write(buffer.raw, offset, bytes, 4)
    }

    /// Fills `len` bytes at `offset` of `buffer` by `fill`, in place where the
    /// buffer is host-mapped (no copy of its own), else through staging;
    /// returns the GPU copy time (ms, 0 when mapped).
    pub fn fill_buffer(
        &self,
        buffer: &mut Buffer,
        offset: u64,
        len: usize,
        fill: impl FnOnce(&mut [u8]),
    ) -> Result<f64> {
        within_buffer(buffer, offset, len)?;
        if let Some(m) = buffer.mapped() {
            fill(&mut m[offset as usize..offset as usize + len]);
            return Ok(0.0);
        }
        let mut bytes = vec![0u8; len];
        fill(&mut bytes);
        self.staged_write(buffer.raw, offset, &bytes, 4)
    }

    /// Copies `bytes` to byte `offset` of the device buffer `raw` through
    /// staging (chunks a multiple of `align`); returns the GPU copy time (ms).
    fn staged_write(
        &self,
        raw: vk::Buffer,
        offset: u64,
        bytes: &[u8],
        align: usize,
    ) -> Result<f64> {
        self.staged_copy(bytes, align, |cmd, d, staging, off, len| {
            let region = [vk::BufferCopy {
                src_offset: 0,
                dst_offset: offset + off,
                size: len,
            }];
            // SAFETY: both buffers are valid; the region lies inside both.
            unsafe { d.cmd_copy_buffer(cmd, staging, raw, &region) };
            transfer_barrier(d, cmd);
        })
    }

    /// The staging helper: copies `bytes` through one host-visible buffer of at
    /// most [`STAGING_BYTES`] or one allocation (chunks a multiple of `align` bytes), calling
    /// `record(cmd, device, staging, offset, len)` for each chunk; returns the
    /// summed GPU copy time (ms) from timestamps.
    pub(crate) fn staged_copy(
        &self,
        bytes: &[u8],
        align: usize,
        record: impl Fn(vk::CommandBuffer, &ash::Device, vk::Buffer, u64, u64),
    ) -> Result<f64> {
        let align = align.max(1) as u64;
        let most = STAGING_BYTES.min(self.caps.max_allocation).max(align);
        let chunk = ((bytes.len() as u64).min(most) / align * align).max(align);
        // The last copy's staging buffer where it is large enough (one allocation for
        // every frame's order, not one a frame), else a new one, kept in its place.
        let kept = self.staging.borrow_mut().take();
        let kept = kept.map(|k| Buffer::from_kept(&self.shared, k));
        let mut staging = match kept.filter(|b| b.size >= chunk) {
            Some(b) => b,
            None => self.create_buffer(
                chunk,
                BufferUsage::Staging,
                MemoryLocation::CpuToGpu,
                None,
                "staging",
            )?,
        };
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
        // submit_timed waited for the copies: the buffer is free for the next.
        *self.staging.borrow_mut() = staging.into_kept();
        Ok(total)
    }
}

impl Gpu {
    /// Copies `len` bytes at `offset` of a device buffer back to the host (what
    /// compute passes wrote).
    pub fn read_buffer(&self, buffer: &Buffer, offset: u64, len: u64) -> Result<Vec<u8>> {
        Ok(self.read_buffer_timed(buffer, offset, len)?.0)
    }

    /// [`Gpu::read_buffer`] and the copy's GPU time (ms).
    pub fn read_buffer_timed(
        &self,
        buffer: &Buffer,
        offset: u64,
        len: u64,
    ) -> Result<(Vec<u8>, f64)> {
        if offset + len > buffer.size || len == 0 {
            return Err(Error::Device(format!(
                "read of {len} bytes at {offset} from a buffer of {}",
                buffer.size
            )));
        }
        let dst = self.create_buffer(
            len,
            BufferUsage::Readback,
            MemoryLocation::GpuToCpu,
            None,
            "buffer read-back",
        )?;
        let (src, raw) = (buffer.raw, dst.raw);
        let d = self.device().clone();
        let t = self.submit_timed(|cmd, timer| {
            let region = [vk::BufferCopy {
                src_offset: offset,
                dst_offset: 0,
                size: len,
            }];
            // SAFETY: both buffers are valid; the region lies inside both.
            unsafe { d.cmd_copy_buffer(cmd, src, raw, &region) };
            host_read_barrier(&d, cmd);
            timer.mark(cmd);
        })?;
        let bytes = dst
            .mapped_ref()
            .map(|m| m[..len as usize].to_vec())
            .ok_or_else(|| Error::Device("read-back buffer is not host-mapped".into()))?;
        Ok((bytes, t.iter().sum()))
    }
}

/// A global memory barrier: the writes of `src` (its stages, its accesses)
/// made visible to the accesses of `dst` in its stages.
pub(crate) fn memory_barrier(
    d: &ash::Device,
    cmd: vk::CommandBuffer,
    src: (vk::PipelineStageFlags, vk::AccessFlags),
    dst: (vk::PipelineStageFlags, vk::AccessFlags),
) {
    let mb = [vk::MemoryBarrier::default()
        .src_access_mask(src.1)
        .dst_access_mask(dst.1)];
    // SAFETY: a global memory barrier in a command buffer being recorded.
    unsafe {
        d.cmd_pipeline_barrier(
            cmd,
            src.0,
            dst.0,
            vk::DependencyFlags::empty(),
            &mb,
            &[],
            &[],
        )
    };
}

/// Makes transfer writes visible to the host (after a copy for read-back).
pub(crate) fn host_read_barrier(d: &ash::Device, cmd: vk::CommandBuffer) {
    memory_barrier(
        d,
        cmd,
        (
            vk::PipelineStageFlags::TRANSFER,
            vk::AccessFlags::TRANSFER_WRITE,
        ),
        (vk::PipelineStageFlags::HOST, vk::AccessFlags::HOST_READ),
    );
}

/// Makes transfer writes visible to every later read on the queue (later
/// submissions included: barriers order work in submission order).
pub(crate) fn transfer_barrier(d: &ash::Device, cmd: vk::CommandBuffer) {
    memory_barrier(
        d,
        cmd,
        (
            vk::PipelineStageFlags::TRANSFER,
            vk::AccessFlags::TRANSFER_WRITE,
        ),
        (
            vk::PipelineStageFlags::ALL_COMMANDS,
            vk::AccessFlags::MEMORY_READ,
        ),
    );
}

/// A write of `len` bytes at `offset` must end inside `buffer`.
fn within_buffer(buffer: &Buffer, offset: u64, len: usize) -> Result<()> {
    if offset + len as u64 > buffer.size {
        return Err(Error::Device(format!(
            "write of {len} bytes at {offset} past a buffer of {}",
            buffer.size
        )));
    }
    Ok(())
}
