//! The settings of a scene, declared once (`settings!`): each is a scene-file
//! key, a `render` flag and a merge line. Scene files (TOML) and the flags that
//! override them; the parsers of the flags' shapes.

use crate::error::{Error, Location, Result};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// A TF in a scene file: a spec string (as `--tf`) or a list of `[s, r, g, b, a]`
/// (each row's length is checked when the scene is resolved).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum TfSetting {
    Spec(String),
    Points(Vec<Vec<f64>>),
}

/// A scene file's fixed-length numeric arrays (`eye = [x, y, z]`, `clip = [[a, b, c, d], …]`),
/// read whole: serde's own arrays stop after N values and drop the rest silently, so a
/// row longer than its shape is refused like a shorter one.
mod shape {
    use serde::de::{Deserialize, Deserializer, Error};

    fn exact<E: Error, const N: usize>(v: Vec<f64>, row: Option<usize>) -> Result<[f64; N], E> {
        <[f64; N]>::try_from(v.as_slice()).map_err(|_| {
            let expected = format!("an array of length {N}");
            match row {
                None => E::invalid_length(v.len(), &expected.as_str()),
                Some(i) => E::custom(format!(
                    "row {}: invalid length {}, expected {expected}",
                    i + 1,
                    v.len()
                )),
            }
        })
    }

    /// `[f64; N]`, exactly N values.
    pub fn array<'de, D: Deserializer<'de>, const N: usize>(
        d: D,
    ) -> Result<Option<[f64; N]>, D::Error> {
        exact(Vec::<f64>::deserialize(d)?, None).map(Some)
    }

    /// Rows of `[f64; N]`, each exactly N values.
    pub fn rows<'de, D: Deserializer<'de>, const N: usize>(
        d: D,
    ) -> Result<Option<Vec<[f64; N]>>, D::Error> {
        Vec::<Vec<f64>>::deserialize(d)?
            .into_iter()
            .enumerate()
            .map(|(i, r)| exact(r, Some(i)))
            .collect::<Result<Vec<_>, _>>()
            .map(Some)
    }
}

fn numbers<const N: usize>(s: &str) -> std::result::Result<[f64; N], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| format!("'{s}': expected {N} comma-separated numbers"))?;
    if v.len() != N || v.iter().any(|x| !x.is_finite()) {
        return Err(format!(
            "'{s}': expected {N} comma-separated finite numbers"
        ));
    }
    let mut a = [0.0; N];
    a.copy_from_slice(&v);
    Ok(a)
}
pub fn parse2(s: &str) -> std::result::Result<[f64; 2], String> {
    numbers::<2>(s)
}
pub fn parse3(s: &str) -> std::result::Result<[f64; 3], String> {
    numbers::<3>(s)
}
pub fn parse4(s: &str) -> std::result::Result<[f64; 4], String> {
    numbers::<4>(s)
}
fn parse_tf(s: &str) -> std::result::Result<TfSetting, String> {
    Ok(TfSetting::Spec(s.to_string()))
}
/// `V[:R,G,B]`: an isovalue and its material colour (white when omitted).
pub fn parse_iso(s: &str) -> std::result::Result<[f64; 4], String> {
    let (v, c) = s.split_once(':').unwrap_or((s, "1,1,1"));
    let [v] = numbers::<1>(v)?;
    let [r, g, b] = numbers::<3>(c)?;
    Ok([v, r, g, b])
}
/// `DX,DY,DZ[:R,G,B]`: a light's direction and diffuse colour (white when omitted).
pub fn parse_light(s: &str) -> std::result::Result<[f64; 6], String> {
    let (d, c) = s.split_once(':').unwrap_or((s, "1,1,1"));
    let [x, y, z] = numbers::<3>(d)?;
    let [r, g, b] = numbers::<3>(c)?;
    Ok([x, y, z, r, g, b])
}

