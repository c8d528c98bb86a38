//! The `cellproj` command line: parse, call the library, print.

use anyhow::Result;
use cellproj::image::Image;
use cellproj::info::MeshInfo;
use cellproj::mesh::Format;
use cellproj::scene::{Scene, SceneSettings};
use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

mod cli;
use cli::bench::{bench, BenchArgs};
use cli::counts::timed_frames;
use cli::stability::{stability, StabilityArgs};
use cli::sweep::{sweep, SweepArgs};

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
    /// The extremes: every case on every GPU path and model against the exact
    /// reference, each against its bar (docs/stability.md).
    Stability(StabilityArgs),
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
    /// Render the exact image too and report the measured relative RMSE
    /// (`measured_error`), e.g. of the configuration --target-error chose.
    #[arg(long)]
    verify: bool,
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

fn view(a: ViewArgs) -> Result<()> {
    let scene = Scene::from_file_and_flags(a.scene.as_deref(), a.settings)?;
    let scene = cellproj::dial::chosen_scene(&scene).map_err(|e| scene.attribute(e))?;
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
    let scene = Scene::from_file_and_flags(a.scene.as_deref(), a.settings);
    #[cfg(feature = "mpi")]
    if cellproj::distributed::ranks::launched() {
        return render_ranked(scene, a.json);
    }
    let scene = scene?;
    let out = cellproj::dial::render(&scene, a.verify).map_err(|e| scene.attribute(e))?;
    print_render(&scene, &out, a.json)
}

/// Under `mpirun`: one image from every rank; rank 0 prints (a failure too,
/// before any rank exits), the others say nothing, and every rank exits with
/// the same status.
#[cfg(feature = "mpi")]
fn render_ranked(scene: cellproj::Result<Scene>, json: bool) -> Result<()> {
    let ranked = cellproj::distributed::ranks::render(scene, |e| print_error(e));
    match (ranked.root, ranked.result) {
        (true, Ok(Some((scene, out)))) => print_render(&scene, &out, json),
        (_, Ok(_)) => Ok(()),
        (_, Err(e)) => Err(Quiet(e.exit_code()).into()),
    }
}

/// A failure already reported (under `mpirun`, by rank 0 for every rank):
/// exit with its status and print nothing.
#[derive(Debug)]
pub(crate) struct Quiet(pub(crate) i32);

impl std::fmt::Display for Quiet {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(f, "(reported by rank 0)")
    }
}

impl std::error::Error for Quiet {}

fn print_render(scene: &Scene, out: &cellproj::render::RenderOutput, json: bool) -> Result<()> {
    let mut text = out.report.text();
    for line in out.write_outputs(scene)? {
        text += &format!("\n{line}");
    }
    if json {
        eprintln!("{text}");
        println!("{}", serde_json::to_string(&out.report)?);
    } else {
        println!("{text}");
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
    /// Mesh format, when the extension does not tell (vtk, vtu, pvtu, plot3d, msh, tetgen).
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
        Some(Command::Stability(a)) => a.json,
        None => false,
    };
    cellproj::progress::hide(json);
    #[cfg(feature = "mpi")]
    if cellproj::distributed::ranks::launched()
        && !matches!(cli.command, Some(Command::Render(_) | Command::Bench(_)))
    {
        // Each rank would run the command on its own, K times over.
        let e = cellproj::Error::usage(
            "under mpirun only `cellproj render` and `cellproj bench` run across the ranks (docs/distributed.md); run the other commands as one process",
        );
        return Err(e.into());
    }
    match cli.command {
        Some(Command::Info(a)) => info(a),
        Some(Command::Render(a)) => render(*a),
        Some(Command::View(a)) => view(*a),
        Some(Command::Compare(a)) => compare(&a),
        Some(Command::Bench(a)) => bench(&a),
        Some(Command::Sweep(a)) => sweep(&a),
        Some(Command::Stability(a)) => stability(&a),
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

/// Prints a failure: under `mpirun`, once, by rank 0, before any rank exits
/// (`ranks::report_once`).
fn report(print: impl FnOnce()) {
    #[cfg(feature = "mpi")]
    if cellproj::distributed::ranks::launched() {
        return cellproj::distributed::ranks::report_once(print);
    }
    print()
}

/// The one line a failure prints (`{:#}`: an error with its causes).
pub(crate) fn print_error(e: &dyn std::fmt::Display) {
    eprintln!("cellproj: error: {e:#}");
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            report(|| {
                let _ = e.print();
            });
            return ExitCode::from(code);
        }
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            if let Some(Quiet(code)) = e.downcast_ref::<Quiet>() {
                return ExitCode::from(*code as u8);
            }
            let code = e
                .downcast_ref::<cellproj::Error>()
                .map(|e| e.exit_code())
                .unwrap_or(1);
            report(|| print_error(&e));
            ExitCode::from(code as u8)
        }
    }
}
