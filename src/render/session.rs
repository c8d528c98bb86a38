//! The device of a run: opened on first use, borrowed by every GPU path.

use crate::error::{Error, Result};
use crate::gpu::Gpu;
use std::cell::OnceCell;

/// The device of a run, opened on first use and borrowed by every GPU path:
/// `render`, `bench`, `sweep` and the viewer open it once per process. This is
/// the one place a Vulkan device is opened.
pub struct Session {
    device: Option<String>,
    /// The viewer's window, which the device must also present to.
    window: Option<crate::gpu::WindowHandles>,
    gpu: OnceCell<Gpu>,
}

impl Session {
    /// A session for the first device whose name contains `device` (else the best).
    pub fn new(device: Option<String>) -> Session {
        Session {
            device,
            window: None,
            gpu: OnceCell::new(),
        }
    }
    /// A session whose device also presents to `window` (the viewer).
    pub fn presenting(device: Option<String>, window: crate::gpu::WindowHandles) -> Session {
        Session {
            device,
            window: Some(window),
            gpu: OnceCell::new(),
        }
    }
    /// The device, opened now if it is not yet.
    pub fn gpu(&self) -> Result<&Gpu> {
        if self.gpu.get().is_none() {
            let g = match self.window {
                Some(w) => Gpu::presenting(self.device.as_deref(), w)?,
                None => Gpu::new(self.device.as_deref())?,
            };
            let _ = self.gpu.set(g);
        }
        self.gpu
            .get()
            .ok_or_else(|| Error::Device("the device did not open".into()))
    }
    /// The device if a path opened it.
    pub fn opened(&self) -> Option<&Gpu> {
        self.gpu.get()
    }
    /// An error if the device's validation layer reported anything.
    pub fn check_validation(&self) -> Result<()> {
        self.opened().map_or(Ok(()), |g| g.check_validation())
    }
    /// Whether a scene's `--device` agrees with this session's.
    pub fn serves(&self, device: &Option<String>) -> Result<()> {
        if device.is_some() && *device != self.device {
            return Err(Error::usage(format!(
                "--device {}: one run uses one device ({})",
                device.as_deref().unwrap_or_default(),
                self.device.as_deref().unwrap_or("the default")
            )));
        }
        Ok(())
    }
}
