//! The device's rasterization ceiling (GUIDE §7 `of_ceiling`): its row, its
//! renderer and each row's fraction of it.

use super::frames::{FrameTimes, Frames};
use super::path::{configured, BenchPath, CEILING_HULL};
use super::repeat;
use super::row::{row, BenchRow};
use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::gpu::MemoryKind;
use crate::render::{self, Session};
use crate::scene::Scene;

/// The bench path whose renderer draws the ceiling of a group whose paths cannot
/// (only the legacy path draws it): built for the ceiling alone.
pub const CEILING_PATH: &str = "legacy-i16";

/// [`CEILING_PATH`] as a bench path.
pub fn ceiling_path() -> BenchPath {
    BenchPath::parse(CEILING_PATH).expect("the ceiling's path is a bench path")
}

/// The ceiling row's note when it was drawn by [`CEILING_PATH`], not one of `--paths`.
pub const CEILING_ADDED: &str = "drawn with legacy-i16's triangles (not among --paths)";

/// Why a group asked for the ceiling has none: [`CEILING_PATH`] could not be built.
pub const NO_CEILING: &str = "no ceiling: the legacy path that draws it could not run this scene";

/// Each row's tets/s as a fraction of the group's ceiling row, where it has one;
/// where `asked` and it has none, each measured row says why.
pub(crate) fn relative_to_ceiling(rows: &mut [BenchRow], asked: bool) {
    // The hull paths against their own triangles too.
    if let Some(rate) = rows
        .iter()
        .find(|r| r.path == CEILING_HULL)
        .map(|r| r.tets_per_s)
    {
        for r in rows.iter_mut().filter(|r| r.hulls) {
            r.of_ceiling_hull = Some(r.tets_per_s / rate);
        }
    }
    match rows
        .iter()
        .find(|r| r.path == "ceiling")
        .map(|r| r.tets_per_s)
    {
        Some(rate) => {
            for r in rows {
                r.of_ceiling = Some(r.tets_per_s / rate);
            }
        }
        None if asked => {
            for r in rows
                .iter_mut()
                .filter(|r| r.error.is_none() && r.path != repeat::PEER)
            {
                r.note = Some(match r.note.take() {
                    Some(n) => format!("{n}; {NO_CEILING}"),
                    None => NO_CEILING.to_string(),
                });
            }
        }
        None => {}
    }
}

/// The ceiling's row, measured on a path's renderer (`stats`: that path's).
pub(crate) fn ceiling_row(
    scene: &Scene,
    memory: MemoryKind,
    r: &dyn render::RenderPath,
    frames: &Frames,
) -> BenchRow {
    let mut stats = r.stats();
    let bytes_per_tet = r.ceiling_bytes_per_tet().unwrap_or(f64::NAN);
    // The ceiling reads the positions only, in the path's own record format.
    stats.bytes_per_tet = bytes_per_tet;
    stats.buffer_bytes = (stats.tets as f64 * bytes_per_tet) as u64;
    stats.preprocess.clear();
    let mut c = row(scene, "ceiling", memory, &stats, frames);
    // Drawn by a probe's renderer too: its own shaders, no probe.
    c.probe = false;
    c.model = "pass-through".into();
    c.preprocess_ms = 0.0;
    c.of_ceiling = Some(1.0);
    c
}

/// `scene0` configured for CEILING_PATH and its renderer, built to draw the
/// ceiling of a group whose paths cannot (one frame drawn to check it); `None`
/// where the device cannot hold it.
pub(crate) fn ceiling_renderer<'g>(
    session: &'g Session,
    scene0: &Scene,
    prep: &'g render::Prepared,
    size: (usize, usize),
    memory: MemoryKind,
) -> Result<Option<(Scene, Box<dyn render::RenderPath + 'g>)>> {
    let mut scene = configured(scene0, ceiling_path(), size, memory);
    // Its fragment is a constant: how the asked paths integrate a segment
    // (a knob the legacy path refuses) does not touch it.
    scene.knobs.integration = None;
    let built = render::build(session, &scene, prep).and_then(|mut r| {
        ceiling_frame(session, r.as_mut(), &prep.camera)?;
        Ok(r)
    });
    match built {
        Ok(r) => Ok(Some((scene, r))),
        Err(e) if e.is_device_limit() => Ok(None),
        Err(e) => Err(e),
    }
}

/// A frame of the ceiling on a path's renderer (no other passes), or an error
/// where the path has no ceiling pass.
pub(crate) fn ceiling_frame(
    session: &Session,
    r: &mut dyn render::RenderPath,
    c: &Camera,
) -> Result<FrameTimes> {
    r.draw_ceiling(c)
        .unwrap_or_else(|| Err(Error::usage("this path has no ceiling")))
        .map(|draw| FrameTimes::counted(session, draw))
}
