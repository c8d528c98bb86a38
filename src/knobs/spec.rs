//! Every knob of the paths declared once ([`KNOBS`]): its scene-file key (its flag is
//! the key in kebab case), the help its flag prints, its default, the check of a
//! given value, the values `sweep` tries, the viewer's key and the `bench` paths it
//! makes. `Scene::resolve` sets the knobs through this table, `sweep` builds its
//! grids from the values, the viewer its keys and help, `bench --paths` its names;
//! none of them lists a knob's values itself. A knob's flag and scene-file key are
//! one line of `settings!` (scene/settings.rs), whose `knobs` section a test holds
//! to this table; its typed value is a field of [`Knobs`].

use super::*;
use crate::error::{Error, Result};
use crate::gpu::{Filter, TexelFormat};
use crate::layout::legacy::{EdgeFix, VertexFormat};
use crate::optics::{Model, TableKind};

/// One knob.
pub struct KnobSpec {
    /// The scene file's key; the flag is [`KnobSpec::flag`].
    pub key: &'static str,
    /// What its flag's help says.
    pub about: &'static str,
    /// What the viewer's help and title call it.
    pub label: &'static str,
    /// What reads it (the paths, or the model), as the viewer's help says.
    pub scope: &'static str,
    /// A flag without a value (`--faithful`): true when given.
    pub switch: bool,
    /// Sets the knob from a given value, checked (the error names the flag), or to
    /// its default (`None`), which may depend on the model and on `--faithful`
    /// (set first).
    set: fn(&mut Knobs, Option<&str>, Model) -> Result<()>,
    /// The value in effect, as the flag takes it (under a perspective projection
    /// where that decides it).
    now: fn(&Knobs, bool) -> String,
    /// The values `sweep` tries.
    pub sweep: &'static [&'static str],
    /// The viewer's key: one key cycles through the values; two (`"[]"`) step
    /// down and up through them.
    pub view: Option<(&'static str, &'static [&'static str])>,
    /// The change a built path takes in place (the viewer retunes, not rebuilds).
    pub retune: Option<fn(&Knobs) -> Retune>,
    /// The `bench` paths the knob makes: a path with the knob set.
    pub bench: &'static [BenchVariant],
}

/// A `bench` path that is a registered path with one knob set (`legacy-i16`,
/// `modern-gathered`, …).
#[derive(Debug, PartialEq, Eq)]
pub struct BenchVariant {
    /// Its `bench --paths` name.
    pub name: &'static str,
    /// The registered path it draws with (`paths::ALL`).
    pub path: &'static str,
    /// The value it sets of the knob that declares it.
    pub value: &'static str,
}

/// Knobs are one each by key.
impl PartialEq for KnobSpec {
    fn eq(&self, other: &Self) -> bool {
        self.key == other.key
    }
}

impl Eq for KnobSpec {}

impl std::fmt::Debug for KnobSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.flag())
    }
}

impl KnobSpec {
    /// Its flag: `--` and the key in kebab case.
    pub fn flag(&self) -> String {
        format!("--{}", self.key.replace('_', "-"))
    }
    /// Sets it on `k` from `value` (checked; the error names the flag), or to its
    /// default for `model`.
    pub fn set(&self, k: &mut Knobs, value: Option<&str>, model: Model) -> Result<()> {
        (self.set)(k, value, model)
    }
    /// The value in effect on `k`, as the flag takes it.
    pub fn now(&self, k: &Knobs, perspective: bool) -> String {
        (self.now)(k, perspective)
    }
}

/// The knob of scene-file key `key`.
pub fn knob(key: &str) -> Option<&'static KnobSpec> {
    KNOBS.iter().find(|k| k.key == key)
}

/// The help of knob `key`'s flag (clap reads it; a knob missing here is a test's
/// failure, not a user's).
pub fn about(key: &str) -> &'static str {
    knob(key).map_or("(undeclared knob)", |k| k.about)
}

