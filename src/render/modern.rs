//! The modern path (§8 future work): front faces rasterized from shared mesh
//! vertices (vertex pulling, a strip of 4 triangles per tet), the exit point per
//! fragment from the tet's planes in the same device-local buffer, perspective
//! as well as orthographic, the camera inside the mesh, clip planes, and table
//! or closed-form integration.

use super::common::{check_model, clear_for, color_target, pass_desc, read_values};
use super::hull_prepass::{corner_defines, Prepass};
use super::near_pass::{runs, CellPass, NearSplit};
use super::ordering::FrameOrder;
use super::tet_data::{Push, TetData};
use super::{glsl, PathEntry, PathStats, Prepared, RenderPath, Retune, Session};
use crate::camera::{Camera, View};
use crate::error::{Error, Limit, Result};
use crate::gpu::{self, Binding, Cull, Draw, DrawCall, Gpu, PipelineDesc, Target};
use crate::image::Image;
use crate::knobs::Segment;
use crate::layout::modern::{HULL_INDICES_PER_TET, STRIP_BATCH, STRIP_VERTICES_PER_TET};
use crate::optics::Model;
use crate::scene::Scene;
use std::collections::HashMap;
use std::time::Instant;

pub static PATH: PathEntry = PathEntry {
    kind: &crate::paths::MODERN,
    build,
    advise,
};

fn advise(l: &Limit) -> Option<String> {
    match l.limit {
        "maxStorageBufferRange" => Some(format!(
            "one storage binding holds {} cells' planes ({} of sorted volume's cell records; sorted volume and compute-path isosurfaces need every cell's at once) and {} cells' vertex indices; use --path legacy --vertex-format i16",
            l.available / 64,
            l.available / 128,
            l.available / 16
        )),
        _ => super::common::advise(l),
    }
}

fn build<'a>(
    session: &'a Session,
    scene: &Scene,
    prep: &'a Prepared,
) -> Result<Box<dyn RenderPath + 'a>> {
    Ok(Box::new(ModernRenderer::new(session.gpu()?, scene, prep)?))
}

/// A pass's bindings over planes chunk `chunk`: the data's (0–5), then the
/// cells' order (a buffer range of cell ids) where given, then the hull
/// pre-pass's corners where the pass writes them (the pre-pass).
fn bindings<'a>(
    data: &'a TetData,
    chunk: u32,
    order: Option<(&'a gpu::Buffer, (u64, u64))>,
    corners: bool,
) -> super::common::Bindings<'a> {
    let mut b = data.chunk_bindings(chunk);
    if let Some((buffer, (offset, range))) = order {
        b.push(Binding::Storage {
            buffer,
            offset,
            range,
        });
    }
    if let Some(p) = corners.then(|| data.corners.chunk_place(chunk)).flatten() {
        b.push(data.storage(p));
    }
    b
}

/// Whether a pass draws each cell's footprint hull (two triangles, the hull
/// pattern) instead of its faces: the orthographic main pass, but for
/// isosurfaces. Fewer triangles, the same pixels each covered once
/// (docs/results.md measures it). The hull's triangles round the interpolated
/// terms differently from the faces': perspective close-ups measured above the
/// closed-form bound, and isosurfaces on shared faces flipped a tie
/// (docs/modern.md), so those keep the faces.
fn draws_hull(model: Model, perspective: bool, near_pass: bool) -> bool {
    !perspective && !near_pass && !model.spec().isosurfaces
}

/// Whether a pass streams the corners the hull pre-pass computed: the hull pass
/// drawn through the index pattern (the modern main pass, not the compute
/// path's listed cells), where the data has their room.
fn streams_corners(data: &TetData, perspective: bool, near_pass: bool, indexed: bool) -> bool {
    indexed && draws_hull(data.model, perspective, near_pass) && data.corners.vec4s().is_some()
}

pub struct ModernRenderer<'g> {
    /// The tet data the passes read (shared with the compute path).
    pub data: TetData<'g>,
    /// The raster passes over it.
    pub pass: RasterPass<'g>,
    /// The frames' order, staged per frame in flight.
    staging: gpu::FrameStaging,
    in_flight: super::in_flight::InFlight,
}

