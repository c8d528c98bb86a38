//! Pre-integration tables (§4, §5), built on the CPU in f64 from the exact
//! segment integrals of `optics::segment`, for a scalar range `[s_min, s_max]`.
//!
//! Texel `i` of an axis of `N` texels holds the value at `s_min + i/(N−1)·Δs`
//! (and `l = i/(N−1)·l_max` on the length axis), so the table's ends are exact; the
//! renderers map a value to the texture coordinate `(i + ½)/N` by the affine map
//! [`Table::coord`], folded into per-vertex texture coordinates.

use super::segment;
use super::tf::TransferFunction;
use super::{Isovalue, Model, TableKind};
use rayon::prelude::*;

#[derive(Debug, Clone)]
pub struct Table {
    /// `[N, N, 0]` for 2D, `[N, N, N_l]` for 3D.
    pub extent: [u32; 3],
    /// RGBA per texel, x (s_f) fastest, then y (s_b), then z (l).
    pub values: Vec<f32>,
    /// Values are stored multiplied by this (to fit a normalized format).
    pub scale: f64,
    pub s_min: f64,
    pub s_range: f64,
    pub l_max: f64,
}

/// The range a table's storage holds well: values up to `max` (1 for normalized
/// formats), and, for float formats, full precision only above `small` (f16's
/// normals start at 6.1e-5). A table is scaled to fit (its `scale`): down where its
/// largest value passes `max`, up to 1 where it lies below `small` (a density of
/// 1e-8 would otherwise underflow rgba16f to zero). `small` is 0 for normalized
/// formats, which keep the paper's fixed scaling.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fit {
    pub max: f64,
    pub small: f64,
}

impl From<f64> for Fit {
    /// Only an upper bound.
    fn from(max: f64) -> Fit {
        Fit { max, small: 0.0 }
    }
}

impl Fit {
    /// The factor that brings a table whose largest value is `largest` into range.
    fn scale(self, largest: f64) -> f64 {
        if largest > self.max {
            self.max / largest
        } else if largest > 0.0 && largest < self.small {
            1.0 / largest
        } else {
            1.0
        }
    }
}

/// Affine map `value ↦ a·value + b` to a texture coordinate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoordMap {
    pub a: f64,
    pub b: f64,
}

/// The map from `[lo, lo + range]` onto texel centres `0.5/N … (N − 0.5)/N`.
pub fn coord_map(lo: f64, range: f64, n: u32) -> CoordMap {
    let n = n as f64;
    let a = (n - 1.0) / (n * range);
    CoordMap {
        a,
        b: 0.5 / n - a * lo,
    }
}

/// The scalar at texel `i` of the `n` along a table axis over `range` (the
/// ends at the first and last texel centres).
fn scalar_at(range: [f64; 2], n: u32) -> impl Fn(u32) -> f64 + Copy + Send + Sync {
    let s_range = span(range);
    move |i| range[0] + i as f64 / (n - 1) as f64 * s_range
}

/// A usable scalar span: a constant field gets span 1 so coordinates stay finite.
pub fn span(range: [f64; 2]) -> f64 {
    let r = range[1] - range[0];
    if r > 0.0 && r.is_finite() {
        r
    } else {
        1.0
    }
}

impl Table {
    pub fn s_coord(&self) -> CoordMap {
        coord_map(self.s_min, self.s_range, self.extent[0])
    }

    pub fn l_coord(&self) -> CoordMap {
        coord_map(0.0, self.l_max, self.extent[2].max(1))
    }

