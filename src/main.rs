//! The `cellproj` command line: parse, call the library, print.

use anyhow::Result;
use cellproj::info::MeshInfo;
use cellproj::mesh::{self, Format, LoadOptions};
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
        None => info(InfoArgs {
            mesh: None,
            solution: None,
            format: None,
            synthetic: Some(cellproj::synth::DEFAULT_SCENE.into()),
            json: false,
        }),
    }
}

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
