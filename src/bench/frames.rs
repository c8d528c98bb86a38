//! Timed frames: the cameras a run turns through, each frame's draw and passes,
//! and the timing of one or several configurations' frames.

use super::spec::Schedule;
use super::stats;
use crate::camera::Camera;
use crate::error::Result;
use crate::render::{self, Session};
use std::time::Instant;

/// The camera of frame `k` of `n`: the default framing turned about +y.
pub fn turning_camera(bounds: [f64; 6], k: usize, n: usize) -> Camera {
    Camera::framing(bounds, Some((360.0 * k as f64 / n.max(1) as f64, 20.0)))
}

/// The cameras of `warmup` untimed and then `frames` timed frames, each with
/// the camera of the frame after it (`None` for the last): the warm-up turns
/// once round, then the timed frames do.
pub fn frame_cameras(
    bounds: [f64; 6],
    warmup: usize,
    frames: usize,
) -> Vec<(bool, Camera, Option<Camera>)> {
    let cams: Vec<(bool, Camera)> = (0..warmup)
        .map(|k| (false, turning_camera(bounds, k, warmup.max(1))))
        .chain((0..frames).map(|k| (true, turning_camera(bounds, k, frames))))
        .collect();
    (0..cams.len())
        .map(|i| (cams[i].0, cams[i].1, cams.get(i + 1).map(|c| c.1)))
        .collect()
}

/// Runs `frames` timed draws (after `warmup`) with a turning camera, each
/// given the next frame's camera; returns per-frame GPU draw times and wall
/// times (ms).
pub fn time_frames(
    r: &mut impl FnMut(&Camera, Option<&Camera>) -> Result<f64>,
    bounds: [f64; 6],
    warmup: usize,
    frames: usize,
) -> Result<(Vec<f64>, Vec<f64>)> {
    let (mut gpu, mut wall) = (Vec::with_capacity(frames), Vec::with_capacity(frames));
    for (timed, cam, next) in frame_cameras(bounds, warmup, frames) {
        let t = Instant::now();
        let ms = r(&cam, next.as_ref())?;
        if timed {
            gpu.push(ms);
            wall.push(t.elapsed().as_secs_f64() * 1e3);
        }
    }
    Ok((gpu, wall))
}

/// The median of `v`, `None` where it is empty.
pub(crate) fn median_of(v: &[f64]) -> Option<f64> {
    (!v.is_empty()).then(|| stats::median(v))
}

/// A note where the GPU timestamps (and the CPU sort) account for much less of
/// a frame than its wall time, past the submission overhead: a pass was timed
/// short (lavapipe can date a compute submission's timestamps early after a
/// raster pass has run), and the row's rates overstate it.
pub(crate) fn timing_gap(frame_ms: f64, wall_ms: f64) -> Option<String> {
    (wall_ms > 5.0 && frame_ms < 0.8 * wall_ms).then(|| {
        format!(
            "the GPU timestamps cover {:.0}% of the frame's wall time ({wall_ms:.1} ms): compare this row by its wall time",
            100.0 * frame_ms / wall_ms
        )
    })
}

/// One configuration's timed frames: draw ms (GPU), wall ms, fragment counts,
/// the ms of the passes besides the draw counted in the frame, and of those
/// run ahead (each empty when there are none).
#[derive(Default)]
pub(crate) struct Frames {
    pub(crate) draw: Vec<f64>,
    pub(crate) wall: Vec<f64>,
    pub(crate) fragments: Vec<f64>,
    pub(crate) vertices: Vec<f64>,
    pub(crate) primitives: Vec<f64>,
    /// `--breakdown`: each timed frame's draw again, for its geometry alone.
    pub(crate) geometry: Vec<f64>,
    pub(crate) extra: Vec<f64>,
    pub(crate) ahead: Vec<f64>,
}

