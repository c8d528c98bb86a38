//! `cellproj sweep`: a grid over the speed/accuracy knobs for one scene, each
//! configuration timed and compared with the exact reference.

use super::{pareto, stats, table, time_frames};
use crate::error::Result;
use crate::gpu::TexelFormat;
use crate::knobs::Integration;
use crate::layout::legacy::{EdgeFix, VertexFormat};
use crate::metrics;
use crate::paths::PathKind;
use crate::render::{self, Session};
use crate::scene::Scene;
use serde::Serialize;

/// One knob of the grid, typed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Knob {
    Path(&'static PathKind),
    MinTexture(u32),
    MinFormat(TexelFormat),
    Table(u32),
    TableFormat(TexelFormat),
    Framebuffer(TexelFormat),
    VertexFormat(VertexFormat),
    EdgeFix(EdgeFix),
    Integration(Integration),
    /// The GeForce3's formats together (`--faithful`).
    Faithful,
    /// The isosurface table's thickening, texels.
    IsoThicken(f64),
    /// The visibility sort of `volume`.
    Sort(crate::knobs::Sort),
    /// Where the modern path's fragment stage gets the segment's terms.
    Segment(crate::knobs::Segment),
    /// How the compute path accumulates.
    Accumulate(crate::knobs::Accumulate),
    /// The compute path's footprint limit, pixels.
    ComputeMaxPx(u32),
    /// Where the compute path sends the tets over the limit.
    LargeTets(crate::knobs::LargeTets),
}

impl Knob {
    /// The flag and value a user would give for this knob.
    pub fn flag(&self) -> (&'static str, String) {
        match *self {
            Knob::Path(p) => ("path", p.name.into()),
            Knob::MinTexture(n) => ("min-texture", n.to_string()),
            Knob::MinFormat(f) => ("min-format", f.name().into()),
            Knob::Table(n) => ("table", n.to_string()),
            Knob::TableFormat(f) => ("table-format", f.name().into()),
            Knob::Framebuffer(f) => ("framebuffer", f.name().into()),
            Knob::VertexFormat(f) => ("vertex-format", f.name().into()),
            Knob::EdgeFix(f) => ("edge-fix", f.name().into()),
            Knob::Integration(i) => ("integration", i.name().into()),
            Knob::Faithful => ("faithful", String::new()),
            Knob::IsoThicken(t) => ("iso-thicken", t.to_string()),
            Knob::Sort(x) => ("sort", x.name().into()),
            Knob::Segment(x) => ("segment", x.name().into()),
            Knob::Accumulate(x) => ("accumulate", x.name().into()),
            Knob::ComputeMaxPx(n) => ("compute-max-px", n.to_string()),
            Knob::LargeTets(x) => ("large-tets", x.name().into()),
        }
    }
    /// Sets the knob on a scene.
    pub fn apply(&self, s: &mut Scene) {
        let k = &mut s.knobs;
        match *self {
            Knob::Path(p) => s.path = p,
            Knob::MinTexture(n) => k.min_texture = n,
            Knob::MinFormat(f) => k.min_format = f,
            Knob::Table(n) => (k.table, k.table_why) = (n, None),
            Knob::TableFormat(f) => k.table_format = f,
            Knob::Framebuffer(f) => k.framebuffer = f,
            Knob::VertexFormat(f) => k.vertex_format = f,
            Knob::EdgeFix(f) => k.edge_fix = f,
            Knob::Integration(i) => k.integration = Some(i),
            Knob::Faithful => k.set_faithful(),
            Knob::IsoThicken(t) => k.iso_thicken = t,
            Knob::Sort(x) => k.sort = Some(x),
            Knob::Segment(x) => k.segment = Some(x),
            Knob::Accumulate(x) => k.accumulate = x,
            Knob::ComputeMaxPx(n) => k.compute_max_px = n,
            Knob::LargeTets(x) => k.large_tets = x,
        }
    }
}

