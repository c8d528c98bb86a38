//! Building the compute path for a scene: what it refuses, the fixed-point
//! scale, the target's ranges, the kernels' variant and their binding sets, and
//! the split of the tets between the kernels and the raster pass.

use super::*;
use crate::render::common::Sphere;

/// The largest value a pixel can gather for the model: the bound of its sums,
/// which sets the fixed-point scale (chords are at most the mesh's diameter).
fn pixel_bound(scene: &Scene, prep: &Prepared, sphere: &Sphere) -> f64 {
    let diameter = 2.0 * sphere.radius;
    let tf = &prep.tf;
    let rgb_max = tf
        .points
        .iter()
        .map(|p| p.1[0].max(p.1[1]).max(p.1[2]))
        .fold(1.0f64, f64::max);
    match scene.model.spec().bound {
        Bound::Chord => diameter,
        _ => diameter * scene.density * tf.max_alpha() * rgb_max,
    }
    .max(1e-30)
}

impl<'g> ComputeRenderer<'g> {
    pub fn new(gpu: &'g Gpu, scene: &Scene, prep: &'g Prepared) -> Result<ComputeRenderer<'g>> {
        check(gpu, scene)?;
        let model = scene.model;
        let composite = model.spec().composite;
        let inner = data_scene(scene);
        let (w, h) = (scene.width as u32, scene.height as u32);
        let pixels = w as u64 * h as u64;
        // The isosurface resolve reads any cell's planes and field.
        let any_cell = composite == Composite::Nearest;
        let data = TetData::new(gpu, &inner, prep, (false, any_cell, true))?;
        let pass = RasterPass::new(gpu, &inner, prep, &data)?;
        let cells = data.stats.tets as u32;
        // Sums stay below 2³¹ with the rounding of every contribution to spare.
        let bound = pixel_bound(scene, prep, &Sphere::of_bounds(prep.mesh.bounds()));
        let fixed_scale = (1u64 << 31) as f64 / (bound * 1.01);
        // More cells than one planes binding holds: a dispatch per chunk, and
        // every tet in compute (the raster list would span the chunks).
        let (chunk, chunks) = data.chunking();
        let split_off = split_off(composite, scene.depth_cue, chunks);
        let hybrid = split_off.is_none();
        // The raster list holds a cell id a listed cell, where the split is on.
        let (acc, list, out) = target_ranges(pixels, if hybrid { cells } else { 0 });
        // The raster part's texels (at most 16 bytes a pixel), after the values,
        // where the listed tets go to the raster pass.
        let raster = (hybrid && scene.knobs.large_tets == LargeTets::Raster).then(|| {
            (
                out.0 + out.1.div_ceil(256) * 256,
                pass.listed_target().image_bytes(),
            )
        });
        let end = raster.map_or(out.0 + out.1, |r| r.0 + r.1);
        let (usage, on) = (gpu::BufferUsage::Indirect, gpu::MemoryLocation::GpuOnly);
        let target =
            gpu.create_buffer(end, usage, on, Some(MemoryKind::Device), "compute target")?;
        let out_scale = 1.0 / data.table_scale();
        // Bindings: the modern data (0–4) and its table (5, where the model has
        // one), then the target's.
        let mut b = data.chunk_bindings(0);
        let data_count = b.kinds.len();
        let (float, packed) = accumulation(gpu, scene.knobs.accumulate, composite);
        let table = (b.kinds.last() == Some(&BindingKind::Texture)).then(|| data_count - 1);
        let mut defines = base_defines(model, table, float, packed);
        // The target's ranges at the next bindings, their numbers as defines:
        // the accumulation words (again as floats, or in pairs, where so
        // accumulated), the list, the values, the raster part's texels.
        let acc_as = [
            (true, "ACC_BINDING"),
            (float, "ACCF_BINDING"),
            (packed, "ACCP_BINDING"),
        ];
        let mut named: Vec<_> = acc_as.iter().filter(|a| a.0).map(|a| (a.1, acc)).collect();
        named.extend([("LIST_BINDING", list), ("OUT_BINDING", out)]);
        if let Some(r) = raster {
            named.push(("RASTER_BINDING", r));
            defines.extend(raster_defines(&pass, &data)?);
        }
        for (name, (offset, range)) in named {
            defines.push((name.to_string(), b.kinds.len().to_string()));
            b.push(storage(&target, offset, range));
        }
        let (kinds, res) = (b.kinds, b.resources);
        defines.extend(scene_defines(scene, prep, data.integration)?);
        let stored = data.stored;
        defines.extend(tet_data::address_defines(
            stored.addressed.then_some(stored.chunk),
        ));
        defines.extend(data.reading.define());
        let large_group = large_group(gpu);
        defines.push(("LARGE_GROUP".into(), large_group.to_string()));
        if hybrid {
            defines.extend(hybrid_defines(&pass, &data, !prep.camera.is_ortho()));
        }
        let Kernels {
            clear,
            resolve,
            kernel,
            chunk_sets,
            large,
        } = kernels(
            gpu,
            &defines,
            &kinds,
            &res,
            (&data, data_count, chunks),
            hybrid && scene.knobs.large_tets == LargeTets::Group,
        )?;
        drop(res);
        let headers = counter_readbacks(gpu)?;
        Ok(ComputeRenderer {
            gpu,
            data,
            pass,
            target,
            list,
            out,
            raster: raster.map(|r| r.0),
            clear,
            kernel,
            chunk_sets,
            resolve,
            chunk,
            width: w,
            height: h,
            cells,
            fixed_scale,
            out_scale,
            headers,
            submitted: 0,
            in_flight: Default::default(),
            knobs: scene.knobs.clone(),
            split_off,
            packed,
            large,
            large_group,
            last: None,
            raster_fragments: None,
            ortho: prep.camera.is_ortho(),
        })
    }
}

