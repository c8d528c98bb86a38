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

// The cell, where the fragment stage reads it (NEEDS_TET_ID: modern_common.glsl).
#if NEEDS_TET_ID
layout(location = 0) flat in uint tet_id;
#endif
#if SEGMENT_INTERPOLATED
// Eq. 3's terms for this pixel's ray, interpolated (modern.vert): x = v0 + r + s·D.
layout(location = 1) noperspective in vec4 plane_num;
#if HULL
layout(location = 2) flat in vec4 plane_den;
#else
layout(location = 2) noperspective in vec4 plane_den;
#endif
layout(location = 3) flat in vec2 ray_frame;  // x: s0 with t = (s + s0)·|D| (the ray origin at s = −s0); y: the in-plane tolerance on num
#if !MODEL_THICKNESS
layout(location = 4) noperspective in vec2 ray_scalar;  // s(v0 + r), g·D
#endif
layout(location = 5) flat in uint plane_elsewhere;

#endif

#if !MODEL_THICKNESS && !MODEL_ISO && !INTEGRATION_ANALYTIC
// The table follows the arrays bound before it (TetData::table_binding: 5 with
// the linear fields' array, 4 with cell records, which hold the field).
#ifndef TABLE_BINDING
#define TABLE_BINDING 5
#endif
#if MODEL_ABSORPTION || MODEL_VOLUME
layout(set = 0, binding = TABLE_BINDING) uniform sampler3D preintegration_table;
#else
layout(set = 0, binding = TABLE_BINDING) uniform sampler2D preintegration_table;
#endif
#endif

layout(location = 0) out vec4 color;

#include "modern_tf.glsl"

#if PROBE_HULL_CONSTANT || PROBE_HULL_TABLE
// The probes read every interpolant (a multiply-add each), so that the rasterizer
// interpolates what the path's own shader reads, and nothing is left unconsumed.
vec4 interpolants() {
    vec4 v = vec4(0.0);
#if NEEDS_TET_ID
    v.x += float(tet_id);
#endif
#if SEGMENT_INTERPOLATED
    v += plane_num + plane_den + vec4(ray_frame, 0.0, float(plane_elsewhere));
#if !MODEL_THICKNESS
    v.zw += ray_scalar;
#endif
#endif
    return v * 1.0e-30;
}
#endif

void main() {
#if PROBE_HULL_CONSTANT
    // Bound probe: the hull's geometry and rasterization with a constant fragment.
    color = vec4(1.0 / 64.0) + interpolants();
    return;
#elif PROBE_HULL_TABLE
    {
        // Bound probe: the table fetch alone, s_f and s_b from the interpolated
        // scalar terms (Eq. 1 at s = 0 and 1), no segment.
        float uf = pc.coords.x * ray_scalar.x + pc.coords.y;
        float ub = pc.coords.x * (ray_scalar.x + ray_scalar.y) + pc.coords.y;
#if MODEL_ABSORPTION || MODEL_VOLUME
        color = texture(preintegration_table, vec3(uf, ub, pc.coords.w));
#else
        color = texture(preintegration_table, vec2(uf, ub)) * pc.misc.x;
#endif
        color += interpolants();
        return;
    }
#endif
    // The segment [t0, t1] along the pixel's own unit ray (GUIDE.md §3), from
    // its centre: it does not depend on where the rasterizer snapped the vertices.
    float t0, t1;
#if SEGMENT_INTERPOLATED
#if PERSPECTIVE
    float dlen = length(across_of(ndc_of(gl_FragCoord.xy)) - pc.w_far.xyz);  // |D|
#else
    float dlen = 1.0;
#endif
    float s0, s1;
    if (!segment_of_terms(plane_num, plane_den, -ray_frame.x, 1.0e-5 * dlen, ray_frame.y, plane_elsewhere, s0, s1)) discard;
    t0 = (s0 + ray_frame.x) * dlen;
    t1 = (s1 + ray_frame.x) * dlen;
#if CLIP || MODEL_ISO
    vec3 o, d;
    pixel_ray(gl_FragCoord.xy, o, d);
#endif
#if CLIP
    clip_segment(o, d, t0, t1);
    if (!(t1 > t0)) discard;
    s0 = t0 / dlen - ray_frame.x;
#endif
    float l = t1 - t0;
#if !MODEL_THICKNESS
    // Eq. 1 along the ray: s_f at the entry, s_b = s_f + (g·d) l.
    float s_f = ray_scalar.x + ray_scalar.y * s0;
    float s_b = s_f + ray_scalar.y * (l / dlen);
#endif
#else
    vec3 o, d;
    pixel_ray(gl_FragCoord.xy, o, d);
    if (!tet_segment(tet_id, o, d, t0, t1)) discard;
    float l = t1 - t0;
#if !MODEL_THICKNESS
    vec2 ends = scalar_ends(tet_id, o, d, t0, l);
    float s_f = ends.x;
    float s_b = ends.y;
#endif
#endif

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
    vec3 material;
    float best = first_crossing_of(s_f, s_b, l, material);
    if (best > 1.0e38) discard;
    // The hit's depth, in the projection of modern.vert: the depth test keeps
    // the nearest hit across tets.
    vec3 x = o + hit_key(t0, best) * d;
    float dist = dot(pc.eye_near.xyz - x, pc.w_far.xyz);
    float near = pc.eye_near.w;
    float far = pc.w_far.w;
#if PERSPECTIVE
    gl_FragDepth = clamp((dist - near) * far / ((far - near) * dist), 0.0, 1.0);
#else
    gl_FragDepth = clamp((dist - near) / (far - near), 0.0, 1.0);
#endif
    color = vec4(material * shade_light(consts.lighting, linear_at(tet_id).xyz, d), 1.0);
#if DEPTH_CUE
    color.rgb *= exp(-cue * (t0 + best));
#endif
#else
#if INTEGRATION_ANALYTIC
    float k = pc.misc.y;
    float lo = min(s_f, s_b);
    float hi = max(s_f, s_b);
#if MODEL_EMISSION
    color = mean_emission(lo, hi) * (k * l * pc.misc.x);
#elif MODEL_ABSORPTION
    float T = exp(-k * l * mean_emission(lo, hi).a);
    color = vec4(T);
#elif MODEL_VOLUME
    // Front to back from s_f, the depth cue inside the segment (as the table's).
#if DEPTH_CUE
    color = volume_segment(s_f, s_b, l, k, cue);
#else
    color = volume_segment(s_f, s_b, l, k, 0.0);
#endif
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
