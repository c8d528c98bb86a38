//! Exact integrals over one ray segment through a tet: the scalar runs linearly
//! from `s_f` (entry) to `s_b` (exit) over the length `l` (Eq. 1, §3.1), and the
//! TF is piecewise linear in `s`, so every integrand is a polynomial in `x` on
//! each piece between TF knots. These closed forms are the ground truth of the
//! reference renderer and the values the pre-integration tables store.

use super::tf::TransferFunction;

/// Breakpoints of `[s_f, s_b]` (in `s`, ascending from `s_f` towards `s_b`) at the
/// TF's knots, as fractions `u ∈ [0, 1]` of the segment.
fn pieces(tf: &TransferFunction, sf: f64, sb: f64) -> Vec<f64> {
    let mut u = vec![0.0];
    if sb != sf {
        let (lo, hi) = (sf.min(sb), sf.max(sb));
        let mut k: Vec<f64> = tf
            .knots_between(lo, hi)
            .map(|s| (s - sf) / (sb - sf))
            .collect();
        k.sort_by(f64::total_cmp);
        u.extend(k);
    }
    u.push(1.0);
    u
}

/// One TF piece of a segment of length `l`: it starts `x0` from the entry, is
/// `h > 0` long, and the TF is `e0` at its start and `e1` at its end (linear between).
struct Piece {
    x0: f64,
    h: f64,
    e0: [f64; 4],
    e1: [f64; 4],
}

/// The segment's non-empty TF pieces, entry to exit.
fn segment_pieces(
    tf: &TransferFunction,
    sf: f64,
    sb: f64,
    l: f64,
) -> impl Iterator<Item = Piece> + '_ {
    let u = pieces(tf, sf, sb);
    let s_at = move |t: f64| sf + t * (sb - sf);
    (0..u.len().saturating_sub(1)).filter_map(move |i| {
        let (x0, x1) = (u[i] * l, u[i + 1] * l);
        (x1 > x0).then(|| Piece {
            x0,
            h: x1 - x0,
            e0: tf.eval(s_at(u[i])),
            e1: tf.eval(s_at(u[i + 1])),
        })
    })
}

fn lerp4(a: [f64; 4], b: [f64; 4], t: f64) -> [f64; 4] {
    std::array::from_fn(|i| a[i] + t * (b[i] - a[i]))
}

/// Mean over the segment of `(a·r, a·g, a·b, a)` — exact: on each piece the
/// product of two linear functions is quadratic, which Simpson's rule integrates
/// exactly.
pub fn mean_emission(tf: &TransferFunction, sf: f64, sb: f64) -> [f64; 4] {
    let u = pieces(tf, sf, sb);
    let s_at = |t: f64| sf + t * (sb - sf);
    let mut acc = [0.0; 4];
    for w in u.windows(2) {
        let (u0, u1) = (w[0], w[1]);
        let h = u1 - u0;
        if h <= 0.0 {
            continue;
        }
        let c0 = tf.eval(s_at(u0));
        let c1 = tf.eval(s_at(u1));
        let cm = lerp4(c0, c1, 0.5); // TF is linear on the piece
        let f = |c: [f64; 4]| [c[3] * c[0], c[3] * c[1], c[3] * c[2], c[3]];
        let (f0, fm, f1) = (f(c0), f(cm), f(c1));
        for i in 0..4 {
            acc[i] += h / 6.0 * (f0[i] + 4.0 * fm[i] + f1[i]);
        }
    }
    acc
}

/// The antiderivative `F(s) = ∫ (a·r, a·g, a·b, a) ds` of a TF, from its first
/// knot: on each piece the integrand is quadratic, so Simpson's rule gives each
/// piece's integral exactly, and `F` at any `s` is a prefix sum plus one partial
/// piece. [`mean_emission`] over a segment is then `(F(s_b) − F(s_f))/(s_b − s_f)`
/// in O(log knots) instead of a sum over every knot between: a table of a map with
/// 100,000 points costs O(texels · log points + points), not O(texels · points).
pub struct EmissionPrefix<'a> {
    tf: &'a TransferFunction,
    /// `F` at each knot.
    at_knot: Vec<[f64; 4]>,
}

fn emission_density(c: [f64; 4]) -> [f64; 4] {
    [c[3] * c[0], c[3] * c[1], c[3] * c[2], c[3]]
}

/// `∫ f` over `[s0, s1]` where the TF is linear (Simpson, exact for the quadratic).
fn simpson_piece(tf: &TransferFunction, s0: f64, s1: f64) -> [f64; 4] {
    let (c0, c1) = (tf.eval(s0), tf.eval(s1));
    let (f0, fm, f1) = (
        emission_density(c0),
        emission_density(lerp4(c0, c1, 0.5)),
        emission_density(c1),
    );
    std::array::from_fn(|i| (s1 - s0) / 6.0 * (f0[i] + 4.0 * fm[i] + f1[i]))
}