/// Why every tet stays in compute, where the split is off.
fn split_off(composite: Composite, depth_cue: f64, chunks: u32) -> Option<&'static str> {
    if composite == Composite::Nearest {
        Some("isosurfaces take the nearest crossing by one atomic min over all tets")
    } else if composite == Composite::Product && depth_cue > 0.0 {
        Some("a raster part of depth-cued absorption would not combine exactly")
    } else if chunks > 1 {
        Some("the planes span several bindings, which one raster list cannot")
    } else {
        None
    }
}

/// Whether the sums are f32 atomics (`--accumulate float`, for the additive
/// composites), and whether they are packed: emission and absorption add four
/// words a pixel, which go in two where the device has 64-bit atomics, a pair
/// of words each (every word's sum stays below 2³¹, so no carry crosses into
/// its neighbour: the same bits).
fn accumulation(gpu: &Gpu, accumulate: Accumulate, composite: Composite) -> (bool, bool) {
    let float = accumulate == Accumulate::Float
        && !matches!(composite, Composite::Max | Composite::Nearest);
    let packed = !float
        && gpu.caps.int64_atomics
        && matches!(composite, Composite::Sum | Composite::Product);
    (float, packed)
}

/// How the resolve reads the raster part's image: its format, and the
/// multipliers that turn its texels into values, exactly (as their bits).
fn raster_defines(pass: &RasterPass, data: &TetData) -> Result<Vec<(String, String)>> {
    let mut defines = Vec::new();
    let (t, scale) = (pass.listed_target(), pass.listed_scale(data));
    let format = match t.format {
        TexelFormat::Rgba32f => "RASTER_RGBA32F",
        TexelFormat::Rgba16f => "RASTER_RGBA16F",
        TexelFormat::Rgba8 => "RASTER_RGBA8",
        f => {
            return Err(Error::Device(format!(
                "the compute path's resolve reads no {} raster part",
                f.name()
            )))
        }
    };
    // The multipliers exactly, as their bits.
    let bits = scale.map(|x| format!("{:#x}u", x.to_bits())).join(", ");
    defines.extend([
        ("RASTER_BINDING_ON".to_string(), "1".to_string()),
        (format.to_string(), "1".to_string()),
        (
            "RASTER_SCALE".to_string(),
            format!("uintBitsToFloat(uvec4({bits}))"),
        ),
    ]);
    Ok(defines)
}

/// The variant's defines the scene decides: integration, clip planes, depth
/// cue, a probe, the projection.
fn scene_defines(
    scene: &Scene,
    prep: &Prepared,
    integration: Integration,
) -> Result<Vec<(String, String)>> {
    let mut defines = Vec::new();
    if integration == Integration::Analytic {
        defines.extend(tet_data::analytic_defines(prep));
    }
    if !scene.knobs.clip.is_empty() {
        defines.push(("CLIP".into(), "1".into()));
    }
    if scene.depth_cue > 0.0 {
        defines.push(("DEPTH_CUE".into(), "1".into()));
    }
    defines.extend(Probe::define_for(
        scene.knobs.probe,
        "compute",
        scene.model,
        &scene.knobs,
    )?);
    if !prep.camera.is_ortho() {
        defines.push(("PERSPECTIVE".into(), "1".into()));
    }
    Ok(defines)
}

/// A large tet's work group: a subgroup, within the group-size limits.
fn large_group(gpu: &Gpu) -> u32 {
    let limits = &gpu.caps.limits;
    gpu.caps.subgroup_size.clamp(
        1,
        limits.max_compute_work_group_size[0].min(limits.max_compute_work_group_invocations),
    )
}

/// The target's ranges: the accumulation words (16 bytes a pixel), the raster
/// list (its header, then a cell id each), the resolved values (16 bytes a
/// pixel), each at a 256-byte boundary.
fn target_ranges(pixels: u64, cells: u32) -> ((u64, u64), (u64, u64), (u64, u64)) {
    let align = |x: u64| x.div_ceil(256) * 256;
    let acc = (0, pixels * 16);
    let list = (align(acc.1), LIST_HEADER + 4 * cells as u64);
    let out = (list.0 + align(list.1), pixels * 16);
    (acc, list, out)
}

