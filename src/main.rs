//! The `cellproj` command line: parse, call the library, print.

use anyhow::Result;
use cellproj::image::Image;
use cellproj::info::MeshInfo;
use cellproj::mesh::Format;
use cellproj::scene::{parse2, Scene, SceneSettings};
use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "cellproj",
    version,
    about = "View-independent cell projection of tetrahedral meshes (Weiler, Kraus, Ertl 2002) on Vulkan"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Summarize a mesh: counts, bounds, scalars, validation results.
    Info(InfoArgs),
    /// Render a scene (file and/or flags) on the legacy, modern or reference path.
    Render(Box<RenderArgs>),
    /// Show a scene in a window: orbit, zoom, pan; keys switch path, model and knobs (h).
    View(Box<ViewArgs>),
    /// Compare an image A against a reference B (both .npy).
    Compare(CompareArgs),
    /// Benchmark the GPU paths: fps, tets/s, MB/s, against the rasterization ceiling.
    Bench(BenchArgs),
    /// Sweep the speed/accuracy knobs for one scene against the exact reference.
    Sweep(SweepArgs),
}

#[derive(Args)]
struct BenchArgs {
    #[command(flatten)]
    source: cellproj::bench::Source,
    /// The paper's scaling series instead: cube:12 … cube:88 (≈10K … 4.1M tets).
    #[arg(long)]
    scaling: bool,
    /// With --scaling: only its meshes of at most N cells (cube:n has 6·n³).
    #[arg(long, value_name = "N", value_parser = cells, allow_hyphen_values = true)]
    max_cells: Option<u64>,
    /// Paths: legacy-f32, legacy-i16, modern, modern-gathered (the fragment stage reads
    /// the planes from memory), compute, compute-all (every tet in compute, one
    /// invocation each), compute-group (the large tets in compute work groups).
    /// Bound probes, never a default (rows marked "probe": true; shader variants in
    /// glsl/): probe-hull-constant (the modern hull, a constant fragment),
    /// probe-hull-table (the hull with its table fetch alone, no segment),
    /// probe-legacy-3d (the legacy chain with its 3D fetch alone),
    /// probe-compute-no-table (the compute pass without its table fetch).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "legacy-f32,legacy-i16,modern"
    )]
    paths: Vec<String>,
    /// Optical models.
    #[arg(long, value_delimiter = ',', default_value = "emission")]
    models: Vec<String>,
    /// Image sizes WxH.
    #[arg(long, value_delimiter = ',', default_value = "512x512")]
    sizes: Vec<String>,
    /// Timed frames per configuration (medians are over these; 1 to 10000).
    #[arg(long, default_value_t = 10, value_parser = timed_frames)]
    frames: usize,
    /// Untimed frames first (0 to 1000).
    #[arg(long, default_value_t = 2, value_parser = warmup_frames)]
    warmup: usize,
    /// Where the vertex data lives: device (device-local), host (host-visible), both.
    #[arg(long, default_value = "device")]
    vertex_memory: String,
    /// Skip the rasterization-ceiling measurement.
    #[arg(long)]
    no_ceiling: bool,
    /// Take the frames of each scene/model/size's paths and ceiling in turn (one
    /// frame of each, then the next), so that their ratios compare the same
    /// seconds of a noisy machine; every configuration of the group is built first.
    #[arg(long)]
    interleave: bool,
    /// Run every group N times, interleaved (implies --interleave; 1 to 1000): each row
    /// gives the medians over the repetitions, and each ratio (of the ceiling, of
    /// emission for sorted volume, of the peer) its median with a 95% interval
    /// (`of_ceiling_lo`/`_hi`…; from six repetitions, below which the interval is the
    /// range and `interval_coverage` says how likely it holds the median).
    #[arg(long, default_value_t = 1, value_parser = repetitions, allow_hyphen_values = true)]
    repeat: usize,
    /// Split each row's draw into its geometry and the rest: every timed frame is
    /// drawn again with next to no rasterization (a one-pixel scissor; compute
    /// footprints clipped to one pixel), giving geometry_ms and fragment_ms.
    #[arg(long)]
    breakdown: bool,
    /// Sort each frame's cells (sorted `volume`) in its own frame, after the
    /// previous draw; by default the CPU sorts them during the previous frame's
    /// draw (frames in flight), and the frame counts only the wait for that sort.
    #[arg(long)]
    no_sort_ahead: bool,
    /// Time a peer in the same run: vtk (VTK's projected-tetrahedra mapper, through
    /// tools/peer_vtk.py; needs Python 3, `pip install vtk` and an X display).
    #[arg(long)]
    peer: Option<String>,
    /// Also write the Markdown table here.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Plot tets/s against tets per path (SVG).
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Plot tets/s against pixels per tet per path (SVG): the compute/raster crossover.
    #[arg(long)]
    plot_footprint: Option<PathBuf>,
    #[arg(long)]
    json: bool,
    #[arg(long)]
    csv: bool,
}