/// Declares [`SceneSettings`] from one list of settings: each is a field of the
/// scene file (TOML, snake_case), a flag of `cellproj render` (clap, kebab-case)
/// and a line of the merge, so the list is kept in exactly one place. The
/// `knobs` section holds the paths' knobs: each flag's help, default and check
/// are its entry in [`crate::knobs::KNOBS`] (a test holds the two lists equal),
/// and [`KnobFlags`] gives the same flags to `bench` and `sweep`.
macro_rules! settings {
    (
        scene { $( $(#[$m:meta])* $f:ident : $t:ty ),* $(,)? }
        knobs { $( $(#[$km:meta])* $k:ident : $kt:ty ),* $(,)? }
    ) => {
        /// Every setting a scene can hold; `None` = not given. The scene file and
        /// the command line fill the same struct; [`SceneSettings::merge`] lets the
        /// command line win.
        #[derive(Debug, Clone, Default, Deserialize, PartialEq, clap::Args)]
        #[serde(deny_unknown_fields, rename_all = "snake_case")]
        pub struct SceneSettings {
            $( $(#[$m])* pub $f: $t, )*
            $( #[arg(long, help = crate::knobs::about(stringify!($k)))] $(#[$km])* pub $k: $kt, )*
        }
        /// The knobs' flags alone (`bench` and `sweep` take them for every scene).
        #[derive(Debug, Clone, Default, PartialEq, clap::Args)]
        pub struct KnobFlags {
            $( #[arg(long, help = crate::knobs::about(stringify!($k)))] $(#[$km])* pub $k: $kt, )*
        }
        impl SceneSettings {
            /// The scene-file keys of the knobs' section, in its order.
            pub const KNOB_KEYS: &'static [&'static str] = &[$(stringify!($k)),*];
            fn take_given(&mut self, over: SceneSettings) {
                $( if over.$f.is_some() { self.$f = over.$f; } )*
                $( if over.$k.is_some() { self.$k = over.$k; } )*
            }
            /// Whether the setting of scene-file key `key` is given.
            pub fn given(&self, key: &str) -> bool {
                match key {
                    $( stringify!($f) => self.$f.is_some(), )*
                    $( stringify!($k) => self.$k.is_some(), )*
                    _ => false,
                }
            }
            /// The given value of knob `key`, as its flag would take it.
            pub fn knob_text(&self, key: &str) -> Option<String> {
                match key {
                    $( stringify!($k) => self.$k.as_ref().map(|v| v.to_string()), )*
                    _ => None,
                }
            }
            /// `self` with every knob `flags` gives.
            pub fn with_knobs(mut self, flags: &KnobFlags) -> SceneSettings {
                $( if flags.$k.is_some() { self.$k = flags.$k.clone(); } )*
                self
            }
        }
    };
}

settings! {
scene {
    /// Mesh file (.vtk, .vtu, .msh, .node/.ele, PLOT3D grid).
    #[serde(alias = "file")]
    #[arg(long)]
    mesh: Option<PathBuf>,
    /// PLOT3D solution file.
    #[arg(long)]
    solution: Option<PathBuf>,
    /// Mesh format (vtk, vtu, pvtu, plot3d, msh, tetgen).
    #[arg(long)]
    format: Option<String>,
    /// Synthetic scene: cube[:N], sphere[:N], orbital[:N].
    #[arg(long)]
    synthetic: Option<String>,
    /// Point scalar to render (default: the mesh's first).
    #[arg(long)]
    scalar: Option<String>,
    /// Optical model: thickness, emission, absorption, mip, volume, iso.
    #[arg(long)]
    model: Option<String>,
    /// legacy | modern | compute | reference, or auto (the path chosen by --target-error).
    #[arg(long)]
    path: Option<String>,
    /// The cheapest configuration of the path's knobs predicted to meet this relative
    /// RMSE against the exact image (e.g. 1e-3; in (0, 1]); with --path auto, the path too.
    #[arg(long, allow_hyphen_values = true)]
    target_error: Option<f64>,
    /// Transfer function: preset (gray, cool-to-warm, viridis, unit), ParaView JSON, or "s,r,g,b,a;…".
    #[arg(long, allow_hyphen_values = true, value_parser = parse_tf)]
    tf: Option<TfSetting>,
    /// Rescale the TF to MIN,MAX.
    #[arg(long, allow_hyphen_values = true, value_parser = parse2)]
    #[serde(default, deserialize_with = "shape::array")]
    tf_range: Option<[f64; 2]>,
    /// Density scale k.
    #[arg(long, allow_hyphen_values = true)]
    density: Option<f64>,
    /// Image size WxH.
    #[arg(long)]
    size: Option<String>,
    #[arg(long, allow_hyphen_values = true, value_parser = parse3)]
    #[serde(default, deserialize_with = "shape::array")]
    eye: Option<[f64; 3]>,
    #[arg(long, allow_hyphen_values = true, value_parser = parse3)]
    #[serde(default, deserialize_with = "shape::array")]
    target: Option<[f64; 3]>,
    #[arg(long, allow_hyphen_values = true, value_parser = parse3)]
    #[serde(default, deserialize_with = "shape::array")]
    up: Option<[f64; 3]>,
    /// Orthographic image height (world units).
    #[arg(long, allow_hyphen_values = true)]
    ortho_height: Option<f64>,
    /// Perspective vertical field of view (degrees).
    #[arg(long, allow_hyphen_values = true)]
    fov: Option<f64>,
    /// Default camera turned by AZ,EL degrees.
    #[arg(long, allow_hyphen_values = true, value_parser = parse2)]
    #[serde(default, deserialize_with = "shape::array")]
    view: Option<[f64; 2]>,
    /// Vulkan device whose name contains this text.
    #[arg(long)]
    device: Option<String>,
    /// Clip plane A,B,C,D keeping A·x+B·y+C·z+D ≥ 0 (repeatable).
    #[arg(long, allow_hyphen_values = true, value_parser = parse4)]
    #[serde(default, deserialize_with = "shape::rows")]
    clip: Option<Vec<[f64; 4]>>,
    /// Isovalue V[:R,G,B] in data units with its material colour (repeatable).
    #[serde(alias = "iso")]
    #[arg(long = "iso", allow_hyphen_values = true, value_parser = parse_iso)]
    #[serde(default, deserialize_with = "shape::rows")]
    isovalues: Option<Vec<[f64; 4]>>,
    /// Directional light DX,DY,DZ[:R,G,B] towards which the vector points (repeatable).
    #[serde(alias = "light")]
    #[arg(long = "light", allow_hyphen_values = true, value_parser = parse_light)]
    #[serde(default, deserialize_with = "shape::rows")]
    lights: Option<Vec<[f64; 6]>>,
    /// Depth cueing: weight every contribution by exp(−C·z), z the distance from the eye.
    #[arg(long, allow_hyphen_values = true)]
    depth_cue: Option<f64>,
    /// Reference: quadrature tolerance of the volume model.
    #[arg(long, allow_hyphen_values = true)]
    tolerance: Option<f64>,
    /// Write the image people look at.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write the linear values (.npy, <f4, (H, W, 4)).
    #[arg(long)]
    raw: Option<PathBuf>,
}
knobs {
    #[arg(num_args = 0..=1, require_equals = true, default_missing_value = "true")]
    faithful: Option<bool>,
    min_texture: Option<u32>,
    min_format: Option<String>,
    min_filter: Option<String>,
    table: Option<u32>,
    table_format: Option<String>,
    framebuffer: Option<String>,
    vertex_format: Option<String>,
    edge_fix: Option<String>,
    #[arg(allow_hyphen_values = true)]
    big_value: Option<f64>,
    component_select: Option<String>,
    integration: Option<String>,
    #[arg(allow_hyphen_values = true)]
    iso_thicken: Option<f64>,
    sort: Option<String>,
    sort_device: Option<String>,
    accumulate: Option<String>,
    segment: Option<String>,
    split_profile: Option<String>,
    compute_max_px: Option<u32>,
    large_tets: Option<String>,
    hull_corners: Option<String>,
    cell_reads: Option<String>,
}
}

impl SceneSettings {
    pub fn from_file(path: &Path) -> Result<SceneSettings> {
        let text = crate::mesh::cursor::read_text(path)?;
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
        self.take_given(over);
        self
    }
}

/// The scene-file key an error of [`Scene::resolve`] is about: its flag
/// (`--min-texture` → `min_texture`, `--iso` → `isovalues`) or its subject.
fn key_of(message: &str) -> Option<String> {
    if let Some(flag) = message.strip_prefix("--") {
        let name: String = flag
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '-')
            .collect();
        return Some(match name.as_str() {
            "iso" => "isovalues".into(),
            "light" => "lights".into(),
            n => n.replace('-', "_"),
        });
    }
    let subjects = [
        ("transfer function", "tf"),
        ("unknown path", "path"),
        ("unknown model", "model"),
        ("unknown mesh format", "format"),
        ("camera:", "eye"),
        ("give either a mesh file", "mesh"),
    ];
    subjects
        .iter()
        .find(|(p, _)| message.starts_with(p))
        .map(|(_, k)| k.to_string())
}

/// Where a scene's settings came from, when a scene file gave some: an error about a
/// setting the file gave (and the command line did not) names the file, its key and
/// line, not a flag the user never typed.
#[derive(Debug, Clone)]
pub struct SceneFile {
    pub path: PathBuf,
    pub(crate) file: SceneSettings,
    pub(crate) cli: SceneSettings,
}

impl SceneFile {
    /// `e` re-addressed to the file where it is about a setting only the file gave.
    pub fn attribute(&self, e: Error) -> Error {
        let Error::Usage(m) = e else {
            return e;
        };
        // The first setting the message names that only the file gave ("--eye,
        // --target and --up go together" is the file's when it gave `up` alone).
        let only_file = |k: &String| self.file.given(k) && !self.cli.given(k);
        let key = key_of(&m).filter(only_file).or_else(|| {
            m.match_indices("--")
                .filter_map(|(i, _)| key_of(&m[i..]))
                .find(only_file)
        });
        match key {
            Some(key) => {
                let text = crate::mesh::cursor::read_text(&self.path).unwrap_or_default();
                let line = text
                    .lines()
                    .position(|l| l.trim_start().starts_with(&key))
                    .map(|i| i + 1)
                    .unwrap_or(0);
                // The flag the user never gave is replaced by the file's key.
                let said = match m
                    .strip_prefix("--")
                    .filter(|_| key_of(&m) == Some(key.clone()))
                {
                    Some(rest) => {
                        let flag_len = rest
                            .find(|c: char| !(c.is_ascii_alphanumeric() || c == '-'))
                            .unwrap_or(rest.len());
                        format!("{key}{}", &rest[flag_len..])
                    }
                    None => format!("{key}: {m}"),
                };
                Error::input(&self.path, Location::Line(line), said)
            }
            _ => Error::Usage(m),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::knobs::KNOBS;
    use clap::Args;

    #[test]
    fn the_knobs_section_is_the_knob_table_and_each_flag_prints_its_help() {
        let keys: Vec<&str> = KNOBS.iter().map(|k| k.key).collect();
        assert_eq!(SceneSettings::KNOB_KEYS, keys.as_slice());
        for (name, cmd) in [
            (
                "render",
                SceneSettings::augment_args(clap::Command::new("render")),
            ),
            (
                "bench",
                KnobFlags::augment_args(clap::Command::new("bench")),
            ),
        ] {
            for spec in &KNOBS {
                let flag = spec.flag();
                let arg = cmd
                    .get_arguments()
                    .find(|a| a.get_long() == Some(&flag[2..]))
                    .unwrap_or_else(|| panic!("{name} has no {flag}"));
                assert_eq!(
                    arg.get_help().map(|h| h.to_string()),
                    Some(spec.about.to_string())
                );
            }
        }
        // A given knob reads back as its flag would take it.
        let s = SceneSettings {
            table: Some(64),
            faithful: Some(true),
            iso_thicken: Some(0.25),
            ..Default::default()
        };
        assert_eq!(s.knob_text("table").as_deref(), Some("64"));
        assert_eq!(s.knob_text("faithful").as_deref(), Some("true"));
        assert_eq!(s.knob_text("iso_thicken").as_deref(), Some("0.25"));
        assert_eq!(s.knob_text("min_texture"), None);
        let flags = KnobFlags {
            sort: Some("none".into()),
            ..Default::default()
        };
        assert_eq!(
            SceneSettings::default().with_knobs(&flags).sort.as_deref(),
            Some("none")
        );
    }
}