    /// Builds the table of `model` with `n` texels per scalar axis (and `n` on the
    /// length axis for 3D tables). `limit`: the range the storage format holds
    /// ([`Fit`]); a table outside it is scaled (recorded in `scale`) so that none
    /// clamps, overflows or underflows. `cue`: the depth
    /// cue `C` folded into the `volume` table as `exp(−C·x)` along the segment
    /// (the renderers weight by `exp(−C·z)` at the entry); 0 for none.
    #[allow(clippy::too_many_arguments)]
    pub fn build(
        model: Model,
        tf: &TransferFunction,
        density: f64,
        range: [f64; 2],
        l_max: f64,
        n: u32,
        limit: impl Into<Fit>,
        cue: f64,
    ) -> Option<Table> {
        let limit = limit.into();
        let kind = model.spec().table;
        let dims = kind.dims()?;
        let n = n.max(2);
        let nl = if dims == 3 { n } else { 0 };
        if kind == TableKind::EmissionAbsorption {
            return Some(Self::volume(tf, density, range, l_max, n, limit, cue));
        }
        let s_range = span(range);
        let s_at = scalar_at(range, n);
        // A map with more knots than the table has texels: each texel's mean from
        // the TF's antiderivative, so the build stays O(texels + knots); smaller
        // maps sum the knots between, as the reference does.
        let prefix = (tf.points.len() > n as usize).then(|| segment::EmissionPrefix::new(tf));
        let mean = |sf: f64, sb: f64| match &prefix {
            Some(p) => p.mean(sf, sb),
            None => segment::mean_emission(tf, sf, sb),
        };
        let mip = (kind == TableKind::MaxTf && prefix.is_some()).then(|| max_tf_grid(tf, s_at, n));
        let texel = |i: u32, j: u32, kz: u32| -> [f64; 4] {
            let (sf, sb) = (s_at(i), s_at(j));
            match kind {
                TableKind::MaxTf if mip.is_some() => {
                    mip.as_ref().map_or([0.0; 4], |g| g[(j * n + i) as usize])
                }
                // Mean of (k·a·rgb, k·a) over [s_f, s_b]; the renderer multiplies by l.
                TableKind::MeanEmission => mean(sf, sb).map(|v| v * density),
                TableKind::MaxTf => segment::max_tf(tf, sf, sb),
                TableKind::Transmittance => {
                    let l = kz as f64 / (nl - 1).max(1) as f64 * l_max;
                    // τ = k·l·mean(a), as segment::optical_depth computes it.
                    let t = (-(mean(sf, sb)[3] * density * l)).exp();
                    [t, t, t, t]
                }
                _ => [0.0; 4],
            }
        };
        let layers = nl.max(1);
        let raw: Vec<[f64; 4]> = (0..layers)
            .into_par_iter()
            .flat_map_iter(|kz| (0..n).flat_map(move |j| (0..n).map(move |i| (i, j, kz))))
            .map(|(i, j, kz)| texel(i, j, kz))
            .collect();
        let max = raw
            .iter()
            .flat_map(|v| v.iter().copied())
            .fold(0.0f64, f64::max);
        let scale = limit.scale(max);
        let values = raw
            .iter()
            .flat_map(|v| v.map(|x| (x * scale) as f32))
            .collect();
        Some(Table {
            extent: [n, n, nl],
            values,
            scale,
            s_min: range[0],
            s_range,
            l_max,
        })
    }
}

/// [`segment::max_tf`] over every pair of the table's scalars `s_i`, `s_j`, in
/// O(n² + knots): the TF's maximum on each cell between neighbouring scalars, then
/// a running maximum outwards from each `s_i`. The same values as `max_tf` (a
/// maximum of the same knots and ends), for maps too large to scan per texel.
fn max_tf_grid(tf: &TransferFunction, s_at: impl Fn(u32) -> f64, n: u32) -> Vec<[f64; 4]> {
    let max4 = |a: [f64; 4], b: [f64; 4]| -> [f64; 4] { std::array::from_fn(|c| a[c].max(b[c])) };
    let at: Vec<[f64; 4]> = (0..n).map(|m| tf.eval(s_at(m))).collect();
    let cell: Vec<[f64; 4]> = (0..n - 1)
        .map(|c| {
            tf.knots_between(s_at(c), s_at(c + 1))
                .map(|k| tf.eval(k))
                .fold(at[c as usize], max4)
        })
        .collect();
    let n = n as usize;
    let mut grid = vec![[0.0; 4]; n * n];
    for i in 0..n {
        let mut running = at[i];
        grid[i * n + i] = running;
        for j in i + 1..n {
            running = max4(max4(running, cell[j - 1]), at[j]);
            grid[j * n + i] = running;
            grid[i * n + j] = running;
        }
    }
    grid
}

/// Whether a `volume` table of `n` texels per scalar axis samples `tf` at its own
/// scalars ([`volume_knots`]) rather than integrating its knots exactly.
pub fn volume_samples(tf: &TransferFunction, n: u32) -> bool {
    tf.points.len() > n as usize
}

