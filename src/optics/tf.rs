//! Transfer functions: `TF(s) = (r, g, b, a)`, piecewise linear between control
//! points in data values, constant beyond the ends. Presets are defined on [0, 1]
//! and stretched over the scalar's range (or `--tf-range`).

use crate::error::{short, Error, Location, Result};
use std::path::Path;

#[derive(Debug, Clone, PartialEq)]
pub struct TransferFunction {
    /// Sorted by `s`; at least one point.
    pub points: Vec<(f64, [f64; 4])>,
}

/// The largest magnitude of a TF position or value (and of a data value, see
/// `mesh::MAX_COORDINATE`): beyond it the GPU paths' f32 overflows.
pub const LIMIT: f64 = 1e30;

/// How a parsed TF meets the data: stretched over the data range (named presets
/// on [0, 1]), stretched only when its positions are normalized and the data are
/// not (a ParaView preset, as ParaView applies one), or taken as data values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stretch {
    Always,
    IfNormalized,
    Never,
}

/// A parsed `--tf`: how it meets the data, and what a report should say.
#[derive(Debug, Clone, PartialEq)]
pub struct Spec {
    pub stretch: Stretch,
    pub notes: Vec<String>,
}

impl Spec {
    fn plain(stretch: Stretch) -> Spec {
        Spec {
            stretch,
            notes: Vec::new(),
        }
    }
}

pub const PRESETS: &str = "gray, cool-to-warm, viridis, unit";

impl TransferFunction {
    pub fn new(mut points: Vec<(f64, [f64; 4])>) -> Result<Self> {
        if points.is_empty() {
            return Err(Error::usage("transfer function has no points"));
        }
        for (s, c) in &points {
            if !s.is_finite() || c.iter().any(|v| !v.is_finite()) {
                return Err(Error::usage(format!(
                    "transfer function point at s = {} is not finite",
                    short(*s)
                )));
            }
            if s.abs() > LIMIT || c.iter().any(|v| v.abs() > LIMIT) {
                return Err(Error::usage(format!(
                    "transfer function point at s = {}: values beyond ±{LIMIT:e} overflow the GPU paths' f32",
                    short(*s)
                )));
            }
            if c[3] < 0.0 {
                return Err(Error::usage(format!(
                    "transfer function point at s = {}: opacity {} is negative (an opacity has no meaning below 0)",
                    short(*s),
                    short(c[3])
                )));
            }
        }
        points.sort_by(|a, b| a.0.total_cmp(&b.0));
        Ok(TransferFunction { points })
    }

    /// A named preset, on [0, 1].
    pub fn preset(name: &str) -> Option<Self> {
        let pts: Vec<(f64, [f64; 4])> = match name {
            "gray" => vec![(0.0, [0.0, 0.0, 0.0, 0.0]), (1.0, [1.0, 1.0, 1.0, 1.0])],
            "unit" => vec![(0.0, [1.0; 4])],
            "cool-to-warm" => vec![
                (0.0, [0.230, 0.299, 0.754, 0.0]),
                (0.5, [0.865, 0.865, 0.865, 0.5]),
                (1.0, [0.706, 0.016, 0.150, 1.0]),
            ],
            "viridis" => vec![
                (0.0, [0.267, 0.005, 0.329, 0.0]),
                (0.25, [0.229, 0.322, 0.546, 0.25]),
                (0.5, [0.128, 0.567, 0.551, 0.5]),
                (0.75, [0.369, 0.789, 0.383, 0.75]),
                (1.0, [0.993, 0.906, 0.144, 1.0]),
            ],
            _ => return None,
        };
        Some(TransferFunction { points: pts })
    }

    /// Parses `--tf SPEC`: a preset name, inline points `"s,r,g,b,a;…"`, or a
    /// path to a ParaView colour-map JSON (`FILE.json:NAME` picks a preset of a
    /// file holding several, as ParaView's `ColorMaps.json`). Returns the TF and
    /// how it meets the data.
    pub fn parse_spec(spec: &str) -> Result<(Self, Spec)> {
        if let Some(tf) = Self::preset(spec) {
            return Ok((tf, Spec::plain(Stretch::Always)));
        }
        if spec.contains(',') && !Path::new(spec).exists() {
            let mut pts = Vec::new();
            for (k, p) in spec.split(';').filter(|p| !p.trim().is_empty()).enumerate() {
                let v: Vec<f64> = p
                    .split(',')
                    .map(|x| x.trim().parse::<f64>())
                    .collect::<std::result::Result<_, _>>()
                    .map_err(|_| {
                        Error::usage(format!("--tf point {k} '{p}': expected s,r,g,b,a numbers"))
                    })?;
                if v.len() != 5 {
                    return Err(Error::usage(format!(
                        "--tf point {k} '{p}': expected 5 numbers s,r,g,b,a, got {}",
                        v.len()
                    )));
                }
                pts.push((v[0], [v[1], v[2], v[3], v[4]]));
            }
            return Ok((Self::new(pts)?, Spec::plain(Stretch::Never)));
        }
        let path = Path::new(spec);
        if path.exists() {
            return Self::from_paraview(path, None);
        }
        if let Some((file, name)) = spec.rsplit_once(':') {
            if Path::new(file).exists() {
                return Self::from_paraview(Path::new(file), Some(name));
            }
        }
        Err(Error::usage(format!(
            "--tf '{spec}': not a preset ({PRESETS}), inline points or an existing file"
        )))
    }