/// A given name of `T`, else the default.
fn named<T: Named>(v: Option<&str>, default: T) -> Result<T> {
    Ok(v.map(T::parse).transpose()?.unwrap_or(default))
}

/// A given number of `flag` (clap and the scene file have typed it; a sweep's
/// value is checked here), else `None`.
fn number<T: std::str::FromStr>(flag: &str, v: Option<&str>) -> Result<Option<T>> {
    v.map(|s| {
        s.parse::<T>()
            .map_err(|_| Error::usage(format!("{flag} '{s}': expected a number")))
    })
    .transpose()
}

fn format_of(
    flag: &str,
    v: Option<&str>,
    allowed: &[TexelFormat],
    default: TexelFormat,
) -> Result<TexelFormat> {
    Ok(v.map(|x| texel_format(flag, x, allowed))
        .transpose()?
        .unwrap_or(default))
}

const FORMATS_RGBA: &[&str] = &["rgba8", "rgba16f", "rgba32f"];

/// The knobs, in the order a scene sets them (`--faithful` first: it changes
/// the storage defaults of those after it).
pub static KNOBS: [KnobSpec; 22] = [
    KnobSpec {
        key: "faithful",
        about: "GeForce3 formats everywhere (the paper's 128³ r8 minimum texture, rgba8 tables and framebuffer)",
        label: "GeForce3 formats",
        scope: "legacy",
        switch: true,
        set: |k, v, _| {
            match v {
                Some("true") => k.set_faithful(),
                None | Some("false") => k.faithful = false,
                Some(x) => return Err(Error::usage(format!("--faithful '{x}': expected true or false"))),
            }
            Ok(())
        },
        now: |k, _| k.faithful.to_string(),
        sweep: &["true"],
        view: None,
        retune: None,
        bench: &[],
    },
    KnobSpec {
        key: "min_texture",
        about: "Minimum texture resolution N (N³ texels; default 64, 128 with --faithful)",
        label: "minimum texture",
        scope: "legacy",
        switch: false,
        set: |k, v, _| {
            let d = StorageDefaults::of(k.faithful).min_texture;
            k.min_texture = within("--min-texture", number("--min-texture", v)?, d, 2..=512, "")?;
            Ok(())
        },
        now: |k, _| k.min_texture.to_string(),
        sweep: &["16", "32", "64", "128", "256"],
        view: Some(("[]", &["16", "32", "64", "128", "256", "512"])),
        retune: Some(|k| Retune::MinTexture(k.min_texture)),
        bench: &[],
    },
    KnobSpec {
        key: "min_format",
        about: "Minimum texture format: r8, r16, r32f (default r16, r8 with --faithful)",
        label: "minimum texture format",
        scope: "legacy",
        switch: false,
        set: |k, v, _| {
            let d = StorageDefaults::of(k.faithful).min_format;
            k.min_format = format_of("--min-format", v, &SINGLE_CHANNEL, d)?;
            Ok(())
        },
        now: |k, _| k.min_format.name().into(),
        sweep: &["r8", "r16", "r32f"],
        view: None,
        retune: None,
        bench: &[],
    },
    KnobSpec {
        key: "min_filter",
        about: "Minimum texture filter: linear, nearest",
        label: "minimum texture filter",
        scope: "legacy",
        switch: false,
        set: |k, v, _| {
            k.min_filter = named(v, Filter::Linear)?;
            Ok(())
        },
        now: |k, _| name_of(k.min_filter).into(),
        sweep: &["linear", "nearest"],
        view: None,
        retune: None,
        bench: &[],
    },
    KnobSpec {
        key: "table",
        about: "Pre-integration table resolution N",
        label: "table",
        scope: "every path's tables",
        switch: false,
        set: |k, v, model| {
            let iso = v.is_none() && model.spec().table == TableKind::Iso;
            let d = if iso { ISO_TABLE } else { DEFAULT_TABLE };
            k.table = within("--table", number("--table", v)?, d, 2..=4096, "")?;
            k.table_why = iso.then_some(ISO_TABLE_WHY);
            Ok(())
        },
        now: |k, _| k.table.to_string(),
        sweep: &["32", "64", "128", "256"],
        view: None,
        retune: None,
        bench: &[],
    },
    KnobSpec {
        key: "table_format",
        about: "Table format: rgba8, rgba16f, rgba32f",
        label: "table format",
        scope: "every path's tables",
        switch: false,
        set: |k, v, _| {
            let d = StorageDefaults::of(k.faithful).table_format;
            k.table_format = format_of("--table-format", v, &RGBA, d)?;
            Ok(())
        },
        now: |k, _| k.table_format.name().into(),
        sweep: FORMATS_RGBA,
        view: None,
        retune: None,
        bench: &[],
    },
    KnobSpec {
        key: "framebuffer",
        about: "Framebuffer format: rgba8, rgba16f, rgba32f",
        label: "framebuffer",
        scope: "legacy, modern",
        switch: false,
        set: |k, v, _| {
            let d = StorageDefaults::of(k.faithful).framebuffer;
            k.framebuffer = format_of("--framebuffer", v, &RGBA, d)?;
            Ok(())
        },
        now: |k, _| k.framebuffer.name().into(),
        sweep: FORMATS_RGBA,
        view: None,
        retune: None,
        bench: &[],
    },
    KnobSpec {
        key: "vertex_format",
        about: "Legacy vertex format: f32 (720 B/tet), i16 (456 B/tet; 480 for sorted volume)",
        label: "records",
        scope: "legacy",
        switch: false,
        set: |k, v, _| {
            k.vertex_format = named(v, VertexFormat::F32)?;
            Ok(())
        },
        now: |k, _| k.vertex_format.name().into(),
        sweep: &["f32", "i16"],
        view: Some(("f", &["f32", "i16"])),
        retune: None,
        bench: &[
            BenchVariant {
                name: "legacy-f32",
                path: "legacy",
                value: "f32",
            },
            BenchVariant {
                name: "legacy-i16",
                path: "legacy",
                value: "i16",
            },
        ],
    },
    KnobSpec {
        key: "edge_fix",
        about: "Edge-artifact fix: off, on (the paper's), full",
        label: "edge fix",
        scope: "legacy",
        switch: false,
        set: |k, v, _| {
            k.edge_fix = named(v, EdgeFix::On)?;
            Ok(())
        },
        now: |k, _| k.edge_fix.name().into(),
        sweep: &["off", "on", "full"],
        view: Some(("e", &["off", "on", "full"])),
        retune: None,
        bench: &[],
    },
    KnobSpec {
        key: "big_value",
        about: "The \"large value\" for entering faces, in units of the tet's max edge",
        label: "large value",
        scope: "legacy",
        switch: false,
        set: |k, v, _| {
            let given = number("--big-value", v)?;
            let unit = " (units of the tet's max edge)";
            k.big_value = within("--big-value", given, DEFAULT_BIG_VALUE, 1.0..=1e6, unit)?;
            Ok(())
        },
        now: |k, _| k.big_value.to_string(),
        sweep: &[],
        view: None,
        retune: None,
        bench: &[],
    },
    KnobSpec {
        key: "component_select",
        about: "How the vertex program selects the r/s/t component: slt, arl",
        label: "component select",
        scope: "legacy",
        switch: false,
        set: |k, v, _| {
            k.component_select = named(v, ComponentSelect::Slt)?;
            Ok(())
        },
        now: |k, _| name_of(k.component_select).into(),
        sweep: &["slt", "arl"],
        view: None,
        retune: None,
        bench: &[],
    },
    KnobSpec {
        key: "integration",
        about: "Modern and compute paths: table (pre-integrated) or analytic (per TF piece: closed forms; for volume the attenuation in closed form and the emission by Gauss–Legendre steps of optical depth at most 1/2)",
        label: "integration",
        scope: "modern, compute",
        switch: false,
        set: |k, v, _| {
            k.integration = v.map(Integration::parse).transpose()?;
            Ok(())
        },
        now: |k, _| k.integration.unwrap_or(Integration::Table).name().into(),
        sweep: &["table", "analytic"],
        view: Some(("a", &["table", "analytic"])),
        retune: None,
        bench: &[],
    },
    KnobSpec {
        key: "iso_thicken",
        about: "Legacy isosurfaces: widen the table's opaque band by this many texels (§5.2)",
        label: "isosurface thickening",
        scope: "legacy iso",
        switch: false,
        set: |k, v, _| {
            let given = number("--iso-thicken", v)?;
            k.iso_thicken = within("--iso-thicken", given, DEFAULT_ISO_THICKEN, 0.0..=16.0, " texels")?;
            Ok(())
        },
        now: |k, _| k.iso_thicken.to_string(),
        sweep: &["0", "0.5", "1", "2", "4"],
        view: None,
        retune: None,
        bench: &[],
    },
    KnobSpec {
        key: "sort",
        about: "Visibility order of the cells for `volume`: mpvo, centroid, none (default: the most accurate the mesh allows)",
        label: "sort",
        scope: "volume",
        switch: false,
        set: |k, v, _| {
            k.sort = v.map(Sort::parse).transpose()?;
            Ok(())
        },
        now: |k, _| k.sort.unwrap_or(Sort::Mpvo).name().into(),
        sweep: &["mpvo", "centroid", "none"],
        view: Some(("s", &["mpvo", "centroid", "none"])),
        retune: Some(|k| Retune::Sort(k.sort.unwrap_or(Sort::Mpvo))),
        bench: &[],
    },
    KnobSpec {
        key: "sort_device",
        about: "Where the centroid sort runs: auto (the faster for the device), cpu, gpu",
        label: "sort device",
        scope: "volume",
        switch: false,
        set: |k, v, _| {
            k.sort_device = named(v, SortDevice::Auto)?;
            Ok(())
        },
        now: |k, _| k.sort_device.name().into(),
        sweep: &["cpu", "gpu"],
        view: None,
        retune: None,
        bench: &[],
    },
    KnobSpec {
        key: "accumulate",
        about: "Compute path: fixed (integer atomics, the same bytes every run) or float atomics",
        label: "accumulation",
        scope: "compute",
        switch: false,
        set: |k, v, _| {
            k.accumulate = named(v, Accumulate::Fixed)?;
            Ok(())
        },
        now: |k, _| k.accumulate.name().into(),
        sweep: &["fixed", "float"],
        view: None,
        retune: None,
        bench: &[],
    },
    KnobSpec {
        key: "segment",
        about: "Modern path: where the fragment stage gets Eq. 3's terms: interpolated (by the rasterizer, from the vertex stage) or gathered (the planes from memory); default: by the projection",
        label: "segment terms",
        scope: "modern, compute's raster part",
        switch: false,
        set: |k, v, _| {
            k.segment = v.map(Segment::parse).transpose()?;
            Ok(())
        },
        now: |k, perspective| k.segment_for(perspective).0.name().into(),
        sweep: &["interpolated", "gathered"],
        view: Some(("g", &["interpolated", "gathered"])),
        retune: None,
        bench: &[BenchVariant {
            name: "modern-gathered",
            path: "modern",
            value: "gathered",
        }],
    },
    KnobSpec {
        key: "split_profile",
        about: "Compute path: the split between compute and the raster pass measured on this device (a file `bench --calibrate-split FILE` wrote): its threshold becomes --compute-max-px's default",
        label: "split profile",
        scope: "compute",
        switch: false,
        set: |k, v, _| {
            k.split = v
                .map(|f| SplitProfile::read(std::path::Path::new(f)).map(|p| (f.to_string(), p)))
                .transpose()?;
            Ok(())
        },
        now: |k, _| k.split.as_ref().map_or("none".into(), |s| s.0.clone()),
        sweep: &[],
        view: None,
        retune: None,
        bench: &[],
    },
    KnobSpec {
        key: "compute_max_px",
        about: "Compute path: tets covering more pixels than this go to the raster pass",
        label: "compute footprint limit",
        scope: "compute",
        switch: false,
        set: |k, v, _| {
            let given = number("--compute-max-px", v)?;
            // The default: the threshold measured on the device, where given.
            let d = k
                .split
                .as_ref()
                .map_or(DEFAULT_COMPUTE_MAX_PX, |s| s.1.compute_max_px);
            let range = 1..=MAX_COMPUTE_MAX_PX;
            k.compute_max_px = within("--compute-max-px", given, d, range, " pixels")?;
            Ok(())
        },
        now: |k, _| k.compute_max_px.to_string(),
        sweep: &["268435456"],
        view: None,
        retune: None,
        bench: &[BenchVariant {
            name: "compute-all",
            path: "compute",
            value: "268435456",
        }],
    },
    KnobSpec {
        key: "large_tets",
        about: "Compute path: where the tets over --compute-max-px go: raster (the modern raster pass) or group (a compute work group each, its invocations sharing the tet's pixels)",
        label: "large tets",
        scope: "compute",
        switch: false,
        set: |k, v, _| {
            k.large_tets = named(v, LargeTets::Raster)?;
            Ok(())
        },
        now: |k, _| k.large_tets.name().into(),
        sweep: &["raster", "group"],
        view: Some(("t", &["raster", "group"])),
        retune: None,
        bench: &[BenchVariant {
            name: "compute-group",
            path: "compute",
            value: "group",
        }],
    },
    KnobSpec {
        key: "hull_corners",
        about: "Modern path, orthographic hull pass: where each cell's footprint corners are computed: compute (a pre-pass, once a cell, on every thread; the vertex stage streams them) or vertex (the vertex stage, for each corner)",
        label: "hull corners",
        scope: "modern",
        switch: false,
        set: |k, v, _| {
            k.hull_corners = named(v, HullCorners::Compute)?;
            Ok(())
        },
        now: |k, _| k.hull_corners.name().into(),
        sweep: &["compute", "vertex"],
        view: None,
        retune: None,
        bench: &[BenchVariant {
            name: "modern-vertex-hulls",
            path: "modern",
            value: "vertex",
        }],
    },
    KnobSpec {
        key: "cell_reads",
        about: "Modern and compute paths: how the shaders read the per-cell arrays (points, indices, planes, linear fields): texels (uniform texel buffers, where the device has them and each chunk fits a view) or storage (storage buffers); the same bytes either way",
        label: "cell reads",
        scope: "modern, compute",
        switch: false,
        set: |k, v, _| {
            k.cell_reads = named(v, CellReads::Texels)?;
            Ok(())
        },
        now: |k, _| k.cell_reads.name().into(),
        sweep: &["texels", "storage"],
        view: None,
        retune: None,
        bench: &[
            BenchVariant {
                name: "modern-storage-reads",
                path: "modern",
                value: "storage",
            },
            BenchVariant {
                name: "compute-storage-reads",
                path: "compute",
                value: "storage",
            },
        ],
    },
];

