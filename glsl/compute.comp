#version 450
// The compute path: small tets rasterized in compute, past the fixed-function
// ceiling. One invocation per tet projects its 4 vertices, bounds the footprint
// (clipped to the image; row by row, the projected hull's span), and for every
// covered pixel centre computes the exact ray segment — the modern path's math
// (modern_segment.glsl: Eq. 3's face terms, evaluated once and stepped per
// pixel; clip planes, perspective, the camera inside) — and adds its contribution with
// atomics: sums for thickness, emission and optical depth, an atomic max for
// MIP, a 64-bit atomic min of (depth, tet) for isosurfaces. A tet whose
// footprint exceeds the limit is appended to a list the modern raster pass
// draws in the same frame (HYBRID), or that LARGE_TETS, a pass of a work group
// per listed tet, shares among its invocations. RESOLVE: the per-pixel pass
// after it, from the accumulated words to RGBA values.
//
// Variants (#define): MODEL_*, PERSPECTIVE, CLIP, DEPTH_CUE, INTEGRATION_ANALYTIC,
// FLOAT_ATOMICS (else fixed-point: deterministic), PACKED_ATOMICS (fixed-point
// words added in pairs by 64-bit atomics), HYBRID, LARGE_TETS (LARGE_GROUP
// invocations a group), RESOLVE, CLEAR; RASTER_RGBA32F / RASTER_RGBA16F /
// RASTER_RGBA8 (the raster part's texels, which the resolve adds in, scaled by
// RASTER_SCALE); binding numbers TABLE_BINDING, ACC_BINDING, ACCF_BINDING,
// ACCP_BINDING, LIST_BINDING, OUT_BINDING, RASTER_BINDING.

#if FLOAT_ATOMICS && !RESOLVE && !CLEAR
#extension GL_EXT_shader_atomic_float : require
#endif
#if MODEL_ISO || (PACKED_ATOMICS && !RESOLVE && !CLEAR)
#extension GL_EXT_shader_explicit_arithmetic_types_int64 : require
#extension GL_EXT_shader_atomic_int64 : require
#endif

#include "modern_common.glsl"
#include "modern_segment.glsl"

#if LARGE_TETS
// A work group per large tet, a subgroup wide (the device's, queried once): its
// invocations share the tet's pixels instead of one looping over them all.
layout(local_size_x = LARGE_GROUP) in;
#else
layout(local_size_x = 64) in;
#endif

#if !MODEL_THICKNESS && !MODEL_ISO && !INTEGRATION_ANALYTIC
layout(set = 0, binding = TABLE_BINDING) uniform sampler2D preintegration_table;  // emission's (absorption: its alpha)
#endif
// The accumulation words: 4 per pixel (an iso pixel uses the first two as one 64-bit word).
#if MODEL_ISO
layout(std430, set = 0, binding = ACC_BINDING) buffer Acc { uint64_t acc64[]; };
#else
layout(std430, set = 0, binding = ACC_BINDING) buffer Acc { uint acc[]; };
#endif
#if FLOAT_ATOMICS
layout(std430, set = 0, binding = ACCF_BINDING) buffer AccF { float accf[]; };  // the same words
#endif
#if PACKED_ATOMICS && !RESOLVE && !CLEAR
layout(std430, set = 0, binding = ACCP_BINDING) buffer AccP { uint64_t accp[]; };  // the same words, in pairs
#endif
// The cells left to the raster pass and its indirect draw.
layout(std430, set = 0, binding = LIST_BINDING) buffer List {
    uint raster_cells;
    uint pixels;       // footprint pixels visited in compute (the pass's work)
    uint large_pixels; // footprint pixels the large-tet pass visited (LARGE_TETS)
    uint wrapped;      // fixed-point additions that overflowed their 32-bit word this frame
    uvec4 draw_args;   // VkDrawIndirectCommand: vertexCount, instanceCount, firstVertex, firstInstance
    uvec4 group_args;  // VkDispatchIndirectCommand (x, y, z) of the large-tet pass: a work group per listed tet, at most 65535
    uint ids[];
};
layout(std430, set = 0, binding = OUT_BINDING) buffer Out { vec4 out_px[]; };
#if RASTER_BINDING_ON
// The raster pass's image of the listed tets, copied in before the resolve.
layout(std430, set = 0, binding = RASTER_BINDING) readonly buffer Raster { uint raster_words[]; };

