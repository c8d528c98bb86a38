//! Graphics pipelines described by plain structs: shaders, vertex layout,
//! culling, blending, the depth test, descriptor bindings and push constants.

use super::context::{Gpu, Shared};
use super::descriptors::{Binding, BindingKind, BindingSet, SetLayout};
use super::render_pass::RenderPass;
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
    pub(crate) const ALL: [AttrFormat; 8] = [
        AttrFormat::F32x1,
        AttrFormat::F32x2,
        AttrFormat::F32x3,
        AttrFormat::F32x4,
        AttrFormat::Snorm16x2,
        AttrFormat::Snorm16x3,
        AttrFormat::Snorm16x4,
        AttrFormat::U32x1,
    ];
    /// The bytes one attribute of this format occupies.
    pub fn bytes(self) -> u32 {
        match self {
            AttrFormat::F32x1 | AttrFormat::U32x1 => 4,
            AttrFormat::F32x2 => 8,
            AttrFormat::F32x3 => 12,
            AttrFormat::F32x4 => 16,
            AttrFormat::Snorm16x2 => 4,
            AttrFormat::Snorm16x3 => 6,
            AttrFormat::Snorm16x4 => 8,
        }
    }

    pub(crate) fn vk(self) -> vk::Format {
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
    /// Back to front "over": src + (1 − src.a)·dst, premultiplied (sorted volume).
    Over,
    /// No blending: the fragment replaces the pixel (opaque surfaces, with the
    /// depth test).
    Replace,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cull {
    None,
    Back,
    Front,
}

/// The depth test of a pass (needs a target with a depth attachment).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Depth {
    /// No depth test (the commutative models).
    Off,
    /// Keep the nearest fragment (less), writing its depth (isosurfaces).
    Nearest,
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
    pub depth: Depth,
    pub bindings: &'a [BindingKind],
    pub push_constant_bytes: u32,
}

/// A graphics or compute pipeline with its layout, and the binding set it was
/// built with; [`Gpu::bind_set`] makes more sets of its layout, which a draw or
/// dispatch names instead.
pub struct Pipeline {
    pub(crate) shared: Rc<Shared>,
    pub(crate) raw: vk::Pipeline,
    pub(crate) layout: vk::PipelineLayout,
    /// Its own set (dropped first: fields drop in order, after `Drop` destroyed
    /// the pipeline and its layout), then the set layout.
    pub(crate) own_set: BindingSet,
    pub(crate) set_layout: SetLayout,
    pub(crate) push_bytes: u32,
    pub(crate) vertex_bindings: usize,
    pub(crate) bind_point: vk::PipelineBindPoint,
    /// The stages its bindings and push constants are visible to.
    pub(crate) stages: vk::ShaderStageFlags,
}

impl Pipeline {
    /// What a draw or dispatch must agree with: the bind point it is recorded
    /// at, a binding set of this pipeline's layout, push constants of its size.
    pub(crate) fn check_call(
        &self,
        at: vk::PipelineBindPoint,
        set: Option<&BindingSet>,
        push: &[u8],
    ) -> Result<()> {
        if self.bind_point != at {
            return Err(Error::Device(format!(
                "a pipeline of the {:?} bind point recorded at {at:?}",
                self.bind_point
            )));
        }
        if set.is_some_and(|s| s.layout != self.set_layout.raw) {
            return Err(Error::Device(
                "a binding set of another pipeline's layout".into(),
            ));
        }
        if push.len() as u32 != self.push_bytes {
            return Err(Error::Device(format!(
                "push constants: {} bytes given, pipeline takes {}",
                push.len(),
                self.push_bytes
            )));
        }
        Ok(())
    }

    /// Records the binding of the pipeline, a binding set (its own where `set`
    /// is `None`) and `push`.
    ///
    /// SAFETY (for callers): `cmd` is recording on this pipeline's device, and
    /// `set` and `push` passed `check_call`.
    pub(crate) unsafe fn bind(
        &self,
        cmd: vk::CommandBuffer,
        set: Option<&BindingSet>,
        push: &[u8],
    ) {
        let d = &self.shared.device;
        let set = set.unwrap_or(&self.own_set);
        // SAFETY: see the function comment; the handles belong to this device.
        unsafe {
            d.cmd_bind_pipeline(cmd, self.bind_point, self.raw);
            if let Some(set) = set.set {
                d.cmd_bind_descriptor_sets(cmd, self.bind_point, self.layout, 0, &[set], &[]);
            }
            if !push.is_empty() {
                d.cmd_push_constants(cmd, self.layout, self.stages, 0, push);
            }
        }
    }
}

