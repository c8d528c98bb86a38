//! Graphics pipelines described by plain structs: shaders, vertex layout,
//! culling, blending, descriptor bindings and push constants.

use super::buffer::Buffer;
use super::context::{Gpu, Shared};
use super::target::Target;
use super::texture::Texture;
use super::vkerr;
use crate::error::{Error, Result};
use ash::vk;
use std::rc::Rc;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AttrFormat {
    F32x1,
    F32x2,
    F32x3,
    F32x4,
    Snorm16x2,
    Snorm16x3,
    Snorm16x4,
    U32x1,
}

impl AttrFormat {
    fn vk(self) -> vk::Format {
        match self {
            AttrFormat::F32x1 => vk::Format::R32_SFLOAT,
            AttrFormat::F32x2 => vk::Format::R32G32_SFLOAT,
            AttrFormat::F32x3 => vk::Format::R32G32B32_SFLOAT,
            AttrFormat::F32x4 => vk::Format::R32G32B32A32_SFLOAT,
            AttrFormat::Snorm16x2 => vk::Format::R16G16_SNORM,
            AttrFormat::Snorm16x3 => vk::Format::R16G16B16_SNORM,
            AttrFormat::Snorm16x4 => vk::Format::R16G16B16A16_SNORM,
            AttrFormat::U32x1 => vk::Format::R32_UINT,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct VertexAttr {
    pub location: u32,
    pub format: AttrFormat,
    pub offset: u32,
}

/// One vertex array: its stride and the attributes read from it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct VertexBinding {
    pub stride: u32,
    pub attrs: Vec<VertexAttr>,
}

/// Framebuffer blending, one per commutative optical model (§4).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Blend {
    /// dst + src (emission).
    Add,
    /// Colour dst + src, alpha max (thickness: alpha is coverage).
    AddColorMaxAlpha,
    /// dst · src (absorption).
    Multiply,
    /// max(dst, src) (MIP).
    Max,
    /// Front to back "under": dst + (1 − dst.a)·src, premultiplied.
    Under,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cull {
    None,
    Back,
    Front,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BindingKind {
    /// A combined image sampler read by the fragment stage.
    Texture,
    /// A storage buffer read by the vertex and fragment stages.
    Storage,
}

pub struct PipelineDesc<'a> {
    pub vert: &'a [u32],
    pub frag: &'a [u32],
    /// Vertex arrays, bound in this order; empty = no vertex input (vertex pulling).
    pub vertex_bindings: &'a [VertexBinding],
    pub blend: Blend,
    pub cull: Cull,
    /// Triangle strip (the modern path's 8 vertices per tet) instead of a list.
    pub strip: bool,
    pub bindings: &'a [BindingKind],
    pub push_constant_bytes: u32,
}

/// A resource bound to a pipeline's descriptor set, in binding order.
pub enum Binding<'a> {
    Texture(&'a Texture),
    Storage {
        buffer: &'a Buffer,
        offset: u64,
        range: u64,
    },
}

pub struct Pipeline {
    shared: Rc<Shared>,
    pub(crate) raw: vk::Pipeline,
    pub(crate) layout: vk::PipelineLayout,
    set_layout: vk::DescriptorSetLayout,
    pool: vk::DescriptorPool,
    pub(crate) set: Option<vk::DescriptorSet>,
    pub(crate) push_bytes: u32,
    pub(crate) vertex_bindings: usize,
}

impl Drop for Pipeline {
    fn drop(&mut self) {
        // SAFETY: not in use (submissions are synchronous); objects of this device.
        unsafe {
            let d = &self.shared.device;
            d.destroy_pipeline(self.raw, None);
            d.destroy_pipeline_layout(self.layout, None);
            d.destroy_descriptor_pool(self.pool, None);
            d.destroy_descriptor_set_layout(self.set_layout, None);
        }
    }
}

impl Gpu {
    /// Builds a pipeline for `target`'s render pass and binds `resources`.
    pub fn create_pipeline(
        &self,
        desc: &PipelineDesc,
        target: &Target,
        resources: &[Binding],
    ) -> Result<Pipeline> {
        if resources.len() != desc.bindings.len() {
            return Err(Error::Device(format!(
                "pipeline has {} bindings, {} resources given",
                desc.bindings.len(),
                resources.len()
            )));
        }
        for r in resources {
            if let Binding::Storage { range, .. } = r {
                if *range > self.limits.max_storage_buffer_range as u64 {
                    return Err(Error::Device(format!(
                        "a storage-buffer range of {:.1} MB exceeds this device's limit of {:.1} MB (maxStorageBufferRange); the modern path holds 64 bytes of planes per tet, so at most {} tets here",
                        *range as f64 / 1e6,
                        self.limits.max_storage_buffer_range as f64 / 1e6,
                        self.limits.max_storage_buffer_range / 64
                    )));
                }
            }
        }
        if desc.push_constant_bytes > self.limits.max_push_constants_size {
            return Err(Error::Device(format!(
                "{} bytes of push constants exceed the device's {}",
                desc.push_constant_bytes, self.limits.max_push_constants_size
            )));
        }
        for a in desc.vertex_bindings.iter().flat_map(|b| b.attrs.iter()) {
            let f = self.format_features(a.format.vk()).buffer_features;
            if !f.contains(vk::FormatFeatureFlags::VERTEX_BUFFER) {
                return Err(Error::Device(format!(
                    "this device cannot read vertex attributes of format {:?}",
                    a.format
                )));
            }
        }
        let d = self.device();
        let stages = vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT;
        let lb: Vec<vk::DescriptorSetLayoutBinding> = desc
            .bindings
            .iter()
            .enumerate()
            .map(|(i, k)| {
                vk::DescriptorSetLayoutBinding::default()
                    .binding(i as u32)
                    .descriptor_count(1)
                    .stage_flags(stages)
                    .descriptor_type(match k {
                        BindingKind::Texture => vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
                        BindingKind::Storage => vk::DescriptorType::STORAGE_BUFFER,
                    })
            })
            .collect();
        // SAFETY: object creation on a valid device with create infos pointing at
        // locals; every object is owned by the returned Pipeline (or destroyed on
        // the error paths by it, once constructed).
        unsafe {
            let set_layout = d
                .create_descriptor_set_layout(
                    &vk::DescriptorSetLayoutCreateInfo::default().bindings(&lb),
                    None,
                )
                .map_err(vkerr("vkCreateDescriptorSetLayout"))?;
            let sizes = [
                vk::DescriptorPoolSize {
                    ty: vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
                    descriptor_count: 4,
                },
                vk::DescriptorPoolSize {
                    ty: vk::DescriptorType::STORAGE_BUFFER,
                    descriptor_count: 4,
                },
            ];
            let pool = d
                .create_descriptor_pool(
                    &vk::DescriptorPoolCreateInfo::default()
                        .max_sets(1)
                        .pool_sizes(&sizes),
                    None,
                )
                .map_err(vkerr("vkCreateDescriptorPool"))?;
            let pcr = [vk::PushConstantRange {
                stage_flags: stages,
                offset: 0,
                size: desc.push_constant_bytes,
            }];
            let set_layouts = [set_layout];
            let mut lci = vk::PipelineLayoutCreateInfo::default().set_layouts(&set_layouts);
            if desc.push_constant_bytes > 0 {
                lci = lci.push_constant_ranges(&pcr);
            }
            let layout = d
                .create_pipeline_layout(&lci, None)
                .map_err(vkerr("vkCreatePipelineLayout"))?;
            let mut p = Pipeline {
                shared: self.shared.clone(),
                raw: vk::Pipeline::null(),
                layout,
                set_layout,
                pool,
                set: None,
                push_bytes: desc.push_constant_bytes,
                vertex_bindings: desc.vertex_bindings.len(),
            };
            if !desc.bindings.is_empty() {
                let set = d
                    .allocate_descriptor_sets(
                        &vk::DescriptorSetAllocateInfo::default()
                            .descriptor_pool(pool)
                            .set_layouts(&set_layouts),
                    )
                    .map_err(vkerr("vkAllocateDescriptorSets"))?[0];
                let images: Vec<[vk::DescriptorImageInfo; 1]> = resources
                    .iter()
                    .map(|r| match r {
                        Binding::Texture(t) => [vk::DescriptorImageInfo {
                            sampler: t.sampler,
                            image_view: t.view,
                            image_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                        }],
                        _ => [vk::DescriptorImageInfo::default()],
                    })
                    .collect();
                let bufs: Vec<[vk::DescriptorBufferInfo; 1]> = resources
                    .iter()
                    .map(|r| match r {
                        Binding::Storage {
                            buffer,
                            offset,
                            range,
                        } => [vk::DescriptorBufferInfo {
                            buffer: buffer.raw,
                            offset: *offset,
                            range: *range,
                        }],
                        _ => [vk::DescriptorBufferInfo::default()],
                    })
                    .collect();
                let writes: Vec<vk::WriteDescriptorSet> = resources
                    .iter()
                    .enumerate()
                    .map(|(i, r)| {
                        let w = vk::WriteDescriptorSet::default()
                            .dst_set(set)
                            .dst_binding(i as u32);
                        match r {
                            Binding::Texture(_) => w
                                .descriptor_type(vk::DescriptorType::COMBINED_IMAGE_SAMPLER)
                                .image_info(&images[i]),
                            Binding::Storage { .. } => w
                                .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
                                .buffer_info(&bufs[i]),
                        }
                    })
                    .collect();
                d.update_descriptor_sets(&writes, &[]);
                p.set = Some(set);
            }
            let vs = d
                .create_shader_module(&vk::ShaderModuleCreateInfo::default().code(desc.vert), None)
                .map_err(vkerr("vkCreateShaderModule"))?;
            let fs = match d
                .create_shader_module(&vk::ShaderModuleCreateInfo::default().code(desc.frag), None)
            {
                Ok(f) => f,
                Err(e) => {
                    d.destroy_shader_module(vs, None);
                    return Err(vkerr("vkCreateShaderModule")(e));
                }
            };
            let stages_ci = [
                vk::PipelineShaderStageCreateInfo::default()
                    .stage(vk::ShaderStageFlags::VERTEX)
                    .module(vs)
                    .name(c"main"),
                vk::PipelineShaderStageCreateInfo::default()
                    .stage(vk::ShaderStageFlags::FRAGMENT)
                    .module(fs)
                    .name(c"main"),
            ];
            let vb: Vec<vk::VertexInputBindingDescription> = desc
                .vertex_bindings
                .iter()
                .enumerate()
                .map(|(i, b)| vk::VertexInputBindingDescription {
                    binding: i as u32,
                    stride: b.stride,
                    input_rate: vk::VertexInputRate::VERTEX,
                })
                .collect();
            let va: Vec<vk::VertexInputAttributeDescription> = desc
                .vertex_bindings
                .iter()
                .enumerate()
                .flat_map(|(i, b)| {
                    b.attrs
                        .iter()
                        .map(move |a| vk::VertexInputAttributeDescription {
                            location: a.location,
                            binding: i as u32,
                            format: a.format.vk(),
                            offset: a.offset,
                        })
                })
                .collect();
            let vi = vk::PipelineVertexInputStateCreateInfo::default()
                .vertex_binding_descriptions(&vb)
                .vertex_attribute_descriptions(&va);
            let ia = vk::PipelineInputAssemblyStateCreateInfo::default().topology(if desc.strip {
                vk::PrimitiveTopology::TRIANGLE_STRIP
            } else {
                vk::PrimitiveTopology::TRIANGLE_LIST
            });
            let viewports = [vk::Viewport {
                x: 0.0,
                y: 0.0,
                width: target.width as f32,
                height: target.height as f32,
                min_depth: 0.0,
                max_depth: 1.0,
            }];
            let scissors = [vk::Rect2D {
                offset: vk::Offset2D { x: 0, y: 0 },
                extent: vk::Extent2D {
                    width: target.width,
                    height: target.height,
                },
            }];
            let vp = vk::PipelineViewportStateCreateInfo::default()
                .viewports(&viewports)
                .scissors(&scissors);
            let rs = vk::PipelineRasterizationStateCreateInfo::default()
                .polygon_mode(vk::PolygonMode::FILL)
                .cull_mode(match desc.cull {
                    Cull::None => vk::CullModeFlags::NONE,
                    Cull::Back => vk::CullModeFlags::BACK,
                    Cull::Front => vk::CullModeFlags::FRONT,
                })
                .front_face(FRONT_FACE)
                .line_width(1.0);
            let ms = vk::PipelineMultisampleStateCreateInfo::default()
                .rasterization_samples(vk::SampleCountFlags::TYPE_1);
            let (cop, aop, sc, dc, sa, da) = match desc.blend {
                Blend::Add => (
                    vk::BlendOp::ADD,
                    vk::BlendOp::ADD,
                    vk::BlendFactor::ONE,
                    vk::BlendFactor::ONE,
                    vk::BlendFactor::ONE,
                    vk::BlendFactor::ONE,
                ),
                Blend::AddColorMaxAlpha => (
                    vk::BlendOp::ADD,
                    vk::BlendOp::MAX,
                    vk::BlendFactor::ONE,
                    vk::BlendFactor::ONE,
                    vk::BlendFactor::ONE,
                    vk::BlendFactor::ONE,
                ),
                Blend::Multiply => (
                    vk::BlendOp::ADD,
                    vk::BlendOp::ADD,
                    vk::BlendFactor::ZERO,
                    vk::BlendFactor::SRC_COLOR,
                    vk::BlendFactor::ZERO,
                    vk::BlendFactor::SRC_ALPHA,
                ),
                Blend::Max => (
                    vk::BlendOp::MAX,
                    vk::BlendOp::MAX,
                    vk::BlendFactor::ONE,
                    vk::BlendFactor::ONE,
                    vk::BlendFactor::ONE,
                    vk::BlendFactor::ONE,
                ),
                Blend::Under => (
                    vk::BlendOp::ADD,
                    vk::BlendOp::ADD,
                    vk::BlendFactor::ONE_MINUS_DST_ALPHA,
                    vk::BlendFactor::ONE,
                    vk::BlendFactor::ONE_MINUS_DST_ALPHA,
                    vk::BlendFactor::ONE,
                ),
            };
            let att = [vk::PipelineColorBlendAttachmentState::default()
                .blend_enable(true)
                .color_blend_op(cop)
                .alpha_blend_op(aop)
                .src_color_blend_factor(sc)
                .dst_color_blend_factor(dc)
                .src_alpha_blend_factor(sa)
                .dst_alpha_blend_factor(da)
                .color_write_mask(vk::ColorComponentFlags::RGBA)];
            let cb = vk::PipelineColorBlendStateCreateInfo::default().attachments(&att);
            let ci = [vk::GraphicsPipelineCreateInfo::default()
                .stages(&stages_ci)
                .vertex_input_state(&vi)
                .input_assembly_state(&ia)
                .viewport_state(&vp)
                .rasterization_state(&rs)
                .multisample_state(&ms)
                .color_blend_state(&cb)
                .layout(layout)
                .render_pass(target.render_pass)
                .subpass(0)];
            let res = d.create_graphics_pipelines(vk::PipelineCache::null(), &ci, None);
            d.destroy_shader_module(vs, None);
            d.destroy_shader_module(fs, None);
            p.raw = res.map_err(|(_, e)| vkerr("vkCreateGraphicsPipelines")(e))?[0];
            Ok(p)
        }
    }
}

/// Faces are listed counter-clockwise seen from outside (`mesh::FACE_VERTS`).
/// The camera maps world "up" to the top of the image (clip y = −v), so a face
/// seen from outside is counter-clockwise on screen, which Vulkan's signed-area
/// rule (with its minus sign for the y-down framebuffer) also calls
/// counter-clockwise.
const FRONT_FACE: vk::FrontFace = vk::FrontFace::COUNTER_CLOCKWISE;