// Pixel p of the raster part, in the model's values (the framebuffer's
// storage scale undone, as the modern path's read-back does).
vec4 raster_px(uint p) {
#if RASTER_RGBA32F
    vec4 t = uintBitsToFloat(uvec4(raster_words[4u * p], raster_words[4u * p + 1u],
                                   raster_words[4u * p + 2u], raster_words[4u * p + 3u]));
#elif RASTER_RGBA16F
    vec4 t = vec4(unpackHalf2x16(raster_words[2u * p]), unpackHalf2x16(raster_words[2u * p + 1u]));
#else
    vec4 t = unpackUnorm4x8(raster_words[p]);
#endif
    return t * RASTER_SCALE;
}
#endif

uint cells() { return floatBitsToUint(pc.compute.x); }
uint max_px() { return floatBitsToUint(pc.compute.y); }
// The frame's geometry alone (bench --breakdown): every tet projected, split and set
// up as in a whole frame, its pixels clipped to the corner one, as the raster
// passes' one-pixel scissor clips theirs.
bool geometry_only() { return pc.compute.w > 0.5; }
uint width() { return uint(pc.misc.z); }
uint height() { return uint(pc.misc.w); }

#include "modern_tf.glsl"

#if !RESOLVE && !CLEAR
#if !MODEL_ISO
void add(uint i, float v) {
#if FLOAT_ATOMICS
    atomicAdd(accf[i], v);
#else
    // The scale keeps a valid mesh's sums below 2³¹ (render/compute.rs: the rays
    // through disjoint cells are no longer than the mesh's bounding sphere); an
    // addition past 2³² — overlapping cells, say — is counted, never silent.
    uint u = uint(max(v, 0.0) * pc.compute.z + 0.5);
    if (atomicAdd(acc[i], u) > ~u) atomicAdd(wrapped, 1u);
#endif
}

// Words i and i + 1 (i even) add a and b: one 64-bit atomic where the device
// has them (PACKED_ATOMICS, fixed point), else two.
void add_pair(uint i, float a, float b) {
#if PACKED_ATOMICS
    uvec2 w = uvec2(max(vec2(a, b), 0.0) * pc.compute.z + 0.5);
    uint64_t old = atomicAdd(accp[i >> 1], uint64_t(w.x) | (uint64_t(w.y) << 32));
    // A low word past 2³² would carry into the high one: counted, as in add().
    if (uint(old) > ~w.x || uint(old >> 32) > ~w.y) atomicAdd(wrapped, 1u);
#else
    add(i, a);
    add(i + 1u, b);
#endif
}

// Non-negative floats order as their bits: an atomic max on the words.
void max_bits(uint i, float v) { atomicMax(acc[i], floatBitsToUint(max(v, 0.0))); }
#endif