impl<'a> EmissionPrefix<'a> {
    pub fn new(tf: &'a TransferFunction) -> Self {
        let mut at_knot = Vec::with_capacity(tf.points.len());
        let mut acc = [0.0; 4];
        at_knot.push(acc);
        for w in tf.points.windows(2) {
            let piece = simpson_piece(tf, w[0].0, w[1].0);
            for i in 0..4 {
                acc[i] += piece[i];
            }
            at_knot.push(acc);
        }
        EmissionPrefix { tf, at_knot }
    }

    /// `F(s)`; constant TF beyond the ends, so `F` runs on linearly there.
    fn at(&self, s: f64) -> [f64; 4] {
        let p = &self.tf.points;
        let k = p.partition_point(|q| q.0 <= s).max(1) - 1;
        let (sk, ck) = p[k];
        let (base, part) = if s <= p[0].0 {
            ([0.0; 4], emission_density(ck).map(|f| f * (s - sk)))
        } else if k + 1 == p.len() {
            (self.at_knot[k], emission_density(ck).map(|f| f * (s - sk)))
        } else {
            (self.at_knot[k], simpson_piece(self.tf, sk, s))
        };
        std::array::from_fn(|i| base[i] + part[i])
    }

    /// [`mean_emission`] over `[s_f, s_b]`, to rounding.
    pub fn mean(&self, sf: f64, sb: f64) -> [f64; 4] {
        if sf == sb {
            return emission_density(self.tf.eval(sf));
        }
        let (a, b) = (self.at(sf), self.at(sb));
        std::array::from_fn(|i| (b[i] - a[i]) / (sb - sf))
    }
}

/// Emission only: `(∫ k·a·rgb dx, ∫ k·a dx)` over the segment (GUIDE.md §4).
pub fn emission(tf: &TransferFunction, k: f64, sf: f64, sb: f64, l: f64) -> [f64; 4] {
    mean_emission(tf, sf, sb).map(|m| m * k * l)
}

/// Optical depth `τ = ∫ k·a dx` over the segment.
pub fn optical_depth(tf: &TransferFunction, k: f64, sf: f64, sb: f64, l: f64) -> f64 {
    mean_emission(tf, sf, sb)[3] * k * l
}

/// Componentwise maximum of the TF over `[min(s_f, s_b), max(s_f, s_b)]`: the
/// maximum of a piecewise linear function is at an end or a knot.
pub fn max_tf(tf: &TransferFunction, sf: f64, sb: f64) -> [f64; 4] {
    let (lo, hi) = (sf.min(sb), sf.max(sb));
    let mut m = tf.eval(lo);
    let mut upd = |c: [f64; 4]| {
        for i in 0..4 {
            m[i] = m[i].max(c[i]);
        }
    };
    upd(tf.eval(hi));
    for s in tf.knots_between(lo, hi) {
        upd(tf.eval(s));
    }
    m
}

/// Emission–absorption over one segment, front to back:
/// `C = ∫₀ˡ k·a·rgb·exp(−∫₀ˣ k·a) dx`, returned with the segment's transmittance.
/// On each TF piece `a` and `rgb` are linear in `x` and `τ(x)` quadratic; the
/// integral is done by adaptive Simpson to absolute tolerance `tol` per piece
/// (relative to the piece's emission bound), with the transmittance exact.
pub fn volume(
    tf: &TransferFunction,
    k: f64,
    sf: f64,
    sb: f64,
    l: f64,
    tol: f64,
) -> ([f64; 3], f64) {
    volume_cued(tf, k, sf, sb, l, tol, &|_| 1.0)
}

/// [`volume`] with every contribution weighted by `cue(x)` (depth cueing: the
/// emission at `x` along the segment counts `cue(x)` times; the transmittance
/// is not weighted).
pub fn volume_cued(
    tf: &TransferFunction,
    k: f64,
    sf: f64,
    sb: f64,
    l: f64,
    tol: f64,
    cue: &dyn Fn(f64) -> f64,
) -> ([f64; 3], f64) {
    let mut c = [0.0; 3];
    let mut tau0 = 0.0; // optical depth before the piece
    for Piece { x0, h, e0, e1 } in segment_pieces(tf, sf, sb, l) {
        // On the piece, with y = x − x0: a(y) = a0 + a1·y, τ(y) = k(a0·y + a1·y²/2).
        let a0 = e0[3];
        let a1 = (e1[3] - e0[3]) / h;
        let f = |y: f64| -> [f64; 3] {
            let t = y / h;
            let a = a0 + a1 * y;
            let tr = (-(tau0 + k * (a0 * y + 0.5 * a1 * y * y))).exp() * cue(x0 + y);
            std::array::from_fn(|i| k * a * (e0[i] + t * (e1[i] - e0[i])) * tr)
        };
        let piece = adaptive_simpson3(&f, 0.0, h, tol, 48);
        for i in 0..3 {
            c[i] += piece[i];
        }
        tau0 += k * h * 0.5 * (e0[3] + e1[3]);
    }
    (c, (-tau0).exp())
}

