#version 450
// Paper stage: §8 future work — the exit point per fragment. Eq. 3 against the
// tet's planes read from memory (no minimum texture, no per-vertex ray
// parameters, so no edge artifacts), Eq. 1 for s_b, then the pre-integrated
// table of the legacy path or the closed-form integrals. Perspective needs
// nothing else: d is the pixel's own ray direction.
//
// Variants (#define): MODEL_THICKNESS | MODEL_EMISSION | MODEL_ABSORPTION | MODEL_MIP
// | MODEL_VOLUME (§5: the 3D emission–absorption table, premultiplied, composited
// "over" in visibility order) | MODEL_ISO (§5.2 without a table: the exact first
// crossing, its depth written); PERSPECTIVE; INTEGRATION_ANALYTIC; CLIP;
// DEPTH_CUE (§5: each contribution weighted by exp(−C·z), per segment). Values (the transfer function's
// knots, the clip planes, the tie-break direction) come in `consts`.

#include "modern_common.glsl"
#include "modern_segment.glsl"

layout(location = 0) flat in uint tet_id;

#if !MODEL_THICKNESS && !MODEL_ISO && !INTEGRATION_ANALYTIC
#if MODEL_ABSORPTION || MODEL_VOLUME
layout(set = 0, binding = 5) uniform sampler3D preintegration_table;
#else
layout(set = 0, binding = 5) uniform sampler2D preintegration_table;
#endif
#endif

layout(location = 0) out vec4 color;

#if INTEGRATION_ANALYTIC
#define TF_N int(consts.counts.y)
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

// Mean of (a·rgb, a) over [lo, hi]: exact (Simpson on each linear TF piece,
// where the integrand is quadratic).
vec4 mean_emission(float lo, float hi) {
    if (hi - lo <= 1e-6 * max(1.0, abs(hi) + abs(lo))) return emitted(tf_eval(0.5 * (lo + hi)));
    vec4 acc = vec4(0.0);
    float a = lo;
    for (int i = 0; i <= TF_N; i++) {
        float b = i < TF_N ? min(tf_s(i), hi) : hi;
        if (b > a) {
            vec4 ca = tf_eval(a);
            vec4 cb = tf_eval(b);
            acc += (b - a) / 6.0 * (emitted(ca) + 4.0 * emitted(0.5 * (ca + cb)) + emitted(cb));
            a = b;
        }
    }
    return acc / (hi - lo);
}

vec4 max_tf(float lo, float hi) {
    vec4 m = max(tf_eval(lo), tf_eval(hi));
    for (int i = 0; i < TF_N; i++) {
        if (tf_s(i) > lo && tf_s(i) < hi) m = max(m, tf_c[i]);
    }
    return m;
}
#endif

void main() {
    // The pixel's own ray (GUIDE.md §3), from its centre: the segment does not
    // depend on where the rasterizer snapped the vertices.
    vec3 o, d;
    pixel_ray(gl_FragCoord.xy, o, d);
    float t0, t1;
    if (!tet_segment(tet_id, o, d, t0, t1)) discard;
    float l = t1 - t0;

#if DEPTH_CUE
    // z = t along the unit ray (from the eye, or the image plane when orthographic).
    float cue = pc.cue.x;
    float at_entry = exp(-cue * t0);
#endif
#if MODEL_THICKNESS
#if DEPTH_CUE
    // ∫ exp(−C·z) dz over the segment, exactly.
    float lc = cue * l > 1e-4 ? at_entry * (1.0 - exp(-cue * l)) / cue : at_entry * l * (1.0 - 0.5 * cue * l);
    color = vec4(vec3(lc * pc.misc.x), 1.0);
#else
    color = vec4(vec3(l * pc.misc.x), 1.0);
#endif
#elif MODEL_ISO
    // Eq. 1 solved for each isovalue: the first crossing from s_f wins (for
    // s_f < s_b smaller isovalues occlude larger ones, and the reverse).
    vec4 lin = linear[tet_id];
    float s_f = dot(lin.xyz, o + t0 * d) + lin.w;
    float s_b = s_f + dot(lin.xyz, d) * l;
    float lo = min(s_f, s_b);
    float hi = max(s_f, s_b);
    float best = 3.0e38;
    vec3 material = vec3(0.0);
    for (int k = 0; k < int(consts.counts.z); k++) {
        float v = consts.iso[k].x;
        if (v >= lo && v <= hi) {
            float t = s_b == s_f ? 0.0 : l * (v - s_f) / (s_b - s_f);
            if (t < best) {
                best = t;
                material = consts.iso[k].yzw;
            }
        }
    }
    if (best > 1.0e38) discard;
    // The hit's depth, in the projection of modern.vert: the depth test keeps
    // the nearest hit across tets.
    vec3 x = o + (t0 + best) * d;
    float dist = dot(pc.eye_near.xyz - x, pc.w_far.xyz);
    float near = pc.eye_near.w;
    float far = pc.w_far.w;
#if PERSPECTIVE
    gl_FragDepth = clamp((dist - near) * far / ((far - near) * dist), 0.0, 1.0);
#else
    gl_FragDepth = clamp((dist - near) / (far - near), 0.0, 1.0);
#endif
    color = vec4(material * shade_light(consts.lighting, lin.xyz, d), 1.0);
#if DEPTH_CUE
    color.rgb *= exp(-cue * (t0 + best));
#endif
#else
    // Eq. 1: s_b = s_f + (g . d) l, with s_f exact at the entry point.
    vec4 lin = linear[tet_id];
    float s_f = dot(lin.xyz, o + t0 * d) + lin.w;
    float s_b = s_f + dot(lin.xyz, d) * l;
#if INTEGRATION_ANALYTIC
    float k = pc.misc.y;
    float lo = min(s_f, s_b);
    float hi = max(s_f, s_b);
#if MODEL_EMISSION
    color = mean_emission(lo, hi) * (k * l * pc.misc.x);
#elif MODEL_ABSORPTION
    float T = exp(-k * l * mean_emission(lo, hi).a);
    color = vec4(T);
#else
    color = max_tf(lo, hi);
#endif
#else
    float uf = pc.coords.x * s_f + pc.coords.y;
    float ub = pc.coords.x * s_b + pc.coords.y;
#if MODEL_EMISSION
    color = texture(preintegration_table, vec2(uf, ub)) * (l * pc.misc.x);
#elif MODEL_ABSORPTION || MODEL_VOLUME
    color = texture(preintegration_table, vec3(uf, ub, pc.coords.z * l + pc.coords.w));
#else
    color = texture(preintegration_table, vec2(uf, ub));
#endif
#endif
#if DEPTH_CUE
    // Per segment: volume's table holds exp(−C·x) along the segment, so the
    // entry weight makes it exact; emission and absorption take the weight at
    // the segment's midpoint, MIP at its entry (docs/results.md measures them).
    // Alpha is not weighted.
#if MODEL_VOLUME
    color.rgb *= at_entry;
#elif MODEL_ABSORPTION
    color.rgb = pow(color.rgb, vec3(exp(-cue * (t0 + 0.5 * l))));
#elif MODEL_EMISSION
    color.rgb *= exp(-cue * (t0 + 0.5 * l));
#else
    color.rgb *= at_entry;
#endif
#endif
#endif
}
