//! What the GPU paths share: blending per model, the storage scales of
//! unit-range formats and their undoing on read-back, the depth range, the
//! pre-integration table, the stats of a GPU path and the words for device limits.

use super::PathStats;
use crate::camera::Frame;
use crate::error::Limit;
use crate::gpu::{Blend, Buffer, Gpu, MemoryKind};
use crate::image::Image;
use crate::knobs::Knobs;
use crate::optics::tf::TransferFunction;
use crate::optics::{Bound, Composite, Model, Stored, TableKind};
use glam::DVec3;

/// What `path` cannot draw, as the user's sentence: the model's spec says.
pub fn check_model(path: &str, model: Model) -> crate::error::Result<()> {
    match model.refusal(path) {
        None => Ok(()),
        Some(why) => Err(crate::error::Error::usage(why)),
    }
}

/// Framebuffer blending for a model's compositing (§5): the commutative ones
/// blend, the isosurface replaces (the depth test keeps the nearest hit).
pub fn blend_for(model: Model) -> Blend {
    match model.spec().composite {
        Composite::SumColorMaxAlpha => Blend::AddColorMaxAlpha,
        Composite::Sum => Blend::Add,
        Composite::Product => Blend::Multiply,
        Composite::Nearest => Blend::Replace,
        Composite::Over => Blend::Over,
        Composite::Max => Blend::Max,
    }
}

/// The depth test per model: only the nearest hit (opaque isosurfaces) needs one.
pub fn depth_for(model: Model) -> crate::gpu::Depth {
    if model.spec().composite == Composite::Nearest {
        crate::gpu::Depth::Nearest
    } else {
        crate::gpu::Depth::Off
    }
}

/// The bounding sphere of a mesh's bounds.
#[derive(Debug, Clone, Copy)]
pub struct Sphere {
    pub centre: DVec3,
    pub radius: f64,
}

impl Sphere {
    pub fn of_bounds(b: [f64; 6]) -> Sphere {
        let (centre, radius) = crate::mesh::bounding_sphere(b);
        Sphere {
            centre,
            radius: radius.max(1e-300),
        }
    }

    /// View depths (along −w from the eye) covering the sphere, never behind the
    /// eye: `near` is `near_min` at least (0 for orthographic).
    pub fn depth_range(&self, f: &Frame, near_min: f64) -> (f64, f64) {
        let dist = (f.eye - self.centre).dot(f.w);
        let near = (dist - 1.01 * self.radius).max(near_min);
        let far = (dist + 1.01 * self.radius).max(near + 1e-6 * self.radius);
        (near, far)
    }
}

/// How values are stored in the framebuffer: multiplied by `fb` (so unit-range
/// formats do not clamp), and tables by `table`.
#[derive(Debug, Clone, Copy)]
pub struct Scales {
    pub fb: f64,
    pub table: f64,
}

impl Scales {
    /// The scales of a scene's model and framebuffer for a mesh of bounding
    /// `sphere`, with tables stored multiplied by `table_scale`.
    pub fn new(
        scene: &crate::scene::Scene,
        tf: &TransferFunction,
        sphere: &Sphere,
        table_scale: f64,
    ) -> Scales {
        let (model, density) = (scene.model, scene.density);
        let framebuffer_max = scene.knobs.framebuffer.max_value();
        // A bound on a pixel's value: no ray is longer inside than the sphere's diameter.
        let bound = match model.spec().bound {
            Bound::Chord => 2.0 * sphere.radius,
            Bound::Emission => 2.0 * sphere.radius * density * tf.peak_emission(),
            Bound::Unit => 1.0,
        };
        // Unit-range framebuffers hold every pixel scaled into [0, 1] (as
        // before); float ones only when the pixel's bound would overflow them.
        let fb = if bound > 0.0 && (framebuffer_max == 1.0 || bound > framebuffer_max) {
            framebuffer_max / bound
        } else {
            1.0
        };
        Scales {
            fb,
            table: table_scale,
        }
    }

    /// The shader's output multiplier for l-weighted models.
    pub fn out_scale(&self) -> f64 {
        self.fb / self.table
    }

