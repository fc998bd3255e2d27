// Tests of the explicit flake field: placement statistics, the grid traversal against brute force, and the
// hard-core (non-overlapping) placement: its intersection test against sampling, no intersecting pair,
// density and orientations as requested, a clear and fast failure when the concentration is out of reach.
#include "model/full/flake_field.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <limits>
#include <string>

#include "tests/sanitized.h"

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

// --- Hard-core placement -------------------------------------------------------------------------------

// An independent intersection test by sampling: walks disc 1's rim to find where it crosses plane 2
// (displaced by delta along n2), samples the chord between the crossings and returns the largest
// r2 - |p - c2| over the samples (> 0: the discs intersect; -inf: disc 1 does not reach the plane).
double SampledMargin(const Vector3& c1, const Vector3& n1, double r1, const Vector3& c2, const Vector3& n2,
                     double r2, double delta) {
  Vector3 a = std::abs(n1.x()) < 0.9 ? Vector3(1, 0, 0) : Vector3(0, 1, 0);
  a = (a - a.dot(n1) * n1).normalized();
  const Vector3 b = n1.cross(a);
  auto side = [&](const Vector3& p) { return n2.dot(p - c2) - delta; };
  constexpr int kRim = 4000;
  std::vector<Vector3> cross;
  for (int i = 0; i < kRim; ++i) {
    const double p0 = 2 * kPi * i / kRim, p1 = 2 * kPi * (i + 1) / kRim;
    const Vector3 x0 = c1 + r1 * (std::cos(p0) * a + std::sin(p0) * b);
    const Vector3 x1 = c1 + r1 * (std::cos(p1) * a + std::sin(p1) * b);
    const double s0 = side(x0), s1 = side(x1);
    if ((s0 <= 0) != (s1 <= 0)) cross.push_back(x0 + (s0 / (s0 - s1)) * (x1 - x0));
  }
  if (cross.size() < 2) return -std::numeric_limits<double>::infinity();
  double best = -std::numeric_limits<double>::infinity();
  constexpr int kChord = 2000;
  for (int i = 0; i <= kChord; ++i) {
    const Vector3 p = cross[0] + (static_cast<double>(i) / kChord) * (cross[1] - cross[0]);
    best = std::max(best, r2 - (p - c2).norm());
  }
  return best;
}

Vector3 RandomUnit(Rng& rng, double max_theta) {
  return DirectionFromAngles(max_theta * rng.Uniform(), 2 * kPi * rng.Uniform());
}

TEST(FlakeFieldTest, DiscsIntersectAgreesWithSampling) {
  Rng rng(17);
  int yes = 0, no = 0;
  for (int i = 0; i < 3000; ++i) {
    const double r1 = 1 + 6 * rng.Uniform(), r2 = 1 + 6 * rng.Uniform();
    const Vector3 n1 = RandomUnit(rng, i % 2 ? 0.4 : 1.5), n2 = RandomUnit(rng, i % 2 ? 0.4 : 1.5);
    const Vector3 c2(12 * rng.Uniform() - 6, 12 * rng.Uniform() - 6, 4 * rng.Uniform() - 2);
    const bool got = DiscsIntersect(Vector3::Zero(), n1, r1, c2, n2, r2, 0);
    EXPECT_EQ(got, DiscsIntersect(c2, n2, r2, Vector3::Zero(), n1, r1, 0)) << i << ": not symmetric";
    const double m = SampledMargin(Vector3::Zero(), n1, r1, c2, n2, r2, 0);
    if (m > 1e-3) {
      EXPECT_TRUE(got) << i << ": sampled margin " << m;
    } else if (m < -1e-3) {
      EXPECT_FALSE(got) << i << ": sampled margin " << m;
    }
    (got ? yes : no) += 1;
  }
  EXPECT_GT(yes, 300);
  EXPECT_GT(no, 300);
}

