//! The render target (one colour attachment, optionally a depth attachment),
//! draws into it (plain, indexed or indirect), and read-back.

use super::buffer::Buffer;
use super::context::{Gpu, Shared};
use super::descriptors::BindingSet;
use super::pipeline::Pipeline;
use super::render_pass::{RenderPass, DEPTH_FORMAT};
use super::texture::TexelFormat;
use super::vkerr;
use crate::error::{Error, Result};
use ash::vk;
use gpu_allocator::vulkan::Allocation;
use gpu_allocator::MemoryLocation;
use std::rc::Rc;

/// What a render target holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TargetDesc {
    pub width: u32,
    pub height: u32,
    pub format: TexelFormat,
    /// A depth attachment, cleared to 1 (far) each pass.
    pub depth: bool,
}

struct DepthImage {
    image: vk::Image,
    view: vk::ImageView,
    alloc: Option<Allocation>,
}

pub struct Target {
    shared: Rc<Shared>,
    image: vk::Image,
    view: vk::ImageView,
    depth: Option<DepthImage>,
    /// Its render pass, which pipelines drawing into it are built for.
    pub pass: RenderPass,
    framebuffer: vk::Framebuffer,
    alloc: Option<Allocation>,
    readback: Buffer,
    pub width: u32,
    pub height: u32,
    pub format: TexelFormat,
}

impl Drop for Target {
    fn drop(&mut self) {
        self.shared.quiesce();
        // SAFETY: not in use (the device finished every submission in flight); objects of this device.
        unsafe {
            let d = &self.shared.device;
            d.destroy_framebuffer(self.framebuffer, None);
            d.destroy_image_view(self.view, None);
            d.destroy_image(self.image, None);
            if let Some(z) = &self.depth {
                d.destroy_image_view(z.view, None);
                d.destroy_image(z.image, None);
            }
        }
        self.shared.free(self.alloc.take());
        if let Some(mut z) = self.depth.take() {
            self.shared.free(z.alloc.take());
        }
    }
}

impl AsRef<RenderPass> for Target {
    fn as_ref(&self) -> &RenderPass {
        &self.pass
    }
}

impl Target {
    pub fn has_depth(&self) -> bool {
        self.depth.is_some()
    }

    /// The colour image's bytes, packed texel after texel, row 0 first.
    pub fn image_bytes(&self) -> u64 {
        self.width as u64 * self.height as u64 * self.format.bytes_per_texel() as u64
    }

    /// Records a copy of the colour image into `buf` at `offset` (packed, row 0
    /// first: [`Target::image_bytes`] of them), after the last pass that drew it.
    pub(crate) fn record_copy_to(
        &self,
        d: &ash::Device,
        cmd: vk::CommandBuffer,
        buf: vk::Buffer,
        offset: u64,
    ) {
        let region = [vk::BufferImageCopy::default()
            .buffer_offset(offset)
            .image_subresource(vk::ImageSubresourceLayers {
                aspect_mask: vk::ImageAspectFlags::COLOR,
                mip_level: 0,
                base_array_layer: 0,
                layer_count: 1,
            })
            .image_extent(vk::Extent3D {
                width: self.width,
                height: self.height,
                depth: 1,
            })];
        // SAFETY: the image is in TRANSFER_SRC_OPTIMAL (the render pass's final
        // layout); the caller's buffer holds `image_bytes` from `offset`.
        unsafe {
            d.cmd_copy_image_to_buffer(
                cmd,
                self.image,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                buf,
                &region,
            );
        }
    }
}

/// How a draw takes its vertices.
pub enum DrawCall<'a> {
    /// `count` vertices from `first`, `instances` times.
    Vertices {
        count: u32,
        first: u32,
        instances: u32,
        first_instance: u32,
    },
    /// `count` indices from `first` in `indices` (at byte `offset`; u16 when
    /// `short`, else u32), each index plus `vertex_offset` the vertex id.
    Indexed {
        indices: &'a Buffer,
        offset: u64,
        short: bool,
        count: u32,
        first: u32,
        vertex_offset: i32,
        instances: u32,
    },
    /// `draws` VkDrawIndirectCommands at byte `offset` of `args` (written by a
    /// compute pass, say).
    Indirect {
        args: &'a Buffer,
        offset: u64,
        draws: u32,
    },
}

