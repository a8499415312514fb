// Portable seeded random numbers for the synthetic rig: std::uniform_real_distribution differs
// between standard libraries, so facecap spells the conversion out and the same seed gives the
// same face, texture and rig everywhere.
#pragma once

#include <cstdint>
#include <random>

namespace facecap {

// Uniform double in [0, 1) with 53 random bits from two draws of a Mersenne twister.
inline double Uniform01(std::mt19937& random) {
  const uint64_t high = random() >> 5;                                  // 27 bits
  const uint64_t low = random() >> 6;                                   // 26 bits
  return static_cast<double>((high << 26) | low) / 9007199254740992.0;  // 2^53
}

}  // namespace facecap
