//! Compute pipelines and timed dispatches: one shader, its descriptor set and
//! push constants; dispatches in one submission, each made visible to the next
//! (and to later draws and copies) by a barrier.

use super::buffer::{memory_barrier, Buffer};
use super::context::Gpu;
use super::descriptors::{Binding, BindingKind};
use super::dispatch::record_dispatches;
pub use super::dispatch::{Dispatch, Groups};
use super::pipeline::Pipeline;
use super::target::Target;
use super::vkerr;
use crate::error::{Error, Result};
use ash::vk;

pub struct ComputeDesc<'a> {
    pub shader: &'a [u32],
    pub bindings: &'a [BindingKind],
    pub push_constant_bytes: u32,
}

/// A compute pipeline: the same type as a graphics one, bound at the compute
/// bind point.
pub type ComputePipeline = Pipeline;

/// A render target's image that a submission's dispatches read: copied first
/// into `buffer` at `offset` (a storage range of [`Target::image_bytes`]).
pub struct ImageIn<'a> {
    pub target: &'a Target,
    pub buffer: &'a Buffer,
    pub offset: u64,
}

impl Gpu {
    pub fn create_compute_pipeline(
        &self,
        desc: &ComputeDesc,
        resources: &[Binding],
    ) -> Result<ComputePipeline> {
        let mut p = self.pipeline_shell(
            desc.bindings,
            resources,
            desc.push_constant_bytes,
            vk::PipelineBindPoint::COMPUTE,
        )?;
        let (stage, layout) = (p.stages, p.layout);
        let module = self.create_shader_module(desc.shader)?;
        let ci = [vk::ComputePipelineCreateInfo::default()
            .stage(
                vk::PipelineShaderStageCreateInfo::default()
                    .stage(stage)
                    .module(module)
                    .name(c"main"),
            )
            .layout(layout)];
        // SAFETY: valid device, module and layout; the module is destroyed after
        // pipeline creation, the pipeline owned by `p`.
        let res = unsafe {
            let r = self
                .device()
                .create_compute_pipelines(vk::PipelineCache::null(), &ci, None);
            self.device().destroy_shader_module(module, None);
            r
        };
        p.raw = res.map_err(|(_, e)| vkerr("vkCreateComputePipelines")(e))?[0];
        Ok(p)
    }

    /// Runs `dispatches` in order in one submission; returns the GPU time (ms).
    pub fn dispatch(&self, dispatches: &[Dispatch]) -> Result<f64> {
        Ok(self.dispatch_each(dispatches)?.iter().sum())
    }

    /// [`Gpu::dispatch`], the GPU time of each dispatch (ms); of all of them
    /// in one, where there are more than the timestamp queries hold.
    pub fn dispatch_each(&self, dispatches: &[Dispatch]) -> Result<Vec<f64>> {
        let t = self.submit_dispatches(None, dispatches, None)?;
        Ok(self.wait(t)?.ms)
    }

    /// [`Gpu::dispatch_each`] without waiting: a frame's pass in flight.
    pub fn submit_dispatch_each(&self, dispatches: &[Dispatch]) -> Result<super::Ticket> {
        self.submit_dispatches(None, dispatches, None)
    }

    /// [`Gpu::submit_dispatch_each`], then, in the same submission, a copy of
    /// what the dispatches wrote: `len` bytes at `offset` of `src` to the start of
    /// `dst`, a host-visible read-back buffer the caller keeps (so a frame's
    /// counters come back without a submission or an allocation of their own).
    /// With `image_in`, that image is copied to its buffer first (in the first
    /// dispatch's time). Nothing waits: `dst` holds the copy once the
    /// submission completed.
    pub fn submit_dispatch_each_then_read(
        &self,
        image_in: Option<ImageIn>,
        dispatches: &[Dispatch],
        src: &Buffer,
        offset: u64,
        len: u64,
        dst: &Buffer,
    ) -> Result<super::Ticket> {
        if offset + len > src.size || len > dst.size || dst.mapped_ref().is_none() {
            return Err(Error::Device(format!(
                "a read-back of {len} bytes at {offset} from a buffer of {} into one of {}",
                src.size, dst.size
            )));
        }
        if let Some(i) = &image_in {
            if i.offset % 16 != 0 || i.offset + i.target.image_bytes() > i.buffer.size {
                return Err(Error::Device(format!(
                    "an image of {} bytes copied at {} into a buffer of {}",
                    i.target.image_bytes(),
                    i.offset,
                    i.buffer.size
                )));
            }
        }
        self.submit_dispatches(image_in, dispatches, Some((src.raw, offset, len, dst.raw)))
    }

    fn submit_dispatches(
        &self,
        image_in: Option<ImageIn>,
        dispatches: &[Dispatch],
        copy: Option<(vk::Buffer, u64, u64, vk::Buffer)>,
    ) -> Result<super::Ticket> {
        let each = dispatches.len() < super::ring::MAX_TIMESTAMPS as usize;
        self.check_dispatches(dispatches)?;
        let d = self.device().clone();
        let record = |cmd, timer: &mut super::ring::Timer| {
            // SAFETY: every handle belongs to this device and outlives the
            // submission (a resource's drop waits for the device); push sizes
            // and group counts were checked.
            unsafe {
                if let Some(i) = &image_in {
                    i.target.record_copy_to(&d, cmd, i.buffer.raw, i.offset);
                    memory_barrier(
                        &d,
                        cmd,
                        (
                            vk::PipelineStageFlags::TRANSFER,
                            vk::AccessFlags::TRANSFER_WRITE,
                        ),
                        (
                            vk::PipelineStageFlags::COMPUTE_SHADER,
                            vk::AccessFlags::SHADER_READ,
                        ),
                    );
                }
                record_dispatches(&d, cmd, dispatches, timer, each);
                if let Some((src, offset, len, dst)) = copy {
                    let region = [vk::BufferCopy {
                        src_offset: offset,
                        dst_offset: 0,
                        size: len,
                    }];
                    // The barrier above made the dispatches' writes visible to transfers.
                    d.cmd_copy_buffer(cmd, src, dst, &region);
                    super::buffer::host_read_barrier(&d, cmd);
                }
            }
        };
        self.submit_async(record, &[], &[])
    }
}
