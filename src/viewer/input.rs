//! What the viewer's input does: the keys (their table, and the change each
//! makes to the scene), the orbit the mouse turns, pans and zooms, and the
//! title's line naming the configuration.

use crate::camera::{Camera, Projection};
use crate::error::Result;
use crate::knobs::{Integration, LargeTets, Segment, Sort};
use crate::layout::legacy::{EdgeFix, VertexFormat};
use crate::optics::{Isovalue, Model};
use crate::render::{Prepared, Retune};
use crate::scene::Scene;
use glam::DVec3;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::keyboard::{Key, NamedKey};

/// The keys, as `h` prints them.
pub const KEYS: &str = "\
mouse: left drag orbits about the target, right drag pans, wheel zooms
j l      turn left / right 15° (azimuth)
i k      turn up / down 15° (elevation)
, .      zoom in / out
p        path: legacy → modern → compute
m        model: thickness → emission → absorption → mip → volume → iso
e        edge fix: off → on → full (legacy)
[  ]     minimum texture: half / double (legacy)
f        records: f32 ↔ i16 (legacy)
g        segment terms: interpolated ↔ gathered (modern, compute's raster part)
a        integration: table ↔ analytic (modern, compute)
t        large tets: raster pass ↔ compute work groups (compute)
s        sort: mpvo → centroid → none (volume)
+  -     isovalue up / down (iso)
r        the exact reference of this view (a still, with a progress bar)
h        these keys
q, Esc   quit";

/// The camera as an orbit about its target: azimuth about +y, elevation, distance.
#[derive(Debug, Clone, Copy)]
pub(super) struct Orbit {
    pub(super) target: DVec3,
    pub(super) dist: f64,
    pub(super) az: f64,
    pub(super) el: f64,
    pub(super) projection: Projection,
}

impl Orbit {
    pub(super) fn of(c: &Camera) -> Orbit {
        let (e, t) = (DVec3::from_array(c.eye), DVec3::from_array(c.target));
        let d = e - t;
        let dist = d.length().max(1e-300);
        let n = d / dist;
        Orbit {
            target: t,
            dist,
            az: n.x.atan2(n.z),
            el: n.y.clamp(-1.0, 1.0).asin(),
            projection: c.projection,
        }
    }
    pub(super) fn camera(&self) -> Result<Camera> {
        let (az, el) = (self.az, self.el);
        let dir = DVec3::new(az.sin() * el.cos(), el.sin(), az.cos() * el.cos());
        let up = DVec3::new(-az.sin() * el.sin(), el.cos(), -az.cos() * el.sin());
        Camera::new(
            self.target + dir * self.dist,
            self.target,
            up,
            self.projection,
        )
    }
    /// Zooms by `f` (< 1: closer): the orthographic height, or the distance.
    pub(super) fn zoom(&mut self, f: f64) {
        match &mut self.projection {
            Projection::Ortho { height } => *height *= f,
            Projection::Perspective { .. } => self.dist *= f,
        }
    }
    /// The world length of one pixel at the target, for panning.
    pub(super) fn pixel(&self, height: u32) -> f64 {
        match self.projection {
            Projection::Ortho { height: h } => h / height as f64,
            Projection::Perspective { fov_deg } => {
                2.0 * self.dist * (fov_deg.to_radians() * 0.5).tan() / height as f64
            }
        }
    }
}

/// What a key asks for.
pub(super) enum Change {
    /// Retune the built path in place where it can.
    Retune(Retune),
    /// Build the path anew (the records depend on the knob).
    Rebuild,
    /// Prepare the scene anew (the model decides the scalar and TF) and build.
    Reprepare,
    Reference,
    Help,
    Quit,
    /// Turn the camera: azimuth and elevation (degrees), zoom factor.
    Turn(f64, f64, f64),
    None,
}

/// Applies a key to the scene; says what must be rebuilt.
pub(super) fn key(scene: &mut Scene, prep: &Prepared, k: &str) -> Change {
    let kn = &mut scene.knobs;
    match k {
        "q" => Change::Quit,
        "h" => Change::Help,
        "r" => Change::Reference,
        // The camera from the keyboard, in the mouse's steps.
        "j" => Change::Turn(-15.0, 0.0, 1.0),
        "l" => Change::Turn(15.0, 0.0, 1.0),
        "i" => Change::Turn(0.0, 15.0, 1.0),
        "k" => Change::Turn(0.0, -15.0, 1.0),
        "," => Change::Turn(0.0, 0.0, 0.8),
        "." => Change::Turn(0.0, 0.0, 1.25),
        "p" => {
            scene.path = crate::paths::next_gpu(scene.path);
            Change::Rebuild
        }
        "m" => {
            let order: Vec<Model> = Model::all().collect();
            let i = order.iter().position(|&m| m == scene.model).unwrap_or(0);
            scene.model = order[(i + 1) % order.len()];
            if scene.model.spec().isosurfaces && scene.isovalues.is_empty() {
                let [lo, hi] = prep.scalar_range;
                scene.isovalues.push(Isovalue {
                    value: 0.5 * (lo + hi),
                    color: [0.9, 0.6, 0.3],
                });
            }
            Change::Reprepare
        }
        "e" => {
            kn.edge_fix = match kn.edge_fix {
                EdgeFix::Off => EdgeFix::On,
                EdgeFix::On => EdgeFix::Full,
                EdgeFix::Full => EdgeFix::Off,
            };
            Change::Rebuild
        }
        "g" => {
            kn.segment = Some(match kn.segment_for(!prep.camera.is_ortho()).0 {
                Segment::Interpolated => Segment::Gathered,
                Segment::Gathered => Segment::Interpolated,
            });
            Change::Rebuild
        }
        "a" => {
            kn.integration = Some(match kn.integration.unwrap_or(Integration::Table) {
                Integration::Table => Integration::Analytic,
                Integration::Analytic => Integration::Table,
            });
            Change::Rebuild
        }
        "t" => {
            kn.large_tets = match kn.large_tets {
                LargeTets::Raster => LargeTets::Group,
                LargeTets::Group => LargeTets::Raster,
            };
            Change::Rebuild
        }
        "f" => {
            kn.vertex_format = match kn.vertex_format {
                VertexFormat::F32 => VertexFormat::I16,
                VertexFormat::I16 => VertexFormat::F32,
            };
            Change::Rebuild
        }
        "[" | "]" => {
            let n = if k == "]" {
                kn.min_texture * 2
            } else {
                kn.min_texture / 2
            };
            kn.min_texture = n.clamp(16, 512);
            Change::Retune(Retune::MinTexture(kn.min_texture))
        }
        "s" => {
            let next = match kn.sort.unwrap_or(Sort::Mpvo) {
                Sort::Mpvo => Sort::Centroid,
                Sort::Centroid => Sort::None,
                Sort::None => Sort::Mpvo,
            };
            kn.sort = Some(next);
            Change::Retune(Retune::Sort(next))
        }
        "+" | "=" | "-" => {
            let [lo, hi] = prep.scalar_range;
            let step = 0.02 * (hi - lo) * if k == "-" { -1.0 } else { 1.0 };
            for iv in &mut scene.isovalues {
                iv.value = (iv.value + step).clamp(lo, hi);
            }
            Change::Retune(Retune::Isovalues)
        }
        _ => Change::None,
    }
}

/// The active configuration, for the title.
pub(super) fn configuration(scene: &Scene) -> String {
    let k = &scene.knobs;
    let mut s = format!("{} {}", scene.path.name, scene.model.name());
    if scene.path.name == "legacy" {
        s += &format!(
            ", {} records, edge fix {}, min {}³",
            k.vertex_format.name(),
            k.edge_fix.name(),
            k.min_texture
        );
    }
    if scene.path.name != "legacy" {
        s += &format!(
            ", segment {}",
            k.segment.map_or("by the projection", |x| x.name())
        );
        if scene.model.spec().integrates() {
            s += &format!(
                ", integration {}",
                k.integration.unwrap_or(Integration::Table).name()
            );
        }
    }
    if scene.path.name == "compute" {
        s += &format!(", large tets {}", k.large_tets.name());
    }
    if scene.model.needs_order() {
        s += &format!(", sort {}", k.sort.unwrap_or(Sort::Mpvo).name());
    }
    if scene.model.spec().isosurfaces {
        let v: Vec<String> = scene
            .isovalues
            .iter()
            .map(|i| format!("{:.4}", i.value))
            .collect();
        s += &format!(", iso {}", v.join(" "));
    }
    s
}

/// The mouse: a left drag orbits, a right or middle drag pans, the wheel zooms.
#[derive(Default)]
pub(super) struct Mouse {
    dragging: bool,
    panning: bool,
    last: Option<(f64, f64)>,
}

impl Mouse {
    /// Follows a window event; whether it moved the orbit.
    pub(super) fn on(
        &mut self,
        ev: &WindowEvent,
        orbit: &mut Orbit,
        camera: &Camera,
        height: u32,
    ) -> Result<bool> {
        match ev {
            WindowEvent::MouseInput { state, button, .. } => {
                let down = *state == ElementState::Pressed;
                match button {
                    MouseButton::Left => self.dragging = down,
                    MouseButton::Right | MouseButton::Middle => self.panning = down,
                    _ => {}
                }
                if !down {
                    self.last = None;
                }
                Ok(false)
            }
            WindowEvent::CursorMoved { position, .. } => {
                let p = (position.x, position.y);
                let moved = match (self.last, self.dragging || self.panning) {
                    (Some(q), true) => {
                        let (dx, dy) = (p.0 - q.0, p.1 - q.1);
                        if self.dragging {
                            orbit.az -= dx * 0.01;
                            orbit.el = (orbit.el + dy * 0.01).clamp(-1.55, 1.55);
                        } else {
                            let f = camera.frame()?;
                            let px = orbit.pixel(height);
                            orbit.target += (-dx * f.u + dy * f.v) * px;
                        }
                        true
                    }
                    _ => false,
                };
                self.last = Some(p);
                Ok(moved)
            }
            WindowEvent::MouseWheel { delta, .. } => {
                let lines = match delta {
                    MouseScrollDelta::LineDelta(_, y) => *y as f64,
                    MouseScrollDelta::PixelDelta(p) => p.y / 40.0,
                };
                orbit.zoom(0.9f64.powf(lines));
                Ok(true)
            }
            _ => Ok(false),
        }
    }
}

/// A pressed key as the key table names it (Escape quits, as `q`).
pub(super) fn key_name(key: &Key) -> String {
    match key {
        Key::Named(NamedKey::Escape) => "q".to_string(),
        Key::Character(c) => c.to_string(),
        _ => String::new(),
    }
}
