//! Sampled 2D and 3D textures (the minimum texture, the pre-integration tables),
//! clamp-to-edge, uploaded through the staging helper.

use super::buffer::transfer_barrier;
use super::context::{Gpu, Shared};
use super::vkerr;
use crate::error::{Error, Result};
use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
use gpu_allocator::MemoryLocation;
use std::rc::Rc;

#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum TexelFormat {
    R8,
    R16,
    R32f,
    Rgba8,
    Rgba16f,
    Rgba32f,
}

impl TexelFormat {
    pub const ALL: [TexelFormat; 6] = [
        TexelFormat::R8,
        TexelFormat::R16,
        TexelFormat::R32f,
        TexelFormat::Rgba8,
        TexelFormat::Rgba16f,
        TexelFormat::Rgba32f,
    ];
    /// The format of a name (`r8`, …, `rgba32f`).
    pub fn from_name(s: &str) -> Option<TexelFormat> {
        TexelFormat::ALL.into_iter().find(|f| f.name() == s)
    }
    pub fn name(self) -> &'static str {
        match self {
            TexelFormat::R8 => "r8",
            TexelFormat::R16 => "r16",
            TexelFormat::R32f => "r32f",
            TexelFormat::Rgba8 => "rgba8",
            TexelFormat::Rgba16f => "rgba16f",
            TexelFormat::Rgba32f => "rgba32f",
        }
    }
    pub(crate) fn vk(self) -> vk::Format {
        match self {
            TexelFormat::R8 => vk::Format::R8_UNORM,
            TexelFormat::R16 => vk::Format::R16_UNORM,
            TexelFormat::R32f => vk::Format::R32_SFLOAT,
            TexelFormat::Rgba8 => vk::Format::R8G8B8A8_UNORM,
            TexelFormat::Rgba16f => vk::Format::R16G16B16A16_SFLOAT,
            TexelFormat::Rgba32f => vk::Format::R32G32B32A32_SFLOAT,
        }
    }
    pub fn channels(self) -> usize {
        match self {
            TexelFormat::R8 | TexelFormat::R16 | TexelFormat::R32f => 1,
            _ => 4,
        }
    }
    pub fn bytes_per_texel(self) -> usize {
        match self {
            TexelFormat::R8 => 1,
            TexelFormat::R16 => 2,
            TexelFormat::R32f | TexelFormat::Rgba8 => 4,
            TexelFormat::Rgba16f => 8,
            TexelFormat::Rgba32f => 16,
        }
    }
    /// The largest value stored without clamping or overflow, with headroom for
    /// filtering and blending: 1 for normalized formats, half of f16's 65504,
    /// 1e37 for f32.
    pub fn max_value(self) -> f64 {
        match self {
            TexelFormat::R8 | TexelFormat::R16 | TexelFormat::Rgba8 => 1.0,
            TexelFormat::Rgba16f => 32768.0,
            TexelFormat::R32f | TexelFormat::Rgba32f => 1e37,
        }
    }
    /// Below this a float format loses precision to subnormals (f16's normals
    /// start at 2⁻¹⁴; a factor 2¹⁰ more keeps a table's largest value at full
    /// precision); 0 for normalized formats.
    pub fn precise_above(self) -> f64 {
        match self {
            TexelFormat::R8 | TexelFormat::R16 | TexelFormat::Rgba8 => 0.0,
            TexelFormat::Rgba16f => 2f64.powi(-14 + 10),
            TexelFormat::R32f | TexelFormat::Rgba32f => 2f64.powi(-126 + 10),
        }
    }
    /// Whether values are clamped to [0, 1] (normalized integer formats).
    pub fn is_unorm(self) -> bool {
        matches!(
            self,
            TexelFormat::R8 | TexelFormat::R16 | TexelFormat::Rgba8
        )
    }
    /// Encodes f32 values (already in the format's range) as texel bytes.
    pub fn encode(self, values: &[f32]) -> Vec<u8> {
        match self {
            TexelFormat::R8 | TexelFormat::Rgba8 => values
                .iter()
                .map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
                .collect(),
            TexelFormat::R16 => values
                .iter()
                .flat_map(|v| ((v.clamp(0.0, 1.0) * 65535.0).round() as u16).to_le_bytes())
                .collect(),
            TexelFormat::R32f | TexelFormat::Rgba32f => {
                values.iter().flat_map(|v| v.to_le_bytes()).collect()
            }
            TexelFormat::Rgba16f => values
                .iter()
                .flat_map(|v| half::f16::from_f32(*v).to_le_bytes())
                .collect(),
        }
    }
    /// Decodes texel bytes back to f32.
    pub fn decode(self, bytes: &[u8]) -> Vec<f32> {
        match self {
            TexelFormat::R8 | TexelFormat::Rgba8 => {
                bytes.iter().map(|&b| b as f32 / 255.0).collect()
            }
            TexelFormat::R16 => bytes
                .chunks_exact(2)
                .map(|b| u16::from_le_bytes([b[0], b[1]]) as f32 / 65535.0)
                .collect(),
            TexelFormat::R32f | TexelFormat::Rgba32f => bytes
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect(),
            TexelFormat::Rgba16f => bytes
                .chunks_exact(2)
                .map(|b| half::f16::from_le_bytes([b[0], b[1]]).to_f32())
                .collect(),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Filter {
    Linear,
    Nearest,
}

impl Filter {
    pub fn name(self) -> &'static str {
        match self {
            Filter::Linear => "linear",
            Filter::Nearest => "nearest",
        }
    }
}

/// A texture: `extent[2] == 0` means 2D.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TextureDesc {
    pub extent: [u32; 3],
    pub format: TexelFormat,
    pub filter: Filter,
}

