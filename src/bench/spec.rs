//! What a benchmark run measures (`BenchSpec`) and the frames each configuration takes.

use super::path::BenchPath;
use crate::error::{Error, Result};
use crate::gpu::MemoryKind;
use crate::optics::Model;
use crate::scene::Scene;

/// The most timed frames a configuration takes (`--frames`): ten thousand frames of
/// even a small scene are minutes; the timings are kept per frame.
pub const MAX_FRAMES: usize = 10_000;
/// The most untimed frames first (`--warmup`).
pub const MAX_WARMUP: usize = 1_000;
/// The most `--repeat` takes.
pub const MAX_REPEAT: usize = 1_000;

impl BenchSpec {
    /// A spec that runs: at least one timed frame and one repetition.
    pub fn check(&self) -> Result<()> {
        if self.frames == 0 {
            return Err(Error::usage("--frames must be at least 1"));
        }
        if self.repeat == 0 {
            return Err(Error::usage("--repeat must be at least 1"));
        }
        Ok(())
    }
}

impl BenchSpec {
    /// The spec as run: with the ceiling asked and a path that draws hulls,
    /// `ceiling-hull` follows the paths.
    pub(crate) fn with_hull_ceiling(&self) -> BenchSpec {
        let mut s = self.clone();
        if s.ceiling
            && s.paths.iter().any(|p| p.draws_hulls())
            && !s.paths.contains(&BenchPath::CeilingHull)
        {
            s.paths.push(BenchPath::CeilingHull);
        }
        s
    }
}

/// What to benchmark: every combination of scenes × paths × models × sizes × memories.
#[derive(Debug, Clone)]
pub struct BenchSpec {
    /// Resolved scenes (mesh or synthetic, scalar, TF, density …); the
    /// benchmark sets path, model, size and memory on copies.
    pub scenes: Vec<Scene>,
    pub paths: Vec<BenchPath>,
    pub models: Vec<Model>,
    pub sizes: Vec<(usize, usize)>,
    pub memories: Vec<MemoryKind>,
    pub frames: usize,
    pub warmup: usize,
    /// Also measure the rasterization ceiling (pass-through shader, legacy vertices).
    pub ceiling: bool,
    /// The device every configuration runs on (opened once).
    pub device: Option<String>,
    /// Also time VTK's projected-tetrahedra mapper on each scene and size
    /// (tools/peer_vtk.py), for the ratio in the same run.
    pub peer_vtk: bool,
    /// Take the frames of a scene's configurations at one size and memory kind
    /// (every model's paths and ceiling) in turn instead of one configuration
    /// after another, so that their medians cover the same seconds of a noisy
    /// machine (`interleaved_groups`).
    pub interleave: bool,
    /// Sort each frame's cells during the previous frame's draw (frames in
    /// flight: the turning camera is known ahead), as a renderer would; else
    /// in its own frame, after the previous draw.
    pub sort_ahead: bool,
    /// Interleaved repetitions of every group (`--repeat`, at least 1): each row the
    /// medians over them, each ratio with an interval (`repeat::merge`).
    pub repeat: usize,
    /// After each timed frame, the same frame again for its geometry alone
    /// (`Gpu::set_geometry_only`): `geometry_ms` and `fragment_ms` per row.
    pub breakdown: bool,
    /// Frames recorded and submitted before the oldest is waited for
    /// (`--frames-in-flight`; 1: one at a time).
    pub in_flight: usize,
}

/// The frames each configuration takes: untimed, timed, and whether each timed
/// frame is drawn again for its geometry.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Schedule {
    pub(crate) warmup: usize,
    pub(crate) frames: usize,
    pub(crate) breakdown: bool,
    pub(crate) in_flight: usize,
}

impl BenchSpec {
    pub(crate) fn schedule(&self) -> Schedule {
        Schedule {
            warmup: self.warmup,
            frames: self.frames,
            breakdown: self.breakdown,
            in_flight: self.in_flight,
        }
    }
}
