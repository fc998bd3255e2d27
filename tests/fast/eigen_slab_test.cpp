// SolveSlabExactly (the exact-in-depth sublayer) against doubling from a very thin start, on random
// reciprocal generators with zero-weight user nodes; and the fast model with exact thick sublayers against
// the same model doubling everything from a thin start.
#include "model/fast/eigen_slab.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <random>
#include <string>

#include "base/geometry.h"
#include "model/fast/adding.h"
#include "model/fast/fast_model.h"
#include "model/fast/quadrature.h"
#include "model/paint/paint.h"
#include "tests/fast/random_generator.h"

namespace nacre::fast {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

// Doubling from a second-order start of thickness d / 2^26 (start error ~1e-16).
void Doubled(const GeneratorSlab& g, double d, MatrixXd* r, MatrixXd* t) {
  const long n = g.k.size();
  const MatrixXd a = MatrixXd(g.k.asDiagonal()) - g.f, b = g.b;
  const int nd = 26;
  const double d0 = std::ldexp(d, -nd);
  *r = b * d0 - 0.5 * d0 * d0 * (a * b + b * a);
  *t = MatrixXd::Identity(n, n) - a * d0 + 0.5 * d0 * d0 * (a * a + b * b);
  for (int i = 0; i < nd; ++i) DoubleSymmetric(r, t);
}

// Largest difference over the entries that are read (grid block, viewing rows, incidence columns, and
// viewing x incidence), relative to the largest reference entry of the same block.
double BlockError(const MatrixXd& x, const MatrixXd& ref, int r0, int nr, int c0, int nc) {
  double e = 0, m = 0;
  for (int i = r0; i < r0 + nr; ++i)
    for (int j = c0; j < c0 + nc; ++j) {
      e = std::max(e, std::abs(x(i, j) - ref(i, j)));
      m = std::max(m, std::abs(ref(i, j)));
    }
  return e / m;
}

// Every block that is read (grid, viewing rows, incidence columns, viewing x incidence) of R and T within
// `tol` of the reference; nodes [ng, ng + 2) are incidence, [ng + 2, ng + 4) viewing (RandomGenerator).
void ExpectReadBlocksMatch(const MatrixXd& r, const MatrixXd& t, const MatrixXd& rd, const MatrixXd& td,
                           int ng, double tol, const std::string& label) {
  const int in = ng, view = ng + 2;
  for (const auto& [x, ref, what] : {std::tuple{&r, &rd, "R"}, std::tuple{&t, &td, "T"}}) {
    EXPECT_LT(BlockError(*x, *ref, 0, ng, 0, ng), tol) << what << " grid, " << label;
    EXPECT_LT(BlockError(*x, *ref, view, 2, 0, ng), tol) << what << " viewing rows, " << label;
    EXPECT_LT(BlockError(*x, *ref, 0, ng, in, 2), tol) << what << " incidence columns, " << label;
    EXPECT_LT(BlockError(*x, *ref, view, 2, in, 2), tol) << what << " viewing x incidence, " << label;
  }
}

// Nearly conservative layers (absorption 1e-4 .. 1e-10 of what scatters) have modes with lambda d down
// to ~1e-5; the exact solution must stay as accurate as doubling there (it was refused below 1e-3 until
// 2026-12-14, which sent the nearly conservative orders of pearl coats, where a flake's specular
// reflection keeps every Fourier order nearly conservative, to doubling).
TEST(EigenSlabTest, SlowModesAreSolved) {
  std::mt19937 rng(5);
  for (double delta : {1e-4, 1e-7, 1e-10}) {
    for (double d : {0.5, 3.0, 20.0}) {
      GeneratorSlab g = RandomGenerator(&rng, 10, 1.0, false);
      for (int i = 0; i < 14; ++i) {
        double out = 0;
        for (int k = 0; k < 10; ++k) out += (g.f(k, i) + g.b(k, i)) * g.w[k] / g.w[i];
        g.k[i] = out * (1 + delta);
      }
      MatrixXd r, t, rd, td;
      ASSERT_TRUE(SolveSlabExactly(g, d, &r, &t)) << delta << " " << d;
      Doubled(g, d, &rd, &td);
      ExpectReadBlocksMatch(r, t, rd, td, 10, 1e-7,
                            "delta " + std::to_string(delta) + ", d " + std::to_string(d));
    }
  }
}

TEST(EigenSlabTest, MatchesDoublingOnRandomLayers) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    const int ng = 6 + trial % 10;
    const double d = std::array<double, 4>{0.05, 0.7, 3.0, 20.0}[trial % 4];
    const GeneratorSlab g = RandomGenerator(&rng, ng, 1.05 + 0.5 * (trial % 3), false);
    MatrixXd r, t, rd, td;
    ASSERT_TRUE(SolveSlabExactly(g, d, &r, &t)) << trial;
    Doubled(g, d, &rd, &td);
    ExpectReadBlocksMatch(r, t, rd, td, ng, 1e-8, "trial " + std::to_string(trial));
    const int in = ng;
    EXPECT_NEAR(t(in, in), std::exp(-g.k[in] * d), 1e-14);
  }
}

