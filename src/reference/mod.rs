//! The exact reference: a CPU ray integrator in f64 — the ground truth every GPU
//! image is measured against.
//!
//! For each pixel the ray of GUIDE.md §3 is intersected with every tet whose box
//! it meets (a BVH over tets). Each tet gives the interval `[t_enter, t_exit]` by
//! clipping the ray against its four planes (Cyrus–Beck, Eq. 3 §3.2), clipped to
//! `t ≥ 0` (the ray starts at the eye, so a camera inside the mesh works) and to
//! the scene's clip planes. The intervals are sorted by entry: exact ray order,
//! which also covers non-convex meshes where the ray leaves and re-enters. The
//! scalar is linear per tet, so each interval has exact `s_f`, `s_b`, `l`, and the
//! optical model is integrated with the closed forms of `optics::segment`.

pub mod bvh;

use crate::camera::Camera;
use crate::error::Result;
use crate::image::Image;
use crate::mesh::{max_edge, tet_gradient, tet_planes, TetMesh};
use crate::optics::segment;
use crate::optics::tf::TransferFunction;
use crate::optics::{Isovalue, Light, Model, ISO_AMBIENT};
use glam::DVec3;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

#[derive(Debug, Clone, Copy)]
struct TetGeom {
    planes: [(DVec3, f64); 4],
    /// Distance below which a point counts as on a plane: rounding of `n·x`.
    eps: f64,
    grad: DVec3,
    offset: f64,
}

/// One ray segment through one tet.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    pub t0: f64,
    pub t1: f64,
    pub tet: u32,
}

/// What the reference integrates, besides the mesh and camera.
#[derive(Debug, Clone)]
pub struct Params {
    pub model: Model,
    pub tf: TransferFunction,
    /// Density scale `k`.
    pub density: f64,
    pub isovalues: Vec<Isovalue>,
    pub lights: Vec<Light>,
    /// Absolute quadrature tolerance of the `volume` model per TF piece.
    pub tolerance: f64,
    /// Keep `A·x + B·y + C·z + D ≥ 0`.
    pub clip: Vec<[f64; 4]>,
    /// Depth cueing `C`: every contribution to a pixel's colour weighted by
    /// `exp(−C·z)`, `z` the ray parameter (the distance from the eye, or from
    /// the image plane for orthographic cameras); alpha is not weighted.
    pub depth_cue: f64,
}

/// `|n·d|` at or below which a unit ray counts as parallel to a plane.
const PARALLEL: f64 = 1e-13;
/// The fixed generic direction of the symbolic perturbation (tie-breaking);
/// the modern path's shader gets the same vector (`#define TIE_BREAK`).
pub const TIE_BREAK: DVec3 = DVec3::new(0.7548776662, 0.5698402910, 0.3247179572);

pub struct Reference {
    geoms: Vec<TetGeom>,
    bvh: bvh::Bvh,
}

impl Reference {
    /// Precomputes planes, gradients and the BVH. `scalar`: values per point
    /// (zeros where the model needs none).
    pub fn new(mesh: &TetMesh, scalar: Option<&[f64]>) -> Reference {
        let kept: Vec<usize> = (0..mesh.tets.len())
            .filter(|&t| !mesh.degenerate[t])
            .collect();
        let geoms: Vec<TetGeom> = kept
            .par_iter()
            .map(|&t| {
                let p = mesh.tet_points(t);
                let s = match scalar {
                    Some(v) => mesh.tets[t].map(|i| v[i as usize]),
                    None => [0.0; 4],
                };
                let (grad, offset) = tet_gradient(&p, s);
                let planes = tet_planes(&p);
                let scale = max_edge(&p) + planes.iter().map(|q| q.1.abs()).fold(0.0, f64::max);
                TetGeom {
                    planes,
                    eps: 1e-12 * scale,
                    grad,
                    offset,
                }
            })
            .collect();
        let boxes: Vec<(DVec3, DVec3)> = kept
            .iter()
            .map(|&t| {
                let p = mesh.tet_points(t);
                let lo = p[0].min(p[1]).min(p[2]).min(p[3]);
                let hi = p[0].max(p[1]).max(p[2]).max(p[3]);
                let pad = DVec3::splat(1e-12 * max_edge(&p));
                (lo - pad, hi + pad)
            })
            .collect();
        Reference {
            geoms,
            bvh: bvh::Bvh::build(&boxes),
        }
    }

