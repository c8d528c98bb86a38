//! The extremes suite (`cellproj stability`, docs/stability.md): every case
//! ([`cases::all`]) on every GPU path and every model it names, against the exact
//! reference, each against its model's bar ([`bar`]); a failure retried with the
//! knobs the case names as its fix.

pub mod cases;

pub use cases::{Case, Fix};

use crate::bench::sweep::Setting;
use crate::error::{Error, Result};
use crate::metrics;
use crate::optics::Model;
use crate::render::{self, Session};
use crate::scene::{Scene, SceneSettings};
use crate::scratch::Scratch;
use serde::Serialize;
use std::path::Path;

/// The bar of a model's image against the reference: relative RMSE, or for
/// isosurfaces the share of the surface's pixels covered wrongly.
pub fn bar(model: Model) -> f64 {
    match model.name() {
        "thickness" => 1e-3,
        "volume" => 2e-2,
        _ => 1e-2,
    }
}

/// One path and model of a case.
#[derive(Debug, Clone, Serialize)]
pub struct Cell {
    pub case: String,
    pub model: String,
    pub path: String,
    /// The error against the reference (relative RMSE; for iso the share of the
    /// surface's pixels covered wrongly); `None` where the path refuses the model.
    pub error: Option<f64>,
    pub bar: f64,
    pub pass: bool,
    /// Why the path refused it, or why it could not be measured.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub refused: Option<String>,
    /// A failure's fix: its flags and the error with them.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fix: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fixed_error: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fixed_pass: Option<bool>,
}

impl Cell {
    /// Whether the cell holds: it passes, or its fix does, or its path refuses
    /// the model (as the model's spec says) or the scene (as the path's own
    /// limits do, a usage error saying what to do instead).
    pub fn holds(&self) -> bool {
        self.pass
            || self.fixed_pass == Some(true)
            || (self.refused.is_some() && self.error.is_none())
    }
}

/// The image error of `img` against the reference's `exact` for `model`.
fn error_of(model: Model, img: &crate::image::Image, exact: &crate::image::Image) -> Result<f64> {
    if img.data.iter().any(|p| p.iter().any(|v| !v.is_finite())) {
        return Ok(f64::INFINITY);
    }
    if model.spec().isosurfaces {
        let e = metrics::iso_errors(img, exact, 0.05)?;
        Ok(e.coverage_wrong as f64 / e.covered.max(1) as f64)
    } else {
        Ok(metrics::compare(img, exact, model.spec().channel, 0.05)?.rel_rmse)
    }
}

