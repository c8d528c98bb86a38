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
#[derive(Debug, Clone, Copy)]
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
        // Steps of unit optical depth: an adaptive rule sampling a piece whose
        // light is spent within a sliver of it (an opaque cell whose opacity starts
        // at 0) would see nothing but zeros and stop. Past NO_LIGHT_DEPTH nothing
        // is left to integrate, in this piece or a later one.
        if tau0 < NO_LIGHT_DEPTH {
            let mut y0 = 0.0;
            for end in depth_steps(k * a0, k * a1, h, tau0, NO_LIGHT_DEPTH, 1.0) {
                let piece = adaptive_simpson3(&f, y0, end, tol * (end - y0) / h, 48);
                for i in 0..3 {
                    c[i] += piece[i];
                }
                y0 = end;
            }
        }
        tau0 += k * h * 0.5 * (e0[3] + e1[3]);
    }
    (c, (-tau0).exp())
}

/// The optical depth past which no light is left to integrate (e^{−80} < 1e-34).
pub const NO_LIGHT_DEPTH: f64 = 80.0;

/// The ends of the steps of a stretch `h` long (`y` from its start, the last
/// `h`) at which its optical depth `τ(y) = p·y + q·y²/2` passes each multiple of
/// `step`, up to the point where `τ0 + τ(y)` reaches `stop` (the stretch ends
/// there: no light is left).
fn depth_steps(p: f64, q: f64, h: f64, tau0: f64, stop: f64, step: f64) -> Vec<f64> {
    let total = p * h + 0.5 * q * h * h;
    let mut ends = Vec::new();
    let mut j = step;
    while j < total {
        // τ(y) = j, the root in [0, h] in its stable form.
        let y = 2.0 * j / (p + (p * p + 2.0 * q * j).max(0.0).sqrt());
        if y.is_finite() && y > ends.last().copied().unwrap_or(0.0) && y < h {
            ends.push(y);
        }
        if tau0 + j >= stop {
            return ends;
        }
        j += step;
    }
    ends.push(h);
    ends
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
/// scalar depends on `u = x/l` only. Each TF piece is cut into `2·per_piece`
/// intervals in `u`, on which the emission `e = k·a·rgb` and the exponent
/// `β = k·A(u) + cue·u` (`A(u) = ∫₀ᵘ a`) are exact. An interval whose optical
/// depth at length `l` is small (`l·Δβ ≤` [`SIMPSON_DEPTH`]) is integrated by
/// Simpson's rule, `exp(−l·β)` at its nodes a running product over the equally
/// spaced lengths; a steeper one — an opaque cell, whose attenuation falls
/// within `1/(l·k·a)` of the segment, closer than any fixed node spacing — by
/// 4-point Gauss–Legendre steps of optical depth at most [`GAUSS_DEPTH`], until
/// no light is left ([`NO_LIGHT_DEPTH`]).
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
    let m = 2 * per_piece.max(1);
    let mut spans: Vec<Span> = Vec::new();
    let mut a_total = 0.0; // ∫ a du before the piece
                           // The pieces in units of the segment's length (u = x/l).
    for piece in segment_pieces(tf, sf, sb, 1.0) {
        let step = piece.h / m as f64;
        spans.extend((0..m).map(|j| Span {
            piece,
            a_before: a_total,
            y0: j as f64 * step,
            h: step,
        }));
        a_total += piece.h * 0.5 * (piece.e0[3] + piece.e1[3]);
    }
    // Per interval, (e, β) at its start, middle and end.
    let nodes: Vec<[([f64; 3], f64); 3]> = spans
        .iter()
        .map(|sp| [0.0, 0.5, 1.0].map(|t| sp.at(t, k, cue)))
        .collect();
    let ratio: Vec<[f64; 3]> = nodes
        .iter()
        .map(|n| n.map(|(_, b)| (-dl * b).exp()))
        .collect();
    let mut running: Vec<[f64; 3]> = vec![[1.0; 3]; spans.len()];
    let tau_unit = k * a_total; // optical depth per unit length
    let no_light = (-NO_LIGHT_DEPTH).exp();
    (0..count)
        .map(|kz| {
            let l = kz as f64 * dl;
            let mut c = [0.0; 3];
            for (j, (sp, n)) in spans.iter().zip(&nodes).enumerate() {
                if kz > 0 {
                    for i in 0..3 {
                        running[j][i] *= ratio[j][i];
                    }
                }
                let r = running[j];
                if l * (n[2].1 - n[0].1) <= SIMPSON_DEPTH {
                    let w = l * sp.h / 6.0;
                    for (i, ci) in c.iter_mut().enumerate() {
                        *ci += w * (n[0].0[i] * r[0] + 4.0 * n[1].0[i] * r[1] + n[2].0[i] * r[2]);
                    }
                } else if r[0] > no_light {
                    sp.add_steep(l, k, cue, &mut c);
                } else {
                    // β only grows: every later interval is darker still.
                    break;
                }
            }
            [c[0], c[1], c[2], -(-tau_unit * l).exp_m1()]
        })
        .collect()
}