TEST(FlakeFieldTest, DiscsIntersectWithGapAgreesWithSampling) {
  // With a gap, disc 1 against disc 2 displaced anywhere in [-gap, gap] along n2 and the other way round:
  // sampled at 41 displacements. Nearly parallel discs, where the gap matters most.
  Rng rng(23);
  int gap_only = 0;
#ifdef NACRE_SANITIZED
  const int cases =
      50;  // the sampling costs 70 s for 300 cases under the sanitizers; 300 in the Release pass
#else
  const int cases = 300;
#endif
  for (int i = 0; i < cases; ++i) {
    const double r1 = 2 + 5 * rng.Uniform(), r2 = 2 + 5 * rng.Uniform(), gap = 0.1 + 0.5 * rng.Uniform();
    const Vector3 n1 = RandomUnit(rng, 0.3), n2 = RandomUnit(rng, 0.3);
    const Vector3 c2(10 * rng.Uniform() - 5, 10 * rng.Uniform() - 5, 2 * rng.Uniform() - 1);
    const bool got = DiscsIntersect(Vector3::Zero(), n1, r1, c2, n2, r2, gap);
    double m = -std::numeric_limits<double>::infinity();
    for (int k = 0; k <= 40; ++k) {
      m = std::max(m, SampledMargin(Vector3::Zero(), n1, r1, c2, n2, r2, gap * (k / 20.0 - 1)));
      m = std::max(m, SampledMargin(c2, n2, r2, Vector3::Zero(), n1, r1, gap * (k / 20.0 - 1)));
    }
    EXPECT_EQ(got, DiscsIntersect(c2, n2, r2, Vector3::Zero(), n1, r1, gap)) << i << ": not symmetric";
    if (m > 1e-3) {
      EXPECT_TRUE(got) << i << ": sampled margin " << m;
    }
    if (m < -0.05) {
      EXPECT_FALSE(got) << i << ": sampled margin " << m;
    }
    if (got && !DiscsIntersect(Vector3::Zero(), n1, r1, c2, n2, r2, 0)) ++gap_only;
  }
  if (cases == 300) {
    EXPECT_GT(gap_only, 10);  // the gap does add collisions
  }
  // Parallel discs: only within the gap, and only when the rims overlap.
  const Vector3 z(0, 0, 1);
  EXPECT_TRUE(DiscsIntersect(Vector3::Zero(), z, 5, Vector3(6, 0, 0.2), z, 5, 0.3));
  EXPECT_FALSE(DiscsIntersect(Vector3::Zero(), z, 5, Vector3(6, 0, 0.4), z, 5, 0.3));
  EXPECT_FALSE(DiscsIntersect(Vector3::Zero(), z, 5, Vector3(10.5, 0, 0.1), z, 5, 0.3));
  EXPECT_FALSE(DiscsIntersect(Vector3::Zero(), z, 5, Vector3(6, 0, 0.2), z, 5, 0));
}

// Metallic-like flakes: diameter D, thickness t, Rayleigh-distributed polar angle of scale sigma (close
// to the model's D(h) at small angles), at volume fraction pvc.
std::vector<FlakePlacement> Flakes(double pvc, double diameter, double t, double sigma_rad) {
  FlakePlacement p;
  p.type = 0;
  p.number_density_per_um3 = pvc / (0.25 * kPi * diameter * diameter * t);
  p.radius_um = 0.5 * diameter;
  p.thickness_um = t;
  p.pvc = pvc;
  p.sample_theta = [sigma_rad](double u) {
    return std::min(0.5 * kPi, sigma_rad * std::sqrt(-2 * std::log(1 - u)));
  };
  return {p};
}

// Every pair of discs and every periodic image of the second, by brute force; with `sampled`, also the
// sampling test above for close pairs.
int IntersectingPairs(const FlakeField& f, double gap, bool sampled) {
  int n = 0;
  const double L = f.cell_um();
  for (size_t i = 0; i < f.discs().size(); ++i)
    for (size_t j = i + 1; j < f.discs().size(); ++j)
      for (int ox = -1; ox <= 1; ++ox)
        for (int oy = -1; oy <= 1; ++oy) {
          const Disc& a = f.discs()[i];
          const Disc& b = f.discs()[j];
          const Vector3 cb = b.center + Vector3(ox * L, oy * L, 0);
          bool hit = DiscsIntersect(a.center, a.normal, f.radius(i), cb, b.normal, f.radius(j), gap);
          if (sampled && !hit && (cb - a.center).norm() < f.radius(i) + f.radius(j)) {
            hit = SampledMargin(a.center, a.normal, f.radius(i), cb, b.normal, f.radius(j), 0) > 0;
          }
          n += hit;
        }
  return n;
}

// The two cases: 15 um discs at 5 % pvc, and 5 um discs at 10 % (15 um discs jam near 6-7 %, and no
// 0.3 um thick disc of sigma 10 deg reaches 20 % in a 20 um layer: see docs/model-full.md).
struct HardCase {
  double pvc, diameter, cell;
};
constexpr HardCase kHardCases[] = {{0.05, 15, 60}, {0.1, 5, 40}};

TEST(FlakeFieldTest, NonOverlappingPlacesNoIntersectingDiscs) {
  const double d = 20, t = 0.3;
  PlacementRule hard;
  hard.non_overlapping = true;
  PlacementRule independent;
  for (const HardCase& c : kHardCases) {
    int independent_pairs = 0;
    for (uint64_t seed = 1; seed <= 3; ++seed) {
      Rng rng(seed);
      auto f = FlakeField::Generate(Flakes(c.pvc, c.diameter, t, Radians(10)), c.cell, d, 1, 1, hard, rng);
      ASSERT_TRUE(f.ok()) << f.status().message();
      ASSERT_GT(f->discs().size(), 50u);
      EXPECT_EQ(IntersectingPairs(*f, t, true), 0) << "pvc " << c.pvc << " seed " << seed;
      Rng rng2(seed);
      auto g =
          FlakeField::Generate(Flakes(c.pvc, c.diameter, t, Radians(10)), c.cell, d, 1, 1, independent, rng2);
      independent_pairs += IntersectingPairs(*g, 0, false);
    }
    // The check can fail: independent positions do interpenetrate (about one cut per disc here).
    EXPECT_GT(independent_pairs, 20) << "pvc " << c.pvc;
  }
  // Zero-thickness hard core: no pair of zero-thickness discs intersects, while some come closer than t.
  PlacementRule thin = hard;
  thin.include_thickness = false;
  Rng rng(9);
  auto f = FlakeField::Generate(Flakes(0.05, 15, t, Radians(10)), 60, d, 1, 1, thin, rng);
  ASSERT_TRUE(f.ok()) << f.status().message();
  EXPECT_EQ(IntersectingPairs(*f, 0, true), 0);
  EXPECT_GT(IntersectingPairs(*f, t, false), 0);
}