    /// A ParaView colour-map JSON: `RGBPoints` `[x, r, g, b, …]` and optional
    /// opacity `Points` `[x, a, 0.5, 0, …]`. The file may hold one map or a list
    /// of presets (`name` picks one by its `Name`, else the first). A map whose
    /// positions all lie in [0, 1] is a preset: it is stretched over the data
    /// range when the data are not in [0, 1] (as ParaView applies presets); one
    /// without opacity points gets ParaView's default ramp, 0 to 1 over the map.
    pub fn from_paraview(path: &Path, name: Option<&str>) -> Result<(Self, Spec)> {
        let text = crate::mesh::cursor::read_text(path)?;
        let v: serde_json::Value = serde_json::from_str(&text)
            .map_err(|e| Error::input(path, Location::Line(e.line()), format!("JSON: {e}")))?;
        let file = path
            .file_name()
            .and_then(|f| f.to_str())
            .unwrap_or("the map");
        let mut notes = Vec::new();
        let map = choose_preset(&v, name, path, file, &mut notes)?;
        let rgb = numbers_at(&map, "RGBPoints", path)?.ok_or_else(|| {
            Error::input(
                path,
                Location::Whole,
                "no 'RGBPoints' (is it a ParaView colour map?)",
            )
        })?;
        if rgb.len() < 4 || rgb.len() % 4 != 0 {
            return Err(Error::input(
                path,
                Location::Whole,
                format!(
                    "'RGBPoints' has {} numbers, expected groups of 4",
                    rgb.len()
                ),
            ));
        }
        let opacity = numbers_at(&map, "Points", path)?;
        if let Some(o) = &opacity {
            if o.len() < 4 || o.len() % 4 != 0 {
                return Err(Error::input(
                    path,
                    Location::Whole,
                    format!("'Points' has {} numbers, expected groups of 4", o.len()),
                ));
            }
        }
        refuse_decreasing(path, &rgb, opacity.as_ref())?;
        // Each channel's points, built once: evaluating them is a binary search, so
        // the map is read in O(points · log points).
        let rgb_points: Vec<(f64, [f64; 4])> = rgb
            .chunks(4)
            .map(|c| (c[0], [c[1], c[2], c[3], 0.0]))
            .collect();
        let alpha_points: Option<Vec<(f64, [f64; 4])>> = opacity
            .as_ref()
            .map(|o| o.chunks(4).map(|c| (c[0], [c[1], 0.0, 0.0, 0.0])).collect());
        let colour = |s: f64| -> [f64; 3] {
            let c = eval_points(&rgb_points, s);
            [c[0], c[1], c[2]]
        };
        // ParaView's default opacity when a map has none: a ramp from 0 to 1
        // over the map's positions.
        let (x0, x1) = rgb
            .chunks(4)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), c| {
                (a.min(c[0]), b.max(c[0]))
            });
        let alpha = |s: f64| -> f64 {
            match &alpha_points {
                Some(pts) => eval_points(pts, s)[0],
                None if x1 > x0 => ((s - x0) / (x1 - x0)).clamp(0.0, 1.0),
                None => 1.0,
            }
        };
        if opacity.is_none() {
            notes.push(format!(
                "{file} has no opacity 'Points': opacity is ParaView's default ramp, 0 to 1 over the map"
            ));
        }
        // Union of both sets of positions keeps the map exactly piecewise linear
        // in each channel (colour and opacity are each linear between them).
        let mut xs: Vec<f64> = rgb.chunks(4).map(|c| c[0]).collect();
        if let Some(o) = &opacity {
            xs.extend(o.chunks(4).map(|c| c[0]));
        }
        xs.sort_by(f64::total_cmp);
        xs.dedup();
        let pts = xs
            .iter()
            .map(|&s| {
                let c = colour(s);
                (s, [c[0], c[1], c[2], alpha(s)])
            })
            .collect();
        let normalized = xs.iter().all(|&x| (0.0..=1.0).contains(&x));
        let tf = Self::new(pts).map_err(|e| Error::input(path, Location::Whole, e.to_string()))?;
        let stretch = if normalized {
            Stretch::IfNormalized
        } else {
            Stretch::Never
        };
        Ok((tf, Spec { stretch, notes }))
    }

    /// Maps the TF's own span `[first, last]` linearly onto `[lo, hi]`.
    pub fn rescaled(&self, lo: f64, hi: f64) -> Self {
        let a = self.points[0].0;
        let b = self.points[self.points.len() - 1].0;
        let span = b - a;
        let points = self
            .points
            .iter()
            .map(|&(s, c)| {
                (
                    if span > 0.0 {
                        lo + (s - a) / span * (hi - lo)
                    } else {
                        lo
                    },
                    c,
                )
            })
            .collect();
        TransferFunction { points }
    }

    pub fn eval(&self, s: f64) -> [f64; 4] {
        eval_points(&self.points, s)
    }

    /// Control-point positions strictly between `lo` and `hi`, found by binary
    /// search (a map of 100,000 points costs a segment only the knots it crosses).
    pub fn knots_between(&self, lo: f64, hi: f64) -> impl Iterator<Item = f64> + '_ {
        let first = self.points.partition_point(|p| p.0 <= lo);
        let last = self.points.partition_point(|p| p.0 < hi).max(first);
        self.points[first..last].iter().map(|p| p.0)
    }

    /// The largest emission density of the TF per unit of density `k`: the
    /// largest of `a·max(r, g, b)` and `a` over its points (it is piecewise
    /// linear, so its knots bound it).
    pub fn peak_emission(&self) -> f64 {
        self.points
            .iter()
            .map(|p| (p.1[3] * p.1[0].max(p.1[1]).max(p.1[2])).max(p.1[3]))
            .fold(0.0, f64::max)
    }

    pub fn max_alpha(&self) -> f64 {
        self.points.iter().map(|p| p.1[3]).fold(0.0, f64::max)
    }
}

