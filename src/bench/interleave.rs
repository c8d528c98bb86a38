//! `--interleave`: every configuration of a scene and size built at once, their
//! frames taken in turn, so that drift on the machine falls on all of them alike.

use super::ceiling::{
    ceiling_frame, ceiling_renderer, ceiling_row, relative_to_ceiling, CEILING_ADDED,
};
use super::frames::{frame, take_frames, Drawn, FrameTimes, Step};
use super::path::{configured, BenchPath};
use super::peer::peer_row;
use super::row::{failed_row, row, BenchRow, Covered};
use super::spec::BenchSpec;
use super::{peer, repeat};
use crate::error::Result;
use crate::gpu::MemoryKind;
use crate::render::{self, Session};
use crate::scene::Scene;

/// The rows of one scene at one size and memory kind — for each model its
/// paths, and the ceiling on the first path that has one — with their frames
/// taken in turn: every configuration is built first, then each warm-up and
/// each timed frame runs once per configuration before the next, at the same
/// camera. So the medians cover the same seconds, and a ratio between rows
/// (of the ceiling, or sorted volume against emission) does not follow the
/// machine's load from one configuration to the next (the default order
/// times each configuration's frames in one block). One list of rows per
/// model, in the default order's order.
pub(crate) fn interleaved_groups(
    session: &Session,
    spec: &BenchSpec,
    models: &[(Scene, render::Prepared)],
    size: (usize, usize),
    memory: MemoryKind,
) -> Result<Vec<Vec<BenchRow>>> {
    let Some(bounds) = models.first().map(|m| m.1.mesh.bounds()) else {
        return Ok(Vec::new());
    };
    let (mut built, mut order) = build_all(session, spec, models, size, memory)?;
    let ceiling_of = ceilings(
        session,
        spec,
        models,
        (size, memory),
        &mut built,
        &mut order,
    )?;
    // The peer beside them, once per scene and size: the first model's scene.
    // Where it fails to start or in a frame, its row says why; the paths go on.
    let peer_scene = (spec.peer_vtk && memory == spec.memories[0]).then(|| {
        let mut scene = models[0].0.clone();
        (scene.width, scene.height) = size;
        scene
    });
    let mut peer = peer_scene
        .as_ref()
        .map(|scene| peer::Peer::start(scene, &models[0].1));
    let slots: Vec<Slot> = (0..built.len())
        .filter(|&i| !built[i].ceiling_only)
        .map(Slot::Row)
        .chain(ceiling_of.iter().flatten().map(|&i| Slot::Ceiling(i)))
        .chain(matches!(peer, Some(Ok(_))).then_some(Slot::Peer))
        .collect();
    // The ceilings and the peer draw and wait in their submit step.
    let mut drawn: Vec<Drawn> = (0..slots.len()).map(|_| Drawn::default()).collect();
    let synchronous: Vec<bool> = slots.iter().map(|s| !matches!(s, Slot::Row(_))).collect();
    let frames = take_frames(
        session,
        &synchronous,
        &mut |slot, step| match slots[slot] {
            Slot::Row(i) => {
                let step = match step {
                    Step::Submit(c, next) => Step::Submit(c, next.filter(|_| spec.sort_ahead)),
                    s => s,
                };
                frame(session, built[i].r.as_mut(), step)
            }
            Slot::Ceiling(owner) => drawn[slot].step(step, |cam| {
                ceiling_frame(session, built[owner].r.as_mut(), cam)
            }),
            // After a failed frame the peer draws no more; its times are not used.
            Slot::Peer => drawn[slot].step(step, |cam| {
                let draw = match &mut peer {
                    Some(Ok(p)) => p.frame(cam).unwrap_or_else(|e| {
                        peer = Some(Err(e));
                        f64::NAN
                    }),
                    _ => f64::NAN,
                };
                Ok(FrameTimes {
                    draw,
                    host: true,
                    ..Default::default()
                })
            }),
        },
        bounds,
        spec.schedule(),
    )?;
    let peer_row = peer.zip(peer_scene.as_ref()).map(|(run, scene)| {
        let at = slots.iter().position(|s| *s == Slot::Peer);
        let ms = at.map(|k| frames[k].draw.clone()).unwrap_or_default();
        peer_row(scene, &models[0].1, run.and_then(|p| p.finish(ms)), true)
    });
    session.check_validation()?;
    let mut groups = groups_of(order, &built, &slots, &frames, memory);
    // The peer's row beside the first model's, for its ratio to that ceiling (as blocked).
    if let (Some(r), Some(first)) = (peer_row, groups.first_mut()) {
        first.push(r);
    }
    Ok(groups)
}

/// Per model: its rows in order, each a built configuration's index or a failed row.
type RowOrder = Vec<Vec<std::result::Result<usize, BenchRow>>>;

/// A configuration built for the interleaved frames.
struct Built<'g> {
    model: usize,
    path: BenchPath,
    scene: Scene,
    r: Box<dyn render::RenderPath + 'g>,
    /// Built to draw the ceiling only (CEILING_PATH): no row, no frames of its own.
    ceiling_only: bool,
}

/// A slot of the interleaved frames: each configuration with a row, each
/// model's ceiling, the peer.
#[derive(Clone, Copy, PartialEq)]
enum Slot {
    Row(usize),
    /// A model's ceiling, drawn by its owner's renderer.
    Ceiling(usize),
    Peer,
}