impl TextureDesc {
    pub fn is_3d(&self) -> bool {
        self.extent[2] > 0
    }
    pub fn texels(&self) -> usize {
        self.extent[0] as usize * self.extent[1] as usize * self.extent[2].max(1) as usize
    }
    pub fn bytes(&self) -> usize {
        self.texels() * self.format.bytes_per_texel()
    }
}

pub struct Texture {
    shared: Rc<Shared>,
    pub(crate) image: vk::Image,
    pub(crate) view: vk::ImageView,
    pub(crate) sampler: vk::Sampler,
    alloc: Option<Allocation>,
    pub desc: TextureDesc,
}

impl Drop for Texture {
    fn drop(&mut self) {
        self.shared.quiesce();
        // SAFETY: not in use (the device finished every submission in flight); objects of this device.
        unsafe {
            let d = &self.shared.device;
            d.destroy_sampler(self.sampler, None);
            d.destroy_image_view(self.view, None);
            d.destroy_image(self.image, None);
        }
        self.shared.free(self.alloc.take());
    }
}

impl Gpu {
    /// Creates a sampled texture and uploads `bytes` (already in `desc.format`);
    /// returns it with the GPU upload time (ms).
    /// What a texture must agree with: its bytes, its format's sampling and
    /// filtering, the device's largest image.
    fn check_texture(&self, desc: &TextureDesc, len: usize, name: &str) -> Result<()> {
        if len != desc.bytes() {
            return Err(Error::Device(format!(
                "texture '{name}': {} bytes for {} expected",
                len,
                desc.bytes()
            )));
        }
        let format = desc.format.vk();
        let feats = self.caps.format(format).optimal_tiling_features;
        let need = vk::FormatFeatureFlags::SAMPLED_IMAGE
            | if desc.filter == Filter::Linear {
                vk::FormatFeatureFlags::SAMPLED_IMAGE_FILTER_LINEAR
            } else {
                vk::FormatFeatureFlags::empty()
            };
        if !feats.contains(need) {
            return Err(Error::limit(
                format!(
                    "sampling {} textures with {} filtering",
                    desc.format.name(),
                    desc.filter.name()
                ),
                "VK_FORMAT_FEATURE_SAMPLED_IMAGE_FILTER_LINEAR_BIT",
                1,
                0,
            ));
        }
        let (max, limit) = if desc.is_3d() {
            (
                self.caps.limits.max_image_dimension3_d,
                "maxImageDimension3D",
            )
        } else {
            (
                self.caps.limits.max_image_dimension2_d,
                "maxImageDimension2D",
            )
        };
        let largest = desc.extent.iter().copied().max().unwrap_or(0);
        Gpu::within(
            || format!("texture '{name}'"),
            limit,
            largest as u64,
            max as u64,
        )?;
        Ok(())
    }

    /// A sampler clamping to the edge, with `filter` (no mipmaps).
    fn create_sampler(&self, filter: Filter) -> Result<vk::Sampler> {
        let f = if filter == Filter::Linear {
            vk::Filter::LINEAR
        } else {
            vk::Filter::NEAREST
        };
        let si = vk::SamplerCreateInfo::default()
            .mag_filter(f)
            .min_filter(f)
            .mipmap_mode(vk::SamplerMipmapMode::NEAREST)
            .address_mode_u(vk::SamplerAddressMode::CLAMP_TO_EDGE)
            .address_mode_v(vk::SamplerAddressMode::CLAMP_TO_EDGE)
            .address_mode_w(vk::SamplerAddressMode::CLAMP_TO_EDGE)
            .max_lod(0.0);
        // SAFETY: valid device and create info.
        unsafe { self.device().create_sampler(&si, None) }.map_err(vkerr("vkCreateSampler"))
    }

