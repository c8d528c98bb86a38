//! Scene files (TOML) and command-line overrides, resolved into one [`Scene`].
//!
//! A scene file holds the same settings as the flags of `cellproj render`,
//! with the same names (dashes or underscores). Every flag given on the command
//! line overrides the file. Example:
//!
//! ```toml
//! synthetic = "sphere:20"        # or: mesh = "data.vtu", solution = "q.bin", format = "plot3d"
//! scalar = "radius"
//! model = "emission"
//! path = "legacy"
//! tf = "cool-to-warm"            # preset, ParaView JSON path, inline "s,r,g,b,a;…",
//!                                # or a list of points: tf = [[0,0,0,0,0],[1,1,1,1,1]]
//! tf_range = [0.0, 1.0]
//! density = 2.0
//! size = "256x256"
//! view = [30.0, 20.0]            # or eye/target/up with ortho_height or fov
//! min_texture = 128
//! out = "sphere.png"
//! ```

use crate::camera::{Camera, Projection};
use crate::error::{Error, Result};
use crate::mesh::{self, Format, LoadOptions, TetMesh};
use crate::optics::tf::TransferFunction;
use crate::optics::{Isovalue, Light, Model};
use glam::DVec3;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// A TF in a scene file: a spec string (as `--tf`) or a list of `[s, r, g, b, a]`.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum TfSetting {
    Spec(String),
    Points(Vec<[f64; 5]>),
}

/// Every setting a scene can hold; `None` = not given. The CLI fills the same
/// struct, and [`SceneSettings::merge`] lets the CLI win.
#[derive(Debug, Clone, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub struct SceneSettings {
    #[serde(alias = "file")]
    pub mesh: Option<PathBuf>,
    pub solution: Option<PathBuf>,
    pub format: Option<String>,
    pub synthetic: Option<String>,
    pub scalar: Option<String>,
    pub model: Option<String>,
    pub path: Option<String>,
    pub tf: Option<TfSetting>,
    pub tf_range: Option<[f64; 2]>,
    pub density: Option<f64>,
    pub size: Option<String>,
    pub eye: Option<[f64; 3]>,
    pub target: Option<[f64; 3]>,
    pub up: Option<[f64; 3]>,
    pub ortho_height: Option<f64>,
    pub fov: Option<f64>,
    pub view: Option<[f64; 2]>,
    pub device: Option<String>,
    pub min_texture: Option<u32>,
    pub min_format: Option<String>,
    pub min_filter: Option<String>,
    pub table: Option<u32>,
    pub table_format: Option<String>,
    pub framebuffer: Option<String>,
    pub vertex_format: Option<String>,
    pub edge_fix: Option<String>,
    pub big_value: Option<f64>,
    pub component_select: Option<String>,
    pub integration: Option<String>,
    pub clip: Option<Vec<[f64; 4]>>,
    pub faithful: Option<bool>,
    pub isovalues: Option<Vec<[f64; 4]>>,
    pub lights: Option<Vec<[f64; 6]>>,
    pub tolerance: Option<f64>,
    pub out: Option<PathBuf>,
    pub raw: Option<PathBuf>,
}

macro_rules! merge_fields {
    ($base:ident, $over:ident; $($f:ident),*) => { $( if $over.$f.is_some() { $base.$f = $over.$f; } )* };
}

impl SceneSettings {
    pub fn from_file(path: &Path) -> Result<SceneSettings> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let mut s: SceneSettings = toml::from_str(&text).map_err(|e| {
            let line = e
                .span()
                .map(|sp| text[..sp.start.min(text.len())].matches('\n').count() + 1)
                .unwrap_or(0);
            Error::input(
                path,
                crate::error::Location::Line(line),
                e.message().to_string(),
            )
        })?;
        // Relative paths in a scene file are relative to the file.
        let dir = path.parent().unwrap_or(Path::new("."));
        for p in [&mut s.mesh, &mut s.solution, &mut s.out, &mut s.raw]
            .into_iter()
            .flatten()
        {
            if p.is_relative() {
                *p = dir.join(&*p);
            }
        }
        if let Some(TfSetting::Spec(t)) = &mut s.tf {
            let candidate = dir.join(&*t);
            if !Path::new(t).exists() && candidate.exists() {
                *t = candidate.display().to_string();
            }
        }
        Ok(s)
    }

    /// `self` overridden by every setting `over` gives.
    pub fn merge(mut self, over: SceneSettings) -> SceneSettings {
        if over.mesh.is_some() || over.synthetic.is_some() {
            self.mesh = None;
            self.synthetic = None;
            self.solution = None;
            self.format = None;
        }
        if over.eye.is_some() || over.view.is_some() {
            self.eye = None;
            self.target = None;
            self.up = None;
            self.view = None;
        }
        if over.ortho_height.is_some() {
            self.fov = None;
        }
        if over.fov.is_some() {
            self.ortho_height = None;
        }
        merge_fields!(self, over; mesh, solution, format, synthetic, scalar, model, path, tf, tf_range, density, size,
            eye, target, up, ortho_height, fov, view, device, min_texture, min_format, min_filter, table, table_format,
            framebuffer, vertex_format, edge_fix, big_value, component_select, integration, clip, faithful, isovalues,
            lights, tolerance, out, raw);
        self
    }
}

