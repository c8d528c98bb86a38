//! `cellproj sweep`: a grid over the speed/accuracy knobs for one scene, each
//! configuration timed and compared with the exact reference.

use super::{pareto, stats, table};
use crate::error::Result;
use crate::knobs::{knob, KnobSpec};
use crate::metrics;
use crate::paths::PathKind;
use crate::render::{self, Session};
use crate::scene::Scene;
use serde::Serialize;

/// One setting of a configuration: the path, or a knob of [`crate::knobs::KNOBS`]
/// with one of its values.
#[derive(Debug, Clone, PartialEq)]
pub enum Setting {
    Path(&'static PathKind),
    Knob(&'static KnobSpec, &'static str),
}

impl Setting {
    /// The flag (without its dashes) and value a user would give.
    pub fn flag(&self) -> (String, String) {
        match self {
            Setting::Path(p) => ("path".into(), p.name.into()),
            Setting::Knob(k, v) if k.switch && *v == "true" => {
                (k.flag()[2..].into(), String::new())
            }
            Setting::Knob(k, v) => (k.flag()[2..].into(), v.to_string()),
        }
    }
    /// Sets it on a scene (a knob's value checked as a given flag's is).
    pub fn apply(&self, s: &mut Scene) -> Result<()> {
        match self {
            Setting::Path(p) => s.path = p,
            Setting::Knob(k, v) => k.set(&mut s.knobs, Some(v), s.model)?,
        }
        Ok(())
    }
}

/// One configuration: settings applied on top of the base scene.
#[derive(Debug, Clone, PartialEq)]
pub struct Config {
    pub label: String,
    pub knobs: Vec<Setting>,
}

impl Config {
    /// The configuration as flags (`--min-texture 16 …`).
    pub fn flags(&self) -> String {
        self.knobs
            .iter()
            .map(|k| match k.flag() {
                (f, v) if v.is_empty() => format!("--{f}"),
                (f, v) => format!("--{f} {v}"),
            })
            .collect::<Vec<_>>()
            .join(" ")
    }
    /// `base` with every setting applied.
    pub fn apply(&self, base: &Scene) -> Result<Scene> {
        let mut scene = base.clone();
        for k in &self.knobs {
            k.apply(&mut scene)?;
        }
        Ok(scene)
    }
}

/// The knob of `key` (a grid names declared knobs only: a test builds every grid).
fn spec(key: &str) -> &'static KnobSpec {
    knob(key).unwrap_or_else(|| panic!("the sweep names an undeclared knob {key}"))
}

/// Knob `key` at `value` (one of its declared values: a test builds every grid).
fn set(key: &str, value: &'static str) -> Setting {
    Setting::Knob(spec(key), value)
}

/// Knob `key` at each of its sweep values.
fn each(key: &str) -> impl Iterator<Item = Setting> {
    let k = spec(key);
    k.sweep.iter().map(move |v| Setting::Knob(k, v))
}

/// The configuration of `path` with `settings`.
fn config(path: &'static PathKind, label: String, settings: Vec<Setting>) -> Config {
    let mut knobs = vec![Setting::Path(path)];
    knobs.extend(settings);
    Config { label, knobs }
}

/// A label for `path` with `settings`, as the flags read after `infix`
/// (`legacy table 64`, `legacy mpvo table 64`).
fn label_of(path: &PathKind, infix: &str, settings: &[Setting]) -> String {
    let mut s = format!("{}{infix}", path.name);
    for x in settings {
        match x.flag() {
            (f, v) if v.is_empty() => s += &format!(" {f}"),
            (f, v) => s += &format!(" {f} {v}"),
        }
    }
    s
}

/// The grid for a model: isosurfaces and sorted volume have their own.
pub fn grid_for(model: crate::optics::Model) -> Vec<Config> {
    if model.spec().isosurfaces {
        iso_grid()
    } else if model.needs_order() {
        volume_grid(model)
    } else {
        grid()
    }
}