// The segment [t0, t0 + l] of pixel p's ray through the tet, the scalar
// running from s_f to s_b along it, accumulated.
void accumulate(uint p, uint tet, float t0, float l, float s_f, float s_b) {
    uint i = 4u * p;
#if DEPTH_CUE
    float cue = pc.cue.x;
    float at_entry = exp(-cue * t0);
    float at_mid = exp(-cue * (t0 + 0.5 * l));
#else
    float at_entry = 1.0;
    float at_mid = 1.0;
#endif
#if MODEL_THICKNESS
#if DEPTH_CUE
    float lc = cue * l > 1e-4 ? at_entry * (1.0 - exp(-cue * l)) / cue : at_entry * l * (1.0 - 0.5 * cue * l);
#else
    float lc = l;
#endif
    // One sum (the resolve copies it to g and b) and the coverage.
    add(i, lc);
    max_bits(i + 3u, 1.0);
#elif MODEL_ISO
    vec3 material;
    float best = first_crossing_of(s_f, s_b, l, material);
    if (best > 1.0e38) return;
    float t_hit = max(hit_key(t0, best), 0.0);
    atomicMin(acc64[2u * p], (uint64_t(floatBitsToUint(t_hit)) << 32) | uint64_t(tet));
#else
#if INTEGRATION_ANALYTIC
    float lo = min(s_f, s_b);
    float hi = max(s_f, s_b);
#if MODEL_MIP
    vec4 seg = max_tf(lo, hi);
#else
    vec4 seg = mean_emission(lo, hi) * pc.misc.y;  // × k: the table's texels hold k·mean
#endif
#elif PROBE_COMPUTE_NO_TABLE
    // Bound probe: the per-pixel work without the table fetch.
    vec4 seg = vec4(s_f, s_b, l, 1.0) * (1.0 / 64.0);
#else
    vec4 seg = texture(preintegration_table, vec2(pc.coords.x * s_f + pc.coords.y, pc.coords.x * s_b + pc.coords.y));
    seg *= pc.misc.x;  // undo the table's storage scale
#endif
#if MODEL_EMISSION
    add_pair(i, seg.r * l * at_mid, seg.g * l * at_mid);
    add_pair(i + 2u, seg.b * l * at_mid, seg.a * l);
#elif MODEL_ABSORPTION
    // Optical depth: cued in RGB (as the modern path's midpoint weight), plain in alpha.
    float tau = seg.a * l;
    add_pair(i, tau * at_mid, tau * at_mid);
    add_pair(i + 2u, tau * at_mid, tau);
#else
    max_bits(i, seg.r * at_entry);
    max_bits(i + 1u, seg.g * at_entry);
    max_bits(i + 2u, seg.b * at_entry);
    max_bits(i + 3u, seg.a);
#endif
#endif
}

// A vertex in clip space, as modern.vert projects it.
vec4 project(vec3 world) {
    vec3 p = world - pc.eye_near.xyz;
    float x = dot(p, pc.u_sx.xyz) * pc.u_sx.w;
    float y = -dot(p, pc.v_sy.xyz) * pc.v_sy.w;
    float dist = -dot(p, pc.w_far.xyz);
#if PERSPECTIVE
    return vec4(x, y, dist, dist);
#else
    return vec4(x, y, dist, 1.0);
#endif
}
#endif

#if !RESOLVE && !CLEAR
// The footprint of tet `tet` in the image: its projected vertices (pixels), their
// bounds, and the box of pixel centres inside them, clipped to the image.
struct Footprint {
    vec2 corner[4];
    vec2 lo;
    vec2 hi;
    ivec2 i0;
    ivec2 i1;
    bool whole;    // a vertex at or before the near plane: the whole image (clipped, never more)
    bool far_out;  // beyond the raster pass's interpolation guard
};

// False when no pixel centre lies in the box.
bool footprint_of(uint tet, out Footprint fp) {
    uvec4 idx = indices_at(tet);
    vec2 size = pc.misc.zw;
    fp.lo = vec2(3.0e38);
    fp.hi = vec2(-3.0e38);
    fp.whole = false;
    fp.far_out = false;
    for (int k = 0; k < 4; k++) {
        vec4 c = project(point_at(idx[k]).xyz);
#if PERSPECTIVE
        if (c.z <= pc.eye_near.w) fp.whole = true;
#endif
#if HYBRID
        if (any(greaterThan(abs(c.xy / c.w), vec2(INTERPOLATION_GUARD_NDC)))) fp.far_out = true;
#endif
        vec2 px = (c.xy / c.w * 0.5 + 0.5) * size;
        fp.corner[k] = px;
        fp.lo = min(fp.lo, px);
        fp.hi = max(fp.hi, px);
    }
    // Pixel centres (i + 0.5) inside the bounds, with a margin for rounding.
    fp.i0 = fp.whole ? ivec2(0) : ivec2(ceil(fp.lo - 0.5 - 1e-3));
    fp.i1 = fp.whole ? ivec2(size) - 1 : ivec2(floor(fp.hi - 0.5 + 1e-3));
    fp.i0 = max(fp.i0, ivec2(0));
    fp.i1 = min(fp.i1, ivec2(size) - 1);
    return fp.i1.x >= fp.i0.x && fp.i1.y >= fp.i0.y;
}