#[derive(Args)]
struct SweepArgs {
    #[command(flatten)]
    source: cellproj::bench::Source,
    /// Optical model.
    #[arg(long, default_value = "emission")]
    model: String,
    /// Image size WxH.
    #[arg(long, default_value = "256x256")]
    size: String,
    /// Default camera turned by AZ,EL degrees (the compared view).
    #[arg(long, allow_hyphen_values = true, value_parser = parse2, default_value = "30,25")]
    view: [f64; 2],
    /// Timed frames per configuration (1 to 10000).
    #[arg(long, default_value_t = 5, value_parser = timed_frames)]
    frames: usize,
    /// Untimed frames first (0 to 1000).
    #[arg(long, default_value_t = 1, value_parser = warmup_frames)]
    warmup: usize,
    /// Write CSV here.
    #[arg(long)]
    csv: Option<PathBuf>,
    /// Write the Markdown table here.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Plot error against tets/s with the Pareto front (SVG).
    #[arg(long)]
    plot: Option<PathBuf>,
    #[arg(long)]
    json: bool,
}

#[derive(Args, Default)]
struct RenderArgs {
    /// Scene file (TOML); flags override it.
    scene: Option<PathBuf>,
    #[command(flatten)]
    settings: SceneSettings,
    /// Print one JSON object on stdout.
    #[arg(long)]
    json: bool,
}

#[derive(Args, Default)]
struct ViewArgs {
    /// Scene file (TOML); flags override it.
    scene: Option<PathBuf>,
    #[command(flatten)]
    settings: SceneSettings,
    /// Draw this many frames, then exit (scripted use, tests, figures; 1 to 10000).
    #[arg(long, value_parser = timed_frames)]
    frames: Option<usize>,
    /// After the frames, save the last swapchain image as a PNG.
    #[arg(long)]
    screenshot: Option<PathBuf>,
    /// Keys to press, one per frame after the first (scripted use; see `h`).
    #[arg(long, default_value = "")]
    keys: String,
}

/// A count of frames within `lo..=hi`: a count is run, and timings kept, per frame,
/// so an absurd one is refused rather than allocated or waited for.
fn count(s: &str, what: &str, lo: usize, hi: usize) -> std::result::Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(n) if (lo..=hi).contains(&n) => Ok(n),
        _ => Err(format!(
            "'{s}': expected a whole number of {what} from {lo} to {hi}"
        )),
    }
}
fn timed_frames(s: &str) -> std::result::Result<usize, String> {
    count(s, "frames", 1, cellproj::bench::MAX_FRAMES)
}
fn warmup_frames(s: &str) -> std::result::Result<usize, String> {
    count(s, "frames", 0, cellproj::bench::MAX_WARMUP)
}
fn repetitions(s: &str) -> std::result::Result<usize, String> {
    count(s, "repetitions", 1, cellproj::bench::MAX_REPEAT)
}
fn cells(s: &str) -> std::result::Result<u64, String> {
    count(s, "cells", 1, usize::MAX).map(|n| n as u64)
}