/// The sorted-volume grid: each sort on each path that draws in visibility order,
/// then, with MPVO, each of the 3D table's sweep resolutions and (legacy) the
/// minimum texture's but the default (the sort's row has it).
pub fn volume_grid(model: crate::optics::Model) -> Vec<Config> {
    let defaults = crate::knobs::Knobs::resolve(|_| None, model).expect("the defaults hold");
    let not_default = |s: &Setting| match s {
        Setting::Knob(k, v) => k.now(&defaults, false) != *v,
        Setting::Path(_) => true,
    };
    let mut out = Vec::new();
    let sorted: Vec<_> = crate::paths::gpu()
        .filter(|p| model.refusal(p.name).is_none())
        .collect();
    for &p in &sorted {
        for sort in each("sort") {
            out.push(config(
                p,
                label_of(p, "", std::slice::from_ref(&sort)),
                vec![sort],
            ));
        }
        for table in each("table").filter(not_default) {
            let label = label_of(p, " mpvo", std::slice::from_ref(&table));
            out.push(config(p, label, vec![set("sort", "mpvo"), table]));
        }
    }
    // The modern path's per-piece integration, no table (docs/volume.md).
    let modern = &crate::paths::MODERN;
    if sorted.contains(&modern) {
        let analytic = set("integration", "analytic");
        let label = label_of(modern, " mpvo", std::slice::from_ref(&analytic));
        out.push(config(modern, label, vec![set("sort", "mpvo"), analytic]));
    }
    let legacy = &crate::paths::LEGACY;
    for min in each("min_texture").filter(not_default) {
        let label = label_of(legacy, " mpvo", std::slice::from_ref(&min));
        out.push(config(legacy, label, vec![set("sort", "mpvo"), min]));
    }
    out
}

/// The isosurface grid: the legacy path's thickening over its sweep values, its
/// table's resolution, the table format with thickening, i16 records, and the
/// modern and compute paths' exact crossing.
pub fn iso_grid() -> Vec<Config> {
    let legacy = &crate::paths::LEGACY;
    let one = |s: Vec<Setting>| config(legacy, label_of(legacy, " iso", &s), s);
    let mut out = vec![config(legacy, "legacy iso defaults".into(), vec![])];
    for s in each("iso_thicken") {
        let label = label_of(legacy, "", std::slice::from_ref(&s));
        out.push(config(legacy, label, vec![s]));
    }
    out.extend(each("table").map(|s| one(vec![s])));
    for (f, t) in [("rgba8", "0"), ("rgba8", "1"), ("rgba32f", "1")] {
        out.push(one(vec![set("table_format", f), set("iso_thicken", t)]));
    }
    out.push(one(vec![set("vertex_format", "i16")]));
    let exact = [
        (&crate::paths::MODERN, "modern iso (exact crossing)"),
        (
            &crate::paths::COMPUTE,
            "compute iso (exact crossing, 64-bit atomic min)",
        ),
    ];
    out.extend(exact.map(|(p, label)| config(p, label.into(), vec![])));
    out
}

/// The legacy knobs the grid turns one at a time, each over its sweep values.
const LEGACY_ONE_AT_A_TIME: [&str; 7] = [
    "min_texture",
    "min_format",
    "table",
    "table_format",
    "framebuffer",
    "vertex_format",
    "edge_fix",
];

/// The grid: the legacy defaults, then one knob at a time over its sweep values
/// (minimum-texture resolution and format, table resolution and format,
/// framebuffer, vertex format, edge fix), two minimum textures together, the
/// GeForce3's formats together, the modern path with tables or closed forms and
/// its gathered segments, and the compute path's variants. Duplicates are dropped.
pub fn grid() -> Vec<Config> {
    let (legacy, modern, compute) = (
        &crate::paths::LEGACY,
        &crate::paths::MODERN,
        &crate::paths::COMPUTE,
    );
    let mut out: Vec<Config> = Vec::new();
    let mut push = |p: &'static PathKind, label: Option<&str>, settings: Vec<Setting>| {
        let label = label.map_or_else(|| label_of(p, "", &settings), String::from);
        let c = config(p, label, settings);
        if !out.iter().any(|o| o.knobs == c.knobs) {
            out.push(c);
        }
    };
    push(legacy, Some("legacy defaults"), vec![]);
    for key in LEGACY_ONE_AT_A_TIME {
        for s in each(key) {
            push(legacy, None, vec![s]);
        }
        if key == "min_format" {
            let two = |n, f| vec![set("min_texture", n), set("min_format", f)];
            push(legacy, Some("legacy min 256 r32f"), two("256", "r32f"));
            push(
                legacy,
                Some("legacy min 128 r8 (the paper's)"),
                two("128", "r8"),
            );
        }
    }
    push(
        legacy,
        Some("legacy faithful (GeForce3 formats)"),
        vec![set("faithful", "true")],
    );
    let table = || set("integration", "table");
    push(modern, Some("modern table"), vec![table()]);
    let best_table = vec![table(), set("table", "256"), set("table_format", "rgba32f")];
    push(modern, Some("modern table 256 rgba32f"), best_table);
    push(
        modern,
        Some("modern analytic"),
        vec![set("integration", "analytic")],
    );
    let gathered = vec![table(), set("segment", "gathered")];
    push(modern, Some("modern table segment gathered"), gathered);
    // The compute path: its defaults (the large tets rastered), float atomics,
    // every tet in compute, the large tets in work groups, and the closed form.
    push(compute, Some("compute"), vec![]);
    push(
        compute,
        Some("compute float atomics"),
        vec![set("accumulate", "float")],
    );
    push(
        compute,
        Some("compute all in compute"),
        vec![set("compute_max_px", "268435456")],
    );
    push(
        compute,
        Some("compute large tets in groups"),
        vec![set("large_tets", "group")],
    );
    push(
        compute,
        Some("compute analytic"),
        vec![set("integration", "analytic")],
    );
    out
}