/// The compute path's pipelines: the clear, the resolve, the per-tet pass with
/// a binding set per further chunk of planes, and the large tets' work groups.
struct Kernels {
    clear: gpu::Pipeline,
    resolve: gpu::Pipeline,
    kernel: gpu::Pipeline,
    chunk_sets: Vec<gpu::BindingSet>,
    large: Option<gpu::Pipeline>,
}

/// Compiles the variants of compute.comp (`defines` and each pass's own) over
/// the bindings `res` (of `kinds`), the data's first `data_count` of them bound
/// a chunk of planes at a time (`chunks`).
fn kernels(
    gpu: &Gpu,
    defines: &[(String, String)],
    kinds: &[BindingKind],
    res: &[Binding],
    (data, data_count, chunks): (&TetData, usize, u32),
    large_groups: bool,
) -> Result<Kernels> {
    let pipeline = |extra: Option<&str>, res: &[Binding]| -> Result<gpu::Pipeline> {
        let mut d = defines.to_vec();
        if let Some(e) = extra {
            d.push((e.to_string(), "1".to_string()));
        }
        let shader = crate::render::glsl::compile_compute("compute.comp", &d)?;
        gpu.create_compute_pipeline(
            &ComputeDesc {
                shader: &shader,
                bindings: kinds,
                push_constant_bytes: std::mem::size_of::<ComputePush>() as u32,
            },
            res,
        )
    };
    let (clear, resolve) = (
        pipeline(Some("CLEAR"), res)?,
        pipeline(Some("RESOLVE"), res)?,
    );
    // The per-tet pass: one pipeline, a binding set per further chunk of
    // planes (the chunk's planes, the same target).
    let kernel = pipeline(None, res)?;
    let chunk_sets = (1..chunks)
        .map(|c| gpu.bind_set(&kernel, &chunk_resources(data, c, &res[data_count..])))
        .collect::<Result<Vec<_>>>()?;
    let large = large_groups
        .then(|| pipeline(Some("LARGE_TETS"), res))
        .transpose()?;
    Ok(Kernels {
        clear,
        resolve,
        kernel,
        chunk_sets,
        large,
    })
}

/// A storage range of `buffer`.
fn storage(buffer: &gpu::Buffer, offset: u64, range: u64) -> Binding<'_> {
    Binding::Storage {
        buffer,
        offset,
        range,
    }
}

/// Where tets over the footprint limit go to the raster pass: the vertices each
/// listed cell adds to its draw, and the interpolation guard beyond which cells
/// stay in compute.
fn hybrid_defines(pass: &RasterPass, data: &TetData, perspective: bool) -> Vec<(String, String)> {
    vec![
        ("HYBRID".into(), "1".into()),
        (
            "LISTED_VERTICES".into(),
            pass.listed_vertices(data, perspective).to_string(),
        ),
        (
            "INTERPOLATION_GUARD_NDC".into(),
            format!("{:.1}", crate::render::near_pass::INTERPOLATION_GUARD_NDC),
        ),
    ]
}

/// The scene the data are built for: the modern path's; a product of
/// transmittances is summed as optical depths, read from the emission table,
/// whose alpha is k·mean(a): the segment's optical depth over l.
fn data_scene(scene: &Scene) -> Scene {
    let mut inner = scene.clone();
    inner.path = &crate::paths::MODERN;
    if scene.model.spec().composite == Composite::Product {
        inner.model = Model::Emission;
    }
    inner
}

/// More cells than one planes binding holds: a dispatch per chunk, and every
/// tet in compute (the raster list would span the chunks) — but the nearest
/// hit's resolve reads any cell's planes.
/// The model's variant of compute.comp, the table's binding where it has one,
/// and how it accumulates.
fn base_defines(
    model: Model,
    table: Option<usize>,
    float: bool,
    packed: bool,
) -> Vec<(String, String)> {
    let mut defines = vec![
        crate::render::glsl::model_define(model),
        ("COMPUTE".to_string(), "1".to_string()),
    ];
    if let Some(t) = table {
        defines.push(("TABLE_BINDING".into(), t.to_string()));
    }
    if float {
        defines.push(("FLOAT_ATOMICS".into(), "1".into()));
    }
    if packed {
        defines.push(("PACKED_ATOMICS".into(), "1".into()));
    }
    defines
}

/// The read-backs of the frames' counters, one per frame in flight.
fn counter_readbacks(gpu: &Gpu) -> Result<Vec<gpu::Buffer>> {
    (0..gpu::FRAMES_IN_FLIGHT)
        .map(|_| {
            gpu.create_buffer(
                HEADER_READ,
                gpu::BufferUsage::Readback,
                gpu::MemoryLocation::GpuToCpu,
                None,
                "compute counters read-back",
            )
        })
        .collect()
}
