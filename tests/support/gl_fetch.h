// A fragment shader that writes texel (x, y) of level u_level of u_tex to pixel (x, y): the GL
// tests read texture storage back through it (texelFetch; an sRGB target re-encodes).
#pragma once

namespace triage::test {

inline constexpr const char* kFetchFs = R"(#version 300 es
precision highp float;
uniform highp sampler2D u_tex;
uniform int u_level;
out vec4 o;
void main() { o = texelFetch(u_tex, ivec2(gl_FragCoord.xy), u_level); }
)";

}  // namespace triage::test