// Row y's pixel centres inside the footprint, [x0, x1]: the projected tet is
// the convex hull of its projected vertices, and the hull meets the row's
// centre line between the crossings of the six edges (with the box's margin
// for rounding; the exact segment still decides). False when none.
bool row_span(Footprint fp, int y, out int x0, out int x1) {
    x0 = fp.i0.x;
    x1 = fp.i1.x;
    if (fp.whole) return true;
    // A centre line within the margin beyond the hull is taken at its extreme vertex.
    float yc = clamp(float(y) + 0.5, fp.lo.y, fp.hi.y);
    float xa = 3.0e38;
    float xb = -3.0e38;
    for (int e = 0; e < 6; e++) {
        vec2 a = fp.corner[e < 3 ? 0 : (e < 5 ? 1 : 2)];
        vec2 b = fp.corner[e < 3 ? e + 1 : (e < 5 ? e - 1 : 3)];
        if ((a.y - yc) * (b.y - yc) > 0.0) continue;  // the edge misses the line
        float u = a.y == b.y ? 0.0 : clamp((yc - a.y) / (b.y - a.y), 0.0, 1.0);
        float x = a.x + u * (b.x - a.x);
        xa = min(xa, a.y == b.y ? min(a.x, b.x) : x);
        xb = max(xb, a.y == b.y ? max(a.x, b.x) : x);
    }
    if (xa > xb) return false;  // unreachable: some vertex lies on the clamped line
    x0 = max(x0, int(ceil(xa - 0.5 - 1e-3)));
    x1 = min(x1, int(floor(xb - 0.5 + 1e-3)));
    return x1 >= x0;
}

// Eq. 3's terms over a footprint (modern_segment.glsl: face_terms), affine in
// the pixel: evaluated at the box's first pixel centre and stepped per pixel,
// for rays x = v0 + r + s·D — the modern path's interpolated terms, here exact
// at every pixel (no rasterizer, no clipping) — and the scalar along the ray.
struct Terms {
    vec4 num0, den0, numx, denx, numy, deny;
    vec3 D0, ax, ay;
    float t_at_r;
    float eps;
    uint elsewhere;
    float S0;   // s(v0 + r) at the box's first centre
    vec2 Sxy;   // its steps
    float G0;   // g·D
    vec2 Gxy;   // its steps
};

Terms terms_of(uint tet, ivec2 i0, ivec2 i1) {
    Terms T;
    vec2 size = pc.misc.zw;
    // The tet's planes and field, read once for all its pixels.
    vec4 P0 = plane_at(tet, 0u);
    vec4 P1 = plane_at(tet, 1u);
    vec4 P2 = plane_at(tet, 2u);
    vec4 P3 = plane_at(tet, 3u);
#if MODEL_THICKNESS
    vec4 lin = vec4(0.0);
#else
    vec4 lin = linear_at(tet);
#endif
    vec3 v0 = vec3(P1.w, P2.w, P3.w);
    vec3 A0 = across_of(ndc_of(vec2(i0) + 0.5));
    T.ax = across_of(vec2(2.0 / size.x, 0.0));   // one pixel right
    T.ay = across_of(vec2(0.0, -2.0 / size.y));  // one pixel down
#if PERSPECTIVE
    // D at unit view depth, so s is the view depth; r at v0's depth.
    T.t_at_r = dot(pc.eye_near.xyz - v0, pc.w_far.xyz);
    T.D0 = A0 - pc.w_far.xyz;
    vec3 r0 = (pc.eye_near.xyz - v0) + T.t_at_r * T.D0;
    vec3 rx = T.t_at_r * T.ax;
    vec3 ry = T.t_at_r * T.ay;
#else
    // r the ray's point nearest v0.
    T.D0 = -pc.w_far.xyz;
    vec3 ev = pc.eye_near.xyz - v0;
    vec3 r0 = ev - dot(ev, T.D0) * T.D0 + A0;
    vec3 rx = T.ax;
    vec3 ry = T.ay;
    T.t_at_r = dot(v0 - pc.eye_near.xyz, T.D0);
#endif
    face_terms(P0, P1, P2, P3, r0, T.D0, T.num0, T.den0);
    face_terms(vec4(P0.xyz, 0.0), P1, P2, P3, rx, T.ax, T.numx, T.denx);
    face_terms(vec4(P0.xyz, 0.0), P1, P2, P3, ry, T.ay, T.numy, T.deny);
    T.elsewhere = elsewhere_mask(P0, P1, P2, P3);
    vec2 extent = vec2(i1 - i0);
    T.eps = 2.0e-6 * (abs(P0.w) + length(r0) + extent.x * length(rx) + extent.y * length(ry))
        + 1.0e-6 * image_extent(T.t_at_r);
    // The scalar along the ray: s(v0 + r + s·D) = lin·(v0 + r) + lin.w + s·(lin·D).
    T.S0 = dot(lin.xyz, v0 + r0) + lin.w;
    T.Sxy = vec2(dot(lin.xyz, rx), dot(lin.xyz, ry));
    T.G0 = dot(lin.xyz, T.D0);
    T.Gxy = vec2(dot(lin.xyz, T.ax), dot(lin.xyz, T.ay));
    return T;
}