/// One frame's times: the draw's ms, the ms of its other passes (if any), and
/// of the passes run ahead, during the previous frame's draw (if any).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct FrameTimes {
    pub draw: f64,
    pub extra: Option<f64>,
    pub ahead: Option<f64>,
    /// Timed on the host by a program of its own (the peer): no device
    /// counters, no geometry pass.
    pub host: bool,
}

impl FrameTimes {
    /// The frame's time: the draw and the passes counted in it (ms).
    pub fn total(&self) -> f64 {
        self.draw + self.extra.unwrap_or(0.0)
    }
}

/// A frame's draw at a camera, given the next frame's camera where it is planned.
pub(crate) type FrameFn<'a> = dyn FnMut(&Camera, Option<&Camera>) -> Result<FrameTimes> + 'a;
/// The same for one of several configurations, by its slot.
pub(crate) type SlotFrameFn<'a> =
    dyn FnMut(usize, &Camera, Option<&Camera>) -> Result<FrameTimes> + 'a;

/// Times frames of `draw` and gathers each timed frame's fragment count.
pub(crate) fn measure(
    session: &Session,
    draw: &mut FrameFn,
    bounds: [f64; 6],
    sched: Schedule,
) -> Result<Frames> {
    let mut one = take_frames(session, 1, &mut |_, c, n| draw(c, n), bounds, sched)?;
    Ok(one.pop().unwrap_or_default())
}

/// The frames of `slots` configurations taken in turn: each warm-up frame and
/// then each timed frame runs `draw(slot, camera, next)` for every slot before
/// the next camera (one slot: `measure`). Per slot, the timed frames' draw and
/// wall ms, fragment counts and the ms of the other passes.
pub(crate) fn take_frames(
    session: &Session,
    slots: usize,
    draw: &mut SlotFrameFn,
    bounds: [f64; 6],
    sched: Schedule,
) -> Result<Vec<Frames>> {
    let breakdown = sched.breakdown;
    let mut out: Vec<Frames> = (0..slots).map(|_| Frames::default()).collect();
    for (timed, cam, next) in frame_cameras(bounds, sched.warmup, sched.frames) {
        for (slot, f) in out.iter_mut().enumerate() {
            let t = Instant::now();
            let times = draw(slot, &cam, next.as_ref())?;
            if !timed {
                continue;
            }
            f.wall.push(t.elapsed().as_secs_f64() * 1e3);
            f.draw.push(times.draw);
            if times.host {
                continue;
            }
            if let Some(n) = session.opened().and_then(|g| g.last_fragments()) {
                f.fragments.push(n as f64);
            }
            if let Some(g) = session.opened().and_then(|g| g.last_geometry()) {
                f.vertices.push(g.vertex_invocations as f64);
                f.primitives.push(g.primitives as f64);
            }
            f.extra.extend(times.extra);
            f.ahead.extend(times.ahead);
            if let (true, Some(gpu)) = (breakdown, session.opened()) {
                // The same frame for its geometry: the next frame's order is
                // planned again, as the frame above planned it.
                gpu.set_geometry_only(true);
                let geometry = draw(slot, &cam, next.as_ref());
                gpu.set_geometry_only(false);
                f.geometry.push(geometry?.draw);
            }
        }
    }
    Ok(out)
}

/// A path's frame at camera `c`, `next` planned for the frame after it (the
/// path may sort for it during this draw): the draw's ms, the sum of its other
/// passes (the sort, or the wait for the sort run ahead) and of those run
/// ahead.
pub(crate) fn frame(
    r: &mut dyn render::RenderPath,
    c: &Camera,
    next: Option<&Camera>,
) -> Result<FrameTimes> {
    r.plan_next(next);
    let draw = r.draw(c)?;
    let passes = r.frame_passes();
    let ahead: Vec<f64> = passes.iter().filter(|p| p.ahead).map(|p| p.ms).collect();
    Ok(FrameTimes {
        draw,
        extra: passes
            .iter()
            .any(|p| !p.ahead)
            .then(|| render::frame_ms_of(&passes)),
        ahead: (!ahead.is_empty()).then(|| ahead.iter().sum()),
        host: false,
    })
}