fn view(a: ViewArgs) -> Result<()> {
    let scene = Scene::from_file_and_flags(a.scene.as_deref(), a.settings)?;
    let origin = scene.clone();
    cellproj::viewer::run(
        scene,
        cellproj::viewer::ViewArgs {
            frames: a.frames,
            screenshot: a.screenshot,
            keys: a.keys,
        },
    )
    .map_err(|e| origin.attribute(e))?;
    Ok(())
}

#[derive(Args)]
struct CompareArgs {
    /// The image to measure (.npy).
    a: PathBuf,
    /// The reference (.npy).
    b: PathBuf,
    /// Channel: r, g, b, a.
    #[arg(long, default_value = "r")]
    channel: char,
    /// A pixel is wrong when |A − B| > TOL · max|B|.
    #[arg(long, default_value_t = 0.05)]
    tol: f64,
    /// Also count isosurface errors: coverage (missed, extra) and colour.
    #[arg(long)]
    iso: bool,
    /// Write the error as a colour-mapped PNG with a legend.
    #[arg(long)]
    heatmap: Option<PathBuf>,
    #[arg(long)]
    json: bool,
}

fn render(a: RenderArgs) -> Result<()> {
    let scene = Scene::from_file_and_flags(a.scene.as_deref(), a.settings)?;
    let out = cellproj::render::render(&scene).map_err(|e| scene.attribute(e))?;
    let mut text = out.report.text();
    for line in out.write_outputs(&scene)? {
        text += &format!("\n{line}");
    }
    if a.json {
        eprintln!("{text}");
        println!("{}", serde_json::to_string(&out.report)?);
    } else {
        println!("{text}");
    }
    Ok(())
}

/// Runs `f` with a progress callback `(done, total, label)` drawn as a bar on stderr.
fn with_progress<T>(f: impl FnOnce(&mut dyn FnMut(usize, usize, &str)) -> T) -> T {
    let bar = cellproj::progress::bar(0, "{bar:30} {pos}/{len} {msg}");
    let out = f(&mut |done, total, label| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
        bar.set_message(label.to_string());
    });
    bar.finish_and_clear();
    out
}

fn write_text(path: &std::path::Path, text: &str) -> cellproj::Result<()> {
    std::fs::write(path, text).map_err(|e| cellproj::Error::io(path, e))
}

/// `--out` while a long run goes on: each report so far, marked partial, so
/// that a run stopped early (a time limit, Ctrl-C) keeps what it measured.
/// Each is written beside the file and renamed over it, so a run stopped
/// mid-write leaves the last whole one; only a regular file (or a new one) is
/// written so, never a device or a pipe. The partial copies are a courtesy: the
/// first that cannot be written ends them, and the final report's own write
/// says what is wrong with the file, if anything.
struct PartialOut<'a> {
    path: Option<&'a std::path::Path>,
}

impl<'a> PartialOut<'a> {
    fn new(path: Option<&'a std::path::Path>) -> Self {
        let path = path.filter(|p| std::fs::metadata(p).map_or(true, |m| m.is_file()));
        PartialOut { path }
    }
    fn write(&mut self, markdown: impl FnOnce() -> String) {
        let Some(path) = self.path else {
            return;
        };
        let md = format!("{}\n\n{}", cellproj::bench::PARTIAL, markdown());
        let mut beside = path.as_os_str().to_owned();
        beside.push(".partial");
        let beside = std::path::PathBuf::from(beside);
        if std::fs::write(&beside, &md)
            .and_then(|()| std::fs::rename(&beside, path))
            .is_err()
        {
            let _ = std::fs::remove_file(&beside);
            self.path = None;
        }
    }
}