/// Every configuration of every model, built (a device limit is its row's
/// error), and per model its rows in order: a built configuration's index or
/// a failed row.
fn build_all<'g>(
    session: &'g Session,
    spec: &BenchSpec,
    models: &'g [(Scene, render::Prepared)],
    size: (usize, usize),
    memory: MemoryKind,
) -> Result<(Vec<Built<'g>>, RowOrder)> {
    let mut built: Vec<Built> = Vec::new();
    let mut order: RowOrder = Vec::new();
    for (m, (scene0, prep)) in models.iter().enumerate() {
        let mut rows = Vec::new();
        for &path in &spec.paths {
            let scene = configured(scene0, path, size, memory);
            match render::build(session, &scene, prep) {
                Ok(r) => {
                    rows.push(Ok(built.len()));
                    built.push(Built {
                        model: m,
                        path,
                        scene,
                        r,
                        ceiling_only: false,
                    });
                }
                Err(e) if e.is_device_limit() => rows.push(Err(failed_row(
                    &scene,
                    path.name(),
                    memory,
                    prep.mesh.tets.len(),
                    e.to_string(),
                ))),
                Err(e) => return Err(e),
            }
        }
        order.push(rows);
    }
    Ok((built, order))
}

/// Per model, the configuration whose renderer also draws the ceiling; where
/// none of the asked paths can, CEILING_PATH is built for it (its row last).
fn ceilings<'g>(
    session: &'g Session,
    spec: &BenchSpec,
    models: &'g [(Scene, render::Prepared)],
    (size, memory): ((usize, usize), MemoryKind),
    built: &mut Vec<Built<'g>>,
    order: &mut RowOrder,
) -> Result<Vec<Option<usize>>> {
    let mut ceiling_of: Vec<Option<usize>> = vec![None; models.len()];
    if spec.ceiling {
        for (i, b) in built.iter_mut().enumerate() {
            let m = b.model;
            if ceiling_of[m].is_none()
                && b.r
                    .draw_ceiling(&models[m].1.camera)
                    .is_some_and(|r| r.is_ok())
            {
                ceiling_of[m] = Some(i);
            }
        }
        for (m, (scene0, prep)) in models.iter().enumerate() {
            if ceiling_of[m].is_some() {
                continue;
            }
            if let Some((scene, r)) = ceiling_renderer(session, scene0, prep, size, memory)? {
                ceiling_of[m] = Some(built.len());
                order[m].push(Ok(built.len()));
                built.push(Built {
                    model: m,
                    path: super::ceiling::ceiling_path(),
                    scene,
                    r,
                    ceiling_only: true,
                });
            }
        }
    }
    Ok(ceiling_of)
}

/// Each model's rows from the interleaved frames: its configurations' and
/// ceiling's in order, failed rows in their place.
fn groups_of(
    order: RowOrder,
    built: &[Built],
    slots: &[Slot],
    frames: &[super::frames::Frames],
    memory: MemoryKind,
) -> Vec<Vec<BenchRow>> {
    let slot_of = |s: Slot| slots.iter().position(|x| *x == s);
    order
        .into_iter()
        .map(|rows| {
            let mut out = Vec::with_capacity(rows.len() + 1);
            for r in rows {
                match r {
                    Err(failed) => out.push(failed),
                    Ok(i) => {
                        let b = &built[i];
                        if let Some(own) = slot_of(Slot::Row(i)) {
                            out.push(row(
                                &b.scene,
                                b.path.name(),
                                memory,
                                &b.r.stats(),
                                &frames[own],
                            ));
                        }
                        if let Some(c) = slot_of(Slot::Ceiling(i)) {
                            let mut c = ceiling_row(&b.scene, memory, b.r.as_ref(), &frames[c]);
                            if b.ceiling_only {
                                c.note = Some(CEILING_ADDED.into());
                            }
                            out.push(c);
                        }
                    }
                }
            }
            out
        })
        .collect()
}

/// `spec`'s rows for scene `base` with `interleaved_groups`: every model's
/// data prepared first, then a size and memory kind at a time.
pub(crate) fn run_interleaved(
    session: &Session,
    spec: &BenchSpec,
    base: &Scene,
    rows: &mut Vec<BenchRow>,
    (done, total): (&mut usize, usize),
    progress: &mut impl FnMut(usize, usize, &str),
    partial: &mut impl FnMut(&[BenchRow]),
) -> Result<()> {
    let models: Vec<(Scene, render::Prepared)> = spec
        .models
        .iter()
        .map(|&model| {
            let mut scene0 = base.clone();
            scene0.model = model;
            let prep = render::prepare(&scene0)?;
            Ok((scene0, prep))
        })
        .collect::<Result<_>>()?;
    let name = base.source.describe();
    let mut covered_at = Covered::default();
    for &size in &spec.sizes {
        for &memory in &spec.memories {
            let covered = covered_at.at(spec, &models[0].1, size);
            let mut reps = Vec::with_capacity(spec.repeat);
            for rep in 0..spec.repeat {
                let of = if spec.repeat > 1 {
                    format!(", repetition {}/{}", rep + 1, spec.repeat)
                } else {
                    String::new()
                };
                progress(
                    *done,
                    total,
                    &format!("{name} {}×{} (interleaved{of})", size.0, size.1),
                );
                let groups = interleaved_groups(session, spec, &models, size, memory)?;
                let mut rep_rows = Vec::new();
                for mut group in groups {
                    relative_to_ceiling(&mut group, spec.ceiling);
                    for r in &mut group {
                        r.covered_px_per_tet = covered;
                    }
                    rep_rows.extend(group);
                }
                repeat::relate(&mut rep_rows);
                reps.push(rep_rows);
            }
            let merged = repeat::merge(reps);
            *done += merged.iter().filter(|r| r.path != repeat::PEER).count();
            rows.extend(merged);
            partial(rows);
        }
    }
    Ok(())
}