/// The modern path's raster passes over a scene's [`TetData`]: the target, the
/// pipelines by projection, pass and planes chunk, the split of the cells
/// between the main and the near pass, and the compute path's listed pass.
pub struct RasterPass<'g> {
    gpu: &'g Gpu,
    target: Target,
    /// Pipelines by (perspective, near pass), built with the first chunk's planes.
    pipelines: HashMap<(bool, bool), gpu::Pipeline>,
    /// The other chunks' binding sets, by (perspective, near pass, chunk): one
    /// pipeline draws every chunk, each with its own planes range.
    chunk_sets: HashMap<(bool, bool, u32), gpu::BindingSet>,
    /// For choosing the cells the near pass draws.
    near_split: NearSplit<'g>,
    /// Cells drawn by the near-plane pass in the last frame.
    pub near_cells: usize,
    /// CPU time of the last frame's split of the cells between the passes
    /// (ms), where the mesh reaches the near plane or far outside the image.
    near_split_ms: Option<f64>,
    /// The compute path's pass over a list of cells (projection, pipeline).
    listed: Option<(bool, gpu::Pipeline)>,
    /// The hull pre-pass (glsl/modern_hull.comp), made on the first frame
    /// that draws hulls from computed corners.
    prepass: Option<Prepass>,
    /// Where the main pass gets Eq. 3's terms, and why the projection chose
    /// it, where `--segment` was not given.
    segment: (Segment, Option<&'static str>),
}

/// A frame's order staged: the staging buffer's index and the bytes.
type Staged = (usize, usize);
/// Runs of slots `(first, count)`.
type Runs = Vec<(u32, u32)>;

impl<'g> ModernRenderer<'g> {
    pub fn new(gpu: &'g Gpu, scene: &Scene, prep: &'g Prepared) -> Result<ModernRenderer<'g>> {
        check_model("modern", scene.model)?;
        let data = TetData::new(gpu, scene, prep, (true, false, false))?;
        let pass = RasterPass::new(gpu, scene, prep, &data)?;
        Ok(ModernRenderer {
            data,
            pass,
            staging: gpu::FrameStaging::default(),
            in_flight: Default::default(),
        })
    }

    /// What a report should say about this configuration and the last frame.
    fn notes(&self) -> Vec<String> {
        let (d, p) = (&self.data, &self.pass);
        let mut v = vec![format!(
            "modern: segment terms {}{}, integration {}, {} clip planes, framebuffer {}",
            p.segment.0.name(),
            p.segment.1.map(|w| format!(" ({w})")).unwrap_or_default(),
            d.integration.name(),
            d.knobs.clip.len(),
            d.knobs.framebuffer.name()
        )];
        v.extend(d.notes());
        v.extend(d.corners.note());
        if p.near_cells > 0 {
            v.push(format!(
                "{} cells cut by the near plane or projecting far outside the image drawn by the near pass (back faces, gathered planes, from the ray origin)",
                p.near_cells
            ));
        }
        v
    }

    /// Sorted volume: the frame's order written into the buffer, the cells cut
    /// by the near plane moved to the end in their order (nothing the main pass
    /// draws can lie in front of them along a ray they cover); cells the near
    /// pass draws for the interpolation guard keep their place. Returns the
    /// runs of slots the near pass draws.
    /// Sorts the cells for `camera` and stages the order (near-pass cells
    /// last) for the frame's submission to copy: the near pass's runs of
    /// slots, and the staging buffer's index and bytes where the CPU sorted.
    fn stage_order(
        &mut self,
        camera: &Camera,
        view: &crate::camera::View,
        near: f64,
    ) -> Result<(Runs, Option<Staged>)> {
        let passes = self.pass.cell_passes(&self.data, view, near);
        let d = &mut self.data;
        let Some((ord, _)) = &mut d.ordering else {
            return Ok((Vec::new(), None));
        };
        // The device sorts unless some cells are the near pass's (their split
        // off the order is made on the CPU).
        let allowed = match passes {
            Some(_) => Err("cells may be cut by the near plane or project far outside the image"),
            None => Ok(()),
        };
        if ord.run_on_device(d.gpu, view, d.origin, allowed)? {
            return Ok((Vec::new(), None));
        }
        let mut order = ord.order(camera, view);
        let t0 = Instant::now();
        let near_slots = match &passes {
            Some(p) => {
                let (main, cut): (Vec<u32>, Vec<u32>) = order
                    .into_iter()
                    .partition(|&c| p[c as usize] != CellPass::NearCut);
                order = main;
                order.extend(cut);
                runs(order.iter().map(|&c| p[c as usize] != CellPass::Main))
            }
            None => Vec::new(),
        };
        let bytes: &[u8] = bytemuck::cast_slice(&order);
        let len = bytes.len();
        let i = self
            .staging
            .stage(d.gpu, len, |m| m.copy_from_slice(bytes))?;
        if let Some((ord, _)) = &mut d.ordering {
            ord.wrote(t0, order);
        }
        Ok((near_slots, Some((i, len))))
    }
}