/// The optical depth up to which an interval of a `volume` texel is integrated
/// by Simpson's rule (its relative error about depth⁴/2880: 1.4e-6).
pub const SIMPSON_DEPTH: f64 = 0.25;
/// The optical depth of a Gauss–Legendre step in a steep interval (4 points:
/// relative error below 1e-7 on an exponential).
pub const GAUSS_DEPTH: f64 = 1.0;

/// One interval of a TF piece, in units of the segment's length.
#[derive(Debug, Clone, Copy)]
struct Span {
    piece: Piece,
    /// `∫ a du` before the piece.
    a_before: f64,
    /// Where the interval starts in the piece, and its width.
    y0: f64,
    h: f64,
}

impl Span {
    /// `(e, β)` at `t ∈ [0, 1]` across the interval: exact (a and rgb linear
    /// on the piece, `A` their exact integral).
    fn at(&self, t: f64, k: f64, cue: f64) -> ([f64; 3], f64) {
        let p = &self.piece;
        let y = self.y0 + t * self.h;
        let c = lerp4(p.e0, p.e1, y / p.h);
        let a_cum = self.a_before + y * 0.5 * (p.e0[3] + c[3]);
        (
            [k * c[3] * c[0], k * c[3] * c[1], k * c[3] * c[2]],
            k * a_cum + cue * (p.x0 + y),
        )
    }

    /// `∫ l·e·exp(−l·β) du` over the interval, in 4-point Gauss–Legendre steps
    /// of optical depth [`GAUSS_DEPTH`] ([`depth_steps`]), stopped once no light
    /// is left ([`NO_LIGHT_DEPTH`]).
    fn add_steep(&self, l: f64, k: f64, cue: f64, c: &mut [f64; 3]) {
        const X: [f64; 4] = [
            -0.861_136_311_594_052_6,
            -0.339_981_043_584_856_3,
            0.339_981_043_584_856_3,
            0.861_136_311_594_052_6,
        ];
        const W: [f64; 4] = [
            0.347_854_845_137_453_9,
            0.652_145_154_862_546_1,
            0.652_145_154_862_546_1,
            0.347_854_845_137_453_9,
        ];
        let p = &self.piece;
        // The depth across the interval: l·(k·a + cue) at its start, a linear in y.
        let alpha = lerp4(p.e0, p.e1, self.y0 / p.h)[3];
        let slope = l * (k * alpha + cue);
        let curve = l * k * (p.e1[3] - p.e0[3]) / p.h;
        let (_, b0) = self.at(0.0, k, cue);
        let mut y0 = 0.0;
        for end in depth_steps(slope, curve, self.h, l * b0, NO_LIGHT_DEPTH, GAUSS_DEPTH) {
            let half = 0.5 * (end - y0);
            for (x, w) in X.iter().zip(W) {
                let (e, b) = self.at((y0 + half * (1.0 + x)) / self.h, k, cue);
                let f = l * half * w * (-l * b).exp();
                for i in 0..3 {
                    c[i] += f * e[i];
                }
            }
            y0 = end;
        }
    }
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