impl Drop for Pipeline {
    fn drop(&mut self) {
        self.shared.quiesce();
        // SAFETY: not in use (the device finished every submission in flight); objects of this device.
        unsafe {
            let d = &self.shared.device;
            if self.raw != vk::Pipeline::null() {
                d.destroy_pipeline(self.raw, None);
            }
            d.destroy_pipeline_layout(self.layout, None);
        }
    }
}

impl Gpu {
    /// Another binding set of `pipeline`'s layout: `resources` of the same kinds
    /// (one pipeline, many binding sets: each chunk of a chunked draw its own).
    pub fn bind_set(&self, pipeline: &Pipeline, resources: &[Binding]) -> Result<BindingSet> {
        self.create_binding_set(&pipeline.set_layout, resources)
    }
}

/// The stages every graphics binding and push constant is visible to.
pub(crate) const GRAPHICS_STAGES: vk::ShaderStageFlags = vk::ShaderStageFlags::from_raw(
    vk::ShaderStageFlags::VERTEX.as_raw() | vk::ShaderStageFlags::FRAGMENT.as_raw(),
);

impl Gpu {
    /// A pipeline without its Vulkan pipeline yet: the descriptor set binding
    /// `resources`, the layout with `push_bytes` of push constants, the stages
    /// of its bind point. Graphics and compute pipelines both start here.
    pub(crate) fn pipeline_shell(
        &self,
        kinds: &[BindingKind],
        resources: &[Binding],
        push_bytes: u32,
        bind_point: vk::PipelineBindPoint,
    ) -> Result<Pipeline> {
        let stages = if bind_point == vk::PipelineBindPoint::COMPUTE {
            vk::ShaderStageFlags::COMPUTE
        } else {
            GRAPHICS_STAGES
        };
        let set_layout = self.create_set_layout(kinds, stages)?;
        let own_set = self.create_binding_set(&set_layout, resources)?;
        let layout = self.create_pipeline_layout(&set_layout, push_bytes, stages)?;
        Ok(Pipeline {
            shared: self.shared.clone(),
            raw: vk::Pipeline::null(),
            layout,
            own_set,
            set_layout,
            push_bytes,
            vertex_bindings: 0,
            bind_point,
            stages,
        })
    }