fn bench(a: &BenchArgs) -> Result<()> {
    use cellproj::bench::{self, BenchPath, BenchSpec};
    use cellproj::gpu::MemoryKind;
    let mut scenes = a.source.settings();
    if a.scaling {
        scenes = bench::scaling_series(a.source.scalar.clone(), a.max_cells)?;
    } else if a.max_cells.is_some() {
        return Err(cellproj::Error::usage(
            "--max-cells bounds the --scaling series; give --scaling",
        )
        .into());
    }
    if scenes.is_empty() {
        scenes.push(SceneSettings::default());
    }
    let memories = match a.vertex_memory.as_str() {
        "device" => vec![MemoryKind::Device],
        "host" => vec![MemoryKind::Host],
        "both" => vec![MemoryKind::Device, MemoryKind::Host],
        other => {
            return Err(cellproj::Error::usage(format!(
                "--vertex-memory '{other}': expected device, host or both"
            ))
            .into())
        }
    };
    let spec = BenchSpec {
        scenes: scenes
            .into_iter()
            .map(Scene::resolve)
            .collect::<cellproj::Result<_>>()?,
        paths: a
            .paths
            .iter()
            .map(|p| BenchPath::parse(p))
            .collect::<cellproj::Result<_>>()?,
        models: a
            .models
            .iter()
            .map(|m| m.parse::<cellproj::optics::Model>())
            .collect::<cellproj::Result<_>>()?,
        sizes: a
            .sizes
            .iter()
            .map(|s| cellproj::scene::parse_size("--sizes", s))
            .collect::<cellproj::Result<_>>()?,
        memories,
        frames: a.frames,
        warmup: a.warmup,
        ceiling: !a.no_ceiling,
        device: a.source.device.clone(),
        peer_vtk: match a.peer.as_deref() {
            None => false,
            Some("vtk") => true,
            Some(other) => {
                return Err(
                    cellproj::Error::usage(format!("--peer '{other}': expected vtk")).into(),
                )
            }
        },
        interleave: a.interleave || a.repeat > 1,
        sort_ahead: !a.no_sort_ahead,
        repeat: a.repeat,
        breakdown: a.breakdown,
    };
    let mut partial = PartialOut::new(a.out.as_deref());
    let report = with_progress(|p| {
        bench::run_reporting(&spec, p, |so_far| partial.write(|| so_far.markdown()))
    })?;
    let md = report.markdown();
    if let Some(p) = &a.out {
        write_text(p, &md)?;
    }
    if let Some(p) = &a.plot {
        report.plot(p)?;
    }
    if let Some(p) = &a.plot_footprint {
        report.plot_footprint(p)?;
    }
    if a.json {
        eprintln!("{md}");
        println!("{}", serde_json::to_string(&report)?);
    } else if a.csv {
        eprintln!("{md}");
        print!("{}", report.csv());
    } else {
        println!("{md}");
    }
    Ok(())
}

fn sweep(a: &SweepArgs) -> Result<()> {
    use cellproj::bench::sweep;
    let mut scenes = a.source.settings();
    if scenes.len() > 1 {
        return Err(cellproj::Error::usage(
            "sweep takes one scene (one --synthetic or one --mesh)",
        )
        .into());
    }
    let mut base = scenes.pop().unwrap_or_default();
    base.model = Some(a.model.clone());
    base.size = Some(a.size.clone());
    base.view = Some(a.view);
    let base = Scene::resolve(base)?;
    let grid = sweep::grid_for(base.model);
    let mut partial = PartialOut::new(a.out.as_deref());
    let report = with_progress(|p| {
        sweep::run_reporting(&base, &grid, a.frames, a.warmup, p, |so_far| {
            partial.write(|| so_far.markdown())
        })
    })?;
    let md = report.markdown();
    if let Some(p) = &a.out {
        write_text(p, &md)?;
    }
    if let Some(p) = &a.csv {
        write_text(p, &report.csv())?;
    }
    if let Some(p) = &a.plot {
        report.plot(p)?;
    }
    if a.json {
        eprintln!("{md}");
        println!("{}", serde_json::to_string(&report)?);
    } else {
        println!("{md}");
    }
    Ok(())
}

