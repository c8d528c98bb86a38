//! Dispatches of compute pipelines: what one is (`Dispatch`, `Groups`), their
//! checks against the device, and their recording into a command buffer, each
//! followed by the barrier that makes its writes visible to later passes and
//! draws. Both compute submissions (`compute.rs`) and a draw after a pre-pass
//! (`target.rs`) record them.

use super::buffer::{memory_barrier, Buffer};
use super::context::Gpu;
use super::descriptors::BindingSet;
use super::pipeline::Pipeline;
use super::ring::Timer;
use crate::error::Result;
use ash::vk;

/// One dispatch of a compute pipeline.
pub struct Dispatch<'a> {
    pub pipeline: &'a Pipeline,
    /// The resources bound: the pipeline's own set where `None`.
    pub set: Option<&'a BindingSet>,
    pub groups: Groups<'a>,
    pub push: &'a [u8],
}

/// How many work groups a dispatch runs.
pub enum Groups<'a> {
    /// In x, y, z.
    Direct([u32; 3]),
    /// As an earlier pass wrote them: a `VkDispatchIndirectCommand` at this
    /// offset of the buffer (made with `BufferUsage::Indirect`), its counts within
    /// `maxComputeWorkGroupCount` by the writer's own bound.
    Indirect(&'a Buffer, u64),
}

impl Gpu {
    /// The work groups of `group` invocations each that cover `n`
    /// invocations, spread over x and y within the device's limits (a shader
    /// takes its index as `x + y · gl_NumWorkGroups.x · group`).
    pub fn groups_covering(&self, n: u32, group: u32) -> Groups<'static> {
        let g = n.div_ceil(group).max(1);
        let max = self.caps.limits.max_compute_work_group_count[0].min(65535);
        Groups::Direct([g.min(max), g.div_ceil(max), 1])
    }

    /// Each dispatch's pipeline, set, push constants and group counts checked
    /// against the device before anything is recorded.
    pub(super) fn check_dispatches(&self, dispatches: &[Dispatch]) -> Result<()> {
        let max = self.caps.limits.max_compute_work_group_count;
        for ds in dispatches {
            ds.pipeline
                .check_call(vk::PipelineBindPoint::COMPUTE, ds.set, ds.push)?;
            if let Groups::Direct(groups) = ds.groups {
                for (g, m) in groups.iter().zip(max) {
                    Gpu::within(
                        || "a dispatch".to_string(),
                        "maxComputeWorkGroupCount",
                        *g as u64,
                        m as u64,
                    )?;
                }
            }
        }
        Ok(())
    }
}

/// Records `dispatches` in order, each followed by a barrier making its writes
/// visible to every later reader, and a timestamp after each (`each`) or after
/// the last.
///
/// # Safety
/// `cmd` is recording on `d`'s device; the dispatches were checked
/// ([`Gpu::check_dispatches`]) and their resources outlive the submission.
pub(super) unsafe fn record_dispatches(
    d: &ash::Device,
    cmd: vk::CommandBuffer,
    dispatches: &[Dispatch],
    timer: &mut Timer,
    each: bool,
) {
    for (i, ds) in dispatches.iter().enumerate() {
        ds.pipeline.bind(cmd, ds.set, ds.push);
        match ds.groups {
            Groups::Direct([x, y, z]) => d.cmd_dispatch(cmd, x, y, z),
            Groups::Indirect(b, offset) => d.cmd_dispatch_indirect(cmd, b.raw, offset),
        }
        // The pass's writes to every later reader: passes, draws, copies.
        memory_barrier(
            d,
            cmd,
            (
                vk::PipelineStageFlags::COMPUTE_SHADER,
                vk::AccessFlags::SHADER_WRITE,
            ),
            (
                vk::PipelineStageFlags::COMPUTE_SHADER
                    | vk::PipelineStageFlags::DRAW_INDIRECT
                    | vk::PipelineStageFlags::VERTEX_INPUT
                    | vk::PipelineStageFlags::VERTEX_SHADER
                    | vk::PipelineStageFlags::FRAGMENT_SHADER
                    | vk::PipelineStageFlags::TRANSFER,
                vk::AccessFlags::SHADER_READ
                    | vk::AccessFlags::SHADER_WRITE
                    | vk::AccessFlags::INDIRECT_COMMAND_READ
                    | vk::AccessFlags::INDEX_READ
                    | vk::AccessFlags::VERTEX_ATTRIBUTE_READ
                    | vk::AccessFlags::TRANSFER_READ,
            ),
        );
        if each || i + 1 == dispatches.len() {
            timer.mark(cmd);
        }
    }
}