/// One draw of a pass.
pub struct Draw<'a> {
    pub pipeline: &'a Pipeline,
    /// The resources bound: the pipeline's own set where `None`.
    pub set: Option<&'a BindingSet>,
    /// One (buffer, offset) per vertex binding of the pipeline.
    pub vertex_buffers: &'a [(&'a Buffer, u64)],
    pub call: DrawCall<'a>,
    pub push: &'a [u8],
}

impl Gpu {
    pub fn create_target(&self, desc: TargetDesc) -> Result<Target> {
        let TargetDesc {
            width,
            height,
            format,
            depth,
        } = desc;
        if format.channels() != 4 {
            return Err(Error::Device(format!(
                "a colour target needs an RGBA format, not {}",
                format.name()
            )));
        }
        let vf = format.vk();
        let feats = self.caps.format(vf).optimal_tiling_features;
        if !feats.contains(
            vk::FormatFeatureFlags::COLOR_ATTACHMENT
                | vk::FormatFeatureFlags::COLOR_ATTACHMENT_BLEND,
        ) {
            return Err(Error::limit(
                format!("blending into {} targets", format.name()),
                "VK_FORMAT_FEATURE_COLOR_ATTACHMENT_BLEND_BIT",
                1,
                0,
            ));
        }
        let l = &self.caps.limits;
        Gpu::within(
            || "image width".into(),
            "maxFramebufferWidth",
            width as u64,
            l.max_framebuffer_width as u64,
        )?;
        Gpu::within(
            || "image height".into(),
            "maxFramebufferHeight",
            height as u64,
            l.max_framebuffer_height as u64,
        )?;
        let d = self.device();
        let readback = self.create_buffer(
            width as u64 * height as u64 * format.bytes_per_texel() as u64,
            super::BufferUsage::Readback,
            MemoryLocation::GpuToCpu,
            None,
            "readback",
        )?;
        // SAFETY: object creation with create infos pointing at locals; all owned
        // by the returned Target.
        unsafe {
            let ci = vk::ImageCreateInfo::default()
                .image_type(vk::ImageType::TYPE_2D)
                .format(vf)
                .extent(vk::Extent3D {
                    width,
                    height,
                    depth: 1,
                })
                .mip_levels(1)
                .array_layers(1)
                .samples(vk::SampleCountFlags::TYPE_1)
                .tiling(vk::ImageTiling::OPTIMAL)
                .usage(vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSFER_SRC)
                .initial_layout(vk::ImageLayout::UNDEFINED);
            let super::texture::ImageParts { image, view, alloc } = self.create_image(
                &ci,
                vk::ImageViewType::TYPE_2D,
                vk::ImageAspectFlags::COLOR,
                "render target",
            )?;
            let mut target = Target {
                shared: self.shared.clone(),
                image,
                view,
                depth: None,
                pass: RenderPass::null(&self.shared),
                framebuffer: vk::Framebuffer::null(),
                alloc: Some(alloc),
                readback,
                width,
                height,
                format,
            };
            if depth {
                let zci = ci
                    .format(DEPTH_FORMAT)
                    .usage(vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT);
                let z = self.create_image(
                    &zci,
                    vk::ImageViewType::TYPE_2D,
                    vk::ImageAspectFlags::DEPTH,
                    "depth attachment",
                )?;
                target.depth = Some(DepthImage {
                    image: z.image,
                    view: z.view,
                    alloc: Some(z.alloc),
                });
            }
            target.pass = self.create_render_pass(format, width, height, depth)?;
            let mut views = vec![view];
            if let Some(z) = &target.depth {
                views.push(z.view);
            }
            target.framebuffer = d
                .create_framebuffer(
                    &vk::FramebufferCreateInfo::default()
                        .render_pass(target.pass.raw)
                        .attachments(&views)
                        .width(width)
                        .height(height)
                        .layers(1),
                    None,
                )
                .map_err(vkerr("vkCreateFramebuffer"))?;
            Ok(target)
        }
    }