    pub fn upload_texture(
        &self,
        desc: TextureDesc,
        bytes: &[u8],
        name: &str,
    ) -> Result<(Texture, f64)> {
        self.check_texture(&desc, bytes.len(), name)?;
        let (ty, view_ty, extent) = image_kind(&desc);
        let ci = vk::ImageCreateInfo::default()
            .image_type(ty)
            .format(desc.format.vk())
            .extent(extent)
            .mip_levels(1)
            .array_layers(1)
            .samples(vk::SampleCountFlags::TYPE_1)
            .tiling(vk::ImageTiling::OPTIMAL)
            .usage(vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST)
            .initial_layout(vk::ImageLayout::UNDEFINED);
        let ImageParts { image, view, alloc } =
            self.create_image(&ci, view_ty, vk::ImageAspectFlags::COLOR, name)?;
        let range = vk::ImageSubresourceRange {
            aspect_mask: vk::ImageAspectFlags::COLOR,
            base_mip_level: 0,
            level_count: 1,
            base_array_layer: 0,
            layer_count: 1,
        };
        let sampler = self.create_sampler(desc.filter)?;
        let tex = Texture {
            shared: self.shared.clone(),
            image,
            view,
            sampler,
            alloc: Some(alloc),
            desc,
        };
        // Copy whole z-slices (rows for 2D) per staging chunk.
        let slice = if desc.is_3d() {
            desc.extent[0] as usize * desc.extent[1] as usize
        } else {
            desc.extent[0] as usize
        } * desc.format.bytes_per_texel();
        let total = bytes.len() as u64;
        let ms = self.staged_copy(bytes, slice, |cmd, d, staging, off, len| {
            if off == 0 {
                layout_barrier(
                    (d, cmd, image, range),
                    vk::ImageLayout::UNDEFINED,
                    vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                    vk::AccessFlags::empty(),
                    vk::AccessFlags::TRANSFER_WRITE,
                    vk::PipelineStageFlags::TOP_OF_PIPE,
                    vk::PipelineStageFlags::TRANSFER,
                );
            } else {
                layout_barrier(
                    (d, cmd, image, range),
                    vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                    vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                    vk::AccessFlags::TRANSFER_WRITE,
                    vk::AccessFlags::TRANSFER_WRITE,
                    vk::PipelineStageFlags::TRANSFER,
                    vk::PipelineStageFlags::TRANSFER,
                );
            }
            let (first, count) = ((off as usize / slice) as u32, (len as usize / slice) as u32);
            let (offset, ext) = slab(&desc, extent, first, count);
            let region = [vk::BufferImageCopy::default()
                .image_subresource(vk::ImageSubresourceLayers {
                    aspect_mask: vk::ImageAspectFlags::COLOR,
                    mip_level: 0,
                    base_array_layer: 0,
                    layer_count: 1,
                })
                .image_offset(offset)
                .image_extent(ext)];
            // SAFETY: the region lies inside the image and the staging buffer.
            unsafe {
                d.cmd_copy_buffer_to_image(
                    cmd,
                    staging,
                    image,
                    vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                    &region,
                )
            };
            if off + len == total {
                layout_barrier(
                    (d, cmd, image, range),
                    vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                    vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                    vk::AccessFlags::TRANSFER_WRITE,
                    vk::AccessFlags::SHADER_READ,
                    vk::PipelineStageFlags::TRANSFER,
                    vk::PipelineStageFlags::FRAGMENT_SHADER,
                );
            }
            transfer_barrier(d, cmd);
        })?;
        Ok((tex, ms))
    }
}

/// An image with its memory and a view: what textures and render targets share.
pub(crate) struct ImageParts {
    pub image: vk::Image,
    pub view: vk::ImageView,
    pub alloc: Allocation,
}

