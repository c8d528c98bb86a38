//! Choosing a reader by the file's name or `--format`: the one module that knows
//! every reader. The readers share `cursor.rs`, which knows none of them.

use super::TetMesh;
use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    Vtk,
    Vtu,
    /// VTK's partitioned grid: a `.pvtu` naming `.vtu` pieces.
    Pvtu,
    Plot3d,
    Gmsh,
    Tetgen,
}

impl Format {
    pub const NAMES: &'static str = "vtk, vtu, pvtu, plot3d, msh, tetgen";

    pub fn parse(s: &str) -> Result<Format> {
        match s.to_ascii_lowercase().as_str() {
            "vtk" => Ok(Format::Vtk),
            "vtu" => Ok(Format::Vtu),
            "pvtu" => Ok(Format::Pvtu),
            "plot3d" | "p3d" | "xyz" | "bin" => Ok(Format::Plot3d),
            "msh" | "gmsh" => Ok(Format::Gmsh),
            "tetgen" | "node" | "ele" => Ok(Format::Tetgen),
            other => Err(Error::usage(format!(
                "unknown mesh format '{other}' (known: {})",
                Format::NAMES
            ))),
        }
    }

    /// By extension: `.vtk`, `.vtu`, `.pvtu`, `.msh`, `.node`/`.ele`, `.xyz`/`.bin`/`.p3d`/`.g` (PLOT3D).
    pub fn from_path(path: &Path) -> Result<Format> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase())
            .unwrap_or_default();
        match ext.as_str() {
            "vtk" => Ok(Format::Vtk),
            "vtu" => Ok(Format::Vtu),
            "pvtu" => Ok(Format::Pvtu),
            "msh" => Ok(Format::Gmsh),
            "node" | "ele" => Ok(Format::Tetgen),
            "xyz" | "bin" | "p3d" | "g" | "x" => Ok(Format::Plot3d),
            _ => Err(Error::usage(format!(
                "{}: cannot tell the mesh format from the extension; pass --format ({})",
                path.display(),
                Format::NAMES
            ))),
        }
    }
}

#[derive(Debug, Clone, Default)]
pub struct LoadOptions {
    pub format: Option<Format>,
    /// PLOT3D solution (q) file.
    pub solution: Option<PathBuf>,
}

/// Reads and validates a mesh file.
pub fn load(path: &Path, opts: &LoadOptions) -> Result<TetMesh> {
    let format = match opts.format {
        Some(f) => f,
        None => Format::from_path(path)?,
    };
    if opts.solution.is_some() && format != Format::Plot3d {
        return Err(Error::usage("--solution applies to PLOT3D grids only"));
    }
    match format {
        Format::Vtk => super::vtk::read(path),
        Format::Vtu => super::vtu::read(path),
        Format::Pvtu => super::pvtu::read(path),
        Format::Plot3d => super::plot3d::read(path, opts.solution.as_deref()),
        Format::Gmsh => super::gmsh::read(path),
        Format::Tetgen => super::tetgen::read(path),
    }
}