TEST(EigenSlabTest, ResonantBeamsAreSolvedOffResonance) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 5; ++trial) {
    const GeneratorSlab g = RandomGenerator(&rng, 10, 1.3, true);
    MatrixXd r, t, rd, td;
    ASSERT_TRUE(SolveSlabExactly(g, 2.0, &r, &t)) << trial;
    Doubled(g, 2.0, &rd, &td);
    // The mean of kappa (1 +- delta), delta >= 1e-3, is exact to O(delta^2).
    EXPECT_LT(BlockError(r, rd, 12, 2, 10, 2), 1e-5) << trial;
    EXPECT_LT(BlockError(t, td, 12, 2, 10, 2), 1e-5) << trial;
    EXPECT_LT(BlockError(r, rd, 0, 10, 0, 10), 1e-8) << trial;
  }
}

TEST(EigenSlabTest, SemiInfiniteIsTheThickLimit) {
  std::mt19937 rng(3);
  const GeneratorSlab g = RandomGenerator(&rng, 8, 1.2, false);
  MatrixXd r_inf, t_inf, r_thick, t_thick;
  ASSERT_TRUE(SolveSlabExactly(g, std::numeric_limits<double>::infinity(), &r_inf, &t_inf));
  ASSERT_TRUE(SolveSlabExactly(g, 1e4, &r_thick, &t_thick));
  EXPECT_LT(BlockError(r_inf, r_thick, 0, 12, 0, 12), 1e-12);
  EXPECT_EQ(t_inf.cwiseAbs().maxCoeff(), 0);
}

TEST(EigenSlabTest, RefusesAConservativeLayer) {
  // Extinction equal to what scatters out: the diffusion mode has lambda = 0, so the caller must double.
  std::mt19937 rng(5);
  GeneratorSlab g = RandomGenerator(&rng, 8, 1.0, false);
  for (int i = 0; i < 8; ++i) {
    double out = 0;
    for (int k = 0; k < 8; ++k) out += (g.f(k, i) + g.b(k, i)) * g.w[k] / g.w[i];
    g.k[i] = out;
  }
  MatrixXd r, t;
  EXPECT_FALSE(SolveSlabExactly(g, 1.0, &r, &t));
}

// A conservative layer is solved at extinction k (1 + eps), k (1 + 2 eps) and extrapolated to eps = 0: it
// must match doubling from a very thin start, conserve energy on the grid (measured: 5e-13..1.3e-10 with the
// g++ builds for x86-64 and x86-64-v3 and the clang one for x86-64-v3, where the doubled reference has
// 2e-9..6e-9 from its start), and refuse a semi-infinite layer.
TEST(EigenSlabTest, ConservativeLayerByExtrapolation) {
  std::mt19937 rng(5);
  for (int trial = 0; trial < 6; ++trial) {
    const int ng = 6 + 2 * trial;
    GeneratorSlab g = RandomGenerator(&rng, ng, 1.0, false);
    for (int i = 0; i < ng + 4; ++i) {
      double out = 0;
      for (int k = 0; k < ng; ++k) out += (g.f(k, i) + g.b(k, i)) * g.w[k] / g.w[i];
      g.k[i] = out;
    }
    const double d = std::array<double, 3>{0.5, 3.0, 20.0}[trial % 3];
    MatrixXd r, t, rd, td;
    ASSERT_FALSE(SolveSlabExactly(g, d, &r, &t)) << trial;
    ASSERT_TRUE(SolveConservativeSlab(g, d, &r, &t)) << trial;
    Doubled(g, d, &rd, &td);
    ExpectReadBlocksMatch(r, t, rd, td, ng, 1e-7, "trial " + std::to_string(trial));
    // Flux: what leaves node c is sum_k (R + T)(k, c) w_k / w_c of what enters it.
    double worst = 0, worst_doubled = 0;
    for (int c = 0; c < ng; ++c) {
      double e = 0, ed = 0;
      for (int k = 0; k < ng; ++k) {
        e += (r(k, c) + t(k, c)) * g.w[k] / g.w[c];
        ed += (rd(k, c) + td(k, c)) * g.w[k] / g.w[c];
      }
      worst = std::max(worst, std::abs(e - 1));
      worst_doubled = std::max(worst_doubled, std::abs(ed - 1));
    }
    EXPECT_LT(worst, 1e-9) << "energy, trial " << trial << " (doubled: " << worst_doubled << ")";
  }
  GeneratorSlab g = RandomGenerator(&rng, 8, 1.0, false);
  MatrixXd r, t;
  EXPECT_FALSE(SolveConservativeSlab(g, std::numeric_limits<double>::infinity(), &r, &t));
}

