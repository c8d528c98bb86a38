//! The paths' knobs, typed ([`Knobs`]), and their table ([`KNOBS`], spec.rs):
//! each declared once with its flag, default, check, sweep values, viewer key and
//! bench paths. Every flag's error names the flag, before any mesh is read.

mod spec;
mod split;
pub use spec::{about, bench_variants, knob, BenchVariant, KnobSpec, KNOBS};
pub use split::{SplitPoint, SplitProfile};

use crate::error::{Error, Result};
use crate::gpu::{Filter, MemoryKind, TexelFormat};
use crate::layout::legacy::{EdgeFix, VertexFormat};
use crate::optics::Model;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ComponentSelect {
    /// Conditional-set instructions build a one-hot mask (Fig. 5).
    Slt,
    /// An address register indexes a constant array (Fig. 6).
    Arl,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Integration {
    /// The pre-integrated tables of the legacy path.
    Table,
    /// Closed forms per TF piece in the fragment shader (no table; exact up to f32).
    Analytic,
}

impl Integration {
    pub fn name(self) -> &'static str {
        match self {
            Integration::Table => "table",
            Integration::Analytic => "analytic",
        }
    }
}

/// The visibility order of the cells (`--sort`), for models that need one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sort {
    /// Williams' MPVO from the face adjacency (exact for convex acyclic meshes).
    Mpvo,
    /// A radix sort of the cells' centroid depths (what VTK's PT mapper does).
    Centroid,
    /// Unsorted on purpose, to show the error.
    None,
}

/// Where the centroid sort runs (`--sort-device`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SortDevice {
    /// The one measured faster on this kind of device (docs/results.md).
    Auto,
    Cpu,
    Gpu,
}

/// How the compute path accumulates (`--accumulate`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Accumulate {
    /// 32-bit fixed-point integer atomics: sums in any order give the same bits.
    Fixed,
    /// f32 atomic adds (VK_EXT_shader_atomic_float): rounding depends on the order.
    Float,
}

impl Accumulate {
    pub fn name(self) -> &'static str {
        name_of(self)
    }
}

/// Where the compute path sends the tets over `--compute-max-px` (`--large-tets`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LargeTets {
    /// The modern raster pass, into its own target, combined after.
    Raster,
    /// A compute work group each, a subgroup wide: its invocations share the
    /// tet's pixels.
    Group,
}

impl LargeTets {
    pub fn name(self) -> &'static str {
        name_of(self)
    }
}

/// Where the modern path's fragment stage gets Eq. 3's ray–plane terms (`--segment`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Segment {
    /// The vertex stage evaluates them for the ray through each vertex and the
    /// rasterizer interpolates them (they are affine in screen space): no
    /// memory reads per fragment.
    Interpolated,
    /// The fragment stage reads the tet's four planes and its linear field
    /// from the buffer and intersects its own ray with them.
    Gathered,
}

impl Segment {
    pub fn name(self) -> &'static str {
        name_of(self)
    }
}

/// Where the modern path's orthographic hull pass gets each cell's footprint
/// corners (`--hull-corners`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HullCorners {
    /// A compute pre-pass computes a cell's four corners once, on every thread;
    /// the vertex stage streams them.
    Compute,
    /// The vertex stage computes each corner (loading and projecting the cell
    /// for each of its four corners).
    Vertex,
}

impl HullCorners {
    pub fn name(self) -> &'static str {
        name_of(self)
    }
}

/// How the modern and compute paths' shaders read the per-cell arrays (the
/// points, indices, planes and linear fields; `--cell-reads`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CellReads {
    /// As storage buffers.
    Storage,
    /// As uniform texel buffers (`texelFetch`): the same bytes, fetched as texels,
    /// where the device has them and each chunk's arrays fit a view (else as
    /// storage, the report's note says why).
    Texels,
}

impl CellReads {
    pub fn name(self) -> &'static str {
        name_of(self)
    }
}

/// The compute path's default footprint limit, pixels (docs/results.md measures it).
pub const DEFAULT_COMPUTE_MAX_PX: u32 = 256;
/// The largest footprint limit: every tet in compute.
pub const MAX_COMPUTE_MAX_PX: u32 = 1 << 28;

