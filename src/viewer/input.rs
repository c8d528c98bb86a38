//! What the viewer's input does: the keys (their table, and the change each
//! makes to the scene), the orbit the mouse turns, pans and zooms, and the
//! title's line naming the configuration.

use crate::camera::{Camera, Projection};
use crate::error::Result;
use crate::knobs::{Integration, Sort, KNOBS};
use crate::optics::{Isovalue, Model};
use crate::render::{Prepared, Retune};
use crate::scene::Scene;
use glam::DVec3;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::keyboard::{Key, NamedKey};

/// The keys, as `h` prints them: the camera's, the path's and model's cycles, each
/// knob's that declares one ([`KNOBS`]), the isovalue and the reference.
pub fn keys_help() -> String {
    let cycle = |names: Vec<&str>| names.join(" → ");
    let paths = cycle(crate::paths::gpu().map(|p| p.name).collect());
    let models = cycle(Model::all().map(|m| m.name()).collect());
    let mut lines = vec![
        "mouse: left drag orbits about the target, right drag pans, wheel zooms".to_string(),
        "j l      turn left / right 15° (azimuth)".into(),
        "i k      turn up / down 15° (elevation)".into(),
        ", .      zoom in / out".into(),
        format!("p        path: {paths}"),
        format!("m        model: {models}"),
    ];
    for spec in &KNOBS {
        let Some((keys, values)) = spec.view else {
            continue;
        };
        let (label, scope) = (spec.label, spec.scope);
        lines.push(match (keys.chars().count(), values) {
            (1, [a, b]) => format!("{keys:<9}{label}: {a} ↔ {b} ({scope})"),
            (1, _) => format!("{keys:<9}{label}: {} ({scope})", values.join(" → ")),
            _ => {
                let shown: Vec<String> = keys.chars().map(String::from).collect();
                let (lo, hi) = (values[0], values[values.len() - 1]);
                let label = format!("{label}: down / up, {lo} … {hi}");
                format!("{:<9}{label} ({scope})", shown.join("  "))
            }
        });
    }
    lines.extend([
        "+  -     isovalue up / down (iso)".to_string(),
        "r        the exact reference of this view (a still, with a progress bar)".into(),
        "h        these keys".into(),
        "q, Esc   quit".into(),
    ]);
    lines.join("\n")
}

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
        "+" | "=" | "-" => {
            let [lo, hi] = prep.scalar_range;
            let step = 0.02 * (hi - lo) * if k == "-" { -1.0 } else { 1.0 };
            for iv in &mut scene.isovalues {
                iv.value = (iv.value + step).clamp(lo, hi);
            }
            Change::Retune(Retune::Isovalues)
        }
        _ => knob_key(scene, prep, k).unwrap_or(Change::None),
    }
}

/// A knob's key ([`crate::knobs::KnobSpec::view`]): one key turns its value to the
/// next of its cycle, two step down and up through them (no further than the
/// ends). `None` when no knob has the key or the step goes past an end.
fn knob_key(scene: &mut Scene, prep: &Prepared, key: &str) -> Option<Change> {
    let perspective = !prep.camera.is_ortho();
    KNOBS.iter().find_map(|spec| {
        let (keys, values) = spec.view?;
        let which = keys.chars().position(|c| c.to_string() == key)?;
        let now = spec.now(&scene.knobs, perspective);
        let at = values.iter().position(|v| *v == now);
        let next = if keys.chars().count() == 1 {
            values[at.map_or(0, |i| (i + 1) % values.len())]
        } else {
            step(values, &now, at, which == 1)?
        };
        spec.set(&mut scene.knobs, Some(next), scene.model).ok()?;
        Some(match spec.retune {
            Some(retune) => Change::Retune(retune(&scene.knobs)),
            None => Change::Rebuild,
        })
    })
}

/// The value after (`up`) or before `now` among numeric `values` in increasing
/// order (`at`: where `now` is among them, if it is).
fn step(values: &[&'static str], now: &str, at: Option<usize>, up: bool) -> Option<&'static str> {
    let num = |v: &str| v.parse::<f64>().unwrap_or(f64::NAN);
    let n = num(now);
    match (at, up) {
        (Some(i), true) => values.get(i + 1).copied(),
        (Some(i), false) => i.checked_sub(1).map(|j| values[j]),
        (None, true) => values.iter().copied().find(|v| num(v) > n),
        (None, false) => values.iter().rev().copied().find(|v| num(v) < n),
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::SceneSettings;

    #[test]
    fn every_knob_key_turns_its_knob_through_its_values_and_the_help_names_it() {
        let settings = SceneSettings {
            synthetic: Some("cube:2".into()),
            ..Default::default()
        };
        let mut scene = Scene::resolve(settings).unwrap();
        let prep = crate::render::prepare(&scene).unwrap();
        let help = keys_help();
        let mut knob_keys = 0;
        for spec in &KNOBS {
            let Some((keys, values)) = spec.view else {
                continue;
            };
            knob_keys += keys.chars().count();
            assert!(help.contains(spec.label), "{}: {help}", spec.key);
            let now = |s: &Scene| spec.now(&s.knobs, false);
            let press = |s: &mut Scene, k: char| key(s, &prep, &k.to_string());
            let chars: Vec<char> = keys.chars().collect();
            if let [one] = chars[..] {
                let start = now(&scene);
                let mut seen = Vec::new();
                for _ in values {
                    assert!(!matches!(press(&mut scene, one), Change::None), "{one}");
                    seen.push(now(&scene));
                }
                assert_eq!(seen.last(), Some(&start), "{one} comes back round");
                for v in values.iter() {
                    assert!(seen.contains(&v.to_string()), "{one} reaches {v}");
                }
            } else {
                for _ in values {
                    press(&mut scene, chars[1]);
                }
                assert_eq!(now(&scene), values[values.len() - 1]);
                assert!(
                    matches!(press(&mut scene, chars[1]), Change::None),
                    "no further"
                );
                for _ in values {
                    press(&mut scene, chars[0]);
                }
                assert_eq!(now(&scene), values[0]);
            }
        }
        // e f g a t s, and [ ].
        assert_eq!(knob_keys, 8);
        let retuned = key(&mut scene, &prep, "s");
        assert!(matches!(retuned, Change::Retune(Retune::Sort(_))));
    }
}