#[derive(Debug, Clone, Serialize)]
pub struct SweepRow {
    pub config: String,
    pub device: String,
    pub driver: String,
    /// The machine that measured the row (GUIDE §7 `host`).
    pub host: crate::host::Host,
    pub knobs: String,
    pub tets_per_s: f64,
    pub draw_ms_median: f64,
    pub bytes_per_tet: f64,
    pub rel_rmse: f64,
    pub psnr: f64,
    pub max_abs: f64,
    pub wrong_pixels: usize,
    /// Isosurfaces: pixels hit in one image and not in the other, and pixels
    /// hit in both with a colour off by more than 5 %.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub coverage_wrong: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub colour_wrong: Option<usize>,
    pub pareto: bool,
}

#[derive(Debug, Clone, Serialize)]
pub struct SweepReport {
    pub scene: String,
    pub model: String,
    pub size: [usize; 2],
    pub device: String,
    pub driver: String,
    pub host: crate::host::Host,
    pub reference_ms: f64,
    pub rows: Vec<SweepRow>,
}

/// Runs every configuration of `configs` on `base` (which fixes the mesh, the
/// model, the TF, the size and the camera) on one device, compares each with
/// the reference.
pub fn run(
    base: &Scene,
    configs: &[Config],
    frames: usize,
    warmup: usize,
    progress: impl FnMut(usize, usize, &str),
) -> Result<SweepReport> {
    run_reporting(base, configs, frames, warmup, progress, |_| {})
}

/// [`run`], and `partial(report)` with the rows measured so far after each
/// configuration (their Pareto front among themselves): what a long sweep has
/// to show if it is stopped.
pub fn run_reporting(
    base: &Scene,
    configs: &[Config],
    frames: usize,
    warmup: usize,
    mut progress: impl FnMut(usize, usize, &str),
    mut partial: impl FnMut(&SweepReport),
) -> Result<SweepReport> {
    let mut reference_scene = base.clone();
    reference_scene.path = &crate::paths::REFERENCE;
    let prep = render::prepare(&reference_scene)?;
    let session = Session::new(base.knobs.device.clone());
    progress(0, configs.len() + 1, "reference");
    let t = std::time::Instant::now();
    let exact = render::render_with(&session, &reference_scene, &prep)?;
    let reference_ms = t.elapsed().as_secs_f64() * 1e3;
    let channel = reference_scene.model.spec().channel;
    let bounds = prep.mesh.bounds();
    let mut rows = Vec::new();
    for (i, c) in configs.iter().enumerate() {
        progress(i + 1, configs.len() + 1, &c.label);
        let scene = c.apply(base)?;
        let mut r = render::build(&session, &scene, &prep)?;
        let gpu = frame_times(&session, r.as_mut(), bounds, frames, warmup)?;
        // The compared image is of the scene's own camera.
        r.draw(&prep.camera)?;
        let (img, _) = r.read()?;
        session.check_validation()?;
        let m = metrics::compare(&img, &exact.image, channel, 0.05)?;
        let iso = scene
            .model
            .spec()
            .isosurfaces
            .then(|| metrics::iso_errors(&img, &exact.image, 0.05))
            .transpose()?;
        let med = stats::median(&gpu);
        let st = r.stats();
        rows.push(SweepRow {
            config: c.label.clone(),
            device: st.device.name.clone(),
            driver: st.device.driver.clone(),
            host: crate::host::Host::this().clone(),
            knobs: c.flags(),
            tets_per_s: st.tets as f64 / (med / 1e3),
            draw_ms_median: med,
            bytes_per_tet: st.bytes_per_tet,
            rel_rmse: m.rel_rmse,
            psnr: m.psnr,
            max_abs: m.max_abs,
            wrong_pixels: m.wrong_pixels,
            coverage_wrong: iso.map(|e| e.coverage_wrong),
            colour_wrong: iso.map(|e| e.colour_wrong),
            pareto: false,
        });
        if rows.len() < configs.len() {
            partial(&report(
                &session,
                &reference_scene,
                reference_ms,
                rows.clone(),
            ));
        }
    }
    Ok(report(&session, &reference_scene, reference_ms, rows))
}

