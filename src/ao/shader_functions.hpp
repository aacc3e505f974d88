// HLSL's and GLSL's scalar intrinsics as the screen-space AO shaders rely on them, for their
// float32 reproductions: a NaN saturates to 0, min and max return the operand that is not a NaN
// (as std::fmin and std::fmax do), lerp is a + t (b - a).
#pragma once

#include <cmath>

namespace dsr::shader {

inline float saturate(float x) { return x > 0.0f ? (x < 1.0f ? x : 1.0f) : 0.0f; }
inline float clamp(float x, float lo, float hi) { return std::fmin(std::fmax(x, lo), hi); }
inline float lerp(float a, float b, float t) { return a + t * (b - a); }
inline float frac(float x) { return x - std::floor(x); }
inline float sign(float x) { return float((x > 0.0f) - (x < 0.0f)); }

} // namespace dsr::shader
