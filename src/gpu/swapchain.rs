//! A window's swapchain: images the viewer fills with a frame's display bytes
//! — computed on the device by its display pass, or copied from the host (a
//! still) — and presents, and reads back for `--screenshot`. Frames in
//! flight: an acquire semaphore per frame in flight, a semaphore per image
//! for its presentation.

use super::buffer::{BufferUsage, MemoryLocation};
use super::context::{Gpu, Shared};
use super::vkerr;
use crate::error::{Error, Result};
use ash::vk;
use std::rc::Rc;

pub struct Swapchain {
    shared: Rc<Shared>,
    loader: ash::khr::swapchain::Device,
    raw: vk::SwapchainKHR,
    images: Vec<vk::Image>,
    pub format: vk::Format,
    pub width: u32,
    pub height: u32,
    /// Acquire semaphores, one per frame in flight, each with the submission
    /// that last waited on it; the next to use.
    acquired: Vec<(vk::Semaphore, Option<super::Ticket>)>,
    next_acquire: usize,
    /// Per image: signalled when its copy is done, waited on by its present.
    copied: Vec<vk::Semaphore>,
    /// The image presented last (for the screenshot).
    last: Option<u32>,
}

impl Drop for Swapchain {
    fn drop(&mut self) {
        // SAFETY: the device is idle before the swapchain and its semaphores go.
        unsafe {
            let _ = self.shared.device.device_wait_idle();
            self.loader.destroy_swapchain(self.raw, None);
            for (s, _) in &self.acquired {
                self.shared.device.destroy_semaphore(*s, None);
            }
            for s in &self.copied {
                self.shared.device.destroy_semaphore(*s, None);
            }
        }
    }
}

/// What presenting a frame found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Presented {
    Shown,
    /// The window changed size: make a new swapchain.
    OutOfDate,
}

/// A layout transition of a whole colour image.
fn barrier(
    d: &ash::Device,
    cmd: vk::CommandBuffer,
    image: vk::Image,
    (from, to): (vk::ImageLayout, vk::ImageLayout),
    (src, dst): (vk::AccessFlags, vk::AccessFlags),
) {
    let b = [vk::ImageMemoryBarrier::default()
        .old_layout(from)
        .new_layout(to)
        .src_access_mask(src)
        .dst_access_mask(dst)
        .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .image(image)
        .subresource_range(vk::ImageSubresourceRange {
            aspect_mask: vk::ImageAspectFlags::COLOR,
            base_mip_level: 0,
            level_count: 1,
            base_array_layer: 0,
            layer_count: 1,
        })];
    // SAFETY: a barrier in a command buffer being recorded.
    unsafe {
        d.cmd_pipeline_barrier(
            cmd,
            vk::PipelineStageFlags::ALL_COMMANDS,
            vk::PipelineStageFlags::ALL_COMMANDS,
            vk::DependencyFlags::empty(),
            &[],
            &[],
            &b,
        )
    };
}

fn region(width: u32, height: u32) -> [vk::BufferImageCopy; 1] {
    [vk::BufferImageCopy {
        buffer_offset: 0,
        buffer_row_length: 0,
        buffer_image_height: 0,
        image_subresource: vk::ImageSubresourceLayers {
            aspect_mask: vk::ImageAspectFlags::COLOR,
            mip_level: 0,
            base_array_layer: 0,
            layer_count: 1,
        },
        image_offset: vk::Offset3D { x: 0, y: 0, z: 0 },
        image_extent: vk::Extent3D {
            width,
            height,
            depth: 1,
        },
    }]
}