    /// What a draw must agree with: its pipeline's bind point, binding set and
    /// push constants, the device's indirect draws, the vertex arrays read.
    fn check_draw(&self, dr: &Draw) -> Result<()> {
        dr.pipeline
            .check_call(vk::PipelineBindPoint::GRAPHICS, dr.set, dr.push)?;
        if let DrawCall::Indirect { draws, .. } = dr.call {
            if draws > 1 && !self.caps.multi_draw_indirect {
                return Err(Error::limit(
                    "several draws in one indirect call",
                    "multiDrawIndirect",
                    draws as u64,
                    1,
                ));
            }
        }
        if dr.pipeline.vertex_bindings != dr.vertex_buffers.len() {
            return Err(Error::Device(format!(
                "{} vertex buffers given, the pipeline reads {}",
                dr.vertex_buffers.len(),
                dr.pipeline.vertex_bindings
            )));
        }
        Ok(())
    }

    /// Clears the target to `clear` and records `draws` in one render pass;
    /// returns the GPU time of the pass (ms) from timestamps.
    pub fn draw(&self, target: &Target, clear: [f32; 4], draws: &[Draw]) -> Result<f64> {
        self.draw_after(&[], target, clear, draws)
    }

    /// [`Gpu::draw`] after `dispatches` in the same submission (a pre-pass whose
    /// writes the draws read: each dispatch's barrier makes them visible);
    /// returns the GPU time of both (ms).
    pub fn draw_after(
        &self,
        dispatches: &[super::dispatch::Dispatch],
        target: &Target,
        clear: [f32; 4],
        draws: &[Draw],
    ) -> Result<f64> {
        let t = self.submit_draw(&[], dispatches, target, clear, draws)?;
        self.finish_draw(t)
    }

    /// Records and submits a frame's draw without waiting for it: `uploads`
    /// (staged copies, [`super::upload::Upload`]), then `dispatches`, then
    /// the render pass of `draws` into `target`, counted by the statistics
    /// query. Its times come from [`Gpu::finish_draw`].
    pub fn submit_draw(
        &self,
        uploads: &[super::upload::Upload],
        dispatches: &[super::dispatch::Dispatch],
        target: &Target,
        clear: [f32; 4],
        draws: &[Draw],
    ) -> Result<super::Ticket> {
        super::upload::check_uploads(uploads)?;
        self.check_dispatches(dispatches)?;
        for dr in draws {
            self.check_draw(dr)?;
        }
        let d = self.device().clone();
        self.submit_async(
            |cmd, timer| {
                // SAFETY: the uploads' staging holds their bytes and they lie in
                // their buffers; the dispatches were checked; every resource
                // outlives the submission (a resource's drop waits for the device).
                unsafe {
                    super::upload::record_uploads(&d, cmd, uploads);
                    if !uploads.is_empty() {
                        timer.mark(cmd);
                    }
                    super::dispatch::record_dispatches(&d, cmd, dispatches, timer, false)
                };
                let cv = [
                    vk::ClearValue {
                        color: vk::ClearColorValue { float32: clear },
                    },
                    vk::ClearValue {
                        depth_stencil: vk::ClearDepthStencilValue {
                            depth: 1.0,
                            stencil: 0,
                        },
                    },
                ];
                let cv = &cv[..1 + target.depth.is_some() as usize];
                let rp = vk::RenderPassBeginInfo::default()
                    .render_pass(target.pass.raw)
                    .framebuffer(target.framebuffer)
                    .render_area(vk::Rect2D {
                        offset: vk::Offset2D { x: 0, y: 0 },
                        extent: vk::Extent2D {
                            width: target.width,
                            height: target.height,
                        },
                    })
                    .clear_values(cv);
                timer.begin_statistics(cmd);
                // SAFETY: every handle belongs to this device and outlives the
                // submission; push sizes and vertex input were checked; the
                // statistics query was reset outside the render pass it counts.
                unsafe {
                    d.cmd_begin_render_pass(cmd, &rp, vk::SubpassContents::INLINE);
                    let scissor = self.scissor(target.width, target.height);
                    record_draws(&d, cmd, draws, scissor);
                    d.cmd_end_render_pass(cmd);
                }
                timer.end_statistics(cmd);
                timer.mark(cmd);
            },
            &[],
            &[],
        )
    }

