// Portable seeded random numbers (the synthetic rig, the evaluations' noise):
// std::uniform_real_distribution differs between standard libraries, so facecap spells the
// conversion out and the same seed gives the same face, texture, rig and noise everywhere.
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

// SplitMix64's finaliser: a well-mixed 64-bit hash of `x` (counter-based seeds and noise).
inline uint64_t SplitMix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

}  // namespace facecap