    /// Builds a pipeline for a render pass (a target's) and binds `resources`.
    pub fn create_pipeline(
        &self,
        desc: &PipelineDesc,
        pass: &impl AsRef<RenderPass>,
        resources: &[Binding],
    ) -> Result<Pipeline> {
        let pass = pass.as_ref();
        for a in desc.vertex_bindings.iter().flat_map(|b| b.attrs.iter()) {
            let f = self.caps.format(a.format.vk()).buffer_features;
            if !f.contains(vk::FormatFeatureFlags::VERTEX_BUFFER) {
                return Err(Error::limit(
                    format!("vertex attributes of format {:?}", a.format),
                    "VK_FORMAT_FEATURE_VERTEX_BUFFER_BIT",
                    1,
                    0,
                ));
            }
        }
        if desc.depth != Depth::Off && !pass.depth {
            return Err(Error::Device(
                "a depth-tested pipeline needs a target with a depth attachment".into(),
            ));
        }
        let mut p = self.pipeline_shell(
            desc.bindings,
            resources,
            desc.push_constant_bytes,
            vk::PipelineBindPoint::GRAPHICS,
        )?;
        p.vertex_bindings = desc.vertex_bindings.len();
        let layout = p.layout;
        let d = self.device();
        // SAFETY: object creation on a valid device with create infos pointing at
        // locals; the pipeline is owned by `p`, the shader modules destroyed here.
        unsafe {
            let vs = self.create_shader_module(desc.vert)?;
            let fs = match self.create_shader_module(desc.frag) {
                Ok(f) => f,
                Err(e) => {
                    d.destroy_shader_module(vs, None);
                    return Err(e);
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
            let (vb, va) = vertex_input(desc.vertex_bindings);
            let vi = vk::PipelineVertexInputStateCreateInfo::default()
                .vertex_binding_descriptions(&vb)
                .vertex_attribute_descriptions(&va);
            let ia = vk::PipelineInputAssemblyStateCreateInfo::default().topology(if desc.strip {
                vk::PrimitiveTopology::TRIANGLE_STRIP
            } else {
                vk::PrimitiveTopology::TRIANGLE_LIST
            });
            let (viewports, scissors) = whole(pass);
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
            let att = [blend_attachment(desc.blend)];
            let cb = vk::PipelineColorBlendStateCreateInfo::default().attachments(&att);
            let on = desc.depth == Depth::Nearest;
            let ds = vk::PipelineDepthStencilStateCreateInfo::default()
                .depth_test_enable(on)
                .depth_write_enable(on)
                .depth_compare_op(vk::CompareOp::LESS);
            // The scissor is set per draw (`Gpu::scissor`): the whole target, or one
            // pixel for a frame's geometry alone (`bench --breakdown`).
            let dynamic = [vk::DynamicState::SCISSOR];
            let dyn_state = vk::PipelineDynamicStateCreateInfo::default().dynamic_states(&dynamic);
            let ci = [vk::GraphicsPipelineCreateInfo::default()
                .stages(&stages_ci)
                .dynamic_state(&dyn_state)
                .vertex_input_state(&vi)
                .input_assembly_state(&ia)
                .viewport_state(&vp)
                .rasterization_state(&rs)
                .multisample_state(&ms)
                .color_blend_state(&cb)
                .depth_stencil_state(&ds)
                .layout(layout)
                .render_pass(pass.raw)
                .subpass(0)];
            let res = d.create_graphics_pipelines(vk::PipelineCache::null(), &ci, None);
            d.destroy_shader_module(vs, None);
            d.destroy_shader_module(fs, None);
            p.raw = res.map_err(|(_, e)| vkerr("vkCreateGraphicsPipelines")(e))?[0];
            Ok(p)
        }
    }
}

/// The viewport and scissor covering a pass's whole target.
fn whole(pass: &RenderPass) -> ([vk::Viewport; 1], [vk::Rect2D; 1]) {
    let viewports = [vk::Viewport {
        x: 0.0,
        y: 0.0,
        width: pass.width as f32,
        height: pass.height as f32,
        min_depth: 0.0,
        max_depth: 1.0,
    }];
    let scissors = [vk::Rect2D {
        offset: vk::Offset2D { x: 0, y: 0 },
        extent: vk::Extent2D {
            width: pass.width,
            height: pass.height,
        },
    }];
    (viewports, scissors)
}

/// The colour attachment's blend state of a [`Blend`]: (colour op, alpha op,
/// source and destination factors of colour, then of alpha).
fn blend_attachment(blend: Blend) -> vk::PipelineColorBlendAttachmentState {
    let (cop, aop, sc, dc, sa, da) = match blend {
        Blend::Replace => (
            vk::BlendOp::ADD,
            vk::BlendOp::ADD,
            vk::BlendFactor::ONE,
            vk::BlendFactor::ZERO,
            vk::BlendFactor::ONE,
            vk::BlendFactor::ZERO,
        ),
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
        Blend::Over => (
            vk::BlendOp::ADD,
            vk::BlendOp::ADD,
            vk::BlendFactor::ONE,
            vk::BlendFactor::ONE_MINUS_SRC_ALPHA,
            vk::BlendFactor::ONE,
            vk::BlendFactor::ONE_MINUS_SRC_ALPHA,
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
    vk::PipelineColorBlendAttachmentState::default()
        .blend_enable(blend != Blend::Replace)
        .color_blend_op(cop)
        .alpha_blend_op(aop)
        .src_color_blend_factor(sc)
        .dst_color_blend_factor(dc)
        .src_alpha_blend_factor(sa)
        .dst_alpha_blend_factor(da)
        .color_write_mask(vk::ColorComponentFlags::RGBA)
}

/// The vertex input state's bindings and attributes of `bindings` (binding i
/// the i-th array, per vertex).
fn vertex_input(
    bindings: &[VertexBinding],
) -> (
    Vec<vk::VertexInputBindingDescription>,
    Vec<vk::VertexInputAttributeDescription>,
) {
    let vb: Vec<vk::VertexInputBindingDescription> = bindings
        .iter()
        .enumerate()
        .map(|(i, b)| vk::VertexInputBindingDescription {
            binding: i as u32,
            stride: b.stride,
            input_rate: vk::VertexInputRate::VERTEX,
        })
        .collect();
    let va: Vec<vk::VertexInputAttributeDescription> = bindings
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
    (vb, va)
}

/// Faces are listed counter-clockwise seen from outside (`mesh::FACE_VERTS`).
/// The camera maps world "up" to the top of the image (clip y = −v), so a face
/// seen from outside is counter-clockwise on screen, which Vulkan's signed-area
/// rule (with its minus sign for the y-down framebuffer) also calls
/// counter-clockwise.
const FRONT_FACE: vk::FrontFace = vk::FrontFace::COUNTER_CLOCKWISE;
