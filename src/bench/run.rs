//! Running a benchmark: each scene, size and configuration measured (in blocks or
//! interleaved), the ceiling and the peer beside them, rows reported as they come.

use super::ceiling::{
    ceiling_frame, ceiling_renderer, ceiling_row, relative_to_ceiling, CEILING_ADDED,
};
use super::frames::{frame, measure, Drawn, Step};
use super::interleave::run_interleaved;
use super::path::configured;
use super::peer::peer_row;
use super::row::{failed_row, row, BenchReport, BenchRow, Covered, BREAKDOWN_METHOD};
use super::spec::BenchSpec;
use super::{peer, repeat};
use crate::error::Result;
use crate::render::{self, Session};
use crate::scene::Scene;

/// Runs the benchmark on one device, opened once for every configuration;
/// `progress(done, total, label)` is called per configuration.
pub fn run(spec: &BenchSpec, progress: impl FnMut(usize, usize, &str)) -> Result<BenchReport> {
    run_reporting(spec, progress, |_| {})
}

/// [`run`], and `partial(report)` with the rows measured so far after each
/// group of configurations (a scene's paths and ceiling at one size and
/// memory kind): what a long run has to show if it is stopped.
pub fn run_reporting(
    spec: &BenchSpec,
    mut progress: impl FnMut(usize, usize, &str),
    mut partial: impl FnMut(&BenchReport),
) -> Result<BenchReport> {
    spec.check()?;
    // Repetitions are interleaved: each ratio is taken within one.
    let interleave = spec.interleave || spec.repeat > 1;
    let spec = &spec.with_hull_ceiling();
    let session = Session::new(spec.device.clone());
    let total = spec.scenes.len()
        * spec.models.len()
        * spec.sizes.len()
        * spec.memories.len()
        * (spec.paths.len() + spec.ceiling as usize);
    let mut done = 0;
    let mut rows = Vec::new();
    let mut partial_rows = |rows: &[BenchRow]| partial(&report(&session, spec, rows.to_vec()));
    for base in &spec.scenes {
        if interleave {
            run_interleaved(
                &session,
                spec,
                base,
                &mut rows,
                (&mut done, total),
                &mut progress,
                &mut partial_rows,
            )?;
            continue;
        }
        let mut covered_at = Covered::default();
        for &model in &spec.models {
            // One load per scene and model.
            let mut scene0 = base.clone();
            scene0.model = model;
            let prep = render::prepare(&scene0)?;
            let name = scene0.source.describe();
            for &size in &spec.sizes {
                for &memory in &spec.memories {
                    let mut have_ceiling = false;
                    let first = rows.len();
                    for &path in &spec.paths {
                        let scene = configured(&scene0, path, size, memory);
                        let (w, h) = size;
                        let label = format!("{name} {} {} {w}×{h}", path.name(), model.name());
                        progress(done, total, &label);
                        let mut r = match measured_path(&session, spec, &scene, &prep, path) {
                            Ok((r, x)) => {
                                rows.push(x);
                                r
                            }
                            // A device that cannot hold this configuration: say so in its row, go on.
                            Err(e) if e.is_device_limit() => {
                                let tets = prep.mesh.tets.len();
                                rows.push(failed_row(
                                    &scene,
                                    path.name(),
                                    memory,
                                    tets,
                                    e.to_string(),
                                ));
                                done += 1;
                                continue;
                            }
                            Err(e) => return Err(e),
                        };
                        done += 1;
                        if !spec.ceiling || have_ceiling {
                            continue;
                        }
                        progress(
                            done,
                            total,
                            &format!("{name} ceiling {}×{}", size.0, size.1),
                        );
                        // A path without a ceiling pass: the next may have one.
                        if let Some(c) = path_ceiling(&session, spec, &scene, &prep, r.as_mut())? {
                            rows.push(c);
                            have_ceiling = true;
                            done += 1;
                        }
                    }
                    // None of the paths draws the ceiling: CEILING_PATH, built for it alone.
                    if spec.ceiling && !have_ceiling {
                        progress(
                            done,
                            total,
                            &format!("{name} ceiling {}×{}", size.0, size.1),
                        );
                        rows.extend(added_ceiling(&session, spec, &scene0, &prep, size, memory)?);
                        done += 1;
                    }
                    // The peer once per scene and size (its own volume model,
                    // whatever --models asks), on the first memory kind.
                    if spec.peer_vtk && model == spec.models[0] && memory == spec.memories[0] {
                        progress(
                            done,
                            total,
                            &format!("{name} peer vtk {}×{}", size.0, size.1),
                        );
                        rows.push(peer_block_row(spec, &scene0, &prep, size));
                    }
                    relative_to_ceiling(&mut rows[first..], spec.ceiling);
                    let covered = covered_at.at(spec, &prep, size);
                    rows[first..]
                        .iter_mut()
                        .for_each(|r| r.covered_px_per_tet = covered);
                    partial_rows(&rows);
                }
            }
        }
    }
    if !interleave {
        repeat::relate(&mut rows);
    }
    Ok(report(&session, spec, rows))
}

