//! Submissions and frames in flight: each submission takes the next command
//! buffer of the ring (`ring.rs`) and returns a [`Ticket`] at once; its times
//! and counts are read when it completes ([`Gpu::wait`]), so a frame can be
//! recorded and submitted while the one before it is still drawing. A slot of
//! the ring is reused only after its fence signalled (its results kept until
//! asked for), and every command buffer begins with a barrier after all
//! earlier work on the queue, so submissions in flight never race on the
//! device's memory.

use super::context::Gpu;
use super::ring::{Done, Pending, Slot, Ticket, Timer, KEPT_RESULTS, MAX_TIMESTAMPS, STATISTICS};
use super::vkerr;
use crate::error::{Error, Result};
use ash::vk;

impl Gpu {
    /// The slot of serial `serial`.
    fn slot_of(&self, serial: u64) -> &Slot {
        &self.ring.slots[(serial % self.ring.slots.len() as u64) as usize]
    }

    /// Waits for the submission in flight in `slot`, if any, and keeps its results.
    fn retire(&self, slot: &Slot) -> Result<()> {
        let Some(p) = slot.pending.get() else {
            return Ok(());
        };
        let d = self.device();
        // SAFETY: the fence and query pools belong to this device; the
        // submission that signals the fence was made.
        let done = unsafe {
            d.wait_for_fences(&[slot.fence], true, u64::MAX)
                .map_err(vkerr("vkWaitForFences"))?;
            d.reset_fences(&[slot.fence])
                .map_err(vkerr("vkResetFences"))?;
            slot.pending.set(None);
            self.shared.completed(p.serial);
            let mut ts = vec![0u64; p.timestamps as usize];
            d.get_query_pool_results(
                slot.queries,
                0,
                &mut ts,
                vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
            )
            .map_err(vkerr("vkGetQueryPoolResults"))?;
            let statistics = match (p.counted, slot.statistics) {
                (true, Some(q)) => {
                    // One query, its values together: ash reads as many
                    // queries as the slice has elements.
                    let mut v = [[0u64; STATISTICS]; 1];
                    d.get_query_pool_results(
                        q,
                        0,
                        &mut v,
                        vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
                    )
                    .map_err(vkerr("vkGetQueryPoolResults"))?;
                    Some(v[0])
                }
                _ => None,
            };
            Done {
                ms: self.intervals_ms(&ts),
                statistics,
            }
        };
        let mut kept = self.ring.done.borrow_mut();
        kept.insert(p.serial, done);
        while kept.len() > KEPT_RESULTS {
            kept.pop_first();
        }
        Ok(())
    }

    /// Records commands into the ring's next command buffer and submits them,
    /// waiting on `waits` (semaphore, stage) and signalling `signals`;
    /// returns at once. A recording that counts its pass brackets it with
    /// `Timer::begin_statistics` and `end_statistics`.
    pub(crate) fn submit_async(
        &self,
        record: impl FnOnce(vk::CommandBuffer, &mut Timer),
        waits: &[(vk::Semaphore, vk::PipelineStageFlags)],
        signals: &[vk::Semaphore],
    ) -> Result<Ticket> {
        let serial = self.ring.next.get();
        let slot = self.slot_of(serial);
        self.retire(slot)?;
        let d = self.device();
        let cmd = slot.cmd;
        let mut timer = Timer::new(d, slot);
        // SAFETY: the slot's command buffer is idle (retired above); its query
        // pools and fence belong to this device.
        unsafe {
            d.reset_command_buffer(cmd, vk::CommandBufferResetFlags::empty())
                .map_err(vkerr("vkResetCommandBuffer"))?;
            d.begin_command_buffer(
                cmd,
                &vk::CommandBufferBeginInfo::default()
                    .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
            )
            .map_err(vkerr("vkBeginCommandBuffer"))?;
            d.cmd_reset_query_pool(cmd, slot.queries, 0, MAX_TIMESTAMPS);
            if let Some(q) = slot.statistics {
                d.cmd_reset_query_pool(cmd, q, 0, 1);
            }
            // After every earlier submission's writes: submissions in flight
            // read and write the same buffers and targets in queue order.
            super::buffer::memory_barrier(
                d,
                cmd,
                (
                    vk::PipelineStageFlags::ALL_COMMANDS,
                    vk::AccessFlags::MEMORY_WRITE,
                ),
                (
                    vk::PipelineStageFlags::ALL_COMMANDS,
                    vk::AccessFlags::MEMORY_READ | vk::AccessFlags::MEMORY_WRITE,
                ),
            );
            d.cmd_write_timestamp(cmd, vk::PipelineStageFlags::TOP_OF_PIPE, slot.queries, 0);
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
            d.queue_submit(self.queue, &submit, slot.fence)
                .map_err(vkerr("vkQueueSubmit"))?;
        }
        slot.pending.set(Some(Pending {
            serial,
            timestamps: timer.next,
            counted: timer.counted,
        }));
        self.shared.submitted(serial);
        self.ring.next.set(serial + 1);
        Ok(Ticket(serial))
    }

    /// Waits for the submission of `ticket` and returns its results (once: a
    /// second wait for the same ticket is an error).
    pub fn wait(&self, ticket: Ticket) -> Result<Done> {
        self.sync(ticket)?;
        self.ring
            .done
            .borrow_mut()
            .remove(&ticket.0)
            .ok_or_else(|| {
                Error::Device(format!(
                    "the results of submission {} were already read or dropped",
                    ticket.0
                ))
            })
    }

    /// Waits for the submission of `ticket`, keeping its results for `wait`.
    pub fn sync(&self, ticket: Ticket) -> Result<()> {
        let slot = self.slot_of(ticket.0);
        if slot.pending.get().map(|p| p.serial) == Some(ticket.0) {
            self.retire(slot)?;
        }
        Ok(())
    }

    /// Records, submits and waits: the GPU time between consecutive
    /// `Timer::mark`s (ms).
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
        let t = self.submit_async(record, waits, signals)?;
        Ok(self.wait(t)?.ms)
    }

    /// Waits for every submission in flight (their results kept).
    pub fn settle(&self) -> Result<()> {
        for s in &self.ring.slots {
            self.retire(s)?;
        }
        Ok(())
    }
}
