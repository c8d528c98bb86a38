//! A path's frames in flight: each frame submitted and not yet finished, with
//! what its report needs once it completes (the passes the CPU ran for it,
//! whether its submission began with an upload), and the passes of the last
//! frame finished.

use super::Pass;
use crate::error::Result;
use crate::gpu::{Gpu, Ticket};
use std::collections::VecDeque;

/// One frame in flight.
struct Submitted {
    ticket: Ticket,
    /// The submission's first timed part is the frame's order upload.
    uploaded: bool,
    /// The frame's passes run on the CPU before it was submitted.
    passes: Vec<Pass>,
    /// The frame's sort on the device, submitted before its draw.
    sorted: Option<Ticket>,
}

/// A path's frames in flight, oldest first, and the last finished frame's passes.
#[derive(Default)]
pub struct InFlight {
    frames: VecDeque<Submitted>,
    last: Vec<Pass>,
}

impl InFlight {
    /// A frame submitted as `ticket` (its first timed part an order upload where
    /// `uploaded`), with the CPU passes run for it and its device sort, if any.
    pub fn push(
        &mut self,
        ticket: Ticket,
        uploaded: bool,
        passes: Vec<Pass>,
        sorted: Option<Ticket>,
    ) {
        self.frames.push_back(Submitted {
            ticket,
            uploaded,
            passes,
            sorted,
        });
    }

    /// Waits for the oldest frame in flight: its draw's GPU ms (the upload
    /// apart, as the frame's `order` pass), its counts kept as the device's
    /// last; `None` where no frame is in flight.
    pub fn finish(&mut self, gpu: &Gpu) -> Result<Option<f64>> {
        let Some(f) = self.frames.pop_front() else {
            return Ok(None);
        };
        let mut passes = f.passes;
        if let Some(t) = f.sorted {
            passes.push(Pass::new("sort", gpu.wait(t)?.total_ms(), true));
        }
        let done = gpu.wait(f.ticket)?;
        gpu.count_draw(&done);
        let upload = if f.uploaded {
            let ms = done.ms.first().copied().unwrap_or(0.0);
            passes.push(Pass::new("order", ms, true));
            ms
        } else {
            0.0
        };
        self.last = passes;
        Ok(Some(done.total_ms() - upload))
    }

    /// The passes of the last frame finished.
    pub fn passes(&self) -> Vec<Pass> {
        self.last.clone()
    }
}
