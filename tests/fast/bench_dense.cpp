// bench_dense: what the dense algebra of one exact sublayer costs on this machine, piece by piece, at the
// grid sizes of the fast model (8 and 16 grid nodes), with Eigen's dynamic-size matrices as the model uses
// them and with fixed-size ones. It answers how far faster code for the same solves could go
// (docs/benchmarks/fast.md, "Goals and what was reached").
//
//   build/bin/bench_dense
//
// The second table measures the route left open for the 1 ms goal: one eigensolver run for W wavelengths
// at once (they share the grid and the orders), each matrix entry holding W lanes, as Jacobi rotations in
// round-robin order (no data-dependent control flow but the convergence test, so the lanes stay in step),
// against Eigen's solver one matrix at a time. The lanes' results are checked against Eigen's before timing.
//
// Times are medians of 7 batches, nanoseconds per call, one thread.
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

#include "model/fast/eigen_slab.h"
#include "tests/bench_timing.h"
#include "tests/fast/random_generator.h"

namespace {

using Eigen::MatrixXd;
using nacre::fast::GeneratorSlab;

volatile double g_sink = 0;  // keeps the timed work from being optimised away

// Nanoseconds per call of fn, the median of 7 batches of `calls`.
template <typename Fn>
double MedianNs(long calls, const Fn& fn) {
  return nacre::bench::MedianNsPerCall(
      [&] {
        for (long i = 0; i < calls; ++i) fn();
      },
      calls, 7);
}

// Prints the first table's rows for n = N; returns Eigen's time for one eigendecomposition (ns), the
// baseline of the second table.
template <int N>
double Row() {
  using Fixed = Eigen::Matrix<double, N, N>;
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-1, 1);
  MatrixXd a(N, N), b(N, N);
  for (int i = 0; i < N * N; ++i) {
    a.data()[i] = u(rng);
    b.data()[i] = u(rng);
  }
  const MatrixXd s = a * a.transpose() + N * MatrixXd::Identity(N, N);
  const Fixed fa = a, fb = b, fs = s;
  const double prod_d = MedianNs(20000, [&] {
    const MatrixXd c = a * b;
    g_sink = g_sink + c(0, 0);
  });
  const double prod_f = MedianNs(20000, [&] {
    const Fixed c = fa * fb;
    g_sink = g_sink + c(0, 0);
  });
  const double eig_d = MedianNs(2000, [&] {
    const Eigen::SelfAdjointEigenSolver<MatrixXd> es(s);
    g_sink = g_sink + es.eigenvalues()[0];
  });
  const double eig_f = MedianNs(2000, [&] {
    const Eigen::SelfAdjointEigenSolver<Fixed> es(fs);
    g_sink = g_sink + es.eigenvalues()[0];
  });
  const double lu_d = MedianNs(5000, [&] {
    const MatrixXd x = Eigen::PartialPivLU<MatrixXd>(a).solve(b);
    g_sink = g_sink + x(0, 0);
  });
  const double lu_f = MedianNs(5000, [&] {
    const Fixed x = Eigen::PartialPivLU<Fixed>(fa).solve(fb);
    g_sink = g_sink + x(0, 0);
  });
  // One incidence and six viewing user nodes: the shape of the ASTM request.
  const GeneratorSlab g = nacre::fast::RandomGenerator(&rng, N, 1.2, false, 1, 6);
  const double slab = MedianNs(1000, [&] {
    MatrixXd r, t;
    if (!nacre::fast::SolveSlabExactly(g, 2.0, &r, &t)) std::abort();
    g_sink = g_sink + r(0, 0);
  });
  std::printf("| %d | product | %.0f | %.0f | %.2f |\n", N, prod_d, prod_f, prod_d / prod_f);
  std::printf("| %d | symmetric eigendecomposition | %.0f | %.0f | %.2f |\n", N, eig_d, eig_f, eig_d / eig_f);
  std::printf("| %d | LU factorisation and solve | %.0f | %.0f | %.2f |\n", N, lu_d, lu_f, lu_d / lu_f);
  std::printf("| %d | SolveSlabExactly, 1 incidence + 6 viewing nodes | %.0f | | |\n", N, slab);
  std::printf(
      "| %d | 1150 of them (41 wavelengths x 14 orders x 2 layers), ms: eigendecompositions | %.2f | %.2f | "
      "|\n",
      N, 1150 * eig_d * 1e-6, 1150 * eig_f * 1e-6);
  std::printf("| %d | 1150 of them, ms: SolveSlabExactly | %.2f | | |\n", N, 1150 * slab * 1e-6);
  return eig_d;
}

