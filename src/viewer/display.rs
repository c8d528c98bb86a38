//! The viewer's display pass: a frame's finished values to the window's
//! pixels on the device (glsl/display.comp, what `Image::display_rgb` does on
//! the host for `render --out`), copied into the swapchain image and
//! presented in the frame's own submission — no read-back, no upload.

use crate::error::{Error, Result};
use crate::gpu::{
    self, Binding, BindingKind, ComputeDesc, Dispatch, Gpu, ImageIn, Presented, Swapchain,
    TexelFormat,
};
use crate::render::{glsl, DisplaySource, DisplayValues};
use bytemuck::{Pod, Zeroable};

/// Invocations per work group in glsl/display.comp.
const GROUP: u32 = 64;

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Push {
    mul: [f32; 4],
    /// The image's width and height, the window's.
    size: [u32; 4],
    /// The texel format, scaled to the maximum, BGRA.
    mode: [u32; 4],
}

/// The display shader's two passes (compiled once) and what they were last
/// built for.
pub struct DisplayPass {
    max_spv: Vec<u32>,
    convert_spv: Vec<u32>,
    built: Option<Built>,
}

/// The passes' buffers and pipelines for one source and window.
struct Built {
    /// The source's identity: its values' buffer or target, its size, the window's.
    key: (usize, (u32, u32), (u32, u32)),
    /// The target's texels copied out (an image source).
    texels: Option<gpu::Buffer>,
    maximum: gpu::Buffer,
    pixels: gpu::Buffer,
    max: gpu::ComputePipeline,
    convert: gpu::ComputePipeline,
}

/// The shader's code for a framebuffer's texel format.
fn format_code(f: TexelFormat) -> Result<u32> {
    match f {
        TexelFormat::Rgba32f => Ok(0),
        TexelFormat::Rgba16f => Ok(1),
        TexelFormat::Rgba8 => Ok(2),
        other => Err(Error::Device(format!(
            "the display pass reads rgba framebuffers, not {}",
            other.name()
        ))),
    }
}

impl DisplayPass {
    pub fn new() -> Result<DisplayPass> {
        let variant = |on: &str| [("MAX_PASS".to_string(), on.to_string())];
        Ok(DisplayPass {
            max_spv: glsl::compile_compute("display.comp", &variant("1"))?,
            convert_spv: glsl::compile_compute("display.comp", &variant("0"))?,
            built: None,
        })
    }

    /// Forgets what the passes were built for (the path or its buffers changed).
    pub fn forget(&mut self) {
        self.built = None;
    }

    /// Converts and presents the frame whose values `src` holds.
    pub fn present(
        &mut self,
        gpu: &Gpu,
        sc: &mut Swapchain,
        src: &DisplaySource,
    ) -> Result<Presented> {
        let (iw, ih) = src.size();
        let (addr, format) = match &src.values {
            DisplayValues::Image(t) => (*t as *const gpu::Target as usize, format_code(t.format)?),
            DisplayValues::Buffer { buffer, .. } => (*buffer as *const gpu::Buffer as usize, 0),
        };
        let key = (addr, (iw, ih), (sc.width, sc.height));
        if self.built.as_ref().map(|b| b.key) != Some(key) {
            self.built = None;
            self.built = Some(self.build(gpu, src, key)?);
        }
        let b = self
            .built
            .as_ref()
            .ok_or_else(|| Error::Device("no display pass".into()))?;
        let push = Push {
            mul: [src.mul[0], src.mul[1], src.mul[2], 0.0],
            size: [iw, ih, sc.width, sc.height],
            mode: [
                format,
                src.to_max as u32,
                (sc.format == ash::vk::Format::B8G8R8A8_UNORM) as u32,
                0,
            ],
        };
        let p = bytemuck::bytes_of(&push);
        let mut dispatches = Vec::with_capacity(2);
        if src.to_max {
            dispatches.push(Dispatch {
                pipeline: &b.max,
                set: None,
                groups: gpu.groups_covering(iw * ih, GROUP),
                push: p,
            });
        }
        dispatches.push(Dispatch {
            pipeline: &b.convert,
            set: None,
            groups: gpu.groups_covering(sc.width * sc.height, GROUP),
            push: p,
        });
        let image_in = match (&src.values, &b.texels) {
            (DisplayValues::Image(target), Some(buffer)) => Some(ImageIn {
                target,
                buffer,
                offset: 0,
            }),
            _ => None,
        };
        gpu.present_computed(sc, image_in, (&b.maximum, 0, 4), &dispatches, &b.pixels)
    }

    fn build(
        &self,
        gpu: &Gpu,
        src: &DisplaySource,
        key: (usize, (u32, u32), (u32, u32)),
    ) -> Result<Built> {
        let (iw, ih) = src.size();
        let (ww, wh) = key.2;
        let storage = |bytes: u64, name: &str| {
            gpu.create_buffer(
                bytes.max(4),
                gpu::BufferUsage::Storage,
                gpu::MemoryLocation::GpuOnly,
                None,
                name,
            )
        };
        let texels = match &src.values {
            DisplayValues::Image(t) => Some(storage(t.image_bytes(), "display texels")?),
            DisplayValues::Buffer { .. } => None,
        };
        let maximum = storage(4, "display maximum")?;
        let pixels = storage(ww as u64 * wh as u64 * 4, "display pixels")?;
        let values = match (&src.values, &texels) {
            (DisplayValues::Image(t), Some(b)) => Binding::Storage {
                buffer: b,
                offset: 0,
                range: t.image_bytes(),
            },
            (DisplayValues::Buffer { buffer, offset, .. }, _) => Binding::Storage {
                buffer,
                offset: *offset,
                range: iw as u64 * ih as u64 * 16,
            },
            _ => return Err(Error::Device("a display image without its texels".into())),
        };
        let resources = [
            values,
            Binding::Storage {
                buffer: &maximum,
                offset: 0,
                range: 4,
            },
            Binding::Storage {
                buffer: &pixels,
                offset: 0,
                range: ww as u64 * wh as u64 * 4,
            },
        ];
        let kinds = [BindingKind::Storage; 3];
        let pipeline = |spv: &[u32]| {
            gpu.create_compute_pipeline(
                &ComputeDesc {
                    shader: spv,
                    bindings: &kinds,
                    push_constant_bytes: std::mem::size_of::<Push>() as u32,
                },
                &resources,
            )
        };
        let max = pipeline(&self.max_spv)?;
        let convert = pipeline(&self.convert_spv)?;
        Ok(Built {
            key,
            texels,
            maximum,
            pixels,
            max,
            convert,
        })
    }
}