#[derive(Debug, Clone, PartialEq)]
pub enum MeshSource {
    File {
        path: PathBuf,
        solution: Option<PathBuf>,
        format: Option<Format>,
    },
    Synthetic(String),
}

impl MeshSource {
    pub fn load(&self) -> Result<TetMesh> {
        match self {
            MeshSource::File {
                path,
                solution,
                format,
            } => mesh::load(
                path,
                &LoadOptions {
                    format: *format,
                    solution: solution.clone(),
                },
            ),
            MeshSource::Synthetic(s) => crate::synth::build(s),
        }
    }
    pub fn describe(&self) -> String {
        match self {
            MeshSource::File { path, .. } => path.display().to_string(),
            MeshSource::Synthetic(s) => format!("synthetic {s}"),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PathKind {
    Legacy,
    Modern,
    Reference,
}

impl PathKind {
    pub fn parse(s: &str) -> Result<PathKind> {
        Ok(match s {
            "legacy" => PathKind::Legacy,
            "modern" => PathKind::Modern,
            "reference" => PathKind::Reference,
            other => {
                return Err(Error::usage(format!(
                    "unknown path '{other}' (legacy, modern, reference)"
                )))
            }
        })
    }
    pub fn name(self) -> &'static str {
        match self {
            PathKind::Legacy => "legacy",
            PathKind::Modern => "modern",
            PathKind::Reference => "reference",
        }
    }
}

/// How the camera is given: explicitly, or the default framing (GUIDE.md §3).
#[derive(Debug, Clone, PartialEq)]
pub enum CameraSetting {
    Explicit(Camera),
    Framing { view: Option<(f64, f64)> },
}

impl CameraSetting {
    pub fn resolve(&self, mesh: &TetMesh) -> Camera {
        match self {
            CameraSetting::Explicit(c) => *c,
            CameraSetting::Framing { view } => Camera::framing(mesh.bounds(), *view),
        }
    }
}

/// A fully resolved scene: what to render and how. GPU knobs stay as given
/// (strings/numbers) and are checked by the render paths that use them.
#[derive(Debug, Clone)]
pub struct Scene {
    pub source: MeshSource,
    pub scalar: Option<String>,
    pub model: Model,
    pub path: PathKind,
    /// The TF and whether it is a [0,1] preset to stretch over the data range.
    pub tf: (TransferFunction, bool),
    pub tf_range: Option<[f64; 2]>,
    pub density: f64,
    pub width: usize,
    pub height: usize,
    pub camera: CameraSetting,
    pub isovalues: Vec<Isovalue>,
    pub lights: Vec<Light>,
    /// Quadrature tolerance of the reference `volume` model.
    pub tolerance: f64,
    pub settings: SceneSettings,
}

pub const DEFAULT_SIZE: (usize, usize) = (512, 512);
pub const MAX_SIZE: usize = 16384;
pub const DEFAULT_TOLERANCE: f64 = 1e-9;

pub fn parse_size(s: &str) -> Result<(usize, usize)> {
    let bad = || {
        Error::usage(format!(
            "--size '{s}': expected WxH, e.g. 512x512 (each 1..={MAX_SIZE})"
        ))
    };
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let w: usize = w.trim().parse().map_err(|_| bad())?;
    let h: usize = h.trim().parse().map_err(|_| bad())?;
    if w == 0 || h == 0 || w > MAX_SIZE || h > MAX_SIZE {
        return Err(bad());
    }
    Ok((w, h))
}

impl Scene {
    pub fn resolve(s: SceneSettings) -> Result<Scene> {
        let source = match (&s.mesh, &s.synthetic) {
            (Some(_), Some(_)) => {
                return Err(Error::usage(
                    "give either a mesh file or --synthetic, not both",
                ))
            }
            (Some(p), None) => MeshSource::File {
                path: p.clone(),
                solution: s.solution.clone(),
                format: s.format.as_deref().map(Format::parse).transpose()?,
            },
            (None, Some(n)) => MeshSource::Synthetic(n.clone()),
            (None, None) => MeshSource::Synthetic(crate::synth::DEFAULT_SCENE.to_string()),
        };
        let model = Model::parse(s.model.as_deref().unwrap_or("emission"))?;
        let path = PathKind::parse(s.path.as_deref().unwrap_or("legacy"))?;
        let tf = match &s.tf {
            None => (
                TransferFunction::preset("cool-to-warm")
                    .ok_or_else(|| Error::usage("missing preset"))?,
                true,
            ),
            Some(TfSetting::Spec(spec)) => TransferFunction::parse_spec(spec)?,
            Some(TfSetting::Points(p)) => (
                TransferFunction::new(
                    p.iter().map(|q| (q[0], [q[1], q[2], q[3], q[4]])).collect(),
                )?,
                false,
            ),
        };
        if let Some([lo, hi]) = s.tf_range {
            if !(lo.is_finite() && hi.is_finite() && hi > lo) {
                return Err(Error::usage(format!(
                    "--tf-range {lo},{hi}: need MIN < MAX"
                )));
            }
        }
        let density = s.density.unwrap_or(1.0);
        if !(density.is_finite() && density >= 0.0) {
            return Err(Error::usage(format!(
                "--density {density}: must be a finite number ≥ 0"
            )));
        }
        let (width, height) = match &s.size {
            Some(sz) => parse_size(sz)?,
            None => DEFAULT_SIZE,
        };
        let camera = match (s.eye, s.target, s.up) {
            (Some(e), Some(t), Some(u)) => {
                if s.view.is_some() {
                    return Err(Error::usage(
                        "--view and --eye/--target/--up exclude each other",
                    ));
                }
                let projection = match (s.ortho_height, s.fov) {
                    (Some(h), None) => Projection::Ortho { height: h },
                    (None, Some(f)) => Projection::Perspective { fov_deg: f },
                    (Some(_), Some(_)) => {
                        return Err(Error::usage("give --ortho-height or --fov, not both"))
                    }
                    (None, None) => {
                        return Err(Error::usage(
                            "--eye/--target/--up need --ortho-height H or --fov DEG",
                        ))
                    }
                };
                CameraSetting::Explicit(Camera::new(
                    DVec3::from_array(e),
                    DVec3::from_array(t),
                    DVec3::from_array(u),
                    projection,
                )?)
            }
            (None, None, None) => {
                if s.ortho_height.is_some() || s.fov.is_some() {
                    return Err(Error::usage(
                        "--ortho-height/--fov need --eye, --target and --up",
                    ));
                }
                CameraSetting::Framing {
                    view: s.view.map(|v| (v[0], v[1])),
                }
            }
            _ => return Err(Error::usage("--eye, --target and --up go together")),
        };
        let isovalues = s
            .isovalues
            .clone()
            .unwrap_or_default()
            .into_iter()
            .map(|v| Isovalue {
                value: v[0],
                color: [v[1], v[2], v[3]],
            })
            .collect();
        let lights = s
            .lights
            .clone()
            .unwrap_or_else(|| vec![[0.3, 0.5, 1.0, 0.8, 0.8, 0.8]])
            .into_iter()
            .map(|l| {
                let d = DVec3::new(l[0], l[1], l[2]).normalize_or_zero();
                Light {
                    direction: d.to_array(),
                    color: [l[3], l[4], l[5]],
                }
            })
            .collect();
        let tolerance = s.tolerance.unwrap_or(DEFAULT_TOLERANCE);
        if !(tolerance > 0.0 && tolerance.is_finite()) {
            return Err(Error::usage("tolerance must be positive"));
        }
        Ok(Scene {
            source,
            scalar: s.scalar.clone(),
            model,
            path,
            tf,
            tf_range: s.tf_range,
            density,
            width,
            height,
            camera,
            isovalues,
            lights,
            tolerance,
            settings: s,
        })
    }

    /// The TF in data values for `mesh`: presets stretched over the scalar's range
    /// (or `--tf-range`), explicit maps rescaled only when `--tf-range` is given.
    pub fn transfer_function(&self, data_range: [f64; 2]) -> TransferFunction {
        let (tf, preset) = &self.tf;
        match (self.tf_range, preset) {
            (Some([lo, hi]), _) => tf.rescaled(lo, hi),
            (None, true) => tf.rescaled(data_range[0], data_range[1]),
            (None, false) => tf.clone(),
        }
    }
}
