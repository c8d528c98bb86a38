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
        // The data are the modern path's; a product of transmittances is summed
        // as optical depths, read from the emission table, whose alpha is
        // k·mean(a): the segment's optical depth over l.
        let mut inner = scene.clone();
        inner.path = &crate::paths::MODERN;
        if composite == Composite::Product {
            inner.model = Model::Emission;
        }
        let (w, h) = (scene.width as u32, scene.height as u32);
        let pixels = w as u64 * h as u64;
        // The accumulation words are one storage binding: the image size decides it.
        Gpu::within(
            || format!("{ACCUMULATION} of a {w}×{h} image (16 bytes a pixel)"),
            "maxStorageBufferRange",
            pixels * 16,
            gpu.caps.limits.max_storage_buffer_range as u64,
        )?;
        let data = TetData::new(gpu, &inner, prep)?;
        let pass = RasterPass::new(gpu, &inner, prep, &data)?;
        let cells = data.stats.tets as u32;
        let acc_bytes = pixels * 16;
        let list_bytes = LIST_HEADER + 4 * cells as u64;
        let out_bytes = pixels * 16;
        let align = |x: u64| x.div_ceil(256) * 256;
        let acc = (0, acc_bytes);
        let list = (align(acc_bytes), list_bytes);
        let out = (list.0 + align(list_bytes), out_bytes);
        let sphere = Sphere::of_bounds(prep.mesh.bounds());
        let bound = pixel_bound(scene, prep, &sphere);
        // Sums stay below 2³¹ with the rounding of every contribution to spare.
        let fixed_scale = (1u64 << 31) as f64 / (bound * 1.01);
        let integration = scene.knobs.integration.unwrap_or(Integration::Table);
        // More cells than one planes binding holds: a dispatch per chunk, and
        // every tet in compute (the raster list would span the chunks).
        let (chunk, chunks) = data.chunking();
        if chunks > 1 && composite == Composite::Nearest {
            return Err(Error::limit(
                "isosurfaces on the compute path (their resolve reads any cell's planes)",
                "maxStorageBufferRange",
                64 * cells as u64,
                64 * chunk as u64,
            ));
        }
        // Why every tet stays in compute, where the split is off.
        let split_off = if composite == Composite::Nearest {
            Some("isosurfaces take the nearest crossing by one atomic min over all tets")
        } else if composite == Composite::Product && scene.depth_cue > 0.0 {
            Some("a raster part of depth-cued absorption would not combine exactly")
        } else if chunks > 1 {
            Some("the planes span several bindings, which one raster list cannot")
        } else {
            None
        };
        let hybrid = split_off.is_none();
        // The raster part's texels (at most 16 bytes a pixel), after the values,
        // where the listed tets go to the raster pass.
        let raster = (hybrid && scene.knobs.large_tets == LargeTets::Raster)
            .then(|| (out.0 + align(out_bytes), pass.listed_target().image_bytes()));
        let target = gpu.create_buffer(
            raster.map_or(out.0 + out.1, |r| r.0 + r.1),
            gpu::BufferUsage::Indirect,
            gpu::MemoryLocation::GpuOnly,
            Some(MemoryKind::Device),
            "compute target",
        )?;
        let out_scale = 1.0 / data.table_scale();
        // Bindings: the modern data (0–4) and its table (5, where the model has
        // one), then the target's.
        let mut b = data.chunk_bindings(0);
        let data_count = b.kinds.len();
        let mut defines = vec![
            crate::render::glsl::model_define(model),
            ("COMPUTE".to_string(), "1".to_string()),
        ];
        if b.kinds.last() == Some(&BindingKind::Texture) {
            defines.push(("TABLE_BINDING".into(), (data_count - 1).to_string()));
        }
        let float = scene.knobs.accumulate == Accumulate::Float
            && !matches!(composite, Composite::Max | Composite::Nearest);
        if float {
            defines.push(("FLOAT_ATOMICS".into(), "1".into()));
        }
        // Emission and absorption add four words a pixel: where the device has
        // 64-bit atomics they go in two, a pair of words each (every word's sum
        // stays below 2³¹, so no carry crosses into its neighbour: the same bits).
        let packed = !float
            && gpu.caps.int64_atomics
            && matches!(composite, Composite::Sum | Composite::Product);
        if packed {
            defines.push(("PACKED_ATOMICS".into(), "1".into()));
        }
        // The target's ranges at the next bindings, their numbers as defines.
        let mut named = vec![("ACC_BINDING", acc)];
        if float {
            named.push(("ACCF_BINDING", acc)); // the same words, as floats
        }
        if packed {
            named.push(("ACCP_BINDING", acc)); // the same words, in pairs
        }
        named.extend([("LIST_BINDING", list), ("OUT_BINDING", out)]);
        if let Some(r) = raster {
            named.push(("RASTER_BINDING", r));
            let (t, scale) = (pass.listed_target(), pass.listed_scale(&data));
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
        }
        for (name, (offset, range)) in named {
            defines.push((name.to_string(), b.kinds.len().to_string()));
            b.push(Binding::Storage {
                buffer: &target,
                offset,
                range,
            });
        }
        let (kinds, res) = (b.kinds, b.resources);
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
        // A large tet's work group: a subgroup, within the group-size limits.
        let limits = &gpu.caps.limits;
        let large_group = gpu.caps.subgroup_size.clamp(
            1,
            limits.max_compute_work_group_size[0].min(limits.max_compute_work_group_invocations),
        );
        defines.push(("LARGE_GROUP".into(), large_group.to_string()));
        if hybrid {
            defines.push(("HYBRID".into(), "1".into()));
            // The vertices each listed cell adds to the raster pass's draw.
            defines.push((
                "LISTED_VERTICES".into(),
                pass.listed_vertices(&data, !prep.camera.is_ortho())
                    .to_string(),
            ));
            // Cells projecting beyond the raster pass's interpolation guard stay in compute.
            defines.push((
                "INTERPOLATION_GUARD_NDC".into(),
                format!("{:.1}", crate::render::modern::INTERPOLATION_GUARD_NDC),
            ));
        }
        let pipeline = |extra: Option<&str>, res: &[Binding]| -> Result<gpu::Pipeline> {
            let mut d = defines.clone();
            if let Some(e) = extra {
                d.push((e.to_string(), "1".to_string()));
            }
            let shader = crate::render::glsl::compile_compute("compute.comp", &d)?;
            gpu.create_compute_pipeline(
                &ComputeDesc {
                    shader: &shader,
                    bindings: &kinds,
                    push_constant_bytes: std::mem::size_of::<ComputePush>() as u32,
                },
                res,
            )
        };
        let (clear, resolve) = (
            pipeline(Some("CLEAR"), &res)?,
            pipeline(Some("RESOLVE"), &res)?,
        );
        // The per-tet pass: one pipeline, a binding set per further chunk of
        // planes (the chunk's planes, the same target).
        let kernel = pipeline(None, &res)?;
        let chunk_sets = (1..chunks)
            .map(|c| gpu.bind_set(&kernel, &chunk_resources(&data, c, &res[data_count..])))
            .collect::<Result<Vec<_>>>()?;
        let large = if hybrid && scene.knobs.large_tets == LargeTets::Group {
            Some(pipeline(Some("LARGE_TETS"), &res)?)
        } else {
            None
        };
        drop(res);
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
            header: gpu.create_buffer(
                HEADER_READ,
                gpu::BufferUsage::Readback,
                gpu::MemoryLocation::GpuToCpu,
                None,
                "compute counters read-back",
            )?,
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