/// The report of `rows`, with the device the session opened.
pub(crate) fn report(session: &Session, spec: &BenchSpec, rows: Vec<BenchRow>) -> BenchReport {
    let info = session.opened().map(|g| g.info.clone());
    BenchReport {
        device: info.as_ref().map(|i| i.name.clone()).unwrap_or_default(),
        driver: info.map(|i| i.driver).unwrap_or_default(),
        host: crate::host::Host::this().clone(),
        breakdown: spec.breakdown.then(|| BREAKDOWN_METHOD.to_string()),
        lp_num_threads: std::env::var("LP_NUM_THREADS").ok(),
        cpus: std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1),
        host_only_memory: session
            .opened()
            .is_some_and(|g| g.caps.host_only_memory_types != 0),
        rows,
    }
}

/// One configuration's row in a block of its own frames, and its renderer
/// (which may draw the ceiling next).
fn measured_path<'a>(
    session: &'a Session,
    spec: &BenchSpec,
    scene: &Scene,
    prep: &'a render::Prepared,
    path: super::path::BenchPath,
) -> Result<(Box<dyn render::RenderPath + 'a>, BenchRow)> {
    let mut r = render::build(session, scene, prep)?;
    let frames = measure(
        session,
        &mut |step| {
            let step = match step {
                Step::Submit(c, next) => Step::Submit(c, next.filter(|_| spec.sort_ahead)),
                s => s,
            };
            frame(session, r.as_mut(), step)
        },
        false,
        prep.mesh.bounds(),
        spec.schedule(),
    )?;
    session.check_validation()?;
    let x = row(scene, path.name(), scene.knobs.memory, &r.stats(), &frames);
    Ok((r, x))
}

/// The ceiling drawn by `CEILING_PATH`, built for it alone, where none of the
/// paths drew it; nothing where the device cannot hold it.
fn added_ceiling(
    session: &Session,
    spec: &BenchSpec,
    scene0: &Scene,
    prep: &render::Prepared,
    size: (usize, usize),
    memory: crate::gpu::MemoryKind,
) -> Result<Option<BenchRow>> {
    let Some((scene, mut r)) = ceiling_renderer(session, scene0, prep, size, memory)? else {
        return Ok(None);
    };
    let mut drawn = Drawn::default();
    let mut ceiling = |step: Step| drawn.step(step, |c| ceiling_frame(session, r.as_mut(), c));
    match measure(
        session,
        &mut ceiling,
        true,
        prep.mesh.bounds(),
        spec.schedule(),
    )
    .and_then(|f| session.check_validation().map(|()| f))
    {
        Ok(frames) => {
            let mut c = ceiling_row(&scene, memory, r.as_ref(), &frames);
            c.note = Some(CEILING_ADDED.into());
            Ok(Some(c))
        }
        Err(e) if e.is_device_limit() => Ok(None),
        Err(e) => Err(e),
    }
}

/// The peer's row at a size, its frames in a block of their own (its own
/// volume model, whatever --models asks).
fn peer_block_row(
    spec: &BenchSpec,
    scene0: &Scene,
    prep: &render::Prepared,
    size: (usize, usize),
) -> BenchRow {
    let mut scene = scene0.clone();
    (scene.width, scene.height) = size;
    let run = peer::run_vtk(&scene, prep, spec.warmup, spec.frames);
    peer_row(&scene, prep, run, false)
}

/// The ceiling drawn by a built path's renderer, where it has a ceiling pass.
fn path_ceiling(
    session: &Session,
    spec: &BenchSpec,
    scene: &Scene,
    prep: &render::Prepared,
    r: &mut dyn render::RenderPath,
) -> Result<Option<BenchRow>> {
    if ceiling_frame(session, r, &prep.camera).is_err() {
        return Ok(None);
    }
    let mut drawn = Drawn::default();
    let mut ceiling = |step: Step| drawn.step(step, |c| ceiling_frame(session, r, c));
    let frames = measure(
        session,
        &mut ceiling,
        true,
        prep.mesh.bounds(),
        spec.schedule(),
    )?;
    Ok(Some(ceiling_row(scene, scene.knobs.memory, r, &frames)))
}