impl Gpu {
    /// Creates a single-mip image (2D or 3D, colour or depth) in device-local
    /// memory, bound, with a view of all of it. On failure nothing is left behind.
    pub(crate) fn create_image(
        &self,
        ci: &vk::ImageCreateInfo,
        view_type: vk::ImageViewType,
        aspect: vk::ImageAspectFlags,
        name: &str,
    ) -> Result<ImageParts> {
        let d = self.device();
        // SAFETY: valid device and create info; the image is destroyed on every
        // error path below, or owned by the caller.
        let image = unsafe { d.create_image(ci, None) }.map_err(vkerr("vkCreateImage"))?;
        // SAFETY: image of this device.
        let requirements = unsafe { d.get_image_memory_requirements(image) };
        let alloc = self
            .shared
            .allocator
            .borrow_mut()
            .as_mut()
            .ok_or_else(|| Error::Device("allocator gone".into()))
            .and_then(|al| {
                al.allocate(&AllocationCreateDesc {
                    name,
                    requirements,
                    location: MemoryLocation::GpuOnly,
                    linear: false,
                    allocation_scheme: AllocationScheme::GpuAllocatorManaged,
                })
                .map_err(|e| Error::Device(format!("allocating image '{name}': {e}")))
            });
        let alloc = match alloc {
            Ok(a) => a,
            Err(e) => {
                // SAFETY: unbound image, never used.
                unsafe { d.destroy_image(image, None) };
                return Err(e);
            }
        };
        let range = vk::ImageSubresourceRange {
            aspect_mask: aspect,
            base_mip_level: 0,
            level_count: 1,
            base_array_layer: 0,
            layer_count: 1,
        };
        // SAFETY: the memory satisfies the image's requirements; the view covers
        // the image just created.
        let view = unsafe {
            d.bind_image_memory(image, alloc.memory(), alloc.offset())
                .and_then(|_| {
                    d.create_image_view(
                        &vk::ImageViewCreateInfo::default()
                            .image(image)
                            .view_type(view_type)
                            .format(ci.format)
                            .subresource_range(range),
                        None,
                    )
                })
        };
        match view {
            Ok(view) => Ok(ImageParts { image, view, alloc }),
            Err(e) => {
                // SAFETY: never used; freed before returning.
                unsafe { d.destroy_image(image, None) };
                if let Some(al) = self.shared.allocator.borrow_mut().as_mut() {
                    let _ = al.free(alloc);
                }
                Err(vkerr("vkBindImageMemory/vkCreateImageView")(e))
            }
        }
    }
}

/// The image and view types of a texture, and its extent (depth 1 in 2D).
fn image_kind(desc: &TextureDesc) -> (vk::ImageType, vk::ImageViewType, vk::Extent3D) {
    if desc.is_3d() {
        (
            vk::ImageType::TYPE_3D,
            vk::ImageViewType::TYPE_3D,
            vk::Extent3D {
                width: desc.extent[0],
                height: desc.extent[1],
                depth: desc.extent[2],
            },
        )
    } else {
        (
            vk::ImageType::TYPE_2D,
            vk::ImageViewType::TYPE_2D,
            vk::Extent3D {
                width: desc.extent[0],
                height: desc.extent[1],
                depth: 1,
            },
        )
    }
}

/// The region of slices `first..first + count` (z-slices in 3D, rows in 2D).
fn slab(
    desc: &TextureDesc,
    extent: vk::Extent3D,
    first: u32,
    count: u32,
) -> (vk::Offset3D, vk::Extent3D) {
    if desc.is_3d() {
        (
            vk::Offset3D {
                x: 0,
                y: 0,
                z: first as i32,
            },
            vk::Extent3D {
                width: extent.width,
                height: extent.height,
                depth: count,
            },
        )
    } else {
        (
            vk::Offset3D {
                x: 0,
                y: first as i32,
                z: 0,
            },
            vk::Extent3D {
                width: extent.width,
                height: count,
                depth: 1,
            },
        )
    }
}

/// A layout transition of `image`'s colour `range` in `cmd`, with its accesses and stages.
fn layout_barrier(
    (d, cmd, image, range): (
        &ash::Device,
        vk::CommandBuffer,
        vk::Image,
        vk::ImageSubresourceRange,
    ),
    old: vk::ImageLayout,
    new: vk::ImageLayout,
    src_access: vk::AccessFlags,
    dst_access: vk::AccessFlags,
    src_stage: vk::PipelineStageFlags,
    dst_stage: vk::PipelineStageFlags,
) {
    let b = [vk::ImageMemoryBarrier::default()
        .old_layout(old)
        .new_layout(new)
        .src_access_mask(src_access)
        .dst_access_mask(dst_access)
        .image(image)
        .subresource_range(range)
        .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)];
    // SAFETY: barrier on an image of this device in a recording command buffer.
    unsafe {
        d.cmd_pipeline_barrier(
            cmd,
            src_stage,
            dst_stage,
            vk::DependencyFlags::empty(),
            &[],
            &[],
            &b,
        )
    };
}
