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
use crate::error::{short, Error, Result};
use crate::knobs::Knobs;
use crate::mesh::{self, Format, LoadOptions, TetMesh};
use crate::optics::tf::TransferFunction;
use crate::optics::{Isovalue, Light, Model};
use crate::paths::PathKind;
use glam::DVec3;

mod settings;
pub use settings::*;
use std::path::{Path, PathBuf};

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
    /// Reads (or generates) and validates the mesh, with progress when slow.
    pub fn load(&self) -> Result<TetMesh> {
        let _step = crate::progress::step(&format!("reading and validating {}", self.describe()));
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
    /// The mesh as reports, tables and figures name it: a file by its file name
    /// (never a machine's path), a synthetic scene by its spec.
    pub fn describe(&self) -> String {
        match self {
            MeshSource::File { path, .. } => path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_else(|| path.display().to_string()),
            MeshSource::Synthetic(s) => format!("synthetic {s}"),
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
        self.resolve_bounds(mesh.bounds())
    }

    /// The camera for a mesh with these bounds (a partitioned mesh's, from
    /// every rank's pieces).
    pub fn resolve_bounds(&self, bounds: [f64; 6]) -> Camera {
        match self {
            CameraSetting::Explicit(c) => *c,
            CameraSetting::Framing { view } => Camera::framing(bounds, *view),
        }
    }
}

/// A fully resolved scene: what to render and how, every value typed and
/// checked (before any mesh is read).
#[derive(Debug, Clone)]
pub struct Scene {
    pub source: MeshSource,
    pub scalar: Option<String>,
    pub model: Model,
    /// The render path (`crate::paths`; the registry builds it).
    pub path: &'static PathKind,
    /// The TF and how it meets the data (stretched or not; notes).
    pub tf: (TransferFunction, crate::optics::tf::Spec),
    pub tf_range: Option<[f64; 2]>,
    pub density: f64,
    pub width: usize,
    pub height: usize,
    pub camera: CameraSetting,
    pub isovalues: Vec<Isovalue>,
    pub lights: Vec<Light>,
    /// Quadrature tolerance of the reference `volume` model.
    pub tolerance: f64,
    /// Depth cueing `C`: contributions weighted by `exp(−C·z)` (0: none).
    pub depth_cue: f64,
    /// The paths' knobs, typed, with their defaults.
    pub knobs: Knobs,
    pub out: Option<PathBuf>,
    pub raw: Option<PathBuf>,
    /// The scene file, when one gave settings.
    pub origin: Option<SceneFile>,
    /// `--target-error`: the configuration is chosen to meet it (`crate::dial`).
    pub target: Option<Target>,
}

/// What `--target-error` asks of a scene's configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Target {
    /// The relative RMSE against the exact image to meet.
    pub error: f64,
    /// `--path auto`: the path is chosen too (else only the given path's knobs).
    pub any_path: bool,
}

/// The name `--path` takes to let `--target-error` choose the path.
pub const AUTO_PATH: &str = "auto";

pub const DEFAULT_SIZE: (usize, usize) = (512, 512);
pub use crate::image::MAX_SIZE;
pub const DEFAULT_TOLERANCE: f64 = 1e-9;
/// The smallest quadrature tolerance of the reference `volume` model.
pub const MIN_TOLERANCE: f64 = 1e-14;
/// The largest depth cue: beyond it `exp(−C·z)` underflows for any depth a
/// mesh of unit size has.
pub const MAX_DEPTH_CUE: f64 = 1e6;