/// One configuration: knob settings applied on top of the base scene.
#[derive(Debug, Clone, PartialEq)]
pub struct Config {
    pub label: String,
    pub knobs: Vec<Knob>,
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

/// The sorted-volume grid: each sort on each path, then the 3D table's
/// resolution and the minimum texture's with the default sort.
pub fn volume_grid(model: crate::optics::Model) -> Vec<Config> {
    use crate::knobs::Sort as S;
    use Knob::*;
    let mut out = Vec::new();
    // Every GPU path that draws in visibility order.
    let sorted = crate::paths::gpu().filter(|p| model.refusal(p.name).is_none());
    for p in sorted {
        let name = p.name;
        for sort in [S::Mpvo, S::Centroid, S::None] {
            out.push(Config {
                label: format!("{name} sort {}", sort.name()),
                knobs: vec![Path(p), Sort(sort)],
            });
        }
        for n in [32, 64, 256] {
            out.push(Config {
                label: format!("{name} mpvo table {n}"),
                knobs: vec![Path(p), Sort(S::Mpvo), Table(n)],
            });
        }
    }
    for n in [64, 256] {
        out.push(Config {
            label: format!("legacy mpvo min-texture {n}"),
            knobs: vec![Path(&crate::paths::LEGACY), Sort(S::Mpvo), MinTexture(n)],
        });
    }
    out
}

/// The isosurface grid: the legacy path's thickening 0…4 texels, its table's
/// resolution and format, i16 records, and the modern path's exact crossing.
pub fn iso_grid() -> Vec<Config> {
    use crate::gpu::TexelFormat::{Rgba32f, Rgba8};
    use Knob::*;
    let legacy = Path(&crate::paths::LEGACY);
    let mut out = vec![Config {
        label: "legacy iso defaults".into(),
        knobs: vec![legacy],
    }];
    for t in [0.0, 0.5, 1.0, 2.0, 4.0] {
        out.push(Config {
            label: format!("legacy iso-thicken {t}"),
            knobs: vec![legacy, IsoThicken(t)],
        });
    }
    for n in [32, 64, 128, 256] {
        out.push(Config {
            label: format!("legacy iso table {n}"),
            knobs: vec![legacy, Table(n)],
        });
    }
    for (f, t) in [(Rgba8, 0.0), (Rgba8, 1.0), (Rgba32f, 1.0)] {
        out.push(Config {
            label: format!("legacy iso table-format {} iso-thicken {t}", f.name()),
            knobs: vec![legacy, TableFormat(f), IsoThicken(t)],
        });
    }
    out.push(Config {
        label: "legacy iso vertex-format i16".into(),
        knobs: vec![
            legacy,
            VertexFormat(crate::layout::legacy::VertexFormat::I16),
        ],
    });
    out.push(Config {
        label: "modern iso (exact crossing)".into(),
        knobs: vec![Path(&crate::paths::MODERN)],
    });
    out.push(Config {
        label: "compute iso (exact crossing, 64-bit atomic min)".into(),
        knobs: vec![Path(&crate::paths::COMPUTE)],
    });
    out
}

/// The grid: the legacy defaults, then one knob at a time over its values
/// (minimum-texture resolution 16…256 and format, table resolution and format,
/// framebuffer, vertex format, edge fix), the GeForce3's formats together, and
/// the modern path with tables or closed forms. Duplicates are dropped.
pub fn grid() -> Vec<Config> {
    use crate::knobs as opt;
    use crate::layout::legacy as lay;
    use Knob::*;
    use TexelFormat::{R32f, Rgba16f, Rgba32f, Rgba8, R16, R8};
    let (legacy_path, modern_path) = (&crate::paths::LEGACY, &crate::paths::MODERN);
    let legacy = |knobs: Vec<Knob>| {
        let mut k = vec![Path(legacy_path)];
        k.extend(knobs);
        k
    };
    let mut out: Vec<Config> = Vec::new();
    let mut push = |label: String, knobs: Vec<Knob>| {
        if !out.iter().any(|c| c.knobs == knobs) {
            out.push(Config { label, knobs });
        }
    };
    push("legacy defaults".into(), legacy(vec![]));
    for n in [16, 32, 64, 128, 256] {
        push(
            format!("legacy min-texture {n}"),
            legacy(vec![MinTexture(n)]),
        );
    }
    for f in [R8, R16, R32f] {
        push(
            format!("legacy min-format {}", f.name()),
            legacy(vec![MinFormat(f)]),
        );
    }
    push(
        "legacy min 256 r32f".into(),
        legacy(vec![MinTexture(256), MinFormat(R32f)]),
    );
    push(
        "legacy min 128 r8 (the paper's)".into(),
        legacy(vec![MinTexture(128), MinFormat(R8)]),
    );
    for n in [32, 64, 128, 256] {
        push(format!("legacy table {n}"), legacy(vec![Table(n)]));
    }
    for f in [Rgba8, Rgba16f, Rgba32f] {
        push(
            format!("legacy table-format {}", f.name()),
            legacy(vec![TableFormat(f)]),
        );
    }
    for f in [Rgba8, Rgba16f, Rgba32f] {
        push(
            format!("legacy framebuffer {}", f.name()),
            legacy(vec![Framebuffer(f)]),
        );
    }
    for f in [lay::VertexFormat::F32, lay::VertexFormat::I16] {
        push(
            format!("legacy vertex-format {}", f.name()),
            legacy(vec![VertexFormat(f)]),
        );
    }
    for f in [lay::EdgeFix::Off, lay::EdgeFix::On, lay::EdgeFix::Full] {
        push(
            format!("legacy edge-fix {}", f.name()),
            legacy(vec![EdgeFix(f)]),
        );
    }
    push(
        "legacy faithful (GeForce3 formats)".into(),
        legacy(vec![Faithful]),
    );
    push(
        "modern table".into(),
        vec![Path(modern_path), Integration(opt::Integration::Table)],
    );
    push(
        "modern table 256 rgba32f".into(),
        vec![
            Path(modern_path),
            Integration(opt::Integration::Table),
            Table(256),
            TableFormat(Rgba32f),
        ],
    );
    push(
        "modern analytic".into(),
        vec![Path(modern_path), Integration(opt::Integration::Analytic)],
    );
    push(
        "modern table segment gathered".into(),
        vec![
            Path(modern_path),
            Integration(opt::Integration::Table),
            Segment(opt::Segment::Gathered),
        ],
    );
    // The compute path: its defaults (the large tets rastered), float atomics,
    // every tet in compute, the large tets in work groups, and the closed form.
    let compute = Path(&crate::paths::COMPUTE);
    push("compute".into(), vec![compute]);
    push(
        "compute float atomics".into(),
        vec![compute, Accumulate(opt::Accumulate::Float)],
    );
    push(
        "compute all in compute".into(),
        vec![compute, ComputeMaxPx(opt::MAX_COMPUTE_MAX_PX)],
    );
    push(
        "compute large tets in groups".into(),
        vec![compute, LargeTets(opt::LargeTets::Group)],
    );
    push(
        "compute analytic".into(),
        vec![compute, Integration(opt::Integration::Analytic)],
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
        let mut scene = base.clone();
        for k in &c.knobs {
            k.apply(&mut scene);
        }
        let mut r = render::build(&session, &scene, &prep)?;
        // A frame is the draw and its other passes (the visibility sort, run
        // during the previous frame's draw as bench does by default).
        let (gpu, _) = time_frames(
            &mut |cam, next| super::frame(r.as_mut(), cam, next).map(|f| f.total()),
            bounds,
            warmup,
            frames,
        )?;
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