impl<'g> RasterPass<'g> {
    /// The passes of `data`'s scene: its target, and the segment's source
    /// (as given, or as the projection chooses it).
    pub fn new(
        gpu: &'g Gpu,
        scene: &Scene,
        prep: &'g Prepared,
        data: &TetData,
    ) -> Result<RasterPass<'g>> {
        let tets_cpu: Vec<[u32; 4]> = data
            .drawn
            .iter()
            .map(|&t| prep.mesh.tets[t as usize])
            .collect();
        Ok(RasterPass {
            gpu,
            target: color_target(gpu, scene)?,
            pipelines: HashMap::new(),
            chunk_sets: HashMap::new(),
            near_split: NearSplit {
                tets: tets_cpu,
                points: &prep.mesh.points,
                interpolated: data.segment.0 == Segment::Interpolated,
            },
            near_cells: 0,
            near_split_ms: None,
            listed: None,
            prepass: None,
            segment: data.segment,
        })
    }

    /// The pipeline for a projection and pass, compiled on first use.
    fn pipeline(
        &mut self,
        data: &TetData,
        perspective: bool,
        near_pass: bool,
        chunk: u32,
    ) -> Result<()> {
        // Bindings 0–4: points, tets, planes (storage), the constants (uniform),
        // the linear fields (storage); 5: the table; then the order.
        let order = data.order_binding();
        let key = (perspective, near_pass);
        if !self.pipelines.contains_key(&key) {
            let p = self.strip_pipeline(data, perspective, near_pass, true, 0, order)?;
            self.pipelines.insert(key, p);
        }
        if chunk > 0
            && !self
                .chunk_sets
                .contains_key(&(perspective, near_pass, chunk))
        {
            let b = bindings(data, chunk, order, false);
            let set = self.gpu.bind_set(&self.pipelines[&key], &b.resources)?;
            self.chunk_sets.insert((perspective, near_pass, chunk), set);
        }
        Ok(())
    }

    /// The pipelines of a frame's passes over every chunk (the near pass's where
    /// it draws) and, where the main pass streams its corners, the pre-pass;
    /// whether it does.
    fn make_passes(&mut self, data: &TetData, perspective: bool, near: bool) -> Result<bool> {
        for c in 0..data.chunking().1 {
            self.pipeline(data, perspective, false, c)?;
            if near {
                self.pipeline(data, perspective, true, c)?;
            }
        }
        let streams = streams_corners(data, perspective, false, true);
        if streams && self.prepass.is_none() {
            let order = data.order_binding();
            let defines = self.pass_defines(data, perspective, false, true, 0, order);
            let b = |c, corners| bindings(data, c, order, corners);
            self.prepass = Some(Prepass::new(self.gpu, data, defines, b)?);
        }
        Ok(streams)
    }

    /// The defines of a pass over the data: the projection, the segment terms
    /// (interpolated in the main pass where asked; the near pass always gathers
    /// them, its cells reaching behind the eye or outside the image, where the
    /// interpolated terms are not to be trusted), the hull, the index pattern, the
    /// order and its binding after planes chunk `chunk`'s, the table's binding.
    fn pass_defines(
        &self,
        data: &TetData,
        perspective: bool,
        near_pass: bool,
        indexed: bool,
        chunk: u32,
        order: Option<(&gpu::Buffer, (u64, u64))>,
    ) -> Vec<(String, String)> {
        let mut defines = data.defines.clone();
        let mut on = |name: &str, set: bool| {
            if set && !defines.iter().any(|d| d.0 == name) {
                defines.push((name.into(), "1".into()));
            }
        };
        on("PERSPECTIVE", perspective);
        on("SEGMENT_INTERPOLATED", !near_pass && self.interpolated());
        on("HULL", draws_hull(data.model, perspective, near_pass));
        on("STRIP_INDEXED", indexed);
        on("ORDERED", order.is_some());
        let order_at = data.chunk_bindings(chunk).kinds.len();
        defines.push(("ORDER_BINDING".into(), order_at.to_string()));
        defines.push(("TABLE_BINDING".into(), data.table_binding().to_string()));
        defines
    }

    /// A pipeline drawing tets as strips: main pass (back faces culled, or the
    /// footprint hulls, nothing culled: `draws_hull`) or the near-plane pass
    /// (front faces culled), over planes chunk `chunk`, with the
    /// cells read through `order` (a buffer range of cell ids) where given;
    /// `indexed`: the strips (or hulls) are drawn through the index pattern
    /// (vertex id `4·slot + corner`), else as 8 vertices a slot (6 for a hull).
    fn strip_pipeline(
        &self,
        data: &TetData,
        perspective: bool,
        near_pass: bool,
        indexed: bool,
        chunk: u32,
        order: Option<(&gpu::Buffer, (u64, u64))>,
    ) -> Result<gpu::Pipeline> {
        let mut defines = self.pass_defines(data, perspective, near_pass, indexed, chunk, order);
        // The pre-pass's corners, where the pass streams them: its vertex buffer.
        let corners = streams_corners(data, perspective, near_pass, indexed);
        if corners {
            defines.extend(corner_defines(data, None));
        }
        let hull = draws_hull(data.model, perspective, near_pass);
        let (vert, frag) = glsl::compile_pair("modern", &defines)?;
        let b = bindings(data, chunk, order, false);
        let vb = data.corners.vertex_binding();
        let desc = PipelineDesc {
            vertex_bindings: if corners {
                std::slice::from_ref(&vb)
            } else {
                &[]
            },
            cull: if near_pass {
                Cull::Front
            } else if hull {
                Cull::None
            } else {
                Cull::Back
            },
            strip: !hull,
            ..pass_desc(
                &vert,
                &frag,
                data.model,
                &b.kinds,
                std::mem::size_of::<Push>(),
            )
        };
        self.gpu.create_pipeline(&desc, &self.target, &b.resources)
    }

    /// Submits a draw of the cells listed in `ids` (a cell id per strip slot)
    /// with the count in the indirect arguments at `args` — both written on
    /// the device (the compute path's large cells). The pipeline (the main
    /// pass, reading the list after the data and the table) is made on first use.
    pub(super) fn submit_listed(
        &mut self,
        data: &TetData,
        camera: &Camera,
        list: &gpu::Buffer,
        ids: (u64, u64),
        args: u64,
    ) -> Result<gpu::Ticket> {
        let view = camera.view(self.target.width as usize, self.target.height as usize)?;
        let persp = !view.is_ortho();
        if self.listed.is_none() {
            let p = self.strip_pipeline(data, persp, false, false, 0, Some((list, ids)))?;
            self.listed = Some((persp, p));
        }
        let (push, _) = data.push_for(&view);
        let Some((was_persp, pipeline)) = &self.listed else {
            return Err(Error::Device("no listed pipeline".into()));
        };
        if *was_persp != persp {
            return Err(Error::usage(
                "the projection changed after the path was built; build it again",
            ));
        }
        let draw = Draw {
            pipeline,
            set: None,
            vertex_buffers: &[],
            call: DrawCall::Indirect {
                args: list,
                offset: args,
                draws: 1,
            },
            push: bytemuck::bytes_of(&push),
        };
        self.gpu
            .submit_draw(&[], &[], &self.target, clear_for(data.model), &[draw])
    }

    /// The target `draw_listed` draws into.
    pub(super) fn listed_target(&self) -> &Target {
        &self.target
    }

    /// The multipliers that turn `listed_target`'s texels into the model's
    /// values (its read-back's scales, which are linear for every model the
    /// compute path rasters).
    pub(super) fn listed_scale(&self, data: &TetData) -> [f32; 4] {
        data.scales.to_values(data.model, vec![[1.0; 4]], 1, 1).data[0]
    }

    /// Vertices a listed cell takes in `draw_listed`'s draw (its hull's 6 or
    /// its strip's 8), for the device to write the draw's vertex count.
    pub(super) fn listed_vertices(&self, data: &TetData, perspective: bool) -> u32 {
        if draws_hull(data.model, perspective, false) {
            HULL_INDICES_PER_TET as u32
        } else {
            STRIP_VERTICES_PER_TET as u32
        }
    }

    /// The frame's draws: the main pass's runs of slots and the near pass's
    /// (`near_ranges`), in slot order, each split at the planes chunks' bounds
    /// and into batches of the index pattern, with its chunk's push constants.
    fn frame_draws<'a>(
        &'a self,
        data: &'a TetData,
        persp: bool,
        near_ranges: &[(u32, u32)],
        pushes: &'a [Push],
        corner_vbs: &'a [(&'a gpu::Buffer, u64)],
    ) -> Result<Vec<Draw<'a>>> {
        let chunk = data.chunking().0;
        // A range of slots split at the chunks' bounds and into batches of the
        // index pattern: (chunk, first, count), one draw each.
        let split = |first: u32, count: u32| {
            let mut out = Vec::new();
            let (mut a, end) = (first, first + count);
            while a < end {
                let c = a / chunk;
                let b = end.min((c + 1) * chunk).min(a + STRIP_BATCH);
                out.push((c, a, b - a));
                a = b;
            }
            out
        };
        // The near pass's cells (cut by the near plane, or beyond the
        // interpolation guard) are drawn only by it (back faces, gathered
        // planes, the segment starting at the ray origin or at its true entry);
        // every other cell by the main pass: each cell is counted exactly once,
        // and the runs are drawn in slot order (the visibility order, sorted).
        // Through the index pattern, a batch of cells a draw.
        let (buffer, strips, hulls, model) =
            (data.main_buffer(), data.strips, data.hulls, data.model);
        let attributes = streams_corners(data, persp, false, true);
        let strip = |near: bool, first: u32, count: u32| {
            let base = if attributes && !near {
                (first / chunk) * chunk
            } else {
                0
            };
            let (offset, per_cell) = if draws_hull(model, persp, near) {
                (hulls, HULL_INDICES_PER_TET)
            } else {
                (strips, STRIP_VERTICES_PER_TET)
            };
            DrawCall::Indexed {
                indices: buffer,
                offset,
                short: true,
                count: count * per_cell as u32,
                first: 0,
                vertex_offset: (4 * (first - base)) as i32,
                instances: 1,
            }
        };
        let mut draws = Vec::with_capacity(2 * near_ranges.len() + 1);
        let mut next = 0u32;
        let mut add = |near: bool, first: u32, count: u32| -> Result<()> {
            for (c, a, n) in split(first, count) {
                let pipeline = self
                    .pipelines
                    .get(&(persp, near))
                    .ok_or_else(|| Error::Device("no modern pipeline for a pass".into()))?;
                let set = match c {
                    0 => None,
                    c => Some(self.chunk_sets.get(&(persp, near, c)).ok_or_else(|| {
                        Error::Device("no binding set for a chunk of planes".into())
                    })?),
                };
                draws.push(Draw {
                    pipeline,
                    set,
                    vertex_buffers: if attributes && !near {
                        std::slice::from_ref(&corner_vbs[c as usize])
                    } else {
                        &[]
                    },
                    call: strip(near, a, n),
                    push: bytemuck::bytes_of(&pushes[c as usize]),
                });
            }
            Ok(())
        };
        for &(first, count) in near_ranges
            .iter()
            .chain(std::iter::once(&(data.stats.tets as u32, 0)))
        {
            if first > next {
                add(false, next, first - next)?;
            }
            if count > 0 {
                add(true, first, count)?;
            }
            next = first + count;
        }
        Ok(draws)
    }

    /// Whether the main pass interpolates Eq. 3's terms.
    fn interpolated(&self) -> bool {
        self.segment.0 == Segment::Interpolated
    }

    /// The pass of every drawn cell at view depth `near` (`NearSplit`), its
    /// CPU time kept for the frame's report.
    fn cell_passes(&mut self, data: &TetData, view: &View, near: f64) -> Option<Vec<CellPass>> {
        let sphere = (data.sphere.centre, data.sphere.radius);
        let (passes, ms) = self.near_split.cell_passes(sphere, view, near);
        self.near_split_ms = ms;
        passes
    }
}