/// `WxH` as `flag` (`--size`, bench's `--sizes`) takes it.
pub fn parse_size(flag: &str, s: &str) -> Result<(usize, usize)> {
    let bad = || {
        Error::usage(format!(
            "{flag} '{s}': expected WxH, e.g. 512x512 (each 1..={MAX_SIZE})"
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
    /// The scene of an optional scene file and the command line's settings (which
    /// win). A bad value that came from the file is reported as the file's, with
    /// its key and line, not as a flag the user never gave; so is an error found
    /// later, through [`Scene::attribute`].
    pub fn from_file_and_flags(file: Option<&Path>, cli: SceneSettings) -> Result<Scene> {
        let Some(path) = file else {
            return Scene::resolve(cli);
        };
        let origin = SceneFile {
            path: path.to_path_buf(),
            file: SceneSettings::from_file(path)?,
            cli: cli.clone(),
        };
        let merged = origin.file.clone().merge(cli);
        let mut scene = Scene::resolve(merged).map_err(|e| origin.attribute(e))?;
        scene.origin = Some(origin);
        Ok(scene)
    }

    /// An error of rendering this scene, addressed to the scene file where it is
    /// about a setting the file gave (a GPU path's limit on lights, say).
    pub fn attribute(&self, e: Error) -> Error {
        match &self.origin {
            Some(o) => o.attribute(e),
            None => e,
        }
    }
}

/// A range of zero width widened about its value (`None` when it has width):
/// `[c − h, c + h]` with `h = max(|c|, 1)/2`.
pub fn widened(lo: f64, hi: f64) -> Option<(f64, f64)> {
    if hi > lo {
        return None;
    }
    let h = 0.5 * lo.abs().max(1.0);
    Some((lo - h, lo + h))
}

/// The largest component of an isosurface's material colour (a reflectance).
pub const MAX_MATERIAL: f64 = 1.0;
/// The largest component of a light's colour: 16 lights this bright on a white
/// material still fit a 16-bit float framebuffer (65504).
pub const MAX_LIGHT: f64 = 1000.0;

/// An error unless each colour component lies in `[0, max]`.
fn colour_in(flag: &str, of: &str, rgb: [f64; 3], max: f64, why: &str) -> Result<()> {
    match rgb.iter().find(|c| !(0.0..=max).contains(*c)) {
        Some(c) => Err(Error::usage(format!(
            "{flag} {of}: colour component {} must be in [0, {max}] ({why})",
            short(*c)
        ))),
        None => Ok(()),
    }
}

/// An error unless every value is finite (TOML reads `nan` and `inf`).
fn finite(flag: &str, values: &[f64]) -> Result<()> {
    match values.iter().find(|v| !v.is_finite()) {
        Some(v) => Err(Error::usage(format!("{flag}: {v} is not a finite number"))),
        None => Ok(()),
    }
}

impl Scene {
    pub fn resolve(s: SceneSettings) -> Result<Scene> {
        check_finite(&s)?;
        let source = mesh_source(&s)?;
        let model: Model = s.model.as_deref().unwrap_or("emission").parse()?;
        let (path, target) = path_and_target(&s)?;
        let tf = tf_of(&s)?;
        check_tf_range(s.tf_range)?;
        let density = s.density.unwrap_or(1.0);
        if !(0.0..=crate::optics::tf::LIMIT).contains(&density) {
            return Err(Error::usage(format!(
                "--density {}: must be a number in [0, {:e}]",
                short(density),
                crate::optics::tf::LIMIT
            )));
        }
        let (width, height) = match &s.size {
            Some(sz) => parse_size("--size", sz)?,
            None => DEFAULT_SIZE,
        };
        let camera = camera_of(&s)?;
        let isovalues = isovalues_of(&s)?;
        model.require_isovalues(s.isovalues.as_ref().map_or(0, |v| v.len()))?;
        let lights = lights_of(&s)?;
        let tolerance = s.tolerance.unwrap_or(DEFAULT_TOLERANCE);
        if !(MIN_TOLERANCE..=1.0).contains(&tolerance) {
            return Err(Error::usage(format!(
                "--tolerance {}: must be in [{MIN_TOLERANCE:e}, 1] (below it f64 rounding, not the quadrature, decides the error, and the quadrature would not end)",
                short(tolerance)
            )));
        }
        let depth_cue = s.depth_cue.unwrap_or(0.0);
        if !(0.0..=MAX_DEPTH_CUE).contains(&depth_cue) {
            return Err(Error::usage(format!(
                "--depth-cue {}: must be in [0, {MAX_DEPTH_CUE:e}] (per world unit of depth)",
                short(depth_cue)
            )));
        }
        check_output_kinds(s.out.as_deref(), s.raw.as_deref())?;
        let knobs = knobs_of(&s, model)?;
        check_image_memory(width, height, path, &knobs)?;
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
            depth_cue,
            knobs,
            out: s.out.clone(),
            raw: s.raw.clone(),
            origin: None,
            target,
        })
    }

    /// The TF in data values for data of `data_range`, and what a report should
    /// say: presets stretched over the data range (or `--tf-range`); a ParaView
    /// preset (positions in [0, 1]) too, unless the data lie in [0, 1]; explicit
    /// maps rescaled only when `--tf-range` is given. A range of zero width (a
    /// constant field, or `--tf-range C,C`) is widened about its value, so the
    /// mesh shows with the TF's middle at that constant.
    pub fn transfer_function(&self, data_range: [f64; 2]) -> (TransferFunction, Vec<String>) {
        use crate::optics::tf::Stretch;
        let (tf, spec) = &self.tf;
        let mut notes = spec.notes.clone();
        let normalized_data = data_range[0] >= 0.0 && data_range[1] <= 1.0;
        let stretch = match (self.tf_range, spec.stretch) {
            (Some(r), _) => Some((r, "--tf-range")),
            (None, Stretch::Always) => Some((data_range, "the data range")),
            (None, Stretch::IfNormalized) if !normalized_data => {
                notes.push(format!(
                    "the colour map's positions are normalized (all in [0, 1]); rescaled to the data range [{}, {}], as ParaView applies a preset",
                    data_range[0], data_range[1]
                ));
                Some((data_range, "the data range"))
            }
            _ => None,
        };
        let tf = match stretch {
            Some(([lo, hi], what)) => {
                let (lo, hi) = match widened(lo, hi) {
                    Some((a, b)) => {
                        notes.push(format!(
                            "{what} has zero width (the value {lo} everywhere): the transfer function is centred on it, over [{a}, {b}]"
                        ));
                        (a, b)
                    }
                    None => (lo, hi),
                };
                tf.rescaled(lo, hi)
            }
            None => tf.clone(),
        };
        (tf, notes)
    }
}

/// Every number given is finite (each error names its flag).
fn check_finite(s: &SceneSettings) -> Result<()> {
    for (flag, v) in [
        ("--eye", s.eye.map(|a| a.to_vec())),
        ("--target", s.target.map(|a| a.to_vec())),
        ("--up", s.up.map(|a| a.to_vec())),
        ("--view", s.view.map(|a| a.to_vec())),
        ("--ortho-height", s.ortho_height.map(|a| vec![a])),
        ("--fov", s.fov.map(|a| vec![a])),
        ("--tf-range", s.tf_range.map(|a| a.to_vec())),
        ("--clip", s.clip.as_ref().map(|c| c.concat())),
        ("--iso", s.isovalues.as_ref().map(|c| c.concat())),
        ("--light", s.lights.as_ref().map(|c| c.concat())),
    ] {
        finite(flag, v.as_deref().unwrap_or_default())?;
    }
    Ok(())
}

/// The path and what `--target-error` asks: `--path auto` needs a target (it is
/// what chooses the path) and stands for the legacy path until the choice; the
/// target is a relative RMSE in (0, 1], and the reference, exact, has none.
fn path_and_target(s: &SceneSettings) -> Result<(&'static PathKind, Option<Target>)> {
    let any_path = s.path.as_deref() == Some(AUTO_PATH);
    let path = match s.path.as_deref() {
        Some(AUTO_PATH) => &crate::paths::LEGACY,
        given => crate::paths::parse(given.unwrap_or("legacy"))?,
    };
    let Some(error) = s.target_error else {
        if any_path {
            return Err(Error::usage(
                "--path auto: the path is chosen to meet --target-error E; give it (e.g. --target-error 1e-3)",
            ));
        }
        return Ok((path, None));
    };
    let error = target_error(error)?;
    if !path.gpu {
        return Err(Error::usage(format!(
            "--target-error chooses a GPU path's knobs; the {} path is exact (give --path legacy, modern, compute or auto)",
            path.name
        )));
    }
    Ok((path, Some(Target { error, any_path })))
}

/// `--target-error E` checked: a relative RMSE in (0, 1].
pub fn target_error(error: f64) -> Result<f64> {
    if error > 0.0 && error <= 1.0 {
        Ok(error)
    } else {
        Err(Error::usage(format!(
            "--target-error {}: must be a relative RMSE in (0, 1] (e.g. 1e-3)",
            short(error)
        )))
    }
}

/// Where the mesh comes from: a file (with its solution and format) or a synthetic scene.
fn mesh_source(s: &SceneSettings) -> Result<MeshSource> {
    Ok(match (&s.mesh, &s.synthetic) {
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
    })
}

/// The transfer function as given (a spec, or a scene file's list of points).
fn tf_of(s: &SceneSettings) -> Result<(TransferFunction, crate::optics::tf::Spec)> {
    use crate::optics::tf::{Spec, Stretch};
    Ok(match &s.tf {
        None => TransferFunction::parse_spec("cool-to-warm")?,
        Some(TfSetting::Spec(spec)) => TransferFunction::parse_spec(spec)?,
        Some(TfSetting::Points(p)) => (
            TransferFunction::new(
                p.iter()
                    .enumerate()
                    .map(|(i, q)| match q.as_slice() {
                        &[s, r, g, b, a] => Ok((s, [r, g, b, a])),
                        _ => Err(Error::usage(format!(
                            "transfer function: point {} has {} values, expected 5 (s, r, g, b, a)",
                            i + 1,
                            q.len()
                        ))),
                    })
                    .collect::<Result<_>>()?,
            )?,
            Spec {
                stretch: Stretch::Never,
                notes: Vec::new(),
            },
        ),
    })
}

/// `--tf-range` within the TF's limits, MIN ≤ MAX.
fn check_tf_range(range: Option<[f64; 2]>) -> Result<()> {
    if let Some([lo, hi]) = range {
        if lo.abs().max(hi.abs()) > crate::optics::tf::LIMIT {
            return Err(Error::usage(format!(
                "--tf-range {},{}: must lie within ±{:e}",
                short(lo),
                short(hi),
                crate::optics::tf::LIMIT
            )));
        }
        if !(hi >= lo) {
            return Err(Error::usage(format!(
                "--tf-range {},{}: need MIN ≤ MAX",
                short(lo),
                short(hi)
            )));
        }
    }
    Ok(())
}

/// The camera: eye, target and up with a projection, or the framing default (turned by `--view`).
fn camera_of(s: &SceneSettings) -> Result<CameraSetting> {
    Ok(match (s.eye, s.target, s.up) {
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
    })
}

/// The isovalues with their material colours.
fn isovalues_of(s: &SceneSettings) -> Result<Vec<Isovalue>> {
    s.isovalues
        .clone()
        .unwrap_or_default()
        .into_iter()
        .map(|v| {
            colour_in(
                "--iso",
                &short(v[0]),
                [v[1], v[2], v[3]],
                MAX_MATERIAL,
                "a material reflects at most all the light",
            )?;
            Ok(Isovalue {
                value: v[0],
                color: [v[1], v[2], v[3]],
            })
        })
        .collect()
}

/// The lights (one white light up and to the right by default), directions normalized.
fn lights_of(s: &SceneSettings) -> Result<Vec<Light>> {
    let mut lights = Vec::new();
    for l in s
        .lights
        .clone()
        .unwrap_or_else(|| vec![[0.3, 0.5, 1.0, 0.8, 0.8, 0.8]])
    {
        let d = DVec3::new(l[0], l[1], l[2]);
        // Scaled by its largest component first, so that a length past f64's
        // range (1e308 in each) still normalizes.
        let largest = d.abs().max_element();
        if !(largest > 0.0) {
            return Err(Error::usage(format!(
                "--light {},{},{}: the direction must not be zero",
                short(l[0]),
                short(l[1]),
                short(l[2])
            )));
        }
        colour_in(
            "--light",
            &format!("{},{},{}", short(l[0]), short(l[1]), short(l[2])),
            [l[3], l[4], l[5]],
            MAX_LIGHT,
            "brighter lights overflow a 16-bit float framebuffer",
        )?;
        lights.push(Light {
            direction: (d / largest).normalize().to_array(),
            color: [l[3], l[4], l[5]],
        });
    }
    Ok(lights)
}

/// The knobs of settings `s` for `model` (which chooses defaults the user did
/// not set: the isosurface table's size), each checked, its error naming its flag.
fn knobs_of(s: &SceneSettings, model: Model) -> Result<Knobs> {
    use crate::knobs::MAX_CLIP_PLANES;
    let clip = s.clip.clone().unwrap_or_default();
    if clip.len() > MAX_CLIP_PLANES {
        return Err(Error::usage(format!(
            "--clip: at most {MAX_CLIP_PLANES} clip planes, {} given",
            clip.len()
        )));
    }
    if let Some(c) = clip.iter().find(|c| !(c[0].hypot(c[1]).hypot(c[2]) > 0.0)) {
        return Err(Error::usage(format!(
            "--clip {},{},{},{}: the normal A,B,C must not be zero",
            c[0], c[1], c[2], c[3]
        )));
    }
    let mut knobs = Knobs::resolve(|key| s.knob_text(key), model)?;
    knobs.device = s.device.clone();
    knobs.clip = clip;
    Ok(knobs)
}

/// The memory an image of `width × height` takes, checked up front against what
/// this process may still have (on lavapipe the device's memory is the host's):
/// the path's render target and its read-back copy (the framebuffer format's bytes
/// each, a depth buffer, 16 bytes for the compute path's accumulation, counted for
/// every GPU path), the f32 RGBA image and
/// its 8-bit PNG. A size the machine cannot hold is an error naming `--size`, not
/// an abort in the middle of a frame.
fn check_image_memory(width: usize, height: usize, path: &PathKind, knobs: &Knobs) -> Result<()> {
    let target = if path.gpu {
        2 * knobs.framebuffer.bytes_per_texel() + 4 + 16
    } else {
        0
    };
    let per_pixel = (target + 16 + 3) as f64;
    crate::mem::check(
        &format!("--size {width}x{height} ({} path)", path.name),
        per_pixel * width as f64 * height as f64,
    )
}

/// `--out` writes a PNG and `--raw` linear values (`.npy`, or `.exr`): a file
/// named for the other kind would get bytes its name does not promise.
fn check_output_kinds(out: Option<&std::path::Path>, raw: Option<&std::path::Path>) -> Result<()> {
    use crate::image::has_extension;
    if let Some(p) = out.filter(|p| has_extension(p, &["npy", "exr"])) {
        return Err(Error::usage(format!(
            "--out {}: --out writes a PNG (what a person looks at); linear values go to --raw FILE.npy or FILE.exr",
            p.display()
        )));
    }
    if let Some(p) = raw.filter(|p| has_extension(p, &["png", "jpg", "jpeg"])) {
        return Err(Error::usage(format!(
            "--raw {}: --raw writes linear values (.npy, or .exr); the PNG people look at goes to --out FILE.png",
            p.display()
        )));
    }
    Ok(())
}
