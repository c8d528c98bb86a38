// The exact ray segment of a pixel through a tet (Eq. 3 against the tet's
// planes, the scene's clip planes), shared by the modern path's fragment stage
// and the compute path: the same pixel gets the same segment on both.
// Needs modern_common.glsl.

// Normalized device coordinates of framebuffer position `frag` (y down).
vec2 ndc_of(vec2 frag) {
    return vec2(2.0 * frag.x / pc.misc.z - 1.0, 1.0 - 2.0 * frag.y / pc.misc.w);
}

// The offset in the image plane of NDC position `ndc` (GUIDE.md §3): from the
// eye for orthographic views, at unit distance along the view for perspective.
vec3 across_of(vec2 ndc) {
    return ndc.x / pc.u_sx.w * pc.u_sx.xyz + ndc.y / pc.v_sy.w * pc.v_sy.xyz;
}

// The image's width plus height in world units at view depth `depth` (any
// depth for orthographic views). A ray within 10⁻⁶ of it of a face's plane
// counts as lying in the plane (cross_plane): far above the rounding of every
// way the terms are computed (gathered, interpolated, stepped), so the two
// cells sharing a face, on whichever path each is drawn, agree on such rays.
float image_extent(float depth) {
#if PERSPECTIVE
    float at = depth;
#else
    float at = 1.0;
#endif
    return at * pc.cue.z;
}

// The ray of GUIDE.md §3 through framebuffer position `frag` (a pixel centre,
// y down): origin o and unit direction d, relative to the layout origin.
void pixel_ray(vec2 frag, out vec3 o, out vec3 d) {
    vec3 across = across_of(ndc_of(frag));
#if PERSPECTIVE
    o = pc.eye_near.xyz;
    d = normalize(across - pc.w_far.xyz);
#else
    o = pc.eye_near.xyz + across;
    d = -pc.w_far.xyz;
#endif
}

#if CLIP
// §8 clip planes: keep A·x + D >= 0, clipping the segment [t0, t1] of the ray
// o + t·d exactly.
void clip_segment(vec3 o, vec3 d, inout float t0, inout float t1) {
    for (int k = 0; k < int(consts.counts.x); k++) {
        vec4 cp = consts.clip_planes[k];
        float e0 = dot(cp.xyz, o) + cp.w;
        float e1 = dot(cp.xyz, d);
        if (e1 > 0.0) t0 = max(t0, -e0 / e1);
        else if (e1 < 0.0) t1 = min(t1, -e0 / e1);
        else if (e0 < 0.0) t1 = -1.0;
    }
}
#endif

// Whether a ray lying in the plane of a face with normal n is left to the
// cell on the other side of the face (the reference's fixed symbolic
// perturbation of the ray: each such ray counts for one of the two cells).
bool in_plane_counts_elsewhere(vec3 n) {
    return dot(n, consts.tie_break.xyz) >= 0.0;
}

// One plane of Eq. 3 for a ray x(t) crossing it at t = num/nd (num: the
// plane's constant minus n·(ray origin − v0); nd = n·direction): an exit
// bounds [t0, t1] from above (nd > 0), an entry from below (nd < 0). A ray in
// the plane (|nd| <= nd_eps, |num| <= eps) is inside for one of the two cells
// sharing the face only; a ray parallel to it outside is outside.
void cross_plane(float nd, float num, float nd_eps, float eps, bool elsewhere, inout float t0, inout float t1) {
    if (abs(nd) <= nd_eps && abs(num) <= eps) {
        if (elsewhere) t1 = -3.0e38;
    } else if (nd > 0.0) {
        t1 = min(t1, num / nd);
    } else if (nd < 0.0) {
        t0 = max(t0, num / nd);
    } else if (num < 0.0) {
        t1 = -3.0e38;
    }
}

// Bit i set: face i of the tet with planes P0…P3 leaves a ray in its plane to
// the neighbour (in_plane_counts_elsewhere).
uint elsewhere_mask(vec4 P0, vec4 P1, vec4 P2, vec4 P3) {
    return (in_plane_counts_elsewhere(P0.xyz) ? 1u : 0u) | (in_plane_counts_elsewhere(P1.xyz) ? 2u : 0u)
        | (in_plane_counts_elsewhere(P2.xyz) ? 4u : 0u) | (in_plane_counts_elsewhere(P3.xyz) ? 8u : 0u);
}

