// Shared by modern.frag and compute.comp (needs modern_common.glsl): the
// closed forms of the transfer function over a segment (INTEGRATION_ANALYTIC)
// and, for isosurfaces, the first isovalue a segment crosses.

#if INTEGRATION_ANALYTIC
// The TF's point count is the variant's (TF_POINTS): the loops over its pieces
// unroll, and their loads of the knots come from fixed offsets.
#define TF_N TF_POINTS
float tf_s(int i) { return consts.tf_s4[i >> 2][i & 3]; }
#define tf_c consts.tf_c

vec4 tf_eval(float s) {
    if (s <= tf_s(0)) return tf_c[0];
    for (int i = 1; i < TF_N; i++) {
        if (s <= tf_s(i)) {
            float w = tf_s(i) - tf_s(i - 1);
            float t = w > 0.0 ? (s - tf_s(i - 1)) / w : 1.0;
            return mix(tf_c[i - 1], tf_c[i], t);
        }
    }
    return tf_c[TF_N - 1];
}

vec4 emitted(vec4 c) { return vec4(c.rgb * c.a, c.a); }

// ∫ of (a·rgb, a) over [lo, hi], exactly: on each linear TF piece the mean of
// a product of two linear functions from their ends, (2(f_a g_a + f_b g_b) +
// f_a g_b + f_b g_a) / 6; beyond the first and last points the TF is constant.
// One pass over the pieces, the same control flow in every lane.
vec4 emission_integral(float lo, float hi) {
    vec4 acc = max(min(hi, tf_s(0)) - lo, 0.0) * emitted(tf_c[0])
        + max(hi - max(lo, tf_s(TF_N - 1)), 0.0) * emitted(tf_c[TF_N - 1]);
    for (int i = 0; i + 1 < TF_N; i++) {
        float ka = tf_s(i);
        float kb = tf_s(i + 1);
        float a = max(lo, ka);
        float b = min(hi, kb);
        if (b > a) {
            // b > a implies kb > ka: the piece has width.
            vec4 ca = mix(tf_c[i], tf_c[i + 1], (a - ka) / (kb - ka));
            vec4 cb = mix(tf_c[i], tf_c[i + 1], (b - ka) / (kb - ka));
            vec3 m = (2.0 * (ca.rgb * ca.a + cb.rgb * cb.a) + ca.rgb * cb.a + cb.rgb * ca.a) / 6.0;
            acc += (b - a) * vec4(m, 0.5 * (ca.a + cb.a));
        }
    }
    return acc;
}

// Mean of (a·rgb, a) over [lo, hi], exactly (the point's value where the
// range is below f32's resolution).
vec4 mean_emission(float lo, float hi) {
    if (hi - lo <= 1e-6 * max(1.0, abs(hi) + abs(lo))) return emitted(tf_eval(0.5 * (lo + hi)));
    return emission_integral(lo, hi) / (hi - lo);
}

vec4 max_tf(float lo, float hi) {
    vec4 m = max(tf_eval(lo), tf_eval(hi));
    for (int i = 0; i < TF_N; i++) {
        if (tf_s(i) > lo && tf_s(i) < hi) m = max(m, tf_c[i]);
    }
    return m;
}

#if MODEL_VOLUME
// The TF on region p of the scalar axis at s: p = −1 below the first point,
// TF_N − 1 above the last (constant there), else the linear piece from point p.
vec4 tf_region(int p, float s) {
    if (p < 0) return tf_c[0];
    if (p >= TF_N - 1) return tf_c[TF_N - 1];
    float w = tf_s(p + 1) - tf_s(p);
    return w > 0.0 ? mix(tf_c[p], tf_c[p + 1], clamp((s - tf_s(p)) / w, 0.0, 1.0)) : tf_c[p + 1];
}

// Optical depth a step of the volume integration takes at most: each step's
// emission is integrated by 4-point Gauss–Legendre, whose error on
// exp(−x)·(linear) over x ≤ 1/2 is far below f32's.
const float VOLUME_STEP_DEPTH = 0.5;
// Past this transmittance the rest of a segment adds nothing f32 can hold.
const float VOLUME_OPAQUE = 1.0e-8;
// Steps a segment takes at most (a guard; VOLUME_OPAQUE ends opaque segments first).
const int VOLUME_MAX_STEPS = 512;

