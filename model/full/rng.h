// Counter-based random numbers for the Monte Carlo paint model: every path owns a generator seeded by a
// hash of (run seed, stream, path index), so the numbers a path draws do not depend on which thread traces
// it or in which order. The generator is SplitMix64 (Steele, Lea & Flood, "Fast splittable pseudorandom
// number generators", OOPSLA 2014), whose 64-bit output function is a strong mixer; per-path streams are
// short (hundreds of draws), far below its period of 2^64.
#pragma once

#include <cstdint>

namespace nacre::full {

// The SplitMix64 finaliser: a bijective 64-bit mixer.
inline uint64_t Mix64(uint64_t z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

// Hash of several 64-bit words, order-sensitive.
inline uint64_t HashWords(uint64_t a, uint64_t b, uint64_t c = 0, uint64_t d = 0) {
  uint64_t h = Mix64(a + 0x9e3779b97f4a7c15ULL);
  h = Mix64(h ^ (b + 0x632be59bd9b4e019ULL));
  h = Mix64(h ^ (c + 0x85157af5ULL));
  return Mix64(h ^ (d + 0x2545f4914f6cdd1dULL));
}

class Rng {
 public:
  explicit Rng(uint64_t seed) : state_(seed) {}
  uint64_t NextU64() {
    state_ += 0x9e3779b97f4a7c15ULL;
    return Mix64(state_);
  }
  // Uniform in [0, 1), 53 random bits.
  double Uniform() { return static_cast<double>(NextU64() >> 11) * 0x1.0p-53; }
  // Uniform in (0, 1], for -log(u).
  double UniformOpen0() { return 1.0 - Uniform(); }

 private:
  uint64_t state_;
};

}  // namespace nacre::full
