//! The ring of submissions: command buffers, each with its fence, its
//! timestamp queries and its pipeline-statistics query, and the [`Timer`] a
//! recording marks its passes with. `submit.rs` submits through it.

use super::vkerr;
use crate::error::Result;
use ash::vk;
use std::cell::{Cell, RefCell};
use std::collections::BTreeMap;

/// Timestamps one submission may write.
pub(crate) const MAX_TIMESTAMPS: u32 = 16;
/// How many values one statistics query returns.
pub(crate) const STATISTICS: usize = 3;

/// Frames a path keeps recorded and submitted ahead of the one it waits for.
pub const FRAMES_IN_FLIGHT: usize = 2;

/// Command buffers in the ring: room for every submission of
/// [`FRAMES_IN_FLIGHT`] frames (a frame submits at most three: the compute
/// path's per-tet pass, its raster part and its resolve) and the uploads
/// between them.
const SLOTS: usize = 8;

/// Results kept for submissions nobody asked about yet, at most (the oldest
/// are dropped first).
pub(crate) const KEPT_RESULTS: usize = 64;

/// A submission, to wait for and read the results of.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub struct Ticket(pub(crate) u64);

/// A completed submission: the GPU ms between consecutive timestamps, and its
/// pipeline statistics (vertex invocations, clipping primitives, fragment
/// invocations) where it counted them.
#[derive(Debug, Clone, Default)]
pub struct Done {
    pub ms: Vec<f64>,
    pub statistics: Option<[u64; STATISTICS]>,
}

impl Done {
    /// The submission's GPU time (ms).
    pub fn total_ms(&self) -> f64 {
        self.ms.iter().sum()
    }
}

/// What a slot's submission in flight wrote.
#[derive(Clone, Copy)]
pub(crate) struct Pending {
    pub(crate) serial: u64,
    pub(crate) timestamps: u32,
    pub(crate) counted: bool,
}

/// One command buffer of the ring and what its submission uses.
pub(crate) struct Slot {
    pub(crate) cmd: vk::CommandBuffer,
    pub(crate) fence: vk::Fence,
    pub(crate) queries: vk::QueryPool,
    /// The pipeline-statistics query, where the device counts.
    pub(crate) statistics: Option<vk::QueryPool>,
    pub(crate) pending: Cell<Option<Pending>>,
}

/// The ring: its command pool, its slots, the next serial, the results of
/// completed submissions not yet asked for.
pub(crate) struct Ring {
    pool: vk::CommandPool,
    pub(crate) slots: Vec<Slot>,
    pub(crate) next: Cell<u64>,
    pub(crate) done: RefCell<BTreeMap<u64, Done>>,
}

/// What the pipeline-statistics query counts, in the order of its results (by bit).
const PIPELINE_STATISTICS: vk::QueryPipelineStatisticFlags =
    vk::QueryPipelineStatisticFlags::from_raw(
        vk::QueryPipelineStatisticFlags::VERTEX_SHADER_INVOCATIONS.as_raw()
            | vk::QueryPipelineStatisticFlags::CLIPPING_PRIMITIVES.as_raw()
            | vk::QueryPipelineStatisticFlags::FRAGMENT_SHADER_INVOCATIONS.as_raw(),
    );

