//! The render pass of a target: its colour attachment (cleared, then left for
//! the copy that reads it back) and optional depth attachment. Pipelines are
//! built for a pass; a target owns one.

use super::context::{Gpu, Shared};
use super::texture::TexelFormat;
use super::vkerr;
use crate::error::Result;
use ash::vk;
use std::rc::Rc;

/// The depth attachment's format (every Vulkan device supports it for depth).
pub(crate) const DEPTH_FORMAT: vk::Format = vk::Format::D32_SFLOAT;

pub struct RenderPass {
    shared: Rc<Shared>,
    pub(crate) raw: vk::RenderPass,
    pub format: TexelFormat,
    pub width: u32,
    pub height: u32,
    /// Whether it has a depth attachment.
    pub depth: bool,
}

impl Drop for RenderPass {
    fn drop(&mut self) {
        self.shared.quiesce();
        if self.raw != vk::RenderPass::null() {
            // SAFETY: not in use (the device finished every submission in flight); an object of this device.
            unsafe { self.shared.device.destroy_render_pass(self.raw, None) };
        }
    }
}

impl RenderPass {
    /// A pass not created yet (a target's, until its attachments exist).
    pub(crate) fn null(shared: &Rc<Shared>) -> RenderPass {
        RenderPass {
            shared: shared.clone(),
            raw: vk::RenderPass::null(),
            format: TexelFormat::Rgba8,
            width: 0,
            height: 0,
            depth: false,
        }
    }
}

impl Gpu {
    /// The pass of a `width`×`height` target of `format`, with a depth
    /// attachment where `depth`.
    pub(crate) fn create_render_pass(
        &self,
        format: TexelFormat,
        width: u32,
        height: u32,
        depth: bool,
    ) -> Result<RenderPass> {
        let d = self.device();
        // SAFETY: object creation with create infos pointing at locals; owned by
        // the returned RenderPass.
        unsafe {
            let mut att = vec![vk::AttachmentDescription::default()
                .format(format.vk())
                .samples(vk::SampleCountFlags::TYPE_1)
                .load_op(vk::AttachmentLoadOp::CLEAR)
                .store_op(vk::AttachmentStoreOp::STORE)
                .stencil_load_op(vk::AttachmentLoadOp::DONT_CARE)
                .stencil_store_op(vk::AttachmentStoreOp::DONT_CARE)
                .initial_layout(vk::ImageLayout::UNDEFINED)
                .final_layout(vk::ImageLayout::TRANSFER_SRC_OPTIMAL)];
            if depth {
                att.push(
                    vk::AttachmentDescription::default()
                        .format(DEPTH_FORMAT)
                        .samples(vk::SampleCountFlags::TYPE_1)
                        .load_op(vk::AttachmentLoadOp::CLEAR)
                        .store_op(vk::AttachmentStoreOp::DONT_CARE)
                        .stencil_load_op(vk::AttachmentLoadOp::DONT_CARE)
                        .stencil_store_op(vk::AttachmentStoreOp::DONT_CARE)
                        .initial_layout(vk::ImageLayout::UNDEFINED)
                        .final_layout(vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL),
                );
            }
            let refs = [vk::AttachmentReference {
                attachment: 0,
                layout: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
            }];
            let zref = vk::AttachmentReference {
                attachment: 1,
                layout: vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL,
            };
            let mut sub0 = vk::SubpassDescription::default()
                .pipeline_bind_point(vk::PipelineBindPoint::GRAPHICS)
                .color_attachments(&refs);
            if depth {
                sub0 = sub0.depth_stencil_attachment(&zref);
            }
            let sub = [sub0];
            let deps = [
                vk::SubpassDependency::default()
                    .src_subpass(vk::SUBPASS_EXTERNAL)
                    .dst_subpass(0)
                    .src_stage_mask(
                        vk::PipelineStageFlags::TRANSFER
                            | vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT
                            | vk::PipelineStageFlags::LATE_FRAGMENT_TESTS,
                    )
                    .dst_stage_mask(
                        vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT
                            | vk::PipelineStageFlags::VERTEX_INPUT
                            | vk::PipelineStageFlags::VERTEX_SHADER
                            | vk::PipelineStageFlags::FRAGMENT_SHADER
                            | vk::PipelineStageFlags::EARLY_FRAGMENT_TESTS
                            | vk::PipelineStageFlags::LATE_FRAGMENT_TESTS,
                    )
                    .src_access_mask(
                        vk::AccessFlags::TRANSFER_WRITE
                            | vk::AccessFlags::TRANSFER_READ
                            | vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_WRITE,
                    )
                    .dst_access_mask(
                        vk::AccessFlags::COLOR_ATTACHMENT_WRITE
                            | vk::AccessFlags::COLOR_ATTACHMENT_READ
                            | vk::AccessFlags::VERTEX_ATTRIBUTE_READ
                            | vk::AccessFlags::SHADER_READ
                            | vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_READ
                            | vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_WRITE,
                    ),
                vk::SubpassDependency::default()
                    .src_subpass(0)
                    .dst_subpass(vk::SUBPASS_EXTERNAL)
                    .src_stage_mask(vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT)
                    .dst_stage_mask(vk::PipelineStageFlags::TRANSFER)
                    .src_access_mask(vk::AccessFlags::COLOR_ATTACHMENT_WRITE)
                    .dst_access_mask(vk::AccessFlags::TRANSFER_READ),
            ];
            let raw = d
                .create_render_pass(
                    &vk::RenderPassCreateInfo::default()
                        .attachments(&att)
                        .subpasses(&sub)
                        .dependencies(&deps),
                    None,
                )
                .map_err(vkerr("vkCreateRenderPass"))?;
            Ok(RenderPass {
                shared: self.shared.clone(),
                raw,
                format,
                width,
                height,
                depth,
            })
        }
    }
}
