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

/// A step of a frame in flight: submit it (for a camera, the next frame's
/// camera given where it is planned), or finish the oldest submitted.
pub enum Step<'c> {
    Submit(&'c Camera, Option<&'c Camera>),
    Finish,
}

/// The frames in flight of a run and the wall time each takes: a frame's wall
/// time is from its submission, or from when the frame before it finished if
/// that was later (a stream of frames in flight: the time between them).
struct Stream<T> {
    depth: usize,
    pending: std::collections::VecDeque<(T, Instant)>,
    last_done: Option<Instant>,
}

impl<T> Stream<T> {
    fn new(depth: usize) -> Stream<T> {
        Stream {
            depth: depth.max(1),
            pending: Default::default(),
            last_done: None,
        }
    }

    /// A frame `tag` was submitted at `at`; the oldest to finish now, if the
    /// stream is as deep as it may be.
    fn submitted(&mut self, tag: T, at: Instant) -> Option<(T, Instant)> {
        self.pending.push_back((tag, at));
        (self.pending.len() >= self.depth)
            .then(|| self.pending.pop_front())
            .flatten()
    }

    /// The wall ms of a frame submitted at `at` that has just finished.
    fn finished(&mut self, at: Instant) -> f64 {
        let now = Instant::now();
        let from = self.last_done.map_or(at, |d| d.max(at));
        self.last_done = Some(now);
        (now - from).as_secs_f64() * 1e3
    }

    fn drain(&mut self) -> Option<(T, Instant)> {
        self.pending.pop_front()
    }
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
/// of the passes run ahead, during the previous frame's draw (if any); the
/// device's counts of it, taken when it finished.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct FrameTimes {
    pub draw: f64,
    pub extra: Option<f64>,
    pub ahead: Option<f64>,
    /// Timed on the host by a program of its own (the peer): no device
    /// counters, no geometry pass.
    pub host: bool,
    pub fragments: Option<u64>,
    pub geometry: Option<crate::gpu::Geometry>,
}

impl FrameTimes {
    /// A frame drawn and waited for: its draw ms and the device's counts now.
    pub fn counted(session: &Session, draw: f64) -> FrameTimes {
        let gpu = session.opened();
        FrameTimes {
            draw,
            fragments: gpu.and_then(|g| g.last_fragments()),
            geometry: gpu.and_then(|g| g.last_geometry()),
            ..Default::default()
        }
    }
}

impl FrameTimes {
    /// The frame's time: the draw and the passes counted in it (ms).
    pub fn total(&self) -> f64 {
        self.draw + self.extra.unwrap_or(0.0)
    }
}

/// A frame's step: submit it at a camera, given the next frame's camera where
/// it is planned (`None` back), or finish the oldest in flight (its times).
pub(crate) type FrameFn<'a> = dyn FnMut(Step) -> Result<Option<FrameTimes>> + 'a;
/// The same for one of several configurations, by its slot.
pub(crate) type SlotFrameFn<'a> = dyn FnMut(usize, Step) -> Result<Option<FrameTimes>> + 'a;

/// Times frames of `draw` (drawn and waited for one at a time where
/// `synchronous`) and gathers each timed frame's fragment count.
pub(crate) fn measure(
    session: &Session,
    draw: &mut FrameFn,
    synchronous: bool,
    bounds: [f64; 6],
    sched: Schedule,
) -> Result<Frames> {
    let mut one = take_frames(
        session,
        &[synchronous],
        &mut |_, step| draw(step),
        bounds,
        sched,
    )?;
    Ok(one.pop().unwrap_or_default())
}

/// Frames drawn and waited for one at a time (a ceiling, the peer) as steps:
/// a submit draws, a finish hands back the times of the oldest drawn.
#[derive(Default)]
pub(crate) struct Drawn(std::collections::VecDeque<FrameTimes>);

impl Drawn {
    pub(crate) fn step(
        &mut self,
        step: Step,
        draw: impl FnOnce(&Camera) -> Result<FrameTimes>,
    ) -> Result<Option<FrameTimes>> {
        match step {
            Step::Submit(c, _) => {
                self.0.push_back(draw(c)?);
                Ok(None)
            }
            Step::Finish => Ok(self.0.pop_front()),
        }
    }
}