impl Gpu {
    /// A swapchain for the device's window of `width × height` (the surface's
    /// own extent where it fixes one), replacing `old`.
    pub fn create_swapchain(
        &self,
        width: u32,
        height: u32,
        old: Option<&Swapchain>,
    ) -> Result<Swapchain> {
        let (sl, surface) = self
            .shared
            .surface
            .as_ref()
            .ok_or_else(|| Error::Device("this device was not opened for a window".into()))?;
        let pd = self.physical_device;
        // SAFETY: queries on this instance's surface and physical device.
        let (caps, formats) = unsafe {
            (
                sl.get_physical_device_surface_capabilities(pd, *surface)
                    .map_err(vkerr("vkGetPhysicalDeviceSurfaceCapabilitiesKHR"))?,
                sl.get_physical_device_surface_formats(pd, *surface)
                    .map_err(vkerr("vkGetPhysicalDeviceSurfaceFormatsKHR"))?,
            )
        };
        // Bytes are copied in as they are: an 8-bit UNORM format, BGRA or RGBA.
        let format = formats
            .iter()
            .find(|f| f.format == vk::Format::B8G8R8A8_UNORM)
            .or_else(|| {
                formats
                    .iter()
                    .find(|f| f.format == vk::Format::R8G8B8A8_UNORM)
            })
            .copied()
            .ok_or_else(|| {
                Error::Device(format!(
                    "the window offers no 8-bit UNORM format ({:?})",
                    formats.iter().map(|f| f.format).collect::<Vec<_>>()
                ))
            })?;
        let usage = vk::ImageUsageFlags::TRANSFER_DST | vk::ImageUsageFlags::TRANSFER_SRC;
        if !caps.supported_usage_flags.contains(usage) {
            return Err(Error::Device(
                "the window's images cannot be copied to and from".into(),
            ));
        }
        let extent = if caps.current_extent.width != u32::MAX {
            caps.current_extent
        } else {
            vk::Extent2D {
                width: width.clamp(caps.min_image_extent.width, caps.max_image_extent.width),
                height: height.clamp(caps.min_image_extent.height, caps.max_image_extent.height),
            }
        };
        let count = if caps.max_image_count > 0 {
            (caps.min_image_count + 1).min(caps.max_image_count)
        } else {
            caps.min_image_count + 1
        };
        let loader = ash::khr::swapchain::Device::new(&self.shared.instance, &self.shared.device);
        let ci = vk::SwapchainCreateInfoKHR::default()
            .surface(*surface)
            .min_image_count(count)
            .image_format(format.format)
            .image_color_space(format.color_space)
            .image_extent(extent)
            .image_array_layers(1)
            .image_usage(usage)
            .image_sharing_mode(vk::SharingMode::EXCLUSIVE)
            .pre_transform(caps.current_transform)
            .composite_alpha(vk::CompositeAlphaFlagsKHR::OPAQUE)
            .present_mode(vk::PresentModeKHR::FIFO)
            .clipped(true)
            .old_swapchain(old.map(|o| o.raw).unwrap_or_default());
        // SAFETY: the create info points at locals; the surface is this device's.
        unsafe {
            let raw = loader
                .create_swapchain(&ci, None)
                .map_err(vkerr("vkCreateSwapchainKHR"))?;
            let images = loader
                .get_swapchain_images(raw)
                .map_err(vkerr("vkGetSwapchainImagesKHR"))?;
            let sem = || {
                self.shared
                    .device
                    .create_semaphore(&vk::SemaphoreCreateInfo::default(), None)
                    .map_err(vkerr("vkCreateSemaphore"))
            };
            let acquired = (0..super::FRAMES_IN_FLIGHT)
                .map(|_| sem().map(|s| (s, None)))
                .collect::<Result<Vec<_>>>()?;
            let copied = images.iter().map(|_| sem()).collect::<Result<Vec<_>>>()?;
            Ok(Swapchain {
                shared: self.shared.clone(),
                loader,
                raw,
                images,
                format: format.format,
                width: extent.width,
                height: extent.height,
                acquired,
                next_acquire: 0,
                copied,
                last: None,
            })
        }
    }