    /// All segments of the ray `o + t·d` (t ≥ 0) inside the mesh and the clip
    /// half-spaces, sorted by entry.
    pub fn segments(&self, o: DVec3, d: DVec3, clip: &[[f64; 4]], out: &mut Vec<Segment>) {
        out.clear();
        let (mut c0, mut c1) = (0.0f64, f64::INFINITY);
        for pl in clip {
            let n = DVec3::new(pl[0], pl[1], pl[2]);
            let (num, den) = (n.dot(o) + pl[3], n.dot(d));
            // n·(o + t d) + D ≥ 0  ⇔  num + t·den ≥ 0
            if den > 0.0 {
                c0 = c0.max(-num / den);
            } else if den < 0.0 {
                c1 = c1.min(-num / den);
            } else if num < 0.0 {
                return;
            }
        }
        if !(c0 < c1) {
            return;
        }
        self.bvh.traverse(o, d, |t| {
            let g = &self.geoms[t as usize];
            let (mut t0, mut t1) = (c0, c1);
            for (n, a) in &g.planes {
                let den = n.dot(d);
                let num = a - n.dot(o);
                if den.abs() <= PARALLEL {
                    // The ray runs in the plane's direction. Exactly on a face
                    // shared by two tets it must count for one of them only:
                    // decide as if the ray were moved by a tiny fixed generic
                    // offset `q` (a symbolic perturbation, the same for every tet).
                    let inside = if num.abs() <= g.eps {
                        n.dot(TIE_BREAK) < 0.0
                    } else {
                        num > 0.0
                    };
                    if !inside {
                        return;
                    }
                } else if den > 0.0 {
                    // Eq. 3: t_i = (a_i − n_i·v) / (n_i·d)
                    t1 = t1.min(num / den); // exiting plane
                } else {
                    t0 = t0.max(num / den); // entering plane
                }
            }
            if t1 > t0 {
                out.push(Segment { t0, t1, tet: t });
            }
        });
        out.sort_unstable_by(|a, b| a.t0.total_cmp(&b.t0));
    }

    /// Scalar at a point of tet `t`.
    fn scalar_at(&self, t: u32, x: DVec3) -> f64 {
        let g = &self.geoms[t as usize];
        g.grad.dot(x) + g.offset
    }

