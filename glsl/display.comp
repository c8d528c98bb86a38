#version 450
// The viewer's display conversion, on the device (what Image::display_rgb does
// on the host for `render --out`): a frame's values, in the texels of its
// framebuffer (or the compute path's resolved f32 values), to the window's
// 8-bit pixels. Two passes over the image: MAX_PASS finds the largest finite
// positive RGB value (the models displayed scaled to their maximum), the
// other writes each pixel, v·scale clamped to [0, 1], ·255, + 0.5, truncated —
// the host's arithmetic, operation for operation (precise: no fused
// multiply-add), so that the window shows the bytes `render` writes.

layout(local_size_x = 64) in;

layout(push_constant) uniform Push {
    vec4 mul;      // xyz: the framebuffer value's multiplier to the model's value
    uvec4 size;    // x, y: the image; z, w: the window
    uvec4 mode;    // x: texel format (0 rgba32f, 1 rgba16f, 2 rgba8); y: scaled to the maximum; z: BGRA
} pc;

layout(std430, set = 0, binding = 0) readonly buffer Texels { uint texels[]; };
layout(std430, set = 0, binding = 1) buffer Maximum { uint maximum; };
layout(std430, set = 0, binding = 2) writeonly buffer Pixels { uint pixels[]; };

// The framebuffer's RGB at pixel i, as the host decodes it (TexelFormat::decode).
vec3 texel(uint i) {
    if (pc.mode.x == 0u) {
        return vec3(uintBitsToFloat(texels[4u * i]), uintBitsToFloat(texels[4u * i + 1u]),
                    uintBitsToFloat(texels[4u * i + 2u]));
    }
    if (pc.mode.x == 1u) {
        vec2 rg = unpackHalf2x16(texels[2u * i]);
        vec2 ba = unpackHalf2x16(texels[2u * i + 1u]);
        return vec3(rg, ba.x);
    }
    uint w = texels[i];
    return vec3(float(w & 0xFFu) / 255.0, float((w >> 8) & 0xFFu) / 255.0,
                float((w >> 16) & 0xFFu) / 255.0);
}

// The model's value: the framebuffer's times its multiplier.
vec3 value(uint i) {
    precise vec3 v = texel(i) * pc.mul.xyz;
    return v;
}

bool counts(float v) {
    return v > 0.0 && !isinf(v) && !isnan(v);
}

uint byte_of(float v, float scale) {
    precise float s = v * scale;
    if (isnan(s)) return 0u;  // as Rust's `as u8` makes of NaN
    precise float b = clamp(s, 0.0, 1.0) * 255.0;
    precise float r = b + 0.5;
    return uint(r);
}

void main() {
    uint i = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * 64u;
    uint iw = pc.size.x, ih = pc.size.y, ww = pc.size.z, wh = pc.size.w;
#if MAX_PASS
    if (i >= iw * ih) return;
    vec3 v = value(i);
    // Positive floats order as their bits do.
    for (int c = 0; c < 3; c++) {
        if (counts(v[c])) atomicMax(maximum, floatBitsToUint(v[c]));
    }
#else
    if (i >= ww * wh) return;
    uint x = i % ww, y = i / ww;
    uvec3 rgb = uvec3(0u);
    if (x < iw && y < ih) {
        float scale = 1.0;
        if (pc.mode.y != 0u && maximum != 0u) {
            precise float one_over = 1.0 / uintBitsToFloat(maximum);
            scale = one_over;
        }
        vec3 v = value(y * iw + x);
        rgb = uvec3(byte_of(v.r, scale), byte_of(v.g, scale), byte_of(v.b, scale));
    }
    if (pc.mode.z != 0u) rgb = rgb.bgr;
    pixels[i] = rgb.r | (rgb.g << 8) | (rgb.b << 16) | (255u << 24);
#endif
}