/// `settings` resolved on `path` with `knobs` applied.
fn scene_on(settings: &SceneSettings, path: &str, knobs: &[(&str, &'static str)]) -> Result<Scene> {
    let mut s = settings.clone();
    s.path = Some(path.into());
    let mut scene = Scene::resolve(s)?;
    for (k, v) in knobs {
        let setting = match *k {
            "path" => Setting::Path(crate::paths::parse(v)?),
            key => Setting::Knob(
                crate::knobs::knob(key).ok_or_else(|| Error::usage(format!("no knob {key}")))?,
                v,
            ),
        };
        setting.apply(&mut scene)?;
    }
    Ok(scene)
}

/// Every path and model of `case`, at `size`² pixels.
pub fn run_case(session: &Session, case: &Case, size: usize) -> Result<Vec<Cell>> {
    let dir = Scratch::new("stability").map_err(|e| Error::io(&std::env::temp_dir(), e))?;
    let base = (case.scene)(dir.path())?;
    let mut cells = Vec::new();
    for &name in case.models {
        let model: Model = name.parse()?;
        let mut s = SceneSettings {
            model: Some(name.into()),
            size: Some(format!("{size}x{size}")),
            ..base.clone()
        };
        if model.spec().isosurfaces {
            let v = case
                .iso
                .expect("a case that renders iso names its isovalue");
            s.isovalues = Some(vec![[v, 0.9, 0.6, 0.3]]);
            s.lights = Some(vec![[0.3, 0.5, 1.0, 0.8, 0.8, 0.8]]);
        }
        let reference = Scene::resolve(SceneSettings {
            path: Some("reference".into()),
            ..s.clone()
        })?;
        let prep = render::prepare(&reference)?;
        let exact = render::render_with(session, &reference, &prep)?.image;
        for path in crate::paths::gpu() {
            let mut cell = Cell {
                case: case.name.into(),
                model: name.into(),
                path: path.name.into(),
                error: None,
                bar: bar(model),
                pass: false,
                refused: model.refusal(path.name).map(String::from),
                fix: None,
                fixed_error: None,
                fixed_pass: None,
            };
            if cell.refused.is_none() {
                let measure = |knobs: &[(&str, &'static str)]| -> Result<f64> {
                    let scene = scene_on(&s, path.name, knobs)?;
                    let out = render::render_with(session, &scene, &prep)?;
                    session.check_validation()?;
                    error_of(model, &out.image, &exact)
                };
                match measure(&[]) {
                    Ok(e) => {
                        cell.error = Some(e);
                        cell.pass = e <= cell.bar;
                    }
                    // The path refuses the scene as designed (the legacy path
                    // under perspective), saying what to do instead.
                    Err(Error::Usage(why)) => cell.refused = Some(why),
                    Err(e) => return Err(e),
                }
                let fix = case.fixes.iter().find(|f| {
                    (f.path == "*" || f.path == path.name) && (f.model == "*" || f.model == name)
                });
                if let (false, Some(f)) = (cell.pass, fix) {
                    let e = measure(f.knobs)?;
                    cell.fix = Some(f.flags());
                    cell.fixed_error = Some(e);
                    cell.fixed_pass = Some(e <= cell.bar);
                }
            }
            cells.push(cell);
        }
    }
    Ok(cells)
}

/// The suite's image size.
pub const SIZE: usize = 64;

/// The suite's cells and what measured them.
#[derive(Debug, Clone, Serialize)]
pub struct Suite {
    pub device: String,
    pub driver: String,
    pub host: crate::host::Host,
    pub cells: Vec<Cell>,
}

/// The cases named (all when `names` is empty), each on every path and model.
pub fn run(names: &[String], mut progress: impl FnMut(usize, usize, &str)) -> Result<Suite> {
    let all = cases::all();
    for n in names {
        if !all.iter().any(|c| c.name == n) {
            let known: Vec<&str> = all.iter().map(|c| c.name).collect();
            return Err(Error::usage(format!(
                "--cases: no case '{n}' (known: {})",
                known.join(", ")
            )));
        }
    }
    let chosen: Vec<&Case> = all
        .iter()
        .filter(|c| names.is_empty() || names.iter().any(|n| n == c.name))
        .collect();
    let session = Session::new(None);
    let mut cells = Vec::new();
    for (i, c) in chosen.iter().enumerate() {
        progress(i, chosen.len(), c.name);
        cells.extend(run_case(&session, c, SIZE)?);
    }
    let info = session.opened().map(|g| g.info.clone());
    Ok(Suite {
        device: info.as_ref().map(|i| i.name.clone()).unwrap_or_default(),
        driver: info.map(|i| i.driver).unwrap_or_default(),
        host: crate::host::Host::this().clone(),
        cells,
    })
}

fn shown(c: &Cell) -> String {
    let mark = |pass: bool| if pass { "✓" } else { "✗" };
    match (c.error, &c.refused) {
        // The refusal's first clause ("the legacy path is orthographic only").
        (None, Some(why)) => {
            let clause = why.split([',', ';', '(']).next().unwrap_or(why).trim();
            format!("refused: {clause}")
        }
        (None, None) => "refused".into(),
        (Some(e), _) => {
            let mut s = format!("{e:.1e} {}", mark(c.pass));
            if let (Some(f), Some(fe), Some(fp)) = (&c.fix, c.fixed_error, c.fixed_pass) {
                s += &format!(" → `{f}`: {fe:.1e} {}", mark(fp));
            }
            s
        }
    }
}

/// The table: a row per case and model, a column per path.
pub fn markdown(suite: &Suite) -> String {
    let cells = &suite.cells;
    let paths: Vec<&str> = crate::paths::gpu().map(|p| p.name).collect();
    let mut s = format!(
        "{SIZE}×{SIZE} pixels against the exact reference; device: {} ({}); host: {}\n\n| case | model | bar | {} |\n|---|---|---|{}\n",
        suite.device,
        suite.driver,
        suite.host.line(),
        paths.join(" | "),
        "---|".repeat(paths.len())
    );
    let mut rows: Vec<(&str, &str)> = Vec::new();
    for c in cells {
        if !rows.contains(&(&c.case, &c.model)) {
            rows.push((&c.case, &c.model));
        }
    }
    for (case, model) in rows {
        let of = |p: &str| {
            cells
                .iter()
                .find(|c| c.case == case && c.model == model && c.path == p)
        };
        let bar = of(paths[0]).map_or(0.0, |c| c.bar);
        let cols: Vec<String> = paths
            .iter()
            .map(|p| of(p).map_or("–".into(), shown))
            .collect();
        s += &format!("| {case} | {model} | {bar:.0e} | {} |\n", cols.join(" | "));
    }
    let held = cells.iter().filter(|c| c.holds()).count();
    s += &format!(
        "\n{held} of {} cells hold (pass, or pass with the fix shown, or the path refuses the model as its spec says).\n",
        cells.len()
    );
    s
}

/// The cases as docs/stability.md describes them.
pub fn case_list() -> String {
    cases::all()
        .iter()
        .map(|c| format!("- `{}`: {} ({})\n", c.name, c.what, c.models.join(", ")))
        .collect()
}

/// Where the generated part of docs/stability.md begins and ends.
pub const BEGIN: &str =
    "<!-- generated by `cellproj stability --update docs/stability.md`: begin -->";
pub const END: &str = "<!-- generated: end -->";

/// `doc` with the text between [`BEGIN`] and [`END`] replaced by `generated`.
pub fn updated(file: &Path, doc: &str, generated: &str) -> Result<String> {
    let (Some(b), Some(e)) = (doc.find(BEGIN), doc.find(END)) else {
        return Err(Error::usage(format!(
            "--update {}: the file has no generated part (lines '{BEGIN}' and '{END}')",
            file.display()
        )));
    };
    if e < b {
        return Err(Error::usage(format!(
            "--update {}: its end marker comes before its begin",
            file.display()
        )));
    }
    Ok(format!(
        "{}{BEGIN}\n\n{generated}\n{}",
        &doc[..b],
        &doc[e..]
    ))
}