    /// Integrates the model along one ray.
    pub fn integrate(&self, o: DVec3, d: DVec3, p: &Params, segs: &mut Vec<Segment>) -> [f64; 4] {
        self.segments(o, d, &p.clip, segs);
        let sample = |s: &Segment| {
            let sf = self.scalar_at(s.tet, o + s.t0 * d);
            let sb = self.scalar_at(s.tet, o + s.t1 * d);
            (sf, sb, s.t1 - s.t0)
        };
        let k = p.density;
        if p.depth_cue > 0.0 {
            return self.integrate_cued(segs, &sample, d, p);
        }
        match p.model {
            Model::Thickness => {
                let l: f64 = segs.iter().map(|s| s.t1 - s.t0).sum();
                [l, l, l, if segs.is_empty() { 0.0 } else { 1.0 }]
            }
            Model::Emission => {
                let mut acc = [0.0; 4];
                for s in segs.iter() {
                    let (sf, sb, l) = sample(s);
                    let e = segment::emission(&p.tf, k, sf, sb, l);
                    for i in 0..4 {
                        acc[i] += e[i];
                    }
                }
                acc
            }
            Model::Absorption => {
                let tau: f64 = segs
                    .iter()
                    .map(|s| {
                        let (sf, sb, l) = sample(s);
                        segment::optical_depth(&p.tf, k, sf, sb, l)
                    })
                    .sum();
                let t = (-tau).exp();
                [t, t, t, 1.0 - t]
            }
            Model::Mip => {
                let mut m = [0.0f64; 4];
                for s in segs.iter() {
                    let (sf, sb, _) = sample(s);
                    let c = segment::max_tf(&p.tf, sf, sb);
                    for i in 0..4 {
                        m[i] = m[i].max(c[i]);
                    }
                }
                m
            }
            Model::Volume => {
                let (mut c, mut tr) = ([0.0; 3], 1.0);
                for s in segs.iter() {
                    let (sf, sb, l) = sample(s);
                    let (cs, ts) = segment::volume(&p.tf, k, sf, sb, l, p.tolerance);
                    for i in 0..3 {
                        c[i] += tr * cs[i];
                    }
                    tr *= ts;
                }
                [c[0], c[1], c[2], 1.0 - tr]
            }
            Model::Iso => match first_hit(segs, &sample, p) {
                Some((s, _, iv)) => {
                    let c = shade(self.geoms[s.tet as usize].grad, d, iv, &p.lights);
                    [c[0], c[1], c[2], 1.0]
                }
                None => [0.0; 4],
            },
        }
    }

    /// [`Reference::integrate`] with depth cueing: on each segment the weight
    /// is `exp(−C·(t₀ + x))`, integrated with the contribution (adaptive
    /// Simpson to the scene's tolerance, closed forms where they exist).
    fn integrate_cued(
        &self,
        segs: &[Segment],
        sample: &dyn Fn(&Segment) -> (f64, f64, f64),
        d: DVec3,
        p: &Params,
    ) -> [f64; 4] {
        let (k, c, tol) = (p.density, p.depth_cue, p.tolerance);
        let at = |s: &Segment| (-c * s.t0).exp();
        match p.model {
            Model::Thickness => {
                let v: f64 = segs
                    .iter()
                    .map(|s| at(s) * segment::cued_length(s.t1 - s.t0, c))
                    .sum();
                [v, v, v, if segs.is_empty() { 0.0 } else { 1.0 }]
            }
            Model::Emission | Model::Absorption => {
                let mut acc = [0.0; 4];
                let mut tau = 0.0;
                for s in segs {
                    let (sf, sb, l) = sample(s);
                    let w = at(s);
                    let e = segment::emission_cued(&p.tf, k, sf, sb, l, tol, &|x| (-c * x).exp());
                    for i in 0..4 {
                        acc[i] += w * e[i];
                    }
                    tau += segment::optical_depth(&p.tf, k, sf, sb, l);
                }
                if p.model == Model::Emission {
                    [acc[0], acc[1], acc[2], tau]
                } else {
                    // The optical depth is what is cued; the alpha stays 1 − T.
                    let t = (-acc[3]).exp();
                    [t, t, t, -(-tau).exp_m1()]
                }
            }
            Model::Mip => {
                let mut m = [0.0f64; 4];
                for s in segs {
                    let (sf, sb, l) = sample(s);
                    let w = at(s);
                    let cm = segment::max_tf_cued(&p.tf, sf, sb, l, c);
                    let plain = segment::max_tf(&p.tf, sf, sb);
                    for i in 0..3 {
                        m[i] = m[i].max(w * cm[i]);
                    }
                    m[3] = m[3].max(plain[3]);
                }
                m
            }
            Model::Volume => {
                let (mut col, mut tr) = ([0.0; 3], 1.0);
                for s in segs {
                    let (sf, sb, l) = sample(s);
                    let w = at(s);
                    let (cs, ts) =
                        segment::volume_cued(&p.tf, k, sf, sb, l, tol, &|x| (-c * x).exp());
                    for i in 0..3 {
                        col[i] += tr * w * cs[i];
                    }
                    tr *= ts;
                }
                [col[0], col[1], col[2], 1.0 - tr]
            }
            Model::Iso => match first_hit(segs, sample, p) {
                Some((s, x, iv)) => {
                    let w = (-c * (s.t0 + x)).exp();
                    let col = shade(self.geoms[s.tet as usize].grad, d, iv, &p.lights);
                    [w * col[0], w * col[1], w * col[2], 1.0]
                }
                None => [0.0; 4],
            },
        }
    }

