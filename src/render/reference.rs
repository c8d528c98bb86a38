//! The reference as a render path: the exact f64 CPU ray integrator
//! (`crate::reference`) behind the same interface as the GPU paths, so every
//! tool that draws a scene can draw it exactly. It never opens a device.

use super::{PathEntry, PathStats, Prepared, RenderPath, Session};
use crate::camera::Camera;
use crate::error::Result;
use crate::gpu::DeviceInfo;
use crate::image::Image;
use crate::reference::{Params, Reference};
use crate::scene::Scene;
use std::time::Instant;

pub static PATH: PathEntry = PathEntry {
    kind: &crate::paths::REFERENCE,
    build,
    advise: |_| None,
};

/// What the reference integrates, from a scene.
pub fn params(scene: &Scene, prep: &Prepared) -> Params {
    Params {
        model: scene.model,
        tf: prep.tf.clone(),
        density: scene.density,
        isovalues: scene.isovalues.clone(),
        lights: scene.lights.clone(),
        tolerance: scene.tolerance,
        clip: scene.knobs.clip.clone(),
        depth_cue: scene.depth_cue,
    }
}

struct ReferencePath {
    reference: Reference,
    params: Params,
    size: (usize, usize),
    tets: usize,
    build_ms: f64,
    image: Option<Image>,
    /// The ms of the frame rendered and not yet finished.
    rendered_ms: Option<f64>,
}

fn build<'a>(
    _session: &'a Session,
    scene: &Scene,
    prep: &'a Prepared,
) -> Result<Box<dyn RenderPath + 'a>> {
    // Measured: about 210 bytes a tet (planes, gradients, boxes, the BVH).
    crate::mem::check(
        &format!("the reference of {} tets", prep.mesh.tets.len()),
        prep.mesh.tets.len() as f64 * 210.0,
    )?;
    let _step = crate::progress::step("building the reference's planes and BVH");
    let t0 = Instant::now();
    let reference = Reference::new(&prep.mesh, prep.scalar.as_deref());
    Ok(Box::new(ReferencePath {
        reference,
        params: params(scene, prep),
        size: (scene.width, scene.height),
        tets: prep.mesh.tets.len(),
        build_ms: t0.elapsed().as_secs_f64() * 1e3,
        image: None,
        rendered_ms: None,
    }))
}

impl RenderPath for ReferencePath {
    /// Renders the frame here, on the CPU (nothing is in flight after it).
    fn submit(&mut self, camera: &Camera) -> Result<()> {
        let t = Instant::now();
        let (w, h) = self.size;
        self.image = Some(self.reference.render(camera, w, h, &self.params)?);
        self.rendered_ms = Some(t.elapsed().as_secs_f64() * 1e3);
        Ok(())
    }

    fn finish(&mut self) -> Result<Option<f64>> {
        Ok(self.rendered_ms.take())
    }

    fn read(&mut self) -> Result<(Image, f64)> {
        let (w, h) = self.size;
        let img = self
            .image
            .clone()
            .unwrap_or_else(|| Image::new(w, h, self.params.model.background().map(|x| x as f32)));
        Ok((img, 0.0))
    }

    fn stats(&self) -> PathStats {
        PathStats {
            device: DeviceInfo {
                name: "CPU".into(),
                driver: format!("reference f64, {} threads", rayon::current_num_threads()),
                api_version: String::new(),
                validation: false,
                device_type: "CPU".into(),
            },
            tets: self.tets,
            bytes_per_tet: 0.0,
            buffer_bytes: 0,
            device_bytes: 0,
            device_local: false,
            memory_flags: String::new(),
            preprocess: vec![("build", self.build_ms, false)],
            notes: Vec::new(),
        }
    }
}