/// The frames of several configurations (`synchronous.len()` slots) taken in
/// turn: each warm-up frame and then each timed frame is submitted for every
/// slot before the next camera. One slot keeps `sched.in_flight` frames in
/// flight; several, and `--breakdown` (each timed frame drawn again for its
/// geometry), take one frame at a time. A slot that is `synchronous`
/// (a ceiling, the peer: drawn and waited for in its submit) first waits for
/// the frames in flight, so that its wall time is its own. Per slot, the timed
/// frames' draw and wall ms, fragment counts and the ms of the other passes.
pub(crate) fn take_frames(
    session: &Session,
    synchronous: &[bool],
    draw: &mut SlotFrameFn,
    bounds: [f64; 6],
    sched: Schedule,
) -> Result<Vec<Frames>> {
    let breakdown = sched.breakdown;
    let slots = synchronous.len();
    // Frames in flight within one configuration's stream only: lavapipe sets
    // up a submission while the one before it still shades, so frames of
    // different configurations in flight together would share their time.
    let depth = if breakdown || slots > 1 {
        1
    } else {
        sched.in_flight
    };
    let mut out: Vec<Frames> = (0..slots).map(|_| Frames::default()).collect();
    let mut stream = Stream::new(depth);
    let mut finish = |draw: &mut SlotFrameFn,
                      (slot, timed, cam, next): (usize, bool, Camera, Option<Camera>),
                      at: Instant,
                      stream: &mut Stream<_>|
     -> Result<()> {
        let times = draw(slot, Step::Finish)?
            .ok_or_else(|| crate::error::Error::Device("a frame in flight had no result".into()))?;
        let wall = stream.finished(at);
        if !timed {
            return Ok(());
        }
        let f = &mut out[slot];
        f.wall.push(wall);
        f.draw.push(times.draw);
        if times.host {
            return Ok(());
        }
        f.fragments.extend(times.fragments.map(|n| n as f64));
        if let Some(g) = times.geometry {
            f.vertices.push(g.vertex_invocations as f64);
            f.primitives.push(g.primitives as f64);
        }
        f.extra.extend(times.extra);
        f.ahead.extend(times.ahead);
        if let (true, Some(gpu)) = (breakdown, session.opened()) {
            // The same frame for its geometry: the next frame's order is
            // planned again, as the frame above planned it.
            gpu.set_geometry_only(true);
            let geometry = draw(slot, Step::Submit(&cam, next.as_ref()))
                .and_then(|_| draw(slot, Step::Finish));
            gpu.set_geometry_only(false);
            f.geometry.extend(geometry?.map(|g| g.draw));
        }
        Ok(())
    };
    for (timed, cam, next) in frame_cameras(bounds, sched.warmup, sched.frames) {
        for (slot, &sync) in synchronous.iter().enumerate() {
            if sync {
                while let Some((tag, at)) = stream.drain() {
                    finish(draw, tag, at, &mut stream)?;
                }
            }
            let at = Instant::now();
            draw(slot, Step::Submit(&cam, next.as_ref()))?;
            let tag = (slot, timed, cam, next);
            if sync {
                stream.last_done = None;
                finish(draw, tag, at, &mut stream)?;
            } else if let Some((tag, at)) = stream.submitted(tag, at) {
                finish(draw, tag, at, &mut stream)?;
            }
        }
    }
    while let Some((tag, at)) = stream.drain() {
        finish(draw, tag, at, &mut stream)?;
    }
    Ok(out)
}

/// A path's frame step: submit it at camera `c`, `next` planned for the frame
/// after it (the path may sort for it during this draw); or finish the oldest
/// in flight: the draw's ms, the sum of its other passes (the sort, or the wait
/// for the sort run ahead) and of those run ahead, and the device's counts.
pub(crate) fn frame(
    session: &Session,
    r: &mut dyn render::RenderPath,
    step: Step,
) -> Result<Option<FrameTimes>> {
    let (c, next) = match step {
        Step::Submit(c, next) => (c, next),
        Step::Finish => return finished_frame(session, r),
    };
    r.plan_next(next);
    r.submit(c)?;
    Ok(None)
}

fn finished_frame(session: &Session, r: &mut dyn render::RenderPath) -> Result<Option<FrameTimes>> {
    let Some(draw) = r.finish()? else {
        return Ok(None);
    };
    let passes = r.frame_passes();
    let ahead: Vec<f64> = passes.iter().filter(|p| p.ahead).map(|p| p.ms).collect();
    Ok(Some(FrameTimes {
        extra: passes
            .iter()
            .any(|p| !p.ahead)
            .then(|| render::frame_ms_of(&passes)),
        ahead: (!ahead.is_empty()).then(|| ahead.iter().sum()),
        ..FrameTimes::counted(session, draw)
    }))
}
