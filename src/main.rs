//! The `cellproj` command line: parse, call the library, print.

use anyhow::Result;
use cellproj::image::Image;
use cellproj::info::MeshInfo;
use cellproj::mesh::{self, Format, LoadOptions};
use cellproj::scene::{parse2, Scene, SceneSettings, TfSetting};
use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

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
    /// Compare an image A against a reference B (both .npy).
    Compare(CompareArgs),
    /// Benchmark the GPU paths: fps, tets/s, MB/s, against the rasterization ceiling.
    Bench(BenchArgs),
    /// Sweep the speed/accuracy knobs for one scene against the exact reference.
    Sweep(SweepArgs),
}

#[derive(Args)]
struct SourceArgs {
    /// Synthetic scenes, comma-separated (bench: several; sweep: one).
    #[arg(long, value_delimiter = ',')]
    synthetic: Vec<String>,
    /// A mesh file (in addition to or instead of synthetic scenes).
    #[arg(long)]
    mesh: Option<PathBuf>,
    #[arg(long)]
    solution: Option<PathBuf>,
    #[arg(long)]
    format: Option<String>,
    /// Point scalar of the mesh file (synthetic scenes use their first, unless a
    /// single synthetic scene is given alone).
    #[arg(long)]
    scalar: Option<String>,
    /// Transfer function (as for render).
    #[arg(long)]
    tf: Option<String>,
    #[arg(long)]
    density: Option<f64>,
    /// Vulkan device whose name contains this text.
    #[arg(long)]
    device: Option<String>,
}

impl SourceArgs {
    /// The scenes: `--scalar` names the mesh file's scalar (or, with a single
    /// synthetic scene and no file, that scene's); otherwise synthetic scenes use
    /// their first scalar.
    fn settings(&self) -> Vec<SceneSettings> {
        let base = SceneSettings {
            tf: self.tf.clone().map(TfSetting::Spec),
            density: self.density,
            device: self.device.clone(),
            ..Default::default()
        };
        let lone_synthetic = self.mesh.is_none() && self.synthetic.len() == 1;
        let mut v: Vec<SceneSettings> = self
            .synthetic
            .iter()
            .map(|n| SceneSettings {
                synthetic: Some(n.clone()),
                scalar: if lone_synthetic {
                    self.scalar.clone()
                } else {
                    None
                },
                ..base.clone()
            })
            .collect();
        if let Some(m) = &self.mesh {
            v.push(SceneSettings {
                mesh: Some(m.clone()),
                solution: self.solution.clone(),
                format: self.format.clone(),
                scalar: self.scalar.clone(),
                ..base.clone()
            });
        }
        v
    }
}

#[derive(Args)]
struct BenchArgs {
    #[command(flatten)]
    source: SourceArgs,
    /// The paper's scaling series instead: cube:12 … cube:88 (≈10K … 4.1M tets).
    #[arg(long)]
    scaling: bool,
    /// Paths: legacy-f32, legacy-i16, modern.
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
    /// Timed frames per configuration (medians are over these).
    #[arg(long, default_value_t = 10)]
    frames: usize,
    /// Untimed frames first.
    #[arg(long, default_value_t = 2)]
    warmup: usize,
    /// Where the vertex data lives: device (device-local), host (host-visible), both.
    #[arg(long, default_value = "device")]
    vertex_memory: String,
    /// Skip the rasterization-ceiling measurement.
    #[arg(long)]
    no_ceiling: bool,
    /// Also write the Markdown table here.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Plot tets/s against tets per path (SVG).
    #[arg(long)]
    plot: Option<PathBuf>,
    #[arg(long)]
    json: bool,
    #[arg(long)]
    csv: bool,
}

#[derive(Args)]
struct SweepArgs {
    #[command(flatten)]
    source: SourceArgs,
    /// Optical model.
    #[arg(long, default_value = "emission")]
    model: String,
    /// Image size WxH.
    #[arg(long, default_value = "256x256")]
    size: String,
    /// Default camera turned by AZ,EL degrees (the compared view).
    #[arg(long, value_parser = parse2, default_value = "30,25")]
    view: [f64; 2],
    #[arg(long, default_value_t = 5)]
    frames: usize,
    #[arg(long, default_value_t = 1)]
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
    /// Write the error as a colour-mapped PNG with a legend.
    #[arg(long)]
    heatmap: Option<PathBuf>,
    #[arg(long)]
    json: bool,
}