    /// Renders a whole image, multi-threaded, with a progress bar when slow.
    pub fn render(
        &self,
        camera: &Camera,
        width: usize,
        height: usize,
        p: &Params,
    ) -> Result<Image> {
        let view = camera.view(width, height)?;
        let mut img = Image::new(width, height, [0.0; 4]);
        let start = Instant::now();
        let bar = indicatif::ProgressBar::with_draw_target(
            Some(height as u64),
            indicatif::ProgressDrawTarget::hidden(),
        );
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "reference {bar:40} {pos}/{len} rows, {eta} left",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        let shown = AtomicBool::new(false);
        img.data
            .par_chunks_mut(width)
            .enumerate()
            .for_each_init(Vec::new, |segs, (j, row)| {
                for (i, px) in row.iter_mut().enumerate() {
                    let (o, d) = view.ray(i, j);
                    let v = self.integrate(o, d, p, segs);
                    *px = v.map(|x| x as f32);
                }
                if start.elapsed() > crate::progress::SHOW_AFTER
                    && !crate::progress::hidden()
                    && !shown.swap(true, Ordering::Relaxed)
                {
                    bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
                }
                bar.inc(1);
            });
        bar.finish_and_clear();
        Ok(img)
    }

    /// The values of the pixels `pixels` (column, row) of a `width`×`height`
    /// image, exactly as [`Reference::render`] gives them (the same rays),
    /// multi-threaded.
    pub fn render_pixels(
        &self,
        camera: &Camera,
        width: usize,
        height: usize,
        p: &Params,
        pixels: &[(usize, usize)],
    ) -> Result<Vec<[f32; 4]>> {
        let view = camera.view(width, height)?;
        let mut out = vec![[0.0; 4]; pixels.len()];
        out.par_chunks_mut(256)
            .zip(pixels.par_chunks(256))
            .for_each_init(Vec::new, |segs, (vals, pxs)| {
                for (v, &(i, j)) in vals.iter_mut().zip(pxs) {
                    let (o, d) = view.ray(i, j);
                    *v = self.integrate(o, d, p, segs).map(|x| x as f32);
                }
            });
        Ok(out)
    }
}

/// The first isosurface crossing along the ray: its segment, the distance into
/// the segment and the isovalue (the nearest crossing of any isovalue).
fn first_hit<'a>(
    segs: &'a [Segment],
    sample: &dyn Fn(&Segment) -> (f64, f64, f64),
    p: &'a Params,
) -> Option<(&'a Segment, f64, &'a Isovalue)> {
    segs.iter().find_map(|s| {
        let (sf, sb, l) = sample(s);
        p.isovalues
            .iter()
            .filter_map(|iv| segment::crossing(sf, sb, l, iv.value).map(|x| (x, iv)))
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(x, iv)| (s, x, iv))
    })
}

/// Flat shading of an isosurface hit (§5.2): the normal is the tet's gradient
/// direction turned towards the viewer; `colour·(ambient + Σ max(0, n·L)·light)`.
pub fn shade(grad: DVec3, d: DVec3, iv: &Isovalue, lights: &[Light]) -> [f64; 3] {
    let mut n = grad.normalize_or_zero();
    if n.dot(d) > 0.0 {
        n = -n;
    }
    let mut c = [ISO_AMBIENT; 3];
    for l in lights {
        let ndl = n.dot(DVec3::from_array(l.direction)).max(0.0);
        for (ci, li) in c.iter_mut().zip(l.color) {
            *ci += ndl * li;
        }
    }
    std::array::from_fn(|i| iv.color[i] * c[i])
}
