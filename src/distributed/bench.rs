//! `bench` under `mpirun` (`--features mpi`): every configuration's frames
//! drawn by every rank on its own brick and composited onto rank 0, which
//! reports a row per configuration with the ranks' figures (GUIDE §7:
//! `ranks`, `rank_draw_ms`, `composite_ms`, `composite_bytes`).
//!
//! The mesh is split once per scene and model (`ranks::share`), each rank
//! prepares its brick once, and each path and size is built on it. A frame
//! turns the camera as one process's bench does; the ranks start it together
//! (a barrier), each draws (and sorts, for sorted volume) its brick and reads
//! it back, and MPI composites the images with the bricks' order for that
//! frame's eye. A frame is the slowest rank's draw and the composite, as
//! `render` counts it; its wall time, the slowest rank's, holds the read-back
//! and the barriers too.
//! Frames are taken one at a time: a frame's image is composited before the
//! next is drawn.

use super::composite;
use super::ranks::{across, composite_timed, share, Ranked, Strategy};
use super::wire::agree;
use crate::bench::frames::{frame, Frames, Step};
use crate::bench::path::configured;
use crate::bench::row::row;
use crate::bench::{frame_cameras, stats, BenchPath, BenchReport, BenchRow, BenchSpec};
use crate::error::Result;
use crate::gpu::MemoryKind;
use crate::render::{self, PathStats, Prepared, Session, Whole};
use crate::scene::Scene;
use mpi::collective::SystemOperation;
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use std::time::Instant;

/// Runs `spec` (as each rank made it) across every rank of the world; rank 0
/// has the report. `progress(done, total, label)` per configuration (rank 0
/// shows it). A failure is every rank's, `report`ed once by rank 0.
pub fn bench(
    spec: Result<BenchSpec>,
    progress: impl FnMut(usize, usize, &str),
    report: impl FnOnce(&crate::error::Error),
) -> Ranked<BenchReport> {
    across(spec, |world, spec| run(world, &spec, progress), report)
}

fn run(
    world: &SimpleCommunicator,
    spec: &BenchSpec,
    mut progress: impl FnMut(usize, usize, &str),
) -> Result<Option<BenchReport>> {
    agree(world, spec.check())?;
    let strategy = agree(world, Strategy::from_env())?;
    let session = Session::new(spec.device.clone());
    let total = spec.scenes.len()
        * spec.models.len()
        * spec.sizes.len()
        * spec.memories.len()
        * spec.paths.len();
    let (mut rows, mut done) = (Vec::new(), 0);
    for base in &spec.scenes {
        for &model in &spec.models {
            let mut scene0 = base.clone();
            scene0.model = model;
            let share = share(world, &scene0)?;
            let source = format!(
                "{} (brick {} of {})",
                scene0.source.describe(),
                world.rank(),
                world.size()
            );
            let (tree, whole, load_ms) = (share.tree, share.whole, share.load_ms);
            let prepared = share.brick.mesh(&source, &share.name).and_then(|m| {
                m.map(|m| render::prepare_part(&scene0, m, &whole, load_ms))
                    .transpose()
            });
            let prep = agree(world, prepared)?;
            for &size in &spec.sizes {
                for &memory in &spec.memories {
                    for &path in &spec.paths {
                        let scene = configured(&scene0, path, size, memory);
                        let label = format!(
                            "{} {} {} {}×{} on {} ranks",
                            scene0.source.describe(),
                            path.name(),
                            model.name(),
                            size.0,
                            size.1,
                            world.size()
                        );
                        progress(done, total, &label);
                        let config = Config {
                            scene: &scene,
                            path,
                            memory,
                            strategy,
                            whole: &whole,
                            tree: &tree,
                        };
                        let measured = measure(world, &session, spec, &config, prep.as_ref())
                            .map_err(|e| scene.attribute(e))?;
                        rows.extend(measured);
                        done += 1;
                    }
                }
            }
        }
    }
    Ok((world.rank() == 0).then(|| crate::bench::run::report(&session, spec, rows)))
}

/// One configuration as every rank runs it.
struct Config<'a> {
    scene: &'a Scene,
    path: BenchPath,
    memory: MemoryKind,
    strategy: Strategy,
    whole: &'a Whole,
    tree: &'a super::bricks::Node,
}

/// One rank's timed frames of a configuration (ms each): its own frame (the
/// draw and, for sorted volume, the sort), its read-back, and the composite
/// and the frame's wall time as this rank saw them.
#[derive(Default)]
struct RankFrames {
    frame: Vec<f64>,
    read: Vec<f64>,
    composite: Vec<f64>,
    wall: Vec<f64>,
}