impl RenderPath for ModernRenderer<'_> {
    fn submit(&mut self, camera: &Camera) -> Result<()> {
        let (w, h) = (
            self.pass.target.width as usize,
            self.pass.target.height as usize,
        );
        let view = camera.view(w, h)?;
        let persp = !view.is_ortho();
        let (push, near) = self.data.push_for(&view);
        let (near_ranges, staged) = match self.data.ordering {
            Some(_) => self.stage_order(camera, &view, near)?,
            None => (
                self.pass
                    .cell_passes(&self.data, &view, near)
                    .map(|p| runs(p.iter().map(|&c| c != CellPass::Main)))
                    .unwrap_or_default(),
                None,
            ),
        };
        let (data, pass) = (&mut self.data, &mut self.pass);
        pass.near_cells = near_ranges.iter().map(|r| r.1 as usize).sum();
        let streams = pass.make_passes(data, persp, !near_ranges.is_empty())?;
        // Per chunk of planes, the push constants name its first cell.
        let (chunk, chunks) = data.chunking();
        let pushes: Vec<Push> = (0..chunks)
            .map(|c| {
                let mut p = push;
                p.cue[1] = f32::from_bits(c * chunk);
                p
            })
            .collect();
        // The hull pass's corners computed ahead, a dispatch a planes chunk.
        let prepass = pass.prepass.as_ref().filter(|_| streams);
        let dispatches = prepass.map_or(Vec::new(), |p| p.dispatches(data, &pushes));
        // The next frame's sort, where it is planned, while this one draws.
        let next = data
            .ordering
            .take_planned()
            .and_then(|c| c.view(w, h).ok().map(|v| (c, v)));
        let corner_vbs: Vec<(&gpu::Buffer, u64)> = (0..chunks)
            .filter_map(|c| data.corners.chunk_place(c))
            .map(|p| (&data.buffers[p.buffer], p.offset))
            .collect();
        let draws = pass.frame_draws(data, persp, &near_ranges, &pushes, &corner_vbs)?;
        let model = data.model;
        let uploads: Vec<gpu::Upload> = match (staged, &data.ordering) {
            (Some((i, len)), Some((_, (offset, _)))) => {
                vec![self.staging.upload(i, data.main_buffer(), *offset, len)]
            }
            _ => Vec::new(),
        };
        let submit = || {
            pass.gpu.submit_draw(
                &uploads,
                &dispatches,
                &pass.target,
                clear_for(model),
                &draws,
            )
        };
        let (ticket, ahead) = data.ordering.alongside(next, submit);
        let ticket = ticket?;
        drop(uploads);
        data.ordering.keep_ahead(ahead);
        if let Some((i, _)) = staged {
            self.staging.used_by(i, ticket);
        }
        let (mut passes, sorted) = data.ordering.submitted();
        passes.extend(
            pass.near_split_ms
                .map(|ms| super::Pass::new("near_split", ms, false)),
        );
        self.in_flight
            .push(ticket, staged.is_some(), passes, sorted);
        Ok(())
    }

    fn finish(&mut self) -> Result<Option<f64>> {
        self.in_flight.finish(self.pass.gpu)
    }

    fn display_source(&self) -> Option<super::DisplaySource<'_>> {
        Some(super::common::target_display(
            &self.pass.target,
            &self.data.scales,
            self.data.model,
        ))
    }

    fn read(&mut self) -> Result<(Image, f64)> {
        self.settle()?;
        read_values(
            self.pass.gpu,
            &mut self.pass.target,
            &self.data.scales,
            self.data.model,
        )
    }

    fn frame_passes(&self) -> Vec<super::Pass> {
        self.in_flight.passes()
    }

    fn plan_next(&mut self, next: Option<&Camera>) {
        self.data.ordering.plan(next);
    }

    fn retune(
        &mut self,
        scene: &Scene,
        prep: &Prepared,
        change: &Retune,
    ) -> Result<Option<String>> {
        // Nothing in flight reads what changes.
        self.settle()?;
        let what = match change {
            Retune::Sort(sort) => self.data.ordering.retune_sort(*sort)?,
            Retune::MinTexture(_) => "nothing (the modern path has no minimum texture)".into(),
            Retune::Isovalues => {
                // The isovalues are values in the constants block: rewritten in place.
                self.data.rewrite_constants(scene, prep)?;
                "the constants block (no pipeline, no table)".into()
            }
        };
        Ok(Some(what))
    }

    fn stats(&self) -> PathStats {
        self.data.path_stats(self.notes())
    }
}