fn compare(a: &CompareArgs) -> Result<()> {
    let ia = Image::read_raw(&a.a)?;
    let ib = Image::read_raw(&a.b)?;
    // Errors about the pair name both files.
    let pair = |e: cellproj::Error| match e {
        cellproj::Error::Usage(m) => {
            cellproj::Error::usage(format!("{} vs {}: {m}", a.a.display(), a.b.display()))
        }
        e => e,
    };
    let m = cellproj::metrics::compare(&ia, &ib, a.channel, a.tol).map_err(pair)?;
    let iso = a
        .iso
        .then(|| cellproj::metrics::iso_errors(&ia, &ib, a.tol))
        .transpose()
        .map_err(pair)?;
    if let Some(h) = &a.heatmap {
        cellproj::metrics::write_heatmap(&ia, &ib, a.channel, h)?;
    }
    if a.json {
        let mut j = serde_json::to_value(m)?;
        if let Some(e) = iso {
            j["iso"] = serde_json::to_value(e)?;
        }
        println!("{j}");
    } else {
        println!("{}", m.text());
        if let Some(e) = iso {
            println!("{}", e.text());
        }
        if let Some(h) = &a.heatmap {
            println!("wrote heat map to {}", h.display());
        }
    }
    Ok(())
}

#[derive(Args)]
struct InfoArgs {
    /// Mesh file (.vtk, .vtu, .msh, .node/.ele, PLOT3D grid).
    mesh: Option<PathBuf>,
    /// PLOT3D solution (q) file.
    #[arg(long)]
    solution: Option<PathBuf>,
    /// Mesh format, when the extension does not tell (vtk, vtu, plot3d, msh, tetgen).
    #[arg(long)]
    format: Option<String>,
    /// A synthetic scene instead of a file: cube[:N], sphere[:N], orbital[:N].
    #[arg(long, conflicts_with = "mesh")]
    synthetic: Option<String>,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

fn info(a: InfoArgs) -> Result<()> {
    let source = match (a.mesh, a.synthetic) {
        (Some(path), None) => cellproj::scene::MeshSource::File {
            path,
            solution: a.solution,
            format: a.format.as_deref().map(Format::parse).transpose()?,
        },
        (None, Some(s)) => cellproj::scene::MeshSource::Synthetic(s),
        _ => {
            return Err(cellproj::Error::usage("info needs a MESH file or --synthetic NAME").into())
        }
    };
    let info = MeshInfo::of(&source)?;
    if a.json {
        println!("{}", serde_json::to_string(&info)?);
    } else {
        println!("{}", info.text());
    }
    Ok(())
}

fn run(cli: Cli) -> Result<()> {
    // With --json, stderr carries the human text only: no progress.
    let json = match &cli.command {
        Some(Command::Info(a)) => a.json,
        Some(Command::Render(a)) => a.json,
        Some(Command::View(_)) => false,
        Some(Command::Compare(a)) => a.json,
        Some(Command::Bench(a)) => a.json,
        Some(Command::Sweep(a)) => a.json,
        None => false,
    };
    cellproj::progress::hide(json);
    match cli.command {
        Some(Command::Info(a)) => info(a),
        Some(Command::Render(a)) => render(*a),
        Some(Command::View(a)) => view(*a),
        Some(Command::Compare(a)) => compare(&a),
        Some(Command::Bench(a)) => bench(&a),
        Some(Command::Sweep(a)) => sweep(&a),
        // The main job: render the built-in scene to a PNG.
        None => render(RenderArgs {
            settings: SceneSettings {
                out: Some(PathBuf::from(DEFAULT_OUT)),
                path: Some(DEFAULT_MAIN_PATH.into()),
                view: Some([30.0, 20.0]),
                ..Default::default()
            },
            ..Default::default()
        }),
    }
}

/// Where the main job (no subcommand) writes its image.
const DEFAULT_OUT: &str = "cellproj.png";
const DEFAULT_MAIN_PATH: &str = "legacy";

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let code = e
                .downcast_ref::<cellproj::Error>()
                .map(|e| e.exit_code())
                .unwrap_or(1);
            eprintln!("cellproj: error: {e:#}");
            ExitCode::from(code as u8)
        }
    }
}