// Emission–absorption over a segment of length l whose scalar runs linearly
// from s_f (entry) to s_b, density k, the emission weighted in the segment by
// exp(−cue·x) (x from the entry; cue = 0: none): (C, 1 − T) with
// C = ∫ k·a·rgb·T(x)·exp(−cue·x) dx and T(x) the attenuation from the entry,
// premultiplied as the 3D table holds it. The TF regions are taken front to
// back; on each, a, rgb are linear in x, so T is the exponential of a
// quadratic (exact per step), and C is summed over steps of optical depth at
// most VOLUME_STEP_DEPTH.
vec4 volume_segment(float s_f, float s_b, float l, float k, float cue) {
    const float xi[4] = float[4](-0.8611363116, -0.3399810436, 0.3399810436, 0.8611363116);
    const float wt[4] = float[4](0.3478548451, 0.6521451549, 0.6521451549, 0.3478548451);
    float ds = s_b - s_f;
    bool flat_s = abs(ds) <= 1.0e-7 * max(1.0, abs(s_f) + abs(s_b));
    vec3 c = vec3(0.0);
    float T = 1.0;
    int steps = 0;
    for (int j = 0; j <= TF_N; j++) {
        // Regions in the order the segment meets them.
        int p = ds >= 0.0 ? j - 1 : TF_N - 1 - j;
        float r_lo = p < 0 ? -3.0e38 : tf_s(p);
        float r_hi = p >= TF_N - 1 ? 3.0e38 : tf_s(p + 1);
        float u0, u1;
        if (flat_s) {
            bool inside = s_f >= r_lo && (s_f < r_hi || p >= TF_N - 1);
            u0 = 0.0;
            u1 = inside ? 1.0 : 0.0;
        } else {
            float ua = (r_lo - s_f) / ds;
            float ub = (r_hi - s_f) / ds;
            u0 = clamp(min(ua, ub), 0.0, 1.0);
            u1 = clamp(max(ua, ub), 0.0, 1.0);
        }
        if (!(u1 > u0)) continue;
        vec4 e0 = tf_region(p, s_f + ds * u0);
        vec4 e1 = tf_region(p, s_f + ds * u1);
        float kl = k * l;
        float amax = max(e0.a, e1.a);
        float step_u = amax > 0.0 ? VOLUME_STEP_DEPTH / (kl * amax) : (u1 - u0);
        float v = u0;
        while (v < u1 && T > VOLUME_OPAQUE && steps < VOLUME_MAX_STEPS) {
            float h = min(step_u, u1 - v);
            vec4 ea = mix(e0, e1, (v - u0) / (u1 - u0));
            vec4 eb = mix(e0, e1, (v + h - u0) / (u1 - u0));
            vec3 acc = vec3(0.0);
            for (int q = 0; q < 4; q++) {
                float t = 0.5 * (1.0 + xi[q]);
                float x = t * h;
                vec4 e = mix(ea, eb, t);
                float depth = kl * x * (ea.a + 0.5 * (eb.a - ea.a) * t);
                acc += wt[q] * (kl * e.a) * e.rgb * exp(-depth - cue * l * (v + x));
            }
            c += T * (0.5 * h) * acc;
            T *= exp(-kl * h * 0.5 * (ea.a + eb.a));
            v += h;
            steps++;
        }
    }
    return vec4(c, 1.0 - T);
}
#endif
#endif

#if MODEL_ISO
// An isovalue within this fraction of a segment's scalar range counts as
// crossed. An isovalue equal to vertex values (round numbers on a structured
// mesh) puts the surface on faces shared by two tets, where each tet's f32 range
// may just miss it: holes, where the reference (f64) sees the surface.
const float ISO_REACH = 1.0e-6;
// Two tets sharing such a face report the same hit (one at its exit, one at its
// entry): the earlier segment along the ray wins, as in the reference, by
// shortening the depth key by this fraction of the distance into the segment.
// Only surfaces closer than ISO_TIE_BIAS·l apart could swap.
const float ISO_TIE_BIAS = 1.0e-3;

// The first isovalue crossed in a segment of length l whose scalar runs from
// s_f to s_b: its distance from the entry (or a huge value) and its material colour.
float first_crossing_of(float s_f, float s_b, float l, out vec3 material) {
    float lo = min(s_f, s_b);
    float hi = max(s_f, s_b);
    float reach = ISO_REACH * max(abs(lo), abs(hi));
    float best = 3.0e38;
    material = vec3(0.0);
    for (int k = 0; k < int(consts.counts.z); k++) {
        float v = consts.iso[k].x;
        if (v >= lo - reach && v <= hi + reach) {
            float t = s_b == s_f ? 0.0 : clamp(l * (v - s_f) / (s_b - s_f), 0.0, l);
            if (t < best) {
                best = t;
                material = consts.iso[k].yzw;
            }
        }
    }
    return best;
}

// The depth order of a hit `best` into a segment entered at t0 (ties: the
// earlier segment first).
float hit_key(float t0, float best) {
    return t0 + (1.0 - ISO_TIE_BIAS) * best;
}

// The same for the segment [t0, t0 + l] of ray o + t·d through tet `tet`.
float first_crossing(uint tet, vec3 o, vec3 d, float t0, float l, out vec3 material) {
    vec2 s = scalar_ends(tet, o, d, t0, l);
    return first_crossing_of(s.x, s.y, l, material);
}
#endif
