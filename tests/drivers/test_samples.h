// Samples and helpers shared by the drivers' tests: an analytic "paint" BRDF (a Lambertian of albedo 0.3
// plus a Gaussian lobe about the mirror direction, coloured) to measure through the simulated rig, and the
// bring-up sequence every end-to-end test starts with.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "drivers/rig.h"
#include "model/core/brdf.h"

namespace nacre::testing {

// f = 0.3 / pi * c(lambda) + a exp(-delta^2 / (2 sigma^2)), delta = angle between wo and the mirror of wi;
// c(lambda) rises from 0.5 at 380 nm to 1 at 780 nm (a warm colour), the lobe is neutral. Reciprocal.
class LambertPlusLobe final : public SpectralBrdf {
 public:
  LambertPlusLobe(double lobe_a = 1.5, double sigma_deg = 8) : a_(lobe_a), sigma_(Radians(sigma_deg)) {
    for (double nm = 380; nm <= 780; nm += 10) nm_.push_back(nm);
  }
  const std::vector<double>& wavelengths_nm() const override { return nm_; }
  void Eval(const Vector3& wi, const Vector3& wo, std::span<double> f) const override {
    if (wi.z() <= 0 || wo.z() <= 0) {
      std::fill(f.begin(), f.end(), 0.0);
      return;
    }
    const double delta = std::acos(std::clamp(MirrorAboutZ(wi).dot(wo), -1.0, 1.0));
    const double lobe = a_ * std::exp(-delta * delta / (2 * sigma_ * sigma_));
    for (size_t l = 0; l < nm_.size(); ++l) f[l] = 0.3 * kInvPi * (0.5 + 0.5 * (nm_[l] - 380) / 400) + lobe;
  }
  void SurfaceReflectance(double, std::span<double> r) const override { std::fill(r.begin(), r.end(), 0.0); }
  std::string Name() const override { return "lambert+lobe"; }

 private:
  std::vector<double> nm_;
  double a_, sigma_;
};

// Connect, home, lamp on and settled.
inline void BringUp(drivers::Rig& rig) {
  ASSERT_TRUE(rig.Connect().ok());
  const Status home = rig.Home();
  ASSERT_TRUE(home.ok()) << home.message();
  const Status lamp = rig.SetLamp(true);
  ASSERT_TRUE(lamp.ok()) << lamp.message();
}

}  // namespace nacre::testing