fn eval_points(p: &[(f64, [f64; 4])], s: f64) -> [f64; 4] {
    if s <= p[0].0 {
        return p[0].1;
    }
    let last = p[p.len() - 1];
    if s >= last.0 {
        return last.1;
    }
    // Between two knots (clamped: a NaN `s` must not index outside).
    let k = p.partition_point(|q| q.0 <= s).clamp(1, p.len() - 1);
    let (s0, c0) = p[k - 1];
    let (s1, c1) = p[k];
    let t = if s1 > s0 { (s - s0) / (s1 - s0) } else { 0.0 };
    std::array::from_fn(|i| c0[i] + t * (c1[i] - c0[i]))
}

/// The preset of a ParaView JSON file: the one named `name`, else the first
/// (with a note when the file holds several).
fn choose_preset(
    v: &serde_json::Value,
    name: Option<&str>,
    path: &Path,
    file: &str,
    notes: &mut Vec<String>,
) -> Result<serde_json::Value> {
    let name_of = |m: &serde_json::Value| {
        m.get("Name")
            .and_then(|n| n.as_str())
            .unwrap_or("(unnamed)")
            .to_string()
    };
    Ok(match (v, name) {
        (serde_json::Value::Array(a), Some(want)) => a
            .iter()
            .find(|m| name_of(m) == want)
            .cloned()
            .ok_or_else(|| {
                let names: Vec<String> = a.iter().map(name_of).collect();
                Error::input(
                    path,
                    Location::Whole,
                    format!(
                        "no preset named '{want}'; the file has: {}",
                        names.join(", ")
                    ),
                )
            })?,
        (serde_json::Value::Array(a), None) => {
            let m = a.first().cloned().unwrap_or(serde_json::Value::Null);
            if a.len() > 1 {
                notes.push(format!(
                    "{file} holds {} presets; took the first, '{}' (choose one with --tf {file}:NAME)",
                    a.len(),
                    name_of(&m)
                ));
            }
            m
        }
        (other, Some(want)) if name_of(other) != want => {
            return Err(Error::input(
                path,
                Location::Whole,
                format!("no preset named '{want}'; the file has: {}", name_of(other)),
            ))
        }
        (other, _) => other.clone(),
    })
}

/// The numbers of `key` in a preset, if it has them.
fn numbers_at(map: &serde_json::Value, key: &str, path: &Path) -> Result<Option<Vec<f64>>> {
    match map.get(key) {
        None => Ok(None),
        Some(serde_json::Value::Array(a)) => a
            .iter()
            .map(|x| {
                x.as_f64().ok_or_else(|| {
                    Error::input(path, Location::Whole, format!("'{key}' holds a non-number"))
                })
            })
            .collect::<Result<Vec<f64>>>()
            .map(Some),
        Some(_) => Err(Error::input(
            path,
            Location::Whole,
            format!("'{key}' is not an array"),
        )),
    }
}

/// ParaView requires increasing positions; a map out of order is refused at
/// the first point that goes back, rather than drawn as some other map.
fn refuse_decreasing(path: &Path, rgb: &[f64], opacity: Option<&Vec<f64>>) -> Result<()> {
    for (key, values) in [
        ("RGBPoints", Some(rgb)),
        ("Points", opacity.map(|o| o.as_slice())),
    ] {
        let Some(values) = values else { continue };
        if let Some(k) = (1..values.len() / 4).find(|&k| values[4 * k] < values[4 * (k - 1)]) {
            return Err(Error::input(
                path,
                Location::Whole,
                format!(
                    "'{key}' point {} at x = {} comes before the previous point's x = {} (positions must not decrease)",
                    k + 1,
                    short(values[4 * k]),
                    short(values[4 * (k - 1)])
                ),
            ));
        }
    }
    Ok(())
}
