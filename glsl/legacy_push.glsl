// Push constants of the legacy path (128 bytes, the Vulkan minimum; 144 with
// depth cueing, whose fog constants follow).
layout(push_constant) uniform Push {
    mat4 clip_from_world;  // world (relative to the layout origin) -> clip
    vec4 view_dir_big;     // xyz: unit ray direction d; w: the large value B (units of q)
    vec4 coords;           // scalar -> table coordinate (a, b); length -> table coordinate (a, b)
    vec4 decode;           // i16 records: q_max, g_max, s_min, s_range
    vec4 misc;             // x: output scale; y, z: minimum-texture texel-centre map (N-1)/N, 0.5/N
#if DEPTH_CUE
    vec4 fog;              // x: depth cue C; y: z0, the eye depth of the layout origin (z = x·d + z0)
#endif
} pc;
