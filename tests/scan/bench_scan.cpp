// Travel time of the plans in the order the scanner measures them vs the plan's own order, under the rig's
// kinematics (docs/firmware.md: zenith 30°/s, 60°/s²; azimuth 45°/s, 90°/s²; 5° forbidden zone; 0.2 s
// settling), and the time the ordering itself takes. Prints a table. The last row is 10,000 random
// geometries (a soak's plan, tests/scan/soak.py): above kExactOrderMax the order is found window by window.
//   build/bin/bench_scan
#include <chrono>
#include <cstdio>
#include <random>

#include "drivers/scan/plan.h"

int main() {
  using namespace nacre::scan;
  RigKinematics k;
  k.source_zenith = {30, 60};
  k.source_azimuth = {45, 90};
  k.detector_zenith = {30, 60};
  k.detector_azimuth = {45, 90};
  k.min_separation_deg = 5;
  const nacre::Geometry start{{45, 0}, {0, 0}};  // where the white reference leaves the arms
  ScanPlan random{"random", {}};
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> ti(10, 70), to(0, 70), po(-179, 179);
  while (random.geometries.size() < 10000) {
    const nacre::Geometry g{{ti(rng), 0}, {to(rng), po(rng)}};
    if (!InForbiddenZone(g, k)) random.geometries.push_back(g);
  }
  const ScanPlan plans[] = {
      AstmE2194Plan(),
      InPlaneSweep(45, -75, 75, 5, 5),
      HemisphericalGrid({15, 45, 60}, 10, 80, 30, 5),
      HemisphericalGrid({0, 15, 30, 45, 60, 75}, 5, 85, 15, 5),
      random,
  };
  std::printf("| plan | geometries | plan order (s) | ordered (s) | ratio | ordering time (ms) |\n");
  std::printf("|---|---:|---:|---:|---:|---:|\n");
  for (const ScanPlan& p : plans) {
    const auto t0 = std::chrono::steady_clock::now();
    const PlanOrder o = OrderForTravel(p, k, start);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    std::printf("| %s | %zu | %.1f | %.1f | %.3f | %.1f |\n", p.name.c_str(), p.geometries.size(),
                o.naive_travel_s, o.travel_s, o.Ratio(), ms);
  }
  return 0;
}
