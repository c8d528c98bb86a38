#version 450
// The rasterization ceiling: a constant, additively blended, no texture fetch.
layout(location = 0) out vec4 color;
void main() {
    color = vec4(1.0 / 64.0);
}