impl Knobs {
    /// Every knob set from the values `given` gives by scene-file key (each
    /// checked, its error naming its flag), the others to their defaults for
    /// `model`; the device, the clip planes and the memory kind are the scene's.
    pub fn resolve(given: impl Fn(&str) -> Option<String>, model: Model) -> Result<Knobs> {
        let mut k = Knobs::unset();
        for spec in &KNOBS {
            spec.set(&mut k, given(spec.key).as_deref(), model)?;
        }
        Ok(k)
    }

    /// Every knob at its default for a model that changes none (emission): what a
    /// bench variant or a sweep value is compared with.
    pub fn defaults() -> Knobs {
        Knobs::resolve(|_| None, Model::Emission).expect("the defaults pass their checks")
    }

    /// The knobs before [`KNOBS`] sets each (every one of these fields is written
    /// by its knob's `set`; the rest are the scene's).
    fn unset() -> Knobs {
        Knobs {
            device: None,
            min_texture: 0,
            min_format: TexelFormat::R8,
            min_filter: Filter::Linear,
            table: 0,
            table_why: None,
            table_format: TexelFormat::Rgba8,
            framebuffer: TexelFormat::Rgba8,
            vertex_format: VertexFormat::F32,
            edge_fix: EdgeFix::Off,
            big_value: 0.0,
            component_select: ComponentSelect::Slt,
            integration: None,
            clip: Vec::new(),
            faithful: false,
            iso_thicken: 0.0,
            memory: crate::gpu::MemoryKind::Device,
            sort: None,
            sort_device: SortDevice::Auto,
            accumulate: Accumulate::Fixed,
            large_tets: LargeTets::Raster,
            segment: None,
            split: None,
            compute_max_px: 0,
            hull_corners: HullCorners::Compute,
            cell_reads: CellReads::Texels,
            probe: None,
        }
    }
}