    /// Waits for a draw [`Gpu::submit_draw`] submitted: its GPU time (ms), its
    /// counts kept as the last draw's (`last_fragments`, `last_geometry`).
    pub fn finish_draw(&self, ticket: super::Ticket) -> Result<f64> {
        let done = self.wait(ticket)?;
        self.count_draw(&done);
        Ok(done.total_ms())
    }

    /// Keeps a completed draw's counts as the last draw's.
    pub fn count_draw(&self, done: &super::Done) {
        // In the order of the query's bits: vertices, clipping primitives, fragments.
        let counts = done.statistics;
        self.last_fragments.set(counts.map(|v| v[2]));
        self.last_geometry.set(counts.map(|v| super::Geometry {
            vertex_invocations: v[0],
            primitives: v[1],
        }));
    }

    /// Copies the target to host memory: RGBA f32 per pixel, row 0 at the top,
    /// and the GPU copy time (ms).
    pub fn readback(&self, target: &mut Target) -> Result<(Vec<[f32; 4]>, f64)> {
        let d = self.device().clone();
        let (buf, w, h) = (target.readback.raw, target.width, target.height);
        let t = self.submit_timed(|cmd, timer| {
            target.record_copy_to(&d, cmd, buf, 0);
            super::buffer::host_read_barrier(&d, cmd);
            timer.mark(cmd);
        })?;
        let bytes = target
            .readback
            .mapped_ref()
            .ok_or_else(|| Error::Device("read-back buffer is not host-mapped".into()))?;
        let vals = target
            .format
            .decode(&bytes[..(w * h) as usize * target.format.bytes_per_texel()]);
        Ok((
            vals.chunks_exact(4)
                .map(|c| [c[0], c[1], c[2], c[3]])
                .collect(),
            t.iter().sum(),
        ))
    }
}

/// Records `draws` in the render pass begun on `cmd`, each with `scissor`.
///
/// # Safety
/// `cmd` is recording a render pass on `d`'s device; the draws were checked
/// (`Gpu::check_draw`) and their resources outlive the submission.
unsafe fn record_draws(
    d: &ash::Device,
    cmd: vk::CommandBuffer,
    draws: &[Draw],
    scissor: vk::Rect2D,
) {
    for dr in draws {
        dr.pipeline.bind(cmd, dr.set, dr.push);
        d.cmd_set_scissor(cmd, 0, &[scissor]);
        if !dr.vertex_buffers.is_empty() {
            let bufs: Vec<vk::Buffer> = dr.vertex_buffers.iter().map(|(b, _)| b.raw).collect();
            let offs: Vec<u64> = dr.vertex_buffers.iter().map(|(_, o)| *o).collect();
            d.cmd_bind_vertex_buffers(cmd, 0, &bufs, &offs);
        }
        match &dr.call {
            DrawCall::Vertices {
                count,
                first,
                instances,
                first_instance,
            } => d.cmd_draw(cmd, *count, *instances, *first, *first_instance),
            DrawCall::Indexed {
                indices,
                offset,
                short,
                count,
                first,
                vertex_offset,
                instances,
            } => {
                let kind = if *short {
                    vk::IndexType::UINT16
                } else {
                    vk::IndexType::UINT32
                };
                d.cmd_bind_index_buffer(cmd, indices.raw, *offset, kind);
                d.cmd_draw_indexed(cmd, *count, *instances, *first, *vertex_offset, 0);
            }
            DrawCall::Indirect {
                args,
                offset,
                draws,
            } => d.cmd_draw_indirect(
                cmd,
                args.raw,
                *offset,
                *draws,
                std::mem::size_of::<vk::DrawIndirectCommand>() as u32,
            ),
        }
    }
}