    /// Shows `rgb` (8-bit RGB, `width × height`, row 0 at the top) in the next
    /// swapchain image; what does not fit is cut, what is not covered black.
    pub fn present(
        &self,
        sc: &mut Swapchain,
        rgb: &[u8],
        width: u32,
        height: u32,
    ) -> Result<Presented> {
        let (w, h) = (sc.width, sc.height);
        let bgra = sc.format == vk::Format::B8G8R8A8_UNORM;
        let mut bytes = vec![0u8; (w * h * 4) as usize];
        for y in 0..h.min(height) {
            for x in 0..w.min(width) {
                let s = ((y * width + x) * 3) as usize;
                let d = ((y * w + x) * 4) as usize;
                let (r, g, b) = (rgb[s], rgb[s + 1], rgb[s + 2]);
                bytes[d..d + 4].copy_from_slice(&if bgra {
                    [b, g, r, 255]
                } else {
                    [r, g, b, 255]
                });
            }
        }
        let mut staging = self.create_buffer(
            bytes.len() as u64,
            BufferUsage::Staging,
            MemoryLocation::CpuToGpu,
            None,
            "frame staging",
        )?;
        staging.write(0, &bytes)?;
        let src = staging.raw;
        // The copy waits for the staging buffer (it is dropped after).
        let shown = self.present_with(sc, |_, _| {}, src)?;
        self.settle()?;
        Ok(shown)
    }

    /// Shows the window's pixels the device computed, in one submission that
    /// nothing waits for (frames in flight): `image_in` copied to its buffer,
    /// `zero` (a buffer range) cleared, `dispatches` in order (each followed by
    /// a barrier) writing `pixels` (packed 8-bit in the swapchain's channel
    /// order, the window's `width × height`), then the copy into the next image
    /// and its presentation.
    pub fn present_computed(
        &self,
        sc: &mut Swapchain,
        image_in: Option<super::ImageIn>,
        zero: (&super::Buffer, u64, u64),
        dispatches: &[super::Dispatch],
        pixels: &super::Buffer,
    ) -> Result<Presented> {
        let need = sc.width as u64 * sc.height as u64 * 4;
        if pixels.size < need {
            return Err(Error::Device(format!(
                "{} bytes of pixels for a {}×{} window",
                pixels.size, sc.width, sc.height
            )));
        }
        if zero.1 + zero.2 > zero.0.size {
            return Err(Error::Device(format!(
                "a clear of {} bytes at {} past a buffer of {}",
                zero.2, zero.1, zero.0.size
            )));
        }
        if let Some(i) = &image_in {
            if i.offset + i.target.image_bytes() > i.buffer.size {
                return Err(Error::Device("a display image past its buffer".into()));
            }
        }
        self.check_dispatches(dispatches)?;
        let d = self.shared.device.clone();
        let prepare = |cmd, timer: &mut super::ring::Timer| {
            // SAFETY: the ranges were checked above and the dispatches by
            // check_dispatches; every resource outlives the submission (a
            // resource's drop waits for the device).
            unsafe {
                if let Some(i) = &image_in {
                    i.target.record_copy_to(&d, cmd, i.buffer.raw, i.offset);
                }
                d.cmd_fill_buffer(cmd, zero.0.raw, zero.1, zero.2, 0);
                super::buffer::memory_barrier(
                    &d,
                    cmd,
                    (
                        vk::PipelineStageFlags::TRANSFER,
                        vk::AccessFlags::TRANSFER_WRITE,
                    ),
                    (
                        vk::PipelineStageFlags::COMPUTE_SHADER,
                        vk::AccessFlags::SHADER_READ | vk::AccessFlags::SHADER_WRITE,
                    ),
                );
                super::dispatch::record_dispatches(&d, cmd, dispatches, timer, false);
            }
        };
        self.present_with(sc, prepare, pixels.raw)
    }

