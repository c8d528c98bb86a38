//! Uploads recorded in a frame's own submission, so that a frame in flight
//! never has its data rewritten under it: bytes staged in one of
//! [`FRAMES_IN_FLIGHT`] staging buffers (each reused only after the frame
//! that last copied from it completed), or a few words written inline in the
//! command buffer.

use super::buffer::{transfer_barrier, Buffer, BufferUsage, MemoryLocation};
use super::context::Gpu;
use super::ring::{Ticket, FRAMES_IN_FLIGHT};
use crate::error::{Error, Result};
use ash::vk;

/// Bytes at most in one inline upload (`vkCmdUpdateBuffer`'s limit).
const INLINE_BYTES: usize = 65536;

/// A copy a frame's submission records before its passes.
pub enum Upload<'a> {
    /// `len` bytes from the start of `staging` to byte `offset` of `dst`.
    Staged {
        staging: &'a Buffer,
        dst: &'a Buffer,
        offset: u64,
        len: u64,
    },
    /// `bytes` (a multiple of 4, at most 64 KiB) to byte `offset` of `dst`,
    /// written from the command buffer itself.
    Inline {
        dst: &'a Buffer,
        offset: u64,
        bytes: Vec<u8>,
    },
}

impl Upload<'_> {
    fn check(&self) -> Result<()> {
        let (dst, offset, len) = match self {
            Upload::Staged {
                staging,
                dst,
                offset,
                len,
            } => {
                if *len > staging.size {
                    return Err(Error::Device(format!(
                        "an upload of {len} bytes from a staging buffer of {}",
                        staging.size
                    )));
                }
                (dst, *offset, *len)
            }
            Upload::Inline { dst, offset, bytes } => {
                if bytes.len() % 4 != 0 || bytes.len() > INLINE_BYTES || offset % 4 != 0 {
                    return Err(Error::Device(format!(
                        "an inline upload of {} bytes at {offset}",
                        bytes.len()
                    )));
                }
                (dst, *offset, bytes.len() as u64)
            }
        };
        if offset + len > dst.size {
            return Err(Error::Device(format!(
                "an upload of {len} bytes at {offset} past a buffer of {}",
                dst.size
            )));
        }
        Ok(())
    }
}

/// Checks `uploads` (before anything is recorded).
pub(crate) fn check_uploads(uploads: &[Upload]) -> Result<()> {
    uploads.iter().try_for_each(Upload::check)
}

/// Records `uploads`, then one barrier that makes them visible to every later
/// read.
///
/// # Safety
/// `cmd` is recording outside a render pass on `d`'s device; the uploads were
/// checked and their buffers outlive the submission.
pub(crate) unsafe fn record_uploads(d: &ash::Device, cmd: vk::CommandBuffer, uploads: &[Upload]) {
    for u in uploads {
        match u {
            Upload::Staged {
                staging,
                dst,
                offset,
                len,
            } => {
                let region = [vk::BufferCopy {
                    src_offset: 0,
                    dst_offset: *offset,
                    size: *len,
                }];
                d.cmd_copy_buffer(cmd, staging.raw, dst.raw, &region);
            }
            Upload::Inline { dst, offset, bytes } => {
                d.cmd_update_buffer(cmd, dst.raw, *offset, bytes);
            }
        }
    }
    if !uploads.is_empty() {
        transfer_barrier(d, cmd);
    }
}

/// A path's staging for the data it writes every frame: one buffer per frame
/// in flight, each with the submission that last copied from it.
#[derive(Default)]
pub struct FrameStaging {
    buffers: Vec<(Buffer, Option<Ticket>)>,
    next: usize,
}

impl FrameStaging {
    /// Fills `len` bytes of the next frame's staging buffer by `fill` (after
    /// the frame that last copied from it completed); returns its index.
    pub fn stage(&mut self, gpu: &Gpu, len: usize, fill: impl FnOnce(&mut [u8])) -> Result<usize> {
        // The buffers fill in turn, so `i` is at most their count.
        let i = self.next % FRAMES_IN_FLIGHT;
        self.next += 1;
        if let Some((_, used)) = self.buffers.get_mut(i) {
            if let Some(t) = used.take() {
                gpu.sync(t)?;
            }
        }
        if self.buffers.get(i).is_none_or(|(b, _)| b.size < len as u64) {
            // A larger one in its place (the other frame's buffer stays).
            let b = gpu.create_buffer(
                (len as u64).max(4),
                BufferUsage::Staging,
                MemoryLocation::CpuToGpu,
                None,
                "frame staging",
            )?;
            match self.buffers.get_mut(i) {
                Some(slot) => *slot = (b, None),
                None => self.buffers.push((b, None)),
            }
        }
        let m = self.buffers[i]
            .0
            .mapped()
            .ok_or_else(|| Error::Device("frame staging is not host-mapped".into()))?;
        fill(&mut m[..len]);
        Ok(i)
    }

    /// An upload of `len` bytes from staging `i` to `offset` of `dst`.
    pub fn upload<'a>(&'a self, i: usize, dst: &'a Buffer, offset: u64, len: usize) -> Upload<'a> {
        Upload::Staged {
            staging: &self.buffers[i].0,
            dst,
            offset,
            len: len as u64,
        }
    }

    /// Staging `i` is copied from by the submission of `ticket`.
    pub fn used_by(&mut self, i: usize, ticket: Ticket) {
        if let Some(b) = self.buffers.get_mut(i) {
            b.1 = Some(ticket);
        }
    }
}