/// The knots a `volume` table integrates exactly. Its cost grows with the knots a
/// segment crosses (each is a piece of the quadrature, for every length), so a map
/// with more knots than the table has texels per scalar axis is sampled at the
/// table's own scalars first: the table interpolates between those, and detail finer
/// than a texel is not what it can show. The build stays O(texels); smaller maps are
/// integrated exactly, as they are.
pub fn volume_knots(tf: &TransferFunction, range: [f64; 2], n: u32) -> Option<TransferFunction> {
    if !volume_samples(tf, n) {
        return None;
    }
    let s_at = scalar_at(range, n);
    let points = (0..n).map(|m| (s_at(m), tf.eval(s_at(m)))).collect();
    TransferFunction::new(points).ok()
}

impl Table {
    /// The `volume` table: texel `(i, j, k)` holds `(C_rgb, 1 − T)` of the
    /// segment from `s_i` to `s_j` of length `l_k` (front to back, with the
    /// depth cue's `exp(−cue·x)` in `C`), premultiplied for "over" compositing.
    /// Only the colour is scaled to fit `limit`: the alpha composites.
    fn volume(
        tf: &TransferFunction,
        density: f64,
        range: [f64; 2],
        l_max: f64,
        n: u32,
        limit: Fit,
        cue: f64,
    ) -> Table {
        let s_range = span(range);
        let s_at = scalar_at(range, n);
        let dl = l_max / (n - 1) as f64;
        let sampled = volume_knots(tf, range, n);
        let tf = sampled.as_ref().unwrap_or(tf);
        let columns: Vec<Vec<[f64; 4]>> = (0..n * n)
            .into_par_iter()
            .map(|ij| {
                let (i, j) = (ij % n, ij / n);
                segment::volume_by_length(
                    tf,
                    density,
                    s_at(i),
                    s_at(j),
                    dl,
                    n as usize,
                    cue,
                    VOLUME_NODES_PER_PIECE,
                )
            })
            .collect();
        let max = columns
            .iter()
            .flatten()
            .flat_map(|v| v[..3].iter().copied())
            .fold(0.0f64, f64::max);
        let scale = limit.scale(max);
        let plane = (n * n) as usize;
        let mut values = vec![0.0f32; plane * n as usize * 4];
        for (ij, col) in columns.iter().enumerate() {
            for (kz, v) in col.iter().enumerate() {
                let at = 4 * (kz * plane + ij);
                for c in 0..3 {
                    values[at + c] = (v[c] * scale) as f32;
                }
                values[at + 3] = v[3] as f32;
            }
        }
        Table {
            extent: [n, n, n],
            values,
            scale,
            s_min: range[0],
            s_range,
            l_max,
        }
    }
}

/// Half the intervals per TF piece of a `volume` texel, on each of which the
/// attenuation is integrated in closed form (tests bound the error against the
/// adaptive reference integral).
pub const VOLUME_NODES_PER_PIECE: usize = 12;

impl Table {
    /// The isosurface table of §5.2 over `(s_f, s_b)`: opaque (the material
    /// colour, alpha 1) where an isovalue lies in `[min(s_f, s_b), max(s_f, s_b)]`
    /// widened by `thicken` texels on each side, transparent (alpha 0) elsewhere.
    /// Of several isovalues in the band the one nearest `s_f` wins (the first
    /// crossing along the ray). Transparent texels keep the colour of the nearest
    /// isovalue, so filtering across the band's edge changes alpha, not colour.
    pub fn iso(isovalues: &[Isovalue], range: [f64; 2], n: u32, thicken: f64) -> Table {
        let n = n.max(2);
        let s_range = span(range);
        let texel = s_range / (n - 1) as f64;
        let widen = thicken.max(0.0) * texel;
        let s_at = scalar_at(range, n);
        let values: Vec<f32> = (0..n)
            .into_par_iter()
            .flat_map_iter(|j| (0..n).map(move |i| (i, j)))
            .flat_map_iter(|(i, j)| {
                let (sf, sb) = (s_at(i), s_at(j));
                let (lo, hi) = (sf.min(sb) - widen, sf.max(sb) + widen);
                let inside = isovalues
                    .iter()
                    .filter(|v| v.value >= lo && v.value <= hi)
                    .min_by(|a, b| (a.value - sf).abs().total_cmp(&(b.value - sf).abs()));
                let nearest = isovalues.iter().min_by(|a, b| {
                    let gap = |v: f64| (lo - v).max(v - hi).max(0.0);
                    gap(a.value).total_cmp(&gap(b.value))
                });
                let (c, a) = match (inside, nearest) {
                    (Some(v), _) => (v.color, 1.0),
                    (None, Some(v)) => (v.color, 0.0),
                    (None, None) => ([0.0; 3], 0.0),
                };
                [c[0] as f32, c[1] as f32, c[2] as f32, a]
            })
            .collect();
        Table {
            extent: [n, n, 0],
            values,
            scale: 1.0,
            s_min: range[0],
            s_range,
            l_max: 0.0,
        }
    }
}

