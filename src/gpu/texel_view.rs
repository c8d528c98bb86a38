//! Uniform texel buffers: a buffer range read through a view of a 4-component
//! 32-bit format (`texelFetch` on a `samplerBuffer`). The same bytes a storage
//! binding reads, fetched as texels: a device whose shader compiler turns each
//! divergent storage load into a loop over the lanes (llvmpipe) gathers texels
//! in one vector operation (docs/results.md measures it).

use super::buffer::Buffer;
use super::context::{Gpu, Shared};
use super::vkerr;
use crate::error::{Error, Result};
use ash::vk;
use std::rc::Rc;

/// The texel of a view: four 32-bit floats or four 32-bit unsigned integers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Texel {
    F32x4,
    U32x4,
}

impl Texel {
    pub(crate) fn vk(self) -> vk::Format {
        match self {
            Texel::F32x4 => vk::Format::R32G32B32A32_SFLOAT,
            Texel::U32x4 => vk::Format::R32G32B32A32_UINT,
        }
    }

    /// Bytes a texel.
    pub const BYTES: u64 = 16;
}

/// A view of a buffer range as texels (a uniform texel buffer).
pub struct TexelView {
    shared: Rc<Shared>,
    pub(crate) raw: vk::BufferView,
}

impl Drop for TexelView {
    fn drop(&mut self) {
        self.shared.quiesce();
        // SAFETY: not in use (the device finished every submission in flight); an object of this device.
        unsafe { self.shared.device.destroy_buffer_view(self.raw, None) };
    }
}

impl Gpu {
    /// Whether `range` bytes at `offset` can be viewed as texels of `texel`:
    /// the format's feature, maxTexelBufferElements and the offset alignment
    /// (queried once, at open). The error names the limit that fails.
    fn texels_fit(&self, texel: Texel, offset: u64, range: u64) -> Result<()> {
        let f = self.caps.format(texel.vk()).buffer_features;
        if !f.contains(vk::FormatFeatureFlags::UNIFORM_TEXEL_BUFFER) {
            return Err(Error::limit(
                format!("uniform texel buffers of {:?}", texel.vk()),
                "VK_FORMAT_FEATURE_UNIFORM_TEXEL_BUFFER_BIT",
                1,
                0,
            ));
        }
        let l = &self.caps.limits;
        Gpu::within(
            || "a texel view's texels".into(),
            "maxTexelBufferElements",
            range / Texel::BYTES,
            l.max_texel_buffer_elements as u64,
        )?;
        let align = l.min_texel_buffer_offset_alignment.max(1);
        if !offset.is_multiple_of(align) {
            return Err(Error::limit(
                format!("a texel view at byte {offset}"),
                "minTexelBufferOffsetAlignment",
                align,
                offset % align,
            ));
        }
        Ok(())
    }

    /// A view of `range` bytes of `buffer` at `offset` as texels of `texel`
    /// (`range` a whole number of texels): `Error::Limit` naming the limit
    /// where the device cannot view it (`texels_fit`).
    pub fn texel_view(
        &self,
        buffer: &Buffer,
        (offset, range): (u64, u64),
        texel: Texel,
    ) -> Result<TexelView> {
        self.texels_fit(texel, offset, range)?;
        if range == 0 || !range.is_multiple_of(Texel::BYTES) || offset + range > buffer.size {
            return Err(Error::Device(format!(
                "a texel view of {range} bytes at {offset} in a buffer of {}",
                buffer.size
            )));
        }
        let ci = vk::BufferViewCreateInfo::default()
            .buffer(buffer.raw)
            .format(texel.vk())
            .offset(offset)
            .range(range);
        // SAFETY: object creation on a valid device with a create info pointing
        // at a buffer of this device; owned by the returned view.
        let raw = unsafe { self.device().create_buffer_view(&ci, None) }
            .map_err(vkerr("vkCreateBufferView"))?;
        Ok(TexelView {
            shared: self.shared.clone(),
            raw,
        })
    }
}