/// The times of `frames` frames of a built configuration after `warmup`, ms: a
/// frame is the draw and its other passes (the visibility sort, run during the
/// previous frame's draw as bench does by default), over `bounds`' orbit.
pub fn frame_times(
    session: &Session,
    r: &mut dyn render::RenderPath,
    bounds: [f64; 6],
    frames: usize,
    warmup: usize,
) -> Result<Vec<f64>> {
    let sched = super::spec::Schedule {
        warmup,
        frames,
        breakdown: false,
        in_flight: crate::gpu::FRAMES_IN_FLIGHT,
    };
    let total = |f: super::FrameTimes| super::FrameTimes {
        draw: f.total(),
        ..f
    };
    Ok(super::frames::measure(
        session,
        &mut |step| Ok(super::frame(session, r, step)?.map(total)),
        false,
        bounds,
        sched,
    )?
    .draw)
}

/// The report of `rows` (their Pareto front marked), with the device the
/// session opened.
fn report(
    session: &Session,
    reference: &Scene,
    reference_ms: f64,
    mut rows: Vec<SweepRow>,
) -> SweepReport {
    let pts: Vec<(f64, f64)> = rows.iter().map(|r| (r.tets_per_s, r.rel_rmse)).collect();
    for i in pareto::front(&pts) {
        rows[i].pareto = true;
    }
    let info = session.opened().map(|g| g.info.clone());
    SweepReport {
        scene: reference.source.describe(),
        model: reference.model.name().into(),
        size: [reference.width, reference.height],
        device: info.as_ref().map(|i| i.name.clone()).unwrap_or_default(),
        driver: info.map(|i| i.driver).unwrap_or_default(),
        host: crate::host::Host::this().clone(),
        reference_ms,
        rows,
    }
}

pub const HEADER: [&str; 9] = [
    "configuration",
    "flags",
    "tets/sec",
    "draw ms",
    "B/tet",
    "rel. RMSE",
    "PSNR dB",
    "wrong px",
    "Pareto",
];

impl SweepReport {
    pub fn cells(&self) -> Vec<Vec<String>> {
        self.rows
            .iter()
            .map(|r| {
                vec![
                    r.config.clone(),
                    r.knobs.clone(),
                    table::thousands(r.tets_per_s),
                    format!("{:.1}", r.draw_ms_median),
                    format!("{:.0}", r.bytes_per_tet),
                    format!("{:.2e}", r.rel_rmse),
                    format!("{:.1}", r.psnr),
                    match (r.coverage_wrong, r.colour_wrong) {
                        (Some(c), Some(k)) => {
                            format!("{} (coverage {c}, colour {k})", r.wrong_pixels)
                        }
                        _ => r.wrong_pixels.to_string(),
                    },
                    if r.pareto {
                        "★".into()
                    } else {
                        String::new()
                    },
                ]
            })
            .collect()
    }
    pub fn markdown(&self) -> String {
        format!(
            "{}, {}, {}×{}; device: {} ({}); host: {}; reference {:.0} ms\n\n{}",
            self.scene,
            self.model,
            self.size[0],
            self.size[1],
            self.device,
            self.driver,
            self.host.line(),
            self.reference_ms,
            table::markdown(&HEADER, &self.cells())
        )
    }
    pub fn csv(&self) -> String {
        table::csv(&HEADER, &self.cells())
    }
    pub fn plot(&self, path: &std::path::Path) -> Result<()> {
        let pts: Vec<(f64, f64, String)> = self
            .rows
            .iter()
            .map(|r| (r.tets_per_s, r.rel_rmse, r.config.clone()))
            .collect();
        let front: Vec<usize> = pareto::front(&pts.iter().map(|p| (p.0, p.1)).collect::<Vec<_>>());
        super::plot::pareto(
            path,
            &format!(
                "{} — {} {}×{} on {}",
                self.scene, self.model, self.size[0], self.size[1], self.device
            ),
            "relative RMSE vs reference",
            &pts,
            &front,
        )
    }
}