// Eq. 3's terms of the tet's faces for the ray x = v0 + r + s·D (r relative
// to vertex 0): face i is crossed at s = num_i / den_i, num_i = a_i − n_i·r,
// den_i = n_i·D. Both are affine in r and D, so along the image they are
// affine in the pixel (the modern path's interpolated terms, the compute
// path's per-pixel steps: pass P0.w = 0 for the step of a constant term).
void face_terms(vec4 P0, vec4 P1, vec4 P2, vec4 P3, vec3 r, vec3 D, out vec4 num, out vec4 den) {
    num = vec4(P0.w - dot(P0.xyz, r), -dot(P1.xyz, r), -dot(P2.xyz, r), -dot(P3.xyz, r));
    den = vec4(dot(P0.xyz, D), dot(P1.xyz, D), dot(P2.xyz, D), dot(P3.xyz, D));
}

// Cyrus–Beck over Eq. 3's terms: the segment [s0, s1] in the ray's parameter
// s, starting no earlier than s_min (the ray origin); `elsewhere`: the faces'
// in-plane tie-breaks (elsewhere_mask), `nd_eps` and `eps` the tolerances of a
// ray in a face's plane on den and num.
bool segment_of_terms(vec4 num, vec4 den, float s_min, float nd_eps, float eps, uint elsewhere, out float s0, out float s1) {
    s0 = s_min;
    s1 = 3.0e38;
    for (int i = 0; i < 4; i++) {
        cross_plane(den[i], num[i], nd_eps, eps, ((elsewhere >> uint(i)) & 1u) != 0u, s0, s1);
    }
    return s1 > s0;
}

// Cyrus–Beck against the tet's four planes (Eq. 3): the entry is the largest
// entering t, the exit the smallest exiting t. Front faces (main pass) and back
// faces (cells cut by the near plane) alike; the segment starts no earlier than
// the ray origin. The planes are relative to the tet's vertex 0 (faces 1–3 pass
// through it), and t is measured from the ray's point nearest to that vertex,
// so nothing cancels for thin or distant cells. False when the segment is empty.
// `P0`…`P3`: the tet's four planes as stored (see `tet_segment`).
bool segment_of_planes(vec4 P0, vec4 P1, vec4 P2, vec4 P3, vec3 o, vec3 d, out float t0, out float t1) {
    vec3 v0 = vec3(P1.w, P2.w, P3.w);
    float tc = dot(v0 - o, d);
    vec3 ol = o + tc * d - v0;  // the local ray origin, relative to vertex 0
    t0 = -tc;                   // no earlier than the ray origin
    t1 = 3.0e38;
    float eps = 2.0e-6 * (abs(P0.w) + length(ol)) + 1.0e-6 * image_extent(dot(pc.eye_near.xyz - v0, pc.w_far.xyz));
    for (int i = 0; i < 4; i++) {
        vec3 n = i == 0 ? P0.xyz : (i == 1 ? P1.xyz : (i == 2 ? P2.xyz : P3.xyz));
        float a = i == 0 ? P0.w : 0.0;
        cross_plane(dot(n, d), a - dot(n, ol), 1.0e-5, eps, in_plane_counts_elsewhere(n), t0, t1);
    }
    // Back to the pixel ray's own parameter.
    t0 += tc;
    t1 += tc;
#if CLIP
    clip_segment(o, d, t0, t1);
#endif
    return t1 > t0;
}

#if !MODEL_THICKNESS
// Eq. 1 along the segment [t0, t0 + l] of ray o + t·d through tet `tet`: the
// scalar at its entry (exact) and at its exit, from the tet's linear field.
vec2 scalar_ends(uint tet, vec3 o, vec3 d, float t0, float l) {
    vec4 lin = linear_at(tet);
    float s_f = dot(lin.xyz, o + t0 * d) + lin.w;
    return vec2(s_f, s_f + dot(lin.xyz, d) * l);
}
#endif

// The segment through tet `tet_id`, its planes read from memory (plane_at:
// its chunk's binding, or its address).
bool tet_segment(uint tet_id, vec3 o, vec3 d, out float t0, out float t1) {
    return segment_of_planes(plane_at(tet_id, 0u), plane_at(tet_id, 1u), plane_at(tet_id, 2u), plane_at(tet_id, 3u), o, d, t0, t1);
}