/// The bench paths the knobs make, each with its knob, in [`KNOBS`]' order.
pub fn bench_variants() -> impl Iterator<Item = (&'static KnobSpec, &'static BenchVariant)> {
    KNOBS
        .iter()
        .flat_map(|k| k.bench.iter().map(move |b| (k, b)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_knob_takes_its_sweep_and_viewer_values_and_names_its_flag_when_refused() {
        for spec in &KNOBS {
            let views = spec.view.map_or(&[][..], |v| v.1);
            let benches = spec.bench.iter().map(|b| b.value);
            for v in spec
                .sweep
                .iter()
                .copied()
                .chain(views.iter().copied())
                .chain(benches)
            {
                let mut k = Knobs::resolve(|_| None, Model::Emission).unwrap();
                spec.set(&mut k, Some(v), Model::Emission)
                    .unwrap_or_else(|e| panic!("{} {v}: {e}", spec.key));
                assert_eq!(
                    spec.now(&k, false),
                    v,
                    "{} reads back what it was set to",
                    spec.key
                );
            }
            let mut k = Knobs::resolve(|_| None, Model::Emission).unwrap();
            let e = spec
                .set(&mut k, Some("no-such-value"), Model::Emission)
                .unwrap_err();
            assert!(e.to_string().starts_with(&spec.flag()), "{}: {e}", spec.key);
        }
    }

    #[test]
    fn the_defaults_are_the_documented_ones() {
        let k = Knobs::resolve(|_| None, Model::Emission).unwrap();
        assert_eq!(
            (k.min_texture, k.table, k.min_format),
            (64, 128, TexelFormat::R16)
        );
        assert_eq!(
            (k.big_value, k.iso_thicken, k.compute_max_px),
            (1000.0, 0.5, 256)
        );
        assert_eq!(k.table_why, None);
        let iso = Knobs::resolve(|_| None, Model::Iso).unwrap();
        assert_eq!((iso.table, iso.table_why), (ISO_TABLE, Some(ISO_TABLE_WHY)));
        let faithful = Knobs::resolve(
            |key| (key == "faithful").then(|| "true".into()),
            Model::Emission,
        )
        .unwrap();
        assert_eq!(
            (faithful.min_texture, faithful.min_format),
            (128, TexelFormat::R8)
        );
        // A given value wins over --faithful's default whatever the order given.
        let given = |key: &str| match key {
            "faithful" => Some("true".to_string()),
            "min_texture" => Some("32".to_string()),
            _ => None,
        };
        assert_eq!(
            Knobs::resolve(given, Model::Emission).unwrap().min_texture,
            32
        );
    }

    #[test]
    fn the_bench_variants_name_registered_paths_and_their_own_knob() {
        for spec in &KNOBS {
            for b in spec.bench {
                assert!(crate::paths::parse(b.path).is_ok(), "{}", b.name);
                assert!(b.name.starts_with(&format!("{}-", b.path)), "{}", b.name);
            }
        }
    }
}