/// Every knob of the paths, typed.
#[derive(Debug, Clone, PartialEq)]
pub struct Knobs {
    pub device: Option<String>,
    pub min_texture: u32,
    pub min_format: TexelFormat,
    pub min_filter: Filter,
    pub table: u32,
    /// Why the model chose the table's size, where `--table` was not given.
    pub table_why: Option<&'static str>,
    pub table_format: TexelFormat,
    pub framebuffer: TexelFormat,
    pub vertex_format: VertexFormat,
    pub edge_fix: EdgeFix,
    pub big_value: f64,
    pub component_select: ComponentSelect,
    /// `None` = not given (the modern path then uses tables; the legacy path
    /// refuses a given one).
    pub integration: Option<Integration>,
    /// Keep `A·x + B·y + C·z + D ≥ 0`.
    pub clip: Vec<[f64; 4]>,
    pub faithful: bool,
    /// Legacy isosurfaces: the table's opaque band widened by this many texels.
    pub iso_thicken: f64,
    /// Where the GPU paths' one buffer lives (the benchmark measures both).
    pub memory: MemoryKind,
    /// `None` = not given: the most accurate order the mesh allows.
    pub sort: Option<Sort>,
    pub sort_device: SortDevice,
    pub accumulate: Accumulate,
    pub large_tets: LargeTets,
    /// Modern path: where the fragment stage gets the segment's terms; `None`
    /// = not given: the projection chooses ([`Knobs::segment_for`]).
    pub segment: Option<Segment>,
    /// Compute path: the split measured on a device (`--split-profile`: the
    /// file as given, its contents), whose threshold is `compute_max_px`'s default.
    pub split: Option<(String, SplitProfile)>,
    /// Compute path: tets whose footprint exceeds this many pixels are rasterized.
    pub compute_max_px: u32,
    /// Modern path: where the hull pass's corners are computed.
    pub hull_corners: HullCorners,
    /// Modern and compute paths: how the shaders read the per-cell arrays.
    pub cell_reads: CellReads,
    /// A bound probe (`bench --paths probe-…`): the path's shader with part of its
    /// per-pixel work left out. Never set by a scene.
    pub probe: Option<Probe>,
}

/// A bound probe: a shader variant in glsl/ (`PROBE_…`) that leaves out part of a
/// path's per-fragment work, so that the docs' bounds are measured by a committed
/// command. Each is a bench path (`bench --paths probe-…`), never a default.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Probe {
    /// The modern path's hull (its vertex stage whole) with a constant fragment:
    /// what its geometry and rasterization cost (also the `ceiling-hull` row).
    HullConstant,
    /// The modern path's hull with its table fetch alone: s_f and s_b from the
    /// interpolated scalar terms, no segment (Eq. 3) computed.
    HullTable,
    /// The legacy chain with its 3D minimum-texture fetch alone (the dot products
    /// and the dependent table fetch left out).
    Legacy3d,
    /// The compute path's per-pixel work without the table fetch (a constant
    /// segment colour).
    ComputeNoTable,
}

impl Probe {
    /// The shader define that selects the variant.
    pub fn define(self) -> (String, String) {
        let name = match self {
            Probe::HullConstant => "PROBE_HULL_CONSTANT",
            Probe::HullTable => "PROBE_HULL_TABLE",
            Probe::Legacy3d => "PROBE_LEGACY_3D",
            Probe::ComputeNoTable => "PROBE_COMPUTE_NO_TABLE",
        };
        (name.into(), "1".into())
    }

    /// The bench path's name.
    pub fn name(self) -> &'static str {
        match self {
            Probe::HullConstant => "probe-hull-constant",
            Probe::HullTable => "probe-hull-table",
            Probe::Legacy3d => "probe-legacy-3d",
            Probe::ComputeNoTable => "probe-compute-no-table",
        }
    }

    /// The path whose shader the variant is of (the compute path's raster part, a
    /// modern renderer, leaves the compute probe out).
    pub fn path(self) -> &'static str {
        match self {
            Probe::HullConstant | Probe::HullTable => "modern",
            Probe::Legacy3d => "legacy",
            Probe::ComputeNoTable => "compute",
        }
    }

    /// The variant's define where `path` is the probe's, after checking that it
    /// exists for `model` with `knobs`: the table probes need a model with a table,
    /// read with table integration (and, on the hull, the interpolated segment
    /// terms). `None` on another path.
    pub fn define_for(
        probe: Option<Probe>,
        path: &str,
        model: Model,
        knobs: &Knobs,
    ) -> Result<Option<(String, String)>> {
        match probe {
            Some(p) if p.path() == path => p.check(model, knobs).map(|()| Some(p.define())),
            _ => Ok(None),
        }
    }

    fn check(self, model: Model, knobs: &Knobs) -> Result<()> {
        let table = matches!(self, Probe::HullTable | Probe::ComputeNoTable);
        let has_table = model.spec().integrates()
            && knobs.integration != Some(Integration::Analytic)
            && (self != Probe::HullTable || knobs.segment != Some(Segment::Gathered))
            && model.refusal(self.path()).is_none();
        if table && !has_table {
            return Err(Error::usage(format!(
                "{} leaves out the table fetch of a model that has one (emission, absorption, mip{}), with table integration{}; not {} with these knobs",
                self.name(),
                if self == Probe::HullTable { ", volume" } else { "" },
                if self == Probe::HullTable { " and interpolated segments" } else { "" },
                model.name()
            )));
        }
        Ok(())
    }
}

