//! The Vulkan layer — the only place with `ash` and `unsafe`. Everything above it
//! speaks in buffers, textures, pipelines, targets and milliseconds.
//!
//! One Vulkan concept per file: `context` (instance, device, queue, validation,
//! submission, timestamps), `buffer`, `texture`, `shader`, `pipeline`, `target`
//! (render target and read-back).

pub mod buffer;
pub mod context;
pub mod pipeline;
pub mod shader;
pub mod target;
pub mod texture;

pub use buffer::{Buffer, BufferUsage, MemoryKind};
pub use context::{DeviceInfo, Gpu};
pub use pipeline::{
    AttrFormat, Binding, BindingKind, Blend, Cull, Pipeline, PipelineDesc, VertexAttr,
    VertexBinding,
};
pub use shader::{ShaderSource, Stage};
pub use target::{Draw, Target};
pub use texture::{Filter, TexelFormat, Texture, TextureDesc};

use crate::error::Error;
use ash::vk;

/// Turns a Vulkan result code into a device error naming the call.
pub(crate) fn vkerr(what: &'static str) -> impl Fn(vk::Result) -> Error {
    move |r| Error::Device(format!("{what}: {r}"))
}