// Pixel (x, y) of the footprint whose box starts at i0: its exact segment
// through the tet, accumulated.
void shade_pixel(Terms T, uint tet, ivec2 i0, int x, int y) {
    vec2 f = vec2(x - i0.x, y - i0.y);
    vec4 num = T.num0 + f.x * T.numx + f.y * T.numy;
#if PERSPECTIVE
    vec4 den = T.den0 + f.x * T.denx + f.y * T.deny;
    float dlen = length(T.D0 + f.x * T.ax + f.y * T.ay);  // |D|: t = s·|D|
    float G = T.G0 + dot(f, T.Gxy);
#else
    vec4 den = T.den0;
    float dlen = 1.0;
    float G = T.G0;
#endif
    float s0, s1;
    if (!segment_of_terms(num, den, -T.t_at_r, 1.0e-5 * dlen, T.eps, T.elsewhere, s0, s1)) return;
    float t0 = (s0 + T.t_at_r) * dlen;
    float t1 = (s1 + T.t_at_r) * dlen;
#if CLIP
    vec3 o, d;
    pixel_ray(vec2(float(x) + 0.5, float(y) + 0.5), o, d);
    clip_segment(o, d, t0, t1);
    if (!(t1 > t0)) return;
    s0 = t0 / dlen - T.t_at_r;
#endif
    float l = t1 - t0;
    float s_f = T.S0 + dot(f, T.Sxy) + G * s0;
    accumulate(uint(y) * width() + uint(x), tet, t0, l, s_f, s_f + G * (l / dlen));
}
#endif

