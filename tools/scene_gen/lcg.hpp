// The pseudo-random sequence dsr's tests and benchmarks draw lights and geometry from.
#pragma once

#include <cstdint>

namespace dsr::gen {

// Numerical Recipes' 32-bit linear congruential generator (Press et al., 2007, §7.1: a = 1664525,
// c = 1013904223, modulo 2^32): specified bit for bit, so a seed gives the same scene everywhere.
struct Lcg {
  uint32_t state;
  uint32_t next() { return state = state * 1664525u + 1013904223u; }
  // Uniform in [0, 1) in steps of 2^-24 (the top 24 bits): exact in float.
  float uniform() { return float(next() >> 8) / float(1 << 24); }
};

} // namespace dsr::gen
