#include "model/core/aperture.h"

#include <gtest/gtest.h>

#include <cmath>

namespace nacre {
namespace {

// A Lambertian BRDF (constant), and a narrow Gaussian lobe around the mirror direction.
class TestBrdf : public SpectralBrdf {
 public:
  explicit TestBrdf(double lobe_width_rad) : width_(lobe_width_rad) {}
  const std::vector<double>& wavelengths_nm() const override { return nm_; }
  void Eval(const Vector3& wi, const Vector3& wo, std::span<double> f) const override {
    if (width_ <= 0) {
      f[0] = 0.3 / kPi;
      return;
    }
    const double a = std::acos(std::clamp(wo.dot(MirrorAboutZ(wi)), -1.0, 1.0));
    f[0] = std::exp(-0.5 * a * a / (width_ * width_));
  }
  void SurfaceReflectance(double, std::span<double> r) const override { r[0] = 0; }
  std::string Name() const override { return "test"; }

 private:
  double width_;
  std::vector<double> nm_{550};
};

TEST(ApertureTest, ConeQuadratureWeightsSumToOneAndStayInCone) {
  const Vector3 axis = DirectionFromDeg({30, 40});
  const double half = Radians(2.0);
  const ConeQuadrature q = MakeConeQuadrature(axis, half, 3, 6);
  double sum = 0;
  for (size_t i = 0; i < q.directions.size(); ++i) {
    sum += q.weights[i];
    EXPECT_NEAR(q.directions[i].norm(), 1.0, 1e-12);
    EXPECT_LE(std::acos(std::min(1.0, q.directions[i].dot(axis))), half + 1e-12);
  }
  EXPECT_NEAR(sum, 1.0, 1e-12);
  EXPECT_EQ(q.directions.size(), 1u + 6 + 12 + 18);
}

TEST(ApertureTest, ConstantBrdfIsUnchanged) {
  auto inner = std::make_shared<TestBrdf>(0.0);
  ApertureAveragedBrdf averaged(inner, {});
  const auto f = averaged.EvalSpectrum(DirectionFromDeg({45, 0}), DirectionFromDeg({20, 180}));
  EXPECT_NEAR(f[0], 0.3 / kPi, 1e-14);
}

TEST(ApertureTest, ZeroApertureIsIdentity) {
  auto inner = std::make_shared<TestBrdf>(Radians(1.0));
  ApertureAveragedBrdf averaged(inner, {0.0, 0.0, 2, 6});
  const Vector3 wi = DirectionFromDeg({45, 0}), wo = DirectionFromDeg({44, 180});
  EXPECT_DOUBLE_EQ(averaged.EvalSpectrum(wi, wo)[0], inner->EvalSpectrum(wi, wo)[0]);
}

// Averaging a Gaussian peak of width s over a detector cone of half-angle a lowers the peak; for a
// uniform cone the small-angle average of exp(-r^2 / 2 s^2) over a disc of radius a is
// (2 s^2 / a^2) (1 - exp(-a^2 / 2 s^2)) (integrate in polar coordinates).
TEST(ApertureTest, BlursNarrowPeakAsExpected) {
  const double s = Radians(1.0), a = Radians(2.0);
  auto inner = std::make_shared<TestBrdf>(s);
  ApertureAveragedBrdf averaged(inner, {0.0, 2.0, 12, 8});
  const Vector3 wi = DirectionFromDeg({45, 0});
  const double peak = averaged.EvalSpectrum(wi, MirrorAboutZ(wi))[0];
  const double expected = 2 * s * s / (a * a) * (1 - std::exp(-a * a / (2 * s * s)));
  EXPECT_NEAR(peak, expected, 0.02 * expected);
  EXPECT_LT(peak, 0.7);
}

}  // namespace
}  // namespace nacre