/// Defaults (docs/legacy.md explains them): a 64³ 16-bit minimum texture (the
/// GeForce3's 128³ 8-bit one with `--faithful`: 3× the error, measured, in four
/// times the memory), a 128-texel rgba16f table, an rgba32f framebuffer, the
/// paper's f32 records with its edge fix, and B = 1000.
pub const DEFAULT_MIN_TEXTURE: u32 = 64;
/// The paper's minimum texture (§4.1), the default with `--faithful`.
pub const FAITHFUL_MIN_TEXTURE: u32 = 128;
pub const DEFAULT_TABLE: u32 = 128;
/// The legacy isosurface table's size when `--table` is not given: 128 texels
/// widen a surface by up to 3.7% of its pixels where the field stays within a
/// texel of an isovalue; 1024 keep that under the 1% bar on the measured scenes
/// (docs/legacy.md), for 8 MB and ~50 ms of table building once.
pub const ISO_TABLE: u32 = 1024;
/// Why [`ISO_TABLE`] was chosen, as the report's note says it.
pub const ISO_TABLE_WHY: &str = "chosen for isosurfaces: 128 texels widen the surface by up to 3.7% of its pixels, 1024 keep it under 1%; --table sets it";
pub const DEFAULT_BIG_VALUE: f64 = 1000.0;
/// The isosurface table's thickening in texels (docs/results.md measures it).
pub const DEFAULT_ISO_THICKEN: f64 = 0.5;
/// At most this many clip planes (the modern path's uniform block holds them).
pub const MAX_CLIP_PLANES: usize = 16;

/// `value` of `flag` as one of `choices` (name, value).
pub fn choose<T: Copy>(flag: &str, value: &str, choices: &[(&str, T)]) -> Result<T> {
    choices
        .iter()
        .find(|(n, _)| *n == value)
        .map(|(_, v)| *v)
        .ok_or_else(|| {
            let names: Vec<&str> = choices.iter().map(|(n, _)| *n).collect();
            Error::usage(format!("{flag} '{value}': expected {}", names.join(", ")))
        })
}

/// A texel format of `flag` among `allowed`.
pub fn texel_format(flag: &str, value: &str, allowed: &[TexelFormat]) -> Result<TexelFormat> {
    let choices: Vec<(&str, TexelFormat)> = allowed.iter().map(|f| (f.name(), *f)).collect();
    choose(flag, value, &choices)
}

pub const SINGLE_CHANNEL: [TexelFormat; 3] = [TexelFormat::R8, TexelFormat::R16, TexelFormat::R32f];
pub const RGBA: [TexelFormat; 3] = [
    TexelFormat::Rgba8,
    TexelFormat::Rgba16f,
    TexelFormat::Rgba32f,
];

/// A knob whose values are names: its flag and each name with its value.
pub trait Named: Copy + 'static {
    const FLAG: &'static str;
    const CHOICES: &'static [(&'static str, Self)];
    /// The value of a name, or an error naming the flag and the choices.
    fn parse(value: &str) -> Result<Self> {
        choose(Self::FLAG, value, Self::CHOICES)
    }
}

macro_rules! named {
    ($($ty:ty, $flag:literal: $($name:literal => $val:expr),+;)+) => {
        $(impl Named for $ty {
            const FLAG: &'static str = $flag;
            const CHOICES: &'static [(&'static str, Self)] = &[$(($name, $val)),+];
        })+
    };
}