TEST(FlakeFieldTest, NonOverlappingKeepsDensityAndOrientations) {
  const double d = 20, t = 0.3, sigma = Radians(10);
  PlacementRule hard;
  hard.non_overlapping = true;
  for (const HardCase& c : kHardCases) {
    const auto types = Flakes(c.pvc, c.diameter, t, sigma);
    const double L = c.cell;
    // The sampler's mean cos(theta) by quadrature.
    double mean_cos = 0;
    constexpr int kQ = 200000;
    for (int i = 0; i < kQ; ++i) mean_cos += std::cos(types[0].sample_theta((i + 0.5) / kQ));
    mean_cos /= kQ;
    double sum_cos = 0, sum_cos2 = 0, sum_depth = 0, left = 0;
    size_t total = 0;
    const double expected = types[0].number_density_per_um3 * L * L * d;
    for (uint64_t seed = 1; seed <= 8; ++seed) {
      Rng rng(100 + seed);
      auto f = FlakeField::Generate(types, L, d, 1, 1, hard, rng);
      ASSERT_TRUE(f.ok()) << f.status().message();
      // The count is the independent placement's: floor or ceil of the expectation.
      EXPECT_LT(std::abs(static_cast<double>(f->discs().size()) - expected), 1.0);
      for (const Disc& disc : f->discs()) {
        sum_cos += disc.normal.z();
        sum_cos2 += disc.normal.z() * disc.normal.z();
        sum_depth += -disc.center.z() / d;
        left += disc.center.x() < 0.5 * L;
        ++total;
      }
    }
    const double n = static_cast<double>(total);
    const double m = sum_cos / n, sd = std::sqrt(std::max(0.0, sum_cos2 / n - m * m));
    EXPECT_NEAR(m, mean_cos, 4 * sd / std::sqrt(n)) << "pvc " << c.pvc << " sd " << sd;
    // Positions stay uniform: mean depth 1/2 (the depth range is symmetric), half of the discs in each
    // lateral half (binomial spread).
    EXPECT_NEAR(sum_depth / n, 0.5, 4 * std::sqrt(1.0 / 12 / n)) << "pvc " << c.pvc;
    EXPECT_NEAR(left / n, 0.5, 4 * 0.5 / std::sqrt(n)) << "pvc " << c.pvc;
  }
}

TEST(FlakeFieldTest, NonOverlappingFailsClearlyWhenOutOfReach) {
  // pvc 0.5 of 50 um discs with a 60 degree spread in a 20 um layer: jammed long before.
  PlacementRule hard;
  hard.non_overlapping = true;
  Rng rng(5);
  const auto t0 = std::chrono::steady_clock::now();
  auto f = FlakeField::Generate(Flakes(0.5, 50, 0.3, Radians(60)), 125, 20, 1, 1, hard, rng);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_FALSE(f.ok());
  const std::string msg = f.status().message();
  EXPECT_NE(msg.find("non-overlapping placement found no room"), std::string::npos) << msg;
  EXPECT_NE(msg.find("of the 0.5 requested"), std::string::npos) << msg;
  EXPECT_LT(seconds, 2.0);
}

TEST(FlakeFieldTest, IndependentRuleIsTheOldPlacement) {
  std::vector<FlakePlacement> types = Flakes(0.05, 15, 0.3, Radians(10));
  types[0].sample_radius = [](double u) { return 5 + 2.5 * u; };
  Rng a(42), b(42);
  const FlakeField old_field = FlakeField::Generate(types, 80, 20, 0.5, 1.5, a);
  auto new_field = FlakeField::Generate(types, 80, 20, 0.5, 1.5, PlacementRule{}, b);
  ASSERT_TRUE(new_field.ok());
  ASSERT_EQ(old_field.discs().size(), new_field->discs().size());
  for (size_t i = 0; i < old_field.discs().size(); ++i) {
    EXPECT_EQ(old_field.discs()[i].center, new_field->discs()[i].center) << i;
    EXPECT_EQ(old_field.discs()[i].normal, new_field->discs()[i].normal) << i;
    EXPECT_EQ(old_field.radius(i), new_field->radius(i)) << i;
  }
  EXPECT_EQ(a.Uniform(), b.Uniform());  // the same random numbers consumed
}

}  // namespace
}  // namespace nacre::full
