// bench_dense: what the dense algebra of one exact sublayer costs on this machine, piece by piece, at the
// grid sizes of the fast model (8 and 16 grid nodes), with Eigen's dynamic-size matrices as the model uses
// them and with fixed-size ones. It answers how far faster code for the same solves could go
// (docs/benchmarks/fast.md, "Goals and what was reached").
//
//   build/bin/bench_dense
//
// Times are medians of 7 batches, nanoseconds per call, one thread.
#include <cstdlib>
#include <cstdio>
#include <random>
#include <vector>

#include <Eigen/Dense>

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
  return nacre::bench::MedianNsPerCall([&] { for (long i = 0; i < calls; ++i) fn(); }, calls, 7);
}

template <int N>
void Row() {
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
  const double prod_d = MedianNs(20000, [&] { const MatrixXd c = a * b; g_sink = g_sink + c(0, 0); });
  const double prod_f = MedianNs(20000, [&] { const Fixed c = fa * fb; g_sink = g_sink + c(0, 0); });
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
  std::printf("| %d | 1150 of them (41 wavelengths x 14 orders x 2 layers), ms: eigendecompositions | %.2f | %.2f | |\n",
              N, 1150 * eig_d * 1e-6, 1150 * eig_f * 1e-6);
  std::printf("| %d | 1150 of them, ms: SolveSlabExactly | %.2f | | |\n", N, 1150 * slab * 1e-6);
}

}  // namespace

int main() {
  std::printf("## Dense algebra of one exact sublayer, 1 thread (median of 7 batches, ns per call)\n\n");
  std::printf("| n | operation | dynamic size (ns) | fixed size (ns) | ratio |\n|---|---|---|---|---|\n");
  Row<8>();
  Row<16>();
  return 0;
}