/// `(∫ k·a·rgb·cue(x) dx, ∫ k·a·cue(x) dx)` over the segment: emission (and,
/// in the last component, optical depth) with each contribution weighted by
/// `cue(x)`, by adaptive Simpson per TF piece to absolute tolerance `tol`.
pub fn emission_cued(
    tf: &TransferFunction,
    k: f64,
    sf: f64,
    sb: f64,
    l: f64,
    tol: f64,
    cue: &dyn Fn(f64) -> f64,
) -> [f64; 4] {
    let mut acc = [0.0; 4];
    for Piece { x0, h, e0, e1 } in segment_pieces(tf, sf, sb, l) {
        let at = |y: f64| lerp4(e0, e1, y / h);
        let rgb = adaptive_simpson3(
            &|y| {
                let c = at(y);
                let wgt = k * c[3] * cue(x0 + y);
                [wgt * c[0], wgt * c[1], wgt * c[2]]
            },
            0.0,
            h,
            tol,
            48,
        );
        let a = adaptive_simpson3(&|y| [k * at(y)[3] * cue(x0 + y), 0.0, 0.0], 0.0, h, tol, 48);
        for i in 0..3 {
            acc[i] += rgb[i];
        }
        acc[3] += a[0];
    }
    acc
}

/// Componentwise maximum over the segment of `TF(s(x))·exp(−c·x)` (depth-cued
/// MIP, `c ≥ 0`): on each TF piece a component is `(p + q·y)·exp(−c·y)` up to
/// a constant factor, whose maximum is at an end or where its derivative
/// vanishes, `y* = 1/c − p/q`.
pub fn max_tf_cued(tf: &TransferFunction, sf: f64, sb: f64, l: f64, c: f64) -> [f64; 4] {
    if c <= 0.0 || l <= 0.0 {
        return max_tf(tf, sf, sb);
    }
    let mut m = [0.0f64; 4];
    for Piece { x0, h, e0, e1 } in segment_pieces(tf, sf, sb, l) {
        for i in 0..4 {
            let (p, q) = (e0[i], (e1[i] - e0[i]) / h);
            let f = |y: f64| (p + q * y) * (-c * (x0 + y)).exp();
            let mut best = f(0.0).max(f(h));
            if q != 0.0 {
                let y = 1.0 / c - p / q;
                if y > 0.0 && y < h {
                    best = best.max(f(y));
                }
            }
            m[i] = m[i].max(best);
        }
    }
    m
}

/// `∫₀ˡ exp(−c·x) dx` (`l` when `c = 0`), without cancellation for small `c·l`.
pub fn cued_length(l: f64, c: f64) -> f64 {
    if c > 0.0 {
        -(-c * l).exp_m1() / c
    } else {
        l
    }
}