/// The minimum texture (§3.2): `min(r, s, t)` over `[0, 1]³` on an `n³` grid whose
/// texel `(i, j, k)` holds `min(i, j, k)/(n − 1)`.
pub fn min_texture(n: u32) -> Vec<f32> {
    let n = n.max(2);
    let d = (n - 1) as f32;
    let mut v = Vec::with_capacity((n * n * n) as usize);
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                v.push(i.min(j).min(k) as f32 / d);
            }
        }
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gray() -> TransferFunction {
        TransferFunction::preset("gray").expect("preset")
    }

    #[test]
    fn coordinates_hit_the_texel_centres() {
        let c = coord_map(2.0, 4.0, 5);
        // The range's ends land on the first and last texel centres.
        assert!((c.a * 2.0 + c.b - 0.5 / 5.0).abs() < 1e-12);
        assert!((c.a * 6.0 + c.b - 4.5 / 5.0).abs() < 1e-12);
        assert_eq!(
            span([3.0, 3.0]),
            1.0,
            "a constant field keeps finite coordinates"
        );
        assert_eq!(span([0.0, f64::INFINITY]), 1.0);
        assert_eq!(span([1.0, 3.5]), 2.5);
    }

    #[test]
    fn emission_table_holds_the_exact_segment_means() {
        let tf = gray();
        let t = Table::build(Model::Emission, &tf, 2.0, [0.0, 1.0], 1.0, 9, f64::MAX, 0.0).unwrap();
        assert_eq!(t.extent, [9, 9, 0]);
        assert_eq!(t.values.len(), 9 * 9 * 4);
        assert_eq!(t.scale, 1.0);
        for (i, j) in [(0, 0), (8, 8), (2, 7), (7, 2), (4, 4)] {
            let (sf, sb) = (i as f64 / 8.0, j as f64 / 8.0);
            let want = segment::mean_emission(&tf, sf, sb).map(|v| v * 2.0);
            let at = 4 * (j * 9 + i);
            for (c, w) in want.iter().enumerate() {
                assert!(
                    (t.values[at + c] as f64 - w).abs() < 1e-6,
                    "texel ({i}, {j}) channel {c}"
                );
            }
        }
        // Symmetric in (s_f, s_b): the mean does not depend on the direction.
        assert_eq!(t.values[4 * (7 * 9 + 2)], t.values[4 * (2 * 9 + 7)]);
    }

    #[test]
    fn absorption_table_is_3d_and_starts_transparent() {
        let tf = gray();
        let t = Table::build(
            Model::Absorption,
            &tf,
            1.0,
            [0.0, 1.0],
            3.0,
            5,
            f64::MAX,
            0.0,
        )
        .unwrap();
        assert_eq!(t.extent, [5, 5, 5]);
        // l = 0: transmittance 1 everywhere; it falls along l where a > 0.
        assert!(t.values[..5 * 5 * 4]
            .iter()
            .all(|&v| (v - 1.0).abs() < 1e-7));
        let last = |i: usize, j: usize| t.values[4 * (4 * 25 + j * 5 + i)] as f64;
        let want = (-segment::optical_depth(&tf, 1.0, 1.0, 1.0, 3.0)).exp();
        assert!((last(4, 4) - want).abs() < 1e-6, "{} vs {want}", last(4, 4));
        assert!(last(0, 0) > 0.999, "a = 0 at s = 0 absorbs nothing");
    }

    #[test]
    fn the_prefix_mean_of_a_large_map_is_the_sum_over_its_knots() {
        // 300 knots of a jagged map: the antiderivative's mean against the sum.
        let pts = (0..300)
            .map(|i| {
                let x = i as f64 / 299.0;
                let w = ((i * 37) % 11) as f64 / 10.0;
                (x, [w, 1.0 - w, 0.5, ((i * 13) % 7) as f64 / 6.0])
            })
            .collect();
        let tf = TransferFunction::new(pts).unwrap();
        let prefix = segment::EmissionPrefix::new(&tf);
        for (sf, sb) in [
            (0.0, 1.0),
            (0.3, 0.31),
            (0.9, 0.2),
            (-0.5, 0.4),
            (0.7, 1.5),
            (0.5, 0.5),
        ] {
            let (a, b) = (prefix.mean(sf, sb), segment::mean_emission(&tf, sf, sb));
            for i in 0..4 {
                assert!((a[i] - b[i]).abs() < 1e-12, "{sf}..{sb}: {a:?} vs {b:?}");
            }
        }
    }

    #[test]
    fn unit_range_tables_are_scaled_to_fit() {
        let tf = gray();
        let t = Table::build(Model::Emission, &tf, 10.0, [0.0, 1.0], 1.0, 4, 1.0, 0.0).unwrap();
        assert!((t.scale - 0.1).abs() < 1e-12, "{}", t.scale);
        let max = t.values.iter().copied().fold(0.0f32, f32::max);
        assert!((max - 1.0).abs() < 1e-6, "{max}");
        // A half-float table of huge emission fits below its largest value.
        let h = Table::build(Model::Emission, &tf, 1e10, [0.0, 1.0], 1.0, 4, 32768.0, 0.0).unwrap();
        let hmax = h.values.iter().copied().fold(0.0f32, f32::max);
        assert!((hmax - 32768.0).abs() < 1.0 && (h.scale - 32768.0 / 1e10).abs() < 1e-12);
        assert!(Table::build(Model::Thickness, &tf, 1.0, [0.0, 1.0], 1.0, 4, 1.0, 0.0).is_none());
        assert_eq!(Model::Mip.spec().table.dims(), Some(2));
        assert_eq!(Model::Volume.spec().table.dims(), Some(3));
        assert_eq!(Model::Absorption.spec().table.dims(), Some(3));
    }

    #[test]
    fn volume_table_matches_the_adaptive_integral() {
        let tf = TransferFunction::preset("cool-to-warm").expect("preset");
        for cue in [0.0, 0.7] {
            let n = 9;
            let t =
                Table::build(Model::Volume, &tf, 3.0, [0.0, 1.0], 2.0, n, f64::MAX, cue).unwrap();
            assert_eq!(t.extent, [n, n, n]);
            let n = n as usize;
            for (i, j, kz) in [(0, 8, 8), (8, 0, 4), (3, 5, 1), (4, 4, 8), (2, 7, 0)] {
                let (sf, sb, l) = (i as f64 / 8.0, j as f64 / 8.0, kz as f64 / 8.0 * 2.0);
                let cued = |x: f64| (-cue * x).exp();
                let (c, tr) = segment::volume_cued(&tf, 3.0, sf, sb, l, 1e-12, &cued);
                let at = 4 * ((kz * n + j) * n + i);
                for (ch, want) in c.iter().enumerate() {
                    let got = t.values[at + ch] as f64;
                    // Far below a half-float texel's rounding (~5e-4 relative).
                    assert!(
                        (got - want).abs() < 1e-5,
                        "({i},{j},{kz}) cue {cue} ch {ch}: {got} vs {want}"
                    );
                }
                assert!((t.values[at + 3] as f64 - (1.0 - tr)).abs() < 1e-6);
            }
        }
    }

    /// An opaque cell (optical depth up to 2·10⁴ along a texel's length): the
    /// attenuation falls within 1/10⁴ of the segment, far closer than any
    /// fixed node spacing; the closed form per interval keeps the colour.
    #[test]
    fn volume_table_holds_opaque_cells() {
        let tf = TransferFunction::preset("cool-to-warm").expect("preset");
        let n = 9;
        let t = Table::build(Model::Volume, &tf, 1e4, [0.0, 1.0], 2.0, n, f64::MAX, 0.0).unwrap();
        let n = n as usize;
        for (i, j, kz) in [(0, 8, 8), (8, 0, 4), (3, 5, 1), (4, 4, 8), (6, 1, 2)] {
            let (sf, sb, l) = (i as f64 / 8.0, j as f64 / 8.0, kz as f64 / 8.0 * 2.0);
            let (c, _) = segment::volume_cued(&tf, 1e4, sf, sb, l, 1e-12, &|_| 1.0);
            let at = 4 * ((kz * n + j) * n + i);
            for (ch, want) in c.iter().enumerate() {
                let got = t.values[at + ch] as f64;
                assert!(
                    (got - want).abs() < 1e-4 * want.max(1e-3),
                    "({i},{j},{kz}) ch {ch}: {got} vs {want}"
                );
            }
        }
        // A constant TF: C = c·(1 − e^{−τ}), to Simpson's error (depth⁴/2880 of
        // an interval) and Gauss–Legendre's, from transparent to opaque.
        let unit = TransferFunction::new(vec![
            (0.0, [0.3, 0.6, 0.9, 0.5]),
            (1.0, [0.3, 0.6, 0.9, 0.5]),
        ])
        .unwrap();
        for k in [1e-6, 1.0, 1e3, 1e6] {
            let col = segment::volume_by_length(&unit, k, 0.2, 0.7, 0.25, 5, 0.0, 12);
            for (kz, v) in col.iter().enumerate() {
                let tau = k * 0.5 * kz as f64 * 0.25;
                let want = -(-tau).exp_m1();
                for (c, rgb) in [0.3, 0.6, 0.9].iter().enumerate() {
                    let rel = (v[c] - rgb * want).abs() / (rgb * want).max(1e-300);
                    assert!(
                        kz == 0 || rel < 2e-6,
                        "k {k} l {kz}: {} vs {}",
                        v[c],
                        rgb * want
                    );
                }
            }
        }
    }

    #[test]
    fn depth_cued_integrals_reduce_to_closed_forms() {
        let unit = TransferFunction::preset("unit").expect("preset");
        // Constant TF: ∫₀ˡ k·e^{−c x} dx = k·(1 − e^{−c l})/c.
        let (k, l, c) = (2.0, 1.5, 0.8);
        let e = segment::emission_cued(&unit, k, 0.0, 1.0, l, 1e-13, &|x| (-c * x).exp());
        let want = k * segment::cued_length(l, c);
        assert!(
            e.iter().all(|v| (v - want).abs() < 1e-10),
            "{e:?} vs {want}"
        );
        assert!((segment::cued_length(l, c) - (1.0 - (-c * l).exp()) / c).abs() < 1e-15);
        assert_eq!(segment::cued_length(l, 0.0), l);
        // Depth-cued MIP of a ramp 0 → 1 over l: max of (x/l)·e^{−c x}, at x = 1/c.
        let gray = gray();
        let m = segment::max_tf_cued(&gray, 0.0, 1.0, 4.0, 0.5);
        let want = (2.0 / 4.0) * (-1.0f64).exp();
        assert!((m[0] - want).abs() < 1e-12, "{} vs {want}", m[0]);
    }

    #[test]
    fn iso_table_is_opaque_where_an_isovalue_lies_between() {
        let red = Isovalue {
            value: 0.25,
            color: [1.0, 0.0, 0.0],
        };
        let green = Isovalue {
            value: 0.75,
            color: [0.0, 1.0, 0.0],
        };
        let t = Table::iso(&[red, green], [0.0, 1.0], 5, 0.0);
        let at = |i: usize, j: usize| &t.values[4 * (j * 5 + i)..4 * (j * 5 + i) + 4];
        // s_f = 0 → s_b = 0.5 crosses 0.25 only.
        assert_eq!(at(0, 2), [1.0, 0.0, 0.0, 1.0]);
        // Both crossed: s_f < s_b sees the smaller first, s_f > s_b the larger.
        assert_eq!(at(0, 4), [1.0, 0.0, 0.0, 1.0]);
        assert_eq!(at(4, 0), [0.0, 1.0, 0.0, 1.0]);
        // Neither: transparent, with the nearest isovalue's colour.
        assert_eq!(at(2, 2), [1.0, 0.0, 0.0, 0.0]);
        assert_eq!(at(4, 4)[3], 0.0);
        // Thickened by one texel (0.25), s_f = s_b = 0.5 reaches both: 0.25 and
        // 0.75 are equally near; one of them, opaque.
        let thick = Table::iso(&[red, green], [0.0, 1.0], 5, 1.0);
        assert_eq!(thick.values[4 * (2 * 5 + 2) + 3], 1.0);
        assert_eq!(Model::Iso.spec().table.dims(), Some(2));
    }

    #[test]
    fn minimum_texture_stores_the_minimum() {
        let n = 4;
        let v = min_texture(n);
        assert_eq!(v.len(), 64);
        for (i, j, k) in [(0, 3, 3), (3, 1, 2), (3, 3, 3), (2, 2, 1)] {
            let at = (k * 16 + j * 4 + i) as usize;
            assert_eq!(v[at], i.min(j).min(k) as f32 / 3.0, "({i}, {j}, {k})");
        }
    }
}
