// Timing helpers shared by the bench programs (tests/*/bench_*.cpp): medians of repeated runs.
#pragma once

#include <algorithm>
#include <chrono>
#include <vector>

namespace nacre::bench {

// The median of v (the upper one of an even count; 0 for none).
inline double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// Wall-clock nanoseconds per call: f() makes calls_per_repeat calls; the median over `repeats` runs of f.
template <typename F>
double MedianNsPerCall(F&& f, long calls_per_repeat, int repeats = 15) {
  std::vector<double> t;
  for (int r = 0; r < repeats; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    const auto t1 = std::chrono::steady_clock::now();
    t.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count() /
                static_cast<double>(calls_per_repeat));
  }
  return Median(std::move(t));
}

}  // namespace nacre::bench