// Jacobi eigendecomposition of W symmetric N x N matrices at once (N even): lane w of every entry belongs
// to matrix w. Rotation (p, q) with t = tan(theta) zeroes a(p, q) (Golub and Van Loan, Matrix
// Computations, 4th ed., sections 8.5.2 and 8.5.5: the symmetric Schur decomposition, and the parallel
// ordering), applied to the columns and rows of a and to the columns of v. The loops over lanes are the
// vector instructions.
template <int N, int W>
struct JacobiBatch {
  double a[N][N][W];  // in: the matrices; out: the eigenvalues on the diagonal
  double v[N][N][W];  // out: the eigenvectors, as columns

  // Returns the sweeps taken, or -1 if some lane has not converged after max_sweeps.
  int Run(int max_sweeps) {
    for (int i = 0; i < N; ++i)
      for (int j = 0; j < N; ++j)
        for (int w = 0; w < W; ++w) v[i][j][w] = i == j ? 1.0 : 0.0;
    double scale[W];
    for (int w = 0; w < W; ++w) {
      scale[w] = 0;
      for (int i = 0; i < N; ++i)
        for (int j = 0; j < N; ++j) scale[w] += a[i][j][w] * a[i][j][w];
    }
    for (int sweep = 0; sweep < max_sweeps; ++sweep) {
      bool done = true;
      for (int w = 0; w < W; ++w) {
        double off = 0;
        for (int i = 0; i < N; ++i)
          for (int j = i + 1; j < N; ++j) off += a[i][j][w] * a[i][j][w];
        done = done && off <= 1e-32 * scale[w];
      }
      if (done) return sweep;
      // Round-robin order: N - 1 rounds of N / 2 disjoint pairs. A round's rotations touch disjoint rows
      // and columns, so their angles can all be found first (independent divisions and square roots, which
      // overlap) and the rotations then applied in any order.
      int perm[N];
      for (int i = 0; i < N; ++i) perm[i] = i;
      for (int round = 0; round < N - 1; ++round) {
        int ps[N / 2], qs[N / 2];
        for (int i = 0; i < N / 2; ++i) {
          ps[i] = std::min(perm[i], perm[N - 1 - i]);
          qs[i] = std::max(perm[i], perm[N - 1 - i]);
        }
        RotateRound(ps, qs);
        const int last = perm[N - 1];  // keep perm[0], turn the others by one
        for (int i = N - 1; i > 1; --i) perm[i] = perm[i - 1];
        perm[1] = last;
      }
    }
    return -1;
  }

  void RotateRound(const int* ps, const int* qs) {
    // The angles with Eigen's arrays, whose square roots and divisions are vector instructions (a loop of
    // std::sqrt stays scalar: it may set errno; that made the angles most of the time).
    using Lanes = Eigen::Array<double, W, 1>;
    double c[N / 2][W], s[N / 2][W];
    for (int r = 0; r < N / 2; ++r) {
      Lanes apq, d;
      for (int w = 0; w < W; ++w) {
        apq[w] = a[ps[r]][qs[r]][w];
        d[w] = a[qs[r]][qs[r]][w] - a[ps[r]][ps[r]][w];
      }
      // t = sign(d) / (|cot 2 theta| + sqrt(1 + cot^2 2 theta)) with cot 2 theta = d / (2 apq), written
      // without the division by apq, and t = 0 when apq = d = 0.
      const Lanes sign = (d >= 0).select(Lanes::Ones(), -Lanes::Ones());
      const Lanes t = 2 * apq * sign / (d.abs() + (d * d + 4 * apq * apq).sqrt() + 1e-300);
      const Lanes cw = 1 / (1 + t * t).sqrt(), sw = t * cw;
      for (int w = 0; w < W; ++w) {
        c[r][w] = cw[w];
        s[r][w] = sw[w];
      }
    }
    for (int r = 0; r < N / 2; ++r) {
      const int p = ps[r], q = qs[r];
      for (int k = 0; k < N; ++k)
        for (int w = 0; w < W; ++w) {
          const double akp = a[k][p][w], akq = a[k][q][w];
          a[k][p][w] = c[r][w] * akp - s[r][w] * akq;
          a[k][q][w] = s[r][w] * akp + c[r][w] * akq;
        }
      for (int k = 0; k < N; ++k)
        for (int w = 0; w < W; ++w) {
          const double apk = a[p][k][w], aqk = a[q][k][w];
          a[p][k][w] = c[r][w] * apk - s[r][w] * aqk;
          a[q][k][w] = s[r][w] * apk + c[r][w] * aqk;
        }
      for (int k = 0; k < N; ++k)
        for (int w = 0; w < W; ++w) {
          const double vkp = v[k][p][w], vkq = v[k][q][w];
          v[k][p][w] = c[r][w] * vkp - s[r][w] * vkq;
          v[k][q][w] = s[r][w] * vkp + c[r][w] * vkq;
        }
    }
  }
};