#[rustfmt::skip]
named! {
    VertexFormat, "--vertex-format": "f32" => VertexFormat::F32, "i16" => VertexFormat::I16;
    EdgeFix, "--edge-fix": "off" => EdgeFix::Off, "on" => EdgeFix::On, "full" => EdgeFix::Full;
    Integration, "--integration": "table" => Integration::Table, "analytic" => Integration::Analytic;
    Filter, "--min-filter": "linear" => Filter::Linear, "nearest" => Filter::Nearest;
    ComponentSelect, "--component-select": "slt" => ComponentSelect::Slt, "arl" => ComponentSelect::Arl;
    Sort, "--sort": "mpvo" => Sort::Mpvo, "centroid" => Sort::Centroid, "none" => Sort::None;
    SortDevice, "--sort-device": "auto" => SortDevice::Auto, "cpu" => SortDevice::Cpu, "gpu" => SortDevice::Gpu;
    Accumulate, "--accumulate": "fixed" => Accumulate::Fixed, "float" => Accumulate::Float;
    Segment, "--segment": "interpolated" => Segment::Interpolated, "gathered" => Segment::Gathered;
    LargeTets, "--large-tets": "raster" => LargeTets::Raster, "group" => LargeTets::Group;
    HullCorners, "--hull-corners": "compute" => HullCorners::Compute, "vertex" => HullCorners::Vertex;
    CellReads, "--cell-reads": "texels" => CellReads::Texels, "storage" => CellReads::Storage;
}

impl Sort {
    pub fn name(self) -> &'static str {
        name_of(self)
    }
}

impl SortDevice {
    pub fn name(self) -> &'static str {
        name_of(self)
    }
}

/// The flag value naming `v`.
pub fn name_of<T: Named + PartialEq>(v: T) -> &'static str {
    T::CHOICES
        .iter()
        .find(|(_, x)| *x == v)
        .map(|(n, _)| *n)
        .unwrap_or("?")
}

/// A given number, else the default, within `range` (NaN is not).
pub fn within<T: PartialOrd + std::fmt::Display + Copy>(
    flag: &str,
    v: Option<T>,
    default: T,
    range: std::ops::RangeInclusive<T>,
    unit: &str,
) -> Result<T> {
    let v = v.unwrap_or(default);
    if range.contains(&v) {
        Ok(v)
    } else {
        let shown = format!("{v}");
        let shown = match shown.parse::<f64>() {
            Ok(x) => crate::error::short(x),
            Err(_) => shown,
        };
        Err(Error::usage(format!(
            "{flag} {shown}: must be in [{}, {}]{unit}",
            range.start(),
            range.end()
        )))
    }
}

/// The minimum texture's size and the formats a scene gets unless it names
/// them: the defaults, or the paper's GeForce3 ones (`--faithful`).
pub struct StorageDefaults {
    pub min_texture: u32,
    pub min_format: TexelFormat,
    pub table_format: TexelFormat,
    pub framebuffer: TexelFormat,
}

impl StorageDefaults {
    pub fn of(faithful: bool) -> StorageDefaults {
        if faithful {
            StorageDefaults {
                min_texture: FAITHFUL_MIN_TEXTURE,
                min_format: TexelFormat::R8,
                table_format: TexelFormat::Rgba8,
                framebuffer: TexelFormat::Rgba8,
            }
        } else {
            StorageDefaults {
                min_texture: DEFAULT_MIN_TEXTURE,
                min_format: TexelFormat::R16,
                table_format: TexelFormat::Rgba16f,
                framebuffer: TexelFormat::Rgba32f,
            }
        }
    }
}

/// A change of a built path's knobs that it may take without being rebuilt (the
/// viewer's keys; [`KnobSpec::retune`]).
#[derive(Debug, Clone, PartialEq)]
pub enum Retune {
    Sort(Sort),
    MinTexture(u32),
    /// The scene's isovalues moved (not a knob: the viewer's `+` and `-`).
    Isovalues,
}

impl Knobs {
    /// The modern path's segment terms under a projection, and why, where the
    /// projection chose them (`--segment` not given): interpolated where they
    /// keep the thickness bar (1e-4), the planes gathered per fragment under
    /// perspective, where the interpolated terms do not.
    pub fn segment_for(&self, perspective: bool) -> (Segment, Option<&'static str>) {
        match self.segment {
            Some(s) => (s, None),
            None if perspective => (
                Segment::Gathered,
                Some("chosen for the perspective projection: its interpolated terms lose up to 5e-4 of a thickness (bar 1e-4), the planes gathered per fragment keep it; --segment interpolated is faster"),
            ),
            None => (Segment::Interpolated, None),
        }
    }

    /// The GeForce3 formats everywhere and the paper's minimum texture (`--faithful`).
    pub fn set_faithful(&mut self) {
        let d = StorageDefaults::of(true);
        self.faithful = true;
        self.min_texture = d.min_texture;
        self.min_format = d.min_format;
        self.table_format = d.table_format;
        self.framebuffer = d.framebuffer;
    }
}