    fn present_with(
        &self,
        sc: &mut Swapchain,
        prepare: impl FnOnce(vk::CommandBuffer, &mut super::ring::Timer),
        src: vk::Buffer,
    ) -> Result<Presented> {
        let (w, h) = (sc.width, sc.height);
        // The semaphore of the frame before last is free once its frame is done.
        let slot = sc.next_acquire % sc.acquired.len();
        sc.next_acquire += 1;
        if let Some(t) = sc.acquired[slot].1.take() {
            self.sync(t)?;
        }
        let acquired = sc.acquired[slot].0;
        // SAFETY: the swapchain and semaphore are this device's.
        let index = match unsafe {
            sc.loader
                .acquire_next_image(sc.raw, u64::MAX, acquired, vk::Fence::null())
        } {
            Ok((i, _)) => i,
            Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => return Ok(Presented::OutOfDate),
            Err(e) => return Err(vkerr("vkAcquireNextImageKHR")(e)),
        };
        let image = sc.images[index as usize];
        let copied = sc.copied[index as usize];
        let d = self.shared.device.clone();
        let ticket = self.submit_async(
            |cmd, timer| {
                prepare(cmd, timer);
                barrier(
                    &d,
                    cmd,
                    image,
                    (
                        vk::ImageLayout::UNDEFINED,
                        vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                    ),
                    (vk::AccessFlags::empty(), vk::AccessFlags::TRANSFER_WRITE),
                );
                // SAFETY: the source buffer holds w·h texels; the image is in
                // TRANSFER_DST layout.
                unsafe {
                    d.cmd_copy_buffer_to_image(
                        cmd,
                        src,
                        image,
                        vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                        &region(w, h),
                    )
                };
                barrier(
                    &d,
                    cmd,
                    image,
                    (
                        vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                        vk::ImageLayout::PRESENT_SRC_KHR,
                    ),
                    (
                        vk::AccessFlags::TRANSFER_WRITE,
                        vk::AccessFlags::MEMORY_READ,
                    ),
                );
            },
            &[(acquired, vk::PipelineStageFlags::TRANSFER)],
            &[copied],
        )?;
        sc.acquired[slot].1 = Some(ticket);
        let waits = [copied];
        let chains = [sc.raw];
        let indices = [index];
        let info = vk::PresentInfoKHR::default()
            .wait_semaphores(&waits)
            .swapchains(&chains)
            .image_indices(&indices);
        sc.last = Some(index);
        // SAFETY: the image was acquired and its copy submitted; the queue presents.
        match unsafe { sc.loader.queue_present(self.queue, &info) } {
            Ok(false) => Ok(Presented::Shown),
            Ok(true) | Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => Ok(Presented::OutOfDate),
            Err(e) => Err(vkerr("vkQueuePresentKHR")(e)),
        }
    }

    /// The last presented image as 8-bit RGB, row 0 at the top.
    pub fn read_presented(&self, sc: &Swapchain) -> Result<Vec<u8>> {
        let index = sc
            .last
            .ok_or_else(|| Error::Device("nothing was presented yet".into()))?;
        let image = sc.images[index as usize];
        let (w, h) = (sc.width, sc.height);
        let dst = self.create_buffer(
            (w * h * 4) as u64,
            BufferUsage::Readback,
            MemoryLocation::GpuToCpu,
            None,
            "screenshot",
        )?;
        let d = self.shared.device.clone();
        let raw = dst.raw;
        self.submit_timed(|cmd, _| {
            barrier(
                &d,
                cmd,
                image,
                (
                    vk::ImageLayout::PRESENT_SRC_KHR,
                    vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                ),
                (vk::AccessFlags::MEMORY_READ, vk::AccessFlags::TRANSFER_READ),
            );
            // SAFETY: the buffer holds w·h texels; the image is in TRANSFER_SRC layout.
            unsafe {
                d.cmd_copy_image_to_buffer(
                    cmd,
                    image,
                    vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                    raw,
                    &region(w, h),
                )
            };
            barrier(
                &d,
                cmd,
                image,
                (
                    vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                    vk::ImageLayout::PRESENT_SRC_KHR,
                ),
                (vk::AccessFlags::TRANSFER_READ, vk::AccessFlags::MEMORY_READ),
            );
        })?;
        let bytes = dst
            .mapped_ref()
            .ok_or_else(|| Error::Device("screenshot buffer is not host-mapped".into()))?;
        let bgra = sc.format == vk::Format::B8G8R8A8_UNORM;
        Ok(bytes[..(w * h * 4) as usize]
            .chunks_exact(4)
            .flat_map(|p| {
                if bgra {
                    [p[2], p[1], p[0]]
                } else {
                    [p[0], p[1], p[2]]
                }
            })
            .collect())
    }
}