// One W-lane batch of random symmetric positive definite matrices (the shape of L^T P L in the exact
// sublayer), checked lane by lane against Eigen: sorted eigenvalues and the residual |A v - lambda v|,
// both relative to |A|. Prints a row: ns per batch, per matrix, and against Eigen's solver.
template <int N, int W>
void JacobiRow(double eigen_ns) {
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<MatrixXd> m(W);
  JacobiBatch<N, W> input;
  for (int w = 0; w < W; ++w) {
    MatrixXd g(N, N);
    for (int i = 0; i < N * N; ++i) g.data()[i] = u(rng);
    m[w] = g * g.transpose() + N * MatrixXd::Identity(N, N);
    for (int i = 0; i < N; ++i)
      for (int j = 0; j < N; ++j) input.a[i][j][w] = m[w](i, j);
  }
  constexpr int kMaxSweeps = 30;
  JacobiBatch<N, W> out = input;
  const int sweeps = out.Run(kMaxSweeps);
  if (sweeps < 0) std::abort();
  double worst = 0;
  for (int w = 0; w < W; ++w) {
    const Eigen::SelfAdjointEigenSolver<MatrixXd> es(m[w]);
    std::vector<double> lam(N);
    for (int j = 0; j < N; ++j) lam[j] = out.a[j][j][w];
    std::vector<double> sorted = lam;
    std::sort(sorted.begin(), sorted.end());
    const double norm = m[w].norm();
    for (int j = 0; j < N; ++j) {
      worst = std::max(worst, std::abs(sorted[j] - es.eigenvalues()[j]) / norm);
      Eigen::VectorXd vj(N);
      for (int i = 0; i < N; ++i) vj[i] = out.v[i][j][w];
      worst = std::max(worst, (m[w] * vj - lam[j] * vj).norm() / norm);
    }
  }
  if (!(worst < 1e-13)) {
    std::fprintf(stderr, "bench_dense: batched Jacobi off by %.3g relative at n = %d, W = %d\n", worst, N, W);
    std::abort();
  }
  const double batch = MedianNs(20000 / W, [&] {
    JacobiBatch<N, W> work = input;
    if (work.Run(kMaxSweeps) < 0) std::abort();
    g_sink = g_sink + work.a[0][0][0];
  });
  std::printf("| %d | %d | %d | %.2g | %.0f | %.0f | %.2f | %.2f |\n", N, W, sweeps, worst, batch, batch / W,
              eigen_ns / (batch / W), 1150 * batch / W * 1e-6);
}

// eigen_ns: Eigen's time for one matrix, from the first table (Row).
template <int N>
void JacobiRows(double eigen_ns) {
  std::printf("| %d | Eigen, one matrix | | | %.0f | %.0f | 1.00 | %.2f |\n", N, eigen_ns, eigen_ns,
              1150 * eigen_ns * 1e-6);
  JacobiRow<N, 1>(eigen_ns);
  JacobiRow<N, 4>(eigen_ns);
  JacobiRow<N, 8>(eigen_ns);
}

}  // namespace

int main() {
  std::printf("## Dense algebra of one exact sublayer, 1 thread (median of 7 batches, ns per call)\n\n");
  std::printf("| n | operation | dynamic size (ns) | fixed size (ns) | ratio |\n|---|---|---|---|---|\n");
  const double eigen8 = Row<8>(), eigen16 = Row<16>();
  std::printf("\n## Eigendecomposition batched across wavelengths: W matrices in one Jacobi run (ns)\n\n");
  std::printf(
      "| n | lanes W | sweeps | worst error vs Eigen (relative) | per batch | per matrix | Eigen / per "
      "matrix | 1150 matrices (ms) |\n"
      "|---|---|---|---|---|---|---|---|\n");
  JacobiRows<8>(eigen8);
  JacobiRows<16>(eigen16);
  return 0;
}
