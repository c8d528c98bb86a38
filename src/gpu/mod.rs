//! The Vulkan layer — the only place with `ash` and `unsafe`. Everything above it
//! speaks in buffers, textures, pipelines, targets and milliseconds. Its errors
//! speak Vulkan only (a limit that does not fit is `Error::Limit`, naming the
//! limit); `render/` words them for the user.
//!
//! One Vulkan concept per file: `capabilities` (the device chosen and what it
//! can do, queried once), `context` (instance, device, validation, timestamps), `ring` (command
//! buffers, fences, queries), `submit` (submissions: frames in flight), `upload` (a frame's own
//! uploads), `buffer`, `buffer_set` (a path's data split at the allocation
//! limit), `texture`, `texel_view` (buffer ranges read as texels), `shader`,
//! `descriptors`, `pipeline` (graphics), `compute`, `render_pass`, `target`
//! (render target, draws and read-back), `validation` (the layer's messages).

pub mod buffer;
pub mod buffer_set;
pub mod capabilities;
pub mod compute;
pub mod context;
pub mod descriptors;
pub mod dispatch;
pub mod pipeline;
pub mod render_pass;
pub mod ring;
pub mod shader;
pub mod submit;
pub mod swapchain;
pub mod target;
pub mod texel_view;
pub mod texture;
pub mod upload;
pub mod validation;

pub use buffer::{memory_flags_name, Buffer, BufferUsage, MemoryKind, MemoryLocation, Part};
pub use buffer_set::{Filled, Place};
pub use capabilities::{Capabilities, DeviceInfo};
pub use compute::{ComputeDesc, ComputePipeline, Dispatch, Groups, ImageIn};
pub use context::{Geometry, Gpu, WindowHandles};
pub use descriptors::{Binding, BindingKind, BindingSet};
pub use pipeline::{
    AttrFormat, Blend, Cull, Depth, Pipeline, PipelineDesc, VertexAttr, VertexBinding,
};
pub use render_pass::RenderPass;
pub use ring::{Done, Ticket, FRAMES_IN_FLIGHT};
pub use shader::{ShaderSource, Stage};
pub use swapchain::{Presented, Swapchain};
pub use target::{Draw, DrawCall, Target, TargetDesc};
pub use texel_view::{Texel, TexelView};
pub use texture::{Filter, TexelFormat, Texture, TextureDesc};
pub use upload::{FrameStaging, Upload};

use crate::error::Error;
use ash::vk;

/// Turns a Vulkan result code into a device error naming the call.
pub(crate) fn vkerr(what: &'static str) -> impl Fn(vk::Result) -> Error {
    move |r| Error::Device(format!("{what}: {r}"))
}

/// Every format whose properties `Capabilities` records at open.
pub(crate) static KNOWN_FORMATS: std::sync::LazyLock<Vec<vk::Format>> =
    std::sync::LazyLock::new(|| {
        let mut v: Vec<vk::Format> = TexelFormat::ALL.iter().map(|f| f.vk()).collect();
        v.extend(AttrFormat::ALL.iter().map(|f| f.vk()));
        v.push(vk::Format::D32_SFLOAT);
        // The texel views' unsigned texels (their floats are AttrFormat::F32x4's).
        v.push(vk::Format::R32G32B32A32_UINT);
        v
    });