impl Ring {
    /// The ring of queue family `qfi` (statistics queries where `counts`).
    pub(crate) fn new(d: &ash::Device, qfi: u32, counts: bool) -> Result<Ring> {
        // SAFETY: straightforward object creation on a valid device; the
        // handles are destroyed in `Ring::destroy`, which `Gpu::drop` calls.
        unsafe {
            let pool = d
                .create_command_pool(
                    &vk::CommandPoolCreateInfo::default()
                        .queue_family_index(qfi)
                        .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER),
                    None,
                )
                .map_err(vkerr("vkCreateCommandPool"))?;
            let mut ring = Ring {
                pool,
                slots: Vec::with_capacity(SLOTS),
                next: Cell::new(0),
                done: RefCell::new(BTreeMap::new()),
            };
            let cmds = d
                .allocate_command_buffers(
                    &vk::CommandBufferAllocateInfo::default()
                        .command_pool(pool)
                        .command_buffer_count(SLOTS as u32)
                        .level(vk::CommandBufferLevel::PRIMARY),
                )
                .map_err(vkerr("vkAllocateCommandBuffers"));
            let cmds = match cmds {
                Ok(c) => c,
                Err(e) => {
                    ring.destroy(d);
                    return Err(e);
                }
            };
            for cmd in cmds {
                match Self::slot(d, cmd, counts) {
                    Ok(s) => ring.slots.push(s),
                    Err(e) => {
                        ring.destroy(d);
                        return Err(e);
                    }
                }
            }
            Ok(ring)
        }
    }

    /// # Safety
    /// `d` is a valid device and `cmd` one of its command buffers.
    unsafe fn slot(d: &ash::Device, cmd: vk::CommandBuffer, counts: bool) -> Result<Slot> {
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
            .map_err(vkerr("vkCreateQueryPool"));
        let queries = match queries {
            Ok(q) => q,
            Err(e) => {
                d.destroy_fence(fence, None);
                return Err(e);
            }
        };
        let statistics = if counts {
            let made = d
                .create_query_pool(
                    &vk::QueryPoolCreateInfo::default()
                        .query_type(vk::QueryType::PIPELINE_STATISTICS)
                        .query_count(1)
                        .pipeline_statistics(PIPELINE_STATISTICS),
                    None,
                )
                .map_err(vkerr("vkCreateQueryPool"));
            match made {
                Ok(q) => Some(q),
                Err(e) => {
                    d.destroy_fence(fence, None);
                    d.destroy_query_pool(queries, None);
                    return Err(e);
                }
            }
        } else {
            None
        };
        Ok(Slot {
            cmd,
            fence,
            queries,
            statistics,
            pending: Cell::new(None),
        })
    }

    /// Destroys the ring's objects (the device idle).
    ///
    /// # Safety
    /// No submission of the ring is executing.
    pub(crate) unsafe fn destroy(&mut self, d: &ash::Device) {
        for s in self.slots.drain(..) {
            d.destroy_fence(s.fence, None);
            d.destroy_query_pool(s.queries, None);
            if let Some(q) = s.statistics {
                d.destroy_query_pool(q, None);
            }
        }
        d.destroy_command_pool(self.pool, None);
    }
}

/// Timestamps inside one submission: `mark` after each pass; and its
/// pipeline-statistics query around the draw pass it counts.
pub struct Timer<'a> {
    device: &'a ash::Device,
    pub(crate) next: u32,
    queries: vk::QueryPool,
    statistics: Option<vk::QueryPool>,
    /// Whether the statistics query was begun (and so has results).
    pub(crate) counted: bool,
}

impl Timer<'_> {
    pub(crate) fn new<'a>(device: &'a ash::Device, slot: &Slot) -> Timer<'a> {
        Timer {
            device,
            next: 0,
            queries: slot.queries,
            statistics: slot.statistics,
            counted: false,
        }
    }

    pub(crate) fn mark(&mut self, cmd: vk::CommandBuffer) {
        if self.next < MAX_TIMESTAMPS {
            // SAFETY: the query index is within the pool, which was reset at the
            // start of this command buffer.
            unsafe {
                self.device.cmd_write_timestamp(
                    cmd,
                    vk::PipelineStageFlags::BOTTOM_OF_PIPE,
                    self.queries,
                    self.next,
                );
            }
            self.next += 1;
        }
    }

    /// Begins counting the pass recorded next (outside a render pass), where
    /// the device counts and this submission counts nothing yet.
    pub(crate) fn begin_statistics(&mut self, cmd: vk::CommandBuffer) {
        if let (Some(q), false) = (self.statistics, self.counted) {
            // SAFETY: the pool was reset at the start of this command buffer.
            unsafe {
                self.device
                    .cmd_begin_query(cmd, q, 0, vk::QueryControlFlags::empty())
            };
            self.counted = true;
        }
    }

    /// Ends the count `begin_statistics` began.
    pub(crate) fn end_statistics(&mut self, cmd: vk::CommandBuffer) {
        if let (Some(q), true) = (self.statistics, self.counted) {
            // SAFETY: the query was begun in this command buffer.
            unsafe { self.device.cmd_end_query(cmd, q, 0) };
        }
    }
}