    /// Framebuffer values → GUIDE.md §4 values.
    pub fn to_values(&self, model: Model, px: Vec<[f32; 4]>, width: usize, height: usize) -> Image {
        let inv = (1.0 / self.fb) as f32;
        let tinv = (1.0 / self.table) as f32;
        let stored = model.spec().stored;
        let data = px
            .into_iter()
            .map(|p| match stored {
                Stored::FbColor => [p[0] * inv, p[1] * inv, p[2] * inv, p[3]],
                Stored::Fb => p.map(|x| x * inv),
                Stored::Transmittance => [p[0], p[1], p[2], 1.0 - p[3]],
                Stored::TableColor => [p[0] * tinv, p[1] * tinv, p[2] * tinv, p[3]],
                Stored::Table => p.map(|x| x * tinv),
            })
            .collect();
        Image {
            width,
            height,
            data,
        }
    }
}

/// The clear colour of the framebuffer per model.
pub fn clear_for(model: Model) -> [f32; 4] {
    model.spec().clear
}

/// What a GPU path built: sizes and the one-time passes' times.
#[derive(Debug, Clone, Copy)]
pub struct GpuStats {
    pub tets: usize,
    pub bytes_per_tet: f64,
    pub buffer_bytes: u64,
    /// GPU: the upload of the one buffer, the textures' upload.
    pub upload_ms: f64,
    pub build_ms: f64,
    /// CPU: the view-independent layout, the tables.
    pub layout_cpu_ms: f64,
    pub tables_cpu_ms: f64,
    /// CPU: the first touch of the layout's memory where the device's memory
    /// is the host's (`gpu::Filled`), apart from the layout's own work.
    pub first_touch_cpu_ms: f64,
}

impl GpuStats {
    /// The stats of a path whose data lies in `buffers` (the first holding its
    /// shared parts), asked for in `memory`.
    pub fn path_stats(
        &self,
        gpu: &Gpu,
        buffers: &[Buffer],
        memory: MemoryKind,
        notes: Vec<String>,
    ) -> PathStats {
        let buffer = &buffers[0];
        let mut notes = notes;
        if memory == MemoryKind::Host && gpu.caps.host_only_memory_types == 0 {
            notes.push(format!(
                "host memory asked for, but this device has no memory type that is host-visible and not device-local: the buffer is {}",
                buffer.memory_flags_name()
            ));
        }
        PathStats {
            device: gpu.info.clone(),
            tets: self.tets,
            bytes_per_tet: self.bytes_per_tet,
            buffer_bytes: self.buffer_bytes,
            device_bytes: buffers.iter().map(|b| b.size).sum(),
            device_local: buffer.device_local,
            memory_flags: buffer.memory_flags_name(),
            preprocess: vec![
                ("layout", self.layout_cpu_ms, false),
                ("first_touch", self.first_touch_cpu_ms, false),
                ("tables", self.tables_cpu_ms, false),
                ("upload", self.upload_ms, true),
                ("build", self.build_ms, true),
            ],
            notes,
        }
    }
}

/// The most lights the shaders take (`MAX_LIGHTS` in glsl/lighting.glsl).
pub const MAX_LIGHTS: usize = 16;

/// The lights of flat isosurface shading (std140), mirrored by `Lighting` in
/// glsl/lighting.glsl: x of `ambient_count` the ambient term, y the number of
/// lights; unit directions towards the lights and their diffuse colours.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Lighting {
    pub ambient_count: [f32; 4],
    pub dir: [[f32; 4]; MAX_LIGHTS],
    pub col: [[f32; 4]; MAX_LIGHTS],
}

/// A `#[repr(C)]` struct the host writes for a GLSL block: the compiled
/// shaders whose variants declare the block, its type name there, and the byte
/// offset of each of its members in order, as the host lays them out. The test
/// `tests/layouts.rs` reads the same offsets from the compiled SPIR-V.
#[derive(Debug, Clone)]
pub struct BlockLayout {
    pub shaders: &'static [&'static str],
    pub block: &'static str,
    pub offsets: Vec<u32>,
}

impl BlockLayout {
    /// Block `block` of `shaders`, its members at these byte offsets (`offset_of!`).
    pub fn new(
        shaders: &'static [&'static str],
        block: &'static str,
        offsets: impl IntoIterator<Item = usize>,
    ) -> BlockLayout {
        BlockLayout {
            shaders,
            block,
            offsets: offsets.into_iter().map(|o| o as u32).collect(),
        }
    }
}

