//! The registry: every path's builder, by its kind (`crate::paths`), and the
//! calls that build and render a scene on its path. It sits above the paths;
//! their contract (`path.rs`) names none of them. Adding a path: its kind in
//! `crate::paths`, its file here with its `PathEntry`, and one line in [`PATHS`].

use super::path::{PathEntry, RenderPath};
use super::prepare::{prepare, Prepared};
use super::report::{report, RenderOutput};
use super::session::Session;
use super::{common, compute, gpu_sort, legacy, modern, reference};
use crate::error::Result;
use crate::paths::PathKind;
use crate::scene::Scene;

/// Every path's builder, in `crate::paths::ALL`'s order.
pub static PATHS: [&PathEntry; 4] = [
    &legacy::PATH,
    &modern::PATH,
    &compute::PATH,
    &reference::PATH,
];

/// The builder of a path.
pub fn entry(kind: &PathKind) -> &'static PathEntry {
    PATHS
        .iter()
        .copied()
        .find(|p| p.kind == kind)
        .expect("every path kind has a registered builder (tests/models.rs walks them)")
}

/// Every `#[repr(C)]` struct the host writes into a GLSL push-constant or
/// uniform block, with its layout (checked against the compiled shaders by
/// tests/layouts.rs).
pub fn block_layouts() -> Vec<common::BlockLayout> {
    let mut v = super::tet_data::layouts();
    v.extend(compute::layouts());
    v.extend(legacy::layouts());
    v.extend(gpu_sort::layouts());
    v.push(common::Lighting::layout());
    v
}

/// Builds a scene's path on `session`'s device, a device limit worded for the user.
pub fn build<'a>(
    session: &'a Session,
    scene: &Scene,
    prep: &'a Prepared,
) -> Result<Box<dyn RenderPath + 'a>> {
    if scene.path.gpu {
        session.serves(&scene.knobs.device)?;
    }
    let entry = entry(scene.path);
    (entry.build)(session, scene, prep).map_err(|e| e.advise(entry.advise))
}

/// Renders one frame of a prepared scene on `session` and reports it.
pub fn render_with(session: &Session, scene: &Scene, prep: &Prepared) -> Result<RenderOutput> {
    let mut r = build(session, scene, prep)?;
    let draw_ms = r.draw(&prep.camera)?;
    let fragments = session.opened().and_then(|g| g.last_fragments());
    let (image, readback_ms) = r.read()?;
    session.check_validation()?;
    let stats = r.stats();
    let mut report = report(scene, prep, &stats, draw_ms, readback_ms);
    report.add_passes(&r.frame_passes());
    report.fragments = fragments.filter(|_| scene.path.gpu);
    Ok(RenderOutput { image, report })
}

/// Renders a scene on its path.
pub fn render(scene: &Scene) -> Result<RenderOutput> {
    let prep = prepare(scene)?;
    render_with(&Session::new(scene.knobs.device.clone()), scene, &prep)
}