fn render(a: RenderArgs) -> Result<()> {
    let file = match &a.scene {
        Some(p) => SceneSettings::from_file(p)?,
        None => SceneSettings::default(),
    };
    let scene = Scene::resolve(file.merge(a.settings))?;
    let out = cellproj::render::render(&scene)?;
    if let Some(p) = &scene.out {
        // The camera (GUIDE.md §3) and what made the image go into its metadata.
        let camera = out.report.camera.map(|c| c.describe()).unwrap_or_default();
        let meta = [
            ("cellproj-camera", camera),
            ("cellproj-path", out.report.path.clone()),
            ("cellproj-model", out.report.model.clone()),
            ("cellproj-mesh", out.report.mesh.clone()),
            ("cellproj-device", out.report.device.clone()),
        ];
        out.image.write_png(p, scene.model, &meta)?;
    }
    if let Some(p) = &scene.raw {
        out.image.write_npy(p)?;
    }
    let mut text = out.report.text();
    for (what, p) in [("image", &scene.out), ("raw values", &scene.raw)] {
        if let Some(p) = p {
            text += &format!("\nwrote {what} to {}", p.display());
        }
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
    let bar = indicatif::ProgressBar::new(0);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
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

fn bench(a: &BenchArgs) -> Result<()> {
    use cellproj::bench::{self, BenchPath, BenchSpec};
    use cellproj::gpu::MemoryKind;
    let mut scenes = a.source.settings();
    if a.scaling {
        scenes = [12, 16, 24, 32, 44, 56, 70, 88]
            .iter()
            .map(|n| SceneSettings {
                synthetic: Some(format!("cube:{n}")),
                scalar: a.source.scalar.clone(),
                ..Default::default()
            })
            .collect();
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
            .map(|m| cellproj::optics::Model::parse(m))
            .collect::<cellproj::Result<_>>()?,
        sizes: a
            .sizes
            .iter()
            .map(|s| cellproj::scene::parse_size(s))
            .collect::<cellproj::Result<_>>()?,
        memories,
        frames: a.frames,
        warmup: a.warmup,
        ceiling: !a.no_ceiling,
        device: a.source.device.clone(),
    };
    let report = with_progress(|p| bench::run(&spec, p))?;
    let md = report.markdown();
    if let Some(p) = &a.out {
        write_text(p, &md)?;
    }
    if let Some(p) = &a.plot {
        let mut series: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
        for r in &report.rows {
            let name = format!("{} {}", r.path, r.model);
            match series.iter_mut().find(|s| s.0 == name) {
                Some(s) => s.1.push((r.tets as f64, r.tets_per_s)),
                None => series.push((name, vec![(r.tets as f64, r.tets_per_s)])),
            }
        }
        bench::plot::lines(
            p,
            &format!("tets/s against mesh size — {}", report.device),
            "tets",
            "tets/s",
            &series,
        )?;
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
    let grid = sweep::grid();
    let report = with_progress(|p| sweep::run(&base, &grid, a.frames, a.warmup, p))?;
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
    let ia = Image::read_npy(&a.a)?;
    let ib = Image::read_npy(&a.b)?;
    let m = cellproj::metrics::compare(&ia, &ib, a.channel, a.tol)?;
    if let Some(h) = &a.heatmap {
        cellproj::metrics::write_heatmap(&ia, &ib, a.channel, h)?;
    }
    if a.json {
        println!("{}", serde_json::to_string(&m)?);
    } else {
        println!("{}", m.text());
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
    let t0 = Instant::now();
    let (source, mesh) = match (&a.mesh, &a.synthetic) {
        (Some(p), None) => {
            let format = a.format.as_deref().map(Format::parse).transpose()?;
            let m = mesh::load(
                p,
                &LoadOptions {
                    format,
                    solution: a.solution.clone(),
                },
            )?;
            (p.display().to_string(), m)
        }
        (None, Some(s)) => (format!("synthetic {s}"), cellproj::synth::build(s)?),
        _ => {
            return Err(cellproj::Error::usage("info needs a MESH file or --synthetic NAME").into())
        }
    };
    let info = MeshInfo::new(source, &mesh, t0.elapsed().as_secs_f64() * 1e3);
    if a.json {
        println!("{}", serde_json::to_string(&info)?);
    } else {
        println!("{}", info.text());
    }
    Ok(())
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Some(Command::Info(a)) => info(a),
        Some(Command::Render(a)) => render(*a),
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