// The adding restricted to what is read of the user nodes (adding.h, UserNodes) against the full N x N
// adding, for a layer on a stack with specular user diagonals (a mirror-like substrate below) and for an
// interface with total internal reflection on some grid nodes: every block of R that is read, the grid
// rows of T (all that the totals read), and the user diagonals, within 1e-9 (the dropped paths cost a
// factor kUserWeight = 1e-12).
TEST(EigenSlabTest, AddingOnTheReadBlocksMatchesFullAdding) {
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> u(0, 1);
  for (int trial = 0; trial < 6; ++trial) {
    const int ng = 6 + trial, n = ng + 4;
    MatrixXd r, t, r2, t2;
    ASSERT_TRUE(SolveSlabExactly(RandomGenerator(&rng, ng, 1.3, false), 0.8, &r, &t));
    ASSERT_TRUE(SolveSlabExactly(RandomGenerator(&rng, ng, 1.1, false), 2.0, &r2, &t2));
    StackBelow full;
    full.r_top = r2;
    for (int k = 0; k < n; ++k) full.r_top(k, k) += 0.2 + 0.5 * u(rng);  // specular part of the stack
    full.t_down = t2;
    StackBelow blocks = full;
    const UserNodes users{ng, 2, 2};
    VectorXd ra(n), rb(n), tt(n);
    for (int k = 0; k < n; ++k) {
      const bool tir = k < ng && k % 3 == 2;  // exists only below the interface
      ra[k] = tir ? 0 : 0.04 + 0.3 * u(rng);
      rb[k] = tir ? 1 : ra[k];
      tt[k] = tir ? 0 : 1 - ra[k];
    }
    AddSymmetricOnTop(r, t, &full);
    AddSymmetricOnTop(r, t, users, &blocks);
    AddInterfaceOnTop(ra, rb, tt, &full);
    AddInterfaceOnTop(ra, rb, tt, users, &blocks);
    const std::string label = "trial " + std::to_string(trial);
    // R: every block that is read; the transmission into the medium below is read on the grid only.
    const MatrixXd& rb_ = blocks.r_top;
    const MatrixXd& rf = full.r_top;
    EXPECT_LT(BlockError(rb_, rf, 0, ng, 0, ng), 1e-9) << "R grid, " << label;
    EXPECT_LT(BlockError(rb_, rf, ng + 2, 2, 0, ng), 1e-9) << "R viewing rows, " << label;
    EXPECT_LT(BlockError(rb_, rf, 0, ng, ng, 2), 1e-9) << "R incidence columns, " << label;
    EXPECT_LT(BlockError(rb_, rf, ng + 2, 2, ng, 2), 1e-9) << "R viewing x incidence, " << label;
    EXPECT_LT(BlockError(blocks.t_down, full.t_down, 0, ng, 0, ng), 1e-9) << "T grid, " << label;
    EXPECT_LT(BlockError(blocks.t_down, full.t_down, 0, ng, ng, 2), 1e-9) << "T incidence columns, " << label;
    for (int k = ng; k < n; ++k) {
      EXPECT_NEAR(blocks.r_top(k, k), full.r_top(k, k), 1e-9 * std::abs(full.r_top(k, k))) << label;
      EXPECT_NEAR(blocks.t_down(k, k), full.t_down(k, k), 1e-9 * std::abs(full.t_down(k, k))) << label;
    }
  }
}

// The whole model: exact thick sublayers against doubling everything from a start 16 times thinner than
// the default, on every example paint, at the six ASTM geometries plus two off-plane ones.
TEST(EigenSlabTest, FastModelMatchesThinStartDoubling) {
  std::vector<SpectralBrdf::Query> q;
  for (const auto& g : AstmE2194Geometries())
    q.push_back({DirectionFromDeg(g.geometry.in), DirectionFromDeg(g.geometry.out)});
  q.push_back({DirectionFromDeg({30, 0}), DirectionFromDeg({40, 120})});
  q.push_back({DirectionFromDeg({45, 0}), DirectionFromDeg({45, 90})});  // incidence = viewing polar angle
  for (const auto& entry : std::filesystem::directory_iterator(std::string(NACRE_DATA_DIR) + "/paints")) {
    auto paint = LoadPaint(entry.path().string());
    ASSERT_TRUE(paint.ok()) << entry.path();
    FastModelOptions o;
    o.wavelengths = WavelengthGrid::Uniform(450, 650, 100);
    FastModelOptions ref = o;
    ref.exact_thick_sublayers = false;
    ref.sublayer_optical_depth = o.sublayer_optical_depth / 16;
    auto exact = FastModel::Create(*paint, o);
    auto doubled = FastModel::Create(*paint, ref);
    ASSERT_TRUE(exact.ok() && doubled.ok());
    std::vector<double> fe(q.size() * 3), fd(q.size() * 3);
    (*exact)->EvalBatch(q, fe, {});
    (*doubled)->EvalBatch(q, fd, {});
    double fmax = 0;
    for (double v : fd) fmax = std::max(fmax, v);
    for (size_t i = 0; i < fe.size(); ++i)
      EXPECT_NEAR(fe[i], fd[i], 3e-4 * std::max(fd[i], 1e-2 * fmax))
          << entry.path().filename() << " value " << i;
  }
}

}  // namespace
}  // namespace nacre::fast