impl Lighting {
    /// Its layout: `Lighting` of glsl/lighting.glsl.
    pub fn layout() -> BlockLayout {
        use std::mem::offset_of;
        BlockLayout::new(
            &["modern.vert", "modern.frag", "legacy.vert", "compute.comp"],
            "Lighting",
            [
                offset_of!(Lighting, ambient_count),
                offset_of!(Lighting, dir),
                offset_of!(Lighting, col),
            ],
        )
    }

    pub fn of(scene: &crate::scene::Scene) -> crate::error::Result<Lighting> {
        let lights = &scene.lights;
        if lights.len() > MAX_LIGHTS {
            return Err(crate::error::Error::usage(format!(
                "--light: the GPU paths take at most {MAX_LIGHTS} lights, {} given",
                lights.len()
            )));
        }
        let mut l = <Lighting as bytemuck::Zeroable>::zeroed();
        l.ambient_count = [
            crate::optics::ISO_AMBIENT as f32,
            lights.len() as f32,
            0.0,
            0.0,
        ];
        for (i, li) in lights.iter().enumerate() {
            let [x, y, z] = li.direction.map(|v| v as f32);
            let [r, g, b] = li.color.map(|v| v as f32);
            l.dir[i] = [x, y, z, 0.0];
            l.col[i] = [r, g, b, 0.0];
        }
        Ok(l)
    }
}

/// The descriptor bindings of a pass, in binding order, with their kinds.
#[derive(Default)]
pub struct Bindings<'a> {
    pub kinds: Vec<crate::gpu::BindingKind>,
    pub resources: Vec<crate::gpu::Binding<'a>>,
}

impl<'a> Bindings<'a> {
    pub fn push(&mut self, b: crate::gpu::Binding<'a>) {
        self.kinds.push(b.kind());
        self.resources.push(b);
    }
    /// The table, where the model has one.
    pub fn table(&mut self, t: Option<&'a crate::gpu::Texture>) {
        if let Some(t) = t {
            self.push(crate::gpu::Binding::Texture(t));
        }
    }
}

/// The pipeline of a commutative pass (§5): the model's blending, back faces
/// culled, no depth test, no vertex arrays; callers change what differs.
pub fn pass_desc<'a>(
    vert: &'a [u32],
    frag: &'a [u32],
    model: Model,
    bindings: &'a [crate::gpu::BindingKind],
    push_constant_bytes: usize,
) -> crate::gpu::PipelineDesc<'a> {
    crate::gpu::PipelineDesc {
        vert,
        frag,
        vertex_bindings: &[],
        blend: blend_for(model),
        cull: crate::gpu::Cull::Back,
        strip: false,
        depth: depth_for(model),
        bindings,
        push_constant_bytes: push_constant_bytes as u32,
    }
}

/// The colour target of a scene's image, with a depth attachment where the
/// model has a depth test.
pub fn color_target(
    gpu: &Gpu,
    scene: &crate::scene::Scene,
) -> crate::error::Result<crate::gpu::Target> {
    gpu.create_target(crate::gpu::TargetDesc {
        width: scene.width as u32,
        height: scene.height as u32,
        format: scene.knobs.framebuffer,
        depth: depth_for(scene.model) != crate::gpu::Depth::Off,
    })
}

/// Reads a target back and undoes its storage scales: GUIDE.md §4 values and
/// the read-back time (ms).
pub fn read_values(
    gpu: &Gpu,
    target: &mut crate::gpu::Target,
    scales: &Scales,
    model: Model,
) -> crate::error::Result<(Image, f64)> {
    let (px, ms) = gpu.readback(target)?;
    let (w, h) = (target.width as usize, target.height as usize);
    Ok((scales.to_values(model, px, w, h), ms))
}

