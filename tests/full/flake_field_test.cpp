// Tests of the explicit flake field: placement statistics and the grid traversal against brute force.
#include "model/full/flake_field.h"

#include <gtest/gtest.h>

#include <cmath>

namespace nacre::full {
namespace {

std::vector<FlakePlacement> OneType(double density, double radius, double theta) {
  FlakePlacement p;
  p.type = 0;
  p.number_density_per_um3 = density;
  p.radius_um = radius;
  p.sample_theta = [theta](double u) { return theta * u; };
  return {p};
}

TEST(FlakeFieldTest, CountAndDepthRangeFollowTheDensity) {
  Rng rng(7);
  const double density = 0.002, L = 100, d = 20;
  const FlakeField f = FlakeField::Generate(OneType(density, 4, 0.3), L, d, 1, 1, rng);
  const double expected = density * L * L * d;
  EXPECT_NEAR(static_cast<double>(f.discs().size()), expected, 1.0);
  for (const Disc& disc : f.discs()) {
    const double h = 4 * std::sqrt(1 - disc.normal.z() * disc.normal.z());
    EXPECT_LE(disc.center.z(), -h + 1e-9);
    EXPECT_GE(disc.center.z(), -d + h - 1e-9);
    EXPECT_GE(disc.center.x(), 0);
    EXPECT_LT(disc.center.x(), L);
  }
}

TEST(FlakeFieldTest, DepthProfileShiftsFlakesDown) {
  Rng rng(3);
  const FlakeField f = FlakeField::Generate(OneType(0.01, 1, 0.0), 60, 20, 0.0, 2.0, rng);
  double mean_s = 0;
  for (const Disc& disc : f.discs()) mean_s += -disc.center.z() / 20;
  mean_s /= static_cast<double>(f.discs().size());
  // Density proportional to s on [0, 1]: mean depth 2/3.
  EXPECT_NEAR(mean_s, 2.0 / 3.0, 0.02);
}

// Brute force over every disc and its 9 periodic images.
FlakeField::Hit BruteForce(const FlakeField& f, const Vector3& p, const Vector3& w, double t_max, double r) {
  FlakeField::Hit best;
  best.t = t_max;
  const double L = f.cell_um();
  for (size_t i = 0; i < f.discs().size(); ++i) {
    const Disc& d = f.discs()[i];
    // The ray may cross several cells: try images along its lateral extent.
    for (int ox = -6; ox <= 6; ++ox)
      for (int oy = -6; oy <= 6; ++oy) {
        const Vector3 c = d.center + Vector3(ox * L, oy * L, 0);
        const double denom = w.dot(d.normal);
        if (std::abs(denom) < 1e-14) continue;
        const double t = (c - p).dot(d.normal) / denom;
        if (!(t > 0) || t > best.t) continue;
        if ((p + t * w - c).squaredNorm() <= r * r) {
          best.t = t;
          best.disc = static_cast<int>(i);
        }
      }
  }
  return best;
}

TEST(FlakeFieldTest, NearestMatchesBruteForce) {
  Rng rng(11);
  const double L = 40, d = 15, r = 3;
  const FlakeField f = FlakeField::Generate(OneType(0.004, r, 0.8), L, d, 1, 1, rng);
  ASSERT_GT(f.discs().size(), 10u);
  Rng rr(5);
  int hits = 0;
  for (int i = 0; i < 2000; ++i) {
    const Vector3 p(L * rr.Uniform(), L * rr.Uniform(), -d * rr.Uniform());
    const double ct = 2 * rr.Uniform() - 1, ph = 2 * kPi * rr.Uniform();
    const double st = std::sqrt(1 - ct * ct);
    const Vector3 w(st * std::cos(ph), st * std::sin(ph), ct);
    const double tb = w.z() > 0 ? -p.z() / w.z() : (-d - p.z()) / w.z();
    const double t_max = std::min(tb, 150.0);
    const FlakeField::Hit a = f.Nearest(p, w, t_max, -1);
    const FlakeField::Hit b = BruteForce(f, p, w, t_max, r);
    ASSERT_EQ(a.disc, b.disc) << i;
    if (a.disc >= 0) {
      ++hits;
      EXPECT_NEAR(a.t, b.t, 1e-9);
    }
    // ForEachHit sees every disc crossed (counted via brute force of the first one at least).
    int count = 0;
    f.ForEachHit(p, w, t_max, -1, [&](int, double) { return ++count, true; });
    EXPECT_EQ(count > 0, a.disc >= 0);
  }
  EXPECT_GT(hits, 200);
}

}  // namespace
}  // namespace nacre::full
