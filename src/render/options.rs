//! The GPU paths' knobs, parsed from a scene's settings with their defaults.

use crate::error::{Error, Result};
use crate::gpu::{Filter, TexelFormat};
use crate::layout::legacy::{EdgeFix, VertexFormat};
use crate::scene::SceneSettings;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ComponentSelect {
    /// Conditional-set instructions build a one-hot mask (Fig. 5).
    Slt,
    /// An address register indexes a constant array (Fig. 6).
    Arl,
}

#[derive(Debug, Clone, PartialEq)]
pub struct GpuOptions {
    pub device: Option<String>,
    pub min_texture: u32,
    pub min_format: TexelFormat,
    pub min_filter: Filter,
    pub table: u32,
    pub table_format: TexelFormat,
    pub framebuffer: TexelFormat,
    pub vertex_format: VertexFormat,
    pub edge_fix: EdgeFix,
    pub big_value: f64,
    pub component_select: ComponentSelect,
}

/// Defaults (docs/legacy.md explains them): the GeForce3's 128³ 8-bit minimum
/// texture, a 128-texel rgba16f table, an rgba32f framebuffer, the paper's f32
/// records with its edge fix, and B = 1000.
pub const DEFAULT_MIN_TEXTURE: u32 = 128;
pub const DEFAULT_TABLE: u32 = 128;
pub const DEFAULT_BIG_VALUE: f64 = 1000.0;

impl GpuOptions {
    pub fn from_settings(s: &SceneSettings) -> Result<GpuOptions> {
        let faithful = s.faithful.unwrap_or(false);
        let fmt = |v: &Option<String>, what: &str, default: TexelFormat| -> Result<TexelFormat> {
            v.as_deref()
                .map(|x| TexelFormat::parse(x, what))
                .transpose()
                .map(|f| f.unwrap_or(default))
        };
        let min_format = fmt(&s.min_format, "--min-format", TexelFormat::R8)?;
        if min_format.channels() != 1 {
            return Err(Error::usage("--min-format must be r8, r16 or r32f"));
        }
        let table_format = fmt(
            &s.table_format,
            "--table-format",
            if faithful {
                TexelFormat::Rgba8
            } else {
                TexelFormat::Rgba16f
            },
        )?;
        let framebuffer = fmt(
            &s.framebuffer,
            "--framebuffer",
            if faithful {
                TexelFormat::Rgba8
            } else {
                TexelFormat::Rgba32f
            },
        )?;
        for (f, what) in [
            (table_format, "--table-format"),
            (framebuffer, "--framebuffer"),
        ] {
            if f.channels() != 4 {
                return Err(Error::usage(format!(
                    "{what} must be rgba8, rgba16f or rgba32f"
                )));
            }
        }
        let min_texture = s.min_texture.unwrap_or(DEFAULT_MIN_TEXTURE);
        if !(2..=512).contains(&min_texture) {
            return Err(Error::usage(format!(
                "--min-texture {min_texture}: must be 2..=512"
            )));
        }
        let table = s.table.unwrap_or(DEFAULT_TABLE);
        if !(2..=4096).contains(&table) {
            return Err(Error::usage(format!("--table {table}: must be 2..=4096")));
        }
        let big_value = s.big_value.unwrap_or(DEFAULT_BIG_VALUE);
        if !(1.0..=1e6).contains(&big_value) {
            return Err(Error::usage(format!(
                "--big-value {big_value}: must be in [1, 1e6] (units of the tet's max edge)"
            )));
        }
        Ok(GpuOptions {
            device: s.device.clone(),
            min_texture,
            min_format,
            min_filter: s
                .min_filter
                .as_deref()
                .map(Filter::parse)
                .transpose()?
                .unwrap_or(Filter::Linear),
            table,
            table_format,
            framebuffer,
            vertex_format: s
                .vertex_format
                .as_deref()
                .map(VertexFormat::parse)
                .transpose()?
                .unwrap_or(VertexFormat::F32),
            edge_fix: s
                .edge_fix
                .as_deref()
                .map(EdgeFix::parse)
                .transpose()?
                .unwrap_or(EdgeFix::On),
            big_value,
            component_select: match s.component_select.as_deref() {
                None | Some("slt") => ComponentSelect::Slt,
                Some("arl") => ComponentSelect::Arl,
                Some(other) => {
                    return Err(Error::usage(format!(
                        "--component-select '{other}': expected slt or arl"
                    )))
                }
            },
        })
    }
}