/// The user's sentence for a device limit any GPU path can meet: which flag
/// to change.
pub fn advise(l: &Limit) -> Option<String> {
    Some(
        match l.limit {
            "maxFramebufferWidth" | "maxFramebufferHeight" => "use a smaller --size",
            "maxImageDimension3D" | "maxImageDimension2D" => {
                "use a smaller --min-texture or --table"
            }
            "maxMemoryAllocationSize" => {
                "use a smaller mesh, or --vertex-format i16 on the legacy path"
            }
            "memoryHeapSize" | "host memory available" => {
                "use a smaller mesh; on the legacy path --vertex-format i16 (456 bytes a tet, 720 in f32); on the modern path --hull-corners vertex (no room of 64-256 bytes a cell for the corners)"
            }
            "VK_FORMAT_FEATURE_SAMPLED_IMAGE_FILTER_LINEAR_BIT" => {
                "choose another --min-format, --table-format or --min-filter nearest"
            }
            "VK_FORMAT_FEATURE_COLOR_ATTACHMENT_BLEND_BIT" => "choose another --framebuffer",
            _ => return None,
        }
        .to_string(),
    )
}

/// The note naming the table a model uses, if any.
pub fn table_note(model: Model, opts: &Knobs) -> Option<String> {
    model.spec().table.dims().map(|d| {
        let what = if model.spec().table == TableKind::Iso {
            format!("isosurface table, thickened by {} texels", opts.iso_thicken)
        } else {
            "pre-integration table".to_string()
        };
        format!(
            "{what} {d}D, {} texels per axis{}, {}",
            opts.table,
            opts.table_why
                .map(|w| format!(" ({w})"))
                .unwrap_or_default(),
            opts.table_format.name()
        )
    })
}

/// The pre-integration table a model needs, built on the CPU and uploaded.
pub struct TableTexture {
    pub texture: Option<crate::gpu::Texture>,
    /// Coordinate maps `(a_s, b_s, a_l, b_l)`.
    pub coords: [f64; 4],
    pub scale: f64,
    pub gpu_ms: f64,
    pub cpu_ms: f64,
}

pub fn table_texture(
    gpu: &crate::gpu::Gpu,
    scene: &crate::scene::Scene,
    prep: &super::Prepared,
) -> crate::error::Result<TableTexture> {
    use crate::optics::tables::{coord_map, Table};
    let opts = &scene.knobs;
    let t0 = std::time::Instant::now();
    let table = match scene.model.spec().table {
        TableKind::Iso => Some(Table::iso(
            &scene.isovalues,
            prep.scalar_range,
            opts.table,
            opts.iso_thicken,
        )),
        _ => Table::build(
            scene.model,
            &prep.tf,
            scene.density,
            prep.scalar_range,
            prep.max_edge,
            opts.table,
            crate::optics::tables::Fit {
                max: opts.table_format.max_value(),
                small: opts.table_format.precise_above(),
            },
            scene.depth_cue,
        ),
    };
    let cpu_ms = t0.elapsed().as_secs_f64() * 1e3;
    let Some(t) = table else {
        let c = coord_map(0.0, 1.0, 2);
        return Ok(TableTexture {
            texture: None,
            coords: [c.a, c.b, c.a, c.b],
            scale: 1.0,
            gpu_ms: 0.0,
            cpu_ms,
        });
    };
    let desc = crate::gpu::TextureDesc {
        extent: t.extent,
        format: opts.table_format,
        filter: crate::gpu::Filter::Linear,
    };
    let (tex, gpu_ms) = gpu.upload_texture(
        desc,
        &opts.table_format.encode(&t.values),
        "pre-integration table",
    )?;
    let (s, l) = (t.s_coord(), t.l_coord());
    Ok(TableTexture {
        texture: Some(tex),
        coords: [s.a, s.b, l.a, l.b],
        scale: t.scale,
        gpu_ms,
        cpu_ms,
    })
}

/// Where a raster path's frame leaves its values: its `target`, drawn with
/// `scales` for `model` (the viewer's display pass reads them there).
pub fn target_display<'a>(
    target: &'a crate::gpu::Target,
    scales: &Scales,
    model: Model,
) -> super::DisplaySource<'a> {
    let one = scales.to_values(model, vec![[1.0; 4]], 1, 1).data[0];
    super::DisplaySource {
        values: super::DisplayValues::Image(target),
        mul: [one[0], one[1], one[2]],
        to_max: model.spec().display == crate::optics::Display::ToMax,
    }
}