/// Every rank draws the configuration's frames on its brick (`prep`; none for
/// an empty brick) and composites them; rank 0's row.
fn measure(
    world: &SimpleCommunicator,
    session: &Session,
    spec: &BenchSpec,
    c: &Config,
    prep: Option<&Prepared>,
) -> Result<Option<BenchRow>> {
    let built = prep.map(|p| render::build(session, c.scene, p)).transpose();
    let mut r = agree(world, built)?;
    let rule = composite::rule(c.scene.model);
    let pixels = c.scene.width * c.scene.height;
    let mut mine = RankFrames::default();
    for (timed, camera, _) in frame_cameras(c.whole.bounds, spec.warmup, spec.frames) {
        let order = c.tree.ranks_front_to_back(&camera);
        world.barrier();
        let t0 = Instant::now();
        let drawn = r
            .as_mut()
            .map(|r| -> Result<_> {
                frame(session, r.as_mut(), Step::Submit(&camera, None))?;
                let times = frame(session, r.as_mut(), Step::Finish)?.ok_or_else(|| {
                    crate::error::Error::Device("a frame submitted had no result".into())
                })?;
                let (image, read_ms) = r.read()?;
                Ok((times.total(), read_ms, image))
            })
            .transpose();
        let drawn = agree(world, drawn)?;
        let (frame_ms, read_ms) = drawn.as_ref().map_or((0.0, 0.0), |d| (d.0, d.1));
        let image = drawn.as_ref().map(|d| &d.2);
        let (_, composite_ms) = composite_timed(world, (rule, c.strategy), &order, (image, pixels));
        if timed {
            mine.composite.push(composite_ms);
            mine.wall.push(t0.elapsed().as_secs_f64() * 1e3);
            mine.frame.push(frame_ms);
            mine.read.push(read_ms);
        }
    }
    agree(world, session.check_validation())?;
    let stats = r.as_ref().map(|r| r.stats());
    let counts = stats
        .as_ref()
        .map_or([0; 3], |s| [s.tets as u64, s.buffer_bytes, s.device_bytes]);
    let root = world.process_at_rank(0);
    let k = world.size() as usize;
    if world.rank() != 0 {
        root.reduce_into(&counts[..], SystemOperation::sum());
        root.gather_into(&mine.frame[..]);
        root.gather_into(&mine.read[..]);
        root.gather_into(&mine.wall[..]);
        return Ok(None);
    }
    let mut sums = [0u64; 3];
    root.reduce_into_root(&counts[..], &mut sums[..], SystemOperation::sum());
    let n = mine.frame.len();
    let (mut frames, mut reads, mut walls) = (vec![0.0; k * n], vec![0.0; k * n], vec![0.0; k * n]);
    root.gather_into_root(&mine.frame[..], &mut frames[..]);
    root.gather_into_root(&mine.read[..], &mut reads[..]);
    root.gather_into_root(&mine.wall[..], &mut walls[..]);
    let all = Gathered {
        ranks: k,
        sums,
        frames,
        reads,
        walls,
    };
    Ok(Some(all.row(c, stats, &mine)))
}

/// What rank 0 gathered of a configuration: the ranks' tets, buffer and
/// device bytes summed, and every rank's frames, read-backs and wall times
/// (rank-major).
struct Gathered {
    ranks: usize,
    sums: [u64; 3],
    frames: Vec<f64>,
    reads: Vec<f64>,
    walls: Vec<f64>,
}

impl Gathered {
    /// Rank 0's row: its own path's figures (`own`; an empty brick's none)
    /// made the whole run's.
    fn row(&self, c: &Config, own: Option<PathStats>, root: &RankFrames) -> BenchRow {
        let (k, n) = (self.ranks, root.frame.len());
        let at = |v: &[f64], rank: usize, i: usize| v[rank * n + i];
        let slowest = |v: &[f64], i: usize| (0..k).map(|r| at(v, r, i)).fold(0.0, f64::max);
        let slowest_frame: Vec<f64> = (0..n).map(|i| slowest(&self.frames, i)).collect();
        let mut stats = own.unwrap_or_else(|| crate::bench::row::no_path_stats(0));
        let [tets, buffer_bytes, device_bytes] = self.sums;
        stats.tets = tets as usize;
        stats.buffer_bytes = buffer_bytes;
        stats.device_bytes = device_bytes;
        stats.bytes_per_tet = buffer_bytes as f64 / tets.max(1) as f64;
        // A frame's wall time is its slowest rank's, each rank's from its own
        // barrier release: the ranks leave a barrier at different instants, so
        // rank 0's alone can be shorter than a rank's frame that began earlier.
        let measured = Frames {
            draw: slowest_frame.clone(),
            wall: (0..n).map(|i| slowest(&self.walls, i)).collect(),
            ..Default::default()
        };
        let mut x = row(c.scene, c.path.name(), c.memory, &stats, &measured);
        // The frame as `render` counts it: the slowest rank's, then the composite.
        let frame: Vec<f64> = (0..n)
            .map(|i| slowest_frame[i] + root.composite[i])
            .collect();
        let frame_s = stats::median(&frame) / 1e3;
        x.tets_per_s = tets as f64 / frame_s;
        x.mb_per_s = buffer_bytes as f64 / 1e6 / frame_s;
        let rank_ms = |v: &[f64], r: usize| stats::median(&v[r * n..(r + 1) * n]);
        let reads: Vec<f64> = (0..n).map(|i| slowest(&self.reads, i)).collect();
        let composite_ms = stats::median(&root.composite);
        x.ranked = Some(crate::render::RankFigures {
            ranks: k,
            rank_draw_ms: (0..k).map(|r| rank_ms(&self.frames, r)).collect(),
            composite_ms,
            composite_bytes: c.strategy.bytes(k, c.scene.width * c.scene.height),
        });
        x.note = Some(format!(
            "{k} ranks, {}: a frame is the slowest rank's (its draw, and its sort where it sorts) and the composite ({:.1} ms); the read-back to composite ({:.1} ms at the slowest rank) is in the wall time; one frame at a time; no ceiling under mpirun",
            c.strategy.name(),
            composite_ms,
            stats::median(&reads),
        ));
        x
    }
}