void main() {
#if CLEAR
    // Before a frame: the accumulation words (iso: +∞ depth), the list empty.
    uint i = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * 64u;
    if (i == 0u) {
        raster_cells = 0u;
        pixels = 0u;
        large_pixels = 0u;
        wrapped = 0u;
        draw_args = uvec4(0u, 1u, 0u, 0u);
        group_args = uvec4(0u, 1u, 1u, 0u);
    }
    if (i < width() * height()) {
#if MODEL_ISO
        acc64[2u * i] = ~uint64_t(0);
        acc64[2u * i + 1u] = ~uint64_t(0);
#else
        acc[4u * i] = 0u;
        acc[4u * i + 1u] = 0u;
        acc[4u * i + 2u] = 0u;
        acc[4u * i + 3u] = 0u;
#endif
    }
#elif RESOLVE
    // After it: the words to RGBA values.
    uint p = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * 64u;
    if (p >= width() * height()) return;
#if MODEL_ISO
    uint64_t h = acc64[2u * p];
    if (h == ~uint64_t(0)) {
        out_px[p] = vec4(0.0);
        return;
    }
    uint tet = uint(h & 0xFFFFFFFFul);
    vec3 o, d;
    pixel_ray(vec2(float(p % width()) + 0.5, float(p / width()) + 0.5), o, d);
    float t0, t1;
    tet_segment(tet, o, d, t0, t1);
    vec3 material;
    float best = first_crossing(tet, o, d, t0, t1 - t0, material);
    vec3 c = material * shade_light(consts.lighting, linear_at(tet).xyz, d);
#if DEPTH_CUE
    c *= exp(-pc.cue.x * (t0 + best));
#endif
    out_px[p] = vec4(c, 1.0);
#else
    uint i = 4u * p;
#if MODEL_MIP
    vec4 m = uintBitsToFloat(uvec4(acc[i], acc[i + 1u], acc[i + 2u], acc[i + 3u]));
#if RASTER_BINDING_ON
    m = max(m, raster_px(p));
#endif
    out_px[p] = m;
#else
#if FLOAT_ATOMICS
    vec4 v = vec4(accf[i], accf[i + 1u], accf[i + 2u], accf[i + 3u]);
#else
    vec4 v = vec4(acc[i], acc[i + 1u], acc[i + 2u], acc[i + 3u]) / pc.compute.z;
#endif
#if MODEL_THICKNESS
    v = vec4(v.r, v.r, v.r, uintBitsToFloat(acc[i + 3u]));
#endif
#if RASTER_BINDING_ON
    // The raster part: sums add, coverage and maxima take the larger;
    // absorption's raster part is emission-like, its alpha the optical depth.
    vec4 r = raster_px(p);
#if MODEL_THICKNESS
    v = vec4(v.rgb + r.rgb, max(v.a, r.a));
#elif MODEL_ABSORPTION
    v += vec4(r.a);
#else
    v += r;
#endif
#endif
#if MODEL_ABSORPTION
    // Transmittance exp(−τ) of the whole optical depth (cued τ in RGB), alpha 1 − T:
    // exact, unlike multiplicative blending.
    // 1 − e^{−τ} by its series where τ is small: 1 − exp(−τ) in f32 loses it
    // below the ulp of 1 (6e-8; a mesh a micrometre across at density 1).
    float alpha = v.a < 1e-3 ? v.a * (1.0 - v.a * (0.5 - v.a / 6.0)) : 1.0 - exp(-v.a);
    v = vec4(exp(-v.rgb), alpha);
#endif
    out_px[p] = v;
#endif
#endif
#elif LARGE_TETS
    // The tets the per-tet pass listed (footprints over the limit): a work
    // group each, row by row, its invocations taking the row's pixels inside
    // the hull in turn. Groups beyond 65535 take every 65535th tet.
    int lane = int(gl_LocalInvocationID.x);
    int lanes = int(gl_WorkGroupSize.x);
    for (uint k = gl_WorkGroupID.x; k < raster_cells; k += gl_NumWorkGroups.x) {
        uint tet = ids[k];
        Footprint fp;
        if (!footprint_of(tet, fp)) continue;
        Terms T = terms_of(tet, fp.i0, fp.i1);
        if (geometry_only()) fp.i1 = min(fp.i1, ivec2(0));
        uint visited = 0u;
        for (int y = fp.i0.y; y <= fp.i1.y; y++) {
            int x0, x1;
            if (!row_span(fp, y, x0, x1)) continue;
            visited += uint(x1 - x0 + 1);
            for (int x = x0 + lane; x <= x1; x += lanes) shade_pixel(T, tet, fp.i0, x, y);
        }
        if (lane == 0) atomicAdd(large_pixels, visited);
    }
#else
    // The dispatch covers one chunk of cells (their planes in the binding), from
    // the first one named in pc.cue.y.
    uint local = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * 64u;
    if (local >= cells()) return;
    uint tet = local + floatBitsToUint(pc.cue.y);
    Footprint fp;
    if (!footprint_of(tet, fp)) return;
    ivec2 i0 = fp.i0;
    ivec2 i1 = fp.i1;
    uint area = uint(i1.x - i0.x + 1) * uint(i1.y - i0.y + 1);
#if HYBRID
    if (!fp.whole && !fp.far_out && area > max_px()) {
        uint slot = atomicAdd(raster_cells, 1u);
        ids[slot] = tet;
        atomicAdd(draw_args.x, uint(LISTED_VERTICES));
        atomicMax(group_args.x, min(slot + 1u, 65535u));
        return;
    }
#endif
    Terms T = terms_of(tet, i0, i1);
    if (geometry_only()) i1 = min(i1, ivec2(0));
    uint visited = 0u;
    for (int y = i0.y; y <= i1.y; y++) {
        int x0, x1;
        if (!row_span(fp, y, x0, x1)) continue;
        visited += uint(max(x1 - x0 + 1, 0));
        for (int x = x0; x <= x1; x++) shade_pixel(T, tet, i0, x, y);
    }
    atomicAdd(pixels, visited);
#endif
}
