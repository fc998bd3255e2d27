// libFuzzer target for scan plan files (nacre.plan/1, drivers/scan/plan.h): ParsePlan must return a plan
// or a Status that says something for any input, never crash, hang or trip a sanitizer. A plan it accepts
// holds a bounded number of geometries, every angle finite and both directions above the sample.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "drivers/scan/plan.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  auto plan = nacre::scan::ParsePlan(text, "fuzz");
  if (!plan.ok()) {
    if (plan.status().message().empty()) std::abort();
    return 0;
  }
  if (plan->geometries.empty() || plan->geometries.size() > 1000000) std::abort();
  for (const nacre::Geometry& g : plan->geometries) {
    for (double v : {g.in.theta_deg, g.in.phi_deg, g.out.theta_deg, g.out.phi_deg})
      if (!std::isfinite(v)) std::abort();
    if (!(nacre::DirectionFromDeg(g.in).z() > 0) || !(nacre::DirectionFromDeg(g.out).z() > -1e-12))
      std::abort();
  }
  return 0;
}
