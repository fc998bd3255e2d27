// The polar nodes of a batch of many directions (model/fast/internal/polar_nodes.h): barycentric
// interpolation on Chebyshev points of the first kind in theta over [0, 90°].
#include "model/fast/internal/polar_nodes.h"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <random>
#include <vector>

#include "base/geometry.h"

namespace nacre::fast {
namespace {

double Interpolate(const PolarNodes& nodes, double theta, double (*f)(double)) {
  std::vector<double> w(nodes.size());
  nodes.Weights(theta, w.data());
  double v = 0;
  for (int j = 0; j < nodes.size(); ++j) v += w[j] * f(nodes.theta(j));
  return v;
}

TEST(PolarNodesTest, NodesLieInsideAndIncrease) {
  const PolarNodes nodes(16);
  ASSERT_EQ(nodes.size(), 16);
  EXPECT_GT(nodes.theta(0), 0);
  EXPECT_LT(nodes.theta(15), kPi / 2);
  for (int j = 1; j < 16; ++j) EXPECT_GT(nodes.theta(j), nodes.theta(j - 1));
}

TEST(PolarNodesTest, WeightsSumToOneAndAreIndicatorsAtNodes) {
  const PolarNodes nodes(12);
  std::vector<double> w(12);
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(0, kPi / 2);
  for (int k = 0; k < 100; ++k) {
    nodes.Weights(u(rng), w.data());
    double sum = 0;
    for (double x : w) sum += x;
    EXPECT_NEAR(sum, 1, 1e-13);
  }
  for (int j = 0; j < 12; ++j) {
    nodes.Weights(nodes.theta(j), w.data());
    for (int i = 0; i < 12; ++i) EXPECT_EQ(w[i], i == j ? 1.0 : 0.0);
  }
}

// A polynomial of degree below the node count is reproduced exactly, ends included (where nothing is a
// node), and an analytic function converges geometrically with the node count.
TEST(PolarNodesTest, ExactForPolynomialsAndGeometricForAnalyticFunctions) {
  const PolarNodes nodes(8);
  auto cubic = [](double t) { return 1 - 2 * t + 0.5 * t * t * t; };
  for (double t : {0.0, 0.3, 1.0, kPi / 2})
    EXPECT_NEAR(Interpolate(
                    nodes, t, +[](double x) { return 1 - 2 * x + 0.5 * x * x * x; }),
                cubic(t), 1e-13)
        << t;
  auto analytic = +[](double x) { return std::exp(std::sin(3 * x)) * std::cos(x); };
  std::vector<double> err;
  for (int n : {8, 16, 24}) {
    const PolarNodes p(n);
    double worst = 0;
    for (int k = 0; k <= 200; ++k) {
      const double t = kPi / 2 * k / 200;
      worst = std::max(worst, std::abs(Interpolate(p, t, analytic) - analytic(t)));
    }
    err.push_back(worst);
  }
  // Measured: 2.8e-2, 2.9e-5, 1.7e-8: three digits per 8 nodes; asked: at least two.
  EXPECT_LT(err[1], err[0] / 100);
  EXPECT_LT(err[2], err[1] / 100);
  EXPECT_LT(err[2], 1e-7);
  std::cout << "interpolation error at 8, 16, 24 nodes: " << err[0] << " " << err[1] << " " << err[2] << "\n";
}

}  // namespace
}  // namespace nacre::fast