/// Emission–absorption of a segment for every length of `lengths` at once:
/// for each, `(C_rgb, 1 − T)` with `C = ∫₀ˡ k·a·rgb·T(x)·exp(−cue·x) dx` — the
/// texels of one `(s_f, s_b)` column of the 3D `volume` table. The segment's
/// scalar depends on `u = x/l` only, so with composite Simpson nodes `u_j` on
/// each TF piece (`per_piece` intervals), `A(u) = ∫₀ᵘ a` exact at the nodes, and
/// `β_j = k·A(u_j) + cue·u_j`, the integral is `Σ w_j·l·k·a_j·rgb_j·exp(−l·β_j)`;
/// the lengths are equally spaced, so `exp(−l·β_j)` is a running product.
#[allow(clippy::too_many_arguments)]
pub fn volume_by_length(
    tf: &TransferFunction,
    k: f64,
    sf: f64,
    sb: f64,
    dl: f64,
    count: usize,
    cue: f64,
    per_piece: usize,
) -> Vec<[f64; 4]> {
    let m = per_piece.max(1);
    // Nodes: (weight in u, k·a·rgb, β).
    let mut nodes: Vec<(f64, [f64; 3], f64)> = Vec::new();
    let mut a_total = 0.0; // ∫ a du before the piece
                           // The pieces in units of the segment's length (u = x/l).
    for Piece {
        x0: u0,
        h,
        e0: c0,
        e1: c1,
    } in segment_pieces(tf, sf, sb, 1.0)
    {
        let step = h / (2 * m) as f64;
        for j in 0..=2 * m {
            let y = j as f64 * step;
            let c = lerp4(c0, c1, y / h);
            // a is linear on the piece: ∫₀ʸ a = y·(a0 + a(y))/2, exact.
            let a_cum = a_total + y * 0.5 * (c0[3] + c[3]);
            let simpson = if j == 0 || j == 2 * m {
                1.0
            } else if j % 2 == 1 {
                4.0
            } else {
                2.0
            };
            let wgt = simpson * step / 3.0;
            let e = [k * c[3] * c[0], k * c[3] * c[1], k * c[3] * c[2]];
            nodes.push((wgt, e, k * a_cum + cue * (u0 + y)));
        }
        a_total += h * 0.5 * (c0[3] + c1[3]);
    }
    let ratio: Vec<f64> = nodes.iter().map(|n| (-dl * n.2).exp()).collect();
    let mut running: Vec<f64> = vec![1.0; nodes.len()];
    let tau_unit = k * a_total; // optical depth per unit length
    (0..count)
        .map(|kz| {
            let l = kz as f64 * dl;
            let mut c = [0.0; 3];
            for (j, n) in nodes.iter().enumerate() {
                if kz > 0 {
                    running[j] *= ratio[j];
                }
                let f = n.0 * l * running[j];
                for (ci, e) in c.iter_mut().zip(n.1) {
                    *ci += f * e;
                }
            }
            [c[0], c[1], c[2], -(-tau_unit * l).exp_m1()]
        })
        .collect()
}

fn simpson3(fa: [f64; 3], fm: [f64; 3], fb: [f64; 3], h: f64) -> [f64; 3] {
    std::array::from_fn(|i| h / 6.0 * (fa[i] + 4.0 * fm[i] + fb[i]))
}

/// Adaptive Simpson for a 3-vector integrand; stops when the Richardson estimate
/// of the error is below `tol` in every component.
pub fn adaptive_simpson3(
    f: &dyn Fn(f64) -> [f64; 3],
    a: f64,
    b: f64,
    tol: f64,
    depth: u32,
) -> [f64; 3] {
    let fa = f(a);
    let fb = f(b);
    let m = 0.5 * (a + b);
    let fm = f(m);
    let whole = simpson3(fa, fm, fb, b - a);
    rec(f, a, b, fa, fm, fb, whole, tol, depth)
}

#[allow(clippy::too_many_arguments)]
fn rec(
    f: &dyn Fn(f64) -> [f64; 3],
    a: f64,
    b: f64,
    fa: [f64; 3],
    fm: [f64; 3],
    fb: [f64; 3],
    whole: [f64; 3],
    tol: f64,
    depth: u32,
) -> [f64; 3] {
    let m = 0.5 * (a + b);
    let lm = 0.5 * (a + m);
    let rm = 0.5 * (m + b);
    let flm = f(lm);
    let frm = f(rm);
    let left = simpson3(fa, flm, fm, m - a);
    let right = simpson3(fm, frm, fb, b - m);
    let err = (0..3)
        .map(|i| (left[i] + right[i] - whole[i]).abs())
        .fold(0.0, f64::max);
    if depth == 0 || err <= 15.0 * tol {
        return std::array::from_fn(|i| {
            left[i] + right[i] + (left[i] + right[i] - whole[i]) / 15.0
        });
    }
    let l = rec(f, a, m, fa, flm, fm, left, tol * 0.5, depth - 1);
    let r = rec(f, m, b, fm, frm, fb, right, tol * 0.5, depth - 1);
    std::array::from_fn(|i| l[i] + r[i])
}

/// How close (relative) to a segment's scalar range an isovalue counts as
/// crossed. An isovalue equal to vertex values puts the surface on faces
/// shared by two cells, where rounding may leave it outside both ranges; with
/// the margin the earlier cell along the ray always takes it.
pub const CROSSING_REACH: f64 = 1e-12;

/// Where along the segment (as a length from the entry) the scalar first
/// crosses `value`, if it does.
pub fn crossing(sf: f64, sb: f64, l: f64, value: f64) -> Option<f64> {
    let (lo, hi) = (sf.min(sb), sf.max(sb));
    let reach = CROSSING_REACH * lo.abs().max(hi.abs());
    if value < lo - reach || value > hi + reach {
        return None;
    }
    if sb == sf {
        return Some(0.0);
    }
    Some((l * (value - sf) / (sb - sf)).clamp(0.0, l))
}
